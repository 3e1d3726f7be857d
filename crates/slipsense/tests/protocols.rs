//! The generalisation protocols beyond the paper (METHOD.md §7): their folds, the pooled NRMS,
//! the coverage of the spread, the `omega` leak detector and the features input sets, the
//! training domain, and model files with the new fields.

use std::path::Path;

use slipsense::eval::protocol::{self, coverage, group_jobs, protocol_rows, run_job, transfer_jobs, Protocol, POOLED};
use slipsense::eval::Metrics;
use slipsense::learn::model::{input_matrix, Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::spread::SpreadParams;
use slipsense::learn::LearnError;
use slipsense::revolution::Features;
use slipsense::samples::{InputSet, Sample, SampleSet, N_ANGLES};

/// A small campaign: runs at 2 speeds x 3 loads, 40 revolutions each, slip a sine per run. The
/// az window is `Omega^2 r` times a shape that leans with slip, as the simulator's does.
fn campaign() -> SampleSet {
    let mut rows = Vec::new();
    for (k, &vx) in [30.0, 60.0].iter().enumerate() {
        for (j, &fz) in [2680.0, 4020.0, 5360.0].iter().enumerate() {
            let run = format!("ds1_{vx}kmh_{fz}n");
            for r in 0..40 {
                let slip = 0.05 * ((r as f64) * 0.37 + (k * 3 + j) as f64).sin();
                let omega = vx / 3.6 * (1.0 + slip) / 0.33;
                let level = omega * omega * 0.32 / 9.81;
                let az: [f64; N_ANGLES] = std::array::from_fn(|i| {
                    let phi = (i as f64 - 9.5) / 9.5;
                    level * (1.0 - (-(phi * phi) * 8.0).exp() * (1.0 + 3.0 * slip * phi))
                });
                rows.push(Sample {
                    run: run.clone(),
                    dataset: Some(1),
                    revolution: r,
                    t_s: r as f64 * 0.1,
                    omega_rad_s: omega,
                    vx_kmh: vx,
                    fz_n: fz,
                    mu: None,
                    slip: Some(slip),
                    fx_n: None,
                    ax: std::array::from_fn(|i| az[i] * 0.1),
                    ay: [0.0; N_ANGLES],
                    az,
                    features: Some(Features {
                        z_min: -level * 0.1,
                        z_lp: level * 0.2,
                        z_tp: level * (0.2 - slip),
                        z_diff: level * slip,
                        patch_deg: 20.0 + fz / 1000.0,
                        patch_s: 0.01 * 30.0 / vx,
                    }),
                });
            }
        }
    }
    SampleSet { rows, preprocess: None, plan: None }
}

fn quick(kind: RegressorKind) -> Hyperparameters {
    let mut h = Hyperparameters::paper(kind);
    match kind {
        RegressorKind::Gbm => h.set("trees", "100").unwrap(),
        RegressorKind::Ann => h.set("stepmax", "200").unwrap(),
        RegressorKind::Rf => h.set("trees", "20").unwrap(),
        RegressorKind::Svr => {}
    }
    h
}

#[test]
fn leave_one_group_out_folds_hold_out_every_row_of_one_group_once() {
    let set = campaign();
    for (p, key) in [
        (Protocol::Loso, protocol::speed_label as fn(&Sample) -> String),
        (Protocol::Lolo, protocol::load_label),
        (Protocol::Loro, protocol::run_label),
    ] {
        let jobs = group_jobs(&set, p, key, &[InputSet::Az], 1).unwrap();
        let n_groups = match p {
            Protocol::Loso => 2,
            Protocol::Lolo => 3,
            _ => 6,
        };
        assert_eq!(jobs.len(), n_groups * RegressorKind::ALL.len(), "{}", p.name());
        let mut held = vec![0usize; set.rows.len()];
        for j in jobs.iter().filter(|j| j.regressor == RegressorKind::Rf) {
            let g = key(&set.rows[j.test[0]]);
            // The test rows are exactly the group's rows; no training row is of the group.
            assert!(j.test.iter().all(|&i| key(&set.rows[i]) == g));
            assert!(j.train.iter().all(|&i| key(&set.rows[i]) != g), "{} trains on {g}", p.name());
            assert_eq!(j.train.len() + j.test.len(), set.rows.len());
            assert!(j.held_out.iter().all(|h| *h == g));
            assert!(j.spread);
            for &i in &j.test {
                held[i] += 1;
            }
        }
        assert!(held.iter().all(|&h| h == 1), "{}: every row held out once", p.name());
    }
    // One group only: refused.
    let mut one = campaign();
    one.rows.retain(|s| s.vx_kmh == 30.0);
    assert!(group_jobs(&one, Protocol::Loso, protocol::speed_label, &[InputSet::Az], 1).is_err());
}

#[test]
fn a_slip_reference_above_ten_is_refused_by_every_protocol_naming_its_row() {
    // Issue 18: a test row's 1e19 would have been scored, and NRMS divided by a 1e19 range.
    let mut set = campaign();
    set.rows[41].slip = Some(1e19);
    let text = |e: slipsense::eval::EvalError| e.to_string();
    let group = group_jobs(&set, Protocol::Loro, protocol::run_label, &[InputSet::Az], 1).map_err(text);
    let cv = protocol::cv10_jobs_for(&set, 1, &[InputSet::Az]).map_err(text);
    let transfer = transfer_jobs(&set, Protocol::Holdout, 200, &[], &[InputSet::Az], 1).map_err(text);
    for e in [group.unwrap_err(), cv.unwrap_err(), transfer.unwrap_err()] {
        assert_eq!(e.split(" (").next(), Some("row 42: slip 1e19 is above 10"), "{e}");
    }
    set.rows[41].slip = Some(10.0);
    assert!(group_jobs(&set, Protocol::Loro, protocol::run_label, &[InputSet::Az], 1).is_ok());
}

#[test]
fn pooled_nrms_is_the_nrms_of_the_concatenated_held_out_rows_and_coverage_is_counted() {
    let set = campaign();
    let jobs: Vec<_> = group_jobs(&set, Protocol::Lolo, protocol::load_label, &[InputSet::AzLevel], 3)
        .unwrap()
        .into_iter()
        .filter(|j| j.regressor == RegressorKind::Rf)
        .collect();
    let results: Vec<_> = jobs.iter().map(|j| run_job(&set, j, &quick(j.regressor)).unwrap()).collect();
    let rows = protocol_rows(&results);
    assert_eq!(rows.len(), 3 + 1);
    let y: Vec<f64> = results.iter().flat_map(|r| r.y_test.clone()).collect();
    let p: Vec<f64> = results.iter().flat_map(|r| r.y_pred.clone()).collect();
    let s: Vec<f64> = results.iter().flat_map(|r| r.spread.clone().unwrap()).collect();
    let pooled = rows.iter().find(|r| r.held_out == POOLED).unwrap();
    let direct = Metrics::compute(&y, &p).unwrap();
    assert_eq!(pooled.metrics.unwrap().nrms_pct, direct.nrms_pct);
    assert_eq!(pooled.n_test, set.rows.len());
    // Not the mean of the folds' NRMS (the folds' ranges differ).
    let mean_fold: f64 =
        rows.iter().filter(|r| r.held_out != POOLED).map(|r| r.metrics.unwrap().nrms_pct).sum::<f64>() / 3.0;
    assert!((mean_fold - direct.nrms_pct).abs() > 1e-9);
    let hits = (0..y.len()).filter(|&i| (y[i] - p[i]).abs() <= 2.0 * s[i]).count();
    assert_eq!(pooled.coverage, hits as f64 / y.len() as f64);
    // Each fold row is its own group's rows.
    for r in rows.iter().filter(|r| r.held_out != POOLED) {
        let res = results.iter().find(|x| x.job.held_out[0] == r.held_out).unwrap();
        assert_eq!(r.metrics.unwrap().nrms_pct, res.metrics.nrms_pct);
        assert_eq!(r.coverage, coverage(&res.y_test, &res.y_pred, res.spread.as_ref().unwrap()));
    }
    // All 40 rows of the loads held out: the domain flags them as loads never seen.
    assert_eq!(pooled.flagged, 1.0);
}

#[test]
fn coverage_by_hand() {
    // errors 0.1, 0.3, 0.5 against 2 x spread 0.1, 0.6, 0.4: two of three covered (the first on the edge).
    let c = coverage(&[0.0, 0.0, 0.0], &[0.1, -0.3, 0.5], &[0.05, 0.3, 0.2]);
    assert!((c - 2.0 / 3.0).abs() < 1e-15);
    assert!(coverage(&[], &[], &[]).is_nan());
}

#[test]
fn transfer_jobs_train_on_the_first_rows_and_test_on_the_rest() {
    let set = campaign();
    let n_train = 120;
    let labels: Vec<String> = set.rows[n_train..].iter().map(protocol::speed_label).collect();
    let jobs = transfer_jobs(&set, Protocol::Unseen, n_train, &labels, &[InputSet::Omega, InputSet::Az], 5).unwrap();
    assert_eq!(jobs.len(), 2 * RegressorKind::ALL.len());
    for j in &jobs {
        assert_eq!(j.train, (0..n_train).collect::<Vec<_>>());
        assert_eq!(j.test, (n_train..set.rows.len()).collect::<Vec<_>>());
        assert_eq!(j.held_out, labels);
    }
    assert!(transfer_jobs(&set, Protocol::Unseen, n_train, &labels[1..], &[InputSet::Az], 5).is_err());
    assert!(transfer_jobs(&set, Protocol::Holdout, set.rows.len(), &[], &[InputSet::Az], 5).is_err());
}

#[test]
fn the_omega_set_reads_omega_alone() {
    let set = campaign();
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let m = input_matrix(&set, &rows, InputSet::Omega).unwrap();
    assert_eq!(m.n_cols(), 1);
    assert_eq!(InputSet::Omega.columns(), vec!["omega_rad_s".to_string()]);
    for (i, s) in set.rows.iter().enumerate() {
        assert_eq!(m.get(i, 0), s.omega_rad_s);
    }
    // A fitted omega model does not change when every window and feature changes.
    let est = Estimator::fit(&set, &rows, &quick(RegressorKind::Svr), InputSet::Omega, 1).unwrap();
    let before = est.predict(&set).unwrap();
    let mut other = set.clone();
    for s in &mut other.rows {
        s.ax = [7.0; N_ANGLES];
        s.ay = [-3.0; N_ANGLES];
        s.az = [1.0; N_ANGLES];
        s.features = None;
    }
    assert_eq!(est.predict(&other).unwrap(), before);
}

#[test]
fn input_sets_refuse_columns_the_samples_lack() {
    let mut set = campaign();
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    for s in &mut set.rows {
        s.features = None;
    }
    let err = Estimator::fit(&set, &rows, &quick(RegressorKind::Rf), InputSet::Features, 1).unwrap_err();
    assert!(matches!(&err, LearnError::MissingInput { column, .. } if column == "z_min"), "{err}");
    // A samples file with some of the --features columns: the first one missing is named.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.csv");
    let full = campaign();
    let col = |f: fn(&Features) -> f64| full.rows.iter().map(|s| f(s.features.as_ref().unwrap())).collect::<Vec<_>>();
    let extra = [("z_min", col(|f| f.z_min)), ("z_diff", col(|f| f.z_diff)), ("patch_deg", col(|f| f.patch_deg))];
    full.write_with(&path, &extra).unwrap();
    let back = SampleSet::read(&path).unwrap();
    let err = Estimator::fit(&back, &rows, &quick(RegressorKind::Rf), InputSet::FeaturesOmega, 1).unwrap_err();
    assert!(matches!(&err, LearnError::MissingInput { column, .. } if column == "patch_s"), "{err}");
    // Sets that need no feature column still fit.
    assert!(Estimator::fit(&back, &rows, &quick(RegressorKind::Rf), InputSet::AzLevel, 1).is_ok());
    // With every column, the features read back bit-equal.
    let all = [
        ("z_min", col(|f| f.z_min)),
        ("z_lp", col(|f| f.z_lp)),
        ("z_tp", col(|f| f.z_tp)),
        ("z_diff", col(|f| f.z_diff)),
        ("patch_deg", col(|f| f.patch_deg)),
        ("patch_s", col(|f| f.patch_s)),
    ];
    let pq = dir.path().join("s.parquet");
    full.write_with(&pq, &all).unwrap();
    assert_eq!(SampleSet::read(&pq).unwrap(), full);
}

#[test]
fn levelled_window_is_speed_invariant_for_a_scaled_shape() {
    let set = campaign();
    let a = &set.rows[0];
    let mut b = a.clone();
    for v in &mut b.az {
        *v *= 4.0; // twice the speed: Omega^2 four times
    }
    let (mut xa, mut xb) = (Vec::new(), Vec::new());
    a.push_inputs(InputSet::AzLevel, &mut xa);
    b.push_inputs(InputSet::AzLevel, &mut xb);
    for (p, q) in xa.iter().zip(&xb) {
        assert!((p - q).abs() < 1e-12);
    }
    assert!((b.level_g() - 4.0 * a.level_g()).abs() < 1e-9);
}

#[test]
fn spread_covers_fresh_rows_of_the_training_distribution() {
    // y = f(x) + noise: |error| <= 2 spread on about the calibrated share of fresh rows.
    let set = campaign();
    let mut noisy = set.clone();
    let mut state = 12345u64;
    for s in &mut noisy.rows {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let u = (state >> 11) as f64 / (1u64 << 53) as f64;
        s.slip = s.slip.map(|v| v + 0.01 * (u - 0.5));
    }
    let train: Vec<usize> = (0..noisy.rows.len()).filter(|i| i % 2 == 0).collect();
    let test: Vec<usize> = (0..noisy.rows.len()).filter(|i| i % 2 == 1).collect();
    for kind in [RegressorKind::Rf, RegressorKind::Svr] {
        let mut est = Estimator::fit(&noisy, &train, &quick(kind), InputSet::AzLevel, 2).unwrap();
        assert!(matches!(est.predict_rows_with_spread(&noisy, &test), Err(LearnError::NoSpread)));
        est.fit_spread(&noisy, &train, &SpreadParams::default()).unwrap();
        let (p, s) = est.predict_rows_with_spread(&noisy, &test).unwrap();
        assert_eq!(p, est.predict_rows(&noisy, &test).unwrap());
        let y: Vec<f64> = test.iter().map(|&i| noisy.rows[i].slip.unwrap()).collect();
        let c = coverage(&y, &p, &s);
        assert!(c >= 0.9, "{} coverage {c}", kind.name());
        assert!(s.iter().all(|v| v.is_finite() && *v >= 0.0));
    }
}

#[test]
fn domain_flags_unseen_speed_load_and_wheel_speed_and_a_version_2_file_its_window_level() {
    let set = campaign();
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let est = Estimator::fit(&set, &rows, &quick(RegressorKind::Rf), InputSet::Az, 1).unwrap();
    let s = set.rows[0].clone();
    assert_eq!(est.domain_flag(&s), None);
    assert_eq!(est.domain_flag(&Sample { vx_kmh: 31.0, ..s.clone() }), None);
    assert_eq!(est.domain_flag(&Sample { vx_kmh: 45.0, ..s.clone() }), Some("speed"));
    assert_eq!(est.domain_flag(&Sample { fz_n: 3350.0, ..s.clone() }), Some("load"));
    // Road data: no nominal speed. The wheel speed is the check, on either sensor chain.
    let road = Sample { vx_kmh: f64::NAN, ..s.clone() };
    assert_eq!(est.domain_flag(&road), None);
    let (lo, hi) = est.domain.as_ref().unwrap().omega_rad_s.unwrap();
    assert!(lo > 20.0 && hi < 70.0 && lo < hi, "{lo} {hi}");
    assert_eq!(est.domain_flag(&Sample { omega_rad_s: 1.2 * hi, ..road.clone() }), Some("wheel speed"));
    assert_eq!(est.domain_flag(&Sample { omega_rad_s: 0.6 * lo, ..road.clone() }), Some("wheel speed"));
    assert_eq!(est.domain_flag(&Sample { omega_rad_s: 1.05 * hi, ..road.clone() }), None, "within 10 %");
    let mut ac = road.clone();
    let level = ac.level_g();
    for v in &mut ac.az {
        *v -= level; // an AC-coupled chain: no DC level
    }
    assert_eq!(est.domain_flag(&ac), None, "the window level no longer flags");
    // A version-2 file has no wheel-speed range and keeps its window-level flag.
    let mut json = serde_json::to_value(&est).unwrap();
    json["format_version"] = serde_json::json!(2);
    json["domain"].as_object_mut().unwrap().remove("omega_rad_s");
    let v2 = Estimator::from_json(json.to_string().as_bytes(), std::path::Path::new("v2.json")).unwrap();
    let mut fast = road.clone();
    for v in &mut fast.az {
        *v *= 9.0; // a window level of 3x the speed
    }
    assert_eq!(v2.domain_flag(&fast), Some("window level"));
    assert_eq!(v2.domain_flag(&Sample { omega_rad_s: 1.2 * hi, ..road }), None);
}

#[test]
fn model_file_round_trip_keeps_domain_and_spread_and_reads_version_1() {
    let set = campaign();
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let dir = tempfile::tempdir().unwrap();
    for kind in [RegressorKind::Rf, RegressorKind::Gbm] {
        let mut est = Estimator::fit(&set, &rows, &quick(kind), InputSet::AzLevelOmega, 4).unwrap();
        est.fit_spread(&set, &rows, &SpreadParams::default()).unwrap();
        let path = dir.path().join(format!("{}.json", kind.name()));
        est.save(&path).unwrap();
        let back = Estimator::load(&path).unwrap();
        assert_eq!(back.format_version, 3);
        assert_eq!(back.inputs, InputSet::AzLevelOmega);
        assert_eq!(back.domain, est.domain);
        let (p0, s0) = est.predict_with_spread(&set).unwrap();
        let (p1, s1) = back.predict_with_spread(&set).unwrap();
        assert!(p0.iter().zip(&p1).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(s0.iter().zip(&s1).all(|(a, b)| a.to_bits() == b.to_bits()));
        // A version 1 file (no domain, no spread) still loads and predicts.
        let mut json: serde_json::Value = serde_json::to_value(&est).unwrap();
        json["format_version"] = serde_json::json!(1);
        json.as_object_mut().unwrap().remove("domain");
        json.as_object_mut().unwrap().remove("spread");
        let v1 = Estimator::from_json(json.to_string().as_bytes(), Path::new("v1.json")).unwrap();
        assert!(v1.domain.is_none() && v1.spread.is_none());
        assert_eq!(v1.domain_flag(&Sample { vx_kmh: 45.0, ..set.rows[0].clone() }), None);
        assert!(matches!(v1.predict_with_spread(&set), Err(LearnError::NoSpread)));
        assert_eq!(v1.predict(&set).unwrap(), p0);
    }
}

#[test]
fn unseen_plan_has_four_conditions_each_with_the_three_programmes() {
    let plan = slipsense::eval::unseen::plan().unwrap();
    let runs = plan.runs();
    assert_eq!(runs.len(), 12);
    let mut labels: Vec<String> = runs.iter().map(slipsense::eval::unseen::condition_label).collect();
    labels.sort();
    labels.dedup();
    assert_eq!(
        labels,
        vec!["45 km/h, 4020 N, mu 1", "60 km/h, 3350 N, mu 1", "60 km/h, 4020 N, mu 0.6", "90 km/h, 4020 N, mu 1"]
    );
    for l in &labels {
        let progs: Vec<_> = runs
            .iter()
            .filter(|r| &slipsense::eval::unseen::condition_label(r) == l)
            .map(|r| format!("{:?}", r.programme))
            .collect();
        assert_eq!(progs.len(), 3, "{l}");
        let paper: Vec<_> =
            slipsense::sim::Plan::paper_ideal().dataset.iter().map(|d| format!("{:?}", d.programme)).collect();
        assert_eq!(progs, paper, "{l}: the paper's three programmes");
    }
    // No unseen run shares a name with a paper run.
    let paper: Vec<String> = slipsense::sim::Plan::paper_ideal().runs().into_iter().map(|r| r.name).collect();
    assert!(runs.iter().all(|r| !paper.contains(&r.name)));
}

/// Issue 19: the AC twin of a DC sample, as an IEPE chain gives it: every axis less a level
/// (the coupling removes az's centripetal level, and the mean of the others).
fn ac_twin(s: &Sample) -> Sample {
    let mut ac = s.clone();
    let offset = 0.93 * s.level_g();
    for v in &mut ac.az {
        *v -= offset;
    }
    for v in &mut ac.ax {
        *v -= 0.7;
    }
    if let Some(f) = ac.features.as_mut() {
        (f.z_min, f.z_lp, f.z_tp) = (f.z_min - offset, f.z_lp - offset, f.z_tp - offset);
    }
    ac
}

#[test]
fn omega2_sets_read_the_same_on_both_chains_and_az_level_refuses_an_ac_level() {
    let mut set = campaign();
    for s in &mut set.rows {
        let z_min = s.az.iter().copied().fold(f64::INFINITY, f64::min);
        s.features = Some(Features {
            z_min,
            z_lp: s.az[5],
            z_tp: s.az[14],
            z_diff: s.az[5] - s.az[14],
            patch_deg: 20.0,
            patch_s: 0.01,
        });
    }
    let ac = SampleSet { rows: set.rows.iter().map(ac_twin).collect(), preprocess: set.preprocess.clone(), plan: None };
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    for inputs in [InputSet::AzOmega2, InputSet::AxAzOmega2, InputSet::FeaturesOmega2] {
        let (d, a) = (input_matrix(&set, &rows, inputs).unwrap(), input_matrix(&ac, &rows, inputs).unwrap());
        let worst = d.as_slice().iter().zip(a.as_slice()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "{}: DC and AC inputs differ by {worst}", inputs.name());
        assert_eq!(inputs.columns().len(), inputs.n_inputs());
        assert!(!inputs.reads_level() && !inputs.is_paper());
    }
    // Speed-free on DC: the patch centre reads about -1 (0 less Omega^2 r_n, over Omega^2 r_n) at
    // 30 and at 60 km/h alike.
    let mut x = Vec::new();
    for s in [&set.rows[0], &set.rows[200]] {
        x.clear();
        s.push_inputs(InputSet::AzOmega2, &mut x);
        let centre = x.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((centre + 1.0).abs() < 0.1, "{} km/h: {centre}", s.vx_kmh);
    }
    // az/level: the DC level is physical, the AC one is refused, naming the run and the level.
    assert!(set.rows.iter().all(|s| s.level_fault().is_none()));
    for inputs in [InputSet::AzLevel, InputSet::AxAzLevel, InputSet::AzLevelOmega, InputSet::Features] {
        assert!(inputs.reads_level());
        input_matrix(&set, &rows, inputs).unwrap();
        let err = input_matrix(&ac, &rows, inputs).unwrap_err();
        assert!(matches!(err, LearnError::UnphysicalLevel(_)), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains(inputs.name())
                && msg.contains("ds1_30kmh_2680n revolution 0")
                && msg.contains("az-level/omega2"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
    }
    // And a fit refuses it too (nothing fitted).
    let err = Estimator::fit(&ac, &rows, &quick(RegressorKind::Rf), InputSet::AzLevel, 1).unwrap_err();
    assert!(matches!(err, LearnError::UnphysicalLevel(_)), "{err}");
}
