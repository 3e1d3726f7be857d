//! Step 2, the low-pass filter: second-order sections run zero-phase with scipy 1.17
//! `signal.sosfiltfilt` semantics (METHOD.md §3.1), on whole signals (batch) or on a stream
//! (a forward pass that runs on, and a backward pass over each new stretch plus a margin).
//!
//! Each section `[b0, b1, b2, 1, a1, a2]` runs in direct form II transposed, as scipy's `sosfilt`:
//!
//! ```text
//! y[n]  = b0*x[n] + z0
//! z0   <- b1*x[n] - a1*y[n] + z1
//! z1   <- b2*x[n] - a2*y[n]
//! ```
//!
//! `sosfiltfilt(sos, x)` ([`filtfilt`]):
//! 1. `padlen = 3*(2*n_sections + 1 - min(#{b2 == 0}, #{a2 == 0}))`; `x.len()` must exceed it;
//! 2. odd extension by `padlen` at each end: `2*x[0] - x[padlen..1]`, `x`, `2*x[N-1] - x[N-2..]`;
//! 3. forward pass from the steady state `zi * e[0]` (`zi` of [`zi`], `e` the extended
//!    signal), then a backward pass over the reversed output from `zi * y_last`;
//! 4. the `padlen` samples at each end are dropped.
//!
//! `zi`: per section, scipy's `lfilter_zi` (the state of a unit step's steady state), the
//! solution of `[[1 + a1, -1], [a2, 1]] zi = [b1 - a1*b0, b2 - a2*b0]` (solved as LAPACK does,
//! to match scipy's rounding), scaled by the DC gain `prod sum(b)/sum(a)` of the sections before.
//!
//! Nothing here allocates: the caller gives the state (one `[z0, z1]` per section) and a scratch
//! of `padlen` values for the right extension, whose forward outputs the backward pass reads in
//! reverse. The left extension is filtered on the fly. The coefficients are designed by the
//! caller (the Butterworth design needs `tan` and `sin`, and runs once).
//!
//! [`filtfilt3_forward`] and [`filtfilt3_backward`] run three channels in one loop (the recursions overlap in the processor), bit
//! for bit each channel's [`filtfilt`], with an AVX build where the caller says the processor
//! has it ([`Simd`]).

use crate::Real;

/// One second-order section `[b0, b1, b2, 1, a1, a2]`.
pub type Section<R> = [R; 6];
/// A section's state `[z0, z1]`.
pub type State<R> = [R; 2];

/// Errors of the filter's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterError {
    /// No second-order sections were given.
    EmptySos,
    /// A section is not usable.
    InvalidSos {
        /// The section index.
        section: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// The signal is too short for the padding (scipy raises the same).
    TooShort {
        /// The signal length.
        len: usize,
        /// The padding length.
        padlen: usize,
    },
    /// Two lengths that must agree differ (signal and output, sections and states, or a
    /// scratch shorter than `padlen`).
    LengthMismatch {
        /// The length expected.
        input: usize,
        /// The length given.
        output: usize,
    },
}

impl core::fmt::Display for FilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FilterError::EmptySos => f.write_str("no second-order sections given"),
            FilterError::InvalidSos { section, what } => write!(f, "second-order section {section}: {what}"),
            FilterError::TooShort { len, padlen } => write!(
                f,
                "signal of {len} samples is too short for sosfiltfilt: it must be longer than padlen = {padlen}"
            ),
            FilterError::LengthMismatch { input, output } => {
                write!(f, "length mismatch: input has {input} samples, output/abscissa {output}")
            }
        }
    }
}

/// The number of samples scipy's `sosfiltfilt` pads each end with (odd extension):
/// `3*(2*n_sections + 1 - min(#{b2 == 0}, #{a2 == 0}))`.
pub fn padlen<R: Real>(sos: &[Section<R>]) -> usize {
    let zb = sos.iter().filter(|s| s[2] == R::ZERO).count();
    let za = sos.iter().filter(|s| s[5] == R::ZERO).count();
    3 * (2 * sos.len() + 1 - zb.min(za))
}

/// Whether the sections can be run: at least one, finite, `a0 = 1`.
pub fn check<R: Real>(sos: &[Section<R>]) -> Result<(), FilterError> {
    if sos.is_empty() {
        return Err(FilterError::EmptySos);
    }
    for (i, s) in sos.iter().enumerate() {
        if s.iter().any(|c| !c.is_finite()) {
            return Err(FilterError::InvalidSos { section: i, what: "non-finite coefficient" });
        }
        if s[3] != R::ONE {
            return Err(FilterError::InvalidSos { section: i, what: "a0 is not 1" });
        }
    }
    Ok(())
}

/// The first `n` values of a scratch, or the error naming its length.
fn scratch_of<T>(scratch: &mut [T], n: usize) -> Result<&mut [T], FilterError> {
    let len = scratch.len();
    scratch.get_mut(..n).ok_or(FilterError::LengthMismatch { input: n, output: len })
}

/// The three channels' common length, or the error naming the first that differs.
fn common_len(lens: [usize; 3]) -> Result<usize, FilterError> {
    match lens.iter().find(|&&l| l != lens[0]) {
        Some(&bad) => Err(FilterError::LengthMismatch { input: lens[0], output: bad }),
        None => Ok(lens[0]),
    }
}

fn same_len(expected: usize, given: usize) -> Result<(), FilterError> {
    if expected == given {
        Ok(())
    } else {
        Err(FilterError::LengthMismatch { input: expected, output: given })
    }
}

/// Initial states `[z0, z1]` per section for the steady state of a unit step (scipy
/// `sosfilt_zi`), into `zi` (one per section). Sections must have `a0 = 1` ([`check`]).
pub fn zi<R: Real>(sos: &[Section<R>], zi: &mut [State<R>]) -> Result<(), FilterError> {
    same_len(sos.len(), zi.len())?;
    let mut scale = R::ONE;
    for (s, z) in sos.iter().zip(zi.iter_mut()) {
        let [b0, b1, b2, _, a1, a2] = *s;
        let [z0, z1] = lfilter_zi2(b0, b1, b2, a1, a2);
        *z = [scale * z0, scale * z1];
        scale *= (b0 + b1 + b2) / (R::ONE + a1 + a2);
    }
    Ok(())
}

/// scipy `lfilter_zi` for one section: the solution of `(I - A^T) zi = B` with
/// `I - A^T = [[1 + a1, -1], [a2, 1]]` and `B = [b1 - a1*b0, b2 - a2*b0]`, computed as LAPACK
/// `dgesv` (OpenBLAS) does for a 2x2 system, so that the result matches scipy to the last bit:
/// partial pivoting on the first column, `l = m10 * (1/m00)`, `y1 = fma(-l, y0, rhs1)`, then back
/// substitution by division.
fn lfilter_zi2<R: Real>(b0: R, b1: R, b2: R, a1: R, a2: R) -> [R; 2] {
    let mut m = [[R::ONE + a1, -R::ONE], [a2, R::ONE]];
    let mut rhs = [b1 - a1 * b0, b2 - a2 * b0];
    if m[1][0].abs() > m[0][0].abs() {
        m.swap(0, 1);
        rhs.swap(0, 1);
    }
    let l = m[1][0] * (R::ONE / m[0][0]);
    let u11 = m[1][1] - l * m[0][1];
    let y1 = (-l).mul_add(rhs[0], rhs[1]);
    let x1 = y1 / u11;
    let x0 = (rhs[0] - m[0][1] * x1) / m[0][0];
    [x0, x1]
}

/// One sample through the cascade: returns the last section's output and updates `state`.
#[inline(always)]
fn step<R: Real>(sos: &[Section<R>], state: &mut [State<R>], x: R) -> R {
    let mut v = x;
    for (s, z) in sos.iter().zip(state.iter_mut()) {
        let y = s[0] * v + z[0];
        z[0] = s[1] * v - s[4] * y + z[1];
        z[1] = s[2] * v - s[5] * y;
        v = y;
    }
    v
}

/// The steady state of `v`: `zi * v` per section.
fn init<R: Real>(state: &mut [State<R>], zi: &[State<R>], v: R) {
    for (z, i) in state.iter_mut().zip(zi.iter()) {
        *z = [i[0] * v, i[1] * v];
    }
}

/// Causal filtering of `x` in place through the sections from the given state (scipy `sosfilt`
/// with `zi`); `state` (one per section) holds the final state afterwards.
pub fn filter_in_place<R: Real>(sos: &[Section<R>], state: &mut [State<R>], x: &mut [R]) {
    run(sos, state, x.iter_mut());
}

/// The cascade over the samples `it` yields, in that order, in place.
#[inline(always)]
fn run<'a, R: Real + 'a>(sos: &[Section<R>], state: &mut [State<R>], it: impl Iterator<Item = &'a mut R>) {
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

/// The forward pass over `n` values `value(0), value(1), ...` whose outputs are not kept (an
/// extension before the signal): in blocks on the stack, the same operations as in place.
fn run_discarding<R: Real>(sos: &[Section<R>], state: &mut [State<R>], n: usize, value: impl Fn(usize) -> R) {
    const BLOCK: usize = 32;
    let mut buf = [R::ZERO; BLOCK];
    let mut j = 0;
    while j < n {
        let m = (n - j).min(BLOCK);
        for (k, b) in buf[..m].iter_mut().enumerate() {
            *b = value(j + k);
        }
        run(sos, state, buf[..m].iter_mut());
        j += m;
    }
}

/// The forward state after the left odd extension of a signal whose first `padlen + 1`
/// samples are `head`, into `state`: where the forward pass of [`filtfilt`] is when it reaches
/// the signal's first sample.
fn left_extension<R: Real>(sos: &[Section<R>], zi: &[State<R>], state: &mut [State<R>], head: &[R], pl: usize) {
    let first = head[0];
    let e0 = if pl > 0 { R::TWO * first - head[pl] } else { first };
    init(state, zi, e0);
    run_discarding(sos, state, pl, |j| R::TWO * first - head[pl - j]);
}

/// Zero-phase filtering of a whole signal (scipy `sosfiltfilt(sos, x)`, odd padding, default
/// `padlen`) into `out` (as long as `x`): `zi` from [`zi`], `state` one per section, `scratch`
/// at least `padlen` values. Errors: invalid sections ([`check`]), `x.len() <= padlen` (scipy
/// raises there too), or lengths that do not agree.
pub fn filtfilt<R: Real>(
    sos: &[Section<R>],
    zi: &[State<R>],
    x: &[R],
    out: &mut [R],
    state: &mut [State<R>],
    scratch: &mut [R],
) -> Result<(), FilterError> {
    check(sos)?;
    let n = x.len();
    same_len(n, out.len())?;
    same_len(sos.len(), zi.len())?;
    same_len(sos.len(), state.len())?;
    let pl = padlen(sos);
    if n <= pl {
        return Err(FilterError::TooShort { len: n, padlen: pl });
    }
    let right = scratch_of(scratch, pl)?;
    let last = x[n - 1];
    // Forward: the left extension (on the fly), the signal, the right extension
    // `right[j] = 2*x[n-1] - x[n-2-j]`.
    left_extension(sos, zi, state, x, pl);
    out.copy_from_slice(x);
    run(sos, state, out.iter_mut());
    for (j, r) in right.iter_mut().enumerate() {
        *r = R::TWO * last - x[n - 2 - j];
    }
    run(sos, state, right.iter_mut());
    // Backward over the reversed forward output, starting from its first value (the last one
    // computed). The left extension's backward output is discarded, so it is not computed.
    let y0 = right.last().copied().unwrap_or(last);
    init(state, zi, y0);
    run(sos, state, right.iter_mut().rev());
    run(sos, state, out.iter_mut().rev());
    Ok(())
}

/// The state of the forward (causal) pass after the left odd extension of a signal whose first
/// `padlen + 1` samples are `head`, into `state`: the state [`filtfilt`] has when it reaches the
/// signal's first sample. Filtering the signal on from here with [`filter_in_place`] gives
/// batch's forward output bit for bit (same operations in the same order). Errors: `head`
/// shorter than `padlen + 1`, invalid sections, or lengths that do not agree.
pub fn forward_state_at_start<R: Real>(
    sos: &[Section<R>],
    zi: &[State<R>],
    head: &[R],
    state: &mut [State<R>],
) -> Result<(), FilterError> {
    check(sos)?;
    same_len(sos.len(), zi.len())?;
    same_len(sos.len(), state.len())?;
    let pl = padlen(sos);
    if head.len() <= pl {
        return Err(FilterError::TooShort { len: head.len(), padlen: pl });
    }
    left_extension(sos, zi, state, head, pl);
    Ok(())
}

/// How the backward pass of [`backward`] starts.
#[derive(Debug, Clone, Copy)]
pub enum BackwardStart<'a, R> {
    /// The signal goes on past the slice: start from the steady state of its last forward
    /// value. The first outputs are off by a transient that decays as `|p_max|^k` after `k`
    /// samples; callers drop a margin of them ([`margin`]).
    Cut,
    /// The slice ends at the signal's end: batch's odd extension. `raw_tail` holds the last
    /// `padlen + 1` raw input samples and `state` the forward state after the last one.
    End {
        /// The last `padlen + 1` raw samples of the signal.
        raw_tail: &'a [R],
        /// The forward pass's state after the last sample.
        state: &'a [State<R>],
    },
}

/// The backward pass of the zero-phase filter, in place, over `fwd` (forward outputs): the
/// tail of [`filtfilt`]'s backward pass when `start` is [`BackwardStart::End`] (bit for bit),
/// or its approximation after a margin when [`BackwardStart::Cut`]. `zi` is [`zi`]'s,
/// `state` one per section, `scratch` (the right extension, `End` only) at least `padlen`
/// values. Errors: a `raw_tail` shorter than `padlen + 1`, or lengths that do not agree.
pub fn backward<R: Real>(
    sos: &[Section<R>],
    zi: &[State<R>],
    fwd: &mut [R],
    start: BackwardStart<R>,
    state: &mut [State<R>],
    scratch: &mut [R],
) -> Result<(), FilterError> {
    same_len(sos.len(), zi.len())?;
    same_len(sos.len(), state.len())?;
    match start {
        BackwardStart::Cut => {
            let Some(&last) = fwd.last() else { return Ok(()) };
            init(state, zi, last);
        }
        BackwardStart::End { raw_tail, state: fstate } => {
            let pl = padlen(sos);
            let n = raw_tail.len();
            if n <= pl {
                return Err(FilterError::TooShort { len: n, padlen: pl });
            }
            same_len(sos.len(), fstate.len())?;
            let right = scratch_of(scratch, pl)?;
            let last = raw_tail[n - 1];
            for (j, r) in right.iter_mut().enumerate() {
                *r = R::TWO * last - raw_tail[n - 2 - j];
            }
            state.copy_from_slice(fstate);
            run(sos, state, right.iter_mut());
            init(state, zi, right.last().copied().unwrap_or(last));
            run(sos, state, right.iter_mut().rev());
        }
    }
    run(sos, state, fwd.iter_mut().rev());
    Ok(())
}

/// The largest pole magnitude of the sections: the roots of `z^2 + a1 z + a2`.
pub fn max_pole_magnitude<R: Real>(sos: &[Section<R>]) -> R {
    sos.iter()
        .map(|s| {
            let (a1, a2) = (s[4], s[5]);
            let disc = a1 * a1 - R::of(4.0) * a2;
            if disc < R::ZERO {
                a2.abs().sqrt() // complex pair: |z|^2 = a2
            } else {
                let r = disc.sqrt();
                ((-a1 + r) / R::TWO).abs().max(((-a1 - r) / R::TWO).abs())
            }
        })
        .fold(R::ZERO, R::max)
}

/// The backward pass's margin, samples: `m = ceil(ln 1e-12 / ln |p_max|)`, after which a
/// transient of the starting state has decayed below 1e-12 of its size.
pub fn margin<R: Real>(sos: &[Section<R>]) -> usize {
    let p = max_pole_magnitude(sos).to_f64();
    if !(p > 0.0 && p < 1.0) {
        return 0;
    }
    <f64 as Real>::ceil(<f64 as Real>::ln(1e-12) / <f64 as Real>::ln(p)) as usize
}

/// Which build of the three-channel loops runs ([`filtfilt3_forward`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Simd {
    avx: bool,
}

impl Simd {
    /// The portable build (every processor).
    pub const PORTABLE: Simd = Simd { avx: false };

    /// The AVX build, on x86-64 (elsewhere the portable one). Both give the same bits.
    ///
    /// # Safety
    /// The processor must have AVX (the caller detects it: `core` cannot).
    pub unsafe fn avx() -> Simd {
        Simd { avx: cfg!(target_arch = "x86_64") }
    }
}

/// Three channels side by side (the fourth lane is zero and stays zero): one vector register
/// of four values where the processor has them.
pub type Lanes<R> = [R; 4];

/// Where the forward pass of [`filtfilt3_forward`] puts each sample's three outputs, in order.
pub trait Sink<R> {
    /// The next sample's outputs.
    fn put(&mut self, y: Lanes<R>);
}

/// The two sections' state, per lane: `(u0, u1)` of the first section, `(w0, w1)` of the second.
#[derive(Clone, Copy)]
struct State3<R> {
    u0: Lanes<R>,
    u1: Lanes<R>,
    w0: Lanes<R>,
    w1: Lanes<R>,
}

impl<R: Real> State3<R> {
    /// The steady state of `v` (per lane): `zi * v`.
    fn steady(zi: &[State<R>; 2], v: Lanes<R>) -> State3<R> {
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
fn tick3<R: Real>(s: &[Section<R>; 2], l: &mut State3<R>, x: Lanes<R>) -> Lanes<R> {
    let [s0, s1] = s;
    let mut out = [R::ZERO; 4];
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

/// [`filtfilt`] of three channels of equal length at once (e.g. `ax, ay, az`) through two
/// sections (the paper's order-4 filter), each with the same result as alone, in two calls:
/// this forward pass puts each sample's outputs into `sink` in order and leaves the filtered
/// right extension in `right` (at least `padlen` lanes); [`filtfilt3_backward`] then runs over
/// those outputs in place. Errors: invalid sections, channels of different lengths, or too
/// short for `padlen`.
pub fn filtfilt3_forward<R: Real>(
    sos: &[Section<R>; 2],
    x: [&[R]; 3],
    sink: &mut impl Sink<R>,
    right: &mut [Lanes<R>],
    simd: Simd,
) -> Result<(), FilterError> {
    check(sos)?;
    let n = common_len(x.map(<[R]>::len))?;
    let pl = padlen(sos);
    if n <= pl {
        return Err(FilterError::TooShort { len: n, padlen: pl });
    }
    let right = scratch_of(right, pl)?;
    let mut zi = [[R::ZERO; 2]; 2];
    self::zi(sos, &mut zi)?;
    let ext = |j: usize, at: usize, c: usize| if c < 3 { R::TWO * x[c][at] - x[c][j] } else { R::ZERO };
    for (j, r) in right.iter_mut().enumerate() {
        *r = core::array::from_fn(|c| ext(n - 2 - j, n - 1, c));
    }
    let mut st = State3::steady(&zi, core::array::from_fn(|c| ext(pl, 0, c)));
    #[cfg(target_arch = "x86_64")]
    if simd.avx {
        // SAFETY: `Simd::avx` promises the processor has AVX, the only feature it is compiled for.
        unsafe { forward_avx(sos, &mut st, pl, x, right, sink) };
        return Ok(());
    }
    let _ = simd;
    forward_body(sos, &mut st, pl, x, right, sink);
    Ok(())
}

/// The backward pass of [`filtfilt3_forward`] over its outputs `out` (in place), from the
/// steady state of the last forward value, through the filtered right extension `right` first
/// (its outputs are dropped). Errors: invalid sections, `right` shorter than `padlen`, or
/// channels of different lengths.
pub fn filtfilt3_backward<R: Real>(
    sos: &[Section<R>; 2],
    right: &mut [Lanes<R>],
    out: [&mut [R]; 3],
    simd: Simd,
) -> Result<(), FilterError> {
    check(sos)?;
    common_len([out[0].len(), out[1].len(), out[2].len()])?;
    let pl = padlen(sos);
    let right = scratch_of(right, pl)?;
    let mut zi = [[R::ZERO; 2]; 2];
    self::zi(sos, &mut zi)?;
    let mut st = State3::steady(&zi, right[pl - 1]);
    #[cfg(target_arch = "x86_64")]
    if simd.avx {
        // SAFETY: `Simd::avx` promises the processor has AVX, the only feature it is compiled for.
        unsafe { backward_avx(sos, &mut st, right, out) };
        return Ok(());
    }
    let _ = simd;
    backward_body(sos, &mut st, right, out);
    Ok(())
}

/// The forward loops of [`filtfilt3_forward`]: the left extension (outputs discarded), the data, the
/// right extension (in place).
#[inline(always)]
fn forward_body<R: Real>(
    s: &[Section<R>; 2],
    st: &mut State3<R>,
    pl: usize,
    x: [&[R]; 3],
    right: &mut [Lanes<R>],
    sink: &mut impl Sink<R>,
) {
    let two = R::TWO;
    let [a, b, c] = x;
    for j in 0..pl {
        let k = pl - j;
        tick3(s, st, [two * a[0] - a[k], two * b[0] - b[k], two * c[0] - c[k], R::ZERO]);
    }
    for ((&a, &b), &c) in a.iter().zip(b).zip(c) {
        sink.put(tick3(s, st, [a, b, c, R::ZERO]));
    }
    for v in right.iter_mut() {
        *v = tick3(s, st, *v);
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
fn forward_avx<R: Real>(
    s: &[Section<R>; 2],
    st: &mut State3<R>,
    pl: usize,
    x: [&[R]; 3],
    right: &mut [Lanes<R>],
    sink: &mut impl Sink<R>,
) {
    forward_body(s, st, pl, x, right, sink)
}

/// The backward loops of [`filtfilt3_backward`]: through the filtered right extension first (its outputs
/// are dropped), then over the forward outputs in place.
#[inline(always)]
fn backward_body<R: Real>(s: &[Section<R>; 2], st: &mut State3<R>, right: &mut [Lanes<R>], out: [&mut [R]; 3]) {
    for v in right.iter_mut().rev() {
        *v = tick3(s, st, *v);
    }
    let [o0, o1, o2] = out;
    for ((a, b), c) in o0.iter_mut().zip(o1.iter_mut()).zip(o2.iter_mut()).rev() {
        let y = tick3(s, st, [*a, *b, *c, R::ZERO]);
        (*a, *b, *c) = (y[0], y[1], y[2]);
    }
}

/// [`backward_body`] compiled for AVX (see [`forward_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn backward_avx<R: Real>(s: &[Section<R>; 2], st: &mut State3<R>, right: &mut [Lanes<R>], out: [&mut [R]; 3]) {
    backward_body(s, st, right, out)
}
