//! Steps 1 and 4's raw input: the time base, the segments (contiguous stretches of finite
//! samples without a time gap), the clipped runs, and the encoder's unwrapped angle.

use super::*;

/// The median time step: over all steps up to `LEVEL_SAMPLES` of them, else over that many
/// evenly strided steps (exact for a uniform clock, and within the jitter otherwise).
pub(crate) fn median_step(t: &[f64]) -> f64 {
    let steps = t.len().saturating_sub(1);
    let stride = steps.div_ceil(LEVEL_SAMPLES).max(1);
    median((0..steps).step_by(stride).map(|i| t[i + 1] - t[i]).collect())
}

/// Samples per block of the branch-free passes.
pub(super) const CHUNK: usize = 4096;

/// Whether any value is NaN or infinite (all exponent bits set), without a branch per value.
pub(super) fn any_non_finite(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    v.chunks(CHUNK).any(|c| c.iter().fold(0u8, |acc, x| acc | u8::from(x.to_bits() & EXP == EXP)) != 0)
}

/// The largest `f(t[i-1], t[i])` over the steps (NEG_INFINITY for fewer than two values), in
/// eight lanes so that it vectorises; `f` must not produce NaN from finite input.
pub(super) fn max_step(t: &[f64], f: impl Fn(f64, f64) -> f64) -> f64 {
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
pub(super) fn min_max(v: &[f64]) -> (f64, f64) {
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
pub(super) fn merge_runs(mut runs: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    runs.sort_unstable();
    merge_sorted(&mut runs);
    runs
}

/// Insert the inclusive run `[a, b]` into sorted, merged runs, keeping them so (in place).
fn insert_run(runs: &mut Vec<(usize, usize)>, a: usize, b: usize) {
    let i = runs.partition_point(|r| r.0 < a);
    runs.insert(i, (a, b));
    merge_sorted(runs);
}

/// Merge overlapping or touching runs of runs sorted by start, in place.
fn merge_sorted(runs: &mut Vec<(usize, usize)>) {
    let mut w = 0usize;
    for k in 0..runs.len() {
        let r = runs[k];
        match w.checked_sub(1).map(|j| &mut runs[j]) {
            Some(last) if r.0 <= last.1 + 1 => last.1 = last.1.max(r.1),
            _ => {
                runs[w] = r;
                w += 1;
            }
        }
    }
    runs.truncate(w);
}

/// What one pass over the raw samples finds.
#[derive(Debug, PartialEq)]
pub(super) struct Scan {
    /// The segments: the maximal runs of valid samples without a time gap that are long enough
    /// to filter (`min_len`), in order, each with what lies beyond its ends.
    pub(super) segments: Vec<Segment>,
    /// Sorted, merged `[start, end]` (inclusive) runs of saturated raw samples over all axes.
    pub(super) clips: Vec<(usize, usize)>,
    /// Each axis's `(min, max)`; `None` from the clean pass (no run of identical values).
    pub(super) extremes: Option<[(f64, f64); 3]>,
}

/// The scan of the samples: validity (every channel finite), time gaps (`dt > gap_dt`), each
/// axis's extremes, runs of identical values at an extreme and stretches over the saturation
/// level. A recording with every sample finite, no gap and no saturation level (the usual case)
/// takes branch-free passes ([`scan_clean`]); any other the general one-pass loop
/// ([`scan_general`]). Both give the same result.
pub(super) fn scan(
    t: &[f64],
    axes: [&[f64]; 3],
    angle: Option<&[f64]>,
    (gap_dt, gaps): (f64, bool),
    min_len: usize,
    cfg: &PreprocessConfig,
) -> Scan {
    if cfg.saturation_g.is_none() && !gaps {
        if let Some(s) = scan_clean(axes, angle, min_len) {
            return s;
        }
    }
    scan_general(t, axes, angle, gap_dt, min_len, cfg)
}

/// [`scan`] of a recording without gaps or a saturation level, in one branch-free pass: when
/// every sample is finite and no axis holds two equal consecutive values (so no run of identical
/// values, `clip_run >= 2`), the recording is one segment (if long enough) without clipping. `None` otherwise
/// (then the general pass decides).
pub(super) fn scan_clean(axes: [&[f64]; 3], angle: Option<&[f64]>, min_len: usize) -> Option<Scan> {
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
    let mut segments = Segments::default();
    segments.end_run((0, n), min_len);
    Some(segments.finish(Vec::new(), None))
}

/// [`scan`] in one general pass over the samples: the [`Scanner`] over the whole recording, with
/// the clipped runs kept at the end by the recording's own extremes.
pub(super) fn scan_general(
    t: &[f64],
    axes: [&[f64]; 3],
    angle: Option<&[f64]>,
    gap_dt: f64,
    min_len: usize,
    cfg: &PreprocessConfig,
) -> Scan {
    let mut segments = Segments::default();
    let mut runs: Vec<Clip> = Vec::new();
    let mut scanner = Scanner::new(cfg, gap_dt);
    for i in 0..t.len() {
        let x = [axes[0][i], axes[1][i], axes[2][i]];
        let ok = x[0].is_finite() & x[1].is_finite() & x[2].is_finite() & angle.is_none_or(|a| a[i].is_finite());
        let dt = if i > 0 { t[i] - t[i - 1] } else { f64::NAN };
        let (ended, invalid) = scanner.push(i, dt, x, ok, |c| runs.push(c));
        if let Some(r) = ended {
            segments.end_run(r, min_len);
        }
        if invalid {
            segments.bounds.invalid();
        }
    }
    if let Some(r) = scanner.finish(t.len(), |c| runs.push(c)) {
        segments.end_run(r, min_len);
    }
    let extremes = scanner.clip.extremes();
    let runs = runs.into_iter().filter_map(|c| c.counts(&extremes)).collect();
    segments.finish(merge_runs(runs), Some(extremes))
}

/// The segments as the runs of valid samples end ([`Scan::segments`]).
#[derive(Default)]
struct Segments {
    out: Vec<Segment>,
    bounds: Bounds,
}

impl Segments {
    /// A run `[a, b)` of valid samples ends: a segment if long enough to filter, else part of the
    /// break around it.
    fn end_run(&mut self, (a, b): (usize, usize), min_len: usize) {
        if b - a >= min_len {
            let left = self.bounds.keep();
            if let Some(prev) = self.out.last_mut() {
                prev.right = left;
            }
            self.out.push(Segment { a, b, left, right: Bound::End });
        }
    }

    fn finish(mut self, clips: Vec<(usize, usize)>, extremes: Option<[(f64, f64); 3]>) -> Scan {
        if let Some(last) = self.out.last_mut() {
            last.right = self.bounds.tail();
        }
        Scan { segments: self.out, clips, extremes }
    }
}

/// Step 1 on raw samples in order: validity (every channel finite), time gaps (`dt > gap_dt`)
/// and clipping ([`ClipTracker`]). Batch drives it over the whole recording ([`scan_general`]),
/// the online path sample by sample as they come.
#[derive(Debug, Clone)]
pub(crate) struct Scanner {
    gap_dt: f64,
    /// The first sample of the running stretch of valid samples without a gap.
    start: Option<usize>,
    /// The clipping tests.
    pub(crate) clip: ClipTracker,
}

impl Scanner {
    pub(crate) fn new(cfg: &PreprocessConfig, gap_dt: f64) -> Scanner {
        Scanner { gap_dt, start: None, clip: ClipTracker::new(cfg) }
    }

    /// The first sample of the running stretch of valid samples without a gap.
    pub(crate) fn start(&self) -> Option<usize> {
        self.start
    }

    /// The gap threshold, s (online: once the sample interval is known; NaN judges no step a gap).
    pub(crate) fn set_gap_dt(&mut self, gap_dt: f64) {
        self.gap_dt = gap_dt;
    }

    /// Sample `i`, `dt` after the one before (NaN for the first), with the three axes `x` (an
    /// absent axis as az once more, so that validity and clipping are the present axes'), `ok`
    /// when every channel is finite; clipped runs that end go to `out`. Returns the stretch
    /// `[a, i)` it ends (by being invalid, or after a time gap), and whether it is invalid; a
    /// valid sample not in a stretch starts one.
    #[inline]
    pub(crate) fn push(
        &mut self,
        i: usize,
        dt: f64,
        x: [f64; 3],
        ok: bool,
        mut out: impl FnMut(Clip),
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
    pub(crate) fn finish(&mut self, n: usize, mut out: impl FnMut(Clip)) -> Option<(usize, usize)> {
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
pub(crate) struct Clip {
    a: usize,
    b: usize,
    equal: Option<(usize, f64)>,
}

impl Clip {
    /// The run, if it counts as clipping given each axis's `(min, max)`: a run of identical
    /// values only at the extreme of an axis that is not constant (e.g. an absent axis written
    /// as zeros).
    pub(crate) fn counts(self, extremes: &[(f64, f64); 3]) -> Option<(usize, usize)> {
        let at_extreme = |(k, v): (usize, f64)| {
            let (lo, hi) = extremes[k];
            hi > lo && (v == hi || v == lo)
        };
        self.equal.is_none_or(at_extreme).then_some((self.a, self.b))
    }

    /// Insert the run, if it counts, into sorted, merged runs ([`insert_run`]).
    pub(crate) fn insert_into(self, runs: &mut Vec<(usize, usize)>, extremes: &[(f64, f64); 3]) {
        if let Some((a, b)) = self.counts(extremes) {
            insert_run(runs, a, b);
        }
    }
}

/// The clipping tests over valid raw samples in order: each axis's extremes, its runs of
/// identical values (at least `clip_run`), and the stretches at or over `saturation_g`.
#[derive(Debug, Clone)]
pub(crate) struct ClipTracker {
    clip_run: usize,
    level: f64,
    lo: [f64; 3],
    hi: [f64; 3],
    /// The running run of identical values per axis: (first sample, value); NaN: none.
    same: [(usize, f64); 3],
    over_start: Option<usize>,
}

impl ClipTracker {
    pub(crate) fn new(cfg: &PreprocessConfig) -> ClipTracker {
        ClipTracker {
            clip_run: cfg.clip_run,
            level: cfg.saturation_g.unwrap_or(f64::INFINITY),
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
            same: [(0, f64::NAN); 3],
            over_start: None,
        }
    }

    /// Valid sample `i` of the three axes.
    #[inline]
    pub(crate) fn push(&mut self, i: usize, x: [f64; 3], out: &mut impl FnMut(Clip)) {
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
    pub(crate) fn end_runs(&mut self, i: usize, out: &mut impl FnMut(Clip)) {
        for (k, r) in self.same.iter_mut().enumerate() {
            if i - r.0 >= self.clip_run && !r.1.is_nan() {
                out(Clip { a: r.0, b: i - 1, equal: Some((k, r.1)) });
            }
            r.1 = f64::NAN;
        }
    }

    /// A stretch over the saturation level ends before `i`.
    pub(crate) fn end_over(&mut self, i: usize, out: &mut impl FnMut(Clip)) {
        if let Some(o) = self.over_start.take() {
            out(Clip { a: o, b: i - 1, equal: None });
        }
    }

    /// Each axis's `(min, max)` so far.
    pub(crate) fn extremes(&self) -> [(f64, f64); 3] {
        std::array::from_fn(|k| (self.lo[k], self.hi[k]))
    }

    /// The runs still open after sample `now` that already count: a run of identical values of
    /// `clip_run` or more (given the extremes), a stretch over the level. Online, a revolution
    /// is refined while a run that began in its span may still be running.
    pub(crate) fn open_runs(&self, now: usize, extremes: [(f64, f64); 3]) -> impl Iterator<Item = (usize, usize)> + '_ {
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
pub(crate) struct Bounds {
    any_kept: bool,
    nan_since_kept: bool,
}

impl Bounds {
    /// An invalid sample (or a break holding one) since the last kept run.
    pub(crate) fn invalid(&mut self) {
        self.nan_since_kept = true;
    }

    /// A run is kept (long enough to filter): its left bound, which is the previous kept run's
    /// right bound.
    pub(crate) fn keep(&mut self) -> Bound {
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
    pub(crate) fn tail(&self) -> Bound {
        if self.nan_since_kept {
            Bound::Nan
        } else {
            Bound::End
        }
    }
}

/// Step 4's encoder unwrap, streamed: each angle plus the whole turns counted since its segment's
/// first sample, so that each value is exact to its own rounding (a running sum of the steps
/// would accumulate one rounding per sample). Wrapped (0..360) and already unwrapped input both
/// work. Batch ([`unwrap_encoder`]) and online both drive it.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct EncoderUnwrap {
    turns: f64,
    prev: f64,
    /// A wrap-around was corrected (in any segment).
    pub(crate) corrected: bool,
}

impl EncoderUnwrap {
    /// A segment's first sample.
    pub(crate) fn start(&mut self, a: f64) -> f64 {
        self.turns = 0.0;
        self.prev = a;
        a
    }

    /// The segment's next sample: a step beyond ±180 deg is a wrap-around.
    #[inline]
    pub(crate) fn push(&mut self, a: f64) -> f64 {
        let d = a - self.prev;
        if !(-180.0..=180.0).contains(&d) {
            self.turns -= 360.0 * (d / 360.0).round();
            self.corrected = true;
        }
        self.prev = a;
        a + self.turns
    }

    /// [`EncoderUnwrap::push`] of each of the segment's next samples `a`, appended to `out`:
    /// blocks without a wrap-around (every step within ±180 deg) take a branch-free loop.
    pub(crate) fn extend(&mut self, a: &[f64], out: &mut Vec<f64>) {
        const BLOCK: usize = 256;
        for blk in a.chunks(BLOCK) {
            let (first, last) = (blk[0], blk[blk.len() - 1]);
            if (first - self.prev).abs() <= 180.0 && max_step(blk, |p, q| (q - p).abs()) <= 180.0 {
                let turns = self.turns;
                out.extend(blk.iter().map(|&v| v + turns));
                self.prev = last;
            } else {
                out.extend(blk.iter().map(|&v| self.push(v)));
            }
        }
    }
}

/// The encoder's angle, unwrapped within each segment and multiplied by the rolling direction so
/// that it increases.
pub(super) struct Encoder {
    /// Rolled, unwrapped angle, deg (0 outside segments, never read there).
    pub(super) theta: Vec<f64>,
    /// +1 for an increasing encoder, -1 for a decreasing one.
    pub(super) dir: f64,
    /// The input was wrapped into 0..360.
    pub(super) wrapped: bool,
    /// Mean rolled rate over the segments, deg/s.
    pub(super) mean_rate: f64,
}

pub(super) fn unwrap_encoder(a: &[f64], t: &[f64], segments: &[Segment]) -> Option<Encoder> {
    // Written once, segment by segment, 0 between segments (never read there): no zero-filling
    // pass over the whole recording first.
    let mut theta = Vec::with_capacity(a.len());
    let mut unwrap = EncoderUnwrap::default();
    for s in segments {
        theta.resize(s.a, 0.0);
        theta.push(unwrap.start(a[s.a]));
        unwrap.extend(&a[s.a + 1..s.b], &mut theta);
    }
    let corrected = unwrap.corrected;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_unwrap_slices_equal_samples() {
        // A wrapped encoder with wrap-arounds inside blocks and at a block's first sample.
        let a: Vec<f64> = (0..2000).map(|i| (i as f64 * 1.7 + 0.3) % 360.0).collect();
        let mut one = EncoderUnwrap::default();
        let mut each = vec![one.start(a[0])];
        each.extend(a[1..].iter().map(|&v| one.push(v)));
        let mut fast = EncoderUnwrap::default();
        let mut sliced = vec![fast.start(a[0])];
        fast.extend(&a[1..], &mut sliced);
        assert_eq!(each, sliced);
        assert!(one.corrected && fast.corrected);
        assert!(each.windows(2).all(|w| (w[1] - w[0] - 1.7).abs() < 1e-9));
    }

    #[test]
    fn clip_tracker_finds_runs_at_the_extremes_and_over_the_level() {
        let cfg = PreprocessConfig { clip_run: 3, saturation_g: Some(9.0), ..Default::default() };
        let x = [1.0, 5.0, 5.0, 5.0, 2.0, 2.0, 2.0, 9.5, 1.0, 5.0, 5.0];
        let mut t = ClipTracker::new(&cfg);
        let mut runs = Vec::new();
        for (i, &v) in x.iter().enumerate() {
            t.push(i, [v, 0.0, 0.0], &mut |c| runs.push(c));
        }
        t.end_runs(x.len(), &mut |c| runs.push(c));
        t.end_over(x.len(), &mut |c| runs.push(c));
        // Equal runs of 3 at 1..=3 (5) and 4..=6 (2); over the level at 7; the last two 5s are
        // too short; the constant axes never count.
        let ext = t.extremes();
        assert_eq!(ext[0], (1.0, 9.5));
        let mut kept = Vec::new();
        for c in runs {
            c.insert_into(&mut kept, &ext);
        }
        // Neither 5 nor 2 is an extreme of 1..9.5: only the stretch over the level counts.
        assert_eq!(kept, vec![(7, 7)]);
        // With 5 as the axis's maximum, its run counts and merges with nothing.
        let ext5 = [(1.0, 5.0), (0.0, 0.0), (0.0, 0.0)];
        let c = Clip { a: 1, b: 3, equal: Some((0, 5.0)) };
        assert_eq!(c.counts(&ext5), Some((1, 3)));
        assert_eq!(Clip { a: 1, b: 3, equal: Some((1, 0.0)) }.counts(&ext5), None);
    }

    #[test]
    fn bounds_name_what_lies_beyond_each_kept_run() {
        let mut b = Bounds::default();
        assert_eq!(b.keep(), Bound::End);
        assert_eq!(b.keep(), Bound::Gap);
        b.invalid();
        assert_eq!(b.tail(), Bound::Nan);
        assert_eq!(b.keep(), Bound::Nan);
        assert_eq!(b.tail(), Bound::End);
    }
}
