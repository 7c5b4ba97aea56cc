//! `handover kinematics` end to end: the anchors of `data/anchors/*.json` reproduced to
//! 1e-9 through the binary (built-in model and both URDFs, `--q` and `--q-file`), and bad
//! inputs failing with a non-zero exit code and a message naming the culprit.

use serde_json::Value;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output};

const ANCHOR_TOL: f64 = 1e-9;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

fn handover(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(args)
        .output()
        .expect("the handover binary runs")
}

fn anchor(name: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(repo(&format!("data/anchors/{name}"))).unwrap())
        .unwrap()
}

fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        other => vec![other.as_f64().unwrap()],
    }
}

fn assert_matches(line: &Value, case: &Value) {
    for key in [
        "tip_position_m",
        "tip_rotation_rowmajor",
        "jacobian_rows_linear_then_angular",
    ] {
        let got = flat(&line[key]);
        let want = flat(&case[key]);
        assert_eq!(got.len(), want.len(), "{key}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= ANCHOR_TOL, "{key}: {g} vs {w}");
        }
    }
    // Exactly the three fields.
    assert_eq!(line.as_object().unwrap().len(), 3);
    assert_eq!(
        line["jacobian_rows_linear_then_angular"]
            .as_array()
            .unwrap()
            .len(),
        6
    );
}

fn q_string(case: &Value) -> String {
    flat(&case["q_rad"])
        .iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(",")
}

fn lines(out: &Output) -> Vec<Value> {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn check_robot_with_q(robot: &str, tip: Option<&str>, anchor_file: &str) {
    let a = anchor(anchor_file);
    for case in a["cases"].as_array().unwrap() {
        let q = q_string(case);
        let mut args = vec!["kinematics", "--robot", robot, "--q", &q];
        if let Some(t) = tip {
            args.extend(["--tip", t]);
        }
        let out = lines(&handover(&args));
        assert_eq!(out.len(), 1);
        assert_matches(&out[0], case);
    }
}

#[test]
fn built_in_iiwa14_reproduces_drake_anchor() {
    check_robot_with_q("iiwa14", None, "iiwa14_drake_flange.json");
}

#[test]
fn drake_urdf_at_flange_reproduces_anchor() {
    let urdf = repo("data/robots/iiwa14_drake.urdf");
    check_robot_with_q(
        urdf.to_str().unwrap(),
        Some("iiwa_link_ee_kuka"),
        "iiwa14_drake_flange.json",
    );
}

#[test]
fn rosi_urdf_default_tip_reproduces_tool0_anchor_from_a_q_file() {
    let a = anchor("lbr_iiwa_14_r820_rosi_tool0.json");
    let cases = a["cases"].as_array().unwrap();
    let mut file = tempfile::NamedTempFile::new().unwrap();
    writeln!(file, "# the three anchor cases, comma, space and mixed").unwrap();
    writeln!(file).unwrap();
    writeln!(file, "{}", q_string(&cases[0])).unwrap();
    writeln!(file, "   {}   # q0", q_string(&cases[1]).replace(',', " ")).unwrap();
    writeln!(file, "{}", q_string(&cases[2]).replacen(',', " , ", 3)).unwrap();
    file.flush().unwrap();
    let urdf = repo("data/robots/lbr_iiwa_14_r820_rosi.urdf");
    let out = lines(&handover(&[
        "kinematics",
        "--robot",
        urdf.to_str().unwrap(),
        "--q-file",
        file.path().to_str().unwrap(),
    ]));
    assert_eq!(out.len(), 3);
    for (line, case) in out.iter().zip(cases) {
        assert_matches(line, case);
    }
}

fn failure(args: &[&str]) -> String {
    let out = handover(args);
    assert!(!out.status.success(), "should fail: {args:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_q_file_lines_are_named() {
    let mut file = tempfile::NamedTempFile::new().unwrap();
    writeln!(file, "0,0,0,0,0,0,0").unwrap();
    writeln!(file, "# fine").unwrap();
    writeln!(file, "0,0,zero,0,0,0,0").unwrap();
    file.flush().unwrap();
    let path = file.path().to_str().unwrap().to_owned();
    let err = failure(&["kinematics", "--robot", "iiwa14", "--q-file", &path]);
    assert!(err.contains(&format!("{path}:3")), "{err}");
    assert!(err.contains("`zero`"), "{err}");

    let mut short = tempfile::NamedTempFile::new().unwrap();
    writeln!(short, "\n0 0 0 0 0 0").unwrap();
    short.flush().unwrap();
    let path = short.path().to_str().unwrap().to_owned();
    let err = failure(&["kinematics", "--robot", "iiwa14", "--q-file", &path]);
    assert!(err.contains(&format!("{path}:2")), "{err}");
    assert!(err.contains("expected 7") && err.contains("got 6"), "{err}");
}

#[test]
fn bad_inputs_fail_with_clear_messages() {
    let err = failure(&["kinematics", "--robot", "iiwa14", "--q", "1,2,3"]);
    assert!(err.contains("expected 7") && err.contains("got 3"), "{err}");
    let err = failure(&["kinematics", "--robot", "iiwa14", "--q", "0,0,0,0,0,0,NaN"]);
    assert!(err.contains("NaN"), "{err}");
    let err = failure(&["kinematics", "--robot", "/no/such/arm.urdf", "--q", "0"]);
    assert!(err.contains("/no/such/arm.urdf"), "{err}");
    let err = failure(&[
        "kinematics",
        "--robot",
        "iiwa14",
        "--q-file",
        "/no/such/q.txt",
    ]);
    assert!(err.contains("/no/such/q.txt"), "{err}");
    let urdf = repo("data/robots/iiwa14_drake.urdf");
    let err = failure(&[
        "kinematics",
        "--robot",
        urdf.to_str().unwrap(),
        "--q",
        "0,0,0,0,0,0,0",
    ]);
    assert!(
        err.contains("ambiguous") && err.contains("iiwa_link_ee_kuka"),
        "{err}"
    );
    let err = failure(&[
        "kinematics",
        "--robot",
        urdf.to_str().unwrap(),
        "--tip",
        "nope",
        "--q",
        "0,0,0,0,0,0,0",
    ]);
    assert!(err.contains("nope"), "{err}");
    let err = failure(&[
        "kinematics",
        "--robot",
        "iiwa14",
        "--tip",
        "iiwa_link_7",
        "--q",
        "0,0,0,0,0,0,0",
    ]);
    assert!(err.contains("iiwa_link_7"), "{err}");
    // Neither --q nor --q-file.
    failure(&["kinematics", "--robot", "iiwa14"]);
}

#[test]
fn base_flag_selects_a_sub_chain() {
    let urdf = repo("data/robots/iiwa14_drake.urdf");
    let out = lines(&handover(&[
        "kinematics",
        "--robot",
        urdf.to_str().unwrap(),
        "--base",
        "iiwa_link_2",
        "--tip",
        "iiwa_link_ee_kuka",
        "--q",
        "0 0 0 0 0",
    ]));
    assert_eq!(
        out[0]["jacobian_rows_linear_then_angular"][0]
            .as_array()
            .unwrap()
            .len(),
        5
    );
}
