//! Builders of Foxglove's built-in messages (`foxglove::messages`) from handover's
//! vocabulary. Pure functions: no channel, no clock.
//!
//! Every entity is in the frame `world` = F_R (the robot base on the table top, z up), in
//! metres; entities have lifetime 0 (they stay until the next message with the same `id`
//! replaces them).

use foxglove::messages as fg;
use handover_core::{BodyJoint, KINECT_V2_BONES, Skeleton, UnitQuaternion, Workspace};

/// The frame every entity is drawn in: F_R.
pub const WORLD_FRAME: &str = "world";

/// An RGB colour (0–255 per channel), the same palette as the offline figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// The palette (the same values as `handover_report::palette`).
pub mod palette {
    use super::Rgb;
    /// Robot links.
    pub const ROBOT: Rgb = Rgb(242, 121, 0);
    /// Robot joints.
    pub const ROBOT_JOINT: Rgb = Rgb(90, 90, 90);
    /// The fused skeleton.
    pub const HUMAN: Rgb = Rgb(52, 73, 94);
    /// Sensor views, in order (sensor A, sensor B, then repeating).
    pub const SENSORS: [Rgb; 2] = [Rgb(0, 170, 170), Rgb(200, 120, 200)];
    /// The true hand.
    pub const HAND: Rgb = Rgb(230, 0, 126);
    /// The tool (F_e).
    pub const TOOL: Rgb = Rgb(20, 20, 20);
    /// V_OS.
    pub const OS_SPHERE: Rgb = Rgb(150, 150, 150);
    /// The table.
    pub const TABLE: Rgb = Rgb(181, 148, 110);
    /// The meeting spheres V_MP 1…4 (the test colours of the figures).
    pub const MEETING: [Rgb; 4] = [
        Rgb(214, 39, 40),
        Rgb(44, 160, 44),
        Rgb(31, 119, 180),
        Rgb(148, 103, 189),
    ];
    /// The target the controller follows.
    pub const TARGET: Rgb = Rgb(230, 0, 126);
}

/// `c` with opacity `a` (0 transparent … 1 opaque) as a Foxglove colour (channels in 0..1).
pub fn color(c: Rgb, a: f64) -> fg::Color {
    fg::Color {
        r: f64::from(c.0) / 255.0,
        g: f64::from(c.1) / 255.0,
        b: f64::from(c.2) / 255.0,
        a: a.clamp(0.0, 1.0),
    }
}

/// True when every coordinate is finite.
pub fn finite(p: [f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

fn point(p: [f64; 3]) -> fg::Point3 {
    fg::Point3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn vector(p: [f64; 3]) -> fg::Vector3 {
    fg::Vector3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// A Foxglove quaternion from `[x, y, z, w]`.
pub fn quaternion(q: [f64; 4]) -> fg::Quaternion {
    fg::Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// A pose at position `p` (m) with orientation `q` (`[x, y, z, w]`).
pub fn pose(p: [f64; 3], q: [f64; 4]) -> fg::Pose {
    fg::Pose {
        position: Some(vector(p)),
        orientation: Some(quaternion(q)),
    }
}

/// A sphere of diameter `diameter_m` centred at `p` (m).
pub fn sphere(p: [f64; 3], diameter_m: f64, c: Rgb, a: f64) -> fg::SpherePrimitive {
    fg::SpherePrimitive {
        pose: Some(pose(p, IDENTITY)),
        size: Some(vector([diameter_m; 3])),
        color: Some(color(c, a)),
    }
}

/// An entity `id` in [`WORLD_FRAME`] at `timestamp`, lifetime 0 (kept until replaced).
pub fn entity(id: &str, timestamp: fg::Timestamp) -> fg::SceneEntity {
    fg::SceneEntity {
        timestamp: Some(timestamp),
        frame_id: WORLD_FRAME.to_string(),
        id: id.to_string(),
        lifetime: Some(fg::Duration::new(0, 0)),
        frame_locked: false,
        ..Default::default()
    }
}

/// A scene update that holds `entities` and deletes nothing.
pub fn scene_update(entities: Vec<fg::SceneEntity>) -> fg::SceneUpdate {
    fg::SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// The robot: the link origins in F_R joined by a line strip (2 cm), a sphere at every
/// origin (5 cm; 12 cm at the base), and the tool `tool_m` as a 5 cm cube oriented by
/// `tool_xyzw`. Non-finite origins are skipped.
pub fn robot_entity(
    timestamp: fg::Timestamp,
    link_origins_m: &[[f64; 3]],
    tool_m: [f64; 3],
    tool_xyzw: Option<[f64; 4]>,
) -> fg::SceneEntity {
    let pts: Vec<[f64; 3]> = link_origins_m
        .iter()
        .copied()
        .filter(|p| finite(*p))
        .collect();
    let mut e = entity("robot", timestamp);
    if pts.len() >= 2 {
        e.lines.push(fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineStrip as i32,
            pose: Some(pose([0.0; 3], IDENTITY)),
            thickness: 0.02,
            scale_invariant: false,
            points: pts.iter().map(|p| point(*p)).collect(),
            color: Some(color(palette::ROBOT, 1.0)),
            colors: Vec::new(),
            indices: Vec::new(),
        });
    }
    for (i, p) in pts.iter().enumerate() {
        let d = if i == 0 { 0.12 } else { 0.05 };
        e.spheres.push(sphere(*p, d, palette::ROBOT_JOINT, 1.0));
    }
    if finite(tool_m) {
        e.cubes.push(fg::CubePrimitive {
            pose: Some(pose(tool_m, tool_xyzw.unwrap_or(IDENTITY))),
            size: Some(vector([0.05; 3])),
            color: Some(color(palette::TOOL, 1.0)),
        });
    }
    e
}

/// A skeleton in F_R: its bones ([`KINECT_V2_BONES`] whose two joints are usable and
/// finite) as one line list (2.5 cm) through every usable joint, and spheres at the head
/// (18 cm) and the hands (5 cm).
pub fn skeleton_entity(
    id: &str,
    timestamp: fg::Timestamp,
    s: &Skeleton,
    c: Rgb,
) -> fg::SceneEntity {
    let xyz = |j: BodyJoint| {
        let p = &s.positions[j.index()];
        [p.x, p.y, p.z]
    };
    let ok = |j: BodyJoint| s.states[j.index()].is_usable() && finite(xyz(j));
    let mut index_of = [u32::MAX; BodyJoint::COUNT];
    let mut points = Vec::new();
    let mut e = entity(id, timestamp);
    for j in BodyJoint::ALL {
        if ok(j) {
            index_of[j.index()] = points.len() as u32;
            points.push(point(xyz(j)));
            let d = match j {
                BodyJoint::Head => 0.18,
                BodyJoint::HandLeft | BodyJoint::HandRight => 0.05,
                // The other joints are the line list's vertices: spheres there would triple
                // the size of a recording for little gain.
                _ => continue,
            };
            e.spheres.push(sphere(xyz(j), d, c, 0.8));
        }
    }
    let mut indices = Vec::new();
    for (a, b) in KINECT_V2_BONES {
        if ok(a) && ok(b) {
            indices.push(index_of[a.index()]);
            indices.push(index_of[b.index()]);
        }
    }
    if !indices.is_empty() {
        e.lines.push(fg::LinePrimitive {
            r#type: fg::line_primitive::Type::LineList as i32,
            pose: Some(pose([0.0; 3], IDENTITY)),
            thickness: 0.025,
            scale_invariant: false,
            points,
            color: Some(color(c, 1.0)),
            colors: Vec::new(),
            indices,
        });
    }
    e
}

/// The workspace: V_OS (translucent grey sphere of radius R_OS), the meeting spheres V_MP
/// (translucent, in the test colours, `active` more opaque) with a label `V_MP i`, and the
/// table (a cube).
pub fn workspace_entity(
    timestamp: fg::Timestamp,
    workspace: &Workspace,
    active: Option<usize>,
) -> fg::SceneEntity {
    let xyz = |p: &handover_core::Point3| [p.x, p.y, p.z];
    let mut e = entity("workspace", timestamp);
    let os = &workspace.operational_sphere;
    e.spheres.push(sphere(
        xyz(&os.center_m),
        2.0 * os.radius_m,
        palette::OS_SPHERE,
        0.15,
    ));
    for (i, mp) in workspace.meeting_spheres.iter().enumerate() {
        let a = if active == Some(i) { 0.40 } else { 0.20 };
        let c = xyz(&mp.center_m);
        let rgb = palette::MEETING[i % palette::MEETING.len()];
        e.spheres.push(sphere(c, 2.0 * mp.radius_m, rgb, a));
        e.texts.push(fg::TextPrimitive {
            pose: Some(pose([c[0], c[1], c[2] + mp.radius_m + 0.03], IDENTITY)),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Some(color(rgb, 1.0)),
            text: format!("V_MP {}", i + 1),
        });
    }
    let (lo, hi) = workspace.table.bounds_m();
    let c = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
    let s = [0, 1, 2].map(|k| (hi[k] - lo[k]).abs());
    e.cubes.push(fg::CubePrimitive {
        pose: Some(pose(c, IDENTITY)),
        size: Some(vector(s)),
        color: Some(color(palette::TABLE, 0.6)),
    });
    e
}

/// The target the controller follows (6 cm sphere), the true hand when known (4 cm, more
/// transparent) and the tool (3 cm). An entity with no sphere when nothing is known.
pub fn target_entity(
    timestamp: fg::Timestamp,
    target_m: Option<[f64; 3]>,
    hand_true_m: Option<[f64; 3]>,
    tool_m: [f64; 3],
) -> fg::SceneEntity {
    let mut e = entity("target", timestamp);
    if let Some(t) = target_m.filter(|p| finite(*p)) {
        e.spheres.push(sphere(t, 0.06, palette::TARGET, 0.9));
    }
    if let Some(h) = hand_true_m.filter(|p| finite(*p)) {
        e.spheres.push(sphere(h, 0.04, palette::HAND, 0.5));
    }
    if finite(tool_m) {
        e.spheres.push(sphere(tool_m, 0.03, palette::TOOL, 1.0));
    }
    e
}

/// `/tf`: `world → base` (identity: F_R is at the base) and `base → tool` (F_e at `tool_m`,
/// rotated by `tool_xyzw`, identity when unknown).
pub fn frame_transforms(
    timestamp: fg::Timestamp,
    tool_m: [f64; 3],
    tool_xyzw: Option<[f64; 4]>,
) -> fg::FrameTransforms {
    let tf = |parent: &str, child: &str, t: [f64; 3], q: [f64; 4]| fg::FrameTransform {
        timestamp: Some(timestamp),
        parent_frame_id: parent.to_string(),
        child_frame_id: child.to_string(),
        translation: Some(vector(t)),
        rotation: Some(quaternion(q)),
    };
    let mut transforms = vec![tf(WORLD_FRAME, "base", [0.0; 3], IDENTITY)];
    if finite(tool_m) {
        transforms.push(tf("base", "tool", tool_m, tool_xyzw.unwrap_or(IDENTITY)));
    }
    fg::FrameTransforms { transforms }
}

/// `[x, y, z, w]` of a nalgebra unit quaternion.
pub fn xyzw(q: &UnitQuaternion) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}
