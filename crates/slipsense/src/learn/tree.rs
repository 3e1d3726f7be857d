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
        Ok(Presorted { n_rows: n, n_features: p, sorted, uniq })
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

/// Per-tree working state: each input's sample rows in sorted order, segmented by node.
pub(crate) struct Workspace {
    /// `n_features * n_in` entries; input `f` at `f * n_in ..`.
    seg: Vec<Entry>,
    scratch: Vec<Entry>,
    n_in: usize,
    goes_left: Vec<u8>,
    /// `w_i z_i` per row.
    wz: Vec<f64>,
    /// `w_i` per row (0 = not in this tree's sample).
    w: Vec<f64>,
    /// Whether `seg` was filled from the presorted order for the current sample.
    filled: bool,
    /// All weights are 0 or 1 and the sample is every row (gbm without bagging): the root search
    /// can read the presorted order directly.
    full_unit: bool,
}

impl Workspace {
    pub(crate) fn new(pre: &Presorted) -> Workspace {
        let n = pre.n_rows;
        Workspace {
            seg: vec![Entry::default(); n * pre.n_features],
            scratch: vec![Entry::default(); n],
            n_in: 0,
            goes_left: vec![0; n],
            wz: vec![0.0; n],
            w: vec![0.0; n],
            filled: false,
            full_unit: false,
        }
    }

    /// Response `z` and weights for the next tree: all rows with weight 1.
    pub(crate) fn set_full(&mut self, z: &[f64]) {
        self.wz.copy_from_slice(z);
        self.w.iter_mut().for_each(|w| *w = 1.0);
        self.n_in = self.w.len();
        self.full_unit = true;
        self.filled = false;
    }

    /// Response `z` and integer weights (row multiplicities; 0 = out of the sample).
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
        self.filled = false;
    }

    fn fill(&mut self, pre: &Presorted) {
        let (n, n_in) = (pre.n_rows, self.n_in);
        let w = &self.w;
        for f in 0..pre.n_features {
            let src = &pre.sorted[f * n..(f + 1) * n];
            let dst = &mut self.seg[f * n_in..(f + 1) * n_in];
            let mut k = 0;
            for e in src {
                if w[e.row as usize] > 0.0 {
                    dst[k] = *e;
                    k += 1;
                }
            }
        }
        self.filled = true;
    }

    /// Input `f`'s entries of the node segment `[a, b)`.
    fn entries<'a>(&'a self, pre: &'a Presorted, f: usize, a: usize, b: usize) -> &'a [Entry] {
        if self.filled {
            &self.seg[f * self.n_in + a..f * self.n_in + b]
        } else {
            // Only the root, before the first partition, of a full unit-weight sample.
            &pre.sorted[f * pre.n_rows + a..f * pre.n_rows + b]
        }
    }

    /// The rows of segment `[a, b)` (in input 0's order).
    fn rows<'a>(&'a self, pre: &'a Presorted, a: usize, b: usize) -> impl Iterator<Item = usize> + 'a {
        let s: &[Entry] = if self.filled { &self.seg[a..b] } else { &pre.sorted[a..b] };
        s.iter().map(|e| e.row as usize)
    }
}

/// Search of one input's segment, four inputs in lockstep. Returns the best split of each lane.
#[inline(always)]
fn scan_lanes<const L: usize, const UNIT: bool>(
    lanes: [&[Entry]; L],
    wz: &[f64],
    w: &[f64],
    total: Sums,
    min_child: usize,
) -> [Option<(f64, usize, Sums, Sums)>; L] {
    let len = total.n;
    let mut best: [Option<(f64, usize, Sums, Sums)>; L] = [None; L];
    if len < 2 * min_child.max(1) {
        return best;
    }
    let mut best_gain = [0.0f64; L];
    let mut sl = [0.0f64; L];
    let mut sr = [total.s; L];
    let mut wl = [0.0f64; L];
    let mut wr = [total.w; L];
    let mut prev = [u32::MAX; L];
    let lo = min_child.max(1);
    let hi = len - lo; // last position where a cut may fall (left = 0..hi)
    // Warm-up: rows that must go left.
    for j in 0..lo {
        for l in 0..L {
            let e = lanes[l][j];
            let r = e.row as usize;
            let v = wz[r];
            sl[l] += v;
            sr[l] -= v;
            if UNIT {
                wl[l] += 1.0;
                wr[l] -= 1.0;
            } else {
                let ww = w[r];
                wl[l] += ww;
                wr[l] -= ww;
            }
            prev[l] = e.rank;
        }
    }
    for j in lo..=hi {
        for l in 0..L {
            let e = lanes[l][j];
            if e.rank != prev[l] {
                // gbm CNode::Improvement with no missing values.
                let d = sl[l] / wl[l] - sr[l] / wr[l];
                let gain = wl[l] * wr[l] * d * d / (wl[l] + wr[l]);
                if gain > best_gain[l] {
                    best_gain[l] = gain;
                    best[l] = Some((
                        gain,
                        j,
                        Sums { s: sl[l], w: wl[l], n: j },
                        Sums { s: sr[l], w: wr[l], n: len - j },
                    ));
                }
            }
            if j < hi {
                let r = e.row as usize;
                let v = wz[r];
                sl[l] += v;
                sr[l] -= v;
                if UNIT {
                    wl[l] += 1.0;
                    wr[l] -= 1.0;
                } else {
                    let ww = w[r];
                    wl[l] += ww;
                    wr[l] -= ww;
                }
                prev[l] = e.rank;
            }
        }
    }
    best
}

/// The best split of the node segment `[a, b)` over `features` (searched in that order).
fn best_split(
    pre: &Presorted,
    ws: &Workspace,
    features: &[usize],
    a: usize,
    b: usize,
    total: Sums,
    min_child: usize,
    parallel: bool,
) -> Option<Split> {
    let unit = ws.full_unit;
    let search_block = |fs: &[usize]| -> [Option<(f64, usize, Sums, Sums)>; 4] {
        let e = |k: usize| ws.entries(pre, fs[k], a, b);
        let (wz, w) = (&ws.wz[..], &ws.w[..]);
        let mut out = [None; 4];
        match (fs.len(), unit) {
            (4, true) => out = scan_lanes::<4, true>([e(0), e(1), e(2), e(3)], wz, w, total, min_child),
            (4, false) => out = scan_lanes::<4, false>([e(0), e(1), e(2), e(3)], wz, w, total, min_child),
            (3, true) => out[..3].copy_from_slice(&scan_lanes::<3, true>([e(0), e(1), e(2)], wz, w, total, min_child)),
            (3, false) => out[..3].copy_from_slice(&scan_lanes::<3, false>([e(0), e(1), e(2)], wz, w, total, min_child)),
            (2, true) => out[..2].copy_from_slice(&scan_lanes::<2, true>([e(0), e(1)], wz, w, total, min_child)),
            (2, false) => out[..2].copy_from_slice(&scan_lanes::<2, false>([e(0), e(1)], wz, w, total, min_child)),
            (1, true) => out[..1].copy_from_slice(&scan_lanes::<1, true>([e(0)], wz, w, total, min_child)),
            (1, false) => out[..1].copy_from_slice(&scan_lanes::<1, false>([e(0)], wz, w, total, min_child)),
            _ => {}
        }
        out
    };
    let blocks: Vec<[Option<(f64, usize, Sums, Sums)>; 4]> = if parallel {
        features.par_chunks(4).map(search_block).collect()
    } else {
        features.chunks(4).map(search_block).collect()
    };
    // Reduce in search order: strictly larger gain wins, so ties keep the first.
    let mut best: Option<Split> = None;
    for (bi, block) in blocks.iter().enumerate() {
        for (l, cand) in block.iter().enumerate() {
            if let Some((gain, pos, left, right)) = *cand {
                if best.map_or(true, |s| gain > s.gain) {
                    let f = features[bi * 4 + l];
                    let es = ws.entries(pre, f, a, b);
                    let lo = pre.uniq[f][es[pos - 1].rank as usize];
                    let hi = pre.uniq[f][es[pos].rank as usize];
                    best = Some(Split { gain, feature: f, pos, threshold: 0.5 * (lo + hi), left, right });
                }
            }
        }
    }
    best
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

/// Partition segment `[a, b)` of every input into `[a, a + split.pos)` (left) and the rest.
fn partition(pre: &Presorted, ws: &mut Workspace, a: usize, b: usize, split: &Split, parallel: bool) {
    let f_split = split.feature;
    let mut marks = std::mem::take(&mut ws.goes_left);
    for (k, e) in ws.entries(pre, f_split, a, b).iter().enumerate() {
        marks[e.row as usize] = u8::from(k < split.pos);
    }
    ws.goes_left = marks;
    let n_left = split.pos;
    let goes_left = &ws.goes_left;
    if !ws.filled {
        // First split of a full unit-weight sample: partition straight from the presorted order.
        let n = pre.n_rows;
        let from_pre = |(f, dst): (usize, &mut [Entry])| {
            let src = &pre.sorted[f * n..(f + 1) * n];
            if f == f_split {
                dst.copy_from_slice(src);
            } else {
                part_into(src, dst, goes_left, n_left);
            }
        };
        if parallel {
            ws.seg.par_chunks_mut(n).enumerate().for_each(from_pre);
        } else {
            ws.seg.chunks_mut(n).enumerate().for_each(from_pre);
        }
        ws.n_in = n;
        ws.filled = true;
        return;
    }
    let n_in = ws.n_in;
    let in_place = |scratch: &mut Vec<Entry>, (f, seg): (usize, &mut [Entry])| {
        if f != f_split {
            let s = &mut seg[a..b];
            scratch.clear();
            scratch.extend_from_slice(s);
            part_into(scratch, s, goes_left, n_left);
        }
    };
    if parallel {
        ws.seg[..pre.n_features * n_in].par_chunks_mut(n_in).enumerate().for_each_init(|| Vec::with_capacity(b - a), in_place);
    } else {
        let mut scratch = std::mem::take(&mut ws.scratch);
        ws.seg[..pre.n_features * n_in].chunks_mut(n_in).enumerate().for_each(|x| in_place(&mut scratch, x));
        ws.scratch = scratch;
    }
}

/// Whether a node of `len` rows over `n_features` inputs is worth spreading over threads.
fn worth_parallel(len: usize, n_features: usize) -> bool {
    rayon::current_num_threads() > 1 && len * n_features >= 16_384 && n_features >= 8
}

/// Sums over the whole sample of the workspace.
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

/// A leaf of a grown tree: its node index and its rows' segment.
pub(crate) struct LeafRows {
    pub(crate) node: usize,
    a: usize,
    b: usize,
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
) -> (Tree, Vec<LeafRows>) {
    if !ws.full_unit && !ws.filled {
        ws.fill(pre);
    }
    let features: Vec<usize> = (0..pre.n_features).collect();
    let total = root_sums(ws);
    let mut nodes = vec![Node::leaf(scale * (total.s / total.w))];
    // gbm's terminal-node slots, in slot order: (node index, segment, sums, cached best split).
    struct Slot {
        node: usize,
        a: usize,
        b: usize,
        best: Option<Split>,
    }
    let par = worth_parallel(total.n, pre.n_features);
    let root_best = best_split(pre, ws, &features, 0, total.n, total, min_child, par);
    let mut slots = vec![Slot { node: 0, a: 0, b: total.n, best: root_best }];
    for depth in 0..splits {
        // Strictly larger gain wins: ties keep the lowest slot.
        let mut pick: Option<(usize, f64)> = None;
        for (i, s) in slots.iter().enumerate() {
            if let Some(sp) = s.best {
                if sp.gain > pick.map_or(0.0, |p| p.1) {
                    pick = Some((i, sp.gain));
                }
            }
        }
        let Some((i, _)) = pick else { break };
        let (node, a, b) = (slots[i].node, slots[i].a, slots[i].b);
        let Some(sp) = slots[i].best else { break };
        partition(pre, ws, a, b, &sp, worth_parallel(b - a, pre.n_features));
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
        let mid = a + sp.pos;
        let more = depth + 1 < splits;
        let search = |ws: &Workspace, a: usize, b: usize, t: Sums| {
            if more {
                best_split(pre, ws, &features, a, b, t, min_child, worth_parallel(b - a, pre.n_features))
            } else {
                None
            }
        };
        let lb = search(ws, a, mid, sp.left);
        let rb = search(ws, mid, b, sp.right);
        slots[i] = Slot { node: li, a, b: mid, best: lb };
        slots.push(Slot { node: li + 1, a: mid, b, best: rb });
    }
    let leaves = slots.iter().map(|s| LeafRows { node: s.node, a: s.a, b: s.b }).collect();
    (Tree { rule: CutRule::Less, nodes }, leaves)
}

/// The rows of a leaf returned by [`grow_best_first`].
pub(crate) fn leaf_rows<'a>(pre: &'a Presorted, ws: &'a Workspace, leaf: &LeafRows) -> impl Iterator<Item = usize> + 'a {
    ws.rows(pre, leaf.a, leaf.b)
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
    if !ws.filled {
        ws.fill(pre);
    }
    let total = root_sums(ws);
    let mut nodes = vec![Node::leaf(total.s / total.w)];
    // (segment, sums, to split) per node, in creation order.
    let mut info: Vec<(usize, usize, Sums, bool)> = vec![(0, total.n, total, true)];
    let mut var_idx: Vec<usize> = (0..p).collect();
    let mut chosen: Vec<usize> = Vec::with_capacity(mtry);
    let mut k = 0;
    while k < info.len() {
        if nodes.len() + 2 > max_nodes {
            break;
        }
        let (a, b, t, to_split) = info[k];
        if !to_split {
            k += 1;
            continue;
        }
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
        if let Some(sp) = best_split(pre, ws, &chosen, a, b, t, 1, false) {
            partition(pre, ws, a, b, &sp, false);
            let li = nodes.len();
            nodes.push(Node::leaf(sp.left.s / sp.left.w));
            nodes.push(Node::leaf(sp.right.s / sp.right.w));
            nodes[k] = Node { feature: sp.feature as u32, threshold: sp.threshold, left: li as u32, right: (li + 1) as u32, value: nodes[k].value };
            let mid = a + sp.pos;
            info.push((a, mid, sp.left, sp.left.w > nodesize as f64));
            info.push((mid, b, sp.right, sp.right.w > nodesize as f64));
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
