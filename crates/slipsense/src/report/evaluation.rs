//! The figures and report of the paper's evaluation (section V): Fig. 19 (NRMS bars per data
//! set, ours beside the paper's Table II), Figs. 20-23 (estimated vs measured slip per data set,
//! for the `ax,az` and `az` inputs the paper picks), Fig. 24 (10-fold CV boxplots per input set)
//! and Fig. 25 (CV mean and variance), and [`write_reproduce`], which writes every file of
//! `slipsense reproduce`.

use std::path::Path;

use super::html::Report;
use super::paper;
use super::plot::{
    Axis, BarChart, BarSeries, BoxChart, BoxItem, Figure, LegendPosition, MarkerShape, Panel, Series, XyChart,
};
pub use super::results::table2_table;
use super::results::{self, cell, cv_summary, CvSummary};
use super::table::{Cell, Table};
use super::{write_figure, ReportError};
use crate::campaign::Summary;
use crate::eval::protocol::{protocol_rows, JobResult, Protocol, ProtocolRow};
use crate::learn::model::RegressorKind;
use crate::samples::{InputSet, SampleSet};

const PANEL_LETTERS: [&str; 4] = ["(a)", "(b)", "(c)", "(d)"];

fn upper(r: RegressorKind) -> String {
    r.name().to_uppercase()
}

/// Fig. 19: per data set, the test NRMS of each regressor for each input set, with the paper's.
pub fn fig19_nrms_bars(table2: &[JobResult]) -> Figure {
    let panels = (1..=4u8)
        .map(|d| {
            let series = RegressorKind::ALL
                .iter()
                .map(|&r| {
                    let ours = InputSet::ALL.iter().map(|&i| cell(table2, d, r, i).unwrap_or(f64::NAN)).collect();
                    let theirs = InputSet::ALL.iter().map(|&i| paper::table2(d, r, i).unwrap_or(f64::NAN)).collect();
                    BarSeries::new(upper(r), ours).with_reference(theirs)
                })
                .collect();
            Panel::new(
                format!("{} Data Set {d}", PANEL_LETTERS[usize::from(d - 1)]),
                BarChart {
                    x_label: "input set".into(),
                    y: Axis::new("test NRMS (%)"),
                    groups: InputSet::ALL.iter().map(|i| i.name().to_string()).collect(),
                    series,
                    reference_label: Some("paper (Table II)".into()),
                    legend: LegendPosition::Above,
                },
            )
        })
        .collect();
    Figure::grid("NRMS errors per data set (Fig. 19): ours as bars, the paper's Table II as diamonds", 2, panels)
}

/// Figs. 20-23: estimated vs measured slip (%) on data set `d`'s test rows, one panel per
/// regressor, for the `ax,az` and `az` inputs.
pub fn fig_estimated_vs_measured(table2: &[JobResult], d: u8) -> Figure {
    let panels = RegressorKind::ALL
        .iter()
        .map(|&r| {
            let mut chart = XyChart::new("measured slip ratio κ (%)", "estimated slip ratio κ (%)")
                .identity_line()
                .legend(LegendPosition::UpperLeft);
            for (inputs, shape) in [(InputSet::AxAz, MarkerShape::Triangle), (InputSet::Az, MarkerShape::Circle)] {
                if let Some(res) =
                    table2.iter().find(|x| x.job.dataset == d && x.job.regressor == r && x.job.inputs == inputs)
                {
                    let x = res.y_test.iter().map(|v| 100.0 * v).collect();
                    let y = res.y_pred.iter().map(|v| 100.0 * v).collect();
                    let name = format!("{} (NRMS {:.2} %)", inputs.name(), res.metrics.nrms_pct);
                    chart = chart.series(Series::markers(name, x, y, shape).with_marker(shape, 3));
                }
            }
            Panel::new(upper(r), chart)
        })
        .collect();
    Figure::grid(format!("Estimated vs measured slip ratio, Data Set {d} test rows (Fig. {})", 19 + d), 2, panels)
}

/// Fig. 24: the 10 per-fold NRMS values of each regressor, one panel per input set.
pub fn fig24_cv_boxplots(cv: &[CvSummary]) -> Figure {
    let panels = InputSet::ALL
        .iter()
        .enumerate()
        .map(|(k, &inputs)| {
            let boxes = RegressorKind::ALL
                .iter()
                .filter_map(|&r| cv.iter().find(|c| c.inputs == inputs && c.regressor == r))
                .map(|c| BoxItem { label: upper(c.regressor), values: c.folds.clone(), color: None })
                .collect();
            Panel::new(
                format!("{} {} as input", PANEL_LETTERS[k], inputs.name()),
                BoxChart { x_label: "regressor".into(), y: Axis::new("fold NRMS (%)"), boxes, show_mean: true },
            )
        })
        .collect();
    Figure::grid("Boxplot of 10-fold CV results on Data Set 4 (Fig. 24)", 2, panels)
}

/// Fig. 25: the CV mean and variance of each regressor for each input set.
pub fn fig25_cv_mean_variance(cv: &[CvSummary]) -> Figure {
    let bars = |title: &str, y: &str, f: fn(&CvSummary) -> f64| {
        let series = RegressorKind::ALL
            .iter()
            .map(|&r| {
                let v = InputSet::ALL
                    .iter()
                    .map(|&i| cv.iter().find(|c| c.inputs == i && c.regressor == r).map(f).unwrap_or(f64::NAN))
                    .collect();
                BarSeries::new(upper(r), v)
            })
            .collect();
        Panel::new(
            title,
            BarChart {
                x_label: "input set".into(),
                y: Axis::new(y),
                groups: InputSet::ALL.iter().map(|i| i.name().to_string()).collect(),
                series,
                reference_label: None,
                legend: LegendPosition::Above,
            },
        )
    };
    Figure::grid(
        "Mean and variance of the 10-fold CV NRMS on Data Set 4 (Fig. 25)",
        2,
        vec![bars("(a) mean", "mean NRMS (%)", |c| c.mean), bars("(b) variance", "NRMS variance (%²)", |c| c.variance)],
    )
    .with_size(1400, 560)
}

/// The CV table: mean (variance) per regressor and input set, for the ANN the mean steps, and
/// the folds that stopped at their step limit, marked; `overrides` as
/// [`results::hyperparameters_note`].
pub fn cv_table(cv: &[CvSummary], cv10: &[JobResult], overrides: &[String]) -> Table {
    let mut header = vec!["regressor".to_string()];
    header.extend(InputSet::ALL.iter().map(|i| format!("{} mean (var)", i.name())));
    let (best_r, best_i, best_v) = paper::CV10_BEST_MEAN;
    let mut t = Table::new("10-fold CV on Data Set 4: NRMS (%) mean (variance)", header).with_note(format!(
        "The paper gives only its best CV mean: {} with the {} input, {best_v:.2} % (section V.B). For the ANN: the \
         mean Rprop+ steps of its 10 fits.\n\n{}\n\n{}",
        upper(best_r),
        best_i.name(),
        results::step_limit_note(cv10),
        results::hyperparameters_note(overrides)
    ));
    for r in RegressorKind::ALL {
        let mut row = vec![Cell::text(upper(r))];
        for i in InputSet::ALL {
            row.push(match cv.iter().find(|c| c.inputs == i && c.regressor == r) {
                Some(c) => c.cell(),
                None => Cell::text("–"),
            });
        }
        t = t.row(row);
    }
    t
}

/// Fit time and work per regressor over a protocol's jobs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RegressorTiming {
    /// The regressor.
    pub regressor: RegressorKind,
    /// Fits.
    pub fits: usize,
    /// Summed fit + predict seconds (CPU-parallel fits overlap in wall time).
    pub seconds: f64,
    /// Mean steps per fit (Rprop steps, trees, solver iterations).
    pub mean_steps: f64,
    /// Largest steps of one fit.
    pub max_steps: usize,
    /// Fits that stopped at their step limit.
    pub not_converged: usize,
}

/// Per-regressor timing over `results`.
pub fn timings(results: &[JobResult]) -> Vec<RegressorTiming> {
    RegressorKind::ALL
        .iter()
        .map(|&r| {
            let rs: Vec<&JobResult> = results.iter().filter(|x| x.job.regressor == r).collect();
            let n = rs.len().max(1) as f64;
            RegressorTiming {
                regressor: r,
                fits: rs.len(),
                seconds: rs.iter().map(|x| x.seconds).sum(),
                mean_steps: rs.iter().map(|x| x.report.steps as f64).sum::<f64>() / n,
                max_steps: rs.iter().map(|x| x.report.steps).max().unwrap_or(0),
                not_converged: rs.iter().filter(|x| x.report.stop == crate::learn::Stop::MaxSteps).count(),
            }
        })
        .collect()
}

/// The run box's lines for one protocol's fits (`what`: `Table II` or `10-fold CV`): their
/// count and summed fit-seconds, then one line per regressor.
pub fn run_box_fits(what: &str, timings: &[RegressorTiming]) -> Vec<(String, String)> {
    let fits: usize = timings.iter().map(|t| t.fits).sum();
    let seconds: f64 = timings.iter().map(|t| t.seconds).sum();
    let limit: usize = timings.iter().map(|t| t.not_converged).sum();
    let mut kv = vec![(
        format!("{what} fits"),
        format!("{fits} fits, {seconds:.1} fit-seconds summed (fits run side by side), {limit} at the step limit"),
    )];
    kv.extend(timings.iter().filter(|t| t.fits > 0).map(|t| {
        (
            format!("{what} fits: {}", upper(t.regressor)),
            format!(
                "{} fits, {:.1} fit-seconds, mean {:.0} steps (max {}), {} at the step limit",
                t.fits, t.seconds, t.mean_steps, t.max_steps, t.not_converged
            ),
        )
    }));
    kv
}

/// Everything `reproduce` writes besides the analysis figures.
pub struct ReproduceInputs<'a> {
    /// The campaign's samples.
    pub samples: &'a SampleSet,
    /// The pre-processing summary.
    pub summary: &'a Summary,
    /// Table II results (64).
    pub table2: &'a [JobResult],
    /// CV results (160).
    pub cv10: &'a [JobResult],
    /// The seed.
    pub seed: u64,
    /// The plan, as TOML text.
    pub plan: &'a str,
    /// Hyperparameters other than the paper's, as `regressor.key=value` (named under the
    /// tables); empty for `reproduce`, which runs the paper's.
    pub overrides: &'a [String],
    /// Wall times of the stages, s.
    pub stages: &'a [(String, f64)],
    /// **[beyond]** Results of the generalisation protocols (`reproduce --beyond`), each written
    /// as `PROTOCOL.csv` and shown beside Table II; empty by default. A `table2` entry holds
    /// Table II Data Set 4 of the input sets beyond the paper.
    pub beyond: &'a [(Protocol, Vec<JobResult>)],
}

/// **[beyond]** The protocols beside Table II: per input set, Table II Data Set 4 and the
/// 10-fold CV mean of the best regressor (the seen-condition figures), and each protocol's
/// pooled held-out NRMS of the best regressor (named), its coverage, and whether the input set
/// beats `omega` there (reads the contact patch).
pub fn protocols_table(table2: &[JobResult], cv10: &[JobResult], beyond: &[(Protocol, Vec<JobResult>)]) -> Table {
    let protos: Vec<(Protocol, Vec<ProtocolRow>)> =
        beyond.iter().filter(|(p, _)| !p.is_paper()).map(|(p, r)| (*p, protocol_rows(r))).collect();
    let extra = |which: Protocol| beyond.iter().filter(move |(p, _)| *p == which).flat_map(|(_, r)| r.iter());
    let extra_t2: Vec<&JobResult> = extra(Protocol::Table2).collect();
    let all_cv: Vec<JobResult> = cv10.iter().chain(extra(Protocol::Cv10)).cloned().collect();
    let cv = cv_summary(&all_cv);
    let mut header = vec!["inputs".to_string(), "table2 DS4".to_string(), "cv10 mean".to_string()];
    header.extend(protos.iter().map(|(p, _)| p.name().to_string()));
    let mut t = Table::new(
        "Beyond the paper: pooled held-out NRMS (%) of the best regressor per input set; coverage of |error| <= 2 spread",
        header,
    )
    .with_note(
        "Each cell: the best regressor's NRMS over all held-out rows (pooled), the regressor, the share of those rows \
         with |error| <= 2 spread, and whether the input set beats omega (wheel speed alone, the leak detector) by \
         more than 10 %: an input set reads the contact patch only where it beats omega. The leak is real on a rig, \
         not an artefact of the simulator: a Flat-Trac computes its slip label from the wheel speed (SL = Omega \
         Re_ref / V_belt - 1), so in a campaign at a few fixed belt speeds the wheel speed alone predicts the label. \
         This table is one campaign on one sensor chain; which of its conclusions hold on both chains (a MEMS, DC \
         sensor: --plan paper-mems; the paper's IEPE, AC one: --plan paper) is measured in the repository's \
         bench/protocols/RESULTS.md: there the omega leak on lolo and loro, and the sets that need no DC level \
         beating az on unseen speeds and conditions, hold on both.",
    );
    let all_t2: Vec<&JobResult> = table2.iter().chain(extra_t2).filter(|r| r.job.dataset == 4).collect();
    let mut inputs: Vec<InputSet> = Vec::new();
    for (_, rows) in &protos {
        for r in rows {
            if !inputs.contains(&r.inputs) {
                inputs.push(r.inputs);
            }
        }
    }
    for i in inputs {
        let t2 = all_t2
            .iter()
            .filter(|r| r.job.inputs == i)
            .min_by(|a, b| a.metrics.nrms_pct.total_cmp(&b.metrics.nrms_pct))
            .map(|r| format!("{:.2} ({})", r.metrics.nrms_pct, upper(r.job.regressor)))
            .unwrap_or_else(|| "–".into());
        let cv_best = cv
            .iter()
            .filter(|c| c.inputs == i)
            .min_by(|a, b| a.mean.total_cmp(&b.mean))
            .map(|c| format!("{:.2} ({})", c.mean, upper(c.regressor)))
            .unwrap_or_else(|| "–".into());
        let mut row = vec![Cell::text(i.name()), Cell::text(t2), Cell::text(cv_best)];
        for (_, rows) in &protos {
            let verdicts = results::reads_patch(rows);
            let best = results::best_pooled(rows).into_iter().find(|r| r.inputs == i);
            row.push(match best {
                Some(b) => {
                    let nrms = b.metrics.map_or(f64::NAN, |m| m.nrms_pct);
                    let v = verdicts.iter().find(|v| v.0 == i).and_then(|v| v.2);
                    let verdict = match (i, v) {
                        (InputSet::Omega, _) => "the leak detector",
                        (_, Some(true)) => "reads the patch",
                        (_, Some(false)) => "does not beat omega",
                        (_, None) => "",
                    };
                    Cell::text(format!("{nrms:.2} ({}), {:.0} %, {verdict}", upper(b.regressor), 100.0 * b.coverage))
                }
                None => Cell::text("–"),
            });
        }
        t = t.row(row);
    }
    t
}

/// Write `table2.csv`, `table2.md`, `cv10.csv`, `summary.json`, the figures (SVG + PNG) and
/// `index.html` into `dir`. `analysis` are extra figures (file stem, figure, caption) shown
/// first in the report, e.g. the data-analysis figures of the paper's section III.
pub fn write_reproduce(
    dir: &Path,
    r: &ReproduceInputs<'_>,
    analysis: &[(String, Figure, String)],
) -> Result<Vec<String>, ReportError> {
    let mut written = Vec::new();
    results::write_table2_csv(&dir.join("table2.csv"), r.table2)?;
    results::write_table2_md(&dir.join("table2.md"), r.table2, r.overrides)?;
    results::write_cv10_csv(&dir.join("cv10.csv"), r.cv10)?;
    written.extend(["table2.csv", "table2.md", "cv10.csv"].map(String::from));
    let cv = cv_summary(r.cv10);
    let t_table2 = timings(r.table2);
    let t_cv10 = timings(r.cv10);

    let summary = serde_json::json!({
        "seed": r.seed,
        "preprocess": {
            "recordings": r.summary.recordings,
            "revolutions": r.summary.revolutions,
            "skipped": r.summary.skipped.total(),
            "skipped_detail": r.summary.skipped.to_string(),
            "edge": r.summary.edge,
            "raw_samples": r.summary.raw_samples,
        },
        "samples": r.samples.rows.len(),
        "stages_s": r.stages.iter().map(|(k, v)| (k.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "table2": r.table2.iter().map(|x| serde_json::json!({
            "dataset": x.job.dataset, "inputs": x.job.inputs.name(), "regressor": x.job.regressor.name(),
            "metrics": x.metrics, "paper_nrms_pct": paper::table2(x.job.dataset, x.job.regressor, x.job.inputs),
            "stop": x.report.stop, "steps": x.report.steps, "seconds": x.seconds,
        })).collect::<Vec<_>>(),
        "cv10": cv,
        "paper_cv10_best_mean": {"regressor": paper::CV10_BEST_MEAN.0.name(), "inputs": paper::CV10_BEST_MEAN.1.name(), "nrms_pct": paper::CV10_BEST_MEAN.2},
        "timing_table2": t_table2,
        "timing_cv10": t_cv10,
    });
    let json = serde_json::to_vec_pretty(&summary)
        .map_err(|e| ReportError::Io { path: dir.join("summary.json"), source: std::io::Error::other(e) })?;
    let p = dir.join("summary.json");
    crate::util::write_bytes_atomic(&p, &json).map_err(|source| ReportError::Io { path: p, source })?;
    written.push("summary.json".into());

    let mut figs: Vec<(String, Figure, String)> = analysis.to_vec();
    figs.push((
        "fig19_nrms".into(),
        fig19_nrms_bars(r.table2),
        "Test NRMS per data set: our four regressors for each input set (bars) beside the paper's Table II (diamonds)."
            .into(),
    ));
    for d in 1..=4u8 {
        figs.push((
            format!("fig{}_estimated_ds{d}", 19 + d),
            fig_estimated_vs_measured(r.table2, d),
            format!("Estimated against measured slip on the Data Set {d} test rows, ax,az and az inputs; the dashed line is y = x."),
        ));
    }
    figs.push((
        "fig24_cv_boxplots".into(),
        fig24_cv_boxplots(&cv),
        "Per-fold NRMS of the 10-fold CV on Data Set 4 (x: mean).".into(),
    ));
    figs.push((
        "fig25_cv_mean_variance".into(),
        fig25_cv_mean_variance(&cv),
        "Mean and variance of the per-fold NRMS.".into(),
    ));
    for (stem, fig, _) in &figs {
        write_figure(dir, stem, fig)?;
        written.push(format!("{stem}.svg"));
        written.push(format!("{stem}.png"));
    }

    let mut html = Report::new("slipsense: slip ratio from an intelligent tire, the paper reproduced");
    html.paragraph(
        "Xu, Tang, Askari, Zhou, Khajepour, \u{201c}A Direct Slip Ratio Estimation Method based on an Intelligent Tire \
         and Machine Learning\u{201d}, reproduced end to end on slipsense's simulated flat-belt campaign. Our numbers \
         come from the simulator; the paper's published numbers are shown beside them, labelled as the paper's.",
    );
    let mut kv = vec![
        ("seed".to_string(), r.seed.to_string()),
        ("pre-processing".to_string(), r.summary.to_string()),
        ("samples".to_string(), r.samples.rows.len().to_string()),
    ];
    for (k, v) in r.stages {
        kv.push((format!("time: {k}"), format!("{v:.1} s")));
    }
    kv.extend(run_box_fits("Table II", &t_table2));
    kv.extend(run_box_fits("10-fold CV", &t_cv10));
    html.key_values("Run", kv);
    let n_analysis = analysis.len();
    if n_analysis > 0 {
        html.heading(2, "Data analysis (paper section III)");
    }
    for (i, (_, fig, caption)) in figs.iter().enumerate() {
        if i == n_analysis {
            html.heading(2, "Table II: 70/30 split per data set");
            html.table(table2_table(r.table2, r.overrides));
        }
        if i == n_analysis + 5 {
            html.heading(2, "10-fold cross-validation on Data Set 4");
            html.table(cv_table(&cv, r.cv10, r.overrides));
        }
        html.figure(fig, caption.clone())?;
    }
    if !r.beyond.is_empty() {
        for (p, res) in r.beyond {
            match p {
                Protocol::Table2 => {
                    results::write_table2_csv(&dir.join("table2_beyond.csv"), res)?;
                    written.push("table2_beyond.csv".into());
                }
                Protocol::Cv10 => {
                    results::write_cv10_csv(&dir.join("cv10_beyond.csv"), res)?;
                    written.push("cv10_beyond.csv".into());
                }
                _ => written.extend(results::write_protocol(dir, *p, res, r.seed, r.overrides)?),
            }
        }
        html.heading(2, "Beyond the paper: generalisation protocols beside Table II");
        html.paragraph(
            "loso: leave one belt speed out; lolo: leave one load out; loro: leave one run out (blocked); unseen: \
             train on this campaign, test on simulated runs at 45 and 90 km/h, at 3350 N and at friction 0.6, each \
             with the paper's three programmes. Per-fold rows are in PROTOCOL.csv.",
        );
        html.table(protocols_table(r.table2, r.cv10, r.beyond));
    }
    html.heading(2, "Plan");
    html.preformatted(r.plan);
    html.write(&dir.join("index.html"))?;
    written.push("index.html".into());
    Ok(written)
}
