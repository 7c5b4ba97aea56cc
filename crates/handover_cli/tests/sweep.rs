//! `handover sweep` end to end, through the built binary: the outputs, determinism over
//! thread counts, and shards 1/3, 2/3, 3/3 merged into exactly the unsharded output.

use std::path::Path;
use std::process::{Command, Output};

fn handover(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handover"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn ok(out: Output, what: &str) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{what}: stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

/// `summary.json` without its wall-clock key.
fn summary(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&read(dir, "summary.json")).unwrap();
    assert!(v["timing_wall_clock"].is_object());
    v.as_object_mut().unwrap().remove("timing_wall_clock");
    v
}

/// One minimum-jerk test at one speed, two cells, three seeds: 6 cases.
const SPEC: &str = r#"
scenario = "embedded"
seeds = { start = 7, count = 3 }
tests = ["mj2"]
speed_factors = [1.0]
[random]
person_offset_m = [0.05, 0.05]
meeting_point_offset_m = 0.03
[[cells]]
name = "none"
[[cells]]
name = "blind_b"
[cells.faults.sensor_b]
blind = true
"#;

#[test]
fn sweep_shards_merge_into_the_unsharded_output() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("spec.toml"), SPEC).unwrap();

    let dry = ok(
        handover(&["sweep", "--spec", "spec.toml", "--dry-run"], d),
        "dry run",
    );
    assert_eq!(dry.trim(), "6 cases");
    assert!(
        !d.join("handover-sweep").exists(),
        "a dry run writes nothing"
    );
    // The sample spec resolves (6 cells × 5 seeds × 8 tests × 5 speeds).
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sweeps/faults.toml");
    let dry = ok(
        handover(
            &[
                "sweep",
                "--spec",
                sample.to_str().unwrap(),
                "--dry-run",
                "--shard",
                "3/8",
            ],
            d,
        ),
        "sample dry run",
    );
    assert_eq!(dry.trim(), "1200 cases; shard 3/8: 150 cases");

    let stdout = ok(
        handover(
            &[
                "sweep",
                "--spec",
                "spec.toml",
                "--threads",
                "1",
                "--out",
                "full",
            ],
            d,
        ),
        "unsharded",
    );
    assert!(stdout.contains("blind_b"), "{stdout}");
    let full = d.join("full");
    let runs = read(&full, "runs.csv");
    let lines: Vec<&str> = runs.lines().collect();
    assert_eq!(lines.len(), 7, "{runs}");
    assert!(lines[0].starts_with(
        "case,cell,seed,test,set,speed_factor,person_dx_m,person_dy_m,mp_dx_m,mp_dy_m,mp_dz_m,hand_over,"
    ));
    for (k, line) in lines[1..].iter().enumerate() {
        let cell = if k < 3 { "none" } else { "blind_b" };
        assert!(
            line.starts_with(&format!("{k},{cell},{},mj2,minimum_jerk,1,", 7 + k % 3)),
            "{line}"
        );
    }
    let s = summary(&full);
    assert_eq!(s["cases_total"], 6);
    assert!(s["shard"].is_null());
    assert_eq!(s["cells"][1]["cell"], "blind_b");
    assert_eq!(s["cells"][1]["runs"], 3);
    assert_eq!(s["overall"]["runs"], 6);
    assert_eq!(read(&full, "summary.csv").lines().count(), 3);

    // Another thread count: the same bytes.
    ok(
        handover(
            &[
                "sweep",
                "--spec",
                "spec.toml",
                "--threads",
                "2",
                "--out",
                "full2",
            ],
            d,
        ),
        "two threads",
    );
    assert_eq!(read(&d.join("full2"), "runs.csv"), runs);

    // Three shards, merged.
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let out = format!("shard{i}");
        let stdout = ok(
            handover(
                &[
                    "sweep",
                    "--spec",
                    "spec.toml",
                    "--shard",
                    &shard,
                    "--out",
                    &out,
                ],
                d,
            ),
            &shard,
        );
        assert!(
            stdout.contains(&format!("shard {shard}: 2 cases")),
            "{stdout}"
        );
        let s = summary(&d.join(&out));
        assert_eq!(s["shard"], serde_json::json!([i, 3]));
        assert_eq!(s["cases"], 2);
    }
    // Merge in any order of the shard folders.
    ok(
        handover(
            &[
                "sweep", "merge", "--out", "merged", "shard3", "shard1", "shard2",
            ],
            d,
        ),
        "merge",
    );
    let merged = d.join("merged");
    assert_eq!(read(&merged, "runs.csv"), runs, "merged runs.csv");
    assert_eq!(summary(&merged), summary(&full), "merged summary.json");
    assert_eq!(read(&merged, "summary.csv"), read(&full, "summary.csv"));
    assert_eq!(read(&merged, "spec.toml"), read(&full, "spec.toml"));

    // A missing or repeated shard is an error.
    let out = handover(&["sweep", "merge", "--out", "bad", "shard1", "shard3"], d);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("4 of the campaign's 6 cases"), "{err}");
    let out = handover(
        &[
            "sweep", "merge", "--out", "bad", "shard1", "shard2", "shard3", "shard1",
        ],
        d,
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than one shard"));

    // Usage errors exit 2; a bad spec exits 1 naming the file and key.
    let out = handover(&["sweep", "--spec", "spec.toml", "--shard", "4/3"], d);
    assert_eq!(out.status.code(), Some(2));
    let out = handover(&["sweep"], d);
    assert_eq!(out.status.code(), Some(2));
    std::fs::write(d.join("bad.toml"), SPEC.replace("count = 3", "count = 0")).unwrap();
    let out = handover(&["sweep", "--spec", "bad.toml", "--dry-run"], d);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("seeds.count"),
        "{err}"
    );

    // Runs without a hand-over (every view stale: the robot never starts) still exit 0.
    std::fs::write(
        d.join("stale.toml"),
        "tests = [\"mj2\"]\nspeed_factors = [1.0]\n[[cells]]\nname = \"late\"\n\
         [cells.faults.sensor_a]\nlatency_s = 0.1\n[cells.faults.sensor_b]\nlatency_s = 0.1\n",
    )
    .unwrap();
    ok(
        handover(&["sweep", "--spec", "stale.toml", "--out", "stale"], d),
        "stale",
    );
    let s = summary(&d.join("stale"));
    assert_eq!(s["overall"]["runs"], 1);
    assert_eq!(s["overall"]["hand_overs"], 0);
    assert!(
        read(&d.join("stale"), "runs.csv").contains(",late,0,mj2,minimum_jerk,1,0,0,0,0,0,false,"),
        "{}",
        read(&d.join("stale"), "runs.csv")
    );
}
