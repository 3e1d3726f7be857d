//! Step 5: the contact patch. A revolution's span around its coarse centre (by encoder angle or
//! by the local period), the saturation check, and points B and D of `v_z`.

use crate::numeric::{argmax, argmin, parabola_vertex};
use crate::passages::Refined;
use crate::{Bound, Outcome, Real, Segment, SkipReason};

/// Angle comparisons of the span (180 and 360 deg of unwrapped encoder angle) allow this much,
/// deg: a quantised encoder steps exactly 180 deg apart in many sample pairs, and whether their
/// rounded difference lands just below or above 180 would otherwise depend on the unwrapped
/// angle's magnitude (the turns counted since the segment began).
pub const ANGLE_EPS_DEG: f64 = 1e-9;

/// Half a period in samples, rounded, with halves rounded up whatever the last bits of `dt`: a
/// passage spacing of an odd number of samples gives exactly `k + 1/2`, and whether the
/// quotient lands just below or above it depends on the rounding of the clock's median step
/// (which differs between a recording and any part of it).
pub fn half_period_samples<R: Real>(period_s: R, dt: R) -> usize {
    const HALF_UP: f64 = 1e-6;
    (R::of(0.5) * period_s / dt + R::of(HALF_UP)).round().to_usize()
}

/// One revolution's span `[lo, hi]` (inclusive) and the search ranges of B (`[b_from, c]`) and
/// D (`[c, d_to]`), a quarter revolution either side of the coarse centre `c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// The span's first sample.
    pub lo: usize,
    /// Its last sample (inclusive).
    pub hi: usize,
    b_from: usize,
    d_to: usize,
    /// The B range was cut by the recording's start (`b_from` is the first sample).
    b_cut: bool,
    /// The D range was cut by the recording's end (`d_to` is the last sample).
    d_cut: bool,
}

/// The span of one revolution around `c`, given the centred half-spans: `left` is `Some(i)` when
/// the samples reach one half revolution before `c` at `i`, `None` when the segment starts
/// first, and likewise `right`. A half cut by the recording's first or last sample (not by a gap
/// or a non-finite sample) is replaced by the one-revolution span shifted to lie inside
/// (`shifted(end_side_is_left)` finds it): its mean is still a one-revolution mean. The B and D
/// ranges keep a quarter revolution from `c` (the other half's length when one half is cut),
/// clipped to the span. `Err(bound)`: no one-revolution span.
pub fn make_span(
    c: usize,
    s: Segment,
    left: Option<usize>,
    right: Option<usize>,
    shifted: impl FnOnce(bool) -> Option<usize>,
) -> Result<Span, Bound> {
    match (left, right) {
        (Some(lo), Some(hi)) => {
            Ok(Span { lo, hi, b_from: c - (c - lo) / 2, d_to: c + (hi - c) / 2, b_cut: false, d_cut: false })
        }
        (None, Some(hi_c)) if s.left == Bound::End => {
            let hi = shifted(true).ok_or(s.right)?;
            let q = (hi_c - c) / 2;
            let b_cut = c - s.a < q;
            Ok(Span { lo: s.a, hi, b_from: if b_cut { s.a } else { c - q }, d_to: c + q, b_cut, d_cut: false })
        }
        (Some(lo_c), None) if s.right == Bound::End => {
            let lo = shifted(false).ok_or(s.left)?;
            let q = (c - lo_c) / 2;
            let last = s.b - 1;
            let d_cut = last - c < q;
            Ok(Span { lo, hi: last, b_from: c - q, d_to: if d_cut { last } else { c + q }, b_cut: false, d_cut })
        }
        (None, _) => Err(s.left),
        (_, None) => Err(s.right),
    }
}

/// The span of one revolution around `c` from the encoder: the samples within 180 deg of rolled
/// angle either side, or (at the recording's ends) the first or last 360 deg ([`make_span`]).
pub fn encoder_span<R: Real>(theta: &[R], c: usize, s: Segment) -> Result<Span, Bound> {
    let tc = theta[c];
    let mut lo = c;
    let left = loop {
        if tc - theta[lo] >= R::of(180.0 - ANGLE_EPS_DEG) {
            break Some(lo);
        }
        if lo == s.a {
            break None;
        }
        lo -= 1;
    };
    let mut hi = c;
    let right = loop {
        if theta[hi] - tc >= R::of(180.0 - ANGLE_EPS_DEG) {
            break Some(hi);
        }
        if hi + 1 >= s.b {
            break None;
        }
        hi += 1;
    };
    make_span(c, s, left, right, |from_start| {
        if from_start {
            let t0 = theta[s.a];
            (s.a..s.b).find(|&i| theta[i] - t0 >= R::of(360.0 - ANGLE_EPS_DEG))
        } else {
            let t1 = theta[s.b - 1];
            (s.a..s.b).rev().find(|&i| t1 - theta[i] >= R::of(360.0 - ANGLE_EPS_DEG))
        }
    })
}

/// The span of one revolution around `c` without an encoder: `half` samples either side, or (at
/// the recording's ends) the first or last `2 half + 1` samples ([`make_span`]).
pub fn period_span(c: usize, half: usize, s: Segment) -> Result<Span, Bound> {
    let left = c.checked_sub(half).filter(|&lo| lo >= s.a);
    let right = Some(c + half).filter(|&hi| hi < s.b);
    make_span(c, s, left, right, |from_start| {
        if from_start {
            Some(s.a + 2 * half).filter(|&hi| hi < s.b)
        } else {
            (s.b - 1).checked_sub(2 * half).filter(|&lo| lo >= s.a)
        }
    })
}

/// Whether any run overlaps `[lo, hi]`.
pub fn overlaps(runs: &[(usize, usize)], lo: usize, hi: usize) -> bool {
    let i = runs.partition_point(|r| r.1 < lo);
    runs.get(i).is_some_and(|r| r.0 <= hi)
}

/// Points B and D of `v_z` over the span around the coarse centre `c`: their refined times.
/// `Err(None)` when either is not an interior extreme of its range or `v_z(B) <= v_z(D)`;
/// `Err(Some(left))` when an extreme lies on a range end cut by the recording's start
/// (`left = true`) or end: the extreme may lie outside the recording.
pub fn find_b_d<R: Real>(fz: &[R], t: &[R], sp: &Span, c: usize, vz: &mut [R]) -> Result<(R, R), Option<bool>> {
    let lo = sp.lo;
    let z = &fz[lo..=sp.hi];
    let ts = &t[lo..=sp.hi];
    // (`Sum` of floats folds from -0.0.)
    let mean = z.iter().fold(-R::ZERO, |a, &v| a + v) / R::of_usize(z.len());
    let vz = vz.get_mut(..z.len()).ok_or(None)?;
    let mut acc = R::ZERO;
    vz[0] = R::ZERO;
    for i in 1..z.len() {
        acc += (ts[i] - ts[i - 1]) * ((z[i] - mean) + (z[i - 1] - mean)) * R::of(0.5);
        vz[i] = acc;
    }
    let cc = c - lo;
    let b_from = sp.b_from - lo;
    let d_to = sp.d_to - lo;
    let ib = b_from + argmax(&vz[b_from..=cc]).ok_or(None)?;
    let id = cc + argmin(&vz[cc..=d_to]).ok_or(None)?;
    if ib <= b_from && sp.b_cut {
        return Err(Some(true));
    }
    if id >= d_to && sp.d_cut {
        return Err(Some(false));
    }
    if ib <= b_from || ib >= cc || id <= cc || id >= d_to || vz[ib] <= vz[id] {
        return Err(None);
    }
    let t_b = refine_time(ts, vz, ib).ok_or(None)?;
    let t_d = refine_time(ts, vz, id).ok_or(None)?;
    Ok((t_b, t_d))
}

/// Sub-sample time of the extreme of `v` at `i`: the parabola vertex through `i-1, i, i+1` (times
/// relative to `t[i]`), kept inside `[t[i-1], t[i+1]]`.
pub fn refine_time<R: Real>(ts: &[R], v: &[R], i: usize) -> Option<R> {
    let t0 = ts[i];
    let p = |j: usize| (ts[j] - t0, v[j]);
    match parabola_vertex(p(i - 1), p(i), p(i + 1)) {
        Some((x, _)) => Some(t0 + x.clamp(ts[i - 1] - t0, ts[i + 1] - t0)),
        None => Some(t0),
    }
}

/// The samples steps 5-8 read: times, the zero-phase axes, and the rolled encoder angle (with
/// an encoder). Indices are the caller's (a recording's, or a stream buffer's).
#[derive(Debug, Clone, Copy)]
pub struct Channels<'a, R> {
    /// Times, s.
    pub t: &'a [R],
    /// Zero-phase `ax`, g (NaN for an absent axis).
    pub fx: &'a [R],
    /// Zero-phase `ay`, g (NaN for an absent axis).
    pub fy: &'a [R],
    /// Zero-phase `az`, g.
    pub fz: &'a [R],
    /// Rolled, unwrapped encoder angle, deg.
    pub theta: Option<&'a [R]>,
}

/// The span of the revolution around the coarse centre `c`: by encoder angle, or by
/// `period_s` at the sample interval `dt`; `Err`: what cuts it (a stream, [`Bound::Open`]: not
/// all in yet).
pub fn span<R: Real>(ch: &Channels<R>, c: usize, seg: Segment, period_s: R, dt: R) -> Result<Span, Bound> {
    match ch.theta {
        Some(theta) => encoder_span(theta, c, seg),
        None => period_span(c, half_period_samples(period_s, dt), seg),
    }
}

/// Step 5: the span of the revolution around the coarse centre `c` (by encoder angle, or by
/// `period_s`), the saturation check (`clipped(lo, hi)`), and B and D of `v_z` over it
/// ([`refine_span`]). `Err`: the outcome (edge, or a skip reason). `vz` is scratch, at least a
/// span long (a revolution's samples; shorter: no patch).
pub fn refine<R: Real>(
    ch: &Channels<R>,
    c: usize,
    seg: Segment,
    (period_s, dt): (R, R),
    clipped: impl Fn(usize, usize) -> bool,
    vz: &mut [R],
) -> Result<Refined<R>, Outcome> {
    let sp = span(ch, c, seg, period_s, dt).map_err(Bound::outcome)?;
    refine_span(ch, c, &sp, clipped, vz)
}

/// [`refine`] over a span already found: the saturation check and B and D. `vz` holds at least
/// `sp.hi - sp.lo + 1` values.
pub fn refine_span<R: Real>(
    ch: &Channels<R>,
    c: usize,
    sp: &Span,
    clipped: impl Fn(usize, usize) -> bool,
    vz: &mut [R],
) -> Result<Refined<R>, Outcome> {
    if clipped(sp.lo, sp.hi) {
        return Err(Outcome::Skip(SkipReason::Saturation));
    }
    match find_b_d(ch.fz, ch.t, sp, c, vz) {
        Ok((t_b, t_d)) => Ok(Refined { lo: sp.lo, hi: sp.hi, t_b, t_d, t_c: R::of(0.5) * (t_b + t_d) }),
        Err(Some(_)) => Err(Outcome::Edge),
        Err(None) => Err(Outcome::Skip(SkipReason::NoPatch)),
    }
}
