//! Step 9 of the module docs, and its repetition after step 11: one candidate per marker.

use nalgebra::Unit;

use super::SphereFit;
use handover_core::Vector3;

/// Whether `c` lies below one of `others` within `3 r` horizontally (along the table normal
/// `up`): a marker is the top of its cone, so a fit on the cone below a sphere is not one.
fn below_other(c: &SphereFit, others: &[SphereFit], up: Unit<Vector3>, r: f64) -> bool {
    others.iter().any(|o| {
        let d = o.center_in_sensor - c.center_in_sensor;
        let h = up.dot(&d);
        h > 0.0 && (d - up.into_inner() * h).norm() < 3.0 * r
    })
}

/// Step 9: sorts the candidates best first (more inliers, then lower RMS) and drops each one
/// closer than `3 r` to a better kept one, and, with a table (`table_normal`), each one that
/// lies below any other candidate within `3 r` horizontally (the part of a cone below the
/// sphere, cut off into its own cluster by the sphere's shadow, can fit a sphere too). Two
/// spheres of radius `r` cannot be closer than `2 r`.
pub(crate) fn drop_duplicates(
    mut candidates: Vec<SphereFit>,
    table_normal: Option<Unit<Vector3>>,
    r: f64,
) -> Vec<SphereFit> {
    candidates.sort_by(|a, b| b.inliers.cmp(&a.inliers).then(a.rms_m.total_cmp(&b.rms_m)));
    let below = |c: &SphereFit, others: &[SphereFit]| {
        table_normal.is_some_and(|up| below_other(c, others, up, r))
    };
    let mut merged: Vec<SphereFit> = Vec::with_capacity(candidates.len());
    for (k, c) in candidates.iter().enumerate() {
        let duplicate = merged
            .iter()
            .any(|m| (m.center_in_sensor - c.center_in_sensor).norm() < 3.0 * r);
        if !duplicate && !below(c, &candidates[..k]) && !below(c, &candidates[k + 1..]) {
            merged.push(c.clone());
        }
    }
    merged
}

/// After the whole-marker refit (step 11) two candidates can have converged on one marker:
/// sorts by points explained (sphere inliers plus cone points, then lower RMS) and keeps each
/// one at least `3 r` from all better kept ones.
pub(crate) fn keep_most_points(mut candidates: Vec<SphereFit>, r: f64) -> Vec<SphereFit> {
    candidates.sort_by(|a, b| {
        (b.inliers + b.cone_points_in_sensor.len())
            .cmp(&(a.inliers + a.cone_points_in_sensor.len()))
            .then(a.rms_m.total_cmp(&b.rms_m))
    });
    let mut kept: Vec<SphereFit> = Vec::with_capacity(candidates.len());
    for c in candidates {
        if kept
            .iter()
            .all(|k| (k.center_in_sensor - c.center_in_sensor).norm() >= 3.0 * r)
        {
            kept.push(c);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Point3;

    fn fit(x: f64, y: f64, inliers: usize, cone: usize) -> SphereFit {
        SphereFit {
            inliers,
            cone_points_in_sensor: vec![Point3::origin(); cone],
            ..SphereFit::at(Point3::new(x, y, 2.0), 0.01)
        }
    }

    #[test]
    fn near_and_lower_duplicates_are_dropped() {
        let up = Unit::new_normalize(Vector3::y());
        let candidates = vec![
            fit(0.0, 0.0, 5, 0),
            fit(0.01, 0.0, 8, 0),  // better and 10 mm away: keeps its place
            fit(0.5, -0.05, 9, 0), // below the next one: a cone's lower part
            fit(0.51, 0.0, 4, 0),
        ];
        let kept = drop_duplicates(candidates.clone(), Some(up), 0.01);
        let xs: Vec<f64> = kept.iter().map(|f| f.center_in_sensor.x).collect();
        assert_eq!(xs, vec![0.01, 0.51]);
        // Without a table only the near duplicate goes.
        assert_eq!(drop_duplicates(candidates, None, 0.01).len(), 3);
        let refitted = vec![
            fit(0.0, 0.0, 2, 3),
            fit(0.02, 0.0, 1, 10),
            fit(0.2, 0.0, 3, 0),
        ];
        let kept = keep_most_points(refitted, 0.01);
        let xs: Vec<f64> = kept.iter().map(|f| f.center_in_sensor.x).collect();
        assert_eq!(xs, vec![0.02, 0.2]);
    }
}
