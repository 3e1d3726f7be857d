//! The simulation plan: which runs to simulate and with which tire, sensor and rig (SIMULATOR.md,
//! "What it models" and "The default campaign"). Read from TOML ([`Plan::from_toml`]); unknown keys
//! are errors and every value is checked against its documented range ([`Plan::validate`]).
//! A plan has at most [`MAX_RUNS`] runs.
//! The format, with every key, its default, unit and range, is the paper plan in the
//! [module documentation](super).

use serde::{Deserialize, Serialize};

use super::magic_formula::MagicFormula;
use super::rig;
use super::tire::PatchGeometry;
use super::SimError;
use crate::util::Num;

/// The paper's campaign as calibrated (`--plan paper`, [`Plan::paper`]), as TOML: every key, the
/// calibrated ones marked with their sources.
pub const PAPER_PLAN_TOML: &str = include_str!("paper.toml");

/// [`PAPER_PLAN_TOML`] on a DC chain (`--plan paper-mems`, [`Plan::paper_mems`]).
pub const PAPER_MEMS_PLAN_TOML: &str = include_str!("paper_mems.toml");

/// The paper's campaign as it was simulated before the calibration (`--plan paper-ideal`): an
/// ideal rig and a DC chain, every model key at its default, documented with its unit and range
/// ([`Plan::paper_ideal`]). Its samples are byte-identical to those of the plan that was
/// `--plan paper` until then.
pub const PAPER_IDEAL_PLAN_TOML: &str = include_str!("paper_ideal.toml");

/// The ideal paper campaign on an IEPE chain: every run, seed and programme of [`PAPER_IDEAL_PLAN_TOML`],
/// the accelerometer AC-coupled at 0.5 Hz (see the file's comments and [`Plan::paper_iepe`]).
pub const PAPER_IEPE_PLAN_TOML: &str = include_str!("paper_iepe.toml");

/// The built-in plans by name, as `--plan NAME` takes them: `paper` ([`Plan::paper`], calibrated,
/// IEPE), `paper-mems` ([`Plan::paper_mems`], the same on a DC chain), `paper-ideal`
/// ([`Plan::paper_ideal`], the plan before the calibration) and `paper-iepe`
/// ([`Plan::paper_iepe`], that one AC-coupled).
pub const BUILTIN_PLANS: [&str; 4] = ["paper", "paper-mems", "paper-ideal", "paper-iepe"];

/// A short campaign with belt-speed changes (a ramp, and steps) and gaps, for tests of speed
/// changes; about 32 s of recording in all (see the file's comments).
pub const SPEED_CHANGES_PLAN_TOML: &str = include_str!("speed_changes.toml");

/// The most runs a plan may have, over all its data sets (speeds x loads, or loads for a data set
/// with a speed programme). The paper's campaign has 18; the cap keeps a small plan file from
/// asking for an unbounded number of runs (issue 10: 200 x 200 runs in 3 KB).
pub const MAX_RUNS: usize = 10_000;

/// A simulation plan: rates, models and the data sets to simulate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// DAQ (accelerometer and encoder) sample rate, Hz. Default 10000, range [1000, 1e6].
    #[serde(default = "default_daq_hz")]
    pub daq_hz: f64,
    /// Rig reference-channel rate, Hz. Default 1000; must divide `daq_hz` (ratio an integer >= 1).
    #[serde(default = "default_rig_hz")]
    pub rig_hz: f64,
    /// Tire and liner-shape model.
    #[serde(default)]
    pub tire: TireParams,
    /// Magic Formula force model.
    #[serde(default)]
    pub force: ForceParams,
    /// Accelerometer and encoder imperfections.
    #[serde(default)]
    pub sensor: SensorParams,
    /// Rig controller and measurement noise.
    #[serde(default)]
    pub rig: RigParams,
    /// Optional faults (off by default).
    #[serde(default)]
    pub faults: FaultParams,
    /// The data sets, in order (TOML `[[dataset]]`).
    pub dataset: Vec<DatasetPlan>,
}

fn default_daq_hz() -> f64 {
    10_000.0
}
fn default_rig_hz() -> f64 {
    1_000.0
}
fn default_mu() -> f64 {
    1.0
}

/// Tire geometry and the inner liner's deformation law (see [`super::tire`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TireParams {
    /// Unloaded radius R0, m. Default 0.334, range [0.2, 0.6].
    pub unloaded_radius_m: f64,
    /// Inner-liner radius r_l, m. Default 0.32, range [0.15, 0.6] and below R0.
    pub liner_radius_m: f64,
    /// Vertical stiffness kz, N/m (`delta = Fz/kz`). Default 230000, range [5e4, 2e6].
    pub vertical_stiffness_n_per_m: f64,
    /// MF 6.x contact-length coefficient q1. Default 0.67, range [0.1, 2].
    pub patch_q1: f64,
    /// MF 6.x contact-length coefficient q2. Default 0.73, range [0, 3].
    pub patch_q2: f64,
    /// Liner depth at the patch centre as a fraction of `delta`. Default 0.6, range [0.1, 1.5].
    pub liner_deflection_ratio: f64,
    /// Width of the bending zone inside each patch edge, deg. Default 6, range [0.5, 20].
    pub inner_transition_deg: f64,
    /// Width of the bending zone outside each patch edge, deg. Default 20, range [2, 60].
    pub outer_transition_deg: f64,
    /// Reverse (buckling) curvature of the liner at the patch centre, 1/m. Default 0.35, range [0, 5].
    pub buckle_curvature_per_m: f64,
    /// Relative growth of the buckle per unit `Fx/Fz`. Default 0.3, range [0, 1].
    pub buckle_force_gain: f64,
    /// Leading/trailing inner-zone sharpness asymmetry per unit `Fx/Fz`. Default 0.12, range [0, 0.5].
    pub asymmetry_gain: f64,
    /// Sharpening of both inner zones per unit `|Fx|/Fz`. Default 0.25, range [0, 1].
    pub sharpening_gain: f64,
    /// Pressure-centre shift towards the trailing edge per kN of Fx, m/kN. Default 0.0015, range [0, 0.01].
    pub centre_shift_m_per_kn: f64,
    /// Lateral liner displacement per unit radial deflection. Default 0.1, range [0, 1].
    pub lateral_ratio: f64,
    /// The effective rolling radius law: `"delta/3"` (`R0 - delta/3`, the default) or
    /// `"mf-tyre"` (TNO MF-Tyre 6.1, with the `mf_*` keys; the vertical stiffness then grows with
    /// speed, which also shortens the patch).
    pub rolling_radius: RollingRadius,
    /// MF-Tyre 6.1's `Re = R_Omega - (Fz0/Cz)(D atan(B rho_d) + F rho_d)`: B. Default 8.4, range [0, 50].
    pub mf_re_b: f64,
    /// D. Default 0.26, range [0, 2].
    pub mf_re_d: f64,
    /// F. Default 0.074, range [0, 1].
    pub mf_re_f: f64,
    /// `R_Omega = R0 (Q_RE0 + Q_V1 (V/V0)^2)`: Q_RE0. Default 1, range [0.9, 1.1].
    pub mf_q_re0: f64,
    /// Q_V1. Default 7e-4, range [0, 0.01].
    pub mf_q_v1: f64,
    /// The vertical stiffness's growth with speed, `Cz = kz (1 + Q_V2 V/V0)`: Q_V2. Default 0.047,
    /// range [0, 0.5].
    pub mf_q_v2: f64,
    /// The reference speed V0 (MF-Tyre's LONGVL), m/s. Default 16.7, range [1, 100].
    pub mf_v0_mps: f64,
    /// The nominal load Fz0 (MF-Tyre's FNOMIN), N. Default 4020, range [100, 1e5].
    pub mf_fz0_n: f64,
    /// The belt-rim torsional mode's natural frequency, Hz (MF-Swift-style: the belt carrying the
    /// sensor follows the rim through the sidewall's torsional stiffness). Default absent (a rigid
    /// wheel), range [10, 500].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torsion_hz: Option<f64>,
    /// The torsional mode's damping ratio. Default 0.05, range [0.005, 2]; SIMULATOR.md gives
    /// 0.02-0.1.
    pub torsion_damping: f64,
    /// The belt's (tread ring's) rotational inertia, kg m². Default 0.3, range [0.01, 5].
    pub belt_inertia_kgm2: f64,
    /// The longitudinal relaxation length through which the belt's slip reaches Fx, m (used with
    /// `torsion_hz`). Default 0 (none), range [0, 2]; SIMULATOR.md gives about 0.2.
    pub relaxation_length_m: f64,
}

/// Where the revolution-to-revolution scatter acts ([`SensorParams::scatter_mode`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ScatterMode {
    /// A gain on the whole kinematic signal.
    #[default]
    #[serde(rename = "whole")]
    Whole,
    /// A gain on the deformation only (the kinematic signal less the rigid circle's).
    #[serde(rename = "patch")]
    Patch,
}

/// The effective rolling radius law ([`TireParams::rolling_radius`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum RollingRadius {
    /// `Re = R0 - delta/3`, `delta = Fz / kz`.
    #[default]
    #[serde(rename = "delta/3")]
    DeltaThird,
    /// TNO MF-Tyre 6.1 (SIMULATOR.md, "Rolling radius").
    #[serde(rename = "mf-tyre")]
    MfTyre,
}

impl Default for TireParams {
    fn default() -> Self {
        TireParams {
            unloaded_radius_m: 0.334,
            liner_radius_m: 0.32,
            vertical_stiffness_n_per_m: 230_000.0,
            patch_q1: 0.67,
            patch_q2: 0.73,
            liner_deflection_ratio: 0.6,
            inner_transition_deg: 6.0,
            outer_transition_deg: 20.0,
            buckle_curvature_per_m: 0.35,
            buckle_force_gain: 0.3,
            asymmetry_gain: 0.12,
            sharpening_gain: 0.25,
            centre_shift_m_per_kn: 0.0015,
            lateral_ratio: 0.1,
            rolling_radius: RollingRadius::DeltaThird,
            mf_re_b: 8.4,
            mf_re_d: 0.26,
            mf_re_f: 0.074,
            mf_q_re0: 1.0,
            mf_q_v1: 7e-4,
            mf_q_v2: 0.047,
            mf_v0_mps: 16.7,
            mf_fz0_n: 4020.0,
            torsion_hz: None,
            torsion_damping: 0.05,
            belt_inertia_kgm2: 0.3,
            relaxation_length_m: 0.0,
        }
    }
}

/// Magic Formula parameters (see [`super::magic_formula`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceParams {
    /// Shape factor C. Default 1.58, range [1, 2).
    pub shape_c: f64,
    /// Peak friction coefficient at the nominal load (dry). Default 1.035, range (0, 3].
    pub peak_mu: f64,
    /// Relative change of the peak friction per unit `dfz`. Default -0.035, range [-0.5, 0.5].
    pub peak_mu_load_slope: f64,
    /// Slip stiffness over load, Kx/Fz, at the nominal load. Default 21.5, range [5, 60].
    pub stiffness_per_load: f64,
    /// Change of Kx/Fz per unit `dfz`. Default -1.5, range [-20, 20].
    pub stiffness_load_slope: f64,
    /// Nominal load Fz0, N. Default 4020, range [100, 1e5].
    pub nominal_load_n: f64,
    /// Slip of the force peak when driving. Default 0.12, range [0.02, 0.5].
    pub peak_slip_driving: f64,
    /// Slip magnitude of the force peak when braking. Default 0.13, range [0.02, 0.5].
    pub peak_slip_braking: f64,
}

impl Default for ForceParams {
    fn default() -> Self {
        ForceParams {
            shape_c: 1.58,
            peak_mu: 1.035,
            peak_mu_load_slope: -0.035,
            stiffness_per_load: 21.5,
            stiffness_load_slope: -1.5,
            nominal_load_n: 4020.0,
            peak_slip_driving: 0.12,
            peak_slip_braking: 0.13,
        }
    }
}

/// Accelerometer and encoder imperfections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorParams {
    /// White noise per axis, g rms. Default 1.5, range [0, 50].
    pub noise_g: f64,
    /// Tread-block impact burst amplitude at 60 km/h, g (scales with `(Vx/60)^2`). Default 8, range [0, 200].
    pub ringing_g: f64,
    /// Lowest burst frequency, Hz. Default 1000, range [500, 0.45 daq_hz] and <= `ringing_max_hz`.
    pub ringing_min_hz: f64,
    /// Highest burst frequency, Hz. Default 3000, range [500, 0.45 daq_hz].
    pub ringing_max_hz: f64,
    /// Burst decay time constant, s. Default 0.0005, range [1e-5, 0.01].
    pub ringing_decay_s: f64,
    /// Revolution-to-revolution amplitude scatter, relative rms. Default 0.01, range [0, 0.2].
    pub scatter: f64,
    /// Where the scatter acts: `"whole"` (a gain on the whole kinematic signal, the default) or
    /// `"patch"` (on the deformation only: `a = a_rigid + g_j (a_kin - a_rigid)`, with `a_rigid`
    /// the rigid liner circle's `Omega^2 r_l` and `r_l dOmega/dt`; SIMULATOR.md, "Scatter where
    /// it belongs"). A whole-signal gain reads as a random slip of about 0.5 % per revolution
    /// that no label has.
    pub scatter_mode: ScatterMode,
    /// Sensor rotation about its x, y, z axes, deg. Default [0.8, 1.2, 0.6], each in [-10, 10];
    /// exactly three values.
    #[serde(deserialize_with = "three_angles")]
    pub misalignment_deg: [f64; 3],
    /// Encoder counts per revolution. Default 3600, range [1, 1e7].
    pub encoder_counts: u32,
    /// Cross-axis sensitivity: each axis picks up each of the other two times this fraction,
    /// with signs drawn once per run (MEMS datasheets: 0.01-0.03). Default 0 (off), range [0, 0.05].
    pub cross_axis: f64,
    /// The sensor's full scale, g: each axis clamped at `+-range_g` (a +-200 g MEMS saturates
    /// at 100 km/h on DC, where az is about 240 g away from the patch). Default absent (no
    /// limit), range (0, 1e4].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_g: Option<f64>,
    /// The sensor's -3 dB bandwidth, Hz: a second-order Butterworth low-pass. Default absent (no
    /// limit), range [10, 0.45 daq_hz].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bandwidth_hz: Option<f64>,
    /// The conditioner's coupling: `dc` (a MEMS sensor on a DC amplifier keeps the centripetal
    /// level) or `ac` (an IEPE chain's capacitor removes it). Default `dc`.
    pub coupling: Coupling,
    /// The AC coupling's -3 dB corner, Hz (a first-order high-pass; used with `coupling = "ac"`
    /// only). Default 0.5, range [0.01, 10].
    pub highpass_hz: f64,
}

/// How the accelerometer's conditioner couples the signal (see [`super::chain`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coupling {
    /// DC-coupled: the signal as the sensor gives it, its mean included (a capacitive MEMS
    /// sensor on a DC amplifier).
    #[default]
    Dc,
    /// AC-coupled: a first-order high-pass at `highpass_hz` (an IEPE chain's coupling
    /// capacitor and the sensor's discharge time constant).
    Ac,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams {
            noise_g: 1.5,
            ringing_g: 8.0,
            ringing_min_hz: 1000.0,
            ringing_max_hz: 3000.0,
            ringing_decay_s: 0.0005,
            scatter: 0.01,
            scatter_mode: ScatterMode::Whole,
            misalignment_deg: [0.8, 1.2, 0.6],
            encoder_counts: 3600,
            cross_axis: 0.0,
            range_g: None,
            bandwidth_hz: None,
            coupling: Coupling::Dc,
            highpass_hz: 0.5,
        }
    }
}

/// The rig's slip controller and its measurement noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RigParams {
    /// First-order slip-controller time constant, s. Default 0.15, range (0, 10].
    pub controller_tau_s: f64,
    /// Slip channel noise, ratio rms. Default 0.0005, range [0, 0.05].
    pub slip_noise: f64,
    /// Fx channel noise, N rms. Default 15, range [0, 1000].
    pub fx_noise_n: f64,
    /// Fz channel noise, N rms. Default 10, range [0, 1000].
    pub fz_noise_n: f64,
    /// Belt-speed channel noise, km/h rms. Default 0.05, range [0, 10].
    pub vx_noise_kmh: f64,
    /// The slip label's reference radius error `e` (`Re_ref = Re (1 + e)`), relative: its
    /// standard deviation, drawn once per run (sim::flattrac). Default 0 (off), range [0, 0.05].
    pub reference_radius_error_sd: f64,
    /// The belt-speed setpoint's relative error, standard deviation of its per-run draw. Default
    /// 0 (off), range [0, 0.05].
    pub belt_speed_error_sd: f64,
    /// The belt speed's relative ripple amplitude, unseen by the rig's label. Default 0 (off),
    /// range [0, 0.05].
    pub belt_ripple: f64,
    /// The ripple's frequency, Hz. Default 2, range (0, 100].
    pub belt_ripple_hz: f64,
    /// The rig clock's offset from the DAQ's, standard deviation of its per-run draw, s.
    /// Default 0 (off, synchronised clocks), range [0, 1].
    pub clock_offset_sd_s: f64,
    /// The rig's own low-pass on its channels (2nd-order Butterworth), Hz; absent: none. Range
    /// [0.1, 0.45 rig_hz].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter_hz: Option<f64>,
    /// Whether the rig reports each run's belt friction level (the surface a test plan names:
    /// dry, or wet at about 0.6) in the run's metadata: the manifest's `mu`, and from it the
    /// samples' `mu` column, which the spread and the domain flag read. Default false (off: no
    /// friction reported).
    pub reports_friction: bool,
}

impl Default for RigParams {
    fn default() -> Self {
        RigParams {
            controller_tau_s: 0.15,
            slip_noise: 0.0005,
            fx_noise_n: 15.0,
            fz_noise_n: 10.0,
            vx_noise_kmh: 0.05,
            reference_radius_error_sd: 0.0,
            belt_speed_error_sd: 0.0,
            belt_ripple: 0.0,
            belt_ripple_hz: 2.0,
            clock_offset_sd_s: 0.0,
            filter_hz: None,
            reports_friction: false,
        }
    }
}

/// Faults for robustness tests (off by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultParams {
    /// Number of gaps per run (DAQ samples removed; the time channel jumps). Default 0, range [0, 1000].
    pub dropouts: u32,
    /// Length of each gap, s. Default 0.02, range (0, 10].
    pub dropout_s: f64,
    /// Saturation level of every axis, g (absent: no clipping). Range (0, 1e4].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clip_g: Option<f64>,
}

impl Default for FaultParams {
    fn default() -> Self {
        FaultParams { dropouts: 0, dropout_s: 0.02, clip_g: None }
    }
}

/// One data set: a slip programme run at every speed x load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetPlan {
    /// Data set number written to the manifest: 1..=255 except 4 (the paper's union).
    pub id: u8,
    /// Belt speeds, km/h, each in (0, 400]: one run per speed and load, each at a constant speed.
    /// Exclusive with `speed_programme` (absent or empty when that is given).
    #[serde(default)]
    pub speeds_kmh: Vec<f64>,
    /// Vertical loads, N, each in (0, 20000].
    pub loads_n: Vec<f64>,
    /// Friction level (dry 1.0, wet about 0.6). Default 1.0, range (0, 3].
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// Complete revolutions over all runs of the data set, split as evenly as possible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub revolutions: Option<usize>,
    /// Complete revolutions per run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub revolutions_per_run: Option<usize>,
    /// Duration of each run, s, in (0, 3600].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// The slip programme.
    pub programme: Programme,
    /// A belt-speed programme (absent: each run at one constant speed of `speeds_kmh`). With it,
    /// the data set has one run per load, whose belt speed follows the programme.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_programme: Option<SpeedProgramme>,
}

/// Default belt acceleration between the levels of a [`SpeedProgramme::Steps`], m/s².
pub const DEFAULT_BELT_ACCEL_MPS2: f64 = 2.0;

/// A rig belt-speed programme: the belt speed `Vx(t)` over the run, piecewise linear in time
/// (see [`super::rig::SpeedProfile`]). Speeds are in km/h, each in (0, 400].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SpeedProgramme {
    /// `from_kmh` until `start_s`, then linear to `to_kmh` over `ramp_s`, then `to_kmh`.
    Ramp {
        /// Speed at the start, km/h.
        from_kmh: f64,
        /// Speed at the end of the ramp, km/h.
        to_kmh: f64,
        /// When the ramp starts, s. Default 0, range [0, 3600].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        start_s: Option<f64>,
        /// How long the ramp lasts, s, in (0, 3600]. Absent: until the run's nominal end.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ramp_s: Option<f64>,
    },
    /// Each level held in turn; the belt moves from one level to the next at `accel_mps2`,
    /// starting at the level's start time (so the transition is part of the new level's hold).
    Steps {
        /// The levels, km/h, in order (at least one).
        levels_kmh: Vec<f64>,
        /// How long each level lasts, s, in (0, 3600] (absent: an equal share of the run).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        hold_s: Option<f64>,
        /// Belt acceleration between levels, m/s². Default 2, range (0, 50]; each transition
        /// must fit in its hold.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        accel_mps2: Option<f64>,
    },
}

/// A rig slip programme: the commanded slip ratio over time, which the rig's first-order
/// controller follows (see [`super::rig`]). Slip values are ratios in [-0.5, 0.5].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Programme {
    /// A constant slip.
    Constant {
        /// The slip ratio.
        slip: f64,
    },
    /// Slip held at each level in turn.
    Steps {
        /// The levels, in order (at least one).
        levels: Vec<f64>,
        /// How long each level is held, s (absent: an equal share of the run).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        hold_s: Option<f64>,
    },
    /// A triangular wave `0 -> +amplitude -> 0 -> -amplitude -> 0` per period.
    Triangle {
        /// Amplitude, a ratio in (0, 0.5].
        amplitude: f64,
        /// Periods per run (absent and no `period_s`: 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        periods: Option<f64>,
        /// Period, s (exclusive with `periods`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        period_s: Option<f64>,
    },
}

/// How long a run lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// Exactly this many complete revolutions (truth rows).
    Revolutions(usize),
    /// About this many seconds (cut back to at least 90 deg from any patch centre).
    Duration(f64),
}

/// One run of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Run name, e.g. `ds1_60kmh_4020n`.
    pub name: String,
    /// Data set number.
    pub dataset: u8,
    /// Nominal belt speed, km/h: the constant speed, or with a `speed_programme` its time mean
    /// over the run's nominal length ([`super::rig::SpeedProfile::mean_kmh`]).
    pub vx_kmh: f64,
    /// Nominal vertical load, N.
    pub fz_n: f64,
    /// Friction level.
    pub mu: f64,
    /// The friction level the rig reports in the run's metadata: `mu` when the plan's
    /// `[rig] reports_friction` is on, else `None`.
    pub mu_reported: Option<f64>,
    /// The slip programme.
    pub programme: Programme,
    /// The belt-speed programme (`None`: constant at `vx_kmh`).
    pub speed_programme: Option<SpeedProgramme>,
    /// The run's length.
    pub length: RunLength,
}

fn bad(key: impl Into<String>, value: impl ToString, expected: impl Into<String>) -> SimError {
    SimError::BadValue { key: key.into(), value: value.to_string(), expected: expected.into() }
}

/// `v` in `[lo, hi]` (`open_lo`: `(lo, hi]`).
fn range(key: &str, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<(), SimError> {
    let ok = v.is_finite() && if open_lo { v > lo } else { v >= lo } && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if open_lo { "(" } else { "[" };
        Err(bad(key, Num(v), format!("a number in {l}{}, {}]", Num(lo), Num(hi))))
    }
}

fn slip(key: &str, v: f64) -> Result<(), SimError> {
    range(key, v, -0.5, 0.5, false)
}

/// A belt-speed programme's values against their documented ranges and, given the run's nominal
/// length `run_s`, whether it fits the run: a ramp without `ramp_s` must start before the run's
/// end, and each step's transition must fit in its hold. The error is `(field, value, expected)`.
pub(super) fn check_speed(p: &SpeedProgramme, run_s: Option<f64>) -> Result<(), (String, String, String)> {
    let within = |field: &str, v: f64, lo: f64, hi: f64, open_lo: bool| {
        range(field, v, lo, hi, open_lo).map_err(|e| match e {
            SimError::BadValue { key, value, expected } => (key, value, expected),
            e => (field.to_string(), v.to_string(), e.to_string()),
        })
    };
    match p {
        SpeedProgramme::Ramp { from_kmh, to_kmh, start_s, ramp_s } => {
            within("from_kmh", *from_kmh, 0.0, 400.0, true)?;
            within("to_kmh", *to_kmh, 0.0, 400.0, true)?;
            if let Some(s) = start_s {
                within("start_s", *s, 0.0, 3600.0, false)?;
            }
            match (ramp_s, run_s) {
                (Some(d), _) => within("ramp_s", *d, 0.0, 3600.0, true)?,
                (None, Some(run_s)) if start_s.unwrap_or(0.0) >= run_s => {
                    return Err((
                        "start_s".into(),
                        start_s.unwrap_or(0.0).to_string(),
                        format!("a start before the run's nominal end ({run_s:.3} s), or a ramp_s"),
                    ))
                }
                _ => {}
            }
        }
        SpeedProgramme::Steps { levels_kmh, hold_s, accel_mps2 } => {
            if levels_kmh.is_empty() {
                return Err(("levels_kmh".into(), "[]".into(), "at least one level".into()));
            }
            for l in levels_kmh {
                within("levels_kmh", *l, 0.0, 400.0, true)?;
            }
            if let Some(h) = hold_s {
                within("hold_s", *h, 0.0, 3600.0, true)?;
            }
            if let Some(a) = accel_mps2 {
                within("accel_mps2", *a, 0.0, 50.0, true)?;
            }
            let Some(run_s) = run_s else { return Ok(()) };
            let hold = hold_s.unwrap_or(run_s / levels_kmh.len() as f64);
            let accel = accel_mps2.unwrap_or(DEFAULT_BELT_ACCEL_MPS2);
            for w in levels_kmh.windows(2) {
                if let [a, b] = *w {
                    if (b - a).abs() / 3.6 / accel > hold {
                        return Err((
                            "accel_mps2".into(),
                            accel.to_string(),
                            format!("an acceleration that takes {a} to {b} km/h within the hold of {hold:.3} s"),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

fn fmt_name_num(v: f64) -> String {
    format!("{v}").replace('.', "p").replace('-', "m")
}

/// The speed part of a programmed run's name: `ramp30to60kmh`, or `steps40to70kmh` (lowest to
/// highest level).
fn speed_tag(p: &SpeedProgramme) -> String {
    match p {
        SpeedProgramme::Ramp { from_kmh, to_kmh, .. } => {
            format!("ramp{}to{}kmh", fmt_name_num(*from_kmh), fmt_name_num(*to_kmh))
        }
        SpeedProgramme::Steps { levels_kmh, .. } => {
            let lo = levels_kmh.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = levels_kmh.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("steps{}to{}kmh", fmt_name_num(lo), fmt_name_num(hi))
        }
    }
}

/// The values that the calibration (bench/calibrate.py, issue 20) chose for [`Plan::paper`].
struct Calibrated {
    highpass_hz: f64,
    noise_g: f64,
    scatter: f64,
    torsion_damping: f64,
    belt_inertia_kgm2: f64,
    clock_offset_sd_s: f64,
    filter_hz: Option<f64>,
    reference_radius_error_sd: f64,
    belt_speed_error_sd: f64,
}

const CALIBRATED: Calibrated = Calibrated {
    highpass_hz: 0.3,
    noise_g: 0.5,
    scatter: 0.0,
    torsion_damping: 0.03,
    belt_inertia_kgm2: 0.15,
    clock_offset_sd_s: 0.05,
    filter_hz: None,
    reference_radius_error_sd: 0.002,
    belt_speed_error_sd: 0.001,
};

impl Plan {
    /// The paper's campaign (Table I) on an ideal rig and a DC chain: Data Sets 1-3, speeds 30
    /// and 60 km/h, loads 2680, 4020 and 5360 N, 1082 / 666 / 470 complete revolutions, every
    /// model parameter at its default. Equal to `Plan::from_toml(PAPER_IDEAL_PLAN_TOML)`.
    pub fn paper_ideal() -> Plan {
        let ds = |id: u8, revolutions: usize, programme: Programme| DatasetPlan {
            id,
            speeds_kmh: vec![30.0, 60.0],
            loads_n: vec![2680.0, 4020.0, 5360.0],
            mu: 1.0,
            revolutions: Some(revolutions),
            revolutions_per_run: None,
            duration_s: None,
            programme,
            speed_programme: None,
        };
        Plan {
            daq_hz: default_daq_hz(),
            rig_hz: default_rig_hz(),
            tire: TireParams::default(),
            force: ForceParams::default(),
            sensor: SensorParams::default(),
            rig: RigParams::default(),
            faults: FaultParams::default(),
            dataset: vec![
                ds(
                    1,
                    1082,
                    Programme::Steps { levels: vec![-0.04, -0.03, -0.02, -0.01, 0.01, 0.02, 0.03, 0.04], hold_s: None },
                ),
                ds(2, 666, Programme::Triangle { amplitude: 0.03, periods: Some(2.0), period_s: None }),
                ds(3, 470, Programme::Triangle { amplitude: 0.30, periods: Some(1.0), period_s: None }),
            ],
        }
    }

    /// The ideal paper campaign on an IEPE chain ([`PAPER_IEPE_PLAN_TOML`]): [`Plan::paper_ideal`] with
    /// `sensor.coupling = "ac"` at `highpass_hz = 0.5`, so that with the same seed each run is
    /// the AC twin of the paper run of the same name. Equal to
    /// `Plan::from_toml(PAPER_IEPE_PLAN_TOML)`.
    pub fn paper_iepe() -> Plan {
        let mut plan = Plan::paper_ideal();
        plan.sensor.coupling = Coupling::Ac;
        plan.sensor.highpass_hz = 0.5;
        plan
    }

    /// The paper's campaign as calibrated on Table II's structure (issue 20; [`PAPER_PLAN_TOML`],
    /// whose comments give each value's source): [`Plan::paper_ideal`]'s runs on an IEPE chain,
    /// with the rig as a Flat-Trac reports it (also each run's belt friction), MF-Tyre's rolling
    /// radius, the scatter on the patch and the belt-rim torsional mode. Equal to
    /// `Plan::from_toml(PAPER_PLAN_TOML)`.
    pub fn paper() -> Plan {
        let mut plan = Plan::paper_ideal();
        let (t, s, r) = (&mut plan.tire, &mut plan.sensor, &mut plan.rig);
        t.rolling_radius = RollingRadius::MfTyre;
        t.torsion_hz = Some(70.0);
        t.torsion_damping = CALIBRATED.torsion_damping;
        t.belt_inertia_kgm2 = CALIBRATED.belt_inertia_kgm2;
        s.coupling = Coupling::Ac;
        s.highpass_hz = CALIBRATED.highpass_hz;
        s.noise_g = CALIBRATED.noise_g;
        s.scatter_mode = ScatterMode::Patch;
        s.scatter = CALIBRATED.scatter;
        r.clock_offset_sd_s = CALIBRATED.clock_offset_sd_s;
        r.filter_hz = CALIBRATED.filter_hz;
        r.reference_radius_error_sd = CALIBRATED.reference_radius_error_sd;
        r.belt_speed_error_sd = CALIBRATED.belt_speed_error_sd;
        r.reports_friction = true;
        plan
    }

    /// [`Plan::paper`] on a DC chain (a MEMS sensor on a DC amplifier): the calibrated rig and
    /// tire, the same seeds, `sensor.coupling = "dc"`.
    pub fn paper_mems() -> Plan {
        let mut plan = Plan::paper();
        plan.sensor.coupling = Coupling::Dc;
        plan
    }

    /// The documented TOML file of a built-in plan (`None` for any other name).
    pub fn builtin_toml(name: &str) -> Option<&'static str> {
        match name {
            "paper" => Some(PAPER_PLAN_TOML),
            "paper-mems" => Some(PAPER_MEMS_PLAN_TOML),
            "paper-ideal" => Some(PAPER_IDEAL_PLAN_TOML),
            "paper-iepe" => Some(PAPER_IEPE_PLAN_TOML),
            _ => None,
        }
    }

    /// A built-in plan by its name in [`BUILTIN_PLANS`] (`None` for any other name).
    pub fn builtin(name: &str) -> Option<Plan> {
        match name {
            "paper" => Some(Plan::paper()),
            "paper-mems" => Some(Plan::paper_mems()),
            "paper-ideal" => Some(Plan::paper_ideal()),
            "paper-iepe" => Some(Plan::paper_iepe()),
            _ => None,
        }
    }

    /// Parse and validate a plan. Unknown keys, wrong types and out-of-range values are errors
    /// that name the key and the value.
    pub fn from_toml(text: &str) -> Result<Plan, SimError> {
        let plan: Plan =
            toml::from_str(text).map_err(|e| SimError::Parse { message: crate::util::toml_message(text, &e) })?;
        plan.validate()?;
        Ok(plan)
    }

    /// Check every value against its documented range, and the plan's consistency (rates,
    /// unique run names, one length per data set, a valid Magic Formula at every load).
    pub fn validate(&self) -> Result<(), SimError> {
        range("daq_hz", self.daq_hz, 1000.0, 1e6, false)?;
        range("rig_hz", self.rig_hz, 0.0, self.daq_hz, true)?;
        let ratio = self.daq_hz / self.rig_hz;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio || (ratio.round() * self.rig_hz) != self.daq_hz {
            return Err(bad("rig_hz", self.rig_hz, format!("a rate that divides daq_hz = {}", self.daq_hz)));
        }
        let t = &self.tire;
        range("tire.unloaded_radius_m", t.unloaded_radius_m, 0.2, 0.6, false)?;
        range("tire.liner_radius_m", t.liner_radius_m, 0.15, 0.6, false)?;
        if t.liner_radius_m >= t.unloaded_radius_m {
            return Err(bad(
                "tire.liner_radius_m",
                t.liner_radius_m,
                format!("less than tire.unloaded_radius_m = {}", t.unloaded_radius_m),
            ));
        }
        range("tire.vertical_stiffness_n_per_m", t.vertical_stiffness_n_per_m, 5e4, 2e6, false)?;
        range("tire.mf_re_b", t.mf_re_b, 0.0, 50.0, false)?;
        range("tire.mf_re_d", t.mf_re_d, 0.0, 2.0, false)?;
        range("tire.mf_re_f", t.mf_re_f, 0.0, 1.0, false)?;
        range("tire.mf_q_re0", t.mf_q_re0, 0.9, 1.1, false)?;
        range("tire.mf_q_v1", t.mf_q_v1, 0.0, 0.01, false)?;
        range("tire.mf_q_v2", t.mf_q_v2, 0.0, 0.5, false)?;
        range("tire.mf_v0_mps", t.mf_v0_mps, 1.0, 100.0, false)?;
        range("tire.mf_fz0_n", t.mf_fz0_n, 100.0, 1e5, false)?;
        if let Some(f) = t.torsion_hz {
            range("tire.torsion_hz", f, 10.0, 500.0, false)?;
        }
        range("tire.torsion_damping", t.torsion_damping, 0.005, 2.0, false)?;
        range("tire.belt_inertia_kgm2", t.belt_inertia_kgm2, 0.01, 5.0, false)?;
        range("tire.relaxation_length_m", t.relaxation_length_m, 0.0, 2.0, false)?;
        range("tire.patch_q1", t.patch_q1, 0.1, 2.0, false)?;
        range("tire.patch_q2", t.patch_q2, 0.0, 3.0, false)?;
        range("tire.liner_deflection_ratio", t.liner_deflection_ratio, 0.1, 1.5, false)?;
        range("tire.inner_transition_deg", t.inner_transition_deg, 0.5, 20.0, false)?;
        range("tire.outer_transition_deg", t.outer_transition_deg, 2.0, 60.0, false)?;
        range("tire.buckle_curvature_per_m", t.buckle_curvature_per_m, 0.0, 5.0, false)?;
        range("tire.buckle_force_gain", t.buckle_force_gain, 0.0, 1.0, false)?;
        range("tire.asymmetry_gain", t.asymmetry_gain, 0.0, 0.5, false)?;
        range("tire.sharpening_gain", t.sharpening_gain, 0.0, 1.0, false)?;
        range("tire.centre_shift_m_per_kn", t.centre_shift_m_per_kn, 0.0, 0.01, false)?;
        range("tire.lateral_ratio", t.lateral_ratio, 0.0, 1.0, false)?;
        let f = &self.force;
        range("force.shape_c", f.shape_c, 1.0, 2.0, false)?;
        if f.shape_c >= 2.0 {
            return Err(bad("force.shape_c", f.shape_c, "a number in [1, 2)"));
        }
        range("force.peak_mu", f.peak_mu, 0.0, 3.0, true)?;
        range("force.peak_mu_load_slope", f.peak_mu_load_slope, -0.5, 0.5, false)?;
        range("force.stiffness_per_load", f.stiffness_per_load, 5.0, 60.0, false)?;
        range("force.stiffness_load_slope", f.stiffness_load_slope, -20.0, 20.0, false)?;
        range("force.nominal_load_n", f.nominal_load_n, 100.0, 1e5, false)?;
        range("force.peak_slip_driving", f.peak_slip_driving, 0.02, 0.5, false)?;
        range("force.peak_slip_braking", f.peak_slip_braking, 0.02, 0.5, false)?;
        let s = &self.sensor;
        range("sensor.noise_g", s.noise_g, 0.0, 50.0, false)?;
        range("sensor.ringing_g", s.ringing_g, 0.0, 200.0, false)?;
        // the burst band matters (and must lie below 0.45 daq_hz) only when there are bursts
        let nyq = if s.ringing_g > 0.0 { 0.45 * self.daq_hz } else { f64::MAX };
        range("sensor.ringing_min_hz", s.ringing_min_hz, 500.0, nyq, false)?;
        range("sensor.ringing_max_hz", s.ringing_max_hz, 500.0, nyq, false)?;
        if s.ringing_min_hz > s.ringing_max_hz {
            return Err(bad(
                "sensor.ringing_min_hz",
                s.ringing_min_hz,
                format!("at most sensor.ringing_max_hz = {}", s.ringing_max_hz),
            ));
        }
        range("sensor.ringing_decay_s", s.ringing_decay_s, 1e-5, 0.01, false)?;
        range("sensor.scatter", s.scatter, 0.0, 0.2, false)?;
        for (i, m) in s.misalignment_deg.iter().enumerate() {
            range(&format!("sensor.misalignment_deg[{i}]"), *m, -10.0, 10.0, false)?;
        }
        if !(1..=10_000_000).contains(&s.encoder_counts) {
            return Err(bad("sensor.encoder_counts", s.encoder_counts, "an integer in [1, 10000000]"));
        }
        range("sensor.cross_axis", s.cross_axis, 0.0, 0.05, false)?;
        if let Some(r) = s.range_g {
            range("sensor.range_g", r, 0.0, 1e4, true)?;
        }
        // below the Nyquist rate with room to spare, where the bilinear transform holds
        if let Some(b) = s.bandwidth_hz {
            range("sensor.bandwidth_hz", b, 10.0, 0.45 * self.daq_hz, false)?;
        }
        // checked with either coupling, so that a plan switched to "ac" later is still valid
        range("sensor.highpass_hz", s.highpass_hz, 0.01, 10.0, false)?;
        let r = &self.rig;
        range("rig.controller_tau_s", r.controller_tau_s, 0.0, 10.0, true)?;
        range("rig.slip_noise", r.slip_noise, 0.0, 0.05, false)?;
        range("rig.fx_noise_n", r.fx_noise_n, 0.0, 1000.0, false)?;
        range("rig.fz_noise_n", r.fz_noise_n, 0.0, 1000.0, false)?;
        range("rig.vx_noise_kmh", r.vx_noise_kmh, 0.0, 10.0, false)?;
        range("rig.reference_radius_error_sd", r.reference_radius_error_sd, 0.0, 0.05, false)?;
        range("rig.belt_speed_error_sd", r.belt_speed_error_sd, 0.0, 0.05, false)?;
        range("rig.belt_ripple", r.belt_ripple, 0.0, 0.05, false)?;
        range("rig.belt_ripple_hz", r.belt_ripple_hz, 0.0, 100.0, true)?;
        range("rig.clock_offset_sd_s", r.clock_offset_sd_s, 0.0, 1.0, false)?;
        if let Some(f) = r.filter_hz {
            range("rig.filter_hz", f, 0.1, 0.45 * self.rig_hz, false)?;
        }
        let fa = &self.faults;
        if fa.dropouts > 1000 {
            return Err(bad("faults.dropouts", fa.dropouts, "an integer in [0, 1000]"));
        }
        range("faults.dropout_s", fa.dropout_s, 0.0, 10.0, true)?;
        if let Some(c) = fa.clip_g {
            range("faults.clip_g", c, 0.0, 1e4, true)?;
        }
        if self.dataset.is_empty() {
            return Err(bad("dataset", "[]", "at least one [[dataset]]"));
        }
        self.check_run_count()?;
        for (i, d) in self.dataset.iter().enumerate() {
            self.validate_dataset(i, d)?;
        }
        let runs = self.runs();
        for a in &runs {
            if let Some(p) = &a.speed_programme {
                let i = self.dataset.iter().position(|d| d.id == a.dataset).unwrap_or(0);
                let re = PatchGeometry::new(&self.tire, a.fz_n, a.vx_kmh).effective_radius_m;
                let run_s = rig::nominal_run_s(Some(p), a.vx_kmh, a.length, re);
                check_speed(p, Some(run_s)).map_err(|(key, value, expected)| {
                    bad(format!("dataset[{i}].speed_programme.{key}"), value, expected)
                })?;
            }
        }
        // one hash-set pass, not a pairwise scan (issue 10, Deliver 7)
        if let Some((_, name)) = crate::util::first_duplicate(runs.iter().map(|r| r.name.as_str())) {
            return Err(bad("dataset", name, "unique run names (a data set id, speed and load used twice)"));
        }
        Ok(())
    }

    /// At most [`MAX_RUNS`] runs in all, counted before any run is built.
    fn check_run_count(&self) -> Result<(), SimError> {
        let per_dataset = |d: &DatasetPlan| {
            let speeds = if d.speed_programme.is_some() { 1 } else { d.speeds_kmh.len() };
            speeds.saturating_mul(d.loads_n.len())
        };
        let n = self.dataset.iter().map(per_dataset).fold(0usize, usize::saturating_add);
        if n > MAX_RUNS {
            return Err(bad("dataset", format!("{n} runs"), format!("at most {MAX_RUNS} runs in all")));
        }
        Ok(())
    }

    fn validate_dataset(&self, i: usize, d: &DatasetPlan) -> Result<(), SimError> {
        let k = |name: &str| format!("dataset[{i}].{name}");
        if d.id == 0 || d.id == 4 {
            return Err(bad(k("id"), d.id, "1..=255 except 4 (Data Set 4 is the union of 1-3)"));
        }
        if d.loads_n.is_empty() {
            return Err(bad(k("loads_n"), "[]", "at least one load"));
        }
        match (&d.speed_programme, d.speeds_kmh.is_empty()) {
            (None, true) => return Err(bad(k("speeds_kmh"), "[]", "at least one speed, or a speed_programme")),
            (Some(_), false) => {
                return Err(bad(
                    k("speeds_kmh"),
                    format!("{:?}", d.speeds_kmh),
                    "no speeds_kmh beside a speed_programme (its runs follow the programme)",
                ))
            }
            _ => {}
        }
        for v in &d.speeds_kmh {
            range(&k("speeds_kmh"), *v, 0.0, 400.0, true)?;
        }
        if let Some(p) = &d.speed_programme {
            check_speed(p, None)
                .map_err(|(key, value, expected)| bad(k(&format!("speed_programme.{key}")), value, expected))?;
        }
        range(&k("mu"), d.mu, 0.0, 3.0, true)?;
        for fz in &d.loads_n {
            range(&k("loads_n"), *fz, 0.0, 20_000.0, true)?;
            let delta = fz / self.tire.vertical_stiffness_n_per_m;
            if delta > 0.25 * self.tire.unloaded_radius_m {
                return Err(bad(
                    k("loads_n"),
                    fz,
                    format!("a load whose deflection Fz/kz = {delta} m is below a quarter of the tire radius"),
                ));
            }
            MagicFormula::new(&self.force, *fz, d.mu)?;
        }
        let n_runs = d.speeds_kmh.len() * d.loads_n.len();
        let given = [d.revolutions.is_some(), d.revolutions_per_run.is_some(), d.duration_s.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(bad(
                k("revolutions"),
                format!("{:?} / {:?} / {:?}", d.revolutions, d.revolutions_per_run, d.duration_s),
                "exactly one of revolutions, revolutions_per_run, duration_s",
            ));
        }
        if let Some(n) = d.revolutions {
            if n < n_runs || n > 10_000_000 {
                return Err(bad(k("revolutions"), n, format!("an integer in [{n_runs} (one per run), 1e7]")));
            }
        }
        if let Some(n) = d.revolutions_per_run {
            if !(1..=1_000_000).contains(&n) {
                return Err(bad(k("revolutions_per_run"), n, "an integer in [1, 1e6]"));
            }
        }
        if let Some(s) = d.duration_s {
            range(&k("duration_s"), s, 0.0, 3600.0, true)?;
        }
        match &d.programme {
            Programme::Constant { slip: s } => slip(&k("programme.slip"), *s)?,
            Programme::Steps { levels, hold_s } => {
                if levels.is_empty() {
                    return Err(bad(k("programme.levels"), "[]", "at least one level"));
                }
                for l in levels {
                    slip(&k("programme.levels"), *l)?;
                }
                if let Some(h) = hold_s {
                    range(&k("programme.hold_s"), *h, 0.0, 3600.0, true)?;
                }
            }
            Programme::Triangle { amplitude, periods, period_s } => {
                range(&k("programme.amplitude"), *amplitude, 0.0, 0.5, true)?;
                if periods.is_some() && period_s.is_some() {
                    return Err(bad(k("programme.periods"), format!("{periods:?}"), "not both periods and period_s"));
                }
                if let Some(p) = periods {
                    range(&k("programme.periods"), *p, 0.0, 1e5, true)?;
                }
                if let Some(p) = period_s {
                    range(&k("programme.period_s"), *p, 0.0, 3600.0, true)?;
                }
            }
        }
        Ok(())
    }

    /// The runs, in order: data sets in plan order; within one, speeds (outer) by loads (inner).
    /// A data set's `revolutions` total is split as evenly as possible, the first
    /// `total % runs` runs taking one more.
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut out = Vec::new();
        for d in &self.dataset {
            // a speed programme gives one run per load; its nominal speed is the programme's mean
            let programmed = [f64::NAN];
            let speeds: &[f64] = if d.speed_programme.is_some() { &programmed } else { &d.speeds_kmh };
            let n_runs = speeds.len() * d.loads_n.len();
            let mut j = 0;
            for &vx in speeds {
                for &fz in &d.loads_n {
                    let length = match (d.revolutions, d.revolutions_per_run, d.duration_s) {
                        (Some(total), _, _) => {
                            let base = total / n_runs.max(1);
                            let extra = usize::from(j < total % n_runs.max(1));
                            RunLength::Revolutions(base + extra)
                        }
                        (None, Some(n), _) => RunLength::Revolutions(n),
                        (None, None, Some(s)) => RunLength::Duration(s),
                        (None, None, None) => RunLength::Revolutions(0),
                    };
                    let (tag, vx) = match &d.speed_programme {
                        None => (format!("{}kmh", fmt_name_num(vx)), vx),
                        Some(p) => {
                            let re = PatchGeometry::new(&self.tire, fz, vx).effective_radius_m;
                            let run_s = rig::nominal_run_s(Some(p), vx, length, re);
                            (speed_tag(p), rig::SpeedProfile::new(p, run_s).mean_kmh(run_s))
                        }
                    };
                    out.push(RunSpec {
                        name: format!("ds{}_{}_{}n", d.id, tag, fmt_name_num(fz)),
                        dataset: d.id,
                        vx_kmh: vx,
                        fz_n: fz,
                        mu: d.mu,
                        mu_reported: self.rig.reports_friction.then_some(d.mu),
                        programme: d.programme.clone(),
                        speed_programme: d.speed_programme.clone(),
                        length,
                    });
                    j += 1;
                }
            }
        }
        out
    }
}

/// Exactly three numbers: serde's fixed-size arrays let the TOML reader drop extra values
/// silently (a `misalignment_deg` of four values was accepted).
fn three_angles<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice())
        .map_err(|_| serde::de::Error::invalid_length(v.len(), &"3 angles, about x, y and z"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One data set of `speeds` x `loads` runs of one revolution each.
    fn grid_plan(speeds: usize, loads: usize) -> String {
        let list =
            |n: usize, f: &dyn Fn(usize) -> f64| (0..n).map(|i| format!("{:?}", f(i))).collect::<Vec<_>>().join(", ");
        format!(
            "[[dataset]]\nid = 1\nspeeds_kmh = [{}]\nloads_n = [{}]\nrevolutions_per_run = 1\nprogramme = {{ kind = \"constant\", slip = 0.01 }}\n",
            list(speeds, &|i| 1.0 + i as f64),
            list(loads, &|i| 1000.0 + 40.0 * i as f64)
        )
    }

    #[test]
    fn a_plan_above_the_run_cap_is_refused_before_its_runs_are_built() {
        // issue 10, cause 10: 200 x 200 runs in 3 KB took 3.9 s to validate
        let e = Plan::from_toml(&grid_plan(200, 200)).unwrap_err().to_string();
        assert_eq!(e, "plan: dataset = 40000 runs: expected at most 10000 runs in all");
    }

    #[test]
    fn run_names_are_checked_for_duplicates_in_linear_comparisons() {
        let plan = Plan::from_toml(&grid_plan(100, 100)).unwrap();
        assert_eq!(plan.runs().len(), MAX_RUNS);
        crate::util::comparisons();
        plan.validate().unwrap();
        // fewer comparisons than runs; the pairwise scan made 10 000 x 9 999 / 2 = 5e7
        let n = crate::util::comparisons();
        assert!(n < MAX_RUNS, "{n} comparisons");
        let twice = "[[dataset]]\nid = 1\nspeeds_kmh = [60.0, 60.0]\nloads_n = [4020.0]\nrevolutions = 2\n\
                     programme = { kind = \"constant\", slip = 0.01 }\n";
        let e = Plan::from_toml(twice).unwrap_err().to_string();
        assert!(e.contains("ds1_60kmh_4020n: expected unique run names"), "{e}");
    }

    #[test]
    fn misalignment_needs_exactly_three_angles() {
        let paper = PAPER_IDEAL_PLAN_TOML;
        assert!(paper.contains("misalignment_deg = [0.8, 1.2, 0.6]"));
        for bad in ["[0.8, 1.2, 0.6, 0.1]", "[0.8, 1.2]", "[]"] {
            let text = paper.replace("misalignment_deg = [0.8, 1.2, 0.6]", &format!("misalignment_deg = {bad}"));
            let e = Plan::from_toml(&text).expect_err(bad).to_string();
            assert!(e.contains("misalignment_deg") && e.contains("3 angles"), "{bad}: {e}");
            assert!(!e.contains('\n'), "one line: {e}");
        }
        assert_eq!(Plan::from_toml(paper).unwrap().sensor.misalignment_deg, [0.8, 1.2, 0.6]);
    }

    #[test]
    fn paper_iepe_plan_equals_its_toml_and_differs_from_paper_only_in_the_coupling() {
        let parsed = Plan::from_toml(PAPER_IEPE_PLAN_TOML).unwrap();
        assert_eq!(parsed, Plan::paper_iepe());
        assert_eq!(parsed.sensor.coupling, Coupling::Ac);
        let mut dc = parsed.clone();
        dc.sensor.coupling = Coupling::Dc;
        assert_eq!(dc, Plan::paper_ideal());
        for name in BUILTIN_PLANS {
            assert!(Plan::builtin(name).is_some(), "{name}");
        }
        assert_eq!(Plan::builtin("paper"), Some(Plan::paper()));
        assert_eq!(Plan::builtin("paper_iepe"), None);
        for name in BUILTIN_PLANS {
            let text = Plan::builtin_toml(name).unwrap();
            assert_eq!(Plan::from_toml(text).unwrap(), Plan::builtin(name).unwrap(), "{name}");
        }
    }

    #[test]
    fn paper_plans_equal_their_documented_toml() {
        assert_eq!(Plan::from_toml(PAPER_IDEAL_PLAN_TOML).unwrap(), Plan::paper_ideal());
        assert_eq!(Plan::from_toml(PAPER_PLAN_TOML).unwrap(), Plan::paper());
        // the calibrated plan keeps the runs, and differs from its MEMS twin only in the coupling
        assert_eq!(Plan::paper().dataset, Plan::paper_ideal().dataset);
        let mut ac = Plan::paper_mems();
        ac.sensor.coupling = Coupling::Ac;
        assert_eq!(ac, Plan::paper());
    }

    #[test]
    fn paper_runs_names_and_revolution_split() {
        let runs = Plan::paper_ideal().runs();
        assert_eq!(runs.len(), 18);
        assert_eq!(runs[0].name, "ds1_30kmh_2680n");
        assert_eq!(runs[4].name, "ds1_60kmh_4020n");
        assert_eq!(runs[17].name, "ds3_60kmh_5360n");
        let total = |ds: u8| -> usize {
            runs.iter()
                .filter(|r| r.dataset == ds)
                .map(|r| match r.length {
                    RunLength::Revolutions(n) => n,
                    RunLength::Duration(_) => 0,
                })
                .sum()
        };
        assert_eq!((total(1), total(2), total(3)), (1082, 666, 470));
        assert_eq!(runs[0].length, RunLength::Revolutions(181));
        assert_eq!(runs[2].length, RunLength::Revolutions(180));
        assert_eq!(runs[12].length, RunLength::Revolutions(79));
        assert_eq!(runs[14].length, RunLength::Revolutions(78));
    }

    #[test]
    fn minimal_plan_uses_defaults() {
        let p = Plan::from_toml(
            "[[dataset]]\nid = 5\nspeeds_kmh = [45.0]\nloads_n = [3000.0]\nmu = 0.6\nduration_s = 3.0\n\
             programme = { kind = \"constant\", slip = 0.02 }\n",
        )
        .unwrap();
        assert_eq!(p.tire, TireParams::default());
        assert_eq!(p.daq_hz, 10_000.0);
        let r = p.runs();
        assert_eq!(r[0].name, "ds5_45kmh_3000n");
        assert_eq!(r[0].length, RunLength::Duration(3.0));
    }

    /// The paper plan with `key = value` set in `[section]` (the top level for ""): the key's
    /// line (or its commented-out line) is replaced, or the line is added under the header.
    fn with(section: &str, key: &str, value: &str) -> String {
        let mut out = Vec::new();
        let mut current = String::new();
        let mut done = false;
        for line in PAPER_IDEAL_PLAN_TOML.lines() {
            let t = line.trim_start();
            if t.starts_with('[') {
                if !done && current == section && !section.is_empty() {
                    out.push(format!("{key} = {value}"));
                    done = true;
                }
                current = t.trim_start_matches('[').split(']').next().unwrap_or("").to_string();
            }
            let is_key = t.starts_with(&format!("{key} =")) || t.starts_with(&format!("# {key} ="));
            if !done && current == section && is_key {
                out.push(format!("{key} = {value}"));
                done = true;
            } else {
                out.push(line.to_string());
            }
        }
        assert!(done, "{section}.{key} not found");
        out.join("\n")
    }

    #[test]
    fn unknown_keys_are_errors_naming_the_key() {
        for (section, key) in [("", "daq_rate"), ("tire", "radius"), ("sensor", "noise")] {
            let text = if section.is_empty() {
                format!("{key} = 5.0\n{PAPER_IDEAL_PLAN_TOML}")
            } else {
                PAPER_IDEAL_PLAN_TOML.replacen(&format!("[{section}]"), &format!("[{section}]\n{key} = 5.0\n#"), 1)
            };
            let e = Plan::from_toml(&text).unwrap_err();
            assert!(matches!(e, SimError::Parse { .. }), "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
        let e =
            Plan::from_toml(&PAPER_IDEAL_PLAN_TOML.replace("periods = 2.0", "periods = 2.0, phase = 1.0")).unwrap_err();
        assert!(e.to_string().contains("phase"), "{e}");
        let e = Plan::from_toml(&PAPER_IDEAL_PLAN_TOML.replace("kind = \"steps\"", "kind = \"ramp\"")).unwrap_err();
        assert!(e.to_string().contains("ramp"), "{e}");
    }

    /// Every documented range: a value just inside parses, one just outside is an error naming the key.
    #[test]
    fn documented_ranges_inside_and_outside() {
        // (section, key, inside, outside)
        let cases: &[(&str, &str, &str, &str)] = &[
            ("", "daq_hz", "7000.0", "999.0"),
            ("", "rig_hz", "10000.0", "3000.0"),
            ("tire", "unloaded_radius_m", "0.6", "0.61"),
            ("tire", "liner_radius_m", "0.333", "0.334"),
            ("tire", "vertical_stiffness_n_per_m", "2e6", "2.1e6"),
            ("tire", "patch_q1", "0.1", "0.09"),
            ("tire", "patch_q2", "0.0", "-0.01"),
            ("tire", "liner_deflection_ratio", "1.5", "1.51"),
            ("tire", "inner_transition_deg", "0.5", "0.49"),
            ("tire", "outer_transition_deg", "60.0", "60.1"),
            ("tire", "buckle_curvature_per_m", "5.0", "5.1"),
            ("tire", "buckle_force_gain", "1.0", "1.01"),
            ("tire", "asymmetry_gain", "0.5", "0.51"),
            ("tire", "sharpening_gain", "0.0", "-0.01"),
            ("tire", "centre_shift_m_per_kn", "0.01", "0.011"),
            ("tire", "lateral_ratio", "1.0", "1.1"),
            ("force", "shape_c", "1.99", "2.0"),
            ("force", "peak_mu", "3.0", "0.0"),
            ("force", "peak_mu_load_slope", "-0.5", "-0.51"),
            ("force", "stiffness_per_load", "60.0", "60.1"),
            ("force", "stiffness_load_slope", "20.0", "20.1"),
            ("force", "nominal_load_n", "1000.0", "99.0"),
            ("force", "peak_slip_driving", "0.02", "0.019"),
            ("force", "peak_slip_braking", "0.3", "0.51"),
            ("sensor", "noise_g", "50.0", "50.1"),
            ("sensor", "ringing_g", "200.0", "-1.0"),
            ("sensor", "ringing_min_hz", "500.0", "499.0"),
            ("sensor", "ringing_max_hz", "4500.0", "4501.0"),
            ("sensor", "ringing_decay_s", "0.01", "0.011"),
            ("sensor", "scatter", "0.2", "0.21"),
            ("sensor", "misalignment_deg", "[10.0, 0.0, -10.0]", "[0.0, 10.1, 0.0]"),
            ("sensor", "encoder_counts", "1", "0"),
            ("sensor", "cross_axis", "0.05", "0.051"),
            ("sensor", "cross_axis", "0.0", "-0.001"),
            ("sensor", "range_g", "1e4", "1.1e4"),
            ("sensor", "range_g", "0.5", "0.0"),
            ("sensor", "bandwidth_hz", "4500.0", "4501.0"),
            ("sensor", "bandwidth_hz", "10.0", "9.9"),
            ("sensor", "highpass_hz", "10.0", "10.1"),
            ("sensor", "highpass_hz", "0.01", "0.0099"),
            ("rig", "controller_tau_s", "10.0", "0.0"),
            ("rig", "slip_noise", "0.05", "0.051"),
            ("rig", "fx_noise_n", "1000.0", "1001.0"),
            ("rig", "fz_noise_n", "0.0", "-1.0"),
            ("rig", "vx_noise_kmh", "10.0", "10.1"),
            ("faults", "dropouts", "1000", "1001"),
            ("faults", "dropout_s", "10.0", "0.0"),
            ("faults", "clip_g", "1e4", "0.0"),
        ];
        // the lowest DAQ rate, with the ringing (whose band must lie below 0.45 daq_hz) off
        let low = with("", "daq_hz", "1000.0").replace("ringing_g = 8.0", "ringing_g = 0.0");
        Plan::from_toml(&low).unwrap();
        for (section, key, inside, outside) in cases {
            let ok = with(section, key, inside);
            Plan::from_toml(&ok).unwrap_or_else(|e| panic!("{section}.{key} = {inside}: {e}"));
            let ko = with(section, key, outside);
            let e = Plan::from_toml(&ko).expect_err(&format!("{section}.{key} = {outside} accepted"));
            assert!(matches!(e, SimError::BadValue { .. }), "{key}: {e}");
            assert!(e.to_string().contains(key), "{key}: {e}");
        }
    }

    #[test]
    fn dataset_values_inside_and_outside() {
        let base = |ds: &str| {
            format!("[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nrevolutions = 10\n{ds}\n")
        };
        let steps = "programme = { kind = \"steps\", levels = [0.5, -0.5] }";
        Plan::from_toml(&base(steps)).unwrap();
        let e = Plan::from_toml(&base("programme = { kind = \"steps\", levels = [0.51] }")).unwrap_err();
        assert!(e.to_string().contains("0.51"), "{e}");
        let tri = "programme = { kind = \"triangle\", amplitude = 0.5, period_s = 2.0 }";
        Plan::from_toml(&base(tri)).unwrap();
        let e = Plan::from_toml(&base("programme = { kind = \"triangle\", amplitude = 0.0 }")).unwrap_err();
        assert!(e.to_string().contains("amplitude"), "{e}");
        let both = "programme = { kind = \"triangle\", amplitude = 0.1, periods = 1.0, period_s = 2.0 }";
        assert!(Plan::from_toml(&base(both)).is_err());
        // id 4 is the union, never a run's label
        let e = Plan::from_toml(&base(steps).replace("id = 1", "id = 4")).unwrap_err();
        assert!(e.to_string().contains("id"), "{e}");
        // two lengths
        let e = Plan::from_toml(&base(steps).replace("revolutions = 10", "revolutions = 10\nduration_s = 2.0"));
        assert!(e.is_err());
        // speeds and loads
        assert!(Plan::from_toml(&base(steps).replace("[60.0]", "[400.0]")).is_ok());
        assert!(Plan::from_toml(&base(steps).replace("[60.0]", "[0.0]")).is_err());
        // loads: (0, 20000] N, and a deflection Fz/kz of at most R0/4 (19205 N at the defaults)
        assert!(Plan::from_toml(&base(steps).replace("[4020.0]", "[19000.0]")).is_ok());
        let e = Plan::from_toml(&base(steps).replace("[4020.0]", "[19300.0]")).unwrap_err();
        assert!(e.to_string().contains("deflection"), "{e}");
        let stiff = format!("[tire]\nvertical_stiffness_n_per_m = 300000.0\n{}", base(steps));
        assert!(Plan::from_toml(&stiff.replace("[4020.0]", "[20000.0]")).is_ok());
        assert!(Plan::from_toml(&stiff.replace("[4020.0]", "[20001.0]")).is_err());
        // revolutions: at least one per run
        assert!(Plan::from_toml(&base(steps).replace("revolutions = 10", "revolutions = 1")).is_ok());
        assert!(Plan::from_toml(&base(steps).replace("revolutions = 10", "revolutions = 0")).is_err());
        // friction level, and a wet level whose peak slip the formula still reaches
        assert!(Plan::from_toml(&format!("{}mu = 0.6\n", base(steps))).is_ok());
        assert!(Plan::from_toml(&format!("{}mu = 0.0\n", base(steps))).is_err());
        // duplicate run names
        let two = format!("{}{}", base(steps), base(steps));
        let e = Plan::from_toml(&two).unwrap_err();
        assert!(e.to_string().contains("ds1_60kmh_4020n"), "{e}");
    }

    #[test]
    fn speed_changes_plan_parses() {
        let p = Plan::from_toml(SPEED_CHANGES_PLAN_TOML).unwrap();
        let names: Vec<String> = p.runs().into_iter().map(|r| r.name).collect();
        assert_eq!(names, ["ds1_ramp40to70kmh_4020n", "ds2_steps40to70kmh_4020n"]);
    }

    /// A one-run plan with `speed_programme = {prog}` and the given length line.
    fn speed_plan(prog: &str, length: &str) -> String {
        format!(
            "[[dataset]]\nid = 7\nloads_n = [4020.0]\n{length}\nspeed_programme = {{ {prog} }}\n\
             programme = {{ kind = \"constant\", slip = 0.0 }}\n"
        )
    }

    /// The belt-speed programme's keys: each documented range inside and outside, one-line errors
    /// naming the key; `speeds_kmh` and `speed_programme` exclusive; transitions must fit.
    #[test]
    fn speed_programme_values_inside_and_outside() {
        let d = "duration_s = 10.0";
        let ramp = |extra: &str| speed_plan(&format!("kind = \"ramp\", from_kmh = 30.0, to_kmh = 60.0{extra}"), d);
        let steps = |extra: &str| speed_plan(&format!("kind = \"steps\", levels_kmh = [30.0, 60.0]{extra}"), d);
        // (plan inside, plan outside, key)
        let cases = [
            (ramp(""), ramp(", start_s = -1.0"), "start_s"),
            (ramp(", start_s = 3600.0, ramp_s = 1.0"), ramp(", start_s = 3600.5"), "start_s"),
            (ramp(", ramp_s = 3600.0"), ramp(", ramp_s = 0.0"), "ramp_s"),
            (
                speed_plan("kind = \"ramp\", from_kmh = 400.0, to_kmh = 1.0", d),
                speed_plan("kind = \"ramp\", from_kmh = 401.0, to_kmh = 60.0", d),
                "from_kmh",
            ),
            (ramp(""), speed_plan("kind = \"ramp\", from_kmh = 30.0, to_kmh = 0.0", d), "to_kmh"),
            (steps(", hold_s = 3600.0"), steps(", hold_s = 0.0"), "hold_s"),
            (steps(", accel_mps2 = 50.0"), steps(", accel_mps2 = 50.1"), "accel_mps2"),
            (steps(""), speed_plan("kind = \"steps\", levels_kmh = [30.0, 400.5]", d), "levels_kmh"),
            (steps(""), speed_plan("kind = \"steps\", levels_kmh = []", d), "levels_kmh"),
            // a transition of 30 km/h takes 8.33 s at 1 m/s²: it fits a 5 s hold at 2 m/s² only
            (steps(", hold_s = 5.0, accel_mps2 = 2.0"), steps(", hold_s = 5.0, accel_mps2 = 1.0"), "accel_mps2"),
            // equal shares of a 10 s run: 5 s each
            (steps(", accel_mps2 = 1.7"), steps(", accel_mps2 = 1.6"), "accel_mps2"),
            // a ramp over the rest of the run must start before its end
            (ramp(", start_s = 9.9"), ramp(", start_s = 10.0"), "start_s"),
        ];
        for (ok, ko, key) in &cases {
            Plan::from_toml(ok).unwrap_or_else(|e| panic!("{key}: {e}\n{ok}"));
            let e = Plan::from_toml(ko).expect_err(&format!("{key} accepted: {ko}"));
            let msg = e.to_string();
            assert!(msg.contains(&format!("dataset[0].speed_programme.{key}")), "{key}: {msg}");
            assert!(!msg.contains('\n'), "{msg}");
        }
        let e = Plan::from_toml(&ramp(", phase = 1.0")).unwrap_err();
        assert!(e.to_string().contains("phase"), "{e}");
        let e = Plan::from_toml(&speed_plan("kind = \"sine\", from_kmh = 30.0", d)).unwrap_err();
        assert!(e.to_string().contains("sine"), "{e}");
        // speeds_kmh and a speed programme are exclusive, and one of them is needed
        let both = ramp("").replace("loads_n", "speeds_kmh = [30.0]\nloads_n");
        let e = Plan::from_toml(&both).unwrap_err();
        assert!(e.to_string().contains("speeds_kmh"), "{e}");
        let neither = "[[dataset]]\nid = 7\nloads_n = [4020.0]\nduration_s = 1.0\n\
                       programme = { kind = \"constant\", slip = 0.0 }\n";
        let e = Plan::from_toml(neither).unwrap_err();
        assert!(e.to_string().contains("speeds_kmh"), "{e}");
        // a revolutions run: the ramp spans the run's nominal length
        Plan::from_toml(&speed_plan("kind = \"ramp\", from_kmh = 30.0, to_kmh = 60.0", "revolutions = 20")).unwrap();
    }

    /// The nominal speed of a programmed run is the programme's time mean over the run's nominal
    /// length; for revolutions, the length in which the belt rolls n + 1 revolutions.
    #[test]
    fn programmed_runs_nominal_speed_and_length() {
        let p = Plan::from_toml(&speed_plan("kind = \"ramp\", from_kmh = 30.0, to_kmh = 60.0", "duration_s = 8.0"))
            .unwrap();
        let r = &p.runs()[0];
        assert_eq!(r.name, "ds7_ramp30to60kmh_4020n");
        assert!((r.vx_kmh - 45.0).abs() < 1e-12, "{}", r.vx_kmh);
        // 20 revolutions on a ramp 30 -> 60 km/h over the whole run: mean 45 km/h, so the run
        // lasts 21 revolutions at 45 km/h
        let p = Plan::from_toml(&speed_plan("kind = \"ramp\", from_kmh = 30.0, to_kmh = 60.0", "revolutions = 20"))
            .unwrap();
        let r = &p.runs()[0];
        assert!((r.vx_kmh - 45.0).abs() < 1e-9, "{}", r.vx_kmh);
        let re = PatchGeometry::new(&p.tire, 4020.0, 60.0).effective_radius_m;
        let run_s = rig::nominal_run_s(r.speed_programme.as_ref(), r.vx_kmh, r.length, re);
        let want = 21.0 * std::f64::consts::TAU * re / (45.0 / 3.6);
        assert!((run_s / want - 1.0).abs() < 1e-9, "{run_s} vs {want}");
    }
}
