//! The accelerometer's sensor chain, from the specific force at the liner to the DAQ's samples
//! (SIMULATOR.md, "Sensor chains and the rig as they are" and "Imperfections").
//!
//! The paper's conditioner feeds the sensor "a constant current source": an IEPE chain, whose
//! coupling capacitor removes the signal's DC part; a capacitive MEMS sensor on a DC amplifier
//! keeps it. Both are modelled (`sensor.coupling`), and every stage is a plan key
//! ([`super::plan::SensorParams`]).
//!
//! ## Order
//! ```text
//! specific force  g_j a_kin + gravity                      per sample, in simulate_run
//! -> misalignment  m = Rz Ry Rx f                          the sensor's frame
//! -> ringing       + A e^(-t/tau) sin(2 pi f t) on az, -0.6x on ax, 0.25x on ay (sensor axes)
//! -> cross-axis    m_i += c s_ik m_k for k != i            s_ik = +-1, drawn once per run
//! -> bandwidth     2nd-order Butterworth low-pass at bandwidth_hz, started settled
//! -> noise         + noise_g z, z standard normal, drawn ax, ay, az per sample
//! -> range         clamp to +-range_g                      the sensor's full scale
//! -> coupling      dc: unchanged; ac: first-order high-pass at highpass_hz, started settled
//! -> DAQ           dropouts (samples removed), clamp to +-faults.clip_g
//! ```
//! The ringing is defined on the sensor's axes (the burst the sensor feels), so it is added after
//! the rotation. The bandwidth comes before the noise because it is the sensing element's and
//! the noise is its output's; the range before the coupling because the sensor's own output
//! saturates, upstream of the conditioner's capacitor. The DAQ's clamp commutes with removing
//! samples, so the chain clamps before `simulate_run` cuts the dropouts out, with the
//! same result. With every new stage off (`coupling = "dc"`, `cross_axis = 0`, no `range_g`, no
//! `bandwidth_hz`) the chain is the noise and the clamp, with the noise drawn in the order and
//! added with the arithmetic of the earlier in-loop code: the same bits.
//!
//! ## Bandwidth
//! `butter(2, bandwidth_hz, fs)` by the bilinear transform with prewarping
//! ([`crate::dsp::butter_lowpass_sos`], scipy's design: -3 dB exactly at `bandwidth_hz`, -12 dB
//! per octave), run causally from the steady state of the first sample's value (scipy
//! `sosfilt_zi` times `x[0]`): the sensor was on before the run.
//!
//! ## AC coupling
//! Per axis, the first-order high-pass
//! ```text
//! y[n] = a (y[n-1] + x[n] - x[n-1]),   a = tau / (tau + dt),   tau = 1 / (2 pi highpass_hz)
//! ```
//! started settled: the sensor was powered long before the run, at the run's first slip and
//! speed, so its state is the periodic steady state of that revolution. With `P = round(2 pi fs
//! / Omega_0)` the samples of one revolution at the first wheel speed `Omega_0`, the first `P`
//! samples are taken as one period of a periodic input: from `y[-1] = 0`, `x[-1] = x[P-1]`,
//! one pass over them gives `r = y[P-1]`; a pass from `y[-1] = s` adds `a^P s`, so the periodic
//! state is `s = r / (1 - a^P)`, and the whole record is filtered from `y[-1] = s`,
//! `x[-1] = x[P-1]`. Over a period of a periodic input, `(1 - a) sum y = a sum (x[n] - x[n-1])
//! = 0`: the mean per revolution is 0 from the first revolution on (to the wheel period's
//! fraction of a sample).
//!
//! ## Randomness
//! The cross-axis signs come from the run's ChaCha stream 6, drawn only when `cross_axis > 0`,
//! so that the other streams (and every plan without it) are unchanged; the noise from stream 1,
//! as before.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::plan::{Coupling, Plan};
use super::SimError;
use crate::dsp::{butter_lowpass_sos, sosfilt_in_place, sosfilt_zi};

use std::f64::consts::TAU;

/// One run's sensor chain after the ringing, built from the plan (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Chain {
    /// `m' = C m`, `C = I + c S`; `None` when `cross_axis` is 0.
    cross: Option<[[f64; 3]; 3]>,
    /// The bandwidth's second-order sections.
    lowpass: Option<Vec<[f64; 6]>>,
    noise_g: f64,
    range_g: Option<f64>,
    /// The high-pass's `a` and the settled start's period `P` in samples.
    highpass: Option<(f64, usize)>,
    clip_g: Option<f64>,
}

impl Chain {
    /// The chain of a run of `plan` whose wheel turns at `omega0` rad/s at the first sample;
    /// `rng_cross` is the run's cross-axis stream, drawn from only when `cross_axis > 0`.
    pub(super) fn new(plan: &Plan, omega0: f64, rng_cross: &mut ChaCha8Rng) -> Result<Chain, SimError> {
        let s = &plan.sensor;
        let fs = plan.daq_hz;
        let cross = (s.cross_axis > 0.0).then(|| {
            let mut c = [[0.0; 3]; 3];
            for (i, row) in c.iter_mut().enumerate() {
                for (k, v) in row.iter_mut().enumerate() {
                    *v = if i == k {
                        1.0
                    } else if rng_cross.gen::<bool>() {
                        s.cross_axis
                    } else {
                        -s.cross_axis
                    };
                }
            }
            c
        });
        let lowpass = s.bandwidth_hz.map(|b| lowpass_2nd("sensor.bandwidth_hz", b, fs)).transpose()?;
        let highpass = (s.coupling == Coupling::Ac).then(|| {
            let tau = 1.0 / (TAU * s.highpass_hz);
            let dt = 1.0 / fs;
            // one revolution at the first wheel speed, at least one sample
            let p = (TAU * fs / omega0).round();
            let p = if p.is_finite() && p >= 1.0 { p as usize } else { 1 };
            (tau / (tau + dt), p)
        });
        Ok(Chain { cross, lowpass, noise_g: s.noise_g, range_g: s.range_g, highpass, clip_g: plan.faults.clip_g })
    }

    /// Run the chain over the three axes in place (equal lengths; the samples of the whole run,
    /// before dropouts), drawing the noise from `rng_noise`.
    pub(super) fn apply(&self, axes: [&mut [f64]; 3], rng_noise: &mut ChaCha8Rng) {
        let [ax, ay, az] = axes;
        if let Some(c) = &self.cross {
            for ((x, y), z) in ax.iter_mut().zip(ay.iter_mut()).zip(az.iter_mut()) {
                let m = [*x, *y, *z];
                let row = |r: &[f64; 3]| r[0] * m[0] + r[1] * m[1] + r[2] * m[2];
                (*x, *y, *z) = (row(&c[0]), row(&c[1]), row(&c[2]));
            }
        }
        if let Some(sos) = &self.lowpass {
            for v in [&mut *ax, &mut *ay, &mut *az] {
                lowpass_settled(sos, v);
            }
        }
        // AC: the DAQ's clamp waits for the high-pass, which follows the noise and the range
        let clip_now = if self.highpass.is_none() { self.clip_g } else { None };
        for ((x, y), z) in ax.iter_mut().zip(ay.iter_mut()).zip(az.iter_mut()) {
            for c in [x, y, z] {
                let n: f64 = rng_noise.sample(StandardNormal);
                *c += self.noise_g * n;
                if let Some(r) = self.range_g {
                    *c = c.clamp(-r, r);
                }
                if let Some(clip) = clip_now {
                    *c = c.clamp(-clip, clip);
                }
            }
        }
        if let Some((a, p)) = self.highpass {
            for v in [ax, ay, az] {
                highpass_settled(v, a, p);
                if let Some(clip) = self.clip_g {
                    for c in v.iter_mut() {
                        *c = c.clamp(-clip, clip);
                    }
                }
            }
        }
    }
}

/// A 2nd-order Butterworth low-pass at `hz` for the sample rate `fs`, a design failure named as
/// the plan key `key` that set `hz`.
pub(super) fn lowpass_2nd(key: &str, hz: f64, fs: f64) -> Result<Vec<[f64; 6]>, SimError> {
    butter_lowpass_sos(2, hz, fs).map_err(|e| SimError::BadValue {
        key: key.into(),
        value: hz.to_string(),
        expected: e.to_string(),
    })
}

/// `x` through the sections in place, from the steady state of its first value.
pub(super) fn lowpass_settled(sos: &[[f64; 6]], x: &mut [f64]) {
    let x0 = x.first().copied().unwrap_or(0.0);
    let mut state: Vec<[f64; 2]> = sosfilt_zi(sos).iter().map(|z| [z[0] * x0, z[1] * x0]).collect();
    sosfilt_in_place(sos, &mut state, x);
}

/// `y[n] = a (y[n-1] + x[n] - x[n-1])` over `x` in place, started in the periodic steady state
/// of its first `period` samples (see the module docs).
fn highpass_settled(x: &mut [f64], a: f64, period: usize) {
    let head = &x[..period.min(x.len())];
    let Some(&wrap) = head.last() else { return };
    let pass = |mut y: f64, xs: &[f64]| {
        let mut prev = wrap;
        for &v in xs {
            y = a * (y + v - prev);
            prev = v;
        }
        y
    };
    let r = pass(0.0, head);
    let mut y = r / (1.0 - a.powf(head.len() as f64));
    let mut prev = wrap;
    for v in x.iter_mut() {
        let xi = *v;
        y = a * (y + xi - prev);
        prev = xi;
        *v = y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic input: from the first period on, the settled high-pass's output is periodic
    /// (each period the same to rounding) with zero mean, and its first sample is not a
    /// start-up transient.
    #[test]
    fn settled_highpass_is_periodic_with_zero_mean_from_the_start() {
        let p = 1000;
        let x: Vec<f64> = (0..5 * p)
            .map(|i| 80.0 + 20.0 * (TAU * i as f64 / p as f64).cos() + f64::from(i % p < 60) * -75.0)
            .collect();
        let mut y = x.clone();
        let fs = 10_000.0;
        let tau = 1.0 / (TAU * 0.5);
        let a = tau / (tau + 1.0 / fs);
        highpass_settled(&mut y, a, p);
        for k in 0..5 {
            let seg = &y[k * p..(k + 1) * p];
            let mean = seg.iter().sum::<f64>() / p as f64;
            assert!(mean.abs() < 1e-9, "period {k}: mean {mean}");
            for (u, v) in seg.iter().zip(&y[..p]) {
                assert!((u - v).abs() < 1e-9, "period {k}: {u} vs {v}");
            }
        }
        // the same filter from rest starts at 0 and carries the 80 g level for seconds
        let mut cold = x.clone();
        let mut yc = 0.0;
        let mut prev = x[0];
        for v in cold.iter_mut() {
            let xi = *v;
            yc = a * (yc + xi - prev);
            prev = xi;
            *v = yc;
        }
        let cold_mean = cold[..p].iter().sum::<f64>() / p as f64;
        assert!(cold_mean.abs() > 1.0, "{cold_mean}");
    }

    /// The high-pass has no DC gain and unit gain far above its corner; the settled low-pass
    /// passes a constant unchanged from its first sample.
    #[test]
    fn filter_gains_and_settled_lowpass_start() {
        let mut c = vec![3.0; 100];
        highpass_settled(&mut c, 0.99, 10);
        assert!(c.iter().all(|v| v.abs() < 1e-12), "{:?}", &c[..3]);
        let sos = butter_lowpass_sos(2, 1000.0, 10_000.0).unwrap();
        let mut k = vec![-7.5; 50];
        lowpass_settled(&sos, &mut k);
        assert!(k.iter().all(|v| (v + 7.5).abs() < 1e-12), "{:?}", &k[..3]);
        highpass_settled(&mut [], 0.9, 5); // an empty record: nothing to do, no panic
    }
}
