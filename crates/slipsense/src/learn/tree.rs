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
//! inputs share the same segment bounds); a split partitions each input's segment stably into
//! the left and right child. A node's search is then one pass per input over its segment,
//! accumulating prefix sums `sL, wL` in sorted order and `sR = S - ...` by running subtraction,
//! exactly in the order gbm's `CNodeSearch::IncorporateObs` does, so the sums, gains and
//! therefore the chosen splits agree with gbm bit for bit. Four inputs are scanned in lockstep
//! (independent add chains), and inputs are spread over rayon's pool when the node is large.
//!
//! # Tie rules
//! Within an input the lowest cut wins a tie, across inputs the first searched (gbm: lowest input
//! index; rf: first drawn), across a gbm tree's terminal nodes the lowest gbm node slot (the left
//! child keeps its parent's slot, the right child takes the next new one). A split must have a
//! gain `> 0`. R randomForest breaks exact ties at random; with continuous inputs they have
//! probability zero, and we keep the first instead (deterministic).
//!
//! # Growth
//! - [`grow_best_first`]: gbm's `CCARTTree::grow`: up to `splits` splits, each time splitting the
//!   terminal node with the largest gain; every child must keep `>= min_child` rows.
//! - [`grow_fifo`]: randomForest's `regTree`: nodes are split in creation order, each on the best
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

use super::{LearnError, Matrix};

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
        let mut i = 0usize;
        loop {
            let node = self.nodes.get(i)?;
            if node.is_leaf() {
                return Some(node.value);
            }
            let v = *x.get(node.feature as usize)?;
            let left = match self.rule {
                CutRule::Less => v < node.threshold,
                CutRule::LessOrEqual => v <= node.threshold,
            };
            let next = if left { node.left } else { node.right } as usize;
            if next <= i {
                return None;
            }
            i = next;
        }
    }

    /// Number of leaves.
    pub fn n_leaves(&self) -> usize {
        self.nodes.iter().filter(|n| n.is_leaf()).count()
    }

    /// An error unless every child index lies after its parent and inside the array and every
    /// split input is below `n_features`.
    pub fn validate(&self, n_features: usize) -> Result<(), LearnError> {
        if self.nodes.is_empty() {
            return Err(LearnError::Shape { what: "tree nodes", expected: 1, got: 0 });
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if n.is_leaf() {
                continue;
            }
            for c in [n.left as usize, n.right as usize] {
                if c <= i || c >= self.nodes.len() {
                    return Err(LearnError::Shape { what: "tree child index", expected: self.nodes.len(), got: c });
                }
            }
            if n.feature as usize >= n_features {
                return Err(LearnError::Shape { what: "tree split input", expected: n_features, got: n.feature as usize });
            }
        }
        Ok(())
    }
}

/// Inputs presorted once per fit: for each input the rows in ascending order (stable) with the
/// rank of each value among the input's distinct values, and those distinct values.
#[derive(Debug, Clone)]
pub(crate) struct Presorted {
    n_rows: usize,
    n_features: usize,
    /// `n_features * n_rows` entries, input `f` at `f * n_rows ..`.
    sorted: Vec<Entry>,
    /// Distinct sorted values per input.
    uniq: Vec<Vec<f64>>,
    /// `inv[k] = 1/k` for `k` in `1..=n_rows` (`inv[0] = 0`).
    inv: Vec<f64>,
}

/// A row in an input's sorted order, with the rank of its value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[repr(C)]
struct Entry {
    row: u32,
    rank: u32,
}

impl Presorted {
    /// Presort the columns of `x` (finite, checked by the caller).
    pub(crate) fn new(x: &Matrix) -> Result<Presorted, LearnError> {
        let (n, p) = (x.n_rows(), x.n_cols());
        if n == 0 || p == 0 {
            return Err(LearnError::Empty);
        }
        if n > u32::MAX as usize / 2 {
            return Err(LearnError::TooFewRows { what: format!("{n} rows is more than the tree core's limit of 2^31") });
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
                sorted.push(Entry { row: r, rank: (u.len() - 1) as u32 });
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
pub(crate) struct Workspace {
    /// Two buffers of `n_features * n_in` entries; input `f` at `f * n_in ..`.
    bufs: [Vec<Entry>; 2],
    n_in: usize,
    goes_left: Vec<u8>,
    /// `w_i z_i` per row.
    wz: Vec<f64>,
    /// `w_i` per row (0 = not in this tree's sample).
    w: Vec<f64>,
    /// Every row in the sample with weight 1 (gbm without bagging): the root is read straight
    /// from the presorted order.
    full_unit: bool,
}

impl Workspace {
    pub(crate) fn new(pre: &Presorted) -> Workspace {
        let n = pre.n_rows;
        Workspace {
            bufs: [vec![Entry::default(); n * pre.n_features], vec![Entry::default(); n * pre.n_features]],
            n_in: 0,
            goes_left: vec![0; n],
            wz: vec![0.0; n],
            w: vec![0.0; n],
            full_unit: false,
        }
    }

    /// Response `z` for the next tree: all rows, weight 1.
    pub(crate) fn set_full(&mut self, z: &[f64]) {
        self.wz.copy_from_slice(z);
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
    fn root(&mut self, pre: &Presorted) -> Seg {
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
                if w[e.row as usize] > 0.0 {
                    dst[k] = *e;
                    k += 1;
                }
            }
        }
        Seg { a: 0, b: n_in, buf: 0 }
    }

    /// Input `f`'s entries of segment `s`.
    fn entries<'a>(&'a self, pre: &'a Presorted, f: usize, s: Seg) -> &'a [Entry] {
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

/// Fast pass: for each of `L` inputs scanned in lockstep, the largest proxy over its valid cuts
/// (`-inf` if none). The running sums are exactly gbm's (`sL` by addition, `sR` by subtraction
/// from the node total, in sorted order).
#[inline(always)]
fn pass_proxy<const L: usize, const UNIT: bool>(
    lanes: [&[Entry]; L],
    wz: &[f64],
    w: &[f64],
    inv: &[f64],
    total: Sums,
    lo: usize,
) -> [f64; L] {
    let len = total.n;
    let hi = len - lo; // the last cut leaves rows 0..hi on the left
    let lanes: [&[Entry]; L] = lanes.map(|s| &s[..len]);
    let mut best = [f64::NEG_INFINITY; L];
    let mut sl = [0.0f64; L];
    let mut sr = [total.s; L];
    let mut wl = [0.0f64; L];
    let mut wr = [total.w; L];
    let mut prev = [u32::MAX; L];
    for j in 0..=hi {
        for l in 0..L {
            let e = lanes[l][j];
            if j >= lo {
                let q = proxy::<UNIT>(sl[l], sr[l], wl[l], wr[l], j, len, inv);
                let ok = e.rank != prev[l] && q > best[l];
                best[l] = if ok { q } else { best[l] };
            }
            let r = e.row as usize;
            let v = wz[r];
            sl[l] += v;
            sr[l] -= v;
            if !UNIT {
                let ww = w[r];
                wl[l] += ww;
                wr[l] -= ww;
            }
            prev[l] = e.rank;
        }
    }
    best
}

/// A candidate split of one input: gain, position, left and right sums.
type Cand = (f64, usize, Sums, Sums);

/// Exact pass over one input: gbm's gain `wL*wR*(sL/wL - sR/wR)^2/(wL+wR)` at every valid cut
/// whose proxy is at least `qmin`; the first cut with gain `> floor` that no later cut beats.
fn pass_exact<const UNIT: bool>(
    es: &[Entry],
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
        if j >= lo && e.rank != prev {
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
        let r = e.row as usize;
        let v = wz[r];
        sl += v;
        sr -= v;
        if !UNIT {
            wl += w[r];
            wr -= w[r];
        }
        prev = e.rank;
    }
    best
}

/// The best split of segment `seg` over `features` (searched in that order), exactly as gbm's
/// `CNodeSearch` chooses it: the largest gain `> 0`, ties to the first input, then the first cut.
///
/// A division-free proxy pass over all inputs finds the largest proxy `Q`; the proxy and gbm's
/// gain differ by `(sL + sR)^2/n`, constant up to rounding, so only cuts with proxy
/// `>= Q - tol` can be gbm's choice, where `tol = 64 eps (Q + |S| A + n eps A^2)`, `A = sum|wz|`,
/// bounds the rounding of both formulas and of the running sums. Those cuts (usually of one
/// input) are then re-scanned with gbm's formula.
fn best_split(
    pre: &Presorted,
    ws: &Workspace,
    features: &[usize],
    seg: Seg,
    total: Sums,
    min_child: usize,
    parallel: bool,
) -> Option<Split> {
    let lo = min_child.max(1);
    let len = seg.b - seg.a;
    if features.is_empty() || len < 2 * lo {
        return None;
    }
    let unit = ws.full_unit;
    let (wz, w, inv) = (&ws.wz[..], &ws.w[..], &pre.inv[..]);
    let block = |fs: &[usize]| -> [f64; 4] {
        let e = |k: usize| ws.entries(pre, fs[k], seg);
        let mut out = [f64::NEG_INFINITY; 4];
        match (fs.len(), unit) {
            (4, true) => out = pass_proxy::<4, true>([e(0), e(1), e(2), e(3)], wz, w, inv, total, lo),
            (4, false) => out = pass_proxy::<4, false>([e(0), e(1), e(2), e(3)], wz, w, inv, total, lo),
            (3, true) => out[..3].copy_from_slice(&pass_proxy::<3, true>([e(0), e(1), e(2)], wz, w, inv, total, lo)),
            (3, false) => out[..3].copy_from_slice(&pass_proxy::<3, false>([e(0), e(1), e(2)], wz, w, inv, total, lo)),
            (2, true) => out[..2].copy_from_slice(&pass_proxy::<2, true>([e(0), e(1)], wz, w, inv, total, lo)),
            (2, false) => out[..2].copy_from_slice(&pass_proxy::<2, false>([e(0), e(1)], wz, w, inv, total, lo)),
            (1, true) => out[..1].copy_from_slice(&pass_proxy::<1, true>([e(0)], wz, w, inv, total, lo)),
            (1, false) => out[..1].copy_from_slice(&pass_proxy::<1, false>([e(0)], wz, w, inv, total, lo)),
            _ => {}
        }
        out
    };
    let qs: Vec<[f64; 4]> =
        if parallel { features.par_chunks(4).map(block).collect() } else { features.chunks(4).map(block).collect() };
    let q_of = |k: usize| qs[k / 4][k % 4];
    let big_q = (0..features.len()).map(q_of).fold(f64::NEG_INFINITY, f64::max);
    if big_q == f64::NEG_INFINITY {
        return None;
    }
    let abs_sum: f64 = ws.entries(pre, features[0], seg).iter().map(|e| wz[e.row as usize].abs()).sum();
    let eps = f64::EPSILON;
    let tol = 64.0 * eps * (big_q.abs() + total.s.abs() * abs_sum + len as f64 * eps * abs_sum * abs_sum);
    let qmin = big_q - tol;
    let mut floor = 0.0;
    let mut best: Option<(usize, Cand)> = None;
    for (k, &f) in features.iter().enumerate() {
        if q_of(k) >= qmin {
            let es = ws.entries(pre, f, seg);
            let c = if unit {
                pass_exact::<true>(es, wz, w, inv, total, lo, qmin, floor)
            } else {
                pass_exact::<false>(es, wz, w, inv, total, lo, qmin, floor)
            };
            if let Some(c) = c {
                floor = c.0;
                best = Some((f, c));
            }
        }
    }
    let (f, (gain, pos, left, right)) = best?;
    let es = ws.entries(pre, f, seg);
    let lo_v = pre.uniq[f][es[pos - 1].rank as usize];
    let hi_v = pre.uniq[f][es[pos].rank as usize];
    Some(Split { gain, feature: f, pos, threshold: 0.5 * (lo_v + hi_v), left, right })
}

/// Stable partition of `src` into `dst`: rows marked in `goes_left` first (there are `n_left`).
#[inline]
fn part_into(src: &[Entry], dst: &mut [Entry], goes_left: &[u8], n_left: usize) {
    let mut l = 0usize;
    let mut r = n_left;
    for &e in src {
        let g = goes_left[e.row as usize] != 0;
        let at = if g { l } else { r };
        dst[at] = e;
        l += usize::from(g);
        r += usize::from(!g);
    }
}

/// Split segment `seg` at `split`: every input's rows move, stably partitioned, to the other
/// buffer. Returns the children's segments.
fn partition(pre: &Presorted, ws: &mut Workspace, seg: Seg, split: &Split, parallel: bool) -> (Seg, Seg) {
    let f_split = split.feature;
    let mut marks = std::mem::take(&mut ws.goes_left);
    for (k, e) in ws.entries(pre, f_split, seg).iter().enumerate() {
        marks[e.row as usize] = u8::from(k < split.pos);
    }
    ws.goes_left = marks;
    let (p, n_in) = (pre.n_features, ws.n_in);
    let dst_buf: u8 = if seg.buf == 0 { 1 } else { 0 };
    let [b0, b1] = &mut ws.bufs;
    let (src, stride, dst): (&[Entry], usize, &mut Vec<Entry>) = match seg.buf {
        2 => (&pre.sorted, pre.n_rows, b0),
        0 => (&b0[..], n_in, b1),
        _ => (&b1[..], n_in, b0),
    };
    let goes_left = &ws.goes_left;
    let (a, b, n_left) = (seg.a, seg.b, split.pos);
    let one = |(f, d): (usize, &mut [Entry])| {
        let s = &src[f * stride + a..f * stride + b];
        let d = &mut d[a..b];
        if f == f_split {
            d.copy_from_slice(s);
        } else {
            part_into(s, d, goes_left, n_left);
        }
    };
    if parallel {
        dst[..p * n_in].par_chunks_mut(n_in).enumerate().for_each(one);
    } else {
        dst[..p * n_in].chunks_mut(n_in).enumerate().for_each(one);
    }
    let mid = a + n_left;
    (Seg { a, b: mid, buf: dst_buf }, Seg { a: mid, b, buf: dst_buf })
}

/// Whether a node of `len` rows over `n_features` inputs is worth spreading over threads.
fn worth_parallel(len: usize, n_features: usize) -> bool {
    n_features >= 8 && len * n_features >= 20_000 && rayon::current_num_threads() > 1
}

/// Sums over the whole sample of the workspace, in row order (gbm's `dSumZ`, `dTotalW`).
fn root_sums(ws: &Workspace) -> Sums {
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
}

/// gbm's `CCARTTree::grow`: best-first growth with at most `splits` splits and `>= min_child`
/// rows per child, on the response and weights set in `ws`. Node values are the weighted mean
/// response times `scale`. Returns the tree and its leaves (for the in-sample update).
pub(crate) fn grow_best_first(
    pre: &Presorted,
    ws: &mut Workspace,
    splits: usize,
    min_child: usize,
    scale: f64,
) -> (Tree, Vec<Leaf>) {
    let p = pre.n_features;
    let features: Vec<usize> = (0..p).collect();
    let root = ws.root(pre);
    let total = root_sums(ws);
    let mut nodes = vec![Node::leaf(scale * (total.s / total.w))];
    // gbm's terminal-node slots, in slot order: (node index, rows, cached best split).
    let root_best = best_split(pre, ws, &features, root, total, min_child, worth_parallel(total.n, p));
    let mut slots: Vec<(usize, Seg, Option<Split>)> = vec![(0, root, root_best)];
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
        let (ls, rs) = partition(pre, ws, seg, &sp, worth_parallel(seg.b - seg.a, p));
        let li = nodes.len();
        nodes.push(Node::leaf(scale * (sp.left.s / sp.left.w)));
        nodes.push(Node::leaf(scale * (sp.right.s / sp.right.w)));
        nodes[node] =
            Node { feature: sp.feature as u32, threshold: sp.threshold, left: li as u32, right: (li + 1) as u32, value: nodes[node].value };
        let more = depth + 1 < splits;
        let search = |ws: &Workspace, s: Seg, t: Sums| {
            if more {
                best_split(pre, ws, &features, s, t, min_child, worth_parallel(s.b - s.a, p))
            } else {
                None
            }
        };
        let lb = search(ws, ls, sp.left);
        let rb = search(ws, rs, sp.right);
        slots[i] = (li, ls, lb);
        slots.push((li + 1, rs, rb));
    }
    let leaves = slots.iter().map(|s| Leaf { node: s.0, seg: s.1 }).collect();
    (Tree { rule: CutRule::Less, nodes }, leaves)
}

/// The rows (in the sample) of a leaf returned by [`grow_best_first`].
pub(crate) fn leaf_rows<'a>(pre: &'a Presorted, ws: &'a Workspace, leaf: &Leaf) -> impl Iterator<Item = usize> + 'a {
    ws.entries(pre, 0, leaf.seg).iter().map(|e| e.row as usize)
}

/// randomForest's `regTree`: nodes split in creation order, each on the best of `mtry` inputs
/// drawn without replacement (R's swap-to-end draw), a child with `<= nodesize` rows (counted
/// with multiplicity) terminal, at most `max_nodes` nodes. Node values are weighted means.
pub(crate) fn grow_fifo<R: Rng>(
    pre: &Presorted,
    ws: &mut Workspace,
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
    let mut k = 0;
    while k < info.len() {
        // regTree: stop once the last node created is at index numNodes - 2.
        if nodes.len() + 1 >= max_nodes {
            break;
        }
        let (seg, t, to_split) = info[k];
        if to_split {
            for (i, v) in var_idx.iter_mut().enumerate() {
                *v = i;
            }
            chosen.clear();
            let mut last = p - 1;
            for _ in 0..mtry.min(p) {
                let j = rng.gen_range(0..=last);
                chosen.push(var_idx[j]);
                var_idx.swap(j, last);
                last = last.saturating_sub(1);
            }
            if let Some(sp) = best_split(pre, ws, &chosen, seg, t, 1, false) {
                let (ls, rs) = partition(pre, ws, seg, &sp, false);
                let li = nodes.len();
                nodes.push(Node::leaf(sp.left.s / sp.left.w));
                nodes.push(Node::leaf(sp.right.s / sp.right.w));
                nodes[k] =
                    Node { feature: sp.feature as u32, threshold: sp.threshold, left: li as u32, right: (li + 1) as u32, value: nodes[k].value };
                info.push((ls, sp.left, sp.left.w > nodesize as f64));
                info.push((rs, sp.right, sp.right.w > nodesize as f64));
            }
        }
        k += 1;
    }
    Tree { rule: CutRule::LessOrEqual, nodes }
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
