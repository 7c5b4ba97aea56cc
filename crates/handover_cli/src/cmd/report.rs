//! Glue between the simulator's results and the report crate: the only place that sees
//! both, so neither library depends on the other.

use anyhow::Context;
use handover_report::{
    MetricsTable, ReportMeta, RunView, SceneGeometry, SensorViews, TableBox, render_all,
};

/// The scene of the experiment, for the figures.
fn scene(prep: &handover_sim::PreparedExperiment) -> SceneGeometry {
    let p = &prep.params;
    let w = &prep.scenario.workspace;
    let (c, s) = (w.table_center_m, w.table_size_m);
    SceneGeometry {
        os_center_m: p.operational_sphere.center.coords.into(),
        os_radius_m: p.operational_sphere.radius_m,
        meeting_points_m: prep.scenario.controller.meeting_points_m.clone(),
        mp_radius_m: p.meeting_spheres.first().map(|m| m.radius_m).unwrap_or(0.2),
        hand_stop_distance_m: p.hand_stop_distance_m,
        table: Some(TableBox {
            min_m: [c[0] - s[0] / 2.0, c[1] - s[1] / 2.0, c[2] - 0.04],
            max_m: [c[0] + s[0] / 2.0, c[1] + s[1] / 2.0, c[2]],
        }),
    }
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

/// Our metrics table (one row per run of the set).
fn metrics(runs: &[&handover_sim::RunResult]) -> MetricsTable {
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
        "min robot–body (m)",
        "min SSM margin (m)",
        "tool path (m)",
        "max TCP speed (m/s)",
        "max joint speed / limit",
        "speed-capped ticks",
        "tool jerk RMS (m/s³)",
    ];
    let rows = runs
        .iter()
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
                format!("{:.3}", m.min_ssm_margin_m),
                format!("{:.3}", m.tool_path_length_m),
                format!("{:.3}", m.max_tcp_speed_m_s),
                format!("{:.2}", m.max_joint_speed_fraction),
                format!("{:.0} %", m.speed_capped_share * 100.0),
                format!("{:.2}", m.tool_jerk_rms_m_s3),
            ]
        })
        .collect();
    MetricsTable {
        headers: headers.iter().map(|h| h.to_string()).collect(),
        rows,
    }
}

/// Writes the figures, the HTML report and the MCAP replay for `summary` into `out`: the
/// first set of tests (the recorded reaches) at the top, every other set in `out/<set>/`.
pub(crate) fn write_report(
    out: &std::path::Path,
    prep: &handover_sim::PreparedExperiment,
    summary: &handover_sim::Summary,
) -> anyhow::Result<()> {
    let scene = scene(prep);
    let scenario_toml = prep.scenario.to_toml_string()?;
    let views: Vec<Vec<SensorViews>> = summary
        .runs
        .iter()
        .map(|r| {
            r.sensor_views
                .iter()
                .map(|[a, b]| SensorViews { a: *a, b: *b })
                .collect()
        })
        .collect();
    for (k, (set, findings)) in summary.findings.iter().enumerate() {
        let dir = if k == 0 {
            out.to_path_buf()
        } else {
            out.join(set)
        };
        let mut chosen = Vec::new();
        let mut run_views = Vec::new();
        for (i, r) in summary.runs.iter().enumerate() {
            if &r.set != set {
                continue;
            }
            chosen.push(r);
            run_views.push(RunView {
                name: r.name.clone(),
                test_index: r.meeting_point + 1,
                speed_factor: r.speed_factor,
                reach_duration_s: r.metrics.reach_duration_s,
                hand_stop_time_s: r.metrics.hand_stop_time_s,
                hand_over_time_s: r.metrics.hand_over_time_s,
                ticks: &r.ticks,
                sensor_views: &views[i],
            });
        }
        let meta = ReportMeta {
            title: format!("handover: {} — set '{set}'", prep.scenario.name),
            scenario_toml: scenario_toml.clone(),
            metrics: Some(metrics(&chosen)),
            findings: Some(
                findings
                    .iter()
                    .map(|f| handover_report::Finding {
                        claim: format!(
                            "{} [{}]",
                            f.claim,
                            if f.reproduced {
                                "reproduced"
                            } else {
                                "differs"
                            }
                        ),
                        paper: f.paper.clone(),
                        ours: f.ours.clone(),
                    })
                    .collect(),
            ),
            timing: None,
            render: Default::default(),
        };
        render_all(&dir, &scene, &run_views, &meta)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
    }
    Ok(())
}
