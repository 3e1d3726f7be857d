//! Error metrics (METHOD.md §6).
//!
//! The paper's headline is the NRMS error, normalised by the range of the reference values of
//! the rows evaluated:
//!
//! `NRMS = 100 * RMSE / (max(y) - min(y))`, `RMSE = sqrt(mean((y - yhat)^2))`.
//!
//! The paper does not define its normalisation, so we also report the RMSE in slip percentage
//! points (`100 * RMSE`, slip being a ratio), and NRMS by the standard deviation of `y`
//! (`n - 1`, as R's `sd`) and by the RMS of `y`.

use super::EvalError;

/// The metrics of one evaluation (one fit's test rows, or one fold).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    /// Rows evaluated.
    pub n: usize,
    /// NRMS by range, %: `100 * RMSE / (max(y) - min(y))` (the paper's headline).
    pub nrms_pct: f64,
    /// RMSE in slip percentage points: `100 * RMSE`.
    pub rmse_pp: f64,
    /// NRMS by the standard deviation of y (n - 1), %.
    pub nrms_sd_pct: f64,
    /// NRMS by the RMS of y, %.
    pub nrms_rms_pct: f64,
}

impl Metrics {
    /// Compute the metrics of predictions `y_hat` against references `y`.
    ///
    /// An error when the lengths differ, there are fewer than two rows, a value is not finite,
    /// or `y` is constant (its range, and so the NRMS, is undefined).
    pub fn compute(y: &[f64], y_hat: &[f64]) -> Result<Metrics, EvalError> {
        if y.len() != y_hat.len() {
            return Err(EvalError::Length { expected: y.len(), got: y_hat.len() });
        }
        let n = y.len();
        if n < 2 {
            return Err(EvalError::TooFewRows { what: "metrics", n, need: 2 });
        }
        if let Some(i) = y.iter().chain(y_hat).position(|v| !v.is_finite()) {
            return Err(EvalError::NonFinite { index: i % n });
        }
        let nf = n as f64;
        let sse: f64 = y.iter().zip(y_hat).map(|(a, b)| (a - b) * (a - b)).sum();
        let rmse = (sse / nf).sqrt();
        let (lo, hi) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let range = hi - lo;
        if range <= 0.0 {
            return Err(EvalError::ConstantReference { value: lo });
        }
        let mean = y.iter().sum::<f64>() / nf;
        let sd = (y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (nf - 1.0)).sqrt();
        let rms = (y.iter().map(|v| v * v).sum::<f64>() / nf).sqrt();
        Ok(Metrics {
            n,
            nrms_pct: 100.0 * rmse / range,
            rmse_pp: 100.0 * rmse,
            nrms_sd_pct: 100.0 * rmse / sd,
            nrms_rms_pct: 100.0 * rmse / rms,
        })
    }
}

/// Mean and sample variance (n - 1) of values, e.g. per-fold NRMS.
pub fn mean_var(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 { values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nrms_by_hand() {
        // y range 4, errors (1, -1, 0, 0): RMSE = sqrt(2/4).
        let y = [0.0, 1.0, 2.0, 4.0];
        let p = [1.0, 0.0, 2.0, 4.0];
        let m = Metrics::compute(&y, &p).unwrap();
        let rmse = 0.5f64.sqrt();
        assert!((m.nrms_pct - 100.0 * rmse / 4.0).abs() < 1e-12);
        assert!((m.rmse_pp - 100.0 * rmse).abs() < 1e-12);
        let sd = ((1.75f64.powi(2) + 0.75f64.powi(2) + 0.25f64.powi(2) + 2.25f64.powi(2)) / 3.0).sqrt();
        assert!((m.nrms_sd_pct - 100.0 * rmse / sd).abs() < 1e-12);
        let rms = (21.0f64 / 4.0).sqrt();
        assert!((m.nrms_rms_pct - 100.0 * rmse / rms).abs() < 1e-12);
    }

    #[test]
    fn perfect_prediction_is_zero() {
        let y = [0.01, -0.02, 0.03];
        assert_eq!(Metrics::compute(&y, &y).unwrap().nrms_pct, 0.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(matches!(Metrics::compute(&[1.0, 2.0], &[1.0]), Err(EvalError::Length { .. })));
        assert!(matches!(Metrics::compute(&[1.0], &[1.0]), Err(EvalError::TooFewRows { .. })));
        assert!(matches!(Metrics::compute(&[1.0, 1.0], &[1.0, 2.0]), Err(EvalError::ConstantReference { .. })));
        assert!(matches!(Metrics::compute(&[1.0, f64::NAN], &[1.0, 2.0]), Err(EvalError::NonFinite { index: 1 })));
    }

    #[test]
    fn mean_var_matches_r() {
        // R: mean(c(1,2,4)) = 2.333.., var(c(1,2,4)) = 2.333..
        let (m, v) = mean_var(&[1.0, 2.0, 4.0]);
        assert!((m - 7.0 / 3.0).abs() < 1e-15);
        assert!((v - 7.0 / 3.0).abs() < 1e-15);
    }
}
