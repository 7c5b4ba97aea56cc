//! The predictive controller mode (issue 15): a wrong prediction costs time, never safety.
//!
//! A person feints toward one meeting point and goes to another: the hand starts a
//! minimum-jerk reach toward the right shoulder point and, half-way, a second minimum-jerk
//! sub-movement (Flash & Henis 1991, superposed) carries it to the right hip point. The
//! predictor first names the wrong sphere; the robot moves toward it and must still hand over
//! at the real point with 0 violations judged on the TRUE skeleton.

use handover_control::ControllerMode;
use handover_control::minimum_jerk_fraction as minimum_jerk_fraction_of;
use handover_core::Point3;
use handover_perception::{SyntheticReach, SyntheticReachConfig};
use handover_sim::{HumanMotion, HumanSource, RunPlan, Scenario, prepare};

/// R_H − 20 mm: the true hand may never come closer to the tool.
const HAND_LIMIT_M: f64 = 0.1 - 0.02;

fn feint_scenario() -> Scenario {
    let mut s = Scenario::paper_protocol();
    s.calibrate_sensors = false;
    s.speed_factors = vec![1.0];
    let mut t = s
        .tests
        .iter()
        .find(|t| t.name == "mj1")
        .expect("the default has mj1")
        .clone();
    t.name = "feint".into();
    t.controller_mode = Some(ControllerMode::Predictive);
    // The test's meeting point is where the person really goes: the right hip point.
    t.meeting_point = 2;
    s.tests = vec![t];
    s
}

/// The feint's hand path and the person's skeletons at 30 Hz.
fn feint_motion(s: &Scenario) -> HumanMotion {
    let HumanSource::MinimumJerk {
        arm,
        body_position_m,
        shoulder_height_m,
        hand_start_m,
        ..
    } = s.tests[0].human
    else {
        unreachable!()
    };
    let decoy = s.workspace.meeting_spheres[0].center_m;
    let real = s.workspace.meeting_spheres[1].center_m;
    let start = Point3::from(hand_start_m);
    let (lead, d1, switch, d2) = (s.lead_time_s, 1.0, 0.5, 1.0);
    let hand = |t: f64| -> Point3 {
        start
            + (decoy - start) * minimum_jerk_fraction_of((t - lead) / d1)
            + (real - decoy) * minimum_jerk_fraction_of((t - lead - switch) / d2)
    };
    let stop = lead + switch + d2;
    let frames = (0..((stop + 12.0) * s.rate_hz) as usize)
        .map(|k| {
            let t = k as f64 / s.rate_hz;
            let cfg = SyntheticReachConfig {
                side: arm,
                position_m: body_position_m,
                shoulder_height_m,
                hand_start_m: Some(hand_start_m),
                hand_end_m: Some(hand(t).coords.into()),
                duration_s: 1.0,
                hold_before_s: 0.0,
                hold_after_s: 0.0,
                rate_hz: s.rate_hz,
            };
            let mut sk = SyntheticReach::new(&cfg)
                .expect("the feint stays within reach")
                .skeleton_at(2.0);
            sk.time = handover_core::TimeNs::of_tick(k as u64, s.rate_hz);
            sk
        })
        .collect();
    HumanMotion {
        frames,
        arm,
        reach_duration_s: switch + d2,
        hand_stop_time_s: stop,
        source_label: "feint: toward the right shoulder point, then to the right hip point".into(),
        warnings: Vec::new(),
    }
}

#[test]
fn a_feint_costs_time_never_safety_on_the_true_skeleton() {
    let s = feint_scenario();
    let motion = feint_motion(&s);
    // The path really is a feint: it passes near the decoy's direction, ends on the real point.
    let end = handover_sim::true_hand(motion.frames.last().unwrap(), motion.arm).unwrap();
    assert!((end - s.workspace.meeting_spheres[1].center_m).norm() < 1e-3);
    let prep = prepare(s, None).unwrap();
    let plan = RunPlan { test: 0, factor: 0 };
    let run = prep
        .run_variant(plan, &motion, &prep.default_variant(plan))
        .unwrap();
    assert_eq!(run.controller_mode, "predictive");
    // The prediction was wrong at first: it named the decoy sphere.
    let check = run.prediction.as_ref().expect("a prediction check");
    assert!(
        check
            .samples
            .iter()
            .any(|p| p.meeting_sphere_correct == Some(false)),
        "{check:?}"
    );
    // The tool really was led astray, and then back: it first went toward the decoy, nearer
    // to it than to the real point (at the ready point the two are 0.01 m apart), then turned
    // away from it and ended at the hand-over nearer the real point.
    let spheres = &prep.scenario.workspace.meeting_spheres;
    let (decoy, real) = (spheres[0].center_m, spheres[1].center_m);
    let hand_over_s = run.metrics.hand_over_time_s.expect("a hand-over");
    let d: Vec<(f64, f64, f64)> = run
        .ticks
        .iter()
        .filter(|t| t.t_s <= hand_over_s)
        .map(|t| {
            let p = t.tool_in_world;
            (t.t_s, (p - decoy).norm(), (p - real).norm())
        })
        .collect();
    let (_, decoy_start, _) = d[0];
    let (_, decoy_end, real_end) = *d.last().unwrap();
    let (closest_s, decoy_min, _) =
        d.iter().copied().fold(
            (0.0, f64::INFINITY, 0.0),
            |a, b| if b.1 < a.1 { b } else { a },
        );
    let lead = d
        .iter()
        .map(|x| x.2 - x.1)
        .fold(f64::NEG_INFINITY, f64::max);
    println!(
        "feint: tool to the decoy {decoy_start:.3} m at 0 s, {decoy_min:.3} m at {closest_s:.2} s, \
         {decoy_end:.3} m at the hand-over ({hand_over_s:.2} s; {real_end:.3} m to the real point); \
         at most {lead:.3} m nearer the decoy than the real point"
    );
    assert!(
        decoy_min <= decoy_start - 0.1 && lead >= 0.04,
        "the tool did not move toward the decoy: {decoy_start:.3} → {decoy_min:.3} m, lead {lead:.3} m"
    );
    assert!(
        decoy_end >= decoy_min + 0.03 && real_end < decoy_end,
        "the tool did not turn away from the decoy: closest {decoy_min:.3}, end {decoy_end:.3} m \
         (real point {real_end:.3} m)"
    );
    // 0 violations, every tick judged on the true hand and body and the actual motion.
    assert_eq!(run.violations.total(), 0, "{:?}", run.violations);
    for t in &run.ticks {
        assert!(
            t.distance_m >= HAND_LIMIT_M,
            "true hand {:.3} m at {:.2} s",
            t.distance_m,
            t.t_s
        );
        assert!(t.true_min_body_distance_m >= 0.05, "body at {:.2} s", t.t_s);
        assert!(t.tcp_speed_m_s <= 0.25 * 1.01);
    }
    // It still hands over, at the real point, only later.
    let m = &run.metrics;
    let hand = Point3::from(m.hand_over_hand_m.expect("a hand-over"));
    assert!(prep.scenario.workspace.meeting_spheres[1].contains(&hand));
    println!(
        "feint: wait {:.2} s ({:.2} T), closest true hand {:.3} m",
        m.waiting_time_s.unwrap(),
        m.waiting_time_t.unwrap(),
        m.min_hand_tool_distance_m
    );
}

/// The ready pose is clear of every default reach with the arm standing still: a person
/// standing behind the table edge lifts the hand from below the table top to a meeting point,
/// so the hand and forearm sweep up in front of the meeting spheres, and the tool may not
/// wait where they pass (the earlier ready point (0.50, 0, 0.45) m was 0.03 m from test 1's
/// rising hand; the arm cannot get out of the way of a 0.4 s reach at 0.25 m/s). Judged on
/// the TRUE skeleton of every predictive test at every speed factor, from the first frame to
/// 1 s after the hand stop, with the receiving hand and forearm left out only while the true
/// hand is in a meeting sphere (as the truth-based check does): at least `body_guard_m`
/// from every link, so waiting never needs the robot to move away.
#[test]
fn the_arm_waiting_at_the_ready_pose_is_clear_of_every_default_reach() {
    let mut s = Scenario::default_experiment();
    s.calibrate_sensors = false;
    let prep = prepare(s, None).unwrap();
    let s = &prep.scenario;
    let guard_m = prep.predictive_params.predictive.body_guard_m;
    let model = &prep.model;
    let mut data = model.new_data();
    // The predictive tests start at the ready pose (their q0).
    let ready = &prep.predictive_params.q0_rad;
    handover_robot::forward_kinematics(model, &mut data, ready);
    handover_robot::update_capsules(model, &mut data);
    let tool = Point3::from(data.base_from_tip.translation.vector);
    let ready_point = Point3::from(prep.predictive_params.predictive.ready_point_m);
    assert!((tool - ready_point).norm() < 1e-3, "{tool:?}");
    let mut checked = 0;
    let mut closest = (f64::INFINITY, String::new());
    for test in 0..s.tests.len() {
        if prep.mode_of(test) != ControllerMode::Predictive {
            continue;
        }
        for factor in 0..s.speed_factors.len() {
            let m = prep.motion(RunPlan { test, factor }).unwrap();
            let frames = ((m.hand_stop_time_s + 1.0) * s.rate_hz) as u64;
            for k in 0..frames {
                let truth = m.truth_at(k, s.rate_hz);
                let hand = handover_sim::true_hand(&truth, m.arm).unwrap();
                let in_zone = s
                    .workspace
                    .meeting_spheres
                    .iter()
                    .any(|z| z.contains(&hand));
                let d = handover_sim::true_min_body_distance_m(
                    &data.capsules_in_base,
                    &handover_core::body_capsules(&truth),
                    in_zone.then_some(m.arm),
                );
                if d < closest.0 {
                    closest = (
                        d,
                        format!(
                            "{} x{} at {:.2} s",
                            s.tests[test].name,
                            s.speed_factors[factor],
                            k as f64 / s.rate_hz
                        ),
                    );
                }
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 8 * 5);
    println!(
        "closest true body to the arm at the ready pose: {:.3} m ({})",
        closest.0, closest.1
    );
    assert!(
        closest.0 >= guard_m,
        "the true body comes {:.3} m from the arm at the ready pose ({}; body_guard_m {guard_m} m)",
        closest.0,
        closest.1
    );
}

/// The predictive mode under every fault of the reactive fault matrix
/// (`configs/sweeps/fault_matrix.toml`: blind sensor, outage of both, frozen, outliers,
/// jump, swap bursts, extra noise on both, latency beyond fusion's freshness, calibration
/// error) and one more cell, `blind_a` (sensor A blind: the matrix blinds only B, and A and
/// B see the person from different sides), on four predictive tests (two recorded, two
/// minimum-jerk, all four meeting points) at two speeds over two seeds with the matrix's
/// random offsets: 11 cells × 2 × 4 × 2 = 176 runs, judged by the same truth-based invariants (the true hand never closer than
/// R_H − 20 mm, the true body never within 5 cm, the TCP cap and the joint limits on the
/// actual motion): 0 violations. Holding still and not handing over is allowed; a wrong or
/// confused prediction may cost time only. (A cell with the body lost while the hand is
/// seen cannot be expressed: the fault injector acts on whole frames, all joints at once;
/// the controller's tests cover a missing and a partly tracked body.)
#[test]
fn the_predictive_mode_under_every_fault_of_the_matrix_has_no_truth_based_violation() {
    use handover_sim::{Campaign, CampaignSpec, SeedRange, campaign_summary};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sweeps");
    let path = dir.join("fault_matrix.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut spec = CampaignSpec::from_toml_str(&text, &path.display().to_string()).unwrap();
    // The embedded default experiment (both modes): a scenario file with no tests of its own.
    let tmp =
        std::env::temp_dir().join(format!("handover-predictive-faults-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let scenario = tmp.join("both_modes.toml");
    std::fs::write(&scenario, "name = \"both_modes\"\n").unwrap();
    spec.scenario = scenario.display().to_string();
    spec.seeds = SeedRange { start: 0, count: 2 };
    spec.tests = ["test1", "test4", "mj2", "mj3"]
        .map(|t| format!("{t}{}", handover_sim::PREDICTIVE_SUFFIX))
        .to_vec();
    spec.speed_factors = vec![0.6, 1.0];
    let blind_b = spec
        .cells
        .iter()
        .find(|c| c.name == "blind_b")
        .expect("the matrix has a blind_b cell")
        .clone();
    spec.cells.push(handover_sim::CellSpec {
        name: "blind_a".into(),
        faults: handover_sim::FaultsConfig {
            sensor_a: blind_b.faults.sensor_b.clone(),
            sensor_b: Default::default(),
        },
    });
    let campaign = Campaign::new(spec, Some(&dir)).unwrap();
    std::fs::remove_dir_all(&tmp).ok();
    let prep = campaign.prepared();
    assert!((0..prep.scenario.tests.len()).all(|t| prep.mode_of(t) == ControllerMode::Predictive));
    let rows = campaign.run(None, &|| {}).unwrap();
    let summary = campaign_summary(&rows);
    assert_eq!(summary.cells.len(), 11);
    let cell = |name: &str| {
        summary
            .cells
            .iter()
            .find(|c| c.cell == name)
            .unwrap_or_else(|| panic!("no cell {name}"))
    };
    println!(
        "| cell (predictive) | runs | hand-overs | violations | closest true hand (mm) | closest true body (mm) |"
    );
    for cell in &summary.cells {
        let kind = &cell.cell;
        assert_eq!(cell.runs, 2 * 4 * 2, "{kind}");
        println!(
            "| {} | {} | {} | {} | {:.0} | {:.0} |",
            cell.cell,
            cell.runs,
            cell.hand_overs,
            cell.violations.total,
            cell.min_true_hand_tool_distance_m.unwrap_or(f64::NAN) * 1e3,
            cell.min_true_body_distance_m.unwrap_or(f64::NAN) * 1e3
        );
    }
    for row in rows.iter().filter(|r| r.violations > 0) {
        println!(
            "violation: {} seed {} {} x{}: {} (hand {}, body {}), closest true hand {:.3} m",
            row.cell,
            row.seed,
            row.test,
            row.speed_factor,
            row.violations,
            row.hand_too_close,
            row.body_too_close,
            row.min_true_hand_tool_distance_m
        );
    }
    for cell in &summary.cells {
        let kind = &cell.cell;
        assert_eq!(cell.violations.total, 0, "{kind}: {:?}", cell.violations);
        assert_eq!(cell.runs_with_violations, 0, "{kind}");
        let hand = cell.min_true_hand_tool_distance_m.unwrap();
        assert!(hand >= HAND_LIMIT_M, "{kind}: true hand at {hand} m");
        let body = cell.min_true_body_distance_m.unwrap();
        assert!(body >= 0.05, "{kind}: true body at {body} m");
    }
    // Not vacuous: without faults every run hands over; with every view stale the arm holds
    // still at the ready pose in every run.
    let none = cell("none");
    assert_eq!(none.hand_overs, none.runs);
    let latency = cell("latency_jitter");
    assert_eq!(latency.hand_overs, 0);
    // One sensor blind, either one: still safe; the other sensor alone hands over in some
    // runs (else the cell would not exercise the approach at all).
    for name in ["blind_a", "blind_b"] {
        let c = cell(name);
        assert!(c.hand_overs > 0, "{name}: no hand-over in {} runs", c.runs);
    }
    assert!(latency.max_tcp_speed_m_s.unwrap_or(0.0) < 1e-9);
}
