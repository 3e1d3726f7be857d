//! Zero-phase filtering with second-order sections, with scipy 1.17 `signal.sosfiltfilt`
//! semantics (METHOD.md §3.1): the core's filter ([`slipsense_core::filter`], where the method
//! and its conventions are written out), on vectors the library allocates.
//!
//! The core takes its state and scratch from the caller; these functions make them. NaN or
//! infinite input propagates to the output, as in scipy.

use std::mem::MaybeUninit;

use slipsense_core::filter::{self as core_filter, FilterError, Lanes, Simd, Sink};

use super::DspError;

impl From<FilterError> for DspError {
    fn from(e: FilterError) -> DspError {
        match e {
            FilterError::EmptySos => DspError::EmptySos,
            FilterError::InvalidSos { section, what } => DspError::InvalidSos { section, what },
            FilterError::TooShort { len, padlen } => DspError::TooShort { len, padlen },
            FilterError::LengthMismatch { input, output } => DspError::LengthMismatch { input, output },
        }
    }
}

pub use core_filter::{margin, max_pole_magnitude, padlen, BackwardStart};

/// Initial states `[z0, z1]` per section for the steady state of a unit step (scipy
/// `sosfilt_zi`). Sections must have `a0 = 1` (not checked here; [`sosfiltfilt`] checks).
pub fn sosfilt_zi(sos: &[[f64; 6]]) -> Vec<[f64; 2]> {
    let mut zi = vec![[0.0; 2]; sos.len()];
    // One state per section, so the lengths agree.
    let _ = core_filter::zi(sos, &mut zi);
    zi
}

/// Causal filtering of `x` in place through the sections from the given state (scipy `sosfilt`
/// with `zi`); `state` holds the final state afterwards.
pub fn sosfilt_in_place(sos: &[[f64; 6]], state: &mut [[f64; 2]], x: &mut [f64]) {
    core_filter::filter_in_place(sos, state, x);
}

/// Zero-phase filtering (scipy `sosfiltfilt(sos, x)`, odd padding, default `padlen`), returned as
/// a new vector. Errors: no sections, a section with `a0 != 1` or a non-finite coefficient, or
/// `x.len() <= padlen` (scipy raises there too).
pub fn sosfiltfilt(sos: &[[f64; 6]], x: &[f64]) -> Result<Vec<f64>, DspError> {
    let mut out = vec![0.0; x.len()];
    sosfiltfilt_into(sos, x, &mut out)?;
    Ok(out)
}

/// [`sosfiltfilt`] writing into `out` (same length as `x`), without allocating the padded signal.
pub fn sosfiltfilt_into(sos: &[[f64; 6]], x: &[f64], out: &mut [f64]) -> Result<(), DspError> {
    core_filter::check(sos)?;
    let zi = sosfilt_zi(sos);
    let mut state = vec![[0.0; 2]; sos.len()];
    let mut scratch = vec![0.0; padlen(sos)];
    Ok(core_filter::filtfilt(sos, &zi, x, out, &mut state, &mut scratch)?)
}

/// The core's build of the three-channel loops for this processor.
fn simd() -> Simd {
    if crate::cpu::dispatch().avx {
        // SAFETY: the processor has AVX (detected at run time, unless forced portable).
        unsafe { Simd::avx() }
    } else {
        Simd::PORTABLE
    }
}

/// [`sosfiltfilt_into`] on three channels of equal length at once (e.g. `ax, ay, az`), each with
/// the same result as alone. The three recursions are independent, so running them in one loop
/// lets the processor overlap them: about 2.5x the throughput of three separate calls for the
/// two-section (order 3-4) filter.
pub fn sosfiltfilt_into3(sos: &[[f64; 6]], x: [&[f64]; 3], out: [&mut [f64]; 3]) -> Result<(), DspError> {
    core_filter::check(sos)?;
    let n = x[0].len();
    if x.iter().any(|c| c.len() != n) || out.iter().any(|c| c.len() != n) {
        let bad = x.iter().map(|c| c.len()).chain(out.iter().map(|c| c.len())).find(|&l| l != n).unwrap_or(n);
        return Err(DspError::LengthMismatch { input: n, output: bad });
    }
    let [o0, o1, o2] = out;
    let Ok(s2) = <&[[f64; 6]; 2]>::try_from(sos) else {
        sosfiltfilt_into(sos, x[0], o0)?;
        sosfiltfilt_into(sos, x[1], o1)?;
        return sosfiltfilt_into(sos, x[2], o2);
    };
    let mut right = vec![[0.0; 4]; padlen(sos)];
    let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
    core_filter::filtfilt3_forward(s2, x, &mut sink, &mut right, simd())?;
    Ok(core_filter::filtfilt3_backward(s2, &mut right, sink.out, simd())?)
}

/// [`sosfiltfilt_into3`] appending each channel's output to the end of its vector (`x[c].len()`
/// values each), so that a new output is written once, with no zero-filling pass before the
/// filter overwrites it.
pub fn sosfiltfilt_append3(sos: &[[f64; 6]], x: [&[f64]; 3], out: [&mut Vec<f64>; 3]) -> Result<(), DspError> {
    core_filter::check(sos)?;
    let n = x[0].len();
    if let Some(bad) = x.iter().map(|c| c.len()).find(|&l| l != n) {
        return Err(DspError::LengthMismatch { input: n, output: bad });
    }
    // Checked before anything is appended, so that an error leaves the vectors as they were.
    let pl = padlen(sos);
    if n <= pl {
        return Err(DspError::TooShort { len: n, padlen: pl });
    }
    let Ok(s2) = <&[[f64; 6]; 2]>::try_from(sos) else {
        for (x, o) in x.into_iter().zip(out) {
            let start = o.len();
            o.resize(start + n, 0.0);
            sosfiltfilt_into(sos, x, &mut o[start..])?;
        }
        return Ok(());
    };
    let [o0, o1, o2] = out;
    let start = [o0.len(), o1.len(), o2.len()];
    for o in [&mut *o0, &mut *o1, &mut *o2] {
        o.reserve(n);
    }
    let mut right = vec![[0.0; 4]; pl];
    let mut sink = SpareSink {
        out: [&mut o0.spare_capacity_mut()[..n], &mut o1.spare_capacity_mut()[..n], &mut o2.spare_capacity_mut()[..n]],
        i: 0,
    };
    core_filter::filtfilt3_forward(s2, x, &mut sink, &mut right, simd())?;
    assert_eq!(sink.i, n, "the forward pass writes every sample");
    // SAFETY: the forward pass wrote each of the `n` reserved values past each vector's length
    // (`sink.i == n`: one `put` per data sample, in order).
    unsafe {
        o0.set_len(start[0] + n);
        o1.set_len(start[1] + n);
        o2.set_len(start[2] + n);
    }
    let out = [&mut o0[start[0]..], &mut o1[start[1]..], &mut o2[start[2]..]];
    Ok(core_filter::filtfilt3_backward(s2, &mut right, out, simd())?)
}

/// Into slices of the data's length.
struct SliceSink<'a> {
    out: [&'a mut [f64]; 3],
    i: usize,
}

impl Sink<f64> for SliceSink<'_> {
    #[inline(always)]
    fn put(&mut self, y: Lanes<f64>) {
        let [o0, o1, o2] = &mut self.out;
        (o0[self.i], o1[self.i], o2[self.i]) = (y[0], y[1], y[2]);
        self.i += 1;
    }
}

/// Into vectors' spare room (`push` per value would check the capacity each time, which
/// slowed the forward pass to twice the backward one).
struct SpareSink<'a> {
    out: [&'a mut [MaybeUninit<f64>]; 3],
    i: usize,
}

impl Sink<f64> for SpareSink<'_> {
    #[inline(always)]
    fn put(&mut self, y: Lanes<f64>) {
        let [o0, o1, o2] = &mut self.out;
        o0[self.i].write(y[0]);
        o1[self.i].write(y[1]);
        o2[self.i].write(y[2]);
        self.i += 1;
    }
}

/// The three-axis filter's versions timed on three 100 000-sample channels through the paper's
/// 4th-order low-pass ([`crate::cpu::bench_kernels`]): ns per sample of all three axes.
#[doc(hidden)]
pub fn bench_kernels(min_s: f64) -> Vec<crate::cpu::KernelTiming> {
    use crate::cpu::{time_call, KernelTiming};
    use std::hint::black_box;
    let mut out = Vec::new();
    let Ok(sos) = crate::dsp::butter_lowpass_sos(4, 400.0, 10_000.0) else { return out };
    let Ok(s2) = <&[[f64; 6]; 2]>::try_from(&sos[..]) else { return out };
    let n = 100_000;
    let x: [Vec<f64>; 3] = std::array::from_fn(|c| (0..n).map(|i| ((i * (c + 3)) as f64 * 0.0137).sin()).collect());
    let xs = [&x[0][..], &x[1][..], &x[2][..]];
    let mut o = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut right = vec![[0.0; 4]; padlen(&sos)];
    let mut run = |simd: Simd| {
        let [o0, o1, o2] = &mut o;
        let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
        let _ = core_filter::filtfilt3_forward(s2, black_box(xs), &mut sink, &mut right, simd);
        let _ = core_filter::filtfilt3_backward(s2, &mut right, sink.out, simd);
    };
    let kernel = "zero-phase filter, three axes (preprocess)";
    let ns = 1e9 * time_call(min_s, || run(Simd::PORTABLE)) / n as f64;
    out.push(KernelTiming { kernel, path: "portable", per: "ns per sample", ns });
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX (just detected).
        let avx = unsafe { Simd::avx() };
        let ns = 1e9 * time_call(min_s, || run(avx)) / n as f64;
        out.push(KernelTiming { kernel, path: "avx", per: "ns per sample", ns });
    }
    out
}

/// The state of the forward (causal) pass after the left odd extension of a signal whose first
/// `padlen + 1` samples are `head`: the state batch [`sosfiltfilt`] has when it reaches the
/// signal's first sample ([`slipsense_core::filter::forward_state_at_start`]). Errors: `head`
/// shorter than `padlen + 1`, or invalid sections.
pub fn forward_state_at_start(sos: &[[f64; 6]], head: &[f64]) -> Result<Vec<[f64; 2]>, DspError> {
    core_filter::check(sos)?;
    let mut state = vec![[0.0; 2]; sos.len()];
    core_filter::forward_state_at_start(sos, &sosfilt_zi(sos), head, &mut state)?;
    Ok(state)
}

/// The backward pass of the zero-phase filter, in place, over `fwd` (forward outputs)
/// ([`slipsense_core::filter::backward`]). `zi` is [`sosfilt_zi`]`(sos)`; `scratch` (the
/// extension) and `state` are reused, so that a stream allocates nothing per call. Errors: a
/// `raw_tail` shorter than `padlen + 1`, or `zi` of another length than `sos`.
pub fn sosfilt_backward(
    sos: &[[f64; 6]],
    zi: &[[f64; 2]],
    fwd: &mut [f64],
    start: BackwardStart<'_, f64>,
    scratch: &mut Vec<f64>,
    state: &mut Vec<[f64; 2]>,
) -> Result<(), DspError> {
    state.clear();
    state.resize(sos.len(), [0.0; 2]);
    scratch.resize(padlen(sos), 0.0);
    Ok(core_filter::backward(sos, zi, fwd, start, state, scratch)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX build of the core's three-lane loops gives the same bits as the portable one
    /// (which runs where the processor has no AVX), and as each channel alone: vector lanes
    /// round as scalars do, nothing fused.
    #[test]
    fn avx_portable_and_single_channel_agree_bit_for_bit() {
        let sos = crate::dsp::butter_lowpass_sos(4, 400.0, 20_000.0).unwrap();
        let s2 = <&[[f64; 6]; 2]>::try_from(&sos[..]).unwrap();
        let n = 5000;
        let x: [Vec<f64>; 3] =
            std::array::from_fn(|c| (0..n).map(|i| ((i * (c + 3)) as f64 * 0.0137).sin() * 40.0 + c as f64).collect());
        let xs = [&x[0][..], &x[1][..], &x[2][..]];
        let run = |simd: Simd| {
            let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let mut right = vec![[0.0; 4]; padlen(&sos)];
            let [o0, o1, o2] = &mut out;
            let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
            core_filter::filtfilt3_forward(s2, xs, &mut sink, &mut right, simd).unwrap();
            core_filter::filtfilt3_backward(s2, &mut right, sink.out, simd).unwrap();
            out
        };
        let portable = run(Simd::PORTABLE);
        for c in 0..3 {
            assert_eq!(portable[c], sosfiltfilt(&sos, xs[c]).unwrap());
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: just detected.
            assert_eq!(run(unsafe { Simd::avx() }), portable);
        }
    }
}
