//! The built-in test rig: a simulated flat-belt campaign (SIMULATOR.md; paper sections II-III,
//! Table I).
//!
//! A tire with a triaxial accelerometer on its inner liner rolls on a flat belt (axle fixed, belt
//! at `Vx`) while the rig imposes a slip programme and measures slip, Fx, Fz and Vx. The output is
//! raw channels ([`Recording`]), not features, plus a truth table per revolution ([`TruthRow`])
//! that the pipeline never reads.
//!
//! ## Model (each item a plan parameter, see [`plan`])
//! - **Rig** ([`rig`]): commanded slip from the programme, followed by a first-order controller;
//!   the belt speed `Vx(t)` constant, or following a belt-speed programme (a ramp, or steps
//!   reached at a set acceleration; [`rig::SpeedProfile`]);
//!   `Omega = Vx (1 + kappa) / Re`, and the wheel angle `theta` is integrated from Omega
//!   (trapezoidal rule at the DAQ rate), so the samples per revolution follow speed and slip
//!   (`2 pi fs / Omega`: 1237 at 60 km/h and 2474 at 30 km/h, 4020 N, free rolling). The
//!   accelerations take `dOmega/dt = (Vx' (1 + kappa) + Vx kappa') / Re`: the centripetal
//!   `Omega^2 r` follows the speed, and the circumferential axis gains the tangential `r dOmega/dt`
//!   (over a revolution between the tops of the wheel, `ax` averages to `r_l dOmega/dt`).
//! - **Force** ([`magic_formula`]): `Fx = MF(kappa, Fz, mu)`, peak at slip 0.12 (driving) and
//!   0.13 (braking).
//! - **Tire** ([`tire`]): the liner's radius `r(phi)` (flat over the contact patch, half-angle
//!   from the MF 6.x contact length, C2 bending zones at entry and exit, a small buckle at the
//!   centre) deformed by Fx (pressure-centre shift, leading/trailing sharpness); the
//!   accelerations are the second time derivative of the liner point's position plus gravity,
//!   projected on the sensor glued to the liner. Slip reaches the signals only through Omega and
//!   Fx.
//! - **Imperfections**: white noise per axis; tread-block impact ringing at entry and exit
//!   (`A e^(-t/tau) sin(2 pi f t)`, `f` drawn in 1-3 kHz, `A = ringing_g (Vx / 60 km/h)^2` at the
//!   impact's belt speed,
//!   on az, -0.6 A on ax, 0.25 A on ay); a
//!   revolution-to-revolution gain `1 + scatter z`, `z` standard normal truncated to +-2.5, on the
//!   kinematic part, blended across the
//!   top of the wheel (smoothstep), so it is constant over each patch; a fixed sensor rotation
//!   `Rz Ry Rx` (misalignment) mixing the axes; a quantised encoder (`encoder_counts` per
//!   revolution) with a zero drawn from the seed; optional dropouts (samples removed, the time
//!   channel jumps, the rig's samples in the gap removed with them) and clipping.
//! - **Torsion** ([`torsion`], optional: `torsion_hz`): the belt carrying the sensor follows the
//!   rim through a damped torsional mode driven by `-R Fx`; the sensor sees the belt's angle,
//!   speed and acceleration, the encoder and the rig's label the rim's, and Fx the belt's slip.
//! - **Sensor chain** ([`chain`]): after the rotation and the ringing, cross-axis sensitivity
//!   (`cross_axis`), the sensor's bandwidth (`bandwidth_hz`, a second-order Butterworth), the
//!   noise, its full scale (`range_g`), the conditioner's coupling (`coupling = "dc"`, or `"ac"`:
//!   a first-order high-pass at `highpass_hz`, started settled, as an IEPE chain has), then the
//!   DAQ's dropouts and clipping. [`Plan::paper_iepe`] is the paper campaign on the AC chain.
//! - **Rig channels** on their own clock (`rig_hz`, whose sample times are DAQ sample times:
//!   `t = (k * daq_hz/rig_hz) / daq_hz`), with white noise.
//!
//! ## Channels
//! `t_s[i] = i / daq_hz`; `ax_g, ay_g, az_g` in g (x circumferential in the rolling direction, z
//! towards the wheel centre); `angle_deg` the encoder, wrapped to `[0, 360)`; reference `slip`,
//! `fx_n`, `fz_n`, `vx_kmh` as [`Series`].
//!
//! ## Truth
//! One [`TruthRow`] per complete revolution, in the encoder's frame: `centre_deg` the encoder
//! angle when the sensor crosses the patch centre (unquantised), `entry_deg`/`exit_deg` the
//! centre -/+ the half-angle, each wrapped to `[0, 360)`; `t_s` that crossing's time (linear
//! interpolation between samples); `slip` and `fx_n` the true values there. Every recording
//! starts 90-270 deg (drawn from the seed) before its first patch centre and ends 90-270 deg
//! after its last, so the revolutions whose +-45 deg lie inside the recording (the truth rows)
//! are exactly those whose +-35 deg window lies inside it, and a plan's `revolutions` are exact.
//! A `duration_s` run is cut back to its last sample at least 90 deg from any patch centre.
//!
//! ## The paper plan ([`Plan::paper`]; before the calibration [`Plan::paper_ideal`])
//! 18 runs `ds{1,2,3}_{30,60}kmh_{2680,4020,5360}n` (speeds outer, loads inner). Complete
//! revolutions per run, in that order:
//!
//! | data set | programme | 30 km/h: 2680 / 4020 / 5360 N | 60 km/h: 2680 / 4020 / 5360 N | total |
//! |---|---|---|---|---|
//! | 1 | steps -4,-3,-2,-1,1,2,3,4 % | 181 / 181 / 180 | 180 / 180 / 180 | 1082 |
//! | 2 | triangle, amplitude 3 %, 2 periods | 111 / 111 / 111 | 111 / 111 / 111 | 666 |
//! | 3 | triangle, amplitude 30 %, 1 period | 79 / 79 / 78 | 78 / 78 / 78 | 470 |
//!
//! Each step is held for an eighth of the run's nominal length (about 2.8 s, 22 revolutions, at
//! 60 km/h; the run lasts about 22 s at 60 km/h and 45 s at 30 km/h), about 4.1 million DAQ
//! samples in all.
//!
//! ## Plan format (TOML)
//! Every key except the `[[dataset]]` entries is optional; unknown keys are errors. This is the
//! paper plan before the calibration ([`PAPER_IDEAL_PLAN_TOML`], `--plan paper-ideal`), listing
//! every key with its default, unit and range; `--plan paper` ([`PAPER_PLAN_TOML`]) is the same
//! file with the calibrated keys marked (see [`Plan::paper`]):
//!
#![doc = concat!("```toml\n", include_str!("paper_ideal.toml"), "```\n")]
//!
//! Programmes: `{ kind = "constant", slip = 0.02 }`, `{ kind = "steps", levels = [...],
//! hold_s = 2.0 }` (`hold_s` optional), `{ kind = "triangle", amplitude = 0.03, periods = 2.0 }`
//! or `period_s = 5.0`. Slips are ratios in [-0.5, 0.5].
//!
//! Belt-speed programmes (`speed_programme`, instead of `speeds_kmh`; the data set then has one run
//! per load, named `ds<id>_ramp<from>to<to>kmh_<fz>n` or `ds<id>_steps<lowest>to<highest>kmh_<fz>n`):
//! `{ kind = "ramp", from_kmh = 40.0, to_kmh = 70.0, start_s = 2.0, ramp_s = 6.0 }` (`start_s`
//! default 0, `ramp_s` default the rest of the run), `{ kind = "steps", levels_kmh = [40.0, 70.0],
//! hold_s = 5.0, accel_mps2 = 2.0 }` (`hold_s` default an equal share of the run, `accel_mps2`
//! default 2, in (0, 50], each transition within its hold). Speeds in (0, 400] km/h. The run's
//! nominal `vx_kmh` (the manifest's and the samples') is the programme's time mean over the run's
//! nominal length ([`rig::nominal_run_s`]); the rig's `vx_kmh` channel records `Vx(t)`.
//! [`SPEED_CHANGES_PLAN_TOML`] is a short example (a ramp and steps, with gaps):
//!
#![doc = concat!("```toml\n", include_str!("speed_changes.toml"), "```\n")]
//!
//! ## Determinism
//! Each run draws from its own `ChaCha8Rng::seed_from_u64(seed ^ splitmix64(index))` (one stream
//! per purpose), so the same `(plan, spec, index, seed)` gives the same recording bit for bit on
//! one platform, and runs can be simulated in any order or in parallel ([`simulate_all`]).

pub mod chain;
pub mod cost;
pub mod flattrac;
pub mod magic_formula;
pub mod plan;
pub mod rig;
pub mod tire;
pub mod torsion;

pub use plan::{
    Coupling, DatasetPlan, FaultParams, ForceParams, Plan, Programme, RigParams, RollingRadius, RunLength, RunSpec,
    ScatterMode, SensorParams, SpeedProgramme, TireParams, BUILTIN_PLANS, MAX_RUNS, PAPER_IDEAL_PLAN_TOML,
    PAPER_IEPE_PLAN_TOML, PAPER_PLAN_TOML, SPEED_CHANGES_PLAN_TOML,
};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::recording::{Recording, Reference, Series, TruthRow};
use crate::G;
use chain::Chain;
pub use flattrac::RigDraws;
use flattrac::RigReport;
use magic_formula::MagicFormula;
use rig::{Controller, SpeedProfile};
use tire::{Liner, PatchGeometry};
use torsion::Torsion;

use std::f64::consts::{PI, TAU};

/// Errors of the simulator and its plan.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plan is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("plan: {message}")]
    Parse {
        /// The TOML parser's message (it names the key, line and column).
        message: String,
    },
    /// A plan value is out of its documented range or inconsistent with another.
    #[error("plan: {key} = {value}: expected {expected}")]
    BadValue {
        /// The key, e.g. `tire.liner_radius_m` or `dataset[0].loads_n`.
        key: String,
        /// The offending value.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// The Magic Formula cannot be built at a load and friction level.
    #[error("magic formula at Fz = {fz_n} N, mu = {mu}: {what}")]
    MagicFormula {
        /// The load, N.
        fz_n: f64,
        /// The friction level.
        mu: f64,
        /// What is wrong.
        what: String,
    },
    /// A run spec's value is out of range (specs built by hand rather than by [`Plan::runs`]).
    #[error("run {run}: {key} = {value}: expected {expected}")]
    BadRun {
        /// The run name.
        run: String,
        /// The field.
        key: String,
        /// The value.
        value: String,
        /// What was expected.
        expected: String,
    },
}

/// One simulated run: its spec, the recording and the truth rows.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    /// The run.
    pub spec: RunSpec,
    /// The raw channels, as a real rig would record them.
    pub recording: Recording,
    /// What the simulator knows per complete revolution (never a channel of the recording).
    pub truth: Vec<TruthRow>,
    /// What the run's rig drew: its label's errors and clock offset ([`flattrac`]).
    pub rig: RigDraws,
}

/// SplitMix64's output function (Steele, Lea, Flood 2014), used to decorrelate run seeds.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Simulate every run of `plan` (in parallel; the result is in [`Plan::runs`] order and does not
/// depend on the thread count).
pub fn simulate_all(plan: &Plan, seed: u64) -> Result<Vec<SimRun>, SimError> {
    use rayon::prelude::*;
    plan.validate()?;
    let runs = plan.runs();
    runs.par_iter().enumerate().map(|(i, spec)| simulate_run(plan, spec, i, seed)).collect()
}

/// A tread-block impact burst.
#[derive(Debug, Clone, Copy)]
struct Burst {
    t0: f64,
    amp: f64,
    omega: f64,
}

fn bad_run(spec: &RunSpec, key: &str, value: impl ToString, expected: &str) -> SimError {
    SimError::BadRun { run: spec.name.clone(), key: key.into(), value: value.to_string(), expected: expected.into() }
}

fn check_spec(plan: &Plan, spec: &RunSpec) -> Result<(), SimError> {
    let ok = |v: f64, lo: f64, hi: f64| v.is_finite() && v > lo && v <= hi;
    if !ok(spec.vx_kmh, 0.0, 400.0) {
        return Err(bad_run(spec, "vx_kmh", spec.vx_kmh, "a speed in (0, 400] km/h"));
    }
    if !ok(spec.fz_n, 0.0, 20_000.0) {
        return Err(bad_run(spec, "fz_n", spec.fz_n, "a load in (0, 20000] N"));
    }
    if !ok(spec.mu, 0.0, 3.0) {
        return Err(bad_run(spec, "mu", spec.mu, "a friction level in (0, 3]"));
    }
    let slips: Vec<f64> = match &spec.programme {
        Programme::Constant { slip } => vec![*slip],
        Programme::Steps { levels, .. } => levels.clone(),
        Programme::Triangle { amplitude, .. } => vec![*amplitude],
    };
    if slips.is_empty() || slips.iter().any(|s| !(s.is_finite() && s.abs() <= 0.5)) {
        return Err(bad_run(spec, "programme", format!("{slips:?}"), "slips in [-0.5, 0.5]"));
    }
    match spec.length {
        RunLength::Revolutions(n) if (1..=10_000_000).contains(&n) => {}
        RunLength::Duration(s) if ok(s, 0.0, 3600.0) => {}
        l => return Err(bad_run(spec, "length", format!("{l:?}"), "1..=1e7 revolutions or (0, 3600] s")),
    }
    if let Some(p) = &spec.speed_programme {
        let re = PatchGeometry::new(&plan.tire, spec.fz_n, spec.vx_kmh).effective_radius_m;
        let run_s = rig::nominal_run_s(Some(p), spec.vx_kmh, spec.length, re);
        plan::check_speed(p, Some(run_s))
            .map_err(|(key, value, expected)| bad_run(spec, &format!("speed_programme.{key}"), value, &expected))?;
    }
    Ok(())
}

/// Keep the entries `k` of `v` whose `keep[k * stride]` is true (or beyond `keep`).
fn retain_kept(v: &mut Vec<f64>, keep: &[bool], stride: usize) {
    let mut idx = 0;
    v.retain(|_| {
        let k = keep.get(idx * stride).copied().unwrap_or(true);
        idx += 1;
        k
    });
}

/// Simulate one run. Deterministic for `(plan, spec, index, seed)`; runs are independent.
pub fn simulate_run(plan: &Plan, spec: &RunSpec, index: usize, seed: u64) -> Result<SimRun, SimError> {
    plan.validate()?;
    check_spec(plan, spec)?;
    let tire = &plan.tire;
    let sensor = &plan.sensor;
    let fs = plan.daq_hz;
    let dt = 1.0 / fs;
    let ratio = (plan.daq_hz / plan.rig_hz).round().max(1.0) as usize;
    let fz = spec.fz_n;
    let geom = PatchGeometry::new(tire, fz, spec.vx_kmh);
    let mf = MagicFormula::new(&plan.force, fz, spec.mu)?;
    let vx = spec.vx_kmh / 3.6;
    let re = geom.effective_radius_m;
    let rev_s = TAU * re / vx;
    let run_s = match (&spec.speed_programme, spec.length) {
        (None, RunLength::Revolutions(n)) => (n as f64 + 1.0) * rev_s,
        (Some(p), length) => rig::nominal_run_s(Some(p), spec.vx_kmh, length, re),
        (None, RunLength::Duration(s)) => s,
    };
    // the belt speed Vx(t) and its rate (m/s, m/s²); `None`: constant at `vx`
    let belt = spec.speed_programme.as_ref().map(|p| SpeedProfile::new(p, run_s));
    let belt_at = |t: f64| belt.as_ref().map_or((vx, 0.0), |b| b.at(t));

    let base = seed ^ splitmix64(index as u64);
    let stream = |k: u64| {
        let mut r = ChaCha8Rng::seed_from_u64(base);
        r.set_stream(k);
        r
    };
    let mut rng_setup = stream(0);
    let mut rng_noise = stream(1);
    let mut rng_ring = stream(2);
    let mut rng_gain = stream(3);
    let mut rng_rig = stream(4);
    let mut rng_fault = stream(5);

    let encoder_zero_deg: f64 = rng_setup.gen_range(0.0..360.0);
    let margin_start = rng_setup.gen_range(0.5 * PI..1.5 * PI);
    let margin_end = rng_setup.gen_range(0.5 * PI..1.5 * PI);

    // Misalignment: R = Rz(c) Ry(b) Rx(a).
    let [ma, mb, mc] = sensor.misalignment_deg.map(f64::to_radians);
    let (sa, ca) = ma.sin_cos();
    let (sb, cb) = mb.sin_cos();
    let (sc, cc) = mc.sin_cos();
    let rot = [
        [cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa],
        [sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa],
        [-sb, cb * sa, cb * ca],
    ];

    let tau = plan.rig.controller_tau_s;
    let kappa0 = rig::command(&spec.programme, 0.0, run_s);
    let mut ctrl = Controller::new(kappa0, tau, dt);
    let omega_of = |v: f64, k: f64| v * (1.0 + k) / re;
    let fx0 = mf.fx(kappa0);
    let shift0 = Liner::new(tire, &geom, fx0, fz).shift_rad;
    // the belt's twist on the rim (torsion.rs), settled at the first force; none: a rigid wheel
    let mut twist =
        tire.torsion_hz.map(|hz| Torsion::new(tire, hz, tire.unloaded_radius_m - geom.delta_m, kappa0, fx0));
    let psi0 = twist.map_or(0.0, |tw| tw.psi);
    // the rim's (the encoder's) polar angle from the downward vertical; the sensor is at
    // theta + psi, starting `margin_start` before the first patch centre
    let mut theta = shift0 - margin_start - psi0;
    let mut omega = omega_of(belt_at(0.0).0, kappa0);
    // the rest of the sensor chain (cross-axis to the DAQ's clamp), run over the whole record
    let chain = Chain::new(plan, omega, &mut stream(6))?;
    // the rig's label errors, clock and filter (flattrac.rs)
    let report = RigReport::new(&plan.rig, plan.rig_hz, &mut stream(7))?;

    let (n_revs, max_samples) = match spec.length {
        RunLength::Revolutions(n) => (n, ((3.0 * run_s + 10.0) * fs) as usize),
        RunLength::Duration(s) => (usize::MAX, (s * fs).ceil() as usize),
    };
    let u_end = match spec.length {
        RunLength::Revolutions(n) => TAU * (n as f64 - 1.0) + margin_end,
        RunLength::Duration(_) => f64::INFINITY,
    };
    let cap = ((run_s * fs * 1.02) as usize + 16).min(max_samples);
    let mut t_s = Vec::with_capacity(cap);
    let mut ax = Vec::with_capacity(cap);
    let mut ay = Vec::with_capacity(cap);
    let mut az = Vec::with_capacity(cap);
    let mut angle = Vec::with_capacity(cap);
    let rig_cap = cap / ratio + 2;
    let mut rig_t = Vec::with_capacity(rig_cap);
    let (mut r_slip, mut r_fx, mut r_fz, mut r_vx) = (
        Vec::with_capacity(rig_cap),
        Vec::with_capacity(rig_cap),
        Vec::with_capacity(rig_cap),
        Vec::with_capacity(rig_cap),
    );
    let mut truth = Vec::new();

    let counts = f64::from(sensor.encoder_counts);
    let ring_amp = sensor.ringing_g * (spec.vx_kmh / 60.0).powi(2); // at the constant speed
    let ring_tau = sensor.ringing_decay_s;
    let mut bursts: [Option<Burst>; 2] = [None, None];
    let mut gains: Vec<f64> = Vec::with_capacity(n_revs.min(1 << 20) + 4);
    let scatter = sensor.scatter;
    let mut gain = |j: usize, rng: &mut ChaCha8Rng| -> f64 {
        while gains.len() <= j {
            let z: f64 = rng.sample(StandardNormal);
            gains.push(1.0 + scatter * z.clamp(-2.5, 2.5));
        }
        gains.get(j).copied().unwrap_or(1.0)
    };
    let smooth = |s: f64| s * s * (3.0 - 2.0 * s);

    let mut prev: Option<(f64, f64, f64, f64, f64)> = None; // (t, u, theta, kappa, fx)
    let mut cached = (kappa0, fx0, Liner::new(tire, &geom, fx0, fz));
    let mut next_centre: usize = 0;
    let mut last_clear = 0usize; // last sample at least 90 deg from any patch centre
    let mut i = 0usize;
    let mut rig_phase = 0usize; // i mod ratio
    while i < max_samples {
        let t = i as f64 / fs;
        let (vx_t, vx_dot) = belt_at(t);
        if i > 0 {
            ctrl.step(rig::command(&spec.programme, t, run_s));
            let w = omega_of(vx_t, ctrl.kappa);
            theta += 0.5 * (omega + w) * dt;
            omega = w;
        }
        let kappa = ctrl.kappa;
        // d/dt of Vx (1 + kappa) / Re; the constant-speed form kept as it was (same bits)
        let omega_dot = if belt.is_some() {
            (vx_dot * (1.0 + kappa) + vx_t * ctrl.kappa_dot) / re
        } else {
            vx * ctrl.kappa_dot / re
        };
        // the slip that sets Fx: the rim's, or with torsion the belt's through the relaxation
        let slip_fx = match twist.as_mut() {
            Some(tw) => {
                if i > 0 {
                    tw.advance(dt, kappa, vx_t, re);
                }
                tw.slip_fx
            }
            None => kappa,
        };
        // the force and the liner's shape, recomputed when the slip has moved by more than 1e-9
        // (an Fx change below 1e-4 N): a settled step costs no Magic Formula or shape per sample
        if (slip_fx - cached.0).abs() > 1e-9 || i == 0 {
            let fx = mf.fx(slip_fx);
            cached = (slip_fx, fx, Liner::new(tire, &geom, fx, fz));
        }
        let (fx, liner) = (cached.1, cached.2);
        // the sensor's angle, speed and angular acceleration: the rim's plus the belt's twist
        let (theta_s, omega_s, omega_dot_s) = match twist.as_mut() {
            Some(tw) => {
                tw.accelerate(fx, omega_dot);
                (theta + tw.psi, omega + tw.psi_dot, omega_dot + tw.psi_ddot)
            }
            None => (theta, omega, omega_dot),
        };
        let u = theta_s - liner.shift_rad; // unwrapped angle from the first patch centre
        if u >= u_end {
            break;
        }
        let k = (u / TAU).round();
        let phi = u - TAU * k;
        if phi.abs() >= 0.5 * PI {
            last_clear = i;
        }
        let a = liner.half_angle_rad();

        if let Some((tp, up, thp, kp, fxp)) = prev {
            // patch-centre crossing
            let target = TAU * next_centre as f64;
            if up < target && u >= target && next_centre < n_revs {
                let s = (target - up) / (u - up);
                let th_c = thp + s * (theta - thp);
                let centre = (th_c.to_degrees() + encoder_zero_deg).rem_euclid(360.0);
                let a_deg = a.to_degrees();
                truth.push(TruthRow {
                    revolution: next_centre,
                    t_s: tp + s * dt,
                    entry_deg: (centre - a_deg).rem_euclid(360.0),
                    exit_deg: (centre + a_deg).rem_euclid(360.0),
                    centre_deg: centre,
                    slip: kp + s * (kappa - kp),
                    fx_n: fxp + s * (fx - fxp),
                });
                next_centre += 1;
            }
            // entry and exit impacts
            let phi_p = up - TAU * k;
            for edge in [-a, a] {
                if phi_p < edge && phi >= edge && ring_amp > 0.0 {
                    let s = (edge - phi_p) / (phi - phi_p);
                    let f_hz = rng_ring.gen_range(sensor.ringing_min_hz..=sensor.ringing_max_hz);
                    // the impact grows with the belt speed at the moment
                    let ring = if belt.is_some() { sensor.ringing_g * (vx_t * 3.6 / 60.0).powi(2) } else { ring_amp };
                    let amp = ring * rng_ring.gen_range(0.7..1.3);
                    let burst = Burst { t0: tp + s * dt, amp, omega: TAU * f_hz };
                    // a free slot, else replace the older burst
                    let slot = match (bursts[0], bursts[1]) {
                        (None, _) => 0,
                        (_, None) => 1,
                        (Some(b0), Some(b1)) => usize::from(b1.t0 < b0.t0),
                    };
                    if let Some(b) = bursts.get_mut(slot) {
                        *b = Some(burst);
                    }
                }
            }
        }
        prev = Some((t, u, theta, kappa, fx));

        // accelerations
        let sf = tire::specific_force(&liner, phi, theta_s, omega_s, omega_dot_s, tire.lateral_ratio);
        let j = (k + 1.0).max(0.0) as usize; // revolution k -> gain index k + 1
        let g = if phi > 0.5 * PI {
            let s = 0.5 * smooth((phi - 0.5 * PI) / PI);
            let (g0, g1) = (gain(j, &mut rng_gain), gain(j + 1, &mut rng_gain));
            g0 + (g1 - g0) * s
        } else if phi < -0.5 * PI && j > 0 {
            let s = 0.5 + 0.5 * smooth((phi + PI) / PI);
            let (g0, g1) = (gain(j - 1, &mut rng_gain), gain(j, &mut rng_gain));
            g0 + (g1 - g0) * s
        } else {
            gain(j, &mut rng_gain)
        };
        let v: [f64; 3] = match sensor.scatter_mode {
            ScatterMode::Whole => std::array::from_fn(|c| (g * sf.kinematic[c] + sf.gravity[c]) / G),
            ScatterMode::Patch => {
                // the rigid liner circle's kinematic part (tire::specific_force at r = r_l)
                let rl = tire.liner_radius_m;
                let rigid = [rl * omega_dot_s, 0.0, rl * omega_s * omega_s];
                std::array::from_fn(|c| (rigid[c] + g * (sf.kinematic[c] - rigid[c]) + sf.gravity[c]) / G)
            }
        };
        let mut m: [f64; 3] = std::array::from_fn(|r| rot[r][0] * v[0] + rot[r][1] * v[1] + rot[r][2] * v[2]);
        for b in bursts.iter_mut() {
            if let Some(bu) = *b {
                let e = t - bu.t0;
                if e > 12.0 * ring_tau {
                    *b = None;
                } else if e >= 0.0 {
                    let env = bu.amp * (-e / ring_tau).exp();
                    let s = (bu.omega * e).sin();
                    m[0] -= 0.6 * env * s;
                    m[1] += 0.25 * env * s;
                    m[2] += env * s;
                }
            }
        }
        t_s.push(t);
        ax.push(m[0]);
        ay.push(m[1]);
        az.push(m[2]);
        let enc = ((theta.to_degrees() + encoder_zero_deg) * counts / 360.0).floor().rem_euclid(counts);
        angle.push(enc * 360.0 / counts);
        if rig_phase == 0 {
            // noiseless here: the rig's clock and filter, then the noise, after the loop
            rig_t.push(t);
            r_slip.push(report.label(kappa, t));
            r_fx.push(fx);
            r_fz.push(fz);
            r_vx.push(if belt.is_some() { vx_t * 3.6 } else { spec.vx_kmh });
        }
        rig_phase = if rig_phase + 1 == ratio { 0 } else { rig_phase + 1 };
        i += 1;
    }
    report.clock_and_filter(&rig_t, [&mut r_slip, &mut r_fx, &mut r_fz, &mut r_vx]);
    // the channels' noise, drawn slip, Fx, Fz, Vx per rig sample as the in-loop code did
    let r = &plan.rig;
    for k in 0..rig_t.len() {
        let n = |g: &mut ChaCha8Rng| -> f64 { g.sample(StandardNormal) };
        r_slip[k] += r.slip_noise * n(&mut rng_rig);
        r_fx[k] += r.fx_noise_n * n(&mut rng_rig);
        r_fz[k] += r.fz_noise_n * n(&mut rng_rig);
        r_vx[k] += r.vx_noise_kmh * n(&mut rng_rig);
    }
    if let RunLength::Duration(_) = spec.length {
        // cut back to the last sample clear of every patch centre
        let n = last_clear + 1;
        for v in [&mut t_s, &mut ax, &mut ay, &mut az, &mut angle] {
            v.truncate(n);
        }
        let t_end = t_s.last().copied().unwrap_or(0.0);
        let n_rig = rig_t.iter().take_while(|t| **t <= t_end).count();
        for v in [&mut rig_t, &mut r_slip, &mut r_fx, &mut r_fz, &mut r_vx] {
            v.truncate(n_rig);
        }
        truth.retain(|r| r.t_s < t_end);
    } else if truth.len() != n_revs {
        return Err(bad_run(spec, "length", truth.len(), "the requested revolutions within the sample cap"));
    }
    // before the dropouts: the sensor and its conditioner see the signal the DAQ misses
    chain.apply([&mut ax, &mut ay, &mut az], &mut rng_noise);

    // dropouts: gaps in time (samples removed)
    let t_end = t_s.last().copied().unwrap_or(0.0);
    let gap = plan.faults.dropout_s;
    if plan.faults.dropouts > 0 && t_end > 2.0 * gap {
        let mut keep = vec![true; t_s.len()];
        for _ in 0..plan.faults.dropouts {
            let lo = 0.1 * t_end;
            let hi = (0.9 * t_end - gap).max(lo + f64::EPSILON);
            let start = rng_fault.gen_range(lo..hi);
            let i0 = (start * fs).ceil() as usize;
            let i1 = ((start + gap) * fs).ceil() as usize;
            for k in keep.iter_mut().take(i1).skip(i0) {
                *k = false;
            }
        }
        for v in [&mut t_s, &mut ax, &mut ay, &mut az, &mut angle] {
            retain_kept(v, &keep, 1);
        }
        // the rig's samples in a gap go too (rig sample k is DAQ sample k * ratio), so that every
        // rig sample still has its DAQ row and the recording can be written as one table (CSV)
        for v in [&mut rig_t, &mut r_slip, &mut r_fx, &mut r_fz, &mut r_vx] {
            retain_kept(v, &keep, ratio);
        }
    }

    let series = |t: &[f64], v: Vec<f64>| Series { t_s: t.to_vec(), values: v };
    let recording = Recording {
        name: spec.name.clone(),
        t_s,
        ax_g: Some(ax),
        ay_g: Some(ay),
        az_g: az,
        angle_deg: Some(angle),
        reference: Reference {
            slip: Some(series(&rig_t, r_slip)),
            fx_n: Some(series(&rig_t, r_fx)),
            fz_n: Some(series(&rig_t, r_fz)),
            vx_kmh: Some(series(&rig_t, r_vx)),
        },
    };
    Ok(SimRun { spec: spec.clone(), recording, truth, rig: report.draws })
}
