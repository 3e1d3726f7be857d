//! The tables `slipsense evaluate` writes, as a reader sees them: a fit that stopped at its step
//! limit is marked in `table2.csv` (`stop`, `steps`) and `table2.md` (the mark and its legend),
//! overrides of the paper's hyperparameters are named, and 1 and 2 threads give the same tables.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use slipsense::learn::model::RegressorKind;
use slipsense::report::paper;
use slipsense::samples::InputSet;

fn run_with_threads(threads: Option<usize>, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_slipsense"));
    c.args(args);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    c.output().expect("run slipsense")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small campaign of data sets 1-3 (one load, `speeds` belt speeds, `revs` revolutions per
/// run), simulated with the default seed and pre-processed into `dir/samples.csv`.
fn campaign(dir: &Path, speeds: &str, revs: usize) -> PathBuf {
    let mut plan = String::new();
    for id in 1..=3 {
        plan.push_str(&format!(
            "[[dataset]]\nid = {id}\nspeeds_kmh = [{speeds}]\nloads_n = [4020.0]\nrevolutions_per_run = {revs}\n\
             programme = {{ kind = \"triangle\", amplitude = 0.0{id}, periods = 1.0 }}\n"
        ));
    }
    std::fs::write(dir.join("plan.toml"), plan).unwrap();
    let camp = dir.join("camp");
    ok(&run_with_threads(None, &["simulate", "--plan", s(&dir.join("plan.toml")), "--out", s(&camp)]));
    let samples = dir.join("samples.csv");
    ok(&run_with_threads(None, &["preprocess", s(&camp), "--out", s(&samples)]));
    samples
}

/// The data rows of a CSV as (header name -> value) maps.
fn csv_rows(text: &str) -> Vec<Vec<(String, String)>> {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            // The inputs column is quoted and may hold commas.
            let mut cells = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            for ch in l.chars() {
                match ch {
                    '"' => quoted = !quoted,
                    ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            cells.push(cur);
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

fn get<'a>(row: &'a [(String, String)], key: &str) -> &'a str {
    row.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()).unwrap_or_else(|| panic!("no column {key}"))
}

/// The markdown table's body cells of the ANN rows, per data set.
fn ann_cells(md: &str) -> Vec<String> {
    md.lines().filter(|l| l.contains("| ANN |")).map(String::from).collect()
}

#[test]
fn stepmax_10_is_marked_in_table2_csv_and_md_and_a_converged_fit_is_not() {
    let d = tempfile::tempdir().unwrap();
    let samples = campaign(d.path(), "60.0", 40);
    let evaluate = |out: &Path, set: &str| {
        ok(&run_with_threads(
            None,
            &[
                "evaluate",
                "--samples",
                s(&samples),
                "--inputs",
                "az",
                "--regressor",
                "ann",
                "--set",
                set,
                "--out",
                s(out),
            ],
        ))
    };
    let capped = d.path().join("capped");
    let summary = evaluate(&capped, "ann.stepmax=10");
    assert!(summary.starts_with("4 table2 fits (4 at their step limit)"), "{summary}");
    let csv = std::fs::read_to_string(capped.join("table2.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    // The columns of before, in their order, with how the fit stopped and its steps.
    assert_eq!(
        header,
        "dataset,inputs,regressor,n_train,n_test,nrms_pct,rmse_pp,nrms_sd_pct,nrms_rms_pct,stop,steps,seed,seconds,\
         paper_nrms_pct"
    );
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 4, "one ANN az fit per data set: {csv}");
    for r in &rows {
        assert_eq!(get(r, "regressor"), "ann");
        // Nine weight updates (R's stepmax counting) cannot meet max |gradient| < 0.01 here.
        assert_eq!(get(r, "stop"), "maxsteps", "{csv}");
        assert_eq!(get(r, "steps"), "9", "{csv}");
    }
    let md = std::fs::read_to_string(capped.join("table2.md")).unwrap();
    let cells = ann_cells(&md);
    assert_eq!(cells.len(), 4, "{md}");
    for (d, line) in cells.iter().enumerate() {
        // The az column (the last) has our value, the paper's labelled, the steps and the mark.
        let paper = paper::table2(d as u8 + 1, RegressorKind::Ann, InputSet::Az).unwrap();
        let az = line.trim_end_matches('|').rsplit('|').next().unwrap().trim();
        assert!(az.ends_with(&format!("(paper: {paper:.2}) · 9 steps†")), "{line}");
    }
    assert!(md.contains("† marks a fit that stopped at its step limit"), "the legend: {md}");
    assert!(md.contains("Here 4 of 4 fits."), "{md}");
    assert!(md.contains("NOT the paper's: ann.stepmax=10"), "the override is named: {md}");

    // A threshold that the first step meets: converged, no mark, and the legend counts none.
    let loose = d.path().join("loose");
    evaluate(&loose, "ann.threshold=1e6");
    let rows = csv_rows(&std::fs::read_to_string(loose.join("table2.csv")).unwrap());
    assert!(rows.iter().all(|r| get(r, "stop") == "converged"), "{rows:?}");
    let md = std::fs::read_to_string(loose.join("table2.md")).unwrap();
    let cells = ann_cells(&md);
    assert_eq!(cells.len(), 4, "{md}");
    assert!(cells.iter().all(|l| l.contains(" steps |") && !l.contains('†')), "{md}");
    assert!(md.contains("Here 0 of 4 fits."), "{md}");
}

#[test]
fn evaluate_set_refuses_a_key_no_regressor_has_and_an_unknown_regressor() {
    let d = tempfile::tempdir().unwrap();
    let samples = d.path().join("none.csv"); // never read: the settings are checked first
    for (set, needle) in [("nosuch=1", "unknown hyperparameter nosuch"), ("cnn.trees=5", "unknown regressor cnn")] {
        let o = run_with_threads(None, &["evaluate", "--samples", s(&samples), "--set", set, "--out", s(d.path())]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{needle} in {err}");
    }
}

/// table2.csv or cv10.csv without its `seconds` column (wall time is not a result).
fn without_seconds(text: &str) -> Vec<Vec<(String, String)>> {
    csv_rows(text).into_iter().map(|r| r.into_iter().filter(|(k, _)| k != "seconds").collect()).collect()
}

#[test]
fn one_and_two_threads_give_the_same_tables() {
    let d = tempfile::tempdir().unwrap();
    // 3 x 2 runs x 170 revolutions: Data Set 4 trains on about 700 rows, so that with the 60
    // inputs of ax,ay,az the GBM's split search runs on both threads.
    let samples = campaign(d.path(), "30.0, 60.0", 170);
    let mut tables = Vec::new();
    for threads in [1, 2] {
        let out = d.path().join(format!("t{threads}"));
        for (protocol, inputs) in [("table2", "paper"), ("cv10", "ax,ay,az")] {
            ok(&run_with_threads(
                Some(threads),
                &[
                    "evaluate",
                    "--samples",
                    s(&samples),
                    "--protocol",
                    protocol,
                    "--inputs",
                    inputs,
                    "--set",
                    "gbm.trees=200",
                    "--set",
                    "ann.stepmax=300",
                    "--out",
                    s(&out),
                ],
            ));
        }
        let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
        tables.push((without_seconds(&read("table2.csv")), read("table2.md"), without_seconds(&read("cv10.csv"))));
    }
    let (one, two) = (&tables[0], &tables[1]);
    assert_eq!(one.0.len(), 64);
    assert_eq!(one.2.len(), 40);
    assert_eq!(one.0, two.0, "table2.csv");
    assert_eq!(one.1, two.1, "table2.md");
    assert_eq!(one.2, two.2, "cv10.csv");
}
