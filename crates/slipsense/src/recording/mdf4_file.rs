//! ASAM MDF4 recordings (`.mf4`, `.mdf`), the format of in-vehicle loggers (issue 9, Deliver 6),
//! read through the `falcon_mdf` crate (it matched asammdf bit for bit on every public example file
//! evaluated, where mf4-rs 3.8 and mdf4-rs 0.6 did not; `tests/mdf4_real.rs` holds it to that).
//!
//! Channels are found through the [`ChannelMap`] as in TDMS: by canonical name, or as renamed in
//! `[channels]`, as `"group/channel"` when a name is in several channel groups. A channel group is
//! named by its acquisition name, or by its index (0-based over all data groups, asammdf's group
//! index) when it has none; `"group/channel"` accepts either. A channel's time is its group's
//! channel the map names `t_s`, else the group's master time channel, else `--rate` or the map's
//! rate. The DAQ channels must share `az_g`'s clock; each reference channel keeps its own group's
//! time as a [`Series`]. Integer samples become `f64` (exact below 2^53); invalid samples (the
//! invalidation bits) become NaN, which validation refuses in a DAQ channel and which marks no
//! sample in a reference channel. Strings, byte arrays, complex and other non-numeric channels
//! are refused when a canonical channel names them.
//!
//! The file is read whole into memory (no memory map: a file cut while mapped would be a SIGBUS,
//! not an error).

use std::path::{Path, PathBuf};

use falcon_mdf::{Mf4File, SignalValues};

use super::channel_map::ChannelMap;
use super::table::{slot_name, AZ, REF0, T};
use super::{names, Recording, RecordingError, Reference, Series};

/// One channel of an MDF4 file.
#[derive(Debug, Clone, PartialEq)]
pub struct Mdf4Channel {
    /// The channel group's name: its acquisition name, or its index when it has none.
    pub group: String,
    /// The channel group's index over all data groups (asammdf's group index).
    pub group_index: usize,
    /// The channel's index in its group.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// Its stored data type (`UIntLe`, `FloatLe`, `StringUtf8`, ...).
    pub data_type: String,
    /// The number of samples (records of its group).
    pub count: u64,
    /// Whether it is its group's master time channel.
    pub is_time: bool,
    /// Where it is in the crate's model: data group, channel group, channel.
    at: (usize, usize, usize),
}

/// An open MDF4 file.
pub struct Mdf4File {
    path: PathBuf,
    file: Mf4File,
    channels: Vec<Mdf4Channel>,
}

fn malformed(path: &Path, what: String) -> RecordingError {
    RecordingError::Malformed { path: path.to_path_buf(), what }
}

/// The crate's error as one line.
fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}

impl Mdf4File {
    /// Open an MDF4 file (read whole into memory).
    pub fn open(path: &Path) -> Result<Mdf4File, RecordingError> {
        let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
        Mdf4File::from_bytes(path, bytes)
    }

    /// Open MDF4 bytes; `path` names them in errors.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Mdf4File, RecordingError> {
        let file = Mf4File::from_bytes(bytes)
            .map_err(|e| malformed(path, format!("not a readable MDF4 file: {}", one_line(e))))?;
        let mut channels = Vec::new();
        let mut flat = 0;
        for (di, dg) in file.data_groups().iter().enumerate() {
            for (gi, cg) in dg.channel_groups.iter().enumerate() {
                let group =
                    if cg.acquisition_name.trim().is_empty() { flat.to_string() } else { cg.acquisition_name.clone() };
                let master = cg.master_channel().filter(|m| m.is_time_channel()).map(|m| m.index);
                for (ci, ch) in cg.channels.iter().enumerate() {
                    channels.push(Mdf4Channel {
                        group: group.clone(),
                        group_index: flat,
                        index: ci,
                        name: ch.name.clone(),
                        unit: ch.unit.clone(),
                        data_type: format!("{:?}", ch.data_type),
                        count: cg.sample_count,
                        is_time: master == Some(ch.index),
                        at: (di, gi, ci),
                    });
                }
                flat += 1;
            }
        }
        Ok(Mdf4File { path: path.to_path_buf(), file, channels })
    }

    /// Every channel, group by group.
    pub fn channels(&self) -> &[Mdf4Channel] {
        &self.channels
    }

    /// The physical values of channel `k` (an index into [`Mdf4File::channels`]) as `f64`,
    /// invalid samples NaN; an error for a channel that holds no numbers.
    pub fn read_numbers(&self, k: usize) -> Result<Vec<f64>, RecordingError> {
        let Some(info) = self.channels.get(k) else {
            return Err(malformed(&self.path, format!("no channel {k}")));
        };
        let (di, gi, ci) = info.at;
        let ch =
            self.file.data_groups().get(di).and_then(|d| d.channel_groups.get(gi)).and_then(|g| g.channels.get(ci));
        let Some(ch) = ch else {
            return Err(malformed(&self.path, format!("no channel {k}")));
        };
        let what = |e: falcon_mdf::error::Mf4Error| {
            malformed(&self.path, format!("channel {}/{}: {}", info.group, info.name, one_line(e)))
        };
        let signal = self.file.signal(ch).map_err(what)?;
        let values = signal.values().map_err(what)?;
        let mut out: Vec<f64> = match values {
            SignalValues::U8(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::U16(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::U32(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::U64(v) => v.into_iter().map(|x| x as f64).collect(),
            SignalValues::I8(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::I16(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::I32(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::I64(v) => v.into_iter().map(|x| x as f64).collect(),
            SignalValues::F32(v) => v.into_iter().map(f64::from).collect(),
            SignalValues::F64(v) => v,
            other => {
                return Err(malformed(
                    &self.path,
                    format!(
                        "channel {}/{}: {} data ({}) is not a number",
                        info.group,
                        info.name,
                        other.kind().name(),
                        info.data_type
                    ),
                ))
            }
        };
        if let Some(valid) = signal.validity() {
            for (x, ok) in out.iter_mut().zip(valid) {
                if !ok {
                    *x = f64::NAN;
                }
            }
        }
        Ok(out)
    }

    /// The index of the master time channel of channel `k`'s group.
    fn master_of(&self, k: usize) -> Option<usize> {
        let g = self.channels.get(k)?.group_index;
        self.channels.iter().position(|c| c.group_index == g && c.is_time)
    }
}

/// Read an MDF4 recording through `map`, with `rate_hz` for groups without a time channel (not
/// yet validated; [`super::read_with_warnings`] does).
pub(crate) fn read(path: &Path, map: &ChannelMap, name: String) -> Result<(Recording, Vec<String>), RecordingError> {
    let rate_hz = map.rate_hz();
    let file = Mdf4File::open(path)?;
    let chans = file.channels();
    let numeric = |c: &Mdf4Channel| c.data_type.contains("Int") || c.data_type.contains("Float");
    if !chans.iter().any(numeric) {
        return Err(malformed(
            path,
            format!(
                "no numeric channel ({} channels in {} groups)",
                chans.len(),
                chans.last().map_or(0, |c| c.group_index + 1)
            ),
        ));
    }
    // A group is named by its name or its index: list each channel under both.
    let index_names: Vec<String> = chans.iter().map(|c| c.group_index.to_string()).collect();
    let by_name: Vec<(&str, &str)> = chans.iter().map(|c| (c.group.as_str(), c.name.as_str())).collect();
    let by_index: Vec<(&str, &str)> =
        chans.iter().zip(&index_names).map(|(c, g)| (g.as_str(), c.name.as_str())).collect();
    let resolve = |slot: usize, group: Option<usize>| -> Result<Option<usize>, RecordingError> {
        let g = group.and_then(|k| chans.get(k)).map(|c| c.group.as_str());
        if let Some(k) = map.resolve_grouped(path, &by_name, slot, g)? {
            return Ok(Some(k));
        }
        let g = group.and_then(|k| index_names.get(k)).map(String::as_str);
        map.resolve_grouped(path, &by_index, slot, g)
    };
    let mut found: [Option<usize>; 9] = [None; 9];
    for (slot, f) in found.iter_mut().enumerate().skip(1) {
        *f = resolve(slot, None)?;
    }
    let Some(az_k) = found[AZ] else {
        return Err(RecordingError::MissingChannel { path: path.to_path_buf(), channel: names::AZ.to_string() });
    };

    // Time of channel k: the channel its group's map names t_s, the master time channel, the rate.
    let time_of = |k: usize| -> Result<Vec<f64>, RecordingError> {
        let ch = &chans[k];
        let len = usize::try_from(ch.count).unwrap_or(usize::MAX);
        if let Some(t) = resolve(T, Some(k))?.or_else(|| file.master_of(k)) {
            let mut tv = file.read_numbers(t)?;
            super::check_time_len(path, &ch.group, &ch.name, len, &tv)?;
            map.apply(names::T, &mut tv);
            return Ok(tv);
        }
        if let Some(r) = rate_hz {
            return Ok(super::rate_times(len, r));
        }
        Err(RecordingError::MissingChannel {
            path: path.to_path_buf(),
            channel: format!(
                "{} (group {} has no time channel and no {} channel: give --rate)",
                names::T,
                ch.group,
                map.file_name(names::T)
            ),
        })
    };
    let values = |slot: usize| -> Result<Option<Vec<f64>>, RecordingError> {
        let Some(k) = found[slot] else { return Ok(None) };
        let mut v = file.read_numbers(k)?;
        map.apply(slot_name(slot), &mut v);
        Ok(Some(v))
    };

    let t_s = time_of(az_k)?;
    // The DAQ channels must share az_g's clock.
    for slot in [1, 2, 4] {
        let Some(k) = found[slot] else { continue };
        if chans[k].group_index != chans[az_k].group_index {
            let t = time_of(k)?;
            let same =
                t.len() == t_s.len() && t.iter().zip(&t_s).all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1.0));
            if !same {
                return Err(malformed(path, format!("channel {} is not on {}'s clock", slot_name(slot), names::AZ)));
            }
        }
    }
    let mut ref_series: [Option<Series>; 4] = Default::default();
    for (j, s) in ref_series.iter_mut().enumerate() {
        let Some(k) = found[REF0 + j] else { continue };
        let t = time_of(k)?;
        let v = values(REF0 + j)?.unwrap_or_default();
        if v.len() != t.len() {
            return Err(RecordingError::LengthMismatch {
                path: path.to_path_buf(),
                channel: slot_name(REF0 + j).to_string(),
                len: v.len(),
                expected: t.len(),
            });
        }
        // An invalid sample is no sample (as an empty cell in a one-table file).
        let (t, v): (Vec<f64>, Vec<f64>) = t.into_iter().zip(v).filter(|(_, v)| !v.is_nan()).unzip();
        if !v.is_empty() {
            *s = Some(Series { t_s: t, values: v });
        }
    }
    let az_g = values(AZ)?.unwrap_or_default();
    let [slip, fx_n, fz_n, vx_kmh] = ref_series;
    let rec = Recording {
        name,
        t_s,
        ax_g: values(1)?,
        ay_g: values(2)?,
        az_g,
        angle_deg: values(4)?,
        reference: Reference { slip, fx_n, fz_n, vx_kmh },
    };
    Ok((rec, Vec::new()))
}
