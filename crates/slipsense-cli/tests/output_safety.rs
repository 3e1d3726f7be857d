//! Issue 10, cause 8 and 12 (Deliver 5): a failed or killed run leaves its output as it was.
//!
//! - `simulate` into an existing campaign that fails late (a write refused by the file-size
//!   limit, after other recordings were written) or is killed mid-write (SIGTERM once its
//!   temporary folder holds recordings) leaves the campaign byte-identical, with no temporary.
//! - A failed `evaluate` creates no folder.
//! - `--out` on a symlink replaces the link's target; `--out -` writes to stdout; `--out` equal
//!   to an input is refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SMALL: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [30.0, 60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 12\n\
                     programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n";

/// Two short runs and one long one: the long one is written well after the short ones.
const LATE: &str = "[[dataset]]\nid = 1\nspeeds_kmh = [30.0, 60.0]\nloads_n = [4020.0]\nrevolutions_per_run = 12\n\
                    programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n[[dataset]]\nid = 2\nspeeds_kmh = [30.0]\nloads_n = [5360.0]\nrevolutions_per_run = 400\n\
                    programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slipsense"))
}

/// Every file under `dir` (relative path -> bytes), and the names of the folder's siblings.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().display().to_string(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// A campaign of the small plan in `root/camp`, and the plan files.
fn campaign(root: &Path) -> (PathBuf, PathBuf) {
    std::fs::write(root.join("small.toml"), SMALL).unwrap();
    std::fs::write(root.join("late.toml"), LATE).unwrap();
    let camp = root.join("camp");
    let o = bin().arg("simulate").arg("--plan").arg(root.join("small.toml")).arg("--out").arg(&camp).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (camp, root.join("late.toml"))
}

#[test]
fn simulate_that_fails_late_leaves_the_campaign_byte_identical() {
    let root = tempfile::tempdir().unwrap();
    let (camp, late) = campaign(root.path());
    let before = snapshot(&camp);
    let biggest = before.values().map(Vec::len).max().unwrap();
    // A file-size limit that the short runs' recordings fit and the long run's does not; SIGXFSZ
    // ignored, so the write fails with EFBIG instead of killing the process.
    let limit_kib = biggest / 1024 * 3;
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -f {limit_kib}; trap '' XFSZ; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_slipsense"))
        .args(["simulate", "--seed", "7", "--plan"])
        .arg(&late)
        .arg("--out")
        .arg(&camp)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("slipsense: error:") && err.contains("ds2_30kmh_5360n"), "{err}");
    assert_eq!(snapshot(&camp), before, "the campaign changed");
    assert_eq!(names(root.path()), ["camp", "late.toml", "small.toml"], "a temporary was left");
}

#[test]
fn simulate_killed_mid_write_leaves_the_campaign_byte_identical() {
    let root = tempfile::tempdir().unwrap();
    let (camp, late) = campaign(root.path());
    let before = snapshot(&camp);
    let mut child = bin()
        .args(["simulate", "--seed", "7", "--plan"])
        .arg(&late)
        .arg("--out")
        .arg(&camp)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the temporary folder holds a recording (the short runs are written first).
    let t0 = Instant::now();
    let work = loop {
        let tmp = names(root.path()).into_iter().find(|n| n.starts_with(".camp.") && n.ends_with(".tmp.d"));
        if let Some(w) = tmp.map(|n| root.path().join(n)) {
            if std::fs::read_dir(&w).map(|d| d.count()).unwrap_or(0) > 0 {
                break w;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no temporary folder appeared");
        assert!(child.try_wait().unwrap().is_none(), "simulate ended before it could be killed");
        std::thread::sleep(Duration::from_millis(2));
    };
    let status = Command::new("kill").arg("-TERM").arg(child.id().to_string()).status().unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(128 + 15), "{err}");
    assert!(err.contains("interrupted by signal 15"), "{err}");
    assert!(!work.exists(), "the temporary folder was left");
    assert_eq!(snapshot(&camp), before, "the campaign changed");
    assert_eq!(names(root.path()), ["camp", "late.toml", "small.toml"]);
}

#[test]
fn a_failed_evaluate_creates_no_folder() {
    let root = tempfile::tempdir().unwrap();
    let samples = root.path().join("s.csv");
    std::fs::write(&samples, "run,dataset,revolution\n").unwrap();
    let out = root.path().join("eval");
    let o = bin().args(["evaluate", "--samples"]).arg(&samples).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(!out.exists());
    assert_eq!(names(root.path()), ["s.csv"]);
}

/// The campaign's samples in `root/s.csv`.
fn samples(root: &Path) -> PathBuf {
    let (camp, _) = campaign(root);
    let s = root.join("s.csv");
    let o = bin().arg("preprocess").arg(&camp).arg("--out").arg(&s).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    s
}

#[test]
fn out_on_a_symlink_replaces_its_target_and_keeps_the_link() {
    let root = tempfile::tempdir().unwrap();
    let s = samples(root.path());
    let real = root.path().join("model_real.json");
    std::fs::write(&real, "old").unwrap();
    let link = root.path().join("model.json");
    std::os::unix::fs::symlink("model_real.json", &link).unwrap();
    let o = bin()
        .args(["train", "--model", "rf", "--set", "trees=3", "--samples"])
        .arg(&s)
        .arg("--out")
        .arg(&link)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&real).unwrap().starts_with('{'));
}

#[test]
fn out_dash_is_stdout_and_out_equal_to_an_input_is_refused() {
    let root = tempfile::tempdir().unwrap();
    let s = samples(root.path());
    let model = root.path().join("m.json");
    let o = bin()
        .args(["train", "--model", "rf", "--set", "trees=3", "--samples"])
        .arg(&s)
        .arg("--out")
        .arg(&model)
        .output();
    assert!(o.unwrap().status.success());

    // predictions on stdout: the CSV there, the summary on stderr
    let o = bin().arg("predict").arg("--model").arg(&model).arg("--samples").arg(&s).args(["--out", "-"]).output();
    let o = o.unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = String::from_utf8(o.stdout).unwrap();
    assert!(csv.starts_with("run,dataset,revolution,t_s,slip,slip_pred\n"), "{csv}");
    assert_eq!(csv.lines().count(), 1 + 24, "{csv}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("24 predictions"));

    // samples on stdout are the CSV that a file would hold (without the sidecar)
    let camp = root.path().join("camp");
    let o = bin().arg("preprocess").arg(&camp).args(["--out", "-"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.stdout, std::fs::read(&s).unwrap());

    // the output is an input: refused, and the input is intact
    let before = std::fs::read(&s).unwrap();
    let o = bin().arg("predict").arg("--model").arg(&model).arg("--samples").arg(&s).arg("--out").arg(&s).output();
    let o = o.unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("is the input") && err.lines().count() == 1, "{err}");
    assert_eq!(std::fs::read(&s).unwrap(), before);
    // a recording inside the campaign folder given as input
    let rec = camp.join("ds1_30kmh_4020n.csv");
    let before = std::fs::read(&rec).unwrap();
    let o = bin().arg("preprocess").arg(&camp).arg("--out").arg(&rec).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(&rec).unwrap(), before);
}

#[test]
fn a_plan_id_that_the_plan_accepts_the_manifest_accepts_too() {
    // issue 10, cause 8: data set 255 passed the plan check, then failed at the manifest after
    // the recordings were written
    let root = tempfile::tempdir().unwrap();
    let plan = root.path().join("p.toml");
    std::fs::write(&plan, SMALL.replace("id = 1", "id = 255")).unwrap();
    let camp = root.path().join("camp");
    let o = bin().arg("simulate").arg("--plan").arg(&plan).arg("--out").arg(&camp).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = root.path().join("s.csv");
    let o = bin().arg("preprocess").arg(&camp).arg("--out").arg(&s).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&s).unwrap().lines().nth(1).unwrap().starts_with("ds255_30kmh_4020n,255,"));
}

#[test]
fn a_plan_too_big_for_memory_is_refused_before_anything_is_written() {
    let root = tempfile::tempdir().unwrap();
    let plan = root.path().join("p.toml");
    std::fs::write(&plan, SMALL.replace("speeds_kmh = [30.0, 60.0]", "speeds_kmh = [1e-9]")).unwrap();
    let camp = root.path().join("camp");
    let o = bin().arg("simulate").arg("--plan").arg(&plan).arg("--out").arg(&camp).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("of memory") && err.contains("nothing was simulated"), "{err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("slipsense: error")).count(), 1, "{err}");
    assert!(!camp.exists());
}
