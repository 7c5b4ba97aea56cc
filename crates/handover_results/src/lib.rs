//! The numbers of a run, in one place.
//!
//! The simulator runs; this crate says what the run's ticks mean, once, and every consumer
//! (the summary files, the command line, the report's figures and tables) reads it:
//! - [`metrics`]: events (hand enters V_OS and V_MP, hand-over, waiting time) and metrics of
//!   one run ([`RunMetrics`], computed by [`compute_metrics`]);
//! - [`checks`]: the safety invariants checked on every tick ([`Violations`]);
//! - [`mod@findings`]: the paper's claims with the paper's numbers ([`PaperRange`]), ours and
//!   a [`Verdict`] ([`Finding`]);
//! - [`timing`]: per-stage compute time ([`StageTimings`]) beside the paper's Table 2;
//! - [`run`]: a run's result ([`RunResult`]) and the experiment's [`Summary`];
//! - [`table`]: the report's metrics table; [`files`]: `summary.json`, `summary.csv`,
//!   `ticks.csv`.
//!
//! # Units
//! SI everywhere; positions in the world frame F_R (robot base, z up).
#![warn(missing_docs)]

pub mod checks;
mod error;
pub mod files;
pub mod findings;
pub mod metrics;
pub mod output;
mod polyline;
pub mod prediction;
pub mod run;
pub mod table;
pub mod test_support;
pub mod timing;

pub use checks::{
    HAND_CLEARANCE_MARGIN_M, MIN_BODY_CLEARANCE_M, SafetyLimits, TCP_CAP_TOLERANCE, Violations,
    check_tick,
};
pub use error::ResultsError;
pub use files::{summary_csv, ticks_csv, ticks_csv_header, write_outputs};
pub use findings::{
    Finding, HAND_OVER_DISTANCE_TOLERANCE_M, HAND_OVER_SPREAD_LIMIT_M, NearTest,
    PAPER_READING_TOLERANCE_T, PAPER_WORST_WAIT_T, PATH_DEVIATION_LIMIT_M, PaperCell, PaperRange,
    SsmMarginSummary, Verdict, WaitCell, WaitRow, WaitTable, WaitTrend, findings, path_deviation_m,
    ssm_margin_summary, wait_table,
};
pub use metrics::{MetricsContext, RunMetrics, STOPPED_SPEED_M_S, compute_metrics};
pub use output::{AtomicDir, AtomicFile, OUTPUT_MARKER, check_output_not_input};
pub use prediction::{
    PREDICTION_FRACTIONS, PredictionCheck, PredictionRow, PredictionSample, median, prediction_csv,
    prediction_table,
};
pub use run::{
    CalibrationSummary, RunResult, SensorViews, Summary, SummaryHeader, distinct_warnings,
    pose_error,
};
pub use table::{MetricsTable, metrics_table};
pub use timing::{StageTimings, TimingRow, TimingStats};
