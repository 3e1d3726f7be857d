//! The one-table layout of the CSV and Parquet recordings (INTERFACES.md, "Recording"): one row
//! per DAQ sample, columns `t_s[, ax_g][, ay_g], az_g[, angle_deg][, slip, fx_n, fz_n, vx_kmh]`,
//! a reference cell empty (NaN here, null/empty in the file) on rows where the rig had no sample.
//! Without a `t_s` column the time is `i / rate` for a rate the channel map gives.

use std::path::Path;

use super::channel_map::CANONICAL;
use super::{names, Recording, RecordingError, Reference, Series};

/// Column slots, indices into [`CANONICAL`].
pub(crate) const T: usize = 0;
pub(crate) const AX: usize = 1;
pub(crate) const AY: usize = 2;
pub(crate) const AZ: usize = 3;
pub(crate) const ANGLE: usize = 4;
/// The first reference slot (`slip`); `fx_n`, `fz_n`, `vx_kmh` follow.
pub(crate) const REF0: usize = 5;

/// Whether a slot may hold empty cells (the reference channels).
pub(crate) fn nullable(slot: usize) -> bool {
    slot >= REF0
}

/// Columns by canonical slot; `None` when the file has no such column. Reference columns hold
/// NaN for an empty cell (real non-finite values are rejected while reading).
#[derive(Debug, Default)]
pub(crate) struct Table {
    pub cols: [Option<Vec<f64>>; 9],
}

impl Table {
    /// The DAQ channels of a recording (time, the axes it has, the encoder), no reference yet.
    fn daq_columns(rec: &Recording) -> Table {
        let mut t = Table::default();
        t.cols[T] = Some(rec.t_s.clone());
        t.cols[AX] = rec.ax_g.clone();
        t.cols[AY] = rec.ay_g.clone();
        t.cols[AZ] = Some(rec.az_g.clone());
        t.cols[ANGLE] = rec.angle_deg.clone();
        t
    }

    /// Lay a recording out on its DAQ clock. Every reference sample time must equal one DAQ time
    /// (bit for bit); a rig sample between DAQ samples cannot be put on a row, so it is an error
    /// (write TDMS, which keeps each clock).
    pub fn from_recording(rec: &Recording, path: &Path) -> Result<Table, RecordingError> {
        let mut t = Table::daq_columns(rec);
        for (k, s) in ref_series(&rec.reference).into_iter().enumerate() {
            if let Some(s) = s {
                t.cols[REF0 + k] = Some(align(&rec.t_s, s, names::REFERENCE[k], path)?);
            }
        }
        Ok(t)
    }

    /// Lay a recording out on its DAQ clock for `convert`: as [`Table::from_recording`], but a
    /// reference sample between DAQ samples goes to the nearest DAQ row, and one farther than half
    /// the median DAQ step from every DAQ time (outside the DAQ's span, or in a dropout) is left
    /// out and counted. Two samples of one channel on one row (a rig clock faster than the DAQ's)
    /// are an error. Returns the table and the reference samples left out.
    pub fn on_daq_clock(rec: &Recording, path: &Path) -> Result<(Table, usize), RecordingError> {
        let mut t = Table::daq_columns(rec);
        let half = 0.5 * super::median_dt(&rec.t_s).unwrap_or(0.0);
        let mut dropped = 0;
        for (k, s) in ref_series(&rec.reference).into_iter().enumerate() {
            if let Some(s) = s {
                let (col, d) = nearest_rows(&rec.t_s, s, half, names::REFERENCE[k], path)?;
                t.cols[REF0 + k] = Some(col);
                dropped += d;
            }
        }
        Ok((t, dropped))
    }

    /// The number of rows (of the time column).
    pub fn len(&self) -> usize {
        self.cols[T].as_ref().map_or(0, Vec::len)
    }

    /// The present columns in file order, as (name, values).
    pub fn present(&self) -> Vec<(usize, &[f64])> {
        self.cols.iter().enumerate().filter_map(|(i, c)| c.as_deref().map(|c| (i, c))).collect()
    }

    /// Turn a table read from a file into a recording: the reference columns become series on the
    /// rows where they have a value (an all-empty column is no channel). Without a `t_s` column,
    /// `rate_hz` gives the time `i / rate_hz`; without either, `t_s` is missing.
    pub fn into_recording(
        mut self,
        name: String,
        path: &Path,
        rate_hz: Option<f64>,
    ) -> Result<Recording, RecordingError> {
        let missing = |c: &str| RecordingError::MissingChannel { path: path.to_path_buf(), channel: c.to_string() };
        let az_g = self.cols[AZ].take().ok_or_else(|| missing(names::AZ))?;
        let t_s = match (self.cols[T].take(), rate_hz) {
            (Some(t), _) => t,
            (None, Some(rate)) => super::rate_times(az_g.len(), rate),
            (None, None) => {
                return Err(missing(&format!(
                    "{} (and no sample rate: [time] rate_hz in the map, or --rate)",
                    names::T
                )))
            }
        };
        let ax_g = self.cols[AX].take();
        let ay_g = self.cols[AY].take();
        let angle_deg = self.cols[ANGLE].take();
        let mut series: [Option<Series>; 4] = Default::default();
        for (k, s) in series.iter_mut().enumerate() {
            if let Some(col) = self.cols[REF0 + k].take() {
                let mut out = Series::default();
                for (&t, &v) in t_s.iter().zip(&col) {
                    if !v.is_nan() {
                        out.t_s.push(t);
                        out.values.push(v);
                    }
                }
                if !out.t_s.is_empty() {
                    *s = Some(out);
                }
            }
        }
        let [slip, fx_n, fz_n, vx_kmh] = series;
        Ok(Recording { name, t_s, ax_g, ay_g, az_g, angle_deg, reference: Reference { slip, fx_n, fz_n, vx_kmh } })
    }
}

/// The reference series in [`names::REFERENCE`] order.
pub(crate) fn ref_series(r: &Reference) -> [Option<&Series>; 4] {
    [r.slip.as_ref(), r.fx_n.as_ref(), r.fz_n.as_ref(), r.vx_kmh.as_ref()]
}

/// Put `s` on the rows of `t_s` (NaN where it has no sample), by a merge walk of the two
/// increasing clocks.
fn align(t_s: &[f64], s: &Series, channel: &str, path: &Path) -> Result<Vec<f64>, RecordingError> {
    let mut out = vec![f64::NAN; t_s.len()];
    let mut row = 0;
    for (&t, &v) in s.t_s.iter().zip(&s.values) {
        while t_s.get(row).is_some_and(|&d| d < t) {
            row += 1;
        }
        match (t_s.get(row), out.get_mut(row)) {
            (Some(&d), Some(cell)) if d == t => {
                *cell = v;
                row += 1;
            }
            _ => {
                return Err(RecordingError::Malformed {
                    path: path.to_path_buf(),
                    what: format!(
                        "reference channel {channel}: sample at {t} s is not on the DAQ clock, so it has no row \
                         in a one-table file (write TDMS, which keeps each clock)"
                    ),
                })
            }
        }
    }
    Ok(out)
}

/// Put `s` on the nearest rows of `t_s` (NaN where it has no sample), dropping samples farther
/// than `half` from every row; by a merge walk of the two increasing clocks.
fn nearest_rows(
    t_s: &[f64],
    s: &Series,
    half: f64,
    channel: &str,
    path: &Path,
) -> Result<(Vec<f64>, usize), RecordingError> {
    let mut out = vec![f64::NAN; t_s.len()];
    let mut row = 0;
    let mut dropped = 0;
    for (&t, &v) in s.t_s.iter().zip(&s.values) {
        // The last row at or before t, then the nearer of it and the next.
        while t_s.get(row + 1).is_some_and(|&d| d <= t) {
            row += 1;
        }
        let near = match (t_s.get(row), t_s.get(row + 1)) {
            (Some(&a), Some(&b)) if (b - t) < (t - a) => row + 1,
            _ => row,
        };
        let Some(&d) = t_s.get(near) else { continue };
        if (d - t).abs() > half {
            dropped += 1;
            continue;
        }
        if let Some(cell) = out.get_mut(near) {
            // Values are finite (validated), so NaN marks a free row.
            if !cell.is_nan() {
                return Err(RecordingError::Malformed {
                    path: path.to_path_buf(),
                    what: format!(
                        "reference channel {channel}: two samples fall on the DAQ row at {d} s (the second at {t} s): \
                         the rig's clock is faster than the DAQ's"
                    ),
                });
            }
            *cell = v;
        }
    }
    Ok((out, dropped))
}

/// The canonical name of a slot.
pub(crate) fn slot_name(slot: usize) -> &'static str {
    CANONICAL.get(slot).copied().unwrap_or("?")
}
