//! The 2-D figures of the paper's Figure 9 (b)–(e) and the timing figure (Table 2).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::analysis::{RunEvents, nearest_tick, run_events};
use crate::draw::{Picture, circle_points, equal_aspect, fe, font, fsize, write_png_svg};
use crate::palette;
use crate::types::{RunView, SceneGeometry, TimingRow};

/// Tests present in `runs`, sorted.
pub(crate) fn tests_in(runs: &[RunView<'_>]) -> Vec<usize> {
    let mut t: Vec<usize> = runs.iter().map(|r| r.test_index).collect();
    t.sort_unstable();
    t.dedup();
    t
}

/// Runs of one test, sorted by speed factor.
fn runs_of<'r, 'a>(runs: &'r [RunView<'a>], test: usize) -> Vec<&'r RunView<'a>> {
    let mut v: Vec<&RunView<'a>> = runs.iter().filter(|r| r.test_index == test).collect();
    v.sort_by(|a, b| a.speed_factor.total_cmp(&b.speed_factor));
    v
}

fn check_runs(path: &Path, runs: &[RunView<'_>]) -> Result<(), ReportError> {
    if runs.is_empty() {
        return Err(ReportError::invalid(path, "no runs to draw"));
    }
    if let Some(r) = runs.iter().find(|r| r.ticks.is_empty()) {
        return Err(ReportError::invalid(
            path,
            format!("run {:?} has no ticks", r.name),
        ));
    }
    Ok(())
}

fn max_of(it: impl Iterator<Item = f64>, floor: f64) -> f64 {
    it.filter(|v| v.is_finite()).fold(floor, f64::max)
}

/// (hand stop, hand-over) points on a distance curve, in chart coordinates.
type EventPoints = (Option<(f64, f64)>, Option<(f64, f64)>);

/// Distance markers: hollow triangle at the hand stop, filled circle at the hand-over.
fn event_points(run: &RunView<'_>, ev: &RunEvents, scale_t: f64) -> EventPoints {
    let at = |t: f64| {
        let i = nearest_tick(run.ticks, t);
        (t / scale_t, run.ticks[i].distance_m)
    };
    let stop = (ev.hand_stop_s.is_finite()).then(|| at(ev.hand_stop_s));
    let ho = ev.hand_over_s.map(at);
    (stop, ho)
}

struct DistanceVsTime<'s, 'r, 'a> {
    scene: &'s SceneGeometry,
    runs: Vec<&'r RunView<'a>>,
}

impl Picture for DistanceVsTime<'_, '_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let h = root.dim_in_pixel().1;
        let area = root
            .titled(
                "Fig. 9(b): tool–hand distance, original speed (1.0 T)",
                font(fsize(h, 22.0)),
            )
            .map_err(fe)?;
        let t_max = max_of(
            self.runs.iter().flat_map(|r| r.ticks.iter().map(|t| t.t_s)),
            1.0,
        );
        let d_max = max_of(
            self.runs
                .iter()
                .flat_map(|r| r.ticks.iter().map(|t| t.distance_m)),
            0.2,
        ) * 1.05;
        let mut chart = ChartBuilder::on(&area)
            .margin(fsize(h, 14.0) as i32)
            .x_label_area_size(fsize(h, 44.0) as i32)
            .y_label_area_size(fsize(h, 60.0) as i32)
            .build_cartesian_2d(0.0..t_max, 0.0..d_max)
            .map_err(fe)?;
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc("distance tool–hand (m)")
            .label_style(font(fsize(h, 14.0)))
            .axis_desc_style(font(fsize(h, 16.0)))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(fe)?;
        let rh = self.scene.hand_stop_distance_m;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, rh), (t_max, rh)],
                8,
                5,
                palette::REFERENCE.stroke_width(1),
            ))
            .map_err(fe)?
            .label(format!("R_H = {rh:.2} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], palette::REFERENCE));
        let mut series = 0;
        for run in &self.runs {
            let c = palette::test_color(run.test_index);
            let ev = run_events(self.scene, run);
            chart
                .draw_series(LineSeries::new(
                    run.ticks.iter().map(|t| (t.t_s, t.distance_m)),
                    c.stroke_width(2),
                ))
                .map_err(fe)?
                .label(format!("test {}", run.test_index))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            series += 1;
            let (stop, ho) = event_points(run, &ev, 1.0);
            if let Some(p) = stop {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        p,
                        7,
                        c.stroke_width(2),
                    )))
                    .map_err(fe)?;
            }
            if let Some(p) = ho {
                chart
                    .draw_series(std::iter::once(Circle::new(p, 5, c.filled())))
                    .map_err(fe)?;
            }
        }
        // Legend entries for the two markers, drawn off-range so only the legend shows.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("hand stops")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.stroke_width(2)));
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("hand-over")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
        chart
            .configure_series_labels()
            .label_font(font(fsize(h, 14.0)))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(fe)?;
        Ok(series)
    }
}

/// Writes Fig. 9(b): tool–hand distance against time at the original speed, one curve per
/// test. Returns the number of curves.
///
/// # Errors
/// [`ReportError`] naming `png`/`svg` when there is no original-speed run or drawing fails.
pub fn fig9b_distance_vs_time(
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_runs(png, runs)?;
    let mut original: Vec<&RunView<'_>> = runs.iter().filter(|r| r.is_original_speed()).collect();
    original.sort_by_key(|r| r.test_index);
    if original.is_empty() {
        return Err(ReportError::invalid(
            png,
            "no run at the original speed (factor 1.0)",
        ));
    }
    write_png_svg(
        &DistanceVsTime {
            scene,
            runs: original,
        },
        png,
        svg,
        size,
    )
}

struct DistanceVsNormalisedTime<'s, 'r, 'a> {
    scene: &'s SceneGeometry,
    runs: &'r [RunView<'a>],
}

fn grid_for(n: usize) -> (usize, usize) {
    match n {
        0 | 1 => (1, 1),
        2 => (1, 2),
        3 | 4 => (2, 2),
        n => (n.div_ceil(3), 3),
    }
}

impl Picture for DistanceVsNormalisedTime<'_, '_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let h = root.dim_in_pixel().1;
        let area = root
            .titled(
                "Fig. 9(c): tool–hand distance against normalised time t/T, five speeds",
                font(fsize(h, 22.0)),
            )
            .map_err(fe)?;
        let tests = tests_in(self.runs);
        let panels = area.split_evenly(grid_for(tests.len()));
        let tn_max = max_of(
            self.runs.iter().flat_map(|r| {
                r.ticks
                    .iter()
                    .map(move |t| t.t_s / r.reach_duration_s.max(1e-9))
            }),
            1.0,
        );
        let d_max = max_of(
            self.runs
                .iter()
                .flat_map(|r| r.ticks.iter().map(|t| t.distance_m)),
            0.2,
        ) * 1.05;
        let ph = panels.first().map_or(h, |p| p.dim_in_pixel().1).max(200);
        let mut series = 0;
        for (test, panel) in tests.iter().zip(panels.iter()) {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("test {test}"),
                    font(fsize(ph, 26.0)).color(&palette::test_color(*test)),
                )
                .margin(fsize(ph, 14.0) as i32)
                .x_label_area_size(fsize(ph, 56.0) as i32)
                .y_label_area_size(fsize(ph, 70.0) as i32)
                .build_cartesian_2d(0.0..tn_max, 0.0..d_max)
                .map_err(fe)?;
            chart
                .configure_mesh()
                .x_desc("normalised time t/T (–)")
                .y_desc("distance (m)")
                .label_style(font(fsize(ph, 18.0)))
                .axis_desc_style(font(fsize(ph, 20.0)))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(fe)?;
            let rh = self.scene.hand_stop_distance_m;
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, rh), (tn_max, rh)],
                    8,
                    5,
                    palette::REFERENCE.stroke_width(1),
                ))
                .map_err(fe)?;
            for (rank, run) in runs_of(self.runs, *test).into_iter().enumerate() {
                let c = palette::speed_shade(run.test_index, run.speed_factor);
                let tt = run.reach_duration_s.max(1e-9);
                let ev = run_events(self.scene, run);
                let wait = match ev.waiting_over_t {
                    Some(w) => format!("waits {w:.2} T"),
                    None => "no hand-over".to_string(),
                };
                chart
                    .draw_series(LineSeries::new(
                        run.ticks.iter().map(|t| (t.t_s / tt, t.distance_m)),
                        c.stroke_width(2),
                    ))
                    .map_err(fe)?
                    .label(format!("{:.1} T: {wait}", run.speed_factor))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(3))
                    });
                series += 1;
                let (stop, ho) = event_points(run, &ev, tt);
                if let (Some(s), Some(o)) = (stop, ho) {
                    // The waiting interval, stop → hand-over, as a bar under the R_H line
                    // (one lane per speed, fastest on top).
                    let y = rh * (0.86 - 0.18 * rank as f64);
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(s.0, y), (o.0, y)],
                            c.stroke_width(2),
                        )))
                        .map_err(fe)?;
                }
                if let Some(p) = stop {
                    chart
                        .draw_series(std::iter::once(TriangleMarker::new(
                            p,
                            6,
                            c.stroke_width(2),
                        )))
                        .map_err(fe)?;
                }
                if let Some(p) = ho {
                    chart
                        .draw_series(std::iter::once(Circle::new(p, 4, c.filled())))
                        .map_err(fe)?;
                }
            }
            chart
                .configure_series_labels()
                .label_font(font(fsize(ph, 17.0)))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(fe)?;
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
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_runs(png, runs)?;
    write_png_svg(&DistanceVsNormalisedTime { scene, runs }, png, svg, size)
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

/// Draws the volumes (V_OS, V_MP) of `scene` in a view.
fn draw_volumes<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    scene: &SceneGeometry,
    view: View,
) -> Result<(), String> {
    let (cx, cy) = view.project(scene.os_center_m);
    let os = circle_points(cx, cy, scene.os_radius_m, 96);
    chart
        .draw_series(std::iter::once(Polygon::new(
            os.clone(),
            palette::OS_SPHERE.mix(0.10).filled(),
        )))
        .map_err(fe)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            os,
            palette::OS_SPHERE.stroke_width(1),
        )))
        .map_err(fe)?;
    for (i, mp) in scene.meeting_points_m.iter().enumerate() {
        let c = palette::test_color(i + 1);
        let (mx, my) = view.project(*mp);
        let pts = circle_points(mx, my, scene.mp_radius_m, 64);
        chart
            .draw_series(std::iter::once(Polygon::new(
                pts.clone(),
                c.mix(0.08).filled(),
            )))
            .map_err(fe)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts,
                c.mix(0.7).stroke_width(1),
            )))
            .map_err(fe)?;
        // Number each circle on its rim, at a different angle per sphere, so that spheres
        // that coincide in this view stay tellable apart.
        let a = std::f64::consts::FRAC_PI_4 + i as f64 * std::f64::consts::FRAC_PI_2;
        let r = scene.mp_radius_m * 1.1;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{}", i + 1),
                (mx + r * a.cos(), my + r * a.sin()),
                font(13.0).color(&c),
            )))
            .map_err(fe)?;
    }
    Ok(())
}

fn p3(p: &handover_core::Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// Builds an equal-aspect chart on `panel` covering `bounds` in `view`.
fn view_chart<'a, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    caption: &str,
    bounds: ((f64, f64), (f64, f64)),
    view: View,
    h: u32,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    String,
> {
    let margin = fsize(h, 12.0) as u32;
    let (xl, yl) = (fsize(h, 46.0) as u32, fsize(h, 56.0) as u32);
    let panel = panel.titled(caption, font(fsize(h, 17.0))).map_err(fe)?;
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
        .map_err(fe)?;
    let (xd, yd) = view.labels();
    let tidy = |v: &f64| {
        let v = if v.abs() < 1e-9 { 0.0 } else { *v };
        format!("{v:.1}")
    };
    chart
        .configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&tidy)
        .y_label_formatter(&tidy)
        .label_style(font(fsize(h, 13.0)))
        .axis_desc_style(font(fsize(h, 14.0)))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(fe)?;
    // `panel` is a temporary area sharing the backend; the chart keeps its own copy.
    Ok(chart)
}

/// Bounds of the volumes and of the given points in a view, with a margin.
fn view_bounds(
    scene: &SceneGeometry,
    view: View,
    pts: impl Iterator<Item = [f64; 3]>,
) -> ((f64, f64), (f64, f64)) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut add = |(x, y): (f64, f64), r: f64| {
        if x.is_finite() && y.is_finite() {
            b.0 = b.0.min(x - r);
            b.1 = b.1.max(x + r);
            b.2 = b.2.min(y - r);
            b.3 = b.3.max(y + r);
        }
    };
    add(view.project(scene.os_center_m), scene.os_radius_m);
    for mp in &scene.meeting_points_m {
        add(view.project(*mp), scene.mp_radius_m);
    }
    for p in pts {
        add(view.project(p), 0.0);
    }
    let m = 0.05;
    ((b.0 - m, b.1 + m), (b.2 - m, b.3 + m))
}

struct Paths<'s, 'r, 'a> {
    scene: &'s SceneGeometry,
    runs: &'r [RunView<'a>],
}

impl Picture for Paths<'_, '_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let h = root.dim_in_pixel().1;
        let area = root
            .titled(
                "Fig. 9(d): paths of the hand (dashed) and the tool (solid), all tests and speeds",
                font(fsize(h, 20.0)),
            )
            .map_err(fe)?;
        let panels = area.split_evenly((1, 2));
        let mut series = 0;
        for (view, panel, caption) in [
            (View::TopXY, &panels[0], "top view (x–y plane of F_R)"),
            (View::SideXZ, &panels[1], "side view (x–z plane of F_R)"),
        ] {
            let pts = self.runs.iter().flat_map(|r| {
                r.ticks
                    .iter()
                    .flat_map(|t| [p3(&t.hand_true_in_world), p3(&t.tool_in_world)])
            });
            let bounds = view_bounds(self.scene, view, pts.chain(std::iter::once([0.0; 3])));
            let mut chart = view_chart(panel, caption, bounds, view, h)?;
            draw_volumes(&mut chart, self.scene, view)?;
            // The base of the robot (origin of F_R).
            chart
                .draw_series(std::iter::once(Cross::new(
                    (0.0, 0.0),
                    6,
                    BLACK.stroke_width(2),
                )))
                .map_err(fe)?;
            let mut labelled = std::collections::BTreeSet::new();
            for run in self.runs {
                let c = palette::speed_shade(run.test_index, run.speed_factor);
                let hand: Vec<(f64, f64)> = run
                    .ticks
                    .iter()
                    .map(|t| view.project(p3(&t.hand_true_in_world)))
                    .collect();
                let tool: Vec<(f64, f64)> = run
                    .ticks
                    .iter()
                    .map(|t| view.project(p3(&t.tool_in_world)))
                    .collect();
                chart
                    .draw_series(DashedLineSeries::new(hand, 7, 5, c.stroke_width(2)))
                    .map_err(fe)?;
                let s = chart
                    .draw_series(LineSeries::new(tool, c.stroke_width(2)))
                    .map_err(fe)?;
                series += 2;
                if labelled.insert(run.test_index) {
                    let tc = palette::test_color(run.test_index);
                    s.label(format!("test {} (V_MP {})", run.test_index, run.test_index))
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], tc.stroke_width(3))
                        });
                }
            }
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(fe)?
                .label("V_OS (grey), + robot base")
                .legend(|(x, y)| Circle::new((x + 9, y), 5, palette::OS_SPHERE.filled()));
            chart
                .configure_series_labels()
                .label_font(font(fsize(h, 12.0)))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(fe)?;
        }
        Ok(series / 2)
    }
}

/// Writes Fig. 9(d): hand and tool paths for each test and speed in the top (x–y) and side
/// (x–z) views of F_R, with V_OS and the V_MP circles. Returns the number of paths per view
/// (2 × runs: hand and tool).
///
/// # Errors
/// [`ReportError`] naming the file when `runs` is empty or drawing fails.
pub fn fig9d_paths(
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_runs(png, runs)?;
    write_png_svg(&Paths { scene, runs }, png, svg, size)
}

struct HandOverPositions<'s, 'r, 'a> {
    scene: &'s SceneGeometry,
    runs: &'r [RunView<'a>],
}

impl Picture for HandOverPositions<'_, '_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let h = root.dim_in_pixel().1;
        let area = root
            .titled(
                "Fig. 9(e): hand (●) and tool (■) at the hand-over, seen by the operator",
                font(fsize(h, 20.0)),
            )
            .map_err(fe)?;
        let view = View::OperatorYZ;
        let mut points = Vec::new();
        for run in self.runs {
            let ev = run_events(self.scene, run);
            if let Some(i) = ev.hand_over_tick {
                let t = &run.ticks[i];
                points.push((run, p3(&t.hand_true_in_world), p3(&t.tool_in_world)));
            }
        }
        let bounds = view_bounds(
            self.scene,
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
        draw_volumes(&mut chart, self.scene, view)?;
        let mut labelled = std::collections::BTreeSet::new();
        let mut series = 0;
        for (run, hand, tool) in &points {
            let c = palette::speed_shade(run.test_index, run.speed_factor);
            let (hp, tp) = (view.project(*hand), view.project(*tool));
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![hp, tp],
                    c.mix(0.5).stroke_width(1),
                )))
                .map_err(fe)?;
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(tp) + Rectangle::new([(-5, -5), (5, 5)], c.filled()),
                ))
                .map_err(fe)?;
            let s = chart
                .draw_series(std::iter::once(
                    EmptyElement::at(hp) + Circle::new((0, 0), 6, c.filled()),
                ))
                .map_err(fe)?;
            series += 2;
            if labelled.insert(run.test_index) {
                let tc = palette::test_color(run.test_index);
                s.label(format!("test {}", run.test_index))
                    .legend(move |(x, y)| Circle::new((x + 9, y), 5, tc.filled()));
            }
        }
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("hand")
            .legend(|(x, y)| Circle::new((x + 9, y), 5, BLACK.filled()));
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("tool")
            .legend(|(x, y)| Rectangle::new([(x + 4, y - 5), (x + 14, y + 5)], BLACK.filled()));
        if points.is_empty() {
            let (x, y) = view.project(self.scene.os_center_m);
            chart
                .draw_series(std::iter::once(Text::new(
                    "no hand-over in these runs",
                    (x, y),
                    font(fsize(h, 18.0)),
                )))
                .map_err(fe)?;
        }
        chart
            .configure_series_labels()
            .label_font(font(fsize(h, 13.0)))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(fe)?;
        Ok(series)
    }
}

/// Writes Fig. 9(e): hand and tool positions at the hand-over instant, seen by the operator
/// (horizontal: y, which is the operator's right when facing −x; vertical: z). Returns the
/// number of markers drawn (2 per run with a hand-over).
///
/// # Errors
/// [`ReportError`] naming the file when `runs` is empty or drawing fails.
pub fn fig9e_hand_over_positions(
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    check_runs(png, runs)?;
    write_png_svg(&HandOverPositions { scene, runs }, png, svg, size)
}

struct Timing<'r> {
    rows: &'r [TimingRow],
}

impl Picture for Timing<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let h = root.dim_in_pixel().1;
        let area = root
            .titled(
                "Processing time per tick: the paper's Table 2 (grey) and ours (orange)",
                font(fsize(h, 20.0)),
            )
            .map_err(fe)?;
        let n = self.rows.len().max(1);
        let (lo, hi) = (1e-4_f64, 100.0_f64);
        let mut chart = ChartBuilder::on(&area)
            .margin(fsize(h, 14.0) as i32)
            .x_label_area_size(fsize(h, 46.0) as i32)
            .y_label_area_size(4)
            .build_cartesian_2d((lo..hi).log_scale(), 0.0..n as f64)
            .map_err(fe)?;
        chart
            .configure_mesh()
            .x_desc("time per tick (ms, log scale)")
            .y_labels(0)
            .disable_y_mesh()
            .label_style(font(fsize(h, 14.0)))
            .axis_desc_style(font(fsize(h, 16.0)))
            .x_label_formatter(&|v| {
                if *v >= 1.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                }
            })
            .draw()
            .map_err(fe)?;
        let budget = 1000.0 / f64::from(handover_core::TICK_RATE_HZ);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(budget, 0.0), (budget, n as f64)],
                8,
                5,
                palette::REFERENCE.stroke_width(2),
            ))
            .map_err(fe)?
            .label(format!("tick period {budget:.1} ms (30 Hz)"))
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    palette::REFERENCE.stroke_width(2),
                )
            });
        let clamp = |v: f64| v.clamp(lo, hi);
        let mut series = 0;
        for (i, row) in self.rows.iter().enumerate() {
            // Rows from the top.
            let y = (n - 1 - i) as f64;
            chart
                .draw_series(std::iter::once(Text::new(
                    row.stage.clone(),
                    (lo * 1.15, y + 0.93),
                    font(fsize(h, 14.0)),
                )))
                .map_err(fe)?;
            if row.paper_ms.is_none() {
                chart
                    .draw_series(std::iter::once(Text::new(
                        "paper: no figure for this stage",
                        (lo * 1.15, y + 0.62),
                        font(fsize(h, 12.0)).color(&palette::PAPER),
                    )))
                    .map_err(fe)?;
            }
            if let Some(p) = row.paper_ms {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(lo, y + 0.45), (clamp(p), y + 0.68)],
                        palette::PAPER.mix(0.8).filled(),
                    )))
                    .map_err(fe)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("paper: {}", row.paper_text),
                        (clamp(p) * 1.15, y + 0.62),
                        font(fsize(h, 12.0)),
                    )))
                    .map_err(fe)?;
            }
            let med = row.ours_median_us / 1000.0;
            if med.is_finite() {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(lo, y + 0.12), (clamp(med), y + 0.35)],
                        palette::OURS.filled(),
                    )))
                    .map_err(fe)?;
                let (p99, max) = (row.ours_p99_us / 1000.0, row.ours_max_us / 1000.0);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(clamp(med), y + 0.235), (clamp(p99), y + 0.235)],
                        BLACK.stroke_width(1),
                    )))
                    .map_err(fe)?;
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (clamp(max), y + 0.235),
                        4,
                        BLACK.stroke_width(1),
                    )))
                    .map_err(fe)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!(
                            "ours: median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
                            row.ours_median_us, row.ours_p99_us, row.ours_max_us
                        ),
                        (clamp(max.max(p99)) * 1.25, y + 0.30),
                        font(fsize(h, 12.0)),
                    )))
                    .map_err(fe)?;
                series += 1;
            }
        }
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("ours: median bar, p99 line, max ×")
            .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 18, y + 4)], palette::OURS.filled()));
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(fe)?
            .label("paper (Table 2)")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 4), (x + 18, y + 4)], palette::PAPER.filled())
            });
        chart
            .configure_series_labels()
            .label_font(font(fsize(h, 13.0)))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(fe)?;
        Ok(series)
    }
}

/// Writes the timing figure: our per-stage median / p99 / max next to the paper's Table 2.
/// Returns the number of stages with our numbers.
///
/// # Errors
/// [`ReportError`] naming the file when drawing fails.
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
