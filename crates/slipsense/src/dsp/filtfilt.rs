//! Zero-phase filtering with second-order sections, with scipy 1.17 `signal.sosfiltfilt`
//! semantics (METHOD.md §3.1).
//!
//! Each section `[b0, b1, b2, 1, a1, a2]` runs in direct form II transposed, as scipy's `sosfilt`:
//!
//! ```text
//! y[n]  = b0*x[n] + z0
//! z0   <- b1*x[n] - a1*y[n] + z1
//! z1   <- b2*x[n] - a2*y[n]
//! ```
//!
//! `sosfiltfilt(sos, x)`:
//! 1. `padlen = 3*(2*n_sections + 1 - min(#{b2 == 0}, #{a2 == 0}))`; `x.len()` must exceed it;
//! 2. odd extension by `padlen` at each end: `2*x[0] - x[padlen..1]`, `x`, `2*x[N-1] - x[N-2..]`;
//! 3. forward pass from the steady state `zi * e[0]` (`zi` of [`sosfilt_zi`], `e` the extended
//!    signal), then a backward pass over the reversed output from `zi * y_last`;
//! 4. the `padlen` samples at each end are dropped.
//!
//! `sosfilt_zi`: per section, scipy's `lfilter_zi` (the state of a unit step's steady state),
//! the solution of `[[1 + a1, -1], [a2, 1]] zi = [b1 - a1*b0, b2 - a2*b0]` (mathematically
//! `z0 = (B0 + B1)/(1 + a1 + a2)`, `z1 = B1 - a2*z0`; solved as LAPACK does, to match scipy's
//! rounding), scaled by the DC gain `prod sum(b)/sum(a)` of the sections before it.
//!
//! The passes run all sections in one sweep per sample and allocate only `2*padlen` samples of
//! scratch, so [`sosfiltfilt_into`] costs about one multiply-add chain per coefficient per
//! sample. NaN or infinite input propagates to the output, as in scipy.

use super::DspError;

/// The number of samples scipy's `sosfiltfilt` pads each end with (odd extension):
/// `3*(2*n_sections + 1 - min(#{b2 == 0}, #{a2 == 0}))`.
pub fn padlen(sos: &[[f64; 6]]) -> usize {
    let zb = sos.iter().filter(|s| s[2] == 0.0).count();
    let za = sos.iter().filter(|s| s[5] == 0.0).count();
    3 * (2 * sos.len() + 1 - zb.min(za))
}

fn validate(sos: &[[f64; 6]]) -> Result<(), DspError> {
    if sos.is_empty() {
        return Err(DspError::EmptySos);
    }
    for (i, s) in sos.iter().enumerate() {
        if s.iter().any(|c| !c.is_finite()) {
            return Err(DspError::InvalidSos { section: i, what: "non-finite coefficient" });
        }
        if s[3] != 1.0 {
            return Err(DspError::InvalidSos { section: i, what: "a0 is not 1" });
        }
    }
    Ok(())
}

/// Initial states `[z0, z1]` per section for the steady state of a unit step (scipy
/// `sosfilt_zi`). Sections must have `a0 = 1` (not checked here; [`sosfiltfilt`] checks).
pub fn sosfilt_zi(sos: &[[f64; 6]]) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sos.iter()
        .map(|s| {
            let [b0, b1, b2, _, a1, a2] = *s;
            let [z0, z1] = lfilter_zi2(b0, b1, b2, a1, a2);
            let zi = [scale * z0, scale * z1];
            scale *= (b0 + b1 + b2) / (1.0 + a1 + a2);
            zi
        })
        .collect()
}

/// scipy `lfilter_zi` for one section: the solution of `(I - A^T) zi = B` with
/// `I - A^T = [[1 + a1, -1], [a2, 1]]` and `B = [b1 - a1*b0, b2 - a2*b0]`, computed as LAPACK
/// `dgesv` (OpenBLAS) does for a 2x2 system, so that the result matches scipy to the last bit:
/// partial pivoting on the first column, `l = m10 * (1/m00)`, `y1 = fma(-l, y0, rhs1)`, then back
/// substitution by division.
fn lfilter_zi2(b0: f64, b1: f64, b2: f64, a1: f64, a2: f64) -> [f64; 2] {
    let mut m = [[1.0 + a1, -1.0], [a2, 1.0]];
    let mut rhs = [b1 - a1 * b0, b2 - a2 * b0];
    if m[1][0].abs() > m[0][0].abs() {
        m.swap(0, 1);
        rhs.swap(0, 1);
    }
    let l = m[1][0] * (1.0 / m[0][0]);
    let u11 = m[1][1] - l * m[0][1];
    let y1 = (-l).mul_add(rhs[0], rhs[1]);
    let x1 = y1 / u11;
    let x0 = (rhs[0] - m[0][1] * x1) / m[0][0];
    [x0, x1]
}

/// One sample through the cascade: returns the last section's output and updates `state`.
#[inline(always)]
fn step(sos: &[[f64; 6]], state: &mut [[f64; 2]], x: f64) -> f64 {
    let mut v = x;
    for (s, z) in sos.iter().zip(state.iter_mut()) {
        let y = s[0] * v + z[0];
        z[0] = s[1] * v - s[4] * y + z[1];
        z[1] = s[2] * v - s[5] * y;
        v = y;
    }
    v
}

fn init(state: &mut [[f64; 2]], zi: &[[f64; 2]], v: f64) {
    for (z, i) in state.iter_mut().zip(zi.iter()) {
        *z = [i[0] * v, i[1] * v];
    }
}

/// Causal filtering of `x` in place through the sections from the given state (scipy `sosfilt`
/// with `zi`); `state` holds the final state afterwards.
pub fn sosfilt_in_place(sos: &[[f64; 6]], state: &mut [[f64; 2]], x: &mut [f64]) {
    run(sos, state, x.iter_mut());
}

/// The cascade over the samples `it` yields, in that order, in place.
#[inline(always)]
fn run<'a>(sos: &[[f64; 6]], state: &mut [[f64; 2]], it: impl Iterator<Item = &'a mut f64>) {
    match (sos, state) {
        // The paper's order-4 filter: two sections, unrolled, state in registers.
        ([s0, s1], [z0, z1]) => {
            let (mut u0, mut u1, mut w0, mut w1) = (z0[0], z0[1], z1[0], z1[1]);
            for v in it {
                let x0 = *v;
                let y0 = s0[0] * x0 + u0;
                u0 = s0[1] * x0 - s0[4] * y0 + u1;
                u1 = s0[2] * x0 - s0[5] * y0;
                let y1 = s1[0] * y0 + w0;
                w0 = s1[1] * y0 - s1[4] * y1 + w1;
                w1 = s1[2] * y0 - s1[5] * y1;
                *v = y1;
            }
            *z0 = [u0, u1];
            *z1 = [w0, w1];
        }
        (sos, state) => {
            for v in it {
                *v = step(sos, state, *v);
            }
        }
    }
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
    validate(sos)?;
    filtfilt_one(sos, x, out)
}

fn filtfilt_one(sos: &[[f64; 6]], x: &[f64], out: &mut [f64]) -> Result<(), DspError> {
    let n = x.len();
    if out.len() != n {
        return Err(DspError::LengthMismatch { input: n, output: out.len() });
    }
    let pl = padlen(sos);
    if n <= pl {
        return Err(DspError::TooShort { len: n, padlen: pl });
    }
    let (Some(&first), Some(&last)) = (x.first(), x.last()) else {
        return Err(DspError::TooShort { len: n, padlen: pl });
    };
    let zi = sosfilt_zi(sos);
    let mut state = vec![[0.0; 2]; sos.len()];

    // Odd extensions: left[j] = 2*x[0] - x[pl - j], right[j] = 2*x[n-1] - x[n-2-j].
    let mut left: Vec<f64> = x[1..=pl].iter().rev().map(|&v| 2.0 * first - v).collect();
    let mut right: Vec<f64> = x[n - 1 - pl..n - 1].iter().rev().map(|&v| 2.0 * last - v).collect();
    out.copy_from_slice(x);

    // Forward.
    let e0 = left.first().copied().unwrap_or(first);
    init(&mut state, &zi, e0);
    sosfilt_in_place(sos, &mut state, &mut left);
    sosfilt_in_place(sos, &mut state, out);
    sosfilt_in_place(sos, &mut state, &mut right);

    // Backward over the reversed forward output, starting from its first value (the last one
    // computed). The left extension's backward output is discarded, so it is not computed.
    let y0 = right.last().copied().unwrap_or(last);
    init(&mut state, &zi, y0);
    run(sos, &mut state, right.iter_mut().rev());
    run(sos, &mut state, out.iter_mut().rev());
    Ok(())
}

/// [`sosfiltfilt_into`] on three channels of equal length at once (e.g. `ax, ay, az`), each with
/// the same result as alone. The three recursions are independent, so running them in one loop
/// lets the processor overlap them: about 2.5x the throughput of three separate calls for the
/// two-section (order 3-4) filter.
pub fn sosfiltfilt_into3(sos: &[[f64; 6]], x: [&[f64]; 3], out: [&mut [f64]; 3]) -> Result<(), DspError> {
    validate(sos)?;
    let n = x[0].len();
    if x.iter().any(|c| c.len() != n) || out.iter().any(|c| c.len() != n) {
        let bad = x.iter().map(|c| c.len()).chain(out.iter().map(|c| c.len())).find(|&l| l != n).unwrap_or(n);
        return Err(DspError::LengthMismatch { input: n, output: bad });
    }
    let [o0, o1, o2] = out;
    let [s0, s1] = sos else {
        filtfilt_one(sos, x[0], o0)?;
        filtfilt_one(sos, x[1], o1)?;
        return filtfilt_one(sos, x[2], o2);
    };
    let pl = padlen(sos);
    if n <= pl {
        return Err(DspError::TooShort { len: n, padlen: pl });
    }
    let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
    let right = forward3(s0, s1, pl, x, &mut sink);
    backward3(s0, s1, pl, right, sink.out);
    Ok(())
}

/// [`sosfiltfilt_into3`] appending each channel's output to the end of its vector (`x[c].len()`
/// values each), so that a new output is written once, with no zero-filling pass before the
/// filter overwrites it.
pub fn sosfiltfilt_append3(sos: &[[f64; 6]], x: [&[f64]; 3], out: [&mut Vec<f64>; 3]) -> Result<(), DspError> {
    validate(sos)?;
    let n = x[0].len();
    if let Some(bad) = x.iter().map(|c| c.len()).find(|&l| l != n) {
        return Err(DspError::LengthMismatch { input: n, output: bad });
    }
    // Checked before anything is appended, so that an error leaves the vectors as they were.
    let pl = padlen(sos);
    if n <= pl {
        return Err(DspError::TooShort { len: n, padlen: pl });
    }
    let [s0, s1] = sos else {
        for (x, o) in x.into_iter().zip(out) {
            let start = o.len();
            o.resize(start + n, 0.0);
            filtfilt_one(sos, x, &mut o[start..])?;
        }
        return Ok(());
    };
    let [o0, o1, o2] = out;
    let start = [o0.len(), o1.len(), o2.len()];
    for o in [&mut *o0, &mut *o1, &mut *o2] {
        o.reserve(n);
    }
    let mut sink = SpareSink {
        out: [&mut o0.spare_capacity_mut()[..n], &mut o1.spare_capacity_mut()[..n], &mut o2.spare_capacity_mut()[..n]],
        i: 0,
    };
    let right = forward3(s0, s1, pl, x, &mut sink);
    assert_eq!(sink.i, n, "the forward pass writes every sample");
    // SAFETY: the forward pass wrote each of the `n` reserved values past each vector's length
    // (`sink.i == n`: one `put` per data sample, in order).
    unsafe {
        o0.set_len(start[0] + n);
        o1.set_len(start[1] + n);
        o2.set_len(start[2] + n);
    }
    backward3(s0, s1, pl, right, [&mut o0[start[0]..], &mut o1[start[1]..], &mut o2[start[2]..]]);
    Ok(())
}

/// Three channels side by side (the fourth lane is zero and stays zero): one vector register
/// of four f64 where the processor has them.
type Lanes = [f64; 4];

/// The two sections' state, per lane: `(u0, u1)` of the first section, `(w0, w1)` of the second.
#[derive(Clone, Copy)]
struct State3 {
    u0: Lanes,
    u1: Lanes,
    w0: Lanes,
    w1: Lanes,
}

impl State3 {
    /// The steady state of `v` (per lane): `zi * v`.
    fn steady(zi: &[[f64; 2]], v: Lanes) -> State3 {
        State3 {
            u0: v.map(|v| zi[0][0] * v),
            u1: v.map(|v| zi[0][1] * v),
            w0: v.map(|v| zi[1][0] * v),
            w1: v.map(|v| zi[1][1] * v),
        }
    }
}

/// One sample of every lane through the two sections: per lane exactly the operations, in the
/// same order, of [`step`] (IEEE arithmetic is the same in a vector lane as in a scalar, and
/// nothing is fused), so that each channel's output is bit for bit its output alone.
#[inline(always)]
fn tick3(s0: &[f64; 6], s1: &[f64; 6], l: &mut State3, x: Lanes) -> Lanes {
    let mut out = [0.0; 4];
    for k in 0..4 {
        let y0 = s0[0] * x[k] + l.u0[k];
        l.u0[k] = s0[1] * x[k] - s0[4] * y0 + l.u1[k];
        l.u1[k] = s0[2] * x[k] - s0[5] * y0;
        let y1 = s1[0] * y0 + l.w0[k];
        l.w0[k] = s1[1] * y0 - s1[4] * y1 + l.w1[k];
        l.w1[k] = s1[2] * y0 - s1[5] * y1;
        out[k] = y1;
    }
    out
}

/// Where the forward pass puts each data sample's outputs, in order.
trait Sink {
    fn put(&mut self, y: Lanes);
}

/// Into slices of the data's length.
struct SliceSink<'a> {
    out: [&'a mut [f64]; 3],
    i: usize,
}

impl Sink for SliceSink<'_> {
    #[inline(always)]
    fn put(&mut self, y: Lanes) {
        let [o0, o1, o2] = &mut self.out;
        (o0[self.i], o1[self.i], o2[self.i]) = (y[0], y[1], y[2]);
        self.i += 1;
    }
}

/// Into vectors' spare room (`push` per value would check the capacity each time, which
/// slowed the forward pass to twice the backward one).
struct SpareSink<'a> {
    out: [&'a mut [std::mem::MaybeUninit<f64>]; 3],
    i: usize,
}

impl Sink for SpareSink<'_> {
    #[inline(always)]
    fn put(&mut self, y: Lanes) {
        let [o0, o1, o2] = &mut self.out;
        o0[self.i].write(y[0]);
        o1[self.i].write(y[1]);
        o2[self.i].write(y[2]);
        self.i += 1;
    }
}

/// The forward pass of the three channels (left extension, data, right extension): each data
/// sample's outputs go to `sink` in order; the filtered right extension, where the backward
/// pass starts, is returned.
fn forward3(s0: &[f64; 6], s1: &[f64; 6], pl: usize, x: [&[f64]; 3], sink: &mut impl Sink) -> Vec<Lanes> {
    let n = x[0].len();
    let zi = sosfilt_zi(&[*s0, *s1]);
    let ext = |j: usize, at: usize, c: usize| if c < 3 { 2.0 * x[c][at] - x[c][j] } else { 0.0 };
    let mut left: Vec<Lanes> = (0..pl).map(|j| std::array::from_fn(|c| ext(pl - j, 0, c))).collect();
    let mut right: Vec<Lanes> = (0..pl).map(|j| std::array::from_fn(|c| ext(n - 2 - j, n - 1, c))).collect();
    let mut st = State3::steady(&zi, left[0]);
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::dispatch().avx {
        // SAFETY: the processor has AVX, the only feature `forward_avx` is compiled for.
        unsafe { forward_avx(s0, s1, &mut st, &mut left, x, &mut right, sink) };
        return right;
    }
    forward_body(s0, s1, &mut st, &mut left, x, &mut right, sink);
    right
}

/// The loops of [`forward3`].
#[inline(always)]
fn forward_body(
    s0: &[f64; 6],
    s1: &[f64; 6],
    st: &mut State3,
    left: &mut [Lanes],
    x: [&[f64]; 3],
    right: &mut [Lanes],
    sink: &mut impl Sink,
) {
    for v in left.iter_mut() {
        *v = tick3(s0, s1, st, *v);
    }
    for ((&a, &b), &c) in x[0].iter().zip(x[1]).zip(x[2]) {
        sink.put(tick3(s0, s1, st, [a, b, c, 0.0]));
    }
    for v in right.iter_mut() {
        *v = tick3(s0, s1, st, *v);
    }
}

/// [`forward_body`] compiled for AVX: the three lanes in one 256-bit register instead of a
/// pair and a single. The results are the same bit for bit ([`tick3`]).
///
/// What it relies on (issue 18's audit): the compiler's 256-bit `vmulpd`, `vaddpd`, `vsubpd`,
/// `vbroadcastsd`, unaligned loads and stores, and a lane extract for the three outputs. No FMA
/// (AVX alone has none, and Rust never fuses), no gather, no masked move. In Agner Fog's tables
/// and on uops.info: one µop per 256-bit operation on Intel since Sandy Bridge and AMD Zen 2-5;
/// Zen 1 splits each into two 128-bit µops, as many as the portable path's pair and single, so
/// it is never slower there. Measured by `bench/kernels.sh`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn forward_avx(
    s0: &[f64; 6],
    s1: &[f64; 6],
    st: &mut State3,
    left: &mut [Lanes],
    x: [&[f64]; 3],
    right: &mut [Lanes],
    sink: &mut impl Sink,
) {
    forward_body(s0, s1, st, left, x, right, sink)
}

/// The backward pass over the forward outputs `out` (in place), from the steady state of the
/// last forward value, through the filtered right extension first (its outputs are dropped).
fn backward3(s0: &[f64; 6], s1: &[f64; 6], pl: usize, mut right: Vec<Lanes>, out: [&mut [f64]; 3]) {
    let zi = sosfilt_zi(&[*s0, *s1]);
    let mut st = State3::steady(&zi, right[pl - 1]);
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::dispatch().avx {
        // SAFETY: the processor has AVX, the only feature `backward_avx` is compiled for.
        unsafe { backward_avx(s0, s1, &mut st, &mut right, out) };
        return;
    }
    backward_body(s0, s1, &mut st, &mut right, out)
}

/// The loops of [`backward3`].
#[inline(always)]
fn backward_body(s0: &[f64; 6], s1: &[f64; 6], st: &mut State3, right: &mut [Lanes], out: [&mut [f64]; 3]) {
    for v in right.iter_mut().rev() {
        *v = tick3(s0, s1, st, *v);
    }
    let [o0, o1, o2] = out;
    for ((a, b), c) in o0.iter_mut().zip(o1.iter_mut()).zip(o2.iter_mut()).rev() {
        let y = tick3(s0, s1, st, [*a, *b, *c, 0.0]);
        (*a, *b, *c) = (y[0], y[1], y[2]);
    }
}

/// [`backward_body`] compiled for AVX (see [`forward_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn backward_avx(s0: &[f64; 6], s1: &[f64; 6], st: &mut State3, right: &mut [Lanes], out: [&mut [f64]; 3]) {
    backward_body(s0, s1, st, right, out)
}

/// The three-axis filter's versions timed on three 100 000-sample channels through the paper's
/// 4th-order low-pass ([`crate::cpu::bench_kernels`]): ns per sample of all three axes.
#[doc(hidden)]
pub fn bench_kernels(min_s: f64) -> Vec<crate::cpu::KernelTiming> {
    use crate::cpu::{time_call, KernelTiming};
    use std::hint::black_box;
    let mut out = Vec::new();
    let Ok(sos) = crate::dsp::butter_lowpass_sos(4, 400.0, 10_000.0) else { return out };
    let (Some(&s0), Some(&s1)) = (sos.first(), sos.get(1)) else { return out };
    let n = 100_000;
    let x: [Vec<f64>; 3] = std::array::from_fn(|c| (0..n).map(|i| ((i * (c + 3)) as f64 * 0.0137).sin()).collect());
    let xs = [&x[0][..], &x[1][..], &x[2][..]];
    let zi = sosfilt_zi(&sos);
    let mut o = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut run = |avx: bool| {
        let mut left: Vec<Lanes> = (0..15).map(|j| [xs[0][j], xs[1][j], xs[2][j], 0.0]).collect();
        let mut right = left.clone();
        let [o0, o1, o2] = &mut o;
        let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
        let (mut st, mut back) = (State3::steady(&zi, left[0]), State3::steady(&zi, left[0]));
        #[cfg(target_arch = "x86_64")]
        if avx {
            // SAFETY: only called where the processor has AVX (checked by the caller).
            unsafe {
                forward_avx(&s0, &s1, &mut st, &mut left, black_box(xs), &mut right, &mut sink);
                backward_avx(&s0, &s1, &mut back, &mut right, sink.out);
            }
            return;
        }
        let _ = avx;
        forward_body(&s0, &s1, &mut st, &mut left, black_box(xs), &mut right, &mut sink);
        backward_body(&s0, &s1, &mut back, &mut right, sink.out);
    };
    let kernel = "zero-phase filter, three axes (preprocess)";
    let ns = 1e9 * time_call(min_s, || run(false)) / n as f64;
    out.push(KernelTiming { kernel, path: "portable", per: "ns per sample", ns });
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        let ns = 1e9 * time_call(min_s, || run(true)) / n as f64;
        out.push(KernelTiming { kernel, path: "avx", per: "ns per sample", ns });
    }
    out
}

/// The state of the forward (causal) pass after the left odd extension of a signal whose first
/// `padlen + 1` samples are `head`: the state batch [`sosfiltfilt`] has when it reaches the
/// signal's first sample. Filtering the signal on from here with [`sosfilt_in_place`] gives
/// batch's forward output bit for bit (same operations in the same order). Errors: `head`
/// shorter than `padlen + 1`, or invalid sections.
pub fn forward_state_at_start(sos: &[[f64; 6]], head: &[f64]) -> Result<Vec<[f64; 2]>, DspError> {
    validate(sos)?;
    let pl = padlen(sos);
    let Some(&first) = head.first().filter(|_| head.len() > pl) else {
        return Err(DspError::TooShort { len: head.len(), padlen: pl });
    };
    let mut left: Vec<f64> = head[1..=pl].iter().rev().map(|&v| 2.0 * first - v).collect();
    let zi = sosfilt_zi(sos);
    let mut state = vec![[0.0; 2]; sos.len()];
    init(&mut state, &zi, left.first().copied().unwrap_or(first));
    sosfilt_in_place(sos, &mut state, &mut left);
    Ok(state)
}

/// How the backward pass of [`sosfilt_backward`] starts.
#[derive(Debug, Clone, Copy)]
pub enum BackwardStart<'a> {
    /// The signal goes on past the slice: start from the steady state of its last forward
    /// value. The first outputs are off by a transient that decays as `|p_max|^k` after `k`
    /// samples; callers drop a margin of them ([`margin`]).
    Cut,
    /// The slice ends at the signal's end: batch's odd extension. `raw_tail` holds the last
    /// `padlen + 1` raw input samples and `state` the forward state after the last one.
    End {
        /// The last `padlen + 1` raw samples of the signal.
        raw_tail: &'a [f64],
        /// The forward pass's state after the last sample.
        state: &'a [[f64; 2]],
    },
}

/// The backward pass of the zero-phase filter, in place, over `fwd` (forward outputs): the
/// tail of batch [`sosfiltfilt`]'s backward pass when `start` is [`BackwardStart::End`] (bit for
/// bit), or its approximation after a margin when [`BackwardStart::Cut`]. `zi` is
/// [`sosfilt_zi`]`(sos)`; `scratch` (the extension) and `state` are reused, so that a stream
/// allocates nothing per call. Errors: a `raw_tail` shorter than `padlen + 1`, or `zi` of
/// another length than `sos`.
pub fn sosfilt_backward(
    sos: &[[f64; 6]],
    zi: &[[f64; 2]],
    fwd: &mut [f64],
    start: BackwardStart,
    scratch: &mut Vec<f64>,
    state: &mut Vec<[f64; 2]>,
) -> Result<(), DspError> {
    if zi.len() != sos.len() {
        return Err(DspError::LengthMismatch { input: sos.len(), output: zi.len() });
    }
    state.clear();
    state.resize(sos.len(), [0.0; 2]);
    match start {
        BackwardStart::Cut => {
            let Some(&last) = fwd.last() else { return Ok(()) };
            init(state, zi, last);
        }
        BackwardStart::End { raw_tail, state: fstate } => {
            let pl = padlen(sos);
            let n = raw_tail.len();
            if n <= pl {
                return Err(DspError::TooShort { len: n, padlen: pl });
            }
            let last = raw_tail[n - 1];
            scratch.clear();
            scratch.extend(raw_tail[n - 1 - pl..n - 1].iter().rev().map(|&v| 2.0 * last - v));
            if fstate.len() != sos.len() {
                return Err(DspError::LengthMismatch { input: sos.len(), output: fstate.len() });
            }
            state.copy_from_slice(fstate);
            sosfilt_in_place(sos, state, scratch);
            init(state, zi, scratch.last().copied().unwrap_or(last));
            run(sos, state, scratch.iter_mut().rev());
        }
    }
    run(sos, state, fwd.iter_mut().rev());
    Ok(())
}

/// The largest pole magnitude of the sections: the roots of `z^2 + a1 z + a2`.
pub fn max_pole_magnitude(sos: &[[f64; 6]]) -> f64 {
    sos.iter()
        .map(|s| {
            let (a1, a2) = (s[4], s[5]);
            let disc = a1 * a1 - 4.0 * a2;
            if disc < 0.0 {
                a2.abs().sqrt() // complex pair: |z|^2 = a2
            } else {
                let r = disc.sqrt();
                ((-a1 + r) / 2.0).abs().max(((-a1 - r) / 2.0).abs())
            }
        })
        .fold(0.0, f64::max)
}

/// The backward pass's margin, samples: `m = ceil(ln 1e-12 / ln |p_max|)`, after which a
/// transient of the starting state has decayed below 1e-12 of its size.
pub fn margin(sos: &[[f64; 6]]) -> usize {
    let p = max_pole_magnitude(sos);
    if !(p > 0.0 && p < 1.0) {
        return 0;
    }
    (1e-12f64.ln() / p.ln()).ceil() as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX build of the three-lane loops gives the same bits as the portable one (which
    /// runs where the processor has no AVX): vector lanes round as scalars do, nothing fused.
    #[test]
    fn avx_and_portable_loops_agree_bit_for_bit() {
        let sos = crate::dsp::butter_lowpass_sos(4, 400.0, 20_000.0).unwrap();
        let [s0, s1] = [sos[0], sos[1]];
        let n = 5000;
        let x: [Vec<f64>; 3] =
            std::array::from_fn(|c| (0..n).map(|i| ((i * (c + 3)) as f64 * 0.0137).sin() * 40.0 + c as f64).collect());
        let xs = [&x[0][..], &x[1][..], &x[2][..]];
        let zi = sosfilt_zi(&sos);
        let run = |avx: bool| {
            let mut left: Vec<Lanes> = (0..15).map(|j| [xs[0][j], xs[1][j], xs[2][j], 0.0]).collect();
            let mut right = left.clone();
            let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let [o0, o1, o2] = &mut out;
            let mut sink = SliceSink { out: [o0, o1, o2], i: 0 };
            let mut st = State3::steady(&zi, [1.0, -2.0, 3.0, 0.0]);
            let mut back = st;
            if avx {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: only called where the processor has AVX (checked below).
                unsafe {
                    forward_avx(&s0, &s1, &mut st, &mut left, xs, &mut right, &mut sink);
                    backward_avx(&s0, &s1, &mut back, &mut right, sink.out);
                }
            } else {
                forward_body(&s0, &s1, &mut st, &mut left, xs, &mut right, &mut sink);
                backward_body(&s0, &s1, &mut back, &mut right, sink.out);
            }
            (out, left, right)
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            let (a, b) = (run(true), run(false));
            assert!(a.0 == b.0 && a.1 == b.1 && a.2 == b.2);
            return;
        }
        let _ = run(false);
    }
}
