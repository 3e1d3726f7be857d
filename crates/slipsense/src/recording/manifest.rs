//! The campaign manifest `manifest.toml` (INTERFACES.md, "Manifest"): one `[[run]]` table per
//! recording, with its file (relative to the manifest), the paper's data set (METHOD.md §2: 1, 2
//! or 3; 4 is the union and never a run's label) and the nominal belt speed and load.
//!
//! ```toml
//! [[run]]
//! file = "ds1_60kmh_4020n.csv"
//! dataset = 1
//! vx_kmh = 60.0
//! fz_n = 4020.0
//! ```
//!
//! Valid ranges: `dataset` in 1..=3; `vx_kmh` and `fz_n` finite and > 0; `file` non-empty and
//! unique within the manifest.

use std::path::{Path, PathBuf};

use super::RecordingError;
use crate::util::{escape_control, Num};

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    /// The recording's file name, relative to the manifest's directory.
    pub file: String,
    /// The paper's data set, 1..=3.
    pub dataset: u8,
    /// Nominal belt speed, km/h (> 0).
    pub vx_kmh: f64,
    /// Nominal vertical load, N (> 0).
    pub fz_n: f64,
}

/// A campaign: its runs, in file order.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The runs (`[[run]]` tables).
    #[serde(rename = "run", default)]
    pub runs: Vec<RunInfo>,
}

impl Manifest {
    /// Parse manifest TOML; errors carry `path`.
    pub fn from_toml(text: &str, path: &Path) -> Result<Manifest, RecordingError> {
        let m: Manifest = toml::from_str(text)
            .map_err(|e| RecordingError::Malformed { path: path.to_path_buf(), what: format!("manifest: {e}") })?;
        m.check(path)?;
        Ok(m)
    }

    /// Read and check a manifest file.
    pub fn load(path: &Path) -> Result<Manifest, RecordingError> {
        #[cfg(test)]
        LOADS.with(|c| c.set(c.get() + 1));
        let text =
            std::fs::read_to_string(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
        Manifest::from_toml(&text, path)
    }

    /// Check and write the manifest atomically.
    pub fn write(&self, path: &Path) -> Result<(), RecordingError> {
        self.check(path)?;
        let text = toml::to_string(self)
            .map_err(|e| RecordingError::Malformed { path: path.to_path_buf(), what: format!("manifest: {e}") })?;
        crate::util::write_bytes_atomic(path, text.as_bytes())
            .map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })
    }

    /// The run whose `file` is `file` (compared as written in the manifest).
    pub fn run(&self, file: &str) -> Option<&RunInfo> {
        self.runs.iter().find(|r| r.file == file)
    }

    /// Check every run against the valid ranges (module docs).
    pub fn check(&self, path: &Path) -> Result<(), RecordingError> {
        let bad = |i: usize, what: String| RecordingError::Malformed {
            path: PathBuf::from(path),
            what: format!("[[run]] {}: {what}", i + 1),
        };
        for (i, r) in self.runs.iter().enumerate() {
            let file = escape_control(&r.file);
            if r.file.trim().is_empty() {
                return Err(bad(i, "empty file name".into()));
            }
            if !(1..=3).contains(&r.dataset) {
                return Err(bad(i, format!("{file}: dataset {} (expected 1, 2 or 3)", r.dataset)));
            }
            if !(r.vx_kmh.is_finite() && r.vx_kmh > 0.0) {
                return Err(bad(i, format!("{file}: vx_kmh {} (expected > 0)", Num(r.vx_kmh))));
            }
            if !(r.fz_n.is_finite() && r.fz_n > 0.0) {
                return Err(bad(i, format!("{file}: fz_n {} (expected > 0)", Num(r.fz_n))));
            }
        }
        self.check_unique_files(path)
    }

    /// Each `file` listed once: one hash-set pass (issue 10, Deliver 7), not a pairwise scan.
    fn check_unique_files(&self, path: &Path) -> Result<(), RecordingError> {
        match crate::util::first_duplicate(self.runs.iter().map(|r| r.file.as_str())) {
            Some((i, file)) => Err(RecordingError::Malformed {
                path: PathBuf::from(path),
                what: format!("[[run]] {}: {}: listed twice", i + 1, escape_control(file)),
            }),
            None => Ok(()),
        }
    }
}

// The manifests loaded on this thread, so that a test can show a command loads each once.
#[cfg(test)]
thread_local! {
    pub(crate) static LOADS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(n: usize) -> Manifest {
        let run = |i: usize| RunInfo { file: format!("r{i}.csv"), dataset: 1, vx_kmh: 60.0, fz_n: 4020.0 };
        Manifest { runs: (0..n).map(run).collect() }
    }

    #[test]
    fn a_file_listed_twice_is_found_with_linear_comparisons() {
        let path = Path::new("camp/manifest.toml");
        let mut m = runs(60_000);
        crate::util::comparisons();
        m.check(path).unwrap();
        // fewer comparisons than runs; the pairwise scan made 60 000 x 59 999 / 2 = 1.8e9 (31 s)
        let n = crate::util::comparisons();
        assert!(n < m.runs.len(), "{n} comparisons");
        m.runs.push(m.runs[7].clone());
        let e = m.check(path).unwrap_err().to_string();
        assert!(e.contains("[[run]] 60001: r7.csv: listed twice"), "{e}");
    }
}
