//! Random forest regression after R `randomForest` 4.7 (`regTree.c`), METHOD.md §5.
//!
//! ```text
//! for t in 1..=trees:
//!     draw a bootstrap sample of n rows with replacement
//!     grow a tree on it (nodes split in creation order, as regTree does):
//!         a node is split on the best of mtry inputs drawn without replacement, the cut the
//!         midpoint with the largest squared-error reduction
//!             gain = wL*wR*(ybarL - ybarR)^2/(wL + wR)   (= sum_L^2/nL + sum_R^2/nR - sum^2/n)
//!         a child with <= nodesize rows (bootstrap duplicates counted) is terminal,
//!         a node whose drawn inputs give no split of gain > 0 is terminal,
//!         at most 2*floor(n / max(1, nodesize - 4)) + 1 nodes (randomForest's default maxnodes)
//!     leaf value = mean target of its bootstrap rows
//! prediction = mean over the trees of the leaf values
//! ```
//!
//! A row goes left when `x <= cut` (`predictRegTree`). The `mtry` inputs of a node are drawn as
//! in `findBestSplit` (pick `j` uniform in `0..=last`, swap it to the end, `last -= 1`); an
//! input constant within the node uses up its draw and yields no cut. Exact ties of gain keep
//! the first (R breaks them at random; with continuous inputs they do not occur). Random numbers
//! come from ChaCha8 (`rand_chacha`): tree `t` uses the generator seeded with the fit's `seed`
//! on stream `t`, so a fit is reproducible from its seed and independent of the thread count
//! (trees are grown in parallel with rayon). R's own stream cannot be reproduced, so the
//! forest equals R's in distribution, not tree by tree. Inputs are used raw (no scaling).
//!
//! # Hyperparameters ([`RfParams`])
//! | name (`--set`) | default | unit | valid | R `randomForest` name |
//! |---|---|---|---|---|
//! | `trees` | 50 | trees | 1 ..= 100 000 | `ntree` (the paper's 50) |
//! | `mtry` | `auto` = max(floor(p/3), 1) | inputs per node | `auto` or 1 ..= p | `mtry` |
//! | `nodesize` | 5 | rows | 1 ..= 1 000 000 | `nodesize` |
//!
//! The report's criterion is the out-of-bag mean squared error (randomForest's final `mse`),
//! over the rows that were out of bag at least once.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::gbm::{check_inputs, MALFORMED};
use super::infer_error;
use super::tree::{self, Narrow, Packed, Presorted, Tree, Trees, Wide, Workspace};
use super::{
    check_training, unknown_key, Fit, FitReport, LearnError, Matrix, ModelFault, NoProgress, ParamDoc, Params, Predict,
    Progress, Stop,
};
use slipsense_core::infer;

/// Random forest hyperparameters (unchecked); [`Params::check`] validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RfParams {
    /// Number of trees (`ntree`). Default 50; valid 1 ..= 100 000.
    pub trees: usize,
    /// Inputs drawn per node (`mtry`); `None` is randomForest's regression default
    /// `max(floor(p/3), 1)`. Valid `None` or 1 ..= p (checked at fit, where p is known).
    pub mtry: Option<usize>,
    /// A node with `<= nodesize` rows is terminal (`nodesize`). Default 5; valid 1 ..= 1 000 000.
    pub nodesize: usize,
}

impl Default for RfParams {
    /// The paper's settings (METHOD.md §5), randomForest's regression defaults otherwise.
    fn default() -> RfParams {
        RfParams { trees: 50, mtry: None, nodesize: 5 }
    }
}

const TREES: ParamDoc =
    ParamDoc { key: "trees", default: "50", valid: "an integer in 1..=100000", doc: "number of trees (ntree)" };
const MTRY: ParamDoc = ParamDoc {
    key: "mtry",
    default: "auto",
    valid: "auto or an integer in 1..=number of inputs",
    doc: "inputs drawn per node (mtry); auto is max(floor(p/3), 1) for p inputs",
};
const NODESIZE: ParamDoc = ParamDoc {
    key: "nodesize",
    default: "5",
    valid: "an integer in 1..=1000000",
    doc: "a node with at most nodesize rows is terminal (nodesize)",
};

impl Params for RfParams {
    const NAME: &'static str = "rf";
    const DOCS: &'static [ParamDoc] = &[TREES, MTRY, NODESIZE];
    type Checked = ValidRfParams;

    /// Validate into [`ValidRfParams`] (`mtry <= p` is checked at fit).
    fn check(&self) -> Result<ValidRfParams, LearnError> {
        TREES.require((1..=100_000).contains(&self.trees), self.trees)?;
        MTRY.require(self.mtry != Some(0), 0)?;
        NODESIZE.require((1..=1_000_000).contains(&self.nodesize), self.nodesize)?;
        Ok(ValidRfParams(self.clone()))
    }

    fn assign(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        match key {
            "trees" => self.trees = TREES.parse_count(value)?,
            "mtry" => self.mtry = MTRY.parse_count_or_auto(value)?,
            "nodesize" => self.nodesize = NODESIZE.parse_count(value)?,
            _ => return Err(unknown_key::<Self>(key)),
        }
        Ok(())
    }
}

/// Validated random forest hyperparameters; the only type that can [`Fit`] an [`RfModel`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidRfParams(RfParams);

impl ValidRfParams {
    /// The hyperparameters.
    pub fn params(&self) -> &RfParams {
        &self.0
    }

    /// The `mtry` used for `p` inputs.
    pub fn mtry_for(&self, p: usize) -> usize {
        self.0.mtry.unwrap_or((p / 3).max(1))
    }
}

/// A fitted random forest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RfModel {
    params: RfParams,
    mtry: usize,
    n_features: usize,
    trees: Vec<Tree>,
    report: FitReport,
}

impl RfModel {
    /// The hyperparameters it was fitted with.
    pub fn params(&self) -> &RfParams {
        &self.params
    }

    /// The `mtry` used.
    pub fn mtry(&self) -> usize {
        self.mtry
    }

    /// Number of inputs.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// The trees.
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// Per row: the mean of the trees' predictions (= [`Predict::predict`]) and their standard
    /// deviation (n - 1): the forest's own spread.
    pub fn predict_mean_sd(&self, x: &Matrix) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        check_inputs(x, self.n_features)?;
        let mut mean = Vec::with_capacity(x.n_rows());
        let mut sd = Vec::with_capacity(x.n_rows());
        for i in 0..x.n_rows() {
            let row = x.row(i);
            let v: Vec<f64> =
                self.trees.iter().map(|t| t.predict_row(row).ok_or(MALFORMED)).collect::<Result<_, _>>()?;
            let (m, s) = mean_sd(&v);
            mean.push(m);
            sd.push(s);
        }
        Ok((mean, sd))
    }

    /// Per training row: the mean and standard deviation of the trees for which the row was out
    /// of bag, `None` where fewer than two were. `x` must be the training matrix and `seed` the
    /// fit's seed: the bootstrap draws are regenerated from it exactly as the fit drew them.
    pub fn oob_mean_sd(&self, x: &Matrix, seed: u64) -> Result<Vec<Option<(f64, f64)>>, LearnError> {
        check_inputs(x, self.n_features)?;
        let n = x.n_rows();
        let mut per_row: Vec<Vec<f64>> = vec![Vec::new(); n];
        for (t, tree) in self.trees.iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(t as u64);
            let mut mult = vec![0u32; n];
            for _ in 0..n {
                mult[rng.gen_range(0..n)] += 1;
            }
            for (i, m) in mult.iter().enumerate() {
                if *m == 0 {
                    per_row[i].push(tree.predict_row(x.row(i)).ok_or(MALFORMED)?);
                }
            }
        }
        Ok(per_row.iter().map(|v| (v.len() >= 2).then(|| mean_sd(v))).collect())
    }

    /// For a loaded model: an error unless it reads `n_inputs` inputs, has at least one tree and
    /// every tree is sane ([`Tree::validate`], values within `bound`). `name` starts the places
    /// (`rf tree T node I`; the spread model's forest is `spread forest`).
    pub fn validate(&self, name: &str, n_inputs: usize, bound: f64) -> Result<(), ModelFault> {
        if self.n_features != n_inputs {
            return Err(ModelFault::new(
                name,
                format!("{} inputs, the model file's input set has {n_inputs}", self.n_features),
            ));
        }
        if self.trees.is_empty() {
            return Err(ModelFault::new(name, "no trees"));
        }
        for (k, t) in self.trees.iter().enumerate() {
            t.validate(self.n_features, bound).map_err(|f| f.within(&format!("{name} tree {k}")))?;
        }
        Ok(())
    }
}

/// Mean and sample standard deviation (n - 1; 0 for one value).
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

impl Predict for RfModel {
    /// The mean of the trees' predictions.
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        check_inputs(x, self.n_features)?;
        let trees = Trees(&self.trees);
        (0..x.n_rows()).map(|i| infer::rf(&trees, self.n_features, x.row(i)).map_err(infer_error(i))).collect()
    }

    fn report(&self) -> &FitReport {
        &self.report
    }
}

impl Fit for ValidRfParams {
    type Model = RfModel;

    fn fit_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<RfModel, LearnError> {
        let (mtry, nodesize, max_nodes) = self.shape(x, y)?;
        // Up to 65536 rows the presorted entries take 4 bytes instead of 8 (as gbm's): the same
        // trees with half the memory traffic, and the SIMD partition.
        let shape = (mtry, nodesize, max_nodes);
        let grown = if x.n_rows() <= Narrow::MAX_ROWS {
            exact_forest::<Narrow>(x, y, self.0.trees, shape, seed, progress)?
        } else {
            exact_forest::<Wide>(x, y, self.0.trees, shape, seed, progress)?
        };
        self.assemble(x, y, mtry, grown, true)
    }
}

impl ValidRfParams {
    /// **[beyond]** A forest of histogram trees ([`tree::binned`]) with these settings and the
    /// bootstrap draws [`Fit::fit`] makes from `seed` (so [`RfModel::oob_mean_sd`] applies):
    /// for the spread's forests, which need a forest's mean and spread, not randomForest's
    /// trees, at a fraction of the cost.
    ///
    /// With `criterion` the report has the out-of-bag MSE, as [`Fit::fit`]'s (the companion
    /// forest's, kept in the model file); without, none (a calibration forest's is never read,
    /// and it costs a prediction per tree and out-of-bag row).
    pub(crate) fn fit_binned(&self, x: &Matrix, y: &[f64], seed: u64, criterion: bool) -> Result<RfModel, LearnError> {
        let (mtry, nodesize, max_nodes) = self.shape(x, y)?;
        let bins = tree::binned::Bins::new(x);
        let grow = |w: &mut tree::binned::BinWork, mult: &[u32], rng: &mut ChaCha8Rng| {
            tree::binned::grow_binned(&bins, w, y, mult, mtry, nodesize, max_nodes, rng)
        };
        let grown = grow_forest(x.n_rows(), self.0.trees, seed, &NoProgress, tree::binned::BinWork::new, grow)?;
        self.assemble(x, y, mtry, grown, criterion)
    }

    /// The training rows checked; `mtry`, `nodesize` and randomForest's default `maxnodes`.
    fn shape(&self, x: &Matrix, y: &[f64]) -> Result<(usize, usize, usize), LearnError> {
        check_training(x, y)?;
        let mtry = self.mtry_for(x.n_cols());
        if mtry > x.n_cols() {
            return Err(MTRY.invalid(mtry));
        }
        let nodesize = self.0.nodesize;
        // randomForest.default: maxnodes = 2 * trunc(sampsize / max(1, nodesize - 4)) + 1.
        let max_nodes = 2 * (x.n_rows() / nodesize.saturating_sub(4).max(1)) + 1;
        Ok((mtry, nodesize, max_nodes))
    }

    /// The model of grown trees, with the out-of-bag MSE (accumulated in tree order) as its
    /// report's criterion when `oob_mse`, else none.
    fn assemble(
        &self,
        x: &Matrix,
        y: &[f64],
        mtry: usize,
        grown: Vec<(Tree, Vec<u32>)>,
        oob_mse: bool,
    ) -> Result<RfModel, LearnError> {
        // Without `oob_mse` no row is visited, so the criterion is None.
        let n = if oob_mse { x.n_rows() } else { 0 };
        let mut oob_sum = vec![0.0; n];
        let mut oob_k = vec![0usize; n];
        for (t, mult) in &grown {
            for i in 0..n {
                if mult[i] == 0 {
                    oob_sum[i] += t.predict_row(x.row(i)).ok_or(MALFORMED)?;
                    oob_k[i] += 1;
                }
            }
        }
        let (mut se, mut m) = (0.0, 0usize);
        for i in 0..n {
            if oob_k[i] > 0 {
                let d = y[i] - oob_sum[i] / oob_k[i] as f64;
                se += d * d;
                m += 1;
            }
        }
        let criterion = (m > 0).then(|| se / m as f64);
        Ok(RfModel {
            params: self.0.clone(),
            mtry,
            n_features: x.n_cols(),
            trees: grown.into_iter().map(|(t, _)| t).collect(),
            report: FitReport { stop: Stop::Completed, steps: self.0.trees, criterion },
        })
    }
}

/// randomForest's trees on the presorted inputs ([`tree::grow_fifo`]); `shape` is `mtry`,
/// `nodesize` and `maxnodes`.
fn exact_forest<E: Packed>(
    x: &Matrix,
    y: &[f64],
    trees: usize,
    (mtry, nodesize, max_nodes): (usize, usize, usize),
    seed: u64,
    progress: &dyn Progress,
) -> Result<Vec<(Tree, Vec<u32>)>, LearnError> {
    let pre: Presorted<E> = Presorted::new(x)?;
    let grow = |ws: &mut Workspace<E>, mult: &[u32], rng: &mut ChaCha8Rng| {
        ws.set_weighted(y, mult);
        tree::grow_fifo(&pre, ws, mtry, nodesize, max_nodes, rng)
    };
    grow_forest(x.n_rows(), trees, seed, progress, || Workspace::new(&pre), grow)
}

/// `trees` trees with each tree's bootstrap multiplicities over `n` rows, tree `t` drawn from
/// stream `t` of `seed` (so the thread count never changes a tree); `grow` grows one from the
/// multiplicities and the tree's generator, in a per-thread workspace made by `init`.
fn grow_forest<W, I, G>(
    n: usize,
    trees: usize,
    seed: u64,
    progress: &dyn Progress,
    init: I,
    grow: G,
) -> Result<Vec<(Tree, Vec<u32>)>, LearnError>
where
    I: Fn() -> W + Sync + Send,
    G: Fn(&mut W, &[u32], &mut ChaCha8Rng) -> Tree + Sync + Send,
{
    let grown_count = std::sync::atomic::AtomicU64::new(0);
    (0..trees)
        .into_par_iter()
        .map_init(init, |ws, t| {
            // Before each tree: a cancelled fit stops within one tree's work per thread.
            if progress.cancelled() {
                let steps = grown_count.load(std::sync::atomic::Ordering::Relaxed) as usize;
                return Err(LearnError::Cancelled { steps });
            }
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(t as u64);
            let mut mult = vec![0u32; n];
            for _ in 0..n {
                mult[rng.gen_range(0..n)] += 1;
            }
            let tree = grow(ws, &mult, &mut rng);
            let done = grown_count.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress.update(done, trees as u64);
            Ok((tree, mult))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::tree::testdata;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn nrms(pred: &[f64], y: &[f64]) -> f64 {
        let rmse = (pred.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt();
        let (lo, hi) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
        100.0 * rmse / (hi - lo)
    }

    /// R randomForest 4.7-1.1, randomForest(x, y, ntree = 50), seeds 1..5: test NRMS
    /// 9.815, 9.973, 9.904, 10.364, 9.876 % (r_anchor.json), mean 9.9864 %.
    #[test]
    fn test_nrms_matches_r_randomforest() {
        let (x, y) = testdata::load("regression_train.csv");
        let (xt, yt) = testdata::load("regression_test.csv");
        let v = RfParams::default().check().unwrap();
        let runs: Vec<f64> = (1..=10u64).map(|s| nrms(&v.fit(&x, &y, s).unwrap().predict(&xt).unwrap(), &yt)).collect();
        let mean = runs.iter().sum::<f64>() / runs.len() as f64;
        let r_mean = (9.815 + 9.973 + 9.904 + 10.364 + 9.876) / 5.0;
        eprintln!("rf test NRMS over seeds 1..10: {runs:.3?}, mean {mean:.4} % (R {r_mean:.4} %)");
        assert!(((mean - r_mean) / r_mean).abs() < 0.025, "mean {mean} vs R {r_mean}");
    }

    fn small(n: usize, p: usize, seed: u64) -> (Matrix, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d: Vec<f64> = (0..n * p).map(|_| rng.gen()).collect();
        let y = (0..n).map(|i| (4.0 * d[i * p]).sin() + d[i * p + 1] * d[i * p + 2]).collect();
        (Matrix::new(d, n, p).unwrap(), y)
    }

    #[test]
    fn ranges_just_inside_and_outside() {
        let ok = |p: RfParams| p.check().is_ok();
        let d = RfParams::default();
        assert!(ok(RfParams { trees: 1, ..d.clone() }) && ok(RfParams { trees: 100_000, ..d.clone() }));
        assert!(!ok(RfParams { trees: 0, ..d.clone() }) && !ok(RfParams { trees: 100_001, ..d.clone() }));
        assert!(ok(RfParams { nodesize: 1, ..d.clone() }) && ok(RfParams { nodesize: 1_000_000, ..d.clone() }));
        assert!(!ok(RfParams { nodesize: 0, ..d.clone() }) && !ok(RfParams { nodesize: 1_000_001, ..d.clone() }));
        assert!(ok(RfParams { mtry: Some(1), ..d.clone() }) && !ok(RfParams { mtry: Some(0), ..d.clone() }));
        // mtry <= p is checked at fit.
        let (x, y) = small(40, 3, 1);
        assert!(RfParams { mtry: Some(3), trees: 2, ..d.clone() }.check().unwrap().fit(&x, &y, 0).is_ok());
        assert!(matches!(
            RfParams { mtry: Some(4), trees: 2, ..d }.check().unwrap().fit(&x, &y, 0),
            Err(LearnError::InvalidParameter { name: "mtry", .. })
        ));
        assert_eq!(RfParams::default().check().unwrap().mtry_for(20), 6);
        assert_eq!(RfParams::default().check().unwrap().mtry_for(2), 1);
    }

    #[test]
    fn set_parses_keys_and_rejects_bad_ones() {
        let mut p = RfParams::default();
        p.set("trees", "10").unwrap();
        p.set("mtry", "4").unwrap();
        p.set("nodesize", "3").unwrap();
        assert_eq!(p, RfParams { trees: 10, mtry: Some(4), nodesize: 3 });
        p.set("mtry", "auto").unwrap();
        assert_eq!(p.mtry, None);
        assert!(matches!(p.set("ntree", "3"), Err(LearnError::UnknownKey { .. })));
        assert!(matches!(p.set("mtry", "0"), Err(LearnError::InvalidParameter { name: "mtry", .. })));
        assert!(matches!(p.set("nodesize", "-1"), Err(LearnError::InvalidParameter { name: "nodesize", .. })));
    }

    #[test]
    fn bad_input_is_an_error() {
        let v = RfParams { trees: 3, ..RfParams::default() }.check().unwrap();
        assert!(matches!(v.fit(&Matrix::new(vec![], 0, 3).unwrap(), &[], 0), Err(LearnError::Empty)));
        let (x, mut y) = small(30, 3, 2);
        y[0] = f64::NAN;
        assert!(matches!(v.fit(&x, &y, 0), Err(LearnError::NonFinite { what: "target", row: 0, .. })));
        assert!(matches!(v.fit(&x, &y[..29], 0), Err(LearnError::Shape { .. })));
    }

    /// regTree: the root is always split; a child with <= nodesize rows is terminal. With
    /// nodesize = n every tree is the root and two leaves.
    #[test]
    fn nodesize_terminal_rule() {
        let (x, y) = small(60, 3, 3);
        let m = RfParams { trees: 5, nodesize: 60, mtry: Some(3) }.check().unwrap().fit(&x, &y, 9).unwrap();
        assert!(m.trees().iter().all(|t| t.nodes.len() == 3));
        // nodesize 1: grown until pure or single (bootstrap) rows; leaves then hold one value.
        let m = RfParams { trees: 2, nodesize: 1, mtry: Some(3) }.check().unwrap().fit(&x, &y, 9).unwrap();
        let train = m.trees()[0].nodes.iter().filter(|n| n.is_leaf()).count();
        assert!(train > 20, "{train} leaves");
    }

    #[test]
    fn seeded_and_independent_of_threads() {
        let (x, y) = small(150, 6, 4);
        let v = RfParams { trees: 8, ..RfParams::default() }.check().unwrap();
        let fit_in = |t: usize, s: u64| {
            rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(|| v.fit(&x, &y, s).unwrap())
        };
        let a = fit_in(1, 7);
        assert_eq!(a, fit_in(2, 7));
        assert_ne!(a, fit_in(2, 8));
        let back: RfModel = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        back.validate("rf", back.n_features(), 1e6).unwrap();
        assert_eq!(back.predict(&x).unwrap(), a.predict(&x).unwrap());
        assert!(a.report().criterion.unwrap() > 0.0);
        assert_eq!(a.mtry(), 2);
    }
}
