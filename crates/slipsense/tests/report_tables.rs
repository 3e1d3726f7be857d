//! The tables of the `reproduce` report as a reader sees them (`report::evaluation::
//! write_reproduce`): each Table II cell with the paper's value labelled, the ANN's steps and
//! the step-limit mark on a fit that hit `stepmax`, the CV table's marks, and a run box that says
//! which fits are Table II's and which the CV's.

use slipsense::campaign::Summary;
use slipsense::eval::protocol::{cv10_jobs_for, table2_jobs_for, JobResult};
use slipsense::learn::Stop;
use slipsense::pipeline::{self, RegressorSettings};
use slipsense::report::evaluation::{write_reproduce, ReproduceInputs};
use slipsense::samples::InputSet;

mod fixture_support;
use fixture_support::samples;

/// The `<dt>` keys of the report's run box, in order.
fn run_box_keys(html: &str) -> Vec<String> {
    html.split("<dt>").skip(1).filter_map(|s| s.split_once("</dt>")).map(|(k, _)| k.to_string()).collect()
}

#[test]
fn report_marks_stepmax_fits_and_labels_table2_and_cv_fits() {
    let set = samples();
    let seed = 11;
    let mut settings = RegressorSettings::paper();
    settings.set("ann.stepmax", "10").unwrap();
    settings.set("gbm.trees", "20").unwrap();
    let t2_jobs = table2_jobs_for(&set, seed, &[InputSet::Az]).unwrap();
    let cv_jobs = cv10_jobs_for(&set, seed, &[InputSet::Az]).unwrap();
    let table2 = pipeline::run_jobs_with(&set, &t2_jobs, &settings, "table2", &pipeline::Silent).unwrap();
    let cv10 = pipeline::run_jobs_with(&set, &cv_jobs, &settings, "cv10", &pipeline::Silent).unwrap();
    let capped = |r: &[JobResult]| r.iter().filter(|x| x.report.stop == Stop::MaxSteps).count();
    // Nine weight updates cannot meet the ANN's threshold; the other regressors have no such limit
    // here (GBM and RF grow all their trees, SVR converges on 280 rows).
    assert_eq!((capped(&table2), capped(&cv10)), (4, 10));
    let dir = tempfile::tempdir().unwrap();
    let overrides = settings.overrides().to_vec();
    let stages = vec![("table2 (16 fits)".to_string(), 1.0), ("cv10 (40 fits)".to_string(), 2.0)];
    let inputs = ReproduceInputs {
        samples: &set,
        summary: &Summary::default(),
        table2: &table2,
        cv10: &cv10,
        seed,
        plan: "",
        overrides: &overrides,
        stages: &stages,
        beyond: &[],
    };
    write_reproduce(dir.path(), &inputs, &[]).unwrap();
    let html = std::fs::read_to_string(dir.path().join("index.html")).unwrap();

    // The run box: one line per protocol, then one per regressor, each labelled with its protocol.
    let keys = run_box_keys(&html);
    for what in ["Table II", "10-fold CV"] {
        assert_eq!(keys.iter().filter(|k| **k == format!("{what} fits")).count(), 1, "{keys:?}");
        for r in ["ANN", "GBM", "RF", "SVR"] {
            assert_eq!(keys.iter().filter(|k| **k == format!("{what} fits: {r}")).count(), 1, "{keys:?}");
        }
    }
    assert!(!keys.iter().any(|k| k.starts_with("fits")), "no unlabelled fits line: {keys:?}");
    let sum_t2: f64 = table2.iter().map(|r| r.seconds).sum();
    let want = format!("<dt>Table II fits</dt><dd>16 fits, {sum_t2:.1} fit-seconds summed");
    assert!(html.contains(&want), "{want}");
    assert!(html.contains("<dt>10-fold CV fits: ANN</dt><dd>10 fits, "), "CV ANN line");
    assert!(html.contains("10 at the step limit</dd>"), "CV ANN fits at the limit");

    // Table II: every ANN cell gives the paper's value, labelled, its 9 steps and the mark; no
    // other regressor is marked. The CV's ANN cell says all 10 folds hit the limit.
    let cell = |paper: &str| {
        format!(
            "(paper: {paper})</span> <span class=\"detail\">· 9 steps</span><span class=\"limit\" \
             title=\"stopped at its step limit\">†</span>"
        )
    };
    for paper in ["2.17", "3.87", "9.27", "6.01"] {
        assert!(html.contains(&cell(paper)), "ANN cell with the paper's {paper}");
    }
    assert_eq!(html.matches("<span class=\"limit\"").count(), 4 + 1, "4 Table II cells and the CV's ANN cell");
    assert!(html.contains("mean 9 steps, 10 of 10 at the limit</span><span class=\"limit\""), "the CV's ANN cell");
    assert!(html.contains("† marks a fit that stopped at its step limit"), "the legend");
    assert!(html.contains("NOT the paper&#39;s: ann.stepmax=10, gbm.trees=20"), "the overrides named");

    // table2.md: the same cells and notes.
    let md = std::fs::read_to_string(dir.path().join("table2.md")).unwrap();
    assert!(md.contains("| 1 | ANN | – | – | – | "), "{md}");
    assert!(md.lines().filter(|l| l.contains("| ANN |")).all(|l| l.ends_with(" · 9 steps† |")), "{md}");
    assert!(md.lines().filter(|l| l.contains("| GBM |")).all(|l| !l.contains('†') && l.contains("(paper: ")), "{md}");
    assert!(md.contains("Here 4 of 16 fits."), "{md}");
}

/// `reproduce --beyond`'s section of the report: the protocols beside Table II, each cell the
/// best regressor's pooled held-out NRMS, its coverage and the verdict against `omega`, and the
/// protocol's own CSV and Markdown written beside the report.
#[test]
#[allow(clippy::result_large_err)] // the transfer closure's error type is the pipeline's own
fn report_shows_the_protocols_beside_table2() {
    let set = samples();
    let seed = 12;
    let inputs = [InputSet::Az, InputSet::Omega];
    let rf = |jobs: Vec<slipsense::eval::protocol::Job>| -> Vec<_> {
        jobs.into_iter().filter(|j| j.regressor == slipsense::learn::model::RegressorKind::Rf).collect()
    };
    let settings = RegressorSettings::paper();
    let t2_jobs = rf(table2_jobs_for(&set, seed, &inputs).unwrap());
    let table2 = pipeline::run_jobs_with(&set, &t2_jobs, &settings, "table2", &pipeline::Silent).unwrap();
    let no_transfer = |_| Err(pipeline::PipelineError::Usage { what: "loro needs no transfer set".into() });
    let (all, jobs) =
        pipeline::protocol_jobs(set.clone(), slipsense::eval::protocol::Protocol::Loro, &inputs, seed, no_transfer)
            .unwrap();
    let jobs = rf(jobs);
    assert!(jobs.len() >= 4, "{} loro jobs", jobs.len());
    let loro = pipeline::run_jobs_with(&all, &jobs, &settings, "loro", &pipeline::Silent).unwrap();
    // The CV of the input sets beyond the paper, as `reproduce --beyond` adds it (omega here).
    let cv_jobs = rf(cv10_jobs_for(&set, seed, &[InputSet::Omega]).unwrap());
    let cv_beyond = pipeline::run_jobs_with(&set, &cv_jobs, &settings, "cv10", &pipeline::Silent).unwrap();
    let cv_omega = cv_beyond.iter().map(|r| r.metrics.nrms_pct).sum::<f64>() / cv_beyond.len() as f64;
    let beyond =
        vec![(slipsense::eval::protocol::Protocol::Cv10, cv_beyond), (slipsense::eval::protocol::Protocol::Loro, loro)];
    let dir = tempfile::tempdir().unwrap();
    let inputs = ReproduceInputs {
        samples: &set,
        summary: &Summary::default(),
        table2: &table2,
        cv10: &[],
        seed,
        plan: "",
        overrides: &[],
        stages: &[],
        beyond: &beyond,
    };
    let written = write_reproduce(dir.path(), &inputs, &[]).unwrap();
    for f in ["loro.csv", "loro.md", "loro_spread.csv", "cv10_beyond.csv", "index.html"] {
        assert!(written.iter().any(|w| w == f), "{f} in {written:?}");
        assert!(dir.path().join(f).is_file(), "{f} written");
    }
    let html = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    assert!(html.contains("Beyond the paper: generalisation protocols beside Table II"));
    assert!(
        html.contains("<th>inputs</th><th>table2 DS4</th><th>cv10 mean</th><th>loro</th>"),
        "protocol table header"
    );
    // Each row: the input set, its Table II DS4 value, its CV mean where it was run (omega; the
    // CV of az was not) and the loro cell (NRMS, regressor, coverage, verdict); omega is the
    // leak detector.
    for (name, verdict) in [("az", ""), ("omega", "the leak detector")] {
        let row = html.split("<tr>").find(|r| r.starts_with(&format!("<td>{name}</td>"))).unwrap_or_default();
        assert!(row.contains("(RF)</td><td>"), "{name}: Table II DS4 cell: {row}");
        let cv_cell = if name == "omega" { format!("<td>{cv_omega:.2} (RF)</td>") } else { "<td>–</td>".into() };
        assert!(row.contains(&cv_cell), "{name}: cv10 cell {cv_cell}: {row}");
        assert!(row.contains("(RF), ") && row.contains(" %, "), "{name}: loro cell: {row}");
        assert!(row.contains(verdict), "{name}: {row}");
    }
}
