//! CSV recordings (INTERFACES.md, "Recording"): a header row, then one row per DAQ sample.
//!
//! Reading: the whole file is read into memory, the data after the header is cut into line-aligned
//! chunks that are parsed in parallel (rayon), each field with the exact parser of
//! [`super::num`], and the chunks are joined in order. Columns are found by name through the
//! [`ChannelMap`]; other columns are ignored; an empty reference cell means the rig had no sample
//! on that row. A file with a `"` anywhere goes through the `csv` crate instead (quoted fields),
//! with the same rules (the quote scan runs only when the header has a quote or the fast path
//! fails). Errors name the line (1-based, the header is line 1) and the column.
//!
//! Writing: rows are formatted in parallel chunks with `ryu` (shortest round-trip), so a value
//! read back is bit-equal to the value written; the file is written atomically.

use std::path::Path;

use rayon::prelude::*;

use super::channel_map::ChannelMap;
use super::num::{parse_f64, push_f64};
use super::table::{nullable, slot_name, Table};
use super::{Recording, RecordingError};

/// Lines per parallel chunk when writing.
const WRITE_CHUNK_ROWS: usize = 32 * 1024;

/// A parse failure inside one chunk, with chunk-local line and row.
struct ChunkError {
    line: usize,
    row: usize,
    kind: ErrKind,
}

enum ErrKind {
    Fields { found: usize, expected: usize },
    Number { column: String, text: String },
    EmptyCell { column: String },
    NonFinite { slot: usize },
}

/// The header: which slot each file column fills.
struct Layout {
    /// Per file column: the canonical slot it fills, if any.
    slots: Vec<Option<usize>>,
    /// Per file column: its header text (for errors).
    names: Vec<String>,
    /// The slots present, in slot order.
    present: Vec<usize>,
    /// Per slot: position in `present`.
    pos: [Option<usize>; 9],
}

impl Layout {
    fn new(header: Vec<String>, map: &ChannelMap, path: &Path) -> Result<Layout, RecordingError> {
        let mut slots = Vec::with_capacity(header.len());
        let mut seen: [Option<usize>; 9] = [None; 9];
        for (j, h) in header.iter().enumerate() {
            let slot = map.slot(h);
            if let Some(s) = slot {
                if let Some(prev) = seen.get_mut(s) {
                    if let Some(first) = *prev {
                        return Err(RecordingError::Malformed {
                            path: path.to_path_buf(),
                            what: format!(
                                "line 1: columns {} and {} are both channel {}",
                                first + 1,
                                j + 1,
                                slot_name(s)
                            ),
                        });
                    }
                    *prev = Some(j);
                }
            }
            slots.push(slot);
        }
        let present: Vec<usize> = (0..9).filter(|&s| seen[s].is_some()).collect();
        let mut pos = [None; 9];
        for (k, &s) in present.iter().enumerate() {
            pos[s] = Some(k);
        }
        Ok(Layout { slots, names: header, present, pos })
    }

    /// Parse one record's fields into `cols`.
    #[inline]
    fn record<'a>(&self, fields: impl Iterator<Item = &'a [u8]>, cols: &mut [Vec<f64>]) -> Result<(), ErrKind> {
        let mut n = 0;
        for (j, field) in fields.enumerate() {
            n = j + 1;
            let Some(Some(slot)) = self.slots.get(j) else {
                continue;
            };
            let slot = *slot;
            let field = trim(field);
            let v = if field.is_empty() {
                if nullable(slot) {
                    f64::NAN
                } else {
                    return Err(ErrKind::EmptyCell { column: self.col_name(j) });
                }
            } else {
                match parse_f64(field) {
                    Some(v) if v.is_finite() => v,
                    Some(_) => return Err(ErrKind::NonFinite { slot }),
                    None => {
                        return Err(ErrKind::Number {
                            column: self.col_name(j),
                            text: String::from_utf8_lossy(field).chars().take(40).collect(),
                        })
                    }
                }
            };
            if let Some(Some(k)) = self.pos.get(slot) {
                if let Some(c) = cols.get_mut(*k) {
                    c.push(v);
                }
            }
        }
        if n != self.slots.len() {
            return Err(ErrKind::Fields { found: n, expected: self.slots.len() });
        }
        Ok(())
    }

    fn col_name(&self, j: usize) -> String {
        self.names.get(j).cloned().unwrap_or_default()
    }
}

#[inline]
fn trim(mut s: &[u8]) -> &[u8] {
    while let [b' ' | b'\t', rest @ ..] = s {
        s = rest;
    }
    while let [rest @ .., b' ' | b'\t' | b'\r'] = s {
        s = rest;
    }
    s
}

/// Read a CSV recording.
pub(crate) fn read(path: &Path, map: &ChannelMap) -> Result<Table, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
    parse(&bytes, map, path)
}

/// Parse CSV bytes (see the module docs).
pub(crate) fn parse(bytes: &[u8], map: &ChannelMap, path: &Path) -> Result<Table, RecordingError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(RecordingError::Empty { path: path.to_path_buf() });
    }
    let header_end = memchr::memchr(b'\n', bytes).unwrap_or(bytes.len());
    // Quotes: in the header, go to the csv crate at once; in the data, only when the fast path
    // fails (a quoted field breaks its field count or number), so clean files skip the scan.
    if memchr::memchr(b'"', bytes.get(..header_end).unwrap_or_default()).is_some() {
        return parse_quoted(bytes, map, path);
    }
    let header_line = bytes.get(..header_end).unwrap_or_default();
    let header: Vec<String> =
        header_line.split(|&b| b == b',').map(|f| String::from_utf8_lossy(trim(f)).into_owned()).collect();
    let layout = Layout::new(header, map, path)?;
    let data = bytes.get(header_end + 1..).unwrap_or_default();

    // Cut the data into line-aligned chunks.
    let n_chunks = (rayon::current_num_threads() * 4).max(1);
    let target = data.len() / n_chunks + 1;
    let mut bounds = vec![0usize];
    let mut start = 0;
    while start < data.len() {
        let mut end = (start + target).min(data.len());
        if end < data.len() {
            end = match memchr::memchr(b'\n', data.get(end..).unwrap_or_default()) {
                Some(k) => end + k + 1,
                None => data.len(),
            };
        }
        bounds.push(end);
        start = end;
    }
    let chunks: Vec<&[u8]> = bounds.windows(2).map(|w| data.get(w[0]..w[1]).unwrap_or_default()).collect();
    // Each chunk has at most as many rows as lines: size the columns once and let every chunk
    // write its rows in place (no per-chunk vectors, no copy to join them).
    let caps: Vec<usize> = chunks
        .par_iter()
        .map(|c| memchr::memchr_iter(b'\n', c).count() + usize::from(c.last().is_some_and(|&b| b != b'\n')))
        .collect();
    let total: usize = caps.iter().sum();
    let ncols = layout.present.len();
    let mut table_cols: Vec<Vec<f64>> = (0..ncols).map(|_| vec![0.0; total]).collect();
    let mut per_chunk: Vec<Vec<&mut [f64]>> = caps.iter().map(|_| Vec::with_capacity(ncols)).collect();
    for col in table_cols.iter_mut() {
        let mut rest: &mut [f64] = col;
        for (k, &cap) in caps.iter().enumerate() {
            let (head, tail) = rest.split_at_mut(cap.min(rest.len()));
            if let Some(v) = per_chunk.get_mut(k) {
                v.push(head);
            }
            rest = tail;
        }
    }
    let outs: Vec<Result<(usize, usize), ChunkError>> = chunks
        .par_iter()
        .zip(per_chunk.into_par_iter())
        .map(|(chunk, mut out)| parse_chunk(&layout, chunk, &mut out))
        .collect();
    let (mut line0, mut row0, mut cap0) = (2usize, 0usize, 0usize);
    for (out, &cap) in outs.into_iter().zip(&caps) {
        match out {
            Ok((lines, rows)) => {
                if row0 != cap0 {
                    // Blank lines before: move this chunk's rows down.
                    for col in table_cols.iter_mut() {
                        col.copy_within(cap0..cap0 + rows, row0);
                    }
                }
                line0 += lines;
                row0 += rows;
                cap0 += cap;
            }
            Err(e) => {
                if memchr::memchr(b'"', data).is_some() {
                    return parse_quoted(bytes, map, path);
                }
                return Err(chunk_error(e, line0, row0, path));
            }
        }
    }
    for col in table_cols.iter_mut() {
        col.truncate(row0);
    }
    Ok(to_table(&layout, table_cols))
}

/// Parse one line-aligned chunk in a single pass: each wanted field is parsed in place by
/// `fast_float2::parse_partial` (correctly rounded), which also finds its end; anything unusual
/// (spaces, an empty cell, a bad number) takes the slow path with the same rules as
/// [`Layout::record`]. Rows go to `cols[k][row]`; returns (lines, rows).
fn parse_chunk(layout: &Layout, chunk: &[u8], cols: &mut [&mut [f64]]) -> Result<(usize, usize), ChunkError> {
    // Per file column: (output column, slot) when the column is wanted.
    let targets: Vec<Option<(usize, usize)>> = layout
        .slots
        .iter()
        .map(|s| s.and_then(|slot| layout.pos.get(slot).copied().flatten().map(|k| (k, slot))))
        .collect();
    let nfields = targets.len();
    let (mut lines, mut rows, mut pos) = (0usize, 0usize, 0usize);
    let err = |lines: usize, rows: usize, kind: ErrKind| ChunkError { line: lines, row: rows, kind };
    let field_end = |rest: &[u8]| memchr::memchr2(b',', b'\n', rest).unwrap_or(rest.len());
    while pos < chunk.len() {
        // Blank lines are skipped (but counted).
        match chunk.get(pos..) {
            Some([b'\n', ..]) => {
                pos += 1;
                lines += 1;
                continue;
            }
            Some([b'\r', b'\n', ..]) | Some([b'\r']) => {
                pos += 2;
                lines += 1;
                continue;
            }
            _ => {}
        }
        for (j, target) in targets.iter().enumerate() {
            let rest = chunk.get(pos..).unwrap_or_default();
            if let Some(&(k, slot)) = target.as_ref() {
                let quick = match rest.first() {
                    // An empty cell (a reference channel between rig samples): no parse.
                    None | Some(b',' | b'\n' | b'\r') => None,
                    _ => match fast_float2::parse_partial::<f64, _>(rest) {
                        Ok((v, used))
                            if matches!(rest.get(used), None | Some(b',' | b'\n' | b'\r')) && v.is_finite() =>
                        {
                            Some((v, used))
                        }
                        _ => None,
                    },
                };
                let (v, used) = match quick {
                    Some(x) => x,
                    None => {
                        let end = field_end(rest);
                        let field = trim(rest.get(..end).unwrap_or_default());
                        let v = if field.is_empty() {
                            if nullable(slot) {
                                f64::NAN
                            } else {
                                let column = layout.col_name(j);
                                return Err(err(lines, rows, ErrKind::EmptyCell { column }));
                            }
                        } else {
                            match parse_f64(field) {
                                Some(v) if v.is_finite() => v,
                                Some(_) => return Err(err(lines, rows, ErrKind::NonFinite { slot })),
                                None => {
                                    let column = layout.col_name(j);
                                    let text = String::from_utf8_lossy(field).chars().take(40).collect();
                                    return Err(err(lines, rows, ErrKind::Number { column, text }));
                                }
                            }
                        };
                        (v, end)
                    }
                };
                if let Some(c) = cols.get_mut(k).and_then(|c| c.get_mut(rows)) {
                    *c = v;
                }
                pos += used;
            } else {
                pos += field_end(rest);
            }
            // The delimiter: a comma between fields, the end of the line after the last.
            let last = j + 1 == nfields;
            match (chunk.get(pos), last) {
                (Some(b','), false) => pos += 1,
                (Some(b'\n') | None, true) => pos += 1,
                (Some(b'\r'), true) if matches!(chunk.get(pos + 1), None | Some(b'\n')) => pos += 2,
                (Some(b'\r'), _) => {
                    let column = layout.col_name(j);
                    let text = String::from_utf8_lossy(rest.get(..field_end(rest)).unwrap_or_default())
                        .chars()
                        .take(40)
                        .collect();
                    return Err(err(lines, rows, ErrKind::Number { column, text }));
                }
                (_, _) => {
                    // Too few fields (end of line early) or too many (a comma after the last).
                    let line_end = memchr::memchr(b'\n', chunk.get(pos..).unwrap_or_default()).unwrap_or(0);
                    let extra = chunk.get(pos..pos + line_end).unwrap_or_default();
                    let found = if last { nfields + memchr::memchr_iter(b',', extra).count() } else { j + 1 };
                    return Err(err(lines, rows, ErrKind::Fields { found, expected: nfields }));
                }
            }
        }
        lines += 1;
        rows += 1;
    }
    Ok((lines, rows))
}

fn to_table(layout: &Layout, cols: Vec<Vec<f64>>) -> Table {
    let mut t = Table::default();
    for (&slot, col) in layout.present.iter().zip(cols) {
        if let Some(c) = t.cols.get_mut(slot) {
            *c = Some(col);
        }
    }
    t
}

fn chunk_error(e: ChunkError, line0: usize, row0: usize, path: &Path) -> RecordingError {
    let line = line0 + e.line;
    let path = path.to_path_buf();
    match e.kind {
        ErrKind::Fields { found, expected } => RecordingError::Malformed {
            path,
            what: format!("line {line}: {found} fields, expected {expected} (truncated or garbled row)"),
        },
        ErrKind::Number { column, text } => RecordingError::Malformed {
            path,
            what: format!("line {line}, column {column}: \"{text}\" is not a number"),
        },
        ErrKind::EmptyCell { column } => {
            RecordingError::Malformed { path, what: format!("line {line}, column {column}: empty cell") }
        }
        ErrKind::NonFinite { slot } => {
            RecordingError::NonFinite { path, channel: slot_name(slot).to_string(), index: row0 + e.row }
        }
    }
}

/// The slow path for files with quoted fields: the `csv` crate, one thread.
fn parse_quoted(bytes: &[u8], map: &ChannelMap, path: &Path) -> Result<Table, RecordingError> {
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(bytes);
    let header = rdr
        .byte_headers()
        .map_err(|e| RecordingError::Malformed { path: path.to_path_buf(), what: format!("line 1: {e}") })?
        .iter()
        .map(|f| String::from_utf8_lossy(trim(f)).into_owned())
        .collect();
    let layout = Layout::new(header, map, path)?;
    let mut cols: Vec<Vec<f64>> = (0..layout.present.len()).map(|_| Vec::new()).collect();
    let mut rec = csv::ByteRecord::new();
    let mut row = 0;
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(RecordingError::Malformed { path: path.to_path_buf(), what: e.to_string() }),
        }
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if rec.len() == 1 && rec.get(0).is_some_and(|f| trim(f).is_empty()) {
            continue;
        }
        layout
            .record(rec.iter(), &mut cols)
            .map_err(|kind| chunk_error(ChunkError { line: 0, row, kind }, line, 0, path))?;
        row += 1;
    }
    Ok(to_table(&layout, cols))
}

/// Write a recording as CSV (atomically). Reference samples must sit on DAQ times.
pub(crate) fn write(path: &Path, rec: &Recording) -> Result<(), RecordingError> {
    write_table(path, &Table::from_recording(rec, path)?)
}

/// Write the present columns of a one-table layout as CSV (atomically; NaN as an empty cell).
pub(crate) fn write_table(path: &Path, table: &Table) -> Result<(), RecordingError> {
    let cols = table.present();
    let n = table.len();
    let mut header: Vec<u8> = cols.iter().map(|&(s, _)| slot_name(s)).collect::<Vec<_>>().join(",").into_bytes();
    header.push(b'\n');
    let starts: Vec<usize> = (0..n).step_by(WRITE_CHUNK_ROWS).collect();
    let bodies: Vec<Vec<u8>> = starts
        .par_iter()
        .map(|&r0| {
            let r1 = (r0 + WRITE_CHUNK_ROWS).min(n);
            let mut out = Vec::with_capacity((r1 - r0) * cols.len() * 20);
            let mut buf = ryu::Buffer::new();
            for r in r0..r1 {
                for (k, &(_, c)) in cols.iter().enumerate() {
                    if k > 0 {
                        out.push(b',');
                    }
                    match c.get(r) {
                        Some(v) if !v.is_nan() => push_f64(&mut out, &mut buf, *v),
                        _ => {}
                    }
                }
                out.push(b'\n');
            }
            out
        })
        .collect();
    crate::util::write_atomic(path, |w| {
        w.write_all(&header)?;
        for b in &bodies {
            w.write_all(b)?;
        }
        Ok(())
    })
    .map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })
}
