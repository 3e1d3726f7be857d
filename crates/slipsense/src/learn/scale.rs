//! Min-max normalisation of the inputs (paper eq. 2, METHOD.md §4).
//!
//! Each input column `j` is mapped by
//!
//! ```text
//! x'_j = (x_j - min_j) / (max_j - min_j)
//! ```
//!
//! with `min_j` and `max_j` taken over the **training rows only**; the fitted [`MinMaxScaler`] is
//! stored in the model file (serde) and applied unchanged to any later rows, so rows outside the
//! training range map outside `[0, 1]` (no clipping). A column that is constant on the training
//! rows (`max_j == min_j`) has no range to divide by: it maps to `0` for every row, training or
//! not, so it carries no information into the regressor (as it carried none in training).
//!
//! The scaler is used for ANN, GBM and SVR inputs; RF uses raw values (METHOD.md §4).
//!
//! The **target** is min-max scaled for the ANN only ([`TargetScaler`], METHOD.md §4): R
//! `neuralnet`'s usual workflow scales the whole data frame, slip included, and Rprop+'s stopping
//! rule (max |gradient| < threshold) is absolute, so the target's units decide when it stops.
//! Predictions are mapped back by `v * (max - min) + min`. GBM and RF are unchanged by an affine
//! map of the target, and SVR z-scores it itself (e1071).

use super::{check_value, LearnError, Matrix, ModelFault};

/// A per-column min-max scaler fitted on training rows (paper eq. 2).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MinMaxScaler {
    min: Vec<f64>,
    max: Vec<f64>,
}

impl MinMaxScaler {
    /// Fit on the training rows `x`: the minimum and maximum of every column.
    ///
    /// Errors: [`LearnError::Empty`] without rows or columns, [`LearnError::NonFinite`] on a NaN
    /// or infinite value (naming its row and column).
    pub fn fit(x: &Matrix) -> Result<MinMaxScaler, LearnError> {
        x.check_finite()?;
        let n_cols = x.n_cols();
        let mut min = vec![f64::INFINITY; n_cols];
        let mut max = vec![f64::NEG_INFINITY; n_cols];
        for row in x.as_slice().chunks_exact(n_cols) {
            for ((v, lo), hi) in row.iter().zip(min.iter_mut()).zip(max.iter_mut()) {
                *lo = lo.min(*v);
                *hi = hi.max(*v);
            }
        }
        Ok(MinMaxScaler { min, max })
    }

    /// Number of input columns the scaler was fitted on.
    pub fn n_cols(&self) -> usize {
        self.min.len()
    }

    /// Per-column training minima.
    pub fn min(&self) -> &[f64] {
        &self.min
    }

    /// Per-column training maxima.
    pub fn max(&self) -> &[f64] {
        &self.max
    }

    /// For a loaded model: an error unless there are `n_inputs` minima and maxima, each finite,
    /// `min <= max` (equal for a constant column, which is valid) and the range finite. The
    /// place is `scaler column J`.
    pub fn validate(&self, n_inputs: usize) -> Result<(), ModelFault> {
        if self.min.len() != n_inputs || self.max.len() != n_inputs {
            return Err(ModelFault::new(
                "scaler",
                format!("{} minima and {} maxima for {n_inputs} inputs", self.min.len(), self.max.len()),
            ));
        }
        for (j, (lo, hi)) in self.min.iter().zip(&self.max).enumerate() {
            check_range(&format!("scaler column {j}"), *lo, *hi, f64::MAX)?;
        }
        Ok(())
    }

    /// Apply `(x - min) / (max - min)` column by column; a constant training column gives `0`.
    ///
    /// Zero rows are allowed (an empty result). Errors: [`LearnError::Shape`] if `x` has another
    /// number of columns than the training rows, [`LearnError::NonFinite`] on a NaN or infinite
    /// value.
    pub fn transform(&self, x: &Matrix) -> Result<Matrix, LearnError> {
        let n_cols = self.n_cols();
        if x.n_cols() != n_cols || self.max.len() != n_cols {
            return Err(LearnError::Shape { what: "min-max scaler input columns", expected: n_cols, got: x.n_cols() });
        }
        if let Some(k) = x.as_slice().iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "input", row: k / n_cols.max(1), col: k % n_cols.max(1) });
        }
        let mut data = Vec::with_capacity(x.as_slice().len());
        if n_cols > 0 {
            for row in x.as_slice().chunks_exact(n_cols) {
                for ((v, lo), hi) in row.iter().zip(&self.min).zip(&self.max) {
                    let range = hi - lo;
                    data.push(if range > 0.0 { (v - lo) / range } else { 0.0 });
                }
            }
        }
        Matrix::new(data, x.n_rows(), n_cols)
    }
}

/// The ANN's target scaler: slip min-max mapped to `[0, 1]` on the training rows (METHOD.md §4),
/// predictions mapped back. A constant training target has no range: it scales to `0` and every
/// prediction maps back to that constant (`v * 0 + min`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TargetScaler {
    min: f64,
    max: f64,
}

impl TargetScaler {
    /// The identity map (`min = 0`, `max = 1`: both directions exact), what a model file written
    /// before the target was scaled means.
    pub const IDENTITY: TargetScaler = TargetScaler { min: 0.0, max: 1.0 };

    /// Fit on the training targets `y`.
    ///
    /// Errors: [`LearnError::Empty`] without values, [`LearnError::NonFinite`] on a NaN or
    /// infinite one (naming its row), or a range that overflows.
    pub fn fit(y: &[f64]) -> Result<TargetScaler, LearnError> {
        if y.is_empty() {
            return Err(LearnError::Empty);
        }
        if let Some(row) = y.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite { what: "target", row, col: 0 });
        }
        let min = y.iter().copied().fold(f64::INFINITY, f64::min);
        let max = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !(max - min).is_finite() {
            return Err(LearnError::NonFinite { what: "target range", row: 0, col: 0 });
        }
        Ok(TargetScaler { min, max })
    }

    /// For a loaded model: an error unless `min <= max`, both finite and within `bound`, with a
    /// finite range. The place is `target scaler`.
    pub fn validate(&self, bound: f64) -> Result<(), ModelFault> {
        check_range("target scaler", self.min, self.max, bound)
    }

    /// Smallest training target.
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Largest training target.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// `(y - min) / (max - min)`, `0` for a constant training target.
    pub fn scale(&self, y: &[f64]) -> Vec<f64> {
        let range = self.max - self.min;
        y.iter().map(|v| if range > 0.0 { (v - self.min) / range } else { 0.0 }).collect()
    }

    /// `v * (max - min) + min`: a prediction on the scaled target back in the target's units.
    pub fn unscale(&self, v: &mut [f64]) {
        let range = self.max - self.min;
        for p in v {
            *p = *p * range + self.min;
        }
    }
}

/// `lo <= hi`, both finite and within `bound`, and `hi - lo` finite.
fn check_range(place: &str, lo: f64, hi: f64, bound: f64) -> Result<(), ModelFault> {
    check_value(place, "min", lo, bound)?;
    check_value(place, "max", hi, bound)?;
    if lo > hi {
        return Err(ModelFault::new(place, format!("min {lo:e} above max {hi:e}")));
    }
    if !(hi - lo).is_finite() {
        return Err(ModelFault::new(place, format!("range {lo:e} to {hi:e} overflows")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: &[&[f64]]) -> Matrix {
        let n_cols = rows.first().map_or(0, |r| r.len());
        Matrix::new(rows.iter().flat_map(|r| r.iter().copied()).collect(), rows.len(), n_cols).unwrap()
    }

    #[test]
    fn known_values() {
        // paper eq. 2 by hand: column 0 spans [1, 5], column 1 spans [-2, 2]
        let x = m(&[&[1.0, -2.0], &[3.0, 0.0], &[5.0, 2.0]]);
        let s = MinMaxScaler::fit(&x).unwrap();
        assert_eq!(s.min(), &[1.0, -2.0]);
        assert_eq!(s.max(), &[5.0, 2.0]);
        let t = s.transform(&x).unwrap();
        let want = [0.0, 0.0, 0.5, 0.5, 1.0, 1.0];
        for (a, b) in t.as_slice().iter().zip(want) {
            assert!((a - b).abs() <= 1e-15, "{a} vs {b}");
        }
    }

    #[test]
    fn fitted_on_training_rows_only() {
        let train = m(&[&[0.0, 10.0], &[2.0, 20.0]]);
        let test = m(&[&[4.0, 5.0], &[-1.0, 15.0]]);
        let s = MinMaxScaler::fit(&train).unwrap();
        let t = s.transform(&test).unwrap();
        // (4-0)/2 = 2, (5-10)/10 = -0.5, (-1-0)/2 = -0.5, (15-10)/10 = 0.5: outside [0, 1] kept
        let want = [2.0, -0.5, -0.5, 0.5];
        for (a, b) in t.as_slice().iter().zip(want) {
            assert!((a - b).abs() <= 1e-15, "{a} vs {b}");
        }
    }

    #[test]
    fn constant_column_maps_to_zero() {
        let train = m(&[&[3.0, 1.0], &[3.0, 2.0]]);
        let s = MinMaxScaler::fit(&train).unwrap();
        let t = s.transform(&m(&[&[3.0, 1.5], &[7.0, 1.0]])).unwrap();
        assert_eq!(t.as_slice(), &[0.0, 0.5, 0.0, 0.0]);
    }

    #[test]
    fn nan_and_infinity_rejected() {
        let bad = m(&[&[0.0, 1.0], &[f64::NAN, 2.0]]);
        match MinMaxScaler::fit(&bad) {
            Err(LearnError::NonFinite { row: 1, col: 0, .. }) => {}
            other => panic!("{other:?}"),
        }
        let s = MinMaxScaler::fit(&m(&[&[0.0, 1.0], &[1.0, 2.0]])).unwrap();
        match s.transform(&m(&[&[0.0, f64::INFINITY]])) {
            Err(LearnError::NonFinite { row: 0, col: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn empty_and_wrong_columns_rejected() {
        assert!(matches!(MinMaxScaler::fit(&Matrix::new(vec![], 0, 3).unwrap()), Err(LearnError::Empty)));
        let s = MinMaxScaler::fit(&m(&[&[0.0, 1.0], &[1.0, 2.0]])).unwrap();
        assert!(matches!(s.transform(&m(&[&[0.0, 1.0, 2.0]])), Err(LearnError::Shape { expected: 2, got: 3, .. })));
        // zero rows of the right width are fine
        assert_eq!(s.transform(&Matrix::new(vec![], 0, 2).unwrap()).unwrap().n_rows(), 0);
    }

    #[test]
    fn serde_round_trip() {
        let s = MinMaxScaler::fit(&m(&[&[0.1, 1.0], &[0.7, 2.0]])).unwrap();
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<MinMaxScaler>(&text).unwrap(), s);
    }

    #[test]
    fn target_scaler_known_values_and_inverse() {
        // slip as a ratio, -0.04 to 0.02: -0.04 -> 0, 0.02 -> 1, -0.01 -> 0.5
        let y = [-0.04, 0.02, -0.01];
        let t = TargetScaler::fit(&y).unwrap();
        assert_eq!((t.min(), t.max()), (-0.04, 0.02));
        let s = t.scale(&y);
        for (a, b) in s.iter().zip([0.0, 1.0, 0.5]) {
            assert!((a - b).abs() <= 1e-15, "{a} vs {b}");
        }
        let mut back = s.clone();
        t.unscale(&mut back);
        for (a, b) in back.iter().zip(y) {
            assert!((a - b).abs() <= 1e-17, "{a} vs {b}");
        }
        // outside the training range maps outside [0, 1] both ways, no clipping
        let mut v = vec![1.5, -0.5];
        t.unscale(&mut v);
        assert!((v[0] - 0.05).abs() <= 1e-17 && (v[1] + 0.07).abs() <= 1e-17, "{v:?}");
    }

    #[test]
    fn target_scaler_identity_constant_and_bad_input() {
        let mut v = vec![0.123, -7.5, 1e-300];
        TargetScaler::IDENTITY.unscale(&mut v);
        assert_eq!(v, [0.123, -7.5, 1e-300]);
        assert_eq!(TargetScaler::IDENTITY.scale(&v), v);
        let c = TargetScaler::fit(&[0.03, 0.03]).unwrap();
        assert_eq!(c.scale(&[0.03, 0.5]), [0.0, 0.0]);
        let mut p = vec![0.7];
        c.unscale(&mut p);
        assert_eq!(p, [0.03]);
        assert!(matches!(TargetScaler::fit(&[]), Err(LearnError::Empty)));
        assert!(matches!(TargetScaler::fit(&[0.1, f64::NAN]), Err(LearnError::NonFinite { row: 1, .. })));
        assert!(matches!(TargetScaler::fit(&[-f64::MAX, f64::MAX]), Err(LearnError::NonFinite { .. })));
    }
}
