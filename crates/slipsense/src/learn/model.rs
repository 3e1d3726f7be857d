//! Model files: a fitted estimator with everything needed to apply it again (INTERFACES.md,
//! `slipsense train` / `predict`).
//!
//! An [`Estimator`] is one regressor fitted on samples: its [`Hyperparameters`] (which name the
//! regressor), the [`InputSet`] it reads, the min-max [`MinMaxScaler`] fitted on the training
//! rows (none for RF, which reads raw values, METHOD.md §4), for the ANN the target's
//! [`TargetScaler`] (METHOD.md §4), the seed, a summary of the training
//! rows, how the fit stopped, the fitted parameters, and the [`PreprocessConfig`] that made the
//! training samples. It is saved as one JSON file whose `format_version` is checked on load;
//! floats are written in round-trip form, so a model saved and loaded predicts bit-identically.
//!
//! Format versions: 2 (this build) adds `preprocess` and the ANN's target scaler; a version-1
//! file reads as trained on samples made with the default config, with no target scaler (the
//! identity). [`Estimator::predict`]
//! refuses samples made with another config than the model's ([`crate::config::check_same`]).
//!
//! Format version 2 also adds the training [`Domain`] and the optional [`SpreadModel`]
//! (METHOD.md §7, [beyond]); a version-1 file has neither.

use std::path::Path;

use super::ann::{AnnModel, AnnParams};
use super::gbm::{GbmModel, GbmParams};
use super::rf::{RfModel, RfParams};
use super::scale::{MinMaxScaler, TargetScaler};
use super::spread::{Domain, SpreadModel, SpreadParams};
use super::svr::{SvrModel, SvrParams};
use super::{Fit, FitReport, LearnError, Matrix, NoProgress, Predict, Progress};
use crate::revolution::PreprocessConfig;
use crate::samples::{InputSet, SampleSet};

/// The model file format this build writes.
pub const FORMAT_VERSION: u32 = 2;
/// The oldest model file format this build reads (version 1: no `preprocess`, read as the
/// defaults).
pub const OLDEST_FORMAT_VERSION: u32 = 1;

/// The four regressors of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegressorKind {
    /// Feed-forward network, R neuralnet semantics.
    Ann,
    /// Gradient boosting, R gbm semantics.
    Gbm,
    /// Random forest, R randomForest semantics.
    Rf,
    /// eps-SVR, R e1071 (libsvm) semantics.
    Svr,
}

impl RegressorKind {
    /// All four, in the paper's Table II row order.
    pub const ALL: [RegressorKind; 4] = [RegressorKind::Ann, RegressorKind::Gbm, RegressorKind::Rf, RegressorKind::Svr];

    /// `ann`, `gbm`, `rf` or `svr`.
    pub fn name(self) -> &'static str {
        match self {
            RegressorKind::Ann => "ann",
            RegressorKind::Gbm => "gbm",
            RegressorKind::Rf => "rf",
            RegressorKind::Svr => "svr",
        }
    }

    /// Parse a name as printed by [`RegressorKind::name`].
    pub fn parse(s: &str) -> Option<RegressorKind> {
        RegressorKind::ALL.into_iter().find(|k| k.name() == s.trim().to_ascii_lowercase())
    }

    /// Whether the inputs are min-max scaled before the fit (all but RF, METHOD.md §4).
    pub fn scales_inputs(self) -> bool {
        self != RegressorKind::Rf
    }

    /// Whether the target is min-max scaled before the fit and predictions mapped back (the ANN
    /// only, METHOD.md §4: R neuralnet's workflow, and its absolute stopping rule depends on it).
    pub fn scales_target(self) -> bool {
        self == RegressorKind::Ann
    }
}

/// One regressor's hyperparameters (defaults: the paper's settings).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "regressor", content = "hyperparameters", rename_all = "lowercase")]
pub enum Hyperparameters {
    /// ANN.
    Ann(AnnParams),
    /// GBM.
    Gbm(GbmParams),
    /// RF.
    Rf(RfParams),
    /// SVR.
    Svr(SvrParams),
}

impl Hyperparameters {
    /// The paper's settings for `kind`.
    pub fn paper(kind: RegressorKind) -> Hyperparameters {
        match kind {
            RegressorKind::Ann => Hyperparameters::Ann(AnnParams::default()),
            RegressorKind::Gbm => Hyperparameters::Gbm(GbmParams::default()),
            RegressorKind::Rf => Hyperparameters::Rf(RfParams::default()),
            RegressorKind::Svr => Hyperparameters::Svr(SvrParams::default()),
        }
    }

    /// Which regressor these are for.
    pub fn kind(&self) -> RegressorKind {
        match self {
            Hyperparameters::Ann(_) => RegressorKind::Ann,
            Hyperparameters::Gbm(_) => RegressorKind::Gbm,
            Hyperparameters::Rf(_) => RegressorKind::Rf,
            Hyperparameters::Svr(_) => RegressorKind::Svr,
        }
    }

    /// Override one hyperparameter by name (`train --set key=value`).
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        match self {
            Hyperparameters::Ann(p) => p.set(key, value),
            Hyperparameters::Gbm(p) => p.set(key, value),
            Hyperparameters::Rf(p) => p.set(key, value),
            Hyperparameters::Svr(p) => p.set(key, value),
        }
    }

    /// Validate and fit on (already scaled, where the regressor scales) inputs.
    pub fn fit(&self, x: &Matrix, y: &[f64], seed: u64, progress: &dyn Progress) -> Result<Fitted, LearnError> {
        Ok(match self {
            Hyperparameters::Ann(p) => Fitted::Ann(p.check()?.fit_with_progress(x, y, seed, progress)?),
            Hyperparameters::Gbm(p) => Fitted::Gbm(p.check()?.fit_with_progress(x, y, seed, progress)?),
            Hyperparameters::Rf(p) => Fitted::Rf(p.check()?.fit_with_progress(x, y, seed, progress)?),
            Hyperparameters::Svr(p) => Fitted::Svr(p.check()?.fit_with_progress(x, y, seed, progress)?),
        })
    }
}

/// A fitted regressor of any of the four kinds.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fitted {
    /// ANN.
    Ann(AnnModel),
    /// GBM.
    Gbm(GbmModel),
    /// RF.
    Rf(RfModel),
    /// SVR.
    Svr(SvrModel),
}

impl Fitted {
    fn inner(&self) -> &dyn Predict {
        match self {
            Fitted::Ann(m) => m,
            Fitted::Gbm(m) => m,
            Fitted::Rf(m) => m,
            Fitted::Svr(m) => m,
        }
    }
}

impl Predict for Fitted {
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        self.inner().predict(x)
    }
    fn report(&self) -> &FitReport {
        self.inner().report()
    }
}

/// A summary of the rows a model was trained on, stored in the model file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainingSummary {
    /// Training rows.
    pub rows: usize,
    /// Smallest training slip.
    pub slip_min: f64,
    /// Largest training slip.
    pub slip_max: f64,
    /// Mean training slip.
    pub slip_mean: f64,
    /// The runs the rows came from.
    pub runs: Vec<String>,
}

/// A fitted estimator: what a model file holds.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Estimator {
    /// [`FORMAT_VERSION`] (an older file is upgraded on load).
    pub format_version: u32,
    /// The slipsense version that wrote it.
    pub slipsense_version: String,
    /// Regressor and hyperparameters.
    #[serde(flatten)]
    pub hyperparameters: Hyperparameters,
    /// The input set.
    pub inputs: InputSet,
    /// The min-max scaler fitted on the training rows (none for RF).
    pub scaler: Option<MinMaxScaler>,
    /// The target's min-max scaler fitted on the training rows (ANN only; none, the identity, for
    /// the others and for version 1 files).
    #[serde(default)]
    pub target_scaler: Option<TargetScaler>,
    /// The seed of the fit.
    pub seed: u64,
    /// The training rows' summary.
    pub training: TrainingSummary,
    /// How the fit stopped.
    pub report: FitReport,
    /// The fitted parameters.
    pub fitted: Fitted,
    /// The pre-processing config of the training samples (the defaults for a version-1 file);
    /// samples given to [`Estimator::predict`] must have been made with the same one.
    #[serde(default)]
    pub preprocess: PreprocessConfig,
    /// The training domain (format 2; `None` in version 1 files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain: Option<Domain>,
    /// The spread model (format 2), when the fit was asked for one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spread: Option<SpreadModel>,
}

/// The target of every fit: each row's rig slip, or an error naming the first row without one.
pub fn slip_targets(samples: &SampleSet, rows: &[usize]) -> Result<Vec<f64>, LearnError> {
    rows.iter()
        .map(|&i| {
            samples
                .rows
                .get(i)
                .and_then(|s| s.slip)
                .ok_or(LearnError::MissingInput { column: format!("slip (row {i})") })
        })
        .collect()
}

/// The input matrix of `rows` for `inputs`, or an error naming a window column the samples lack
/// (a samples file without that axis reads as NaN there).
pub fn input_matrix(samples: &SampleSet, rows: &[usize], inputs: InputSet) -> Result<Matrix, LearnError> {
    let p = inputs.n_inputs();
    let mut data = Vec::with_capacity(rows.len() * p);
    for &i in rows {
        let s =
            samples.rows.get(i).ok_or(LearnError::Shape { what: "row index", expected: samples.rows.len(), got: i })?;
        if let Some(column) = s.missing_column(inputs) {
            return Err(LearnError::MissingInput { column: column.to_string() });
        }
        let at = data.len();
        s.push_inputs(inputs, &mut data);
        if let Some(j) = data[at..].iter().position(|v| v.is_nan()) {
            return Err(LearnError::MissingInput { column: inputs.columns().swap_remove(j) });
        }
    }
    Matrix::new(data, rows.len(), p)
}

impl Estimator {
    /// Fit `hyperparameters` on `rows` of `samples` reading `inputs`, with `seed`.
    pub fn fit(
        samples: &SampleSet,
        rows: &[usize],
        hyperparameters: &Hyperparameters,
        inputs: InputSet,
        seed: u64,
    ) -> Result<Estimator, LearnError> {
        Estimator::fit_with_progress(samples, rows, hyperparameters, inputs, seed, &NoProgress)
    }

    /// [`Estimator::fit`], reporting the fit's progress.
    pub fn fit_with_progress(
        samples: &SampleSet,
        rows: &[usize],
        hyperparameters: &Hyperparameters,
        inputs: InputSet,
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<Estimator, LearnError> {
        if rows.is_empty() {
            return Err(LearnError::Empty);
        }
        let y = slip_targets(samples, rows)?;
        let raw = input_matrix(samples, rows, inputs)?;
        let (scaler, x) = if hyperparameters.kind().scales_inputs() {
            let scaler = MinMaxScaler::fit(&raw)?;
            let x = scaler.transform(&raw)?;
            (Some(scaler), x)
        } else {
            (None, raw)
        };
        let target_scaler = if hyperparameters.kind().scales_target() { Some(TargetScaler::fit(&y)?) } else { None };
        let fitted = match &target_scaler {
            Some(t) => hyperparameters.fit(&x, &t.scale(&y), seed, progress)?,
            None => hyperparameters.fit(&x, &y, seed, progress)?,
        };
        let n = y.len() as f64;
        let mut runs: Vec<String> = rows.iter().filter_map(|&i| samples.rows.get(i).map(|s| s.run.clone())).collect();
        runs.sort();
        runs.dedup();
        let training = TrainingSummary {
            rows: rows.len(),
            slip_min: y.iter().copied().fold(f64::INFINITY, f64::min),
            slip_max: y.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            slip_mean: y.iter().sum::<f64>() / n,
            runs,
        };
        Ok(Estimator {
            format_version: FORMAT_VERSION,
            slipsense_version: env!("CARGO_PKG_VERSION").to_string(),
            hyperparameters: hyperparameters.clone(),
            inputs,
            scaler,
            target_scaler,
            seed,
            training,
            report: fitted.report().clone(),
            fitted,
            preprocess: samples.preprocess_config(),
            domain: Some(Domain::of(rows.iter().filter_map(|&i| samples.rows.get(i)))),
            spread: None,
        })
    }

    /// An error unless `samples` were made with the model's pre-processing config, naming each
    /// setting that differs.
    pub fn check_samples(&self, samples: &SampleSet) -> Result<(), LearnError> {
        Ok(crate::config::check_same(&samples.preprocess_config(), &self.preprocess)?)
    }

    /// Fit the spread model on the same training `rows` the estimator was fitted on (their
    /// inputs and slip); its random choices come from the estimator's seed.
    pub fn fit_spread(&mut self, samples: &SampleSet, rows: &[usize], params: &SpreadParams) -> Result<(), LearnError> {
        let y = slip_targets(samples, rows)?;
        let raw = input_matrix(samples, rows, self.inputs)?;
        let own = match &self.fitted {
            Fitted::Rf(rf) => Some((rf, self.seed)),
            _ => None,
        };
        let conditions: Vec<_> = rows.iter().filter_map(|&i| samples.rows.get(i)).map(|s| (s.vx_kmh, s.fz_n)).collect();
        let seed = crate::eval::protocol::derive_seed(self.seed, "spread", 0);
        self.spread = Some(SpreadModel::fit(&raw, &y, &conditions, own, params, seed)?);
        Ok(())
    }

    /// Predict the slip of `rows` of `samples` and the spread of each estimate (slip ratio):
    /// `|error| <= 2 spread` on the calibrated fraction of rows, growing with their distance from
    /// the training speeds and loads ([`crate::learn::spread`]).
    pub fn predict_rows_with_spread(
        &self,
        samples: &SampleSet,
        rows: &[usize],
    ) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        self.check_samples(samples)?;
        let model = self.spread.as_ref().ok_or(LearnError::NoSpread)?;
        let raw = input_matrix(samples, rows, self.inputs)?;
        let y_hat = self.predict_raw(&raw)?;
        let own = match &self.fitted {
            Fitted::Rf(rf) => Some(rf),
            _ => None,
        };
        // A version-1 file has no domain: no distance terms.
        let distances: Vec<(f64, f64)> = rows
            .iter()
            .map(|&i| match (&self.domain, samples.rows.get(i)) {
                (Some(d), Some(s)) => d.distance(s),
                _ => (f64::NAN, f64::NAN),
            })
            .collect();
        let spread = model.spread(&raw, &y_hat, &distances, own)?;
        Ok((y_hat, spread))
    }

    /// Predict the slip of every row of `samples` with the spread of each estimate.
    pub fn predict_with_spread(&self, samples: &SampleSet) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        let rows: Vec<usize> = (0..samples.rows.len()).collect();
        self.predict_rows_with_spread(samples, &rows)
    }

    /// Why an estimate of `s` lies outside the training domain (`speed`, `load`, `window
    /// level`), or `None` (also for a version 1 model file, which stores no domain).
    pub fn domain_flag(&self, s: &crate::samples::Sample) -> Option<&'static str> {
        self.domain.as_ref().and_then(|d| d.flag(s))
    }

    /// Predict the slip of `rows` of `samples` (which must have been made with the model's
    /// pre-processing config, [`Estimator::check_samples`]).
    pub fn predict_rows(&self, samples: &SampleSet, rows: &[usize]) -> Result<Vec<f64>, LearnError> {
        self.check_samples(samples)?;
        let raw = input_matrix(samples, rows, self.inputs)?;
        self.predict_raw(&raw)
    }

    /// Predict the slip of every row of `samples` (made with the model's pre-processing config).
    pub fn predict(&self, samples: &SampleSet) -> Result<Vec<f64>, LearnError> {
        let rows: Vec<usize> = (0..samples.rows.len()).collect();
        self.predict_rows(samples, &rows)
    }

    /// Predict from unscaled window values (the scalers, if any, are applied here).
    pub fn predict_raw(&self, raw: &Matrix) -> Result<Vec<f64>, LearnError> {
        let mut pred = match &self.scaler {
            Some(s) => self.fitted.predict(&s.transform(raw)?)?,
            None => self.fitted.predict(raw)?,
        };
        if let Some(t) = &self.target_scaler {
            t.unscale(&mut pred);
        }
        Ok(pred)
    }

    /// Save as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        let json = serde_json::to_vec(self)
            .map_err(|e| LearnError::BadModelFile { path: path.to_path_buf(), what: e.to_string() })?;
        crate::util::write_bytes_atomic(path, &json)
            .map_err(|source| LearnError::Io { path: path.to_path_buf(), source })
    }

    /// Load a model file, checking its format version before anything else.
    pub fn load(path: &Path) -> Result<Estimator, LearnError> {
        let bytes = std::fs::read(path).map_err(|source| LearnError::Io { path: path.to_path_buf(), source })?;
        Estimator::from_json(&bytes, path)
    }

    /// Parse a model file's bytes (`path` only names it in errors).
    pub fn from_json(bytes: &[u8], path: &Path) -> Result<Estimator, LearnError> {
        let bad = |what: String| LearnError::BadModelFile { path: path.to_path_buf(), what };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| bad(e.to_string()))?;
        let found = value
            .get("format_version")
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| bad("no format_version".to_string()))?;
        if !(u64::from(OLDEST_FORMAT_VERSION)..=u64::from(FORMAT_VERSION)).contains(&found) {
            return Err(LearnError::Version {
                path: path.to_path_buf(),
                found: u32::try_from(found).unwrap_or(u32::MAX),
                expected: FORMAT_VERSION,
            });
        }
        let mut est: Estimator = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        // Read into this version's struct (a version-1 file got the default config), it is now
        // this version's model, and saves as such.
        est.format_version = FORMAT_VERSION;
        Ok(est)
    }
}
