//! Small numerical tools of steps 5-8: the vertex of a parabola through three points, the
//! sub-sample refinement of an extreme, argmax/argmin, and the least-squares parabola.

use crate::Real;

// Sub-sample refinement of an extreme: the vertex of the parabola through three points
// (METHOD.md §3.3, points B and D of `v_z`; also the `z_min`, `z_lp`, `z_tp` features).
//
// Through `(x0, y0), (x1, y1), (x2, y2)` with divided differences
// `d01 = (y1 - y0)/(x1 - x0)`, `d12 = (y2 - y1)/(x2 - x1)`, `d012 = (d12 - d01)/(x2 - x0)`,
// the parabola `f(x) = y0 + (x - x0)*d01 + (x - x0)*(x - x1)*d012` has its vertex at
// `x* = (x0 + x1)/2 - d01/(2*d012)`. For unit spacing around index `i` this is the classic
// `i + (y[i-1] - y[i+1]) / (2*(y[i-1] - 2*y[i] + y[i+1]))`.

/// The vertex `(x*, f(x*))` of the parabola through three points with distinct increasing
/// abscissae. `None` if the points are collinear (no vertex), the abscissae are not increasing,
/// or a value is not finite.
pub fn parabola_vertex<R: Real>(p0: (R, R), p1: (R, R), p2: (R, R)) -> Option<(R, R)> {
    let ((x0, y0), (x1, y1), (x2, y2)) = (p0, p1, p2);
    if !(x0 < x1 && x1 < x2) {
        return None;
    }
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let d012 = (d12 - d01) / (x2 - x0);
    if d012 == R::ZERO || !d012.is_finite() || !d01.is_finite() {
        return None;
    }
    let x = R::of(0.5) * (x0 + x1) - d01 / (R::TWO * d012);
    let y = y0 + (x - x0) * d01 + (x - x0) * (x - x1) * d012;
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

/// Refine the extreme of `y` at index `i` (unit spacing): returns `(i + delta, value)` with
/// `delta` in `[-0.5, 0.5]` when `y[i]` is a strict or flat local extreme, else `None` (also when
/// `i` is the first or last index).
pub fn refine_extreme<R: Real>(y: &[R], i: usize) -> Option<(R, R)> {
    let (a, b, c) = (*y.get(i.checked_sub(1)?)?, *y.get(i)?, *y.get(i + 1)?);
    let is_max = b >= a && b >= c;
    let is_min = b <= a && b <= c;
    if !(is_max || is_min) {
        return None;
    }
    let den = a - R::TWO * b + c;
    if den == R::ZERO {
        return Some((R::of_usize(i), b));
    }
    let delta = (R::of(0.5) * (a - c) / den).clamp(R::of(-0.5), R::of(0.5));
    Some((R::of_usize(i) + delta, b - R::of(0.25) * (a - c) * delta))
}

/// Index of the largest value of `y` (the first on ties; NaN never wins); `None` if empty or all NaN.
pub fn argmax<R: Real>(y: &[R]) -> Option<usize> {
    let mut best: Option<(usize, R)> = None;
    for (i, &v) in y.iter().enumerate() {
        if !v.is_nan() && best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// Index of the smallest value of `y` (the first on ties; NaN never wins); `None` if empty or all NaN.
pub fn argmin<R: Real>(y: &[R]) -> Option<usize> {
    let mut best: Option<(usize, R)> = None;
    for (i, &v) in y.iter().enumerate() {
        if !v.is_nan() && best.is_none_or(|(_, b)| v < b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

// Least-squares parabola `y = c0 + c1 x + c2 x^2`: the normal-equation moments summed point by
// point, solved by Cramer's rule on the 3x3 system. Used for the encoder angle model of each
// revolution and for the detrending of the double-integrated vertical deformation. Callers scale
// `x` to about [-1, 1] for conditioning.

/// The running moments `sum x^k` (k = 0..4) and `sum x^k y` (k = 0..2).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ParabolaFit<R> {
    m: [R; 5],
    v: [R; 3],
}

impl<R: Real> ParabolaFit<R> {
    /// Add one point.
    #[inline]
    pub fn add(&mut self, x: R, y: R) {
        let x2 = x * x;
        self.m[0] += R::ONE;
        self.m[1] += x;
        self.m[2] += x2;
        self.m[3] += x2 * x;
        self.m[4] += x2 * x2;
        self.v[0] += y;
        self.v[1] += x * y;
        self.v[2] += x2 * y;
    }

    /// The determinant of the normal equations (0 for fewer than three distinct x).
    pub fn determinant(&self) -> R {
        det3(self.matrix())
    }

    /// The coefficients `(c0, c1, c2)`; non-finite when [`ParabolaFit::determinant`] is 0.
    pub fn solve(&self) -> (R, R, R) {
        let a = self.matrix();
        let d = det3(a);
        let col = |j: usize| {
            let mut b = a;
            for (row, vi) in b.iter_mut().zip(self.v) {
                row[j] = vi;
            }
            det3(b) / d
        };
        (col(0), col(1), col(2))
    }

    fn matrix(&self) -> [[R; 3]; 3] {
        let m = &self.m;
        [[m[0], m[1], m[2]], [m[1], m[2], m[3]], [m[2], m[3], m[4]]]
    }
}

fn det3<R: Real>(a: [[R; 3]; 3]) -> R {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}
