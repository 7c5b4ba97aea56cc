//! One tick of the system, in the order of the paper's Table 1 — the same code a live mode
//! runs with a wall clock:
//!
//! ```text
//! sensor views (two virtual Kinects) → fusion → hand target and body capsules
//!   → controller (following + avoidance + limits + SSM) → servo model → record
//! ```
//!
//! The clock is injected ([`Clock`]): the pipeline never reads the wall clock except for the
//! per-stage timers, which are recorded and never feed back into results.

use std::time::Instant;

use handover_control::{Controller, ControllerInput, ControllerParams, HumanSensing};
use handover_core::{
    BodyPart, Capsule, FusionStatus, Point3, Pose, Side, Skeleton, TickRecord, TimeNs, Workspace,
    body_capsules, body_part_sigmas, messages::StageTimesNs,
};
use handover_perception::FusionConfig;
use handover_perception::{
    DuplexFusion, FaultInjector, KinectNoiseState, VirtualKinect, hand_point, view_in_world,
};
use handover_results::SensorViews;
use handover_robot::{ArmData, ArmModel, FirstOrderServo, forward_kinematics, update_capsules};
use rand_chacha::ChaCha8Rng;

use crate::error::SimError;
use crate::scenario::FaultsConfig;

/// A source of time for the pipeline.
pub trait Clock {
    /// The current time.
    fn now(&self) -> TimeNs;
}

/// The simulation clock: tick `k` at rate `rate_hz` is at `k / rate_hz`, derived, never
/// accumulated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimClock {
    /// The current tick.
    pub tick: u64,
    /// Tick rate (Hz).
    pub rate_hz: f64,
}

impl Clock for SimClock {
    fn now(&self) -> TimeNs {
        TimeNs::of_tick(self.tick, self.rate_hz)
    }
}

/// The two sensors: what they see with (true poses) and how fusion maps them (estimated
/// poses, from calibration, or the true ones without it).
#[derive(Debug, Clone)]
pub struct SensorRig {
    /// The virtual Kinects, each with its true `world_from_sensor`.
    pub kinects: [VirtualKinect; 2],
    /// The `world_from_sensor` used by fusion (estimated by calibration, or true).
    pub world_from_sensor_used: [Pose; 2],
    /// σ (m) of each used pose, as the calibration reported it (half its 95 % workspace
    /// error; 0 for a pose taken as true).
    pub calibration_sigma_m: [f64; 2],
}

/// Everything that changes during a run.
#[derive(Debug)]
pub struct Pipeline<'a> {
    model: &'a ArmModel,
    data: ArmData,
    servo: &'a FirstOrderServo,
    controller: Controller,
    workspace: Workspace,
    /// Deceleration (rad/s²) of the stop ramp for joints without an acceleration limit.
    fallback_acceleration_rad_s2: f64,
    sensors: Option<&'a SensorRig>,
    fusion: DuplexFusion,
    noise: [KinectNoiseState; 2],
    faults: [FaultInjector; 2],
    rng: ChaCha8Rng,
    arm: Side,
    rate_hz: f64,
    /// Joint positions (actual).
    pub q: Vec<f64>,
    /// Joint velocities (actual).
    pub qd: Vec<f64>,
    qd_cmd: Vec<f64>,
    tool_prev: Point3,
    hand_true_prev: Point3,
}

impl<'a> Pipeline<'a> {
    /// The controller's output of the last tick (its terms, phase and, in the predictive
    /// mode, its reach prediction).
    pub fn controller_output(&self) -> &handover_control::ControllerOutput {
        self.controller.output()
    }

    /// A pipeline at the controller's initial configuration `q0`, at rest. `faults` are
    /// injected into the sensor views (sensor `i`'s injector seeded with
    /// `fault_seed + i`, apart from `rng`, which drives the sensors themselves).
    ///
    /// # Errors
    /// [`SimError::Controller`] or [`SimError::Sensors`] if the controller or the fusion
    /// cannot be built from the given parameters.
    #[allow(clippy::too_many_arguments)] // Each argument is a distinct part of the system.
    pub fn new(
        model: &'a ArmModel,
        params: &ControllerParams,
        workspace: &Workspace,
        fusion: &FusionConfig,
        servo: &'a FirstOrderServo,
        sensors: Option<&'a SensorRig>,
        arm: Side,
        rate_hz: f64,
        rng: ChaCha8Rng,
        faults: &FaultsConfig,
        fault_seed: u64,
    ) -> Result<Self, SimError> {
        let injector = |i: usize| {
            let (name, f) = faults.sensor(i);
            FaultInjector::new(name, f, rate_hz, fault_seed.wrapping_add(i as u64))
                .map_err(|source| SimError::Sensors { source })
        };
        let mut data = model.new_data();
        let q = params.q0_rad.clone();
        forward_kinematics(model, &mut data, &q);
        update_capsules(model, &mut data);
        let tool = Point3::from(data.base_from_tip.translation.vector);
        // The uncertainty model knows the sensors' noise model (as a real cell's designer would).
        let mut fusion_config = *fusion;
        if let Some(rig) = sensors {
            let kinect = &rig.kinects[0].model;
            fusion_config.uncertainty.lateral_noise_px = kinect.lateral_noise_px;
            fusion_config.uncertainty.depth_noise_scale = kinect.noise_scale;
        }
        let mut fusion =
            DuplexFusion::new(fusion_config).map_err(|source| SimError::Sensors { source })?;
        if let Some(rig) = sensors {
            let origin = |p: &Pose| Point3::from(p.translation.vector);
            fusion.set_sensors(
                [
                    origin(&rig.world_from_sensor_used[0]),
                    origin(&rig.world_from_sensor_used[1]),
                ],
                rig.calibration_sigma_m,
            );
        }
        Ok(Self {
            model,
            controller: Controller::new(model, params.clone(), workspace.clone())?,
            workspace: workspace.clone(),
            fallback_acceleration_rad_s2: params.joint_limits.fallback_acceleration_rad_s2,
            data,
            servo,
            sensors,
            fusion,
            noise: [KinectNoiseState::default(); 2],
            faults: [injector(0)?, injector(1)?],
            rng,
            arm,
            rate_hz,
            qd: vec![0.0; model.dof()],
            q,
            qd_cmd: vec![0.0; model.dof()],
            tool_prev: tool,
            hand_true_prev: Point3::origin(),
        })
    }

    /// One tick at the clock's time with the person in pose `truth_in_world`. Returns the
    /// tick's record and what each sensor delivered, mapped into the world frame with the
    /// pose fusion uses (both `None` with ideal sensing or dropped frames).
    pub fn tick(
        &mut self,
        tick: u64,
        clock: &dyn Clock,
        truth_in_world: &Skeleton,
    ) -> (TickRecord, SensorViews) {
        let now = clock.now();
        let dt_s = 1.0 / self.rate_hz;
        let mut times = StageTimesNs::default();

        // 1. Sensor views, in each sensor's frame (or the truth with ideal sensing), through
        //    the fault injectors (pass-through without faults).
        let t0 = Instant::now();
        let views: Option<[Option<Skeleton>; 2]> = self.sensors.map(|rig| {
            let caps = &self.data.capsules_in_base;
            let [na, nb] = &mut self.noise;
            let [fa, fb] = &mut self.faults;
            let a = rig.kinects[0].observe_with_state(na, truth_in_world, caps, &mut self.rng);
            let b = rig.kinects[1].observe_with_state(nb, truth_in_world, caps, &mut self.rng);
            [fa.apply(now, a), fb.apply(now, b)]
        });
        times.sensors_ns = t0.elapsed().as_nanos() as u64;

        // 2. Fusion in the world frame.
        let t1 = Instant::now();
        let mut views_in_world: SensorViews = [None, None];
        let (fused, fusion_status, joint_sigma_m, view_disagreement_m) = match (views, self.sensors)
        {
            (Some([a, b]), Some(rig)) => {
                let a = a.map(|s| view_in_world(&s, &rig.world_from_sensor_used[0]));
                let b = b.map(|s| view_in_world(&s, &rig.world_from_sensor_used[1]));
                let out = self.fusion.update(a.as_ref(), b.as_ref(), now);
                views_in_world = [a, b];
                (
                    out.skeleton,
                    out.status,
                    Some(out.sigma_m),
                    Some(out.view_disagreement_m),
                )
            }
            _ => (*truth_in_world, FusionStatus::Both, None, None),
        };
        times.fusion_ns = t1.elapsed().as_nanos() as u64;

        // 3. Hand target and body capsules.
        let t2 = Instant::now();
        let fresh = fusion_status != FusionStatus::Stale;
        let hand_and_joint = if fresh {
            hand_point(&fused, self.arm)
        } else {
            None
        };
        let hand = hand_and_joint.map(|(p, _)| p);
        let body: [Option<Capsule>; BodyPart::COUNT] = if fresh {
            body_capsules(&fused)
        } else {
            [None; BodyPart::COUNT]
        };
        // σ of the hand point and of each body part (0 with ideal sensing).
        let hand_sigma_m = match (hand_and_joint, &joint_sigma_m) {
            (Some((_, j)), Some(s)) => s[j.index()],
            _ => 0.0,
        };
        let part_sigma_m = joint_sigma_m.as_ref().map(body_part_sigmas);
        let hand_view_disagreement_m = match (hand_and_joint, &view_disagreement_m) {
            (Some((_, j)), Some(d)) => d[j.index()],
            _ => None,
        };
        let sensing = HumanSensing {
            hand_sigma_m,
            body_part_sigma_m: part_sigma_m.as_ref(),
            fusion_status,
            hand_view_disagreement_m,
        };
        times.human_ns = t2.elapsed().as_nanos() as u64;

        // 4. Controller.
        let t3 = Instant::now();
        let input = ControllerInput {
            q: &self.q,
            qd: &self.qd,
            hand_in_world: hand,
            body_capsules_in_world: &body,
            receiving_side: self.arm,
            time: now,
            dt_s,
            sensing,
        };
        let out = self.controller.step(self.model, &mut self.data, &input);
        let status = out.status;
        let phase = out.phase;
        let speed_capped = out.speed_capped;
        let min_body = out.min_body_distance_m.unwrap_or(f64::INFINITY);
        let ssm_margin = out.ssm.margin_m.unwrap_or(f64::INFINITY);
        for (dst, src) in self.qd_cmd.iter_mut().zip(out.qd_cmd.iter()) {
            *dst = *src;
        }
        times.control_ns = t3.elapsed().as_nanos() as u64;

        // 5. Servo.
        let t4 = Instant::now();
        // While the controller brakes, the robot runs its own stop ramp (a path-keeping
        // stop at the joints' acceleration limits); otherwise the servo follows the command.
        if status.is_braking() {
            self.servo.brake(
                self.model,
                &mut self.q,
                &mut self.qd,
                dt_s,
                self.fallback_acceleration_rad_s2,
            );
        } else {
            self.servo
                .step(self.model, &mut self.q, &mut self.qd, &self.qd_cmd, dt_s);
        }
        forward_kinematics(self.model, &mut self.data, &self.q);
        update_capsules(self.model, &mut self.data);
        times.servo_ns = t4.elapsed().as_nanos() as u64;

        // 6. Record.
        let tool = Point3::from(self.data.base_from_tip.translation.vector);
        let tcp_speed = (tool - self.tool_prev).norm() / dt_s;
        self.tool_prev = tool;
        let hand_true =
            crate::human::true_hand(truth_in_world, self.arm).unwrap_or(self.hand_true_prev);
        self.hand_true_prev = hand_true;
        let truth_capsules = body_capsules(truth_in_world);
        let true_hand_in_zone = self
            .workspace
            .meeting_spheres
            .iter()
            .any(|s| s.contains(&hand_true));
        let true_min_body = true_min_body_distance_m(
            &self.data.capsules_in_base,
            &truth_capsules,
            true_hand_in_zone.then_some(self.arm),
        );
        let mut link_origins = Vec::with_capacity(self.model.dof() + 2);
        link_origins.push(Point3::origin());
        link_origins.extend(self.data.origins_in_base.iter().copied());
        link_origins.push(tool);
        let record = TickRecord {
            tick,
            t_s: now.as_secs_f64(),
            hand_true_in_world: hand_true,
            hand_in_world: hand,
            tool_in_world: tool,
            tool_rotation_in_world: self.data.base_from_tip.rotation,
            distance_m: (hand_true - tool).norm(),
            sensed_distance_m: hand.map(|h| (h - tool).norm()),
            hand_sigma_m: hand.map(|_| hand_sigma_m),
            q: self.q.clone(),
            qd: self.qd.clone(),
            link_origins_in_world: link_origins,
            tcp_speed_m_s: tcp_speed,
            min_body_distance_m: min_body,
            true_min_body_distance_m: true_min_body,
            true_hand_in_zone,
            ssm_margin_m: ssm_margin,
            status,
            phase,
            speed_capped,
            fused,
            fusion_status,
            stage_times: times,
        };
        (record, views_in_world)
    }
}

/// The smallest surface distance (m) between the robot's link capsules and the body capsules
/// `body` (world), leaving out the hand and forearm of `exclude_receiving` (the receiving limb
/// in the hand-over zone); +∞ without a body.
pub fn true_min_body_distance_m(
    robot: &[Capsule],
    body: &[Option<Capsule>; BodyPart::COUNT],
    exclude_receiving: Option<Side>,
) -> f64 {
    let mut best = f64::INFINITY;
    for (part, capsule) in BodyPart::ALL.iter().zip(body) {
        let Some(b) = capsule else { continue };
        if exclude_receiving.is_some_and(|side| part.is_receiving_limb(side)) {
            continue;
        }
        for r in robot {
            best = best.min(r.distance_to(b).1);
        }
    }
    best
}
