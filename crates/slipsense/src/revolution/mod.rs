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
//! 3. **Patch passages** (passages.rs), alike on a DC-coupled (MEMS) and an AC-coupled (IEPE)
//!    chain. The patch is where az dips about `Omega^2 r` below its local mean on both chains
//!    (to about 0 on DC, to about `-(1 - d) Omega^2 r` on AC). With `dz` the filtered az less its
//!    trailing moving mean over 0.2 s, and `S` minus the 1 % quantile of `dz` (of at most
//!    131 072 evenly strided samples; no passage unless `S` exceeds 4 median absolute
//!    deviations of `dz`), a passage is a stretch that enters below `-0.25 S` and ends above
//!    `-0.15 S` (hysteresis); the sample of its az minimum is the coarse centre `c` (the
//!    minimum, unlike the passage's midpoint, does not move with the thresholds, so a
//!    revolution's result does not depend on samples far from it; on DC it is the az minimum
//!    that the earlier rule, below a quarter of az's median, found).
//!    Passages closer than half a revolution to a deeper one are dropped as spurious (by encoder
//!    angle, or by time over the local period as a stream knows it: the spacing from the last
//!    passage kept when that is one revolution, else the last single-revolution spacing).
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
//! nor skips (METHOD.md §3.6). A window that leaves a complete span elsewhere is `no_patch`. A span cut by a gap or a non-finite sample is not shifted: that
//! revolution is skipped (`gap`, `nan`), so a dropout loses exactly the revolutions whose centred
//! one-revolution span touches it.
//!
//! Cost: O(n) with a few passes over the samples; no allocation per revolution.
//!
//! The steps are written once, as types that batch drives over the whole recording and the
//! online path ([`crate::online`]) sample by sample: `scan.rs` (steps 1 and 4's raw input: the
//! scanner, clipping, the segments' bounds, the encoder unwrap), `passages.rs` (steps 3-4: `dz`,
//! the hysteresis, the spurious test, revolution counting), `patch.rs` (step 5) and `window.rs`
//! (steps 6-9). What only the whole recording can give sits in one [`Calibration`].

use std::fmt;

pub use crate::config::PreprocessConfig;
use crate::config::{CheckedConfig, ConfigError};
use crate::dsp::{self, DspError};
use crate::recording::{first_step_down, first_where, Recording, Series};
/// The scalar features, now owned by [`crate::samples`] with the [`Sample`] they belong to.
pub use crate::samples::Features;
use crate::samples::{window_angles, Sample, N_ANGLES};
/// Why a revolution gave no sample (the core's): what [`Skipped`] counts, and what the online
/// path's skip events ([`crate::online::Event::Skip`]) name.
pub use slipsense_core::SkipReason;
pub(crate) use slipsense_core::{Bound, Outcome, Segment};

mod passages;
mod patch;
mod scan;
mod window;
use passages::find_passages;
pub(crate) use passages::{detrend, median_of, window_samples, Detrend, Hysteresis, Refined};
pub(crate) use passages::{
    encoder_quarter, local_period, local_period_encoder, Candidate, Found, RevolutionCounter, Spurious,
};
pub use passages::{Scale, BASELINE_S};
pub(crate) use patch::{overlaps, ANGLE_EPS_DEG};
pub(crate) use scan::median_step;
pub(crate) use scan::{insert_clip, scanner, Bounds, Clip, EncoderUnwrap, Scanner};
use scan::{max_step, scan, unwrap_encoder};
pub(crate) use window::neighbour_rate;

/// At most this many samples enter the median time step and the passage scale (evenly strided).
const LEVEL_SAMPLES: usize = 1 << 17;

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

    fn count(&mut self, r: SkipReason) {
        match r {
            SkipReason::NoPatch => self.no_patch += 1,
            SkipReason::Width => self.width += 1,
            SkipReason::Gap => self.gap += 1,
            SkipReason::Saturation => self.saturation += 1,
            SkipReason::Nan => self.nan += 1,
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
        let named: Vec<String> = parts.iter().filter(|p| p.0 > 0).map(|(n, name)| format!("{n} {name}")).collect();
        let joined = named.join(", ");
        f.write_str(if named.is_empty() { "none" } else { &joined })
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
    /// The recording-wide quantities the steps used: give them to
    /// [`crate::online::OnlinePreprocessor::with_calibration`] and the online path gives these
    /// samples.
    pub calibration: Calibration,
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
        ratio = passages::SPREAD_RATIO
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

impl Skipped {
    /// Count an outcome: as `edge`, or as a skip.
    fn count_outcome(&mut self, o: Outcome, edge: &mut usize) {
        match o {
            Outcome::Edge => *edge += 1,
            Outcome::Skip(r) => self.count(r),
        }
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
    if let Some(index) = first_where(t, |v| !v.is_finite()) {
        return Err(PreprocessError::NonFiniteTime { run, index, value: t[index] });
    }
    if let Some(index) = first_step_down(t) {
        return Err(PreprocessError::TimeNotIncreasing { run, index, prev: t[index - 1], next: t[index] });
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
    let scan = scan(t, [ax.unwrap_or(az), ay.unwrap_or(az), az], angle, (gap_dt, gaps.count > 0), min_len, &cfg);
    let segments = scan.segments;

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

    // 3. Passages: dips below az's moving mean (passages.rs).
    let mut dz = vec![f64::NAN; n];
    let mut detrend = detrend(window_samples(dt));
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
    let mut passages: Vec<Candidate> = Vec::new();
    let theta_at = |c: usize| enc.as_ref().map_or(0.0, |e| e.theta[c]);
    for (si, s) in segments.iter().enumerate() {
        find_passages(&fz[s.a..s.b], &dz[s.a..s.b], &scale, |r0, r1, depth, at| {
            match Found::of(r0 == 0, r1 == s.b - s.a, s.left, s.right) {
                Found::Edge => edge += 1,
                Found::Revolution => {
                    passages.push(Candidate::new(si, s.a + at, t[s.a + at], theta_at(s.a + at), depth))
                }
                Found::Lost => {}
            }
        });
    }
    if passages.is_empty() {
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
                passages.windows(2).filter(|w| w[0].seg == w[1].seg).map(|w| w[1].t_at_c - w[0].t_at_c).collect();
            if sp.is_empty() {
                return Err(PreprocessError::TooShort { run, duration_s, n_edge: edge + passages.len() });
            }
            median(sp)
        }
    };
    // Spurious passages (without an encoder on the local period as streaming knows it, which
    // follows a speed change), then each kept one's step, with the local period as of it (the
    // period of a revolution without single-revolution neighbours).
    let encoder = enc.is_some();
    let mut spurious = Spurious::default();
    let mut counter = RevolutionCounter::new(encoder, period_ref_s);
    let mut cands: Vec<Candidate> = Vec::with_capacity(passages.len());
    let mut local_after: Vec<f64> = Vec::with_capacity(passages.len());
    let kept = passages.into_iter().map(Some).chain([None]);
    for p in kept {
        let settled = match p {
            Some(p) => spurious.push(p, |a, b| a.revs_to(b, encoder, counter.spurious_period(a))),
            None => spurious.tentative.take(),
        };
        if let Some(mut c) = settled {
            counter.accept(&mut c);
            cands.push(c);
            local_after.push(counter.local);
        }
    }
    for k in 0..cands.len() {
        let me = cands[k];
        let s = segments[me.seg];
        cands[k].period_s = match &enc {
            // With an encoder the rate near the passage is measured directly.
            Some(e) => local_period_encoder(&e.theta, t, me.c, (s.a, s.b), dt, period_ref_s),
            None => local_period(me.back, cands.get(k + 1).and_then(|n| n.back), local_after[k]),
        };
    }
    let between = |from: usize, to: usize| {
        (segments[from..to].iter().any(|s| s.right == Bound::Gap), (t[segments[from].b - 1], t[segments[to].a]))
    };
    for c in cands.iter_mut() {
        c.rev = counter.index(c, between, |_, r| skipped.count(r));
    }

    // 5. Refine each passage: span, saturation, v_z extremes B and D.
    let clips = scan.clips;
    let cal = Calibration {
        dt,
        sos,
        scale,
        period_ref_s,
        encoder_dir: enc.as_ref().map(|e| e.dir),
        clip_extremes: scan.extremes,
    };
    let pre = Preprocessor::new(cfg.clone(), cal);
    let ch = Channels { t, fx: &fx, fy: &fy, fz: &fz, theta: enc.as_ref().map(|e| &e.theta[..]) };
    let mut vz: Vec<f64> = Vec::new();
    for cand in cands.iter_mut() {
        let s = segments[cand.seg];
        cand.refined = Some(pre.refine(&ch, cand.c, s, cand.period_s, |lo, hi| overlaps(&clips, lo, hi), &mut vz));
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
    for (k, cand) in cands.iter().enumerate() {
        let refined = match cand.refined {
            Some(Ok(r)) => r,
            Some(Err(o)) => {
                skipped.count_outcome(o, &mut edge);
                continue;
            }
            None => {
                skipped.count(SkipReason::NoPatch);
                continue;
            }
        };
        let rates = match &enc {
            Some(_) => (None, None),
            None => (
                k.checked_sub(1).and_then(|j| neighbour_rate(&cands[j], cand)),
                cands.get(k + 1).and_then(|next| neighbour_rate(cand, next)),
            ),
        };
        let rv = RevolutionAt { c: cand.c, seg: segments[cand.seg], rev: cand.rev, period_s: cand.period_s, rates };
        let mut sample = Sample::default();
        match pre.revolution(&ch, &refined, &rv, &labels, frame, &mut sample) {
            Ok(patch) => {
                samples.push(sample);
                patches.push(patch);
            }
            Err(o) => skipped.count_outcome(o, &mut edge),
        }
    }
    if samples.is_empty() && skipped.total() == 0 {
        return Err(PreprocessError::TooShort { run, duration_s, n_edge: edge });
    }
    let calibration = pre.calibration().clone();
    Ok(Extraction { samples, patches, skipped, edge, gaps, n_raw: n, calibration })
}

/// The recording-wide quantities the steps read (METHOD.md §3.1-3.4): what a stream cannot know
/// until it has seen the whole recording. Batch [`preprocess`] takes each from the whole
/// recording ([`Extraction::calibration`]); the online path ([`crate::online`]) keeps a running
/// value of each, or takes them all from a given calibration, and then gives batch's samples.
///
/// | quantity | batch | online, running |
/// |---|---|---|
/// | `dt` | median step of the recording | median of the first 1024 steps |
/// | `sos` | designed at `1/dt` | the same, once `dt` is known |
/// | `scale` (the az level's dips) | over the recording | over a reservoir of the `dz` so far |
/// | `period_ref_s` | the encoder's mean rate, or the median passage spacing | the same, so far (the last 64 spacings) |
/// | `encoder_dir` | sign of the net angle | sign once the first segment has turned 180 deg |
/// | `clip_extremes` | each axis's over the recording | each axis's so far |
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
    /// Each axis's `(min, max)` over the valid raw samples (an absent axis: az's): a run of
    /// `clip_run` identical values is clipping only at one of them. `None`: no run of identical
    /// values at all (batch), or each axis's extremes so far (online).
    pub clip_extremes: Option<[(f64, f64); 3]>,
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
pub(crate) type Channels<'a> = slipsense_core::patch::Channels<'a, f64>;

/// What the angle, window and label steps need to know of a revolution besides its span.
pub(crate) type RevolutionAt = slipsense_core::window::RevolutionAt<f64>;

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
}

/// The median (the mean of the two middle values for an even count); NaN for no values.
fn median(mut v: Vec<f64>) -> f64 {
    median_of(&mut v)
}

fn series_median(s: &Series) -> Option<f64> {
    let m = median(s.values.iter().copied().filter(|v| v.is_finite()).collect());
    m.is_finite().then_some(m)
}

#[cfg(test)]
mod tests {
    use super::patch::*;
    use super::scan::*;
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
        let general = scan_general(&t, [&x, &y, &z], Some(&angle), 1.5e-4, 1, &cfg);
        assert_eq!(general.clips, vec![(100, 107), (4000, 4004), (4995, 4999)]);
        assert_eq!(scan(&t, [&x, &y, &z], Some(&angle), (1.5e-4, false), 1, &cfg), general);
        // Equal consecutive values (here the constant axis) leave the branch-free pass.
        assert_eq!(scan_clean([&x, &y, &z], Some(&angle), 1), None);
        // Without them it finds one clean segment, as the general pass does.
        let w: Vec<f64> = (0..n).map(|i| (i as f64 * 0.23).sin()).collect();
        let g = scan_general(&t, [&w, &w, &w], Some(&angle), 1.5e-4, 1, &cfg);
        assert_eq!(g.clips, vec![]);
        // (The clean pass leaves the extremes out: without a run of identical values they
        // decide nothing.)
        assert_eq!(scan_clean([&w, &w, &w], Some(&angle), 1), Some(Scan { extremes: None, ..g }));
        let mut an = angle.clone();
        an[77] = f64::INFINITY;
        assert_eq!(scan_clean([&w, &w, &w], Some(&an), 1), None);
        assert_eq!(
            scan(&t, [&w, &w, &w], Some(&an), (1.5e-4, false), 1, &cfg),
            scan_general(&t, [&w, &w, &w], Some(&an), 1.5e-4, 1, &cfg)
        );
        // A gap or a NaN leaves the clean path, with the general result.
        let mut tg = t.clone();
        for v in &mut tg[2500..] {
            *v += 0.01;
        }
        assert_eq!(
            scan(&tg, [&x, &y, &z], None, (1.5e-4, true), 1, &cfg),
            scan_general(&tg, [&x, &y, &z], None, 1.5e-4, 1, &cfg)
        );
        let seg = |a, b, left, right| Segment { a, b, left, right };
        let gapped = scan(&tg, [&x, &y, &z], None, (1.5e-4, true), 1, &cfg).segments;
        assert_eq!(gapped, vec![seg(0, 2500, Bound::End, Bound::Gap), seg(2500, n, Bound::Gap, Bound::End)]);
        let mut xn = x.clone();
        xn[10] = f64::NAN;
        let g = scan_general(&t, [&xn, &y, &z], None, 1.5e-4, 1, &cfg);
        assert_eq!(scan(&t, [&xn, &y, &z], None, (1.5e-4, false), 1, &cfg), g);
        assert_eq!(g.segments, vec![seg(0, 10, Bound::End, Bound::Nan), seg(11, n, Bound::Nan, Bound::End)]);
        // A run shorter than min_len joins the break around it.
        let short = scan_general(&t, [&xn, &y, &z], None, 1.5e-4, 11, &cfg);
        assert_eq!(short.segments, vec![seg(11, n, Bound::Nan, Bound::End)]);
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
