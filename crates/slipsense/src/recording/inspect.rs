//! What a recording file holds, before any channel map (issue 9, "`slipsense inspect FILE`"; like
//! npTDMS's `tdmsinfo`): for TDMS the groups, channels, data types, value counts, units
//! (`unit_string`), sample rates, time spans, NI scaling and properties, the segment layouts and
//! the reader's warnings; for CSV and Parquet the columns, their types, the row count, and the
//! rate and time span of a `t_s` column.
//!
//! A channel's rate and time span come from `wf_increment`/`wf_start_offset` (rate `1 /
//! wf_increment`), else a sample-rate property (the names `tdms` accepts), else, for a
//! timestamp channel, its first and last timestamps. [`Inspection`] serialises with serde (the
//! CLI's `--json`).

use std::path::Path;

use super::tdms::{self, PropValue, TdmsFile};
use super::{median_dt, parquet_file, Format, RecordingError};

/// One property.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Property {
    /// Its name.
    pub name: String,
    /// Its value.
    pub value: PropValue,
}

/// One channel (TDMS) or column (CSV, Parquet).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelInspection {
    /// Its name.
    pub name: String,
    /// Its data type (`f64`, `i16`, `DAQmx raw`, `timestamp`, ...; `number`/`text` for CSV).
    pub data_type: Option<String>,
    /// Number of values (rows for CSV and Parquet).
    pub count: u64,
    /// The `unit_string` property.
    pub unit: Option<String>,
    /// Sample rate, Hz.
    pub rate_hz: Option<f64>,
    /// First and last sample time, s.
    pub time_span_s: Option<[f64; 2]>,
    /// The NI scale types applied, in order (empty when unscaled).
    pub scaling: Vec<String>,
    /// Every property, in file order.
    pub properties: Vec<Property>,
}

/// One TDMS group (CSV and Parquet have one unnamed group).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GroupInspection {
    /// Its name (empty for CSV and Parquet).
    pub name: String,
    /// Its properties.
    pub properties: Vec<Property>,
    /// Its channels.
    pub channels: Vec<ChannelInspection>,
}

/// What a file holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Inspection {
    /// The file.
    pub path: String,
    /// Its format.
    pub format: Format,
    /// TDMS: number of segments.
    pub segments: Option<usize>,
    /// TDMS: the raw data layouts found (`contiguous`, `interleaved`, `DAQmx raw`, `big-endian`).
    pub layouts: Vec<String>,
    /// TDMS: the file's properties.
    pub properties: Vec<Property>,
    /// The groups.
    pub groups: Vec<GroupInspection>,
    /// What the reader recovered or ignored (a truncated last segment...), one line each.
    pub warnings: Vec<String>,
}

fn props(p: &[(String, PropValue)]) -> Vec<Property> {
    p.iter().map(|(name, value)| Property { name: name.clone(), value: value.clone() }).collect()
}

fn get<'a>(p: &'a [(String, PropValue)], name: &str) -> Option<&'a PropValue> {
    p.iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

/// Inspect a recording file (`.tdms`, `.csv`, `.parquet`).
pub fn inspect(path: &Path) -> Result<Inspection, RecordingError> {
    let format = Format::from_path(path)?;
    let mut out = Inspection {
        path: path.display().to_string(),
        format,
        segments: None,
        layouts: Vec::new(),
        properties: Vec::new(),
        groups: Vec::new(),
        warnings: Vec::new(),
    };
    match format {
        Format::Tdms => inspect_tdms(path, &mut out)?,
        Format::Mdf4 => inspect_mdf4(path, &mut out)?,
        Format::Csv => {
            let (names, cols) = read_csv(path)?;
            out.groups.push(table_group(names, cols));
        }
        Format::Parquet => {
            let (_, cols) = parquet_file::read_columns(path, &|_| true)
                .map_err(|e| RecordingError::Malformed { path: path.to_path_buf(), what: format!("{e:?}") })?;
            let names = cols.iter().map(|(n, _)| n.clone()).collect();
            let cols = cols
                .into_iter()
                .map(|(_, c)| match c {
                    parquet_file::PqColumn::Num(v) => Column::Num(v),
                    parquet_file::PqColumn::Text(t) => Column::Text(t.len()),
                })
                .collect();
            out.groups.push(table_group(names, cols));
        }
    }
    Ok(out)
}

/// MDF4: each channel group (named as the reader names it), its channels with their stored data
/// type, sample count and unit, and for numeric channels of a group with a master time channel the
/// group's rate (1 / median step) and time span.
fn inspect_mdf4(path: &Path, out: &mut Inspection) -> Result<(), RecordingError> {
    let file = super::mdf4_file::Mdf4File::open(path)?;
    let chans = file.channels();
    let mut k = 0;
    while let Some(first) = chans.get(k) {
        let end = chans[k..].iter().position(|c| c.group_index != first.group_index).map_or(chans.len(), |e| k + e);
        // The group's time: its master channel, if it reads as numbers.
        let time = (k..end).find(|&j| chans[j].is_time).and_then(|j| file.read_numbers(j).ok());
        let rate_hz = time.as_deref().and_then(median_dt).filter(|dt| *dt > 0.0).map(|dt| 1.0 / dt);
        let time_span_s = time.as_deref().and_then(|t| Some([*t.first()?, *t.last()?]));
        let channels = chans[k..end]
            .iter()
            .map(|c| ChannelInspection {
                name: c.name.clone(),
                data_type: Some(c.data_type.clone()),
                count: c.count,
                unit: Some(c.unit.clone()).filter(|u| !u.is_empty()),
                rate_hz,
                time_span_s,
                scaling: Vec::new(),
                properties: Vec::new(),
            })
            .collect();
        out.groups.push(GroupInspection { name: first.group.clone(), properties: Vec::new(), channels });
        k = end;
    }
    Ok(())
}

fn inspect_tdms(path: &Path, out: &mut Inspection) -> Result<(), RecordingError> {
    let mut f = TdmsFile::open(path)?;
    out.segments = Some(f.segment_count());
    out.layouts = f.layouts().into_iter().map(String::from).collect();
    out.properties = props(f.properties());
    let file_props = f.properties().to_vec();
    for (g, gp) in f.groups() {
        let mut group = GroupInspection { name: g.clone(), properties: props(&gp), channels: Vec::new() };
        for c in f.channels().into_iter().filter(|c| c.group == g) {
            let p = &c.properties;
            let num = |n: &str| get(p, n).and_then(PropValue::as_f64);
            let mut rate_hz = None;
            let mut span = None;
            if let Some(inc) = num("wf_increment").filter(|i| *i > 0.0) {
                let start = num("wf_start_offset").unwrap_or(0.0);
                rate_hz = Some(1.0 / inc);
                span = Some([start, start + c.len.saturating_sub(1) as f64 * inc]);
            } else if let Some(r) = tdms::sample_rate_property([p, &gp, &file_props]).filter(|r| *r > 0.0) {
                rate_hz = Some(r);
                span = Some([0.0, c.len.saturating_sub(1) as f64 / r]);
            } else if c.data_type.as_deref() == Some("timestamp") && c.len > 0 {
                if let Ok(tdms::ChannelValues::Timestamps(t)) = f.read(&g, &c.name) {
                    if let (Some(a), Some(b)) = (t.first(), t.last()) {
                        span = Some([0.0, b.seconds_since(a)]);
                        let secs: Vec<f64> = t.iter().map(|x| x.seconds_since(a)).collect();
                        rate_hz = median_dt(&secs).filter(|d| *d > 0.0).map(|d| 1.0 / d);
                    }
                }
            }
            let unit = match get(p, "unit_string") {
                Some(PropValue::String(s)) => Some(s.clone()),
                _ => None,
            };
            group.channels.push(ChannelInspection {
                name: c.name.clone(),
                data_type: c.data_type.clone(),
                count: c.len,
                unit,
                rate_hz,
                time_span_s: span,
                scaling: c.scaling.clone(),
                properties: props(p),
            });
        }
        out.groups.push(group);
    }
    out.warnings = f.warnings().to_vec();
    Ok(())
}

enum Column {
    Num(Vec<f64>),
    /// Text, with its row count.
    Text(usize),
}

fn table_group(names: Vec<String>, cols: Vec<Column>) -> GroupInspection {
    let t = names.iter().position(|n| n == super::names::T).and_then(|k| match cols.get(k) {
        Some(Column::Num(v)) => Some(v.clone()),
        _ => None,
    });
    let rate = t.as_deref().and_then(median_dt).filter(|d| *d > 0.0).map(|d| 1.0 / d);
    let span = t.as_deref().and_then(|t| Some([*t.first()?, *t.last()?]));
    let channels = names
        .into_iter()
        .zip(cols)
        .map(|(name, c)| {
            let (data_type, count) = match &c {
                Column::Num(v) => ("number", v.len() as u64),
                Column::Text(n) => ("text", *n as u64),
            };
            ChannelInspection {
                name,
                data_type: Some(data_type.to_string()),
                count,
                unit: None,
                rate_hz: rate,
                time_span_s: span,
                scaling: Vec::new(),
                properties: Vec::new(),
            }
        })
        .collect();
    GroupInspection { name: String::new(), properties: Vec::new(), channels }
}

/// A CSV file's columns: numbers where every non-empty cell parses, else text.
fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Column>), RecordingError> {
    let bad = |what: String| RecordingError::Malformed { path: path.to_path_buf(), what };
    let mut r = csv::ReaderBuilder::new().flexible(true).from_path(path).map_err(|e| bad(format!("CSV: {e}")))?;
    let names: Vec<String> =
        r.headers().map_err(|e| bad(format!("CSV header: {e}")))?.iter().map(|s| s.trim().to_string()).collect();
    let mut nums: Vec<Option<Vec<f64>>> = vec![Some(Vec::new()); names.len()];
    let mut rows = 0usize;
    for rec in r.records() {
        let rec = rec.map_err(|e| bad(format!("CSV: {e}")))?;
        rows += 1;
        for (k, col) in nums.iter_mut().enumerate() {
            let cell = rec.get(k).unwrap_or("").trim();
            if let Some(v) = col {
                match cell.parse::<f64>() {
                    Ok(x) => v.push(x),
                    Err(_) if cell.is_empty() => v.push(f64::NAN),
                    Err(_) => *col = None,
                }
            }
        }
    }
    let cols = nums.into_iter().map(|c| c.map_or(Column::Text(rows), Column::Num)).collect();
    Ok((names, cols))
}

/// The inspection as text, one line per group and channel (the CLI's default output).
pub fn to_text(i: &Inspection) -> String {
    let mut s = format!("{} ({:?}", i.path, i.format);
    if let Some(n) = i.segments {
        s += &format!(", {n} segments");
    }
    if !i.layouts.is_empty() {
        s += &format!(", {}", i.layouts.join(", "));
    }
    s += ")\n";
    let show = |v: &PropValue| match v {
        PropValue::String(t) => format!("{t:?}"),
        v => serde_json::to_string(v).unwrap_or_default(),
    };
    for p in &i.properties {
        s += &format!("  {} = {}\n", p.name, show(&p.value));
    }
    for g in &i.groups {
        if !g.name.is_empty() {
            s += &format!("group {:?} ({} channels)\n", g.name, g.channels.len());
        }
        for p in &g.properties {
            s += &format!("  {} = {}\n", p.name, show(&p.value));
        }
        for c in &g.channels {
            s += &format!("  {:?}: {} x {}", c.name, c.count, c.data_type.as_deref().unwrap_or("no data"));
            if let Some(u) = &c.unit {
                s += &format!(" [{u}]");
            }
            if let Some(r) = c.rate_hz {
                s += &format!(", {r} Hz");
            }
            if let Some([a, b]) = c.time_span_s {
                s += &format!(", t {a} .. {b} s");
            }
            if !c.scaling.is_empty() {
                s += &format!(", NI scaling {}", c.scaling.join(" -> "));
            }
            s += "\n";
        }
    }
    for w in &i.warnings {
        s += &format!("warning: {w}\n");
    }
    s
}
