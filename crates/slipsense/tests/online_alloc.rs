//! Issue 7, "Memory is bounded, with no allocation per sample in steady state", and issue 21,
//! "No allocation per revolution in steady state": a counting global allocator shows that, after
//! a warm-up, pushing blocks to the online pre-processing and taking its events by reference
//! (`next_event_ref`) allocates nothing at all, whether the blocks hold 1 sample or 1000; the
//! estimator allocates a small constant number of times per revolution (its input row, the
//! prediction, the estimate's run name), the same for both block sizes.
//!
//! One test in this binary: the counter is process-wide.

mod online_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use online_support::{block, meta, simulate, without_encoder, SEED, TRAIN_PLAN_TOML};
use slipsense::learn::ann::AnnParams;
use slipsense::learn::model::{Estimator, Hyperparameters};
use slipsense::online::{OnlineEstimator, OnlinePreprocessor};
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta};
use slipsense::samples::{InputSet, SampleSet};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A run at a constant 40 km/h (the slowest of the tests: the longest revolutions), 16 s, no
/// dropouts.
const STEADY_PLAN_TOML: &str = r#"
[[dataset]]
id = 1
speeds_kmh = [40.0]
loads_n = [4020.0]
duration_s = 16.0
programme = { kind = "steps", levels = [-0.02, 0.02] }
"#;

/// Samples fed before counting starts: the calibration's warm-up and the buffers' growth to
/// their working size (the first drain comes at about 65 000 samples).
const WARM_UP_SAMPLES: usize = 80_000;
/// Allocations allowed per revolution in steady state: none for the pre-processing (events
/// taken by reference, rows reused).
const PER_REV_PRE: f64 = 0.0;
const PER_REV_EST: f64 = 40.0;

/// Feed `rec` in blocks of `size` through `push` (which returns the events it completed);
/// returns the allocations after the warm-up and the events completed after it.
fn count(rec: &Recording, size: usize, mut push: impl FnMut(std::ops::Range<usize>) -> usize) -> (usize, usize) {
    let n = rec.t_s.len();
    let mut i = 0;
    while i < WARM_UP_SAMPLES {
        let k = size.min(WARM_UP_SAMPLES - i);
        push(i..i + k);
        i += k;
    }
    let before = ALLOCS.load(Ordering::Relaxed);
    let mut events = 0;
    while i < n {
        let k = size.min(n - i);
        events += push(i..i + k);
        i += k;
    }
    (ALLOCS.load(Ordering::Relaxed) - before, events)
}

fn preprocessor_allocs(rec: &Recording, m: &RunMeta, size: usize) -> (usize, usize) {
    let mut on = OnlinePreprocessor::new(&PreprocessConfig::default(), m.clone()).unwrap();
    count(rec, size, |r| {
        on.push(&block(rec, r)).unwrap();
        let mut k = 0;
        while on.next_event_ref().is_some() {
            k += 1;
        }
        k
    })
}

fn estimator_allocs(model: &Estimator, rec: &Recording, m: &RunMeta, size: usize) -> (usize, usize) {
    let mut on = OnlineEstimator::with_meta(model.clone(), m.clone()).unwrap();
    count(rec, size, |r| on.push(&block(rec, r)).unwrap().count())
}

fn assert_per_revolution(what: &str, (allocs, revs): (usize, usize), limit: f64) -> f64 {
    assert!(revs >= 20, "{what}: {revs} revolutions counted");
    let per = allocs as f64 / revs as f64;
    println!("{what}: {allocs} allocations over {revs} revolutions ({per:.2} per revolution)");
    assert!(per <= limit, "{what}: {per} allocations per revolution > {limit}");
    per
}

#[test]
fn steady_state_allocates_per_revolution_not_per_sample() {
    println!("seed {SEED} (simulation), {} (training run), {} (fit)", SEED + 2, SEED + 3);
    let run = simulate(STEADY_PLAN_TOML, SEED);
    let m = meta(&run);
    let train = simulate(TRAIN_PLAN_TOML, SEED + 2);
    let cfg = PreprocessConfig::default();
    let set = SampleSet {
        rows: preprocess(&train.recording, &meta(&train), &cfg).unwrap().samples,
        preprocess: Some(cfg),
        plan: None,
    };
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let hyper = Hyperparameters::Ann(AnnParams { hidden: vec![6], stepmax: 50, ..AnnParams::default() });
    let model = Estimator::fit(&set, &rows, &hyper, InputSet::AxAz, SEED + 3).unwrap();
    for (rec, enc) in [(run.recording.clone(), "encoder"), (without_encoder(&run.recording), "no encoder")] {
        let one =
            assert_per_revolution(&format!("pre, {enc}, blocks of 1"), preprocessor_allocs(&rec, &m, 1), PER_REV_PRE);
        let many = assert_per_revolution(
            &format!("pre, {enc}, blocks of 1000"),
            preprocessor_allocs(&rec, &m, 1000),
            PER_REV_PRE,
        );
        // Independent of the block size: 1000 times the pushes, at most one more allocation
        // per revolution.
        assert!(one <= many + 1.0, "{enc}: {one} per revolution with blocks of 1, {many} with 1000");
        let one = assert_per_revolution(
            &format!("estimator, {enc}, blocks of 1"),
            estimator_allocs(&model, &rec, &m, 1),
            PER_REV_EST,
        );
        let many = assert_per_revolution(
            &format!("estimator, {enc}, blocks of 1000"),
            estimator_allocs(&model, &rec, &m, 1000),
            PER_REV_EST,
        );
        assert!(one <= many + 1.0, "{enc}: estimator {one} per revolution with blocks of 1, {many} with 1000");
    }
}
