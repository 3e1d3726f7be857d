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
//! ```
//!
//! Valid ranges: `dataset` in 1..=255 except 4 (the ids a plan accepts); `vx_kmh` and `fz_n`
//! finite and > 0; `file` non-empty and unique within the manifest. `dataset`, `vx_kmh` and
//! `fz_n` may be left out (road data: no paper data set, no rig; the samples' cells are then
//! empty unless the recording or the command line gives them).

use std::path::{Path, PathBuf};

use super::RecordingError;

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
            if r.file.trim().is_empty() {
                return Err(bad(i, "empty file name".into()));
            }
            if let Some(d) = r.dataset.filter(|d| *d == 0 || *d == 4) {
                return Err(bad(i, format!("{}: dataset {d} (expected 1..=255 except 4, the union of 1-3)", r.file)));
            }
            for (name, v) in [("vx_kmh", r.vx_kmh), ("fz_n", r.fz_n)] {
                if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(bad(i, format!("{}: {name} {v} (expected > 0)", r.file)));
                }
            }
            if self.runs.iter().take(i).any(|o| o.file == r.file) {
                return Err(bad(i, format!("{}: listed twice", r.file)));
            }
        }
        Ok(())
    }
}
