//! The one-page offline HTML report.
//!
//! Everything is embedded (images as `data:` URIs, inline CSS and script) or, with
//! [`crate::RenderOptions::embed_images`] off, referenced by relative file names beside the
//! page. No network resource is referenced. A small inline script checks that every image
//! decoded (`complete && naturalWidth > 0`) and records the result for headless checks:
//! `<body data-report-ok="true|false" data-images="N" data-bad-images="ids">`, a title prefix
//! `REPORT-OK` / `REPORT-BROKEN`, and `data-script-errors` counting `window.onerror` events.

use std::path::Path;

use crate::ReportError;
use crate::palette;
use handover_results::{Finding, MetricsTable, TimingRow};

use crate::types::{FigureFile, FigureKind};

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

/// The verdict cell of a finding: "reproduced" or "differs".
fn verdict(finding: &Finding) -> &'static str {
    if finding.reproduced {
        "reproduced"
    } else {
        "differs"
    }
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

const CSS: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;margin:1.5em auto;max-width:1400px;color:#222;padding:0 1em}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}\
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #bbb;padding:.25em .5em;text-align:right}\
th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}\
pre{background:#f7f7f7;border:1px solid #ddd;padding:.6em;overflow:auto;max-height:24em;font-size:.85em}\
figure{margin:1em 0;display:inline-block;vertical-align:top;max-width:100%}figure img{max-width:100%;border:1px solid #ddd}\
figcaption{font-size:.9em;color:#444;max-width:960px}.swatch{display:inline-block;width:1em;height:1em;vertical-align:middle;margin:0 .25em 0 .8em}\
.note{color:#555;font-size:.9em}";

const SCRIPT: &str = r#"<script>
(function () {
  var errors = 0;
  window.addEventListener('error', function () { errors += 1; document.body.setAttribute('data-script-errors', String(errors)); });
  function check() {
    var imgs = Array.prototype.slice.call(document.images);
    var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
    var ok = bad.length === 0 && imgs.length > 0 && errors === 0;
    document.body.setAttribute('data-images', String(imgs.length));
    document.body.setAttribute('data-bad-images', bad.map(function (i) { return i.getAttribute('data-id'); }).join(' '));
    document.body.setAttribute('data-script-errors', String(errors));
    document.body.setAttribute('data-report-ok', ok ? 'true' : 'false');
    document.title = (ok ? 'REPORT-OK ' : 'REPORT-BROKEN ') + document.title;
    var s = document.getElementById('check-status');
    if (s) { s.textContent = ok ? ('all ' + imgs.length + ' images loaded') : ('missing images: ' + bad.length); }
  }
  if (document.readyState === 'complete') { check(); } else { window.addEventListener('load', check); }
})();
</script>"#;

/// The findings table: claim, paper, ours, verdict.
fn findings_table(findings: &[Finding]) -> String {
    let headers = ["claim", "paper", "ours", "verdict"].map(String::from);
    let rows: Vec<Vec<String>> = findings
        .iter()
        .map(|f| {
            vec![
                f.claim.clone(),
                f.paper.clone(),
                f.ours.clone(),
                verdict(f).to_owned(),
            ]
        })
        .collect();
    table_html(&headers, &rows)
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
/// # Errors
/// [`ReportError::Io`] naming the figure file when embedding and a file cannot be read.
pub fn report_html(out_dir: &Path, input: &HtmlInput<'_>) -> Result<String, ReportError> {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    s.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    s.push_str(&format!(
        "<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body data-report-ok=\"pending\">\n",
        escape(input.title)
    ));
    s.push_str(&format!("<h1>{}</h1>\n", escape(input.title)));
    s.push_str("<p class=\"note\">Reproduction of Melchiorre, Scimmi, Mauro, Pastorelli, <i>Influence of Human Limb Motion Speed in a Collaborative Hand-over Task</i>, ICINCO 2018. World frame F_R at the robot base, z up; the person stands on the +x side facing −x. Self-check: <span id=\"check-status\">script not run</span>.</p>\n");
    s.push_str("<p class=\"note\">Colours: ");
    for (i, c) in palette::TEST_COLORS.iter().enumerate() {
        s.push_str(&format!(
            "<span class=\"swatch\" style=\"background:{}\"></span>test {}",
            palette::hex(*c),
            i + 1
        ));
    }
    s.push_str(
        " (speeds: dark = 0.6 T … light = 1.6 T); hand dashed / round, tool solid / square.</p>\n",
    );

    s.push_str("<h2>Scenario</h2>\n<pre>");
    s.push_str(&escape(input.scenario_toml));
    s.push_str("</pre>\n");

    s.push_str("<h2>Metrics per run</h2>\n");
    s.push_str(&table_html(&input.metrics.headers, &input.metrics.rows));

    s.push_str("<h2>The paper's findings and ours</h2>\n");
    s.push_str(&findings_table(input.findings));

    s.push_str("<h2>Processing times (Table 2)</h2>\n");
    s.push_str(&timing_table(input.timing));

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
        for f in figs {
            s.push_str(&figure_html(out_dir, f, input.embed_images)?);
        }
    }
    s.push_str(&format!(
        "<h2>Replay</h2>\n<p><a href=\"{f}\">{f}</a>: open it in Foxglove (3D panel; topics <code>/robot</code>, <code>/skeleton/fused</code>, <code>/skeleton/sensor_a</code>, <code>/skeleton/sensor_b</code>, <code>/workspace</code>, <code>/target</code>, <code>/tf</code>; plots of <code>/status</code>; see docs/foxglove.md). Runs follow one another on the replay clock, 1 s apart.</p>\n",
        f = escape(input.replay_file)
    ));
    s.push_str(SCRIPT);
    s.push_str("\n</body>\n</html>\n");
    Ok(s)
}
