//! Glue between the simulator's results and the report crate: the only place that sees
//! both, so neither library depends on the other. Every number comes from
//! `handover_results`; the report only draws.

use anyhow::Context;
use handover_report::{PageLink, ReportMeta, render_all};
use handover_results::{RunResult, StageTimings, Summary, median, metrics_table};

/// Writes the figures, the HTML report and the MCAP replay for `summary` into `out`: the
/// first set of tests (the recorded reaches) at the top, every other set in `out/<set>/`.
pub(crate) fn write_report(
    out: &std::path::Path,
    prep: &handover_sim::PreparedExperiment,
    summary: &Summary,
) -> anyhow::Result<()> {
    let scenario_toml = prep.scenario.to_toml_string()?;
    let sets: Vec<&str> = summary.findings.iter().map(|(s, _)| s.as_str()).collect();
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
            links: page_links(out, summary, &sets, Some(k)),
        };
        render_all(&dir, &prep.scenario.workspace, &runs, &meta)
            .with_context(|| format!("writing the report into {}", dir.display()))?;
    }
    write_modes_page(out, summary, &page_links(out, summary, &sets, None))?;
    Ok(())
}

/// The links of a page, relative to its folder: of the report of set `sets[k]` (`this =
/// Some(k)`; in `out` for the first set, in `out/<set>/` for the others) or of `modes.html`
/// (`None`, in `out`). They are the run's files that exist in `out` when the page is written
/// (`summary.csv`, `summary.json`, `prediction.csv`, `resolved_scenario.toml`), `modes.html`
/// when it is written (from the reports), and every set's report but the page itself.
fn page_links(
    out: &std::path::Path,
    summary: &Summary,
    sets: &[&str],
    this: Option<usize>,
) -> Vec<PageLink> {
    let up = if this.is_some_and(|k| k > 0) {
        "../"
    } else {
        ""
    };
    let mut links = Vec::new();
    for (file, label) in [
        ("summary.csv", "every run, every column (CSV)"),
        ("summary.json", "summary, findings and runs (JSON)"),
        ("prediction.csv", "reach prediction against the truth (CSV)"),
        ("resolved_scenario.toml", "the scenario as run (TOML)"),
    ] {
        if out.join(file).is_file() {
            links.push(PageLink::new(format!("{up}{file}"), label));
        }
    }
    if this.is_some() && has_both_modes(summary) {
        links.push(PageLink::new(
            format!("{up}modes.html"),
            "the reactive and predictive modes side by side",
        ));
    }
    for (j, set) in sets.iter().enumerate() {
        if this != Some(j) {
            let page = if j == 0 {
                format!("{up}report.html")
            } else {
                format!("{up}{set}/report.html")
            };
            links.push(PageLink::new(page, format!("the report of set '{set}'")));
        }
    }
    links
}

/// Pixel size (width, height) of `wait_modes.png`.
const MODES_FIGURE_PX: (u32, u32) = (1400, 620);

/// Whether the summary has runs of both controller modes (then `modes.html` is written).
fn has_both_modes(summary: &Summary) -> bool {
    let has = |m: &str| summary.runs.iter().any(|r| r.controller_mode == m);
    has("reactive") && has("predictive")
}

/// The two controller modes side by side (issue 15), when the summary has both: the figure
/// `wait_modes.png`/`.svg` (waiting time / T against the speed factor, reactive beside
/// predictive) and the page `modes.html` with it, the median waits, the jerk per mode and the
/// prediction table (`prediction.csv`'s), and `links` to the run's other files and pages.
fn write_modes_page(
    out: &std::path::Path,
    summary: &Summary,
    links: &[PageLink],
) -> anyhow::Result<()> {
    use handover_report::{base64, escape, links_html, offline_page};
    let runs: Vec<&RunResult> = summary.runs.iter().collect();
    if !has_both_modes(summary) {
        return Ok(());
    }
    let png = out.join("wait_modes.png");
    handover_report::wait_vs_speed_by_mode(
        &runs,
        &png,
        Some(&out.join("wait_modes.svg")),
        MODES_FIGURE_PX,
    )
    .with_context(|| format!("drawing {}", png.display()))?;
    let mut rows = String::new();
    for mode in ["reactive", "predictive"] {
        let of: Vec<&&RunResult> = runs.iter().filter(|r| r.controller_mode == mode).collect();
        let waits: Vec<f64> = of.iter().filter_map(|r| r.metrics.waiting_time_s).collect();
        let at1: Vec<f64> = of
            .iter()
            .filter(|r| r.speed_factor == 1.0)
            .filter_map(|r| r.metrics.waiting_time_t)
            .collect();
        let jerk_rms = median(of.iter().map(|r| r.metrics.tool_jerk_rms_m_s3).collect());
        let jerk_max = of
            .iter()
            .map(|r| r.metrics.tool_jerk_max_m_s3)
            .fold(0.0, f64::max);
        let viol: usize = of.iter().map(|r| r.violations.total()).sum();
        rows.push_str(&format!(
            "<tr><td>{mode}</td><td>{}</td><td>{}/{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.1}</td><td>{:.0}</td><td>{viol}</td></tr>\n",
            of.len(),
            waits.len(),
            of.len(),
            median(waits.clone()).unwrap_or(f64::NAN),
            at1.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            jerk_rms.unwrap_or(f64::NAN),
            jerk_max,
        ));
    }
    let checks: Vec<(&str, &handover_results::PredictionCheck)> = runs
        .iter()
        .filter_map(|r| r.prediction.as_ref().map(|c| (r.set.as_str(), c)))
        .collect();
    let mut pred = String::new();
    let mm = |v: Option<f64>| v.map_or("—".into(), |x| format!("{:.0}", x * 1e3));
    let sec = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.2}"));
    for r in handover_results::prediction_table(checks) {
        pred.push_str(&format!(
            "<tr><td>{}</td><td>{:.0} %</td><td>{}/{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&r.set),
            r.fraction * 100.0,
            r.predicted,
            r.runs,
            mm(r.endpoint_median_m),
            mm(r.endpoint_max_m),
            mm(r.with_prior_median_m),
            mm(r.with_prior_max_m),
            sec(r.arrival_median_abs_s),
            sec(r.arrival_max_abs_s),
            r.sphere_correct_share.map_or("—".into(), |x| format!("{:.0} %", x * 100.0)),
            r.with_prior_within_2_sigma_share
                .map_or("—".into(), |x| format!("{:.0} %", x * 100.0)),
        ));
    }
    let img = std::fs::read(&png).with_context(|| format!("reading {}", png.display()))?;
    let mut files = links.to_vec();
    files.push(PageLink::new("wait_modes.png", "the figure (PNG)"));
    if out.join("wait_modes.svg").is_file() {
        files.push(PageLink::new("wait_modes.svg", "the figure (SVG)"));
    }
    let body = format!(
        "<h1>The two controller modes side by side</h1>\n\
<p>The paper's reactive law and the predictive mode (ready pose, online minimum-jerk reach prediction, motion toward the predicted hand-over point) on the same people; every limit and truth-based check applies to both. Per-run numbers: <code>summary.csv</code> (<code>controller_mode</code>, <code>wait_floor_s</code>, <code>wait_above_floor_s</code>, <code>tool_jerk_rms_m_s3</code>, <code>tool_jerk_max_m_s3</code>). Self-check: <span id=\"check-status\">script not run</span>.</p>\n\
{links}\
<figure><img data-id=\"wait_modes\" alt=\"waiting time against speed, both modes\" width=\"{w}\" height=\"{h}\" src=\"data:image/png;base64,{img}\"></figure>\n\
<h2>Waiting time, jerk and violations per mode</h2><div class=\"table-wrap\"><table><tr><th>mode</th><th>runs</th><th>hand-overs</th><th>median wait (s)</th><th>largest wait at 1.0 T (T)</th><th>median RMS tool jerk (m/s³)</th><th>largest tool jerk (m/s³)</th><th>violations</th></tr>\n{rows}</table></div>\n\
<h2>Reach prediction against the truth (predictive runs)</h2><p>Endpoint error of the minimum-jerk fit alone and with the meeting spheres as a prior, at 25, 50 and 75 % of the reach duration T after the onset, and how often the error with the prior was within twice the predictor's own σ of it (<code>prediction.csv</code>, <code>summary.json</code> <code>prediction_table</code>).</p>\n\
<div class=\"table-wrap\"><table><tr><th>set</th><th>at</th><th>predicted</th><th>endpoint median (mm)</th><th>endpoint max (mm)</th><th>with prior median (mm)</th><th>with prior max (mm)</th><th>median |arrival error| (s)</th><th>largest |arrival error| (s)</th><th>right sphere</th><th>with prior within 2 σ</th></tr>\n{pred}</table></div>\n",
        links = links_html(&files),
        img = base64(&img),
        w = MODES_FIGURE_PX.0,
        h = MODES_FIGURE_PX.1,
    );
    let html = offline_page("handover: reactive and predictive modes", &body);
    let page = out.join("modes.html");
    std::fs::write(&page, html).with_context(|| format!("writing {}", page.display()))?;
    Ok(())
}
