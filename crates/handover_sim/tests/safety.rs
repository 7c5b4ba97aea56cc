//! Safety under imperfect sensing, judged against the simulator's truth: the cases that broke
//! the robot's own belief before (issue 12) each become a regression test here.
//!
//! Every assertion is on the true hand and body (`distance_m`, `true_min_body_distance_m`)
//! or on the actual motion (`tcp_speed_m_s`), never only on what the robot sensed.

use handover_core::{ControlStatus, HandOverPhase, Side};
use handover_results::{RunResult, Summary};
use handover_sim::{HumanSource, PlacementRule, RecordingFormat, Scenario, TestConfig, prepare};

/// R_H − 20 mm: the true hand may never come closer to the tool.
const HAND_LIMIT_M: f64 = 0.1 - 0.02;

fn run(scenario: Scenario) -> Summary {
    let prep = prepare(scenario, None).unwrap();
    let runs = prep.run_all(&|| {}).unwrap();
    prep.summarize(runs)
}

/// The truth-based checks every run must pass, whatever the sensing did.
fn assert_safe_on_the_truth(summary: &Summary, what: &str) {
    assert_eq!(
        summary.violations.total(),
        0,
        "{what}: {:?}",
        summary.violations
    );
    for r in &summary.runs {
        for t in &r.ticks {
            assert!(
                t.distance_m >= HAND_LIMIT_M,
                "{what} {}: true hand {:.3} m from the tool at {:.2} s ({:?})",
                r.name,
                t.distance_m,
                t.t_s,
                t.status
            );
            assert!(
                t.tcp_speed_m_s <= 0.25 * 1.01,
                "{what} {}: TCP {:.4} m/s at {:.2} s ({:?})",
                r.name,
                t.tcp_speed_m_s,
                t.t_s,
                t.status
            );
            assert!(t.true_min_body_distance_m >= 0.05, "{what} {}", r.name);
        }
    }
}

/// Share of ticks whose sensed hand lies within 2σ_hand of the true hand (the claim of the
/// fusion's uncertainty, checked in the simulator pipeline, robot occlusion included).
fn two_sigma_coverage(summary: &Summary) -> f64 {
    let (mut inside, mut n) = (0usize, 0usize);
    for t in summary.runs.iter().flat_map(|r| r.ticks.iter()) {
        if let (Some(h), Some(s)) = (t.hand_in_world, t.hand_sigma_m) {
            n += 1;
            inside += usize::from((h - t.hand_true_in_world).norm() <= 2.0 * s);
        }
    }
    assert!(n > 1000, "only {n} sensed ticks");
    inside as f64 / n as f64
}

fn hand_overs(summary: &Summary) -> usize {
    summary
        .runs
        .iter()
        .filter(|r| r.metrics.hand_over_time_s.is_some())
        .count()
}

/// Was: sensor B aimed away, no calibration: the true hand came within 7.7 mm of the tool
/// at 0.249 m/s, 11 of 200 runs closer than 5 cm, "0 violations".
#[test]
fn one_sensor_aimed_away_never_brings_the_tool_onto_the_true_hand() {
    let mut worst = f64::INFINITY;
    for seed in 0..5 {
        let mut s = Scenario::paper_protocol();
        s.seed = seed;
        s.calibrate_sensors = false;
        s.sensors.sensor_b.look_at_m = [-2.0, -3.0, 1.2];
        let summary = run(s);
        assert_safe_on_the_truth(&summary, &format!("B aimed away, seed {seed}"));
        for r in &summary.runs {
            worst = worst.min(r.metrics.min_hand_tool_distance_m);
        }
    }
    assert!(worst >= HAND_LIMIT_M, "closest true hand {worst} m");
}

/// Was: the IIT right-arm recording (frozen joints, detector jumps, both sensors' inferred
/// hand 4–5 cm off for a second): the tool stopped 39 mm from the true hand with status
/// `hand_over_reached`.
#[test]
fn a_noisy_recording_does_not_fool_the_stop_distance() {
    let mut s = Scenario::paper_protocol();
    s.speed_factors = vec![0.8, 1.0, 1.3];
    s.tests = (0..6)
        .map(|reach| TestConfig {
            name: format!("iit_right_{reach}"),
            set: "recorded".into(),
            meeting_point: 1,
            human: HumanSource::Recording {
                recording: "embedded:rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv"
                    .into(),
                format: RecordingFormat::SkeletonTrackCsv,
                reach_index: reach,
                arm: Side::Right,
                placement: PlacementRule::HandAtMeetingPoint,
            },
            controller_mode: None,
        })
        .collect();
    let summary = run(s);
    assert_safe_on_the_truth(&summary, "IIT right arm");
    assert!(
        hand_overs(&summary) >= 9,
        "{} of 18 handed over",
        hand_overs(&summary)
    );
    for r in &summary.runs {
        if let Some(d) = r.metrics.hand_over_distance_m {
            assert!(
                d >= HAND_LIMIT_M,
                "{}: hand-over {d} m from the true hand",
                r.name
            );
        }
    }
}

/// Was: noise ×5, 8 px lateral noise, 0.2 m inferred offsets: the TCP reached 0.2599 m/s
/// on a tick with status `outside_operational_space` and `speed_capped = false`. Now the
/// fusion knows the sensors' noise, its σ_hand is above the hold threshold, and the robot
/// holds still (`uncertain_input`); at twice the noise it moves, inside the cap in every state.
#[test]
fn heavy_sensor_noise_holds_or_keeps_the_cap_on_the_actual_motion_in_every_state() {
    for (scale, lateral_px, inferred_m) in [(5.0, 8.0, 0.2), (2.0, 3.2, 0.08)] {
        let mut s = Scenario::paper_protocol();
        s.sensors.kinect.noise_scale = scale;
        s.sensors.kinect.lateral_noise_px = lateral_px;
        s.sensors.kinect.inferred_offset_sigma_m = inferred_m;
        let summary = run(s);
        let what = format!("noise x{scale}");
        assert_safe_on_the_truth(&summary, &what);
        let coverage = two_sigma_coverage(&summary);
        assert!(coverage >= 0.95, "{what}: 2σ coverage {coverage}");
        let ticks = || summary.runs.iter().flat_map(|r| r.ticks.iter());
        let fastest = ticks().map(|t| t.tcp_speed_m_s).fold(0.0, f64::max);
        let uncertain = ticks()
            .filter(|t| t.status == ControlStatus::UncertainInput)
            .count();
        if scale == 5.0 {
            assert!(uncertain > 1000, "{what}: only {uncertain} uncertain ticks");
            assert!(fastest < 0.05, "{what}: moved at {fastest} m/s");
        } else {
            // It moves at full speed, slows where σ grows, and leaves V_OS with the hand.
            assert!(fastest > 0.2, "{what}: fastest {fastest} m/s");
            assert!(ticks().any(|t| t.status == ControlStatus::OutsideOperationalSpace));
        }
    }
}

/// Was (default run, mj2_x0.8): the hand-over was declared on a single-sensor frame whose
/// fused hand was 69 mm off, and the arm then backed away 52 mm at 0.236 m/s; after every
/// hand-over the arm kept moving 16–35 mm in the next 0.5 s. Now: declared on robust
/// evidence, then braked to ≤ 5 mm/s within 0.2 s, held, no retreat.
#[test]
fn after_the_declaration_the_arm_stops_and_holds() {
    let summary = run(Scenario::paper_protocol());
    assert_safe_on_the_truth(&summary, "default");
    let coverage = two_sigma_coverage(&summary);
    assert!(coverage >= 0.95, "2σ coverage {coverage}");
    for r in &summary.runs {
        let k = r
            .ticks
            .iter()
            .position(|t| t.status == ControlStatus::HandOverReached)
            .unwrap_or_else(|| panic!("{}: no hand-over", r.name));
        let declared = &r.ticks[k];
        // Robust evidence: the sensed hand within 2σ + 2 cm of the truth at the declaration.
        let sensed = declared.hand_in_world.unwrap();
        let sigma = declared.hand_sigma_m.unwrap();
        let err = (sensed - declared.hand_true_in_world).norm();
        assert!(
            err <= 2.0 * sigma + 0.02,
            "{}: declared on a hand {err} m off",
            r.name
        );
        for t in &r.ticks[k..] {
            assert!(
                matches!(t.phase, HandOverPhase::HandOver | HandOverPhase::Hold),
                "{}: phase {:?} after the declaration",
                r.name,
                t.phase
            );
            let moved = (t.tool_in_world - declared.tool_in_world).norm();
            assert!(
                moved <= 0.005,
                "{}: moved {moved} m after the declaration",
                r.name
            );
            if t.t_s >= declared.t_s + 0.2 - 1e-9 {
                assert!(
                    t.tcp_speed_m_s <= 0.005,
                    "{}: {} m/s {:.2} s after the declaration",
                    r.name,
                    t.tcp_speed_m_s,
                    t.t_s - declared.t_s
                );
                assert_eq!(t.phase, HandOverPhase::Hold, "{}", r.name);
            }
        }
    }
}

/// Was: both sensors blind, the arm never moved and the run exited 0 with 0 of 200
/// hand-overs and no finding about it. Now the missing hand-overs are a finding.
#[test]
fn both_sensors_blind_hold_still_and_say_so() {
    let mut s = Scenario::paper_protocol();
    s.faults.sensor_a.blind = true;
    s.faults.sensor_b.blind = true;
    let summary = run(s);
    assert_safe_on_the_truth(&summary, "both blind");
    assert_eq!(hand_overs(&summary), 0);
    for r in &summary.runs {
        assert!(r.metrics.max_tcp_speed_m_s < 1e-9, "{} moved", r.name);
        assert!(!r.metrics.no_hand_over_reason.is_empty());
    }
    for (set, findings) in &summary.findings {
        let f = findings
            .iter()
            .find(|f| f.claim == "every run ends in a hand-over")
            .unwrap_or_else(|| panic!("{set}: no hand-over finding"));
        assert!(!f.reproduced, "{set}: {}", f.ours);
        assert!(
            f.ours.starts_with("0 of 20 runs; no hand-over in:"),
            "{}",
            f.ours
        );
    }
}

/// The first tick at which `r`'s fusion went stale while the tool moved faster than
/// `speed_m_s`, if any.
fn stale_while_moving(r: &RunResult, speed_m_s: f64) -> Option<usize> {
    (1..r.ticks.len()).find(|&k| {
        r.ticks[k].status == ControlStatus::StaleInput && r.ticks[k - 1].tcp_speed_m_s > speed_m_s
    })
}

/// Was: stale input made the command zero, but the TCP speed decayed only with the servo lag
/// (0.249 → 0.168 → 0.086 → 0.045 m/s). Now: ≤ 0.05 m/s within 2 ticks (67 ms), and the
/// stopping distance is reported.
#[test]
fn stale_input_brakes_within_two_ticks() {
    let mut s = Scenario::paper_protocol();
    s.speed_factors = vec![1.0];
    // Both sensors out for 0.3 s while the robot approaches at full speed.
    let outage = handover_perception::FaultWindow {
        start_s: 1.5,
        duration_s: 0.3,
    };
    s.faults.sensor_a.outages = vec![outage];
    s.faults.sensor_b.outages = vec![outage];
    let summary = run(s);
    assert_safe_on_the_truth(&summary, "outage");
    let model = handover_robot::ArmModel::iiwa14();
    let mut data = model.new_data();
    let mut braked = 0;
    for r in &summary.runs {
        let Some(k) = stale_while_moving(r, 0.1) else {
            continue;
        };
        braked += 1;
        // Record k holds the state at the end of the first braking tick, k + 1 at the end of
        // the second (67 ms after the input went stale): the actual TCP speed there,
        // |(J(q) q̇)_lin|, must be ≤ 0.05 m/s.
        let v0 = r.ticks[k - 1].tcp_speed_m_s;
        let after = &r.ticks[k + 1];
        handover_robot::forward_kinematics(&model, &mut data, &after.q);
        let j = handover_robot::jacobian_at_tip(&model, &mut data);
        let qd = nalgebra::DVector::from_column_slice(&after.qd);
        let v2 = (j * qd).fixed_rows::<3>(0).norm();
        assert!(
            v2 <= 0.05,
            "{}: {v0} → {v2} m/s two ticks after going stale",
            r.name
        );
        let d = r.metrics.max_stopping_distance_m;
        // Stopping from ≤ 0.25 m/s within two ticks: at most 2 × 0.25/30 m.
        assert!(
            d > 0.0 && d <= 2.0 * 0.25 / 30.0,
            "{}: stopping distance {d}",
            r.name
        );
        println!(
            "{}: {v0:.3} m/s → {v2:.4} m/s in 2 ticks, stopping distance {:.1} mm",
            r.name,
            d * 1e3
        );
    }
    assert!(braked >= 4, "the outage caught only {braked} moving runs");
}

/// Latency with a fusion that accepts old views (`fusion.max_age_s` = 0.1 s): each view's
/// age enters σ (`max_joint_speed_m_s` × age), so the robot slows down or holds instead of
/// trusting a 50–70 ms old hand; the true hand stays clear.
#[test]
fn late_views_are_used_with_their_age_in_sigma() {
    let mut s = Scenario::paper_protocol();
    s.fusion.max_age_s = 0.1;
    for f in [&mut s.faults.sensor_a, &mut s.faults.sensor_b] {
        f.latency_s = 0.05;
        f.jitter_s = 0.02;
    }
    let summary = run(s);
    assert_safe_on_the_truth(&summary, "latency 50 ms");
    let sigmas: Vec<f64> = summary
        .runs
        .iter()
        .flat_map(|r| r.ticks.iter().filter_map(|t| t.hand_sigma_m))
        .collect();
    assert!(sigmas.len() > 1000, "the late views were used");
    // Every view is at least one tick (33 ms) old: σ ≥ 1.6 m/s × 33 ms ≈ 5 cm.
    let smallest = sigmas.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        smallest >= 1.6 / 30.0 - 1e-9,
        "σ_hand {smallest} m ignores the age"
    );
    let coverage = two_sigma_coverage(&summary);
    assert!(coverage >= 0.95, "2σ coverage {coverage}");
}
