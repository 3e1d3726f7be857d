//! A campaign: many recordings through the same pre-processing, into one sample set.
//!
//! The glue between the per-recording steps and the commands: which files a directory holds
//! and what the manifest says of each ([`resolve_inputs`]), one recording through
//! [`revolution::preprocess`] ([`process`]), and the union of many ([`combine`]) with the
//! one-line [`Summary`] every command prints.

use std::collections::hash_map::{Entry, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};

use crate::recording::{Manifest, Recording, RecordingError, RunInfo};
use crate::revolution::{self, Features, Gaps, PreprocessConfig, PreprocessError, RunMeta, Skipped};
use crate::samples::{SampleError, SampleSet};

/// One recording to pre-process: its file and its nominal condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// The recording file.
    pub path: PathBuf,
    /// Its run name, data set and nominal condition.
    pub meta: RunMeta,
}

/// The recording extensions a directory is searched for.
pub const RECORDING_EXTENSIONS: [&str; 6] = ["csv", "lvm", "tdms", "parquet", "mf4", "mdf"];

/// The run metadata a manifest entry gives.
pub fn meta_for(info: &RunInfo) -> RunMeta {
    let run = Path::new(&info.file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    RunMeta { run, dataset: info.dataset, vx_kmh: info.vx_kmh, fz_n: info.fz_n, mu: info.mu }
}

/// The run metadata of a simulated run.
pub fn meta_for_spec(spec: &crate::sim::RunSpec) -> RunMeta {
    RunMeta {
        run: spec.name.clone(),
        dataset: Some(spec.dataset),
        vx_kmh: Some(spec.vx_kmh),
        fz_n: Some(spec.fz_n),
        mu: spec.mu_reported,
    }
}

fn meta_without_manifest(path: &Path) -> RunMeta {
    let run = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    RunMeta { run, dataset: None, vx_kmh: None, fz_n: None, mu: None }
}

fn is_recording(path: &Path) -> bool {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    RECORDING_EXTENSIONS.contains(&ext.as_str()) && !name.ends_with(".truth.csv") && !name.starts_with('.')
}

/// The file in which `simulate` records its plan beside the recordings (TOML, every key).
pub const PLAN_FILE: &str = "plan.toml";

/// The simulation plan the inputs came from: the [`PLAN_FILE`] of the folder of every input (a
/// campaign folder, or a recording's folder), when all of them have the same one; `None` when
/// any has none or two differ (samples of two campaigns record no plan).
pub fn campaign_plan(paths: &[PathBuf]) -> Option<String> {
    let mut plan: Option<String> = None;
    for p in paths {
        let dir = if p.is_dir() { p.as_path() } else { p.parent()? };
        let text = std::fs::read_to_string(dir.join(PLAN_FILE)).ok()?;
        match &plan {
            Some(t) if *t != text => return None,
            _ => plan = Some(text),
        }
    }
    plan
}

/// Expand command-line inputs: a directory gives the runs of its `manifest.toml` (or, without
/// one, every recording file in it, in name order); a file is taken as it is, with its entry
/// from a `manifest.toml` beside it when there is one.
pub fn resolve_inputs(paths: &[PathBuf]) -> Result<Vec<Input>, RecordingError> {
    let mut out = Vec::new();
    // The manifests beside file inputs, each loaded once and indexed by file (issue 10,
    // Deliver 7: `preprocess camp/*.csv` loaded it again for every file).
    let mut beside_manifests: HashMap<PathBuf, HashMap<String, RunInfo>> = HashMap::new();
    for p in paths {
        if p.is_dir() {
            let manifest = p.join("manifest.toml");
            if manifest.exists() {
                let m = Manifest::load(&manifest)?;
                for info in &m.runs {
                    out.push(Input { path: p.join(&info.file), meta: meta_for(info) });
                }
            } else {
                let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                    .map_err(|source| RecordingError::Io { path: p.clone(), source })?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|f| f.is_file() && is_recording(f))
                    .collect();
                files.sort();
                if files.is_empty() {
                    return Err(RecordingError::Empty { path: p.clone() });
                }
                out.extend(files.into_iter().map(|f| Input { meta: meta_without_manifest(&f), path: f }));
            }
        } else {
            let beside = p.parent().map(|d| d.join("manifest.toml"));
            let entry = match beside {
                Some(m) if m.exists() => {
                    let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                    let runs = match beside_manifests.entry(m) {
                        Entry::Occupied(e) => e.into_mut(),
                        Entry::Vacant(e) => {
                            let runs = Manifest::load(e.key())?.runs.into_iter().map(|r| (r.file.clone(), r));
                            e.insert(runs.collect())
                        }
                    };
                    runs.get(&name).cloned()
                }
                _ => None,
            };
            let meta = entry.as_ref().map(meta_for).unwrap_or_else(|| meta_without_manifest(p));
            out.push(Input { path: p.clone(), meta });
        }
    }
    Ok(out)
}

/// One recording, pre-processed.
#[derive(Debug, Clone)]
pub struct Processed {
    /// The run.
    pub run: String,
    /// Its samples and patches.
    pub extraction: revolution::Extraction,
    /// What its reader warned of (data left out), one line each naming the file.
    pub warnings: Vec<String>,
}

/// Pre-process one recording.
pub fn process(rec: &Recording, meta: &RunMeta, cfg: &PreprocessConfig) -> Result<Processed, PreprocessError> {
    let extraction = revolution::preprocess(rec, meta, cfg)?;
    Ok(Processed { run: meta.run.clone(), extraction, warnings: Vec::new() })
}

/// What a pre-processing of many recordings found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Recordings read.
    pub recordings: usize,
    /// Revolutions that became samples.
    pub revolutions: usize,
    /// Revolutions skipped, by reason.
    pub skipped: Skipped,
    /// Incomplete revolutions at the recordings' ends (neither samples nor skips).
    pub edge: usize,
    /// The recordings' time gaps, by count and length.
    pub gaps: Gaps,
    /// Raw DAQ samples read.
    pub raw_samples: usize,
    /// The readers' warnings (data left out, e.g. a cut TDMS segment), in input order; not part
    /// of the one-line summary.
    pub warnings: Vec<String>,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.skipped.total();
        write!(f, "{} recordings, {} revolutions, {} skipped", self.recordings, self.revolutions, n)?;
        if n > 0 {
            write!(f, " ({})", self.skipped)?;
        }
        write!(f, ", {} edge", self.edge)?;
        if self.gaps.count > 0 {
            write!(f, ", {}", self.gaps)?;
        }
        Ok(())
    }
}

/// The union of recordings pre-processed with `cfg`: their samples in input order (recording
/// `cfg`), the scalar features of each sample, and the summary.
pub fn combine(items: Vec<Processed>, cfg: &PreprocessConfig) -> (SampleSet, Vec<Features>, Summary) {
    let mut set = SampleSet::new(Vec::new(), cfg.clone());
    let mut features = Vec::new();
    let mut summary = Summary { recordings: items.len(), ..Summary::default() };
    for p in items {
        let e = p.extraction;
        summary.revolutions += e.samples.len();
        summary.skipped.add(&e.skipped);
        summary.edge += e.edge;
        summary.gaps.add(&e.gaps);
        summary.raw_samples += e.n_raw;
        summary.warnings.extend(p.warnings);
        features.extend(e.patches.iter().map(|p| p.features));
        set.rows.extend(e.samples);
    }
    (set, features, summary)
}

pub use crate::samples::FEATURE_COLUMNS;

/// Write samples (CSV or Parquet by extension), with the scalar features as extra columns when
/// given (one per sample, in order).
pub fn write_samples(path: &Path, set: &SampleSet, features: Option<&Vec<Features>>) -> Result<(), SampleError> {
    match features {
        None => set.write(path),
        Some(fs) => {
            let cols: Vec<(&str, Vec<f64>)> = vec![
                (FEATURE_COLUMNS[0], fs.iter().map(|f| f.z_min).collect()),
                (FEATURE_COLUMNS[1], fs.iter().map(|f| f.z_lp).collect()),
                (FEATURE_COLUMNS[2], fs.iter().map(|f| f.z_tp).collect()),
                (FEATURE_COLUMNS[3], fs.iter().map(|f| f.z_diff).collect()),
                (FEATURE_COLUMNS[4], fs.iter().map(|f| f.patch_deg).collect()),
                (FEATURE_COLUMNS[5], fs.iter().map(|f| f.patch_s).collect()),
            ];
            set.write_with(path, &cols)
        }
    }
}

/// Write predictions (INTERFACES.md "Predictions"): `run, dataset, revolution, t_s, slip,
/// slip_pred`, atomically.
pub fn write_predictions(path: &Path, set: &SampleSet, pred: &[f64]) -> Result<(), SampleError> {
    let io = |source| SampleError::Io { path: path.to_path_buf(), source };
    crate::util::write_atomic(path, |w| {
        writeln!(w, "run,dataset,revolution,t_s,slip,slip_pred")?;
        for (s, p) in set.rows.iter().zip(pred) {
            let ds = s.dataset.map(|d| d.to_string()).unwrap_or_default();
            let slip = s.slip.map(|v| v.to_string()).unwrap_or_default();
            writeln!(w, "{},{},{},{},{},{}", s.run, ds, s.revolution, s.t_s, slip, p)?;
        }
        Ok(())
    })
    .map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::MANIFEST_LOADS as LOADS;

    #[test]
    fn files_beside_a_manifest_load_it_once() {
        let dir = tempfile::tempdir().unwrap();
        let info = |i: usize| RunInfo {
            file: format!("ds2_{i}kmh_4020n.csv"),
            dataset: Some(2),
            vx_kmh: Some(i as f64),
            fz_n: Some(4020.0),
            mu: None,
        };
        let manifest = Manifest { runs: (1..=200).map(info).collect() };
        manifest.write(&dir.path().join("manifest.toml")).unwrap();
        let mut files: Vec<PathBuf> = manifest.runs.iter().map(|r| dir.path().join(&r.file)).collect();
        files.push(dir.path().join("not_listed.csv"));
        LOADS.with(|c| c.set(0));
        let inputs = resolve_inputs(&files).unwrap();
        // issue 10, cause 10: one load per file before (2000 files took 22 s)
        assert_eq!(LOADS.with(|c| c.get()), 1);
        assert_eq!(inputs.len(), 201);
        assert_eq!(inputs[149].meta, meta_for(&info(150)));
        assert_eq!(inputs[200].meta.dataset, None);
    }
}
