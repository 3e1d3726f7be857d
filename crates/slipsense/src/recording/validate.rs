//! Recording validation (INTERFACES.md, "Recording"): what every reader checks before it hands a
//! [`Recording`] on, and what [`Recording::validate`] checks on one built in memory.
//!
//! In order: samples exist; `az_g` is present (`ax_g` and `ay_g` are optional: a single-axis
//! radial sensor has neither); every DAQ channel present has the time base's length; time strictly increases (`t[i] > t[i-1]`; a gap
//! is a dropout, not an error); every value is finite (channel and sample index named); each
//! reference series has matching lengths, at least one sample, increasing time and finite values.
//!
//! **Physical ranges** ([`Limits`], issue 10): an acceleration beyond `±accel_g` (default
//! 20 000 g) is refused, and so is a slip below -1 (the wheel turning backwards). Slip has no
//! upper bound (a spinning wheel), so a slip above `slip_warn` (default 1: the wheel turning at
//! twice the ground speed) is a warning, not an error. A channel map's `[limits]` table sets
//! both.

use std::path::Path;

use super::table::ref_series;
use super::{names, Recording, RecordingError, Series};
use crate::util::Num;

/// The physical ranges a recording's values are checked against (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// An acceleration beyond `±accel_g` is refused, g. Default 20 000 (the simulator reaches
    /// about 9600 g at 400 km/h on a 0.15 m liner); valid: finite, > 0.
    pub accel_g: f64,
    /// A slip above this is warned of. Default 1; valid: finite, >= 0.
    pub slip_warn: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { accel_g: 20_000.0, slip_warn: 1.0 }
    }
}

impl Limits {
    /// No range check (for a recording already checked when it was read).
    pub(crate) const UNCHECKED: Limits = Limits { accel_g: f64::INFINITY, slip_warn: f64::INFINITY };

    /// Check the limits themselves; the error says which is out of its range.
    pub fn check(&self) -> Result<(), String> {
        if !(self.accel_g.is_finite() && self.accel_g > 0.0) {
            return Err(format!("[limits] accel_g = {}: must be finite and > 0", Num(self.accel_g)));
        }
        if !(self.slip_warn.is_finite() && self.slip_warn >= 0.0) {
            return Err(format!("[limits] slip_warn = {}: must be finite and >= 0", Num(self.slip_warn)));
        }
        Ok(())
    }
}

impl Recording {
    /// Check the recording (module docs) against the default [`Limits`]; errors name the run.
    pub fn validate(&self) -> Result<(), RecordingError> {
        self.validate_with(Path::new(&self.name), &Limits::default())
    }

    /// [`Recording::validate`] against other limits (a channel map's `[limits]`).
    pub fn validate_within(&self, limits: &Limits) -> Result<(), RecordingError> {
        self.validate_with(Path::new(&self.name), limits)
    }

    /// The warnings a valid recording deserves under `limits`: a slip above `slip_warn`.
    pub(crate) fn range_warnings(&self, limits: &Limits) -> Vec<String> {
        let Some(s) = &self.reference.slip else { return Vec::new() };
        let over = s.values.iter().filter(|v| **v > limits.slip_warn).count();
        let Some(i) = s.values.iter().position(|v| *v > limits.slip_warn) else { return Vec::new() };
        vec![format!(
            "slip reaches {} at reference sample {i} ({over} samples above {}; a spinning wheel? [limits] slip_warn sets this)",
            Num(s.values[i]),
            Num(limits.slip_warn)
        )]
    }

    /// [`Recording::validate`] with errors naming `path`, against `limits`.
    pub(crate) fn validate_with(&self, path: &Path, limits: &Limits) -> Result<(), RecordingError> {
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
            if name == names::ANGLE {
                check_finite(path, name, ch)?;
            } else {
                check_accel(path, name, ch, limits.accel_g)?;
            }
        }
        for (k, s) in ref_series(&self.reference).into_iter().enumerate() {
            if let Some(s) = s {
                check_series(path, names::REFERENCE[k], s)?;
            }
        }
        if let Some(s) = &self.reference.slip {
            if let Some(index) = s.values.iter().position(|v| *v < -1.0) {
                return Err(RecordingError::OutOfRange {
                    path: path.to_path_buf(),
                    channel: names::SLIP.to_string(),
                    index,
                    value: Num(s.values[index]),
                    range: "slip >= -1 (-1 is a locked wheel)".to_string(),
                });
            }
        }
        Ok(())
    }
}

/// Every value finite and within `±limit` g, in one pass.
fn check_accel(path: &Path, channel: &str, v: &[f64], limit: f64) -> Result<(), RecordingError> {
    let Some(index) = first_where(v, |x| !x.is_finite() || x.abs() > limit) else { return Ok(()) };
    if !v[index].is_finite() {
        return Err(RecordingError::NonFinite { path: path.to_path_buf(), channel: channel.to_string(), index });
    }
    Err(RecordingError::OutOfRange {
        path: path.to_path_buf(),
        channel: channel.to_string(),
        index,
        value: Num(v[index]),
        range: format!("|a| <= {} g ([limits] accel_g in the channel map sets this)", Num(limit)),
    })
}

/// Chunk length of the validation scans: a chunk is judged without early exit, so the test
/// vectorises, and only a chunk that fails is searched for the index. Validation runs on every
/// sample a reader returns.
const CHUNK: usize = 256;

/// The first index `i` with `bad(v[i])`.
pub(crate) fn first_where(v: &[f64], bad: impl Fn(f64) -> bool) -> Option<usize> {
    v.chunks(CHUNK).enumerate().find_map(|(k, c)| {
        c.iter().fold(false, |acc, &x| acc | bad(x)).then(|| k * CHUNK + c.iter().position(|&x| bad(x)).unwrap_or(0))
    })
}

/// The first index `i >= 1` with `v[i] <= v[i - 1]` (time not increasing).
pub(crate) fn first_step_down(v: &[f64]) -> Option<usize> {
    let (prev, cur) = (v.get(..v.len().saturating_sub(1))?, v.get(1..)?);
    prev.chunks(CHUNK).zip(cur.chunks(CHUNK)).enumerate().find_map(|(k, (p, c))| {
        let down = |(a, b): (&f64, &f64)| b <= a;
        p.iter()
            .zip(c)
            .fold(false, |acc, pc| acc | down(pc))
            .then(|| k * CHUNK + 1 + p.iter().zip(c).position(down).unwrap_or(0))
    })
}

fn check_finite(path: &Path, channel: &str, v: &[f64]) -> Result<(), RecordingError> {
    match first_where(v, |x| !x.is_finite()) {
        Some(index) => Err(RecordingError::NonFinite { path: path.to_path_buf(), channel: channel.to_string(), index }),
        None => Ok(()),
    }
}

fn check_time(path: &Path, channel: &str, t: &[f64]) -> Result<(), RecordingError> {
    check_finite(path, channel, t)?;
    match first_step_down(t) {
        Some(i) => Err(RecordingError::TimeNotIncreasing {
            path: path.to_path_buf(),
            channel: channel.to_string(),
            index: i,
            prev: t[i - 1],
            next: t[i],
        }),
        None => Ok(()),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunked_scans_find_the_first_index_as_a_plain_scan_does() {
        for n in [0usize, 1, 2, 255, 256, 257, 600] {
            let base: Vec<f64> = (0..n).map(|i| i as f64).collect();
            assert_eq!(first_where(&base, |x| !x.is_finite()), None);
            assert_eq!(first_step_down(&base), None);
            for at in [0, 1, 254, 255, 256, 257, 511, 599].into_iter().filter(|&i| i < n) {
                let mut v = base.clone();
                v[at] = f64::NAN;
                assert_eq!(first_where(&v, |x| !x.is_finite()), Some(at), "n {n} at {at}");
                v[at] = -1.0;
                let want = v.windows(2).position(|w| w[1] <= w[0]).map(|i| i + 1);
                assert_eq!(first_step_down(&v), want, "n {n} at {at}");
                // A second fault later: the first is reported.
                if at + 300 < n {
                    v[at + 300] = f64::INFINITY;
                    v[at] = f64::NAN;
                    assert_eq!(first_where(&v, |x| !x.is_finite()), Some(at));
                }
            }
        }
    }
}
