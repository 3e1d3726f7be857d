//! `slipsense inspect FILE [--json]`: what a recording file holds before any channel map
//! ([`slipsense::recording::inspect`]): TDMS groups, channels, data types, counts, units, rates,
//! time spans and NI scaling, like npTDMS's `tdmsinfo`; CSV and Parquet columns.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use slipsense::recording::inspect;

#[derive(Args)]
pub struct InspectArgs {
    /// A recording file (.tdms, .csv, .parquet).
    file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// The report is the command's output (main prints it on stdout).
pub fn run(a: InspectArgs) -> Result<String> {
    let i = inspect::inspect(&a.file)?;
    if a.json {
        return serde_json::to_string_pretty(&i).context("serialising the inspection");
    }
    Ok(inspect::to_text(&i).trim_end().to_string())
}
