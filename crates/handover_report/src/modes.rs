//! The two controller modes side by side: the person's waiting time (in units of T)
//! against the speed factor, the paper's reactive law beside the predictive mode.

use std::path::Path;

use handover_results::RunResult;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::draw::{
    Picture, draw_err, draw_legend, font_size_px, legend_line, mesh, titled, write_png_svg,
};
use crate::palette;

struct ModesPicture<'a> {
    runs: &'a [&'a RunResult],
}

/// One curve: its label, test index, whether the set is synthetic, the points.
type Curve = (String, usize, bool, Vec<(f64, f64)>);

/// The curves of one mode: per (set, test) the (speed factor, wait / T) points.
fn curves(runs: &[&RunResult], mode: &str) -> Vec<Curve> {
    let mut out: Vec<Curve> = Vec::new();
    for r in runs.iter().filter(|r| r.controller_mode == mode) {
        let Some(w) = r.metrics.waiting_time_t else {
            continue;
        };
        let synthetic = r.set.starts_with("minimum_jerk");
        let label = format!(
            "{} test {}",
            if synthetic { "min.-jerk" } else { "recorded" },
            r.test_index
        );
        match out.iter_mut().find(|c| c.0 == label) {
            Some(c) => c.3.push((r.speed_factor, w)),
            None => out.push((label, r.test_index, synthetic, vec![(r.speed_factor, w)])),
        }
    }
    for c in &mut out {
        c.3.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

impl Picture for ModesPicture<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Waiting time after the hand stops (units of T) against the speed factor",
            20.0,
        )?;
        let panels = area.split_evenly((1, 2));
        let all: Vec<f64> = self
            .runs
            .iter()
            .filter_map(|r| r.metrics.waiting_time_t)
            .collect();
        let y_max = all.iter().copied().fold(1.0, f64::max) * 1.08;
        let y_min = all.iter().copied().fold(0.0, f64::min).min(0.0) * 1.08;
        let x_min = self
            .runs
            .iter()
            .map(|r| r.speed_factor)
            .fold(f64::INFINITY, f64::min);
        let x_max = self.runs.iter().map(|r| r.speed_factor).fold(0.0, f64::max);
        let (x_min, x_max) = (x_min - 0.1, x_max + 0.1);
        let mut series = 0;
        for (panel, (mode, name)) in panels.iter().zip([
            ("reactive", "reactive (the paper's law)"),
            ("predictive", "predictive (anticipation)"),
        ]) {
            let mut chart = ChartBuilder::on(panel)
                .caption(name, crate::draw::font(font_size_px(h, 16.0)))
                .margin(font_size_px(h, 12.0) as i32)
                .x_label_area_size(font_size_px(h, 40.0) as i32)
                .y_label_area_size(font_size_px(h, 50.0) as i32)
                .build_cartesian_2d(x_min..x_max, y_min..y_max)
                .map_err(draw_err)?;
            mesh(
                &mut chart,
                ("speed factor (× T)", "waiting time / T"),
                font_size_px(h, 13.0),
                font_size_px(h, 14.0),
            )
            .draw()
            .map_err(draw_err)?;
            // The must-show line: 0.5 T.
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x_min, 0.5), (x_max, 0.5)],
                    8,
                    5,
                    palette::REFERENCE.stroke_width(1),
                ))
                .map_err(draw_err)?
                .label("0.5 T")
                .legend(legend_line(palette::REFERENCE.stroke_width(1), 20));
            for (label, test_index, synthetic, points) in curves(self.runs, mode) {
                let color = palette::test_color(test_index);
                let style = if synthetic {
                    color.stroke_width(1)
                } else {
                    color.stroke_width(3)
                };
                chart
                    .draw_series(LineSeries::new(points.clone(), style))
                    .map_err(draw_err)?
                    .label(label)
                    .legend(legend_line(style, 20));
                chart
                    .draw_series(points.iter().map(|p| Circle::new(*p, 3, color.filled())))
                    .map_err(draw_err)?;
                series += 1;
            }
            draw_legend(
                &mut chart,
                font_size_px(h, 11.0),
                SeriesLabelPosition::UpperRight,
            )?;
        }
        Ok(series)
    }
}

/// Writes the figure of waiting time / T against the speed factor, reactive (left) beside
/// predictive (right), one curve per test of each set (recorded: thick, minimum-jerk: thin),
/// with the 0.5 T line. Returns the number of curves.
///
/// # Errors
/// [`ReportError`] naming the file when no run of either mode has a waiting time, or
/// drawing fails.
pub fn wait_vs_speed_by_mode(
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    for mode in ["reactive", "predictive"] {
        if !runs
            .iter()
            .any(|r| r.controller_mode == mode && r.metrics.waiting_time_t.is_some())
        {
            return Err(ReportError::invalid(
                png,
                format!("no {mode} run with a waiting time"),
            ));
        }
    }
    write_png_svg(&ModesPicture { runs }, png, svg, size)
}
