//! The file-level chain a user runs by hand, as the paper's set-up does at start-up: two
//! sensor views of a recording (`handover sensors`), marker clouds from the same sensor poses
//! (`handover render-markers`), their calibration (`handover calibrate` → `calib.toml`), and
//! fusion with the *estimated* poses (`handover fuse --calib calib.toml`). The pose files of
//! the three commands share one layout.

use std::path::Path;
use std::process::Command;

fn handover(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "handover {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn sensors_render_calibrate_fuse() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let track = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings/mocap_handover_kth/giver.csv");
    handover(
        dir,
        &[
            "sensors",
            "--track",
            track.to_str().unwrap(),
            "--out",
            "views",
        ],
    );
    handover(
        dir,
        &[
            "render-markers",
            "--sensor-pose",
            "views/sensors.toml",
            "--frames",
            "2",
            "--out",
            "clouds",
        ],
    );
    handover(
        dir,
        &[
            "calibrate",
            "--sensor",
            "sensor_a",
            "--cloud",
            "clouds/sensor_a_000.ply",
            "--cloud",
            "clouds/sensor_a_001.ply",
            "--sensor",
            "sensor_b",
            "--cloud",
            "clouds/sensor_b_000.ply",
            "--cloud",
            "clouds/sensor_b_001.ply",
            "--out",
            "calib.toml",
        ],
    );
    let said = handover(
        dir,
        &[
            "fuse",
            "--a",
            "views/sensor_a.csv",
            "--b",
            "views/sensor_b.csv",
            "--calib",
            "calib.toml",
            "--out",
            "fused.csv",
        ],
    );
    assert!(said.contains("stale 0"), "{said}");
    // The estimated poses are close to the true ones written by `handover sensors`.
    let truth = handover_perception::SensorPoses::from_toml_str(
        &std::fs::read_to_string(dir.join("views/sensors.toml")).unwrap(),
    )
    .unwrap();
    let est = handover_perception::SensorPoses::from_toml_str(
        &std::fs::read_to_string(dir.join("calib.toml")).unwrap(),
    )
    .unwrap();
    for name in ["sensor_a", "sensor_b"] {
        let (t, e) = (truth.pose(name).unwrap(), est.pose(name).unwrap());
        let d = t.inverse() * e;
        assert!(
            d.translation.vector.norm() < 0.01,
            "{name}: {}",
            d.translation.vector.norm()
        );
        assert!(d.rotation.angle().to_degrees() < 1.0, "{name}");
    }
    assert!(
        est.sensors["sensor_a"].residuals.is_some(),
        "calib.toml keeps its residuals"
    );
}
