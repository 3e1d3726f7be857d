//! `learn::Progress::cancelled` (issue 11, "Ctrl-C interrupts a long fit"): the ANN, GBM and RF
//! fits ask it where they report progress and stop with `LearnError::Cancelled`; a fit never
//! cancelled is unchanged, bit for bit.

use std::sync::atomic::{AtomicU64, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::learn::ann::AnnParams;
use slipsense::learn::gbm::GbmParams;
use slipsense::learn::rf::RfParams;
use slipsense::learn::{Fit, LearnError, Matrix, Params, Predict, Progress};

/// Counts the `cancelled` calls and says yes from call `after` on.
struct CancelAfter {
    calls: AtomicU64,
    after: u64,
}

impl CancelAfter {
    fn new(after: u64) -> CancelAfter {
        CancelAfter { calls: AtomicU64::new(0), after }
    }
    fn calls(&self) -> u64 {
        self.calls.load(Ordering::Relaxed)
    }
}

impl Progress for CancelAfter {
    fn update(&self, _done: u64, _total: u64) {}
    fn cancelled(&self) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed) + 1 >= self.after
    }
}

/// 300 rows of 6 inputs in [0, 1] with a smooth target (seed 11).
fn data() -> (Matrix, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (n, p) = (300, 6);
    let x: Vec<f64> = (0..n * p).map(|_| rng.gen::<f64>()).collect();
    let y: Vec<f64> = (0..n).map(|i| x[i * p] * 0.5 + (x[i * p + 1] * 3.0).sin() * 0.2).collect();
    (Matrix::new(x, n, p).unwrap(), y)
}

fn assert_cancelled<M: std::fmt::Debug>(r: Result<M, LearnError>, at_most: usize) {
    match r {
        Err(LearnError::Cancelled { steps }) => assert!(steps <= at_most, "{steps} steps > {at_most}"),
        other => panic!("expected Cancelled, got {other:?}"),
    }
}

#[test]
fn gbm_asks_every_tree_and_stops() {
    let (x, y) = data();
    let p = GbmParams { trees: 200, ..GbmParams::default() }.check().unwrap();
    let never = CancelAfter::new(u64::MAX);
    let m = p.fit_with_progress(&x, &y, 1, &never).unwrap();
    assert!(never.calls() >= 200, "{} calls for 200 trees", never.calls());
    assert_eq!(m.predict(&x).unwrap(), p.fit(&x, &y, 1).unwrap().predict(&x).unwrap());
    let stop = CancelAfter::new(10);
    assert_cancelled(p.fit_with_progress(&x, &y, 1, &stop), 10);
    assert_eq!(stop.calls(), 10);
}

#[test]
fn rf_asks_before_every_tree_and_stops() {
    let (x, y) = data();
    let p = RfParams { trees: 40, ..RfParams::default() }.check().unwrap();
    let never = CancelAfter::new(u64::MAX);
    let m = p.fit_with_progress(&x, &y, 1, &never).unwrap();
    assert!(never.calls() >= 40, "{} calls for 40 trees", never.calls());
    assert_eq!(m.predict(&x).unwrap(), p.fit(&x, &y, 1).unwrap().predict(&x).unwrap());
    assert_cancelled(p.fit_with_progress(&x, &y, 1, &CancelAfter::new(1)), 40);
}

#[test]
fn ann_asks_every_256_steps_and_stops() {
    let (x, y) = data();
    // A threshold it cannot reach, so that it makes its 2048 updates (R counting: stepmax - 1).
    let p = AnnParams { stepmax: 2049, threshold: 1e-12, ..AnnParams::default() }.check().unwrap();
    let never = CancelAfter::new(u64::MAX);
    let m = p.fit_with_progress(&x, &y, 1, &never).unwrap();
    assert_eq!(never.calls(), 8);
    assert_eq!(m.predict(&x).unwrap(), p.fit(&x, &y, 1).unwrap().predict(&x).unwrap());
    assert_cancelled(p.fit_with_progress(&x, &y, 1, &CancelAfter::new(2)), 512);
}
