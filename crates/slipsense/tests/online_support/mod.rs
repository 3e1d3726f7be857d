//! Shared by the online tests: simulated runs with a belt-speed programme and dropouts
//! (`[faults] dropouts`), and feeding a recording to the online path in blocks of seeded random
//! sizes.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::campaign::meta_for_spec;
use slipsense::online::{Block, Event, OnlinePreprocessor};
use slipsense::recording::Recording;
use slipsense::revolution::{PreprocessConfig, RunMeta};
use slipsense::sim::{self, Plan, SimRun};

pub const SEED: u64 = 20_221_024;

/// The test run: belt speed 40 km/h, then up to 70 km/h at 3 m/s^2 (a 2.8 s ramp), held, then
/// down to 50 km/h (1.9 s), held; slip steps; four 20 ms dropouts. About 123 000 DAQ samples at
/// 10 kHz, about 80 revolutions.
pub const SPEED_PLAN_TOML: &str = r#"
[faults]
dropouts = 4
dropout_s = 0.02

[[dataset]]
id = 1
loads_n = [4020.0]
duration_s = 12.3
speed_programme = { kind = "steps", levels_kmh = [40.0, 70.0, 50.0], hold_s = 4.1, accel_mps2 = 3.0 }
programme = { kind = "steps", levels = [-0.03, 0.02, -0.01, 0.03] }
"#;

/// The training run of the model tests: a ramp 45 -> 65 km/h at another load and a slip
/// triangle, without dropouts (its own seed).
pub const TRAIN_PLAN_TOML: &str = r#"
[[dataset]]
id = 2
loads_n = [3500.0]
duration_s = 10.0
speed_programme = { kind = "ramp", from_kmh = 45.0, to_kmh = 65.0, start_s = 1.0, ramp_s = 8.0 }
programme = { kind = "triangle", amplitude = 0.04, periods = 2.0 }
"#;

/// The one run of `toml`, simulated with `seed`.
pub fn simulate(toml: &str, seed: u64) -> SimRun {
    let plan = Plan::from_toml(toml).expect("test plan parses");
    let specs = plan.runs();
    assert_eq!(specs.len(), 1, "one run");
    sim::simulate_run(&plan, &specs[0], 0, seed).expect("simulates")
}

/// The test run (speed programme and dropouts), with seed [`SEED`].
pub fn speed_run() -> SimRun {
    simulate(SPEED_PLAN_TOML, SEED)
}

/// The test run on an AC-coupled (IEPE) chain: the same plan and seed with `[sensor] coupling =
/// "ac"` at `highpass_hz` (issue 19), so its az has no DC level.
pub fn speed_run_ac(highpass_hz: f64) -> SimRun {
    let toml = format!("[sensor]\ncoupling = \"ac\"\nhighpass_hz = {highpass_hz}\n{SPEED_PLAN_TOML}");
    simulate(&toml, SEED)
}

/// The run's meta (name, nominal speed and load), as the campaign gives it.
pub fn meta(run: &SimRun) -> RunMeta {
    meta_for_spec(&run.spec)
}

/// The recording without its encoder.
pub fn without_encoder(rec: &Recording) -> Recording {
    Recording { angle_deg: None, ..rec.clone() }
}

/// The block of `rec` over `r`.
pub fn block(rec: &Recording, r: std::ops::Range<usize>) -> Block<'_> {
    Block::of(rec, r).expect("a range inside the recording")
}

/// Block sizes `1..=max_block` drawn from `seed` that cover `n` samples.
pub fn block_sizes(n: usize, seed: u64, max_block: usize) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sizes = Vec::new();
    let mut i = 0;
    while i < n {
        let k = rng.gen_range(1..=max_block).min(n - i);
        sizes.push(k);
        i += k;
    }
    sizes
}

/// Feed `rec` to a new online pre-processor in blocks of random sizes `1..=max_block` drawn
/// from `seed`; returns the events and, for each, the samples fed when it came out.
pub fn feed(
    rec: &Recording,
    meta: &RunMeta,
    cfg: &PreprocessConfig,
    seed: u64,
    max_block: usize,
) -> (Vec<Event>, Vec<usize>) {
    feed_into(&mut OnlinePreprocessor::new(cfg, meta.clone()).unwrap(), rec, seed, max_block)
}

/// Feed `rec` to `on` in blocks of random sizes `1..=max_block` drawn from `seed`; returns the
/// events and, for each, the samples fed when it came out.
pub fn feed_into(
    on: &mut OnlinePreprocessor,
    rec: &Recording,
    seed: u64,
    max_block: usize,
) -> (Vec<Event>, Vec<usize>) {
    let n = rec.t_s.len();
    let mut events = Vec::new();
    let mut at = Vec::new();
    let mut i = 0;
    for k in block_sizes(n, seed, max_block) {
        on.push(&block(rec, i..i + k)).unwrap();
        i += k;
        while let Some(e) = on.next_event() {
            events.push(e);
            at.push(i);
        }
    }
    on.finish().unwrap();
    while let Some(e) = on.next_event() {
        events.push(e);
        at.push(n);
    }
    (events, at)
}

/// `rec` without the samples within `half_s` of each time in `cuts` (each removal is a gap).
pub fn cut(rec: &Recording, cuts: &[f64], half_s: f64) -> Recording {
    rec.without_samples(|t| cuts.iter().any(|c| (t - c).abs() <= half_s))
}

/// The true patch-centre times of `run` (the simulator's truth), s.
pub fn true_centres(run: &SimRun) -> Vec<f64> {
    run.truth.iter().map(|r| r.t_s).collect()
}

/// Index of the true centre nearest `t`.
pub fn nearest(centres: &[f64], t: f64) -> usize {
    let k = centres.partition_point(|c| *c < t).min(centres.len() - 1);
    if k > 0 && (centres[k - 1] - t).abs() < (centres[k] - t).abs() {
        k - 1
    } else {
        k
    }
}
