//! LabVIEW Measurement `.lvm` text files (issue 9; NI's "Specification for the LabVIEW
//! Measurement File (.lvm)"), read into the same table as a CSV recording.
//!
//! Layout: the first line is `LabVIEW Measurement`; a file header of key/value lines
//! (`Separator` `Tab` or `Comma`, `Decimal_Separator` `.` or `,`, `X_Columns` `No`/`One`/`Multi`)
//! ends at `***End_of_Header***`. Each segment has its own header (`Channels`, `Samples`, `Date`,
//! `Time`, `X0`, `Delta_X`, ... ending at `***End_of_Header***`), a line of column names
//! (`X_Value`, the channels, `Comment`) and data rows; segments are separated by a blank line.
//!
//! Columns: the first `X_Value` column is the time `t_s` unless the file has a `t_s` column or
//! the channel map names another; further `X_Value` columns (`X_Columns` `Multi`) are called
//! `X_Value_2`, `X_Value_3`, ...; the `Comment` column and any text after the named columns are
//! ignored. Names that are not UTF-8 are read as Latin-1 (LabVIEW writes the Windows code page).
//! Where a row's `X_Value` is empty (`X_Columns` `No`), its time is `X0 + i * Delta_X` of the
//! segment's first channel, plus the segment's start (its `Date` and `Time`) after the first
//! segment's. Every segment must have the first one's columns. Rows after a blank line without a
//! segment header (`Multi_Headings No`) continue the segment before, on its clock.
//!
//! The file is rewritten line for line to plain CSV (header lines left blank) and parsed by the
//! CSV reader's parser, so errors name the file's own lines.

use std::path::Path;

use super::channel_map::ChannelMap;
use super::num::{parse_f64, push_f64};
use super::table::Table;
use super::RecordingError;

const END: &[u8] = b"***End_of_Header***";

/// Whether the text is a LabVIEW Measurement file (its first characters say so).
pub(crate) fn is_lvm(bytes: &[u8]) -> bool {
    bytes.starts_with(b"LabVIEW Measurement")
}

fn trim(s: &[u8]) -> &[u8] {
    s.trim_ascii()
}

/// A segment's clock for rows without an `X_Value`.
#[derive(Default, Clone, Copy)]
struct Clock {
    x0: f64,
    dx: f64,
    /// The segment's start after the first segment's, s.
    start: f64,
    /// Rows of this segment so far.
    i: usize,
}

enum State {
    FileHeader,
    SegmentHeader,
    Names,
    Data,
}

/// Parse an LVM file (see the module docs).
pub(crate) fn parse(bytes: &[u8], map: &ChannelMap, path: &Path) -> Result<Table, RecordingError> {
    let bad = |line: usize, what: String| RecordingError::Malformed {
        path: path.to_path_buf(),
        what: format!("line {line}: {what}"),
    };
    let mut sep = b'\t';
    let mut decimal_comma = false;
    let mut state = State::FileHeader;
    let mut names: Option<(Vec<String>, usize)> = None;
    let mut ncols = 0;
    let mut clock = Clock::default();
    let mut seg_date: Option<String> = None;
    let mut seg_time: Option<String> = None;
    let mut first_ns: Option<i64> = None;
    let mut out = Vec::with_capacity(bytes.len());
    let mut buf = ryu::Buffer::new();
    let mut start = 0;
    let mut no = 0;
    let number = |f: &[u8], dc: bool| -> Option<f64> {
        let f = trim(f);
        if dc {
            let t: Vec<u8> = f.iter().map(|&b| if b == b',' { b'.' } else { b }).collect();
            parse_f64(&t)
        } else {
            parse_f64(f)
        }
    };
    while start < bytes.len() {
        no += 1;
        let end = memchr::memchr(b'\n', bytes.get(start..).unwrap_or_default()).map_or(bytes.len(), |k| start + k);
        let raw = bytes.get(start..end).unwrap_or_default();
        let line = raw.strip_suffix(b"\r").unwrap_or(raw);
        let fields: Vec<&[u8]> = line.split(|&b| b == sep).collect();
        let key = fields.first().map_or(&b""[..], |f| trim(f));
        let blank = fields.iter().all(|f| trim(f).is_empty());
        // A data row where a segment header would start (`Multi_Headings No`: later segments
        // have no header): the data goes on, on the same clock.
        let numeric_key = key.is_empty() || number(key, decimal_comma).is_some();
        if matches!(state, State::SegmentHeader) && names.is_some() && !blank && key != END && numeric_key {
            state = State::Data;
        }
        match state {
            State::FileHeader => {
                // Key and value up to the first tab or comma: the separator is not known yet.
                let k = line.iter().position(|&b| b == b'\t' || b == b',').unwrap_or(line.len());
                let key = trim(line.get(..k).unwrap_or_default());
                let rest = line.get(k + 1..).unwrap_or_default();
                let value = trim(rest.strip_suffix(b"\t").unwrap_or(rest));
                match key {
                    b"Separator" => {
                        sep = match value {
                            b"Tab" => b'\t',
                            b"Comma" => b',',
                            v => return Err(bad(no, format!("Separator {:?}: expected Tab or Comma", lossy(v)))),
                        }
                    }
                    b"Decimal_Separator" => {
                        decimal_comma = match value {
                            b"." => false,
                            b"," => true,
                            v => return Err(bad(no, format!("Decimal_Separator {:?}: expected . or ,", lossy(v)))),
                        }
                    }
                    _ => {}
                }
                if key == END {
                    state = State::SegmentHeader;
                }
            }
            State::SegmentHeader => {
                let value = fields.get(1).map(|f| lossy(trim(f)));
                match key {
                    b"X0" => clock.x0 = fields.get(1).and_then(|f| number(f, decimal_comma)).unwrap_or(0.0),
                    b"Delta_X" => clock.dx = fields.get(1).and_then(|f| number(f, decimal_comma)).unwrap_or(f64::NAN),
                    b"Date" => seg_date = value,
                    b"Time" => seg_time = value,
                    _ => {}
                }
                if key == END {
                    clock.i = 0;
                    clock.start = 0.0;
                    if let (Some(d), Some(t)) = (&seg_date, &seg_time) {
                        let stamp = format!("{d}T{t}");
                        if let Some(ns) = super::csv_file::parse_iso_ns(stamp.as_bytes()) {
                            let first = *first_ns.get_or_insert(ns);
                            clock.start = ns.saturating_sub(first) as f64 / 1e9;
                        }
                    }
                    state = State::Names;
                }
            }
            State::Names if blank => {}
            State::Names => {
                let mut these: Vec<String> = fields.iter().map(|f| super::csv_file::text_of(trim(f))).collect();
                if these.last().is_some_and(|n| n == "Comment") {
                    these.pop();
                }
                while these.last().is_some_and(|n| n.is_empty()) {
                    these.pop();
                }
                let mut x = 0;
                for n in these.iter_mut() {
                    if n == "X_Value" {
                        x += 1;
                        if x > 1 {
                            *n = format!("X_Value_{x}");
                        }
                    }
                }
                let t_renamed = map.file_name(super::names::T) != super::names::T;
                if !t_renamed && !these.iter().any(|n| n == super::names::T) {
                    if let Some(n) = these.iter_mut().find(|n| *n == "X_Value") {
                        *n = super::names::T.to_string();
                    }
                }
                match &names {
                    None => {
                        ncols = these.len();
                        names = Some((these, no));
                    }
                    Some((first, at)) if *first != these => {
                        return Err(bad(no, format!("segment columns differ from the first segment's (line {at})")))
                    }
                    Some(_) => {}
                }
                state = State::Data;
            }
            State::Data => {
                if blank {
                    // End of the segment; the next one starts with its header.
                    state = State::SegmentHeader;
                } else if !numeric_key {
                    state = State::SegmentHeader;
                    if key == END {
                        return Err(bad(no, "***End_of_Header*** without a segment header".into()));
                    }
                } else {
                    for (j, f) in fields.iter().take(ncols).enumerate() {
                        if j > 0 {
                            out.push(b',');
                        }
                        if j == 0 && trim(f).is_empty() {
                            let t = clock.start + clock.x0 + clock.i as f64 * clock.dx;
                            push_f64(&mut out, &mut buf, t);
                        } else {
                            out.extend(f.iter().map(|&b| match b {
                                b',' if decimal_comma => b'.',
                                b'.' if decimal_comma => b'?',
                                b => b,
                            }));
                        }
                    }
                    clock.i += 1;
                }
            }
        }
        out.push(b'\n');
        start = end + 1;
    }
    let Some((names, header_no)) = names else {
        return Err(bad(no, "no segment with column names (a LabVIEW Measurement file without data)".into()));
    };
    super::csv_file::parse_canonical(&out, bytes, names, header_no, (sep, decimal_comma), map, path)
}

fn lossy(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}
