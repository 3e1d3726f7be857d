//! Longitudinal force: Pacejka's Magic Formula for pure longitudinal slip (SIMULATOR.md, "Slip and
//! force"; Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., section 4.3.2).
//!
//! ```text
//! Fx(kappa) = D sin(C atan(B kappa - E (B kappa - atan(B kappa))))
//! dfz = (Fz - Fz0) / Fz0
//! D   = mu * mu_x(Fz) * Fz,       mu_x(Fz) = peak_mu * (1 + peak_mu_load_slope * dfz)
//! Kx  = B C D = Fz * (stiffness_per_load + stiffness_load_slope * dfz)
//! E   = (B kp - tan(pi / (2C))) / (B kp - atan(B kp))
//! ```
//!
//! `mu` is the plan's friction level (dry 1.0, wet about 0.6). `E` is solved per load and per side
//! (driving `kappa >= 0`, braking `kappa < 0`, as MF's `pEx4` lets it differ) so that the force
//! peaks exactly at the slip `kp` (`peak_slip_driving`, `peak_slip_braking`): the sine peaks where
//! its argument is `pi/2`, i.e. where `B k - E (B k - atan(B k)) = tan(pi/(2C))`.

use super::plan::ForceParams;
use super::SimError;

/// The Magic Formula coefficients at one load and friction level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagicFormula {
    /// Stiffness factor B.
    pub b: f64,
    /// Shape factor C.
    pub c: f64,
    /// Peak value D, N.
    pub d: f64,
    /// Curvature factor E for driving (`kappa >= 0`).
    pub e_driving: f64,
    /// Curvature factor E for braking (`kappa < 0`).
    pub e_braking: f64,
}

impl MagicFormula {
    /// The coefficients at load `fz_n` (N) and friction level `mu`.
    ///
    /// Fails when the requested peak slip cannot be reached with `E <= 1` (the formula's validity
    /// limit), which happens for a very low friction level or a very large peak slip.
    pub fn new(p: &ForceParams, fz_n: f64, mu: f64) -> Result<MagicFormula, SimError> {
        let dfz = (fz_n - p.nominal_load_n) / p.nominal_load_n;
        let mu_x = p.peak_mu * (1.0 + p.peak_mu_load_slope * dfz);
        let d = mu * mu_x * fz_n;
        let kx = fz_n * (p.stiffness_per_load + p.stiffness_load_slope * dfz);
        let c = p.shape_c;
        if !(d > 0.0 && kx > 0.0) {
            return Err(SimError::MagicFormula {
                fz_n,
                mu,
                what: format!("peak force D = {d} N and slip stiffness Kx = {kx} N must be positive"),
            });
        }
        let b = kx / (c * d);
        let target = (std::f64::consts::PI / (2.0 * c)).tan();
        let e_for = |kp: f64| -> Result<f64, SimError> {
            let bk = b * kp;
            let e = (bk - target) / (bk - bk.atan());
            if e.is_finite() && e <= 1.0 {
                Ok(e)
            } else {
                Err(SimError::MagicFormula {
                    fz_n,
                    mu,
                    what: format!("a force peak at slip {kp} needs curvature E = {e} (must be <= 1)"),
                })
            }
        };
        Ok(MagicFormula { b, c, d, e_driving: e_for(p.peak_slip_driving)?, e_braking: e_for(p.peak_slip_braking)? })
    }

    /// The longitudinal force, N, at slip ratio `kappa`.
    pub fn fx(&self, kappa: f64) -> f64 {
        let e = if kappa >= 0.0 { self.e_driving } else { self.e_braking };
        let x = self.b * kappa;
        self.d * (self.c * (x - e * (x - x.atan())).atan()).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argmax(mf: &MagicFormula, lo: f64, hi: f64, sign: f64) -> f64 {
        let n = 60_000;
        (0..=n)
            .map(|i| lo + (hi - lo) * i as f64 / n as f64)
            .max_by(|a, b| (sign * mf.fx(*a)).total_cmp(&(sign * mf.fx(*b))))
            .unwrap()
    }

    // SIMULATOR.md: "C ~1.58, mu ~1.0-1.07, slip stiffness Kx/Fz ~20-23, force peak at kappa ~0.12-0.13".
    #[test]
    fn passenger_tire_set_at_the_three_loads() {
        let p = ForceParams::default();
        for fz in [2680.0, 4020.0, 5360.0] {
            let mf = MagicFormula::new(&p, fz, 1.0).unwrap();
            let peak = mf.d / fz;
            assert!((1.0..=1.07).contains(&peak), "mu {peak}");
            let kx = mf.b * mf.c * mf.d / fz;
            assert!((20.0..=23.0).contains(&kx), "Kx/Fz {kx}");
            // finite-difference slope at 0 equals B C D (analytic), to 1e-6 relative
            let h = 1e-7;
            let slope = (mf.fx(h) - mf.fx(-h)) / (2.0 * h);
            assert!((slope / (mf.b * mf.c * mf.d) - 1.0).abs() < 1e-6);
            // peaks at the requested slips, to the 1e-5 grid
            assert!((argmax(&mf, 0.0, 0.3, 1.0) - 0.12).abs() < 1e-5);
            assert!((argmax(&mf, -0.3, 0.0, -1.0) + 0.13).abs() < 1e-5);
            assert!((mf.fx(0.12) - mf.d).abs() < 1e-9 * mf.d);
        }
    }

    #[test]
    fn friction_level_scales_the_peak() {
        let p = ForceParams::default();
        let dry = MagicFormula::new(&p, 4020.0, 1.0).unwrap();
        let wet = MagicFormula::new(&p, 4020.0, 0.6).unwrap();
        assert!((wet.fx(0.12) / dry.fx(0.12) - 0.6).abs() < 1e-12);
    }

    #[test]
    fn unreachable_peak_is_an_error() {
        let p = ForceParams { peak_slip_driving: 0.5, ..ForceParams::default() };
        let e = MagicFormula::new(&p, 4020.0, 0.2).unwrap_err();
        assert!(e.to_string().contains("0.5"), "{e}");
    }
}
