//! The GBM (METHOD.md §5) on Data Set 4's Table II training rows, inputs `ax,ay,az` (1553 x 60,
//! min-max scaled as `Estimator::fit` scales them), stays what it was before the split search was
//! made faster (issue 8, item 3).
//!
//! `model_references.json`'s `gbm` fixture has 400 rows, few enough that a 400-bin histogram
//! would pass it. These rows have up to 1552 distinct values per input, so a binned (inexact)
//! search would pick other cuts. `tests/data/gbm_ds4_300.json` holds the row indices of the
//! simulated paper campaign (seed 20221024) and the predictions of a 300-tree fit written by
//! the GBM of commit 2e50b3f (before the change); the fit must reproduce them to 1e-12.
//!
//! `SLIPSENSE_WRITE_GBM_FIXTURE=1 cargo test -p slipsense --test gbm_dataset4` rewrites the
//! fixture (only ever from a GBM known to be right).

use slipsense::eval::protocol::{self, Protocol};
use slipsense::learn::gbm::GbmParams;
use slipsense::learn::model::{input_matrix, slip_targets, RegressorKind};
use slipsense::learn::scale::MinMaxScaler;
use slipsense::learn::{Fit, Matrix, Params, Predict};
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, SampleSet};
use slipsense::sim::Plan;

/// The seed of `slipsense simulate` and `evaluate` (their default).
const SEED: u64 = 20_221_024;
const TREES: usize = 300;

fn fixture_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gbm_ds4_300.json")
}

/// The simulated, pre-processed paper campaign.
fn paper_samples() -> SampleSet {
    let plan = Plan::paper_ideal();
    let cfg = PreprocessConfig::default();
    slipsense::pipeline::simulate_and_preprocess(&plan, SEED, &cfg, &slipsense::pipeline::Silent).unwrap().0
}

/// The Table II GBM job on Data Set 4 with `ax,ay,az`: (train rows, test rows).
fn ds4_job(set: &SampleSet) -> (Vec<usize>, Vec<usize>) {
    let jobs = protocol::table2_jobs(set, SEED).unwrap();
    let job = jobs
        .iter()
        .find(|j| {
            j.protocol == Protocol::Table2
                && j.dataset == 4
                && j.inputs == InputSet::AxAyAz
                && j.regressor == RegressorKind::Gbm
        })
        .unwrap();
    (job.train.clone(), job.test.clone())
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn indices(v: &serde_json::Value) -> Vec<usize> {
    v.as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect()
}

#[test]
fn gbm_on_dataset4_rows_is_unchanged() {
    let set = paper_samples();
    let (train, test) = ds4_job(&set);
    let raw = input_matrix(&set, &train, InputSet::AxAyAz).unwrap();
    let y = slip_targets(&set, &train).unwrap();
    let scaler = MinMaxScaler::fit(&raw).unwrap();
    let x = scaler.transform(&raw).unwrap();
    let xt: Matrix = scaler.transform(&input_matrix(&set, &test, InputSet::AxAyAz).unwrap()).unwrap();
    // The issue says 1552 rows; the campaign of this commit gives 1553.
    assert_eq!((x.n_rows(), x.n_cols()), (1553, 60));
    let params = GbmParams { trees: TREES, ..GbmParams::default() }.check().unwrap();
    let fit_in = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| params.fit(&x, &y, 0).unwrap())
    };
    let model = fit_in(1);
    // The split search spreads inputs over threads on these rows; the fit is bit-identical.
    assert_eq!(fit_in(2), model, "1 and 2 threads differ");
    let train_pred = model.predict(&x).unwrap();
    let test_pred = model.predict(&xt).unwrap();
    if std::env::var_os("SLIPSENSE_WRITE_GBM_FIXTURE").is_some() {
        let doc = serde_json::json!({
            "what": "slipsense GBM (commit 2e50b3f), 300 trees, paper settings otherwise, on the Table II \
                     Data Set 4 job (inputs ax,ay,az, min-max scaled on the training rows) of the paper \
                     campaign simulated with seed 20221024",
            "trees": TREES,
            "train_rows": train,
            "test_rows": test,
            "train_pred": train_pred,
            "test_pred": test_pred,
        });
        std::fs::write(fixture_path(), serde_json::to_string(&doc).unwrap()).unwrap();
        return;
    }
    let want: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(fixture_path()).unwrap()).unwrap();
    assert_eq!(indices(&want["train_rows"]), train, "the campaign's Data Set 4 training rows moved");
    assert_eq!(indices(&want["test_rows"]), test, "the campaign's Data Set 4 test rows moved");
    let dtrain = max_abs_diff(&train_pred, &floats(&want["train_pred"]));
    let dtest = max_abs_diff(&test_pred, &floats(&want["test_pred"]));
    eprintln!("gbm 300 trees on Data Set 4: max |diff| train {dtrain:e}, test {dtest:e}");
    assert!(dtrain <= 1e-12, "train {dtrain:e}");
    assert!(dtest <= 1e-12, "test {dtest:e}");
}
