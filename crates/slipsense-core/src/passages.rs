//! Steps 3 and 4 of pre-processing: the patch passages and the revolutions they mark, found
//! alike on both sensor chains (SIMULATOR.md, "Sensor chains and the rig as they are").
//!
//! A DC-coupled (MEMS) chain keeps az's level: about `Omega^2 r` away from the patch, about 0 in
//! it. An AC-coupled (IEPE) chain removes it: the level is a few g and the patch a dip to about
//! `-(1 - d) Omega^2 r` (`d` the share of a revolution spent in the patch), and after a change of
//! speed or slip the level settles with the coupling's time constant. On both, the patch dips by
//! about `Omega^2 r` below az's *local mean*, so passages are found on
//!
//! `dz = az - (the trailing moving mean of az over BASELINE_S)`,
//!
//! which is nearly the same signal on both chains: the mean follows the AC level as it settles
//! (an IEPE corner of 0.1-1 Hz has `tau` = 0.16-1.6 s) and a speed ramp, while a patch passage
//! (7-50 ms from 60 down to 10 km/h) moves it by only a few per cent of the dip.
//!
//! - **Scale** `S`: minus the 1 % quantile of `dz` over the recording (evenly strided samples),
//!   about the deepest dips' depth. It is refused (no passage) unless it exceeds
//!   [`SPREAD_RATIO`] times the median absolute deviation of `dz`: a stretch without dips has
//!   `S` about 3.5 times its noise's deviation, a stretch with them 20-100 times.
//! - **Passage**: entered below `-ENTER S`, left above `-EXIT S` (hysteresis). A dip as shallow
//!   as a third of the deepest one (Omega^2 r over a 40 -> 70 km/h programme) still enters.
//! - **Coarse centre**: the minimum of az itself (not of `dz`) in the passage, so that on a DC
//!   chain it is the same az minimum as the level rule before this one found.
//!
//! Batch and a stream both feed the filtered az through [`Detrend`] in sample order from each
//! segment's first sample, and scan with [`Hysteresis`], so they find the same passages. The
//! moving mean's window is the caller's storage ([`Detrend::new`]): `BASELINE_S / dt` values.
//!
//! The revolutions: passages closer than half a revolution to a deeper one are spurious; the
//! rest count revolutions ([`lost_steps`]), with the revolutions lost between them inside a
//! segment, across non-finite samples and across a time gap ([`gap_skips`]).

use crate::{Outcome, Real, SkipReason};

/// The moving mean's span, s.
pub const BASELINE_S: f64 = 0.2;
/// A passage enters below `-ENTER S` ...
pub const ENTER: f64 = 0.25;
/// ... and ends above `-EXIT S`.
pub const EXIT: f64 = 0.15;
/// The quantile of `dz` whose negative is the scale `S`.
const SCALE_QUANTILE: f64 = 0.01;
/// `S` must exceed this many median absolute deviations of `dz`.
pub const SPREAD_RATIO: f64 = 4.0;

/// The moving mean's length in samples at the sample interval `dt` (at least 1).
pub fn window_samples<R: Real>(dt: R) -> usize {
    let n = (R::of(BASELINE_S) / dt).round();
    if n.is_finite() && n >= R::ONE {
        n.to_usize()
    } else {
        1
    }
}

/// The median of `v` (reordered in place; the mean of the two middle values for an even count),
/// NaN for none. Batch's medians and a stream's running ones are this one.
pub fn median_of<R: Real>(v: &mut [R]) -> R {
    let n = v.len();
    if n == 0 {
        return R::NAN;
    }
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, R::total_cmp);
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().fold(R::NEG_INFINITY, R::max);
    R::of(0.5) * (lo + hi)
}

/// The trailing moving mean over the last `n` samples of one segment, streamed:
/// [`Detrend::push`] each value in order and [`Detrend::flush`] at the segment's end; each
/// gives the `dz` values now known, in order. Trailing, not centred, so that a stream knows a
/// passage as soon as it ends; the segment's first `n` samples, before the window fills, take
/// the mean of those `n` (or of all there are), so that a segment that starts in a patch does
/// not measure the dip from itself. It lags a trend by `BASELINE_S / 2`: 2 g on a 3 m/s^2
/// speed ramp at 40 km/h, about 4 g while an IEPE level settles at its fastest (30 % slip
/// ramp, 0.1 Hz). The window is a ring in the caller's storage `S` (at least `n` values).
#[derive(Debug, Clone, Default)]
pub struct Detrend<R, S> {
    n: usize,
    win: S,
    /// The ring's oldest value and how many it holds.
    start: usize,
    len: usize,
    sum: R,
    /// The first `n` values are out.
    full: bool,
}

impl<R: Real, S: AsRef<[R]> + AsMut<[R]>> Detrend<R, S> {
    /// A moving mean over `n` samples (at least 1, at most the storage's length; an empty
    /// storage gives `dz = 0`).
    pub fn new(n: usize, storage: S) -> Detrend<R, S> {
        let n = n.max(1).min(storage.as_ref().len());
        Detrend { n, win: storage, start: 0, len: 0, sum: R::ZERO, full: false }
    }

    /// Start a new segment.
    pub fn reset(&mut self) {
        self.start = 0;
        self.len = 0;
        self.sum = R::ZERO;
        self.full = false;
    }

    /// The next value of the segment.
    pub fn push(&mut self, v: R, mut out: impl FnMut(R)) {
        let n = self.n;
        if n == 0 {
            out(R::ZERO);
            return;
        }
        let win = self.win.as_mut();
        if self.full {
            self.sum -= win[self.start];
            self.start = (self.start + 1) % n;
            self.len -= 1;
        }
        win[(self.start + self.len) % n] = v;
        self.len += 1;
        self.sum += v;
        if self.full {
            out(v - self.sum / R::of_usize(n));
        } else if self.len == n {
            self.full = true;
            self.head(out);
        }
    }

    /// The segment's end: the values still held, when it is shorter than the window.
    pub fn flush(&mut self, out: impl FnMut(R)) {
        if !self.full {
            self.head(out);
        }
        self.reset();
    }

    fn head(&self, mut out: impl FnMut(R)) {
        if self.len == 0 {
            return;
        }
        let mean = self.sum / R::of_usize(self.len);
        let win = self.win.as_ref();
        for k in 0..self.len {
            out(win[(self.start + k) % self.n] - mean);
        }
    }
}

/// The passage scale of a set of `dz` values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale<R> {
    /// `S`, g: minus the 1 % quantile of `dz`.
    pub dip_g: R,
    /// The median absolute deviation of `dz`, g.
    pub spread_g: R,
}

impl<R: Real> Scale<R> {
    /// No scale yet.
    pub const UNKNOWN: Scale<R> = Scale { dip_g: R::NAN, spread_g: R::NAN };

    /// The scale of `v` (reordered in place).
    pub fn of(v: &mut [R]) -> Scale<R> {
        if v.is_empty() {
            return Scale::UNKNOWN;
        }
        let k = ((v.len() - 1) as f64 * SCALE_QUANTILE) as usize;
        let (_, &mut q, _) = v.select_nth_unstable_by(k, R::total_cmp);
        let med = median_of(v);
        for x in v.iter_mut() {
            *x = (*x - med).abs();
        }
        Scale { dip_g: -q, spread_g: median_of(v) }
    }

    /// Whether the values hold dips: `S` finite, positive and above `SPREAD_RATIO` (4) deviations.
    pub fn has_dips(&self) -> bool {
        self.dip_g.is_finite() && self.dip_g > R::ZERO && self.dip_g > R::of(SPREAD_RATIO) * self.spread_g
    }
}

/// The passage hysteresis over `(az, dz)` in sample order (indices are the caller's).
#[derive(Debug, Clone, Copy)]
pub struct Hysteresis<R> {
    enter: R,
    exit: R,
    /// The open passage: its first index, its az minimum so far and where that is (the first).
    pub open: Option<(usize, R, usize)>,
}

impl<R: Real> Hysteresis<R> {
    /// The hysteresis at a scale.
    pub fn new(scale: &Scale<R>) -> Hysteresis<R> {
        Hysteresis { enter: R::of(-ENTER) * scale.dip_g, exit: R::of(-EXIT) * scale.dip_g, open: None }
    }

    /// Take the thresholds of a new scale (a stream: the running scale), keeping an open passage.
    pub fn retune(&mut self, scale: &Scale<R>) {
        let Hysteresis { open, .. } = *self;
        *self = Hysteresis { open, ..Hysteresis::new(scale) };
    }

    /// [`Hysteresis::step`] over the samples `range`, read at `i - base` of `z` and `dz`; `f` is
    /// called for each passage that ends.
    pub fn scan(
        &mut self,
        range: core::ops::Range<usize>,
        z: &[R],
        dz: &[R],
        base: usize,
        mut f: impl FnMut(usize, usize, R, usize),
    ) {
        let (lo, hi) = (range.start - base, range.end - base);
        for (j, (&v, &d)) in z[lo..hi].iter().zip(&dz[lo..hi]).enumerate() {
            if let Some((r0, r1, depth, at)) = self.step(range.start + j, v, d) {
                f(r0, r1, depth, at);
            }
        }
    }

    /// Sample `i`: a passage `(r0, i, depth, at)` when it ends here.
    pub fn step(&mut self, i: usize, z: R, dz: R) -> Option<(usize, usize, R, usize)> {
        match self.open {
            None => {
                if dz < self.enter {
                    self.open = Some((i, z, i));
                }
                None
            }
            Some((r0, d, at)) => {
                if dz > self.exit {
                    self.open = None;
                    return Some((r0, i, d, at));
                }
                if z < d {
                    self.open = Some((r0, z, i));
                }
                None
            }
        }
    }
}

/// Call `f(r0, r1, depth, at)` for each patch passage `[r0, r1)` of a segment's filtered az `z`
/// and its `dz` (indices relative to them); `r1 == z.len()` if the passage is still open at the
/// end; `depth` its az minimum, at index `at` (the first one).
pub fn find_passages<R: Real>(z: &[R], dz: &[R], scale: &Scale<R>, mut f: impl FnMut(usize, usize, R, usize)) {
    let mut p = Hysteresis::new(scale);
    p.scan(0..z.len(), z, dz, 0, &mut f);
    if let Some((r0, d, at)) = p.open {
        f(r0, z.len(), d, at);
    }
}

/// What a passage found in a segment is, given whether it is cut by the segment's start or end
/// (still open there) and what lies beyond them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Found {
    /// A complete passage: a revolution.
    Revolution,
    /// Cut by the recording's first or last sample: an incomplete revolution (`edge`).
    Edge,
    /// Cut by an inner break: it belongs to the revolutions lost to that break.
    Lost,
}

impl Found {
    /// The passage cut at its segment's start (`cut_left`) or end (`cut_right`), whose
    /// segment has the bounds `left` and `right`.
    pub fn of(cut_left: bool, cut_right: bool, left: crate::Bound, right: crate::Bound) -> Found {
        use crate::Bound;
        if (cut_left && left == Bound::End) || (cut_right && right == Bound::End) {
            Found::Edge
        } else if cut_left || cut_right {
            Found::Lost
        } else {
            Found::Revolution
        }
    }
}

/// A revolution's span and its refined B and D: what step 5 finds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Refined<R> {
    /// The span's first sample.
    pub lo: usize,
    /// The span's last sample (inclusive).
    pub hi: usize,
    /// B's time, s.
    pub t_b: R,
    /// D's time, s.
    pub t_d: R,
    /// The patch centre `(t_B + t_D)/2`, s.
    pub t_c: R,
}

/// A patch passage (a revolution candidate) and what has been found of it. Indices are the
/// caller's: into the recording in batch, into the stream in a stream.
#[derive(Debug, Clone, Copy, Default)]
pub struct Candidate<R> {
    /// Its segment (index in batch, id in a stream).
    pub seg: usize,
    /// Coarse centre: the sample of the passage's az minimum.
    pub c: usize,
    /// The time at `c`, s.
    pub t_at_c: R,
    /// The rolled, unwrapped encoder angle at `c`, deg (0 without an encoder).
    pub theta_at_c: R,
    /// The az minimum.
    pub depth: R,
    /// Revolutions since the previous candidate of the same segment (0 for the first).
    pub step: usize,
    /// The spacing to the previous candidate, s, when that is one revolution back.
    pub back: Option<R>,
    /// Local period, s (NaN until known).
    pub period_s: R,
    /// Revolution index.
    pub rev: usize,
    /// Step 5's result, once refined: the span and B and D, or the outcome.
    pub refined: Option<Result<Refined<R>, Outcome>>,
    /// A stream with an encoder: how far the right half-span has been searched for.
    pub searched: usize,
}

impl<R: Real> Candidate<R> {
    /// A passage of segment `seg` with its minimum `depth` at `c` (time `t_at_c`, rolled angle
    /// `theta_at_c`).
    pub fn new(seg: usize, c: usize, t_at_c: R, theta_at_c: R, depth: R) -> Candidate<R> {
        Candidate { seg, c, t_at_c, theta_at_c, depth, period_s: R::NAN, searched: c, ..Default::default() }
    }

    /// Revolutions from `self` to `later`, as a real number: by encoder angle, else by time
    /// over `period_s`.
    pub fn revs_to(&self, later: &Candidate<R>, encoder: bool, period_s: R) -> R {
        if encoder {
            (later.theta_at_c - self.theta_at_c) / R::of(360.0)
        } else {
            (later.t_at_c - self.t_at_c) / period_s
        }
    }
}

/// The spurious-passage test: a passage within half a revolution of the last one kept is a noise
/// dip, unless it is deeper (then it replaces that one). Passages go in in order; each is settled
/// once a passage half a revolution or more after it, or in another segment, comes.
#[derive(Debug, Clone, Copy, Default)]
pub struct Spurious<R> {
    /// The last passage kept, not yet settled.
    pub tentative: Option<Candidate<R>>,
}

impl<R: Real> Spurious<R> {
    /// The next passage; `revs(last, next)` the revolutions between two of one segment. Returns
    /// the passage it settles as not spurious.
    pub fn push(
        &mut self,
        next: Candidate<R>,
        revs: impl FnOnce(&Candidate<R>, &Candidate<R>) -> R,
    ) -> Option<Candidate<R>> {
        match self.tentative {
            Some(last) if last.seg == next.seg && revs(&last, &next) < R::of(0.5) => {
                if next.depth < last.depth {
                    self.tentative = Some(next);
                }
                None
            }
            last => {
                self.tentative = Some(next);
                last
            }
        }
    }

    /// Settle the tentative passage early (a stream) when no later passage can lie within half
    /// a revolution of it: `revs` revolutions from it to the earliest place one could.
    pub fn settle(&mut self, revs: R) -> Option<Candidate<R>> {
        if revs >= R::of(0.5) {
            self.tentative.take()
        } else {
            None
        }
    }
}

/// Step 4's revolution counting over the passages kept, in order: each one's step from the
/// previous one of its segment ([`RevolutionCounter::accept`], tracking the last
/// single-revolution spacing as the local period), its period ([`local_period`]), and its index
/// with the revolutions lost before it ([`RevolutionCounter::index`]).
#[derive(Debug, Clone, Copy)]
pub struct RevolutionCounter<R> {
    encoder: bool,
    /// The last single-revolution spacing, s: the reference period until there is one.
    pub local: R,
    /// The last passage accepted.
    pub last: Option<Candidate<R>>,
    /// The last candidate indexed.
    indexed: Option<Candidate<R>>,
}

impl<R: Real> RevolutionCounter<R> {
    /// Counting with (`encoder`) or without an encoder, from the reference period.
    pub fn new(encoder: bool, period_ref_s: R) -> RevolutionCounter<R> {
        RevolutionCounter { encoder, local: period_ref_s, last: None, indexed: None }
    }

    /// A passage that is not spurious: its `step` (and `back`) from the last one accepted in its
    /// segment.
    pub fn accept(&mut self, cand: &mut Candidate<R>) {
        cand.step = match self.last {
            Some(p) if p.seg == cand.seg => {
                let spacing = cand.t_at_c - p.t_at_c;
                let r = p.revs_to(cand, self.encoder, self.local);
                let steps = lost_steps(r, cand.c - p.c);
                if steps == 1 {
                    self.local = if self.encoder { spacing / r } else { spacing };
                    cand.back = Some(spacing);
                }
                steps
            }
            _ => 0,
        };
        self.last = Some(*cand);
    }

    /// The period of the half-revolution test of spurious passages after `a` without an encoder,
    /// as a stream can know it: the local period as accepting `a` would leave it (its spacing
    /// from the last accepted passage when that is one revolution, else the last
    /// single-revolution spacing), so that it follows a speed change.
    pub fn spurious_period(&self, a: &Candidate<R>) -> R {
        let p = match self.last {
            Some(l) if l.seg == a.seg && ((a.t_at_c - l.t_at_c) / self.local).round().to_usize() <= 1 => {
                a.t_at_c - l.t_at_c
            }
            _ => self.local,
        };
        if p.is_finite() && p > R::ZERO {
            p
        } else {
            R::INFINITY
        }
    }

    /// The revolution index of `me`, the next candidate in order (accepted, with its period),
    /// calling `lost(rev, reason)` for each revolution lost since the previous one that counts
    /// as a skip: `no_patch` inside a segment, `nan` across non-finite samples, and across a time
    /// gap only those whose spans hold an edge of it ([`gap_skips`]). `between(from, to)`: whether
    /// a time gap lies between the two segments, and the times of the last sample before the
    /// break and the first after it.
    pub fn index(
        &mut self,
        me: &Candidate<R>,
        between: impl FnOnce(usize, usize) -> (bool, (R, R)),
        mut lost: impl FnMut(usize, SkipReason),
    ) -> usize {
        let Some(p) = self.indexed.replace(*me) else { return 0 };
        let (steps, reason) = if p.seg == me.seg {
            (me.step.max(1), SkipReason::NoPatch)
        } else {
            let period = R::of(0.5) * (p.period_s + me.period_s);
            let (gap, edges) = between(p.seg, me.seg);
            // Across a time gap the wheel turns on unrecorded: no bound by samples there.
            let steps = lost_steps((me.t_at_c - p.t_at_c) / period, if gap { usize::MAX } else { me.c - p.c });
            if gap {
                for j in gap_skips(steps, p.t_at_c, me.t_at_c, period, edges) {
                    lost(p.rev.saturating_add(j), SkipReason::Gap);
                }
            }
            (steps, if gap { SkipReason::Gap } else { SkipReason::Nan })
        };
        if reason != SkipReason::Gap {
            for j in 1..steps {
                lost(p.rev + j, reason);
            }
        }
        let rev = p.rev.saturating_add(steps);
        if let Some(i) = self.indexed.as_mut() {
            i.rev = rev;
        }
        rev
    }
}

/// The local period of a revolution without an encoder, s: the mean of its single-revolution
/// spacings (`back` to the previous passage, `next_back` from it to the next), else the last
/// single-revolution spacing before it (`fallback`, which follows a speed change).
pub fn local_period<R: Real>(back: Option<R>, next_back: Option<R>, fallback: R) -> R {
    match (back, next_back) {
        (Some(a), Some(b)) => (a + b) / R::TWO,
        (Some(s), None) | (None, Some(s)) => s,
        (None, None) => fallback,
    }
}

/// Revolution steps between two passages `r` revolutions and `samples` samples apart: at least
/// one, and at most one per sample (pass `usize::MAX` across a time gap), so that a hostile
/// clock or encoder cannot make the skip count (or a stream's skip events) grow beyond the
/// input.
pub fn lost_steps<R: Real>(r: R, samples: usize) -> usize {
    let steps = if r.is_finite() && r > R::ONE { r.round().to_usize() } else { 1 };
    steps.clamp(1, samples.max(1))
}

/// The revolutions lost across a time gap that count as `gap` skips, as offsets from the
/// passage before it (at `t_p`; the one after it at `t_next`, `steps` revolutions of about
/// `period` s later), for a gap from the last sample at `g0` to the next at `g1`. Each edge of
/// the gap lies in one revolution's span: a passage's that was seen (then skipped as `gap`
/// when refined) or the lost one next to it, counted here. The lost revolutions between lie
/// wholly inside the gap and are not counted, since a gap may last any time (the caller reports
/// it by count and length).
pub fn gap_skips<R: Real>(steps: usize, t_p: R, t_next: R, period: R, (g0, g1): (R, R)) -> impl Iterator<Item = usize> {
    let last = steps.saturating_sub(1);
    let half = R::of(0.5) * period;
    let first = (last >= 1 && t_p + half < g0).then_some(1);
    let second = (last >= 1 && t_next - half > g1 && !(last == 1 && first.is_some())).then_some(last);
    first.into_iter().chain(second)
}

/// A quarter of the reference period in samples (at least 1): the reach of
/// [`local_period_encoder`] either side of a passage.
pub fn encoder_quarter<R: Real>(period_ref_s: R, dt: R) -> usize {
    (R::of(0.25) * period_ref_s / dt).to_usize().max(1)
}

/// The period near sample `c`, s, from the encoder's mean rate over about half a revolution
/// around it: `q = 0.25 period_ref_s / dt` samples either side, within the segment's samples
/// `[a, b)` (indices into `theta` and `t`).
pub fn local_period_encoder<R: Real>(
    theta: &[R],
    t: &[R],
    c: usize,
    (a, b): (usize, usize),
    dt: R,
    period_ref_s: R,
) -> R {
    let q = encoder_quarter(period_ref_s, dt);
    let lo = c.saturating_sub(q).max(a);
    let hi = (c + q).min(b - 1);
    let rate = (theta[hi] - theta[lo]) / (t[hi] - t[lo]);
    if rate > R::ZERO && rate.is_finite() {
        R::of(360.0) / rate
    } else {
        period_ref_s
    }
}
