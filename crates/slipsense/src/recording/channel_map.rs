//! Channel maps: the names and units of a real file's channels (INTERFACES.md, "a channel map
//! (TOML) renames them for real files").
//!
//! A map is a TOML file with two optional tables:
//!
//! ```toml
//! [channels]          # canonical name = "name in the file"
//! az_g = "AccZ"
//! ax_g = "AccX"
//! t_s = "Time"
//!
//! [scale]             # canonical name = factor; value_canonical = factor * value_in_file
//! az_g = 0.10197162129779283   # m/s^2 to g (1 / 9.80665)
//!
//! [csv]               # how delimited text is read (see `CsvOptions`); every key defaults to auto
//! delimiter = ";"
//! decimal = ","
//! ```
//!
//! Keys are the canonical names of [`super::names`] (`t_s`, `ax_g`, `ay_g`, `az_g`, `angle_deg`,
//! `slip`, `fx_n`, `fz_n`, `vx_kmh`); any other key is an error, so a typo cannot silently drop a
//! channel. A canonical name left out of `[channels]` keeps its own name; a file column that a
//! map entry renames away (the file's own `az_g` when `az_g = "AccZ"`) is ignored. Two canonical
//! names may not share one file name. Scale factors must be finite and non-zero; the default is 1.
//! The map applies to CSV columns, Parquet columns and TDMS channel names (in any group). A `t_s`
//! factor scales a time channel read from the file (e.g. 0.001 for ms), not the time a TDMS
//! reader computes from `wf_increment`/`wf_start_offset`, which NI defines in seconds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{names, RecordingError};

/// Every canonical channel name, in file order.
pub const CANONICAL: [&str; 9] =
    [names::T, names::AX, names::AY, names::AZ, names::ANGLE, names::SLIP, names::FX, names::FZ, names::VX];

/// How a file names and scales the canonical channels. [`Default`] is the identity: every
/// channel under its canonical name, with factor 1.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ChannelMap {
    /// Canonical name -> name in the file, for the renamed channels only.
    channels: BTreeMap<String, String>,
    /// Canonical name -> factor, for the scaled channels only.
    scale: BTreeMap<String, f64>,
    /// How CSV and other delimited text is read (the `[csv]` table).
    csv: super::csv_file::CsvOptions,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    #[serde(default)]
    channels: BTreeMap<String, String>,
    #[serde(default)]
    scale: BTreeMap<String, f64>,
    #[serde(default)]
    csv: Option<toml::Table>,
}

fn map_err(path: &Path, what: String) -> RecordingError {
    RecordingError::Malformed { path: path.to_path_buf(), what }
}

impl ChannelMap {
    /// Parse a map from TOML text (layout in the module docs). Errors name the bad key or value;
    /// their path is `channel map` (see [`ChannelMap::load`] for the file's own).
    pub fn from_toml(text: &str) -> Result<ChannelMap, RecordingError> {
        Self::parse(text, Path::new("channel map"))
    }

    /// Read and parse a map file.
    pub fn load(path: &Path) -> Result<ChannelMap, RecordingError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<ChannelMap, RecordingError> {
        let file: MapFile = toml::from_str(text).map_err(|e| map_err(path, format!("channel map: {e}")))?;
        let mut map = ChannelMap::default();
        if let Some(t) = &file.csv {
            map.csv = super::csv_file::options_from_toml(t, path)?;
        }
        let mut taken: BTreeMap<&str, &str> = BTreeMap::new();
        for (canonical, in_file) in &file.channels {
            let key = canonical_key(path, "channels", canonical)?;
            let in_file = in_file.trim();
            if in_file.is_empty() {
                return Err(map_err(path, format!("[channels] {key}: empty file name")));
            }
            if let Some(other) = taken.insert(in_file, key) {
                return Err(map_err(path, format!("[channels] {other} and {key} both name \"{in_file}\"")));
            }
            map.channels.insert(key.to_string(), in_file.to_string());
        }
        for (canonical, &factor) in &file.scale {
            let key = canonical_key(path, "scale", canonical)?;
            if !factor.is_finite() || factor == 0.0 {
                return Err(map_err(path, format!("[scale] {key} = {factor}: a factor must be finite and non-zero")));
            }
            map.scale.insert(key.to_string(), factor);
        }
        Ok(map)
    }

    /// Rename `canonical` to `in_file` (builder form of a `[channels]` entry).
    pub fn with_channel(mut self, canonical: &str, in_file: &str) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(Path::new("channel map"), "channels", canonical)?;
        self.channels.insert(key.to_string(), in_file.to_string());
        Ok(self)
    }

    /// Scale `canonical` by `factor` (builder form of a `[scale]` entry; finite, non-zero).
    pub fn with_scale(mut self, canonical: &str, factor: f64) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(Path::new("channel map"), "scale", canonical)?;
        if !factor.is_finite() || factor == 0.0 {
            return Err(map_err(
                Path::new("channel map"),
                format!("[scale] {key} = {factor}: a factor must be finite and non-zero"),
            ));
        }
        self.scale.insert(key.to_string(), factor);
        Ok(self)
    }

    /// How delimited text is read (the `[csv]` table; [`super::CsvOptions::default`] detects all).
    pub fn csv(&self) -> &super::csv_file::CsvOptions {
        &self.csv
    }

    /// Read delimited text with `options` (builder form of the `[csv]` table).
    pub fn with_csv(mut self, options: super::csv_file::CsvOptions) -> Result<ChannelMap, RecordingError> {
        options.validate().map_err(|e| map_err(Path::new("channel map"), format!("[csv] {e}")))?;
        self.csv = options;
        Ok(self)
    }

    /// The name the file uses for `canonical`.
    pub fn file_name<'a>(&'a self, canonical: &'a str) -> &'a str {
        self.channels.get(canonical).map(String::as_str).unwrap_or(canonical)
    }

    /// The factor applied to `canonical`'s values (1 unless the map scales it).
    pub fn scale(&self, canonical: &str) -> f64 {
        self.scale.get(canonical).copied().unwrap_or(1.0)
    }

    /// The canonical name of the file's channel `in_file`, if it is one of them.
    pub fn canonical(&self, in_file: &str) -> Option<&'static str> {
        let in_file = in_file.trim();
        if let Some((c, _)) = self.channels.iter().find(|(_, f)| f.as_str() == in_file) {
            return CANONICAL.iter().copied().find(|k| k == c);
        }
        // The file's own canonical name counts unless the map renamed that channel away.
        CANONICAL.iter().copied().find(|&k| k == in_file && !self.channels.contains_key(k))
    }

    /// The canonical channel index (into [`CANONICAL`]) of the file's channel `in_file`.
    pub(crate) fn slot(&self, in_file: &str) -> Option<usize> {
        let c = self.canonical(in_file)?;
        CANONICAL.iter().position(|&k| k == c)
    }
}

fn canonical_key(path: &Path, table: &str, key: &str) -> Result<&'static str, RecordingError> {
    CANONICAL.iter().copied().find(|&k| k == key).ok_or_else(|| RecordingError::Malformed {
        path: PathBuf::from(path),
        what: format!("[{table}] {key}: not a channel name (expected one of {})", CANONICAL.join(", ")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_keeps_canonical_names() {
        let m = ChannelMap::default();
        assert_eq!(m.canonical("az_g"), Some("az_g"));
        assert_eq!(m.canonical("AccZ"), None);
        assert_eq!(m.scale("az_g"), 1.0);
    }

    #[test]
    fn renamed_channel_hides_the_files_own_name() {
        let m = ChannelMap::from_toml("[channels]\naz_g = \"AccZ\"\n[scale]\naz_g = 0.5\n").unwrap();
        assert_eq!(m.canonical("AccZ"), Some("az_g"));
        assert_eq!(m.canonical("az_g"), None);
        assert_eq!(m.file_name("az_g"), "AccZ");
        assert_eq!(m.scale("az_g"), 0.5);
    }

    #[test]
    fn bad_maps_are_errors() {
        for bad in [
            "[channels]\naz = \"AccZ\"\n",
            "[channels]\naz_g = \"A\"\nax_g = \"A\"\n",
            "[channels]\naz_g = \"\"\n",
            "[scale]\naz_g = 0.0\n",
            "[scale]\naz_g = inf\n",
            "[offset]\naz_g = 1.0\n",
            "[channels\n",
        ] {
            let e = ChannelMap::from_toml(bad).unwrap_err();
            assert!(matches!(e, RecordingError::Malformed { .. }), "{bad}: {e}");
        }
        // Just inside the range: the smallest positive and a negative factor are valid.
        assert!(ChannelMap::from_toml("[scale]\naz_g = 5e-324\nax_g = -1.0\n").is_ok());
    }
}
