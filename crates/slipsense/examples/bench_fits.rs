//! Fit benchmark on the real protocol jobs: CPU time per fit, and a fingerprint of each fit's
//! test predictions so a speed change can be checked to leave every result bit-identical.
//!
//! ```text
//! cargo run -p slipsense --example bench_fits -- --samples ds_all_samples.csv
//!     [--protocol cv10|table2] [--regressor ann,svr] [--inputs az,ax,az] [--fold 1,2]
//!     [--jobs 0,5,9] [--limit N] [--threads 1] [--set stepmax=200] [--repeat 1]
//! ```
//!
//! Jobs are those of `slipsense evaluate --protocol ...` with the default seed (20221024), in
//! their order, filtered by regressor, input set (`;`-separated, since input sets contain commas),
//! fold (1-based) and index. They run one after another in a rayon pool of `--threads` threads
//! (the fits' internal parallelism). One JSON line per fit: label, steps, CPU seconds of the
//! whole process during the fit (all threads, from /proc/self/task/*/schedstat), wall seconds,
//! test RMSE and an FNV-1a hash of the prediction bits. `--repeat N` runs each fit N times and
//! reports the least CPU and wall seconds (the least disturbed run on a shared machine), after
//! checking that every repeat predicted the same bits.

use std::error::Error;
use std::path::Path;
use std::time::Instant;

use slipsense::eval::protocol::{self, Protocol};
use slipsense::learn::model::Hyperparameters;
use slipsense::samples::SampleSet;

/// Sum of the run times (ns) of every thread of this process, from schedstat.
fn cpu_ns() -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next().and_then(|v| v.parse::<u64>().ok()))
        .sum()
}

fn fnv(values: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

fn list(v: &str) -> Vec<String> {
    v.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut samples = "ds_all_samples.csv".to_string();
    let mut proto = "cv10".to_string();
    let (mut regs, mut inputs, mut folds, mut idx) = (vec![], vec![], vec![], vec![]);
    let (mut limit, mut threads, mut repeat) = (usize::MAX, 1usize, 1usize);
    let mut sets: Vec<(String, String)> = vec![];
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next().ok_or(format!("{a} needs a value"))?;
        match a.as_str() {
            "--samples" => samples = v.clone(),
            "--protocol" => proto = v.clone(),
            "--regressor" => regs = list(v),
            "--inputs" => inputs = v.split(';').map(|s| s.trim().to_string()).collect(),
            "--fold" => folds = list(v).iter().map(|s| s.parse::<usize>()).collect::<Result<_, _>>()?,
            "--jobs" => idx = list(v).iter().map(|s| s.parse::<usize>()).collect::<Result<_, _>>()?,
            "--limit" => limit = v.parse()?,
            "--threads" => threads = v.parse()?,
            "--repeat" => repeat = v.parse::<usize>()?.max(1),
            "--set" => {
                let (k, val) = v.split_once('=').ok_or("--set key=value")?;
                sets.push((k.to_string(), val.to_string()));
            }
            _ => return Err(format!("unknown option {a}").into()),
        }
    }
    let set = SampleSet::read(Path::new(&samples))?;
    let seed = 20221024;
    let jobs = match Protocol::parse(&proto)? {
        Protocol::Table2 => protocol::table2_jobs(&set, seed)?,
        Protocol::Cv10 => protocol::cv10_jobs(&set, seed)?,
        p => return Err(format!("bench_fits times table2 and cv10 fits, not {}", p.name()).into()),
    };
    let chosen: Vec<(usize, &protocol::Job)> = jobs
        .iter()
        .enumerate()
        .filter(|(i, j)| {
            (regs.is_empty() || regs.iter().any(|r| r == j.regressor.name()))
                && (inputs.is_empty() || inputs.iter().any(|s| s == j.inputs.name()))
                && (folds.is_empty() || j.fold.is_some_and(|f| folds.contains(&(f + 1))))
                && (idx.is_empty() || idx.contains(i))
        })
        .take(limit)
        .collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let mut total_cpu = 0.0;
    for (i, job) in chosen {
        let mut hyper = Hyperparameters::paper(job.regressor);
        for (k, v) in &sets {
            hyper.set(k, v)?;
        }
        let (mut cpu, mut wall) = (f64::INFINITY, f64::INFINITY);
        let mut result: Option<protocol::JobResult> = None;
        for _ in 0..repeat {
            let (c0, t0) = (cpu_ns(), Instant::now());
            let r = pool.install(|| protocol::run_job(&set, job, &hyper))?;
            let c = (cpu_ns() - c0) as f64 * 1e-9;
            total_cpu += c;
            (cpu, wall) = (cpu.min(c), wall.min(t0.elapsed().as_secs_f64()));
            if let Some(first) = &result {
                if fnv(&first.y_pred) != fnv(&r.y_pred) {
                    return Err(format!("job {i}: a repeat predicted other values").into());
                }
            }
            result.get_or_insert(r);
        }
        let r = result.ok_or("no run")?;
        let rows = job.train.len();
        let n_in = job.inputs.n_inputs();
        println!(
            "{{\"job\":{i},\"label\":\"{}\",\"rows\":{rows},\"inputs\":{n_in},\"steps\":{},\"cpu_s\":{cpu:.3},\"wall_s\":{wall:.3},\"steps_per_cpu_s\":{:.1},\"rmse_pp\":{},\"pred_fnv\":\"{:016x}\"}}",
            job.label(),
            r.report.steps,
            r.report.steps as f64 / cpu.max(1e-9),
            r.metrics.rmse_pp,
            fnv(&r.y_pred)
        );
    }
    eprintln!("total cpu {total_cpu:.2} s");
    Ok(())
}
