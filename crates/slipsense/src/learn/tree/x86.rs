//! The x86-64 kernels of the tree core, each beside the portable code it must equal bit for
//! bit ([`super::pass_proxy`], [`super::part_into`]); [`crate::cpu::dispatch`] picks them at
//! run time, and `SLIPSENSE_PORTABLE=1` turns them off. `bench/kernels.sh` times each against
//! its portable version on the machine it runs on.
//!
//! # What each relies on, and what it costs where
//! Measured with `bench/kernels.sh` (ns per entry against the portable version) on an AMD EPYC
//! of family 26 model 2 (Zen 5): proxy pass SSE2 0.61x, AVX2 0.47x (4 inputs) and 0.38x (2 x 4),
//! partition AVX2 0.55x. On an AMD EPYC of family 23 model 1 (Zen 1, issue 18) the partition's
//! former `pdep`/`pext` pack took 80 ns per 8 entries against 1.9 ns through the table, and
//! `train --model gbm` on 2218 x 60 went from 12.5 s to 3.5 s with the table (the same model).
//! For the CPUs not at hand, the instructions' rows in Agner Fog's *Instruction tables*
//! (sections "AMD Zen 1-2", "AMD Zen 3", "AMD Zen 4", "Intel Skylake", "Intel Alder Lake P")
//! and on uops.info:
//! - [`pass_proxy4_unit_sse2`]: SSE2 only (`movsd`/`movhpd` loads, `addpd`, `subpd`, `mulpd`,
//!   `maxpd`, `andpd`): single-µop, fully pipelined on every x86-64 core listed there.
//! - [`pass_proxy4_unit_avx2`]: the same operations on 256-bit registers plus `vpcmpeqd` (xmm),
//!   `vpmovsxdq` (ymm from xmm), `vinsertf128` and `vbroadcastsd` from memory. Intel since
//!   Haswell and Zen 2-4: one µop each for 256 bits. Zen 1 splits every 256-bit operation into
//!   two 128-bit µops, so the arithmetic costs what SSE2 costs; what it saves is the scalar
//!   rank compares and mask moves of the SSE2 pass (one `vpcmpeqd` for four ranks). No gather,
//!   no `vpermpd`, no masked move.
//! - [`part_into_narrow_avx2`]: `vpermd` (ymm) with indices from a 2 KB table, `vpmovzxbd`,
//!   `popcnt`, unaligned 256-bit loads and stores. `vpermd` ymm: 1 µop, latency 3 on Intel
//!   since Haswell; 2-3 µops (latency 4-5) on Zen 1-2, 1 µop on Zen 3-4. The former version
//!   computed the permutation with BMI2's `pdep`/`pext`: 1 µop, latency 3 on Intel and Zen 3+,
//!   but microcoded on Zen 1-2 at a cost that grows with the bits set (uops.info: up to about
//!   250-300 cycles for a dense mask), so a pack took 80 ns on Zen 1 (issue 18). The side that
//!   has fewer than eight slots left is stored through a stack copy, not `vpmaskmovd`, whose
//!   store form is microcoded on Zen 1-2 (uops.info: tens of µops).
//!
//! The entry types and the scalar tails live in the parent module.

use super::{part_tail, Narrow, Packed, Sums};

/// What the x86_64 proxy passes index unchecked, checked once: the four lanes cut to the node's
/// `len` rows, `inv[..=len]`, the last cut `hi = len - lo` (it leaves rows `0..hi` on the left)
/// and the last row of `wz`; `None` when no cut is allowed. Rows are `< wz.len()` by
/// construction; the passes clamp them to `last` (a conditional move, never taken), so their
/// unchecked loads are safe whatever the entries hold.
#[inline(always)]
#[allow(clippy::type_complexity)]
pub(super) fn proxy4_bounds<'a, E: Packed>(
    lanes: [&'a [E]; 4],
    wz: &[f64],
    inv: &'a [f64],
    len: usize,
    lo: usize,
) -> Option<([&'a [E]; 4], &'a [f64], usize, usize)> {
    if lo == 0 || len < 2 * lo {
        return None;
    }
    let last = wz.len().checked_sub(1)?;
    Some((lanes.map(|s| &s[..len]), &inv[..=len], len - lo, last))
}

/// [`pass_proxy`](super::pass_proxy) for four inputs and unit weights (the hot case: gbm without bagging), two
/// inputs per SSE2 register (every x86_64 CPU has SSE2). The same IEEE operations in the same
/// order (no fused multiply-add), so the result is bit-identical to the portable pass.
pub(super) fn pass_proxy4_unit_sse2<E: Packed, const CLAMP: bool>(
    lanes: [&[E]; 4],
    wz: &[f64],
    inv: &[f64],
    total: Sums,
    lo: usize,
) -> [f64; 4] {
    use std::arch::x86_64::*;
    if !CLAMP && wz.len() < E::ROW_LIMIT {
        return pass_proxy4_unit_sse2::<E, true>(lanes, wz, inv, total, lo);
    }
    let len = total.n;
    let Some(([e0, e1, e2, e3], inv, hi, last)) = proxy4_bounds(lanes, wz, inv, len, lo) else { return [0.0; 4] };
    let mask = |cut: bool| -(i64::from(cut));
    // SAFETY: SSE2 is part of x86_64; rows are clamped to `last < wz.len()`; every `j` is below
    // `len` (the loops stop at hi = len - lo, lo >= 1) for the four slices of length `len`, and
    // `inv` has `len + 1` entries.
    unsafe {
        let wz_at = |e: E| *wz.get_unchecked(if CLAMP { e.row().min(last) } else { e.row() });
        let load = |j: usize| {
            let (a, b, c, d) = (*e0.get_unchecked(j), *e1.get_unchecked(j), *e2.get_unchecked(j), *e3.get_unchecked(j));
            let v01 = _mm_set_pd(wz_at(b), wz_at(a));
            let v23 = _mm_set_pd(wz_at(d), wz_at(c));
            (a, b, c, d, v01, v23)
        };
        let (mut sl01, mut sl23) = (_mm_setzero_pd(), _mm_setzero_pd());
        let (mut sr01, mut sr23) = (_mm_set1_pd(total.s), _mm_set1_pd(total.s));
        let (mut b01, mut b23) = (_mm_setzero_pd(), _mm_setzero_pd());
        for j in 0..lo {
            let (_, _, _, _, v01, v23) = load(j);
            sl01 = _mm_add_pd(sl01, v01);
            sl23 = _mm_add_pd(sl23, v23);
            sr01 = _mm_sub_pd(sr01, v01);
            sr23 = _mm_sub_pd(sr23, v23);
        }
        let (mut p0, mut p1, mut p2, mut p3) = {
            let j = lo - 1;
            (
                e0.get_unchecked(j).rank(),
                e1.get_unchecked(j).rank(),
                e2.get_unchecked(j).rank(),
                e3.get_unchecked(j).rank(),
            )
        };
        // (`lo..hi + 1`, not `lo..=hi`: the inclusive range costs a flag test per step.)
        for j in lo..hi + 1 {
            let (il, ir) = (_mm_set1_pd(*inv.get_unchecked(j)), _mm_set1_pd(*inv.get_unchecked(len - j)));
            let (a, b, c, d, v01, v23) = load(j);
            let (ra, rb, rc, rd) = (a.rank(), b.rank(), c.rank(), d.rank());
            let m01 = _mm_castsi128_pd(_mm_set_epi64x(mask(rb != p1), mask(ra != p0)));
            let m23 = _mm_castsi128_pd(_mm_set_epi64x(mask(rd != p3), mask(rc != p2)));
            (p0, p1, p2, p3) = (ra, rb, rc, rd);
            let q01 = _mm_add_pd(_mm_mul_pd(_mm_mul_pd(sl01, sl01), il), _mm_mul_pd(_mm_mul_pd(sr01, sr01), ir));
            let q23 = _mm_add_pd(_mm_mul_pd(_mm_mul_pd(sl23, sl23), il), _mm_mul_pd(_mm_mul_pd(sr23, sr23), ir));
            // Not a cut: proxy +0.0, as in the portable pass; max(best, q) = best > q ? best : q.
            b01 = _mm_max_pd(b01, _mm_and_pd(q01, m01));
            b23 = _mm_max_pd(b23, _mm_and_pd(q23, m23));
            sl01 = _mm_add_pd(sl01, v01);
            sl23 = _mm_add_pd(sl23, v23);
            sr01 = _mm_sub_pd(sr01, v01);
            sr23 = _mm_sub_pd(sr23, v23);
        }
        let mut out = [0.0f64; 4];
        _mm_storeu_pd(out.as_mut_ptr(), b01);
        _mm_storeu_pd(out.as_mut_ptr().add(2), b23);
        out
    }
}

/// [`pass_proxy4_unit_sse2`] with each four inputs in one AVX2 register, for `G` groups of
/// four inputs scanned in lockstep (`G = 2`: two independent chains of running sums, which
/// hides their add latency, and one load of the `inv` pair per step for eight inputs), chosen
/// at run time where the CPU has AVX2: the same IEEE operations per lane in the same order (no
/// fused multiply-add), so the same bits, with half the arithmetic instructions; the cut test
/// compares four ranks in one instruction instead of four.
#[target_feature(enable = "avx2")]
pub(super) fn pass_proxy4_unit_avx2<E: Packed, const G: usize, const CLAMP: bool>(
    lanes: [[&[E]; 4]; G],
    wz: &[f64],
    inv: &[f64],
    total: Sums,
    lo: usize,
) -> [[f64; 4]; G] {
    use std::arch::x86_64::*;
    if !CLAMP && wz.len() < E::ROW_LIMIT {
        return pass_proxy4_unit_avx2::<E, G, true>(lanes, wz, inv, total, lo);
    }
    let len = total.n;
    let mut groups = [[&[][..]; 4]; G];
    let (mut inv_len, mut hi, mut last) = (&[][..], 0, 0);
    for (g, l) in groups.iter_mut().zip(lanes) {
        let Some((es, i, h, z)) = proxy4_bounds(l, wz, inv, len, lo) else { return [[0.0; 4]; G] };
        (*g, inv_len, hi, last) = (es, i, h, z);
    }
    let inv = inv_len;
    // SAFETY: AVX2 is enabled for this function (the caller checked the CPU has it); rows are
    // clamped to `last < wz.len()` (unclamped: below `E::ROW_LIMIT <= wz.len()`); every `j` is
    // below `len` (the loops stop at hi = len - lo, lo >= 1) for the `4 G` slices of length
    // `len`, and `inv` has `len + 1` entries.
    unsafe {
        let wz_at = |e: E| *wz.get_unchecked(if CLAMP { e.row().min(last) } else { e.row() });
        let at = |g: usize, j: usize| {
            let [e0, e1, e2, e3] = groups[g];
            (*e0.get_unchecked(j), *e1.get_unchecked(j), *e2.get_unchecked(j), *e3.get_unchecked(j))
        };
        let values = |(a, b, c, d): (E, E, E, E)| _mm256_set_pd(wz_at(d), wz_at(c), wz_at(b), wz_at(a));
        let ranks = |(a, b, c, d): (E, E, E, E)| {
            // ranks are below 2^31 (at most MAX_ROWS), so the i32 view keeps them distinct
            _mm_set_epi32(d.rank() as i32, c.rank() as i32, b.rank() as i32, a.rank() as i32)
        };
        let mut sl = [_mm256_setzero_pd(); G];
        let mut sr = [_mm256_set1_pd(total.s); G];
        let mut best = [_mm256_setzero_pd(); G];
        for j in 0..lo {
            for g in 0..G {
                let v = values(at(g, j));
                sl[g] = _mm256_add_pd(sl[g], v);
                sr[g] = _mm256_sub_pd(sr[g], v);
            }
        }
        let mut prev = [_mm_setzero_si128(); G];
        for (g, p) in prev.iter_mut().enumerate() {
            *p = ranks(at(g, lo - 1));
        }
        for j in lo..hi + 1 {
            let il = _mm256_broadcast_sd(inv.get_unchecked(j));
            let ir = _mm256_broadcast_sd(inv.get_unchecked(len - j));
            for g in 0..G {
                let e = at(g, j);
                let v = values(e);
                let r = ranks(e);
                // all ones where the rank repeats: not a cut
                let same = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm_cmpeq_epi32(r, prev[g])));
                prev[g] = r;
                let (l, rr) = (sl[g], sr[g]);
                let q = _mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(l, l), il), _mm256_mul_pd(_mm256_mul_pd(rr, rr), ir));
                // Not a cut: proxy +0.0, as in the portable pass; max(best, q) = best > q ? best : q.
                best[g] = _mm256_max_pd(best[g], _mm256_andnot_pd(same, q));
                sl[g] = _mm256_add_pd(l, v);
                sr[g] = _mm256_sub_pd(rr, v);
            }
        }
        let mut out = [[0.0f64; 4]; G];
        for (o, b) in out.iter_mut().zip(best) {
            _mm256_storeu_pd(o.as_mut_ptr(), b);
        }
        out
    }
}

/// The permutation that packs the lanes whose bit is set in an 8-bit mask to the front, for
/// every mask: `PACK[m]` holds the lane indices in order (a byte each, the rest 0), built at
/// compile time. 2 KB: in L1 for a whole partition.
static PACK: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let (mut k, mut out, mut lane) = (0, 0u64, 0u64);
        while lane < 8 {
            if m & (1 << lane) != 0 {
                out |= lane << (8 * k);
                k += 1;
            }
            lane += 1;
        }
        t[m] = out;
        m += 1;
    }
    t
};

/// [`part_into`](super::part_into) for 4-byte entries, eight at a time: the eight marks form a
/// byte mask, and each side's entries are packed to the front of a register by `vpermd` with
/// indices from [`PACK`], then stored at once. Where fewer than eight slots remain on a side,
/// the packed register goes through a stack copy and only the side's entries are written, so
/// nothing outside the side's range is touched (no masked store: see the module doc). The last
/// `< 8` entries (and marks inconsistent with `n_left`, which the tree never makes) go through
/// [`part_tail`].
///
/// # Safety
/// The CPU must have AVX2 and POPCNT, and `goes_left.len() >= Narrow::ROW_LIMIT`.
#[target_feature(enable = "avx2,popcnt")]
pub(super) unsafe fn part_into_narrow_avx2(src: &[Narrow], dst: &mut [Narrow], goes_left: &[u8], n_left: usize) {
    use std::arch::x86_64::*;
    let n = src.len();
    let dst = &mut dst[..n];
    if goes_left.len() < Narrow::ROW_LIMIT || n_left > n {
        return part_tail(src, dst, goes_left, 0, n_left.min(n));
    }
    let (sp, dp, gl) = (src.as_ptr() as *const u32, dst.as_mut_ptr() as *mut u32, goes_left.as_ptr());
    // The entries whose bit is set in `m` (< 256), in order, at the front.
    let compress = |v: __m256i, m: u32| {
        let idx = _mm_loadl_epi64(PACK.as_ptr().add(m as usize) as *const __m128i);
        _mm256_permutevar8x32_epi32(v, _mm256_cvtepu8_epi32(idx))
    };
    // Store the first `c` lanes of `v` at `at`, within a side that has `room` slots left.
    let store = |at: *mut u32, v: __m256i, c: usize, room: usize| {
        if room >= 8 {
            _mm256_storeu_si256(at as *mut __m256i, v);
        } else {
            let mut tmp = [0u32; 8];
            _mm256_storeu_si256(tmp.as_mut_ptr() as *mut __m256i, v);
            std::ptr::copy_nonoverlapping(tmp.as_ptr(), at, c.min(room));
        }
    };
    let (mut l, mut r, mut j) = (0usize, n_left, 0usize);
    // SAFETY (loop): `j + 8 <= n` bounds the loads of `src`; a row is 16 bits, below
    // `goes_left.len()`; a full store at `l` needs `l + 8 <= n_left <= n` (at `r`: `r + 8 <= n`),
    // a partial one writes `cl` entries with `l + cl <= n_left` (`cr`, `r + cr <= n`).
    while j + 8 <= n {
        let v = _mm256_loadu_si256(sp.add(j) as *const __m256i);
        let mut m = 0u32;
        for k in 0..8 {
            let row = (*sp.add(j + k) & 0xffff) as usize;
            m |= u32::from(*gl.add(row) & 1) << k; // marks are 0 or 1
        }
        let cl = m.count_ones() as usize;
        let cr = 8 - cl;
        if l + cl > n_left || r + cr > n {
            break;
        }
        store(dp.add(l), compress(v, m), cl, n_left - l);
        store(dp.add(r), compress(v, !m & 0xff), cr, n - r);
        l += cl;
        r += cr;
        j += 8;
    }
    part_tail(&src[j..], dst, goes_left, l, r);
}
