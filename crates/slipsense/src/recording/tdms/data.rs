//! Raw data decoding: a channel's values from every segment that holds them, contiguous
//! (value blocks per chunk), interleaved (rows of one value of each channel) or DAQmx (raw
//! buffers of rows, see `daqmx.rs`), little- or big-endian (npTDMS 1.x `tdms_segment.py`).
//!
//! Every read is inside its segment (offsets are checked against the segment's end), so a
//! corrupt index cannot read another segment's bytes or allocate more than the file holds.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::segments::{Index, Layout, RawIndex, Segment};
use super::{
    daqmx, dtype_name, io_err, itemsize, malformed, Timestamp, DT_DAQMX_RAW, DT_DOUBLE, DT_STRING, DT_TIMESTAMP,
};
use crate::recording::RecordingError;

/// A channel's raw (unscaled) values.
#[derive(Debug)]
pub(super) enum Raw {
    Numbers(Vec<f64>),
    Timestamps(Vec<Timestamp>),
    Strings(Vec<String>),
    /// DAQmx raw data: each scaler's values by scale id.
    Scalers(Vec<(u32, Vec<f64>)>),
}

/// Append `n` values of type `dtype`, each `size` bytes at `offset` in rows of `stride` bytes.
fn decode(buf: &[u8], stride: usize, offset: usize, dtype: u32, be: bool, out: &mut Vec<f64>) {
    macro_rules! conv {
        ($t:ty, $n:expr) => {{
            let le = |c: &[u8]| {
                let mut a = [0u8; $n];
                a.copy_from_slice(c);
                <$t>::from_le_bytes(a) as f64
            };
            let be_ = |c: &[u8]| {
                let mut a = [0u8; $n];
                a.copy_from_slice(c);
                <$t>::from_be_bytes(a) as f64
            };
            match (stride == $n, be) {
                // The common contiguous little-endian case: a plain loop the compiler vectorises.
                (true, false) => out.extend(buf.chunks_exact($n).map(le)),
                (true, true) => out.extend(buf.chunks_exact($n).map(be_)),
                (false, false) => out.extend(buf.chunks_exact(stride).map(|c| le(&c[offset..offset + $n]))),
                (false, true) => out.extend(buf.chunks_exact(stride).map(|c| be_(&c[offset..offset + $n]))),
            }
        }};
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
        0x21 => out.extend(buf.chunks_exact(stride).map(|c| if c[offset] != 0 { 1.0 } else { 0.0 })),
        _ => conv!(f64, 8),
    }
}

fn decode_timestamps(buf: &[u8], stride: usize, offset: usize, be: bool, out: &mut Vec<Timestamp>) {
    out.extend(buf.chunks_exact(stride).map(|c| {
        let mut a = [0u8; 8];
        let mut b = [0u8; 8];
        a.copy_from_slice(&c[offset..offset + 8]);
        b.copy_from_slice(&c[offset + 8..offset + 16]);
        if be {
            Timestamp { seconds: i64::from_be_bytes(a), fractions: u64::from_be_bytes(b) }
        } else {
            Timestamp { seconds: i64::from_le_bytes(b), fractions: u64::from_le_bytes(a) }
        }
    }));
}

/// Strings: `n` end offsets (u32) then the UTF-8 bytes.
fn decode_strings(
    path: &Path,
    buf: &[u8],
    n: usize,
    be: bool,
    at: u64,
    out: &mut Vec<String>,
) -> Result<(), RecordingError> {
    let bad = || malformed(path, format!("byte {at}: string data shorter than its offsets say"));
    let offsets = buf.get(..n.checked_mul(4).ok_or_else(bad)?).ok_or_else(bad)?;
    let text = &buf[offsets.len()..];
    let mut start = 0usize;
    for c in offsets.chunks_exact(4) {
        let a = [c[0], c[1], c[2], c[3]];
        let end = (if be { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) }) as usize;
        let s = text.get(start..end).ok_or_else(bad)?;
        out.push(String::from_utf8_lossy(s).into_owned());
        start = end;
    }
    Ok(())
}

/// Read `len` bytes at `off`, which must lie inside the segment.
fn read_at(
    path: &Path,
    file: &mut File,
    seg: &Segment,
    off: u64,
    len: u64,
    buf: &mut Vec<u8>,
) -> Result<(), RecordingError> {
    let end = off.checked_add(len).filter(|&e| e <= seg.next_pos);
    if end.is_none() {
        return Err(malformed(path, format!("byte {off}: {len} bytes of raw data run past their segment's end")));
    }
    // read_to_end into a cleared buffer: no zero-filling before the read.
    buf.clear();
    // The length is inside the segment, which is inside the file: a bounded allocation.
    buf.reserve_exact(len as usize);
    file.seek(SeekFrom::Start(off)).map_err(|e| io_err(path, e))?;
    let got = file.by_ref().take(len).read_to_end(buf).map_err(|e| io_err(path, e))?;
    if got as u64 != len {
        return Err(malformed(path, format!("byte {off}: the file ends inside raw data ({got} of {len} bytes)")));
    }
    Ok(())
}

/// Read `n` little-endian f64 at `off` (inside the segment) onto the end of `out`, on a
/// little-endian machine.
fn read_f64_into(
    path: &Path,
    file: &mut File,
    seg: &Segment,
    off: u64,
    n: u64,
    out: &mut Vec<f64>,
) -> Result<(), RecordingError> {
    let len = n.checked_mul(8).filter(|l| off.checked_add(*l).is_some_and(|e| e <= seg.next_pos));
    let Some(len) = len else {
        return Err(malformed(path, format!("byte {off}: {n} values run past their segment's end")));
    };
    let start = out.len();
    // The length is inside the segment, which is inside the file: a bounded allocation.
    out.reserve_exact(n as usize);
    #[cfg(unix)]
    {
        // Straight into the vector's spare room: no zero-filling pass first (memory the
        // allocator hands back from an earlier recording is not zero, and filling it cost as
        // much as reading the file).
        use std::os::unix::io::AsRawFd;
        let fd = file.as_raw_fd();
        let dst = out.spare_capacity_mut().as_mut_ptr().cast::<u8>();
        let mut done = 0u64;
        while done < len {
            let at = libc::off_t::try_from(off + done)
                .map_err(|_| malformed(path, format!("byte {off}: raw data offset out of range")))?;
            let want = usize::try_from(len - done).unwrap_or(usize::MAX);
            // SAFETY: `dst` points to `n * 8 = len` bytes of spare capacity (reserved above);
            // pread writes at most `want = len - done` bytes from `dst + done`, inside it.
            let got = unsafe { libc::pread(fd, dst.add(done as usize).cast(), want, at) };
            if got < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::Interrupted {
                    continue;
                }
                return Err(io_err(path, e));
            }
            if got == 0 {
                // As `read_exact` says it (the path before this one).
                return Err(io_err(path, std::io::ErrorKind::UnexpectedEof.into()));
            }
            done += got as u64;
        }
        // SAFETY: all `n` values' bytes were written above, and every bit pattern is an f64.
        unsafe { out.set_len(start + n as usize) };
        Ok(())
    }
    #[cfg(not(unix))]
    {
        out.resize(start + n as usize, 0.0);
        file.seek(SeekFrom::Start(off)).map_err(|e| io_err(path, e))?;
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut out[start..]);
        debug_assert_eq!(bytes.len() as u64, len);
        file.read_exact(bytes).map_err(|e| io_err(path, e))
    }
}

/// Read object `k`'s raw values from every segment.
pub(super) fn read_object(path: &Path, file: &mut File, idx: &Index, k: usize) -> Result<Raw, RecordingError> {
    let obj = &idx.objects[k];
    let dtype = obj.dtype;
    let label = obj.parts.join("/");
    let mut numbers = Vec::new();
    let mut stamps = Vec::new();
    let mut strings = Vec::new();
    let mut scalers: Vec<(u32, Vec<f64>)> = Vec::new();
    match dtype {
        Some(0x08_000C) | Some(0x10_000D) => {
            return Err(malformed(path, format!("channel {label}: complex data is not a number")));
        }
        Some(t) if t != DT_DAQMX_RAW && t != DT_STRING && t != 0 && itemsize(t).is_none() => {
            return Err(malformed(path, format!("channel {label}: unsupported data {}", dtype_name(t))));
        }
        _ => {}
    }
    if obj.len > 0 && dtype != Some(DT_STRING) && dtype != Some(DT_DAQMX_RAW) {
        // The index counted these values inside the file, so this allocation is bounded by it.
        numbers.reserve(obj.len as usize);
    }
    let mut buf = Vec::new();
    for seg in &idx.segments {
        if seg.num_chunks == 0 {
            continue;
        }
        // `pos`: this channel's position among the segment's data objects.
        let Some(pos) = seg.data_objects().position(|o| o.obj == k) else { continue };
        let Some(me) = seg.data_objects().nth(pos) else { continue };
        if me.dtype() != dtype {
            return Err(malformed(path, format!("byte {}: channel {label} changes data type", seg.pos)));
        }
        match seg.layout {
            Layout::Contiguous => {
                for c in 0..seg.num_chunks {
                    let mut off = seg.data_pos + c * seg.chunk_size;
                    for (j, o) in seg.data_objects().enumerate().take(pos) {
                        let RawIndex::Plain { dtype, count, size } = o.raw else { continue };
                        let n = seg.values_in_chunk(j, c);
                        off += if n == count {
                            size
                        } else {
                            match itemsize(dtype) {
                                Some(s) => s * n,
                                None => {
                                    return Err(malformed(
                                        path,
                                        format!("byte {}: cannot skip string data in a truncated segment", seg.pos),
                                    ))
                                }
                            }
                        };
                    }
                    let n = seg.values_in_chunk(pos, c);
                    let RawIndex::Plain { dtype, count, size } = me.raw else { continue };
                    if dtype == DT_STRING {
                        if n == 0 {
                            // npTDMS reads no strings from a partial last chunk.
                            continue;
                        }
                        if n != count {
                            return Err(malformed(
                                path,
                                format!("byte {}: channel {label}: string data in a truncated chunk", seg.pos),
                            ));
                        }
                        read_at(path, file, seg, off, size, &mut buf)?;
                        decode_strings(path, &buf, n as usize, seg.big_endian, off, &mut strings)?;
                    } else if dtype == DT_DOUBLE && !seg.big_endian && cfg!(target_endian = "little") {
                        // The common case (f64, little-endian, contiguous): straight into the
                        // output, no byte buffer and no decoding pass.
                        read_f64_into(path, file, seg, off, n, &mut numbers)?;
                    } else if let Some(s) = itemsize(dtype) {
                        read_at(path, file, seg, off, s * n, &mut buf)?;
                        if dtype == DT_TIMESTAMP {
                            decode_timestamps(&buf, 16, 0, seg.big_endian, &mut stamps);
                        } else {
                            decode(&buf, s as usize, 0, dtype, seg.big_endian, &mut numbers);
                        }
                    }
                }
            }
            Layout::Interleaved => {
                let cols: Vec<u64> = seg.data_objects().map(|o| o.dtype().and_then(itemsize).unwrap_or(0)).collect();
                let width: u64 = cols.iter().sum();
                let before: u64 = cols.iter().take(pos).sum();
                let rows =
                    (me.count().saturating_mul(seg.num_chunks)).min((seg.next_pos - seg.data_pos) / width.max(1));
                let Some(t) = dtype else { continue };
                read_at(path, file, seg, seg.data_pos, rows * width, &mut buf)?;
                if t == DT_TIMESTAMP {
                    decode_timestamps(&buf, width as usize, before as usize, seg.big_endian, &mut stamps);
                } else {
                    decode(&buf, width as usize, before as usize, t, seg.big_endian, &mut numbers);
                }
            }
            Layout::Daqmx => {
                let data: Vec<_> = seg.data_objects().collect();
                let dims = daqmx::buffers(&data).map_err(|e| malformed(path, format!("byte {}: {e}", seg.pos)))?;
                let RawIndex::Daqmx(d) = &me.raw else { continue };
                for c in 0..seg.num_chunks {
                    let mut start = seg.data_pos + c * seg.chunk_size;
                    for (b, &(rows, width)) in dims.iter().enumerate() {
                        let avail = seg.next_pos.saturating_sub(start);
                        let n = rows.min(avail.checked_div(width).unwrap_or(0));
                        let mine: Vec<_> = d.scalers.iter().filter(|s| s.buffer as usize == b).collect();
                        if !mine.is_empty() && n > 0 {
                            read_at(path, file, seg, start, n * width, &mut buf)?;
                            for s in mine {
                                let at = s.byte_offset as usize;
                                if s.dtype == DT_TIMESTAMP {
                                    decode_timestamps(&buf, width as usize, at, seg.big_endian, &mut stamps);
                                    continue;
                                }
                                let mut v = Vec::with_capacity(n as usize);
                                decode(&buf, width as usize, at, s.dtype, seg.big_endian, &mut v);
                                if let Some(bit) = s.bit {
                                    // A digital line: one bit of the sample.
                                    v.iter_mut().for_each(|x| *x = (((*x as u64) >> bit) & 1) as f64);
                                }
                                if d.dtype == DT_DAQMX_RAW {
                                    match scalers.iter_mut().find(|(id, _)| *id == s.scale_id) {
                                        Some((_, dst)) => dst.extend(v),
                                        None => scalers.push((s.scale_id, v)),
                                    }
                                } else {
                                    numbers.extend(v);
                                }
                            }
                        }
                        start += rows * width;
                    }
                }
            }
        }
    }
    Ok(match dtype {
        Some(DT_STRING) => Raw::Strings(strings),
        Some(DT_TIMESTAMP) => Raw::Timestamps(stamps),
        Some(DT_DAQMX_RAW) => Raw::Scalers(scalers),
        _ => Raw::Numbers(numbers),
    })
}
