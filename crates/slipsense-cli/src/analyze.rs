//! `slipsense analyze`: the data-analysis figures of the paper's section III (Figs. 6-13, 15,
//! 17) from a campaign directory, recording files or a samples file
//! ([`slipsense::pipeline::analyze`] says which figures each input gives).
//!
//! Output: `STEM.svg` and `STEM.png` per figure (stems in
//! [`slipsense::report::analysis::FIGURE_STEMS`]), `analysis.json` (the statement checks and the
//! skipped figures with reasons) and `index.html` (the figures alone, self-contained).

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use slipsense::pipeline;
use slipsense::report::analysis::AnalysisFigures;

use crate::out::eline;
use crate::progress::Bars;

#[derive(Args)]
pub struct AnalyzeArgs {
    /// A campaign directory, recording files, or one samples file (.csv/.parquet).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// A channel map (TOML) for recordings whose channels have other names.
    #[arg(long)]
    channels: Option<PathBuf>,
    /// Override a pre-processing setting of the recordings, e.g. `--set cutoff_hz=300`
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output directory (created if absent).
    #[arg(long)]
    out: PathBuf,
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
    let cfg = crate::commands::preprocess_config(&a.set)?;
    let done = pipeline::analyze(&a.inputs, a.channels.as_deref(), &cfg, &a.out, &Bars::new())?;
    for w in &done.warnings {
        eline!("slipsense: warning: {w}");
    }
    Ok(summary_line(&done.figures, &a.out))
}
