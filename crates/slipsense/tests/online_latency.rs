//! Issue 7, "Must show: Latency", in samples fed (not seconds): the simulated run with a
//! belt-speed programme and dropouts (online_support) is fed one sample at a time, and each
//! sample row must come out within a bound computed from the simulator's true patch-centre times
//! (its known revolution period) and the filter margin `m`:
//! - with an encoder, half a revolution after the patch centre plus `m` (the span ends 180 deg
//!   after the centre; its zero-phase values need `m` more samples);
//! - without, the patch centre two revolutions on plus half a revolution, plus `m`: the angle
//!   model needs the next centre, whose local period needs the passage after it, which is only
//!   known not to be spurious half a revolution later (about 2.5 revolutions plus `m`).

mod online_support;

use online_support::{feed, meta, nearest, speed_run, true_centres, without_encoder};
use slipsense::dsp;
use slipsense::online::Event;
use slipsense::recording::Recording;
use slipsense::revolution::PreprocessConfig;
use slipsense::sim::SimRun;

/// The DAQ step of the test run, s.
const DT_S: f64 = 1e-4;
/// Slack on each bound, as a fraction of the true period: the coarse centre (the filtered az's
/// minimum, where the span is centred) lies a few samples from the true one, and a half period
/// is rounded.
const SLACK: f64 = 0.01;
/// Revolutions at the stream's start exempt (the warm-up: the passage scale needs 2048 samples).
const WARM_UP: usize = 3;

/// The filter margin `m` at the test run's rate.
fn margin(cfg: &PreprocessConfig) -> usize {
    dsp::margin(&dsp::butter_lowpass_sos(cfg.filter_order, cfg.cutoff_hz, 1.0 / DT_S).unwrap())
}

/// Feed `rec` sample by sample; for each sample row after the warm-up, the samples fed when it
/// came out and the bound: the index of the first sample at or after `deadline(k)` (k the true
/// revolution of the row), plus `m` and the slack. Returns (revolution, fed, bound) per row.
fn check(run: &SimRun, rec: &Recording, deadline: impl Fn(&[f64], usize) -> Option<f64>) -> Vec<(usize, usize, usize)> {
    let cfg = PreprocessConfig::default();
    let m = margin(&cfg);
    let (events, at) = feed(rec, &meta(run), &cfg, 0, 1);
    let centres = true_centres(run);
    let mut rows = Vec::new();
    let mut first = None;
    for (e, &fed) in events.iter().zip(&at) {
        let Event::Sample(s) = e else { continue };
        if s.revolution < *first.get_or_insert(s.revolution) + WARM_UP {
            continue;
        }
        let k = nearest(&centres, s.t_s);
        assert!((centres[k] - s.t_s).abs() < 2e-3, "rev {} at {} s is a true patch", s.revolution, s.t_s);
        // The last revolutions have no true centres after them: the stream's end settles them.
        let Some(t) = deadline(&centres, k) else { continue };
        let period = centres.get(k + 1).map_or(centres[k] - centres[k - 1], |c| c - centres[k]);
        let bound = rec.t_s.partition_point(|x| *x < t) + m + (SLACK * period / DT_S).ceil() as usize;
        rows.push((s.revolution, fed, bound));
    }
    rows
}

fn assert_within(rows: &[(usize, usize, usize)], what: &str) {
    assert!(rows.len() > 60, "{what}: {} rows checked", rows.len());
    let worst = rows.iter().map(|&(_, fed, bound)| fed as i64 - bound as i64).max().unwrap_or(0);
    println!("{what}: {} rows, worst fed - bound = {worst} samples", rows.len());
    let late: Vec<String> =
        rows.iter().filter(|r| r.1 > r.2).map(|&(rev, fed, bound)| format!("rev {rev}: {fed} > {bound}")).collect();
    assert!(late.is_empty(), "{what}: late rows: {late:?}");
}

#[test]
fn with_an_encoder_a_sample_leaves_within_half_a_revolution_plus_the_margin() {
    let run = speed_run();
    // Half the true period after the centre: the time to turn 180 deg.
    let rows = check(&run, &run.recording, |c, k| Some(c[k] + 0.5 * (c.get(k + 1)? - c[k])));
    assert_within(&rows, "encoder");
    // And not much sooner than that: the bound is the method's, not a loose one.
    let m = margin(&PreprocessConfig::default());
    let early = rows.iter().filter(|&&(_, fed, bound)| fed + 100 + m < bound).count();
    assert_eq!(early, 0, "rows well before their span's end plus m");
}

#[test]
fn without_an_encoder_a_sample_leaves_within_two_and_a_half_revolutions_plus_the_margin() {
    let run = speed_run();
    let rec = without_encoder(&run.recording);
    // The centre two revolutions on, plus half its period: half the last spacing before it or
    // half the next, whichever is longer (the method's period is the last one measured, which
    // lags a speed change).
    let rows = check(&run, &rec, |c, k| {
        let (c1, c2, c3) = (*c.get(k + 1)?, *c.get(k + 2)?, *c.get(k + 3)?);
        Some(c2 + 0.5 * (c2 - c1).max(c3 - c2))
    });
    assert_within(&rows, "no encoder");
}
