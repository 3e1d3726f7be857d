//! Compute-alone throughput of `revolution::preprocess` (bench/preprocess.sh): the recordings of a
//! campaign directory are read first (not timed), then every one is pre-processed, best of N.
//!
//! ```text
//! cargo run --release -p slipsense --example bench_preprocess -- DIR [--repeat N]
//! ```
//!
//! Prints one JSON line: `raw_samples`, `revolutions`, `compute_s` (one thread, the recordings in
//! turn, as bench/preprocess_bench.py's `compute` runs) and `compute_parallel_s` (the recordings
//! spread over rayon's threads, as `slipsense preprocess` runs them), each the best of N of the
//! wall clock, and `compute_cpu_s`, the one-thread run's CPU time (Linux
//! `/proc/thread-self/schedstat`; NaN elsewhere), which other jobs on the machine inflate less,
//! and `validate_cpu_s`, the CPU time of the readers' checks (`Recording::validate`) on every
//! recording, which every end-to-end `preprocess` pays once.

use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use slipsense::campaign::resolve_inputs;
use slipsense::recording::{self, ChannelMap, Recording};
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta};

/// This thread's CPU time, s (NaN where `/proc/thread-self/schedstat` is absent).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.first().ok_or("usage: bench_preprocess DIR [--repeat N]")?;
    let repeat: usize = match args.iter().position(|a| a == "--repeat") {
        Some(i) => args.get(i + 1).ok_or("--repeat needs a number")?.parse()?,
        None => 5,
    };
    let inputs = resolve_inputs(&[PathBuf::from(dir)])?;
    let map = ChannelMap::default();
    let recs: Vec<(Recording, RunMeta)> = inputs
        .iter()
        .map(|i| Ok((recording::read(&i.path, &map)?, i.meta.clone())))
        .collect::<Result<_, Box<dyn std::error::Error>>>()?;
    let cfg = PreprocessConfig::default();
    let raw: usize = recs.iter().map(|(r, _)| r.t_s.len()).sum();
    let mut revolutions = 0;
    let mut best_seq = f64::INFINITY;
    let mut best_par = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    let mut best_validate = f64::INFINITY;
    for _ in 0..repeat {
        // The readers' checks (issue 10: finite values, physical ranges, time order), which
        // every reader runs once on what it read: their share of an end-to-end `preprocess`.
        let c0 = thread_cpu_s();
        for (rec, _) in &recs {
            rec.validate()?;
        }
        best_validate = best_validate.min(thread_cpu_s() - c0);
        let (t0, c0) = (Instant::now(), thread_cpu_s());
        let mut n = 0;
        for (rec, meta) in &recs {
            n += preprocess(rec, meta, &cfg)?.samples.len();
        }
        best_seq = best_seq.min(t0.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(thread_cpu_s() - c0);
        revolutions = n;
        let t0 = Instant::now();
        let n_par: usize = recs
            .par_iter()
            .map(|(rec, meta)| preprocess(rec, meta, &cfg).map(|e| e.samples.len()))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .sum();
        best_par = best_par.min(t0.elapsed().as_secs_f64());
        assert_eq!(n, n_par);
    }
    println!(
        "{{\"files\": {}, \"raw_samples\": {raw}, \"revolutions\": {revolutions}, \"compute_s\": {best_seq}, \
         \"compute_cpu_s\": {best_cpu}, \"compute_parallel_s\": {best_par}, \"validate_cpu_s\": {best_validate}, \
         \"threads\": {}}}",
        recs.len(),
        rayon::current_num_threads()
    );
    Ok(())
}
