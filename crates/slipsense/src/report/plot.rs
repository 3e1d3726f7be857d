//! Declarative, data-only figure descriptions (paper Figs. 6-13, 15, 17 and 19-25), rendered by
//! [`render_svg`], [`render_png`] and [`write_figure`].
//!
//! A [`Figure`] is a grid of [`Panel`]s, `columns` wide, filled row by row; each panel holds one
//! [`Chart`]:
//!
//! | kind | paper figure | what it draws |
//! |------|--------------|---------------|
//! | [`XyChart`] | Figs. 6, 10-13, 15, 17, 20-23 | named series (lines and/or markers), legend, optional `y = x`, vertical lines, shaded spans, labelled points |
//! | [`ColorLinesChart`] | Figs. 7-9 (a), 10 | many curves, each coloured by a scalar, with a colour bar |
//! | [`ColorScatterChart`] | Figs. 7-9 (b) | points coloured by a scalar, with a colour bar |
//! | [`BarChart`] | Figs. 19, 25 | groups x bars, optional error bars and reference markers (the paper's numbers) |
//! | [`BoxChart`] | Fig. 24 | one box per category, R `boxplot.stats` convention |
//!
//! Data rules, the same for every kind: a non-finite coordinate or value is skipped (a line is
//! broken at it), never a panic; an empty chart still draws its axes; an axis range is the
//! finite data's `[min, max]` padded by 5 % on each side ([`auto_range`]), and a degenerate range
//! (all values equal) is widened to `v ± max(0.1·|v|, 1e-9)` or `[-1, 1]` for `v = 0`. A fixed
//! [`Axis::range`] is used as given (after the same widening when `lo >= hi`).
//!
//! Box statistics ([`box_stats`]) follow R's `boxplot.stats(x, coef = 1.5)`: the hinges are
//! Tukey's (`fivenum`), the whiskers reach the most extreme data within `1.5·IQR` of the hinges,
//! and data beyond are outliers.

use std::path::Path;

use super::color::{Colormap, Rgb};
use super::ReportError;

/// Smallest accepted figure width or height, pixels.
pub const MIN_SIZE_PX: u32 = 100;
/// Largest accepted figure width or height, pixels.
pub const MAX_SIZE_PX: u32 = 8000;
/// Default figure width for one panel, pixels.
pub const DEFAULT_WIDTH: u32 = 900;
/// Default figure height for one panel, pixels.
pub const DEFAULT_HEIGHT: u32 = 600;

/// A whole figure: a title and a grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title drawn above all panels; `None` draws none.
    pub title: Option<String>,
    /// Width in pixels; valid range [`MIN_SIZE_PX`]..=[`MAX_SIZE_PX`]. Default 900.
    pub width: u32,
    /// Height in pixels; valid range [`MIN_SIZE_PX`]..=[`MAX_SIZE_PX`]. Default 600.
    pub height: u32,
    /// Panels per row, at least 1. Default 1. Rows are `ceil(panels / columns)`.
    pub columns: usize,
    /// The panels, filled row by row. An empty list draws only the title.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// One chart, 900 x 600 px, no figure title (the panel's title serves).
    pub fn single(title: impl Into<String>, chart: impl Into<Chart>) -> Self {
        Figure {
            title: None,
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            columns: 1,
            panels: vec![Panel::new(title, chart)],
        }
    }

    /// A grid of panels, `columns` wide, sized 640 x 480 px per panel (plus 50 px for a title).
    pub fn grid(title: impl Into<String>, columns: usize, panels: Vec<Panel>) -> Self {
        let columns = columns.max(1);
        let rows = panels.len().div_ceil(columns).max(1);
        let width = (640 * columns as u32).clamp(MIN_SIZE_PX, MAX_SIZE_PX);
        let height = (480 * rows as u32 + 50).clamp(MIN_SIZE_PX, MAX_SIZE_PX);
        Figure {
            title: Some(title.into()),
            width,
            height,
            columns,
            panels,
        }
    }

    /// Set the size in pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Number of grid rows: `ceil(panels / columns)`, at least 1.
    pub fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.columns.max(1)).max(1)
    }

    /// A short name for error messages: the figure title, else the first panel's title.
    pub fn name(&self) -> String {
        self.title
            .clone()
            .or_else(|| self.panels.first().and_then(|p| p.title.clone()))
            .unwrap_or_else(|| "(untitled figure)".to_string())
    }

    /// Check sizes and that every paired vector has matching lengths.
    pub fn validate(&self) -> Result<(), ReportError> {
        let figure = self.name();
        for (what, v) in [("width", self.width), ("height", self.height)] {
            if !(MIN_SIZE_PX..=MAX_SIZE_PX).contains(&v) {
                return Err(ReportError::InvalidFigure {
                    figure,
                    reason: format!("{what} {v} px is outside {MIN_SIZE_PX}..={MAX_SIZE_PX}"),
                });
            }
        }
        if self.columns == 0 {
            return Err(ReportError::InvalidFigure {
                figure,
                reason: "columns is 0".into(),
            });
        }
        for (i, p) in self.panels.iter().enumerate() {
            let panel = p
                .title
                .clone()
                .unwrap_or_else(|| format!("panel {}", i + 1));
            if let Err(reason) = p.chart.check() {
                return Err(ReportError::InvalidFigure {
                    figure,
                    reason: format!("{panel}: {reason}"),
                });
            }
        }
        Ok(())
    }
}

/// One cell of the figure's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the chart, e.g. `"(a) a_x, a_y, a_z"`; `None` draws none.
    pub title: Option<String>,
    /// What the panel draws.
    pub chart: Chart,
}

impl Panel {
    /// A titled panel.
    pub fn new(title: impl Into<String>, chart: impl Into<Chart>) -> Self {
        Panel {
            title: Some(title.into()),
            chart: chart.into(),
        }
    }
}

/// The five chart kinds.
#[derive(Debug, Clone, PartialEq)]
pub enum Chart {
    /// Named series of lines and/or markers.
    Xy(XyChart),
    /// Curves coloured by a scalar.
    ColorLines(ColorLinesChart),
    /// Points coloured by a scalar.
    ColorScatter(ColorScatterChart),
    /// Grouped bars.
    Bars(BarChart),
    /// Box plots.
    Boxes(BoxChart),
}

impl Chart {
    fn check(&self) -> Result<(), String> {
        match self {
            Chart::Xy(c) => {
                for s in &c.series {
                    same_len(&s.name, "x", s.x.len(), "y", s.y.len())?;
                }
                Ok(())
            }
            Chart::ColorLines(c) => {
                for (i, s) in c.curves.iter().enumerate() {
                    same_len(&format!("curve {i}"), "x", s.x.len(), "y", s.y.len())?;
                }
                Ok(())
            }
            Chart::ColorScatter(c) => {
                same_len(
                    "points",
                    "x_values",
                    c.x_values.len(),
                    "y_values",
                    c.y_values.len(),
                )?;
                same_len(
                    "points",
                    "x_values",
                    c.x_values.len(),
                    "values",
                    c.values.len(),
                )
            }
            Chart::Bars(c) => {
                let n = c.groups.len();
                for s in &c.series {
                    same_len(&s.name, "groups", n, "values", s.values.len())?;
                    if let Some(e) = &s.errors {
                        same_len(&s.name, "groups", n, "errors", e.len())?;
                    }
                    if let Some(r) = &s.reference {
                        same_len(&s.name, "groups", n, "reference", r.len())?;
                    }
                }
                Ok(())
            }
            Chart::Boxes(_) => Ok(()),
        }
    }
}

fn same_len(name: &str, a: &str, na: usize, b: &str, nb: usize) -> Result<(), String> {
    if na == nb {
        Ok(())
    } else {
        Err(format!("series '{name}' has {na} {a} but {nb} {b}"))
    }
}

macro_rules! into_chart {
    ($t:ident, $v:ident) => {
        impl From<$t> for Chart {
            fn from(c: $t) -> Self {
                Chart::$v(c)
            }
        }
    };
}
into_chart!(XyChart, Xy);
into_chart!(ColorLinesChart, ColorLines);
into_chart!(ColorScatterChart, ColorScatter);
into_chart!(BarChart, Bars);
into_chart!(BoxChart, Boxes);

/// One axis: its label (with the unit, e.g. `"slip ratio κ (%)"`) and an optional fixed range.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axis {
    /// Label drawn along the axis.
    pub label: String,
    /// Fixed `(lo, hi)`; `None` (default) fits the data ([`auto_range`]).
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// An axis with a label and an automatic range.
    pub fn new(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            range: None,
        }
    }

    /// Fix the range.
    pub fn with_range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// Where the legend box sits inside the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// Top left corner.
    UpperLeft,
    /// Top right corner (default).
    #[default]
    UpperRight,
    /// Bottom left corner.
    LowerLeft,
    /// Bottom right corner.
    LowerRight,
    /// A horizontal strip above the plotting area, wrapping to more rows when needed; never
    /// covers data (default of [`BarChart`]).
    Above,
    /// No legend.
    Hidden,
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerShape {
    /// Filled circle (default).
    #[default]
    Circle,
    /// Diagonal cross.
    Cross,
    /// Filled square.
    Square,
    /// Filled triangle.
    Triangle,
    /// Open circle.
    Ring,
}

/// One named series of an [`XyChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name stays out of the legend.
    pub name: String,
    /// x values; same length as `y`.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Join the points with a line (broken at non-finite points).
    pub line: bool,
    /// Draw a marker at each point.
    pub marker: Option<MarkerShape>,
    /// Marker radius in pixels. Default 3.
    pub marker_size: u32,
    /// Line width in pixels. Default 2.
    pub line_width: u32,
    /// Colour; `None` takes the next palette colour ([`super::color::palette`]).
    pub color: Option<Rgb>,
}

impl Series {
    /// A line without markers.
    pub fn line(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            line: true,
            marker: None,
            marker_size: 3,
            line_width: 2,
            color: None,
        }
    }

    /// Markers without a line.
    pub fn markers(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>, shape: MarkerShape) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            line: false,
            marker: Some(shape),
            marker_size: 3,
            line_width: 2,
            color: None,
        }
    }

    /// Set the colour.
    pub fn with_color(mut self, color: Rgb) -> Self {
        self.color = Some(color);
        self
    }

    /// Add markers to a line (or change their shape).
    pub fn with_marker(mut self, shape: MarkerShape, size: u32) -> Self {
        self.marker = Some(shape);
        self.marker_size = size;
        self
    }

    /// Set the line width in pixels.
    pub fn with_line_width(mut self, width: u32) -> Self {
        self.line_width = width;
        self
    }
}

/// A vertical line across the plotting area at `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct VLine {
    /// Position on the x axis.
    pub x: f64,
    /// Text drawn beside the top of the line.
    pub label: Option<String>,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Colour; `None` is dark grey.
    pub color: Option<Rgb>,
}

/// A shaded vertical band `from..to` (e.g. the ±35° window of Fig. 17).
#[derive(Debug, Clone, PartialEq)]
pub struct VSpan {
    /// Left edge on the x axis.
    pub from: f64,
    /// Right edge on the x axis.
    pub to: f64,
    /// Text drawn at the band's top left.
    pub label: Option<String>,
}

/// A marked and labelled point (e.g. points B and D of Fig. 17, `z_min` of Fig. 10).
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPoint {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Text drawn beside the point.
    pub label: String,
    /// Colour; `None` is black.
    pub color: Option<Rgb>,
}

/// Named series on x/y axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct XyChart {
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Draw the dashed reference line `y = x` (estimated vs measured).
    pub identity_line: bool,
    /// Vertical lines.
    pub vlines: Vec<VLine>,
    /// Shaded vertical bands, drawn under everything else.
    pub spans: Vec<VSpan>,
    /// Labelled points, drawn over everything else.
    pub points: Vec<LabelledPoint>,
    /// Legend position. Default upper right.
    pub legend: LegendPosition,
}

impl XyChart {
    /// Empty chart with axis labels.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        XyChart {
            x: Axis::new(x_label),
            y: Axis::new(y_label),
            ..Default::default()
        }
    }

    /// Add a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Draw `y = x`.
    pub fn identity_line(mut self) -> Self {
        self.identity_line = true;
        self
    }

    /// Add a vertical line.
    pub fn vline(mut self, x: f64, label: Option<&str>, dashed: bool) -> Self {
        self.vlines.push(VLine {
            x,
            label: label.map(str::to_string),
            dashed,
            color: None,
        });
        self
    }

    /// Add a shaded band.
    pub fn span(mut self, from: f64, to: f64, label: Option<&str>) -> Self {
        self.spans.push(VSpan {
            from,
            to,
            label: label.map(str::to_string),
        });
        self
    }

    /// Add a labelled point.
    pub fn point(mut self, x: f64, y: f64, label: impl Into<String>) -> Self {
        self.points.push(LabelledPoint {
            x,
            y,
            label: label.into(),
            color: None,
        });
        self
    }

    /// Set the legend position.
    pub fn legend(mut self, pos: LegendPosition) -> Self {
        self.legend = pos;
        self
    }

    /// Fix the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x.range = Some((lo, hi));
        self
    }

    /// Fix the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y.range = Some((lo, hi));
        self
    }
}

/// The colour bar of a colour-mapped chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ColorBar {
    /// Label with unit, e.g. `"slip ratio κ (%)"`.
    pub label: String,
    /// Fixed value range; `None` (default) spans the finite values exactly (no padding).
    pub range: Option<(f64, f64)>,
    /// The colour map. Default viridis.
    pub colormap: Colormap,
}

impl ColorBar {
    /// A viridis colour bar with an automatic range.
    pub fn new(label: impl Into<String>) -> Self {
        ColorBar {
            label: label.into(),
            range: None,
            colormap: Colormap::Viridis,
        }
    }
}

/// One curve of a [`ColorLinesChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// x values; same length as `y`.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// The scalar that picks the curve's colour; a non-finite value skips the curve.
    pub value: f64,
}

/// Many curves coloured by a scalar (e.g. one revolution's acceleration window per curve,
/// coloured by its slip ratio), with a colour bar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ColorLinesChart {
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// The curves, drawn in order (later ones on top).
    pub curves: Vec<Curve>,
    /// The colour bar.
    pub color_bar: ColorBar,
    /// Line width in pixels. Default (0) means 1.
    pub line_width: u32,
}

/// Points coloured by a scalar, with a colour bar.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ColorScatterChart {
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// x coordinates.
    pub x_values: Vec<f64>,
    /// y coordinates; same length as `x_values`.
    pub y_values: Vec<f64>,
    /// The colouring scalar per point; same length. Points with any non-finite part are skipped.
    pub values: Vec<f64>,
    /// The colour bar.
    pub color_bar: ColorBar,
    /// Marker radius in pixels. Default (0) means 2.
    pub marker_size: u32,
}

// Field names `x`/`y` are the axes; keep the coordinate vectors visibly distinct.
impl ColorScatterChart {
    /// A chart of `(x, y)` points coloured by `values`.
    pub fn new(
        x: Axis,
        y: Axis,
        x_values: Vec<f64>,
        y_values: Vec<f64>,
        values: Vec<f64>,
        color_bar: ColorBar,
    ) -> Self {
        ColorScatterChart {
            x,
            y,
            x_values,
            y_values,
            values,
            color_bar,
            marker_size: 2,
        }
    }
}

/// One bar series of a [`BarChart`]: one bar in each group.
#[derive(Debug, Clone, PartialEq)]
pub struct BarSeries {
    /// Legend entry (e.g. the regressor).
    pub name: String,
    /// Bar heights, one per group; a non-finite value draws no bar.
    pub values: Vec<f64>,
    /// Symmetric error bars (e.g. one standard deviation), one per group.
    pub errors: Option<Vec<f64>>,
    /// Reference values drawn as markers on the bar (e.g. the paper's published numbers).
    pub reference: Option<Vec<f64>>,
    /// Colour; `None` takes the next palette colour.
    pub color: Option<Rgb>,
}

impl BarSeries {
    /// A bar series without errors or reference.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        BarSeries {
            name: name.into(),
            values,
            errors: None,
            reference: None,
            color: None,
        }
    }

    /// Add reference values.
    pub fn with_reference(mut self, reference: Vec<f64>) -> Self {
        self.reference = Some(reference);
        self
    }

    /// Add error bars.
    pub fn with_errors(mut self, errors: Vec<f64>) -> Self {
        self.errors = Some(errors);
        self
    }
}

/// Grouped bars: `groups` along x, one bar per series in each group.
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Label under the groups (e.g. "data set").
    pub x_label: String,
    /// The value axis; its automatic range always includes 0.
    pub y: Axis,
    /// Group names (e.g. "Data Set 1".."Data Set 4").
    pub groups: Vec<String>,
    /// The bar series (e.g. the regressors).
    pub series: Vec<BarSeries>,
    /// Legend entry of the reference markers, e.g. `"paper (Table II)"`. Default `"reference"`.
    pub reference_label: Option<String>,
    /// Legend position. Default [`LegendPosition::Above`].
    pub legend: LegendPosition,
}

impl Default for BarChart {
    fn default() -> Self {
        BarChart {
            x_label: String::new(),
            y: Axis::default(),
            groups: Vec::new(),
            series: Vec::new(),
            reference_label: None,
            legend: LegendPosition::Above,
        }
    }
}

/// One box of a [`BoxChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoxItem {
    /// Category name under the box.
    pub label: String,
    /// The observations; non-finite ones are ignored.
    pub values: Vec<f64>,
    /// Colour; `None` takes the next palette colour.
    pub color: Option<Rgb>,
}

/// Box plots, one box per category.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxChart {
    /// Label under the categories.
    pub x_label: String,
    /// The value axis.
    pub y: Axis,
    /// The boxes, left to right.
    pub boxes: Vec<BoxItem>,
    /// Also mark each box's mean with a cross.
    pub show_mean: bool,
}

/// R `boxplot.stats(x, coef = 1.5)` of the finite values.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    /// Lower whisker end: the smallest datum within `1.5·IQR` below the lower hinge.
    pub whisker_lo: f64,
    /// Lower hinge (Tukey, `fivenum[2]`).
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Upper hinge (`fivenum[4]`).
    pub q3: f64,
    /// Upper whisker end.
    pub whisker_hi: f64,
    /// Data beyond the whiskers.
    pub outliers: Vec<f64>,
    /// Mean of all finite values.
    pub mean: f64,
    /// Number of finite values.
    pub n: usize,
}

/// Tukey's five numbers (R `fivenum`) of sorted finite data: with `n4 = floor((n + 3) / 2) / 2`
/// and the 1-based depths `d = (1, n4, (n + 1) / 2, n + 1 - n4, n)`,
/// `fivenum_i = (x[floor(d_i)] + x[ceil(d_i)]) / 2`. `None` for no data.
pub fn fivenum(sorted: &[f64]) -> Option<[f64; 5]> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let nf = n as f64;
    let n4 = ((nf + 3.0) / 2.0).floor() / 2.0;
    let depths = [1.0, n4, (nf + 1.0) / 2.0, nf + 1.0 - n4, nf];
    let at = |d: f64| -> Option<f64> {
        let lo = sorted.get((d.floor() as usize).checked_sub(1)?)?;
        let hi = sorted.get((d.ceil() as usize).checked_sub(1)?)?;
        Some(0.5 * (lo + hi))
    };
    Some([
        at(depths[0])?,
        at(depths[1])?,
        at(depths[2])?,
        at(depths[3])?,
        at(depths[4])?,
    ])
}

/// R `boxplot.stats(x, coef = 1.5)` of the finite values of `values`; `None` when none are
/// finite. An observation is an outlier when it lies below `q1 - 1.5·(q3 - q1)` or above
/// `q3 + 1.5·(q3 - q1)`; the whiskers are the range of the others.
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let [_, q1, median, q3, _] = fivenum(&v)?;
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside = v
        .iter()
        .copied()
        .filter(|&x| x >= lo_fence && x <= hi_fence);
    let whisker_lo = inside.clone().fold(f64::INFINITY, f64::min);
    let whisker_hi = inside.fold(f64::NEG_INFINITY, f64::max);
    let outliers = v
        .iter()
        .copied()
        .filter(|&x| x < lo_fence || x > hi_fence)
        .collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    Some(BoxStats {
        whisker_lo,
        q1,
        median,
        q3,
        whisker_hi,
        outliers,
        mean,
        n: v.len(),
    })
}

/// Widen a degenerate range: `lo >= hi` (or non-finite) becomes `v ± max(0.1·|v|, 1e-9)`, with
/// `v` the midpoint, or `[-1, 1]` when `v = 0` or nothing is finite.
pub fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if lo.is_finite() && hi.is_finite() && hi > lo {
        return (lo, hi);
    }
    let v = if lo.is_finite() && hi.is_finite() {
        0.5 * (lo + hi)
    } else if lo.is_finite() {
        lo
    } else if hi.is_finite() {
        hi
    } else {
        0.0
    };
    if v == 0.0 {
        (-1.0, 1.0)
    } else {
        let h = (0.1 * v.abs()).max(1e-9);
        (v - h, v + h)
    }
}

/// The automatic axis range of `values`: the finite values' `[min, max]` padded by 5 % of the
/// span on each side, widened by [`widen`] when degenerate; `(0, 1)` when nothing is finite.
pub fn auto_range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    match finite_min_max(values) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi > lo => {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        }
        Some((lo, hi)) => widen(lo, hi),
    }
}

/// The finite values' `(min, max)`; `None` when none is finite.
pub fn finite_min_max(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A tick label for `v` on an axis spanning `span`: `3 - floor(log10(span))` decimals (0 to 12),
/// trailing zeros and a trailing point removed, `-0` written `0`. E.g. span 60: `20`, `2.5`;
/// span 0.06: `0.02`.
pub fn tick_label(v: f64, span: f64) -> String {
    let d = if span.is_finite() && span > 0.0 {
        (3.0 - span.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        3
    };
    let s = format!("{v:.d$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

/// Render a figure to an SVG document (standalone: it carries the SVG namespace).
pub fn render_svg(fig: &Figure) -> Result<String, ReportError> {
    super::draw::svg(fig)
}

/// Render a figure to a PNG image, encoded in memory (8-bit RGB).
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, ReportError> {
    super::draw::png(fig)
}

/// Write `dir/stem.svg` and `dir/stem.png`, each atomically ([`crate::util::write_atomic`]).
/// Both images are rendered before either file is written.
pub fn write_figure(dir: &Path, stem: &str, fig: &Figure) -> Result<(), ReportError> {
    let svg = render_svg(fig)?;
    let png = render_png(fig)?;
    for (ext, bytes) in [("svg", svg.as_bytes()), ("png", png.as_slice())] {
        let path = dir.join(format!("{stem}.{ext}"));
        crate::util::write_bytes_atomic(&path, bytes)
            .map_err(|source| ReportError::Io { path, source })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fivenum_matches_r() {
        // R 4.x: fivenum(1:10) = 1.0 3.0 5.5 8.0 10.0; fivenum(c(1:10, 30)) = 1.0 3.5 6.0 8.5 30.0
        let a: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(fivenum(&a), Some([1.0, 3.0, 5.5, 8.0, 10.0]));
        let mut b = a.clone();
        b.push(30.0);
        assert_eq!(fivenum(&b), Some([1.0, 3.5, 6.0, 8.5, 30.0]));
        assert_eq!(fivenum(&[2.0]), Some([2.0; 5]));
        assert_eq!(fivenum(&[]), None);
    }

    #[test]
    fn box_stats_match_r_boxplot_stats() {
        // R: boxplot.stats(c(1:10, 30)) -> $stats 1.0 3.5 6.0 8.5 10.0, $out 30
        let mut v: Vec<f64> = (1..=10).map(f64::from).collect();
        v.push(30.0);
        v.push(f64::NAN);
        let s = box_stats(&v).unwrap();
        assert_eq!(
            (s.whisker_lo, s.q1, s.median, s.q3, s.whisker_hi),
            (1.0, 3.5, 6.0, 8.5, 10.0)
        );
        assert_eq!(s.outliers, vec![30.0]);
        assert_eq!(s.n, 11);
        assert!((s.mean - 85.0 / 11.0).abs() < 1e-12);
        // A datum exactly on the fence is not an outlier (R uses strict `<` / `>`):
        // c(0, 2, 4, 6, 8, 20): hinges 2 and 8, IQR 6, upper fence 17 -> 20 is out;
        // c(0, 2, 4, 6, 8, 17): 17 is exactly on the fence -> kept, whisker 17.
        let s = box_stats(&[0.0, 2.0, 4.0, 6.0, 8.0, 20.0]).unwrap();
        assert_eq!(s.outliers, vec![20.0]);
        let s = box_stats(&[0.0, 2.0, 4.0, 6.0, 8.0, 17.0]).unwrap();
        assert!(s.outliers.is_empty());
        assert_eq!(s.whisker_hi, 17.0);
        assert!(box_stats(&[f64::NAN]).is_none());
    }

    #[test]
    fn ranges_pad_and_widen() {
        assert_eq!(auto_range([0.0, 10.0]), (-0.5, 10.5));
        let (lo, hi) = auto_range([f64::NAN, 2.0, f64::INFINITY]);
        assert!(
            (lo - 1.8).abs() < 1e-15 && (hi - 2.2).abs() < 1e-15,
            "{lo} {hi}"
        );
        assert_eq!(auto_range([0.0, 0.0]), (-1.0, 1.0));
        assert_eq!(auto_range(std::iter::empty()), (0.0, 1.0));
        let (lo, hi) = widen(3.0, 1.0);
        assert!(
            (lo - 1.8).abs() < 1e-15 && (hi - 2.2).abs() < 1e-15,
            "{lo} {hi}"
        );
        assert_eq!(widen(1.0, 3.0), (1.0, 3.0));
        assert_eq!(widen(f64::NAN, f64::NAN), (-1.0, 1.0));
    }

    #[test]
    fn tick_labels_drop_needless_decimals() {
        assert_eq!(tick_label(20.0, 60.0), "20");
        assert_eq!(tick_label(2.5, 60.0), "2.5");
        assert_eq!(tick_label(0.30000000000000004, 1.0), "0.3");
        assert_eq!(tick_label(0.02, 0.06), "0.02");
        assert_eq!(tick_label(-0.0000001, 10.0), "0");
        assert_eq!(tick_label(4020.0, 2000.0), "4020");
        assert_eq!(tick_label(1.5, f64::NAN), "1.5");
    }

    #[test]
    fn size_range_is_checked_at_both_ends() {
        let chart = XyChart::new("x", "y");
        let ok = |w, h| {
            Figure::single("t", chart.clone())
                .with_size(w, h)
                .validate()
                .is_ok()
        };
        assert!(ok(MIN_SIZE_PX, MAX_SIZE_PX));
        assert!(!ok(MIN_SIZE_PX - 1, 600));
        assert!(!ok(900, MAX_SIZE_PX + 1));
    }

    #[test]
    fn mismatched_lengths_are_an_error_naming_the_series() {
        let chart = XyChart::new("x", "y").series(Series::line("ANN", vec![1.0, 2.0], vec![1.0]));
        let err = Figure::single("Fig. 20", chart)
            .validate()
            .unwrap_err()
            .to_string();
        assert!(err.contains("ANN") && err.contains("Fig. 20"), "{err}");
    }
}
