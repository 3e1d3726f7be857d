//! GBM fit benchmark (the Rust side of `bench/gbm.sh`).
//!
//! ```text
//! cargo run --release -p slipsense --example bench_gbm -- [--csv data.csv] [--write-synthetic out.csv]
//!     [--trees 4295] [--threads 1,2] [--repeat 3] [--pred-out pred.csv]
//! ```
//!
//! `--csv` reads a header `x..,y` file (all columns but the last are inputs). Without it a
//! synthetic set of 1553 rows x 60 inputs in [0, 1] with a smooth nonlinear target is generated
//! (`--write-synthetic` saves it, so the Python side can fit the very same rows). Each thread
//! count runs in its own rayon pool; the best of `--repeat` wall times is reported as one JSON
//! line per thread count.

use std::error::Error;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::learn::gbm::GbmParams;
use slipsense::learn::{Fit, Matrix, Predict};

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
        None => synthetic(1553, 60),
    };
    if let Some(p) = get("--write-synthetic") {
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
        let mut best = f64::INFINITY;
        for _ in 0..repeat {
            let t0 = Instant::now();
            let model = pool.install(|| params.fit(&x, &y, 0))?;
            let secs = t0.elapsed().as_secs_f64();
            best = best.min(secs);
            last_pred = model.predict(&x)?;
        }
        let rmse = (last_pred.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
        println!(
            "{{\"impl\": \"slipsense\", \"threads\": {t}, \"seconds\": {best:.4}, \"rows\": {}, \"inputs\": {}, \"trees\": {trees}, \"train_rmse\": {rmse:.6e}}}",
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
