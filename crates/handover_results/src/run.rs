//! A run's result, the summary of an experiment, and the calibration check.

use handover_core::{Pose, Skeleton, TickRecord};
use serde::{Deserialize, Serialize};

use crate::checks::Violations;
use crate::findings::{Finding, findings};
use crate::metrics::RunMetrics;
use crate::prediction::PredictionCheck;

fn reactive_mode() -> String {
    "reactive".into()
}
use crate::timing::StageTimings;

/// What each virtual sensor delivered in one tick, in the world frame: sensor A, sensor B
/// (`None` when a sensor delivered nothing).
pub type SensorViews = [Option<Skeleton>; 2];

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
    /// Number of the meeting point, counting from 1 (MP1 … MPn, as the scenario's
    /// `tests[].meeting_point`); [`RunResult::meeting_index`] is its index in
    /// `workspace.meeting_spheres`.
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
    /// The controller mode of the run (`reactive`, `predictive`).
    #[serde(default = "reactive_mode")]
    pub controller_mode: String,
    /// The physics floor of the waiting time (s): the tool, at the TCP cap v_max from where
    /// it was at the reach onset, needs `(|p_e(onset) − p_h(stop)| − R_H) / v_max` to come
    /// within R_H of the hand's rest point, so the person waits at least that minus the
    /// reach duration T (0 when the tool could be there in time).
    #[serde(default)]
    pub wait_floor_s: Option<f64>,
    /// The reach prediction against the truth (predictive mode only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction: Option<PredictionCheck>,
    /// What the reader must know about the run that is not a violation: for example a
    /// recorded reach that cannot get to its meeting point by a horizontal placement.
    /// Omitted from `summary.json` when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// The ticks (not serialized into the summary).
    #[serde(skip)]
    pub ticks: Vec<TickRecord>,
    /// What each sensor delivered per tick, world frame (not serialized).
    #[serde(skip)]
    pub sensor_views: Vec<SensorViews>,
}

impl RunResult {
    /// The 0-based index of the run's sphere in `workspace.meeting_spheres`:
    /// `meeting_point − 1` (0 for a `meeting_point` of 0, which a scenario refuses).
    pub fn meeting_index(&self) -> usize {
        self.meeting_point.saturating_sub(1)
    }
}

/// The distinct [`RunResult::warnings`] of `runs`, in the order they first appear: the runs
/// of one test at several speeds share their placement warning, shown once.
pub fn distinct_warnings<'a>(runs: impl IntoIterator<Item = &'a RunResult>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for w in runs.into_iter().flat_map(|r| r.warnings.iter()) {
        if !out.contains(w) {
            out.push(w.clone());
        }
    }
    out
}

/// The content of `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Sensing mode, as named in the scenario (`virtual_kinects`, `ideal`).
    pub sensing: String,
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
    /// The reach prediction against the truth per set and fraction of T, over the runs with
    /// a prediction check (`prediction.csv`; empty without predictive runs).
    #[serde(default)]
    pub prediction_table: Vec<crate::prediction::PredictionRow>,
}

/// What a summary says about the experiment besides its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryHeader {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Sensing mode, as named in the scenario.
    pub sensing: String,
    /// Calibration of the virtual sensors, when it ran.
    pub calibration: Vec<CalibrationSummary>,
    /// The sets of tests, in scenario order (`recorded`, `minimum_jerk`).
    pub sets: Vec<String>,
    /// R_H (m), against which the hand-over distance is judged.
    pub hand_stop_distance_m: f64,
}

impl Summary {
    /// Builds the summary of `runs`: the findings of each set, the violations and the
    /// compute times summed over every run.
    pub fn new(header: SummaryHeader, runs: Vec<RunResult>) -> Self {
        let findings = header
            .sets
            .iter()
            .map(|s| (s.clone(), findings(&runs, s, header.hand_stop_distance_m)))
            .collect();
        let mut violations = Violations::default();
        for r in &runs {
            violations.add(&r.violations);
        }
        let compute_time_us = StageTimings::from_ticks(runs.iter().flat_map(|r| r.ticks.iter()));
        let prediction_table = crate::prediction::prediction_table(
            runs.iter()
                .filter_map(|r| r.prediction.as_ref().map(|c| (r.set.as_str(), c))),
        );
        Self {
            scenario: header.scenario,
            seed: header.seed,
            sensing: header.sensing,
            calibration: header.calibration,
            runs,
            findings,
            violations,
            compute_time_us,
            prediction_table,
        }
    }

    /// The runs of one set, in plan order.
    pub fn runs_of_set<'a>(&'a self, set: &'a str) -> impl Iterator<Item = &'a RunResult> + 'a {
        self.runs.iter().filter(move |r| r.set == set)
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

impl CalibrationSummary {
    /// The check of an estimated `world_from_sensor` against the true one.
    pub fn new(sensor: &str, estimated: &Pose, truth: &Pose, marker_fit_rms_m: f64) -> Self {
        let (translation_error_m, rotation_error_deg) = pose_error(estimated, truth);
        Self {
            sensor: sensor.to_owned(),
            translation_error_m,
            rotation_error_deg,
            marker_fit_rms_m,
        }
    }
}

/// Translation (m) and rotation (deg) error between two poses: `|t|` and the angle of
/// `estimated⁻¹ · truth`.
pub fn pose_error(estimated: &Pose, truth: &Pose) -> (f64, f64) {
    let d = estimated.inverse() * truth;
    (d.translation.vector.norm(), d.rotation.angle().to_degrees())
}
