//! The findings section of the page: every finding's row with the paper's bounds and its
//! verdict, and F3's test × speed table with the paper beside ours.

use handover_report::{findings_section, paper_bounds, wait_table_html};
use handover_results::{
    Finding, PaperCell, PaperRange, Verdict, WaitCell, WaitRow, WaitTable, WaitTrend,
};

fn cell(run: &str, t: f64, wait_t: f64, paper: Option<PaperCell>) -> Option<WaitCell> {
    Some(WaitCell {
        run: run.into(),
        reach_duration_s: t,
        waiting_time_s: Some(wait_t * t),
        waiting_time_t: Some(wait_t),
        wait_floor_s: None,
        paper,
    })
}

fn table() -> WaitTable {
    let paper = PaperCell {
        quantity: "waiting_time_t".into(),
        range: PaperRange::new(Some(2.5), Some(4.0), "T", "more than 2.5 T"),
        ours: Some(4.83),
        verdict: Verdict::Differs,
    };
    WaitTable {
        speed_factors: vec![0.6, 1.0, 1.6],
        rows: vec![
            WaitRow {
                test: "test1".into(),
                paper_test: 1,
                cells: vec![
                    cell("test1_x0.6", 0.44, 4.83, Some(paper)),
                    cell("test1_x1", 0.73, 2.63, None),
                    cell("test1_x1.6", 1.17, 1.41, None),
                ],
                trend: Some(WaitTrend {
                    fast_speed_factor: 0.6,
                    slow_speed_factor: 1.6,
                    waiting_time_s: [2.13, 1.66],
                    waiting_time_t: [4.83, 1.41],
                    reach_duration_s: [0.44, 1.17],
                    normalisation_share: Some(0.8),
                }),
                strictly_decreasing: true,
            },
            WaitRow {
                test: "test2 <b>".into(),
                paper_test: 2,
                cells: vec![cell("test2_x0.6", 1.69, 1.88, None), None, None],
                trend: None,
                strictly_decreasing: true,
            },
        ],
    }
}

fn finding(id: &str, verdict: Verdict, paper: PaperRange, table: Option<WaitTable>) -> Finding {
    Finding {
        id: id.into(),
        claim: format!("claim {id}"),
        paper,
        ours: format!("ours {id} & more"),
        verdict,
        reproduced: verdict == Verdict::Reproduced,
        near_test: None,
        wait_table: table,
        ssm_margin: None,
    }
}

#[test]
fn paper_bounds_in_short() {
    let r = |a, b| PaperRange::new(a, b, "T", "");
    assert_eq!(paper_bounds(&r(Some(2.5), Some(4.0))), "2.5–4 T");
    assert_eq!(paper_bounds(&r(None, Some(1.0))), "≤ 1 T");
    assert_eq!(paper_bounds(&r(Some(0.08), None)), "≥ 0.08 T");
    assert_eq!(paper_bounds(&r(Some(1.0), Some(1.0))), "= 1 T");
    assert_eq!(paper_bounds(&r(Some(-0.2), Some(0.2))), "-0.2–0.2 T");
    assert_eq!(paper_bounds(&PaperRange::trend("mm", "x")), "trend only");
}

#[test]
fn the_section_has_every_finding_and_the_wait_table() {
    let fs = vec![
        finding(
            "F1",
            Verdict::Differs,
            PaperRange::new(Some(0.08), Some(0.12), "m", "at R_H"),
            None,
        ),
        finding(
            "F3",
            Verdict::TrendOnly,
            PaperRange::trend("T", "per cell"),
            Some(table()),
        ),
        finding(
            "F6",
            Verdict::Reproduced,
            PaperRange::new(Some(1.0), Some(1.0), "share", "all"),
            None,
        ),
    ];
    let html = findings_section(&fs);
    assert!(html.starts_with("<section id=\"findings\">"));
    assert!(html.trim_end().ends_with("</section>"));
    for f in &fs {
        assert!(
            html.contains(&format!("<tr id=\"finding-{}\">", f.id)),
            "{}",
            f.id
        );
        assert!(html.contains(&format!(">{}</td></tr>", f.verdict.as_str())));
        assert!(
            html.contains(&format!("ours {} &amp; more", f.id)),
            "escaped"
        );
    }
    assert!(html.contains("[0.08–0.12 m]") && html.contains("[trend only]"));
    // The table: test × speed, ours and the paper side by side.
    let t = wait_table_html(&table());
    assert!(html.contains(&t));
    let body = &t[t.find("<tbody>").unwrap()..t.find("</tbody>").unwrap()];
    let rows: Vec<&str> = body.split("<tr>").skip(1).collect();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        // One test cell and an ours/paper pair per speed.
        assert_eq!(r.matches("<td").count(), 1 + 2 * 3, "{r}");
    }
    assert!(rows[0].contains("4.83 T") && rows[0].contains("2.5–4 T"));
    assert!(rows[0].contains("differs"));
    assert!(rows[1].contains("test2 &lt;b&gt;"), "escaped test name");
    assert_eq!(rows[1].matches("<td>–</td>").count(), 1 + 2 * 2);
    assert_eq!(t.matches("<th colspan=\"2\">").count(), 3);
    // What makes the trend, and the paper's words in a legend.
    assert!(t.contains("2.13 → 1.66") && t.contains("80 %"));
    assert!(t.contains("more than 2.5 T"));
}
