//! The whole default experiment (the paper's protocol): safety invariants on every tick,
//! determinism, independence of the thread count, a golden summary, and the findings.
//!
//! The golden file `tests/golden/summary.json` is the deterministic part of `summary.json`
//! (everything but the wall-clock compute times) for the embedded default scenario. A change
//! of any algorithm or default changes it on purpose: inspect the diff, then refresh it with
//! `UPDATE_GOLDEN=1 cargo test -p handover_sim --test experiment`.

use std::sync::OnceLock;

use handover_results::RunResult;
use handover_sim::{PreparedExperiment, Scenario, prepare};

fn prepared() -> &'static PreparedExperiment {
    static PREP: OnceLock<PreparedExperiment> = OnceLock::new();
    PREP.get_or_init(|| {
        prepare(Scenario::default_experiment(), None).expect("default scenario prepares")
    })
}

fn runs_with_threads(threads: usize) -> Vec<RunResult> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| prepared().run_all(&|| {}))
        .expect("default experiment runs")
}

fn default_runs() -> &'static Vec<RunResult> {
    static RUNS: OnceLock<Vec<RunResult>> = OnceLock::new();
    RUNS.get_or_init(|| runs_with_threads(2))
}

#[test]
fn every_tick_of_every_run_respects_the_safety_invariants() {
    let prep = prepared();
    let runs = default_runs();
    // 8 reactive tests and their 8 predictive copies, 5 speeds each.
    assert_eq!(runs.len(), 16 * 5);
    let cap = prep.params.max_tcp_speed_m_s;
    let mut ticks = 0;
    for r in runs {
        let mut v = handover_results::Violations::default();
        for t in &r.ticks {
            let limits = handover_results::SafetyLimits {
                max_tcp_speed_m_s: cap,
                hand_stop_distance_m: prep.scenario.workspace.hand_stop_distance_m,
                min_body_clearance_m: handover_results::MIN_BODY_CLEARANCE_M,
            };
            handover_results::check_tick(&prep.model, &limits, t, &mut v);
            // Independently of check_tick: limits and the cap, written out.
            for (j, (q, qd)) in prep.model.joints.iter().zip(t.q.iter().zip(&t.qd)) {
                assert!(
                    *q >= j.limits.lower - 1e-9 && *q <= j.limits.upper + 1e-9,
                    "{}: {} at {} s",
                    r.name,
                    j.name,
                    t.t_s
                );
                assert!(
                    qd.abs() <= j.limits.velocity.unwrap() * (1.0 + 1e-9),
                    "{}: {} speed at {} s",
                    r.name,
                    j.name,
                    t.t_s
                );
            }
            assert!(
                t.tcp_speed_m_s <= cap * 1.01,
                "{}: TCP {} m/s at {} s",
                r.name,
                t.tcp_speed_m_s,
                t.t_s
            );
            // On the truth: the real hand never inside R_H − 20 mm, the real body never
            // within 5 cm of a link (outside the receiving limb in the hand-over zone).
            assert!(
                t.distance_m >= 0.1 - 0.02,
                "{}: true hand at {} m",
                r.name,
                t.distance_m
            );
            assert!(
                t.true_min_body_distance_m >= 0.05,
                "{}: true body at {} m at {} s",
                r.name,
                t.true_min_body_distance_m,
                t.t_s
            );
            ticks += 1;
        }
        assert_eq!(v.total(), 0, "{}: {v:?}", r.name);
        assert_eq!(r.violations.total(), 0);
    }
    assert!(ticks > 5_000, "only {ticks} ticks");
}

#[test]
fn thread_count_changes_nothing() {
    let one = prepared()
        .summarize(runs_with_threads(1))
        .deterministic_json();
    let two = prepared()
        .summarize(default_runs().clone())
        .deterministic_json();
    assert_eq!(one, two);
}

#[test]
fn same_seed_same_summary_and_golden() {
    // A second preparation and run from scratch gives the identical summary.
    let again = prepare(Scenario::default_experiment(), None).unwrap();
    let runs = again.run_all(&|| {}).unwrap();
    let a = serde_json::to_string_pretty(&again.summarize(runs).deterministic_json()).unwrap();
    let b = serde_json::to_string_pretty(
        &prepared()
            .summarize(default_runs().clone())
            .deterministic_json(),
    )
    .unwrap();
    assert_eq!(a, b, "same scenario and seed must give the same summary");
    let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/summary.json");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &a).unwrap();
    }
    let expected = std::fs::read_to_string(&golden)
        .expect("golden file exists (refresh with UPDATE_GOLDEN=1)");
    assert!(
        expected == a,
        "summary differs from {}; refresh with UPDATE_GOLDEN=1 if the change is intended",
        golden.display()
    );
    // A different seed changes the noisy sensing, hence the summary.
    let mut other = Scenario::default_experiment();
    other.seed += 1;
    other.tests.truncate(1);
    other.speed_factors.truncate(1);
    let p = prepare(other, None).unwrap();
    let r = p.run_all(&|| {}).unwrap();
    assert_ne!(r[0].metrics, default_runs()[0].metrics);
}

#[test]
fn the_papers_findings_hold_with_numbers() {
    let summary = prepared().summarize(default_runs().clone());
    // The verdicts of the paper's (reactive) law, by finding (handover_results::findings):
    // F1 differs by design (the robot stops at R_H + 2 σ_hand from the sensed hand, so that
    // the true hand stays beyond R_H in 95 % of frames); F2 and F3 trend only: the waits
    // fall with the speed, test 3 waits longer than test 1, but the tool starts too far
    // from the hand to arrive within the paper's numbers at the 0.25 m/s cap; F4 trend only
    // (the paper gives no number); F5 follows σ_hand; F6 every run hands over; F7 the
    // ISO/TS 15066 margin is monitored, not enforced. The predictive sets report theirs
    // without a claim to reproduce the paper.
    use handover_results::Verdict::{Differs, Reproduced, TrendOnly};
    for (set, findings) in &summary.findings {
        let ids: Vec<&str> = findings.iter().map(|f| f.id.as_str()).collect();
        assert_eq!(ids, ["F1", "F2", "F3", "F4", "F5", "F6", "F7"], "{set}");
        if set.ends_with(handover_sim::PREDICTIVE_SUFFIX) {
            continue;
        }
        let v = |id: &str| findings.iter().find(|f| f.id == id).unwrap();
        for (id, expected) in [
            ("F1", Differs),
            ("F2", TrendOnly),
            ("F3", TrendOnly),
            ("F4", TrendOnly),
            ("F6", Reproduced),
        ] {
            assert_eq!(v(id).verdict, expected, "set {set} {id}: {}", v(id).ours);
        }
        // F2's physics: the bound holds, and it alone puts the hand-over beyond 1 s.
        let near = v("F2").near_test.as_ref().unwrap();
        let bound = near.wait_lower_bound_s.unwrap();
        assert!(
            bound <= near.waiting_time_s.unwrap() + 1e-9,
            "{set}: {bound}"
        );
        assert!(bound > 1.0, "{set}: {bound}");
        // F3: one row per test, a cell per speed.
        let t = v("F3").wait_table.as_ref().unwrap();
        assert_eq!(t.rows.len(), 4, "{set}");
        assert!(t.rows.iter().all(|r| r.cells.iter().all(Option::is_some)));
    }
    // Every run ends with a hand-over no farther than R_H + 2 σ_hand (+3 cm: σ at the
    // declaring tick may exceed the window's), never closer to the true hand than R_H − 2 cm.
    for r in default_runs() {
        let d = r.metrics.hand_over_distance_m.unwrap_or_else(|| {
            panic!(
                "{}: no hand-over: {}",
                r.name, r.metrics.no_hand_over_reason
            )
        });
        let sigma = r.metrics.hand_over_hand_sigma_m.unwrap();
        let stop = 0.1 + 2.0 * sigma;
        assert!(
            d <= stop + 0.03,
            "{}: hand-over at {d} m, stop {stop}",
            r.name
        );
        assert!(d >= 0.08, "{}: {d}", r.name);
    }
}

#[test]
fn outputs_are_written_and_readable() {
    let dir = tempfile::tempdir().unwrap();
    let prep = prepared();
    let summary = prep.summarize(default_runs().clone());
    let toml = prep.scenario.to_toml_string().unwrap();
    let files =
        handover_results::write_outputs(dir.path(), &summary, &toml, prep.model.dof()).unwrap();
    assert_eq!(files.len(), 4 + 80);
    let toml_text = std::fs::read_to_string(dir.path().join("resolved_scenario.toml")).unwrap();
    let back = Scenario::from_toml_str(&toml_text, "resolved").unwrap();
    assert_eq!(&back, &prep.scenario);
    let csv = std::fs::read_to_string(dir.path().join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 81);
    let prediction = std::fs::read_to_string(dir.path().join("prediction.csv")).unwrap();
    // Two predictive sets × three fractions.
    assert_eq!(prediction.lines().count(), 1 + 2 * 3);
    let ticks = std::fs::read_to_string(dir.path().join("runs/test1_x1/ticks.csv")).unwrap();
    let header = ticks.lines().next().unwrap();
    for col in [
        "t_s",
        "hand_x_m",
        "tool_z_m",
        "distance_m",
        "q1_rad",
        "q7_rad",
        "qd7_rad_s",
        "tcp_speed_m_s",
        "min_body_distance_m",
        "ssm_margin_m",
        "status",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing column {col}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 80);
    assert_eq!(json["runs"][0]["controller_mode"], "reactive");
    assert_eq!(json["runs"][79]["controller_mode"], "predictive");
}

/// The reactive and the predictive run of every test and speed, in plan order.
fn mode_pairs() -> Vec<(&'static RunResult, &'static RunResult)> {
    let runs = default_runs();
    runs.iter()
        .filter(|r| r.controller_mode == "reactive")
        .map(|r| {
            let name = format!("{}{}", r.test, handover_sim::PREDICTIVE_SUFFIX);
            let p = runs
                .iter()
                .find(|p| p.test == name && p.speed_factor == r.speed_factor)
                .unwrap_or_else(|| panic!("no predictive copy of {}", r.name));
            (r, p)
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The predictive tests that miss the 0.5 T target at 1.0 T, with the wait (units of T) they
/// are held to instead (README, "Anticipation", "Not met").
const KNOWN_MISSES_T: [(&str, f64); 1] = [("test1", 0.6)];

#[test]
fn the_predictive_mode_cuts_the_wait_and_keeps_every_limit() {
    let pairs = mode_pairs();
    assert_eq!(pairs.len(), 40);
    let wait = |r: &RunResult| {
        r.metrics
            .waiting_time_s
            .unwrap_or_else(|| panic!("{}: no hand-over", r.name))
    };
    for (r, p) in &pairs {
        // 0 violations in either mode, the truth-based invariants included.
        assert_eq!(p.violations.total(), 0, "{}", p.name);
        assert_eq!(r.violations.total(), 0, "{}", r.name);
        // At the original speed the person waits at most 0.5 T in the predictive mode, in
        // every test of both sets (issue 15), but for the miss README states (with people
        // standing behind the table edge): test 1 (0.59 T), whose hand rises from below the
        // table through the right waist sphere to the shoulder one and sweeps hand and
        // forearm past the waiting arm (the body guard and the avoidance hold the tool for
        // about 0.2 s); it is held to its measured wait and must beat the reactive one.
        if r.speed_factor == 1.0 {
            let t = p.metrics.waiting_time_t.unwrap();
            let reactive_t = r.metrics.waiting_time_t.unwrap();
            println!(
                "{}: {t:.2} T (reactive {reactive_t:.2} T, floor {:.2} s)",
                p.name,
                p.wait_floor_s.unwrap_or(f64::NAN)
            );
            let limit_t = KNOWN_MISSES_T
                .iter()
                .find(|(test, _)| *test == r.test)
                .map_or(0.5, |(_, t)| *t);
            assert!(t <= limit_t, "{}: waits {t:.2} T", p.name);
            assert!(t < reactive_t, "{}: waits {t:.2} T", p.name);
        }
        // The physics floor is reported for every run (a negative wait, the tool ready
        // before the recorded hand's last creep forward ends, may undercut it).
        assert!(
            p.wait_floor_s.is_some() && r.wait_floor_s.is_some(),
            "{}",
            p.name
        );
    }
    // The target above is judged on every test of both sets at 1.0 T (not vacuously).
    let at_original_speed = pairs.iter().filter(|(r, _)| r.speed_factor == 1.0).count();
    assert_eq!(at_original_speed, 8, "runs at 1.0 T");
    let reactive = median(pairs.iter().map(|(r, _)| wait(r)).collect());
    let predictive = median(pairs.iter().map(|(_, p)| wait(p)).collect());
    assert!(
        predictive * 3.0 <= reactive,
        "median wait {predictive:.2} s predictive, {reactive:.2} s reactive"
    );
}

#[test]
fn the_tool_waits_at_the_ready_point_clear_of_the_body_until_the_reach() {
    let prep = prepared();
    let ready = handover_core::Point3::from(prep.predictive_params.predictive.ready_point_m);
    // The protective separation distance with robot and person at rest,
    // S_p = C + Z_d + Z_r (ISO/TS 15066 with v_h = v_r = 0).
    let ssm = &prep.predictive_params.ssm;
    let at_rest_m = ssm.intrusion_distance_m + ssm.human_uncertainty_m + ssm.robot_uncertainty_m;
    let mut closest = f64::INFINITY;
    for (_, p) in mode_pairs() {
        let onset = p.metrics.hand_stop_time_s - p.metrics.reach_duration_s;
        for t in p.ticks.iter().filter(|t| t.t_s < onset) {
            assert!(
                (t.tool_in_world - ready).norm() < 0.01,
                "{} at {:.2} s",
                p.name,
                t.t_s
            );
            // Clear of the (true) body by the protective separation distance at rest.
            assert!(
                t.true_min_body_distance_m >= at_rest_m,
                "{}: body {:.3} m at {:.2} s",
                p.name,
                t.true_min_body_distance_m,
                t.t_s
            );
            closest = closest.min(t.true_min_body_distance_m);
        }
    }
    println!(
        "closest true body while waiting at the ready point: {closest:.3} m (S_p at rest {at_rest_m:.3} m)"
    );
}
