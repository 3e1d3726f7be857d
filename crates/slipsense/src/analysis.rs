//! The paper's section III ("Data Analysis", Figs. 6-17; METHOD.md §7 "scalar features"): the
//! numbers behind its figures, computed from the same pipeline outputs that the regressors see.
//!
//! ## Per-revolution curves ([`revolution_curve`])
//! For one revolution that [`crate::revolution::preprocess`] turned into a sample (centre time
//! `t_c`, wheel rate `w = omega_rad_s` in deg/s), the raw channels over `t_c ± (180 deg / w +
//! a quarter revolution)` are low-passed with the pipeline's filter (Butterworth, zero phase,
//! [`crate::dsp::sosfiltfilt`]); the quarter revolution on each side lets the filter's edge
//! transient die out before the curve starts. The angle of each sample from the detected patch
//! centre is `phi = w (t - t_c)` deg, **negative on the leading edge** (before the centre in
//! time) and positive on the trailing edge, as in the paper. (The pipeline's own angle model adds
//! a curvature term from the encoder; over a revolution it differs by well under 0.1 deg.) A
//! stretch holding a time gap or a non-finite sample gives no curve.
//!
//! - `ax, ay, az` (g) on a uniform angle grid `-H, -H + s, ..., H` (default `H = 180`, `s = 0.25`
//!   deg), by linear interpolation in time.
//! - `v_z(t) = ∫ (az - mean az) g dt` (m/s) over the revolution `|phi| <= 180` (trapezoid rule), as
//!   the pipeline integrates it to find B and D (METHOD.md §3.3); its mean over the revolution is
//!   then removed, which moves the curve but not its extremes. B and D are the pipeline's.
//! - **Vertical deformation** `d(phi)` (mm, positive towards the axle) by double integration of
//!   `az` over `|phi| <= W` (default `W = 70` deg):
//!   `a = (az - mean az) g`, `v = ∫ a dt`, `s = ∫ v dt` (trapezoid, from `phi = -W`), then
//!   `d = s - q`, `q(t) = q0 + q1 (t - t_c) + q2 (t - t_c)^2` the least-squares parabola of `s`
//!   over the outer arcs `W_in <= |phi| <= W` (default `W_in = 40` deg), where the liner is round.
//!   The parabola is the choice that keeps the integral bounded and meaningful: its linear part is
//!   the unknown initial velocity and position; its quadratic part is any constant residual
//!   acceleration (the centripetal level `Omega^2 r` that de-meaning only estimates); and it
//!   absorbs, to second order in `phi`, the gravity term `g cos(theta)`, whose double integral
//!   `-g cos(theta) / Omega^2` (4 mm at 60 km/h, 16 mm at 30 km/h) would otherwise swamp the
//!   deformation. The inward displacement of the liner obeys `d'' = az - Omega^2 r - g cos theta`,
//!   so `d` is zero on the round arcs and peaks inside the patch. Neglected: the change
//!   `-Omega^2 d` of the centripetal term at the deformed point, a symmetric error of about
//!   `d s^2` (`s` the dip's angular width in rad; ~3-5 %) that does not move the peak.
//! - The feature positions ([`FeatureMarks`]): `z_min` (minimum), `z_lp` / `z_tp` (maxima on the
//!   leading / trailing half) of the filtered `az` samples within the window `±h`
//!   (`h = window_half_deg`, 35 deg), refined by the parabola vertex, as the pipeline computes the
//!   [`Features`] values.
//!
//! ## Frames of the patch centre ([`axle_offsets`])
//! The detected centre (midpoint of B and D) moves with the pressure centre. With an encoder the
//! centre's encoder angle shows that movement: per run, `e_k = wrap(dir (centre_k - c))` (deg,
//! `c` the circular mean over the run, `dir` the encoder's direction, known from `B < centre` in
//! the rolling direction), and the free-rolling centre is the intercept `alpha` of the
//! least-squares line `e = alpha + beta kappa` over the revolutions with `|kappa| <= 5 %`. The
//! offset of revolution `k` from the free-rolling centre (the point under the axle) is
//! `e_k - alpha`. Without an encoder every centre reads 0 and no offsets exist.
//!
//! ## Statement checks
//! Each statement of section III becomes a number: [`az_shape`] (low centre, high sides),
//! [`sign_agreement`] (`z_lp > z_tp` when driving and the reverse when braking),
//! [`condition_fits`] (`z_min` linear in slip, per speed and load), [`saturation`] (`z_diff`
//! saturates beyond about 8 %), [`deformation_comparison`] (the deformation peak behind the patch
//! centre when driving, ahead of it when braking).
//!
//! ## Which run each figure uses ([`pick_run`], [`pick_free_rolling`])
//! As in the paper: Fig. 6 and 17 the revolution of smallest `|kappa|` at 60 km/h, 4020 N (Data
//! Set 2, else 1, else any); Figs. 7-9 Data Set 3, 60 km/h, 2680 N; Fig. 10 Data Set 1, 60 km/h,
//! 2680 N; Fig. 15 Data Set 1, 60 km/h, 4020 N. When no run has that condition, the closest one
//! is taken (same data set first, then speed, then load, then the widest slip range).

use crate::dsp::{self, DspError};
use crate::recording::Recording;
use crate::revolution::{Extraction, Features, Patch, PreprocessConfig};
use crate::samples::{Sample, SampleSet, N_ANGLES};
use crate::G;

/// Errors of the analysis computations.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A setting is outside its documented range.
    #[error("analysis setting {name} = {value} is outside its valid range {range}")]
    InvalidConfig {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        range: &'static str,
    },
    /// The low-pass filter could not be designed or applied for this recording.
    #[error("{run}: low-pass filter: {source}")]
    Filter {
        /// The run.
        run: String,
        /// The filter error.
        source: DspError,
    },
    /// The extraction does not belong to the recording (samples and patches differ in number).
    #[error("{run}: {samples} samples but {patches} patches")]
    Mismatch {
        /// The run.
        run: String,
        /// Samples.
        samples: usize,
        /// Patches.
        patches: usize,
    },
}

/// Settings of the per-revolution curves. Each has a default and a valid range, checked by
/// [`CurveConfig::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct CurveConfig {
    /// Half-width of the angle grid, deg. Default 180; valid 35..=180.
    pub half_span_deg: f64,
    /// Grid step, deg. Default 0.25; valid 0.01..=5.
    pub step_deg: f64,
    /// Half-width `W` of the double-integration arc, deg. Default 70; valid 30..=150, and at
    /// least `reference_inner_deg + 10`.
    pub deformation_half_deg: f64,
    /// Inner edge `W_in` of the outer (round) arcs the parabola is fitted on, deg. Default 40;
    /// valid 15..=140, and at most `deformation_half_deg - 10`.
    pub reference_inner_deg: f64,
}

impl Default for CurveConfig {
    fn default() -> Self {
        CurveConfig { half_span_deg: 180.0, step_deg: 0.25, deformation_half_deg: 70.0, reference_inner_deg: 40.0 }
    }
}

impl CurveConfig {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let bad = |name: &'static str, value: f64, range: &'static str| {
            Err(AnalysisError::InvalidConfig { name, value, range })
        };
        if !(35.0..=180.0).contains(&self.half_span_deg) {
            return bad("half_span_deg", self.half_span_deg, "35..=180");
        }
        if !(0.01..=5.0).contains(&self.step_deg) {
            return bad("step_deg", self.step_deg, "0.01..=5");
        }
        if !(30.0..=150.0).contains(&self.deformation_half_deg) {
            return bad("deformation_half_deg", self.deformation_half_deg, "30..=150");
        }
        if !(15.0..=140.0).contains(&self.reference_inner_deg)
            || self.reference_inner_deg > self.deformation_half_deg - 10.0
        {
            return bad("reference_inner_deg", self.reference_inner_deg, "15..=140 and <= deformation_half_deg - 10");
        }
        Ok(())
    }

    /// The angle grid, deg: `-H + j s` for `j = 0 ..= round(2H/s)`.
    pub fn grid(&self) -> Vec<f64> {
        let n = (2.0 * self.half_span_deg / self.step_deg).round() as usize;
        (0..=n).map(|j| -self.half_span_deg + j as f64 * self.step_deg).collect()
    }
}

/// A point of a curve: angle from the patch centre (deg) and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    /// Angle from the detected patch centre, deg (negative: leading edge).
    pub angle_deg: f64,
    /// The value (g for the az features).
    pub value: f64,
}

/// Where the `az` features lie in the window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureMarks {
    /// The minimum.
    pub z_min: Mark,
    /// The leading-side maximum.
    pub z_lp: Mark,
    /// The trailing-side maximum.
    pub z_tp: Mark,
}

/// One revolution's filtered signals against the angle from its detected patch centre.
#[derive(Debug, Clone, PartialEq)]
pub struct RevolutionCurve {
    /// The run.
    pub run: String,
    /// The revolution index.
    pub revolution: usize,
    /// Time of the patch centre, s.
    pub t_s: f64,
    /// Rig slip ratio at the centre.
    pub slip: Option<f64>,
    /// Rig Fx at the centre, N.
    pub fx_n: Option<f64>,
    /// Wheel speed, rad/s.
    pub omega_rad_s: f64,
    /// The angle grid, deg (negative: leading edge).
    pub angle_deg: Vec<f64>,
    /// Filtered circumferential acceleration on the grid, g.
    pub ax: Vec<f64>,
    /// Filtered lateral acceleration, g.
    pub ay: Vec<f64>,
    /// Filtered radial acceleration, g.
    pub az: Vec<f64>,
    /// Vertical velocity `v_z`, m/s (mean over the revolution removed).
    pub vz_m_s: Vec<f64>,
    /// Vertical deformation by double integration, mm (NaN outside `±W`).
    pub deformation_mm: Vec<f64>,
    /// Point B (the pipeline's), deg from the centre.
    pub b_deg: f64,
    /// Point D (the pipeline's), deg from the centre.
    pub d_deg: f64,
    /// Where the az features lie.
    pub marks: FeatureMarks,
    /// The pipeline's features of this revolution.
    pub features: Features,
    /// Angle of the largest deformation from the detected centre, deg (parabola-refined).
    pub deformation_peak_deg: f64,
    /// The largest deformation, mm.
    pub deformation_peak_mm: f64,
}

impl RevolutionCurve {
    /// `v_z` at `angle_deg`, linearly interpolated on the grid (for marking B and D on the curve).
    pub fn vz_at(&self, angle_deg: f64) -> f64 {
        interp_or_nan(&self.angle_deg, &self.vz_m_s, angle_deg)
    }

    /// `az` at `angle_deg`, linearly interpolated on the grid.
    pub fn az_at(&self, angle_deg: f64) -> f64 {
        interp_or_nan(&self.angle_deg, &self.az, angle_deg)
    }
}

fn interp_or_nan(x: &[f64], y: &[f64], at: f64) -> f64 {
    dsp::interp_linear(x, y, at).unwrap_or(f64::NAN)
}

/// The filter and time base of one recording, shared by its revolutions.
pub struct CurveMaker<'a> {
    rec: &'a Recording,
    sos: Vec<[f64; 6]>,
    dt: f64,
    pre: &'a PreprocessConfig,
    cfg: &'a CurveConfig,
}

impl<'a> CurveMaker<'a> {
    /// Design the pipeline's low-pass for `rec` (its median sample interval).
    pub fn new(rec: &'a Recording, pre: &'a PreprocessConfig, cfg: &'a CurveConfig) -> Result<Self, AnalysisError> {
        cfg.validate()?;
        let mut d: Vec<f64> = rec.t_s.windows(2).map(|w| w[1] - w[0]).filter(|v| v.is_finite()).collect();
        let dt = median(&mut d);
        let sos = dsp::butter_lowpass_sos(pre.filter_order, pre.cutoff_hz, 1.0 / dt)
            .map_err(|source| AnalysisError::Filter { run: rec.name.clone(), source })?;
        Ok(CurveMaker { rec, sos, dt, pre, cfg })
    }

    /// The curve of one revolution, given its sample and patch; `Ok(None)` when its stretch of
    /// the recording holds a gap or a non-finite value, or is too short to filter, or the
    /// recording lacks `ax_g` or `ay_g`.
    pub fn curve(&self, s: &Sample, p: &Patch) -> Result<Option<RevolutionCurve>, AnalysisError> {
        let rec = self.rec;
        let t = &rec.t_s;
        let rate = s.omega_rad_s.to_degrees();
        if !(rate > 0.0 && rate.is_finite()) {
            return Ok(None);
        }
        let t_c = p.t_s;
        let reach = 180.0 / rate + 90.0 / rate;
        let i0 = t.partition_point(|&v| v < t_c - reach);
        let i1 = t.partition_point(|&v| v <= t_c + reach);
        // The curves show all three axes: a recording without ax_g or ay_g has none.
        let (Some(ts), Some(ax), Some(ay), Some(az)) = (
            t.get(i0..i1),
            rec.ax_g.as_ref().and_then(|v| v.get(i0..i1)),
            rec.ay_g.as_ref().and_then(|v| v.get(i0..i1)),
            rec.az_g.get(i0..i1),
        ) else {
            return Ok(None);
        };
        let clean =
            ts.windows(2).all(|w| w[1] - w[0] <= 1.5 * self.dt) && ax.iter().chain(ay).chain(az).all(|v| v.is_finite());
        if !clean || ts.len() <= dsp::padlen(&self.sos) + 1 {
            return Ok(None);
        }
        let filt = |x: &[f64]| {
            dsp::sosfiltfilt(&self.sos, x).map_err(|source| AnalysisError::Filter { run: rec.name.clone(), source })
        };
        let (fx, fy, fz) = (filt(ax)?, filt(ay)?, filt(az)?);
        let rel: Vec<f64> = ts.iter().map(|&v| rate * (v - t_c)).collect();

        // v_z over the revolution, as the pipeline integrates it.
        let (r0, r1) = range_within(&rel, 180.0);
        let vz = match (rel.get(r0..r1), fz.get(r0..r1), ts.get(r0..r1)) {
            (Some(_), Some(z), Some(tt)) if z.len() > 2 => {
                let m = mean(z);
                let a: Vec<f64> = z.iter().map(|v| (v - m) * G).collect();
                let mut v = dsp::cumulative_trapezoid(&a, tt).unwrap_or_default();
                let mv = mean(&v);
                v.iter_mut().for_each(|x| *x -= mv);
                v
            }
            _ => return Ok(None),
        };
        let rel_v = rel.get(r0..r1).unwrap_or_default();

        // Deformation over |phi| <= W.
        let w = self.cfg.deformation_half_deg;
        let (q0, q1) = range_within(&rel, w);
        let (rel_d, def) = match (rel.get(q0..q1), fz.get(q0..q1), ts.get(q0..q1)) {
            (Some(r), Some(z), Some(tt)) if z.len() > 8 => {
                (r, deformation(r, z, tt, t_c, self.cfg.reference_inner_deg))
            }
            _ => return Ok(None),
        };
        let Some(def) = def else { return Ok(None) };

        // Feature marks within the window.
        let h = self.pre.window_half_deg;
        let (w0, w1) = range_within(&rel, h);
        let (Some(rw), Some(zw)) = (rel.get(w0..w1), fz.get(w0..w1)) else {
            return Ok(None);
        };
        let mid = rw.partition_point(|&v| v < 0.0);
        let marks = FeatureMarks {
            z_min: extreme(rw, zw, 0, rw.len(), false),
            z_lp: extreme(rw, zw, 0, mid, true),
            z_tp: extreme(rw, zw, mid, rw.len(), true),
        };

        // Deformation peak within the window.
        let (p0, p1) = range_within(rel_d, h);
        let peak = extreme(rel_d, &def, p0, p1, true);

        let grid = self.cfg.grid();
        let on_grid = |x: &[f64], y: &[f64]| -> Vec<f64> { resample(x, y, &grid) };
        let def_mm: Vec<f64> = def.iter().map(|v| 1000.0 * v).collect();
        Ok(Some(RevolutionCurve {
            run: s.run.clone(),
            revolution: s.revolution,
            t_s: t_c,
            slip: s.slip,
            fx_n: s.fx_n,
            omega_rad_s: s.omega_rad_s,
            ax: on_grid(&rel, &fx),
            ay: on_grid(&rel, &fy),
            az: on_grid(&rel, &fz),
            vz_m_s: on_grid(rel_v, &vz),
            deformation_mm: on_grid(rel_d, &def_mm),
            angle_deg: grid.clone(),
            b_deg: -(p.b_deg - p.centre_deg).abs(),
            d_deg: (p.d_deg - p.centre_deg).abs(),
            marks,
            features: p.features,
            deformation_peak_deg: peak.angle_deg,
            deformation_peak_mm: 1000.0 * peak.value,
        }))
    }
}

/// The curves of the revolutions of `ex` for which `select(sample)` holds, in time order;
/// revolutions whose stretch is unusable are left out.
pub fn revolution_curves(
    rec: &Recording,
    ex: &Extraction,
    pre: &PreprocessConfig,
    cfg: &CurveConfig,
    mut select: impl FnMut(&Sample) -> bool,
) -> Result<Vec<RevolutionCurve>, AnalysisError> {
    if ex.samples.len() != ex.patches.len() {
        return Err(AnalysisError::Mismatch {
            run: rec.name.clone(),
            samples: ex.samples.len(),
            patches: ex.patches.len(),
        });
    }
    let maker = CurveMaker::new(rec, pre, cfg)?;
    let mut out = Vec::new();
    for (s, p) in ex.samples.iter().zip(&ex.patches) {
        if select(s) {
            if let Some(c) = maker.curve(s, p)? {
                out.push(c);
            }
        }
    }
    Ok(out)
}

/// One revolution's curve ([`revolution_curves`] for a single revolution index).
pub fn revolution_curve(
    rec: &Recording,
    ex: &Extraction,
    pre: &PreprocessConfig,
    cfg: &CurveConfig,
    revolution: usize,
) -> Result<Option<RevolutionCurve>, AnalysisError> {
    Ok(revolution_curves(rec, ex, pre, cfg, |s| s.revolution == revolution)?.into_iter().next())
}

/// `[a, b)`: the indices of the sorted `rel` with `|rel| <= h`.
fn range_within(rel: &[f64], h: f64) -> (usize, usize) {
    (rel.partition_point(|&v| v < -h), rel.partition_point(|&v| v <= h))
}

/// The extreme of `y[a..b]` with its abscissa, refined by the parabola vertex when interior.
fn extreme(x: &[f64], y: &[f64], a: usize, b: usize, max: bool) -> Mark {
    let nan = Mark { angle_deg: f64::NAN, value: f64::NAN };
    let Some(r) = y.get(a..b) else { return nan };
    let found = if max { dsp::argmax(r) } else { dsp::argmin(r) };
    let Some(i) = found else { return nan };
    let at = |k: usize| x.get(a + k).copied().unwrap_or(f64::NAN);
    let plain = Mark { angle_deg: at(i), value: r.get(i).copied().unwrap_or(f64::NAN) };
    if i == 0 || i + 1 >= r.len() {
        return plain;
    }
    match dsp::refine_extreme(r, i) {
        Some((pos, v)) => {
            let f = pos - i as f64;
            let x0 = at(i);
            let step = if f >= 0.0 { at(i + 1) - x0 } else { x0 - at(i - 1) };
            Mark { angle_deg: x0 + f * step, value: v }
        }
        None => plain,
    }
}

/// The double integral of `(z - mean z) g` over `tt`, minus its least-squares parabola on the
/// arcs `|rel| >= inner`; `None` when those arcs hold fewer than 3 points on either side.
fn deformation(rel: &[f64], z: &[f64], tt: &[f64], t_c: f64, inner: f64) -> Option<Vec<f64>> {
    let m = mean(z);
    let a: Vec<f64> = z.iter().map(|v| (v - m) * G).collect();
    let v = dsp::cumulative_trapezoid(&a, tt).ok()?;
    let s = dsp::cumulative_trapezoid(&v, tt).ok()?;
    let outer = |r: f64| r.abs() >= inner;
    let n_lead = rel.iter().filter(|&&r| r <= -inner).count();
    let n_trail = rel.iter().filter(|&&r| r >= inner).count();
    if n_lead < 3 || n_trail < 3 {
        return None;
    }
    let pts: Vec<(f64, f64)> =
        rel.iter().zip(tt).zip(&s).filter(|((r, _), _)| outer(**r)).map(|((_, &t), &y)| (t - t_c, y)).collect();
    let (c0, c1, c2) = lsq_parabola(&pts)?;
    Some(
        tt.iter()
            .zip(&s)
            .map(|(&t, &y)| {
                let d = t - t_c;
                y - (c0 + c1 * d + c2 * d * d)
            })
            .collect(),
    )
}

/// The least-squares parabola `y = c0 + c1 x + c2 x^2` through `pts` (x scaled by its largest
/// magnitude for conditioning; Cramer's rule on the 3x3 normal equations).
fn lsq_parabola(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let scale = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    if scale.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || pts.len() < 3 {
        return None;
    }
    let mut fit = dsp::ParabolaFit::default();
    for &(x, y) in pts {
        fit.add(x / scale, y);
    }
    if fit.determinant().abs().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let (c0, c1, c2) = fit.solve();
    Some((c0, c1 / scale, c2 / (scale * scale)))
}

/// `y(x)` linearly interpolated at each grid point (NaN outside `x`'s range).
fn resample(x: &[f64], y: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(grid.len());
    let mut i = 0usize;
    for &g in grid {
        while i + 2 < x.len() && x.get(i + 1).is_some_and(|&v| v < g) {
            i += 1;
        }
        let val = match (x.get(i), x.get(i + 1), y.get(i), y.get(i + 1)) {
            (Some(&x0), Some(&x1), Some(&y0), Some(&y1)) if g >= x0 && g <= x1 && x1 > x0 => {
                dsp::lerp(x0, y0, x1, y1, g)
            }
            _ => f64::NAN,
        };
        out.push(val);
    }
    out
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let hi = v.get(n / 2).copied().unwrap_or(f64::NAN);
    if n % 2 == 1 {
        hi
    } else {
        0.5 * (hi + v.get(n / 2 - 1).copied().unwrap_or(hi))
    }
}

/// `x` wrapped into `(-180, 180]` deg.
fn wrap180(x: f64) -> f64 {
    let r = x.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// Per revolution of one run, the offset (deg, in the rolling direction) of the detected patch
/// centre from the free-rolling centre (see the module docs); `None` without an encoder (every
/// centre reads 0) or when fewer than 3 revolutions have `|kappa| <= 5 %` with both signs or
/// zero among them.
pub fn axle_offsets(samples: &[Sample], patches: &[Patch]) -> Option<Vec<f64>> {
    if patches.is_empty() || patches.iter().all(|p| p.centre_deg == 0.0) {
        return None;
    }
    let dir = {
        let s: f64 = patches.iter().map(|p| (p.centre_deg - p.b_deg).signum()).sum();
        if s >= 0.0 {
            1.0
        } else {
            -1.0
        }
    };
    let (sx, sy) = patches.iter().fold((0.0, 0.0), |(a, b), p| {
        let r = p.centre_deg.to_radians();
        (a + r.cos(), b + r.sin())
    });
    let c = sy.atan2(sx).to_degrees();
    let e: Vec<f64> = patches.iter().map(|p| wrap180(dir * (p.centre_deg - c))).collect();
    let (xs, ys): (Vec<f64>, Vec<f64>) =
        samples.iter().zip(&e).filter_map(|(s, &ek)| s.slip.filter(|k| k.abs() <= 0.05).map(|k| (k, ek))).unzip();
    let has_both = xs.iter().any(|&k| k >= 0.0) && xs.iter().any(|&k| k <= 0.0);
    if xs.len() < 3 || !has_both {
        return None;
    }
    let fit = line_fit(&xs, &ys)?;
    Some(e.iter().map(|v| v - fit.intercept).collect())
}

/// A least-squares line `y = intercept + slope x`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LineFit {
    /// The slope.
    pub slope: f64,
    /// The intercept.
    pub intercept: f64,
    /// Coefficient of determination `1 - SS_res/SS_tot`.
    pub r2: f64,
    /// Residual rms.
    pub rms: f64,
    /// Points fitted.
    pub n: usize,
}

/// The least-squares line through the finite pairs; `None` for fewer than 2 points or no spread
/// in x.
pub fn line_fit(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let pts: Vec<(f64, f64)> =
        x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(&a, &b)| (a, b)).collect();
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = pts.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum();
    let r2 = if syy > 0.0 { 1.0 - ss_res / syy } else { 1.0 };
    Some(LineFit { slope, intercept, r2, rms: (ss_res / nf).sqrt(), n })
}

/// A nominal operating condition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Condition {
    /// Belt speed, km/h.
    pub vx_kmh: f64,
    /// Load, N.
    pub fz_n: f64,
}

/// The distinct conditions of `set`, sorted by speed then load (NaN conditions left out).
pub fn conditions(set: &SampleSet) -> Vec<Condition> {
    let mut out: Vec<Condition> = Vec::new();
    for s in &set.rows {
        if s.vx_kmh.is_finite()
            && s.fz_n.is_finite()
            && !out.iter().any(|c| same(c.vx_kmh, s.vx_kmh) && same(c.fz_n, s.fz_n))
        {
            out.push(Condition { vx_kmh: s.vx_kmh, fz_n: s.fz_n });
        }
    }
    out.sort_by(|a, b| a.vx_kmh.total_cmp(&b.vx_kmh).then(a.fz_n.total_cmp(&b.fz_n)));
    out
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0)
}

/// Whether a sample has this condition.
pub fn in_condition(s: &Sample, c: &Condition) -> bool {
    same(s.vx_kmh, c.vx_kmh) && same(s.fz_n, c.fz_n)
}

/// A line fitted per condition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ConditionFit {
    /// The condition.
    pub condition: Condition,
    /// The fit of the value against slip in percent.
    pub fit: LineFit,
    /// Mean |value| over the fitted rows.
    pub mean_abs: f64,
}

/// Per condition, the line of `values` (one per row of `set`) against slip in percent, over the
/// rows with slip in `[lo_pct, hi_pct]` %.
pub fn condition_fits(set: &SampleSet, values: &[f64], lo_pct: f64, hi_pct: f64) -> Vec<ConditionFit> {
    conditions(set)
        .into_iter()
        .filter_map(|c| {
            let (x, y) = slip_pairs(set, values, |s| in_condition(s, &c), lo_pct, hi_pct);
            let fit = line_fit(&x, &y)?;
            let mean_abs = y.iter().map(|v| v.abs()).sum::<f64>() / y.len().max(1) as f64;
            Some(ConditionFit { condition: c, fit, mean_abs })
        })
        .collect()
}

/// `(slip %, value)` of the rows passing `keep` with slip in `[lo, hi]` % and a finite value.
pub fn slip_pairs(
    set: &SampleSet,
    values: &[f64],
    keep: impl Fn(&Sample) -> bool,
    lo: f64,
    hi: f64,
) -> (Vec<f64>, Vec<f64>) {
    set.rows
        .iter()
        .zip(values)
        .filter(|(s, v)| keep(s) && v.is_finite())
        .filter_map(|(s, &v)| s.slip.map(|k| (100.0 * k, v)))
        .filter(|(k, _)| *k >= lo && *k <= hi)
        .unzip()
}

/// How often a value's sign follows the slip's.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SignAgreement {
    /// Rows with slip >= the threshold.
    pub driving: usize,
    /// Of those, rows with a positive value.
    pub driving_positive: usize,
    /// Rows with slip <= -threshold.
    pub braking: usize,
    /// Of those, rows with a negative value.
    pub braking_negative: usize,
    /// Mean value over the driving rows.
    pub driving_mean: f64,
    /// Mean value over the braking rows.
    pub braking_mean: f64,
}

impl SignAgreement {
    /// The fraction of driving rows with a positive value.
    pub fn driving_fraction(&self) -> f64 {
        self.driving_positive as f64 / self.driving.max(1) as f64
    }
    /// The fraction of braking rows with a negative value.
    pub fn braking_fraction(&self) -> f64 {
        self.braking_negative as f64 / self.braking.max(1) as f64
    }
}

/// The sign of `values` (e.g. `z_diff = z_lp - z_tp`) on driving (`slip >= min_abs`) and braking
/// (`slip <= -min_abs`) rows of `set` passing `keep`.
pub fn sign_agreement(set: &SampleSet, values: &[f64], min_abs: f64, keep: impl Fn(&Sample) -> bool) -> SignAgreement {
    let mut a = SignAgreement {
        driving: 0,
        driving_positive: 0,
        braking: 0,
        braking_negative: 0,
        driving_mean: 0.0,
        braking_mean: 0.0,
    };
    for (s, &v) in set.rows.iter().zip(values) {
        let (Some(k), true) = (s.slip, v.is_finite() && keep(s)) else { continue };
        if k >= min_abs {
            a.driving += 1;
            a.driving_positive += usize::from(v > 0.0);
            a.driving_mean += v;
        } else if k <= -min_abs {
            a.braking += 1;
            a.braking_negative += usize::from(v < 0.0);
            a.braking_mean += v;
        }
    }
    a.driving_mean /= a.driving.max(1) as f64;
    a.braking_mean /= a.braking.max(1) as f64;
    a
}

/// Saturation of a value against slip in one condition (paper: `z_diff` "increases linearly
/// between the -4 % and 8 % slip ratios" and "tends to saturate" beyond).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Saturation {
    /// The condition.
    pub condition: Condition,
    /// The line over slip in [-4, 8] %.
    pub linear: LineFit,
    /// The line over slip in [8, 30] % (driving).
    pub beyond: LineFit,
    /// `beyond.slope / linear.slope`: well below 1 when the value saturates.
    pub ratio: f64,
    /// Mean value over slip in [3, 5] %.
    pub at_plus_4: f64,
    /// Mean value over slip in [-5, -3] %.
    pub at_minus_4: f64,
}

/// Per condition with rows on both sides of 8 %, the [`Saturation`] of `values` against slip.
pub fn saturation(set: &SampleSet, values: &[f64]) -> Vec<Saturation> {
    conditions(set)
        .into_iter()
        .filter_map(|c| {
            let k = |s: &Sample| in_condition(s, &c);
            let (x, y) = slip_pairs(set, values, k, -4.0, 8.0);
            let linear = line_fit(&x, &y)?;
            let (x, y) = slip_pairs(set, values, k, 8.0, 30.0);
            let beyond = line_fit(&x, &y).filter(|f| f.n >= 5)?;
            let m = |lo, hi| {
                let (_, y) = slip_pairs(set, values, k, lo, hi);
                mean(&y)
            };
            Some(Saturation {
                condition: c,
                linear,
                beyond,
                ratio: beyond.slope / linear.slope,
                at_plus_4: m(3.0, 5.0),
                at_minus_4: m(-5.0, -3.0),
            })
        })
        .collect()
}

/// The shape of one revolution's `az` (paper Fig. 6: "a clear feature of the low center and high
/// sides").
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AzShape {
    /// `z_min`, g.
    pub centre_g: f64,
    /// The leading peak `z_lp`, g.
    pub lead_peak_g: f64,
    /// The trailing peak `z_tp`, g.
    pub trail_peak_g: f64,
    /// Mean `az` over 60-120 deg either side of the centre (away from the patch), g.
    pub away_g: f64,
}

/// The [`AzShape`] of a curve.
pub fn az_shape(c: &RevolutionCurve) -> AzShape {
    let away: Vec<f64> = c
        .angle_deg
        .iter()
        .zip(&c.az)
        .filter(|(a, v)| (60.0..=120.0).contains(&a.abs()) && v.is_finite())
        .map(|(_, &v)| v)
        .collect();
    AzShape {
        centre_g: c.marks.z_min.value,
        lead_peak_g: c.marks.z_lp.value,
        trail_peak_g: c.marks.z_tp.value,
        away_g: mean(&away),
    }
}

/// The mean deformation of a group of revolutions, on a common angle axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DeformationGroup {
    /// Revolutions averaged.
    pub n: usize,
    /// Mean slip ratio.
    pub slip: f64,
    /// Mean Fx, N (NaN without the channel).
    pub fx_n: f64,
    /// The mean deformation on [`DeformationComparison::angle_deg`], mm.
    pub mm: Vec<f64>,
    /// Angle of the mean curve's peak on that axis, deg.
    pub peak_deg: f64,
    /// The mean curve's peak, mm.
    pub peak_mm: f64,
    /// Mean over the revolutions of their deformation peak's angle from their own detected
    /// centre, deg.
    pub peak_from_detected_deg: f64,
    /// Mean offset of the detected centre from the free-rolling centre, deg (NaN without an
    /// encoder).
    pub centre_offset_deg: f64,
}

/// Fig. 15's data: the vertical deformation when driving and when braking.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DeformationComparison {
    /// The run.
    pub run: String,
    /// Whether the angle axis is measured from the free-rolling centre (with an encoder) rather
    /// than from each revolution's detected centre.
    pub from_free_rolling_centre: bool,
    /// The angle axis, deg (negative: leading edge).
    pub angle_deg: Vec<f64>,
    /// The driving revolutions (slip >= 7/8 of the run's largest).
    pub driving: DeformationGroup,
    /// The braking revolutions (slip <= 7/8 of the run's smallest).
    pub braking: DeformationGroup,
}

impl DeformationComparison {
    /// The statement of Fig. 15 as a number each: the driving peak's angle minus the braking
    /// peak's (positive when the driving peak lies behind, towards the trailing edge).
    pub fn peak_separation_deg(&self) -> f64 {
        self.driving.peak_deg - self.braking.peak_deg
    }
}

/// Fig. 15 from one run's curves: the driving group (slip >= 7/8 of the largest slip in
/// `curves`) and the braking group (<= 7/8 of the smallest), each averaged on the axis measured
/// from the free-rolling centre (when `offsets`, one per curve from [`axle_offsets`], are given)
/// or from each revolution's detected centre. `None` without both groups.
pub fn deformation_comparison(curves: &[RevolutionCurve], offsets: Option<&[f64]>) -> Option<DeformationComparison> {
    let first = curves.first()?;
    let slips: Vec<f64> = curves.iter().filter_map(|c| c.slip).collect();
    let hi = slips.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = slips.iter().copied().fold(f64::INFINITY, f64::min);
    if !(hi > 0.0 && lo < 0.0) {
        return None;
    }
    let offsets = offsets.filter(|o| o.len() == curves.len());
    let grid = first.angle_deg.clone();
    let group = |pick: &dyn Fn(f64) -> bool| -> Option<DeformationGroup> {
        let idx: Vec<usize> =
            (0..curves.len()).filter(|&i| curves.get(i).and_then(|c| c.slip).is_some_and(pick)).collect();
        if idx.is_empty() {
            return None;
        }
        let mut sum = vec![0.0; grid.len()];
        let mut cnt = vec![0usize; grid.len()];
        let (mut ks, mut fs, mut pk, mut off) = (0.0, 0.0, 0.0, 0.0);
        for &i in &idx {
            let c = curves.get(i)?;
            let o = offsets.and_then(|o| o.get(i).copied()).unwrap_or(0.0);
            let shifted: Vec<f64> = c.angle_deg.iter().map(|a| a + o).collect();
            let v = resample(&shifted, &c.deformation_mm, &grid);
            for ((s, n), x) in sum.iter_mut().zip(cnt.iter_mut()).zip(&v) {
                if x.is_finite() {
                    *s += x;
                    *n += 1;
                }
            }
            ks += c.slip.unwrap_or(f64::NAN);
            fs += c.fx_n.unwrap_or(f64::NAN);
            pk += c.deformation_peak_deg;
            off += o;
        }
        let n = idx.len() as f64;
        let mm: Vec<f64> =
            sum.iter().zip(&cnt).map(|(s, &k)| if k == idx.len() { s / k as f64 } else { f64::NAN }).collect();
        let (g0, g1) = range_within(&grid, 35.0);
        let peak = extreme(&grid, &mm, g0, g1, true);
        Some(DeformationGroup {
            n: idx.len(),
            slip: ks / n,
            fx_n: fs / n,
            mm,
            peak_deg: peak.angle_deg,
            peak_mm: peak.value,
            peak_from_detected_deg: pk / n,
            centre_offset_deg: if offsets.is_some() { off / n } else { f64::NAN },
        })
    };
    let driving = group(&|k| k >= 0.875 * hi)?;
    let braking = group(&|k| k <= 0.875 * lo)?;
    Some(DeformationComparison {
        run: first.run.clone(),
        from_free_rolling_centre: offsets.is_some(),
        angle_deg: grid,
        driving,
        braking,
    })
}

/// The az features of a window alone (for a samples file without the feature columns):
/// `z_min` the minimum of the 20 values, `z_lp` / `z_tp` the maxima of the first / last 10
/// (leading / trailing half), each refined by the parabola vertex when interior to its half;
/// `z_diff = z_lp - z_tp`; `patch_deg` NaN (the window does not show B and D). Coarser than the
/// pipeline's features, which use every filtered sample in the window.
pub fn window_features(az: &[f64; N_ANGLES]) -> Features {
    let half = N_ANGLES / 2;
    let x: Vec<f64> = (0..N_ANGLES).map(|i| i as f64).collect();
    let z_min = extreme(&x, az, 0, N_ANGLES, false).value;
    let z_lp = extreme(&x, az, 0, half, true).value;
    let z_tp = extreme(&x, az, half, N_ANGLES, true).value;
    Features { z_min, z_lp, z_tp, z_diff: z_lp - z_tp, patch_deg: f64::NAN, patch_s: f64::NAN }
}

/// A run's name, data set, speed, load and slip range.
type RunSummary<'a> = (&'a str, Option<u8>, f64, f64, f64, f64);

/// The run (name) of `set` closest to the condition: data set first, then speed, then load,
/// ties broken by the widest slip range; `None` for an empty set.
pub fn pick_run(set: &SampleSet, dataset: Option<u8>, vx_kmh: f64, fz_n: f64) -> Option<String> {
    let mut runs: Vec<RunSummary<'_>> = Vec::new();
    for s in &set.rows {
        let k = s.slip.unwrap_or(f64::NAN);
        match runs.iter_mut().find(|r| r.0 == s.run) {
            Some(r) => {
                r.4 = r.4.min(k);
                r.5 = r.5.max(k);
            }
            None => runs.push((&s.run, s.dataset, s.vx_kmh, s.fz_n, k, k)),
        }
    }
    let score = |r: &RunSummary<'_>| {
        let ds: f64 = if dataset.is_some() && r.1 == dataset { 0.0 } else { 1.0 };
        let dv = (r.2 - vx_kmh).abs();
        let df = (r.3 - fz_n).abs();
        let range = r.5 - r.4;
        (
            ds,
            if dv.is_finite() { dv } else { f64::MAX },
            if df.is_finite() { df } else { f64::MAX },
            if range.is_finite() { -range } else { 0.0 },
        )
    };
    runs.iter()
        .min_by(|a, b| {
            let (x, y) = (score(a), score(b));
            x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.total_cmp(&y.2)).then(x.3.total_cmp(&y.3))
        })
        .map(|r| r.0.to_string())
}

/// Fig. 6's revolution: `(run, revolution)` of smallest `|slip|` in the run [`pick_run`] gives
/// for 60 km/h, 4020 N, trying Data Set 2, then 1, then any.
pub fn pick_free_rolling(set: &SampleSet) -> Option<(String, usize)> {
    let exact = |d: u8| {
        set.rows.iter().any(|s| s.dataset == Some(d) && same(s.vx_kmh, 60.0) && same(s.fz_n, 4020.0)).then_some(d)
    };
    let ds = exact(2).or_else(|| exact(1));
    let run = pick_run(set, ds, 60.0, 4020.0)?;
    set.rows
        .iter()
        .filter(|s| s.run == run)
        .filter_map(|s| s.slip.map(|k| (k.abs(), s.revolution)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, r)| (run, r))
}

/// Revolutions for Fig. 10: per distinct slip level of a step programme (levels rounded to
/// 0.5 %), the revolution closest to the middle of its hold; at most `max` levels.
pub fn pick_levels(set: &SampleSet, run: &str, max: usize) -> Vec<usize> {
    let rows: Vec<&Sample> = set.rows.iter().filter(|s| s.run == run && s.slip.is_some()).collect();
    let mut levels: Vec<(i64, Vec<usize>)> = Vec::new();
    for s in &rows {
        let key = (s.slip.unwrap_or(0.0) * 200.0).round() as i64;
        match levels.iter_mut().find(|l| l.0 == key) {
            Some(l) => l.1.push(s.revolution),
            None => levels.push((key, vec![s.revolution])),
        }
    }
    // Keep the most populated levels (held steps), then order by slip.
    levels.sort_by_key(|l| std::cmp::Reverse(l.1.len()));
    levels.truncate(max);
    levels.sort_by_key(|l| l.0);
    levels.into_iter().filter_map(|(_, revs)| revs.get(revs.len() / 2).copied()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_ranges_just_inside_and_outside() {
        let ok = |f: &dyn Fn(&mut CurveConfig)| {
            let mut c = CurveConfig::default();
            f(&mut c);
            c.validate().is_ok()
        };
        assert!(ok(&|_| {}));
        assert!(ok(&|c| c.half_span_deg = 35.0) && ok(&|c| c.half_span_deg = 180.0));
        assert!(!ok(&|c| c.half_span_deg = 34.99) && !ok(&|c| c.half_span_deg = 180.01));
        assert!(ok(&|c| c.step_deg = 0.01) && ok(&|c| c.step_deg = 5.0));
        assert!(!ok(&|c| c.step_deg = 0.0099) && !ok(&|c| c.step_deg = 5.01));
        assert!(ok(&|c| c.deformation_half_deg = 150.0) && !ok(&|c| c.deformation_half_deg = 150.1));
        // W >= 30 and W_in <= W - 10: W = 30 needs W_in <= 20.
        assert!(ok(&|c| {
            c.deformation_half_deg = 30.0;
            c.reference_inner_deg = 20.0
        }));
        assert!(!ok(&|c| c.deformation_half_deg = 29.9));
        assert!(ok(&|c| c.reference_inner_deg = 15.0) && !ok(&|c| c.reference_inner_deg = 14.9));
        assert!(ok(&|c| c.reference_inner_deg = 60.0) && !ok(&|c| c.reference_inner_deg = 60.1));
        let g = CurveConfig::default().grid();
        assert_eq!((g.len(), g[0], g[g.len() - 1]), (1441, -180.0, 180.0));
    }

    #[test]
    fn line_fit_recovers_a_line_exactly() {
        let x = [0.0, 1.0, 2.0, 5.0];
        let y: Vec<f64> = x.iter().map(|v| 3.0 - 0.5 * v).collect();
        let f = line_fit(&x, &y).unwrap();
        assert!((f.slope + 0.5).abs() < 1e-14 && (f.intercept - 3.0).abs() < 1e-14 && f.rms < 1e-14);
        assert_eq!(f.r2, 1.0);
        assert!(line_fit(&[1.0, 1.0], &[0.0, 2.0]).is_none());
        assert!(line_fit(&[1.0], &[0.0]).is_none());
    }

    // A liner point pushed in by D(phi) = A exp(-(phi/s)^2) while the wheel turns at Omega reads
    // az = (r_l - D) Omega^2 + d2D/dt2 (+ g cos phi): `full` adds the -D Omega^2 term and
    // gravity, which the method neglects or removes only to second order.
    fn synthetic(full: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (omega, fs, amp, sig) = (50.0f64, 10_000.0, 0.0105, 10.0f64.to_radians());
        let rate = omega.to_degrees();
        let n = (2.0 * 70.0 / rate * fs) as usize;
        let t: Vec<f64> = (0..=n).map(|i| i as f64 / fs).collect();
        let t_c = t[n / 2];
        let rel: Vec<f64> = t.iter().map(|v| rate * (v - t_c)).collect();
        let d = |p: f64| amp * (-(p / sig).powi(2)).exp();
        let d2 = |p: f64| amp * (-(p / sig).powi(2)).exp() * (4.0 * p * p / sig.powi(4) - 2.0 / sig.powi(2));
        let az: Vec<f64> = rel
            .iter()
            .map(|r| {
                let p = r.to_radians();
                let extra = if full { G * p.cos() - d(p) * omega * omega } else { 0.0 };
                (omega * omega * 0.32 + extra + d2(p) * omega * omega) / G
            })
            .collect();
        let truth = rel.iter().map(|r| d(r.to_radians())).collect();
        let _ = t_c;
        (t, az, truth)
    }

    #[test]
    fn double_integration_recovers_the_deformation() {
        let omega_deg = 50.0f64.to_degrees();
        for (full, tol) in [(false, 1e-5), (true, 6e-4)] {
            let (t, az, truth) = synthetic(full);
            let t_c = t[t.len() / 2];
            let rel: Vec<f64> = t.iter().map(|v| omega_deg * (v - t_c)).collect();
            let got = deformation(&rel, &az, &t, t_c, 40.0).unwrap();
            let worst = got.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            // Exact model: the error is the trapezoid rule's O(dt^2), which grows as the dip
            // narrows (measured 2.0e-6 m at s = 12 deg, 2.9e-6 m at 10 deg): below 0.1 % of A. Full model: neglecting D Omega^2 errs by about A s^2 (s the
            // dip's width in rad: 0.32 mm here, 3 %), and the parabola leaves the quartic part
            // of gravity's g cos(phi) / Omega^2 (~0.1 mm at 60 km/h).
            println!("full {full}: worst {worst} m");
            assert!(worst < tol, "full {full}: worst {worst} m");
            let peak = extreme(&rel, &got, 0, rel.len(), true);
            assert!(peak.angle_deg.abs() < 0.05, "{peak:?}");
        }
    }

    #[test]
    fn window_features_of_a_symmetric_dip() {
        let az: [f64; N_ANGLES] = std::array::from_fn(|i| {
            let a = -33.25 + 3.5 * i as f64;
            80.0 - 80.0 * (-(a / 8.0f64).powi(2)).exp() + 40.0 * (-((a.abs() - 18.0) / 6.0f64).powi(2)).exp()
        });
        let f = window_features(&az);
        assert!(f.z_diff.abs() < 1e-9, "{f:?}");
        assert!(f.z_min < 5.0 && f.z_lp > 100.0 && f.patch_deg.is_nan(), "{f:?}");
    }
}
