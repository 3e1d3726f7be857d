//! Issue 10, Deliver 3 and cause 11: values with physical ranges. An acceleration beyond
//! ±20 000 g is refused by default, naming the input file, the channel and the sample (before,
//! `ax_g` of 1e308 surfaced as a fault of the output file); a channel map's `[limits]` table
//! moves the limit. Slip below -1 is refused; slip above `slip_warn` (default 1) is a warning
//! on stderr, not an error. `estimate` on stdin checks each row the same way.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn slipsense(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slipsense")).args(args).current_dir(dir).output().unwrap()
}

/// The one error line of a failed run (status 1).
fn error_line(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("slipsense: error:")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{err}");
    errors[0].to_string()
}

const PLAN: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nmu = 1.0\n\
                    revolutions_per_run = 20\nprogramme = { kind = \"triangle\", amplitude = 0.04, periods = 2.0 }\n";

/// A simulated recording (CSV) in `dir`, and its path.
fn recording(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("plan.toml"), PLAN).unwrap();
    let o = slipsense(&["simulate", "--plan", "plan.toml", "--out", "camp"], dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("camp/ds1_60kmh_4020n.csv")
}

/// `src` with the cell of `column` on data row `row` (0-based) replaced by `value`, as `dst`.
fn with_cell(src: &Path, dst: &Path, column: &str, row: usize, value: &str) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let j = lines[0].split(',').position(|h| h == column).unwrap();
    let mut cells: Vec<String> = lines[row + 1].split(',').map(str::to_string).collect();
    cells[j] = value.to_string();
    lines[row + 1] = cells.join(",");
    std::fs::write(dst, lines.join("\n") + "\n").unwrap();
}

#[test]
fn an_acceleration_beyond_the_limit_is_refused_naming_the_input() {
    let d = tempfile::tempdir().unwrap();
    let rec = recording(d.path());
    for (value, shown) in [("1e308", "1e308"), ("30000", "30000"), ("-20000.5", "-20000.5")] {
        with_cell(&rec, &d.path().join("bad.csv"), "ax_g", 500, value);
        let line = error_line(&slipsense(&["preprocess", "bad.csv", "--out", "s.csv"], d.path()));
        assert!(line.contains("bad.csv: ax_g = ") && line.contains(&format!("= {shown} at sample 500")), "{line}");
        assert!(line.contains("|a| <= 20000 g") && line.contains("[limits] accel_g"), "{line}");
        assert!(!line.contains("s.csv"), "names the input, not the output: {line}");
        assert!(!d.path().join("s.csv").exists());
    }
    // Exactly at the limit is inside it.
    with_cell(&rec, &d.path().join("edge.csv"), "az_g", 500, "20000");
    let o = slipsense(&["preprocess", "edge.csv", "--out", "s.csv"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_channel_map_moves_the_acceleration_limit() {
    let d = tempfile::tempdir().unwrap();
    let rec = recording(d.path());
    with_cell(&rec, &d.path().join("high.csv"), "az_g", 700, "30000");
    std::fs::write(d.path().join("wide.toml"), "[limits]\naccel_g = 50000\n").unwrap();
    let o = slipsense(&["preprocess", "high.csv", "--channels", "wide.toml", "--out", "s.csv"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(d.path().join("narrow.toml"), "[limits]\naccel_g = 1000\n").unwrap();
    let line =
        error_line(&slipsense(&["preprocess", "high.csv", "--channels", "narrow.toml", "--out", "t.csv"], d.path()));
    // The simulated az (about 85 g away from the patch) is within 1000 g; the first value beyond is ours.
    assert!(line.contains("az_g = 30000 at sample 700") && line.contains("|a| <= 1000 g"), "{line}");
    for bad in ["accel_g = -1", "accel_g = 0", "accel_g = inf", "slip_warn = -0.5", "speed = 3"] {
        std::fs::write(d.path().join("bad.toml"), format!("[limits]\n{bad}\n")).unwrap();
        let line =
            error_line(&slipsense(&["preprocess", "high.csv", "--channels", "bad.toml", "--out", "u.csv"], d.path()));
        let key = bad.split(' ').next().unwrap();
        assert!(line.contains(key), "{bad}: {line}");
    }
}

#[test]
fn slip_below_minus_one_is_refused_and_above_the_warning_limit_is_warned_of() {
    let d = tempfile::tempdir().unwrap();
    let rec = recording(d.path());
    // Row 0 holds a rig sample (the rig's slower clock leaves most rows' slip cells empty).
    with_cell(&rec, &d.path().join("locked.csv"), "slip", 0, "-2");
    let line = error_line(&slipsense(&["preprocess", "locked.csv", "--out", "s.csv"], d.path()));
    assert!(line.contains("locked.csv: slip = -2 at sample 0") && line.contains("slip >= -1"), "{line}");

    with_cell(&rec, &d.path().join("spin.csv"), "slip", 0, "1e308");
    let o = slipsense(&["preprocess", "spin.csv", "--out", "s.csv"], d.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("slipsense: warning:")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].contains("spin.csv: slip reaches 1e308 at reference sample 0"), "{}", warnings[0]);
    // A map that expects a spinning wheel silences it.
    std::fs::write(d.path().join("spin.toml"), "[limits]\nslip_warn = 1e309\n").unwrap();
    let line =
        error_line(&slipsense(&["preprocess", "spin.csv", "--channels", "spin.toml", "--out", "t.csv"], d.path()));
    assert!(line.contains("slip_warn"), "{line}");
    std::fs::write(d.path().join("spin.toml"), "[limits]\nslip_warn = 1.7e308\n").unwrap();
    let o = slipsense(&["preprocess", "spin.csv", "--channels", "spin.toml", "--out", "t.csv"], d.path());
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("warning"));
}

#[test]
fn estimate_on_stdin_refuses_a_row_beyond_the_limit() {
    let d = tempfile::tempdir().unwrap();
    let rec = recording(d.path());
    let o = slipsense(&["preprocess", "camp", "--out", "s.csv"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = slipsense(&["train", "--samples", "s.csv", "--model", "rf", "--inputs", "az", "--out", "m.json"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    with_cell(&rec, &d.path().join("bad.csv"), "az_g", 300, "1e308");
    let input = std::fs::read(d.path().join("bad.csv")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_slipsense"))
        .args(["estimate", "--model", "m.json", "-"])
        .current_dir(d.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().unwrap();
        // The estimator may stop reading at the bad row; a closed pipe is then expected.
        let _ = stdin.write_all(&input);
    }
    let o = child.wait_with_output().unwrap();
    let line = error_line(&o);
    // Row 302: the header is row 1, data row 300 (0-based) is row 302.
    assert!(line.contains("stdin row 302: az_g = 1e308 is outside |a| <= 20000 g"), "{line}");
}
