//! GBM fit benchmark (the Rust side of `bench/gbm.sh`).
//!
//! ```text
//! cargo run --release -p slipsense --example bench_gbm -- [--csv data.csv | --dataset4]
//!     [--write-rows out.csv] [--trees 4295] [--threads 1,2] [--repeat 3] [--pred-out pred.csv]
//!     [--check ref.csv]
//! ```
//!
//! The rows: `--csv` reads a header `x..,y` file (all columns but the last are inputs);
//! `--dataset4` simulates the paper campaign (seed 20221024), pre-processes it and takes the
//! Table II Data Set 4 training rows with inputs `ax,ay,az`, min-max scaled as `Estimator::fit`
//! scales them (1553 x 60); with neither, a synthetic set of 1553 rows x 60 inputs in [0, 1]
//! with a smooth nonlinear target is generated. `--write-rows` saves the rows, so the Python
//! side can fit the very same ones. Each thread count runs in its own rayon pool; the best of
//! `--repeat` wall times (and, apart, the least CPU time of the process, all threads) is reported
//! as one JSON line per thread count, with the wall time per tree.
//! `--check` compares every thread count's training predictions with a `pred` CSV written
//! earlier by `--pred-out` (e.g. by the GBM before a change) and reports the max |difference|.

use std::error::Error;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::learn::gbm::GbmParams;
use slipsense::learn::{Fit, Matrix, Params, Predict};

fn synthetic(n: usize, p: usize) -> (Matrix, Vec<f64>) {
    // Rows are smooth "windows": a few latent factors shape a curve over the 60 columns.
    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let mut data = Vec::with_capacity(n * p);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        let a: f64 = rng.gen();
        let b: f64 = rng.gen();
        let c: f64 = rng.gen();
        for j in 0..p {
            let t = j as f64 / p as f64;
            let v = 0.5
                + 0.35 * c * (std::f64::consts::TAU * t * (1.0 + a) + 3.0 * b).sin()
                + 0.1 * (-(t - a).powi(2) / 0.02).exp()
                + 0.02 * (rng.gen::<f64>() - 0.5);
            data.push(v.clamp(0.0, 1.0));
        }
        y.push((3.0 * a).sin() + b * b - 0.5 * c * a + 0.05 * (rng.gen::<f64>() - 0.5));
    }
    (Matrix::new(data, n, p).expect("n * p values"), y)
}

/// Data Set 4's Table II training rows, `ax,ay,az`, min-max scaled (as the GBM sees them).
fn dataset4() -> Result<(Matrix, Vec<f64>), Box<dyn Error>> {
    use rayon::prelude::*;
    use slipsense::eval::protocol;
    use slipsense::learn::model::{input_matrix, slip_targets, RegressorKind};
    use slipsense::samples::InputSet;
    let seed = 20_221_024;
    let plan = slipsense::sim::Plan::paper_ideal();
    let cfg = slipsense::revolution::PreprocessConfig::default();
    let items = plan
        .runs()
        .par_iter()
        .enumerate()
        .map(|(i, spec)| {
            let run = slipsense::sim::simulate_run(&plan, spec, i, seed)?;
            Ok(slipsense::campaign::process(&run.recording, &slipsense::campaign::meta_for_spec(spec), &cfg)?)
        })
        .collect::<Result<Vec<_>, Box<dyn Error + Send + Sync>>>()
        .map_err(|e| e.to_string())?;
    let set = slipsense::campaign::combine(items, &cfg).0;
    let jobs = protocol::table2_jobs(&set, seed)?;
    let job = jobs
        .iter()
        .find(|j| j.dataset == 4 && j.inputs == InputSet::AxAyAz && j.regressor == RegressorKind::Gbm)
        .ok_or("no Data Set 4 GBM job")?;
    let raw = input_matrix(&set, &job.train, InputSet::AxAyAz)?;
    let x = slipsense::learn::scale::MinMaxScaler::fit(&raw)?.transform(&raw)?;
    Ok((x, slip_targets(&set, &job.train)?))
}

/// CPU seconds used so far by the whole process (all threads: user + system).
fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid timespec to write to.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

fn read_pred(path: &str) -> Result<Vec<f64>, Box<dyn Error>> {
    let mut rd = csv::Reader::from_path(path)?;
    rd.records().map(|r| Ok(r?[0].parse::<f64>()?)).collect()
}

fn read_csv(path: &str) -> Result<(Matrix, Vec<f64>), Box<dyn Error>> {
    let mut rd = csv::Reader::from_path(path)?;
    let p = rd.headers()?.len() - 1;
    let (mut data, mut y) = (Vec::new(), Vec::new());
    for rec in rd.records() {
        let rec = rec?;
        for j in 0..p {
            data.push(rec[j].parse::<f64>()?);
        }
        y.push(rec[p].parse::<f64>()?);
    }
    let n = y.len();
    Ok((Matrix::new(data, n, p)?, y))
}

fn write_csv(path: &str, x: &Matrix, y: &[f64]) -> Result<(), Box<dyn Error>> {
    let mut w = csv::Writer::from_path(path)?;
    let mut header: Vec<String> = (0..x.n_cols()).map(|j| format!("x{j:02}")).collect();
    header.push("y".into());
    w.write_record(&header)?;
    for (i, yi) in y.iter().enumerate() {
        let mut rec: Vec<String> = x.row(i).iter().map(|v| format!("{v:?}")).collect();
        rec.push(format!("{yi:?}"));
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let (x, y) = match get("--csv") {
        Some(p) => read_csv(&p)?,
        None if args.iter().any(|a| a == "--dataset4") => dataset4()?,
        None => synthetic(1553, 60),
    };
    let reference = get("--check").map(|p| read_pred(&p)).transpose()?;
    if let Some(p) = get("--write-rows") {
        write_csv(&p, &x, &y)?;
    }
    let trees: usize = get("--trees").map_or(Ok(4295), |s| s.parse())?;
    let repeat: usize = get("--repeat").map_or(Ok(3), |s| s.parse())?;
    let threads: Vec<usize> =
        get("--threads").unwrap_or_else(|| "1,2".into()).split(',').map(|s| s.parse()).collect::<Result<_, _>>()?;
    let params = GbmParams { trees, ..GbmParams::default() }.check()?;
    let mut last_pred = Vec::new();
    for &t in &threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeat {
            let (t0, c0) = (Instant::now(), cpu_seconds());
            let model = pool.install(|| params.fit(&x, &y, 0))?;
            let secs = t0.elapsed().as_secs_f64();
            best = best.min(secs);
            best_cpu = best_cpu.min(cpu_seconds() - c0);
            last_pred = model.predict(&x)?;
        }
        let rmse = (last_pred.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
        let check = match &reference {
            Some(r) if r.len() == last_pred.len() => {
                let d = r.iter().zip(&last_pred).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                format!(", \"max_abs_diff_vs_reference\": {d:e}")
            }
            Some(r) => return Err(format!("--check has {} rows, the fit {}", r.len(), last_pred.len()).into()),
            None => String::new(),
        };
        println!(
            "{{\"impl\": \"slipsense\", \"threads\": {t}, \"seconds\": {best:.4}, \"cpu_seconds\": {best_cpu:.4}, \"ms_per_tree\": {:.4}, \"rows\": {}, \"inputs\": {}, \"trees\": {trees}, \"train_rmse\": {rmse:.6e}{check}}}",
            1e3 * best / trees as f64,
            x.n_rows(),
            x.n_cols()
        );
    }
    if let Some(p) = get("--pred-out") {
        let mut w = csv::Writer::from_path(p)?;
        w.write_record(["pred"])?;
        for v in &last_pred {
            w.write_record([format!("{v:?}")])?;
        }
        w.flush()?;
    }
    Ok(())
}
