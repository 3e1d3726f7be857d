//! The belt's friction as the rig reports it (issue 20, Deliver 3: the spread on the unseen
//! conditions' wet belt). Nothing in the window measures friction: beyond the wet belt's force
//! peak the patch carries about 0.6 Fz, which a model trained dry reads as the small slip a dry
//! belt needs for that force. A rig that reports each run's surface (`[rig] reports_friction`)
//! puts it in the manifest and the samples, and a model trained on one surface then flags the
//! other and widens its spread there, as for a speed it never saw. Measured on simulated runs:
//! the dry and wet runs of the same programme, the truth their slip.

use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::spread::SpreadParams;
use slipsense::learn::NoProgress;
use slipsense::pipeline::{self, Silent, Sources};
use slipsense::recording::{Format, Manifest};
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, SampleSet, MU_COLUMN};
use slipsense::sim::Plan;

/// One dry and one wet run of the paper's Data Set 3 programme (+-30 % slip) at 60 km/h and
/// 4020 N, the rig reporting friction or not.
fn plan(reports: bool) -> Plan {
    let dataset = |id: u8, mu: f64| {
        format!(
            "[[dataset]]\nid = {id}\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nmu = {mu}\nrevolutions_per_run = 90\n\
             programme = {{ kind = \"triangle\", amplitude = 0.30, periods = 1.0 }}\n"
        )
    };
    let text = format!("[rig]\nreports_friction = {reports}\n{}{}", dataset(3, 1.0), dataset(13, 0.6));
    Plan::from_toml(&text).unwrap()
}

/// The campaign of `plan` pre-processed to `name` in `dir`.
fn samples(dir: &std::path::Path, plan: &Plan, name: &str) -> SampleSet {
    let camp = dir.join(format!("{name}.camp"));
    pipeline::simulate(plan, 5, Format::Csv, &camp, &Silent).unwrap();
    let out = dir.join(name);
    let sources = Sources::load(None, None).unwrap();
    pipeline::preprocess(&[camp], &sources, &PreprocessConfig::default(), &out, false, &Silent).unwrap();
    SampleSet::read(&out).unwrap()
}

/// The fraction of `rows` with `|error| <= 2 spread` for a forest on `az-level/omega2` trained on
/// `train`, and the domain flags of those rows.
fn coverage(set: &SampleSet, train: &[usize], rows: &[usize]) -> (f64, Vec<Option<&'static str>>, f64) {
    let h = Hyperparameters::paper(RegressorKind::Rf);
    let est = Estimator::fit_with_spread(set, train, &h, InputSet::AzOmega2, 7, &SpreadParams::default(), &NoProgress)
        .unwrap();
    let (y_hat, spread) = est.predict_rows_with_spread(set, rows).unwrap();
    let covered = rows
        .iter()
        .zip(y_hat.iter().zip(&spread))
        .filter(|&(&i, (&e, &s))| (e - set.rows[i].slip.unwrap()).abs() <= 2.0 * s)
        .count();
    let flags = rows.iter().map(|&i| est.domain_flag(&set.rows[i])).collect();
    let mean_spread = spread.iter().sum::<f64>() / spread.len() as f64;
    (covered as f64 / rows.len() as f64, flags, mean_spread)
}

#[test]
fn the_reported_friction_travels_from_the_manifest_to_csv_and_parquet_samples() {
    let dir = tempfile::tempdir().unwrap();
    let camp = dir.path().join("camp");
    pipeline::simulate(&plan(true), 5, Format::Csv, &camp, &Silent).unwrap();
    let m = Manifest::load(&camp.join("manifest.toml")).unwrap();
    let mus: Vec<Option<f64>> = m.runs.iter().map(|r| r.mu).collect();
    assert_eq!(mus, vec![Some(1.0), Some(0.6)]);
    for name in ["s.csv", "s.parquet"] {
        let out = dir.path().join(name);
        let sources = Sources::load(None, None).unwrap();
        pipeline::preprocess(std::slice::from_ref(&camp), &sources, &PreprocessConfig::default(), &out, false, &Silent)
            .unwrap();
        let set = SampleSet::read(&out).unwrap();
        assert!(set.rows.iter().all(|s| s.mu == Some(if s.dataset == Some(3) { 1.0 } else { 0.6 })), "{name}");
        set.write(&out).unwrap();
        assert_eq!(SampleSet::read(&out).unwrap().rows, set.rows, "{name} reads back");
    }
    // A rig that does not report it: no mu in the manifest, and no mu column, so that such a
    // campaign's samples are the bytes they always were.
    let set = samples(dir.path(), &plan(false), "quiet.csv");
    assert!(set.rows.iter().all(|s| s.mu.is_none()));
    let header = std::fs::read_to_string(dir.path().join("quiet.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert!(!header.split(',').any(|c| c == MU_COLUMN), "{header}");
    // a friction level that is none is refused, naming the column
    let csv = dir.path().join("s.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.contains(",0.6\n"), "mu is the last column");
    std::fs::write(&csv, text.replacen(",0.6\n", ",-0.6\n", 1)).unwrap();
    let Err(e) = SampleSet::read(&csv) else { panic!("a negative friction level is read") };
    let e = e.to_string();
    assert!(e.contains("mu") && e.contains("friction"), "{e}");
}

#[test]
fn a_model_trained_dry_flags_the_wet_belt_and_covers_it_only_where_the_rig_reports_it() {
    let dir = tempfile::tempdir().unwrap();
    for reports in [false, true] {
        let set = samples(dir.path(), &plan(reports), &format!("s{reports}.csv"));
        let (dry, wet): (Vec<usize>, Vec<usize>) = (0..set.rows.len()).partition(|&i| set.rows[i].dataset == Some(3));
        // Physics first: beyond the wet peak the model reads the slip far too small.
        let (cov, flags, spread) = coverage(&set, &dry, &wet);
        let flagged = flags.iter().filter(|f| **f == Some("friction")).count();
        println!("reports_friction = {reports}: wet rows covered {cov:.3}, flagged {flagged}, mean spread {spread:.4}");
        if reports {
            assert_eq!(flagged, wet.len(), "every wet row is off the training friction");
            assert!(cov >= 0.95, "{cov}");
        } else {
            assert_eq!(flagged, 0);
            assert!(cov < 0.9, "without the report the wet belt is not covered: {cov}");
        }
    }
}
