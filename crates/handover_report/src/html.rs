//! The one-page offline HTML report.
//!
//! Everything is embedded (images as `data:` URIs, inline CSS and script) or, with
//! [`crate::RenderOptions::embed_images`] off, referenced by relative file names beside the
//! page. No network resource is referenced.
//!
//! The page reads top to bottom: the paper's findings and ours (`<section id="findings">`),
//! the figures, the tables of runs (`<table class="runs">`, split into column groups of at
//! most [`RUN_TABLE_MAX_COLUMNS`] so that they fit a 1400 px window; the long `source`
//! strings in one numbered legend the rows refer to as `[1]`, `[2]`, …), the processing
//! times, the replay, and the scenario TOML collapsed at the end.
//!
//! A small inline script (the same in every page built by [`offline_page`]) checks the page
//! after load and records the result for headless checks (`.ci/check_report.sh`) on `<body>`:
//!
//! | attribute | meaning |
//! |---|---|
//! | `data-report-ok` | `true` when every check below passed, else `false` |
//! | `data-images`, `data-bad-images` | image count; `data-id`s of images that did not decode (`complete && naturalWidth > 0`) |
//! | `data-script-errors` | `window.onerror` events |
//! | `data-viewport`, `data-overflow` | the window's client width (px); elements wider than it or overflowing their own box (horizontal overflow), empty when none |
//! | `data-findings`, `data-order-ok` | whether `#findings` exists; whether every table outside it comes after it (and no `table.runs` exists without it) |
//! | `data-links`, `data-bad-links` | every linked or referenced non-`data:` URL, resolved (the check tests that local files exist); `#fragment` links without a target and network links |
//!
//! and prefixes the title with `REPORT-OK` / `REPORT-BROKEN`.

use std::path::Path;

use crate::ReportError;
use crate::palette;
use handover_results::{Finding, MetricsTable, PaperRange, TimingRow, Verdict, WaitTable};

use crate::types::{FigureFile, FigureKind, PageLink};

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        s.push(char::from(A[(n >> 18) as usize & 63]));
        s.push(char::from(A[(n >> 12) as usize & 63]));
        s.push(if c.len() > 1 {
            char::from(A[(n >> 6) as usize & 63])
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            char::from(A[n as usize & 63])
        } else {
            '='
        });
    }
    s
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

fn table_html(headers: &[String], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<thead><tr>");
    for h in headers {
        s.push_str(&format!("<th>{}</th>", escape(h)));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            s.push_str(&format!("<td>{}</td>", escape(c)));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table>\n");
    s
}

/// Everything the page shows.
#[derive(Debug, Clone, Copy)]
pub struct HtmlInput<'a> {
    /// Page title.
    pub title: &'a str,
    /// Scenario TOML, shown verbatim.
    pub scenario_toml: &'a str,
    /// Metrics per run.
    pub metrics: &'a MetricsTable,
    /// Paper vs ours.
    pub findings: &'a [Finding],
    /// Per-stage timing.
    pub timing: &'a [TimingRow],
    /// Figures in display order (files must exist in `out_dir` when embedding).
    pub figures: &'a [FigureFile],
    /// The replay file name (relative), for the link.
    pub replay_file: &'a str,
    /// Embed images (true) or reference them relatively (false).
    pub embed_images: bool,
    /// Links to the run's other files and pages (relative), listed at the top.
    pub links: &'a [PageLink],
    /// The set's distinct run warnings ([`handover_results::distinct_warnings`]), listed in
    /// the findings section right after the findings table. Empty: no list.
    pub warnings: &'a [String],
}

fn rel(out_dir: &Path, p: &Path) -> String {
    p.strip_prefix(out_dir)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

fn img_src(out_dir: &Path, p: &Path, embed: bool) -> Result<String, ReportError> {
    if !embed {
        return Ok(escape(&rel(out_dir, p)));
    }
    let bytes = std::fs::read(p).map_err(|e| ReportError::io(p, e))?;
    let mime = match p.extension().and_then(|e| e.to_str()) {
        Some("gif") => "image/gif",
        Some("svg") => "image/svg+xml",
        _ => "image/png",
    };
    Ok(format!("data:{mime};base64,{}", base64(&bytes)))
}

const CSS: &str = "*,*::before,*::after{box-sizing:border-box}\
body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:1.5em auto;max-width:1400px;color:#222;padding:0 1em}\
h1{font-size:1.6em;overflow-wrap:anywhere}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\
.table-wrap{max-width:100%;overflow-x:auto}\
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #bbb;padding:.25em .45em;text-align:right;overflow-wrap:break-word}\
th{background:#f2f2f2;vertical-align:bottom}td:first-child,th:first-child{text-align:left}\
table.runs caption{text-align:left;font-size:.95em;padding:.2em 0;color:#444}table.runs td:first-child{white-space:nowrap}\
pre{background:#f7f7f7;border:1px solid #ddd;padding:.6em;max-height:32em;overflow-y:auto;font-size:.85em;white-space:pre-wrap;overflow-wrap:anywhere}\
figure{margin:1em 0;display:inline-block;vertical-align:top;max-width:100%}figure img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:.9em;color:#444;max-width:960px}.swatch{display:inline-block;width:1em;height:1em;vertical-align:middle;margin:0 .25em 0 .8em}\
ol.sources{font-size:.85em;overflow-wrap:anywhere}ul.files{columns:2;font-size:.95em}details>summary{cursor:pointer;font-weight:bold;margin-top:1.6em}\
.note{color:#555;font-size:.9em}";

const SCRIPT: &str = r#"<script>
(function () {
  var errors = 0;
  window.addEventListener('error', function () { errors += 1; document.body.setAttribute('data-script-errors', String(errors)); });
  function describe(el) {
    var d = el.tagName.toLowerCase();
    if (el.id) { d += '#' + el.id; } else if (typeof el.className === 'string' && el.className) { d += '.' + el.className.split(' ')[0]; }
    return d;
  }
  function check() {
    var body = document.body, root = document.documentElement;
    var imgs = Array.prototype.slice.call(document.images);
    var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
    // Horizontal overflow at this window's width: the document, any element past the
    // window's edges, any block whose content is wider than its box (clipped or scrolled).
    var vw = root.clientWidth, sx = window.scrollX, wide = [];
    if (root.scrollWidth > vw + 1) { wide.push('document:' + root.scrollWidth + 'px-wide'); }
    Array.prototype.forEach.call(body.querySelectorAll('*'), function (el) {
      var r = el.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) { return; }
      if (r.right + sx > vw + 1 || r.left + sx < -1) { wide.push(describe(el) + ':' + Math.round(r.left + sx) + 'px-to-' + Math.round(r.right + sx) + 'px'); return; }
      if (el.clientWidth > 0 && el.scrollWidth > el.clientWidth + 1) { wide.push(describe(el) + ':' + el.scrollWidth + 'px-in-' + el.clientWidth + 'px'); }
    });
    // The findings come before every table outside them.
    var findings = document.getElementById('findings');
    var tables = Array.prototype.slice.call(document.querySelectorAll('table'));
    var orderOk = findings
      ? tables.every(function (t) { return findings.contains(t) || (findings.compareDocumentPosition(t) & Node.DOCUMENT_POSITION_FOLLOWING) !== 0; })
      : document.querySelectorAll('table.runs').length === 0;
    // Links: fragments must have a target, nothing from the network; local URLs are
    // listed for the headless check, which tests that the files exist.
    var links = [], badLinks = [];
    Array.prototype.forEach.call(document.querySelectorAll('a[href]'), function (a) {
      var href = a.getAttribute('href');
      if (href.charAt(0) === '#') {
        if (!document.getElementById(decodeURIComponent(href.slice(1)))) { badLinks.push(href); }
      } else if (/^[a-z][a-z0-9+.-]*:/i.test(href) && !/^file:/i.test(href)) {
        badLinks.push(href);
      } else {
        links.push(a.href);
      }
    });
    imgs.forEach(function (i) { if ((i.getAttribute('src') || '').indexOf('data:') !== 0) { links.push(i.src); } });
    var ok = bad.length === 0 && imgs.length > 0 && errors === 0 && wide.length === 0 && orderOk && badLinks.length === 0;
    body.setAttribute('data-images', String(imgs.length));
    body.setAttribute('data-bad-images', bad.map(function (i) { return i.getAttribute('data-id'); }).join(' '));
    body.setAttribute('data-script-errors', String(errors));
    body.setAttribute('data-viewport', String(vw));
    body.setAttribute('data-overflow', wide.slice(0, 20).join(' ') + (wide.length > 20 ? ' (+' + (wide.length - 20) + ' more)' : ''));
    body.setAttribute('data-findings', findings ? 'true' : 'false');
    body.setAttribute('data-order-ok', orderOk ? 'true' : 'false');
    body.setAttribute('data-links', links.join(' '));
    body.setAttribute('data-bad-links', badLinks.join(' '));
    body.setAttribute('data-report-ok', ok ? 'true' : 'false');
    document.title = (ok ? 'REPORT-OK ' : 'REPORT-BROKEN ') + document.title;
    var s = document.getElementById('check-status');
    if (s) {
      var problems = [];
      if (imgs.length === 0) { problems.push('no images'); }
      if (bad.length) { problems.push(bad.length + ' missing images'); }
      if (errors) { problems.push(errors + ' script errors'); }
      if (wide.length) { problems.push(wide.length + ' elements wider than the window'); }
      if (!orderOk) { problems.push('a table before the findings'); }
      if (badLinks.length) { problems.push(badLinks.length + ' broken links'); }
      s.textContent = ok ? (imgs.length + ' of ' + imgs.length + ' images loaded, nothing wider than the window, every link inside the page has a target') : problems.join(', ');
    }
  }
  if (document.readyState === 'complete') { check(); } else { window.addEventListener('load', check); }
})();
</script>"#;

/// Most columns in one table of runs (the run's name included); wider tables are split
/// into column groups, each repeating the run's name.
pub const RUN_TABLE_MAX_COLUMNS: usize = 12;

/// A self-contained offline page: `<head>` with `title` (escaped) and the report's CSS,
/// then `body_html` (trusted HTML, inserted as is) and the self-check script described in
/// the module documentation. Every page of a run uses it (`report.html`, `modes.html`).
pub fn offline_page(title: &str, body_html: &str) -> String {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    s.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    s.push_str(&format!(
        "<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body data-report-ok=\"pending\">\n",
        escape(title)
    ));
    s.push_str(body_html);
    s.push_str(SCRIPT);
    s.push_str("\n</body>\n</html>\n");
    s
}

/// The list of links to the run's other files (`<ul class="files">`), empty for none.
pub fn links_html(links: &[PageLink]) -> String {
    if links.is_empty() {
        return String::new();
    }
    let mut s = String::from("<ul class=\"files\">\n");
    for l in links {
        let label = if l.label.is_empty() {
            &l.href
        } else {
            &l.label
        };
        s.push_str(&format!(
            "<li><a href=\"{h}\">{t}</a>{c}</li>\n",
            h = escape(&l.href),
            t = escape(label),
            c = if l.label.is_empty() {
                String::new()
            } else {
                format!(" <span class=\"note\">({})</span>", escape(&l.href))
            }
        ));
    }
    s.push_str("</ul>\n");
    s
}

/// The tables of runs: the `source` column (when there is one) replaced by references
/// `[n]` to one numbered legend of the distinct sources, and the columns split into groups
/// of at most [`RUN_TABLE_MAX_COLUMNS`] (the first column, the run's name, repeated in each),
/// as evenly as possible. Every table is `<table class="runs">` in a `.table-wrap`.
fn runs_tables(metrics: &MetricsTable) -> String {
    let headers = &metrics.headers;
    if headers.is_empty() {
        return String::new();
    }
    let source_col = headers.iter().position(|h| h == "source");
    let mut sources: Vec<&str> = Vec::new();
    if let Some(c) = source_col {
        for r in &metrics.rows {
            if let Some(v) = r.get(c)
                && !sources.contains(&v.as_str())
            {
                sources.push(v);
            }
        }
    }
    let cell = |r: &[String], c: usize| -> String {
        let v = r.get(c).map_or("", String::as_str);
        match (source_col, sources.iter().position(|x| *x == v)) {
            (Some(sc), Some(k)) if sc == c => {
                format!("<a href=\"#source-{n}\">[{n}]</a>", n = k + 1)
            }
            _ => escape(v),
        }
    };
    let rest: Vec<usize> = (1..headers.len()).collect();
    let per = RUN_TABLE_MAX_COLUMNS.saturating_sub(1).max(1);
    let groups = rest.len().div_ceil(per).max(1);
    let size = rest.len().div_ceil(groups).max(1);
    let mut s = String::new();
    if !sources.is_empty() {
        s.push_str("<p class=\"note\">Sources of the people's motion (the tables refer to them by number):</p>\n<ol class=\"sources\">\n");
        for (k, src) in sources.iter().enumerate() {
            s.push_str(&format!(
                "<li id=\"source-{}\">{}</li>\n",
                k + 1,
                escape(src)
            ));
        }
        s.push_str("</ol>\n");
    }
    let chunks: Vec<&[usize]> = if rest.is_empty() {
        vec![&[][..]]
    } else {
        rest.chunks(size).collect()
    };
    let n = chunks.len();
    for (g, cols) in chunks.into_iter().enumerate() {
        let all: Vec<usize> = std::iter::once(0).chain(cols.iter().copied()).collect();
        s.push_str("<div class=\"table-wrap\"><table class=\"runs\">\n");
        if n > 1 {
            s.push_str(&format!(
                "<caption>Part {} of {n}: columns {}–{} of {}</caption>\n",
                g + 1,
                cols.first().map_or(1, |c| c + 1),
                cols.last().map_or(1, |c| c + 1),
                headers.len()
            ));
        }
        s.push_str("<thead><tr>");
        for &c in &all {
            s.push_str(&format!("<th>{}</th>", escape(&headers[c])));
        }
        s.push_str("</tr></thead>\n<tbody>\n");
        for r in &metrics.rows {
            s.push_str("<tr>");
            for &c in &all {
                s.push_str(&format!("<td>{}</td>", cell(r, c)));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</tbody></table></div>\n");
    }
    s
}

/// Background colour of a verdict cell (green, amber, red).
fn verdict_style(v: Verdict) -> &'static str {
    match v {
        Verdict::Reproduced => "background:#dff0d8",
        Verdict::TrendOnly => "background:#fcf3cf",
        Verdict::Differs => "background:#f8d7da",
    }
}

/// A verdict (`reproduced`, `trend_only` or `differs`) as a table cell, coloured.
fn verdict_cell(v: Verdict) -> String {
    format!(
        "<td class=\"verdict\" style=\"{}\">{}</td>",
        verdict_style(v),
        v.as_str()
    )
}

/// The paper's bounds in short: `a–b u`, `≤ b u`, `≥ a u`, or `trend only`.
pub fn paper_bounds(r: &PaperRange) -> String {
    let n = |x: f64| {
        let s = format!("{x:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_owned()
        } else {
            s.to_owned()
        }
    };
    let u = &r.unit;
    match (r.min, r.max) {
        (Some(a), Some(b)) if a == b => format!("= {} {u}", n(a)),
        (Some(a), Some(b)) => format!("{}–{} {u}", n(a), n(b)),
        (None, Some(b)) => format!("≤ {} {u}", n(b)),
        (Some(a), None) => format!("≥ {} {u}", n(a)),
        (None, None) => "trend only".to_owned(),
    }
}

/// The findings table: id, claim, paper (its words and bounds), ours, verdict.
fn findings_table(findings: &[Finding]) -> String {
    let mut s = String::from(
        "<table class=\"findings\">\n<thead><tr><th>id</th><th>claim</th><th>paper</th><th>ours</th><th>verdict</th></tr></thead>\n<tbody>\n",
    );
    for f in findings {
        s.push_str(&format!(
            "<tr id=\"finding-{id}\"><td>{id}</td><td style=\"text-align:left\">{}</td><td style=\"text-align:left\">{} <span class=\"note\">[{}]</span></td><td style=\"text-align:left\">{}</td>{}</tr>\n",
            escape(&f.claim),
            escape(&f.paper.text),
            escape(&paper_bounds(&f.paper)),
            escape(&f.ours),
            verdict_cell(f.verdict),
            id = escape(&f.id),
        ));
    }
    s.push_str("</tbody></table>\n");
    s
}

/// F3's numbers as a table: one row per test, per speed factor ours (wait/T and seconds)
/// beside the paper's bounds and the cell's verdict where the paper gives a number; the
/// paper's words in a legend under it.
pub fn wait_table_html(t: &WaitTable) -> String {
    let mut s =
        String::from("<table class=\"wait-table\">\n<thead><tr><th rowspan=\"2\">test</th>");
    for f in &t.speed_factors {
        s.push_str(&format!("<th colspan=\"2\">{f} T</th>"));
    }
    s.push_str("</tr>\n<tr>");
    for _ in &t.speed_factors {
        s.push_str("<th>ours</th><th>paper</th>");
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    let mut legend: Vec<String> = Vec::new();
    let o =
        |x: Option<f64>, u: &str| x.map_or_else(|| "none".to_owned(), |v| format!("{v:.2} {u}"));
    for row in &t.rows {
        s.push_str(&format!(
            "<tr><td>{} <span class=\"note\">(paper's test {})</span></td>",
            escape(&row.test),
            row.paper_test
        ));
        for (k, cell) in row.cells.iter().enumerate() {
            let Some(c) = cell else {
                s.push_str("<td>–</td><td>–</td>");
                continue;
            };
            let mut ours = format!(
                "{}<br><span class=\"note\">{}</span>",
                o(c.waiting_time_t, "T"),
                o(c.waiting_time_s, "s")
            );
            match &c.paper {
                None => s.push_str(&format!("<td>{ours}</td><td>–</td>")),
                Some(p) => {
                    if p.quantity != "waiting_time_t" {
                        ours.push_str(&format!(
                            "<br><span class=\"note\">{}: {}</span>",
                            escape(&p.quantity),
                            o(p.ours, "T")
                        ));
                    }
                    legend.push(format!(
                        "{} at {} T ({}): {}",
                        escape(&row.test),
                        t.speed_factors.get(k).copied().unwrap_or(f64::NAN),
                        escape(&p.quantity),
                        escape(&p.range.text)
                    ));
                    s.push_str(&format!(
                        "<td>{ours}</td><td style=\"{}\">{}<br><span class=\"note\">{}</span></td>",
                        verdict_style(p.verdict),
                        escape(&paper_bounds(&p.range)),
                        p.verdict.as_str()
                    ));
                }
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table>\n");
    if !legend.is_empty() {
        s.push_str("<p class=\"note\">The paper's words (§5, Fig. 9 c): ");
        s.push_str(&legend.join("; "));
        s.push_str(". Ours: the wait from the hand's stop to the hand-over, in units of the scaled reach duration T and in seconds; <code>mp_entry_gap_t</code> is (tool enters V_MP − hand enters V_MP) / T.</p>\n");
    }
    // What makes the trend.
    let trends: Vec<&handover_results::WaitRow> =
        t.rows.iter().filter(|r| r.trend.is_some()).collect();
    if !trends.is_empty() {
        s.push_str("<table class=\"wait-trend\">\n<thead><tr><th>test</th><th>speed factors</th><th>wait (s)</th><th>T (s)</th><th>wait / T</th><th>share of the change from T</th><th>wait/T strictly decreasing</th></tr></thead>\n<tbody>\n");
        for r in trends {
            let Some(tr) = &r.trend else { continue };
            s.push_str(&format!(
                "<tr><td>{}</td><td>{} → {}</td><td>{:.2} → {:.2}</td><td>{:.2} → {:.2}</td><td>{:.2} → {:.2}</td><td>{}</td><td>{}</td></tr>\n",
                escape(&r.test),
                tr.fast_speed_factor,
                tr.slow_speed_factor,
                tr.waiting_time_s[0],
                tr.waiting_time_s[1],
                tr.reach_duration_s[0],
                tr.reach_duration_s[1],
                tr.waiting_time_t[0],
                tr.waiting_time_t[1],
                tr.normalisation_share
                    .map_or_else(|| "–".to_owned(), |x| format!("{:.0} %", x * 100.0)),
                if r.strictly_decreasing { "yes" } else { "no" },
            ));
        }
        s.push_str("</tbody></table>\n<p class=\"note\">What makes the trend: ln(wait/T fast ÷ slow) = ln(wait in s fast ÷ slow) + ln(T slow ÷ fast); the share is the second term's part, the normalisation by T (above 50 %: T, not the wait in seconds, makes most of the trend).</p>\n");
    }
    s
}

/// The findings section of the page: a heading, the findings table (F1 … F7 with the
/// paper's bounds and the verdicts), then F3's test × speed table and what makes its trend.
/// Self-contained (`<section id="findings">`), for the page to place where it wants.
pub fn findings_section(findings: &[Finding]) -> String {
    findings_section_with_warnings(findings, &[])
}

/// The run warnings of a set ([`handover_results::RunResult::warnings`], distinct) as a list
/// `<div id="warnings">`; empty when there are none.
pub fn warnings_html(warnings: &[String]) -> String {
    if warnings.is_empty() {
        return String::new();
    }
    let mut s = format!(
        "<div id=\"warnings\">\n<h3>Warnings ({})</h3>\n<p class=\"note\">What the runs of this set could not do as asked (not safety violations): the findings above are judged on the runs as they are.</p>\n<ul>\n",
        warnings.len()
    );
    for w in warnings {
        s.push_str(&format!("<li>{}</li>\n", escape(w)));
    }
    s.push_str("</ul>\n</div>\n");
    s
}

/// [`findings_section`] with the set's run `warnings` ([`warnings_html`]) right after the
/// findings table, inside the section.
pub fn findings_section_with_warnings(findings: &[Finding], warnings: &[String]) -> String {
    let mut s = String::from(
        "<section id=\"findings\">\n<h2>The paper's findings and ours</h2>\n<p class=\"note\">Verdicts: <b>reproduced</b> = ours inside the paper's range; <b>trend_only</b> = the direction matches but our numbers are outside it, or the paper states only a trend; <b>differs</b> = neither. Bounds in brackets are how we read the paper's words as numbers.</p>\n",
    );
    s.push_str(&findings_table(findings));
    s.push_str(&warnings_html(warnings));
    for f in findings {
        if let Some(t) = &f.wait_table {
            s.push_str(&format!(
                "<h3 id=\"finding-{id}-table\">{id}: the wait per test and speed, paper beside ours</h3>\n",
                id = escape(&f.id)
            ));
            s.push_str(&wait_table_html(t));
        }
    }
    s.push_str("</section>\n");
    s
}

/// The timing table: stage, the paper's time, our median / p99 / max (µs).
fn timing_table(timing: &[TimingRow]) -> String {
    let headers = [
        "stage",
        "paper",
        "ours median (µs)",
        "ours p99 (µs)",
        "ours max (µs)",
    ]
    .map(String::from);
    let rows: Vec<Vec<String>> = timing
        .iter()
        .map(|t| {
            vec![
                t.stage.clone(),
                if t.paper_text.is_empty() {
                    "–".into()
                } else {
                    t.paper_text.clone()
                },
                format!("{:.1}", t.ours_median_us),
                format!("{:.1}", t.ours_p99_us),
                format!("{:.1}", t.ours_max_us),
            ]
        })
        .collect();
    table_html(&headers, &rows)
}

/// One figure: the image (embedded or referenced), its caption and links to its files.
fn figure_html(out_dir: &Path, f: &FigureFile, embed: bool) -> Result<String, ReportError> {
    let src = img_src(out_dir, &f.raster, embed)?;
    let mut s = format!(
        "<figure id=\"{id}\"><img data-id=\"{id}\" src=\"{src}\" width=\"{w}\" height=\"{h}\" alt=\"{alt}\"><figcaption>{cap}",
        id = escape(&f.id),
        w = f.size_px.0,
        h = f.size_px.1,
        alt = escape(&f.caption),
        cap = escape(&f.caption),
    );
    let raster = escape(&rel(out_dir, &f.raster));
    s.push_str(&format!(
        " <span class=\"note\">[<a href=\"{raster}\">{raster}</a>"
    ));
    if let Some(svg) = &f.svg {
        s.push_str(&format!(
            ", <a href=\"{}\">SVG</a>",
            escape(&rel(out_dir, svg))
        ));
    }
    s.push_str("]</span></figcaption></figure>\n");
    Ok(s)
}

/// Builds the page; `out_dir` is where the figure files are.
///
/// Order: title and links, the findings (`#findings`), the figures, the tables of runs
/// (`#runs`), the processing times, the replay, the scenario TOML (collapsed).
///
/// # Errors
/// [`ReportError::Io`] naming the figure file when embedding and a file cannot be read.
pub fn report_html(out_dir: &Path, input: &HtmlInput<'_>) -> Result<String, ReportError> {
    let mut s = String::new();
    s.push_str(&format!("<h1>{}</h1>\n", escape(input.title)));
    s.push_str("<p class=\"note\">Reproduction of Melchiorre, Scimmi, Mauro, Pastorelli, <i>Influence of Human Limb Motion Speed in a Collaborative Hand-over Task</i>, ICINCO 2018. World frame F_R at the robot base, z up; the person stands on the +x side facing −x. Self-check: <span id=\"check-status\">script not run</span>.</p>\n");
    s.push_str(&links_html(input.links));

    s.push_str(&findings_section_with_warnings(
        input.findings,
        input.warnings,
    ));

    let mut colours = String::from("<p class=\"note\">Colours: ");
    for (i, c) in palette::TEST_COLORS.iter().enumerate() {
        colours.push_str(&format!(
            "<span class=\"swatch\" style=\"background:{}\"></span>test {}",
            palette::hex(*c),
            i + 1
        ));
    }
    colours.push_str(
        " (speeds: dark = 0.6 T … light = 1.6 T); hand dashed / round, tool solid / square.</p>\n",
    );
    let mut first_figures = true;
    for (heading, kinds) in [
        ("Figures", &[FigureKind::Chart][..]),
        ("3-D scene (Fig. 4 and 9(a))", &[FigureKind::Scene][..]),
        ("Animations (original speed)", &[FigureKind::Animation][..]),
    ] {
        let figs: Vec<&FigureFile> = input
            .figures
            .iter()
            .filter(|f| kinds.contains(&f.kind))
            .collect();
        if figs.is_empty() {
            continue;
        }
        s.push_str(&format!("<h2>{}</h2>\n", escape(heading)));
        if std::mem::take(&mut first_figures) {
            s.push_str(&colours);
        }
        for f in figs {
            s.push_str(&figure_html(out_dir, f, input.embed_images)?);
        }
    }

    s.push_str("<section id=\"runs\">\n<h2>Metrics per run</h2>\n");
    if let Some(csv) = input
        .links
        .iter()
        .find(|l| l.href.rsplit('/').next() == Some("summary.csv"))
    {
        s.push_str(&format!(
            "<p class=\"note\">Every run with every column, in SI units: <a href=\"{h}\">{h}</a>.</p>\n",
            h = escape(&csv.href)
        ));
    }
    s.push_str(&runs_tables(input.metrics));
    s.push_str("</section>\n");

    s.push_str("<h2>Processing times (Table 2)</h2>\n<div class=\"table-wrap\">");
    s.push_str(&timing_table(input.timing));
    s.push_str("</div>\n");

    s.push_str(&format!(
        "<h2>Replay</h2>\n<p><a href=\"{f}\">{f}</a>: open it in Foxglove (3D panel; topics <code>/robot</code>, <code>/skeleton/fused</code>, <code>/skeleton/sensor_a</code>, <code>/skeleton/sensor_b</code>, <code>/workspace</code>, <code>/target</code>, <code>/tf</code>; plots of <code>/status</code>; see docs/foxglove.md). Runs follow one another on the replay clock, 1 s apart.</p>\n",
        f = escape(input.replay_file)
    ));

    s.push_str("<details id=\"scenario\">\n<summary>Scenario (TOML)</summary>\n<pre>");
    s.push_str(&escape(input.scenario_toml));
    s.push_str("</pre>\n</details>\n");
    Ok(offline_page(input.title, &s))
}
