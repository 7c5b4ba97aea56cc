//! A plain tick record for tests (of this crate and its users): hand at (0.6, 0, 0.5), the
//! tool on the x axis, at rest, nothing near.
#![doc(hidden)]

use handover_core::{
    ControlStatus, FusionStatus, HandOverPhase, Point3, Skeleton, TickRecord, TimeNs,
    UnitQuaternion,
};

/// Tick `k` (at 30 Hz) with the tool at x = `tool_x` (m), y = 0, z = 0.5, the true and sensed
/// hand at (0.6, 0, 0.5), 7 joints at rest, status `Following`, phase `approach`.
pub fn tick_at(k: u64, tool_x: f64) -> TickRecord {
    let hand = Point3::new(0.6, 0.0, 0.5);
    let tool = Point3::new(tool_x, 0.0, 0.5);
    TickRecord {
        tick: k,
        t_s: k as f64 / 30.0,
        hand_true_in_world: hand,
        hand_in_world: Some(hand),
        tool_in_world: tool,
        tool_rotation_in_world: UnitQuaternion::identity(),
        distance_m: (hand - tool).norm(),
        sensed_distance_m: Some((hand - tool).norm()),
        hand_sigma_m: Some(0.0),
        q: vec![0.0; 7],
        qd: vec![0.0; 7],
        link_origins_in_world: vec![],
        tcp_speed_m_s: 0.0,
        min_body_distance_m: 1.0,
        true_min_body_distance_m: 1.0,
        true_hand_in_zone: false,
        ssm_margin_m: 1.0,
        status: ControlStatus::Following,
        phase: HandOverPhase::Approach,
        speed_capped: false,
        fused: Skeleton::empty(TimeNs(0)),
        fusion_status: FusionStatus::Both,
        stage_times: Default::default(),
    }
}
