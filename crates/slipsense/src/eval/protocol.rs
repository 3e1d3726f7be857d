//! The paper's evaluation protocols (METHOD.md §6), as lists of independent fit jobs.
//!
//! - **Table II** ([`table2_jobs`]): for each Data Set 1-4 (4 = the union of 1-3), one random
//!   70/30 split of that data set's revolutions, shared by every input set and regressor, so the
//!   16 cells of a data set are compared on the same test rows: 4 x 4 x 4 = 64 fits.
//! - **10-fold CV** ([`cv10_jobs`]): Data Set 4 cut into 10 random folds, shared by every input
//!   set and regressor; each fold is the test set once: 10 x 4 x 4 = 160 fits.
//!
//! Every random choice comes from one seed: the split of data set `d` uses
//! `derive_seed(seed, "table2-split", d)`, the folds `derive_seed(seed, "cv10-folds", 0)`, and
//! each fit its own `derive_seed(seed, job key)`, so any single job can be re-run alone and gives
//! the same numbers. [`run_job`] fits and scores one job; the caller decides how to schedule them
//! (the CLI runs them in parallel with rayon).

use super::metrics::Metrics;
use super::split::{complement, kfold, train_test_split};
use super::EvalError;
use crate::learn::model::{Estimator, Hyperparameters, RegressorKind};
use crate::learn::FitReport;
use crate::samples::{InputSet, SampleSet};

/// The paper's training fraction for Table II.
pub const TRAIN_FRACTION: f64 = 0.7;
/// The paper's fold count.
pub const FOLDS: usize = 10;

/// Which protocol a job belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Table II: 70/30 per data set.
    Table2,
    /// 10-fold CV on Data Set 4.
    Cv10,
}

impl Protocol {
    /// `table2` or `cv10`.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Table2 => "table2",
            Protocol::Cv10 => "cv10",
        }
    }

    /// Parse `table2` or `cv10`.
    pub fn parse(s: &str) -> Result<Protocol, EvalError> {
        match s {
            "table2" => Ok(Protocol::Table2),
            "cv10" => Ok(Protocol::Cv10),
            _ => Err(EvalError::UnknownProtocol { name: s.to_string() }),
        }
    }
}

/// One fit to run: train on `train`, score on `test` (indices into the sample set).
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// The protocol.
    pub protocol: Protocol,
    /// The data set (1-4).
    pub dataset: u8,
    /// The fold (CV only).
    pub fold: Option<usize>,
    /// The input set.
    pub inputs: InputSet,
    /// The regressor.
    pub regressor: RegressorKind,
    /// The fit's own seed.
    pub seed: u64,
    /// Training rows.
    pub train: Vec<usize>,
    /// Test rows.
    pub test: Vec<usize>,
}

impl Job {
    /// A short label, e.g. `table2 ds1 gbm az` or `cv10 fold 3 ann ax,az`.
    pub fn label(&self) -> String {
        match self.fold {
            Some(f) => format!("{} fold {} {} {}", self.protocol.name(), f + 1, self.regressor.name(), self.inputs.name()),
            None => format!("{} ds{} {} {}", self.protocol.name(), self.dataset, self.regressor.name(), self.inputs.name()),
        }
    }
}

/// The result of one job.
#[derive(Debug, Clone)]
pub struct JobResult {
    /// The job (with its row lists).
    pub job: Job,
    /// Test metrics.
    pub metrics: Metrics,
    /// Test reference slip, in test-row order.
    pub y_test: Vec<f64>,
    /// Test predictions.
    pub y_pred: Vec<f64>,
    /// How the fit stopped.
    pub report: FitReport,
    /// Wall time of fit + predict, s.
    pub seconds: f64,
}

/// SplitMix64 of `seed` mixed with a tag and an index: independent, reproducible sub-seeds.
pub fn derive_seed(seed: u64, tag: &str, index: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in tag.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let mut z = seed ^ h.rotate_left(17) ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The rows of data set `d` (1-3: by the samples' data set; 4: all rows with a data set 1-3).
pub fn dataset_rows(samples: &SampleSet, d: u8) -> Vec<usize> {
    samples
        .rows
        .iter()
        .enumerate()
        .filter(|(_, s)| match (d, s.dataset) {
            (4, Some(x)) => (1..=3).contains(&x),
            (_, Some(x)) => x == d,
            _ => false,
        })
        .map(|(i, _)| i)
        .collect()
}

fn check_reference(samples: &SampleSet) -> Result<(), EvalError> {
    let missing = samples.rows.iter().filter(|s| s.slip.is_none()).count();
    if missing > 0 {
        return Err(EvalError::MissingReference { missing, n: samples.rows.len() });
    }
    Ok(())
}

fn fit_seed(seed: u64, protocol: Protocol, dataset: u8, fold: usize, inputs: InputSet, regressor: RegressorKind) -> u64 {
    let key = format!("{}/{}/{}/{}/{}", protocol.name(), dataset, fold, inputs.name(), regressor.name());
    derive_seed(seed, &key, 0)
}

/// The 64 Table II jobs (data set, then input set, then regressor).
pub fn table2_jobs(samples: &SampleSet, seed: u64) -> Result<Vec<Job>, EvalError> {
    check_reference(samples)?;
    let mut jobs = Vec::with_capacity(64);
    for d in 1..=4u8 {
        let rows = dataset_rows(samples, d);
        if rows.is_empty() {
            return Err(EvalError::EmptyDataset { dataset: d });
        }
        let (tr, te) = train_test_split(rows.len(), TRAIN_FRACTION, derive_seed(seed, "table2-split", u64::from(d)))?;
        let train: Vec<usize> = tr.iter().map(|&i| rows[i]).collect();
        let test: Vec<usize> = te.iter().map(|&i| rows[i]).collect();
        for inputs in InputSet::ALL {
            for regressor in RegressorKind::ALL {
                jobs.push(Job {
                    protocol: Protocol::Table2,
                    dataset: d,
                    fold: None,
                    inputs,
                    regressor,
                    seed: fit_seed(seed, Protocol::Table2, d, 0, inputs, regressor),
                    train: train.clone(),
                    test: test.clone(),
                });
            }
        }
    }
    Ok(jobs)
}

/// The 160 10-fold CV jobs on Data Set 4 (fold, then input set, then regressor).
pub fn cv10_jobs(samples: &SampleSet, seed: u64) -> Result<Vec<Job>, EvalError> {
    check_reference(samples)?;
    let rows = dataset_rows(samples, 4);
    if rows.is_empty() {
        return Err(EvalError::EmptyDataset { dataset: 4 });
    }
    let folds = kfold(rows.len(), FOLDS, derive_seed(seed, "cv10-folds", 0))?;
    let mut jobs = Vec::with_capacity(160);
    for (f, fold) in folds.iter().enumerate() {
        let test: Vec<usize> = fold.iter().map(|&i| rows[i]).collect();
        let train: Vec<usize> = complement(rows.len(), fold).into_iter().map(|i| rows[i]).collect();
        for inputs in InputSet::ALL {
            for regressor in RegressorKind::ALL {
                jobs.push(Job {
                    protocol: Protocol::Cv10,
                    dataset: 4,
                    fold: Some(f),
                    inputs,
                    regressor,
                    seed: fit_seed(seed, Protocol::Cv10, 4, f, inputs, regressor),
                    train: train.clone(),
                    test: test.clone(),
                });
            }
        }
    }
    Ok(jobs)
}

/// Fit and score one job with `hyper` (the hyperparameters of the job's regressor).
pub fn run_job(samples: &SampleSet, job: &Job, hyper: &Hyperparameters) -> Result<JobResult, EvalError> {
    let start = std::time::Instant::now();
    let fit_err = |source| EvalError::Fit {
        regressor: job.regressor.name(),
        inputs: job.inputs.name(),
        split: job.label(),
        source,
    };
    let est = Estimator::fit(samples, &job.train, hyper, job.inputs, job.seed).map_err(fit_err)?;
    let y_pred = est.predict_rows(samples, &job.test).map_err(fit_err)?;
    let y_test: Vec<f64> = job.test.iter().filter_map(|&i| samples.rows.get(i).and_then(|s| s.slip)).collect();
    let metrics = Metrics::compute(&y_test, &y_pred)?;
    Ok(JobResult { job: job.clone(), metrics, y_test, y_pred, report: est.report, seconds: start.elapsed().as_secs_f64() })
}
