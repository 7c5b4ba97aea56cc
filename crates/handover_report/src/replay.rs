//! The MCAP replay for Foxglove: one file for all runs, JSON-encoded messages with
//! `jsonschema` schemas, Foxglove's published types for the 3-D panel.
//!
//! # Clock
//! Runs are laid one after the other on one timeline: run *k* starts at `offset_k` and a
//! tick at simulation time `t` is logged at `log_time = publish_time = offset_k + t` (ns).
//! `offset_0 = 0` and `offset_{k+1} = offset_k + duration_k + 1 s`. The offsets are in the
//! `/run` topic (one message per run) and in the MCAP metadata record `handover.runs`.
//!
//! # Topics
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` | `world → base` (identity: F_R is at the base), `base → tool` (F_e), `world → hand` |
//! | `/robot` | `foxglove.SceneUpdate` | links as cylinders between the link origins, joints as spheres |
//! | `/human/fused` | `foxglove.SceneUpdate` | the fused skeleton: bones (line list) and joints (spheres) |
//! | `/human/sensor_a`, `/human/sensor_b` | `foxglove.SceneUpdate` | each sensor's view, only when the runs carry them |
//! | `/volumes` | `foxglove.SceneUpdate` | V_OS and V_MP (translucent spheres), the table; at run start and every second |
//! | `/targets` | `foxglove.SceneUpdate` | the true hand, the fused hand, the tool |
//! | `/joint_states` | `handover.JointState` | q, q̇ |
//! | `/controller/status` | `handover.ControllerStatus` | status, distances, speeds |
//! | `/run` | `handover.RunInfo` | one message at each run's start |
//!
//! Chunks are uncompressed (the `mcap` crate is built without its C compressors).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use handover_core::{
    BodyJoint, KINECT_V2_BONES, Skeleton, TickRecord, UnitQuaternion, Vector3, Workspace,
};
use handover_results::RunResult;
use mcap::records::MessageHeader;
use plotters::style::RGBColor;
use serde_json::{Value, json};

use crate::ReportError;
use crate::palette;
use crate::runs::{check_input, xyz};
use crate::schemas;
use crate::types::ReplaySummary;

/// Topics always present in the replay (sensor topics are added when runs carry views).
pub const REPLAY_TOPICS: [&str; 8] = [
    "/tf",
    "/robot",
    "/human/fused",
    "/volumes",
    "/targets",
    "/joint_states",
    "/controller/status",
    "/run",
];

const GAP_NS: u64 = 1_000_000_000;

fn time_json(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Rounds to 0.1 mm (positions) so the JSON stays short; far below the sensor noise.
fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

fn v3(p: [f64; 3]) -> Value {
    json!({"x": r4(p[0]), "y": r4(p[1]), "z": r4(p[2])})
}

fn quat(q: &UnitQuaternion) -> Value {
    let r6 = |v: f64| (v * 1e6).round() / 1e6;
    json!({"x": r6(q.i), "y": r6(q.j), "z": r6(q.k), "w": r6(q.w)})
}

fn identity() -> Value {
    json!({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0})
}

fn color(c: RGBColor, a: f64) -> Value {
    let r3 = |v: f64| (v * 1e3).round() / 1e3;
    let [r, g, b, a] = palette::rgba01(c, a);
    json!({"r": r3(r), "g": r3(g), "b": r3(b), "a": r3(a)})
}

fn pose(p: [f64; 3], q: Value) -> Value {
    json!({"position": v3(p), "orientation": q})
}

fn sphere(p: [f64; 3], diameter: f64, c: RGBColor, a: f64) -> Value {
    json!({"pose": pose(p, identity()), "size": v3([diameter; 3]), "color": color(c, a)})
}

fn finite(p: [f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// An entity with every primitive array present (Foxglove expects them).
fn entity(id: &str, ns: u64, mut prims: BTreeMap<&'static str, Vec<Value>>) -> Value {
    let mut e = json!({
        "timestamp": time_json(ns),
        "frame_id": "world",
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": [],
    });
    for key in [
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ] {
        e[key] = Value::Array(prims.remove(key).unwrap_or_default());
    }
    e
}

fn scene_update(entities: Vec<Value>) -> Value {
    json!({"deletions": [], "entities": entities})
}

fn robot_entity(t: &TickRecord, ns: u64) -> Value {
    let mut cylinders = Vec::new();
    let mut spheres = Vec::new();
    let pts: Vec<[f64; 3]> = t
        .link_origins_in_world
        .iter()
        .map(xyz)
        .filter(|p| finite(*p))
        .collect();
    for pair in pts.windows(2) {
        let (a, b) = (Vector3::from(pair[0]), Vector3::from(pair[1]));
        let d = b - a;
        let len = d.norm();
        if len < 1e-6 {
            continue;
        }
        let q = UnitQuaternion::rotation_between(&Vector3::z(), &d).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        let c = (a + b) / 2.0;
        cylinders.push(json!({
            "pose": pose([c.x, c.y, c.z], quat(&q)),
            "size": v3([0.09, 0.09, len]),
            "bottom_scale": 1.0, "top_scale": 1.0,
            "color": color(palette::ROBOT, 1.0)
        }));
    }
    // Joint spheres only at the base and the wrist/tool end: enough to read the arm while
    // keeping each message small (cylinders carry the links).
    if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
        spheres.push(sphere(*first, 0.14, palette::ROBOT_JOINT, 1.0));
        spheres.push(sphere(*last, 0.06, palette::ROBOT_JOINT, 1.0));
    }
    entity(
        "robot",
        ns,
        BTreeMap::from([("cylinders", cylinders), ("spheres", spheres)]),
    )
}

fn skeleton_entity(id: &str, s: &Skeleton, c: RGBColor, ns: u64) -> Value {
    let ok = |j: BodyJoint| s.states[j.index()].is_usable() && finite(xyz(&s.positions[j.index()]));
    // Each usable joint once; the bones index into them (LINE_LIST with indices).
    let mut index_of = [usize::MAX; BodyJoint::COUNT];
    let mut points = Vec::new();
    for j in BodyJoint::ALL {
        if ok(j) {
            index_of[j.index()] = points.len();
            points.push(v3(xyz(&s.positions[j.index()])));
        }
    }
    let mut indices = Vec::new();
    for (a, b) in KINECT_V2_BONES {
        if ok(a) && ok(b) {
            indices.push(index_of[a.index()]);
            indices.push(index_of[b.index()]);
        }
    }
    let mut spheres = Vec::new();
    for (j, d) in [
        (BodyJoint::Head, 0.18),
        (BodyJoint::HandRight, 0.05),
        (BodyJoint::HandLeft, 0.05),
    ] {
        if ok(j) {
            spheres.push(sphere(xyz(&s.positions[j.index()]), d, c, 0.8));
        }
    }
    let line = json!({
        "type": 2,
        "pose": pose([0.0; 3], identity()),
        "thickness": 0.025,
        "scale_invariant": false,
        "points": points,
        "color": color(c, 1.0),
        "colors": [],
        "indices": indices
    });
    entity(
        id,
        ns,
        BTreeMap::from([("lines", vec![line]), ("spheres", spheres)]),
    )
}

fn volumes_entity(workspace: &Workspace, active_sphere: usize, ns: u64) -> Value {
    let os = &workspace.operational_sphere;
    let mut spheres = vec![sphere(
        xyz(&os.center_m),
        2.0 * os.radius_m,
        palette::OS_SPHERE,
        0.15,
    )];
    let mut texts = Vec::new();
    for (i, mp) in workspace.meeting_spheres.iter().enumerate() {
        let a = if i == active_sphere { 0.40 } else { 0.20 };
        let c = xyz(&mp.center_m);
        spheres.push(sphere(c, 2.0 * mp.radius_m, palette::test_color(i + 1), a));
        texts.push(json!({
            "pose": pose([c[0], c[1], c[2] + mp.radius_m + 0.03], identity()),
            "billboard": true, "font_size": 14.0, "scale_invariant": true,
            "color": color(palette::test_color(i + 1), 1.0),
            "text": format!("V_MP {}", i + 1)
        }));
    }
    let (lo, hi) = workspace.table.bounds_m();
    let c = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
    let s = [0, 1, 2].map(|k| (hi[k] - lo[k]).abs());
    let cubes = vec![
        json!({"pose": pose(c, identity()), "size": v3(s), "color": color(palette::TABLE, 0.6)}),
    ];
    entity(
        "volumes",
        ns,
        BTreeMap::from([("spheres", spheres), ("texts", texts), ("cubes", cubes)]),
    )
}

fn targets_entity(t: &TickRecord, ns: u64) -> Value {
    let mut spheres = vec![sphere(xyz(&t.hand_true_in_world), 0.06, palette::HAND, 0.9)];
    if let Some(h) = &t.hand_in_world {
        spheres.push(sphere(xyz(h), 0.04, palette::HUMAN, 0.9));
    }
    let cubes = vec![json!({
        "pose": pose(xyz(&t.tool_in_world), quat(&t.tool_rotation_in_world)),
        "size": v3([0.05, 0.05, 0.05]),
        "color": color(palette::TOOL, 1.0)
    })];
    entity(
        "targets",
        ns,
        BTreeMap::from([("spheres", spheres), ("cubes", cubes)]),
    )
}

fn tf_message(t: &TickRecord, ns: u64) -> Value {
    let ts = time_json(ns);
    json!({"transforms": [
        {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "base",
         "translation": v3([0.0; 3]), "rotation": identity()},
        {"timestamp": ts, "parent_frame_id": "base", "child_frame_id": "tool",
         "translation": v3(xyz(&t.tool_in_world)), "rotation": quat(&t.tool_rotation_in_world)},
        {"timestamp": ts, "parent_frame_id": "world", "child_frame_id": "hand",
         "translation": v3(xyz(&t.hand_true_in_world)), "rotation": identity()}
    ]})
}

/// One channel of the replay: its id, its schema's name and how many messages it carries.
struct Channel {
    id: u16,
    schema: &'static str,
    messages: u64,
}

/// The MCAP file being written: the writer, its channels by topic, the message sequence
/// number. Errors name `path`.
struct ReplayWriter<'p> {
    path: &'p Path,
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, Channel>,
    sequence: u32,
}

fn mcap_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Mcap {
        path: path.into(),
        message: e.to_string(),
    }
}

/// The sensor topics: (topic, entity id, colour), sensor A then B.
const SENSOR_TOPICS: [(&str, &str, RGBColor); 2] = [
    ("/human/sensor_a", "sensor_a", palette::SENSOR_A),
    ("/human/sensor_b", "sensor_b", palette::SENSOR_B),
];

/// Every topic with its schema name and schema: [`REPLAY_TOPICS`], then the sensor topics
/// that `with_sensor` switches on.
fn replay_topics(with_sensor: [bool; 2]) -> Vec<(&'static str, &'static str, Value)> {
    let scene = || ("foxglove.SceneUpdate", schemas::scene_update());
    let mut topics = Vec::new();
    for topic in REPLAY_TOPICS {
        let (name, schema) = match topic {
            "/tf" => ("foxglove.FrameTransforms", schemas::frame_transforms()),
            "/joint_states" => ("handover.JointState", schemas::joint_state()),
            "/controller/status" => ("handover.ControllerStatus", schemas::controller_status()),
            "/run" => ("handover.RunInfo", schemas::run_info()),
            _ => scene(),
        };
        topics.push((topic, name, schema));
    }
    for ((topic, _, _), on) in SENSOR_TOPICS.iter().zip(with_sensor) {
        if on {
            let (name, schema) = scene();
            topics.push((*topic, name, schema));
        }
    }
    topics
}

impl<'p> ReplayWriter<'p> {
    /// Creates the file at `path` and registers each topic's schema (once per schema name)
    /// and channel.
    fn create(
        path: &'p Path,
        topics: &[(&'static str, &'static str, Value)],
    ) -> Result<Self, ReportError> {
        let file = File::create(path).map_err(|e| ReportError::io(path, e))?;
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("handover_report ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| mcap_err(path, e))?;
        let mut out = Self {
            path,
            writer,
            channels: BTreeMap::new(),
            sequence: 0,
        };
        let mut schema_ids: BTreeMap<&'static str, u16> = BTreeMap::new();
        for (topic, name, schema) in topics {
            let sid = match schema_ids.get(name) {
                Some(id) => *id,
                None => {
                    let bytes = serde_json::to_vec(schema).map_err(|e| mcap_err(path, e))?;
                    let id = out
                        .writer
                        .add_schema(name, "jsonschema", &bytes)
                        .map_err(|e| mcap_err(path, e))?;
                    schema_ids.insert(name, id);
                    id
                }
            };
            let id = out
                .writer
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| mcap_err(path, e))?;
            out.channels.insert(
                topic,
                Channel {
                    id,
                    schema: name,
                    messages: 0,
                },
            );
        }
        Ok(out)
    }

    /// Writes `msg` on `topic` at replay time `ns` (log and publish time).
    fn write(&mut self, topic: &'static str, ns: u64, msg: &Value) -> Result<(), ReportError> {
        let path = self.path;
        let Some(channel) = self.channels.get_mut(topic) else {
            return Err(mcap_err(path, format!("no channel for topic {topic}")));
        };
        channel.messages += 1;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        let data = serde_json::to_vec(msg).map_err(|e| mcap_err(path, e))?;
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|e| mcap_err(path, e))
    }

    /// Writes a `foxglove.SceneUpdate` holding one entity.
    fn write_entity(
        &mut self,
        topic: &'static str,
        ns: u64,
        entity: Value,
    ) -> Result<(), ReportError> {
        self.write(topic, ns, &scene_update(vec![entity]))
    }

    /// Writes the `handover.runs` metadata (run name → offset, ns), closes the file and
    /// counts what it holds.
    fn finish(mut self, offsets: Vec<(String, u64)>) -> Result<ReplaySummary, ReportError> {
        let path = self.path;
        let meta: BTreeMap<String, String> = offsets
            .iter()
            .map(|(n, o)| (n.clone(), o.to_string()))
            .collect();
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "handover.runs".into(),
                metadata: meta,
            })
            .map_err(|e| mcap_err(path, e))?;
        self.writer.finish().map_err(|e| mcap_err(path, e))?;
        let topics: Vec<(String, String, u64)> = self
            .channels
            .iter()
            .map(|(t, c)| ((*t).to_string(), c.schema.to_string(), c.messages))
            .collect();
        let messages = topics.iter().map(|t| t.2).sum();
        Ok(ReplaySummary {
            topics,
            messages,
            run_offsets_ns: offsets,
        })
    }
}

fn secs_to_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// Writes the messages of tick `i` of `run` at replay time `ns`; `volumes`, when given, is
/// the `/volumes` entity due at this tick.
fn write_tick(
    out: &mut ReplayWriter<'_>,
    run: &RunResult,
    i: usize,
    ns: u64,
    joint_names: &[String],
    volumes: Option<Value>,
) -> Result<(), ReportError> {
    let t = &run.ticks[i];
    out.write("/tf", ns, &tf_message(t, ns))?;
    out.write_entity("/robot", ns, robot_entity(t, ns))?;
    let fused = skeleton_entity("fused", &t.fused, palette::HUMAN, ns);
    out.write_entity("/human/fused", ns, fused)?;
    if let Some(views) = run.sensor_views.get(i) {
        for (view, (topic, id, c)) in views.iter().zip(SENSOR_TOPICS) {
            if let Some(s) = view {
                out.write_entity(topic, ns, skeleton_entity(id, s, c, ns))?;
            }
        }
    }
    if let Some(v) = volumes {
        out.write_entity("/volumes", ns, v)?;
    }
    out.write_entity("/targets", ns, targets_entity(t, ns))?;
    out.write(
        "/joint_states",
        ns,
        &json!({
            "timestamp": time_json(ns), "run": run.name, "name": joint_names,
            "position": t.q, "velocity": t.qd
        }),
    )?;
    out.write(
        "/controller/status",
        ns,
        &json!({
            "timestamp": time_json(ns), "run": run.name, "tick": t.tick,
            "status": t.status.name(), "speed_capped": t.speed_capped,
            "fusion_status": fusion_name(t.fusion_status),
            "distance_m": t.distance_m, "tcp_speed_m_s": t.tcp_speed_m_s,
            "min_body_distance_m": finite_or_null(t.min_body_distance_m),
            "ssm_margin_m": finite_or_null(t.ssm_margin_m)
        }),
    )
}

/// Writes one run starting at replay time `offset` (ns): its `/run` message, the volumes
/// at its start and every second after, and every tick. Returns the run's end (ns).
fn write_run(
    out: &mut ReplayWriter<'_>,
    workspace: &Workspace,
    run: &RunResult,
    offset: u64,
) -> Result<u64, ReportError> {
    let start = offset + secs_to_ns(run.ticks[0].t_s);
    out.write(
        "/run",
        start,
        &json!({
            "timestamp": time_json(start),
            "run": run.name, "test_index": run.test_index, "speed_factor": run.speed_factor,
            "reach_duration_s": run.metrics.reach_duration_s, "offset_ns": offset
        }),
    )?;
    let joint_names: Vec<String> = (1..=run.ticks[0].q.len())
        .map(|i| format!("joint_{i}"))
        .collect();
    let mut last_volumes: Option<u64> = None;
    for (i, t) in run.ticks.iter().enumerate() {
        let ns = offset + secs_to_ns(t.t_s);
        let volumes = last_volumes
            .is_none_or(|l| ns >= l + 1_000_000_000)
            .then(|| volumes_entity(workspace, run.meeting_point, ns));
        if volumes.is_some() {
            last_volumes = Some(ns);
        }
        write_tick(out, run, i, ns, &joint_names, volumes)?;
    }
    let end = run.ticks.last().map_or(0.0, |t| t.t_s);
    Ok(offset + secs_to_ns(end))
}

/// Writes all runs into one MCAP file at `path` (see the module docs for topics and clock).
///
/// # Errors
/// [`ReportError`] naming `path` when the workspace is invalid, there are no runs, a run is
/// empty, or writing fails.
pub fn write_replay(
    workspace: &Workspace,
    runs: &[&RunResult],
    path: &Path,
) -> Result<ReplaySummary, ReportError> {
    check_input(path, workspace, runs)?;
    let with_sensor = [0, 1].map(|k| {
        runs.iter()
            .any(|r| r.sensor_views.iter().any(|v| v[k].is_some()))
    });
    let mut out = ReplayWriter::create(path, &replay_topics(with_sensor))?;
    let mut offsets = Vec::new();
    let mut offset: u64 = 0;
    for run in runs {
        offsets.push((run.name.clone(), offset));
        offset = write_run(&mut out, workspace, run, offset)? + GAP_NS;
    }
    out.finish(offsets)
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn fusion_name(s: handover_core::FusionStatus) -> &'static str {
    match s {
        handover_core::FusionStatus::Both => "both",
        handover_core::FusionStatus::OnlyA => "only_a",
        handover_core::FusionStatus::OnlyB => "only_b",
        handover_core::FusionStatus::Stale => "stale",
    }
}
