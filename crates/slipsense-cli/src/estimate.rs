//! `slipsense estimate`: the online estimator (issue 7) over a recording file or over CSV rows
//! on standard input as they come (`tail -f`, a DAQ pipe). One CSV row per revolution on stdout,
//! `run,revolution,t_s,omega_rad_s,slip_pred,spread,flag`, written and flushed as soon as the
//! revolution's window and filter margin are in; the summary goes to stderr.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use slipsense::learn::model::Estimator;
use slipsense::online::{Block, Estimate, OnlineEstimator};
use slipsense::recording::{self, ChannelMap};
use slipsense::revolution::RunMeta;

use crate::out::eline;

/// Rows gathered into one block before they are pushed (a pipe's available rows go at once).
const BLOCK_ROWS: usize = 4096;

/// What to do with a bad input row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnError {
    /// Exit with status 1.
    Stop,
    /// Warn on stderr and go on.
    Skip,
}

/// Arguments of `slipsense estimate`.
#[derive(clap::Args)]
pub struct EstimateArgs {
    /// The model file (from `slipsense train`).
    #[arg(long)]
    model: PathBuf,
    /// A recording (CSV, TDMS, Parquet), or `-` for CSV rows on standard input.
    input: String,
    /// A bad input row stops the stream (exit 1) or is skipped with a warning.
    #[arg(long, value_enum, default_value = "stop")]
    on_error: OnError,
    /// A channel map (TOML) for inputs whose channels have other names.
    #[arg(long)]
    channels: Option<PathBuf>,
}

/// One output row; NaN is written as an empty field.
fn write_row(out: &mut impl Write, e: &Estimate) -> std::io::Result<()> {
    let f = |v: f64| if v.is_finite() { format!("{v}") } else { String::new() };
    writeln!(
        out,
        "{},{},{},{},{},{},{}",
        e.run,
        e.revolution,
        f(e.t_s),
        f(e.omega_rad_s),
        f(e.slip_pred),
        f(e.spread),
        e.flag
    )
}

/// The raw channels of the rows gathered for the next block.
#[derive(Default)]
struct Rows {
    t: Vec<f64>,
    ax: Vec<f64>,
    ay: Vec<f64>,
    az: Vec<f64>,
    angle: Option<Vec<f64>>,
}

impl Rows {
    fn len(&self) -> usize {
        self.t.len()
    }

    fn clear(&mut self) {
        self.t.clear();
        self.ax.clear();
        self.ay.clear();
        self.az.clear();
        if let Some(a) = self.angle.as_mut() {
            a.clear();
        }
    }

    fn block(&self) -> Block<'_> {
        Block { t_s: &self.t, ax_g: &self.ax, ay_g: &self.ay, az_g: &self.az, angle_deg: self.angle.as_deref() }
    }
}

/// `slipsense estimate`. Prints the rows itself; returns an empty summary (the summary goes to
/// stderr, so that stdout is the CSV alone).
pub fn estimate(a: EstimateArgs) -> Result<String> {
    let model = Estimator::load(&a.model).with_context(|| format!("model {}", a.model.display()))?;
    let map = match &a.channels {
        Some(p) => ChannelMap::load(p)?,
        None => ChannelMap::default(),
    };
    let run = if a.input == "-" {
        "stdin".to_string()
    } else {
        PathBuf::from(&a.input).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    };
    let mut est = OnlineEstimator::with_meta(model, RunMeta { run, ..RunMeta::default() })?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(out, "run,revolution,t_s,omega_rad_s,slip_pred,spread,flag").context("writing to stdout")?;
    let n_rows;
    let mut n_bad = 0usize;
    let mut n_est = 0usize;
    let mut emit = |it: &mut dyn Iterator<Item = Estimate>, out: &mut std::io::StdoutLock| -> Result<()> {
        for e in it {
            write_row(out, &e).context("writing to stdout")?;
            n_est += 1;
        }
        out.flush().context("writing to stdout")?;
        Ok(())
    };
    if a.input == "-" {
        let stdin = std::io::stdin();
        let (rows, bad) = stream_csv(stdin.lock(), &map, a.on_error, &mut est, &mut out, &mut emit)?;
        n_rows = rows;
        n_bad = bad;
    } else {
        let path = PathBuf::from(&a.input);
        let rec = recording::read(&path, &map)?;
        n_rows = rec.t_s.len();
        for start in (0..n_rows).step_by(1 << 16) {
            let r = start..(start + (1 << 16)).min(n_rows);
            let block = Block {
                t_s: &rec.t_s[r.clone()],
                ax_g: &rec.ax_g[r.clone()],
                ay_g: &rec.ay_g[r.clone()],
                az_g: &rec.az_g[r.clone()],
                angle_deg: rec.angle_deg.as_ref().map(|v| &v[r.clone()]),
            };
            let mut it = est.push(&block).with_context(|| format!("{}", path.display()))?;
            emit(&mut it, &mut out)?;
        }
    }
    let mut it = est.finish()?;
    emit(&mut it, &mut out)?;
    drop(it);
    eline!("{n_rows} rows, {n_bad} bad rows skipped, {n_est} revolutions estimated");
    Ok(String::new())
}

/// Read CSV rows from `input` line by line (so a growing file or a pipe streams), pushing the
/// rows available at once as one block. Returns the rows read and the bad rows skipped.
fn stream_csv<R: Read>(
    input: R,
    map: &ChannelMap,
    on_error: OnError,
    est: &mut OnlineEstimator,
    out: &mut std::io::StdoutLock,
    emit: &mut dyn FnMut(&mut dyn Iterator<Item = Estimate>, &mut std::io::StdoutLock) -> Result<()>,
) -> Result<(usize, usize)> {
    let mut reader = BufReader::new(input);
    let mut line = String::new();
    if reader.read_line(&mut line).context("stdin: reading the header")? == 0 {
        bail!("stdin: no header row");
    }
    let names: Vec<&str> = line.trim_end().split(',').collect();
    let find = |c: &str| names.iter().position(|n| map.canonical(n) == Some(c));
    let col = |c: &'static str| find(c).with_context(|| format!("stdin: header has no {c} column"));
    let cols = [col("t_s")?, col("ax_g")?, col("ay_g")?, col("az_g")?];
    let scale = [1.0, map.scale("ax_g"), map.scale("ay_g"), map.scale("az_g")];
    let angle_col = find("angle_deg");
    let angle_scale = map.scale("angle_deg");
    let n_cols = names.len();
    let mut rows = Rows { angle: angle_col.map(|_| Vec::new()), ..Rows::default() };
    let mut last_t = f64::NEG_INFINITY;
    let (mut n_rows, mut n_bad) = (0usize, 0usize);
    let mut row = 1usize; // the header is row 1
    loop {
        line.clear();
        let got = reader.read_line(&mut line).context("stdin: reading")?;
        if got > 0 {
            row += 1;
            let text = line.trim_end_matches(['\n', '\r']);
            if !text.trim().is_empty() {
                match parse_row(text, n_cols, &cols, &scale, angle_col.map(|c| (c, angle_scale)), last_t) {
                    Ok((v, angle)) => {
                        last_t = v[0];
                        rows.t.push(v[0]);
                        rows.ax.push(v[1]);
                        rows.ay.push(v[2]);
                        rows.az.push(v[3]);
                        if let (Some(a), Some(x)) = (rows.angle.as_mut(), angle) {
                            a.push(x);
                        }
                        n_rows += 1;
                    }
                    Err(what) => {
                        let msg = format!("stdin row {row}: {what}");
                        match on_error {
                            OnError::Stop => bail!("{msg}"),
                            OnError::Skip => {
                                eline!("slipsense: warning: {msg}; row skipped");
                                n_bad += 1;
                            }
                        }
                    }
                }
            }
        }
        // Push what is there when the reader has nothing more at hand, or at the end.
        if rows.len() >= BLOCK_ROWS || (rows.len() > 0 && (got == 0 || reader.buffer().is_empty())) {
            let mut it = est.push(&rows.block())?;
            emit(&mut it, out)?;
            drop(it);
            rows.clear();
        }
        if got == 0 {
            return Ok((n_rows, n_bad));
        }
    }
}

/// One data row: `[t, ax, ay, az]` (scaled as the map says) and the angle, or what is wrong.
fn parse_row(
    text: &str,
    n_cols: usize,
    cols: &[usize; 4],
    scale: &[f64; 4],
    angle: Option<(usize, f64)>,
    last_t: f64,
) -> Result<([f64; 4], Option<f64>), String> {
    let fields: Vec<&str> = text.split(',').collect();
    if fields.len() != n_cols {
        return Err(format!("{} fields, the header has {n_cols}", fields.len()));
    }
    let num = |i: usize, name: &str| -> Result<f64, String> {
        let f = fields.get(i).map(|s| s.trim()).unwrap_or("");
        f.parse::<f64>().map_err(|_| format!("{name} {f:?} is not a number"))
    };
    let names = ["t_s", "ax_g", "ay_g", "az_g"];
    let mut v = [0.0; 4];
    for k in 0..4 {
        v[k] = num(cols[k], names[k])? * scale[k];
    }
    if !v[0].is_finite() {
        return Err(format!("t_s {} is not finite", v[0]));
    }
    if v[0] <= last_t {
        return Err(format!("t_s {} does not increase (previous {last_t})", v[0]));
    }
    let a = match angle {
        Some((c, s)) => Some(num(c, "angle_deg")? * s),
        None => None,
    };
    Ok((v, a))
}
