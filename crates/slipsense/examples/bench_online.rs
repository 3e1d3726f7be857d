//! Throughput of the online path (issue 7, "Benchmark"): one simulated paper run at 10 kHz fed
//! in blocks of 4096 samples to [`OnlinePreprocessor`] and to [`OnlineEstimator`] (an RF of 50
//! trees trained on the run's batch samples), against batch `preprocess`, as a multiple of real
//! time, and the compute time per revolution. Run with `cargo run --release --example
//! bench_online [RUN]` (default `ds1_60kmh_4020n`).

use std::time::Instant;

use slipsense::campaign::meta_for_spec;
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::online::{Block, OnlineEstimator, OnlinePreprocessor};
use slipsense::recording::Recording;
use slipsense::revolution::{preprocess, PreprocessConfig};
use slipsense::samples::{InputSet, SampleSet};
use slipsense::sim::{self, Plan};

const SEED: u64 = 20_221_024;
const BLOCK: usize = 4096;

fn blocks(rec: &Recording) -> impl Iterator<Item = Block<'_>> {
    (0..rec.t_s.len()).step_by(BLOCK).map(move |a| {
        let r = a..(a + BLOCK).min(rec.t_s.len());
        Block {
            t_s: &rec.t_s[r.clone()],
            ax_g: &rec.ax_g[r.clone()],
            ay_g: &rec.ay_g[r.clone()],
            az_g: &rec.az_g[r.clone()],
            angle_deg: rec.angle_deg.as_ref().map(|v| &v[r.clone()]),
        }
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "ds1_60kmh_4020n".to_string());
    let plan = Plan::paper();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == name).ok_or("no such run in the paper plan")?;
    let run = sim::simulate_run(&plan, &specs[i], i, SEED)?;
    let rec = &run.recording;
    let meta = meta_for_spec(&run.spec);
    let cfg = PreprocessConfig::default();
    let duration = rec.t_s.last().copied().unwrap_or(0.0) - rec.t_s.first().copied().unwrap_or(0.0);
    println!("run {name}, seed {SEED}, {} samples, {duration:.2} s of recording", rec.t_s.len());

    let t0 = Instant::now();
    let batch = preprocess(rec, &meta, &cfg)?;
    let wall = t0.elapsed().as_secs_f64();
    let n_rev = batch.samples.len();
    println!("batch preprocess:     {wall:.4} s, {:.0}x real time, {n_rev} revolutions", duration / wall);

    let t0 = Instant::now();
    let mut on = OnlinePreprocessor::new(&cfg, meta.clone())?;
    let mut n = 0usize;
    for b in blocks(rec) {
        on.push(&b)?;
        while on.next_event().is_some() {
            n += 1;
        }
    }
    on.finish()?;
    while on.next_event().is_some() {
        n += 1;
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "online preprocessor:  {wall:.4} s, {:.0}x real time, {n} events, {:.1} us per revolution",
        duration / wall,
        1e6 * wall / n.max(1) as f64
    );

    let set = SampleSet { rows: batch.samples.clone(), preprocess: None };
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let mut hp = Hyperparameters::paper(RegressorKind::Rf);
    hp.set("trees", "50")?;
    let model = Estimator::fit(&set, &rows, &hp, InputSet::Az, SEED)?;
    let t0 = Instant::now();
    let mut est = OnlineEstimator::new(model)?;
    let mut n = 0usize;
    for b in blocks(rec) {
        n += est.push(&b)?.count();
    }
    n += est.finish()?.count();
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "online estimator (RF 50 trees, az): {wall:.4} s, {:.0}x real time, {n} estimates, {:.1} us per revolution",
        duration / wall,
        1e6 * wall / n.max(1) as f64
    );
    Ok(())
}
