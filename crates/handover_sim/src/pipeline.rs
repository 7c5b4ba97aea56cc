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
    BodyPart, Capsule, ControlStatus, FusionStatus, HandOverPhase, Point3, Pose, Side, Skeleton,
    TickRecord, TimeNs, Workspace, body_capsules, body_part_sigmas, messages::StageTimesNs,
};
use handover_perception::FusionConfig;
use handover_perception::{
    DuplexFusion, FaultInjector, KinectModel, KinectNoiseState, VirtualKinect, hand_point,
    view_in_world,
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

/// What the sensing stage delivered for one tick ([`TickCore::sense_and_control`]).
#[derive(Debug, Clone, Copy)]
pub enum Sensed<'s> {
    /// Each sensor's view of this tick in the **world** frame (`None`: no new frame from
    /// that sensor), to be fused.
    Views([Option<&'s Skeleton>; 2]),
    /// Ideal sensing: the true skeleton, used as the fused one (no σ).
    Ideal(&'s Skeleton),
}

/// Where the two sensors are, for the fusion's uncertainty model.
#[derive(Debug, Clone, Copy)]
pub struct SensorSetup<'k> {
    /// The sensors' model (its noise enters the depth term of σ).
    pub kinect: &'k KinectModel,
    /// Each sensor's origin in the world (m).
    pub sensor_in_world: [Point3; 2],
    /// σ (m) of each sensor's calibrated pose.
    pub calibration_sigma_m: [f64; 2],
}

/// What stages 2–4 (fusion → hand target and body capsules → controller) decided in one
/// tick; the command itself is written into the caller's buffer.
#[derive(Debug, Clone, Copy)]
pub struct SensedControl {
    /// The fused skeleton (world), or the truth with ideal sensing.
    pub fused: Skeleton,
    /// Which views the fusion used.
    pub fusion_status: FusionStatus,
    /// The hand point p_h the controller used (world, m), if any.
    pub hand: Option<Point3>,
    /// σ of the hand point (m; 0 with ideal sensing).
    pub hand_sigma_m: f64,
    /// The controller's status.
    pub status: ControlStatus,
    /// The hand-over phase after this tick.
    pub phase: HandOverPhase,
    /// True when a speed limit scaled the command.
    pub speed_capped: bool,
    /// Robot–sensed-body surface distance (m; +∞ without a body).
    pub min_body_distance_m: f64,
    /// ISO/TS 15066 margin (m; +∞ without a body).
    pub ssm_margin_m: f64,
    /// Stage timers (ns): fusion, hand target and capsules, controller.
    pub fusion_ns: u64,
    /// See `fusion_ns`.
    pub human_ns: u64,
    /// See `fusion_ns`.
    pub control_ns: u64,
}

/// Stages 2–5 of a tick, shared by the offline [`Pipeline`] and the live loop
/// (`handover_live`): the duplex fusion, the hand target and body capsules, the controller
/// and the arm's kinematic state. Does not allocate per tick. A clone is an independent core
/// in the same state (the live loop's cache warm-up runs one).
#[derive(Debug, Clone)]
pub struct TickCore {
    data: ArmData,
    controller: Controller,
    fusion: DuplexFusion,
    arm: Side,
    /// Deceleration (rad/s²) of the stop ramp for joints without an acceleration limit.
    fallback_acceleration_rad_s2: f64,
}

impl TickCore {
    /// The core for `model` at the controller's `q0`. With `sensors`, the fusion's
    /// uncertainty model takes the sensors' noise model and positions (as a real cell's
    /// designer would know them).
    ///
    /// # Errors
    /// [`SimError::Controller`] or [`SimError::Sensors`] if the controller or the fusion
    /// cannot be built.
    pub fn new(
        model: &ArmModel,
        params: &ControllerParams,
        workspace: &Workspace,
        fusion: &FusionConfig,
        sensors: Option<SensorSetup<'_>>,
        arm: Side,
    ) -> Result<Self, SimError> {
        let mut data = model.new_data();
        forward_kinematics(model, &mut data, &params.q0_rad);
        update_capsules(model, &mut data);
        let mut fusion_config = *fusion;
        if let Some(s) = &sensors {
            fusion_config.uncertainty.lateral_noise_px = s.kinect.lateral_noise_px;
            fusion_config.uncertainty.depth_noise_scale = s.kinect.noise_scale;
        }
        let mut fusion =
            DuplexFusion::new(fusion_config).map_err(|source| SimError::Sensors { source })?;
        if let Some(s) = &sensors {
            fusion.set_sensors(s.sensor_in_world, s.calibration_sigma_m);
        }
        Ok(Self {
            data,
            controller: Controller::new(model, params.clone(), workspace.clone())?,
            fusion,
            arm,
            fallback_acceleration_rad_s2: params.joint_limits.fallback_acceleration_rad_s2,
        })
    }

    /// The arm's kinematic state (link frames and capsules) at the last
    /// [`TickCore::update_kinematics`].
    pub fn data(&self) -> &ArmData {
        &self.data
    }

    /// The controller (its parameters, workspace and state).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Stages 2–4 at time `now` with the arm at `q`, `qd`: fuses `sensed`, finds the hand
    /// target and body capsules, and runs the controller, whose joint-velocity command
    /// (rad/s) goes into `qd_cmd`.
    #[allow(clippy::too_many_arguments)] // Each argument is a distinct input of the tick.
    pub fn sense_and_control(
        &mut self,
        model: &ArmModel,
        sensed: Sensed<'_>,
        q: &[f64],
        qd: &[f64],
        now: TimeNs,
        dt_s: f64,
        qd_cmd: &mut [f64],
    ) -> SensedControl {
        // 2. Fusion in the world frame.
        let t1 = Instant::now();
        let (fused, fusion_status, joint_sigma_m, view_disagreement_m) = match sensed {
            Sensed::Views([a, b]) => {
                let out = self.fusion.update(a, b, now);
                (
                    out.skeleton,
                    out.status,
                    Some(out.sigma_m),
                    Some(out.view_disagreement_m),
                )
            }
            Sensed::Ideal(truth) => (*truth, FusionStatus::Both, None, None),
        };
        let fusion_ns = t1.elapsed().as_nanos() as u64;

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
        let human_ns = t2.elapsed().as_nanos() as u64;

        // 4. Controller.
        let t3 = Instant::now();
        let input = ControllerInput {
            q,
            qd,
            hand_in_world: hand,
            body_capsules_in_world: &body,
            receiving_side: self.arm,
            time: now,
            dt_s,
            sensing,
        };
        let out = self.controller.step(model, &mut self.data, &input);
        for (dst, src) in qd_cmd.iter_mut().zip(out.qd_cmd.iter()) {
            *dst = *src;
        }
        let control = SensedControl {
            fused,
            fusion_status,
            hand,
            hand_sigma_m,
            status: out.status,
            phase: out.phase,
            speed_capped: out.speed_capped,
            min_body_distance_m: out.min_body_distance_m.unwrap_or(f64::INFINITY),
            ssm_margin_m: out.ssm.margin_m.unwrap_or(f64::INFINITY),
            fusion_ns,
            human_ns,
            control_ns: 0,
        };
        SensedControl {
            control_ns: t3.elapsed().as_nanos() as u64,
            ..control
        }
    }

    /// Stage 5, the servo: advances `q`, `qd` by `dt_s` under `qd_cmd`, or, while `status`
    /// brakes, by the robot's own stop ramp (a path-keeping stop at the joints' acceleration
    /// limits), then updates the kinematic state. Does not allocate.
    #[allow(clippy::too_many_arguments)] // Each argument is a distinct input of the stage.
    pub fn servo_step(
        &mut self,
        model: &ArmModel,
        servo: &FirstOrderServo,
        status: ControlStatus,
        q: &mut [f64],
        qd: &mut [f64],
        qd_cmd: &[f64],
        dt_s: f64,
    ) {
        self.servo_advance(model, servo, status, q, qd, qd_cmd, dt_s);
        self.update_kinematics(model, q);
    }

    /// [`TickCore::servo_step`] without the kinematic update: the live loop sends its
    /// command first and calls [`TickCore::update_kinematics`] after (the next
    /// [`TickCore::sense_and_control`] recomputes the kinematics at its own `q` anyway).
    #[allow(clippy::too_many_arguments)] // As `servo_step`.
    pub fn servo_advance(
        &self,
        model: &ArmModel,
        servo: &FirstOrderServo,
        status: ControlStatus,
        q: &mut [f64],
        qd: &mut [f64],
        qd_cmd: &[f64],
        dt_s: f64,
    ) {
        if status.is_braking() {
            servo.brake(model, q, qd, dt_s, self.fallback_acceleration_rad_s2);
        } else {
            servo.step(model, q, qd, qd_cmd, dt_s);
        }
    }

    /// Recomputes the link frames and capsules at `q`.
    pub fn update_kinematics(&mut self, model: &ArmModel, q: &[f64]) {
        forward_kinematics(model, &mut self.data, q);
        update_capsules(model, &mut self.data);
    }
}

/// Everything that changes during a run.
#[derive(Debug)]
pub struct Pipeline<'a> {
    model: &'a ArmModel,
    servo: &'a FirstOrderServo,
    core: TickCore,
    workspace: Workspace,
    sensors: Option<&'a SensorRig>,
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
        self.core.controller.output()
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
        let origin = |p: &Pose| Point3::from(p.translation.vector);
        let setup = sensors.map(|rig| SensorSetup {
            kinect: &rig.kinects[0].model,
            sensor_in_world: [
                origin(&rig.world_from_sensor_used[0]),
                origin(&rig.world_from_sensor_used[1]),
            ],
            calibration_sigma_m: rig.calibration_sigma_m,
        });
        let core = TickCore::new(model, params, workspace, fusion, setup, arm)?;
        let q = params.q0_rad.clone();
        let tool = Point3::from(core.data().base_from_tip.translation.vector);
        Ok(Self {
            model,
            servo,
            core,
            workspace: workspace.clone(),
            sensors,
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
        // 1. Sensor views, in each sensor's frame (or the truth with ideal sensing), through
        //    the fault injectors (pass-through without faults).
        let t0 = Instant::now();
        let views: Option<[Option<Skeleton>; 2]> = self.sensors.map(|rig| {
            let caps = &self.core.data().capsules_in_base;
            let [na, nb] = &mut self.noise;
            let [fa, fb] = &mut self.faults;
            let a = rig.kinects[0].observe_with_state(na, truth_in_world, caps, &mut self.rng);
            let b = rig.kinects[1].observe_with_state(nb, truth_in_world, caps, &mut self.rng);
            [fa.apply(now, a), fb.apply(now, b)]
        });
        let sensors_ns = t0.elapsed().as_nanos() as u64;
        self.tick_views(tick, clock, truth_in_world, views, sensors_ns)
    }

    /// One tick with sensor views given from outside (each in its sensor's frame, as a
    /// sensor or `handover sensors` delivers them; `None` for a missing frame), instead of
    /// the pipeline's own virtual sensors: stages 2–6 of [`Pipeline::tick`]. `views` is
    /// ignored with ideal sensing (no [`SensorRig`]); `sensors_ns` is recorded as the
    /// sensor stage's time.
    pub fn tick_views(
        &mut self,
        tick: u64,
        clock: &dyn Clock,
        truth_in_world: &Skeleton,
        views: Option<[Option<Skeleton>; 2]>,
        sensors_ns: u64,
    ) -> (TickRecord, SensorViews) {
        let now = clock.now();
        let dt_s = 1.0 / self.rate_hz;
        let mut times = StageTimesNs {
            sensors_ns,
            ..StageTimesNs::default()
        };

        // 2.–4. Fusion in the world frame, hand target and body capsules, controller.
        let mut views_in_world: SensorViews = [None, None];
        let sensed = match (views, self.sensors) {
            (Some([a, b]), Some(rig)) => {
                views_in_world = [
                    a.map(|s| view_in_world(&s, &rig.world_from_sensor_used[0])),
                    b.map(|s| view_in_world(&s, &rig.world_from_sensor_used[1])),
                ];
                Sensed::Views([views_in_world[0].as_ref(), views_in_world[1].as_ref()])
            }
            _ => Sensed::Ideal(truth_in_world),
        };
        let c = self.core.sense_and_control(
            self.model,
            sensed,
            &self.q,
            &self.qd,
            now,
            dt_s,
            &mut self.qd_cmd,
        );
        times.fusion_ns = c.fusion_ns;
        times.human_ns = c.human_ns;
        times.control_ns = c.control_ns;
        let (fused, fusion_status, hand, hand_sigma_m) =
            (c.fused, c.fusion_status, c.hand, c.hand_sigma_m);
        let (status, phase, speed_capped) = (c.status, c.phase, c.speed_capped);
        let (min_body, ssm_margin) = (c.min_body_distance_m, c.ssm_margin_m);

        // 5. Servo.
        let t4 = Instant::now();
        self.core.servo_step(
            self.model,
            self.servo,
            status,
            &mut self.q,
            &mut self.qd,
            &self.qd_cmd,
            dt_s,
        );
        times.servo_ns = t4.elapsed().as_nanos() as u64;

        // 6. Record.
        let data = self.core.data();
        let tool = Point3::from(data.base_from_tip.translation.vector);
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
            &data.capsules_in_base,
            &truth_capsules,
            true_hand_in_zone.then_some(self.arm),
        );
        let mut link_origins = Vec::with_capacity(self.model.dof() + 2);
        link_origins.push(Point3::origin());
        link_origins.extend(data.origins_in_base.iter().copied());
        link_origins.push(tool);
        let record = TickRecord {
            tick,
            t_s: now.as_secs_f64(),
            hand_true_in_world: hand_true,
            hand_in_world: hand,
            tool_in_world: tool,
            tool_rotation_in_world: data.base_from_tip.rotation,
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
