//! The plain input and output types of the report: what the simulator fills in, and what
//! [`crate::render_all`] hands back.
//!
//! All lengths are metres in the world frame F_R (origin at the robot base, z up; the person
//! stands on the +x side facing −x), all times seconds, unless a name says otherwise.

use std::path::PathBuf;

use handover_core::{Skeleton, TickRecord};

/// An axis-aligned box (the workbench), world frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableBox {
    /// Smallest corner (m).
    pub min_m: [f64; 3],
    /// Largest corner (m).
    pub max_m: [f64; 3],
}

/// The fixed geometry of the collaborative space (the paper's Table 2 and Figure 2).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneGeometry {
    /// Centre of the robot's operational sphere V_OS (m). Typical: `[0, 0, 0.36]` (joint 2).
    pub os_center_m: [f64; 3],
    /// Radius of V_OS (m). Paper: R_OS = 0.82.
    pub os_radius_m: f64,
    /// Centres of the meeting spheres V_MP (m), in test order (test 1 first). Usually 4.
    pub meeting_points_m: Vec<[f64; 3]>,
    /// Radius of each V_MP (m). Paper: R_MP = 0.20.
    pub mp_radius_m: f64,
    /// Distance at which the tool stops in front of the hand (m). Paper: R_H = 0.10.
    pub hand_stop_distance_m: f64,
    /// The workbench, if it should be drawn.
    pub table: Option<TableBox>,
}

impl SceneGeometry {
    /// The paper's sizes (R_OS = 0.82 m, R_MP = 0.2 m, R_H = 0.1 m) with V_OS centred at the
    /// shoulder joint (0, 0, 0.36) and four plausible meeting points ({left, right} ×
    /// {shoulder, hip} height, `shared/notes/algorithms.md` §0). The paper gives no numeric
    /// meeting points; the simulator should pass its own.
    pub fn paper_default() -> Self {
        Self {
            os_center_m: [0.0, 0.0, 0.36],
            os_radius_m: 0.82,
            meeting_points_m: vec![
                [0.55, -0.25, 0.45],
                [0.55, 0.25, 0.45],
                [0.55, -0.25, 0.05],
                [0.55, 0.25, 0.05],
            ],
            mp_radius_m: 0.20,
            hand_stop_distance_m: 0.10,
            table: Some(TableBox {
                min_m: [-0.3, -0.8, -0.05],
                max_m: [0.9, 0.8, 0.0],
            }),
        }
    }

    /// Checks that every number is finite and every radius positive.
    pub(crate) fn check(&self) -> Result<(), String> {
        let finite3 = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
        if !(finite3(&self.os_center_m) && self.os_radius_m.is_finite() && self.os_radius_m > 0.0) {
            return Err("V_OS centre or radius is not finite and positive".into());
        }
        if !(self.mp_radius_m.is_finite() && self.mp_radius_m > 0.0) {
            return Err(format!(
                "mp_radius_m = {} must be finite and > 0",
                self.mp_radius_m
            ));
        }
        if !self.meeting_points_m.iter().all(finite3) {
            return Err("a meeting point is not finite".into());
        }
        if let Some(t) = &self.table
            && (!finite3(&t.min_m) || !finite3(&t.max_m))
        {
            return Err("the table box is not finite".into());
        }
        Ok(())
    }
}

/// What each virtual sensor saw in one tick, already transformed into the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SensorViews {
    /// Sensor A's skeleton (world frame), if it delivered one this tick.
    pub a: Option<Skeleton>,
    /// Sensor B's skeleton (world frame), if it delivered one this tick.
    pub b: Option<Skeleton>,
}

/// One simulated run (one test at one speed), borrowed from the simulator's output.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunView<'a> {
    /// A short unique name, used in file names and topics (`test1_x1.0`).
    pub name: String,
    /// Which test / meeting point, 1..=4 (index into [`SceneGeometry::meeting_points_m`] + 1).
    pub test_index: usize,
    /// Speed factor applied to the recorded motion's duration: 0.6, 0.8, 1.0, 1.3 or 1.6 × T.
    pub speed_factor: f64,
    /// T: the time the hand takes to reach the meeting point and stop, in this run (s).
    pub reach_duration_s: f64,
    /// When the hand stopped (s), on the run's clock.
    pub hand_stop_time_s: f64,
    /// When the hand-over happened (s), if it did. `None` lets the report look for the first
    /// tick with status `hand_over_reached`.
    pub hand_over_time_s: Option<f64>,
    /// One record per tick, in time order.
    pub ticks: &'a [TickRecord],
    /// Per-tick sensor views (same length as `ticks`), or empty when not recorded.
    pub sensor_views: &'a [SensorViews],
}

impl RunView<'_> {
    /// True when the run was replayed at the recording's original speed (factor 1).
    pub fn is_original_speed(&self) -> bool {
        (self.speed_factor - 1.0).abs() < 1e-9
    }
}

/// A table for the HTML page: headers and rows of already formatted cells.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct MetricsTable {
    /// Column headers, with units (`waiting (s)`).
    pub headers: Vec<String>,
    /// Rows of cells; each row should have as many cells as there are headers.
    pub rows: Vec<Vec<String>>,
}

/// One claim of the paper, with the paper's number and ours side by side.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Finding {
    /// The claim in words ("hand-over happens at R_H = 0.1 m").
    pub claim: String,
    /// What the paper reports.
    pub paper: String,
    /// What we measured.
    pub ours: String,
}

/// One processing stage of the paper's Table 2, with our measured times beside it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimingRow {
    /// Stage name ("duplex Kinect fusion").
    pub stage: String,
    /// The paper's time (ms), when the paper gives one for this stage.
    pub paper_ms: Option<f64>,
    /// How the paper states it ("5 ms", "< 1 ms"), or empty.
    pub paper_text: String,
    /// Our median time per tick (µs).
    pub ours_median_us: f64,
    /// Our 99th percentile (µs).
    pub ours_p99_us: f64,
    /// Our worst case (µs).
    pub ours_max_us: f64,
}

/// Sizes and switches for rendering.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderOptions {
    /// Pixel size of the 2-D figures (width, height). Default 960 × 640.
    pub figure_px: (u32, u32),
    /// Pixel size of one 3-D still frame. Default 640 × 480.
    pub scene_px: (u32, u32),
    /// Pixel size of the animated GIFs. Default 480 × 360.
    pub gif_px: (u32, u32),
    /// Most frames per GIF (ticks are subsampled to fit). Default 45.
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
            gif_px: (480, 360),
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
            embed_images: true,
            write_svg: true,
        }
    }
}

/// Everything about the report that does not come from the ticks.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ReportMeta {
    /// Page title.
    pub title: String,
    /// The scenario as TOML text (shown verbatim).
    pub scenario_toml: String,
    /// The metrics table; `None` uses [`crate::metrics_table`].
    pub metrics: Option<MetricsTable>,
    /// The paper-vs-ours findings; `None` uses [`crate::default_findings`].
    pub findings: Option<Vec<Finding>>,
    /// Per-stage timing; `None` uses [`crate::timing_rows`].
    pub timing: Option<Vec<TimingRow>>,
    /// Sizes and switches.
    pub render: RenderOptions,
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
    /// Stable identifier (`fig9b`, `fig9c_test1`, `anim_test1`); also the file stem.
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
