//! Issue #13, outputs and exit codes, through the built binary:
//! - a non-empty `--out` is refused (exit 1) unless `--force`, which replaces it whole (no
//!   stale run folder of an earlier run survives);
//! - a failure leaves nothing at the destination and no temporary folder beside it;
//! - an output equal to an input is refused; a sensor name that is a path is refused;
//! - `render-markers --frames` is bounded;
//! - exit codes: 0 success, 1 error or safety violation, 2 usage error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn handover(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handover"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

/// The entries of `dir`, sorted (to see that nothing is left beside an output).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const ONE_TEST: &str = r#"
name = "one"
speed_factors = [1.0]
[[tests]]
name = "mj_only"
set = "minimum_jerk"
meeting_point = 2
[tests.human]
kind = "minimum_jerk"
arm = "right"
body_position_m = [1.0, 0.07]
shoulder_height_m = 0.6
hand_start_m = [0.95, 0.29, 0.15]
duration_s = 1.2
"#;

#[test]
fn run_refuses_a_non_empty_out_and_force_replaces_it_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let quick = repo("configs/scenarios/quick.toml");
    let quick = quick.to_str().unwrap();
    let o = handover(
        d,
        &["run", "--scenario", quick, "--no-report", "--out", "out"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(entries(&d.join("out/runs")).len(), 6);
    std::fs::write(d.join("one.toml"), ONE_TEST).unwrap();
    // Refused: exit 1, a message naming the folder and --force, the old outputs untouched.
    let o = handover(
        d,
        &[
            "run",
            "--scenario",
            "one.toml",
            "--no-report",
            "--out",
            "out",
        ],
    );
    assert_eq!(code(&o), 1);
    assert_eq!(
        stderr(&o).trim(),
        "error: output out: is not empty; give --force to replace it whole, or choose another --out"
    );
    assert_eq!(entries(&d.join("out/runs")).len(), 6);
    // --force: replaced whole, so only the new run's folder is there.
    let o = handover(
        d,
        &["run", "--scenario", "one.toml", "--out", "out", "--force"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(entries(&d.join("out/runs")), vec!["mj_only_x1".to_owned()]);
    // The stills and the animation are named after the test (issue 16), not `test1`.
    for f in ["anim_mj_only.gif", "fig9a_mj_only.png"] {
        assert!(d.join("out").join(f).is_file(), "{f} missing");
    }
    assert!(!d.join("out/anim_test1.gif").exists());
    // No file names the temporary folder the outputs were written in.
    for f in ["report_files.json", "report.html", "summary.json"] {
        let text = std::fs::read_to_string(d.join("out").join(f)).unwrap();
        assert!(!text.contains(".tmp-"), "{f} names the temporary folder");
    }
    assert_eq!(entries(d), vec!["one.toml".to_owned(), "out".to_owned()]);
}

#[test]
fn a_failing_run_leaves_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // Parses and validates, then fails while preparing (the recording does not exist), after
    // the output folder was set up.
    let text = ONE_TEST.replace(
        "kind = \"minimum_jerk\"\narm = \"right\"\nbody_position_m = [1.0, 0.07]\nshoulder_height_m = 0.6\nhand_start_m = [0.95, 0.29, 0.15]\nduration_s = 1.2\n",
        "kind = \"recording\"\nrecording = \"missing.csv\"\nformat = \"skeleton_track_csv\"\nreach_index = 0\narm = \"right\"\nplacement = { rule = \"hand_at_meeting_point\" }\n",
    );
    std::fs::write(d.join("bad.toml"), text).unwrap();
    let o = handover(d, &["run", "--scenario", "bad.toml", "--out", "out"]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("missing.csv"), "{}", stderr(&o));
    assert_eq!(entries(d), vec!["bad.toml".to_owned()]);
    // Into an existing folder with --force: the old content survives the failure.
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::write(d.join("out/keep.txt"), "old").unwrap();
    let o = handover(
        d,
        &["run", "--scenario", "bad.toml", "--out", "out", "--force"],
    );
    assert_eq!(code(&o), 1);
    assert_eq!(entries(&d.join("out")), vec!["keep.txt".to_owned()]);
    assert_eq!(entries(d), vec!["bad.toml".to_owned(), "out".to_owned()]);
}

#[test]
fn sensors_fuse_refuse_overwrites_and_inputs_as_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let track = repo("data/recordings/mocap_handover_kth/giver.csv");
    let track = track.to_str().unwrap();
    let o = handover(d, &["sensors", "--track", track, "--out", "views"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    std::fs::write(d.join("views/stale.txt"), "x").unwrap();
    let o = handover(d, &["sensors", "--track", track, "--out", "views"]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("output views: is not empty"),
        "{}",
        stderr(&o)
    );
    let o = handover(
        d,
        &["sensors", "--track", track, "--out", "views", "--force"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(!d.join("views/stale.txt").exists(), "replaced whole");
    // fuse --out equal to --a (spelled differently): refused, the input unchanged.
    let a_before = std::fs::read(d.join("views/sensor_a.csv")).unwrap();
    let fuse = |out: &str, force: bool| {
        let mut args = vec![
            "fuse",
            "--a",
            "views/sensor_a.csv",
            "--b",
            "views/sensor_b.csv",
            "--calib",
            "views/sensors.toml",
            "--out",
            out,
        ];
        if force {
            args.push("--force");
        }
        handover(d, &args)
    };
    let o = fuse("./views/../views/sensor_a.csv", true);
    assert_eq!(code(&o), 1);
    assert_eq!(
        stderr(&o).trim(),
        "error: output ./views/../views/sensor_a.csv: is also the input --a views/sensor_a.csv; writing it would overwrite the input"
    );
    assert_eq!(
        std::fs::read(d.join("views/sensor_a.csv")).unwrap(),
        a_before
    );
    // A single-file output: written once, refused when it exists, replaced with --force.
    assert_eq!(code(&fuse("fused.csv", false)), 0);
    let o = fuse("fused.csv", false);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("output fused.csv: exists; give --force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(code(&fuse("fused.csv", true)), 0);
    assert_eq!(entries(d), vec!["fused.csv".to_owned(), "views".to_owned()]);
    // An output folder holding an input.
    let o = handover(
        d,
        &["sensors", "--track", "fused.csv", "--out", ".", "--force"],
    );
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("holds the input --track fused.csv"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn render_markers_refuses_path_names_and_unbounded_frame_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("work")).unwrap();
    let w = d.join("work");
    std::fs::write(
        w.join("poses.toml"),
        "[sensors.\"../../escaped\".world_from_sensor]\ntranslation_m = [-0.8, 0.3, 1.2]\nlook_at_m = [0.45, -0.1, 0.1]\n",
    )
    .unwrap();
    let o = handover(
        &w,
        &[
            "render-markers",
            "--sensor-pose",
            "poses.toml",
            "--out",
            "clouds",
        ],
    );
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains(
            "sensors.\"../../escaped\": name \"../../escaped\" contains a path separator"
        ),
        "{}",
        stderr(&o)
    );
    assert_eq!(entries(d), vec!["work".to_owned()]);
    assert_eq!(entries(&w), vec!["poses.toml".to_owned()]);
    std::fs::write(
        w.join("poses.toml"),
        "[sensors.a.world_from_sensor]\ntranslation_m = [-0.8, 0.3, 1.2]\nlook_at_m = [0.45, -0.1, 0.1]\n",
    )
    .unwrap();
    for n in ["0", "100001"] {
        let o = handover(
            &w,
            &[
                "render-markers",
                "--sensor-pose",
                "poses.toml",
                "--frames",
                n,
                "--out",
                "clouds",
            ],
        );
        assert_eq!(code(&o), 1);
        assert_eq!(
            stderr(&o).trim(),
            format!("error: --frames {n} is outside 1..=100000 (frames per sensor)")
        );
    }
    let o = handover(
        &w,
        &[
            "render-markers",
            "--sensor-pose",
            "poses.toml",
            "--frames",
            "2",
            "--out",
            "clouds",
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        entries(&w.join("clouds")),
        vec![
            ".handover-output".to_owned(),
            "a_000.ply".to_owned(),
            "a_001.ply".to_owned()
        ]
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("clouds/a_001.ply: "));
}

#[test]
fn kinematics_of_an_arm_too_long_is_refused_not_printed_as_null() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mut urdf = String::from("<robot name=\"long\">\n<link name=\"l0\"/>\n");
    for i in 1..=3 {
        urdf.push_str(&format!(
            "<link name=\"l{i}\"/>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 60\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        ));
    }
    urdf.push_str("</robot>\n");
    std::fs::write(d.join("long.urdf"), urdf).unwrap();
    let o = handover(d, &["kinematics", "--robot", "long.urdf", "--q", "0,0,0"]);
    assert_eq!(code(&o), 1);
    assert!(o.stdout.is_empty());
    assert!(
        stderr(&o).contains(
            "joint `j2` (line 6): attribute `origin xyz` = \"0 0 60\" is invalid: expected offsets along the chain from the base summing to at most 100 m"
        ),
        "{}",
        stderr(&o)
    );
}

#[test]
fn exit_codes_are_0_ok_1_error_2_usage() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // 0: success.
    assert_eq!(code(&handover(d, &["config", "print-default"])), 0);
    // 2: usage errors (clap): an unknown flag, a missing subcommand, a bad value.
    for args in [
        &["run", "--no-such-flag"][..],
        &[][..],
        &[
            "render-markers",
            "--frames",
            "many",
            "--sensor-pose",
            "p",
            "--out",
            "o",
        ][..],
    ] {
        let o = handover(d, args);
        assert_eq!(code(&o), 2, "{args:?}: {}", stderr(&o));
    }
    // 1: an error.
    let o = handover(d, &["run", "--scenario", "/no/such/scenario.toml"]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).starts_with("error: cannot read scenario /no/such/scenario.toml"));
}

#[test]
fn a_safety_violation_exits_1_after_writing_the_outputs() {
    // A one-case sweep, then its runs.csv with a truth-based violation, merged: the merge
    // writes the outputs and exits 1 naming the cell.
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("spec.toml"),
        "scenario = \"embedded\"\nseeds = { start = 7, count = 1 }\ntests = [\"mj2\"]\nspeed_factors = [1.0]\n[[cells]]\nname = \"none\"\n",
    )
    .unwrap();
    let o = handover(d, &["sweep", "--spec", "spec.toml", "--out", "s1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let runs = std::fs::read_to_string(d.join("s1/runs.csv")).unwrap();
    let header: Vec<&str> = runs.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut row: Vec<String> = runs
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    assert_eq!(row[col("violations")], "0");
    row[col("violations")] = "1".into();
    row[col("hand_too_close")] = "1".into();
    std::fs::create_dir(d.join("bad")).unwrap();
    for f in ["spec.toml", "summary.json"] {
        std::fs::copy(d.join("s1").join(f), d.join("bad").join(f)).unwrap();
    }
    std::fs::write(
        d.join("bad/runs.csv"),
        format!("{}\n{}\n", header.join(","), row.join(",")),
    )
    .unwrap();
    let o = handover(d, &["sweep", "merge", "--out", "merged", "bad"]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(
        stderr(&o).starts_with("error: truth-based safety violations in 1 runs"),
        "{}",
        stderr(&o)
    );
    assert!(d.join("merged/runs.csv").exists());
    // And merging into one of the shards is refused.
    let o = handover(d, &["sweep", "merge", "--out", "s1", "--force", "s1"]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("is also the input shard folder s1"),
        "{}",
        stderr(&o)
    );
}

/// A scenario whose one test reads the recording `data/rec.csv` and whose robot is the URDF
/// `data/arm.urdf` (neither is read: the output check comes first).
fn scenario_with_files() -> String {
    ONE_TEST.replace(
        "kind = \"minimum_jerk\"\narm = \"right\"\nbody_position_m = [1.0, 0.07]\nshoulder_height_m = 0.6\nhand_start_m = [0.95, 0.29, 0.15]\nduration_s = 1.2\n",
        "kind = \"recording\"\nrecording = \"data/rec.csv\"\nformat = \"skeleton_track_csv\"\nreach_index = 0\narm = \"right\"\nplacement = { rule = \"hand_at_meeting_point\" }\n",
    )
}

#[test]
fn force_never_deletes_a_file_the_scenario_or_spec_names() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("data")).unwrap();
    std::fs::write(d.join("data/rec.csv"), "recording").unwrap();
    std::fs::write(d.join("fs.toml"), scenario_with_files()).unwrap();
    // The reviewer's case: the recording lies in --out.
    let o = handover(
        d,
        &["run", "--scenario", "fs.toml", "--out", "data", "--force"],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("tests[0].human.recording") && stderr(&o).contains("rec.csv"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("data/rec.csv")).unwrap(),
        "recording"
    );
    // The URDF of `robot.model`.
    let urdf = format!("{ONE_TEST}\n[robot]\nmodel = \"models/arm.urdf\"\n");
    std::fs::write(d.join("urdf.toml"), urdf).unwrap();
    std::fs::create_dir(d.join("models")).unwrap();
    std::fs::write(d.join("models/arm.urdf"), "<robot/>").unwrap();
    let o = handover(
        d,
        &[
            "run",
            "--scenario",
            "urdf.toml",
            "--out",
            "models",
            "--force",
        ],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("robot.model"), "{}", stderr(&o));
    assert!(d.join("models/arm.urdf").exists());
    // A sweep: the spec's scenario, and the files that scenario names.
    std::fs::write(
        d.join("data/fs.toml"),
        scenario_with_files().replace("data/rec.csv", "rec.csv"),
    )
    .unwrap();
    std::fs::write(
        d.join("spec.toml"),
        "scenario = \"data/fs.toml\"\nseeds = { start = 1, count = 1 }\n[[cells]]\nname = \"none\"\n",
    )
    .unwrap();
    let o = handover(
        d,
        &["sweep", "--spec", "spec.toml", "--out", "data", "--force"],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("`scenario` of --spec"),
        "{}",
        stderr(&o)
    );
    std::fs::write(
        d.join("spec2.toml"),
        "scenario = \"fs.toml\"\nseeds = { start = 1, count = 1 }\n[[cells]]\nname = \"none\"\n",
    )
    .unwrap();
    let o = handover(
        d,
        &["sweep", "--spec", "spec2.toml", "--out", "data", "--force"],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("scenario: tests[0].human.recording"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("data/rec.csv")).unwrap(),
        "recording"
    );
    assert!(d.join("data/fs.toml").exists());
}

#[test]
fn force_refuses_a_folder_holding_the_current_directory_or_not_written_by_us() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("one.toml"), ONE_TEST).unwrap();
    let scen = d.join("one.toml");
    let scen = scen.to_str().unwrap();
    // `--out /tmp/w --force` run from /tmp/w/sub: refused, sub/ stays.
    std::fs::create_dir_all(d.join("w/sub")).unwrap();
    std::fs::write(d.join("w/.handover-output"), "").unwrap();
    std::fs::write(d.join("w/sub/notes.txt"), "mine").unwrap();
    let w = d.join("w");
    let o = handover(
        &d.join("w/sub"),
        &[
            "run",
            "--scenario",
            scen,
            "--out",
            w.to_str().unwrap(),
            "--force",
        ],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("current directory"), "{}", stderr(&o));
    assert!(d.join("w/sub/notes.txt").exists());
    // A non-empty folder without the marker: refused even with --force, saying how to go on.
    std::fs::create_dir(d.join("docs")).unwrap();
    std::fs::write(d.join("docs/thesis.tex"), "x").unwrap();
    let o = handover(
        d,
        &["run", "--scenario", "one.toml", "--out", "docs", "--force"],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not an earlier output") && stderr(&o).contains("choose another --out"),
        "{}",
        stderr(&o)
    );
    assert!(d.join("docs/thesis.tex").exists());
}
