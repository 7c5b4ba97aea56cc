//! Errors of the live view.

use std::path::PathBuf;

/// What went wrong when starting, publishing to or closing a [`crate::LiveViz`].
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The Foxglove WebSocket server could not start (port in use, bad address, …).
    #[error("the Foxglove WebSocket server on {host}:{port} could not start: {message}")]
    Server {
        /// The address it was asked to bind.
        host: String,
        /// The port it was asked to bind (0 = ephemeral).
        port: u16,
        /// The SDK's reason.
        message: String,
    },
    /// Creating, writing or closing the MCAP file failed.
    #[error("the MCAP file {path:?}: {message}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The SDK's reason.
        message: String,
    },
}
