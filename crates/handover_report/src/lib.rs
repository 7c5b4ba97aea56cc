//! Reports: the paper's figures, the 3-D scene and GIF, the offline HTML page and the MCAP
//! replay.
//!
//! # Concepts
//! The simulator fills one [`RunView`] per run (a test at a speed factor, borrowing its
//! [`handover_core::TickRecord`]s) and one [`SceneGeometry`]; [`render_all`] writes into an
//! output directory (normally `handover-out/`):
//!
//! | file | content |
//! |---|---|
//! | `fig4_scene.{png,svg}` | Fig. 4: the scene in the robot's initial pose |
//! | `fig9a_test{n}.{png,svg}` | Fig. 9(a): stills at start, hand enters V_OS, hand-over |
//! | `fig9b_distance_time.{png,svg}` | Fig. 9(b): tool–hand distance vs t, original speed |
//! | `fig9c_distance_normalised.{png,svg}` | Fig. 9(c): distance vs t/T, five speeds per test |
//! | `fig9d_paths.{png,svg}` | Fig. 9(d): hand and tool paths, top and side views |
//! | `fig9e_hand_over_positions.{png,svg}` | Fig. 9(e): hand-over positions seen by the operator |
//! | `table2_timing.{png,svg}` | per-stage processing times next to the paper's Table 2 |
//! | `anim_test{n}.gif` | animated 3-D scene of each test at the original speed |
//! | `report.html` | the one-page offline report (images embedded) |
//! | `replay.mcap` | the Foxglove replay of all runs ([`write_replay`]) |
//! | `report_files.json` | the [`ReportFiles`] manifest |
//!
//! Every piece is also a public function, for reuse on its own.
//!
//! # Colours
//! One palette ([`palette`]) everywhere: test 1–4 red, green, blue, purple; speeds are
//! shades of the test's colour (dark = 0.6 T, light = 1.6 T); hand dashed/round, tool
//! solid/square.
//!
//! # Units
//! SI; lengths in metres in the world frame F_R (robot base, z up; the person on +x facing
//! −x); times in seconds unless a name says otherwise.
#![warn(missing_docs)]

mod analysis;
mod charts;
mod draw;
mod error;
mod font;
mod html;
pub mod palette;
mod replay;
mod scene3d;
pub mod schemas;
pub mod synthetic;
mod types;

use std::path::{Path, PathBuf};

pub use analysis::{RunEvents, default_findings, metrics_table, run_events, timing_rows};
pub use charts::{
    fig9b_distance_vs_time, fig9c_distance_vs_normalised_time, fig9d_paths,
    fig9e_hand_over_positions, timing_figure,
};
pub use error::ReportError;
pub use html::{HtmlInput, base64, escape, report_html};
pub use replay::{REPLAY_TOPICS, write_replay};
pub use scene3d::{Camera, fig4_scene, key_moments, scene_animation, scene_stills};
pub use types::{
    FigureFile, FigureKind, Finding, MetricsTable, RenderOptions, ReplaySummary, ReportFiles,
    ReportMeta, RunView, SceneGeometry, SensorViews, TableBox, TimingRow,
};

/// Draws one figure into (PNG, optional SVG) and returns its series count.
type DrawFn<'f> = dyn Fn(&Path, Option<&Path>) -> Result<usize, ReportError> + 'f;

fn create_dir(dir: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))
}

/// The run shown for a test in the stills and animation: the original-speed run, else the
/// first run of that test.
fn showcase_run<'r, 'a>(runs: &'r [RunView<'a>], test: usize) -> Option<&'r RunView<'a>> {
    runs.iter()
        .find(|r| r.test_index == test && r.is_original_speed())
        .or_else(|| runs.iter().find(|r| r.test_index == test))
}

/// Writes every figure, the GIFs, `report.html`, `replay.mcap` and `report_files.json` into
/// `out_dir` (created if needed).
///
/// # Errors
/// [`ReportError`] naming the file that failed: invalid scene or runs (no runs, a run
/// without ticks, non-finite geometry), or an I/O, rendering or MCAP error.
pub fn render_all(
    out_dir: &Path,
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    meta: &ReportMeta,
) -> Result<ReportFiles, ReportError> {
    create_dir(out_dir)?;
    scene
        .check()
        .map_err(|m| ReportError::invalid(out_dir, m))?;
    if runs.is_empty() {
        return Err(ReportError::invalid(out_dir, "no runs"));
    }
    if let Some(r) = runs.iter().find(|r| r.ticks.is_empty()) {
        return Err(ReportError::invalid(
            out_dir,
            format!("run {:?} has no ticks", r.name),
        ));
    }
    let opt = &meta.render;
    let camera = Camera::default();
    let file = |name: &str| out_dir.join(name);
    let (fw, fh) = opt.figure_px;
    let tests = charts::tests_in(runs);
    let mcap_path = file("replay.mcap");
    // The animations and the replay are independent of the charts: run them beside them
    // (two cores).
    std::thread::scope(|scope| -> Result<ReportFiles, ReportError> {
        let replay_job = scope.spawn(|| write_replay(scene, runs, &mcap_path));
        let gif_job = scope.spawn(|| animations(out_dir, scene, runs, &tests, camera, opt));
        let mut figures = Vec::new();
        let mut chart = |id: &str,
                         caption: &str,
                         kind: FigureKind,
                         size: (u32, u32),
                         f: &DrawFn<'_>|
         -> Result<(), ReportError> {
            let png = file(&format!("{id}.png"));
            let svg = opt.write_svg.then(|| file(&format!("{id}.svg")));
            let series = f(&png, svg.as_deref())?;
            figures.push(FigureFile {
                id: id.to_string(),
                caption: caption.to_string(),
                kind,
                raster: png,
                svg,
                size_px: size,
                series,
                frames: 1,
            });
            Ok(())
        };

        if runs.iter().any(|r| r.is_original_speed()) {
            chart(
                "fig9b_distance_time",
                "Fig. 9(b): distance between tool and hand against time at the original speed, one curve per test; ▲ hand stops, ● hand-over; dashed: R_H.",
                FigureKind::Chart,
                opt.figure_px,
                &|p, s| fig9b_distance_vs_time(scene, runs, p, s, opt.figure_px),
            )?;
        }
        let c_size = (fw, fh * 5 / 4);
        chart(
            "fig9c_distance_normalised",
            "Fig. 9(c): distance against normalised time t/T for the five speeds, one panel per test; ▲ hand stops, ● hand-over; the bars under the R_H line span the waiting of the person (hand stop to hand-over), also given in T in the legend.",
            FigureKind::Chart,
            c_size,
            &|p, s| fig9c_distance_vs_normalised_time(scene, runs, p, s, c_size),
        )?;
        chart(
            "fig9d_paths",
            "Fig. 9(d): paths of the hand (dashed) and the tool (solid) for each test and speed, in the top (x–y) and side (x–z) views of F_R, with V_OS (grey) and the V_MP circles.",
            FigureKind::Chart,
            opt.figure_px,
            &|p, s| fig9d_paths(scene, runs, p, s, opt.figure_px),
        )?;
        chart(
            "fig9e_hand_over_positions",
            "Fig. 9(e): hand (●) and tool (■) at the hand-over instant for every test and speed, seen by the operator (looking along −x: y to the operator's right, z up).",
            FigureKind::Chart,
            opt.figure_px,
            &|p, s| fig9e_hand_over_positions(scene, runs, p, s, opt.figure_px),
        )?;
        let timing = meta.timing.clone().unwrap_or_else(|| timing_rows(runs));
        chart(
            "table2_timing",
            "Processing time per tick and stage: ours (median bar, p99 line, max ×) beside the paper's Table 2 (duplex Kinect 5 ms, collision avoidance 10 ms, hand following < 1 ms).",
            FigureKind::Chart,
            opt.figure_px,
            &|p, s| timing_figure(&timing, p, s, opt.figure_px),
        )?;
        if let Some(first) = showcase_run(runs, tests[0]) {
            chart(
                "fig4_scene",
                "Fig. 4: the scene in the robot's initial pose: robot links (orange), the fused stick figure of the person, V_OS (grey sphere), the four V_MP, frames F_R and F_e (x red, y green, z blue).",
                FigureKind::Scene,
                opt.figure_px,
                &|p, s| fig4_scene(scene, first, camera, p, s, opt.figure_px),
            )?;
        }
        for &test in &tests {
            if let Some(run) = showcase_run(runs, test) {
                let size = (opt.scene_px.0 * 3, opt.scene_px.1);
                chart(
                    &format!("fig9a_test{test}"),
                    &format!(
                        "Fig. 9(a): test {test} at {:.1} T: start, the hand enters V_OS, hand-over.",
                        run.speed_factor
                    ),
                    FigureKind::Scene,
                    size,
                    &|p, s| scene_stills(scene, run, camera, p, s, opt.scene_px),
                )?;
            }
        }
        let gifs = gif_job
            .join()
            .map_err(|_| ReportError::render(out_dir, "the GIF thread panicked"))??;
        figures.extend(gifs);
        let replay = replay_job
            .join()
            .map_err(|_| ReportError::render(&mcap_path, "the replay thread panicked"))??;

        let metrics = meta
            .metrics
            .clone()
            .unwrap_or_else(|| metrics_table(scene, runs));
        let findings = meta
            .findings
            .clone()
            .unwrap_or_else(|| default_findings(scene, runs));
        let title = if meta.title.is_empty() {
            "Hand-over report"
        } else {
            meta.title.as_str()
        };
        let html_path = file("report.html");
        let html = report_html(
            out_dir,
            &HtmlInput {
                title,
                scenario_toml: &meta.scenario_toml,
                metrics: &metrics,
                findings: &findings,
                timing: &timing,
                figures: &figures,
                replay_file: "replay.mcap",
                embed_images: opt.embed_images,
            },
        )?;
        std::fs::write(&html_path, html).map_err(|e| ReportError::io(&html_path, e))?;

        let files = ReportFiles {
            out_dir: out_dir.to_path_buf(),
            figures,
            html: html_path,
            mcap: mcap_path.clone(),
            replay,
        };
        let manifest: PathBuf = file("report_files.json");
        let json = serde_json::to_string_pretty(&files)
            .map_err(|e| ReportError::invalid(&manifest, e.to_string()))?;
        std::fs::write(&manifest, json).map_err(|e| ReportError::io(&manifest, e))?;
        Ok(files)
    })
}

/// Writes the animated GIF of each test's showcase run.
fn animations(
    out_dir: &Path,
    scene: &SceneGeometry,
    runs: &[RunView<'_>],
    tests: &[usize],
    camera: Camera,
    opt: &RenderOptions,
) -> Result<Vec<FigureFile>, ReportError> {
    let mut figures = Vec::new();
    for &test in tests {
        if let Some(run) = showcase_run(runs, test) {
            let gif = out_dir.join(format!("anim_test{test}.gif"));
            let frames = scene_animation(scene, run, camera, &gif, opt.gif_px, opt.gif_max_frames)?;
            figures.push(FigureFile {
                id: format!("anim_test{test}"),
                caption: format!(
                    "Test {test} at {:.1} T, animated (real time, loops).",
                    run.speed_factor
                ),
                kind: FigureKind::Animation,
                raster: gif,
                svg: None,
                size_px: opt.gif_px,
                series: 6,
                frames,
            });
        }
    }
    Ok(figures)
}
