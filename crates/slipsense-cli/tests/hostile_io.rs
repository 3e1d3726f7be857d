//! Issue 10, cause 9: a failed write to stdout or stderr exits 1, quietly on a closed pipe, never
//! with a panic (101, "internal error") or an abort (134).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../slipsense/tests/data/hostile").join(name)
}

/// `slipsense predict` on the committed model and samples, writing predictions into `dir`.
fn predict(dir: &Path, model: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_slipsense"));
    c.arg("predict")
        .arg("--model")
        .arg(data(model))
        .arg("--samples")
        .arg(data("samples_53.parquet"))
        .arg("--out")
        .arg(dir.join("p.csv"));
    c
}

fn full() -> std::fs::File {
    std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full")
}

#[test]
fn stdout_on_a_full_device_is_a_one_line_error_and_status_1() {
    let d = tempfile::tempdir().unwrap();
    let o = predict(d.path(), "model_rf.json").stdout(full()).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("slipsense: error: writing to stdout:") && !err.contains("internal error"), "{err}");
}

#[test]
fn stdout_into_a_closed_pipe_is_status_1_and_quiet() {
    let d = tempfile::tempdir().unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader); // as `| head -0`: the reader has gone before the summary is written
    let o = predict(d.path(), "model_rf.json").stdout(writer).stderr(Stdio::piped()).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn stderr_on_a_full_device_is_status_1_not_an_abort() {
    let d = tempfile::tempdir().unwrap();
    // fails (no such model), and its error line cannot be written
    let o = predict(d.path(), "no_such_model.json").stderr(full()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    // succeeds, but a stderr line it writes is lost: still status 1
    let o = Command::new(env!("CARGO_BIN_EXE_slipsense"))
        .args(["train", "--model", "rf", "--set", "trees=2", "--samples"])
        .arg(data("samples_53.parquet"))
        .arg("--out")
        .arg(d.path().join("m.json"))
        .stderr(full())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stdout));
}
