//! (revolution: to be written)

/// Errors of pre-processing.
#[derive(Debug, thiserror::Error)]
pub enum PreprocessError {}
