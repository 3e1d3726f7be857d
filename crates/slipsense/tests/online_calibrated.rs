//! Issue 21, "Online equals batch, with every difference named": given batch's calibration
//! (`Extraction::calibration`), the online path, fed in blocks of seeded random sizes, gives
//! every one of batch's revolutions from the first (no warm-up): the same revolution indices,
//! the same skips by reason, the same edge count, and `t_s`, `omega_rad_s` and the 60 window
//! values equal to within the zero-phase filter's backward margin (1e-12 of the signal's
//! scale). Beside online_equality.rs (running calibration, gaps, speed programmes): a jittered
//! clock, clipping (runs of identical values at an axis's extreme, and a saturation level),
//! non-finite samples, both sensor chains, with and without the encoder.

mod online_support;

use online_support::{feed_into, meta, speed_run, speed_run_ac, without_encoder, SEED};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::online::{Event, OnlinePreprocessor, SkipReason};
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta, Skipped};

/// Largest block fed.
const MAX_BLOCK: usize = 5000;
/// The backward margin's bound, relative to the largest |value| of a quantity over the run.
const REL: f64 = 1e-12;

/// What one path gave: the samples' (revolution, t_s, omega, 60 window values), the skips by
/// reason, and the edge count.
struct Outcome {
    rows: Vec<(usize, f64, f64, Vec<f64>)>,
    skipped: Skipped,
    edge: usize,
}

fn window(s: &slipsense::samples::Sample) -> Vec<f64> {
    s.ax.iter().chain(s.ay.iter()).chain(s.az.iter()).copied().collect()
}

fn batch(rec: &Recording, m: &RunMeta, cfg: &PreprocessConfig) -> (Outcome, slipsense::revolution::Calibration) {
    let ex = preprocess(rec, m, cfg).unwrap();
    let rows = ex.samples.iter().map(|s| (s.revolution, s.t_s, s.omega_rad_s, window(s))).collect();
    (Outcome { rows, skipped: ex.skipped, edge: ex.edge }, ex.calibration)
}

fn online(rec: &Recording, m: &RunMeta, cfg: &PreprocessConfig, cal: slipsense::revolution::Calibration) -> Outcome {
    let mut on = OnlinePreprocessor::with_calibration(cfg, m.clone(), cal).unwrap();
    let (events, _) = feed_into(&mut on, rec, SEED + 7, MAX_BLOCK);
    let edge = on.edge();
    let mut rows = Vec::new();
    let mut skipped = Skipped::default();
    for e in events {
        match e {
            Event::Sample(s) => rows.push((s.revolution, s.t_s, s.omega_rad_s, window(&s))),
            Event::Skip { reason, .. } => match reason {
                SkipReason::NoPatch => skipped.no_patch += 1,
                SkipReason::Width => skipped.width += 1,
                SkipReason::Gap => skipped.gap += 1,
                SkipReason::Saturation => skipped.saturation += 1,
                SkipReason::Nan => skipped.nan += 1,
            },
        }
    }
    Outcome { rows, skipped, edge }
}

/// The largest |x| of a quantity over the rows (at least 1e-300).
fn scale(rows: &[(usize, f64, f64, Vec<f64>)], f: impl Fn(&(usize, f64, f64, Vec<f64>)) -> Vec<f64>) -> f64 {
    rows.iter().flat_map(f).filter(|v| v.is_finite()).fold(1e-300, |a, v| a.max(v.abs()))
}

fn assert_same(rec: &Recording, m: &RunMeta, cfg: &PreprocessConfig, what: &str) -> usize {
    let (b, cal) = batch(rec, m, cfg);
    let o = online(rec, m, cfg, cal);
    let revs = |x: &Outcome| x.rows.iter().map(|r| r.0).collect::<Vec<_>>();
    assert_eq!(revs(&o), revs(&b), "{what}: revolutions");
    assert_eq!(o.skipped, b.skipped, "{what}: skips by reason");
    assert_eq!(o.edge, b.edge, "{what}: incomplete revolutions at the ends");
    let (st, sw) = (scale(&b.rows, |r| vec![r.1]), scale(&b.rows, |r| vec![r.2]));
    let sv = scale(&b.rows, |r| r.3.clone());
    let mut worst = [0.0f64; 3];
    for (x, y) in o.rows.iter().zip(&b.rows) {
        let close = |p: f64, q: f64, s: f64| (p.is_nan() && q.is_nan()) || (p - q).abs() <= REL * s;
        assert!(close(x.1, y.1, st), "{what}: rev {} t_s {} vs {}", y.0, x.1, y.1);
        assert!(close(x.2, y.2, sw), "{what}: rev {} omega {} vs {}", y.0, x.2, y.2);
        for (j, (p, q)) in x.3.iter().zip(&y.3).enumerate() {
            assert!(close(*p, *q, sv), "{what}: rev {} window value {j}: {p} vs {q}", y.0);
            if p.is_finite() {
                worst[2] = worst[2].max((p - q).abs() / sv);
            }
        }
        worst[0] = worst[0].max((x.1 - y.1).abs() / st);
        worst[1] = worst[1].max((x.2 - y.2).abs() / sw);
    }
    println!(
        "{what}: {} samples, skips {}, worst relative difference t_s {:.1e}, omega {:.1e}, window {:.1e}",
        b.rows.len(),
        b.skipped,
        worst[0],
        worst[1],
        worst[2]
    );
    assert!(!b.rows.is_empty(), "{what}: batch gave no sample");
    b.rows.len()
}

/// `rec` with each time step jittered by up to ±`frac` of the nominal step (seeded), so the
/// median step is not the nominal one and no two steps are equal.
fn jittered(rec: &Recording, frac: f64, seed: u64) -> Recording {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dt = rec.t_s[1] - rec.t_s[0];
    let t: Vec<f64> = rec.t_s.iter().map(|&t| t + dt * frac * rng.gen_range(-1.0..1.0)).collect();
    Recording { t_s: t, ..rec.clone() }
}

/// `rec` with ax clamped to ±`limit` g (runs of identical values at its extremes: clipping).
fn clamped_ax(rec: &Recording, limit: f64) -> Recording {
    let ax = rec.ax_g.as_ref().map(|v| v.iter().map(|x| x.clamp(-limit, limit)).collect());
    Recording { ax_g: ax, ..rec.clone() }
}

/// `rec` with non-finite az at the given sample indices.
fn with_non_finite(rec: &Recording, at: &[(usize, f64)]) -> Recording {
    let mut r = rec.clone();
    for &(i, v) in at {
        r.az_g[i] = v;
    }
    r
}

#[test]
fn online_with_batchs_calibration_equals_batch_on_both_chains_with_and_without_encoder() {
    println!("seed {SEED} (simulation), {} (block sizes)", SEED + 7);
    let cfg = PreprocessConfig::default();
    for (run, chain) in [(speed_run(), "DC"), (speed_run_ac(0.5), "AC 0.5 Hz")] {
        let m = meta(&run);
        assert_same(&run.recording, &m, &cfg, &format!("{chain}, encoder"));
        assert_same(&without_encoder(&run.recording), &m, &cfg, &format!("{chain}, no encoder"));
    }
}

#[test]
fn online_with_batchs_calibration_equals_batch_on_a_jittered_clock() {
    let cfg = PreprocessConfig::default();
    for (run, chain) in [(speed_run(), "DC"), (speed_run_ac(0.5), "AC")] {
        let m = meta(&run);
        let rec = jittered(&run.recording, 0.2, SEED + 11);
        assert_same(&rec, &m, &cfg, &format!("{chain}, jitter 20 %, encoder"));
        assert_same(&without_encoder(&rec), &m, &cfg, &format!("{chain}, jitter 20 %, no encoder"));
    }
}

#[test]
fn online_with_batchs_calibration_equals_batch_with_clipping() {
    let run = speed_run();
    let m = meta(&run);
    let ax = run.recording.ax_g.as_ref().unwrap();
    let peak = ax.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // Clamped at 80 % of the peak: only the strongest revolutions clip.
    let rec = clamped_ax(&run.recording, 0.8 * peak);
    let cfg = PreprocessConfig::default();
    let (b, _) = batch(&rec, &m, &cfg);
    assert!(b.skipped.saturation > 0, "the clamp makes saturation skips: {}", b.skipped);
    assert_same(&rec, &m, &cfg, "ax clamped at 80 % of its peak");
    // A saturation level under az's peak.
    let az_peak = run.recording.az_g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let level = PreprocessConfig { saturation_g: Some(0.9 * az_peak), ..cfg };
    let (b, _) = batch(&run.recording, &m, &level);
    assert!(b.skipped.saturation > 0, "the level makes saturation skips: {}", b.skipped);
    assert_same(&run.recording, &m, &level, "saturation_g at 90 % of az's peak");
}

#[test]
fn online_with_batchs_calibration_equals_batch_across_non_finite_samples() {
    let run = speed_run();
    let m = meta(&run);
    let n = run.recording.t_s.len();
    let at = [(n / 5, f64::NAN), (n / 5 + 1, f64::NAN), (n / 2, f64::INFINITY), (4 * n / 5, f64::NEG_INFINITY)];
    let rec = with_non_finite(&run.recording, &at);
    let cfg = PreprocessConfig::default();
    let (b, _) = batch(&rec, &m, &cfg);
    assert!(b.skipped.nan > 0, "the non-finite samples make nan skips: {}", b.skipped);
    for (r, what) in [(rec.clone(), "encoder"), (without_encoder(&rec), "no encoder")] {
        assert_same(&r, &m, &cfg, &format!("non-finite az, {what}"));
    }
    let ac = speed_run_ac(0.5);
    assert_same(&with_non_finite(&ac.recording, &at), &meta(&ac), &cfg, "non-finite az, AC");
}
