//! The simulator: scenarios, the tick pipeline, the paper's experiment, metrics.
//!
//! # Concepts
//! - A [`Scenario`] (TOML) holds everything an experiment needs; [`Scenario::paper_protocol`]
//!   is the embedded default: the paper's four tests on real recorded reaches, plus the same
//!   four on minimum-jerk reaches, each at the five speed factors 0.6, 0.8, 1, 1.3, 1.6 × T.
//! - [`prepare`] builds the robot, the controller parameters, the two virtual sensors (and
//!   calibrates them from rendered marker clouds, as the paper does at initialisation) and
//!   the human motion of each test.
//! - [`FaultsConfig`] (scenario table `[faults]`) injects reproducible faults into each
//!   virtual sensor's views (`handover_perception::faults`): blind sensors, outages, frozen
//!   frames, outliers, jumps, swap bursts, extra noise, latency and jitter, calibration error.
//! - A [`Pipeline`] runs one tick in the paper's order; [`PreparedExperiment::run_all`] runs
//!   every test at every speed in parallel, deterministically.
//! - A [`Campaign`] ([`CampaignSpec`], `handover sweep`) prepares a scenario once and runs
//!   many cases of it: fault cells × seeds × tests × speeds, with random shifts of the
//!   person, one CSV row per case.
//! - [`PreparedExperiment::run_summary`] gives a [`handover_results::Summary`]: what the
//!   ticks mean (metrics, safety checks, findings, timing) is computed once, in
//!   `handover_results`, which also writes `summary.json`, `summary.csv` and `ticks.csv`.
//!
//! # Units
//! SI everywhere; the world frame is F_R at the robot base, z up.
#![warn(missing_docs)]

mod campaign;
mod defaults;
mod embedded;
mod error;
mod experiment;
mod human;
mod pipeline;
mod prepare;
mod ready_point;
mod scenario;
mod standing;

pub use campaign::{
    Campaign, CampaignSpec, CampaignSummary, Case, CaseRow, CellSpec, CellSummary,
    MAX_CAMPAIGN_CASES, MAX_OFFSET_M, RUNS_CSV_COLUMNS, RandomSpec, SUMMARY_CSV_COLUMNS, SeedRange,
    ViolationCounts, campaign_summary, parse_runs_csv, runs_csv, summary_csv,
};
pub use defaults::{PREDICTIVE_SUFFIX, SYNTHETIC_REACH_DURATION_S, predictive_copy};
pub use embedded::{EMBEDDED_PREFIX, EMBEDDED_RECORDINGS, embedded_recording};
pub use error::SimError;
pub use experiment::{PreparedExperiment, RunPlan, RunVariant, physics_wait_floor_s};
pub use human::{
    HumanMotion, MIN_OUTGOING_M, OutgoingReach, PreparedRecording, outgoing_reaches,
    prepare_recording, recorded_motion, recording_text, synthetic_motion, true_hand,
};
pub use pipeline::{
    Clock, Pipeline, Sensed, SensedControl, SensorRig, SensorSetup, SimClock, TickCore,
    true_min_body_distance_m,
};
pub use prepare::{longest_run_s, prepare, prepare_from, prepare_robot, prepare_robot_from};
pub use scenario::{
    FaultsConfig, HumanSource, PlacementRule, RecordingFormat, RobotConfig, Scenario, Sensing,
    ServoConfig, TestConfig,
};
pub use standing::{
    ANKLE_HEIGHT_FRACTION, FOREARM_FRACTION, HIP_HEIGHT_FRACTION, LEG_BELOW_HIP_M,
    MIN_ANKLE_FRAME_FRACTION, MOVED_BACK_REPORT_M, PLACEMENT_TOLERANCE_M, SHOULDER_HEIGHT_FRACTION,
    StandingPlacement, TABLE_HEIGHT_M, TRUNK_CLEARANCE_M, TRUNK_WINDOW_BEFORE_ONSET_S,
    UPPER_ARM_FRACTION, drop_lost_legs, stand_person,
};
