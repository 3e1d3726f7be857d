//! The export for a sensor round-trips: every exported regressor, read in place by the core
//! (`slipsense_core::model`), gives `predict`'s estimates, bit for bit in `f64` and within a
//! stated tolerance in `f32`; an SVR, a truncated export, another version or another float
//! width is refused.

mod fixture_support;

use slipsense::learn::export::{export, Float};
use slipsense::learn::model::{input_matrix, Estimator, Hyperparameters, RegressorKind};
use slipsense::samples::{InputSet, SampleSet};
use slipsense_core::model::{Kind, Model, ModelError};

/// The regression fixture (400 rows): the first 300 to fit, the last 100 to predict. Its ax
/// holds a transform of the inputs, so that a two-axis input set has data.
fn fixture() -> (SampleSet, SampleSet) {
    let mut all = fixture_support::samples();
    for s in &mut all.rows {
        s.ax = s.az.map(|v| (3.0 * v).sin());
    }
    let test = SampleSet { rows: all.rows.split_off(300), preprocess: None, plan: None };
    (all, test)
}

fn fitted(kind: RegressorKind, inputs: InputSet) -> Estimator {
    let mut h = Hyperparameters::paper(kind);
    match kind {
        RegressorKind::Gbm => h.set("trees", "300").unwrap(),
        RegressorKind::Ann => h.set("stepmax", "2000").unwrap(),
        RegressorKind::Rf => h.set("trees", "60").unwrap(),
        _ => {}
    }
    let (train, _) = fixture();
    let rows: Vec<usize> = (0..train.rows.len()).collect();
    Estimator::fit(&train, &rows, &h, inputs, 7).unwrap()
}

#[test]
fn every_exported_regressor_gives_predicts_estimates() {
    let (_, test) = fixture();
    let rows: Vec<usize> = (0..test.rows.len()).collect();
    for (kind, inputs, core_kind) in [
        (RegressorKind::Ann, InputSet::Az, Kind::Ann),
        (RegressorKind::Gbm, InputSet::AxAz, Kind::Gbm),
        (RegressorKind::Rf, InputSet::Az, Kind::Rf),
    ] {
        let est = fitted(kind, inputs);
        let want = est.predict(&test).unwrap();
        let raw = input_matrix(&test, &rows, inputs).unwrap();
        let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));

        let b64 = export(&est, Float::F64).unwrap();
        let m64 = Model::<f64>::parse(&b64).unwrap();
        assert_eq!((m64.kind(), m64.n_inputs(), m64.input_set()), (core_kind, inputs.n_inputs(), inputs as u32));
        let mut scratch = vec![0.0; m64.scratch_len()];
        for (i, w) in want.iter().enumerate() {
            let got = m64.predict(raw.row(i), &mut scratch).unwrap();
            assert_eq!(got.to_bits(), w.to_bits(), "{kind:?} row {i}: {got} vs {w}");
        }

        let b32 = export(&est, Float::F32).unwrap();
        assert!(b32.len() < b64.len());
        let m32 = Model::<f32>::parse(&b32).unwrap();
        let mut scratch = vec![0.0f32; m32.scratch_len()];
        let mut worst = 0.0f64;
        for (i, w) in want.iter().enumerate() {
            let x: Vec<f32> = raw.row(i).iter().map(|&v| v as f32).collect();
            let got = m32.predict(&x, &mut scratch).unwrap() as f64;
            worst = worst.max((got - w).abs());
        }
        // f32 keeps about 7 digits; a tree may route a row lying within f32 rounding of a cut
        // the other way, so the bound is on the estimates' scale.
        assert!(worst <= 1e-3 * scale, "{kind:?}: f32 worst {worst:e} of {scale:e}");
        eprintln!("{kind:?}: {} bytes f64, {} bytes f32, f32 worst {worst:.2e} of {scale:.2e}", b64.len(), b32.len());
    }
}

#[test]
fn svr_and_damaged_exports_are_refused() {
    let svr = fitted(RegressorKind::Svr, InputSet::Az);
    assert!(export(&svr, Float::F64).is_err());
    let bytes = export(&fitted(RegressorKind::Gbm, InputSet::Az), Float::F64).unwrap();
    for cut in [0, 7, 20, 40, bytes.len() / 2, bytes.len() - 1] {
        assert!(Model::<f64>::parse(&bytes[..cut]).is_err(), "cut at {cut}");
    }
    assert!(matches!(Model::<f32>::parse(&bytes), Err(ModelError::Width { found: 8, expected: 4 })));
    let mut v2 = bytes.clone();
    v2[8] = 2;
    assert_eq!(Model::<f64>::parse(&v2).unwrap_err(), ModelError::Version { found: 2 });
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(Model::<f64>::parse(&longer), Err(ModelError::Malformed { .. })));
    let mut magic = bytes;
    magic[0] = b'X';
    assert_eq!(Model::<f64>::parse(&magic).unwrap_err(), ModelError::Magic);
}
