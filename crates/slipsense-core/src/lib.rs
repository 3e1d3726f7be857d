//! The per-revolution steps of slipsense (METHOD.md §3) without `std` and without a heap: the
//! core a tire sensor's MCU runs, and the one definition the `slipsense` library's batch and
//! online paths call.
//!
//! Everything here takes and returns values and slices the caller owns: buffers are sized by
//! the caller (from the sample rate, the slowest speed and the filter's margin), nothing
//! allocates, and every error is a value. The steps are generic over the float type
//! ([`Real`]): `f64` gives the library's results bit for bit, `f32` suits an MCU without a
//! double-precision FPU.
//!
//! - [`scan`]: step 1 on raw samples (validity, gaps, clipping, the segments' bounds) and
//!   step 4's encoder unwrap.
//! - [`passages`]: steps 3 and 4, the patch passages and the revolutions they count.
//! - [`patch`]: step 5, a revolution's span, saturation, and points B and D of `v_z`.
//! - [`window`]: steps 6-8, the angle model, the width check, the window and the features.
//! - [`filter`]: step 2, the zero-phase low-pass (scipy `sosfiltfilt`), whole or streamed.
//! - [`infer`]: a fitted model applied to one revolution's inputs: the ANN (R neuralnet's
//!   `compute`), GBM and RF (their tree walks), and the min-max scaling around them, on
//!   parameters the caller holds (slices, or a model exported to bytes).
//! - [`model`]: an estimator exported for a sensor (`slipsense export`), read in place from its
//!   bytes: the format, and its prediction.
//! - [`numeric`]: parabola vertices, sub-sample extremes, argmax/argmin, least-squares parabolas.
//! - [`exp`]: `e^x` of plain IEEE operations, the same bits on every CPU.

#![no_std]
#![forbid(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

pub mod exp;
pub mod filter;
pub mod infer;
pub mod model;
pub mod numeric;
pub mod passages;
pub mod patch;
mod real;
pub mod scan;
pub mod window;

pub use real::Real;

/// Why a revolution gave no sample: what batch counts, and what a stream's skip events name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkipReason {
    /// No usable patch (no B/D, or a revolution without a passage).
    NoPatch,
    /// Patch width outside the configured range.
    Width,
    /// The revolution touches a time gap.
    Gap,
    /// The revolution holds clipped samples.
    Saturation,
    /// The revolution touches a non-finite sample.
    Nan,
}

impl SkipReason {
    /// The name used in `flag` (`skip:<name>`).
    pub fn name(self) -> &'static str {
        self.flag().strip_prefix("skip:").unwrap_or_default()
    }

    /// The `flag` of an estimate of a revolution skipped for this reason.
    pub fn flag(self) -> &'static str {
        match self {
            SkipReason::NoPatch => "skip:no_patch",
            SkipReason::Width => "skip:width",
            SkipReason::Gap => "skip:gap",
            SkipReason::Saturation => "skip:saturation",
            SkipReason::Nan => "skip:nan",
        }
    }
}

/// What lies beyond a segment's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bound {
    /// The recording's first or last sample.
    #[default]
    End,
    /// A time gap.
    Gap,
    /// Non-finite samples.
    Nan,
    /// A stream: the samples so far of a segment still running (a span that reaches it is not
    /// in yet; a revolution is refined only once its span is).
    Open,
}

impl Bound {
    /// The outcome for a revolution whose span crosses this boundary.
    pub fn outcome(self) -> Outcome {
        match self {
            Bound::End => Outcome::Edge,
            Bound::Gap => Outcome::Skip(SkipReason::Gap),
            Bound::Nan => Outcome::Skip(SkipReason::Nan),
            Bound::Open => Outcome::Skip(SkipReason::NoPatch),
        }
    }
}

/// A contiguous stretch of finite samples without gaps: `[a, b)`, with what lies beyond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First sample.
    pub a: usize,
    /// One past the last sample.
    pub b: usize,
    /// What lies before it.
    pub left: Bound,
    /// What lies after it.
    pub right: Bound,
}

/// What became of a revolution that gave no sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Incomplete, at the recording's start or end: neither a sample nor a skip.
    Edge,
    /// Skipped, for this reason.
    Skip(SkipReason),
}
