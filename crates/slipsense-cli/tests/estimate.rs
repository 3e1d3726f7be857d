//! `slipsense estimate` as a user runs it (issue 7, "Deliver 2"): from a recording file, and from
//! CSV rows on stdin, with a bad row that stops the stream (`--on-error stop`, the default) or is
//! skipped with a warning (`--on-error skip`); never a panic.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
}

fn run(args: &[&str]) -> Output {
    let o = bin().args(args).output().expect("run slipsense");
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// One run at 60 km/h of 40 revolutions, simulated, pre-processed and an RF model trained on it.
fn campaign(dir: &Path) {
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        "[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nmu = 1.0\nrevolutions_per_run = 40\n\
         programme = { kind = \"steps\", levels = [-0.02, 0.02] }\n",
    )
    .unwrap();
    let d = |p: &str| dir.join(p).to_string_lossy().into_owned();
    run(&["simulate", "--plan", &d("plan.toml"), "--out", &d("camp")]);
    run(&["preprocess", &d("camp"), "--out", &d("s.csv")]);
    run(&["train", "--samples", &d("s.csv"), "--model", "rf", "--set", "trees=20", "--out", &d("m.json")]);
}

/// `estimate` with `input` on stdin.
fn estimate_stdin(dir: &Path, input: &str, extra: &[&str]) -> Output {
    let model = dir.join("m.json").to_string_lossy().into_owned();
    let mut child = bin()
        .args(["estimate", "--model", &model, "-"])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Written from a thread, so the child's output never waits on us; a child that stops at a
    // bad row (`--on-error stop`) closes stdin early, so a broken pipe here is expected.
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_string();
    let writer = std::thread::spawn(move || match stdin.write_all(input.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => panic!("writing stdin: {e}"),
        _ => {}
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    out
}

fn recording_csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("camp").join("ds1_60kmh_4020n.csv")).unwrap()
}

/// The data rows of `estimate`'s output that carry an estimate.
fn estimates(o: &Output) -> Vec<String> {
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some("run,revolution,t_s,omega_rad_s,slip_pred,spread,flag"));
    lines.filter(|l| l.split(',').nth(4).is_some_and(|v| !v.is_empty())).map(str::to_string).collect()
}

#[test]
fn estimate_file_and_stdin_agree_and_bad_rows_stop_or_skip() {
    let dir = tempfile::tempdir().unwrap();
    campaign(dir.path());
    let model = dir.path().join("m.json").to_string_lossy().into_owned();
    let file = dir.path().join("camp").join("ds1_60kmh_4020n.csv").to_string_lossy().into_owned();
    let from_file = run(&["estimate", "--model", &model, &file]);
    let rows_file = estimates(&from_file);
    // 40 simulated revolutions; the first and last may be edges.
    assert!(rows_file.len() >= 36, "{} estimates", rows_file.len());
    let csv = recording_csv(dir.path());
    let from_stdin = estimate_stdin(dir.path(), &csv, &[]);
    assert!(from_stdin.status.success(), "{}", String::from_utf8_lossy(&from_stdin.stderr));
    // Same numbers; only the run name differs.
    let strip = |v: &[String]| v.iter().map(|l| l.split_once(',').unwrap().1.to_string()).collect::<Vec<_>>();
    assert_eq!(strip(&estimates(&from_stdin)), strip(&rows_file));

    // A bad row in the middle: row 5001 of the file (header is row 1).
    let mut lines: Vec<&str> = csv.lines().collect();
    lines[5000] = "0.5,not-a-number,1,2,3,0,0,0,0";
    let bad = lines.join("\n") + "\n";
    let stop = estimate_stdin(dir.path(), &bad, &[]);
    let err = String::from_utf8_lossy(&stop.stderr).into_owned();
    assert_eq!(stop.status.code(), Some(1), "{err}");
    assert!(err.contains("stdin row 5001") && err.contains("not a number"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");

    let skip = estimate_stdin(dir.path(), &bad, &["--on-error", "skip"]);
    let err = String::from_utf8_lossy(&skip.stderr).into_owned();
    assert!(skip.status.success(), "{err}");
    assert!(err.contains("warning: stdin row 5001"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // The skipped row leaves a step of 2 dt, a gap (gap_factor 1.5): the revolutions whose span
    // touches it are skipped, and the stream goes on after it.
    let rows_skip = estimates(&skip);
    assert!(rows_skip.len() + 3 >= rows_file.len(), "{} of {}", rows_skip.len(), rows_file.len());
}

#[test]
fn stdin_in_another_dialect_gives_the_same_estimates() {
    // Issue 9: the [csv] dialect reaches estimate's stdin as it reaches a file: semicolons, a
    // decimal comma, a comment block and a units row are sniffed, or set by --delimiter.
    let dir = tempfile::tempdir().unwrap();
    campaign(dir.path());
    let csv = recording_csv(dir.path());
    let plain = estimate_stdin(dir.path(), &csv, &[]);
    assert!(plain.status.success(), "{}", String::from_utf8_lossy(&plain.stderr));
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let units = header.split(',').map(|h| format!("[{}]", h.rsplit('_').next().unwrap())).collect::<Vec<_>>();
    let mut euro = format!("# logged by a DAQ\n# rate 10 kHz\n{}\n{}\n", header.replace(',', ";"), units.join(";"));
    for l in lines {
        euro.push_str(&l.replace(',', ";").replace('.', ","));
        euro.push('\n');
    }
    for extra in [&[][..], &["--delimiter", ";", "--decimal", ","][..]] {
        let o = estimate_stdin(dir.path(), &euro, extra);
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(estimates(&o), estimates(&plain), "{extra:?}");
    }
    // A wrong delimiter forced on it says what it used.
    let o = estimate_stdin(dir.path(), &euro, &["--delimiter", ","]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("delimiter"), "{err}");
}
