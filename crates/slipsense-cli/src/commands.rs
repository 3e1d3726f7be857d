//! One function per subcommand: parse what the library needs, run it, report progress, and
//! return the one-line summary.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;

use slipsense::campaign::{self, Input};
use slipsense::eval::protocol::{self, JobResult, Protocol};
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::spread::SpreadParams;
use slipsense::learn::Stop;
use slipsense::recording::{self, ChannelMap, Format, Manifest, RunInfo};
use slipsense::report;
use slipsense::report::evaluation::ReproduceInputs;
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, SampleSet};
use slipsense::sim::{self, Plan};

use indicatif::MultiProgress;

use crate::progress::{bar, fit_bar};

/// The default seed of every command (printed, and stored with every result).
pub const DEFAULT_SEED: u64 = 20_221_024;

#[derive(Args)]
pub struct SimulateArgs {
    /// `paper` (the paper's Table I campaign) or a plan TOML file.
    #[arg(long, default_value = "paper")]
    plan: String,
    /// Seed of every random choice (noise, encoder zero, scatter).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Recording format.
    #[arg(long, default_value = "csv", value_parser = parse_format)]
    format: Format,
    /// Output directory (created if absent).
    #[arg(long)]
    out: PathBuf,
}

fn parse_format(s: &str) -> Result<Format, String> {
    match s {
        "csv" => Ok(Format::Csv),
        "tdms" => Ok(Format::Tdms),
        "parquet" => Ok(Format::Parquet),
        _ => Err(format!("unknown format {s}; valid: csv, tdms, parquet")),
    }
}

fn load_plan(plan: &str) -> Result<Plan> {
    if plan == "paper" {
        return Ok(Plan::paper());
    }
    let text = std::fs::read_to_string(plan).with_context(|| format!("reading plan {plan}"))?;
    Plan::from_toml(&text).with_context(|| format!("plan {plan}"))
}

pub fn simulate(a: SimulateArgs) -> Result<String> {
    let plan = load_plan(&a.plan)?;
    eprintln!("seed {}", a.seed);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let specs = plan.runs();
    let pb = bar(specs.len() as u64, "simulate");
    let infos: Vec<(RunInfo, usize)> = specs
        .par_iter()
        .enumerate()
        .map(|(i, spec)| -> Result<(RunInfo, usize)> {
            let run = sim::simulate_run(&plan, spec, i, a.seed)?;
            let file = format!("{}.{}", spec.name, a.format.extension());
            recording::write(&a.out.join(&file), &run.recording, a.format)?;
            recording::write_truth(&a.out.join(format!("{}.truth.csv", spec.name)), &run.truth)?;
            pb.inc(1);
            let info = RunInfo { file, dataset: spec.dataset, vx_kmh: spec.vx_kmh, fz_n: spec.fz_n };
            Ok((info, run.recording.t_s.len()))
        })
        .collect::<Result<_>>()?;
    pb.finish_and_clear();
    let samples: usize = infos.iter().map(|(_, n)| n).sum();
    let manifest = Manifest { runs: infos.into_iter().map(|(i, _)| i).collect() };
    manifest.write(&a.out.join("manifest.toml"))?;
    Ok(format!(
        "{} recordings, {} samples, seed {}, written to {}",
        manifest.runs.len(),
        samples,
        a.seed,
        a.out.display()
    ))
}

#[derive(Args)]
pub struct PreprocessArgs {
    /// A campaign directory (with manifest.toml, or every recording in it), or recording files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// A channel map (TOML) for recordings whose channels have other names.
    #[arg(long)]
    channels: Option<PathBuf>,
    /// Also write the scalar features z_min, z_lp, z_tp, z_diff, patch_deg and patch_s as columns
    /// (the features input sets read them).
    #[arg(long)]
    features: bool,
    /// Samples file to write (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
}

/// Recordings read and pre-processed, with what was needed to read them.
pub struct Loaded {
    /// The recordings resolved from the command line, with their run metadata.
    pub inputs: Vec<Input>,
    /// The channel map they were read with.
    pub map: ChannelMap,
    /// The pre-processing configuration.
    pub cfg: PreprocessConfig,
    /// One result per input, in input order.
    pub processed: Vec<campaign::Processed>,
}

/// Read and pre-process every recording of `inputs` (directories or files) in parallel, with a
/// progress bar.
pub fn read_and_process(inputs: &[PathBuf], channels: Option<&PathBuf>) -> Result<Loaded> {
    let map = match channels {
        Some(p) => ChannelMap::load(p)?,
        None => ChannelMap::default(),
    };
    let inputs = campaign::resolve_inputs(inputs)?;
    let cfg = PreprocessConfig::default();
    let pb = bar(inputs.len() as u64, "preprocess");
    let results = inputs
        .par_iter()
        .map(|input: &Input| -> Result<campaign::Processed> {
            let rec = recording::read(&input.path, &map)?;
            let p = campaign::process(&rec, &input.meta, &cfg).with_context(|| input.path.display().to_string())?;
            pb.inc(1);
            Ok(p)
        })
        .collect::<Result<_>>();
    pb.finish_and_clear();
    Ok(Loaded { processed: results?, inputs, map, cfg })
}

pub fn preprocess(a: PreprocessArgs) -> Result<String> {
    let results = read_and_process(&a.inputs, a.channels.as_ref())?.processed;
    let (set, features, summary) = campaign::combine(results);
    if set.rows.is_empty() {
        bail!("no complete revolution in {} recording(s): {}", summary.recordings, summary);
    }
    campaign::write_samples(&a.out, &set, a.features.then_some(&features))?;
    Ok(summary.to_string())
}

#[derive(Args)]
pub struct TrainArgs {
    /// Samples file (.csv or .parquet).
    #[arg(long)]
    samples: PathBuf,
    /// Regressor: ann, gbm, rf or svr.
    #[arg(long, value_parser = parse_regressor)]
    model: RegressorKind,
    /// Input set: az, ax,az, ay,az, ax,ay,az, or beyond the paper omega, az/level, ax,az/level,
    /// az/level,omega, features, features,omega.
    #[arg(long, default_value = "az", value_parser = parse_inputs)]
    inputs: InputSet,
    /// Seed of every random choice of the fit.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Override a hyperparameter, e.g. `--set trees=300` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
}

fn parse_regressor(s: &str) -> Result<RegressorKind, String> {
    RegressorKind::parse(s).ok_or_else(|| format!("unknown regressor {s}; valid: ann, gbm, rf, svr"))
}

fn parse_inputs(s: &str) -> Result<InputSet, String> {
    InputSet::parse(s).ok_or_else(|| {
        let valid: Vec<&str> = InputSet::EVERY.iter().map(|i| i.name()).collect();
        format!("unknown input set {s}; valid: {}", valid.join(", "))
    })
}

fn hyperparameters(kind: RegressorKind, sets: &[String]) -> Result<Hyperparameters> {
    let mut h = Hyperparameters::paper(kind);
    for kv in sets {
        let Some((k, v)) = kv.split_once('=') else {
            bail!("--set {kv}: expected KEY=VALUE");
        };
        h.set(k.trim(), v.trim())?;
    }
    Ok(h)
}

pub fn train(a: TrainArgs) -> Result<String> {
    let hyper = hyperparameters(a.model, &a.set)?;
    let set = SampleSet::read(&a.samples)?;
    eprintln!("seed {}", a.seed);
    let rows: Vec<usize> = (0..set.rows.len()).collect();
    let start = Instant::now();
    let pb = fit_bar(&format!("{} {}", a.model.name(), a.inputs.name()));
    let progress = |done: u64, total: u64| {
        pb.set_length(total);
        pb.set_position(done);
    };
    let mut est = Estimator::fit_with_progress(&set, &rows, &hyper, a.inputs, a.seed, &progress)?;
    pb.finish_and_clear();
    est.fit_spread(&set, &rows, &SpreadParams::default())?;
    if est.report.stop == Stop::MaxSteps {
        eprintln!(
            "slipsense: warning: {} did not converge in {} steps (criterion {:?}); its weights are kept",
            a.model.name(),
            est.report.steps,
            est.report.criterion
        );
    }
    est.save(&a.out)?;
    Ok(format!(
        "{} on {} ({} rows), {:?} after {} steps in {:.1} s, seed {}, written to {}",
        a.model.name(),
        a.inputs.name(),
        rows.len(),
        est.report.stop,
        est.report.steps,
        start.elapsed().as_secs_f64(),
        a.seed,
        a.out.display()
    ))
}

#[derive(Args)]
pub struct PredictArgs {
    /// Model file (JSON) from `slipsense train`.
    #[arg(long)]
    model: PathBuf,
    /// Samples file (.csv or .parquet).
    #[arg(long)]
    samples: PathBuf,
    /// Predictions file to write (CSV).
    #[arg(long)]
    out: PathBuf,
}

pub fn predict(a: PredictArgs) -> Result<String> {
    let est = Estimator::load(&a.model)?;
    let set = SampleSet::read(&a.samples)?;
    let pred = est.predict(&set).with_context(|| format!("{} on {}", a.model.display(), a.samples.display()))?;
    campaign::write_predictions(&a.out, &set, &pred)?;
    let n_ref = set.rows.iter().filter(|s| s.slip.is_some()).count();
    let extra = if n_ref == set.rows.len() && n_ref >= 2 {
        let y: Vec<f64> = set.rows.iter().filter_map(|s| s.slip).collect();
        match slipsense::eval::Metrics::compute(&y, &pred) {
            Ok(m) => format!(", NRMS {:.2} %, RMSE {:.3} pp", m.nrms_pct, m.rmse_pp),
            Err(_) => String::new(),
        }
    } else {
        String::new()
    };
    Ok(format!("{} predictions{extra}, written to {}", pred.len(), a.out.display()))
}

#[derive(Args)]
pub struct EvaluateArgs {
    /// Samples file (.csv or .parquet) with data sets 1-3 (the training rows for unseen and
    /// holdout).
    #[arg(long)]
    samples: PathBuf,
    /// table2 (70/30 per data set), cv10 (10-fold CV on Data Set 4), or beyond the paper: loso
    /// (leave one speed out), lolo (load), loro (run), unseen (simulated unseen conditions),
    /// holdout (test on --test).
    #[arg(long, default_value = "table2")]
    protocol: String,
    /// The test samples of holdout (.csv or .parquet).
    #[arg(long)]
    test: Option<PathBuf>,
    /// Input sets (repeatable): a name (az, ax,az, ay,az, ax,ay,az, omega, az/level, ax,az/level,
    /// az/level,omega, features, features,omega), or paper, beyond, all. Default: paper for
    /// table2 and cv10, all for the others.
    #[arg(long = "inputs")]
    inputs: Vec<String>,
    /// Regressors (repeatable): ann, gbm, rf, svr. Default: all four.
    #[arg(long = "regressor", value_parser = parse_regressor)]
    regressors: Vec<RegressorKind>,
    /// Seed of the splits and fits (and of the unseen runs' simulation).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

/// The input sets named by `--inputs` (names or paper / beyond / all), or `default`.
fn input_sets(names: &[String], default: &[InputSet]) -> Result<Vec<InputSet>> {
    if names.is_empty() {
        return Ok(default.to_vec());
    }
    let mut out: Vec<InputSet> = Vec::new();
    for n in names {
        let add: Vec<InputSet> = match n.trim() {
            "paper" => InputSet::ALL.to_vec(),
            "beyond" => InputSet::BEYOND.to_vec(),
            "all" => InputSet::EVERY.to_vec(),
            other => vec![parse_inputs(other).map_err(anyhow::Error::msg)?],
        };
        for i in add {
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
    Ok(out)
}

/// A transfer protocol's sample set (training rows first), the number of training rows and the
/// held-out group of each test row.
fn transfer_set(a: &EvaluateArgs, protocol: Protocol, train: SampleSet) -> Result<(SampleSet, usize, Vec<String>)> {
    if protocol == Protocol::Unseen {
        return Ok(slipsense::eval::unseen::transfer_set(&train, a.seed, &PreprocessConfig::default())?);
    }
    let Some(path) = &a.test else {
        bail!("holdout needs --test TEST.(csv|parquet)");
    };
    let test = SampleSet::read(path)?;
    let held_out = test.rows.iter().map(|s| s.run.clone()).collect();
    let n_train = train.rows.len();
    Ok((slipsense::eval::unseen::concat(&train, &test), n_train, held_out))
}

/// The jobs of `protocol` on `set` (for unseen and holdout, with the test rows appended).
pub fn protocol_jobs(
    set: SampleSet,
    protocol: Protocol,
    inputs: &[InputSet],
    seed: u64,
    transfer: impl FnOnce(SampleSet) -> Result<(SampleSet, usize, Vec<String>)>,
) -> Result<(SampleSet, Vec<protocol::Job>)> {
    Ok(match protocol {
        Protocol::Table2 => {
            let jobs = protocol::table2_jobs_for(&set, seed, inputs)?;
            (set, jobs)
        }
        Protocol::Cv10 => {
            let jobs = protocol::cv10_jobs_for(&set, seed, inputs)?;
            (set, jobs)
        }
        Protocol::Loso | Protocol::Lolo | Protocol::Loro => {
            let group = protocol::group_of(protocol).context("a leave-one-out protocol")?;
            let jobs = protocol::group_jobs(&set, protocol, group, inputs, seed)?;
            (set, jobs)
        }
        Protocol::Unseen | Protocol::Holdout => {
            let (all, n_train, held_out) = transfer(set)?;
            let jobs = protocol::transfer_jobs(&all, protocol, n_train, &held_out, inputs, seed)?;
            (all, jobs)
        }
    })
}

/// Run jobs in parallel (rayon), with an overall bar and one bar per running fit; results in
/// job order.
pub fn run_jobs(set: &SampleSet, jobs: &[protocol::Job], what: &str) -> Result<Vec<JobResult>> {
    let multi = MultiProgress::new();
    let pb = multi.add(bar(jobs.len() as u64, what));
    let out = jobs
        .par_iter()
        .map(|job| {
            let hyper = Hyperparameters::paper(job.regressor);
            let fit_bar = multi.add(fit_bar(&job.label()));
            let progress = |done: u64, total: u64| {
                fit_bar.set_length(total);
                fit_bar.set_position(done);
            };
            let r = protocol::run_job_with_progress(set, job, &hyper, &progress)?;
            fit_bar.finish_and_clear();
            multi.remove(&fit_bar);
            pb.inc(1);
            Ok(r)
        })
        .collect::<Result<Vec<_>>>();
    pb.finish_and_clear();
    out
}

pub fn evaluate(a: EvaluateArgs) -> Result<String> {
    let protocol = Protocol::parse(&a.protocol)?;
    if a.test.is_some() != (protocol == Protocol::Holdout) {
        bail!("--test TEST.(csv|parquet) goes with --protocol holdout, and only with it");
    }
    let default: &[InputSet] = if protocol.is_paper() { &InputSet::ALL } else { &InputSet::EVERY };
    let mut inputs = input_sets(&a.inputs, default)?;
    let set = SampleSet::read(&a.samples)?;
    // An input set the samples cannot feed: refused when named, left out (with a warning) when
    // it came with the default.
    let lacking = |i: InputSet| set.rows.iter().find_map(|s| s.missing_column(i));
    if a.inputs.is_empty() {
        inputs.retain(|&i| match lacking(i) {
            Some(c) => {
                eprintln!(
                    "slipsense: warning: input set {} left out: {} lacks column {c}",
                    i.name(),
                    a.samples.display()
                );
                false
            }
            None => true,
        });
    } else if let Some((i, c)) = inputs.iter().find_map(|&i| lacking(i).map(|c| (i, c))) {
        bail!(
            "input set {} needs column {c}, which {} lacks (preprocess --features writes it)",
            i.name(),
            a.samples.display()
        );
    }
    eprintln!("seed {}", a.seed);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let (set, mut jobs) = protocol_jobs(set, protocol, &inputs, a.seed, |train| transfer_set(&a, protocol, train))?;
    if !a.regressors.is_empty() {
        jobs.retain(|j| a.regressors.contains(&j.regressor));
    }
    let results = run_jobs(&set, &jobs, protocol.name())?;
    let written = report::results::write_protocol(&a.out, protocol, &results, a.seed)?;
    Ok(format!("{} {} fits, seed {}, {}", results.len(), protocol.name(), a.seed, written))
}

#[derive(Args)]
pub struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    out: PathBuf,
    /// Seed of the simulation, splits and fits.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// [beyond] Also run the generalisation protocols (loso, lolo, loro, unseen) with every input
    /// set, and Table II Data Set 4 for the input sets beyond the paper; the report shows them
    /// beside Table II. Off by default: reproduce is the paper.
    #[arg(long)]
    beyond: bool,
}

pub fn reproduce(a: ReproduceArgs) -> Result<String> {
    eprintln!("seed {}", a.seed);
    let t0 = Instant::now();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let plan = Plan::paper();
    let specs = plan.runs();
    let cfg = PreprocessConfig::default();
    let pb = bar(specs.len() as u64, "simulate");
    let processed: Vec<campaign::Processed> = specs
        .par_iter()
        .enumerate()
        .map(|(i, spec)| -> Result<campaign::Processed> {
            let run = sim::simulate_run(&plan, spec, i, a.seed)?;
            let meta = campaign::meta_for_spec(spec);
            let p = campaign::process(&run.recording, &meta, &cfg)?;
            pb.inc(1);
            Ok(p)
        })
        .collect::<Result<_>>()?;
    pb.finish_and_clear();
    let (set, features, summary) = campaign::combine(processed);
    let t_pre = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let table2 = run_jobs(&set, &protocol::table2_jobs(&set, a.seed)?, "table2")?;
    let t_table2 = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let cv10 = run_jobs(&set, &protocol::cv10_jobs(&set, a.seed)?, "cv10")?;
    let t_cv10 = t2.elapsed().as_secs_f64();
    let mut timings = vec![
        ("simulate + preprocess".to_string(), t_pre),
        ("table2 (64 fits)".to_string(), t_table2),
        ("cv10 (160 fits)".to_string(), t_cv10),
    ];
    let mut beyond = Vec::new();
    if a.beyond {
        let t3 = Instant::now();
        let jobs = protocol::table2_jobs_for(&set, a.seed, &InputSet::BEYOND)?;
        let jobs: Vec<_> = jobs.into_iter().filter(|j| j.dataset == 4).collect();
        beyond.push((Protocol::Table2, run_jobs(&set, &jobs, "table2 beyond")?));
        for p in [Protocol::Loso, Protocol::Lolo, Protocol::Loro, Protocol::Unseen] {
            let transfer = |train: SampleSet| Ok(slipsense::eval::unseen::transfer_set(&train, a.seed, &cfg)?);
            let (all, jobs) = protocol_jobs(set.clone(), p, &InputSet::EVERY, a.seed, transfer)?;
            beyond.push((p, run_jobs(&all, &jobs, p.name())?));
        }
        timings.push(("beyond the paper (loso, lolo, loro, unseen)".to_string(), t3.elapsed().as_secs_f64()));
    }
    let inputs = ReproduceInputs {
        samples: &set,
        summary: &summary,
        table2: &table2,
        cv10: &cv10,
        seed: a.seed,
        plan: slipsense::sim::PAPER_PLAN_TOML,
        stages: &timings,
        beyond: &beyond,
    };
    let analysis = crate::analyze::reproduce_figures(&a.out, &plan, a.seed, &set, &features, &cfg)?;
    report::evaluation::write_reproduce(&a.out, &inputs, &analysis)?;
    Ok(format!(
        "{summary}; 64 table2 + 160 cv10 fits in {:.1} s, seed {}, report {}",
        t0.elapsed().as_secs_f64(),
        a.seed,
        a.out.join("index.html").display()
    ))
}
