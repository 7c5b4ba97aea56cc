//! The MCAP replay for Foxglove: one file for all runs, written through
//! [`handover_viz::LiveViz`] (the official Foxglove SDK) with the same channels as the live
//! view and Foxglove's built-in schemas (protobuf encoding). No schema is written by hand.
//!
//! # Clock
//! Runs are laid one after the other on one timeline: run *k* starts at `offset_k` and a
//! tick at simulation time `t` is logged at `log_time = publish_time = offset_k + t` (ns),
//! the same time in every message's `timestamp` ([`handover_viz::VizClock::Stamp`] with
//! epoch 0). `offset_0 = 0` and `offset_{k+1} = offset_k + duration_k + 1 s`. The offsets are
//! in the MCAP metadata record `handover.runs` (run name → offset, ns) and in one `/log`
//! message at each run's start.
//!
//! # Topics
//! The channels of [`handover_viz`] (see its docs), filled from each [`TickRecord`]:
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` | `world → base` (identity), `base → tool` (F_e with its rotation) |
//! | `/robot` | `foxglove.SceneUpdate` | the link origins as a line strip, joints as spheres, the tool |
//! | `/skeleton/fused` | `foxglove.SceneUpdate` | the fused skeleton: bones and joints |
//! | `/skeleton/sensor_a`, `/skeleton/sensor_b` | `foxglove.SceneUpdate` | each sensor's view in F_R, only when the runs carry them |
//! | `/workspace` | `foxglove.SceneUpdate` | V_OS, V_MP (the run's sphere more opaque), the table; at each run's start and every second |
//! | `/target` | `foxglove.SceneUpdate` | the fused (sensed) hand the controller follows, the true hand, the tool |
//! | `/status` | `handoverstatus.HandoverStatus` | status, phase, compute time of the tick (`latency_us`), true tool–hand distance, TCP speed, fusion |
//! | `/joint_states` | `foxglove.JointStates` | q, q̇ of `joint_1` … `joint_n` |
//! | `/log` | `foxglove.Log` | one line at each run's start: name, test, speed factor, T, offset |
//!
//! Chunks are uncompressed (the SDK is built without its C compressors).

use std::collections::BTreeMap;
use std::path::Path;

use handover_core::{FusionStatus, TickRecord, Workspace};
use handover_results::RunResult;
use handover_viz::{LiveViz, VizClock, VizError, VizOptions, VizTick, scene};

use crate::ReportError;
use crate::runs::{check_input, xyz};
use crate::types::ReplaySummary;

/// Topics always present in the replay (the sensor topics are added when runs carry views).
pub const REPLAY_TOPICS: [&str; 8] = [
    handover_viz::TOPIC_TF,
    handover_viz::TOPIC_ROBOT,
    handover_viz::TOPIC_SKELETON_FUSED,
    handover_viz::TOPIC_WORKSPACE,
    handover_viz::TOPIC_TARGET,
    handover_viz::TOPIC_JOINT_STATES,
    handover_viz::TOPIC_STATUS,
    handover_viz::TOPIC_LOG,
];

/// The sensor names of [`handover_results::SensorViews`], in order.
const SENSOR_NAMES: [&str; 2] = ["sensor_a", "sensor_b"];

const GAP_NS: u64 = 1_000_000_000;

fn mcap_err(path: &Path, e: VizError) -> ReportError {
    ReportError::Mcap {
        path: path.into(),
        message: e.to_string(),
    }
}

fn secs_to_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// Seconds on the replay clock of `ns` (exact for the ns of any replay shorter than 100 days).
fn ns_to_secs(ns: u64) -> f64 {
    ns as f64 / 1e9
}

fn fusion_name(s: FusionStatus) -> &'static str {
    match s {
        FusionStatus::Both => "both",
        FusionStatus::OnlyA => "only_a",
        FusionStatus::OnlyB => "only_b",
        FusionStatus::Stale => "stale",
    }
}

/// Publishes tick `i` of `run` at replay time `ns`.
fn write_tick(viz: &LiveViz, run: &RunResult, i: usize, ns: u64) {
    let t: &TickRecord = &run.ticks[i];
    let links: Vec<[f64; 3]> = t.link_origins_in_world.iter().map(xyz).collect();
    let mut sensors = Vec::new();
    if let Some(views) = run.sensor_views.get(i) {
        for (view, name) in views.iter().zip(SENSOR_NAMES) {
            if let Some(s) = view {
                sensors.push((name, s));
            }
        }
    }
    let st = &t.stage_times;
    let compute_ns = st.sensors_ns + st.fusion_ns + st.human_ns + st.control_ns + st.servo_ns;
    viz.publish_tick(&VizTick {
        stamp_s: ns_to_secs(ns),
        link_origins_m: &links,
        tool_m: xyz(&t.tool_in_world),
        fused: Some(&t.fused),
        sensors: &sensors,
        target_m: t.hand_in_world.as_ref().map(xyz),
        status: t.status.name(),
        phase: t.phase.name(),
        latency_us: compute_ns as f64 / 1e3,
        tool_xyzw: Some(scene::xyzw(&t.tool_rotation_in_world)),
        hand_true_m: Some(xyz(&t.hand_true_in_world)),
        q_rad: &t.q,
        qd_rad_s: &t.qd,
        distance_m: t.distance_m,
        tcp_speed_m_s: t.tcp_speed_m_s,
        fusion: fusion_name(t.fusion_status),
    });
}

/// Writes one run starting at replay time `offset` (ns): its `/log` line, the workspace at
/// its start and every second after, and every tick. Returns the run's end (ns).
fn write_run(viz: &LiveViz, workspace: &Workspace, run: &RunResult, offset: u64) -> u64 {
    let start = offset + secs_to_ns(run.ticks[0].t_s);
    viz.log_text(
        ns_to_secs(start),
        &format!(
            "run {}: test {}, speed factor {}, reach duration T = {:.3} s, offset {} ns",
            run.name, run.test_index, run.speed_factor, run.metrics.reach_duration_s, offset
        ),
    );
    let mut last_workspace: Option<u64> = None;
    for (i, t) in run.ticks.iter().enumerate() {
        let ns = offset + secs_to_ns(t.t_s);
        if last_workspace.is_none_or(|l| ns >= l + 1_000_000_000) {
            viz.publish_workspace_at(workspace, ns_to_secs(ns), Some(run.meeting_index()));
            last_workspace = Some(ns);
        }
        write_tick(viz, run, i, ns);
    }
    let end = run.ticks.last().map_or(0.0, |t| t.t_s);
    offset + secs_to_ns(end)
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
    let viz = LiveViz::start(VizOptions {
        mcap_path: Some(path.to_path_buf()),
        clock: VizClock::Stamp { epoch_ns: 0 },
        ..VizOptions::default()
    })
    .map_err(|e| mcap_err(path, e))?;
    let mut offsets = Vec::new();
    let mut offset: u64 = 0;
    for run in runs {
        offsets.push((run.name.clone(), offset));
        offset = write_run(&viz, workspace, run, offset) + GAP_NS;
    }
    let meta: BTreeMap<String, String> = offsets
        .iter()
        .map(|(n, o)| (n.clone(), o.to_string()))
        .collect();
    viz.write_metadata("handover.runs", meta)
        .map_err(|e| mcap_err(path, e))?;
    let topics: Vec<(String, String, u64)> = viz
        .topics()
        .into_iter()
        .map(|t| (t.topic, t.schema, t.messages))
        .collect();
    viz.close().map_err(|e| mcap_err(path, e))?;
    let messages = topics.iter().map(|t| t.2).sum();
    Ok(ReplaySummary {
        topics,
        messages,
        run_offsets_ns: offsets,
    })
}
