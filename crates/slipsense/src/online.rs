//! Online estimation: the batch pre-processing ([`crate::revolution`], METHOD.md §3) run on a
//! stream of samples, one revolution at a time, and a model applied to each revolution as soon
//! as its window and filter margin are in (issue 7, "Deliver 2").
//!
//! [`OnlinePreprocessor`] takes blocks of raw samples ([`Block`]) of any size and yields
//! [`Event`]s: a [`Sample`] per usable revolution, a skip (with its reason) per skipped or lost
//! revolution. [`OnlineEstimator`] turns these into [`Estimate`]s with a fitted [`Estimator`].
//!
//! **One implementation of each step.** The online path composes the batch path's own step
//! types, fed sample by sample or block by block where batch feeds the whole recording: the raw
//! scan (validity, time gaps, clipping: `Scanner`, `ClipTracker`) and the segments' bounds
//! (`Bounds`); the encoder unwrap (`EncoderUnwrap`); `dz` and the passage hysteresis (`Detrend`,
//! `Hysteresis`); the spurious-passage test (`Spurious`); revolution counting, local periods and
//! the revolutions lost between passages (`RevolutionCounter`); then span, B/D, angle model,
//! width, window and label ([`Preprocessor`]).
//!
//! **Calibration.** What streaming cannot know, the recording-wide quantities, sit in one
//! [`Calibration`] (its doc has the table): the time step `dt`, the filter designed at it, the
//! passage scale (how deep az dips below its moving mean), the reference period, the encoder's
//! direction and each axis's extremes (where a run of identical values is clipping). By default
//! the online path keeps a running value of each: `dt` from the first 1024 steps, the scale from
//! a strided reservoir of the `dz` so far (first after 2048 samples, then every 8192), the
//! reference period from the encoder's mean rate or the last 64 passage spacings, the direction
//! once the first segment has turned 180 deg, the extremes so far. These settle within the first
//! 2048 samples and the first revolutions (the warm-up, at most 3 revolutions; tested in
//! tests/online_equality.rs on a belt-speed programme with dropouts). Given batch's calibration
//! ([`OnlinePreprocessor::with_calibration`] with [`Extraction::calibration`]) the online path
//! gives batch's revolutions, skips and edge count from the first revolution, with `t_s`,
//! `omega_rad_s` and the windows equal but for the one difference below (tests/online_calibrated.rs:
//! both sensor chains, with and without encoder, a jittered clock, clipping, non-finite samples).
//!
//! **The one difference: the zero-phase filter's backward margin.** The forward pass runs
//! continuously from each segment's first sample, from batch's state there (its odd extension of
//! the segment's first `padlen + 1` samples), so it is batch's bit for bit. The backward pass runs
//! over each newly complete stretch plus a margin `m = ceil(ln 1e-12 / ln |p_max|)` samples beyond
//! it (`p_max` the filter's largest pole; about 290 for the paper's filter at 10 kHz), from the
//! steady state of the last forward value; the margin's outputs are recomputed with the next
//! stretch. So every zero-phase value agrees with batch's to about 1e-12 of the signal's scale
//! (measured: 4e-15); at a segment's end the backward pass uses batch's odd extension.
//!
//! [`Extraction::calibration`]: crate::revolution::Extraction::calibration
//!
//! **Labels.** The stream carries no rig channels: `slip` and `fx_n` are `None`, `vx_kmh` and
//! `fz_n` come from the [`RunMeta`] given (NaN if absent).
//!
//! **Axes.** A stream without `ax_g` or `ay_g` (a single-axis radial sensor; [`Block`]) gives
//! NaN windows for them, as batch does: the absent axis is neither filtered nor stored, and its
//! validity and clipping tests are az's.
//!
//! **Latency** (in samples fed after the patch centre; tests/online_latency.rs checks it on
//! every revolution after the warm-up, fed one sample at a time, against the simulator's true
//! periods): with an encoder, half a revolution (the span's end) plus one sample plus `m`.
//! Without, the patch centre two revolutions on plus half a revolution plus `m` (about 2.5
//! revolutions plus `m`):
//! the angle model needs the next centre, whose local period needs the passage after it, which
//! is known not to be spurious only half a revolution later. A passage is accepted as soon as
//! no later one can lie within half a revolution of it, not when the next one comes.
//!
//! **Memory.** The buffer holds the samples from about one revolution before the oldest
//! revolution still pending; its vectors are drained in place, and the sample rows of the events
//! are reused, so that in steady state nothing is allocated, per sample, per block or per
//! revolution, when the events are taken by reference ([`OnlinePreprocessor::next_event_ref`];
//! tests/online_alloc.rs, blocks of 1 and of 1000 samples). [`OnlinePreprocessor::next_event`]
//! gives an owned event (a boxed copy of the row); an [`OnlineEstimator`] allocates about 21
//! times per revolution with an ANN (its input row, prediction and estimate).

use std::collections::VecDeque;

use crate::config::{CheckedConfig, ConfigError};
use crate::dsp::{self, BackwardStart, DspError};
use crate::learn::model::{input_matrix, Estimator};
use crate::learn::LearnError;
use crate::recording::{first_step_down, first_where, Recording};
/// The skip reasons, as batch counts them.
pub use crate::revolution::SkipReason;
use crate::revolution::{
    detrend, encoder_quarter, insert_clip, local_period, local_period_encoder, median_of, median_step, neighbour_rate,
    overlaps, scanner, window_samples, Bound, Bounds, Calibration, Candidate, Channels, Clip, Detrend, EncoderUnwrap,
    Found, Gaps, Hysteresis, Labels, Outcome, PreprocessConfig, Preprocessor, Refined, RevolutionAt, RevolutionCounter,
    RunMeta, Scale, Scanner, Segment, Spurious, ANGLE_EPS_DEG,
};
use crate::samples::{Sample, SampleSet};

/// Steps of the clock that give the sample interval.
const DT_STEPS: usize = 1024;
/// `dz` samples before the first passage scale, and between tries until it holds dips.
const LEVEL_FIRST: usize = 2048;
/// `dz` samples between updates of the passage scale.
const LEVEL_EVERY: usize = 8192;
/// Values kept for the passage scale.
const LEVEL_RESERVOIR: usize = 4096;
/// Passage spacings kept for the reference period without an encoder.
const SPACINGS: usize = 64;
/// The buffer is drained once this many samples before the oldest needed one have piled up.
const DRAIN_AT: usize = 1 << 15;

/// A block of raw samples, in time order: the channels of a recording (INTERFACES.md), all of
/// the same length. A block may hold any number of samples, and a stream any number of blocks.
/// `ax_g`, `ay_g` and `angle_deg` are each present in every block of a stream or in none.
#[derive(Debug, Clone, Copy)]
pub struct Block<'a> {
    /// DAQ times, s, strictly increasing across blocks.
    pub t_s: &'a [f64],
    /// Circumferential acceleration, g; `None` without that axis (its window values are NaN).
    pub ax_g: Option<&'a [f64]>,
    /// Lateral acceleration, g; `None` without that axis (its window values are NaN).
    pub ay_g: Option<&'a [f64]>,
    /// Radial acceleration, g.
    pub az_g: &'a [f64],
    /// Encoder angle, deg; `None` without an encoder (then for the whole stream).
    pub angle_deg: Option<&'a [f64]>,
}

impl<'a> Block<'a> {
    /// The samples `r` of a recording in memory; `None` when `r` lies outside it.
    pub fn of(rec: &'a Recording, r: std::ops::Range<usize>) -> Option<Block<'a>> {
        // Outer `None`: out of range; inner: the channel is absent.
        let part = |v: &'a Option<Vec<f64>>| v.as_ref().map_or(Some(None), |v| v.get(r.clone()).map(Some));
        let (t_s, az_g) = (rec.t_s.get(r.clone())?, rec.az_g.get(r.clone())?);
        Some(Block { t_s, az_g, ax_g: part(&rec.ax_g)?, ay_g: part(&rec.ay_g)?, angle_deg: part(&rec.angle_deg)? })
    }
}

/// What the online pre-processing yields, in revolution order: owned ([`Event`], the sample
/// boxed: it is large beside a skip), or borrowed ([`EventRef`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventOf<S> {
    /// A usable revolution, as batch's sample row.
    Sample(S),
    /// A revolution without a sample. `t_s` is its passage's coarse centre time, or NaN for a
    /// revolution lost without a passage (inside a segment or across a break).
    Skip {
        /// Revolution index.
        revolution: usize,
        /// Time, s, or NaN.
        t_s: f64,
        /// Why.
        reason: SkipReason,
    },
}

/// An event with its sample ([`OnlinePreprocessor::next_event`]).
pub type Event = EventOf<Box<Sample>>;
/// An event borrowed from the pre-processor until its next call
/// ([`OnlinePreprocessor::next_event_ref`]).
pub type EventRef<'a> = EventOf<&'a Sample>;

impl EventRef<'_> {
    /// The owned event.
    pub fn to_event(self) -> Event {
        match self {
            EventOf::Sample(s) => Event::Sample(Box::new(s.clone())),
            EventOf::Skip { revolution, t_s, reason } => Event::Skip { revolution, t_s, reason },
        }
    }
}

/// A queued event: a sample's row by its slot, or a skip.
type Queued = EventOf<usize>;

/// Errors of the online path; each names the sample (counted from the stream's first, 0-based)
/// or the setting.
#[derive(Debug, thiserror::Error)]
pub enum OnlineError {
    /// A setting is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A block's channels have different lengths.
    #[error("block starting at sample {start}: channel {channel} has {len} samples, t_s has {expected}")]
    BlockLength {
        /// First sample of the block.
        start: usize,
        /// The channel.
        channel: &'static str,
        /// Its length.
        len: usize,
        /// The time channel's length.
        expected: usize,
    },
    /// An axis or the encoder appeared or disappeared mid-stream.
    #[error("block starting at sample {start}: {channel} present in some blocks and not in others")]
    Presence {
        /// First sample of the block.
        start: usize,
        /// The channel.
        channel: &'static str,
    },
    /// A time is non-finite.
    #[error("sample {index}: non-finite time {value}")]
    NonFiniteTime {
        /// The sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Time does not increase.
    #[error("sample {index}: time not increasing ({prev} s then {next} s)")]
    TimeNotIncreasing {
        /// The sample.
        index: usize,
        /// The previous time.
        prev: f64,
        /// This one.
        next: f64,
    },
    /// The filter could not be designed at the stream's sample rate.
    #[error("low-pass filter at the stream's sample rate: {0}")]
    Filter(#[from] DspError),
    /// A given calibration that cannot be used.
    #[error("calibration: {what}")]
    Calibration {
        /// What is wrong.
        what: String,
    },
    /// The model could not predict.
    #[error("model: {0}")]
    Model(#[from] LearnError),
}

/// The samples kept: raw channels, the unwrapped and rolled encoder angle, the forward-filtered
/// and the zero-phase-filtered axes. Index `i` of each vector is stream sample `base + i`.
#[derive(Debug, Default)]
struct Buffer {
    base: usize,
    t: Vec<f64>,
    raw: [Vec<f64>; 3],
    angle: Vec<f64>,
    unwrapped: Vec<f64>,
    theta: Vec<f64>,
    fwd: [Vec<f64>; 3],
    zp: [Vec<f64>; 3],
    /// The zero-phase az less its moving mean (passages.rs).
    dz: Vec<f64>,
}

impl Buffer {
    /// The zero-phase channels, and the rolled angle with an encoder.
    fn channels(&self, encoder: bool) -> Channels<'_> {
        let [fx, fy, fz] = &self.zp;
        Channels { t: &self.t, fx, fy, fz, theta: encoder.then_some(&self.theta[..]) }
    }

    /// Forget the samples before `keep_from` (moved in place: no allocation).
    fn drain_to(&mut self, keep_from: usize) {
        let k = keep_from.saturating_sub(self.base).min(self.t.len());
        if k == 0 {
            return;
        }
        let all = [&mut self.t, &mut self.angle, &mut self.unwrapped, &mut self.theta, &mut self.dz];
        for v in all {
            v.drain(..k.min(v.len()));
        }
        for v in self.raw.iter_mut().chain(self.fwd.iter_mut()).chain(self.zp.iter_mut()) {
            v.drain(..k.min(v.len()));
        }
        self.base += k;
    }
}

/// A segment: a stretch of finite samples without a gap, `[a, b)` in stream indices.
#[derive(Debug, Clone, Copy, Default)]
struct OSeg {
    id: usize,
    a: usize,
    /// End, once the segment has closed.
    b: Option<usize>,
    left: Bound,
    /// What lies beyond its end, once known (the next kept segment's left bound, or the end).
    right: Option<Bound>,
    /// Unwrapped encoder angle at the segment's first sample.
    theta_a: f64,
    /// Time of the segment's first sample, s.
    t_a: f64,
    /// Time of its last sample, s, once it has closed.
    t_end: f64,
    /// A passage was still open at the segment's end (an edge if the recording ends there);
    /// `Some(true)` until the right bound is known.
    cut_open: Option<bool>,
}

/// The running estimates of the [`Calibration`]'s quantities (unused when one is given).
#[derive(Debug, Default)]
struct Running {
    /// An evenly strided reservoir of the `dz` so far, every `2^halvings`-th: the passage scale's.
    reservoir: Vec<f64>,
    halvings: u32,
    dz_count: usize,
    level_scratch: Vec<f64>,
    /// Net rolled angle and time over the closed kept segments: the encoder's mean rate.
    enc_net: f64,
    enc_time: f64,
    /// The last passage spacings and their median: the reference period without an encoder.
    spacings: VecDeque<f64>,
    spacing_scratch: Vec<f64>,
    median_spacing: Option<f64>,
}

impl Running {
    /// The next `dz`: into the reservoir on the stride (which doubles as the reservoir fills,
    /// keeping every other value). Whether the scale is due (`first`: none holds yet).
    fn push_dz(&mut self, d: f64, first: bool) -> bool {
        let on_stride = |r: &Running| r.dz_count.is_multiple_of(1 << r.halvings);
        if on_stride(self) && self.reservoir.len() == LEVEL_RESERVOIR {
            let mut j = 0;
            self.reservoir.retain(|_| {
                j += 1;
                j % 2 == 1
            });
            self.halvings += 1;
        }
        if on_stride(self) {
            self.reservoir.push(d);
        }
        self.dz_count += 1;
        let every = if first { LEVEL_FIRST } else { LEVEL_EVERY };
        self.dz_count >= LEVEL_FIRST && self.dz_count.is_multiple_of(every)
    }
}

/// The online pre-processing of one stream (one run): blocks in, [`Event`]s out.
#[derive(Debug)]
pub struct OnlinePreprocessor {
    cfg: CheckedConfig,
    meta: RunMeta,
    run: String,
    stream: Stream,
    buf: Buffer,
    // The calibration in force: given, or running values.
    /// The per-revolution steps, with `dt` and the filter once known.
    pre: Option<Preprocessor>,
    given: Option<Calibration>,
    running: Running,
    dir: Option<f64>,
    scale: Option<Scale>,
    // Each step's own state.
    filter: Filter,
    raw: Raw,
    segments: Segments,
    encoder: Unwrapped,
    passages: Passages,
    revolutions: Revolutions,
    out: Output,
    /// Scratch of step 5.
    vz: Vec<f64>,
}

/// The stream's shape as its first block gives it, and how far it has come.
#[derive(Debug, Default)]
struct Stream {
    /// Which of `ax_g`, `ay_g`, `az_g` (always) and `angle_deg` the stream carries, set by its
    /// first block.
    channels: Option<[bool; 4]>,
    n_in: usize,
    last_t: Option<f64>,
    /// Time gaps seen so far.
    gaps: Gaps,
    finished: bool,
}

impl Stream {
    /// Which axes the stream carries (all three until the first block says).
    fn present(&self) -> [bool; 3] {
        self.channels.map_or([true; 3], |c| [c[0], c[1], c[2]])
    }

    /// Whether the stream carries an encoder.
    fn encoder(&self) -> bool {
        self.channels.is_some_and(|c| c[3])
    }
}

/// Step 2, the zero-phase filter: the forward pass's state per axis, the backward pass's margin,
/// and how far each pass has come (stream indices).
#[derive(Debug, Default)]
struct Filter {
    zi: Vec<[f64; 2]>,
    padlen: usize,
    margin: usize,
    fstate: [Vec<[f64; 2]>; 3],
    fwd_done: usize,
    zp_done: usize,
    scratch: Vec<f64>,
    bstate: Vec<[f64; 2]>,
    tmp: Vec<f64>,
}

/// Step 1: the raw scan (batch's [`Scanner`]) and the clipped runs that count.
#[derive(Debug)]
struct Raw {
    scanner: Scanner<f64>,
    /// The scanner's clipped runs, until judged (scratch).
    pending: Vec<Clip<f64>>,
    /// Sorted, merged clipped runs (stream indices).
    clips: Vec<(usize, usize)>,
}

/// Step 1's segments: the running one, the closed ones still referred to, their bounds.
#[derive(Debug, Default)]
struct Segments {
    /// The running segment, once the scanner's stretch is long enough to filter.
    seg: Option<OSeg>,
    seg_count: usize,
    /// Closed kept segments still referred to (the last one's right bound may be unknown).
    segs: VecDeque<OSeg>,
    bounds: Bounds,
}

impl Segments {
    /// The segment `id`, and whether it is still running (`open`).
    fn find(&self, id: usize) -> Option<(OSeg, bool)> {
        if let Some(s) = self.seg.filter(|s| s.id == id) {
            return Some((s, true));
        }
        self.segs.iter().find(|s| s.id == id).map(|s| (*s, false))
    }
}

/// Step 4's encoder unwrap, and how far the rolled angle is written.
#[derive(Debug, Default)]
struct Unwrapped {
    unwrap: EncoderUnwrap<f64>,
    theta_done: usize,
}

/// Step 3: `dz` (the moving mean), the passage hysteresis and the spurious-passage test.
#[derive(Debug, Default)]
struct Passages {
    detrend: Detrend,
    /// `dz` is known up to here (exclusive): the zero-phase mark once a segment's first 0.2 s
    /// are in.
    dz_done: usize,
    scan_pos: usize,
    hysteresis: Option<Hysteresis>,
    /// Passages found by one scan (scratch).
    found: Vec<(usize, f64, usize)>,
    spurious: Spurious,
    /// Segment and centre time of the last passage found (spurious or not).
    last_passage: Option<(usize, f64)>,
}

/// Step 4's revolutions: those pending in order, the last one finished, the counter.
#[derive(Debug, Default)]
struct Revolutions {
    queue: VecDeque<Candidate>,
    prev: Option<Candidate>,
    /// From the first passage accepted, with the reference period then.
    counter: Option<RevolutionCounter>,
}

/// The events not yet taken; a sample's row sits in `rows`, reused: `free` ones, and the one lent
/// out last.
#[derive(Debug, Default)]
struct Output {
    events: VecDeque<Queued>,
    rows: Vec<Sample>,
    free: Vec<usize>,
    lent: Option<usize>,
    /// Incomplete revolutions at the ends.
    edge: usize,
}

impl OnlinePreprocessor {
    /// A new stream pre-processed with `cfg` (validated here); `meta` names the run and gives
    /// its nominal speed and load for the sample rows.
    pub fn new(cfg: &PreprocessConfig, meta: RunMeta) -> Result<OnlinePreprocessor, OnlineError> {
        let checked = cfg.check()?;
        let run = if meta.run.is_empty() { "stream".to_string() } else { meta.run.clone() };
        let raw = Raw { scanner: scanner(cfg, f64::NAN), pending: Vec::new(), clips: Vec::new() };
        Ok(OnlinePreprocessor {
            cfg: checked,
            meta,
            run,
            stream: Stream::default(),
            buf: Buffer::default(),
            pre: None,
            given: None,
            running: Running::default(),
            dir: None,
            scale: None,
            filter: Filter::default(),
            raw,
            segments: Segments::default(),
            encoder: Unwrapped::default(),
            passages: Passages::default(),
            revolutions: Revolutions::default(),
            out: Output::default(),
            vz: Vec::new(),
        })
    }

    /// A new stream pre-processed with `cfg` and a given calibration instead of running
    /// estimates: with batch's ([`Extraction::calibration`]), online gives batch's samples
    /// (module docs).
    ///
    /// [`Extraction::calibration`]: crate::revolution::Extraction::calibration
    pub fn with_calibration(
        cfg: &PreprocessConfig,
        meta: RunMeta,
        calibration: Calibration,
    ) -> Result<OnlinePreprocessor, OnlineError> {
        let cal = calibration;
        if !(cal.dt.is_finite() && cal.dt > 0.0) || cal.sos.is_empty() || !cal.period_ref_s.is_finite() {
            let what = format!("dt {} s, {} filter sections, period {} s", cal.dt, cal.sos.len(), cal.period_ref_s);
            return Err(OnlineError::Calibration { what });
        }
        let mut on = OnlinePreprocessor::new(cfg, meta)?;
        on.scale = cal.scale.has_dips().then_some(cal.scale);
        on.dir = cal.encoder_dir;
        on.given = Some(cal);
        Ok(on)
    }

    /// The backward pass's margin, samples (0 until the filter is designed).
    pub fn margin(&self) -> usize {
        self.filter.margin
    }

    /// The calibration in force: the one given, else the running values so far (`None` before
    /// the first 1024 steps are in).
    pub fn calibration(&self) -> Option<Calibration> {
        if let Some(c) = &self.given {
            return Some(c.clone());
        }
        let cal = self.pre.as_ref()?.calibration();
        Some(Calibration {
            scale: self.scale.unwrap_or(Scale { dip_g: f64::NAN, spread_g: f64::NAN }),
            period_ref_s: self.period_ref(),
            encoder_dir: self.dir,
            clip_extremes: Some(self.raw.scanner.clip.extremes()),
            ..cal.clone()
        })
    }

    /// Incomplete revolutions at the stream's start (and, after [`OnlinePreprocessor::finish`],
    /// end): neither samples nor skips, as batch's `edge`.
    pub fn edge(&self) -> usize {
        self.out.edge
    }

    /// Samples fed so far.
    pub fn samples_fed(&self) -> usize {
        self.stream.n_in
    }

    /// The time gaps seen so far, as batch reports them ([`Extraction::gaps`]); steps before
    /// the sample interval settles (the first 2 revolutions' worth of samples) are not judged.
    ///
    /// [`Extraction::gaps`]: crate::revolution::Extraction::gaps
    pub fn gaps(&self) -> Gaps {
        self.stream.gaps
    }

    /// Feed a block; the events it completes can then be taken with
    /// [`OnlinePreprocessor::next_event`]. Errors name the sample at fault; after an error the
    /// stream is left as it was before the block's first bad sample (the samples before it are in).
    pub fn push(&mut self, block: &Block) -> Result<(), OnlineError> {
        const NAMES: [&str; 4] = ["ax_g", "ay_g", "az_g", "angle_deg"];
        let (n, start) = (block.t_s.len(), self.stream.n_in);
        let channels = [block.ax_g, block.ay_g, Some(block.az_g), block.angle_deg];
        for (k, v) in channels.iter().enumerate() {
            if let Some(len) = v.map(<[f64]>::len).filter(|&len| len != n) {
                return Err(OnlineError::BlockLength { start, channel: NAMES[k], len, expected: n });
            }
        }
        if n == 0 {
            return Ok(());
        }
        let has = channels.map(|v| v.is_some());
        let known = *self.stream.channels.get_or_insert(has);
        if let Some(k) = (0..4).find(|&k| known[k] != has[k]) {
            return Err(OnlineError::Presence { start, channel: NAMES[k] });
        }
        if self.stream.finished {
            return Ok(());
        }
        // Take the samples up to the first bad time (as a recording is checked), then fail
        // naming it.
        let t = block.t_s;
        let finite = first_where(t, |v| !v.is_finite()).unwrap_or(n);
        let back = self.stream.last_t.is_some_and(|p| t[0] <= p);
        let take = if back { 0 } else { first_step_down(&t[..finite]).unwrap_or(finite) };
        let bad = t.get(take).map(|&next| match take.checked_sub(1).map(|j| t[j]).or(self.stream.last_t) {
            Some(prev) if next.is_finite() => OnlineError::TimeNotIncreasing { index: start + take, prev, next },
            _ => OnlineError::NonFiniteTime { index: start + take, value: next },
        });
        if let Some(j) = take.checked_sub(1) {
            self.stream.last_t = Some(t[j]);
        }
        self.buf.t.extend_from_slice(&block.t_s[..take]);
        // An absent axis keeps an empty raw vector.
        let Buffer { raw: [x, y, z], angle, .. } = &mut self.buf;
        for (v, to) in channels.iter().zip([x, y, z, angle]) {
            to.extend_from_slice(v.map_or(&[][..], |v| &v[..take]));
        }
        let from = self.stream.n_in;
        self.stream.n_in += take;
        self.advance(from, false)?;
        match bad {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The end of the stream: close the last segment (batch's odd extension) and yield what
    /// remains. Further blocks are ignored.
    pub fn finish(&mut self) -> Result<(), OnlineError> {
        if self.stream.finished {
            return Ok(());
        }
        self.advance(self.stream.n_in, true)?;
        self.stream.finished = true;
        Ok(())
    }

    /// The next completed event, in revolution order.
    pub fn next_event(&mut self) -> Option<Event> {
        self.next_event_ref().map(EventRef::to_event)
    }

    /// The next completed event, borrowed until the next call: no allocation (the sample's row
    /// is reused for a later revolution).
    pub fn next_event_ref(&mut self) -> Option<EventRef<'_>> {
        if let Some(k) = self.out.lent.take() {
            self.out.free.push(k);
        }
        Some(match self.out.events.pop_front()? {
            Queued::Sample(k) => {
                self.out.lent = Some(k);
                EventRef::Sample(&self.out.rows[k])
            }
            Queued::Skip { revolution, t_s, reason } => EventRef::Skip { revolution, t_s, reason },
        })
    }

    /// Design the filter once the first steps are in (or at the end), then run every sample
    /// from `from` through the steps.
    fn advance(&mut self, from: usize, end: bool) -> Result<(), OnlineError> {
        let mut from = from;
        if self.pre.is_none() {
            let cal = match &self.given {
                Some(cal) => cal.clone(),
                None => {
                    let n = self.buf.t.len();
                    if (n < DT_STEPS + 1 && !end) || n < 3 {
                        return Ok(());
                    }
                    let dt = median_step(&self.buf.t[..n.min(DT_STEPS + 1)]);
                    let sos = dsp::butter_lowpass_sos(self.cfg.filter_order, self.cfg.cutoff_hz, 1.0 / dt)?;
                    let scale = Scale { dip_g: f64::NAN, spread_g: f64::NAN };
                    Calibration { dt, sos, scale, period_ref_s: f64::NAN, encoder_dir: None, clip_extremes: None }
                }
            };
            self.filter.zi = dsp::sosfilt_zi(&cal.sos);
            self.filter.padlen = dsp::padlen(&cal.sos);
            self.filter.margin = dsp::margin(&cal.sos);
            self.passages.detrend = detrend(window_samples(cal.dt));
            self.raw.scanner.set_gap_dt(cal.dt * self.cfg.gap_factor);
            self.pre = Some(Preprocessor::new(self.cfg.clone(), cal));
            from = self.buf.base;
        }
        // Every per-sample vector as long as the raw ones (filled in by the steps); an absent
        // axis's filtered values stay NaN, so its window values are NaN.
        let n = self.buf.t.len();
        for v in [&mut self.buf.unwrapped, &mut self.buf.theta] {
            v.resize(n, 0.0);
        }
        let present = self.stream.present();
        for (c, (f, z)) in self.buf.fwd.iter_mut().zip(self.buf.zp.iter_mut()).enumerate() {
            let fill = if present[c] { 0.0 } else { f64::NAN };
            f.resize(n, fill);
            z.resize(n, fill);
        }
        self.buf.dz.resize(n, f64::NAN);
        for i in from..self.stream.n_in {
            self.ingest(i)?;
        }
        self.flush_forward(self.stream.n_in);
        if end {
            let Raw { scanner, pending, .. } = &mut self.raw;
            scanner.finish(self.stream.n_in, |c| pending.push(c));
            self.take_clips();
            self.close_segment(self.stream.n_in)?;
            let tail = self.segments.bounds.tail();
            self.resolve_right(tail);
        } else {
            // The backward pass over the forward outputs not yet final, but the last `margin`.
            let target = self.filter.fwd_done.saturating_sub(self.filter.margin);
            if self.segments.seg.is_some() && target > self.filter.zp_done {
                self.backward(self.filter.zp_done, target, None)?;
            }
        }
        self.process();
        self.prune();
        Ok(())
    }

    fn dt(&self) -> f64 {
        self.pre.as_ref().map_or(f64::NAN, |p| p.calibration().dt)
    }

    /// One raw sample through segmentation, clipping (batch's [`Scanner`]), the encoder
    /// unwrap ([`EncoderUnwrap`]) and the forward pass.
    fn ingest(&mut self, i: usize) -> Result<(), OnlineError> {
        let k = i - self.buf.base;
        // An absent axis reads as az once more, as in batch: validity and clipping are the
        // present axes'.
        let z = self.buf.raw[2][k];
        let x = [self.buf.raw[0].get(k).copied().unwrap_or(z), self.buf.raw[1].get(k).copied().unwrap_or(z), z];
        let ang = self.buf.angle.get(k).copied();
        let ok = x.iter().all(|v| v.is_finite()) && ang.is_none_or(f64::is_finite);
        let dt = if k > 0 { self.buf.t[k] - self.buf.t[k - 1] } else { f64::NAN };
        if k > 0 {
            self.stream.gaps.step(dt, self.dt() * self.cfg.gap_factor);
        }
        let Raw { scanner, pending, .. } = &mut self.raw;
        let (ended, invalid) = scanner.push(i, dt, x, ok, |c| pending.push(c));
        self.take_clips();
        if ended.is_some() {
            self.close_segment(i)?;
        }
        if invalid {
            self.segments.bounds.invalid();
            return Ok(());
        }
        // The scanner's running stretch: a segment once it is long enough to filter.
        let Some(a) = self.raw.scanner.start() else { return Ok(()) };
        if let Some(v) = ang {
            self.buf.unwrapped[k] = if i > a { self.encoder.unwrap.push(v) } else { self.encoder.unwrap.start(v) };
        }
        if self.segments.seg.is_none() && i + 1 - a == self.filter.padlen + 1 {
            self.keep_segment(a)?;
        }
        // A kept segment's forward pass runs over whole stretches (`flush_forward`).
        Ok(())
    }

    /// The clipped runs the scanner found: those that count (by the calibration's extremes, or
    /// each axis's so far) join the sorted, merged runs.
    fn take_clips(&mut self) {
        if !self.raw.pending.is_empty() {
            let extremes = self.clip_extremes();
            for c in self.raw.pending.drain(..) {
                insert_clip(c, &mut self.raw.clips, &extremes);
            }
        }
    }

    /// The extremes that decide whether a run of identical values is clipping: the
    /// calibration's, else each axis's so far (batch: over the whole recording).
    fn clip_extremes(&self) -> [(f64, f64); 3] {
        self.pre
            .as_ref()
            .and_then(|p| p.calibration().clip_extremes)
            .unwrap_or_else(|| self.raw.scanner.clip.extremes())
    }

    /// The running stretch from `a` has reached `padlen + 1` samples: it is a segment (batch
    /// keeps runs of at least that length), its left bound is known, and so is the previous
    /// one's right bound.
    fn keep_segment(&mut self, a: usize) -> Result<(), OnlineError> {
        let left = self.segments.bounds.keep();
        self.resolve_right(left);
        let ka = a - self.buf.base;
        let (id, theta_a, t_a) = (self.segments.seg_count, self.buf.unwrapped[ka], self.buf.t[ka]);
        let s = OSeg { id, a, left, theta_a, t_a, t_end: f64::NAN, ..OSeg::default() };
        self.segments.seg_count += 1;
        self.segments.seg = Some(s);
        let head_end = ka + self.filter.padlen + 1;
        let present = self.stream.present();
        let Some(pre) = self.pre.as_ref() else { return Ok(()) };
        for c in (0..3).filter(|&c| present[c]) {
            let head = &self.buf.raw[c][ka..head_end];
            self.filter.fstate[c] = dsp::forward_state_at_start(&pre.calibration().sos, head)?;
        }
        self.filter.fwd_done = s.a;
        self.filter.zp_done = s.a;
        self.passages.dz_done = s.a;
        self.passages.detrend.reset();
        self.encoder.theta_done = s.a;
        self.passages.scan_pos = s.a;
        self.passages.hysteresis = None;
        self.forward(s.a, s.a + self.filter.padlen + 1);
        Ok(())
    }

    /// The forward pass of the running kept segment up to `to` (exclusive).
    fn flush_forward(&mut self, to: usize) {
        if self.segments.seg.is_some() && self.filter.fwd_done < to {
            self.forward(self.filter.fwd_done, to);
        }
    }

    /// The forward pass over `[from, to)` (stream indices), continuing the segment's state.
    fn forward(&mut self, from: usize, to: usize) {
        let (a, b) = (from - self.buf.base, to - self.buf.base);
        let Some(pre) = self.pre.as_ref() else { return };
        let sos = &pre.calibration().sos;
        let present = self.stream.present();
        for c in (0..3).filter(|&c| present[c]) {
            let (raw, fwd) = (&self.buf.raw[c], &mut self.buf.fwd[c]);
            fwd[a..b].copy_from_slice(&raw[a..b]);
            dsp::sosfilt_in_place(sos, &mut self.filter.fstate[c], &mut fwd[a..b]);
        }
        self.filter.fwd_done = to;
    }

    /// Zero-phase values for `[from, to)`: the backward pass over `[from, fwd_done)` from a cut
    /// (`end = None`), or from the segment's odd extension ending at `end`.
    fn backward(&mut self, from: usize, to: usize, end: Option<usize>) -> Result<(), OnlineError> {
        let base = self.buf.base;
        let Some(pre) = self.pre.as_ref() else { return Ok(()) };
        let sos = &pre.calibration().sos;
        let stop = end.unwrap_or(self.filter.fwd_done);
        let (a, e, z) = (from - base, stop - base, to - base);
        let present = self.stream.present();
        for c in (0..3).filter(|&c| present[c]) {
            self.filter.tmp.clear();
            self.filter.tmp.extend_from_slice(&self.buf.fwd[c][a..e]);
            let start = match end {
                None => BackwardStart::Cut,
                Some(_) => {
                    let tail = &self.buf.raw[c][e - self.filter.padlen - 1..e];
                    BackwardStart::End { raw_tail: tail, state: &self.filter.fstate[c] }
                }
            };
            dsp::sosfilt_backward(
                sos,
                &self.filter.zi,
                &mut self.filter.tmp,
                start,
                &mut self.filter.scratch,
                &mut self.filter.bstate,
            )?;
            self.buf.zp[c][a..z].copy_from_slice(&self.filter.tmp[..z - a]);
        }
        let mut detrend = std::mem::take(&mut self.passages.detrend);
        for i in from..to {
            detrend.push(self.buf.zp[2][i - base], |d| self.take_dz(d));
        }
        self.passages.detrend = detrend;
        self.filter.zp_done = to;
        self.fill_theta();
        self.scan();
        Ok(())
    }

    /// The next `dz` of the running segment: stored, and every `stride`-th into the scale's
    /// reservoir.
    fn take_dz(&mut self, d: f64) {
        let i = self.passages.dz_done;
        self.buf.dz[i - self.buf.base] = d;
        self.passages.dz_done = i + 1;
        if self.given.is_none() && self.running.push_dz(d, self.scale.is_none()) {
            self.update_scale();
        }
    }

    fn update_scale(&mut self) {
        self.running.level_scratch.clear();
        self.running.level_scratch.extend_from_slice(&self.running.reservoir);
        let s = Scale::of(&mut self.running.level_scratch);
        self.scale = s.has_dips().then_some(s);
    }

    /// The rolled encoder angle up to the zero-phase mark, once the direction is known.
    fn fill_theta(&mut self) {
        let Some(s) = self.segments.seg.filter(|_| self.stream.encoder()) else { return };
        let base = self.buf.base;
        // The direction once the segment has turned half a revolution (or has closed).
        let net = self.buf.unwrapped[self.filter.fwd_done - 1 - base] - s.theta_a;
        let Some(dir) = self.dir.or((net.abs() >= 180.0).then(|| net.signum())) else { return };
        self.dir = Some(dir);
        let to = self.filter.fwd_done;
        for i in self.encoder.theta_done.max(s.a)..to {
            self.buf.theta[i - base] = dir * self.buf.unwrapped[i - base];
        }
        self.encoder.theta_done = to;
    }

    /// Passages in the zero-phase az from the scan mark to the zero-phase mark (batch's
    /// hysteresis), once the passage scale (and, with an encoder, the direction) is known.
    fn scan(&mut self) {
        let Some(scale) = self.scale else { return };
        if self.stream.encoder() && self.dir.is_none() {
            return;
        }
        let Some(s) = self.segments.seg else { return };
        let mut p = self.passages.hysteresis.take().unwrap_or_else(|| Hysteresis::new(&scale));
        p.retune(&scale);
        let base = self.buf.base;
        let mut found = std::mem::take(&mut self.passages.found);
        p.scan(
            self.passages.scan_pos.max(s.a)..self.passages.dz_done,
            &self.buf.zp[2],
            &self.buf.dz,
            base,
            |r0, _, d, at| found.push((r0, d, at)),
        );
        for &(r0, d, at) in &found {
            self.passage(s, r0, d, at);
        }
        found.clear();
        self.passages.found = found;
        self.passages.hysteresis = Some(p);
        self.passages.scan_pos = self.passages.dz_done;
        self.settle_tentative();
    }

    /// Accept the tentative passage as soon as no later passage can lie within half a
    /// revolution of it, rather than when the next passage comes (half a revolution sooner).
    /// Batch's spurious test compares each passage with the last one kept only, so the outcome
    /// is the same. A later passage's minimum lies at or after the open passage's minimum so
    /// far, else after the last sample scanned; the rolled angle does not decrease.
    fn settle_tentative(&mut self) {
        let Some(t) = self.passages.spurious.tentative else { return };
        if self.passages.scan_pos == 0 || self.segments.seg.is_none_or(|s| s.id != t.seg) {
            return;
        }
        let open = self.passages.hysteresis.and_then(|h| h.open);
        let earliest = open.map_or(self.passages.scan_pos - 1, |(_, _, at)| at);
        let k = earliest - self.buf.base;
        let here = Candidate::new(t.seg, earliest, self.buf.t[k], self.buf.theta[k], f64::NAN);
        let revs = t.revs_to(&here, self.stream.encoder(), self.spurious_period(&t));
        if let Some(t) = self.passages.spurious.settle(revs) {
            self.accept(t);
        }
    }

    /// A complete passage `[r0, ..)` of segment `s` (not open at its end) with its minimum
    /// `depth` at `at`.
    fn passage(&mut self, s: OSeg, r0: usize, depth: f64, at: usize) {
        match Found::of(r0 == s.a, false, s.left, Bound::End) {
            Found::Edge => {
                self.out.edge += 1;
                return;
            }
            Found::Lost => return,
            Found::Revolution => {}
        }
        let k = at - self.buf.base;
        let cand = Candidate::new(s.id, at, self.buf.t[k], self.buf.theta[k], depth);
        let t_c = cand.t_at_c;
        // Spacing of successive passages (before dropping spurious ones, as batch).
        if let Some((_, t_p)) = self.passages.last_passage.filter(|p| p.0 == cand.seg) {
            if self.running.spacings.len() == SPACINGS {
                self.running.spacings.pop_front();
            }
            self.running.spacings.push_back(t_c - t_p);
            self.running.spacing_scratch.clear();
            self.running.spacing_scratch.extend(self.running.spacings.iter().copied());
            self.running.median_spacing = Some(median_of(&mut self.running.spacing_scratch));
        }
        self.passages.last_passage = Some((cand.seg, t_c));
        let encoder = self.stream.encoder();
        let period = self.passages.spurious.tentative.map_or(f64::NAN, |last| self.spurious_period(&last));
        if let Some(last) = self.passages.spurious.push(cand, |a, b| a.revs_to(b, encoder, period)) {
            self.accept(last);
        }
    }

    fn period_ref(&self) -> f64 {
        if let Some(c) = &self.given {
            return c.period_ref_s;
        }
        if !self.stream.encoder() {
            return self.running.median_spacing.unwrap_or(f64::NAN);
        }
        // The encoder's mean rate over the kept segments so far.
        let (mut net, mut time) = (self.running.enc_net, self.running.enc_time);
        if let Some(s) = self.segments.seg {
            let last = self.filter.fwd_done - 1 - self.buf.base;
            net += (self.buf.unwrapped[last] - s.theta_a).abs();
            time += self.buf.t[last] - s.t_a;
        }
        360.0 / (net / time)
    }

    /// The period of the half-revolution test of spurious passages after `a` without an encoder,
    /// as batch: the counter's ([`RevolutionCounter::spurious_period`]), which follows a speed
    /// change, from the reference period before the first passage is accepted.
    fn spurious_period(&self, a: &Candidate) -> f64 {
        let first = || RevolutionCounter::new(self.stream.encoder(), self.period_ref());
        self.revolutions.counter.unwrap_or_else(first).spurious_period(a)
    }

    /// A passage that is not spurious: its revolution step (batch's [`RevolutionCounter`]), and
    /// without an encoder the previous candidate's period (which needs this step).
    fn accept(&mut self, mut cand: Candidate) {
        let enc = self.stream.encoder();
        if self.revolutions.counter.is_none() {
            self.revolutions.counter = Some(RevolutionCounter::new(enc, self.period_ref()));
        }
        let Some(counter) = self.revolutions.counter.as_mut() else { return };
        counter.accept(&mut cand);
        if !enc {
            self.settle_last_period(cand.back);
        }
        self.revolutions.queue.push_back(cand);
    }

    /// Without an encoder: the period of the last queued candidate ([`local_period`]), given the
    /// next one's spacing back to it (`next_back`, when that is one revolution).
    fn settle_last_period(&mut self, next_back: Option<f64>) {
        // Batch's fallback: the last single-revolution spacing so far (which the next
        // candidate's own step has not changed unless it is one revolution on).
        let fallback = match &self.revolutions.counter {
            Some(c) => c.local,
            None => self.period_ref(),
        };
        let Some(last) = self.revolutions.queue.back_mut() else { return };
        if last.period_s.is_nan() {
            last.period_s = local_period(last.back, next_back, fallback);
        }
    }

    /// Close the running segment at `end` (exclusive): batch's odd extension for the rest of its
    /// zero-phase values, its last passages, its encoder totals.
    fn close_segment(&mut self, end: usize) -> Result<(), OnlineError> {
        let Some(mut s) = self.segments.seg else { return Ok(()) };
        self.flush_forward(end);
        let base = self.buf.base;
        if self.stream.encoder() {
            let net = self.buf.unwrapped[end - 1 - base] - s.theta_a;
            if self.dir.is_none() && net != 0.0 {
                self.dir = Some(net.signum());
            }
            self.running.enc_net += net;
            self.running.enc_time += self.buf.t[end - 1 - base] - s.t_a;
        }
        self.fill_theta();
        if end > self.filter.zp_done {
            self.backward(self.filter.zp_done, end, Some(end))?;
        }
        let mut detrend = std::mem::take(&mut self.passages.detrend);
        detrend.flush(|d| self.take_dz(d));
        self.passages.detrend = detrend;
        self.scan();
        if self.scale.is_none() && self.given.is_none() && !self.running.reservoir.is_empty() {
            // A short stream: the scale from what there is.
            self.update_scale();
            self.passages.scan_pos = s.a;
            self.passages.hysteresis = None;
            self.scan();
        }
        s.b = Some(end);
        s.t_end = self.buf.t[end - 1 - base];
        // A passage still open: what it is depends on what lies beyond (`resolve_right`).
        s.cut_open = self.passages.hysteresis.take().and_then(|h| h.open).map(|(r0, _, _)| r0 == s.a);
        if let Some(t) = self.passages.spurious.tentative.take() {
            self.accept(t);
        }
        if !self.stream.encoder() {
            self.settle_last_period(None);
        }
        self.segments.segs.push_back(s);
        self.segments.seg = None;
        Ok(())
    }

    /// The right bound of the last closed segment is now known.
    fn resolve_right(&mut self, bound: Bound) {
        if let Some(s) = self.segments.segs.back_mut().filter(|s| s.right.is_none()) {
            s.right = Some(bound);
            // A passage open at its end (`cut_open`: whether it is cut at the start too).
            if let Some(cut_left) = s.cut_open.take() {
                if Found::of(cut_left, true, s.left, bound) == Found::Edge {
                    self.out.edge += 1;
                }
            }
        }
    }

    /// Whether candidate `k` of the queue can be refined now: its period is known and its span
    /// (and, with an encoder, its local period's quarter revolutions) is in, one sample short of
    /// the running segment's last, so that a complete span never ends where its samples do.
    fn ready(&mut self, pre: &Preprocessor, k: usize) -> Option<(OSeg, f64)> {
        let cand = *self.revolutions.queue.get(k)?;
        let (s, open) = self.segments.find(cand.seg)?;
        if !open && s.right.is_none() {
            return None;
        }
        let (base, dt, zp_done) = (self.buf.base, self.dt(), self.filter.zp_done);
        let period = if self.stream.encoder() {
            let period_ref = self.period_ref();
            if open {
                // The right half-span's end, searched on from where the last call stopped.
                let tc = self.buf.theta[cand.c - base];
                let mut j = cand.searched;
                while j < zp_done && self.buf.theta[j - base] - tc < 180.0 - ANGLE_EPS_DEG {
                    j += 1;
                }
                self.revolutions.queue[k].searched = j;
                if cand.c + encoder_quarter(period_ref, dt) >= zp_done || j + 1 >= zp_done {
                    return None;
                }
            }
            let seg = self.local_segment(&s);
            local_period_encoder(&self.buf.theta, &self.buf.t, cand.c - base, (seg.a, seg.b), dt, period_ref)
        } else {
            Some(cand.period_s).filter(|p| !p.is_nan())?
        };
        if open {
            let seg = Segment { b: zp_done - 1 - base, ..self.local_segment(&s) };
            if pre.span(&self.buf.channels(self.stream.encoder()), cand.c - base, seg, period) == Err(Bound::Open) {
                return None;
            }
        }
        Some((s, period))
    }

    /// The local view of segment `s` for the steps (indices into the buffer).
    fn local_segment(&self, s: &OSeg) -> Segment {
        let base = self.buf.base;
        Segment {
            a: s.a.max(base) - base,
            b: s.b.unwrap_or(self.filter.zp_done) - base,
            left: s.left,
            right: s.right.unwrap_or(Bound::Open),
        }
    }

    /// Refine what can be refined, then finish the revolutions at the queue's front in order.
    fn process(&mut self) {
        let Some(pre) = self.pre.take() else { return };
        self.process_with(&pre);
        self.pre = Some(pre);
    }

    fn process_with(&mut self, pre: &Preprocessor) {
        // Refine.
        for k in 0..self.revolutions.queue.len() {
            if self.revolutions.queue[k].refined.is_some() {
                continue;
            }
            let Some((s, period)) = self.ready(pre, k) else { break };
            let base = self.buf.base;
            let cand = self.revolutions.queue[k];
            let seg = self.local_segment(&s);
            let ch = self.buf.channels(self.stream.encoder());
            let (clips, now, extremes) = (&self.raw.clips, self.stream.n_in.saturating_sub(1), self.clip_extremes());
            // A run that began in the span may still be running: it counts once it is long enough.
            let clipped = |lo: usize, hi: usize| {
                let (lo, hi) = (lo + base, hi + base);
                overlaps(clips, lo, hi)
                    || self.raw.scanner.clip.open_runs(now, extremes).any(|(a, b)| a <= hi && b >= lo)
            };
            let r = pre.refine(&ch, cand.c - base, seg, period, clipped, &mut self.vz);
            let r = r.map(|r| Refined { lo: r.lo + base, hi: r.hi + base, ..r });
            let c = &mut self.revolutions.queue[k];
            c.period_s = period;
            c.refined = Some(r);
        }
        // Finish in order.
        while let Some(front) = self.revolutions.queue.front().copied() {
            let Some(refined) = front.refined else { break };
            let enc = self.stream.encoder();
            let after = if enc {
                None
            } else {
                match self.revolutions.queue.get(1) {
                    Some(next) if next.seg == front.seg && next.refined.is_none() => break,
                    Some(next) => neighbour_rate(&front, next),
                    None => {
                        let more = self.passages.spurious.tentative.is_some_and(|t| t.seg == front.seg)
                            || self.segments.seg.is_some_and(|s| s.id == front.seg);
                        if more {
                            break;
                        }
                        None
                    }
                }
            };
            let before = match self.revolutions.prev {
                Some(p) if !enc => neighbour_rate(&p, &front),
                _ => None,
            };
            self.revolutions.queue.pop_front();
            let rev = self.index(&front);
            self.revolutions.prev = Some(Candidate { rev, ..front });
            match refined.and_then(|r| self.revolution(pre, &front, r, rev, (before, after))) {
                Ok(slot) => self.out.events.push_back(Queued::Sample(slot)),
                Err(Outcome::Edge) => self.out.edge += 1,
                Err(Outcome::Skip(reason)) => {
                    self.out.events.push_back(Queued::Skip { revolution: rev, t_s: front.t_at_c, reason })
                }
            }
        }
    }

    /// Steps 6-9 of a refined revolution into a free row: its slot.
    fn revolution(
        &mut self,
        pre: &Preprocessor,
        c: &Candidate,
        r: Refined,
        rev: usize,
        rates: (Option<f64>, Option<f64>),
    ) -> Result<usize, Outcome> {
        let base = self.buf.base;
        let (s, _) = self.segments.find(c.seg).ok_or(Outcome::Skip(SkipReason::NoPatch))?;
        let local = Refined { lo: r.lo - base, hi: r.hi - base, ..r };
        let rv = RevolutionAt { c: c.c - base, seg: self.local_segment(&s), rev, period_s: c.period_s, rates };
        let labels = Labels {
            run: &self.run,
            dataset: self.meta.dataset,
            vx_kmh: self.meta.vx_kmh.unwrap_or(f64::NAN),
            fz_n: self.meta.fz_n.unwrap_or(f64::NAN),
            mu: self.meta.mu,
            slip: None,
            fx_n: None,
        };
        let slot = self.out.free.pop().unwrap_or_else(|| {
            self.out.rows.push(Sample::default());
            self.out.rows.len() - 1
        });
        let ch = self.buf.channels(self.stream.encoder());
        let made = pre.revolution(&ch, &local, &rv, &labels, None, &mut self.out.rows[slot]);
        made.map(|_| slot).inspect_err(|_| self.out.free.push(slot))
    }

    /// The revolution index ([`RevolutionCounter::index`], as batch), with a skip event for each
    /// revolution lost before this one that counts.
    fn index(&mut self, me: &Candidate) -> usize {
        let Some(counter) = self.revolutions.counter.as_mut() else { return 0 };
        let (segs, events) = (&self.segments, &mut self.out.events);
        let between = |from: usize, to: usize| {
            let gap = segs.segs.iter().any(|s| s.id >= from && s.id < to && s.right == Some(Bound::Gap));
            let find = |id: usize| segs.find(id).map(|(s, _)| s);
            (gap, (find(from).map_or(f64::NAN, |s| s.t_end), find(to).map_or(f64::NAN, |s| s.t_a)))
        };
        counter
            .index(me, between, |revolution, r| events.push_back(Queued::Skip { revolution, t_s: f64::NAN, reason: r }))
    }

    /// Forget the samples no pending revolution can reach: those more than 1.5 reference
    /// periods before the oldest pending passage (a span reaches half a revolution back).
    fn prune(&mut self) {
        let Some(pre) = self.pre.as_ref() else { return };
        let dt = pre.calibration().dt;
        let p = self.period_ref();
        if !p.is_finite() {
            return;
        }
        let back = (1.5 * p / dt).ceil() as usize + 4;
        let front = self.revolutions.queue.front();
        let needed = [
            self.raw.scanner.start().filter(|_| self.segments.seg.is_none()),
            front.map(|f| f.c),
            front.and_then(|f| f.refined?.ok()).map(|r| r.lo),
            self.passages.spurious.tentative.map(|t| t.c),
            self.passages.hysteresis.and_then(|h| h.open).map(|o| o.0),
        ];
        let done = self.filter.zp_done.min(self.passages.scan_pos);
        let keep = needed.into_iter().flatten().fold(done, usize::min).saturating_sub(back);
        if keep >= self.buf.base + DRAIN_AT && keep - self.buf.base >= self.buf.t.len() / 2 {
            self.buf.drain_to(keep);
            let drop = self.raw.clips.partition_point(|r| r.1 < keep);
            self.raw.clips.drain(..drop);
        }
        // Closed segments no pending revolution refers to.
        let oldest = self.revolutions.prev.map_or(0, |p| p.seg);
        while self.segments.segs.len() > 1 && self.segments.segs.front().is_some_and(|s| s.id < oldest) {
            self.segments.segs.pop_front();
        }
    }
}

/// An online estimate of one revolution (issue 7): a row of `slipsense estimate`.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The run.
    pub run: String,
    /// Revolution index (batch's).
    pub revolution: usize,
    /// Patch-centre time, s (a skipped revolution: its passage's time, or NaN).
    pub t_s: f64,
    /// Wheel speed at the centre, rad/s (NaN when skipped).
    pub omega_rad_s: f64,
    /// Predicted slip ratio (NaN when skipped).
    pub slip_pred: f64,
    /// The regressor's spread (NaN for a model fitted without one).
    pub spread: f64,
    /// Empty for a normal estimate; why it lies outside the training domain
    /// ([`Estimator::domain_flag`]), or the reason of a skipped revolution (`skip:gap`, ...).
    pub flag: &'static str,
}

/// The online estimator: [`OnlinePreprocessor`] with the model's pre-processing settings, and
/// the model applied to each revolution's sample.
///
/// It owns its [`Estimator`] (moved in, or cloned by the caller): a stream runs for as long as
/// the estimator lives, often on its own thread, and a model file is small, so a borrow would
/// only tie the stream to the caller's scope.
#[derive(Debug)]
pub struct OnlineEstimator {
    model: Estimator,
    pre: OnlinePreprocessor,
    out: VecDeque<Estimate>,
}

impl OnlineEstimator {
    /// An estimator for one stream, named `stream`.
    pub fn new(model: Estimator) -> Result<OnlineEstimator, OnlineError> {
        OnlineEstimator::with_meta(model, RunMeta { run: "stream".to_string(), ..RunMeta::default() })
    }

    /// An estimator for the run `meta` names.
    pub fn with_meta(model: Estimator, meta: RunMeta) -> Result<OnlineEstimator, OnlineError> {
        let pre = OnlinePreprocessor::new(&model.preprocess, meta)?;
        Ok(OnlineEstimator { model, pre, out: VecDeque::new() })
    }

    /// The model applied.
    pub fn model(&self) -> &Estimator {
        &self.model
    }

    /// The pre-processing underneath (margin, calibration, edge count).
    pub fn preprocessor(&self) -> &OnlinePreprocessor {
        &self.pre
    }

    /// Feed a block; yields the estimates it completes, in revolution order.
    pub fn push(&mut self, block: &Block) -> Result<impl Iterator<Item = Estimate> + '_, OnlineError> {
        let pushed = self.pre.push(block);
        self.collect()?;
        pushed?;
        Ok(self.out.drain(..))
    }

    /// The end of the stream; yields the last estimates.
    pub fn finish(&mut self) -> Result<impl Iterator<Item = Estimate> + '_, OnlineError> {
        self.pre.finish()?;
        self.collect()?;
        Ok(self.out.drain(..))
    }

    fn collect(&mut self) -> Result<(), OnlineError> {
        while let Some(ev) = self.pre.next_event_ref() {
            let e = match ev {
                EventRef::Sample(s) => {
                    // One revolution's row, made with the model's own config (so not checked).
                    let one = SampleSet { rows: vec![s.clone()], preprocess: None, plan: None };
                    let raw = input_matrix(&one, &[0], self.model.inputs)?;
                    let (pred, spread) =
                        self.model.predict_raw_with_spread(&raw, &self.model.domain_distances(&one.rows))?;
                    let first = |v: Option<&Vec<f64>>| v.and_then(|v| v.first().copied()).unwrap_or(f64::NAN);
                    let (slip_pred, spread) = (first(Some(&pred)), first(spread.as_ref()));
                    let flag = self.model.domain_flag(s).unwrap_or("");
                    let (run, revolution, t_s, omega_rad_s) = (s.run.clone(), s.revolution, s.t_s, s.omega_rad_s);
                    Estimate { run, revolution, t_s, omega_rad_s, slip_pred, spread, flag }
                }
                EventRef::Skip { revolution, t_s, reason } => Estimate {
                    run: self.pre.run.clone(),
                    revolution,
                    t_s,
                    omega_rad_s: f64::NAN,
                    slip_pred: f64::NAN,
                    spread: f64::NAN,
                    flag: reason.flag(),
                },
            };
            self.out.push_back(e);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block<'a>(t: &'a [f64], az: &'a [f64]) -> Block<'a> {
        Block { t_s: t, ax_g: None, ay_g: None, az_g: az, angle_deg: None }
    }

    #[test]
    fn a_bad_time_stops_the_block_there_naming_the_first_fault() {
        let mut on = OnlinePreprocessor::new(&PreprocessConfig::default(), RunMeta::default()).unwrap();
        let z = [1.0; 6];
        on.push(&block(&[0.0, 0.1, 0.2], &z[..3])).unwrap();
        // A step down inside a block, after a non-finite time further on: the step is first.
        let e = on.push(&block(&[0.3, 0.4, 0.35, f64::NAN], &z[..4])).unwrap_err();
        assert!(matches!(e, OnlineError::TimeNotIncreasing { index: 5, prev, next } if prev == 0.4 && next == 0.35));
        assert_eq!(on.samples_fed(), 5);
        // Across blocks: the first time at or before the last one taken.
        let e = on.push(&block(&[0.4, 0.5], &z[..2])).unwrap_err();
        assert!(matches!(e, OnlineError::TimeNotIncreasing { index: 5, prev, .. } if prev == 0.4));
        let e = on.push(&block(&[0.5, f64::INFINITY, 0.7], &z[..3])).unwrap_err();
        assert!(matches!(e, OnlineError::NonFiniteTime { index: 6, .. }));
        assert_eq!(on.samples_fed(), 6);
        on.push(&block(&[0.6, 0.7], &z[..2])).unwrap();
        assert_eq!(on.samples_fed(), 8);
    }

    #[test]
    fn channels_keep_their_presence_and_length() {
        let mut on = OnlinePreprocessor::new(&PreprocessConfig::default(), RunMeta::default()).unwrap();
        let (t, z) = ([0.0, 0.1], [1.0, 1.0]);
        on.push(&block(&t, &z)).unwrap();
        let with_angle = Block { angle_deg: Some(&z), ..block(&[0.2, 0.3], &z) };
        let e = on.push(&with_angle).unwrap_err();
        assert!(matches!(e, OnlineError::Presence { start: 2, channel: "angle_deg" }));
        let short = block(&[0.2, 0.3], &z[..1]);
        assert!(matches!(on.push(&short).unwrap_err(), OnlineError::BlockLength { channel: "az_g", len: 1, .. }));
        assert_eq!(on.samples_fed(), 2);
    }
}
