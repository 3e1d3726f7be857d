//! A fully connected network trained by resilient backpropagation, with the semantics of R
//! `neuralnet` (Fritsch, Guenther, Wright; `neuralnet(..., algorithm = "rprop+")`), METHOD.md §5.
//!
//! ## The network
//!
//! Layers `n_inputs - hidden[0] - ... - hidden[k-1] - 1` (the paper: `n_inputs-10-5-1`). Every
//! layer `l` has a `(fan_in + 1) x fan_out` weight matrix `W_l` whose row 0 is the bias; a hidden
//! unit computes `a_j = 1 / (1 + exp(-(W_l[0, j] + sum_k W_l[k, j] u_k)))` (logistic), the output
//! unit is linear, `yhat = W_L[0, 0] + sum_k W_L[k, 0] u_k`. The error is
//!
//! ```text
//! E(w) = 1/2 sum_rows (y - yhat)^2
//! ```
//!
//! over all training rows (full batch), and its gradient `g = dE/dw` is computed by
//! backpropagation exactly as neuralnet's `calculate.gradients` (output delta `yhat - y`; hidden
//! delta `a (1 - a) * (W_{l+1}[1.., :] delta_{l+1})`; `g_l = [1, u]^T delta_l` summed over rows).
//!
//! **Weight layout** (also the fixture's and `neuralnet`'s `unlist(weights)`): each `W_l`
//! flattened column-major (the `fan_in + 1` weights into output unit 0 first, bias first), the
//! layers concatenated from input to output.
//!
//! ## Rprop+ (neuralnet `plus`, Riedmiller & Braun 1993 with weight backtracking)
//!
//! Every weight keeps a step `Δ` (start `init_step` = 0.1) and the sign `o` of its last move
//! (start 0). With `s = sign(g)`, per weight and per update:
//!
//! ```text
//! if o*s > 0:  Δ = min(Δ * eta_plus, step_max);  w -= s * Δ;  o = s
//! if o*s < 0:  w += o * Δ   (undo the last move, Δ not yet shrunk)
//!              Δ = max(Δ * eta_minus, step_min);  o = 0
//! else:        w -= s * Δ;  o = s                 (first step: o = 0, so w -= 0.1 * sign(g))
//! ```
//!
//! ## iRprop+ **\[beyond the paper\]**
//!
//! Igel & Hüsken's improved Rprop with backtracking: the undo happens only if the error grew.
//! With `E_t` the error at the current weights and `E_{t-1}` at the previous ones:
//!
//! ```text
//! if o*s > 0:  Δ = min(Δ * eta_plus, step_max);  dw = -s * Δ;  w += dw;  o = s
//! if o*s < 0:  Δ = max(Δ * eta_minus, step_min);
//!              if E_t > E_{t-1}: w -= dw (dw = -dw) else dw = 0;   o = 0
//! else:        dw = -s * Δ;  w += dw;  o = s
//! ```
//!
//! ## Stopping
//!
//! As neuralnet's `rprop`: the gradient is computed at the start weights, then
//! `while step < stepmax && max|g| > threshold { update; recompute g; step += 1 }` with `step`
//! starting at 1, so at most `stepmax - 1` updates are made (R's `stepmax = 200` is 199 updates)
//! and a fit converges when `max|g| <= threshold`. Unlike R, a fit that reaches `stepmax` still
//! returns its weights, with [`Stop::MaxSteps`] in its [`FitReport`] (whose `steps` counts weight
//! updates: R's reported `steps` is that plus one).
//!
//! ## Hyperparameters ([`AnnParams`]; each name is its `--set` key)
//!
//! | name | default (paper / neuralnet) | unit | valid range |
//! |---|---|---|---|
//! | `hidden` (`--set hidden=10,5`) | `[10, 5]` | units per hidden layer | 1 to 16 layers, each 1 to 10000 units |
//! | `algorithm` | `rprop+` | - | `rprop+`, `irprop+` |
//! | `threshold` | 0.01 | error units per weight | finite, > 0 |
//! | `stepmax` | 100000 (`1e5` is read too) | steps (R counting) | 1 to 10^9 |
//! | `init_step` | 0.1 | weight units | finite, > 0 |
//! | `eta_plus` | 1.2 | factor | finite, > 1 |
//! | `eta_minus` | 0.5 | factor | 0 < eta_minus < 1 |
//! | `step_min` | 1e-10 | weight units | finite, > 0, <= step_max |
//! | `step_max` | 0.1 | weight units | finite, >= step_min |
//!
//! Start weights are N(0, 1) (neuralnet's `rnorm`), drawn in the layout order from
//! `ChaCha8Rng::seed_from_u64(seed)` with `rand_distr::StandardNormal`, or given explicitly with
//! [`ValidAnnParams::fit_from`].
//!
//! ## References
//!
//! - S. Fritsch, F. Guenther, M. N. Wright, `neuralnet` 1.44.2 (R/fit_neuralnet.R: `rprop`,
//!   `compute.net`, `calculate.gradients`, `plus`).
//! - M. Riedmiller, H. Braun, *A direct adaptive method for faster backpropagation learning: the
//!   RPROP algorithm*, IEEE ICNN 1993, 586-591.
//! - C. Igel, M. Hüsken, *Improving the Rprop learning algorithm*, Proc. 2nd Int. ICSC Symposium
//!   on Neural Computation (NC 2000), 115-121.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use slipsense_core::infer;

use super::{
    check_training, check_values, infer_error, unknown_key, Fit, FitReport, LearnError, Matrix, ModelFault, NoProgress,
    ParamDoc, Params, Predict, Progress, Stop,
};

const MAX_LAYERS: usize = 16;
const MAX_UNITS: usize = 10_000;
const MAX_STEPMAX: usize = 1_000_000_000;

/// The Rprop variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RpropAlgorithm {
    /// Rprop with weight backtracking, as R neuralnet's `"rprop+"` (the paper).
    #[serde(rename = "rprop+")]
    RpropPlus,
    /// Igel & Hüsken's iRprop+: backtrack only when the error grew. **\[beyond\]**
    #[serde(rename = "irprop+")]
    IrpropPlus,
}

/// Hyperparameters of the ANN (R `neuralnet`); `Default` is the paper's setting.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnnParams {
    /// Units per hidden layer, input side first. Default `[10, 5]`; 1 to 16 layers of 1 to 10000.
    pub hidden: Vec<usize>,
    /// Training algorithm. Default [`RpropAlgorithm::RpropPlus`].
    pub algorithm: RpropAlgorithm,
    /// Stop when max |dE/dw| <= threshold. Default 0.01; finite, > 0.
    pub threshold: f64,
    /// R neuralnet's step limit: at most `stepmax - 1` weight updates. Default 100000; 1 to 1e9.
    pub stepmax: usize,
    /// Initial step of every weight (neuralnet: 0.1). Default 0.1; finite, > 0.
    pub init_step: f64,
    /// Step growth factor (neuralnet `learningrate.factor$plus`). Default 1.2; finite, > 1.
    pub eta_plus: f64,
    /// Step shrink factor (neuralnet `learningrate.factor$minus`). Default 0.5; in (0, 1).
    pub eta_minus: f64,
    /// Smallest step (neuralnet `learningrate.limit$min`). Default 1e-10; > 0, <= step_max.
    pub step_min: f64,
    /// Largest step (neuralnet `learningrate.limit$max`). Default 0.1; finite, >= step_min.
    pub step_max: f64,
}

impl Default for AnnParams {
    fn default() -> Self {
        AnnParams {
            hidden: vec![10, 5],
            algorithm: RpropAlgorithm::RpropPlus,
            threshold: 0.01,
            stepmax: 100_000,
            init_step: 0.1,
            eta_plus: 1.2,
            eta_minus: 0.5,
            step_min: 1e-10,
            step_max: 0.1,
        }
    }
}

const HIDDEN: ParamDoc = ParamDoc {
    key: "hidden",
    default: "10,5",
    valid: "a comma-separated list of 1 to 16 unit counts, each 1 to 10000 (e.g. 10,5)",
    doc: "units per hidden layer, input side first",
};
const ALGORITHM: ParamDoc = ParamDoc {
    key: "algorithm",
    default: "rprop+",
    valid: "rprop+ or irprop+",
    doc: "Rprop variant: rprop+ (neuralnet, the paper) or irprop+ [beyond]",
};
const THRESHOLD: ParamDoc = ParamDoc {
    key: "threshold",
    default: "0.01",
    valid: "a finite number > 0",
    doc: "stop when max |dE/dw| <= threshold (error units per weight)",
};
const STEPMAX: ParamDoc = ParamDoc {
    key: "stepmax",
    default: "100000",
    valid: "an integer from 1 to 1000000000",
    doc: "R neuralnet's step limit: at most stepmax - 1 weight updates",
};
const INIT_STEP: ParamDoc = ParamDoc {
    key: "init_step",
    default: "0.1",
    valid: "a finite number > 0",
    doc: "initial step of every weight (weight units)",
};
const ETA_PLUS: ParamDoc = ParamDoc {
    key: "eta_plus",
    default: "1.2",
    valid: "a finite number > 1",
    doc: "step growth factor (learningrate.factor$plus)",
};
const ETA_MINUS: ParamDoc = ParamDoc {
    key: "eta_minus",
    default: "0.5",
    valid: "a number in (0, 1)",
    doc: "step shrink factor (learningrate.factor$minus)",
};
const STEP_MIN: ParamDoc = ParamDoc {
    key: "step_min",
    default: "1e-10",
    valid: "a number > 0 and <= step_max",
    doc: "smallest step (learningrate.limit$min, weight units)",
};
const STEP_MAX: ParamDoc = ParamDoc {
    key: "step_max",
    default: "0.1",
    valid: "a finite number > 0, >= step_min",
    doc: "largest step (learningrate.limit$max, weight units)",
};

/// The `algorithm` words, as R neuralnet spells them.
const ALGORITHMS: [(&str, RpropAlgorithm); 2] =
    [("rprop+", RpropAlgorithm::RpropPlus), ("irprop+", RpropAlgorithm::IrpropPlus)];

impl Params for AnnParams {
    const NAME: &'static str = "ann";
    const DOCS: &'static [ParamDoc] =
        &[HIDDEN, ALGORITHM, THRESHOLD, STEPMAX, INIT_STEP, ETA_PLUS, ETA_MINUS, STEP_MIN, STEP_MAX];
    type Checked = ValidAnnParams;

    fn check(&self) -> Result<ValidAnnParams, LearnError> {
        let h = &self.hidden;
        if h.is_empty() || h.len() > MAX_LAYERS || h.iter().any(|&u| u == 0 || u > MAX_UNITS) {
            return Err(HIDDEN.invalid(h.iter().map(|u| u.to_string()).collect::<Vec<_>>().join(",")));
        }
        THRESHOLD.require(self.threshold.is_finite() && self.threshold > 0.0, self.threshold)?;
        STEPMAX.require((1..=MAX_STEPMAX).contains(&self.stepmax), self.stepmax)?;
        INIT_STEP.require(self.init_step.is_finite() && self.init_step > 0.0, self.init_step)?;
        ETA_PLUS.require(self.eta_plus.is_finite() && self.eta_plus > 1.0, self.eta_plus)?;
        ETA_MINUS.require(self.eta_minus > 0.0 && self.eta_minus < 1.0, self.eta_minus)?;
        STEP_MAX.require(self.step_max.is_finite() && self.step_max > 0.0, self.step_max)?;
        STEP_MIN.require(self.step_min > 0.0 && self.step_min <= self.step_max, self.step_min)?;
        Ok(ValidAnnParams(self.clone()))
    }

    fn assign(&mut self, key: &str, value: &str) -> Result<(), LearnError> {
        match key {
            "hidden" => self.hidden = HIDDEN.parse_counts(value)?,
            "algorithm" => self.algorithm = ALGORITHM.parse_choice(value, &ALGORITHMS)?,
            "threshold" => self.threshold = THRESHOLD.parse(value)?,
            "stepmax" => self.stepmax = STEPMAX.parse_count(value)?,
            "init_step" => self.init_step = INIT_STEP.parse(value)?,
            "eta_plus" => self.eta_plus = ETA_PLUS.parse(value)?,
            "eta_minus" => self.eta_minus = ETA_MINUS.parse(value)?,
            "step_min" => self.step_min = STEP_MIN.parse(value)?,
            "step_max" => self.step_max = STEP_MAX.parse(value)?,
            _ => return Err(unknown_key::<Self>(key)),
        }
        Ok(())
    }
}

/// Validated ANN hyperparameters: the only type that can [`Fit`] an ANN.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ValidAnnParams(AnnParams);

impl ValidAnnParams {
    /// The hyperparameters.
    pub fn params(&self) -> &AnnParams {
        &self.0
    }

    /// Layer sizes for `n_inputs` inputs: `[n_inputs, hidden..., 1]`.
    pub fn layers(&self, n_inputs: usize) -> Vec<usize> {
        let mut layers = Vec::with_capacity(self.0.hidden.len() + 2);
        layers.push(n_inputs);
        layers.extend_from_slice(&self.0.hidden);
        layers.push(1);
        layers
    }

    /// Number of weights (biases included) of the network for `n_inputs` inputs.
    pub fn n_weights(&self, n_inputs: usize) -> usize {
        n_weights(&self.layers(n_inputs))
    }

    /// The N(0, 1) start weights for `seed`, in the layout order (see the module doc).
    pub fn start_weights(&self, n_inputs: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..self.n_weights(n_inputs)).map(|_| StandardNormal.sample(&mut rng)).collect()
    }

    /// Fit from explicit start weights (layout in the module doc), e.g. to reproduce an R run.
    ///
    /// Errors: empty or non-finite data, a target length other than the row count, start weights
    /// of the wrong length or non-finite, [`LearnError::Diverged`] if the gradient overflows.
    pub fn fit_from(&self, x: &Matrix, y: &[f64], start_weights: &[f64]) -> Result<AnnModel, LearnError> {
        self.fit_from_with_progress(x, y, start_weights, &NoProgress)
    }

    /// [`ValidAnnParams::fit_from`], reporting Rprop steps (of at most `stepmax`) as it goes.
    pub fn fit_from_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        start_weights: &[f64],
        progress: &dyn Progress,
    ) -> Result<AnnModel, LearnError> {
        check_training(x, y)?;
        let layers = self.layers(x.n_cols());
        let n_w = n_weights(&layers);
        if start_weights.len() != n_w {
            return Err(LearnError::Shape { what: "ANN start weights", expected: n_w, got: start_weights.len() });
        }
        if let Some(k) = start_weights.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "start weight", row: k, col: 0 });
        }
        train(&self.0, layers, x, y, start_weights.to_vec(), progress)
    }
}

impl Fit for ValidAnnParams {
    type Model = AnnModel;

    /// Fit from N(0, 1) start weights drawn from `seed` ([`ValidAnnParams::start_weights`]).
    fn fit_with_progress(
        &self,
        x: &Matrix,
        y: &[f64],
        seed: u64,
        progress: &dyn Progress,
    ) -> Result<AnnModel, LearnError> {
        let w0 = self.start_weights(x.n_cols(), seed);
        self.fit_from_with_progress(x, y, &w0, progress)
    }
}

fn n_weights(layers: &[usize]) -> usize {
    layers.windows(2).map(|p| (p[0] + 1) * p[1]).sum()
}

/// The logistic ([`infer::logistic`]) of `N` lanes: the same bits, its `exp` lanes overlapped.
#[inline(always)]
fn logistic_lanes<const N: usize>(v: &mut [f64; N]) {
    let mut e: [f64; N] = std::array::from_fn(|r| -v[r]);
    super::exp::exp_lanes(&mut e);
    for r in 0..N {
        v[r] = 1.0 / (1.0 + e[r]);
    }
}

/// Lanes per [`logistic_lanes`] call in [`logistic_layer`]: the `exp` polynomial is a chain of
/// 22 dependent operations per lane, so one block's 16 lanes (four AVX2 vectors) wait on its
/// latency about three quarters of the time; 32 lanes of a layer's units at once overlap enough
/// chains to keep the multipliers busy (measured in the commit that introduced it).
const LOGISTIC_LANES: usize = 32;

/// The logistic of every value of a layer's block outputs (`fo x BLOCK`, so a multiple of
/// [`BLOCK`] long), [`LOGISTIC_LANES`] at a time: lane by lane the same bits as [`infer::logistic`].
#[inline(always)]
fn logistic_layer(out: &mut [f64]) {
    let mut wide = out.chunks_exact_mut(LOGISTIC_LANES);
    for v in &mut wide {
        if let Ok(v) = <&mut [f64; LOGISTIC_LANES]>::try_from(v) {
            logistic_lanes(v);
        }
    }
    for v in wide.into_remainder().chunks_exact_mut(BLOCK) {
        if let Ok(v) = <&mut [f64; BLOCK]>::try_from(v) {
            logistic_lanes(v);
        }
    }
}

/// R's `sign`: -1, 0 or 1 (0 for a zero gradient).
#[inline]
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Preallocated buffers for full-batch gradients, reused by every step.
///
/// The one-row forward pass (prediction) reads a *transposed* copy of the weights: layer `l` as
/// a `(fan_in + 1) x fan_out` row-major block (`wt[k * fan_out + j] = W_l[k, j]`), so its loop
/// runs over output units contiguously. The batched gradient (training, see
/// [`Workspace::gradient_batch`]) runs its forward pass from the natural layout `wn`, where each
/// unit's `fan_in + 1` weights are contiguous, its deltas from `wt`, and accumulates `g` in the
/// natural layout. All keep R's summation order: bias then inputs in order, rows in order.
struct Workspace {
    layers: Vec<usize>,
    /// Start of each layer's block in the (transposed or not) weight vector.
    offsets: Vec<usize>,
    /// Start of each layer's units in `acts` / `deltas` (index `l` = output of layer `l`).
    unit_offsets: Vec<usize>,
    wt: Vec<f64>,
    /// The weights in the natural layout (the batched forward pass reads these).
    wn: Vec<f64>,
    /// The gradient, natural layout.
    g: Vec<f64>,
    /// Per layer, the padded row length of the batched gradient's accumulation: `fan_in + 1`
    /// rounded up to a multiple of 4, so that every column tile is a whole AVX2 vector.
    strides: Vec<usize>,
    /// Start of each layer's block in `gp`.
    pad_offsets: Vec<usize>,
    /// The batched gradient as it accumulates, unit `j` of layer `l` at `pad_offsets[l] + j *
    /// strides[l]`; the padding columns (inputs that are always 0) are dropped when it is copied
    /// to `g`.
    gp: Vec<f64>,
    #[cfg(test)]
    acts: Vec<f64>,
    #[cfg(test)]
    deltas: Vec<f64>,
    /// Every layer's outputs for one block of rows, `[unit][row]` ([`BLOCK`] lanes per unit).
    block_acts: Aligned,
    /// Every layer's deltas for one block, as `block_acts`.
    block_deltas: Aligned,
    /// Every hidden layer's inputs for a block, row-major, rows `strides[l]` long: layer `l`'s
    /// [`BLOCK`] rows from `row_offsets[l]`. The leading 1 (the bias input) and the zero padding
    /// are written once here, so a block only copies its activations in.
    block_rows: Aligned,
    row_offsets: Vec<usize>,
}

impl Workspace {
    fn new(layers: Vec<usize>) -> Workspace {
        let mut offsets = Vec::with_capacity(layers.len());
        let mut off = 0;
        for p in layers.windows(2) {
            offsets.push(off);
            off += (p[0] + 1) * p[1];
        }
        let strides: Vec<usize> = layers.iter().take(layers.len().saturating_sub(1)).map(|&f| padded(f + 1)).collect();
        let mut pad_offsets = Vec::with_capacity(strides.len());
        let mut poff = 0;
        for (s, &fo) in strides.iter().zip(layers.iter().skip(1)) {
            pad_offsets.push(poff);
            poff += s * fo;
        }
        // the hidden layers' rows (layer 0's rows live in the `Batch`)
        let mut row_offsets = vec![0; strides.len()];
        let mut rows_len = 0;
        for (ro, s) in row_offsets.iter_mut().zip(&strides).skip(1) {
            *ro = rows_len;
            rows_len += BLOCK * s;
        }
        let mut block_rows = Aligned::zeros(rows_len);
        for (&ro, &s) in row_offsets.iter().zip(&strides).skip(1) {
            for row in block_rows.as_mut_slice()[ro..ro + BLOCK * s].chunks_exact_mut(s) {
                row[0] = 1.0;
            }
        }
        let mut unit_offsets = Vec::with_capacity(layers.len());
        let mut u = 0;
        for &n in layers.iter().skip(1) {
            unit_offsets.push(u);
            u += n;
        }
        Workspace {
            layers,
            offsets,
            unit_offsets,
            wt: vec![0.0; off],
            wn: vec![0.0; off],
            g: vec![0.0; off],
            strides,
            pad_offsets,
            gp: vec![0.0; poff],
            #[cfg(test)]
            acts: vec![0.0; u],
            #[cfg(test)]
            deltas: vec![0.0; u],
            block_acts: Aligned::zeros(u * BLOCK),
            block_deltas: Aligned::zeros(u * BLOCK),
            block_rows,
            row_offsets,
        }
    }

    fn load_weights(&mut self, w: &[f64]) {
        self.wn.copy_from_slice(w);
        for (l, p) in self.layers.windows(2).enumerate() {
            let (fi, fo) = (p[0] + 1, p[1]);
            let off = self.offsets[l];
            for j in 0..fo {
                for k in 0..fi {
                    self.wt[off + k * fo + j] = w[off + k + fi * j];
                }
            }
        }
    }

    /// Copy the gradient out (layout of the module doc).
    fn store_gradient(&self, g: &mut [f64]) {
        g.copy_from_slice(&self.g);
    }

    /// Forward pass of one row; returns yhat (acts hold every layer's outputs). Prediction is
    /// the core's (`slipsense_core::infer::ann`); this is the tests' row-at-a-time reference.
    #[cfg(test)]
    fn forward(&mut self, x: &[f64]) -> f64 {
        let n_layers = self.layers.len() - 1;
        for l in 0..n_layers {
            let (fan_in, fo) = (self.layers[l], self.layers[l + 1]);
            let w = &self.wt[self.offsets[l]..self.offsets[l] + (fan_in + 1) * fo];
            let (before, after) = self.acts.split_at_mut(self.unit_offsets[l]);
            let out = &mut after[..fo];
            let input: &[f64] = if l == 0 { x } else { &before[self.unit_offsets[l - 1]..] };
            affine(w, input, out);
            if l + 1 < n_layers {
                for o in out.iter_mut() {
                    *o = infer::logistic(*o);
                }
            }
        }
        self.acts.last().copied().unwrap_or(0.0)
    }

    /// Full-batch error `1/2 sum (y - yhat)^2` of `x`, `y`; the gradient is left in `self.g`.
    #[cfg(test)]
    fn gradient(&mut self, x: &Matrix, y: &[f64]) -> f64 {
        self.gradient_batch(&Batch::new(x, y))
    }

    /// Full-batch error `1/2 sum (y - yhat)^2`; the gradient is left in `self.g`.
    ///
    /// Rows are taken [`BLOCK`] at a time: the forward pass and the deltas run across the
    /// block's rows (one vector lane per row), and each gradient weight accumulates the block's
    /// rows in a register before it is stored. Every value is still computed with the same
    /// operations in the same order as one row after another would (bias then inputs in order,
    /// rows in order), so the result is bit-identical to the row-at-a-time gradient. On an
    /// x86-64 CPU with AVX2 the same source compiled for AVX2 runs (chosen at run time; same bits).
    /// The logistic's `exp` is our own (`learn::exp`), so it too gives the same bits on every CPU.
    /// The accumulation runs on rows padded with zero inputs to whole vectors (`Workspace::gp`);
    /// the padding's gradient is dropped, and the real weights' sums are unchanged.
    fn gradient_batch(&mut self, b: &Batch) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::dispatch().avx2 {
            // SAFETY: the CPU has AVX2 (`Dispatch::avx2`), the only feature `avx2::gradient`
            // and the kernels it calls are compiled for.
            return unsafe { avx2::gradient(self, b) };
        }
        portable::gradient(self, b)
    }
}

/// Rows per block of the batched gradient (the lanes of its loops).
const BLOCK: usize = 16;

/// `n` rounded up to a multiple of 4 (an AVX2 vector of `f64`).
fn padded(n: usize) -> usize {
    n.div_ceil(4) * 4
}

/// A zeroed buffer of `f64` whose first value sits on a 64-byte boundary (a cache line), so
/// that the kernels' 32-byte loads of rows padded to multiples of 4 never straddle two lines.
/// (A `Vec` with 8 values of slack, viewed from its first aligned value: no `unsafe`.)
#[derive(Debug)]
struct Aligned {
    buf: Vec<f64>,
    start: usize,
    len: usize,
}

impl Aligned {
    fn zeros(len: usize) -> Aligned {
        let buf = vec![0.0; len + 8];
        // `align_offset` may in principle give up (usize::MAX): then the view is merely unaligned
        let start = buf.as_ptr().align_offset(64).min(8);
        Aligned { buf, start, len }
    }

    fn as_slice(&self) -> &[f64] {
        &self.buf[self.start..self.start + self.len]
    }

    fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.buf[self.start..self.start + self.len]
    }
}

/// The training rows laid out once per fit for [`Workspace::gradient_batch`].
struct Batch {
    n: usize,
    d: usize,
    /// Per block of [`BLOCK`] rows, the inputs transposed: `xt[blk][k][r]`, zero padded.
    xt: Aligned,
    /// Per row `[1, x_0, ..., x_{d-1}]` (the bias input first), then zeros up to `stride`.
    x1: Aligned,
    /// `d + 1` rounded up to a multiple of 4: the row length of `x1`.
    stride: usize,
    y: Vec<f64>,
}

impl Batch {
    fn new(x: &Matrix, y: &[f64]) -> Batch {
        let (n, d) = (x.n_rows(), x.n_cols());
        let n_blocks = n.div_ceil(BLOCK);
        let stride = padded(d + 1);
        let mut xt = Aligned::zeros(n_blocks * d * BLOCK);
        let mut x1 = Aligned::zeros(n * stride);
        let (xts, x1s) = (xt.as_mut_slice(), x1.as_mut_slice());
        for (i, (row, r1)) in x.as_slice().chunks_exact(d).zip(x1s.chunks_exact_mut(stride)).enumerate() {
            let (blk, r) = (i / BLOCK, i % BLOCK);
            for (k, &v) in row.iter().enumerate() {
                xts[(blk * d + k) * BLOCK + r] = v;
            }
            r1[0] = 1.0;
            r1[1..=d].copy_from_slice(row);
        }
        Batch { n, d, xt, x1, stride, y: y.to_vec() }
    }
}

/// The batched gradient and its kernels, compiled once per instruction set by
/// `batched_gradient!(attributes)`: the same source, so the same operations in the same order
/// (Rust never fuses a multiply and an add, and no path uses a fused multiply-add), hence the same
/// bits whatever the vector width. The one kernel written per instruction set is `tile_5x8`, the
/// gradient accumulation's widest tile: the portable one is [`accumulate_tile`], the AVX2 one
/// intrinsics doing the same multiply then add per value in the same row order.
macro_rules! batched_gradient {
    ($(#[$attr:meta])*) => {
        /// Full-batch error and gradient (see [`Workspace::gradient_batch`]), the gradient left in `ws.g`.
        $(#[$attr])*
        pub(super) fn gradient(ws: &mut Workspace, b: &Batch) -> f64 {
            ws.gp.fill(0.0);
            let n_layers = ws.layers.len() - 1;
            let Workspace {
                layers,
                offsets,
                unit_offsets,
                wt,
                wn,
                strides,
                pad_offsets,
                gp,
                block_acts,
                block_deltas,
                block_rows,
                row_offsets,
                ..
            } = ws;
            let (block_acts, block_deltas, block_rows) =
                (block_acts.as_mut_slice(), block_deltas.as_mut_slice(), block_rows.as_mut_slice());
            let (xt, x1, s0) = (b.xt.as_slice(), b.x1.as_slice(), b.stride);
            let d = b.d;
            let mut sse = 0.0;
            for (blk, start) in (0..b.n).step_by(BLOCK).enumerate() {
                let len = BLOCK.min(b.n - start);
                // forward, one lane per row
                for l in 0..n_layers {
                    let (fan_in, fo) = (layers[l], layers[l + 1]);
                    let w = &wn[offsets[l]..offsets[l] + (fan_in + 1) * fo];
                    let uo = unit_offsets[l];
                    let (before, after) = block_acts.split_at_mut(uo * BLOCK);
                    let out = &mut after[..fo * BLOCK];
                    let input: &[f64] = if l == 0 {
                        &xt[blk * d * BLOCK..(blk + 1) * d * BLOCK]
                    } else {
                        &before[unit_offsets[l - 1] * BLOCK..]
                    };
                    affine_block(w, fan_in, input, out);
                    if l + 1 < n_layers {
                        logistic_layer(out);
                    }
                }
                // output deltas yhat - y; padding lanes get 0 and are never accumulated
                let last = unit_offsets[n_layers - 1] * BLOCK;
                for r in 0..BLOCK {
                    block_deltas[last + r] = if r < len {
                        let e = block_acts[last + r] - b.y[start + r];
                        sse += e * e;
                        e
                    } else {
                        0.0
                    };
                }
                // backward
                for l in (0..n_layers).rev() {
                    let (fan_in, fo) = (layers[l], layers[l + 1]);
                    let off = offsets[l];
                    let size = (fan_in + 1) * fo;
                    let (stride, poff) = (strides[l], pad_offsets[l]);
                    let uo = unit_offsets[l];
                    let (d_before, d_after) = block_deltas.split_at_mut(uo * BLOCK);
                    let delta = &d_after[..fo * BLOCK];
                    // the layer's inputs, row-major with a leading 1 for the bias, zero padded
                    let rows: &[f64] = if l == 0 {
                        &x1[start * s0..(start + len) * s0]
                    } else {
                        let a = &block_acts[unit_offsets[l - 1] * BLOCK..uo * BLOCK];
                        let rm = &mut block_rows[row_offsets[l]..row_offsets[l] + BLOCK * stride];
                        for (k, ak) in a.chunks_exact(BLOCK).enumerate() {
                            for (row, &v) in rm.chunks_exact_mut(stride).zip(ak) {
                                if let Some(x) = row.get_mut(k + 1) {
                                    *x = v;
                                }
                            }
                        }
                        &rm[..len * stride]
                    };
                    accumulate_block(&mut gp[poff..poff + stride * fo], stride, delta, rows, len);
                    if l > 0 {
                        let w = &wt[off..off + size];
                        let pu = unit_offsets[l - 1];
                        let a = &block_acts[pu * BLOCK..uo * BLOCK];
                        let prev = &mut d_before[pu * BLOCK..];
                        back_block(w, fan_in, fo, delta, a, prev);
                    }
                }
            }
            // the natural layout, without the padding columns
            for l in 0..n_layers {
                let (fi1, stride) = (layers[l] + 1, strides[l]);
                let g = &mut ws.g[offsets[l]..offsets[l] + fi1 * layers[l + 1]];
                for (gj, pj) in g.chunks_exact_mut(fi1).zip(gp[pad_offsets[l]..].chunks_exact(stride)) {
                    gj.copy_from_slice(&pj[..fi1]);
                }
            }
            0.5 * sse
        }

        /// One layer's affine map for a block: `out[j][r] = w[j][0] + sum_k input[k][r] * w[j][k + 1]`
        /// (`w`: the layer's weights in the natural layout, unit `j`'s `fan_in + 1` weights contiguous;
        /// `input`: `fan_in x BLOCK`; `out`: `fo x BLOCK`), summed in the order of `k` as [`affine`].
        /// Two units at a time share each input load.
        $(#[$attr])*
        #[inline(never)]
        pub(super) fn affine_block(w: &[f64], fan_in: usize, input: &[f64], out: &mut [f64]) {
            let fi1 = fan_in + 1;
            let input = &input[..fan_in * BLOCK];
            let mut units = w.chunks_exact(fi1).zip(out.chunks_exact_mut(BLOCK));
            while let Some((w0, o0)) = units.next() {
                let Some((w1, o1)) = units.next() else {
                    let mut a0 = [w0[0]; BLOCK];
                    for (u, &v0) in input.chunks_exact(BLOCK).zip(&w0[1..]) {
                        for r in 0..BLOCK {
                            a0[r] += u[r] * v0;
                        }
                    }
                    o0.copy_from_slice(&a0);
                    break;
                };
                let mut a0 = [w0[0]; BLOCK];
                let mut a1 = [w1[0]; BLOCK];
                for ((u, &v0), &v1) in input.chunks_exact(BLOCK).zip(&w0[1..]).zip(&w1[1..]) {
                    for r in 0..BLOCK {
                        a0[r] += u[r] * v0;
                        a1[r] += u[r] * v1;
                    }
                }
                o0.copy_from_slice(&a0);
                o1.copy_from_slice(&a1);
            }
        }

        /// `g[j][c] += sum_r rows[r][c] * delta[j][r]` over the block's first `len` rows, in row order
        /// (`g`: `fo x fi1`, one unit's `fi1` columns contiguous; `rows`: `len x fi1`; `delta`:
        /// `fo x BLOCK`; the batched gradient passes the padded row length as `fi1`), by
        /// [`accumulate_units`] five units at a time (then the rest).
        $(#[$attr])*
        #[inline(never)]
        pub(super) fn accumulate_block(g: &mut [f64], fi1: usize, delta: &[f64], rows: &[f64], len: usize) {
            let len = len.min(BLOCK);
            let mut gs = g.chunks_mut(5 * fi1);
            let mut ds = delta.chunks(5 * BLOCK);
            while let (Some(gj), Some(dj)) = (gs.next(), ds.next()) {
                match gj.len() / fi1.max(1) {
                    5 => {
                        // the widest tiles by the module's `tile_5x8` (AVX2: intrinsics)
                        let mut q0 = 0;
                        while q0 + 8 <= fi1 {
                            tile_5x8(gj, fi1, q0, dj, rows, len);
                            q0 += 8;
                        }
                        accumulate_units::<5>(gj, fi1, q0, dj, rows, len)
                    }
                    4 => accumulate_units::<4>(gj, fi1, 0, dj, rows, len),
                    3 => accumulate_units::<3>(gj, fi1, 0, dj, rows, len),
                    2 => accumulate_units::<2>(gj, fi1, 0, dj, rows, len),
                    _ => accumulate_units::<1>(gj, fi1, 0, dj, rows, len),
                }
            }
        }

        /// Deltas of the layer below for a block: `prev[k][r] = a (1 - a) * sum_j w[(k + 1) * fo + j] * delta[j][r]`
        /// with `a = acts[k][r]`, the sum in the order of `j` from 0.
        $(#[$attr])*
        #[inline(never)]
        pub(super) fn back_block(w: &[f64], fan_in: usize, fo: usize, delta: &[f64], acts: &[f64], prev: &mut [f64]) {
            for k in 0..fan_in {
                let mut s = [0.0; BLOCK];
                let wk = &w[(k + 1) * fo..(k + 2) * fo];
                for (&wkj, dj) in wk.iter().zip(delta.chunks_exact(BLOCK)) {
                    for r in 0..BLOCK {
                        s[r] += wkj * dj[r];
                    }
                }
                let a = &acts[k * BLOCK..(k + 1) * BLOCK];
                let p = &mut prev[k * BLOCK..(k + 1) * BLOCK];
                for r in 0..BLOCK {
                    p[r] = a[r] * (1.0 - a[r]) * s[r];
                }
            }
        }
    };
}

/// The batched gradient for any CPU (x86-64: SSE2).
mod portable {
    use super::{accumulate_units, logistic_layer, tile_5x8, Batch, Workspace, BLOCK};
    batched_gradient!();
}

/// The batched gradient compiled for AVX2, chosen at run time when the CPU has it.
///
/// What it relies on (issue 18's audit): the compiler's 256-bit forms of the portable code's
/// `mulpd`, `addpd`, `subpd`, `divpd` (the logistic), `maxpd`/`minpd` (`exp`'s clamp) and the
/// integer shift of `learn::exp`'s bit moves (`vpsllq`), loads,
/// stores and `vbroadcastsd`, and `tile_5x8`'s `vmulpd`/`vaddpd`/`vbroadcastsd`. No FMA (Rust
/// never fuses, so the bits equal the portable path's), no gather, no masked move, no
/// `pdep`/`pext`, no lane-crossing permute. In Agner Fog's instruction tables and on
/// uops.info these are one µop per 256 bits, fully pipelined, on Intel since Haswell and AMD
/// Zen 2-5; Zen 1 splits each 256-bit operation into two 128-bit µops, so there it costs what
/// the SSE2 path does, never more. Measured by `bench/kernels.sh` on Zen 5 (family 26): 0.63x
/// the portable path's time per row.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{accumulate_units, logistic_layer, Batch, Workspace, BLOCK};
    use std::arch::x86_64::{_mm256_add_pd, _mm256_broadcast_sd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_storeu_pd};
    batched_gradient!(#[target_feature(enable = "avx2")]);

    /// [`super::tile_5x8`] in AVX2 intrinsics: the same multiply then add per value, in the same
    /// row order (so the same bits), with the 5 x 8 sums in ten registers.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn tile_5x8(g: &mut [f64], fi1: usize, q0: usize, delta: &[f64], rows: &[f64], len: usize) {
        if q0 + 8 > fi1 || g.len() < 5 * fi1 || delta.len() < 5 * BLOCK || len > BLOCK || rows.len() < len * fi1 {
            return super::tile_5x8(g, fi1, q0, delta, rows, len);
        }
        let (gp, dp, rp) = (g.as_mut_ptr(), delta.as_ptr(), rows.as_ptr());
        // SAFETY: AVX2 is enabled for this function; every offset is in bounds by the check
        // above: g[j * fi1 + q0 + 7] with j < 5 and q0 + 8 <= fi1, delta[j * BLOCK + r] with
        // r < len <= BLOCK, rows[r * fi1 + q0 + 7] with r < len and q0 + 8 <= fi1.
        unsafe {
            let mut lo = [_mm256_loadu_pd(gp.add(q0)); 5];
            let mut hi = [_mm256_loadu_pd(gp.add(q0 + 4)); 5];
            for j in 1..5 {
                lo[j] = _mm256_loadu_pd(gp.add(j * fi1 + q0));
                hi[j] = _mm256_loadu_pd(gp.add(j * fi1 + q0 + 4));
            }
            for r in 0..len {
                let u0 = _mm256_loadu_pd(rp.add(r * fi1 + q0));
                let u1 = _mm256_loadu_pd(rp.add(r * fi1 + q0 + 4));
                for j in 0..5 {
                    let d = _mm256_broadcast_sd(&*dp.add(j * BLOCK + r));
                    lo[j] = _mm256_add_pd(lo[j], _mm256_mul_pd(u0, d));
                    hi[j] = _mm256_add_pd(hi[j], _mm256_mul_pd(u1, d));
                }
            }
            for j in 0..5 {
                _mm256_storeu_pd(gp.add(j * fi1 + q0), lo[j]);
                _mm256_storeu_pd(gp.add(j * fi1 + q0 + 4), hi[j]);
            }
        }
    }
}

/// `g[j][q] += sum_r rows[r][q] * delta[j][r]` for `J` units (`g`: `J x fi1`; `delta`:
/// `J x BLOCK`; `rows`: `len x fi1`), each `g[j][q]` taking the rows in order. The columns go in
/// tiles of 8, then 4, then 1: a tile's `J x 8` sums stay in registers over the block's rows, and
/// each row's load is shared by the `J` units (Zen 3 / Skylake: two multiplies and two adds a
/// cycle on four lanes, with fewer loads than multiplies).
#[inline(always)]
fn accumulate_units<const J: usize>(g: &mut [f64], fi1: usize, from: usize, delta: &[f64], rows: &[f64], len: usize) {
    let (Some(g), Some(delta), Some(rows)) = (g.get_mut(..J * fi1), delta.get(..J * BLOCK), rows.get(..len * fi1))
    else {
        return;
    };
    let mut q0 = from;
    while q0 + 8 <= fi1 {
        accumulate_tile::<J, 8>(g, fi1, q0, delta, rows);
        q0 += 8;
    }
    if q0 + 4 <= fi1 {
        accumulate_tile::<J, 4>(g, fi1, q0, delta, rows);
        q0 += 4;
    }
    while q0 < fi1 {
        accumulate_tile::<J, 1>(g, fi1, q0, delta, rows);
        q0 += 1;
    }
}

/// The 5 x 8 tile of [`accumulate_units`] for any CPU (the AVX2 module has its own).
#[inline(always)]
fn tile_5x8(g: &mut [f64], fi1: usize, q0: usize, delta: &[f64], rows: &[f64], len: usize) {
    if let (Some(g), Some(rows)) = (g.get_mut(..5 * fi1), rows.get(..len.min(BLOCK) * fi1)) {
        accumulate_tile::<5, 8>(g, fi1, q0, delta, rows);
    }
}

/// One `J x Q` tile of [`accumulate_units`]: columns `q0..q0 + Q` of `J` units over every row of
/// `rows` (`rows.len() / fi1` of them, at most [`BLOCK`]), in row order.
#[inline(always)]
fn accumulate_tile<const J: usize, const Q: usize>(g: &mut [f64], fi1: usize, q0: usize, delta: &[f64], rows: &[f64]) {
    let mut acc = [[0.0; Q]; J];
    for (j, a) in acc.iter_mut().enumerate() {
        if let Some(gj) = g.get(j * fi1 + q0..j * fi1 + q0 + Q) {
            a.copy_from_slice(gj);
        }
    }
    let d: [&[f64]; J] = std::array::from_fn(|j| &delta[j * BLOCK..(j + 1) * BLOCK]);
    for (r, row) in rows.chunks_exact(fi1).enumerate().take(BLOCK) {
        let Some(u) = row.get(q0..q0 + Q).and_then(|u| <&[f64; Q]>::try_from(u).ok()) else {
            return;
        };
        for j in 0..J {
            let dj = d[j][r];
            for c in 0..Q {
                acc[j][c] += u[c] * dj;
            }
        }
    }
    for (j, a) in acc.iter().enumerate() {
        if let Some(gj) = g.get_mut(j * fi1 + q0..j * fi1 + q0 + Q) {
            gj.copy_from_slice(a);
        }
    }
}

#[cfg(test)]
impl Workspace {
    /// The row-at-a-time gradient the batched one replaced, kept as the tests' reference: the
    /// batched gradient must equal it bit for bit.
    fn gradient_rowwise(&mut self, x: &Matrix, y: &[f64]) -> f64 {
        self.g.fill(0.0);
        let n_layers = self.layers.len() - 1;
        let d = x.n_cols();
        let mut sse = 0.0;
        for (xr, &yr) in x.as_slice().chunks_exact(d).zip(y) {
            let yhat = self.forward(xr);
            let e = yhat - yr;
            sse += e * e;
            let last = self.unit_offsets[n_layers - 1];
            self.deltas[last] = e;
            for l in (0..n_layers).rev() {
                let (fan_in, fo) = (self.layers[l], self.layers[l + 1]);
                let off = self.offsets[l];
                let size = (fan_in + 1) * fo;
                let uo = self.unit_offsets[l];
                let (d_before, d_after) = self.deltas.split_at_mut(uo);
                let delta = &d_after[..fo];
                let input: &[f64] = if l == 0 { xr } else { &self.acts[self.unit_offsets[l - 1]..uo] };
                let g = &mut self.g[off..off + size];
                for (gj, &dj) in g.chunks_exact_mut(fan_in + 1).zip(delta) {
                    if let Some((g0, gk)) = gj.split_first_mut() {
                        *g0 += dj;
                        for (gkj, u) in gk.iter_mut().zip(input) {
                            *gkj += u * dj;
                        }
                    }
                }
                if l > 0 {
                    let w = &self.wt[off..off + size];
                    let prev = &mut d_before[self.unit_offsets[l - 1]..];
                    for ((p, a), wk) in prev.iter_mut().zip(input).zip(w[fo..].chunks_exact(fo)) {
                        let mut s = 0.0;
                        for (wkj, dj) in wk.iter().zip(delta) {
                            s += wkj * dj;
                        }
                        *p = a * (1.0 - a) * s;
                    }
                }
            }
        }
        0.5 * sse
    }
}

/// `out[j] = w[j] + sum_k input[k] * w[(k + 1) * fo + j]` with `fo = out.len()`, summed in the
/// order of `k` (R's `%*%` order). Common widths get a fixed-size accumulator the compiler keeps
/// in registers.
#[cfg(test)]
fn affine(w: &[f64], input: &[f64], out: &mut [f64]) {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match out.len() {
                $($n => return affine_fixed::<$n>(w, input, out),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    let fo = out.len();
    let (bias, rest) = w.split_at(fo.min(w.len()));
    out.copy_from_slice(bias);
    for (u, wk) in input.iter().zip(rest.chunks_exact(fo)) {
        for (o, wkj) in out.iter_mut().zip(wk) {
            *o += u * wkj;
        }
    }
}

#[cfg(test)]
fn affine_fixed<const FO: usize>(w: &[f64], input: &[f64], out: &mut [f64]) {
    let mut acc = [0.0; FO];
    let mut rows = w.chunks_exact(FO);
    if let Some(bias) = rows.next() {
        acc.copy_from_slice(bias);
    }
    for (u, wk) in input.iter().zip(rows) {
        if let Ok(wk) = <&[f64; FO]>::try_from(wk) {
            for j in 0..FO {
                acc[j] += u * wk[j];
            }
        }
    }
    out.copy_from_slice(&acc);
}

fn max_abs(g: &[f64]) -> f64 {
    g.iter().fold(0.0, |m, v| if v.abs() > m || v.is_nan() { v.abs() } else { m })
}

/// The Rprop loop of neuralnet's `rprop`, see the module doc.
fn train(
    p: &AnnParams,
    layers: Vec<usize>,
    x: &Matrix,
    y: &[f64],
    mut w: Vec<f64>,
    progress: &dyn Progress,
) -> Result<AnnModel, LearnError> {
    let n_w = w.len();
    let mut ws = Workspace::new(layers.clone());
    let mut g = vec![0.0; n_w];
    let mut step = vec![p.init_step; n_w];
    let mut o = vec![0.0; n_w];
    let mut dw = vec![0.0; n_w];

    let batch = Batch::new(x, y);
    ws.load_weights(&w);
    let mut err = ws.gradient_batch(&batch);
    ws.store_gradient(&mut g);
    let mut crit = max_abs(&g);
    let mut prev_err = f64::INFINITY;
    let mut updates = 0usize;
    if !(crit.is_finite() && err.is_finite()) {
        return Err(LearnError::Diverged { what: "ANN gradient", step: 0 });
    }
    while updates + 1 < p.stepmax && crit > p.threshold {
        match p.algorithm {
            RpropAlgorithm::RpropPlus => {
                for i in 0..n_w {
                    let s = sign(g[i]);
                    let t = o[i] * s;
                    if t > 0.0 {
                        step[i] = (step[i] * p.eta_plus).min(p.step_max);
                    }
                    if t < 0.0 {
                        w[i] += o[i] * step[i];
                        step[i] = (step[i] * p.eta_minus).max(p.step_min);
                        o[i] = 0.0;
                    } else {
                        w[i] -= s * step[i];
                        o[i] = s;
                    }
                }
            }
            RpropAlgorithm::IrpropPlus => {
                let worse = err > prev_err;
                for i in 0..n_w {
                    let s = sign(g[i]);
                    let t = o[i] * s;
                    if t < 0.0 {
                        step[i] = (step[i] * p.eta_minus).max(p.step_min);
                        if worse {
                            w[i] -= dw[i];
                            dw[i] = -dw[i];
                        } else {
                            dw[i] = 0.0;
                        }
                        o[i] = 0.0;
                    } else {
                        if t > 0.0 {
                            step[i] = (step[i] * p.eta_plus).min(p.step_max);
                        }
                        dw[i] = -s * step[i];
                        w[i] += dw[i];
                        o[i] = s;
                    }
                }
            }
        }
        prev_err = err;
        ws.load_weights(&w);
        err = ws.gradient_batch(&batch);
        ws.store_gradient(&mut g);
        crit = max_abs(&g);
        updates += 1;
        if updates.is_multiple_of(256) {
            progress.update(updates as u64, p.stepmax as u64);
            if progress.cancelled() {
                return Err(LearnError::Cancelled { steps: updates });
            }
        }
        if !(crit.is_finite() && err.is_finite()) {
            return Err(LearnError::Diverged { what: "ANN gradient", step: updates });
        }
    }
    let stop = if crit <= p.threshold { Stop::Converged } else { Stop::MaxSteps };
    Ok(AnnModel {
        layers,
        weights: w,
        train_error: err,
        report: FitReport { stop, steps: updates, criterion: Some(crit) },
    })
}

/// A fitted ANN: layer sizes, weights in the module's layout, the final training error.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AnnModel {
    layers: Vec<usize>,
    weights: Vec<f64>,
    train_error: f64,
    report: FitReport,
}

impl AnnModel {
    /// Layer sizes `[n_inputs, hidden..., 1]`.
    pub fn layers(&self) -> &[usize] {
        &self.layers
    }

    /// The weights, in the layout of the module doc (neuralnet's `unlist(weights)`).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `1/2 sum (y - yhat)^2` over the training rows at the final weights (neuralnet's `error`).
    pub fn train_error(&self) -> f64 {
        self.train_error
    }

    /// For a loaded model: an error unless the layers are `[n_inputs, hidden.., 1]` with no empty
    /// layer, the weight count (computed with checked arithmetic, so that sizes whose products
    /// wrap around are refused) equals the weights given, and every weight is finite and within
    /// `bound`. The place is `ann`.
    pub fn validate(&self, n_inputs: usize, bound: f64) -> Result<(), ModelFault> {
        let bad = |problem: String| Err(ModelFault::new("ann", problem));
        if self.layers.len() < 2 {
            return bad(format!("{} layers, at least 2 (inputs and output) are needed", self.layers.len()));
        }
        if let Some(k) = self.layers.iter().position(|&n| n == 0) {
            return bad(format!("layer {k} has 0 neurons"));
        }
        if self.layers.first() != Some(&n_inputs) {
            return bad(format!("{:?} inputs, the model file's input set has {n_inputs}", self.layers.first()));
        }
        if self.layers.last() != Some(&1) {
            return bad(format!("{:?} outputs, expected 1", self.layers.last()));
        }
        let n_w = self.layers.windows(2).try_fold(0usize, |acc, p| match p {
            [a, b] => a.checked_add(1).and_then(|a1| a1.checked_mul(*b)).and_then(|w| acc.checked_add(w)),
            _ => Some(acc),
        });
        match n_w {
            None => return bad(format!("layer sizes {:?}: the weight count overflows", self.layers)),
            Some(n) if n != self.weights.len() => {
                return bad(format!(
                    "layer sizes {:?} need {n} weights, the file has {}",
                    self.layers,
                    self.weights.len()
                ))
            }
            Some(_) => {}
        }
        check_values("ann", "weight", &self.weights, bound)
    }
}

impl Predict for AnnModel {
    fn predict(&self, x: &Matrix) -> Result<Vec<f64>, LearnError> {
        let (Some(&n_in), true) = (self.layers.first(), self.layers.len() >= 2) else {
            return Err(LearnError::Shape { what: "ANN model layers", expected: 2, got: self.layers.len() });
        };
        if x.n_cols() != n_in {
            return Err(LearnError::Shape { what: "ANN input columns", expected: n_in, got: x.n_cols() });
        }
        let n_w = n_weights(&self.layers);
        if self.weights.len() != n_w || self.layers.last() != Some(&1) || n_in == 0 {
            return Err(LearnError::Shape { what: "ANN model weights", expected: n_w, got: self.weights.len() });
        }
        if let Some(k) = x.as_slice().iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "input", row: k / n_in, col: k % n_in });
        }
        // The core's forward pass (`slipsense_core::infer::ann`), on the weights as they are.
        let mut scratch = vec![0.0; infer::ann_scratch(&self.layers[..])];
        let rows = x.as_slice().chunks_exact(n_in).enumerate();
        rows.map(|(i, r)| infer::ann(&self.layers[..], &self.weights[..], r, &mut scratch).map_err(infer_error(i)))
            .collect()
    }

    fn report(&self) -> &FitReport {
        &self.report
    }
}

/// The batched gradient's versions timed on `rows` random rows of 60 inputs through the paper's
/// 10-5 network ([`crate::cpu::bench_kernels`]).
#[doc(hidden)]
pub fn bench_kernels(rows: usize, min_s: f64) -> Vec<crate::cpu::KernelTiming> {
    use crate::cpu::{time_call, KernelTiming};
    use rand::Rng;
    use std::hint::black_box;
    let (n, d) = (rows.max(1), 60);
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let Ok(x) = Matrix::new((0..n * d).map(|_| rng.gen::<f64>()).collect(), n, d) else { return Vec::new() };
    let y: Vec<f64> = (0..n).map(|_| rng.gen::<f64>()).collect();
    let Ok(p) = AnnParams::default().check() else { return Vec::new() };
    let mut ws = Workspace::new(p.layers(d));
    ws.load_weights(&p.start_weights(d, 1));
    let batch = Batch::new(&x, &y);
    let kernel = "ann gradient, 60-10-5-1 (exp inside)";
    let mut out = Vec::new();
    let ns =
        1e9 * time_call(min_s, || {
            black_box(portable::gradient(&mut ws, black_box(&batch)));
        }) / n as f64;
    out.push(KernelTiming { kernel, path: "portable", per: "ns per row", ns });
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        let ns =
            1e9 * time_call(min_s, || {
                // SAFETY: the CPU has AVX2, the only feature `avx2::gradient` is compiled for.
                black_box(unsafe { avx2::gradient(&mut ws, black_box(&batch)) });
            }) / n as f64;
        out.push(KernelTiming { kernel, path: "avx2", per: "ns per row", ns });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::svr::fixture;
    use super::*;

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    }

    fn rprop_with_stepmax(stepmax: usize) -> ValidAnnParams {
        AnnParams { stepmax, ..AnnParams::default() }.check().unwrap()
    }

    #[test]
    fn fixture_20_and_199_rprop_plus_updates() {
        // Reference: R neuralnet rprop+ semantics (model_references.json `ann_rprop_plus`,
        // layers 20-10-5-1 from its start weights); stepmax = 21 gives 20 updates, 200 gives 199.
        // The brief allows 1e-9 / 1e-6; Rprop moves are sums of exact step sizes, so with every
        // sign decision equal the weights agree exactly (measured: 0 and 0), hence 1e-12.
        let (x, y) = fixture::regression("regression_train.csv");
        let (xt, _) = fixture::regression("regression_test.csv");
        let refs = fixture::references();
        let r = &refs["ann_rprop_plus"];
        let w0 = fixture::floats(&r["start_weights"]);

        let m20 = rprop_with_stepmax(21).fit_from(&x, &y, &w0).unwrap();
        assert_eq!(m20.report().steps, 20);
        let d20 = max_diff(m20.weights(), &fixture::floats(&r["weights_after_20_updates"]));

        let m = rprop_with_stepmax(200).fit_from(&x, &y, &w0).unwrap();
        assert_eq!(m.report().steps, 199);
        assert_eq!(m.report().stop, Stop::MaxSteps);
        let d199 = max_diff(m.weights(), &fixture::floats(&r["weights_after"]));
        let dpred = max_diff(&m.predict(&xt).unwrap(), &fixture::floats(&r["test_pred"]));
        let want_sse = r["train_sse_half"].as_f64().unwrap();
        let dsse = (m.train_error() - want_sse).abs();
        eprintln!("ann: |dw| after 20 = {d20:e}, after 199 = {d199:e}, test pred {dpred:e}, sse/2 {dsse:e}");
        assert!(d20 <= 1e-12, "after 20 updates: {d20:e}");
        assert!(d199 <= 1e-12, "after 199 updates: {d199:e}");
        assert!(dpred <= 1e-12, "test predictions: {dpred:e}");
        assert!(dsse <= 1e-9 * want_sse.max(1.0), "train sse/2: {} vs {want_sse}", m.train_error());
    }

    /// Finite-difference check of the backpropagated gradient (central differences).
    #[test]
    fn gradient_matches_finite_differences() {
        let (x, y) = fixture::regression("regression_test.csv");
        let x = x.select_rows(&(0..30).collect::<Vec<_>>());
        let y = &y[..30];
        let p = AnnParams { hidden: vec![4, 3], ..AnnParams::default() }.check().unwrap();
        let layers = p.layers(20);
        let w = p.start_weights(20, 7);
        let mut ws = Workspace::new(layers);
        ws.load_weights(&w);
        ws.gradient(&x, y);
        let mut g = vec![0.0; w.len()];
        ws.store_gradient(&mut g);
        let h = 1e-6;
        for i in (0..w.len()).step_by(5) {
            let mut wp = w.clone();
            wp[i] += h;
            ws.load_weights(&wp);
            let ep = ws.gradient(&x, y);
            wp[i] -= 2.0 * h;
            ws.load_weights(&wp);
            let em = ws.gradient(&x, y);
            let fd = (ep - em) / (2.0 * h);
            assert!((fd - g[i]).abs() <= 1e-6 * (1.0 + g[i].abs()), "weight {i}: {fd} vs {}", g[i]);
        }
    }

    #[test]
    fn batched_gradient_is_bit_identical_to_row_at_a_time() {
        // The batched gradient must reproduce the row-at-a-time one (R neuralnet's order) exactly:
        // odd row counts (partial blocks), input counts around the chunk sizes, several depths.
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        for (n, d, hidden) in [
            (1, 1, vec![1]),
            (7, 3, vec![10, 5]),
            (8, 9, vec![3]),
            (9, 20, vec![7, 2, 4]),
            (33, 60, vec![10, 5]),
            (100, 13, vec![11, 6]),
            (17, 4, vec![2, 2, 2, 2]),
        ] {
            let x = Matrix::new((0..n * d).map(|_| rng.gen::<f64>()).collect(), n, d).unwrap();
            let y: Vec<f64> = (0..n).map(|_| rng.gen::<f64>()).collect();
            let p = AnnParams { hidden: hidden.clone(), ..AnnParams::default() }.check().unwrap();
            let layers = p.layers(d);
            let w = p.start_weights(d, n as u64);
            let mut ws = Workspace::new(layers);
            ws.load_weights(&w);
            let e_row = ws.gradient_rowwise(&x, &y);
            let g_row = ws.g.clone();
            let batch = Batch::new(&x, &y);
            // the dispatched gradient (AVX2 where the CPU has it), then the portable one
            for path in ["dispatched", "portable"] {
                let e_blk =
                    if path == "portable" { portable::gradient(&mut ws, &batch) } else { ws.gradient_batch(&batch) };
                assert_eq!(e_row.to_bits(), e_blk.to_bits(), "{path} error, n {n} d {d} {hidden:?}");
                for (k, (a, b)) in g_row.iter().zip(&ws.g).enumerate() {
                    assert_eq!(a.to_bits(), b.to_bits(), "{path} weight {k}, n {n} d {d} {hidden:?}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn affine_fixed_and_generic_widths_agree_with_the_formula() {
        // out[j] = w[j] + sum_k input[k] * w[(k+1)*fo + j], for a fixed width (3) and the
        // generic path (17)
        let input = [0.3, -1.2, 2.5, 0.7];
        for fo in [3usize, 17] {
            let w: Vec<f64> = (0..(input.len() + 1) * fo).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut out = vec![0.0; fo];
            affine(&w, &input, &mut out);
            for (j, o) in out.iter().enumerate() {
                let mut want = w[j];
                for (k, u) in input.iter().enumerate() {
                    want += u * w[(k + 1) * fo + j];
                }
                assert_eq!(*o, want, "fo {fo}, unit {j}");
            }
        }
    }

    #[test]
    fn converges_on_an_easy_problem_and_reports_it() {
        // y = 0.3 + 0.5 x0: a 2-2-1 network fits it; both algorithms must get below threshold
        let n = 40;
        let xs: Vec<f64> = (0..n).flat_map(|i| [i as f64 / n as f64, ((i * 7) % n) as f64 / n as f64]).collect();
        let x = Matrix::new(xs, n, 2).unwrap();
        let y: Vec<f64> = (0..n).map(|i| 0.3 + 0.5 * x.get(i, 0)).collect();
        for algorithm in [RpropAlgorithm::RpropPlus, RpropAlgorithm::IrpropPlus] {
            let p = AnnParams { hidden: vec![2], algorithm, threshold: 1e-3, ..AnnParams::default() };
            let m = p.check().unwrap().fit(&x, &y, 3).unwrap();
            let r = m.report();
            assert_eq!(r.stop, Stop::Converged, "{algorithm:?}: {r:?}");
            assert!(r.criterion.unwrap() <= 1e-3 && r.steps > 0 && r.steps < 99_999);
            let rmse = (2.0 * m.train_error() / n as f64).sqrt();
            assert!(rmse < 0.01, "{algorithm:?}: rmse {rmse}");
            let pred = m.predict(&x).unwrap();
            let sse: f64 = pred.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum();
            assert!((0.5 * sse - m.train_error()).abs() <= 1e-12);
        }
    }

    #[test]
    fn irprop_plus_differs_from_rprop_plus_and_does_not_end_worse() {
        let (x, y) = fixture::regression("regression_train.csv");
        let r = fixture::references();
        let w0 = fixture::floats(&r["ann_rprop_plus"]["start_weights"]);
        let plus = rprop_with_stepmax(200).fit_from(&x, &y, &w0).unwrap();
        let ip = AnnParams { stepmax: 200, algorithm: RpropAlgorithm::IrpropPlus, ..AnnParams::default() };
        let ip = ip.check().unwrap().fit_from(&x, &y, &w0).unwrap();
        assert_ne!(plus.weights(), ip.weights());
        // Igel & Hüsken 2000 report iRprop+ at least as fast as Rprop+; on this fixture it is
        // lower after 199 updates (a behaviour check, not a reference value)
        assert!(ip.train_error() <= plus.train_error(), "{} vs {}", ip.train_error(), plus.train_error());
    }

    #[test]
    fn stepmax_one_makes_no_update_and_seed_is_deterministic() {
        let (x, y) = fixture::regression("regression_test.csv");
        let p = rprop_with_stepmax(1);
        let a = p.fit(&x, &y, 11).unwrap();
        assert_eq!(a.weights(), p.start_weights(20, 11).as_slice());
        assert_eq!(a.report().steps, 0);
        assert_eq!(a.report().stop, Stop::MaxSteps);
        let p = rprop_with_stepmax(30);
        assert_eq!(p.fit(&x, &y, 5).unwrap(), p.fit(&x, &y, 5).unwrap());
        assert_ne!(p.fit(&x, &y, 5).unwrap().weights(), p.fit(&x, &y, 6).unwrap().weights());
        assert_eq!(p.n_weights(20), 21 * 10 + 11 * 5 + 6);
    }

    #[test]
    fn guards_instead_of_panics() {
        let p = rprop_with_stepmax(5);
        assert!(matches!(p.fit(&Matrix::new(vec![], 0, 3).unwrap(), &[], 0), Err(LearnError::Empty)));
        let x = Matrix::new(vec![0.1, 0.2, 0.3, f64::NAN], 2, 2).unwrap();
        assert!(matches!(p.fit(&x, &[1.0, 2.0], 0), Err(LearnError::NonFinite { row: 1, col: 1, .. })));
        let x = Matrix::new(vec![0.1, 0.2], 1, 2).unwrap();
        let m = p.fit(&x, &[0.4], 0).unwrap(); // one row is enough
        assert!(matches!(m.predict(&Matrix::new(vec![0.1], 1, 1).unwrap()), Err(LearnError::Shape { .. })));
        assert!(matches!(p.fit_from(&x, &[0.4], &[0.0; 3]), Err(LearnError::Shape { .. })));
        let mut w = vec![0.0; p.n_weights(2)];
        w[4] = f64::INFINITY;
        assert!(matches!(p.fit_from(&x, &[0.4], &w), Err(LearnError::NonFinite { row: 4, .. })));
        // a target whose squared error overflows is an error, not NaN weights
        assert!(matches!(p.fit(&x, &[1e300], 0), Err(LearnError::Diverged { step: 0, .. })));
    }

    #[test]
    fn serde_round_trip() {
        let (x, y) = fixture::regression("regression_test.csv");
        let m = rprop_with_stepmax(10).fit(&x, &y, 1).unwrap();
        let back: AnnModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        let p: AnnParams = serde_json::from_str(&serde_json::to_string(&AnnParams::default()).unwrap()).unwrap();
        assert_eq!(p, AnnParams::default());
        assert!(serde_json::to_string(&p).unwrap().contains("\"rprop+\""));
    }

    #[test]
    fn hyperparameter_ranges() {
        let mut p = AnnParams::default();
        // just inside
        p.set("hidden", "1").unwrap();
        assert_eq!(p.hidden, vec![1]);
        p.set("hidden", "10000, 3").unwrap();
        assert_eq!(p.hidden, vec![10_000, 3]);
        p.set("hidden", &["2"; 16].join(",")).unwrap();
        p.set("algorithm", "irprop+").unwrap();
        assert_eq!(p.algorithm, RpropAlgorithm::IrpropPlus);
        p.set("algorithm", "rprop+").unwrap();
        p.set("threshold", "1e-300").unwrap();
        p.set("stepmax", "1").unwrap();
        p.set("stepmax", "1e9").unwrap();
        assert_eq!(p.stepmax, 1_000_000_000);
        assert!(p.check().is_ok());
        // just outside
        for (k, v) in [
            ("hidden", "0"),
            ("hidden", "10001"),
            ("hidden", ""),
            ("hidden", "10,-5"),
            ("algorithm", "rprop-"),
            ("threshold", "0"),
            ("threshold", "nan"),
            ("stepmax", "0"),
            ("stepmax", "1000000001"),
            ("stepmax", "2.5"),
        ] {
            match p.set(k, v) {
                Err(LearnError::InvalidParameter { name, .. }) => assert_eq!(name, k, "{k}={v}"),
                other => panic!("{k}={v}: {other:?}"),
            }
        }
        assert!(p.set("hidden", &["2"; 17].join(",")).is_err());
        match p.set("learningrate", "0.1") {
            Err(LearnError::UnknownKey { valid, .. }) => assert_eq!(valid, super::super::keys_of(AnnParams::DOCS)),
            other => panic!("{other:?}"),
        }
        // struct fields without a --set key, each side of the range
        let d = AnnParams::default;
        let ok = [
            AnnParams { init_step: 1e-300, ..d() },
            AnnParams { eta_plus: 1.0 + 1e-15, ..d() },
            AnnParams { eta_minus: 1e-300, ..d() },
            AnnParams { eta_minus: 1.0 - 1e-16, ..d() },
            AnnParams { step_min: 0.1, ..d() },
            AnnParams { step_min: 1e-300, ..d() },
        ];
        for p in ok {
            assert!(p.check().is_ok(), "{p:?}");
        }
        let bad = [
            (AnnParams { init_step: 0.0, ..d() }, "init_step"),
            (AnnParams { eta_plus: 1.0, ..d() }, "eta_plus"),
            (AnnParams { eta_minus: 0.0, ..d() }, "eta_minus"),
            (AnnParams { eta_minus: 1.0, ..d() }, "eta_minus"),
            (AnnParams { step_min: f64::from_bits(0.1f64.to_bits() + 1), step_max: 0.1, ..d() }, "step_min"),
            (AnnParams { step_min: 0.0, ..d() }, "step_min"),
            (AnnParams { step_max: f64::INFINITY, ..d() }, "step_max"),
            (AnnParams { stepmax: 0, ..d() }, "stepmax"),
            (AnnParams { hidden: vec![], ..d() }, "hidden"),
        ];
        for (p, key) in bad {
            match p.check() {
                Err(LearnError::InvalidParameter { name, .. }) => assert_eq!(name, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    /// Speed of full-batch Rprop+ on the paper's size: 1500 rows x 60 inputs, 60-10-5-1.
    /// `cargo test -p slipsense --lib ann::tests::rprop_speed -- --ignored --nocapture`
    /// The test profile keeps overflow checks and debug assertions (they slow the AVX2 tile's
    /// pointer arithmetic): for figures use the release example `bench_fits --regressor ann
    /// --set threshold=1e-300 --set stepmax=2001`.
    #[test]
    #[ignore]
    fn rprop_speed() {
        use rand::Rng;
        let (n, d) = (1500, 60);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let x = Matrix::new((0..n * d).map(|_| rng.gen::<f64>()).collect(), n, d).unwrap();
        let y: Vec<f64> = (0..n).map(|i| x.row(i).iter().take(5).sum::<f64>() / 5.0).collect();
        let p = AnnParams { stepmax: 2001, threshold: 1e-300, ..AnnParams::default() }.check().unwrap();
        let t = std::time::Instant::now();
        let m = p.fit(&x, &y, 1).unwrap();
        let s = t.elapsed().as_secs_f64();
        eprintln!(
            "ann: {} Rprop+ steps in {s:.3} s = {:.0} steps/s ({n} x {d})",
            m.report().steps,
            m.report().steps as f64 / s
        );
    }
}
