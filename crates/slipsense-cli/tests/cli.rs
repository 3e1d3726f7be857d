//! The `slipsense` binary as a user runs it: each test runs the real binary in a temp dir.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use slipsense::learn::model::RegressorKind;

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
fn unknown_regressor_lists_the_registry_names() {
    let d = tmp();
    let samples = write(d.path(), "s.csv", b"run\n");
    let model = d.path().join("m.json");
    let o = run(&["train", "--samples", s(&samples), "--model", "xgboost", "--out", s(&model)]);
    assert_ne!(o.status.code(), Some(0));
    let names: Vec<&str> = RegressorKind::ALL.iter().map(|k| k.name()).collect();
    let want = format!("unknown regressor xgboost; valid: {}", names.join(", "));
    assert!(stderr(&o).contains(&want), "{}", stderr(&o));
    assert!(!model.exists());
    // an alias is a name too
    for k in RegressorKind::ALL {
        for alias in k.aliases() {
            let o = run(&[
                "train",
                "--samples",
                s(&samples),
                "--model",
                alias,
                "--set",
                "no_such_key=1",
                "--out",
                s(&model),
            ]);
            assert_fails_with(&o, &format!("unknown hyperparameter no_such_key for {}", k.name()));
        }
    }
}

#[test]
fn train_help_lists_every_hyperparameter_with_its_default() {
    let help = ok(&run(&["train", "--help"]));
    for k in RegressorKind::ALL {
        assert!(help.contains(&format!("{}: {}", k.name(), k.summary())), "{help}");
        for p in k.params_doc() {
            assert!(help.contains(&format!("{}={}: {}; valid: {}", p.key, p.default, p.doc, p.valid)), "{help}");
        }
    }
    let short = ok(&run(&["evaluate", "--help"]));
    assert!(short.contains(&RegressorKind::names()), "{short}");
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

fn ok(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// [`synthetic_csv`] with a small deterministic wobble on every axis, so that no channel holds
/// runs of identical values at its extremes (which pre-processing counts as clipping).
fn wobbly_csv(rows: usize) -> String {
    let text = synthetic_csv(rows);
    let mut out = String::with_capacity(text.len() + rows * 16);
    for (i, line) in text.lines().enumerate() {
        let mut f: Vec<String> = line.split(',').map(String::from).collect();
        if i > 0 {
            for (k, cell) in f.iter_mut().enumerate().skip(1).take(3) {
                let w = 1e-3 * ((i * 7919 + k * 104_729) % 97) as f64;
                *cell = (cell.parse::<f64>().unwrap() + w).to_string();
            }
        }
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

// preprocess -> train -> predict end to end; the samples record the config that made them
// (CSV sidecar, Parquet metadata), the model records its training samples' config, and predict
// refuses samples made with another, naming the setting.
#[test]
fn samples_and_models_carry_the_preprocess_config_and_predict_refuses_another() {
    let d = tmp();
    let rec = write(d.path(), "rec.csv", wobbly_csv(40_000).as_bytes());
    // The nominal condition from a manifest (a samples file needs vx_kmh and fz_n).
    let manifest = "[[run]]\nfile = \"rec.csv\"\ndataset = 1\nvx_kmh = 60.0\nfz_n = 4020.0\n";
    write(d.path(), "manifest.toml", manifest.as_bytes());
    let (csv, other) = (d.path().join("s.csv"), d.path().join("s300.parquet"));
    let line = ok(&run(&["preprocess", s(&rec), "--out", s(&csv)]));
    assert!(line.contains("1 recordings"), "{line}");
    let side: serde_json::Value = serde_json::from_slice(&std::fs::read(d.path().join("s.csv.json")).unwrap()).unwrap();
    assert_eq!(side["format_version"], 1);
    assert_eq!(side["preprocess"]["cutoff_hz"], 400.0);
    ok(&run(&["preprocess", s(&rec), "--set", "cutoff_hz=300", "--out", s(&other)]));
    assert!(!d.path().join("s300.parquet.json").exists(), "Parquet carries the config inside");

    let model = d.path().join("m.json");
    ok(&run(&["train", "--samples", s(&csv), "--model", "rf", "--set", "trees=5", "--out", s(&model)]));
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    assert_eq!(m["format_version"], 3);
    assert_eq!(m["preprocess"]["cutoff_hz"], 400.0);

    // Exported for a sensor: the core's format, and a failed export leaves the good one.
    let bin = d.path().join("m.bin");
    let line = ok(&run(&["export", "--model", s(&model), "--out", s(&bin)]));
    assert!(line.contains("rf exported for the core") && line.contains("F32"), "{line}");
    let bytes = std::fs::read(&bin).unwrap();
    assert_eq!(&bytes[..8], b"SLPSENSE");
    assert_eq!(bytes[12], 4, "f32 by default");
    let bad = write(d.path(), "bad.json", b"{\"format_version\": 3");
    assert_fails_with(&run(&["export", "--model", s(&bad), "--out", s(&bin)]), "bad.json");
    assert_eq!(std::fs::read(&bin).unwrap(), bytes);

    let pred = d.path().join("p.csv");
    let predict = |samples: &Path, model: &Path| {
        run(&["predict", "--model", s(model), "--samples", s(samples), "--out", s(&pred)])
    };
    let line = ok(&predict(&csv, &model));
    assert!(line.contains("predictions"), "{line}");
    std::fs::remove_file(&pred).unwrap();
    let o = predict(&other, &model);
    assert_fails_with(&o, "samples were made with cutoff_hz = 300, the model with cutoff_hz = 400");
    assert!(!pred.exists());

    // A version-1 model file (no config) was trained with the defaults.
    let mut v1 = m.clone();
    v1["format_version"] = serde_json::json!(1);
    v1.as_object_mut().unwrap().remove("preprocess");
    let old = write(d.path(), "v1.json", v1.to_string().as_bytes());
    ok(&predict(&csv, &old));
    assert_fails_with(&predict(&other, &old), "cutoff_hz = 300");

    // A corrupt sidecar is a one-line error naming it.
    std::fs::write(d.path().join("s.csv.json"), b"{\"format_version\": 1, \"preprocess\": {\"cutoff_hz\": ").unwrap();
    assert_fails_with(&predict(&csv, &model), "s.csv.json");
}

#[test]
fn bad_preprocess_settings_are_one_line_errors() {
    let d = tmp();
    let rec = write(d.path(), "rec.csv", synthetic_csv(20_000).as_bytes());
    let out = d.path().join("s.csv");
    for (set, needle) in [
        ("cutoff=300", "unknown pre-processing setting cutoff; valid: clip_run, cutoff_hz"),
        ("cutoff_hz=abc", "cutoff_hz = abc: not a number"),
        ("filter_order=2.5", "filter_order = 2.5"),
        ("window_half_deg=120", "window_half_deg = 120 is outside its valid range 5..=90"),
        ("cutoff_hz", "--set cutoff_hz: expected KEY=VALUE"),
    ] {
        let o = run(&["preprocess", s(&rec), "--set", set, "--out", s(&out)]);
        assert_fails_with(&o, needle);
        assert!(!out.exists());
    }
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
    // The spread table: coverage beside the mean spread and its ratio to the RMSE, per row.
    let spread = std::fs::read_to_string(out.join("loso_spread.csv")).unwrap();
    let mut lines = spread.lines();
    assert_eq!(lines.next().unwrap(), slipsense::report::results::SPREAD_HEADER);
    for line in lines.clone() {
        let v: Vec<f64> = line.rsplit(',').take(4).map(|x| x.parse().unwrap()).collect();
        let (ratio, mean_spread, coverage) = (v[1], v[2], v[3]);
        assert!((0.0..=1.0).contains(&coverage) && mean_spread > 0.0 && ratio > 0.0, "{line}");
    }
    assert_eq!(lines.count(), 6, "{spread}");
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
