//! TDMS segments: the lead-in, the metadata (objects, raw data indices, properties) and the
//! chunk layout of each segment's raw data (NI's "TDMS File Format Internal Structure"; the
//! object-list rules are npTDMS 1.x's `tdms_segment.py`, so files read as npTDMS reads them).
//!
//! Every count read from the file is checked against the bytes that are there before anything is
//! allocated from it, so a corrupt file is a [`RecordingError::Malformed`] naming the byte offset.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;
use std::rc::Rc;

use super::daqmx::{self, DaqmxIndex};
use super::{dtype_name, io_err, itemsize, malformed, PropValue, DT_STRING, DT_TIMESTAMP};
use crate::recording::RecordingError;

const TOC_META: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_INTERLEAVED: u32 = 1 << 5;
const TOC_BIG_ENDIAN: u32 = 1 << 6;
const LEAD_IN: u64 = 28;
const NO_DATA: u32 = 0xFFFF_FFFF;
const SAME_AS_BEFORE: u32 = 0;

/// One object's raw data in a segment.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum RawIndex {
    /// No data type known (the object never had data).
    None,
    /// A standard index: values of one type, `count` per chunk, `size` bytes per chunk.
    Plain { dtype: u32, count: u64, size: u64 },
    /// A DAQmx raw data index.
    Daqmx(Rc<DaqmxIndex>),
}

/// An object in a segment's ordered object list.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SegObj {
    /// Index into [`Index::objects`].
    pub obj: usize,
    pub has_data: bool,
    pub raw: RawIndex,
}

impl SegObj {
    /// Values per chunk.
    pub fn count(&self) -> u64 {
        match &self.raw {
            RawIndex::None => 0,
            RawIndex::Plain { count, .. } => *count,
            RawIndex::Daqmx(d) => d.chunk_size,
        }
    }
    pub fn dtype(&self) -> Option<u32> {
        match &self.raw {
            RawIndex::None => None,
            RawIndex::Plain { dtype, .. } => Some(*dtype),
            RawIndex::Daqmx(d) => Some(d.dtype),
        }
    }
}

/// How a segment's raw data is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Layout {
    Contiguous,
    Interleaved,
    Daqmx,
}

/// One segment, with its object list and chunking.
#[derive(Debug)]
pub(super) struct Segment {
    /// File offset of the segment's lead-in.
    pub pos: u64,
    pub data_pos: u64,
    pub next_pos: u64,
    pub big_endian: bool,
    pub objects: Rc<Vec<SegObj>>,
    /// Positions in `objects` of the objects with data in this segment (shared while the
    /// object list is, so a file of many segments is not quadratic in its object count).
    pub data: Rc<Vec<usize>>,
    pub layout: Layout,
    pub chunk_size: u64,
    pub num_chunks: u64,
    /// Values of each data object (by position in `data`) in the last chunk when it is partial.
    pub final_counts: Option<Vec<u64>>,
    /// Whether the ToC said interleaved (the shape depends on it).
    pub interleaved_flag: bool,
}

impl Segment {
    /// The number of values of data object `j` (a position in `data`) in chunk `c`.
    pub fn values_in_chunk(&self, j: usize, c: u64) -> u64 {
        match (&self.final_counts, c + 1 == self.num_chunks) {
            (Some(f), true) => f.get(j).copied().unwrap_or(0),
            _ => self.data.get(j).and_then(|&k| self.objects.get(k)).map_or(0, SegObj::count),
        }
    }
    /// The data objects, in raw data order.
    pub fn data_objects(&self) -> impl Iterator<Item = &SegObj> {
        self.data.iter().filter_map(|&k| self.objects.get(k))
    }
    /// Values of data object `j` over all chunks.
    pub fn values(&self, j: usize) -> u64 {
        match self.num_chunks {
            0 => 0,
            n => self.values_in_chunk(j, 0).saturating_mul(n - 1).saturating_add(self.values_in_chunk(j, n - 1)),
        }
    }
}

/// One TDMS object (root, group or channel) after all segments.
#[derive(Debug, Default)]
pub(super) struct Object {
    /// `[]` for the root, `[group]`, or `[group, channel]`.
    pub parts: Vec<String>,
    /// Properties in the order first seen; a later value replaces an earlier one.
    pub props: Vec<(String, PropValue)>,
    /// Data type (of the last raw data index seen).
    pub dtype: Option<u32>,
    /// Number of values over all segments.
    pub len: u64,
}

/// The parsed structure of a whole file.
#[derive(Debug, Default)]
pub(super) struct Index {
    pub objects: Vec<Object>,
    pub segments: Vec<Segment>,
    pub warnings: Vec<String>,
}

/// A bounds-checked cursor over a metadata block, in the segment's byte order.
pub(super) struct Cursor<'a> {
    pub buf: &'a [u8],
    pub pos: usize,
    /// File offset of `buf[0]`, for errors.
    pub base: u64,
    pub be: bool,
    pub path: &'a Path,
}

impl<'a> Cursor<'a> {
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], RecordingError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end.and_then(|e| self.buf.get(self.pos..e)) {
            Some(s) => {
                self.pos += n;
                Ok(s)
            }
            None => Err(malformed(
                self.path,
                format!(
                    "byte {}: metadata ends inside {what} ({n} bytes wanted, {} left)",
                    self.offset(),
                    self.buf.len().saturating_sub(self.pos)
                ),
            )),
        }
    }
    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], RecordingError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    pub fn u8(&mut self, what: &str) -> Result<u8, RecordingError> {
        Ok(self.array::<1>(what)?[0])
    }
    pub fn u32(&mut self, what: &str) -> Result<u32, RecordingError> {
        let a = self.array::<4>(what)?;
        Ok(if self.be { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) })
    }
    pub fn u64(&mut self, what: &str) -> Result<u64, RecordingError> {
        let a = self.array::<8>(what)?;
        Ok(if self.be { u64::from_be_bytes(a) } else { u64::from_le_bytes(a) })
    }
    fn string(&mut self, what: &str) -> Result<String, RecordingError> {
        let n = self.u32(what)? as usize;
        let b = self.take(n, what)?;
        // npTDMS decodes invalid UTF-8 with replacement characters.
        Ok(String::from_utf8_lossy(b).into_owned())
    }
    pub fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    /// A property value of TDMS type `ty`.
    fn value(&mut self, ty: u32, name: &str) -> Result<PropValue, RecordingError> {
        let at = self.offset();
        let what = "a property value";
        Ok(match ty {
            1 => PropValue::Int(self.u8(what)? as i8 as i64),
            2 => {
                let a = self.array::<2>(what)?;
                PropValue::Int(if self.be { i16::from_be_bytes(a) } else { i16::from_le_bytes(a) } as i64)
            }
            3 => PropValue::Int(self.u32(what)? as i32 as i64),
            4 => PropValue::Int(self.u64(what)? as i64),
            5 => PropValue::UInt(self.u8(what)? as u64),
            6 => {
                let a = self.array::<2>(what)?;
                PropValue::UInt(if self.be { u16::from_be_bytes(a) } else { u16::from_le_bytes(a) } as u64)
            }
            7 => PropValue::UInt(self.u32(what)? as u64),
            8 => PropValue::UInt(self.u64(what)?),
            9 | 0x19 => PropValue::Float(f32::from_bits(self.u32(what)?) as f64),
            10 | 0x1A => PropValue::Float(f64::from_bits(self.u64(what)?)),
            0x20 => PropValue::String(self.string(what)?),
            0x21 => PropValue::Bool(self.u8(what)? != 0),
            DT_TIMESTAMP => {
                let (a, b) = (self.u64(what)?, self.u64(what)?);
                let (seconds, fractions) = if self.be { (a as i64, b) } else { (b as i64, a) };
                PropValue::Timestamp { seconds, fractions }
            }
            t => {
                return Err(malformed(self.path, format!("byte {at}: property {name}: unsupported {}", dtype_name(t))))
            }
        })
    }
}

/// Split an object path `/'group'/'channel'` into its components (`''` is an escaped quote).
pub(super) fn split_path(p: &str) -> Option<Vec<String>> {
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

/// Read a raw data index (after its 4-byte header `rdi`).
fn raw_index(c: &mut Cursor, rdi: u32, obj_path: &str, at: u64) -> Result<RawIndex, RecordingError> {
    let path = c.path;
    if rdi == daqmx::FORMAT_CHANGING || rdi == daqmx::DIGITAL_LINE {
        return Ok(RawIndex::Daqmx(Rc::new(daqmx::read_index(c, rdi, obj_path, at)?)));
    }
    let dtype = c.u32("a data type")?;
    let dim = c.u32("an array dimension")?;
    let count = c.u64("a value count")?;
    if dim != 1 {
        return Err(malformed(path, format!("byte {at}: {obj_path}: array dimension {dim}, expected 1")));
    }
    let size = if dtype == DT_STRING {
        c.u64("a string data size")?
    } else if dtype == 0 {
        if count != 0 {
            return Err(malformed(path, format!("byte {at}: {obj_path}: void data with {count} values")));
        }
        0
    } else {
        let s = itemsize(dtype)
            .ok_or_else(|| malformed(path, format!("byte {at}: {obj_path}: unsupported data {}", dtype_name(dtype))))?;
        count
            .checked_mul(s)
            .ok_or_else(|| malformed(path, format!("byte {at}: {obj_path}: value count {count} overflows")))?
    };
    Ok(RawIndex::Plain { dtype, count, size })
}

/// Walk every segment of the file.
pub(super) fn index(path: &Path, file: &mut File) -> Result<Index, RecordingError> {
    let file_len = file.metadata().map_err(|e| io_err(path, e))?.len();
    let mut idx = Index::default();
    let mut by_path: HashMap<String, usize> = HashMap::new();
    // (object, property name) -> index in the object's properties: no quadratic search in a
    // hostile metadata block with many properties.
    let mut prop_at: HashMap<(usize, String), usize> = HashMap::new();
    // The most recent segment object of every object path seen (npTDMS's `_prev_segment_objects`).
    let mut prev_obj: HashMap<usize, SegObj> = HashMap::new();
    let mut prev_list: Option<Rc<Vec<SegObj>>> = None;
    let mut version: Option<u32> = None;
    let mut pos: u64 = 0;
    while pos < file_len {
        if file_len - pos < LEAD_IN {
            if idx.segments.is_empty() {
                return Err(malformed(
                    path,
                    format!("byte {pos}: truncated segment lead-in ({} of 28 bytes)", file_len - pos),
                ));
            }
            idx.warnings.push(format!(
                "byte {pos}: {} trailing bytes are not a whole segment lead-in; ignored",
                file_len - pos
            ));
            break;
        }
        let mut lead = [0u8; 28];
        file.seek(SeekFrom::Start(pos)).map_err(|e| io_err(path, e))?;
        file.read_exact(&mut lead).map_err(|e| io_err(path, e))?;
        if &lead[0..4] != b"TDSm" {
            let what = if idx.segments.is_empty() { "not a TDMS file" } else { "no segment here" };
            return Err(malformed(path, format!("byte {pos}: {what} (lead-in {:?}, expected \"TDSm\")", &lead[0..4])));
        }
        let toc = u32::from_le_bytes([lead[4], lead[5], lead[6], lead[7]]);
        let be = toc & TOC_BIG_ENDIAN != 0;
        let mut c = Cursor { buf: &lead[8..28], pos: 0, base: pos + 8, be, path };
        let ver = c.u32("the version")?;
        let next = c.u64("the next segment offset")?;
        let raw_off = c.u64("the raw data offset")?;
        match version {
            None if ver != 4712 && ver != 4713 => {
                idx.warnings.push(format!("byte {pos}: unrecognised TDMS version {ver}"));
            }
            Some(v) if v != ver => idx.warnings.push(format!("byte {pos}: segment version {ver} after {v}")),
            _ => {}
        }
        version.get_or_insert(ver);
        let body = pos + LEAD_IN;
        let data_pos = body.checked_add(raw_off).filter(|&d| d <= file_len);
        let declared = if next == u64::MAX { None } else { body.checked_add(next) };
        let (next_pos, incomplete) = match declared {
            Some(e) if e <= file_len => (e, false),
            _ => (file_len, true),
        };
        let Some(data_pos) = data_pos.filter(|&d| d <= next_pos) else {
            if incomplete && !idx.segments.is_empty() {
                idx.warnings.push(format!(
                    "byte {pos}: the last segment's metadata is cut ({} of {raw_off} bytes): segment dropped",
                    file_len - body
                ));
                break;
            }
            let what = if incomplete {
                "the file ends inside the first segment's metadata"
            } else {
                "raw data offset is past the segment's end"
            };
            return Err(malformed(
                path,
                format!("byte {pos}: {what} (raw data offset {raw_off}, {} bytes)", file_len - body),
            ));
        };
        if incomplete {
            let lost = match declared {
                Some(e) => format!("{} bytes of its declared {} are missing", e - file_len, e - body),
                None => "its length was never written".to_string(),
            };
            idx.warnings.push(format!("byte {pos}: the last segment is incomplete ({lost})"));
        }

        let objects = if toc & TOC_META == 0 {
            prev_list.clone().ok_or_else(|| {
                malformed(path, format!("byte {pos}: segment without metadata but no previous segment"))
            })?
        } else {
            let meta_len =
                usize::try_from(raw_off).map_err(|_| malformed(path, format!("byte {pos}: huge metadata")))?;
            let mut meta = vec![0u8; meta_len];
            file.read_exact(&mut meta).map_err(|e| io_err(path, e))?;
            let mut c = Cursor { buf: &meta, pos: 0, base: body, be, path };
            let mut list: Vec<SegObj> = match (&prev_list, toc & TOC_NEW_OBJ_LIST != 0) {
                (Some(p), false) => p.as_ref().clone(),
                _ => Vec::new(),
            };
            // Object -> position in `list`, for the same reason.
            let mut list_at: HashMap<usize, usize> = list.iter().enumerate().map(|(i, o)| (o.obj, i)).collect();
            let n_obj = c.u32("the object count")?;
            for _ in 0..n_obj {
                let at = c.offset();
                let obj_path = c.string("an object path")?;
                let parts = split_path(&obj_path)
                    .ok_or_else(|| malformed(path, format!("byte {at}: bad object path {obj_path:?}")))?;
                if parts.len() > 2 {
                    return Err(malformed(path, format!("byte {at}: object path {obj_path:?} is nested too deep")));
                }
                let k = *by_path.entry(obj_path.clone()).or_insert_with(|| {
                    idx.objects.push(Object { parts, ..Default::default() });
                    idx.objects.len() - 1
                });
                let rdi = c.u32("a raw data index")?;
                let in_list = list_at.get(&k).copied();
                let base = in_list.and_then(|i| list.get(i)).or_else(|| prev_obj.get(&k)).cloned();
                let so = match (rdi, base) {
                    (NO_DATA, Some(b)) => SegObj { has_data: false, ..b },
                    (NO_DATA, None) => SegObj { obj: k, has_data: false, raw: RawIndex::None },
                    (SAME_AS_BEFORE, Some(b)) => SegObj { has_data: true, ..b },
                    (SAME_AS_BEFORE, None) => {
                        return Err(malformed(
                            path,
                            format!("byte {at}: {obj_path} reuses a raw data index it never had"),
                        ))
                    }
                    _ => SegObj { obj: k, has_data: true, raw: raw_index(&mut c, rdi, &obj_path, at)? },
                };
                if let (true, RawIndex::None) = (so.has_data, &so.raw) {
                    return Err(malformed(path, format!("byte {at}: {obj_path} has data but no data type")));
                }
                prev_obj.insert(k, so.clone());
                match in_list.and_then(|i| list.get_mut(i)) {
                    Some(slot) => *slot = so,
                    None => {
                        list_at.insert(k, list.len());
                        list.push(so);
                    }
                }
                let n_props = c.u32("a property count")?;
                for _ in 0..n_props {
                    let name = c.string("a property name")?;
                    let ty = c.u32("a property type")?;
                    let v = c.value(ty, &name)?;
                    let props = &mut idx.objects[k].props;
                    match prop_at.get(&(k, name.clone())).and_then(|&i| props.get_mut(i)) {
                        Some(p) => p.1 = v,
                        None => {
                            prop_at.insert((k, name.clone()), props.len());
                            props.push((name, v));
                        }
                    }
                }
            }
            // LabVIEW repeats an unchanged object list in every segment: share it.
            match &prev_list {
                Some(p) if p.as_slice() == list.as_slice() => p.clone(),
                _ => Rc::new(list),
            }
        };
        let reuse = idx
            .segments
            .last()
            .filter(|p| Rc::ptr_eq(&p.objects, &objects) && p.interleaved_flag == (toc & TOC_INTERLEAVED != 0));
        let shape = match reuse {
            Some(p) => (p.layout, p.chunk_size, p.data.clone()),
            None => shape(path, pos, toc, &objects)?,
        };
        let seg = chunking(path, pos, data_pos, next_pos, be, toc, incomplete, objects.clone(), shape)?;
        for (j, o) in seg.data_objects().enumerate() {
            let n = seg.values(j);
            if let Some(obj) = idx.objects.get_mut(o.obj) {
                obj.dtype = o.dtype();
                obj.len = obj.len.saturating_add(n);
            }
        }
        if let Some(f) = &seg.final_counts {
            let full: u64 = seg.chunk_size;
            let kept = seg.next_pos - seg.data_pos - (seg.num_chunks - 1) * full;
            let vals: u64 = f.iter().sum();
            idx.warnings.push(format!(
                "byte {}: the last chunk of the segment has {kept} of its {full} bytes; {vals} values read from it",
                seg.pos
            ));
        }
        prev_list = Some(objects);
        idx.segments.push(seg);
        pos = next_pos;
    }
    if idx.segments.is_empty() {
        return Err(RecordingError::Empty { path: path.to_path_buf() });
    }
    Ok(idx)
}

/// A segment's layout, chunk size and data objects: what depends only on its object list.
type Shape = (Layout, u64, Rc<Vec<usize>>);

fn shape(path: &Path, pos: u64, toc: u32, objects: &[SegObj]) -> Result<Shape, RecordingError> {
    let positions: Vec<usize> = (0..objects.len()).filter(|&k| objects[k].has_data).collect();
    let data: Vec<&SegObj> = positions.iter().map(|&k| &objects[k]).collect();
    let n_daqmx = data.iter().filter(|o| matches!(o.raw, RawIndex::Daqmx(_))).count();
    let layout = if n_daqmx > 0 {
        if n_daqmx != data.len() {
            return Err(malformed(path, format!("byte {pos}: a segment mixes DAQmx and other raw data")));
        }
        Layout::Daqmx
    } else if toc & TOC_INTERLEAVED != 0 {
        let unsized_n = data.iter().filter(|o| o.dtype() == Some(DT_STRING)).count();
        match (unsized_n, data.len()) {
            (0, _) => Layout::Interleaved,
            (1, 1) => Layout::Contiguous,
            _ => {
                return Err(malformed(path, format!("byte {pos}: interleaved segment with string channels")));
            }
        }
    } else {
        Layout::Contiguous
    };
    let chunk_size = match layout {
        Layout::Daqmx => daqmx::chunk_size(path, pos, &data)?,
        _ => data
            .iter()
            .map(|o| match o.raw {
                RawIndex::Plain { size, .. } => size,
                _ => 0,
            })
            .try_fold(0u64, u64::checked_add)
            .ok_or_else(|| malformed(path, format!("byte {pos}: chunk size overflows")))?,
    };
    if layout == Layout::Interleaved {
        let first = data.first().map(|o| o.count());
        if data.iter().any(|o| Some(o.count()) != first) {
            return Err(malformed(path, format!("byte {pos}: interleaved channels with different value counts")));
        }
    }
    Ok((layout, chunk_size, Rc::new(positions)))
}

/// Work out a segment's number of chunks (npTDMS `_calculate_chunks`).
#[allow(clippy::too_many_arguments)]
fn chunking(
    path: &Path,
    pos: u64,
    data_pos: u64,
    next_pos: u64,
    big_endian: bool,
    toc: u32,
    incomplete: bool,
    objects: Rc<Vec<SegObj>>,
    (layout, chunk_size, data): Shape,
) -> Result<Segment, RecordingError> {
    let total = next_pos - data_pos;
    let mut seg = Segment {
        pos,
        data_pos,
        next_pos,
        big_endian,
        objects,
        data,
        layout,
        chunk_size,
        num_chunks: 0,
        final_counts: None,
        interleaved_flag: toc & TOC_INTERLEAVED != 0,
    };
    if chunk_size == 0 {
        if total != 0 {
            return Err(malformed(
                path,
                format!("byte {pos}: {total} bytes of raw data but its channels hold no values"),
            ));
        }
        return Ok(seg);
    }
    let rem = total % chunk_size;
    seg.num_chunks = total / chunk_size + u64::from(rem != 0);
    if rem != 0 {
        seg.final_counts = Some(final_counts(&seg, rem, incomplete));
    }
    Ok(seg)
}

/// Values per object in a last chunk of `rem` bytes (npTDMS `_compute_final_chunk_lengths`).
fn final_counts(seg: &Segment, rem: u64, incomplete: bool) -> Vec<u64> {
    let objs: Vec<&SegObj> = seg.data_objects().collect();
    let mut out = vec![0u64; objs.len()];
    if seg.layout == Layout::Daqmx {
        return daqmx::final_counts(&objs, rem);
    }
    if objs.iter().any(|o| o.dtype() == Some(DT_STRING)) {
        return out;
    }
    let mut left = rem;
    for (k, o) in objs.iter().enumerate() {
        let RawIndex::Plain { dtype, count, size } = o.raw else { continue };
        if seg.layout == Layout::Interleaved || !incomplete {
            // u128: count * rem cannot overflow.
            out[k] = (count as u128 * rem as u128 / seg.chunk_size as u128) as u64;
        } else if left > size {
            out[k] = count;
            left -= size;
        } else {
            out[k] = left / itemsize(dtype).unwrap_or(1).max(1);
            break;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_paths_split_with_escaped_quotes() {
        assert_eq!(split_path("/'a'/'b''c'"), Some(vec!["a".to_string(), "b'c".to_string()]));
        assert_eq!(split_path("/"), Some(vec![]));
        assert_eq!(split_path("/'a"), None);
        assert_eq!(split_path("a"), None);
    }
}
