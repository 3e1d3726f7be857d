//! What a plan costs before it is simulated (issue 10, "Plans checked for what they cost").
//!
//! A run's length in DAQ samples follows from the plan alone (its revolutions at the effective
//! radius and belt speed, or its duration, times `daq_hz`), so `simulate` can refuse a plan that
//! would not fit in memory or on disk before it allocates anything. The estimates:
//!
//! - **memory**: [`BYTES_PER_SAMPLE_IN_MEMORY`] per DAQ sample of the runs simulated at the same
//!   time (the `threads` longest runs), measured as about 197 bytes on a 3600 s, 10 kHz run;
//! - **disk**: per DAQ sample, [`bytes_per_sample_written`] of the format (measured on the paper
//!   campaign: 81.6 bytes for CSV with its truth files, 44.1 for TDMS, 35.9 for Parquet, rounded
//!   up).
//!
//! [`PlanCost::check`] refuses a plan above [`MEMORY_CAP_BYTES`] or above the free space of the
//! output's file system. Streaming a run in bounded memory would lift the memory cap; that is a
//! later step.

use std::path::Path;

use super::plan::{Plan, RunLength, RunSpec};
use super::rig;
use super::tire::PatchGeometry;
use crate::recording::Format;

/// Bytes of memory per DAQ sample while a run is simulated and written.
pub const BYTES_PER_SAMPLE_IN_MEMORY: f64 = 200.0;

/// The most memory `simulate` may plan to use: 8 GiB (a third of this project's 24 GiB machines).
pub const MEMORY_CAP_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;

/// Bytes written per DAQ sample, recording and truth file together.
pub fn bytes_per_sample_written(format: Format) -> f64 {
    match format {
        Format::Csv => 90.0,
        Format::Tdms => 48.0,
        Format::Parquet => 48.0,
        // Never written (MDF4 is read only); as TDMS, its nearest layout.
        Format::Mdf4 => 48.0,
    }
}

/// The DAQ samples of one run of `plan` (an estimate within a revolution; `inf` for a run that
/// would never end, such as a belt speed of 1e-9 km/h).
pub fn run_samples(plan: &Plan, spec: &RunSpec) -> f64 {
    let re = PatchGeometry::new(&plan.tire, spec.fz_n, spec.vx_kmh).effective_radius_m;
    let run_s = match (&spec.speed_programme, spec.length) {
        (None, RunLength::Duration(s)) => s,
        (p, length) => rig::nominal_run_s(p.as_ref(), spec.vx_kmh, length, re),
    };
    let n = run_s * plan.daq_hz + 1.0;
    if n.is_nan() {
        f64::INFINITY
    } else {
        n
    }
}

/// What simulating a plan would take (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCost {
    /// DAQ samples over every run.
    pub samples: f64,
    /// Peak memory, bytes: the `threads` longest runs at once.
    pub memory_bytes: f64,
    /// Bytes written (recordings and truth files).
    pub written_bytes: f64,
}

impl PlanCost {
    /// The cost of `plan` written in `format`, with `threads` runs simulated at once.
    pub fn of(plan: &Plan, format: Format, threads: usize) -> PlanCost {
        let mut lengths: Vec<f64> = plan.runs().iter().map(|s| run_samples(plan, s)).collect();
        lengths.sort_by(|a, b| b.total_cmp(a));
        let samples: f64 = lengths.iter().sum();
        let at_once: f64 = lengths.iter().take(threads.max(1)).sum();
        PlanCost {
            samples,
            memory_bytes: at_once * BYTES_PER_SAMPLE_IN_MEMORY,
            written_bytes: samples * bytes_per_sample_written(format),
        }
    }

    /// `Err` with a one-line reason when the plan needs more than [`MEMORY_CAP_BYTES`], or more
    /// than `free_bytes` on disk (when known).
    pub fn check(&self, free_bytes: Option<u64>) -> Result<(), String> {
        if self.memory_bytes > MEMORY_CAP_BYTES {
            return Err(format!(
                "the plan needs about {} of memory ({} DAQ samples), above the cap of {}",
                human(self.memory_bytes),
                count(self.samples),
                human(MEMORY_CAP_BYTES)
            ));
        }
        if let Some(free) = free_bytes {
            if self.written_bytes > free as f64 {
                return Err(format!(
                    "the plan writes about {} ({} DAQ samples), more than the {} free on the output's disk",
                    human(self.written_bytes),
                    count(self.samples),
                    human(free as f64)
                ));
            }
        }
        Ok(())
    }
}

/// Bytes in binary units, e.g. `1.2 PiB`, `7.1 GiB` (exponent form past EiB).
fn human(b: f64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b;
    for u in UNITS {
        if v < 1024.0 {
            return format!("{v:.1} {u}");
        }
        v /= 1024.0;
    }
    format!("{b:.1e} B")
}

/// A count, in exponent form when huge.
fn count(n: f64) -> String {
    if n < 1e12 {
        format!("{n:.0}")
    } else {
        format!("{n:.2e}")
    }
}

/// Bytes available to an unprivileged user on the file system that holds `path` (or its nearest
/// existing ancestor); `None` when that cannot be asked.
pub fn available_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let mut p = path.to_path_buf();
    while !p.exists() {
        p = match p.parent() {
            Some(q) if !q.as_os_str().is_empty() => q.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        };
    }
    let c = std::ffi::CString::new(p.as_os_str().as_bytes()).ok()?;
    // SAFETY: `statvfs` is plain old data, valid when zeroed, and only written by the call.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path that outlives the call; `s` is a valid out-pointer.
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut s) };
    // the fields' widths differ between platforms (u64 here, u32 on some)
    #[allow(clippy::useless_conversion)]
    let (blocks, size) = (u64::from(s.f_bavail), u64::from(s.f_frsize));
    (rc == 0).then(|| blocks.saturating_mul(size))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(body: &str) -> Plan {
        Plan::from_toml(body).unwrap()
    }

    const STEPS: &str = "programme = { kind = \"steps\", levels = [-0.02, 0.03] }\n";

    #[test]
    fn the_paper_campaign_estimate_is_close_to_what_it_simulates() {
        // the paper campaign has 4 119 661 DAQ samples (simulate's summary line)
        let c = PlanCost::of(&Plan::paper(), Format::Csv, 2);
        assert!((c.samples / 4_119_661.0 - 1.0).abs() < 0.01, "{}", c.samples);
        assert!(c.check(Some(u64::MAX)).is_ok());
        assert!(c.memory_bytes < 200.0 * 4_119_661.0);
    }

    #[test]
    fn the_issue_plans_are_refused_before_anything_is_allocated() {
        let slow = format!("[[dataset]]\nid = 1\nspeeds_kmh = [1e-9]\nloads_n = [4020.0]\nrevolutions = 2\n{STEPS}");
        let long_fast = format!(
            "daq_hz = 1e6\nrig_hz = 1000.0\n[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nduration_s = 3600.0\n{STEPS}"
        );
        let many =
            format!("[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nrevolutions = 10000000\n{STEPS}");
        for text in [slow, long_fast, many] {
            let p = match Plan::from_toml(&text) {
                Ok(p) => p,
                Err(e) => panic!("{e}: {text}"),
            };
            let e = PlanCost::of(&p, Format::Csv, 2).check(None).unwrap_err();
            assert!(e.contains("of memory") && e.contains("above the cap of 8.0 GiB"), "{e}");
            assert_eq!(e.lines().count(), 1);
            assert!(e.len() < 200, "{e}");
        }
    }

    #[test]
    fn a_plan_that_fits_in_memory_but_not_on_disk_is_refused() {
        let p =
            plan(&format!("[[dataset]]\nid = 1\nspeeds_kmh = [60.0]\nloads_n = [4020.0]\nduration_s = 60.0\n{STEPS}"));
        let c = PlanCost::of(&p, Format::Csv, 2);
        assert!((c.samples - 600_001.0).abs() < 1.0, "{}", c.samples);
        assert!(c.check(Some(1 << 40)).is_ok());
        let e = c.check(Some(1 << 20)).unwrap_err();
        assert!(e.contains("more than the 1.0 MiB free"), "{e}");
    }

    #[test]
    fn free_space_is_known_for_an_existing_and_a_new_folder() {
        let d = tempfile::tempdir().unwrap();
        assert!(available_bytes(d.path()).is_some_and(|b| b > 0));
        assert!(available_bytes(&d.path().join("not/yet/made")).is_some());
    }
}
