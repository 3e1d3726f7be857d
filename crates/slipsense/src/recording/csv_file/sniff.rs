//! Finding the layout of a delimited text recording before the data is parsed (issue 9, "CSV and
//! text as DAQ software writes them"): Excel's `sep=` first line, skipped lines, `#` comments, a
//! header block of key/value lines, the column names, a units row, then the data.
//!
//! The sniff looks at the first [`SNIFF_LINES`] lines (at most [`SNIFF_BYTES`]) after the skipped
//! ones. For each (delimiter, decimal) pair still allowed by the options it finds the runs of
//! *data lines*: lines where more of the non-empty fields are numbers or ISO-8601 timestamps than
//! not, with one field count. The pair with the longest run wins, then the most fields, then the
//! most numbers, then the order comma,
//! semicolon, tab, `|`, whitespace (decimal point before comma). The data starts at the first run
//! of the winner's field count at least 3 lines long (or as long as the longest). The header is
//! the last text line above it, or the line above that when the line between is a units row
//! (`s,g,g` or `[s];[g]`) and the upper line names more channels of the map (or as many, and is
//! not itself unit-like).

use super::dialect::{CsvOptions, Decimal, Delimiter, HeaderRow};
use crate::recording::channel_map::ChannelMap;
use crate::recording::num::parse_f64;

/// Lines the sniff looks at.
pub(super) const SNIFF_LINES: usize = 256;
/// Bytes the sniff looks at.
pub(super) const SNIFF_BYTES: usize = 1 << 20;

/// The delimiter as read: one byte, or runs of blanks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Delim {
    Byte(u8),
    Blanks,
}

impl Delim {
    pub(super) fn describe(self) -> String {
        match self {
            Delim::Byte(b) => Delimiter::Byte(b).describe(),
            Delim::Blanks => Delimiter::Whitespace.describe(),
        }
    }
}

/// One line of the file: byte range without the line end, and its 1-based number.
#[derive(Debug, Clone, Copy)]
pub(super) struct Line {
    pub start: usize,
    pub end: usize,
    pub no: usize,
}

/// What the sniff found.
#[derive(Debug)]
pub(super) struct Plan {
    pub delim: Delim,
    pub decimal_comma: bool,
    /// The column names (`1`, `2`... without a header).
    pub names: Vec<String>,
    /// The header line, if any.
    pub header: Option<Line>,
    /// Byte offset where the data starts (after the header and units row).
    pub data_start: usize,
    /// Line number of the line at `data_start`.
    pub data_line: usize,
    /// The first data line seen by the sniff (for the timestamp check).
    pub first_data: Option<Line>,
}

/// The lines from byte `from` (numbered from `no`), at most `max_lines` and `max_bytes`; a line
/// cut by the byte limit is left out unless it is the file's last.
fn lines_from(bytes: &[u8], from: usize, no: usize, max_lines: usize, max_bytes: usize) -> Vec<Line> {
    let mut out = Vec::new();
    let mut pos = from;
    let limit = from.saturating_add(max_bytes).min(bytes.len());
    while pos < bytes.len() && out.len() < max_lines {
        let rest = bytes.get(pos..).unwrap_or_default();
        let (end, next) = match memchr::memchr(b'\n', rest) {
            Some(k) => (pos + k, pos + k + 1),
            None => (bytes.len(), bytes.len()),
        };
        if end > limit && end < bytes.len() && !out.is_empty() {
            break;
        }
        let mut e = end;
        if e > pos && bytes.get(e - 1) == Some(&b'\r') {
            e -= 1;
        }
        out.push(Line { start: pos, end: e, no: no + out.len() });
        pos = next;
    }
    out
}

/// Byte offset of the start of line `n` (1-based), or the end of the file.
fn line_offset(bytes: &[u8], n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    memchr::memchr_iter(b'\n', bytes).nth(n - 2).map_or(bytes.len(), |k| k + 1)
}

fn trim(mut s: &[u8]) -> &[u8] {
    while let [b' ' | b'\t' | b'\r', rest @ ..] = s {
        s = rest;
    }
    while let [rest @ .., b' ' | b'\t' | b'\r'] = s {
        s = rest;
    }
    s
}

/// A field without blanks and surrounding quotes.
pub(super) fn clean(field: &[u8]) -> &[u8] {
    let f = trim(field);
    match f {
        [b'"', inner @ .., b'"'] => trim(inner),
        _ => f,
    }
}

/// A name as text: UTF-8, or else Latin-1 (LabVIEW and Excel on Windows write the code page).
pub(in crate::recording) fn text_of(b: &[u8]) -> String {
    match std::str::from_utf8(b) {
        Ok(s) => s.to_string(),
        Err(_) => b.iter().map(|&c| c as char).collect(),
    }
}

/// The most columns a file may have (a bound on what a hostile header can make us allocate);
/// [`split`] stops one past it.
pub(super) const MAX_COLUMNS: usize = 65_536;

/// Split a line into fields: by `delim` outside double quotes, or by runs of blanks; at most
/// [`MAX_COLUMNS`]` + 1` of them.
pub(super) fn split(line: &[u8], delim: Delim) -> Vec<&[u8]> {
    match delim {
        Delim::Blanks => {
            line.split(|b| *b == b' ' || *b == b'\t').filter(|f| !f.is_empty()).take(MAX_COLUMNS + 1).collect()
        }
        Delim::Byte(d) => {
            let mut out = Vec::new();
            let (mut start, mut quoted) = (0, false);
            for (i, &b) in line.iter().enumerate() {
                if b == b'"' {
                    quoted = !quoted;
                } else if b == d && !quoted {
                    out.push(line.get(start..i).unwrap_or_default());
                    start = i + 1;
                    if out.len() > MAX_COLUMNS {
                        return out;
                    }
                }
            }
            out.push(line.get(start..).unwrap_or_default());
            out
        }
    }
}

/// Whether `field` (cleaned) is a number with this decimal separator.
pub(super) fn is_number(field: &[u8], decimal_comma: bool) -> bool {
    if field.len() > 64 {
        return false;
    }
    if decimal_comma {
        if field.contains(&b'.') {
            return false;
        }
        let mut buf = [0u8; 64];
        let Some(b) = buf.get_mut(..field.len()) else { return false };
        for (o, &c) in b.iter_mut().zip(field) {
            *o = if c == b',' { b'.' } else { c };
        }
        parse_f64(b).is_some()
    } else {
        parse_f64(field).is_some()
    }
}

/// The field count and number of numeric fields of a data line: more than half of its non-empty
/// fields are numbers or timestamps (DAQ exports mix in a text column or two: a date, a comment).
fn data_fields(line: &[u8], delim: Delim, decimal_comma: bool) -> Option<(usize, usize)> {
    let fields = split(line, delim);
    let (mut numeric, mut text) = (0, 0);
    for f in &fields {
        let f = clean(f);
        if f.is_empty() {
            continue;
        }
        if is_number(f, decimal_comma) || super::time::parse_iso_ns(f).is_some() {
            numeric += 1;
        } else {
            text += 1;
        }
    }
    (numeric > text).then_some((fields.len(), numeric))
}

pub(super) fn is_blank(line: &[u8]) -> bool {
    trim(line).is_empty()
}

pub(super) fn is_comment(line: &[u8], comment: Option<u8>) -> bool {
    comment.is_some_and(|c| trim(line).first() == Some(&c))
}

/// `sep=;` (Excel's first line naming the delimiter), possibly quoted.
fn sep_line(line: &[u8]) -> Option<u8> {
    let l = clean(line);
    match l {
        [b's' | b'S', b'e' | b'E', b'p' | b'P', b'=', d] => Some(*d),
        _ => None,
    }
}

/// Which channel names of the map a row of names holds.
fn matches(names: &[&[u8]], map: &ChannelMap) -> usize {
    names.iter().filter(|n| map.slot(&text_of(clean(n))).is_some()).count()
}

/// A units row: every field empty or a short unit (`s`, `g`, `m/s^2`, `[s]`, `(N)`, `km/h`).
fn units_like(fields: &[&[u8]]) -> bool {
    fields.iter().all(|f| {
        let f = clean(f);
        f.len() <= 16 && !f.contains(&b' ') && !is_number(f, false)
    }) && fields.iter().any(|f| !clean(f).is_empty())
}

fn bracketed(fields: &[&[u8]]) -> bool {
    fields
        .iter()
        .map(|f| clean(f))
        .filter(|f| !f.is_empty())
        .all(|f| matches!((f.first(), f.last()), (Some(b'['), Some(b']')) | (Some(b'('), Some(b')'))))
}

/// A delimiter and whether the decimal is a comma.
type Candidate = (Delim, bool);

/// The candidates, in preference order, that the options allow.
fn candidates(o: &CsvOptions, sep: Option<u8>) -> Vec<Candidate> {
    let delims: Vec<Delim> = match (o.delimiter, sep) {
        (Delimiter::Byte(b), _) => vec![Delim::Byte(b)],
        (Delimiter::Whitespace, _) => vec![Delim::Blanks],
        (Delimiter::Auto, Some(b)) => vec![Delim::Byte(b)],
        (Delimiter::Auto, None) => {
            vec![Delim::Byte(b','), Delim::Byte(b';'), Delim::Byte(b'\t'), Delim::Byte(b'|'), Delim::Blanks]
        }
    };
    let decimals: &[bool] = match o.decimal {
        Decimal::Point => &[false],
        Decimal::Comma => &[true],
        Decimal::Auto => &[false, true],
    };
    let mut out = Vec::new();
    for &d in &delims {
        for &c in decimals {
            if !(c && d == Delim::Byte(b',')) {
                out.push((d, c));
            }
        }
    }
    out
}

/// Find the layout (see the module docs). Never fails: a file it cannot make sense of gets the
/// first candidate and its first line as the header, and the parse reports the line that breaks.
pub(super) fn sniff(bytes: &[u8], o: &CsvOptions, map: &ChannelMap) -> Plan {
    let first = lines_from(bytes, 0, 1, 1, SNIFF_BYTES);
    let sep = first.first().and_then(|l| sep_line(bytes.get(l.start..l.end).unwrap_or_default()));
    let from_line = (o.skip + 1).max(if sep.is_some() { 2 } else { 1 });
    let from = line_offset(bytes, from_line);
    let window = lines_from(bytes, from, from_line, SNIFF_LINES, SNIFF_BYTES);
    let text = |l: &Line| bytes.get(l.start..l.end).unwrap_or_default();
    let cand: Vec<Line> =
        window.iter().copied().filter(|l| !is_blank(text(l)) && !is_comment(text(l), o.comment)).collect();

    // Per candidate dialect, the runs of data lines with one field count; the longest wins.
    // (dialect, (longest run, fields, numbers), first data line)
    let mut best: Option<(Candidate, (usize, usize, usize), usize)> = None;
    let options = candidates(o, sep);
    for &(d, c) in &options {
        // (first line, length, field count, numeric fields in all its lines)
        let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
        for (k, l) in cand.iter().enumerate() {
            match (data_fields(text(l), d, c), runs.last_mut()) {
                (Some((n, num)), Some(r)) if r.2 == n && r.0 + r.1 == k => {
                    r.1 += 1;
                    r.3 += num;
                }
                (Some((n, num)), _) => runs.push((k, 1, n, num)),
                (None, _) => {}
            }
        }
        let Some(&(_, longest, n, num)) =
            runs.iter().fold(None, |m: Option<&(usize, usize, usize, usize)>, r| match m {
                Some(x) if x.1 >= r.1 => Some(x),
                _ => Some(r),
            })
        else {
            continue;
        };
        // The data starts at the first run of that field count that is not a stray line or two.
        let first = runs.iter().find(|r| r.2 == n && r.1 >= longest.min(3)).map_or(0, |r| r.0);
        // Longest run, then most fields, then most numbers (a decimal comma turns text into numbers).
        let score = (longest, n, num);
        if best.is_none_or(|(_, b, _)| score > b) {
            best = Some(((d, c), score, first));
        }
        // Comma and point over every line below the first: no other pair can read more of them
        // (their commas break every other pair's numbers), so the plain file stops here.
        if (d, c) == (Delim::Byte(b','), false) && n >= 2 && longest + 1 >= cand.len() {
            break;
        }
    }
    let Some(((delim, decimal_comma), _, first_data)) = best else {
        // No data line at all: the delimiter the first line holds most of, that line the header.
        let d = options
            .iter()
            .map(|x| x.0)
            .max_by_key(|d| match (d, cand.first()) {
                (Delim::Byte(b), Some(l)) => memchr::memchr_iter(*b, text(l)).count(),
                _ => 0,
            })
            .unwrap_or(Delim::Byte(b','));
        let header_no = match o.header_row {
            HeaderRow::Line(n) => Some(n),
            HeaderRow::None => None,
            // A delimiter that was set (and reads no data): the header is where detection finds
            // it, so that the error can say what that line holds.
            HeaderRow::Auto if o.delimiter != Delimiter::Auto => {
                let auto = sniff(bytes, &CsvOptions { delimiter: Delimiter::Auto, ..*o }, map);
                auto.header.map(|h| h.no).or_else(|| cand.first().map(|l| l.no))
            }
            HeaderRow::Auto => cand.first().map(|l| l.no),
        };
        return finish(bytes, d, o.decimal == Decimal::Comma, header_no, cand.first().copied());
    };
    let header_no = match o.header_row {
        HeaderRow::Line(n) => Some(n),
        HeaderRow::None => None,
        HeaderRow::Auto => {
            let l1 = first_data.checked_sub(1).and_then(|k| cand.get(k));
            let l2 = first_data.checked_sub(2).and_then(|k| cand.get(k));
            match (l1, l2) {
                (None, _) => None,
                (Some(a), Some(b)) => {
                    let (fa, fb) = (split(text(a), delim), split(text(b), delim));
                    let (ma, mb) = (matches(&fa, map), matches(&fb, map));
                    let upper = fa.len() == fb.len()
                        && units_like(&fa)
                        && (mb > ma || (mb == ma && (!units_like(&fb) || (mb == 0 && bracketed(&fa)))));
                    Some(if upper { b.no } else { a.no })
                }
                (Some(a), None) => Some(a.no),
            }
        }
    };
    let first = if header_no.is_some() { cand.get(first_data) } else { cand.first() };
    finish(bytes, delim, decimal_comma, header_no, first.copied())
}

/// Build the plan from the header's line number: names, the units row below it, and where the
/// data starts. Without a header the data starts at `first` and columns are numbered.
fn finish(bytes: &[u8], delim: Delim, decimal_comma: bool, header_no: Option<usize>, first: Option<Line>) -> Plan {
    let text = |l: &Line| bytes.get(l.start..l.end).unwrap_or_default();
    let Some(no) = header_no else {
        let n = first.map_or(0, |l| split(text(&l), delim).len());
        let (data_start, data_line) = first.map_or((bytes.len(), 1), |l| (l.start, l.no));
        return Plan {
            delim,
            decimal_comma,
            names: (1..=n).map(|j| j.to_string()).collect(),
            header: None,
            data_start,
            data_line,
            first_data: first,
        };
    };
    let hl = lines_from(bytes, line_offset(bytes, no), no, 2, usize::MAX);
    let Some(h) = hl.first().copied() else {
        let names = Vec::new();
        return Plan {
            delim,
            decimal_comma,
            names,
            header: None,
            data_start: bytes.len(),
            data_line: no,
            first_data: None,
        };
    };
    let fields = split(text(&h), delim);
    let names: Vec<String> = fields.iter().map(|f| text_of(clean(f))).collect();
    let after = |l: &Line| {
        memchr::memchr(b'\n', bytes.get(l.start..).unwrap_or_default()).map_or(bytes.len(), |k| l.start + k + 1)
    };
    let (mut data_start, mut data_line) = (after(&h), h.no + 1);
    // A units row right below the names: same field count, not data.
    if let Some(u) = hl.get(1) {
        let uf = split(text(u), delim);
        if uf.len() == fields.len() && data_fields(text(u), delim, decimal_comma).is_none() && units_like(&uf) {
            data_start = after(u);
            data_line = u.no + 1;
        }
    }
    let first_data = first.filter(|l| l.start >= data_start);
    Plan { delim, decimal_comma, names, header: Some(h), data_start, data_line, first_data }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Plan {
        sniff(text.as_bytes(), &CsvOptions::default(), &ChannelMap::default())
    }

    #[test]
    fn finds_delimiter_decimal_header_and_units() {
        let p = plan("t_s,az_g\n0.1,2\n");
        assert_eq!((p.delim, p.decimal_comma, p.data_line), (Delim::Byte(b','), false, 2));
        let p = plan("# made by X\nrate;1000\nt_s;az_g\ns;g\n0,1;2,5\n0,2;3\n");
        assert_eq!((p.delim, p.decimal_comma, p.data_line), (Delim::Byte(b';'), true, 5));
        assert_eq!(p.names, ["t_s", "az_g"]);
        let p = plan("sep=;\nt_s;az_g\n1;2\n");
        assert_eq!((p.delim, p.data_line, p.header.map(|h| h.no)), (Delim::Byte(b';'), 3, Some(2)));
        let p = plan("Time [s]\tAcc\n[s]\t[g]\n1\t2\n");
        assert_eq!((p.delim, p.data_line, p.names[0].as_str()), (Delim::Byte(b'\t'), 3, "Time [s]"));
        let p = plan("  t_s   az_g\n  0.1   2.0\n  0.2   2.5\n");
        assert_eq!((p.delim, p.data_line), (Delim::Blanks, 2));
        let p = plan("1,2\n3,4\n");
        assert_eq!((p.header.is_none(), p.names.clone()), (true, vec!["1".to_string(), "2".to_string()]));
    }
}
