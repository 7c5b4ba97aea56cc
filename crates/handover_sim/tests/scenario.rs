//! Scenario files: the embedded default round-trips, unknown keys and bad values are errors
//! that name the key.

use handover_sim::Scenario;

#[test]
fn default_round_trips_through_toml() {
    let s = Scenario::paper_protocol();
    let text = s.to_toml_string().unwrap();
    let back = Scenario::from_toml_str(&text, "default").unwrap();
    assert_eq!(back, s);
    for key in [
        "speed_factors",
        "[controller]",
        "[workspace]",
        "meeting_spheres",
        "[sensors",
        "[markers",
        "[[tests]]",
        "max_tcp_speed_m_s",
    ] {
        assert!(text.contains(key), "printed default lacks {key}");
    }
}

#[test]
fn unknown_key_is_an_error_naming_it() {
    let text = Scenario::paper_protocol()
        .to_toml_string()
        .unwrap()
        .replacen("rate_hz", "rate_hertz", 1);
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("rate_hertz"),
        "{err}"
    );
}

#[test]
fn the_servo_time_constant_is_set_once() {
    // The removed controller key is an error naming the file, the key and its replacement.
    let err = Scenario::from_toml_str("[controller]\nservo_time_constant_s = 0.05\n", "tau.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tau.toml")
            && err.contains("controller.servo_time_constant_s: this key was removed")
            && err.contains("[servo] time_constant_s"),
        "{err}"
    );
    // Neither the embedded default nor a resolved scenario writes it.
    let text = Scenario::default_experiment().to_toml_string().unwrap();
    assert!(!text.contains("servo_time_constant_s"), "{text}");
    assert!(text.contains("[servo]\ntime_constant_s = 0.05"), "{text}");
    // [servo] time_constant_s is what the controller predicts.
    let s = Scenario::from_toml_str("[servo]\ntime_constant_s = 0.08\nsubsteps = 4\n", "s.toml")
        .unwrap();
    assert_eq!(s.controller_config().servo_time_constant_s, 0.08);
    let (_, params, _) = handover_sim::prepare_robot_from(&s, "s.toml", None).unwrap();
    assert_eq!(params.servo_time_constant_s, 0.08);
}

#[test]
fn meeting_points_count_from_one() {
    // The default numbers its tests' points 1..=4 like the paper's MP1–MP4.
    let s = Scenario::paper_protocol();
    let points: Vec<usize> = s.tests.iter().map(|t| t.meeting_point).collect();
    assert_eq!(points, [1, 2, 3, 4, 1, 2, 3, 4]);
    assert_eq!(s.tests[3].meeting_index(), 3);
    // Point 4 of 4 is the last sphere, accepted; 5 and 0 are errors naming file and key.
    let mut s = Scenario::paper_protocol();
    s.tests[0].meeting_point = 4;
    assert!(Scenario::from_toml_str(&s.to_toml_string().unwrap(), "mp.toml").is_ok());
    s.tests[0].meeting_point = 5;
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "mp.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("mp.toml")
            && err.contains("tests[0].meeting_point")
            && err.contains("is 5 but workspace.meeting_spheres has 4 spheres")
            && err.contains("count from 1: 1..=4"),
        "{err}"
    );
    s.tests[2].meeting_point = 0;
    s.tests[0].meeting_point = 1;
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "mp.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("mp.toml")
            && err.contains("tests[2].meeting_point")
            && err.contains("meeting points count from 1"),
        "{err}"
    );
}

#[test]
fn bad_values_are_errors_naming_the_key() {
    let mut s = Scenario::paper_protocol();
    s.tests[0].meeting_point = 9;
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("tests[0].meeting_point"), "{err}");
    let mut s = Scenario::paper_protocol();
    s.speed_factors = vec![1.0, -0.5];
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("speed_factors"), "{err}");
    let mut s = Scenario::paper_protocol();
    s.tests[1].name = s.tests[0].name.clone();
    assert!(Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml").is_err());
}

#[test]
fn missing_recording_is_a_clear_error() {
    let mut s = Scenario::paper_protocol();
    if let handover_sim::HumanSource::Recording { recording, .. } = &mut s.tests[0].human {
        *recording = "no/such/file.csv".into();
    }
    let err = handover_sim::prepare(s, None).unwrap_err().to_string();
    assert!(
        err.contains("test1") && err.contains("no/such/file.csv"),
        "{err}"
    );
}

#[test]
fn the_controller_mode_key_its_per_test_override_and_the_predictive_copies() {
    use handover_control::{ControllerMode, SpeedProfile};
    let d = Scenario::default_experiment();
    assert_eq!(d.controller.mode, ControllerMode::Reactive);
    assert_eq!(d.tests.len(), 16);
    let copy = d
        .tests
        .iter()
        .find(|t| t.name == "test1_predictive")
        .unwrap();
    assert_eq!(copy.set, "recorded_predictive");
    assert_eq!(copy.controller_mode, Some(ControllerMode::Predictive));
    assert_eq!(copy.mode(d.controller.mode), ControllerMode::Predictive);
    assert_eq!(d.tests[0].mode(d.controller.mode), ControllerMode::Reactive);
    // The default round-trips, copies included.
    let text = d.to_toml_string().unwrap();
    assert!(text.contains("controller_mode = \"predictive\""));
    assert_eq!(Scenario::from_toml_str(&text, "default").unwrap(), d);
    // A file sets the mode, the profile and a test's override.
    let s = Scenario::from_toml_str(
        "[controller]\nmode = \"predictive\"\nspeed_profile = \"minimum_jerk\"\n",
        "m.toml",
    )
    .unwrap();
    assert_eq!(s.controller.mode, ControllerMode::Predictive);
    assert_eq!(s.controller.speed_profile, SpeedProfile::MinimumJerk);
    let bad = Scenario::from_toml_str("[controller]\nmode = \"psychic\"\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(bad.contains("bad.toml") && bad.contains("psychic"), "{bad}");
    // The range (handover_core::bounds) is checked as the file is read, naming the file,
    // the key and the range.
    let e = Scenario::from_toml_str(
        "[controller.predictive]\nmin_confidence = 1.5\n",
        "conf.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("conf.toml") && e.contains("[0, 1]"), "{e}");
    assert!(e.contains("predictive.min_confidence"), "{e}");
}

/// The predictive mode's ready point is checked as the scenario is read (inside V_OS, at
/// least 0.10 m above the table, outside every meeting sphere) and prepared (reachable, clear of every predictive test's person), each error
/// naming the file, the key `controller.predictive.ready_point_m` and why.
#[test]
fn a_bad_ready_point_is_an_error_naming_the_key_and_why() {
    const KEY: &str = "controller.predictive.ready_point_m";
    let read = |text: &str| {
        Scenario::from_toml_str(text, "ready.toml")
            .unwrap_err()
            .to_string()
    };
    // Outside V_OS (0.94 m from its center, radius 0.82 m).
    let e = read("[controller.predictive]\nready_point_m = [0.0, 0.0, 1.3]\n");
    println!("{e}");
    assert!(
        e.contains("ready.toml") && e.contains(KEY) && e.contains("outside the operational sphere"),
        "{e}"
    );
    // Inside the table slab (its top at z = 0).
    let e = read("[controller.predictive]\nready_point_m = [0.4, 0.0, -0.02]\n");
    println!("{e}");
    assert!(
        e.contains("ready.toml") && e.contains(KEY) && e.contains("inside or below the table"),
        "{e}"
    );
    // Above the table but closer to its top than the waiting tool's clearance (0.10 m).
    let e = read("[controller.predictive]\nready_point_m = [0.4, 0.0, 0.001]\n");
    println!("{e}");
    assert!(
        e.contains("ready.toml")
            && e.contains(KEY)
            && e.contains("0.001 m above the table top")
            && e.contains("clearance 0.1 m"),
        "{e}"
    );
    // Inside a meeting sphere (sphere 2's center, [0.6, 0.22, 0.3]).
    let e = read("[controller.predictive]\nready_point_m = [0.6, 0.22, 0.35]\n");
    println!("{e}");
    assert!(
        e.contains("ready.toml")
            && e.contains(KEY)
            && e.contains("inside meeting sphere workspace.meeting_spheres[1]")
            && e.contains("0.050 m from its center")
            && e.contains("radius 0.2 m"),
        "{e}"
    );
    // Only a predictive test needs it: the reactive protocol keeps a ready point anywhere.
    let mut s = Scenario::paper_protocol();
    s.controller.predictive.ready_point_m = [0.0, 0.0, 1.3];
    assert!(Scenario::from_toml_str(&s.to_toml_string().unwrap(), "r.toml").is_ok());
    // Unreachable: inside a (widened) V_OS and above the table, beyond the arm's reach.
    let mut s = Scenario::default_experiment();
    s.calibrate_sensors = false;
    s.workspace.operational_sphere.radius_m = 1.5;
    s.controller.predictive.ready_point_m = [1.2, 0.0, 0.36];
    let e = handover_sim::prepare(s, None).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains(KEY) && e.contains("reachable"), "{e}");
    // Within body_guard_m of a person: a minimum-jerk predictive test's person, their
    // meeting sphere and resting hand moved 0.45 m toward the robot (the reach unchanged),
    // their chest near the ready point.
    let mut s = Scenario::default_experiment();
    s.calibrate_sensors = false;
    s.tests.retain(|t| t.name == "mj1_predictive");
    let mp = s.tests[0].meeting_index();
    s.workspace.meeting_spheres[mp].center_m.x -= 0.45;
    if let handover_sim::HumanSource::MinimumJerk {
        body_position_m,
        hand_start_m,
        ..
    } = &mut s.tests[0].human
    {
        body_position_m[0] -= 0.45;
        hand_start_m[0] -= 0.45;
    }
    let e = handover_sim::prepare(s, None).unwrap_err().to_string();
    println!("{e}");
    assert!(
        e.contains(KEY) && e.contains("mj1_predictive") && e.contains("body_guard_m"),
        "{e}"
    );
    // The default passes all four.
    let mut s = Scenario::default_experiment();
    s.calibrate_sensors = false;
    assert!(handover_sim::prepare(s, None).is_ok());
}
