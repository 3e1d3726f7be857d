//! `slipsense analyze`: the data-analysis figures of the paper's section III (Figs. 6-13, 15,
//! 17) from a campaign directory, recording files or a samples file, and the same figures for
//! `reproduce`.
//!
//! Input forms:
//! - a campaign directory (with `manifest.toml`, or every recording in it) or recording files:
//!   every figure. All recordings are pre-processed; the few runs the recording figures use are
//!   read again for their per-revolution curves (so memory stays at one recording at a time).
//! - one samples file (`.csv` / `.parquet` with the `az_00 ..` window columns): the figures that
//!   samples can give (Figs. 7-9, 11, 12, and 13 when `fx_n` is present). The features are the
//!   file's `z_min, z_lp, z_tp, z_diff` columns (`preprocess --features`) when present, else
//!   computed from the 20-point window ([`slipsense::analysis::window_features`]).
//!
//! Output: `STEM.svg` and `STEM.png` per figure (stems in
//! [`slipsense::report::analysis::FIGURE_STEMS`]), `analysis.json` (the statement checks and the
//! skipped figures with reasons) and `index.html` (the figures alone, self-contained).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use slipsense::analysis;
use slipsense::campaign;
use slipsense::recording;
use slipsense::report::analysis::{build, AnalysisData, AnalysisFigures, Picks, RecordingCurves};
use slipsense::report::{write_figure, Figure, Report};
use slipsense::revolution::{Features, PreprocessConfig};
use slipsense::samples::SampleSet;
use slipsense::sim::{self, Plan};

#[derive(Args)]
pub struct AnalyzeArgs {
    /// A campaign directory, recording files, or one samples file (.csv/.parquet).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// A channel map (TOML) for recordings whose channels have other names.
    #[arg(long)]
    channels: Option<PathBuf>,
    /// Output directory (created if absent).
    #[arg(long)]
    out: PathBuf,
}

/// Whether `path` is a samples file rather than a recording: a CSV whose header names the window
/// columns, or a Parquet file that reads as samples.
fn is_samples_file(path: &Path) -> bool {
    if !path.is_file() {
        return false;
    }
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    match ext.as_str() {
        "csv" => {
            use std::io::BufRead;
            let Ok(f) = std::fs::File::open(path) else { return false };
            let mut line = String::new();
            let _ = std::io::BufReader::new(f).read_line(&mut line);
            line.split(',').any(|c| c.trim().trim_matches('"') == "az_00")
        }
        "parquet" | "pq" => SampleSet::read(path).is_ok(),
        _ => false,
    }
}

/// The features of a samples file: its feature columns when present, else from the window.
fn samples_features(set: &SampleSet, extra: &[(String, Vec<f64>)]) -> (Vec<Features>, bool) {
    let col = |name: &str| extra.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    match (col("z_min"), col("z_lp"), col("z_tp")) {
        (Some(zmin), Some(zlp), Some(ztp)) => {
            let zdiff = col("z_diff");
            let patch = col("patch_deg");
            let f = (0..set.rows.len())
                .map(|i| {
                    let g = |v: Option<&Vec<f64>>| v.and_then(|v| v.get(i).copied()).unwrap_or(f64::NAN);
                    let (a, b, c) = (g(Some(zmin)), g(Some(zlp)), g(Some(ztp)));
                    let d = zdiff.map_or(b - c, |_| g(zdiff));
                    Features { z_min: a, z_lp: b, z_tp: c, z_diff: d, patch_deg: g(patch), patch_s: g(col("patch_s")) }
                })
                .collect();
            (f, false)
        }
        _ => (set.rows.iter().map(|s| analysis::window_features(&s.az)).collect(), true),
    }
}

/// Write every figure (SVG + PNG), `analysis.json` and `index.html` into `out`.
fn write_all(out: &Path, figs: &AnalysisFigures, what: &str) -> Result<()> {
    for (stem, fig, _) in &figs.figures {
        write_figure(out, stem, fig)?;
    }
    let json = serde_json::json!({
        "figures": figs.figures.iter().map(|f| f.0.clone()).collect::<Vec<_>>(),
        "skipped": figs.skipped.iter().map(|(s, r)| serde_json::json!({"figure": s, "reason": r})).collect::<Vec<_>>(),
        "checks": figs.checks,
    });
    let p = out.join("analysis.json");
    std::fs::write(&p, serde_json::to_vec_pretty(&json)?).with_context(|| format!("writing {}", p.display()))?;
    let mut html = Report::new("slipsense: data analysis (paper section III)");
    html.paragraph(format!("The data-analysis figures of Xu et al., section III, drawn from {what}."));
    for (_, fig, caption) in &figs.figures {
        html.figure(fig, caption.clone())?;
    }
    if !figs.skipped.is_empty() {
        html.key_values("Skipped figures", figs.skipped.clone());
    }
    html.write(&out.join("index.html"))?;
    Ok(())
}

fn summary_line(figs: &AnalysisFigures, out: &Path) -> String {
    let mut s = format!(
        "{} figures ({}) written to {}",
        figs.figures.len(),
        figs.figures.iter().map(|f| f.0.as_str()).collect::<Vec<_>>().join(", "),
        out.display()
    );
    if figs.skipped.is_empty() {
        s.push_str("; none skipped");
    } else {
        let list: Vec<String> = figs.skipped.iter().map(|(f, r)| format!("{f} ({r})")).collect();
        s.push_str(&format!("; skipped: {}", list.join(", ")));
    }
    s
}

pub fn analyze(a: AnalyzeArgs) -> Result<String> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    if a.inputs.len() == 1 && is_samples_file(&a.inputs[0]) {
        let path = &a.inputs[0];
        let (set, extra) = SampleSet::read_with(path)?;
        if set.rows.is_empty() {
            bail!("{}: no samples", path.display());
        }
        let (features, from_window) = samples_features(&set, &extra);
        let data = AnalysisData {
            samples: set,
            features,
            features_from_window: from_window,
            curves: RecordingCurves::default(),
        };
        let figs = build(&data);
        write_all(&a.out, &figs, &format!("the samples file {}", path.display()))?;
        return Ok(summary_line(&figs, &a.out));
    }

    let crate::commands::Loaded { inputs, map, cfg, processed: items } =
        crate::commands::read_and_process(&a.inputs, a.channels.as_ref())?;
    let extractions: Vec<(String, slipsense::revolution::Extraction)> =
        items.iter().map(|p| (p.run.clone(), p.extraction.clone())).collect();
    let (set, features, summary) = campaign::combine(items);
    if set.rows.is_empty() {
        bail!("no complete revolution in {} recording(s): {}", summary.recordings, summary);
    }
    let picks = Picks::choose(&set);
    let mut curves = RecordingCurves::default();
    for run in picks.runs() {
        let Some(((_, ex), input)) = extractions.iter().zip(&inputs).find(|((r, _), _)| *r == run) else { continue };
        let rec = recording::read(&input.path, &map)?;
        curves.add_run(&picks, &rec, ex, &cfg).with_context(|| input.path.display().to_string())?;
    }
    let data = AnalysisData { samples: set, features, features_from_window: false, curves };
    let figs = build(&data);
    write_all(&a.out, &figs, &format!("{} recordings ({summary})", summary.recordings))?;
    Ok(summary_line(&figs, &a.out))
}

/// The analysis figures of `reproduce`: the picked runs of the paper plan are simulated again
/// (deterministic for the seed, so they are the runs whose samples `set` holds) for their
/// curves; `analysis.json` is written into `out`.
pub fn reproduce_figures(
    out: &Path,
    plan: &Plan,
    seed: u64,
    set: &SampleSet,
    features: &[Features],
    cfg: &PreprocessConfig,
) -> Result<Vec<(String, Figure, String)>> {
    let picks = Picks::choose(set);
    let specs = plan.runs();
    let mut curves = RecordingCurves::default();
    for run in picks.runs() {
        let Some((i, spec)) = specs.iter().enumerate().find(|(_, s)| s.name == run) else { continue };
        let sim = sim::simulate_run(plan, spec, i, seed)?;
        let meta = campaign::meta_for_spec(spec);
        let p = campaign::process(&sim.recording, &meta, cfg)?;
        curves.add_run(&picks, &sim.recording, &p.extraction, cfg)?;
    }
    let data = AnalysisData { samples: set.clone(), features: features.to_vec(), features_from_window: false, curves };
    let figs = build(&data);
    let json = serde_json::json!({
        "figures": figs.figures.iter().map(|f| f.0.clone()).collect::<Vec<_>>(),
        "skipped": figs.skipped.iter().map(|(s, r)| serde_json::json!({"figure": s, "reason": r})).collect::<Vec<_>>(),
        "checks": figs.checks,
    });
    let p = out.join("analysis.json");
    std::fs::write(&p, serde_json::to_vec_pretty(&json)?).with_context(|| format!("writing {}", p.display()))?;
    Ok(figs.figures)
}
