//! Readers and writers on every shared recording and on malformed inputs.

use std::path::PathBuf;

use handover_core::{BodyJoint, Point3, TrackingState};
use handover_perception::*;

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings")
        .join(p)
}

fn count_states(t: &handover_core::SkeletonTrack, s: TrackingState) -> usize {
    t.frames
        .iter()
        .map(|f| f.states.iter().filter(|x| **x == s).count())
        .sum()
}

/// (file, frames, inferred joints, last time (100 ns ticks), last HandRight (x, y, z, state)).
type KinectCase = (&'static str, usize, usize, i64, [f64; 3], u8);
const KINECT: [KinectCase; 6] = [
    (
        "Ges01_wavehand.csv",
        154,
        13,
        89861962952,
        [0.208536, -0.367531, 2.60785],
        2,
    ),
    (
        "Ges02_balancinghands.csv",
        161,
        5,
        92506600850,
        [0.210245, -0.360665, 2.60136],
        2,
    ),
    (
        "Ges04_comehere.csv",
        172,
        9,
        95892218156,
        [0.105298, -0.369946, 2.75282],
        2,
    ),
    (
        "Ges05_demopoint.csv",
        190,
        3,
        97835194048,
        [0.126106, -0.362194, 2.67432],
        2,
    ),
    (
        "Ges06_chickenwing.csv",
        160,
        305,
        51444090468,
        [0.198767, -0.322723, 2.53173],
        2,
    ),
    (
        "KinectReader_Data_joints.csv",
        371,
        2951,
        31991373804,
        [0.286936, -0.521714, 0.758011],
        1,
    ),
];

#[test]
fn kinect_reader_files() {
    for (name, frames, inferred, last_ticks, hand, state) in KINECT {
        let path = data(&format!("kinect_v2_kinectreader/{name}"));
        let t = read_kinect_reader_csv(&path).unwrap();
        assert_eq!(t.frames.len(), frames, "{name}");
        assert_eq!(
            count_states(&t, TrackingState::Inferred),
            inferred,
            "{name}"
        );
        assert_eq!(count_states(&t, TrackingState::NotTracked), 0, "{name}");
        let last = t.frames.last().unwrap();
        assert_eq!(last.time.0, last_ticks * 100, "{name}");
        assert_eq!(
            last.position(BodyJoint::HandRight),
            Point3::from(hand),
            "{name}"
        );
        assert_eq!(last.state(BodyJoint::HandRight).code(), state, "{name}");
        assert_eq!(t.name, name.trim_end_matches(".csv"));
        // Round trip through the writer.
        let back = parse_kinect_reader_csv(
            &format_kinect_reader_csv(&t),
            "rt",
            &ValidationConfig::default(),
        )
        .unwrap()
        .0;
        assert_eq!(back.frames, t.frames, "{name}");
        // Dropped frames are real: at least one 66 ms gap in the gesture files.
        if name.starts_with("Ges") {
            assert!(
                t.frames
                    .windows(2)
                    .any(|w| w[1].time.0 - w[0].time.0 > 50_000_000),
                "{name}"
            );
        }
    }
    // The first frame of Ges01, first joint (SpineBase) as in the file.
    let t = read_kinect_reader_csv(&data("kinect_v2_kinectreader/Ges01_wavehand.csv")).unwrap();
    assert_eq!(t.frames[0].time.0, 89810293609 * 100);
    assert_eq!(
        t.frames[0].position(BodyJoint::SpineBase),
        Point3::new(0.0111604, -0.367822, 2.69467)
    );
}

/// (file, frames, not-tracked joints, last t_s, wrist joint, last wrist (x, y, z), state).
type TrackCase = (&'static str, usize, usize, f64, BodyJoint, [f64; 3], u8);
const TRACKS: [TrackCase; 5] = [
    (
        "rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv",
        259,
        528 + 10 * 259,
        25.830349,
        BodyJoint::WristLeft,
        [0.256534353051615, -0.100383007715849, 2.29500003489168],
        2,
    ),
    (
        "rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv",
        227,
        908 + 10 * 227,
        22.625582,
        BodyJoint::WristLeft,
        [0.382814727534974, -0.0470162443997473, 1.78911386171547],
        2,
    ),
    (
        "rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv",
        496,
        2222 + 10 * 496,
        51.138725,
        BodyJoint::WristRight,
        [0.0, 0.0, 0.0],
        0,
    ),
    (
        "mocap_handover_kth/giver.csv",
        801,
        14 * 801,
        6.666667,
        BodyJoint::WristRight,
        [-0.4922567904, -0.402449250221, 0.806903004646],
        2,
    ),
    (
        "mocap_handover_kth/taker.csv",
        801,
        14 * 801,
        6.666667,
        BodyJoint::WristRight,
        [0.460938215256, 0.349747866392, 0.853210270405],
        2,
    ),
];

#[test]
fn skeleton_track_files() {
    for (name, frames, not_tracked, last_t, joint, p, state) in TRACKS {
        let t = read_skeleton_track_csv(&data(name)).unwrap();
        assert_eq!(t.frames.len(), frames, "{name}");
        // Joints without columns are not tracked: 25 − 15 (IIT) or 25 − 11 (KTH) per frame.
        assert_eq!(
            count_states(&t, TrackingState::NotTracked),
            not_tracked,
            "{name}"
        );
        assert_eq!(count_states(&t, TrackingState::Inferred), 0, "{name}");
        let last = t.frames.last().unwrap();
        assert_eq!(last.time, TimeNs::from_secs_f64(last_t), "{name}");
        assert_eq!(last.position(joint), Point3::from(p), "{name}");
        assert_eq!(last.state(joint).code(), state, "{name}");
        assert!(
            t.meta("frame").is_some() && t.meta("license").is_some(),
            "{name}"
        );
        assert!(
            t.frames
                .iter()
                .all(|f| f.state(BodyJoint::HandRight) == TrackingState::NotTracked)
        );
        let back = parse_skeleton_track_csv(
            &format_skeleton_track_csv(&t),
            "rt",
            &ValidationConfig::default(),
        )
        .unwrap()
        .0;
        // Identical where usable; a joint never usable in the file is not written.
        assert_eq!(back.frames.len(), t.frames.len());
        for (a, b) in back.frames.iter().zip(&t.frames) {
            assert_eq!(a.time, b.time);
            assert_eq!(a.states, b.states);
            for j in BodyJoint::ALL {
                assert_eq!(a.usable(j), b.usable(j), "{name}");
            }
        }
        assert_eq!(back.metadata, t.metadata, "{name}");
    }
    // The baton pose file is not a skeleton track: a clear header error.
    let e = read_skeleton_track_csv(&data("mocap_handover_kth/baton.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("baton.csv:2") && e.contains("header"), "{e}");
}

#[test]
fn validation_reports_real_quirks() {
    // KTH repeats rows (held mocap frames): no time error, positions repeated.
    let (_, rep) = read_recording(
        &data("mocap_handover_kth/giver.csv"),
        Some(RecordingFormat::SkeletonTrackCsv),
        &ValidationConfig::default(),
    )
    .unwrap();
    assert!(rep.is_clean());
    // IIT detector errors show up as jumps; the cleaning policy marks them.
    let (t, rep) = read_recording(
        &data("rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv"),
        Some(RecordingFormat::SkeletonTrackCsv),
        &ValidationConfig::cleaning(),
    )
    .unwrap();
    assert!(
        rep.jumps > 0 && rep.joints_marked_not_tracked == rep.jumps,
        "{rep:?}"
    );
    assert_eq!(t.frames.len(), 496);
}

fn kinect_line(ticks: i64, x: &str) -> String {
    let mut s = format!("{ticks}");
    for j in 0..25 {
        if j == 11 {
            s.push_str(&format!(",{x},0.1,1.5,2"));
        } else {
            s.push_str(",0.0,0.0,2.0,2");
        }
    }
    s.push_str(",\n");
    s
}

#[test]
fn malformed_kinect_reader_inputs() {
    let cfg = ValidationConfig::default();
    let good = format!(
        "{}{}",
        kinect_line(100, "0.2"),
        kinect_line(433_333, "0.21")
    );
    let (t, rep) = parse_kinect_reader_csv(&good, "ok.csv", &cfg).unwrap();
    assert_eq!(t.frames.len(), 2);
    assert!(rep.is_clean());
    let err = |text: &str| {
        parse_kinect_reader_csv(text, "bad.csv", &cfg)
            .unwrap_err()
            .to_string()
    };
    // Truncated line.
    let truncated = format!(
        "{}{}",
        kinect_line(100, "0.2"),
        &kinect_line(433_333, "0.2")[..300]
    );
    let e = err(&truncated);
    assert!(e.starts_with("bad.csv:2:") && e.contains("fields"), "{e}");
    // Wrong column count (an extra value).
    let e = err(&kinect_line(100, "0.2,7"));
    assert!(
        e.starts_with("bad.csv:1:") && e.contains("found 102"),
        "{e}"
    );
    // NaN.
    let e = err(&format!(
        "{}{}",
        kinect_line(100, "0.2"),
        kinect_line(433_333, "NaN")
    ));
    assert!(
        e.starts_with("bad.csv:2:") && e.contains("HandRight") && e.contains("non-finite"),
        "{e}"
    );
    // Text in a number field.
    let e = err(&kinect_line(100, "abc"));
    assert!(
        e.contains("bad.csv:1:") && e.contains("HandRight x") && e.contains("'abc'"),
        "{e}"
    );
    let e = err(&kinect_line(100, "0.2").replacen("100", "1e2x", 1));
    assert!(e.contains("timestamp"), "{e}");
    // Empty file.
    assert!(err("").contains("no frame"));
    assert!(err("\n\n").contains("no frame"));
    // Non-increasing time, and what the policies do with it.
    let back = format!(
        "{}{}{}",
        kinect_line(500, "0.2"),
        kinect_line(500, "0.2"),
        kinect_line(400, "0.2")
    );
    let e = err(&back);
    assert!(
        e.starts_with("bad.csv:2:") && e.contains("not after"),
        "{e}"
    );
    let (t, rep) =
        parse_kinect_reader_csv(&back, "bad.csv", &ValidationConfig::cleaning()).unwrap();
    assert_eq!(
        (
            t.frames.len(),
            rep.duplicated_times,
            rep.decreasing_times,
            rep.frames_removed
        ),
        (1, 1, 1, 2)
    );
    // A bad state code.
    let e = err(&kinect_line(100, "0.2").replacen(",0.1,1.5,2", ",0.1,1.5,7", 1));
    assert!(e.contains("tracking state"), "{e}");
    // Missing file: the path is named.
    let e = read_kinect_reader_csv(&data("nope.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.csv"), "{e}");
}

#[test]
fn malformed_skeleton_track_inputs() {
    let cfg = ValidationConfig::default();
    let head = "# frame: test\nt_s,HandRight_x,HandRight_y,HandRight_z,HandRight_state\n";
    let (t, _) =
        parse_skeleton_track_csv(&format!("{head}0.0,1,2,3,2\n0.1,1,2,3,1\n"), "ok.csv", &cfg)
            .unwrap();
    assert_eq!(t.frames.len(), 2);
    assert_eq!(
        t.frames[1].state(BodyJoint::HandRight),
        TrackingState::Inferred
    );
    assert_eq!(
        t.frames[1].state(BodyJoint::Head),
        TrackingState::NotTracked
    );
    assert_eq!(t.meta("frame"), Some("test"));
    let err = |text: &str| {
        parse_skeleton_track_csv(text, "bad.csv", &cfg)
            .unwrap_err()
            .to_string()
    };
    let e = err(&format!("{head}0.0,1,2,3,2\n0.1,1,2\n"));
    assert!(e.starts_with("bad.csv:4:") && e.contains("found 3"), "{e}");
    let e = err(&format!("{head}0.0,1,2,3,2,9\n"));
    assert!(e.starts_with("bad.csv:3:") && e.contains("found 6"), "{e}");
    let e = err(&format!("{head}0.0,nan,2,3,2\n"));
    assert!(
        e.starts_with("bad.csv:3:") && e.contains("non-finite"),
        "{e}"
    );
    let e = err(&format!("{head}0.0,1,two,3,2\n"));
    assert!(e.contains("HandRight_y") && e.contains("'two'"), "{e}");
    assert!(err("").contains("no frame"));
    assert!(err(head).contains("no frame"));
    let e = err(&format!("{head}0.2,1,2,3,2\n0.1,1,2,3,2\n"));
    assert!(
        e.starts_with("bad.csv:4:") && e.contains("not after"),
        "{e}"
    );
    let e = err("t_s,Hand_x,Hand_y,Hand_z,Hand_state\n0,1,2,3,2\n");
    assert!(e.contains("'Hand' is not a Kinect v2 joint"), "{e}");
    let e = err("t_s,Head_x,Head_z,Head_y,Head_state\n");
    assert!(e.contains("should be 'Head_y'"), "{e}");
    // NaN under MarkNotTracked: kept as not tracked and counted.
    let (t, rep) = parse_skeleton_track_csv(
        &format!("{head}0.0,nan,2,3,2\n"),
        "m.csv",
        &ValidationConfig::cleaning(),
    )
    .unwrap();
    assert_eq!(rep.non_finite_joints, 1);
    assert_eq!(
        t.frames[0].state(BodyJoint::HandRight),
        TrackingState::NotTracked
    );
}

#[test]
fn azure_kinect_json() {
    let joints = |scale: f64| -> String {
        let v: Vec<String> = (0..32)
            .map(|k| format!("[{}, {}, {}]", k as f64 * scale, -10.0, 2000.0))
            .collect();
        format!("[{}]", v.join(", "))
    };
    let text = format!(
        r#"{{"k4abt_sdk_version": "1.1.0", "source_file": "x.mkv", "joint_names": [], "bone_list": [],
        "frames": [
          {{"timestamp_usec": 33000, "frame_id": 0, "num_bodies": 2, "bodies": [
             {{"body_id": 3, "joint_positions": {a}, "joint_orientations": []}},
             {{"body_id": 7, "joint_positions": {b}, "joint_orientations": []}}]}},
          {{"timestamp_usec": 66000, "frame_id": 1, "num_bodies": 0, "bodies": []}}
        ]}}"#,
        a = joints(1.0),
        b = joints(2.0)
    );
    let t = parse_azure_kinect_json(&text, "az.json", BodySelection::First).unwrap();
    assert_eq!(t.frames.len(), 2);
    assert_eq!(t.frames[0].time.0, 33_000_000);
    // HandRight <- HAND_RIGHT (15): x = 15 mm.
    let close = |a: Point3, b: Point3| (a - b).norm() < 1e-12;
    assert!(close(
        t.frames[0].position(BodyJoint::HandRight),
        Point3::new(0.015, -0.01, 2.0)
    ));
    assert!(close(
        t.frames[0].position(BodyJoint::Head),
        Point3::new(0.026, -0.01, 2.0)
    ));
    assert!(
        t.frames[0]
            .states
            .iter()
            .all(|s| *s == TrackingState::Tracked)
    );
    assert!(
        t.frames[1]
            .states
            .iter()
            .all(|s| *s == TrackingState::NotTracked)
    );
    let t7 = parse_azure_kinect_json(&text, "az.json", BodySelection::Id(7)).unwrap();
    assert!(close(
        t7.frames[0].position(BodyJoint::HandRight),
        Point3::new(0.030, -0.01, 2.0)
    ));
    let e = parse_azure_kinect_json(
        "{\"frames\": [\n{\"timestamp_usec\": x}]}",
        "bad.json",
        BodySelection::First,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("bad.json:2:"), "{e}");
    let short = text.replace(&joints(1.0), "[[0,0,0]]");
    let e = parse_azure_kinect_json(&short, "s.json", BodySelection::First)
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected 32"), "{e}");
    let e = parse_azure_kinect_json("{\"frames\": []}", "e.json", BodySelection::First)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no frame"), "{e}");
}
