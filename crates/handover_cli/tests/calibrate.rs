//! `handover render-markers` then `handover calibrate`: the round trip recovers the sensor poses.

use std::path::Path;
use std::process::Command;

fn handover(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(args)
        .output()
        .expect("runs the handover binary")
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

#[test]
fn render_then_calibrate_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.toml");
    // Two sensors about 1.6 m from the jig, on the robot side, looking at the markers' centroid.
    std::fs::write(
        &poses,
        "[sensors.kinect_a.world_from_sensor]\n\
         translation_m = [-0.55, 0.75, 1.05]\n\
         look_at_m = [0.60, -0.18, 0.10]\n\n\
         [sensors.kinect_b.world_from_sensor]\n\
         translation_m = [-0.50, -0.95, 0.95]\n\
         roll_pitch_yaw_deg = [-126.0, 0.0, -40.0]\n",
    )
    .unwrap();
    let layout = dir.path().join("markers.toml");
    std::fs::write(&layout, handover_calib::default_layout_toml()).unwrap();
    let clouds = dir.path().join("clouds");
    let out = handover(&[
        "render-markers",
        "--layout",
        path(&layout),
        "--sensor-pose",
        path(&poses),
        "--frames",
        "3",
        "--seed",
        "4",
        "--out",
        path(&clouds),
    ]);
    assert!(
        out.status.success(),
        "render-markers: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cloud = |name: &str| clouds.join(name).to_str().unwrap().to_owned();
    for f in ["kinect_a_000.ply", "kinect_a_002.ply", "kinect_b_001.ply"] {
        assert!(clouds.join(f).exists(), "{f}");
    }
    let calib = dir.path().join("calib.toml");
    let (a0, a1, a2) = (
        cloud("kinect_a_000.ply"),
        cloud("kinect_a_001.ply"),
        cloud("kinect_a_002.ply"),
    );
    let (b0, b1, b2) = (
        cloud("kinect_b_000.ply"),
        cloud("kinect_b_001.ply"),
        cloud("kinect_b_002.ply"),
    );
    let out = handover(&[
        "calibrate",
        "--layout",
        path(&layout),
        "--sensor",
        "kinect_a",
        "--cloud",
        &a0,
        "--cloud",
        &a1,
        "--cloud",
        &a2,
        "--sensor",
        "kinect_b",
        "--cloud",
        &b0,
        "--cloud",
        &b1,
        "--cloud",
        &b2,
        "--out",
        path(&calib),
    ]);
    assert!(
        out.status.success(),
        "calibrate: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    let truth = handover_calib::read_sensor_poses(&poses).unwrap();
    let estimate = handover_calib::read_calibration(&calib).unwrap();
    assert_eq!(estimate.len(), 2);
    for (name, world_from_sensor) in &truth {
        let est = &estimate[name];
        let dt = (est.translation.vector - world_from_sensor.translation.vector).norm();
        let da = est
            .rotation
            .angle_to(&world_from_sensor.rotation)
            .to_degrees();
        assert!(
            dt < 0.010 && da < 1.0,
            "{name}: {:.1} mm, {da:.2} deg",
            dt * 1e3
        );
    }
    // The file has the shape `handover fuse --calib` reads, plus the matrix and residuals.
    let text = std::fs::read_to_string(&calib).unwrap();
    for key in [
        "[sensors.kinect_a.world_from_sensor]",
        "quaternion_wxyz",
        "rotation_rowmajor",
        "[sensors.kinect_b.residuals]",
        "side_errors_m",
    ] {
        assert!(text.contains(key), "missing {key} in\n{text}");
    }

    // Clouds before their sensor (the single-sensor syntax) give the same assignment.
    let calib2 = dir.path().join("calib2.toml");
    let out = handover(&[
        "calibrate",
        "--cloud",
        &a0,
        "--cloud",
        &a1,
        "--sensor",
        "kinect_a",
        "--out",
        path(&calib2),
    ]);
    assert!(
        out.status.success(),
        "calibrate: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        handover_calib::read_calibration(&calib2)
            .unwrap()
            .contains_key("kinect_a")
    );
}

#[test]
fn calibrate_refuses_malformed_and_empty_clouds() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.ply");
    std::fs::write(&empty, "").unwrap();
    let bad = dir.path().join("bad.ply");
    std::fs::write(
        &bad,
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n",
    )
    .unwrap();
    let out_file = dir.path().join("calib.toml");
    for (file, reason) in [(&empty, "empty"), (&bad, "no `y` property")] {
        let out = handover(&[
            "calibrate",
            "--cloud",
            path(file),
            "--sensor",
            "a",
            "--out",
            path(&out_file),
        ]);
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(path(file)) && stderr.contains(reason),
            "{stderr}"
        );
        assert!(!out_file.exists());
    }
}
