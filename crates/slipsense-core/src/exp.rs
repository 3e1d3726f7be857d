//! `exp` (`f64`) for the ANN's logistic units, in training and inference, written out so that every CPU and every instruction set
//! computes the same bits, and so that a loop over a block of units vectorises.
//!
//! The C library's `exp` is neither: glibc picks an FMA-compiled variant at run time where the
//! CPU has FMA (so the ANN's results could differ in the last bit between CPUs), and as an
//! opaque call it costs about a quarter of an Rprop+ step on 60 inputs (measured with `perf`:
//! 26 % of a 1996 x 60 fit).
//!
//! # Method (Cody and Waite's reduction, then a Taylor polynomial)
//! ```text
//! k = round(x / ln 2)            (round half to even, by adding and subtracting 1.5 * 2^52)
//! r = (x - k ln2_hi) - k ln2_lo  (|r| <= ln 2 / 2; k ln2_hi exact, ln2_hi having 32 bits)
//! exp(r) = 1 + r (1 + r (1/2! + ... + r / 13!))   (truncation below 2^-60 for |r| <= 0.347)
//! exp(x) = exp(r) * 2^k1 * 2^k2,  k1 = round(k / 2), k2 = k - k1
//! ```
//! Splitting `2^k` in two keeps each factor normal over the whole range, so results that
//! overflow give `inf`, results below the normal range round once into the subnormals, and
//! `x` is clamped to [-746, 710] beforehand (beyond it the result is already 0 or inf). Every
//! operation is a plain IEEE multiply, add or bit move: Rust never fuses a multiply and an add,
//! so the AVX2 and the portable compilations of a loop give the same bits. NaN stays NaN.
//! The error is within one unit in the last place of the correctly rounded value (tested
//! against the C library's `exp`, which is itself within about half a unit).
//!
//! # References
//! - W. J. Cody, W. Waite, *Software Manual for the Elementary Functions*, Prentice-Hall, 1980.
//! - fdlibm `e_exp.c` (Sun Microsystems, 1993): the split of ln 2 into `ln2_hi` and `ln2_lo`.

/// 1.5 x 2^52: adding and subtracting it rounds a double of magnitude below 2^51 to an integer.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// `SHIFT` plus the exponent bias 1023: the low 12 mantissa bits of `m + BIASED` hold `m + 1023`.
const BIASED: f64 = 6_755_399_441_056_767.0;
const LOG2_E: f64 = core::f64::consts::LOG2_E;
/// ln 2 to 32 bits (fdlibm's `ln2HI`, 0x3fe62e42fee00000), so `k * LN2_HI` is exact for |k| < 2^21.
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
/// ln 2 - `LN2_HI` (fdlibm's `ln2LO`).
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1 / n! for n = 2 ..= 13.
const INV_FACT: [f64; 12] = [
    0.5,
    0.166_666_666_666_666_66,
    0.041_666_666_666_666_664,
    0.008_333_333_333_333_333,
    0.001_388_888_888_888_889,
    0.000_198_412_698_412_698_4,
    2.480_158_730_158_73e-5,
    2.755_731_922_398_589_3e-6,
    2.755_731_922_398_589e-7,
    2.505_210_838_544_172e-8,
    2.087_675_698_786_81e-9,
    1.605_904_383_682_161_3e-10,
];

/// `2^m` for an integer-valued `m` in [-1022, 1023].
#[inline(always)]
fn pow2(m: f64) -> f64 {
    f64::from_bits((m + BIASED).to_bits() << 52)
}

/// e^x, the same bits on every CPU (see the module doc).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    let mut v = [x];
    exp_lanes(&mut v);
    v[0]
}

/// e^x of every lane, in place: [`exp`]'s operations, step by step across the lanes, so that
/// the lanes' polynomials are independent chains the CPU overlaps (one lane at a time, each
/// Horner step waits for the last: a vector of four is latency-bound at about 100 cycles).
/// The same bits as [`exp`] lane by lane.
#[inline(always)]
pub fn exp_lanes<const N: usize>(v: &mut [f64; N]) {
    let mut k = [0.0; N];
    let mut r = [0.0; N];
    for i in 0..N {
        // (`clamp` keeps NaN NaN)
        let x = v[i].clamp(-746.0, 710.0);
        k[i] = (x * LOG2_E + SHIFT) - SHIFT;
        r[i] = (x - k[i] * LN2_HI) - k[i] * LN2_LO;
    }
    let mut p = [INV_FACT[11]; N];
    // A loop the compiler cannot unroll (its trip count hidden from it): unrolled, LLVM
    // schedules each vector's whole 22-operation chain before the next (measured: AVX2 code
    // running one chain at a time, latency-bound at about 3 ns a lane); kept as a loop, every
    // iteration holds one Horner step of all the lanes, whose chains then overlap.
    let n_coef = core::hint::black_box(INV_FACT.len() - 1);
    for c in INV_FACT.iter().take(n_coef).rev() {
        for i in 0..N {
            p[i] = p[i] * r[i] + c;
        }
    }
    for i in 0..N {
        let e_r = 1.0 + r[i] * (1.0 + r[i] * p[i]);
        let k1 = (k[i] * 0.5 + SHIFT) - SHIFT;
        let k2 = k[i] - k1;
        v[i] = e_r * pow2(k1) * pow2(k2);
    }
}
