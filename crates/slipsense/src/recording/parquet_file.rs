//! Apache Parquet recordings (INTERFACES.md, "Recording"): one table with the CSV's columns, the
//! DAQ columns `REQUIRED DOUBLE`, the reference columns `OPTIONAL DOUBLE` with nulls on rows where
//! the rig had no sample. Written with the low-level `parquet` API (no arrow): snappy pages,
//! plain encoding, row groups of up to 2^20 rows.
//!
//! Reading accepts what pandas/pyarrow write as well: DOUBLE, FLOAT, INT32 or INT64 columns,
//! dictionary pages, several row groups, extra columns (ignored). Before the `parquet` crate sees
//! a file, its magic bytes and footer length are checked (a footer above [`MAX_FOOTER_BYTES`] or
//! a row count above [`MAX_ROWS`] is refused). Since `parquet` 60 a corrupt page is an error, not
//! a panic; the decoding still runs inside `catch_unwind` as a last guard, so that a panic left in
//! the crate is a one-line error naming the file, never a crash (a CLI's panic hook still sees it:
//! the `slipsense` CLI prints the internal-error line only for a panic nobody caught).
//!
//! The column helpers here are shared with the samples files ([`crate::samples`]).

use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, Encoding, LogicalType, PageType, Repetition, Type as PhysicalType};
use parquet::column::page::{Page, PageMetadata, PageReader};
use parquet::column::reader::{get_column_reader, ColumnReader, ColumnReaderImpl};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType, Int64Type};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::channel_map::ChannelMap;
use super::table::{nullable, slot_name, Table};
use super::{Recording, RecordingError};

/// Rows per row group when writing.
const ROW_GROUP: usize = 1 << 20;

/// The largest footer (file metadata) read, 64 MiB: a recording's or samples file's footer is a
/// few KB (one entry per column and row group), so a larger one is corrupt, and refusing it keeps
/// a forged length from costing its size in memory.
pub(crate) const MAX_FOOTER_BYTES: u64 = 64 << 20;

/// The most rows a file, and so any column chunk, may claim: 2^32, about five days at 10 kHz
/// (a samples file has one row per revolution, far fewer). A larger count is refused before any
/// column is decoded.
pub(crate) const MAX_ROWS: u64 = 1 << 32;

/// A column read from a Parquet file.
#[derive(Debug)]
pub(crate) enum PqColumn {
    /// Numbers as f64, NaN for a null.
    Num(Vec<f64>),
    /// Text, `None` for a null.
    Text(Vec<Option<String>>),
}

/// What went wrong reading or writing Parquet (mapped to each caller's error type).
#[derive(Debug)]
pub(crate) enum PqError {
    Io(std::io::Error),
    Malformed(String),
    NonFinite { column: String, row: usize },
}

/// A column to write.
pub(crate) enum PqOut<'a> {
    /// f64 values; when `nullable`, NaN is written as a null, else every value is written.
    Num { name: &'a str, values: &'a [f64], nullable: bool },
    /// Integers, `None` a null.
    Int { name: &'a str, values: Vec<Option<i64>> },
    /// UTF-8 text, required.
    Text { name: &'a str, values: Vec<&'a str> },
}

impl PqOut<'_> {
    fn name(&self) -> &str {
        match self {
            PqOut::Num { name, .. } | PqOut::Int { name, .. } | PqOut::Text { name, .. } => name,
        }
    }
}

fn pq(e: parquet::errors::ParquetError) -> PqError {
    PqError::Malformed(format!("parquet: {e}"))
}

/// Check the magic bytes and the footer length (a truncated file fails here).
fn check_frame(path: &Path) -> Result<(), PqError> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(PqError::Io)?;
    let len = f.metadata().map_err(PqError::Io)?.len();
    if len < 12 {
        return Err(PqError::Malformed(format!("{len} bytes: too short for a Parquet file (truncated?)")));
    }
    let mut head = [0u8; 4];
    f.read_exact(&mut head).map_err(PqError::Io)?;
    let mut tail = [0u8; 8];
    f.seek(SeekFrom::Start(len - 8)).map_err(PqError::Io)?;
    f.read_exact(&mut tail).map_err(PqError::Io)?;
    if &head != b"PAR1" {
        return Err(PqError::Malformed("byte 0: not a Parquet file (no PAR1 magic)".into()));
    }
    if &tail[4..] != b"PAR1" {
        return Err(PqError::Malformed(format!("byte {}: no PAR1 footer magic (truncated?)", len - 4)));
    }
    let footer = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]) as u64;
    if footer > MAX_FOOTER_BYTES {
        return Err(PqError::Malformed(format!(
            "byte {}: footer of {footer} bytes exceeds the limit of {MAX_FOOTER_BYTES} bytes",
            len - 8
        )));
    }
    if footer + 12 > len {
        return Err(PqError::Malformed(format!(
            "byte {}: footer of {footer} bytes does not fit in the file (truncated?)",
            len - 8
        )));
    }
    Ok(())
}

/// Read the top-level columns for which `want(name)` holds, all row groups. Returns the row count
/// and the columns in file order.
pub(crate) fn read_columns(
    path: &Path,
    want: &dyn Fn(&str) -> bool,
) -> Result<(usize, Vec<(String, PqColumn)>), PqError> {
    read_columns_with_metadata(path, want).map(|(n, cols, _)| (n, cols))
}

/// The file's key-value metadata: (key, value) pairs, a missing value as empty.
pub(crate) type KeyValues = Vec<(String, String)>;

/// What [`read_columns_with_metadata`] reads: the row count, the columns in file order, and the
/// key-value metadata.
pub(crate) type ColumnsAndMetadata = (usize, Vec<(String, PqColumn)>, KeyValues);

/// [`read_columns`], and the file's key-value metadata.
pub(crate) fn read_columns_with_metadata(
    path: &Path,
    want: &dyn Fn(&str) -> bool,
) -> Result<ColumnsAndMetadata, PqError> {
    check_frame(path)?;
    let run = std::panic::AssertUnwindSafe(|| read_columns_inner(path, want));
    match std::panic::catch_unwind(run) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let msg: String = msg.chars().map(|c| if c.is_control() { ' ' } else { c }).take(200).collect();
            Err(PqError::Malformed(format!("the Parquet decoder failed on this file (corrupt data): {msg}")))
        }
    }
}

fn read_columns_inner(path: &Path, want: &dyn Fn(&str) -> bool) -> Result<ColumnsAndMetadata, PqError> {
    let file = std::fs::File::open(path).map_err(PqError::Io)?;
    let file_len = file.metadata().map_err(PqError::Io)?.len();
    let reader = SerializedFileReader::new(file).map_err(pq)?;
    let meta = reader.metadata();
    check_chunks(meta, file_len)?;
    let key_values: KeyValues = meta
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|e| (e.key.clone(), e.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let schema = meta.file_metadata().schema_descr();
    let n_rows = row_count(meta.file_metadata().num_rows(), "the file")?;
    let mut picked = Vec::new();
    for (j, col) in schema.columns().iter().enumerate() {
        let parts = col.path().parts();
        let [name] = parts else { continue };
        if !want(name) {
            continue;
        }
        if col.max_rep_level() > 0 {
            return Err(PqError::Malformed(format!("column {name} is repeated (a list), expected one value per row")));
        }
        let kind = match col.physical_type() {
            PhysicalType::BYTE_ARRAY => PqColumn::Text(Vec::with_capacity(prealloc(n_rows))),
            PhysicalType::DOUBLE | PhysicalType::FLOAT | PhysicalType::INT32 | PhysicalType::INT64 => {
                PqColumn::Num(Vec::with_capacity(prealloc(n_rows)))
            }
            t => return Err(PqError::Malformed(format!("column {name}: physical type {t} is not a number"))),
        };
        picked.push((j, name.clone(), col.max_def_level(), kind));
    }
    let mut row0 = 0usize;
    for g in 0..reader.num_row_groups() {
        let rg = reader.get_row_group(g).map_err(pq)?;
        let n = row_count(rg.metadata().num_rows(), &format!("row group {g}"))?;
        for (j, name, max_def, out) in &mut picked {
            let inner = rg.get_column_page_reader(*j).map_err(pq)?;
            let pages = CheckedPages { inner, max_def: *max_def, dictionary: false };
            let cr = get_column_reader(schema.column(*j), Box::new(pages));
            let bad = |what: &str| PqError::Malformed(format!("column {name}, row group {g}: {what}"));
            match (cr, out) {
                (ColumnReader::DoubleColumnReader(mut r), PqColumn::Num(v)) => {
                    read_num(&mut r, n, *max_def, v, |x| x, name, row0)?
                }
                (ColumnReader::FloatColumnReader(mut r), PqColumn::Num(v)) => {
                    read_num(&mut r, n, *max_def, v, f64::from, name, row0)?
                }
                (ColumnReader::Int32ColumnReader(mut r), PqColumn::Num(v)) => {
                    read_num(&mut r, n, *max_def, v, f64::from, name, row0)?
                }
                (ColumnReader::Int64ColumnReader(mut r), PqColumn::Num(v)) => {
                    read_num(&mut r, n, *max_def, v, |x| x as f64, name, row0)?
                }
                (ColumnReader::ByteArrayColumnReader(mut r), PqColumn::Text(v)) => {
                    let (vals, defs) = read_raw::<ByteArrayType>(&mut r, n, *max_def).map_err(|e| bad(&e))?;
                    let mut it = vals.into_iter();
                    for k in 0..n {
                        let present = *max_def == 0 || defs.get(k) == Some(max_def);
                        if present {
                            let b = it.next().ok_or_else(|| bad("fewer values than rows"))?;
                            let s = b.as_utf8().map_err(|_| bad(&format!("row {}: not UTF-8", row0 + k)))?;
                            v.push(Some(s.to_string()));
                        } else {
                            v.push(None);
                        }
                    }
                }
                _ => return Err(bad("unexpected column reader type")),
            }
        }
        row0 += n;
    }
    Ok((row0, picked.into_iter().map(|(_, name, _, c)| (name, c)).collect(), key_values))
}

/// The pages of one (non-repeated) column chunk, each checked for what `parquet` 60.2 panics on
/// rather than failing (all found by the fuzzer, reproducers in `fuzz/corpus/`):
///
/// - a dictionary-encoded data page that no dictionary page preceded ("Decoder for dict should
///   have been set");
/// - a run header of more than 10 bytes in the definition levels or dictionary indices ("Num of
///   bytes exceed MAX_VLQ_BYTE_LEN");
/// - bit-packed (deprecated) definition levels longer than the page (a slice out of range).
///
/// The delta encodings, which the crate decodes with the same run headers, are refused: neither
/// this crate nor pandas/pyarrow (by default) write them.
struct CheckedPages {
    inner: Box<dyn PageReader>,
    /// The column's maximum definition level (0: required).
    max_def: i16,
    /// Whether a dictionary page was read.
    dictionary: bool,
}

impl CheckedPages {
    fn check(&mut self, page: &Page) -> parquet::errors::Result<()> {
        if page.page_type() == PageType::DICTIONARY_PAGE {
            self.dictionary = true;
            return Ok(());
        }
        let encoding = page.encoding();
        let dictionary = matches!(encoding, Encoding::PLAIN_DICTIONARY | Encoding::RLE_DICTIONARY);
        if dictionary && !self.dictionary {
            return Err(ParquetError::General(format!("a {encoding} data page before any dictionary page")));
        }
        if matches!(
            encoding,
            Encoding::DELTA_BINARY_PACKED | Encoding::DELTA_LENGTH_BYTE_ARRAY | Encoding::DELTA_BYTE_ARRAY
        ) {
            return Err(ParquetError::General(format!("encoding {encoding} is not supported")));
        }
        let bad = |what: &str| ParquetError::General(format!("data page: {what}"));
        // the bit width of the levels, as the crate's num_required_bits
        let level_bits = (16 - self.max_def.max(0).leading_zeros()) as u8;
        let (levels, values): (&[u8], &[u8]) = match page {
            Page::DataPage { buf, num_values, def_level_encoding, .. } if self.max_def > 0 => match *def_level_encoding
            {
                Encoding::RLE => {
                    let len = buf.get(..4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]));
                    let end = len.and_then(|l| usize::try_from(l).ok()).and_then(|l| l.checked_add(4));
                    match end.and_then(|e| buf.get(4..e).zip(buf.get(e..))) {
                        Some(parts) => parts,
                        None => return Err(bad("definition levels longer than the page")),
                    }
                }
                #[allow(deprecated)]
                Encoding::BIT_PACKED => {
                    let bits = u64::from(*num_values) * u64::from(level_bits);
                    match usize::try_from(bits.div_ceil(8)).ok().and_then(|n| buf.get(n..)) {
                        Some(values) => (&[], values),
                        None => return Err(bad("definition levels longer than the page")),
                    }
                }
                e => return Err(bad(&format!("definition level encoding {e}"))),
            },
            Page::DataPage { buf, .. } => (&[], buf),
            Page::DataPageV2 { buf, def_levels_byte_len, rep_levels_byte_len, .. } => {
                let rep = *rep_levels_byte_len as usize;
                let end = rep.checked_add(*def_levels_byte_len as usize);
                match end.and_then(|e| buf.get(rep..e).zip(buf.get(e..))) {
                    Some(parts) if self.max_def > 0 => parts,
                    Some((_, values)) => (&[], values),
                    None => return Err(bad("levels longer than the page")),
                }
            }
            Page::DictionaryPage { .. } => return Ok(()),
        };
        if !rle_headers_fit(levels, level_bits) {
            return Err(bad("a definition-level run header longer than 10 bytes"));
        }
        if let (true, Some((&bits, indices))) = (dictionary, values.split_first()) {
            // a width above 32 is the crate's own error
            if bits <= 32 && !rle_headers_fit(indices, bits) {
                return Err(bad("a dictionary-index run header longer than 10 bytes"));
            }
        }
        Ok(())
    }
}

/// Whether every run header of the RLE/bit-packed hybrid stream `buf` (values `bit_width` bits
/// wide) is a ULEB128 of at most 10 bytes, walking the runs as the crate's `RleDecoder` does. A
/// stream that ends inside a run is left to the crate (it stops there, without a panic).
fn rle_headers_fit(buf: &[u8], bit_width: u8) -> bool {
    let mut i = 0usize;
    while i < buf.len() {
        let mut header = 0u64;
        let mut n = 0;
        loop {
            let Some(&b) = buf.get(i) else { return true };
            if n == 10 {
                return false;
            }
            header |= u64::from(b & 0x7f) << (7 * n);
            i += 1;
            n += 1;
            if b & 0x80 == 0 {
                break;
            }
        }
        // a bit-packed run holds (header >> 1) groups of 8 values; an RLE run one value
        let skip = if header & 1 == 1 {
            (header >> 1).saturating_mul(u64::from(bit_width))
        } else {
            u64::from(bit_width).div_ceil(8)
        };
        i = i.saturating_add(usize::try_from(skip).unwrap_or(usize::MAX));
    }
    true
}

impl Iterator for CheckedPages {
    type Item = parquet::errors::Result<Page>;

    fn next(&mut self) -> Option<Self::Item> {
        self.get_next_page().transpose()
    }
}

impl PageReader for CheckedPages {
    fn get_next_page(&mut self) -> parquet::errors::Result<Option<Page>> {
        let page = self.inner.get_next_page()?;
        if let Some(p) = &page {
            self.check(p)?;
        }
        Ok(page)
    }

    fn peek_next_page(&mut self) -> parquet::errors::Result<Option<PageMetadata>> {
        self.inner.peek_next_page()
    }

    fn skip_next_page(&mut self) -> parquet::errors::Result<()> {
        self.inner.skip_next_page()
    }

    fn supports_deferred_dictionary(&self) -> bool {
        self.inner.supports_deferred_dictionary()
    }

    fn take_deferred_dictionary(&mut self) -> parquet::errors::Result<Option<Page>> {
        let page = self.inner.take_deferred_dictionary()?;
        if let Some(p) = &page {
            self.check(p)?;
        }
        Ok(page)
    }

    fn at_record_boundary(&mut self) -> parquet::errors::Result<bool> {
        self.inner.at_record_boundary()
    }
}

/// Every column chunk's byte range inside the file and its row count within [`MAX_ROWS`], checked
/// from the footer before a chunk is opened (the crate asserts on a negative range).
fn check_chunks(meta: &parquet::file::metadata::ParquetMetaData, file_len: u64) -> Result<(), PqError> {
    for (g, rg) in meta.row_groups().iter().enumerate() {
        row_count(rg.num_rows(), &format!("row group {g}"))?;
        for c in rg.columns() {
            let start = c.dictionary_page_offset().unwrap_or_else(|| c.data_page_offset());
            let len = c.compressed_size();
            let fits = u64::try_from(start)
                .ok()
                .zip(u64::try_from(len).ok())
                .and_then(|(s, l)| s.checked_add(l))
                .is_some_and(|end| end <= file_len);
            if !fits {
                return Err(PqError::Malformed(format!(
                    "row group {g}, column {}: bytes {start} + {len} lie outside the file ({file_len} bytes)",
                    c.column_path()
                )));
            }
        }
    }
    Ok(())
}

/// A row count from the metadata as `usize`: an error if negative or above [`MAX_ROWS`].
fn row_count(n: i64, of: &str) -> Result<usize, PqError> {
    match u64::try_from(n) {
        Ok(m) if m <= MAX_ROWS => usize::try_from(m).map_err(|_| PqError::Malformed(format!("{of}: {n} rows"))),
        Ok(_) => Err(PqError::Malformed(format!("{of}: {n} rows exceeds the limit of {MAX_ROWS} rows"))),
        Err(_) => Err(PqError::Malformed(format!("{of}: negative row count {n}"))),
    }
}

/// A capacity to reserve for `n` rows that a file's metadata claims: capped, so that a corrupt
/// row count cannot ask for an impossible allocation (the vectors still grow as values decode).
fn prealloc(n: usize) -> usize {
    n.min(1 << 24)
}

/// Read `n` records of one column chunk: (non-null values, definition levels).
fn read_raw<T: DataType>(r: &mut ColumnReaderImpl<T>, n: usize, max_def: i16) -> Result<(Vec<T::T>, Vec<i16>), String> {
    let mut vals = Vec::with_capacity(prealloc(n));
    let mut defs = Vec::with_capacity(if max_def > 0 { prealloc(n) } else { 0 });
    let mut got = 0;
    while got < n {
        let (recs, _, _) = r.read_records(n - got, Some(&mut defs), None, &mut vals).map_err(|e| e.to_string())?;
        if recs == 0 {
            break;
        }
        got += recs;
    }
    if got != n {
        return Err(format!("{got} values, expected {n} rows"));
    }
    Ok((vals, defs))
}

#[allow(clippy::too_many_arguments)]
fn read_num<T: DataType>(
    r: &mut ColumnReaderImpl<T>,
    n: usize,
    max_def: i16,
    out: &mut Vec<f64>,
    conv: impl Fn(T::T) -> f64,
    name: &str,
    row0: usize,
) -> Result<(), PqError> {
    let (vals, defs) = read_raw(r, n, max_def).map_err(|e| PqError::Malformed(format!("column {name}: {e}")))?;
    let start = out.len();
    if max_def == 0 {
        out.extend(vals.into_iter().map(&conv));
    } else {
        let mut it = vals.into_iter();
        for k in 0..n {
            if defs.get(k) == Some(&max_def) {
                let v =
                    it.next().ok_or_else(|| PqError::Malformed(format!("column {name}: fewer values than rows")))?;
                out.push(conv(v));
            } else {
                out.push(f64::NAN);
            }
        }
    }
    // A real non-finite value (not a null) is an error here, where the two can be told apart.
    let nulls = if max_def == 0 { None } else { Some(&defs) };
    for (k, v) in out.iter().enumerate().skip(start) {
        if !v.is_finite() && nulls.map(|d| d.get(k - start) == Some(&max_def)).unwrap_or(true) {
            return Err(PqError::NonFinite { column: name.to_string(), row: row0 + k - start });
        }
    }
    Ok(())
}

/// Write columns as one Parquet table (atomically), with key-value metadata `meta`.
pub(crate) fn write_columns(
    path: &Path,
    n_rows: usize,
    cols: &[PqOut],
    meta: &[(&str, String)],
) -> Result<(), PqError> {
    let mut fields = Vec::with_capacity(cols.len());
    for c in cols {
        let t = match c {
            PqOut::Num { name, nullable, .. } => Type::primitive_type_builder(name, PhysicalType::DOUBLE)
                .with_repetition(if *nullable { Repetition::OPTIONAL } else { Repetition::REQUIRED }),
            PqOut::Int { name, .. } => {
                Type::primitive_type_builder(name, PhysicalType::INT64).with_repetition(Repetition::OPTIONAL)
            }
            PqOut::Text { name, .. } => Type::primitive_type_builder(name, PhysicalType::BYTE_ARRAY)
                .with_repetition(Repetition::REQUIRED)
                .with_logical_type(Some(LogicalType::String)),
        };
        fields.push(Arc::new(t.build().map_err(pq)?));
    }
    let schema = Arc::new(Type::group_type_builder("schema").with_fields(fields).build().map_err(pq)?);
    let props = Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_dictionary_enabled(false)
            .set_created_by("slipsense".into())
            .set_key_value_metadata(
                (!meta.is_empty()).then(|| meta.iter().map(|(k, v)| KeyValue::new(k.to_string(), v.clone())).collect()),
            )
            .build(),
    );
    let mut w = SerializedFileWriter::new(Vec::new(), schema, props).map_err(pq)?;
    let mut r0 = 0;
    while r0 < n_rows || (n_rows == 0 && r0 == 0) {
        let r1 = (r0 + ROW_GROUP).min(n_rows);
        let mut rg = w.next_row_group().map_err(pq)?;
        for c in cols {
            let mut cw = rg
                .next_column()
                .map_err(pq)?
                .ok_or_else(|| PqError::Malformed(format!("column {}: no column writer", c.name())))?;
            let short = || PqError::Malformed(format!("column {}: fewer than {n_rows} values", c.name()));
            match c {
                PqOut::Num { values, nullable, .. } => {
                    let v = values.get(r0..r1).ok_or_else(short)?;
                    if *nullable {
                        let defs: Vec<i16> = v.iter().map(|x| i16::from(!x.is_nan())).collect();
                        let vals: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
                        cw.typed::<DoubleType>().write_batch(&vals, Some(&defs), None).map_err(pq)?;
                    } else {
                        cw.typed::<DoubleType>().write_batch(v, None, None).map_err(pq)?;
                    }
                }
                PqOut::Int { values, .. } => {
                    let v = values.get(r0..r1).ok_or_else(short)?;
                    let defs: Vec<i16> = v.iter().map(|x| i16::from(x.is_some())).collect();
                    let vals: Vec<i64> = v.iter().flatten().copied().collect();
                    cw.typed::<Int64Type>().write_batch(&vals, Some(&defs), None).map_err(pq)?;
                }
                PqOut::Text { values, .. } => {
                    let v = values.get(r0..r1).ok_or_else(short)?;
                    let vals: Vec<ByteArray> = v.iter().map(|s| ByteArray::from(*s)).collect();
                    cw.typed::<ByteArrayType>().write_batch(&vals, None, None).map_err(pq)?;
                }
            }
            cw.close().map_err(pq)?;
        }
        rg.close().map_err(pq)?;
        if n_rows == 0 {
            break;
        }
        r0 = r1;
    }
    let bytes = w.into_inner().map_err(pq)?;
    crate::util::write_bytes_atomic(path, &bytes).map_err(PqError::Io)
}

fn rec_err(path: &Path, e: PqError) -> RecordingError {
    match e {
        PqError::Io(source) => RecordingError::Io { path: path.to_path_buf(), source },
        PqError::Malformed(what) => RecordingError::Malformed { path: path.to_path_buf(), what },
        PqError::NonFinite { column, row } => {
            RecordingError::NonFinite { path: path.to_path_buf(), channel: column, index: row }
        }
    }
}

/// Read a Parquet recording into the one-table layout.
pub(crate) fn read(path: &Path, map: &ChannelMap) -> Result<Table, RecordingError> {
    let want = |name: &str| map.slot(name).is_some();
    let (_, cols) = read_columns(path, &want).map_err(|e| rec_err(path, e))?;
    let mut t = Table::default();
    for (name, col) in cols {
        let Some(slot) = map.slot(&name) else {
            continue;
        };
        let PqColumn::Num(v) = col else {
            return Err(RecordingError::Malformed {
                path: path.to_path_buf(),
                what: format!("column {name} is text, expected numbers"),
            });
        };
        // An all-null DAQ column is no channel (a dataset part of a recording without it).
        if !nullable(slot)
            && slot != super::table::T
            && slot != super::table::AZ
            && !v.is_empty()
            && v.iter().all(|x| x.is_nan())
        {
            continue;
        }
        if !nullable(slot) {
            if let Some(row) = v.iter().position(|x| x.is_nan()) {
                return Err(RecordingError::Malformed {
                    path: path.to_path_buf(),
                    what: format!("column {name}, row {row}: null in a DAQ channel"),
                });
            }
        }
        if let Some(c) = t.cols.get_mut(slot) {
            if c.is_some() {
                return Err(RecordingError::Malformed {
                    path: path.to_path_buf(),
                    what: format!("two columns are channel {}", slot_name(slot)),
                });
            }
            *c = Some(v);
        }
    }
    Ok(t)
}

/// Write a recording as Parquet. Reference samples must sit on DAQ times.
pub(crate) fn write(path: &Path, rec: &Recording) -> Result<(), RecordingError> {
    write_table(path, &Table::from_recording(rec, path)?, &[])
}

/// Write the present columns of a one-table layout as Parquet (atomically): the DAQ channels
/// `REQUIRED DOUBLE`, the reference channels `OPTIONAL DOUBLE` (NaN as null). The slots of
/// `all_null` are written too where the table lacks them, as `OPTIONAL DOUBLE` columns of nulls
/// (so that the files of a dataset share one schema).
pub(crate) fn write_table(path: &Path, table: &Table, all_null: &[usize]) -> Result<(), RecordingError> {
    let n = table.len();
    let nulls = vec![f64::NAN; if all_null.is_empty() { 0 } else { n }];
    let cols: Vec<PqOut> = (0..table.cols.len())
        .filter_map(|slot| match table.cols.get(slot).and_then(Option::as_deref) {
            Some(values) => {
                let nullable = nullable(slot) || all_null.contains(&slot);
                Some(PqOut::Num { name: slot_name(slot), values, nullable })
            }
            None if all_null.contains(&slot) => {
                Some(PqOut::Num { name: slot_name(slot), values: &nulls, nullable: true })
            }
            None => None,
        })
        .collect();
    write_columns(path, n, &cols, &[]).map_err(|e| rec_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_headers_of_more_than_ten_bytes_are_found_where_the_crate_reads_them() {
        // an RLE run of 5 ones (header 5 << 1), then a bit-packed run of one group of 1-bit values
        assert!(rle_headers_fit(&[10, 1, 3, 0xff], 1));
        // the bit-packed group's 0xff bytes are values, not headers
        assert!(rle_headers_fit(&[0x81, 0x01, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff], 8));
        let long = [0x80; 11];
        assert!(!rle_headers_fit(&long, 1));
        assert!(rle_headers_fit(&long[..10], 1), "a stream ending inside a header is the crate's EOF");
        assert!(!rle_headers_fit(&[2, 1, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0], 1));
    }
}
