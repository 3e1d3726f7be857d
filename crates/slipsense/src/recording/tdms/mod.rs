//! NI TDMS recordings (INTERFACES.md, "Recording"; NI's "TDMS File Format Internal Structure"),
//! read as npTDMS 1.x reads them.
//!
//! A TDMS file is a chain of segments: a 28-byte lead-in (`TDSm`, ToC mask, version,
//! next-segment offset, raw-data offset), metadata (objects `/'group'/'channel'` with their raw
//! data index and properties; a segment may list only what changed, or nothing), then raw data
//! in chunks. [`TdmsFile`] reads every layout NI writes:
//! - contiguous chunks (each channel's block in list order) and interleaved rows (cRIO loggers);
//! - little- and big-endian segments;
//! - incremental and repeated metadata (npTDMS's object-list rules, `segments.rs`);
//! - DAQmx raw data (raw data index `0x00001269`/`0x0000126A`, format-changing and digital line
//!   scalers, several raw buffers; `daqmx.rs`), with the `NI_Scale[n]_*` scaling npTDMS applies
//!   (`scaling.rs`: linear, polynomial, table, add, subtract; RTD, strain, thermistor and
//!   thermocouple scales are refused with an error naming them);
//! - numeric, boolean, string and timestamp (`0x44`) channels;
//! - a truncated last segment (power loss): every complete chunk is kept, a partial last chunk
//!   is read as npTDMS reads it, and a warning says how many bytes were missing.
//!   Warnings are returned ([`TdmsFile::warnings`], [`read_recording`]), never printed.
//!
//! No TDMS crate is used: `tdms` 0.3, run against the test files of `tests/data/real/tdms`,
//! panics on 15 of them, hangs on 6, cannot read DAQmx raw data (every NI-DAQmx log) and
//! misreads chunked and incremental-metadata layouts; `tdms-rs` 2.0 reads neither DAQmx nor
//! interleaved data. `tests/tdms_real.rs` checks this reader against npTDMS on every file.
//!
//! Channels are found by canonical name (after the [`ChannelMap`]) in any group, or as
//! `group/channel` when the map names a group (`az_g = "Measured Data/AccZ"`); a bare name in
//! several groups is an error that lists the groups. The accelerometer channels and `angle_deg`
//! share `az_g`'s clock, which becomes the recording's time base; each reference channel keeps
//! its group's clock. A channel's time, in order of preference:
//! 1. its group's `t_s` channel (numbers, scaled by the map's `t_s` factor; or timestamps, as
//!    seconds after the channel's first timestamp);
//! 2. an explicit rate (`--rate HZ`), `t_i = i / rate`;
//! 3. its `wf_increment` (s) and `wf_start_offset` (s, default 0): `t_i = start + i * increment`;
//! 4. a sample-rate property (Hz) of the channel, its group or the file, named (ignoring case,
//!    spaces, `_` and `-`) `Sample Rate`, `Sampling Rate`, `Sample Frequency`, `Sampling
//!    Frequency` or `fs`: `t_i = i / rate`.
//!
//! Writing: one segment, group `daq` (`t_s[, ax_g][, ay_g], az_g[, angle_deg]`) and group `rig`
//! (`t_s` and the reference channels; reference channels on different clocks get groups `rig_2`,
//! `rig_3`, ...). Every channel carries `wf_increment` (the group's median sample interval, s) and
//! `wf_start_offset` (its first time, s).

use std::collections::HashMap;
use std::fs::File;
use std::path::Path;

use super::channel_map::ChannelMap;
use super::table::{ref_series, slot_name, ANGLE, AX, AY, AZ, REF0, T};
use super::{median_dt, names, Recording, RecordingError, Reference, Series};

mod daqmx;
mod data;
mod scaling;
mod segments;

const TOC_META: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_RAW: u32 = 1 << 3;

pub(super) const DT_STRING: u32 = 0x20;
pub(super) const DT_DOUBLE: u32 = 10;
pub(super) const DT_TIMESTAMP: u32 = 0x44;
pub(super) const DT_DAQMX_RAW: u32 = 0xFFFF_FFFF;

/// Bytes per value of a fixed-size TDMS type (None for strings, void and unknown types).
pub(super) fn itemsize(dtype: u32) -> Option<u64> {
    match dtype {
        1 | 5 | 0x21 => Some(1),
        2 | 6 => Some(2),
        3 | 7 | 9 | 0x19 => Some(4),
        4 | 8 | 10 | 0x1A | 0x08_000C => Some(8),
        0x44 | 0x10_000D => Some(16),
        _ => None,
    }
}

/// The name of a TDMS data type (npTDMS's names in lower case).
pub fn dtype_name(dtype: u32) -> String {
    match dtype {
        0 => "void".into(),
        1 => "i8".into(),
        2 => "i16".into(),
        3 => "i32".into(),
        4 => "i64".into(),
        5 => "u8".into(),
        6 => "u16".into(),
        7 => "u32".into(),
        8 => "u64".into(),
        9 => "f32".into(),
        10 => "f64".into(),
        0x19 => "f32 with unit".into(),
        0x1A => "f64 with unit".into(),
        0x20 => "string".into(),
        0x21 => "bool".into(),
        0x44 => "timestamp".into(),
        0x08_000C => "complex64".into(),
        0x10_000D => "complex128".into(),
        0xFFFF_FFFF => "DAQmx raw".into(),
        t => format!("type 0x{t:x}"),
    }
}

pub(super) fn malformed(path: &Path, what: String) -> RecordingError {
    RecordingError::Malformed { path: path.to_path_buf(), what }
}

pub(super) fn io_err(path: &Path, source: std::io::Error) -> RecordingError {
    RecordingError::Io { path: path.to_path_buf(), source }
}

/// A TDMS timestamp: seconds since 1904-01-01 00:00 UTC plus `fractions` of 2^-64 s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
pub struct Timestamp {
    /// Whole seconds since the TDMS epoch.
    pub seconds: i64,
    /// Fractions of a second, in units of 2^-64 s.
    pub fractions: u64,
}

impl Timestamp {
    /// Seconds from `t0` to this timestamp.
    pub fn seconds_since(&self, t0: &Timestamp) -> f64 {
        (self.seconds - t0.seconds) as f64 + (self.fractions as f64 - t0.fractions as f64) * 2f64.powi(-64)
    }
}

/// A property value.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum PropValue {
    /// A signed integer property.
    Int(i64),
    /// An unsigned integer property.
    UInt(u64),
    /// A floating-point property.
    Float(f64),
    /// A boolean property.
    Bool(bool),
    /// A string property.
    String(String),
    /// A timestamp property.
    Timestamp {
        /// Whole seconds since 1904-01-01 00:00 UTC.
        seconds: i64,
        /// Fractions of 2^-64 s.
        fractions: u64,
    },
}

impl PropValue {
    /// The value as f64 (numbers only).
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            PropValue::Int(i) => Some(i as f64),
            PropValue::UInt(u) => Some(u as f64),
            PropValue::Float(f) => Some(f),
            _ => None,
        }
    }
    /// The value as i64 (integers, and floats that are whole numbers).
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            PropValue::Int(i) => Some(i),
            PropValue::UInt(u) => i64::try_from(u).ok(),
            PropValue::Float(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Some(f as i64),
            _ => None,
        }
    }
}

/// A channel's values as npTDMS gives them (`channel[:]`).
#[derive(Debug, Clone, PartialEq)]
pub enum ChannelValues {
    /// Numbers (every numeric type and booleans as 0/1, after NI scaling), as f64.
    Numbers(Vec<f64>),
    /// Timestamps.
    Timestamps(Vec<Timestamp>),
    /// Strings.
    Strings(Vec<String>),
}

impl ChannelValues {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            ChannelValues::Numbers(v) => v.len(),
            ChannelValues::Timestamps(v) => v.len(),
            ChannelValues::Strings(v) => v.len(),
        }
    }
    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A channel's description.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelInfo {
    /// The group's name.
    pub group: String,
    /// The channel's name.
    pub name: String,
    /// Its data type ([`dtype_name`]), `None` when it never had data.
    pub data_type: Option<String>,
    /// Number of values.
    pub len: u64,
    /// Its properties, in file order.
    pub properties: Vec<(String, PropValue)>,
    /// The NI scale types that apply to it, in scale order (empty when unscaled).
    pub scaling: Vec<String>,
}

/// A TDMS file: its structure, read once, and its channels, read on demand.
#[derive(Debug)]
pub struct TdmsFile {
    path: std::path::PathBuf,
    file: File,
    idx: segments::Index,
    /// Object path components -> index into `idx.objects`.
    by_parts: HashMap<Vec<String>, usize>,
}

impl TdmsFile {
    /// Open a file and read its structure (every segment's lead-in and metadata).
    pub fn open(path: &Path) -> Result<TdmsFile, RecordingError> {
        let mut file = File::open(path).map_err(|e| io_err(path, e))?;
        let idx = segments::index(path, &mut file)?;
        let by_parts = idx.objects.iter().enumerate().map(|(k, o)| (o.parts.clone(), k)).collect();
        Ok(TdmsFile { path: path.to_path_buf(), file, idx, by_parts })
    }

    /// What was recovered or ignored while reading (truncated last segment, version mismatch,
    /// unknown scale types), one line each.
    pub fn warnings(&self) -> &[String] {
        &self.idx.warnings
    }

    /// Number of segments.
    pub fn segment_count(&self) -> usize {
        self.idx.segments.len()
    }

    /// The raw data layouts of the segments that hold data: `contiguous`, `interleaved`,
    /// `DAQmx raw`, `big-endian`.
    pub fn layouts(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        let segs = &self.idx.segments;
        let mut add = |c: bool, s: &'static str| {
            if c {
                out.push(s);
            }
        };
        add(segs.iter().any(|s| s.layout == segments::Layout::Contiguous && s.num_chunks > 0), "contiguous");
        add(segs.iter().any(|s| s.layout == segments::Layout::Interleaved && s.num_chunks > 0), "interleaved");
        add(segs.iter().any(|s| s.layout == segments::Layout::Daqmx && s.num_chunks > 0), "DAQmx raw");
        add(segs.iter().any(|s| s.big_endian), "big-endian");
        out
    }

    fn object(&self, parts: &[&str]) -> Option<usize> {
        let key: Vec<String> = parts.iter().map(|s| s.to_string()).collect();
        self.by_parts.get(&key).copied()
    }

    fn props(&self, parts: &[&str]) -> &[(String, PropValue)] {
        self.object(parts).and_then(|k| self.idx.objects.get(k)).map_or(&[], |o| o.props.as_slice())
    }

    /// The file's (root object's) properties.
    pub fn properties(&self) -> &[(String, PropValue)] {
        self.props(&[])
    }

    /// The groups, in file order, with their properties.
    pub fn groups(&self) -> Vec<(String, Vec<(String, PropValue)>)> {
        let mut out: Vec<(String, Vec<(String, PropValue)>)> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for o in &self.idx.objects {
            let Some(g) = o.parts.first() else { continue };
            if seen.insert(g.as_str()) {
                out.push((g.clone(), self.props(&[g]).to_vec()));
            }
        }
        out
    }

    /// Every channel, in file order.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        self.idx
            .objects
            .iter()
            .filter(|o| o.parts.len() == 2)
            .map(|o| {
                let (g, c) = (&o.parts[0], &o.parts[1]);
                let scaling = match self.scaling(g, c) {
                    scaling::Found::Scaling(s) => s.kinds,
                    scaling::Found::Refused(e) | scaling::Found::Unknown(e) => vec![e],
                    scaling::Found::None => Vec::new(),
                };
                ChannelInfo {
                    group: g.clone(),
                    name: c.clone(),
                    data_type: o.dtype.map(dtype_name),
                    len: o.len,
                    properties: o.props.clone(),
                    scaling,
                }
            })
            .collect()
    }

    fn scaling(&self, group: &str, channel: &str) -> scaling::Found {
        scaling::find([self.props(&[group, channel]), self.props(&[group]), self.props(&[])])
    }

    fn raw(&mut self, group: &str, channel: &str) -> Result<data::Raw, RecordingError> {
        let k = self.object(&[group, channel]).ok_or_else(|| RecordingError::MissingChannel {
            path: self.path.clone(),
            channel: format!("{group}/{channel}"),
        })?;
        if self.idx.objects[k].dtype.is_none() {
            return Ok(data::Raw::Numbers(Vec::new()));
        }
        data::read_object(&self.path, &mut self.file, &self.idx, k)
    }

    /// A channel's values after NI scaling, as npTDMS's `channel[:]`. An unknown scale type
    /// leaves the values unscaled and adds a warning.
    pub fn read(&mut self, group: &str, channel: &str) -> Result<ChannelValues, RecordingError> {
        let raw = self.raw(group, channel)?;
        let found = self.scaling(group, channel);
        let err = |e: String| malformed(&self.path, format!("channel {group}/{channel}: {e}"));
        Ok(match (raw, found) {
            (data::Raw::Numbers(v), scaling::Found::None) => ChannelValues::Numbers(v),
            (data::Raw::Numbers(v), scaling::Found::Scaling(s)) => {
                ChannelValues::Numbers(s.apply(Some(&v), &[]).map_err(err)?)
            }
            (data::Raw::Scalers(sc), scaling::Found::Scaling(s)) => {
                ChannelValues::Numbers(s.apply(None, &sc).map_err(err)?)
            }
            (data::Raw::Scalers(_), scaling::Found::None | scaling::Found::Unknown(_)) => {
                return Err(err("missing scaling information for DAQmx data".into()))
            }
            (_, scaling::Found::Refused(e)) => return Err(err(e)),
            (data::Raw::Numbers(v), scaling::Found::Unknown(w)) => {
                let w = format!("channel {group}/{channel}: {w}");
                if !self.idx.warnings.contains(&w) {
                    self.idx.warnings.push(w);
                }
                ChannelValues::Numbers(v)
            }
            (data::Raw::Timestamps(t), _) => ChannelValues::Timestamps(t),
            (data::Raw::Strings(s), _) => ChannelValues::Strings(s),
        })
    }

    /// A channel's raw values before NI scaling (npTDMS's `raw_data`); for a DAQmx raw channel,
    /// its one scaler's values (with several, [`TdmsFile::raw_scalers`]).
    pub fn read_raw(&mut self, group: &str, channel: &str) -> Result<ChannelValues, RecordingError> {
        match self.raw(group, channel)? {
            data::Raw::Numbers(v) => Ok(ChannelValues::Numbers(v)),
            data::Raw::Timestamps(t) => Ok(ChannelValues::Timestamps(t)),
            data::Raw::Strings(s) => Ok(ChannelValues::Strings(s)),
            // One scaler is the raw data, as in npTDMS; several need raw_scalers.
            data::Raw::Scalers(mut s) if s.len() == 1 => Ok(ChannelValues::Numbers(s.remove(0).1)),
            data::Raw::Scalers(s) => Err(malformed(
                &self.path,
                format!("channel {group}/{channel}: DAQmx data of {} scalers: read each with raw_scalers", s.len()),
            )),
        }
    }

    /// A DAQmx raw channel's scaler values by scale id (npTDMS's `raw_scaler_data`); empty for
    /// other channels.
    pub fn raw_scalers(&mut self, group: &str, channel: &str) -> Result<Vec<(u32, Vec<f64>)>, RecordingError> {
        Ok(match self.raw(group, channel)? {
            data::Raw::Scalers(s) => s,
            _ => Vec::new(),
        })
    }

    /// A channel's time track from `wf_increment` and `wf_start_offset` (both needed), as
    /// npTDMS's `time_track()` (numpy `linspace`), or None without them.
    pub fn time_track(&self, group: &str, channel: &str) -> Option<Vec<f64>> {
        let k = self.object(&[group, channel])?;
        let o = &self.idx.objects[k];
        let get = |n: &str| o.props.iter().find(|(p, _)| p == n).and_then(|(_, v)| v.as_f64());
        let (inc, start) = (get("wf_increment")?, get("wf_start_offset")?);
        Some(linspace(start, start + (o.len.saturating_sub(1)) as f64 * inc, o.len as usize))
    }
}

/// numpy's `linspace(start, stop, n)`: `i * step + start`, the last value `stop`.
fn linspace(start: f64, stop: f64, n: usize) -> Vec<f64> {
    if n <= 1 {
        return vec![start; n];
    }
    let div = (n - 1) as f64;
    let delta = stop - start;
    let step = delta / div;
    let mut out: Vec<f64> = if step == 0.0 {
        (0..n).map(|i| (i as f64 / div) * delta + start).collect()
    } else {
        (0..n).map(|i| i as f64 * step + start).collect()
    };
    if let Some(l) = out.last_mut() {
        *l = stop;
    }
    out
}

/// The accepted names of a sample-rate property, normalised (lower case, no spaces, `_`, `-`).
const RATE_PROPERTIES: [&str; 5] = ["samplerate", "samplingrate", "samplefrequency", "samplingfrequency", "fs"];

/// The sample rate (Hz) a rate property of the channel, its group or the file gives (the names
/// in the module docs).
pub(crate) fn sample_rate_property(levels: [&[(String, PropValue)]; 3]) -> Option<f64> {
    rate_property(levels).map(|(_, r)| r)
}

fn rate_property(levels: [&[(String, PropValue)]; 3]) -> Option<(String, f64)> {
    for props in levels {
        for (name, v) in props {
            let norm: String =
                name.chars().filter(|c| !matches!(c, ' ' | '_' | '-')).collect::<String>().to_ascii_lowercase();
            if RATE_PROPERTIES.contains(&norm.as_str()) {
                if let Some(r) = v.as_f64() {
                    return Some((name.clone(), r));
                }
            }
        }
    }
    None
}

/// Find the channel that the map names for `slot` ([`ChannelMap::resolve_grouped`]).
fn resolve(
    path: &Path,
    chans: &[ChannelInfo],
    map: &ChannelMap,
    slot: usize,
    group: Option<&str>,
) -> Result<Option<usize>, RecordingError> {
    let pairs: Vec<(&str, &str)> = chans.iter().map(|c| (c.group.as_str(), c.name.as_str())).collect();
    map.resolve_grouped(path, &pairs, slot, group)
}

/// Read a TDMS recording with an optional explicit sample rate (Hz, for `--rate`), returning
/// the warnings of [`TdmsFile::warnings`] beside it. The recording is validated
/// ([`Recording::validate`]); its name is the file stem.
pub fn read_recording(
    path: &Path,
    map: &ChannelMap,
    rate_hz: Option<f64>,
) -> Result<(Recording, Vec<String>), RecordingError> {
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let (rec, mut warnings) = read_with(path, map, name, rate_hz)?;
    rec.validate_with(path, map.limits())?;
    warnings.extend(rec.range_warnings(map.limits()));
    Ok((rec, warnings))
}

/// Read a TDMS recording with the map's rate, and its warnings (the path
/// [`super::read_with_warnings`] takes).
pub(crate) fn read(path: &Path, map: &ChannelMap, name: String) -> Result<(Recording, Vec<String>), RecordingError> {
    read_with(path, map, name, map.rate_hz())
}

fn read_with(
    path: &Path,
    map: &ChannelMap,
    name: String,
    rate_hz: Option<f64>,
) -> Result<(Recording, Vec<String>), RecordingError> {
    if let Some(r) = rate_hz.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(malformed(path, format!("sample rate {r} Hz is not a positive number")));
    }
    let mut file = TdmsFile::open(path)?;
    let chans = file.channels();

    let mut found: [Option<usize>; 9] = [None; 9];
    for (slot, f) in found.iter_mut().enumerate().skip(1) {
        *f = resolve(path, &chans, map, slot, None)?;
    }
    // Only az_g is required (a single-axis radial sensor has no ax_g, ay_g).
    for slot in [AZ] {
        if found[slot].is_none() {
            return Err(RecordingError::MissingChannel {
                path: path.to_path_buf(),
                channel: slot_name(slot).to_string(),
            });
        }
    }

    let numbers = |file: &mut TdmsFile, k: usize| -> Result<Vec<f64>, RecordingError> {
        let c = &chans[k];
        match file.read(&c.group, &c.name)? {
            ChannelValues::Numbers(v) => Ok(v),
            ChannelValues::Timestamps(t) => {
                let t0 = t.first().copied().unwrap_or(Timestamp { seconds: 0, fractions: 0 });
                Ok(t.iter().map(|x| x.seconds_since(&t0)).collect())
            }
            ChannelValues::Strings(_) => {
                Err(malformed(path, format!("channel {}/{}: string data is not a number", c.group, c.name)))
            }
        }
    };
    // The channels' values first, in slot order, then their time bases, and no spare copy of a
    // time channel outlives the read. Why: with the time bases read first and a cached copy of
    // each time channel freed only at the end, the recording's DAQ channels sat at the top of
    // glibc's arena, so freeing each recording trimmed it and the next one faulted it back in
    // (the paper campaign: 31 k minor page faults, 21.9 k with tdms-rs, 19.1 k in this order).
    let values = |file: &mut TdmsFile, slot: usize| -> Result<Option<Vec<f64>>, RecordingError> {
        let Some(k) = found[slot] else { return Ok(None) };
        let mut v = numbers(file, k)?;
        map.apply(slot_name(slot), &mut v);
        Ok(Some(v))
    };
    let mut data: [Option<Vec<f64>>; 9] = Default::default();
    for (slot, d) in data.iter_mut().enumerate().skip(1) {
        *d = values(&mut file, slot)?;
    }

    // The channels that need a time base, in the order they get it: az_g (the recording's),
    // the DAQ channels outside az_g's group (only to check that they share its clock), then
    // the reference channels; and each one's time channel, if its group has one.
    let az_k = found[AZ].unwrap_or_default();
    let elsewhere =
        [AX, AY, ANGLE].into_iter().filter(|&s| found[s].is_some_and(|k| chans[k].group != chans[az_k].group));
    let users: Vec<usize> =
        std::iter::once(AZ).chain(elsewhere).chain(REF0..REF0 + 4).filter(|&s| found[s].is_some()).collect();
    let mut clock: HashMap<usize, Option<usize>> = HashMap::new();
    for &slot in &users {
        let k = found[slot].unwrap_or_default();
        clock.insert(k, resolve(path, &chans, map, T, Some(&chans[k].group))?);
    }
    // A time channel serves every channel of its group: it is read once, copied for each user
    // but the last, which takes it.
    let mut uses_left: HashMap<usize, usize> = HashMap::new();
    for t in clock.values().flatten() {
        *uses_left.entry(*t).or_default() += 1;
    }
    let mut cache: HashMap<usize, Vec<f64>> = HashMap::new();
    let mut time_values = |file: &mut TdmsFile, t: usize| -> Result<Vec<f64>, RecordingError> {
        let left = uses_left.entry(t).or_default();
        *left = left.saturating_sub(1);
        if *left == 0 {
            return match cache.remove(&t) {
                Some(v) => Ok(v),
                None => numbers(file, t),
            };
        }
        if let Some(v) = cache.get(&t) {
            return Ok(v.clone());
        }
        let v = numbers(file, t)?;
        cache.insert(t, v.clone());
        Ok(v)
    };

    // Time of channel k: its group's t_s channel, the explicit rate, wf_increment, a rate property.
    let mut time_of = |file: &mut TdmsFile, k: usize| -> Result<Vec<f64>, RecordingError> {
        let ch = &chans[k];
        let len = ch.len as usize;
        if let Some(t) = clock.get(&k).copied().flatten() {
            let is_stamp = chans[t].data_type.as_deref() == Some("timestamp");
            let mut tv = time_values(file, t)?;
            super::check_time_len(path, &ch.group, &ch.name, len, &tv)?;
            if !is_stamp {
                map.apply(names::T, &mut tv);
            }
            return Ok(tv);
        }
        if let Some(r) = rate_hz {
            return Ok(super::rate_times(len, r));
        }
        let prop = |n: &str| ch.properties.iter().find(|(p, _)| p == n).and_then(|(_, v)| v.as_f64());
        if let Some(inc) = prop("wf_increment") {
            let start = prop("wf_start_offset").unwrap_or(0.0);
            if !(inc.is_finite() && inc > 0.0 && start.is_finite()) {
                return Err(malformed(
                    path,
                    format!("channel {}/{}: wf_increment {inc} is not a positive time step", ch.group, ch.name),
                ));
            }
            return Ok((0..len).map(|i| start + i as f64 * inc).collect());
        }
        let levels = [ch.properties.as_slice(), file.props(&[&ch.group]), file.props(&[])];
        if let Some((pname, r)) = rate_property(levels) {
            if !(r.is_finite() && r > 0.0) {
                return Err(malformed(
                    path,
                    format!("channel {}/{}: {pname} {r} is not a positive rate", ch.group, ch.name),
                ));
            }
            return Ok(super::rate_times(len, r));
        }
        Err(RecordingError::MissingChannel {
            path: path.to_path_buf(),
            channel: format!(
                "{} (group {} has no {} channel, and {} has no wf_increment or sample rate property: give --rate)",
                names::T,
                ch.group,
                map.file_name(names::T),
                ch.name
            ),
        })
    };

    let mut t_s = time_of(&mut file, az_k)?;
    // The DAQ channels must share az_g's clock.
    for &slot in users.iter().filter(|&&s| s < REF0 && s != AZ) {
        let Some(k) = found[slot] else { continue };
        let t = time_of(&mut file, k)?;
        let same = t.len() == t_s.len() && t.iter().zip(&t_s).all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1.0));
        if !same {
            return Err(malformed(path, format!("channel {} is not on {}'s clock", slot_name(slot), names::AZ)));
        }
    }
    let mut ref_series: [Option<Series>; 4] = Default::default();
    for (j, s) in ref_series.iter_mut().enumerate() {
        if let Some(k) = found[REF0 + j] {
            let t = time_of(&mut file, k)?;
            let v = data[REF0 + j].take().unwrap_or_default();
            if !v.is_empty() {
                *s = Some(Series { t_s: t, values: v });
            }
        }
    }
    let mut az_g = data[AZ].take().unwrap_or_default();
    let mut ax_g = data[AX].take();
    let mut ay_g = data[AY].take();
    let mut angle_deg = data[ANGLE].take();
    let mut warnings = file.warnings().to_vec();
    // A cut last chunk leaves the DAQ channels with different lengths (each keeps what it had):
    // the recording keeps the samples that every one of them has.
    let lens = [Some(t_s.len()), Some(az_g.len()), ax_g.as_ref().map(Vec::len), ay_g.as_ref().map(Vec::len)];
    let lens = lens.into_iter().chain([angle_deg.as_ref().map(Vec::len)]).flatten();
    let (n, longest) = lens.fold((usize::MAX, 0), |(lo, hi), l| (lo.min(l), hi.max(l)));
    if n < longest {
        t_s.truncate(n);
        az_g.truncate(n);
        for c in [&mut ax_g, &mut ay_g, &mut angle_deg].into_iter().flatten() {
            c.truncate(n);
        }
        warnings.push(format!(
            "the DAQ channels end at different samples (a cut chunk): {n} samples kept, {} dropped from the longest",
            longest - n
        ));
    }
    let [slip, fx_n, fz_n, vx_kmh] = ref_series;
    let rec = Recording { name, t_s, ax_g, ay_g, az_g, angle_deg, reference: Reference { slip, fx_n, fz_n, vx_kmh } };
    Ok((rec, warnings))
}

/// Write a recording as one TDMS segment (layout in the module docs), atomically.
pub(crate) fn write(path: &Path, rec: &Recording) -> Result<(), RecordingError> {
    // (group, channel, time base for the wf properties, values)
    let mut chans: Vec<(String, &'static str, &[f64], &[f64])> = Vec::new();
    let daq = "daq".to_string();
    chans.push((daq.clone(), names::T, &rec.t_s, &rec.t_s));
    if let Some(ax) = &rec.ax_g {
        chans.push((daq.clone(), names::AX, &rec.t_s, ax));
    }
    if let Some(ay) = &rec.ay_g {
        chans.push((daq.clone(), names::AY, &rec.t_s, ay));
    }
    chans.push((daq.clone(), names::AZ, &rec.t_s, &rec.az_g));
    if let Some(a) = &rec.angle_deg {
        chans.push((daq, names::ANGLE, &rec.t_s, a));
    }
    // Group the reference channels by clock.
    let mut clocks: Vec<&[f64]> = Vec::new();
    let series = ref_series(&rec.reference);
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (j, s) in series.iter().enumerate() {
        let Some(s) = s else { continue };
        match clocks.iter().position(|c| *c == s.t_s.as_slice()) {
            Some(g) => members[g].push(j),
            None => {
                clocks.push(&s.t_s);
                members.push(vec![j]);
            }
        }
    }
    for (g, (clock, js)) in clocks.iter().zip(&members).enumerate() {
        let group = if g == 0 { "rig".to_string() } else { format!("rig_{}", g + 1) };
        chans.push((group.clone(), names::T, clock, clock));
        for &j in js {
            if let Some(s) = series[j] {
                chans.push((group.clone(), names::REFERENCE[j], clock, &s.values));
            }
        }
    }

    let mut meta = Vec::new();
    let mut groups: Vec<&str> = Vec::new();
    for (g, ..) in &chans {
        if !groups.contains(&g.as_str()) {
            groups.push(g);
        }
    }
    let put_str = |m: &mut Vec<u8>, s: &str| {
        m.extend_from_slice(&(s.len() as u32).to_le_bytes());
        m.extend_from_slice(s.as_bytes());
    };
    meta.extend_from_slice(&((1 + groups.len() + chans.len()) as u32).to_le_bytes());
    put_str(&mut meta, "/");
    meta.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes());
    meta.extend_from_slice(&0u32.to_le_bytes());
    for g in &groups {
        put_str(&mut meta, &format!("/'{}'", g.replace('\'', "''")));
        meta.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes());
        meta.extend_from_slice(&0u32.to_le_bytes());
        for (cg, cn, clock, values) in chans.iter().filter(|c| c.0 == *g) {
            put_str(&mut meta, &format!("/'{}'/'{}'", cg.replace('\'', "''"), cn));
            meta.extend_from_slice(&20u32.to_le_bytes());
            meta.extend_from_slice(&DT_DOUBLE.to_le_bytes());
            meta.extend_from_slice(&1u32.to_le_bytes());
            meta.extend_from_slice(&(values.len() as u64).to_le_bytes());
            let props = [
                ("wf_increment", median_dt(clock).unwrap_or(0.0)),
                ("wf_start_offset", clock.first().copied().unwrap_or(0.0)),
            ];
            meta.extend_from_slice(&(props.len() as u32).to_le_bytes());
            for (k, v) in props {
                put_str(&mut meta, k);
                meta.extend_from_slice(&DT_DOUBLE.to_le_bytes());
                meta.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    // Raw data in the order the channels appear in the metadata (group by group).
    let raw_len: usize = chans.iter().map(|c| c.3.len() * 8).sum();
    let mut out = Vec::with_capacity(28 + meta.len() + raw_len);
    out.extend_from_slice(b"TDSm");
    out.extend_from_slice(&(TOC_META | TOC_NEW_OBJ_LIST | TOC_RAW).to_le_bytes());
    out.extend_from_slice(&4713u32.to_le_bytes());
    out.extend_from_slice(&((meta.len() + raw_len) as u64).to_le_bytes());
    out.extend_from_slice(&(meta.len() as u64).to_le_bytes());
    out.extend_from_slice(&meta);
    for g in &groups {
        for (.., values) in chans.iter().filter(|c| c.0 == *g) {
            for v in values.iter() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    crate::util::write_bytes_atomic(path, &out).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linspace_ends_on_stop() {
        let t = linspace(0.0, 0.3, 4);
        assert_eq!(t.len(), 4);
        assert_eq!(t[3], 0.3);
        // numpy: step (0.3 - 0) / 3 = 0.09999999999999999, not 0.1.
        assert_eq!(t[1], 0.3 / 3.0);
        assert_ne!(t[1], 0.1);
        assert!(linspace(1.0, 1.0, 0).is_empty());
        assert_eq!(linspace(2.0, 2.0, 1), vec![2.0]);
    }

    #[test]
    fn rate_properties_match_loosely() {
        let props = vec![("Sample_Rate".to_string(), PropValue::Float(1000.0))];
        assert_eq!(rate_property([&props, &[], &[]]), Some(("Sample_Rate".to_string(), 1000.0)));
        let other = vec![("Rate".to_string(), PropValue::Float(10.0))];
        assert_eq!(rate_property([&other, &[], &[]]), None);
    }
}
