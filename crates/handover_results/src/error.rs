//! Errors of the results layer.

/// Writing results failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ResultsError {
    /// A file or folder could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// An output path is refused before anything is written (non-empty without `--force`,
    /// a file where a folder is expected, equal to an input).
    #[error("output {}: {reason}", path.display())]
    Output {
        /// The output file or folder.
        path: std::path::PathBuf,
        /// Why it is refused.
        reason: String,
    },
}

impl ResultsError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
