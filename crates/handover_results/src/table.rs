//! The tables of the report, already formatted: what the page shows, computed here so the
//! report only draws.

use serde::{Deserialize, Serialize};

use crate::run::RunResult;

/// A table for the HTML page: headers and rows of already formatted cells.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MetricsTable {
    /// Column headers, with units (`waiting (s)`).
    pub headers: Vec<String>,
    /// Rows of cells; each row has as many cells as there are headers.
    pub rows: Vec<Vec<String>>,
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

/// The metrics table of the report: one row per run, every number from [`RunResult::metrics`].
pub fn metrics_table<'a>(runs: impl IntoIterator<Item = &'a RunResult>) -> MetricsTable {
    let headers = [
        "run",
        "source",
        "speed (× T)",
        "T (s)",
        "hand stops (s)",
        "hand in V_MP (s)",
        "tool in V_MP (s)",
        "hand-over (s)",
        "waiting (s)",
        "waiting (T)",
        "hand–tool at hand-over (m)",
        "min robot–sensed body (m)",
        "min robot–true body (m)",
        "σ_hand at hand-over (m)",
        "stopping distance (m)",
        "min SSM margin (m)",
        "tool path (m)",
        "max TCP speed (m/s)",
        "max joint speed / limit",
        "speed-capped ticks",
        "tool jerk RMS (m/s³)",
        "violations (truth)",
    ];
    let rows = runs
        .into_iter()
        .map(|r| {
            let m = &r.metrics;
            vec![
                r.name.clone(),
                r.source.clone(),
                format!("{}", r.speed_factor),
                format!("{:.2}", m.reach_duration_s),
                format!("{:.2}", m.hand_stop_time_s),
                cell(m.hand_enters_mp_time_s, 2),
                cell(m.tool_enters_mp_time_s, 2),
                if m.hand_over_time_s.is_some() {
                    cell(m.hand_over_time_s, 2)
                } else {
                    format!("none: {}", m.no_hand_over_reason)
                },
                cell(m.waiting_time_s, 2),
                cell(m.waiting_time_t, 2),
                cell(m.hand_over_distance_m, 3),
                format!("{:.3}", m.min_body_distance_m),
                format!("{:.3}", m.min_true_body_distance_m),
                cell(m.hand_over_hand_sigma_m, 3),
                format!("{:.3}", m.max_stopping_distance_m),
                format!("{:.3}", m.min_ssm_margin_m),
                format!("{:.3}", m.tool_path_length_m),
                format!("{:.3}", m.max_tcp_speed_m_s),
                format!("{:.2}", m.max_joint_speed_fraction),
                format!("{:.0} %", m.speed_capped_share * 100.0),
                format!("{:.2}", m.tool_jerk_rms_m_s3),
                r.violations.total().to_string(),
            ]
        })
        .collect();
    MetricsTable {
        headers: headers.iter().map(|h| h.to_string()).collect(),
        rows,
    }
}
