//! (learn: to be written)

/// Errors of this area.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {}
