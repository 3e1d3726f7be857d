//! Steps 3 and 4 of pre-processing: the patch passages and the revolutions they mark, found alike on both sensor chains
//! (SIMULATOR.md, "Sensor chains and the rig as they are").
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
//! Batch and online both feed the filtered az through [`Detrend`] in sample order from each
//! segment's first sample, and scan with [`Hysteresis`], so they find the same passages.
//!
//! The revolutions: passages closer than half a revolution to a deeper one are spurious; the
//! rest count revolutions ([`lost_steps`]), with the revolutions lost between them inside a
//! segment, across non-finite samples and across a time gap ([`gap_skips`]).

use std::collections::VecDeque;

use super::*;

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
pub(crate) fn window_samples(dt: f64) -> usize {
    let n = (BASELINE_S / dt).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The trailing moving mean over the last `n` samples of one segment, streamed:
/// [`Detrend::push`] each value in order and [`Detrend::flush`] at the segment's end; each
/// gives the `dz` values now known, in order. Trailing, not centred, so that online a passage is
/// known as soon as it ends; the segment's first `n` samples, before the window fills, take the
/// mean of those `n` (or of all there are), so that a segment that starts in a patch does not
/// measure the dip from itself. It lags a trend by `BASELINE_S / 2`: 2 g on a 3 m/s^2 speed
/// ramp at 40 km/h, about 4 g while an IEPE level settles at its fastest (30 % slip ramp, 0.1 Hz).
#[derive(Debug, Clone, Default)]
pub(crate) struct Detrend {
    n: usize,
    win: VecDeque<f64>,
    sum: f64,
    /// The first `n` values are out.
    full: bool,
}

impl Detrend {
    pub(crate) fn new(n: usize) -> Detrend {
        Detrend { n: n.max(1), win: VecDeque::with_capacity(n.max(1)), sum: 0.0, full: false }
    }

    /// Start a new segment.
    pub(crate) fn reset(&mut self) {
        self.win.clear();
        self.sum = 0.0;
        self.full = false;
    }

    /// The next value of the segment.
    pub(crate) fn push(&mut self, v: f64, mut out: impl FnMut(f64)) {
        if self.full {
            self.sum -= self.win.pop_front().unwrap_or(0.0);
        }
        self.win.push_back(v);
        self.sum += v;
        if self.full {
            out(v - self.sum / self.n as f64);
        } else if self.win.len() == self.n {
            self.full = true;
            self.head(out);
        }
    }

    /// The segment's end: the values still held, when it is shorter than the window.
    pub(crate) fn flush(&mut self, out: impl FnMut(f64)) {
        if !self.full {
            self.head(out);
        }
        self.reset();
    }

    fn head(&self, mut out: impl FnMut(f64)) {
        let mean = self.sum / self.win.len() as f64;
        for &v in &self.win {
            out(v - mean);
        }
    }
}

/// The passage scale of a set of `dz` values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// `S`, g: minus the 1 % quantile of `dz`.
    pub dip_g: f64,
    /// The median absolute deviation of `dz`, g.
    pub spread_g: f64,
}

impl Scale {
    /// The scale of `v` (reordered in place).
    pub(crate) fn of(v: &mut [f64]) -> Scale {
        if v.is_empty() {
            return Scale { dip_g: f64::NAN, spread_g: f64::NAN };
        }
        let k = ((v.len() - 1) as f64 * SCALE_QUANTILE) as usize;
        let (_, &mut q, _) = v.select_nth_unstable_by(k, f64::total_cmp);
        let med = median_of(v);
        for x in v.iter_mut() {
            *x = (*x - med).abs();
        }
        Scale { dip_g: -q, spread_g: median_of(v) }
    }

    /// Whether the values hold dips: `S` finite, positive and above `SPREAD_RATIO` (4) deviations.
    pub fn has_dips(&self) -> bool {
        self.dip_g.is_finite() && self.dip_g > 0.0 && self.dip_g > SPREAD_RATIO * self.spread_g
    }
}

/// The passage hysteresis over `(az, dz)` in sample order (indices are the caller's).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hysteresis {
    enter: f64,
    exit: f64,
    /// The open passage: its first index, its az minimum so far and where that is (the first).
    pub(crate) open: Option<(usize, f64, usize)>,
}

impl Hysteresis {
    pub(crate) fn new(scale: &Scale) -> Hysteresis {
        Hysteresis { enter: -ENTER * scale.dip_g, exit: -EXIT * scale.dip_g, open: None }
    }

    /// Take the thresholds of a new scale (online: the running scale), keeping an open passage.
    pub(crate) fn retune(&mut self, scale: &Scale) {
        let Hysteresis { open, .. } = *self;
        *self = Hysteresis { open, ..Hysteresis::new(scale) };
    }

    /// [`Hysteresis::step`] over the samples `range`, read at `i - base` of `z` and `dz`; `f` is
    /// called for each passage that ends.
    pub(crate) fn scan(
        &mut self,
        range: std::ops::Range<usize>,
        z: &[f64],
        dz: &[f64],
        base: usize,
        mut f: impl FnMut(usize, usize, f64, usize),
    ) {
        let (lo, hi) = (range.start - base, range.end - base);
        for (j, (&v, &d)) in z[lo..hi].iter().zip(&dz[lo..hi]).enumerate() {
            if let Some((r0, r1, depth, at)) = self.step(range.start + j, v, d) {
                f(r0, r1, depth, at);
            }
        }
    }

    /// Sample `i`: a passage `(r0, i, depth, at)` when it ends here.
    pub(crate) fn step(&mut self, i: usize, z: f64, dz: f64) -> Option<(usize, usize, f64, usize)> {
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
pub(super) fn find_passages(z: &[f64], dz: &[f64], scale: &Scale, mut f: impl FnMut(usize, usize, f64, usize)) {
    let mut p = Hysteresis::new(scale);
    p.scan(0..z.len(), z, dz, 0, &mut f);
    if let Some((r0, d, at)) = p.open {
        f(r0, z.len(), d, at);
    }
}

/// What a passage found in a segment is, given whether it is cut by the segment's start or end
/// (still open there) and what lies beyond them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Found {
    /// A complete passage: a revolution.
    Revolution,
    /// Cut by the recording's first or last sample: an incomplete revolution (`edge`).
    Edge,
    /// Cut by an inner break: it belongs to the revolutions lost to that break.
    Lost,
}

impl Found {
    pub(crate) fn of(cut_left: bool, cut_right: bool, left: Bound, right: Bound) -> Found {
        if (cut_left && left == Bound::End) || (cut_right && right == Bound::End) {
            Found::Edge
        } else if cut_left || cut_right {
            Found::Lost
        } else {
            Found::Revolution
        }
    }
}

/// A patch passage (a revolution candidate) and what has been found of it. Indices are the
/// caller's: into the recording in batch, into the stream online.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Candidate {
    /// Its segment (index in batch, id online).
    pub(crate) seg: usize,
    /// Coarse centre: the sample of the passage's az minimum.
    pub(crate) c: usize,
    /// The time at `c`, s.
    pub(crate) t_at_c: f64,
    /// The rolled, unwrapped encoder angle at `c`, deg (0 without an encoder).
    pub(crate) theta_at_c: f64,
    /// The az minimum.
    pub(crate) depth: f64,
    /// Revolutions since the previous candidate of the same segment (0 for the first).
    pub(crate) step: usize,
    /// The spacing to the previous candidate, s, when that is one revolution back.
    pub(crate) back: Option<f64>,
    /// Local period, s (NaN until known).
    pub(crate) period_s: f64,
    /// Revolution index.
    pub(crate) rev: usize,
    /// Step 5's result, once refined: the span and B and D, or the outcome.
    pub(crate) refined: Option<Result<Refined, Outcome>>,
    /// Online, with an encoder: how far the right half-span has been searched for.
    pub(crate) searched: usize,
}

impl Candidate {
    pub(crate) fn new(seg: usize, c: usize, t_at_c: f64, theta_at_c: f64, depth: f64) -> Candidate {
        Candidate { seg, c, t_at_c, theta_at_c, depth, period_s: f64::NAN, searched: c, ..Default::default() }
    }

    /// Revolutions from `self` to `later`, as a real number: by encoder angle, else by time
    /// over `period_s`.
    pub(crate) fn revs_to(&self, later: &Candidate, encoder: bool, period_s: f64) -> f64 {
        if encoder {
            (later.theta_at_c - self.theta_at_c) / 360.0
        } else {
            (later.t_at_c - self.t_at_c) / period_s
        }
    }
}

/// The spurious-passage test: a passage within half a revolution of the last one kept is a noise
/// dip, unless it is deeper (then it replaces that one). Passages go in in order; each is settled
/// once a passage half a revolution or more after it, or in another segment, comes.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Spurious {
    /// The last passage kept, not yet settled.
    pub(crate) tentative: Option<Candidate>,
}

impl Spurious {
    /// The next passage; `revs(last, next)` the revolutions between two of one segment. Returns
    /// the passage it settles as not spurious.
    pub(crate) fn push(
        &mut self,
        next: Candidate,
        revs: impl FnOnce(&Candidate, &Candidate) -> f64,
    ) -> Option<Candidate> {
        match self.tentative {
            Some(last) if last.seg == next.seg && revs(&last, &next) < 0.5 => {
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

    /// Settle the tentative passage early (online) when no later passage can lie within half a
    /// revolution of it: `revs` revolutions from it to the earliest place one could.
    pub(crate) fn settle(&mut self, revs: f64) -> Option<Candidate> {
        if revs >= 0.5 {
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
pub(crate) struct RevolutionCounter {
    encoder: bool,
    /// The last single-revolution spacing, s: the reference period until there is one.
    pub(crate) local: f64,
    /// The last passage accepted.
    pub(crate) last: Option<Candidate>,
    /// The last candidate indexed.
    indexed: Option<Candidate>,
}

impl RevolutionCounter {
    pub(crate) fn new(encoder: bool, period_ref_s: f64) -> RevolutionCounter {
        RevolutionCounter { encoder, local: period_ref_s, last: None, indexed: None }
    }

    /// A passage that is not spurious: its `step` (and `back`) from the last one accepted in its
    /// segment.
    pub(crate) fn accept(&mut self, cand: &mut Candidate) {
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
    /// as streaming can know it: the local period as accepting `a` would leave it (its spacing
    /// from the last accepted passage when that is one revolution, else the last
    /// single-revolution spacing), so that it follows a speed change.
    pub(crate) fn spurious_period(&self, a: &Candidate) -> f64 {
        let p = match self.last {
            Some(l) if l.seg == a.seg && ((a.t_at_c - l.t_at_c) / self.local).round() as usize <= 1 => {
                a.t_at_c - l.t_at_c
            }
            _ => self.local,
        };
        if p.is_finite() && p > 0.0 {
            p
        } else {
            f64::INFINITY
        }
    }

    /// The revolution index of `me`, the next candidate in order (accepted, with its period),
    /// calling `lost(rev, reason)` for each revolution lost since the previous one that counts
    /// as a skip: `no_patch` inside a segment, `nan` across non-finite samples, and across a time
    /// gap only those whose spans hold an edge of it ([`gap_skips`]). `between(from, to)`: whether
    /// a time gap lies between the two segments, and the times of the last sample before the
    /// break and the first after it.
    pub(crate) fn index(
        &mut self,
        me: &Candidate,
        between: impl FnOnce(usize, usize) -> (bool, (f64, f64)),
        mut lost: impl FnMut(usize, SkipReason),
    ) -> usize {
        let Some(p) = self.indexed.replace(*me) else { return 0 };
        let (steps, reason) = if p.seg == me.seg {
            (me.step.max(1), SkipReason::NoPatch)
        } else {
            let period = 0.5 * (p.period_s + me.period_s);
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
pub(crate) fn local_period(back: Option<f64>, next_back: Option<f64>, fallback: f64) -> f64 {
    match (back, next_back) {
        (Some(a), Some(b)) => (a + b) / 2.0,
        (Some(s), None) | (None, Some(s)) => s,
        (None, None) => fallback,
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

/// A quarter of the reference period in samples (at least 1): the reach of
/// [`local_period_encoder`] either side of a passage.
pub(crate) fn encoder_quarter(period_ref_s: f64, dt: f64) -> usize {
    ((0.25 * period_ref_s / dt) as usize).max(1)
}

/// The period near sample `c`, s, from the encoder's mean rate over about half a revolution
/// around it: `q = 0.25 period_ref_s / dt` samples either side, within the segment's samples
/// `[a, b)` (indices into `theta` and `t`).
pub(crate) fn local_period_encoder(
    theta: &[f64],
    t: &[f64],
    c: usize,
    (a, b): (usize, usize),
    dt: f64,
    period_ref_s: f64,
) -> f64 {
    let q = encoder_quarter(period_ref_s, dt);
    let lo = c.saturating_sub(q).max(a);
    let hi = (c + q).min(b - 1);
    let rate = (theta[hi] - theta[lo]) / (t[hi] - t[lo]);
    if rate > 0.0 && rate.is_finite() {
        360.0 / rate
    } else {
        period_ref_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trailing_mean_after_the_first_window() {
        let run = |x: &[f64]| {
            let mut d = Detrend::new(3);
            let mut got = Vec::new();
            for &v in x {
                d.push(v, |r| got.push(r));
            }
            d.flush(|r| got.push(r));
            got
        };
        let close = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        let got = run(&[1.0, 2.0, 3.0, 4.0, 5.0, 9.0]);
        assert!(close(&got, &[-1.0, 0.0, 1.0, 1.0, 1.0, 3.0]), "{got:?}");
        let got = run(&[1.0, 3.0]);
        assert!(close(&got, &[-1.0, 1.0]), "{got:?}");
        assert!(run(&[]).is_empty());
    }

    #[test]
    fn scale_refuses_noise_and_finds_dips() {
        // Deterministic pseudo-noise of deviation ~1: no dips.
        let noise: Vec<f64> =
            (0..10_000u64).map(|i| ((i * 2_654_435_761 % 1000) as f64 / 1000.0 - 0.5) * 3.4).collect();
        let mut v = noise.clone();
        assert!(!Scale::of(&mut v).has_dips(), "{:?}", Scale::of(&mut noise.clone()));
        // The same with a dip of -50 every 100 samples, 6 samples wide.
        let mut v: Vec<f64> = noise.iter().enumerate().map(|(i, &x)| if i % 100 < 6 { x - 50.0 } else { x }).collect();
        let s = Scale::of(&mut v);
        assert!(s.has_dips() && (s.dip_g - 50.0).abs() < 2.0, "{s:?}");
    }

    #[test]
    fn passages_with_hysteresis_on_dz_centred_on_the_az_minimum() {
        // S = 10: enter below -2.5, leave above -1.5; chatter between stays inside.
        let h = |z: &[f64], dz: &[f64]| {
            let mut p = Hysteresis::new(&Scale { dip_g: 10.0, spread_g: 1.0 });
            let got: Vec<_> = z.iter().zip(dz).enumerate().filter_map(|(i, (&z, &dz))| p.step(i, z, dz)).collect();
            (got, p.open)
        };
        let dz = [0.0, -3.0, -2.0, -3.0, -1.6, 0.0, 0.0, -5.0, -4.0];
        // az's minimum decides the centre, not dz's.
        let z = [9.0, 2.0, 1.0, 2.0, 3.4, 9.0, 10.0, 1.0, 0.5];
        let (got, open) = h(&z, &dz);
        assert_eq!(got, vec![(1, 5, 1.0, 2)]);
        assert_eq!(open, Some((7, 0.5, 8)));
    }

    /// A candidate of segment `seg` at sample `c`, time `t` and angle `theta`, of depth `depth`.
    fn cand(seg: usize, c: usize, t: f64, theta: f64, depth: f64) -> Candidate {
        Candidate::new(seg, c, t, theta, depth)
    }

    #[test]
    fn spurious_keeps_the_deeper_within_half_a_revolution_and_settles_on_the_next() {
        let revs = |a: &Candidate, b: &Candidate| a.revs_to(b, true, f64::NAN);
        let mut s = Spurious::default();
        assert!(s.push(cand(0, 100, 0.0, 0.0, -5.0), revs).is_none());
        // 0.3 revolutions on and deeper: replaces the tentative one, settles nothing.
        assert!(s.push(cand(0, 130, 0.03, 108.0, -8.0), revs).is_none());
        // 0.4 on and shallower: dropped.
        assert!(s.push(cand(0, 140, 0.04, 144.0, -1.0), revs).is_none());
        assert_eq!(s.tentative.map(|c| c.c), Some(130));
        // A full revolution on settles the deeper one.
        assert_eq!(s.push(cand(0, 230, 0.13, 468.0, -7.0), revs).map(|c| c.c), Some(130));
        // Another segment settles whatever the angle.
        assert_eq!(s.push(cand(1, 240, 0.14, 470.0, -7.0), revs).map(|c| c.c), Some(230));
        // Early settling only half a revolution or more after it.
        assert!(s.settle(0.49).is_none());
        assert_eq!(s.settle(0.5).map(|c| c.c), Some(240));
    }

    #[test]
    fn counter_steps_follow_the_local_period_through_a_speed_change() {
        // Without an encoder: passages 0.1 s apart, then 0.05 s apart (twice the speed), one lost.
        let mut k = RevolutionCounter::new(false, 0.1);
        let times = [0.0, 0.1, 0.2, 0.25, 0.3, 0.4];
        let mut cands: Vec<Candidate> =
            times.iter().enumerate().map(|(i, &t)| cand(0, 1000 * i, t, 0.0, -1.0)).collect();
        for c in cands.iter_mut().take(5) {
            k.accept(c);
        }
        // 0.25 after 0.2 is half the local 0.1 s: one step (rounding), and the local period
        // becomes 0.05 s.
        assert!((k.local - 0.05).abs() < 1e-12, "{}", k.local);
        // The spurious test after a passage one local period on (0.35 s): its period is that
        // spacing, so a dip at 0.38 s lies 0.6 revolutions on and is a passage (batch's median
        // spacing, 0.1 s, would have made it 0.3 and dropped it).
        let (a, b) = (cand(0, 7000, 0.35, 0.0, -1.0), cand(0, 7600, 0.38, 0.0, -1.0));
        let p = k.spurious_period(&a);
        assert!((p - 0.05).abs() < 1e-12, "{p}");
        assert!((a.revs_to(&b, false, p) - 0.6).abs() < 1e-9);
        // 0.4 after 0.3 is two steps (one revolution lost) at the local period.
        k.accept(&mut cands[5]);
        let steps: Vec<usize> = cands.iter().map(|c| c.step).collect();
        assert_eq!(steps, vec![0, 1, 1, 1, 1, 2]);
        assert_eq!(cands[5].back, None);
        // The period of a revolution: the mean of its single-revolution spacings.
        assert_eq!(local_period(Some(0.1), Some(0.05), 9.0), (0.1 + 0.05) / 2.0);
        assert_eq!(local_period(None, Some(0.05), 9.0), 0.05);
        assert_eq!(local_period(None, None, 9.0), 9.0);
    }

    #[test]
    fn index_counts_the_revolutions_lost_inside_a_segment_and_across_breaks() {
        let mut k = RevolutionCounter::new(true, 0.1);
        let mut lost = Vec::new();
        let mut at = |c: Candidate| {
            let mut c = Candidate { period_s: 0.1, ..c };
            k.accept(&mut c);
            // Segment 0 then 1 across non-finite samples, then 2 across a gap of 1 s.
            let between = |from: usize, to: usize| (to == 2 && from < 2, (0.95, 1.9));
            k.index(&c, between, |r, why| lost.push((r, why)))
        };
        assert_eq!(at(cand(0, 0, 0.0, 0.0, -1.0)), 0);
        assert_eq!(at(cand(0, 1000, 0.1, 360.0, -1.0)), 1);
        // Three revolutions on by angle: two lost without a passage.
        assert_eq!(at(cand(0, 4000, 0.4, 1440.0, -1.0)), 4);
        // The next segment, 0.3 s on: two lost to the non-finite samples.
        assert_eq!(at(cand(1, 7000, 0.7, 0.0, -1.0)), 7);
        // Across the gap (0.95 .. 1.9 s), 1.3 s on: only the revolutions whose spans hold an edge
        // count as gap skips (the first after the passage before, the last before the one after).
        assert_eq!(at(cand(2, 8000, 2.0, 0.0, -1.0)), 20);
        use SkipReason::{Gap, Nan, NoPatch};
        assert_eq!(lost, vec![(2, NoPatch), (3, NoPatch), (5, Nan), (6, Nan), (8, Gap), (19, Gap)]);
    }
}
