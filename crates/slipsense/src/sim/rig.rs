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
//!
//! ## Belt speed
//! A run without a belt-speed programme rolls at its constant `vx_kmh`. With one
//! ([`SpeedProgramme`]) the belt speed `Vx(t)` is the piecewise-linear [`SpeedProfile`]:
//!
//! - `ramp`: `from` until `start_s` (default 0), then linear to `to` over `ramp_s` (default: the
//!   rest of the run's nominal length), then `to`;
//! - `steps`: level `j` from `j hold` on (`hold = hold_s` or `run_s / levels`), reached from
//!   level `j - 1` at a constant acceleration `accel_mps2` (a real belt drive cannot jump), so the
//!   transition `|dVx| / accel` is the first part of the new level's hold and must fit in it.
//!
//! The run's nominal length `run_s` (over which "the rest of the run" and equal shares are
//! measured) is the given `duration_s`, or for `n` revolutions the time in which the belt travels
//! `(n + 1) 2 pi Re` (free rolling) under the programme itself ([`nominal_run_s`], solved by
//! bisection, since the programme's shape depends on `run_s`).

use super::plan::{Programme, RunLength, SpeedProgramme, DEFAULT_BELT_ACCEL_MPS2};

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

/// The belt speed over a run: knots `(t_s, Vx m/s)` in time order, linear between them, the first
/// speed before the first knot and the last speed after the last.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    knots: Vec<(f64, f64)>,
}

impl SpeedProfile {
    /// The profile of `programme` for a run of nominal length `run_s` seconds.
    pub fn new(programme: &SpeedProgramme, run_s: f64) -> SpeedProfile {
        let mut knots = Vec::new();
        match programme {
            SpeedProgramme::Ramp { from_kmh, to_kmh, start_s, ramp_s } => {
                let t0 = start_s.unwrap_or(0.0);
                let d = ramp_s.unwrap_or(run_s - t0);
                knots.push((t0, from_kmh / 3.6));
                // a ramp of no length (starting at or after the run's end) is a step at `t0`
                knots.push((t0 + d.max(0.0), to_kmh / 3.6));
            }
            SpeedProgramme::Steps { levels_kmh, hold_s, accel_mps2 } => {
                let hold = hold_s.unwrap_or(run_s / levels_kmh.len().max(1) as f64);
                let accel = accel_mps2.unwrap_or(DEFAULT_BELT_ACCEL_MPS2);
                let mut prev: Option<f64> = None;
                for (j, l) in levels_kmh.iter().enumerate() {
                    let v = l / 3.6;
                    let t = j as f64 * hold;
                    match prev {
                        None => knots.push((t, v)),
                        Some(p) => {
                            knots.push((t, p));
                            knots.push((t + (v - p).abs() / accel, v));
                        }
                    }
                    prev = Some(v);
                }
            }
        }
        SpeedProfile { knots }
    }

    /// A constant speed, m/s.
    pub fn constant(v_mps: f64) -> SpeedProfile {
        SpeedProfile { knots: vec![(0.0, v_mps)] }
    }

    /// `(Vx, dVx/dt)` at time `t_s`, in m/s and m/s² (at a knot, the slope after it).
    #[inline]
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let k = self.knots.partition_point(|(t, _)| *t <= t_s);
        match (k.checked_sub(1).and_then(|i| self.knots.get(i)), self.knots.get(k)) {
            (Some(&(t0, v0)), Some(&(t1, v1))) => {
                let slope = (v1 - v0) / (t1 - t0);
                (v0 + slope * (t_s - t0), slope)
            }
            (Some(&(_, v)), None) | (None, Some(&(_, v))) => (v, 0.0),
            (None, None) => (0.0, 0.0),
        }
    }

    /// The distance the belt travels over `[0, t_s]`, m.
    pub fn distance_m(&self, t_s: f64) -> f64 {
        let Some(&(t_first, v_first)) = self.knots.first() else { return 0.0 };
        let mut d = v_first * t_first.min(t_s).max(0.0);
        for w in self.knots.windows(2) {
            if let [(t0, v0), (t1, v1)] = *w {
                if t_s <= t0 {
                    break;
                }
                let te = t1.min(t_s);
                let ve = if t1 > t0 { v0 + (v1 - v0) * (te - t0) / (t1 - t0) } else { v1 };
                d += 0.5 * (v0 + ve) * (te - t0);
            }
        }
        if let Some(&(t_last, v_last)) = self.knots.last() {
            if t_s > t_last {
                d += v_last * (t_s - t_last);
            }
        }
        d
    }

    /// The time mean of the speed over `[0, run_s]`, km/h.
    pub fn mean_kmh(&self, run_s: f64) -> f64 {
        3.6 * self.distance_m(run_s) / run_s
    }

    /// The lowest and highest speeds, m/s.
    pub fn range_mps(&self) -> (f64, f64) {
        self.knots.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, v)| (lo.min(*v), hi.max(*v)))
    }
}

/// The nominal length of a run, s: `duration_s`, or for `n` revolutions the time in which the
/// belt travels `(n + 1) 2 pi Re` at free rolling (`re_m` = Re), at the constant `vx_kmh` or
/// under `speed` (whose shape itself depends on the run's length: solved by bisection).
pub fn nominal_run_s(speed: Option<&SpeedProgramme>, vx_kmh: f64, length: RunLength, re_m: f64) -> f64 {
    let n = match length {
        RunLength::Duration(s) => return s,
        RunLength::Revolutions(n) => n as f64 + 1.0,
    };
    let Some(p) = speed else {
        return n * (std::f64::consts::TAU * re_m / (vx_kmh / 3.6));
    };
    let dist = n * std::f64::consts::TAU * re_m;
    // the speed never falls below the lowest level, so the run is at most dist / v_min long
    let v_min = SpeedProfile::new(p, 1.0).range_mps().0;
    if v_min.is_nan() || v_min <= 0.0 {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0, dist / v_min * (1.0 + 1e-9));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if SpeedProfile::new(p, mid).distance_m(mid) < dist {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    hi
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

    #[test]
    fn ramp_profile_speed_rate_and_distance() {
        let p = SpeedProgramme::Ramp { from_kmh: 36.0, to_kmh: 72.0, start_s: Some(1.0), ramp_s: None };
        let b = SpeedProfile::new(&p, 6.0); // 10 m/s until 1 s, +2 m/s² to 20 m/s at 6 s
        assert_eq!(b.at(0.5), (10.0, 0.0));
        let (v, a) = b.at(3.5);
        assert!((v - 15.0).abs() < 1e-12 && (a - 2.0).abs() < 1e-12, "{v} {a}");
        assert_eq!(b.at(7.0), (20.0, 0.0));
        // 10 + 5 * 15 + 20 * 2
        assert!((b.distance_m(8.0) - 125.0).abs() < 1e-9);
        assert!((b.mean_kmh(8.0) - 3.6 * 125.0 / 8.0).abs() < 1e-9);
        assert_eq!(b.range_mps(), (10.0, 20.0));
    }

    #[test]
    fn steps_profile_moves_at_the_acceleration() {
        let p =
            SpeedProgramme::Steps { levels_kmh: vec![36.0, 72.0, 72.0, 36.0], hold_s: Some(10.0), accel_mps2: None };
        let b = SpeedProfile::new(&p, 1.0);
        assert_eq!(b.at(9.99), (10.0, 0.0));
        let (v, a) = b.at(12.0); // 2 s into the transition at the default 2 m/s²
        assert!((v - 14.0).abs() < 1e-12 && (a - DEFAULT_BELT_ACCEL_MPS2).abs() < 1e-12, "{v} {a}");
        assert_eq!(b.at(15.0), (20.0, 0.0));
        assert_eq!(b.at(25.0), (20.0, 0.0)); // an equal level: no transition
        let (v, a) = b.at(31.0);
        assert!((v - 18.0).abs() < 1e-12 && (a + 2.0).abs() < 1e-12, "{v} {a}");
        assert_eq!(b.at(100.0), (10.0, 0.0));
        // 10 s at 10, 5 s ramp (mean 15), 15 s at 20, 5 s ramp (mean 15), then 10
        assert!((b.distance_m(45.0) - (100.0 + 75.0 + 300.0 + 75.0 + 100.0)).abs() < 1e-9);
    }

    #[test]
    fn nominal_run_length_rolls_n_plus_one_revolutions() {
        let re = 0.33;
        let c = nominal_run_s(None, 36.0, RunLength::Revolutions(9), re);
        assert!((c - 10.0 * std::f64::consts::TAU * re / 10.0).abs() < 1e-12);
        let p = SpeedProgramme::Steps { levels_kmh: vec![36.0, 72.0], hold_s: Some(1.0), accel_mps2: Some(10.0) };
        let t = nominal_run_s(Some(&p), f64::NAN, RunLength::Revolutions(99), re);
        let dist = 100.0 * std::f64::consts::TAU * re;
        assert!((SpeedProfile::new(&p, t).distance_m(t) / dist - 1.0).abs() < 1e-9);
        assert_eq!(nominal_run_s(Some(&p), f64::NAN, RunLength::Duration(3.0), re), 3.0);
    }
}
