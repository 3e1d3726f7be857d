//! The pre-processing settings that travel with samples and models (INTERFACES.md, "Samples":
//! the settings that made the samples travel with them; `predict` compares them with the
//! model's).
//!
//! A [`PreprocessConfig`] is stored as one JSON document with a format version,
//! `{"format_version": 1, "preprocess": {"filter_order": 4, "cutoff_hz": 400.0, ...}}`:
//! - in a samples CSV's sidecar `SAMPLES.csv.json` ([`sidecar_path`]);
//! - in a samples Parquet file's key-value metadata under [`PARQUET_KEY`];
//! - in a model file, as its `preprocess` field (the config alone: the model file has its own
//!   version).
//!
//! Reading refuses another format version and unknown settings; a missing setting takes its
//! default (so a file written before a setting existed reads as made with its default).
//!
//! [`PreprocessConfig::set`] overrides one setting by name (`slipsense preprocess --set
//! key=value`), [`PreprocessConfig::differences`] and [`check_same`] compare two configs setting
//! by setting.

use std::path::{Path, PathBuf};

/// The format version of the config document this build reads and writes.
pub const CONFIG_FORMAT_VERSION: u32 = 1;

/// The Parquet key-value metadata key of the config document.
pub const PARQUET_KEY: &str = "slipsense.preprocess";

/// The sidecar of a samples CSV: `SAMPLES.csv` -> `SAMPLES.csv.json`.
pub fn sidecar_path(samples_csv: &Path) -> PathBuf {
    let mut name = samples_csv.as_os_str().to_os_string();
    name.push(".json");
    PathBuf::from(name)
}

/// Pre-processing settings (METHOD.md §3). Every field has a documented default and valid range,
/// checked by [`PreprocessConfig::validate`], or once by [`PreprocessConfig::check`], whose
/// [`CheckedConfig`] the per-revolution steps take.
///
/// It travels with the samples it made and the models trained on them, as JSON
/// ([`crate::config`]): a missing field takes its default, an unknown field is refused.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PreprocessConfig {
    /// Butterworth order. Default 4 (METHOD.md §3.1); valid 1..=12.
    pub filter_order: usize,
    /// Low-pass cut-off, Hz. Default 400 (the paper); valid: finite, > 0, and below half the
    /// recording's sample rate (checked per recording).
    pub cutoff_hz: f64,
    /// Half-width of the angle window, deg. Default 35 (the paper); valid 5..=90. The window holds
    /// [`crate::samples::N_ANGLES`] = 20 angles, the centres of 20 equal intervals.
    pub window_half_deg: f64,
    /// Smallest accepted patch width D - B, deg. Default 3; valid: > 0 and < `patch_max_deg`.
    pub patch_min_deg: f64,
    /// Largest accepted patch width D - B, deg. Default 40; valid: > `patch_min_deg`, <= 180.
    pub patch_max_deg: f64,
    /// A time step larger than this many median steps is a gap. Default 1.5; valid (1, 1000].
    pub gap_factor: f64,
    /// Acceleration magnitude, g, at or above which a raw sample counts as saturated. Default
    /// `None` (only the clip-run test); valid: finite and > 0.
    pub saturation_g: Option<f64>,
    /// A run of at least this many identical raw samples at a channel's maximum or minimum is
    /// clipping. Default 5; valid 2..=100000.
    pub clip_run: usize,
}

impl Default for PreprocessConfig {
    fn default() -> Self {
        PreprocessConfig {
            filter_order: 4,
            cutoff_hz: 400.0,
            window_half_deg: 35.0,
            patch_min_deg: 3.0,
            patch_max_deg: 40.0,
            gap_factor: 1.5,
            saturation_g: None,
            clip_run: 5,
        }
    }
}

impl PreprocessConfig {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad =
            |name: &'static str, value: f64, range: &'static str| Err(ConfigError::OutOfRange { name, value, range });
        if !(1..=12).contains(&self.filter_order) {
            return bad("filter_order", self.filter_order as f64, "1..=12");
        }
        if !(self.cutoff_hz.is_finite() && self.cutoff_hz > 0.0) {
            return bad("cutoff_hz", self.cutoff_hz, "> 0 and < fs/2");
        }
        if !(5.0..=90.0).contains(&self.window_half_deg) {
            return bad("window_half_deg", self.window_half_deg, "5..=90");
        }
        if !(self.patch_min_deg > 0.0 && self.patch_min_deg < self.patch_max_deg) {
            return bad("patch_min_deg", self.patch_min_deg, "> 0 and < patch_max_deg");
        }
        if self.patch_max_deg.is_nan() || self.patch_max_deg > 180.0 {
            return bad("patch_max_deg", self.patch_max_deg, "> patch_min_deg and <= 180");
        }
        if !(self.gap_factor > 1.0 && self.gap_factor <= 1000.0) {
            return bad("gap_factor", self.gap_factor, "(1, 1000]");
        }
        if let Some(s) = self.saturation_g {
            if !(s.is_finite() && s > 0.0) {
                return bad("saturation_g", s, "finite and > 0");
            }
        }
        if !(2..=100_000).contains(&self.clip_run) {
            return bad("clip_run", self.clip_run as f64, "2..=100000");
        }
        Ok(())
    }

    /// Check every field once: the [`CheckedConfig`] that the steps take.
    pub fn check(&self) -> Result<CheckedConfig, ConfigError> {
        self.validate()?;
        Ok(CheckedConfig(self.clone()))
    }
}

/// A [`PreprocessConfig`] whose every field is in range ([`PreprocessConfig::check`]), so that
/// what takes one (the per-revolution steps, the online path) need not check it again.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedConfig(PreprocessConfig);

impl std::ops::Deref for CheckedConfig {
    type Target = PreprocessConfig;
    fn deref(&self) -> &PreprocessConfig {
        &self.0
    }
}

/// Errors of reading, setting and comparing pre-processing configs.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A setting name that `PreprocessConfig` does not have.
    #[error("unknown pre-processing setting {key}; valid: {valid}")]
    UnknownSetting {
        /// The name given.
        key: String,
        /// The valid names, comma-separated.
        valid: String,
    },
    /// A value that does not parse as the setting's type.
    #[error("pre-processing setting {key} = {value}: {what}")]
    BadValue {
        /// The setting.
        key: String,
        /// The value as given.
        value: String,
        /// What is wrong.
        what: String,
    },
    /// A value outside its documented range.
    #[error("preprocess setting {name} = {value} is outside its valid range {range}")]
    OutOfRange {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        range: &'static str,
    },
    /// A config document that does not parse.
    #[error("not a slipsense pre-processing config: {what}")]
    BadDocument {
        /// What is wrong.
        what: String,
    },
    /// A config document of another format version.
    #[error("pre-processing config format version {found}, this slipsense reads version {expected}")]
    Version {
        /// The document's version.
        found: u64,
        /// This build's version.
        expected: u32,
    },
    /// Two configs differ (e.g. samples and a model).
    #[error("samples were made with {samples}, the model with {model}")]
    Mismatch {
        /// The differing settings of the samples, e.g. `cutoff_hz = 300`.
        samples: String,
        /// The same settings of the model, e.g. `cutoff_hz = 400`.
        model: String,
    },
}

/// One setting that differs between two configs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Difference {
    /// The setting's name, as in the JSON and for `--set`.
    pub name: String,
    /// Its value in the first config, formatted (`none` for an unset option).
    pub left: String,
    /// Its value in the second config.
    pub right: String,
}

/// The config as a JSON object of its settings, in name order.
fn settings(cfg: &PreprocessConfig) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(cfg) {
        Ok(serde_json::Value::Object(m)) => m,
        // Serialising a struct of numbers cannot fail or give anything but an object.
        _ => serde_json::Map::new(),
    }
}

/// A setting's value as a person reads it: `400` rather than `400.0`, `none` for null.
fn show(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "none".to_string(),
        serde_json::Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (None, Some(i), _) => i.to_string(),
            (None, None, Some(f)) => f.to_string(),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

impl PreprocessConfig {
    /// The names of every setting, in name order (the keys of `--set`).
    pub fn setting_names() -> Vec<String> {
        settings(&PreprocessConfig::default()).keys().cloned().collect()
    }

    /// Override the setting `key` with `value` (a number, or `none` for an optional setting),
    /// then validate the whole config. On error `self` is unchanged.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        let mut m = settings(self);
        let Some(slot) = m.get_mut(key) else {
            return Err(ConfigError::UnknownSetting {
                key: key.to_string(),
                valid: PreprocessConfig::setting_names().join(", "),
            });
        };
        let bad = |what: String| ConfigError::BadValue { key: key.to_string(), value: value.to_string(), what };
        let v = value.trim();
        *slot = if v.eq_ignore_ascii_case("none") || v.eq_ignore_ascii_case("null") {
            serde_json::Value::Null
        } else {
            match serde_json::from_str::<serde_json::Value>(v) {
                Ok(n @ serde_json::Value::Number(_)) => n,
                Ok(serde_json::Value::Bool(b)) => serde_json::Value::Bool(b),
                _ => return Err(bad("not a number".to_string())),
            }
        };
        let next: PreprocessConfig =
            serde_json::from_value(serde_json::Value::Object(m)).map_err(|e| bad(e.to_string()))?;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// The settings whose values differ between `self` (left) and `other` (right), in name
    /// order; empty when the configs are equal. Values compare exactly (a config read
    /// back from JSON is bit-equal to the one written).
    pub fn differences(&self, other: &PreprocessConfig) -> Vec<Difference> {
        let (a, b) = (settings(self), settings(other));
        a.iter()
            .filter_map(|(name, va)| {
                let vb = b.get(name).unwrap_or(&serde_json::Value::Null);
                (va != vb).then(|| Difference { name: name.clone(), left: show(va), right: show(vb) })
            })
            .collect()
    }

    /// The config document (JSON with the format version) of this config.
    pub fn to_document(&self) -> String {
        let doc = serde_json::json!({ "format_version": CONFIG_FORMAT_VERSION, "preprocess": settings(self) });
        let mut s = serde_json::to_string_pretty(&doc).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Parse a config document: its version first, then the settings (unknown ones refused,
    /// missing ones default), then their ranges.
    pub fn from_document(text: &str) -> Result<PreprocessConfig, ConfigError> {
        let bad = |what: String| ConfigError::BadDocument { what };
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let serde_json::Value::Object(mut doc) = value else {
            return Err(bad("expected a JSON object".to_string()));
        };
        let found = doc
            .get("format_version")
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| bad("no format_version".to_string()))?;
        if found != u64::from(CONFIG_FORMAT_VERSION) {
            return Err(ConfigError::Version { found, expected: CONFIG_FORMAT_VERSION });
        }
        let settings = doc.remove("preprocess").ok_or_else(|| bad("no preprocess settings".to_string()))?;
        if let Some(k) = doc.keys().find(|k| k.as_str() != "format_version") {
            return Err(bad(format!("unknown field {k}")));
        }
        let cfg: PreprocessConfig = serde_json::from_value(settings).map_err(|e| bad(format!("preprocess: {e}")))?;
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Check that samples made with `samples` may go through a model trained on samples made with
/// `model`: an error naming every setting that differs, e.g. `samples were made with
/// cutoff_hz = 300, the model with cutoff_hz = 400`. (The online estimator needs no check: it
/// pre-processes with the model's config.)
pub fn check_same(samples: &PreprocessConfig, model: &PreprocessConfig) -> Result<(), ConfigError> {
    let d = samples.differences(model);
    if d.is_empty() {
        return Ok(());
    }
    let side = |f: fn(&Difference) -> &str| d.iter().map(|x| format!("{} = {}", x.name, f(x))).collect::<Vec<_>>();
    Err(ConfigError::Mismatch { samples: side(|x| &x.left).join(", "), model: side(|x| &x.right).join(", ") })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn document_round_trips_bit_exactly() {
        let cfg = PreprocessConfig { cutoff_hz: 0.1 + 0.2, saturation_g: Some(49.999_999_999_3), ..Default::default() };
        let back = PreprocessConfig::from_document(&cfg.to_document()).unwrap();
        assert_eq!(back, cfg);
        assert!(back.differences(&cfg).is_empty());
    }

    #[test]
    fn missing_settings_default_and_unknown_ones_are_refused() {
        let cfg =
            PreprocessConfig::from_document(r#"{"format_version": 1, "preprocess": {"cutoff_hz": 300}}"#).unwrap();
        assert_eq!(cfg, PreprocessConfig { cutoff_hz: 300.0, ..Default::default() });
        let e = PreprocessConfig::from_document(r#"{"format_version": 1, "preprocess": {"cutof_hz": 300}}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("cutof_hz"), "{e}");
        let e = PreprocessConfig::from_document(r#"{"format_version": 2, "preprocess": {}}"#).unwrap_err();
        assert!(matches!(e, ConfigError::Version { found: 2, .. }), "{e}");
        let e = PreprocessConfig::from_document(r#"{"format_version": 1, "preprocess": {"filter_order": 0}}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("filter_order"), "{e}");
        assert!(PreprocessConfig::from_document("{\"format_version\": 1, \"preprocess\": {").is_err());
    }

    #[test]
    fn set_parses_validates_and_leaves_self_on_error() {
        let mut c = PreprocessConfig::default();
        c.set("cutoff_hz", "300").unwrap();
        c.set("filter_order", "6").unwrap();
        c.set("saturation_g", "45.5").unwrap();
        assert_eq!((c.cutoff_hz, c.filter_order, c.saturation_g), (300.0, 6, Some(45.5)));
        c.set("saturation_g", "none").unwrap();
        assert_eq!(c.saturation_g, None);
        let before = c.clone();
        for (k, v, needle) in [
            ("cutoff", "300", "unknown pre-processing setting cutoff"),
            ("filter_order", "4.5", "filter_order = 4.5"),
            ("filter_order", "0", "filter_order"),
            ("cutoff_hz", "abc", "not a number"),
            ("window_half_deg", "100", "window_half_deg"),
            ("filter_order", "none", "filter_order = none"),
        ] {
            let e = c.set(k, v).unwrap_err().to_string();
            assert!(e.contains(needle), "{k}={v}: {e}");
            assert!(!e.contains('\n'));
            assert_eq!(c, before);
        }
    }

    #[test]
    fn check_same_names_each_differing_setting() {
        let model = PreprocessConfig::default();
        assert!(check_same(&model, &model).is_ok());
        let samples = PreprocessConfig { cutoff_hz: 300.0, ..Default::default() };
        let e = check_same(&samples, &model).unwrap_err().to_string();
        assert_eq!(e, "samples were made with cutoff_hz = 300, the model with cutoff_hz = 400");
        let samples = PreprocessConfig { window_half_deg: 30.5, saturation_g: Some(50.0), ..Default::default() };
        let e = check_same(&samples, &model).unwrap_err().to_string();
        assert_eq!(
            e,
            "samples were made with saturation_g = 50, window_half_deg = 30.5, \
             the model with saturation_g = none, window_half_deg = 35"
        );
    }
}
