//! Errors of the simulator. Each wraps the error of the crate it came from as its
//! [`std::error::Error::source`], so the cause is never flattened into text; each message
//! also reads whole on its own (it includes its source's text), and the command line prints
//! a cause only when the message does not already contain it.

use handover_calib::CalibError;
use handover_control::ControlError;
use handover_core::WorkspaceError;
use handover_perception::PerceptionError;
use handover_results::ResultsError;
use handover_robot::RobotError;

/// What can go wrong when loading a scenario or running an experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scenario file is malformed or a value is out of range.
    #[error("scenario {origin}: {reason}")]
    Scenario {
        /// The file (or `embedded default`).
        origin: String,
        /// What is wrong, naming the key.
        reason: String,
    },
    /// A campaign spec (`handover sweep --spec`) is malformed or a value is out of range.
    #[error("campaign spec {origin}: {reason}")]
    Spec {
        /// The spec file (or what was checked, e.g. `shard`).
        origin: String,
        /// What is wrong, naming the key.
        reason: String,
    },
    /// A campaign spec is not valid TOML for a spec (unknown key, wrong type).
    #[error("campaign spec {origin}")]
    SpecToml {
        /// The spec file.
        origin: String,
        /// The TOML error, naming the line and key.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The scenario file is not valid TOML for a scenario (unknown key, wrong type).
    #[error("scenario {origin}: {source}")]
    ScenarioToml {
        /// The file (or `embedded default`).
        origin: String,
        /// The TOML error, naming the line and key.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The scenario could not be written as TOML.
    #[error("scenario {origin}: cannot write it as TOML: {source}")]
    ScenarioWrite {
        /// The scenario's name.
        origin: String,
        /// The TOML error.
        #[source]
        source: toml::ser::Error,
    },
    /// The scenario's `[workspace]` is invalid.
    #[error("scenario {origin}: {source}")]
    Workspace {
        /// The file.
        origin: String,
        /// The workspace error, naming the key below `[workspace]`.
        #[source]
        source: WorkspaceError,
    },
    /// A recording named by a test cannot be read.
    #[error("test {test}: cannot read {path}: {source}", path = path.display())]
    RecordingIo {
        /// Test name.
        test: String,
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A test's human source could not be prepared (a plain reason of this crate).
    #[error("test {test}: {reason}")]
    Human {
        /// Test name.
        test: String,
        /// What went wrong.
        reason: String,
    },
    /// A test's human motion could not be read, segmented, placed or resampled.
    #[error("test {test}: {source}")]
    Motion {
        /// Test name.
        test: String,
        /// The perception error.
        #[source]
        source: PerceptionError,
    },
    /// The robot model could not be built.
    #[error("robot: {source}")]
    Robot {
        /// The robot error (it names the URDF file and element).
        #[source]
        source: RobotError,
    },
    /// The robot model cannot be controlled as given.
    #[error("robot: {0}")]
    RobotUnfit(String),
    /// The controller configuration is invalid.
    #[error("controller: {source}")]
    Controller {
        /// The controller's error.
        #[source]
        source: ControlError,
    },
    /// The controller configuration does not fit the robot.
    #[error("controller: {0}")]
    ControllerUnfit(String),
    /// The sensors or the fusion could not be built.
    #[error("sensors: {source}")]
    Sensors {
        /// The perception error.
        #[source]
        source: PerceptionError,
    },
    /// Calibrating a sensor at start-up failed.
    #[error("sensors: calibrating {sensor}: {source}")]
    Calibration {
        /// The sensor's name.
        sensor: String,
        /// The calibration error.
        #[source]
        source: CalibError,
    },
    /// Writing results failed.
    #[error(transparent)]
    Results(#[from] ResultsError),
}

impl From<ControlError> for SimError {
    fn from(source: ControlError) -> Self {
        Self::Controller { source }
    }
}

impl From<RobotError> for SimError {
    fn from(source: RobotError) -> Self {
        Self::Robot { source }
    }
}

impl SimError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        Self::Results(ResultsError::io(path, source))
    }
}
