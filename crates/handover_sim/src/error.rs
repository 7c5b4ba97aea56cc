//! Errors of the simulator.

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
    /// A test's human source could not be prepared.
    #[error("test {test}: {reason}")]
    Human {
        /// Test name.
        test: String,
        /// What went wrong.
        reason: String,
    },
    /// The robot model could not be built.
    #[error("robot: {0}")]
    Robot(String),
    /// The controller configuration is invalid.
    #[error("controller: {0}")]
    Controller(String),
    /// The sensors or the calibration failed.
    #[error("sensors: {0}")]
    Sensors(String),
    /// Writing results failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl SimError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
