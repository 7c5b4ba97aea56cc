//! The page's layout and its headless-browser check.
//!
//! `page_layout_*`: the order of the sections and the shape of the run tables, read from the
//! HTML text. `headless_check_*`: `.ci/check_report.sh` in headless Chromium at a 1400 px
//! window passes a real page of 40 runs × every metrics column with long source strings, and
//! fails each deliberately broken page (a missing file, overflow of the document, overflow
//! inside a table container, a table before the findings, a link without a target). Without
//! `/usr/bin/chromium` the browser test is skipped, except in CI (`CI` set), where it fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use handover_core::Workspace;
use handover_report::synthetic::{SyntheticSpec, synthetic_experiment, synthetic_meta};
use handover_report::{
    FigureFile, FigureKind, HtmlInput, MetricsTable, PageLink, RUN_TABLE_MAX_COLUMNS,
    RenderOptions, ReportMeta, offline_page, report_html, timing_figure,
};

/// A long source string like the recorded sets' (file, reach, hand, resampling).
fn long_source(k: usize) -> String {
    format!(
        "recording data/recordings/participant_{k:02}_session_long_name/skeleton_track_{k:02}.csv, reach {} of 5 (right hand), resampled to 30 Hz and time-scaled, placed behind the table edge",
        k % 5 + 1
    )
}

/// The synthetic runs' tables with the metrics widened to 40 rows (each run twice) whose
/// sources are 4 long strings.
fn wide_meta() -> ReportMeta {
    let ws = Workspace::default();
    let spec = SyntheticSpec::quick();
    let runs = synthetic_experiment(&ws, &spec);
    let mut meta = synthetic_meta(&ws, &spec, &runs, RenderOptions::small());
    let src = meta
        .metrics
        .headers
        .iter()
        .position(|h| h == "source")
        .expect("the metrics table has a source column");
    let mut rows = Vec::new();
    for copy in 0..2 {
        for (i, r) in meta.metrics.rows.iter().enumerate() {
            let mut r = r.clone();
            r[0] = format!("{}_copy{copy}", r[0]);
            r[src] = long_source(i % 4);
            rows.push(r);
        }
    }
    meta.metrics = MetricsTable {
        headers: meta.metrics.headers.clone(),
        rows,
    };
    meta
}

/// Writes `report.html` of `meta` into `dir` with one real figure and `links`.
fn write_report(dir: &Path, meta: &ReportMeta, links: &[PageLink]) {
    std::fs::create_dir_all(dir).unwrap();
    let png = dir.join("table2_timing.png");
    let size = (480, 320);
    let series = timing_figure(&meta.timing, &png, None, size).unwrap();
    let figures = [FigureFile {
        id: "table2_timing".into(),
        caption: "timing".into(),
        kind: FigureKind::Chart,
        raster: png,
        svg: None,
        size_px: size,
        series,
        frames: 1,
    }];
    let html = report_html(
        dir,
        &HtmlInput {
            title: "page test",
            scenario_toml: &format!("name = \"{}\"\n", "x".repeat(400)),
            metrics: &meta.metrics,
            findings: &meta.findings,
            timing: &meta.timing,
            figures: &figures,
            replay_file: "replay.mcap",
            embed_images: true,
            links,
            warnings: &[],
        },
    )
    .unwrap();
    std::fs::write(dir.join("replay.mcap"), b"not a real replay").unwrap();
    std::fs::write(dir.join("report.html"), html).unwrap();
}

/// A tiny PNG (1 × 1, one grey pixel), so hand-written pages have an image that decodes.
const PIXEL_PNG: &str =
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAAAAAA6fptVAAAACklEQVR4nGNoAAAAggCBd81ytgAAAABJRU5ErkJggg==";

/// A page built by [`offline_page`] with `body` and an image that decodes.
fn hand_written(dir: &Path, body: &str) {
    std::fs::create_dir_all(dir).unwrap();
    let body = format!(
        "<img data-id=\"pixel\" alt=\"pixel\" src=\"data:image/png;base64,{PIXEL_PNG}\">\n{body}"
    );
    std::fs::write(dir.join("report.html"), offline_page("hand-written", &body)).unwrap();
}

#[test]
fn page_layout_findings_first_tables_split_sources_once_scenario_last() {
    let dir = tempfile::tempdir().unwrap();
    let meta = wide_meta();
    write_report(dir.path(), &meta, &[PageLink::new("summary.csv", "CSV")]);
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    let at = |needle: &str| {
        html.find(needle)
            .unwrap_or_else(|| panic!("page lacks {needle}"))
    };
    // Findings, figures, runs, scenario: in this order; the scenario collapsed.
    assert!(at("<a href=\"summary.csv\">") < at("<section id=\"findings\">"));
    assert!(at("<section id=\"findings\">") < at("<figure"));
    assert!(at("<figure") < at("<table class=\"runs\">"));
    assert!(at("<table class=\"runs\">") < at("<details id=\"scenario\">"));
    assert!(!html[..at("<section id=\"findings\">")].contains("<table"));
    assert!(!html[at("<details id=\"scenario\">")..].contains("<table"));
    // Every long source once, in the legend; the rows refer to it.
    for k in 0..4 {
        let s = handover_report::escape(&long_source(k));
        assert_eq!(html.matches(&s).count(), 1, "source {k}");
        assert!(html.contains(&format!("<li id=\"source-{}\">", k + 1)));
    }
    assert!(!html.contains("id=\"source-5\""));
    // The run tables: no more than RUN_TABLE_MAX_COLUMNS columns each, every metrics column
    // in one of them, every run in each.
    let tables: Vec<&str> = html
        .split("<table class=\"runs\">")
        .skip(1)
        .map(|t| &t[..t.find("</table>").unwrap()])
        .collect();
    assert_eq!(
        tables.len(),
        (meta.metrics.headers.len() - 1).div_ceil(RUN_TABLE_MAX_COLUMNS - 1)
    );
    let mut shown = std::collections::BTreeSet::new();
    for t in &tables {
        let head = &t[..t.find("</thead>").unwrap()];
        let n = head.matches("<th>").count();
        assert!(n <= RUN_TABLE_MAX_COLUMNS, "{n} columns");
        assert!(head.contains("<th>run</th>"));
        for h in &meta.metrics.headers {
            if head.contains(&format!("<th>{}</th>", handover_report::escape(h))) {
                shown.insert(h.clone());
            }
        }
        assert_eq!(t.matches("<tr>").count(), 1 + meta.metrics.rows.len());
    }
    assert_eq!(shown.len(), meta.metrics.headers.len());
    assert_eq!(
        html.matches("<a href=\"#source-").count(),
        meta.metrics.rows.len()
    );
}

/// `/usr/bin/chromium`, or `None` (skip) outside CI; in CI its absence is a failure.
fn chromium_or_skip() -> Option<PathBuf> {
    let p = PathBuf::from("/usr/bin/chromium");
    if p.is_file() {
        return Some(p);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but /usr/bin/chromium is missing (.ci/check_report.sh --ensure-chromium installs it)"
    );
    eprintln!("skipped: /usr/bin/chromium is missing (outside CI)");
    None
}

/// Runs `.ci/check_report.sh dir`: (passed, stdout + stderr).
fn check(dir: &Path) -> (bool, String) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.ci/check_report.sh");
    let scratch = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg(&script)
        .arg(dir)
        .env("CHECK_REPORT_OUT", scratch.path())
        .env("CHECK_REPORT_SCREENSHOT", "0")
        .output()
        .unwrap();
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

#[test]
fn headless_check_passes_the_real_page_and_fails_each_broken_one() {
    if chromium_or_skip().is_none() {
        return;
    }
    let root = tempfile::tempdir().unwrap();
    let meta = wide_meta();

    // The real page: 40 runs, every metrics column, links to a file, a sub-report and back.
    let good = root.path().join("good");
    let links = [
        PageLink::new("summary.csv", "every run (CSV)"),
        PageLink::new("sub/report.html", "the report of set 'sub'"),
    ];
    write_report(&good, &meta, &links);
    std::fs::write(good.join("summary.csv"), "run\n").unwrap();
    write_report(
        &good.join("sub"),
        &meta,
        &[
            PageLink::new("../summary.csv", ""),
            PageLink::new("../report.html", "top"),
        ],
    );
    // The same page with the linked file missing.
    let missing = root.path().join("missing");
    write_report(&missing, &meta, &links);
    write_report(&missing.join("sub"), &meta, &[]);

    let findings = "<section id=\"findings\"><h2>findings</h2></section>";
    let broken: [(&str, String, &str); 4] = [
        (
            "wide_document",
            format!("{findings}<div style=\"width:2000px\">wide</div>"),
            "px window: document:",
        ),
        (
            "wide_in_container",
            format!(
                "{findings}<div class=\"table-wrap\"><table><tr><td style=\"white-space:nowrap\">{}</td></tr></table></div>",
                "a long cell ".repeat(200)
            ),
            "px window: div.table-wrap:",
        ),
        (
            "table_first",
            format!("<table class=\"runs\"><tr><td>1</td></tr></table>{findings}"),
            "a table comes before the findings section",
        ),
        (
            "dangling_anchor",
            format!("{findings}<a href=\"#nowhere\">[9]</a>"),
            "links without a target or to the network: #nowhere",
        ),
    ];
    for (name, body, _) in &broken {
        hand_written(&root.path().join(name), body);
    }

    // The browser runs wait mostly on start-up: run them side by side.
    let results: Vec<(String, (bool, String))> = std::thread::scope(|s| {
        let mut jobs = vec![
            ("good".to_string(), s.spawn(|| check(&good))),
            ("missing".to_string(), s.spawn(|| check(&missing))),
        ];
        for (name, _, _) in &broken {
            let dir = root.path().join(name);
            jobs.push((name.to_string(), s.spawn(move || check(&dir))));
        }
        jobs.into_iter()
            .map(|(n, j)| (n, j.join().unwrap()))
            .collect()
    });
    let by = |n: &str| &results.iter().find(|(m, _)| m == n).unwrap().1;

    let (ok, log) = by("good");
    assert!(*ok, "the real page fails the check:\n{log}");
    assert!(log.contains("OK, 2 pages"), "{log}");
    // The window is 1400 px wide; the page's width is that less a scrollbar, if any.
    let px: u32 = log
        .split("report.html OK at ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no width in {log}"));
    assert!((1360..=1400).contains(&px), "checked at {px} px:\n{log}");

    let (ok, log) = by("missing");
    assert!(!*ok, "a missing linked file passes:\n{log}");
    assert!(
        log.contains("links to files that do not exist")
            && log.contains(&format!("{}", missing.join("summary.csv").display())),
        "{log}"
    );
    assert!(log.contains("sub/report.html OK"), "{log}");

    for (name, _, expect) in &broken {
        let (ok, log) = by(name);
        assert!(!*ok, "{name} passes the check:\n{log}");
        assert!(
            log.contains(expect),
            "{name}: expected '{expect}' in:\n{log}"
        );
        eprintln!("{name}:\n{log}");
    }
}
