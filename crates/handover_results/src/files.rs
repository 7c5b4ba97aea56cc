//! The files of an experiment: `summary.json`, `summary.csv`, `resolved_scenario.toml` and
//! `runs/<name>/ticks.csv`.

use std::path::{Path, PathBuf};

use handover_core::TickRecord;

use crate::error::ResultsError;
use crate::run::Summary;

fn write(path: &Path, text: &str) -> Result<(), ResultsError> {
    std::fs::write(path, text).map_err(|e| ResultsError::io(path, e))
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
        "sensed_distance_m",
        "true_min_body_distance_m",
        "hand_sigma_m",
        "phase",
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
        let opt6 = |v: Option<f64>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
        let _ = writeln!(
            s,
            ",{:.6},{:.6},{:.6},{},{},{},{},{},{:.6},{},{}",
            t.tcp_speed_m_s,
            t.min_body_distance_m,
            t.ssm_margin_m,
            t.status.name(),
            t.speed_capped,
            serde_json::to_value(t.fusion_status)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            fused,
            opt6(t.sensed_distance_m),
            t.true_min_body_distance_m,
            opt6(t.hand_sigma_m),
            t.phase.name()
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
        "run,set,test,source,speed_factor,reach_duration_s,hand_stop_time_s,hand_enters_mp_time_s,tool_enters_mp_time_s,hand_over_time_s,waiting_time_s,waiting_time_t,final_hand_tool_distance_m,hand_over_distance_m,hand_over_sensed_distance_m,min_body_distance_m,min_ssm_margin_m,tool_path_length_m,max_tcp_speed_m_s,max_joint_speed_fraction,speed_capped_share,tool_jerk_rms_m_s3,sensors_median_us,sensors_p99_us,sensors_max_us,fusion_median_us,fusion_p99_us,fusion_max_us,human_median_us,human_p99_us,human_max_us,control_median_us,control_p99_us,control_max_us,servo_median_us,servo_p99_us,servo_max_us,violations,no_hand_over_reason,hand_enters_os_time_s,min_hand_tool_distance_m,min_true_body_distance_m,max_stopping_distance_m,hand_over_hand_sigma_m,hand_too_close,body_too_close,controller_mode,wait_floor_s,wait_above_floor_s,tool_jerk_max_m_s3\n",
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
        row.push(opt(m.hand_enters_os_time_s));
        row.push(format!("{:.4}", m.min_hand_tool_distance_m));
        row.push(format!("{:.4}", m.min_true_body_distance_m));
        row.push(format!("{:.4}", m.max_stopping_distance_m));
        row.push(opt(m.hand_over_hand_sigma_m));
        row.push(r.violations.hand_too_close.to_string());
        row.push(r.violations.body_too_close.to_string());
        row.push(r.controller_mode.clone());
        row.push(opt(r.wait_floor_s));
        row.push(opt(m
            .waiting_time_s
            .zip(r.wait_floor_s)
            .map(|(w, f)| w - f)));
        row.push(format!("{:.3}", m.tool_jerk_max_m_s3));
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Writes `summary.json`, `summary.csv`, `prediction.csv` (when a run has a prediction
/// check), `resolved_scenario.toml` and `runs/<name>/ticks.csv` into `out_dir` (created if
/// needed). Returns the paths written.
///
/// Write into an [`crate::AtomicDir`] so that a failure leaves nothing behind.
///
/// # Errors
/// [`ResultsError::Io`] naming the file; [`ResultsError::Output`] for a run name that is not
/// a plain file name.
pub fn write_outputs(
    out_dir: &Path,
    summary: &Summary,
    resolved_scenario_toml: &str,
    dof: usize,
) -> Result<Vec<PathBuf>, ResultsError> {
    std::fs::create_dir_all(out_dir).map_err(|e| ResultsError::io(out_dir, e))?;
    let mut written = Vec::new();
    let p = out_dir.join("summary.json");
    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| ResultsError::io(&p, std::io::Error::other(e)))?;
    write(&p, &json)?;
    written.push(p);
    let p = out_dir.join("summary.csv");
    write(&p, &summary_csv(summary))?;
    written.push(p);
    let checks: Vec<(&str, &crate::prediction::PredictionCheck)> = summary
        .runs
        .iter()
        .filter_map(|r| r.prediction.as_ref().map(|c| (r.set.as_str(), c)))
        .collect();
    if !checks.is_empty() {
        let p = out_dir.join("prediction.csv");
        write(
            &p,
            &crate::prediction::prediction_csv(&crate::prediction::prediction_table(checks)),
        )?;
        written.push(p);
    }
    let p = out_dir.join("resolved_scenario.toml");
    write(&p, resolved_scenario_toml)?;
    written.push(p);
    for r in &summary.runs {
        handover_core::names::check_file_name(&r.name).map_err(|reason| ResultsError::Output {
            path: out_dir.join("runs"),
            reason: format!("run name: {reason}"),
        })?;
        let d = out_dir.join("runs").join(&r.name);
        std::fs::create_dir_all(&d).map_err(|e| ResultsError::io(&d, e))?;
        let p = d.join("ticks.csv");
        write(&p, &ticks_csv(&r.ticks, dof))?;
        written.push(p);
    }
    Ok(written)
}
