//! `slipsense estimate`: the online estimator (issue 7) over a recording file or over CSV rows
//! on standard input as they come (`tail -f`, a DAQ pipe). One CSV row per revolution on stdout,
//! `run,revolution,t_s,omega_rad_s,slip_pred,spread,flag`, written and flushed as soon as the
//! revolution's window and filter margin are in; the summary goes to stderr.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use slipsense::learn::model::Estimator;
use slipsense::online::{Block, Estimate, OnlineEstimator};
use slipsense::recording::{self, ChannelMap, LineLayout};
use slipsense::revolution::RunMeta;
use slipsense::samples::{Axis, InputSet};
use slipsense::util::Num;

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
    #[command(flatten)]
    map: crate::commands::MapArgs,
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

/// The raw channels of the rows gathered for the next block (`None`: the input has no such
/// column).
#[derive(Default)]
struct Rows {
    t: Vec<f64>,
    ax: Option<Vec<f64>>,
    ay: Option<Vec<f64>>,
    az: Vec<f64>,
    angle: Option<Vec<f64>>,
}

impl Rows {
    fn len(&self) -> usize {
        self.t.len()
    }

    fn clear(&mut self) {
        self.t.clear();
        self.az.clear();
        for v in [&mut self.ax, &mut self.ay, &mut self.angle].into_iter().flatten() {
            v.clear();
        }
    }

    fn block(&self) -> Block<'_> {
        Block {
            t_s: &self.t,
            ax_g: self.ax.as_deref(),
            ay_g: self.ay.as_deref(),
            az_g: &self.az,
            angle_deg: self.angle.as_deref(),
        }
    }
}

/// `slipsense estimate`. Prints the rows itself; returns an empty summary (the summary goes to
/// stderr, so that stdout is the CSV alone).
pub fn estimate(a: EstimateArgs) -> Result<String> {
    let model = Estimator::load(&a.model).with_context(|| format!("model {}", a.model.display()))?;
    let map = a.map.sources()?.map;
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
        let (rec, warnings) = recording::read_with_warnings(&path, &map)?;
        for w in &warnings {
            eline!("slipsense: warning: {w}");
        }
        // Refused before any row goes out: the model reads an axis the recording lacks.
        if let Some(channel) = missing_axis(est.model().inputs, rec.ax_g.is_some(), rec.ay_g.is_some()) {
            bail!(
                "{}: the model ({} inputs) needs channel {channel}, which the recording lacks",
                path.display(),
                est.model().inputs.name()
            );
        }
        n_rows = rec.t_s.len();
        for start in (0..n_rows).step_by(1 << 16) {
            let r = start..(start + (1 << 16)).min(n_rows);
            let block = Block::of(&rec, r).context("block outside the recording")?;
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
    // The layout is sniffed from the first lines as a file's is (the map's [csv] options apply);
    // the lines read for it are then processed as data from the layout's first data line on.
    let mut prefix: Vec<u8> = Vec::new();
    let mut pending: Vec<String> = Vec::new();
    let layout = loop {
        line.clear();
        let got = reader.read_line(&mut line).context("stdin: reading the header")?;
        if got > 0 {
            prefix.extend_from_slice(line.as_bytes());
            if !line.ends_with('\n') {
                prefix.push(b'\n');
            }
            pending.push(line.trim_end_matches(['\n', '\r']).to_string());
        }
        if let Some(l) = LineLayout::sniff(&prefix, map, got == 0) {
            break l;
        }
    };
    drop(prefix);
    if layout.names().is_empty() {
        bail!("stdin: no header row");
    }
    let names: Vec<&str> = layout.names().iter().map(String::as_str).collect();
    let find = |c: &str| names.iter().position(|n| map.canonical(n) == Some(c));
    let missing = |c: &str| anyhow::anyhow!("stdin: header has no {c} column (delimiter {})", layout.delimiter());
    let t_col = match (find("t_s"), map.rate_hz()) {
        (Some(c), _) => Some(c),
        (None, Some(_)) => None,
        (None, None) => bail!(
            "stdin: header has no t_s column, and no sample rate was given (--rate) (delimiter {})",
            layout.delimiter()
        ),
    };
    let cols = Columns {
        t: t_col,
        ax: find("ax_g"),
        ay: find("ay_g"),
        az: find("az_g").ok_or_else(|| missing("az_g"))?,
        angle: find("angle_deg"),
    };
    let inputs = est.model().inputs;
    if let Some(channel) = missing_axis(inputs, cols.ax.is_some(), cols.ay.is_some()) {
        bail!("stdin: the model ({} inputs) needs channel {channel}, which the header lacks", inputs.name());
    }
    let n_cols = names.len();
    let mut rows = Rows {
        ax: cols.ax.map(|_| Vec::new()),
        ay: cols.ay.map(|_| Vec::new()),
        angle: cols.angle.map(|_| Vec::new()),
        ..Rows::default()
    };
    let mut last_t = f64::NEG_INFINITY;
    let (mut n_rows, mut n_bad) = (0usize, 0usize);
    let first = layout.data_line();
    let mut row = first - 1; // the stream's line number, from 1
    let mut data_rows = 0usize; // data lines, bad ones included
    let mut pending = pending.into_iter().skip(first - 1);
    loop {
        let got = match pending.next() {
            Some(l) => {
                line = l;
                line.len() + 1
            }
            None => {
                line.clear();
                reader.read_line(&mut line).context("stdin: reading")?
            }
        };
        if got > 0 {
            row += 1;
            let text = line.trim_end_matches(['\n', '\r']);
            if !layout.skips(text.as_bytes()) {
                data_rows += 1;
                // Without a time column, data row k (from 0, bad rows counted) is at k / rate.
                let t_rate = map.rate_hz().map(|r| (data_rows - 1) as f64 / r);
                match parse_row(&layout.fields(text.as_bytes()), n_cols, &cols, map, t_rate, last_t) {
                    Ok(v) => {
                        last_t = v.t;
                        rows.t.push(v.t);
                        rows.az.push(v.az);
                        for (dst, x) in [(&mut rows.ax, v.ax), (&mut rows.ay, v.ay), (&mut rows.angle, v.angle)] {
                            if let (Some(d), Some(x)) = (dst.as_mut(), x) {
                                d.push(x);
                            }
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
        let at_hand = pending.len() > 0 || !reader.buffer().is_empty();
        if rows.len() >= BLOCK_ROWS || (rows.len() > 0 && (got == 0 || !at_hand)) {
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

/// The input columns of the canonical channels (`None`: absent; `t` absent with a rate).
struct Columns {
    t: Option<usize>,
    ax: Option<usize>,
    ay: Option<usize>,
    az: usize,
    angle: Option<usize>,
}

/// One data row's values, after the channel map's scale and offset.
struct RowValues {
    t: f64,
    ax: Option<f64>,
    ay: Option<f64>,
    az: f64,
    angle: Option<f64>,
}

/// One data row (scaled as the map says; `t_rate` is the row's time when the input has no time
/// column), or what is wrong.
fn parse_row(
    fields: &[std::result::Result<f64, String>],
    n_cols: usize,
    cols: &Columns,
    map: &ChannelMap,
    t_rate: Option<f64>,
    last_t: f64,
) -> Result<RowValues, String> {
    if fields.len() != n_cols {
        return Err(format!("{} fields, the header has {n_cols}", fields.len()));
    }
    let num = |i: usize, name: &str| -> Result<f64, String> {
        match fields.get(i) {
            Some(Ok(v)) => Ok(map.apply_one(name, *v)),
            Some(Err(f)) => Err(format!("{name} {f:?} is not a number")),
            None => Err(format!("{name} is missing")),
        }
    };
    let opt = |c: Option<usize>, name: &str| c.map(|c| num(c, name)).transpose();
    let t = match cols.t {
        Some(c) => num(c, "t_s")?,
        None => t_rate.unwrap_or(f64::NAN),
    };
    let v = RowValues {
        t,
        ax: opt(cols.ax, "ax_g")?,
        ay: opt(cols.ay, "ay_g")?,
        az: num(cols.az, "az_g")?,
        angle: opt(cols.angle, "angle_deg")?,
    };
    if !v.t.is_finite() {
        return Err(format!("t_s {} is not finite", v.t));
    }
    if v.t <= last_t {
        return Err(format!("t_s {} does not increase (previous {last_t})", v.t));
    }
    // As a recording file is checked when read: a non-finite value is a break in the data, but
    // a finite one beyond the limit is a fault.
    let limit = map.limits().accel_g;
    for (name, x) in [("ax_g", v.ax), ("ay_g", v.ay), ("az_g", Some(v.az))] {
        if let Some(x) = x.filter(|x| x.is_finite() && x.abs() > limit) {
            return Err(format!("{name} = {} is outside |a| <= {} g ([limits] accel_g)", Num(x), Num(limit)));
        }
    }
    Ok(v)
}

/// The first accelerometer channel that `inputs` reads and the input lacks.
fn missing_axis(inputs: InputSet, has_ax: bool, has_ay: bool) -> Option<&'static str> {
    [(Axis::X, has_ax, "ax_g"), (Axis::Y, has_ay, "ay_g")]
        .into_iter()
        .find(|&(axis, has, _)| !has && inputs.reads_axis(axis))
        .map(|(_, _, channel)| channel)
}
