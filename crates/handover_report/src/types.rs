//! The plain option and output types of the report: how to render, what the caller gives
//! besides the runs ([`ReportMeta`]), and what [`crate::render_all`] hands back.
//!
//! The runs themselves ([`handover_results::RunResult`]) and the workspace
//! ([`handover_core::Workspace`]) are not the report's types: it draws them as given.
//!
//! All lengths are metres in the world frame F_R (origin at the robot base, z up; the person
//! stands on the +x side facing −x), all times seconds, unless a name says otherwise.

use std::path::PathBuf;

use handover_results::{Finding, MetricsTable, TimingRow};

/// Sizes and switches for rendering.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderOptions {
    /// Pixel size of the 2-D figures (width, height). Default 960 × 640.
    pub figure_px: (u32, u32),
    /// Pixel size of one 3-D still frame. Default 640 × 480.
    pub scene_px: (u32, u32),
    /// Pixel size of the animated GIFs. Default 640 × 480 (overlay text of 14–17 px).
    pub gif_px: (u32, u32),
    /// Most frames per GIF (the run is cut into at most this many frames, played in real
    /// time). Default 45.
    pub gif_max_frames: usize,
    /// Embed images in `report.html` as data URIs (true, one self-contained file) or refer to
    /// the files beside it (false). Default true.
    pub embed_images: bool,
    /// Also write SVG versions of the 2-D figures and stills. Default true.
    pub write_svg: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            figure_px: (960, 640),
            scene_px: (640, 480),
            gif_px: (640, 480),
            gif_max_frames: 45,
            embed_images: true,
            write_svg: true,
        }
    }
}

impl RenderOptions {
    /// Small sizes for tests and quick previews.
    pub fn small() -> Self {
        Self {
            figure_px: (480, 320),
            scene_px: (320, 240),
            gif_px: (240, 180),
            gif_max_frames: 8,
            ..Self::default()
        }
    }
}

/// Everything the report shows besides the runs and the workspace, all given by the caller
/// (the numbers come from `handover_results`; the report only draws them).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ReportMeta {
    /// Page title; empty gives "Hand-over report".
    pub title: String,
    /// The scenario as TOML text (shown verbatim).
    pub scenario_toml: String,
    /// The metrics table, one row per run ([`handover_results::metrics_table`]).
    pub metrics: MetricsTable,
    /// The paper's findings with ours and a verdict ([`handover_results::findings()`]).
    pub findings: Vec<Finding>,
    /// Per-stage timing beside the paper's Table 2
    /// ([`handover_results::StageTimings::table_rows`]).
    pub timing: Vec<TimingRow>,
    /// Sizes and switches.
    pub render: RenderOptions,
    /// Links to the run's other files and pages, shown at the top of `report.html` (for
    /// example `summary.csv`, `summary.json`, `minimum_jerk/report.html`); each `href` is
    /// relative to the page's folder. Empty: no list.
    #[serde(default)]
    pub links: Vec<PageLink>,
}

/// A link from the page to another file of the run: `<a href="{href}">{label}</a>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct PageLink {
    /// Where it points, relative to the page's folder (`summary.csv`, `../report.html`).
    pub href: String,
    /// What the page shows (`per-run numbers (CSV)`); empty: the `href` itself.
    pub label: String,
}

impl PageLink {
    /// A link to `href` (relative) shown as `label`.
    pub fn new(href: impl Into<String>, label: impl Into<String>) -> Self {
        Self {
            href: href.into(),
            label: label.into(),
        }
    }
}

/// What kind of picture a [`FigureFile`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// A 2-D chart (PNG + SVG).
    Chart,
    /// A still of the 3-D scene (PNG + SVG).
    Scene,
    /// An animated GIF of the 3-D scene.
    Animation,
}

/// One figure written to disk.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FigureFile {
    /// Stable identifier (`fig9b_distance_time`, `fig9a_<test>`, `anim_<test>`, where `<test>`
    /// is the test's name, e.g. `anim_kth_giver`); also the file stem.
    pub id: String,
    /// The caption shown in the HTML page.
    pub caption: String,
    /// What kind of picture it is.
    pub kind: FigureKind,
    /// The raster file (PNG, or GIF for animations).
    pub raster: PathBuf,
    /// The SVG file, when one was written.
    pub svg: Option<PathBuf>,
    /// Pixel size (width, height).
    pub size_px: (u32, u32),
    /// Number of labelled data series drawn (legend entries), summed over panels.
    pub series: usize,
    /// Number of frames (1 for stills and charts).
    pub frames: usize,
}

/// Counts of what went into the replay file.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ReplaySummary {
    /// (topic, schema name, message count), sorted by topic.
    pub topics: Vec<(String, String, u64)>,
    /// Total messages.
    pub messages: u64,
    /// Start offset of each run on the replay clock (run name, ns).
    pub run_offsets_ns: Vec<(String, u64)>,
}

/// Everything [`crate::render_all`] wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReportFiles {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Every figure, in the order shown in the HTML page.
    pub figures: Vec<FigureFile>,
    /// `report.html`.
    pub html: PathBuf,
    /// `replay.mcap`.
    pub mcap: PathBuf,
    /// What the replay contains.
    pub replay: ReplaySummary,
}
