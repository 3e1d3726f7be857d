//! Gradient boosting with squared error, after R `gbm` 2.1.8 (`distribution = "gaussian"`),
//! METHOD.md §5.
//!
//! ```text
//! F_0 = mean(y)
//! for t in 1..=trees:
//!     z_i = y_i - F_{t-1}(x_i)                         (gaussian working response)
//!     grow a tree on z with `splits` best-first splits  (gbm's interaction.depth), each child
//!         keeping >= min_obs rows, split gain wL*wR*(zbarL - zbarR)^2/(wL + wR)
//!     leaf value v = shrinkage * mean(z over the leaf's rows)
//!     F_t = F_{t-1} + v(leaf of x)
//! prediction = F_trees(x) = F_0 + sum_t v_t(x)
//! ```
//!
//! Cuts are midpoints between consecutive distinct values among a node's rows; a row goes left
//! when `x < cut`; ties keep the first (lowest input, lowest cut, lowest gbm node slot). The
//! search is exact (see [`tree`](super::tree)); it equals scikit-learn
//! `GradientBoostingRegressor(max_leaf_nodes = splits + 1, max_depth = None,
//! min_samples_leaf = min_obs, subsample = 1)`.
//!
//! **Bagging** (`bag_fraction < 1`): before each tree, R gbm's `CGBM::iterate` draws exactly
//! `floor(bag_fraction * n)` rows without replacement by selection sampling (row `i` is taken
//! when `u * (n - i) < still_needed`, `u` uniform in `[0, 1)`); we draw `u` from a ChaCha8
//! generator seeded with the fit's `seed` (R's stream cannot be reproduced). The tree is grown
//! on the drawn rows; every training row's `F` is then updated through the tree. Without bagging
//! the fit ignores `seed`. As R's `gbm.fit` does, a fit needs `n * bag_fraction > 2 * min_obs + 1`.
//!
//! # Hyperparameters ([`GbmParams`])
//! | name (`--set`) | default | unit | valid | R `gbm` name |
//! |---|---|---|---|---|
//! | `trees` | 4295 | trees | 1 ..= 1 000 000 | `n.trees` |
//! | `splits` | 3 | splits per tree | 1 ..= 49 | `interaction.depth` |
//! | `shrinkage` | 0.1 | - | (0, 1] | `shrinkage` |
//! | `min_obs` | 10 | rows per child | 1 ..= 1 000 000 | `n.minobsinnode` |
//! | `bag_fraction` | 1.0 | fraction of rows | (0, 1] | `bag.fraction` |
//!
//! The defaults are the paper's settings (METHOD.md §5).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::tree::{self, Presorted, Tree, Workspace};
use super::{check_training, Fit, FitReport, LearnError, Matrix, Predict, Stop};

const KEYS: &str = "trees, splits, shrinkage, min_obs, bag_fraction";

/// GBM hyperparameters (unchecked); [`GbmParams::check`] validates them. See the module table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GbmParams {
    /// Number of trees (`n.trees`). Default 4295; valid 1 ..= 1 000 000.
    pub trees: usize,
    /// Splits per tree, grown best-first (`interaction.depth`; `splits + 1` leaves). Default 3;
    /// valid 1 ..= 49 (R gbm's limit).
    pub splits: usize,
    /// Learning rate applied to every leaf value. Default 0.1; valid (0, 1].
    pub shrinkage: f64,
    /// Minimum rows in each child of a split (`n.minobsinnode`). Default 10; valid 1 ..= 1 000 000.
    pub min_obs: usize,
    /// Fraction of rows drawn (without replacement) for each tree. Default 1 (no bagging);
    /// valid (0, 1].
    pub bag_fraction: f64,
}

impl Default for GbmParams {
    /// The paper's settings (METHOD.md §5).
    fn default() -> GbmParams {
        GbmParams { trees: 4295, splits: 3, shrinkage: 0.1, min_obs: 10, bag_fraction: 1.0 }
    }
}

fn bad(name: &'static str, value: impl ToString, valid: &'static str) -> LearnError {
    LearnError::InvalidParameter { name, value: value.to_string(), valid }
}

fn parse_usize(name: &'static str, value: &str, valid: &'static str) -> Result<usize, LearnError> {
    value.trim().parse::<usize>().map_err(|_| bad(name, value, valid))
}

fn parse_f64(name: &'static str, value: &str, valid: &'static str) -> Result<f64, LearnError> {
    value.trim().parse::<f64>().map_err(|_| bad(name, value, valid))
}

const TREES_VALID: &str = "an integer in 1..=1000000";
const SPLITS_VALID: &str = "an integer in 1..=49";
const SHRINK_VALID: &str = "a number in (0, 1]";
const MINOBS_VALID: &str = "an integer in 1..=1000000";
const BAG_VALID: &str = "a number in (0, 1]";

impl GbmParams {
    /// Validate into [`ValidGbmParams`]; an [`LearnError::InvalidParameter`] names the first
    /// value outside its range.
    pub fn check(&self) -> Result<ValidGbmParams, LearnError> {
        if !(1..=1_000_000).contains(&self.trees) {
            return Err(bad("trees", self.trees, TREES_VALID));
        }
        if !(1..=49).contains(&self.splits) {
            return Err(bad("splits", self.splits, SPLITS_VALID));
        }
        if !(self.shrinkage > 0.0 && self.shrinkage <= 1.0) {
            return Err(bad("shrinkage", self.shrinkage, SHRINK_VALID));
        }
        if !(1..=1_000_000).contains(&self.min_obs) {
            return Err(bad("min_obs", self.min_obs, MINOBS_VALID));
        }
        if !(self.bag_fraction > 0.0 && self.bag_fraction <= 1.0) {
            return Err(bad("bag_fraction", self.bag_fraction, BAG_VALID));
        }
        Ok(ValidGbmParams(self.clone()))
    }

    /// Set one hyperparameter from `train --set key=value`. Keys: `trees`, `splits`,
    /// `shrinkage`, `min_obs`, `bag_fraction`. The value is range-checked here too.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        let mut next = self.clone();
        match key {
            "trees" => next.trees = parse_usize("trees", value, TREES_VALID)?,
            "splits" => next.splits = parse_usize("splits", value, SPLITS_VALID)?,
            "shrinkage" => next.shrinkage = parse_f64("shrinkage", value, SHRINK_VALID)?,
            "min_obs" => next.min_obs = parse_usize("min_obs", value, MINOBS_VALID)?,
            "bag_fraction" => next.bag_fraction = parse_f64("bag_fraction", value, BAG_VALID)?,
            _ => return Err(LearnError::UnknownKey { regressor: "gbm", key: key.to_string(), valid: KEYS.to_string() }),
        }
        next.check()?;
        *self = next;
        Ok(())
    }
}

/// Validated GBM hyperparameters; the only type that can [`Fit`] a [`GbmModel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidGbmParams(GbmParams);

impl ValidGbmParams {
    /// The hyperparameters.
    pub fn params(&self) -> &GbmParams {
        &self.0
    }
}

/// A fitted GBM: the initial value and the trees (leaf values already times the shrinkage).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GbmModel {
    params: GbmParams,
    n_features: usize,
    init: f64,
    trees: Vec<Tree>,
    report: FitReport,
}

impl GbmModel {
    /// The hyperparameters it was fitted with.
    pub fn params(&self) -> &GbmParams {
        &self.params
    }

    /// Number of inputs.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// `F_0`, the mean of the training targets.
    pub fn init(&self) -> f64 {
        self.init
    }

    /// The trees, in boosting order.
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// An error unless every tree is well formed for this model's inputs (for loaded models).
    pub fn validate(&self) -> Result<(), LearnError> {
        self.trees.iter().try_for_each(|t| t.validate(self.n_features))
    }

    /// Predictions using only the first `n_trees` trees (R `predict.gbm(n.trees = ...)`).
    pub fn predict_trees(&self, x: &Matrix, n_trees: usize) -> Result<Vec<f64>, LearnError> {
        check_inputs(x, self.n_features)?;
        let trees = &self.trees[..n_trees.min(self.trees.len())];
        (0..x.n_rows())
            .map(|i| {
                let row = x.row(i);
                let mut f = self.init;
                for t in trees {
                    f += t.predict_row(row).ok_or(MALFORMED)?;
                }
                Ok(f)
            })
            .collect()
    }
}

/// The error for a tree that [`Tree::predict_row`] cannot walk (only a hand-edited model file).
pub(crate) const MALFORMED: LearnError = LearnError::Shape { what: "tree node links (malformed model)", expected: 0, got: 0 };

/// Column count and finiteness of inputs to predict.
pub(crate) fn check_inputs(x: &Matrix, n_features: usize) -> Result<(), LearnError> {
    if x.n_cols() != n_features {
        return Err(LearnError::Shape { what: "input columns", expected: n_features, got: x.n_cols() });
    }
    match x.as_slice().iter().position(|v| !v.is_finite()) {
        Some(k) => Err(LearnError::NonFinite { what: "input", row: k / n_features, col: k % n_features }),
        None => Ok(()),
    }
}

impl Predict for GbmModel {
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        self.predict_trees(x, self.trees.len())
    }

    fn report(&self) -> &FitReport {
        &self.report
    }
}

impl Fit for ValidGbmParams {
    type Model = GbmModel;

    /// Fit by R gbm's algorithm (module docs). `seed` only matters when `bag_fraction < 1`.
    /// The report's criterion is the final training mean squared error (gbm's `train.error`).
    fn fit(&self, x: &Matrix, y: &[f64], seed: u64) -> Result<GbmModel, LearnError> {
        check_training(x, y)?;
        let p = &self.0;
        let n = x.n_rows();
        let n_bag = (p.bag_fraction * n as f64).floor() as usize;
        if (n as f64) * p.bag_fraction <= (2 * p.min_obs + 1) as f64 {
            return Err(LearnError::TooFewRows {
                what: format!(
                    "gbm needs rows * bag_fraction > 2 * min_obs + 1, got {n} * {} <= {}",
                    p.bag_fraction,
                    2 * p.min_obs + 1
                ),
            });
        }
        let pre = Presorted::new(x)?;
        let mut ws = Workspace::new(&pre);
        // gbm CGaussian::InitF: the mean, summed in row order.
        let init = y.iter().sum::<f64>() / n as f64;
        let mut f = vec![init; n];
        let mut z = vec![0.0; n];
        let mut in_bag = vec![0u32; n];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let bagging = n_bag < n;
        let mut trees = Vec::with_capacity(p.trees);
        for _ in 0..p.trees {
            for i in 0..n {
                z[i] = y[i] - f[i];
            }
            if bagging {
                let mut taken = 0usize;
                for (i, b) in in_bag.iter_mut().enumerate() {
                    let u: f64 = rng.gen();
                    let take = u * ((n - i) as f64) < (n_bag - taken) as f64;
                    *b = u32::from(take);
                    taken += usize::from(take);
                }
                ws.set_weighted(&z, &in_bag);
            } else {
                ws.set_full(&z);
            }
            let (t, leaves) = tree::grow_best_first(&pre, &mut ws, p.splits, p.min_obs, p.shrinkage);
            for leaf in &leaves {
                let v = t.nodes[leaf.node].value;
                for r in tree::leaf_rows(&pre, &ws, leaf) {
                    f[r] += v;
                }
            }
            if bagging {
                for (i, fi) in f.iter_mut().enumerate() {
                    if in_bag[i] == 0 {
                        *fi += t.predict_row(x.row(i)).ok_or(MALFORMED)?;
                    }
                }
            }
            trees.push(t);
        }
        let mse = y.iter().zip(&f).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n as f64;
        Ok(GbmModel {
            params: p.clone(),
            n_features: x.n_cols(),
            init,
            trees,
            report: FitReport { stop: Stop::Completed, steps: p.trees, criterion: Some(mse) },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::tree::testdata;

    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    }

    /// R gbm 2.1.8.1 (gaussian, n.trees = 300, interaction.depth = 3, shrinkage = 0.1,
    /// n.minobsinnode = 10, bag.fraction = 1): model_references.json `gbm`, which r_anchor.json
    /// says equals R's predictions to 6e-16.
    #[test]
    fn matches_r_gbm_300_trees() {
        let (x, y) = testdata::load("regression_train.csv");
        let (xt, _) = testdata::load("regression_test.csv");
        let r = testdata::references();
        let params = GbmParams { trees: 300, ..GbmParams::default() };
        let model = params.check().unwrap().fit(&x, &y, 0).unwrap();
        let train = model.predict(&x).unwrap();
        let test = model.predict(&xt).unwrap();
        let dtrain = max_abs_diff(&train, &testdata::floats(&r["gbm"]["train_pred"]));
        let dtest = max_abs_diff(&test, &testdata::floats(&r["gbm"]["test_pred"]));
        eprintln!("gbm 300 trees: max |diff| train {dtrain:e}, test {dtest:e}");
        assert!(dtrain < 1e-9, "train {dtrain}");
        assert!(dtest < 1e-9, "test {dtest}");
        assert!(model.trees().iter().all(|t| t.n_leaves() == 4));
    }
}
