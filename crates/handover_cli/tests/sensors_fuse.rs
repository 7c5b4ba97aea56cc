//! `handover sensors` then `handover fuse` on a shared recording, through the built binary.

use std::path::PathBuf;
use std::process::Command;

use handover_perception as hp;

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings")
        .join(p)
}

#[test]
fn sensors_then_fuse_on_a_real_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("views");
    let status = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["sensors", "--track"])
        .arg(data("kinect_v2_kinectreader/Ges05_demopoint.csv"))
        .args(["--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    for f in ["sensor_a.csv", "sensor_b.csv", "truth.csv", "sensors.toml"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let truth = hp::read_skeleton_track_csv(&out.join("truth.csv")).unwrap();
    let a = hp::read_kinect_reader_csv(&out.join("sensor_a.csv")).unwrap();
    let b = hp::read_kinect_reader_csv(&out.join("sensor_b.csv")).unwrap();
    assert!(truth.frames.len() > 150);
    assert!(a.frames.len() <= truth.frames.len() && a.frames.len() > truth.frames.len() * 9 / 10);
    let poses =
        hp::SensorPoses::from_toml_str(&std::fs::read_to_string(out.join("sensors.toml")).unwrap())
            .unwrap();
    let layout = hp::SensorLayout::default();
    let p = nalgebra::Point3::new(0.1, 0.2, 1.5);
    let expected = layout.sensor_b.world_from_sensor().unwrap() * p;
    assert!((poses.pose("sensor_b").unwrap() * p - expected).norm() < 1e-12);
    assert!(b.frames.len() > 100);

    let fused_path = dir.path().join("fused.csv");
    let status = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["fuse", "--a"])
        .arg(out.join("sensor_a.csv"))
        .arg("--b")
        .arg(out.join("sensor_b.csv"))
        .arg("--calib")
        .arg(out.join("sensors.toml"))
        .arg("--out")
        .arg(&fused_path)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let fused = hp::read_skeleton_track_csv(&fused_path).unwrap();
    assert!(fused.frames.len() >= a.frames.len());
    // The fused right hand is near the truth (world frame), closer on average than sensor A.
    let joint = handover_core::BodyJoint::HandRight;
    let world_from_a = poses.pose("sensor_a").unwrap();
    let (mut ef, mut ea, mut n) = (0.0, 0.0, 0usize);
    for t in &truth.frames {
        let near = |frames: &[handover_core::Skeleton]| {
            frames
                .iter()
                .find(|f| (f.time.0 - t.time.0).abs() < 1_000)
                .copied()
        };
        if let (Some(f), Some(va), Some(pt)) =
            (near(&fused.frames), near(&a.frames), t.usable(joint))
            && let (Some(pf), Some(pa)) = (f.usable(joint), va.usable(joint))
        {
            ef += (pf - pt).norm();
            ea += (world_from_a * pa - pt).norm();
            n += 1;
        }
    }
    assert!(n > 100, "{n}");
    assert!(
        ef / (n as f64) < 0.02 && ef < ea,
        "fused {} vs A {}",
        ef / n as f64,
        ea / n as f64
    );
    // Errors name the file.
    let bad = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args([
            "fuse",
            "--a",
            "/nonexistent/a.csv",
            "--b",
            "/nonexistent/b.csv",
            "--calib",
        ])
        .arg(out.join("sensors.toml"))
        .args(["--out", "/tmp/x.csv"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nonexistent/a.csv"));
}
