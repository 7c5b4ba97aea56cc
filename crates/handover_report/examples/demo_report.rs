//! Writes a full report (figures, GIFs, report.html, replay.mcap) from synthetic runs.
//!
//! ```text
//! cargo run -p handover_report --example demo_report -- OUT_DIR [--small]
//! ```
//! `--small` renders at test sizes with short runs (fast).

use std::path::PathBuf;
use std::process::ExitCode;

use handover_report::synthetic::{SyntheticSpec, demo_scenario_toml, synthetic_experiment};
use handover_report::{RenderOptions, ReportMeta, RunView, SceneGeometry, render_all};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.iter().find(|a| !a.starts_with("--")) else {
        eprintln!("usage: demo_report OUT_DIR [--small]");
        return ExitCode::from(2);
    };
    let small = args.iter().any(|a| a == "--small");
    let scene = SceneGeometry::paper_default();
    let spec = if small {
        SyntheticSpec::quick()
    } else {
        SyntheticSpec::realistic()
    };
    let runs = synthetic_experiment(&scene, &spec);
    let views: Vec<RunView<'_>> = runs.iter().map(|r| r.view()).collect();
    let meta = ReportMeta {
        title: "Hand-over report (synthetic demo runs)".into(),
        scenario_toml: demo_scenario_toml(&scene, &spec),
        render: if small {
            RenderOptions::small()
        } else {
            RenderOptions::default()
        },
        ..ReportMeta::default()
    };
    let start = std::time::Instant::now();
    match render_all(&PathBuf::from(out), &scene, &views, &meta) {
        Ok(files) => {
            println!(
                "wrote {} figures, {} and {} ({} replay messages) in {:.2} s",
                files.figures.len(),
                files.html.display(),
                files.mcap.display(),
                files.replay.messages,
                start.elapsed().as_secs_f64()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
