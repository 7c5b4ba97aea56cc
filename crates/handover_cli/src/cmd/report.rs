//! Glue between the simulator's results and the report crate: the only place that sees
//! both, so neither library depends on the other. Every number comes from
//! `handover_results`; the report only draws.

use anyhow::Context;
use handover_report::{ReportMeta, render_all};
use handover_results::{RunResult, StageTimings, Summary, metrics_table};

/// Writes the figures, the HTML report and the MCAP replay for `summary` into `out`: the
/// first set of tests (the recorded reaches) at the top, every other set in `out/<set>/`.
pub(crate) fn write_report(
    out: &std::path::Path,
    prep: &handover_sim::PreparedExperiment,
    summary: &Summary,
) -> anyhow::Result<()> {
    let scenario_toml = prep.scenario.to_toml_string()?;
    for (k, (set, findings)) in summary.findings.iter().enumerate() {
        let dir = if k == 0 {
            out.to_path_buf()
        } else {
            out.join(set)
        };
        let runs: Vec<&RunResult> = summary.runs_of_set(set).collect();
        let meta = ReportMeta {
            title: format!(
                "handover: {} — set '{set}'{}",
                prep.scenario.name,
                if prep.scenario.faults.is_empty() {
                    ""
                } else {
                    " — with injected sensor faults (see [faults] in the scenario below)"
                }
            ),
            scenario_toml: scenario_toml.clone(),
            metrics: metrics_table(runs.iter().copied()),
            findings: findings.clone(),
            timing: StageTimings::from_ticks(runs.iter().flat_map(|r| r.ticks.iter())).table_rows(),
            render: Default::default(),
        };
        render_all(&dir, &prep.scenario.workspace, &runs, &meta)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
    }
    Ok(())
}
