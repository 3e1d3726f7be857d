//! eps-support-vector regression with the semantics of R `e1071::svm(type = "eps-regression",
//! kernel = "radial")`, METHOD.md §5; the solver is libsvm 3.24 itself (its `svm.cpp`, vendored with
//! one marked change that keeps every value, through the safe wrapper [`super::libsvm`]), the
//! library e1071 wraps.
//!
//! ## What is computed
//!
//! 1. **Scaling (e1071 `scale = TRUE`).** Every input column and the target are z-scored on the
//!    training rows: `z = (v - mean) / sd` with the sample standard deviation
//!    `sd = sqrt(sum (v - mean)^2 / (n - 1))`, as R's `scale()` does.
//! 2. **libsvm eps-SVR** on the scaled rows `z_i`, targets `t_i`: minimise
//!    `1/2 sum_ij (a_i - a*_i)(a_j - a*_j) K(z_i, z_j) + eps sum_i (a_i + a*_i) - sum_i t_i (a_i - a*_i)`
//!    subject to `0 <= a_i, a*_i <= C` and `sum_i (a_i - a*_i) = 0`, with the RBF kernel
//!    `K(u, v) = exp(-gamma |u - v|^2)`; SMO stops when the maximal KKT violation of the working
//!    pair falls below `tolerance` (libsvm's `eps`).
//! 3. **Prediction** for a row `x` scaled with the training means and sds to `z`:
//!    `f(z) = sum_{i in SV} (a_i - a*_i) K(z_i, z) - rho`, mapped back to `y = y_sd * f + y_mean`.
//!
//! The fitted [`SvrModel`] holds exactly these pieces (support vectors in z-scored space, their
//! coefficients `a_i - a*_i`, `rho`, the scaling), copied out of libsvm's model, and predicts with
//! its own RBF kernel in libsvm's order of operations, so it serialises with serde and needs no
//! libsvm memory after fitting.
//!
//! ## libsvm settings
//!
//! e1071's defaults: `svm_type = EPSILON_SVR`, `kernel_type = RBF`, shrinking on, a 40 MB kernel
//! cache, and `gamma`, `C = cost`, `p = epsilon`, `eps = tolerance` from [`SvrParams`]. The report's
//! `steps` is libsvm's `#iter` (captured from its print function, never printed); the stop is
//! [`Stop::MaxSteps`] when it reaches libsvm's cap `max(1e7, 100 * 2n)` for `n` rows
//! ([`super::libsvm::max_iter`]), else [`Stop::Converged`].
//!
//! ## Deviation from e1071 for constant columns
//!
//! e1071 1.7-13 (`svm.default`) turns scaling off for **all** columns and for the target as soon
//! as one input column has zero variance ("Variable(s) ... constant. Cannot scale data."), which
//! changes the model discontinuously. Here a zero-sd column is instead left unscaled (centre 0,
//! scale 1) and every other column and the target are still z-scored. For the RBF kernel a
//! training-constant column adds nothing to training distances, and for a new row it adds
//! `(x - c)^2` whether or not it is centred, so this only differs from e1071 by keeping the other
//! columns scaled. A constant target is centred but not divided (its sd is 0).
//!
//! ## Hyperparameters ([`SvrParams`], `--set key=value`)
//!
//! | key | default (paper) | unit | valid range |
//! |---|---|---|---|
//! | `gamma` | 0.0312 | 1 / (z-score units)^2 | finite, > 0 |
//! | `cost` | 32 | (C, penalty per unit of z-scored slip error) | finite, > 0 |
//! | `epsilon` | 0.1 | z-scored target units (tube half-width) | finite, >= 0 |
//! | `tolerance` | 0.001 | KKT violation (libsvm `eps`) | finite, > 0 |
//!
//! ## References
//!
//! - D. Meyer et al., `e1071` 1.7-13, `svm.default` and `predict.svm` (R/svm.R).
//! - C.-C. Chang, C.-J. Lin, *LIBSVM: a library for support vector machines*, ACM TIST 2 (2011).
//! - LIBSVM 3.24 `svm.cpp` (`Solver::Solve`, `svm_train`, `svm_predict_values`), vendored from
//!   the `libsvm-sys` 3.24.0 crate's copy into `crates/slipsense/libsvm/`.

use super::libsvm::{self, EpsSvr};
use super::{
    check_training, check_value, check_values, unknown_key, Fit, FitReport, LearnError, Matrix, ModelFault, ParamDoc,
    Params, Predict, Progress, Stop,
};

/// libsvm's kernel cache in MB: e1071's `cachesize` default.
const CACHE_MB: f64 = 40.0;

/// Hyperparameters of the eps-SVR (R `e1071::svm`); `Default` is the paper's setting.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SvrParams {
    /// RBF width `gamma` in `exp(-gamma |u - v|^2)`, on z-scored inputs. Default 0.0312; > 0.
    pub gamma: f64,
    /// Penalty `C` (e1071 `cost`). Default 32; > 0.
    pub cost: f64,
    /// Half-width of the insensitive tube, in z-scored target units (e1071 `epsilon`).
    /// Default 0.1; >= 0.
    pub epsilon: f64,
    /// SMO stopping tolerance on the KKT violation (e1071 `tolerance`, libsvm `eps`).
    /// Default 0.001; > 0.
    pub tolerance: f64,
}

impl Default for SvrParams {
    fn default() -> Self {
        SvrParams { gamma: 0.0312, cost: 32.0, epsilon: 0.1, tolerance: 0.001 }
    }
}

const GAMMA: ParamDoc = ParamDoc {
    key: "gamma",
    default: "0.0312",
    valid: "a finite number > 0",
    doc: "RBF width in exp(-gamma |u - v|^2), 1 / (z-score units)^2",
};
const COST: ParamDoc =
    ParamDoc { key: "cost", default: "32", valid: "a finite number > 0", doc: "penalty C per unit of z-scored error" };
const EPSILON: ParamDoc = ParamDoc {
    key: "epsilon",
    default: "0.1",
    valid: "a finite number >= 0",
    doc: "half-width of the insensitive tube, z-scored target units",
};
const TOLERANCE: ParamDoc = ParamDoc {
    key: "tolerance",
    default: "0.001",
    valid: "a finite number > 0",
    doc: "SMO stopping tolerance on the KKT violation (libsvm eps)",
};

impl Params for SvrParams {
    const NAME: &'static str = "svr";
    const DOCS: &'static [ParamDoc] = &[GAMMA, COST, EPSILON, TOLERANCE];
    type Checked = ValidSvrParams;

    fn check(&self) -> Result<ValidSvrParams, LearnError> {
        GAMMA.require(self.gamma.is_finite() && self.gamma > 0.0, self.gamma)?;
        COST.require(self.cost.is_finite() && self.cost > 0.0, self.cost)?;
        EPSILON.require(self.epsilon.is_finite() && self.epsilon >= 0.0, self.epsilon)?;
        TOLERANCE.require(self.tolerance.is_finite() && self.tolerance > 0.0, self.tolerance)?;
        Ok(ValidSvrParams(self.clone()))
    }

    fn assign(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        match key {
            "gamma" => self.gamma = GAMMA.parse(value)?,
            "cost" => self.cost = COST.parse(value)?,
            "epsilon" => self.epsilon = EPSILON.parse(value)?,
            "tolerance" => self.tolerance = TOLERANCE.parse(value)?,
            _ => return Err(unknown_key::<Self>(key)),
        }
        Ok(())
    }
}

impl SvrParams {
    /// libsvm's settings for these hyperparameters, with e1071's fixed ones (40 MB cache,
    /// shrinking on).
    fn libsvm_settings(&self) -> EpsSvr {
        EpsSvr {
            gamma: self.gamma,
            cost: self.cost,
            epsilon: self.epsilon,
            tolerance: self.tolerance,
            cache_mb: CACHE_MB,
            shrinking: true,
        }
    }
}

/// Validated SVR hyperparameters: the only type that can [`Fit`] an SVR.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ValidSvrParams(SvrParams);

impl ValidSvrParams {
    /// The hyperparameters.
    pub fn params(&self) -> &SvrParams {
        &self.0
    }
}

/// Mean and sample sd (n - 1) of the values yielded; sd 0 for constant values.
fn mean_sd(values: impl Iterator<Item = f64> + Clone, n: usize) -> (f64, f64) {
    let nf = n as f64;
    let mean = values.clone().sum::<f64>() / nf;
    let ss: f64 = values.map(|v| (v - mean) * (v - mean)).sum();
    (mean, (ss / (nf - 1.0)).sqrt())
}

impl Fit for ValidSvrParams {
    type Model = SvrModel;

    /// Fit the eps-SVR; deterministic, `seed` is ignored.
    ///
    /// Errors: empty or non-finite data, fewer than 2 rows (the sample sd needs `n - 1 > 0`),
    /// a target length that differs from the row count.
    /// libsvm's solver reports no progress; `progress` hears only the end (1 of 1).
    /// Errors from libsvm itself (refused settings, no model) are [`LearnError::Solver`].
    fn fit_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        _seed: u64,
        progress: &dyn Progress,
    ) -> Result<SvrModel, LearnError> {
        let model = self.fit_quietly(x, y)?;
        progress.update(1, 1);
        Ok(model)
    }
}

impl ValidSvrParams {
    fn fit_quietly(&self, x: &Matrix, y: &[f64]) -> Result<SvrModel, LearnError> {
        check_training(x, y)?;
        let (n, d) = (x.n_rows(), x.n_cols());
        if n < 2 {
            return Err(LearnError::TooFewRows {
                what: format!("SVR z-scoring needs at least 2 training rows (sd with n - 1), got {n}"),
            });
        }
        let p = &self.0;
        let data = x.as_slice();
        let mut x_center = Vec::with_capacity(d);
        let mut x_scale = Vec::with_capacity(d);
        for j in 0..d {
            let (m, s) = mean_sd(data.iter().skip(j).step_by(d).copied(), n);
            if s > 0.0 && s.is_finite() {
                x_center.push(m);
                x_scale.push(s);
            } else {
                // constant column: left unscaled (see the module doc)
                x_center.push(0.0);
                x_scale.push(1.0);
            }
        }
        let (y_mean, y_sd) = mean_sd(y.iter().copied(), n);
        let y_scale = if y_sd > 0.0 && y_sd.is_finite() { y_sd } else { 1.0 };
        let y_center = if y_mean.is_finite() { y_mean } else { 0.0 };

        let z: Vec<f64> = data
            .chunks_exact(d)
            .flat_map(|row| row.iter().zip(x_center.iter().zip(&x_scale)).map(|(v, (c, s))| (v - c) / s))
            .collect();
        let t: Vec<f64> = y.iter().map(|v| (v - y_center) / y_scale).collect();
        if let Some(k) = z.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "z-scored input", row: k / d, col: k % d });
        }
        if let Some(row) = t.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "z-scored target", row, col: 0 });
        }

        let problem = libsvm::Problem::new(&z, d, &t)?;
        let (svm, steps) = problem.train(&p.libsvm_settings())?;
        let rows = svm.support_rows();
        let coef = svm.coefficients();
        let rho = svm.rho();
        if rows.len() != svm.n_support() || coef.len() != rows.len() || !rho.is_finite() {
            return Err(LearnError::Solver(format!(
                "libsvm returned {} support rows and {} coefficients for {} support vectors (rho {rho})",
                rows.len(),
                coef.len(),
                svm.n_support()
            )));
        }
        if let Some(a) = coef.iter().find(|a| !a.is_finite()) {
            return Err(LearnError::Solver(format!("libsvm returned a non-finite coefficient {a}")));
        }
        let mut support_vectors = Vec::with_capacity(rows.len() * d);
        for &r in &rows {
            // support_rows() only yields training rows, so the range is in bounds
            support_vectors.extend_from_slice(z.get(r * d..(r + 1) * d).unwrap_or_default());
        }
        let stop = if steps >= libsvm::max_iter(n) { Stop::MaxSteps } else { Stop::Converged };
        Ok(SvrModel {
            params: p.clone(),
            x_center,
            x_scale,
            y_center,
            y_scale,
            support_vectors,
            coef,
            rho,
            report: FitReport { stop, steps, criterion: None },
        })
    }
}

/// A fitted eps-SVR: support vectors in z-scored space, coefficients `a_i - a*_i`, `rho` and the
/// training scaling; predicts `y_sd * (sum_i coef_i exp(-gamma |sv_i - z|^2) - rho) + y_mean`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SvrModel {
    params: SvrParams,
    x_center: Vec<f64>,
    x_scale: Vec<f64>,
    y_center: f64,
    y_scale: f64,
    /// Row-major, `coef.len()` rows by `x_center.len()` columns.
    support_vectors: Vec<f64>,
    coef: Vec<f64>,
    rho: f64,
    report: FitReport,
}

impl SvrModel {
    /// The hyperparameters it was fitted with.
    pub fn params(&self) -> &SvrParams {
        &self.params
    }

    /// Number of support vectors (rows with a non-zero coefficient, as libsvm counts them).
    pub fn n_support(&self) -> usize {
        self.coef.len()
    }

    /// The support vectors' coefficients `a_i - a*_i` (in z-scored target units).
    pub fn coefficients(&self) -> &[f64] {
        &self.coef
    }

    /// The offset `rho` of the decision function `f(z) = sum coef_i K(sv_i, z) - rho`.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// Number of input columns.
    pub fn n_cols(&self) -> usize {
        self.x_center.len()
    }

    /// For a loaded model: an error unless it reads `n_inputs` inputs, `gamma > 0` and finite,
    /// every scale positive and finite, the support vectors `coef.len() x n_inputs` values
    /// (checked arithmetic), every coefficient within the cost (libsvm's box `|a_i - a*_i| <=
    /// C`) and `rho`, `y_center`, `y_scale` and the support-vector values finite and within
    /// `bound`. The place is `svr`.
    pub fn validate(&self, n_inputs: usize, bound: f64) -> Result<(), ModelFault> {
        let bad = |problem: String| Err(ModelFault::new("svr", problem));
        let d = self.x_center.len();
        if d != n_inputs || d == 0 {
            return bad(format!("{d} inputs, the model file's input set has {n_inputs}"));
        }
        let gamma = self.params.gamma;
        if !(gamma.is_finite() && gamma > 0.0) {
            return bad(format!("gamma {} must be finite and > 0", crate::util::Num(gamma)));
        }
        let cost = self.params.cost;
        if !(cost.is_finite() && cost > 0.0) {
            return bad(format!("cost {} must be finite and > 0", crate::util::Num(cost)));
        }
        if self.x_scale.len() != d {
            return bad(format!("{} input scales for {d} inputs", self.x_scale.len()));
        }
        check_values("svr", "input center", &self.x_center, f64::MAX)?;
        if let Some(k) = self.x_scale.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return bad(format!("input scale {k} must be finite and > 0"));
        }
        match self.coef.len().checked_mul(d) {
            Some(n) if n == self.support_vectors.len() => {}
            _ => {
                return bad(format!(
                    "{} support-vector values for {} support vectors of {d} inputs",
                    self.support_vectors.len(),
                    self.coef.len()
                ))
            }
        }
        check_values("svr", "support-vector value", &self.support_vectors, bound)?;
        // libsvm's dual box, with room for rounding
        check_values("svr", "coefficient", &self.coef, cost * (1.0 + 1e-9))?;
        check_value("svr", "rho", self.rho, bound)?;
        check_value("svr", "y_center", self.y_center, bound)?;
        check_value("svr", "y_scale", self.y_scale, bound)?;
        if self.y_scale <= 0.0 {
            return bad(format!("y_scale {} must be > 0", crate::util::Num(self.y_scale)));
        }
        Ok(())
    }

    /// The decision function `f(z)` for one z-scored row.
    fn decision(&self, z: &[f64]) -> f64 {
        let d = z.len();
        let gamma = self.params.gamma;
        let mut f = 0.0;
        for (sv, a) in self.support_vectors.chunks_exact(d).zip(&self.coef) {
            let dist: f64 = sv.iter().zip(z).map(|(u, v)| (u - v) * (u - v)).sum();
            f += a * (-gamma * dist).exp();
        }
        f - self.rho
    }
}

impl Predict for SvrModel {
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        let d = self.n_cols();
        if x.n_cols() != d {
            return Err(LearnError::Shape { what: "SVR input columns", expected: d, got: x.n_cols() });
        }
        if d == 0 || self.x_scale.len() != d || self.support_vectors.len() != self.coef.len() * d {
            return Err(LearnError::Shape {
                what: "SVR model support-vector values",
                expected: self.coef.len() * d,
                got: self.support_vectors.len(),
            });
        }
        if let Some(k) = x.as_slice().iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "input", row: k / d, col: k % d });
        }
        let mut z = vec![0.0; d];
        let mut out = Vec::with_capacity(x.n_rows());
        for row in x.as_slice().chunks_exact(d) {
            for ((zj, v), (c, s)) in z.iter_mut().zip(row).zip(self.x_center.iter().zip(&self.x_scale)) {
                *zj = (v - c) / s;
            }
            out.push(self.y_scale * self.decision(&z) + self.y_center);
        }
        Ok(out)
    }

    fn report(&self) -> &FitReport {
        &self.report
    }
}

/// The regression fixtures of `tests/data` (copied from the project's `reference/`), for the
/// model-equivalence tests of this module and [`super::ann`].
#[cfg(test)]
pub(crate) mod fixture {
    use super::Matrix;

    /// Read `tests/data/<name>` as (inputs x00..x19, target y).
    pub fn regression(name: &str) -> (Matrix, Vec<f64>) {
        let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
        let mut rdr = csv::Reader::from_path(&path).unwrap();
        let headers = rdr.headers().unwrap().clone();
        let n_cols = headers.len() - 1;
        assert_eq!(&headers[n_cols], "y");
        let (mut data, mut y, mut n) = (Vec::new(), Vec::new(), 0);
        for rec in rdr.records() {
            let rec = rec.unwrap();
            let vals: Vec<f64> = rec.iter().map(|s| s.parse().unwrap()).collect();
            data.extend_from_slice(&vals[..n_cols]);
            y.push(vals[n_cols]);
            n += 1;
        }
        (Matrix::new(data, n, n_cols).unwrap(), y)
    }

    /// `tests/data/model_references.json`.
    pub fn references() -> serde_json::Value {
        let path = format!("{}/tests/data/model_references.json", env!("CARGO_MANIFEST_DIR"));
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    /// A JSON array of numbers.
    pub fn floats(v: &serde_json::Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit_default(x: &Matrix, y: &[f64]) -> Result<SvrModel, LearnError> {
        SvrParams::default().check()?.fit(x, y, 0)
    }

    #[test]
    fn matches_libsvm_fixture() {
        // Reference: libsvm via scikit-learn SVR(C=32, gamma=0.0312, epsilon=0.1, tol=1e-3) on
        // z-scored x and y; equal to R e1071 1.7-13 svm() to 9e-16 (reference/r_anchor.json).
        let (x, y) = fixture::regression("regression_train.csv");
        let (xt, _) = fixture::regression("regression_test.csv");
        let refs = fixture::references();
        let want = fixture::floats(&refs["svr"]["test_pred"]);
        let model = fit_default(&x, &y).unwrap();
        let got = model.predict(&xt).unwrap();
        assert_eq!(got.len(), want.len());
        let max_diff = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        eprintln!("svr: max |pred - libsvm| = {max_diff:e}, {} libsvm iterations", model.report().steps);
        assert!(max_diff <= 1e-12, "max |pred - libsvm| = {max_diff:e}");
        assert_eq!(model.n_support() as u64, refs["svr"]["n_support"].as_u64().unwrap());
        assert_eq!(model.n_support(), 341);
        let r = model.report();
        assert_eq!(r.stop, Stop::Converged);
        // libsvm's #iter, read from its print output: scikit-learn 1.9.1's `SVR.n_iter_` on the
        // same z-scored rows is 2402 (its libsvm copy, same working-set rule and tolerance)
        assert_eq!(r.steps, 2402, "libsvm's #iter");
    }

    /// Row-major `x` z-scored with the model's training scaling.
    fn z_rows(model: &SvrModel, x: &Matrix) -> Vec<f64> {
        x.as_slice()
            .chunks_exact(x.n_cols())
            .flat_map(|r| r.iter().zip(model.x_center.iter().zip(&model.x_scale)).map(|(v, (c, s))| (v - c) / s))
            .collect()
    }

    #[test]
    fn own_prediction_equals_libsvm_predict() {
        // our serialisable decision function vs libsvm's own svm_predict on the same fit
        let (x, y) = fixture::regression("regression_train.csv");
        let (xt, _) = fixture::regression("regression_test.csv");
        let model = fit_default(&x, &y).unwrap();
        let t: Vec<f64> = y.iter().map(|v| (v - model.y_center) / model.y_scale).collect();
        let problem = libsvm::Problem::new(&z_rows(&model, &x), 20, &t).unwrap();
        let (svm, steps) = problem.train(&SvrParams::default().libsvm_settings()).unwrap();
        assert_eq!(steps, model.report().steps);
        assert_eq!(svm.n_support(), model.n_support());
        assert_eq!(svm.rho(), model.rho());
        assert_eq!(svm.coefficients(), model.coefficients());
        let ours = model.predict(&xt).unwrap();
        let mut max_diff = 0.0_f64;
        for (a, zt) in ours.iter().zip(z_rows(&model, &xt).chunks_exact(20)) {
            let theirs = model.y_scale * svm.predict(zt).unwrap() + model.y_center;
            max_diff = max_diff.max((a - theirs).abs());
        }
        eprintln!("svr: max |own kernel - svm_predict| = {max_diff:e}");
        assert!(max_diff <= 1e-12, "max |own kernel - svm_predict| = {max_diff:e}");
    }

    #[test]
    fn hitting_libsvm_cap_is_max_steps() {
        // A tolerance libsvm cannot reach in float kernel arithmetic: SMO runs to its own cap,
        // max(1e7, 100 * 2n) = 1e7 iterations for these 6 rows. (libsvm writes one warning line to
        // stderr there, outside its print function.)
        let (x, y) = fixture::regression("regression_test.csv");
        let (n, d) = (6, x.n_cols());
        let x = Matrix::new(x.as_slice()[..n * d].to_vec(), n, d).unwrap();
        let p = SvrParams { tolerance: 1e-300, epsilon: 0.0, cost: 1e6, ..SvrParams::default() };
        let model = p.check().unwrap().fit(&x, &y[..n], 0).unwrap();
        assert_eq!(model.report().stop, Stop::MaxSteps);
        assert_eq!(model.report().steps, 10_000_000);
        assert!(model.predict(&x).unwrap().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn serde_round_trip_predicts_the_same() {
        let (x, y) = fixture::regression("regression_test.csv");
        let model = fit_default(&x, &y).unwrap();
        let text = serde_json::to_string(&model).unwrap();
        let back: SvrModel = serde_json::from_str(&text).unwrap();
        assert_eq!(back, model);
        assert_eq!(back.predict(&x).unwrap(), model.predict(&x).unwrap());
    }

    #[test]
    fn z_scoring_uses_sample_sd() {
        // R: x <- c(1, 2, 4); mean 7/3, sd(x) = sqrt(((1-7/3)^2 + (2-7/3)^2 + (4-7/3)^2) / 2)
        let (m, s) = mean_sd([1.0, 2.0, 4.0].into_iter(), 3);
        assert!((m - 7.0 / 3.0).abs() <= 1e-15);
        assert!((s - 1.527_525_231_651_947).abs() <= 1e-15, "{s}");
    }

    #[test]
    fn guards_instead_of_panics() {
        let p = SvrParams::default().check().unwrap();
        assert!(matches!(p.fit(&Matrix::new(vec![], 0, 2).unwrap(), &[], 0), Err(LearnError::Empty)));
        let one = Matrix::new(vec![0.1, 0.2], 1, 2).unwrap();
        assert!(matches!(p.fit(&one, &[0.5], 0), Err(LearnError::TooFewRows { .. })));
        let nan = Matrix::new(vec![0.1, f64::NAN, 0.3, 0.4], 2, 2).unwrap();
        assert!(matches!(p.fit(&nan, &[0.5, 0.6], 0), Err(LearnError::NonFinite { row: 0, col: 1, .. })));
        let two = Matrix::new(vec![0.1, 0.2, 0.3, 0.4], 2, 2).unwrap();
        assert!(matches!(p.fit(&two, &[0.5, f64::NAN], 0), Err(LearnError::NonFinite { what: "target", .. })));
        assert!(matches!(p.fit(&two, &[0.5], 0), Err(LearnError::Shape { .. })));
        // two rows fit and predict their own targets within the tube
        let m = p.fit(&two, &[0.5, 0.7], 0).unwrap();
        assert!(m.predict(&two).unwrap().iter().all(|v| v.is_finite()));
        assert!(matches!(m.predict(&one).unwrap().len(), 1));
        assert!(matches!(m.predict(&Matrix::new(vec![0.1], 1, 1).unwrap()), Err(LearnError::Shape { .. })));
    }

    #[test]
    fn constant_column_and_constant_target() {
        // column 1 constant: left unscaled, so the fit equals the fit without that column
        let (x, y) = fixture::regression("regression_test.csv");
        let n = x.n_rows();
        let first3: Vec<f64> = x.as_slice().chunks_exact(20).flat_map(|r| r[..3].to_vec()).collect();
        let with_const: Vec<f64> = x.as_slice().chunks_exact(20).flat_map(|r| vec![r[0], 0.25, r[1], r[2]]).collect();
        let p = SvrParams::default().check().unwrap();
        let a = p.fit(&Matrix::new(first3, n, 3).unwrap(), &y, 0).unwrap();
        let b = p.fit(&Matrix::new(with_const, n, 4).unwrap(), &y, 0).unwrap();
        assert_eq!(a.n_support(), b.n_support());
        assert!((a.rho() - b.rho()).abs() <= 1e-12);
        // constant target: everything inside the tube, prediction is the constant
        let c = p.fit(&x, &vec![0.05; n], 0).unwrap();
        assert_eq!(c.n_support(), 0);
        assert!(c.predict(&x).unwrap().iter().all(|v| (v - 0.05).abs() <= 1e-15));
    }

    #[test]
    fn hyperparameter_ranges() {
        let mut p = SvrParams::default();
        // just inside
        for (k, v) in [("gamma", "1e-300"), ("cost", "1e-300"), ("epsilon", "0"), ("tolerance", "1e-300")] {
            p.set(k, v).unwrap();
        }
        assert!(p.check().is_ok());
        assert_eq!(p, SvrParams { gamma: 1e-300, cost: 1e-300, epsilon: 0.0, tolerance: 1e-300 });
        // just outside
        for (k, v) in [("gamma", "0"), ("cost", "0"), ("epsilon", "-1e-300"), ("tolerance", "0"), ("gamma", "inf")] {
            match p.set(k, v) {
                Err(LearnError::InvalidParameter { name, .. }) => assert_eq!(name, k),
                other => panic!("{k}={v}: {other:?}"),
            }
        }
        assert!(matches!(p.set("cost", "lots"), Err(LearnError::InvalidParameter { name: "cost", .. })));
        match p.set("C", "1") {
            Err(LearnError::UnknownKey { key, valid, .. }) => {
                assert_eq!(key, "C");
                assert_eq!(valid, super::super::keys_of(SvrParams::DOCS));
            }
            other => panic!("{other:?}"),
        }
        // check() catches struct-literal values too
        let bad = SvrParams { cost: -1.0, ..SvrParams::default() };
        assert!(matches!(bad.check(), Err(LearnError::InvalidParameter { name: "cost", .. })));
        let bad = SvrParams { epsilon: f64::NAN, ..SvrParams::default() };
        assert!(matches!(bad.check(), Err(LearnError::InvalidParameter { name: "epsilon", .. })));
    }
}
