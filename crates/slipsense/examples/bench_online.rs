//! Throughput of the online path (issue 7, "Benchmark"): one simulated paper run at 10 kHz fed
//! in blocks of 4096 samples to [`OnlinePreprocessor`] alone and to [`OnlineEstimator`] with an
//! RF (the paper's 50 trees) and an ANN (the paper's 10-5 hidden units; few Rprop steps, which
//! do not change its cost per prediction), both trained on the run's batch samples with the
//! paper's `az` inputs; and batch `preprocess` beside them. Prints, for each, the CPU time of
//! the process, all threads (best of `--repeat`), the multiple of real time (recording duration / CPU time),
//! and the CPU time per revolution.
//!
//! `--out DIR` also writes the recording as `DIR/recording.csv` and the models as
//! `DIR/rf.json`, `DIR/ann.json`, for the CLI figures of `bench/estimate.sh`.
//!
//! `cargo run --release -p slipsense --example bench_online -- [--run NAME] [--repeat N] [--out DIR]`
//! (default run `ds1_60kmh_4020n`, 3 repeats).

use std::path::PathBuf;
use std::time::Instant;

use slipsense::campaign::meta_for_spec;
use slipsense::learn::ann::AnnParams;
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::spread::SpreadParams;
use slipsense::learn::NoProgress;
use slipsense::online::{Block, OnlineEstimator, OnlinePreprocessor};
use slipsense::recording::{self, Format, Recording};
use slipsense::revolution::{preprocess, PreprocessConfig, RunMeta};
use slipsense::samples::{InputSet, SampleSet};
use slipsense::sim::{self, Plan};

const SEED: u64 = 20_221_024;
const BLOCK: usize = 4096;

fn blocks(rec: &Recording) -> impl Iterator<Item = Block<'_>> {
    (0..rec.t_s.len()).step_by(BLOCK).filter_map(move |a| Block::of(rec, a..(a + BLOCK).min(rec.t_s.len())))
}

/// CPU time a measurement of [`best`] spans at least, s (±2 % at a 10 ms clock tick).
const MIN_MEASURE_S: f64 = 0.5;

/// CPU time of this process, s: the sum over its threads of Linux's `schedstat` (batch
/// `preprocess` filters on rayon's threads); wall time where that is unreadable.
fn cpu_s(wall: Instant) -> f64 {
    let threads = std::fs::read_dir("/proc/self/task").ok().map(|dir| {
        dir.filter_map(|e| {
            let s = std::fs::read_to_string(e.ok()?.path().join("schedstat")).ok()?;
            s.split_whitespace().next()?.parse::<f64>().ok()
        })
        .sum::<f64>()
    });
    threads.filter(|ns| *ns > 0.0).map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// Best CPU time of one call of `f` over `repeat` measurements, s, and what the last call
/// returned. Each measurement calls `f` until at least [`MIN_MEASURE_S`] of CPU time has passed
/// and divides by the calls: the process CPU clock may tick in 10 ms steps (it does on the
/// machines here), and one call takes about 20 ms.
fn best<T>(
    repeat: usize,
    mut f: impl FnMut() -> Result<T, Box<dyn std::error::Error>>,
) -> Result<(f64, T), Box<dyn std::error::Error>> {
    let origin = Instant::now();
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeat.max(1) {
        let c0 = cpu_s(origin);
        let mut calls = 0u32;
        let mut spent = 0.0;
        while calls == 0 || spent < MIN_MEASURE_S {
            out = Some(f()?);
            calls += 1;
            spent = cpu_s(origin) - c0;
        }
        best = best.min(spent / f64::from(calls));
    }
    Ok((best, out.ok_or("no repeat")?))
}

fn report(what: &str, cpu: f64, duration: f64, revs: usize) {
    println!(
        "{what:40} cpu {cpu:8.4} s  {:8.0}x real time  {:7.1} us per revolution ({revs} revolutions)",
        duration / cpu,
        1e6 * cpu / revs.max(1) as f64
    );
}

fn estimate(model: &Estimator, rec: &Recording, meta: &RunMeta) -> Result<usize, Box<dyn std::error::Error>> {
    let mut est = OnlineEstimator::with_meta(model.clone(), meta.clone())?;
    let mut n = 0usize;
    for b in blocks(rec) {
        n += est.push(&b)?.count();
    }
    n += est.finish()?.count();
    Ok(n)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut name = "ds1_60kmh_4020n".to_string();
    let mut repeat = 3usize;
    let mut out: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--run" => name = args.next().ok_or("--run needs a name")?,
            "--repeat" => repeat = args.next().ok_or("--repeat needs a number")?.parse()?,
            "--out" => out = Some(args.next().ok_or("--out needs a directory")?.into()),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let plan = Plan::paper_ideal();
    let specs = plan.runs();
    let i = specs.iter().position(|s| s.name == name).ok_or("no such run in the paper plan")?;
    let run = sim::simulate_run(&plan, &specs[i], i, SEED)?;
    let rec = &run.recording;
    let meta = meta_for_spec(&run.spec);
    let cfg = PreprocessConfig::default();
    let duration = rec.t_s.last().copied().unwrap_or(0.0) - rec.t_s.first().copied().unwrap_or(0.0);
    println!("run {name}, seed {SEED}, {} samples, {duration:.2} s of recording, best of {repeat}", rec.t_s.len());

    let (cpu, batch) = best(repeat, || Ok(preprocess(rec, &meta, &cfg)?))?;
    let n_rev = batch.samples.len();
    report("batch preprocess", cpu, duration, n_rev);

    let (cpu, n) = best(repeat, || {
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
        Ok(n)
    })?;
    report("online preprocessor", cpu, duration, n);

    let set = SampleSet { rows: batch.samples.clone(), preprocess: Some(cfg.clone()), plan: None };
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let rf = Estimator::fit(&set, &rows, &Hyperparameters::paper(RegressorKind::Rf), InputSet::Az, SEED)?;
    let ann_hp = Hyperparameters::Ann(AnnParams { stepmax: 2000, ..AnnParams::default() });
    let ann = Estimator::fit(&set, &rows, &ann_hp, InputSet::Az, SEED)?;
    // SVR with its spread (a 50-tree companion forest), as `slipsense train` writes it.
    let svr_hp = Hyperparameters::paper(RegressorKind::Svr);
    let svr =
        Estimator::fit_with_spread(&set, &rows, &svr_hp, InputSet::Az, SEED, &SpreadParams::default(), &NoProgress)?;
    for (model, what) in [
        (&rf, "online estimator, RF 50 trees, az"),
        (&ann, "online estimator, ANN 10-5, az"),
        (&svr, "online estimator, SVR + spread, az"),
    ] {
        let (cpu, n) = best(repeat, || estimate(model, rec, &meta))?;
        report(what, cpu, duration, n);
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir)?;
        recording::write(&dir.join("recording.csv"), rec, Format::Csv)?;
        rf.save(&dir.join("rf.json"))?;
        ann.save(&dir.join("ann.json"))?;
        svr.save(&dir.join("svr.json"))?;
        println!("duration_s {duration}");
        println!("revolutions {n_rev}");
    }
    Ok(())
}
