//! Issue 13, one validation with bounds: every number of a scenario is finite and inside
//! the range of its key (`handover_core::bounds::BOUNDS`), q0 lies inside the joint limits,
//! the runs fit the tick budgets, and the errors name the file, the full key and the range.
//! Each extreme value the issue found crashing or hanging the program is a case here, with
//! the message it now gives; and the allocation sites refuse them too when validation is
//! bypassed.

use handover_core::bounds::{self, BOUNDS};
use handover_sim::{RunPlan, Scenario, Sensing, prepare, prepare_from};

/// The error `handover config check` and `handover run` give for a scenario file `text`
/// named `origin`: parsing, validation and preparation.
fn check(text: &str, origin: &str) -> String {
    let s = match Scenario::from_toml_str(text, origin) {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    match prepare_from(s, origin, None) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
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
duration_s = DURATION
"#;

#[test]
fn each_extreme_value_of_the_issue_is_refused_naming_file_key_and_range() {
    let cases = [
        (
            MJ_TEST.replace("DURATION", "1e308"),
            "scenario mj.toml: tests[0].human.duration_s = 1e308: must be finite and within [0.1, 60] s (synthetic reach duration at factor 1)",
        ),
        (
            "lead_time_s = 1e308".into(),
            "scenario mj.toml: lead_time_s = 1e308: must be finite and within [0, 60] s (time before the reach onset)",
        ),
        (
            "rate_hz = 1e308".into(),
            "scenario mj.toml: rate_hz = 1e308: must be finite and within [1, 1000] Hz (simulation and control rate)",
        ),
        (
            "speed_factors = [1.0, 1e308]".into(),
            "scenario mj.toml: speed_factors[1] = 1e308: must be finite and within [0.1, 10] (time-scaling factor of the reach duration T)",
        ),
        (
            "max_wait_after_hand_stop_s = 1e9".into(),
            "scenario mj.toml: max_wait_after_hand_stop_s = 1e9: must be finite and within [0, 3600] s (longest wait after the hand stops)",
        ),
        (
            "after_hand_over_s = 1e308".into(),
            "scenario mj.toml: after_hand_over_s = 1e308: must be finite and within [0, 60] s (time recorded after the hand-over)",
        ),
        (
            format!(
                "[sensors]\n{}",
                handover_perception::default_layout_toml()
                    .replace("rate_hz = 30.0", "rate_hz = 1e308")
                    .replace("\n[", "\n[sensors.")
            ),
            "scenario mj.toml: sensors.rate_hz = 1e308: must be finite and within [1, 120] Hz (depth-sensor frame rate)",
        ),
        (
            "[controller]\nmax_tcp_speed_m_s = inf".into(),
            "scenario mj.toml: controller.max_tcp_speed_m_s = inf: must be finite and within [0, 5] m/s (TCP speed cap)",
        ),
        (
            format!(
                "[markers]\n{}",
                handover_calib::default_layout_toml()
                    .replace("marker_radius_m = 0.010", "marker_radius_m = 1e308")
                    .replace("\n[", "\n[markers.")
            ),
            "scenario mj.toml: markers.marker_radius_m = 1e308: must be finite and within [0, 0.1] m (marker sphere radius)",
        ),
        (
            "[workspace.operational_sphere]\ncenter_m = [0.0, 1e308, 0.36]\nradius_m = 0.82".into(),
            "scenario mj.toml: workspace.operational_sphere.center_m[1] = 1e308: must be finite and within [-100, 100] m (center of V_OS)",
        ),
        (
            "[faults.sensor_b]\nlatency_s = 1e308".into(),
            "scenario mj.toml: faults.sensor_b.latency_s = 1e308: must be finite and within [0, 2] s (delivery latency)",
        ),
    ];
    for (text, want) in cases {
        assert_eq!(check(&text, "mj.toml"), want, "for:\n{text}");
    }
}

#[test]
fn a_nan_sensor_position_is_reported_as_not_finite() {
    let text = format!(
        "[sensors]\n{}",
        handover_perception::default_layout_toml()
            .replacen(
                "position_m = [-0.3, 1.2, 1.2]",
                "position_m = [nan, 1.2, 1.2]",
                1
            )
            .replace("\n[", "\n[sensors.")
    );
    assert!(text.contains("nan"), "the default layout changed: {text}");
    assert_eq!(
        check(&text, "s.toml"),
        "scenario s.toml: sensors.sensor_a.position_m[0] = NaN: must be finite and within [-100, 100] m (sensor position)"
    );
}

#[test]
fn q0_outside_the_joint_limits_is_refused() {
    let mut s = Scenario::paper_protocol();
    s.controller.q0_rad[6] = 3.1; // iiwa joint 7: ±175°
    let text = s.to_toml_string().unwrap();
    assert_eq!(
        check(&text, "q0.toml"),
        "scenario q0.toml: controller.q0_rad[6] = 3.1: must be within the joint limits of joint 'iiwa_joint_7', [-3.0543261909900767, 3.0543261909900767]"
    );
    s.controller.q0_rad[6] = 3.0;
    assert_eq!(check(&s.to_toml_string().unwrap(), "q0.toml"), "ok");
}

#[test]
fn runs_beyond_the_tick_budgets_are_refused_before_any_work() {
    // One run of 1 h + 0.5 s at 30 Hz: over the 108,000 ticks of one run.
    let text = format!(
        "max_wait_after_hand_stop_s = 3600\nspeed_factors = [1.0]\nsensing = \"ideal\"\n{}",
        MJ_TEST.replace("DURATION", "1.2")
    );
    let e = check(&text, "long.toml");
    assert!(
        e.starts_with("scenario long.toml: run mj1_x1 may last 3602.2 s")
            && e.ends_with("at most 108000 ticks per run are allowed"),
        "{e}"
    );
    // The default experiment (both controller modes) with a 1,000 s wait: 80 runs, over the
    // experiment's budget.
    let e = check("max_wait_after_hand_stop_s = 1000", "many.toml");
    assert!(
        e.starts_with("scenario many.toml: the 80 runs (16 tests × 5 speed_factors) may last")
            && e.contains("at most 432000 are allowed"),
        "{e}"
    );
}

/// A scenario that uses every optional key: every fault, the Khatib repulsion, a given
/// placement with a quaternion.
fn scenario_with_every_key() -> Scenario {
    let text = r#"
[servo]
time_constant_s = 0.05
substeps = 4

[controller.avoidance.repulsion]
law = "khatib"
gain_m4_s = 0.001
influence_m = 0.3
max_speed_m_s = 0.25

[faults.sensor_a]
outages = [{ start_s = 1.0, duration_s = 0.5 }]
frozen = [{ start_s = 1.0, duration_s = 0.5 }]
swap_bursts = [{ start_s = 1.0, duration_s = 0.5 }]
jumps = [{ start_s = 1.0, duration_s = 0.5, offset_m = [0.1, 0.0, 0.0] }]
outlier_probability = 0.1
outlier_magnitude_m = 0.2
extra_noise_sigma_m = 0.01
latency_s = 0.05
jitter_s = 0.01
calibration_error = { translation_m = [0.01, 0.0, 0.0], rotation_deg = [1.0, 0.0, 0.0] }
"#;
    let mut s = Scenario::from_toml_str(text, "every_key.toml").unwrap();
    if let handover_sim::HumanSource::Recording { placement, .. } = &mut s.tests[0].human {
        *placement = handover_sim::PlacementRule::Given {
            world_from_recording: handover_perception::TransformSpec {
                translation_m: [1.0, 0.0, 0.0],
                roll_pitch_yaw_deg: None,
                quaternion_wxyz: Some([1.0, 0.0, 0.0, 0.0]),
            },
        };
    }
    s
}

#[test]
fn every_numeric_key_has_a_documented_range() {
    for s in [
        Scenario::paper_protocol(),
        Scenario::default_experiment(),
        scenario_with_every_key(),
    ] {
        assert_eq!(bounds::unbounded_keys(&s, ""), Vec::<String>::new());
        // The embedded defaults are inside their ranges.
        bounds::check_all(&s, "", "").unwrap();
    }
    bounds::check_all(&handover_perception::SensorLayout::default(), "sensors", "").unwrap();
    bounds::check_all(&handover_calib::MarkerLayout::default(), "markers", "").unwrap();
}

#[test]
fn docs_list_every_range_of_the_table() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/config-bounds.md"),
    )
    .unwrap();
    assert!(
        doc.contains(&bounds::markdown_table()),
        "docs/config-bounds.md is out of date; paste handover_core::bounds::markdown_table() into it:\n{}",
        bounds::markdown_table()
    );
    assert!(doc.contains(&bounds::MAX_TICKS_PER_RUN.to_string()));
    assert!(doc.contains(&bounds::MAX_TICKS_PER_EXPERIMENT.to_string()));
    assert!(BOUNDS.len() > 100);
}

/// The default protocol, prepared quickly (ideal sensing, no calibration), then changed
/// behind validation's back as a library caller could.
fn prepared_then(change: impl FnOnce(&mut Scenario)) -> String {
    let mut s = Scenario::paper_protocol();
    s.sensing = Sensing::Ideal;
    s.calibrate_sensors = false;
    let mut prep = prepare(s, None).unwrap();
    change(&mut prep.scenario);
    let plan = RunPlan { test: 4, factor: 0 };
    let plan = if prep.scenario.tests.len() > plan.test {
        plan
    } else {
        RunPlan { test: 0, factor: 0 }
    };
    match prep.run(plan) {
        Ok(r) => format!("ok: {} ticks", r.ticks.len()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_allocation_sites_refuse_extreme_values_when_validation_is_bypassed() {
    // Minimum-jerk reach of 1e308 s: `SyntheticReach::track` counts its frames first.
    let e = prepared_then(|s| {
        if let handover_sim::HumanSource::MinimumJerk { duration_s, .. } = &mut s.tests[4].human {
            *duration_s = 1e308;
        }
    });
    assert!(
        e.starts_with("test mj1: invalid configuration: synthetic reach:")
            && e.contains("at most 108000"),
        "{e}"
    );
    // Lead time of 1e308 s: the same count.
    let e = prepared_then(|s| s.lead_time_s = 1e308);
    assert!(e.contains("at most 108000"), "{e}");
    // A wait of 1e9 s or 1e308 s after the hand-over: the run's tick budget.
    for change in [
        (|s: &mut Scenario| s.max_wait_after_hand_stop_s = 1e9) as fn(&mut Scenario),
        |s| s.after_hand_over_s = 1e308,
        |s| s.rate_hz = 1e308,
    ] {
        let e = prepared_then(change);
        assert!(
            e.starts_with("test mj1:") && e.contains("at most 108000"),
            "{e}"
        );
    }
    // A recorded test at speed factor 1e308: resampling counts its frames first.
    let e = prepared_then(|s| {
        s.tests.truncate(1);
        s.speed_factors = vec![1e308];
    });
    assert!(
        e.starts_with("test test1: resampling") && e.contains("at most 108000"),
        "{e}"
    );
    // And an unchanged run still runs.
    assert!(prepared_then(|_| {}).starts_with("ok: "));
}

#[test]
fn a_sweep_spec_with_an_extreme_speed_factor_is_refused() {
    let e = handover_sim::CampaignSpec::from_toml_str(
        "scenario = \"embedded\"\nspeed_factors = [1e308]\n[[cells]]\nname = \"none\"\n",
        "sweep.toml",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "campaign spec sweep.toml: speed_factors[0] = 1e308: must be finite and within [0.1, 10] (time-scaling factor of the reach duration T)"
    );
}
