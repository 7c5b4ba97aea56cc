//! Issue 13: `handover config check` runs exactly the validation `handover run` runs before
//! any work. For each extreme value the issue found crashing or hanging `run`, both commands
//! refuse the file with exit status 1 and the same message, naming the file, the key and
//! the allowed range; `run` writes nothing.

use std::process::Command;

fn handover(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).trim().to_owned(),
    )
}

const MJ_TEST: &str = r#"
[[tests]]
name = "mj1"
set = "minimum_jerk"
meeting_point = 1
[tests.human]
kind = "minimum_jerk"
arm = "right"
body_position_m = [1.0, 0.07]
shoulder_height_m = 0.6
hand_start_m = [0.95, 0.29, 0.15]
duration_s = 1e308
"#;

#[test]
fn config_check_refuses_what_run_refuses_with_the_same_message() {
    let dir = tempfile::tempdir().unwrap();
    let q0 = "[controller]\nq0_rad = [0.7853981633974483, -0.5235987755982988, 0.0, -1.0471975511965976, 0.0, 1.0471975511965976, 3.1]\n";
    let sensors = format!(
        "[sensors]\n{}",
        handover_perception::default_layout_toml()
            .replace("rate_hz = 30.0", "rate_hz = 1e308")
            .replace("\n[", "\n[sensors.")
    );
    let cases: [(&str, String, &str); 9] = [
        (
            "duration.toml",
            MJ_TEST.to_owned(),
            "tests[0].human.duration_s = 1e308: must be finite and within [0.1, 60] s",
        ),
        (
            "lead.toml",
            "lead_time_s = 1e308".into(),
            "lead_time_s = 1e308: must be finite and within [0, 60] s",
        ),
        (
            "rate.toml",
            "rate_hz = 1e308".into(),
            "rate_hz = 1e308: must be finite and within [1, 1000] Hz",
        ),
        (
            "speeds.toml",
            "speed_factors = [1e308]".into(),
            "speed_factors[0] = 1e308: must be finite and within [0.1, 10]",
        ),
        (
            "wait.toml",
            "max_wait_after_hand_stop_s = 1e9".into(),
            "max_wait_after_hand_stop_s = 1e9: must be finite and within [0, 3600] s",
        ),
        (
            "sensors.toml",
            sensors,
            "sensors.rate_hz = 1e308: must be finite and within [1, 120] Hz",
        ),
        (
            "after.toml",
            "after_hand_over_s = 1e308".into(),
            "after_hand_over_s = 1e308: must be finite and within [0, 60] s",
        ),
        (
            "q0.toml",
            q0.into(),
            "controller.q0_rad[6] = 3.1: must be within the joint limits of joint 'iiwa_joint_7'",
        ),
        (
            "budget.toml",
            "max_wait_after_hand_stop_s = 1000".into(),
            "at most 432000 are allowed",
        ),
    ];
    for (name, text, want) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let file = path.to_str().unwrap();
        let (code, check) = handover(&["config", "check", file]);
        assert_eq!(code, 1, "{name}: {check}");
        assert!(
            check.starts_with(&format!("error: scenario {file}: ")) && check.contains(want),
            "{name}: {check}"
        );
        let out = dir.path().join(format!("out_{name}"));
        let (code, run) = handover(&[
            "run",
            "--scenario",
            file,
            "--no-report",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{name}: {run}");
        assert_eq!(run, check, "{name}: run and config check differ");
        assert!(!out.exists(), "{name}: run wrote {}", out.display());
    }
}

#[test]
fn a_sensor_layout_file_with_extreme_values_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let layout = dir.path().join("layout.toml");
    for (text, want) in [
        (
            handover_perception::default_layout_toml().replace("rate_hz = 30.0", "rate_hz = 1e308"),
            "rate_hz = 1e308: must be finite and within [1, 120] Hz (depth-sensor frame rate)",
        ),
        (
            handover_perception::default_layout_toml().replacen(
                "position_m = [-0.3, 1.2, 1.2]",
                "position_m = [nan, 1.2, 1.2]",
                1,
            ),
            "sensor_a.position_m[0] = NaN: must be finite and within [-100, 100] m (sensor position)",
        ),
    ] {
        std::fs::write(&layout, text).unwrap();
        let track = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/recordings/mocap_handover_kth/giver.csv");
        let out = dir.path().join("views");
        let (code, err) = handover(&[
            "sensors",
            "--track",
            track.to_str().unwrap(),
            "--layout",
            layout.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(layout.to_str().unwrap()) && err.contains(want),
            "{err}"
        );
    }
}
