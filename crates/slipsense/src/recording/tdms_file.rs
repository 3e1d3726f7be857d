//! NI TDMS recordings (INTERFACES.md, "Recording"; NI's "TDMS File Format Internal Structure").
//!
//! A TDMS file is a chain of segments: a 28-byte lead-in (`TDSm`, ToC mask, version,
//! next-segment offset, raw-data offset), metadata (objects `/'group'/'channel'` with their raw
//! data index and properties), then raw data in chunks, each chunk holding `count` values of every
//! active channel in list order (non-interleaved). A channel's time is its group's `t_s` channel
//! when the group has one, else `t_i = wf_start_offset + i * wf_increment` from its properties.
//!
//! Reading: this module first walks every segment itself with bounds-checked parsing (so a
//! truncated or garbage file is a [`RecordingError::Malformed`] naming the byte offset, never a
//! panic or a huge allocation), builds the index of every channel's data blocks, and checks the
//! layout. When the layout is one `tdms-rs` 2.0 reads correctly (new object list in every metadata
//! segment, one chunk per segment, no string data), the values come from `tdms-rs` with
//! whole-channel reads (`channel.read(0..len, &mut buf)`), and its channel lengths must agree with
//! the index. Otherwise (LabVIEW's appended chunks, incremental metadata, string channels) the
//! values are read from the index directly. Big-endian, interleaved and DAQmx raw data are refused
//! with an error that says so. The call into `tdms-rs` sits inside `catch_unwind` as a last resort
//! (the structure it parses was validated first, so no panic is expected).
//!
//! Channels are found by canonical name (after the [`ChannelMap`]) in any group. The
//! accelerometer channels and `angle_deg` share `az_g`'s clock, which becomes the recording's
//! time base; each reference channel keeps its group's clock.
//!
//! Writing: one segment, group `daq` (`t_s[, ax_g][, ay_g], az_g[, angle_deg]`) and group `rig`
//! (`t_s` and the reference channels; reference channels on different clocks get groups `rig_2`,
//! `rig_3`, ...). Every channel carries `wf_increment` (the group's median sample interval, s) and
//! `wf_start_offset` (its first time, s).

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::channel_map::ChannelMap;
use super::table::{ref_series, slot_name, AZ, REF0, T};
use super::{median_dt, names, Recording, RecordingError, Reference, Series};

const TOC_META: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_RAW: u32 = 1 << 3;
const TOC_INTERLEAVED: u32 = 1 << 5;
const TOC_BIG_ENDIAN: u32 = 1 << 6;
const TOC_DAQMX: u32 = 1 << 7;
const LEAD_IN: u64 = 28;

/// TDMS data type codes used here.
const DT_STRING: u32 = 0x20;
const DT_DOUBLE: u32 = 10;
const DT_FLOAT: u32 = 9;

/// Bytes per value of a numeric TDMS type (None for strings and unsupported types).
fn itemsize(dtype: u32) -> Option<u64> {
    match dtype {
        1 | 5 | 0x21 => Some(1),
        2 | 6 => Some(2),
        3 | 7 | 9 | 0x19 => Some(4),
        4 | 8 | 10 | 0x1A => Some(8),
        0x44 => Some(16),
        _ => None,
    }
}

fn type_name(dtype: u32) -> String {
    match dtype {
        1 => "i8".into(),
        2 => "i16".into(),
        3 => "i32".into(),
        4 => "i64".into(),
        5 => "u8".into(),
        6 => "u16".into(),
        7 => "u32".into(),
        8 => "u64".into(),
        9 | 0x19 => "f32".into(),
        10 | 0x1A => "f64".into(),
        0x20 => "string".into(),
        0x21 => "bool".into(),
        0x44 => "timestamp".into(),
        t => format!("type 0x{t:x}"),
    }
}

/// A channel's raw data description in a segment.
#[derive(Debug, Clone, Copy)]
struct RawMeta {
    dtype: u32,
    count: u64,
    /// Bytes per chunk (count * itemsize, or the total size for strings).
    bytes: u64,
}

/// Everything known about one channel after the walk.
#[derive(Debug, Default)]
struct ChannelIndex {
    group: String,
    name: String,
    dtype: Option<u32>,
    /// (byte offset, number of values) of each data block, in order.
    blocks: Vec<(u64, u64)>,
    len: u64,
    /// Double-valued properties (others are not needed).
    props: HashMap<String, f64>,
}

/// The index of a whole file.
struct FileIndex {
    channels: Vec<ChannelIndex>,
    /// Whether `tdms-rs` 2.0 reads this layout correctly.
    simple: bool,
}

/// A bounds-checked little-endian cursor over a metadata block.
struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    /// File offset of `buf[0]`, for errors.
    base: u64,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, path: &Path, what: &str) -> Result<&'a [u8], RecordingError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end.and_then(|e| self.buf.get(self.pos..e)) {
            Some(s) => {
                self.pos += n;
                Ok(s)
            }
            None => Err(malformed(
                path,
                format!(
                    "byte {}: metadata ends inside {what} ({n} bytes wanted, {} left)",
                    self.base + self.pos as u64,
                    self.buf.len().saturating_sub(self.pos)
                ),
            )),
        }
    }
    fn u32(&mut self, path: &Path, what: &str) -> Result<u32, RecordingError> {
        let b = self.take(4, path, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, path: &Path, what: &str) -> Result<u64, RecordingError> {
        let b = self.take(8, path, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    fn string(&mut self, path: &Path, what: &str) -> Result<String, RecordingError> {
        let n = self.u32(path, what)? as usize;
        let at = self.base + self.pos as u64;
        let b = self.take(n, path, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| malformed(path, format!("byte {at}: {what} is not UTF-8")))
    }
    fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }
}

fn malformed(path: &Path, what: String) -> RecordingError {
    RecordingError::Malformed { path: path.to_path_buf(), what }
}

fn io_err(path: &Path, source: std::io::Error) -> RecordingError {
    RecordingError::Io { path: path.to_path_buf(), source }
}

/// Split an object path `/'group'/'channel'` into its components (`''` is an escaped quote).
fn split_path(p: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    let b = p.as_bytes();
    let mut i = 0;
    if p == "/" {
        return Some(out);
    }
    while i < b.len() {
        if b.get(i) != Some(&b'/') || b.get(i + 1) != Some(&b'\'') {
            return None;
        }
        i += 2;
        let mut s = Vec::new();
        loop {
            match b.get(i) {
                Some(b'\'') if b.get(i + 1) == Some(&b'\'') => {
                    s.push(b'\'');
                    i += 2;
                }
                Some(b'\'') => {
                    i += 1;
                    break;
                }
                Some(&c) => {
                    s.push(c);
                    i += 1;
                }
                None => return None,
            }
        }
        out.push(String::from_utf8(s).ok()?);
    }
    Some(out)
}

/// Walk every segment: validate the structure and index every channel's data.
fn index(path: &Path, file: &mut File) -> Result<FileIndex, RecordingError> {
    let file_len = file.metadata().map_err(|e| io_err(path, e))?.len();
    let mut pos: u64 = 0;
    let mut simple = true;
    let mut channels: Vec<ChannelIndex> = Vec::new();
    let mut by_path: HashMap<String, usize> = HashMap::new();
    // The active object list (raw data order) and each object's last raw data description.
    let mut active: Vec<(String, Option<RawMeta>)> = Vec::new();
    let mut last_meta: HashMap<String, RawMeta> = HashMap::new();
    let mut segments = 0usize;
    while pos < file_len {
        if file_len - pos < LEAD_IN {
            return Err(malformed(
                path,
                format!("byte {pos}: truncated segment lead-in ({} of 28 bytes)", file_len - pos),
            ));
        }
        let mut lead = [0u8; 28];
        file.seek(SeekFrom::Start(pos)).map_err(|e| io_err(path, e))?;
        file.read_exact(&mut lead).map_err(|e| io_err(path, e))?;
        if &lead[0..4] != b"TDSm" {
            let what = if segments == 0 { "not a TDMS file" } else { "no segment here" };
            return Err(malformed(path, format!("byte {pos}: {what} (lead-in {:?}, expected \"TDSm\")", &lead[0..4])));
        }
        let le32 = |k: usize| u32::from_le_bytes([lead[k], lead[k + 1], lead[k + 2], lead[k + 3]]);
        let le64 = |k: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&lead[k..k + 8]);
            u64::from_le_bytes(a)
        };
        let toc = le32(4);
        let version = le32(8);
        let next = le64(12);
        let raw_off = le64(20);
        if toc & TOC_BIG_ENDIAN != 0 {
            return Err(malformed(path, format!("byte {pos}: big-endian TDMS segments are not supported")));
        }
        if toc & TOC_DAQMX != 0 {
            return Err(malformed(
                path,
                format!("byte {pos}: DAQmx raw data is not supported (convert the file with NI or npTDMS)"),
            ));
        }
        if toc & TOC_INTERLEAVED != 0 && toc & TOC_RAW != 0 {
            return Err(malformed(path, format!("byte {pos}: interleaved TDMS data is not supported")));
        }
        if version != 4712 && version != 4713 {
            return Err(malformed(path, format!("byte {pos}: unknown TDMS version {version}")));
        }
        let body = pos + LEAD_IN;
        let seg_end = if next == u64::MAX {
            file_len
        } else {
            match body.checked_add(next) {
                Some(e) if e <= file_len => e,
                _ => {
                    return Err(malformed(
                        path,
                        format!("byte {pos}: segment of {next} bytes runs past the end of the file ({file_len} bytes): truncated"),
                    ))
                }
            }
        };
        if raw_off > seg_end - body {
            return Err(malformed(path, format!("byte {pos}: raw data offset {raw_off} is past the segment's end")));
        }
        if toc & TOC_NEW_OBJ_LIST != 0 {
            active.clear();
        }
        if toc & TOC_META != 0 {
            if toc & TOC_NEW_OBJ_LIST == 0 {
                simple = false;
            }
            let mut meta = vec![0u8; raw_off as usize];
            file.read_exact(&mut meta).map_err(|e| io_err(path, e))?;
            let mut c = Cursor { buf: &meta, pos: 0, base: body };
            let n_obj = c.u32(path, "the object count")?;
            for _ in 0..n_obj {
                let at = c.offset();
                let obj_path = c.string(path, "an object path")?;
                let parts = split_path(&obj_path)
                    .ok_or_else(|| malformed(path, format!("byte {at}: bad object path {obj_path:?}")))?;
                let rdi = c.u32(path, "a raw data index")?;
                let raw = match rdi {
                    0xFFFF_FFFF => None,
                    0 => Some(*last_meta.get(&obj_path).ok_or_else(|| {
                        malformed(path, format!("byte {at}: {obj_path} reuses a raw data index it never had"))
                    })?),
                    0x6912_0000 | 0x6913_0000 => {
                        return Err(malformed(path, format!("byte {at}: DAQmx raw data is not supported")))
                    }
                    _ => {
                        let dtype = c.u32(path, "a data type")?;
                        let dim = c.u32(path, "an array dimension")?;
                        let count = c.u64(path, "a value count")?;
                        if dim != 1 {
                            return Err(malformed(
                                path,
                                format!("byte {at}: {obj_path}: array dimension {dim}, expected 1"),
                            ));
                        }
                        let bytes = if dtype == DT_STRING {
                            simple = false;
                            if rdi < 28 {
                                return Err(malformed(
                                    path,
                                    format!("byte {at}: {obj_path}: string index without its size"),
                                ));
                            }
                            c.u64(path, "a string data size")?
                        } else {
                            let size = itemsize(dtype).ok_or_else(|| {
                                malformed(path, format!("byte {at}: {obj_path}: unsupported data {}", type_name(dtype)))
                            })?;
                            if dtype == 0x19 || dtype == 0x1A {
                                simple = false;
                            }
                            count
                                .checked_mul(size)
                                .ok_or_else(|| malformed(path, format!("byte {at}: value count {count} overflows")))?
                        };
                        let m = RawMeta { dtype, count, bytes };
                        last_meta.insert(obj_path.clone(), m);
                        Some(m)
                    }
                };
                match active.iter_mut().find(|(p, _)| *p == obj_path) {
                    Some(entry) => entry.1 = raw,
                    None if raw.is_some() => active.push((obj_path.clone(), raw)),
                    None => {}
                }
                let n_props = c.u32(path, "a property count")?;
                let mut props = Vec::new();
                for _ in 0..n_props {
                    let name = c.string(path, "a property name")?;
                    let pat = c.offset();
                    let ty = c.u32(path, "a property type")?;
                    let value = match ty {
                        0x20 => {
                            c.string(path, "a property value")?;
                            None
                        }
                        10 => {
                            let b = c.take(8, path, "a property value")?;
                            let mut a = [0u8; 8];
                            a.copy_from_slice(b);
                            Some(f64::from_le_bytes(a))
                        }
                        t => {
                            let n = itemsize(t).ok_or_else(|| {
                                malformed(path, format!("byte {pat}: property {name}: unsupported {}", type_name(t)))
                            })?;
                            c.take(n as usize, path, "a property value")?;
                            None
                        }
                    };
                    if let Some(v) = value {
                        props.push((name, v));
                    }
                }
                if parts.len() == 2 {
                    let k = *by_path.entry(obj_path.clone()).or_insert_with(|| {
                        channels.push(ChannelIndex {
                            group: parts[0].clone(),
                            name: parts[1].clone(),
                            ..Default::default()
                        });
                        channels.len() - 1
                    });
                    if let Some(ch) = channels.get_mut(k) {
                        ch.props.extend(props);
                    }
                } else if parts.len() > 2 {
                    return Err(malformed(path, format!("byte {at}: object path {obj_path:?} is nested too deep")));
                }
            }
        }
        let data_start = body + raw_off;
        if toc & TOC_RAW != 0 {
            let chunk = active
                .iter()
                .filter_map(|(_, m)| m.map(|m| m.bytes))
                .try_fold(0u64, u64::checked_add)
                .ok_or_else(|| malformed(path, format!("byte {pos}: chunk size overflows")))?;
            let raw_len = seg_end - data_start;
            if let Some(n_chunks) = raw_len.checked_div(chunk) {
                if n_chunks * chunk != raw_len {
                    return Err(malformed(
                        path,
                        format!("byte {data_start}: raw data of {raw_len} bytes is not a whole number of {chunk}-byte chunks (truncated?)"),
                    ));
                }
                if n_chunks != 1 {
                    simple = false;
                }
                for ci in 0..n_chunks {
                    let mut off = data_start + ci * chunk;
                    for (p, m) in &active {
                        let Some(m) = m else { continue };
                        if m.count > 0 {
                            if let Some(&k) = by_path.get(p) {
                                if let Some(ch) = channels.get_mut(k) {
                                    if ch.dtype.is_some_and(|d| d != m.dtype) {
                                        return Err(malformed(
                                            path,
                                            format!("byte {pos}: channel {} changes data type", ch.name),
                                        ));
                                    }
                                    ch.dtype = Some(m.dtype);
                                    ch.blocks.push((off, m.count));
                                    ch.len += m.count;
                                }
                            }
                        }
                        off += m.bytes;
                    }
                }
            }
        } else if active.iter().any(|(_, m)| m.is_some_and(|m| m.count > 0)) && toc & TOC_META != 0 {
            // tdms-rs would place data that this segment does not have.
            simple = false;
        }
        segments += 1;
        pos = seg_end;
    }
    if segments == 0 {
        return Err(RecordingError::Empty { path: path.to_path_buf() });
    }
    Ok(FileIndex { channels, simple })
}

/// Read one channel's values as f64 from the index (the general path).
fn read_indexed(path: &Path, file: &mut File, ch: &ChannelIndex) -> Result<Vec<f64>, RecordingError> {
    let dtype = ch.dtype.unwrap_or(DT_DOUBLE);
    let size = itemsize(dtype).filter(|_| !matches!(dtype, 0x21 | 0x44)).ok_or_else(|| {
        malformed(path, format!("channel {}/{}: {} data is not a number", ch.group, ch.name, type_name(dtype)))
    })?;
    let mut out = Vec::with_capacity(ch.len as usize);
    let mut buf = Vec::new();
    for &(off, count) in &ch.blocks {
        buf.resize((count * size) as usize, 0);
        file.seek(SeekFrom::Start(off)).map_err(|e| io_err(path, e))?;
        file.read_exact(&mut buf).map_err(|e| io_err(path, e))?;
        decode(&buf, dtype, &mut out);
    }
    Ok(out)
}

/// Append little-endian values of TDMS type `dtype` as f64.
fn decode(buf: &[u8], dtype: u32, out: &mut Vec<f64>) {
    macro_rules! conv {
        ($t:ty, $n:expr) => {
            out.extend(buf.chunks_exact($n).map(|c| {
                let mut a = [0u8; $n];
                a.copy_from_slice(c);
                <$t>::from_le_bytes(a) as f64
            }))
        };
    }
    match dtype {
        1 => conv!(i8, 1),
        2 => conv!(i16, 2),
        3 => conv!(i32, 4),
        4 => conv!(i64, 8),
        5 => conv!(u8, 1),
        6 => conv!(u16, 2),
        7 => conv!(u32, 4),
        8 => conv!(u64, 8),
        9 | 0x19 => conv!(f32, 4),
        _ => conv!(f64, 8),
    }
}

/// Read channels through tdms-rs (whole-channel reads). `None` when tdms-rs cannot (then the
/// caller uses the index).
fn read_with_tdms_rs(path: &Path, wanted: &[&ChannelIndex]) -> Option<Vec<Vec<f64>>> {
    let run = || -> Option<Vec<Vec<f64>>> {
        let file = tdms_rs::TdmsFile::open(path).ok()?;
        let mut out = Vec::with_capacity(wanted.len());
        for ch in wanted {
            let c = file.group(&ch.group)?.channel(&ch.name)?;
            if c.len() as u64 != ch.len {
                return None;
            }
            let n = c.len();
            match ch.dtype {
                Some(DT_DOUBLE) => {
                    let mut buf = vec![0f64; n];
                    c.read(0..n, &mut buf).ok()?;
                    out.push(buf);
                }
                Some(DT_FLOAT) => {
                    let mut buf = vec![0f32; n];
                    c.read(0..n, &mut buf).ok()?;
                    out.push(buf.into_iter().map(f64::from).collect());
                }
                _ => return None,
            }
        }
        Some(out)
    };
    std::panic::catch_unwind(run).ok().flatten()
}

/// Read a TDMS recording.
pub(crate) fn read(path: &Path, map: &ChannelMap, name: String) -> Result<Recording, RecordingError> {
    let mut file = File::open(path).map_err(|e| io_err(path, e))?;
    let idx = index(path, &mut file)?;

    // Find each canonical data channel (any group) and each group's time channel.
    let mut found: [Option<usize>; 9] = [None; 9];
    let mut group_time: HashMap<&str, usize> = HashMap::new();
    for (k, ch) in idx.channels.iter().enumerate() {
        let Some(slot) = map.slot(&ch.name) else {
            continue;
        };
        if slot == T {
            group_time.insert(ch.group.as_str(), k);
            continue;
        }
        if let Some(prev) = found[slot] {
            let p = &idx.channels[prev];
            return Err(malformed(
                path,
                format!(
                    "channel {} is in two groups ({} and {}): rename one in the channel map",
                    slot_name(slot),
                    p.group,
                    ch.group
                ),
            ));
        }
        found[slot] = Some(k);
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

    // The channels to read: data channels, then the time channels of their groups.
    let mut wanted: Vec<usize> = found.iter().flatten().copied().collect();
    for &k in &wanted.clone() {
        if let Some(&t) = group_time.get(idx.channels[k].group.as_str()) {
            if !wanted.contains(&t) {
                wanted.push(t);
            }
        }
    }
    let refs: Vec<&ChannelIndex> = wanted.iter().map(|&k| &idx.channels[k]).collect();
    let data = match idx.simple.then(|| read_with_tdms_rs(path, &refs)).flatten() {
        Some(d) => d,
        None => refs.iter().map(|ch| read_indexed(path, &mut file, ch)).collect::<Result<_, _>>()?,
    };
    let mut values: HashMap<usize, Vec<f64>> = wanted.iter().copied().zip(data).collect();

    // Time of a channel: its group's t_s channel, else its waveform properties.
    let time_of = |k: usize, values: &HashMap<usize, Vec<f64>>| -> Result<Vec<f64>, RecordingError> {
        let ch = &idx.channels[k];
        if let Some(&t) = group_time.get(ch.group.as_str()) {
            let tv = values.get(&t).cloned().unwrap_or_default();
            if tv.len() as u64 != ch.len {
                return Err(RecordingError::LengthMismatch {
                    path: path.to_path_buf(),
                    channel: format!("{}/{}", ch.group, ch.name),
                    len: ch.len as usize,
                    expected: tv.len(),
                });
            }
            let mut tv = tv;
            map.apply(names::T, &mut tv);
            return Ok(tv);
        }
        let inc = ch.props.get("wf_increment").copied();
        let start = ch.props.get("wf_start_offset").copied().unwrap_or(0.0);
        match inc {
            Some(inc) if inc.is_finite() && inc > 0.0 && start.is_finite() => {
                Ok((0..ch.len).map(|i| start + i as f64 * inc).collect())
            }
            Some(inc) => Err(malformed(
                path,
                format!("channel {}/{}: wf_increment {inc} is not a positive time step", ch.group, ch.name),
            )),
            None => Err(RecordingError::MissingChannel {
                path: path.to_path_buf(),
                channel: format!(
                    "{} (group {} has no {} channel and {} has no wf_increment)",
                    names::T,
                    ch.group,
                    map.file_name(names::T),
                    ch.name
                ),
            }),
        }
    };
    let take = |slot: usize, values: &mut HashMap<usize, Vec<f64>>| -> Option<Vec<f64>> {
        let k = found[slot]?;
        let mut v = values.remove(&k).unwrap_or_default();
        map.apply(slot_name(slot), &mut v);
        Some(v)
    };

    let az_k = found[AZ].unwrap_or_default();
    let t_s = time_of(az_k, &values)?;
    // The DAQ channels must share az_g's clock.
    for slot in [1, 2, 4] {
        let Some(k) = found[slot] else { continue };
        if idx.channels[k].group != idx.channels[az_k].group {
            let t = time_of(k, &values)?;
            let same =
                t.len() == t_s.len() && t.iter().zip(&t_s).all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1.0));
            if !same {
                return Err(malformed(path, format!("channel {} is not on {}'s clock", slot_name(slot), names::AZ)));
            }
        }
    }
    let mut ref_series: [Option<Series>; 4] = Default::default();
    for (j, s) in ref_series.iter_mut().enumerate() {
        if let Some(k) = found[REF0 + j] {
            let t = time_of(k, &values)?;
            let v = take(REF0 + j, &mut values).unwrap_or_default();
            if !v.is_empty() {
                *s = Some(Series { t_s: t, values: v });
            }
        }
    }
    let az_g = take(AZ, &mut values).unwrap_or_default();
    let ax_g = take(1, &mut values);
    let ay_g = take(2, &mut values);
    let angle_deg = take(4, &mut values);
    let [slip, fx_n, fz_n, vx_kmh] = ref_series;
    Ok(Recording { name, t_s, ax_g, ay_g, az_g, angle_deg, reference: Reference { slip, fx_n, fz_n, vx_kmh } })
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

    fn fixture(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
    }

    fn index_of(name: &str) -> FileIndex {
        let p = fixture(name);
        let mut f = File::open(&p).unwrap();
        index(&p, &mut f).unwrap()
    }

    #[test]
    fn nptdms_layout_goes_through_tdms_rs() {
        let idx = index_of("np_tchan.tdms");
        assert!(idx.simple);
        let wanted: Vec<&ChannelIndex> = idx.channels.iter().collect();
        let via = read_with_tdms_rs(&fixture("np_tchan.tdms"), &wanted).unwrap();
        let mut f = File::open(fixture("np_tchan.tdms")).unwrap();
        for (ch, v) in wanted.iter().zip(&via) {
            let own = read_indexed(&fixture("np_tchan.tdms"), &mut f, ch).unwrap();
            assert_eq!(&own, v, "{}", ch.name);
        }
    }

    #[test]
    fn chunked_layout_uses_the_own_index_because_tdms_rs_misreads_it() {
        // np_chunks.tdms holds 300 values per channel (npTDMS 1.13 reads 300); tdms-rs 2.0 sees
        // only the first chunk of each segment.
        let idx = index_of("np_chunks.tdms");
        assert!(!idx.simple);
        let az = idx.channels.iter().find(|c| c.name == "az_g").unwrap();
        assert_eq!(az.len, 300);
        let f = tdms_rs::TdmsFile::open(fixture("np_chunks.tdms")).unwrap();
        let n = f.group("daq").unwrap().channel("az_g").unwrap().len();
        assert_ne!(n, 300);
    }

    #[test]
    fn object_paths_split_with_escaped_quotes() {
        assert_eq!(split_path("/'a'/'b''c'"), Some(vec!["a".to_string(), "b'c".to_string()]));
        assert_eq!(split_path("/"), Some(vec![]));
        assert_eq!(split_path("/'a"), None);
        assert_eq!(split_path("a"), None);
    }
}
