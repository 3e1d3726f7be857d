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
//! - [`filter`]: step 2, the zero-phase low-pass (scipy `sosfiltfilt`), whole or streamed.
//! - [`infer`]: a fitted model applied to one revolution's inputs: the ANN (R neuralnet's
//!   `compute`), GBM and RF (their tree walks), and the min-max scaling around them, on
//!   parameters the caller holds (slices, or a model exported to bytes).
//! - [`model`]: an estimator exported for a sensor (`slipsense export`), read in place from its
//!   bytes: the format, and its prediction.
//! - [`exp`]: `e^x` of plain IEEE operations, the same bits on every CPU.

#![no_std]
#![forbid(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

pub mod exp;
pub mod filter;
pub mod infer;
pub mod model;
mod real;

pub use real::Real;
