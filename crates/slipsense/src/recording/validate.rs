//! Recording validation (INTERFACES.md, "Recording"): what every reader checks before it hands a
//! [`Recording`] on, and what [`Recording::validate`] checks on one built in memory.
//!
//! In order: samples exist; `az_g` is present (`ax_g` and `ay_g` are optional: a single-axis
//! radial sensor has neither); every DAQ channel present has the time base's length; time strictly increases (`t[i] > t[i-1]`; a gap
//! is a dropout, not an error); every value is finite (channel and sample index named); each
//! reference series has matching lengths, at least one sample, increasing time and finite values.

use std::path::Path;

use super::table::ref_series;
use super::{names, Recording, RecordingError, Series};

impl Recording {
    /// Check the recording (module docs); errors name the run.
    pub fn validate(&self) -> Result<(), RecordingError> {
        self.validate_as(Path::new(&self.name))
    }

    /// [`Recording::validate`] with errors naming `path`.
    pub(crate) fn validate_as(&self, path: &Path) -> Result<(), RecordingError> {
        let p = || path.to_path_buf();
        let n = self.t_s.len();
        if n == 0 {
            return Err(RecordingError::Empty { path: p() });
        }
        if self.az_g.is_empty() {
            return Err(RecordingError::MissingChannel { path: p(), channel: names::AZ.to_string() });
        }
        let optional = [(names::AX, &self.ax_g), (names::AY, &self.ay_g)];
        let mut daq: Vec<(&str, &[f64])> =
            optional.iter().filter_map(|(name, ch)| ch.as_deref().map(|c| (*name, c))).collect();
        daq.push((names::AZ, &self.az_g));
        if let Some(a) = &self.angle_deg {
            daq.push((names::ANGLE, a));
        }
        for &(name, ch) in &daq {
            if ch.len() != n {
                return Err(RecordingError::LengthMismatch {
                    path: p(),
                    channel: name.to_string(),
                    len: ch.len(),
                    expected: n,
                });
            }
        }
        check_time(path, names::T, &self.t_s)?;
        for &(name, ch) in &daq {
            check_finite(path, name, ch)?;
        }
        for (k, s) in ref_series(&self.reference).into_iter().enumerate() {
            if let Some(s) = s {
                check_series(path, names::REFERENCE[k], s)?;
            }
        }
        Ok(())
    }
}

fn check_finite(path: &Path, channel: &str, v: &[f64]) -> Result<(), RecordingError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(RecordingError::NonFinite { path: path.to_path_buf(), channel: channel.to_string(), index }),
        None => Ok(()),
    }
}

fn check_time(path: &Path, channel: &str, t: &[f64]) -> Result<(), RecordingError> {
    check_finite(path, channel, t)?;
    for (i, w) in t.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(RecordingError::TimeNotIncreasing {
                path: path.to_path_buf(),
                channel: channel.to_string(),
                index: i + 1,
                prev: w[0],
                next: w[1],
            });
        }
    }
    Ok(())
}

fn check_series(path: &Path, channel: &str, s: &Series) -> Result<(), RecordingError> {
    if s.values.len() != s.t_s.len() {
        return Err(RecordingError::LengthMismatch {
            path: path.to_path_buf(),
            channel: channel.to_string(),
            len: s.values.len(),
            expected: s.t_s.len(),
        });
    }
    if s.t_s.is_empty() {
        return Err(RecordingError::Malformed {
            path: path.to_path_buf(),
            what: format!("reference channel {channel} has no samples"),
        });
    }
    check_time(path, &format!("{channel} (time)"), &s.t_s)?;
    check_finite(path, channel, &s.values)
}
