//! Build a demo report from synthetic data: one figure of every kind, a table with the paper's
//! values, and a key-value block. `cargo run -p slipsense --example report_demo -- OUT_DIR`
//! writes `OUT_DIR/index.html` and each figure as `OUT_DIR/<stem>.svg` / `.png`.

use std::error::Error;
use std::f64::consts::PI;
use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slipsense::report::plot::{
    Axis, BarChart, BarSeries, BoxChart, BoxItem, ColorBar, ColorLinesChart, ColorScatterChart,
    Curve, Figure, LegendPosition, MarkerShape, Panel, Series, XyChart,
};
use slipsense::report::{write_figure, Cell, Report, Table};

/// A synthetic contact-patch pulse: vertical acceleration (g) vs wheel angle (deg) at slip `k` (%).
fn a_z(angle: f64, k: f64) -> f64 {
    let w = 9.0;
    let centre = -(angle / w).powi(2) / 2.0;
    let base = -(40.0 + 0.8 * k) * centre.exp();
    let peaks = (12.0 + 0.3 * k) * (-((angle + 11.0) / 3.5).powi(2) / 2.0).exp()
        + (12.0 - 0.3 * k) * (-((angle - 11.0) / 3.5).powi(2) / 2.0).exp();
    base + peaks + 35.0
}

fn a_x(angle: f64, k: f64) -> f64 {
    let s = 1.0 + 0.06 * k.clamp(-8.0, 8.0);
    s * 30.0 * (-((angle + 9.0) / 4.0).powi(2) / 2.0).exp()
        - s * 30.0 * (-((angle - 9.0) / 4.0).powi(2) / 2.0).exp()
}

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/report_demo".into()),
    );
    std::fs::create_dir_all(&out)?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let angles: Vec<f64> = (0..=140).map(|i| -35.0 + 0.5 * i as f64).collect();
    let mut figs: Vec<(&str, Figure, &str)> = Vec::new();

    // Fig. 6: the three accelerations over one revolution at 0 % slip.
    let rev: Vec<f64> = (0..=720).map(|i| -180.0 + 0.5 * i as f64).collect();
    let noise = |rng: &mut ChaCha8Rng| rng.gen_range(-1.0..1.0);
    let ax: Vec<f64> = rev.iter().map(|&a| a_x(a, 0.0) + noise(&mut rng)).collect();
    let ay: Vec<f64> = rev.iter().map(|&_a| 0.8 * noise(&mut rng)).collect();
    let az: Vec<f64> = rev.iter().map(|&a| a_z(a, 0.0) + noise(&mut rng)).collect();
    let f6 = XyChart::new("wheel angle (deg)", "acceleration (g)")
        .series(Series::line("a_x", rev.clone(), ax))
        .series(Series::line("a_y", rev.clone(), ay))
        .series(Series::line("a_z", rev.clone(), az))
        .legend(LegendPosition::LowerRight);
    figs.push((
        "fig06",
        Figure::single("Acceleration at 0 % slip (60 km/h, 4020 N)", f6),
        "XY chart: three named line series with a legend.",
    ));

    // Figs. 7-9: (a) windows coloured by slip, (b) slip vs angle coloured by acceleration.
    let slips: Vec<f64> = (0..120).map(|i| -30.0 + 60.0 * i as f64 / 119.0).collect();
    let curves: Vec<Curve> = slips
        .iter()
        .map(|&k| Curve {
            x: angles.clone(),
            y: angles.iter().map(|&a| a_x(a, k)).collect(),
            value: k,
        })
        .collect();
    let (mut sx, mut sy, mut sv) = (Vec::new(), Vec::new(), Vec::new());
    for &k in &slips {
        for &a in angles.iter().step_by(4) {
            sx.push(a);
            sy.push(k);
            sv.push(a_x(a, k));
        }
    }
    let fa = ColorLinesChart {
        x: Axis::new("wheel angle (deg)"),
        y: Axis::new("a_x (g)"),
        curves,
        color_bar: ColorBar::new("slip ratio κ (%)"),
        line_width: 1,
    };
    let fb = ColorScatterChart::new(
        Axis::new("wheel angle (deg)"),
        Axis::new("slip ratio κ (%)"),
        sx,
        sy,
        sv,
        ColorBar::new("a_x (g)"),
    );
    let f7 = Figure::grid(
        "Longitudinal acceleration (Data Set 3, 60 km/h, 2680 N)",
        2,
        vec![Panel::new("(a)", fa), Panel::new("(b)", fb)],
    )
    .with_size(1400, 560);
    figs.push((
        "fig07",
        f7,
        "Colour-mapped lines (a) and colour-mapped scatter (b), side by side.",
    ));

    // Fig. 10: a_z windows at small slip with z_min, z_lp, z_tp marked.
    let small: Vec<f64> = (0..40).map(|i| -3.0 + 6.0 * i as f64 / 39.0).collect();
    let curves: Vec<Curve> = small
        .iter()
        .map(|&k| Curve {
            x: angles.clone(),
            y: angles.iter().map(|&a| a_z(a, k)).collect(),
            value: k,
        })
        .collect();
    let mut f10 = XyChart::new("wheel angle (deg)", "a_z (g)");
    let zc: Vec<f64> = angles.iter().map(|&a| a_z(a, 3.0)).collect();
    f10 = f10.series(Series::line("κ = 3 %", angles.clone(), zc.clone()));
    let imin = zc
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|p| p.0)
        .unwrap_or(0);
    f10 = f10.point(angles[imin], zc[imin], "z_min");
    let ilp = (30..angles.len() / 2)
        .max_by(|&a, &b| zc[a].total_cmp(&zc[b]))
        .unwrap_or(0);
    let itp = (angles.len() / 2..angles.len() - 30)
        .max_by(|&a, &b| zc[a].total_cmp(&zc[b]))
        .unwrap_or(0);
    f10 = f10
        .point(angles[ilp], zc[ilp], "z_lp")
        .point(angles[itp], zc[itp], "z_tp");
    let f10 = Figure::grid(
        "Vertical acceleration (Data Set 1, 60 km/h, 2680 N)",
        2,
        vec![
            Panel::new(
                "(a) windows by slip",
                ColorLinesChart {
                    x: Axis::new("wheel angle (deg)"),
                    y: Axis::new("a_z (g)"),
                    curves,
                    color_bar: ColorBar::new("slip ratio κ (%)"),
                    line_width: 1,
                },
            ),
            Panel::new("(b) features", f10.legend(LegendPosition::LowerLeft)),
        ],
    )
    .with_size(1400, 560);
    figs.push((
        "fig10",
        f10,
        "Labelled points on an XY chart, next to colour-mapped lines.",
    ));

    // Fig. 17: v_z with points B and D and the ±35° window.
    let vz: Vec<f64> = rev
        .iter()
        .map(|&a| {
            0.9 * (-((a + 10.0) / 5.0).powi(2) / 2.0).exp()
                + 0.9 * (-((a - 10.0) / 5.0).powi(2) / 2.0).exp()
                + 0.1 * (a * PI / 180.0).sin()
        })
        .collect();
    let f17 = XyChart::new("wheel angle (deg)", "v_z (m/s)")
        .series(Series::line("v_z", rev.clone(), vz))
        .span(-35.0, 35.0, Some("±35° window"))
        .vline(-35.0, Some("A"), true)
        .vline(35.0, Some("E"), true)
        .point(-10.0, 0.9 - 0.017, "B")
        .point(10.0, 0.9 + 0.017, "D")
        .x_range(-90.0, 90.0);
    figs.push((
        "fig17",
        Figure::single("Determining samples in the contact patch", f17),
        "Vertical marker lines, a shaded span and labelled points.",
    ));

    // Fig. 19: NRMS per data set and regressor, with the paper's values as markers.
    let methods = ["ANN", "GBM", "RF", "SVM"];
    let paper = [
        [2.62, 2.63, 2.22, 2.35],
        [3.05, 5.62, 6.17, 3.71],
        [3.36, 4.19, 4.03, 4.28],
        [3.13, 3.60, 3.50, 3.80],
    ];
    let mut panels = Vec::new();
    for (p, name) in [
        "(a) a_x, a_y, a_z",
        "(b) a_x, a_z",
        "(c) a_y, a_z",
        "(d) a_z",
    ]
    .iter()
    .enumerate()
    {
        let series = methods
            .iter()
            .enumerate()
            .map(|(m, meth)| {
                let theirs: Vec<f64> = (0..4).map(|d| paper[d][m] + 0.1 * p as f64).collect();
                let ours: Vec<f64> = theirs
                    .iter()
                    .map(|v| v * rng.gen_range(0.85..1.15))
                    .collect();
                BarSeries::new(*meth, ours).with_reference(theirs)
            })
            .collect();
        panels.push(Panel::new(
            *name,
            BarChart {
                x_label: "data set".into(),
                y: Axis::new("NRMS (%)"),
                groups: (1..=4).map(|d| format!("DS {d}")).collect(),
                series,
                reference_label: Some("paper (Table II)".into()),
                legend: LegendPosition::Above,
            },
        ));
    }
    figs.push((
        "fig19",
        Figure::grid("NRMS errors per data set", 2, panels),
        "Grouped bars with the paper's values as diamonds, 2x2 grid.",
    ));

    // Figs. 20-23: estimated vs measured slip per regressor.
    let mut panels = Vec::new();
    for (m, meth) in methods.iter().enumerate() {
        let meas: Vec<f64> = (0..300).map(|_| rng.gen_range(-30.0..30.0)).collect();
        let est: Vec<f64> = meas
            .iter()
            .map(|&k| {
                k + rng.gen_range(-1.0..1.0) * (1.0 + 0.5 * m as f64) * (1.0 + k.abs() / 15.0)
            })
            .collect();
        panels.push(Panel::new(
            *meth,
            XyChart::new("measured κ (%)", "estimated κ (%)")
                .series(
                    Series::markers("a_z", meas, est, MarkerShape::Circle)
                        .with_marker(MarkerShape::Circle, 2),
                )
                .identity_line()
                .legend(LegendPosition::UpperLeft),
        ));
    }
    figs.push((
        "fig22",
        Figure::grid("Estimated vs measured slip ratio (Data Set 3)", 2, panels),
        "Markers with the y = x reference line.",
    ));

    // Fig. 24: 10-fold CV box plots.
    let mut panels = Vec::new();
    for name in [
        "(a) a_x, a_y, a_z",
        "(b) a_x, a_z",
        "(c) a_y, a_z",
        "(d) a_z",
    ] {
        let boxes = methods
            .iter()
            .map(|meth| {
                let mut v: Vec<f64> = (0..10).map(|_| rng.gen_range(4.0..6.5)).collect();
                if rng.gen_bool(0.4) {
                    v.push(9.5);
                }
                BoxItem {
                    label: meth.to_string(),
                    values: v,
                    color: None,
                }
            })
            .collect();
        panels.push(Panel::new(
            name,
            BoxChart {
                x_label: "regressor".into(),
                y: Axis::new("NRMS (%)"),
                boxes,
                show_mean: true,
            },
        ));
    }
    figs.push((
        "fig24",
        Figure::grid("10-fold cross-validation", 2, panels),
        "Box plots: R boxplot.stats whiskers, outliers as rings, means as crosses.",
    ));

    // Fig. 25: mean ± sd bars.
    let inputs = ["a_x,a_y,a_z", "a_x,a_z", "a_y,a_z", "a_z"];
    let f25 = BarChart {
        x_label: "input set".into(),
        y: Axis::new("NRMS (%)"),
        groups: inputs.iter().map(|s| s.to_string()).collect(),
        series: methods
            .iter()
            .map(|m| {
                BarSeries::new(*m, (0..4).map(|_| rng.gen_range(4.5..6.0)).collect())
                    .with_errors((0..4).map(|_| rng.gen_range(0.2..0.9)).collect())
            })
            .collect(),
        reference_label: None,
        legend: LegendPosition::UpperRight,
    };
    figs.push((
        "fig25",
        Figure::single("Mean and standard deviation of the CV NRMS", f25),
        "Bars with error bars.",
    ));

    // Degenerate data: empty, NaN-riddled, constant.
    let nan_series: Vec<f64> = (0..50)
        .map(|i| {
            if i % 7 == 3 {
                f64::NAN
            } else {
                (i as f64 / 5.0).sin()
            }
        })
        .collect();
    let f_deg = Figure::grid(
        "Degenerate data",
        3,
        vec![
            Panel::new(
                "empty",
                XyChart::new("x (unit)", "y (unit)").series(Series::line(
                    "nothing",
                    vec![],
                    vec![],
                )),
            ),
            Panel::new(
                "NaN gaps",
                XyChart::new("x (unit)", "y (unit)").series(Series::line(
                    "sin",
                    (0..50).map(f64::from).collect(),
                    nan_series,
                )),
            ),
            Panel::new(
                "constant",
                XyChart::new("x (unit)", "y (unit)").series(
                    Series::line("3", vec![1.0; 5], vec![3.0; 5])
                        .with_marker(MarkerShape::Square, 4),
                ),
            ),
        ],
    )
    .with_size(1500, 480);
    figs.push((
        "degenerate",
        f_deg,
        "Empty, NaN and constant data do not panic.",
    ));

    let mut report = Report::new("slipsense report demo (synthetic data)");
    report.heading(2, "Run").key_values(
        "Run",
        vec![
            ("seed".into(), "7".into()),
            ("plan".into(), "synthetic demo, no simulation".into()),
            ("timings".into(), "render < 1 s".into()),
        ],
    );
    report.paragraph("All numbers below are synthetic; they only exercise the figure kinds. Text <escaping> & \"quotes\" work.");
    let mut t = Table::new(
        "Table II: NRMS (%) — ours (paper)",
        vec![
            "data set".into(),
            "method".into(),
            "a_x, a_y, a_z".into(),
            "a_z".into(),
        ],
    );
    for (d, row) in paper.iter().enumerate() {
        for (m, meth) in methods.iter().enumerate() {
            t = t.row(vec![
                Cell::text(format!("Data Set {}", d + 1)),
                Cell::text(*meth),
                Cell::compare_numbers(row[m] * 1.03, row[m], 2),
                Cell::compare_numbers(row[m] * 0.97, row[m], 2),
            ]);
        }
    }
    report.table(t.with_note("The paper's values in parentheses (synthetic here)."));
    report.heading(2, "Figures");
    for (stem, fig, caption) in &figs {
        write_figure(&out, stem, fig)?;
        report.figure(fig, *caption)?;
    }
    report.heading(2, "PNG embedding");
    report.figure_png(&figs[0].1, "The same Fig. 6 embedded as a PNG data URI.")?;
    report.write(&out.join("index.html"))?;
    Ok(())
}
