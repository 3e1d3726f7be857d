//! **[beyond]** Unseen conditions (METHOD.md §7; issue 7, `unseen`): runs at 45 and 90 km/h,
//! at 3350 N and on a wet belt (friction 0.6), each with the paper's three slip programmes
//! (the plan `sim/unseen.toml`), simulated and pre-processed in memory on the training
//! campaign's models: its rates, tire, force, sensor chain, rig and faults, from the plan its
//! samples record ([`SampleSet::plan`]: `simulate`'s campaigns, and `reproduce`'s), or every
//! default (the paper plan before the calibration, `paper-ideal`) for samples that record none.
//!
//! The runs are simulated with `derive_seed(seed, "unseen", 0)`, not `seed` itself, so that
//! their noise is independent of the paper campaign's run of the same index.

use rayon::prelude::*;

use super::EvalError;
use crate::campaign;
use crate::config::PreprocessConfig;
use crate::samples::SampleSet;
use crate::seed::derive_seed;
use crate::sim::{self, Plan, RunSpec};

/// The unseen-conditions plan, as shipped.
pub const UNSEEN_PLAN_TOML: &str = include_str!("../sim/unseen.toml");

/// The unseen-conditions plan, every model at its default.
pub fn plan() -> Result<Plan, EvalError> {
    Ok(Plan::from_toml(UNSEEN_PLAN_TOML)?)
}

/// The unseen conditions' runs on the models of `base` (a training campaign's plan, TOML): its
/// rates, tire, force, sensor chain, rig and faults; [`plan`] without one.
pub fn plan_on(base: Option<&str>) -> Result<Plan, EvalError> {
    let unseen = plan()?;
    let Some(text) = base else { return Ok(unseen) };
    let on = Plan { dataset: unseen.dataset, ..Plan::from_toml(text)? };
    on.validate()?;
    Ok(on)
}

/// The held-out group of a run: its condition, e.g. `45 km/h, 4020 N, mu 1` (the programmes of
/// one condition form one group).
pub fn condition_label(spec: &RunSpec) -> String {
    format!("{} km/h, {} N, mu {}", spec.vx_kmh, spec.fz_n, spec.mu)
}

/// The unseen runs' samples and each sample's condition.
#[derive(Debug, Clone)]
pub struct UnseenSet {
    /// The samples, in plan order.
    pub samples: SampleSet,
    /// The condition of each sample ([`condition_label`]).
    pub held_out: Vec<String>,
}

/// Simulate and pre-process every run of `plan` with `cfg` (in parallel; the result does not
/// depend on the thread count).
pub fn simulate(plan: &Plan, seed: u64, cfg: &PreprocessConfig) -> Result<UnseenSet, EvalError> {
    let run_seed = derive_seed(seed, "unseen", 0);
    let specs = plan.runs();
    let parts: Vec<(SampleSet, String)> = specs
        .par_iter()
        .enumerate()
        .map(|(i, spec)| -> Result<(SampleSet, String), EvalError> {
            let run = sim::simulate_run(plan, spec, i, run_seed)?;
            let p = campaign::process(&run.recording, &campaign::meta_for_spec(spec), cfg)
                .map_err(|source| EvalError::Preprocess { run: spec.name.clone(), source })?;
            Ok((
                SampleSet { rows: p.extraction.samples, preprocess: Some(cfg.clone()), plan: None },
                condition_label(spec),
            ))
        })
        .collect::<Result<_, _>>()?;
    let mut out = UnseenSet {
        samples: SampleSet { rows: Vec::new(), preprocess: Some(cfg.clone()), plan: None },
        held_out: Vec::new(),
    };
    for (set, label) in parts {
        out.held_out.extend(std::iter::repeat_n(label, set.rows.len()));
        out.samples.rows.extend(set.rows);
    }
    Ok(out)
}

/// `train`'s rows followed by `test`'s: the sample set of a transfer protocol
/// ([`super::protocol::transfer_jobs`] with `n_train = train.rows.len()`).
pub fn concat(train: &SampleSet, test: &SampleSet) -> SampleSet {
    SampleSet {
        rows: train.rows.iter().chain(&test.rows).cloned().collect(),
        preprocess: train.preprocess.clone(),
        plan: train.plan.clone(),
    }
}

/// The sample set of the unseen protocol: `train`'s rows, then the unseen runs' (simulated with
/// `seed`, pre-processed with `cfg`); with the number of training rows and each test row's
/// condition, as [`super::protocol::transfer_jobs`] takes them.
pub fn transfer_set(
    train: &SampleSet,
    seed: u64,
    cfg: &PreprocessConfig,
) -> Result<(SampleSet, usize, Vec<String>), EvalError> {
    let unseen = simulate(&plan_on(train.plan.as_deref())?, seed, cfg)?;
    Ok((concat(train, &unseen.samples), train.rows.len(), unseen.held_out))
}
