//! Recordings: one run's raw channels, and the files they come in (INTERFACES.md, "Recording").
//!
//! A [`Recording`] holds the accelerometer channels `ax_g`, `ay_g`, `az_g` (g, sensor frame of
//! METHOD.md §1) and the optional encoder `angle_deg` on the DAQ time base `t_s`, and the rig's
//! reference channels (`slip`, `fx_n`, `fz_n`, `vx_kmh`) each as a [`Series`] on its own clock,
//! which may be slower than the DAQ's. [`Reference::on`] interpolates them onto the
//! accelerometer's time base.
//!
//! Files: CSV, NI TDMS and Apache Parquet ([`Format`]), with a [`ChannelMap`] for other channel
//! names, and a campaign's [`Manifest`].

use std::path::PathBuf;

/// Canonical channel names (INTERFACES.md).
pub mod names {
    /// Time, s, increasing.
    pub const T: &str = "t_s";
    /// Circumferential acceleration, g.
    pub const AX: &str = "ax_g";
    /// Lateral acceleration, g.
    pub const AY: &str = "ay_g";
    /// Radial acceleration, g (positive towards the wheel centre).
    pub const AZ: &str = "az_g";
    /// Encoder wheel angle, deg (wrapped 0..360 or unwrapped).
    pub const ANGLE: &str = "angle_deg";
    /// Rig slip ratio (a ratio, not percent).
    pub const SLIP: &str = "slip";
    /// Rig longitudinal force, N.
    pub const FX: &str = "fx_n";
    /// Rig vertical load, N.
    pub const FZ: &str = "fz_n";
    /// Rig belt speed, km/h.
    pub const VX: &str = "vx_kmh";
    /// The reference channels, in file order.
    pub const REFERENCE: [&str; 4] = [SLIP, FX, FZ, VX];
}

/// A channel on its own clock: `values[i]` was sampled at `t_s[i]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Sample times, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// Sample values.
    pub values: Vec<f64>,
}

/// The rig's reference channels, each optional and each on its own clock.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reference {
    /// Slip ratio (METHOD.md §1: `(Omega*Re - Vx)/Vx`, a ratio).
    pub slip: Option<Series>,
    /// Longitudinal force, N.
    pub fx_n: Option<Series>,
    /// Vertical load, N.
    pub fz_n: Option<Series>,
    /// Belt speed, km/h.
    pub vx_kmh: Option<Series>,
}

/// The reference channels linearly interpolated onto the DAQ time base (see [`Reference::on`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ResampledReference {
    /// Slip ratio on the DAQ clock.
    pub slip: Option<Vec<f64>>,
    /// Longitudinal force, N, on the DAQ clock.
    pub fx_n: Option<Vec<f64>>,
    /// Vertical load, N, on the DAQ clock.
    pub fz_n: Option<Vec<f64>>,
    /// Belt speed, km/h, on the DAQ clock.
    pub vx_kmh: Option<Vec<f64>>,
}

/// One run as recorded: accelerometer and encoder on the DAQ clock, rig channels on theirs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// The run's name (the file stem, or the simulator's run name).
    pub name: String,
    /// DAQ sample times, s, strictly increasing (a gap is a dropout, not an error).
    pub t_s: Vec<f64>,
    /// Circumferential acceleration, g.
    pub ax_g: Vec<f64>,
    /// Lateral acceleration, g.
    pub ay_g: Vec<f64>,
    /// Radial acceleration, g.
    pub az_g: Vec<f64>,
    /// Encoder wheel angle, deg, if the rig recorded one.
    pub angle_deg: Option<Vec<f64>>,
    /// The rig's reference channels.
    pub reference: Reference,
}

/// The file formats slipsense reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// National Instruments TDMS.
    Tdms,
    /// Apache Parquet.
    Parquet,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Tdms => "tdms",
            Format::Parquet => "parquet",
        }
    }
}

/// Errors reading, validating or writing recordings, manifests and channel maps.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A required channel is absent.
    #[error("{path}: missing channel {channel}")]
    MissingChannel {
        /// The file (or run name).
        path: PathBuf,
        /// The canonical channel name.
        channel: String,
    },
    /// The recording holds no samples.
    #[error("{path}: empty recording (no samples)")]
    Empty {
        /// The file (or run name).
        path: PathBuf,
    },
    /// A value is NaN or infinite.
    #[error("{path}: non-finite value in channel {channel} at sample {index}")]
    NonFinite {
        /// The file (or run name).
        path: PathBuf,
        /// The channel.
        channel: String,
        /// The sample index (0-based, data rows).
        index: usize,
    },
    /// Time does not strictly increase.
    #[error("{path}: time not increasing in {channel} at sample {index} ({prev} s then {next} s)")]
    TimeNotIncreasing {
        /// The file (or run name).
        path: PathBuf,
        /// The time channel.
        channel: String,
        /// The sample index of `next`.
        index: usize,
        /// The earlier time.
        prev: f64,
        /// The later, not larger, time.
        next: f64,
    },
    /// Channels that must share the DAQ clock have different lengths.
    #[error("{path}: channel {channel} has {len} samples, expected {expected}")]
    LengthMismatch {
        /// The file (or run name).
        path: PathBuf,
        /// The channel.
        channel: String,
        /// Its length.
        len: usize,
        /// The time base's length.
        expected: usize,
    },
    /// The file's content does not parse (truncated, garbage, bad number...).
    #[error("{path}: {what}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the row or byte offset.
        what: String,
    },
    /// The file extension names no known format.
    #[error("{path}: unknown format (expected .csv, .tdms or .parquet)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

/// One row of a simulated run's truth file `RUN.truth.csv` (INTERFACES.md, "Truth"): what the
/// simulator knows about each revolution and the pipeline never reads.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthRow {
    /// Revolution index within the run.
    pub revolution: usize,
    /// Time of the patch centre, s.
    pub t_s: f64,
    /// Encoder angle of the liner's flattened region's entry, deg (the encoder's own frame).
    pub entry_deg: f64,
    /// Encoder angle of its exit, deg.
    pub exit_deg: f64,
    /// Encoder angle of its midpoint, the patch centre, deg.
    pub centre_deg: f64,
    /// True slip ratio at the patch centre.
    pub slip: f64,
    /// True longitudinal force at the patch centre, N.
    pub fx_n: f64,
}
