//! Step 2 of the module docs: the table plane by RANSAC, and the points above it.

use nalgebra::{Matrix3, Unit};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::model::HeightPrior;
use super::params::DetectionParams;
use handover_core::{Point3, Vector3};

/// A plane `n · p + d = 0`, `n` unit (sensor frame, m).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plane {
    pub normal: Vector3,
    pub offset: f64,
}

impl Plane {
    /// Signed distance `n · p + d` of `p` from the plane (m).
    pub fn distance(&self, p: &Point3) -> f64 {
        self.normal.dot(&p.coords) + self.offset
    }
}

/// Least-squares plane through `points[idx]` (at least 3): through their mean, normal the
/// eigenvector of the smallest eigenvalue of the scatter matrix `Σ (p − p̄)(p − p̄)ᵀ`.
fn fit_plane_lsq(points: &[Point3], idx: &[usize]) -> Option<Plane> {
    if idx.len() < 3 {
        return None;
    }
    let n = idx.len() as f64;
    let c = idx
        .iter()
        .fold(Vector3::zeros(), |s, &i| s + points[i].coords)
        / n;
    let mut cov = Matrix3::zeros();
    for &i in idx {
        let d = points[i].coords - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let normal = eig
        .eigenvectors
        .column(k)
        .into_owned()
        .try_normalize(1e-12)?;
    Some(Plane {
        normal,
        offset: -normal.dot(&c),
    })
}

/// RANSAC plane: `plane_iterations` planes through 3 random points, each scored by the points
/// within `plane_distance_threshold_m` among a fixed random subset of `plane_score_points`;
/// the best is refitted twice by least squares on all its inliers and its normal turned
/// towards the sensor (the origin), so `offset > 0` is the sensor's height above it.
pub(crate) fn ransac_plane(
    points: &[Point3],
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> Option<Plane> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let score_idx: Vec<usize> = if n <= params.plane_score_points {
        (0..n).collect()
    } else {
        (0..params.plane_score_points)
            .map(|_| rng.random_range(0..n))
            .collect()
    };
    let thr = params.plane_distance_threshold_m;
    let mut best: Option<(usize, Plane)> = None;
    for _ in 0..params.plane_iterations {
        let (a, b, c) = (
            points[rng.random_range(0..n)],
            points[rng.random_range(0..n)],
            points[rng.random_range(0..n)],
        );
        let Some(normal) = (b - a).cross(&(c - a)).try_normalize(1e-12) else {
            continue;
        };
        let plane = Plane {
            normal,
            offset: -normal.dot(&a.coords),
        };
        let score = score_idx
            .iter()
            .filter(|&&i| plane.distance(&points[i]).abs() < thr)
            .count();
        if best.is_none_or(|(s, _)| score > s) {
            best = Some((score, plane));
        }
    }
    let (_, mut plane) = best?;
    for _ in 0..2 {
        let inliers: Vec<usize> = (0..n)
            .filter(|&i| plane.distance(&points[i]).abs() < thr)
            .collect();
        plane = fit_plane_lsq(points, &inliers)?;
    }
    if plane.offset < 0.0 {
        plane.normal = -plane.normal;
        plane.offset = -plane.offset;
    }
    Some(plane)
}

/// The points of `points` whose height `normal · p + offset` above a plane is at least
/// `threshold_m` (m), in their order: the cut that separates the markers from the table.
pub(crate) fn points_above(
    points: &[Point3],
    normal: &Vector3,
    offset: f64,
    threshold_m: f64,
) -> Vec<Point3> {
    points
        .iter()
        .copied()
        .filter(|p| normal.dot(&p.coords) + offset >= threshold_m)
        .collect()
}

/// The outcome of step 2: the points left for the markers and, if a table was accepted, its
/// plane (sensor frame).
#[derive(Debug, Clone)]
pub(crate) struct TableSplit {
    /// The cropped points more than `plane_distance_threshold_m` above the table, or all of
    /// them when no table was accepted.
    pub above: Vec<Point3>,
    /// The table normal (towards the sensor).
    pub normal: Option<Unit<Vector3>>,
    /// The sensor's height above the table (m): a point's height is `n · p + offset_m`.
    pub offset_m: Option<f64>,
    /// Points within `plane_distance_threshold_m` of the table.
    pub plane_points: usize,
}

impl TableSplit {
    /// The height prior of the sphere centers, with a table and `center_height_m` set.
    pub fn height_prior(&self, params: &DetectionParams) -> Option<HeightPrior> {
        match (self.normal, self.offset_m, params.center_height_m) {
            (Some(n), Some(offset_m), Some(height_m)) => Some(HeightPrior {
                normal: n.into_inner(),
                offset_m,
                height_m,
                sigma_m: params.center_height_sigma_m,
            }),
            _ => None,
        }
    }
}

/// Step 2: finds the table in the cropped points (sensor frame, m) with [`ransac_plane`] and
/// accepts it if at least `min_plane_fraction` of them lie within `plane_distance_threshold_m`
/// of it; then only the points at least that far above it are kept. Without an accepted table
/// nothing is removed.
pub(crate) fn split_table(
    cropped: &[Point3],
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> TableSplit {
    let thr = params.plane_distance_threshold_m;
    let no_table = || TableSplit {
        above: cropped.to_vec(),
        normal: None,
        offset_m: None,
        plane_points: 0,
    };
    let Some(plane) = ransac_plane(cropped, params, rng) else {
        return no_table();
    };
    let on_plane = cropped
        .iter()
        .filter(|p| plane.distance(p).abs() < thr)
        .count();
    if (on_plane as f64) < params.min_plane_fraction * cropped.len() as f64 {
        return no_table();
    }
    TableSplit {
        above: points_above(cropped, &plane.normal, plane.offset, thr),
        normal: Unit::try_new(plane.normal, 1e-12),
        offset_m: Some(plane.offset),
        plane_points: on_plane,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A tilted table grid 1.6 m below the sensor with a few points above it: the plane, its
    /// orientation towards the sensor and the split match the construction.
    #[test]
    fn table_is_found_and_split_off() {
        let normal = Vector3::new(0.0, 0.8, -0.6);
        let (e1, e2) = (Vector3::x(), normal.cross(&Vector3::x()));
        let origin = Point3::new(0.0, -1.0, 2.5);
        let mut points: Vec<Point3> = (0..40)
            .flat_map(|i| {
                (0..40).map(move |j| {
                    origin + e1 * (0.02 * f64::from(i) - 0.4) + e2 * (0.02 * f64::from(j) - 0.4)
                })
            })
            .collect();
        let marker = origin + normal * 0.1;
        points.extend([marker, marker + e1 * 0.005, marker - e2 * 0.005]);
        let params = DetectionParams::default();
        let split = split_table(&points, &params, &mut ChaCha8Rng::seed_from_u64(0));
        let n = split.normal.unwrap();
        assert!((n.into_inner() - normal).norm() < 1e-9, "{n:?}");
        let offset = -normal.dot(&origin.coords);
        assert!((split.offset_m.unwrap() - offset).abs() < 1e-9 && offset > 0.0);
        assert_eq!(split.plane_points, 1600);
        assert_eq!(split.above.len(), 3);
    }
}
