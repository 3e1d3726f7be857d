//! CSV and text as DAQ software writes them (issue 9, deliver 3): one simulated recording written
//! by slipsense as plain CSV, rewritten here in each dialect; every accepted dialect must read to
//! the same recording, bit for bit, and give the same samples through `preprocess` as the plain
//! file; the others must fail with the stated error and line. Then LabVIEW `.lvm` and CSV files
//! that others wrote (tests/data/real/, see SOURCES.md there), line numbers, overrides and
//! corrupt input.
//!
//! The run is the first 0.6 s of the paper plan's `ds2_60kmh_4020n` (5 revolutions at 60 km/h),
//! seed 20221024.

use std::path::{Path, PathBuf};

use slipsense::campaign::meta_for_spec;
use slipsense::recording::{self, ChannelMap, CsvOptions, Decimal, Delimiter, Format, HeaderRow, Recording};
use slipsense::revolution::{preprocess, PreprocessConfig};
use slipsense::sim::{self, Plan};

const SEED: u64 = 20_221_024;

/// A recording's `ax_g` (empty when it has none).
fn ax(r: &Recording) -> &[f64] {
    r.ax_g.as_deref().unwrap_or_default()
}

/// A recording's `ay_g` (empty when it has none).
fn ay(r: &Recording) -> &[f64] {
    r.ay_g.as_deref().unwrap_or_default()
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// The plain CSV slipsense writes, its recording and the run's metadata.
fn plain() -> (String, Recording, slipsense::revolution::RunMeta) {
    let plan = Plan::paper_ideal();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == "ds2_60kmh_4020n").unwrap();
    let run = sim::simulate_run(&plan, &specs[i], i, SEED).unwrap();
    let rec = run.recording.without_samples(|t| t > 0.6);
    // The rig channels too: keep only their samples within the DAQ span.
    let mut rec = rec;
    for s in [&mut rec.reference.slip, &mut rec.reference.fx_n, &mut rec.reference.fz_n, &mut rec.reference.vx_kmh]
        .into_iter()
        .flatten()
    {
        let keep: Vec<usize> = (0..s.t_s.len()).filter(|&k| s.t_s[k] <= 0.6).collect();
        s.values = keep.iter().map(|&k| s.values[k]).collect();
        s.t_s = keep.iter().map(|&k| s.t_s[k]).collect();
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("plain.csv");
    recording::write(&p, &rec, Format::Csv).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    (text, rec, meta_for_spec(&specs[i]))
}

fn read_bytes(name: &str, bytes: &[u8], map: &ChannelMap) -> Result<Recording, recording::RecordingError> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    let mut r = recording::read(&p, map)?;
    r.name = "x".into();
    Ok(r)
}

/// Each line's fields, split at commas.
fn rows(text: &str) -> Vec<Vec<&str>> {
    text.lines().map(|l| l.split(',').collect()).collect()
}

fn join(rows: &[Vec<String>], sep: &str, eol: &str) -> String {
    rows.iter().map(|r| r.join(sep)).collect::<Vec<_>>().join(eol) + eol
}

/// The plain file's rows with each value passed through `f` (the header row untouched).
fn mapped(text: &str, f: impl Fn(usize, &str) -> String) -> Vec<Vec<String>> {
    rows(text)
        .iter()
        .enumerate()
        .map(|(i, r)| r.iter().map(|v| if i == 0 { v.to_string() } else { f(i, v) }).collect())
        .collect()
}

fn comma(v: &str) -> String {
    v.replace('.', ",")
}

/// An ISO-8601 timestamp `t` seconds after 2023-05-01T12:00:00, to the nanosecond.
fn iso(t: f64) -> String {
    let ns = (t * 1e9).round() as i64;
    let (s, frac) = (ns.div_euclid(1_000_000_000), ns.rem_euclid(1_000_000_000));
    format!("2023-05-01T12:{:02}:{:02}.{frac:09}Z", s / 60, s % 60)
}

/// The dialects that must read equal to the plain file: (name, file name, bytes, map).
// One push per dialect reads as the table it is.
#[allow(clippy::vec_init_then_push)]
fn dialects(text: &str) -> Vec<(&'static str, &'static str, Vec<u8>, ChannelMap)> {
    let id = ChannelMap::default();
    let plain_rows = mapped(text, |_, v| v.to_string());
    let header = plain_rows[0].clone();
    let n = header.len();
    let body = &plain_rows[1..];
    let mut out: Vec<(&'static str, &'static str, Vec<u8>, ChannelMap)> = Vec::new();
    out.push(("plain", "a.csv", text.as_bytes().to_vec(), id.clone()));
    out.push((
        "semicolon + decimal comma",
        "a.csv",
        join(&mapped(text, |_, v| comma(v)), ";", "\n").into(),
        id.clone(),
    ));
    out.push(("semicolon", "a.csv", join(&plain_rows, ";", "\n").into(), id.clone()));
    out.push(("tab", "a.txt", join(&plain_rows, "\t", "\n").into(), id.clone()));
    out.push(("tab + decimal comma", "a.txt", join(&mapped(text, |_, v| comma(v)), "\t", "\n").into(), id.clone()));
    out.push(("pipe", "a.csv", join(&plain_rows, "|", "\n").into(), id.clone()));
    // Fixed-width columns: every cell padded to 24 characters, right-aligned. The empty reference
    // cells of the rig's slower clock cannot be told apart from padding, so this dialect holds
    // the DAQ channels only (below).
    out.push(("CRLF", "a.csv", join(&plain_rows, ",", "\r\n").into(), id.clone()));
    out.push(("UTF-8 BOM", "a.csv", [&b"\xEF\xBB\xBF"[..], text.as_bytes()].concat(), id.clone()));
    out.push((
        "BOM + CRLF + semicolon",
        "a.csv",
        [&b"\xEF\xBB\xBF"[..], join(&plain_rows, ";", "\r\n").as_bytes()].concat(),
        id.clone(),
    ));
    let quoted: Vec<Vec<String>> = plain_rows.iter().map(|r| r.iter().map(|v| format!("\"{v}\"")).collect()).collect();
    out.push(("quoted fields", "a.csv", join(&quoted, ",", "\n").into(), id.clone()));
    let quoted_sc: Vec<Vec<String>> =
        mapped(text, |_, v| comma(v)).iter().map(|r| r.iter().map(|v| format!("\"{v}\"")).collect()).collect();
    out.push(("quoted + semicolon + decimal comma", "a.csv", join(&quoted_sc, ";", "\n").into(), id.clone()));
    out.push((
        "Excel sep=; line",
        "a.csv",
        format!("sep=;\n{}", join(&mapped(text, |_, v| comma(v)), ";", "\n")).into(),
        id.clone(),
    ));
    out.push(("Excel \"sep=,\" line", "a.csv", format!("\"sep=,\"\n{text}").into(), id.clone()));
    let mut commented = String::from("# slipsense dialect test\n# sensor: in-tire triaxial\n");
    for (i, l) in text.lines().enumerate() {
        commented.push_str(l);
        commented.push('\n');
        if i == 100 {
            commented.push_str("# a comment between data rows\n");
        }
    }
    out.push(("# comments (block and between rows)", "a.csv", commented.into(), id.clone()));
    let mut blanks = String::new();
    for (i, l) in text.lines().enumerate() {
        blanks.push_str(l);
        blanks.push('\n');
        if i % 1000 == 3 {
            blanks.push('\n');
        }
    }
    out.push(("blank lines", "a.csv", blanks.into(), id.clone()));
    let units: Vec<String> = header
        .iter()
        .map(|h| match h.as_str() {
            "t_s" => "s",
            "ax_g" | "ay_g" | "az_g" => "g",
            "angle_deg" => "deg",
            "fx_n" | "fz_n" => "N",
            "vx_kmh" => "km/h",
            _ => "-",
        })
        .map(String::from)
        .collect();
    let mut with_units = vec![header.clone(), units.clone()];
    with_units.extend(body.iter().cloned());
    out.push(("units row", "a.csv", join(&with_units, ",", "\n").into(), id.clone()));
    let bracketed: Vec<String> = units.iter().map(|u| format!("[{u}]")).collect();
    let mut with_brackets = vec![header.clone(), bracketed];
    with_brackets.extend(mapped(text, |_, v| comma(v)).into_iter().skip(1));
    out.push(("units row [s];[g] + decimal comma", "a.csv", join(&with_brackets, ";", "\n").into(), id.clone()));
    // A DAQ header block: key/value lines, a blank line, then names and units.
    let mut block =
        String::from("Acquisition software;DAQ Express 5.1\nDate;2023-05-01\nSample rate [Hz];10000\nChannels;9\n\n");
    block.push_str(&join(&with_units, ";", "\n").replace('.', ","));
    out.push(("header block + units row (semicolon, decimal comma)", "a.csv", block.into(), id.clone()));
    // MTS TestSuite-like export: quoted key lines, tab-delimited names and units, other names.
    let names: Vec<String> = header.iter().map(|h| format!("Ch {h}")).collect();
    let mut mts = String::from(
        "\"MTS793|MPT|ENU|1|2|.|/|:|1|0|0|A\"\n\"Data Acquisition Time:\"\t\"5/1/2023 12:00:00 PM\"\n\"Station Name:\"\t\"Rig 1\"\n\n",
    );
    mts.push_str(&join(&[names.clone(), units.clone()], "\t", "\n"));
    mts.push_str(&join(body, "\t", "\n"));
    let mut mts_map = ChannelMap::default();
    for h in &header {
        mts_map = mts_map.with_channel(h, &format!("Ch {h}")).unwrap();
    }
    out.push(("MTS-like block (quoted keys, tab, names + units)", "a.txt", mts.into(), mts_map));
    out.push(("trailing delimiter", "a.csv", join(&mapped(text, |_, v| v.to_string()), ",", ",\n").into(), id.clone()));
    let utf16: Vec<u8> = [0xFFu8, 0xFE]
        .into_iter()
        .chain(join(&plain_rows, "\t", "\r\n").encode_utf16().flat_map(|u| u.to_le_bytes()))
        .collect();
    out.push(("UTF-16 LE + BOM, tab, CRLF (Excel \"Unicode text\")", "a.txt", utf16, id.clone()));
    out.push(("CR line ends (classic Mac)", "a.csv", text.replace('\n', "\r").into(), id.clone()));
    let _ = n;
    out
}

#[test]
fn every_dialect_reads_equal_to_the_plain_csv_and_gives_the_same_samples() {
    let (text, rec, meta) = plain();
    let cfg = PreprocessConfig::default();
    let want = read_bytes("plain.csv", text.as_bytes(), &ChannelMap::default()).unwrap();
    let want_ex = preprocess(&want, &meta, &cfg).unwrap();
    assert!(want_ex.samples.len() >= 3, "{} revolutions", want_ex.samples.len());
    let mut want_named = want.clone();
    want_named.name = rec.name.clone();
    assert_eq!(want_named, rec, "the plain file reads back what was written");
    for (name, file, bytes, map) in dialects(&text) {
        let got = read_bytes(file, &bytes, &map).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(got == want, "{name}: recording differs from the plain CSV");
        let ex = preprocess(&got, &meta, &cfg).unwrap();
        assert_eq!(ex, want_ex, "{name}: samples differ");
        println!("accepted: {name}");
    }
}

/// Dialects without the rig's sparse columns: whitespace-aligned text, where an empty cell cannot
/// be told from padding, and ISO timestamps, compared with the plain file of the same times.
#[test]
fn fixed_width_and_iso_timestamps_read_equal_to_the_plain_csv() {
    let (_, rec, meta) = plain();
    let mut daq = rec.clone();
    daq.reference = Default::default();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("daq.csv");
    recording::write(&p, &daq, Format::Csv).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let id = ChannelMap::default();
    let want = read_bytes("plain.csv", text.as_bytes(), &id).unwrap();
    let cfg = PreprocessConfig::default();
    let want_ex = preprocess(&want, &meta, &cfg).unwrap();

    let padded: String =
        text.lines().map(|l| l.split(',').map(|v| format!("{v:>24}")).collect::<String>() + "\n").collect();
    let got = read_bytes("a.txt", padded.as_bytes(), &id).unwrap();
    assert!(got == want, "fixed-width");
    assert_eq!(preprocess(&got, &meta, &cfg).unwrap(), want_ex, "fixed-width samples");
    println!("accepted: whitespace (fixed-width)");

    // ISO timestamps are whole nanoseconds: the plain file to compare with has t_s rounded so,
    // t = round(t * 1e9) / 1e9, which is what the reader computes from the timestamps.
    let mut q = daq.clone();
    q.t_s = q.t_s.iter().map(|t| (t * 1e9).round() / 1e9).collect();
    let pq = dir.path().join("q.csv");
    recording::write(&pq, &q, Format::Csv).unwrap();
    let qtext = std::fs::read_to_string(&pq).unwrap();
    let want_q = read_bytes("q.csv", qtext.as_bytes(), &id).unwrap();
    let want_qex = preprocess(&want_q, &meta, &cfg).unwrap();
    // Seconds from the first timestamp: the plain file must start at 0 for the two to agree.
    assert_eq!(q.t_s[0], 0.0);
    let stamped = mapped(&qtext, |_, v| v.to_string());
    let stamped: Vec<Vec<String>> = stamped
        .into_iter()
        .enumerate()
        .map(|(i, mut r)| {
            if i > 0 {
                r[0] = iso(r[0].parse().unwrap());
            }
            r
        })
        .collect();
    for (name, bytes) in [
        ("ISO-8601 timestamps", join(&stamped, ",", "\n")),
        ("ISO-8601 timestamps, semicolon", join(&stamped, ";", "\n")),
        ("ISO-8601 timestamps, +02:00, space", join(&stamped, ",", "\n").replace('T', " ").replace('Z', "+00:00")),
    ] {
        let got = read_bytes("a.csv", bytes.as_bytes(), &id).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(got == want_q, "{name}");
        assert_eq!(preprocess(&got, &meta, &cfg).unwrap(), want_qex, "{name}: samples");
        println!("accepted: {name}");
    }
}

fn err(file: &str, text: &str, map: &ChannelMap) -> String {
    read_bytes(file, text.as_bytes(), map).unwrap_err().to_string()
}

fn with_csv(o: CsvOptions) -> ChannelMap {
    ChannelMap::default().with_csv(o).unwrap()
}

#[test]
fn a_wrong_delimiter_says_what_was_detected() {
    let semi = "t_s;ax_g;ay_g;az_g;slip;fx_n;vx_kmh\n0;1;2;3;;;\n0.1;1;2;3;;;\n";
    let forced = with_csv(CsvOptions { delimiter: Delimiter::Byte(b','), ..Default::default() });
    let e = err("a.csv", semi, &forced);
    assert!(e.contains("line 1: read 1 column from a header with 6 semicolons: delimiter `;`?"), "{e}");
    let tab = "t_s\tax_g\taz_g\n0\t1\t2\n";
    let e = err("a.csv", tab, &with_csv(CsvOptions { delimiter: Delimiter::Byte(b';'), ..Default::default() }));
    assert!(e.contains("read 1 column from a header with 2 tabs: delimiter `tab`?"), "{e}");
    // No time column under the detected delimiter: the columns read are listed.
    let e = err("a.csv", "Time,AccZ\n0,1\n", &ChannelMap::default());
    assert!(
        e.contains("line 1: no column is channel t_s among the 2 columns read with delimiter `,` (Time, AccZ)"),
        "{e}"
    );
    // No header at all.
    let e = err("a.csv", "0;1\n1;2\n", &ChannelMap::default());
    assert!(e.contains("line 1: no header row"), "{e}");
    assert!(e.contains("delimiter `;`"), "{e}");
    // A numbered file is read once the map names its columns.
    let map = ChannelMap::from_toml("[channels]\nt_s = \"1\"\nax_g = \"2\"\nay_g = \"3\"\naz_g = \"4\"\n").unwrap();
    let r = read_bytes("a.csv", b"0;1;2;3\n0,5;1;2;3\n", &map).unwrap();
    assert_eq!(r.t_s, [0.0, 0.5]);
}

#[test]
fn line_numbers_are_exact_after_blank_lines_crlf_and_header_blocks() {
    let cases = [
        // (text, line of the bad value)
        ("t_s,ax_g,ay_g,az_g\n0,1,2,3\n\n0.1,1,x,3\n", 4),
        ("t_s,ax_g,ay_g,az_g\r\n0,1,2,3\r\n\r\n0.1,1,x,3\r\n", 4),
        ("t_s,ax_g,ay_g,az_g\r\n\r\n\r\n0,1,2,3\r\n0.1,1,x,3\r\n", 5),
        ("# c\n\nt_s;ax_g;ay_g;az_g\ns;g;g;g\n0,0;1;2;3\n\n0,1;1;x;3\n", 7),
        ("\"t_s\",\"ax_g\",\"ay_g\",\"az_g\"\n\n\"0\",\"1\",\"2\",\"3\"\n\n\"0.1\",\"1\",\"x\",\"3\"\n", 5),
        ("\"t_s\",\"ax_g\",\"ay_g\",\"az_g\"\r\n\r\n\"0\",\"1\",\"2\",\"3\"\r\n\"0.1\",\"1\",\"x\",\"3\"\r\n", 4),
        ("t_s,ax_g,ay_g,az_g\n0,1,2,3\n\n# c\n0.1,1,x,3\n", 5),
        ("t_s,ax_g,ay_g,az_g\n2023-05-01T12:00:00Z,1,2,3\n\n2023-05-01T12:00:01Z,1,x,3\n", 4),
    ];
    for (text, line) in cases {
        let e = err("a.csv", text, &ChannelMap::default());
        assert!(e.contains(&format!("line {line}, column ay_g: \"x\" is not a number")), "{text:?}: {e}");
    }
    // Field counts too, and the decimal-comma text is quoted as the file writes it.
    let e = err("a.csv", "t_s;ax_g;ay_g;az_g\r\n0,5;1;2;3\r\n\r\n0,7;1;2\r\n", &ChannelMap::default());
    assert!(e.contains("line 4: 3 fields, expected 4"), "{e}");
    let e = err("a.csv", "t_s;ax_g;ay_g;az_g\n0,0;1;2;3\n0,1;1;2.5;3\n", &ChannelMap::default());
    assert!(e.contains("line 3, column ay_g: \"2.5\" is not a number (decimal `,`)"), "{e}");
}

#[test]
fn overrides_skip_header_row_decimal_and_comment() {
    let text = "junk line one\nanother junk, with a comma\nt_s;ax_g;ay_g;az_g\n0;1;2;3\n1;1;2;3\n";
    let r = read_bytes("a.csv", text.as_bytes(), &with_csv(CsvOptions { skip: 2, ..Default::default() })).unwrap();
    assert_eq!(r.t_s, [0.0, 1.0]);
    let o = CsvOptions { header_row: HeaderRow::Line(3), ..Default::default() };
    assert_eq!(read_bytes("a.csv", text.as_bytes(), &with_csv(o)).unwrap().t_s, [0.0, 1.0]);
    // Integers only: the decimal cannot be sniffed; `decimal = ","` is the user's word for it.
    let o = CsvOptions { decimal: Decimal::Comma, ..Default::default() };
    let r = read_bytes("a.csv", b"t_s;ax_g;ay_g;az_g\n0;1;2;3\n1;1,5;2;3\n", &with_csv(o)).unwrap();
    assert_eq!(ax(&r), [1.0, 1.5]);
    let o = CsvOptions { comment: Some(b'%'), ..Default::default() };
    let r = read_bytes("a.csv", b"% header\nt_s,ax_g,ay_g,az_g\n0,1,2,3\n%x\n1,1,2,3\n", &with_csv(o)).unwrap();
    assert_eq!(r.t_s, [0.0, 1.0]);
    // The map's [csv] table, and a header row that points at data.
    let map = ChannelMap::from_toml("[csv]\ndelimiter = \";\"\ndecimal = \",\"\nheader_row = 2\n").unwrap();
    let e = err("a.csv", "t_s;ax_g;ay_g;az_g\n0;1;2;3\n", &map);
    assert!(e.contains("line 2: no column is channel t_s"), "{e}");
}

/// LabVIEW `.lvm` files from ladisk/lvm_read's test data (tests/data/real/lvm/SOURCES.md); the
/// expected values are those its tests assert, and the files' own numbers.
#[test]
fn labview_lvm_files_read() {
    let lvm = |f: &str, map: &ChannelMap| recording::read(&data(&format!("real/lvm/{f}")), map);
    let map3 = |x: &str, y: &str, z: &str| {
        ChannelMap::default()
            .with_channel("ax_g", x)
            .unwrap()
            .with_channel("ay_g", y)
            .unwrap()
            .with_channel("az_g", z)
            .unwrap()
    };
    // X_Columns No, decimal comma, two channels: read up to the channel it lacks (a recording
    // needs ax_g, ay_g and az_g until road data relaxes it), so the layout itself was understood.
    let two = ChannelMap::default().with_channel("az_g", "Excitation (Trigger)").unwrap();
    let two = two.with_channel("ax_g", "Response (Trigger)").unwrap();
    // two channels: an az and an ax recording, without ay (optional since road data)
    let r = lvm("short.lvm", &two).unwrap();
    assert_eq!(r.t_s.len(), 10);
    assert_eq!(r.t_s[9], 9.0 * 3.90625e-5);
    assert_eq!((r.az_g[0], r.az_g[1], ax(&r)[0], ax(&r)[1]), (0.914018, 0.537321, 1.204792, 1.208403));
    assert!(r.ay_g.is_none());
    // X_Columns Multi: the first X_Value is time, the second is called X_Value_2.
    let r = lvm("multi_time_column.lvm", &map3("Voltage", "X_Value_2", "Acceleration")).unwrap();
    assert_eq!(r.t_s, [0.0, 1.953125e-5, 3.90625e-5]);
    assert_eq!(ay(&r), r.t_s);
    assert_eq!((ax(&r)[0], r.az_g[0], r.az_g[2]), (-0.035229, 0.532608, 0.467541));
    // X_Columns Multi, no Decimal_Separator key: three channels, the first X_Value is time.
    let r = lvm("no_decimal_separator.lvm", &map3("ax", "ay", "az")).unwrap();
    assert_eq!(r.t_s, [0.0, 0.00025, 0.0005, 0.00075]);
    assert_eq!(ax(&r)[0], -0.008807);
    assert_eq!(ay(&r), [-0.028189, -0.031060, -0.013517, -0.021172]);
    assert_eq!(r.az_g[3], -0.009433);
    // X_Columns One, a Comment column of text on every row.
    let r = lvm("with_comments.lvm", &map3("Press\u{e3}o ABS. (MPa)", "Temperatura (\u{b0}C)", "Volume (ml)")).unwrap();
    assert_eq!(r.t_s.len(), 9);
    assert_eq!((r.t_s[1], ax(&r)[0], r.az_g[8]), (0.328878, 1.833787, 89.8217));
    // Empty channels beside full ones.
    let r = lvm("with_empty_fields.lvm", &map3("Dev0/Ai0", "Dev0/Ai2", "Dev0/Ai0 1")).unwrap();
    assert_eq!((ax(&r)[0], r.az_g[0], ay(&r)[0]), (-0.011923, -0.011923, 7.254639));
    // Two segments without X values (X_Columns No), the second starting 0.5 s after the first
    // by its Date and Time: t = start + X0 + i * Delta_X.
    let two_segments = "LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tNo\n\
        ***End_of_Header***\t\n\n\
        Channels\t3\nDate\t2016/08/23\nTime\t10:45:47.25\nX0\t0.0\nDelta_X\t0.125\n***End_of_Header***\t\n\
        X_Value\tax\tay\taz\tComment\n\t1\t2\t3\n\t4\t5\t6\n\n\
        Channels\t3\nDate\t2016/08/23\nTime\t10:45:47.75\nX0\t0.0\nDelta_X\t0.125\n***End_of_Header***\t\n\
        X_Value\tax\tay\taz\tComment\n\t7\t8\t9\n\tx\t8\t9\n";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("two.lvm");
    std::fs::write(&p, two_segments.replace("\tx\t8\t9\n", "")).unwrap();
    let r = recording::read(&p, &map3("ax", "ay", "az")).unwrap();
    assert_eq!(r.t_s, [0.0, 0.125, 0.5]);
    assert_eq!(r.az_g, [3.0, 6.0, 9.0]);
    // Multi_Headings No: the second segment has no header of its own and goes on on the clock.
    let headless = "LabVIEW Measurement\t\nMulti_Headings\tNo\n***End_of_Header***\t\n\n\
        Channels\t3\nX0\t1.0\nDelta_X\t0.25\n***End_of_Header***\t\n\
        X_Value\tax\tay\taz\tComment\n\t1\t2\t3\n\t4\t5\t6\n\n\t7\t8\t9\n";
    std::fs::write(&p, headless).unwrap();
    let r = recording::read(&p, &map3("ax", "ay", "az")).unwrap();
    assert_eq!((r.t_s, r.az_g), (vec![1.0, 1.25, 1.5], vec![3.0, 6.0, 9.0]));
    std::fs::write(&p, two_segments).unwrap();
    let e = recording::read(&p, &map3("ax", "ay", "az")).unwrap_err().to_string();
    assert!(e.contains("line 25, column ax: \"x\" is not a number"), "{e}");
    let e = lvm("with_empty_fields.lvm", &map3("Dev0/Ai0", "Untitled", "Dev0/Ai0 1")).unwrap_err().to_string();
    assert!(e.contains("line 24, column Untitled: empty cell"), "{e}");
}

/// DAQ exports that others wrote (tests/data/real/csv/SOURCES.md); the expected values are read
/// off the files (python: split at tabs, `,` to `.`).
#[test]
fn real_daq_exports_read() {
    // MTS 793: key/value block, section title, names, units, tab, decimal comma; the second
    // section after the blank line at line 676 ends the data.
    let map = ChannelMap::from_toml(
        "[channels]\nt_s = \"Laufzeit\"\naz_g = \"Ch 1 Kraft\"\nax_g = \"Ch 1 Weg\"\nay_g = \"1944 B\"\n",
    )
    .unwrap();
    let r = recording::read(&data("real/csv/mts793_specimen.txt"), &map).unwrap();
    assert_eq!(r.t_s.len(), 660);
    assert_eq!((r.t_s[0], r.az_g[0], ax(&r)[0], ay(&r)[0]), (15.679688, 0.070801005, 5.0005169, 0.97301191));
    assert_eq!((r.t_s[659], r.az_g[659], ax(&r)[659]), (345.17969, 0.087529421, 0.48078001));
    let sum: f64 = r.az_g.iter().sum();
    assert!((sum - -29912.40191729601).abs() < 1e-9, "{sum}");
    // Without the map, the error lists the names row it found (not the units row).
    let e = recording::read(&data("real/csv/mts793_specimen.txt"), &ChannelMap::default()).unwrap_err().to_string();
    assert!(e.contains("line 14: no column is channel t_s among the 8 columns read with delimiter `tab` (Datum, Laufzeit, Ch 1 Kraft Sollwert"), "{e}");

    // A test bench's 94 columns, text among them, an unnamed index column (named by number).
    let map = ChannelMap::from_toml(
        "[channels]\nt_s = \"1\"\nax_g = \"6\"\nay_g = \"7\"\naz_g = \"8\"\n[csv]\nskip = 1\nheader_row = \"none\"\n",
    )
    .unwrap();
    let r = recording::read(&data("real/csv/small_BZ011_Rohdaten.txt"), &map).unwrap();
    assert_eq!(r.t_s.len(), 100);
    assert_eq!((r.t_s[0], ax(&r)[0], ay(&r)[0], r.az_g[0]), (1967.0, 663.0, 1.94, 31.05));
    assert_eq!((r.t_s[99], ax(&r)[99], ay(&r)[99], r.az_g[99]), (2066.0, 604.5, 1.963, 31.32));
    let sum: f64 = ax(&r).iter().sum();
    assert!((sum - 60635.25).abs() < 1e-9, "{sum}");
}

/// Corrupt and hostile text: no panic, an error or a recording, for every mutation of a few
/// dialect files (xorshift seeded with SEED: byte flips, cuts, inserted delimiters and quotes).
#[test]
fn corrupt_text_never_panics() {
    let bases: [&[u8]; 6] = [
        b"t_s;ax_g;ay_g;az_g\ns;g;g;g\n0,0;1;2;3\n0,1;1;2;3\n",
        b"sep=;\n\"t_s\";\"ax_g\";\"ay_g\";\"az_g\"\r\n\"0\";\"1\";\"2\";\"3\"\r\n",
        b"# c\nt_s,ax_g,ay_g,az_g\n2023-05-01T12:00:00Z,1,2,3\n2023-05-01T12:00:01Z,1,2,3\n",
        b"  t_s  ax_g  ay_g  az_g\n  0  1  2  3\n  1  1  2  3\n",
        b"LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t,\n***End_of_Header***\t\n\nChannels\t1\nX0\t0\nDelta_X\t0,5\n***End_of_Header***\t\nX_Value\tt\tax_g\tay_g\taz_g\tComment\n\t0\t1\t2\t3\n\t1\t1\t2\t3\n",
        b"\xFF\xFEt\x00_\x00s\x00\n\x001\x00\n\x00",
    ];
    let mut x = SEED;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    println!("seed {SEED}");
    let map = ChannelMap::default();
    let dir = tempfile::tempdir().unwrap();
    for (b, base) in bases.iter().enumerate() {
        for k in 0..400 {
            let mut v = base.to_vec();
            for _ in 0..(1 + next() % 4) {
                let at = (next() as usize) % (v.len() + 1);
                match next() % 6 {
                    0 => v.truncate(at),
                    1 => v.insert(at, b"\"\n;,\t\r#"[(next() % 7) as usize]),
                    2 if at < v.len() => v[at] = next() as u8,
                    3 if at < v.len() => {
                        v.remove(at);
                    }
                    4 => v.splice(at..at, b"2023-05-01T".iter().copied()).for_each(drop),
                    _ => v.insert(at, b'\n'),
                }
            }
            let p = dir.path().join(if b == 4 { format!("m{b}_{k}.lvm") } else { format!("m{b}_{k}.csv") });
            std::fs::write(&p, &v).unwrap();
            let _ = recording::read(&p, &map);
        }
    }
    // Huge or degenerate shapes: one enormous line, only separators, only newlines.
    for (name, v) in [
        ("long.csv", vec![b';'; 3 << 20]),
        ("nl.csv", vec![b'\n'; 1 << 20]),
        ("cr.csv", vec![b'\r'; 1 << 20]),
        ("hdr.csv", [&b"t_s,ax_g,ay_g,az_g\n"[..], &vec![b'0'; 2 << 20]].concat()),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, &v).unwrap();
        let e = recording::read(&p, &map).unwrap_err().to_string();
        if name == "long.csv" {
            assert!(e.contains("line 1: more than 65536 columns with delimiter `;`"), "{e}");
        }
    }
}
