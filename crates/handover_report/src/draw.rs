//! Shared drawing plumbing: one drawing routine, two backends (PNG and SVG).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::font::ensure_font;

/// A picture that can be drawn on any plotters backend. Returns the number of labelled
/// data series it drew.
pub(crate) trait Picture {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String>;
}

/// Turns any displayable plotting error into our message string.
pub(crate) fn fe<E: std::fmt::Display>(e: E) -> String {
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

/// A font size that scales with the figure (`base` at 640 px height).
pub(crate) fn fsize(h: u32, base: f64) -> f64 {
    (base * f64::from(h) / 640.0).max(9.0)
}
