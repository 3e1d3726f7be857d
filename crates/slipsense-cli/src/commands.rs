//! One function per subcommand: parse what the library needs, set up progress, call the
//! library ([`slipsense::pipeline`] for the multi-recording and multi-fit work), and return the
//! one-line summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;

use slipsense::campaign;
use slipsense::eval::protocol::Protocol;
use slipsense::learn::model::{Estimator, Hyperparameters, RegressorKind};
use slipsense::learn::Stop;
use slipsense::pipeline;
use slipsense::recording::Format;
use slipsense::revolution::PreprocessConfig;
use slipsense::samples::{InputSet, SampleSet};

use crate::out::{eline, output_path};
use crate::progress::{fit_bar, Bars};

/// The default seed of every command (printed, and stored with every result).
pub const DEFAULT_SEED: u64 = 20_221_024;

#[derive(Args)]
pub struct SimulateArgs {
    /// `paper` (the paper's Table I campaign), `paper-iepe` (the same on an AC-coupled IEPE
    /// chain) or a plan TOML file.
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

pub fn simulate(a: SimulateArgs) -> Result<String> {
    let plan = pipeline::load_plan(&a.plan)?;
    eline!("seed {}", a.seed);
    let done = pipeline::simulate(&plan, a.seed, a.format, &a.out, &Bars::new())?;
    Ok(format!(
        "{} recordings, {} samples, seed {}, written to {}",
        done.manifest.runs.len(),
        done.samples,
        a.seed,
        a.out.display()
    ))
}

/// How recordings are read: `--channels MAP.toml`, `--rate HZ` and the CSV layout flags
/// (preprocess, estimate, convert).
#[derive(Args)]
pub struct MapArgs {
    /// A channel map (TOML) for recordings whose channels have other names, units or no time
    /// channel.
    #[arg(long)]
    channels: Option<PathBuf>,
    /// The sample rate, Hz, of recordings without a t_s channel (sample i at i / rate; replaces
    /// the channel map's [time] rate_hz).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    #[command(flatten)]
    read: crate::read_args::ReadArgs,
}

impl MapArgs {
    /// The channel map with the rate applied, as [`pipeline::Sources`] (no nominal condition).
    pub fn sources(&self) -> Result<pipeline::Sources> {
        let mut sources = pipeline::Sources::load(self.channels.as_deref(), self.rate)?;
        sources.map = self.read.over(sources.map, self.channels.as_deref())?;
        Ok(sources)
    }
}

#[derive(Args)]
pub struct PreprocessArgs {
    /// A campaign directory (with manifest.toml, or every recording in it), or recording files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    #[command(flatten)]
    map: MapArgs,
    /// Nominal belt (vehicle) speed, km/h, of every run: written as vx_kmh, before the
    /// manifest's and the rig channel's median. Without any, vx_kmh is left empty.
    #[arg(long, value_name = "KMH")]
    vx: Option<f64>,
    /// Nominal load, N, of every run: written as fz_n, before the manifest's and the rig
    /// channel's median. Without any, fz_n is left empty.
    #[arg(long, value_name = "N")]
    fz: Option<f64>,
    /// Also write the scalar features z_min, z_lp, z_tp, z_diff, patch_deg and patch_s as columns
    /// (the features input sets read them).
    #[arg(long)]
    features: bool,
    /// Override a pre-processing setting, e.g. `--set cutoff_hz=300` (repeatable; the samples
    /// record the config, and `predict` refuses them for a model trained with another).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Samples file to write (.csv or .parquet).
    #[arg(long)]
    out: PathBuf,
}

/// The pre-processing config: the defaults with each `--set KEY=VALUE` applied in order.
pub fn preprocess_config(sets: &[String]) -> Result<PreprocessConfig> {
    let mut cfg = PreprocessConfig::default();
    for kv in sets {
        let Some((k, v)) = kv.split_once('=') else {
            bail!("--set {kv}: expected KEY=VALUE");
        };
        cfg.set(k.trim(), v.trim())?;
    }
    Ok(cfg)
}

pub fn preprocess(a: PreprocessArgs) -> Result<String> {
    let cfg = preprocess_config(&a.set)?;
    let inputs: Vec<&Path> = a.inputs.iter().map(PathBuf::as_path).chain(a.map.channels.as_deref()).collect();
    let out = output_path(&a.out, &inputs)?;
    let sources = pipeline::Sources { vx_kmh: a.vx, fz_n: a.fz, ..a.map.sources()? };
    let summary = pipeline::preprocess(&a.inputs, &sources, &cfg, &out, a.features, &Bars::new())?;
    for w in &summary.warnings {
        eline!("slipsense: warning: {w}");
    }
    Ok(summary.to_string())
}

#[derive(Args)]
pub struct TrainArgs {
    /// Samples file (.csv or .parquet).
    #[arg(long)]
    samples: PathBuf,
    /// Regressor (the names and aliases are the library's registry).
    #[arg(long, value_parser = parse_regressor, help = regressor_help(), long_help = regressor_long_help())]
    model: RegressorKind,
    /// Input set: az, ax,az, ay,az, ax,ay,az, or beyond the paper omega, az/level, ax,az/level,
    /// az/level,omega, features, features,omega (these need a DC-coupled az), az-level/omega2,
    /// ax,az-level/omega2, features/omega2 (either sensor chain).
    #[arg(long, default_value = "az", value_parser = parse_inputs)]
    inputs: InputSet,
    /// Seed of every random choice of the fit.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Override a hyperparameter, e.g. `--set trees=300` (repeatable; --help lists every key).
    #[arg(long = "set", value_name = "KEY=VALUE", long_help = hyperparameter_help())]
    set: Vec<String>,
    /// Model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
}

fn parse_regressor(s: &str) -> Result<RegressorKind, String> {
    RegressorKind::from_name(s).map_err(|e| e.to_string())
}

/// `Regressor: ann, gbm, rf, svr`, from the registry.
fn regressor_help() -> String {
    format!("Regressor: {}", RegressorKind::names())
}

/// Each regressor with its summary and aliases, from the registry.
fn regressor_long_help() -> String {
    let mut help = String::from("Regressor, one of:");
    for k in RegressorKind::ALL {
        help.push_str(&format!("\n  {}: {}", k.name(), k.summary()));
        if !k.aliases().is_empty() {
            help.push_str(&format!(" (also: {})", k.aliases().join(", ")));
        }
    }
    help
}

/// Every regressor's hyperparameters with their defaults and valid ranges, from the registry.
fn hyperparameter_help() -> String {
    let mut help = String::from(
        "Override a hyperparameter of --model, e.g. `--set trees=300` (repeatable). Each regressor's keys, \
         shown as KEY=DEFAULT (the paper's settings), with what they mean and their valid range:",
    );
    for k in RegressorKind::ALL {
        help.push_str(&format!("\n\n{}:", k.name()));
        for d in k.params_doc() {
            help.push_str(&format!("\n  {}={}: {}; valid: {}", d.key, d.default, d.doc, d.valid));
        }
    }
    help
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
    for w in set.check_slip(&a.samples)? {
        eline!("slipsense: warning: {w}");
    }
    eline!("seed {}", a.seed);
    let start = Instant::now();
    let pb = fit_bar(&format!("{} {}", a.model.name(), a.inputs.name()));
    let progress = |done: u64, total: u64| {
        pb.set_length(total);
        pb.set_position(done);
    };
    let est = pipeline::train(&set, &hyper, a.inputs, a.seed, &progress)?;
    pb.finish_and_clear();
    if est.report.stop == Stop::MaxSteps {
        eline!(
            "slipsense: warning: {} did not converge in {} steps (criterion {:?}); its weights are kept",
            a.model.name(),
            est.report.steps,
            est.report.criterion
        );
    }
    est.save(&output_path(&a.out, &[&a.samples])?)?;
    Ok(format!(
        "{} on {} ({} rows), {:?} after {} steps in {:.1} s, seed {}, written to {}",
        a.model.name(),
        a.inputs.name(),
        set.rows.len(),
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
    campaign::write_predictions(&output_path(&a.out, &[&a.model, &a.samples])?, &set, &pred)?;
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

/// The float width of `slipsense export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FloatArg {
    /// 4-byte floats, for an MCU without a double-precision FPU.
    F32,
    /// 8-byte floats: the library's estimates bit for bit.
    F64,
}

#[derive(Args)]
pub struct ExportArgs {
    /// Model file (JSON) from `slipsense train`: an ANN, GBM or RF.
    #[arg(long)]
    model: PathBuf,
    /// The export to write: the format of slipsense-core's `model` module (version 1).
    #[arg(long)]
    out: PathBuf,
    /// Float width of the export.
    #[arg(long, value_enum, default_value = "f32")]
    float: FloatArg,
}

pub fn export(a: ExportArgs) -> Result<String> {
    use slipsense::learn::export::{export, Float};
    let est = Estimator::load(&a.model)?;
    let float = match a.float {
        FloatArg::F32 => Float::F32,
        FloatArg::F64 => Float::F64,
    };
    let bytes = export(&est, float).with_context(|| format!("{}", a.model.display()))?;
    let out = output_path(&a.out, &[&a.model])?;
    slipsense::util::write_atomic(&out, |w| w.write_all(&bytes)).with_context(|| format!("{}", out.display()))?;
    let name = est.hyperparameters.kind().name();
    Ok(format!("{name} exported for the core ({} bytes, {:?}), written to {}", bytes.len(), a.float, a.out.display()))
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
    /// The plan (a built-in name or a TOML file) on whose sensor chain, tire and rig unseen
    /// simulates its runs. Default: the plan the samples record (samples of `simulate`'s
    /// campaigns do), else every default
    #[arg(long, value_name = "PLAN")]
    unseen_plan: Option<String>,
    /// The test samples of holdout (.csv or .parquet).
    #[arg(long)]
    test: Option<PathBuf>,
    /// Input sets (repeatable): a name (az, ax,az, ay,az, ax,ay,az, omega, az/level, ax,az/level,
    /// az/level,omega, features, features,omega, az-level/omega2, ax,az-level/omega2,
    /// features/omega2; the /level sets need a DC-coupled az, the /omega2 ones either chain), or
    /// paper, beyond, all. Default: paper for table2 and cv10, all for the others.
    #[arg(long = "inputs")]
    inputs: Vec<String>,
    /// Regressors (repeatable; the names of `train --model`). Default: all of them.
    #[arg(long = "regressor", value_parser = parse_regressor, help = regressors_help())]
    regressors: Vec<RegressorKind>,
    /// Seed of the splits and fits (and of the unseen runs' simulation).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
    /// Override a hyperparameter of the fits (repeatable): `REGRESSOR.KEY=VALUE` for one
    /// regressor (`ann.stepmax=1000`), or `KEY=VALUE` for every regressor that has the key
    /// (`trees=100`: GBM and RF). The tables name every override.
    #[arg(long = "set", value_name = "[REGRESSOR.]KEY=VALUE")]
    set: Vec<String>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

/// `Run an evaluation protocol (table2, cv10, ...)`: the protocols `--protocol` takes, from the
/// library's list.
pub fn evaluate_about() -> String {
    let names: Vec<&str> = Protocol::ALL.iter().map(|p| p.name()).collect();
    format!("Run an evaluation protocol ({})", names.join(", "))
}

/// `Regressors (repeatable): ann, gbm, rf, svr. Default: all of them`, from the registry.
fn regressors_help() -> String {
    format!("Regressors (repeatable): {}. Default: all of them", RegressorKind::names())
}

pub fn evaluate(a: EvaluateArgs) -> Result<String> {
    let mut hyperparameters = pipeline::RegressorSettings::paper();
    for kv in &a.set {
        let Some((k, v)) = kv.split_once('=') else {
            bail!("--set {kv}: expected [REGRESSOR.]KEY=VALUE");
        };
        hyperparameters.set(k, v)?;
    }
    let request = pipeline::EvaluateRequest {
        protocol: Protocol::parse(&a.protocol)?,
        inputs: pipeline::input_sets(&a.inputs)?,
        regressors: a.regressors,
        test: a.test,
        hyperparameters,
        unseen_plan: a.unseen_plan,
    };
    let prepared = pipeline::prepare_evaluate(&a.samples, &request, a.seed)?;
    for w in &prepared.warnings {
        eline!("slipsense: warning: {w}");
    }
    eline!("seed {}", a.seed);
    let done = pipeline::run_evaluate(prepared, &a.out, &Bars::new())?;
    Ok(format!(
        "{} {} fits ({} at their step limit), seed {}, {}",
        done.fits,
        done.protocol.name(),
        done.at_limit,
        a.seed,
        done.written
    ))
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
    /// The campaign: a built-in plan (paper: calibrated, IEPE; paper-mems: the same on a DC
    /// chain; paper-ideal: the plan before the calibration; paper-iepe) or a plan TOML file with
    /// Data Sets 1-3.
    #[arg(long, default_value = "paper")]
    plan: String,
}

pub fn reproduce(a: ReproduceArgs) -> Result<String> {
    eline!("seed {}", a.seed);
    let plan = pipeline::load_plan_text(&a.plan)?;
    let done = pipeline::reproduce(&a.out, &plan, a.seed, a.beyond, &Bars::new())?;
    Ok(format!(
        "{}; {} fits in {:.1} s, seed {}, report {}",
        done.summary,
        done.fits,
        done.seconds,
        a.seed,
        done.report.display()
    ))
}
