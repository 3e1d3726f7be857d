//! The exact regression-tree core shared by [`gbm`](super::gbm) (R `gbm` 2.1.8, METHOD.md §5)
//! and [`rf`](super::rf) (R `randomForest` 4.7, METHOD.md §5).
//!
//! A node holding rows `R` with weights `w_i` and responses `z_i` (GBM: residuals; RF: the
//! target) is split on one input at a cut `c`, left `L = {x < c}` (gbm) or `{x <= c}`
//! (randomForest), right `R \ L`, choosing the cut with the largest squared-error reduction
//!
//! ```text
//! gain = wL * wR * (sL/wL - sR/wR)^2 / (wL + wR),   sL = sum_L w_i z_i,  wL = sum_L w_i
//! ```
//!
//! which is gbm's `CNode::Improvement` (and, rearranged, randomForest's
//! `suml^2/npopl + sumr^2/npopr - sum^2/n`). Every midpoint `(a + b) / 2` between two consecutive
//! distinct values `a < b` of the input *among the node's rows* is a candidate: the search is
//! exact, not binned.
//!
//! # How the search is exact and fast
//! Once per fit every input is presorted (stable, so equal values keep row order as R's
//! `order()` does) and each value replaced by its rank among the input's distinct values. A tree
//! keeps, for every input, the node's rows in that sorted order as one contiguous segment (all
//! inputs share the same segment bounds); a split moves each input's segment, stably
//! partitioned, into the other of two buffers. A node's search is one pass per input over its
//! segment, accumulating `sL, wL` by addition and `sR, wR` by subtraction from the node's
//! totals, in sorted order: exactly the running sums of gbm's `CNodeSearch::IncorporateObs`.
//!
//! That pass evaluates the division-free proxy `q = sL^2/wL + sR^2/wR` (reciprocals from a
//! table), four inputs in lockstep (eight, as two groups of four, with AVX2), branch-free (on
//! x86_64 two inputs per SSE2 register, the same IEEE operations in the same order, so
//! bit-identical to the portable pass). The x86-64 kernels live in their own module, `x86`,
//! with what each relies on and costs on Intel and AMD; [`crate::cpu`] chooses them at run
//! time, and `SLIPSENSE_PORTABLE=1` runs the portable code an AArch64 build runs. Since
//! `gain = q - (sL + sR)^2/(wL + wR)` and `sL + sR` is the node total up to rounding, only cuts
//! whose proxy is within `tol = 64 eps (Q + |S| A + n eps A^2)` of the largest proxy `Q` (`S`,
//! `A`: sum and sum of absolute values of `w z` in the node) can carry gbm's largest gain; those
//! cuts (nearly always of a single input) are re-scanned with gbm's own formula and tie rule. The
//! chosen split is therefore gbm's, with gbm's rounding.
//!
//! # How the work is laid out
//! - Entries are packed in 4 bytes (16-bit row and rank, [`Narrow`]) up to 65536 rows, else in 8
//!   ([`Wide`]): the arrays a tree streams through are half as large. With [`Narrow`] the per-row
//!   arrays have a slot for every 16-bit row, so the x86_64 passes index them unchecked, and
//!   the partition moves eight entries per step (AVX2, same output as the scalar one).
//! - The presorted order is the root's segment for every tree without bagging (it is never
//!   copied); the two buffers are allocated once per fit, as are the per-input proxy arrays.
//! - Splitting a node and searching its two children is one step, eight inputs at a time: a
//!   block is partitioned and, while its rows are in cache, scanned for both children. A gbm
//!   tree of 3 splits therefore costs three passes over its rows per input (root search;
//!   partition + children's search; the chosen child's partition + its children's search),
//!   and the last split costs nothing (only the split input's array is needed for the leaves).
//! - Inputs are spread over rayon's pool for large nodes, one contiguous group of 8-blocks per
//!   thread, so a tree level is one fork-join; below 40 000 entries (node rows x inputs) a
//!   node runs on one thread, where spreading would cost more than it saves. Every input's proxy
//!   is computed by the same operations whatever the grouping and the reduction runs in input
//!   order, so the thread count never changes a fit.

//! # Tie rules
//! Within an input the lowest cut wins a tie, across inputs the first searched (gbm: lowest input
//! index; rf: first drawn), across a gbm tree's terminal nodes the lowest gbm node slot (the left
//! child keeps its parent's slot, the right child takes the next new one). A split must have a
//! gain `> 0`. R randomForest breaks exact ties at random; with continuous inputs they have
//! probability zero, and we keep the first instead (deterministic).
//!
//! # Growth
//! - `grow_best_first`: gbm's `CCARTTree::grow`: up to `splits` splits, each time splitting the
//!   terminal node with the largest gain; every child must keep `>= min_child` rows.
//! - `grow_fifo`: randomForest's `regTree`: nodes are split in creation order, each on the best
//!   of `mtry` inputs drawn without replacement; a child with `<= nodesize` rows is terminal; a
//!   node with no split of positive gain is terminal.
//!
//! Fitted trees are a flat array of [`Node`]s (serde: `[feature, threshold, left, right, value]`).
//!
//! ## References
//! - G. Ridgeway et al., R package `gbm` 2.1.8: `src/tree.cpp`, `src/node_search.cpp`, `src/node.h`.
//! - A. Liaw, M. Wiener, R package `randomForest` 4.7: `src/regTree.c`.

use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use slipsense_core::infer;

use super::{check_value, LearnError, Matrix, ModelFault};

pub mod binned;
#[cfg(target_arch = "x86_64")]
mod x86;

/// One node of a fitted tree. A leaf has `left == right == 0` (no node points back to the root).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "NodeTuple", into = "NodeTuple")]
pub struct Node {
    /// The input (column) the node splits on; 0 for a leaf.
    pub feature: u32,
    /// The cut; a row goes left when its input is below it (see [`CutRule`]); 0 for a leaf.
    pub threshold: f64,
    /// Index of the left child in the tree's node array; 0 for a leaf.
    pub left: u32,
    /// Index of the right child; 0 for a leaf.
    pub right: u32,
    /// The node's value: a leaf's prediction (GBM: shrinkage times the mean residual; RF: the
    /// mean target of its bootstrap rows). Kept for inner nodes too (their mean before the split).
    pub value: f64,
}

type NodeTuple = (u32, f64, u32, u32, f64);

impl From<NodeTuple> for Node {
    fn from(t: NodeTuple) -> Node {
        Node { feature: t.0, threshold: t.1, left: t.2, right: t.3, value: t.4 }
    }
}

impl From<Node> for NodeTuple {
    fn from(n: Node) -> NodeTuple {
        (n.feature, n.threshold, n.left, n.right, n.value)
    }
}

impl Node {
    /// True for a leaf.
    pub fn is_leaf(&self) -> bool {
        self.left == 0 && self.right == 0
    }

    fn leaf(value: f64) -> Node {
        Node { feature: 0, threshold: 0.0, left: 0, right: 0, value }
    }
}

/// Which side a row whose input equals the cut goes to (only test rows can: cuts are midpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CutRule {
    /// Left when `x < threshold` (gbm's `CNodeContinuous::WhichNode`).
    Less,
    /// Left when `x <= threshold` (randomForest's `predictRegTree`).
    LessOrEqual,
}

/// The trees of a model as the core walks them ([`slipsense_core::infer::Forest`]): the walk is
/// the core's, one definition for the library and a sensor.
pub(crate) struct Trees<'a>(pub(crate) &'a [Tree]);

impl infer::Forest<f64> for Trees<'_> {
    fn n_trees(&self) -> usize {
        self.0.len()
    }

    fn rule(&self, t: usize) -> infer::CutRule {
        match self.0.get(t).map(|t| t.rule) {
            Some(CutRule::LessOrEqual) => infer::CutRule::LessOrEqual,
            _ => infer::CutRule::Less,
        }
    }

    #[inline]
    fn node(&self, t: usize, i: usize) -> Option<infer::Node<f64>> {
        let n = self.0.get(t)?.nodes.get(i)?;
        Some(infer::Node { feature: n.feature, threshold: n.threshold, left: n.left, right: n.right, value: n.value })
    }
}

/// A fitted regression tree: a flat node array, root at index 0, children after their parent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    /// How a row equal to a cut is routed.
    pub rule: CutRule,
    /// The nodes, root first.
    pub nodes: Vec<Node>,
}

impl Tree {
    /// The value of the leaf row `x` falls into; `None` if the tree is malformed (a child index
    /// out of range or not after its parent) or `x` lacks a split input.
    pub fn predict_row(&self, x: &[f64]) -> Option<f64> {
        infer::tree(&Trees(std::slice::from_ref(self)), 0, x).ok()
    }

    /// Number of leaves.
    pub fn n_leaves(&self) -> usize {
        self.nodes.iter().filter(|n| n.is_leaf()).count()
    }

    /// An error unless the tree can be walked and gives sane values, for a loaded model: at
    /// least one node, every child index inside the array and after its parent (so there is no
    /// cycle and every walk ends), every split input below `n_features`, every cut finite and
    /// every node value finite and within `bound` ([`super::model::value_bound`]). The fault's
    /// place is `node I`.
    pub fn validate(&self, n_features: usize, bound: f64) -> Result<(), ModelFault> {
        if self.nodes.is_empty() {
            return Err(ModelFault::new("", "no nodes"));
        }
        let len = self.nodes.len();
        for (i, n) in self.nodes.iter().enumerate() {
            let place = || format!("node {i}");
            check_value(place(), "value", n.value, bound)?;
            if n.is_leaf() {
                continue;
            }
            for (side, c) in [("left", n.left), ("right", n.right)] {
                let c = c as usize;
                if c >= len {
                    return Err(ModelFault::new(place(), format!("{side} child {c} out of range (0..{len})")));
                }
                if c <= i {
                    return Err(ModelFault::new(place(), format!("{side} child {c} not after its parent (a cycle)")));
                }
            }
            if n.feature as usize >= n_features {
                return Err(ModelFault::new(
                    place(),
                    format!("split input {} out of range ({n_features} inputs)", n.feature),
                ));
            }
            if !n.threshold.is_finite() {
                return Err(ModelFault::new(place(), format!("cut {} is not finite", crate::util::Num(n.threshold))));
            }
        }
        Ok(())
    }
}

/// Inputs presorted once per fit: for each input the rows in ascending order (stable) with the
/// rank of each value among the input's distinct values, and those distinct values.
#[derive(Debug, Clone)]
pub(crate) struct Presorted<E: Packed = Wide> {
    n_rows: usize,
    n_features: usize,
    /// `n_features * n_rows` entries, input `f` at `f * n_rows ..`.
    sorted: Vec<E>,
    /// Distinct sorted values per input.
    uniq: Vec<Vec<f64>>,
    /// `inv[k] = 1/k` for `k` in `1..=n_rows` (`inv[0] = 0`).
    inv: Vec<f64>,
}

/// A row in an input's sorted order with the rank of its value, packed in one word so that a
/// scan or a partition moves it with one load/store: [`Wide`] for any row count, [`Narrow`]
/// (half the memory traffic) up to 65536 rows.
pub(crate) trait Packed: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// The most rows (and so distinct values per input) the packing holds.
    const MAX_ROWS: usize;
    /// Pack a row and its rank (both below [`Packed::MAX_ROWS`]).
    fn new(row: u32, rank: u32) -> Self;
    /// The row.
    fn row(self) -> usize;
    /// The rank of the row's value among the input's distinct values.
    fn rank(self) -> u32;
    /// Every [`Packed::row`] is below this, whatever the entry's bits: a per-row array at least
    /// this long can be indexed by any entry without a check.
    const ROW_LIMIT: usize;
    /// Stable partition of `src` into `dst`: rows marked in `goes_left` first (there are
    /// `n_left`). [`part_into`]; [`Narrow`] has a SIMD version.
    #[inline]
    fn part_into(src: &[Self], dst: &mut [Self], goes_left: &[u8], n_left: usize) {
        part_into(src, dst, goes_left, n_left);
    }
}

/// Row in the low 32 bits, rank in the high 32.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Wide(u64);

impl Packed for Wide {
    const MAX_ROWS: usize = u32::MAX as usize / 2;
    const ROW_LIMIT: usize = usize::MAX;

    fn new(row: u32, rank: u32) -> Wide {
        Wide(u64::from(row) | (u64::from(rank) << 32))
    }

    #[inline(always)]
    fn row(self) -> usize {
        (self.0 as u32) as usize
    }

    #[inline(always)]
    fn rank(self) -> u32 {
        (self.0 >> 32) as u32
    }
}

/// Row in the low 16 bits, rank in the high 16.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[repr(transparent)] // the SIMD partition reads and writes it as u32
pub(crate) struct Narrow(u32);

impl Packed for Narrow {
    const MAX_ROWS: usize = 1 << 16;
    const ROW_LIMIT: usize = 1 << 16;

    #[inline]
    fn part_into(src: &[Narrow], dst: &mut [Narrow], goes_left: &[u8], n_left: usize) {
        #[cfg(target_arch = "x86_64")]
        if goes_left.len() >= Self::ROW_LIMIT && crate::cpu::dispatch().avx2 {
            // SAFETY: the CPU has AVX2 and POPCNT (`Dispatch::avx2`); `goes_left` covers every
            // 16-bit row.
            unsafe { x86::part_into_narrow_avx2(src, dst, goes_left, n_left) };
            return;
        }
        part_into(src, dst, goes_left, n_left);
    }

    fn new(row: u32, rank: u32) -> Narrow {
        Narrow((row & 0xffff) | (rank << 16))
    }

    #[inline(always)]
    fn row(self) -> usize {
        (self.0 & 0xffff) as usize
    }

    #[inline(always)]
    fn rank(self) -> u32 {
        self.0 >> 16
    }
}

impl<E: Packed> Presorted<E> {
    /// Presort the columns of `x` (finite, checked by the caller).
    pub(crate) fn new(x: &Matrix) -> Result<Presorted<E>, LearnError> {
        let (n, p) = (x.n_rows(), x.n_cols());
        if n == 0 || p == 0 {
            return Err(LearnError::Empty);
        }
        if n > E::MAX_ROWS {
            return Err(LearnError::TooFewRows {
                what: format!("{n} rows is more than the tree core's limit of {}", E::MAX_ROWS),
            });
        }
        let data = x.as_slice();
        let mut cols = vec![0.0; n * p];
        for i in 0..n {
            for f in 0..p {
                cols[f * n + i] = data[i * p + f];
            }
        }
        let mut sorted = Vec::with_capacity(n * p);
        let mut uniq = Vec::with_capacity(p);
        let mut idx: Vec<u32> = Vec::with_capacity(n);
        for f in 0..p {
            let col = &cols[f * n..(f + 1) * n];
            idx.clear();
            idx.extend(0..n as u32);
            // Stable: equal values keep row order, as R's order() does.
            idx.sort_by(|&a, &b| col[a as usize].partial_cmp(&col[b as usize]).unwrap_or(std::cmp::Ordering::Equal));
            let mut u: Vec<f64> = Vec::new();
            for &r in &idx {
                let v = col[r as usize];
                if u.last() != Some(&v) {
                    u.push(v);
                }
                sorted.push(E::new(r, (u.len() - 1) as u32));
            }
            uniq.push(u);
        }
        let inv = (0..=n).map(|k| if k == 0 { 0.0 } else { 1.0 / k as f64 }).collect();
        Ok(Presorted { n_rows: n, n_features: p, sorted, uniq, inv })
    }
}

/// The best split of one node found so far.
#[derive(Debug, Clone, Copy)]
struct Split {
    gain: f64,
    feature: usize,
    /// Rows `0..pos` of the segment (in this feature's order) go left.
    pos: usize,
    threshold: f64,
    left: Sums,
    right: Sums,
}

/// Sums over a node's rows: `s = sum w z`, `w = sum w`, `n` rows (entries, without multiplicity).
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    s: f64,
    w: f64,
    n: usize,
}

/// Where a node's rows live: positions `[a, b)` of every input's array in buffer `buf`
/// (0 or 1: the workspace's two buffers; 2: the presorted order itself, for the root of a
/// full unit-weight sample).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Seg {
    a: usize,
    b: usize,
    buf: u8,
}

/// Per-tree working state: each input's sample rows in sorted order, segmented by node, in two
/// buffers (a split moves a node's rows from its buffer to the other, so partitioning needs no
/// scratch copy; the range a node leaves behind is dead, so this never overwrites a live node).
pub(crate) struct Workspace<E: Packed = Wide> {
    /// Two buffers of `n_features * n_in` entries; input `f` at `f * n_in ..`.
    bufs: [Vec<E>; 2],
    n_in: usize,
    /// Per row, whether it goes left in the split being made (`Packed::ROW_LIMIT` slots for
    /// [`Narrow`], else one per row; as for `wz`).
    goes_left: Vec<u8>,
    /// `w_i z_i` per row, then zeros up to `goes_left.len()`.
    wz: Vec<f64>,
    /// `w_i` per row (0 = not in this tree's sample).
    w: Vec<f64>,
    /// Every row in the sample with weight 1 (gbm without bagging): the root is read straight
    /// from the presorted order.
    full_unit: bool,
    /// `0..n_features`: gbm searches every input.
    all_features: Vec<usize>,
    /// Per input, the largest split proxy of the root and of the children of the last
    /// partition (kept across trees: no allocation per tree).
    q_root: Vec<f64>,
    q_left: Vec<f64>,
    q_right: Vec<f64>,
}

impl<E: Packed> Workspace<E> {
    pub(crate) fn new(pre: &Presorted<E>) -> Workspace<E> {
        let n = pre.n_rows;
        // Narrow: a slot for every 16-bit row (576 KB), so the SIMD passes index by row unchecked.
        let slots = if E::ROW_LIMIT <= 1 << 16 { n.max(E::ROW_LIMIT) } else { n };
        Workspace {
            bufs: [vec![E::default(); n * pre.n_features], vec![E::default(); n * pre.n_features]],
            n_in: 0,
            goes_left: vec![0; slots],
            wz: vec![0.0; slots],
            w: vec![0.0; n],
            full_unit: false,
            all_features: (0..pre.n_features).collect(),
            q_root: Vec::with_capacity(pre.n_features),
            q_left: Vec::with_capacity(pre.n_features),
            q_right: Vec::with_capacity(pre.n_features),
        }
    }

    /// Response `z` for the next tree: all rows, weight 1.
    pub(crate) fn set_full(&mut self, z: &[f64]) {
        self.wz[..z.len()].copy_from_slice(z);
        self.w.iter_mut().for_each(|w| *w = 1.0);
        self.n_in = self.w.len();
        self.full_unit = true;
    }

    /// Response `z` and integer weights (row multiplicities; 0 = out of the sample) for the
    /// next tree.
    pub(crate) fn set_weighted(&mut self, z: &[f64], mult: &[u32]) {
        let mut n_in = 0;
        for i in 0..z.len() {
            let w = mult[i] as f64;
            self.w[i] = w;
            self.wz[i] = w * z[i];
            n_in += usize::from(mult[i] > 0);
        }
        self.n_in = n_in;
        self.full_unit = false;
    }

    /// The root segment, filling buffer 0 from the presorted order unless the sample is full.
    fn root(&mut self, pre: &Presorted<E>) -> Seg {
        if self.full_unit {
            return Seg { a: 0, b: pre.n_rows, buf: 2 };
        }
        let (n, n_in) = (pre.n_rows, self.n_in);
        let w = &self.w;
        for f in 0..pre.n_features {
            let src = &pre.sorted[f * n..(f + 1) * n];
            let dst = &mut self.bufs[0][f * n_in..(f + 1) * n_in];
            let mut k = 0;
            for e in src {
                if w[e.row()] > 0.0 {
                    dst[k] = *e;
                    k += 1;
                }
            }
        }
        Seg { a: 0, b: n_in, buf: 0 }
    }

    /// Input `f`'s entries of segment `s`.
    fn entries<'a>(&'a self, pre: &'a Presorted<E>, f: usize, s: Seg) -> &'a [E] {
        match s.buf {
            2 => &pre.sorted[f * pre.n_rows + s.a..f * pre.n_rows + s.b],
            k => &self.bufs[usize::from(k != 0)][f * self.n_in + s.a..f * self.n_in + s.b],
        }
    }
}

/// The split proxy `q = sL^2/wL + sR^2/wR` (= gain + (sL + sR)^2/(wL + wR)), with reciprocals
/// from a table: no division.
#[inline(always)]
fn proxy<const UNIT: bool>(sl: f64, sr: f64, wl: f64, wr: f64, j: usize, len: usize, inv: &[f64]) -> f64 {
    let (il, ir) = if UNIT { (inv[j], inv[len - j]) } else { (inv[wl as usize], inv[wr as usize]) };
    sl * sl * il + sr * sr * ir
}

/// Fast pass: for each of `L` inputs scanned in lockstep, the largest proxy over its cuts,
/// where a position that is not a cut (equal values on both sides) counts as proxy 0 (so the
/// result is `max(0, largest proxy)`, which is all the window of [`best_split`] needs). The
/// running sums are exactly gbm's (`sL` by addition, `sR` by subtraction from the node total,
/// in sorted order). Branch-free.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lockstep lanes share the index
fn pass_proxy<E: Packed, const L: usize, const UNIT: bool>(
    lanes: [&[E]; L],
    wz: &[f64],
    w: &[f64],
    inv: &[f64],
    total: Sums,
    lo: usize,
) -> [f64; L] {
    let len = total.n;
    let hi = len - lo; // the last cut leaves rows 0..hi on the left
    let lanes: [&[E]; L] = lanes.map(|s| &s[..len]);
    // Unit weights index the table by row count, others by total weight (<= n_rows).
    let inv = if UNIT { &inv[..=len] } else { inv };
    let mut best = [0.0f64; L];
    let mut sl = [0.0f64; L];
    let mut sr = [total.s; L];
    let mut wl = [0.0f64; L];
    let mut wr = [total.w; L];
    for j in 0..lo {
        for l in 0..L {
            let r = lanes[l][j].row();
            let v = wz[r];
            sl[l] += v;
            sr[l] -= v;
            if !UNIT {
                wl[l] += w[r];
                wr[l] -= w[r];
            }
        }
    }
    for j in lo..=hi {
        let (il, ir) = (inv[j], inv[len - j]);
        for l in 0..L {
            let e = lanes[l][j];
            let cut = e.rank() != lanes[l][j - 1].rank();
            let q = if UNIT {
                sl[l] * sl[l] * il + sr[l] * sr[l] * ir
            } else {
                proxy::<false>(sl[l], sr[l], wl[l], wr[l], j, len, inv)
            };
            let q = if cut { q } else { 0.0 };
            best[l] = if best[l] > q { best[l] } else { q };
            let r = e.row();
            let v = wz[r];
            sl[l] += v;
            sr[l] -= v;
            if !UNIT {
                wl[l] += w[r];
                wr[l] -= w[r];
            }
        }
    }
    best
}

/// A candidate split of one input: gain, position, left and right sums.
type Cand = (f64, usize, Sums, Sums);

/// Exact pass over one input: gbm's gain `wL*wR*(sL/wL - sR/wR)^2/(wL+wR)` at every valid cut
/// whose proxy is at least `qmin`; the first cut with gain `> floor` that no later cut beats.
#[allow(clippy::too_many_arguments)]
fn pass_exact<E: Packed, const UNIT: bool>(
    es: &[E],
    wz: &[f64],
    w: &[f64],
    inv: &[f64],
    total: Sums,
    lo: usize,
    qmin: f64,
    mut floor: f64,
) -> Option<Cand> {
    let len = total.n;
    let hi = len - lo;
    let (mut sl, mut sr, mut wl, mut wr) = (0.0f64, total.s, 0.0f64, total.w);
    let mut prev = u32::MAX;
    let mut best = None;
    for (j, e) in es[..=hi].iter().enumerate() {
        if j >= lo && e.rank() != prev {
            let (fl, fr) = if UNIT { (j as f64, (len - j) as f64) } else { (wl, wr) };
            if proxy::<UNIT>(sl, sr, fl, fr, j, len, inv) >= qmin {
                // gbm CNode::Improvement with no missing values.
                let d = sl / fl - sr / fr;
                let gain = fl * fr * d * d / (fl + fr);
                if gain > floor {
                    floor = gain;
                    best = Some((gain, j, Sums { s: sl, w: fl, n: j }, Sums { s: sr, w: fr, n: len - j }));
                }
            }
        }
        let r = e.row();
        let v = wz[r];
        sl += v;
        sr -= v;
        if !UNIT {
            wl += w[r];
            wr -= w[r];
        }
        prev = e.rank();
    }
    best
}

/// What a proxy pass over one node reads besides the entries: unit weights or not, `w z` and
/// `w` per row, the reciprocal table, the node's totals and the least rows per child.
#[derive(Clone, Copy)]
struct PassIn<'a> {
    unit: bool,
    wz: &'a [f64],
    w: &'a [f64],
    inv: &'a [f64],
    total: Sums,
    lo: usize,
}

/// The largest proxies of up to eight inputs' entries `lanes[..m]` (each a node's segment), by
/// [`pass_proxy`]; `m` in `1..=8`, lanes past `m` are ignored and give 0. A full block of
/// eight with unit weights runs as two lockstep groups of four where the CPU has AVX2.
fn block_proxy<E: Packed>(lanes: [&[E]; 8], m: usize, pass: PassIn) -> [f64; 8] {
    let PassIn { unit, wz, inv, total, lo, .. } = pass;
    let [a, b, c, d, e, f, g, h] = lanes;
    let mut out = [0.0; 8];
    #[cfg(target_arch = "x86_64")]
    if unit && m == 8 && crate::cpu::dispatch().avx2 {
        let groups = [[a, b, c, d], [e, f, g, h]];
        let q = if wz.len() < E::ROW_LIMIT {
            // SAFETY: the CPU has AVX2, the only feature the function is compiled for.
            unsafe { x86::pass_proxy4_unit_avx2::<E, 2, true>(groups, wz, inv, total, lo) }
        } else {
            // SAFETY: as above.
            unsafe { x86::pass_proxy4_unit_avx2::<E, 2, false>(groups, wz, inv, total, lo) }
        };
        out[..4].copy_from_slice(&q[0]);
        out[4..].copy_from_slice(&q[1]);
        return out;
    }
    out[..4].copy_from_slice(&block_proxy4([a, b, c, d], m.min(4), pass));
    if m > 4 {
        out[4..].copy_from_slice(&block_proxy4([e, f, g, h], m - 4, pass));
    }
    out
}

/// [`block_proxy`] for up to four inputs (`m` in `1..=4`).
fn block_proxy4<E: Packed>(lanes: [&[E]; 4], m: usize, pass: PassIn) -> [f64; 4] {
    let PassIn { unit, wz, w, inv, total, lo } = pass;
    let [e0, e1, e2, e3] = lanes;
    let mut out = [0.0; 4];
    match (m, unit) {
        #[cfg(target_arch = "x86_64")]
        (4, true) if crate::cpu::dispatch().sse2 => {
            // A `wz` with a slot for every possible row (Narrow's workspace) needs no clamp.
            let clamp = wz.len() < E::ROW_LIMIT;
            let lanes = [e0, e1, e2, e3];
            out = match (crate::cpu::dispatch().avx2, clamp) {
                // SAFETY: the CPU has AVX2, the only feature the function is compiled for.
                (true, true) => unsafe { x86::pass_proxy4_unit_avx2::<E, 1, true>([lanes], wz, inv, total, lo)[0] },
                // SAFETY: as above.
                (true, false) => unsafe { x86::pass_proxy4_unit_avx2::<E, 1, false>([lanes], wz, inv, total, lo)[0] },
                (false, true) => x86::pass_proxy4_unit_sse2::<E, true>(lanes, wz, inv, total, lo),
                (false, false) => x86::pass_proxy4_unit_sse2::<E, false>(lanes, wz, inv, total, lo),
            }
        }
        (4, true) => out = pass_proxy::<E, 4, true>([e0, e1, e2, e3], wz, w, inv, total, lo),
        (4, false) => out = pass_proxy::<E, 4, false>([e0, e1, e2, e3], wz, w, inv, total, lo),
        (3, true) => out[..3].copy_from_slice(&pass_proxy::<E, 3, true>([e0, e1, e2], wz, w, inv, total, lo)),
        (3, false) => out[..3].copy_from_slice(&pass_proxy::<E, 3, false>([e0, e1, e2], wz, w, inv, total, lo)),
        (2, true) => out[..2].copy_from_slice(&pass_proxy::<E, 2, true>([e0, e1], wz, w, inv, total, lo)),
        (2, false) => out[..2].copy_from_slice(&pass_proxy::<E, 2, false>([e0, e1], wz, w, inv, total, lo)),
        (1, true) => out[..1].copy_from_slice(&pass_proxy::<E, 1, true>([e0], wz, w, inv, total, lo)),
        (1, false) => out[..1].copy_from_slice(&pass_proxy::<E, 1, false>([e0], wz, w, inv, total, lo)),
        _ => {}
    }
    out
}

/// Inputs searched (and partitioned) together: [`block_proxy`]'s width.
const BLOCK: usize = 8;

/// Whether a node of `len` rows can be split at all with `>= lo` rows per child.
fn splittable(len: usize, lo: usize) -> bool {
    len >= 2 * lo
}

/// The best split of segment `seg` over `features` (searched in that order), exactly as gbm's
/// `CNodeSearch` chooses it: the largest gain `> 0`, ties to the first input, then the first cut.
/// The proxy pass ([`block_proxy`], eight inputs at a time) runs here; [`choose_split`] does
/// the rest.
#[allow(clippy::too_many_arguments)]
fn best_split<E: Packed>(
    pre: &Presorted<E>,
    ws: &Workspace<E>,
    features: &[usize],
    seg: Seg,
    total: Sums,
    min_child: usize,
    parallel: bool,
    qs: &mut Vec<f64>,
) -> Option<Split> {
    let lo = min_child.max(1);
    if features.is_empty() || !splittable(seg.b - seg.a, lo) {
        return None;
    }
    let (wz, w, inv, unit) = (&ws.wz[..], &ws.w[..], &pre.inv[..], ws.full_unit);
    let block = |fs: &[usize], out: &mut [f64]| {
        let e = |k: usize| fs.get(k).map_or(&[][..], |&f| ws.entries(pre, f, seg));
        let lanes = [e(0), e(1), e(2), e(3), e(4), e(5), e(6), e(7)];
        let q = block_proxy(lanes, fs.len(), PassIn { unit, wz, w, inv, total, lo });
        out.copy_from_slice(&q[..fs.len()]);
    };
    qs.clear();
    qs.resize(features.len(), 0.0);
    if parallel {
        // One contiguous group of whole blocks per thread: few, large tasks.
        let group = features.len().div_ceil(BLOCK * rayon::current_num_threads()).max(1) * BLOCK;
        features.par_chunks(group).zip(qs.par_chunks_mut(group)).for_each(|(g, q)| {
            g.chunks(BLOCK).zip(q.chunks_mut(BLOCK)).for_each(|(fs, out)| block(fs, out));
        });
    } else {
        features.chunks(BLOCK).zip(qs.chunks_mut(BLOCK)).for_each(|(fs, out)| block(fs, out));
    }
    choose_split(pre, ws, features, seg, total, lo, qs)
}

/// gbm's split from the proxy maxima `qs` (one per entry of `features`) of segment `seg`.
///
/// The proxy and gbm's gain differ by `(sL + sR)^2/n`, constant up to rounding, so only cuts
/// with proxy `>= Q - tol` (`Q` the largest proxy) can be gbm's choice, where
/// `tol = 64 eps (Q + |S| A + n eps A^2)`, `A = sum|wz|`, bounds the rounding of both formulas
/// and of the running sums. Those cuts (usually of one input) are re-scanned with gbm's
/// formula and tie rule.
fn choose_split<E: Packed>(
    pre: &Presorted<E>,
    ws: &Workspace<E>,
    features: &[usize],
    seg: Seg,
    total: Sums,
    lo: usize,
    qs: &[f64],
) -> Option<Split> {
    let len = seg.b - seg.a;
    let (wz, w, inv) = (&ws.wz[..], &ws.w[..], &pre.inv[..]);
    let big_q = qs.iter().copied().fold(0.0, f64::max);
    let abs_sum: f64 = ws.entries(pre, *features.first()?, seg).iter().map(|e| wz[e.row()].abs()).sum();
    let eps = f64::EPSILON;
    let tol = 64.0 * eps * (big_q.abs() + total.s.abs() * abs_sum + len as f64 * eps * abs_sum * abs_sum);
    let qmin = big_q - tol;
    let mut floor = 0.0;
    let mut best: Option<(usize, Cand)> = None;
    for (&f, &q) in features.iter().zip(qs) {
        if q >= qmin {
            let es = ws.entries(pre, f, seg);
            let c = if ws.full_unit {
                pass_exact::<E, true>(es, wz, w, inv, total, lo, qmin, floor)
            } else {
                pass_exact::<E, false>(es, wz, w, inv, total, lo, qmin, floor)
            };
            if let Some(c) = c {
                floor = c.0;
                best = Some((f, c));
            }
        }
    }
    let (f, (gain, pos, left, right)) = best?;
    let es = ws.entries(pre, f, seg);
    let lo_v = pre.uniq[f][es[pos - 1].rank() as usize];
    let hi_v = pre.uniq[f][es[pos].rank() as usize];
    Some(Split { gain, feature: f, pos, threshold: 0.5 * (lo_v + hi_v), left, right })
}

/// Stable partition of `src` into `dst`: rows marked in `goes_left` first (there are `n_left`).
/// Branch-free, one write per entry: a left row goes to the next slot from the front, a right
/// row to the next slot from `n_left` on.
#[inline]
fn part_into<E: Packed>(src: &[E], dst: &mut [E], goes_left: &[u8], n_left: usize) {
    part_tail(src, &mut dst[..src.len()], goes_left, 0, n_left);
}

/// [`part_into`] from the state it has after `l` left and `r - n_left` right rows; `src` and
/// `dst` start there (the SIMD partition finishes with it).
#[inline]
fn part_tail<E: Packed>(src: &[E], dst: &mut [E], goes_left: &[u8], mut l: usize, mut r: usize) {
    let n = dst.len();
    if n == 0 {
        return;
    }
    for &e in src {
        let g = goes_left[e.row()] != 0;
        let at = if g { l } else { r };
        dst[at.min(n - 1)] = e;
        l += usize::from(g);
        r += usize::from(!g);
    }
}

/// Split segment `seg` at `split`: every input's rows move, stably partitioned, to the other
/// buffer. Returns the children's segments.
///
/// With `search = Some(min_child)` (every input a candidate, as in gbm) each group of inputs is
/// searched for both children right after it is partitioned, while its rows are still in cache,
/// and in the same parallel task: the children's proxy maxima, per input, land in
/// `ws.q_left` and `ws.q_right` ([`choose_split`] finishes them; a child that cannot be split
/// gets zeros). So a tree level costs one pass over its rows per input and one fork-join.
fn partition<E: Packed>(
    pre: &Presorted<E>,
    ws: &mut Workspace<E>,
    seg: Seg,
    split: &Split,
    search: Option<usize>,
    parallel: bool,
) -> (Seg, Seg) {
    let f_split = split.feature;
    let mut marks = std::mem::take(&mut ws.goes_left);
    for (k, e) in ws.entries(pre, f_split, seg).iter().enumerate() {
        marks[e.row()] = u8::from(k < split.pos);
    }
    ws.goes_left = marks;
    let (p, n_in) = (pre.n_features, ws.n_in);
    let dst_buf: u8 = if seg.buf == 0 { 1 } else { 0 };
    let Workspace { bufs: [b0, b1], goes_left, wz, w, full_unit, q_left, q_right, .. } = ws;
    let (src, stride, dst): (&[E], usize, &mut Vec<E>) = match seg.buf {
        2 => (&pre.sorted, pre.n_rows, b0),
        0 => (&b0[..], n_in, b1),
        _ => (&b1[..], n_in, b0),
    };
    let (goes_left, wz, w, inv, unit) = (&goes_left[..], &wz[..], &w[..], &pre.inv[..], *full_unit);
    let (a, b, n_left) = (seg.a, seg.b, split.pos);
    let mid = a + n_left;
    q_left.resize(p, 0.0);
    q_right.resize(p, 0.0);
    let lo = search.map(|m| m.max(1));
    let split_l = lo.is_some_and(|lo| splittable(n_left, lo));
    let split_r = lo.is_some_and(|lo| splittable(b - mid, lo));
    // Inputs f0.. (one per n_in-long piece of `chunk`), their proxy maxima into `ql`, `qr`;
    // `BLOCK` inputs at a time, each block searched right after it is partitioned.
    let group_task = |f0: usize, chunk: &mut [E], ql: &mut [f64], qr: &mut [f64]| {
        let blocks = chunk.chunks_mut(BLOCK * n_in).zip(ql.chunks_mut(BLOCK).zip(qr.chunks_mut(BLOCK)));
        for (kb, (block, (ql, qr))) in blocks.enumerate() {
            for (k, d) in block.chunks_mut(n_in).enumerate() {
                let f = f0 + BLOCK * kb + k;
                let s = &src[f * stride + a..f * stride + b];
                let d = &mut d[a..b];
                if f == f_split {
                    d.copy_from_slice(s);
                } else {
                    E::part_into(s, d, goes_left, n_left);
                }
            }
            let Some(lo) = lo else { continue };
            let block = &*block;
            for (out, x, y, t, ok) in [(ql, a, mid, split.left, split_l), (qr, mid, b, split.right, split_r)] {
                let m = out.len();
                if !ok {
                    out.iter_mut().for_each(|q| *q = 0.0);
                    continue;
                }
                let lane = |k: usize| if k < m { &block[k * n_in + x..k * n_in + y] } else { &[][..] };
                let lanes = [lane(0), lane(1), lane(2), lane(3), lane(4), lane(5), lane(6), lane(7)];
                let q = block_proxy(lanes, m, PassIn { unit, wz, w, inv, total: t, lo });
                out.copy_from_slice(&q[..m]);
            }
        }
    };
    if parallel {
        // One contiguous group of whole blocks of inputs per thread: few, large tasks.
        let group = p.div_ceil(rayon::current_num_threads()).div_ceil(BLOCK).max(1) * BLOCK;
        dst[..p * n_in]
            .par_chunks_mut(group * n_in)
            .zip(q_left.par_chunks_mut(group))
            .zip(q_right.par_chunks_mut(group))
            .enumerate()
            .for_each(|(gi, ((chunk, ql), qr))| group_task(gi * group, chunk, ql, qr));
    } else {
        group_task(0, &mut dst[..p * n_in], q_left, q_right);
    }
    (Seg { a, b: mid, buf: dst_buf }, Seg { a: mid, b, buf: dst_buf })
}

/// Whether a node of `len` rows over `n_features` inputs is worth spreading over threads: a
/// step of 40 000 entries takes about 50 us on one thread, enough to pay for a fork-join and
/// the second thread's cold cache (the threshold is a judgement, not a tuned optimum).
fn worth_parallel(len: usize, n_features: usize) -> bool {
    n_features >= 8 && len * n_features >= 40_000 && rayon::current_num_threads() > 1
}

/// Sums over the whole sample of the workspace, in row order (gbm's `dSumZ`, `dTotalW`).
fn root_sums<E: Packed>(ws: &Workspace<E>) -> Sums {
    let mut s = Sums::default();
    for i in 0..ws.w.len() {
        if ws.w[i] > 0.0 {
            s.s += ws.wz[i];
            s.w += ws.w[i];
            s.n += 1;
        }
    }
    s
}

/// A leaf of a tree grown by [`grow_best_first`]: its node index and its rows.
pub(crate) struct Leaf {
    pub(crate) node: usize,
    seg: Seg,
    /// The input whose array of `seg` holds exactly the leaf's rows (after the tree's last
    /// split only the split input's array is partitioned).
    feature: usize,
}

/// gbm's `CCARTTree::grow`: best-first growth with at most `splits` splits and `>= min_child`
/// rows per child, on the response and weights set in `ws`. Node values are the weighted mean
/// response times `scale`. Returns the tree and its leaves (for the in-sample update).
pub(crate) fn grow_best_first<E: Packed>(
    pre: &Presorted<E>,
    ws: &mut Workspace<E>,
    splits: usize,
    min_child: usize,
    scale: f64,
) -> (Tree, Vec<Leaf>) {
    let p = pre.n_features;
    let features = std::mem::take(&mut ws.all_features);
    let mut q_root = std::mem::take(&mut ws.q_root);
    let lo = min_child.max(1);
    let root = ws.root(pre);
    let total = root_sums(ws);
    let mut nodes = vec![Node::leaf(scale * (total.s / total.w))];
    // gbm's terminal-node slots, in slot order: (node index, rows, cached best split, the input
    // whose array lists the rows).
    let root_best = best_split(pre, ws, &features, root, total, min_child, worth_parallel(total.n, p), &mut q_root);
    let mut slots: Vec<(usize, Seg, Option<Split>, usize)> = vec![(0, root, root_best, 0)];
    for depth in 0..splits {
        // Strictly larger gain wins: ties keep the lowest slot.
        let mut pick: Option<(usize, Split)> = None;
        for (i, s) in slots.iter().enumerate() {
            if let Some(sp) = s.2 {
                if sp.gain > pick.map_or(0.0, |p| p.1.gain) {
                    pick = Some((i, sp));
                }
            }
        }
        let Some((i, sp)) = pick else { break };
        let (node, seg) = (slots[i].0, slots[i].1);
        let more = depth + 1 < splits;
        let (ls, rs, lb, rb) = if more {
            let (ls, rs) = partition(pre, ws, seg, &sp, Some(min_child), worth_parallel(seg.b - seg.a, p));
            let choose = |s: Seg, t: Sums, q: &[f64]| {
                if splittable(s.b - s.a, lo) {
                    choose_split(pre, ws, &features, s, t, lo, q)
                } else {
                    None
                }
            };
            (ls, rs, choose(ls, sp.left, &ws.q_left), choose(rs, sp.right, &ws.q_right))
        } else {
            // The last split: no child is searched, so only the leaves' rows are needed, and
            // the split input's array already lists them (left part first).
            let mid = seg.a + sp.pos;
            (Seg { a: seg.a, b: mid, buf: seg.buf }, Seg { a: mid, b: seg.b, buf: seg.buf }, None, None)
        };
        let row_feature = if more { 0 } else { sp.feature };
        let li = nodes.len();
        nodes.push(Node::leaf(scale * (sp.left.s / sp.left.w)));
        nodes.push(Node::leaf(scale * (sp.right.s / sp.right.w)));
        nodes[node] = Node {
            feature: sp.feature as u32,
            threshold: sp.threshold,
            left: li as u32,
            right: (li + 1) as u32,
            value: nodes[node].value,
        };
        slots[i] = (li, ls, lb, row_feature);
        slots.push((li + 1, rs, rb, row_feature));
    }
    ws.all_features = features;
    ws.q_root = q_root;
    let leaves = slots.iter().map(|s| Leaf { node: s.0, seg: s.1, feature: s.3 }).collect();
    (Tree { rule: CutRule::Less, nodes }, leaves)
}

/// The rows (in the sample) of a leaf returned by [`grow_best_first`].
pub(crate) fn leaf_rows<'a, E: Packed>(
    pre: &'a Presorted<E>,
    ws: &'a Workspace<E>,
    leaf: &Leaf,
) -> impl Iterator<Item = usize> + 'a {
    ws.entries(pre, leaf.feature, leaf.seg).iter().map(|e| e.row())
}

/// The `mtry` inputs of a node, into `chosen`, drawn as randomForest's `findBestSplit` draws
/// them: from `0..p` (`p = var_idx.len()`, its scratch), pick `j` uniform in `0..=last`, swap
/// it to the end, `last -= 1`. Both tree growers draw through it, so both draw the same inputs.
pub(crate) fn draw_inputs<R: Rng>(rng: &mut R, mtry: usize, var_idx: &mut [usize], chosen: &mut Vec<usize>) {
    let p = var_idx.len();
    for (i, v) in var_idx.iter_mut().enumerate() {
        *v = i;
    }
    chosen.clear();
    let mut last = p.saturating_sub(1);
    for _ in 0..mtry.min(p) {
        let j = rng.gen_range(0..=last);
        chosen.push(var_idx[j]);
        var_idx.swap(j, last);
        last = last.saturating_sub(1);
    }
}

/// randomForest's `regTree`: nodes split in creation order, each on the best of `mtry` inputs
/// drawn without replacement (R's swap-to-end draw), a child with `<= nodesize` rows (counted
/// with multiplicity) terminal, at most `max_nodes` nodes. Node values are weighted means.
pub(crate) fn grow_fifo<E: Packed, R: Rng>(
    pre: &Presorted<E>,
    ws: &mut Workspace<E>,
    mtry: usize,
    nodesize: usize,
    max_nodes: usize,
    rng: &mut R,
) -> Tree {
    let p = pre.n_features;
    let root = ws.root(pre);
    let total = root_sums(ws);
    let mut nodes = vec![Node::leaf(total.s / total.w)];
    // (rows, sums, to split) per node, in creation order.
    let mut info: Vec<(Seg, Sums, bool)> = vec![(root, total, true)];
    let mut var_idx: Vec<usize> = (0..p).collect();
    let mut chosen: Vec<usize> = Vec::with_capacity(mtry);
    let mut qs = Vec::with_capacity(mtry);
    let mut k = 0;
    while k < info.len() {
        // regTree: stop once the last node created is at index numNodes - 2.
        if nodes.len() + 1 >= max_nodes {
            break;
        }
        let (seg, t, to_split) = info[k];
        if to_split {
            draw_inputs(rng, mtry, &mut var_idx, &mut chosen);
            if let Some(sp) = best_split(pre, ws, &chosen, seg, t, 1, false, &mut qs) {
                let (ls, rs) = partition(pre, ws, seg, &sp, None, false);
                let li = nodes.len();
                nodes.push(Node::leaf(sp.left.s / sp.left.w));
                nodes.push(Node::leaf(sp.right.s / sp.right.w));
                nodes[k] = Node {
                    feature: sp.feature as u32,
                    threshold: sp.threshold,
                    left: li as u32,
                    right: (li + 1) as u32,
                    value: nodes[k].value,
                };
                info.push((ls, sp.left, sp.left.w > nodesize as f64));
                info.push((rs, sp.right, sp.right.w > nodesize as f64));
            }
        }
        k += 1;
    }
    Tree { rule: CutRule::LessOrEqual, nodes }
}

/// The tree kernels' versions timed on `rows` random rows ([`crate::cpu::bench_kernels`]):
/// the proxy pass with unit weights (gbm) and with weights (randomForest's bootstrap), and
/// the partition of 4-byte entries.
#[doc(hidden)]
pub fn bench_kernels(rows: usize, min_s: f64) -> Vec<crate::cpu::KernelTiming> {
    use crate::cpu::{time_call, KernelTiming};
    use rand::SeedableRng;
    use std::hint::black_box;
    let n = rows.clamp(16, Narrow::MAX_ROWS);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let Ok(x) = Matrix::new((0..n * 8).map(|_| rng.gen::<f64>()).collect(), n, 8) else { return Vec::new() };
    let y: Vec<f64> = (0..n).map(|_| rng.gen::<f64>()).collect();
    let mut out = Vec::new();
    let Ok(pre) = Presorted::<Narrow>::new(&x) else { return out };
    let mut ws = Workspace::new(&pre);
    ws.set_full(&y);
    let total = Sums { s: ws.wz[..n].iter().sum(), w: n as f64, n };
    let seg = Seg { a: 0, b: n, buf: 2 };
    let lanes: [&[Narrow]; 8] = std::array::from_fn(|f| ws.entries(&pre, f, seg));
    let four = [lanes[0], lanes[1], lanes[2], lanes[3]];
    let (wz, w, inv) = (&ws.wz[..], &ws.w[..], &pre.inv[..]);
    let entry = "ns per input-row";
    let mut push = |kernel, path, entries: usize, f: &mut dyn FnMut()| {
        let ns = 1e9 * time_call(min_s, f) / entries as f64;
        out.push(KernelTiming { kernel, path, per: entry, ns });
    };
    let unit = "tree proxy pass, unit weights (gbm)";
    push(unit, "portable", 4 * n, &mut || {
        black_box(pass_proxy::<Narrow, 4, true>(black_box(four), wz, w, inv, total, 1));
    });
    #[cfg(target_arch = "x86_64")]
    {
        push(unit, "sse2", 4 * n, &mut || {
            black_box(x86::pass_proxy4_unit_sse2::<Narrow, false>(black_box(four), wz, inv, total, 1));
        });
        if std::is_x86_feature_detected!("avx2") {
            push(unit, "avx2, 4 inputs", 4 * n, &mut || {
                // SAFETY: the CPU has AVX2.
                black_box(unsafe {
                    x86::pass_proxy4_unit_avx2::<Narrow, 1, false>([black_box(four)], wz, inv, total, 1)
                });
            });
            let eight = [four, [lanes[4], lanes[5], lanes[6], lanes[7]]];
            push(unit, "avx2, 2 x 4 inputs", 8 * n, &mut || {
                // SAFETY: the CPU has AVX2.
                black_box(unsafe {
                    x86::pass_proxy4_unit_avx2::<Narrow, 2, false>(black_box(eight), wz, inv, total, 1)
                });
            });
        }
    }
    // a bootstrap draw, as randomForest's: the weights sum to n, the reciprocal table's length
    let mut mult = vec![0u32; n];
    for _ in 0..n {
        mult[rng.gen_range(0..n)] += 1;
    }
    let mut wsw = Workspace::new(&pre);
    wsw.set_weighted(&y, &mult);
    let root = wsw.root(&pre);
    let wl: [&[Narrow]; 4] = std::array::from_fn(|f| wsw.entries(&pre, f, root));
    let wtotal = root_sums(&wsw);
    push("tree proxy pass, weights (randomForest)", "portable (the only one)", 4 * wtotal.n, &mut || {
        black_box(pass_proxy::<Narrow, 4, false>(black_box(wl), &wsw.wz, &wsw.w, inv, wtotal, 1));
    });
    let src = lanes[0];
    let marks: Vec<u8> = (0..Narrow::ROW_LIMIT).map(|_| u8::from(rng.gen::<bool>())).collect();
    let n_left = src.iter().filter(|e| marks[e.row()] != 0).count();
    let mut dst = vec![Narrow::default(); n];
    let part = "tree partition, 4-byte entries";
    push(part, "portable", n, &mut || {
        part_into(black_box(src), &mut dst, &marks, n_left);
        black_box(&dst);
    });
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("popcnt") {
        push(part, "avx2 (permutation table)", n, &mut || {
            // SAFETY: the CPU has AVX2 and POPCNT; `marks` covers every 16-bit row.
            unsafe { x86::part_into_narrow_avx2(black_box(src), &mut dst, &marks, n_left) };
            black_box(&dst);
        });
    }
    out
}

#[cfg(test)]
pub(crate) mod testdata {
    //! The regression fixtures (copied from the shared reference set).
    use crate::learn::Matrix;

    /// `tests/data/<name>`: inputs `x00..` and target `y`.
    pub(crate) fn load(name: &str) -> (Matrix, Vec<f64>) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name);
        let mut rd = csv::Reader::from_path(&path).unwrap();
        let header = rd.headers().unwrap().clone();
        let p = header.len() - 1;
        assert_eq!(&header[p], "y");
        let (mut data, mut y) = (Vec::new(), Vec::new());
        for rec in rd.records() {
            let rec = rec.unwrap();
            for j in 0..p {
                data.push(rec[j].parse::<f64>().unwrap());
            }
            y.push(rec[p].parse::<f64>().unwrap());
        }
        let n = y.len();
        (Matrix::new(data, n, p).unwrap(), y)
    }

    /// `model_references.json`.
    pub(crate) fn references() -> serde_json::Value {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_references.json");
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    /// A JSON array of numbers.
    pub(crate) fn floats(v: &serde_json::Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }
}

#[cfg(test)]
mod tests {
    #[cfg(target_arch = "x86_64")]
    use super::x86::{part_into_narrow_avx2, pass_proxy4_unit_avx2, pass_proxy4_unit_sse2};
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A plain transcription of gbm 2.1.8's tree growth (tree.cpp, node_search.cpp): per node
    /// and input, sort the node's rows by value (stable), then scan with gbm's running sums and
    /// `CNode::Improvement`, keeping strictly larger gains. Returns the tree (values unscaled).
    /// (gain, input, cut, left rows, right rows, left sum, right sum).
    type Found = (f64, usize, f64, Vec<usize>, Vec<usize>, f64, f64);

    fn naive_gbm_tree(x: &Matrix, z: &[f64], splits: usize, min_obs: usize) -> Vec<(usize, f64)> {
        struct N {
            best: Option<Found>,
        }
        let search = |rows: &[usize], init: f64| {
            let mut best: Option<Found> = None;
            let mut best_gain = 0.0;
            for f in 0..x.n_cols() {
                let mut o = rows.to_vec();
                o.sort_by(|&a, &b| x.get(a, f).partial_cmp(&x.get(b, f)).unwrap());
                let (mut sl, mut sr, n) = (0.0, init, o.len());
                for j in 0..n {
                    if j >= min_obs && n - j >= min_obs && x.get(o[j - 1], f) != x.get(o[j], f) {
                        let (wl, wr) = (j as f64, (n - j) as f64);
                        let d = sl / wl - sr / wr;
                        let g = wl * wr * d * d / (wl + wr);
                        if g > best_gain {
                            best_gain = g;
                            let cut = 0.5 * (x.get(o[j - 1], f) + x.get(o[j], f));
                            best = Some((g, f, cut, o[..j].to_vec(), o[j..].to_vec(), sl, sr));
                        }
                    }
                    sl += z[o[j]];
                    sr -= z[o[j]];
                }
            }
            best
        };
        let all: Vec<usize> = (0..x.n_rows()).collect();
        let s: f64 = z.iter().sum();
        let mut slots = vec![N { best: search(&all, s) }];
        let mut splits_done = Vec::new();
        for _ in 0..splits {
            let mut pick = None;
            let mut g0 = 0.0;
            for (i, n) in slots.iter().enumerate() {
                if let Some(b) = &n.best {
                    if b.0 > g0 {
                        g0 = b.0;
                        pick = Some(i);
                    }
                }
            }
            let Some(i) = pick else { break };
            let (_, f, cut, l, r, sl, sr) = slots[i].best.take().unwrap();
            splits_done.push((f, cut));
            slots[i] = N { best: search(&l, sl) };
            slots.push(N { best: search(&r, sr) });
        }
        splits_done
    }

    fn data_with_ties(n: usize, p: usize, levels: u32, seed: u64) -> (Matrix, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut d = Vec::with_capacity(n * p);
        let mut y = Vec::with_capacity(n);
        for _ in 0..n {
            let row: Vec<f64> = (0..p).map(|_| f64::from(rng.gen_range(0..levels)) / f64::from(levels)).collect();
            y.push((3.0 * row[0]).sin() + row[1] * row[2] + 0.1 * rng.gen::<f64>());
            d.extend(row);
        }
        // Column 3 duplicates column 1: their gains tie exactly, and gbm keeps column 1.
        for i in 0..n {
            d[i * p + 3] = d[i * p + 1];
        }
        (Matrix::new(d, n, p).unwrap(), y)
    }

    /// The fast search (proxy pass, window, exact re-scan, partitions) chooses exactly the splits
    /// of the plain gbm transcription, on inputs with many tied values and a duplicated column.
    #[test]
    fn best_first_equals_plain_gbm_search() {
        for (seed, levels, min_obs) in [(1u64, 7u32, 10usize), (2, 30, 5), (3, 1000, 1), (4, 3, 20)] {
            let (x, y) = data_with_ties(300, 9, levels, seed);
            let pre: Presorted = Presorted::new(&x).unwrap();
            let mut ws = Workspace::new(&pre);
            let mean = y.iter().sum::<f64>() / y.len() as f64;
            let z: Vec<f64> = y.iter().map(|v| v - mean).collect();
            ws.set_full(&z);
            let (tree, leaves) = grow_best_first(&pre, &mut ws, 5, min_obs, 1.0);
            let want = naive_gbm_tree(&x, &z, 5, min_obs);
            let got: Vec<(usize, f64)> =
                tree.nodes.iter().filter(|n| !n.is_leaf()).map(|n| (n.feature as usize, n.threshold)).collect();
            let mut got_sorted = got.clone();
            let mut want_sorted = want.clone();
            got_sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
            want_sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
            // Same splits (the node array is in node-creation order, not split order).
            assert_eq!(got_sorted, want_sorted, "seed {seed}");
            assert!(!got.iter().any(|s| s.0 == 3), "the duplicate column never wins a tie");
            // Leaves hold every row once, each at least min_obs rows.
            let mut seen = vec![0; x.n_rows()];
            for l in &leaves {
                let rows: Vec<usize> = leaf_rows(&pre, &ws, l).collect();
                assert!(rows.len() >= min_obs);
                for r in rows {
                    seen[r] += 1;
                    assert_eq!(tree.predict_row(x.row(r)), Some(tree.nodes[l.node].value));
                }
            }
            assert!(seen.iter().all(|&k| k == 1));
        }
    }

    /// The x86_64 proxy passes (SSE2, AVX2) give the portable pass's bits, with ties (not
    /// cuts) and at every `lo`.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn proxy_kernels_give_the_portable_bits() {
        let (x, y) = data_with_ties(257, 4, 9, 5);
        let pre: Presorted<Narrow> = Presorted::new(&x).unwrap();
        let mut ws = Workspace::new(&pre);
        ws.set_full(&y);
        let n = x.n_rows();
        assert_eq!(ws.wz.len(), Narrow::ROW_LIMIT, "a slot for every 16-bit row");
        let total = Sums { s: ws.wz[..n].iter().sum(), w: n as f64, n };
        let seg = Seg { a: 0, b: n, buf: 2 };
        let lanes = [0, 1, 2, 3].map(|f| ws.entries(&pre, f, seg));
        for lo in [1, 2, 10, 128] {
            let want = pass_proxy::<Narrow, 4, true>(lanes, &ws.wz, &ws.w, &pre.inv, total, lo);
            // (at lo = 128 only two positions remain, where the 9-level inputs have no cut)
            assert!(lo == 128 || want.iter().all(|q| *q > 0.0), "lo {lo}: {want:?}");
            let sse2 = pass_proxy4_unit_sse2::<_, true>(lanes, &ws.wz, &pre.inv, total, lo);
            assert_eq!(sse2.map(f64::to_bits), want.map(f64::to_bits), "sse2, lo {lo}");
            let sse2 = pass_proxy4_unit_sse2::<_, false>(lanes, &ws.wz, &pre.inv, total, lo);
            assert_eq!(sse2.map(f64::to_bits), want.map(f64::to_bits), "sse2 unclamped, lo {lo}");
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2.
                let avx2 = unsafe { pass_proxy4_unit_avx2::<_, 1, true>([lanes], &ws.wz, &pre.inv, total, lo)[0] };
                assert_eq!(avx2.map(f64::to_bits), want.map(f64::to_bits), "avx2, lo {lo}");
                // SAFETY: the CPU has AVX2.
                let avx2 = unsafe { pass_proxy4_unit_avx2::<_, 1, false>([lanes], &ws.wz, &pre.inv, total, lo)[0] };
                assert_eq!(avx2.map(f64::to_bits), want.map(f64::to_bits), "avx2 unclamped, lo {lo}");
                // Two groups in lockstep: each its own bits (the second group reversed).
                let rev = [lanes[3], lanes[2], lanes[1], lanes[0]];
                // SAFETY: the CPU has AVX2.
                let two = unsafe { pass_proxy4_unit_avx2::<_, 2, false>([lanes, rev], &ws.wz, &pre.inv, total, lo) };
                assert_eq!(two[0].map(f64::to_bits), want.map(f64::to_bits), "avx2 x2, lo {lo}");
                let mut back = want;
                back.reverse();
                assert_eq!(two[1].map(f64::to_bits), back.map(f64::to_bits), "avx2 x2 reversed, lo {lo}");
                let eight = [lanes[0], lanes[1], lanes[2], lanes[3], rev[0], rev[1], rev[2], rev[3]];
                let pass = PassIn { unit: true, wz: &ws.wz, w: &ws.w, inv: &pre.inv, total, lo };
                let all = block_proxy(eight, 8, pass);
                assert_eq!(all[..4], want[..], "block of eight, lo {lo}");
                assert_eq!(all[4..], back[..], "block of eight, lo {lo}");
            }
        }
    }

    /// The SIMD partition of 4-byte entries writes exactly what the scalar one does, for every
    /// length around the 8-entry steps and splits from all-left to all-right.
    #[test]
    fn narrow_partition_equals_the_scalar_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut marks = vec![0u8; Narrow::ROW_LIMIT];
        for n in (0..40).chain([100, 257, 1553]) {
            for trial in 0..6 {
                // Rows: a random subset of 0..65536 in random order (a node's rows in one input's order).
                let rows: Vec<u32> = (0..n).map(|_| rng.gen_range(0..1u32 << 16)).collect();
                let p_left = [0.0, 1.0, 0.5, 0.1, 0.9, 0.3][trial];
                for &r in &rows {
                    marks[r as usize] = 0;
                }
                for &r in &rows {
                    marks[r as usize] |= u8::from(rng.gen::<f64>() < p_left);
                }
                // A row listed twice counts on its side twice, as the tree never does; n_left
                // counts what the scalar partition sees.
                let n_left = rows.iter().filter(|&&r| marks[r as usize] != 0).count();
                let src: Vec<Narrow> =
                    rows.iter().enumerate().map(|(k, &r)| Narrow::new(r, k as u32 & 0xffff)).collect();
                let mut want = vec![Narrow::default(); n + 3];
                let mut got = vec![Narrow::default(); n + 3];
                part_into(&src, &mut want, &marks, n_left);
                <Narrow as Packed>::part_into(&src, &mut got, &marks, n_left);
                assert_eq!(got, want, "n {n}, trial {trial}");
                // Marks that disagree with n_left stay inside the destination.
                <Narrow as Packed>::part_into(&src, &mut got, &marks, n_left / 2);
                assert!(got[n..].iter().all(|e| *e == Narrow::default()));
                // The AVX2 kernel itself, whatever the dispatch (SLIPSENSE_PORTABLE may be set).
                #[cfg(target_arch = "x86_64")]
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("popcnt") {
                    let mut got = vec![Narrow::default(); n + 3];
                    // SAFETY: the CPU has AVX2 and POPCNT; `marks` covers every 16-bit row.
                    unsafe { part_into_narrow_avx2(&src, &mut got, &marks, n_left) };
                    assert_eq!(got, want, "avx2, n {n}, trial {trial}");
                    // SAFETY: as above.
                    unsafe { part_into_narrow_avx2(&src, &mut got, &marks, n_left / 2) };
                    assert!(got[n..].iter().all(|e| *e == Narrow::default()), "avx2, n {n}, trial {trial}");
                }
            }
        }
    }

    #[test]
    fn serde_is_a_flat_array_and_round_trips() {
        let t = Tree {
            rule: CutRule::Less,
            nodes: vec![
                Node { feature: 2, threshold: 0.5, left: 1, right: 2, value: 0.1 },
                Node::leaf(-1.0),
                Node::leaf(1.0),
            ],
        };
        let s = serde_json::to_string(&t).unwrap();
        assert_eq!(s, r#"{"rule":"less","nodes":[[2,0.5,1,2,0.1],[0,0.0,0,0,-1.0],[0,0.0,0,0,1.0]]}"#);
        assert_eq!(serde_json::from_str::<Tree>(&s).unwrap(), t);
        assert_eq!(t.predict_row(&[0.0, 0.0, 0.4]), Some(-1.0));
        assert_eq!(t.predict_row(&[0.0, 0.0, 0.5]), Some(1.0), "gbm: x == cut goes right");
        let t2 = Tree { rule: CutRule::LessOrEqual, ..t.clone() };
        assert_eq!(t2.predict_row(&[0.0, 0.0, 0.5]), Some(-1.0), "randomForest: x == cut goes left");
        assert_eq!(t.predict_row(&[0.0]), None, "row too short");
        assert!(t.validate(3, 10.0).is_ok());
        assert_eq!(t.validate(2, 10.0).unwrap_err().to_string(), "node 0: split input 2 out of range (2 inputs)");
        assert_eq!(t.validate(3, 0.5).unwrap_err().to_string(), "node 1: value -1e0 beyond the bound +-5e-1");
    }

    #[test]
    fn malformed_tree_is_an_error_not_a_loop() {
        let t = Tree {
            rule: CutRule::Less,
            nodes: vec![Node { feature: 0, threshold: 0.5, left: 0, right: 7, value: 0.0 }],
        };
        assert_eq!(t.validate(1, 1.0).unwrap_err().to_string(), "node 0: left child 0 not after its parent (a cycle)");
        assert_eq!(t.predict_row(&[0.9]), None);
        let cyc = Tree {
            rule: CutRule::Less,
            nodes: vec![
                Node { feature: 0, threshold: 0.5, left: 1, right: 1, value: 0.0 },
                Node { feature: 0, threshold: 0.5, left: 0, right: 1, value: 0.0 },
            ],
        };
        assert_eq!(
            cyc.validate(1, 1.0).unwrap_err().to_string(),
            "node 1: left child 0 not after its parent (a cycle)"
        );
        let far = Tree {
            rule: CutRule::Less,
            nodes: vec![Node { feature: 0, threshold: 0.5, left: 1, right: 9, value: 0.0 }, Node::leaf(0.0)],
        };
        assert_eq!(far.validate(1, 1.0).unwrap_err().to_string(), "node 0: right child 9 out of range (0..2)");
        assert_eq!(Tree { rule: CutRule::Less, nodes: vec![] }.validate(1, 1.0).unwrap_err().to_string(), "no nodes");
        assert_eq!(cyc.predict_row(&[0.9]), None);
    }
}
