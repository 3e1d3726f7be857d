//! Sub-sample refinement of an extreme, and argmax/argmin: the core's
//! ([`slipsense_core::numeric`], where the formulas are written out).

pub use slipsense_core::numeric::{argmax, argmin, parabola_vertex, refine_extreme};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_of_an_exact_parabola_is_exact() {
        // f(x) = 3 - 2 (x - 1.3)^2 on uneven abscissae: vertex (1.3, 3).
        let f = |x: f64| 3.0 - 2.0 * (x - 1.3) * (x - 1.3);
        let (x, y) = parabola_vertex((0.5, f(0.5)), (1.1, f(1.1)), (2.0, f(2.0))).unwrap();
        assert!((x - 1.3).abs() < 1e-14, "{x}");
        assert!((y - 3.0).abs() < 1e-14, "{y}");
    }

    #[test]
    fn collinear_points_have_no_vertex() {
        assert!(parabola_vertex((0.0, 0.0), (1.0, 1.0), (2.0, 2.0)).is_none());
        assert!(parabola_vertex((0.0, 0.0), (0.0, 1.0), (2.0, 2.0)).is_none());
        assert!(parabola_vertex((0.0, f64::NAN), (1.0, 1.0), (2.0, 0.0)).is_none());
    }

    #[test]
    fn refine_extreme_matches_the_vertex() {
        // Samples of -(k - 4.3)^2 at integers: maximum at 4.3, value 0.
        let y: Vec<f64> = (0..9).map(|k| -((k as f64 - 4.3).powi(2))).collect();
        let (x, v) = refine_extreme(&y, argmax(&y).unwrap()).unwrap();
        assert!((x - 4.3).abs() < 1e-12 && v.abs() < 1e-12, "{x} {v}");
        let m: Vec<f64> = y.iter().map(|v| -v).collect();
        let (x, v) = refine_extreme(&m, argmin(&m).unwrap()).unwrap();
        assert!((x - 4.3).abs() < 1e-12 && v.abs() < 1e-12, "{x} {v}");
        assert!(refine_extreme(&y, 0).is_none());
        assert!(refine_extreme(&y, 8).is_none());
        assert!(refine_extreme(&y, 2).is_none(), "not an extreme");
    }

    #[test]
    fn argmax_skips_nan_and_takes_the_first_tie() {
        assert_eq!(argmax(&[f64::NAN, 1.0, 3.0, 3.0, 2.0]), Some(2));
        assert_eq!(argmin(&[f64::NAN, 1.0, -3.0, -3.0, 2.0]), Some(2));
        assert_eq!(argmax::<f64>(&[]), None);
        assert_eq!(argmax(&[f64::NAN]), None);
    }
}
