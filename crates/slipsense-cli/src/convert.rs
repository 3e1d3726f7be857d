//! `slipsense convert`: recordings written back as the canonical channels slipsense read from
//! them (after the channel map's names, scale, offset and rate), so that a user can check what
//! was read: one CSV or Parquet file, or a Parquet dataset partitioned by run for a folder
//! ([`slipsense::recording::convert`] describes the layout).

use std::path::PathBuf;

use anyhow::Result;
use slipsense::pipeline;
use slipsense::recording::convert::ConvertTarget;

use crate::out::eline;
use crate::progress::Bars;

/// Arguments of `slipsense convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Recordings (CSV, TDMS, Parquet), or campaign directories.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    #[command(flatten)]
    map: crate::commands::MapArgs,
    /// OUT.csv or OUT.parquet (one recording), or DIR/ for a Parquet dataset partitioned by run
    /// (DIR/run=NAME/part-0.parquet).
    #[arg(long)]
    out: PathBuf,
}

/// `slipsense convert`: the summary names what was written.
pub fn convert(a: ConvertArgs) -> Result<String> {
    let sources = a.map.sources()?;
    let done = pipeline::convert(&a.inputs, &sources, &a.out, &Bars::new())?;
    let rows: usize = done.runs.iter().map(|r| r.rows).sum();
    for w in &done.warnings {
        eline!("slipsense: warning: {w}");
    }
    for r in done.runs.iter().filter(|r| r.reference_dropped > 0) {
        eline!(
            "slipsense: warning: {}: {} reference samples lie more than half a DAQ step from every DAQ time; left out",
            r.run,
            r.reference_dropped
        );
    }
    let channels = match done.runs.as_slice() {
        [one] => format!(" ({})", one.channels.join(", ")),
        _ => String::new(),
    };
    let what = match &done.target {
        ConvertTarget::Csv(p) | ConvertTarget::Parquet(p) => format!("written to {}", p.display()),
        ConvertTarget::Dataset(d) => format!("a Parquet dataset by run in {}", d.display()),
    };
    Ok(format!("{} recordings, {rows} rows{channels}, {what}", done.runs.len()))
}
