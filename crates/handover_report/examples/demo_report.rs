//! Writes a full report (figures, GIFs, report.html, replay.mcap) from synthetic runs.
//!
//! ```text
//! cargo run -p handover_report --example demo_report -- OUT_DIR [--small]
//! ```
//! `--small` renders at test sizes with short runs (fast).

use std::path::PathBuf;
use std::process::ExitCode;

use handover_core::Workspace;
use handover_report::synthetic::{SyntheticSpec, synthetic_experiment, synthetic_meta};
use handover_report::{RenderOptions, ReportMeta, render_all};
use handover_results::RunResult;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.iter().find(|a| !a.starts_with("--")) else {
        eprintln!("usage: demo_report OUT_DIR [--small]");
        return ExitCode::from(2);
    };
    let small = args.iter().any(|a| a == "--small");
    let workspace = Workspace::default();
    let spec = if small {
        SyntheticSpec::quick()
    } else {
        SyntheticSpec::realistic()
    };
    let runs = synthetic_experiment(&workspace, &spec);
    let views: Vec<&RunResult> = runs.iter().collect();
    let render = if small {
        RenderOptions::small()
    } else {
        RenderOptions::default()
    };
    let meta = ReportMeta {
        title: "Hand-over report (synthetic demo runs)".into(),
        ..synthetic_meta(&workspace, &spec, &runs, render)
    };
    let start = std::time::Instant::now();
    match render_all(&PathBuf::from(out), &workspace, &views, &meta) {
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
