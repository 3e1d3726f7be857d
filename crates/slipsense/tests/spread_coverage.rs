//! The spread's calibration on a held-out condition of the simulator (issue 7, "Uncertainty";
//! `learn::spread`): trained at 30 and 60 km/h, the estimates at 45 km/h, a speed no training
//! row has, satisfy `|error| <= 2 spread` on at least 90 % of the revolutions, against the
//! simulator's rig slip (the truth), while the spread without its distance terms does not; and
//! with every run left out in turn at a seen speed and load, the spread with its out-of-run term
//! covers the held-out runs where an out-of-bag calibration alone does not.

use std::sync::OnceLock;

use slipsense::eval::protocol::coverage;
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::spread::{DistanceTerm, SpreadParams};
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, SampleSet};
use slipsense::sim::Plan;

const SEED: u64 = 20_221_024;

/// Two of the paper's programmes (small and large slip) at three speeds and two loads.
const PLAN: &str = r#"
[[dataset]]
id = 2
speeds_kmh = [30.0, 45.0, 60.0]
loads_n = [2680.0, 5360.0]
revolutions_per_run = 60
programme = { kind = "triangle", amplitude = 0.03, periods = 2.0 }

[[dataset]]
id = 3
speeds_kmh = [30.0, 45.0, 60.0]
loads_n = [2680.0, 5360.0]
revolutions_per_run = 60
programme = { kind = "triangle", amplitude = 0.30, periods = 1.0 }
"#;

fn campaign() -> &'static SampleSet {
    static C: OnceLock<SampleSet> = OnceLock::new();
    C.get_or_init(|| {
        let plan = Plan::from_toml(PLAN).unwrap();
        let cfg = PreprocessConfig::default();
        slipsense::pipeline::simulate_and_preprocess(&plan, SEED, &cfg, &slipsense::pipeline::Silent).unwrap().0
    })
}

fn hyper(kind: RegressorKind) -> Hyperparameters {
    let mut h = Hyperparameters::paper(kind);
    match kind {
        RegressorKind::Rf => h.set("trees", "20").unwrap(),
        RegressorKind::Gbm => h.set("trees", "200").unwrap(),
        _ => {}
    }
    h
}

#[test]
fn spread_covers_a_held_out_speed_and_without_its_distance_terms_does_not() {
    let set = campaign();
    let (test, train): (Vec<usize>, Vec<usize>) = (0..set.rows.len()).partition(|&i| set.rows[i].vx_kmh == 45.0);
    assert!(test.len() >= 200 && train.len() >= 400, "{} {}", test.len(), train.len());
    let y: Vec<f64> = test.iter().map(|&i| set.rows[i].slip.unwrap()).collect();
    let params = SpreadParams { trees: 20, ..SpreadParams::default() };
    let mut bare_undercovers = false;
    // RF: the forest's own trees; GBM: a companion forest. az reads the speed through the
    // window level (the leak), az/level does not.
    for kind in [RegressorKind::Rf, RegressorKind::Gbm] {
        for inputs in [InputSet::Az, InputSet::AzLevel] {
            let mut est = Estimator::fit(set, &train, &hyper(kind), inputs, 5).unwrap();
            est.fit_spread(set, &train, &params).unwrap();
            let (p, s) = est.predict_rows_with_spread(set, &test).unwrap();
            let rmse = (y.iter().zip(&p).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
            let mean_spread = s.iter().sum::<f64>() / s.len() as f64;
            let c = coverage(&y, &p, &s);
            let model = est.spread.as_ref().unwrap();
            println!(
                "{} {}: RMSE {:.2} pp, coverage {:.3}, mean spread / RMSE {:.2}, speed term {:?}, load term {:?}",
                kind.name(),
                inputs.name(),
                100.0 * rmse,
                c,
                mean_spread / rmse,
                model.speed,
                model.load
            );
            assert!(c >= 0.9, "{} {}: coverage {c} at 45 km/h", kind.name(), inputs.name());
            // Sharp: not covering by being many times the error.
            assert!(
                mean_spread / rmse < 4.0,
                "{} {}: mean spread / RMSE {}",
                kind.name(),
                inputs.name(),
                mean_spread / rmse
            );
            // Two training speeds and loads: both terms are calibrated, not the fallback.
            assert!(model.speed.at_distance.is_some() && model.load.at_distance.is_some());
            // The same model without its distance terms.
            let mut bare = est.clone();
            if let Some(m) = bare.spread.as_mut() {
                m.speed = DistanceTerm::default();
                m.load = DistanceTerm::default();
            }
            let (_, s0) = bare.predict_rows_with_spread(set, &test).unwrap();
            let c0 = coverage(&y, &p, &s0);
            println!("  without the distance terms: coverage {c0:.3}");
            bare_undercovers |= c0 < 0.9;
        }
    }
    assert!(bare_undercovers, "the held-out speed is not harder than other runs: the test proves nothing");
}

#[test]
fn spread_covers_held_out_runs_at_seen_conditions_and_an_out_of_bag_scale_does_not() {
    // Leave one run out (loro), every run in turn, pooled over the held-out rows as the loro
    // protocol pools them: each run's speed and load are those of the other data set's runs, so
    // no distance term applies and the scale alone must cover it. A held-out run's neighbouring
    // revolutions are in no training row; out-of-bag rows have theirs.
    let set = campaign();
    let mut runs: Vec<&str> = set.rows.iter().map(|s| s.run.as_str()).collect();
    runs.sort_unstable();
    runs.dedup();
    assert_eq!(runs.len(), 12);
    // The same rows labelled as one run: no out-of-run term, the out-of-bag scale alone.
    let mut one_run = set.clone();
    one_run.rows.iter_mut().for_each(|s| s.run = "one".into());
    let params = SpreadParams { trees: 20, ..SpreadParams::default() };
    let mut oob_undercovers = false;
    for kind in [RegressorKind::Rf, RegressorKind::Gbm] {
        for inputs in [InputSet::Az, InputSet::AzLevel] {
            let (mut y, mut p, mut s, mut s0) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for run in &runs {
                let (test, train): (Vec<usize>, Vec<usize>) =
                    (0..set.rows.len()).partition(|&i| set.rows[i].run == *run);
                let est = Estimator::fit(set, &train, &hyper(kind), inputs, 5).unwrap();
                let (mut by_run, mut oob) = (est.clone(), est);
                by_run.fit_spread(set, &train, &params).unwrap();
                oob.fit_spread(&one_run, &train, &params).unwrap();
                let (pr, sr) = by_run.predict_rows_with_spread(set, &test).unwrap();
                let (_, so) = oob.predict_rows_with_spread(set, &test).unwrap();
                y.extend(test.iter().map(|&i| set.rows[i].slip.unwrap()));
                p.extend(pr);
                s.extend(sr);
                s0.extend(so);
            }
            let (c, c0) = (coverage(&y, &p, &s), coverage(&y, &p, &s0));
            let rmse = (y.iter().zip(&p).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
            let ratio = s.iter().sum::<f64>() / s.len() as f64 / rmse;
            println!(
                "{} {}: coverage {c:.3} (out of bag {c0:.3}), mean spread / RMSE {ratio:.2}",
                kind.name(),
                inputs.name()
            );
            assert!(c >= 0.9, "{} {}: coverage {c} of the held-out runs", kind.name(), inputs.name());
            assert!(ratio < 4.0, "{} {}: mean spread / RMSE {ratio}", kind.name(), inputs.name());
            oob_undercovers |= c0 < 0.9;
        }
    }
    assert!(oob_undercovers, "held-out runs are not harder than out-of-bag rows: the test proves nothing");
}
