//! Steps 6-9: the angle model of a refined revolution, the width check, the window of 20 angles,
//! the labels and the features.

use super::*;
use crate::dsp;
use crate::recording::Series;
use crate::samples::{Features, Sample, N_ANGLES};

/// The angle model of one revolution, relative to its centre:
/// `theta(t) - theta_c = r (t - t_c) + curv (t - t_c)^2`, deg, with `r = before` for `t < t_c`
/// and `after` otherwise (deg/s, rolled direction). With an encoder `before = after` and `curv`
/// come from the least-squares parabola; without one `curv = 0`. `theta_c` is the rolled angle of
/// the centre (0 without an encoder).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AngleModel {
    pub(crate) t_c: f64,
    pub(crate) theta_c: f64,
    pub(crate) before: f64,
    pub(crate) after: f64,
    pub(crate) curv: f64,
}

impl AngleModel {
    /// The angle from the centre at time `t`, deg.
    #[inline]
    fn rel(&self, t: f64) -> f64 {
        let d = t - self.t_c;
        d * (if d < 0.0 { self.before } else { self.after } + self.curv * d)
    }
    /// The time at which the angle from the centre is `rel_deg` (the root of the model nearest
    /// to the centre).
    #[inline]
    fn time_of(&self, rel_deg: f64) -> f64 {
        let r = if rel_deg < 0.0 { self.before } else { self.after };
        // r d + c d^2 = phi  ->  d = 2 phi / (r + sqrt(r^2 + 4 c phi)), stable for c -> 0.
        let disc = r * r + 4.0 * self.curv * rel_deg;
        self.t_c + 2.0 * rel_deg / (r + disc.max(0.0).sqrt())
    }
    /// The angular rate at the centre, deg/s (the mean of both sides without an encoder).
    fn rate(&self) -> f64 {
        0.5 * (self.before + self.after)
    }
}

/// The rolled rate from candidate `a` to `b`, the next one, where both are refined and in one
/// segment: 360 deg per revolution step over the time between their centres.
pub(crate) fn neighbour_rate(a: &Candidate, b: &Candidate) -> Option<f64> {
    match (a.refined, b.refined) {
        (Some(Ok(ra)), Some(Ok(rb))) if a.seg == b.seg && b.step > 0 => Some(360.0 * b.step as f64 / (rb.t_c - ra.t_c)),
        _ => None,
    }
}

/// The least-squares parabola `theta = c0 + c1 d + c2 d^2`, `d = t - t_c`, over `[lo, hi]`:
/// returns `(c0, c1, c2)` (angle at `t_c`, rate there deg/s, curvature deg/s^2). A parabola
/// rather than a line, because a line fitted over a whole revolution is biased at its middle by
/// `c2 T^2/12` when the wheel accelerates (0.3 deg for 2 % speed change per second at 30 km/h).
/// Times are relative to `t_c`, scaled by the span's half-length, and angles relative to
/// `theta[c]`, for conditioning; the 3x3 normal equations are solved by Cramer's rule.
pub(super) fn ls_parabola(theta: &[f64], t: &[f64], lo: usize, hi: usize, t_c: f64, c: usize) -> (f64, f64, f64) {
    let base = theta[c];
    let scale = 0.5 * (t[hi] - t[lo]);
    let mut fit = dsp::ParabolaFit::default();
    for i in lo..=hi {
        fit.add((t[i] - t_c) / scale, theta[i] - base);
    }
    let (c0, c1, c2) = fit.solve();
    (base + c0, c1 / scale, c2 / (scale * scale))
}

/// The index `i` in `[lo, hi)` with `t[i] <= x < t[i+1]` (or `x == t[hi]` at `hi - 1`), searched
/// from `guess`; `None` when `x` lies outside `[t[lo], t[hi]]`.
pub(super) fn bracket(t: &[f64], x: f64, guess: usize, lo: usize, hi: usize) -> Option<usize> {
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

/// `z_min`, `z_lp`, `z_tp` of the filtered az samples within ±h deg of the centre.
pub(super) fn window_features(
    fz: &[f64],
    t: &[f64],
    m: &AngleModel,
    h: f64,
    lo: usize,
    hi: usize,
    width: f64,
) -> Features {
    let (t0, t1) = (m.time_of(-h), m.time_of(h));
    let first = lo + t[lo..=hi].partition_point(|&v| v < t0);
    let last = lo + t[lo..=hi].partition_point(|&v| v <= t1);
    let mid = lo + t[lo..=hi].partition_point(|&v| v < m.t_c);
    let ext = |a: usize, b: usize, max: bool| -> f64 {
        let r = &fz[a..b];
        let found = if max { dsp::argmax(r) } else { dsp::argmin(r) };
        match found {
            // Refine only interior extremes of the range.
            Some(i) if i > 0 && i + 1 < r.len() => dsp::refine_extreme(r, i).map_or(r[i], |(_, v)| v),
            Some(i) => r[i],
            None => f64::NAN,
        }
    };
    let z_min = ext(first, last, false);
    let z_lp = ext(first, mid, true);
    let z_tp = ext(mid, last, true);
    Features { z_min, z_lp, z_tp, z_diff: z_lp - z_tp, patch_deg: width, patch_s: f64::NAN }
}

impl Preprocessor {
    /// Step 6: the angle model of a refined revolution: the encoder's least-squares parabola, or
    /// linear in time between the neighbouring centres (one side's rate for both when the other
    /// is missing, `360 / period_s` when both are).
    pub(crate) fn angle_model(&self, ch: &Channels, r: &Refined, rv: &RevolutionAt) -> AngleModel {
        match ch.theta {
            Some(theta) => {
                let (theta_c, w, curv) = ls_parabola(theta, ch.t, r.lo, r.hi, r.t_c, rv.c);
                AngleModel { t_c: r.t_c, theta_c, before: w, after: w, curv }
            }
            None => {
                let fallback = 360.0 / rv.period_s;
                let (before, after) = match rv.rates {
                    (Some(b), Some(a)) => (b, a),
                    (Some(b), None) => (b, b),
                    (None, Some(a)) => (a, a),
                    (None, None) => (fallback, fallback),
                };
                AngleModel { t_c: r.t_c, theta_c: 0.0, before, after, curv: 0.0 }
            }
        }
    }

    /// The width check: the angles of B and D from the centre and the width `D - B`, which must
    /// lie in `patch_min_deg..=patch_max_deg`.
    pub(crate) fn width(&self, model: &AngleModel, r: &Refined) -> Result<(f64, f64, f64), SkipReason> {
        if !(model.before > 0.0 && model.after > 0.0) {
            return Err(SkipReason::NoPatch);
        }
        let b_rel = model.rel(r.t_b);
        let d_rel = model.rel(r.t_d);
        let width = d_rel - b_rel;
        if !(width >= self.cfg.patch_min_deg && width <= self.cfg.patch_max_deg) {
            return Err(SkipReason::Width);
        }
        Ok((b_rel, d_rel, width))
    }

    /// Step 7: the window of each axis at the 20 angles, by linear interpolation on angle
    /// between the bracketing samples inside the span. `Err`: the window leaves the span (the
    /// outcome of the segment end on that side).
    pub(crate) fn window(
        &self,
        ch: &Channels,
        model: &AngleModel,
        r: &Refined,
        rv: &RevolutionAt,
    ) -> Result<[[f64; N_ANGLES]; 3], Outcome> {
        let (t, fx, fy, fz) = (ch.t, ch.fx, ch.fy, ch.fz);
        let mut w = [[0.0; N_ANGLES]; 3];
        let mut guess = rv.c;
        for (j, &phi) in self.angles.iter().enumerate() {
            let tj = model.time_of(phi);
            let Some(i) = bracket(t, tj, guess, r.lo, r.hi) else {
                // The window leaves the span. Where the span is the recording's first or last
                // revolution (shifted to lie inside), the window leaves the data: edge. Elsewhere
                // the angle model and the span disagree: no usable patch. (Not the bound of the
                // segment: online cannot know it while the segment runs.)
                let h = self.cfg.window_half_deg;
                let s = rv.seg;
                let at_end = if model.time_of(-h) < t[r.lo] {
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

    /// Steps 8-9: the labelled [`Sample`] and its [`Patch`] (with the window's [`Features`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn label(
        &self,
        ch: &Channels,
        model: &AngleModel,
        r: &Refined,
        rv: &RevolutionAt,
        (b_rel, d_rel, width): (f64, f64, f64),
        [ax, ay, az]: [[f64; N_ANGLES]; 3],
        labels: &Labels,
        frame: Option<EncoderFrame>,
        out: &mut Sample,
    ) -> Patch {
        let features = Features {
            patch_s: r.t_d - r.t_b,
            ..window_features(ch.fz, ch.t, model, self.cfg.window_half_deg, r.lo, r.hi, width)
        };
        let omega_rad_s = model.rate().to_radians();
        let (centre_deg, b_deg, d_deg) = match frame {
            Some(e) => {
                let c_enc = e.dir * model.theta_c;
                let c_out = if e.wrapped { c_enc.rem_euclid(360.0) } else { c_enc };
                (c_out, c_out + e.dir * b_rel, c_out + e.dir * d_rel)
            }
            None => (0.0, b_rel, d_rel),
        };
        let label = |sr: Option<&Series>| {
            sr.and_then(|s| dsp::interp_linear(&s.t_s, &s.values, r.t_c)).filter(|v| v.is_finite())
        };
        // The run's name into the row's own string: a row reused online keeps its capacity.
        let mut run = std::mem::take(&mut out.run);
        run.clear();
        run.push_str(labels.run);
        *out = Sample {
            run,
            dataset: labels.dataset,
            revolution: rv.rev,
            t_s: r.t_c,
            omega_rad_s,
            vx_kmh: labels.vx_kmh,
            fz_n: labels.fz_n,
            mu: labels.mu,
            slip: label(labels.slip),
            fx_n: label(labels.fx_n),
            ax,
            ay,
            az,
            features: Some(features),
        };
        Patch { revolution: rv.rev, t_s: r.t_c, centre_deg, b_deg, d_deg, features }
    }

    /// Steps 6-9 of one refined revolution: angle model, width, window, label, written into
    /// `out` (whose string keeps its capacity). `Err`: the outcome (a skip reason, or edge).
    pub(crate) fn revolution(
        &self,
        ch: &Channels,
        r: &Refined,
        rv: &RevolutionAt,
        labels: &Labels,
        frame: Option<EncoderFrame>,
        out: &mut Sample,
    ) -> Result<Patch, Outcome> {
        let model = self.angle_model(ch, r, rv);
        let width = self.width(&model, r).map_err(Outcome::Skip)?;
        let windows = self.window(ch, &model, r, rv)?;
        Ok(self.label(ch, &model, r, rv, width, windows, labels, frame, out))
    }
}
