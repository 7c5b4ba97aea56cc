//! The results layer on hand-made runs: metrics from ticks, the summary's sums and findings
//! with their verdicts, the files and the table.

use handover_core::{ControlStatus, Sphere};
use handover_results::test_support::tick_at;
use handover_results::*;

/// A run of `test` at `speed`: the tool approaches the hand at 0.2 m/s and hands over at
/// `stop_m` from it (or never, with `None`).
fn run(test: &str, speed: f64, stop_m: Option<f64>) -> RunResult {
    let mut ticks = Vec::new();
    for k in 0..200u64 {
        let x = (k as f64 * 0.2 / 30.0).min(0.6 - stop_m.unwrap_or(0.3));
        let mut t = tick_at(k, x);
        t.tcp_speed_m_s = 0.2;
        if let Some(s) = stop_m
            && (0.6 - x - s).abs() < 1e-9
        {
            t.status = ControlStatus::HandOverReached;
            t.tcp_speed_m_s = 0.0;
        }
        ticks.push(t);
    }
    let ctx = MetricsContext {
        operational_sphere: Sphere::new([0.0, 0.0, 0.36], 0.82),
        meeting_sphere: Sphere::new([0.6, 0.0, 0.5], 0.2),
        reach_duration_s: 1.0 / speed,
        hand_stop_time_s: 1.0,
        joint_speed_limits: vec![Some(1.0); 7],
        dt_s: 1.0 / 30.0,
    };
    let metrics = compute_metrics(&ticks, &ctx);
    RunResult {
        name: format!("{test}_x{speed}"),
        test: test.into(),
        test_index: 1,
        set: "recorded".into(),
        meeting_point: 1,
        meeting_point_m: [0.6, 0.0, 0.5],
        speed_factor: speed,
        source: "hand-made".into(),
        metrics,
        compute_time_us: StageTimings::default(),
        violations: Violations {
            tcp_speed: usize::from(stop_m.is_none()),
            ..Violations::default()
        },
        controller_mode: "reactive".into(),
        wait_floor_s: None,
        prediction: None,
        warnings: Vec::new(),
        ticks,
        sensor_views: vec![],
    }
}

fn header() -> SummaryHeader {
    SummaryHeader {
        scenario: "hand-made".into(),
        seed: 7,
        sensing: "ideal".into(),
        calibration: vec![],
        sets: vec!["recorded".into()],
        hand_stop_distance_m: 0.1,
    }
}

fn finding<'a>(s: &'a Summary, claim: &str) -> &'a Finding {
    s.findings[0]
        .1
        .iter()
        .find(|f| f.claim.starts_with(claim))
        .unwrap()
}

#[test]
fn every_run_at_r_h_reproduces_the_distance_finding() {
    let runs = vec![run("t1", 1.0, Some(0.1)), run("t1", 1.6, Some(0.1))];
    let s = Summary::new(header(), runs);
    assert!(finding(&s, "the hand-over happens").reproduced);
    assert!(finding(&s, "every run ends in a hand-over").reproduced);
    assert_eq!(s.violations.total(), 0);
    let t = metrics_table(&s.runs);
    assert_eq!(t.rows.len(), 2);
    assert!(t.rows.iter().all(|r| r.len() == t.headers.len()));
}

#[test]
fn a_missing_hand_over_is_a_finding_and_violations_are_summed() {
    let runs = vec![run("t1", 1.0, Some(0.1)), run("t2", 1.0, None)];
    let s = Summary::new(header(), runs);
    let f = finding(&s, "every run ends in a hand-over");
    assert!(!f.reproduced);
    assert!(
        f.ours.contains("1 of 2 runs; no hand-over in: t2_x1"),
        "{}",
        f.ours
    );
    assert!(!finding(&s, "the hand-over happens").reproduced);
    assert_eq!(s.violations.tcp_speed, 1);
    assert_eq!(s.violations.total(), 1);
}

#[test]
fn a_hand_over_far_from_r_h_differs() {
    let s = Summary::new(header(), vec![run("t1", 1.0, Some(0.15))]);
    let f = finding(&s, "the hand-over happens");
    assert!(!f.reproduced, "{}", f.ours);
    assert!(f.ours.contains("0.150–0.150 m"), "{}", f.ours);
}

#[test]
fn files_hold_one_row_per_run_and_every_tick() {
    let s = Summary::new(
        header(),
        vec![run("t1", 1.0, Some(0.1)), run("t2", 1.0, None)],
    );
    let csv = summary_csv(&s);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    let columns = lines[0].split(',').count();
    assert!(lines[1].starts_with("t1_x1,recorded,t1,"), "{}", lines[1]);
    assert!(columns > 30);
    let ticks = ticks_csv(&s.runs[0].ticks, 7);
    let header: Vec<&str> = ticks.lines().next().unwrap().split(',').collect();
    for c in [
        "distance_m",
        "sensed_distance_m",
        "true_min_body_distance_m",
        "hand_sigma_m",
        "phase",
    ] {
        assert!(header.contains(&c), "missing {c}");
    }
    assert_eq!(ticks.lines().count(), 201);
    for row in ticks.lines().skip(1) {
        assert_eq!(row.split(',').count(), header.len(), "{row}");
    }
    let dir = tempfile::tempdir().unwrap();
    let written = write_outputs(dir.path(), &s, "name = \"x\"\n", 7).unwrap();
    assert_eq!(written.len(), 3 + 2);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 2);
    // The deterministic part leaves out the wall-clock times, everywhere.
    let det = s.deterministic_json().to_string();
    assert!(!det.contains("compute_time_us"));
}

/// Every column the code writes into `ticks.csv`, `summary.csv` and `prediction.csv`, and
/// every status, phase and fusion-status value, appears in `docs/outputs.md` (as `name`),
/// so the glossary cannot go stale.
#[test]
fn docs_outputs_md_names_every_column_and_value() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/outputs.md"),
    )
    .unwrap();
    let documented = |name: &str| doc.contains(&format!("`{name}`"));
    let mut missing = Vec::new();
    let ticks = handover_results::ticks_csv_header(7);
    for col in ticks.split(',') {
        // The joint columns are documented by their first and last patterns.
        let joint = |p: &str, s: &str| {
            col.strip_prefix(p)
                .and_then(|r| r.strip_suffix(s))
                .is_some_and(|i| i.parse::<usize>().is_ok())
        };
        let name = if joint("qd", "_rad_s") {
            "qd1_rad_s"
        } else if joint("q", "_rad") {
            "q1_rad"
        } else {
            col
        };
        if !documented(name) {
            missing.push(format!("ticks.csv: {col}"));
        }
    }
    let summary = handover_results::Summary::new(
        handover_results::SummaryHeader {
            scenario: "s".into(),
            seed: 0,
            sensing: "ideal".into(),
            calibration: vec![],
            sets: vec![],
            hand_stop_distance_m: 0.1,
        },
        vec![],
    );
    let csv = handover_results::summary_csv(&summary);
    let header = csv.lines().next().unwrap();
    assert!(header.split(',').count() > 40, "{header}");
    for col in header.split(',') {
        if !documented(col) {
            missing.push(format!("summary.csv: {col}"));
        }
    }
    let prediction = handover_results::prediction_csv(&[]);
    for col in prediction.lines().next().unwrap().split(',') {
        if !documented(col) {
            missing.push(format!("prediction.csv: {col}"));
        }
    }
    for s in handover_core::ControlStatus::ALL {
        if !documented(s.name()) {
            missing.push(format!("status value {}", s.name()));
        }
    }
    for p in handover_core::HandOverPhase::ALL {
        if !documented(p.name()) {
            missing.push(format!("phase value {}", p.name()));
        }
    }
    for f in [
        handover_core::FusionStatus::Both,
        handover_core::FusionStatus::OnlyA,
        handover_core::FusionStatus::OnlyB,
        handover_core::FusionStatus::Stale,
    ] {
        let name = serde_json::to_value(f).unwrap();
        if !documented(name.as_str().unwrap()) {
            missing.push(format!("fusion_status value {name}"));
        }
    }
    assert!(
        missing.is_empty(),
        "docs/outputs.md does not document: {missing:?}"
    );
}
