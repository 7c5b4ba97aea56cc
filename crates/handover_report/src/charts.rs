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
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::ReportError;
use crate::draw::{
    Bounds2, Chart2d, Picture, circle_points, draw_err, draw_legend, draw_one, equal_aspect, font,
    font_size_px, legend_entry, legend_line, mesh, titled, write_png_svg,
};
use crate::palette;
use crate::runs::{
    TestKey, check_input, is_original_speed, nearest_tick, reach_duration_s, runs_of,
    speeds_phrase, spheres, tests_in, xyz,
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
/// curve: each at its nearest tick, at `((t_tick − onset_s) / scale_t, d_tick)`.
fn event_points(run: &RunResult, onset_s: f64, scale_t: f64) -> EventPoints {
    let at = |t: f64| {
        let tick = &run.ticks[nearest_tick(&run.ticks, t)];
        ((tick.t_s - onset_s) / scale_t, tick.distance_m)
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

/// The dashed R_H line across a distance chart, from `x_min` to `x_max`.
fn draw_stop_distance<'c, 'a, DB: DrawingBackend>(
    chart: &'c mut Chart2d<'a, DB>,
    x_min: f64,
    rh: f64,
    x_max: f64,
) -> Result<&'c mut SeriesAnno<'a, DB>, String> {
    chart
        .draw_series(DashedLineSeries::new(
            vec![(x_min, rh), (x_max, rh)],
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

/// Builds a chart of `x_range` × `0..y_max` on `area`, with margins scaled to `h`.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    h: u32,
    label_areas: (f64, f64),
    (x_range, y_max): (std::ops::Range<f64>, f64),
) -> Result<Chart2d<'a, DB>, String> {
    ChartBuilder::on(area)
        .margin(font_size_px(h, 14.0) as i32)
        .x_label_area_size(font_size_px(h, label_areas.0) as i32)
        .y_label_area_size(font_size_px(h, label_areas.1) as i32)
        .build_cartesian_2d(x_range, 0.0..y_max)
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
        let mut chart = build_chart(&area, h, (44.0, 60.0), (0.0..t_max, d_max))?;
        mesh(
            &mut chart,
            ("time t (s)", "distance tool–hand (m)"),
            font_size_px(h, 14.0),
            font_size_px(h, 16.0),
        )
        .draw()
        .map_err(draw_err)?;
        let rh = self.workspace.hand_stop_distance_m;
        draw_stop_distance(&mut chart, 0.0, rh, t_max)?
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
                .label(TestKey::of(run).title())
                .legend(legend_line(c.stroke_width(2), 20));
            draw_event_markers(&mut chart, event_points(run, 0.0, 1.0), c, 7)?;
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

/// One curve of Fig. 9(c) exactly as drawn: a run's tool–hand distance against the
/// normalised time `t/T = (t − t_onset) / T`, where `T` is the run's reach duration
/// (`metrics.reach_duration_s`) and `t_onset = metrics.hand_stop_time_s − T` the reach
/// onset, so the onset is at `t/T = 0` and the hand stops at `t/T = 1` (the lead time before
/// the onset is at negative `t/T`).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalisedCurve {
    /// The run's name (`<test>_x<factor>`).
    pub run: String,
    /// The speed factor on T.
    pub speed_factor: f64,
    /// Reach onset on the run's clock (s): `hand_stop_time_s − T`.
    pub onset_s: f64,
    /// T (s).
    pub reach_duration_s: f64,
    /// `(t/T, distance (m))` at every tick.
    pub points: Vec<(f64, f64)>,
    /// The hand-stop marker (▲): the tick nearest `metrics.hand_stop_time_s`, as
    /// `(t/T, distance (m))`; `None` when the stop time is not finite.
    pub hand_stop: Option<(f64, f64)>,
    /// The hand-over marker (●): the tick nearest `metrics.hand_over_time_s`, same units;
    /// `None` without a hand-over.
    pub hand_over: Option<(f64, f64)>,
    /// The waiting bar under the R_H line: `(from, to, height)`, from the hand-stop marker's
    /// `t/T` to the hand-over marker's, at `height` (m); `None` without both markers. Its
    /// length is the waiting time in T (`metrics.waiting_time_t`) to within a tick.
    pub waiting_bar: Option<(f64, f64, f64)>,
    /// The legend label: `"<factor> T: waits <w> T"` or `"<factor> T: no hand-over"`.
    pub label: String,
}

/// One panel of Fig. 9(c): the curves of one test, slowest-first order of the speed factor.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalisedPanel {
    /// The test's name (the panel's key: two tests at one meeting point get two panels).
    pub test: String,
    /// The test's 1-based index within its set (its colour).
    pub test_index: usize,
    /// The panel title.
    pub title: String,
    /// One curve per run of the test, by ascending speed factor.
    pub curves: Vec<NormalisedCurve>,
}

/// The data of Fig. 9(c) as [`fig9c_distance_vs_normalised_time`] draws it: one panel per
/// test (keyed by the test's name, ordered by its index), one curve per run, with the
/// hand-stop and hand-over markers and the waiting bars. `hand_stop_distance_m` (R_H) places
/// the bars: lane `k` of `n` runs at `R_H · (0.86 − 0.72 k / n)`, fastest on top.
pub fn fig9c_panels(runs: &[&RunResult], hand_stop_distance_m: f64) -> Vec<NormalisedPanel> {
    tests_in(runs)
        .into_iter()
        .map(|test| {
            let of = runs_of(runs, &test);
            let n = of.len().max(1) as f64;
            let curves = of
                .iter()
                .enumerate()
                .map(|(rank, run)| {
                    normalised_curve(run, hand_stop_distance_m * (0.86 - 0.72 * rank as f64 / n))
                })
                .collect();
            NormalisedPanel {
                title: test.title(),
                test: test.name,
                test_index: test.index,
                curves,
            }
        })
        .collect()
}

/// The curve of one run ([`NormalisedCurve`]), its waiting bar at `bar_height_m`.
fn normalised_curve(run: &RunResult, bar_height_m: f64) -> NormalisedCurve {
    let tt = reach_duration_s(run);
    let onset_s = run.metrics.hand_stop_time_s - run.metrics.reach_duration_s;
    let onset_s = if onset_s.is_finite() { onset_s } else { 0.0 };
    let (hand_stop, hand_over) = event_points(run, onset_s, tt);
    let wait = match run.metrics.waiting_time_t {
        Some(w) => format!("waits {w:.2} T"),
        None => "no hand-over".to_string(),
    };
    NormalisedCurve {
        run: run.name.clone(),
        speed_factor: run.speed_factor,
        onset_s,
        reach_duration_s: run.metrics.reach_duration_s,
        points: run
            .ticks
            .iter()
            .map(|t| ((t.t_s - onset_s) / tt, t.distance_m))
            .collect(),
        hand_stop,
        hand_over,
        waiting_bar: match (hand_stop, hand_over) {
            (Some(s), Some(o)) => Some((s.0, o.0, bar_height_m)),
            _ => None,
        },
        label: format!("{:.1} T: {wait}", run.speed_factor),
    }
}

/// The title of Fig. 9(c), counting the speeds of `runs` ("five speeds" only for five).
pub(crate) fn fig9c_title(runs: &[&RunResult]) -> String {
    format!(
        "Fig. 9(c): tool–hand distance against normalised time t/T, {}",
        speeds_phrase(runs)
    )
}

/// The legend label of the waiting bars.
pub(crate) const WAITING_BAR_LABEL: &str = "bar under R_H: waiting (hand stop → hand-over)";

/// A waiting bar from `(x0, y)` to `(x1, y)`: a thick line with end ticks.
fn waiting_bar_path(x0: f64, x1: f64, y: f64, tick: f64) -> Vec<(f64, f64)> {
    vec![
        (x0, y + tick),
        (x0, y - tick),
        (x0, y),
        (x1, y),
        (x1, y + tick),
        (x1, y - tick),
    ]
}

impl RunsPicture<'_> {
    /// One test's panel: a curve per speed, the events, the waiting bars. Returns the
    /// number of curves.
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &NormalisedPanel,
        (tn_range, d_max): (std::ops::Range<f64>, f64),
        ph: u32,
    ) -> Result<usize, String> {
        let titled = area
            .titled(
                &panel.title,
                font(font_size_px(ph, 26.0)).color(&palette::test_color(panel.test_index)),
            )
            .map_err(draw_err)?;
        let (x0, x1) = (tn_range.start, tn_range.end);
        let mut chart = build_chart(&titled, ph, (56.0, 70.0), (tn_range, d_max))?;
        mesh(
            &mut chart,
            (
                "normalised time t/T (–): 0 reach onset, 1 hand stop",
                "distance (m)",
            ),
            font_size_px(ph, 18.0),
            font_size_px(ph, 20.0),
        )
        .draw()
        .map_err(draw_err)?;
        // The reach onset and the hand stop, t/T = 0 and 1.
        for x in [0.0, 1.0] {
            draw_one(
                &mut chart,
                PathElement::new(
                    vec![(x, 0.0), (x, d_max)],
                    palette::REFERENCE.mix(0.35).stroke_width(1),
                ),
            )?;
        }
        let rh = self.workspace.hand_stop_distance_m;
        draw_stop_distance(&mut chart, x0, rh, x1)?;
        // The spacing of the bars' lanes (m), for the height of their end ticks.
        let lane_m = 0.72 * rh / panel.curves.len().max(1) as f64;
        for curve in &panel.curves {
            let c = palette::speed_shade(panel.test_index, curve.speed_factor);
            chart
                .draw_series(LineSeries::new(
                    curve.points.iter().copied(),
                    c.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(curve.label.clone())
                .legend(legend_line(c.stroke_width(3), 16));
            if let Some((from, to, y)) = curve.waiting_bar {
                draw_one(
                    &mut chart,
                    PathElement::new(
                        waiting_bar_path(from, to, y, 0.2 * lane_m),
                        c.stroke_width(2),
                    ),
                )?;
            }
            draw_event_markers(&mut chart, (curve.hand_stop, curve.hand_over), c, 6)?;
        }
        legend_entry(&mut chart, WAITING_BAR_LABEL, |(x, y)| {
            PathElement::new(
                vec![
                    (x, y - 3),
                    (x, y + 3),
                    (x, y),
                    (x + 16, y),
                    (x + 16, y - 3),
                    (x + 16, y + 3),
                ],
                BLACK.stroke_width(3),
            )
        })?;
        draw_legend(
            &mut chart,
            font_size_px(ph, 17.0),
            SeriesLabelPosition::UpperRight,
        )?;
        Ok(panel.curves.len())
    }
}

impl RunsPicture<'_> {
    /// Fig. 9(c): one panel per test ([`Self::draw_panel`]).
    fn distance_vs_normalised_time<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<usize, String> {
        let (area, h) = titled(root, &fig9c_title(self.runs), 22.0)?;
        let data = fig9c_panels(self.runs, self.workspace.hand_stop_distance_m);
        let panels = area.split_evenly(grid_for(data.len()));
        let xs = || {
            data.iter()
                .flat_map(|p| p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0)))
        };
        let tn_max = max_of(xs(), 1.0);
        let tn_min = -max_of(xs().map(|x| -x), 0.0);
        let d_max = distance_axis_max(self.runs);
        let ph = panels.first().map_or(h, |p| p.dim_in_pixel().1).max(200);
        let mut series = 0;
        for (panel, area) in data.iter().zip(panels.iter()) {
            series += self.draw_panel(area, panel, (tn_min..tn_max, d_max), ph)?;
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum View {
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
    fn name(self) -> &'static str {
        match self {
            View::TopXY => "top view (x–y)",
            View::SideXZ => "side view (x–z)",
            View::OperatorYZ => "operator's view (y–z)",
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
    let circles: Vec<((f64, f64), f64)> = workspace
        .meeting_spheres
        .iter()
        .map(|mp| (view.project(xyz(&mp.center_m)), mp.radius_m))
        .collect();
    // The label boxes in metres, from the chart's scale (px per metre along x).
    let font_px = 13.0;
    let (px0, _) = chart.backend_coord(&(0.0, 0.0));
    let (px1, _) = chart.backend_coord(&(1.0, 0.0));
    let px_per_m = f64::from((px1 - px0).abs().max(1));
    let digits = workspace.meeting_spheres.len().to_string().len() as f64;
    let box_m = (
        (digits * 0.62 * font_px + 4.0) / px_per_m,
        (font_px + 2.0) / px_per_m,
    );
    for (i, (mp, at)) in workspace
        .meeting_spheres
        .iter()
        .zip(place_circle_labels(&circles, box_m))
        .enumerate()
    {
        let c = palette::test_color(i + 1);
        let (mx, my) = view.project(xyz(&mp.center_m));
        draw_disc(chart, (mx, my), mp.radius_m, c, (0.08, 0.7))?;
        draw_one(
            chart,
            Text::new(
                format!("{}", i + 1),
                at,
                font(font_px)
                    .color(&c)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ),
        )?;
    }
    Ok(())
}

/// Where to put the number label of each circle `(center, radius)` (m) of a view so that no
/// two label boxes of `box_m` (width, height, m) overlap: label `i` tries points just outside
/// its rim, from the angle 45° + i · 90° round in steps of 22.5°, then farther out, and takes
/// the first whose box meets no box placed before (the first candidate if none is free).
/// Returns the label centres.
pub(crate) fn place_circle_labels(
    circles: &[((f64, f64), f64)],
    box_m: (f64, f64),
) -> Vec<(f64, f64)> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let overlaps =
        |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < box_m.0 && (a.1 - b.1).abs() < box_m.1;
    let mut placed: Vec<(f64, f64)> = Vec::with_capacity(circles.len());
    for (i, &(c, r)) in circles.iter().enumerate() {
        let start = FRAC_PI_4 + i as f64 * FRAC_PI_2;
        let candidate = |scale: f64, k: usize| {
            let a = start + k as f64 * PI / 8.0;
            let d = r * scale + 0.5 * box_m.0.max(box_m.1);
            (c.0 + d * a.cos(), c.1 + d * a.sin())
        };
        let free = [1.05, 1.25, 1.5, 1.8]
            .into_iter()
            .flat_map(|scale| (0..16).map(move |k| (scale, k)))
            .map(|(scale, k)| candidate(scale, k))
            .find(|p| placed.iter().all(|q| !overlaps(*p, *q)));
        placed.push(free.unwrap_or_else(|| candidate(1.05, 0)));
    }
    placed
}

/// Builds an equal-aspect chart on `panel` covering `bounds` in `view`.
fn view_chart<'a, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    caption: &str,
    bounds: ((f64, f64), (f64, f64)),
    (view, decimals): (View, usize),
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
        format!("{v:.decimals$}")
    };
    mesh(
        &mut chart,
        view.labels(),
        font_size_px(h, 13.0),
        font_size_px(h, 14.0),
    )
    // Zooms (three decimals) get few labels, so that they do not run into each other.
    .x_labels(if decimals >= 3 { 3 } else { 10 })
    .y_labels(if decimals >= 3 { 5 } else { 10 })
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
        let mut chart = view_chart(panel, caption, bounds, (view, 1), h)?;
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
            if labelled.insert(TestKey::of(run)) {
                let tc = palette::test_color(run.test_index);
                s.label(format!(
                    "{} (V_MP {})",
                    TestKey::of(run).title(),
                    run.meeting_point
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
        // Fonts as in a figure of the same width at 3:2 (the zoom row makes this one taller).
        let h = root.dim_in_pixel().0 * 2 / 3;
        let (area, _) = titled(
            root,
            "Fig. 9(d): paths of the hand (dashed) and the tool (solid), all tests and speeds",
            20.0 * f64::from(h) / f64::from(root.dim_in_pixel().1),
        )?;
        let windows = path_zooms(self.runs);
        let (views, zooms) = area.split_vertically(zoom_split(&area, windows.len()));
        let panels = views.split_evenly((1, 2));
        let top = self.draw_view(&panels[0], View::TopXY, "top view (x–y plane of F_R)", h)?;
        let side = self.draw_view(&panels[1], View::SideXZ, "side view (x–z plane of F_R)", h)?;
        for (panel, zoom) in zoom_panels(&zooms, windows.len()).iter().zip(&windows) {
            self.draw_zoom(panel, zoom, ZoomOf::Paths, h)?;
        }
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
        let h = root.dim_in_pixel().0 * 2 / 3;
        let (area, _) = titled(
            root,
            "Fig. 9(e): hand (●) and tool (■) at the hand-over, seen by the operator",
            20.0 * f64::from(h) / f64::from(root.dim_in_pixel().1),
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
        let windows = hand_over_zooms(self.runs);
        let (main, zooms) = area.split_vertically(zoom_split(&area, windows.len()));
        for (panel, zoom) in zoom_panels(&zooms, windows.len()).iter().zip(&windows) {
            self.draw_zoom(panel, zoom, ZoomOf::HandOver, h)?;
        }
        let mut chart = view_chart(
            &main,
            "looking along −x from the person's side (y–z plane of F_R)",
            bounds,
            (view, 1),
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
            if labelled.insert(TestKey::of(run)) {
                let tc = palette::test_color(run.test_index);
                s.label(TestKey::of(run).title())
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

/// A zoomed window of Fig. 9(d) or 9(e): one test in one view, a square around where its
/// runs differ, so that differences of millimetres are visible.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ZoomWindow {
    /// The test.
    pub(crate) test: TestKey,
    /// The view the window is in.
    pub(crate) view: View,
    /// Centre of the window in the view (m).
    pub(crate) center: (f64, f64),
    /// Half the side of the square window (m).
    pub(crate) half_m: f64,
    /// The difference the window is about (m): Fig. 9(d) the largest distance from a tool
    /// path to the reference speed's, Fig. 9(e) the largest distance between two runs'
    /// hand-over hand positions.
    pub(crate) spread_m: f64,
    /// The two points (world, m) that differ by `spread_m`.
    pub(crate) points: [[f64; 3]; 2],
}

/// Smallest half side of a zoom window (m).
const ZOOM_MIN_HALF_M: f64 = 0.015;

/// The tool path of a run up to its hand-over (or its end), as the findings measure it.
fn tool_path_to_hand_over(run: &RunResult) -> Vec<[f64; 3]> {
    let end = run.metrics.hand_over_time_s.unwrap_or(f64::INFINITY);
    run.ticks
        .iter()
        .filter(|t| t.t_s <= end + 1e-9)
        .map(|t| xyz(&t.tool_in_world))
        .collect()
}

/// The point of segment `a`–`b` nearest to `p` (all m).
fn closest_on_segment(a: [f64; 3], b: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let s = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]]
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A square window in `view` centred between `points`, `half = max(3 · spread, 15 mm)`, so
/// that the spread is at least a sixth of the window's side.
fn zoom_between(test: TestKey, view: View, points: [[f64; 3]; 2], spread_m: f64) -> ZoomWindow {
    let (a, b) = (view.project(points[0]), view.project(points[1]));
    ZoomWindow {
        test,
        view,
        center: ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0),
        half_m: (3.0 * spread_m).max(ZOOM_MIN_HALF_M),
        spread_m,
        points,
    }
}

/// The zoom windows of Fig. 9(d), one per test: around the point where a tool path (up to
/// the hand-over) is farthest from the reference run's (the original speed, else the
/// slowest), in the top or the side view, whichever shows that difference longer.
pub(crate) fn path_zooms(runs: &[&RunResult]) -> Vec<ZoomWindow> {
    tests_in(runs)
        .into_iter()
        .map(|test| {
            let of = runs_of(runs, &test);
            let reference = of
                .iter()
                .copied()
                .find(|r| is_original_speed(r))
                .or_else(|| of.last().copied());
            let ref_path = reference.map(tool_path_to_hand_over).unwrap_or_default();
            let last = ref_path.last().copied().unwrap_or([0.0; 3]);
            let mut best = (0.0, [last, last]);
            for run in &of {
                if reference.is_some_and(|r| std::ptr::eq(*run, r)) {
                    continue;
                }
                for p in tool_path_to_hand_over(run) {
                    let q = if ref_path.len() < 2 {
                        last
                    } else {
                        ref_path
                            .windows(2)
                            .map(|w| closest_on_segment(w[0], w[1], p))
                            .min_by(|x, y| dist3(*x, p).total_cmp(&dist3(*y, p)))
                            .unwrap_or(last)
                    };
                    let d = dist3(p, q);
                    if d > best.0 {
                        best = (d, [p, q]);
                    }
                }
            }
            let (d, [p, q]) = best;
            let len_in = |v: View| {
                let (a, b) = (v.project(p), v.project(q));
                (a.0 - b.0).hypot(a.1 - b.1)
            };
            let view = if len_in(View::SideXZ) > len_in(View::TopXY) {
                View::SideXZ
            } else {
                View::TopXY
            };
            zoom_between(test, view, [p, q], d)
        })
        .collect()
}

/// The zoom windows of Fig. 9(e), one per test with a hand-over: the operator's view around
/// every hand and tool position at the hand-over, with at least 8 mm to spare on each side.
pub(crate) fn hand_over_zooms(runs: &[&RunResult]) -> Vec<ZoomWindow> {
    let view = View::OperatorYZ;
    tests_in(runs)
        .into_iter()
        .filter_map(|test| {
            let pts: Vec<([f64; 3], [f64; 3])> = runs_of(runs, &test)
                .iter()
                .filter_map(|r| Some((r.metrics.hand_over_hand_m?, r.metrics.hand_over_tool_m?)))
                .collect();
            let first = pts.first()?;
            let mut best = (0.0, [first.0, first.0]);
            for (i, a) in pts.iter().enumerate() {
                for b in &pts[i + 1..] {
                    let d = dist3(a.0, b.0);
                    if d > best.0 {
                        best = (d, [a.0, b.0]);
                    }
                }
            }
            let mut b = Bounds2::new();
            for (h, t) in &pts {
                b.add(view.project(*h), 0.0);
                b.add(view.project(*t), 0.0);
            }
            let ((x0, x1), (y0, y1)) = b.with_margin(0.008);
            let mut zoom = zoom_between(test, view, best.1, best.0);
            zoom.center = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            zoom.half_m = zoom.half_m.max((x1 - x0).max(y1 - y0) / 2.0);
            Some(zoom)
        })
        .collect()
}

/// Where to cut `area` above a row of `n` zoom panels (px from the top): the panels are
/// about square (their width plus room for a caption and the axes), at most 45 % of the
/// height.
fn zoom_split<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, n: usize) -> u32 {
    let (w, h) = area.dim_in_pixel();
    if n == 0 {
        return h;
    }
    let cols = n.min(4) as u32;
    let rows = n.div_ceil(4) as u32;
    let want = rows * (w / cols + 40);
    h - want.min(h * 45 / 100)
}

/// Cuts `area` into `n` zoom panels: one row of up to four, more rows when needed.
fn zoom_panels<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    n: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    if n == 0 {
        return Vec::new();
    }
    let cols = n.min(4);
    area.split_evenly((n.div_ceil(cols), cols))
}

/// Clips the segment `a`–`b` to the box `(x0, x1) × (y0, y1)` (Liang–Barsky); `None` when
/// it lies outside.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// The parts of polyline `pts` inside the box (each a polyline).
fn clip_polyline(pts: &[(f64, f64)], window: ((f64, f64), (f64, f64))) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in pts.windows(2) {
        match clip_segment(w[0], w[1], window) {
            Some((a, b)) => {
                let continues = open && a == w[0];
                if !continues {
                    out.push(vec![a]);
                }
                if let Some(last) = out.last_mut() {
                    last.push(b);
                }
                open = b == w[1];
            }
            None => open = false,
        }
    }
    out
}

/// What a zoom panel shows.
#[derive(Clone, Copy)]
enum ZoomOf {
    /// Fig. 9(d): the paths.
    Paths,
    /// Fig. 9(e): the hand-over positions.
    HandOver,
}

impl RunsPicture<'_> {
    /// One zoom panel: the test's paths (or hand-over positions) inside the window.
    fn draw_zoom<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        zoom: &ZoomWindow,
        what: ZoomOf,
        h: u32,
    ) -> Result<(), String> {
        let (cx, cy) = zoom.center;
        let r = zoom.half_m;
        let window = ((cx - r, cx + r), (cy - r, cy + r));
        let caption = format!(
            "zoom: {}, {}, {:.0} mm",
            zoom.test.title(),
            zoom.view
                .name()
                .trim_end_matches(" (x–y)")
                .trim_end_matches(" (x–z)")
                .trim_end_matches(" (y–z)"),
            2e3 * r
        );
        let mut chart = view_chart(panel, &caption, window, (zoom.view, 3), h * 3 / 4)?;
        let (xr, yr) = (chart.x_range(), chart.y_range());
        let visible = ((xr.start, xr.end), (yr.start, yr.end));
        let view = zoom.view;
        for run in runs_of(self.runs, &zoom.test) {
            let c = palette::speed_shade(run.test_index, run.speed_factor);
            match what {
                ZoomOf::Paths => {
                    let path = |f: fn(&handover_core::TickRecord) -> [f64; 3]| -> Vec<(f64, f64)> {
                        run.ticks.iter().map(|t| view.project(f(t))).collect()
                    };
                    for part in clip_polyline(&path(|t| xyz(&t.tool_in_world)), visible) {
                        chart
                            .draw_series(LineSeries::new(part, c.stroke_width(2)))
                            .map_err(draw_err)?;
                    }
                    for part in clip_polyline(&path(|t| xyz(&t.hand_true_in_world)), visible) {
                        chart
                            .draw_series(DashedLineSeries::new(part, 7, 5, c.stroke_width(2)))
                            .map_err(draw_err)?;
                    }
                }
                ZoomOf::HandOver => {
                    let (Some(hand), Some(tool)) =
                        (run.metrics.hand_over_hand_m, run.metrics.hand_over_tool_m)
                    else {
                        continue;
                    };
                    let (hp, tp) = (view.project(hand), view.project(tool));
                    draw_one(
                        &mut chart,
                        EmptyElement::at(tp) + Rectangle::new([(-5, -5), (5, 5)], c.filled()),
                    )?;
                    draw_one(
                        &mut chart,
                        EmptyElement::at(hp) + Circle::new((0, 0), 6, c.filled()),
                    )?;
                }
            }
        }
        Ok(())
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticSpec, synthetic_run};

    fn runs_at(ws: &Workspace, test: usize, factors: &[f64]) -> Vec<RunResult> {
        factors
            .iter()
            .map(|&f| synthetic_run(ws, test, f, &SyntheticSpec::quick()))
            .collect()
    }

    #[test]
    fn fig9c_hand_stop_marker_is_at_t_over_t_one_within_one_tick() {
        let ws = Workspace::default();
        let spec = SyntheticSpec::quick();
        let runs = runs_at(&ws, 1, &[0.6, 1.0, 1.6]);
        let refs: Vec<&RunResult> = runs.iter().collect();
        let panels = fig9c_panels(&refs, ws.hand_stop_distance_m);
        assert_eq!(panels.len(), 1);
        assert_eq!(panels[0].curves.len(), 3);
        for (run, c) in runs.iter().zip(&panels[0].curves) {
            let t = spec.nominal_reach_s * run.speed_factor;
            let tick_in_t = (run.ticks[1].t_s - run.ticks[0].t_s) / t;
            // The synthetic reach starts after `start_delay_s` (the lead) and lasts T.
            assert!(
                (c.onset_s - spec.start_delay_s).abs() < 1e-9,
                "{}",
                c.onset_s
            );
            let (x, d) = c.hand_stop.expect("a hand stop");
            assert!(
                (x - 1.0).abs() <= tick_in_t,
                "{}: hand stop at t/T = {x}",
                c.run
            );
            // The marker sits on the curve, and the curve starts at −lead / T.
            assert!(c.points.contains(&(x, d)));
            assert!((c.points[0].0 + spec.start_delay_s / t).abs() < 1e-9);
            // The bar spans the waiting time in T, from marker to marker, under R_H.
            let (from, to, y) = c.waiting_bar.expect("a hand-over");
            let w = run.metrics.waiting_time_t.unwrap();
            assert!(
                ((to - from) - w).abs() <= 2.0 * tick_in_t,
                "{} vs {w}",
                to - from
            );
            assert_eq!(Some(from), c.hand_stop.map(|p| p.0));
            assert_eq!(Some(to), c.hand_over.map(|p| p.0));
            assert!(y > 0.0 && y < ws.hand_stop_distance_m);
            assert_eq!(
                c.label,
                format!("{:.1} T: waits {w:.2} T", run.speed_factor)
            );
        }
    }

    #[test]
    fn titles_count_the_actual_speeds() {
        let ws = Workspace::default();
        let three = runs_at(&ws, 1, &[0.6, 1.0, 1.6]);
        let five = runs_at(&ws, 1, &[0.6, 0.8, 1.0, 1.3, 1.6]);
        let one = runs_at(&ws, 2, &[1.0]);
        let title = |r: &[RunResult]| fig9c_title(&r.iter().collect::<Vec<_>>());
        assert!(
            title(&three).ends_with(", three speeds"),
            "{}",
            title(&three)
        );
        assert!(!title(&three).contains("five"));
        assert!(title(&five).ends_with(", five speeds"));
        assert!(title(&one).ends_with(", one speed"));
        assert!(WAITING_BAR_LABEL.contains("waiting") && WAITING_BAR_LABEL.contains("R_H"));
    }

    #[test]
    fn two_tests_at_one_meeting_point_get_two_panels() {
        let ws = Workspace::default();
        let mut runs = runs_at(&ws, 2, &[0.6, 1.0]);
        let mut other = runs_at(&ws, 2, &[0.6, 1.0]);
        for r in &mut other {
            r.test = "kth_giver".into();
            r.test_index = 3;
            r.name = format!("kth_giver_x{}", r.speed_factor);
        }
        runs.append(&mut other);
        assert!(runs.iter().all(|r| r.meeting_point == 2));
        let refs: Vec<&RunResult> = runs.iter().collect();
        let panels = fig9c_panels(&refs, ws.hand_stop_distance_m);
        let names: Vec<&str> = panels.iter().map(|p| p.test.as_str()).collect();
        assert_eq!(names, ["test2", "kth_giver"]);
        assert_eq!(panels[1].title, "test 3: kth_giver");
        assert!(panels.iter().all(|p| p.curves.len() == 2));
        assert_eq!(path_zooms(&refs).len(), 2);
    }

    #[test]
    fn sphere_labels_do_not_overlap_in_any_view() {
        let ws = Workspace::default();
        for view in [View::TopXY, View::SideXZ, View::OperatorYZ] {
            let circles: Vec<((f64, f64), f64)> = ws
                .meeting_spheres
                .iter()
                .map(|s| (view.project(xyz(&s.center_m)), s.radius_m))
                .collect();
            // One digit of 13 px at 150–400 px per metre.
            for px_per_m in [150.0, 250.0, 400.0] {
                let box_m = ((0.62 * 13.0 + 4.0) / px_per_m, 15.0 / px_per_m);
                let at = place_circle_labels(&circles, box_m);
                for i in 0..at.len() {
                    // Near its own circle: outside the rim, within 2 radii plus the box.
                    let ((cx, cy), r) = circles[i];
                    let d = (at[i].0 - cx).hypot(at[i].1 - cy);
                    assert!(
                        d > r && d < 1.8 * r + box_m.0.max(box_m.1),
                        "{view:?} {i}: {d}"
                    );
                    for j in 0..i {
                        let apart = (at[i].0 - at[j].0).abs() >= box_m.0
                            || (at[i].1 - at[j].1).abs() >= box_m.1;
                        assert!(
                            apart,
                            "{view:?} at {px_per_m} px/m: labels {} and {} overlap",
                            j + 1,
                            i + 1
                        );
                    }
                }
            }
        }
        // In the side view, spheres 2 and 4 coincide (same x and z): the labels move apart.
        let side: Vec<_> = ws
            .meeting_spheres
            .iter()
            .map(|s| (View::SideXZ.project(xyz(&s.center_m)), s.radius_m))
            .collect();
        assert_eq!(side[1].0, side[3].0);
    }

    #[test]
    fn zoom_windows_make_the_millimetre_differences_visible() {
        let ws = Workspace::default();
        let mut runs = runs_at(&ws, 1, &[0.6, 1.0, 1.6]);
        // Shift the fast run's tool by 8 mm in z over a stretch of its path: the zoom must
        // find it, in the side view, and show it as at least a sixth of the window.
        for t in runs[0].ticks.iter_mut().skip(5).take(10) {
            t.tool_in_world.z += 0.008;
        }
        let refs: Vec<&RunResult> = runs.iter().collect();
        let zooms = path_zooms(&refs);
        assert_eq!(zooms.len(), 1);
        let z = &zooms[0];
        assert!(z.spread_m >= 0.0079, "{}", z.spread_m);
        assert_eq!(z.view, View::SideXZ);
        assert!(z.spread_m / (2.0 * z.half_m) >= 1.0 / 6.0 - 1e-9);
        for p in z.points {
            let (u, v) = z.view.project(p);
            assert!((u - z.center.0).abs() <= z.half_m && (v - z.center.1).abs() <= z.half_m);
        }
        // Fig. 9(e): the window holds every hand-over position of the test.
        let e = hand_over_zooms(&refs);
        assert_eq!(e.len(), 1);
        for r in &runs {
            for p in [r.metrics.hand_over_hand_m, r.metrics.hand_over_tool_m]
                .into_iter()
                .flatten()
            {
                let (u, v) = View::OperatorYZ.project(p);
                assert!((u - e[0].center.0).abs() <= e[0].half_m);
                assert!((v - e[0].center.1).abs() <= e[0].half_m);
            }
        }
        assert!(e[0].half_m >= ZOOM_MIN_HALF_M);
    }

    #[test]
    fn clipping_keeps_only_the_parts_inside_the_window() {
        let w = ((0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            clip_segment((-1.0, 0.5), (2.0, 0.5), w),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(clip_segment((-1.0, 2.0), (-0.5, 3.0), w), None);
        let parts = clip_polyline(
            &[(0.5, 0.5), (0.5, 2.0), (0.6, 2.0), (0.6, 0.5), (0.7, 0.5)],
            w,
        );
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0], vec![(0.5, 0.5), (0.5, 1.0)]);
        assert_eq!(parts[1], vec![(0.6, 1.0), (0.6, 0.5), (0.7, 0.5)]);
    }
}
