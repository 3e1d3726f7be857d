//! Least-squares parabola `y = c0 + c1 x + c2 x^2`: the core's ([`slipsense_core::numeric`]).
//! Used for the encoder angle model of each revolution and for the detrending of the
//! double-integrated vertical deformation. Callers scale `x` to about [-1, 1] for conditioning.

/// The running moments of a least-squares parabola, in `f64`.
pub type ParabolaFit = slipsense_core::numeric::ParabolaFit<f64>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_parabola_and_flags_degenerate_points() {
        let mut f = ParabolaFit::default();
        for i in -5..=5 {
            let x = f64::from(i) / 5.0;
            f.add(x, 2.0 - 3.0 * x + 0.5 * x * x);
        }
        let (c0, c1, c2) = f.solve();
        assert!((c0 - 2.0).abs() < 1e-13 && (c1 + 3.0).abs() < 1e-13 && (c2 - 0.5).abs() < 1e-13);
        let mut g = ParabolaFit::default();
        g.add(1.0, 1.0);
        g.add(1.0, 2.0);
        assert_eq!(g.determinant(), 0.0);
    }
}
