//! Issue #13: a URDF whose offsets are huge, or whose offsets sum beyond any arm, is refused
//! naming the joint, attribute and line (it used to give forward kinematics of `inf`, printed
//! as JSON `null` with exit 0).

use handover_robot::{UrdfOptions, load_urdf_str};

/// A chain of `n` revolute joints, each offset by `xyz` from its parent.
fn chain(n: usize, xyz: &str, kind: &str, limits: &str) -> String {
    let mut s = String::from("<robot name=\"r\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        s.push_str(&format!(
            "<link name=\"l{i}\"/>\n<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"{xyz}\"/><axis xyz=\"0 0 1\"/><limit {limits} effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

fn err(text: &str) -> String {
    load_urdf_str(text, &UrdfOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn huge_offsets_are_refused() {
    assert_eq!(
        err(&chain(
            2,
            "0 0 1e308",
            "revolute",
            "lower=\"-1\" upper=\"1\""
        )),
        "joint `j1` (line 4): attribute `origin xyz` = \"0 0 1e308\" is invalid: expected 3 numbers within ±100 m"
    );
}

#[test]
fn offsets_summing_beyond_100_m_are_refused() {
    // Each offset is fine, the chain is not: 3 × 40 m.
    assert_eq!(
        err(&chain(3, "0 0 40", "revolute", "lower=\"-1\" upper=\"1\"")),
        "joint `j3` (line 8): attribute `origin xyz` = \"0 0 40\" is invalid: expected offsets along the chain from the base summing to at most 100 m"
    );
    assert!(
        load_urdf_str(
            &chain(2, "0 0 40", "revolute", "lower=\"-1\" upper=\"1\""),
            &UrdfOptions::default()
        )
        .is_ok()
    );
}

#[test]
fn huge_prismatic_limits_and_axes() {
    assert_eq!(
        err(&chain(
            1,
            "0 0 0.1",
            "prismatic",
            "lower=\"0\" upper=\"1e308\""
        )),
        "joint `j1` (line 4): attribute `limit upper` = \"1e308\" is invalid: expected a prismatic limit within ±100 m"
    );
    // A huge but finite axis is normalised without overflow.
    let text = chain(1, "0 0 0.1", "revolute", "lower=\"-1\" upper=\"1\"")
        .replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"1e308 1e308 0\"/>");
    let arm = load_urdf_str(&text, &UrdfOptions::default()).unwrap();
    let a = arm.model.joints[0].axis;
    assert!(
        (a.x - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12,
        "{a:?}"
    );
}

/// Issue #13: the 20,000-joint URDF is a fast error naming the file and the count (its
/// kinematics used to take minutes, growing as n²).
#[test]
fn a_20000_joint_urdf_is_a_fast_error_naming_the_file_and_count() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.urdf");
    std::fs::write(
        &path,
        chain(20_000, "0 0 0.001", "revolute", "lower=\"-1\" upper=\"1\""),
    )
    .unwrap();
    let t = std::time::Instant::now();
    let e = handover_robot::load_urdf_file(&path, &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
    assert!(
        e.contains("long.urdf")
            && e.contains("40001 link and joint elements")
            && e.contains("1000"),
        "{e}"
    );
    // Within the file bound, the chain bound (64 joints) still holds.
    let e = err(&chain(
        100,
        "0 0 0.001",
        "revolute",
        "lower=\"-1\" upper=\"1\"",
    ));
    assert!(
        e.contains("100 joints in the chain from `l0` to `l100`, more than the 64"),
        "{e}"
    );
    assert!(
        load_urdf_str(
            &chain(64, "0 0 0.001", "revolute", "lower=\"-1\" upper=\"1\""),
            &UrdfOptions::default()
        )
        .is_ok()
    );
}

/// A file over `MAX_URDF_BYTES` is refused from its size, before it is read or parsed.
#[test]
fn an_oversized_urdf_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.urdf");
    let f = std::fs::File::create(&path).unwrap();
    // A sparse file: no 16 MiB written, but its length is over the bound.
    f.set_len(handover_robot::MAX_URDF_BYTES + 1).unwrap();
    let e = handover_robot::load_urdf_file(&path, &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("huge.urdf") && e.contains("bytes") && e.contains("16777216"),
        "{e}"
    );
}
