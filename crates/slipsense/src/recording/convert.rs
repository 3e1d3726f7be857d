//! `convert`: recordings as slipsense reads them, written back as plain tables (INTERFACES.md,
//! "Commands", `slipsense convert`; issue 9, Deliver 5), so that a user can check what was read.
//!
//! A converted table holds the canonical channels after the [`ChannelMap`] (names, scale,
//! offset, rate): `t_s[, ax_g][, ay_g], az_g[, angle_deg][, slip, fx_n, fz_n, vx_kmh]`, one row
//! per DAQ sample. The reference channels are put on the DAQ clock as CSV and Parquet recordings
//! hold them: each rig sample on the DAQ row nearest its time, the other rows empty (a TDMS rig
//! clock off the DAQ's moves by at most half a DAQ step; a rig sample farther than that from
//! every DAQ time, outside the DAQ's span or in a dropout, is left out and counted). A converted
//! CSV or Parquet file is itself a recording slipsense reads.
//!
//! Outputs ([`ConvertTarget::of`]):
//! - `OUT.csv`, `OUT.parquet`: one recording, one file (as [`super::write`] writes them).
//! - `DIR/` (a path ending in `/`, or an existing directory, or a name without extension): a
//!   Parquet dataset partitioned by run, Hive style: `DIR/run=NAME/part-0.parquet`, one per
//!   recording, `NAME` percent-encoded where it is not `[A-Za-z0-9._-]`. Every part has the same
//!   schema: all nine canonical columns in [`CANONICAL`] order, `t_s` and `az_g` `REQUIRED
//!   DOUBLE`, the others `OPTIONAL DOUBLE` (null where a recording lacks the channel or the rig
//!   had no sample). The `run` column is the partition column, from the path, as Hive, Spark,
//!   pyarrow (pandas), DuckDB and DataFusion read it; it is not stored in the parts.
//!
//! Every output is written atomically: a file through a temporary sibling renamed over it; a
//! dataset built in a temporary sibling directory renamed into place. An existing dataset
//! directory (holding only `run=` directories) is replaced; any other non-empty directory is an
//! error, never overwritten.

use std::path::{Path, PathBuf};

use super::channel_map::CANONICAL;
use super::table::{Table, AZ, T};
use super::{csv_file, parquet_file, Recording, RecordingError};

/// Where `convert` writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConvertTarget {
    /// One CSV file.
    Csv(PathBuf),
    /// One Parquet file.
    Parquet(PathBuf),
    /// A Parquet dataset partitioned by run, in this directory.
    Dataset(PathBuf),
}

impl ConvertTarget {
    /// The target `out` names: `.csv` or `.parquet`/`.pq` a file; a path ending in `/`, an
    /// existing directory or a name without extension a dataset directory. Another extension
    /// is an error.
    pub fn of(out: &Path) -> Result<ConvertTarget, RecordingError> {
        let text = out.to_string_lossy();
        if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) || out.is_dir() {
            return Ok(ConvertTarget::Dataset(out.to_path_buf()));
        }
        match out.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
            None => Ok(ConvertTarget::Dataset(out.to_path_buf())),
            Some("csv") => Ok(ConvertTarget::Csv(out.to_path_buf())),
            Some("parquet") | Some("pq") => Ok(ConvertTarget::Parquet(out.to_path_buf())),
            Some(_) => Err(RecordingError::Malformed {
                path: out.to_path_buf(),
                what: "convert writes .csv, .parquet or a directory (DIR/)".into(),
            }),
        }
    }
}

/// What one converted recording gave.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvertedRun {
    /// The run (recording name).
    pub run: String,
    /// The file written.
    pub path: PathBuf,
    /// Rows (DAQ samples).
    pub rows: usize,
    /// The canonical channels present, in [`CANONICAL`] order.
    pub channels: Vec<&'static str>,
    /// Reference samples left out: farther than half a DAQ step from every DAQ time.
    pub reference_dropped: usize,
}

/// The recording laid out for a converted table.
fn table_of(rec: &Recording, path: &Path) -> Result<(Table, Vec<&'static str>, usize), RecordingError> {
    // Its ranges were checked against the map's limits when it was read.
    rec.validate_with(path, &super::Limits::UNCHECKED)?;
    let (table, dropped) = Table::on_daq_clock(rec, path)?;
    let channels = table.present().into_iter().filter_map(|(slot, _)| CANONICAL.get(slot).copied()).collect();
    Ok((table, channels, dropped))
}

/// Write one recording as the CSV or Parquet file `path` (`parquet` chooses), atomically.
pub fn write_table_file(rec: &Recording, path: &Path, parquet: bool) -> Result<ConvertedRun, RecordingError> {
    let (table, channels, reference_dropped) = table_of(rec, path)?;
    if parquet {
        parquet_file::write_table(path, &table, &[])?;
    } else {
        csv_file::write_table(path, &table)?;
    }
    Ok(ConvertedRun { run: rec.name.clone(), path: path.to_path_buf(), rows: table.len(), channels, reference_dropped })
}

/// A Parquet dataset partitioned by run, being written (module docs): parts go into a temporary
/// sibling of the directory, which [`Dataset::finish`] renames into place. Dropped unfinished,
/// it removes the temporary directory.
#[derive(Debug)]
pub struct Dataset {
    dir: PathBuf,
    tmp: PathBuf,
    runs: Vec<String>,
    finished: bool,
}

/// A run name as a Hive partition value: bytes outside `[A-Za-z0-9._-]` as `%XX`.
pub fn partition_value(run: &str) -> String {
    let mut out = String::with_capacity(run.len());
    for b in run.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RecordingError + '_ {
    move |source| RecordingError::Io { path: path.to_path_buf(), source }
}

/// Whether `dir` holds only `run=` directories (a dataset this module wrote).
fn is_dataset(dir: &Path) -> Result<bool, RecordingError> {
    for e in std::fs::read_dir(dir).map_err(io(dir))? {
        let e = e.map_err(io(dir))?;
        if !(e.file_name().to_string_lossy().starts_with("run=") && e.path().is_dir()) {
            return Ok(false);
        }
    }
    Ok(true)
}

impl Dataset {
    /// Begin a dataset in `dir`. An error if `dir` exists and is not a directory, or is a
    /// non-empty directory other than a dataset.
    pub fn create(dir: &Path) -> Result<Dataset, RecordingError> {
        let dir = PathBuf::from(dir.to_string_lossy().trim_end_matches(['/', std::path::MAIN_SEPARATOR]));
        if dir.exists() && !(dir.is_dir() && is_dataset(&dir)?) {
            return Err(RecordingError::Malformed {
                path: dir.clone(),
                what: "exists and is not a dataset convert wrote (only run=NAME directories); not replaced".into(),
            });
        }
        let tmp = crate::util::temp_path(&dir);
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
        }
        std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
        Ok(Dataset { dir, tmp, runs: Vec::new(), finished: false })
    }

    /// Write one recording as the part `run=NAME/part-0.parquet`. Two recordings of one name are
    /// an error. The path returned is the part's final one.
    pub fn add(&mut self, rec: &Recording) -> Result<ConvertedRun, RecordingError> {
        let value = partition_value(&rec.name);
        if self.runs.contains(&value) {
            return Err(RecordingError::Malformed {
                path: self.dir.clone(),
                what: format!("two recordings are run {}: a dataset has one partition per run", rec.name),
            });
        }
        let part_dir = format!("run={value}");
        let tmp_dir = self.tmp.join(&part_dir);
        std::fs::create_dir_all(&tmp_dir).map_err(io(&tmp_dir))?;
        let part = tmp_dir.join("part-0.parquet");
        let (table, channels, reference_dropped) = table_of(rec, &part)?;
        // Every canonical column in every part: the dataset's one schema.
        let absent: Vec<usize> = (0..CANONICAL.len()).filter(|&s| s != T && s != AZ).collect();
        parquet_file::write_table(&part, &table, &absent)?;
        self.runs.push(value);
        Ok(ConvertedRun {
            run: rec.name.clone(),
            path: self.dir.join(part_dir).join("part-0.parquet"),
            rows: table.len(),
            channels,
            reference_dropped,
        })
    }

    /// Move the dataset into place (replacing an earlier dataset in the directory).
    pub fn finish(mut self) -> Result<PathBuf, RecordingError> {
        if self.dir.exists() {
            let old = crate::util::temp_path(&self.dir.with_extension("old"));
            std::fs::rename(&self.dir, &old).map_err(io(&self.dir))?;
            std::fs::rename(&self.tmp, &self.dir).map_err(io(&self.dir))?;
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        } else {
            std::fs::rename(&self.tmp, &self.dir).map_err(io(&self.dir))?;
        }
        self.finished = true;
        Ok(self.dir.clone())
    }
}

impl Drop for Dataset {
    fn drop(&mut self) {
        if !self.finished {
            // Nothing half-written is left behind; a failure to clean up is not worth a panic.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_by_extension_or_directory() {
        assert_eq!(ConvertTarget::of(Path::new("a.csv")).unwrap(), ConvertTarget::Csv("a.csv".into()));
        assert_eq!(ConvertTarget::of(Path::new("a.PARQUET")).unwrap(), ConvertTarget::Parquet("a.PARQUET".into()));
        assert_eq!(ConvertTarget::of(Path::new("out/")).unwrap(), ConvertTarget::Dataset("out/".into()));
        assert_eq!(ConvertTarget::of(Path::new("out")).unwrap(), ConvertTarget::Dataset("out".into()));
        assert!(ConvertTarget::of(Path::new("a.tdms")).is_err());
    }

    #[test]
    fn partition_values_are_percent_encoded() {
        assert_eq!(partition_value("ds1_60kmh_4020n"), "ds1_60kmh_4020n");
        assert_eq!(partition_value("a b/c=d%"), "a%20b%2Fc%3Dd%25");
    }
}
