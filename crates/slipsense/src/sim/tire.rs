//! The tire: contact-patch geometry, the inner liner's deformed shape and the specific force of a
//! point glued to it (SIMULATOR.md, "Tire", "Contact patch", "Accelerations", "Slip and force").
//!
//! ## Patch geometry
//! ```text
//! delta = Fz / kz                      vertical deflection
//! Re    = R0 - delta / 3               effective rolling radius
//! a_len = R0 (q1 sqrt(delta/R0) + q2 delta/R0)          half contact length (MF 6.x)
//! h     = r_l - liner_deflection_ratio * delta          liner depth below the axle at the centre
//! a     = atan(a_len / h)              patch half-angle seen from the axle at the liner
//! ```
//! With `rolling_radius = "mf-tyre"` (TNO MF-Tyre 6.1, SIMULATOR.md "Rolling radius") instead:
//! ```text
//! Cz    = kz (1 + Q_V2 V/V0)           vertical stiffness, growing with speed
//! delta = Fz / Cz
//! Re    = R0 (Q_RE0 + Q_V1 (V/V0)^2) - (Fz0/Cz) (D atan(B rho_d) + F rho_d),  rho_d = delta Cz / Fz0
//! ```
//! at the run's nominal belt speed `V` (free rolling: `Omega R0 ~ V`): Re moves by about 1.2 mm
//! over 2680-5360 N where `R0 - delta/3` moves 3.9 mm.
//! The liner is not a rigid circle cut by the ground: the cut would give 15-23 deg, not the
//! 9-14 deg that these lengths imply. Outside the patch the carcass takes up the deflection over a
//! bending zone.
//!
//! ## Liner shape
//! `phi` is the angle of the liner point from the patch centre, positive on the trailing side
//! (later in time). Its radius is `r(phi) = r_l - D(|phi|) - b cos^4(pi phi / (2a))` (the buckle
//! term only for `|phi| < a`), with the side deflection `D(x)`:
//! ```text
//! x <= x0 = a - w_in:          D = r_l - h / cos(x)                (the liner follows the belt's straight line)
//! x0 < x < x0 + w_in + w_out:  D = quintic Hermite from (D, D', D'') of the line at x0 to (0, 0, 0)
//! beyond:                      D = 0                               (undeformed circle)
//! ```
//! so `r` is twice continuously differentiable (finite bending stiffness, no template): the liner
//! bends over a zone of width `w_in` inside and `w_out` outside each patch edge. The buckle
//! depth `b = k_b max(0, 1 + g_b f) (r_l a)^2 / pi^2` gives the liner a reverse curvature `k_b`
//! (1/m) at the patch centre, so `az` there is about `-v^2 k_b`, growing with Omega^2.
//!
//! The longitudinal force acts through `f = Fx / Fz` only: the pressure centre (and the whole
//! shape) moves towards the trailing edge by `c_e Fx` (m), and the inner bending zones become
//! sharper on the leading side and softer on the trailing side when driving (the reverse when
//! braking), and both sharper with `|f|`:
//! ```text
//! w_in,leading  = w_in / (1 + g_a f + g_s |f|)
//! w_in,trailing = w_in / (1 - g_a f + g_s |f|)       (each at most 0.8 a)
//! ```
//!
//! ## Specific force
//! The sensor is at polar angle `theta` from the downward vertical (increasing with rotation),
//! `p = r(phi) u(theta)` with `u = (sin theta, -cos theta)`, `u_perp = du/dtheta`. With
//! `' = d/dphi`, `theta' = Omega`:
//! ```text
//! A_u = (r'' - r) Omega^2 + r' Omega_dot        (radial outward)
//! A_p = 2 r' Omega^2 + r Omega_dot              (circumferential, rolling direction)
//! f   = A - g_vec:  f_u = A_u - g cos(theta),  f_p = A_p + g sin(theta)
//! ```
//! projected on the sensor glued to the liner, whose z axis is the liner's inward normal and x its
//! tangent in the rolling direction (`psi = atan(r'/r)`):
//! `az = -cos(psi) f_u + sin(psi) f_p`, `ax = sin(psi) f_u + cos(psi) f_p`.
//! Away from the patch `az = Omega^2 r_l + g cos(theta)`. The lateral axis sees the liner's
//! lateral displacement `y = c_y (r_l - r)`: `ay = -c_y (r'' Omega^2 + r' Omega_dot)`.

use super::plan::{RollingRadius, TireParams};
use crate::G;

/// The contact patch at one load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchGeometry {
    /// Vertical deflection `Fz/kz`, m.
    pub delta_m: f64,
    /// Effective rolling radius, m: `R0 - delta/3`, or MF-Tyre 6.1's ([`TireParams::rolling_radius`]).
    pub effective_radius_m: f64,
    /// Half contact length (MF 6.x), m.
    pub half_length_m: f64,
    /// Liner depth below the axle at the patch centre, m.
    pub line_depth_m: f64,
    /// Patch half-angle seen from the axle, rad.
    pub half_angle_rad: f64,
}

impl PatchGeometry {
    /// The geometry at load `fz_n` (N) and belt speed `vx_kmh` (which only the MF-Tyre law reads).
    pub fn new(t: &TireParams, fz_n: f64, vx_kmh: f64) -> PatchGeometry {
        let r0 = t.unloaded_radius_m;
        let (delta, re) = match t.rolling_radius {
            RollingRadius::DeltaThird => {
                let delta = fz_n / t.vertical_stiffness_n_per_m;
                (delta, r0 - delta / 3.0)
            }
            RollingRadius::MfTyre => {
                // free rolling, so Omega R0 / V0 is about V / V0; an unknown speed (a speed
                // programme's run before its mean is known) is taken as V0
                let v = if vx_kmh.is_finite() { vx_kmh.abs() / 3.6 / t.mf_v0_mps } else { 1.0 };
                let cz = t.vertical_stiffness_n_per_m * (1.0 + t.mf_q_v2 * v);
                let (delta, scale) = (fz_n / cz, t.mf_fz0_n / cz);
                let rho = delta / scale;
                let r_omega = r0 * (t.mf_q_re0 + t.mf_q_v1 * v * v);
                (delta, r_omega - scale * (t.mf_re_d * (t.mf_re_b * rho).atan() + t.mf_re_f * rho))
            }
        };
        let a_len = r0 * (t.patch_q1 * (delta / r0).sqrt() + t.patch_q2 * delta / r0);
        let h = t.liner_radius_m - t.liner_deflection_ratio * delta;
        PatchGeometry {
            delta_m: delta,
            effective_radius_m: re,
            half_length_m: a_len,
            line_depth_m: h,
            half_angle_rad: (a_len / h).atan(),
        }
    }
}

/// One side's bending zone: the quintic's coefficients (in its unit coordinate).
#[derive(Debug, Clone, Copy)]
struct Side {
    x0: f64,
    len: f64,
    d0: f64,
    d1: f64,
    d2: f64,
}

impl Side {
    fn new(rl: f64, h: f64, a: f64, w_in: f64, w_out: f64) -> Side {
        let x0 = a - w_in;
        let len = w_in + w_out;
        let (sn, c) = x0.sin_cos();
        let sec = 1.0 / c;
        let t = sn * sec;
        Side { x0, len, d0: rl - h * sec, d1: -h * sec * t * len, d2: -h * sec * (t * t + sec * sec) * len * len }
    }

    /// The deflection `(D, D', D'')` at `x = |phi|` (derivatives with respect to `x`).
    #[inline]
    fn eval(&self, rl: f64, h: f64, x: f64) -> (f64, f64, f64) {
        if x <= self.x0 {
            let (s, c) = x.sin_cos();
            let sec = 1.0 / c;
            let t = s * sec;
            (rl - h * sec, -h * sec * t, -h * sec * (t * t + sec * sec))
        } else if x < self.x0 + self.len {
            let u = (x - self.x0) / self.len;
            let (u2, u3) = (u * u, u * u * u);
            let (u4, u5) = (u3 * u, u3 * u2);
            let h0 = 1.0 - 10.0 * u3 + 15.0 * u4 - 6.0 * u5;
            let h0d = -30.0 * u2 + 60.0 * u3 - 30.0 * u4;
            let h0dd = -60.0 * u + 180.0 * u2 - 120.0 * u3;
            let h1 = u - 6.0 * u3 + 8.0 * u4 - 3.0 * u5;
            let h1d = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u4;
            let h1dd = -36.0 * u + 96.0 * u2 - 60.0 * u3;
            let h2 = 0.5 * (u2 - 3.0 * u3 + 3.0 * u4 - u5);
            let h2d = 0.5 * (2.0 * u - 9.0 * u2 + 12.0 * u3 - 5.0 * u4);
            let h2dd = 0.5 * (2.0 - 18.0 * u + 36.0 * u2 - 20.0 * u3);
            let d0 = self.d0;
            let d = d0 * h0 + self.d1 * h1 + self.d2 * h2;
            let dd = (d0 * h0d + self.d1 * h1d + self.d2 * h2d) / self.len;
            let ddd = (d0 * h0dd + self.d1 * h1dd + self.d2 * h2dd) / (self.len * self.len);
            (d, dd, ddd)
        } else {
            (0.0, 0.0, 0.0)
        }
    }
}

/// The liner's shape at one instant (one force level).
#[derive(Debug, Clone, Copy)]
pub struct Liner {
    rl: f64,
    h: f64,
    a: f64,
    lead: Side,
    trail: Side,
    buckle: f64,
    /// Extent of the deformed region on either side, rad (beyond it `r = r_l`).
    pub extent_rad: f64,
    /// Shift of the patch centre towards the trailing edge, rad.
    pub shift_rad: f64,
}

impl Liner {
    /// The shape at normalised force `f = Fx/Fz` with `fx_n` = Fx, N.
    pub fn new(t: &TireParams, g: &PatchGeometry, fx_n: f64, fz_n: f64) -> Liner {
        let f = (fx_n / fz_n).clamp(-2.0, 2.0);
        let a = g.half_angle_rad;
        let w_in = t.inner_transition_deg.to_radians();
        let w_out = t.outer_transition_deg.to_radians();
        let sym = 1.0 + t.sharpening_gain * f.abs();
        let w_lead = (w_in / (sym + t.asymmetry_gain * f)).min(0.8 * a);
        let w_trail = (w_in / (sym - t.asymmetry_gain * f)).min(0.8 * a);
        let h = g.line_depth_m;
        let rl = t.liner_radius_m;
        let lead = Side::new(rl, h, a, w_lead, w_out);
        let trail = Side::new(rl, h, a, w_trail, w_out);
        let buckle = t.buckle_curvature_per_m * (1.0 + t.buckle_force_gain * f).max(0.0) * (rl * a).powi(2)
            / std::f64::consts::PI.powi(2);
        Liner {
            rl,
            h,
            a,
            lead,
            trail,
            buckle,
            extent_rad: (lead.x0 + lead.len).max(trail.x0 + trail.len),
            shift_rad: t.centre_shift_m_per_kn * fx_n / 1000.0 / rl,
        }
    }

    /// The patch half-angle, rad.
    pub fn half_angle_rad(&self) -> f64 {
        self.a
    }

    /// `(r, dr/dphi, d2r/dphi2)` at angle `phi` (rad, in `[-pi, pi]`) from the patch centre.
    #[inline]
    pub fn radius(&self, phi: f64) -> (f64, f64, f64) {
        let x = phi.abs();
        if x >= self.extent_rad {
            return (self.rl, 0.0, 0.0);
        }
        let (mut r, mut r1, mut r2) = if phi >= 0.0 {
            let (d, d1, d2) = self.trail.eval(self.rl, self.h, x);
            (self.rl - d, -d1, -d2)
        } else {
            let (d, d1, d2) = self.lead.eval(self.rl, self.h, x);
            (self.rl - d, d1, -d2)
        };
        if x < self.a && self.buckle > 0.0 {
            let k = std::f64::consts::FRAC_PI_2 / self.a;
            let (s, c) = (k * phi).sin_cos();
            let (c2, s2) = (c * c, s * s);
            r -= self.buckle * c2 * c2;
            r1 += self.buckle * 4.0 * c2 * c * s * k;
            r2 -= self.buckle * k * k * (12.0 * c2 * s2 - 4.0 * c2 * c2);
        }
        (r, r1, r2)
    }
}

/// The specific force on the sensor, split into its kinematic and gravity parts, m/s², in the
/// sensor frame `(x, y, z)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpecificForce {
    /// Kinematic part (from the liner point's acceleration).
    pub kinematic: [f64; 3],
    /// Gravity part.
    pub gravity: [f64; 3],
}

/// The specific force at patch angle `phi`, polar angle `theta` from the downward vertical,
/// wheel speed `omega` (rad/s) and its derivative `omega_dot` (rad/s²); `lateral_ratio` is `c_y`.
#[inline]
pub fn specific_force(
    liner: &Liner,
    phi: f64,
    theta: f64,
    omega: f64,
    omega_dot: f64,
    lateral_ratio: f64,
) -> SpecificForce {
    let (r, r1, r2) = liner.radius(phi);
    let w2 = omega * omega;
    let a_u = (r2 - r) * w2 + r1 * omega_dot;
    let a_p = 2.0 * r1 * w2 + r * omega_dot;
    let n = (r * r + r1 * r1).sqrt();
    let (cp, sp) = (r / n, r1 / n);
    let (st, ct) = theta.sin_cos();
    let (g_u, g_p) = (-G * ct, G * st);
    SpecificForce {
        kinematic: [sp * a_u + cp * a_p, -lateral_ratio * (r2 * w2 + r1 * omega_dot), -cp * a_u + sp * a_p],
        gravity: [sp * g_u + cp * g_p, 0.0, -cp * g_u + sp * g_p],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // SIMULATOR.md: patch length "about 96-106 mm at 2680 N, 122-135 mm at 4020 N, 145-161 mm at
    // 5360 N"; half-angle "9 deg at 2680 N, 11-13 deg at 4020 N, 13-15 deg at 5360 N".
    #[test]
    fn patch_lengths_and_half_angles() {
        let t = TireParams::default();
        let want =
            [(2680.0, 0.096, 0.106, 8.5, 9.5), (4020.0, 0.122, 0.135, 11.0, 13.0), (5360.0, 0.145, 0.161, 13.0, 15.0)];
        for (fz, lo, hi, alo, ahi) in want {
            let g = PatchGeometry::new(&t, fz, 60.0);
            let len = 2.0 * g.half_length_m;
            assert!((lo..=hi).contains(&len), "{fz}: {len}");
            let deg = g.half_angle_rad.to_degrees();
            assert!((alo..=ahi).contains(&deg), "{fz}: {deg}");
        }
    }

    // The shape is C2: r, r' and r'' are continuous at the zone ends, and r' and r'' are the
    // derivatives of r (central differences, step 1e-5 rad; tolerance from the O(h^2) error).
    #[test]
    fn liner_shape_is_smooth_and_consistent() {
        let t = TireParams::default();
        let g = PatchGeometry::new(&t, 4020.0, 60.0);
        for fx in [-4000.0, 0.0, 3000.0] {
            let l = Liner::new(&t, &g, fx, 4020.0);
            let h = 1e-5;
            let mut phi = -0.9;
            while phi < 0.9 {
                let (r, r1, r2) = l.radius(phi);
                let (rp, r1p, _) = l.radius(phi + h);
                let (rm, r1m, _) = l.radius(phi - h);
                assert!(((rp - rm) / (2.0 * h) - r1).abs() < 1e-7, "r' at {phi}");
                assert!(((r1p - r1m) / (2.0 * h) - r2).abs() < 1e-5, "r'' at {phi}");
                // the quintic may overshoot the circle slightly (a bulge), by well under 0.1 mm
                assert!(r > 0.29 && r <= t.liner_radius_m + 1e-4, "r {r} at {phi}");
                phi += 0.00037;
            }
            assert_eq!(l.radius(1.0), (t.liner_radius_m, 0.0, 0.0));
        }
    }

    // Away from the patch the radial specific force is Omega^2 r_l + g cos(theta), exactly.
    #[test]
    fn away_from_patch_is_centripetal_plus_gravity() {
        let t = TireParams::default();
        let g = PatchGeometry::new(&t, 4020.0, 60.0);
        let l = Liner::new(&t, &g, 0.0, 4020.0);
        let f = specific_force(&l, 2.0, 2.0, 50.0, 0.0, 0.1);
        let az = f.kinematic[2] + f.gravity[2];
        assert!((az - (2500.0 * 0.32 + G * 2.0f64.cos())).abs() < 1e-9);
        assert!((f.kinematic[0] + f.gravity[0] - G * 2.0f64.sin()).abs() < 1e-9);
    }
}
