//! URDF loading: chain selection (base, tip, default tip), folding of fixed joints,
//! warnings, and one test per error, each checking that the message names the element.

use handover_robot::{
    ArmModel, DEFAULT_URDF_CAPSULE_RADIUS_M, JointKind, RobotError, UrdfOptions, UrdfWarning,
    load_urdf_file, load_urdf_str,
};
use std::path::PathBuf;

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/branchy_arm.urdf")
}

fn fixture_text() -> String {
    std::fs::read_to_string(fixture_path()).unwrap()
}

fn opts(base: Option<&str>, tip: Option<&str>) -> UrdfOptions {
    UrdfOptions {
        base: base.map(str::to_owned),
        tip: tip.map(str::to_owned),
        ..UrdfOptions::default()
    }
}

/// A two-link arm with `extra` inserted into the first joint and `more` appended.
fn small(joint1_body: &str, more: &str) -> String {
    format!(
        r#"<robot name="small">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>{joint1_body}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {more}
</robot>"#
    )
}

const GOOD_J1: &str = r#"<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

fn err(text: &str, base: Option<&str>, tip: Option<&str>) -> (RobotError, String) {
    let e = load_urdf_str(text, &opts(base, tip)).unwrap_err();
    let msg = e.to_string();
    (e, msg)
}

#[test]
fn fixture_chain_to_flange_folds_fixed_joints() {
    let arm = load_urdf_file(fixture_path(), &opts(None, Some("flange"))).unwrap();
    let m = &arm.model;
    assert_eq!(m.name, "branchy");
    assert_eq!(m.base_frame, "world");
    assert_eq!(m.tip_frame, "flange");
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "j2", "j3", "j4", "j5"]);
    let kinds: Vec<JointKind> = m.joints.iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Revolute,
            JointKind::Revolute,
            JointKind::Revolute
        ]
    );
    // The mount (0.1, 0, 0.05) is folded into j1's origin.
    let t = m.joints[0].parent_from_joint.translation.vector;
    assert!(
        (t - nalgebra::Vector3::new(0.1, 0.0, 0.25)).norm() < 1e-15,
        "{t}"
    );
    // Axes normalised: (1, 2, 2) / 3.
    let a = m.joints[1].axis.into_inner();
    assert!((a - nalgebra::Vector3::new(1.0, 2.0, 2.0) / 3.0).norm() < 1e-15);
    // Continuous: infinite position limits, finite speed.
    assert!(m.joints[2].limits.lower == f64::NEG_INFINITY);
    assert!(m.joints[2].limits.upper == f64::INFINITY);
    assert_eq!(m.joints[2].limits.velocity, Some(2.0));
    // Drake's acceleration attribute, where present.
    assert_eq!(m.joints[0].limits.acceleration, Some(5.0));
    assert_eq!(m.joints[1].limits.acceleration, None);
    // Zero and missing speed limits: None, reported.
    assert_eq!(m.joints[3].limits.velocity, None);
    assert_eq!(m.joints[4].limits.velocity, None);
    assert_eq!(m.joints_without_velocity_limit(), ["j4", "j5"]);
    assert_eq!(
        arm.warnings,
        [
            UrdfWarning::ZeroVelocityLimit { joint: "j4".into() },
            UrdfWarning::MissingVelocityLimit { joint: "j5".into() },
        ]
    );
    assert!(arm.warnings[0].to_string().contains("j4"));
    // Capsules: base (mount + j1 offset is non-zero) plus one per moving link.
    assert_eq!(m.capsules.len(), 6);
    assert!(
        m.capsules
            .iter()
            .all(|c| c.radius_m == DEFAULT_URDF_CAPSULE_RADIUS_M)
    );
    let last = m.capsules.last().unwrap();
    assert_eq!(last.frame, 5);
    assert!((last.b.coords - m.last_from_tip.translation.vector).norm() == 0.0);
}

#[test]
fn fixture_sensor_branch_and_sub_chain() {
    let m =
        ArmModel::from_urdf_file(fixture_path(), Some("link_1"), Some("camera_optical")).unwrap();
    assert_eq!(m.dof(), 2);
    assert_eq!(m.base_frame, "link_1");
    // Camera mount and optical frame folded into last_from_tip.
    let t = m.last_from_tip.translation.vector;
    assert!((t - nalgebra::Vector3::new(0.05, 0.05, 0.0)).norm() < 1e-15);
}

#[test]
fn fixture_gripper_finger_is_reachable_and_default_tip_is_ambiguous() {
    let m = ArmModel::from_urdf_file(fixture_path(), None, Some("finger_left")).unwrap();
    assert_eq!(m.dof(), 6);
    assert_eq!(m.joints[5].kind, JointKind::Prismatic);
    let e = ArmModel::from_urdf_file(fixture_path(), None, None).unwrap_err();
    match e {
        RobotError::AmbiguousTip {
            candidates,
            moving_joints,
            ..
        } => {
            assert_eq!(candidates, ["finger_left", "finger_right"]);
            assert_eq!(moving_joints, 6);
        }
        other => panic!("{other}"),
    }
}

#[test]
fn mimic_joint_on_the_chain_is_rejected_naming_it() {
    let (e, msg) = err(&fixture_text(), None, Some("finger_right"));
    assert!(matches!(e, RobotError::UnsupportedJoint { .. }), "{msg}");
    assert!(
        msg.contains("finger_right_joint") && msg.contains("mimic"),
        "{msg}"
    );
}

#[test]
fn capsule_radius_is_configurable() {
    let o = UrdfOptions {
        capsule_radius_m: 0.1,
        ..opts(None, Some("flange"))
    };
    let arm = load_urdf_str(&fixture_text(), &o).unwrap();
    assert!(arm.model.capsules.iter().all(|c| c.radius_m == 0.1));
}

#[test]
fn small_arm_loads_and_default_tip_is_last_link() {
    let m = ArmModel::from_urdf_str(&small(GOOD_J1, ""), None, None).unwrap();
    assert_eq!((m.dof(), m.tip_frame.as_str()), (2, "l2"));
    assert_eq!(m.last_from_tip, handover_core::Pose::identity());
}

#[test]
fn missing_file_names_the_path() {
    let e = ArmModel::from_urdf_file("/nonexistent/arm.urdf", None, None).unwrap_err();
    assert!(matches!(e, RobotError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/arm.urdf"), "{e}");
}

#[test]
fn malformed_xml_is_an_xml_error() {
    let (e, msg) = err("<robot name='x'><link name='a'></robot>", None, None);
    assert!(matches!(e, RobotError::Xml { .. }), "{msg}");
    let (e, _) = err("not xml at all", None, None);
    assert!(matches!(e, RobotError::Xml { .. }));
    let (e, _) = err("", None, None);
    assert!(matches!(e, RobotError::Xml { .. }));
}

#[test]
fn nan_and_miscounted_numbers_name_joint_and_attribute() {
    for (body, attribute) in [
        (
            r#"<origin xyz="0 nan 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "origin xyz",
        ),
        (
            r#"<origin xyz="0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "origin xyz",
        ),
        (
            r#"<origin rpy="0 0 abc"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "origin rpy",
        ),
        (
            r#"<axis xyz="0 0 inf"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "axis xyz",
        ),
        (
            r#"<axis xyz="0 0 1"/><limit lower="NaN" upper="1" velocity="1"/>"#,
            "limit lower",
        ),
        (
            r#"<axis xyz="0 0 1"/><limit lower="-1" upper="" velocity="1"/>"#,
            "limit upper",
        ),
        (
            r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="-2"/>"#,
            "limit velocity",
        ),
        (
            r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="nan"/>"#,
            "limit velocity",
        ),
    ] {
        let (e, msg) = err(&small(body, ""), None, None);
        match &e {
            RobotError::BadNumber {
                joint,
                attribute: a,
                ..
            } => {
                assert_eq!((joint.as_str(), a.as_str()), ("j1", attribute), "{msg}");
            }
            other => panic!("{body}: {other}"),
        }
        assert!(msg.contains("j1") && msg.contains(attribute), "{msg}");
    }
}

#[test]
fn zero_axis_is_rejected() {
    let (e, msg) = err(
        &small(
            r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "",
        ),
        None,
        None,
    );
    assert!(
        matches!(e, RobotError::ZeroAxis { .. }) && msg.contains("j1"),
        "{msg}"
    );
}

#[test]
fn zero_axis_of_a_fixed_joint_is_fine() {
    // ROS-Industrial files give fixed joints `axis xyz="0 0 0"`.
    let text = small(
        GOOD_J1,
        r#"<link name="tool"/><joint name="t" type="fixed"><parent link="l2"/><child link="tool"/><axis xyz="0 0 0"/></joint>"#,
    );
    let m = ArmModel::from_urdf_str(&text, None, None).unwrap();
    assert_eq!(m.tip_frame, "tool");
}

#[test]
fn missing_limit_of_a_revolute_joint_is_rejected() {
    let (e, msg) = err(&small(r#"<axis xyz="0 0 1"/>"#, ""), None, None);
    assert!(matches!(e, RobotError::MissingElement { .. }), "{msg}");
    assert!(msg.contains("j1") && msg.contains("limit"), "{msg}");
}

#[test]
fn lower_above_upper_is_rejected() {
    let (e, msg) = err(
        &small(r#"<limit lower="1" upper="-1" velocity="1"/>"#, ""),
        None,
        None,
    );
    assert!(
        matches!(e, RobotError::InvalidLimits { .. }) && msg.contains("j1"),
        "{msg}"
    );
}

#[test]
fn empty_position_range_is_a_warning() {
    let arm = load_urdf_str(
        &small(r#"<limit lower="0" upper="0" velocity="1"/>"#, ""),
        &opts(None, None),
    )
    .unwrap();
    assert_eq!(
        arm.warnings,
        [UrdfWarning::EmptyPositionRange {
            joint: "j1".into(),
            value: 0.0
        }]
    );
}

#[test]
fn unknown_base_and_tip_are_named() {
    let text = small(GOOD_J1, "");
    let (e, msg) = err(&text, Some("nope"), None);
    assert!(
        matches!(e, RobotError::UnknownBaseLink { .. }) && msg.contains("nope"),
        "{msg}"
    );
    let (e, msg) = err(&text, None, Some("tool9"));
    assert!(
        matches!(e, RobotError::UnknownTipLink { .. }) && msg.contains("tool9"),
        "{msg}"
    );
    assert!(msg.contains("l2"), "lists the known links: {msg}");
}

#[test]
fn tip_above_base_has_no_path() {
    let (e, msg) = err(&small(GOOD_J1, ""), Some("l2"), Some("l1"));
    assert!(matches!(e, RobotError::NoPath { .. }), "{msg}");
    assert!(msg.contains("l1") && msg.contains("l2"), "{msg}");
}

#[test]
fn not_a_tree_is_rejected() {
    // l2 with two parents.
    let two_parents = small(
        GOOD_J1,
        r#"<joint name="j3" type="fixed"><parent link="base"/><child link="l2"/></joint>"#,
    );
    let (e, msg) = err(&two_parents, None, None);
    assert!(matches!(e, RobotError::NotATree { .. }), "{msg}");
    assert!(msg.contains("l2") && msg.contains("j3"), "{msg}");
    // Two roots.
    let (e, msg) = err(
        &small(GOOD_J1, r#"<link name="floating_thing"/>"#),
        None,
        None,
    );
    assert!(
        matches!(e, RobotError::NotATree { .. }) && msg.contains("floating_thing"),
        "{msg}"
    );
    // ... which is fine once a base is chosen.
    assert!(
        ArmModel::from_urdf_str(&small(GOOD_J1, r#"<link name="x"/>"#), Some("base"), None).is_ok()
    );
    // A cycle: no root.
    let cycle = r#"<robot name="c"><link name="a"/><link name="b"/>
      <joint name="ab" type="continuous"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="continuous"><parent link="b"/><child link="a"/></joint></robot>"#;
    let (e, _) = err(cycle, None, None);
    assert!(matches!(e, RobotError::NotATree { .. }));
    let (e, msg) = err(cycle, Some("a"), Some("b"));
    assert!(
        matches!(e, RobotError::NotATree { .. }) && msg.contains("cycle"),
        "{msg}"
    );
}

#[test]
fn dangling_and_duplicate_names_are_rejected() {
    let (e, msg) = err(
        &small(
            GOOD_J1,
            r#"<joint name="j9" type="fixed"><parent link="l2"/><child link="ghost"/></joint>"#,
        ),
        None,
        None,
    );
    assert!(matches!(e, RobotError::UnknownJointLink { .. }), "{msg}");
    assert!(msg.contains("j9") && msg.contains("ghost"), "{msg}");
    let (e, msg) = err(&small(GOOD_J1, r#"<link name="l1"/>"#), None, None);
    assert!(
        matches!(e, RobotError::DuplicateName { .. }) && msg.contains("l1"),
        "{msg}"
    );
}

#[test]
fn planar_floating_and_spherical_on_the_chain_are_rejected() {
    for kind in ["planar", "floating"] {
        let text = format!(
            r#"<robot name="p"><link name="a"/><link name="b"/><link name="c"/>
            <joint name="jp" type="{kind}"><parent link="a"/><child link="b"/></joint>
            <joint name="jr" type="continuous"><parent link="b"/><child link="c"/></joint></robot>"#
        );
        let (e, msg) = err(&text, None, None);
        assert!(matches!(e, RobotError::UnsupportedJoint { .. }), "{msg}");
        assert!(msg.contains("jp") && msg.contains(kind), "{msg}");
        // Off the chain it does not matter.
        assert!(ArmModel::from_urdf_str(&text, Some("b"), None).is_ok());
    }
}

#[test]
fn chain_without_moving_joints_is_rejected() {
    let text = r#"<robot name="f"><link name="a"/><link name="b"/>
      <joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#;
    let (e, _) = err(text, None, None);
    assert!(matches!(e, RobotError::NoMovingJoints { .. }));
}

#[test]
fn comments_and_transmissions_do_not_confuse_the_scanner() {
    // The fixture has a commented-out planar joint and a <transmission> with a <joint>.
    let arm = load_urdf_str(&fixture_text(), &opts(None, Some("flange"))).unwrap();
    assert_eq!(arm.model.joints[0].limits.acceleration, Some(5.0));
    // A bad number inside a comment is ignored.
    let text = small(
        GOOD_J1,
        r#"<!-- <joint name="x"><origin xyz="nan"/></joint> -->"#,
    );
    assert!(ArmModel::from_urdf_str(&text, None, None).is_ok());
}

#[test]
fn meshes_are_never_opened() {
    // The fixture's meshes do not exist; loading works (checked above). Same for the data
    // files, which reference `package://` meshes that are not shipped.
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/robots/iiwa14_drake.urdf");
    assert!(ArmModel::from_urdf_file(p, None, Some("iiwa_link_ee")).is_ok());
}

/// Mutated files never panic the loader: 500 seeded random edits of the fixture (deleting,
/// inserting or replacing short runs with XML-ish characters) give `Ok` or `Err`.
#[test]
fn mutated_urdf_never_panics() {
    use rand::{Rng, SeedableRng};
    let base = fixture_text();
    let alphabet: Vec<char> = "<>/=\"' 0.-1enaif#!?x\u{e9}".chars().collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut errors = 0;
    for _ in 0..500 {
        let mut chars: Vec<char> = base.chars().collect();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..chars.len());
            let len = rng.random_range(0..4).min(chars.len() - at);
            let insert: Vec<char> = (0..rng.random_range(0..4))
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect();
            chars.splice(at..at + len, insert);
        }
        let text: String = chars.into_iter().collect();
        let result = std::panic::catch_unwind(|| load_urdf_str(&text, &opts(None, Some("flange"))));
        match result {
            Ok(Ok(_)) => {}
            Ok(Err(_)) => errors += 1,
            Err(_) => panic!("loader panicked on:\n{text}"),
        }
    }
    // Most edits break something; the test must have exercised the error paths.
    assert!(errors > 50, "{errors}");
}

// XML cases a hand-written scanner can get wrong; the loader reads the file with a real XML
// parser.

#[test]
fn limit_inside_a_comment_is_ignored() {
    // The only `<limit>` of the revolute joint is commented out: it has none.
    let (e, msg) = err(
        &small(
            r#"<axis xyz="0 0 1"/><!-- <limit lower="-1" upper="1" velocity="1"/> -->"#,
            "",
        ),
        None,
        None,
    );
    assert!(matches!(e, RobotError::MissingElement { .. }), "{msg}");
    assert!(msg.contains("j1") && msg.contains("line 3"), "{msg}");
    // A commented-out limit with a bad number before the real one changes nothing.
    let arm = load_urdf_str(
        &small(
            r#"<!-- <limit lower="nan" velocity="-1"/> --><limit lower="-1" upper="1" velocity="2"/>"#,
            "",
        ),
        &opts(None, None),
    )
    .unwrap();
    assert_eq!(arm.model.joints[0].limits.velocity, Some(2.0));
    // Nor does a `<limit>` in CDATA text.
    let arm = load_urdf_str(
        &small(
            r#"<![CDATA[ <limit lower="nan"/> ]]><limit lower="-1" upper="1" velocity="2"/>"#,
            "",
        ),
        &opts(None, None),
    )
    .unwrap();
    assert_eq!(arm.model.joints[0].limits.lower, -1.0);
}

#[test]
fn single_quoted_attributes_and_entities_are_read() {
    let arm = load_urdf_str(
        &small(
            r#"<origin xyz='0 0 0.1'/><axis xyz='0 0 1'/><limit lower='&#45;1' upper="1" effort='1' velocity='0.5' acceleration='3'/>"#,
            "",
        ),
        &opts(None, None),
    )
    .unwrap();
    let l = &arm.model.joints[0].limits;
    assert_eq!(
        (l.lower, l.velocity, l.acceleration),
        (-1.0, Some(0.5), Some(3.0))
    );
    // A missing `velocity` in a single-quoted `<limit>` is still only a warning.
    let arm = load_urdf_str(
        &small(r#"<axis xyz='0 0 1'/><limit lower='-1' upper='1'/>"#, ""),
        &opts(None, None),
    )
    .unwrap();
    assert_eq!(
        arm.warnings,
        [UrdfWarning::MissingVelocityLimit { joint: "j1".into() }]
    );
}

#[test]
fn drake_acceleration_is_read_through_its_namespace() {
    let limit = |attrs: &str| {
        small(
            &format!(r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" {attrs}/>"#),
            "",
        )
    };
    let acceleration = |text: &str| {
        ArmModel::from_urdf_str(text, None, None).unwrap().joints[0]
            .limits
            .acceleration
    };
    // Declared on <robot>, as Drake's files do.
    let text = limit(r#"drake:acceleration="7.5""#).replace(
        r#"<robot name="small">"#,
        r#"<robot name="small" xmlns:drake="http://drake.mit.edu">"#,
    );
    assert_eq!(acceleration(&text), Some(7.5));
    // Declared on the element itself; Drake's attribute wins over URDF 1.2's.
    let text =
        limit(r#"acceleration="2" xmlns:drake="http://drake.mit.edu" drake:acceleration="7.5""#);
    assert_eq!(acceleration(&text), Some(7.5));
    // Drake's namespace under another prefix.
    let text = limit(r#"xmlns:d="http://drake.mit.edu" d:acceleration="6""#);
    assert_eq!(acceleration(&text), Some(6.0));
    // A bad value is named with its prefix and line.
    let (e, msg) = err(
        &limit(r#"xmlns:drake="http://drake.mit.edu" drake:acceleration="-1""#),
        None,
        None,
    );
    match &e {
        RobotError::BadNumber {
            joint, attribute, ..
        } => assert_eq!(
            (joint.as_str(), attribute.as_str()),
            ("j1", "limit drake:acceleration")
        ),
        other => panic!("{other}"),
    }
    assert!(msg.contains("line 3"), "{msg}");
    // An undeclared prefix is not well-formed XML (namespaces): an error naming the line.
    let (e, msg) = err(&limit(r#"drake:acceleration="7.5""#), None, None);
    assert!(matches!(e, RobotError::Xml { .. }), "{msg}");
    assert!(msg.contains("line 3") && msg.contains("drake"), "{msg}");
}

#[test]
fn malformed_xml_error_names_the_line() {
    let text = "<robot name=\"x\">\n  <link name=\"a\"/>\n  <link name=\"b\">\n</robot>\n";
    let (e, msg) = err(text, None, None);
    assert!(matches!(e, RobotError::Xml { .. }), "{msg}");
    assert!(msg.contains("line 4"), "{msg}");
    // An attribute without quotes.
    let (e, msg) = err(&small(GOOD_J1, "<link name=l3/>"), None, None);
    assert!(matches!(e, RobotError::Xml { .. }), "{msg}");
    assert!(msg.contains("line 7"), "{msg}");
}

#[test]
fn bad_number_names_its_line() {
    let text = small(GOOD_J1, "").replace(r#"<origin xyz="0 0 0.3"/>"#, r#"<origin xyz="0 0 x"/>"#);
    let (e, msg) = err(&text, None, None);
    // `<joint name="j2">` is on line 4, its `<origin>` on line 5.
    assert!(
        matches!(e, RobotError::BadNumber { line: Some(5), .. }),
        "{msg}"
    );
    assert!(msg.contains("j2") && msg.contains("line 5"), "{msg}");
}

#[test]
fn doctype_is_accepted() {
    let text = format!(
        "<?xml version=\"1.0\"?>\n<!DOCTYPE robot>\n{}",
        small(GOOD_J1, "")
    );
    assert_eq!(ArmModel::from_urdf_str(&text, None, None).unwrap().dof(), 2);
}

#[test]
fn limit_from_a_dtd_entity_does_not_panic() {
    // `urdf-rs` does not expand DTD entities, so this is an error, but never a panic.
    let text = small(r#"<axis xyz="0 0 1"/>&lim;"#, "");
    let text = format!(
        "<?xml version=\"1.0\"?>\n<!DOCTYPE robot [<!ENTITY lim '<limit lower=\"-1\" upper=\"1\"/>'>]>\n{text}"
    );
    let _ = load_urdf_str(&text, &opts(None, None));
}
