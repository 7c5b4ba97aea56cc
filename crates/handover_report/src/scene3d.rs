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
use crate::draw::{Bounds2, Picture, draw_on, font, write_png_svg};
use crate::font::ensure_font;
use crate::palette;
use crate::runs::{
    TestKey, check_input, event_tick, hand_over_tick, reach_duration_s, spheres, table_corners, xyz,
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

/// A symbol in a scene frame's legend: how the thing it names is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Symbol {
    /// A line of this colour and width (px).
    Line(RGBColor, u32),
    /// A filled dot.
    Dot(RGBColor),
    /// A filled square.
    Square(RGBColor),
    /// A translucent disc with an outline (a sphere).
    Disc(RGBColor),
    /// Three short lines, x red, y green, z blue (a frame triad).
    Triad,
}

/// The legend of a scene frame of `run`: every line style and marker drawn, the sensors'
/// thin skeletons only when the run has them.
pub(crate) fn scene_legend(run: &RunResult) -> Vec<(&'static str, Symbol)> {
    let mut v = vec![
        ("robot", Symbol::Line(palette::ROBOT, 6)),
        ("person (fused)", Symbol::Line(palette::HUMAN, 3)),
    ];
    let [a, b] = sensors_seen(run);
    if a {
        v.push(("sensor A's view", Symbol::Line(palette::SENSOR_A, 1)));
    }
    if b {
        v.push(("sensor B's view", Symbol::Line(palette::SENSOR_B, 1)));
    }
    v.extend([
        ("hand", Symbol::Dot(palette::HAND)),
        ("tool", Symbol::Square(palette::TOOL)),
        ("V_OS", Symbol::Disc(palette::OS_SPHERE)),
        ("V_MP", Symbol::Disc(palette::TEST_COLORS[0])),
        ("frames F_R, F_e (x, y, z)", Symbol::Triad),
        ("table", Symbol::Disc(palette::TABLE)),
    ]);
    v
}

/// Whether sensor A and sensor B delivered a skeleton at any tick of `run`.
fn sensors_seen(run: &RunResult) -> [bool; 2] {
    let mut seen = [false; 2];
    for views in &run.sensor_views {
        for (k, v) in views.iter().enumerate().take(2) {
            seen[k] |= v.is_some();
        }
    }
    seen
}

/// Font sizes (px) of a scene frame `h` px high: (caption, status lines, legend). They scale
/// with the frame but never go below 14, 12 and 12 px, so that the overlay stays readable in
/// the GIFs.
pub(crate) fn overlay_font_px(h: u32) -> (f64, f64, f64) {
    let h = f64::from(h);
    (
        (h * 0.036).max(14.0),
        (h * 0.030).max(12.0),
        (h * 0.028).max(12.0),
    )
}

/// Width (px) of a legend entry: symbol, gap, label (DejaVu Sans averages about 0.6 em per
/// character), gap.
fn legend_entry_width(label: &str, font_px: f64) -> i32 {
    (22.0 + label.chars().count() as f64 * font_px * 0.6 + 14.0).ceil() as i32
}

/// Where each legend entry goes in a frame `w` px wide: (entry index, x, row), filling rows
/// left to right and wrapping, never dropping an entry.
pub(crate) fn legend_layout(
    entries: &[(&str, Symbol)],
    w: u32,
    font_px: f64,
) -> Vec<(usize, i32, usize)> {
    let (mut x, mut row) = (8, 0);
    let mut out = Vec::with_capacity(entries.len());
    for (i, (label, _)) in entries.iter().enumerate() {
        let ew = legend_entry_width(label, font_px);
        if x > 8 && x + ew > w as i32 - 4 {
            x = 8;
            row += 1;
        }
        out.push((i, x, row));
        x += ew;
    }
    out
}

/// Number of legend rows ([`legend_layout`]).
fn legend_rows(entries: &[(&str, Symbol)], w: u32, font_px: f64) -> usize {
    legend_layout(entries, w, font_px)
        .last()
        .map_or(0, |&(_, _, r)| r + 1)
}

/// The pixels a frame `size` keeps free above the scene (caption and two status lines) and
/// below it (the legend rows) for `run`.
fn frame_margins(run: &RunResult, size: (u32, u32)) -> (u32, u32) {
    let (fc, fs, fl) = overlay_font_px(size.1);
    let top = 6.0 + fc * 1.25 + 2.0 * fs * 1.25 + 4.0;
    let rows = legend_rows(&scene_legend(run), size.0, fl) as f64;
    let bottom = rows * (fl * 1.3) + 8.0;
    (top.ceil() as u32, bottom.ceil() as u32)
}

/// The Kinect v2 body tree: the parent of each joint when the tree ([`KINECT_V2_BONES`],
/// undirected) is rooted at `root`.
fn tree_parents(root: BodyJoint) -> [Option<BodyJoint>; BodyJoint::COUNT] {
    let mut parent = [None; BodyJoint::COUNT];
    let mut seen = [false; BodyJoint::COUNT];
    let mut queue = std::collections::VecDeque::from([root]);
    seen[root.index()] = true;
    while let Some(j) = queue.pop_front() {
        for (a, b) in KINECT_V2_BONES {
            let other = if a == j {
                b
            } else if b == j {
                a
            } else {
                continue;
            };
            if !seen[other.index()] {
                seen[other.index()] = true;
                parent[other.index()] = Some(j);
                queue.push_back(other);
            }
        }
    }
    parent
}

/// The bones to draw for a skeleton whose source provides the joints marked in `present`
/// (indexed by [`BodyJoint::index`]): every present joint joined to its nearest present
/// ancestor in the Kinect v2 tree ([`KINECT_V2_BONES`]) rooted at the first present joint of
/// SpineBase, SpineMid, SpineShoulder, Neck, Head (else the first present joint). With all 25
/// joints these are the 24 Kinect bones; a layout without Neck and SpineMid (the 15-joint
/// IIT keypoints) gets Head–SpineShoulder and SpineShoulder–SpineBase instead, so the head
/// and the legs stay attached. No bone ends at a missing joint; the bones of `n` present
/// joints form one tree (`n − 1` bones).
pub fn skeleton_bones(present: &[bool; BodyJoint::COUNT]) -> Vec<(BodyJoint, BodyJoint)> {
    use BodyJoint::*;
    let root = [SpineBase, SpineMid, SpineShoulder, Neck, Head]
        .into_iter()
        .chain(BodyJoint::ALL)
        .find(|j| present[j.index()]);
    let Some(root) = root else {
        return Vec::new();
    };
    let parent = tree_parents(root);
    let mut bones = Vec::new();
    for j in BodyJoint::ALL {
        if j == root || !present[j.index()] {
            continue;
        }
        let mut p = parent[j.index()];
        while let Some(q) = p {
            if present[q.index()] {
                break;
            }
            p = parent[q.index()];
        }
        if let Some(q) = p {
            bones.push((q, j));
        }
    }
    bones
}

/// The joints a skeleton stream provides: those usable (finite, tracked or inferred) in at
/// least one of `skeletons`.
fn joints_provided<'s>(skeletons: impl Iterator<Item = &'s Skeleton>) -> [bool; BodyJoint::COUNT] {
    let mut present = [false; BodyJoint::COUNT];
    for s in skeletons {
        for j in BodyJoint::ALL {
            present[j.index()] |= joint_ok(s, j);
        }
    }
    present
}

fn joint_ok(s: &Skeleton, j: BodyJoint) -> bool {
    s.states[j.index()].is_usable() && s.positions[j.index()].iter().all(|v| v.is_finite())
}

/// The bones drawn for a run's person: the fused skeleton's, sensor A's and sensor B's, each
/// from the joints its stream provides ([`skeleton_bones`]).
struct PersonBones {
    fused: Vec<(BodyJoint, BodyJoint)>,
    sensors: [Vec<(BodyJoint, BodyJoint)>; 2],
}

impl PersonBones {
    fn of(run: &RunResult) -> Self {
        let sensor = |k: usize| {
            skeleton_bones(&joints_provided(
                run.sensor_views
                    .iter()
                    .filter_map(|v| v.get(k).and_then(|s| s.as_ref())),
            ))
        };
        Self {
            fused: skeleton_bones(&joints_provided(run.ticks.iter().map(|t| &t.fused))),
            sensors: [sensor(0), sensor(1)],
        }
    }
}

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
/// and the fused skeleton, each with its own bones.
fn draw_person<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    run: &RunResult,
    bones: &PersonBones,
    tick_index: usize,
) -> Result<(), String> {
    if let Some(views) = run.sensor_views.get(tick_index) {
        for ((s, c), b) in views
            .iter()
            .zip([palette::SENSOR_A, palette::SENSOR_B])
            .zip(&bones.sensors)
        {
            if let Some(s) = s {
                draw_skeleton(area, fit, s, b, c.mix(0.7), 1)?;
            }
        }
    }
    draw_skeleton(
        area,
        fit,
        &run.ticks[tick_index].fused,
        &bones.fused,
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

/// Draws the legend ([`scene_legend`]) along the bottom of a frame `w` × `h` px, wrapped
/// into rows ([`legend_layout`]). Returns the number of entries.
fn draw_scene_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    run: &RunResult,
    (w, h): (u32, u32),
) -> Result<usize, String> {
    let lf = overlay_font_px(h).2;
    let entries = scene_legend(run);
    let layout = legend_layout(&entries, w, lf);
    let rows = layout.last().map_or(0, |&(_, _, r)| r + 1);
    let row_h = (lf * 1.3) as i32;
    let y0 = h as i32 - 4 - rows as i32 * row_h;
    for &(i, x, row) in &layout {
        let (label, symbol) = entries[i];
        let y = y0 + row as i32 * row_h;
        let mid = y + row_h / 2;
        match symbol {
            Symbol::Line(c, width) => draw_on(
                area,
                &PathElement::new(vec![(x, mid), (x + 18, mid)], c.stroke_width(width)),
            )?,
            Symbol::Dot(c) => draw_on(area, &Circle::new((x + 9, mid), 5, c.filled()))?,
            Symbol::Square(c) => draw_on(
                area,
                &Rectangle::new([(x + 5, mid - 4), (x + 13, mid + 4)], c.filled()),
            )?,
            Symbol::Disc(c) => {
                draw_on(area, &Circle::new((x + 9, mid), 7, c.mix(0.3).filled()))?;
                draw_on(area, &Circle::new((x + 9, mid), 7, c.stroke_width(1)))?;
            }
            Symbol::Triad => {
                for (k, c) in [palette::AXIS_X, palette::AXIS_Y, palette::AXIS_Z]
                    .iter()
                    .enumerate()
                {
                    let yk = mid - 4 + 4 * k as i32;
                    draw_on(
                        area,
                        &PathElement::new(vec![(x, yk), (x + 18, yk)], c.stroke_width(2)),
                    )?;
                }
            }
        }
        draw_on(
            area,
            &Text::new(label, (x + 22, mid - (lf * 0.55) as i32), font(lf)),
        )?;
    }
    Ok(entries.len())
}

/// Draws one frame of the scene into `area`. Returns the number of legend entries.
fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    workspace: &Workspace,
    (run, bones): (&RunResult, &PersonBones),
    tick_index: usize,
    caption: &str,
) -> Result<usize, String> {
    let (w, h) = area.dim_in_pixel();
    let (fc, fs, _) = overlay_font_px(h);
    let t = &run.ticks[tick_index];
    draw_workspace(area, fit, workspace, run.meeting_index(), fs)?;
    // Robot and person, farther one first (painter's order).
    let robot_depth = mean_depth(fit, t.link_origins_in_world.iter().map(xyz));
    let human_depth = mean_depth(fit, usable_joints(&t.fused));
    if robot_depth < human_depth {
        draw_robot(area, fit, t)?;
        draw_person(area, fit, run, bones, tick_index)?;
    } else {
        draw_person(area, fit, run, bones, tick_index)?;
        draw_robot(area, fit, t)?;
    }
    draw_frames_and_markers(area, fit, t, fs)?;
    // Caption and two status lines.
    draw_on(area, &Text::new(caption.to_string(), (8, 6), font(fc)))?;
    for (k, line) in status_lines(run, tick_index).into_iter().enumerate() {
        let y = 6 + (fc * 1.25) as i32 + (k as f64 * fs * 1.25) as i32;
        draw_on(area, &Text::new(line, (8, y), font(fs)))?;
    }
    draw_scene_legend(area, run, (w, h))
}

/// The two status lines of a frame: the time (s, and t/T from the reach onset as in
/// Fig. 9(c)) with the tool–hand distance, then what the controller is doing.
pub(crate) fn status_lines(run: &RunResult, tick_index: usize) -> [String; 2] {
    let t = &run.ticks[tick_index];
    let onset = run.metrics.hand_stop_time_s - run.metrics.reach_duration_s;
    let onset = if onset.is_finite() { onset } else { 0.0 };
    [
        format!(
            "t = {:.2} s (t/T = {:.2})   d = {:.3} m",
            t.t_s,
            (t.t_s - onset) / reach_duration_s(run),
            t.distance_m
        ),
        status_text(t.status).to_string(),
    ]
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

/// Draws skeleton `s` with `bones` (each only when both its joints are usable in this
/// frame) and a circle for the head.
fn draw_skeleton<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fit: &Fit,
    s: &Skeleton,
    bones: &[(BodyJoint, BodyJoint)],
    color: RGBAColor,
    width: u32,
) -> Result<(), String> {
    for &(a, b) in bones {
        if joint_ok(s, a) && joint_ok(s, b) {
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
    if joint_ok(s, BodyJoint::Head) {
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
        let bones = PersonBones::of(self.run);
        let mut n = 0;
        for (panel, (name, i)) in panels.iter().zip(&self.moments) {
            let (w, h) = panel.dim_in_pixel();
            let (top, bottom) = frame_margins(self.run, (w, h));
            let fit = Fit::new(self.camera, bounds, (w, h), top, bottom);
            let caption = format!(
                "{}, {:.1} T: {name}",
                TestKey::of(self.run).title(),
                self.run.speed_factor
            );
            n = draw_frame(
                panel,
                &fit,
                self.workspace,
                (self.run, &bones),
                *i,
                &caption,
            )?;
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

/// The frames of a run's animation and how long each is shown, so that it plays in real
/// time: `(tick index, delay in 1/100 s)`. GIF delays are whole hundredths of a second, so
/// the frames are not every k-th tick: the run's duration `D = t_last − t_first`, rounded to
/// `D_cs` hundredths, is cut into `N` intervals at `b_k = round(k · D_cs / N)`; frame `k`
/// shows the tick nearest `t_first + b_k / 100` (the last frame the last tick) for
/// `b_{k+1} − b_k`. The delays therefore sum to `D_cs` (within 5 ms of `D`).
/// `N = min(max_frames, ticks, D_cs / 2)` (at least 1): no frame is shorter than 20 ms
/// (browsers slow shorter delays down to 100 ms) nor repeats a tick.
pub(crate) fn gif_frame_plan(tick_times_s: &[f64], max_frames: usize) -> Vec<(usize, u16)> {
    let n = tick_times_s.len();
    if n == 0 {
        return Vec::new();
    }
    let t0 = tick_times_s[0];
    let d = (tick_times_s[n - 1] - t0).max(0.0);
    let d_cs = (d * 100.0).round() as u64;
    let frames = (max_frames.max(1) as u64)
        .min(n as u64)
        .min(d_cs / 2)
        .max(1);
    let boundary = |k: u64| ((k * d_cs) as f64 / frames as f64).round() as u64;
    let nearest = |t: f64| {
        let i = tick_times_s.partition_point(|&x| x < t);
        if i == 0 {
            0
        } else if i >= n {
            n - 1
        } else if (tick_times_s[i] - t).abs() < (t - tick_times_s[i - 1]).abs() {
            i
        } else {
            i - 1
        }
    };
    (0..frames)
        .map(|k| {
            let tick = if k + 1 == frames && frames > 1 {
                n - 1
            } else {
                nearest(t0 + boundary(k) as f64 / 100.0)
            };
            let delay = (boundary(k + 1) - boundary(k)).min(u64::from(u16::MAX)) as u16;
            (tick, delay.max(1))
        })
        .collect()
}

/// Writes an animated GIF of `run` (looping, no hold at the end), at most `max_frames`
/// frames played in real time. GIF delays are whole hundredths of a second, so the frames are
/// not every k-th tick: the run's duration `D`, rounded to `D_cs` hundredths, is cut into
/// `N = min(max_frames, ticks, D_cs / 2)` intervals at `b_k = round(k · D_cs / N)`; frame `k`
/// shows the tick nearest `t_first + b_k / 100` (the last frame the last tick) for
/// `b_{k+1} − b_k`, so the delays sum to `D` within 5 ms and no frame is shorter than 20 ms.
/// Returns the number of frames.
///
/// # Errors
/// [`ReportError`] naming the file when the workspace is invalid, the run is empty, the
/// size does not fit a GIF (1–65535 px) or drawing/encoding fails.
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
    let (Ok(gw), Ok(gh)) = (u16::try_from(size.0), u16::try_from(size.1)) else {
        return Err(ReportError::invalid(
            gif,
            format!("GIF size {size:?} exceeds 65535 px"),
        ));
    };
    if size.0 < 16 || size.1 < 16 {
        return Err(ReportError::invalid(
            gif,
            format!("GIF size {size:?} is too small"),
        ));
    }
    let times: Vec<f64> = run.ticks.iter().map(|t| t.t_s).collect();
    let plan = gif_frame_plan(&times, max_frames);
    let enc_err = |e: gif::EncodingError| ReportError::render(gif, e);
    let file = std::fs::File::create(gif).map_err(|e| ReportError::io(gif, e))?;
    let mut encoder =
        gif::Encoder::new(std::io::BufWriter::new(file), gw, gh, &[]).map_err(enc_err)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(enc_err)?;
    let bounds = run_bounds(&camera, workspace, &run.ticks);
    let (top, bottom) = frame_margins(run, size);
    let fit = Fit::new(camera, bounds, size, top, bottom);
    let bones = PersonBones::of(run);
    let caption = format!("{}, {:.1} T", TestKey::of(run).title(), run.speed_factor);
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    for &(i, delay_cs) in &plan {
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            root.fill(&WHITE).map_err(|e| ReportError::render(gif, e))?;
            draw_frame(&root, &fit, workspace, (run, &bones), i, &caption)
                .map_err(|m| ReportError::render(gif, m))?;
            root.present().map_err(|e| ReportError::render(gif, e))?;
        }
        let mut frame = gif::Frame::from_rgb_speed(gw, gh, &buf, 10);
        frame.delay = delay_cs;
        encoder.write_frame(&frame).map_err(enc_err)?;
    }
    Ok(plan.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticSpec, synthetic_run};
    use BodyJoint::*;

    fn layout(joints: &[BodyJoint]) -> [bool; BodyJoint::COUNT] {
        let mut p = [false; BodyJoint::COUNT];
        for j in joints {
            p[j.index()] = true;
        }
        p
    }

    /// The joints of the IIT reaching recordings (OpenPose keypoints): no Neck, SpineMid,
    /// hands, feet, hand tips or thumbs.
    const IIT_15: [BodyJoint; 15] = [
        Head,
        SpineShoulder,
        ShoulderLeft,
        ShoulderRight,
        ElbowLeft,
        ElbowRight,
        WristLeft,
        WristRight,
        SpineBase,
        HipLeft,
        HipRight,
        KneeLeft,
        KneeRight,
        AnkleLeft,
        AnkleRight,
    ];

    /// Number of connected components of the graph (joints of `present`, `bones`).
    fn components(present: &[bool; BodyJoint::COUNT], bones: &[(BodyJoint, BodyJoint)]) -> usize {
        let mut root: Vec<usize> = (0..BodyJoint::COUNT).collect();
        fn find(r: &mut [usize], i: usize) -> usize {
            if r[i] == i {
                i
            } else {
                let f = find(r, r[i]);
                r[i] = f;
                f
            }
        }
        for &(a, b) in bones {
            let (ra, rb) = (find(&mut root, a.index()), find(&mut root, b.index()));
            root[ra] = rb;
        }
        let mut roots: Vec<usize> = (0..BodyJoint::COUNT)
            .filter(|&i| present[i])
            .map(|i| find(&mut root, i))
            .collect();
        roots.sort_unstable();
        roots.dedup();
        roots.len()
    }

    #[test]
    fn the_15_joint_layout_keeps_head_and_legs_attached_and_draws_no_missing_joint() {
        let present = layout(&IIT_15);
        let bones = skeleton_bones(&present);
        // A tree over the 15 joints.
        assert_eq!(bones.len(), 14, "{bones:?}");
        assert_eq!(components(&present, &bones), 1, "{bones:?}");
        for (a, b) in &bones {
            assert!(present[a.index()] && present[b.index()], "bone {a:?}–{b:?}");
        }
        let has = |a: BodyJoint, b: BodyJoint| bones.contains(&(a, b)) || bones.contains(&(b, a));
        // The head hangs on the chest (no Neck), the chest on the pelvis (no SpineMid).
        assert!(has(SpineShoulder, Head));
        assert!(has(SpineBase, SpineShoulder));
        for (hip, knee, ankle) in [
            (HipLeft, KneeLeft, AnkleLeft),
            (HipRight, KneeRight, AnkleRight),
        ] {
            assert!(has(SpineBase, hip) && has(hip, knee) && has(knee, ankle));
        }
        for (sh, el, wr) in [
            (ShoulderLeft, ElbowLeft, WristLeft),
            (ShoulderRight, ElbowRight, WristRight),
        ] {
            assert!(has(SpineShoulder, sh) && has(sh, el) && has(el, wr));
        }
    }

    #[test]
    fn the_full_layout_gives_the_kinect_bones_and_the_upper_body_stays_one_tree() {
        let all = [true; BodyJoint::COUNT];
        let mut bones: Vec<_> = skeleton_bones(&all)
            .into_iter()
            .map(|(a, b)| if a < b { (a, b) } else { (b, a) })
            .collect();
        let mut kinect: Vec<_> = KINECT_V2_BONES
            .iter()
            .map(|&(a, b)| if a < b { (a, b) } else { (b, a) })
            .collect();
        bones.sort_unstable();
        kinect.sort_unstable();
        assert_eq!(bones, kinect);
        // An upper body without SpineBase: the tree is rooted at SpineMid and stays one
        // tree, the hips hanging on SpineMid.
        let upper = layout(&[
            SpineMid,
            SpineShoulder,
            Neck,
            Head,
            ShoulderLeft,
            ShoulderRight,
            ElbowLeft,
            ElbowRight,
            WristLeft,
            WristRight,
            HipLeft,
            HipRight,
        ]);
        let b = skeleton_bones(&upper);
        assert_eq!(b.len(), 11);
        assert!(b.contains(&(SpineMid, HipLeft)) && b.contains(&(SpineMid, HipRight)));
        assert_eq!(components(&upper, &b), 1);
        assert!(skeleton_bones(&[false; BodyJoint::COUNT]).is_empty());
    }

    #[test]
    fn frame_delays_sum_to_the_run_duration_within_one_frame() {
        // 30 Hz ticks over 4.63 s: the case the issue measured (44 × 130 ms = 5.72 s).
        let times: Vec<f64> = (0..=139).map(|k| k as f64 / 30.0).collect();
        let d = times[139] - times[0];
        for max_frames in [1, 8, 45, 60, 1000] {
            let plan = gif_frame_plan(&times, max_frames);
            assert!(!plan.is_empty() && plan.len() <= max_frames.min(times.len()));
            let sum_s: f64 = plan.iter().map(|&(_, c)| f64::from(c) / 100.0).sum();
            let frame_s = d / plan.len() as f64;
            assert!(
                (sum_s - d).abs() <= 0.005 + 1e-9,
                "{max_frames}: {sum_s} vs {d}"
            );
            assert!((sum_s - d).abs() < frame_s);
            assert!(plan.iter().all(|&(_, c)| c >= 2), "{plan:?}");
            // Frames in time order, first the first tick, last the last tick, and each frame
            // shows the tick of its start time to within a tick.
            assert_eq!(plan[0].0, 0);
            if plan.len() > 1 {
                assert_eq!(plan.last().unwrap().0, 139);
            }
            let mut start = 0.0;
            for (k, &(tick, c)) in plan.iter().enumerate() {
                if k + 1 < plan.len() {
                    assert!((times[tick] - start).abs() <= 1.0 / 60.0 + 1e-9);
                }
                start += f64::from(c) / 100.0;
            }
        }
        assert!(gif_frame_plan(&[], 10).is_empty());
        assert_eq!(gif_frame_plan(&[0.0], 10), vec![(0, 1)]);
    }

    #[test]
    fn the_overlay_is_readable_and_the_legend_explains_every_line() {
        let ws = Workspace::default();
        let run = synthetic_run(&ws, 1, 1.0, &SyntheticSpec::quick());
        let default_gif = crate::RenderOptions::default().gif_px;
        let (fc, fs, fl) = overlay_font_px(default_gif.1);
        assert!(fc >= 14.0 && fs >= 12.0 && fl >= 12.0, "{fc} {fs} {fl}");
        // The status lines fit the GIF's width (DejaVu Sans: at most 0.62 em per character).
        for i in [0, run.ticks.len() - 1] {
            for line in status_lines(&run, i) {
                assert!(
                    8.0 + line.chars().count() as f64 * 0.62 * fs <= f64::from(default_gif.0),
                    "{line}"
                );
            }
        }
        // The thin sensor skeletons are in the legend when drawn, and every entry is placed.
        let legend = scene_legend(&run);
        let colors: Vec<Symbol> = legend.iter().map(|e| e.1).collect();
        assert!(colors.contains(&Symbol::Line(palette::SENSOR_A, 1)));
        assert!(colors.contains(&Symbol::Line(palette::SENSOR_B, 1)));
        assert!(colors.contains(&Symbol::Line(palette::HUMAN, 3)));
        assert!(colors.contains(&Symbol::Line(palette::ROBOT, 6)));
        assert!(colors.contains(&Symbol::Triad));
        let placed = legend_layout(&legend, default_gif.0, fl);
        assert_eq!(placed.len(), legend.len());
        for &(i, x, _) in &placed {
            assert!(x + legend_entry_width(legend[i].0, fl) <= default_gif.0 as i32 + 10);
        }
        let mut without = run.clone();
        without.sensor_views.clear();
        assert!(scene_legend(&without).iter().all(|e| !matches!(
            e.1,
            Symbol::Line(c, _) if c == palette::SENSOR_A || c == palette::SENSOR_B
        )));
    }
}
