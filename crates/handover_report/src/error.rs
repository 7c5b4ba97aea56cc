//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while writing a report. Each variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// Creating a directory or writing a file failed.
    #[error("i/o error on {path:?}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Plotting failed (backend or layout error).
    #[error("rendering {path:?} failed: {message}")]
    Render {
        /// The figure file being drawn.
        path: PathBuf,
        /// What the plotting library said.
        message: String,
    },
    /// Writing the MCAP replay failed.
    #[error("writing the replay {path:?} failed: {message}")]
    Mcap {
        /// The replay file.
        path: PathBuf,
        /// What the MCAP writer said.
        message: String,
    },
    /// The input cannot be drawn (no runs, an empty run, non-finite geometry, ...).
    #[error("invalid report input: {message} (while writing {path:?})")]
    InvalidInput {
        /// The file that was about to be written.
        path: PathBuf,
        /// What is wrong with the input.
        message: String,
    },
    /// The embedded font could not be registered with the plotting library.
    #[error("the embedded DejaVu Sans font could not be registered")]
    Font,
}

impl ReportError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn render(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Self::Render {
            path: path.into(),
            message: message.to_string(),
        }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::InvalidInput {
            path: path.into(),
            message: message.into(),
        }
    }
}
