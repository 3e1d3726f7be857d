//! Steps 6-8: the angle model of a refined revolution, the width check, the window of each axis
//! at the window's angles, and the scalar features of its `az` window.

use crate::numeric::{argmax, argmin, refine_extreme, ParabolaFit};
use crate::passages::{Candidate, Refined};
use crate::{Bound, Outcome, Real, Segment, SkipReason};

use crate::patch::Channels;

/// The angle model of one revolution, relative to its centre:
/// `theta(t) - theta_c = r (t - t_c) + curv (t - t_c)^2`, deg, with `r = before` for `t < t_c`
/// and `after` otherwise (deg/s, rolled direction). With an encoder `before = after` and `curv`
/// come from the least-squares parabola; without one `curv = 0`. `theta_c` is the rolled angle of
/// the centre (0 without an encoder).
#[derive(Debug, Clone, Copy)]
pub struct AngleModel<R> {
    /// The centre's time, s.
    pub t_c: R,
    /// The centre's rolled angle, deg.
    pub theta_c: R,
    /// The rate before the centre, deg/s.
    pub before: R,
    /// The rate after it, deg/s.
    pub after: R,
    /// The curvature, deg/s^2.
    pub curv: R,
}

impl<R: Real> AngleModel<R> {
    /// The angle from the centre at time `t`, deg.
    #[inline]
    pub fn rel(&self, t: R) -> R {
        let d = t - self.t_c;
        d * (if d < R::ZERO { self.before } else { self.after } + self.curv * d)
    }

    /// The time at which the angle from the centre is `rel_deg` (the root of the model nearest
    /// to the centre).
    #[inline]
    pub fn time_of(&self, rel_deg: R) -> R {
        let r = if rel_deg < R::ZERO { self.before } else { self.after };
        // r d + c d^2 = phi  ->  d = 2 phi / (r + sqrt(r^2 + 4 c phi)), stable for c -> 0.
        let disc = r * r + R::of(4.0) * self.curv * rel_deg;
        self.t_c + R::TWO * rel_deg / (r + disc.max(R::ZERO).sqrt())
    }

    /// The angular rate at the centre, deg/s (the mean of both sides without an encoder).
    pub fn rate(&self) -> R {
        R::of(0.5) * (self.before + self.after)
    }

    /// The wheel speed at the centre, rad/s.
    pub fn omega_rad_s(&self) -> R {
        self.rate() * R::of(core::f64::consts::PI / 180.0)
    }
}

/// The rolled rate from candidate `a` to `b`, the next one, where both are refined and in one
/// segment: 360 deg per revolution step over the time between their centres.
pub fn neighbour_rate<R: Real>(a: &Candidate<R>, b: &Candidate<R>) -> Option<R> {
    match (a.refined, b.refined) {
        (Some(Ok(ra)), Some(Ok(rb))) if a.seg == b.seg && b.step > 0 => {
            Some(R::of(360.0) * R::of_usize(b.step) / (rb.t_c - ra.t_c))
        }
        _ => None,
    }
}

/// The least-squares parabola `theta = c0 + c1 d + c2 d^2`, `d = t - t_c`, over `[lo, hi]`:
/// returns `(c0, c1, c2)` (angle at `t_c`, rate there deg/s, curvature deg/s^2). A parabola
/// rather than a line, because a line fitted over a whole revolution is biased at its middle by
/// `c2 T^2/12` when the wheel accelerates (0.3 deg for 2 % speed change per second at 30 km/h).
/// Times are relative to `t_c`, scaled by the span's half-length, and angles relative to
/// `theta[c]`, for conditioning; the 3x3 normal equations are solved by Cramer's rule.
pub fn ls_parabola<R: Real>(theta: &[R], t: &[R], lo: usize, hi: usize, t_c: R, c: usize) -> (R, R, R) {
    let base = theta[c];
    let scale = R::of(0.5) * (t[hi] - t[lo]);
    let mut fit = ParabolaFit::default();
    for i in lo..=hi {
        fit.add((t[i] - t_c) / scale, theta[i] - base);
    }
    let (c0, c1, c2) = fit.solve();
    (base + c0, c1 / scale, c2 / (scale * scale))
}

/// The index `i` in `[lo, hi)` with `t[i] <= x < t[i+1]` (or `x == t[hi]` at `hi - 1`), searched
/// from `guess`; `None` when `x` lies outside `[t[lo], t[hi]]`.
pub fn bracket<R: Real>(t: &[R], x: R, guess: usize, lo: usize, hi: usize) -> Option<usize> {
    if !(x >= t[lo] && x <= t[hi]) || hi <= lo {
        return None;
    }
    let mut i = guess.clamp(lo, hi - 1);
    while t[i] > x {
        i -= 1;
    }
    while i + 1 < hi && t[i + 1] <= x {
        i += 1;
    }
    Some(i)
}

/// Scalar features of a revolution's `az` window (paper section III; METHOD.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Features<R> {
    /// Minimum filtered `az` in the window, g.
    pub z_min: R,
    /// Maximum filtered `az` on the leading side (negative angles), g.
    pub z_lp: R,
    /// Maximum filtered `az` on the trailing side (positive angles), g.
    pub z_tp: R,
    /// `z_lp - z_tp`, g.
    pub z_diff: R,
    /// Patch width D - B, deg.
    pub patch_deg: R,
    /// Patch length in time, `t_D - t_B`, s.
    pub patch_s: R,
}

/// `z_min`, `z_lp`, `z_tp` of the filtered az samples within ±h deg of the centre.
pub fn window_features<R: Real>(
    fz: &[R],
    t: &[R],
    m: &AngleModel<R>,
    h: R,
    (lo, hi): (usize, usize),
    width: R,
) -> Features<R> {
    let (t0, t1) = (m.time_of(-h), m.time_of(h));
    let first = lo + t[lo..=hi].partition_point(|&v| v < t0);
    let last = lo + t[lo..=hi].partition_point(|&v| v <= t1);
    let mid = lo + t[lo..=hi].partition_point(|&v| v < m.t_c);
    let ext = |a: usize, b: usize, max: bool| -> R {
        let r = &fz[a..b];
        let found = if max { argmax(r) } else { argmin(r) };
        match found {
            // Refine only interior extremes of the range.
            Some(i) if i > 0 && i + 1 < r.len() => refine_extreme(r, i).map_or(r[i], |(_, v)| v),
            Some(i) => r[i],
            None => R::NAN,
        }
    };
    let z_min = ext(first, last, false);
    let z_lp = ext(first, mid, true);
    let z_tp = ext(mid, last, true);
    Features { z_min, z_lp, z_tp, z_diff: z_lp - z_tp, patch_deg: width, patch_s: R::NAN }
}

/// What the angle, window and label steps need to know of a revolution besides its span.
#[derive(Debug, Clone, Copy)]
pub struct RevolutionAt<R> {
    /// Coarse centre (the passage's minimum).
    pub c: usize,
    /// Its segment.
    pub seg: Segment,
    /// Revolution index.
    pub rev: usize,
    /// Local period, s.
    pub period_s: R,
    /// Without an encoder: the angular rates before and after the centre (deg/s) from the
    /// neighbouring centres, where those are in the same segment and refined ([`neighbour_rate`]).
    pub rates: (Option<R>, Option<R>),
}

/// Step 6: the angle model of a refined revolution: the encoder's least-squares parabola, or
/// linear in time between the neighbouring centres (one side's rate for both when the other
/// is missing, `360 / period_s` when both are).
pub fn angle_model<R: Real>(ch: &Channels<R>, r: &Refined<R>, rv: &RevolutionAt<R>) -> AngleModel<R> {
    match ch.theta {
        Some(theta) => {
            let (theta_c, w, curv) = ls_parabola(theta, ch.t, r.lo, r.hi, r.t_c, rv.c);
            AngleModel { t_c: r.t_c, theta_c, before: w, after: w, curv }
        }
        None => {
            let fallback = R::of(360.0) / rv.period_s;
            let (before, after) = match rv.rates {
                (Some(b), Some(a)) => (b, a),
                (Some(b), None) => (b, b),
                (None, Some(a)) => (a, a),
                (None, None) => (fallback, fallback),
            };
            AngleModel { t_c: r.t_c, theta_c: R::ZERO, before, after, curv: R::ZERO }
        }
    }
}

/// The width check: the angles of B and D from the centre and the width `D - B`, which must
/// lie in `min_deg..=max_deg`.
pub fn width<R: Real>(
    model: &AngleModel<R>,
    r: &Refined<R>,
    (min_deg, max_deg): (R, R),
) -> Result<(R, R, R), SkipReason> {
    if !(model.before > R::ZERO && model.after > R::ZERO) {
        return Err(SkipReason::NoPatch);
    }
    let b_rel = model.rel(r.t_b);
    let d_rel = model.rel(r.t_d);
    let width = d_rel - b_rel;
    if !(width >= min_deg && width <= max_deg) {
        return Err(SkipReason::Width);
    }
    Ok((b_rel, d_rel, width))
}

/// Step 7: the window of each axis at the angles `angles` (within ±`half_deg`), by linear
/// interpolation on angle between the bracketing samples inside the span. `Err`: the window
/// leaves the span: edge where the span is the recording's first or last revolution (shifted to
/// lie inside), else no usable patch (not the bound of the segment: a stream cannot know it
/// while the segment runs).
pub fn window<R: Real, const N: usize>(
    ch: &Channels<R>,
    model: &AngleModel<R>,
    r: &Refined<R>,
    rv: &RevolutionAt<R>,
    angles: &[R; N],
    half_deg: R,
) -> Result<[[R; N]; 3], Outcome> {
    let (t, fx, fy, fz) = (ch.t, ch.fx, ch.fy, ch.fz);
    let mut w = [[R::ZERO; N]; 3];
    let mut guess = rv.c;
    for (j, &phi) in angles.iter().enumerate() {
        let tj = model.time_of(phi);
        let Some(i) = bracket(t, tj, guess, r.lo, r.hi) else {
            let s = rv.seg;
            let at_end = if model.time_of(-half_deg) < t[r.lo] {
                r.lo == s.a && s.left == Bound::End
            } else {
                r.hi + 1 == s.b && s.right == Bound::End
            };
            return Err(if at_end { Outcome::Edge } else { Outcome::Skip(SkipReason::NoPatch) });
        };
        guess = i;
        let (r0, r1) = (model.rel(t[i]), model.rel(t[i + 1]));
        let f = (phi - r0) / (r1 - r0);
        w[0][j] = fx[i] + f * (fx[i + 1] - fx[i]);
        w[1][j] = fy[i] + f * (fy[i + 1] - fy[i]);
        w[2][j] = fz[i] + f * (fz[i + 1] - fz[i]);
    }
    Ok(w)
}

/// Step 8's features of a revolution ([`window_features`], with the patch's length in time).
pub fn features<R: Real>(
    ch: &Channels<R>,
    model: &AngleModel<R>,
    r: &Refined<R>,
    half_deg: R,
    width: R,
) -> Features<R> {
    Features { patch_s: r.t_d - r.t_b, ..window_features(ch.fz, ch.t, model, half_deg, (r.lo, r.hi), width) }
}
