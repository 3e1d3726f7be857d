//! Issue 9, Deliver 1: a TDMS recording whose last segment was cut (power loss) keeps every
//! complete chunk, and `preprocess` says how much was lost, on stderr, with exit 0. So do
//! `convert`, `analyze` and `estimate`, which read recordings too.

use std::process::Command;

const PLAN: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 20\n\
                    programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
}

#[test]
fn a_cut_tdms_file_is_read_with_a_warning() {
    let root = tempfile::tempdir().unwrap();
    let plan = root.path().join("plan.toml");
    std::fs::write(&plan, PLAN).unwrap();
    let camp = root.path().join("camp");
    let o = bin().arg("simulate").arg("--plan").arg(&plan).args(["--format", "tdms", "--out"]).arg(&camp).output();
    assert!(o.unwrap().status.success());
    let rec = camp.join("ds1_60kmh_4020n.tdms");
    let whole = root.path().join("whole.csv");
    let o = bin().arg("preprocess").arg(&rec).arg("--out").arg(&whole).output().unwrap();
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("warning"));

    // cut off the last 10 % of the file: the rig group and the end of the DAQ data, whose
    // channels then end at different samples
    let bytes = std::fs::read(&rec).unwrap();
    let cut = root.path().join("cut.tdms");
    std::fs::write(&cut, &bytes[..bytes.len() * 9 / 10]).unwrap();
    let out = root.path().join("cut.csv");
    let o = bin().arg("preprocess").arg(&cut).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("slipsense: warning:")).collect();
    assert!(o.status.success(), "{err}");
    assert!(!warnings.is_empty() && warnings.iter().all(|w| w.contains("cut.tdms")), "{err}");
    assert!(warnings.iter().any(|w| w.contains("samples kept")), "{err}");
    let rows = |p: &std::path::Path| std::fs::read_to_string(p).unwrap().lines().count();
    assert!(rows(&out) < rows(&whole) && rows(&out) > 1, "{err}");

    // The same warnings from every other command that reads the recording.
    let model = root.path().join("m.json");
    let o = bin().arg("train").arg("--samples").arg(&whole).args(["--model", "rf", "--out"]).arg(&model).output();
    assert!(o.unwrap().status.success());
    let commands: [Vec<std::ffi::OsString>; 3] = [
        vec!["convert".into(), cut.clone().into(), "--out".into(), root.path().join("c.csv").into()],
        vec!["analyze".into(), cut.clone().into(), "--out".into(), root.path().join("fig").into()],
        vec!["estimate".into(), "--model".into(), model.clone().into(), cut.clone().into()],
    ];
    for args in commands {
        let o = bin().args(&args).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {e}");
        let got: Vec<&str> = e.lines().filter(|l| l.starts_with("slipsense: warning:")).collect();
        assert_eq!(got, warnings, "{args:?}");
    }
}
