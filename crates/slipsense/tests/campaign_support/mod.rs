//! Shared by the tests that simulate a whole plan and pre-process every run with the default
//! settings (pipeline_paper.rs, preprocess_chains.rs, paper_calibrated.rs).
// Each test binary uses part of it.
#![allow(dead_code)]

use rayon::prelude::*;
use slipsense::revolution::{preprocess, Extraction, PreprocessConfig};
use slipsense::sim::{self, Plan, SimRun};

/// Every run of `plan` simulated with `seed` and pre-processed with the defaults, in plan order.
pub fn campaign(plan: &Plan, seed: u64) -> Vec<(SimRun, Extraction)> {
    sim::simulate_all(plan, seed)
        .unwrap()
        .into_par_iter()
        .map(|s| {
            let meta = slipsense::campaign::meta_for_spec(&s.spec);
            let ex = preprocess(&s.recording, &meta, &PreprocessConfig::default()).unwrap();
            (s, ex)
        })
        .collect()
}

/// The median (NaN for no values).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}
