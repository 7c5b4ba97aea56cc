//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading inputs or calibrating.
///
/// Fields carry units in their names (`_m` metres, `_deg` degrees). Frames are counted from 0
/// in the order the clouds were given; markers are labelled 1, 2, 3 as in the layout file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// A file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A PLY file is not one this crate reads (empty, malformed, truncated, big-endian, no x/y/z …).
    #[error("PLY file {}: {reason}", path.display())]
    Ply {
        /// The file (or a description of the source, such as `<memory>`).
        path: PathBuf,
        /// Why it was refused.
        reason: String,
    },
    /// A TOML file could not be parsed or has the wrong shape.
    #[error("TOML file {}: {reason}", path.display())]
    Toml {
        /// The file (or `<string>`).
        path: PathBuf,
        /// The parser's message.
        reason: String,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid {what}: {reason}")]
    InvalidConfig {
        /// Which configuration (for example `marker layout`).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// No point cloud was given, or a cloud has no usable point.
    #[error("no usable points: {reason}")]
    NoData {
        /// Details.
        reason: String,
    },
    /// Fewer than three markers were found in a frame.
    #[error(
        "frame {frame}: {found} of 3 markers found ({candidates} sphere candidates); missing: {}",
        describe_markers(missing_markers)
    )]
    MarkerMissing {
        /// Frame index.
        frame: usize,
        /// How many layout markers could be identified.
        found: usize,
        /// Sphere candidates the detector produced (after clustering and fitting).
        candidates: usize,
        /// The missing markers' labels (1-based) when they can be told apart, else empty.
        missing_markers: Vec<u8>,
    },
    /// Sphere candidates exist, but no three of them form the layout's triangle.
    #[error(
        "frame {frame}: no three of the {candidates} sphere candidates match the layout triangle \
         (best largest side error {best_side_error_m:.4} m, limit {limit_m:.4} m)"
    )]
    TriangleMismatch {
        /// Frame index (or `usize::MAX` for the multi-frame average).
        frame: usize,
        /// Sphere candidates in the frame.
        candidates: usize,
        /// The smallest largest-side error over all triples (m).
        best_side_error_m: f64,
        /// The accepted largest-side error (m).
        limit_m: f64,
    },
    /// Two different sets of candidates both match the layout triangle.
    #[error(
        "frame {frame}: marker identification is ambiguous: two candidate triples match the layout \
         (largest side errors {best_side_error_m:.4} m and {second_side_error_m:.4} m, limit {limit_m:.4} m)"
    )]
    AmbiguousMarkers {
        /// Frame index.
        frame: usize,
        /// Largest side error of the best triple (m).
        best_side_error_m: f64,
        /// Largest side error of the second triple (m).
        second_side_error_m: f64,
        /// The accepted largest-side error (m).
        limit_m: f64,
    },
    /// The detected triangle is the mirror image of the layout (its normal points away from the sensor).
    #[error(
        "frame {frame}: the detected markers are the mirror image of the layout (jig normal points \
         {normal_dot_view:.3} along the direction to the sensor, expected > 0): two markers are \
         probably swapped in the layout file (1 → 2 → 3 must run counter-clockwise seen from above)"
    )]
    MirroredLayout {
        /// Frame index.
        frame: usize,
        /// Cosine between the jig's z axis and the direction from marker 1 to the sensor.
        normal_dot_view: f64,
    },
    /// A marker was found, but its fit is too poor to be trusted.
    #[error(
        "marker {marker}: sphere fit too poor (RMS {rms_m:.4} m, limit {limit_m:.4} m; \
         {inliers} sphere inliers per frame, at least {min_inliers} needed, or at least 1 with \
         {min_cone_points} cone points; it has {cone_points})"
    )]
    PoorFit {
        /// Marker label (1-based).
        marker: u8,
        /// Fit RMS with the radius fixed (m).
        rms_m: f64,
        /// Accepted RMS (m).
        limit_m: f64,
        /// Sphere inliers (mean per frame, rounded).
        inliers: usize,
        /// Required sphere inliers.
        min_inliers: usize,
        /// Points on the marker's cone (mean per frame, rounded).
        cone_points: usize,
        /// Cone points that make one sphere inlier enough.
        min_cone_points: usize,
    },
    /// The averaged marker triangle disagrees with the layout.
    #[error(
        "averaged marker triangle disagrees with the layout: largest side error {side_error_m:.4} m \
         exceeds {limit_m:.4} m"
    )]
    ResidualTooLarge {
        /// Largest side error (m).
        side_error_m: f64,
        /// Limit (m).
        limit_m: f64,
    },
    /// The calibration's own uncertainty estimate exceeds the accepted workspace error.
    #[error(
        "calibration too uncertain: 95 % of the Monte-Carlo draws keep the workspace (points \
         within {workspace_radius_m:.2} m of a marker) within {p95_m:.4} m, more than the \
         accepted {limit_m:.4} m; add frames or place the sensor nearer the markers"
    )]
    UncertaintyTooLarge {
        /// 95th percentile of the workspace error (m).
        p95_m: f64,
        /// Accepted value (m).
        limit_m: f64,
        /// Workspace radius around each marker (m).
        workspace_radius_m: f64,
    },
    /// A geometric computation had degenerate input (collinear points, too few points …).
    #[error("degenerate geometry: {reason}")]
    Degenerate {
        /// What was degenerate.
        reason: String,
    },
}

fn describe_markers(markers: &[u8]) -> String {
    if markers.is_empty() {
        "cannot tell which".to_owned()
    } else {
        markers
            .iter()
            .map(|m| format!("marker {m}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
