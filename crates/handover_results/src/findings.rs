//! The paper's findings (Melchiorre et al. 2018, §5), each stated with the paper's numbers,
//! ours and a verdict, computed from the runs of one set.
//!
//! # The findings (`summary.json`: `findings[i] = [set, [finding, …]]`)
//!
//! | id | claim | the paper's numbers (`paper`) | verdict rule |
//! |---|---|---|---|
//! | F1 | hand-over at R_H | R_H ± [`HAND_OVER_DISTANCE_TOLERANCE_M`] (m) | `reproduced` when the true distance of every run is inside, else `differs` |
//! | F2 | near test at the original speed: the hand waits < 1 s until the tool enters V_MP, test 3 longer | max 1 s | `reproduced` inside and test 3 longer; `trend_only` test 3 longer but test 1 ≥ 1 s; else `differs`. Without a test 3 (at the original speed) F2 is judged on test 1 alone: `reproduced` when inside, else `differs` |
//! | F3 | the faster the human, the longer the wait in units of T | per cell of [`WaitTable`] | `reproduced` when the wait/T strictly decreases with the speed factor in every test, every cell the paper gives a number for is inside, and every cell's `waiting_time_t` is in [0, [`PAPER_WORST_WAIT_T`]] (the paper's range of waits, also where it states no cell); `trend_only` when it decreases but a cell is outside (or the paper gives no cell); else `differs` |
//! | F4 | paths independent of the speed | none (a trend) | `trend_only` below [`PATH_DEVIATION_LIMIT_M`], else `differs` |
//! | F5 | hand-over position independent of the speed | none (a trend) | `trend_only` below [`HAND_OVER_SPREAD_LIMIT_M`], else `differs` |
//! | F6 | every run ends in a hand-over | share 1 | `reproduced` or `differs` |
//! | F7 | the ISO/TS 15066 separation margin stays ≥ 0 (ours; the paper has no number) | none | `trend_only` when no run goes negative, else `differs` ([`SsmMarginSummary`]) |
//!
//! F2 is present only when the set has its first test at speed factor 1.
//!
//! Each finding in `summary.json` is
//! ```json
//! { "id": "F2", "claim": "…",
//!   "paper": { "min": null, "max": 1.0, "unit": "s", "text": "< 1 s …" },
//!   "ours": "…", "verdict": "reproduced" | "trend_only" | "differs", "reproduced": false,
//!   "near_test": {…}, "wait_table": {…}, "ssm_margin": {…} }
//! ```
//! `paper.min` / `paper.max` are inclusive bounds in `paper.unit` (`null`: no bound); both
//! `null` means the paper states only a trend, and the verdict is then at most `trend_only`.
//! `reproduced` is `verdict == "reproduced"` (kept for older readers). `near_test` (F2),
//! `wait_table` (F3) and `ssm_margin` (F7) are present only on their finding.
//!
//! The paper's test n is the n-th test of the set (`RunResult::test_index`); the default
//! scenario puts test n at meeting point n.

use handover_core::{Point3, TickRecord};
use serde::{Deserialize, Serialize};

use crate::metrics::STOPPED_SPEED_M_S;
use crate::run::RunResult;

/// How far (m) from R_H the true hand–tool distance at hand-over may be for the paper's
/// "hand-over at R_H" finding to count as reproduced: the size of the fused hand's error.
pub const HAND_OVER_DISTANCE_TOLERANCE_M: f64 = 0.02;

/// How far (in units of T) a value the paper states in words ("1.7 T", "almost 4 T",
/// "almost 0") may be from ours and still count as inside: the paper gives no error bars,
/// so this is our reading tolerance of Fig. 9(c).
pub const PAPER_READING_TOLERANCE_T: f64 = 0.2;

/// The paper's worst waiting time (in units of T): "the delay goes from 1.7 T to almost 4 T,
/// the latter representing the worst case" (§5); the upper bound of every wait it states.
pub const PAPER_WORST_WAIT_T: f64 = 4.0;

/// Largest deviation (m) between the tool paths of a test's speeds for "paths nearly
/// independent of the speed" (F4) to hold as a trend; the paper gives no number.
pub const PATH_DEVIATION_LIMIT_M: f64 = 0.05;

/// Largest spread (m) of the hand − tool offset at hand-over across a test's speeds for
/// "the final relative position does not change" (F5) to hold as a trend; the paper gives
/// no number.
pub const HAND_OVER_SPREAD_LIMIT_M: f64 = 0.03;

/// The speed factor of the original recording (the paper's "original speed").
pub const ORIGINAL_SPEED_FACTOR: f64 = 1.0;

/// A finding's verdict against the paper (`summary.json`: `"reproduced"`, `"trend_only"`,
/// `"differs"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Ours are inside the paper's range.
    Reproduced,
    /// The direction matches but values are outside the range, or the paper gives only a
    /// trend (no number to be inside of).
    TrendOnly,
    /// Neither the numbers nor the direction match.
    Differs,
}

impl Verdict {
    /// The name used in `summary.json`, the report and the console.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::TrendOnly => "trend_only",
            Verdict::Differs => "differs",
        }
    }

    /// The verdict of a quantity with a direction: `reproduced` when the direction matches
    /// and the numbers are inside, `trend_only` when only the direction matches, `differs`
    /// otherwise.
    pub fn of(direction_matches: bool, inside: bool) -> Self {
        match (direction_matches, inside) {
            (true, true) => Verdict::Reproduced,
            (true, false) => Verdict::TrendOnly,
            (false, _) => Verdict::Differs,
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the paper states for a quantity: inclusive bounds in `unit` and its words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRange {
    /// Lower bound (in `unit`); `None`: no lower bound.
    pub min: Option<f64>,
    /// Upper bound (in `unit`); `None`: no upper bound.
    pub max: Option<f64>,
    /// Unit of `min` and `max`: `m`, `s`, `T` (multiples of the scaled reach duration),
    /// `share` (0–1), `mm`.
    pub unit: String,
    /// The paper's words and where they are (section, figure); how we read them as numbers.
    pub text: String,
}

impl PaperRange {
    /// A range `[min, max]` (inclusive; `None` = unbounded) in `unit`.
    pub fn new(min: Option<f64>, max: Option<f64>, unit: &str, text: &str) -> Self {
        Self {
            min,
            max,
            unit: unit.to_owned(),
            text: text.to_owned(),
        }
    }

    /// A value the paper states in words: `value ± tolerance`.
    pub fn around(value: f64, tolerance: f64, unit: &str, text: &str) -> Self {
        Self::new(Some(value - tolerance), Some(value + tolerance), unit, text)
    }

    /// The paper states only a trend: no number (a verdict of at most `trend_only`).
    pub fn trend(unit: &str, text: &str) -> Self {
        Self::new(None, None, unit, text)
    }

    /// True when the paper gives at least one bound.
    pub fn is_numeric(&self) -> bool {
        self.min.is_some() || self.max.is_some()
    }

    /// True when `x` is finite, the range is numeric and `min ≤ x ≤ max`.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite()
            && self.is_numeric()
            && self.min.is_none_or(|m| x >= m)
            && self.max.is_none_or(|m| x <= m)
    }
}

impl std::fmt::Display for PaperRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// One of the paper's findings, with the paper's numbers, ours and a verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// Stable id, `F1` … `F7` (module docs).
    pub id: String,
    /// What the paper claims (or, for F7, what we check that the paper does not).
    pub claim: String,
    /// The paper's numbers.
    pub paper: PaperRange,
    /// Ours, in words with numbers.
    pub ours: String,
    /// The verdict (module docs for each finding's rule).
    pub verdict: Verdict,
    /// `verdict == Verdict::Reproduced`, kept for readers of older summaries.
    pub reproduced: bool,
    /// F2: the near test at the original speed, with the physics of its wait.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_test: Option<NearTest>,
    /// F3: the waits per test × speed beside the paper's, and what makes the trend.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wait_table: Option<WaitTable>,
    /// F7: the ISO/TS 15066 separation margin over the runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ssm_margin: Option<SsmMarginSummary>,
}

impl Finding {
    fn new(id: &str, claim: &str, paper: PaperRange, ours: String, verdict: Verdict) -> Self {
        Self {
            id: id.to_owned(),
            claim: claim.to_owned(),
            paper,
            ours,
            verdict,
            reproduced: verdict == Verdict::Reproduced,
            near_test: None,
            wait_table: None,
            ssm_margin: None,
        }
    }
}

/// F2: the paper's near test (test 1) at the original speed, and a lower bound on its wait
/// from the physics of the run.
///
/// The bound: the tool, standing at `tool_start_m` until `robot_start_s`, never moves faster
/// than `max_tcp_speed_m_s` (the fastest it moved in the run), and must come within the
/// hand-over distance D of the hand, so by the triangle inequality
/// `t_hand_over ≥ robot_start_s + (|p_start − p_hand(hand-over)| − D) / v_max`, i.e.
/// `waiting_time_s ≥ wait_lower_bound_s = robot_start_s + travel_lower_bound_s − t_stop`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NearTest {
    /// The run (`<test>_x1`).
    pub run: String,
    /// Reach duration T (s).
    pub reach_duration_s: f64,
    /// Wait from the hand's stop until the tool enters V_MP (s): the paper's "< 1 s".
    pub wait_until_tool_in_mp_s: Option<f64>,
    /// Wait from the hand's stop until the hand-over (s).
    pub waiting_time_s: Option<f64>,
    /// The run's physics floor from the reach onset at the scenario's TCP cap
    /// ([`RunResult::wait_floor_s`], s).
    pub wait_floor_s: Option<f64>,
    /// Last time (s) the tool was at rest (≤ [`STOPPED_SPEED_M_S`]) before it first moved:
    /// when the robot started (the hand entering V_OS, in the reactive mode).
    pub robot_start_s: Option<f64>,
    /// Distance (m) from the tool at `robot_start_s` to the true hand at the hand-over.
    pub tool_to_hand_m: Option<f64>,
    /// True when the tool at `robot_start_s` was within 1 mm of where it was in the first
    /// tick: the start pose (the paper's q0 in the reactive mode).
    pub tool_at_initial_pose: Option<bool>,
    /// Fastest TCP speed (m/s) of the run: the cap in practice.
    pub max_tcp_speed_m_s: f64,
    /// `(tool_to_hand_m − D) / max_tcp_speed_m_s` (s), D the true hand-over distance.
    pub travel_lower_bound_s: Option<f64>,
    /// `robot_start_s + travel_lower_bound_s − hand_stop_time_s` (s): no controller with
    /// this start, this cap and this stop distance could have made the person wait less.
    pub wait_lower_bound_s: Option<f64>,
    /// Distance (m) from the tool at `robot_start_s` to where it entered V_MP.
    pub tool_to_mp_entry_m: Option<f64>,
    /// `robot_start_s + tool_to_mp_entry_m / max_tcp_speed_m_s − hand_stop_time_s` (s): the
    /// least wait until the tool enters V_MP at that point (the paper's quantity).
    pub mp_wait_lower_bound_s: Option<f64>,
    /// The paper's "more significant delay" test (test 3) at the original speed: its run.
    pub far_run: Option<String>,
    /// Its wait until the tool enters V_MP (s).
    pub far_wait_until_tool_in_mp_s: Option<f64>,
}

/// F3: the waits of every test at every speed, beside the paper's numbers where it gives
/// them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaitTable {
    /// The speed factors (on T), ascending: the columns.
    pub speed_factors: Vec<f64>,
    /// One row per test, in plan order.
    pub rows: Vec<WaitRow>,
}

/// One test's row of the [`WaitTable`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaitRow {
    /// Test name.
    pub test: String,
    /// The paper's test number it is compared with (`test_index`).
    pub paper_test: usize,
    /// One cell per speed factor of the table (`None`: the test was not run at it).
    pub cells: Vec<Option<WaitCell>>,
    /// What makes the trend, from the fastest to the slowest reach.
    pub trend: Option<WaitTrend>,
    /// True when the wait/T strictly decreases as the speed factor grows.
    pub strictly_decreasing: bool,
}

/// One run's waits in the [`WaitTable`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaitCell {
    /// The run.
    pub run: String,
    /// Reach duration T (s).
    pub reach_duration_s: f64,
    /// Wait from the hand's stop until the hand-over (s).
    pub waiting_time_s: Option<f64>,
    /// The same in units of T.
    pub waiting_time_t: Option<f64>,
    /// The run's physics floor of the wait (s), [`RunResult::wait_floor_s`].
    pub wait_floor_s: Option<f64>,
    /// The paper's statement for this cell, when it makes one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperCell>,
}

/// The paper's number for one cell and ours for the same quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperCell {
    /// The quantity: `waiting_time_t` (hand stop → hand-over, in T) or
    /// `mp_entry_gap_t` (tool enters V_MP − hand enters V_MP, in T).
    pub quantity: String,
    /// The paper's range (unit `T`).
    pub range: PaperRange,
    /// Ours for that quantity.
    pub ours: Option<f64>,
    /// `reproduced` inside the range, else `differs`.
    pub verdict: Verdict,
}

/// What makes a test's trend of the wait with the speed: from the fastest reach (`fast`,
/// smallest speed factor) to the slowest (`slow`),
/// `ln(w_T,fast / w_T,slow) = ln(w_s,fast / w_s,slow) + ln(T_slow / T_fast)`:
/// the change of the wait in seconds plus the change of T, the normalisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaitTrend {
    /// Speed factor of the fastest reach.
    pub fast_speed_factor: f64,
    /// Speed factor of the slowest reach.
    pub slow_speed_factor: f64,
    /// Waits in seconds, fastest then slowest reach (s).
    pub waiting_time_s: [f64; 2],
    /// Waits in units of T, fastest then slowest reach.
    pub waiting_time_t: [f64; 2],
    /// Reach durations T, fastest then slowest reach (s).
    pub reach_duration_s: [f64; 2],
    /// Share of the log-change of the wait/T that the normalisation makes,
    /// `ln(T_slow / T_fast) / ln(w_T,fast / w_T,slow)`; `None` when the waits are not
    /// positive or the wait/T does not change.
    pub normalisation_share: Option<f64>,
}

/// F7: the ISO/TS 15066 separation margin `d − S_p` (m) over the runs of a set.
///
/// The controller computes it every tick on the **sensed** (fused) body: d the smallest
/// link–body surface distance (the receiving hand and forearm excluded in the hand-over
/// zone), S_p the protective separation distance for the human's and the robot's speeds at
/// that pair (`handover_control::terms::protective_distance_m`). The truth check uses the
/// same S_p per tick, `S_p = min_body_distance_m − ssm_margin_m`, against the true body's
/// distance: `true_min_body_distance_m − S_p` (the true closest pair may differ from the
/// sensed one, so this is the margin at the sensed pair's speeds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SsmMarginSummary {
    /// Runs of the set.
    pub runs: usize,
    /// Runs whose sensed margin went below 0 in some tick.
    pub negative_runs: usize,
    /// Smallest sensed margin over the runs (m); `None` when no run saw a body.
    pub worst_margin_m: Option<f64>,
    /// The run with the smallest margin.
    pub worst_run: Option<String>,
    /// Its test.
    pub worst_test: Option<String>,
    /// Its speed factor.
    pub worst_speed_factor: Option<f64>,
    /// The time of the worst tick (s; needs the ticks).
    pub worst_time_s: Option<f64>,
    /// The controller status at the worst tick (needs the ticks).
    pub worst_status: Option<String>,
    /// True when the robot was braking or holding at the worst tick (a braking status such
    /// as `outside_operational_space` or `hand_over_reached`).
    pub worst_robot_braking: Option<bool>,
    /// Separation d at the worst tick (m).
    pub worst_separation_m: Option<f64>,
    /// S_p at the worst tick (m).
    pub worst_protective_distance_m: Option<f64>,
    /// Share of all ticks (0–1) with a negative sensed margin (needs the ticks).
    pub negative_tick_share: Option<f64>,
    /// Runs whose margin against the true body went below 0 (needs the ticks).
    pub truth_negative_runs: Option<usize>,
    /// Smallest margin against the true body (m; needs the ticks).
    pub truth_worst_margin_m: Option<f64>,
    /// The run with the smallest true margin.
    pub truth_worst_run: Option<String>,
}

/// Largest distance (m) from any point of path `a` to the polyline `b` (directed
/// Hausdorff distance, point-to-segment): `max_{p ∈ a} min_{s ∈ segments(b)} ‖p − s‖`.
///
/// O((|a| + |b|) log |b|) through a bounding-volume hierarchy over `b`'s segments
/// (the private module `polyline`), with the same value as the plain scan over every pair.
pub fn path_deviation_m(a: &[Point3], b: &[Point3]) -> f64 {
    if b.len() < 2 {
        return a
            .iter()
            .map(|p| b.first().map(|q| (p - q).norm()).unwrap_or(0.0))
            .fold(0.0, f64::max);
    }
    crate::polyline::directed_hausdorff_to_polyline_m(a, b)
}

/// The quadratic scan [`path_deviation_m`] replaced: the reference its tests compare with.
#[cfg(test)]
pub(crate) fn path_deviation_reference_m(a: &[Point3], b: &[Point3]) -> f64 {
    if b.len() < 2 {
        return a
            .iter()
            .map(|p| b.first().map(|q| (p - q).norm()).unwrap_or(0.0))
            .fold(0.0, f64::max);
    }
    a.iter()
        .map(|p| {
            b.windows(2)
                .map(|w| handover_core::Segment::new(w[0], w[1]).distance_to_point(p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Tool path of a run up to its hand-over (or its end).
fn tool_path(r: &RunResult) -> Vec<Point3> {
    let end = r.metrics.hand_over_time_s.unwrap_or(f64::INFINITY);
    r.ticks
        .iter()
        .filter(|t| t.t_s <= end + 1e-9)
        .map(|t| t.tool_in_world)
        .collect()
}

/// True when two speed factors are the same (they come from the scenario's list).
fn same_factor(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// `a → b` with two decimals and the unit.
fn arrow(a: f64, b: f64, unit: &str) -> String {
    format!("{a:.2} → {b:.2} {unit}")
}

/// Computes the paper's findings for one set of runs (`set`), in the order F1 … F7 of the
/// module docs (F2 only when the set has its first test at the original speed).
/// `hand_stop_distance_m` is R_H (m).
pub fn findings(runs: &[RunResult], set: &str, hand_stop_distance_m: f64) -> Vec<Finding> {
    let runs: Vec<&RunResult> = runs.iter().filter(|r| r.set == set).collect();
    let mut tests: Vec<&str> = runs.iter().map(|r| r.test.as_str()).collect();
    tests.dedup();
    let mut out = vec![hand_over_at_stop_distance(&runs, hand_stop_distance_m)];
    out.extend(near_test_at_original_speed(&runs));
    out.extend([
        waiting_grows_with_speed(&runs, &tests),
        paths_independent_of_speed(&runs, &tests),
        hand_over_position_independent_of_speed(&runs, &tests),
        every_run_hands_over(&runs),
        separation_margin(&runs),
    ]);
    out
}

/// F6 (all tests of the paper end in a hand-over): every run ends in a hand-over. A run
/// without one is not a silent success: it is listed with its reason (the robot held still
/// because the input was stale, uncertain or outside V_OS, or the tool never got close
/// enough).
fn every_run_hands_over(runs: &[&RunResult]) -> Finding {
    let missing: Vec<String> = runs
        .iter()
        .filter(|r| r.metrics.hand_over_time_s.is_none())
        .map(|r| format!("{} ({})", r.name, r.metrics.no_hand_over_reason))
        .collect();
    let ours = if missing.is_empty() {
        format!("{} of {} runs", runs.len(), runs.len())
    } else {
        format!(
            "{} of {} runs; no hand-over in: {}",
            runs.len() - missing.len(),
            runs.len(),
            missing.join("; ")
        )
    };
    let all = missing.is_empty() && !runs.is_empty();
    Finding::new(
        "F6",
        "every run ends in a hand-over",
        PaperRange::new(
            Some(1.0),
            Some(1.0),
            "share",
            "all tests end in a hand-over (Fig. 9): a share of 1",
        ),
        ours,
        if all {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        },
    )
}

/// F1: the hand-over happens at R_H in every run.
fn hand_over_at_stop_distance(runs: &[&RunResult], hand_stop_distance_m: f64) -> Finding {
    // The controller stops at R_H from the hand it senses (the fused one); the true distance
    // differs by the fusion's hand error.
    let range = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), d| (l.min(*d), h.max(*d)))
    };
    let dists: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_distance_m)
        .collect();
    let sensed: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_sensed_distance_m)
        .collect();
    let sigmas: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_hand_sigma_m)
        .collect();
    let all = dists.len() == runs.len() && !runs.is_empty();
    let (lo, hi) = range(&dists);
    let (slo, shi) = range(&sensed);
    let (sig_lo, sig_hi) = range(&sigmas);
    let why = if sig_hi > 0.0 {
        format!(
            "; the robot stops at R_H + k σ_hand from the sensed hand, σ_hand {:.3}–{:.3} m at the hand-over (by design: so that the true hand stays beyond R_H in 95 % of frames)",
            sig_lo, sig_hi
        )
    } else {
        String::new()
    };
    let paper = PaperRange::around(
        hand_stop_distance_m,
        HAND_OVER_DISTANCE_TOLERANCE_M,
        "m",
        &format!(
            "all tests at R_H = {hand_stop_distance_m} m (§5, Fig. 9 b, c); read as R_H ± {HAND_OVER_DISTANCE_TOLERANCE_M} m, the fused hand's error"
        ),
    );
    // Judged on the true distance, as the paper's simulation measures it.
    let inside = all && paper.contains(lo) && paper.contains(hi);
    Finding::new(
        "F1",
        "the hand-over happens in every test at the distance R_H = 0.1 m",
        paper,
        if dists.is_empty() {
            format!("no hand-over in any of {} runs", runs.len())
        } else {
            format!(
                "{} of {} runs; true hand–tool distance at hand-over {:.3}–{:.3} m (to the sensed, fused hand at that tick {:.3}–{:.3} m){why}",
                dists.len(),
                runs.len(),
                lo,
                hi,
                slo,
                shi
            )
        },
        if inside {
            Verdict::Reproduced
        } else {
            Verdict::Differs
        },
    )
}

/// Wait (s) from the hand's stop until the tool enters V_MP.
fn wait_until_tool_in_mp_s(r: &RunResult) -> Option<f64> {
    r.metrics
        .tool_enters_mp_time_s
        .map(|t| t - r.metrics.hand_stop_time_s)
}

/// The lower bounds of [`NearTest`] from a run's ticks (all `None` without ticks or
/// without a hand-over).
#[derive(Debug, Default)]
struct WaitBound {
    robot_start_s: Option<f64>,
    tool_to_hand_m: Option<f64>,
    tool_at_initial_pose: Option<bool>,
    travel_lower_bound_s: Option<f64>,
    wait_lower_bound_s: Option<f64>,
    tool_to_mp_entry_m: Option<f64>,
    mp_wait_lower_bound_s: Option<f64>,
}

/// The [`WaitBound`] of a run (the formulas of [`NearTest`]).
fn wait_lower_bound(r: &RunResult) -> WaitBound {
    let m = &r.metrics;
    let (Some(t_ho), Some(hand), Some(d_ho)) = (
        m.hand_over_time_s,
        m.hand_over_hand_m,
        m.hand_over_distance_m,
    ) else {
        return WaitBound::default();
    };
    let ticks: &[TickRecord] = &r.ticks;
    let Some(first_move) = ticks
        .iter()
        .position(|t| t.tcp_speed_m_s > STOPPED_SPEED_M_S && t.t_s <= t_ho + 1e-9)
    else {
        return WaitBound::default();
    };
    let start = &ticks[first_move.saturating_sub(1)];
    let d = (start.tool_in_world - Point3::from(hand)).norm();
    let entry = m
        .tool_enters_mp_time_s
        .and_then(|te| ticks.iter().find(|t| t.t_s >= te - 1e-9))
        .filter(|t| t.t_s >= start.t_s);
    let d_mp = entry.map(|t| (t.tool_in_world - start.tool_in_world).norm());
    let v = m.max_tcp_speed_m_s;
    let mut b = WaitBound {
        robot_start_s: Some(start.t_s),
        tool_to_hand_m: Some(d),
        tool_at_initial_pose: Some((start.tool_in_world - ticks[0].tool_in_world).norm() < 1e-3),
        tool_to_mp_entry_m: d_mp,
        ..WaitBound::default()
    };
    if v > 0.0 {
        let travel = (d - d_ho).max(0.0) / v;
        b.travel_lower_bound_s = Some(travel);
        b.wait_lower_bound_s = Some(start.t_s + travel - m.hand_stop_time_s);
        b.mp_wait_lower_bound_s = d_mp.map(|x| start.t_s + x / v - m.hand_stop_time_s);
    }
    b
}

/// A signed wait relative to the hand's stop: `1.60 s after` / `0.20 s before`.
fn after_stop(x: Option<f64>) -> String {
    match x {
        Some(v) if v >= 0.0 => format!("{v:.2} s after"),
        Some(v) => format!("{:.2} s before", -v),
        None => "never".to_owned(),
    }
}

/// F2: in the near test (test 1) at the original speed the hand waits less than a second
/// until the tool enters V_MP; test 3 waits longer (§5, Fig. 9 b).
fn near_test_at_original_speed(runs: &[&RunResult]) -> Option<Finding> {
    let at = |index: usize| {
        runs.iter()
            .copied()
            .find(|r| r.test_index == index && same_factor(r.speed_factor, ORIGINAL_SPEED_FACTOR))
    };
    let near = at(1)?;
    let far = at(3);
    let b = wait_lower_bound(near);
    let detail = NearTest {
        run: near.name.clone(),
        reach_duration_s: near.metrics.reach_duration_s,
        wait_until_tool_in_mp_s: wait_until_tool_in_mp_s(near),
        waiting_time_s: near.metrics.waiting_time_s,
        wait_floor_s: near.wait_floor_s,
        robot_start_s: b.robot_start_s,
        tool_to_hand_m: b.tool_to_hand_m,
        tool_at_initial_pose: b.tool_at_initial_pose,
        max_tcp_speed_m_s: near.metrics.max_tcp_speed_m_s,
        travel_lower_bound_s: b.travel_lower_bound_s,
        wait_lower_bound_s: b.wait_lower_bound_s,
        tool_to_mp_entry_m: b.tool_to_mp_entry_m,
        mp_wait_lower_bound_s: b.mp_wait_lower_bound_s,
        far_run: far.map(|r| r.name.clone()),
        far_wait_until_tool_in_mp_s: far.and_then(wait_until_tool_in_mp_s),
    };
    let paper = PaperRange::new(
        None,
        Some(1.0),
        "s",
        "test 1 at the original speed: \"the hand waits less than a second until seeing the robot entering in the V_MP\"; test 3 has \"a more significant delay\" (§5, Fig. 9 b)",
    );
    let inside = detail
        .wait_until_tool_in_mp_s
        .is_some_and(|w| paper.contains(w));
    let verdict = match (far, detail.far_wait_until_tool_in_mp_s) {
        (None, _) if inside => Verdict::Reproduced,
        (None, _) => Verdict::Differs,
        (Some(_), far_wait) => {
            let longer = matches!(
                (far_wait, detail.wait_until_tool_in_mp_s),
                (Some(f), Some(n)) if f > n
            );
            Verdict::of(longer, inside)
        }
    };
    let mut ours = format!(
        "{}: the tool enters V_MP {} the hand stops (the hand-over {} it; T = {:.2} s)",
        near.name,
        after_stop(detail.wait_until_tool_in_mp_s),
        after_stop(detail.waiting_time_s),
        detail.reach_duration_s
    );
    if let Some(f) = far {
        ours.push_str(&format!(
            "; {}: {} it",
            f.name,
            after_stop(detail.far_wait_until_tool_in_mp_s)
        ));
    }
    if let (Some(t0), Some(d), Some(travel), Some(bound)) = (
        b.robot_start_s,
        b.tool_to_hand_m,
        b.travel_lower_bound_s,
        b.wait_lower_bound_s,
    ) {
        ours.push_str(&format!(
            ". Physics: the robot starts at {t0:.2} s (the hand stops at {:.2} s) with its tool{} {d:.2} m from where the hand is at the hand-over; at {:.3} m/s, the fastest it moved (the TCP cap), it needs ≥ {travel:.2} s to come to the hand-over distance {:.3} m, so, starting then, no controller could hand over earlier than {} the hand stops",
            near.metrics.hand_stop_time_s,
            if b.tool_at_initial_pose == Some(true) {
                " still at the start pose"
            } else {
                ""
            },
            detail.max_tcp_speed_m_s,
            near.metrics.hand_over_distance_m.unwrap_or(f64::NAN),
            after_stop(Some(bound)),
        ));
        if let (Some(d_mp), Some(mp_bound)) = (b.tool_to_mp_entry_m, b.mp_wait_lower_bound_s) {
            ours.push_str(&format!(
                "; the point where the tool entered V_MP is {d_mp:.2} m from its start: at that speed not before {} the hand stops",
                after_stop(Some(mp_bound))
            ));
        }
    }
    if let Some(floor) = near.wait_floor_s {
        ours.push_str(&format!(
            "; the run's floor from the reach onset at the scenario's cap (wait_floor_s): {floor:.2} s"
        ));
    }
    let mut f = Finding::new(
        "F2",
        "in the near test (test 1) at the original speed the hand waits less than 1 s for the robot",
        paper,
        ours,
        verdict,
    );
    f.near_test = Some(detail);
    Some(f)
}

/// The paper's statement for test `paper_test` at `speed_factor`, and ours for it (§5 on
/// Fig. 9 c; [`PAPER_READING_TOLERANCE_T`], [`PAPER_WORST_WAIT_T`]).
fn paper_cell(paper_test: usize, r: &RunResult) -> Option<PaperCell> {
    let tol = PAPER_READING_TOLERANCE_T;
    let wait_t = r.metrics.waiting_time_t;
    let gap_t = match (
        r.metrics.tool_enters_mp_time_s,
        r.metrics.hand_enters_mp_time_s,
    ) {
        (Some(tool), Some(hand)) => Some((tool - hand) / r.metrics.reach_duration_s),
        _ => None,
    };
    let (quantity, range, ours) = match (paper_test, r.speed_factor) {
        (1, f) if same_factor(f, 0.6) => (
            "waiting_time_t",
            PaperRange::new(
                Some(2.5),
                Some(PAPER_WORST_WAIT_T),
                "T",
                "> 2.5 T (\"the 0.6T test shows the human waiting more than 2.5T\"); ≤ 4 T, the paper's worst case",
            ),
            wait_t,
        ),
        (1, f) if same_factor(f, 1.6) => (
            "mp_entry_gap_t",
            PaperRange::around(
                0.0,
                tol,
                "T",
                "≈ 0 T between hand and tool entering V_MP (\"the hand and the robot would access the meeting volume at almost similar times\")",
            ),
            gap_t,
        ),
        (3, f) if same_factor(f, 0.6) => (
            "waiting_time_t",
            PaperRange::new(
                Some(PAPER_WORST_WAIT_T - tol),
                Some(PAPER_WORST_WAIT_T),
                "T",
                "almost 4 T (\"the delay goes from 1.7T to almost 4T, the latter representing the worst case\")",
            ),
            wait_t,
        ),
        (3, f) if same_factor(f, 1.6) => (
            "waiting_time_t",
            PaperRange::around(1.7, tol, "T", "1.7 T (\"the delay goes from 1.7T\")"),
            wait_t,
        ),
        _ => return None,
    };
    let verdict = if ours.is_some_and(|x| range.contains(x)) {
        Verdict::Reproduced
    } else {
        Verdict::Differs
    };
    Some(PaperCell {
        quantity: quantity.to_owned(),
        range,
        ours,
        verdict,
    })
}

/// The [`WaitTable`] of a set: every test × speed, the paper's cells, the trends.
pub fn wait_table(runs: &[&RunResult], tests: &[&str]) -> WaitTable {
    let mut speed_factors: Vec<f64> = runs.iter().map(|r| r.speed_factor).collect();
    speed_factors.sort_by(f64::total_cmp);
    speed_factors.dedup_by(|a, b| same_factor(*a, *b));
    let rows = tests
        .iter()
        .map(|t| {
            let of_test: Vec<&RunResult> = runs.iter().copied().filter(|r| r.test == *t).collect();
            let paper_test = of_test.first().map_or(0, |r| r.test_index);
            let cells: Vec<Option<WaitCell>> = speed_factors
                .iter()
                .map(|f| {
                    of_test
                        .iter()
                        .find(|r| same_factor(r.speed_factor, *f))
                        .map(|r| WaitCell {
                            run: r.name.clone(),
                            reach_duration_s: r.metrics.reach_duration_s,
                            waiting_time_s: r.metrics.waiting_time_s,
                            waiting_time_t: r.metrics.waiting_time_t,
                            wait_floor_s: r.wait_floor_s,
                            paper: paper_cell(paper_test, r),
                        })
                })
                .collect();
            let present: Vec<&WaitCell> = cells.iter().flatten().collect();
            let strictly_decreasing = present.windows(2).all(|p| {
                matches!((p[0].waiting_time_t, p[1].waiting_time_t), (Some(a), Some(b)) if a > b)
            }) && present.iter().all(|c| c.waiting_time_t.is_some());
            let trend = match (present.first(), present.last()) {
                (Some(fast), Some(slow)) if present.len() >= 2 => {
                    let fast_f = speed_factors[cells.iter().position(|c| c.is_some()).unwrap_or(0)];
                    let slow_f =
                        speed_factors[cells.iter().rposition(|c| c.is_some()).unwrap_or(0)];
                    match (
                        fast.waiting_time_s,
                        slow.waiting_time_s,
                        fast.waiting_time_t,
                        slow.waiting_time_t,
                    ) {
                        (Some(ws_f), Some(ws_s), Some(wt_f), Some(wt_s)) => {
                            let (t_f, t_s) = (fast.reach_duration_s, slow.reach_duration_s);
                            let log_t = (wt_f / wt_s).ln();
                            let share = (ws_f > 0.0 && ws_s > 0.0 && log_t.abs() > 1e-12)
                                .then(|| (t_s / t_f).ln() / log_t)
                                .filter(|x| x.is_finite());
                            Some(WaitTrend {
                                fast_speed_factor: fast_f,
                                slow_speed_factor: slow_f,
                                waiting_time_s: [ws_f, ws_s],
                                waiting_time_t: [wt_f, wt_s],
                                reach_duration_s: [t_f, t_s],
                                normalisation_share: share,
                            })
                        }
                        _ => None,
                    }
                }
                _ => None,
            };
            WaitRow {
                test: t.to_string(),
                paper_test,
                cells,
                trend,
                strictly_decreasing,
            }
        })
        .collect();
    WaitTable {
        speed_factors,
        rows,
    }
}

/// F3: the faster the reach, the longer the wait in units of T.
fn waiting_grows_with_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    let table = wait_table(runs, tests);
    let with_trend = table
        .rows
        .iter()
        .filter(|r| r.cells.iter().flatten().count() >= 2);
    let direction =
        with_trend.clone().count() > 0 && table.rows.iter().all(|r| r.strictly_decreasing);
    let n_trend = with_trend.clone().count();
    let decreasing = with_trend.filter(|r| r.strictly_decreasing).count();
    let paper_cells: Vec<&PaperCell> = table
        .rows
        .iter()
        .flat_map(|r| r.cells.iter().flatten())
        .filter_map(|c| c.paper.as_ref())
        .collect();
    let inside = paper_cells
        .iter()
        .filter(|c| c.verdict == Verdict::Reproduced)
        .count();
    // Every other cell (the paper gives no number for it) must still be inside the paper's
    // overall range of waits, [0, PAPER_WORST_WAIT_T]: a test waiting 16 T is not the
    // paper's result even where it states no cell.
    let all_cells: Vec<&WaitCell> = table
        .rows
        .iter()
        .flat_map(|r| r.cells.iter().flatten())
        .collect();
    let outside_worst: Vec<String> = table
        .rows
        .iter()
        .flat_map(|r| {
            r.cells
                .iter()
                .zip(&table.speed_factors)
                .filter_map(|(c, f)| {
                    let c = c.as_ref()?;
                    let inside = c
                        .waiting_time_t
                        .is_some_and(|w| (0.0..=PAPER_WORST_WAIT_T).contains(&w));
                    (!inside).then(|| {
                        format!(
                            "{} at {f} T: {}",
                            r.test,
                            c.waiting_time_t
                                .map_or_else(|| "no wait".to_owned(), |w| format!("{w:.2} T"))
                        )
                    })
                })
        })
        .collect();
    let all_inside = !paper_cells.is_empty()
        && inside == paper_cells.len()
        && !all_cells.is_empty()
        && outside_worst.is_empty();
    let trends: Vec<String> = table
        .rows
        .iter()
        .filter_map(|r| {
            let t = r.trend.as_ref()?;
            let share = t.normalisation_share.map_or_else(String::new, |s| {
                format!(", {:.0} % of it from T", s * 100.0)
            });
            Some(format!(
                "{}: {} while T goes {} (wait/T {}{share})",
                r.test,
                arrow(t.waiting_time_s[0], t.waiting_time_s[1], "s"),
                arrow(t.reach_duration_s[0], t.reach_duration_s[1], "s"),
                arrow(t.waiting_time_t[0], t.waiting_time_t[1], "T"),
            ))
        })
        .collect();
    let shares: Vec<(&str, f64)> = table
        .rows
        .iter()
        .filter_map(|r| Some((r.test.as_str(), r.trend.as_ref()?.normalisation_share?)))
        .collect();
    let what = what_makes_the_trend(&shares);
    let worst_note = if outside_worst.is_empty() {
        String::new()
    } else {
        format!(
            "; {} of {} cells outside the paper's range of waits [0, {PAPER_WORST_WAIT_T} T] ({})",
            outside_worst.len(),
            all_cells.len(),
            outside_worst.join(", ")
        )
    };
    let ours = format!(
        "the wait/T strictly decreases with the speed factor in {decreasing} of {n_trend} tests run at two or more speeds; {inside} of {} cells the paper gives a number for are inside its range (table){worst_note}. What makes the trend: {what} — {}",
        paper_cells.len(),
        trends.join("; ")
    );
    let mut f = Finding::new(
        "F3",
        "the faster the human limb, the longer the human waits, in units of T",
        PaperRange::trend(
            "T",
            "test 1: > 2.5 T at 0.6 T, hand and robot enter V_MP at almost the same time at 1.6 T; test 3: 1.7 T (1.6 T) to almost 4 T (0.6 T), the worst case (§5, Fig. 9 c); per cell in the table",
        ),
        ours,
        Verdict::of(direction, all_inside),
    );
    f.wait_table = Some(table);
    f
}

/// A range of shares in percent: `74–91 %`, or `43 %` when both ends print the same.
fn percent_range(lo: f64, hi: f64) -> String {
    let (a, b) = (format!("{:.0}", lo * 100.0), format!("{:.0}", hi * 100.0));
    if a == b {
        format!("{a} %")
    } else {
        format!("{a}–{b} %")
    }
}

/// The F3 sentence on what makes the trend, from each test's share of the log-change of the
/// wait/T that the normalisation by T makes ([`WaitTrend::normalisation_share`]). A share
/// above 1 (100 %) means the waits in seconds grow with the reach duration and T more than
/// makes the trend; those tests are named and described apart from the others.
fn what_makes_the_trend(shares: &[(&str, f64)]) -> String {
    if shares.is_empty() {
        return "no trend to split".to_owned();
    }
    let range = |xs: &[f64]| {
        percent_range(
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    type Shares<'a, 'b> = Vec<&'a (&'b str, f64)>;
    let (above, rest): (Shares<'_, '_>, Shares<'_, '_>) =
        shares.iter().partition(|(_, s)| *s > 1.0);
    let names = |xs: &[&(&str, f64)]| xs.iter().map(|(t, _)| *t).collect::<Vec<_>>().join(", ");
    let above_text = (!above.is_empty()).then(|| {
        let xs: Vec<f64> = above.iter().map(|(_, s)| *s).collect();
        format!(
            "in {}: the waits in seconds grow; the T-normalisation more than makes the trend ({} of the log-change of the wait/T)",
            names(&above),
            range(&xs)
        )
    });
    let rest_text = (!rest.is_empty()).then(|| {
        let xs: Vec<f64> = rest.iter().map(|(_, s)| *s).collect();
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        if lo > 0.5 {
            format!(
                "the normalisation by T makes most of it ({} of the log-change of the wait/T), the waits in seconds change little",
                range(&xs)
            )
        } else {
            format!(
                "the normalisation by T makes {} of the log-change of the wait/T, the waits in seconds the rest",
                range(&xs)
            )
        }
    });
    match (rest_text, above_text) {
        (Some(r), None) => r,
        (None, Some(a)) => a,
        (Some(r), Some(a)) => format!("in {}: {r}; {a}", names(&rest)),
        (None, None) => "no trend to split".to_owned(),
    }
}

/// F4: the tool's path barely changes with the human speed.
fn paths_independent_of_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    let mut worst = (0.0f64, String::new());
    let mut per_test = Vec::new();
    for t in tests {
        let rs: Vec<&&RunResult> = runs.iter().filter(|r| r.test == *t).collect();
        let Some(reference) = rs
            .iter()
            .find(|r| same_factor(r.speed_factor, ORIGINAL_SPEED_FACTOR))
            .or(rs.first())
        else {
            continue;
        };
        let ref_path = tool_path(reference);
        let mut dev = 0.0f64;
        for r in &rs {
            let p = tool_path(r);
            dev = dev
                .max(path_deviation_m(&p, &ref_path))
                .max(path_deviation_m(&ref_path, &p));
        }
        per_test.push(format!("{t}: {:.1} mm", dev * 1e3));
        if dev > worst.0 {
            worst = (dev, t.to_string());
        }
    }
    let holds = !tests.is_empty() && worst.0 < PATH_DEVIATION_LIMIT_M;
    Finding::new(
        "F4",
        "the robot's paths are nearly independent of the human speed",
        PaperRange::trend(
            "mm",
            &format!(
                "paths very close for all T; test 4 almost coincide, test 3 most sensitive (§5, Fig. 9 d); no number (a trend: ours holds it below {:.0} mm)",
                PATH_DEVIATION_LIMIT_M * 1e3
            ),
        ),
        format!(
            "largest deviation between speeds {:.1} mm ({}); {}",
            worst.0 * 1e3,
            worst.1,
            per_test.join(", ")
        ),
        if holds {
            Verdict::TrendOnly
        } else {
            Verdict::Differs
        },
    )
}

/// F5: the hand–tool offset at hand-over does not change with the speed.
fn hand_over_position_independent_of_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    let mut worst_rel = 0.0f64;
    for t in tests {
        let rel: Vec<nalgebra::Vector3<f64>> = runs
            .iter()
            .filter(|r| r.test == *t)
            .filter_map(
                |r| match (r.metrics.hand_over_hand_m, r.metrics.hand_over_tool_m) {
                    (Some(h), Some(e)) => {
                        Some(nalgebra::Vector3::from(h) - nalgebra::Vector3::from(e))
                    }
                    _ => None,
                },
            )
            .collect();
        for a in &rel {
            for b in &rel {
                worst_rel = worst_rel.max((a - b).norm());
            }
        }
    }
    let holds = !tests.is_empty() && worst_rel < HAND_OVER_SPREAD_LIMIT_M;
    Finding::new(
        "F5",
        "the final relative position of hand and tool does not change with speed",
        PaperRange::trend(
            "mm",
            &format!(
                "hand-over positions coincide across speeds (§5, Fig. 9 e); no number (a trend: ours holds it below {:.0} mm)",
                HAND_OVER_SPREAD_LIMIT_M * 1e3
            ),
        ),
        format!(
            "largest spread of (hand − tool) at hand-over across speeds: {:.1} mm",
            worst_rel * 1e3
        ),
        if holds {
            Verdict::TrendOnly
        } else {
            Verdict::Differs
        },
    )
}

/// The [`SsmMarginSummary`] of a set's runs.
pub fn ssm_margin_summary(runs: &[&RunResult]) -> SsmMarginSummary {
    let finite: Vec<(&RunResult, f64)> = runs
        .iter()
        .map(|r| (*r, r.metrics.min_ssm_margin_m))
        .filter(|(_, m)| m.is_finite())
        .collect();
    let worst = finite.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
    let worst_tick = worst.and_then(|(r, _)| {
        r.ticks
            .iter()
            .filter(|t| t.ssm_margin_m.is_finite())
            .min_by(|a, b| a.ssm_margin_m.total_cmp(&b.ssm_margin_m))
    });
    let ticks: usize = runs.iter().map(|r| r.ticks.len()).sum();
    let negative_ticks = runs
        .iter()
        .flat_map(|r| r.ticks.iter())
        .filter(|t| t.ssm_margin_m < 0.0)
        .count();
    // Against the true body, at the sensed pair's S_p.
    let truth: Vec<(&RunResult, f64)> = runs
        .iter()
        .filter_map(|r| {
            r.ticks
                .iter()
                .filter(|t| {
                    t.ssm_margin_m.is_finite()
                        && t.min_body_distance_m.is_finite()
                        && t.true_min_body_distance_m.is_finite()
                })
                .map(|t| t.true_min_body_distance_m - (t.min_body_distance_m - t.ssm_margin_m))
                .min_by(f64::total_cmp)
                .map(|m| (*r, m))
        })
        .collect();
    let truth_worst = truth.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
    let any_ticks = ticks > 0;
    SsmMarginSummary {
        runs: runs.len(),
        negative_runs: finite.iter().filter(|(_, m)| *m < 0.0).count(),
        worst_margin_m: worst.map(|w| w.1),
        worst_run: worst.map(|w| w.0.name.clone()),
        worst_test: worst.map(|w| w.0.test.clone()),
        worst_speed_factor: worst.map(|w| w.0.speed_factor),
        worst_time_s: worst_tick.map(|t| t.t_s),
        worst_status: worst_tick.map(|t| t.status.name().to_owned()),
        worst_robot_braking: worst_tick.map(|t| t.status.is_braking()),
        worst_separation_m: worst_tick.map(|t| t.min_body_distance_m),
        worst_protective_distance_m: worst_tick.map(|t| t.min_body_distance_m - t.ssm_margin_m),
        negative_tick_share: any_ticks.then(|| negative_ticks as f64 / ticks as f64),
        truth_negative_runs: any_ticks.then(|| truth.iter().filter(|(_, m)| *m < 0.0).count()),
        truth_worst_margin_m: truth_worst.map(|w| w.1),
        truth_worst_run: truth_worst.map(|w| w.0.name.clone()),
    }
}

/// F7 (ours; the paper reports no separation margin): the ISO/TS 15066 margin stays ≥ 0.
fn separation_margin(runs: &[&RunResult]) -> Finding {
    let s = ssm_margin_summary(runs);
    let mut ours = match (&s.worst_margin_m, &s.worst_run) {
        (Some(w), Some(run)) => format!(
            "negative in {} of {} runs; worst {w:.3} m in {run}",
            s.negative_runs, s.runs
        ),
        _ => format!("no body seen in any of {} runs: no margin", s.runs),
    };
    if let (Some(t), Some(status), Some(d), Some(sp)) = (
        s.worst_time_s,
        &s.worst_status,
        s.worst_separation_m,
        s.worst_protective_distance_m,
    ) {
        ours.push_str(&format!(
            " (t = {t:.2} s, status {status}: separation {d:.3} m against S_p {sp:.3} m{})",
            if s.worst_robot_braking == Some(true) {
                "; the robot was braking or holding, not approaching"
            } else {
                ""
            }
        ));
    }
    if let Some(share) = s.negative_tick_share {
        ours.push_str(&format!("; {:.1} % of all ticks negative", share * 100.0));
    }
    ours.push_str(" — on the sensed (fused) body");
    if let (Some(n), Some(w), Some(run)) = (
        s.truth_negative_runs,
        s.truth_worst_margin_m,
        &s.truth_worst_run,
    ) {
        ours.push_str(&format!(
            "; against the true body (same S_p): negative in {n} of {} runs, worst {w:.3} m in {run}",
            s.runs
        ));
    }
    ours.push_str(
        ". The margin is the separation minus ISO/TS 15066's protective separation distance S_p for the human's and the robot's speeds; negative means the arm was closer to the body than speed-and-separation monitoring allows at that speed. With the default [controller.ssm] mode = \"monitor_only\" it is monitored, not enforced: as in the paper, the TCP cap and the stop at R_H govern the approach; mode = \"scale_speed\" scales the command to keep it ≥ 0 on the sensed body.",
    );
    let verdict = if s.negative_runs == 0 {
        Verdict::TrendOnly
    } else {
        Verdict::Differs
    };
    let mut f = Finding::new(
        "F7",
        "the ISO/TS 15066 separation margin stays ≥ 0 (ours; not in the paper)",
        PaperRange::trend(
            "m",
            "no number: the paper reports no ISO/TS 15066 separation margin (ours; the standard asks for ≥ 0)",
        ),
        ours,
        verdict,
    );
    f.ssm_margin = Some(s);
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_deviation_is_the_directed_hausdorff_distance() {
        let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
        let line = [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)];
        // (0.5, 0.3) is 0.3 from the first segment; (2, 0.5) is 1 from the second.
        assert!((path_deviation_m(&[p(0.5, 0.3)], &line) - 0.3).abs() < 1e-12);
        assert!((path_deviation_m(&[p(0.5, 0.3), p(2.0, 0.5)], &line) - 1.0).abs() < 1e-12);
        // Directed: the polyline's own points are on it, but not the other way round.
        assert_eq!(path_deviation_m(&line, &line), 0.0);
        assert!((path_deviation_m(&line, &[p(0.0, 0.0), p(1.0, 0.0)]) - 1.0).abs() < 1e-12);
        // A one-point reference: plain distances.
        assert!((path_deviation_m(&[p(3.0, 4.0)], &[p(0.0, 0.0)]) - 5.0).abs() < 1e-12);
    }

    /// splitmix64: a seeded stream for the random paths (no dependency needed).
    struct Stream(u64);
    impl Stream {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random walk of `n` points (steps up to `step_m`), or scattered points when
    /// `step_m` is 0; some repeated points (degenerate segments) on the way.
    fn random_path(s: &mut Stream, n: usize, step_m: f64) -> Vec<Point3> {
        let mut p = Point3::new(s.next(), s.next(), s.next());
        (0..n)
            .map(|_| {
                if step_m == 0.0 {
                    p = Point3::new(s.next() * 2.0, s.next() - 0.5, s.next());
                } else if s.next() > 0.1 {
                    p += step_m
                        * nalgebra::Vector3::new(s.next() - 0.5, s.next() - 0.5, s.next() - 0.5);
                }
                p
            })
            .collect()
    }

    #[test]
    fn fast_path_deviation_equals_the_quadratic_scan_on_random_paths() {
        let mut s = Stream(2018);
        for case in 0..300 {
            let (n, m) = (1 + case % 97, 2 + (case * 7) % 131);
            let step = [0.0, 0.001, 0.01, 0.2][case % 4];
            let a = random_path(&mut s, n, step);
            let b = random_path(&mut s, m, [0.0, 0.001, 0.01, 0.2][(case / 4) % 4]);
            for (x, y) in [(&a, &b), (&b, &a), (&a, &a)] {
                let fast = path_deviation_m(x, y);
                let slow = path_deviation_reference_m(x, y);
                assert_eq!(
                    fast.to_bits(),
                    slow.to_bits(),
                    "case {case}: {fast} vs {slow}"
                );
            }
        }
        // Long paths: a deep hierarchy (3,000 segments, nine levels).
        let a = random_path(&mut s, 3000, 0.004);
        let b = random_path(&mut s, 3001, 0.004);
        for (x, y) in [(&a, &b), (&b, &a)] {
            let (fast, slow) = (path_deviation_m(x, y), path_deviation_reference_m(x, y));
            assert_eq!(fast.to_bits(), slow.to_bits(), "long: {fast} vs {slow}");
        }
    }

    #[test]
    fn fast_path_deviation_equals_the_scan_on_non_finite_and_tiny_inputs() {
        let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
        let line = vec![
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(f64::NAN, 1.0),
            p(1.0, 2.0),
            p(1.0, 3.0),
        ];
        let pts = vec![p(0.5, 0.3), p(f64::INFINITY, 0.0), p(2.0, 2.5)];
        let all_nan = vec![p(f64::NAN, 0.0), p(f64::NAN, 1.0)];
        for (x, y) in [
            (&pts, &line),
            (&line, &pts),
            (&pts, &all_nan),
            (&vec![], &line),
            (&pts, &vec![p(0.0, 0.0), p(0.0, 0.0)]),
        ] {
            let (fast, slow) = (path_deviation_m(x, y), path_deviation_reference_m(x, y));
            assert_eq!(fast.to_bits(), slow.to_bits(), "{fast} vs {slow}");
        }
    }
}
