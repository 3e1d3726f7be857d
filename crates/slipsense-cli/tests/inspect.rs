//! `slipsense inspect FILE [--json]` on real third-party files (issue 9, "Deliver 5"): a DAQmx
//! file logged by NI-DAQmx, a truncated file, a CSV; human text and JSON; a bad file is a
//! one-line error.

use std::path::PathBuf;
use std::process::{Command, Output};

fn real(name: &str) -> String {
    let p: PathBuf =
        [env!("CARGO_MANIFEST_DIR"), "..", "slipsense", "tests", "data", "real", "tdms", name].iter().collect();
    p.to_string_lossy().into_owned()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slipsense")).args(args).output().expect("run slipsense")
}

#[test]
fn daqmx_file_as_text_and_json() {
    // nptdms raw1.tdms: 7 DAQmx channels in "Layer Data", unit Volts, wf_increment 2e-5 s.
    let o = run(&["inspect", &real("nptdms_raw1.tdms")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("group \"Layer Data\" (7 channels)"), "{text}");
    assert!(text.contains("\"First  Channel\": 2000 x DAQmx raw [Volts]"), "{text}");
    assert!(text.contains("NI scaling DAQmx -> Linear"), "{text}");
    assert!(text.contains("DAQmx raw"), "{text}");

    let o = run(&["inspect", "--json", &real("nptdms_raw1.tdms")]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "tdms");
    let c = &v["groups"][0]["channels"][0];
    assert_eq!(c["count"], 2000);
    assert_eq!(c["unit"], "Volts");
    // wf_increment 1.9999999999999998e-05 s: 50 kHz within float rounding.
    assert!((c["rate_hz"].as_f64().unwrap() - 50_000.0).abs() < 1e-6);
    assert_eq!(c["scaling"], serde_json::json!(["DAQmx", "Linear"]));
}

#[test]
fn truncated_file_warns_and_bad_file_is_one_line() {
    let o = run(&["inspect", &real("built/tdms_file__test_read_channel_data__incomplete_last_segment.tdms")]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("warning: byte 254: the last segment is incomplete"), "{text}");
    assert!(text.contains("\"channel1\": 6 x i32"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("junk.tdms");
    std::fs::write(&p, b"not a tdms file at all, just words").unwrap();
    let o = run(&["inspect", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("not a TDMS file"), "{err}");
}

#[test]
fn csv_columns_rows_and_rate() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.csv");
    std::fs::write(&p, "t_s,az_g,note\n0,1,a\n0.001,2,b\n0.002,3,c\n").unwrap();
    let o = run(&["inspect", "--json", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cols = v["groups"][0]["channels"].as_array().unwrap();
    assert_eq!(cols.len(), 3);
    assert_eq!(cols[1]["count"], 3);
    assert_eq!(cols[1]["data_type"], "number");
    assert_eq!(cols[2]["data_type"], "text");
    assert!((cols[0]["rate_hz"].as_f64().unwrap() - 1000.0).abs() < 1e-6);
    assert_eq!(cols[0]["time_span_s"], serde_json::json!([0.0, 0.002]));
}

#[test]
fn parquet_columns_rows_and_rate() {
    // pd_tchan.parquet (written by pandas): 2000 rows at 10 kHz from t = 0.25 s.
    let p: PathBuf =
        [env!("CARGO_MANIFEST_DIR"), "..", "slipsense", "tests", "data", "pd_tchan.parquet"].iter().collect();
    let o = run(&["inspect", "--json", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "parquet");
    let cols = v["groups"][0]["channels"].as_array().unwrap();
    assert_eq!(cols[0]["name"], "t_s");
    assert!(cols.iter().all(|c| c["count"] == 2000));
    assert!((cols[0]["rate_hz"].as_f64().unwrap() - 10_000.0).abs() < 1e-3);
    assert_eq!(cols[0]["time_span_s"][0], 0.25);
}
