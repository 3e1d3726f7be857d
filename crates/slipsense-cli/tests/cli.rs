//! The `slipsense` binary as a user runs it: each test runs the real binary in a temp dir.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run slipsense")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failed command: status 1, exactly one line on stderr that contains `needle`, no panic.
fn assert_fails_with(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "status; stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {err}");
    assert!(lines[0].starts_with("slipsense: error:"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{err}");
    assert!(err.to_lowercase().contains(&needle.to_lowercase()), "expected {needle:?} in: {err}");
}

/// A small but valid recording: 60 km/h-like az with a dip once per revolution, encoder angle.
fn synthetic_csv(rows: usize) -> String {
    let fs = 10_000.0;
    let omega = 50.0_f64; // rad/s
    let mut s = String::from("t_s,ax_g,ay_g,az_g,angle_deg,slip\n");
    for i in 0..rows {
        let t = i as f64 / fs;
        let ang = (omega * t).to_degrees() % 360.0;
        let rel = ((ang - 180.0 + 540.0) % 360.0) - 180.0; // patch centred at encoder 180 deg
        let dip = if rel.abs() < 10.0 {
            1.0
        } else if rel.abs() < 14.0 {
            1.0 - (rel.abs() - 10.0) / 4.0
        } else {
            0.0
        };
        let az = 85.0 * (1.0 - dip);
        let ax = 5.0 * rel.to_radians().sin() * dip;
        s.push_str(&format!("{t},{ax},0.1,{az},{ang},0.01\n"));
    }
    s
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

fn write(dir: &Path, name: &str, body: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn preprocess_fails(dir: &Path, input: &Path, needle: &str) {
    let out = dir.join("samples.csv");
    let o = run(&["preprocess", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_fails_with(&o, needle);
    assert!(!out.exists(), "no output file may be left behind");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temp files left: {leftovers:?}");
}

#[test]
fn truncated_csv_is_one_line_error() {
    let d = tmp();
    let full = synthetic_csv(20_000);
    let cut = &full[..full.len() - 7]; // cut mid-row
    let p = write(d.path(), "rec.csv", cut.as_bytes());
    preprocess_fails(d.path(), &p, "rec.csv");
}

#[test]
fn nan_value_is_one_line_error_naming_the_channel() {
    let d = tmp();
    let mut text = synthetic_csv(20_000);
    let at = text.match_indices('\n').nth(500).unwrap().0 + 1;
    let end = at + text[at..].find(',').unwrap();
    text.replace_range(at..end, "NaN");
    let p = write(d.path(), "rec.csv", text.as_bytes());
    preprocess_fails(d.path(), &p, "t_s");
}

#[test]
fn nan_in_az_names_az() {
    let d = tmp();
    let text = synthetic_csv(20_000);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[300].split(',').map(String::from).collect();
    f[3] = "nan".into();
    lines[300] = f.join(",");
    let p = write(d.path(), "rec.csv", (lines.join("\n") + "\n").as_bytes());
    preprocess_fails(d.path(), &p, "az_g");
}

#[test]
fn missing_az_channel_is_named() {
    let d = tmp();
    let text = synthetic_csv(20_000).replace("az_g", "other");
    let p = write(d.path(), "rec.csv", text.as_bytes());
    preprocess_fails(d.path(), &p, "az_g");
}

#[test]
fn time_running_backwards_is_named() {
    let d = tmp();
    let text = synthetic_csv(20_000);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines.swap(1000, 1001);
    let p = write(d.path(), "rec.csv", (lines.join("\n") + "\n").as_bytes());
    preprocess_fails(d.path(), &p, "time");
}

#[test]
fn empty_file_is_an_error() {
    let d = tmp();
    let p = write(d.path(), "rec.csv", b"");
    preprocess_fails(d.path(), &p, "empty");
}

#[test]
fn header_only_file_is_an_error() {
    let d = tmp();
    let p = write(d.path(), "rec.csv", b"t_s,ax_g,ay_g,az_g\n");
    preprocess_fails(d.path(), &p, "empty");
}

#[test]
fn garbage_tdms_is_an_error() {
    let d = tmp();
    let bytes: Vec<u8> = (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    let p = write(d.path(), "rec.tdms", &bytes);
    preprocess_fails(d.path(), &p, "rec.tdms");
}

#[test]
fn recording_shorter_than_one_revolution_is_an_error() {
    let d = tmp();
    // 50 rad/s: one revolution is ~1257 samples at 10 kHz; give 900.
    let p = write(d.path(), "rec.csv", synthetic_csv(900).as_bytes());
    preprocess_fails(d.path(), &p, "revolution");
}

#[test]
fn failed_run_keeps_a_good_existing_output() {
    let d = tmp();
    let out = d.path().join("samples.csv");
    std::fs::write(&out, b"precious").unwrap();
    let p = write(d.path(), "rec.csv", b"");
    let o = run(&["preprocess", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
}

#[test]
fn unknown_set_key_lists_the_valid_ones() {
    let d = tmp();
    let samples = write(d.path(), "s.csv", b"run\n");
    let model = d.path().join("m.json");
    let o = run(&[
        "train",
        "--samples",
        samples.to_str().unwrap(),
        "--model",
        "gbm",
        "--set",
        "depth=3",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_fails_with(&o, "trees");
    assert!(!model.exists());
}

#[test]
fn model_file_of_another_version_is_refused() {
    let d = tmp();
    let model = write(d.path(), "m.json", br#"{"format_version": 999, "regressor": "gbm"}"#);
    let samples = write(d.path(), "s.csv", b"run\n");
    let out = d.path().join("p.csv");
    let o = run(&[
        "predict",
        "--model",
        model.to_str().unwrap(),
        "--samples",
        samples.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_fails_with(&o, "version 999");
    assert!(!out.exists());
}

/// A tiny campaign (2 speeds, 1 load, 30 revolutions per run) pre-processed with and without
/// the feature columns.
fn tiny_campaign(d: &Path) -> (PathBuf, PathBuf) {
    let plan = write(
        d,
        "plan.toml",
        b"[[dataset]]\nid = 1\nspeeds_kmh = [30.0, 60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 30\n\
          programme = { kind = \"triangle\", amplitude = 0.03, periods = 1.0 }\n",
    );
    let camp = d.join("camp");
    let o = run(&["simulate", "--plan", plan.to_str().unwrap(), "--out", camp.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (with, without) = (d.join("f.csv"), d.join("s.csv"));
    let o = run(&["preprocess", camp.to_str().unwrap(), "--features", "--out", with.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["preprocess", camp.to_str().unwrap(), "--out", without.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    (with, without)
}

#[test]
fn evaluate_loso_writes_per_fold_and_pooled_rows_and_refuses_missing_feature_columns() {
    let d = tmp();
    let (with, without) = tiny_campaign(d.path());
    let out = d.path().join("eval");
    let o = run(&[
        "evaluate",
        "--samples",
        with.to_str().unwrap(),
        "--protocol",
        "loso",
        "--inputs",
        "omega",
        "--inputs",
        "features",
        "--regressor",
        "rf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("loso.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    for c in ["held_out", "inputs", "regressor", "n_train", "n_test", "nrms_pct", "rmse_pp", "coverage"] {
        assert!(header.split(',').any(|h| h == c), "{c} in {header}");
    }
    let rows: Vec<&str> = lines.collect();
    // Two input sets x (two speeds + pooled).
    assert_eq!(rows.len(), 6, "{csv}");
    assert_eq!(rows.iter().filter(|r| r.starts_with("\"pooled\"")).count(), 2);
    assert!(rows.iter().any(|r| r.starts_with("\"30 km/h\"")) && rows.iter().any(|r| r.starts_with("\"60 km/h\"")));
    assert!(out.join("loso.md").exists());
    // Named explicitly, an input set whose columns the samples lack is refused, naming the column.
    let o = run(&[
        "evaluate",
        "--samples",
        without.to_str().unwrap(),
        "--protocol",
        "loso",
        "--inputs",
        "features",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_fails_with(&o, "z_min");
    let o = run(&[
        "evaluate",
        "--samples",
        with.to_str().unwrap(),
        "--protocol",
        "holdout",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_fails_with(&o, "--test");
}
