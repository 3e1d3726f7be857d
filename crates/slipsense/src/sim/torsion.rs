//! The belt-rim torsional mode (SIMULATOR.md, "Sensor chains and the rig as they are":
//! "Belt-rim torsion"; `[tire] torsion_hz`).
//!
//! The rig drives the rim; the belt (the tread ring, with the liner and the sensor on it) follows
//! through the sidewall's torsional stiffness `k`, as in MF-Swift's rigid-ring model. The twist
//! `psi = theta_belt - theta_rim` obeys
//!
//! ```text
//! I psi'' + c psi' + k psi = -R Fx - I Omega_rim'        k = I (2 pi f)^2,  c = 2 zeta sqrt(k I)
//! kappa_belt = kappa_rim + psi' Re / Vx                  the belt's own slip
//! kappa_fx'  = (kappa_belt - kappa_fx) Vx / sigma        Fx = MF(kappa_fx), sigma the relaxation length
//! ```
//!
//! with `R = R0 - delta` the loaded radius (Fx acts at the ground). At a steady slip the twist is
//! `-R Fx / k`: driving, the belt lags the rim, so the sensor meets the patch later on the rim's
//! encoder by `R Fx / k`. Beyond the force peak `dFx/dkappa < 0` takes damping away (through
//! `kappa_belt`), so the mode can ring there; a relaxation length `sigma` delays the force's
//! answer and weakens that coupling at 70 Hz. The sensor sees the belt's angle, speed and
//! acceleration; the encoder and the rig's slip label see the rim's.
//!
//! Integrated by semi-implicit Euler at the DAQ step (at 70 Hz and 10 kHz, `omega dt` = 0.044:
//! a frequency error below 0.02 %), started at the steady twist of the run's first force.
//!
//! References: Zegelaar, P. W. A. (1998), *The dynamic response of tyres to brake torque
//! variations and road unevennesses*, PhD thesis, TU Delft (the rigid-ring model); Pacejka,
//! H. B. (2012), *Tire and Vehicle Dynamics*, 3rd ed., ch. 9 (MF-Swift).

use std::f64::consts::TAU;

use super::plan::TireParams;

/// The twist's state and its parameters.
#[derive(Debug, Clone, Copy)]
pub struct Torsion {
    stiffness: f64,
    damping: f64,
    inertia: f64,
    arm_m: f64,
    relaxation_m: f64,
    /// The twist `psi`, rad.
    pub psi: f64,
    /// Its rate, rad/s.
    pub psi_dot: f64,
    /// Its acceleration at the current sample, rad/s².
    pub psi_ddot: f64,
    /// The (relaxed) slip that sets Fx.
    pub slip_fx: f64,
}

impl Torsion {
    /// The mode at `hz` of the tire `t`, loaded radius `arm_m`, settled at slip `kappa0` and force
    /// `fx0`.
    pub fn new(t: &TireParams, hz: f64, arm_m: f64, kappa0: f64, fx0: f64) -> Torsion {
        let inertia = t.belt_inertia_kgm2;
        let stiffness = inertia * (TAU * hz).powi(2);
        let damping = 2.0 * t.torsion_damping * (stiffness * inertia).sqrt();
        Torsion {
            stiffness,
            damping,
            inertia,
            arm_m,
            relaxation_m: t.relaxation_length_m,
            psi: -arm_m * fx0 / stiffness,
            psi_dot: 0.0,
            psi_ddot: 0.0,
            slip_fx: kappa0,
        }
    }

    /// Advance the twist over one step `dt` (with the last acceleration), then the slip that sets
    /// Fx: the rim's `kappa` plus the twist's rate, through the relaxation length at belt speed
    /// `vx` (m/s), for a tire of rolling radius `re` (m).
    pub fn advance(&mut self, dt: f64, kappa: f64, vx: f64, re: f64) {
        self.psi_dot += self.psi_ddot * dt;
        self.psi += self.psi_dot * dt;
        let belt = kappa + self.psi_dot * re / vx;
        self.slip_fx = if self.relaxation_m > 0.0 {
            self.slip_fx + (belt - self.slip_fx) * (1.0 - (-vx * dt / self.relaxation_m).exp())
        } else {
            belt
        };
    }

    /// The twist's acceleration under the force `fx` (N) and the rim's angular acceleration
    /// `omega_dot` (rad/s²).
    pub fn accelerate(&mut self, fx: f64, omega_dot: f64) {
        self.psi_ddot =
            (-self.arm_m * fx - self.damping * self.psi_dot - self.stiffness * self.psi) / self.inertia - omega_dot;
    }
}
