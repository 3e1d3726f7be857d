//! The paper's evaluation protocols (METHOD.md §6), as lists of independent fit jobs.
//!
//! - **Table II** ([`table2_jobs`]): for each Data Set 1-4 (4 = the union of 1-3), one random
//!   70/30 split of that data set's revolutions, shared by every input set and regressor, so the
//!   16 cells of a data set are compared on the same test rows: 4 x 4 x 4 = 64 fits.
//! - **10-fold CV** ([`cv10_jobs`]): Data Set 4 cut into 10 random folds, shared by every input
//!   set and regressor; each fold is the test set once: 10 x 4 x 4 = 160 fits.
//!
//! Beyond the paper (METHOD.md §7), the generalisation protocols, each with every input set
//! ([`InputSet::EVERY`]) and regressor, and a spread on every estimate:
//! - **loso** ([`group_jobs`] by [`speed_label`]): leave one belt speed out, one fold per
//!   nominal `vx_kmh`;
//! - **lolo**: leave one load out (by `fz_n`);
//! - **loro**: leave one run out, blocked: all revolutions of a run are held out together, so
//!   neighbouring revolutions never straddle the split;
//! - **unseen** ([`transfer_jobs`]): train on the given campaign, test on runs simulated at
//!   conditions it has not seen ([`super::unseen`]);
//! - **holdout** ([`transfer_jobs`]): train on one samples file, test on another.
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
use crate::learn::spread::SpreadParams;
use crate::learn::{FitReport, NoProgress, Progress};
use crate::samples::{slip_fault, InputSet, Sample, SampleSet};
use crate::seed::derive_seed;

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
    /// **[beyond]** Leave one speed out.
    Loso,
    /// **[beyond]** Leave one load out.
    Lolo,
    /// **[beyond]** Leave one run out (blocked).
    Loro,
    /// **[beyond]** Train on the campaign, test on simulated unseen conditions.
    Unseen,
    /// **[beyond]** Train on one samples file, test on another.
    Holdout,
}

impl Protocol {
    /// Every protocol, the paper's first.
    pub const ALL: [Protocol; 7] = [
        Protocol::Table2,
        Protocol::Cv10,
        Protocol::Loso,
        Protocol::Lolo,
        Protocol::Loro,
        Protocol::Unseen,
        Protocol::Holdout,
    ];

    /// `table2`, `cv10`, `loso`, `lolo`, `loro`, `unseen` or `holdout`.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Table2 => "table2",
            Protocol::Cv10 => "cv10",
            Protocol::Loso => "loso",
            Protocol::Lolo => "lolo",
            Protocol::Loro => "loro",
            Protocol::Unseen => "unseen",
            Protocol::Holdout => "holdout",
        }
    }

    /// Parse a name as printed by [`Protocol::name`].
    pub fn parse(s: &str) -> Result<Protocol, EvalError> {
        Protocol::ALL
            .into_iter()
            .find(|p| p.name() == s.trim())
            .ok_or(EvalError::UnknownProtocol { name: s.to_string() })
    }

    /// Whether this is one of the paper's protocols (Table II, 10-fold CV), whose estimates carry
    /// no spread so that they cost what they always did.
    pub fn is_paper(self) -> bool {
        matches!(self, Protocol::Table2 | Protocol::Cv10)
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
    /// The held-out group of each test row (the speed, load, run or condition left out); empty
    /// for the paper's protocols.
    pub held_out: Vec<String>,
    /// Whether the fit also fits a spread model and scores each estimate's spread.
    pub spread: bool,
}

impl Job {
    /// A short label, e.g. `table2 ds1 gbm az`, `cv10 fold 3 ann ax,az` or `loso 30 km/h rf az`.
    pub fn label(&self) -> String {
        if !self.protocol.is_paper() {
            let group = match self.held_out.first() {
                Some(g) if self.held_out.iter().all(|h| h == g) => g.clone(),
                _ => "all".to_string(),
            };
            return format!("{} {} {} {}", self.protocol.name(), group, self.regressor.name(), self.inputs.name());
        }
        match self.fold {
            Some(f) => {
                format!("{} fold {} {} {}", self.protocol.name(), f + 1, self.regressor.name(), self.inputs.name())
            }
            None => {
                format!("{} ds{} {} {}", self.protocol.name(), self.dataset, self.regressor.name(), self.inputs.name())
            }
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
    /// The spread of each test prediction, when the job asked for one.
    pub spread: Option<Vec<f64>>,
    /// Per test row, why its estimate lies outside the training domain (with a spread only).
    pub flags: Vec<Option<&'static str>>,
    /// How the fit stopped.
    pub report: FitReport,
    /// Wall time of fit + predict, s.
    pub seconds: f64,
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

/// Every row has a slip reference, within the range a fit accepts
/// ([`crate::samples::slip_fault`]): a test row's reference is scored, and NRMS divides by
/// their range.
fn check_reference(samples: &SampleSet) -> Result<(), EvalError> {
    let missing = samples.rows.iter().filter(|s| s.slip.is_none()).count();
    if missing > 0 {
        return Err(EvalError::MissingReference { missing, n: samples.rows.len() });
    }
    let fault = |(i, s): (usize, &Sample)| s.slip.and_then(slip_fault).map(|what| (i + 1, what));
    if let Some((row, what)) = samples.rows.iter().enumerate().find_map(fault) {
        return Err(EvalError::BadReference { row, what });
    }
    Ok(())
}

fn fit_seed(
    seed: u64,
    protocol: Protocol,
    dataset: u8,
    fold: usize,
    inputs: InputSet,
    regressor: RegressorKind,
) -> u64 {
    let key = format!("{}/{}/{}/{}/{}", protocol.name(), dataset, fold, inputs.name(), regressor.name());
    derive_seed(seed, &key, 0)
}

/// The 64 Table II jobs (data set, then input set, then regressor).
pub fn table2_jobs(samples: &SampleSet, seed: u64) -> Result<Vec<Job>, EvalError> {
    table2_jobs_for(samples, seed, &InputSet::ALL)
}

/// The Table II jobs for the given input sets (the same splits and, for the paper's input sets,
/// the same fits as [`table2_jobs`]).
pub fn table2_jobs_for(samples: &SampleSet, seed: u64, input_sets: &[InputSet]) -> Result<Vec<Job>, EvalError> {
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
        for &inputs in input_sets {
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
                    held_out: Vec::new(),
                    spread: false,
                });
            }
        }
    }
    Ok(jobs)
}

/// The 160 10-fold CV jobs on Data Set 4 (fold, then input set, then regressor).
pub fn cv10_jobs(samples: &SampleSet, seed: u64) -> Result<Vec<Job>, EvalError> {
    cv10_jobs_for(samples, seed, &InputSet::ALL)
}

/// The 10-fold CV jobs for the given input sets (the same folds as [`cv10_jobs`]).
pub fn cv10_jobs_for(samples: &SampleSet, seed: u64, input_sets: &[InputSet]) -> Result<Vec<Job>, EvalError> {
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
        for &inputs in input_sets {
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
                    held_out: Vec::new(),
                    spread: false,
                });
            }
        }
    }
    Ok(jobs)
}

/// Fit and score one job with `hyper` (the hyperparameters of the job's regressor).
pub fn run_job(samples: &SampleSet, job: &Job, hyper: &Hyperparameters) -> Result<JobResult, EvalError> {
    run_job_with_progress(samples, job, hyper, &NoProgress)
}

/// [`run_job`], reporting the fit's progress.
pub fn run_job_with_progress(
    samples: &SampleSet,
    job: &Job,
    hyper: &Hyperparameters,
    progress: &dyn Progress,
) -> Result<JobResult, EvalError> {
    let start = std::time::Instant::now();
    let fit_err = |source| EvalError::Fit {
        regressor: job.regressor.name(),
        inputs: job.inputs.name(),
        split: job.label(),
        source,
    };
    let (train, params) = (&job.train, &SpreadParams::default());
    let est = if job.spread {
        Estimator::fit_with_spread(samples, train, hyper, job.inputs, job.seed, params, progress)
    } else {
        Estimator::fit_with_progress(samples, train, hyper, job.inputs, job.seed, progress)
    }
    .map_err(fit_err)?;
    let (y_pred, spread, flags) = if job.spread {
        let (y_pred, spread) = est.predict_rows_with_spread(samples, &job.test).map_err(fit_err)?;
        let flags = job.test.iter().map(|&i| samples.rows.get(i).and_then(|s| est.domain_flag(s))).collect();
        (y_pred, Some(spread), flags)
    } else {
        (est.predict_rows(samples, &job.test).map_err(fit_err)?, None, Vec::new())
    };
    let y_test: Vec<f64> = job.test.iter().filter_map(|&i| samples.rows.get(i).and_then(|s| s.slip)).collect();
    let metrics = Metrics::compute(&y_test, &y_pred)?;
    Ok(JobResult {
        job: job.clone(),
        metrics,
        y_test,
        y_pred,
        spread,
        flags,
        report: est.report,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The loso group of a sample: its nominal belt speed, e.g. `30 km/h`.
pub fn speed_label(s: &Sample) -> String {
    format!("{} km/h", s.vx_kmh)
}

/// The lolo group of a sample: its nominal load, e.g. `4020 N`.
pub fn load_label(s: &Sample) -> String {
    format!("{} N", s.fz_n)
}

/// The loro group of a sample: its run.
pub fn run_label(s: &Sample) -> String {
    s.run.clone()
}

/// The group function of a leave-one-group-out protocol (loso, lolo, loro).
pub fn group_of(protocol: Protocol) -> Option<fn(&Sample) -> String> {
    match protocol {
        Protocol::Loso => Some(speed_label),
        Protocol::Lolo => Some(load_label),
        Protocol::Loro => Some(run_label),
        _ => None,
    }
}

/// Leave-one-group-out jobs over every row of `samples`: one fold per distinct `group` value (in
/// sorted order), whose rows are the test rows and every other row the training rows; then
/// input set, then regressor. Every job fits a spread. At least two groups are needed.
pub fn group_jobs(
    samples: &SampleSet,
    protocol: Protocol,
    group: fn(&Sample) -> String,
    input_sets: &[InputSet],
    seed: u64,
) -> Result<Vec<Job>, EvalError> {
    check_reference(samples)?;
    let labels: Vec<String> = samples.rows.iter().map(group).collect();
    let mut groups = labels.clone();
    groups.sort();
    groups.dedup();
    if groups.len() < 2 {
        return Err(EvalError::TooFewGroups { protocol: protocol.name(), n: groups.len() });
    }
    let mut jobs = Vec::new();
    for (f, g) in groups.iter().enumerate() {
        let (test, train): (Vec<usize>, Vec<usize>) = (0..labels.len()).partition(|&i| &labels[i] == g);
        for &inputs in input_sets {
            for regressor in RegressorKind::ALL {
                jobs.push(Job {
                    protocol,
                    dataset: 4,
                    fold: Some(f),
                    inputs,
                    regressor,
                    seed: fit_seed(seed, protocol, 4, f, inputs, regressor),
                    train: train.clone(),
                    held_out: vec![g.clone(); test.len()],
                    test: test.clone(),
                    spread: true,
                });
            }
        }
    }
    Ok(jobs)
}

/// Train-on-one, test-on-another jobs (unseen, holdout): `samples` holds the training rows
/// first (`0..n_train`) and the test rows after them, `held_out[k]` naming the group of test row
/// `n_train + k` (e.g. the unseen condition). One job per input set and regressor, scored on
/// every test row; [`protocol_rows`] breaks it down by group. Every job fits a spread.
pub fn transfer_jobs(
    samples: &SampleSet,
    protocol: Protocol,
    n_train: usize,
    held_out: &[String],
    input_sets: &[InputSet],
    seed: u64,
) -> Result<Vec<Job>, EvalError> {
    check_reference(samples)?;
    let n = samples.rows.len();
    if n_train == 0 || n_train >= n {
        return Err(EvalError::TooFewRows {
            what: "train and test sets",
            n: n_train.min(n.saturating_sub(n_train)),
            need: 1,
        });
    }
    if held_out.len() != n - n_train {
        return Err(EvalError::Length { expected: n - n_train, got: held_out.len() });
    }
    let train: Vec<usize> = (0..n_train).collect();
    let test: Vec<usize> = (n_train..n).collect();
    let mut jobs = Vec::new();
    for &inputs in input_sets {
        for regressor in RegressorKind::ALL {
            jobs.push(Job {
                protocol,
                dataset: 4,
                fold: None,
                inputs,
                regressor,
                seed: fit_seed(seed, protocol, 4, 0, inputs, regressor),
                train: train.clone(),
                test: test.clone(),
                held_out: held_out.to_vec(),
                spread: true,
            });
        }
    }
    Ok(jobs)
}

/// The fraction of rows with `|y - y_hat| <= 2 spread`.
pub fn coverage(y: &[f64], y_hat: &[f64], spread: &[f64]) -> f64 {
    let n = y.len().min(y_hat.len()).min(spread.len());
    if n == 0 {
        return f64::NAN;
    }
    let hit = (0..n).filter(|&i| (y[i] - y_hat[i]).abs() <= 2.0 * spread[i]).count();
    hit as f64 / n as f64
}

/// One row of a protocol table: one held-out group (`held_out` = its label) or all held-out
/// rows pooled (`held_out` = `pooled`), of one input set and regressor.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ProtocolRow {
    /// The input set.
    pub inputs: InputSet,
    /// The regressor.
    pub regressor: RegressorKind,
    /// The held-out group, or `pooled`.
    pub held_out: String,
    /// Training rows (for `pooled`: of the first fold).
    pub n_train: usize,
    /// The metrics over the group's rows; `None` where they are undefined (e.g. one slip value).
    pub metrics: Option<Metrics>,
    /// Held-out rows.
    pub n_test: usize,
    /// Fraction of rows with `|error| <= 2 spread`.
    pub coverage: f64,
    /// The mean spread of the rows, percentage points of slip.
    pub mean_spread_pp: f64,
    /// The mean spread over the RMSE: how wide the spread is for the error it covers (about 0.5
    /// for a spread that is one standard error of unbiased Gaussian errors, far above 1 for one
    /// that covers by being huge).
    pub spread_rmse: f64,
    /// Fraction of rows flagged outside the training domain.
    pub flagged: f64,
    /// Summed fit + predict seconds.
    pub seconds: f64,
}

/// The label of the pooled row.
pub const POOLED: &str = "pooled";

/// A protocol's table: per input set and regressor (in the order of `results`), one row per
/// held-out group (in order of first appearance) and a `pooled` row over all held-out rows of
/// every fold (the NRMS of their concatenation, not a mean of the folds' NRMS).
pub fn protocol_rows(results: &[JobResult]) -> Vec<ProtocolRow> {
    let mut keys: Vec<(InputSet, RegressorKind)> = Vec::new();
    for r in results {
        if !keys.contains(&(r.job.inputs, r.job.regressor)) {
            keys.push((r.job.inputs, r.job.regressor));
        }
    }
    let mut out = Vec::new();
    for (inputs, regressor) in keys {
        let rs: Vec<&JobResult> =
            results.iter().filter(|r| r.job.inputs == inputs && r.job.regressor == regressor).collect();
        let mut groups: Vec<&str> = Vec::new();
        for r in &rs {
            for g in &r.job.held_out {
                if !groups.contains(&g.as_str()) {
                    groups.push(g);
                }
            }
        }
        let mut pooled = Pool::default();
        for g in &groups {
            let mut pool = Pool::default();
            let mut n_train = 0;
            for r in &rs {
                let before = pool.y.len();
                pool.add(r, |h| h == *g);
                if pool.y.len() > before {
                    n_train = r.job.train.len();
                }
            }
            out.push(pool.row(inputs, regressor, g, n_train));
        }
        for r in &rs {
            pooled.add(r, |_| true);
        }
        let n_train = rs.first().map_or(0, |r| r.job.train.len());
        out.push(pooled.row(inputs, regressor, POOLED, n_train));
    }
    out
}

/// Held-out rows gathered from jobs.
#[derive(Default)]
struct Pool {
    y: Vec<f64>,
    y_hat: Vec<f64>,
    spread: Vec<f64>,
    flagged: usize,
    seconds: f64,
}

impl Pool {
    fn add(&mut self, r: &JobResult, keep: impl Fn(&str) -> bool) {
        let mut any = false;
        for (k, g) in r.job.held_out.iter().enumerate() {
            if !keep(g) {
                continue;
            }
            let (Some(&y), Some(&p)) = (r.y_test.get(k), r.y_pred.get(k)) else { continue };
            any = true;
            self.y.push(y);
            self.y_hat.push(p);
            self.spread.push(r.spread.as_ref().and_then(|s| s.get(k).copied()).unwrap_or(f64::NAN));
            if r.flags.get(k).copied().flatten().is_some() {
                self.flagged += 1;
            }
        }
        if any {
            self.seconds += r.seconds;
        }
    }

    fn row(&self, inputs: InputSet, regressor: RegressorKind, held_out: &str, n_train: usize) -> ProtocolRow {
        let n = self.y.len();
        let metrics = Metrics::compute(&self.y, &self.y_hat).ok();
        let mean_spread_pp = if n == 0 { f64::NAN } else { 100.0 * self.spread.iter().sum::<f64>() / n as f64 };
        ProtocolRow {
            inputs,
            regressor,
            held_out: held_out.to_string(),
            n_train,
            metrics,
            n_test: n,
            coverage: coverage(&self.y, &self.y_hat, &self.spread),
            mean_spread_pp,
            spread_rmse: metrics.map_or(f64::NAN, |m| mean_spread_pp / m.rmse_pp),
            flagged: if n == 0 { f64::NAN } else { self.flagged as f64 / n as f64 },
            seconds: self.seconds,
        }
    }
}
