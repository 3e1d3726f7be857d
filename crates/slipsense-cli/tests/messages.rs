//! Issue 10, cause 13 and Deliver 6: every message is one line, control bytes from the input are
//! escaped, huge numbers are in exponent form, and a usage error is one line with exit status 1
//! (README, "Exit status and messages"). Each test failed on the main of 2026-12-17, except
//! `help_and_version_print_on_stdout_with_status_0`, which guards what the usage change keeps.

use std::path::Path;
use std::process::{Command, Output};

fn slipsense(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slipsense")).args(args).current_dir(dir).output().unwrap()
}

/// The single stderr line of a failed run: status 1, one line, no control byte but its newline.
fn one_error_line(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.ends_with('\n') && err.lines().count() == 1, "not one line: {err:?}");
    let line = err.trim_end_matches('\n').to_string();
    assert!(!line.chars().any(char::is_control), "a control character: {line:?}");
    assert!(line.starts_with("slipsense: "), "{line}");
    line
}

#[test]
fn a_usage_error_is_one_line_with_status_1() {
    let d = tempfile::tempdir().unwrap();
    let line = one_error_line(&slipsense(&["train", "--regressor", "rf"], d.path()));
    assert_eq!(line, "slipsense: error: unexpected argument '--regressor' found (see slipsense --help)");
    let line = one_error_line(&slipsense(&["train", "--samples", "s.csv"], d.path()));
    assert!(line.contains("--model <MODEL> --out <OUT>") && line.ends_with("(see slipsense --help)"), "{line}");
    let line = one_error_line(&slipsense(&[], d.path()));
    assert_eq!(line, "slipsense: error: no command given (see slipsense --help)");
    let line = one_error_line(&slipsense(&["simulat\r"], d.path()));
    assert!(line.contains("'simulat\\r'"), "{line}");
}

#[test]
fn help_and_version_print_on_stdout_with_status_0() {
    let d = tempfile::tempdir().unwrap();
    let o = slipsense(&["--version"], d.path());
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("slipsense "));
    let o = slipsense(&["train", "--help"], d.path());
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("Usage: slipsense train"));
}

#[test]
fn control_bytes_of_a_recording_cell_are_escaped() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("r.csv"), "t_s,ax_g,ay_g,az_g\n0,1,2,3\n0.1,1\x0b\r\0,2,3\n").unwrap();
    let line = one_error_line(&slipsense(&["preprocess", "r.csv", "--out", "s.csv"], d.path()));
    assert!(line.contains("1\\x0b\\r\\0"), "{line}");
}

#[test]
fn control_bytes_of_a_samples_cell_and_a_manifest_file_are_escaped() {
    let d = tempfile::tempdir().unwrap();
    let mut header = vec!["run", "dataset", "revolution", "t_s", "omega_rad_s", "vx_kmh", "fz_n", "slip", "fx_n"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    for axis in ["ax", "ay", "az"] {
        header.extend((0..20).map(|k| format!("{axis}_{k:02}")));
    }
    let mut row = vec!["r".to_string(), "1".into(), "0".into(), "1\x0b2".into()];
    row.resize(header.len(), "1".into());
    std::fs::write(d.path().join("s.csv"), format!("{}\n{}\n", header.join(","), row.join(","))).unwrap();
    let line =
        one_error_line(&slipsense(&["train", "--samples", "s.csv", "--model", "rf", "--out", "m.json"], d.path()));
    assert!(line.contains("column t_s: \"1\\x0b2\""), "{line}");

    std::fs::create_dir(d.path().join("camp")).unwrap();
    let manifest = "[[run]]\nfile = \"a\\u000bb\\rc.csv\"\ndataset = 4\nvx_kmh = 60.0\nfz_n = 4020.0\n";
    std::fs::write(d.path().join("camp/manifest.toml"), manifest).unwrap();
    let line = one_error_line(&slipsense(&["preprocess", "camp", "--out", "s2.csv"], d.path()));
    assert!(line.contains("a\\x0bb\\rc.csv: dataset 4"), "{line}");
}

#[test]
fn huge_numbers_from_the_input_are_in_exponent_form() {
    let d = tempfile::tempdir().unwrap();
    let plan = "[[dataset]]\nid = 1\nspeeds_kmh = [1e308]\nloads_n = [4020.0]\nrevolutions = 1\n\
                programme = { kind = \"constant\", slip = 0.01 }\n";
    std::fs::write(d.path().join("p.toml"), plan).unwrap();
    let line = one_error_line(&slipsense(&["simulate", "--plan", "p.toml", "--out", "camp"], d.path()));
    assert!(line.ends_with("plan: dataset[0].speeds_kmh = 1e308: expected a number in (0, 400]"), "{line}");
    let plan = plan.replace("[1e308]", "[60.0]").replace("slip = 0.01", "slip = -1e300");
    std::fs::write(d.path().join("p.toml"), plan).unwrap();
    let line = one_error_line(&slipsense(&["simulate", "--plan", "p.toml", "--out", "camp"], d.path()));
    assert!(line.ends_with("dataset[0].programme.slip = -1e300: expected a number in [-0.5, 0.5]"), "{line}");
}

#[test]
fn a_reader_error_names_the_file_once_in_every_command() {
    // A recording without az_g: each command that reads it names the file once (convert named
    // it twice before).
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("r.csv"), "t_s,ax_g\n0,1\n0.0001,2\n").unwrap();
    for args in [
        &["preprocess", "r.csv", "--out", "s.csv"][..],
        &["convert", "r.csv", "--out", "c.csv"][..],
        &["analyze", "r.csv", "--out", "a"][..],
    ] {
        let line = one_error_line(&slipsense(args, d.path()));
        assert_eq!(line.matches("r.csv").count(), 1, "{args:?}: {line}");
        assert!(line.contains("missing channel az_g"), "{args:?}: {line}");
    }
}
