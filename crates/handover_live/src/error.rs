//! Errors of the live mode.

use std::path::PathBuf;

/// An error of the live loop or the sender. Malformed datagrams are never errors: they are
/// counted and dropped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// A socket or file operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done (with the address or path).
        what: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A configuration value is invalid.
    #[error("{0}")]
    Config(String),
    /// The scenario, robot or pipeline could not be prepared.
    #[error(transparent)]
    Sim(#[from] handover_sim::SimError),
    /// The calibration file could not be read.
    #[error(transparent)]
    Calib(#[from] handover_calib::CalibError),
    /// A recording or view could not be read.
    #[error(transparent)]
    Perception(#[from] handover_perception::PerceptionError),
    /// The summary could not be written.
    #[error("writing {path}: {source}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl LiveError {
    /// An I/O error while doing `what`.
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            what: what.into(),
            source,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, LiveError>;
