//! The findings' verdicts against the paper's numbers on hand-made runs: the verdict
//! boundaries, a run that waits 16 T, F2 and its physics bound, the test × speed table and
//! what makes its trend, the separation margin, and the JSON shape.

use handover_core::{ControlStatus, Sphere};
use handover_results::test_support::tick_at;
use handover_results::*;

/// A run of test `index` at `speed`: the tool approaches the hand at (0.6, 0, 0.5) from
/// x = 0 at 0.2 m/s from t = 0 and hands over at 0.1 m from it (t = 2.5 s); the hand stops
/// at 1 s.
fn run(index: usize, speed: f64) -> RunResult {
    let mut ticks = Vec::new();
    for k in 0..100u64 {
        let x = (k as f64 * 0.2 / 30.0).min(0.5);
        let mut t = tick_at(k, x);
        t.tcp_speed_m_s = if k == 0 { 0.0 } else { 0.2 };
        if (x - 0.5).abs() < 1e-9 {
            t.status = ControlStatus::HandOverReached;
            t.tcp_speed_m_s = if (0.5 - (k - 1) as f64 * 0.2 / 30.0).abs() < 1e-9 {
                0.0
            } else {
                0.2
            };
        }
        ticks.push(t);
    }
    let ctx = MetricsContext {
        operational_sphere: Sphere::new([0.0, 0.0, 0.36], 0.82),
        meeting_sphere: Sphere::new([0.6, 0.0, 0.5], 0.2),
        reach_duration_s: 0.8 * speed,
        hand_stop_time_s: 1.0,
        joint_speed_limits: vec![Some(1.0); 7],
        dt_s: 1.0 / 30.0,
    };
    let metrics = compute_metrics(&ticks, &ctx);
    RunResult {
        name: format!("test{index}_x{speed}"),
        test: format!("test{index}"),
        test_index: index,
        set: "recorded".into(),
        meeting_point: index - 1,
        meeting_point_m: [0.6, 0.0, 0.5],
        speed_factor: speed,
        source: "hand-made".into(),
        metrics,
        compute_time_us: StageTimings::default(),
        violations: Violations::default(),
        controller_mode: "reactive".into(),
        wait_floor_s: Some(0.5),
        prediction: None,
        warnings: Vec::new(),
        ticks,
        sensor_views: vec![],
    }
}

/// `run` with its waits set: `wait_t` in units of T (the seconds follow from T).
fn with_wait(mut r: RunResult, wait_t: f64) -> RunResult {
    r.metrics.waiting_time_t = Some(wait_t);
    r.metrics.waiting_time_s = Some(wait_t * r.metrics.reach_duration_s);
    r
}

fn find<'a>(fs: &'a [Finding], id: &str) -> &'a Finding {
    fs.iter()
        .find(|f| f.id == id)
        .unwrap_or_else(|| panic!("no {id}"))
}

const SPEEDS: [f64; 3] = [0.6, 1.0, 1.6];

/// Tests 1 and 3 at the three speeds with the given waits (in T) per test.
fn set(waits: [[f64; 3]; 2]) -> Vec<RunResult> {
    let mut runs = Vec::new();
    for (i, index) in [1usize, 3].into_iter().enumerate() {
        for (k, s) in SPEEDS.into_iter().enumerate() {
            runs.push(with_wait(run(index, s), waits[i][k]));
        }
    }
    runs
}

#[test]
fn the_paper_range_is_inclusive_and_a_trend_contains_nothing() {
    let r = PaperRange::new(Some(2.5), Some(4.0), "T", "> 2.5 T");
    assert!(r.contains(2.5) && r.contains(4.0) && r.contains(3.0));
    assert!(!r.contains(2.5 - 1e-9) && !r.contains(4.0 + 1e-9));
    assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY));
    let below = PaperRange::new(None, Some(1.0), "s", "< 1 s");
    assert!(below.contains(-3.0) && below.contains(1.0) && !below.contains(1.000_001));
    let trend = PaperRange::trend("mm", "very close");
    assert!(!trend.is_numeric() && !trend.contains(0.0));
    assert_eq!(
        PaperRange::around(1.7, PAPER_READING_TOLERANCE_T, "T", ""),
        PaperRange::new(Some(1.5), Some(1.9), "T", "")
    );
    assert_eq!(Verdict::of(true, true), Verdict::Reproduced);
    assert_eq!(Verdict::of(true, false), Verdict::TrendOnly);
    assert_eq!(Verdict::of(false, true), Verdict::Differs);
    assert_eq!(Verdict::of(false, false), Verdict::Differs);
}

#[test]
fn waits_inside_the_papers_numbers_are_reproduced_and_16_t_is_not() {
    // Inside every cell the paper gives a number for: test 1 at 0.6 T in [2.5, 4] T, test 3
    // at 0.6 T in [3.8, 4] T and at 1.6 T in [1.5, 1.9] T. Test 1 at 1.6 T compares the
    // V_MP entry gap, which `run` makes (tool − hand) / T: set it to 0 below.
    let mut runs = set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.8]]);
    for r in &mut runs {
        if r.test_index == 1 && r.speed_factor == 1.6 {
            r.metrics.hand_enters_mp_time_s = r.metrics.tool_enters_mp_time_s;
        }
    }
    let fs = findings(&runs, "recorded", 0.1);
    let f3 = find(&fs, "F3");
    assert_eq!(f3.verdict, Verdict::Reproduced, "{}", f3.ours);
    assert!(f3.reproduced);

    // 16 T everywhere: no trend, not reproduced (it was, when only the direction counted).
    let fs = findings(&set([[16.0; 3]; 2]), "recorded", 0.1);
    let f3 = find(&fs, "F3");
    assert_eq!(f3.verdict, Verdict::Differs, "{}", f3.ours);
    assert!(!f3.reproduced);
    // Decreasing from 18 to 14 T: the direction holds, the numbers do not.
    let fs = findings(&set([[18.0, 16.0, 14.0]; 2]), "recorded", 0.1);
    let f3 = find(&fs, "F3");
    assert_eq!(f3.verdict, Verdict::TrendOnly, "{}", f3.ours);
    assert!(!f3.reproduced);
    // One cell just outside its range (test 3 at 1.6 T: 1.9 + 0.01 T): trend only.
    let fs = findings(&set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.91]]), "recorded", 0.1);
    assert_eq!(find(&fs, "F3").verdict, Verdict::TrendOnly);
    // Increasing in one test: differs.
    let fs = findings(&set([[3.0, 2.0, 0.5], [1.0, 2.5, 3.0]]), "recorded", 0.1);
    assert_eq!(find(&fs, "F3").verdict, Verdict::Differs);
}

#[test]
fn a_test_the_paper_gives_no_cell_for_waiting_16_t_is_not_reproduced() {
    // Tests 1 and 3 inside every cell the paper gives a number for (as above), and test 2,
    // which the paper gives no cell for, decreasing from 16 to 14 T: the trend holds, but
    // 16 T is four times the paper's worst wait (4 T), so not reproduced.
    let mut runs = set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.8]]);
    for r in &mut runs {
        if r.test_index == 1 && r.speed_factor == 1.6 {
            r.metrics.hand_enters_mp_time_s = r.metrics.tool_enters_mp_time_s;
        }
    }
    let inside = find(&findings(&runs, "recorded", 0.1), "F3").clone();
    assert_eq!(inside.verdict, Verdict::Reproduced, "{}", inside.ours);
    for (s, w) in SPEEDS.into_iter().zip([16.0, 15.0, 14.0]) {
        runs.push(with_wait(run(2, s), w));
    }
    let fs = findings(&runs, "recorded", 0.1);
    let f3 = find(&fs, "F3");
    assert_eq!(f3.verdict, Verdict::TrendOnly, "{}", f3.ours);
    assert!(!f3.reproduced);
    assert!(
        f3.ours
            .contains("3 of 9 cells outside the paper's range of waits [0, 4 T]"),
        "{}",
        f3.ours
    );
    assert!(f3.ours.contains("test2 at 0.6 T: 16.00 T"), "{}", f3.ours);
    // On the bound (4 T) is inside; just above it is not.
    runs.retain(|r| r.test_index != 2);
    for (s, w) in SPEEDS.into_iter().zip([PAPER_WORST_WAIT_T, 3.0, 2.0]) {
        runs.push(with_wait(run(2, s), w));
    }
    let f3 = find(&findings(&runs, "recorded", 0.1), "F3").clone();
    assert_eq!(f3.verdict, Verdict::Reproduced, "{}", f3.ours);
    let last = runs.len() - 3;
    runs[last] = with_wait(run(2, 0.6), PAPER_WORST_WAIT_T + 1e-9);
    let f3 = find(&findings(&runs, "recorded", 0.1), "F3").clone();
    assert_eq!(f3.verdict, Verdict::TrendOnly, "{}", f3.ours);
}

#[test]
fn the_wait_table_has_a_row_per_test_and_a_cell_per_speed() {
    let mut runs = set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.8]]);
    // Test 3 not run at 1.0 T; a test the paper gives no number for (test 2) at two speeds.
    runs.retain(|r| !(r.test_index == 3 && r.speed_factor == 1.0));
    runs.push(with_wait(run(2, 0.6), 2.0));
    runs.push(with_wait(run(2, 1.6), 1.0));
    let fs = findings(&runs, "recorded", 0.1);
    let t = find(&fs, "F3").wait_table.as_ref().unwrap();
    assert_eq!(t.speed_factors, SPEEDS.to_vec());
    assert_eq!(t.rows.len(), 3);
    assert!(t.rows.iter().all(|r| r.cells.len() == 3));
    let row = |name: &str| t.rows.iter().find(|r| r.test == name).unwrap();
    assert!(row("test3").cells[1].is_none());
    assert!(row("test2").cells[1].is_none());
    // The paper's cells: tests 1 and 3 at 0.6 and 1.6 T only.
    for r in &t.rows {
        for (k, c) in r.cells.iter().enumerate() {
            let has = c.as_ref().is_some_and(|c| c.paper.is_some());
            let expected = (r.paper_test == 1 || r.paper_test == 3) && k != 1;
            assert_eq!(has, expected, "{} at {}", r.test, t.speed_factors[k]);
        }
    }
    let c = row("test1").cells[2]
        .as_ref()
        .unwrap()
        .paper
        .as_ref()
        .unwrap();
    assert_eq!(c.quantity, "mp_entry_gap_t");
    assert_eq!(c.range.unit, "T");
    // What makes the trend, by its closed form: test 2 waits 2 T of 0.48 s and 1 T of
    // 1.28 s, i.e. 0.96 s → 1.28 s; ln(2/1) = ln(0.96/1.28) + ln(1.28/0.48).
    let tr = row("test2").trend.as_ref().unwrap();
    assert!((tr.waiting_time_s[0] - 0.96).abs() < 1e-12);
    assert!((tr.waiting_time_s[1] - 1.28).abs() < 1e-12);
    let share = tr.normalisation_share.unwrap();
    let expected = (1.28f64 / 0.48).ln() / 2f64.ln();
    assert!((share - expected).abs() < 1e-12, "{share} vs {expected}");
    assert!(
        share > 1.0,
        "the seconds grow, so T makes more than all of it"
    );
    assert!(row("test2").strictly_decreasing);
    assert!(
        find(&fs, "F3")
            .ours
            .contains("the normalisation by T makes most of it"),
        "{}",
        find(&fs, "F3").ours
    );
    // Waits that fall 10-fold in units of T while T grows 1.6 / 0.6: the seconds make most
    // of the trend, ln(8/3) / ln(10) = 43 % from T.
    let fs = findings(&set([[10.0, 5.0, 1.0]; 2]), "recorded", 0.1);
    let f3 = find(&fs, "F3");
    let share = f3.wait_table.as_ref().unwrap().rows[0]
        .trend
        .as_ref()
        .unwrap()
        .normalisation_share
        .unwrap();
    assert!((share - (8.0f64 / 3.0).ln() / 10f64.ln()).abs() < 1e-12);
    assert!(f3.ours.contains("makes 43 % of"), "{}", f3.ours);
    assert!(!f3.ours.contains("43–43"), "{}", f3.ours);
}

#[test]
fn waits_in_seconds_that_grow_are_not_said_to_change_little() {
    // Waits falling 2-fold in units of T while T grows 1.6 / 0.6 = 2.67-fold: the waits in
    // seconds grow (0.96 → 1.28 s of 0.48 → 1.28 s), the share is ln(8/3) / ln(2) = 142 %.
    let fs = findings(&set([[2.0, 1.5, 1.0]; 2]), "recorded", 0.1);
    let f3 = find(&fs, "F3");
    let share = f3.wait_table.as_ref().unwrap().rows[0]
        .trend
        .as_ref()
        .unwrap()
        .normalisation_share
        .unwrap();
    assert!((share - (8.0f64 / 3.0).ln() / 2f64.ln()).abs() < 1e-12);
    assert!(
        f3.ours.contains(
            "What makes the trend: in test1, test3: the waits in seconds grow; the T-normalisation more than makes the trend (142 % of"
        ),
        "{}",
        f3.ours
    );
    assert!(!f3.ours.contains("change little"), "{}", f3.ours);
    // Mixed: test 1 with a share below 100 % (10 T → 1 T: 43 %), test 3 above (142 %):
    // each described by name.
    let fs = findings(&set([[10.0, 5.0, 1.0], [2.0, 1.5, 1.0]]), "recorded", 0.1);
    let f3 = find(&fs, "F3");
    assert!(
        f3.ours
            .contains("in test1: the normalisation by T makes 43 % of"),
        "{}",
        f3.ours
    );
    assert!(
        f3.ours
            .contains("in test3: the waits in seconds grow; the T-normalisation more than makes the trend (142 % of"),
        "{}",
        f3.ours
    );
}

#[test]
fn f2_is_present_with_a_physics_bound_that_holds() {
    let runs = set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.8]]);
    let fs = findings(&runs, "recorded", 0.1);
    assert_eq!(
        fs.iter().map(|f| f.id.as_str()).collect::<Vec<_>>(),
        ["F1", "F2", "F3", "F4", "F5", "F6", "F7"]
    );
    let f2 = find(&fs, "F2");
    let n = f2.near_test.as_ref().unwrap();
    assert_eq!(n.run, "test1_x1");
    assert_eq!(f2.paper.max, Some(1.0));
    assert_eq!(f2.paper.unit, "s");
    // Closed form: the tool starts at x = 0 at t = 0, 0.6 m from the hand, at 0.2 m/s; the
    // hand-over is at 0.1 m: ≥ 0.5 / 0.2 = 2.5 s of travel, the hand stops at 1 s, so the
    // bound is 1.5 s, which this straight constant-speed run meets exactly.
    assert_eq!(n.robot_start_s, Some(0.0));
    assert_eq!(n.tool_at_initial_pose, Some(true));
    assert!((n.tool_to_hand_m.unwrap() - 0.6).abs() < 1e-12);
    assert!((n.travel_lower_bound_s.unwrap() - 2.5).abs() < 1e-9);
    assert!((n.wait_lower_bound_s.unwrap() - 1.5).abs() < 1e-9);
    assert!(n.wait_lower_bound_s.unwrap() <= n.waiting_time_s.unwrap() + 1e-9);
    assert_eq!(n.wait_floor_s, Some(0.5));
    // The tool enters V_MP (radius 0.2 about the hand) at x = 0.4, t = 2 s: 1 s after the
    // hand stops, on the paper's bound; test 3 is the same run, so not longer: differs.
    assert!((n.wait_until_tool_in_mp_s.unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(f2.verdict, Verdict::Differs, "{}", f2.ours);
    // Test 3 waiting longer: reproduced at 1 s, trend only above it.
    let mut runs = runs;
    for r in runs.iter_mut().filter(|r| r.test_index == 3) {
        r.metrics.tool_enters_mp_time_s = Some(2.5);
    }
    assert_eq!(
        find(&findings(&runs, "recorded", 0.1), "F2").verdict,
        Verdict::Reproduced
    );
    for r in runs.iter_mut().filter(|r| r.test_index == 1) {
        r.metrics.tool_enters_mp_time_s = Some(2.2);
    }
    assert_eq!(
        find(&findings(&runs, "recorded", 0.1), "F2").verdict,
        Verdict::TrendOnly
    );
    // Without test 1 at the original speed there is no F2.
    runs.retain(|r| !(r.test_index == 1 && r.speed_factor == 1.0));
    assert!(
        findings(&runs, "recorded", 0.1)
            .iter()
            .all(|f| f.id != "F2")
    );
}

#[test]
fn the_wait_bound_never_exceeds_the_wait_on_wandering_paths() {
    // A tool that wanders (sideways and back) before it reaches the hand: the bound is a
    // lower bound whatever the path, by the triangle inequality.
    for detour in [0.0, 0.05, 0.2] {
        let mut r = run(1, 1.0);
        let mut prev = r.ticks[0].tool_in_world;
        for t in r.ticks.iter_mut() {
            let s = t.t_s;
            t.tool_in_world.y += detour * (std::f64::consts::PI * s).sin();
            t.tcp_speed_m_s = (t.tool_in_world - prev).norm() * 30.0;
            prev = t.tool_in_world;
        }
        let hand_over = r.metrics.hand_over_time_s;
        let ctx_wait = r.metrics.waiting_time_s.unwrap();
        r.metrics.max_tcp_speed_m_s = r.ticks.iter().map(|t| t.tcp_speed_m_s).fold(0.0, f64::max);
        let fs = findings(&[r], "recorded", 0.1);
        let n = find(&fs, "F2").near_test.clone().unwrap();
        assert!(hand_over.is_some());
        let bound = n.wait_lower_bound_s.unwrap();
        assert!(
            bound <= ctx_wait + 1e-9,
            "detour {detour}: {bound} > {ctx_wait}"
        );
    }
}

#[test]
fn the_margin_summary_counts_negative_runs_and_checks_the_truth() {
    let mut runs = vec![run(1, 0.6), run(1, 1.0), run(1, 1.6)];
    for (r, m) in runs.iter_mut().zip([-0.5, 0.2, -0.1]) {
        // Every tick: separation 0.3 m, S_p = 0.3 − m; the true body 0.1 m farther.
        for t in r.ticks.iter_mut() {
            t.min_body_distance_m = 0.3;
            t.true_min_body_distance_m = 0.4;
            t.ssm_margin_m = m;
        }
        // One tick 0.05 m worse.
        r.ticks[10].ssm_margin_m = m - 0.05;
        r.metrics.min_ssm_margin_m = m - 0.05;
    }
    let fs = findings(&runs, "recorded", 0.1);
    let f7 = find(&fs, "F7");
    let s = f7.ssm_margin.as_ref().unwrap();
    assert_eq!((s.runs, s.negative_runs), (3, 2));
    assert!((s.worst_margin_m.unwrap() + 0.55).abs() < 1e-12);
    assert_eq!(s.worst_run.as_deref(), Some("test1_x0.6"));
    assert_eq!(s.worst_speed_factor, Some(0.6));
    assert!((s.worst_time_s.unwrap() - 10.0 / 30.0).abs() < 1e-12);
    assert_eq!(s.worst_status.as_deref(), Some("following"));
    assert!((s.worst_protective_distance_m.unwrap() - 0.85).abs() < 1e-12);
    // Two of three runs negative in every tick.
    assert!((s.negative_tick_share.unwrap() - 2.0 / 3.0).abs() < 1e-12);
    // The truth: 0.4 − S_p = margin + 0.1, worst per run −0.45, 0.25 and −0.05.
    assert_eq!(s.truth_negative_runs, Some(2));
    assert!((s.truth_worst_margin_m.unwrap() + 0.45).abs() < 1e-12);
    assert_eq!(f7.verdict, Verdict::Differs);
    assert!(!f7.paper.is_numeric(), "the paper has no number");
    // Never negative: at most trend only (the paper has no number).
    for r in &mut runs {
        r.metrics.min_ssm_margin_m = 0.01;
    }
    let fs = findings(&runs, "recorded", 0.1);
    assert_eq!(find(&fs, "F7").verdict, Verdict::TrendOnly);
}

#[test]
fn every_finding_carries_the_papers_range_and_a_verdict_in_json() {
    let runs = set([[3.0, 2.0, 0.5], [3.9, 2.5, 1.8]]);
    let fs = findings(&runs, "recorded", 0.1);
    let json = serde_json::to_value(&fs).unwrap();
    for f in json.as_array().unwrap() {
        let paper = &f["paper"];
        for k in ["min", "max", "unit", "text"] {
            assert!(paper.get(k).is_some(), "{}: paper.{k}", f["id"]);
        }
        let v = f["verdict"].as_str().unwrap();
        assert!(["reproduced", "trend_only", "differs"].contains(&v), "{v}");
        assert_eq!(f["reproduced"].as_bool(), Some(v == "reproduced"));
    }
    assert!(json[1]["near_test"].is_object());
    assert!(json[2]["wait_table"]["rows"].is_array());
    assert!(json[6]["ssm_margin"]["negative_runs"].is_number());
    // Round trip.
    let back: Vec<Finding> = serde_json::from_value(json).unwrap();
    assert_eq!(back, fs);
}
