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
//! search is exact (see [`tree`]); it is the model of scikit-learn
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

use super::infer_error;
use super::tree::{self, Narrow, Packed, Presorted, Tree, Trees, Wide, Workspace};
use super::{
    check_training, check_value, unknown_key, Fit, FitReport, LearnError, Matrix, ModelFault, ParamDoc, Params,
    Predict, Progress, Stop,
};
use slipsense_core::infer;

/// GBM hyperparameters (unchecked); [`Params::check`] validates them. See the module table.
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

const TREES: ParamDoc =
    ParamDoc { key: "trees", default: "4295", valid: "an integer in 1..=1000000", doc: "number of trees (n.trees)" };
const SPLITS: ParamDoc = ParamDoc {
    key: "splits",
    default: "3",
    valid: "an integer in 1..=49",
    doc: "splits per tree, grown best-first (interaction.depth)",
};
const SHRINKAGE: ParamDoc = ParamDoc {
    key: "shrinkage",
    default: "0.1",
    valid: "a number in (0, 1]",
    doc: "learning rate of every leaf value",
};
const MIN_OBS: ParamDoc = ParamDoc {
    key: "min_obs",
    default: "10",
    valid: "an integer in 1..=1000000",
    doc: "minimum rows in each child of a split (n.minobsinnode)",
};
const BAG_FRACTION: ParamDoc = ParamDoc {
    key: "bag_fraction",
    default: "1",
    valid: "a number in (0, 1]",
    doc: "fraction of rows drawn without replacement for each tree (bag.fraction)",
};

impl Params for GbmParams {
    const NAME: &'static str = "gbm";
    const DOCS: &'static [ParamDoc] = &[TREES, SPLITS, SHRINKAGE, MIN_OBS, BAG_FRACTION];
    type Checked = ValidGbmParams;

    fn check(&self) -> Result<ValidGbmParams, LearnError> {
        TREES.require((1..=1_000_000).contains(&self.trees), self.trees)?;
        SPLITS.require((1..=49).contains(&self.splits), self.splits)?;
        SHRINKAGE.require(self.shrinkage > 0.0 && self.shrinkage <= 1.0, self.shrinkage)?;
        MIN_OBS.require((1..=1_000_000).contains(&self.min_obs), self.min_obs)?;
        BAG_FRACTION.require(self.bag_fraction > 0.0 && self.bag_fraction <= 1.0, self.bag_fraction)?;
        Ok(ValidGbmParams(self.clone()))
    }

    fn assign(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        match key {
            "trees" => self.trees = TREES.parse_count(value)?,
            "splits" => self.splits = SPLITS.parse_count(value)?,
            "shrinkage" => self.shrinkage = SHRINKAGE.parse(value)?,
            "min_obs" => self.min_obs = MIN_OBS.parse_count(value)?,
            "bag_fraction" => self.bag_fraction = BAG_FRACTION.parse(value)?,
            _ => return Err(unknown_key::<Self>(key)),
        }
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

    /// For a loaded model: an error unless it reads `n_inputs` inputs, has at least one tree,
    /// `init` and every tree are sane ([`Tree::validate`], values within `bound`). Places are
    /// `gbm`, `gbm tree T node I`.
    pub fn validate(&self, n_inputs: usize, bound: f64) -> Result<(), ModelFault> {
        if self.n_features != n_inputs {
            return Err(ModelFault::new(
                "gbm",
                format!("{} inputs, the model file's input set has {n_inputs}", self.n_features),
            ));
        }
        if self.trees.is_empty() {
            return Err(ModelFault::new("gbm", "no trees"));
        }
        check_value("gbm", "init", self.init, bound)?;
        for (k, t) in self.trees.iter().enumerate() {
            t.validate(self.n_features, bound).map_err(|f| f.within(&format!("gbm tree {k}")))?;
        }
        Ok(())
    }

    /// Predictions using only the first `n_trees` trees (R `predict.gbm(n.trees = ...)`).
    pub fn predict_trees(&self, x: &Matrix, n_trees: usize) -> Result<Vec<f64>, LearnError> {
        check_inputs(x, self.n_features)?;
        let trees = Trees(&self.trees[..n_trees.min(self.trees.len())]);
        (0..x.n_rows())
            .map(|i| infer::gbm(&trees, self.init, self.n_features, x.row(i)).map_err(infer_error(i)))
            .collect()
    }
}

/// The error for a tree that [`Tree::predict_row`] cannot walk (only a hand-edited model file).
pub(crate) const MALFORMED: LearnError =
    LearnError::Shape { what: "tree node links (malformed model)", expected: 0, got: 0 };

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

/// R gbm's bag (`CGBM::iterate`): row `i` is taken when `u * (n - i) < n_bag - taken`, which
/// takes exactly `n_bag` rows without replacement, each subset equally likely.
fn draw_bag(rng: &mut ChaCha8Rng, n_bag: usize, in_bag: &mut [u32]) {
    let n = in_bag.len();
    let mut taken = 0usize;
    for (i, b) in in_bag.iter_mut().enumerate() {
        let u: f64 = rng.gen();
        let take = u * ((n - i) as f64) < (n_bag - taken) as f64;
        *b = u32::from(take);
        taken += usize::from(take);
    }
}

/// R gbm's boosting loop (module docs) on entries packed as `E`: the initial value, the trees
/// and the final in-sample fit `F`.
fn boost<E: Packed>(
    p: &GbmParams,
    x: &Matrix,
    y: &[f64],
    seed: u64,
    n_bag: usize,
    progress: &dyn Progress,
) -> Result<(f64, Vec<Tree>, Vec<f64>), LearnError> {
    let n = x.n_rows();
    let pre = Presorted::<E>::new(x)?;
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
            draw_bag(&mut rng, n_bag, &mut in_bag);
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
        if trees.len() % 64 == 0 || trees.len() == p.trees {
            progress.update(trees.len() as u64, p.trees as u64);
        }
        // Every tree: 64 trees of a large set can take longer than the 100 ms a cancel may wait.
        if progress.cancelled() {
            return Err(LearnError::Cancelled { steps: trees.len() });
        }
    }
    Ok((init, trees, f))
}

impl Fit for ValidGbmParams {
    type Model = GbmModel;

    /// Fit by R gbm's algorithm (module docs). `seed` only matters when `bag_fraction < 1`.
    /// The report's criterion is the final training mean squared error (gbm's `train.error`).
    fn fit_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<GbmModel, LearnError> {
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
        // Up to 65536 rows the presorted entries take 4 bytes instead of 8: the same fit with half
        // the memory traffic.
        let (init, trees, f) = if n <= Narrow::MAX_ROWS {
            boost::<Narrow>(p, x, y, seed, n_bag, progress)?
        } else {
            boost::<Wide>(p, x, y, seed, n_bag, progress)?
        };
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
    use crate::learn::NoProgress;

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

    fn small(n: usize, p: usize, seed: u64) -> (Matrix, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d: Vec<f64> = (0..n * p).map(|_| rng.gen()).collect();
        let y = (0..n).map(|i| (4.0 * d[i * p]).sin() + d[i * p + 1] * d[i * p + 2]).collect();
        (Matrix::new(d, n, p).unwrap(), y)
    }

    #[test]
    fn ranges_just_inside_and_outside() {
        let ok = |f: fn(&mut GbmParams)| {
            let mut p = GbmParams::default();
            f(&mut p);
            p.check().is_ok()
        };
        assert!(ok(|p| p.trees = 1) && ok(|p| p.trees = 1_000_000));
        assert!(!ok(|p| p.trees = 0) && !ok(|p| p.trees = 1_000_001));
        assert!(ok(|p| p.splits = 1) && ok(|p| p.splits = 49));
        assert!(!ok(|p| p.splits = 0) && !ok(|p| p.splits = 50));
        assert!(ok(|p| p.shrinkage = 1e-12) && ok(|p| p.shrinkage = 1.0));
        assert!(!ok(|p| p.shrinkage = 0.0) && !ok(|p| p.shrinkage = 1.0 + 1e-12) && !ok(|p| p.shrinkage = f64::NAN));
        assert!(ok(|p| p.min_obs = 1) && ok(|p| p.min_obs = 1_000_000));
        assert!(!ok(|p| p.min_obs = 0) && !ok(|p| p.min_obs = 1_000_001));
        assert!(ok(|p| p.bag_fraction = 1e-12) && ok(|p| p.bag_fraction = 1.0));
        assert!(!ok(|p| p.bag_fraction = 0.0) && !ok(|p| p.bag_fraction = 1.0 + 1e-12));
        match (GbmParams { splits: 50, ..GbmParams::default() }).check() {
            Err(LearnError::InvalidParameter { name: "splits", value, .. }) => assert_eq!(value, "50"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn set_parses_keys_and_rejects_bad_ones() {
        let mut p = GbmParams::default();
        p.set("trees", "300").unwrap();
        p.set("splits", "2").unwrap();
        p.set("shrinkage", "0.05").unwrap();
        p.set("min_obs", "5").unwrap();
        p.set("bag_fraction", "0.5").unwrap();
        assert_eq!(p, GbmParams { trees: 300, splits: 2, shrinkage: 0.05, min_obs: 5, bag_fraction: 0.5 });
        match p.set("depth", "3") {
            Err(LearnError::UnknownKey { key, valid, .. }) => {
                assert_eq!(key, "depth");
                assert_eq!(valid, "trees, splits, shrinkage, min_obs, bag_fraction");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(p.set("trees", "many"), Err(LearnError::InvalidParameter { name: "trees", .. })));
        assert!(matches!(p.set("shrinkage", "2"), Err(LearnError::InvalidParameter { name: "shrinkage", .. })));
        assert_eq!(p.trees, 300, "a rejected value leaves the parameters unchanged");
    }

    #[test]
    fn bad_input_is_an_error() {
        let v = GbmParams { trees: 5, ..GbmParams::default() }.check().unwrap();
        let (x, mut y) = small(50, 3, 1);
        assert!(matches!(v.fit(&Matrix::new(vec![], 0, 3).unwrap(), &[], 0), Err(LearnError::Empty)));
        y[7] = f64::NAN;
        assert!(matches!(v.fit(&x, &y, 0), Err(LearnError::NonFinite { what: "target", row: 7, .. })));
        let mut d = x.as_slice().to_vec();
        d[4] = f64::INFINITY;
        let bad = Matrix::new(d, 50, 3).unwrap();
        assert!(matches!(v.fit(&bad, &y, 0), Err(LearnError::NonFinite { what: "input", row: 1, col: 1 })));
        // R gbm.fit: n * bag_fraction must exceed 2 * min_obs + 1 = 21.
        let (x, y) = small(21, 3, 2);
        assert!(matches!(v.fit(&x, &y, 0), Err(LearnError::TooFewRows { .. })));
        let (x, y) = small(22, 3, 2);
        let m = v.fit(&x, &y, 0).unwrap();
        assert!(matches!(m.predict(&Matrix::new(vec![0.0; 4], 1, 4).unwrap()), Err(LearnError::Shape { .. })));
        assert!(matches!(
            m.predict(&Matrix::new(vec![0.0, f64::NAN, 0.0], 1, 3).unwrap()),
            Err(LearnError::NonFinite { .. })
        ));
    }

    /// Threads change nothing: the split search reduces in input order. 1100 x 40 entries is
    /// above the size where a node's inputs are spread over threads.
    #[test]
    fn thread_count_does_not_change_the_fit() {
        let (x, y) = small(1100, 40, 3);
        let v = GbmParams { trees: 20, ..GbmParams::default() }.check().unwrap();
        let fit_in = |t: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(|| v.fit(&x, &y, 0).unwrap())
        };
        assert_eq!(fit_in(1), fit_in(2));
    }

    /// The narrow (4-byte) and wide (8-byte) packings of the presorted entries fit the same
    /// model, with and without bagging.
    #[test]
    fn entry_packing_does_not_change_the_fit() {
        let (x, y) = small(300, 9, 6);
        for bag_fraction in [1.0, 0.6] {
            let p = GbmParams { trees: 40, bag_fraction, ..GbmParams::default() };
            let narrow = boost::<Narrow>(&p, &x, &y, 7, (bag_fraction * 300.0) as usize, &NoProgress).unwrap();
            let wide = boost::<Wide>(&p, &x, &y, 7, (bag_fraction * 300.0) as usize, &NoProgress).unwrap();
            assert_eq!(narrow, wide, "bag_fraction {bag_fraction}");
        }
    }

    #[test]
    fn bagging_is_seeded_and_takes_floor_fraction() {
        let (x, y) = small(200, 5, 4);
        let v = GbmParams { trees: 30, bag_fraction: 0.5, ..GbmParams::default() }.check().unwrap();
        let a = v.fit(&x, &y, 1).unwrap();
        assert_eq!(a, v.fit(&x, &y, 1).unwrap());
        assert_ne!(a, v.fit(&x, &y, 2).unwrap());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut bag = vec![0u32; 200];
        for _ in 0..50 {
            draw_bag(&mut rng, 100, &mut bag);
            assert_eq!(bag.iter().sum::<u32>(), 100, "floor(0.5 * 200) rows, none twice");
        }
        let full = GbmParams { trees: 30, ..GbmParams::default() }.check().unwrap();
        assert_eq!(full.fit(&x, &y, 1).unwrap(), full.fit(&x, &y, 2).unwrap(), "no bagging: seed unused");
        // Still fits: training error well below the target's variance.
        let mean = y.iter().sum::<f64>() / 200.0;
        let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 200.0;
        assert!(a.report().criterion.unwrap() < 0.2 * var);
    }

    #[test]
    fn model_serde_round_trip_predicts_the_same() {
        let (x, y) = small(100, 4, 5);
        let m = GbmParams { trees: 10, ..GbmParams::default() }.check().unwrap().fit(&x, &y, 0).unwrap();
        let back: GbmModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        back.validate(back.n_features(), 1e6).unwrap();
        assert_eq!(back.predict(&x).unwrap(), m.predict(&x).unwrap());
        assert_eq!(m.report().steps, 10);
        assert_eq!(m.report().stop, Stop::Completed);
        assert_eq!(m.predict_trees(&x, 0).unwrap(), vec![m.init(); 100]);
    }
}
