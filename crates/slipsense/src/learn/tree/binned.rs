//! **[beyond]** Histogram regression trees for the spread's forests ([`crate::learn::spread`];
//! issue 18, "train as fast as the peers").
//!
//! The spread needs a forest's mean and tree spread, not randomForest's trees: the companion
//! forest of an estimator that is not RF, and the forests refitted without a fold of runs, a
//! speed or a load to calibrate its terms. Grown on the presorted inputs ([`super::grow_fifo`])
//! these cost about as much as the regressor's fit, because every split moves every input's
//! sorted entries. Here each input is cut once into at most [`MAX_BINS`] bins at quantiles of
//! its training values (every distinct value its own bin where there are that few), and a node
//! is split from per-bin sums:
//!
//! ```text
//! for each of mtry inputs drawn as regTree draws them:
//!     sums of w z and w per bin over the node's rows (the occupied bins a 64-bit mask)
//!     the cut between two occupied bins with the largest sL^2/wL + sR^2/wR
//! split on the best input if its gain over the node's sL^2/w is > 0; partition the node's rows
//! ```
//!
//! Everything else is [`super::grow_fifo`]'s (randomForest's `regTree`): nodes split in creation
//! order, a child with weight `<= nodesize` terminal, at most `max_nodes` nodes, leaf values the
//! weighted mean, `x <= cut` goes left. The cut between occupied bins `kL < kR` is the middle
//! one of the bin boundaries between them, so that on an input with few distinct values it is
//! randomForest's midpoint. A split moves only the node's row list: the cost per node is its
//! rows times `mtry`, not times every input. As LightGBM's histogram trees approximate exact
//! greedy trees, these approximate randomForest's; `spread_coverage` and
//! `bench/protocols/RESULTS.md` measure the spread they give.

use rand::Rng;

use super::{Node, Tree};
use crate::learn::Matrix;

/// Bins per input at most: the bins a node occupies are one 64-bit mask.
pub const MAX_BINS: usize = 64;

/// Every input's bins: codes row by row (`codes[i * p + f]`: a node's pass reads each row's
/// codes of all its drawn inputs from one or two cache lines), and per input the cuts between
/// its bins (`x <= cuts[f][k]` exactly when the code is `<= k`).
pub(crate) struct Bins {
    n: usize,
    p: usize,
    codes: Vec<u8>,
    cuts: Vec<Vec<f64>>,
}

impl Bins {
    /// Cut each column of `x` at quantiles of its values (finite, checked by the caller).
    pub(crate) fn new(x: &Matrix) -> Bins {
        let (n, p) = (x.n_rows(), x.n_cols());
        let mut codes = vec![0u8; n * p];
        let mut cuts = Vec::with_capacity(p);
        let mut col = vec![0.0; n];
        for f in 0..p {
            for (i, c) in col.iter_mut().enumerate() {
                *c = x.row(i)[f];
            }
            let mut sorted = col.clone();
            // (unstable: values equal under total_cmp are the same bits, so the same order)
            sorted.sort_unstable_by(f64::total_cmp);
            let mut uniq = sorted.clone();
            uniq.dedup();
            let c: Vec<f64> = if uniq.len() <= MAX_BINS {
                uniq.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
            } else {
                let mut c: Vec<f64> = (1..MAX_BINS)
                    .filter_map(|k| {
                        let at = k * n / MAX_BINS;
                        let (lo, hi) = (sorted[at - 1], sorted[at]);
                        (lo < hi).then_some(0.5 * (lo + hi))
                    })
                    .collect();
                c.dedup();
                c
            };
            for (i, &v) in col.iter().enumerate() {
                // the number of cuts below v: at most MAX_BINS - 1
                codes[i * p + f] = c.partition_point(|&cut| cut < v) as u8;
            }
            cuts.push(c);
        }
        Bins { n, p, codes, cuts }
    }

    fn code(&self, f: usize, row: usize) -> usize {
        usize::from(self.codes[row * self.p + f])
    }
}

/// The best cut of a node: (gain proxy `sL^2/wL + sR^2/wR`, input, the left's largest code,
/// the right's smallest code).
type BinCut = (f64, usize, usize, usize);

/// Scratch space of one tree grower (reused across trees of a thread).
pub(crate) struct BinWork {
    rows: Vec<u32>,
    tmp: Vec<u32>,
    /// Per row `mult * y` and `mult`.
    wz: Vec<f64>,
    w: Vec<f64>,
    /// Per drawn input, `MAX_BINS` (sum w z, sum w) pairs, and the bins occupied (bit `c`).
    hist: Vec<[[f64; 2]; MAX_BINS]>,
    occupied: Vec<u64>,
    chosen: Vec<usize>,
}

impl BinWork {
    pub(crate) fn new() -> BinWork {
        BinWork {
            rows: Vec::new(),
            tmp: Vec::new(),
            wz: Vec::new(),
            w: Vec::new(),
            hist: Vec::new(),
            occupied: Vec::new(),
            chosen: Vec::new(),
        }
    }
}

/// The best cut over the rows `a..b` (totals `s`, `w`) of the inputs in `work.chosen`, searched
/// in that order (strictly larger proxy wins); `None` when each input has one bin there.
fn best_cut(bins: &Bins, work: &mut BinWork, a: usize, b: usize, s: f64, w: f64) -> Option<BinCut> {
    let BinWork { rows, wz, w: wv, hist, occupied, chosen, .. } = work;
    let rows = &rows[a..b];
    let mut best: Option<BinCut> = None;
    let mut consider = |f: usize, sl: f64, wl: f64, k_left: usize, k_right: usize| {
        let (sr, wr) = (s - sl, w - wl);
        if wl > 0.0 && wr > 0.0 {
            let q = sl * sl / wl + sr * sr / wr;
            if best.is_none_or(|(bq, ..)| q > bq) {
                best = Some((q, f, k_left, k_right));
            }
        }
    };
    // One pass over the rows fills every drawn input's histogram: consecutive updates go to
    // different inputs' bins, so they do not wait on each other. The bins a node occupies are
    // the set bits of a 64-bit mask per input, so a scan visits only them (a small node's
    // few), in code order.
    let m = chosen.len();
    hist.resize(m, [[0.0; 2]; MAX_BINS]);
    occupied.clear();
    occupied.resize(m, 0);
    let (hist, occupied) = (&mut hist[..m], &mut occupied[..m]);
    for &r in rows {
        let r = r as usize;
        let (z, wt) = (wz[r], wv[r]);
        let codes = &bins.codes[r * bins.p..(r + 1) * bins.p];
        // (zipped, and the code taken mod 64, so that no index but the input's is checked)
        for ((&f, h), o) in chosen.iter().zip(hist.iter_mut()).zip(occupied.iter_mut()) {
            let c = usize::from(codes[f]) % MAX_BINS;
            h[c][0] += z;
            h[c][1] += wt;
            *o |= 1u64 << c;
        }
    }
    for ((&f, h), &o) in chosen.iter().zip(hist.iter_mut()).zip(occupied.iter()) {
        let (mut sl, mut wl) = (0.0, 0.0);
        let mut prev: Option<usize> = None;
        let mut bits = o;
        while bits != 0 {
            let c = bits.trailing_zeros() as usize % MAX_BINS;
            bits &= bits - 1;
            if let Some(p) = prev {
                consider(f, sl, wl, p, c);
            }
            sl += h[c][0];
            wl += h[c][1];
            h[c] = [0.0; 2];
            prev = Some(c);
        }
    }
    best
}

/// One tree on the rows with `mult > 0` (bootstrap multiplicities), response `y`: see the
/// module doc. `mtry` inputs per node are drawn from `rng` as [`super::grow_fifo`] draws them.
#[allow(clippy::too_many_arguments)]
pub(crate) fn grow_binned<R: Rng>(
    bins: &Bins,
    work: &mut BinWork,
    y: &[f64],
    mult: &[u32],
    mtry: usize,
    nodesize: usize,
    max_nodes: usize,
    rng: &mut R,
) -> Tree {
    let p = bins.p;
    work.rows.clear();
    work.rows.extend((0..bins.n as u32).filter(|&i| mult[i as usize] > 0));
    work.w.clear();
    work.w.extend(mult.iter().map(|&m| f64::from(m)));
    work.wz.clear();
    work.wz.extend(work.w.iter().zip(y).map(|(&m, &v)| m * v));
    let (mut s, mut w) = (0.0, 0.0);
    for &r in &work.rows {
        s += work.wz[r as usize];
        w += work.w[r as usize];
    }
    let mut nodes = vec![Node::leaf(s / w)];
    // (rows a..b, sum, weight, to split) per node, in creation order.
    let mut info: Vec<(usize, usize, f64, f64, bool)> = vec![(0, work.rows.len(), s, w, true)];
    let mut var_idx: Vec<usize> = (0..p).collect();
    let mut k = 0;
    while k < info.len() {
        if nodes.len() + 1 >= max_nodes {
            break;
        }
        let (a, b, s, w, to_split) = info[k];
        if to_split && b - a >= 2 {
            super::draw_inputs(rng, mtry, &mut var_idx, &mut work.chosen);
            // A split must reduce the squared error: gain = q - s^2/w > 0 (beyond rounding).
            let pick = best_cut(bins, work, a, b, s, w).filter(|&(q, ..)| q - s * s / w > 1e-12 * q.abs());
            if let Some((_, f, kl, kr)) = pick {
                let cut_k = (kl + kr - 1) / 2;
                let threshold = bins.cuts[f][cut_k];
                let BinWork { rows, tmp, wz, w: wv, .. } = work;
                tmp.clear();
                let (mut sl, mut wl, mut n_left) = (0.0, 0.0, 0);
                for j in a..b {
                    let r = rows[j];
                    if bins.code(f, r as usize) <= cut_k {
                        sl += wz[r as usize];
                        wl += wv[r as usize];
                        rows[a + n_left] = r;
                        n_left += 1;
                    } else {
                        tmp.push(r);
                    }
                }
                rows[a + n_left..b].copy_from_slice(tmp);
                let (sr, wr) = (s - sl, w - wl);
                let li = nodes.len();
                nodes.push(Node::leaf(sl / wl));
                nodes.push(Node::leaf(sr / wr));
                let value = nodes[k].value;
                nodes[k] = Node { feature: f as u32, threshold, left: li as u32, right: (li + 1) as u32, value };
                let mid = a + n_left;
                info.push((a, mid, sl, wl, wl > nodesize as f64));
                info.push((mid, b, sr, wr, wr > nodesize as f64));
            }
        }
        k += 1;
    }
    Tree { rule: super::CutRule::LessOrEqual, nodes }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::rf::RfParams;
    use crate::learn::{Fit, Params, Predict};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn data(n: usize, p: usize, levels: Option<u32>, seed: u64) -> Matrix {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let v = (0..n * p)
            .map(|_| match levels {
                Some(l) => f64::from(rng.gen_range(0..l)),
                None => rng.gen::<f64>(),
            })
            .collect();
        Matrix::new(v, n, p).unwrap()
    }

    #[test]
    fn a_code_is_at_most_k_exactly_when_the_value_is_at_most_cut_k() {
        for levels in [Some(3), Some(40), Some(500), None] {
            let x = data(900, 4, levels, 7);
            let bins = Bins::new(&x);
            for f in 0..4 {
                let cuts = &bins.cuts[f];
                assert!(cuts.len() < MAX_BINS && cuts.windows(2).all(|w| w[0] < w[1]), "{levels:?}");
                if let Some(l) = levels.filter(|&l| l as usize <= MAX_BINS) {
                    // few distinct values: every one its own bin, cut at the midpoints
                    assert_eq!(cuts.len(), l as usize - 1);
                }
                for i in 0..900 {
                    let v = x.row(i)[f];
                    for (k, &c) in cuts.iter().enumerate() {
                        assert_eq!(v <= c, bins.code(f, i) <= k, "{levels:?} f {f} row {i} cut {k}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_binned_forest_finds_a_step_and_fits_a_smooth_target_about_as_well_as_the_exact_one() {
        // A step at an input with few values: every tree splits there, at randomForest's cut.
        let x = data(600, 3, Some(10), 3);
        let y: Vec<f64> = (0..600).map(|i| if x.row(i)[1] <= 4.0 { 0.0 } else { 1.0 }).collect();
        let rf = RfParams { trees: 20, mtry: Some(3), ..RfParams::default() }.check().unwrap();
        let m = rf.fit_binned(&x, &y, 1, true).unwrap();
        assert!(m.trees().iter().all(|t| t.nodes[0].feature == 1 && t.nodes[0].threshold == 4.5));
        let pred = m.predict(&x).unwrap();
        assert!(pred.iter().zip(&y).all(|(p, y)| (p - y).abs() < 1e-12));
        // A smooth target on continuous inputs: the out-of-bag MSE within 1.5x of the exact forest's.
        let x = data(1500, 6, None, 5);
        let y: Vec<f64> = (0..1500).map(|i| (3.0 * x.row(i)[0]).sin() + x.row(i)[2] * x.row(i)[3]).collect();
        let rf = RfParams { trees: 30, ..RfParams::default() }.check().unwrap();
        let (exact, binned) = (rf.fit(&x, &y, 2).unwrap(), rf.fit_binned(&x, &y, 2, true).unwrap());
        let (e, b) = (exact.report().criterion.unwrap(), binned.report().criterion.unwrap());
        assert!(b < 1.5 * e && b > 0.5 * e, "oob mse: exact {e}, binned {b}");
    }
}
