//! Steps 5 (triangle check) and 6 of the module docs: from the averaged centers to the pose of
//! the jig, Kabsch and then the joint refit.

use nalgebra::Matrix6;

use super::average::MarkerEstimate;
use super::identify::sides;
use super::params::CalibParams;
use super::refine::joint_refine;
use crate::error::CalibError;
use crate::geometry::kabsch;
use crate::layout::MarkerLayout;
use handover_core::{Point3, Pose};

/// The registration of the jig in one sensor's frame.
#[derive(Debug, Clone)]
pub(crate) struct Registration {
    /// Measured minus layout side lengths `(d12, d13, d23)` of the averaged triangle (m).
    pub side_errors_m: [f64; 3],
    /// RMS of the Kabsch fit of the layout centers onto the averaged centers (m).
    pub kabsch_rms_m: f64,
    /// The pose given by the joint refit and the covariance of its `(δt, ω)`, if it was kept.
    pub joint: Option<(Pose, Matrix6<f64>)>,
    /// The jig frame in the sensor frame (`sensor ← marker frame`): the joint refit's pose, or
    /// the Kabsch fit's.
    pub sensor_from_marker_frame: Pose,
    /// `world_from_marker_frame · sensor_from_marker_frame⁻¹`.
    pub world_from_sensor: Pose,
}

/// Step 5 (last check) and step 6: the averaged triangle's largest side error must be
/// ≤ `max_average_side_error_m` ([`CalibError::ResidualTooLarge`]); then Kabsch
/// ([`crate::kabsch`]) of the layout centers in the jig frame F_M onto the averaged centers
/// (sensor frame) gives `target_from_source` = a first `sensor_from_marker_frame`, which
/// [`joint_refine`] refines on all markers' points. The refit is kept unless it fails.
///
/// # Errors
/// [`CalibError::ResidualTooLarge`], or Kabsch's [`CalibError::Degenerate`].
pub(crate) fn register(
    layout: &MarkerLayout,
    markers: &[MarkerEstimate; 3],
    params: &CalibParams,
) -> Result<Registration, CalibError> {
    let centers: [Point3; 3] = [markers[0].center, markers[1].center, markers[2].center];
    let measured = sides([&centers[0], &centers[1], &centers[2]]);
    let layout_sides = layout.distances.as_array();
    let side_errors_m = [
        measured[0] - layout_sides[0],
        measured[1] - layout_sides[1],
        measured[2] - layout_sides[2],
    ];
    let worst = side_errors_m.iter().fold(0.0_f64, |a, e| a.max(e.abs()));
    if worst > params.max_average_side_error_m {
        return Err(CalibError::ResidualTooLarge {
            side_error_m: worst,
            limit_m: params.max_average_side_error_m,
        });
    }
    let in_marker_frame = layout.centers_in_marker_frame();
    let fit = kabsch(&in_marker_frame, &centers)?;
    let points: Vec<Vec<Point3>> = markers.iter().map(|m| m.points.clone()).collect();
    let cone_points: Vec<Vec<Point3>> = markers.iter().map(|m| m.cone_points.clone()).collect();
    let priors: Vec<_> = markers.iter().map(|m| m.prior).collect();
    let joint = joint_refine(
        &fit.target_from_source,
        &in_marker_frame,
        &points,
        &cone_points,
        &priors,
        layout.marker_radius_m,
        &params.detection,
    );
    let sensor_from_marker_frame = joint.as_ref().map_or(fit.target_from_source, |(p, _)| *p);
    let world_from_sensor = layout.world_from_marker_frame() * sensor_from_marker_frame.inverse();
    Ok(Registration {
        side_errors_m,
        kabsch_rms_m: fit.rms_m,
        joint,
        sensor_from_marker_frame,
        world_from_sensor,
    })
}
