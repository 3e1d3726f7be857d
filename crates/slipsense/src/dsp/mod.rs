//! Signal processing for METHOD.md §3: the paper's Butterworth low-pass (section IV.A.1,
//! "400 Hz ... Butterworth low-pass filtering"), applied zero-phase with scipy's `sosfiltfilt`
//! conventions, and the small numerical tools the contact-patch search uses.
//!
//! - [`butter_lowpass_sos`]: scipy `butter(N, fc, output='sos', fs=fs)`, second-order sections
//!   `[b0, b1, b2, 1, a1, a2]` with `H(z) = prod (b0 + b1 z^-1 + b2 z^-2)/(1 + a1 z^-1 + a2 z^-2)`.
//! - [`sosfiltfilt`] / [`sosfiltfilt_into`]: forward-backward filtering with odd padding and
//!   steady-state initial conditions ([`sosfilt_zi`]); the magnitude response is `|H|^2` and the
//!   phase is zero.
//! - [`cumulative_trapezoid`]: `I[k] = I[k-1] + (x[k]-x[k-1]) (y[k]+y[k-1])/2`, for `v_z`.
//! - [`parabola_vertex`], [`refine_extreme`]: the vertex of the parabola through three points,
//!   for sub-sample extremes.
//! - [`interp_linear`], [`lerp`]: linear interpolation.

mod butterworth;
mod filtfilt;
mod integrate;
mod interp;
mod lsq;
mod peaks;

pub use butterworth::{butter_lowpass_sos, MAX_ORDER};
#[doc(hidden)]
pub use filtfilt::bench_kernels as bench_filter_kernels;
pub use filtfilt::{
    forward_state_at_start, margin, max_pole_magnitude, padlen, sosfilt_backward, sosfilt_in_place, sosfilt_zi,
    sosfiltfilt, sosfiltfilt_append3, sosfiltfilt_into, sosfiltfilt_into3, BackwardStart,
};
pub use integrate::{cumulative_trapezoid, cumulative_trapezoid_into};
pub use interp::{interp_linear, lerp};
pub use lsq::ParabolaFit;
pub use peaks::{argmax, argmin, parabola_vertex, refine_extreme};

/// Errors of filter design and filtering.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DspError {
    /// The filter order is outside `1..=max`.
    #[error("Butterworth order {order} is outside 1..={max}")]
    InvalidOrder {
        /// The order asked for.
        order: usize,
        /// The largest order accepted.
        max: usize,
    },
    /// The sample rate is not a finite positive number.
    #[error("sample rate {fs_hz} Hz is not a finite positive number")]
    InvalidSampleRate {
        /// The sample rate, Hz.
        fs_hz: f64,
    },
    /// The cut-off is not inside `(0, fs/2)`.
    #[error("cut-off {cutoff_hz} Hz must lie strictly between 0 and fs/2 = {} Hz (fs = {fs_hz} Hz)", fs_hz / 2.0)]
    InvalidCutoff {
        /// The cut-off, Hz.
        cutoff_hz: f64,
        /// The sample rate, Hz.
        fs_hz: f64,
    },
    /// The pole/zero pairing ran into an impossible state (an internal error).
    #[error("filter design failed: {what}")]
    Design {
        /// What went wrong.
        what: &'static str,
    },
    /// No second-order sections were given.
    #[error("no second-order sections given")]
    EmptySos,
    /// A section is not usable.
    #[error("second-order section {section}: {what}")]
    InvalidSos {
        /// The section index.
        section: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// The signal is too short for the padding (scipy raises the same).
    #[error("signal of {len} samples is too short for sosfiltfilt: it must be longer than padlen = {padlen}")]
    TooShort {
        /// The signal length.
        len: usize,
        /// The padding length.
        padlen: usize,
    },
    /// Input and output lengths differ.
    #[error("length mismatch: input has {input} samples, output/abscissa {output}")]
    LengthMismatch {
        /// The input length.
        input: usize,
        /// The other length.
        output: usize,
    },
}
