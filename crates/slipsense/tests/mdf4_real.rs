//! ASAM MDF4 recordings (issue 9, Deliver 6; "Must show": real third-party files as tests).
//!
//! `tests/data/real/mdf4/` holds public MDF4 files (SOURCES.md: repository, commit, licence) and
//! asammdf 8.8.35's reading of each as JSON (`bench/mdf4_fixtures.py`). Every numeric channel
//! asammdf reads is read here to the same samples bit for bit (as f64: integers exactly, floats by
//! bit pattern, invalid samples NaN where asammdf says "null"); every non-numeric channel
//! (strings, bytes, structures, complex) is refused with an error naming it; a file asammdf
//! cannot open is refused. Then a simulated recording written as MDF4 by asammdf goes through
//! `preprocess` to the same samples as its CSV.

use std::path::{Path, PathBuf};

use slipsense::pipeline::{self, Silent, Sources};
use slipsense::recording::mdf4_file::Mdf4File;
use slipsense::recording::{self, ChannelMap, RecordingError};
use slipsense::revolution::PreprocessConfig;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real/mdf4")
}

/// asammdf's canonical string of a sample (see the fixture script).
fn canon(v: f64) -> String {
    if v.is_nan() {
        return "null".to_string();
    }
    if v.is_finite() && v == v.trunc() && v.abs() < 2f64.powi(53) {
        return format!("{}", v as i64);
    }
    format!("f:{}", v.to_le_bytes().iter().map(|b| format!("{b:02x}")).collect::<String>())
}

#[test]
fn every_channel_reads_as_asammdf_reads_it() {
    let mut files = 0;
    let mut compared = 0;
    let mut refused = 0;
    let mut rounded = 0;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("mf4")))
        .collect();
    entries.sort();
    for path in entries {
        files += 1;
        let want: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path.with_extension("json")).unwrap()).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if want.get("error").is_some() {
            let e = Mdf4File::open(&path).err().unwrap_or_else(|| panic!("{name}: asammdf refuses it, we read it"));
            let msg = e.to_string();
            assert!(matches!(e, RecordingError::Malformed { .. }), "{name}: {msg}");
            assert!(!msg.contains('\n') && msg.contains(&name), "{name}: {msg}");
            refused += 1;
            continue;
        }
        let file = Mdf4File::open(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let ours = file.channels();
        for g in want["groups"].as_array().unwrap() {
            let gi = g["index"].as_u64().unwrap() as usize;
            let mut seen: Vec<&str> = Vec::new();
            for c in g["channels"].as_array().unwrap() {
                let cname = c["name"].as_str().unwrap();
                // The k-th channel of this name in this group (names repeat in bus logs).
                let nth = seen.iter().filter(|&&n| n == cname).count();
                seen.push(cname);
                let k = ours
                    .iter()
                    .enumerate()
                    .filter(|(_, o)| o.group_index == gi && o.name == cname)
                    .nth(nth)
                    .map(|(k, _)| k)
                    .unwrap_or_else(|| panic!("{name}: group {gi} channel {cname} not found"));
                let what = format!("{name}: group {gi} channel {cname}");
                if let Some(n) = c["n"].as_u64() {
                    assert_eq!(ours[k].count, n, "{what}: count");
                }
                match c.get("vals").and_then(|v| v.as_array()) {
                    Some(vals) => {
                        let got = file.read_numbers(k).unwrap_or_else(|e| panic!("{what}: {e}"));
                        assert_eq!(got.len(), vals.len(), "{what}: length");
                        for (i, (g, w)) in got.iter().zip(vals).enumerate() {
                            let w = w.as_str().unwrap();
                            // An integer beyond 2^53 (a ns timestamp) has no exact f64: the reader's
                            // f64 must be the nearest one.
                            match w.parse::<i128>() {
                                Ok(x) if x.unsigned_abs() >= 1 << 53 => {
                                    assert_eq!(g.to_bits(), (x as f64).to_bits(), "{what}: sample {i}");
                                    rounded += 1;
                                }
                                _ => assert_eq!(canon(*g), w, "{what}: sample {i}"),
                            }
                        }
                        compared += 1;
                    }
                    None if c.get("error").is_none() => {
                        let e = file
                            .read_numbers(k)
                            .err()
                            .unwrap_or_else(|| panic!("{what}: asammdf reads {} data, we read numbers", c["dtype"]));
                        let msg = e.to_string();
                        assert!(msg.contains(cname) && !msg.contains('\n'), "{what}: {msg}");
                        refused += 1;
                    }
                    None => {}
                }
            }
        }
    }
    eprintln!(
        "{files} files: {compared} numeric channels equal to asammdf ({rounded} integer samples beyond 2^53 as \
         their nearest f64), {refused} refusals"
    );
    assert_eq!(files, 6);
    assert!(compared >= 100, "{compared}");
}

#[test]
fn a_simulated_recording_as_mdf4_gives_the_samples_of_its_csv() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let csv = recording::read(&data.join("sim_small.csv"), &ChannelMap::default()).unwrap();
    let mf4 = recording::read(&data.join("sim_small.mf4"), &ChannelMap::default()).unwrap();
    // Two channel groups, daq and rig, each with its own master t_s: the rig keeps its clock.
    assert_eq!(mf4.reference.slip.as_ref().unwrap().t_s.len(), 450);
    assert_eq!(csv, mf4);
    // "group/channel" names a channel group by its acquisition name or its index.
    let m = ChannelMap::default().with_channel("vx_kmh", "rig/vx_kmh").unwrap().with_channel("fz_n", "1/fz_n").unwrap();
    assert_eq!(recording::read(&data.join("sim_small.mf4"), &m).unwrap(), csv);
    let m = ChannelMap::default().with_channel("fz_n", "daq/fz_n").unwrap();
    assert!(recording::read(&data.join("sim_small.mf4"), &m).unwrap().reference.fz_n.is_none());
    let out = tempfile::tempdir().unwrap();
    let mut got = Vec::new();
    for ext in ["csv", "mf4"] {
        let to = out.path().join(format!("samples_{ext}.csv"));
        let s = pipeline::preprocess(
            &[data.join(format!("sim_small.{ext}"))],
            &Sources::default(),
            &PreprocessConfig::default(),
            &to,
            false,
            &Silent,
        )
        .unwrap();
        assert!(s.revolutions >= 3, "{ext}: {} revolutions", s.revolutions);
        got.push(std::fs::read_to_string(&to).unwrap());
    }
    assert_eq!(got[0], got[1]);
}

#[test]
fn what_cannot_be_used_is_refused_in_one_line() {
    let d = dir();
    let map = ChannelMap::default();
    let one_line = |e: RecordingError, want: &str| {
        let m = e.to_string();
        assert!(m.contains(want) && !m.contains('\n'), "{m}");
    };
    // The all-datatypes file's string channel named as az_g.
    let f = Mdf4File::open(&d.join("peak_all_datatypes_test.mf4")).unwrap();
    let s = f.channels().iter().find(|c| c.data_type.contains("String")).map(|c| c.name.clone()).unwrap();
    let m = ChannelMap::default().with_channel("az_g", &s).unwrap();
    one_line(recording::read(&d.join("peak_all_datatypes_test.mf4"), &m).unwrap_err(), "is not a number");
    one_line(recording::read(&d.join("peak_simple.mf4"), &map).unwrap_err(), "missing channel az_g");
    one_line(recording::read(&d.join("mdf4rs_sample_with_hl.mf4"), &map).unwrap_err(), "not a readable MDF4 file");
    let tmp = tempfile::tempdir().unwrap();
    let junk = tmp.path().join("junk.mf4");
    std::fs::write(&junk, b"MDF     4.10    not really").unwrap();
    one_line(recording::read(&junk, &map).unwrap_err(), "junk.mf4");
    // A real file with a renamed az_g reads; the acc_z of peak_simple is in mg.
    let m = ChannelMap::default().with_channel("az_g", "acc_z").unwrap().with_scale("az_g", 1e-3).unwrap();
    let r = recording::read(&d.join("peak_simple.mf4"), &m);
    // Its time master is in ns although its unit says s: time increases, so it reads.
    let r = r.unwrap();
    assert_eq!(r.az_g.len(), 563);
}
