//! The placement rule `hand_at_meeting_point`: the person stands on the floor behind the
//! table edge, upright, at their own stature, and reaches the meeting point by a horizontal
//! shift only.
//!
//! # Rule ([`stand_person`])
//! 1. **Rotation.** Upright, facing the robot: `handover_perception::PersonPlacement`'s
//!    rotation from the torso (the recording's up, right and forward mapped to world +z, +y
//!    and −x).
//! 2. **Height: the floor.** The world floor lies [`TABLE_HEIGHT_M`] below the table top.
//!    The recording's own floor is found along its up direction, in this order:
//!    - *ankles*: when at least [`MIN_ANKLE_FRAME_FRACTION`] of the frames show a tracked
//!      ankle below the hips, the floor is the median per-frame lowest ankle minus the
//!      ankle height `0.039 H` (H = stature);
//!    - *its own floor*: a motion-capture recording in a z-up world frame (its `frame`
//!      metadata says so and its spine is within 10° of +z) keeps z = 0 as the floor;
//!    - *segment lengths*: otherwise (legs not recorded or lost), the stature H is the mean
//!      of `(l_upper_arm + l_forearm) / (0.186 + 0.146)` and of the shoulders' height above
//!      the hips `/ (0.818 − 0.530)` (the arm alone without hips), and the floor lies
//!      `0.818 H` below the shoulder center.
//!
//!    The fractions are Drillis & Contini's segment lengths as fractions of stature
//!    (Winter, *Biomechanics and Motor Control of Human Movement*, Fig. 4.1). Either way the
//!    recording's own vertical distances are kept: only a rigid transform is applied.
//! 3. **Horizontal shift.** The (x, y) shift puts the hand point at the reach end on the
//!    meeting point's (x, y); if that would bring a trunk joint (spine, neck, hips) closer
//!    than [`TRUNK_CLEARANCE_M`] to the table edge at any frame from
//!    [`TRUNK_WINDOW_BEFORE_ONSET_S`] before the onset to the reach end, the person is moved
//!    back along +x until none does.
//! 4. **What cannot be reached is said.** When the hand at the reach end misses the meeting
//!    point by more than [`PLACEMENT_TOLERANCE_M`] (it ends above or below it, or short of
//!    it because the trunk stays behind the edge), [`StandingPlacement::warning`] says by how
//!    much and why; the run's results carry it.
//! 5. **Lost legs are not drawn.** A knee, ankle or foot that the sensor only inferred, or
//!    that lies less than [`LEG_BELOW_HIP_M`] below the hip center (a standing person's legs
//!    hang below the hips), is marked not tracked in that frame, so it is neither drawn nor
//!    used as an obstacle.

use handover_core::{
    BodyJoint, Point3, Pose, Side, SkeletonTrack, Table, TimeNs, TrackingState, Vector3,
};
use handover_perception::{hand_point, interpolate_at};
use handover_results::median;

/// Height of the table top above the floor (m): the world floor is at
/// `table.top_center_m.z − TABLE_HEIGHT_M`. A standard 0.85 m work table.
pub const TABLE_HEIGHT_M: f64 = 0.85;

/// Smallest distance (m) between the table edge and any trunk joint. The joints lie on the
/// body's midline, about 0.10 m behind its front, so 0.05 m is a person leaning against
/// the edge.
pub const TRUNK_CLEARANCE_M: f64 = 0.05;

/// A reach that ends within this distance (m) of its meeting point counts as reaching it.
pub const PLACEMENT_TOLERANCE_M: f64 = 0.02;

/// A move back (m) below this is not given as a reason in the placement warning: it would
/// print as "0.00 m short of it".
pub const MOVED_BACK_REPORT_M: f64 = 0.005;

/// The trunk is kept behind the edge from this long (s) before the reach onset.
pub const TRUNK_WINDOW_BEFORE_ONSET_S: f64 = 2.0;

/// The ankles are used for the floor when at least this fraction of the frames shows one.
pub const MIN_ANKLE_FRAME_FRACTION: f64 = 0.25;

/// A leg joint closer than this (m) below the hip center, or above it, is taken as lost.
pub const LEG_BELOW_HIP_M: f64 = 0.15;

/// Shoulder height as a fraction of stature (Drillis & Contini).
pub const SHOULDER_HEIGHT_FRACTION: f64 = 0.818;
/// Ankle height as a fraction of stature (Drillis & Contini).
pub const ANKLE_HEIGHT_FRACTION: f64 = 0.039;
/// Upper-arm length as a fraction of stature (Drillis & Contini).
pub const UPPER_ARM_FRACTION: f64 = 0.186;
/// Forearm length as a fraction of stature (Drillis & Contini).
pub const FOREARM_FRACTION: f64 = 0.146;
/// Hip (greater trochanter) height as a fraction of stature (Drillis & Contini).
pub const HIP_HEIGHT_FRACTION: f64 = 0.530;

/// A recording whose `frame` metadata names a "world frame, z up" and whose spine points
/// within about 10° of its +z keeps its own floor z = 0 (motion capture).
const WORLD_FRAME_MIN_COS: f64 = 0.985;

const TRUNK_JOINTS: [BodyJoint; 6] = [
    BodyJoint::SpineBase,
    BodyJoint::SpineMid,
    BodyJoint::SpineShoulder,
    BodyJoint::Neck,
    BodyJoint::HipLeft,
    BodyJoint::HipRight,
];

const LEG_JOINTS: [BodyJoint; 6] = [
    BodyJoint::KneeLeft,
    BodyJoint::AnkleLeft,
    BodyJoint::FootLeft,
    BodyJoint::KneeRight,
    BodyJoint::AnkleRight,
    BodyJoint::FootRight,
];

/// The result of [`stand_person`].
#[derive(Debug, Clone, PartialEq)]
pub struct StandingPlacement {
    /// `world_from_recording`: the rigid transform that places the person.
    pub world_from_recording: Pose,
    /// Estimated stature H (m): the shoulders' midpoint's height above the floor / 0.818.
    pub stature_m: f64,
    /// How the floor was found (`ankles (n frames)` or `arm lengths (…)`).
    pub floor_from: String,
    /// Hand point at the reach end minus the meeting point (m), world frame.
    pub hand_miss_m: Vector3,
    /// Distance (m) by which the person was moved back to keep the trunk behind the edge.
    pub moved_back_m: f64,
    /// Set when the reach does not get to the meeting point (see the module docs).
    pub warning: Option<String>,
    /// Leg joint positions (joint × frame) marked not tracked as lost.
    pub legs_dropped: usize,
}

fn shoulder_center(s: &handover_core::Skeleton) -> Option<Point3> {
    match (
        s.usable(BodyJoint::ShoulderLeft),
        s.usable(BodyJoint::ShoulderRight),
    ) {
        (Some(l), Some(r)) => Some(Point3::from((l.coords + r.coords) * 0.5)),
        _ => s.usable(BodyJoint::SpineShoulder),
    }
}

fn hip_center(s: &handover_core::Skeleton) -> Option<Point3> {
    match (s.usable(BodyJoint::HipLeft), s.usable(BodyJoint::HipRight)) {
        (Some(l), Some(r)) => Some(Point3::from((l.coords + r.coords) * 0.5)),
        _ => s.usable(BodyJoint::SpineBase),
    }
}

/// Marks lost leg joints of `track` not tracked (rule 5 of the module docs); `up` is the
/// recording's up direction. Returns how many joint positions were marked.
pub fn drop_lost_legs(track: &mut SkeletonTrack, up: &Vector3) -> usize {
    let mut dropped = 0;
    for f in &mut track.frames {
        let hip_up = hip_center(f).map(|h| h.coords.dot(up));
        for j in LEG_JOINTS {
            let state = f.state(j);
            if !state.is_usable() {
                continue;
            }
            let lost = state == TrackingState::Inferred
                || match hip_up {
                    Some(h) => f.position(j).coords.dot(up) > h - LEG_BELOW_HIP_M,
                    None => true,
                };
            if lost {
                let p = f.position(j);
                f.set(j, p, TrackingState::NotTracked);
                dropped += 1;
            }
        }
    }
    dropped
}

/// Places a recorded person by the rule of the module docs.
///
/// `rotation_pose` is the upright placement (only its rotation is used); `track` the cleaned
/// recording, whose lost legs are marked not tracked here; `(onset, end)` the chosen reach;
/// `side` the reaching arm. `label` names the test in the warning.
///
/// # Errors
/// A message when the track shows no shoulder center, no arm to measure and no ankles, or no
/// hand point at the reach end.
#[allow(clippy::too_many_arguments)]
pub fn stand_person(
    track: &mut SkeletonTrack,
    rotation_pose: &Pose,
    onset: TimeNs,
    end: TimeNs,
    side: Side,
    meeting_point: Point3,
    table: &Table,
    label: &str,
) -> Result<StandingPlacement, String> {
    let rotation = rotation_pose.rotation;
    let up = rotation.inverse() * Vector3::z();
    let legs_dropped = drop_lost_legs(track, &up);
    let up_of = |p: Point3| p.coords.dot(&up);
    // Shoulder-center height and arm lengths, medians over the track.
    let shoulder_up = median(
        track
            .frames
            .iter()
            .filter_map(shoulder_center)
            .map(up_of)
            .collect(),
    )
    .ok_or_else(|| format!("{}: no frame shows the shoulder center", track.name))?;
    let seg = |a: BodyJoint, b: BodyJoint| {
        median(
            track
                .frames
                .iter()
                .filter_map(|f| Some((f.usable(a)? - f.usable(b)?).norm()))
                .collect(),
        )
    };
    let arm = |s: Side| {
        let (sh, el, wr) = match s {
            Side::Left => (
                BodyJoint::ShoulderLeft,
                BodyJoint::ElbowLeft,
                BodyJoint::WristLeft,
            ),
            Side::Right => (
                BodyJoint::ShoulderRight,
                BodyJoint::ElbowRight,
                BodyJoint::WristRight,
            ),
        };
        Some((seg(sh, el)?, seg(el, wr)?))
    };
    let ankle_ups: Vec<f64> = track
        .frames
        .iter()
        .filter_map(|f| {
            let hip = up_of(hip_center(f)?);
            [BodyJoint::AnkleLeft, BodyJoint::AnkleRight]
                .into_iter()
                .filter(|j| f.state(*j) == TrackingState::Tracked)
                .map(|j| up_of(f.position(j)))
                .filter(|a| *a < hip - LEG_BELOW_HIP_M)
                .min_by(f64::total_cmp)
        })
        .collect();
    let a = ANKLE_HEIGHT_FRACTION / SHOULDER_HEIGHT_FRACTION;
    let world_frame_up = track
        .meta("frame")
        .is_some_and(|f| f.contains("world frame, z up"))
        && up.z > WORLD_FRAME_MIN_COS;
    let (floor_up, floor_from) = if !track.frames.is_empty()
        && ankle_ups.len() as f64 >= MIN_ANKLE_FRAME_FRACTION * track.frames.len() as f64
    {
        let n = ankle_ups.len();
        let ankle = median(ankle_ups).unwrap_or(0.0);
        // floor = ankle − 0.039 H with H = (shoulder − floor) / 0.818.
        (
            (ankle - a * shoulder_up) / (1.0 - a),
            format!("ankles ({n} frames)"),
        )
    } else if world_frame_up {
        (
            0.0,
            "the recording's own floor (z = 0 of its z-up world frame)".to_owned(),
        )
    } else {
        let other = match side {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        };
        let (ua, fa) = arm(side).or_else(|| arm(other)).ok_or_else(|| {
            format!(
                "{}: shows neither ankles nor a whole arm; cannot find the person's height",
                track.name
            )
        })?;
        let h_arm = (ua + fa) / (UPPER_ARM_FRACTION + FOREARM_FRACTION);
        let trunk = median(
            track
                .frames
                .iter()
                .filter_map(|f| {
                    let l = f.usable(BodyJoint::ShoulderLeft)?;
                    let r = f.usable(BodyJoint::ShoulderRight)?;
                    let h = match (f.usable(BodyJoint::HipLeft), f.usable(BodyJoint::HipRight)) {
                        (Some(hl), Some(hr)) => (hl.coords + hr.coords) * 0.5,
                        _ => return None,
                    };
                    Some((((l.coords + r.coords) * 0.5) - h).dot(&up))
                })
                .collect(),
        );
        let (h, from) = match trunk {
            Some(t) => {
                let h_trunk = t / (SHOULDER_HEIGHT_FRACTION - HIP_HEIGHT_FRACTION);
                (
                    0.5 * (h_arm + h_trunk),
                    format!(
                        "segment lengths (upper arm {ua:.3} m + forearm {fa:.3} m: H {h_arm:.2} m; shoulders above hips {t:.3} m: H {h_trunk:.2} m; mean)"
                    ),
                )
            }
            None => (
                h_arm,
                format!("segment lengths (upper arm {ua:.3} m + forearm {fa:.3} m)"),
            ),
        };
        (shoulder_up - SHOULDER_HEIGHT_FRACTION * h, from)
    };
    let stature_m = (shoulder_up - floor_up) / SHOULDER_HEIGHT_FRACTION;
    let floor_z = table.top_center_m.z - TABLE_HEIGHT_M;
    let hand_end = interpolate_at(track, end)
        .and_then(|s| hand_point(&s, side))
        .map(|(p, _)| rotation * p)
        .ok_or_else(|| format!("{}: no hand point at the reach end", track.name))?;
    // Vertical: the recording's floor on the world floor.
    let tz = floor_z - floor_up;
    let mut t = Vector3::new(
        meeting_point.x - hand_end.x,
        meeting_point.y - hand_end.y,
        tz,
    );
    // Horizontal: the trunk behind the edge (the person is on the +x side).
    let edge_x = table.bounds_m().1[0];
    let from = TimeNs(onset.0 - TimeNs::from_secs_f64(TRUNK_WINDOW_BEFORE_ONSET_S).0);
    let trunk_min_x = track
        .frames
        .iter()
        .filter(|f| f.time >= from && f.time <= end)
        .flat_map(|f| TRUNK_JOINTS.iter().filter_map(|j| f.usable(*j)))
        .map(|p| (rotation * p).x)
        .min_by(f64::total_cmp);
    let mut moved_back_m = 0.0;
    if let Some(xmin) = trunk_min_x {
        let need = edge_x + TRUNK_CLEARANCE_M - (xmin + t.x);
        if need > 0.0 {
            t.x += need;
            moved_back_m = need;
        }
    }
    let world_from_recording = Pose::from_parts(t.into(), rotation);
    let hand_world = hand_end + t;
    let miss = hand_world - meeting_point;
    let warning = placement_warning(label, meeting_point, miss, stature_m, moved_back_m, edge_x);
    Ok(StandingPlacement {
        world_from_recording,
        stature_m,
        floor_from,
        hand_miss_m: miss,
        moved_back_m,
        warning,
        legs_dropped,
    })
}

/// The warning of a placement whose hand at the reach end misses `meeting_point` by `miss`
/// (m, world frame; hand − meeting point), or `None` within [`PLACEMENT_TOLERANCE_M`]. The
/// reasons given: the vertical miss (above [`PLACEMENT_TOLERANCE_M`] / 2) at the person's
/// `stature_m` (m), and the move back `moved_back_m` (m, at least [`MOVED_BACK_REPORT_M`])
/// that keeps the trunk behind the table edge at x = `edge_x` (m).
fn placement_warning(
    label: &str,
    meeting_point: Point3,
    miss: Vector3,
    stature_m: f64,
    moved_back_m: f64,
    edge_x: f64,
) -> Option<String> {
    if miss.norm() <= PLACEMENT_TOLERANCE_M {
        return None;
    }
    let mut why = Vec::new();
    if miss.z.abs() > PLACEMENT_TOLERANCE_M / 2.0 {
        why.push(format!(
            "{:.2} m {} it at this person's stature ({stature_m:.2} m)",
            miss.z.abs(),
            if miss.z < 0.0 { "below" } else { "above" }
        ));
    }
    if moved_back_m >= MOVED_BACK_REPORT_M {
        why.push(format!(
            "{moved_back_m:.2} m short of it, so that the trunk stays {TRUNK_CLEARANCE_M:.2} m behind the table edge (x = {edge_x:.2} m)"
        ));
    }
    let why = if why.is_empty() {
        String::new()
    } else {
        format!(" ({})", why.join("; "))
    };
    Some(format!(
        "{label}: the reach cannot get to the meeting point ({:.2}, {:.2}, {:.2}) m by a horizontal placement: the hand ends {:.3} m from it{why}; the hand-over is judged where the hand is",
        meeting_point.x,
        meeting_point.y,
        meeting_point.z,
        miss.norm(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_back_below_5_mm_is_not_given_as_a_reason() {
        let mp = Point3::new(0.6, 0.0, 1.0);
        let below = Vector3::new(0.0, 0.0, -0.05);
        let w = |back: f64| placement_warning("test1", mp, below, 1.70, back, 1.25).unwrap();
        // 2 mm back: not a reason (it printed "0.00 m short of it").
        let small = w(0.002);
        assert!(!small.contains("short of it"), "{small}");
        assert!(!small.contains("0.00 m"), "{small}");
        assert!(
            small.contains("0.05 m below it at this person's stature (1.70 m)"),
            "{small}"
        );
        assert!(!w(MOVED_BACK_REPORT_M - 1e-9).contains("short of it"));
        // 5 mm and more: a reason, printed non-zero.
        assert!(
            w(MOVED_BACK_REPORT_M).contains("0.01 m short of it"),
            "{}",
            w(0.005)
        );
        assert!(w(0.12).contains("0.12 m short of it"));
        // Inside the tolerance: no warning at all.
        assert_eq!(
            placement_warning("t", mp, Vector3::new(0.0, 0.0, 0.019), 1.7, 0.1, 1.25),
            None
        );
        // A miss with no reason above its threshold: no empty brackets.
        let bare =
            placement_warning("t", mp, Vector3::new(0.021, 0.0, 0.0), 1.7, 0.001, 1.25).unwrap();
        assert!(!bare.contains("()"), "{bare}");
        assert!(
            bare.contains("the hand ends 0.021 m from it; the hand-over"),
            "{bare}"
        );
    }
}
