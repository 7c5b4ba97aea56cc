//! Steps 6–7 of the module docs: the fixed-radius refit of a RANSAC center with robust inlier
//! re-selection, with the height prior where the points agree with it.

use nalgebra::Matrix3;

use super::model::{HeightPrior, residual, visible_residual};
use super::params::DetectionParams;
use super::sphere_fit::fixed_radius_fit;
use crate::stats::mad_outlier_limit;
use handover_core::Point3;

/// A refitted sphere: center (sensor frame, m), its covariance (m²) and the inlier indices.
pub(crate) type RefinedSphere = (Point3, Matrix3<f64>, Vec<usize>);

/// A sphere of radius `r` (m) to fit on one cluster (indices into `points`, sensor frame);
/// `min_inliers` is the fewest inliers with the height prior, `min_sphere_inliers` of
/// `params` without.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ClusterSphere<'a> {
    pub points: &'a [Point3],
    pub cluster: &'a [usize],
    pub r: f64,
    pub min_inliers: usize,
    pub params: &'a DetectionParams,
}

impl ClusterSphere<'_> {
    /// Three rounds from `start` over the cluster (indices into `points`): the inliers are the
    /// visible points within τ of the current sphere, from the second round on without residuals
    /// beyond `max(3 σ_MAD, min_outlier_threshold_m)`, and [`fixed_radius_fit`] (with `prior` if
    /// given) moves the center. `None` if fewer than `min_inliers` (with a prior) or
    /// `min_sphere_inliers` (without) remain, or a fit fails.
    fn rounds(&self, start: Point3, prior: Option<&HeightPrior>) -> Option<RefinedSphere> {
        let Self {
            points,
            cluster,
            r,
            min_inliers,
            params,
        } = *self;
        let tau = params.sphere_inlier_threshold_m;
        let mut center = start;
        let mut cov = Matrix3::zeros();
        let mut inliers: Vec<usize> = Vec::new();
        for round in 0..3 {
            inliers = cluster
                .iter()
                .copied()
                .filter(|&i| visible_residual(&points[i], &center, r).abs() < tau)
                .collect();
            if round > 0 {
                let mut abs_res: Vec<f64> = inliers
                    .iter()
                    .map(|&i| residual(&points[i], &center, r).abs())
                    .collect();
                let limit = mad_outlier_limit(&mut abs_res, params.min_outlier_threshold_m);
                inliers.retain(|&i| residual(&points[i], &center, r).abs() <= limit);
            }
            let needed = if prior.is_some() {
                min_inliers
            } else {
                params.min_sphere_inliers
            };
            if inliers.len() < needed {
                return None;
            }
            let (c, cv) =
                fixed_radius_fit(points, &inliers, center, r, params.noise_floor_m, prior)?;
            center = c;
            cov = cv;
        }
        Some((center, cov, inliers))
    }

    /// Steps 6–7: refines the RANSAC center `start` of the sphere on the cluster.
    ///
    /// The height `prior` is used only if `start` is within `2 · center_height_gate_m` of the known
    /// height, every inlier of the fit with it lies in the sphere's height band `h ± (r + τ)`
    /// above the table, and (with 4 or more inliers, where the points alone determine the height)
    /// the free-height refit of the same inliers is within `center_height_gate_m`; otherwise the
    /// fit runs without it, so the prior never pulls a fit on clutter or on a cone's lower part up
    /// to the markers' height.
    pub(crate) fn refine(
        &self,
        start: Point3,
        prior: Option<&HeightPrior>,
    ) -> Option<RefinedSphere> {
        let Self {
            points, r, params, ..
        } = *self;
        let tau = params.sphere_inlier_threshold_m;
        let gate = params.center_height_gate_m;
        let gated = prior.filter(|h| h.residual(&start).abs() <= 2.0 * gate);
        let with_prior = gated.and_then(|h| {
            let (c, cv, inl) = self.rounds(start, Some(h))?;
            let in_band = inl.iter().all(|&i| {
                let above = h.normal.dot(&points[i].coords) + h.offset_m;
                (above - h.height_m).abs() <= r + tau
            });
            if !in_band {
                return None;
            }
            if inl.len() >= 4 {
                let (free, _) = fixed_radius_fit(points, &inl, c, r, params.noise_floor_m, None)?;
                if h.residual(&free).abs() > gate {
                    return None;
                }
            }
            Some((c, cv, inl))
        });
        match with_prior {
            Some(fit) => Some(fit),
            None => self.rounds(start, None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Vector3;

    fn cap(c: Point3, r: f64, n: u32) -> Vec<Point3> {
        (0..n)
            .map(|k| {
                let (a, b) = (1.3 * f64::from(k), 0.1 + 0.06 * f64::from(k));
                c + Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), -b.cos()) * r
            })
            .collect()
    }

    /// An exact cap refits to its center from 2 mm off; a prior beyond the gate is not used,
    /// one within it (and agreeing with the points) is, and pulls the center towards it.
    #[test]
    fn refit_converges_and_the_prior_gate_works() {
        let c = Point3::new(0.0, 0.1, 2.0);
        let r = 0.01;
        let points = cap(c, r, 15);
        let cluster: Vec<usize> = (0..points.len()).collect();
        let params = DetectionParams::default();
        let start = c + Vector3::new(0.002, -0.001, 0.001);
        let fit = ClusterSphere {
            points: &points,
            cluster: &cluster,
            r,
            min_inliers: 2,
            params: &params,
        };
        let (center, _, inliers) = fit.refine(start, None).unwrap();
        assert!((center - c).norm() < 1e-9 && inliers.len() == 15);
        // A prior 40 mm below the cap's center: beyond 2 · gate, not used.
        let far = HeightPrior {
            normal: Vector3::y(),
            offset_m: 0.0,
            height_m: c.y - 0.04,
            sigma_m: 0.001,
        };
        let (center, _, _) = fit.refine(start, Some(&far)).unwrap();
        assert!((center - c).norm() < 1e-9);
        // A prior 1 mm above it: within the gate and the band, used; the center moves up.
        let near = HeightPrior {
            height_m: c.y + 0.001,
            ..far
        };
        let (center, _, _) = fit.refine(start, Some(&near)).unwrap();
        assert!(center.y > c.y + 1e-5, "{}", center.y - c.y);
    }
}
