//! Least-squares parabola `y = c0 + c1 x + c2 x^2`: the normal-equation moments summed point by
//! point, solved by Cramer's rule on the 3x3 system. Used for the encoder angle model of each
//! revolution and for the detrending of the double-integrated vertical deformation. Callers scale
//! `x` to about [-1, 1] for conditioning.

/// The running moments `sum x^k` (k = 0..4) and `sum x^k y` (k = 0..2).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ParabolaFit {
    m: [f64; 5],
    v: [f64; 3],
}

impl ParabolaFit {
    /// Add one point.
    #[inline]
    pub fn add(&mut self, x: f64, y: f64) {
        let x2 = x * x;
        self.m[0] += 1.0;
        self.m[1] += x;
        self.m[2] += x2;
        self.m[3] += x2 * x;
        self.m[4] += x2 * x2;
        self.v[0] += y;
        self.v[1] += x * y;
        self.v[2] += x2 * y;
    }

    /// The determinant of the normal equations (0 for fewer than three distinct x).
    pub fn determinant(&self) -> f64 {
        det3(self.matrix())
    }

    /// The coefficients `(c0, c1, c2)`; non-finite when [`ParabolaFit::determinant`] is 0.
    pub fn solve(&self) -> (f64, f64, f64) {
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

    fn matrix(&self) -> [[f64; 3]; 3] {
        let m = &self.m;
        [[m[0], m[1], m[2]], [m[1], m[2], m[3]], [m[2], m[3], m[4]]]
    }
}

fn det3(a: [[f64; 3]; 3]) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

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
