//! The crate-wide error: one variant per area, each wrapping that area's own error enum.

/// Any slipsense failure. Each area (recording, dsp, ...) has its own enum; this one only
/// gathers them so that a caller running a whole pipeline can use one `Result`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading, validating or writing a recording, manifest or channel map.
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    /// Filter design or filtering.
    #[error(transparent)]
    Dsp(#[from] crate::dsp::DspError),
    /// The simulator or its plan.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// Pre-processing settings: out of range, unknown, or a document that does not parse.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// Pre-processing a recording into revolutions.
    #[error(transparent)]
    Preprocess(#[from] crate::revolution::PreprocessError),
    /// Reading or writing samples.
    #[error(transparent)]
    Samples(#[from] crate::samples::SampleError),
    /// Fitting, applying, saving or loading a model.
    #[error(transparent)]
    Learn(#[from] crate::learn::LearnError),
    /// Evaluation protocols.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// Tables, figures and the report.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
}
