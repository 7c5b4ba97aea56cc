//! `handover run` and `handover config` end to end, through the built binary.

use std::process::Command;

fn handover() -> Command {
    Command::new(env!("CARGO_BIN_EXE_handover"))
}

/// A small scenario: the default with one recorded test at two speeds.
fn small_scenario(dir: &std::path::Path) -> std::path::PathBuf {
    let out = handover()
        .args(["config", "print-default"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut s: toml::Table = toml::from_str(&text).unwrap();
    s.insert(
        "speed_factors".into(),
        toml::Value::Array(vec![0.6.into(), 1.0.into()]),
    );
    let tests = s["tests"].as_array().unwrap().clone();
    s.insert("tests".into(), toml::Value::Array(vec![tests[0].clone()]));
    let path = dir.join("small.toml");
    std::fs::write(&path, toml::to_string(&s).unwrap()).unwrap();
    path
}

#[test]
fn run_writes_every_output_from_any_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = small_scenario(tmp.path());
    // Run from an unrelated directory: the embedded recordings need no data folder.
    let out = handover()
        .current_dir(tmp.path())
        .args([
            "run",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            "results",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("findings"), "{stdout}");
    let res = tmp.path().join("results");
    for f in [
        "summary.json",
        "summary.csv",
        "resolved_scenario.toml",
        "runs/test1_x0.6/ticks.csv",
        "runs/test1_x1/ticks.csv",
        "report.html",
        "replay.mcap",
        "fig9c_distance_normalised.png",
        "anim_test1.gif",
    ] {
        let p = res.join(f);
        assert!(
            p.is_file() && std::fs::metadata(&p).unwrap().len() > 0,
            "missing {f}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["runs"].as_array().unwrap().len(), 2);
    assert_eq!(summary["violations"]["joint_speed"], 0);
}

#[test]
fn print_default_prints_parsable_configs() {
    for which in ["scenario", "sensor-layout", "placement", "markers"] {
        let out = handover()
            .args(["config", "print-default", which])
            .output()
            .unwrap();
        assert!(out.status.success(), "{which}");
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(
            toml::from_str::<toml::Table>(&text).is_ok(),
            "{which} is not TOML:\n{text}"
        );
    }
}

#[test]
fn bad_scenarios_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "name = 'x'\nseed = 1\nunknown_key_m = 3\n").unwrap();
    let out = handover()
        .args(["run", "--scenario", bad.to_str().unwrap(), "--no-report"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml"), "{err}");
    let out = handover()
        .args(["run", "--scenario", "/no/such/scenario.toml"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such/scenario.toml"));
    let out = handover()
        .args(["config", "check", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
