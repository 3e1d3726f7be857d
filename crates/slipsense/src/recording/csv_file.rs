//! CSV and other delimited text recordings (INTERFACES.md, "Recording"; issue 9, "CSV and text
//! as DAQ software writes them"): column names, then one row per DAQ sample.
//!
//! Layout: [`sniff`] finds Excel's `sep=` line, skipped lines, `#` comments, a header block of
//! key/value lines, the column names, a units row, the delimiter (comma, semicolon, tab, `|`,
//! whitespace) and the decimal comma, unless [`CsvOptions`] (a channel map's `[csv]` table, or the
//! command line) sets them. UTF-8 with or without BOM, UTF-16 with BOM, LF, CRLF or CR line ends.
//! A LabVIEW `.lvm` file (first line `LabVIEW Measurement`) goes to [`super::lvm_file`].
//!
//! Reading: the data after the header is cut into line-aligned chunks that are parsed in
//! parallel (rayon), each field with the exact parser of [`super::num`], and the chunks are joined
//! in order. Dialects go around that parser, not through a slower one: another delimiter or the
//! decimal comma is one byte-for-byte translation of the data to comma and point; comment lines,
//! whitespace delimiters and ISO-8601 timestamps in the time column ([`time`]) are one rewrite of
//! each line to plain CSV. Comment lines among the data and a blank line followed by a text line
//! (the next section of an export, which ends the data) are looked for only when the first parse
//! fails, so a plain file pays for neither scan. Both keep every line where it was, so errors name the file's own line
//! (1-based, counting every line) and column. Columns are found by name through the
//! [`ChannelMap`]; other columns are ignored; an empty reference cell means the rig had no sample
//! on that row. A file with quoted fields goes through the `csv` crate (when the header has a
//! quote, or the fast path fails on data that has one), with the same rules.
//!
//! Writing: rows are formatted in parallel chunks with `ryu` (shortest round-trip), so a value
//! read back is bit-equal to the value written; the file is written atomically.

mod dialect;
mod sniff;
mod time;

use std::borrow::Cow;
use std::path::Path;

use rayon::prelude::*;

pub use dialect::{options_from_toml, CsvOptions, CsvOverrides, Decimal, Delimiter, HeaderRow, MAX_SKIP};
pub(super) use sniff::text_of;
use sniff::{Delim, Plan};
pub(super) use time::parse_iso_ns;

use super::channel_map::ChannelMap;
use super::num::{parse_f64, push_f64};
use super::table::{nullable, slot_name, Table, AZ, T};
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
    Number { column: String, field: usize, text: String },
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
    fn new(header: Vec<String>, map: &ChannelMap, path: &Path, line: usize) -> Result<Layout, RecordingError> {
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
                                "line {line}: columns {} and {} are both channel {}",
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
                            field: j,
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

/// Read a CSV (or other delimited text, or LabVIEW `.lvm`) recording.
pub(crate) fn read(path: &Path, map: &ChannelMap) -> Result<Table, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
    parse(&bytes, map, path)
}

/// The text as UTF-8 with `\n` line ends somewhere: a UTF-8 BOM dropped, UTF-16 (with BOM)
/// transcoded, and old Mac CR-only line ends turned into LF.
fn decode(bytes: &[u8]) -> Cow<'_, [u8]> {
    let utf16 = |be: bool, rest: &[u8]| {
        let units = rest.chunks_exact(2).map(|c| {
            if be {
                u16::from_be_bytes([c[0], c[1]])
            } else {
                u16::from_le_bytes([c[0], c[1]])
            }
        });
        let s: String = char::decode_utf16(units).map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER)).collect();
        s.into_bytes()
    };
    let text: Cow<'_, [u8]> = match bytes {
        [0xEF, 0xBB, 0xBF, rest @ ..] => Cow::Borrowed(rest),
        [0xFF, 0xFE, rest @ ..] => Cow::Owned(utf16(false, rest)),
        [0xFE, 0xFF, rest @ ..] => Cow::Owned(utf16(true, rest)),
        _ => Cow::Borrowed(bytes),
    };
    if memchr::memchr(b'\n', &text).is_none() && memchr::memchr(b'\r', &text).is_some() {
        return Cow::Owned(text.iter().map(|&b| if b == b'\r' { b'\n' } else { b }).collect());
    }
    text
}

/// Parse delimited text (see the module docs), with the map's [`CsvOptions`].
pub(crate) fn parse(bytes: &[u8], map: &ChannelMap, path: &Path) -> Result<Table, RecordingError> {
    let bytes = decode(bytes);
    let bytes: &[u8] = &bytes;
    if super::lvm_file::is_lvm(bytes) {
        return super::lvm_file::parse(bytes, map, path);
    }
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(RecordingError::Empty { path: path.to_path_buf() });
    }
    let opts = map.csv();
    let plan = sniff::sniff(bytes, opts, map);
    let header_no = plan.header.map_or(0, |h| h.no);
    if plan.names.len() > sniff::MAX_COLUMNS {
        return Err(RecordingError::Malformed {
            path: path.to_path_buf(),
            what: format!(
                "line {}: more than {} columns with delimiter `{}`",
                plan.header.map_or(plan.data_line, |h| h.no),
                sniff::MAX_COLUMNS,
                plan.delim.describe()
            ),
        });
    }
    let layout = Layout::new(plan.names.clone(), map, path, header_no)?;
    check_layout(&plan, &layout, map, bytes, path)?;
    parse_body(bytes, &plan, &layout, opts.comment, path)
}

/// Parse the data after the header with the plan's dialect (used by the LVM reader too).
fn parse_body(
    bytes: &[u8],
    plan: &Plan,
    layout: &Layout,
    comment: Option<u8>,
    path: &Path,
) -> Result<Table, RecordingError> {
    let data = bytes.get(plan.data_start..).unwrap_or_default();
    let text = |l: &sniff::Line| bytes.get(l.start..l.end).unwrap_or_default();
    // A time column of ISO-8601 timestamps (judged on the first data line).
    let t_col = layout.slots.iter().position(|s| *s == Some(T));
    let stamps = match (t_col, plan.first_data) {
        (Some(j), Some(l)) => {
            sniff::split(text(&l), plan.delim).get(j).is_some_and(|f| time::parse_iso_ns(sniff::clean(f)).is_some())
        }
        _ => false,
    };
    let dialect = Dialect { delim: plan.delim, decimal_comma: plan.decimal_comma, stamps: t_col.filter(|_| stamps) };
    let header_quoted = plan.header.is_some_and(|h| memchr::memchr(b'"', text(&h)).is_some());
    if header_quoted {
        let data = data.get(..data_end(data)).unwrap_or(data);
        return parse_quoted(data, plan.data_line, layout, &dialect, comment, path);
    }
    // Plain CSV goes straight to the parser; another dialect is translated or rewritten first.
    // Comment lines and a later section are looked for only when that fails, so a plain file
    // pays for neither scan.
    let attempt = |data: &[u8], comments: bool| -> Result<Vec<Vec<f64>>, (ChunkError, bool)> {
        let owned: Option<Vec<u8>> = if dialect.stamps.is_some() || comments || plan.delim == Delim::Blanks {
            Some(rewrite(data, &dialect, comment))
        } else if plan.delim != Delim::Byte(b',') || plan.decimal_comma {
            Some(translate(data, &dialect))
        } else {
            None
        };
        parse_rows(owned.as_deref().unwrap_or(data), layout).map_err(|e| (e, owned.is_some()))
    };
    let (mut e, mut owned) = match attempt(data, false) {
        Ok(cols) => return Ok(to_table(layout, cols)),
        Err(x) => x,
    };
    let whole = data.len();
    let data = data.get(..data_end(data)).unwrap_or(data);
    let comments = comment.is_some_and(|c| memchr::memchr(c, data).is_some());
    if comments || data.len() < whole {
        match attempt(data, comments) {
            Ok(cols) => return Ok(to_table(layout, cols)),
            Err(x) => (e, owned) = x,
        }
    }
    if memchr::memchr(b'"', data).is_some() && plan.delim != Delim::Blanks {
        return parse_quoted(data, plan.data_line, layout, &dialect, comment, path);
    }
    let e = match (owned, e) {
        // The message quotes the file's own text, not the translated one.
        (true, ChunkError { line, row, kind: ErrKind::Number { column, field, .. } }) => {
            let text = original_field(data, line, field, plan.delim);
            ChunkError { line, row, kind: ErrKind::Number { column, field, text } }
        }
        (_, e) => e,
    };
    Err(chunk_error(e, plan.data_line, 0, path, &dialect))
}

/// Parse `buf`, plain CSV (comma, point) laid out line for line as the file `original` (other
/// lines blank), whose data columns are `names` (from line `header_no`), as the LVM reader
/// rewrites a file. `delim` and `decimal_comma` are the file's own, for messages.
pub(super) fn parse_canonical(
    buf: &[u8],
    original: &[u8],
    names: Vec<String>,
    header_no: usize,
    (delim, decimal_comma): (u8, bool),
    map: &ChannelMap,
    path: &Path,
) -> Result<Table, RecordingError> {
    let layout = Layout::new(names, map, path, header_no)?;
    let dialect = Dialect { delim: Delim::Byte(delim), decimal_comma, stamps: None };
    if !timed(&layout, map) {
        return Err(RecordingError::Malformed {
            path: path.to_path_buf(),
            what: format!("line {header_no}: no column is channel t_s ({})", layout.names.join(", ")),
        });
    }
    match parse_rows(buf, &layout) {
        Ok(cols) => Ok(to_table(&layout, cols)),
        Err(e) => {
            let e = match e {
                ChunkError { line, row, kind: ErrKind::Number { column, field, .. } } => {
                    let text = original_field(original, line, field, dialect.delim);
                    ChunkError { line, row, kind: ErrKind::Number { column, field, text } }
                }
                e => e,
            };
            Err(chunk_error(e, 1, 0, path, &dialect))
        }
    }
}

/// Where the data ends: at a blank line followed by a line that starts with a letter, the next
/// section of an export (MTS writes its end-of-test block so); else at the end of the file. A
/// data line starts with a digit, sign, point, quote, blank or delimiter.
fn data_end(data: &[u8]) -> usize {
    let mut end = data.len();
    for pat in [&b"\n\n"[..], b"\n\r\n"] {
        for k in memchr::memmem::find_iter(data, pat) {
            if k >= end {
                break;
            }
            let rest = data.get(k + pat.len()..).unwrap_or_default();
            if rest.iter().find(|b| !b.is_ascii_whitespace()).is_some_and(|b| b.is_ascii_alphabetic()) {
                end = k + 1;
                break;
            }
        }
    }
    end
}

/// How the data is written, as the body parsers need it.
struct Dialect {
    delim: Delim,
    decimal_comma: bool,
    /// The time column, when it holds ISO-8601 timestamps.
    stamps: Option<usize>,
}

/// Whether the columns give a time base: a `t_s` column, or an `az_g` column and the map's rate
/// (a file without a time channel, `t_i = i / rate`).
fn timed(layout: &Layout, map: &ChannelMap) -> bool {
    layout.slots.contains(&Some(T)) || (map.rate_hz().is_some() && layout.slots.contains(&Some(AZ)))
}

/// The layout error a wrong delimiter gives, said as such: no time column, or one column read
/// from a header that holds another candidate delimiter.
fn check_layout(
    plan: &Plan,
    layout: &Layout,
    map: &ChannelMap,
    bytes: &[u8],
    path: &Path,
) -> Result<(), RecordingError> {
    // az_g found means the delimiter is right: a missing time is then the recording's
    // `MissingChannel` (with its way out), not a layout error
    let has_time = timed(layout, map) || layout.slots.contains(&Some(AZ));
    let header = plan.header.map(|h| (h.no, bytes.get(h.start..h.end).unwrap_or_default()));
    let hint = header.and_then(|(_, h)| delimiter_hint(h, plan.delim, layout.names.len()));
    if has_time && (hint.is_none() || layout.names.len() > 1) {
        return Ok(());
    }
    let d = plan.delim.describe();
    let what = match (header, hint) {
        (Some((no, _)), Some(hint)) => format!("line {no}: {hint} (no column is channel t_s)"),
        (Some((no, _)), None) => {
            let shown: Vec<&str> = layout.names.iter().take(8).map(String::as_str).collect();
            let more = if layout.names.len() > 8 { ", ..." } else { "" };
            format!(
                "line {no}: no column is channel t_s among the {} columns read with delimiter `{d}` ({}{more}); \
                 name the time column in the channel map's [channels], set [csv] header_row, or give the rate \
                 of a file without time (--rate HZ, or [time] rate_hz)",
                layout.names.len(),
                shown.join(", ")
            )
        }
        (None, _) => format!(
            "line {}: no header row (the first line is data, {} columns with delimiter `{d}`); name the columns \
             1, 2, ... in the channel map's [channels] (e.g. t_s = \"1\"), or set [csv] header_row",
            plan.data_line,
            layout.names.len()
        ),
    };
    Err(RecordingError::Malformed { path: path.to_path_buf(), what })
}

/// "read 1 column from a header with 6 semicolons: delimiter `;`?" when the header holds another
/// candidate delimiter more often than it was split into columns.
fn delimiter_hint(header: &[u8], used: Delim, ncols: usize) -> Option<String> {
    let names = [(b',', "comma"), (b';', "semicolon"), (b'\t', "tab"), (b'|', "pipe")];
    let (b, name, n) = names
        .iter()
        .filter(|(b, _)| Delim::Byte(*b) != used)
        .map(|&(b, name)| (b, name, memchr::memchr_iter(b, header).count()))
        .max_by_key(|x| x.2)?;
    if n < ncols || n == 0 {
        return None;
    }
    let cols = if ncols == 1 { "1 column".to_string() } else { format!("{ncols} columns") };
    let plural = if n == 1 { "" } else { "s" };
    Some(format!("read {cols} from a header with {n} {name}{plural}: delimiter `{}`?", Delim::Byte(b).describe()))
}

/// Field `field` of line `line` (0-based from `data`), as the file writes it, for messages.
fn original_field(data: &[u8], line: usize, field: usize, delim: Delim) -> String {
    let start =
        if line == 0 { 0 } else { memchr::memchr_iter(b'\n', data).nth(line - 1).map_or(data.len(), |k| k + 1) };
    let rest = data.get(start..).unwrap_or_default();
    let l = rest.get(..memchr::memchr(b'\n', rest).unwrap_or(rest.len())).unwrap_or_default();
    let f = sniff::split(l, delim).get(field).map(|f| sniff::clean(f)).unwrap_or_default();
    String::from_utf8_lossy(f).chars().take(40).collect()
}

/// The byte-for-byte translation to plain CSV: the delimiter becomes `,`, a decimal comma `.`;
/// a byte that cannot stay (a `,` when it is not the decimal, a `.` when `,` is) becomes `?`, so
/// its number fails to parse rather than read as something else.
fn translate(data: &[u8], d: &Dialect) -> Vec<u8> {
    let mut lut: [u8; 256] = std::array::from_fn(|b| b as u8);
    lut[b',' as usize] = if d.decimal_comma { b'.' } else { b'?' };
    if d.decimal_comma {
        lut[b'.' as usize] = b'?';
    }
    if let Delim::Byte(b) = d.delim {
        lut[b as usize] = b',';
    }
    let mut out = data.to_vec();
    out.par_chunks_mut(1 << 20).for_each(|c| c.iter_mut().for_each(|b| *b = lut[*b as usize]));
    out
}

/// The line-by-line rewrite to plain CSV: comment lines become blank, fields are split by the
/// delimiter (or blanks) and translated as by [`translate`], a timestamp in the time column
/// becomes seconds from the first. One line out per line in.
fn rewrite(data: &[u8], d: &Dialect, comment: Option<u8>) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len() + data.len() / 8);
    let mut buf = ryu::Buffer::new();
    let mut t0: Option<i64> = None;
    let mut start = 0;
    while start < data.len() {
        let end = memchr::memchr(b'\n', data.get(start..).unwrap_or_default()).map_or(data.len(), |k| start + k);
        let line = data.get(start..end).unwrap_or_default();
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let blank = line.iter().all(|b| b.is_ascii_whitespace());
        let commented = comment.is_some_and(|c| line.iter().find(|b| !b.is_ascii_whitespace()) == Some(&c));
        if !blank && !commented {
            for (j, f) in sniff::split(line, d.delim).iter().enumerate() {
                if j > 0 {
                    out.push(b',');
                }
                let stamp = (d.stamps == Some(j)).then(|| time::parse_iso_ns(sniff::clean(f))).flatten();
                match stamp {
                    Some(ns) => {
                        let t0 = *t0.get_or_insert(ns);
                        push_f64(&mut out, &mut buf, time::seconds_since(ns, t0));
                    }
                    None => out.extend(f.iter().map(|&b| match b {
                        b',' if d.decimal_comma => b'.',
                        b'.' if d.decimal_comma => b'?',
                        b',' => b'?',
                        b => b,
                    })),
                }
            }
        }
        if end < data.len() {
            out.push(b'\n');
        }
        start = end + 1;
    }
    out
}

/// Parse plain CSV rows (comma, point) into the layout's columns: line-aligned chunks in
/// parallel. A failure carries its line relative to `data` (0-based).
fn parse_rows(data: &[u8], layout: &Layout) -> Result<Vec<Vec<f64>>, ChunkError> {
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
        .map(|(chunk, mut out)| parse_chunk(layout, chunk, &mut out))
        .collect();
    let (mut line0, mut row0, mut cap0) = (0usize, 0usize, 0usize);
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
            Err(e) => return Err(ChunkError { line: line0 + e.line, row: row0 + e.row, kind: e.kind }),
        }
    }
    for col in table_cols.iter_mut() {
        col.truncate(row0);
    }
    Ok(table_cols)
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
                                    return Err(err(lines, rows, ErrKind::Number { column, field: j, text }));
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
                (Some(b'\r'), false) if matches!(chunk.get(pos + 1), None | Some(b'\n')) => {
                    // A CRLF line that ends early: too few fields, not a bad number.
                    return Err(err(lines, rows, ErrKind::Fields { found: j + 1, expected: nfields }));
                }
                (Some(b'\r'), _) => {
                    let column = layout.col_name(j);
                    let text = String::from_utf8_lossy(rest.get(..field_end(rest)).unwrap_or_default())
                        .chars()
                        .take(40)
                        .collect();
                    return Err(err(lines, rows, ErrKind::Number { column, field: j, text }));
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

/// The error of a failure at `e.line` lines below the data's first line, `line0` (1-based), and
/// `row0 + e.row` samples in.
fn chunk_error(e: ChunkError, line0: usize, row0: usize, path: &Path, d: &Dialect) -> RecordingError {
    let line = line0 + e.line;
    let path = path.to_path_buf();
    match e.kind {
        ErrKind::Fields { found, expected } => RecordingError::Malformed {
            path,
            what: format!(
                "line {line}: {found} fields, expected {expected} (truncated or garbled row; delimiter `{}`)",
                d.delim.describe()
            ),
        },
        ErrKind::Number { column, text, .. } => RecordingError::Malformed {
            path,
            what: format!(
                "line {line}, column {column}: \"{text}\" is not a number{}",
                if d.decimal_comma { " (decimal `,`)" } else { "" }
            ),
        },
        ErrKind::EmptyCell { column } => {
            RecordingError::Malformed { path, what: format!("line {line}, column {column}: empty cell") }
        }
        ErrKind::NonFinite { slot } => {
            RecordingError::NonFinite { path, channel: slot_name(slot).to_string(), index: row0 + e.row }
        }
    }
}

/// The slow path for files with quoted fields: the `csv` crate, one thread, on the data after
/// the header (whose first line is line `line0` of the file).
fn parse_quoted(
    data: &[u8],
    line0: usize,
    layout: &Layout,
    d: &Dialect,
    comment: Option<u8>,
    path: &Path,
) -> Result<Table, RecordingError> {
    let delimiter = match d.delim {
        Delim::Byte(b) => b,
        Delim::Blanks => b' ',
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .comment(comment)
        .from_reader(data);
    let mut cols: Vec<Vec<f64>> = (0..layout.present.len()).map(|_| Vec::new()).collect();
    let mut rec = csv::ByteRecord::new();
    let mut row = 0;
    let mut t0: Option<i64> = None;
    let mut buf = ryu::Buffer::new();
    // (byte offset, newlines before it) of the last record start.
    let mut seen = (0usize, 0usize);
    loop {
        let line = rdr.position().line() as usize;
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                return Err(RecordingError::Malformed {
                    path: path.to_path_buf(),
                    what: format!("line {}: {e}", line0 + line.saturating_sub(1)),
                })
            }
        }
        // The reader's own line count starts a record at the blank lines it skipped before it
        // (the off-by-one of issue 9): count the newlines up to the record's first byte.
        let mut b = rec.position().map_or(seen.0, |p| p.byte() as usize);
        while matches!(data.get(b), Some(b'\r' | b'\n')) {
            b += 1;
        }
        if b > seen.0 {
            seen.1 += memchr::memchr_iter(b'\n', data.get(seen.0..b).unwrap_or_default()).count();
            seen.0 = b;
        }
        let line = seen.1 + 1;
        if rec.len() == 1 && rec.get(0).is_some_and(|f| trim(f).is_empty()) {
            continue;
        }
        let fields: Vec<Cow<'_, [u8]>> = rec
            .iter()
            .enumerate()
            .map(|(j, f)| {
                if d.stamps == Some(j) {
                    if let Some(ns) = time::parse_iso_ns(trim(f)) {
                        let t0 = *t0.get_or_insert(ns);
                        let mut out = Vec::new();
                        push_f64(&mut out, &mut buf, time::seconds_since(ns, t0));
                        return Cow::Owned(out);
                    }
                }
                if d.decimal_comma {
                    Cow::Owned(
                        f.iter()
                            .map(|&b| match b {
                                b',' => b'.',
                                b'.' => b'?',
                                b => b,
                            })
                            .collect(),
                    )
                } else {
                    Cow::Borrowed(f)
                }
            })
            .collect();
        layout.record(fields.iter().map(|f| f.as_ref()), &mut cols).map_err(|kind| {
            let kind = match kind {
                ErrKind::Number { column, field, .. } => {
                    let text = String::from_utf8_lossy(rec.get(field).unwrap_or_default()).chars().take(40).collect();
                    ErrKind::Number { column, field, text }
                }
                k => k,
            };
            chunk_error(ChunkError { line: line.saturating_sub(1), row, kind }, line0, 0, path, d)
        })?;
        row += 1;
    }
    Ok(to_table(layout, cols))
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

/// The layout of delimited text that arrives line by line (`slipsense estimate -` reading a DAQ
/// pipe): sniffed once, as a file is ([`sniff`]), from the first lines, then applied to each
/// data line. The map's `[csv]` options (and their command-line overrides) apply as for a file.
#[derive(Debug, Clone)]
pub struct LineLayout {
    delim: Delim,
    decimal_comma: bool,
    comment: Option<u8>,
    names: Vec<String>,
    data_line: usize,
}

impl LineLayout {
    /// The layout of a stream whose first lines are `prefix` (complete lines only), or `None`
    /// while the sniff needs more: it waits for three data lines after the header, unless
    /// `at_end` (the stream ended, or the prefix reached the sniff's own line limit).
    pub fn sniff(prefix: &[u8], map: &ChannelMap, at_end: bool) -> Option<LineLayout> {
        let bytes = decode(prefix);
        let plan = sniff::sniff(&bytes, map.csv(), map);
        let data = bytes.get(plan.data_start..).unwrap_or_default();
        let comment = map.csv().comment;
        let data_lines =
            data.split(|b| *b == b'\n').filter(|l| !sniff::is_blank(l) && !sniff::is_comment(l, comment)).count();
        let full =
            at_end || bytes.len() >= sniff::SNIFF_BYTES || bytes.split(|b| *b == b'\n').count() > sniff::SNIFF_LINES;
        (full || (plan.first_data.is_some() && data_lines >= 3)).then_some(LineLayout {
            delim: plan.delim,
            decimal_comma: plan.decimal_comma,
            comment,
            names: plan.names,
            data_line: plan.data_line,
        })
    }

    /// The column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The 1-based number of the first data line (after the header and a units row).
    pub fn data_line(&self) -> usize {
        self.data_line
    }

    /// The delimiter, in words (for an error message).
    pub fn delimiter(&self) -> String {
        self.delim.describe()
    }

    /// Whether `line` holds no data (blank, or a comment).
    pub fn skips(&self, line: &[u8]) -> bool {
        sniff::is_blank(line) || sniff::is_comment(line, self.comment)
    }

    /// The fields of a data line, without blanks and quotes, each a number if it is one (with the
    /// layout's decimal separator), else `Err` with the field as text.
    pub fn fields(&self, line: &[u8]) -> Vec<Result<f64, String>> {
        sniff::split(line, self.delim)
            .into_iter()
            .map(|f| {
                let f = sniff::clean(f);
                let v = if self.decimal_comma {
                    let swapped: Vec<u8> = f.iter().map(|&b| if b == b',' { b'.' } else { b }).collect();
                    parse_f64(&swapped)
                } else {
                    parse_f64(f)
                };
                v.ok_or_else(|| sniff::text_of(f))
            })
            .collect()
    }
}
