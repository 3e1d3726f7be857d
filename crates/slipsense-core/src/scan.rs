//! Step 1 on raw samples in order, and step 4's encoder unwrap: validity (every channel
//! finite), time gaps, clipping, the segments' bounds, and the unwrapped encoder angle. Batch
//! drives these over a whole recording, a stream sample by sample; each has one definition.

use crate::{Bound, Real};

/// Step 1 on raw samples in order: validity (every channel finite), time gaps (`dt > gap_dt`)
/// and clipping ([`ClipTracker`]).
#[derive(Debug, Clone)]
pub struct Scanner<R> {
    gap_dt: R,
    /// The first sample of the running stretch of valid samples without a gap.
    start: Option<usize>,
    /// The clipping tests.
    pub clip: ClipTracker<R>,
}

impl<R: Real> Scanner<R> {
    /// A scan with the clipping settings (`clip_run`, `saturation_g`) and the gap threshold
    /// `gap_dt`, s (NaN judges no step a gap).
    pub fn new(clip_run: usize, saturation_g: Option<R>, gap_dt: R) -> Scanner<R> {
        Scanner { gap_dt, start: None, clip: ClipTracker::new(clip_run, saturation_g) }
    }

    /// The first sample of the running stretch of valid samples without a gap.
    pub fn start(&self) -> Option<usize> {
        self.start
    }

    /// The gap threshold, s (a stream: once the sample interval is known).
    pub fn set_gap_dt(&mut self, gap_dt: R) {
        self.gap_dt = gap_dt;
    }

    /// Sample `i`, `dt` after the one before (NaN for the first), with the three axes `x` (an
    /// absent axis as az once more, so that validity and clipping are the present axes'), `ok`
    /// when every channel is finite; clipped runs that end go to `out`. Returns the stretch
    /// `[a, i)` it ends (by being invalid, or after a time gap), and whether it is invalid; a
    /// valid sample not in a stretch starts one.
    #[inline]
    pub fn push(
        &mut self,
        i: usize,
        dt: R,
        x: [R; 3],
        ok: bool,
        mut out: impl FnMut(Clip<R>),
    ) -> (Option<(usize, usize)>, bool) {
        let ended = match self.start {
            Some(a) if !ok || dt > self.gap_dt => {
                self.clip.end_runs(i, &mut out);
                self.start = None;
                Some((a, i))
            }
            _ => None,
        };
        if !ok {
            self.clip.end_over(i, &mut out);
            return (ended, true);
        }
        if self.start.is_none() {
            self.start = Some(i);
            self.clip.end_over(i, &mut out);
        }
        self.clip.push(i, x, &mut out);
        (ended, false)
    }

    /// The end of the samples, `n` of them: the stretch it ends, and the runs still open.
    pub fn finish(&mut self, n: usize, mut out: impl FnMut(Clip<R>)) -> Option<(usize, usize)> {
        let ended = self.start.take().map(|a| (a, n));
        if ended.is_some() {
            self.clip.end_runs(n, &mut out);
        }
        self.clip.end_over(n, &mut out);
        ended
    }
}

/// A clipped-looking run of raw samples, `[a, b]` inclusive ([`ClipTracker`]): at or over the
/// saturation level (`equal: None`), or at least `clip_run` identical values `(axis, value)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clip<R> {
    /// First sample.
    pub a: usize,
    /// Last sample.
    pub b: usize,
    /// The axis and its repeated value; `None` for a stretch over the level.
    pub equal: Option<(usize, R)>,
}

impl<R: Real> Clip<R> {
    /// The run, if it counts as clipping given each axis's `(min, max)`: a run of identical
    /// values only at the extreme of an axis that is not constant (e.g. an absent axis written
    /// as zeros).
    pub fn counts(self, extremes: &[(R, R); 3]) -> Option<(usize, usize)> {
        let at_extreme = |(k, v): (usize, R)| {
            let (lo, hi) = extremes[k];
            hi > lo && (v == hi || v == lo)
        };
        self.equal.is_none_or(at_extreme).then_some((self.a, self.b))
    }
}

/// The clipping tests over valid raw samples in order: each axis's extremes, its runs of
/// identical values (at least `clip_run`), and the stretches at or over `saturation_g`.
#[derive(Debug, Clone)]
pub struct ClipTracker<R> {
    clip_run: usize,
    level: R,
    lo: [R; 3],
    hi: [R; 3],
    /// The running run of identical values per axis: (first sample, value); NaN: none.
    same: [(usize, R); 3],
    over_start: Option<usize>,
}

impl<R: Real> ClipTracker<R> {
    /// The tests for runs of `clip_run` identical values and stretches at or over
    /// `saturation_g` (none: no level).
    pub fn new(clip_run: usize, saturation_g: Option<R>) -> ClipTracker<R> {
        ClipTracker {
            clip_run,
            level: saturation_g.unwrap_or(R::INFINITY),
            lo: [R::INFINITY; 3],
            hi: [R::NEG_INFINITY; 3],
            same: [(0, R::NAN); 3],
            over_start: None,
        }
    }

    /// Valid sample `i` of the three axes.
    #[inline]
    pub fn push(&mut self, i: usize, x: [R; 3], out: &mut impl FnMut(Clip<R>)) {
        let mut over = false;
        for (k, v) in x.into_iter().enumerate() {
            self.lo[k] = if v < self.lo[k] { v } else { self.lo[k] };
            self.hi[k] = if v > self.hi[k] { v } else { self.hi[k] };
            let r = &mut self.same[k];
            if v != r.1 {
                if i - r.0 >= self.clip_run && !r.1.is_nan() {
                    out(Clip { a: r.0, b: i - 1, equal: Some((k, r.1)) });
                }
                *r = (i, v);
            }
            over |= v.abs() >= self.level;
        }
        match (over, self.over_start) {
            (true, None) => self.over_start = Some(i),
            (false, Some(o)) => {
                out(Clip { a: o, b: i - 1, equal: None });
                self.over_start = None;
            }
            _ => {}
        }
    }

    /// The runs of identical values end before `i` (the stretch ends).
    pub fn end_runs(&mut self, i: usize, out: &mut impl FnMut(Clip<R>)) {
        for (k, r) in self.same.iter_mut().enumerate() {
            if i - r.0 >= self.clip_run && !r.1.is_nan() {
                out(Clip { a: r.0, b: i - 1, equal: Some((k, r.1)) });
            }
            r.1 = R::NAN;
        }
    }

    /// A stretch over the saturation level ends before `i`.
    pub fn end_over(&mut self, i: usize, out: &mut impl FnMut(Clip<R>)) {
        if let Some(o) = self.over_start.take() {
            out(Clip { a: o, b: i - 1, equal: None });
        }
    }

    /// Each axis's `(min, max)` so far.
    pub fn extremes(&self) -> [(R, R); 3] {
        core::array::from_fn(|k| (self.lo[k], self.hi[k]))
    }

    /// The runs still open after sample `now` that already count: a run of identical values of
    /// `clip_run` or more (given the extremes), a stretch over the level. A stream refines a
    /// revolution while a run that began in its span may still be running.
    pub fn open_runs(&self, now: usize, extremes: [(R, R); 3]) -> impl Iterator<Item = (usize, usize)> + '_ {
        let equal = self.same.iter().enumerate().filter_map(move |(k, r)| {
            let run = Clip { a: r.0, b: now, equal: Some((k, r.1)) };
            (!r.1.is_nan() && now + 1 - r.0 >= self.clip_run).then(|| run.counts(&extremes)).flatten()
        });
        equal.chain(self.over_start.map(|o| (o, now)))
    }
}

/// The bounds of the segments, as runs of valid samples are kept ([`Bounds::keep`]): what lies
/// before a kept run is the recording's start, non-finite samples, or a time gap.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bounds {
    any_kept: bool,
    nan_since_kept: bool,
}

impl Bounds {
    /// An invalid sample (or a break holding one) since the last kept run.
    pub fn invalid(&mut self) {
        self.nan_since_kept = true;
    }

    /// A run is kept (long enough to filter): its left bound, which is the previous kept run's
    /// right bound.
    pub fn keep(&mut self) -> Bound {
        let left = match (self.any_kept, self.nan_since_kept) {
            (_, true) => Bound::Nan,
            (false, false) => Bound::End,
            (true, false) => Bound::Gap,
        };
        self.any_kept = true;
        self.nan_since_kept = false;
        left
    }

    /// The right bound of the last kept run at the end of the samples.
    pub fn tail(&self) -> Bound {
        if self.nan_since_kept {
            Bound::Nan
        } else {
            Bound::End
        }
    }
}

/// The largest `f(t[i-1], t[i])` over the steps (NEG_INFINITY for fewer than two values), in
/// eight lanes so that it vectorises; `f` must not produce NaN from finite input.
pub fn max_step<R: Real>(t: &[R], f: impl Fn(R, R) -> R) -> R {
    let n = t.len();
    if n < 2 {
        return R::NEG_INFINITY;
    }
    let (a, b) = (&t[..n - 1], &t[1..]);
    let mut m = [R::NEG_INFINITY; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            let d = f(x[j], y[j]);
            m[j] = if d > m[j] { d } else { m[j] };
        }
    }
    let mut best = m.iter().copied().fold(R::NEG_INFINITY, R::max);
    for (&x, &y) in ra.iter().zip(rb) {
        best = best.max(f(x, y));
    }
    best
}

/// Step 4's encoder unwrap, streamed: each angle plus the whole turns counted since its
/// segment's first sample, so that each value is exact to its own rounding (a running sum of
/// the steps would accumulate one rounding per sample). Wrapped (0..360) and already unwrapped
/// input both work.
#[derive(Debug, Clone, Copy, Default)]
pub struct EncoderUnwrap<R> {
    turns: R,
    prev: R,
    /// A wrap-around was corrected (in any segment).
    pub corrected: bool,
}

impl<R: Real> EncoderUnwrap<R> {
    /// A segment's first sample.
    pub fn start(&mut self, a: R) -> R {
        self.turns = R::ZERO;
        self.prev = a;
        a
    }

    /// The segment's next sample: a step beyond ±180 deg is a wrap-around.
    #[inline]
    pub fn push(&mut self, a: R) -> R {
        let d = a - self.prev;
        let half = R::of(180.0);
        if !(d >= -half && d <= half) {
            let full = R::of(360.0);
            self.turns -= full * (d / full).round();
            self.corrected = true;
        }
        self.prev = a;
        a + self.turns
    }

    /// [`EncoderUnwrap::push`] of each of the segment's next samples `a`, into `out` (as long):
    /// blocks without a wrap-around (every step within ±180 deg) take a branch-free loop.
    pub fn extend(&mut self, a: &[R], out: &mut [R]) {
        const BLOCK: usize = 256;
        let half = R::of(180.0);
        for (blk, o) in a.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            let (first, last) = (blk[0], blk[blk.len() - 1]);
            if (first - self.prev).abs() <= half && max_step(blk, |p, q| (q - p).abs()) <= half {
                let turns = self.turns;
                for (o, &v) in o.iter_mut().zip(blk) {
                    *o = v + turns;
                }
                self.prev = last;
            } else {
                for (o, &v) in o.iter_mut().zip(blk) {
                    *o = self.push(v);
                }
            }
        }
    }
}
