//! Learning: min-max scaling (METHOD.md §4) and the four regressors of the paper (§5).
//!
//! Every regressor follows one pattern (after linfa): a plain hyperparameter struct whose
//! `Default` is the paper's setting, validated by `check()` into a `Valid...` type, which alone
//! can [`Fit`]. Fitting returns a new model type that [`Predict`]s with `&self` and says how its
//! fit stopped ([`FitReport`]).
//!
//! | regressor | R package the semantics follow | module |
//! |---|---|---|
//! | ANN, inputs-10-5-1, Rprop+ | `neuralnet` | [`ann`] |
//! | GBM, 4295 trees, 3 splits | `gbm` | [`gbm`] (on [`tree`]) |
//! | RF, 50 trees | `randomForest` | [`rf`] (on [`tree`]) |
//! | eps-SVR, RBF | `e1071` (libsvm) | [`svr`] |
//!
//! Every hyperparameter struct implements [`Params`] (after linfa's `ParamGuard`): `check` into
//! the validated type, `set` by `--set` key under one rule, and its documented defaults as a
//! table of [`ParamDoc`]s. The four regressors are listed once, in the [`registry`]
//! ([`registry::RegressorKind`]): their names, aliases, parameters, fits and model-file forms.

pub mod ann;
mod exp;
pub mod export;
pub mod gbm;
mod libsvm;
pub mod model;
pub mod registry;
pub mod rf;
pub mod scale;
pub mod spread;
pub mod svr;
pub mod tree;

/// A dense row-major matrix of inputs: `n_rows` revolutions by `n_cols` window values.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Matrix {
    data: Vec<f64>,
    n_rows: usize,
    n_cols: usize,
}

impl Matrix {
    /// Wrap row-major `data`; its length must be `n_rows * n_cols`.
    pub fn new(data: Vec<f64>, n_rows: usize, n_cols: usize) -> Result<Matrix, LearnError> {
        if data.len() != n_rows * n_cols {
            return Err(LearnError::Shape { what: "matrix data", expected: n_rows * n_cols, got: data.len() });
        }
        Ok(Matrix { data, n_rows, n_cols })
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.n_cols..(i + 1) * self.n_cols]
    }

    /// Element `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.n_cols + j]
    }

    /// The row-major data.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The rows at `idx`, in that order.
    pub fn select_rows(&self, idx: &[usize]) -> Matrix {
        let mut data = Vec::with_capacity(idx.len() * self.n_cols);
        for &i in idx {
            data.extend_from_slice(self.row(i));
        }
        Matrix { data, n_rows: idx.len(), n_cols: self.n_cols }
    }

    /// An error unless every value is finite and there is at least one row and one column.
    pub fn check_finite(&self) -> Result<(), LearnError> {
        if self.n_rows == 0 || self.n_cols == 0 {
            return Err(LearnError::Empty);
        }
        match self.data.iter().position(|v| !v.is_finite()) {
            Some(k) => Err(LearnError::NonFinite { what: "input", row: k / self.n_cols, col: k % self.n_cols }),
            None => Ok(()),
        }
    }
}

/// Check a training set: non-empty, finite, `y.len() == x.n_rows()`.
pub fn check_training(x: &Matrix, y: &[f64]) -> Result<(), LearnError> {
    x.check_finite()?;
    if y.len() != x.n_rows() {
        return Err(LearnError::Shape { what: "target", expected: x.n_rows(), got: y.len() });
    }
    match y.iter().position(|v| !v.is_finite()) {
        Some(row) => Err(LearnError::NonFinite { what: "target", row, col: 0 }),
        None => Ok(()),
    }
}

/// Receives a fit's progress, from the fitting thread(s): `done` of at most `total` steps
/// (trees for GBM and RF, Rprop steps up to `stepmax` for the ANN). The library never draws
/// anything itself; the CLI turns this into a progress bar.
pub trait Progress: Sync {
    /// `done` of at most `total` steps are finished.
    fn update(&self, done: u64, total: u64);

    /// Whether the caller wants the fit stopped (e.g. Ctrl-C in Python): the ANN, GBM and RF
    /// fits ask where they report progress, at least every 100 ms of work, and stop with
    /// [`LearnError::Cancelled`]. The SVR fit cannot stop inside libsvm.
    fn cancelled(&self) -> bool {
        false
    }
}

impl<F: Fn(u64, u64) + Sync> Progress for F {
    fn update(&self, done: u64, total: u64) {
        self(done, total)
    }
}

/// A [`Progress`] that ignores every update.
pub struct NoProgress;

impl Progress for NoProgress {
    fn update(&self, _done: u64, _total: u64) {}
}

/// One hyperparameter as `--set` and `--help` know it: its key, its default written as `--set`
/// takes it, its valid range in words (the same words an [`LearnError::InvalidParameter`]
/// carries) and what it means. Its methods are the one set of parsers and range errors every
/// regressor uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamDoc {
    /// The `--set` key (also the field's name in the model file).
    pub key: &'static str,
    /// The default (the paper's setting), as `--set key=value` would write it.
    pub default: &'static str,
    /// The valid range, in words.
    pub valid: &'static str,
    /// What it is, with its unit.
    pub doc: &'static str,
}

/// The largest whole number `f64` holds exactly (2^53): above it a count written as `1e16`
/// would not be the integer the user meant.
const MAX_EXACT_COUNT: f64 = 9_007_199_254_740_992.0;

impl ParamDoc {
    /// The error for `value` outside this hyperparameter's range (or not parsing).
    pub fn invalid(&self, value: impl std::fmt::Display) -> LearnError {
        LearnError::InvalidParameter { name: self.key, value: value.to_string(), valid: self.valid }
    }

    /// `Ok` when `ok`, else the range error for `value`.
    pub fn require(&self, ok: bool, value: impl std::fmt::Display) -> Result<(), LearnError> {
        if ok {
            Ok(())
        } else {
            Err(self.invalid(value))
        }
    }

    /// Parse a number, word or flag (`f64`, `bool`, ...), surrounding blanks ignored.
    pub fn parse<T: std::str::FromStr>(&self, value: &str) -> Result<T, LearnError> {
        value.trim().parse::<T>().map_err(|_| self.invalid(value))
    }

    /// Parse a count: an integer, or a whole number in R's float notation (`1e5`), as R users
    /// write `stepmax = 1e5`.
    pub fn parse_count(&self, value: &str) -> Result<usize, LearnError> {
        let text = value.trim();
        match text.parse::<usize>() {
            Ok(v) => Ok(v),
            Err(_) => match text.parse::<f64>() {
                // `as` is exact here: a whole number in 0..=2^53
                Ok(f) if f.fract() == 0.0 && (0.0..=MAX_EXACT_COUNT).contains(&f) => Ok(f as usize),
                _ => Err(self.invalid(value)),
            },
        }
    }

    /// Parse a comma-separated list of counts (`10,5`).
    pub fn parse_counts(&self, value: &str) -> Result<Vec<usize>, LearnError> {
        value.split(',').map(|s| self.parse_count(s).map_err(|_| self.invalid(value))).collect()
    }

    /// Parse a count or `auto` (`None`).
    pub fn parse_count_or_auto(&self, value: &str) -> Result<Option<usize>, LearnError> {
        if value.trim().eq_ignore_ascii_case("auto") {
            Ok(None)
        } else {
            self.parse_count(value).map(Some)
        }
    }

    /// Parse one of `choices` (`(word, value)` pairs; the word exactly, blanks ignored).
    pub fn parse_choice<T: Copy>(&self, value: &str, choices: &[(&str, T)]) -> Result<T, LearnError> {
        choices.iter().find(|(word, _)| *word == value.trim()).map(|&(_, v)| v).ok_or_else(|| self.invalid(value))
    }
}

/// The keys of a [`ParamDoc`] table, comma-separated (the list an [`LearnError::UnknownKey`]
/// carries).
pub fn keys_of(docs: &[ParamDoc]) -> String {
    docs.iter().map(|d| d.key).collect::<Vec<_>>().join(", ")
}

/// A regressor's hyperparameters, after linfa's `ParamGuard`: a plain struct whose `Default` is
/// the paper's setting, validated by [`Params::check`] into [`Params::Checked`], the only type
/// that can [`Fit`].
///
/// [`Params::set`] is the one rule for `--set key=value`: an unknown key is refused with the
/// list of valid ones; otherwise the value is parsed ([`Params::assign`]) into a copy, the
/// whole copy is checked (so ranges that depend on each other, such as the ANN's
/// `step_min <= step_max`, hold after every `set`), and only then does it replace `self`. On
/// any error `self` is unchanged.
pub trait Params: Default + Clone + PartialEq + std::fmt::Debug {
    /// The regressor's name (`--model`, the model file's `regressor`).
    const NAME: &'static str;
    /// Every hyperparameter: key, default, valid range and meaning, in `--help` order.
    const DOCS: &'static [ParamDoc];
    /// The validated hyperparameters, the only type that can fit.
    type Checked: Fit;

    /// Validate into [`Params::Checked`]; an [`LearnError::InvalidParameter`] names the first
    /// value outside its range.
    fn check(&self) -> Result<Self::Checked, LearnError>;

    /// Parse `value` into the field `key` (one of [`Params::DOCS`]) without range checks (those
    /// are [`Params::check`]'s); an [`LearnError::InvalidParameter`] if it does not parse.
    fn assign(&mut self, key: &str, value: &str) -> Result<(), LearnError>;

    /// Set one hyperparameter from `--set key=value` (the rule in the trait's docs).
    fn set(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        if !Self::DOCS.iter().any(|d| d.key == key) {
            return Err(unknown_key::<Self>(key));
        }
        let mut next = self.clone();
        next.assign(key, value)?;
        next.check()?;
        *self = next;
        Ok(())
    }
}

/// The error for a `key` that `P` does not have, listing the valid ones.
pub fn unknown_key<P: Params>(key: &str) -> LearnError {
    LearnError::UnknownKey { regressor: P::NAME, key: key.to_string(), valid: keys_of(P::DOCS) }
}

/// Validated hyperparameters that can be fitted.
pub trait Fit {
    /// The fitted model.
    type Model: Predict;
    /// Fit on rows `x` with targets `y`. `seed` drives every random choice of the fit
    /// (start weights, bootstrap, feature draws); deterministic fits ignore it.
    fn fit(&self, x: &Matrix, y: &[f64], seed: u64) -> Result<Self::Model, LearnError> {
        self.fit_with_progress(x, y, seed, &NoProgress)
    }
    /// [`Fit::fit`], reporting progress as it goes (the same result, bit for bit).
    fn fit_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<Self::Model, LearnError>;
}

/// A fitted model.
pub trait Predict {
    /// Predict one value per row of `x`; an error if `x` has the wrong number of columns.
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError>;
    /// How the fit stopped.
    fn report(&self) -> &FitReport;
}

/// Why an iterative fit stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The convergence criterion was met (ANN: max |gradient| < threshold; SVR: KKT gap < tolerance).
    Converged,
    /// The step limit was reached first (ANN `stepmax`); the model is still usable.
    MaxSteps,
    /// A fixed amount of work was done (GBM, RF: all trees grown).
    Completed,
}

/// How a fit stopped and how much work it did (after argmin's termination reports).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitReport {
    /// Why it stopped.
    pub stop: Stop,
    /// Steps taken: Rprop steps (ANN), solver iterations (SVR), trees grown (GBM, RF).
    pub steps: usize,
    /// The final value of the stopping criterion, where there is one (ANN: max |gradient|).
    pub criterion: Option<f64>,
}

/// The core's inference error for row `row` ([`slipsense_core::infer`]).
pub(crate) fn infer_error(row: usize) -> impl Fn(slipsense_core::infer::InferError) -> LearnError {
    use slipsense_core::infer::InferError;
    move |e| match e {
        InferError::Inputs { expected, got } => LearnError::Shape { what: "input columns", expected, got },
        InferError::NonFinite { col } => LearnError::NonFinite { what: "input", row, col },
        InferError::Malformed { what } => LearnError::Shape { what, expected: 0, got: 0 },
        InferError::Scratch { needed, got } => LearnError::Shape { what: "inference scratch", expected: needed, got },
    }
}

/// Errors of fitting, applying, saving and loading models.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A hyperparameter is outside its valid range.
    #[error("invalid {name} = {value}: must be {valid}")]
    InvalidParameter {
        /// The hyperparameter's name (as for `--set`).
        name: &'static str,
        /// The rejected value, as given.
        value: String,
        /// The valid range, in words.
        valid: &'static str,
    },
    /// `--set` named a key the regressor does not have.
    #[error("unknown hyperparameter {key} for {regressor}; valid: {valid}")]
    UnknownKey {
        /// The regressor.
        regressor: &'static str,
        /// The unknown key.
        key: String,
        /// The valid keys, comma-separated.
        valid: String,
    },
    /// A regressor name that is none of the registry's (`--model`, `--regressor`).
    #[error("unknown regressor {name}; valid: {valid}")]
    UnknownRegressor {
        /// The name given.
        name: String,
        /// The valid names, comma-separated.
        valid: String,
    },
    /// No rows (or no columns) to fit or predict.
    #[error("no data: at least one row and one column are needed")]
    Empty,
    /// A NaN or infinite input or target.
    #[error("non-finite {what} at row {row}, column {col}")]
    NonFinite {
        /// `input` or `target`.
        what: &'static str,
        /// The row.
        row: usize,
        /// The column.
        col: usize,
    },
    /// Sizes disagree (e.g. a model for 20 inputs given 40).
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// What was measured.
        what: &'static str,
        /// The size expected.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// Too few rows for the hyperparameters (e.g. fewer than 2 x min_obs for a GBM split).
    #[error("too few rows: {what}")]
    TooFewRows {
        /// What needs more rows.
        what: String,
    },
    /// The fit was stopped because its [`Progress::cancelled`] said so.
    #[error("fit cancelled after {steps} steps")]
    Cancelled {
        /// Steps done before it stopped (Rprop steps, trees).
        steps: usize,
    },
    /// The SVR solver (libsvm) refused the settings or failed.
    #[error("SVR solver failed: {0}")]
    Solver(String),
    /// An iterative fit produced a non-finite value (ANN: the gradient or error overflowed).
    #[error("{what} became non-finite after {step} steps; are the inputs min-max scaled?")]
    Diverged {
        /// What became non-finite.
        what: &'static str,
        /// Weight updates done before it happened.
        step: usize,
    },
    /// A model file of another format version.
    #[error("{path}: model file format version {found}, this slipsense reads versions 1 to {expected}")]
    Version {
        /// The file.
        path: std::path::PathBuf,
        /// The file's version.
        found: u32,
        /// This build's version.
        expected: u32,
    },
    /// A model file that does not parse.
    #[error("{path}: not a slipsense model file: {what}")]
    BadModelFile {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A model file that parses but holds an impossible model ([`ModelFault`]: a tree link out of
    /// range, an empty forest, a layer size, an absurd value, ...).
    #[error("{path}: {fault}")]
    InvalidModel {
        /// The file.
        path: std::path::PathBuf,
        /// Where in the model (`gbm tree 17 node 3`) and what is wrong there (`left child 9 out
        /// of range`); boxed, to keep the error small.
        fault: Box<ModelFault>,
    },
    /// A prediction that is NaN or infinite (a model or an input far out of range); nothing is
    /// written rather than a non-finite number.
    #[error("row {row}: the prediction is {value}, not a finite number (model or input out of range)")]
    NonFinitePrediction {
        /// The row of the samples.
        row: usize,
        /// The value predicted.
        value: f64,
    },
    /// Slip labels that no fit should see: below -1 (a wheel turning backwards), above 10 (a unit
    /// error, or a sentinel such as 1e19 or 1e308 whose sum overflows), or not finite.
    #[error("slip labels: {what}; nothing was fitted")]
    BadLabels {
        /// What is wrong, naming the row.
        what: String,
    },
    /// The samples lack an input the model needs (or the label a fit needs).
    #[error("the model needs column {column}, which the samples lack (row {row} is empty)")]
    MissingInput {
        /// The missing column (e.g. `ax_00`, `slip`).
        column: String,
        /// The first row without it (1-based, as a samples file's data rows).
        row: usize,
    },
    /// An input set that divides by the `az` away level (`az/level`, ...) given samples whose
    /// level is not the physical one: an AC-coupled (IEPE) chain removes it (boxed: every fit
    /// returns this type).
    #[error(transparent)]
    UnphysicalLevel(Box<LevelFault>),
    /// Samples made with another pre-processing config than the model's training samples
    /// (boxed: the config errors are large, and every fit returns this type).
    #[error(transparent)]
    Preprocess(Box<crate::config::ConfigError>),
    /// A spread was asked of a model fitted without a spread model.
    #[error("the model has no spread model (fit it with a spread, e.g. slipsense train)")]
    NoSpread,
    /// The model file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// A sample whose `az` away level an input set divides by, though it is not the physical one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{inputs} needs az's DC level, but {run} revolution {revolution} reads {level_g:.3} g away from the patch, \
     outside 0.5-1.5 times Omega^2 r_l = {centripetal_g:.3} g at its wheel speed (an AC-coupled IEPE sensor \
     removes the level): use az-level/omega2, ax,az-level/omega2 or features/omega2"
)]
pub struct LevelFault {
    /// The input set.
    pub inputs: &'static str,
    /// The sample's run.
    pub run: String,
    /// Its revolution.
    pub revolution: usize,
    /// Its away level, g.
    pub level_g: f64,
    /// `Omega^2 r_n / g` at its wheel speed ([`crate::samples::Sample::centripetal_g`]).
    pub centripetal_g: f64,
}

/// What is wrong with a loaded model, and where: checked when a model file is loaded
/// ([`model::Estimator::from_json`]), so that a hand-edited or corrupt file is refused before it
/// predicts anything. `place` reads outermost first, e.g. `gbm tree 17 node 3`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelFault {
    /// Where in the model.
    pub place: String,
    /// What is wrong there.
    pub problem: String,
}

impl std::fmt::Display for ModelFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.place.is_empty() {
            write!(f, "{}", self.problem)
        } else {
            write!(f, "{}: {}", self.place, self.problem)
        }
    }
}

impl ModelFault {
    /// A fault at `place`.
    pub fn new(place: impl Into<String>, problem: impl Into<String>) -> ModelFault {
        ModelFault { place: place.into(), problem: problem.into() }
    }

    /// The same fault inside `outer` (`tree 17` + `node 3` = `tree 17 node 3`).
    pub fn within(self, outer: &str) -> ModelFault {
        let place = if self.place.is_empty() { outer.to_string() } else { format!("{outer} {}", self.place) };
        ModelFault { place, problem: self.problem }
    }
}

/// An error unless `v` is finite and `|v| <= bound` (see [`model::value_bound`]); `what` names
/// the value in the message.
pub(crate) fn check_value(place: impl Into<String>, what: &str, v: f64, bound: f64) -> Result<(), ModelFault> {
    if !v.is_finite() {
        return Err(ModelFault::new(place, format!("{what} {v} is not finite")));
    }
    if v.abs() > bound {
        return Err(ModelFault::new(place, format!("{what} {v:e} beyond the bound +-{bound:e}")));
    }
    Ok(())
}

/// [`check_value`] on every value of `vs`, naming the first bad one by its index.
pub(crate) fn check_values(place: &str, what: &str, vs: &[f64], bound: f64) -> Result<(), ModelFault> {
    vs.iter().enumerate().try_for_each(|(k, &v)| check_value(place, &format!("{what} {k}"), v, bound))
}

impl From<crate::config::ConfigError> for LearnError {
    fn from(e: crate::config::ConfigError) -> Self {
        LearnError::Preprocess(Box::new(e))
    }
}

#[cfg(test)]
mod tests {
    use super::ann::AnnParams;
    use super::gbm::GbmParams;
    use super::registry::{Hyperparameters, RegressorKind};
    use super::svr::SvrParams;
    use super::*;

    #[test]
    fn set_of_an_unknown_key_lists_the_valid_keys() {
        for k in RegressorKind::ALL {
            let mut h = Hyperparameters::paper(k);
            let e = h.set("no_such_key", "1").unwrap_err();
            let text = e.to_string();
            match e {
                LearnError::UnknownKey { regressor, key, valid } => {
                    assert_eq!((regressor, key.as_str()), (k.name(), "no_such_key"));
                    assert_eq!(valid, keys_of(k.params_doc()));
                }
                other => panic!("{other:?}"),
            }
            for d in k.params_doc() {
                assert!(text.contains(d.key), "{text}");
            }
            assert_eq!(h, Hyperparameters::paper(k));
        }
    }

    /// The ANN's `step_min <= step_max` is the one range that depends on another field: a `set`
    /// of either side that breaks it is refused and changes nothing.
    #[test]
    fn set_refuses_an_invalid_combination_and_leaves_the_params_unchanged() {
        let mut p = AnnParams::default();
        for (k, v) in [("step_min", "0.2"), ("step_max", "1e-11")] {
            match p.set(k, v) {
                Err(LearnError::InvalidParameter { name: "step_min", .. }) => {}
                other => panic!("{k}={v}: {other:?}"),
            }
            assert_eq!(p, AnnParams::default(), "{k}={v}");
        }
        // just inside: step_min == step_max
        p.set("step_min", "0.1").unwrap();
        assert_eq!(p.step_min, 0.1);
        assert!(p.set("step_max", "0.099").is_err());
        assert_eq!(p.step_max, 0.1);
        p.set("step_max", "0.1").unwrap();
        // a value that does not parse changes nothing either
        assert!(matches!(p.set("eta_plus", "fast"), Err(LearnError::InvalidParameter { name: "eta_plus", .. })));
        assert_eq!(p, AnnParams { step_min: 0.1, ..AnnParams::default() });
    }

    /// `set` checks the whole struct, not only the field it changes.
    #[test]
    fn set_rechecks_every_field() {
        let mut svr = SvrParams { cost: -1.0, ..SvrParams::default() };
        assert!(matches!(svr.set("gamma", "0.5"), Err(LearnError::InvalidParameter { name: "cost", .. })));
        assert_eq!(svr.gamma, SvrParams::default().gamma);
        let mut gbm = GbmParams { splits: 0, ..GbmParams::default() };
        assert!(matches!(gbm.set("trees", "10"), Err(LearnError::InvalidParameter { name: "splits", .. })));
        assert_eq!(gbm.trees, 4295);
        gbm.splits = 3;
        gbm.set("trees", "10").unwrap();
        assert_eq!(gbm.trees, 10);
    }

    #[test]
    fn shared_parsers() {
        let d = ParamDoc { key: "n", default: "1", valid: "a count", doc: "a count" };
        assert_eq!(d.parse_count(" 100000 ").unwrap(), 100_000);
        assert_eq!(d.parse_count("1e5").unwrap(), 100_000);
        assert_eq!(d.parse_count("9007199254740992").unwrap(), 9_007_199_254_740_992);
        for bad in ["2.5", "-1", "1e16", "nan", "", "ten"] {
            match d.parse_count(bad) {
                Err(LearnError::InvalidParameter { name: "n", value, valid: "a count" }) => assert_eq!(value, bad),
                other => panic!("{bad}: {other:?}"),
            }
        }
        assert_eq!(d.parse_counts("10, 5").unwrap(), vec![10, 5]);
        assert!(matches!(d.parse_counts("10,,5"), Err(LearnError::InvalidParameter { value, .. }) if value == "10,,5"));
        assert_eq!(d.parse_count_or_auto("AUTO").unwrap(), None);
        assert_eq!(d.parse_count_or_auto("4").unwrap(), Some(4));
        assert_eq!(d.parse::<f64>(" 0.25").unwrap(), 0.25);
        assert!(d.parse::<bool>("true").unwrap());
        assert!(d.parse::<bool>("yes").is_err());
        assert_eq!(d.parse_choice("b ", &[("a", 1), ("b", 2)]).unwrap(), 2);
        assert!(d.parse_choice("c", &[("a", 1), ("b", 2)]).is_err());
        assert!(d.require(true, 0).is_ok());
        assert_eq!(d.require(false, 7).unwrap_err().to_string(), "invalid n = 7: must be a count");
    }
}
