//! The standing placement of every embedded recorded test: feet below the table top (where
//! no foot is drawn, the shoulders 0.818 H above the world floor instead), nothing drawn
//! below the floor, trunk behind the table edge, stature within 10 % of the recording's own,
//! lost legs not drawn.

use handover_core::{BodyJoint, TrackingState};
use handover_perception::interpolate_at;
use handover_sim::{
    HumanSource, PreparedRecording, SHOULDER_HEIGHT_FRACTION, Scenario, TABLE_HEIGHT_M,
    TRUNK_CLEARANCE_M, TestConfig, prepare_recording,
};

const TRUNK: [BodyJoint; 6] = [
    BodyJoint::SpineBase,
    BodyJoint::SpineMid,
    BodyJoint::SpineShoulder,
    BodyJoint::Neck,
    BodyJoint::HipLeft,
    BodyJoint::HipRight,
];
const FEET: [BodyJoint; 4] = [
    BodyJoint::AnkleLeft,
    BodyJoint::FootLeft,
    BodyJoint::AnkleRight,
    BodyJoint::FootRight,
];
const LEGS: [BodyJoint; 6] = [
    BodyJoint::KneeLeft,
    BodyJoint::AnkleLeft,
    BodyJoint::FootLeft,
    BodyJoint::KneeRight,
    BodyJoint::AnkleRight,
    BodyJoint::FootRight,
];

/// How far (m) the floor found from the shoulders (the median over the frames checked of
/// shoulder center − 0.818 H) may be from the world floor: the placement puts the median
/// shoulder center of the whole track 0.818 H above it, and the person leans a little while
/// reaching (the embedded tests are within 2 mm).
const FLOOR_TOLERANCE_M: f64 = 0.02;

fn median(mut v: Vec<f64>) -> f64 {
    assert!(!v.is_empty());
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The recording's own head height above its own floor (m), from the raw file (before any
/// leg was dropped): for a motion-capture file whose frame is z up with the floor at z = 0,
/// the head's z; for a file whose ankles are tracked, the head above the lowest tracked
/// ankle along the recording's up, plus 0.07 m of ankle above the sole; otherwise (legs
/// lost) the head above the shoulders plus the shoulder height 0.818 H of the stature H
/// from the arm alone, (upper arm + forearm) / 0.332 (Drillis & Contini).
fn own_head_height(test: &TestConfig, prep: &PreparedRecording) -> f64 {
    let HumanSource::Recording {
        recording,
        format,
        arm,
        ..
    } = &test.human
    else {
        unreachable!()
    };
    let (text, origin) = handover_sim::recording_text(test, recording, None).unwrap();
    let (raw, _) = format
        .parse(
            &text,
            &origin,
            &handover_perception::ValidationConfig::cleaning(),
        )
        .unwrap();
    let frame = raw.meta("frame").unwrap_or("");
    let head = |f: &handover_core::Skeleton| f.usable(BodyJoint::Head);
    if frame.contains("motion-capture world frame, z up") {
        return median(raw.frames.iter().filter_map(head).map(|p| p.z).collect());
    }
    let up = prep.world_from_recording.rotation.inverse() * handover_core::Vector3::z();
    let st = prep.standing.as_ref().unwrap();
    if st.floor_from.starts_with("ankles") {
        return median(
            raw.frames
                .iter()
                .filter_map(|f| {
                    let h = head(f)?;
                    let ankle = [BodyJoint::AnkleLeft, BodyJoint::AnkleRight]
                        .into_iter()
                        .filter(|j| f.state(*j) == TrackingState::Tracked)
                        .map(|j| (h - f.position(j)).dot(&up))
                        .max_by(f64::total_cmp)?;
                    Some(ankle + 0.07)
                })
                .collect(),
        );
    }
    let (sh, el, wr) = (arm.shoulder(), elbow(*arm), arm.wrist());
    let seg = |a: BodyJoint, b: BodyJoint| {
        median(
            raw.frames
                .iter()
                .filter_map(|f| Some((f.usable(a)? - f.usable(b)?).norm()))
                .collect(),
        )
    };
    let stature = (seg(sh, el) + seg(el, wr)) / (0.186 + 0.146);
    let head_above_shoulders = median(
        raw.frames
            .iter()
            .filter_map(|f| {
                let l = f.usable(BodyJoint::ShoulderLeft)?;
                let r = f.usable(BodyJoint::ShoulderRight)?;
                Some((head(f)?.coords - (l.coords + r.coords) * 0.5).dot(&up))
            })
            .collect(),
    );
    0.818 * stature + head_above_shoulders
}

fn elbow(side: handover_core::Side) -> BodyJoint {
    match side {
        handover_core::Side::Left => BodyJoint::ElbowLeft,
        handover_core::Side::Right => BodyJoint::ElbowRight,
    }
}

#[test]
fn every_embedded_test_stands_behind_the_table_at_its_own_stature() {
    let s = Scenario::paper_protocol();
    let table = &s.workspace.table;
    let top = table.top_center_m.z;
    let floor = top - TABLE_HEIGHT_M;
    let edge = table.bounds_m().1[0];
    let mut checked = 0;
    for test in s.tests.iter().filter(|t| t.set == "recorded") {
        let mp = s.workspace.meeting_spheres[test.meeting_index()].center_m;
        let prep = prepare_recording(test, mp, table, None).unwrap();
        let st = prep.standing.as_ref().expect("hand_at_meeting_point");
        let w = &prep.world_from_recording;
        let from = handover_core::TimeNs(prep.onset.0 - 2_000_000_000);
        let frames: Vec<_> = prep
            .track
            .frames
            .iter()
            .filter(|f| f.time >= from && f.time <= prep.end)
            .map(|f| f.transformed(w))
            .collect();
        assert!(!frames.is_empty());
        let (mut trunk_min_x, mut feet_max_z, mut legs_max_z) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        // Frames that show a foot (ankle or foot joint), and the lowest drawn joint per frame.
        let feet_frames = frames
            .iter()
            .filter(|f| FEET.iter().any(|j| f.usable(*j).is_some()))
            .count();
        let lowest_z = frames
            .iter()
            .filter_map(|f| {
                BodyJoint::ALL
                    .iter()
                    .filter_map(|j| f.usable(*j))
                    .map(|p| p.z)
                    .min_by(f64::total_cmp)
            })
            .min_by(f64::total_cmp)
            .expect("a drawn joint");
        // The world floor from the shoulders: shoulder center − 0.818 H, per frame.
        let shoulder_floor: Vec<f64> = frames
            .iter()
            .filter_map(|f| {
                let l = f.usable(BodyJoint::ShoulderLeft)?;
                let r = f.usable(BodyJoint::ShoulderRight)?;
                Some(0.5 * (l.z + r.z) - SHOULDER_HEIGHT_FRACTION * st.stature_m)
            })
            .collect();
        let shoulder_frames = shoulder_floor.len();
        let shoulder_floor = median(shoulder_floor);
        for f in &frames {
            for j in TRUNK {
                if let Some(p) = f.usable(j) {
                    trunk_min_x = trunk_min_x.min(p.x);
                }
            }
            for j in FEET {
                if let Some(p) = f.usable(j) {
                    feet_max_z = feet_max_z.max(p.z);
                }
            }
            for j in LEGS {
                if let Some(p) = f.usable(j) {
                    legs_max_z = legs_max_z.max(p.z);
                }
            }
        }
        let head_z = median(
            frames
                .iter()
                .filter_map(|f| f.usable(BodyJoint::Head))
                .map(|p| p.z)
                .collect(),
        );
        let placed_head = head_z - floor;
        let own_head = own_head_height(test, &prep);
        let end = interpolate_at(&prep.track, prep.end)
            .unwrap()
            .transformed(w);
        let hand = handover_sim::true_hand(&end, test_arm(test)).unwrap();
        eprintln!(
            "{}: stature {:.2} m from {}; head {:.2} m above the floor (own {:.2} m); trunk x ≥ {:.2}; feet z ≤ {:.2}; legs z ≤ {:.2}; hand {:?} vs mp {:?}, moved back {:.2}; legs dropped {}; {:?}",
            test.name,
            st.stature_m,
            st.floor_from,
            placed_head,
            own_head,
            trunk_min_x,
            feet_max_z,
            legs_max_z,
            hand,
            mp,
            st.moved_back_m,
            st.legs_dropped,
            st.warning
        );
        assert!(
            trunk_min_x >= edge + TRUNK_CLEARANCE_M - 1e-9,
            "{}: trunk at x = {trunk_min_x:.3} m, in front of the table edge {edge} m",
            test.name
        );
        eprintln!(
            "{}: {} frames, {feet_frames} with a foot, {shoulder_frames} with both shoulders; floor {floor:.3} m, from the shoulders {shoulder_floor:.3} m; lowest drawn joint z {lowest_z:.3} m",
            test.name,
            frames.len()
        );
        if feet_frames > 0 {
            assert!(
                feet_max_z < top,
                "{}: a foot at z = {feet_max_z:.3} m, above the table top",
                test.name
            );
        } else {
            // No foot drawn (the legs are lost or absent): the person must still stand on
            // the world floor, the shoulders 0.818 H above it, and nothing drawn below it.
            assert!(
                shoulder_frames * 2 >= frames.len(),
                "{}: only {shoulder_frames} of {} frames show both shoulders",
                test.name,
                frames.len()
            );
            assert!(
                (shoulder_floor - floor).abs() < FLOOR_TOLERANCE_M,
                "{}: the shoulders put the floor at z = {shoulder_floor:.3} m, the world floor is at {floor:.3} m",
                test.name
            );
        }
        assert!(
            lowest_z < top,
            "{}: nothing drawn below the table top (lowest z = {lowest_z:.3} m)",
            test.name
        );
        assert!(
            lowest_z > floor - FLOOR_TOLERANCE_M,
            "{}: a joint drawn at z = {lowest_z:.3} m, below the floor {floor:.3} m",
            test.name
        );
        assert!(
            legs_max_z < top,
            "{}: a leg joint drawn at z = {legs_max_z:.3} m, through the table",
            test.name
        );
        assert!(
            (placed_head / own_head - 1.0).abs() < 0.10,
            "{}: head {placed_head:.3} m above the floor, {own_head:.3} m in the recording",
            test.name
        );
        // The hand is over the meeting point unless the trunk had to move back; any miss
        // above the tolerance is reported.
        let miss = hand - mp;
        assert!((st.hand_miss_m - miss).norm() < 1e-9);
        assert_eq!(
            st.warning.is_some(),
            miss.norm() > handover_sim::PLACEMENT_TOLERANCE_M
        );
        if st.moved_back_m == 0.0 {
            assert!(miss.x.abs() < 1e-9 && miss.y.abs() < 1e-9, "{miss:?}");
        }
        assert_eq!(prep.placement_warning, st.warning);
        if test.name == "test1" {
            // The Kinect recording's legs are inferred (the sensor lost them) and lie across
            // the robot when drawn: every one of them is dropped.
            assert!(st.legs_dropped > 1000, "{}", st.legs_dropped);
        }
        checked += 1;
    }
    assert_eq!(checked, 4);
}

fn test_arm(test: &TestConfig) -> handover_core::Side {
    match &test.human {
        HumanSource::Recording { arm, .. } => *arm,
        HumanSource::MinimumJerk { arm, .. } => *arm,
    }
}
