//! Linear interpolation (numpy `interp` inside the data range):
//! `f(x) = f[i] + (x - x[i]) * (f[i+1] - f[i]) / (x[i+1] - x[i])` for `x[i] <= x <= x[i+1]`.

/// Linear interpolation between two points; `x0 != x1`.
#[inline]
pub fn lerp(x0: f64, y0: f64, x1: f64, y1: f64, x: f64) -> f64 {
    y0 + (x - x0) * (y1 - y0) / (x1 - x0)
}

/// `fp` (sampled at increasing `xp`) linearly interpolated at `x`, by binary search. `None` when
/// `x` lies outside `[xp[0], xp[last]]`, is NaN, or the slices are empty or of different lengths;
/// a single point gives its value at exactly that abscissa.
pub fn interp_linear(xp: &[f64], fp: &[f64], x: f64) -> Option<f64> {
    if xp.len() != fp.len() || xp.is_empty() || x.is_nan() {
        return None;
    }
    let (first, last) = (*xp.first()?, *xp.last()?);
    if x < first || x > last {
        return None;
    }
    // The first index with xp[i] > x; x lies in [xp[i-1], xp[i]].
    let i = xp.partition_point(|&v| v <= x);
    if i == 0 {
        return fp.first().copied();
    }
    if i >= xp.len() {
        return fp.last().copied();
    }
    let (x0, x1, y0, y1) = (*xp.get(i - 1)?, *xp.get(i)?, *fp.get(i - 1)?, *fp.get(i)?);
    Some(lerp(x0, y0, x1, y1, x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_inside_and_refuses_outside() {
        let xp = [0.0, 1.0, 3.0];
        let fp = [1.0, 3.0, -1.0];
        assert_eq!(interp_linear(&xp, &fp, 0.5), Some(2.0));
        assert_eq!(interp_linear(&xp, &fp, 2.0), Some(1.0));
        assert_eq!(interp_linear(&xp, &fp, 0.0), Some(1.0));
        assert_eq!(interp_linear(&xp, &fp, 3.0), Some(-1.0));
        assert_eq!(interp_linear(&xp, &fp, 1.0), Some(3.0));
        assert_eq!(interp_linear(&xp, &fp, -0.1), None);
        assert_eq!(interp_linear(&xp, &fp, 3.1), None);
        assert_eq!(interp_linear(&xp, &fp, f64::NAN), None);
        assert_eq!(interp_linear(&[], &[], 0.0), None);
        assert_eq!(interp_linear(&[2.0], &[5.0], 2.0), Some(5.0));
    }
}
