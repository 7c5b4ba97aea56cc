//! The 2-D figures of the paper's Figure 9 (b)–(e) and the timing figure (Table 2).
//!
//! Every event drawn (hand stop, hand-over, waiting time) is read from the run's
//! [`handover_results::RunMetrics`]; the charts compute no metric of their own.

use std::path::Path;

use handover_core::Workspace;
use handover_results::{RunResult, TimingRow};
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::draw::{
    Bounds2, Chart2d, Picture, circle_points, draw_err, draw_legend, draw_one, equal_aspect, font,
    font_size_px, legend_entry, legend_line, mesh, titled, write_png_svg,
};
use crate::palette;
use crate::runs::{
    check_input, is_original_speed, nearest_tick, reach_duration_s, runs_of, spheres, tests_in, xyz,
};

fn max_of(it: impl Iterator<Item = f64>, floor: f64) -> f64 {
    it.filter(|v| v.is_finite()).fold(floor, f64::max)
}

/// Top of the distance axis: the largest tool–hand distance of `runs` (at least 0.2 m),
/// plus 5 %.
fn distance_axis_max(runs: &[&RunResult]) -> f64 {
    max_of(
        runs.iter()
            .flat_map(|r| r.ticks.iter().map(|t| t.distance_m)),
        0.2,
    ) * 1.05
}

/// (hand stop, hand-over) points on a distance curve, in chart coordinates.
type EventPoints = (Option<(f64, f64)>, Option<(f64, f64)>);

/// Where the hand stop and the hand-over of `run` (from its metrics) lie on its distance
/// curve, with time divided by `scale_t`.
fn event_points(run: &RunResult, scale_t: f64) -> EventPoints {
    let at = |t: f64| {
        let i = nearest_tick(&run.ticks, t);
        (t / scale_t, run.ticks[i].distance_m)
    };
    let stop = run.metrics.hand_stop_time_s;
    (
        stop.is_finite().then(|| at(stop)),
        run.metrics.hand_over_time_s.map(at),
    )
}

/// Marks the events on a distance curve: a hollow triangle of `size_px` at the hand stop, a
/// filled circle of `size_px − 2` at the hand-over.
fn draw_event_markers<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    (stop, hand_over): EventPoints,
    color: RGBColor,
    size_px: i32,
) -> Result<(), String> {
    if let Some(p) = stop {
        draw_one(
            chart,
            TriangleMarker::new(p, size_px, color.stroke_width(2)),
        )?;
    }
    if let Some(p) = hand_over {
        draw_one(chart, Circle::new(p, size_px - 2, color.filled()))?;
    }
    Ok(())
}

/// The dashed R_H line across a distance chart, from 0 to `x_max`.
fn draw_stop_distance<'c, 'a, DB: DrawingBackend>(
    chart: &'c mut Chart2d<'a, DB>,
    rh: f64,
    x_max: f64,
) -> Result<&'c mut SeriesAnno<'a, DB>, String> {
    chart
        .draw_series(DashedLineSeries::new(
            vec![(0.0, rh), (x_max, rh)],
            8,
            5,
            palette::REFERENCE.stroke_width(1),
        ))
        .map_err(draw_err)
}

/// Which figure of the runs a [`RunsPicture`] draws.
#[derive(Clone, Copy)]
enum RunsFigure {
    /// Fig. 9(b).
    DistanceVsTime,
    /// Fig. 9(c).
    DistanceVsNormalisedTime,
    /// Fig. 9(d).
    Paths,
    /// Fig. 9(e).
    HandOverPositions,
}

/// A figure drawn from the workspace and the runs.
struct RunsPicture<'a> {
    figure: RunsFigure,
    workspace: &'a Workspace,
    runs: &'a [&'a RunResult],
}

impl Picture for RunsPicture<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        match self.figure {
            RunsFigure::DistanceVsTime => self.distance_vs_time(root),
            RunsFigure::DistanceVsNormalisedTime => self.distance_vs_normalised_time(root),
            RunsFigure::Paths => self.paths(root),
            RunsFigure::HandOverPositions => self.hand_over_positions(root),
        }
    }
}

/// Checks the input and writes `figure` of `runs` into `png` (and `svg`).
fn write_runs_figure(
    figure: RunsFigure,
    workspace: &Workspace,
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_input(png, workspace, runs)?;
    let picture = RunsPicture {
        figure,
        workspace,
        runs,
    };
    write_png_svg(&picture, png, svg, size)
}

/// Builds a chart of `x_max` × `y_max` (from 0) on `area`, with margins scaled to `h`.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    h: u32,
    label_areas: (f64, f64),
    (x_max, y_max): (f64, f64),
) -> Result<Chart2d<'a, DB>, String> {
    ChartBuilder::on(area)
        .margin(font_size_px(h, 14.0) as i32)
        .x_label_area_size(font_size_px(h, label_areas.0) as i32)
        .y_label_area_size(font_size_px(h, label_areas.1) as i32)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(draw_err)
}

impl RunsPicture<'_> {
    /// Fig. 9(b): one distance curve per run against time.
    fn distance_vs_time<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Fig. 9(b): tool–hand distance, original speed (1.0 T)",
            22.0,
        )?;
        let t_max = max_of(
            self.runs.iter().flat_map(|r| r.ticks.iter().map(|t| t.t_s)),
            1.0,
        );
        let d_max = distance_axis_max(self.runs);
        let mut chart = build_chart(&area, h, (44.0, 60.0), (t_max, d_max))?;
        mesh(
            &mut chart,
            ("time t (s)", "distance tool–hand (m)"),
            font_size_px(h, 14.0),
            font_size_px(h, 16.0),
        )
        .draw()
        .map_err(draw_err)?;
        let rh = self.workspace.hand_stop_distance_m;
        draw_stop_distance(&mut chart, rh, t_max)?
            .label(format!("R_H = {rh:.2} m"))
            .legend(legend_line(palette::REFERENCE, 20));
        for run in self.runs {
            let c = palette::test_color(run.test_index);
            chart
                .draw_series(LineSeries::new(
                    run.ticks.iter().map(|t| (t.t_s, t.distance_m)),
                    c.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(format!("test {}", run.test_index))
                .legend(legend_line(c.stroke_width(2), 20));
            draw_event_markers(&mut chart, event_points(run, 1.0), c, 7)?;
        }
        legend_entry(&mut chart, "hand stops", |(x, y)| {
            TriangleMarker::new((x + 10, y), 6, BLACK.stroke_width(2))
        })?;
        legend_entry(&mut chart, "hand-over", |(x, y)| {
            Circle::new((x + 10, y), 4, BLACK.filled())
        })?;
        draw_legend(
            &mut chart,
            font_size_px(h, 14.0),
            SeriesLabelPosition::UpperRight,
        )?;
        Ok(self.runs.len())
    }
}

/// Writes Fig. 9(b): tool–hand distance against time at the original speed, one curve per
/// test. Returns the number of curves.
///
/// # Errors
/// [`ReportError`] naming `png`/`svg` when there is no original-speed run or drawing fails.
pub fn fig9b_distance_vs_time(
    workspace: &Workspace,
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_input(png, workspace, runs)?;
    let mut original: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| is_original_speed(r))
        .collect();
    original.sort_by_key(|r| r.test_index);
    if original.is_empty() {
        return Err(ReportError::invalid(
            png,
            "no run at the original speed (factor 1.0)",
        ));
    }
    write_runs_figure(
        RunsFigure::DistanceVsTime,
        workspace,
        &original,
        png,
        svg,
        size,
    )
}

fn grid_for(n: usize) -> (usize, usize) {
    match n {
        0 | 1 => (1, 1),
        2 => (1, 2),
        3 | 4 => (2, 2),
        n => (n.div_ceil(3), 3),
    }
}

impl RunsPicture<'_> {
    /// One test's panel: a curve per speed, the events, the waiting bars. Returns the
    /// number of curves.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        test: usize,
        (tn_max, d_max): (f64, f64),
        ph: u32,
    ) -> Result<usize, String> {
        let titled = panel
            .titled(
                &format!("test {test}"),
                font(font_size_px(ph, 26.0)).color(&palette::test_color(test)),
            )
            .map_err(draw_err)?;
        let mut chart = build_chart(&titled, ph, (56.0, 70.0), (tn_max, d_max))?;
        mesh(
            &mut chart,
            ("normalised time t/T (–)", "distance (m)"),
            font_size_px(ph, 18.0),
            font_size_px(ph, 20.0),
        )
        .draw()
        .map_err(draw_err)?;
        let rh = self.workspace.hand_stop_distance_m;
        draw_stop_distance(&mut chart, rh, tn_max)?;
        let runs = runs_of(self.runs, test);
        for (rank, run) in runs.iter().enumerate() {
            let c = palette::speed_shade(run.test_index, run.speed_factor);
            let tt = reach_duration_s(run);
            let wait = match run.metrics.waiting_time_t {
                Some(w) => format!("waits {w:.2} T"),
                None => "no hand-over".to_string(),
            };
            chart
                .draw_series(LineSeries::new(
                    run.ticks.iter().map(|t| (t.t_s / tt, t.distance_m)),
                    c.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(format!("{:.1} T: {wait}", run.speed_factor))
                .legend(legend_line(c.stroke_width(3), 16));
            let events = event_points(run, tt);
            if let (Some(s), Some(o)) = events {
                // The waiting interval, stop → hand-over, as a bar under the R_H line
                // (one lane per speed, fastest on top).
                let y = rh * (0.86 - 0.18 * rank as f64);
                draw_one(
                    &mut chart,
                    PathElement::new(vec![(s.0, y), (o.0, y)], c.stroke_width(2)),
                )?;
            }
            draw_event_markers(&mut chart, events, c, 6)?;
        }
        draw_legend(
            &mut chart,
            font_size_px(ph, 17.0),
            SeriesLabelPosition::UpperRight,
        )?;
        Ok(runs.len())
    }
}

impl RunsPicture<'_> {
    /// Fig. 9(c): one panel per test ([`Self::draw_panel`]).
    fn distance_vs_normalised_time<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Fig. 9(c): tool–hand distance against normalised time t/T, five speeds",
            22.0,
        )?;
        let tests = tests_in(self.runs);
        let panels = area.split_evenly(grid_for(tests.len()));
        let tn_max = max_of(
            self.runs.iter().flat_map(|r| {
                let tt = reach_duration_s(r);
                r.ticks.iter().map(move |t| t.t_s / tt)
            }),
            1.0,
        );
        let d_max = distance_axis_max(self.runs);
        let ph = panels.first().map_or(h, |p| p.dim_in_pixel().1).max(200);
        let mut series = 0;
        for (test, panel) in tests.iter().zip(panels.iter()) {
            series += self.draw_panel(panel, *test, (tn_max, d_max), ph)?;
        }
        Ok(series)
    }
}

/// Writes Fig. 9(c): distance against t/T for every speed, one panel per test; the hand
/// stop (▲) and hand-over (●) are marked and the waiting time is in the legend. Returns the
/// number of curves.
///
/// # Errors
/// [`ReportError`] naming the file when `runs` is empty or drawing fails.
pub fn fig9c_distance_vs_normalised_time(
    workspace: &Workspace,
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    write_runs_figure(
        RunsFigure::DistanceVsNormalisedTime,
        workspace,
        runs,
        png,
        svg,
        size,
    )
}

/// Which two world axes a 2-D view shows.
#[derive(Clone, Copy)]
enum View {
    /// Top: x right, y up.
    TopXY,
    /// Side: x right, z up.
    SideXZ,
    /// From the operator (looking along −x): y right, z up.
    OperatorYZ,
}

impl View {
    fn project(self, p: [f64; 3]) -> (f64, f64) {
        match self {
            View::TopXY => (p[0], p[1]),
            View::SideXZ => (p[0], p[2]),
            View::OperatorYZ => (p[1], p[2]),
        }
    }
    fn labels(self) -> (&'static str, &'static str) {
        match self {
            View::TopXY => ("x (m), towards the person →", "y (m)"),
            View::SideXZ => ("x (m), towards the person →", "z (m)"),
            View::OperatorYZ => ("y (m), operator's right →", "z (m)"),
        }
    }
}

/// Draws a sphere of the workspace in a view: a translucent disc with an outline.
fn draw_disc<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    center: (f64, f64),
    radius_m: f64,
    color: RGBColor,
    (fill, line): (f64, f64),
) -> Result<(), String> {
    let pts = circle_points(center.0, center.1, radius_m, 96);
    draw_one(chart, Polygon::new(pts.clone(), color.mix(fill).filled()))?;
    draw_one(
        chart,
        PathElement::new(pts, color.mix(line).stroke_width(1)),
    )
}

/// Draws the volumes of `workspace` (V_OS, each V_MP with its own radius) in a view.
fn draw_volumes<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    workspace: &Workspace,
    view: View,
) -> Result<(), String> {
    let os = &workspace.operational_sphere;
    draw_disc(
        chart,
        view.project(xyz(&os.center_m)),
        os.radius_m,
        palette::OS_SPHERE,
        (0.10, 1.0),
    )?;
    for (i, mp) in workspace.meeting_spheres.iter().enumerate() {
        let c = palette::test_color(i + 1);
        let (mx, my) = view.project(xyz(&mp.center_m));
        draw_disc(chart, (mx, my), mp.radius_m, c, (0.08, 0.7))?;
        // Number each circle on its rim, at a different angle per sphere, so that spheres
        // that coincide in this view stay tellable apart.
        let a = std::f64::consts::FRAC_PI_4 + i as f64 * std::f64::consts::FRAC_PI_2;
        let r = mp.radius_m * 1.1;
        draw_one(
            chart,
            Text::new(
                format!("{}", i + 1),
                (mx + r * a.cos(), my + r * a.sin()),
                font(13.0).color(&c),
            ),
        )?;
    }
    Ok(())
}

/// Builds an equal-aspect chart on `panel` covering `bounds` in `view`.
fn view_chart<'a, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    caption: &str,
    bounds: ((f64, f64), (f64, f64)),
    view: View,
    h: u32,
) -> Result<Chart2d<'a, DB>, String> {
    let margin = font_size_px(h, 12.0) as u32;
    let (xl, yl) = (font_size_px(h, 46.0) as u32, font_size_px(h, 56.0) as u32);
    let panel = panel
        .titled(caption, font(font_size_px(h, 17.0)))
        .map_err(draw_err)?;
    let (w, ph) = panel.dim_in_pixel();
    let plot = (
        w.saturating_sub(2 * margin + yl),
        ph.saturating_sub(2 * margin + xl),
    );
    let ((x0, x1), (y0, y1)) = equal_aspect(bounds.0, bounds.1, plot);
    let mut chart = ChartBuilder::on(&panel)
        .margin(margin)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    let tidy = |v: &f64| {
        let v = if v.abs() < 1e-9 { 0.0 } else { *v };
        format!("{v:.1}")
    };
    mesh(
        &mut chart,
        view.labels(),
        font_size_px(h, 13.0),
        font_size_px(h, 14.0),
    )
    .x_label_formatter(&tidy)
    .y_label_formatter(&tidy)
    .draw()
    .map_err(draw_err)?;
    // `panel` is a temporary area sharing the backend; the chart keeps its own copy.
    Ok(chart)
}

/// Bounds of the volumes and of the given points in a view, with a margin.
fn view_bounds(
    workspace: &Workspace,
    view: View,
    pts: impl Iterator<Item = [f64; 3]>,
) -> ((f64, f64), (f64, f64)) {
    let mut b = Bounds2::new();
    for s in spheres(workspace) {
        b.add(view.project(xyz(&s.center_m)), s.radius_m);
    }
    for p in pts {
        b.add(view.project(p), 0.0);
    }
    b.with_margin(0.05)
}

impl RunsPicture<'_> {
    /// One view's panel: the volumes, the robot base, every run's hand and tool path.
    /// Returns the number of paths drawn.
    fn draw_view<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        view: View,
        caption: &str,
        h: u32,
    ) -> Result<usize, String> {
        let pts = self.runs.iter().flat_map(|r| {
            r.ticks
                .iter()
                .flat_map(|t| [xyz(&t.hand_true_in_world), xyz(&t.tool_in_world)])
        });
        let bounds = view_bounds(self.workspace, view, pts.chain(std::iter::once([0.0; 3])));
        let mut chart = view_chart(panel, caption, bounds, view, h)?;
        draw_volumes(&mut chart, self.workspace, view)?;
        // The base of the robot (origin of F_R).
        draw_one(&mut chart, Cross::new((0.0, 0.0), 6, BLACK.stroke_width(2)))?;
        let mut labelled = std::collections::BTreeSet::new();
        for run in self.runs {
            let c = palette::speed_shade(run.test_index, run.speed_factor);
            let path = |f: fn(&handover_core::TickRecord) -> [f64; 3]| -> Vec<(f64, f64)> {
                run.ticks.iter().map(|t| view.project(f(t))).collect()
            };
            let hand = path(|t| xyz(&t.hand_true_in_world));
            let tool = path(|t| xyz(&t.tool_in_world));
            chart
                .draw_series(DashedLineSeries::new(hand, 7, 5, c.stroke_width(2)))
                .map_err(draw_err)?;
            let s = chart
                .draw_series(LineSeries::new(tool, c.stroke_width(2)))
                .map_err(draw_err)?;
            if labelled.insert(run.test_index) {
                let tc = palette::test_color(run.test_index);
                s.label(format!(
                    "test {} (V_MP {})",
                    run.test_index, run.meeting_point
                ))
                .legend(legend_line(tc.stroke_width(3), 18));
            }
        }
        legend_entry(&mut chart, "V_OS (grey), + robot base", |(x, y)| {
            Circle::new((x + 9, y), 5, palette::OS_SPHERE.filled())
        })?;
        draw_legend(
            &mut chart,
            font_size_px(h, 12.0),
            SeriesLabelPosition::LowerRight,
        )?;
        Ok(2 * self.runs.len())
    }
}

impl RunsPicture<'_> {
    /// Fig. 9(d): the top and side views ([`Self::draw_view`]).
    fn paths<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Fig. 9(d): paths of the hand (dashed) and the tool (solid), all tests and speeds",
            20.0,
        )?;
        let panels = area.split_evenly((1, 2));
        let top = self.draw_view(&panels[0], View::TopXY, "top view (x–y plane of F_R)", h)?;
        let side = self.draw_view(&panels[1], View::SideXZ, "side view (x–z plane of F_R)", h)?;
        Ok((top + side) / 2)
    }
}

/// Writes Fig. 9(d): hand and tool paths for each test and speed in the top (x–y) and side
/// (x–z) views of F_R, with V_OS and the V_MP circles. Returns the number of paths per view
/// (2 × runs: hand and tool).
///
/// # Errors
/// [`ReportError`] naming the file when `runs` is empty or drawing fails.
pub fn fig9d_paths(
    workspace: &Workspace,
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    write_runs_figure(RunsFigure::Paths, workspace, runs, png, svg, size)
}

impl RunsPicture<'_> {
    /// Fig. 9(e): hand and tool at each hand-over, seen by the operator.
    fn hand_over_positions<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Fig. 9(e): hand (●) and tool (■) at the hand-over, seen by the operator",
            20.0,
        )?;
        let view = View::OperatorYZ;
        // Hand and tool at the hand-over, as the metrics recorded them.
        let points: Vec<(&RunResult, [f64; 3], [f64; 3])> = self
            .runs
            .iter()
            .filter_map(|r| Some((*r, r.metrics.hand_over_hand_m?, r.metrics.hand_over_tool_m?)))
            .collect();
        let bounds = view_bounds(
            self.workspace,
            view,
            points.iter().flat_map(|(_, a, b)| [*a, *b]),
        );
        let mut chart = view_chart(
            &area,
            "looking along −x from the person's side (y–z plane of F_R)",
            bounds,
            view,
            h,
        )?;
        draw_volumes(&mut chart, self.workspace, view)?;
        let mut labelled = std::collections::BTreeSet::new();
        for (run, hand, tool) in &points {
            let c = palette::speed_shade(run.test_index, run.speed_factor);
            let (hp, tp) = (view.project(*hand), view.project(*tool));
            draw_one(
                &mut chart,
                PathElement::new(vec![hp, tp], c.mix(0.5).stroke_width(1)),
            )?;
            draw_one(
                &mut chart,
                EmptyElement::at(tp) + Rectangle::new([(-5, -5), (5, 5)], c.filled()),
            )?;
            let s = chart
                .draw_series(std::iter::once(
                    EmptyElement::at(hp) + Circle::new((0, 0), 6, c.filled()),
                ))
                .map_err(draw_err)?;
            if labelled.insert(run.test_index) {
                let tc = palette::test_color(run.test_index);
                s.label(format!("test {}", run.test_index))
                    .legend(move |(x, y)| Circle::new((x + 9, y), 5, tc.filled()));
            }
        }
        legend_entry(&mut chart, "hand", |(x, y)| {
            Circle::new((x + 9, y), 5, BLACK.filled())
        })?;
        legend_entry(&mut chart, "tool", |(x, y)| {
            Rectangle::new([(x + 4, y - 5), (x + 14, y + 5)], BLACK.filled())
        })?;
        if points.is_empty() {
            let p = view.project(xyz(&self.workspace.operational_sphere.center_m));
            draw_one(
                &mut chart,
                Text::new("no hand-over in these runs", p, font(font_size_px(h, 18.0))),
            )?;
        }
        draw_legend(
            &mut chart,
            font_size_px(h, 13.0),
            SeriesLabelPosition::UpperRight,
        )?;
        Ok(2 * points.len())
    }
}

/// Writes Fig. 9(e): hand and tool positions at the hand-over instant, seen by the operator
/// (horizontal: y, which is the operator's right when facing −x; vertical: z). Returns the
/// number of markers drawn (2 per run with a hand-over).
///
/// # Errors
/// [`ReportError`] naming the file when `runs` is empty or drawing fails.
pub fn fig9e_hand_over_positions(
    workspace: &Workspace,
    runs: &[&RunResult],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    write_runs_figure(
        RunsFigure::HandOverPositions,
        workspace,
        runs,
        png,
        svg,
        size,
    )
}

struct Timing<'r> {
    rows: &'r [TimingRow],
}

/// The time axis of the timing figure (ms, log scale).
const TIMING_RANGE_MS: (f64, f64) = (1e-4, 100.0);

/// The timing chart: log-scale milliseconds across, one row per stage.
type TimingChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<
        plotters::coord::combinators::LogCoord<f64>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Draws one stage at row `y` (from the bottom): its name, the paper's bar and ours (median
/// bar, p99 line, max cross). Returns 1 when our numbers were drawn, else 0.
fn draw_timing_row<DB: DrawingBackend>(
    chart: &mut TimingChart<'_, DB>,
    row: &TimingRow,
    y: f64,
    h: u32,
) -> Result<usize, String> {
    let (lo, hi) = TIMING_RANGE_MS;
    let clamp = |v: f64| v.clamp(lo, hi);
    let small = font(font_size_px(h, 12.0));
    let stage = Text::new(
        row.stage.clone(),
        (lo * 1.15, y + 0.93),
        font(font_size_px(h, 14.0)),
    );
    draw_one(chart, stage)?;
    match row.paper_ms {
        None => draw_one(
            chart,
            Text::new(
                "paper: no figure for this stage",
                (lo * 1.15, y + 0.62),
                small.clone().color(&palette::PAPER),
            ),
        )?,
        Some(p) => {
            draw_one(
                chart,
                Rectangle::new(
                    [(lo, y + 0.45), (clamp(p), y + 0.68)],
                    palette::PAPER.mix(0.8).filled(),
                ),
            )?;
            draw_one(
                chart,
                Text::new(
                    format!("paper: {}", row.paper_text),
                    (clamp(p) * 1.15, y + 0.62),
                    small.clone(),
                ),
            )?;
        }
    }
    let med = row.ours_median_us / 1000.0;
    if !med.is_finite() {
        return Ok(0);
    }
    let (p99, max) = (row.ours_p99_us / 1000.0, row.ours_max_us / 1000.0);
    let mid = y + 0.235;
    draw_one(
        chart,
        Rectangle::new(
            [(lo, y + 0.12), (clamp(med), y + 0.35)],
            palette::OURS.filled(),
        ),
    )?;
    draw_one(
        chart,
        PathElement::new(
            vec![(clamp(med), mid), (clamp(p99), mid)],
            BLACK.stroke_width(1),
        ),
    )?;
    draw_one(
        chart,
        Cross::new((clamp(max), mid), 4, BLACK.stroke_width(1)),
    )?;
    draw_one(
        chart,
        Text::new(
            format!(
                "ours: median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
                row.ours_median_us, row.ours_p99_us, row.ours_max_us
            ),
            (clamp(max.max(p99)) * 1.25, y + 0.30),
            small,
        ),
    )?;
    Ok(1)
}

impl Picture for Timing<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let (area, h) = titled(
            root,
            "Processing time per tick: the paper's Table 2 (grey) and ours (orange)",
            20.0,
        )?;
        let n = self.rows.len().max(1);
        let (lo, hi) = TIMING_RANGE_MS;
        let mut chart = ChartBuilder::on(&area)
            .margin(font_size_px(h, 14.0) as i32)
            .x_label_area_size(font_size_px(h, 46.0) as i32)
            .y_label_area_size(4)
            .build_cartesian_2d((lo..hi).log_scale(), 0.0..n as f64)
            .map_err(draw_err)?;
        mesh(
            &mut chart,
            ("time per tick (ms, log scale)", ""),
            font_size_px(h, 14.0),
            font_size_px(h, 16.0),
        )
        .y_labels(0)
        .disable_y_mesh()
        .x_label_formatter(&|v| {
            if *v >= 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v}")
            }
        })
        .draw()
        .map_err(draw_err)?;
        let budget = 1000.0 / f64::from(handover_core::TICK_RATE_HZ);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(budget, 0.0), (budget, n as f64)],
                8,
                5,
                palette::REFERENCE.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label(format!("tick period {budget:.1} ms (30 Hz)"))
            .legend(legend_line(palette::REFERENCE.stroke_width(2), 20));
        let mut series = 0;
        for (i, row) in self.rows.iter().enumerate() {
            // Rows from the top.
            series += draw_timing_row(&mut chart, row, (n - 1 - i) as f64, h)?;
        }
        legend_entry(
            &mut chart,
            "ours: median bar, p99 line, max ×",
            |(x, y)| Rectangle::new([(x, y - 4), (x + 18, y + 4)], palette::OURS.filled()),
        )?;
        legend_entry(&mut chart, "paper (Table 2)", |(x, y)| {
            Rectangle::new([(x, y - 4), (x + 18, y + 4)], palette::PAPER.filled())
        })?;
        draw_legend(
            &mut chart,
            font_size_px(h, 13.0),
            SeriesLabelPosition::LowerRight,
        )?;
        Ok(series)
    }
}

/// Writes the timing figure: our per-stage median / p99 / max next to the paper's Table 2.
/// Returns the number of stages with our numbers.
///
/// # Errors
/// [`ReportError`] naming the file when there are no rows or drawing fails.
pub fn timing_figure(
    rows: &[TimingRow],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    if rows.is_empty() {
        return Err(ReportError::invalid(png, "no timing rows"));
    }
    write_png_svg(&Timing { rows }, png, svg, size)
}
