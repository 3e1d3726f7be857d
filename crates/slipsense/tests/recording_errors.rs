//! Each bad input gives its error, naming what is wrong, and never a panic.

use std::path::Path;

use slipsense::recording::{self, ChannelMap, Format, Recording, RecordingError};

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn read(p: &Path) -> Result<Recording, RecordingError> {
    recording::read(p, &ChannelMap::default())
}

const HEADER: &str = "t_s,ax_g,ay_g,az_g,slip\n";

fn csv_with(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// `n` rows; `ax_g` and `az_g` wrap below the ±20 000 g limit (row 150 000: ax 10 000, az 17 080).
fn good_rows(n: usize) -> String {
    (0..n)
        .map(|i| {
            format!(
                "{},{},0.5,{},{}\n",
                i as f64 * 1e-4,
                i % 20_000,
                80.0 + (i % 19_000) as f64,
                if i % 10 == 0 { "0.01" } else { "" }
            )
        })
        .collect()
}

#[test]
fn csv_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Truncated mid-row: the last line lacks fields.
    let full = format!("{HEADER}{}", good_rows(100));
    let cut = &full[..full.len() - 12];
    let e = read(&csv_with(d, "cut.csv", cut)).unwrap_err();
    assert!(matches!(&e, RecordingError::Malformed { what, .. } if what.contains("line 101")), "{e}");
    // NaN cell: channel and sample index.
    let rows = good_rows(50);
    let body = format!("{HEADER}{rows}").replace("\n0.0007,7,0.5,87,\n", "\n0.0007,7,0.5,NaN,\n");
    let e = read(&csv_with(d, "nan.csv", &body)).unwrap_err();
    assert!(matches!(&e, RecordingError::NonFinite { channel, index: 7, .. } if channel == "az_g"), "{e}");
    // Garbage number: line and column.
    let body = format!("{HEADER}{}", good_rows(20)).replace("\n0.0005,5,", "\n0.0005,five,");
    let e = read(&csv_with(d, "bad.csv", &body)).unwrap_err();
    assert!(e.to_string().contains("line 7, column ax_g"), "{e}");
    // Empty cell in a DAQ column.
    let body = format!("{HEADER}{}", good_rows(20)).replace("\n0.0005,5,0.5,", "\n0.0005,5,,");
    let e = read(&csv_with(d, "empty_cell.csv", &body)).unwrap_err();
    assert!(e.to_string().contains("line 7, column ay_g: empty cell"), "{e}");
    // Missing az; ax and ay are optional (a single-axis radial sensor).
    let e = read(&csv_with(d, "noaz.csv", "t_s,ax_g,ay_g\n0,1,2\n")).unwrap_err();
    assert!(matches!(&e, RecordingError::MissingChannel { channel, .. } if channel == "az_g"), "{e}");
    let r = read(&csv_with(d, "noax.csv", "t_s,ay_g,az_g\n0,1,2\n")).unwrap();
    assert_eq!((r.ax_g, r.ay_g, r.az_g), (None, Some(vec![1.0]), vec![2.0]));
    // Missing time: named, with the way out; a rate gives t_i = i / rate.
    let p = csv_with(d, "notime.csv", "az_g\n1\n2\n3\n");
    let e = read(&p).unwrap_err();
    assert!(matches!(&e, RecordingError::MissingChannel { channel, .. } if channel.starts_with("t_s")), "{e}");
    assert!(e.to_string().contains("rate_hz"), "{e}");
    let r = recording::read(&p, &ChannelMap::default().with_rate_hz(4.0).unwrap()).unwrap();
    assert_eq!(r.t_s, vec![0.0, 0.25, 0.5]);
    // Time not increasing: index and values.
    let body = format!("{HEADER}0,1,1,1,\n0.1,1,1,1,\n0.1,1,1,1,\n");
    let e = read(&csv_with(d, "time.csv", &body)).unwrap_err();
    assert!(
        matches!(&e, RecordingError::TimeNotIncreasing { index: 2, prev, next, .. } if *prev == 0.1 && *next == 0.1),
        "{e}"
    );
    // A dropout (gap) is fine.
    let body = format!("{HEADER}0,1,1,1,\n0.1,1,1,1,\n5.0,1,1,1,\n");
    assert_eq!(read(&csv_with(d, "gap.csv", &body)).unwrap().t_s, vec![0.0, 0.1, 5.0]);
    // Empty file, header only.
    assert!(matches!(read(&csv_with(d, "empty.csv", "")), Err(RecordingError::Empty { .. })));
    assert!(matches!(read(&csv_with(d, "header.csv", HEADER)), Err(RecordingError::Empty { .. })));
    // Binary garbage.
    let g = std::fs::read(data("garbage.tdms")).unwrap();
    let p = d.join("garbage.csv");
    std::fs::write(&p, &g).unwrap();
    assert!(read(&p).is_err());
    // Unknown extension.
    assert!(matches!(read(&csv_with(d, "x.dat", HEADER)), Err(RecordingError::UnknownFormat { .. })));
}

#[test]
fn csv_errors_are_found_in_any_parallel_chunk() {
    // 200k rows: the reader parses chunks in parallel; the bad row is far from the start and the
    // error must still name its own line and sample.
    let dir = tempfile::tempdir().unwrap();
    let mut body = format!("{HEADER}{}", good_rows(200_000));
    let needle = format!("\n{},{},0.5,", 150_000f64 * 1e-4, 150_000 % 20_000);
    let at = body.find(&needle).unwrap();
    body.replace_range(at + needle.len()..at + needle.len() + 1, "in"); // "1" -> "in": 17080 -> in7080
    let e = read(&csv_with(dir.path(), "big.csv", &body)).unwrap_err();
    assert!(e.to_string().contains("line 150002, column az_g"), "{e}");
    let body =
        format!("{HEADER}{}", good_rows(200_000)).replacen(&needle, &format!("\n{},inf,0.5,", 150_000f64 * 1e-4), 1);
    let e = read(&csv_with(dir.path(), "big2.csv", &body)).unwrap_err();
    assert!(matches!(&e, RecordingError::NonFinite { channel, index: 150_000, .. } if channel == "ax_g"), "{e}");
}

#[test]
fn quoted_csv_goes_through_the_csv_crate_with_the_same_rules() {
    let dir = tempfile::tempdir().unwrap();
    let body = "\"t_s\",ax_g,ay_g,az_g,note\n0,1,2,3,\"a, b\"\n0.5,1,2,3,\"c\"\n";
    let r = read(&csv_with(dir.path(), "q.csv", body)).unwrap();
    assert_eq!(r.t_s, vec![0.0, 0.5]);
    let body = "\"t_s\",ax_g,ay_g,az_g,note\n0,1,2,3,\"a, b\"\n0.5,1,nan,3,\"c\"\n";
    let e = read(&csv_with(dir.path(), "q2.csv", body)).unwrap_err();
    assert!(matches!(&e, RecordingError::NonFinite { channel, index: 1, .. } if channel == "ay_g"), "{e}");
}

#[test]
fn tdms_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Random bytes.
    let e = read(&data("garbage.tdms")).unwrap_err();
    assert!(matches!(&e, RecordingError::Malformed { what, .. } if what.contains("byte 0: not a TDMS file")), "{e}");
    // Empty file.
    let p = d.join("empty.tdms");
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(read(&p), Err(RecordingError::Empty { .. })));
    // A valid npTDMS file cut at many points: an error inside the metadata, and in the raw
    // data the complete chunks with a warning (issue 9: a power loss keeps what was written);
    // never a panic.
    let full = std::fs::read(data("np_tchan.tdms")).unwrap();
    let p = d.join("cut.tdms");
    for cut in [3, 27, 28, 40, 200, 500, 1000, full.len() / 2, full.len() - 1] {
        std::fs::write(&p, &full[..cut]).unwrap();
        match recording::tdms::read_recording(&p, &ChannelMap::default(), None) {
            Ok((rec, warnings)) => {
                assert!(!warnings.is_empty() && rec.t_s.len() < 1000, "cut at {cut}: no warning");
            }
            Err(e) => assert!(
                matches!(
                    e,
                    RecordingError::Malformed { .. }
                        | RecordingError::Empty { .. }
                        | RecordingError::MissingChannel { .. }
                        | RecordingError::LengthMismatch { .. }
                ),
                "cut at {cut}: {e}"
            ),
        }
    }
    for cut in [3, 27, 28, 40] {
        std::fs::write(&p, &full[..cut]).unwrap();
        let e = read(&p).unwrap_err();
        assert!(matches!(e, RecordingError::Malformed { .. }), "cut at {cut}: {e}");
    }
    // A lead-in followed by garbage with huge lengths: an error, not a huge allocation.
    let mut bad = b"TDSm".to_vec();
    bad.extend_from_slice(&0x0Eu32.to_le_bytes());
    bad.extend_from_slice(&4713u32.to_le_bytes());
    bad.extend_from_slice(&100u64.to_le_bytes());
    bad.extend_from_slice(&100u64.to_le_bytes());
    bad.extend_from_slice(&[0xFF; 100]);
    std::fs::write(&p, &bad).unwrap();
    let e = read(&p).unwrap_err();
    assert!(e.to_string().contains("metadata ends inside"), "{e}");
    // Flip every byte of the metadata region of a good file once: errors or a valid read, no panic.
    let small = std::fs::read(data("np_chunks.tdms")).unwrap();
    for i in 0..400.min(small.len()) {
        let mut m = small.clone();
        m[i] ^= 0xA5;
        std::fs::write(&p, &m).unwrap();
        let _ = read(&p);
    }
    // No az_g channel anywhere.
    let rec = Recording {
        name: "x".into(),
        t_s: vec![0.0, 1.0],
        ax_g: Some(vec![1.0; 2]),
        ay_g: Some(vec![1.0; 2]),
        az_g: vec![1.0; 2],
        ..Default::default()
    };
    let p = d.join("ok.tdms");
    recording::write(&p, &rec, Format::Tdms).unwrap();
    let map = ChannelMap::default().with_channel("az_g", "AccZ").unwrap();
    let e = recording::read(&p, &map).unwrap_err();
    assert!(matches!(&e, RecordingError::MissingChannel { channel, .. } if channel == "az_g"), "{e}");
}

#[test]
fn parquet_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = 3000;
    let rec = Recording {
        name: "p".into(),
        t_s: (0..n).map(|i| i as f64 * 1e-4).collect(),
        ax_g: Some((0..n).map(|i| (i as f64).sin()).collect()),
        ay_g: Some(vec![0.25; n]),
        az_g: (0..n).map(|i| (i as f64).cos() * 80.0).collect(),
        ..Default::default()
    };
    let p = d.join("good.parquet");
    recording::write(&p, &rec, Format::Parquet).unwrap();
    let full = std::fs::read(&p).unwrap();
    let q = d.join("cut.parquet");
    for cut in [0, 3, 11, 100, full.len() / 2, full.len() - 9, full.len() - 1] {
        std::fs::write(&q, &full[..cut]).unwrap();
        let e = read(&q).unwrap_err();
        assert!(matches!(e, RecordingError::Malformed { .. }), "cut at {cut}: {e}");
    }
    // Corrupt bytes inside the data pages (footer intact): an error or a valid read, never a panic.
    for i in (4..full.len() - 8).step_by(97) {
        let mut m = full.clone();
        m[i] ^= 0x5A;
        std::fs::write(&q, &m).unwrap();
        let _ = read(&q);
    }
    let e = read(&data("garbage.tdms").with_extension("parquet"));
    assert!(matches!(e, Err(RecordingError::Io { .. })), "{e:?}");
    std::fs::copy(data("garbage.tdms"), &q).unwrap();
    assert!(matches!(read(&q), Err(RecordingError::Malformed { .. })));
}

#[test]
fn csv_tolerates_crlf_blank_lines_spaces_and_no_final_newline() {
    let dir = tempfile::tempdir().unwrap();
    let want = read(&csv_with(dir.path(), "plain.csv", &format!("{HEADER}{}", good_rows(30_000)))).unwrap();
    let crlf = format!("{HEADER}{}", good_rows(30_000)).replace('\n', "\r\n");
    assert_eq!(read(&csv_with(dir.path(), "crlf.csv", &crlf)).unwrap(), want.clone_named("crlf"));
    let mut blank = format!("{HEADER}\n{}", good_rows(30_000)).replace("\n0.0007,", "\n\n\n0.0007,");
    blank.pop(); // no final newline
    blank.push_str("\n\n");
    assert_eq!(read(&csv_with(dir.path(), "blank.csv", &blank)).unwrap(), want.clone_named("blank"));
    let spaced = format!("{HEADER}{}", good_rows(30_000)).replace(",0.5,", ", 0.5 ,");
    assert_eq!(read(&csv_with(dir.path(), "spaced.csv", &spaced)).unwrap(), want.clone_named("spaced"));
    let mut last = format!("{HEADER}{}", good_rows(30_000));
    last.pop();
    assert_eq!(read(&csv_with(dir.path(), "last.csv", &last)).unwrap(), want.clone_named("last"));
}

trait Named {
    fn clone_named(&self, name: &str) -> Recording;
}

impl Named for Recording {
    fn clone_named(&self, name: &str) -> Recording {
        Recording { name: name.into(), ..self.clone() }
    }
}

#[test]
fn quoted_fields_in_the_data_only() {
    // The header has no quote; a quoted text column with a comma inside makes the fast path fail
    // and the reader falls back to the csv crate.
    let dir = tempfile::tempdir().unwrap();
    let body = "t_s,ax_g,ay_g,az_g,note\n0,1,2,3,\"a, b\"\n0.5,1,2,\"4\",c\n";
    let r = read(&csv_with(dir.path(), "q3.csv", body)).unwrap();
    assert_eq!(r.t_s, vec![0.0, 0.5]);
    assert_eq!(r.az_g, vec![3.0, 4.0]);
}
