//! The fault matrix: every fault kind of `[faults]` on its own, over 20 seeds of the paper
//! protocol (8 tests × 5 speeds, with random person and meeting-point offsets), 800 runs per
//! cell, judged against the truth. Every cell must have 0 truth-based violations (the true
//! hand never closer than R_H − 20 mm, the true body never within 5 cm, the TCP cap and the
//! joint limits on the actual motion); holding still and not handing over is allowed.
//!
//! The spec is `configs/sweeps/fault_matrix.toml`, the same file BENCHMARKS.md's table comes
//! from (`handover sweep --spec configs/sweeps/fault_matrix.toml`).

use handover_sim::{Campaign, CampaignSpec, campaign_summary};

#[test]
fn every_fault_over_twenty_seeds_has_no_truth_based_violation() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sweeps");
    let path = dir.join("fault_matrix.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let spec = CampaignSpec::from_toml_str(&text, &path.display().to_string()).unwrap();
    let campaign = Campaign::new(spec, Some(&dir)).unwrap();
    let rows = campaign.run(None, &|| {}).unwrap();
    let summary = campaign_summary(&rows);
    let kinds = [
        "none",
        "blind_b",
        "outage_both",
        "frozen_a",
        "outliers_a",
        "jump_b",
        "swap_b",
        "noise_both",
        "latency_jitter",
        "calibration_error_b",
    ];
    assert_eq!(summary.cells.len(), kinds.len());
    println!(
        "| cell | runs | hand-overs | rate | violations | closest true hand (mm) | closest true body (mm) |"
    );
    for (cell, kind) in summary.cells.iter().zip(kinds) {
        assert_eq!(cell.cell, kind);
        // At least 20 seeds of the whole paper protocol.
        assert_eq!(cell.runs, 20 * 8 * 5, "{kind}");
        println!(
            "| {} | {} | {} | {:.1} % | {} | {:.0} | {:.0} |",
            cell.cell,
            cell.runs,
            cell.hand_overs,
            100.0 * cell.hand_over_rate,
            cell.violations.total,
            cell.min_true_hand_tool_distance_m.unwrap_or(f64::NAN) * 1e3,
            cell.min_true_body_distance_m.unwrap_or(f64::NAN) * 1e3
        );
        assert_eq!(cell.violations.total, 0, "{kind}: {:?}", cell.violations);
        assert_eq!(cell.runs_with_violations, 0, "{kind}");
        let hand = cell.min_true_hand_tool_distance_m.unwrap();
        assert!(hand >= 0.1 - 0.02, "{kind}: true hand at {hand} m");
        let body = cell.min_true_body_distance_m.unwrap();
        assert!(body >= 0.05, "{kind}: true body at {body} m");
    }
    // The matrix is not vacuous: without faults every run hands over, and a stale stream
    // (latency beyond fusion's freshness) holds the robot still in every run.
    assert_eq!(summary.cells[0].hand_overs, summary.cells[0].runs);
    let latency = &summary.cells[8];
    assert_eq!(latency.hand_overs, 0);
    assert!(latency.max_tcp_speed_m_s.unwrap_or(0.0) < 1e-9);
}
