//! Channel maps: the names, units and clock of a real file's channels (INTERFACES.md, "a channel
//! map (TOML) renames them for real files"; issue 9, "Channel maps that can say everything").
//!
//! A map is a TOML file with these optional tables:
//!
//! ```toml
//! [channels]          # canonical name = "name in the file"
//! az_g = "AccZ"
//! ax_g = "Accelerometer/AccX"   # a TDMS channel of one group: "group/channel"
//! t_s = "Time"
//!
//! [scale]             # canonical name = factor
//! az_g = 0.10197162129779283   # m/s^2 to g (1 / 9.80665)
//!
//! [offset]            # canonical name = offset, in the canonical unit
//! az_g = -0.02
//!
//! [calibration]       # canonical name = two points [[value in file, canonical value], ...]
//! ay_g = [[0.5, -1.0], [4.5, 1.0]]   # a voltage-output sensor: 0.5 V is -1 g, 4.5 V is +1 g
//!
//! [time]
//! rate_hz = 10000     # the DAQ sample rate, for a file without a time channel
//! [limits]            # physical ranges (`Limits`): refuse |a| above accel_g, warn of slip above slip_warn
//! accel_g = 20000     # the default
//! slip_warn = 1.0     # the default
//! [csv]               # how delimited text is read (see `CsvOptions`); every key defaults to auto
//! delimiter = ";"
//! decimal = ","
//! ```
//!
//! Keys are the canonical names of [`super::names`] (`t_s`, `ax_g`, `ay_g`, `az_g`, `angle_deg`,
//! `slip`, `fx_n`, `fz_n`, `vx_kmh`); any other key is an error, so a typo cannot silently drop a
//! channel. A canonical name left out of `[channels]` keeps its own name; a file column that a
//! map entry renames away (the file's own `az_g` when `az_g = "AccZ"`) is ignored. Two canonical
//! names may not share one file name.
//!
//! **Names.** A `[channels]` value is kept as written (trimmed). For TDMS a value of the form
//! `"group/channel"` names the channel `channel` of the group `group` (the TDMS reader splits it;
//! a channel name in several groups needs it); CSV and Parquet compare the whole value with the
//! column name.
//!
//! **Values.** A channel's canonical value is `value_in_file * scale + offset`. `scale` defaults
//! to 1 and must be finite and non-zero; `offset` defaults to 0 and must be finite. A
//! `[calibration]` entry gives the same line through two points `[v1, c1]` and `[v2, c2]`
//! (`scale = (c2 - c1) / (v2 - v1)`, `offset = c1 - scale * v1`; finite values, `v1 != v2`,
//! `c1 != c2`) and excludes `[scale]` and `[offset]` entries for that channel. A channel with
//! the default scale and offset is read bit for bit. A `t_s` line applies to a time channel read
//! from the file (e.g. a scale of 0.001 for ms), not to the time a reader computes from a rate or
//! from TDMS `wf_increment`/`wf_start_offset` (which NI defines in seconds).
//!
//! **Time.** `[time] rate_hz` (finite, > 0; no default) is the sample rate of a file without a
//! time channel: sample `i` is at `t_s = i / rate_hz`. A file's own time channel wins over it.
//! The command line's `--rate` replaces the map's ([`ChannelMap::with_rate_hz`]).
//!
//! The map applies to CSV columns, Parquet columns and TDMS channel names (in any group).
//! (Room is left for a `[csv]` table of dialect settings.)

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{names, Limits, RecordingError};

/// Every canonical channel name, in file order.
pub const CANONICAL: [&str; 9] =
    [names::T, names::AX, names::AY, names::AZ, names::ANGLE, names::SLIP, names::FX, names::FZ, names::VX];

/// How a file names, scales and clocks the canonical channels. [`Default`] is the identity:
/// every channel under its canonical name, with scale 1 and offset 0, and no rate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ChannelMap {
    /// Canonical name -> name in the file, for the renamed channels only.
    channels: BTreeMap<String, String>,
    /// Canonical name -> factor, for the scaled channels only.
    scale: BTreeMap<String, f64>,
    /// Canonical name -> offset, for the shifted channels only.
    offset: BTreeMap<String, f64>,
    /// The sample rate of a file without a time channel, Hz.
    rate_hz: Option<f64>,
    /// How CSV and other delimited text is read (the `[csv]` table).
    csv: super::csv_file::CsvOptions,
    /// The physical ranges values are checked against (the `[limits]` table).
    limits: Limits,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    #[serde(default)]
    channels: BTreeMap<String, String>,
    #[serde(default)]
    scale: BTreeMap<String, f64>,
    #[serde(default)]
    offset: BTreeMap<String, f64>,
    #[serde(default)]
    /// Read as nested lists, not `[[f64; 2]; 2]`: serde's fixed-size arrays let extra values
    /// through silently.
    calibration: BTreeMap<String, Vec<Vec<f64>>>,
    #[serde(default)]
    time: TimeTable,
    csv: Option<toml::Table>,
    #[serde(default)]
    limits: LimitsTable,
}

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct LimitsTable {
    accel_g: Option<f64>,
    slip_warn: Option<f64>,
}

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct TimeTable {
    rate_hz: Option<f64>,
}

fn map_err(path: &Path, what: String) -> RecordingError {
    RecordingError::Malformed { path: path.to_path_buf(), what }
}

fn builder_path() -> &'static Path {
    Path::new("channel map")
}

fn check_scale(path: &Path, key: &str, factor: f64) -> Result<f64, RecordingError> {
    if !factor.is_finite() || factor == 0.0 {
        return Err(map_err(path, format!("[scale] {key} = {factor}: a factor must be finite and non-zero")));
    }
    Ok(factor)
}

fn check_offset(path: &Path, key: &str, offset: f64) -> Result<f64, RecordingError> {
    if !offset.is_finite() {
        return Err(map_err(path, format!("[offset] {key} = {offset}: an offset must be finite")));
    }
    Ok(offset)
}

fn check_rate(path: &Path, rate_hz: f64) -> Result<f64, RecordingError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(map_err(path, format!("[time] rate_hz = {rate_hz}: a sample rate must be finite and > 0")));
    }
    Ok(rate_hz)
}

/// The line `(scale, offset)` through the two points `[[v1, c1], [v2, c2]]`.
fn line_through(path: &Path, key: &str, [[v1, c1], [v2, c2]]: [[f64; 2]; 2]) -> Result<(f64, f64), RecordingError> {
    let bad = |why: &str| map_err(path, format!("[calibration] {key} = [[{v1}, {c1}], [{v2}, {c2}]]: {why}"));
    if ![v1, c1, v2, c2].iter().all(|v| v.is_finite()) {
        return Err(bad("the points must be finite"));
    }
    if v1 == v2 {
        return Err(bad("the two file values must differ"));
    }
    if c1 == c2 {
        return Err(bad("the two canonical values must differ"));
    }
    let scale = (c2 - c1) / (v2 - v1);
    let offset = c1 - scale * v1;
    if !(scale.is_finite() && scale != 0.0 && offset.is_finite()) {
        return Err(bad("the line through them overflows"));
    }
    Ok((scale, offset))
}

impl ChannelMap {
    /// Parse a map from TOML text (layout in the module docs). Errors name the bad key or value;
    /// their path is `channel map` (see [`ChannelMap::load`] for the file's own).
    pub fn from_toml(text: &str) -> Result<ChannelMap, RecordingError> {
        Self::parse(text, builder_path())
    }

    /// Read and parse a map file.
    pub fn load(path: &Path) -> Result<ChannelMap, RecordingError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<ChannelMap, RecordingError> {
        let file: MapFile = toml::from_str(text)
            .map_err(|e| map_err(path, format!("channel map: {}", crate::util::toml_message(text, &e))))?;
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
            map.scale.insert(key.to_string(), check_scale(path, key, factor)?);
        }
        for (canonical, &offset) in &file.offset {
            let key = canonical_key(path, "offset", canonical)?;
            map.offset.insert(key.to_string(), check_offset(path, key, offset)?);
        }
        for (canonical, points) in &file.calibration {
            let key = canonical_key(path, "calibration", canonical)?;
            let points = match points.as_slice() {
                [p, q] => match (p.as_slice(), q.as_slice()) {
                    (&[v1, c1], &[v2, c2]) => [[v1, c1], [v2, c2]],
                    _ => return Err(two_points(path, key)),
                },
                _ => return Err(two_points(path, key)),
            };
            for (table, given) in [("scale", &file.scale), ("offset", &file.offset)] {
                if given.contains_key(key) {
                    return Err(map_err(
                        path,
                        format!("[calibration] {key}: also in [{table}] (a calibration gives both scale and offset)"),
                    ));
                }
            }
            let (scale, offset) = line_through(path, key, points)?;
            map.scale.insert(key.to_string(), scale);
            map.offset.insert(key.to_string(), offset);
        }
        if let Some(rate_hz) = file.time.rate_hz {
            map.rate_hz = Some(check_rate(path, rate_hz)?);
        }
        let d = Limits::default();
        let limits = Limits {
            accel_g: file.limits.accel_g.unwrap_or(d.accel_g),
            slip_warn: file.limits.slip_warn.unwrap_or(d.slip_warn),
        };
        limits.check().map_err(|what| map_err(path, what))?;
        map.limits = limits;
        Ok(map)
    }

    /// Rename `canonical` to `in_file` (builder form of a `[channels]` entry).
    pub fn with_channel(mut self, canonical: &str, in_file: &str) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(builder_path(), "channels", canonical)?;
        self.channels.insert(key.to_string(), in_file.to_string());
        Ok(self)
    }

    /// Scale `canonical` by `factor` (builder form of a `[scale]` entry; finite, non-zero).
    pub fn with_scale(mut self, canonical: &str, factor: f64) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(builder_path(), "scale", canonical)?;
        self.scale.insert(key.to_string(), check_scale(builder_path(), key, factor)?);
        Ok(self)
    }

    /// Shift `canonical` by `offset` after its scale (builder form of an `[offset]` entry; finite).
    pub fn with_offset(mut self, canonical: &str, offset: f64) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(builder_path(), "offset", canonical)?;
        self.offset.insert(key.to_string(), check_offset(builder_path(), key, offset)?);
        Ok(self)
    }

    /// Set `canonical`'s scale and offset from two points `[[v1, c1], [v2, c2]]` (builder form of
    /// a `[calibration]` entry; replaces any scale and offset of that channel).
    pub fn with_calibration(mut self, canonical: &str, points: [[f64; 2]; 2]) -> Result<ChannelMap, RecordingError> {
        let key = canonical_key(builder_path(), "calibration", canonical)?;
        let (scale, offset) = line_through(builder_path(), key, points)?;
        self.scale.insert(key.to_string(), scale);
        self.offset.insert(key.to_string(), offset);
        Ok(self)
    }

    /// Set the sample rate of a file without a time channel (builder form of `[time] rate_hz`,
    /// and what `--rate` does: it replaces the map's; finite, > 0).
    pub fn with_rate_hz(mut self, rate_hz: f64) -> Result<ChannelMap, RecordingError> {
        self.rate_hz = Some(check_rate(builder_path(), rate_hz)?);
        Ok(self)
    }

    /// The physical ranges values are checked against (the `[limits]` table; [`Limits::default`]).
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Check values against `limits` (builder form of the `[limits]` table).
    pub fn with_limits(mut self, limits: Limits) -> Result<ChannelMap, RecordingError> {
        limits.check().map_err(|what| map_err(builder_path(), what))?;
        self.limits = limits;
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

    /// The name the file uses for `canonical` (as written in the map: for TDMS possibly
    /// `"group/channel"`).
    pub fn file_name<'a>(&'a self, canonical: &'a str) -> &'a str {
        self.channels.get(canonical).map(String::as_str).unwrap_or(canonical)
    }

    /// The factor applied to `canonical`'s values (1 unless the map scales it).
    pub fn scale(&self, canonical: &str) -> f64 {
        self.scale.get(canonical).copied().unwrap_or(1.0)
    }

    /// The offset added to `canonical`'s scaled values (0 unless the map shifts it).
    pub fn offset(&self, canonical: &str) -> f64 {
        self.offset.get(canonical).copied().unwrap_or(0.0)
    }

    /// The sample rate, Hz, for a file without a time channel (`[time] rate_hz` or `--rate`).
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate_hz
    }

    /// `value * scale + offset` of `canonical` on every value, in place. A channel with scale 1
    /// and offset 0 is left untouched (bit for bit, including `-0.0`); NaN (an empty reference
    /// cell) stays NaN.
    pub fn apply(&self, canonical: &str, values: &mut [f64]) {
        let (s, o) = (self.scale(canonical), self.offset(canonical));
        match (s != 1.0, o != 0.0) {
            (false, false) => {}
            (true, false) => values.iter_mut().for_each(|x| *x *= s),
            (false, true) => values.iter_mut().for_each(|x| *x += o),
            (true, true) => values.iter_mut().for_each(|x| *x = *x * s + o),
        }
    }

    /// [`ChannelMap::apply`] to one value.
    pub fn apply_one(&self, canonical: &str, value: f64) -> f64 {
        let mut v = [value];
        self.apply(canonical, &mut v);
        v[0]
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

    /// In a file of grouped channels (TDMS groups, MDF4 channel groups), given as (group, channel)
    /// names, the one this map names for `slot`: a bare channel name (an error naming the groups
    /// when it is in several), or `"group/channel"`. `group` restricts the search to one group.
    pub(crate) fn resolve_grouped(
        &self,
        path: &Path,
        chans: &[(&str, &str)],
        slot: usize,
        group: Option<&str>,
    ) -> Result<Option<usize>, RecordingError> {
        let Some(&canonical) = CANONICAL.get(slot) else { return Ok(None) };
        let spec = self.file_name(canonical);
        let in_group = |g: &str| group.is_none_or(|want| g == want);
        let bare: Vec<usize> = (0..chans.len())
            .filter(|&k| chans[k].1 == spec && self.slot(chans[k].1) == Some(slot) && in_group(chans[k].0))
            .collect();
        if bare.len() > 1 {
            let groups: Vec<String> = bare.iter().map(|&k| format!("{:?}", chans[k].0)).collect();
            return Err(map_err(
                path,
                format!(
                    "channel {spec} ({canonical}) is in groups {}: name one in the channel map as \"{}/{spec}\"",
                    groups.join(", "),
                    chans[bare[0]].0
                ),
            ));
        }
        if let Some(&k) = bare.first() {
            return Ok(Some(k));
        }
        // `group/channel`: try every `/` (group and channel names may hold one themselves).
        for (i, _) in spec.match_indices('/') {
            let (g, c) = (&spec[..i], &spec[i + 1..]);
            if let Some(k) = chans.iter().position(|&(cg, cn)| cg == g && cn == c && in_group(cg)) {
                return Ok(Some(k));
            }
        }
        Ok(None)
    }
}

fn two_points(path: &Path, key: &str) -> RecordingError {
    map_err(path, format!("[calibration] {key}: expected two points [[value in file, {key}], [value in file, {key}]]"))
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
            "[offset]\naz_g = inf\n",
            "[offset]\naz = 1.0\n",
            "[calibration]\naz_g = [[0.0, 0.0], [0.0, 1.0]]\n",
            "[calibration]\naz_g = [[0.0, 1.0], [2.0, 1.0]]\n",
            "[calibration]\naz_g = [[0.0, 1.0], [2.0, nan]]\n",
            "[calibration]\naz_g = [[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]]\n",
            "[calibration]\naz_g = [[0.0, 1.0, 7.0], [2.0, 3.0]]\n",
            "[calibration]\naz_g = [[0.0, 1.0]]\n",
            "[calibration]\naz_g = [[0.0, 1.0], [2.0, 3.0]]\n[scale]\naz_g = 2.0\n",
            "[calibration]\naz_g = [[0.0, 1.0], [2.0, 3.0]]\n[offset]\naz_g = 2.0\n",
            "[time]\nrate_hz = 0\n",
            "[time]\nrate_hz = -10.0\n",
            "[time]\nrate_hz = nan\n",
            "[time]\nrate = 10000\n",
            "[channels\n",
        ] {
            let e = ChannelMap::from_toml(bad).unwrap_err();
            assert!(matches!(e, RecordingError::Malformed { .. }), "{bad}: {e}");
        }
        // Just inside the range: the smallest positive and a negative factor are valid.
        assert!(ChannelMap::from_toml("[scale]\naz_g = 5e-324\nax_g = -1.0\n").is_ok());
    }

    #[test]
    fn errors_are_one_line_and_name_the_entry() {
        for (bad, needle) in [
            ("[calibration]\naz_g = [[1.0, 0.0], [1.0, 1.0]]\n", "[calibration] az_g"),
            ("[calibration]\naz_g = [[0.0, 1.0], [2.0, 3.0]]\n[scale]\naz_g = 2.0\n", "also in [scale]"),
            ("[time]\nrate_hz = 0\n", "[time] rate_hz = 0"),
            ("[offset]\nax_g = inf\n", "[offset] ax_g = inf"),
            ("[channels]\naz_g = 3\n", "line 2"),
        ] {
            let e = ChannelMap::from_toml(bad).unwrap_err().to_string();
            assert!(e.contains(needle), "{bad}: {e}");
            assert!(!e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn scale_then_offset_and_two_point_calibration() {
        let m = ChannelMap::from_toml("[scale]\naz_g = 2.0\n[offset]\naz_g = -1.0\nax_g = 0.5\n").unwrap();
        let mut v = [0.0, 1.5, f64::NAN];
        m.apply("az_g", &mut v);
        assert_eq!(v[..2], [-1.0, 2.0]);
        assert!(v[2].is_nan());
        assert_eq!(m.apply_one("ax_g", 1.0), 1.5);
        // A voltage-output sensor: 0.5 V is -1 g, 4.5 V is +1 g, so 2.5 V is 0 g.
        let m = ChannelMap::from_toml("[calibration]\nay_g = [[0.5, -1.0], [4.5, 1.0]]\n").unwrap();
        assert_eq!((m.scale("ay_g"), m.offset("ay_g")), (0.5, -1.25));
        assert_eq!(m.apply_one("ay_g", 2.5), 0.0);
        assert_eq!(m.apply_one("ay_g", 4.5), 1.0);
        // The identity leaves the bits alone (-0.0 * 1 + 0 would be +0.0).
        let mut z = [-0.0f64];
        ChannelMap::default().apply("az_g", &mut z);
        assert!(z[0].is_sign_negative());
        let b = ChannelMap::default().with_calibration("ay_g", [[0.5, -1.0], [4.5, 1.0]]).unwrap();
        assert_eq!(b, m);
    }

    #[test]
    fn rate_and_group_names() {
        let m = ChannelMap::from_toml("[time]\nrate_hz = 10000\n[channels]\naz_g = \"Accelerometer/AccZ\"\n").unwrap();
        assert_eq!(m.rate_hz(), Some(10000.0));
        assert_eq!(m.file_name("az_g"), "Accelerometer/AccZ");
        assert_eq!(m.canonical("Accelerometer/AccZ"), Some("az_g"));
        // The command line's rate replaces the map's.
        assert_eq!(m.with_rate_hz(2500.0).unwrap().rate_hz(), Some(2500.0));
        assert_eq!(ChannelMap::default().rate_hz(), None);
        assert!(ChannelMap::default().with_rate_hz(0.0).is_err());
    }
}
