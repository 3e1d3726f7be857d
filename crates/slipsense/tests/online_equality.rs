//! Issue 7, "Must show: Equality": the online path, fed a simulated run with a belt-speed
//! programme (40 -> 70 -> 50 km/h, steps joined by 3 m/s^2 ramps) and dropouts
//! (`[faults] dropouts`) in blocks of seeded random sizes 1..10000, gives batch's sample rows
//! (`t_s`, `omega_rad_s`, all 60 window values) to 1e-9, misses no revolution batch produces
//! after a warm-up of at most 3 revolutions, has none batch lacks, and gives the same ANN and
//! SVR estimates; with and without the encoder.

mod online_support;

use online_support::{
    block, block_sizes, cut, feed, meta, nearest, simulate, speed_run, speed_run_ac, true_centres, without_encoder,
    SEED, TRAIN_PLAN_TOML,
};
use slipsense::learn::ann::AnnParams;
use slipsense::learn::model::{Estimator, Hyperparameters};
use slipsense::learn::svr::SvrParams;
use slipsense::online::{Event, OnlineEstimator, SkipReason};
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta};
use slipsense::samples::{InputSet, Sample, SampleSet};

/// Revolutions at the stream's start the online path may lose (its warm-up).
const WARM_UP: usize = 3;
/// Largest block fed.
const MAX_BLOCK: usize = 10_000;
/// Agreement required between online and batch.
const TOL: f64 = 1e-9;

/// Batch's and online's samples of `rec`, and online's events.
fn both(rec: &Recording, meta: &RunMeta, seed: u64) -> (Vec<Sample>, Vec<Sample>, Vec<Event>) {
    let cfg = PreprocessConfig::default();
    let batch = preprocess(rec, meta, &cfg).unwrap();
    let (events, _) = feed(rec, meta, &cfg, seed, MAX_BLOCK);
    let online = samples_of(&events);
    (batch.samples, online, events)
}

/// The sample rows among online events.
fn samples_of(events: &[Event]) -> Vec<Sample> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Sample(s) => Some((**s).clone()),
            _ => None,
        })
        .collect()
}

fn assert_equal(batch: &[Sample], online: &[Sample], what: &str) {
    let first = batch.first().map_or(0, |s| s.revolution);
    let mut matched = 0;
    for b in batch {
        let Some(o) = online.iter().find(|o| o.revolution == b.revolution) else {
            assert!(
                b.revolution < first + WARM_UP,
                "{what}: online misses revolution {} after the warm-up",
                b.revolution
            );
            continue;
        };
        // Both NaN: an axis the recording lacks (its window is NaN in both paths).
        let close = |x: f64, y: f64| (x - y).abs() <= TOL || (x.is_nan() && y.is_nan());
        assert!(close(o.t_s, b.t_s), "{what}: rev {} t_s {} vs {}", b.revolution, o.t_s, b.t_s);
        assert!(
            close(o.omega_rad_s, b.omega_rad_s),
            "{what}: rev {} omega {} vs {}",
            b.revolution,
            o.omega_rad_s,
            b.omega_rad_s
        );
        for (j, (ow, bw)) in [(&o.ax, &b.ax), (&o.ay, &b.ay), (&o.az, &b.az)].into_iter().enumerate() {
            for (i, (ov, bv)) in ow.iter().zip(bw.iter()).enumerate() {
                assert!(close(*ov, *bv), "{what}: rev {} axis {j} angle {i}: {ov} vs {bv}", b.revolution);
            }
        }
        matched += 1;
    }
    // Online has no revolution batch lacks.
    for o in online {
        assert!(
            batch.iter().any(|b| b.revolution == o.revolution),
            "{what}: online revolution {} not in batch",
            o.revolution
        );
    }
    assert!(matched + WARM_UP >= batch.len(), "{what}: {matched} of {} matched", batch.len());
}

/// The run's wheel speed covers the programme: its slowest and fastest samples differ by
/// about 70/40 (the belt's 40 and 70 km/h).
fn assert_speed_change(batch: &[Sample]) {
    let (lo, hi) = batch
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s.omega_rad_s), hi.max(s.omega_rad_s)));
    assert!(hi / lo > 1.6, "wheel speed {lo}..{hi} rad/s: the programme's 40 -> 70 km/h is in the samples");
}

#[test]
fn online_samples_equal_batch_with_gaps_and_a_speed_programme() {
    println!("seed {SEED} (simulation and block sizes)");
    let run = speed_run();
    let m = meta(&run);
    let (batch, online, events) = both(&run.recording, &m, SEED);
    let gaps = events.iter().filter(|e| matches!(e, Event::Skip { reason: SkipReason::Gap, .. })).count();
    println!("with encoder: batch {} samples, online {}, {gaps} gap skips", batch.len(), online.len());
    assert!(batch.len() > 60, "{} samples", batch.len());
    assert!(gaps > 0, "the dropouts cost revolutions");
    assert_speed_change(&batch);
    assert_equal(&batch, &online, "encoder");
}

#[test]
fn online_samples_equal_batch_without_encoder() {
    println!("seed {SEED} (simulation), {} (block sizes)", SEED + 1);
    let run = speed_run();
    let rec = without_encoder(&run.recording);
    let m = meta(&run);
    let (batch, online, events) = both(&rec, &m, SEED + 1);
    let gaps = events.iter().filter(|e| matches!(e, Event::Skip { reason: SkipReason::Gap, .. })).count();
    println!("without encoder: batch {} samples, online {}, {gaps} gap skips", batch.len(), online.len());
    assert!(batch.len() > 60, "{} samples", batch.len());
    assert!(gaps > 0, "the dropouts cost revolutions");
    assert_speed_change(&batch);
    assert_equal(&batch, &online, "no encoder");
}

/// Issue 19: the same on an AC-coupled (IEPE) chain, whose az has no DC level (its median is
/// near 0): online equals batch with and without the encoder, at corners of 0.1 and 1 Hz, and
/// both find the revolutions of the DC twin.
#[test]
fn online_samples_equal_batch_on_an_ac_coupled_chain() {
    let dc = speed_run();
    let m = meta(&dc);
    let dc_batch = preprocess(&dc.recording, &m, &PreprocessConfig::default()).unwrap().samples;
    for (k, hz) in [0.1, 1.0].into_iter().enumerate() {
        let seed = SEED + 10 + k as u64;
        println!("seed {SEED} (simulation), {seed} (block sizes), AC at {hz} Hz");
        let run = speed_run_ac(hz);
        let mut az = run.recording.az_g.clone();
        az.sort_by(f64::total_cmp);
        let median = az[az.len() / 2];
        assert!(median.abs() < 5.0, "AC: az median {median} g (DC: about 40-120 g)");
        for (rec, what) in [(run.recording.clone(), "AC, encoder"), (without_encoder(&run.recording), "AC, no encoder")]
        {
            let (batch, online, _) = both(&rec, &m, seed);
            println!(
                "{what} {hz} Hz: batch {} samples, online {}, DC twin {}",
                batch.len(),
                online.len(),
                dc_batch.len()
            );
            assert_speed_change(&batch);
            assert_equal(&batch, &online, what);
            let revs = |v: &[Sample]| v.iter().map(|s| s.revolution).collect::<Vec<_>>();
            assert_eq!(revs(&batch), revs(&dc_batch), "{what} {hz} Hz: the DC twin's revolutions");
        }
    }
}

#[test]
fn online_samples_equal_batch_for_a_single_axis_radial_sensor() {
    // A recording with az_g only (issue 9): both paths give NaN ax, ay windows and the same az.
    println!("seed {SEED} (simulation), {} (block sizes)", SEED + 2);
    let run = speed_run();
    let mut rec = run.recording.clone();
    (rec.ax_g, rec.ay_g) = (None, None);
    let m = meta(&run);
    for (rec, what, seed) in
        [(rec.clone(), "az only", SEED + 2), (without_encoder(&rec), "az only, no encoder", SEED + 3)]
    {
        let (batch, online, _) = both(&rec, &m, seed);
        println!("{what}: batch {} samples, online {}", batch.len(), online.len());
        assert!(batch.len() > 60, "{} samples", batch.len());
        assert!(batch.iter().chain(&online).all(|s| s.ax.iter().chain(&s.ay).all(|v| v.is_nan())));
        assert!(batch.iter().chain(&online).all(|s| s.az.iter().all(|v| v.is_finite())));
        assert_equal(&batch, &online, what);
        // The az windows are those of the three-axis recording (each axis is filtered alone).
        let with_axes = if what == "az only" { run.recording.clone() } else { without_encoder(&run.recording) };
        let full = preprocess(&with_axes, &m, &PreprocessConfig::default()).unwrap().samples;
        assert_eq!(full.len(), batch.len(), "{what}");
        for (a, b) in full.iter().zip(&batch) {
            assert_eq!(
                (a.revolution, a.t_s.to_bits(), a.az.map(f64::to_bits)),
                (b.revolution, b.t_s.to_bits(), b.az.map(f64::to_bits))
            );
        }
    }
}

/// A revolution alone in its segment: two short gaps (12 ms) cut the passages before and after
/// it, so it has no single-revolution neighbour and its local period is the fallback. Batch and
/// online agree there (the fallback is the last single-revolution spacing before it, which both
/// know), at the 40 km/h hold and in the 40 -> 70 km/h ramp, with and without the encoder; at
/// the hold the wheel speed of that revolution is the simulator's `2 pi / period`.
#[test]
fn a_revolution_between_two_gaps_equals_batch() {
    println!("seed {SEED} (simulation), {} (block sizes)", SEED + 6);
    let run = speed_run();
    let centres = true_centres(&run);
    // 2.0 s: the 40 km/h hold, a second from a slip step; 5.5 s: the ramp up.
    let (hold, ramp) = (nearest(&centres, 2.0), nearest(&centres, 5.5));
    let cuts = [centres[hold - 1], centres[hold + 1], centres[ramp - 1], centres[ramp + 1]];
    let rec = cut(&run.recording, &cuts, 0.006);
    let m = meta(&run);
    for (rec, what) in [(without_encoder(&rec), "no encoder"), (rec.clone(), "encoder")] {
        let (batch, online, _) = both(&rec, &m, SEED + 6);
        for k in [hold, ramp] {
            let s = batch.iter().find(|s| (s.t_s - centres[k]).abs() < 2e-3);
            assert!(s.is_some(), "{what}: batch has the revolution at {} s", centres[k]);
        }
        assert_equal(&batch, &online, what);
        let s = batch.iter().find(|s| (s.t_s - centres[hold]).abs() < 2e-3).unwrap();
        let truth = std::f64::consts::TAU / (centres[hold + 1] - centres[hold]);
        println!("{what}: isolated revolution at {:.4} s: omega {} rad/s, truth {truth}", s.t_s, s.omega_rad_s);
        assert!((s.omega_rad_s / truth - 1.0).abs() < 0.01, "{what}: omega {} vs {truth}", s.omega_rad_s);
    }
}

/// A model fitted on the batch samples of the training run (another programme, load and seed).
fn fitted(hyper: Hyperparameters) -> Estimator {
    let cfg = PreprocessConfig::default();
    let train = simulate(TRAIN_PLAN_TOML, SEED + 2);
    let samples = preprocess(&train.recording, &meta(&train), &cfg).unwrap().samples;
    let set = SampleSet { rows: samples, preprocess: Some(cfg), plan: None };
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    assert!(rows.len() > 40, "{} training rows", rows.len());
    Estimator::fit(&set, &rows, &hyper, InputSet::AxAz, SEED + 3).unwrap()
}

/// The model's estimates online (`OnlineEstimator`, blocks of random sizes) and in batch
/// (`Estimator::predict` on batch's samples) agree per revolution.
fn assert_estimates_equal(model: &Estimator, rec: &Recording, m: &RunMeta, seed: u64, what: &str) {
    let batch = preprocess(rec, m, &model.preprocess).unwrap().samples;
    let first = batch.first().map_or(0, |s| s.revolution);
    let set = SampleSet { rows: batch, preprocess: Some(model.preprocess.clone()), plan: None };
    let predicted = model.predict(&set).unwrap();
    let mut on = OnlineEstimator::with_meta(model.clone(), m.clone()).unwrap();
    let mut estimates = Vec::new();
    let mut i = 0;
    for k in block_sizes(rec.t_s.len(), seed, MAX_BLOCK) {
        estimates.extend(on.push(&block(rec, i..i + k)).unwrap());
        i += k;
    }
    estimates.extend(on.finish().unwrap());
    let spread = predicted.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    assert!(spread.1 - spread.0 > 1e-4, "{what}: the model's predictions vary ({spread:?})");
    let mut matched = 0;
    for (s, p) in set.rows.iter().zip(&predicted) {
        let Some(e) = estimates.iter().find(|e| e.revolution == s.revolution) else {
            assert!(s.revolution < first + WARM_UP, "{what}: no estimate of revolution {}", s.revolution);
            continue;
        };
        assert!(e.flag.is_empty() || !e.flag.starts_with("skip"), "{what}: rev {} flagged {}", s.revolution, e.flag);
        assert!((e.slip_pred - p).abs() <= TOL, "{what}: rev {} online {} batch {p}", s.revolution, e.slip_pred);
        matched += 1;
    }
    // Every estimate of a sample is one of batch's.
    let samples = estimates.iter().filter(|e| !e.flag.starts_with("skip")).count();
    assert_eq!(samples, matched, "{what}: online estimates of revolutions batch lacks");
    println!("{what}: {matched} of {} revolutions agree to {TOL}", set.rows.len());
}

#[test]
fn ann_and_svr_estimates_equal_batch_with_and_without_encoder() {
    println!("seed {SEED} (test run), {} (training run), {} (fit)", SEED + 2, SEED + 3);
    let ann = fitted(Hyperparameters::Ann(AnnParams { hidden: vec![6], stepmax: 300, ..AnnParams::default() }));
    let svr = fitted(Hyperparameters::Svr(SvrParams::default()));
    let run = speed_run();
    let m = meta(&run);
    let bare = without_encoder(&run.recording);
    for (model, name) in [(&ann, "ann"), (&svr, "svr")] {
        assert_estimates_equal(model, &run.recording, &m, SEED + 4, &format!("{name}, encoder"));
        assert_estimates_equal(model, &bare, &m, SEED + 5, &format!("{name}, no encoder"));
    }
}

#[test]
fn a_gap_of_1e9_s_is_a_gap_in_seconds_not_a_count_of_revolutions() {
    // Issue 10, cause 11: a 1e9 s gap was reported as "7760497736 skipped", and the online path
    // queued one skip event per revolution inside it.
    println!("seed {SEED} (simulation and block sizes)");
    let run = speed_run();
    let mut rec = run.recording.clone();
    let mid = rec.t_s.len() / 2;
    for t in &mut rec.t_s[mid..] {
        *t += 1e9;
    }
    let m = meta(&run);
    let cfg = PreprocessConfig::default();
    let before = preprocess(&run.recording, &m, &cfg).unwrap();
    let batch = preprocess(&rec, &m, &cfg).unwrap();
    // The run's own dropouts, and one more.
    assert_eq!(batch.gaps.count, before.gaps.count + 1);
    let added = batch.gaps.seconds - before.gaps.seconds;
    assert!((added - 1e9).abs() < 1.0, "{added} s");
    // One revolution's span holds each edge of the gap: at most two more skips.
    assert!(batch.skipped.gap <= before.skipped.gap + 2, "{} against {}", batch.skipped, before.skipped);
    assert!(batch.skipped.total() <= before.skipped.total() + 2, "{}", batch.skipped);
    let (events, _) = feed(&rec, &m, &cfg, SEED, MAX_BLOCK);
    let skips = events.iter().filter(|e| matches!(e, Event::Skip { reason: SkipReason::Gap, .. })).count();
    assert_eq!(skips, batch.skipped.gap, "online and batch count the same gap skips");
    assert!(events.len() <= batch.samples.len() + batch.skipped.total() + batch.edge, "{} events", events.len());
    let revs = |s: &[Sample]| s.iter().map(|s| s.revolution).max().unwrap_or(0);
    let online = samples_of(&events);
    // The revolution index still follows the wheel through the gap: about 8e9 turns at the
    // run's 0.11-0.20 s periods. Across a gap it is an estimate from each path's local period
    // there, which differ by a few per cent over 1e9 s.
    for (what, r) in [("batch", revs(&batch.samples)), ("online", revs(&online))] {
        assert!((5_000_000_000..10_000_000_000).contains(&r), "{what}: {r}");
    }
}
