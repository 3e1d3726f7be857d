//! What `slipsense train` spends its time on: the regressor's fit and the spread's fit, timed
//! apart, in one process (wall and CPU seconds of the whole process, all threads).
//!
//! ```text
//! cargo run --release -p slipsense --example bench_train -- --samples samples.csv
//!     [--model svr,gbm] [--inputs ax,ay,az] [--repeat 3]
//! ```
//!
//! Prints one JSON line per model: rows, inputs, and the least wall and CPU seconds over the
//! repeats of the fit and of the spread, and of both as `train` runs them
//! ([`Estimator::fit_with_spread`], side by side where they can be). `bench/train.sh` compares them with the peers' fits.

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use slipsense::learn::model::{Estimator, Hyperparameters};
use slipsense::learn::registry::RegressorKind;
use slipsense::learn::spread::SpreadParams;
use slipsense::learn::NoProgress;
use slipsense::samples::{InputSet, SampleSet};

/// CPU seconds of this process so far (user + system, all threads).
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut samples = None;
    let mut models = "svr,gbm".to_string();
    let mut inputs = "ax,ay,az".to_string();
    let mut repeat = 1usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--samples" => samples = Some(PathBuf::from(value()?)),
            "--model" => models = value()?,
            "--inputs" => inputs = value()?,
            "--repeat" => repeat = value()?.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let samples = SampleSet::read(&samples.ok_or("--samples is required")?)?;
    let inputs = InputSet::parse(&inputs).ok_or("unknown input set")?;
    let rows: Vec<usize> = (0..samples.rows.len()).collect();
    for name in models.split(',') {
        let kind = RegressorKind::from_name(name)?;
        let hp = Hyperparameters::paper(kind);
        let mut best = [f64::INFINITY; 5];
        for _ in 0..repeat.max(1) {
            let (t0, c0) = (Instant::now(), cpu_s());
            let mut est = Estimator::fit(&samples, &rows, &hp, inputs, 20221024)?;
            let (t1, c1) = (Instant::now(), cpu_s());
            est.fit_spread(&samples, &rows, &SpreadParams::default())?;
            let (t2, c2) = (Instant::now(), cpu_s());
            let spread = SpreadParams::default();
            let t3 = Instant::now();
            Estimator::fit_with_spread(&samples, &rows, &hp, inputs, 20221024, &spread, &NoProgress)?;
            let together = t3.elapsed().as_secs_f64();
            let now = [(t1 - t0).as_secs_f64(), c1 - c0, (t2 - t1).as_secs_f64(), c2 - c1, together];
            for (b, n) in best.iter_mut().zip(now) {
                *b = b.min(n);
            }
        }
        println!(
            "{{\"model\":\"{name}\",\"rows\":{},\"inputs\":{},\"fit_s\":{:.4},\"fit_cpu_s\":{:.3},\"spread_s\":{:.4},\"spread_cpu_s\":{:.3},\"together_s\":{:.4},\"threads\":{}}}",
            rows.len(),
            inputs.n_inputs(),
            best[0],
            best[1],
            best[2],
            best[3],
            best[4],
            rayon::current_num_threads()
        );
    }
    Ok(())
}
