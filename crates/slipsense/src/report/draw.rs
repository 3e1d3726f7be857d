//! Drawing a [`Figure`] (the paper's Figs. 6-25, see [`super::plot`]) with `plotters` onto its
//! SVG and bitmap backends.
//!
//! Every chart kind is drawn by one generic function over the backend, so the SVG and the PNG of
//! a figure come from the same code. Text uses the embedded DejaVu Sans, registered with
//! `plotters::style::register_font` under the family name [`FONT_FAMILY`]; in the SVG that name
//! becomes the `font-family` attribute, a CSS list whose first entry the HTML report defines with
//! an embedded `@font-face`, so the browser lays out text with the very font that measured it.

use std::sync::OnceLock;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, FontTransform};

use super::color::{palette, Colormap, Rgb};
use super::plot::{
    auto_range, box_stats, finite_min_max, tick_label, widen, Axis, BarChart, BoxChart, Chart, ColorBar,
    ColorLinesChart, ColorScatterChart, Figure, LegendPosition, MarkerShape, Series, XyChart,
};
use super::ReportError;

/// The embedded font: DejaVu Sans 2.37 (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name the embedded font is registered under; also the SVG `font-family` value.
pub const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";

/// Figure title size (plotters font size; the SVG `font-size` is this / 1.24).
const TITLE_SIZE: f64 = 30.0;
/// Panel title size.
const PANEL_TITLE_SIZE: f64 = 25.0;
/// Axis description size.
const DESC_SIZE: f64 = 22.0;
/// Tick label size.
const TICK_SIZE: f64 = 19.0;
/// Legend and annotation size.
const LEGEND_SIZE: f64 = 19.0;
/// Height of the x label area (tick labels + axis description), px.
const X_AREA: u32 = 62;
/// Width of the y label area, px.
const Y_AREA: u32 = 88;
/// Width of a colour bar strip including its labels, px.
const BAR_STRIP: u32 = 150;
/// Outer margin of every chart, px (the right one is wider so the last tick label fits).
const MARGIN: u32 = 12;
/// Right margin, px.
const MARGIN_RIGHT: u32 = 34;

type Res = Result<(), String>;

fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn ensure_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(ReportError::Font)
    }
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font())
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Render to an SVG document.
pub(crate) fn svg(fig: &Figure) -> Result<String, ReportError> {
    fig.validate()?;
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (fig.width, fig.height)).into_drawing_area();
        draw_figure(&root, fig).and_then(|()| root.present().map_err(de)).map_err(|message| ReportError::Draw {
            figure: fig.name(),
            backend: "svg",
            message,
        })?;
    }
    Ok(out)
}

/// Render to RGB pixels, then encode as PNG in memory.
pub(crate) fn png(fig: &Figure) -> Result<Vec<u8>, ReportError> {
    fig.validate()?;
    ensure_font()?;
    let (w, h) = (fig.width, fig.height);
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw_figure(&root, fig).and_then(|()| root.present().map_err(de)).map_err(|message| ReportError::Draw {
            figure: fig.name(),
            backend: "bitmap",
            message,
        })?;
    }
    encode_png(&pixels, w, h).map_err(|source| ReportError::PngEncode { figure: fig.name(), source })
}

/// Encode 8-bit RGB rows as a PNG.
pub(crate) fn encode_png(rgb_pixels: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb_pixels)?;
        writer.finish()?;
    }
    Ok(out)
}

fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Res {
    root.fill(&WHITE).map_err(de)?;
    let body = match &fig.title {
        Some(t) if !t.is_empty() => root.titled(t, font(TITLE_SIZE)).map_err(de)?,
        _ => root.clone(),
    };
    let cols = fig.columns.max(1);
    let cells = body.split_evenly((fig.rows(), cols));
    for (panel, cell) in fig.panels.iter().zip(cells.iter()) {
        let area = match &panel.title {
            Some(t) if !t.is_empty() => cell.titled(t, font(PANEL_TITLE_SIZE)).map_err(de)?,
            _ => cell.clone(),
        };
        match &panel.chart {
            Chart::Xy(c) => draw_xy(&area, c)?,
            Chart::ColorLines(c) => draw_color_lines(&area, c)?,
            Chart::ColorScatter(c) => draw_color_scatter(&area, c)?,
            Chart::Bars(c) => draw_bars(&area, c)?,
            Chart::Boxes(c) => draw_boxes(&area, c)?,
        }
    }
    Ok(())
}

/// The axis's fixed range (widened when degenerate) or the automatic one.
fn range_of(axis: &Axis, data: impl IntoIterator<Item = f64>) -> (f64, f64) {
    match axis.range {
        Some((lo, hi)) => widen(lo, hi),
        None => auto_range(data),
    }
}

/// Label counts so that tick labels do not crowd: one per ~110 px across, ~55 px up.
fn label_counts<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> (usize, usize) {
    let (w, h) = area.dim_in_pixel();
    let pw = w.saturating_sub(Y_AREA + 30) as usize;
    let ph = h.saturating_sub(X_AREA + 30) as usize;
    ((pw / 110).clamp(2, 10), (ph / 55).clamp(2, 10))
}

type XyCtx<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The largest axis bound drawn: plotters' tick search loops for ever on an infinite span (and
/// 1e308 padded by 5 % is one), so finite values beyond it are refused (issue 10, cause 6).
const MAX_AXIS: f64 = 1e100;

/// `Err` naming the axis when `(lo, hi)` cannot be drawn: not finite, beyond [`MAX_AXIS`], or a
/// span below 1e-9 of its magnitude (ticks closer than the floats there).
fn drawable(label: &str, (lo, hi): (f64, f64)) -> Result<(), String> {
    let m = lo.abs().max(hi.abs());
    if lo.is_finite() && hi.is_finite() && hi > lo && m <= MAX_AXIS && hi - lo >= 1e-9 * m {
        Ok(())
    } else {
        Err(format!("axis \"{label}\": values from {lo:e} to {hi:e} cannot be drawn"))
    }
}

fn xy_context<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: &Axis,
    y: &Axis,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<XyCtx<'a, DB>, String> {
    drawable(&x.label, (x0, x1))?;
    drawable(&y.label, (y0, y1))?;
    let (nx, ny) = label_counts(area);
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(de)?;
    let fx = move |v: &f64| tick_label(*v, x1 - x0);
    let fy = move |v: &f64| tick_label(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(x.label.clone())
        .y_desc(y.label.clone())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(font(TICK_SIZE))
        .axis_desc_style(font(DESC_SIZE))
        .x_labels(nx)
        .y_labels(ny)
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(222, 222, 222))
        .axis_style(RGBColor(60, 60, 60))
        .draw()
        .map_err(de)?;
    Ok(chart)
}

/// Maximal runs of consecutive finite points.
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Liang-Barsky: the part of segment `p`-`q` inside the box `[x0, x1] x [y0, y1]`, if any.
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pk, qk) in [(-dx, p.0 - x0), (dx, x1 - p.0), (-dy, p.1 - y0), (dy, y1 - p.1)] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                if r > t1 {
                    return None;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return None;
                }
                t1 = t1.min(r);
            }
        }
    }
    let at = |t: f64| {
        if t == 0.0 {
            p
        } else if t == 1.0 {
            q
        } else {
            (p.0 + t * dx, p.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// Clip polylines to the box: pieces outside are cut at the edge (plotters would otherwise clamp
/// them onto the frame), so a fixed axis range shows only what lies inside it.
fn clip_runs(runs: Vec<Vec<(f64, f64)>>, bx: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= bx.0 && p.0 <= bx.1 && p.1 >= bx.2 && p.1 <= bx.3;
    let mut out = Vec::new();
    for run in runs {
        if run.len() == 1 {
            if run.iter().all(inside) {
                out.push(run);
            }
            continue;
        }
        let mut cur: Vec<(f64, f64)> = Vec::new();
        for w in run.windows(2) {
            let (p, q) = (w[0], w[1]);
            match clip_segment(p, q, bx) {
                Some((a, b)) => {
                    if a != p && !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                    if cur.is_empty() {
                        cur.push(a);
                    }
                    cur.push(b);
                    if b != q {
                        out.push(std::mem::take(&mut cur));
                    }
                }
                None => {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                }
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
    }
    out
}

fn finite_points<'a>(x: &'a [f64], y: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + Clone + 'a {
    x.iter().zip(y).map(|(&a, &b)| (a, b)).filter(|(a, b)| a.is_finite() && b.is_finite())
}

fn legend_position(p: LegendPosition) -> Option<SeriesLabelPosition> {
    match p {
        LegendPosition::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        LegendPosition::UpperRight => Some(SeriesLabelPosition::UpperRight),
        LegendPosition::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
        LegendPosition::LowerRight => Some(SeriesLabelPosition::LowerRight),
        LegendPosition::Hidden | LegendPosition::Above => None,
    }
}

fn draw_legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    pos: LegendPosition,
    any: bool,
) -> Res {
    if let (Some(p), true) = (legend_position(pos), any) {
        chart
            .configure_series_labels()
            .position(p)
            .margin(12)
            .legend_area_size(34)
            .label_font(font(LEGEND_SIZE))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(150, 150, 150))
            .draw()
            .map_err(de)?;
    }
    Ok(())
}

/// Draw markers of one shape at the given points.
fn draw_markers<DB: DrawingBackend>(
    chart: &mut XyCtx<'_, DB>,
    pts: impl Iterator<Item = (f64, f64)> + Clone,
    shape: MarkerShape,
    size: u32,
    color: RGBColor,
) -> Res {
    let s = size.max(1) as i32;
    match shape {
        MarkerShape::Circle => {
            chart.draw_series(pts.map(|p| Circle::new(p, s, color.filled()))).map_err(de)?;
        }
        MarkerShape::Ring => {
            chart.draw_series(pts.map(|p| Circle::new(p, s, color.stroke_width(1)))).map_err(de)?;
        }
        MarkerShape::Cross => {
            chart.draw_series(pts.map(|p| Cross::new(p, s, color.stroke_width(2)))).map_err(de)?;
        }
        MarkerShape::Square => {
            chart
                .draw_series(pts.map(|p| EmptyElement::at(p) + Rectangle::new([(-s, -s), (s, s)], color.filled())))
                .map_err(de)?;
        }
        MarkerShape::Triangle => {
            chart.draw_series(pts.map(|p| TriangleMarker::new(p, s + 1, color.filled()))).map_err(de)?;
        }
    }
    Ok(())
}

/// An empty series that only carries a legend entry: a line sample and/or a marker.
fn legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut XyCtx<'a, DB>,
    name: &str,
    line: Option<ShapeStyle>,
    marker: Option<MarkerShape>,
    color: RGBColor,
) -> Res {
    let line_style = line.unwrap_or(ShapeStyle { color: TRANSPARENT, filled: false, stroke_width: 1 });
    let empty = std::iter::empty::<(f64, f64)>();
    let ann = chart.draw_series(LineSeries::new(empty, line_style)).map_err(de)?;
    ann.label(name.to_string());
    let seg = move |(x, y): (i32, i32)| EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (24, 0)], line_style);
    match marker {
        None => {
            ann.legend(seg);
        }
        Some(MarkerShape::Circle) => {
            ann.legend(move |p| seg(p) + Circle::new((12, 0), 4, color.filled()));
        }
        Some(MarkerShape::Ring) => {
            ann.legend(move |p| seg(p) + Circle::new((12, 0), 4, color.stroke_width(1)));
        }
        Some(MarkerShape::Cross) => {
            ann.legend(move |p| seg(p) + Cross::new((12, 0), 4, color.stroke_width(2)));
        }
        Some(MarkerShape::Square) => {
            ann.legend(move |p| seg(p) + Rectangle::new([(8, -4), (16, 4)], color.filled()));
        }
        Some(MarkerShape::Triangle) => {
            ann.legend(move |p| seg(p) + TriangleMarker::new((12, 0), 5, color.filled()));
        }
    }
    Ok(())
}

/// One entry of a legend drawn by [`legend_strip`].
#[derive(Debug, Clone)]
struct LegendItem {
    label: String,
    glyph: Glyph,
}

/// A legend sample.
#[derive(Debug, Clone, Copy)]
enum Glyph {
    /// A line sample (solid or dashed, or none) with an optional marker.
    Line { color: RGBColor, width: u32, line: bool, dashed: bool, marker: Option<MarkerShape> },
    /// A filled box (bars).
    Block(RGBColor),
    /// The reference diamond of bar charts.
    Diamond,
}

fn draw_glyph<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, (x, y): (i32, i32), g: Glyph) -> Res {
    match g {
        Glyph::Line { color, width, line, dashed, marker } => {
            if line && dashed {
                for k in 0..3 {
                    let x0 = x + k * 9;
                    area.draw(&PathElement::new(vec![(x0, y), (x0 + 6, y)], color.stroke_width(width))).map_err(de)?;
                }
            } else if line {
                area.draw(&PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(width))).map_err(de)?;
            }
            let c = (x + 12, y);
            match marker {
                None => Ok(()),
                Some(MarkerShape::Circle) => area.draw(&Circle::new(c, 4, color.filled())).map_err(de),
                Some(MarkerShape::Ring) => area.draw(&Circle::new(c, 4, color.stroke_width(1))).map_err(de),
                Some(MarkerShape::Cross) => area.draw(&Cross::new(c, 4, color.stroke_width(2))).map_err(de),
                Some(MarkerShape::Square) => {
                    area.draw(&Rectangle::new([(x + 8, y - 4), (x + 16, y + 4)], color.filled())).map_err(de)
                }
                Some(MarkerShape::Triangle) => area.draw(&TriangleMarker::new(c, 5, color.filled())).map_err(de),
            }
        }
        Glyph::Block(color) => {
            area.draw(&Rectangle::new([(x + 2, y - 7), (x + 22, y + 7)], color.filled())).map_err(de)
        }
        Glyph::Diamond => {
            area.draw(&diamond((x + 12, y))).map_err(de)?;
            area.draw(&Circle::new((x + 12, y), 2, WHITE.filled())).map_err(de)
        }
    }
}

fn diamond(c: (i32, i32)) -> Polygon<(i32, i32)> {
    let (x, y) = c;
    Polygon::new(vec![(x, y - 7), (x + 6, y), (x, y + 7), (x - 6, y)], BLACK.filled())
}

/// Draw `items` as centred rows above the plotting area, wrapping as needed, and return the
/// area left below for the chart. No items: nothing drawn, the whole area returned.
fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[LegendItem],
) -> Result<DrawingArea<DB, Shift>, String> {
    if items.is_empty() {
        return Ok(area.clone());
    }
    let style = font(LEGEND_SIZE);
    let (w, _) = area.dim_in_pixel();
    let left = (MARGIN + Y_AREA) as i32;
    let avail = (w as i32 - left - MARGIN_RIGHT as i32).max(1);
    let gap = 22;
    let mut widths = Vec::with_capacity(items.len());
    for it in items {
        let (tw, _) = area.estimate_text_size(&it.label, &style).map_err(de)?;
        widths.push(30 + tw as i32 + gap);
    }
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut cur: Vec<usize> = Vec::new();
    let mut used = 0;
    for (i, &wi) in widths.iter().enumerate() {
        if used + wi - gap > avail && !cur.is_empty() {
            rows.push(std::mem::take(&mut cur));
            used = 0;
        }
        cur.push(i);
        used += wi;
    }
    rows.push(cur);
    let row_h = 28;
    let (top, rest) = area.split_vertically(rows.len() as i32 * row_h + 8);
    let text = style.pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().filter_map(|&i| widths.get(i)).sum::<i32>() - gap;
        let mut x = left + (avail - total).max(0) / 2;
        let y = 6 + r as i32 * row_h + row_h / 2;
        for &i in row {
            let (Some(it), Some(wi)) = (items.get(i), widths.get(i)) else {
                continue;
            };
            draw_glyph(&top, (x, y), it.glyph)?;
            top.draw_text(&it.label, &text, (x + 30, y)).map_err(de)?;
            x += wi;
        }
    }
    Ok(rest)
}

/// Each series' colour: its own, or the next palette colour.
fn series_colors(series: &[Series]) -> Vec<RGBColor> {
    let mut auto = 0usize;
    series
        .iter()
        .map(|s| match s.color {
            Some(c) => rgb(c),
            None => {
                auto += 1;
                rgb(palette(auto - 1))
            }
        })
        .collect()
}

const IDENTITY_COLOR: RGBColor = RGBColor(90, 90, 90);

fn xy_legend_items(c: &XyChart, colors: &[RGBColor]) -> Vec<LegendItem> {
    let mut items = Vec::new();
    if c.identity_line {
        let glyph = Glyph::Line { color: IDENTITY_COLOR, width: 2, line: true, dashed: true, marker: None };
        items.push(LegendItem { label: "y = x".into(), glyph });
    }
    for (s, &color) in c.series.iter().zip(colors) {
        if !s.name.is_empty() && (s.line || s.marker.is_some()) {
            let glyph =
                Glyph::Line { color, width: s.line_width.max(1), line: s.line, dashed: false, marker: s.marker };
            items.push(LegendItem { label: s.name.clone(), glyph });
        }
    }
    items
}

fn draw_xy<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &XyChart) -> Res {
    let colors = series_colors(&c.series);
    let items = xy_legend_items(c, &colors);
    let area = if c.legend == LegendPosition::Above { legend_strip(area, &items)? } else { area.clone() };
    let inside = c.legend != LegendPosition::Above;
    let xs = c
        .series
        .iter()
        .flat_map(|s| s.x.iter().copied())
        .chain(c.vlines.iter().map(|v| v.x))
        .chain(c.spans.iter().flat_map(|s| [s.from, s.to]))
        .chain(c.points.iter().map(|p| p.x));
    let (x0, x1) = range_of(&c.x, xs);
    // The y range fits only what is visible inside the x range.
    let in_x = move |x: f64| x >= x0 && x <= x1;
    let ys = c
        .series
        .iter()
        .flat_map(|s| s.x.iter().zip(&s.y).filter(move |(x, _)| in_x(**x)).map(|(_, y)| *y))
        .chain(c.points.iter().filter(move |p| in_x(p.x)).map(|p| p.y));
    let (y0, y1) = range_of(&c.y, ys);
    let mut chart = xy_context(&area, &c.x, &c.y, (x0, x1), (y0, y1))?;
    let bx = (x0, x1, y0, y1);
    let annotation = RGBColor(70, 70, 70);

    for s in &c.spans {
        if s.from.is_finite() && s.to.is_finite() {
            let (a, b) = (s.from.min(s.to).max(x0), s.to.max(s.from).min(x1));
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    RGBColor(255, 200, 90).mix(0.22).filled(),
                )))
                .map_err(de)?;
            if let Some(label) = &s.label {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((a, y1))
                            + Text::new(label.clone(), (5, 5), font(LEGEND_SIZE).color(&annotation)),
                    ))
                    .map_err(de)?;
            }
        }
    }

    if c.identity_line {
        let (lo, hi) = (x0.max(y0), x1.min(y1));
        let style = IDENTITY_COLOR.stroke_width(2);
        if lo < hi {
            chart.draw_series(DashedLineSeries::new([(lo, lo), (hi, hi)], 8, 6, style)).map_err(de)?;
        }
    }

    for v in &c.vlines {
        if !v.x.is_finite() {
            continue;
        }
        let color = v.color.map(rgb).unwrap_or(annotation);
        let style = color.stroke_width(2);
        let pts = [(v.x, y0), (v.x, y1)];
        if v.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 7, 5, style)).map_err(de)?;
        } else {
            chart.draw_series(LineSeries::new(pts, style)).map_err(de)?;
        }
        if let Some(label) = &v.label {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((v.x, y1)) + Text::new(label.clone(), (5, 26), font(LEGEND_SIZE).color(&color)),
                ))
                .map_err(de)?;
        }
    }

    for (s, &color) in c.series.iter().zip(&colors) {
        let line_style = color.stroke_width(s.line_width.max(1));
        if s.line {
            for run in clip_runs(finite_runs(&s.x, &s.y), bx) {
                chart.draw_series(LineSeries::new(run, line_style)).map_err(de)?;
            }
        }
        if let Some(shape) = s.marker {
            let pts = finite_points(&s.x, &s.y).filter(move |p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1);
            draw_markers(&mut chart, pts, shape, s.marker_size, color)?;
        }
    }

    for p in &c.points {
        if p.x.is_finite() && p.y.is_finite() {
            let color = p.color.map(rgb).unwrap_or(BLACK);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((p.x, p.y))
                        + Circle::new((0, 0), 6, color.filled())
                        + Circle::new((0, 0), 6, WHITE.stroke_width(1))
                        + if (p.x - x0) / (x1 - x0) > 0.85 {
                            // Near the right edge the label goes to the left of the point.
                            let st = font(LEGEND_SIZE + 2.0).color(&color).pos(Pos::new(HPos::Right, VPos::Top));
                            Text::new(p.label.clone(), (-9, -24), st)
                        } else {
                            Text::new(p.label.clone(), (9, -24), font(LEGEND_SIZE + 2.0).color(&color))
                        },
                ))
                .map_err(de)?;
        }
    }
    if inside {
        for it in &items {
            if let Glyph::Line { color, width, line, dashed: _, marker } = it.glyph {
                let style = if line {
                    color.stroke_width(width)
                } else {
                    ShapeStyle { color: TRANSPARENT, filled: false, stroke_width: 1 }
                };
                legend_entry(&mut chart, &it.label, Some(style), marker, color)?;
            }
        }
    }
    draw_legend(&mut chart, c.legend, inside && !items.is_empty())
}

/// The colour scale of a colour-mapped chart: the fixed range or the finite values' exact span.
fn color_scale(bar: &ColorBar, values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    match bar.range {
        Some((lo, hi)) => widen(lo, hi),
        None => match finite_min_max(values) {
            Some((lo, hi)) => widen(lo, hi),
            None => (0.0, 1.0),
        },
    }
}

/// Split off the colour bar strip on the right and draw the bar; returns the main area.
fn with_color_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar: &ColorBar,
    (lo, hi): (f64, f64),
) -> Result<DrawingArea<DB, Shift>, String> {
    drawable(&bar.label, (lo, hi))?;
    let (w, _) = area.dim_in_pixel();
    let strip = BAR_STRIP.min(w / 3);
    let (main, side) = area.split_horizontally(w.saturating_sub(strip));
    let (_, h) = side.dim_in_pixel();
    let ny = (h.saturating_sub(X_AREA + 30) as usize / 55).clamp(2, 10);
    let mut cb = ChartBuilder::on(&side)
        .margin(MARGIN)
        .margin_left(14)
        .margin_right(6)
        .x_label_area_size(X_AREA)
        .right_y_label_area_size(strip.saturating_sub(20 + 36))
        .build_cartesian_2d(0f64..1f64, lo..hi)
        .map_err(de)?;
    let fy = move |v: &f64| tick_label(*v, hi - lo);
    cb.configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(ny)
        .y_label_formatter(&fy)
        .set_tick_mark_size(LabelAreaPosition::Right, 6)
        .label_style(font(TICK_SIZE))
        .axis_style(RGBColor(60, 60, 60))
        .draw()
        .map_err(de)?;
    // The label reads bottom to top along the strip's right edge, centred on the bar.
    let (sw, _) = side.dim_in_pixel();
    let cy = (MARGIN + h.saturating_sub(MARGIN + X_AREA)) as i32 / 2;
    let style = font(DESC_SIZE).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Center, VPos::Top));
    side.draw_text(&bar.label, &style, (sw as i32 - 32, cy)).map_err(de)?;
    let n = 128;
    let map: Colormap = bar.colormap;
    cb.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        // Each band overlaps the next by half a band so anti-aliasing leaves no seams.
        let b = (lo + (hi - lo) * (i as f64 + 1.5) / n as f64).min(hi);
        let col = rgb(map.at((i as f64 + 0.5) / n as f64));
        Rectangle::new([(0.0, a), (1.0, b)], col.filled())
    }))
    .map_err(de)?;
    Ok(main)
}

fn draw_color_lines<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &ColorLinesChart) -> Res {
    let scale = color_scale(&c.color_bar, c.curves.iter().map(|k| k.value));
    let main = with_color_bar(area, &c.color_bar, scale)?;
    let drawn = || c.curves.iter().filter(|k| k.value.is_finite());
    let (x0, x1) = range_of(&c.x, drawn().flat_map(|k| k.x.iter().copied()));
    let in_x = move |x: f64| x >= x0 && x <= x1;
    let (y0, y1) =
        range_of(&c.y, drawn().flat_map(|k| k.x.iter().zip(&k.y).filter(move |(x, _)| in_x(**x)).map(|(_, y)| *y)));
    let mut chart = xy_context(&main, &c.x, &c.y, (x0, x1), (y0, y1))?;
    let width = c.line_width.max(1);
    for k in drawn() {
        let col = rgb(c.color_bar.colormap.map(k.value, scale.0, scale.1));
        for run in clip_runs(finite_runs(&k.x, &k.y), (x0, x1, y0, y1)) {
            chart.draw_series(LineSeries::new(run, col.stroke_width(width))).map_err(de)?;
        }
    }
    Ok(())
}

fn draw_color_scatter<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &ColorScatterChart) -> Res {
    let pts: Vec<(f64, f64, f64)> = c
        .x_values
        .iter()
        .zip(&c.y_values)
        .zip(&c.values)
        .map(|((&x, &y), &v)| (x, y, v))
        .filter(|(x, y, v)| x.is_finite() && y.is_finite() && v.is_finite())
        .collect();
    let scale = color_scale(&c.color_bar, pts.iter().map(|p| p.2));
    let main = with_color_bar(area, &c.color_bar, scale)?;
    let (x0, x1) = range_of(&c.x, pts.iter().map(|p| p.0));
    let (y0, y1) = range_of(&c.y, pts.iter().filter(|p| p.0 >= x0 && p.0 <= x1).map(|p| p.1));
    let mut chart = xy_context(&main, &c.x, &c.y, (x0, x1), (y0, y1))?;
    let r = if c.marker_size == 0 { 2 } else { c.marker_size as i32 };
    let map = c.color_bar.colormap;
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1)
                .map(|&(x, y, v)| Circle::new((x, y), r, rgb(map.map(v, scale.0, scale.1)).filled())),
        )
        .map_err(de)?;
    Ok(())
}

/// A category x axis: categories at 0, 1, ..., n - 1 over `[-0.5, n - 0.5]`, one tick and
/// label (the category's name) per category.
#[derive(Debug, Clone)]
struct CategoryAxis {
    names: Vec<String>,
}

impl CategoryAxis {
    fn span(&self) -> (f64, f64) {
        (-0.5, self.names.len().max(1) as f64 - 0.5)
    }
}

impl Ranged for CategoryAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (lo, hi) = self.span();
        let t = (value - lo) / (hi - lo);
        limit.0 + (t * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, _hint: Hint) -> Vec<f64> {
        (0..self.names.len()).map(|i| i as f64).collect()
    }

    fn range(&self) -> std::ops::Range<f64> {
        let (lo, hi) = self.span();
        lo..hi
    }
}

impl ValueFormatter<f64> for CategoryAxis {
    fn format_ext(&self, value: &f64) -> String {
        let i = value.round();
        if (value - i).abs() < 1e-6 && i >= 0.0 {
            self.names.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    }
}

type CatCtx<'a, DB> = ChartContext<'a, DB, Cartesian2d<CategoryAxis, RangedCoordf64>>;

/// A chart whose x axis has one labelled tick per category at 0, 1, ..., n - 1.
fn category_context<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x_label: &str,
    y: &Axis,
    names: &[String],
    (y0, y1): (f64, f64),
) -> Result<CatCtx<'a, DB>, String> {
    drawable(&y.label, (y0, y1))?;
    let (_, ny) = label_counts(area);
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(CategoryAxis { names: names.to_vec() }, y0..y1)
        .map_err(de)?;
    let fy = move |v: &f64| tick_label(*v, y1 - y0);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc(x_label.to_string())
        .y_desc(y.label.clone())
        .y_label_formatter(&fy)
        .label_style(font(TICK_SIZE))
        .axis_desc_style(font(DESC_SIZE))
        .y_labels(ny)
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(222, 222, 222))
        .axis_style(RGBColor(60, 60, 60))
        .draw()
        .map_err(de)?;
    Ok(chart)
}

fn draw_bars<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &BarChart) -> Res {
    let colors: Vec<RGBColor> = {
        let mut auto = 0usize;
        c.series
            .iter()
            .map(|s| match s.color {
                Some(col) => rgb(col),
                None => {
                    auto += 1;
                    rgb(palette(auto - 1))
                }
            })
            .collect()
    };
    let any_ref = c.series.iter().any(|s| s.reference.is_some());
    let ref_label = c.reference_label.clone().unwrap_or_else(|| "reference".to_string());
    let mut items: Vec<LegendItem> = c
        .series
        .iter()
        .zip(&colors)
        .map(|(s, &col)| LegendItem { label: s.name.clone(), glyph: Glyph::Block(col) })
        .collect();
    if any_ref {
        items.push(LegendItem { label: ref_label.clone(), glyph: Glyph::Diamond });
    }
    let above = c.legend == LegendPosition::Above;
    let area = if above { legend_strip(area, &items)? } else { area.clone() };

    let mut data: Vec<f64> = vec![0.0];
    for s in &c.series {
        for (i, &v) in s.values.iter().enumerate() {
            let e = s.errors.as_ref().and_then(|e| e.get(i)).copied().filter(|e| e.is_finite()).unwrap_or(0.0);
            data.push(v + e.abs());
            data.push(v - e.abs());
        }
        data.extend(s.reference.iter().flatten().copied());
    }
    let (y0, y1) = match c.y.range {
        Some((lo, hi)) => widen(lo, hi),
        None => {
            let (lo, hi) = finite_min_max(data).unwrap_or((0.0, 1.0));
            let (lo, hi) = widen(lo, hi);
            // 0 stays the base; room above the tallest bar (more when the legend is inside).
            let top = if above { 0.08 } else { 0.3 };
            (if lo < 0.0 { lo - 0.08 * (hi - lo) } else { lo }, if hi > 0.0 { hi + top * (hi - lo) } else { hi })
        }
    };
    let mut chart = category_context(&area, &c.x_label, &c.y, &c.groups, (y0, y1))?;
    let ns = c.series.len().max(1) as f64;
    let w = 0.8 / ns;
    for (j, (s, &color)) in c.series.iter().zip(&colors).enumerate() {
        let left = |g: usize| g as f64 - 0.4 + j as f64 * w;
        let base = 0f64.clamp(y0, y1);
        let bars = s.values.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(g, &v)| {
            let l = left(g);
            Rectangle::new([(l + 0.06 * w, base), (l + 0.94 * w, v)], color.filled())
        });
        let ann = chart.draw_series(bars).map_err(de)?;
        if !above {
            ann.label(s.name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 20, y + 7)], color.filled()));
        }
        if let Some(errs) = &s.errors {
            let st = RGBColor(30, 30, 30).stroke_width(2);
            for (g, (&v, &e)) in s.values.iter().zip(errs).enumerate() {
                if !(v.is_finite() && e.is_finite()) {
                    continue;
                }
                let cx = left(g) + 0.5 * w;
                let (lo, hi) = (v - e.abs(), v + e.abs());
                chart.draw_series(std::iter::once(PathElement::new(vec![(cx, lo), (cx, hi)], st))).map_err(de)?;
                chart
                    .draw_series(
                        [lo, hi].map(|end| EmptyElement::at((cx, end)) + PathElement::new(vec![(-5, 0), (5, 0)], st)),
                    )
                    .map_err(de)?;
            }
        }
        if let Some(refs) = &s.reference {
            let pts = refs.iter().enumerate().filter(|(_, r)| r.is_finite()).map(|(g, &r)| {
                EmptyElement::at((left(g) + 0.5 * w, r)) + diamond((0, 0)) + Circle::new((0, 0), 2, WHITE.filled())
            });
            chart.draw_series(pts).map_err(de)?;
        }
    }
    if any_ref && !above {
        chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>()).map_err(de)?.label(ref_label).legend(
            move |(x, y)| EmptyElement::at((x + 10, y)) + diamond((0, 0)) + Circle::new((0, 0), 2, WHITE.filled()),
        );
    }
    draw_legend(&mut chart, c.legend, !above && !c.series.is_empty())
}

fn draw_boxes<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &BoxChart) -> Res {
    let names: Vec<String> = c.boxes.iter().map(|b| b.label.clone()).collect();
    let (y0, y1) = range_of(&c.y, c.boxes.iter().flat_map(|b| b.values.iter().copied()));
    let mut chart = category_context(area, &c.x_label, &c.y, &names, (y0, y1))?;
    for (i, b) in c.boxes.iter().enumerate() {
        let Some(st) = box_stats(&b.values) else {
            continue;
        };
        let color = rgb(b.color.unwrap_or_else(|| palette(i)));
        let fill = rgb(b.color.unwrap_or_else(|| palette(i)).lighten(0.6));
        let x = i as f64;
        let (hw, cap) = (0.3, 0.15);
        let edge = color.stroke_width(2);
        chart
            .draw_series([
                Rectangle::new([(x - hw, st.q1), (x + hw, st.q3)], fill.filled()),
                Rectangle::new([(x - hw, st.q1), (x + hw, st.q3)], edge),
            ])
            .map_err(de)?;
        let lines = vec![
            vec![(x, st.q3), (x, st.whisker_hi)],
            vec![(x, st.q1), (x, st.whisker_lo)],
            vec![(x - cap, st.whisker_hi), (x + cap, st.whisker_hi)],
            vec![(x - cap, st.whisker_lo), (x + cap, st.whisker_lo)],
        ];
        chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, edge))).map_err(de)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x - hw, st.median), (x + hw, st.median)],
                RGBColor(20, 20, 20).stroke_width(3),
            )))
            .map_err(de)?;
        chart.draw_series(st.outliers.iter().map(|&o| Circle::new((x, o), 4, color.stroke_width(2)))).map_err(de)?;
        if c.show_mean {
            chart
                .draw_series(std::iter::once(Cross::new((x, st.mean), 5, RGBColor(20, 20, 20).stroke_width(2))))
                .map_err(de)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_runs_break_at_non_finite_points() {
        let x = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0, f64::INFINITY];
        let y = [0.0, 1.0, 2.0, 3.0, f64::NAN, 5.0, 6.0];
        let runs = finite_runs(&x, &y);
        assert_eq!(runs, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)], vec![(5.0, 5.0)]]);
        assert!(finite_runs(&[], &[]).is_empty());
    }

    #[test]
    fn clipping_cuts_lines_at_the_box_edge() {
        let bx = (0.0, 10.0, 0.0, 10.0);
        // A line from x = -10 to 20 at y = 5 is cut to [0, 10].
        assert_eq!(clip_runs(vec![vec![(-10.0, 5.0), (20.0, 5.0)]], bx), vec![vec![(0.0, 5.0), (10.0, 5.0)]]);
        // Leaving and re-entering gives two runs; (5, 15)-(6, 5) re-enters at t = 0.5, x = 5.5.
        let run = vec![(5.0, 5.0), (5.0, 15.0), (6.0, 5.0)];
        assert_eq!(clip_runs(vec![run], bx), vec![vec![(5.0, 5.0), (5.0, 10.0)], vec![(5.5, 10.0), (6.0, 5.0)]]);
        // Wholly outside: nothing; a single inside point stays.
        assert!(clip_runs(vec![vec![(20.0, 20.0), (30.0, 30.0)]], bx).is_empty());
        assert_eq!(clip_runs(vec![vec![(1.0, 1.0)]], bx), vec![vec![(1.0, 1.0)]]);
    }

    #[test]
    fn the_embedded_font_registers() {
        assert!(ensure_font().is_ok());
        assert!(FONT_BYTES.len() > 100_000);
    }
}
