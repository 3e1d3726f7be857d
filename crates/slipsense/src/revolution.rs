//! Recording -> samples: the paper's pre-processing (section IV.A, "Extracting the contact
//! patch"), made exact by METHOD.md §3.
//!
//! For one [`Recording`], [`preprocess`] does:
//!
//! 1. **Time base.** The sample interval is the median `dt` (of at most 131 072 evenly spread
//!    steps, exact for a uniform clock); a step `dt > gap_factor * median`
//!    is a gap, and a non-finite acceleration (or encoder) sample breaks the data too. The
//!    recording is cut into contiguous segments there; nothing assumes 10 kHz.
//! 2. **Low-pass.** Butterworth of `filter_order`, `cutoff_hz` at `fs = 1/median dt`, zero phase
//!    with scipy `sosfiltfilt` semantics ([`crate::dsp`]), on each axis of each segment.
//! 3. **Patch passages** (passage.rs), alike on a DC-coupled (MEMS) and an AC-coupled (IEPE)
//!    chain. The patch is where az dips about `Omega^2 r` below its local mean on both chains
//!    (to about 0 on DC, to about `-(1 - d) Omega^2 r` on AC). With `dz` the filtered az less its
//!    trailing moving mean over 0.2 s, and `S` minus the 1 % quantile of `dz` (of at most
//!    131 072 evenly strided samples; no passage unless `S` exceeds 4 median absolute
//!    deviations of `dz`), a passage is a stretch that enters below `-0.25 S` and ends above
//!    `-0.15 S` (hysteresis); the sample of its az minimum is the coarse centre `c` (the
//!    minimum, unlike the passage's midpoint, does not move with the thresholds, so a
//!    revolution's result does not depend on samples far from it; on DC it is the az minimum
//!    that the earlier rule, below a quarter of az's median, found).
//!    Passages closer than half a revolution to a deeper one are dropped as spurious.
//! 4. **Revolutions.** One per passage. With an encoder the angle is unwrapped (wrapped 0..360 or
//!    already unwrapped input both work; a decreasing encoder is handled by rolling direction),
//!    so the patch may sit anywhere relative to the encoder zero. Consecutive passages that lie
//!    `n > 1` revolutions apart (by encoder angle, or by time over the local period without
//!    one) mean `n - 1` revolutions were lost: as `no_patch` inside a segment, as `nan` across
//!    non-finite samples. Across a time gap only those whose spans hold an edge of the gap (at
//!    most one per edge, the one next to the passage on that side) count as `gap`; those wholly
//!    inside are not counted, since a gap may last any time: the gaps are reported by count and
//!    length ([`Gaps`]). The revolution index counts all of them, so it follows encoder turns.
//!    Except across a time gap, `n` is at most the samples between the passages, so a hostile
//!    clock or encoder cannot make the skips grow beyond the input.
//!    Without an encoder a revolution's local period is the mean of its single-revolution
//!    spacings to its neighbours; one without such a neighbour (alone between two breaks) takes
//!    the last single-revolution spacing before it (the median spacing before the first), which
//!    follows a speed change as the online path can.
//! 5. **Contact patch** (points B and D). Over the revolution's span, one revolution centred on
//!    `c` (±180 deg of encoder angle, or ±half the local period; where the recording's first or
//!    last sample cuts that, the first or last full revolution of the recording instead, which
//!    still gives a one-revolution mean), the filtered `az` is de-meaned
//!    and integrated (trapezoid) to `v_z(t) = ∫ (az - mean az) dt`. B is the maximum of `v_z` in
//!    the quarter revolution before `c`, D the minimum in the quarter after; both must be interior
//!    extremes with `v_z(B) > v_z(D)` (a quarter cut by the recording's end whose extreme sits on
//!    that end makes the revolution `edge`). Their times are refined by the vertex of the parabola
//!    through the three samples around each; the centre time is `t_c = (t_B + t_D)/2`.
//! 6. **Angle.** With an encoder: the least-squares parabola
//!    `theta(t) = theta_c + w (t - t_c) + c (t - t_c)^2` of the unwrapped angle over the span, so
//!    that the encoder's quantisation does not jitter the window and a changing speed does not
//!    bias the centre.
//!    Without: the angle is linear in time between successive patch centres,
//!    `theta(t) = 360 n (t - t_c)/(t_c,next - t_c)` after the centre and likewise before it
//!    (one side's rate for both when the other neighbour is missing).
//!    `omega_rad_s = w * pi/180` (the rate at the centre). The patch width `theta(t_D) - theta(t_B)` must lie in
//!    `patch_min_deg..=patch_max_deg`.
//! 7. **Window.** The 20 angles `phi_i = -h + (i + 1/2) 2h/20` (`h = window_half_deg`; the
//!    default 35 deg gives `-33.25, -29.75, ..., 33.25`, [`crate::samples::window_angles`]): each axis's
//!    filtered value at angle `theta_c + phi_i`, by linear interpolation on angle between the two
//!    bracketing samples. Negative angles are the leading side (before the centre in time).
//! 8. **Labels.** `slip` and `fx_n` are the reference channels linearly interpolated at `t_c`
//!    (none outside a channel's time range); `vx_kmh` and `fz_n` are the run's nominal values
//!    from [`RunMeta`], else the median of the rig channel, else NaN.
//! 9. **Features** ([`Features`], section III of the paper) from the filtered `az` samples in the
//!    ±h window: `z_min` (minimum), `z_lp` / `z_tp` (maximum on the leading / trailing half),
//!    `z_diff = z_lp - z_tp`, `patch_deg = D - B`; extremes refined by the parabola vertex.
//!
//! A revolution is skipped and counted ([`Skipped`]) when its patch cannot be used: no two
//! extremes (`no_patch`), width outside range (`width`), its span touches a gap (`gap`) or a
//! non-finite sample (`nan`), or it holds clipped raw values (`saturation`: a run of at least
//! `clip_run` identical samples at a channel's extreme value, or `|a| >= saturation_g`).
//! Revolutions at the recording's start and end whose ±h window, or whose B or D, leaves the data
//! (including a passage cut by the first or last sample) are counted as `edge`, neither samples
//! nor skips (METHOD.md §3.6). A span cut by a gap or a non-finite sample is not shifted: that
//! revolution is skipped (`gap`, `nan`), so a dropout loses exactly the revolutions whose centred
//! one-revolution span touches it.
//!
//! Cost: O(n) with a few passes over the samples; no allocation per revolution.

use std::fmt;

pub use crate::config::PreprocessConfig;
use crate::config::{CheckedConfig, ConfigError};
use crate::dsp::{self, DspError};
use crate::recording::{Recording, Series};
/// The scalar features, now owned by [`crate::samples`] with the [`Sample`] they belong to.
pub use crate::samples::Features;
use crate::samples::{window_angles, Sample, N_ANGLES};

mod passage;
pub(crate) use passage::{window_samples, Detrend, Hysteresis};
pub use passage::{Scale, BASELINE_S};

/// At most this many samples enter the median time step and the passage scale (evenly strided).
const LEVEL_SAMPLES: usize = 1 << 17;
/// Angle comparisons of the span (180 and 360 deg of unwrapped encoder angle) allow this much,
/// deg: a quantised encoder steps exactly 180 deg apart in many sample pairs, and whether their
/// rounded difference lands just below or above 180 would otherwise depend on the unwrapped
/// angle's magnitude (the turns counted since the segment began).
const ANGLE_EPS_DEG: f64 = 1e-9;

/// The run's identity and nominal condition (INTERFACES.md "Manifest").
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMeta {
    /// The run name, copied to every sample (the recording's name if empty).
    pub run: String,
    /// The paper's data set (1, 2, 3), if known.
    pub dataset: Option<u8>,
    /// Nominal belt speed, km/h; `None`: the median of the rig's `vx_kmh` channel.
    pub vx_kmh: Option<f64>,
    /// Nominal load, N; `None`: the median of the rig's `fz_n` channel.
    pub fz_n: Option<f64>,
    /// The belt's friction level as the rig reports it; `None`: not reported (a recording has
    /// no channel for it).
    pub mu: Option<f64>,
}

/// Where one revolution's contact patch was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// The revolution index (same as the sample's).
    pub revolution: usize,
    /// Time of the patch centre, s.
    pub t_s: f64,
    /// Angle of the centre in the encoder's frame, deg, with the input's wrapping (0..360 when the
    /// input was wrapped). Without an encoder the angle is measured from the centre: 0.
    pub centre_deg: f64,
    /// Angle of B (patch entry), deg, in the frame of `centre_deg` and not wrapped apart from it:
    /// `centre_deg` minus the rolled angle from B to the centre (for a decreasing encoder, plus).
    pub b_deg: f64,
    /// Angle of D (patch exit), deg, as `b_deg`.
    pub d_deg: f64,
    /// Scalar features of the window.
    pub features: Features,
}

/// Revolutions skipped, by reason (METHOD.md §3.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Skipped {
    /// `v_z` did not show two interior extremes B > D around the passage, or a whole revolution
    /// passed without a patch passage.
    pub no_patch: usize,
    /// The patch width D - B was outside the configured range.
    pub width: usize,
    /// The revolution touches a time gap.
    pub gap: usize,
    /// The revolution holds clipped samples.
    pub saturation: usize,
    /// The revolution touches a non-finite sample.
    pub nan: usize,
}

impl Skipped {
    /// All skipped revolutions.
    pub fn total(&self) -> usize {
        self.no_patch + self.width + self.gap + self.saturation + self.nan
    }

    /// Add another count to this one.
    pub fn add(&mut self, o: &Skipped) {
        self.no_patch += o.no_patch;
        self.width += o.width;
        self.gap += o.gap;
        self.saturation += o.saturation;
        self.nan += o.nan;
    }

    fn count(&mut self, r: Reason) {
        match r {
            Reason::NoPatch => self.no_patch += 1,
            Reason::Width => self.width += 1,
            Reason::Gap => self.gap += 1,
            Reason::Saturation => self.saturation += 1,
            Reason::Nan => self.nan += 1,
        }
    }
}

impl fmt::Display for Skipped {
    /// The non-zero reasons, e.g. `2 no patch, 1 gap`; `none` when nothing was skipped.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts = [
            (self.no_patch, "no patch"),
            (self.width, "width"),
            (self.gap, "gap"),
            (self.saturation, "saturation"),
            (self.nan, "nan"),
        ];
        let mut first = true;
        for (n, name) in parts {
            if n > 0 {
                if !first {
                    f.write_str(", ")?;
                }
                write!(f, "{n} {name}")?;
                first = false;
            }
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}

/// Time gaps in a recording: steps longer than `gap_factor` median steps (step 1 of the module
/// docs). They are reported by count and length, never as revolutions: a gap may last any time,
/// and the revolutions inside one were never recorded.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gaps {
    /// Number of gaps.
    pub count: usize,
    /// Their total length, s (the time steps across them).
    pub seconds: f64,
}

impl Gaps {
    /// The gaps of time base `t`: the steps longer than `gap_dt`.
    fn of(t: &[f64], gap_dt: f64) -> Gaps {
        let mut g = Gaps::default();
        for w in t.windows(2) {
            g.step(w[1] - w[0], gap_dt);
        }
        g
    }

    /// Count one time step `d`, a gap when longer than `gap_dt`.
    pub(crate) fn step(&mut self, d: f64, gap_dt: f64) {
        if d > gap_dt {
            self.count += 1;
            self.seconds += d;
        }
    }

    /// Add another recording's gaps to these.
    pub fn add(&mut self, o: &Gaps) {
        self.count += o.count;
        self.seconds += o.seconds;
    }
}

impl fmt::Display for Gaps {
    /// `1 gap (0.05 s)`, `3 gaps (1.2e9 s)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.count == 1 { "" } else { "s" };
        write!(f, "{} gap{s} ({} s)", self.count, crate::util::Num(self.seconds))
    }
}

/// What [`preprocess`] extracts from one recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Extraction {
    /// One sample per usable revolution, in time order.
    pub samples: Vec<Sample>,
    /// The patch of each sample, same order.
    pub patches: Vec<Patch>,
    /// Revolutions skipped, by reason.
    pub skipped: Skipped,
    /// Incomplete revolutions at the recording's start and end (neither samples nor skips).
    pub edge: usize,
    /// The recording's time gaps; the revolutions inside them are neither samples nor skips.
    pub gaps: Gaps,
    /// Raw samples in the recording.
    pub n_raw: usize,
}

/// Errors of pre-processing; each names the run.
#[derive(Debug, thiserror::Error)]
pub enum PreprocessError {
    /// A setting is outside its documented range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The recording holds no samples.
    #[error("{run}: empty recording (no samples)")]
    Empty {
        /// The run.
        run: String,
    },
    /// A channel's length differs from the time base's.
    #[error("{run}: channel {channel} has {len} samples, expected {expected}")]
    LengthMismatch {
        /// The run.
        run: String,
        /// The channel.
        channel: &'static str,
        /// Its length.
        len: usize,
        /// The time base's length.
        expected: usize,
    },
    /// A time stamp is NaN or infinite.
    #[error("{run}: non-finite time {value} at sample {index}")]
    NonFiniteTime {
        /// The run.
        run: String,
        /// The sample index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Time does not strictly increase.
    #[error("{run}: time not increasing at sample {index} ({prev} s then {next} s)")]
    TimeNotIncreasing {
        /// The run.
        run: String,
        /// The sample index of `next`.
        index: usize,
        /// The earlier time.
        prev: f64,
        /// The later, not larger, time.
        next: f64,
    },
    /// The low-pass filter could not be designed for this recording (e.g. the cut-off is not below
    /// half its sample rate).
    #[error("{run}: low-pass filter: {source}")]
    Filter {
        /// The run.
        run: String,
        /// The filter error.
        source: DspError,
    },
    /// The encoder angle never changes.
    #[error("{run}: the encoder angle does not change over the recording")]
    EncoderStill {
        /// The run.
        run: String,
    },
    /// No contact-patch passage was found at all.
    #[error(
        "{run}: no contact-patch passage found in {duration_s} s ({n_samples} samples): the recording is too short \
         for one revolution, or az never dips below its moving mean by more than {ratio} times its spread \
         (deepest dips {dip_g} g, spread {spread_g} g)",
        ratio = passage::SPREAD_RATIO
    )]
    NoPassage {
        /// The run.
        run: String,
        /// Samples in the recording.
        n_samples: usize,
        /// Its duration, s.
        duration_s: f64,
        /// The passage scale `S` ([`Scale::dip_g`]), g.
        dip_g: f64,
        /// The spread of az about its moving mean ([`Scale::spread_g`]), g.
        spread_g: f64,
    },
    /// Passages were found, but no complete revolution.
    #[error(
        "{run}: too short for one complete revolution ({duration_s} s, {n_edge} incomplete revolutions at the ends)"
    )]
    TooShort {
        /// The run.
        run: String,
        /// Its duration, s.
        duration_s: f64,
        /// The incomplete revolutions found.
        n_edge: usize,
    },
}

/// Why one revolution was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reason {
    NoPatch,
    Width,
    Gap,
    Saturation,
    Nan,
}

/// What lies beyond a segment's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Bound {
    /// The recording's first or last sample.
    End,
    /// A time gap.
    Gap,
    /// Non-finite samples.
    Nan,
}

impl Bound {
    /// The outcome for a revolution whose span crosses this boundary.
    fn outcome(self) -> Outcome {
        match self {
            Bound::End => Outcome::Edge,
            Bound::Gap => Outcome::Skip(Reason::Gap),
            Bound::Nan => Outcome::Skip(Reason::Nan),
        }
    }
}

/// A contiguous stretch of finite samples without gaps: `[a, b)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    pub(crate) a: usize,
    pub(crate) b: usize,
    pub(crate) left: Bound,
    pub(crate) right: Bound,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Outcome {
    Pending,
    Edge,
    Skip(Reason),
    /// Pass 1 found B and D.
    Refined,
}

/// A patch passage and what became of it.
#[derive(Debug, Clone, Copy)]
struct Cand {
    seg: usize,
    /// Coarse centre index: the sample of the passage's minimum.
    c: usize,
    /// Minimum filtered az in the passage.
    depth: f64,
    /// Revolution index.
    rev: usize,
    /// Revolutions since the previous candidate of the same segment (0 for the first).
    step: usize,
    /// Local period, s.
    period_s: f64,
    /// The span: `[lo, hi]` inclusive sample indices.
    lo: usize,
    hi: usize,
    t_b: f64,
    t_d: f64,
    t_c: f64,
    outcome: Outcome,
}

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

/// Pre-process one recording into samples (see the module docs for every step).
///
/// Errors: an invalid `cfg`, an empty recording, channels of the wrong length, non-finite or
/// non-increasing time, a cut-off not below half the sample rate, a still encoder, no patch
/// passage at all, or no complete revolution.
pub fn preprocess(rec: &Recording, meta: &RunMeta, cfg: &PreprocessConfig) -> Result<Extraction, PreprocessError> {
    let cfg = cfg.check()?;
    let run = if meta.run.is_empty() { rec.name.clone() } else { meta.run.clone() };
    let t = &rec.t_s;
    let n = t.len();
    if n == 0 {
        return Err(PreprocessError::Empty { run });
    }
    let (ax, ay, az) = (rec.ax_g.as_deref(), rec.ay_g.as_deref(), &rec.az_g[..]);
    let mut channels: Vec<(&'static str, &[f64])> = Vec::with_capacity(4);
    channels.extend(ax.map(|v| ("ax_g", v)));
    channels.extend(ay.map(|v| ("ay_g", v)));
    channels.push(("az_g", az));
    if let Some(a) = &rec.angle_deg {
        channels.push(("angle_deg", a));
    }
    for (channel, v) in &channels {
        if v.len() != n {
            return Err(PreprocessError::LengthMismatch { run, channel, len: v.len(), expected: n });
        }
    }
    // Branch-free passes find whether anything is wrong; only then the loops that say what.
    if any_non_finite(t) || max_step(t, |p, q| p - q) >= 0.0 {
        for (i, &v) in t.iter().enumerate() {
            if !v.is_finite() {
                return Err(PreprocessError::NonFiniteTime { run, index: i, value: v });
            }
        }
        for (i, w) in t.windows(2).enumerate() {
            if let [p, q] = *w {
                if q <= p {
                    return Err(PreprocessError::TimeNotIncreasing { run, index: i + 1, prev: p, next: q });
                }
            }
        }
    }
    let duration_s = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let no_passage = |s: Scale| PreprocessError::NoPassage {
        run: run.clone(),
        n_samples: n,
        duration_s,
        dip_g: s.dip_g,
        spread_g: s.spread_g,
    };
    if n < 3 {
        return Err(no_passage(Scale { dip_g: f64::NAN, spread_g: f64::NAN }));
    }
    let dt = median_step(t);
    let fs = 1.0 / dt;
    let sos = dsp::butter_lowpass_sos(cfg.filter_order, cfg.cutoff_hz, fs)
        .map_err(|source| PreprocessError::Filter { run: run.clone(), source })?;
    let min_len = dsp::padlen(&sos) + 1;

    // 1. Segments. An absent axis is scanned as az once more, so that validity and clipping
    // are az's (and the other axis's) alone.
    let angle = rec.angle_deg.as_deref();
    let gap_dt = dt * cfg.gap_factor;
    let gaps = if max_step(t, |p, q| q - p) <= gap_dt { Gaps::default() } else { Gaps::of(t, gap_dt) };
    let scan = scan(t, [ax.unwrap_or(az), ay.unwrap_or(az), az], angle, gap_dt, gaps.count > 0, &cfg);
    let segments = segments(&scan.raw, &scan.break_has_nan, min_len);

    // 2. Filter.
    // Samples outside the segments are never read: they are filled (0, or NaN for an absent
    // axis, so that its window values are NaN: empty cells in the samples), and each segment's
    // output is written once, appended, with no zero-filling pass over the whole recording.
    let absent = |v: Option<&[f64]>| if v.is_some() { 0.0 } else { f64::NAN };
    let (fill_x, fill_y) = (absent(ax), absent(ay));
    let mut fx = Vec::with_capacity(n);
    let mut fy = Vec::with_capacity(n);
    let mut fz = Vec::with_capacity(n);
    let filter_err = |source| PreprocessError::Filter { run: run.clone(), source };
    for s in &segments {
        let r = s.a..s.b;
        fx.resize(s.a, fill_x);
        fy.resize(s.a, fill_y);
        fz.resize(s.a, 0.0);
        match (ax, ay) {
            (Some(ax), Some(ay)) => {
                dsp::sosfiltfilt_append3(&sos, [&ax[r.clone()], &ay[r.clone()], &az[r]], [&mut fx, &mut fy, &mut fz])
                    .map_err(filter_err)?
            }
            _ => {
                // Each channel alone gives the same values as in three (dsp::sosfiltfilt_into3).
                for (x, f, fill) in [(ax, &mut fx, fill_x), (ay, &mut fy, fill_y), (Some(az), &mut fz, 0.0)] {
                    f.resize(s.b, fill);
                    if let Some(x) = x {
                        dsp::sosfiltfilt_into(&sos, &x[r.clone()], &mut f[r.clone()]).map_err(filter_err)?;
                    }
                }
            }
        }
    }
    fx.resize(n, fill_x);
    fy.resize(n, fill_y);
    fz.resize(n, 0.0);

    // Encoder: rolled, unwrapped angle per segment.
    let enc = match angle {
        Some(a) => {
            Some(unwrap_encoder(a, t, &segments).ok_or_else(|| PreprocessError::EncoderStill { run: run.clone() })?)
        }
        None => None,
    };

    // 3. Passages: dips below az's moving mean (passage.rs).
    let mut dz = vec![f64::NAN; n];
    let mut detrend = Detrend::new(window_samples(dt));
    for s in &segments {
        let mut at = s.a;
        let mut put = |d: f64| {
            dz[at] = d;
            at += 1;
        };
        for &v in &fz[s.a..s.b] {
            detrend.push(v, &mut put);
        }
        detrend.flush(&mut put);
    }
    let scale = {
        let total: usize = segments.iter().map(|s| s.b - s.a).sum();
        let stride = total.div_ceil(LEVEL_SAMPLES).max(1);
        let mut v: Vec<f64> = segments.iter().flat_map(|s| dz[s.a..s.b].iter().step_by(stride).copied()).collect();
        Scale::of(&mut v)
    };
    if !scale.has_dips() {
        return Err(no_passage(scale));
    }
    let mut edge = 0usize;
    let mut cands: Vec<Cand> = Vec::new();
    for (si, s) in segments.iter().enumerate() {
        find_passages(&fz[s.a..s.b], &dz[s.a..s.b], &scale, |r0, r1, depth, at| {
            let cut_left = r0 == 0;
            let cut_right = r1 == s.b - s.a;
            if (cut_left && s.left == Bound::End) || (cut_right && s.right == Bound::End) {
                edge += 1;
            } else if !(cut_left || cut_right) {
                cands.push(Cand {
                    seg: si,
                    c: s.a + at,
                    depth,
                    rev: 0,
                    step: 0,
                    period_s: f64::NAN,
                    lo: 0,
                    hi: 0,
                    t_b: f64::NAN,
                    t_d: f64::NAN,
                    t_c: f64::NAN,
                    outcome: Outcome::Pending,
                });
            }
            // A passage cut by an inner break belongs to the revolutions lost to that break.
        });
    }
    if cands.is_empty() {
        if edge > 0 {
            return Err(PreprocessError::TooShort { run, duration_s, n_edge: edge });
        }
        return Err(no_passage(scale));
    }

    // 4. Revolution spacing and indices.
    let mut skipped = Skipped::default();
    let period_ref_s = match &enc {
        Some(e) => 360.0 / e.mean_rate,
        None => {
            let sp: Vec<f64> =
                cands.windows(2).filter(|w| w[0].seg == w[1].seg).map(|w| t[w[1].c] - t[w[0].c]).collect();
            if sp.is_empty() {
                return Err(PreprocessError::TooShort { run, duration_s, n_edge: edge + cands.len() });
            }
            median(sp)
        }
    };
    drop_spurious(&mut cands, t, enc.as_ref(), period_ref_s);
    assign_revolutions(&mut cands, t, enc.as_ref(), period_ref_s, &segments, &mut skipped);

    // 5. Refine each passage: span, saturation, v_z extremes B and D.
    let clips = scan.clips;
    let cal = Calibration { dt, sos, scale, period_ref_s, encoder_dir: enc.as_ref().map(|e| e.dir) };
    let pre = Preprocessor::new(cfg.clone(), cal);
    let ch = Channels { t, fx: &fx, fy: &fy, fz: &fz, theta: enc.as_ref().map(|e| &e.theta[..]) };
    let mut vz: Vec<f64> = Vec::new();
    for cand in cands.iter_mut() {
        let s = segments[cand.seg];
        match pre.refine(&ch, cand.c, s, cand.period_s, |lo, hi| overlaps(&clips, lo, hi), &mut vz) {
            Ok(r) => {
                (cand.lo, cand.hi, cand.t_b, cand.t_d, cand.t_c) = (r.lo, r.hi, r.t_b, r.t_d, r.t_c);
                cand.outcome = Outcome::Refined;
            }
            Err(o) => cand.outcome = o,
        }
    }

    // 6-9. Angle, width, window, labels.
    let labels = Labels {
        run: &run,
        dataset: meta.dataset,
        vx_kmh: meta.vx_kmh.or_else(|| rec.reference.vx_kmh.as_ref().and_then(series_median)).unwrap_or(f64::NAN),
        fz_n: meta.fz_n.or_else(|| rec.reference.fz_n.as_ref().and_then(series_median)).unwrap_or(f64::NAN),
        mu: meta.mu,
        slip: rec.reference.slip.as_ref(),
        fx_n: rec.reference.fx_n.as_ref(),
    };
    let frame = enc.as_ref().map(|e| EncoderFrame { dir: e.dir, wrapped: e.wrapped });
    let mut samples = Vec::new();
    let mut patches = Vec::new();
    for k in 0..cands.len() {
        let cand = cands[k];
        match cand.outcome {
            Outcome::Edge => {
                edge += 1;
                continue;
            }
            Outcome::Skip(r) => {
                skipped.count(r);
                continue;
            }
            Outcome::Pending => {
                skipped.count(Reason::NoPatch);
                continue;
            }
            Outcome::Refined => {}
        }
        let rates = match &enc {
            Some(_) => (None, None),
            None => {
                let rate = |a: &Cand, b: &Cand, steps: usize| -> Option<f64> {
                    (a.seg == b.seg && a.outcome == Outcome::Refined && b.outcome == Outcome::Refined)
                        .then(|| side_rate(a.t_c, b.t_c, steps))
                        .flatten()
                };
                let before = k.checked_sub(1).and_then(|j| rate(&cands[j], &cand, cand.step));
                let after = cands.get(k + 1).and_then(|next| rate(&cand, next, next.step));
                (before, after)
            }
        };
        let refined = Refined { lo: cand.lo, hi: cand.hi, t_b: cand.t_b, t_d: cand.t_d, t_c: cand.t_c };
        let rv = RevolutionAt { c: cand.c, seg: segments[cand.seg], rev: cand.rev, period_s: cand.period_s, rates };
        match pre.revolution(&ch, &refined, &rv, &labels, frame) {
            Ok((sample, patch)) => {
                samples.push(sample);
                patches.push(patch);
            }
            Err(Outcome::Edge) => edge += 1,
            Err(Outcome::Skip(r)) => skipped.count(r),
            Err(_) => skipped.count(Reason::NoPatch),
        }
    }
    if samples.is_empty() && skipped.total() == 0 {
        return Err(PreprocessError::TooShort { run, duration_s, n_edge: edge });
    }
    Ok(Extraction { samples, patches, skipped, edge, gaps, n_raw: n })
}

/// The recording-wide quantities the per-revolution steps read (METHOD.md §3.1-3.4). Batch
/// [`preprocess`] takes them from the whole recording; the online path keeps running values.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Sample interval, s (batch: the median step).
    pub dt: f64,
    /// The low-pass filter's second-order sections, designed at `1/dt`.
    pub sos: Vec<[f64; 6]>,
    /// The passage scale: how deep az dips below its moving mean ([`Scale`]).
    pub scale: Scale,
    /// The reference revolution period, s: 360 deg over the encoder's mean rate, else the median
    /// spacing of successive patch passages.
    pub period_ref_s: f64,
    /// The encoder's direction, +1 (increasing) or -1; `None` without an encoder.
    pub encoder_dir: Option<f64>,
}

/// The per-revolution steps of pre-processing (METHOD.md §3.5-3.9), built once from the settings
/// and the recording's [`Calibration`]: span and B/D ([`Preprocessor::refine`]), then angle model,
/// width check, window and label ([`Preprocessor::revolution`]). The batch path ([`preprocess`])
/// and the online path ([`crate::online`]) both call them, on the whole recording or on a buffer.
#[derive(Debug, Clone)]
pub struct Preprocessor {
    cfg: CheckedConfig,
    cal: Calibration,
    angles: [f64; N_ANGLES],
}

/// The filtered channels and time of a stretch of samples (the whole recording in batch, the
/// buffer online); the steps' indices are into these slices. `theta` is the rolled, unwrapped
/// encoder angle, if any.
pub(crate) struct Channels<'a> {
    pub t: &'a [f64],
    pub fx: &'a [f64],
    pub fy: &'a [f64],
    pub fz: &'a [f64],
    pub theta: Option<&'a [f64]>,
}

/// A revolution's span and its refined B and D: what [`Preprocessor::refine`] finds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    /// The span `[lo, hi]`, inclusive.
    pub lo: usize,
    pub hi: usize,
    pub t_b: f64,
    pub t_d: f64,
    /// The patch centre `(t_B + t_D)/2`, s.
    pub t_c: f64,
}

/// What the angle, window and label steps need to know of a revolution besides its span.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RevolutionAt {
    /// Coarse centre (the passage's minimum).
    pub c: usize,
    /// Its segment.
    pub seg: Segment,
    /// Revolution index.
    pub rev: usize,
    /// Local period, s.
    pub period_s: f64,
    /// Without an encoder: the angular rates before and after the centre (deg/s) from the
    /// neighbouring centres, where those are in the same segment and refined ([`side_rate`]).
    pub rates: (Option<f64>, Option<f64>),
}

/// The run's identity and labels, copied into every sample.
pub(crate) struct Labels<'a> {
    pub run: &'a str,
    pub dataset: Option<u8>,
    pub vx_kmh: f64,
    pub fz_n: f64,
    pub mu: Option<f64>,
    /// Reference slip and Fx, interpolated at the centre; `None`: no such channel.
    pub slip: Option<&'a Series>,
    pub fx_n: Option<&'a Series>,
}

/// How the patch angles are written back in the encoder's frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EncoderFrame {
    pub dir: f64,
    pub wrapped: bool,
}

/// Half a period in samples, rounded, with halves rounded up whatever the last bits of `dt`: a
/// passage spacing of an odd number of samples gives exactly `k + 1/2`, and whether the
/// quotient lands just below or above it depends on the rounding of the clock's median step
/// (which differs between a recording and any part of it).
pub(crate) fn half_period_samples(period_s: f64, dt: f64) -> usize {
    const HALF_UP: f64 = 1e-6;
    (0.5 * period_s / dt + HALF_UP).round() as usize
}

/// The rolled rate between two refined centres `steps` revolutions apart, deg/s.
pub(crate) fn side_rate(t_c_a: f64, t_c_b: f64, steps: usize) -> Option<f64> {
    (steps > 0).then(|| 360.0 * steps as f64 / (t_c_b - t_c_a))
}

impl Preprocessor {
    /// Build the steps from checked settings and the recording's calibration.
    pub fn new(cfg: CheckedConfig, cal: Calibration) -> Preprocessor {
        let angles = window_angles(cfg.window_half_deg);
        Preprocessor { cfg, angles, cal }
    }

    /// The settings.
    pub fn config(&self) -> &PreprocessConfig {
        &self.cfg
    }

    /// The calibration.
    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    /// Step 5: the span of the revolution around the coarse centre `c` (by encoder angle, or by
    /// `period_s`), the saturation check (`clipped(lo, hi)`), and B and D of `v_z` over it.
    /// `Err`: the outcome (edge, or a skip reason). `vz` is scratch.
    pub(crate) fn refine(
        &self,
        ch: &Channels,
        c: usize,
        seg: Segment,
        period_s: f64,
        clipped: impl Fn(usize, usize) -> bool,
        vz: &mut Vec<f64>,
    ) -> Result<Refined, Outcome> {
        let span = match ch.theta {
            Some(theta) => encoder_span(theta, c, seg),
            None => period_span(c, half_period_samples(period_s, self.cal.dt), seg),
        };
        let sp = span.map_err(Bound::outcome)?;
        if clipped(sp.lo, sp.hi) {
            return Err(Outcome::Skip(Reason::Saturation));
        }
        match find_b_d(ch.fz, ch.t, &sp, c, vz) {
            Ok((t_b, t_d)) => Ok(Refined { lo: sp.lo, hi: sp.hi, t_b, t_d, t_c: 0.5 * (t_b + t_d) }),
            Err(Some(_)) => Err(Outcome::Edge),
            Err(None) => Err(Outcome::Skip(Reason::NoPatch)),
        }
    }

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
    pub(crate) fn width(&self, model: &AngleModel, r: &Refined) -> Result<(f64, f64, f64), Reason> {
        if !(model.before > 0.0 && model.after > 0.0) {
            return Err(Reason::NoPatch);
        }
        let b_rel = model.rel(r.t_b);
        let d_rel = model.rel(r.t_d);
        let width = d_rel - b_rel;
        if !(width >= self.cfg.patch_min_deg && width <= self.cfg.patch_max_deg) {
            return Err(Reason::Width);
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
                // The window leaves the span: the span estimate was too short for this window.
                let h = self.cfg.window_half_deg;
                let bound = if model.time_of(-h) < t[r.lo] { rv.seg.left } else { rv.seg.right };
                return Err(bound.outcome());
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
    ) -> (Sample, Patch) {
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
        let sample = Sample {
            run: labels.run.to_string(),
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
        (sample, Patch { revolution: rv.rev, t_s: r.t_c, centre_deg, b_deg, d_deg, features })
    }

    /// Steps 6-9 of one refined revolution: angle model, width, window, label. `Err`: the outcome
    /// (a skip reason, or edge).
    pub(crate) fn revolution(
        &self,
        ch: &Channels,
        r: &Refined,
        rv: &RevolutionAt,
        labels: &Labels,
        frame: Option<EncoderFrame>,
    ) -> Result<(Sample, Patch), Outcome> {
        let model = self.angle_model(ch, r, rv);
        let width = self.width(&model, r).map_err(Outcome::Skip)?;
        let windows = self.window(ch, &model, r, rv)?;
        Ok(self.label(ch, &model, r, rv, width, windows, labels, frame))
    }
}

/// The median (the mean of the two middle values for an even count); NaN for no values.
fn median(mut v: Vec<f64>) -> f64 {
    median_of(&mut v)
}

/// The median of `v` (reordered in place; the mean of the two middle values for an even count),
/// NaN for none. Shared with the online path, whose running medians must equal batch's.
pub(crate) fn median_of(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lo + hi)
}

/// The median time step: over all steps up to `LEVEL_SAMPLES` of them, else over that many
/// evenly strided steps (exact for a uniform clock, and within the jitter otherwise).
fn median_step(t: &[f64]) -> f64 {
    let steps = t.len().saturating_sub(1);
    let stride = steps.div_ceil(LEVEL_SAMPLES).max(1);
    median((0..steps).step_by(stride).map(|i| t[i + 1] - t[i]).collect())
}

fn series_median(s: &Series) -> Option<f64> {
    let m = median(s.values.iter().copied().filter(|v| v.is_finite()).collect());
    m.is_finite().then_some(m)
}

/// Samples per block of the branch-free passes.
const CHUNK: usize = 4096;

/// Whether any value is NaN or infinite (all exponent bits set), without a branch per value.
fn any_non_finite(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    v.chunks(CHUNK).any(|c| c.iter().fold(0u8, |acc, x| acc | u8::from(x.to_bits() & EXP == EXP)) != 0)
}

/// The largest `f(t[i-1], t[i])` over the steps (NEG_INFINITY for fewer than two values), in
/// eight lanes so that it vectorises; `f` must not produce NaN from finite input.
fn max_step(t: &[f64], f: impl Fn(f64, f64) -> f64) -> f64 {
    let n = t.len();
    if n < 2 {
        return f64::NEG_INFINITY;
    }
    let (a, b) = (&t[..n - 1], &t[1..]);
    let mut m = [f64::NEG_INFINITY; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            let d = f(x[j], y[j]);
            m[j] = if d > m[j] { d } else { m[j] };
        }
    }
    let mut best = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for (&x, &y) in ra.iter().zip(rb) {
        best = best.max(f(x, y));
    }
    best
}

/// The smallest and largest value (of finite values), in eight lanes so that it vectorises.
fn min_max(v: &[f64]) -> (f64, f64) {
    let mut lo = [f64::INFINITY; 8];
    let mut hi = [f64::NEG_INFINITY; 8];
    let c = v.chunks_exact(8);
    let rest = c.remainder();
    for x in c {
        for j in 0..8 {
            lo[j] = if x[j] < lo[j] { x[j] } else { lo[j] };
            hi[j] = if x[j] > hi[j] { x[j] } else { hi[j] };
        }
    }
    let mut l = lo.iter().copied().fold(f64::INFINITY, f64::min);
    let mut h = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for &x in rest {
        l = if x < l { x } else { l };
        h = if x > h { x } else { h };
    }
    (l, h)
}

/// Sort and merge overlapping or touching inclusive runs.
fn merge_runs(mut runs: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    runs.sort_unstable();
    let mut clips: Vec<(usize, usize)> = Vec::with_capacity(runs.len());
    for r in runs {
        match clips.last_mut() {
            Some(last) if r.0 <= last.1 + 1 => last.1 = last.1.max(r.1),
            _ => clips.push(r),
        }
    }
    clips
}

/// What one pass over the raw samples finds.
#[derive(Debug, PartialEq)]
struct Scan {
    /// Maximal runs `[a, b)` of valid samples without a time gap, in order.
    raw: Vec<(usize, usize)>,
    /// `break_has_nan[j]`: an invalid sample lies just before raw run `j` (index `raw.len()`: after
    /// the last run).
    break_has_nan: Vec<bool>,
    /// Sorted, merged `[start, end]` (inclusive) runs of saturated raw samples over all axes.
    clips: Vec<(usize, usize)>,
}

/// The scan of the samples: validity (every channel finite), time gaps (`dt > gap_dt`), each
/// axis's extremes, runs of identical values at an extreme and stretches over the saturation
/// level. A recording with every sample finite, no gap and no saturation level (the usual case)
/// takes branch-free passes ([`scan_clean`]); any other the general one-pass loop
/// ([`scan_general`]). Both give the same result.
fn scan(t: &[f64], axes: [&[f64]; 3], angle: Option<&[f64]>, gap_dt: f64, gaps: bool, cfg: &PreprocessConfig) -> Scan {
    if cfg.saturation_g.is_none() && !gaps {
        if let Some(s) = scan_clean(axes, angle) {
            return s;
        }
    }
    scan_general(t, axes, angle, gap_dt, cfg)
}

/// [`scan`] of a recording without gaps or a saturation level, in one branch-free pass: when
/// every sample is finite and no axis holds two equal consecutive values (so no run of identical
/// values, `clip_run >= 2`), the recording is one segment without clipping. `None` otherwise
/// (then the general pass decides).
fn scan_clean(axes: [&[f64]; 3], angle: Option<&[f64]>) -> Option<Scan> {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let nf = |v: f64| u8::from(v.to_bits() & EXP == EXP);
    let n = axes[0].len();
    let [x, y, z] = axes;
    if y.len() != n || z.len() != n || angle.is_some_and(|a| a.len() != n) {
        return None;
    }
    let mut bad = 0u8;
    let mut eq = 0u8;
    for c in (1..n).step_by(CHUNK) {
        let e = (c + CHUNK).min(n);
        let (x0, x1) = (&x[c - 1..e - 1], &x[c..e]);
        let (y0, y1) = (&y[c - 1..e - 1], &y[c..e]);
        let (z0, z1) = (&z[c - 1..e - 1], &z[c..e]);
        for i in 0..x1.len() {
            bad |= nf(x1[i]) | nf(y1[i]) | nf(z1[i]);
            eq |= u8::from(x1[i] == x0[i]) | u8::from(y1[i] == y0[i]) | u8::from(z1[i] == z0[i]);
        }
        if bad | eq != 0 {
            return None;
        }
    }
    let first = x.first().map_or(0, |&v| nf(v)) | y.first().map_or(0, |&v| nf(v)) | z.first().map_or(0, |&v| nf(v));
    if first != 0 || angle.is_some_and(any_non_finite) {
        return None;
    }
    Some(Scan { raw: vec![(0, n)], break_has_nan: vec![false, false], clips: Vec::new() })
}

/// [`scan`] in one general pass over the samples.
fn scan_general(t: &[f64], axes: [&[f64]; 3], angle: Option<&[f64]>, gap_dt: f64, cfg: &PreprocessConfig) -> Scan {
    let n = t.len();
    let level = cfg.saturation_g.unwrap_or(f64::INFINITY);
    let mut raw: Vec<(usize, usize)> = Vec::new();
    let mut break_has_nan: Vec<bool> = Vec::new();
    let mut nan_pending = false;
    let mut start: Option<usize> = None;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    // Current run of identical values per axis: (start, value).
    let mut same: [(usize, f64); 3] = [(0, f64::NAN); 3];
    let mut equal_runs: Vec<(usize, usize, usize, f64)> = Vec::new(); // (axis, start, end incl., value)
    let mut over_runs: Vec<(usize, usize)> = Vec::new();
    let mut over_start: Option<usize> = None;
    let clip_run = cfg.clip_run;
    let close = |i: usize, same: &mut [(usize, f64); 3], runs: &mut Vec<(usize, usize, usize, f64)>| {
        for (k, r) in same.iter_mut().enumerate() {
            if i - r.0 >= clip_run && !r.1.is_nan() {
                runs.push((k, r.0, i - 1, r.1));
            }
            r.1 = f64::NAN;
        }
    };
    for i in 0..n {
        let (x, y, z) = (axes[0][i], axes[1][i], axes[2][i]);
        let ok = x.is_finite() & y.is_finite() & z.is_finite() & angle.is_none_or(|a| a[i].is_finite());
        if !ok {
            if let Some(a) = start.take() {
                raw.push((a, i));
                close(i, &mut same, &mut equal_runs);
            }
            if let Some(o) = over_start.take() {
                over_runs.push((o, i - 1));
            }
            nan_pending = true;
            continue;
        }
        let new_segment = match start {
            None => true,
            Some(a) => {
                if t[i] - t[i - 1] > gap_dt {
                    raw.push((a, i));
                    close(i, &mut same, &mut equal_runs);
                    true
                } else {
                    false
                }
            }
        };
        if new_segment {
            start = Some(i);
            break_has_nan.push(nan_pending);
            nan_pending = false;
            if let Some(o) = over_start.take() {
                over_runs.push((o, i - 1));
            }
        }
        let mut over = false;
        for (k, v) in [x, y, z].into_iter().enumerate() {
            lo[k] = if v < lo[k] { v } else { lo[k] };
            hi[k] = if v > hi[k] { v } else { hi[k] };
            let r = &mut same[k];
            if v != r.1 {
                if i - r.0 >= clip_run && !r.1.is_nan() {
                    equal_runs.push((k, r.0, i - 1, r.1));
                }
                *r = (i, v);
            }
            over |= v.abs() >= level;
        }
        match (over, over_start) {
            (true, None) => over_start = Some(i),
            (false, Some(o)) => {
                over_runs.push((o, i - 1));
                over_start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        raw.push((a, n));
        close(n, &mut same, &mut equal_runs);
    }
    if let Some(o) = over_start {
        over_runs.push((o, n - 1));
    }
    break_has_nan.push(nan_pending);
    // Identical runs count as clipping only at the channel's extreme, and only if the channel is
    // not constant (e.g. an absent axis written as zeros).
    let runs: Vec<(usize, usize)> = equal_runs
        .into_iter()
        .filter(|&(k, _, _, v)| hi[k] > lo[k] && (v == hi[k] || v == lo[k]))
        .map(|(_, a, b, _)| (a, b))
        .chain(over_runs)
        .collect();
    Scan { raw, break_has_nan, clips: merge_runs(runs) }
}

/// The segments: the raw runs long enough to filter (`min_len`), each with what lies beyond its
/// ends. A dropped short run becomes part of the break around it.
fn segments(raw: &[(usize, usize)], break_has_nan: &[bool], min_len: usize) -> Vec<Segment> {
    // For each kept run: whether any break between it and the previous kept run (or the start)
    // holds an invalid sample.
    let mut out: Vec<Segment> = Vec::with_capacity(raw.len());
    let mut nan_since_last = false;
    for (j, &(a, b)) in raw.iter().enumerate() {
        nan_since_last |= break_has_nan.get(j).copied().unwrap_or(false);
        if b - a < min_len {
            continue;
        }
        let left = match out.last() {
            None if !nan_since_last => Bound::End,
            _ if nan_since_last => Bound::Nan,
            _ => Bound::Gap,
        };
        if let Some(prev) = out.last_mut() {
            prev.right = left;
        }
        out.push(Segment { a, b, left, right: Bound::End });
        nan_since_last = false;
    }
    // After the last kept run: NaN if an invalid sample follows it.
    let tail_nan = raw
        .iter()
        .enumerate()
        .skip_while(|(_, r)| out.last().is_none_or(|s| r.0 < s.b))
        .any(|(j, _)| break_has_nan.get(j).copied().unwrap_or(false))
        || break_has_nan.last().copied().unwrap_or(false);
    if let Some(last) = out.last_mut() {
        last.right = if tail_nan { Bound::Nan } else { Bound::End };
    }
    out
}

/// The encoder's angle, unwrapped within each segment and multiplied by the rolling direction so
/// that it increases.
struct Encoder {
    /// Rolled, unwrapped angle, deg (0 outside segments, never read there).
    theta: Vec<f64>,
    /// +1 for an increasing encoder, -1 for a decreasing one.
    dir: f64,
    /// The input was wrapped into 0..360.
    wrapped: bool,
    /// Mean rolled rate over the segments, deg/s.
    mean_rate: f64,
}

fn unwrap_encoder(a: &[f64], t: &[f64], segments: &[Segment]) -> Option<Encoder> {
    // Written once, segment by segment, 0 between segments (never read there): no zero-filling
    // pass over the whole recording first.
    let mut theta = Vec::with_capacity(a.len());
    let mut corrected = false;
    for s in segments {
        // theta = a + whole turns: each value exact to its own rounding (a running sum of the
        // steps would accumulate one rounding per sample).
        // Blocks without a wrap-around (every step within ±180 deg) take a branch-free loop.
        const BLOCK: usize = 256;
        let mut turns = 0.0;
        theta.resize(s.a, 0.0);
        theta.push(a[s.a]);
        let mut lo = s.a + 1;
        while lo < s.b {
            let hi = (lo + BLOCK).min(s.b);
            if max_step(&a[lo - 1..hi], |p, q| (q - p).abs()) <= 180.0 {
                theta.extend(a[lo..hi].iter().map(|&v| v + turns));
            } else {
                for i in lo..hi {
                    let d = a[i] - a[i - 1];
                    if !(-180.0..=180.0).contains(&d) {
                        turns -= 360.0 * (d / 360.0).round();
                        corrected = true;
                    }
                    theta.push(a[i] + turns);
                }
            }
            lo = hi;
        }
    }
    theta.resize(a.len(), 0.0);
    let net: f64 = segments.iter().map(|s| theta[s.b - 1] - theta[s.a]).sum();
    if net.is_nan() || net == 0.0 {
        return None;
    }
    let dir = net.signum();
    if dir < 0.0 {
        for v in theta.iter_mut() {
            *v = -*v;
        }
    }
    let in_range = segments.iter().all(|s| {
        let (lo, hi) = min_max(&a[s.a..s.b]);
        lo >= 0.0 && hi <= 360.0
    });
    let time: f64 = segments.iter().map(|s| t[s.b - 1] - t[s.a]).sum();
    Some(Encoder { theta, dir, wrapped: corrected && in_range, mean_rate: net.abs() / time })
}

/// Call `f(r0, r1, depth, at)` for each patch passage `[r0, r1)` of a segment's filtered az `z`
/// and its `dz` (indices relative to them, passage.rs); `r1 == z.len()` if the passage is still
/// open at the end; `depth` its az minimum, at index `at` (the first one).
fn find_passages(z: &[f64], dz: &[f64], scale: &Scale, mut f: impl FnMut(usize, usize, f64, usize)) {
    let mut p = Hysteresis::new(scale);
    for (i, (&v, &d)) in z.iter().zip(dz).enumerate() {
        if let Some((r0, r1, depth, at)) = p.step(i, v, d) {
            f(r0, r1, depth, at);
        }
    }
    if let Some((r0, d, at)) = p.open {
        f(r0, z.len(), d, at);
    }
}

/// Revolutions between two candidates of one segment, as a real number.
fn revs_between(a: &Cand, b: &Cand, t: &[f64], enc: Option<&Encoder>, period_s: f64) -> f64 {
    match enc {
        Some(e) => (e.theta[b.c] - e.theta[a.c]) / 360.0,
        None => (t[b.c] - t[a.c]) / period_s,
    }
}

/// Revolution steps between two passages `r` revolutions and `samples` samples apart: at least
/// one, and at most one per sample (pass `usize::MAX` across a time gap), so that a hostile
/// clock or encoder cannot make the skip count (or the online path's skip events) grow beyond
/// the input.
pub(crate) fn lost_steps(r: f64, samples: usize) -> usize {
    let steps = if r.is_finite() && r > 1.0 { r.round() as usize } else { 1 };
    steps.clamp(1, samples.max(1))
}

/// The revolutions lost across a time gap that count as `gap` skips, as offsets from the
/// passage before it (at `t_p`; the one after it at `t_next`, `steps` revolutions of about
/// `period` s later), for a gap from the last sample at `g0` to the next at `g1`. Each edge of
/// the gap lies in one revolution's span: a passage's that was seen (then skipped as `gap`
/// when refined) or the lost one next to it, counted here. The lost revolutions between lie
/// wholly inside the gap and are not counted, since a gap may last any time; [`Gaps`] reports it
/// by count and length.
pub(crate) fn gap_skips(
    steps: usize,
    t_p: f64,
    t_next: f64,
    period: f64,
    (g0, g1): (f64, f64),
) -> impl Iterator<Item = usize> {
    let last = steps.saturating_sub(1);
    let first = (last >= 1 && t_p + 0.5 * period < g0).then_some(1);
    let second = (last >= 1 && t_next - 0.5 * period > g1 && !(last == 1 && first.is_some())).then_some(last);
    first.into_iter().chain(second)
}

/// Whether a time gap lies between segments `from` and `to` (`from < to`).
pub(crate) fn crosses_gap(segments: &[Segment], from: usize, to: usize) -> bool {
    segments[from..to].iter().any(|s| s.right == Bound::Gap)
}

/// Drop passages closer than half a revolution to a deeper neighbour (noise dips).
fn drop_spurious(cands: &mut Vec<Cand>, t: &[f64], enc: Option<&Encoder>, period_s: f64) {
    let mut out: Vec<Cand> = Vec::with_capacity(cands.len());
    for c in cands.drain(..) {
        if let Some(last) = out.last_mut() {
            if last.seg == c.seg && revs_between(last, &c, t, enc, period_s) < 0.5 {
                if c.depth < last.depth {
                    *last = c;
                }
                continue;
            }
        }
        out.push(c);
    }
    *cands = out;
}

/// Local periods, revolution indices and the revolutions lost between passages.
fn assign_revolutions(
    cands: &mut [Cand],
    t: &[f64],
    enc: Option<&Encoder>,
    period_ref_s: f64,
    segments: &[Segment],
    skipped: &mut Skipped,
) {
    // Steps within segments, tracking the last single-revolution spacing as the local period.
    // `local_after[k]`: that spacing as of candidate k, the period of a candidate without
    // single-revolution neighbours (it follows a speed change; the reference does not).
    let mut local = period_ref_s;
    let mut local_after = vec![period_ref_s; cands.len()];
    for k in 0..cands.len() {
        let prev = k.checked_sub(1).map(|j| cands[j]);
        let step = match prev {
            Some(p) if p.seg == cands[k].seg => {
                let r = revs_between(&p, &cands[k], t, enc, local);
                let steps = lost_steps(r, cands[k].c - p.c);
                if steps == 1 {
                    local = match enc {
                        Some(_) => (t[cands[k].c] - t[p.c]) / r,
                        None => t[cands[k].c] - t[p.c],
                    };
                }
                steps
            }
            _ => 0,
        };
        cands[k].step = step;
        local_after[k] = local;
    }
    // Local period per candidate: the mean of its single-revolution spacings, else the last
    // single-revolution spacing before it (the reference until there is one).
    for k in 0..cands.len() {
        let mut sum = 0.0;
        let mut m = 0.0;
        let me = cands[k];
        if me.step == 1 {
            if let Some(p) = k.checked_sub(1).map(|j| cands[j]) {
                sum += t[me.c] - t[p.c];
                m += 1.0;
            }
        }
        if let Some(nx) = cands.get(k + 1) {
            if nx.step == 1 {
                sum += t[nx.c] - t[me.c];
                m += 1.0;
            }
        }
        cands[k].period_s = match enc {
            // With an encoder the rate near the passage is measured directly.
            Some(e) => local_period_encoder(e, t, me.c, segments[me.seg], period_ref_s),
            None => {
                if m > 0.0 {
                    sum / m
                } else {
                    local_after[k]
                }
            }
        };
    }
    // Revolution indices; lost revolutions inside segments (no passage) and across breaks.
    let mut rev = 0usize;
    for k in 0..cands.len() {
        if k > 0 {
            let (p, me) = (cands[k - 1], cands[k]);
            let steps = if p.seg == me.seg {
                skipped.no_patch += me.step - 1;
                me.step
            } else {
                let period = 0.5 * (p.period_s + me.period_s);
                let gap = crosses_gap(segments, p.seg, me.seg);
                // Across a time gap the wheel turns on unrecorded: no bound by samples there.
                let steps = lost_steps((t[me.c] - t[p.c]) / period, if gap { usize::MAX } else { me.c - p.c });
                if gap {
                    let edges = (t[segments[p.seg].b - 1], t[segments[me.seg].a]);
                    skipped.gap += gap_skips(steps, t[p.c], t[me.c], period, edges).count();
                } else {
                    skipped.nan += steps - 1;
                }
                steps
            };
            rev = rev.saturating_add(steps);
        }
        cands[k].rev = rev;
    }
}

/// The period near sample `c`, s, from the encoder's mean rate over about half a revolution
/// around it (within the segment).
fn local_period_encoder(e: &Encoder, t: &[f64], c: usize, s: Segment, period_ref_s: f64) -> f64 {
    let dt = (t[s.b - 1] - t[s.a]) / (s.b - s.a - 1) as f64;
    let q = ((0.25 * period_ref_s / dt) as usize).max(1);
    let lo = c.saturating_sub(q).max(s.a);
    let hi = (c + q).min(s.b - 1);
    let rate = (e.theta[hi] - e.theta[lo]) / (t[hi] - t[lo]);
    if rate > 0.0 && rate.is_finite() {
        360.0 / rate
    } else {
        period_ref_s
    }
}

/// One revolution's span `[lo, hi]` (inclusive) and the search ranges of B (`[b_from, c]`) and
/// D (`[c, d_to]`), a quarter revolution either side of the coarse centre `c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Span {
    lo: usize,
    hi: usize,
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
fn make_span(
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
fn encoder_span(theta: &[f64], c: usize, s: Segment) -> Result<Span, Bound> {
    let tc = theta[c];
    let mut lo = c;
    let left = loop {
        if tc - theta[lo] >= 180.0 - ANGLE_EPS_DEG {
            break Some(lo);
        }
        if lo == s.a {
            break None;
        }
        lo -= 1;
    };
    let mut hi = c;
    let right = loop {
        if theta[hi] - tc >= 180.0 - ANGLE_EPS_DEG {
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
            (s.a..s.b).find(|&i| theta[i] - t0 >= 360.0 - ANGLE_EPS_DEG)
        } else {
            let t1 = theta[s.b - 1];
            (s.a..s.b).rev().find(|&i| t1 - theta[i] >= 360.0 - ANGLE_EPS_DEG)
        }
    })
}

/// The span of one revolution around `c` without an encoder: `half` samples either side, or (at
/// the recording's ends) the first or last `2 half + 1` samples ([`make_span`]).
fn period_span(c: usize, half: usize, s: Segment) -> Result<Span, Bound> {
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
pub(crate) fn overlaps(runs: &[(usize, usize)], lo: usize, hi: usize) -> bool {
    let i = runs.partition_point(|r| r.1 < lo);
    runs.get(i).is_some_and(|r| r.0 <= hi)
}

/// Points B and D of `v_z` over the span around the coarse centre `c`: their refined times.
/// `Err(None)` when either is not an interior extreme of its range or `v_z(B) <= v_z(D)`;
/// `Err(Some(left))` when an extreme lies on a range end cut by the recording's start
/// (`left = true`) or end: the extreme may lie outside the recording.
fn find_b_d(fz: &[f64], t: &[f64], sp: &Span, c: usize, vz: &mut Vec<f64>) -> Result<(f64, f64), Option<bool>> {
    let lo = sp.lo;
    let z = &fz[lo..=sp.hi];
    let ts = &t[lo..=sp.hi];
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    vz.clear();
    vz.reserve(z.len());
    let mut acc = 0.0;
    vz.push(0.0);
    for i in 1..z.len() {
        acc += (ts[i] - ts[i - 1]) * ((z[i] - mean) + (z[i - 1] - mean)) * 0.5;
        vz.push(acc);
    }
    let cc = c - lo;
    let b_from = sp.b_from - lo;
    let d_to = sp.d_to - lo;
    let ib = b_from + dsp::argmax(&vz[b_from..=cc]).ok_or(None)?;
    let id = cc + dsp::argmin(&vz[cc..=d_to]).ok_or(None)?;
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
fn refine_time(ts: &[f64], v: &[f64], i: usize) -> Option<f64> {
    let t0 = ts[i];
    let p = |j: usize| (ts[j] - t0, v[j]);
    match dsp::parabola_vertex(p(i - 1), p(i), p(i + 1)) {
        Some((x, _)) => Some(t0 + x.clamp(ts[i - 1] - t0, ts[i + 1] - t0)),
        None => Some(t0),
    }
}

/// The least-squares parabola `theta = c0 + c1 d + c2 d^2`, `d = t - t_c`, over `[lo, hi]`:
/// returns `(c0, c1, c2)` (angle at `t_c`, rate there deg/s, curvature deg/s^2). A parabola
/// rather than a line, because a line fitted over a whole revolution is biased at its middle by
/// `c2 T^2/12` when the wheel accelerates (0.3 deg for 2 % speed change per second at 30 km/h).
/// Times are relative to `t_c`, scaled by the span's half-length, and angles relative to
/// `theta[c]`, for conditioning; the 3x3 normal equations are solved by Cramer's rule.
fn ls_parabola(theta: &[f64], t: &[f64], lo: usize, hi: usize, t_c: f64, c: usize) -> (f64, f64, f64) {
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
fn bracket(t: &[f64], x: f64, guess: usize, lo: usize, hi: usize) -> Option<usize> {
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
fn window_features(fz: &[f64], t: &[f64], m: &AngleModel, h: f64, lo: usize, hi: usize, width: f64) -> Features {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skipped_display_lists_nonzero_reasons() {
        let s = Skipped { no_patch: 2, gap: 1, ..Default::default() };
        assert_eq!(s.to_string(), "2 no patch, 1 gap");
        assert_eq!(Skipped::default().to_string(), "none");
        let all = Skipped { no_patch: 1, width: 2, gap: 3, saturation: 4, nan: 5 };
        assert_eq!(all.to_string(), "1 no patch, 2 width, 3 gap, 4 saturation, 5 nan");
        assert_eq!(all.total(), 15);
        let mut a = s;
        a.add(&all);
        assert_eq!(a, Skipped { no_patch: 3, width: 2, gap: 4, saturation: 4, nan: 5 });
    }

    #[test]
    fn default_window_angles_are_the_papers() {
        let paper: [f64; N_ANGLES] = std::array::from_fn(|i| -33.25 + 3.5 * i as f64);
        assert_eq!(window_angles(PreprocessConfig::default().window_half_deg), paper);
    }

    #[test]
    fn median_odd_even_empty() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(vec![]).is_nan());
    }

    #[test]
    fn clean_scan_equals_the_general_scan() {
        // Axes with clipped runs at the maximum and minimum, identical runs elsewhere (not
        // clipping), a constant axis, runs just shorter than clip_run.
        let n = 5000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
        let mut x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 10.0).collect();
        let mut y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos() * 3.0).collect();
        let z = vec![1.5; n];
        for v in &mut x[100..108] {
            *v = 12.0; // clipped at the maximum, 8 samples
        }
        for v in &mut x[2000..2004] {
            *v = 12.0; // 4 samples: shorter than clip_run 5
        }
        for v in &mut x[3000..3010] {
            *v = 2.0; // identical but not at an extreme
        }
        for v in &mut y[4000..4005] {
            *v = -4.0; // clipped at the minimum, exactly clip_run
        }
        for v in &mut y[4995..] {
            *v = -4.0; // at the end
        }
        let angle: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3) % 360.0).collect();
        let cfg = PreprocessConfig::default();
        let general = scan_general(&t, [&x, &y, &z], Some(&angle), 1.5e-4, &cfg);
        assert_eq!(general.clips, vec![(100, 107), (4000, 4004), (4995, 4999)]);
        assert_eq!(scan(&t, [&x, &y, &z], Some(&angle), 1.5e-4, false, &cfg), general);
        // Equal consecutive values (here the constant axis) leave the branch-free pass.
        assert_eq!(scan_clean([&x, &y, &z], Some(&angle)), None);
        // Without them it finds one clean segment, as the general pass does.
        let w: Vec<f64> = (0..n).map(|i| (i as f64 * 0.23).sin()).collect();
        let g = scan_general(&t, [&w, &w, &w], Some(&angle), 1.5e-4, &cfg);
        assert_eq!(g.clips, vec![]);
        assert_eq!(scan_clean([&w, &w, &w], Some(&angle)), Some(g));
        let mut an = angle.clone();
        an[77] = f64::INFINITY;
        assert_eq!(scan_clean([&w, &w, &w], Some(&an)), None);
        assert_eq!(
            scan(&t, [&w, &w, &w], Some(&an), 1.5e-4, false, &cfg),
            scan_general(&t, [&w, &w, &w], Some(&an), 1.5e-4, &cfg)
        );
        // A gap or a NaN leaves the clean path, with the general result.
        let mut tg = t.clone();
        for v in &mut tg[2500..] {
            *v += 0.01;
        }
        assert_eq!(
            scan(&tg, [&x, &y, &z], None, 1.5e-4, true, &cfg),
            scan_general(&tg, [&x, &y, &z], None, 1.5e-4, &cfg)
        );
        assert_eq!(scan(&tg, [&x, &y, &z], None, 1.5e-4, true, &cfg).raw, vec![(0, 2500), (2500, n)]);
        let mut xn = x.clone();
        xn[10] = f64::NAN;
        let g = scan_general(&t, [&xn, &y, &z], None, 1.5e-4, &cfg);
        assert_eq!(scan(&t, [&xn, &y, &z], None, 1.5e-4, false, &cfg), g);
        assert_eq!(g.raw, vec![(0, 10), (11, n)]);
    }

    #[test]
    fn branch_free_helpers() {
        assert!(!any_non_finite(&[1.0, -2.0, 0.0, f64::MAX]));
        assert!(any_non_finite(&[1.0, f64::NAN]));
        assert!(any_non_finite(&[f64::NEG_INFINITY]));
        let t: Vec<f64> = (0..20).map(|i| (i * i) as f64).collect();
        assert_eq!(max_step(&t, |p, q| q - p), 37.0);
        assert_eq!(max_step(&t[..1], |p, q| q - p), f64::NEG_INFINITY);
        let v: Vec<f64> = (0..21).map(|i| ((i * 7) % 13) as f64 - 6.0).collect();
        assert_eq!(min_max(&v), (-6.0, 6.0));
        assert_eq!(min_max(&[]), (f64::INFINITY, f64::NEG_INFINITY));
        assert_eq!(merge_runs(vec![(5, 7), (0, 2), (3, 4), (10, 11)]), vec![(0, 7), (10, 11)]);
    }

    #[test]
    fn overlap_query() {
        let runs = [(5, 7), (20, 20)];
        assert!(!overlaps(&runs, 0, 4));
        assert!(overlaps(&runs, 0, 5));
        assert!(overlaps(&runs, 7, 10));
        assert!(!overlaps(&runs, 8, 19));
        assert!(overlaps(&runs, 8, 20));
        assert!(!overlaps(&runs, 21, 30));
    }
}
