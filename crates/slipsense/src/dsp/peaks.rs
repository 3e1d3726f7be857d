//! Sub-sample refinement of an extreme: the vertex of the parabola through three points
//! (METHOD.md §3.3, points B and D of `v_z`; also the `z_min`, `z_lp`, `z_tp` features).
//!
//! Through `(x0, y0), (x1, y1), (x2, y2)` with divided differences
//! `d01 = (y1 - y0)/(x1 - x0)`, `d12 = (y2 - y1)/(x2 - x1)`, `d012 = (d12 - d01)/(x2 - x0)`,
//! the parabola `f(x) = y0 + (x - x0)*d01 + (x - x0)*(x - x1)*d012` has its vertex at
//! `x* = (x0 + x1)/2 - d01/(2*d012)`. For unit spacing around index `i` this is the classic
//! `i + (y[i-1] - y[i+1]) / (2*(y[i-1] - 2*y[i] + y[i+1]))`.

/// The vertex `(x*, f(x*))` of the parabola through three points with distinct increasing
/// abscissae. `None` if the points are collinear (no vertex), the abscissae are not increasing,
/// or a value is not finite.
pub fn parabola_vertex(p0: (f64, f64), p1: (f64, f64), p2: (f64, f64)) -> Option<(f64, f64)> {
    let ((x0, y0), (x1, y1), (x2, y2)) = (p0, p1, p2);
    if !(x0 < x1 && x1 < x2) {
        return None;
    }
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let d012 = (d12 - d01) / (x2 - x0);
    if d012 == 0.0 || !d012.is_finite() || !d01.is_finite() {
        return None;
    }
    let x = 0.5 * (x0 + x1) - d01 / (2.0 * d012);
    let y = y0 + (x - x0) * d01 + (x - x0) * (x - x1) * d012;
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

/// Refine the extreme of `y` at index `i` (unit spacing): returns `(i + delta, value)` with
/// `delta` in `[-0.5, 0.5]` when `y[i]` is a strict or flat local extreme, else `None` (also when
/// `i` is the first or last index).
pub fn refine_extreme(y: &[f64], i: usize) -> Option<(f64, f64)> {
    let (a, b, c) = (*y.get(i.checked_sub(1)?)?, *y.get(i)?, *y.get(i + 1)?);
    let is_max = b >= a && b >= c;
    let is_min = b <= a && b <= c;
    if !(is_max || is_min) {
        return None;
    }
    let den = a - 2.0 * b + c;
    if den == 0.0 {
        return Some((i as f64, b));
    }
    let delta = (0.5 * (a - c) / den).clamp(-0.5, 0.5);
    Some((i as f64 + delta, b - 0.25 * (a - c) * delta))
}

/// Index of the largest value of `y` (the first on ties; NaN never wins); `None` if empty or all NaN.
pub fn argmax(y: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, &v) in y.iter().enumerate() {
        if !v.is_nan() && best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// Index of the smallest value of `y` (the first on ties; NaN never wins); `None` if empty or all NaN.
pub fn argmin(y: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, &v) in y.iter().enumerate() {
        if !v.is_nan() && best.is_none_or(|(_, b)| v < b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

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
        assert_eq!(argmax(&[]), None);
        assert_eq!(argmax(&[f64::NAN]), None);
    }
}
