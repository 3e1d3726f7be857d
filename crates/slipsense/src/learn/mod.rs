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

pub mod ann;
mod exp;
pub mod gbm;
mod libsvm;
pub mod model;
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
    /// The samples lack an input the model needs.
    #[error("the model needs input {column}, which the samples lack")]
    MissingInput {
        /// The missing column (e.g. `ax_00`).
        column: String,
    },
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

impl From<crate::config::ConfigError> for LearnError {
    fn from(e: crate::config::ConfigError) -> Self {
        LearnError::Preprocess(Box::new(e))
    }
}
