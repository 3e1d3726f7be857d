//! Evaluation (METHOD.md §6): NRMS and the paper's protocols.
//!
//! - [`metrics`]: NRMS by range (the headline), RMSE in slip percentage points, NRMS by sd and
//!   by RMS.
//! - [`split`]: seeded 70/30 splits and k folds.
//! - [`protocol`]: Table II (Data Sets 1-4 x 4 input sets x 4 regressors, 70/30) and 10-fold CV
//!   on Data Set 4, as lists of independent fit jobs that a caller may run in parallel; and
//!   beyond the paper (§7) leave-one-speed/load/run-out, unseen conditions and holdout.
//! - [`unseen`]: **[beyond]** the unseen conditions, simulated and pre-processed in memory.

pub mod metrics;
pub mod protocol;
pub mod split;
pub mod unseen;

pub use metrics::Metrics;

/// Errors of evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Predictions and references differ in length.
    #[error("{got} predictions for {expected} reference values")]
    Length {
        /// Reference values.
        expected: usize,
        /// Predictions.
        got: usize,
    },
    /// Too few rows for the computation.
    #[error("{what} needs at least {need} rows, got {n}")]
    TooFewRows {
        /// What needed them.
        what: &'static str,
        /// Rows given.
        n: usize,
        /// Rows needed.
        need: usize,
    },
    /// A reference or prediction is NaN or infinite.
    #[error("non-finite value at row {index}")]
    NonFinite {
        /// The row.
        index: usize,
    },
    /// Every reference value is the same, so NRMS (by range) is undefined.
    #[error("all reference values equal {value}: NRMS by range is undefined")]
    ConstantReference {
        /// The value.
        value: f64,
    },
    /// A training fraction outside (0, 1).
    #[error("invalid training fraction {frac}: must be in (0, 1)")]
    InvalidFraction {
        /// The fraction given.
        frac: f64,
    },
    /// Fewer than two folds.
    #[error("invalid fold count {k}: must be at least 2")]
    InvalidFolds {
        /// The count given.
        k: usize,
    },
    /// The samples lack the slip reference the protocols evaluate against.
    #[error("{missing} of {n} samples have no slip reference; evaluation needs it on every row")]
    MissingReference {
        /// Rows without slip.
        missing: usize,
        /// Rows in all.
        n: usize,
    },
    /// A slip reference outside the range a fit accepts ([`crate::samples::slip_fault`]).
    #[error("row {row}: slip {what}")]
    BadReference {
        /// The row (1-based).
        row: usize,
        /// What is wrong, led by the value.
        what: String,
    },
    /// A data set the protocol needs has no rows.
    #[error("data set {dataset} has no samples")]
    EmptyDataset {
        /// The data set.
        dataset: u8,
    },
    /// A leave-one-group-out protocol found fewer than two groups.
    #[error("{protocol} needs at least two groups to leave out, the samples have {n}")]
    TooFewGroups {
        /// The protocol.
        protocol: &'static str,
        /// Groups found.
        n: usize,
    },
    /// Simulating the unseen conditions failed.
    #[error("unseen conditions: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// Pre-processing a simulated unseen run failed.
    #[error("unseen run {run}: {source}")]
    Preprocess {
        /// The run.
        run: String,
        /// The error.
        source: crate::revolution::PreprocessError,
    },
    /// A fit failed.
    #[error("{regressor} on {inputs}, {split}: {source}")]
    Fit {
        /// The regressor.
        regressor: &'static str,
        /// The input set.
        inputs: &'static str,
        /// Which split or fold.
        split: String,
        /// The fit's error.
        source: crate::learn::LearnError,
    },
    /// An unknown protocol name.
    #[error("unknown protocol {name}; valid: table2, cv10, loso, lolo, loro, unseen, holdout")]
    UnknownProtocol {
        /// The name given.
        name: String,
    },
}
