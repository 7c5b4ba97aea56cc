//! The per-tick controller: explicit state, preallocated scratch, one `step` per sample.

use crate::config::{
    AvoidanceMode, ControlError, ControllerParams, HandOverRule, MAX_HAND_OVER_CONFIRM_TICKS,
    SsmMode,
};
use crate::terms::{
    cap_norm, protective_distance_m, quaternion_error, ssm_speed_scale, stop_offset_error,
};
use handover_core::geometry::closest_points_segment_segment;
use handover_core::{
    BodyPart, Capsule, ControlStatus, Point3, TimeNs, Twist, UnitQuaternion, Vector3,
};
use handover_robot::{
    ArmData, ArmModel, braking_speed_bounds, forward_kinematics, jacobian_at_tip, jjt,
    point_jacobian, scale_to_speed_limits, update_capsules,
};
use nalgebra::{DVector, Matrix6, Matrix6xX, Vector6};

/// Everything the controller needs for one tick (world = robot base, F_R).
#[derive(Debug, Clone, Copy)]
pub struct ControllerInput<'a> {
    /// Measured joint positions (rad), length = dof.
    pub q: &'a [f64],
    /// Measured joint velocities (rad/s), length = dof.
    pub qd: &'a [f64],
    /// The hand target p_h (m, world); `None` = missing or stale → zero command, `StaleInput`.
    pub hand_in_world: Option<Point3>,
    /// Body capsules in the world frame, indexed by [`BodyPart::index`] (`None` = not tracked).
    pub body_capsules_in_world: &'a [Option<Capsule>; BodyPart::COUNT],
    /// True if the receiving (hand-over) hand is the right one.
    pub receiving_side_right: bool,
    /// Time of validity of the human data.
    pub time: TimeNs,
    /// Control period Δt_k (s), > 0 (the paper: 1/30 s).
    pub dt_s: f64,
}

impl Default for ControllerState {
    fn default() -> Self {
        Self {
            desired_orientation: None,
            previous_hand: None,
            previous_body: None,
            hand_over_latched: None,
            hand_over_distances_m: [f64::INFINITY; MAX_HAND_OVER_CONFIRM_TICKS],
            hand_over_streak: 0,
            hand_over_streak_sphere: None,
        }
    }
}

/// Memory carried from tick to tick (explicit, so a step can be replayed).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerState {
    /// φ_h: the desired tool orientation, the tool's orientation at the first step after
    /// construction or [`Controller::reset`] (the paper: "equal to the initial value").
    pub desired_orientation: Option<UnitQuaternion>,
    /// Previous hand position and its time, for the human speed.
    pub previous_hand: Option<(Point3, TimeNs)>,
    /// Previous body capsules and their time, for the human approach speed.
    pub previous_body: Option<([Option<Capsule>; BodyPart::COUNT], TimeNs)>,
    /// The meeting sphere (index) in which the hand-over was latched, and the hand position
    /// at the latch (m, world), if any.
    pub hand_over_latched: Option<(usize, Point3)>,
    /// Recent hand–tool distances (m) while hand and tool shared meeting sphere
    /// `hand_over_streak_sphere`, newest at `hand_over_streak % 16`, for the averaged
    /// hand-over test.
    pub hand_over_distances_m: [f64; MAX_HAND_OVER_CONFIRM_TICKS],
    /// Number of consecutive ticks recorded in `hand_over_distances_m`.
    pub hand_over_streak: usize,
    /// The sphere of the current streak.
    pub hand_over_streak_sphere: Option<usize>,
}

/// The closest robot-link / body-part pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPair {
    /// Index of the link capsule in `ArmModel::capsules`.
    pub link: usize,
    /// The body part.
    pub part: BodyPart,
    /// Surface distance (m): axis distance minus both radii (negative = overlap).
    pub distance_m: f64,
    /// Closest point on the link axis (m, world).
    pub on_link: Point3,
    /// Closest point on the body-part axis (m, world).
    pub on_body: Point3,
}

/// The repulsion acting on one link capsule this tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkTerm {
    /// Surface distance (m) to the closest repelling body part (∞ when none).
    pub distance_m: f64,
    /// Repulsive speed v_rep(d) (m/s), 0 outside the influence distance.
    pub repulsion_m_s: f64,
    /// Unit direction of the push (from the body toward the link), world.
    pub direction: Vector3,
}

/// ISO/TS 15066 speed-and-separation monitoring of this tick (research reproduction, not a
/// safety function).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SsmReport {
    /// S_p (m) for the final command.
    pub protective_distance_m: f64,
    /// Minimum separation − S_p (m); `None` without a body.
    pub margin_m: Option<f64>,
    /// Human approach speed v_h (m/s) used (measured, or the assumed one).
    pub human_speed_m_s: f64,
    /// True when v_h was measured from consecutive positions.
    pub human_speed_measured: bool,
    /// Speed of the hand (m/s) from consecutive hand positions; `None` on the first sample.
    pub hand_speed_m_s: Option<f64>,
    /// Robot speed toward the human v_r (m/s, ≥ 0) of the final command.
    pub robot_speed_m_s: f64,
    /// Factor applied to the command by the `scale_speed` mode (1 = none).
    pub scale: f64,
}

/// Every term of the command, kept separately for plots and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlTerms {
    /// Following twist `C [e_p; e_o]` with the linear part capped (Table 1 line 6).
    pub follow_twist: Twist,
    /// Repulsive linear velocity of the tool p_dot_ea (m/s, world; Table 1 line 7).
    pub avoidance_velocity_m_s: Vector3,
    /// The twist actually inverted: follow + avoidance, linear part capped (line 8).
    pub task_twist: Twist,
    /// Per link capsule: the repulsion (all modes report it; only `whole_arm` uses the
    /// non-tool links).
    pub links: Vec<LinkTerm>,
    /// Number of non-tool links pushed in `whole_arm` mode.
    pub whole_arm_active_links: usize,
    /// True when the pushes conflicted and only the closest link's push was kept.
    pub whole_arm_critical_only: bool,
    /// Joint velocity of the null-space terms (centring + whole-arm push), rad/s.
    pub null_space_qd: DVector<f64>,
    /// Whole-arm part of `null_space_qd`, rad/s (zero in other modes).
    pub whole_arm_qd: DVector<f64>,
    /// Factor of the TCP cap on the task twist's linear part (1 = not capped).
    pub tcp_cap_scale: f64,
    /// Common factor of the joint-speed-limit scaling.
    pub joint_speed_scale: f64,
    /// Common factor of the final TCP check on `J q̇`.
    pub final_tcp_scale: f64,
    /// Number of joints saturated by the braking bounds.
    pub saturated_joints: usize,
    /// Smallest singular value of the tip Jacobian when it is below the threshold ε
    /// (exact); otherwise a certified lower bound ≥ ε (see `sigma_min_if_below`).
    pub sigma_min: f64,
    /// Damping λ used.
    pub damping: f64,
}

/// The controller's decision for one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerOutput {
    /// Joint-velocity command (rad/s), length = dof.
    pub qd_cmd: DVector<f64>,
    /// The rule that governed the command (priority order of [`ControlStatus`]).
    pub status: ControlStatus,
    /// True when the TCP cap or a joint speed limit scaled the command.
    pub speed_capped: bool,
    /// The terms.
    pub terms: ControlTerms,
    /// Tool (flange) position (m, world).
    pub tool_in_world: Point3,
    /// Tool orientation (world).
    pub tool_rotation: UnitQuaternion,
    /// |p_h − p_e| (m); `None` without a hand.
    pub hand_tool_distance_m: Option<f64>,
    /// Minimum link–body surface distance (m), excluding the receiving hand and forearm while
    /// the hand is inside a meeting sphere; `None` without a body.
    pub min_body_distance_m: Option<f64>,
    /// The pair realising `min_body_distance_m`.
    pub closest_pair: Option<ClosestPair>,
    /// Speed and separation monitoring.
    pub ssm: SsmReport,
    /// |e_o| (dimensionless, sin of half the angle) of this tick.
    pub orientation_error_norm: f64,
    /// True if the hand is inside a meeting sphere (the receiving limb does not repel).
    pub in_hand_over_zone: bool,
}

/// Preallocated per-tick scratch.
#[derive(Debug, Clone)]
struct Scratch {
    jm: Matrix6xX<f64>,
    z: DVector<f64>,
    tmp: DVector<f64>,
    task_qd: DVector<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    saturated: Vec<bool>,
    sat_value: Vec<f64>,
    link_closest: Vec<Option<ClosestPair>>,
    q_pred: Vec<f64>,
    data_end: ArmData,
    g_critical: DVector<f64>,
}

/// The hand-following controller (see the crate docs for the law and the rules).
#[derive(Debug, Clone)]
pub struct Controller {
    params: ControllerParams,
    /// The explicit state used by [`Controller::step`].
    pub state: ControllerState,
    tool_capsule: Option<usize>,
    scratch: Scratch,
    output: ControllerOutput,
}

impl Controller {
    /// A controller for `model` with validated `params`.
    ///
    /// # Errors
    /// [`ControlError::WrongLength`] if `q0_rad` does not match the arm,
    /// [`ControlError::MissingSpeedLimit`] if a joint has no speed limit.
    pub fn new(model: &ArmModel, params: ControllerParams) -> Result<Self, ControlError> {
        let n = model.dof();
        if params.q0_rad.len() != n {
            return Err(ControlError::WrongLength {
                field: "q0_rad".into(),
                expected: n,
                got: params.q0_rad.len(),
            });
        }
        if let Some(j) = model.joints.iter().find(|j| j.limits.velocity.is_none()) {
            return Err(ControlError::MissingSpeedLimit {
                joint: j.name.clone(),
            });
        }
        let ncap = model.capsules.len();
        // The tool capsule is the last capsule attached to the last joint frame.
        let tool_capsule = model.capsules.iter().rposition(|c| c.frame == n);
        let zeros = DVector::zeros(n);
        Ok(Self {
            params,
            state: ControllerState::default(),
            tool_capsule,
            scratch: Scratch {
                jm: Matrix6xX::zeros(n),
                z: zeros.clone(),
                tmp: zeros.clone(),
                task_qd: zeros.clone(),
                lo: vec![0.0; n],
                hi: vec![0.0; n],
                saturated: vec![false; n],
                sat_value: vec![0.0; n],
                link_closest: vec![None; ncap],
                q_pred: vec![0.0; n],
                data_end: model.new_data(),
                g_critical: zeros.clone(),
            },
            output: ControllerOutput {
                qd_cmd: zeros.clone(),
                status: ControlStatus::StaleInput,
                speed_capped: false,
                terms: ControlTerms {
                    follow_twist: Twist::default(),
                    avoidance_velocity_m_s: Vector3::zeros(),
                    task_twist: Twist::default(),
                    links: vec![LinkTerm::default(); ncap],
                    whole_arm_active_links: 0,
                    whole_arm_critical_only: false,
                    null_space_qd: zeros.clone(),
                    whole_arm_qd: zeros,
                    tcp_cap_scale: 1.0,
                    joint_speed_scale: 1.0,
                    final_tcp_scale: 1.0,
                    saturated_joints: 0,
                    sigma_min: 0.0,
                    damping: 0.0,
                },
                tool_in_world: Point3::origin(),
                tool_rotation: UnitQuaternion::identity(),
                hand_tool_distance_m: None,
                min_body_distance_m: None,
                closest_pair: None,
                ssm: SsmReport::default(),
                orientation_error_norm: 0.0,
                in_hand_over_zone: false,
            },
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The last output.
    pub fn output(&self) -> &ControllerOutput {
        &self.output
    }

    /// Forgets all memory and captures the desired orientation from configuration `q`
    /// (the tool's orientation there). `q` must have length dof.
    pub fn reset(&mut self, model: &ArmModel, data: &mut ArmData, q: &[f64]) {
        self.state = ControllerState::default();
        if q.len() == model.dof() && q.iter().all(|x| x.is_finite()) {
            forward_kinematics(model, data, q);
            self.state.desired_orientation = Some(data.base_from_tip.rotation);
        }
    }

    /// One tick with the controller's own [`Controller::state`].
    pub fn step(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        input: &ControllerInput<'_>,
    ) -> &ControllerOutput {
        let mut state = std::mem::take(&mut self.state);
        self.step_with_state(model, data, &mut state, input);
        self.state = state;
        &self.output
    }

    /// One tick with an explicit `state` (read and updated). Does not allocate.
    ///
    /// Invalid input (wrong lengths, non-finite values, `dt_s ≤ 0`) gives a zero command
    /// with status `StaleInput`, never a panic; so does a non-finite result.
    pub fn step_with_state(
        &mut self,
        model: &ArmModel,
        data: &mut ArmData,
        state: &mut ControllerState,
        input: &ControllerInput<'_>,
    ) -> &ControllerOutput {
        let n = model.dof();
        let valid = input.q.len() == n
            && input.qd.len() == n
            && input.q.iter().chain(input.qd.iter()).all(|x| x.is_finite())
            && input.dt_s.is_finite()
            && input.dt_s > 0.0
            && data.jacobian_tip.ncols() == n
            && data.capsules_in_base.len() == model.capsules.len()
            && self.output.qd_cmd.len() == n
            && self.output.terms.links.len() == model.capsules.len();
        self.clear_output();
        if !valid {
            return &self.output;
        }
        let p = &self.params;
        let out = &mut self.output;
        let sc = &mut self.scratch;

        // Kinematics (Table 1 line 4).
        forward_kinematics(model, data, input.q);
        update_capsules(model, data);
        let tool = Point3::from(data.base_from_tip.translation.vector);
        let rot = data.base_from_tip.rotation;
        out.tool_in_world = tool;
        out.tool_rotation = rot;
        let desired = *state.desired_orientation.get_or_insert(rot);
        let e_o = quaternion_error(&rot, &desired);
        out.orientation_error_norm = e_o.norm();

        let hand = input
            .hand_in_world
            .filter(|h| h.coords.iter().all(|x| x.is_finite()));
        out.in_hand_over_zone =
            hand.is_some_and(|h| p.meeting_spheres.iter().any(|s| s.contains(&h)));
        out.hand_tool_distance_m = hand.map(|h| (h - tool).norm());

        // Distances: every link capsule against every (non-exempt) body capsule.
        let law = &p.avoidance.repulsion;
        let influence = law.influence_distance_m();
        let mut closest: Option<ClosestPair> = None;
        for (l, cap) in data.capsules_in_base.iter().enumerate() {
            let mut best: Option<ClosestPair> = None;
            for (k, body) in input.body_capsules_in_world.iter().enumerate() {
                let Some(body) = body else { continue };
                let part = BodyPart::ALL[k];
                if out.in_hand_over_zone && part.is_receiving_limb(input.receiving_side_right) {
                    continue;
                }
                // Lower bound from the bounding spheres of the two axes: skip the exact query
                // when it cannot beat this link's best so far.
                if let Some(b) = best {
                    let (ca, ha) = centre_half_length(&cap.segment);
                    let (cb, hb) = centre_half_length(&body.segment);
                    let lower = (ca - cb).norm() - ha - hb - cap.radius_m - body.radius_m;
                    if lower >= b.distance_m {
                        continue;
                    }
                }
                let cp = closest_points_segment_segment(&cap.segment, &body.segment);
                let d = cp.distance_m - cap.radius_m - body.radius_m;
                if d.is_finite() && best.is_none_or(|b| d < b.distance_m) {
                    best = Some(ClosestPair {
                        link: l,
                        part,
                        distance_m: d,
                        on_link: cp.on_first,
                        on_body: cp.on_second,
                    });
                }
            }
            sc.link_closest[l] = best;
            let term = &mut out.terms.links[l];
            *term = LinkTerm {
                distance_m: f64::INFINITY,
                repulsion_m_s: 0.0,
                direction: Vector3::zeros(),
            };
            if let Some(b) = best {
                term.distance_m = b.distance_m;
                let dir = b.on_link - b.on_body;
                let nrm = dir.norm();
                if b.distance_m < influence && nrm > 1e-9 {
                    term.repulsion_m_s = law.speed(b.distance_m);
                    term.direction = dir / nrm;
                }
                if closest.is_none_or(|c| b.distance_m < c.distance_m) {
                    closest = Some(b);
                }
            }
        }
        out.closest_pair = closest;
        out.min_body_distance_m = closest.map(|c| c.distance_m);

        // Human approach speed at the closest pair (ISO/TS 15066 v_h).
        let (v_h, measured) =
            human_approach_speed(state, input, closest, p.ssm.assumed_human_speed_m_s);
        out.ssm.human_speed_m_s = v_h;
        out.ssm.human_speed_measured = measured;

        // Hand speed from consecutive hand positions (logged).
        if let (Some(h), Some((hp, tp))) = (hand, state.previous_hand) {
            let dt = (input.time.0 - tp.0) as f64 * 1e-9;
            if dt > 0.0 {
                out.ssm.hand_speed_m_s = Some((h - hp).norm() / dt);
            }
        }
        // Memory for the next tick.
        if let Some(h) = hand {
            state.previous_hand = Some((h, input.time));
        }
        state.previous_body = Some((*input.body_capsules_in_world, input.time));

        // Table 1 gating.
        let Some(hand) = hand else {
            out.status = ControlStatus::StaleInput;
            finish_ssm(out, p, data, model);
            return &self.output;
        };
        let dist = (hand - tool).norm();
        if let Some((i, _)) = state.hand_over_latched {
            // Released when the hand leaves the sphere it was latched in.
            if !p.meeting_spheres.get(i).is_some_and(|s| s.contains(&hand)) {
                state.hand_over_latched = None;
            }
        }
        if state.hand_over_latched.is_none() {
            let same = p
                .meeting_spheres
                .iter()
                .position(|s| s.contains(&hand) && s.contains(&tool));
            // Distance history of the current streak in one shared sphere.
            if same.is_none() || same != state.hand_over_streak_sphere {
                state.hand_over_streak = 0;
            }
            state.hand_over_streak_sphere = same;
            if same.is_some() {
                state.hand_over_distances_m[state.hand_over_streak % MAX_HAND_OVER_CONFIRM_TICKS] =
                    dist;
                state.hand_over_streak += 1;
            }
            let n = p.hand_over_confirm_ticks;
            let close_enough = match p.hand_over_rule {
                HandOverRule::SameMeetingSphere => true,
                HandOverRule::SameMeetingSphereAtStopDistance => {
                    state.hand_over_streak >= n && {
                        let newest = state.hand_over_streak - 1;
                        let mean = (0..n)
                            .map(|k| {
                                state.hand_over_distances_m
                                    [(newest - k) % MAX_HAND_OVER_CONFIRM_TICKS]
                            })
                            .sum::<f64>()
                            / n as f64;
                        mean <= p.hand_stop_distance_m + p.hand_over_tolerance_m
                    }
                }
            };
            if close_enough && let Some(i) = same {
                state.hand_over_latched = Some((i, hand));
                state.hand_over_streak = 0;
            }
        }
        if !p.operational_sphere.contains(&hand) {
            out.status = ControlStatus::OutsideOperationalSpace;
            finish_ssm(out, p, data, model);
            return &self.output;
        }
        // While latched the robot holds its hand-over pose: it keeps regulating to R_H from
        // the hand position frozen at the latch (the servo's residual motion is taken back
        // instead of drifting), and ignores later hand motion inside the sphere.
        let holding = state.hand_over_latched.is_some();
        let target = state.hand_over_latched.map_or(hand, |(_, h)| h);

        // Hand following (line 6): v = C [e_p; e_o], e_p with the R_H offset, linear capped.
        let e_p = stop_offset_error(&target, &tool, p.hand_stop_distance_m);
        let (follow_lin, follow_scale) = cap_norm(&(e_p * p.gain_c_per_s), p.max_tcp_speed_m_s);
        let omega = e_o * p.gain_c_per_s;
        out.terms.follow_twist = Twist {
            linear: follow_lin,
            angular: omega,
        };

        // Collision avoidance at the tool (line 7), sum (line 8), cap again.
        let mut avoid = Vector3::zeros();
        if p.avoidance.mode != AvoidanceMode::Off
            && let Some(t) = self.tool_capsule
        {
            let term = out.terms.links[t];
            avoid = term.direction * term.repulsion_m_s;
            // In the hand-over zone the repulsion may steer the tool but not stop its
            // approach: remove the component against ĥ (see
            // `AvoidanceConfig::approach_priority_in_hand_over_zone`).
            if p.avoidance.approach_priority_in_hand_over_zone
                && out.in_hand_over_zone
                && let Some(h_hat) = nalgebra::Unit::try_new(target - tool, 1e-9)
            {
                let against = avoid.dot(&h_hat);
                if against < 0.0 {
                    avoid -= h_hat.into_inner() * against;
                }
            }
        }
        out.terms.avoidance_velocity_m_s = avoid;
        let (task_lin, task_scale) = cap_norm(&(follow_lin + avoid), p.max_tcp_speed_m_s);
        out.terms.tcp_cap_scale = follow_scale * task_scale;
        out.terms.task_twist = Twist {
            linear: task_lin,
            angular: omega,
        };
        let v = out.terms.task_twist.to_vector6();
        let avoiding = avoid.norm() > p.avoidance.status_threshold_m_s;

        // Damped least squares with adaptive damping.
        jacobian_at_tip(model, data);
        sc.jm.copy_from(&data.jacobian_tip);
        let eps = p.damping.singular_value_threshold;
        let sigma_min = sigma_min_if_below(&jjt(&sc.jm), eps);
        let lmin2 = p.damping.min_damping * p.damping.min_damping;
        let lambda2 = if sigma_min < eps {
            let r = sigma_min / eps;
            (p.damping.max_damping * p.damping.max_damping * (1.0 - r * r)).max(lmin2)
        } else {
            lmin2
        };
        out.terms.sigma_min = sigma_min;
        out.terms.damping = lambda2.sqrt();
        let near_singular = sigma_min < eps;

        // Null-space vector z: centring k (q0 − q) plus the whole-arm pushes.
        for i in 0..n {
            sc.z[i] = p.null_space_gain_per_s * (p.q0_rad[i] - input.q[i]);
        }
        out.terms.whole_arm_qd.fill(0.0);
        let mut whole_arm_significant = false;
        if p.avoidance.mode == AvoidanceMode::WholeArm {
            // Every moving non-tool link within the influence distance is pushed along n̂ by
            // the minimum-norm q̇ giving its closest point the speed v_rep along n̂:
            // g v / (|g|² + ε²), g = J_pᵀ n̂. The sum z_wa goes into the null space of the hand
            // task. With 7 joints and a 6-D task that null space is the 1-D self-motion (the
            // elbow), so pushes of different links can conflict; if the projected sum would
            // move the most critical (closest) link toward the body (g_cᵀ N z_wa < 0), only
            // that link's push is kept, which provably never does (g_cᵀ N g_c ≥ 0, N ⪰ 0).
            let eps2 = p.avoidance.whole_arm_damping_m * p.avoidance.whole_arm_damping_m;
            let mut critical: Option<usize> = None;
            for (l, cap) in model.capsules.iter().enumerate() {
                let term = out.terms.links[l];
                if Some(l) == self.tool_capsule || cap.frame == 0 || term.repulsion_m_s <= 0.0 {
                    continue;
                }
                let Some(pair) = sc.link_closest[l] else {
                    continue;
                };
                let jp = point_jacobian(model, data, cap.frame, &pair.on_link);
                jp.tr_mul_to(&term.direction, &mut sc.tmp);
                let k = term.repulsion_m_s / (sc.tmp.norm_squared() + eps2);
                out.terms.whole_arm_qd.axpy(k, &sc.tmp, 1.0);
                out.terms.whole_arm_active_links += 1;
                whole_arm_significant |= term.repulsion_m_s > p.avoidance.status_threshold_m_s;
                if critical.is_none_or(|b| term.distance_m < out.terms.links[b].distance_m) {
                    critical = Some(l);
                    sc.g_critical.copy_from(&sc.tmp);
                    sc.g_critical *= k;
                }
            }
            if out.terms.whole_arm_active_links > 1 {
                // N z_wa with the full Jacobian and this tick's damping.
                let mut m: Matrix6<f64> = jjt(&sc.jm);
                for d in 0..6 {
                    m[(d, d)] += lambda2;
                }
                if let Some(chol) = m.cholesky() {
                    let jz: Vector6<f64> = &sc.jm * &out.terms.whole_arm_qd;
                    let y = chol.solve(&jz);
                    sc.jm.tr_mul_to(&y, &mut sc.tmp);
                    let mut effect = 0.0;
                    for i in 0..n {
                        effect += sc.g_critical[i] * (out.terms.whole_arm_qd[i] - sc.tmp[i]);
                    }
                    if effect < 0.0 {
                        out.terms.whole_arm_qd.copy_from(&sc.g_critical);
                        out.terms.whole_arm_active_links = 1;
                        out.terms.whole_arm_critical_only = true;
                    }
                }
            }
            sc.z += &out.terms.whole_arm_qd;
        }

        // Joint-limit braking bounds (rad/s): stop `margin` inside each limit with the joint's
        // deceleration, and never cross that point within one tick.
        let margin = p.joint_limits.braking_margin_rad;
        let acc = p.joint_limits.fallback_acceleration_rad_s2;
        for i in 0..n {
            let lim = &model.joints[i].limits;
            let (down, _) = braking_speed_bounds(model, i, input.q[i] - margin, acc);
            let (_, up) = braking_speed_bounds(model, i, input.q[i] + margin, acc);
            let d_down = (input.q[i] - margin - lim.lower).max(0.0);
            let d_up = (lim.upper - margin - input.q[i]).max(0.0);
            sc.lo[i] = -down.min(d_down / input.dt_s);
            sc.hi[i] = up.min(d_up / input.dt_s);
            sc.saturated[i] = false;
        }

        // Solve, saturating joints that violate their bounds and re-solving the task with the
        // others (a simple form of Flacco's saturation in the null space).
        let mut saturated_count = 0;
        let mut qd_ok = false;
        for iter in 0..=n {
            let l2 = if iter == 0 {
                lambda2
            } else {
                lambda2.max(p.damping.max_damping * p.damping.max_damping)
            };
            // Residual task: v − J_sat q̇_sat, with saturated columns removed from J_m.
            let mut v_res = v;
            for i in 0..n {
                if sc.saturated[i] {
                    v_res -= data.jacobian_tip.column(i) * sc.sat_value[i];
                }
            }
            let mut m: Matrix6<f64> = jjt(&sc.jm);
            for d in 0..6 {
                m[(d, d)] += l2;
            }
            let Some(chol) = m.cholesky() else { break };
            // Task part.
            let y = chol.solve(&v_res);
            sc.jm.tr_mul_to(&y, &mut sc.task_qd);
            // Null-space part N z = z − J_mᵀ (J_m J_mᵀ + λ²)⁻¹ J_m z, saturated entries zeroed.
            for i in 0..n {
                sc.tmp[i] = if sc.saturated[i] { 0.0 } else { sc.z[i] };
            }
            let jz: Vector6<f64> = &sc.jm * &sc.tmp;
            let yz = chol.solve(&jz);
            let qd_cmd = &mut out.qd_cmd;
            sc.jm.tr_mul_to(&yz, qd_cmd);
            for i in 0..n {
                qd_cmd[i] = sc.tmp[i] - qd_cmd[i];
                out.terms.null_space_qd[i] = qd_cmd[i];
                qd_cmd[i] += sc.task_qd[i];
                if sc.saturated[i] {
                    qd_cmd[i] = sc.sat_value[i];
                }
            }
            let mut any = false;
            for i in 0..n {
                if sc.saturated[i] {
                    continue;
                }
                let x = qd_cmd[i];
                if x < sc.lo[i] || x > sc.hi[i] {
                    sc.saturated[i] = true;
                    sc.sat_value[i] = x.clamp(sc.lo[i], sc.hi[i]);
                    sc.jm.column_mut(i).fill(0.0);
                    saturated_count += 1;
                    any = true;
                }
            }
            qd_ok = true;
            if !any {
                break;
            }
        }
        if !qd_ok {
            out.qd_cmd.fill(0.0);
        }
        for i in 0..n {
            out.qd_cmd[i] = out.qd_cmd[i].clamp(sc.lo[i], sc.hi[i]);
        }
        out.terms.saturated_joints = saturated_count;

        // Joint speed limits: one common factor keeps the direction.
        let qd_slice = out.qd_cmd.as_mut_slice();
        out.terms.joint_speed_scale = scale_to_speed_limits(model, qd_slice);

        // Final TCP check on the linear part of J q̇ (null space and avoidance included).
        // (1) the command itself: |(J q̇_cmd)_lin| ≤ v_max. (2) the motion it will cause: the
        // first-order servo makes the actual velocity
        //   v_i(s) = clamp(α q̇_meas,i + (1 − α) s q̇_cmd,i,  q̇_meas,i ± a_i Δt,  ±v_max,i),
        // α = exp(−Δt/τ); the largest s ∈ [0, 1] with |(J v(s))_lin| ≤ v_max with J at the
        // start and at the predicted end q + Δt v(1) of the tick is taken (bisection when
        // the clamps make v(s) non-affine). The chord the tool travels in one tick is bounded
        // by the largest |J v| along the way, so the cap holds on the motion.
        let cap_eff = p.max_tcp_speed_m_s * (1.0 - TCP_CAP_MARGIN);
        let b_cmd = tcp_linear(&data.jacobian_tip, &out.qd_cmd);
        let mut s_fin = largest_scale(&Vector3::zeros(), &b_cmd, cap_eff);
        let mut coasting = false;
        if p.servo_time_constant_s > 0.0 {
            let alpha = (-input.dt_s / p.servo_time_constant_s).exp();
            let predict = |s: f64, out_v: &mut DVector<f64>, qd_cmd: &DVector<f64>| {
                for i in 0..n {
                    let lim = &model.joints[i].limits;
                    let mut v = alpha * input.qd[i] + (1.0 - alpha) * s * qd_cmd[i];
                    if let Some(a) = lim.acceleration {
                        v = v.clamp(input.qd[i] - a * input.dt_s, input.qd[i] + a * input.dt_s);
                    }
                    if let Some(vm) = lim.velocity {
                        v = v.clamp(-vm, vm);
                    }
                    out_v[i] = v;
                }
            };
            sc.jm.copy_from(&data.jacobian_tip);
            predict(s_fin, &mut sc.tmp, &out.qd_cmd);
            for i in 0..n {
                sc.q_pred[i] = input.q[i] + sc.tmp[i] * input.dt_s;
            }
            forward_kinematics(model, &mut sc.data_end, &sc.q_pred);
            let j_end = jacobian_at_tip(model, &mut sc.data_end);
            let f = |s: f64, buf: &mut DVector<f64>| {
                predict(s, buf, &out.qd_cmd);
                tcp_linear(&sc.jm, buf)
                    .norm()
                    .max(tcp_linear(j_end, buf).norm())
            };
            if f(s_fin, &mut sc.tmp) > cap_eff {
                if f(0.0, &mut sc.tmp) > cap_eff {
                    // Even a zero command would exceed the cap: the servo's deceleration
                    // clamps would break the joint-speed cancellation of a near-singular
                    // motion. Coast instead: command the measured velocity slowed down
                    // uniformly, as fast as the acceleration limits allow (keeping its
                    // direction), and not above the cap itself.
                    // Uniform slowdown q̇_cmd = c q̇_meas changes joint i by (1 − α)(1 − c)|q̇_i|,
                    // which the servo follows unclamped iff c ≥ 1 − a_i Δt / ((1 − α)|q̇_i|).
                    let mut c: f64 = 0.0;
                    for i in 0..n {
                        let a = model.joints[i].limits.acceleration.unwrap_or(acc);
                        let dv = (1.0 - alpha) * input.qd[i].abs();
                        if dv > 0.0 {
                            c = c.max(1.0 - a * input.dt_s / dv);
                        }
                    }
                    for i in 0..n {
                        sc.tmp[i] = input.qd[i];
                    }
                    let meas = tcp_linear(&sc.jm, &sc.tmp).norm();
                    if c * meas > cap_eff {
                        c = cap_eff / meas;
                    }
                    for i in 0..n {
                        out.qd_cmd[i] = (c * input.qd[i]).clamp(sc.lo[i], sc.hi[i]);
                    }
                    s_fin = 1.0;
                    coasting = true;
                } else {
                    let (mut lo, mut hi) = (0.0, s_fin);
                    for _ in 0..12 {
                        let mid = 0.5 * (lo + hi);
                        if f(mid, &mut sc.tmp) <= cap_eff {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    s_fin = lo;
                }
            }
        }
        out.terms.final_tcp_scale = s_fin;
        if s_fin < 1.0 {
            out.qd_cmd *= s_fin;
        }
        out.speed_capped = coasting
            || out.terms.tcp_cap_scale < 1.0
            || out.terms.joint_speed_scale < 1.0
            || out.terms.final_tcp_scale < 1.0;

        // SSM (and the optional scaling).
        let ssm_scale = finish_ssm(out, p, data, model);

        if out.qd_cmd.iter().any(|x| !x.is_finite()) {
            out.qd_cmd.fill(0.0);
            out.status = ControlStatus::StaleInput;
            return &self.output;
        }
        out.status = if holding {
            ControlStatus::HandOverReached
        } else if ssm_scale < 1.0 {
            ControlStatus::SeparationLimited
        } else if saturated_count > 0 {
            ControlStatus::AtJointLimit
        } else if near_singular {
            ControlStatus::NearSingularity
        } else if avoiding || whole_arm_significant {
            ControlStatus::Avoiding
        } else if out.speed_capped {
            ControlStatus::SpeedCapped
        } else {
            ControlStatus::Following
        };
        &self.output
    }

    fn clear_output(&mut self) {
        let o = &mut self.output;
        o.qd_cmd.fill(0.0);
        o.status = ControlStatus::StaleInput;
        o.speed_capped = false;
        let t = &mut o.terms;
        t.follow_twist = Twist::default();
        t.avoidance_velocity_m_s = Vector3::zeros();
        t.task_twist = Twist::default();
        for l in t.links.iter_mut() {
            *l = LinkTerm {
                distance_m: f64::INFINITY,
                ..LinkTerm::default()
            };
        }
        t.whole_arm_active_links = 0;
        t.whole_arm_critical_only = false;
        t.null_space_qd.fill(0.0);
        t.whole_arm_qd.fill(0.0);
        t.tcp_cap_scale = 1.0;
        t.joint_speed_scale = 1.0;
        t.final_tcp_scale = 1.0;
        t.saturated_joints = 0;
        t.sigma_min = 0.0;
        t.damping = 0.0;
        o.hand_tool_distance_m = None;
        o.min_body_distance_m = None;
        o.closest_pair = None;
        o.ssm = SsmReport {
            scale: 1.0,
            ..SsmReport::default()
        };
        o.orientation_error_norm = 0.0;
        o.in_hand_over_zone = false;
    }
}

/// Relative margin of the final TCP check (0.2 %), which absorbs the servo's convex blend
/// of the previous actual velocity (capped under the previous Jacobian) with the command.
pub const TCP_CAP_MARGIN: f64 = 0.002;

/// Centre and half length of a segment.
fn centre_half_length(s: &handover_core::Segment) -> (Point3, f64) {
    (nalgebra::center(&s.a, &s.b), 0.5 * (s.b - s.a).norm())
}

/// σ_min of `J` from `M = J Jᵀ` (6 × 6), computed exactly (symmetric eigen-decomposition)
/// only when it may be below `eps`. The cheap certificate: balance the rows,
/// `M_w = D M D` with `D = diag(1, 1, 1, w, w, w)`, `w = 0.4` m (so that linear and angular
/// rows have similar scale); since `D ⪯ I`, `λ_min(M) ≥ λ_min(M_w)`. With `L` the Cholesky
/// factor of `M_w + μ I` (μ = 1e-12), `det = Π L_ii²` and, by the AM–GM inequality on the
/// other five eigenvalues, `λ_min(M_w) ≥ det / (tr/5)⁵ − μ`. When that bound is ≥ ε² its
/// square root is returned (a certified lower bound ≥ ε: no damping, no `NearSingularity`);
/// otherwise the exact value.
fn sigma_min_if_below(m: &Matrix6<f64>, eps: f64) -> f64 {
    const MU: f64 = 1e-12;
    const W: f64 = 0.4;
    let mut mm = *m;
    for r in 0..6 {
        for c in 0..6 {
            let wr = if r < 3 { 1.0 } else { W };
            let wc = if c < 3 { 1.0 } else { W };
            mm[(r, c)] *= wr * wc;
        }
        mm[(r, r)] += MU;
    }
    let tr = mm.trace();
    if let Some(ch) = mm.cholesky() {
        let l = ch.l_dirty();
        let mut det = 1.0;
        for d in 0..6 {
            det *= l[(d, d)] * l[(d, d)];
        }
        let bound = det / (tr / 5.0).powi(5) - MU;
        if bound.is_finite() && bound >= eps * eps {
            return bound.sqrt();
        }
    }
    m.symmetric_eigenvalues().min().max(0.0).sqrt()
}

/// `(J q̇)_lin` (m/s).
fn tcp_linear(j: &Matrix6xX<f64>, qd: &DVector<f64>) -> Vector3 {
    let jq: Vector6<f64> = j * qd;
    Vector3::new(jq[0], jq[1], jq[2])
}

/// Largest `s ∈ [0, 1]` with `|a + s b| ≤ c` (0 if `|a| ≥ c` already).
fn largest_scale(a: &Vector3, b: &Vector3, c: f64) -> f64 {
    if (a + b).norm() <= c {
        return 1.0;
    }
    let aa = a.norm_squared();
    if aa >= c * c {
        return 0.0;
    }
    let bb = b.norm_squared();
    let ab = a.dot(b);
    // Positive root of bb s² + 2 ab s + aa − c² = 0 (its discriminant is > 0 since aa < c²).
    let disc = (ab * ab - bb * (aa - c * c)).max(0.0);
    ((-ab + disc.sqrt()) / bb).clamp(0.0, 1.0)
}

/// The human's approach speed toward the robot at the closest pair (m/s, ≥ 0), from the
/// displacement of the closest body point (same segment parameter) since the previous
/// tick; the assumed speed when it cannot be measured.
fn human_approach_speed(
    state: &ControllerState,
    input: &ControllerInput<'_>,
    closest: Option<ClosestPair>,
    assumed: f64,
) -> (f64, bool) {
    let Some(c) = closest else {
        return (assumed, false);
    };
    let Some((prev, t_prev)) = &state.previous_body else {
        return (assumed, false);
    };
    let dt = (input.time.0 - t_prev.0) as f64 * 1e-9;
    let k = c.part.index();
    let (Some(now), Some(before)) = (&input.body_capsules_in_world[k], &prev[k]) else {
        return (assumed, false);
    };
    if dt <= 0.0 {
        return (assumed, false);
    }
    let s = now.segment.closest_parameter(&c.on_body);
    let vel = (now.segment.at(s) - before.segment.at(s)) / dt;
    let toward = c.on_link - c.on_body;
    let nrm = toward.norm();
    if nrm < 1e-9 || !vel.iter().all(|x| x.is_finite()) {
        return (vel.norm(), true);
    }
    ((vel.dot(&toward) / nrm).max(0.0), true)
}

/// Computes S_p and the margin for the current `out.qd_cmd`, applies the `scale_speed` mode,
/// and returns the factor applied.
fn finish_ssm(
    out: &mut ControllerOutput,
    p: &ControllerParams,
    data: &mut ArmData,
    model: &ArmModel,
) -> f64 {
    let v_h = out.ssm.human_speed_m_s;
    let Some(c) = out.closest_pair else {
        out.ssm.protective_distance_m = protective_distance_m(&p.ssm, v_h, 0.0);
        return 1.0;
    };
    let frame = model.capsules[c.link].frame;
    let jp = point_jacobian(model, data, frame, &c.on_link);
    let vel: Vector3 = jp * &out.qd_cmd;
    let toward = c.on_body - c.on_link;
    let nrm = toward.norm();
    let v_r = if nrm > 1e-9 {
        (vel.dot(&toward) / nrm).max(0.0)
    } else {
        vel.norm()
    };
    let mut scale = 1.0;
    if p.ssm.mode == SsmMode::ScaleSpeed {
        scale = ssm_speed_scale(&p.ssm, c.distance_m, v_h, v_r);
        if scale < 1.0 {
            out.qd_cmd *= scale;
        }
    }
    let v_r = v_r * scale;
    out.ssm.robot_speed_m_s = v_r;
    out.ssm.scale = scale;
    out.ssm.protective_distance_m = protective_distance_m(&p.ssm, v_h, v_r);
    out.ssm.margin_m = Some(c.distance_m - out.ssm.protective_distance_m);
    scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_robot::PAPER_Q0_RAD;

    #[test]
    fn sigma_min_certificate_is_a_lower_bound_and_exact_below_the_threshold() {
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        let mut checked_bound = 0;
        let mut above = 0;
        for k in 0..400 {
            // Deterministic spread of configurations, including q = 0 (singular) at k = 0.
            let q: Vec<f64> = (0..7)
                .map(|i| {
                    let x = ((k * 7 + i) as f64 * 0.618_033_988_75).fract() * 2.0 - 1.0;
                    x * 2.0 * (k.min(1) as f64)
                })
                .collect();
            forward_kinematics(&model, &mut data, &q);
            let m = jjt(jacobian_at_tip(&model, &mut data));
            let exact = m.symmetric_eigenvalues().min().max(0.0).sqrt();
            let eps = 0.05;
            let got = sigma_min_if_below(&m, eps);
            if exact < eps {
                assert!((got - exact).abs() < 1e-12, "{k}: {got} vs {exact}");
            }
            assert!(got <= exact + 1e-9, "{k}: bound {got} above exact {exact}");
            if got >= eps {
                checked_bound += 1;
            }
            if exact >= eps {
                above += 1;
            }
        }
        // The certificate avoids the eigen-decomposition in most configurations.
        assert!(
            checked_bound * 10 >= above * 9,
            "{checked_bound} of {above}"
        );
        forward_kinematics(&model, &mut data, &PAPER_Q0_RAD);
        let m = jjt(jacobian_at_tip(&model, &mut data));
        assert!(sigma_min_if_below(&m, 0.05) >= 0.05);
    }
}
