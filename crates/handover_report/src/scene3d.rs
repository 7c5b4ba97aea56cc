//! The 3-D scene of the paper's Figure 4 / 9(a): robot links, the fused human stick figure,
//! V_OS, the four V_MP spheres and the frames F_R and F_e, drawn with our own orthographic
//! projection; still frames at key moments and an animated GIF per run.
//!
//! # Projection
//! A camera at azimuth `az` and elevation `el` looks at the scene along
//! `d = −(cos el cos az, cos el sin az, sin el)`; the screen axes are `right = d × z` and
//! `up = right × d`. A world point `p` lands at `(p·right, p·up)`, scaled to fit the run's
//! bounds (the same for every frame of a run, so the camera never jumps). Spheres project
//! to circles of the same radius (orthographic).

use std::path::Path;

use handover_core::{
    BodyJoint, ControlStatus, KINECT_V2_BONES, Skeleton, TickRecord, Vector3, Workspace,
};
use handover_results::RunResult;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ReportError;
use crate::draw::{Bounds2, Picture, draw_on, font, font_size_px, write_png_svg};
use crate::font::ensure_font;
use crate::palette;
use crate::runs::{
    check_input, event_tick, hand_over_tick, reach_duration_s, spheres, table_corners, xyz,
};

/// An orthographic camera: where it looks from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    /// Azimuth of the camera position about z, from +x (deg). Default −60 (in front of the
    /// robot's right side, so the robot is on the left and the person on the right).
    pub azimuth_deg: f64,
    /// Elevation above the x–y plane (deg). Default 20.
    pub elevation_deg: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            azimuth_deg: -60.0,
            elevation_deg: 20.0,
        }
    }
}

impl Camera {
    /// (right, up, toward the camera) unit vectors.
    fn basis(&self) -> (Vector3, Vector3, Vector3) {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        let c = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let d = -c;
        let right = d.cross(&Vector3::z());
        // At |el| = 90° the cross product vanishes; fall back to +x as right.
        let right = if right.norm() < 1e-9 {
            Vector3::x()
        } else {
            right / right.norm()
        };
        let up = right.cross(&d);
        (right, up, c)
    }

    /// Projects a world point to (screen u, screen v, depth toward the camera) in metres.
    pub fn project(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let (r, u, c) = self.basis();
        let v = Vector3::new(p[0], p[1], p[2]);
        (v.dot(&r), v.dot(&u), v.dot(&c))
    }
}

/// Screen mapping: metres on the screen plane to pixels of one panel.
#[derive(Clone, Copy)]
struct Fit {
    cam: Camera,
    scale: f64,
    ox: f64,
    oy: f64,
}

impl Fit {
    fn new(
        cam: Camera,
        bounds: (f64, f64, f64, f64),
        area_px: (u32, u32),
        top_px: u32,
        bottom_px: u32,
    ) -> Self {
        let (u0, u1, v0, v1) = bounds;
        let (w, h) = (
            f64::from(area_px.0),
            f64::from(area_px.1.saturating_sub(top_px + bottom_px).max(10)),
        );
        let scale = (w / (u1 - u0).max(1e-6)).min(h / (v1 - v0).max(1e-6));
        let ox = w / 2.0 - scale * (u0 + u1) / 2.0;
        let oy = f64::from(top_px) + h / 2.0 + scale * (v0 + v1) / 2.0;
        Self { cam, scale, ox, oy }
    }
    fn px(&self, p: [f64; 3]) -> (i32, i32) {
        let (u, v, _) = self.cam.project(p);
        (
            (self.ox + self.scale * u).round() as i32,
            (self.oy - self.scale * v).round() as i32,
        )
    }
    fn len(&self, m: f64) -> i32 {
        (self.scale * m).round() as i32
    }
}

fn usable_joints(s: &Skeleton) -> impl Iterator<Item = [f64; 3]> + '_ {
    BodyJoint::ALL
        .iter()
        .filter(|j| s.states[j.index()].is_usable())
        .map(|j| xyz(&s.positions[j.index()]))
        .filter(|p| p.iter().all(|v| v.is_finite()))
}

/// Screen bounds (u0, u1, v0, v1) of everything drawn for `run`, with a margin.
fn run_bounds(cam: &Camera, workspace: &Workspace, ticks: &[TickRecord]) -> (f64, f64, f64, f64) {
    let mut b = Bounds2::new();
    let mut add = |p: [f64; 3], r: f64| {
        let (u, v, _) = cam.project(p);
        b.add((u, v), r);
    };
    for s in spheres(workspace) {
        add(xyz(&s.center_m), s.radius_m);
    }
    for c in table_corners(workspace) {
        add(c, 0.0);
    }
    for t in ticks {
        for o in &t.link_origins_in_world {
            add(xyz(o), 0.05);
        }
        for j in usable_joints(&t.fused) {
            add(j, 0.03);
        }
        add(xyz(&t.hand_true_in_world), 0.03);
    }
    let ((u0, u1), (v0, v1)) = b.with_margin(0.04);
    (u0, u1, v0, v1)
}

/// The labelled things in a scene frame's legend.
const LEGEND: [(&str, RGBColor); 6] = [
    ("robot", palette::ROBOT),
    ("person (fused)", palette::HUMAN),
    ("hand", palette::HAND),
    ("tool", palette::TOOL),
    ("V_OS", palette::OS_SPHERE),
    ("V_MP 1–4", palette::TEST_COLORS[0]),
];

/// Draws the table top and the volumes: V_OS and each V_MP (its own radius) as translucent
/// discs with outlines, the run's own meeting sphere stronger.
fn draw_workspace<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    workspace: &Workspace,
    active_sphere: usize,
    fs: f64,
) -> Result<(), String> {
    let c = table_corners(workspace);
    let top: Vec<(i32, i32)> = [4, 5, 6, 7].iter().map(|&i| fit.px(c[i])).collect();
    draw_on(
        area,
        &Polygon::new(top.clone(), palette::TABLE.mix(0.25).filled()),
    )?;
    let mut outline = top;
    outline.push(outline[0]);
    draw_on(
        area,
        &PathElement::new(outline, palette::TABLE.stroke_width(1)),
    )?;
    let disc = |center: [f64; 3], radius_m: f64, color: RGBColor, fill: f64, line: f64| {
        let (p, r) = (fit.px(center), fit.len(radius_m));
        draw_on(area, &Circle::new(p, r, color.mix(fill).filled()))
            .and_then(|_| draw_on(area, &Circle::new(p, r, color.mix(line).stroke_width(1))))
            .map(|_| p)
    };
    let os = &workspace.operational_sphere;
    disc(
        xyz(&os.center_m),
        os.radius_m,
        palette::OS_SPHERE,
        0.18,
        0.6,
    )?;
    for (i, mp) in workspace.meeting_spheres.iter().enumerate() {
        let c = palette::test_color(i + 1);
        let alpha = if i == active_sphere { 0.35 } else { 0.15 };
        let p = disc(xyz(&mp.center_m), mp.radius_m, c, alpha, 0.8)?;
        draw_on(
            area,
            &Text::new(
                format!("{}", i + 1),
                (p.0 - 4, p.1 - 7),
                font(fs * 0.7).color(&c),
            ),
        )?;
    }
    Ok(())
}

/// Draws the robot's links and joints at tick `t`.
fn draw_robot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    t: &TickRecord,
) -> Result<(), String> {
    let pts: Vec<(i32, i32)> = t
        .link_origins_in_world
        .iter()
        .map(|o| fit.px(xyz(o)))
        .collect();
    let width = fit.len(0.09).clamp(3, 16) as u32;
    for pair in pts.windows(2) {
        draw_on(
            area,
            &PathElement::new(vec![pair[0], pair[1]], palette::ROBOT.stroke_width(width)),
        )?;
    }
    for p in &pts {
        draw_on(
            area,
            &Circle::new(*p, (width / 2).max(2) as i32, palette::ROBOT_JOINT.filled()),
        )?;
    }
    Ok(())
}

/// Draws the person at tick `tick_index`: each sensor's view (thin, when the run has them)
/// and the fused skeleton.
fn draw_person<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    run: &RunResult,
    tick_index: usize,
) -> Result<(), String> {
    if let Some(views) = run.sensor_views.get(tick_index) {
        for (s, c) in views.iter().zip([palette::SENSOR_A, palette::SENSOR_B]) {
            if let Some(s) = s {
                draw_skeleton(area, fit, s, c.mix(0.7), 1)?;
            }
        }
    }
    draw_skeleton(
        area,
        fit,
        &run.ticks[tick_index].fused,
        palette::HUMAN.into(),
        fit.len(0.025).clamp(2, 6) as u32,
    )
}

/// Draws the frames F_R (base) and F_e (tool) and the hand and tool markers at tick `t`.
fn draw_frames_and_markers<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    t: &TickRecord,
    fs: f64,
) -> Result<(), String> {
    let axis_len = 0.22;
    let base_axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    draw_triad(area, fit, [0.0; 3], &base_axes, axis_len, "F_R", fs * 0.75)?;
    let r = t.tool_rotation_in_world;
    let tool_axes = [r * Vector3::x(), r * Vector3::y(), r * Vector3::z()];
    draw_triad(
        area,
        fit,
        xyz(&t.tool_in_world),
        &tool_axes,
        axis_len * 0.8,
        "F_e",
        fs * 0.75,
    )?;
    let hp = fit.px(xyz(&t.hand_true_in_world));
    draw_on(area, &Circle::new(hp, 5, palette::HAND.filled()))?;
    let tp = fit.px(xyz(&t.tool_in_world));
    draw_on(
        area,
        &Rectangle::new(
            [(tp.0 - 4, tp.1 - 4), (tp.0 + 4, tp.1 + 4)],
            palette::TOOL.filled(),
        ),
    )?;
    Ok(())
}

/// Draws the legend along the bottom of a frame `w` × `h` px. Returns the number of entries.
fn draw_scene_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (w, h): (u32, u32),
    fs: f64,
) -> Result<usize, String> {
    let lf = fs * 0.7;
    let mut x = 8;
    let y = h as i32 - (lf as i32) - 6;
    for (label, c) in LEGEND {
        draw_on(
            area,
            &Rectangle::new([(x, y + 2), (x + 12, y + lf as i32 - 2)], c.filled()),
        )?;
        draw_on(area, &Text::new(label, (x + 16, y), font(lf)))?;
        x += 24 + (label.chars().count() as f64 * lf * 0.55) as i32;
        if x > w as i32 - 40 {
            break;
        }
    }
    Ok(LEGEND.len())
}

/// Draws one frame of the scene into `area`. Returns the number of legend entries.
fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    workspace: &Workspace,
    run: &RunResult,
    tick_index: usize,
    caption: &str,
) -> Result<usize, String> {
    let (w, h) = area.dim_in_pixel();
    let fs = font_size_px(h, 20.0);
    let t = &run.ticks[tick_index];
    draw_workspace(area, fit, workspace, run.meeting_index(), fs)?;
    // Robot and person, farther one first (painter's order).
    let robot_depth = mean_depth(fit, t.link_origins_in_world.iter().map(xyz));
    let human_depth = mean_depth(fit, usable_joints(&t.fused));
    if robot_depth < human_depth {
        draw_robot(area, fit, t)?;
        draw_person(area, fit, run, tick_index)?;
    } else {
        draw_person(area, fit, run, tick_index)?;
        draw_robot(area, fit, t)?;
    }
    draw_frames_and_markers(area, fit, t, fs)?;
    // Caption and status line.
    draw_on(area, &Text::new(caption.to_string(), (8, 6), font(fs)))?;
    let status = format!(
        "t = {:.2} s ({:.2} T)   d = {:.3} m   {}",
        t.t_s,
        t.t_s / reach_duration_s(run),
        t.distance_m,
        status_text(t.status)
    );
    draw_on(
        area,
        &Text::new(status, (8, 8 + fs as i32), font(fs * 0.75)),
    )?;
    draw_scene_legend(area, (w, h), fs)
}

fn status_text(s: ControlStatus) -> &'static str {
    match s {
        ControlStatus::StaleInput => "no fresh data: brake and hold",
        ControlStatus::UncertainInput => "hand too uncertain: brake and hold",
        ControlStatus::Retreating => "retreating to the start pose",
        ControlStatus::OutsideOperationalSpace => "hand outside V_OS: brake and hold",
        ControlStatus::HandOverReached => "hand-over: holding still",
        ControlStatus::SeparationLimited => "following (separation-limited)",
        ControlStatus::AtJointLimit => "following (at a joint limit)",
        ControlStatus::NearSingularity => "following (near singularity)",
        ControlStatus::Avoiding => "following + avoiding",
        ControlStatus::SpeedCapped => "following (speed-capped)",
        ControlStatus::Following => "following",
    }
}

fn mean_depth(fit: &Fit, pts: impl Iterator<Item = [f64; 3]>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for p in pts {
        s += fit.cam.project(p).2;
        n += 1;
    }
    if n == 0 {
        f64::NEG_INFINITY
    } else {
        s / n as f64
    }
}

fn draw_skeleton<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    s: &Skeleton,
    color: RGBAColor,
    width: u32,
) -> Result<(), String> {
    let ok = |j: BodyJoint| {
        s.states[j.index()].is_usable() && s.positions[j.index()].iter().all(|v| v.is_finite())
    };
    for (a, b) in KINECT_V2_BONES {
        if ok(a) && ok(b) {
            let (pa, pb) = (
                fit.px(xyz(&s.positions[a.index()])),
                fit.px(xyz(&s.positions[b.index()])),
            );
            draw_on(
                area,
                &PathElement::new(vec![pa, pb], color.stroke_width(width)),
            )?;
        }
    }
    if ok(BodyJoint::Head) {
        let p = fit.px(xyz(&s.positions[BodyJoint::Head.index()]));
        draw_on(
            area,
            &Circle::new(p, fit.len(0.09).max(3), color.stroke_width(width)),
        )?;
    }
    Ok(())
}

fn draw_triad<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    origin: [f64; 3],
    axes: &[Vector3; 3],
    len: f64,
    label: &str,
    fs: f64,
) -> Result<(), String> {
    let o = fit.px(origin);
    for (axis, c) in axes
        .iter()
        .zip([palette::AXIS_X, palette::AXIS_Y, palette::AXIS_Z])
    {
        let tip = [
            origin[0] + len * axis.x,
            origin[1] + len * axis.y,
            origin[2] + len * axis.z,
        ];
        draw_on(
            area,
            &PathElement::new(vec![o, fit.px(tip)], c.stroke_width(3)),
        )?;
    }
    draw_on(
        area,
        &Text::new(label.to_string(), (o.0 + 6, o.1 + 4), font(fs)),
    )?;
    Ok(())
}

/// The tick indices of the key moments of a run: start, hand enters V_OS, hand-over (the
/// last tick when there is no hand-over), with their names. The instants are the run's
/// metrics (`hand_enters_os_time_s`, `hand_over_time_s`), each at its nearest tick.
pub fn key_moments(run: &RunResult) -> Vec<(&'static str, usize)> {
    let last = run.ticks.len().saturating_sub(1);
    let enter = event_tick(run, run.metrics.hand_enters_os_time_s).unwrap_or(0);
    let (ho_name, ho) = match hand_over_tick(run) {
        Some(i) => ("hand-over", i),
        None => ("end (no hand-over)", last),
    };
    vec![("start", 0), ("hand enters V_OS", enter), (ho_name, ho)]
}

struct Stills<'w, 'r> {
    workspace: &'w Workspace,
    run: &'r RunResult,
    moments: Vec<(&'static str, usize)>,
    camera: Camera,
}

impl Picture for Stills<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<usize, String> {
        let panels = root.split_evenly((1, self.moments.len().max(1)));
        let bounds = run_bounds(&self.camera, self.workspace, &self.run.ticks);
        let mut n = 0;
        for (panel, (name, i)) in panels.iter().zip(&self.moments) {
            let (w, h) = panel.dim_in_pixel();
            let fs = font_size_px(h, 20.0);
            let fit = Fit::new(
                self.camera,
                bounds,
                (w, h),
                (fs * 2.2) as u32,
                (fs * 1.2) as u32,
            );
            let caption = format!(
                "test {}, {:.1} T: {name}",
                self.run.test_index, self.run.speed_factor
            );
            n = draw_frame(panel, &fit, self.workspace, self.run, *i, &caption)?;
            draw_on(
                panel,
                &PathElement::new(
                    vec![(w as i32 - 1, 0), (w as i32 - 1, h as i32)],
                    RGBColor(200, 200, 200),
                ),
            )?;
        }
        Ok(n)
    }
}

impl Stills<'_, '_> {
    /// Checks the input, then writes the stills side by side, one panel per moment.
    fn write(
        &self,
        png: &Path,
        svg: Option<&Path>,
        size: (u32, u32),
    ) -> Result<usize, ReportError> {
        check_input(png, self.workspace, &[self.run])?;
        write_png_svg(self, png, svg, size)
    }
}

/// Writes the still frames of Fig. 9(a) for one run: start, hand enters V_OS, hand-over
/// ([`key_moments`]), side by side (each panel `panel_px`). Returns the number of legend
/// entries per panel.
///
/// # Errors
/// [`ReportError`] naming the file when the workspace is invalid, the run is empty or
/// drawing fails.
pub fn scene_stills(
    workspace: &Workspace,
    run: &RunResult,
    camera: Camera,
    png: &Path,
    svg: Option<&Path>,
    panel_px: (u32, u32),
) -> Result<usize, ReportError> {
    let moments = key_moments(run);
    let size = (panel_px.0 * moments.len() as u32, panel_px.1);
    let stills = Stills {
        workspace,
        run,
        moments,
        camera,
    };
    stills.write(png, svg, size)
}

/// Writes Fig. 4: the scene at the first tick of `run` (robot in its initial pose, the
/// person, V_OS, the four V_MP, F_R and F_e). Returns the number of legend entries.
///
/// # Errors
/// [`ReportError`] naming the file when the workspace is invalid, the run is empty or
/// drawing fails.
pub fn fig4_scene(
    workspace: &Workspace,
    run: &RunResult,
    camera: Camera,
    png: &Path,
    svg: Option<&Path>,
    size: (u32, u32),
) -> Result<usize, ReportError> {
    let stills = Stills {
        workspace,
        run,
        moments: vec![("initial pose (Fig. 4)", 0)],
        camera,
    };
    stills.write(png, svg, size)
}

/// Writes an animated GIF of `run` (looping), at most `max_frames` frames plus a short hold
/// on the last one, played at the simulation's speed. Returns the number of frames.
///
/// # Errors
/// [`ReportError`] naming the file when the workspace is invalid, the run is empty or
/// drawing/encoding fails.
pub fn scene_animation(
    workspace: &Workspace,
    run: &RunResult,
    camera: Camera,
    gif: &Path,
    size: (u32, u32),
    max_frames: usize,
) -> Result<usize, ReportError> {
    check_input(gif, workspace, &[run])?;
    ensure_font()?;
    let n = run.ticks.len();
    let stride = n.div_ceil(max_frames.max(1)).max(1);
    let mut frames: Vec<usize> = (0..n).step_by(stride).collect();
    if frames.last() != Some(&(n - 1)) {
        frames.push(n - 1);
    }
    // Hold the last frame about a second before looping.
    let dt_ms = if n > 1 {
        (run.ticks[n - 1].t_s - run.ticks[0].t_s) / (n - 1) as f64 * 1000.0
    } else {
        1000.0 / f64::from(handover_core::TICK_RATE_HZ)
    };
    let delay_ms = (dt_ms * stride as f64).round().clamp(20.0, 2000.0) as u32;
    let hold = ((1000.0 / f64::from(delay_ms)).ceil() as usize).clamp(1, 10);
    for _ in 0..hold {
        frames.push(n - 1);
    }
    let root = BitMapBackend::gif(gif, size, delay_ms)
        .map_err(|e| ReportError::render(gif, e))?
        .into_drawing_area();
    let bounds = run_bounds(&camera, workspace, &run.ticks);
    let fs = font_size_px(size.1, 20.0);
    let fit = Fit::new(camera, bounds, size, (fs * 2.2) as u32, (fs * 1.2) as u32);
    let caption = format!("test {}, {:.1} T", run.test_index, run.speed_factor);
    for &i in &frames {
        root.fill(&WHITE).map_err(|e| ReportError::render(gif, e))?;
        draw_frame(&root, &fit, workspace, run, i, &caption)
            .map_err(|m| ReportError::render(gif, m))?;
        root.present().map_err(|e| ReportError::render(gif, e))?;
    }
    Ok(frames.len())
}
