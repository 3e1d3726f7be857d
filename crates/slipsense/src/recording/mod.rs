//! Recordings: one run's raw channels, and the files they come in (INTERFACES.md, "Recording").
//!
//! A [`Recording`] holds the radial accelerometer channel `az_g`, the optional `ax_g` and `ay_g`
//! (g, sensor frame of METHOD.md §1; a single-axis radial sensor has neither) and the optional
//! encoder `angle_deg` on the DAQ time base `t_s`, and the rig's
//! reference channels (`slip`, `fx_n`, `fz_n`, `vx_kmh`) each as a [`Series`] on its own clock,
//! which may be slower than the DAQ's. [`Reference::on`] interpolates them onto the
//! accelerometer's time base.
//!
//! Files: CSV (and other delimited text as DAQ software writes it, and LabVIEW `.lvm`, read
//! through [`CsvOptions`]), NI TDMS, Apache Parquet and (read only) ASAM MDF4 ([`Format`]), with a [`ChannelMap`] for
//! other channel names, and a campaign's [`Manifest`].

use std::path::{Path, PathBuf};

mod channel_map;
pub mod convert;
mod csv_file;
pub mod inspect;
mod lvm_file;
mod manifest;
pub mod mdf4_file;
pub(crate) mod num;
pub(crate) mod parquet_file;
mod table;
pub mod tdms;
mod truth;
mod validate;

pub use channel_map::{ChannelMap, CANONICAL};
pub use csv_file::{CsvOptions, CsvOverrides, Decimal, Delimiter, HeaderRow, LineLayout, MAX_SKIP};
#[cfg(test)]
pub(crate) use manifest::LOADS as MANIFEST_LOADS;
pub use manifest::{Manifest, RunInfo};
pub use truth::{read_truth, write_truth, TRUTH_COLUMNS};
pub use validate::Limits;
pub(crate) use validate::{first_step_down, first_where};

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
    /// Circumferential acceleration, g; `None` when the sensor has no such axis.
    pub ax_g: Option<Vec<f64>>,
    /// Lateral acceleration, g; `None` when the sensor has no such axis.
    pub ay_g: Option<Vec<f64>>,
    /// Radial acceleration, g (every recording has it).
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
    /// Comma-separated values with a header row (read: any delimited text, `.txt`, LabVIEW `.lvm`).
    Csv,
    /// National Instruments TDMS.
    Tdms,
    /// Apache Parquet.
    Parquet,
    /// ASAM MDF4 (`.mf4`, `.mdf`; read only).
    Mdf4,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Tdms => "tdms",
            Format::Parquet => "parquet",
            Format::Mdf4 => "mf4",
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
    /// A value outside its physical range ([`Limits`]).
    #[error("{path}: {channel} = {value} at sample {index} is outside {range}")]
    OutOfRange {
        /// The file (or run name).
        path: PathBuf,
        /// The channel.
        channel: String,
        /// The sample index (0-based, data rows; for a reference channel, its own samples).
        index: usize,
        /// The value.
        value: crate::util::Num,
        /// The range, in words, and what sets it.
        range: String,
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
    #[error("{path}: unknown format (expected .csv, .txt, .lvm, .tdms, .parquet or .mf4)")]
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

impl Format {
    /// The format a file's extension names (`.csv`, `.txt`, `.lvm`, `.tdms`, `.parquet`, `.mf4`,
    /// `.mdf`, any case).
    pub fn from_path(path: &Path) -> Result<Format, RecordingError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            // Delimited text and LabVIEW .lvm are read by the CSV reader (it sniffs which).
            Some("csv") | Some("txt") | Some("lvm") => Ok(Format::Csv),
            Some("tdms") => Ok(Format::Tdms),
            Some("parquet") | Some("pq") => Ok(Format::Parquet),
            Some("mf4") | Some("mdf") => Ok(Format::Mdf4),
            _ => Err(RecordingError::UnknownFormat { path: path.to_path_buf() }),
        }
    }
}

/// Read a recording, in the format its extension names (`.csv`, `.tdms`, `.parquet`), with
/// channels found and scaled through `map`, and validate it ([`Recording::validate`]). The
/// recording's name is the file stem. Required: `az_g`, and `t_s` or the map's rate
/// ([`ChannelMap::rate_hz`]; CSV and Parquet then take `t_i = i / rate`); every other channel is
/// optional (a command that needs one says so).
pub fn read(path: &Path, map: &ChannelMap) -> Result<Recording, RecordingError> {
    read_with_warnings(path, map).map(|(rec, _)| rec)
}

/// [`read`], with what the reader warns of: data it had to leave out (a TDMS file whose last
/// segment was cut keeps every complete chunk, and says how much was lost), each warning one
/// line naming the file.
pub fn read_with_warnings(path: &Path, map: &ChannelMap) -> Result<(Recording, Vec<String>), RecordingError> {
    let format = Format::from_path(path)?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let (rec, warnings) = match format {
        Format::Csv => (scaled(csv_file::read(path, map)?, map).into_recording(name, path, map.rate_hz())?, Vec::new()),
        Format::Parquet => {
            (scaled(parquet_file::read(path, map)?, map).into_recording(name, path, map.rate_hz())?, Vec::new())
        }
        Format::Tdms => tdms::read(path, map, name)?,
        Format::Mdf4 => mdf4_file::read(path, map, name)?,
    };
    rec.validate_with(path, map.limits())?;
    let mut warnings = warnings;
    warnings.extend(rec.range_warnings(map.limits()));
    let warnings = warnings.into_iter().map(|w| format!("{}: {w}", path.display())).collect();
    Ok((rec, warnings))
}

/// Each column's `value * scale + offset` ([`ChannelMap::apply`]; NaN marks an empty reference
/// cell and stays NaN).
fn scaled(mut t: table::Table, map: &ChannelMap) -> table::Table {
    for (slot, col) in t.cols.iter_mut().enumerate() {
        if let Some(col) = col {
            map.apply(table::slot_name(slot), col);
        }
    }
    t
}

/// Write a recording in `format`, atomically (nothing is left at `path` if it fails). The
/// recording is validated first. CSV and Parquet hold one table on the DAQ clock, so every
/// reference sample time must equal a DAQ time; TDMS keeps each clock.
pub fn write(path: &Path, rec: &Recording, format: Format) -> Result<(), RecordingError> {
    // A writer keeps what it is given; the physical ranges are a reader's check.
    rec.validate_with(path, &Limits::UNCHECKED)?;
    match format {
        Format::Csv => csv_file::write(path, rec),
        Format::Tdms => tdms::write(path, rec),
        Format::Parquet => parquet_file::write(path, rec),
        Format::Mdf4 => Err(RecordingError::Malformed {
            path: path.to_path_buf(),
            what: "writing MDF4 is not supported (write .csv, .tdms or .parquet)".to_string(),
        }),
    }
}

/// The times `i / rate_hz` of `n` samples: the time base of a file without a time channel.
pub(crate) fn rate_times(n: usize, rate_hz: f64) -> Vec<f64> {
    (0..n).map(|i| i as f64 / rate_hz).collect()
}

/// A time channel `t` for the `len` samples of channel `group/name` of a grouped file (TDMS,
/// MDF4): the same length, or the error naming the channel.
pub(crate) fn check_time_len(
    path: &Path,
    group: &str,
    name: &str,
    len: usize,
    t: &[f64],
) -> Result<(), RecordingError> {
    if t.len() == len {
        return Ok(());
    }
    Err(RecordingError::LengthMismatch {
        path: path.to_path_buf(),
        channel: format!("{group}/{name}"),
        len,
        expected: t.len(),
    })
}

/// The median of the positive steps of `t` (`None` for fewer than two samples).
pub(crate) fn median_dt(t: &[f64]) -> Option<f64> {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dt.is_empty() {
        return None;
    }
    let mid = dt.len() / 2;
    dt.select_nth_unstable_by(mid, f64::total_cmp);
    let hi = dt[mid];
    if dt.len() % 2 == 1 {
        return Some(hi);
    }
    let lo = dt[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(0.5 * (lo + hi))
}

impl Recording {
    /// The DAQ sample rate, Hz: `1 / median(t[i+1] - t[i])`, so dropouts do not bias it. NaN for
    /// fewer than two samples.
    pub fn sample_rate_hz(&self) -> f64 {
        median_dt(&self.t_s).map_or(f64::NAN, |dt| 1.0 / dt)
    }

    /// The recording without the DAQ samples whose time `drop` selects: dropouts, as the
    /// simulator's `faults.dropouts` makes them (the time channel jumps). The reference
    /// channels, on the rig's own clock, are kept whole.
    pub fn without_samples(&self, drop: impl Fn(f64) -> bool) -> Recording {
        let keep: Vec<bool> = self.t_s.iter().map(|&t| !drop(t)).collect();
        let pick = |v: &[f64]| -> Vec<f64> { v.iter().zip(&keep).filter(|x| *x.1).map(|x| *x.0).collect() };
        Recording {
            name: self.name.clone(),
            t_s: pick(&self.t_s),
            ax_g: self.ax_g.as_deref().map(pick),
            ay_g: self.ay_g.as_deref().map(pick),
            az_g: pick(&self.az_g),
            angle_deg: self.angle_deg.as_deref().map(pick),
            reference: self.reference.clone(),
        }
    }
}

impl Series {
    /// The value at time `t` by linear interpolation between the neighbouring samples,
    /// `v0 + (v1 - v0) (t - t0) / (t1 - t0)`, holding the first/last value outside the series
    /// (a sample time gives its own value exactly). NaN for an empty series.
    pub fn interp(&self, t: f64) -> f64 {
        let j = self.t_s.partition_point(|&x| x <= t);
        self.interp_at(j, t)
    }

    /// Interpolate with `j` = the number of sample times `<= t`.
    fn interp_at(&self, j: usize, t: f64) -> f64 {
        let n = self.t_s.len().min(self.values.len());
        if n == 0 {
            return f64::NAN;
        }
        if j == 0 {
            return self.values[0];
        }
        if j >= n {
            return self.values[n - 1];
        }
        let (t0, t1) = (self.t_s[j - 1], self.t_s[j]);
        let (v0, v1) = (self.values[j - 1], self.values[j]);
        if t == t0 {
            return v0;
        }
        v0 + (v1 - v0) * ((t - t0) / (t1 - t0))
    }

    /// [`Series::interp`] at every time of `t` (a merge walk when `t` increases).
    pub fn interp_many(&self, t: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(t.len());
        let mut j = 0;
        let mut prev = f64::NEG_INFINITY;
        for &x in t {
            if x >= prev {
                while self.t_s.get(j).is_some_and(|&s| s <= x) {
                    j += 1;
                }
            } else {
                j = self.t_s.partition_point(|&s| s <= x);
            }
            prev = x;
            out.push(self.interp_at(j, x));
        }
        out
    }
}

impl Reference {
    /// Every reference channel linearly interpolated onto the times `t_s` (the DAQ base),
    /// holding end values outside each channel's span ([`Series::interp`]).
    pub fn on(&self, t_s: &[f64]) -> ResampledReference {
        let f = |s: &Option<Series>| s.as_ref().map(|s| s.interp_many(t_s));
        ResampledReference { slip: f(&self.slip), fx_n: f(&self.fx_n), fz_n: f(&self.fz_n), vx_kmh: f(&self.vx_kmh) }
    }

    /// Whether no reference channel is present.
    pub fn is_empty(&self) -> bool {
        self.slip.is_none() && self.fx_n.is_none() && self.fz_n.is_none() && self.vx_kmh.is_none()
    }
}
