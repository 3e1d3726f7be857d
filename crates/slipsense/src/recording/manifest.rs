//! The campaign manifest `manifest.toml` (INTERFACES.md, "Manifest"): one `[[run]]` table per
//! recording, with its file (relative to the manifest), its data set (the paper's are 1, 2 and 3,
//! METHOD.md §2; 4 is their union and never a run's label; a plan's own data sets, such as the
//! unseen conditions' 5 to 7, take any other id up to 255) and the nominal belt speed and load.
//!
//! ```toml
//! [[run]]
//! file = "ds1_60kmh_4020n.csv"
//! dataset = 1
//! vx_kmh = 60.0
//! fz_n = 4020.0
//! mu = 1.0
//! ```
//!
//! Valid ranges: `dataset` in 1..=255 except 4 (the ids a plan accepts); `vx_kmh`, `fz_n` and
//! `mu` (the belt's friction level, where the rig reports it) finite and > 0; `file` non-empty
//! and unique within the manifest. `dataset`, `vx_kmh`, `fz_n` and `mu` may be left out (road
//! data: no paper data set, no rig; the samples' cells are then empty unless the recording or
//! the command line gives them).

use std::path::{Path, PathBuf};

use super::RecordingError;
use crate::util::{escape_control, Num};

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    /// The recording's file name, relative to the manifest's directory.
    pub file: String,
    /// The data set: the paper's 1..=3, or a plan's own id up to 255 (never 4); `None`: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<u8>,
    /// Nominal belt speed, km/h (> 0); `None`: unknown here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vx_kmh: Option<f64>,
    /// Nominal vertical load, N (> 0); `None`: unknown here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fz_n: Option<f64>,
    /// The belt's friction level as the rig reports it (dry 1.0, wet about 0.6; > 0); `None`:
    /// not reported.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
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
            if let Some(d) = r.dataset.filter(|d| *d == 0 || *d == 4) {
                return Err(bad(i, format!("{file}: dataset {d} (expected 1..=255 except 4, the union of 1-3)")));
            }
            for (name, v) in [("vx_kmh", r.vx_kmh), ("fz_n", r.fz_n), ("mu", r.mu)] {
                if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(bad(i, format!("{file}: {name} {} (expected > 0)", Num(v))));
                }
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
        let run = |i: usize| RunInfo {
            file: format!("r{i}.csv"),
            dataset: Some(1),
            vx_kmh: Some(60.0),
            fz_n: Some(4020.0),
            mu: None,
        };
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
