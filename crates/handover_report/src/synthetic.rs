//! Synthetic runs for tests, the demo example and the benchmark, so the report can be
//! exercised without the simulator. They are [`RunResult`]s like the simulator's, and their
//! metrics come from [`handover_results::compute_metrics`], the one place that defines them.
//!
//! The person stands at x ≈ 1.15 m facing −x (their right is +y); the right hand moves from
//! beside the hip to the test's meeting point with a minimum-jerk profile lasting T, then
//! stays. A kinematic stand-in for the robot moves the tool toward the point R_H in front of
//! the hand at `min(C·e, 0.25 m/s)` once the hand is inside V_OS; the hand-over is declared
//! when the tool is within 5 mm of that point and the hand has stopped. The arm drawn is a
//! two-link solution through the shoulder (0, 0, 0.36). None of this is the paper's model:
//! it only has to look and behave plausibly.

use handover_core::{
    BodyJoint, ControlStatus, FusionStatus, Point3, Skeleton, Sphere, TickRecord, TimeNs,
    TrackingState, UnitQuaternion, Vector3, Workspace, messages::StageTimesNs,
};
use handover_results::{
    MetricsContext, RunResult, SensorViews, StageTimings, Violations, compute_metrics, findings,
    metrics_table,
};

use crate::runs::xyz;
use crate::types::{RenderOptions, ReportMeta};

/// The five speed factors of the paper (× T).
pub const SPEED_FACTORS: [f64; 5] = [0.6, 0.8, 1.0, 1.3, 1.6];

/// How long and how big a synthetic run is.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SyntheticSpec {
    /// T at speed factor 1 (s).
    pub nominal_reach_s: f64,
    /// Time before the hand starts moving (s).
    pub start_delay_s: f64,
    /// Tool position at t = 0 (m, world).
    pub tool_start_m: [f64; 3],
    /// Time recorded after the hand-over (s).
    pub hold_after_s: f64,
    /// Most ticks per run.
    pub max_ticks: usize,
    /// Also produce per-sensor skeleton views.
    pub sensor_views: bool,
}

impl SyntheticSpec {
    /// Short runs (≈ 60 ticks) for tests.
    pub fn quick() -> Self {
        Self {
            nominal_reach_s: 0.6,
            start_delay_s: 0.1,
            tool_start_m: [0.45, 0.0, 0.30],
            hold_after_s: 0.2,
            max_ticks: 70,
            sensor_views: true,
        }
    }

    /// Runs of realistic length (≈ 150–250 ticks) for the demo and the benchmark.
    pub fn realistic() -> Self {
        Self {
            nominal_reach_s: 1.5,
            start_delay_s: 0.5,
            tool_start_m: [0.30, 0.0, 0.75],
            hold_after_s: 2.0,
            max_ticks: 300,
            sensor_views: true,
        }
    }
}

/// The set name of every synthetic run.
pub const SYNTHETIC_SET: &str = "synthetic";

fn pt(p: [f64; 3]) -> Point3 {
    Point3::new(p[0], p[1], p[2])
}

fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// The person's skeleton with the right hand at `hand` (world).
fn skeleton(hand: Point3, time: TimeNs, jitter: Vector3) -> Skeleton {
    use BodyJoint::*;
    let x = 1.15;
    let mut s = Skeleton::empty(time);
    let mut set = |j: BodyJoint, p: [f64; 3]| {
        s.positions[j.index()] = pt(p) + jitter;
        s.states[j.index()] = TrackingState::Tracked;
    };
    set(SpineBase, [x, 0.0, 0.05]);
    set(SpineMid, [x, 0.0, 0.30]);
    set(SpineShoulder, [x, 0.0, 0.50]);
    set(Neck, [x, 0.0, 0.57]);
    set(Head, [x - 0.02, 0.0, 0.70]);
    set(ShoulderLeft, [x, -0.20, 0.47]);
    set(ElbowLeft, [x + 0.02, -0.23, 0.20]);
    set(WristLeft, [x + 0.02, -0.24, -0.03]);
    set(HandLeft, [x + 0.01, -0.24, -0.09]);
    set(HandTipLeft, [x, -0.24, -0.15]);
    set(ThumbLeft, [x - 0.03, -0.22, -0.08]);
    set(HipLeft, [x, -0.10, 0.02]);
    set(KneeLeft, [x - 0.02, -0.11, -0.40]);
    set(AnkleLeft, [x, -0.11, -0.80]);
    set(FootLeft, [x - 0.12, -0.11, -0.85]);
    set(HipRight, [x, 0.10, 0.02]);
    set(KneeRight, [x - 0.02, 0.11, -0.40]);
    set(AnkleRight, [x, 0.11, -0.80]);
    set(FootRight, [x - 0.12, 0.11, -0.85]);
    let shoulder = pt([x, 0.20, 0.47]);
    set(ShoulderRight, [shoulder.x, shoulder.y, shoulder.z]);
    // Right arm: elbow below the shoulder–hand midpoint.
    let d = hand - shoulder;
    let reach = d.norm().max(1e-6);
    let sag = (0.62_f64.powi(2) - reach.powi(2)).max(0.0).sqrt() / 2.0;
    let mid = shoulder + d / 2.0;
    let elbow = mid - Vector3::z() * sag;
    let wrist = hand - (hand - elbow).normalize() * 0.06;
    set(ElbowRight, [elbow.x, elbow.y, elbow.z]);
    set(WristRight, [wrist.x, wrist.y, wrist.z]);
    set(HandRight, [hand.x, hand.y, hand.z]);
    let dir = (hand - wrist).normalize();
    let tip = hand + dir * 0.06;
    set(HandTipRight, [tip.x, tip.y, tip.z]);
    set(ThumbRight, [hand.x, hand.y - 0.03, hand.z + 0.01]);
    s
}

/// A plausible arm through the shoulder reaching the tool: link origins base → tool.
fn arm_points(tool: Point3) -> Vec<Point3> {
    let base = pt([0.0; 3]);
    let j1 = pt([0.0, 0.0, 0.18]);
    let shoulder = pt([0.0, 0.0, 0.36]);
    // Tool points along +x: the wrist is 0.126 m behind it.
    let wrist = tool - Vector3::x() * 0.126;
    let d = wrist - shoulder;
    let l = d.norm().clamp(0.05, 0.81);
    let u = d / d.norm().max(1e-9);
    let (a, b) = (0.42, 0.40);
    let along = (a * a - b * b + l * l) / (2.0 * l);
    let up = (a * a - along * along).max(0.0).sqrt();
    let zperp = Vector3::z() - u * u.dot(&Vector3::z());
    let n = if zperp.norm() < 1e-6 {
        Vector3::x()
    } else {
        zperp.normalize()
    };
    let elbow = shoulder + u * along + n * up;
    vec![
        base,
        j1,
        shoulder,
        pt([
            (shoulder.x + elbow.x) / 2.0,
            (shoulder.y + elbow.y) / 2.0,
            (shoulder.z + elbow.z) / 2.0,
        ]),
        elbow,
        pt([
            (elbow.x + wrist.x) / 2.0,
            (elbow.y + wrist.y) / 2.0,
            (elbow.z + wrist.z) / 2.0,
        ]),
        wrist,
        tool,
    ]
}

/// A deterministic pseudo-random number in 0..1 from a counter (no RNG crate needed).
fn hash01(k: u64) -> f64 {
    let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// The kinematic stand-in for the robot: where its tool is, and when it declared the
/// hand-over.
struct StandIn {
    tool: Point3,
    hand_over: Option<f64>,
}

/// What the stand-in did in one tick.
struct Step {
    status: ControlStatus,
    tcp_speed_m_s: f64,
    speed_capped: bool,
}

impl StandIn {
    /// Moves the tool toward the point `rh` in front of `hand` at `min(10·e, 0.25 m/s)` for
    /// `dt` while the hand is inside V_OS; declares the hand-over when the tool is within
    /// 5 mm of that point at or after `t_stop`.
    fn step(&mut self, hand: Point3, in_os: bool, t: f64, t_stop: f64, rh: f64, dt: f64) -> Step {
        let mut step = Step {
            status: ControlStatus::OutsideOperationalSpace,
            tcp_speed_m_s: 0.0,
            speed_capped: false,
        };
        if self.hand_over.is_some() {
            step.status = ControlStatus::HandOverReached;
            return step;
        }
        if !in_os {
            return step;
        }
        let to_hand = hand - self.tool;
        let dist = to_hand.norm();
        let target = if dist > 1e-9 {
            hand - to_hand / dist * rh
        } else {
            self.tool
        };
        let e = target - self.tool;
        let v = (10.0 * e.norm()).min(0.25);
        step.speed_capped = 10.0 * e.norm() > 0.25;
        step.status = if step.speed_capped {
            ControlStatus::SpeedCapped
        } else {
            ControlStatus::Following
        };
        if e.norm() > 1e-9 {
            self.tool += e / e.norm() * (v * dt).min(e.norm());
        }
        step.tcp_speed_m_s = v;
        if (target - self.tool).norm() < 0.005 && t >= t_stop {
            self.hand_over = Some(t);
            step.status = ControlStatus::HandOverReached;
        }
        step
    }
}

/// The two sensors' views of the person: the fused skeleton, offset by a few millimetres.
fn sensor_views(hand: Point3, time: TimeNs, jitter: Vector3) -> SensorViews {
    let view = |off: Vector3| Some(skeleton(hand + off, time, jitter + off));
    [
        view(Vector3::new(0.01, -0.01, 0.005)),
        view(Vector3::new(-0.01, 0.012, -0.004)),
    ]
}

/// Synthetic per-stage compute times of tick `k` (ns), scattered around plausible values.
fn stage_times(seed: u64, k: u64) -> StageTimesNs {
    let stage =
        |base: f64, spread: f64, i: u64| (base + spread * hash01(seed * 31 + 7 * k + i)) as u64;
    StageTimesNs {
        sensors_ns: stage(8_000.0, 4_000.0, 0),
        fusion_ns: stage(45_000.0, 30_000.0, 1),
        human_ns: stage(3_000.0, 2_000.0, 2),
        control_ns: stage(20_000.0, 15_000.0, 3),
        servo_ns: stage(1_000.0, 600.0, 4),
    }
}

/// The tick record of tick `k` at `t_s`: the hand at `hand` (its reach at progress `s`),
/// the fused skeleton, the stand-in's tool and what it did.
fn tick_record(
    (k, t_s, s): (u64, f64, f64),
    hand: Point3,
    fused: Skeleton,
    tool: Point3,
    step: &Step,
    seed: u64,
) -> TickRecord {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let moving = step.tcp_speed_m_s > 0.0;
    TickRecord {
        tick: k,
        t_s,
        hand_true_in_world: hand,
        hand_in_world: Some(fused.positions[BodyJoint::HandRight.index()]),
        tool_in_world: tool,
        tool_rotation_in_world: rot,
        distance_m: (hand - tool).norm(),
        sensed_distance_m: Some((fused.positions[BodyJoint::HandRight.index()] - tool).norm()),
        hand_sigma_m: Some(0.015),
        q: (0..7).map(|j| 0.1 * j as f64 + 0.2 * s).collect(),
        qd: (0..7)
            .map(|j| if moving { 0.05 * j as f64 } else { 0.0 })
            .collect(),
        link_origins_in_world: arm_points(tool),
        tcp_speed_m_s: step.tcp_speed_m_s,
        min_body_distance_m: ((hand - tool).norm() - 0.05).max(0.0),
        true_min_body_distance_m: ((hand - tool).norm() - 0.05).max(0.0),
        true_hand_in_zone: false,
        ssm_margin_m: (hand - tool).norm() - 0.2,
        status: step.status,
        phase: if step.status == handover_core::ControlStatus::HandOverReached {
            handover_core::HandOverPhase::Hold
        } else {
            handover_core::HandOverPhase::Approach
        },
        speed_capped: step.speed_capped,
        fused,
        fusion_status: FusionStatus::Both,
        stage_times: stage_times(seed, k),
    }
}

/// The meeting sphere of test `test_index` (1-based) in `workspace`, or a sphere in front
/// of the robot when the workspace has fewer.
fn meeting_sphere(workspace: &Workspace, test_index: usize) -> Sphere {
    workspace
        .meeting_spheres
        .get(test_index.saturating_sub(1))
        .copied()
        .unwrap_or(Sphere::new([0.55, 0.0, 0.3], 0.2))
}

/// One synthetic run of test `test_index` (1-based, at meeting sphere `test_index − 1` of
/// `workspace`) at `speed_factor`, in set [`SYNTHETIC_SET`]. Its metrics are
/// [`compute_metrics`] of its ticks; the synthetic arm has no joint speed limits, so
/// `max_joint_speed_fraction` is 0.
pub fn synthetic_run(
    workspace: &Workspace,
    test_index: usize,
    speed_factor: f64,
    spec: &SyntheticSpec,
) -> RunResult {
    let dt = 1.0 / f64::from(handover_core::TICK_RATE_HZ);
    let sphere = meeting_sphere(workspace, test_index);
    let t_reach = spec.nominal_reach_s * speed_factor;
    let hand_start = pt([1.22, 0.25, 0.0]);
    let t_stop = spec.start_delay_s + t_reach;
    let os = workspace.operational_sphere;
    let mut robot = StandIn {
        tool: pt(spec.tool_start_m),
        hand_over: None,
    };
    let mut ticks = Vec::new();
    let mut views = Vec::new();
    let seed = (test_index as u64) * 1000 + (speed_factor * 10.0).round() as u64;
    for k in 0..spec.max_ticks as u64 {
        let t = k as f64 * dt;
        let s = min_jerk((t - spec.start_delay_s) / t_reach.max(1e-6));
        let hand = hand_start + (sphere.center_m - hand_start) * s;
        let rh = workspace.hand_stop_distance_m;
        let step = robot.step(hand, os.contains(&hand), t, t_stop, rh, dt);
        let time = TimeNs((t * 1e9).round() as i64);
        let jitter = Vector3::new(
            hash01(seed + 3 * k) - 0.5,
            hash01(seed + 3 * k + 1) - 0.5,
            0.0,
        ) * 0.004;
        if spec.sensor_views {
            views.push(sensor_views(hand, time, jitter));
        }
        let fused = skeleton(hand, time, jitter);
        ticks.push(tick_record((k, t, s), hand, fused, robot.tool, &step, seed));
        if robot.hand_over.is_some_and(|h| t >= h + spec.hold_after_s) {
            break;
        }
    }
    let ctx = MetricsContext {
        operational_sphere: os,
        meeting_sphere: sphere,
        reach_duration_s: t_reach,
        hand_stop_time_s: t_stop,
        joint_speed_limits: vec![None; 7],
        dt_s: dt,
    };
    RunResult {
        name: format!("test{test_index}_x{speed_factor:.1}"),
        test: format!("test{test_index}"),
        test_index,
        set: SYNTHETIC_SET.into(),
        meeting_point: test_index.max(1),
        meeting_point_m: sphere.center_m.coords.into(),
        speed_factor,
        source: "synthetic minimum-jerk reach (handover_report::synthetic)".into(),
        metrics: compute_metrics(&ticks, &ctx),
        compute_time_us: StageTimings::from_ticks(&ticks),
        violations: Violations::default(),
        controller_mode: "reactive".into(),
        wait_floor_s: None,
        prediction: None,
        warnings: Vec::new(),
        ticks,
        sensor_views: views,
    }
}

/// All tests (one per meeting sphere of `workspace`) × the five speeds.
pub fn synthetic_experiment(workspace: &Workspace, spec: &SyntheticSpec) -> Vec<RunResult> {
    (1..=workspace.meeting_spheres.len())
        .flat_map(|t| SPEED_FACTORS.iter().map(move |&f| (t, f)))
        .map(|(t, f)| synthetic_run(workspace, t, f, spec))
        .collect()
}

/// The TOML shown as "scenario" by the demo: the workspace and the synthetic motion.
pub fn demo_scenario_toml(workspace: &Workspace, spec: &SyntheticSpec) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "# Synthetic demo scenario (handover_report::synthetic), not the simulator.\n",
    );
    let os = &workspace.operational_sphere;
    let (lo, hi) = workspace.table.bounds_m();
    let _ = write!(
        s,
        "[workspace]\nhand_stop_distance_m = {}\n\n[workspace.operational_sphere]\ncenter_m = {:?}\nradius_m = {}\n\n",
        workspace.hand_stop_distance_m,
        xyz(&os.center_m),
        os.radius_m,
    );
    for mp in &workspace.meeting_spheres {
        let _ = write!(
            s,
            "[[workspace.meeting_spheres]]\ncenter_m = {:?}\nradius_m = {}\n\n",
            xyz(&mp.center_m),
            mp.radius_m
        );
    }
    let _ = write!(
        s,
        "# table slab from {lo:?} to {hi:?}\n\n[motion]\nnominal_reach_s = {}\nspeed_factors = {:?}\nstart_delay_s = {}\n\n[robot]\ntool_start_m = {:?}\nmax_tcp_speed_m_s = 0.25\ngain_c = 10\n",
        spec.nominal_reach_s, SPEED_FACTORS, spec.start_delay_s, spec.tool_start_m
    );
    s
}

/// A [`ReportMeta`] for synthetic `runs`, every table from `handover_results` as the
/// command line builds it: [`metrics_table`], [`findings()`] of the set [`SYNTHETIC_SET`]
/// against R_H of `workspace`, and [`StageTimings::table_rows`] over every tick.
pub fn synthetic_meta(
    workspace: &Workspace,
    spec: &SyntheticSpec,
    runs: &[RunResult],
    render: RenderOptions,
) -> ReportMeta {
    ReportMeta {
        title: "Hand-over report (synthetic runs)".into(),
        scenario_toml: demo_scenario_toml(workspace, spec),
        metrics: metrics_table(runs),
        findings: findings(runs, SYNTHETIC_SET, workspace.hand_stop_distance_m),
        timing: StageTimings::from_ticks(runs.iter().flat_map(|r| r.ticks.iter())).table_rows(),
        render,
        links: Vec::new(),
    }
}
