//! The float type the steps run in: `f64`, as the library runs them, or `f32`, for an MCU
//! without a double-precision FPU.
//!
//! Every operation the steps use is an IEEE operation of the type itself (`+ - * /`, `sqrt`,
//! `mul_add`, rounding, and an `exp` of plain operations), so that the `f64` build gives the library's bits on every target:
//! `libm`'s `sqrt`, `fma`, `round`, `floor` and `ceil` are exact or correctly rounded, as the
//! hardware's are. `ln` (only for the filter margin, rounded up to whole samples) is `libm`'s.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A float type the core runs in (`f32` or `f64`).
pub trait Real:
    Copy
    + Debug
    + Default
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// Not a number.
    const NAN: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// Negative infinity.
    const NEG_INFINITY: Self;
    /// `v` rounded to this type (exact for `f64`).
    fn of(v: f64) -> Self;
    /// The value as `f64` (exact).
    fn to_f64(self) -> f64;
    /// `n` as this type.
    fn of_usize(n: usize) -> Self;
    /// The value truncated to `usize` (`as`: saturating, NaN to 0).
    fn to_usize(self) -> usize;
    /// `|x|`.
    fn abs(self) -> Self;
    /// The square root, correctly rounded.
    fn sqrt(self) -> Self;
    /// The natural logarithm.
    fn ln(self) -> Self;
    /// `e^x`: for `f64` the crate's own ([`crate::exp`], the same bits on every CPU), for
    /// `f32` `libm`'s.
    fn exp(self) -> Self;
    /// `self * a + b` with one rounding.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// Round half away from zero.
    fn round(self) -> Self;
    /// The smallest integer not below.
    fn ceil(self) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// NaN.
    fn is_nan(self) -> bool;
    /// The larger (NaN-ignoring, as `f64::max`).
    fn max(self, o: Self) -> Self;
    /// The smaller (NaN-ignoring, as `f64::min`).
    fn min(self, o: Self) -> Self;
    /// `self` within `[lo, hi]` (NaN stays NaN, as `f64::clamp`).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// 1 for positive (and +0), -1 for negative (and -0), NaN for NaN.
    fn signum(self) -> Self;
    /// IEEE total order.
    fn total_cmp(&self, o: &Self) -> core::cmp::Ordering;
    /// Bytes of one value.
    const BYTES: usize;
    /// The value of `BYTES` little-endian bytes (NaN for another length).
    fn from_le(b: &[u8]) -> Self;
}

macro_rules! real {
    ($t:ty, $sqrt:path, $ln:path, $exp:path, $fma:path, $round:path, $ceil:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const NAN: Self = <$t>::NAN;
            const INFINITY: Self = <$t>::INFINITY;
            const NEG_INFINITY: Self = <$t>::NEG_INFINITY;
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn of_usize(n: usize) -> Self {
                n as $t
            }
            #[inline(always)]
            fn to_usize(self) -> usize {
                self as usize
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                $fma(self, a, b)
            }
            #[inline(always)]
            fn round(self) -> Self {
                $round(self)
            }
            #[inline(always)]
            fn ceil(self) -> Self {
                $ceil(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                <$t>::min(self, o)
            }
            #[inline(always)]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
            #[inline(always)]
            fn signum(self) -> Self {
                <$t>::signum(self)
            }
            #[inline(always)]
            fn total_cmp(&self, o: &Self) -> core::cmp::Ordering {
                <$t>::total_cmp(self, o)
            }
            const BYTES: usize = core::mem::size_of::<$t>();
            #[inline(always)]
            fn from_le(b: &[u8]) -> Self {
                b.try_into().map_or(<$t>::NAN, <$t>::from_le_bytes)
            }
        }
    };
}

real!(f64, libm::sqrt, libm::log, crate::exp::exp, libm::fma, libm::round, libm::ceil);
real!(f32, libm::sqrtf, libm::logf, libm::expf, libm::fmaf, libm::roundf, libm::ceilf);
