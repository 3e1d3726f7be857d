//! Figures: every chart kind renders to SVG and to a PNG that decodes and is not blank, and
//! degenerate data (empty, NaN, constant) never panics.

use slipsense::report::color::{palette, Colormap, Rgb};
use slipsense::report::plot::{
    render_png, render_svg, write_figure, Axis, BarChart, BarSeries, BoxChart, BoxItem, ColorBar,
    ColorLinesChart, ColorScatterChart, Curve, Figure, LegendPosition, MarkerShape, Panel, Series,
    XyChart,
};
use slipsense::report::ReportError;

/// Decoded 8-bit RGB pixels, via the `png` crate's decoder (independent of the encoder path).
struct Image {
    w: u32,
    h: u32,
    rgb: Vec<u8>,
}

fn decode(bytes: &[u8]) -> Image {
    let dec = png::Decoder::new(bytes);
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    Image {
        w: info.width,
        h: info.height,
        rgb: buf,
    }
}

impl Image {
    fn pixels(&self) -> impl Iterator<Item = Rgb> + '_ {
        self.rgb.chunks_exact(3).map(|p| Rgb(p[0], p[1], p[2]))
    }
    fn non_white(&self) -> usize {
        self.pixels().filter(|&p| p != Rgb(255, 255, 255)).count()
    }
    /// Pixels within `tol` (per channel) of `c`.
    fn count_near(&self, c: Rgb, tol: u8) -> usize {
        self.pixels()
            .filter(|p| {
                p.0.abs_diff(c.0) <= tol && p.1.abs_diff(c.1) <= tol && p.2.abs_diff(c.2) <= tol
            })
            .count()
    }
}

/// Render both ways; check the SVG's frame and the PNG's size and ink. Returns both.
fn render(fig: &Figure) -> (String, Image) {
    let svg = render_svg(fig).unwrap();
    assert!(
        svg.starts_with(&format!(
            "<svg width=\"{}\" height=\"{}\"",
            fig.width, fig.height
        )),
        "{}",
        &svg[..80]
    );
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("font-family=\"DejaVu Sans, sans-serif\""));
    let img = decode(&render_png(fig).unwrap());
    assert_eq!((img.w, img.h), (fig.width, fig.height));
    // Axes, tick labels and titles alone ink well over 1 % of a 900 x 600 canvas.
    let n = (img.w * img.h) as usize;
    assert!(
        img.non_white() > n / 100,
        "only {} of {n} pixels inked",
        img.non_white()
    );
    (svg, img)
}

fn xy() -> XyChart {
    let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.1).collect();
    let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    XyChart::new("wheel angle (deg)", "a_z (g)")
        .series(Series::line("sin", x.clone(), y.clone()))
        .series(Series::markers(
            "pts",
            x.clone(),
            y.iter().map(|v| v * 0.5).collect(),
            MarkerShape::Square,
        ))
}

#[test]
fn xy_chart_draws_series_in_palette_colours_with_legend() {
    let (svg, img) = render(&Figure::single("Fig. 6", xy()));
    // The first series takes tab10 blue, the second orange; both appear in both renderings.
    assert!(svg.contains("stroke=\"#1F77B4\""), "line colour missing");
    assert!(svg.contains("fill=\"#FF7F0E\""), "marker colour missing");
    assert!(
        img.count_near(palette(0), 8) > 500,
        "blue line: {}",
        img.count_near(palette(0), 8)
    );
    assert!(
        img.count_near(palette(1), 8) > 500,
        "orange markers: {}",
        img.count_near(palette(1), 8)
    );
    for text in ["wheel angle (deg)", "a_z (g)", "sin", "pts", "Fig. 6"] {
        assert!(svg.contains(&format!("\n{text}\n")), "missing text {text}");
    }
}

#[test]
fn identity_line_vertical_lines_spans_and_labelled_points() {
    let c = XyChart::new("measured κ (%)", "estimated κ (%)")
        .series(Series::markers(
            "ANN",
            vec![-10.0, 0.0, 10.0],
            vec![-9.0, 0.5, 11.0],
            MarkerShape::Circle,
        ))
        .identity_line()
        .vline(-5.0, Some("B"), false)
        .vline(5.0, Some("D"), true)
        .span(-3.5, 3.5, Some("±35° window"))
        .point(0.0, 0.5, "z_min")
        .legend(LegendPosition::LowerRight);
    let (svg, _) = render(&Figure::single("Fig. 17", c));
    for text in ["y = x", "B", "D", "±35° window", "z_min", "ANN"] {
        assert!(svg.contains(&format!("\n{text}\n")), "missing text {text}");
    }
    // The dashed identity line is drawn as several short segments in its grey.
    assert!(svg.matches("stroke=\"#5A5A5A\"").count() >= 5);
}

#[test]
fn colour_mapped_lines_use_viridis_and_draw_a_colour_bar() {
    let angles: Vec<f64> = (0..=70).map(|i| -35.0 + i as f64).collect();
    let curves = (0..30)
        .map(|k| Curve {
            x: angles.clone(),
            y: angles.iter().map(|a| (a / 10.0).cos() * k as f64).collect(),
            value: k as f64,
        })
        .collect();
    let c = ColorLinesChart {
        x: Axis::new("wheel angle (deg)"),
        y: Axis::new("a_x (g)"),
        curves,
        color_bar: ColorBar::new("slip ratio κ (%)"),
        line_width: 2,
    };
    let (svg, img) = render(&Figure::single("Fig. 7 (a)", c));
    // The lowest and highest curves take viridis' ends; the bar shows them too.
    let (lo, hi) = (Colormap::Viridis.at(0.0), Colormap::Viridis.at(1.0));
    assert!(svg.contains(&format!("stroke=\"{}\"", lo.hex().to_uppercase())));
    assert!(svg.contains(&format!("stroke=\"{}\"", hi.hex().to_uppercase())));
    assert!(img.count_near(hi, 6) > 300 && img.count_near(lo, 6) > 300);
    assert!(svg.contains("\nslip ratio κ (%)\n"));
    // The colour bar label is rotated to read bottom to top.
    assert!(svg.contains("transform=\"rotate(270"));
}

#[test]
fn colour_mapped_scatter_draws_points_and_bar() {
    let n = 400;
    let x: Vec<f64> = (0..n).map(|i| (i % 20) as f64).collect();
    let y: Vec<f64> = (0..n).map(|i| (i / 20) as f64).collect();
    let v: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a + b).collect();
    let c = ColorScatterChart::new(
        Axis::new("wheel angle (deg)"),
        Axis::new("κ (%)"),
        x,
        y,
        v,
        ColorBar::new("a_x (g)"),
    );
    let (svg, img) = render(&Figure::single("Fig. 7 (b)", c));
    assert!(svg.matches("<circle").count() >= n);
    // The colour bar's top band and the top-right point are viridis' yellow, its bottom purple.
    assert!(
        img.count_near(Colormap::Viridis.at(1.0), 6) > 100,
        "{}",
        img.count_near(Colormap::Viridis.at(1.0), 6)
    );
    assert!(img.count_near(Colormap::Viridis.at(0.0), 6) > 100);
}

fn bars() -> BarChart {
    BarChart {
        x_label: "data set".into(),
        y: Axis::new("NRMS (%)"),
        groups: (1..=4).map(|d| format!("Data Set {d}")).collect(),
        series: vec![
            BarSeries::new("ANN", vec![2.6, 3.0, 3.4, 3.1])
                .with_reference(vec![2.62, 3.05, 3.36, 3.13]),
            BarSeries::new("GBM", vec![2.6, 5.6, 4.2, 3.6]).with_errors(vec![0.2, 0.5, 0.3, 0.1]),
        ],
        reference_label: Some("paper (Table II)".into()),
        ..Default::default()
    }
}

#[test]
fn grouped_bars_with_reference_markers_and_error_bars() {
    let (svg, img) = render(&Figure::single("Fig. 19", bars()));
    for text in [
        "Data Set 1",
        "Data Set 4",
        "ANN",
        "GBM",
        "paper (Table II)",
        "NRMS (%)",
    ] {
        assert!(svg.contains(&format!("\n{text}\n")), "missing text {text}");
    }
    // 4 bars per series (one legend block each as well), reference diamonds as polygons.
    assert!(svg.matches("fill=\"#1F77B4\"").count() >= 4);
    assert!(svg.matches("<polygon").count() > 4);
    assert!(img.count_near(palette(1), 4) > 2000, "orange bars");
    // With the legend inside, the same chart still renders.
    let inside = BarChart {
        legend: LegendPosition::UpperLeft,
        ..bars()
    };
    render(&Figure::single("Fig. 19 inside", inside));
}

#[test]
fn box_plots_draw_boxes_whiskers_and_outliers() {
    let mut v: Vec<f64> = (1..=10).map(f64::from).collect();
    v.push(30.0); // an outlier by R's rule (upper fence 16)
    let c = BoxChart {
        x_label: "regressor".into(),
        y: Axis::new("NRMS (%)"),
        boxes: vec![
            BoxItem {
                label: "ANN".into(),
                values: v,
                color: None,
            },
            BoxItem {
                label: "GBM".into(),
                values: vec![4.0, 4.5, 5.0, 5.5],
                color: None,
            },
            BoxItem {
                label: "empty".into(),
                values: vec![],
                color: None,
            },
        ],
        show_mean: true,
    };
    let (svg, _) = render(&Figure::single("Fig. 24", c));
    for text in ["ANN", "GBM", "empty", "regressor"] {
        assert!(svg.contains(&format!("\n{text}\n")), "missing text {text}");
    }
    // One outlier ring for the first box.
    assert_eq!(svg.matches("<circle").count(), 1);
}

#[test]
fn grid_of_panels_draws_every_panel_title() {
    let panels = [
        "(a) a_x, a_y, a_z",
        "(b) a_x, a_z",
        "(c) a_y, a_z",
        "(d) a_z",
    ]
    .iter()
    .map(|t| Panel::new(*t, bars()))
    .collect();
    let fig = Figure::grid("Fig. 19", 2, panels);
    assert_eq!((fig.width, fig.height, fig.rows()), (1280, 1010, 2));
    let (svg, _) = render(&fig);
    for t in ["(a) a_x, a_y, a_z", "(d) a_z", "Fig. 19"] {
        assert!(svg.contains(&format!("\n{t}\n")), "missing {t}");
    }
    // A mixed grid: colour lines next to an XY chart, with fewer panels than cells.
    let fig = Figure::grid(
        "mixed",
        3,
        vec![
            Panel::new("xy", xy()),
            Panel::new("box", BoxChart::default()),
        ],
    );
    render(&fig);
}

#[test]
fn degenerate_data_renders_without_panicking() {
    let nan = f64::NAN;
    let charts: Vec<(&str, slipsense::report::plot::Chart)> = vec![
        ("empty xy", XyChart::new("x (s)", "y (m)").into()),
        (
            "empty series",
            XyChart::new("x", "y")
                .series(Series::line("none", vec![], vec![]))
                .into(),
        ),
        (
            "all NaN",
            XyChart::new("x", "y")
                .series(Series::line("nan", vec![nan; 5], vec![nan; 5]))
                .into(),
        ),
        (
            "inf",
            XyChart::new("x", "y")
                .series(Series::line(
                    "inf",
                    vec![f64::INFINITY, 1.0],
                    vec![1.0, f64::NEG_INFINITY],
                ))
                .into(),
        ),
        (
            "constant",
            XyChart::new("x", "y")
                .series(Series::line("c", vec![2.0; 4], vec![0.0; 4]))
                .into(),
        ),
        (
            "zero range",
            XyChart::new("x", "y")
                .x_range(1.0, 1.0)
                .y_range(5.0, -5.0)
                .series(Series::line("c", vec![1.0], vec![1.0]))
                .into(),
        ),
        (
            "point labels NaN",
            XyChart::new("x", "y")
                .point(nan, 1.0, "p")
                .vline(nan, Some("v"), true)
                .span(nan, 1.0, None)
                .into(),
        ),
        ("empty curves", ColorLinesChart::default().into()),
        (
            "NaN curve values",
            ColorLinesChart {
                curves: vec![Curve {
                    x: vec![1.0, 2.0],
                    y: vec![1.0, 2.0],
                    value: nan,
                }],
                ..Default::default()
            }
            .into(),
        ),
        (
            "constant curve values",
            ColorLinesChart {
                curves: vec![
                    Curve {
                        x: vec![1.0, 2.0],
                        y: vec![1.0, 2.0],
                        value: 3.0
                    };
                    3
                ],
                ..Default::default()
            }
            .into(),
        ),
        ("empty scatter", ColorScatterChart::default().into()),
        (
            "NaN scatter",
            ColorScatterChart::new(
                Axis::new("x"),
                Axis::new("y"),
                vec![nan, 1.0],
                vec![1.0, nan],
                vec![1.0, 2.0],
                ColorBar::new("v"),
            )
            .into(),
        ),
        ("empty bars", BarChart::default().into()),
        (
            "NaN bars",
            BarChart {
                groups: vec!["g".into()],
                series: vec![BarSeries::new("s", vec![nan])
                    .with_errors(vec![nan])
                    .with_reference(vec![nan])],
                ..Default::default()
            }
            .into(),
        ),
        (
            "negative bars",
            BarChart {
                groups: vec!["g".into(), "h".into()],
                series: vec![BarSeries::new("s", vec![-2.0, 1.0])],
                ..Default::default()
            }
            .into(),
        ),
        ("empty boxes", BoxChart::default().into()),
        (
            "NaN box",
            BoxChart {
                boxes: vec![BoxItem {
                    label: "n".into(),
                    values: vec![nan, nan],
                    color: None,
                }],
                ..Default::default()
            }
            .into(),
        ),
        (
            "constant box",
            BoxChart {
                boxes: vec![BoxItem {
                    label: "c".into(),
                    values: vec![4.0; 10],
                    color: None,
                }],
                ..Default::default()
            }
            .into(),
        ),
    ];
    for (name, chart) in charts {
        let fig = Figure {
            title: Some(name.to_string()),
            ..Figure::single(name, chart)
        };
        let svg = render_svg(&fig).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Axes are still drawn: at least one tick label besides the titles.
        assert!(svg.matches("<text").count() >= 4, "{name}: {svg}");
        let img = decode(&render_png(&fig).unwrap_or_else(|e| panic!("{name}: {e}")));
        assert!(img.non_white() > 1000, "{name}: blank PNG");
    }
    // No panels at all: only the title.
    let fig = Figure {
        panels: vec![],
        ..Figure::single("x", XyChart::default())
    };
    render_svg(&fig).unwrap();
    render_png(&fig).unwrap();
}

#[test]
fn invalid_figures_are_errors_not_panics() {
    let bad = XyChart::new("x", "y").series(Series::line("ANN", vec![1.0, 2.0, 3.0], vec![1.0]));
    let err = render_svg(&Figure::single("Fig. 20", bad)).unwrap_err();
    assert!(matches!(err, ReportError::InvalidFigure { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains("Fig. 20")
            && msg.contains("ANN")
            && msg.contains("3 x")
            && msg.contains("1 y"),
        "{msg}"
    );
    let bars = BarChart {
        groups: vec!["a".into(), "b".into()],
        series: vec![BarSeries::new("RF", vec![1.0])],
        ..Default::default()
    };
    assert!(render_png(&Figure::single("bars", bars))
        .unwrap_err()
        .to_string()
        .contains("RF"));
    let tiny = Figure::single("t", XyChart::default()).with_size(99, 600);
    assert!(render_png(&tiny)
        .unwrap_err()
        .to_string()
        .contains("width 99"));
    let ok = Figure::single("t", XyChart::default()).with_size(100, 100);
    render_png(&ok).unwrap();
    let zero_cols = Figure {
        columns: 0,
        ..Figure::single("t", XyChart::default())
    };
    assert!(render_svg(&zero_cols).is_err());
}

#[test]
fn write_figure_writes_svg_and_png_atomically() {
    let dir = tempfile::tempdir().unwrap();
    write_figure(dir.path(), "fig06", &Figure::single("Fig. 6", xy())).unwrap();
    let svg = std::fs::read_to_string(dir.path().join("fig06.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    let img = decode(&std::fs::read(dir.path().join("fig06.png")).unwrap());
    assert_eq!((img.w, img.h), (900, 600));
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    // A figure that fails validation writes nothing.
    let bad = Figure::single(
        "bad",
        XyChart::new("x", "y").series(Series::line("s", vec![1.0], vec![])),
    );
    assert!(write_figure(dir.path(), "bad", &bad).is_err());
    assert!(!dir.path().join("bad.svg").exists() && !dir.path().join("bad.png").exists());
    // An unwritable directory is an IO error naming the path.
    let missing = dir.path().join("no/such/dir");
    let err = write_figure(&missing, "x", &Figure::single("x", xy())).unwrap_err();
    assert!(
        matches!(err, ReportError::Io { .. }) && err.to_string().contains("no/such/dir"),
        "{err}"
    );
}

#[test]
fn svg_text_is_escaped() {
    let c = XyChart::new("a < b & c", "\"q\" 'p'").series(Series::line(
        "<script>",
        vec![0.0, 1.0],
        vec![0.0, 1.0],
    ));
    let svg = render_svg(&Figure::single("T&C", c)).unwrap();
    assert!(
        svg.contains("a &lt; b &amp; c")
            && svg.contains("&lt;script&gt;")
            && svg.contains("T&amp;C")
    );
    assert!(!svg.contains("<script>"));
}

#[test]
fn fixed_ranges_clip_lines_to_the_frame() {
    // A line far outside the fixed y range leaves no ink in the plotting area's interior.
    let c = XyChart::new("x", "y")
        .x_range(0.0, 10.0)
        .y_range(0.0, 1.0)
        .series(Series::line("far", vec![0.0, 10.0], vec![5.0, 5.0]).with_color(Rgb(255, 0, 0)))
        .legend(LegendPosition::Hidden);
    let (_, img) = render(&Figure::single("clip", c));
    assert_eq!(img.count_near(Rgb(255, 0, 0), 40), 0);
}
