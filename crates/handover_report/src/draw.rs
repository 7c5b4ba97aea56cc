//! Shared drawing plumbing: one drawing routine, two backends (PNG and SVG).

use std::path::Path;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::{Drawable, IntoDynElement, PointCollection};
use plotters::prelude::*;

use crate::ReportError;
use crate::font::ensure_font;

/// A picture that can be drawn on any plotters backend. Returns the number of labelled
/// data series it drew.
pub(crate) trait Picture {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String>;
}

/// Turns any displayable plotting error into our message string.
pub(crate) fn draw_err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draws `picture` into `png` (and `svg` when given) at `size`; returns the series count.
pub(crate) fn write_png_svg(
    picture: &impl Picture,
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    ensure_font()?;
    if size.0 < 16 || size.1 < 16 {
        return Err(ReportError::invalid(
            png,
            format!("figure size {size:?} is too small"),
        ));
    }
    let series = {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| ReportError::render(png, e))?;
        let n = picture
            .draw(&root)
            .map_err(|m| ReportError::render(png, m))?;
        root.present().map_err(|e| ReportError::render(png, e))?;
        n
    };
    if let Some(svg) = svg {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| ReportError::render(svg, e))?;
        picture
            .draw(&root)
            .map_err(|m| ReportError::render(svg, m))?;
        root.present().map_err(|e| ReportError::render(svg, e))?;
    }
    Ok(series)
}

/// Expands a data box so that one metre is the same number of pixels on both axes of a
/// `plot_px` plotting area (circles stay round). Returns `(x range, y range)`.
pub(crate) fn equal_aspect(
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    plot_px: (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    let (pw, ph) = (f64::from(plot_px.0.max(1)), f64::from(plot_px.1.max(1)));
    let (w, h) = ((x1 - x0).max(1e-6), (y1 - y0).max(1e-6));
    let scale = (pw / w).min(ph / h); // px per metre
    let (nw, nh) = (pw / scale, ph / scale);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - nw / 2.0, cx + nw / 2.0),
        (cy - nh / 2.0, cy + nh / 2.0),
    )
}

/// A circle of radius `r` around `(cx, cy)` as a closed polygon in data coordinates.
pub(crate) fn circle_points(cx: f64, cy: f64, r: f64, n: usize) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

/// A text style in the embedded family.
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (crate::font::FAMILY, size).into_font().color(&BLACK)
}

/// A font size (px) that scales with the figure: `base` at 640 px height, at least 9 px.
pub(crate) fn font_size_px(h: u32, base: f64) -> f64 {
    (base * f64::from(h) / 640.0).max(9.0)
}

/// The area below a figure's title: `root` with `title` on top in a font of `base_px` at
/// 640 px height. Returns the area and the figure's height (px), which the font sizes of
/// the figure scale with.
pub(crate) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    base_px: f64,
) -> Result<(DrawingArea<DB, Shift>, u32), String> {
    let h = root.dim_in_pixel().1;
    let area = root
        .titled(title, font(font_size_px(h, base_px)))
        .map_err(draw_err)?;
    Ok((area, h))
}

/// A chart with metres (or seconds) on both axes.
pub(crate) type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The axes and grid every chart draws the same way: axis descriptions, tick labels of
/// `label_px` and descriptions of `desc_px` in the embedded font, light grey grid lines. The
/// caller adds what differs (formatters, hidden axes) and calls `draw`.
pub(crate) fn mesh<'a, 'b, DB, X, Y>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    (x_desc, y_desc): (&str, &str),
    label_px: f64,
    desc_px: f64,
) -> MeshStyle<'a, 'b, X, Y, DB>
where
    DB: DrawingBackend,
    X: Ranged + ValueFormatter<X::ValueType>,
    Y: Ranged + ValueFormatter<Y::ValueType>,
{
    let mut m = chart.configure_mesh();
    m.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(font(label_px))
        .axis_desc_style(font(desc_px))
        .light_line_style(RGBColor(236, 236, 236));
    m
}

/// Draws the chart's legend box (labels of `font_px`, white translucent background, black
/// border) at `position`.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_px: f64,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font(font(font_px))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(draw_err)
}

/// Adds a legend entry that stands for no data series (a marker's meaning): an empty
/// series with `label` and `marker` as its legend symbol.
pub(crate) fn legend_entry<'a, DB, CT, E, F>(
    chart: &mut ChartContext<'a, DB, CT>,
    label: impl Into<String>,
    marker: F,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
    E: IntoDynElement<'a, DB, (i32, i32)>,
    F: Fn((i32, i32)) -> E + 'a,
{
    chart
        .draw_series(std::iter::empty::<Circle<CT::From, i32>>())
        .map_err(draw_err)?
        .label(label)
        .legend(marker);
    Ok(())
}

/// A legend symbol: a horizontal line `len_px` long in `style`.
pub(crate) fn legend_line(
    style: impl Into<ShapeStyle>,
    len_px: i32,
) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    let style = style.into();
    move |(x, y)| PathElement::new(vec![(x, y), (x + len_px, y)], style)
}

/// Draws one element on a pixel area (the 3-D scene frames).
pub(crate) fn draw_on<'e, DB, E>(
    area: &DrawingArea<DB, Shift>,
    element: &'e E,
) -> Result<(), String>
where
    DB: DrawingBackend,
    &'e E: PointCollection<'e, (i32, i32)>,
    E: Drawable<DB>,
{
    area.draw(element).map_err(draw_err)
}

/// A growing box around finite 2-D points, each padded by a radius.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bounds2 {
    x: (f64, f64),
    y: (f64, f64),
}

impl Bounds2 {
    /// The empty box.
    pub(crate) fn new() -> Self {
        Self {
            x: (f64::INFINITY, f64::NEG_INFINITY),
            y: (f64::INFINITY, f64::NEG_INFINITY),
        }
    }

    /// Grows the box to hold the disc of radius `r` around `(x, y)`; non-finite points are
    /// skipped.
    pub(crate) fn add(&mut self, (x, y): (f64, f64), r: f64) {
        if x.is_finite() && y.is_finite() {
            self.x = (self.x.0.min(x - r), self.x.1.max(x + r));
            self.y = (self.y.0.min(y - r), self.y.1.max(y + r));
        }
    }

    /// The box grown by `margin` on every side: ((x0, x1), (y0, y1)).
    pub(crate) fn with_margin(&self, margin: f64) -> ((f64, f64), (f64, f64)) {
        (
            (self.x.0 - margin, self.x.1 + margin),
            (self.y.0 - margin, self.y.1 + margin),
        )
    }
}

/// Draws one element (a marker, a polygon, a text) on a chart.
pub(crate) fn draw_one<DB, CT, E>(
    chart: &mut ChartContext<'_, DB, CT>,
    element: E,
) -> Result<(), String>
where
    DB: DrawingBackend,
    CT: CoordTranslate,
    for<'b> &'b E: PointCollection<'b, CT::From>,
    E: Drawable<DB>,
{
    chart
        .draw_series(std::iter::once(element))
        .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_grow_by_radius_and_skip_non_finite_points() {
        let mut b = Bounds2::new();
        b.add((1.0, 2.0), 0.5);
        b.add((f64::NAN, 0.0), 10.0);
        b.add((-1.0, 0.0), 0.0);
        assert_eq!(b.with_margin(0.1), ((-1.1, 1.6), (-0.1, 2.6)));
        assert_eq!(font_size_px(640, 20.0), 20.0);
        assert_eq!(font_size_px(10, 20.0), 9.0);
    }
}
