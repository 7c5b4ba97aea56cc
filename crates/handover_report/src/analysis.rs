//! Events and numbers derived from a run's ticks: when the hand entered V_OS, when the
//! hand-over happened, how long the person waited; the default metrics, findings and timing
//! tables built from them.

use handover_core::{ControlStatus, Point3, TickRecord};

use crate::types::{Finding, MetricsTable, RunView, SceneGeometry, TimingRow};

/// Key instants and numbers of one run (s, m, m/s).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunEvents {
    /// First time the true hand is inside V_OS, if ever.
    pub hand_enters_os_s: Option<f64>,
    /// When the hand stopped (copied from the run).
    pub hand_stop_s: f64,
    /// Hand-over instant: the run's value, else the first `hand_over_reached` tick.
    pub hand_over_s: Option<f64>,
    /// Index of the tick nearest to the hand-over instant.
    pub hand_over_tick: Option<usize>,
    /// Tool–hand distance at the hand-over instant (m).
    pub distance_at_hand_over_m: Option<f64>,
    /// Waiting time of the person: hand-over − hand stop (s); negative if the robot was first.
    pub waiting_s: Option<f64>,
    /// Waiting time divided by T.
    pub waiting_over_t: Option<f64>,
    /// Smallest tool–hand distance over the run (m).
    pub min_distance_m: f64,
    /// Largest TCP speed over the run (m/s).
    pub max_tcp_speed_m_s: f64,
    /// Smallest robot–body surface distance over the run (m).
    pub min_body_distance_m: f64,
    /// Fraction of ticks whose command was speed-capped.
    pub speed_capped_fraction: f64,
}

/// Index of the tick whose time is nearest to `t_s` (ticks in time order, not empty).
pub(crate) fn nearest_tick(ticks: &[TickRecord], t_s: f64) -> usize {
    let i = ticks.partition_point(|r| r.t_s < t_s);
    if i == 0 {
        0
    } else if i >= ticks.len() {
        ticks.len() - 1
    } else if (ticks[i].t_s - t_s).abs() < (t_s - ticks[i - 1].t_s).abs() {
        i
    } else {
        i - 1
    }
}

fn inside(p: &Point3, c: &[f64; 3], r: f64) -> bool {
    let d = p - Point3::new(c[0], c[1], c[2]);
    d.norm() <= r
}

/// Derives the key events of one run.
pub fn run_events(scene: &SceneGeometry, run: &RunView<'_>) -> RunEvents {
    let ticks = run.ticks;
    let hand_enters_os_s = ticks
        .iter()
        .find(|r| inside(&r.hand_true_in_world, &scene.os_center_m, scene.os_radius_m))
        .map(|r| r.t_s);
    let hand_over_s = run.hand_over_time_s.or_else(|| {
        ticks
            .iter()
            .find(|r| r.status == ControlStatus::HandOverReached)
            .map(|r| r.t_s)
    });
    let hand_over_tick = match (hand_over_s, ticks.is_empty()) {
        (Some(t), false) => Some(nearest_tick(ticks, t)),
        _ => None,
    };
    let distance_at_hand_over_m = hand_over_tick.map(|i| ticks[i].distance_m);
    let waiting_s = hand_over_s.map(|t| t - run.hand_stop_time_s);
    let waiting_over_t = waiting_s
        .filter(|_| run.reach_duration_s > 0.0)
        .map(|w| w / run.reach_duration_s);
    let fold_min = |f: fn(&TickRecord) -> f64| {
        ticks
            .iter()
            .map(f)
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min)
    };
    let min_distance_m = fold_min(|r| r.distance_m);
    let min_body_distance_m = fold_min(|r| r.min_body_distance_m);
    let max_tcp_speed_m_s = ticks
        .iter()
        .map(|r| r.tcp_speed_m_s)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let capped = ticks.iter().filter(|r| r.speed_capped).count();
    let speed_capped_fraction = if ticks.is_empty() {
        0.0
    } else {
        capped as f64 / ticks.len() as f64
    };
    RunEvents {
        hand_enters_os_s,
        hand_stop_s: run.hand_stop_time_s,
        hand_over_s,
        hand_over_tick,
        distance_at_hand_over_m,
        waiting_s,
        waiting_over_t,
        min_distance_m,
        max_tcp_speed_m_s,
        min_body_distance_m,
        speed_capped_fraction,
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".to_string(),
    }
}

fn num(v: f64, digits: usize) -> String {
    opt(Some(v), digits)
}

/// The default metrics table: one row per run.
pub fn metrics_table(scene: &SceneGeometry, runs: &[RunView<'_>]) -> MetricsTable {
    let headers = [
        "run",
        "test",
        "speed (× T)",
        "T (s)",
        "hand enters V_OS (s)",
        "hand stop (s)",
        "hand-over (s)",
        "waiting (s)",
        "waiting / T",
        "distance at hand-over (m)",
        "min body distance (m)",
        "max TCP speed (m/s)",
        "speed-capped ticks (%)",
    ]
    .iter()
    .map(|s| (*s).to_string())
    .collect();
    let rows = runs
        .iter()
        .map(|run| {
            let e = run_events(scene, run);
            vec![
                run.name.clone(),
                run.test_index.to_string(),
                format!("{:.1}", run.speed_factor),
                num(run.reach_duration_s, 2),
                opt(e.hand_enters_os_s, 2),
                num(e.hand_stop_s, 2),
                opt(e.hand_over_s, 2),
                opt(e.waiting_s, 2),
                opt(e.waiting_over_t, 2),
                opt(e.distance_at_hand_over_m, 3),
                num(e.min_body_distance_m, 3),
                num(e.max_tcp_speed_m_s, 3),
                num(100.0 * e.speed_capped_fraction, 0),
            ]
        })
        .collect();
    MetricsTable { headers, rows }
}

fn find<'r, 'a>(runs: &'r [RunView<'a>], test: usize, speed: f64) -> Option<&'r RunView<'a>> {
    runs.iter()
        .find(|r| r.test_index == test && (r.speed_factor - speed).abs() < 1e-6)
}

fn range_text(values: &[f64], digits: usize, unit: &str) -> String {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return "no data".into();
    }
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if (hi - lo).abs() < 10f64.powi(-(digits as i32)) {
        format!("{lo:.digits$}{unit}")
    } else {
        format!("{lo:.digits$}–{hi:.digits$}{unit}")
    }
}

/// The paper's claims (§5) with our numbers, computed from the runs.
pub fn default_findings(scene: &SceneGeometry, runs: &[RunView<'_>]) -> Vec<Finding> {
    let events: Vec<(&RunView<'_>, RunEvents)> =
        runs.iter().map(|r| (r, run_events(scene, r))).collect();
    let mut out = Vec::new();

    let at_ho: Vec<f64> = events
        .iter()
        .filter_map(|(_, e)| e.distance_at_hand_over_m)
        .collect();
    let reached = at_ho.len();
    out.push(Finding {
        claim: "The hand-over happens at the stop distance R_H in all cases".into(),
        paper: format!("R_H = {:.2} m in every run", scene.hand_stop_distance_m),
        ours: format!(
            "{} in {reached} of {} runs with a hand-over",
            range_text(&at_ho, 3, " m"),
            runs.len()
        ),
    });

    let wait_of = |test: usize, speed: f64| find(runs, test, speed).map(|r| run_events(scene, r));
    let fmt_wait = |e: Option<RunEvents>| match e {
        Some(e) => match (e.waiting_s, e.waiting_over_t) {
            (Some(w), Some(wt)) => format!("{w:.2} s ({wt:.2} T)"),
            _ => "no hand-over".into(),
        },
        None => "run missing".into(),
    };
    out.push(Finding {
        claim: "Test 1, original speed: the hand waits less than a second".into(),
        paper: "< 1 s".into(),
        ours: fmt_wait(wait_of(1, 1.0)),
    });
    out.push(Finding {
        claim: "Test 1 at 0.6 T: the person waits longest".into(),
        paper: "> 2.5 T".into(),
        ours: fmt_wait(wait_of(1, 0.6)),
    });
    out.push(Finding {
        claim: "Test 1 at 1.6 T: hand and robot reach V_MP almost together".into(),
        paper: "≈ 0 T".into(),
        ours: fmt_wait(wait_of(1, 1.6)),
    });
    let t3: Vec<f64> = events
        .iter()
        .filter(|(r, _)| r.test_index == 3)
        .filter_map(|(_, e)| e.waiting_over_t)
        .collect();
    out.push(Finding {
        claim: "Test 3: the delay grows with the limb speed".into(),
        paper: "1.7 T to almost 4 T".into(),
        ours: range_text(&t3, 2, " T"),
    });
    let vmax: Vec<f64> = events.iter().map(|(_, e)| e.max_tcp_speed_m_s).collect();
    out.push(Finding {
        claim: "The end-effector speed is limited for collaboration".into(),
        paper: "≤ 0.25 m/s".into(),
        ours: format!("max {}", range_text(&vmax, 3, " m/s")),
    });
    out
}

fn percentile_us(sorted_ns: &[u64], p: f64) -> f64 {
    if sorted_ns.is_empty() {
        return f64::NAN;
    }
    let rank = (p * (sorted_ns.len() - 1) as f64).round() as usize;
    sorted_ns[rank.min(sorted_ns.len() - 1)] as f64 / 1000.0
}

/// Per-stage timing over all ticks of all runs, next to the paper's Table 2.
///
/// Our controller does hand following and collision avoidance in one stage, so the paper's
/// two rows (10 ms and < 1 ms) face one row of ours.
pub fn timing_rows(runs: &[RunView<'_>]) -> Vec<TimingRow> {
    type Stage = (
        &'static str,
        Option<f64>,
        &'static str,
        fn(&TickRecord) -> u64,
    );
    let stages: [Stage; 5] = [
        ("virtual sensors", None, "", |r| r.stage_times.sensors_ns),
        ("duplex Kinect fusion", Some(5.0), "5 ms", |r| {
            r.stage_times.fusion_ns
        }),
        ("human model (hand target, capsules)", None, "", |r| {
            r.stage_times.human_ns
        }),
        (
            "controller: hand following + collision avoidance",
            Some(11.0),
            "10 ms + < 1 ms",
            |r| r.stage_times.control_ns,
        ),
        ("servo model", None, "", |r| r.stage_times.servo_ns),
    ];
    stages
        .iter()
        .map(|(stage, paper_ms, paper_text, get)| {
            let mut v: Vec<u64> = runs.iter().flat_map(|r| r.ticks.iter().map(get)).collect();
            v.sort_unstable();
            TimingRow {
                stage: (*stage).to_string(),
                paper_ms: *paper_ms,
                paper_text: (*paper_text).to_string(),
                ours_median_us: percentile_us(&v, 0.5),
                ours_p99_us: percentile_us(&v, 0.99),
                ours_max_us: v.last().map_or(f64::NAN, |m| *m as f64 / 1000.0),
            }
        })
        .collect()
}
