//! `slipsense reproduce`: the paper end to end on the built-in campaign, with no input. One run
//! (it fits 224 models), checked for every file the issue names and for the tables' shape.

use std::process::Command;

#[test]
fn reproduce_writes_every_table_figure_and_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = Command::new(env!("CARGO_BIN_EXE_slipsense"))
        .args(["reproduce", "--out", out.to_str().unwrap(), "--seed", "7"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("seed 7"), "the seed is printed: {err}");
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains("18 recordings"), "{summary}");

    let mut names: Vec<String> =
        ["table2.csv", "table2.md", "cv10.csv", "summary.json", "index.html"].map(String::from).to_vec();
    for stem in [
        "fig19_nrms",
        "fig20_estimated_ds1",
        "fig21_estimated_ds2",
        "fig22_estimated_ds3",
        "fig23_estimated_ds4",
        "fig24_cv_boxplots",
        "fig25_cv_mean_variance",
    ] {
        names.push(format!("{stem}.svg"));
        names.push(format!("{stem}.png"));
    }
    for n in &names {
        let p = out.join(n);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{n} missing or empty");
    }

    // table2.csv: 64 headline NRMS values, each row with every metric and the paper's value.
    let t2 = std::fs::read_to_string(out.join("table2.csv")).unwrap();
    let mut lines = t2.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in
        ["dataset", "inputs", "regressor", "nrms_pct", "rmse_pp", "nrms_sd_pct", "nrms_rms_pct", "paper_nrms_pct"]
    {
        assert!(header.contains(&col), "table2.csv lacks {col}");
    }
    let rows: Vec<&str> = lines.filter(|l| !l.is_empty()).collect();
    assert_eq!(rows.len(), 64);
    let cv = std::fs::read_to_string(out.join("cv10.csv")).unwrap();
    let cv_rows = cv.lines().skip(1).filter(|l| !l.is_empty()).count();
    assert_eq!(cv_rows, 160);
    assert!(cv.lines().next().unwrap().contains("nrms_rms_pct"));

    // The paper's numbers appear beside ours, labelled, and the report is self-contained.
    let md = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(md.contains("(paper: 2.17)") && md.contains("the published value of Xu et al."), "{md}");
    // Every ANN cell gives its Rprop+ steps; the step-limit mark is explained under the table.
    let ann: Vec<&str> = md.lines().filter(|l| l.contains("| ANN |")).collect();
    assert_eq!(ann.len(), 4, "{md}");
    assert!(ann.iter().all(|l| l.matches(" steps").count() == 4), "{md}");
    assert!(
        md.contains("† marks a fit that stopped at its step limit") && md.contains("Hyperparameters: the paper's.")
    );
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 7);
    assert_eq!(json["table2"].as_array().unwrap().len(), 64);
}
