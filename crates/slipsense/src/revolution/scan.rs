//! Steps 1 and 4's raw input: the time base, the segments (contiguous stretches of finite
//! samples without a time gap), the clipped runs, and the encoder's unwrapped angle.

use super::*;

/// The median time step: over all steps up to `LEVEL_SAMPLES` of them, else over that many
/// evenly strided steps (exact for a uniform clock, and within the jitter otherwise).
pub(super) fn median_step(t: &[f64]) -> f64 {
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
pub(super) struct Scan {
    /// Maximal runs `[a, b)` of valid samples without a time gap, in order.
    pub(super) raw: Vec<(usize, usize)>,
    /// `break_has_nan[j]`: an invalid sample lies just before raw run `j` (index `raw.len()`: after
    /// the last run).
    pub(super) break_has_nan: Vec<bool>,
    /// Sorted, merged `[start, end]` (inclusive) runs of saturated raw samples over all axes.
    pub(super) clips: Vec<(usize, usize)>,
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
    gap_dt: f64,
    gaps: bool,
    cfg: &PreprocessConfig,
) -> Scan {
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
pub(super) fn scan_clean(axes: [&[f64]; 3], angle: Option<&[f64]>) -> Option<Scan> {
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
pub(super) fn scan_general(
    t: &[f64],
    axes: [&[f64]; 3],
    angle: Option<&[f64]>,
    gap_dt: f64,
    cfg: &PreprocessConfig,
) -> Scan {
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
pub(super) fn segments(raw: &[(usize, usize)], break_has_nan: &[bool], min_len: usize) -> Vec<Segment> {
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
