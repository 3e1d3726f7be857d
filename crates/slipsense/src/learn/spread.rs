//! **[beyond]** The spread of an estimate and the training domain (METHOD.md §7; issue 7,
//! "Uncertainty").
//!
//! # Spread
//! Every regressor's estimate carries a spread from a random forest on the same inputs: the
//! model's own forest for RF, otherwise a companion forest fitted on the same training rows
//! (raw inputs, as RF reads them). The companion forest and the calibration's refitted forests
//! are histogram forests ([`crate::learn::tree::binned`]: randomForest's growth on inputs cut
//! into at most 64 bins), about a fifth of an exact forest's cost (issue 18); the estimator's
//! own forest, for RF, is randomForest's. For one row, with the forest's trees `t_1 .. t_T`, their
//! mean `m` and standard deviation `s`, the regressor's estimate `yhat`, and the row's distances
//! `d_speed`, `d_load` from the training domain ([`Domain::distance`]):
//! ```text
//! spread = sqrt((scale * s)^2 + (max(scale, 1/2) * (yhat - m))^2) + run
//!          + g_speed(d_speed) + g_load(d_load) + g_friction(d_friction)
//! ```
//! The trees' spread is where the training rows leave the estimate undetermined; the
//! disagreement `yhat - m` of two regressor families is what grows when a row lies outside the
//! training rows and each family extrapolates its own way. All of it is calibrated on the
//! training rows themselves, never on the rows being estimated:
//! - `scale`, out of bag: the [`SpreadParams::quantile`] quantile of `|y - m_oob| / s_oob` over
//!   the rows with at least two out-of-bag trees, halved, so that `|error| <= 2 spread` holds on
//!   that fraction of out-of-bag rows: fresh revolutions of the training runs.
//! - `run`, out of run, where the rows come from two runs or more: the runs are dealt to at most
//!   [`RUN_FOLDS`] folds, a forest of [`SpreadParams::fold_trees`] trees is fitted on the other
//!   folds' rows for each, and each row of the left-out fold (residual `r = |y - m_f|`, tree
//!   spread `s_f`) needs `max(0, r / 2 - scale * s_f)` more to be covered; `run` is the
//!   quantile of those needs. Out-of-bag rows have their neighbouring revolutions among the
//!   training rows, a new run has not: on the paper campaign's leave-one-run-out protocol the
//!   out-of-bag scale alone covered 87-90 % of the held-out runs' rows in three cells. The
//!   term is added, not multiplied into `scale`: a new run's error is mostly a shift that every
//!   tree shares, and on one input (`omega`) the trees agree to the fourth digit, so a scale
//!   taken from `r / s_f` made the spread 6-10 times the error there.
//!
//! ## Why the distance terms
//! The training runs share their speeds and loads with each other, so `scale` only measures the
//! error at a seen speed and load. At a speed or load the training rows lack, the error is
//! mostly a bias that every tree shares (on the paper campaign, trained at 30 km/h and tested at
//! 60 km/h, the trees of an az forest agree on the wrong leaf, 29 pp off, and `s` stays small),
//! so no multiple of `s` covers it. The terms `g` add what the error grows by with the distance
//! from the training domain, calibrated on grouped out-of-sample residuals inside the training
//! rows, never on the rows being estimated:
//! - For a condition (belt speed, load) with at least two distinct training values, leave each
//!   value out in turn, fit a forest of [`SpreadParams::fold_trees`] trees on the other rows,
//!   and estimate the left-out rows. A row with residual `r = |y - m_f|` and tree spread `s_f`
//!   needs `max(0, r / 2 - scale * s_f - run)` more spread to be covered; the term's level is
//!   the [`SpreadParams::quantile`] quantile of those needs ([`calibrate_term`]). It applies in full
//!   from [`Domain::TOLERANCE`] on (rising linearly from 0 at a training value), and grows in
//!   proportion to the distance beyond the median distance it was calibrated at
//!   ([`DistanceTerm`]). Not a gain per unit distance from the origin: a model that reads the
//!   speed through the wheel speed or the window level is off by about the speed's relative
//!   change (`Omega = Vx (1 + kappa) / Re`), but a tree cannot leave the training slip range,
//!   so its bias saturates; a slope fitted at the calibration distance (ln 2 for 30 <-> 60 km/h)
//!   would then undercover nearer speeds (45 km/h), where the bias has not saturated yet.
//!   The forest's own error stands for the regressor's: the regressor's departure from the
//!   forest is in `yhat - m` already, weighted at least 1/2, so that `2 spread` covers
//!   `|yhat - m| + |m - y|`, and so `|yhat - y|`, wherever the term covers the forest's `|m - y|`.
//! - For a condition with a single training value, the training rows cannot say how the error
//!   grows with it (the paper campaign's loso folds train at one speed). Then a row farther
//!   than [`Domain::TOLERANCE`] from it gets half the training slip range: `|error| <= 2
//!   spread` then allows any estimate within the range's width of the truth. Wide, not sharp,
//!   and honest: nothing in the training rows bounds the error there.
//!
//! Distances are in log ratio, `|ln(v / v_nearest)|`, symmetric in up and down (30 -> 60 km/h
//! and 60 -> 30 km/h are both ln 2), and in the speed it is what the window level, `Omega^2 r`,
//! reads (its log changes by twice as much).
//!
//! ## Friction
//! Nothing in the window measures the belt's friction: on a wet belt (mu 0.6) a patch sliding at
//! 30 % slip carries about 0.6 Fz, which a model trained dry reads as the 3 % of a dry belt at that
//! force (measured on the calibrated paper campaign: a forest on `az-level/omega2` estimates
//! 2-4 % all through Data Set 3's wet +-30 % triangle, and its trees agree to 0.5 pp). So no term
//! can see it from the inputs; it comes from the rig instead. Where the rig reports each run's
//! friction level (the surface a test plan names; the manifest's `mu`, the samples' `mu` column,
//! [`crate::samples::Sample::mu`]), `g_friction` is a distance term like the speed's and load's:
//! calibrated by leaving each training level out when there are two or more, and with one (a
//! dry campaign) half the training slip range beyond the tolerance, with the row flagged
//! `friction`. Where no friction is reported (road data, a rig that does not report it, a file
//! written before it) the term is none, and a wet belt at a seen speed and load is covered only
//! as well as `scale` and `run` cover it. Measured on the calibrated campaign's unseen protocol
//! (`bench/protocols/RESULTS.md`): its wet rows covered 63-86 % without the report, 7 of 32 cells
//! per chain below 90 % pooled; with it every wet row is covered, at a spread of about 30 pp.
//!
//! Measured on the paper campaign (`bench/protocols/RESULTS.md`, one `reproduce --beyond`, with
//! the histogram forests), pooled over each protocol's held-out rows, 40 cells (input set x
//! regressor) each: a coverage of at least 90 % in all 160 loso, lolo, loro and unseen cells
//! (lowest 100, 94.7, 93.1 and 91.4 %; out of bag alone, with exact forests, loso, lolo and
//! unseen: 10, 37 and 4 cells). Mean spread / RMSE: median 1.55 on loso (up to 7 for the
//! patch-only sets, from the half-range fallback), 1.02 on lolo, 0.61 on loro, 0.68 on unseen
//! (with exact forests 1.53, 0.97, 0.56, 0.66). The wet belt of unseen (mu 0.6) is where it is thinnest: the patch-only input
//! sets cover 75-82 % of its rows, which nothing in the training rows or the window can see.
//!
//! A forest was chosen over an ensemble of refits of the regressor (k times the cost of every
//! fit) and over quantile boosting (a second 4295-tree GBM per quantile): the companion forest
//! costs one 50-tree fit, and the calibration one [`SpreadParams::fold_trees`]-tree fit per
//! distinct training speed and load (5 on the paper campaign) and per fold of runs (5), all
//! histogram forests: on the paper's 2218 x 60 rows 0.3 CPU-s in all, which
//! [`crate::learn::model::Estimator::fit_with_spread`] runs beside the regressor's fit.
//! Spreads are computed only where asked ([`crate::learn::model::Estimator::fit_spread`]), so
//! Table II and 10-fold CV do not pay for them. A model file written before the distance terms
//! reads with none.
//!
//! # Domain
//! [`Domain`] records the nominal speeds and loads of the training rows, their friction levels
//! where the rig reported them, and the range of their wheel speed `omega_rad_s` (from each
//! revolution's period, which both sensor chains give); an estimate farther than
//! [`Domain::TOLERANCE`] from every training speed, load or reported friction, or with a
//! wheel speed outside the range widened by that tolerance, is flagged. The wheel speed is road
//! data's only speed check (no nominal speed there). A model file written before format 3
//! recorded the range of the window level ([`crate::samples::Sample::level_g`], which reads
//! `Omega^2 r_l` on a DC-coupled chain only, and a few g on an AC-coupled one) instead, and keeps
//! its flag by it. Friction is flagged only where the rig reports it: nothing in the window
//! measures it.

use serde::{Deserialize, Serialize};

use super::rf::{RfModel, RfParams};
use super::{LearnError, Matrix, Params};
use crate::samples::Sample;

const QUANTILE_VALID: &str = "a number in [0.5, 0.999]";
const TREES_VALID: &str = "an integer in 2..=10000";
const FOLD_TREES_VALID: &str = "an integer in 1..=10000";

/// Settings of the spread model (unchecked); [`SpreadParams::check`] validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpreadParams {
    /// Trees of the companion forest (ignored for RF, whose own trees serve). Default 50 (the
    /// paper's forest); valid 2 ..= 10 000.
    pub trees: usize,
    /// The out-of-bag coverage `|error| <= 2 spread` the scale is calibrated to. Default 0.95,
    /// above the 0.9 asked of held-out rows, as out-of-bag rows of neighbouring revolutions are
    /// easier than held-out runs; also the coverage of the grouped residuals the distance
    /// terms are calibrated to; valid 0.5 ..= 0.999.
    pub quantile: f64,
    /// Trees of each forest refitted with one training speed or load, or one fold of runs, left
    /// out, to calibrate the distance terms and the out-of-run term. Default 20: only their mean
    /// is needed, and there are several per fit; valid 1 ..= 10 000. (A model file without it
    /// reads with the default.)
    #[serde(default = "default_fold_trees")]
    pub fold_trees: usize,
}

fn default_fold_trees() -> usize {
    20
}

impl Default for SpreadParams {
    fn default() -> SpreadParams {
        SpreadParams { trees: 50, quantile: 0.95, fold_trees: default_fold_trees() }
    }
}

impl SpreadParams {
    /// An error naming the first setting out of range.
    pub fn check(&self) -> Result<(), LearnError> {
        if !(2..=10_000).contains(&self.trees) {
            return Err(LearnError::InvalidParameter {
                name: "spread.trees",
                value: self.trees.to_string(),
                valid: TREES_VALID,
            });
        }
        if !(0.5..=0.999).contains(&self.quantile) {
            return Err(LearnError::InvalidParameter {
                name: "spread.quantile",
                value: self.quantile.to_string(),
                valid: QUANTILE_VALID,
            });
        }
        if !(1..=10_000).contains(&self.fold_trees) {
            return Err(LearnError::InvalidParameter {
                name: "spread.fold_trees",
                value: self.fold_trees.to_string(),
                valid: FOLD_TREES_VALID,
            });
        }
        Ok(())
    }
}

/// The fitted spread model of an estimator.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpreadModel {
    /// The companion forest on raw inputs; `None` when the estimator is itself a forest.
    pub forest: Option<RfModel>,
    /// The calibrated scale (out of bag).
    pub scale: f64,
    /// What every estimate's spread adds for a run the forest has not seen, slip ratio,
    /// calibrated out of run (0 in a file written before it, or from the rows of one run).
    #[serde(default)]
    pub run: f64,
    /// The settings it was fitted with.
    pub params: SpreadParams,
    /// What the spread grows by with the distance from the training speeds (none in a file
    /// written before it).
    #[serde(default)]
    pub speed: DistanceTerm,
    /// What the spread grows by with the distance from the training loads (as `speed`).
    #[serde(default)]
    pub load: DistanceTerm,
    /// What the spread grows by with the distance from the training rows' friction levels, where
    /// the rig reported them (as `speed`; none in a file written before it, or when no training
    /// row knows its friction).
    #[serde(default)]
    pub friction: DistanceTerm,
}

/// The part of the spread that comes with a row's distance `d` from the training values of one
/// condition (slip ratio; `d` a log ratio, [`Domain::distance`]): `level` from
/// `ln(1 + TOLERANCE)` on (rising linearly from 0 at `d = 0`), and in proportion to `d` beyond
/// the distance `at_distance` it was calibrated at.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DistanceTerm {
    /// The term outside the tolerance, up to `at_distance`, slip ratio.
    pub level: f64,
    /// The distance `level` was calibrated at, beyond which the term grows in proportion;
    /// `None`: it does not grow (the half slip range of a condition with one training value).
    pub at_distance: Option<f64>,
}

impl DistanceTerm {
    /// The term at distance `d` (0 for a distance that is not finite: a condition not known).
    pub fn at(&self, d: f64) -> f64 {
        if !d.is_finite() {
            return 0.0;
        }
        let d = d.max(0.0);
        let ramp = (d / (1.0 + Domain::TOLERANCE).ln()).min(1.0);
        let grow = self.at_distance.filter(|&c| c > 0.0).map_or(1.0, |c| (d / c).max(1.0));
        self.level * ramp * grow
    }
}

/// The distance term that covers the `q` quantile of grouped out-of-sample rows: each row (`r`
/// its residual `|y - m_f|`, `s` its trees' spread, `d` its distance from the training values it
/// was estimated from) needs `max(0, r / 2 - scale * s - run)`, so that
/// `2 (scale * s + run + level) >= r`; `level` is their `q` quantile and `at_distance` the median
/// of `d`. Rows whose distance is not finite and positive are left out; `None` when no row
/// remains.
pub fn calibrate_term(r: &[f64], s: &[f64], d: &[f64], scale: f64, run: f64, q: f64) -> Option<DistanceTerm> {
    let (rs, dist): (Vec<(f64, f64)>, Vec<f64>) =
        r.iter().zip(s).zip(d).filter(|&(_, &d)| d.is_finite() && d > 0.0).map(|((&r, &s), &d)| ((r, s), d)).unzip();
    let (r, s): (Vec<f64>, Vec<f64>) = rs.into_iter().unzip();
    let finite = r.iter().zip(&s).any(|(&r, &s)| (0.5 * r - scale * s - run).is_finite());
    if !finite {
        return None;
    }
    Some(DistanceTerm { level: level_needed(&r, &s, scale, run, q), at_distance: Some(quantile(dist, 0.5)) })
}

/// The smallest `s_oob` a calibration ratio is divided by (slip ratio), so that a row on which
/// every out-of-bag tree agrees does not dominate the quantile.
const SD_FLOOR: f64 = 1e-5;

/// The `q` quantile of `v` (type 7, as R's default); NaN for no values.
pub fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    let (a, b) = (v.get(lo).copied().unwrap_or(f64::NAN), v.get(hi).copied().unwrap_or(f64::NAN));
    a + (h - lo as f64) * (b - a)
}

/// One training row's condition: nominal belt speed (km/h), load (N) and the belt's friction
/// level as the rig reports it; NaN where unknown.
pub type Condition = (f64, f64, f64);

/// One row's distances from the training domain in speed, load and friction
/// ([`Domain::distance`]); NaN where unknown, which no term reads.
pub type Distances = (f64, f64, f64);

impl SpreadModel {
    /// Fit the spread model. `x_raw`: the raw (unscaled) training inputs; `y`: their slip;
    /// `conditions`: each row's speed and load (for the distance terms); `runs`: the run each
    /// row comes from (any labels; for the out-of-run term); `own`: the estimator's forest with
    /// the seed it was fitted with, when it is one.
    pub fn fit(
        x_raw: &Matrix,
        y: &[f64],
        conditions: &[Condition],
        runs: &[u32],
        own: Option<(&RfModel, u64)>,
        params: &SpreadParams,
        seed: u64,
    ) -> Result<SpreadModel, LearnError> {
        params.check()?;
        if conditions.len() != y.len() {
            return Err(LearnError::Shape { what: "training conditions", expected: y.len(), got: conditions.len() });
        }
        if runs.len() != y.len() {
            return Err(LearnError::Shape { what: "training runs", expected: y.len(), got: runs.len() });
        }
        let forest = match own {
            Some(_) => None,
            None => Some(
                RfParams { trees: params.trees, ..RfParams::default() }.check()?.fit_binned(x_raw, y, seed, true)?,
            ),
        };
        let oob = match (own, &forest) {
            (Some((rf, rf_seed)), _) => rf.oob_mean_sd(x_raw, rf_seed)?,
            (None, Some(rf)) => rf.oob_mean_sd(x_raw, seed)?,
            (None, None) => Vec::new(),
        };
        let ratios: Vec<f64> =
            oob.iter().zip(y).filter_map(|(o, &yi)| o.map(|(m, s)| (yi - m).abs() / s.max(SD_FLOOR))).collect();
        if ratios.is_empty() {
            return Err(LearnError::TooFewRows { what: "spread calibration: no row was out of bag twice".into() });
        }
        let scale = 0.5 * quantile(ratios, params.quantile);
        let run = match out_of_run(x_raw, y, runs, params, seed ^ 0x0f_2e4)? {
            Some((r, s)) => level_needed(&r, &s, scale, 0.0, params.quantile),
            None => 0.0,
        };
        let speed_of = |c: &Condition| c.0;
        let load_of = |c: &Condition| c.1;
        let friction_of = |c: &Condition| c.2;
        let base = Base { scale, run };
        let speed = distance_term(x_raw, y, conditions, speed_of, base, params, seed ^ 0x5eed)?;
        let load = distance_term(x_raw, y, conditions, load_of, base, params, seed ^ 0x10ad)?;
        let friction = distance_term(x_raw, y, conditions, friction_of, base, params, seed ^ 0xf71c)?;
        Ok(SpreadModel { forest, scale, run, params: params.clone(), speed, load, friction })
    }

    /// The spread of each estimate `y_hat` given the raw inputs and each row's distances (speed,
    /// load, friction) from the training domain ([`Domain::distance`]); `own` is the estimator's
    /// forest when it is one.
    pub fn spread(
        &self,
        x_raw: &Matrix,
        y_hat: &[f64],
        distances: &[Distances],
        own: Option<&RfModel>,
    ) -> Result<Vec<f64>, LearnError> {
        let forest = self.forest.as_ref().or(own).ok_or(LearnError::NoSpread)?;
        let (m, s) = forest.predict_mean_sd(x_raw)?;
        if y_hat.len() != m.len() {
            return Err(LearnError::Shape { what: "estimates for the spread", expected: m.len(), got: y_hat.len() });
        }
        if distances.len() != m.len() {
            return Err(LearnError::Shape {
                what: "distances for the spread",
                expected: m.len(),
                got: distances.len(),
            });
        }
        let w = self.scale.max(0.5);
        Ok(y_hat
            .iter()
            .zip(m.iter().zip(&s))
            .zip(distances)
            .map(|((&e, (&mi, &si)), &(ds, dl, df))| {
                (self.scale * si).hypot(w * (e - mi))
                    + self.run
                    + self.speed.at(ds)
                    + self.load.at(dl)
                    + self.friction.at(df)
            })
            .collect())
    }
}

/// At most this many folds of whole runs calibrate the out-of-run term ([`SpreadModel::run`]):
/// five forests of [`SpreadParams::fold_trees`] trees, as many as the distance terms cost on the
/// paper campaign.
pub const RUN_FOLDS: usize = 5;

/// Residuals `|y - m_f|` and tree spreads `s_f` of rows estimated out of sample.
type Residuals = (Vec<f64>, Vec<f64>);

/// The residual `|y - m_f|` and tree spread `s_f` of every training row, estimated by a forest
/// fitted without the rows of its fold of runs (runs dealt to `min(runs, RUN_FOLDS)` folds in
/// label order); `None` when the rows come from fewer than two runs.
fn out_of_run(
    x_raw: &Matrix,
    y: &[f64],
    runs: &[u32],
    params: &SpreadParams,
    seed: u64,
) -> Result<Option<Residuals>, LearnError> {
    let mut labels = runs.to_vec();
    labels.sort_unstable();
    labels.dedup();
    if labels.len() < 2 {
        return Ok(None);
    }
    let k = labels.len().min(RUN_FOLDS);
    let fold_of = |i: usize| runs.get(i).and_then(|r| labels.binary_search(r).ok()).map(|j| j % k);
    let held = out_of_group(x_raw, y, k, fold_of, params, seed)?;
    Ok(Some(held.iter().map(|h| (h.r, h.s)).unzip()))
}

/// One training row estimated out of its group ([`out_of_group`]).
struct Held {
    row: usize,
    group: usize,
    /// `|y - m_f|`.
    r: f64,
    /// The trees' spread `s_f`.
    s: f64,
}

/// Each training row estimated by a forest of [`SpreadParams::fold_trees`] trees fitted on the
/// rows of the other groups (`group_of` a row's group in `0..groups`), group by group; a group
/// with no row, or whose complement has fewer than two, is left out. The forest of group `g`
/// has seed `seed + g`.
fn out_of_group(
    x_raw: &Matrix,
    y: &[f64],
    groups: usize,
    group_of: impl Fn(usize) -> Option<usize> + Sync,
    params: &SpreadParams,
    seed: u64,
) -> Result<Vec<Held>, LearnError> {
    use rayon::prelude::*;
    let p = RfParams { trees: params.fold_trees, ..RfParams::default() }.check()?;
    // The groups' forests side by side (each its own seed), their rows kept in group order.
    let per_group = (0..groups)
        .into_par_iter()
        .map(|g| {
            let (held, train): (Vec<usize>, Vec<usize>) = (0..y.len()).partition(|&i| group_of(i) == Some(g));
            let y_train: Vec<f64> = train.iter().filter_map(|&i| y.get(i).copied()).collect();
            if held.is_empty() || y_train.len() < 2 {
                return Ok(Vec::new());
            }
            let rf = p.fit_binned(&x_raw.select_rows(&train), &y_train, seed.wrapping_add(g as u64), false)?;
            let (m, sd) = rf.predict_mean_sd(&x_raw.select_rows(&held))?;
            let rows = held.iter().zip(m).zip(sd);
            Ok(rows
                .filter_map(|((&row, mi), si)| y.get(row).map(|&yi| Held { row, group: g, r: (yi - mi).abs(), s: si }))
                .collect())
        })
        .collect::<Result<Vec<Vec<Held>>, LearnError>>()?;
    Ok(per_group.into_iter().flatten().collect())
}

/// The `q` quantile of what each row (residual `r`, tree spread `s`) needs beyond
/// `scale * s + offset` to be covered, `max(0, r / 2 - scale * s - offset)`; 0 for no row.
fn level_needed(r: &[f64], s: &[f64], scale: f64, offset: f64, q: f64) -> f64 {
    let needs: Vec<f64> = r
        .iter()
        .zip(s)
        .map(|(&r, &s)| 0.5 * r - scale * s - offset)
        .filter(|v| v.is_finite())
        .map(|v| v.max(0.0))
        .collect();
    if needs.is_empty() {
        0.0
    } else {
        quantile(needs, q)
    }
}

/// The part of the spread every row has: `scale * s + run` ([`SpreadModel`]).
#[derive(Debug, Clone, Copy)]
struct Base {
    scale: f64,
    run: f64,
}

/// The distance term of one condition (`value` of each row): calibrated by leaving each of its
/// distinct training values out in turn when there are two or more, half the training slip
/// range with one, none when no row knows it.
fn distance_term(
    x_raw: &Matrix,
    y: &[f64],
    conditions: &[Condition],
    value: impl Fn(&Condition) -> f64,
    base: Base,
    params: &SpreadParams,
    seed: u64,
) -> Result<DistanceTerm, LearnError> {
    let values: Vec<f64> = conditions.iter().map(&value).collect();
    let known = distinct(values.iter().copied());
    if known.len() < 2 {
        let (lo, hi) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let half_range = 0.5 * (hi - lo);
        return Ok(if known.is_empty() || !half_range.is_finite() {
            DistanceTerm::default()
        } else {
            DistanceTerm { level: half_range.max(0.0), at_distance: None }
        });
    }
    let group_of = |i: usize| values.get(i).and_then(|&v| nearest(&known, v)).map(|(k, _)| k);
    let held = out_of_group(x_raw, y, known.len(), group_of, params, seed)?;
    // Each row's distance from the training values its forest saw: all but its own group's.
    let rest: Vec<Vec<f64>> = (0..known.len())
        .map(|k| known.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, &v)| v).collect())
        .collect();
    let d: Vec<f64> = held
        .iter()
        .map(|h| {
            let seen = rest.get(h.group).map_or(&[][..], Vec::as_slice);
            values.get(h.row).and_then(|&v| nearest(seen, v)).map_or(f64::NAN, |(_, dist)| dist)
        })
        .collect();
    let (r, s): (Vec<f64>, Vec<f64>) = held.iter().map(|h| (h.r, h.s)).unzip();
    Ok(calibrate_term(&r, &s, &d, base.scale, base.run, params.quantile).unwrap_or_default())
}

/// The index of the value of `known` nearest to `v` in log ratio, and that distance
/// `|ln(v / k)|`; `None` for no known values or a `v` that is not finite and positive.
fn nearest(known: &[f64], v: f64) -> Option<(usize, f64)> {
    if !(v.is_finite() && v > 0.0) {
        return None;
    }
    known
        .iter()
        .enumerate()
        .filter(|(_, k)| k.is_finite() && **k > 0.0)
        .map(|(j, &k)| (j, (v / k).ln().abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The training domain stored in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// The distinct nominal belt speeds of the training rows, km/h, ascending (values within
    /// 1 % merged).
    pub speeds_kmh: Vec<f64>,
    /// The distinct nominal loads, N, as the speeds.
    pub loads_n: Vec<f64>,
    /// The smallest and largest window level of the training rows, g (flagged by in files
    /// before format 3 only).
    pub level_g: (f64, f64),
    /// The smallest and largest wheel speed of the training rows, rad/s (format 3; `None` in an
    /// older file, which flags by the window level).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_rad_s: Option<(f64, f64)>,
    /// The distinct friction levels the rig reported for the training rows, as the speeds
    /// (empty: none reported, or a file written before them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frictions: Vec<f64>,
}

/// The smallest and largest of the finite values.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Whether `v` lies outside `[lo, hi]` widened by the tolerance (not judged: `v` not finite, or
/// an empty range).
fn outside((lo, hi): (f64, f64), v: f64) -> bool {
    let widen = Domain::TOLERANCE * lo.abs().max(hi.abs());
    v.is_finite() && lo <= hi && (v < lo - widen || v > hi + widen)
}

/// Distinct finite values, ascending, merging each value within 1 % of the previous kept one.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        match out.last() {
            Some(&last) if (x - last).abs() <= 0.01 * last.abs().max(f64::MIN_POSITIVE) => {}
            _ => out.push(x),
        }
    }
    out
}

impl Domain {
    /// The relative distance beyond which a speed, load or level is outside the domain: 10 %.
    pub const TOLERANCE: f64 = 0.10;

    /// The domain of `rows`.
    pub fn of<'a>(rows: impl Iterator<Item = &'a Sample> + Clone) -> Domain {
        Domain {
            speeds_kmh: distinct(rows.clone().map(|s| s.vx_kmh)),
            loads_n: distinct(rows.clone().map(|s| s.fz_n)),
            level_g: range(rows.clone().map(Sample::level_g)),
            omega_rad_s: Some(range(rows.clone().map(|s| s.omega_rad_s))),
            frictions: distinct(rows.filter_map(|s| s.mu)),
        }
    }

    /// The distance of `s` from the training speeds, loads and reported friction levels:
    /// `|ln(v / v_nearest)|` for each (0 at a training value; NaN where the sample or the domain
    /// does not know it, which no spread term reads).
    pub fn distance(&self, s: &Sample) -> Distances {
        let d = |known: &[f64], v: f64| nearest(known, v).map_or(f64::NAN, |(_, d)| d);
        (d(&self.speeds_kmh, s.vx_kmh), d(&self.loads_n, s.fz_n), d(&self.frictions, s.mu.unwrap_or(f64::NAN)))
    }

    /// Why `s` lies outside the domain: `speed`, `load`, `friction`, then `wheel speed` (or, for
    /// a domain read from a file before format 3, `window level`): the first that applies, or
    /// `None`. A value that the sample or the domain does not know (NaN, none) is not judged.
    pub fn flag(&self, s: &Sample) -> Option<&'static str> {
        let far = |known: &[f64], v: f64| {
            v.is_finite()
                && !known.is_empty()
                && known.iter().all(|&k| (v - k).abs() > Domain::TOLERANCE * k.abs().max(f64::MIN_POSITIVE))
        };
        if far(&self.speeds_kmh, s.vx_kmh) {
            return Some("speed");
        }
        if far(&self.loads_n, s.fz_n) {
            return Some("load");
        }
        if far(&self.frictions, s.mu.unwrap_or(f64::NAN)) {
            return Some("friction");
        }
        match self.omega_rad_s {
            Some(w) => outside(w, s.omega_rad_s).then_some("wheel speed"),
            None => outside(self.level_g, s.level_g()).then_some("window level"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_matches_r_type_7() {
        // R: quantile(c(1, 2, 3, 4, 10), 0.9) = 7.6
        assert!((quantile(vec![10.0, 2.0, 1.0, 4.0, 3.0], 0.9) - 7.6).abs() < 1e-12);
        assert_eq!(quantile(vec![5.0], 0.9), 5.0);
        assert!(quantile(vec![], 0.5).is_nan());
    }

    #[test]
    fn distinct_merges_within_one_percent() {
        assert_eq!(distinct([60.0, 30.0, 30.2, f64::NAN, 60.0].into_iter()), vec![30.0, 60.0]);
    }

    #[test]
    fn calibrate_term_by_hand() {
        // needs: max(0, r/2 - scale s): 0.05 - 0.01 = 0.04, 0.1 - 0.02 = 0.08, 0.02 - 0.05 -> 0;
        // the row at d = 0 and the one at d = NaN are left out.
        let r = [0.1, 0.2, 0.04, 0.3, 0.3];
        let s = [0.01, 0.02, 0.05, 0.0, 0.0];
        let d = [0.5, 1.0, 0.2, 0.0, f64::NAN];
        let t = calibrate_term(&r, &s, &d, 1.0, 0.0, 1.0).unwrap();
        assert!((t.level - 0.08).abs() < 1e-12, "{t:?}");
        assert_eq!(t.at_distance, Some(0.5));
        let t = calibrate_term(&r, &s, &d, 1.0, 0.0, 0.5).unwrap();
        assert!((t.level - 0.04).abs() < 1e-12, "{t:?}");
        assert_eq!(calibrate_term(&[0.1], &[0.0], &[0.0], 1.0, 0.0, 0.9), None);
    }

    #[test]
    fn distance_term_rises_to_its_level_and_grows_beyond_its_calibration_distance() {
        let t = DistanceTerm { level: 0.1, at_distance: Some(2f64.ln()) };
        let tol = (1.0 + Domain::TOLERANCE).ln();
        assert_eq!(t.at(0.0), 0.0);
        assert!((t.at(0.5 * tol) - 0.05).abs() < 1e-12);
        assert!((t.at(tol) - 0.1).abs() < 1e-12);
        assert!((t.at(0.5) - 0.1).abs() < 1e-12);
        assert!((t.at(2.0 * 2f64.ln()) - 0.2).abs() < 1e-12);
        assert_eq!(t.at(f64::NAN), 0.0);
        // Without a calibration distance it stays at its level.
        let u = DistanceTerm { level: 0.1, at_distance: None };
        assert!((u.at(5.0) - 0.1).abs() < 1e-12);
        assert_eq!(DistanceTerm::default().at(1.0), 0.0);
    }

    #[test]
    fn calibration_measures_the_bias_of_a_left_out_speed_and_knows_a_single_load_says_nothing() {
        // The slip depends on the speed only, which the inputs do not see: y = c ln(v / 30).
        // Leaving 30 km/h out, the forest on the 60 km/h rows predicts c ln 2 for every row
        // (constant targets: every tree agrees, s = 0), so each left-out row is c ln 2 off and
        // needs c ln 2 / 2; so does every 60 km/h row with 30 km/h left in. One load: the load
        // term is half the slip range.
        let c = 0.05;
        let (mut x, mut y, mut cond) = (Vec::new(), Vec::new(), Vec::new());
        let mut state = 7u64;
        for &v in &[30.0f64, 60.0] {
            for _ in 0..60 {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                x.push((state >> 11) as f64 / (1u64 << 53) as f64);
                y.push(c * (v / 30.0).ln());
                cond.push((v, 4020.0, f64::NAN));
            }
        }
        let x = Matrix::new(x, y.len(), 1).unwrap();
        let m = SpreadModel::fit(&x, &y, &cond, &vec![0; y.len()], None, &SpreadParams::default(), 3).unwrap();
        let want = 0.5 * c * 2f64.ln();
        assert!((m.speed.level - want).abs() < 1e-12, "{:?}", m.speed);
        assert_eq!(m.speed.at_distance, Some(2f64.ln()));
        assert!((m.load.level - want).abs() < 1e-12, "{:?}", m.load);
        assert_eq!(m.load.at_distance, None);
        // 45 km/h is ln(60 / 45) from the nearest training speed, beyond the tolerance: the
        // full level on top of the trees' part.
        let (k, ds) = nearest(&[30.0, 60.0], 45.0).unwrap();
        assert!(k == 1 && (ds - (60.0f64 / 45.0).ln()).abs() < 1e-12);
        let sp = m.spread(&x.select_rows(&[0]), &[y[0]], &[(ds, 0.0, f64::NAN)], None).unwrap();
        assert!(sp[0] >= want, "{sp:?}");
    }

    #[test]
    fn a_spread_model_written_before_the_distance_terms_reads_with_none() {
        // The stored fields of the previous format-2 spread model: forest, scale and params
        // (trees, quantile).
        let old = r#"{"forest": null, "scale": 1.5, "params": {"trees": 50, "quantile": 0.95}}"#;
        let m: SpreadModel = serde_json::from_str(old).unwrap();
        assert_eq!(m.speed, DistanceTerm::default());
        assert_eq!(m.load, DistanceTerm::default());
        assert_eq!(m.params, SpreadParams::default());
        let back: SpreadModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!((back.scale, back.speed, back.load), (m.scale, m.speed, m.load));
    }

    #[test]
    fn settings_out_of_range_are_refused() {
        assert!(SpreadParams::default().check().is_ok());
        assert!(SpreadParams { trees: 1, ..SpreadParams::default() }.check().is_err());
        assert!(SpreadParams { quantile: 0.4, ..SpreadParams::default() }.check().is_err());
        assert!(SpreadParams { quantile: 1.0, ..SpreadParams::default() }.check().is_err());
        assert!(SpreadParams { fold_trees: 0, ..SpreadParams::default() }.check().is_err());
    }
}
