//! The rig's channels as a Flat-Trac reports them (SIMULATOR.md, "Sensor chains and the rig as
//! they are"; issue 20, Deliver 1): each mechanism a `[rig]` key, off when absent or 0, so that
//! every plan without them keeps its bytes.
//!
//! - **The label is the rig's computation**, not the true slip: `SL = Omega Re_ref / V_belt - 1`
//!   with `Re_ref = Re (1 + e)` and `V_belt` the belt speed the rig believes, `V (1 + r(t)) /
//!   (1 + s)`: `e` (`reference_radius_error_sd`) and the setpoint error `s`
//!   (`belt_speed_error_sd`) drawn once per run, `r(t) = belt_ripple sin(2 pi belt_ripple_hz t
//!   + phase)` the belt speed's ripple. `Re` is the simulator's effective rolling radius at the
//!   run's load: the free-rolling radius (zero slip gives zero Fx), so this is a Flat-Trac's
//!   `SL`, not its `SR` (which is based on the loaded radius). With `Omega = V (1 + kappa) / Re`
//!   the label is `(1 + kappa)(1 + e)(1 + s) / (1 + r) - 1`; the truth file keeps `kappa`.
//! - **The rig's clock** (`clock_offset_sd_s`): the rig sample stamped `t` holds the rig's values
//!   at DAQ time `t - dt_run`, `dt_run` drawn once per run (the clocks are not
//!   hardware-synchronised), by linear interpolation between rig samples (the first value
//!   before the start).
//! - **The rig's filter** (`filter_hz`): each rig channel low-passed causally at its own rate, a
//!   2nd-order Butterworth ([`crate::dsp::butter_lowpass_sos`]) from the steady state of its
//!   first value; its group delay at low frequency is `sqrt(2) / (2 pi filter_hz)`.
//!
//! Then the channels' white noise, drawn in the order of the earlier in-loop code (slip, Fx, Fz,
//! Vx per rig sample), so that a plan without these keys gives the same bits. The draws come
//! from the run's ChaCha stream 7, each only when its key is on.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::chain::{lowpass_2nd, lowpass_settled};
use super::plan::RigParams;
use super::SimError;

use std::f64::consts::TAU;

/// What one run's rig drew (zero for a mechanism that is off): known to the simulator, never
/// written to the recording.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigDraws {
    /// The reference radius's relative error `e`.
    pub reference_radius_error: f64,
    /// The belt-speed setpoint's relative error `s` (the belt runs at `V (1 + s)` for a setpoint `V`).
    pub belt_speed_error: f64,
    /// The rig clock's offset from the DAQ's, s: the rig's sample stamped `t` holds its values
    /// at DAQ time `t - clock_offset_s`.
    pub clock_offset_s: f64,
}

/// One run's rig report: its draws and filter.
#[derive(Debug, Clone)]
pub(super) struct RigReport {
    pub draws: RigDraws,
    ripple: Option<(f64, f64, f64)>,
    label_errors: bool,
    sos: Option<Vec<[f64; 6]>>,
}

/// A standard normal draw truncated to +-2.5.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    z.clamp(-2.5, 2.5)
}

impl RigReport {
    pub(super) fn new(rig: &RigParams, rig_hz: f64, rng: &mut ChaCha8Rng) -> Result<RigReport, SimError> {
        let mut draws = RigDraws::default();
        if rig.reference_radius_error_sd > 0.0 {
            draws.reference_radius_error = rig.reference_radius_error_sd * normal(rng);
        }
        if rig.belt_speed_error_sd > 0.0 {
            draws.belt_speed_error = rig.belt_speed_error_sd * normal(rng);
        }
        let ripple =
            (rig.belt_ripple > 0.0).then(|| (rig.belt_ripple, TAU * rig.belt_ripple_hz, rng.gen_range(0.0..TAU)));
        if rig.clock_offset_sd_s > 0.0 {
            draws.clock_offset_s = rig.clock_offset_sd_s * normal(rng);
        }
        let sos = rig.filter_hz.map(|f| lowpass_2nd("rig.filter_hz", f, rig_hz)).transpose()?;
        let label_errors = draws.reference_radius_error != 0.0 || draws.belt_speed_error != 0.0 || ripple.is_some();
        Ok(RigReport { draws, ripple, label_errors, sos })
    }

    /// The slip label the rig computes at time `t` for the true slip `kappa`.
    pub(super) fn label(&self, kappa: f64, t: f64) -> f64 {
        if !self.label_errors {
            return kappa;
        }
        let r = self.ripple.map_or(0.0, |(a, w, p)| a * (w * t + p).sin());
        (1.0 + kappa) * (1.0 + self.draws.reference_radius_error) * (1.0 + self.draws.belt_speed_error) / (1.0 + r)
            - 1.0
    }

    /// The rig's clock and filter over its noiseless channels, sampled at `t` (in place).
    pub(super) fn clock_and_filter(&self, t: &[f64], channels: [&mut Vec<f64>; 4]) {
        let off = self.draws.clock_offset_s;
        for v in channels {
            if off != 0.0 && t.len() > 1 {
                let src = v.clone();
                for (k, out) in v.iter_mut().enumerate() {
                    let at = t[k] - off;
                    let j = t.partition_point(|x| *x <= at);
                    *out = match j {
                        0 => src[0],
                        j if j >= t.len() => src[t.len() - 1],
                        j => {
                            let s = (at - t[j - 1]) / (t[j] - t[j - 1]);
                            src[j - 1] + s * (src[j] - src[j - 1])
                        }
                    };
                }
            }
            if let Some(sos) = &self.sos {
                lowpass_settled(sos, v);
            }
        }
    }
}
