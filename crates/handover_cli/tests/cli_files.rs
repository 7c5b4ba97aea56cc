//! Issue 16, "CLI and files": log levels, help texts, `handover reaches`, the output
//! glossary.

use std::process::{Command, Output};

/// `handover ARGS` with no log variables set unless `env` gives them.
fn handover_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_handover"));
    c.args(args)
        .env_remove("RUST_LOG")
        .env_remove("HANDOVER_LOG");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const KIN: [&str; 5] = [
    "kinematics",
    "--robot",
    "iiwa14",
    "--q",
    "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
];

#[test]
fn log_levels_follow_the_flags_and_rust_log_wins() {
    let plain = handover_env(&KIN, &[]);
    assert!(plain.status.success(), "{}", text(&plain.stderr));
    let info = "kinematics of iiwa14: 7 joints, 1 configurations";
    let debug = "configuration 1: q =";
    let err = text(&plain.stderr);
    assert!(err.contains(info) && err.contains("INFO"), "{err}");
    assert!(!err.contains(debug), "{err}");

    // -q: only errors; stdout is the same.
    let mut args = vec!["-q"];
    args.extend(KIN);
    let quiet = handover_env(&args, &[]);
    assert!(quiet.status.success());
    assert_eq!(text(&quiet.stderr), "", "-q printed log lines");
    assert_eq!(quiet.stdout, plain.stdout);
    // The flag is global: after the subcommand too.
    let mut args = KIN.to_vec();
    args.push("--quiet");
    assert_eq!(text(&handover_env(&args, &[]).stderr), "");

    // -v: debug lines; -vv: trace (nothing at trace here, so the same lines).
    let mut args = vec!["-v"];
    args.extend(KIN);
    let verbose = handover_env(&args, &[]);
    let err = text(&verbose.stderr);
    assert!(err.contains(debug) && err.contains("DEBUG"), "{err}");
    assert_eq!(verbose.stdout, plain.stdout);

    // RUST_LOG=debug shows the debug line without -v, and wins over -q.
    let env = handover_env(&KIN, &[("RUST_LOG", "debug")]);
    assert!(text(&env.stderr).contains(debug), "{}", text(&env.stderr));
    let mut args = vec!["-q"];
    args.extend(KIN);
    let env_q = handover_env(&args, &[("RUST_LOG", "debug")]);
    assert!(text(&env_q.stderr).contains(debug));
    // RUST_LOG=error silences the info line without -q.
    let env_e = handover_env(&KIN, &[("RUST_LOG", "error")]);
    assert_eq!(text(&env_e.stderr), "");
    assert_eq!(env_e.stdout, plain.stdout);

    // -q and -v together are a usage error.
    let mut args = vec!["-q", "-v"];
    args.extend(KIN);
    assert_eq!(handover_env(&args, &[]).status.code(), Some(2));
}

/// The subcommands listed under "Commands:" of a help text (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_owned)
        .collect()
}

#[test]
fn help_texts_name_commands_not_rust_items() {
    // Every command's --help, nested ones included.
    let mut todo: Vec<Vec<String>> = vec![vec![]];
    let mut seen = 0;
    while let Some(path) = todo.pop() {
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("--help");
        let out = handover_env(&args, &[]);
        assert!(out.status.success(), "{args:?}");
        let help = text(&out.stdout);
        let crates = [
            "core",
            "robot",
            "control",
            "perception",
            "calib",
            "sim",
            "report",
            "results",
            "live",
            "viz",
            "cli",
        ];
        let mut bad: Vec<String> = ["::", "fn ", "()", "_toml`"].map(String::from).to_vec();
        bad.extend(crates.iter().map(|c| format!("handover_{c}")));
        for bad in bad {
            assert!(
                !help.replace("://", "").contains(&bad),
                "`handover {}` --help names a Rust item ({bad}):\n{help}",
                path.join(" ")
            );
        }
        for sub in subcommands(&help) {
            let mut p = path.clone();
            p.push(sub);
            todo.push(p);
        }
        seen += 1;
    }
    assert!(seen >= 14, "only {seen} help texts");
    let calib = text(&handover_env(&["calibrate", "--help"], &[]).stdout);
    assert!(
        calib.contains("handover config print-default markers"),
        "{calib}"
    );
    let sensors = text(&handover_env(&["sensors", "--help"], &[]).stdout);
    assert!(
        sensors.contains("handover config print-default sensor-layout"),
        "{sensors}"
    );
}

/// `handover sensors --layout` with the printed default layout, then `handover fuse` with the
/// poses it wrote: the sensors are where `handover run`'s default scenario puts them.
#[test]
fn the_printed_sensor_layout_is_the_one_run_senses_with() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let printed = handover_env(&["config", "print-default", "sensor-layout"], &[]);
    assert!(printed.status.success());
    std::fs::write(d.join("layout.toml"), &printed.stdout).unwrap();
    let scenario_text = handover_env(&["config", "print-default", "scenario"], &[]).stdout;
    let scenario =
        handover_sim::Scenario::from_toml_str(&text(&scenario_text), "default.toml").unwrap();
    let track = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings/kinect_v2_kinectreader/Ges05_demopoint.csv");
    let views = d.join("views");
    let o = handover_env(
        &[
            "-q",
            "sensors",
            "--track",
            track.to_str().unwrap(),
            "--layout",
            d.join("layout.toml").to_str().unwrap(),
            "--out",
            views.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let poses = handover_perception::SensorPoses::from_toml_str(
        &std::fs::read_to_string(views.join("sensors.toml")).unwrap(),
    )
    .unwrap();
    let run_layout = [
        ("sensor_a", scenario.sensors.sensor_a),
        ("sensor_b", scenario.sensors.sensor_b),
    ];
    // Sensor A of the run stands at (−0.3, 1.2, 1.2) m (README, default scenario).
    assert_eq!(scenario.sensors.sensor_a.position_m, [-0.3, 1.2, 1.2]);
    for (name, placement) in run_layout {
        let written = poses.pose(name).unwrap();
        let run = placement.world_from_sensor().unwrap();
        for p in [[0.0, 0.0, 0.0], [0.3, -0.2, 2.0], [-1.0, 0.5, 0.7]] {
            let p = nalgebra::Point3::from(p);
            assert!(
                (written * p - run * p).norm() < 1e-9,
                "{name}: {:?} vs {:?}",
                written * p,
                run * p
            );
        }
    }
    // The same without --layout: the default is the printed one.
    let views2 = d.join("views2");
    let o = handover_env(
        &[
            "-q",
            "sensors",
            "--track",
            track.to_str().unwrap(),
            "--out",
            views2.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(views2.join("sensors.toml")).unwrap(),
        std::fs::read_to_string(views.join("sensors.toml")).unwrap()
    );
    // And fuse takes those poses.
    let fused = d.join("fused.csv");
    let o = handover_env(
        &[
            "-q",
            "fuse",
            "--a",
            views.join("sensor_a.csv").to_str().unwrap(),
            "--b",
            views.join("sensor_b.csv").to_str().unwrap(),
            "--calib",
            views.join("sensors.toml").to_str().unwrap(),
            "--out",
            fused.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let track = handover_perception::read_skeleton_track_csv(&fused).unwrap();
    assert!(track.frames.len() > 100);
}

#[test]
fn reaches_lists_what_reach_index_picks() {
    let o = handover_env(
        &["reaches", "embedded:mocap_handover_kth/giver.csv", "--json"],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "skeleton_track_csv");
    let rows = v["reaches"].as_array().unwrap();
    let right: Vec<&serde_json::Value> = rows.iter().filter(|r| r["arm"] == "right").collect();
    assert!(!right.is_empty(), "{v}");
    for r in rows {
        let f = |k: &str| r[k].as_f64().unwrap();
        assert!(
            (f("duration_s") - (f("end_s") - f("onset_s"))).abs() < 1e-9,
            "{r}"
        );
        assert!(f("duration_s") > 0.0);
        assert!(
            f("forward_m") >= handover_sim::MIN_OUTGOING_M - 1e-12,
            "{r}"
        );
        assert!(f("displacement_m") >= f("forward_m") - 1e-12, "{r}");
    }
    // Test 2 of the default scenario is this file's right-arm reach 0: the same onset, end
    // and T as the run prepares.
    let s = handover_sim::Scenario::paper_protocol();
    let test = s.tests.iter().find(|t| t.name == "test2").unwrap();
    let handover_sim::HumanSource::Recording { reach_index, .. } = &test.human else {
        panic!("test2 is recorded");
    };
    let mp = s.workspace.meeting_spheres[test.meeting_index()].center_m;
    let p = handover_sim::prepare_recording(test, mp, &s.workspace.table, None).unwrap();
    let t0 = p.track.frames[0].time.0;
    let row = right[*reach_index];
    assert_eq!(row["reach_index"], *reach_index);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
    assert!(close(
        row["onset_s"].as_f64().unwrap(),
        (p.onset.0 - t0) as f64 * 1e-9
    ));
    assert!(close(
        row["end_s"].as_f64().unwrap(),
        (p.end.0 - t0) as f64 * 1e-9
    ));
    assert!(close(row["duration_s"].as_f64().unwrap(), p.duration_s));
    assert_eq!(
        v["arms"][0]["outgoing"].as_u64().unwrap() as usize,
        p.outgoing_reaches
    );

    // The table: a header and one line per reach; the same file on disk gives the same rows.
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings/mocap_handover_kth/giver.csv");
    let o = handover_env(&["reaches", file.to_str().unwrap(), "--arm", "right"], &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = text(&o.stdout);
    assert!(
        table.contains("reach_index") && table.contains("displacement_m"),
        "{table}"
    );
    assert_eq!(
        table.lines().filter(|l| l.starts_with("right ")).count(),
        right.len(),
        "{table}"
    );

    // Errors name the file.
    let o = handover_env(&["reaches", "/no/such/rec.csv"], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("/no/such/rec.csv"),
        "{}",
        text(&o.stderr)
    );
    let o = handover_env(&["reaches", "embedded:nope.csv"], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("embedded:nope.csv"),
        "{}",
        text(&o.stderr)
    );
    let bad = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(bad.path(), "t_s,x\n0,zero\n").unwrap();
    let o = handover_env(&["reaches", bad.path().to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains(bad.path().to_str().unwrap()),
        "{}",
        text(&o.stderr)
    );
}
