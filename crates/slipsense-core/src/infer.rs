//! A fitted model applied to one revolution's inputs, on parameters the caller holds.
//!
//! - **ANN** ([`ann`]): R neuralnet's `compute` for a network `[n_in, hidden.., 1]` with
//!   logistic hidden units and a linear output (`linear.output = TRUE`). The weights are in
//!   neuralnet's `unlist(weights)` layout: per layer, per output unit `j`, its bias then one
//!   weight per input, `w[off + (n_in_l + 1) j + k]` (`k = 0` the bias). A unit's sum runs bias
//!   first, then the inputs in order, and the logistic is `1 / (1 + e^-s)` with the crate's
//!   [`exp`](crate::exp): the library's fit and prediction use the same operations in the same
//!   order, so an `f64` model gives its bits.
//! - **Trees** ([`tree`], [`gbm`], [`rf`]): a flat node array per tree, root at 0, children
//!   after their parent; a row goes left when its input is below the cut ([`CutRule`]). GBM is
//!   its initial value plus each tree's leaf in order (R gbm's `predict.gbm`), RF the trees'
//!   mean (randomForest's `predict`).
//! - **Min-max scaling** ([`min_max`]) of the inputs, as the library's scaler.
//!
//! Parameters are read through [`Params`] (a slice, or little-endian bytes of an exported
//! model) and trees through [`Forest`], so that a model in flash is used where it lies.
//! Nothing allocates: the ANN's activations go to a scratch the caller gives
//! ([`ann_scratch`] values).

use crate::Real;

/// Errors of inference: inputs of the wrong shape, or a model that cannot be walked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InferError {
    /// `got` inputs where the model reads `expected`.
    Inputs {
        /// The model's input count.
        expected: usize,
        /// The inputs given.
        got: usize,
    },
    /// Input `col` is NaN or infinite.
    NonFinite {
        /// The input's index.
        col: usize,
    },
    /// The model's parameters cannot be used.
    Malformed {
        /// What is wrong.
        what: &'static str,
    },
    /// The scratch is shorter than the model needs.
    Scratch {
        /// Values needed.
        needed: usize,
        /// Values given.
        got: usize,
    },
}

impl core::fmt::Display for InferError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            InferError::Inputs { expected, got } => write!(f, "{got} inputs, the model reads {expected}"),
            InferError::NonFinite { col } => write!(f, "input {col} is not finite"),
            InferError::Malformed { what } => write!(f, "malformed model: {what}"),
            InferError::Scratch { needed, got } => write!(f, "scratch of {got} values, the model needs {needed}"),
        }
    }
}

/// Values read by index: a slice, or an exported model's little-endian bytes.
pub trait Params<T> {
    /// How many values.
    fn len(&self) -> usize;
    /// Value `i`; `i < len()` (callers check).
    fn at(&self, i: usize) -> T;
    /// No values.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<T: Copy> Params<T> for [T] {
    #[inline(always)]
    fn len(&self) -> usize {
        <[T]>::len(self)
    }
    #[inline(always)]
    fn at(&self, i: usize) -> T {
        self[i]
    }
}

fn check_inputs<R: Real>(x: &[R], expected: usize) -> Result<(), InferError> {
    if x.len() != expected {
        return Err(InferError::Inputs { expected, got: x.len() });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(col) => Err(InferError::NonFinite { col }),
        None => Ok(()),
    }
}

/// The number of weights of a network with these layer sizes (`None` if it overflows).
pub fn ann_weights<L: Params<usize> + ?Sized>(layers: &L) -> Option<usize> {
    (1..layers.len()).try_fold(0usize, |acc, l| {
        layers.at(l - 1).checked_add(1)?.checked_mul(layers.at(l)).and_then(|w| acc.checked_add(w))
    })
}

/// The scratch [`ann`] needs: twice the widest hidden layer (at least 1).
pub fn ann_scratch<L: Params<usize> + ?Sized>(layers: &L) -> usize {
    let widest = (1..layers.len().saturating_sub(1)).map(|l| layers.at(l)).max().unwrap_or(0);
    2 * widest.max(1)
}

/// The logistic `1 / (1 + e^-s)`.
#[inline(always)]
pub fn logistic<R: Real>(s: R) -> R {
    R::ONE / (R::ONE + (-s).exp())
}

/// The network's output for the (scaled) inputs `x`: layer sizes `layers`
/// (`[n_in, hidden.., 1]`), weights `w` in neuralnet's layout (module doc), activations in
/// `scratch` ([`ann_scratch`] values). Errors: layers that are not `[n_in, .., 1]` without an
/// empty one, a weight count that does not match, inputs of another count or not finite, a
/// short scratch.
pub fn ann<R: Real, L: Params<usize> + ?Sized, W: Params<R> + ?Sized>(
    layers: &L,
    w: &W,
    x: &[R],
    scratch: &mut [R],
) -> Result<R, InferError> {
    let n = layers.len();
    if n < 2 || layers.at(n - 1) != 1 || (0..n).any(|l| layers.at(l) == 0) {
        return Err(InferError::Malformed { what: "ANN layers are not [inputs, hidden.., 1]" });
    }
    if ann_weights(layers) != Some(w.len()) {
        return Err(InferError::Malformed { what: "ANN weight count does not match its layers" });
    }
    check_inputs(x, layers.at(0))?;
    let needed = ann_scratch(layers);
    if scratch.len() < needed {
        return Err(InferError::Scratch { needed, got: scratch.len() });
    }
    let (lo, hi) = scratch[..needed].split_at_mut(needed / 2);
    let mut off = 0;
    for l in 0..n - 1 {
        let (n_in, fo) = (layers.at(l), layers.at(l + 1));
        // Layer l reads layer l - 1's half and writes the other one.
        let (input, out): (&[R], &mut [R]) = match l {
            0 => (x, &mut lo[..]),
            _ if l % 2 == 1 => (&lo[..n_in], &mut hi[..]),
            _ => (&hi[..n_in], &mut lo[..]),
        };
        let last = l + 2 == n;
        let fi = n_in + 1;
        for (j, o) in out[..fo].iter_mut().enumerate() {
            let at = off + fi * j;
            let mut acc = w.at(at);
            for (k, &u) in input.iter().enumerate() {
                acc += u * w.at(at + 1 + k);
            }
            *o = if last { acc } else { logistic(acc) };
        }
        if last {
            return Ok(out[0]);
        }
        off += fi * fo;
    }
    Err(InferError::Malformed { what: "ANN layers are not [inputs, hidden.., 1]" })
}

/// One node of a tree. A leaf has `left == right == 0` (no node points back to the root).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Node<R> {
    /// The input the node splits on; 0 for a leaf.
    pub feature: u32,
    /// The cut ([`CutRule`]); 0 for a leaf.
    pub threshold: R,
    /// The left child's index in the tree's nodes; 0 for a leaf.
    pub left: u32,
    /// The right child's index; 0 for a leaf.
    pub right: u32,
    /// A leaf's prediction (kept for inner nodes too).
    pub value: R,
}

/// Which side a row whose input equals the cut goes to (only test rows can: cuts are midpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CutRule {
    /// Left when `x < threshold` (gbm's `CNodeContinuous::WhichNode`).
    Less,
    /// Left when `x <= threshold` (randomForest's `predictRegTree`).
    LessOrEqual,
}

/// The trees of a model, node by node.
pub trait Forest<R> {
    /// How many trees.
    fn n_trees(&self) -> usize;
    /// How tree `t` routes a row equal to a cut.
    fn rule(&self, t: usize) -> CutRule;
    /// Node `i` of tree `t`, if there is one.
    fn node(&self, t: usize, i: usize) -> Option<Node<R>>;
}

/// The trees of a model as one slice of nodes per tree.
impl<R: Copy, T: AsRef<[Node<R>]>> Forest<R> for (CutRule, &[T]) {
    fn n_trees(&self) -> usize {
        self.1.len()
    }
    fn rule(&self, _: usize) -> CutRule {
        self.0
    }
    fn node(&self, t: usize, i: usize) -> Option<Node<R>> {
        self.1.get(t)?.as_ref().get(i).copied()
    }
}

/// The value of the leaf row `x` falls into in tree `t`. Errors: a child index out of range or
/// not after its parent, or a split on an input `x` does not have.
#[inline]
pub fn tree<R: Real, F: Forest<R> + ?Sized>(f: &F, t: usize, x: &[R]) -> Result<R, InferError> {
    const BAD: InferError = InferError::Malformed { what: "tree node links" };
    let rule = f.rule(t);
    let mut i = 0usize;
    loop {
        let node = f.node(t, i).ok_or(BAD)?;
        if node.left == 0 && node.right == 0 {
            return Ok(node.value);
        }
        let v = *x.get(node.feature as usize).ok_or(BAD)?;
        let left = match rule {
            CutRule::Less => v < node.threshold,
            CutRule::LessOrEqual => v <= node.threshold,
        };
        let next = if left { node.left } else { node.right } as usize;
        if next <= i {
            return Err(BAD);
        }
        i = next;
    }
}

/// GBM: `init` plus each tree's leaf, in order (R gbm's `predict.gbm` with every tree), for
/// `n_inputs` inputs `x`.
pub fn gbm<R: Real, F: Forest<R> + ?Sized>(f: &F, init: R, n_inputs: usize, x: &[R]) -> Result<R, InferError> {
    check_inputs(x, n_inputs)?;
    let mut s = init;
    for t in 0..f.n_trees() {
        s += tree(f, t, x)?;
    }
    Ok(s)
}

/// RF: the mean of the trees' leaves (randomForest's `predict`), for `n_inputs` inputs `x`.
pub fn rf<R: Real, F: Forest<R> + ?Sized>(f: &F, n_inputs: usize, x: &[R]) -> Result<R, InferError> {
    check_inputs(x, n_inputs)?;
    if f.n_trees() == 0 {
        return Err(InferError::Malformed { what: "a forest without trees" });
    }
    let mut s = R::ZERO;
    for t in 0..f.n_trees() {
        s += tree(f, t, x)?;
    }
    Ok(s / R::of_usize(f.n_trees()))
}

/// The min-max scaling of inputs `x` into `out`: `(x - min) / (max - min)`, 0 where a column is
/// constant (the library's scaler). Errors: lengths that do not match.
pub fn min_max<R: Real, P: Params<R> + ?Sized>(min: &P, max: &P, x: &[R], out: &mut [R]) -> Result<(), InferError> {
    let n = min.len();
    if max.len() != n || out.len() != n {
        return Err(InferError::Malformed { what: "scaler columns" });
    }
    if x.len() != n {
        return Err(InferError::Inputs { expected: n, got: x.len() });
    }
    for (j, (o, &v)) in out.iter_mut().zip(x).enumerate() {
        let (lo, hi) = (min.at(j), max.at(j));
        let range = hi - lo;
        *o = if range > R::ZERO { (v - lo) / range } else { R::ZERO };
    }
    Ok(())
}
