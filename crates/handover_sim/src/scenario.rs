//! Scenarios: everything one experiment needs, in one TOML file.
//!
//! A scenario holds the robot, the servo model, the workspace (V_OS, the meeting spheres
//! V_MP, R_H, the table), the controller, the two virtual sensors, the
//! calibration markers, the human source of each test, the speed factors and the faults
//! injected into the sensors ([`FaultsConfig`]). Unknown keys
//! are errors; every key carries its unit. `handover config print-default` prints the
//! embedded default ([`Scenario::default_experiment`]); every run writes the fully resolved
//! scenario next to its results (`resolved_scenario.toml`).

use handover_calib::MarkerLayout;
use handover_control::{ControllerConfig, ControllerMode};
use handover_core::{Side, Workspace};
pub use handover_perception::RecordingFormat;
use handover_perception::{
    FusionConfig, PerceptionError, SensorFaults, SensorLayout, TransformSpec,
};
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// How the controller sees the person.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensing {
    /// Two virtual Kinect v2 sensors (noise, occlusion, dropped frames) and duplex fusion,
    /// as in the paper.
    VirtualKinects,
    /// The true skeleton, no sensors and no fusion (for comparison).
    Ideal,
}

impl Sensing {
    /// The scenario's name of this mode (`virtual_kinects`, `ideal`).
    pub fn name(self) -> &'static str {
        match self {
            Sensing::VirtualKinects => "virtual_kinects",
            Sensing::Ideal => "ideal",
        }
    }
}

/// The arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// `"iiwa14"` for the built-in LBR iiwa 14 R820, or a path to a URDF file (relative
    /// paths are resolved against the scenario file's folder).
    pub model: String,
    /// URDF base link (default: the root). Ignored for `iiwa14`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_frame: Option<String>,
    /// URDF tip frame (default: the last link of the chain). Ignored for `iiwa14`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_frame: Option<String>,
}

/// The first-order servo model of every axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// Velocity time constant of every axis (s), > 0. Default 0.05 (see
    /// `handover_robot::DEFAULT_SERVO_TIME_CONSTANT_S`). The one place it is set: the
    /// controller's TCP-cap check predicts this servo ([`Scenario::controller_config`]).
    pub time_constant_s: f64,
    /// Internal integration steps per sensor period (≥ 1). The paper integrates once per
    /// Kinect sample (1); the default 4 resolves the servo lag more finely.
    pub substeps: u32,
}

/// How a recording is placed in the workspace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlacementRule {
    /// The documented rule (see [`crate::prepare_recording`]): the person upright and facing the
    /// robot (rotation from the torso, `handover_perception::PersonPlacement`), then
    /// translated so that the hand's rest point at the end of the chosen reach lies on the
    /// test's meeting point. Only a rigid transform: the motion is never edited.
    HandAtMeetingPoint,
    /// A transform given by the user.
    Given {
        /// The rigid transform from the recording's frame to the world frame F_R.
        world_from_recording: TransformSpec,
    },
}

/// Where a test's human motion comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HumanSource {
    /// A real recording: one segmented reach of it.
    Recording {
        /// `embedded:<folder>/<file>` for a recording that ships inside the program
        /// (`data/recordings/`), or a path (relative to the scenario file's folder).
        recording: String,
        /// File format.
        format: RecordingFormat,
        /// Which outgoing reach of the recording (0-based, in time order).
        reach_index: usize,
        /// The reaching (and receiving) arm.
        arm: Side,
        /// Placement in the workspace.
        placement: PlacementRule,
    },
    /// A synthetic minimum-jerk reach (Flash & Hogan 1985) to the exact meeting point, on a
    /// standing body with a two-link arm (`handover_perception::SyntheticReach`).
    MinimumJerk {
        /// The reaching (and receiving) arm.
        arm: Side,
        /// Horizontal position (m) of the person's shoulder center (SpineShoulder), world.
        body_position_m: [f64; 2],
        /// Height (m) of the shoulder center above the world origin (the table top).
        shoulder_height_m: f64,
        /// Start of the hand path (m), world frame; the end is the meeting point.
        hand_start_m: [f64; 3],
        /// Reach duration at speed factor 1 (s).
        duration_s: f64,
    },
}

/// Faults injected into each virtual sensor (scenario table `[faults]`, with
/// `[faults.sensor_a]` and `[faults.sensor_b]`; see [`handover_perception::faults`] for the
/// keys, units and bounds). The default is no fault. With `sensing = "ideal"` any fault is
/// an error (there are no sensors to fault).
///
/// ```toml
/// [faults.sensor_b]
/// blind = true
/// [faults.sensor_a]
/// outages = [{ start_s = 1.0, duration_s = 0.5 }]
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultsConfig {
    /// Faults of `sensor_a`.
    pub sensor_a: SensorFaults,
    /// Faults of `sensor_b`.
    pub sensor_b: SensorFaults,
}

impl FaultsConfig {
    /// The faults of sensor `i` (0 = `sensor_a`, 1 = `sensor_b`), in the rig's order, with
    /// the sensor's name.
    ///
    /// # Panics
    /// If `i > 1`.
    pub fn sensor(&self, i: usize) -> (&'static str, &SensorFaults) {
        match i {
            0 => ("sensor_a", &self.sensor_a),
            1 => ("sensor_b", &self.sensor_b),
            _ => panic!("sensor index {i} out of range (two sensors)"),
        }
    }

    /// True when no sensor has a fault.
    pub fn is_empty(&self) -> bool {
        self.sensor_a.is_empty() && self.sensor_b.is_empty()
    }
}

/// Keys a scenario file may no longer hold, each with what to write instead (the error
/// names both).
pub const REMOVED_KEYS: &[(&str, &str)] = &[(
    "controller.servo_time_constant_s",
    "the servo's time constant is set once, as `[servo] time_constant_s` (the controller's TCP-cap check predicts that servo)",
)];

/// One test: a human motion toward one meeting point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestConfig {
    /// Short name (`test1`), used in folder names.
    pub name: String,
    /// Which set it belongs to (`recorded`, `minimum_jerk`).
    pub set: String,
    /// Number of the meeting point, counting from 1 like the paper's MP1–MP4: `1` is the
    /// first entry of `workspace.meeting_spheres` ([`TestConfig::meeting_index`]).
    pub meeting_point: usize,
    /// The human motion.
    pub human: HumanSource,
    /// This test's controller mode, overriding `[controller] mode` (`reactive` or
    /// `predictive`); absent: the scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_mode: Option<ControllerMode>,
}

impl TestConfig {
    /// The 0-based index of this test's sphere in `workspace.meeting_spheres`:
    /// `meeting_point − 1` (validated ≥ 1 by [`Scenario::validate`]; 0 maps to 0).
    pub fn meeting_index(&self) -> usize {
        self.meeting_point.saturating_sub(1)
    }

    /// The controller mode of this test: its own `controller_mode`, else `scenario_mode`.
    pub fn mode(&self, scenario_mode: ControllerMode) -> ControllerMode {
        self.controller_mode.unwrap_or(scenario_mode)
    }
}

/// A whole experiment. Every top-level key and every `[controller]` and `[workspace]` key may be left out of
/// a file: what is missing takes the value of the embedded default
/// ([`Scenario::default_experiment`]), so a file can say only what it changes. The `[sensors]`,
/// `[markers]` and `[[tests]]` tables, when given, are given whole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name of the scenario.
    pub name: String,
    /// Seed of every random generator (each run derives its own stream from it).
    pub seed: u64,
    /// Sensor and control rate (Hz). The paper: 30.
    pub rate_hz: f64,
    /// Time-scaling factors of the reach duration T (the paper: 0.6, 0.8, 1, 1.3, 1.6).
    pub speed_factors: Vec<f64>,
    /// Time before the reach onset at which a run starts (s).
    pub lead_time_s: f64,
    /// Longest wait after the hand stops before a run is ended without a hand-over (s).
    pub max_wait_after_hand_stop_s: f64,
    /// Time recorded after the hand-over (s).
    pub after_hand_over_s: f64,
    /// Virtual Kinects + fusion, or ideal sensing.
    pub sensing: Sensing,
    /// Calibrate the virtual sensors from rendered marker clouds at start-up (the paper's
    /// initialisation) and fuse with the estimated poses.
    pub calibrate_sensors: bool,
    /// The arm.
    pub robot: RobotConfig,
    /// The servo model.
    pub servo: ServoConfig,
    /// The collaborative workspace: V_OS, the meeting spheres V_MP, R_H and the table.
    pub workspace: Workspace,
    /// The controller's gains and limits.
    pub controller: ControllerConfig,
    /// The two virtual sensors.
    pub sensors: SensorLayout,
    /// The duplex fusion.
    pub fusion: FusionConfig,
    /// The calibration markers.
    pub markers: MarkerLayout,
    /// The tests.
    pub tests: Vec<TestConfig>,
    /// Faults injected into the virtual sensors (default: none).
    pub faults: FaultsConfig,
}

impl Default for Scenario {
    /// [`Scenario::default_experiment`].
    fn default() -> Self {
        Self::default_experiment()
    }
}

impl Scenario {
    /// Every file this scenario reads, each with the key that names it: `robot.model` (a URDF
    /// path, not `iiwa14`) and `tests[i].human.recording` (a path, not `embedded:`), resolved
    /// as the run resolves them (relative paths against `base_dir`, the scenario file's
    /// folder). Commands check their outputs against these, so that `--force` never deletes
    /// an input.
    pub fn input_paths(
        &self,
        base_dir: Option<&std::path::Path>,
    ) -> Vec<(String, std::path::PathBuf)> {
        let resolve = |name: &str| {
            let p = std::path::Path::new(name);
            match base_dir {
                Some(d) if p.is_relative() => d.join(p),
                _ => p.to_path_buf(),
            }
        };
        let mut out = Vec::new();
        if self.robot.model != "iiwa14" {
            out.push(("robot.model".to_owned(), resolve(&self.robot.model)));
        }
        for (i, t) in self.tests.iter().enumerate() {
            if let HumanSource::Recording { recording, .. } = &t.human
                && !recording.starts_with(crate::embedded::EMBEDDED_PREFIX)
            {
                out.push((format!("tests[{i}].human.recording"), resolve(recording)));
            }
        }
        out
    }

    /// Parses a scenario from TOML text; `origin` names the file in errors.
    ///
    /// # Errors
    /// [`SimError::ScenarioToml`] for text that is not a scenario (naming the file, line and
    /// key), [`SimError::Scenario`] or [`SimError::Workspace`] for a value out of range.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SimError> {
        // Keys that were removed, named with their replacement. Text that is not TOML at all
        // gets its error from the parse below.
        if let Ok(table) = text.parse::<toml::Table>() {
            for (old, new) in REMOVED_KEYS {
                let mut v = Some(&table);
                let parts: Vec<&str> = old.split('.').collect();
                for p in &parts[..parts.len() - 1] {
                    v = v.and_then(|t| t.get(*p)).and_then(|x| x.as_table());
                }
                if v.is_some_and(|t| t.contains_key(parts[parts.len() - 1])) {
                    return Err(SimError::Scenario {
                        origin: origin.to_owned(),
                        reason: format!("{old}: this key was removed; {new}"),
                    });
                }
            }
        }
        let s: Scenario = toml::from_str(text).map_err(|source| SimError::ScenarioToml {
            origin: origin.to_owned(),
            source: Box::new(source),
        })?;
        s.validate(origin)?;
        Ok(s)
    }

    /// The controller configuration of a run: `[controller]` with the servo time constant the
    /// TCP-cap check predicts taken from the servo model, `servo.time_constant_s` (the one
    /// place it is set).
    pub fn controller_config(&self) -> ControllerConfig {
        let mut c = self.controller.clone();
        c.servo_time_constant_s = self.servo.time_constant_s;
        c
    }

    /// The scenario as TOML text.
    ///
    /// # Errors
    /// [`SimError::ScenarioWrite`] if a value cannot be written as TOML (not expected).
    pub fn to_toml_string(&self) -> Result<String, SimError> {
        toml::to_string(self).map_err(|source| SimError::ScenarioWrite {
            origin: self.name.clone(),
            source,
        })
    }

    /// Checks every key that does not need the robot model or the recordings: every number
    /// finite and inside its range ([`handover_core::bounds::BOUNDS`]), then this crate's
    /// rules, the workspace, the controller, the sensors, the markers and the faults. The
    /// rest ([`crate::prepare_from`]: q0 inside the joint limits, the length of every run)
    /// follows when the experiment is prepared; `handover config check` and `handover run`
    /// both go through [`crate::prepare_from`].
    ///
    /// # Errors
    /// [`SimError::Scenario`] naming `origin` (the file), the key (its full dotted path) and
    /// the reason or the allowed range.
    pub fn validate(&self, origin: &str) -> Result<(), SimError> {
        let bad = |key: &str, why: String| SimError::Scenario {
            origin: origin.to_owned(),
            reason: format!("{key}: {why}"),
        };
        // Before the range check, so that a 0 says why it is wrong.
        for (i, t) in self.tests.iter().enumerate() {
            if t.meeting_point == 0 {
                return Err(bad(
                    &format!("tests[{i}].meeting_point"),
                    format!(
                        "is 0, but meeting points count from 1 (1 = MP1, the first of the {} workspace.meeting_spheres)",
                        self.workspace.meeting_spheres.len()
                    ),
                ));
            }
        }
        handover_core::bounds::check_all(self, "", "").map_err(|e| SimError::Scenario {
            origin: origin.to_owned(),
            reason: e.to_string(),
        })?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(bad("rate_hz", format!("must be > 0, got {}", self.rate_hz)));
        }
        if self.speed_factors.is_empty() {
            return Err(bad("speed_factors", "must not be empty".into()));
        }
        for f in &self.speed_factors {
            if !(f.is_finite() && *f > 0.0) {
                return Err(bad(
                    "speed_factors",
                    format!("each factor must be > 0, got {f}"),
                ));
            }
        }
        for (key, v) in [
            ("lead_time_s", self.lead_time_s),
            (
                "max_wait_after_hand_stop_s",
                self.max_wait_after_hand_stop_s,
            ),
            ("after_hand_over_s", self.after_hand_over_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        if !(self.servo.time_constant_s.is_finite() && self.servo.time_constant_s > 0.0) {
            return Err(bad(
                "servo.time_constant_s",
                format!("must be > 0, got {}", self.servo.time_constant_s),
            ));
        }
        if self.servo.substeps == 0 {
            return Err(bad("servo.substeps", "must be ≥ 1".into()));
        }
        self.workspace
            .validate()
            .map_err(|source| SimError::Workspace {
                origin: origin.to_owned(),
                source,
            })?;
        if self.tests.is_empty() {
            return Err(bad("tests", "at least one test is needed".into()));
        }
        for i in 0..2 {
            let (name, f) = self.faults.sensor(i);
            if let Err(e) = f.validate(name) {
                let reason = match e {
                    PerceptionError::Config { reason } => reason,
                    other => other.to_string(),
                };
                return Err(SimError::Scenario {
                    origin: origin.to_owned(),
                    reason,
                });
            }
            if self.sensing == Sensing::Ideal && !f.is_empty() {
                return Err(bad(
                    &format!("faults.{name}"),
                    "faults are set but sensing is \"ideal\" (no sensors to fault); remove the [faults] table or use sensing = \"virtual_kinects\"".into(),
                ));
            }
        }
        // The embedded configurations' own rules, named by their full key in this file.
        handover_control::ControllerParams::try_from(self.controller_config()).map_err(|e| {
            SimError::Scenario {
                origin: origin.to_owned(),
                reason: format!("controller.{e}"),
            }
        })?;
        // The predictive mode's ready point: inside V_OS, above the table (`ready_point`).
        if self
            .tests
            .iter()
            .any(|t| t.mode(self.controller.mode) == ControllerMode::Predictive)
        {
            crate::ready_point::check_ready_point_in_workspace(self, origin)?;
        }
        let reason_of = |e: PerceptionError| match e {
            PerceptionError::Config { reason } => reason,
            other => other.to_string(),
        };
        if self.sensing == Sensing::VirtualKinects {
            self.sensors.validate().map_err(|e| SimError::Scenario {
                origin: origin.to_owned(),
                reason: format!("sensors.{}", reason_of(e)),
            })?;
            self.markers.validate().map_err(|e| SimError::Scenario {
                origin: origin.to_owned(),
                reason: match e {
                    handover_calib::CalibError::InvalidConfig { reason, .. } => {
                        format!("markers.{reason}")
                    }
                    other => format!("markers: {other}"),
                },
            })?;
        }
        let n_mp = self.workspace.meeting_spheres.len();
        let mut names = std::collections::BTreeSet::new();
        for (i, t) in self.tests.iter().enumerate() {
            if t.meeting_point > n_mp {
                return Err(bad(
                    &format!("tests[{i}].meeting_point"),
                    format!(
                        "is {} but workspace.meeting_spheres has {n_mp} spheres (meeting points count from 1: 1..={n_mp})",
                        t.meeting_point
                    ),
                ));
            }
            if t.name.is_empty() || t.name.contains(['/', '\\']) || !names.insert(t.name.clone()) {
                return Err(bad(
                    &format!("tests[{i}].name"),
                    format!(
                        "'{}' must be non-empty, unique and contain no path separator",
                        t.name
                    ),
                ));
            }
            // Test and set names become folder names (`runs/<test>_x<speed>`, `<out>/<set>/`).
            for (key, name) in [("name", &t.name), ("set", &t.set)] {
                handover_core::names::check_file_name(name)
                    .map_err(|e| bad(&format!("tests[{i}].{key}"), e))?;
            }
            if let HumanSource::MinimumJerk { duration_s, .. } = &t.human
                && !(duration_s.is_finite() && *duration_s > 0.0)
            {
                return Err(bad(
                    &format!("tests[{i}].human.duration_s"),
                    format!("must be > 0, got {duration_s}"),
                ));
            }
        }
        Ok(())
    }
}
