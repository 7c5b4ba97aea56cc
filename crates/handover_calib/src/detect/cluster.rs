//! Step 3 of the module docs: Euclidean clustering on a voxel grid.

use std::collections::HashMap;

use nalgebra::Unit;

use super::params::DetectionParams;
use handover_core::{Point3, Vector3};

/// Euclidean clustering on a voxel grid of edge `voxel_m` (m): occupied voxels that touch
/// (26-neighbourhood) form one cluster, so points closer than one voxel edge always share one.
/// Returns each cluster's point indices, sorted. Deterministic: clusters are seeded in point
/// order and grown breadth-first.
pub(crate) fn voxel_clusters(points: &[Point3], voxel_m: f64) -> Vec<Vec<usize>> {
    let key = |p: &Point3| {
        // Saturating float-to-int casts; clouds are within a few metres.
        #[allow(clippy::cast_possible_truncation)]
        let k = |v: f64| (v / voxel_m).floor() as i64;
        (k(p.x), k(p.y), k(p.z))
    };
    let mut voxels: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        voxels.entry(key(p)).or_default().push(i);
    }
    let mut visited: HashMap<(i64, i64, i64), bool> = HashMap::with_capacity(voxels.len());
    let mut clusters = Vec::new();
    for p in points {
        let start = key(p);
        if visited.contains_key(&start) {
            continue;
        }
        visited.insert(start, true);
        let mut queue = vec![start];
        let mut members = Vec::new();
        while let Some(v) = queue.pop() {
            if let Some(idx) = voxels.get(&v) {
                members.extend_from_slice(idx);
            }
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let nb = (v.0 + dx, v.1 + dy, v.2 + dz);
                        if voxels.contains_key(&nb) && !visited.contains_key(&nb) {
                            visited.insert(nb, true);
                            queue.push(nb);
                        }
                    }
                }
            }
        }
        members.sort_unstable();
        clusters.push(members);
    }
    clusters
}

/// Whether a cluster's size is within `[min_cluster_points, max_cluster_points]`.
pub(crate) fn examined(cluster: &[usize], params: &DetectionParams) -> bool {
    cluster.len() >= params.min_cluster_points && cluster.len() <= params.max_cluster_points
}

/// "Up" for a cluster: the table normal if a table was found, else the unit direction from
/// the cluster's mean point towards the sensor (the origin). `None` for a mean at the origin.
pub(crate) fn cluster_up(
    points: &[Point3],
    cluster: &[usize],
    table_normal: Option<Unit<Vector3>>,
) -> Option<Vector3> {
    match table_normal {
        Some(n) => Some(n.into_inner()),
        None => {
            let c = cluster
                .iter()
                .fold(Vector3::zeros(), |s, &i| s + points[i].coords)
                / cluster.len() as f64;
            (-c).try_normalize(1e-12)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clustering_separates_distant_groups() {
        let mut pts = Vec::new();
        for k in 0..10 {
            pts.push(Point3::new(0.005 * f64::from(k), 0.0, 1.0));
            pts.push(Point3::new(0.5 + 0.005 * f64::from(k), 0.0, 1.0));
        }
        let clusters = voxel_clusters(&pts, 0.012);
        assert_eq!(clusters.len(), 2);
        assert!(clusters.iter().all(|c| c.len() == 10));
    }

    #[test]
    fn up_is_the_table_normal_or_towards_the_sensor() {
        let pts = [Point3::new(0.0, 0.0, 2.0), Point3::new(0.0, 0.0, 3.0)];
        assert_eq!(cluster_up(&pts, &[0, 1], None), Some(-Vector3::z()));
        let n = Unit::new_normalize(Vector3::new(0.0, 1.0, -1.0));
        assert_eq!(cluster_up(&pts, &[0, 1], Some(n)), Some(n.into_inner()));
    }
}
