//! Truth files `RUN.truth.csv` (INTERFACES.md, "Truth"): one row per simulated revolution,
//! header `revolution,t_s,entry_deg,exit_deg,centre_deg,slip,fx_n`, floats in shortest
//! round-trip form so that a value read back is bit-equal to the value written.

use std::path::Path;

use super::num::{parse_f64, push_f64};
use super::{RecordingError, TruthRow};

/// The truth file's header columns, in order.
pub const TRUTH_COLUMNS: [&str; 7] = [
    "revolution",
    "t_s",
    "entry_deg",
    "exit_deg",
    "centre_deg",
    "slip",
    "fx_n",
];

/// Write truth rows atomically.
pub fn write_truth(path: &Path, rows: &[TruthRow]) -> Result<(), RecordingError> {
    let mut out = Vec::with_capacity(64 + rows.len() * 100);
    out.extend_from_slice(TRUTH_COLUMNS.join(",").as_bytes());
    out.push(b'\n');
    let mut buf = ryu::Buffer::new();
    for r in rows {
        out.extend_from_slice(r.revolution.to_string().as_bytes());
        for v in [r.t_s, r.entry_deg, r.exit_deg, r.centre_deg, r.slip, r.fx_n] {
            out.push(b',');
            push_f64(&mut out, &mut buf, v);
        }
        out.push(b'\n');
    }
    crate::util::write_bytes_atomic(path, &out).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Read a truth file. Columns are found by name (others ignored); errors name the line.
pub fn read_truth(path: &Path) -> Result<Vec<TruthRow>, RecordingError> {
    let bad = |what: String| RecordingError::Malformed {
        path: path.to_path_buf(),
        what,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .map_err(|e| bad(e.to_string()))?;
    let header = rdr
        .byte_headers()
        .map_err(|e| bad(format!("line 1: {e}")))?
        .clone();
    let mut idx = [0usize; 7];
    for (k, name) in TRUTH_COLUMNS.iter().enumerate() {
        idx[k] = header
            .iter()
            .position(|h| h == name.as_bytes())
            .ok_or_else(|| RecordingError::MissingChannel {
                path: path.to_path_buf(),
                channel: name.to_string(),
            })?;
    }
    let mut rows = Vec::new();
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(bad(e.to_string())),
        }
        let line = rec.position().map_or(0, |p| p.line());
        let cell = |k: usize| rec.get(idx[k]).unwrap_or_default();
        let fail = |k: usize| {
            bad(format!(
                "line {line}, column {}: \"{}\" is not a {}",
                TRUTH_COLUMNS[k],
                String::from_utf8_lossy(cell(k)),
                if k == 0 {
                    "revolution index"
                } else {
                    "finite number"
                }
            ))
        };
        let revolution = std::str::from_utf8(cell(0))
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
            .ok_or_else(|| fail(0))?;
        let mut v = [0f64; 7];
        for (k, slot) in v.iter_mut().enumerate().skip(1) {
            *slot = parse_f64(cell(k))
                .filter(|x| x.is_finite())
                .ok_or_else(|| fail(k))?;
        }
        rows.push(TruthRow {
            revolution,
            t_s: v[1],
            entry_deg: v[2],
            exit_deg: v[3],
            centre_deg: v[4],
            slip: v[5],
            fx_n: v[6],
        });
    }
    Ok(rows)
}
