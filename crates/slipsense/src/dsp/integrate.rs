//! Cumulative trapezoidal integration (scipy `integrate.cumulative_trapezoid(y, x, initial=0)`),
//! used for the vertical velocity `v_z` of METHOD.md §3.3:
//! `I[0] = 0`, `I[k] = I[k-1] + (x[k] - x[k-1]) * (y[k] + y[k-1]) / 2`.

use super::DspError;

/// `out[k] = sum_{j<=k} (x[j] - x[j-1]) * (y[j] + y[j-1]) / 2`, `out[0] = 0`, for any increasing
/// abscissae `x`. Errors when the lengths differ.
pub fn cumulative_trapezoid_into(y: &[f64], x: &[f64], out: &mut [f64]) -> Result<(), DspError> {
    if x.len() != y.len() || out.len() != y.len() {
        return Err(DspError::LengthMismatch { input: y.len(), output: x.len().min(out.len()) });
    }
    let mut acc = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    for ((&yk, &xk), o) in y.iter().zip(x).zip(out.iter_mut()) {
        if let Some((xp, yp)) = prev {
            acc += (xk - xp) * (yk + yp) * 0.5;
        }
        *o = acc;
        prev = Some((xk, yk));
    }
    Ok(())
}

/// [`cumulative_trapezoid_into`] returning a new vector.
pub fn cumulative_trapezoid(y: &[f64], x: &[f64]) -> Result<Vec<f64>, DspError> {
    let mut out = vec![0.0; y.len()];
    cumulative_trapezoid_into(y, x, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_a_line_exactly_on_uneven_steps() {
        // y = 2x + 1 integrates to x^2 + x (trapezoid exact for lines).
        let x = [0.0, 0.1, 0.35, 0.4, 1.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v + 1.0).collect();
        let i = cumulative_trapezoid(&y, &x).unwrap();
        for (xv, iv) in x.iter().zip(&i) {
            assert!((iv - (xv * xv + xv)).abs() < 1e-15, "{xv}: {iv}");
        }
    }

    #[test]
    fn length_mismatch_is_an_error() {
        assert!(cumulative_trapezoid(&[1.0, 2.0], &[0.0]).is_err());
        assert_eq!(cumulative_trapezoid(&[], &[]).unwrap(), Vec::<f64>::new());
    }
}
