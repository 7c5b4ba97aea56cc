//! Reports: the paper's figures, the 3-D scene and GIF, the offline HTML page and the MCAP
//! replay.
//!
//! # Concepts
//! The report only draws what it is given: the runs ([`handover_results::RunResult`], each a
//! test at a speed factor with its ticks and its [`handover_results::RunMetrics`]), the
//! collaborative workspace ([`handover_core::Workspace`]: V_OS, the V_MP spheres, R_H, the
//! table) and a [`ReportMeta`] carrying the tables already computed by `handover_results`
//! (metrics, findings with their verdicts, per-stage timing). It computes no metric of its
//! own: every event it marks (hand stop, hand enters V_OS, hand-over, waiting time) is read
//! from the run's metrics. [`render_all`] writes into an output directory (normally
//! `handover-out/`):
//!
//! | file | content |
//! |---|---|
//! | `fig4_scene.{png,svg}` | Fig. 4: the scene in the robot's initial pose |
//! | `fig9a_<test>.{png,svg}` | Fig. 9(a): stills at start, hand enters V_OS, hand-over |
//! | `fig9b_distance_time.{png,svg}` | Fig. 9(b): tool–hand distance vs t, original speed |
//! | `fig9c_distance_normalised.{png,svg}` | Fig. 9(c): distance vs t/T, every speed, one panel per test |
//! | `fig9d_paths.{png,svg}` | Fig. 9(d): hand and tool paths, top and side views |
//! | `fig9e_hand_over_positions.{png,svg}` | Fig. 9(e): hand-over positions seen by the operator |
//! | `table2_timing.{png,svg}` | per-stage processing times next to the paper's Table 2 |
//! | `anim_<test>.gif` | animated 3-D scene of each test at the original speed, in real time |
//! | `report.html` | the one-page offline report (images embedded) |
//! | `replay.mcap` | the Foxglove replay of all runs ([`write_replay`], through `handover_viz` and the Foxglove SDK) |
//! | `report_files.json` | the [`ReportFiles`] manifest, paths relative to its folder |
//!
//! `<test>` is the test's own name (`RunResult::test`, e.g. `test1` or `kth_giver`), with any
//! character other than an ASCII letter, digit, `_`, `-` or `.` replaced by `_` (and
//! `_<index>` appended should two names still coincide). The figures are keyed by test, not by
//! meeting point: two tests at one meeting point get their own panels, curves and files.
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

mod charts;
mod draw;
mod error;
mod font;
mod html;
mod modes;
pub mod palette;
mod replay;
mod runs;
mod scene3d;
pub mod synthetic;
mod types;

use std::path::{Path, PathBuf};

use handover_core::Workspace;
use handover_results::RunResult;

pub use charts::{
    NormalisedCurve, NormalisedPanel, fig9b_distance_vs_time, fig9c_distance_vs_normalised_time,
    fig9c_panels, fig9d_paths, fig9e_hand_over_positions, timing_figure,
};
pub use error::ReportError;
pub use handover_results::{Finding, MetricsTable, SensorViews, TimingRow};
pub use html::{
    HtmlInput, RUN_TABLE_MAX_COLUMNS, base64, escape, findings_section,
    findings_section_with_warnings, links_html, offline_page, paper_bounds, report_html,
    wait_table_html, warnings_html,
};
pub use modes::wait_vs_speed_by_mode;
pub use replay::{REPLAY_TOPICS, write_replay};
pub use scene3d::{Camera, fig4_scene, key_moments, scene_animation, scene_stills, skeleton_bones};
pub use types::{
    FigureFile, FigureKind, PageLink, RenderOptions, ReplaySummary, ReportFiles, ReportMeta,
};

use runs::{check_input, file_stems, is_original_speed, showcase_run, speeds_phrase, tests_in};

/// Draws one figure into (PNG, optional SVG) and returns its series count.
type DrawFn<'f> = dyn Fn(&Path, Option<&Path>) -> Result<usize, ReportError> + 'f;

/// The figures written so far, in page order, and where and how to write the next one.
struct Figures<'o> {
    out_dir: &'o Path,
    opt: &'o RenderOptions,
    list: Vec<FigureFile>,
}

impl Figures<'_> {
    /// Draws figure `id` (`<id>.png`, and `<id>.svg` when SVGs are on) with `draw` and
    /// records it.
    fn add(
        &mut self,
        id: &str,
        caption: &str,
        kind: FigureKind,
        size_px: (u32, u32),
        draw: &DrawFn<'_>,
    ) -> Result<(), ReportError> {
        let raster = self.out_dir.join(format!("{id}.png"));
        let svg = self
            .opt
            .write_svg
            .then(|| self.out_dir.join(format!("{id}.svg")));
        let series = draw(&raster, svg.as_deref())?;
        self.list.push(FigureFile {
            id: id.to_string(),
            caption: caption.to_string(),
            kind,
            raster,
            svg,
            size_px,
            series,
            frames: 1,
        });
        Ok(())
    }
}

/// Draws the charts: Fig. 9(b) (when a run is at the original speed), 9(c), 9(d), 9(e) and
/// the timing figure.
fn draw_charts(
    figs: &mut Figures<'_>,
    workspace: &Workspace,
    runs: &[&RunResult],
    timing: &[TimingRow],
) -> Result<(), ReportError> {
    let opt = figs.opt;
    let size = opt.figure_px;
    if runs.iter().any(|r| is_original_speed(r)) {
        figs.add(
            "fig9b_distance_time",
            "Fig. 9(b): distance between tool and hand against time at the original speed, one curve per test; ▲ hand stops, ● hand-over; dashed: R_H.",
            FigureKind::Chart,
            size,
            &|p, s| fig9b_distance_vs_time(workspace, runs, p, s, size),
        )?;
    }
    let c_size = (size.0, size.1 * 5 / 4);
    figs.add(
        "fig9c_distance_normalised",
        &format!("Fig. 9(c): distance against normalised time t/T for the {}, one panel per test; t/T = 0 at the reach onset and 1 when the hand stops (the lead time before the onset is at negative t/T); ▲ hand stops, ● hand-over; the bars under the R_H line span the waiting of the person (hand stop to hand-over), also given in T in the legend.", speeds_phrase(runs)),
        FigureKind::Chart,
        c_size,
        &|p, s| fig9c_distance_vs_normalised_time(workspace, runs, p, s, c_size),
    )?;
    let de_size = (size.0, size.1 * 3 / 2);
    figs.add(
        "fig9d_paths",
        "Fig. 9(d): paths of the hand (dashed) and the tool (solid) for each test and speed, in the top (x–y) and side (x–z) views of F_R, with V_OS (grey) and the V_MP circles; below, one zoomed panel per test around the place where its tool paths differ most between the speeds (in the view that shows that difference longer; the window is six times the difference, at least 30 mm wide).",
        FigureKind::Chart,
        de_size,
        &|p, s| fig9d_paths(workspace, runs, p, s, de_size),
    )?;
    figs.add(
        "fig9e_hand_over_positions",
        "Fig. 9(e): hand (●) and tool (■) at the hand-over instant for every test and speed, seen by the operator (looking along −x: y to the operator's right, z up); below, one zoomed panel per test around its hand-over positions.",
        FigureKind::Chart,
        de_size,
        &|p, s| fig9e_hand_over_positions(workspace, runs, p, s, de_size),
    )?;
    figs.add(
        "table2_timing",
        "Processing time per tick and stage: ours (median bar, p99 line, max ×) beside the paper's Table 2 (duplex Kinect 5 ms, collision avoidance 10 ms, hand following < 1 ms).",
        FigureKind::Chart,
        size,
        &|p, s| timing_figure(timing, p, s, size),
    )
}

/// Draws the 3-D scene: Fig. 4 from the first test's showcase run, then the Fig. 9(a)
/// stills of each test's showcase run.
fn draw_scenes(
    figs: &mut Figures<'_>,
    workspace: &Workspace,
    runs: &[&RunResult],
    camera: Camera,
) -> Result<(), ReportError> {
    let opt = figs.opt;
    let tests = tests_in(runs);
    if let Some(first) = tests.first().and_then(|t| showcase_run(runs, t)) {
        figs.add(
            "fig4_scene",
            "Fig. 4: the scene in the robot's initial pose: robot links (orange), the fused stick figure of the person, V_OS (grey sphere), the four V_MP, frames F_R and F_e (x red, y green, z blue).",
            FigureKind::Scene,
            opt.figure_px,
            &|p, s| fig4_scene(workspace, first, camera, p, s, opt.figure_px),
        )?;
    }
    for (test, stem) in tests.iter().zip(file_stems(&tests)) {
        if let Some(run) = showcase_run(runs, test) {
            figs.add(
                &format!("fig9a_{stem}"),
                &format!(
                    "Fig. 9(a): {} at {:.1} T: start, the hand enters V_OS, hand-over.",
                    test.title(),
                    run.speed_factor
                ),
                FigureKind::Scene,
                (opt.scene_px.0 * 3, opt.scene_px.1),
                &|p, s| scene_stills(workspace, run, camera, p, s, opt.scene_px),
            )?;
        }
    }
    Ok(())
}

/// Writes the animated GIF of each test's showcase run.
fn animations(
    out_dir: &Path,
    workspace: &Workspace,
    runs: &[&RunResult],
    camera: Camera,
    opt: &RenderOptions,
) -> Result<Vec<FigureFile>, ReportError> {
    let mut figures = Vec::new();
    let tests = tests_in(runs);
    for (test, stem) in tests.iter().zip(file_stems(&tests)) {
        if let Some(run) = showcase_run(runs, test) {
            let gif = out_dir.join(format!("anim_{stem}.gif"));
            let frames =
                scene_animation(workspace, run, camera, &gif, opt.gif_px, opt.gif_max_frames)?;
            figures.push(FigureFile {
                id: format!("anim_{stem}"),
                caption: format!(
                    "Animation of {} at {:.1} T (real time, loops).",
                    test.title(),
                    run.speed_factor
                ),
                kind: FigureKind::Animation,
                raster: gif,
                svg: None,
                size_px: opt.gif_px,
                series: scene3d::scene_legend(run).len(),
                frames,
            });
        }
    }
    Ok(figures)
}

/// Writes `report.html` showing `meta`'s tables and `figures`; returns its path.
fn write_page(
    out_dir: &Path,
    meta: &ReportMeta,
    figures: &[FigureFile],
    warnings: &[String],
) -> Result<PathBuf, ReportError> {
    let title = if meta.title.is_empty() {
        "Hand-over report"
    } else {
        meta.title.as_str()
    };
    let html_path = out_dir.join("report.html");
    let html = report_html(
        out_dir,
        &HtmlInput {
            title,
            scenario_toml: &meta.scenario_toml,
            metrics: &meta.metrics,
            findings: &meta.findings,
            timing: &meta.timing,
            figures,
            replay_file: "replay.mcap",
            embed_images: meta.render.embed_images,
            links: &meta.links,
            warnings,
        },
    )?;
    std::fs::write(&html_path, html).map_err(|e| ReportError::io(&html_path, e))?;
    Ok(html_path)
}

/// Writes every figure, the GIFs, `report.html`, `replay.mcap` and `report_files.json` into
/// `out_dir` (created if needed). `runs` are drawn in the order given; the tables and
/// findings shown are `meta`'s, as given.
///
/// # Errors
/// [`ReportError`] naming the file that failed: invalid input (an invalid workspace, no
/// runs, a run without ticks), or an I/O, rendering or MCAP error.
pub fn render_all(
    out_dir: &Path,
    workspace: &Workspace,
    runs: &[&RunResult],
    meta: &ReportMeta,
) -> Result<ReportFiles, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    check_input(out_dir, workspace, runs)?;
    let opt = &meta.render;
    let camera = Camera::default();
    let mcap_path = out_dir.join("replay.mcap");
    // The animations and the replay are independent of the charts: run them beside them
    // (two cores).
    let (figures, replay) = std::thread::scope(|scope| {
        let replay_job = scope.spawn(|| write_replay(workspace, runs, &mcap_path));
        let gif_job = scope.spawn(|| animations(out_dir, workspace, runs, camera, opt));
        let mut figs = Figures {
            out_dir,
            opt,
            list: Vec::new(),
        };
        draw_charts(&mut figs, workspace, runs, &meta.timing)?;
        draw_scenes(&mut figs, workspace, runs, camera)?;
        let gifs = gif_job
            .join()
            .map_err(|_| ReportError::render(out_dir, "the GIF thread panicked"))??;
        figs.list.extend(gifs);
        let replay = replay_job
            .join()
            .map_err(|_| ReportError::render(&mcap_path, "the replay thread panicked"))??;
        Ok::<_, ReportError>((figs.list, replay))
    })?;
    let warnings = handover_results::distinct_warnings(runs.iter().copied());
    let html = write_page(out_dir, meta, &figures, &warnings)?;
    let files = ReportFiles {
        out_dir: out_dir.to_path_buf(),
        figures,
        html,
        mcap: mcap_path,
        replay,
    };
    let manifest = out_dir.join("report_files.json");
    // The manifest names its files relative to its own folder, so the folder can be moved
    // (and renamed into place by an atomic write) without the manifest going stale.
    let rel = |p: &Path| p.strip_prefix(out_dir).unwrap_or(p).to_path_buf();
    let mut relative = files.clone();
    relative.out_dir = PathBuf::from(".");
    for f in &mut relative.figures {
        f.raster = rel(&f.raster);
        f.svg = f.svg.as_deref().map(rel);
    }
    relative.html = rel(&relative.html);
    relative.mcap = rel(&relative.mcap);
    let json = serde_json::to_string_pretty(&relative)
        .map_err(|e| ReportError::invalid(&manifest, e.to_string()))?;
    std::fs::write(&manifest, json).map_err(|e| ReportError::io(&manifest, e))?;
    Ok(files)
}
