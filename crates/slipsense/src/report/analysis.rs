//! The data-analysis figures of the paper's section III (Figs. 6-13, 15, 17), built from the
//! numbers of [`crate::analysis`], with their captions and the statement checks.
//!
//! File stems (stable; each written as `.svg` and `.png`):
//!
//! | stem | paper | shows | needs |
//! |------|-------|-------|-------|
//! | `fig06_accelerations` | Fig. 6 | ax, ay, az against wheel angle, free rolling, 60 km/h 4020 N | recording |
//! | `fig07_ax`, `fig08_ay`, `fig09_az` | Figs. 7-9 | (a) the 20-point window of each revolution against angle, coloured by slip; (b) each window value against slip, coloured by angle (Data Set 3, 60 km/h, 2680 N) | samples |
//! | `fig10_az_features` | Fig. 10 | az in the ±35° window at the held slip levels of Data Set 1, 60 km/h, 2680 N, with z_min, z_lp, z_tp marked | recording |
//! | `fig11_z_min` | Fig. 11 | z_min against slip, per speed (panel) and load (series) | samples |
//! | `fig12_z_diff` | Fig. 12 | z_diff = z_lp - z_tp against slip, per speed and load | samples |
//! | `fig13_fx` | Fig. 13 | the rig's Fx against slip, per speed and load | samples with `fx_n` |
//! | `fig15_deformation` | Fig. 15 | vertical deformation by double integration of az, driving against braking | recording |
//! | `fig17_vz_patch` | Fig. 17 | v_z over the revolution with the detected points B and D and the ±35° window (A, E) | recording |
//!
//! Angles are measured from the contact-patch centre: negative on the leading edge, positive on
//! the trailing edge, as in the paper.

use super::color::{palette, Colormap, Rgb};
use super::plot::{
    Axis, ColorBar, ColorLinesChart, ColorScatterChart, Curve, Figure, LabelledPoint, LegendPosition, MarkerShape,
    Panel, Series, XyChart,
};
use crate::analysis::{
    self, az_shape, condition_fits, conditions, in_condition, saturation, sign_agreement, DeformationComparison,
    RevolutionCurve,
};
use crate::revolution::Features;
use crate::samples::{Axis as SensorAxis, SampleSet};

/// The stems of every analysis figure, in report order.
pub const FIGURE_STEMS: [&str; 10] = [
    "fig06_accelerations",
    "fig07_ax",
    "fig08_ay",
    "fig09_az",
    "fig10_az_features",
    "fig11_z_min",
    "fig12_z_diff",
    "fig13_fx",
    "fig15_deformation",
    "fig17_vz_patch",
];

/// What the figures are drawn from.
#[derive(Debug, Clone, Default)]
pub struct AnalysisData {
    /// The campaign's samples.
    pub samples: SampleSet,
    /// The scalar features, one per sample.
    pub features: Vec<Features>,
    /// The features were computed from the 20-point window ([`analysis::window_features`])
    /// rather than by the pipeline.
    pub features_from_window: bool,
    /// Curves from the recordings (empty when the input was a samples file).
    pub curves: RecordingCurves,
}

/// The per-revolution curves the recording figures need.
#[derive(Debug, Clone, Default)]
pub struct RecordingCurves {
    /// Fig. 6 and 17: the free-rolling revolution.
    pub fig06: Option<RevolutionCurve>,
    /// Fig. 10: one revolution per held slip level.
    pub fig10: Vec<RevolutionCurve>,
    /// Fig. 15: driving against braking.
    pub fig15: Option<DeformationComparison>,
    /// Why a recording figure could not be drawn although recordings were given.
    pub notes: Vec<(String, String)>,
}

/// Which runs and revolutions the recording figures use ([`analysis::pick_free_rolling`],
/// [`analysis::pick_run`], [`analysis::pick_levels`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Picks {
    /// Fig. 6 and 17: run and revolution.
    pub fig06: Option<(String, usize)>,
    /// Fig. 10: run and revolutions.
    pub fig10: Option<(String, Vec<usize>)>,
    /// Fig. 15: run.
    pub fig15: Option<String>,
}

impl Picks {
    /// Choose from the samples.
    pub fn choose(set: &SampleSet) -> Picks {
        let fig10 = analysis::pick_run(set, Some(1), 60.0, 2680.0).map(|r| {
            let revs = analysis::pick_levels(set, &r, 8);
            (r, revs)
        });
        Picks { fig06: analysis::pick_free_rolling(set), fig10, fig15: analysis::pick_run(set, Some(1), 60.0, 4020.0) }
    }

    /// The runs whose recordings are needed, without repeats.
    pub fn runs(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for r in [self.fig06.as_ref().map(|x| &x.0), self.fig10.as_ref().map(|x| &x.0), self.fig15.as_ref()]
            .into_iter()
            .flatten()
        {
            if !v.contains(r) {
                v.push(r.clone());
            }
        }
        v
    }
}

impl RecordingCurves {
    /// Add the curves that run `run` (its recording and extraction) is picked for.
    pub fn add_run(
        &mut self,
        picks: &Picks,
        rec: &crate::recording::Recording,
        ex: &crate::revolution::Extraction,
        pre: &crate::revolution::PreprocessConfig,
    ) -> Result<(), analysis::AnalysisError> {
        let run = ex.samples.first().map(|s| s.run.clone()).unwrap_or_default();
        let cfg = analysis::CurveConfig::default();
        if let Some((r, k)) = &picks.fig06 {
            if *r == run {
                self.fig06 = analysis::revolution_curve(rec, ex, pre, &cfg, *k)?;
            }
        }
        if let Some((r, revs)) = &picks.fig10 {
            if *r == run {
                self.fig10 = analysis::revolution_curves(rec, ex, pre, &cfg, |s| revs.contains(&s.revolution))?;
            }
        }
        if picks.fig15.as_deref() == Some(run.as_str()) {
            let curves = analysis::revolution_curves(rec, ex, pre, &cfg, |_| true)?;
            let offsets = analysis::axle_offsets(&ex.samples, &ex.patches);
            // Curves may leave out unusable revolutions: keep the offsets aligned with them.
            let aligned = offsets.map(|o| {
                curves
                    .iter()
                    .filter_map(|c| {
                        ex.samples.iter().position(|s| s.revolution == c.revolution).and_then(|i| o.get(i).copied())
                    })
                    .collect::<Vec<f64>>()
            });
            self.fig15 = analysis::deformation_comparison(&curves, aligned.as_deref());
            if self.fig15.is_none() {
                self.notes
                    .push(("fig15_deformation".into(), format!("run {run} has no driving and braking revolutions")));
            }
        }
        Ok(())
    }
}

/// The figures, the ones skipped (stem, reason) and the statement checks (JSON).
#[derive(Debug, Clone)]
pub struct AnalysisFigures {
    /// `(stem, figure, caption)` in report order.
    pub figures: Vec<(String, Figure, String)>,
    /// `(stem, reason)` of the figures not drawn.
    pub skipped: Vec<(String, String)>,
    /// The statement checks' numbers.
    pub checks: serde_json::Value,
}

const ANGLE: &str = "wheel angle from the patch centre (deg; < 0 leading, > 0 trailing)";
const SLIP: &str = "slip ratio κ (%)";

fn pct(v: Option<f64>) -> f64 {
    v.map_or(f64::NAN, |k| 100.0 * k)
}

fn speeds(set: &SampleSet) -> Vec<f64> {
    let mut v: Vec<f64> = Vec::new();
    for c in conditions(set) {
        if !v.iter().any(|s| (s - c.vx_kmh).abs() < 1e-9) {
            v.push(c.vx_kmh);
        }
    }
    v
}

fn loads(set: &SampleSet) -> Vec<f64> {
    let mut v: Vec<f64> = conditions(set).iter().map(|c| c.fz_n).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

/// Figs. 11-13: `values` against slip, one panel per speed, one marker series per load.
fn per_condition_figure(set: &SampleSet, values: &[f64], y_label: &str, title: &str) -> Figure {
    let ls = loads(set);
    let panels: Vec<Panel> = speeds(set)
        .iter()
        .enumerate()
        .map(|(p, &v)| {
            let mut chart = XyChart::new(SLIP, y_label).legend(LegendPosition::UpperLeft);
            for (i, &fz) in ls.iter().enumerate() {
                let c = analysis::Condition { vx_kmh: v, fz_n: fz };
                let (x, y) =
                    analysis::slip_pairs(set, values, |s| in_condition(s, &c), f64::NEG_INFINITY, f64::INFINITY);
                if x.is_empty() {
                    continue;
                }
                let shape = [MarkerShape::Circle, MarkerShape::Triangle, MarkerShape::Square][i % 3];
                chart = chart.series(
                    Series::markers(format!("{fz:.0} N"), x, y, shape).with_marker(shape, 2).with_color(palette(i)),
                );
            }
            chart = chart.vline(0.0, None, true);
            Panel::new(format!("({}) {v:.0} km/h", ['a', 'b', 'c', 'd'][p % 4]), chart)
        })
        .collect();
    let n = panels.len().max(1);
    Figure::grid(title, 1, panels).with_size(1000, (430 * n as u32 + 60).min(4000))
}

/// Fig. 6; `h` is the window half-width, deg, of the samples' config.
fn fig06(c: &RevolutionCurve, h: f64) -> Figure {
    let axes: [(&str, &Vec<f64>, Rgb); 3] =
        [("a_x", &c.ax, palette(0)), ("a_y", &c.ay, palette(2)), ("a_z", &c.az, palette(3))];
    let panels = axes
        .iter()
        .enumerate()
        .map(|(i, (name, y, col))| {
            let chart = XyChart::new(ANGLE, format!("{name} (g)"))
                .series(Series::line(*name, c.angle_deg.clone(), (*y).clone()).with_color(*col))
                .x_range(-90.0, 90.0)
                .span(-h, h, Some(&format!("±{h}° window")))
                .legend(LegendPosition::Hidden);
            Panel::new(format!("({}) {name}", ['a', 'b', 'c'][i]), chart)
        })
        .collect();
    Figure::grid(
        format!("Accelerations at κ = {:.2} % ({}, revolution {}; Fig. 6)", pct(c.slip), c.run, c.revolution),
        1,
        panels,
    )
    .with_size(1000, 1250)
}

fn fig07_09(set: &SampleSet, run: &str, axis: SensorAxis, fig: u8) -> Figure {
    let rows: Vec<_> = set.rows.iter().filter(|s| s.run == run).collect();
    let angles = set.window_angles_deg();
    let h = set.preprocess_config().window_half_deg;
    let name = match axis {
        SensorAxis::X => "a_x",
        SensorAxis::Y => "a_y",
        SensorAxis::Z => "a_z",
    };
    let curves: Vec<Curve> =
        rows.iter().map(|s| Curve { x: angles.to_vec(), y: s.window(axis).to_vec(), value: pct(s.slip) }).collect();
    let left = ColorLinesChart {
        x: Axis::new(ANGLE),
        y: Axis::new(format!("{name} (g)")),
        curves,
        color_bar: ColorBar::new(SLIP),
        line_width: 1,
    };
    let (mut xs, mut ys, mut vs) = (Vec::new(), Vec::new(), Vec::new());
    for s in &rows {
        for (a, v) in angles.iter().zip(s.window(axis)) {
            xs.push(pct(s.slip));
            ys.push(*v);
            vs.push(*a);
        }
    }
    let right = ColorScatterChart::new(
        Axis::new(SLIP),
        Axis::new(format!("{name} window value (g)")),
        xs,
        ys,
        vs,
        ColorBar { colormap: Colormap::Viridis, ..ColorBar::new("window angle (deg)") },
    );
    Figure::grid(
        format!("{name} in the ±{h}° window, {run}, {} revolutions (Fig. {fig})", rows.len()),
        2,
        vec![
            Panel::new("(a) window against angle, coloured by slip", left),
            Panel::new("(b) window values against slip, coloured by angle", right),
        ],
    )
    .with_size(1500, 560)
}

fn fig10(curves: &[RevolutionCurve], h: f64) -> Figure {
    let (lo, hi) = curves
        .iter()
        .filter_map(|c| c.slip)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), k| (a.min(100.0 * k), b.max(100.0 * k)));
    let panel = |driving: bool| {
        let mut chart =
            XyChart::new(ANGLE, "a_z (g)").x_range(-h, h).legend(LegendPosition::LowerRight).vline(0.0, None, true);
        let mine: Vec<&RevolutionCurve> =
            curves.iter().filter(|c| c.slip.is_some_and(|k| if driving { k > 0.0 } else { k < 0.0 })).collect();
        for c in &mine {
            let k = pct(c.slip);
            let col = Colormap::Viridis.map(k, lo, hi);
            chart =
                chart.series(Series::line(format!("κ = {k:+.1} %"), c.angle_deg.clone(), c.az.clone()).with_color(col));
        }
        let extreme = mine.iter().max_by(|a, b| pct(a.slip).abs().total_cmp(&pct(b.slip).abs()));
        if let Some(c) = extreme {
            let m = c.marks;
            for (label, mk) in [("z_min", m.z_min), ("z_lp", m.z_lp), ("z_tp", m.z_tp)] {
                chart.points.push(LabelledPoint {
                    x: mk.angle_deg,
                    y: mk.value,
                    label: format!("{label} = {:.1} g", mk.value),
                    color: Some(Rgb(0xd6, 0x27, 0x28)),
                });
            }
        }
        let title = if driving { "(a) driving: z_lp > z_tp" } else { "(b) braking: z_lp < z_tp" };
        Panel::new(title, chart)
    };
    let run = curves.first().map(|c| c.run.clone()).unwrap_or_default();
    Figure::grid(
        format!("a_z at the held slip levels, {run}, with z_min, z_lp, z_tp (Fig. 10)"),
        2,
        vec![panel(true), panel(false)],
    )
    .with_size(1500, 620)
}

fn fig15(d: &DeformationComparison) -> Figure {
    let frame = if d.from_free_rolling_centre {
        "angle from the free-rolling patch centre (deg; < 0 leading)"
    } else {
        "angle from the patch centre (deg; < 0 leading)"
    };
    let groups = [("driving", &d.driving, palette(3)), ("braking", &d.braking, palette(0))];
    let panel = |zoom: bool| {
        let mut chart =
            XyChart::new(frame, "vertical deformation (mm, towards the axle)").legend(LegendPosition::Above);
        for (name, g, col) in groups {
            let label = format!("{name}, κ = {:+.1} % ({} rev.), peak at {:+.2}°", 100.0 * g.slip, g.n, g.peak_deg);
            chart = chart.series(Series::line(label, d.angle_deg.clone(), g.mm.clone()).with_color(col));
            chart.vlines.push(super::plot::VLine { x: g.peak_deg, label: None, dashed: true, color: Some(col) });
        }
        chart = chart.vline(0.0, None, false);
        if zoom {
            let top = d.driving.peak_mm.max(d.braking.peak_mm);
            chart = chart.x_range(-6.0, 6.0).y_range(top - 1.0, top + 0.2);
            Panel::new("(b) near the peak (dashed: the peaks)", chart)
        } else {
            Panel::new("(a) over the patch", chart.x_range(-45.0, 45.0))
        }
    };
    Figure::grid(
        format!("Vertical deformation from double integration of a_z, {} (Fig. 15)", d.run),
        2,
        vec![panel(false), panel(true)],
    )
    .with_size(1500, 600)
}

fn fig17(c: &RevolutionCurve, h: f64) -> Figure {
    let mut chart = XyChart::new(ANGLE, "vertical velocity v_z (m/s)")
        .series(Series::line("v_z", c.angle_deg.clone(), c.vz_m_s.clone()).with_color(palette(0)))
        .x_range(-60.0, 60.0)
        .span(-h, h, Some(&format!("window ±{h}°")))
        .legend(LegendPosition::Hidden)
        .vline(0.0, Some("centre"), true);
    for (label, a) in [("A", -h), ("B", c.b_deg), ("D", c.d_deg), ("E", h)] {
        let text = if label == "B" || label == "D" { format!("{label} ({a:+.1}°)") } else { label.to_string() };
        chart.points.push(LabelledPoint { x: a, y: c.vz_at(a), label: text, color: Some(Rgb(0xd6, 0x27, 0x28)) });
    }
    Figure::single(
        format!("v_z with points B, D and the ±{h}° window, {} rev. {} (Fig. 17)", c.run, c.revolution),
        chart,
    )
    .with_size(1000, 600)
}

fn skip(stem: &str, why: String, skipped: &mut Vec<(String, String)>) {
    if !why.is_empty() {
        skipped.push((stem.to_string(), why));
    }
}

fn fmt_fits(fits: &[analysis::ConditionFit], unit: &str) -> String {
    fits.iter()
        .map(|f| {
            format!(
                "{:.0} km/h {:.0} N: {:+.3} {unit}/% (R² {:.2})",
                f.condition.vx_kmh, f.condition.fz_n, f.fit.slope, f.fit.r2
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Build every figure the data allow, with captions that state the measured numbers.
pub fn build(d: &AnalysisData) -> AnalysisFigures {
    let set = &d.samples;
    // The window of the config that made the samples (the recording curves use the same one).
    let h = set.preprocess_config().window_half_deg;
    let mut figures: Vec<(String, Figure, String)> = Vec::new();
    let mut skipped: Vec<(String, String)> = d.curves.notes.clone();
    let mut checks = serde_json::Map::new();
    let no_rec = "needs the recordings (the input is a samples file)";
    let rec_reason = |stem: &str| -> String {
        if d.curves.notes.iter().any(|n| n.0 == stem) {
            String::new()
        } else if d.curves.fig06.is_none() && d.curves.fig10.is_empty() && d.curves.fig15.is_none() {
            no_rec.to_string()
        } else {
            "no usable revolution for it in the recordings".to_string()
        }
    };
    let z_min: Vec<f64> = d.features.iter().map(|f| f.z_min).collect();
    let z_diff: Vec<f64> = d.features.iter().map(|f| f.z_diff).collect();
    let fx_kn: Vec<f64> = set.rows.iter().map(|s| s.fx_n.map_or(f64::NAN, |v| v / 1000.0)).collect();
    let source = if d.features_from_window {
        "Features from the 20-point window (the samples file has no feature columns)."
    } else {
        "Features from every filtered sample in the window (pre-processing)."
    };

    // Fig. 6.
    match &d.curves.fig06 {
        Some(c) => {
            let s = az_shape(c);
            checks.insert("fig06_az_shape".into(), serde_json::json!(s));
            figures.push((
                FIGURE_STEMS[0].into(),
                fig06(c, h),
                format!(
                    "Filtered accelerations over the patch at free rolling. a_z has a low centre (z_min {:.1} g) and high \
                     sides (leading peak {:.1} g, trailing peak {:.1} g, against {:.1} g away from the patch); a_x has two \
                     opposite peaks at entry and exit; a_y shows no feature of its own.",
                    s.centre_g, s.lead_peak_g, s.trail_peak_g, s.away_g
                ),
            ));
        }
        None => skip(FIGURE_STEMS[0], rec_reason(FIGURE_STEMS[0]), &mut skipped),
    }

    // Figs. 7-9.
    match analysis::pick_run(set, Some(3), 60.0, 2680.0) {
        Some(run) => {
            for (k, axis) in [SensorAxis::X, SensorAxis::Y, SensorAxis::Z].into_iter().enumerate() {
                let cap = match axis {
                    SensorAxis::X => {
                        "The a_x window: two peaks of opposite sign at entry and exit whose magnitudes follow slip."
                    }
                    SensorAxis::Y => "The a_y window: no ordering by slip.",
                    SensorAxis::Z => {
                        "The a_z window: the leading-trailing peak difference and the centre minimum change with slip."
                    }
                };
                figures.push((FIGURE_STEMS[1 + k].into(), fig07_09(set, &run, axis, 7 + k as u8), cap.to_string()));
            }
        }
        None => {
            for stem in &FIGURE_STEMS[1..4] {
                skipped.push((stem.to_string(), "no samples".into()));
            }
        }
    }

    // Fig. 10.
    if d.curves.fig10.is_empty() {
        skip(FIGURE_STEMS[4], rec_reason(FIGURE_STEMS[4]), &mut skipped);
    } else {
        let diffs: Vec<String> =
            d.curves.fig10.iter().map(|c| format!("{:+.0} %: {:+.2} g", pct(c.slip), c.features.z_diff)).collect();
        figures.push((
            FIGURE_STEMS[4].into(),
            fig10(&d.curves.fig10, h),
            format!(
                "a_z in the window at each held slip level (one revolution each). z_lp > z_tp when driving and z_lp < z_tp \
                 when braking; z_diff = z_lp - z_tp per level: {}.",
                diffs.join(", ")
            ),
        ));
    }

    // Fig. 11.
    let zmin_fits = condition_fits(set, &z_min, -4.0, 4.0);
    checks.insert("fig11_z_min_fits_-4_to_4_pct".into(), serde_json::json!(zmin_fits));
    if zmin_fits.is_empty() {
        skipped.push((FIGURE_STEMS[5].into(), "no rows with slip and z_min".into()));
    } else {
        let by_speed: Vec<String> = speeds(set)
            .iter()
            .map(|&v| {
                let m: Vec<f64> =
                    zmin_fits.iter().filter(|f| (f.condition.vx_kmh - v).abs() < 1e-9).map(|f| f.mean_abs).collect();
                format!("{v:.0} km/h {:.2} g", m.iter().sum::<f64>() / m.len().max(1) as f64)
            })
            .collect();
        figures.push((
            FIGURE_STEMS[5].into(),
            per_condition_figure(set, &z_min, "z_min (g)", "Minimum vertical acceleration z_min against slip (Fig. 11)"),
            format!(
                "z_min against slip for every condition. Least-squares slopes over -4..4 %: {}. Mean |z_min|: {}. {source}",
                fmt_fits(&zmin_fits, "g"),
                by_speed.join(", ")
            ),
        ));
    }

    // Fig. 12.
    let sat = saturation(set, &z_diff);
    let sign = sign_agreement(set, &z_diff, 0.01, |_| true);
    checks.insert("fig12_z_diff_saturation".into(), serde_json::json!(sat));
    checks.insert("fig12_z_diff_sign_beyond_1_pct".into(), serde_json::json!(sign));
    if z_diff.iter().all(|v| !v.is_finite()) {
        skipped.push((FIGURE_STEMS[6].into(), "no z_diff values".into()));
    } else {
        let sats: Vec<String> = sat
            .iter()
            .map(|s| {
                format!(
                    "{:.0} km/h {:.0} N: slope beyond 8 % / slope in -4..8 % = {:.2}, z_diff at ±4 % {:+.2} / {:+.2} g",
                    s.condition.vx_kmh, s.condition.fz_n, s.ratio, s.at_plus_4, s.at_minus_4
                )
            })
            .collect();
        figures.push((
            FIGURE_STEMS[6].into(),
            per_condition_figure(set, &z_diff, "z_diff = z_lp - z_tp (g)", "Leading-trailing peak difference z_diff against slip (Fig. 12)"),
            format!(
                "z_diff against slip. Sign: positive in {}/{} driving rows (κ >= 1 %), negative in {}/{} braking rows. {}. {source}",
                sign.driving_positive,
                sign.driving,
                sign.braking_negative,
                sign.braking,
                if sats.is_empty() { "No condition reaches beyond 8 %".to_string() } else { sats.join("; ") }
            ),
        ));
    }

    // Fig. 13.
    if fx_kn.iter().all(|v| !v.is_finite()) {
        skipped.push((FIGURE_STEMS[7].into(), "the samples have no fx_n".into()));
    } else {
        figures.push((
            FIGURE_STEMS[7].into(),
            per_condition_figure(
                set,
                &fx_kn,
                "longitudinal force Fx (kN)",
                "Longitudinal force against slip (Fig. 13)",
            ),
            "The rig's Fx at the patch-centre time against slip: linear for small slip, saturating beyond about 10 %."
                .to_string(),
        ));
    }

    // Fig. 15.
    match &d.curves.fig15 {
        Some(f) => {
            checks.insert(
                "fig15_deformation".into(),
                serde_json::json!({
                    "run": f.run, "from_free_rolling_centre": f.from_free_rolling_centre,
                    "driving": {"n": f.driving.n, "slip": f.driving.slip, "peak_deg": f.driving.peak_deg, "peak_mm": f.driving.peak_mm,
                                "peak_from_detected_centre_deg": f.driving.peak_from_detected_deg, "centre_offset_deg": f.driving.centre_offset_deg},
                    "braking": {"n": f.braking.n, "slip": f.braking.slip, "peak_deg": f.braking.peak_deg, "peak_mm": f.braking.peak_mm,
                                "peak_from_detected_centre_deg": f.braking.peak_from_detected_deg, "centre_offset_deg": f.braking.centre_offset_deg},
                }),
            );
            let frame = if f.from_free_rolling_centre {
                format!(
                    "Angles from the free-rolling patch centre (the encoder angle of the detected centre extrapolated to κ = 0). \
                     The detected centre itself moves by {:+.2}° (driving) and {:+.2}° (braking)",
                    f.driving.centre_offset_deg, f.braking.centre_offset_deg
                )
            } else {
                "Angles from each revolution's detected centre (no encoder)".to_string()
            };
            figures.push((
                FIGURE_STEMS[8].into(),
                fig15(f),
                format!(
                    "Mean vertical deformation (double integral of a_z, parabola removed on the round arcs 40-70° from the \
                     centre). The largest deformation lies {:+.2}° from the centre when driving (towards the trailing edge) \
                     and {:+.2}° when braking (towards the leading edge), {:.1} mm deep. {frame}; measured from each \
                     revolution's detected centre the peaks lie at {:+.2}° and {:+.2}°.",
                    f.driving.peak_deg,
                    f.braking.peak_deg,
                    0.5 * (f.driving.peak_mm + f.braking.peak_mm),
                    f.driving.peak_from_detected_deg,
                    f.braking.peak_from_detected_deg
                ),
            ));
        }
        None => skip(FIGURE_STEMS[8], rec_reason(FIGURE_STEMS[8]), &mut skipped),
    }

    // Fig. 17.
    match &d.curves.fig06 {
        Some(c) => figures.push((
            FIGURE_STEMS[9].into(),
            fig17(c, h),
            format!(
                "v_z (de-meaned a_z integrated over the revolution) has its extremes B ({:+.1}°) and D ({:+.1}°) at patch \
                 entry and exit; their midpoint is the centre, and the 20 samples per axis are taken in the ±{h}° window \
                 (A to E).",
                c.b_deg, c.d_deg
            ),
        )),
        None => skip(FIGURE_STEMS[9], rec_reason(FIGURE_STEMS[9]), &mut skipped),
    }
    AnalysisFigures { figures, skipped, checks: serde_json::Value::Object(checks) }
}
