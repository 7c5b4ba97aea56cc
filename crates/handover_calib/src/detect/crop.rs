//! Step 1 of the module docs: the crop to the sensor's depth range.

use handover_core::Point3;

use super::params::DetectionParams;

/// The finite points of `points_in_sensor` (sensor frame, m) with depth `z` in
/// `[min_range_m, max_range_m]`, in their order; this also drops Kinect's zero "no return"
/// points.
pub(crate) fn crop(points_in_sensor: &[Point3], params: &DetectionParams) -> Vec<Point3> {
    points_in_sensor
        .iter()
        .copied()
        .filter(|p| params.in_range(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_keeps_finite_points_in_range() {
        let points = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.1, 0.2, 0.5),
            Point3::new(0.0, 0.0, 4.6),
            Point3::new(f64::NAN, 0.0, 2.0),
            Point3::new(-0.3, 0.1, 4.5),
        ];
        let kept = crop(&points, &DetectionParams::default());
        assert_eq!(kept, vec![points[1], points[4]]);
    }
}
