//! `exp` for the ANN's logistic units: the core's ([`slipsense_core::exp`], where the method
//! is written out), the same bits on every CPU and instruction set.

#[cfg(test)]
use slipsense_core::exp::exp;
pub(crate) use slipsense_core::exp::exp_lanes;

#[cfg(test)]
mod tests {
    use super::exp;
    use rand::{Rng, SeedableRng};

    /// Distance in units in the last place between two positive finite doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn within_one_ulp_of_the_c_library_over_the_whole_range() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut worst = 0;
        for i in 0..2_000_000 {
            // half the draws where the logistic lives, half over the whole finite range
            let x: f64 = if i % 2 == 0 { rng.gen_range(-40.0..40.0) } else { rng.gen_range(-745.0..709.7) };
            let (ours, libm) = (exp(x), x.exp());
            assert!(ours.is_finite() && ours > 0.0 || libm < f64::MIN_POSITIVE, "exp({x}) = {ours}");
            if libm >= f64::MIN_POSITIVE {
                let d = ulps(ours, libm);
                assert!(d <= 1, "exp({x:e}): {ours:e} vs {libm:e}, {d} ulps");
                worst = worst.max(d);
            } else {
                // subnormal results: one rounding, so within one subnormal step
                assert!((ours - libm).abs() <= f64::from_bits(1), "exp({x:e}): {ours:e} vs {libm:e}");
            }
        }
        assert!(worst <= 1);
    }

    #[test]
    fn lanes_give_the_scalar_bits() {
        // 16 and 32 lanes: the widths the ANN's logistic uses
        fn check<const N: usize>(rng: &mut rand_chacha::ChaCha8Rng) {
            for _ in 0..10_000 {
                let x: [f64; N] = std::array::from_fn(|_| rng.gen_range(-800.0..800.0));
                let mut v = x;
                super::exp_lanes(&mut v);
                for (a, b) in x.iter().zip(v) {
                    assert_eq!(exp(*a).to_bits(), b.to_bits(), "exp({a}), {N} lanes");
                }
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        check::<16>(&mut rng);
        check::<32>(&mut rng);
    }

    #[test]
    fn exact_points_limits_and_nan() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        assert_eq!(exp(std::f64::consts::LN_2), 2.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(1e300), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert!(exp(f64::NAN).is_nan());
        // the largest finite result, and the smallest subnormal region
        assert!(exp(709.78).is_finite());
        assert!(exp(-745.0) > 0.0 && exp(-745.0) < f64::MIN_POSITIVE);
        // k ln 2 for integer k reduces to r = 0 up to ln 2's rounding: 2^k within one ulp
        for k in -1021..=1023 {
            let x = f64::from(k) * std::f64::consts::LN_2;
            assert!(ulps(exp(x), x.exp()) <= 1, "2^{k}");
        }
    }
}
