//! Step 4 of the module docs: cap selection. A marker's sphere is a local top of its cluster
//! (the cone is below it); each such top anchors a candidate cap.

use std::collections::HashMap;

use super::model::horizontal_basis;
use handover_core::{Point3, Vector3};

/// Cap anchors of a cluster (indices into `points`, sensor frame): the *supported* points (at
/// least `min_support` neighbours within `2 r`) with no higher supported point (along the unit
/// `up`) within `3 r` horizontally; ties in height go to the lower index. An isolated noisy
/// point must neither anchor a cap nor, by floating above it, hide the true top of a sphere. A
/// cluster can hold several markers' tops when grazing-angle table noise links them to each
/// other or to clutter. Neighbours are found on a horizontal grid of cell `3 r`.
pub(crate) fn cap_anchors(
    points: &[Point3],
    cluster: &[usize],
    up: &Vector3,
    r: f64,
    min_support: usize,
) -> Vec<usize> {
    let Some((e1, e2)) = horizontal_basis(up) else {
        return Vec::new();
    };
    let cell = 3.0 * r;
    #[allow(clippy::cast_possible_truncation)]
    let key = |p: &Point3| {
        (
            (e1.dot(&p.coords) / cell).floor() as i64,
            (e2.dot(&p.coords) / cell).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for &i in cluster {
        grid.entry(key(&points[i])).or_default().push(i);
    }
    let neighbours_of = |i: usize, f: &mut dyn FnMut(usize, &Vector3)| {
        let p = points[i];
        let (kx, ky) = key(&p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(members) = grid.get(&(kx + dx, ky + dy)) {
                    for &j in members {
                        if j != i {
                            f(j, &(points[j] - p));
                        }
                    }
                }
            }
        }
    };
    // Pass 1: support.
    let mut supported: HashMap<usize, bool> = HashMap::with_capacity(cluster.len());
    for &i in cluster {
        let mut close = 0;
        neighbours_of(i, &mut |_, d| {
            if d.norm() <= 2.0 * r {
                close += 1;
            }
        });
        supported.insert(i, close >= min_support);
    }
    // Pass 2: anchors are the supported points with no higher supported point within 3 r
    // horizontally.
    let mut anchors = Vec::new();
    for &i in cluster {
        if !supported.get(&i).copied().unwrap_or(false) {
            continue;
        }
        let mut is_top = true;
        neighbours_of(i, &mut |j, d| {
            let dh = up.dot(d);
            if is_top
                && (dh > 0.0 || (dh == 0.0 && j < i))
                && (d - *up * dh).norm() <= cell
                && supported.get(&j).copied().unwrap_or(false)
            {
                is_top = false;
            }
        });
        if is_top {
            anchors.push(i);
        }
    }
    anchors
}

/// The cap of an anchor: the cluster points within `2 r + 2 τ` (m) of the anchor point, in
/// cluster order.
pub(crate) fn cap_points(
    points: &[Point3],
    cluster: &[usize],
    anchor: usize,
    r: f64,
    tau: f64,
) -> Vec<usize> {
    let top = points[anchor];
    cluster
        .iter()
        .copied()
        .filter(|&i| (points[i] - top).norm() <= 2.0 * r + 2.0 * tau)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two supported tops 0.1 m apart each anchor a cap; a lone point floating above one of
    /// them anchors nothing and hides nothing.
    #[test]
    fn anchors_are_the_supported_local_tops() {
        let r = 0.01;
        let up = Vector3::y();
        let mut points = Vec::new();
        for top in [Point3::new(0.0, 0.0, 2.0), Point3::new(0.1, 0.0, 2.0)] {
            points.push(top);
            points.push(top + Vector3::new(0.005, -0.002, 0.0));
            points.push(top + Vector3::new(-0.005, -0.003, 0.0));
        }
        points.push(Point3::new(0.004, 0.02, 2.0));
        let cluster: Vec<usize> = (0..points.len()).collect();
        assert_eq!(cap_anchors(&points, &cluster, &up, r, 2), vec![0, 3]);
        let cap = cap_points(&points, &cluster, 0, r, 0.005);
        assert_eq!(cap, vec![0, 1, 2, 6]);
    }
}
