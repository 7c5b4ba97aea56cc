//! The crate's error type.

use std::path::PathBuf;

/// Errors from reading, validating and configuring human-input data.
///
/// Every variant that comes from a file names the file (`path`, or the name given to a
/// `parse_*` function) and, where it applies, the 1-based line number.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PerceptionError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A line could not be parsed.
    #[error("{path}:{line}: {reason}")]
    Parse {
        /// The file (or source name).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong, with the offending text.
        reason: String,
    },
    /// The file holds no frame.
    #[error("{path}: no frame in the file")]
    Empty {
        /// The file (or source name).
        path: PathBuf,
    },
    /// A frame failed validation under the `Error` policy.
    #[error("{path}:{line}: {reason}")]
    Invalid {
        /// The file (or source name).
        path: PathBuf,
        /// 1-based line number of the offending frame (0 when the track was not read from a file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration: {reason}")]
    Config {
        /// What is wrong.
        reason: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, PerceptionError>;

pub(crate) fn config_err(reason: impl Into<String>) -> PerceptionError {
    PerceptionError::Config {
        reason: reason.into(),
    }
}
