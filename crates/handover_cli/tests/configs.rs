//! Every sample configuration in `configs/` parses, validates and prepares (`handover config
//! check`), and the quick scenario runs end to end.

use std::process::Command;

fn configs_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

#[test]
fn every_sample_scenario_checks() {
    let mut n = 0;
    for entry in std::fs::read_dir(configs_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let out = Command::new(env!("CARGO_BIN_EXE_handover"))
                .args(["config", "check", path.to_str().unwrap()])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            n += 1;
        }
    }
    assert!(n >= 3, "only {n} sample scenarios");
}

#[test]
fn partial_scenarios_keep_the_defaults_they_do_not_name() {
    let text = std::fs::read_to_string(configs_dir().join("whole_arm_urdf.toml")).unwrap();
    let s = handover_sim::Scenario::from_toml_str(&text, "whole_arm_urdf.toml").unwrap();
    // The embedded default: the paper's protocol with its predictive copies.
    let d = handover_sim::Scenario::default_experiment();
    assert_eq!(
        s.controller.avoidance.mode,
        handover_control::AvoidanceMode::WholeArm
    );
    assert_eq!(
        s.controller.avoidance.repulsion,
        d.controller.avoidance.repulsion
    );
    assert_eq!(s.workspace, d.workspace);
    assert_eq!(s.tests, d.tests);
    assert_eq!(s.speed_factors, vec![0.6, 1.0, 1.6]);
}

#[test]
fn quick_and_urdf_scenarios_run() {
    for (file, runs) in [("quick.toml", 6), ("whole_arm_urdf.toml", 48)] {
        let tmp = tempfile::tempdir().unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_handover"))
            .args(["run", "--no-report", "--scenario"])
            .arg(configs_dir().join(file))
            .arg("--out")
            .arg(tmp.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("summary.json")).unwrap(),
        )
        .unwrap();
        let r = summary["runs"].as_array().unwrap();
        assert_eq!(r.len(), runs, "{file}");
        assert_eq!(summary["violations"]["tcp_speed"], 0, "{file}");
        assert_eq!(summary["violations"]["joint_position"], 0, "{file}");
        assert_eq!(summary["violations"]["joint_speed"], 0, "{file}");
        // Every run reaches the hand-over.
        for run in r {
            assert!(
                run["metrics"]["hand_over_time_s"].is_number(),
                "{file}: {}",
                run["name"]
            );
        }
    }
}
