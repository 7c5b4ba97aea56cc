//! The experiment: every test at every speed factor, run in parallel, with metrics,
//! findings and the files `handover run` writes.
//!
//! Runs are independent and each has its own random stream, seeded from the scenario seed
//! and the run's position in the list, so results do not depend on the thread count or on
//! the order in which rayon schedules them.

use std::path::{Path, PathBuf};

use handover_control::ControllerParams;
use handover_core::{Point3, Pose, TickRecord};
use handover_robot::{ArmModel, FirstOrderServo};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::human::{HumanMotion, PreparedRecording, recorded_motion, synthetic_motion};
use crate::metrics::{MetricsContext, RunMetrics, StageTimings, compute_metrics};
use crate::pipeline::{Pipeline, SensorRig, SensorViewsInWorld, SimClock};
use crate::scenario::{HumanSource, Scenario, Sensing};

/// Tolerance of the per-tick TCP-speed check on the actual motion: 1 % above the cap
/// (issue 3: "allow at most 1 % overshoot").
pub const TCP_CAP_TOLERANCE: f64 = 0.01;

/// How far (m) from R_H the true hand–tool distance at hand-over may be for the paper's
/// "hand-over at R_H" finding to count as reproduced: the size of the fused hand's error.
pub const HAND_OVER_DISTANCE_TOLERANCE_M: f64 = 0.02;

/// Everything prepared once for an experiment.
#[derive(Debug)]
pub struct PreparedExperiment {
    /// The scenario.
    pub scenario: Scenario,
    /// The arm.
    pub model: ArmModel,
    /// Validated controller parameters.
    pub params: ControllerParams,
    /// The servo model.
    pub servo: FirstOrderServo,
    /// The sensors (None with ideal sensing).
    pub rig: Option<SensorRig>,
    /// Calibration report of each sensor, when calibration ran.
    pub calibration: Vec<CalibrationSummary>,
    /// Recordings prepared per test (None for synthetic tests).
    pub recordings: Vec<Option<PreparedRecording>>,
}

/// What calibration estimated for one sensor, against the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    /// Sensor name.
    pub sensor: String,
    /// Translation error of the estimated `world_from_sensor` (m).
    pub translation_error_m: f64,
    /// Rotation error (deg).
    pub rotation_error_deg: f64,
    /// Mean marker-fit RMS (m).
    pub marker_fit_rms_m: f64,
}

/// One run: a test at one speed factor.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    /// `<test>_x<factor>`.
    pub name: String,
    /// Test name.
    pub test: String,
    /// 1-based test index within its set.
    pub test_index: usize,
    /// Set name (`recorded`, `minimum_jerk`).
    pub set: String,
    /// Meeting point index.
    pub meeting_point: usize,
    /// Meeting point (m).
    pub meeting_point_m: [f64; 3],
    /// Speed factor on T.
    pub speed_factor: f64,
    /// Source recording and reach, or the synthetic reach.
    pub source: String,
    /// The metrics.
    pub metrics: RunMetrics,
    /// Per-stage compute times (wall clock; the only non-deterministic numbers).
    pub compute_time_us: StageTimings,
    /// Limit violations found by the per-tick check.
    pub violations: Violations,
    /// The ticks (not serialized into the summary).
    #[serde(skip)]
    pub ticks: Vec<TickRecord>,
    /// What each sensor delivered per tick, world frame (not serialized).
    #[serde(skip)]
    pub sensor_views: Vec<SensorViewsInWorld>,
}

/// Counts of ticks that broke a safety invariant (all must be zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Violations {
    /// Ticks with a joint outside its position limits.
    pub joint_position: usize,
    /// Ticks with a joint faster than its speed limit.
    pub joint_speed: usize,
    /// Ticks whose actual TCP speed exceeded the cap by more than 1 %.
    pub tcp_speed: usize,
    /// Ticks with a non-finite joint value.
    pub non_finite: usize,
}

impl Violations {
    /// Total number of violations.
    pub fn total(&self) -> usize {
        self.joint_position + self.joint_speed + self.tcp_speed + self.non_finite
    }
}

/// Checks one tick against the safety invariants.
pub fn check_tick(model: &ArmModel, max_tcp_speed_m_s: f64, t: &TickRecord, v: &mut Violations) {
    const EPS: f64 = 1e-9;
    if t.q.iter().chain(t.qd.iter()).any(|x| !x.is_finite()) || !t.tcp_speed_m_s.is_finite() {
        v.non_finite += 1;
    }
    if model
        .joints
        .iter()
        .zip(&t.q)
        .any(|(j, q)| *q < j.limits.lower - EPS || *q > j.limits.upper + EPS)
    {
        v.joint_position += 1;
    }
    if model.joints.iter().zip(&t.qd).any(|(j, qd)| {
        j.limits
            .velocity
            .is_some_and(|vmax| qd.abs() > vmax * (1.0 + EPS))
    }) {
        v.joint_speed += 1;
    }
    if t.tcp_speed_m_s > max_tcp_speed_m_s * (1.0 + TCP_CAP_TOLERANCE) {
        v.tcp_speed += 1;
    }
}

/// One planned run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPlan {
    /// Index of the test in `scenario.tests`.
    pub test: usize,
    /// Index of the factor in `scenario.speed_factors`.
    pub factor: usize,
}

impl PreparedExperiment {
    /// The runs, test-major, in a fixed order.
    pub fn plan(&self) -> Vec<RunPlan> {
        (0..self.scenario.tests.len())
            .flat_map(|test| {
                (0..self.scenario.speed_factors.len()).map(move |factor| RunPlan { test, factor })
            })
            .collect()
    }

    fn meeting_point(&self, test: usize) -> Point3 {
        let mp = self.scenario.controller.meeting_points_m[self.scenario.tests[test].meeting_point];
        Point3::new(mp[0], mp[1], mp[2])
    }

    /// The person's motion for one run.
    ///
    /// # Errors
    /// [`SimError::Human`] if the motion cannot be built.
    pub fn motion(&self, plan: RunPlan) -> Result<HumanMotion, SimError> {
        let s = &self.scenario;
        let test = &s.tests[plan.test];
        let f = s.speed_factors[plan.factor];
        match (&test.human, &self.recordings[plan.test]) {
            (HumanSource::Recording { .. }, Some(prep)) => {
                recorded_motion(test, prep, f, s.lead_time_s, s.rate_hz)
            }
            (HumanSource::MinimumJerk { .. }, _) => synthetic_motion(
                test,
                self.meeting_point(plan.test),
                f,
                s.lead_time_s,
                s.rate_hz,
            ),
            _ => Err(SimError::Human {
                test: test.name.clone(),
                reason: "recording was not prepared".into(),
            }),
        }
    }

    /// Runs one planned run to its end (hand-over + `after_hand_over_s`, or the waiting
    /// limit).
    ///
    /// # Errors
    /// [`SimError::Human`] if the motion cannot be built.
    pub fn run(&self, plan: RunPlan) -> Result<RunResult, SimError> {
        let s = &self.scenario;
        let test = &s.tests[plan.test];
        let factor = s.speed_factors[plan.factor];
        let motion = self.motion(plan)?;
        let seed = s.seed
            ^ (((plan.test as u64) << 32) | plan.factor as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pipeline = Pipeline::new(
            &self.model,
            &self.params,
            &s.fusion,
            &self.servo,
            self.rig.as_ref(),
            motion.arm,
            s.rate_hz,
            rng,
        )?;
        let end_by_s = motion.hand_stop_time_s + s.max_wait_after_hand_stop_s;
        let mut ticks = Vec::with_capacity(((end_by_s + 1.0) * s.rate_hz) as usize);
        let mut sensor_views = Vec::with_capacity(ticks.capacity());
        let mut violations = Violations::default();
        let mut hand_over_at: Option<f64> = None;
        let mut k = 0u64;
        loop {
            let clock = SimClock {
                tick: k,
                rate_hz: s.rate_hz,
            };
            let truth = motion.truth_at(k, s.rate_hz);
            let (rec, views) = pipeline.tick(k, &clock, &truth);
            sensor_views.push(views);
            check_tick(
                &self.model,
                self.params.max_tcp_speed_m_s,
                &rec,
                &mut violations,
            );
            if hand_over_at.is_none() && rec.status == handover_core::ControlStatus::HandOverReached
            {
                hand_over_at = Some(rec.t_s);
            }
            let t = rec.t_s;
            ticks.push(rec);
            let done = match hand_over_at {
                Some(h) => t >= h + s.after_hand_over_s - 1e-9,
                None => t >= end_by_s - 1e-9,
            };
            if done {
                break;
            }
            k += 1;
        }
        let mp = self.meeting_point(plan.test);
        let ctx = MetricsContext {
            meeting_point_m: mp,
            meeting_sphere_radius_m: self
                .params
                .meeting_spheres
                .first()
                .map(|m| m.radius_m)
                .unwrap_or(0.2),
            reach_duration_s: motion.reach_duration_s,
            hand_stop_time_s: motion.hand_stop_time_s,
            joint_speed_limits: self
                .model
                .joints
                .iter()
                .map(|j| j.limits.velocity)
                .collect(),
            dt_s: 1.0 / s.rate_hz,
        };
        let metrics = compute_metrics(&ticks, &ctx);
        let set_index = s.tests[..plan.test]
            .iter()
            .filter(|t| t.set == test.set)
            .count()
            + 1;
        Ok(RunResult {
            name: format!("{}_x{}", test.name, factor),
            test: test.name.clone(),
            test_index: set_index,
            set: test.set.clone(),
            meeting_point: test.meeting_point,
            meeting_point_m: mp.coords.into(),
            speed_factor: factor,
            source: motion.source_label.clone(),
            metrics,
            compute_time_us: StageTimings::from_ticks(&ticks),
            violations,
            ticks,
            sensor_views,
        })
    }

    /// Runs every planned run in parallel (rayon); the result order is the plan order.
    /// `on_done` is called once per finished run (for a progress bar).
    ///
    /// # Errors
    /// The first run error, in plan order.
    pub fn run_all(&self, on_done: &(dyn Fn() + Sync)) -> Result<Vec<RunResult>, SimError> {
        self.plan()
            .par_iter()
            .map(|p| {
                let r = self.run(*p);
                on_done();
                r
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect()
    }
}

/// The paper's findings, stated with our numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// What the paper claims.
    pub claim: String,
    /// The paper's numbers.
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// Whether our runs reproduce it.
    pub reproduced: bool,
}

/// Largest distance (m) from any point of path `a` to the polyline `b` (directed
/// Hausdorff distance, point-to-segment).
pub fn path_deviation_m(a: &[Point3], b: &[Point3]) -> f64 {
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

/// Computes the paper's findings for one set of runs (`set`).
pub fn findings(runs: &[RunResult], set: &str, hand_stop_distance_m: f64) -> Vec<Finding> {
    let runs: Vec<&RunResult> = runs.iter().filter(|r| r.set == set).collect();
    let mut out = Vec::new();
    let mut tests: Vec<&str> = runs.iter().map(|r| r.test.as_str()).collect();
    tests.dedup();
    // 1. Hand-over at R_H in every run: the controller stops at R_H from the hand it senses
    // (the fused one); the true distance differs by the fusion's hand error.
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
    let all = dists.len() == runs.len() && !runs.is_empty();
    let (lo, hi) = range(&dists);
    let (slo, shi) = range(&sensed);
    out.push(Finding {
        claim: "the hand-over happens in every test at the distance R_H = 0.1 m".into(),
        paper: "all tests at 0.1 m (Fig. 9 b, c)".into(),
        ours: if dists.is_empty() {
            format!("no hand-over in any of {} runs", runs.len())
        } else {
            format!(
                "{} of {} runs; true hand–tool distance at hand-over {:.3}–{:.3} m (to the sensed, fused hand at that tick {:.3}–{:.3} m)",
                dists.len(),
                runs.len(),
                lo,
                hi,
                slo,
                shi
            )
        },
        // Judged on the true distance, as the paper's simulation measures it; within 2 cm,
        // the size of the fused hand's error (`BENCHMARKS.md`).
        reproduced: all
            && (hi - hand_stop_distance_m).abs() <= HAND_OVER_DISTANCE_TOLERANCE_M
            && (lo - hand_stop_distance_m).abs() <= HAND_OVER_DISTANCE_TOLERANCE_M,
    });
    // 2. Normalised waiting time grows as the human speeds up (smaller factor).
    let mut monotone = true;
    let mut parts = Vec::new();
    for t in &tests {
        let mut rs: Vec<&&RunResult> = runs.iter().filter(|r| r.test == *t).collect();
        rs.sort_by(|a, b| a.speed_factor.total_cmp(&b.speed_factor));
        let w: Vec<Option<f64>> = rs.iter().map(|r| r.metrics.waiting_time_t).collect();
        if w.windows(2).any(|p| match (p[0], p[1]) {
            (Some(a), Some(b)) => a < b,
            _ => true,
        }) {
            monotone = false;
        }
        let txt: Vec<String> = rs
            .iter()
            .map(|r| match r.metrics.waiting_time_t {
                Some(x) => format!("{}T: {:.2} T", r.speed_factor, x),
                None => format!("{}T: none", r.speed_factor),
            })
            .collect();
        parts.push(format!("{t}: {}", txt.join(", ")));
    }
    out.push(Finding {
        claim: "the faster the human limb, the longer the human waits, in units of T".into(),
        paper: "test 1: > 2.5 T at 0.6 T, almost 0 at 1.6 T; test 3: 1.7 T to almost 4 T".into(),
        ours: parts.join("; "),
        reproduced: monotone && !tests.is_empty(),
    });
    // 3. Robot paths nearly independent of speed.
    let mut worst = (0.0f64, String::new());
    let mut per_test = Vec::new();
    for t in &tests {
        let rs: Vec<&&RunResult> = runs.iter().filter(|r| r.test == *t).collect();
        let Some(reference) = rs
            .iter()
            .find(|r| (r.speed_factor - 1.0).abs() < 1e-9)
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
    out.push(Finding {
        claim: "the robot's paths are nearly independent of the human speed".into(),
        paper: "paths very close for all T; test 4 almost coincide, test 3 most sensitive".into(),
        ours: format!(
            "largest deviation between speeds {:.1} mm ({}); {}",
            worst.0 * 1e3,
            worst.1,
            per_test.join(", ")
        ),
        reproduced: worst.0 < 0.05,
    });
    // 4. Final hand–tool relative position independent of speed.
    let mut worst_rel = 0.0f64;
    for t in &tests {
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
    out.push(Finding {
        claim: "the final relative position of hand and tool does not change with speed".into(),
        paper: "hand-over positions coincide across speeds (Fig. 9 e)".into(),
        ours: format!(
            "largest spread of (hand − tool) at hand-over across speeds: {:.1} mm",
            worst_rel * 1e3
        ),
        reproduced: worst_rel < 0.03,
    });
    out
}

/// The content of `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Sensing mode.
    pub sensing: Sensing,
    /// Calibration of the virtual sensors, when it ran.
    pub calibration: Vec<CalibrationSummary>,
    /// Every run.
    pub runs: Vec<RunResult>,
    /// Findings per set.
    pub findings: Vec<(String, Vec<Finding>)>,
    /// Violations summed over every run.
    pub violations: Violations,
    /// Compute time over every tick of every run (wall clock).
    pub compute_time_us: StageTimings,
}

impl Summary {
    /// Builds the summary of `runs`.
    pub fn new(prep: &PreparedExperiment, runs: Vec<RunResult>) -> Self {
        let mut sets: Vec<String> = prep.scenario.tests.iter().map(|t| t.set.clone()).collect();
        sets.dedup();
        let findings = sets
            .iter()
            .map(|s| {
                (
                    s.clone(),
                    findings(&runs, s, prep.params.hand_stop_distance_m),
                )
            })
            .collect();
        let mut violations = Violations::default();
        for r in &runs {
            violations.joint_position += r.violations.joint_position;
            violations.joint_speed += r.violations.joint_speed;
            violations.tcp_speed += r.violations.tcp_speed;
            violations.non_finite += r.violations.non_finite;
        }
        let compute_time_us = StageTimings::from_ticks(runs.iter().flat_map(|r| r.ticks.iter()));
        Self {
            scenario: prep.scenario.name.clone(),
            seed: prep.scenario.seed,
            sensing: prep.scenario.sensing,
            calibration: prep.calibration.clone(),
            runs,
            findings,
            violations,
            compute_time_us,
        }
    }
}

impl Summary {
    /// The summary as JSON without the wall-clock compute times (`compute_time_us`), the only
    /// fields that differ between two runs of the same scenario and seed: what the golden
    /// test and the thread-count test compare.
    pub fn deterministic_json(&self) -> serde_json::Value {
        fn strip(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Object(m) => {
                    m.remove("compute_time_us");
                    m.values_mut().for_each(strip);
                }
                serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
                _ => {}
            }
        }
        let mut v = serde_json::to_value(self).unwrap_or(serde_json::Value::Null);
        strip(&mut v);
        v
    }
}

fn write(path: &Path, text: &str) -> Result<(), SimError> {
    std::fs::write(path, text).map_err(|e| SimError::io(path, e))
}

/// The header of `ticks.csv` for an arm with `n` joints.
pub fn ticks_csv_header(n: usize) -> String {
    let mut h = vec![
        "t_s",
        "hand_x_m",
        "hand_y_m",
        "hand_z_m",
        "tool_x_m",
        "tool_y_m",
        "tool_z_m",
        "distance_m",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    h.extend((1..=n).map(|i| format!("q{i}_rad")));
    h.extend((1..=n).map(|i| format!("qd{i}_rad_s")));
    for s in [
        "tcp_speed_m_s",
        "min_body_distance_m",
        "ssm_margin_m",
        "status",
        "speed_capped",
        "fusion_status",
        "fused_hand_x_m",
        "fused_hand_y_m",
        "fused_hand_z_m",
    ] {
        h.push(s.into());
    }
    h.join(",")
}

/// The rows of `ticks.csv`.
pub fn ticks_csv(ticks: &[TickRecord], n: usize) -> String {
    use std::fmt::Write;
    let mut s = ticks_csv_header(n);
    s.push('\n');
    for t in ticks {
        let h = t.hand_true_in_world;
        let e = t.tool_in_world;
        let _ = write!(
            s,
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            t.t_s, h.x, h.y, h.z, e.x, e.y, e.z, t.distance_m
        );
        for v in t.q.iter().chain(t.qd.iter()) {
            let _ = write!(s, ",{v:.6}");
        }
        let fused = t
            .hand_in_world
            .map(|p| format!("{:.6},{:.6},{:.6}", p.x, p.y, p.z))
            .unwrap_or_else(|| ",,".into());
        let _ = writeln!(
            s,
            ",{:.6},{:.6},{:.6},{},{},{},{}",
            t.tcp_speed_m_s,
            t.min_body_distance_m,
            t.ssm_margin_m,
            t.status.name(),
            t.speed_capped,
            serde_json::to_value(t.fusion_status)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            fused
        );
    }
    s
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

/// `summary.csv`: one row per run.
pub fn summary_csv(summary: &Summary) -> String {
    let mut s = String::from(
        "run,set,test,source,speed_factor,reach_duration_s,hand_stop_time_s,hand_enters_mp_time_s,tool_enters_mp_time_s,hand_over_time_s,waiting_time_s,waiting_time_t,final_hand_tool_distance_m,hand_over_distance_m,hand_over_sensed_distance_m,min_body_distance_m,min_ssm_margin_m,tool_path_length_m,max_tcp_speed_m_s,max_joint_speed_fraction,speed_capped_share,tool_jerk_rms_m_s3,sensors_median_us,sensors_p99_us,sensors_max_us,fusion_median_us,fusion_p99_us,fusion_max_us,human_median_us,human_p99_us,human_max_us,control_median_us,control_p99_us,control_max_us,servo_median_us,servo_p99_us,servo_max_us,violations,no_hand_over_reason\n",
    );
    for r in &summary.runs {
        let m = &r.metrics;
        let c = &r.compute_time_us;
        let mut row = vec![
            r.name.clone(),
            r.set.clone(),
            r.test.clone(),
            format!("\"{}\"", r.source.replace('"', "'")),
            format!("{}", r.speed_factor),
            format!("{:.4}", m.reach_duration_s),
            format!("{:.4}", m.hand_stop_time_s),
            opt(m.hand_enters_mp_time_s),
            opt(m.tool_enters_mp_time_s),
            opt(m.hand_over_time_s),
            opt(m.waiting_time_s),
            opt(m.waiting_time_t),
            format!("{:.4}", m.final_hand_tool_distance_m),
            opt(m.hand_over_distance_m),
            opt(m.hand_over_sensed_distance_m),
            format!("{:.4}", m.min_body_distance_m),
            format!("{:.4}", m.min_ssm_margin_m),
            format!("{:.4}", m.tool_path_length_m),
            format!("{:.4}", m.max_tcp_speed_m_s),
            format!("{:.4}", m.max_joint_speed_fraction),
            format!("{:.4}", m.speed_capped_share),
            format!("{:.3}", m.tool_jerk_rms_m_s3),
        ];
        for st in [c.sensors, c.fusion, c.human, c.control, c.servo] {
            row.push(format!("{:.2}", st.median_us));
            row.push(format!("{:.2}", st.p99_us));
            row.push(format!("{:.2}", st.max_us));
        }
        row.push(r.violations.total().to_string());
        row.push(format!("\"{}\"", m.no_hand_over_reason));
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Writes `summary.json`, `summary.csv`, `resolved_scenario.toml` and
/// `runs/<name>/ticks.csv` into `out_dir` (created if needed). Returns the paths written.
///
/// # Errors
/// [`SimError::Io`] naming the file.
pub fn write_outputs(
    out_dir: &Path,
    prep: &PreparedExperiment,
    summary: &Summary,
) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(out_dir).map_err(|e| SimError::io(out_dir, e))?;
    let mut written = Vec::new();
    let p = out_dir.join("summary.json");
    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| SimError::io(&p, std::io::Error::other(e)))?;
    write(&p, &json)?;
    written.push(p);
    let p = out_dir.join("summary.csv");
    write(&p, &summary_csv(summary))?;
    written.push(p);
    let p = out_dir.join("resolved_scenario.toml");
    write(&p, &prep.scenario.to_toml_string()?)?;
    written.push(p);
    for r in &summary.runs {
        let d = out_dir.join("runs").join(&r.name);
        std::fs::create_dir_all(&d).map_err(|e| SimError::io(&d, e))?;
        let p = d.join("ticks.csv");
        write(&p, &ticks_csv(&r.ticks, prep.model.dof()))?;
        written.push(p);
    }
    Ok(written)
}

/// Translation (m) and rotation (deg) error between two poses.
pub fn pose_error(estimated: &Pose, truth: &Pose) -> (f64, f64) {
    let d = estimated.inverse() * truth;
    (d.translation.vector.norm(), d.rotation.angle().to_degrees())
}
