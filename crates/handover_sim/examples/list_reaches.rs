//! Lists the outgoing reaches of every embedded recording, with how far the hand ends from
//! the trunk and how the standing placement (rule `hand_at_meeting_point`) fits them to the
//! default meeting points of their side: the numbers behind the choice of reaches in the
//! default scenario.
//!
//! `cargo run -p handover_sim --example list_reaches`

use handover_core::{BodyJoint, DEFAULT_MEETING_POINTS_M, Point3, Segment, Side, Workspace};
use handover_perception::interpolate_at;
use handover_sim::{EMBEDDED_RECORDINGS, HumanSource, PlacementRule, RecordingFormat, TestConfig};

fn main() {
    let table = Workspace::default().table;
    for (name, _) in EMBEDDED_RECORDINGS {
        let format = if name.starts_with("kinect_v2") {
            RecordingFormat::KinectReaderCsv
        } else {
            RecordingFormat::SkeletonTrackCsv
        };
        for arm in [Side::Right, Side::Left] {
            for reach_index in 0..20 {
                let test = TestConfig {
                    name: "probe".into(),
                    set: "probe".into(),
                    meeting_point: 1,
                    human: HumanSource::Recording {
                        recording: format!("embedded:{name}"),
                        format,
                        reach_index,
                        arm,
                        placement: PlacementRule::HandAtMeetingPoint,
                    },
                    controller_mode: None,
                };
                // The shoulder-level point of the arm's side.
                let mp = DEFAULT_MEETING_POINTS_M[if arm == Side::Right { 0 } else { 2 }];
                let Ok(p) = handover_sim::prepare_recording(
                    &test,
                    Point3::new(mp[0], mp[1], mp[2]),
                    &table,
                    None,
                ) else {
                    break;
                };
                let Some(s) = interpolate_at(&p.track, p.end) else {
                    continue;
                };
                let s = s.transformed(&p.world_from_recording);
                let hand = handover_sim::true_hand(&s, arm).unwrap_or(Point3::origin());
                let trunk = match (
                    s.usable(BodyJoint::SpineShoulder),
                    s.usable(BodyJoint::SpineBase),
                ) {
                    (Some(a), Some(b)) => Segment::new(a, b).distance_to_point(&hand),
                    _ => f64::NAN,
                };
                let start = interpolate_at(&p.track, p.onset)
                    .map(|s| s.transformed(&p.world_from_recording))
                    .and_then(|s| handover_sim::true_hand(&s, arm))
                    .map(|q| (q - hand).norm())
                    .unwrap_or(f64::NAN);
                let st = p.standing.as_ref();
                println!(
                    "{name:<58} {arm:?} reach {reach_index:>2}: onset {:6.2} s, T {:.2} s, chord {:.2} m, hand–trunk axis {:.2} m; standing: H {:.2} m ({}), hand end z {:.2} m, x {:.2} m (moved back {:.2} m)",
                    (p.onset.0 - p.track.frames[0].time.0) as f64 * 1e-9,
                    p.duration_s,
                    start,
                    trunk,
                    st.map(|s| s.stature_m).unwrap_or(f64::NAN),
                    st.map(|s| s.floor_from.as_str()).unwrap_or(""),
                    hand.z,
                    hand.x,
                    st.map(|s| s.moved_back_m).unwrap_or(f64::NAN),
                );
            }
        }
    }
}
