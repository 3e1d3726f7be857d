//! Model files: trained, saved, loaded and applied, every regressor predicts bit-identically;
//! a file of another format version, or for inputs the samples lack, is a clear error; the
//! scaler is fitted on the training rows only; and an evaluation repeats exactly for a seed.

use std::path::Path;

use slipsense::eval::protocol::{run_job, table2_jobs};
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::LearnError;
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, Sample, SampleSet, N_ANGLES};

/// The reference regression fixture (20 inputs in [0, 1], target y) as samples whose az window
/// holds the 20 inputs; ax and ay hold a transform of them so every input set has data.
fn fixture_samples(file: &str, dataset: u8) -> SampleSet {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(file);
    let text = std::fs::read_to_string(path).unwrap();
    let rows = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, line)| {
            let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
            let az: [f64; N_ANGLES] = std::array::from_fn(|k| v[k]);
            Sample {
                run: format!("fixture_ds{dataset}"),
                dataset: Some(dataset),
                revolution: i,
                t_s: i as f64 * 0.1,
                omega_rad_s: 50.0,
                vx_kmh: 60.0,
                fz_n: 4020.0,
                mu: None,
                slip: Some(v[N_ANGLES]),
                fx_n: None,
                ax: std::array::from_fn(|k| (3.0 * v[k]).sin()),
                ay: std::array::from_fn(|k| v[(k + 7) % N_ANGLES] * v[k]),
                az,
                features: None,
            }
        })
        .collect();
    SampleSet { rows, preprocess: None, plan: None }
}

fn quick(kind: RegressorKind) -> Hyperparameters {
    let mut h = Hyperparameters::paper(kind);
    match kind {
        RegressorKind::Gbm => h.set("trees", "200").unwrap(),
        RegressorKind::Ann => h.set("stepmax", "300").unwrap(),
        _ => {}
    }
    h
}

#[test]
fn saved_and_loaded_models_predict_bit_identically() {
    let train = fixture_samples("regression_train.csv", 1);
    let test = fixture_samples("regression_test.csv", 1);
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    for kind in RegressorKind::ALL {
        for inputs in [InputSet::Az, InputSet::AxAyAz] {
            let est = Estimator::fit(&train, &rows, &quick(kind), inputs, 11).unwrap();
            let before = est.predict(&test).unwrap();
            let path = dir.path().join(format!("{}_{}.json", kind.name(), inputs.n_inputs()));
            est.save(&path).unwrap();
            let loaded = Estimator::load(&path).unwrap();
            let after = loaded.predict(&test).unwrap();
            assert_eq!(before.len(), test.rows.len());
            for (a, b) in before.iter().zip(&after) {
                assert_eq!(a.to_bits(), b.to_bits(), "{} {}", kind.name(), inputs.name());
            }
            assert_eq!(loaded.inputs, inputs);
            assert_eq!(loaded.hyperparameters, quick(kind));
            assert_eq!(loaded.seed, 11);
            assert_eq!(loaded.training.rows, train.rows.len());
            // RF reads raw values; the others carry the scaler fitted on the training rows.
            assert_eq!(loaded.scaler.is_some(), kind != RegressorKind::Rf);
        }
    }
}

#[test]
fn model_file_of_another_version_is_refused_before_parsing_the_rest() {
    let train = fixture_samples("regression_train.csv", 1);
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let est = Estimator::fit(&train, &rows, &quick(RegressorKind::Rf), InputSet::Az, 1).unwrap();
    let mut json: serde_json::Value = serde_json::to_value(&est).unwrap();
    for v in [0, 4] {
        json["format_version"] = serde_json::json!(v);
        let err = Estimator::from_json(json.to_string().as_bytes(), Path::new("m.json")).unwrap_err();
        assert!(matches!(err, LearnError::Version { found, expected: 3, .. } if found == v), "{err}");
        assert!(err.to_string().contains(&format!("version {v}")));
    }
}

#[test]
fn version_1_model_file_loads_as_trained_with_the_default_config() {
    let train = fixture_samples("regression_train.csv", 1);
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let mut made = train.clone();
    made.preprocess = Some(PreprocessConfig { cutoff_hz: 300.0, ..Default::default() });
    let est = Estimator::fit(&made, &rows, &quick(RegressorKind::Rf), InputSet::Az, 1).unwrap();
    assert_eq!(est.format_version, 3);
    assert_eq!(est.preprocess.cutoff_hz, 300.0, "the model records its training samples' config");
    // A version-1 file: the same model as written before models recorded their config.
    let mut json: serde_json::Value = serde_json::to_value(&est).unwrap();
    json["format_version"] = serde_json::json!(1);
    json.as_object_mut().unwrap().remove("preprocess");
    let v1 = Estimator::from_json(json.to_string().as_bytes(), Path::new("v1.json")).unwrap();
    assert_eq!(v1.preprocess, PreprocessConfig::default());
    assert_eq!(v1.format_version, 3, "upgraded on load, so it saves as version 3");
    // Samples without a recorded config (None) are the defaults, so the v1 model takes them...
    let test = fixture_samples("regression_test.csv", 1);
    assert_eq!(v1.predict(&test).unwrap(), est.predict_raw(&input_matrix_of(&test)).unwrap());
    // ...and refuses samples made with another config.
    let e = v1.predict(&made).unwrap_err().to_string();
    assert_eq!(e, "samples were made with cutoff_hz = 300, the model with cutoff_hz = 400");
}

#[test]
fn predict_refuses_samples_made_with_another_config_naming_the_setting() {
    let mut train = fixture_samples("regression_train.csv", 1);
    train.preprocess = Some(PreprocessConfig { window_half_deg: 30.0, ..Default::default() });
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let est = Estimator::fit(&train, &rows, &quick(RegressorKind::Rf), InputSet::Az, 1).unwrap();
    let mut test = fixture_samples("regression_test.csv", 1);
    test.preprocess = train.preprocess.clone();
    assert!(est.predict(&test).is_ok());
    for (other, needle) in [
        (None, "samples were made with window_half_deg = 35, the model with window_half_deg = 30"),
        (
            Some(PreprocessConfig { window_half_deg: 30.0, filter_order: 2, ..Default::default() }),
            "samples were made with filter_order = 2, the model with filter_order = 4",
        ),
    ] {
        test.preprocess = other;
        let err = est.predict(&test).unwrap_err();
        assert!(matches!(err, LearnError::Preprocess(_)), "{err}");
        assert_eq!(err.to_string(), needle);
        assert!(est.predict_rows(&test, &[0, 1]).is_err());
    }
}

/// The az matrix of every row (what an RF model on `az` reads).
fn input_matrix_of(set: &SampleSet) -> slipsense::learn::Matrix {
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    slipsense::learn::model::input_matrix(set, &rows, InputSet::Az).unwrap()
}

#[test]
fn samples_lacking_a_needed_axis_are_refused_naming_the_column() {
    let train = fixture_samples("regression_train.csv", 1);
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let est = Estimator::fit(&train, &rows, &quick(RegressorKind::Rf), InputSet::AxAz, 1).unwrap();
    let mut test = fixture_samples("regression_test.csv", 1);
    for s in &mut test.rows {
        s.ax = [f64::NAN; N_ANGLES]; // how a samples file without ax columns reads
    }
    let err = est.predict(&test).unwrap_err();
    assert!(matches!(&err, LearnError::MissingInput { column, .. } if column == "ax_00"), "{err}");
    // The az-only model does not need ax.
    let az = Estimator::fit(&train, &rows, &quick(RegressorKind::Rf), InputSet::Az, 1).unwrap();
    assert!(az.predict(&test).is_ok());
}

#[test]
fn scaler_is_fitted_on_training_rows_only() {
    let train = fixture_samples("regression_train.csv", 1);
    let rows: Vec<usize> = (0..100).collect();
    let est = Estimator::fit(&train, &rows, &quick(RegressorKind::Svr), InputSet::Az, 1).unwrap();
    let scaler = est.scaler.as_ref().unwrap();
    for j in 0..N_ANGLES {
        let col: Vec<f64> = rows.iter().map(|&i| train.rows[i].az[j]).collect();
        let lo = col.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(scaler.min()[j], lo);
        assert_eq!(scaler.max()[j], hi);
    }
}

#[test]
fn an_evaluation_repeats_exactly_for_a_seed_and_differs_for_another() {
    // Data sets 1-3 from the fixture rows, so Table II's four data sets all exist.
    let mut set = SampleSet::default();
    for (d, file) in [(1, "regression_train.csv"), (2, "regression_test.csv"), (3, "regression_train.csv")] {
        set.rows.extend(fixture_samples(file, d).rows);
    }
    let jobs = table2_jobs(&set, 42).unwrap();
    assert_eq!(jobs.len(), 64);
    let pick: Vec<_> = jobs.iter().filter(|j| j.dataset == 2).collect();
    assert_eq!(pick.len(), 16);
    for job in pick {
        let h = quick(job.regressor);
        let a = run_job(&set, job, &h).unwrap();
        let b = run_job(&set, job, &h).unwrap();
        assert_eq!(a.metrics.nrms_pct.to_bits(), b.metrics.nrms_pct.to_bits(), "{}", job.label());
        assert_eq!(a.y_pred, b.y_pred);
    }
    let other = table2_jobs(&set, 43).unwrap();
    assert_ne!(jobs[0].train, other[0].train, "another seed draws another split");
    assert_eq!(jobs[0].train, table2_jobs(&set, 42).unwrap()[0].train);
}

#[test]
fn ann_target_is_min_max_scaled_so_the_slip_units_do_not_change_the_fit() {
    // METHOD.md §4: the ANN fits slip min-max scaled on the training rows and maps predictions
    // back. Dividing slip by 32 (a power of two, so every scaled value is bit-identical) must then
    // give the same Rprop+ path and predictions exactly 1/32 of the first: with the ratio target
    // Rprop+'s absolute stopping rule would see gradients 32x smaller and stop elsewhere.
    let train = fixture_samples("regression_train.csv", 1);
    let test = fixture_samples("regression_test.csv", 1);
    let mut small = train.clone();
    for s in &mut small.rows {
        s.slip = s.slip.map(|v| v / 32.0);
    }
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let hyper = quick(RegressorKind::Ann);
    let a = Estimator::fit(&train, &rows, &hyper, InputSet::Az, 11).unwrap();
    let b = Estimator::fit(&small, &rows, &hyper, InputSet::Az, 11).unwrap();
    let slips: Vec<f64> = train.rows.iter().filter_map(|s| s.slip).collect();
    let t = a.target_scaler.expect("the ANN scales its target");
    assert_eq!(t.min(), slips.iter().copied().fold(f64::INFINITY, f64::min));
    assert_eq!(t.max(), slips.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    assert_eq!(a.report, b.report);
    let (pa, pb) = (a.predict(&test).unwrap(), b.predict(&test).unwrap());
    for (x, y) in pa.iter().zip(&pb) {
        assert_eq!((x / 32.0).to_bits(), y.to_bits(), "{x} / 32 vs {y}");
    }
    // predictions are in slip units again, not in [0, 1] of the scaled target
    let mean = pb.iter().sum::<f64>() / pb.len() as f64;
    assert!(t.min() / 32.0 < mean && mean < t.max() / 32.0, "{mean}");
    // the other regressors see the target as it is
    for kind in [RegressorKind::Gbm, RegressorKind::Rf, RegressorKind::Svr] {
        let e = Estimator::fit(&train, &rows[..60], &quick(kind), InputSet::Az, 1).unwrap();
        assert!(e.target_scaler.is_none(), "{}", kind.name());
    }
}

#[test]
fn version_1_ann_file_loads_with_an_identity_target_scaler() {
    // A version 1 file has no target scaler: its network's outputs are the slip itself.
    let train = fixture_samples("regression_train.csv", 1);
    let test = fixture_samples("regression_test.csv", 1);
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    let est = Estimator::fit(&train, &rows, &quick(RegressorKind::Ann), InputSet::Az, 3).unwrap();
    let t = est.target_scaler.unwrap();
    let mut json: serde_json::Value = serde_json::to_value(&est).unwrap();
    assert_eq!(json["format_version"], serde_json::json!(3));
    json.as_object_mut().unwrap().remove("target_scaler");
    json["format_version"] = serde_json::json!(1);
    let old = Estimator::from_json(json.to_string().as_bytes(), Path::new("v1.json")).unwrap();
    assert!(old.target_scaler.is_none());
    let (p_old, p_new) = (old.predict(&test).unwrap(), est.predict(&test).unwrap());
    for (o, n) in p_old.iter().zip(&p_new) {
        assert_eq!((o * (t.max() - t.min()) + t.min()).to_bits(), n.to_bits());
    }
}
