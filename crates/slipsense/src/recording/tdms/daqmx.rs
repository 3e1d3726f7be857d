//! DAQmx raw data (what NI-DAQmx writes when it logs a task to TDMS): the raw data index
//! `0x00001269` (format-changing scalers) and `0x0000126A` (digital line scalers), the raw buffer
//! layout, and the decoding of each scaler's values (npTDMS 1.x `daqmx.py`; NI documents
//! `0x00001369` for digital lines, but DAQmx writes `0x0000126A`, as npTDMS notes).
//!
//! A DAQmx segment holds one or more raw buffers (one per device), each a table of rows of
//! `width` bytes; a scaler takes `itemsize` bytes at its byte offset in every row of its buffer
//! (a digital line scaler takes one bit). A channel of type DAQmx raw (`0xFFFFFFFF`) gets one
//! series per scaler, which the `NI_Scale[n]_*` properties turn into values (see `scaling.rs`).

use std::path::Path;

use super::segments::{Cursor, RawIndex, SegObj};
use super::{dtype_name, itemsize, malformed, DT_DAQMX_RAW, DT_TIMESTAMP};
use crate::recording::RecordingError;

pub(super) const FORMAT_CHANGING: u32 = 0x0000_1269;
pub(super) const DIGITAL_LINE: u32 = 0x0000_126A;

/// One scaler of a DAQmx channel.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Scaler {
    /// TDMS data type code of the scaler's values.
    pub dtype: u32,
    pub buffer: u32,
    /// Byte offset in the buffer's row.
    pub byte_offset: u32,
    /// The bit in that byte, for a digital line scaler.
    pub bit: Option<u32>,
    pub scale_id: u32,
}

/// A DAQmx raw data index.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct DaqmxIndex {
    /// The channel's data type (DAQmx raw, or the one scaler's type).
    pub dtype: u32,
    /// Values (rows) per chunk.
    pub chunk_size: u64,
    pub scalers: Vec<Scaler>,
    /// Row width of each raw buffer, bytes.
    pub widths: Vec<u32>,
}

/// DAQmx scaler type codes, as TDMS type codes.
fn scaler_dtype(code: u32) -> Option<u32> {
    Some(match code {
        0 => 5,
        1 => 1,
        2 => 6,
        3 => 2,
        4 => 7,
        5 => 3,
        6 => 8,
        7 => 4,
        8 => 9,
        9 => 10,
        0xFFFF_FFFF => DT_TIMESTAMP,
        _ => return None,
    })
}

/// Read a DAQmx raw data index (after its header `rdi`).
pub(super) fn read_index(c: &mut Cursor, rdi: u32, obj: &str, at: u64) -> Result<DaqmxIndex, RecordingError> {
    let path = c.path;
    let dtype = c.u32("a data type")?;
    if dtype != DT_DAQMX_RAW && itemsize(dtype).is_none() {
        return Err(malformed(path, format!("byte {at}: {obj}: unsupported DAQmx data {}", dtype_name(dtype))));
    }
    let dim = c.u32("an array dimension")?;
    let chunk_size = c.u64("a DAQmx chunk size")?;
    let n = c.u32("a scaler count")? as usize;
    if dim != 1 {
        return Err(malformed(path, format!("byte {at}: {obj}: array dimension {dim}, expected 1")));
    }
    let each = if rdi == DIGITAL_LINE { 17 } else { 20 };
    // The scalers must be in the metadata before any is allocated.
    if n.saturating_mul(each) > c.buf.len().saturating_sub(c.pos) {
        return Err(malformed(path, format!("byte {at}: {obj}: {n} DAQmx scalers do not fit in the metadata")));
    }
    let mut scalers = Vec::with_capacity(n);
    for _ in 0..n {
        let sat = c.offset();
        let code = c.u32("a scaler data type")?;
        let buffer = c.u32("a raw buffer index")?;
        let offset = c.u32("a raw byte offset")?;
        if rdi == DIGITAL_LINE {
            c.u8("a sample format bitmap")?;
        } else {
            c.u32("a sample format bitmap")?;
        }
        let scale_id = c.u32("a scale id")?;
        let dtype = scaler_dtype(code)
            .ok_or_else(|| malformed(path, format!("byte {sat}: {obj}: unknown DAQmx scaler data type {code}")))?;
        let (byte_offset, bit) = if rdi == DIGITAL_LINE { (offset / 8, Some(offset % 8)) } else { (offset, None) };
        scalers.push(Scaler { dtype, buffer, byte_offset, bit, scale_id });
    }
    if dtype != DT_DAQMX_RAW {
        // npTDMS's checks for DAQmx metadata on a channel of an ordinary type.
        if scalers.len() != 1 {
            return Err(malformed(
                path,
                format!("byte {at}: {obj}: expected only one scaler for a channel of {}", dtype_name(dtype)),
            ));
        }
        if let Some(s) = scalers.first().filter(|s| s.dtype != dtype) {
            return Err(malformed(
                path,
                format!(
                    "byte {at}: {obj}: scaler data type {} does not match the channel's {}",
                    dtype_name(s.dtype),
                    dtype_name(dtype)
                ),
            ));
        }
    }
    let nw = c.u32("a raw data width count")? as usize;
    if nw.saturating_mul(4) > c.buf.len().saturating_sub(c.pos) {
        return Err(malformed(path, format!("byte {at}: {obj}: {nw} raw data widths do not fit in the metadata")));
    }
    let widths = (0..nw).map(|_| c.u32("a raw data width")).collect::<Result<Vec<_>, _>>()?;
    for s in &scalers {
        let w = widths.get(s.buffer as usize).copied();
        let size = itemsize(s.dtype).unwrap_or(16);
        match w {
            Some(w) if u64::from(s.byte_offset) + size <= u64::from(w) => {}
            _ => {
                return Err(malformed(
                    path,
                    format!(
                        "byte {at}: {obj}: scaler {} lies outside raw buffer {} (widths {widths:?})",
                        s.scale_id, s.buffer
                    ),
                ))
            }
        }
    }
    Ok(DaqmxIndex { dtype, chunk_size, scalers, widths })
}

fn daqmx_of(o: &SegObj) -> Option<&DaqmxIndex> {
    match &o.raw {
        RawIndex::Daqmx(d) if o.has_data => Some(d),
        _ => None,
    }
}

/// (rows, width) of every raw buffer of a segment (npTDMS `get_buffer_dimensions`).
pub(super) fn buffers(objs: &[&SegObj]) -> Result<Vec<(u64, u64)>, String> {
    let mut dims: Option<Vec<(u64, u64)>> = None;
    let mut widths: &[u32] = &[];
    for d in objs.iter().filter_map(|o| daqmx_of(o)) {
        match &mut dims {
            None => {
                widths = &d.widths;
                dims = Some(d.widths.iter().map(|&w| (0, u64::from(w))).collect());
            }
            Some(_) if d.widths != widths => {
                return Err(format!("raw data widths {:?} do not match the previous {widths:?}", d.widths));
            }
            Some(_) => {}
        }
        if let Some(dims) = &mut dims {
            for s in &d.scalers {
                if let Some(b) = dims.get_mut(s.buffer as usize) {
                    b.0 = b.0.max(d.chunk_size);
                }
            }
        }
    }
    Ok(dims.unwrap_or_default())
}

/// Bytes per chunk of a DAQmx segment.
pub(super) fn chunk_size(path: &Path, pos: u64, objs: &[&SegObj]) -> Result<u64, RecordingError> {
    let dims = buffers(objs).map_err(|e| malformed(path, format!("byte {pos}: {e}")))?;
    dims.iter()
        .try_fold(0u64, |acc, &(n, w)| n.checked_mul(w).and_then(|b| acc.checked_add(b)))
        .ok_or_else(|| malformed(path, format!("byte {pos}: DAQmx chunk size overflows")))
}

/// Values per object in a last chunk of `rem` bytes (npTDMS `get_daqmx_final_chunk_lengths`).
pub(super) fn final_counts(objs: &[&SegObj], rem: u64) -> Vec<u64> {
    let dims = buffers(objs).unwrap_or_default();
    let mut rows = vec![0u64; dims.len()];
    let mut left = rem;
    for (i, &(n, w)) in dims.iter().enumerate() {
        if left > n * w {
            rows[i] = n;
            left -= n * w;
        } else {
            rows[i] = left.checked_div(w).unwrap_or(0);
            break;
        }
    }
    objs.iter()
        .map(|o| {
            let Some(d) = daqmx_of(o) else { return 0 };
            let first = d.scalers.first().map(|s| s.buffer);
            match first {
                Some(b) if d.scalers.iter().all(|s| s.buffer == b) => rows.get(b as usize).copied().unwrap_or(0),
                _ => 0,
            }
        })
        .collect()
}
