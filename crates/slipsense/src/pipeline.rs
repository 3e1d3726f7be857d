//! Orchestration: the commands' work over many recordings and many fits, as library calls, so
//! that the `slipsense` binary and other callers (e.g. Python bindings) run the same code
//! (INTERFACES.md, "Commands"; ARCHITECTURE.md: the CLI only parses, dispatches and prints).
//!
//! - [`simulate`]: a plan's runs in parallel, written as recordings, truth files and
//!   `manifest.toml`.
//! - [`read_and_process`] / [`preprocess`]: recordings read and pre-processed in parallel with one
//!   [`PreprocessConfig`], into one [`SampleSet`] that records it.
//! - [`train`]: one fit on every row of a sample set, with its spread model.
//! - [`convert`]: recordings read and written back as their canonical channels (a file, or a
//!   Parquet dataset by run).
//! - [`run_jobs`] / [`evaluate`]: protocol fits in parallel, results in job order.
//! - [`reproduce`]: the paper end to end on the built-in campaign (Table II, 10-fold CV, figures,
//!   report), with [`reproduce_figures`] for its analysis figures.
//! - [`analyze`]: the data-analysis figures of the paper's section III.
//!
//! Parallel work uses rayon's global pool. Progress goes through a [`Reporter`]: one [`Stage`] per
//! parallel step (an overall count), and within a stage one [`Progress`] per running fit (its
//! steps); [`Silent`] ignores it all. The library itself never prints.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::analysis::{self, AnalysisError};
use crate::campaign::{self, Input, Summary};
use crate::eval::protocol::{self, Job, JobResult, Protocol};
use crate::eval::EvalError;
use crate::learn::model::{Estimator, Hyperparameters, RegressorKind};
use crate::learn::spread::SpreadParams;
use crate::learn::{NoProgress, Progress};
use crate::recording::convert::{ConvertTarget, ConvertedRun, Dataset};
use crate::recording::{self, ChannelMap, Format, Manifest, RunInfo};
use crate::report::analysis::{build, AnalysisData, AnalysisFigures, Picks, RecordingCurves};
use crate::report::evaluation::ReproduceInputs;
use crate::report::{self, write_figure, Figure, Report};
use crate::revolution::{Features, PreprocessConfig};
use crate::samples::{InputSet, SampleSet};
use crate::sim::{self, Plan, SimError};
use crate::util::FolderOutput;

/// Receives the progress of a long call (the CLI draws it as progress bars on stderr).
pub trait Reporter: Sync {
    /// A stage of `total` steps begins (e.g. `preprocess`: one step per recording); it ends when
    /// the returned handle is dropped.
    fn stage(&self, name: &str, total: u64) -> Box<dyn Stage + '_>;
}

/// One running stage of a [`Reporter`].
pub trait Stage: Sync {
    /// One more step of the stage is done.
    fn inc(&self);
    /// A fit of this stage begins (labelled e.g. `table2 ds1 gbm az`); the returned [`Progress`]
    /// receives its steps, and the fit ends when it is dropped.
    fn fit(&self, label: &str) -> Box<dyn Progress + '_>;
}

/// A [`Reporter`] that ignores everything.
pub struct Silent;

impl Reporter for Silent {
    fn stage(&self, _name: &str, _total: u64) -> Box<dyn Stage + '_> {
        Box::new(Silent)
    }
}

impl Stage for Silent {
    fn inc(&self) {}
    fn fit(&self, _label: &str) -> Box<dyn Progress + '_> {
        Box::new(NoProgress)
    }
}

/// Errors of the orchestration calls: an area's error, with the file it concerns where the
/// area's own message does not name it.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Any area's error.
    #[error(transparent)]
    Area(#[from] crate::Error),
    /// An error on one input file.
    #[error("{}: {source}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: Box<crate::Error>,
    },
    /// The analysis curves of one recording.
    #[error("{}: {source}", path.display())]
    Curves {
        /// The recording.
        path: PathBuf,
        /// What went wrong.
        source: AnalysisError,
    },
    /// The analysis curves of a simulated run.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A plan file that cannot be read.
    #[error("reading plan {plan}: {source}")]
    PlanRead {
        /// The plan as given.
        plan: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A plan file that does not parse or validate.
    #[error("plan {plan}: {source}")]
    Plan {
        /// The plan as given.
        plan: String,
        /// What is wrong.
        source: SimError,
    },
    /// An output directory or file that cannot be created or written.
    #[error("{what} {}: {source}", path.display())]
    Output {
        /// `creating` or `writing`.
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No recording gave a complete revolution.
    #[error("no complete revolution in {} recording(s): {summary}", summary.recordings)]
    NoRevolution {
        /// What the pre-processing found.
        summary: Summary,
    },
    /// A request that cannot be carried out as given (e.g. holdout without test samples).
    #[error("{what}")]
    Usage {
        /// What is wrong.
        what: String,
    },
    /// A samples file without rows.
    #[error("{}: no samples", path.display())]
    NoSamples {
        /// The file.
        path: PathBuf,
    },
    /// A plan that would need more memory or disk than there is ([`sim::cost`]).
    #[error("{what}; nothing was simulated")]
    TooCostly {
        /// The estimate and the limit.
        what: String,
    },
}

/// `From` each area's error, through [`crate::Error`].
macro_rules! from_area {
    ($($t:ty),*) => {$(
        impl From<$t> for PipelineError {
            fn from(e: $t) -> Self {
                PipelineError::Area(e.into())
            }
        }
    )*};
}
from_area!(
    crate::recording::RecordingError,
    crate::config::ConfigError,
    crate::revolution::PreprocessError,
    crate::samples::SampleError,
    crate::sim::SimError,
    crate::eval::EvalError,
    crate::report::ReportError
);

/// Write a folder output through a [`FolderOutput`]: `write` fills a temporary sibling folder,
/// whose files are moved into `out` only once `write` succeeded, so a failed run leaves `out` as
/// it was (and creates no folder).
fn into_folder<T>(out: &Path, write: impl FnOnce(&Path) -> Result<T, PipelineError>) -> Result<T, PipelineError> {
    let folder = FolderOutput::begin(out).map_err(|source| PipelineError::Output {
        what: "creating",
        path: out.to_path_buf(),
        source,
    })?;
    let value = write(folder.dir())?;
    folder.commit().map_err(|source| PipelineError::Output {
        what: "moving into place",
        path: out.to_path_buf(),
        source,
    })?;
    Ok(value)
}

/// A built-in plan by name (`paper`, the Table I campaign, or `paper-iepe`, the same on an
/// AC-coupled chain: [`sim::BUILTIN_PLANS`]) or a plan TOML file.
pub fn load_plan(plan: &str) -> Result<Plan, PipelineError> {
    load_plan_text(plan).map(|(p, _)| p)
}

/// [`load_plan`], with the plan's TOML text: the file's, or a built-in plan's documented file.
pub fn load_plan_text(plan: &str) -> Result<(Plan, String), PipelineError> {
    if let (Some(p), Some(text)) = (Plan::builtin(plan), Plan::builtin_toml(plan)) {
        return Ok((p, text.to_string()));
    }
    let text =
        std::fs::read_to_string(plan).map_err(|source| PipelineError::PlanRead { plan: plan.to_string(), source })?;
    let p = Plan::from_toml(&text).map_err(|source| PipelineError::Plan { plan: plan.to_string(), source })?;
    Ok((p, text))
}

/// A plan as TOML with every key (what `simulate` writes beside the recordings, and what the
/// samples of a simulated campaign record).
pub fn plan_toml(plan: &Plan) -> String {
    // a plan is numbers, strings and tables of them: it always has a TOML form
    toml::to_string(plan).unwrap_or_default()
}

/// What [`simulate`] wrote.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The manifest written beside the recordings.
    pub manifest: Manifest,
    /// DAQ samples written, over all recordings.
    pub samples: usize,
}

/// Simulate every run of `plan` with `seed` (in parallel; stage `simulate`), writing each
/// recording in `format` and its truth file into `out`, then `manifest.toml`. A plan whose
/// memory or disk estimate ([`sim::cost::PlanCost`]) is too large is refused first; the folder
/// is written as a [`FolderOutput`], so a failure leaves `out` as it was.
pub fn simulate(
    plan: &Plan,
    seed: u64,
    format: Format,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Simulated, PipelineError> {
    plan.validate()?;
    let cost = sim::cost::PlanCost::of(plan, format, rayon::current_num_threads());
    cost.check(sim::cost::available_bytes(out)).map_err(|what| PipelineError::TooCostly { what })?;
    into_folder(out, |out| {
        let specs = plan.runs();
        let stage = progress.stage("simulate", specs.len() as u64);
        let infos: Vec<(RunInfo, usize)> = specs
            .par_iter()
            .enumerate()
            .map(|(i, spec)| -> Result<(RunInfo, usize), PipelineError> {
                let run = sim::simulate_run(plan, spec, i, seed)?;
                let file = format!("{}.{}", spec.name, format.extension());
                recording::write(&out.join(&file), &run.recording, format)?;
                recording::write_truth(&out.join(format!("{}.truth.csv", spec.name)), &run.truth)?;
                stage.inc();
                let info = RunInfo {
                    file,
                    dataset: Some(spec.dataset),
                    vx_kmh: Some(spec.vx_kmh),
                    fz_n: Some(spec.fz_n),
                    mu: spec.mu_reported,
                };
                Ok((info, run.recording.t_s.len()))
            })
            .collect::<Result<_, _>>()?;
        drop(stage);
        let samples: usize = infos.iter().map(|(_, n)| n).sum();
        let manifest = Manifest { runs: infos.into_iter().map(|(i, _)| i).collect() };
        manifest.write(&out.join("manifest.toml"))?;
        // the plan beside the recordings: samples made from them record it, and the unseen
        // protocol simulates on its chain, tire and rig
        let plan_path = out.join(campaign::PLAN_FILE);
        let text = plan_toml(plan);
        crate::util::write_bytes_atomic(&plan_path, text.as_bytes()).map_err(|source| PipelineError::Output {
            what: "writing",
            path: plan_path.clone(),
            source,
        })?;
        Ok(Simulated { manifest, samples })
    })
}

/// Recordings read and pre-processed, with what was needed to read them.
pub struct Loaded {
    /// The recordings resolved from the inputs, with their run metadata.
    pub inputs: Vec<Input>,
    /// The channel map they were read with.
    pub map: ChannelMap,
    /// The pre-processing configuration.
    pub cfg: PreprocessConfig,
    /// One result per input, in input order.
    pub processed: Vec<campaign::Processed>,
}

/// How recordings are read (issue 9, "Recordings without a rig"): the channel map, and the
/// nominal belt speed and load of every run, given on the command line (`--vx`, `--fz`).
///
/// A run's nominal speed (and likewise its load) is, in order: the one given here, the
/// manifest's, the median of the recording's rig channel, or none (an empty `vx_kmh` cell in
/// the samples; road data).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sources {
    /// The channel map (identity by default).
    pub map: ChannelMap,
    /// Nominal belt speed, km/h, for every run (finite, > 0); `None`: from the manifest or rig.
    pub vx_kmh: Option<f64>,
    /// Nominal load, N, for every run (finite, > 0); `None`: from the manifest or rig.
    pub fz_n: Option<f64>,
}

impl Sources {
    /// The channel map file `channels` (identity if `None`) with the sample rate `rate_hz`, if
    /// given, replacing the map's ([`ChannelMap::with_rate_hz`]).
    pub fn load(channels: Option<&Path>, rate_hz: Option<f64>) -> Result<Sources, PipelineError> {
        let map = match channels {
            Some(p) => ChannelMap::load(p)?,
            None => ChannelMap::default(),
        };
        let map = match rate_hz {
            Some(r) => map.with_rate_hz(r).map_err(|_| PipelineError::Usage {
                what: format!("--rate {r}: a sample rate must be finite and > 0"),
            })?,
            None => map,
        };
        Ok(Sources { map, vx_kmh: None, fz_n: None })
    }

    /// Check the nominal values (finite, > 0), naming the option.
    pub fn check(&self) -> Result<(), PipelineError> {
        for (name, v) in [("--vx", self.vx_kmh), ("--fz", self.fz_n)] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(PipelineError::Usage { what: format!("{name} {v}: expected a finite value > 0") });
            }
        }
        Ok(())
    }
}

/// Read and pre-process with `cfg` every recording of `inputs` (directories or files, as
/// [`campaign::resolve_inputs`]) in parallel (stage `preprocess`), reading channels through
/// `sources`' channel map and taking its nominal speed and load ([`Sources`]).
pub fn read_and_process(
    inputs: &[PathBuf],
    sources: &Sources,
    cfg: &PreprocessConfig,
    progress: &dyn Reporter,
) -> Result<Loaded, PipelineError> {
    sources.check()?;
    let map = sources.map.clone();
    let mut inputs = campaign::resolve_inputs(inputs)?;
    for input in &mut inputs {
        input.meta.vx_kmh = sources.vx_kmh.or(input.meta.vx_kmh);
        input.meta.fz_n = sources.fz_n.or(input.meta.fz_n);
    }
    cfg.validate()?;
    let stage = progress.stage("preprocess", inputs.len() as u64);
    let one = |input: &Input| -> Result<campaign::Processed, PipelineError> {
        let (rec, warnings) = recording::read_with_warnings(&input.path, &map)?;
        let mut p = campaign::process(&rec, &input.meta, cfg)
            .map_err(|e| PipelineError::Input { path: input.path.clone(), source: Box::new(e.into()) })?;
        p.warnings = warnings;
        stage.inc();
        Ok(p)
    };
    // Largest file first ([`largest_first`]): splitting the list in halves left one thread with
    // 1.1 M of the 20 kHz plan's 1.8 M samples (files of 0.2, 0.3 and 0.4 M in that order).
    // Each recording is processed alone, so the order changes no result.
    let size = |i: &Input| std::fs::metadata(&i.path).map_or(0, |m| m.len());
    let mut order: Vec<usize> = (0..inputs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(size(&inputs[i])));
    let processed = largest_first(&order, |i| one(&inputs[i]));
    drop(stage);
    Ok(Loaded { processed: processed?, inputs, map, cfg: cfg.clone() })
}

/// [`read_and_process`], then write the samples (which record `cfg`) to `out` (CSV or Parquet by
/// extension), with the scalar feature columns when `features`. An error if no recording gave a
/// complete revolution.
pub fn preprocess(
    inputs: &[PathBuf],
    sources: &Sources,
    cfg: &PreprocessConfig,
    out: &Path,
    features: bool,
    progress: &dyn Reporter,
) -> Result<Summary, PipelineError> {
    let loaded = read_and_process(inputs, sources, cfg, progress)?;
    let (mut set, feats, summary) = campaign::combine(loaded.processed, &loaded.cfg);
    set.plan = campaign::campaign_plan(inputs);
    if set.rows.is_empty() {
        return Err(PipelineError::NoRevolution { summary });
    }
    campaign::write_samples(out, &set, features.then_some(&feats))?;
    Ok(summary)
}

/// `slipsense train`: fit `hyperparameters` on every row of `samples` reading `inputs` with
/// `seed`, reporting to `progress`, then the spread model on the same rows (its defaults). The
/// caller saves the model ([`Estimator::save`]) and warns when it stopped at its step limit.
pub fn train(
    samples: &SampleSet,
    hyperparameters: &Hyperparameters,
    inputs: InputSet,
    seed: u64,
    progress: &dyn Progress,
) -> Result<Estimator, PipelineError> {
    let rows: Vec<usize> = (0..samples.rows.len()).collect();
    let learn = |e: crate::learn::LearnError| PipelineError::Area(e.into());
    Estimator::fit_with_spread(samples, &rows, hyperparameters, inputs, seed, &SpreadParams::default(), progress)
        .map_err(learn)
}

/// What [`convert`] wrote: one entry per recording, in input order.
#[derive(Debug, Clone)]
pub struct Converted {
    /// Where it went.
    pub target: ConvertTarget,
    /// Each recording's table.
    pub runs: Vec<ConvertedRun>,
    /// The readers' warnings (data left out, slip above the warning limit), in input order.
    pub warnings: Vec<String>,
}

/// `slipsense convert` ([`crate::recording::convert`]): every recording of `inputs` (directories
/// or files, as [`campaign::resolve_inputs`]) read through `sources`' channel map and written as
/// its canonical channels to `out`: a `.csv` or `.parquet` file (one recording only), or a
/// Parquet dataset partitioned by run (a directory). Stage `convert`, one step per recording;
/// recordings are read one at a time, so memory holds one.
pub fn convert(
    inputs: &[PathBuf],
    sources: &Sources,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Converted, PipelineError> {
    let target = ConvertTarget::of(out)?;
    let inputs = campaign::resolve_inputs(inputs)?;
    let warnings = std::cell::RefCell::new(Vec::new());
    let read = |input: &Input| {
        // The reader's errors name the file already.
        let (rec, w) = recording::read_with_warnings(&input.path, &sources.map)?;
        warnings.borrow_mut().extend(w);
        Ok::<_, PipelineError>(rec)
    };
    let stage = progress.stage("convert", inputs.len() as u64);
    let runs = match &target {
        ConvertTarget::Csv(path) | ConvertTarget::Parquet(path) => {
            let [input] = inputs.as_slice() else {
                return Err(PipelineError::Usage {
                    what: format!(
                        "{} recordings for one file {}: give a directory (DIR/) for a dataset by run",
                        inputs.len(),
                        path.display()
                    ),
                });
            };
            let parquet = matches!(target, ConvertTarget::Parquet(_));
            let run = recording::convert::write_table_file(&read(input)?, path, parquet)?;
            stage.inc();
            vec![run]
        }
        ConvertTarget::Dataset(dir) => {
            let mut dataset = Dataset::create(dir)?;
            let mut runs = Vec::with_capacity(inputs.len());
            for input in &inputs {
                runs.push(dataset.add(&read(input)?)?);
                stage.inc();
            }
            dataset.finish()?;
            runs
        }
    };
    Ok(Converted { target, runs, warnings: warnings.into_inner() })
}

/// Run `jobs` on `set` in parallel with the paper's hyperparameters of each job's regressor
/// (stage `what`, one fit per job); results in job order.
pub fn run_jobs(
    set: &SampleSet,
    jobs: &[Job],
    what: &str,
    progress: &dyn Reporter,
) -> Result<Vec<JobResult>, EvalError> {
    run_jobs_with(set, jobs, &RegressorSettings::paper(), what, progress)
}

/// `run(i)` for every `i` of `order` (a permutation of `0..order.len()`), largest first: each
/// worker takes the next item as it becomes free (greedy list scheduling), so the last to start
/// are the small ones and the threads finish together. After an error no new item starts.
/// Returns the results in index order, or the first error in index order: a slot stays empty
/// only for an item not started after a failure, whose error is among the filled slots.
fn largest_first<T: Send, E: Send>(order: &[usize], run: impl Fn(usize) -> Result<T, E> + Sync) -> Result<Vec<T>, E> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel();
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads().min(order.len()) {
            let tx = tx.clone();
            let (next, failed, run) = (&next, &failed, &run);
            s.spawn(move |_| {
                while !failed.load(Ordering::Relaxed) {
                    let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                    let r = run(i);
                    failed.fetch_or(r.is_err(), Ordering::Relaxed);
                    // the receiver outlives the scope, so a send cannot fail
                    let _ = tx.send((i, r));
                }
            });
        }
    });
    drop(tx);
    let mut done: Vec<Option<Result<T, E>>> = (0..order.len()).map(|_| None).collect();
    for (i, r) in rx {
        if let Some(slot) = done.get_mut(i) {
            *slot = Some(r);
        }
    }
    done.into_iter().flatten().collect()
}

/// [`run_jobs`] with the hyperparameters of `settings` (e.g. `evaluate --set stepmax=10`).
pub fn run_jobs_with(
    set: &SampleSet,
    jobs: &[Job],
    settings: &RegressorSettings,
    what: &str,
    progress: &dyn Reporter,
) -> Result<Vec<JobResult>, EvalError> {
    let stage = progress.stage(what, jobs.len() as u64);
    // Longest first ([`largest_first`]); every fit is deterministic and independent, so the
    // order changes no result.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| expected_cost(&jobs[b]).total_cmp(&expected_cost(&jobs[a])));
    let out = largest_first(&order, |i| {
        let job = &jobs[i];
        let hyper = settings.get(job.regressor);
        let fit = stage.fit(&job.label());
        let r = protocol::run_job_with_progress(set, job, &hyper, fit.as_ref());
        drop(fit);
        stage.inc();
        r
    });
    drop(stage);
    out
}

/// A fit's expected cost, to schedule the longest first: rows times inputs, weighted by
/// regressor from the fit-seconds of `reproduce` (per row and input, the ANN's Rprop+ steps and
/// the GBM's 4295 trees cost about the same; SVR and RF about a tenth). Only the order uses it.
fn expected_cost(job: &Job) -> f64 {
    let weight = match job.regressor {
        RegressorKind::Ann | RegressorKind::Gbm => 1.0,
        _ => 0.1,
    };
    weight * job.train.len() as f64 * (job.inputs.columns().len() + 1) as f64
}

/// The hyperparameters of every regressor for a run of fits: the paper's settings, with the
/// overrides given to [`RegressorSettings::set`] (`evaluate --set [REGRESSOR.]KEY=VALUE`).
#[derive(Debug, Clone, PartialEq)]
pub struct RegressorSettings {
    hypers: Vec<Hyperparameters>,
    overrides: Vec<String>,
}

impl Default for RegressorSettings {
    fn default() -> Self {
        RegressorSettings::paper()
    }
}

impl RegressorSettings {
    /// The paper's settings for every regressor (the default).
    pub fn paper() -> Self {
        RegressorSettings { hypers: RegressorKind::ALL.map(Hyperparameters::paper).to_vec(), overrides: Vec::new() }
    }

    /// The hyperparameters of `kind`.
    pub fn get(&self, kind: RegressorKind) -> Hyperparameters {
        self.hypers.iter().find(|h| h.kind() == kind).cloned().unwrap_or_else(|| Hyperparameters::paper(kind))
    }

    /// Override one hyperparameter. `key` is `REGRESSOR.KEY` (e.g. `ann.stepmax`) for one
    /// regressor, or a bare `KEY` for every regressor that has it (`trees`: GBM and RF). An
    /// unknown regressor, a key no regressor has, or a value out of range is an error, and then
    /// nothing is changed.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), PipelineError> {
        let key = key.trim();
        let (only, bare) = match key.split_once('.') {
            Some((r, k)) => {
                let kind = RegressorKind::parse(r).ok_or_else(|| PipelineError::Usage {
                    what: format!(
                        "--set {key}: unknown regressor {r}; valid: {}",
                        RegressorKind::ALL.map(RegressorKind::name).join(", ")
                    ),
                })?;
                (Some(kind), k.trim())
            }
            None => (None, key),
        };
        let mut hypers = self.hypers.clone();
        let mut applied = Vec::new();
        let mut unknown = Vec::new();
        for h in hypers.iter_mut().filter(|h| only.is_none_or(|k| h.kind() == k)) {
            match h.set(bare, value) {
                Ok(()) => applied.push(h.kind()),
                // A bare key applies to the regressors that have it; the others are skipped.
                Err(e @ crate::learn::LearnError::UnknownKey { .. }) => unknown.push(e.to_string()),
                Err(e) => return Err(PipelineError::Area(e.into())),
            }
        }
        if applied.is_empty() {
            return Err(PipelineError::Usage { what: format!("--set {key}: {}", unknown.join("; ")) });
        }
        self.hypers = hypers;
        self.overrides.extend(applied.iter().map(|k| format!("{}.{bare}={}", k.name(), value.trim())));
        Ok(())
    }

    /// The overrides applied, in order, as `regressor.key=value`; empty for the paper's settings.
    pub fn overrides(&self) -> &[String] {
        &self.overrides
    }
}

/// What [`evaluate`] did.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The protocol.
    pub protocol: Protocol,
    /// Fits run.
    pub fits: usize,
    /// Fits that stopped at their step limit (`stop = maxsteps`).
    pub at_limit: usize,
    /// What was written, and where: `wrote table2.csv, table2.md to OUT`, naming the output
    /// folder as given (the files are written into a temporary sibling and moved into it).
    pub written: String,
    /// Warnings for the caller to show (e.g. an input set left out).
    pub warnings: Vec<String>,
}

/// Run `protocol` on the samples file `samples` with `seed`, writing its tables into `out`.
pub fn evaluate(
    samples: &Path,
    request: &EvaluateRequest,
    seed: u64,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Evaluated, PipelineError> {
    let prepared = prepare_evaluate(samples, request, seed)?;
    run_evaluate(prepared, out, progress)
}

/// An evaluation whose samples are read, input sets checked and jobs made ([`prepare_evaluate`]),
/// ready to run ([`run_evaluate`]).
#[derive(Debug)]
pub struct PreparedEvaluation {
    protocol: Protocol,
    seed: u64,
    set: SampleSet,
    jobs: Vec<Job>,
    settings: RegressorSettings,
    /// Warnings for the caller to show (e.g. an input set left out).
    pub warnings: Vec<String>,
}

/// The checks and jobs of [`evaluate`], before anything is written: a caller can report a bad
/// request before it announces the run.
pub fn prepare_evaluate(
    samples: &Path,
    request: &EvaluateRequest,
    seed: u64,
) -> Result<PreparedEvaluation, PipelineError> {
    let protocol = request.protocol;
    if request.test.is_some() && protocol != Protocol::Holdout {
        return Err(PipelineError::Usage { what: "--test is for --protocol holdout only".into() });
    }
    if request.unseen_plan.is_some() && protocol != Protocol::Unseen {
        return Err(PipelineError::Usage { what: "--unseen-plan is for --protocol unseen only".into() });
    }
    let default: &[InputSet] = if protocol.is_paper() { &InputSet::ALL } else { &InputSet::EVERY };
    let mut inputs = if request.inputs.is_empty() { default.to_vec() } else { request.inputs.clone() };
    let mut set = SampleSet::read(samples)?;
    if let Some(p) = &request.unseen_plan {
        set.plan = Some(load_plan_text(p)?.1);
    }
    let mut warnings = check_labels(&set, samples, protocol)?;
    // An input set the samples cannot feed: refused when named, left out (with a warning) when
    // it came with the default.
    let lacking = |i: InputSet| set.rows.iter().find_map(|s| s.missing_column(i));
    if request.inputs.is_empty() {
        inputs.retain(|&i| match lacking(i) {
            Some(c) => {
                warnings.push(format!("input set {} left out: {} lacks column {c}", i.name(), samples.display()));
                false
            }
            None => true,
        });
    } else if let Some((i, c)) = inputs.iter().find_map(|&i| lacking(i).map(|c| (i, c))) {
        return Err(PipelineError::Usage {
            what: format!(
                "input set {} needs column {c}, which {} lacks (preprocess --features writes it)",
                i.name(),
                samples.display()
            ),
        });
    }
    let cfg = set.preprocess_config();
    let mut test_warnings = Vec::new();
    let transfer = |train: SampleSet| -> Result<(SampleSet, usize, Vec<String>), PipelineError> {
        if protocol == Protocol::Unseen {
            return Ok(crate::eval::unseen::transfer_set(&train, seed, &cfg)?);
        }
        let Some(path) = &request.test else {
            return Err(PipelineError::Usage { what: "holdout needs --test TEST.(csv|parquet)".into() });
        };
        let test = SampleSet::read(path)?;
        test_warnings = check_labels(&test, path, protocol)?;
        crate::config::check_same(&test.preprocess_config(), &train.preprocess_config())
            .map_err(|e| PipelineError::Usage { what: format!("{}: {e}", path.display()) })?;
        let held_out = test.rows.iter().map(|s| s.run.clone()).collect();
        let n_train = train.rows.len();
        Ok((crate::eval::unseen::concat(&train, &test), n_train, held_out))
    };
    let (set, mut jobs) = protocol_jobs(set, protocol, &inputs, seed, transfer)?;
    warnings.append(&mut test_warnings);
    if !request.regressors.is_empty() {
        jobs.retain(|j| request.regressors.contains(&j.regressor));
    }
    Ok(PreparedEvaluation { protocol, seed, set, jobs, settings: request.hyperparameters.clone(), warnings })
}

/// The labels `protocol` scores against or groups by, on every row: `slip` always (unlabelled
/// samples, e.g. road data, cannot be evaluated), `vx_kmh` for loso, `fz_n` for lolo. The error
/// names the column and its first empty row. Then the slip range ([`SampleSet::check_slip`]):
/// its error, or its warnings.
fn check_labels(set: &SampleSet, path: &Path, protocol: Protocol) -> Result<Vec<String>, PipelineError> {
    type Has = fn(&crate::samples::Sample) -> bool;
    let mut needs: Vec<(&str, Has)> = vec![("slip", |s| s.slip.is_some())];
    match protocol {
        Protocol::Loso => needs.push(("vx_kmh", |s| s.vx_kmh.is_finite())),
        Protocol::Lolo => needs.push(("fz_n", |s| s.fz_n.is_finite())),
        _ => {}
    }
    for (column, has) in needs {
        let empty: Vec<usize> = set.rows.iter().enumerate().filter(|(_, s)| !has(s)).map(|(i, _)| i).collect();
        if let Some(first) = empty.first() {
            return Err(PipelineError::Usage {
                what: format!(
                    "{}: evaluate {} needs column {column} on every row; it is empty on {} of {} rows (first: row {})",
                    path.display(),
                    protocol.name(),
                    empty.len(),
                    set.rows.len(),
                    first + 1
                ),
            });
        }
    }
    Ok(set.check_slip(path)?)
}

/// Run a [`PreparedEvaluation`]'s fits and write its tables into `out`.
pub fn run_evaluate(
    prepared: PreparedEvaluation,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Evaluated, PipelineError> {
    let PreparedEvaluation { protocol, seed, set, jobs, settings, warnings } = prepared;
    let results = run_jobs_with(&set, &jobs, &settings, protocol.name(), progress)?;
    let files = into_folder(out, |dir| {
        Ok(report::results::write_protocol(dir, protocol, &results, seed, settings.overrides())?)
    })?;
    let written = format!("wrote {} to {}", files.join(", "), out.display());
    let at_limit = results.iter().filter(|r| r.report.stop == crate::learn::Stop::MaxSteps).count();
    Ok(Evaluated { protocol, fits: results.len(), at_limit, written, warnings })
}

/// What `evaluate` runs: the protocol, its input sets and regressors (empty: the protocol's
/// default, the paper's four input sets for table2 and cv10 and every input set otherwise; all
/// four regressors), the test samples of holdout, and the regressors' hyperparameters.
#[derive(Debug, Clone)]
pub struct EvaluateRequest {
    /// The protocol.
    pub protocol: Protocol,
    /// The input sets (empty: the protocol's default).
    pub inputs: Vec<InputSet>,
    /// The regressors (empty: all four).
    pub regressors: Vec<RegressorKind>,
    /// The test samples of holdout.
    pub test: Option<PathBuf>,
    /// The hyperparameters ([`RegressorSettings::paper`] for the paper's); overrides are named
    /// in the tables written.
    pub hyperparameters: RegressorSettings,
    /// The plan (a built-in name or a TOML file) on whose models `unseen` simulates its runs,
    /// for samples that record none, or to replace the one they record; `None`: the samples'
    /// own ([`SampleSet::plan`]), else every default.
    pub unseen_plan: Option<String>,
}

/// The input sets named by `names` (an input set's name, or `paper`, `beyond`, `all`), in order
/// and without repeats; `None` for an unknown name.
pub fn input_sets(names: &[String]) -> Result<Vec<InputSet>, PipelineError> {
    let mut out: Vec<InputSet> = Vec::new();
    for n in names {
        let add: Vec<InputSet> = match n.trim() {
            "paper" => InputSet::ALL.to_vec(),
            "beyond" => InputSet::BEYOND.to_vec(),
            "all" => InputSet::EVERY.to_vec(),
            other => vec![InputSet::parse(other).ok_or_else(|| PipelineError::Usage {
                what: format!(
                    "unknown input set {other}; valid: {}, paper, beyond, all",
                    InputSet::EVERY.iter().map(|i| i.name()).collect::<Vec<_>>().join(", ")
                ),
            })?],
        };
        for i in add {
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
    Ok(out)
}

/// The jobs of `protocol` on `set` (for unseen and holdout, with the test rows that `transfer`
/// appends to the training rows).
pub fn protocol_jobs(
    set: SampleSet,
    protocol: Protocol,
    inputs: &[InputSet],
    seed: u64,
    transfer: impl FnOnce(SampleSet) -> Result<(SampleSet, usize, Vec<String>), PipelineError>,
) -> Result<(SampleSet, Vec<Job>), PipelineError> {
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
            let group = protocol::group_of(protocol).ok_or_else(|| PipelineError::Usage {
                what: format!("{} is not a leave-one-out protocol", protocol.name()),
            })?;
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

/// What [`reproduce`] did.
#[derive(Debug, Clone)]
pub struct Reproduced {
    /// What the pre-processing of the campaign found.
    pub summary: Summary,
    /// Wall time of the whole call, s.
    pub seconds: f64,
    /// The fits run: 224 for the paper (64 Table II + 160 CV), more with `beyond`.
    pub fits: usize,
    /// The report written (`index.html` in the output directory).
    pub report: PathBuf,
}

/// Every run of `plan` simulated with `seed` and pre-processed with `cfg` in memory, in
/// parallel (a `simulate` stage): the samples (recording `cfg`), their features, and the summary.
/// The result does not depend on the thread count.
pub fn simulate_and_preprocess(
    plan: &Plan,
    seed: u64,
    cfg: &PreprocessConfig,
    progress: &dyn Reporter,
) -> Result<(SampleSet, Vec<Features>, Summary), PipelineError> {
    let specs = plan.runs();
    let stage = progress.stage("simulate", specs.len() as u64);
    let processed: Vec<campaign::Processed> = specs
        .par_iter()
        .enumerate()
        .map(|(i, spec)| -> Result<campaign::Processed, PipelineError> {
            let run = sim::simulate_run(plan, spec, i, seed)?;
            let meta = campaign::meta_for_spec(spec);
            let p = campaign::process(&run.recording, &meta, cfg)?;
            stage.inc();
            Ok(p)
        })
        .collect::<Result<_, _>>()?;
    drop(stage);
    let (mut set, features, summary) = campaign::combine(processed, cfg);
    set.plan = Some(plan_toml(plan));
    Ok((set, features, summary))
}

/// The paper end to end on the built-in campaign with `seed`, into `out`: the paper plan
/// simulated and pre-processed in memory with the default config (stage `simulate`), Table II
/// (64 fits) and 10-fold CV (160 fits) in one stage, longest fits first, the analysis figures
/// and the report.
pub fn reproduce(
    out: &Path,
    plan: &(Plan, String),
    seed: u64,
    beyond: bool,
    progress: &dyn Reporter,
) -> Result<Reproduced, PipelineError> {
    let t0 = Instant::now();
    let (summary, fits) = into_folder(out, |dir| reproduce_into(dir, plan, seed, beyond, t0, progress))?;
    Ok(Reproduced { summary, seconds: t0.elapsed().as_secs_f64(), fits, report: out.join("index.html") })
}

fn reproduce_into(
    out: &Path,
    (plan, plan_toml): &(Plan, String),
    seed: u64,
    beyond: bool,
    t0: Instant,
    progress: &dyn Reporter,
) -> Result<(Summary, usize), PipelineError> {
    let cfg = PreprocessConfig::default();
    let (set, features, summary) = simulate_and_preprocess(plan, seed, &cfg, progress)?;
    let t_pre = t0.elapsed().as_secs_f64();
    // Table II's and the CV's fits in one pool, longest first: no thread idles at the end of
    // Table II while its longest fit finishes.
    let t1 = Instant::now();
    let mut jobs = protocol::table2_jobs(&set, seed)?;
    let n_table2 = jobs.len();
    jobs.extend(protocol::cv10_jobs(&set, seed)?);
    let stage = format!("table2 + cv10 ({n_table2} + {} fits)", jobs.len() - n_table2);
    let mut table2 = run_jobs(&set, &jobs, &stage, progress)?;
    let cv10 = table2.split_off(n_table2);
    let mut timings = vec![("simulate + preprocess".to_string(), t_pre), (stage, t1.elapsed().as_secs_f64())];
    let mut beyond_results = Vec::new();
    if beyond {
        let t3 = Instant::now();
        // Table II Data Set 4 and the CV of the input sets beyond the paper, in one pool: the
        // protocols' seen-condition figures.
        let mut jobs: Vec<_> =
            protocol::table2_jobs_for(&set, seed, &InputSet::BEYOND)?.into_iter().filter(|j| j.dataset == 4).collect();
        let n_t2 = jobs.len();
        jobs.extend(protocol::cv10_jobs_for(&set, seed, &InputSet::BEYOND)?);
        let mut t2 = run_jobs(&set, &jobs, "table2 + cv10 beyond", progress)?;
        let cv = t2.split_off(n_t2);
        beyond_results.push((Protocol::Table2, t2));
        beyond_results.push((Protocol::Cv10, cv));
        for p in [Protocol::Loso, Protocol::Lolo, Protocol::Loro, Protocol::Unseen] {
            let transfer = |train: SampleSet| Ok(crate::eval::unseen::transfer_set(&train, seed, &cfg)?);
            let (all, jobs) = protocol_jobs(set.clone(), p, &InputSet::EVERY, seed, transfer)?;
            beyond_results.push((p, run_jobs(&all, &jobs, p.name(), progress)?));
        }
        timings.push((
            "beyond the paper (table2, cv10, loso, lolo, loro, unseen)".to_string(),
            t3.elapsed().as_secs_f64(),
        ));
    }
    let inputs = ReproduceInputs {
        samples: &set,
        summary: &summary,
        table2: &table2,
        cv10: &cv10,
        seed,
        plan: plan_toml,
        overrides: &[],
        stages: &timings,
        beyond: &beyond_results,
    };
    let analysis = reproduce_figures(out, plan, seed, &set, &features, &cfg)?;
    report::evaluation::write_reproduce(out, &inputs, &analysis)?;
    let fits = table2.len() + cv10.len() + beyond_results.iter().map(|(_, r)| r.len()).sum::<usize>();
    Ok((summary, fits))
}

/// The analysis figures of `reproduce`: the picked runs of `plan` are simulated again
/// (deterministic for the seed, so they are the runs whose samples `set` holds) and
/// pre-processed with `cfg` for their curves; `analysis.json` is written into `out`.
pub fn reproduce_figures(
    out: &Path,
    plan: &Plan,
    seed: u64,
    set: &SampleSet,
    features: &[Features],
    cfg: &PreprocessConfig,
) -> Result<Vec<(String, Figure, String)>, PipelineError> {
    let picks = Picks::choose(set);
    let specs = plan.runs();
    let mut curves = RecordingCurves::default();
    for run in picks.runs() {
        let Some((i, spec)) = specs.iter().enumerate().find(|(_, s)| s.name == run) else { continue };
        let sim = sim::simulate_run(plan, spec, i, seed)?;
        let meta = campaign::meta_for_spec(spec);
        let p = campaign::process(&sim.recording, &meta, cfg)?;
        curves.add_run(&picks, &sim.recording, &p.extraction, cfg)?;
    }
    let data = AnalysisData { samples: set.clone(), features: features.to_vec(), features_from_window: false, curves };
    let figs = build(&data);
    write_analysis_json(out, &figs)?;
    Ok(figs.figures)
}

/// Whether `path` is a samples file rather than a recording: a CSV whose header names the window
/// columns, or a Parquet file that reads as samples.
pub fn is_samples_file(path: &Path) -> bool {
    if !path.is_file() {
        return false;
    }
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    match ext.as_str() {
        "csv" => {
            use std::io::BufRead;
            let Ok(f) = std::fs::File::open(path) else { return false };
            let mut line = String::new();
            let _ = std::io::BufReader::new(f).read_line(&mut line);
            line.split(',').any(|c| c.trim().trim_matches('"') == "az_00")
        }
        "parquet" | "pq" => SampleSet::read(path).is_ok(),
        _ => false,
    }
}

/// The features of a samples file: its feature columns when present, else from the window
/// (then the flag is true).
fn samples_features(set: &SampleSet, extra: &[(String, Vec<f64>)]) -> (Vec<Features>, bool) {
    let col = |name: &str| extra.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    match (col("z_min"), col("z_lp"), col("z_tp")) {
        (Some(zmin), Some(zlp), Some(ztp)) => {
            let zdiff = col("z_diff");
            let patch = col("patch_deg");
            let f = (0..set.rows.len())
                .map(|i| {
                    let g = |v: Option<&Vec<f64>>| v.and_then(|v| v.get(i).copied()).unwrap_or(f64::NAN);
                    let (a, b, c) = (g(Some(zmin)), g(Some(zlp)), g(Some(ztp)));
                    let d = zdiff.map_or(b - c, |_| g(zdiff));
                    Features { z_min: a, z_lp: b, z_tp: c, z_diff: d, patch_deg: g(patch), patch_s: g(col("patch_s")) }
                })
                .collect();
            (f, false)
        }
        _ => (set.rows.iter().map(|s| analysis::window_features(&s.az)).collect(), true),
    }
}

/// `analysis.json`: the figures drawn, the skipped ones with reasons, and the statement checks.
fn write_analysis_json(out: &Path, figs: &AnalysisFigures) -> Result<(), PipelineError> {
    let json = serde_json::json!({
        "figures": figs.figures.iter().map(|f| f.0.clone()).collect::<Vec<_>>(),
        "skipped": figs.skipped.iter().map(|(s, r)| serde_json::json!({"figure": s, "reason": r})).collect::<Vec<_>>(),
        "checks": figs.checks,
    });
    let p = out.join("analysis.json");
    let write = |source| PipelineError::Output { what: "writing", path: p.clone(), source };
    let bytes = serde_json::to_vec_pretty(&json).map_err(|e| write(std::io::Error::other(e)))?;
    std::fs::write(&p, bytes).map_err(write)
}

/// Write every figure (SVG + PNG), `analysis.json` and `index.html` into `out`; `what` names the
/// data in the report.
fn write_analysis(out: &Path, figs: &AnalysisFigures, what: &str) -> Result<(), PipelineError> {
    for (stem, fig, _) in &figs.figures {
        write_figure(out, stem, fig)?;
    }
    write_analysis_json(out, figs)?;
    let mut html = Report::new("slipsense: data analysis (paper section III)");
    html.paragraph(format!("The data-analysis figures of Xu et al., section III, drawn from {what}."));
    for (_, fig, caption) in &figs.figures {
        html.figure(fig, caption.clone())?;
    }
    if !figs.skipped.is_empty() {
        html.key_values("Skipped figures", figs.skipped.clone());
    }
    html.write(&out.join("index.html"))?;
    Ok(())
}

/// The data-analysis figures of the paper's section III (Figs. 6-13, 15, 17) into `out`: the
/// figures (`STEM.svg`, `STEM.png`), `analysis.json` and `index.html`.
///
/// Input forms:
/// - one samples file (`.csv` / `.parquet` with the `az_00 ..` window columns,
///   [`is_samples_file`]): the figures that samples can give (Figs. 7-9, 11, 12, and 13 when
///   `fx_n` is present). The features are the file's `z_min, z_lp, z_tp, z_diff` columns
///   (`preprocess --features`) when present, else computed from the 20-point window
///   ([`analysis::window_features`]).
/// - a campaign directory or recording files: every figure. All recordings are pre-processed
///   with `cfg`; the few runs the recording figures use are read again for their per-revolution
///   curves (so memory stays at one recording at a time).
pub fn analyze(
    inputs: &[PathBuf],
    channels: Option<&Path>,
    cfg: &PreprocessConfig,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Analyzed, PipelineError> {
    into_folder(out, |out| analyze_into(inputs, channels, cfg, out, progress))
}

/// What [`analyze`] drew, and the readers' warnings (none for a samples file).
#[derive(Debug)]
pub struct Analyzed {
    /// The figures drawn and skipped.
    pub figures: AnalysisFigures,
    /// The readers' warnings, in input order.
    pub warnings: Vec<String>,
}

fn analyze_into(
    inputs: &[PathBuf],
    channels: Option<&Path>,
    cfg: &PreprocessConfig,
    out: &Path,
    progress: &dyn Reporter,
) -> Result<Analyzed, PipelineError> {
    if let [path] = inputs {
        if is_samples_file(path) {
            let (set, extra) = SampleSet::read_with(path)?;
            if set.rows.is_empty() {
                return Err(PipelineError::NoSamples { path: path.clone() });
            }
            let (features, from_window) = samples_features(&set, &extra);
            let data = AnalysisData {
                samples: set,
                features,
                features_from_window: from_window,
                curves: RecordingCurves::default(),
            };
            let figs = build(&data);
            write_analysis(out, &figs, &format!("the samples file {}", path.display()))?;
            return Ok(Analyzed { figures: figs, warnings: Vec::new() });
        }
    }
    let Loaded { inputs, map, cfg, processed: items } =
        read_and_process(inputs, &Sources::load(channels, None)?, cfg, progress)?;
    let extractions: Vec<(String, crate::revolution::Extraction)> =
        items.iter().map(|p| (p.run.clone(), p.extraction.clone())).collect();
    let (set, features, mut summary) = campaign::combine(items, &cfg);
    if set.rows.is_empty() {
        return Err(PipelineError::NoRevolution { summary });
    }
    let warnings = std::mem::take(&mut summary.warnings);
    let picks = Picks::choose(&set);
    let mut curves = RecordingCurves::default();
    for run in picks.runs() {
        let Some(((_, ex), input)) = extractions.iter().zip(&inputs).find(|((r, _), _)| *r == run) else { continue };
        let rec = recording::read(&input.path, &map)?;
        curves
            .add_run(&picks, &rec, ex, &cfg)
            .map_err(|source| PipelineError::Curves { path: input.path.clone(), source })?;
    }
    let data = AnalysisData { samples: set, features, features_from_window: false, curves };
    let figs = build(&data);
    write_analysis(out, &figs, &format!("{} recordings ({summary})", summary.recordings))?;
    Ok(Analyzed { figures: figs, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_apply_a_bare_key_to_every_regressor_that_has_it_and_a_qualified_one_to_one() {
        let mut s = RegressorSettings::paper();
        assert_eq!(s, RegressorSettings::default());
        s.set("trees", "30").unwrap();
        s.set(" ann.stepmax ", "10").unwrap();
        let mut gbm = Hyperparameters::paper(RegressorKind::Gbm);
        gbm.set("trees", "30").unwrap();
        let mut rf = Hyperparameters::paper(RegressorKind::Rf);
        rf.set("trees", "30").unwrap();
        let mut ann = Hyperparameters::paper(RegressorKind::Ann);
        ann.set("stepmax", "10").unwrap();
        assert_eq!(s.get(RegressorKind::Gbm), gbm);
        assert_eq!(s.get(RegressorKind::Rf), rf);
        assert_eq!(s.get(RegressorKind::Ann), ann);
        assert_eq!(s.get(RegressorKind::Svr), Hyperparameters::paper(RegressorKind::Svr));
        assert_eq!(s.overrides(), ["gbm.trees=30", "rf.trees=30", "ann.stepmax=10"]);
    }

    #[test]
    fn settings_refuse_unknown_keys_regressors_and_values_and_change_nothing() {
        let mut s = RegressorSettings::paper();
        for (k, v, needle) in [
            ("nosuch", "1", "unknown hyperparameter nosuch"),
            ("svr.trees", "5", "unknown hyperparameter trees for svr"),
            ("cnn.trees", "5", "unknown regressor cnn; valid: ann, gbm, rf, svr"),
            ("trees", "0", "invalid trees"),
        ] {
            let e = s.set(k, v).unwrap_err().to_string();
            assert!(e.contains(needle), "{k}={v}: {e}");
            assert_eq!(s, RegressorSettings::paper(), "{k}={v} changed nothing");
        }
    }
}
