//! Synthetic runs for tests, the demo example and the benchmark, so the report can be
//! exercised before (or without) the simulator.
//!
//! The person stands at x ≈ 1.15 m facing −x (their right is +y); the right hand moves from
//! beside the hip to the test's meeting point with a minimum-jerk profile lasting T, then
//! stays. A kinematic stand-in for the robot moves the tool toward the point R_H in front of
//! the hand at `min(C·e, 0.25 m/s)` once the hand is inside V_OS; the hand-over is declared
//! when the tool is within 5 mm of that point and the hand has stopped. The arm drawn is a
//! two-link solution through the shoulder (0, 0, 0.36). None of this is the paper's model:
//! it only has to look and behave plausibly.

use handover_core::{
    BodyJoint, ControlStatus, FusionStatus, Point3, Skeleton, TickRecord, TimeNs, TrackingState,
    UnitQuaternion, Vector3, messages::StageTimesNs,
};

use crate::types::{RunView, SceneGeometry, SensorViews};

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

/// One synthetic run with owned data; [`SyntheticRun::view`] borrows it as a [`RunView`].
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticRun {
    /// Run name (`test1_x1.0`).
    pub name: String,
    /// Test 1..=4.
    pub test_index: usize,
    /// Speed factor.
    pub speed_factor: f64,
    /// T of this run (s).
    pub reach_duration_s: f64,
    /// Hand stop time (s).
    pub hand_stop_time_s: f64,
    /// Hand-over time (s), if reached.
    pub hand_over_time_s: Option<f64>,
    /// Ticks.
    pub ticks: Vec<TickRecord>,
    /// Sensor views (empty when not requested).
    pub sensor_views: Vec<SensorViews>,
}

impl SyntheticRun {
    /// Borrows the run.
    pub fn view(&self) -> RunView<'_> {
        RunView {
            name: self.name.clone(),
            test_index: self.test_index,
            speed_factor: self.speed_factor,
            reach_duration_s: self.reach_duration_s,
            hand_stop_time_s: self.hand_stop_time_s,
            hand_over_time_s: self.hand_over_time_s,
            ticks: &self.ticks,
            sensor_views: &self.sensor_views,
        }
    }
}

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

/// One synthetic run of test `test_index` (1-based meeting point of `scene`) at `speed_factor`.
pub fn synthetic_run(
    scene: &SceneGeometry,
    test_index: usize,
    speed_factor: f64,
    spec: &SyntheticSpec,
) -> SyntheticRun {
    let dt = 1.0 / f64::from(handover_core::TICK_RATE_HZ);
    let mp = scene
        .meeting_points_m
        .get(test_index.saturating_sub(1))
        .copied()
        .unwrap_or([0.55, 0.0, 0.3]);
    let t_reach = spec.nominal_reach_s * speed_factor;
    let hand_start = pt([1.22, 0.25, 0.0]);
    let hand_end = pt(mp);
    let t_stop = spec.start_delay_s + t_reach;
    let os_c = pt(scene.os_center_m);
    let mut tool = pt(spec.tool_start_m);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let mut ticks = Vec::new();
    let mut views = Vec::new();
    let mut hand_over: Option<f64> = None;
    let seed = (test_index as u64) * 1000 + (speed_factor * 10.0).round() as u64;
    for k in 0..spec.max_ticks {
        let t = k as f64 * dt;
        let s = min_jerk((t - spec.start_delay_s) / t_reach.max(1e-6));
        let hand = hand_start + (hand_end - hand_start) * s;
        let in_os = (hand - os_c).norm() <= scene.os_radius_m;
        let to_hand = hand - tool;
        let dist = to_hand.norm();
        let target = if dist > 1e-9 {
            hand - to_hand / dist * scene.hand_stop_distance_m
        } else {
            tool
        };
        let e = target - tool;
        let mut status = ControlStatus::OutsideOperationalSpace;
        let mut speed = 0.0;
        let mut capped = false;
        if hand_over.is_some() {
            status = ControlStatus::HandOverReached;
        } else if in_os {
            let v = (10.0 * e.norm()).min(0.25);
            capped = 10.0 * e.norm() > 0.25;
            status = if capped {
                ControlStatus::SpeedCapped
            } else {
                ControlStatus::Following
            };
            if e.norm() > 1e-9 {
                tool += e / e.norm() * (v * dt).min(e.norm());
            }
            speed = v;
            if (target - tool).norm() < 0.005 && t >= t_stop {
                hand_over = Some(t);
                status = ControlStatus::HandOverReached;
            }
        }
        let time = TimeNs((t * 1e9).round() as i64);
        let jitter = Vector3::new(
            hash01(seed + 3 * k as u64) - 0.5,
            hash01(seed + 3 * k as u64 + 1) - 0.5,
            0.0,
        ) * 0.004;
        let fused = skeleton(hand, time, jitter);
        if spec.sensor_views {
            let off_a = Vector3::new(0.01, -0.01, 0.005);
            let off_b = Vector3::new(-0.01, 0.012, -0.004);
            views.push(SensorViews {
                a: Some(skeleton(hand + off_a, time, jitter + off_a)),
                b: Some(skeleton(hand + off_b, time, jitter + off_b)),
            });
        }
        let links = arm_points(tool);
        let stage = |base: f64, spread: f64, i: u64| {
            (base + spread * hash01(seed * 31 + 7 * k as u64 + i)) as u64
        };
        ticks.push(TickRecord {
            tick: k as u64,
            t_s: t,
            hand_true_in_world: hand,
            hand_in_world: Some(fused.positions[BodyJoint::HandRight.index()]),
            tool_in_world: tool,
            tool_rotation_in_world: rot,
            distance_m: (hand - tool).norm(),
            q: (0..7).map(|j| 0.1 * j as f64 + 0.2 * s).collect(),
            qd: (0..7)
                .map(|j| if speed > 0.0 { 0.05 * j as f64 } else { 0.0 })
                .collect(),
            link_origins_in_world: links,
            tcp_speed_m_s: speed,
            min_body_distance_m: ((hand - tool).norm() - 0.05).max(0.0),
            ssm_margin_m: (hand - tool).norm() - 0.2,
            status,
            speed_capped: capped,
            fused,
            fusion_status: FusionStatus::Both,
            stage_times: StageTimesNs {
                sensors_ns: stage(8_000.0, 4_000.0, 0),
                fusion_ns: stage(45_000.0, 30_000.0, 1),
                human_ns: stage(3_000.0, 2_000.0, 2),
                control_ns: stage(20_000.0, 15_000.0, 3),
                servo_ns: stage(1_000.0, 600.0, 4),
            },
        });
        if let Some(h) = hand_over
            && t >= h + spec.hold_after_s
        {
            break;
        }
    }
    SyntheticRun {
        name: format!("test{test_index}_x{speed_factor:.1}"),
        test_index,
        speed_factor,
        reach_duration_s: t_reach,
        hand_stop_time_s: t_stop,
        hand_over_time_s: hand_over,
        ticks,
        sensor_views: views,
    }
}

/// All tests × the five speeds.
pub fn synthetic_experiment(scene: &SceneGeometry, spec: &SyntheticSpec) -> Vec<SyntheticRun> {
    (1..=scene.meeting_points_m.len())
        .flat_map(|t| SPEED_FACTORS.iter().map(move |&f| (t, f)))
        .map(|(t, f)| synthetic_run(scene, t, f, spec))
        .collect()
}

/// The TOML shown as "scenario" by the demo.
pub fn demo_scenario_toml(scene: &SceneGeometry, spec: &SyntheticSpec) -> String {
    let mut s = String::from(
        "# Synthetic demo scenario (handover_report::synthetic), not the simulator.\n",
    );
    s.push_str(&format!(
        "[space]\nos_center_m = {:?}\nos_radius_m = {}\nmp_radius_m = {}\nhand_stop_distance_m = {}\nmeeting_points_m = {:?}\n\n",
        scene.os_center_m, scene.os_radius_m, scene.mp_radius_m, scene.hand_stop_distance_m, scene.meeting_points_m
    ));
    s.push_str(&format!(
        "[motion]\nnominal_reach_s = {}\nspeed_factors = {:?}\nstart_delay_s = {}\n\n[robot]\ntool_start_m = {:?}\nmax_tcp_speed_m_s = 0.25\ngain_c = 10\n",
        spec.nominal_reach_s, SPEED_FACTORS, spec.start_delay_s, spec.tool_start_m
    ));
    s
}
