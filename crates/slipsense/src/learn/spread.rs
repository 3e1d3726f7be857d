//! **[beyond]** The spread of an estimate and the training domain (METHOD.md §7; issue 7,
//! "Uncertainty").
//!
//! # Spread
//! Every regressor's estimate carries a spread from a random forest on the same inputs: the
//! model's own forest for RF, otherwise a companion forest fitted on the same training rows
//! (raw inputs, as RF reads them). For one row, with the forest's trees `t_1 .. t_T`, their
//! mean `m` and standard deviation `s`, and the regressor's estimate `yhat`:
//! ```text
//! spread = scale * sqrt(s^2 + (yhat - m)^2)
//! ```
//! The trees' spread is where the training rows leave the estimate undetermined; the
//! disagreement `yhat - m` of two regressor families is what grows when a row lies outside the
//! training rows and each family extrapolates its own way. `scale` is calibrated on the
//! training rows themselves, out of bag: the [`SpreadParams::quantile`] quantile of
//! `|y - m_oob| / s_oob` over the rows with at least two out-of-bag trees, halved, so that
//! `|error| <= 2 spread` holds on that fraction of out-of-bag rows. A forest was chosen over an
//! ensemble of refits (k times the cost of every fit) and over quantile boosting (a second
//! 4295-tree GBM per quantile): the companion forest costs one 50-tree fit, a few % of the GBM's
//! or ANN's. Spreads are computed only where asked ([`crate::learn::model::Estimator::fit_spread`]),
//! so Table II and 10-fold CV do not pay for them.
//!
//! # Domain
//! [`Domain`] records the nominal speeds and loads of the training rows and the range of their
//! window level ([`crate::samples::Sample::level_g`], which reads `Omega^2 r_l`); an estimate
//! farther than [`Domain::TOLERANCE`] from every training speed or load, or with a window level
//! outside the range widened by that tolerance, is flagged. Friction is not flagged: nothing in
//! the window measures it.

use serde::{Deserialize, Serialize};

use super::rf::{RfModel, RfParams};
use super::{Fit, LearnError, Matrix, Params};
use crate::samples::Sample;

const QUANTILE_VALID: &str = "a number in [0.5, 0.999]";
const TREES_VALID: &str = "an integer in 2..=10000";

/// Settings of the spread model (unchecked); [`SpreadParams::check`] validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpreadParams {
    /// Trees of the companion forest (ignored for RF, whose own trees serve). Default 50 (the
    /// paper's forest); valid 2 ..= 10 000.
    pub trees: usize,
    /// The out-of-bag coverage `|error| <= 2 spread` the scale is calibrated to. Default 0.95,
    /// above the 0.9 asked of held-out rows, as out-of-bag rows of neighbouring revolutions are
    /// easier than held-out runs; valid 0.5 ..= 0.999.
    pub quantile: f64,
}

impl Default for SpreadParams {
    fn default() -> SpreadParams {
        SpreadParams { trees: 50, quantile: 0.95 }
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
        Ok(())
    }
}

/// The fitted spread model of an estimator.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpreadModel {
    /// The companion forest on raw inputs; `None` when the estimator is itself a forest.
    pub forest: Option<RfModel>,
    /// The calibrated scale.
    pub scale: f64,
    /// The settings it was fitted with.
    pub params: SpreadParams,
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

impl SpreadModel {
    /// Fit the spread model. `x_raw`: the raw (unscaled) training inputs; `y`: their slip;
    /// `own`: the estimator's forest with the seed it was fitted with, when it is one.
    pub fn fit(
        x_raw: &Matrix,
        y: &[f64],
        own: Option<(&RfModel, u64)>,
        params: &SpreadParams,
        seed: u64,
    ) -> Result<SpreadModel, LearnError> {
        params.check()?;
        let (forest, oob) = match own {
            Some((rf, rf_seed)) => (None, rf.oob_mean_sd(x_raw, rf_seed)?),
            None => {
                let p = RfParams { trees: params.trees, ..RfParams::default() }.check()?;
                let rf = p.fit(x_raw, y, seed)?;
                let oob = rf.oob_mean_sd(x_raw, seed)?;
                (Some(rf), oob)
            }
        };
        let ratios: Vec<f64> =
            oob.iter().zip(y).filter_map(|(o, &yi)| o.map(|(m, s)| (yi - m).abs() / s.max(SD_FLOOR))).collect();
        if ratios.is_empty() {
            return Err(LearnError::TooFewRows { what: "spread calibration: no row was out of bag twice".into() });
        }
        let scale = 0.5 * quantile(ratios, params.quantile);
        Ok(SpreadModel { forest, scale, params: params.clone() })
    }

    /// The spread of each estimate `y_hat` given the raw inputs; `own` is the estimator's forest
    /// when it is one.
    pub fn spread(&self, x_raw: &Matrix, y_hat: &[f64], own: Option<&RfModel>) -> Result<Vec<f64>, LearnError> {
        let forest = self.forest.as_ref().or(own).ok_or(LearnError::NoSpread)?;
        let (m, s) = forest.predict_mean_sd(x_raw)?;
        if y_hat.len() != m.len() {
            return Err(LearnError::Shape { what: "estimates for the spread", expected: m.len(), got: y_hat.len() });
        }
        Ok(y_hat.iter().zip(m.iter().zip(&s)).map(|(&e, (&mi, &si))| self.scale * si.hypot(e - mi)).collect())
    }
}

/// The training domain stored in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// The distinct nominal belt speeds of the training rows, km/h, ascending (values within
    /// 1 % merged).
    pub speeds_kmh: Vec<f64>,
    /// The distinct nominal loads, N, as the speeds.
    pub loads_n: Vec<f64>,
    /// The smallest and largest window level of the training rows, g.
    pub level_g: (f64, f64),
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
        let levels = rows.clone().map(Sample::level_g).filter(|v| v.is_finite());
        let level_g = levels.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        Domain {
            speeds_kmh: distinct(rows.clone().map(|s| s.vx_kmh)),
            loads_n: distinct(rows.map(|s| s.fz_n)),
            level_g,
        }
    }

    /// Why `s` lies outside the domain: `speed`, `load` or `window level` (the first that
    /// applies), or `None`. A speed or load that the sample does not know (NaN) is not judged.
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
        let (lo, hi) = self.level_g;
        let level = s.level_g();
        let widen = Domain::TOLERANCE * lo.abs().max(hi.abs());
        if level.is_finite() && lo <= hi && (level < lo - widen || level > hi + widen) {
            return Some("window level");
        }
        None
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
    fn settings_out_of_range_are_refused() {
        assert!(SpreadParams::default().check().is_ok());
        assert!(SpreadParams { trees: 1, ..SpreadParams::default() }.check().is_err());
        assert!(SpreadParams { quantile: 0.4, ..SpreadParams::default() }.check().is_err());
        assert!(SpreadParams { quantile: 1.0, ..SpreadParams::default() }.check().is_err());
    }
}
