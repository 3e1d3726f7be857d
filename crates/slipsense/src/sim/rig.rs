//! The flat-belt rig: slip programmes and the slip controller (SIMULATOR.md, "Rig"; paper Table I).
//!
//! The programme gives the commanded slip `kappa_cmd(t)`; the rig's controller follows it with a
//! first-order response, integrated exactly over each DAQ step `dt`:
//!
//! ```text
//! d kappa / dt = (kappa_cmd - kappa) / tau
//! kappa[i+1]   = kappa[i] + (kappa_cmd(t[i+1]) - kappa[i]) (1 - exp(-dt / tau))
//! ```
//!
//! - `steps`: level `j = floor(t / hold)` (the last level after the end), `hold = hold_s` or
//!   `run_s / levels` (an equal share of the run's nominal length);
//! - `triangle`: `A tri(t / P)` with `tri(p) = 4p` on `[0, 1/4)`, `2 - 4p` on `[1/4, 3/4)`,
//!   `4p - 4` on `[3/4, 1)` (periodic), `P = period_s` or `run_s / periods`;
//! - `constant`: the slip.

use super::plan::Programme;

/// The commanded slip of `programme` at time `t_s`, for a run of nominal length `run_s` seconds.
pub fn command(programme: &Programme, t_s: f64, run_s: f64) -> f64 {
    match programme {
        Programme::Constant { slip } => *slip,
        Programme::Steps { levels, hold_s } => {
            let n = levels.len().max(1);
            let hold = hold_s.unwrap_or(run_s / n as f64);
            let j = if hold > 0.0 { (t_s / hold).floor().max(0.0) as usize } else { 0 };
            levels.get(j.min(n - 1)).copied().unwrap_or(0.0)
        }
        Programme::Triangle { amplitude, periods, period_s } => {
            let p = period_s.unwrap_or(run_s / periods.unwrap_or(1.0));
            if p <= 0.0 {
                return 0.0;
            }
            let x = (t_s / p).rem_euclid(1.0);
            let tri = if x < 0.25 {
                4.0 * x
            } else if x < 0.75 {
                2.0 - 4.0 * x
            } else {
                4.0 * x - 4.0
            };
            amplitude * tri
        }
    }
}

/// The rig's first-order slip controller.
#[derive(Debug, Clone, Copy)]
pub struct Controller {
    /// Current slip ratio.
    pub kappa: f64,
    /// Its time derivative, 1/s.
    pub kappa_dot: f64,
    alpha: f64,
    tau: f64,
}

impl Controller {
    /// A controller at slip `kappa0`, with time constant `tau_s` and step `dt_s`.
    pub fn new(kappa0: f64, tau_s: f64, dt_s: f64) -> Controller {
        Controller { kappa: kappa0, kappa_dot: 0.0, alpha: 1.0 - (-dt_s / tau_s).exp(), tau: tau_s }
    }

    /// Advance one step towards the command `cmd` (the command at the new time).
    pub fn step(&mut self, cmd: f64) {
        self.kappa += (cmd - self.kappa) * self.alpha;
        self.kappa_dot = (cmd - self.kappa) / self.tau;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_hold_each_level_an_equal_share() {
        let p = Programme::Steps { levels: vec![-0.04, 0.01, 0.04], hold_s: None };
        assert_eq!(command(&p, 0.0, 3.0), -0.04);
        assert_eq!(command(&p, 0.999, 3.0), -0.04);
        assert_eq!(command(&p, 1.0, 3.0), 0.01);
        assert_eq!(command(&p, 2.5, 3.0), 0.04);
        assert_eq!(command(&p, 10.0, 3.0), 0.04);
        let h = Programme::Steps { levels: vec![0.0, 0.02], hold_s: Some(0.5) };
        assert_eq!(command(&h, 0.6, 100.0), 0.02);
    }

    #[test]
    fn triangle_shape() {
        let p = Programme::Triangle { amplitude: 0.03, periods: Some(2.0), period_s: None };
        // period 5 s for a 10 s run
        for (t, want) in [(0.0, 0.0), (1.25, 0.03), (2.5, 0.0), (3.75, -0.03), (5.0, 0.0), (6.25, 0.03)] {
            assert!((command(&p, t, 10.0) - want).abs() < 1e-15, "t {t}");
        }
        let q = Programme::Triangle { amplitude: 0.3, periods: None, period_s: Some(4.0) };
        assert!((command(&q, 0.5, 123.0) - 0.15).abs() < 1e-15);
    }

    // First-order response: after one time constant the step is 1 - 1/e complete (exact
    // discretisation, so to rounding error).
    #[test]
    fn controller_first_order_response() {
        let dt = 1e-4;
        let mut c = Controller::new(0.0, 0.15, dt);
        for _ in 0..1500 {
            c.step(0.04);
        }
        let want = 0.04 * (1.0 - (-1.0f64).exp());
        assert!((c.kappa - want).abs() < 1e-12, "{} vs {want}", c.kappa);
        assert!((c.kappa_dot - (0.04 - c.kappa) / 0.15).abs() < 1e-15);
    }
}
