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
//! The scaler is used for ANN, GBM and SVR inputs; RF uses raw values (METHOD.md §4). The target
//! is never min-max scaled.

use super::{LearnError, Matrix};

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

    /// Apply `(x - min) / (max - min)` column by column; a constant training column gives `0`.
    ///
    /// Zero rows are allowed (an empty result). Errors: [`LearnError::Shape`] if `x` has another
    /// number of columns than the training rows, [`LearnError::NonFinite`] on a NaN or infinite
    /// value.
    pub fn transform(&self, x: &Matrix) -> Result<Matrix, LearnError> {
        let n_cols = self.n_cols();
        if x.n_cols() != n_cols || self.max.len() != n_cols {
            return Err(LearnError::Shape {
                what: "min-max scaler input columns",
                expected: n_cols,
                got: x.n_cols(),
            });
        }
        if let Some(k) = x.as_slice().iter().position(|v| !v.is_finite()) {
            return Err(LearnError::NonFinite {
                what: "input",
                row: k / n_cols.max(1),
                col: k % n_cols.max(1),
            });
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

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: &[&[f64]]) -> Matrix {
        let n_cols = rows.first().map_or(0, |r| r.len());
        Matrix::new(
            rows.iter().flat_map(|r| r.iter().copied()).collect(),
            rows.len(),
            n_cols,
        )
        .unwrap()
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
        assert!(matches!(
            MinMaxScaler::fit(&Matrix::new(vec![], 0, 3).unwrap()),
            Err(LearnError::Empty)
        ));
        let s = MinMaxScaler::fit(&m(&[&[0.0, 1.0], &[1.0, 2.0]])).unwrap();
        assert!(matches!(
            s.transform(&m(&[&[0.0, 1.0, 2.0]])),
            Err(LearnError::Shape {
                expected: 2,
                got: 3,
                ..
            })
        ));
        // zero rows of the right width are fine
        assert_eq!(
            s.transform(&Matrix::new(vec![], 0, 2).unwrap())
                .unwrap()
                .n_rows(),
            0
        );
    }

    #[test]
    fn serde_round_trip() {
        let s = MinMaxScaler::fit(&m(&[&[0.1, 1.0], &[0.7, 2.0]])).unwrap();
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<MinMaxScaler>(&text).unwrap(), s);
    }
}
