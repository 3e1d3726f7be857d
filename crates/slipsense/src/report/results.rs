//! Result tables of the evaluation protocols (METHOD.md §6): `table2.csv`, `table2.md`,
//! `cv10.csv` and the numbers of `summary.json`.
//!
//! Every CSV row carries all the metrics of METHOD.md §6 (NRMS by range, the headline; RMSE in
//! slip percentage points; NRMS by sd and by RMS), how the fit stopped, its work, its seed and
//! time. The columns of `table2.csv`, in order:
//! `dataset, inputs, regressor, n_train, n_test, nrms_pct, rmse_pp, nrms_sd_pct, nrms_rms_pct,
//! stop, steps, seed, seconds, paper_nrms_pct`, where
//! - `stop` is how the fit stopped: `converged` (ANN: max |gradient| < threshold; SVR: libsvm's
//!   KKT tolerance), `maxsteps` (its step limit came first: ANN `stepmax`, SVR libsvm's
//!   iteration cap; the model is still used), or `completed` (GBM, RF: all trees grown);
//! - `steps` is the fit's work: Rprop+ steps (ANN), solver iterations (SVR), trees (GBM, RF);
//! - `seconds` is the wall time of fit + predict, and `paper_nrms_pct` the paper's Table II value.
//!
//! `cv10.csv` has `fold` (1-10) in place of `dataset` and no `paper_nrms_pct`.
//!
//! In `table2.md` (and the report's Table II, the same [`table2_table`]) each of our values
//! stands beside the paper's (Table II), labelled `paper:`; an ANN cell also gives the Rprop+
//! steps its fit took, and any fit that stopped at its step limit carries
//! [`STEP_LIMIT_MARK`], explained under the table. Hyperparameters other than the paper's
//! (`evaluate --set`) are named under the table.

use std::fmt::Write as _;
use std::path::Path;

use super::paper;
use super::table::{fmt_number, Cell, Table, STEP_LIMIT_MARK};
use super::ReportError;
use crate::eval::metrics::mean_var;
use crate::eval::protocol::{protocol_rows, JobResult, Protocol, ProtocolRow, POOLED};
use crate::learn::model::RegressorKind;
use crate::learn::Stop;
use crate::samples::InputSet;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io { path: path.to_path_buf(), source }
}

const METRIC_HEADER: &str = "n_train,n_test,nrms_pct,rmse_pp,nrms_sd_pct,nrms_rms_pct,stop,steps,seed,seconds";

fn metric_cells(r: &JobResult) -> String {
    let m = &r.metrics;
    format!(
        "{},{},{},{},{},{},{:?},{},{},{:.3}",
        r.job.train.len(),
        r.job.test.len(),
        m.nrms_pct,
        m.rmse_pp,
        m.nrms_sd_pct,
        m.nrms_rms_pct,
        r.report.stop,
        r.report.steps,
        r.job.seed,
        r.seconds
    )
    .to_lowercase()
}

/// Write `table2.csv`: one row per (data set, input set, regressor), with the paper's value.
pub fn write_table2_csv(path: &Path, results: &[JobResult]) -> Result<(), ReportError> {
    crate::util::write_atomic(path, |w| {
        writeln!(w, "dataset,inputs,regressor,{METRIC_HEADER},paper_nrms_pct")?;
        for r in results {
            let paper =
                paper::table2(r.job.dataset, r.job.regressor, r.job.inputs).map(|v| v.to_string()).unwrap_or_default();
            writeln!(
                w,
                "{},\"{}\",{},{},{}",
                r.job.dataset,
                r.job.inputs.name(),
                r.job.regressor.name(),
                metric_cells(r),
                paper
            )?;
        }
        Ok(())
    })
    .map_err(io_err(path))
}

/// Write `cv10.csv`: one row per (fold, input set, regressor).
pub fn write_cv10_csv(path: &Path, results: &[JobResult]) -> Result<(), ReportError> {
    crate::util::write_atomic(path, |w| {
        writeln!(w, "fold,inputs,regressor,{METRIC_HEADER}")?;
        for r in results {
            let fold = r.job.fold.map(|f| f + 1).unwrap_or(0);
            writeln!(w, "{},\"{}\",{},{}", fold, r.job.inputs.name(), r.job.regressor.name(), metric_cells(r))?;
        }
        Ok(())
    })
    .map_err(io_err(path))
}

/// Our NRMS for one Table II cell.
pub fn cell(results: &[JobResult], dataset: u8, regressor: RegressorKind, inputs: InputSet) -> Option<f64> {
    results
        .iter()
        .find(|r| r.job.dataset == dataset && r.job.regressor == regressor && r.job.inputs == inputs)
        .map(|r| r.metrics.nrms_pct)
}

/// Whether a fit stopped at its step limit (ANN `stepmax`, SVR libsvm's iteration cap).
fn at_limit(r: &JobResult) -> bool {
    r.report.stop == Stop::MaxSteps
}

/// The legend of [`STEP_LIMIT_MARK`] for `results`, with how many of them carry it.
pub fn step_limit_note(results: &[JobResult]) -> String {
    let n = results.iter().filter(|r| at_limit(r)).count();
    format!(
        "{STEP_LIMIT_MARK} marks a fit that stopped at its step limit before its convergence criterion was met \
         (ANN: stepmax before max |gradient| < threshold; SVR: libsvm's iteration cap): its value is that of an \
         unconverged fit. Here {n} of {} fits. Steps count weight updates: an ANN stopped by stepmax = N made \
         N - 1 (R neuralnet's counting).",
        results.len()
    )
}

/// The hyperparameters' line under a table: the paper's, or the overrides named.
pub fn hyperparameters_note(overrides: &[String]) -> String {
    if overrides.is_empty() {
        "Hyperparameters: the paper's.".to_string()
    } else {
        format!("Hyperparameters: NOT the paper's: {} (the rest the paper's).", overrides.join(", "))
    }
}

/// A Table II cell: our NRMS, the paper's, for the ANN the Rprop+ steps its fit took (for any
/// regressor when it stopped at its step limit), and [`STEP_LIMIT_MARK`] if it did.
fn table2_cell(r: Option<&JobResult>, paper: Option<f64>) -> Cell {
    let Some(r) = r else { return Cell::text("–") };
    let limit = at_limit(r);
    let detail = (r.job.regressor == RegressorKind::Ann || limit).then(|| format!("{} steps", r.report.steps));
    Cell::Fit {
        ours: fmt_number(r.metrics.nrms_pct, 2),
        paper: paper.map(|p| fmt_number(p, 2)),
        detail,
        at_limit: limit,
    }
}

/// Table II (for `table2.md` and the report): data set and regressor by input set, each cell our
/// NRMS beside the paper's, the ANN's steps and the step-limit mark, with the legend and the
/// hyperparameters (`overrides`, as [`hyperparameters_note`]) under it.
pub fn table2_table(results: &[JobResult], overrides: &[String]) -> Table {
    let mut header = vec!["data set".to_string(), "regressor".to_string()];
    header.extend(InputSet::ALL.iter().map(|i| i.name().to_string()));
    let mut t = Table::new("Table II: test NRMS (%), 70/30 split; ours (paper: the published value)", header)
        .with_note(format!(
            "Each cell: ours, on the simulated campaign; then (paper: ...), the published value of Xu et al., \
             Table II, measured on the real MTS Flat-Trac campaign, for comparison only; for the ANN, the Rprop+ \
             steps its fit took.\n\n{}\n\n{}",
            step_limit_note(results),
            hyperparameters_note(overrides)
        ));
    for d in 1..=4u8 {
        for r in RegressorKind::ALL {
            let mut row = vec![Cell::text(d.to_string()), Cell::text(r.name().to_uppercase())];
            for i in InputSet::ALL {
                let res = results.iter().find(|x| x.job.dataset == d && x.job.regressor == r && x.job.inputs == i);
                row.push(table2_cell(res, paper::table2(d, r, i)));
            }
            t = t.row(row);
        }
    }
    t
}

/// Table II as markdown: a heading, then [`table2_table`] (data set and regressor by input set,
/// each cell `ours (paper: theirs)`, the ANN's steps, the step-limit mark) and its notes.
pub fn table2_markdown(results: &[JobResult], overrides: &[String]) -> String {
    let mut t = table2_table(results, overrides);
    t.caption.clear();
    format!("# Table II: test NRMS (%), 70/30 split\n\n{}", t.to_markdown())
}

/// Write `table2.md` (`overrides`: hyperparameters other than the paper's, as
/// [`hyperparameters_note`]).
pub fn write_table2_md(path: &Path, results: &[JobResult], overrides: &[String]) -> Result<(), ReportError> {
    crate::util::write_bytes_atomic(path, table2_markdown(results, overrides).as_bytes()).map_err(io_err(path))
}

/// Per (input set, regressor): the per-fold NRMS, their mean and variance (n - 1).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CvSummary {
    /// The input set.
    pub inputs: InputSet,
    /// The regressor.
    pub regressor: RegressorKind,
    /// NRMS (%) per fold, in fold order.
    pub folds: Vec<f64>,
    /// Their mean, %.
    pub mean: f64,
    /// Their variance, %².
    pub variance: f64,
    /// The mean steps of the fits (Rprop+ steps, solver iterations, trees).
    pub mean_steps: f64,
    /// How many of the fits stopped at their step limit.
    pub at_limit: usize,
}

impl CvSummary {
    /// The CV table's cell: mean (variance), for the ANN the mean steps, and how many folds
    /// stopped at their step limit, with [`STEP_LIMIT_MARK`] if any did.
    pub fn cell(&self) -> Cell {
        let limit = self.at_limit > 0;
        let detail = (self.regressor == RegressorKind::Ann || limit).then(|| {
            let mut d = format!("mean {:.0} steps", self.mean_steps);
            if limit {
                d.push_str(&format!(", {} of {} at the limit", self.at_limit, self.folds.len()));
            }
            d
        });
        Cell::Fit { ours: format!("{:.2} ({:.2})", self.mean, self.variance), paper: None, detail, at_limit: limit }
    }
}

/// Summarise CV results per input set and regressor (input sets in Table II order).
pub fn cv_summary(results: &[JobResult]) -> Vec<CvSummary> {
    let mut out = Vec::new();
    for inputs in InputSet::EVERY {
        for regressor in RegressorKind::ALL {
            let mut rs: Vec<&JobResult> =
                results.iter().filter(|r| r.job.inputs == inputs && r.job.regressor == regressor).collect();
            if rs.is_empty() {
                continue;
            }
            rs.sort_by_key(|r| r.job.fold);
            let folds: Vec<f64> = rs.iter().map(|r| r.metrics.nrms_pct).collect();
            let (mean, variance) = mean_var(&folds);
            let mean_steps = rs.iter().map(|r| r.report.steps as f64).sum::<f64>() / rs.len() as f64;
            let at_limit = rs.iter().filter(|r| at_limit(r)).count();
            out.push(CvSummary { inputs, regressor, folds, mean, variance, mean_steps, at_limit });
        }
    }
    out
}

/// Write the files of one `evaluate` run into `dir`; returns the names of the files written, in
/// order. `dir` may be a temporary folder moved into place later, so the caller names the
/// folder. `overrides`: the hyperparameters other than the paper's (`regressor.key=value`),
/// named in `table2.md`.
pub fn write_protocol(
    dir: &Path,
    protocol: Protocol,
    results: &[JobResult],
    seed: u64,
    overrides: &[String],
) -> Result<Vec<String>, ReportError> {
    let _ = seed;
    match protocol {
        Protocol::Table2 => {
            write_table2_csv(&dir.join("table2.csv"), results)?;
            write_table2_md(&dir.join("table2.md"), results, overrides)?;
            Ok(vec!["table2.csv".into(), "table2.md".into()])
        }
        Protocol::Cv10 => {
            write_cv10_csv(&dir.join("cv10.csv"), results)?;
            Ok(vec!["cv10.csv".into()])
        }
        _ => {
            let rows = protocol_rows(results);
            let name = protocol.name();
            write_protocol_csv(&dir.join(format!("{name}.csv")), &rows)?;
            let md = format!("{}\n{}\n", protocol_markdown(protocol, &rows), hyperparameters_note(overrides));
            let p = dir.join(format!("{name}.md"));
            crate::util::write_bytes_atomic(&p, md.as_bytes()).map_err(io_err(&p))?;
            write_spread_csv(&dir.join(format!("{name}_spread.csv")), &rows)?;
            Ok(vec![format!("{name}.csv"), format!("{name}.md"), format!("{name}_spread.csv")])
        }
    }
}

/// The header of a generalisation protocol's CSV (`loso.csv`, ...).
pub const PROTOCOL_HEADER: &str =
    "held_out,inputs,regressor,n_train,n_test,nrms_pct,rmse_pp,nrms_sd_pct,nrms_rms_pct,coverage,flagged,seconds";

/// The header of a protocol's spread table (`loso_spread.csv`, ...).
pub const SPREAD_HEADER: &str = "held_out,inputs,regressor,n_test,rmse_pp,coverage,mean_spread_pp,spread_rmse,flagged";

/// Write a protocol's spread table: per held-out group and pooled, the coverage of
/// `|error| <= 2 spread` beside the mean spread and its ratio to the RMSE (how sharp it is).
pub fn write_spread_csv(path: &Path, rows: &[ProtocolRow]) -> Result<(), ReportError> {
    crate::util::write_atomic(path, |w| {
        writeln!(w, "{SPREAD_HEADER}")?;
        for r in rows {
            let rmse = r.metrics.map_or(String::new(), |m| m.rmse_pp.to_string());
            writeln!(
                w,
                "\"{}\",\"{}\",{},{},{rmse},{},{},{},{}",
                r.held_out,
                r.inputs.name(),
                r.regressor.name(),
                r.n_test,
                r.coverage,
                r.mean_spread_pp,
                r.spread_rmse,
                r.flagged
            )?;
        }
        Ok(())
    })
    .map_err(io_err(path))
}

/// Write a generalisation protocol's CSV: one row per held-out group and one `pooled` row per
/// input set and regressor. `coverage`: the fraction of rows with `|error| <= 2 spread`;
/// `flagged`: the fraction flagged outside the training domain. Undefined metrics are empty.
pub fn write_protocol_csv(path: &Path, rows: &[ProtocolRow]) -> Result<(), ReportError> {
    crate::util::write_atomic(path, |w| {
        writeln!(w, "{PROTOCOL_HEADER}")?;
        for r in rows {
            let m = r.metrics.map(|m| format!("{},{},{},{}", m.nrms_pct, m.rmse_pp, m.nrms_sd_pct, m.nrms_rms_pct));
            writeln!(
                w,
                "\"{}\",\"{}\",{},{},{},{},{},{},{:.3}",
                r.held_out,
                r.inputs.name(),
                r.regressor.name(),
                r.n_train,
                r.n_test,
                m.unwrap_or_else(|| ",,,".to_string()),
                r.coverage,
                r.flagged,
                r.seconds
            )?;
        }
        Ok(())
    })
    .map_err(io_err(path))
}

/// Per input set, the best pooled row over the regressors (lowest NRMS), in first-seen order.
pub fn best_pooled(rows: &[ProtocolRow]) -> Vec<&ProtocolRow> {
    let mut out: Vec<&ProtocolRow> = Vec::new();
    for r in rows.iter().filter(|r| r.held_out == POOLED) {
        let v = r.metrics.map_or(f64::INFINITY, |m| m.nrms_pct);
        match out.iter_mut().find(|b| b.inputs == r.inputs) {
            Some(b) => {
                if v < b.metrics.map_or(f64::INFINITY, |m| m.nrms_pct) {
                    *b = r;
                }
            }
            None => out.push(r),
        }
    }
    out
}

/// How much lower than `omega`'s an input set's NRMS must be to count as beating it: 10 %
/// (a fraction of a point between two fits is noise, not evidence of reading the patch).
pub const BEATS_OMEGA_MARGIN: f64 = 0.9;

/// Whether each input set reads the contact patch in this protocol: its best pooled NRMS is
/// below [`BEATS_OMEGA_MARGIN`] times the best of `omega` alone (the leak detector). `None`
/// without an `omega` row.
pub fn reads_patch(rows: &[ProtocolRow]) -> Vec<(InputSet, f64, Option<bool>)> {
    let best = best_pooled(rows);
    let nrms = |r: &ProtocolRow| r.metrics.map_or(f64::NAN, |m| m.nrms_pct);
    let omega = best.iter().find(|r| r.inputs == InputSet::Omega).map(|r| nrms(r));
    best.iter().map(|r| (r.inputs, nrms(r), omega.map(|o| nrms(r) < BEATS_OMEGA_MARGIN * o))).collect()
}

/// A protocol's table as markdown: pooled NRMS and coverage per input set and regressor, and
/// per input set whether it beats `omega`.
pub fn protocol_markdown(protocol: Protocol, rows: &[ProtocolRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}: pooled held-out NRMS (%), coverage of |error| <= 2 spread\n", protocol.name());
    let _ = writeln!(s, "| inputs | regressor | n_test | NRMS % | RMSE pp | coverage | flagged |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in rows.iter().filter(|r| r.held_out == POOLED) {
        let (n, e) = r.metrics.map_or((f64::NAN, f64::NAN), |m| (m.nrms_pct, m.rmse_pp));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {n:.2} | {e:.3} | {:.1} % | {:.1} % |",
            r.inputs.name(),
            r.regressor.name(),
            r.n_test,
            100.0 * r.coverage,
            100.0 * r.flagged
        );
    }
    let _ = writeln!(
        s,
        "\nAn input set reads the contact patch only where it beats `omega` (wheel speed alone) by more than 10 %:\n"
    );
    for (inputs, nrms, beats) in reads_patch(rows) {
        let verdict = match (inputs, beats) {
            (InputSet::Omega, _) => "the leak detector",
            (_, Some(true)) => "beats omega: reads the contact patch",
            (_, Some(false)) => "does not beat omega: no evidence it reads the contact patch",
            (_, None) => "no omega row to compare with",
        };
        let _ = writeln!(s, "- {}: best {nrms:.2} %, {verdict}", inputs.name());
    }
    s
}
