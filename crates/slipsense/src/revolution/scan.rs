//! Steps 1 and 4's raw input: the time base, the segments (contiguous stretches of finite
//! samples without a time gap), the clipped runs, and the encoder's unwrapped angle.

use super::*;
pub(crate) use slipsense_core::scan::{max_step, Bounds, Clip, EncoderUnwrap, Scanner};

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
    let mut runs: Vec<Clip<f64>> = Vec::new();
    let mut scanner = scanner(cfg, gap_dt);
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

/// Insert the clipped run `c`, if it counts given each axis's `(min, max)`
/// ([`Clip::counts`]), into sorted, merged runs ([`insert_run`]).
pub(crate) fn insert_clip(c: Clip<f64>, runs: &mut Vec<(usize, usize)>, extremes: &[(f64, f64); 3]) {
    if let Some((a, b)) = c.counts(extremes) {
        insert_run(runs, a, b);
    }
}

/// Batch's [`Scanner`]: the clipping settings of `cfg` and the gap threshold `gap_dt`.
pub(crate) fn scanner(cfg: &PreprocessConfig, gap_dt: f64) -> Scanner<f64> {
    Scanner::new(cfg.clip_run, cfg.saturation_g, gap_dt)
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
    // Segment by segment, 0 between segments (never read there): no zero-filling pass over the
    // whole recording first.
    let mut theta = Vec::with_capacity(a.len());
    let mut unwrap = EncoderUnwrap::default();
    for s in segments {
        theta.resize(s.a, 0.0);
        theta.push(unwrap.start(a[s.a]));
        theta.resize(s.b, 0.0);
        unwrap.extend(&a[s.a + 1..s.b], &mut theta[s.a + 1..]);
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
        let mut sliced = vec![0.0; a.len()];
        sliced[0] = fast.start(a[0]);
        fast.extend(&a[1..], &mut sliced[1..]);
        assert_eq!(each, sliced);
        assert!(one.corrected && fast.corrected);
        assert!(each.windows(2).all(|w| (w[1] - w[0] - 1.7).abs() < 1e-9));
    }

    #[test]
    fn clip_tracker_finds_runs_at_the_extremes_and_over_the_level() {
        let cfg = PreprocessConfig { clip_run: 3, saturation_g: Some(9.0), ..Default::default() };
        let x = [1.0, 5.0, 5.0, 5.0, 2.0, 2.0, 2.0, 9.5, 1.0, 5.0, 5.0];
        let mut t = slipsense_core::scan::ClipTracker::new(cfg.clip_run, cfg.saturation_g);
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
            insert_clip(c, &mut kept, &ext);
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
