//! Step 6b of the module docs: the joint refit of the jig pose on all three markers' points.

use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector6};

use crate::detect::{Cone, DetectionParams, HeightPrior, point_weight, surface_point_weight};
use crate::stats::huber_weight;
use handover_core::{Point3, Pose, Vector3};

/// Huber threshold of the joint refit, in units of each point's σ.
const JOINT_HUBER_K: f64 = 1.0;

/// The data of the joint refit, per marker `m` (sensor frame, m): the jig-frame center `P_m`,
/// the sphere points and cone points with their Fankhauser weights (fixed at the start pose),
/// the marker's cone and height prior.
#[derive(Debug)]
struct JointProblem<'a> {
    in_marker_frame: &'a [Point3; 3],
    points: &'a [Vec<Point3>],
    cone_points: &'a [Vec<Point3>],
    priors: &'a [Option<HeightPrior>],
    cones: Vec<Option<Cone>>,
    weights: Vec<Vec<f64>>,
    cone_weights: Vec<Vec<f64>>,
    r: f64,
}

/// The normal equations of one Gauss–Newton step and the weighted χ² of its residuals.
#[derive(Debug)]
struct NormalEquations {
    jtj: Matrix6<f64>,
    jte: Vector6<f64>,
    chi2: f64,
    observations: usize,
}

impl NormalEquations {
    /// Adds one residual `e` of a center `c = R P_m + t` with gradient `∂e/∂c` and weight `w`:
    /// the row `J = (∂e/∂c, q × ∂e/∂c)` over `(δt, ω)`, `q = R P_m`, since `δc = δt + ω × q`.
    fn add(&mut self, e: f64, grad_c: &Vector3, q: &Vector3, w: f64) {
        let qg = q.cross(grad_c);
        let j = Vector6::new(grad_c.x, grad_c.y, grad_c.z, qg.x, qg.y, qg.z);
        self.jtj += j * j.transpose() * w;
        self.jte += j * (e * w);
        self.chi2 += w * e * e;
        self.observations += 1;
    }
}

impl<'a> JointProblem<'a> {
    /// The problem with the weights of the sphere points ([`point_weight`]) and the cone points
    /// ([`surface_point_weight`] with the cone's normal) at the markers' `start` centers.
    fn new(
        start: &Pose,
        in_marker_frame: &'a [Point3; 3],
        points: &'a [Vec<Point3>],
        cone_points: &'a [Vec<Point3>],
        priors: &'a [Option<HeightPrior>],
        r: f64,
        detection: &DetectionParams,
    ) -> Self {
        let sigma0 = detection.noise_floor_m;
        let weights: Vec<Vec<f64>> = points
            .iter()
            .zip(in_marker_frame)
            .map(|(pts, pm)| {
                let c = start * pm;
                pts.iter().map(|p| point_weight(p, &c, sigma0)).collect()
            })
            .collect();
        let cones: Vec<Option<Cone>> = priors
            .iter()
            .map(|h| Cone::of_marker(h.as_ref(), detection))
            .collect();
        let cone_weights: Vec<Vec<f64>> = cone_points
            .iter()
            .zip(in_marker_frame)
            .zip(&cones)
            .map(|((pts, pm), cone)| {
                let c = start * pm;
                pts.iter()
                    .map(|p| {
                        cone.and_then(|k| k.residual(p, &c))
                            .map_or(0.0, |(_, g)| surface_point_weight(p, &g, sigma0))
                    })
                    .collect()
            })
            .collect();
        Self {
            in_marker_frame,
            points,
            cone_points,
            priors,
            cones,
            weights,
            cone_weights,
            r,
        }
    }

    /// The normal equations at the pose `(rotation, t)`: per marker, its sphere points
    /// (`e = ‖p − c‖ − r`, `∂e/∂c = −u`), its cone points ([`Cone::residual`], `∂e/∂c = −g`,
    /// the axis direction fixed as the table's), both with Huber weights (k = 1 σ), and its
    /// height prior (`e = n · c + d − h`, `∂e/∂c = n`, weight `1/σ_h²`).
    fn normal_equations(&self, rotation: &UnitQuaternion<f64>, t: &Vector3) -> NormalEquations {
        let mut ne = NormalEquations {
            jtj: Matrix6::zeros(),
            jte: Vector6::zeros(),
            chi2: 0.0,
            observations: 0,
        };
        for (m, pm) in self.in_marker_frame.iter().enumerate() {
            let q = rotation * pm.coords;
            let c = q + t;
            for (p, &w) in self.points[m].iter().zip(&self.weights[m]) {
                let d = p.coords - c;
                let dist = d.norm();
                if dist < 1e-9 {
                    continue;
                }
                let e = dist - self.r;
                ne.add(e, &(-d / dist), &q, huber_weight(e, w, JOINT_HUBER_K));
            }
            if let Some(cone) = self.cones.get(m).copied().flatten() {
                for (p, &w) in self.cone_points[m].iter().zip(&self.cone_weights[m]) {
                    if let Some((e, g)) = cone.residual(p, &Point3::from(c)) {
                        ne.add(e, &(-g), &q, huber_weight(e, w, JOINT_HUBER_K));
                    }
                }
            }
            if let Some(h) = self.priors.get(m).copied().flatten() {
                let e = h.normal.dot(&c) + h.offset_m - h.height_m;
                ne.add(e, &h.normal, &q, 1.0 / (h.sigma_m * h.sigma_m));
            }
        }
        ne
    }
}

/// Step 6b: refines `start` = `sensor_from_marker_frame` (the Kabsch fit) on all markers'
/// points at once, with the jig's exact triangle `in_marker_frame` and each marker's height
/// prior: Gauss–Newton over the 6 pose parameters `(δt, ω)` (`R ← exp(ω) R`, `t ← t + δt`,
/// at most 20 steps) on
/// `Σ_m Σ_i w_i ρ(‖p_i − (R P_m + t)‖ − r) + Σ_m Σ_j w_j ρ(e_cone,j) + Σ_m ((n · (R P_m + t) + d − h)/σ_h)²`
/// (weights `w` as in the per-marker fits, from the start; ρ the Huber loss with
/// k = [`JOINT_HUBER_K`] σ, by iteratively reweighted least squares: a point far off its
/// sphere, such as a silhouette pixel with centimetre noise that passed the inlier test,
/// counts linearly, not quadratically). A marker seen with two points then leans on its cone
/// and on the other two markers instead of moving the pose on its own.
///
/// Returns the pose and the covariance of `(δt, ω)`, `s² (JᵀWJ)⁻¹` with `s²` the reduced χ²
/// (at least 1); `None` if the normal equations are singular or a center moves more than
/// `3 r` from the start.
pub(crate) fn joint_refine(
    start: &Pose,
    in_marker_frame: &[Point3; 3],
    points: &[Vec<Point3>],
    cone_points: &[Vec<Point3>],
    priors: &[Option<HeightPrior>],
    r: f64,
    detection: &DetectionParams,
) -> Option<(Pose, Matrix6<f64>)> {
    let problem = JointProblem::new(
        start,
        in_marker_frame,
        points,
        cone_points,
        priors,
        r,
        detection,
    );
    let mut rotation = start.rotation;
    let mut t = start.translation.vector;
    let mut last = None;
    for _ in 0..20 {
        let ne = problem.normal_equations(&rotation, &t);
        let damping = 1e-9 * ne.jtj.trace();
        let step = -(ne.jtj + Matrix6::identity() * damping)
            .cholesky()?
            .solve(&ne.jte);
        last = Some(ne);
        let dt = Vector3::new(step[0], step[1], step[2]);
        let omega = Vector3::new(step[3], step[4], step[5]);
        rotation = UnitQuaternion::from_scaled_axis(omega) * rotation;
        t += dt;
        if step.norm() < 1e-10 {
            break;
        }
    }
    let refined = Pose::from_parts(Translation3::from(t), rotation);
    let moved = in_marker_frame
        .iter()
        .map(|pm| (refined * pm - start * pm).norm())
        .fold(0.0, f64::max);
    if !(moved.is_finite() && moved <= 3.0 * r) {
        return None;
    }
    let ne = last?;
    #[allow(clippy::cast_precision_loss)]
    let dof = (ne.observations as f64 - 6.0).max(1.0);
    let covariance = ne.jtj.try_inverse()? * (ne.chi2 / dof).max(1.0);
    Some((refined, covariance))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Noiseless points on the three spheres of a known pose: from a start 3 mm and 0.3° off
    /// the joint refit returns the pose.
    #[test]
    fn the_joint_refit_recovers_an_exact_pose() {
        let layout = crate::MarkerLayout::default();
        let in_marker_frame = layout.centers_in_marker_frame();
        let truth = Pose::new(Vector3::new(-0.3, 0.1, 2.0), Vector3::new(2.6, 0.2, 0.1));
        let r = layout.marker_radius_m;
        let points: Vec<Vec<Point3>> = in_marker_frame
            .iter()
            .map(|pm| {
                let c = truth * pm;
                (0..12)
                    .map(|k| {
                        let (a, b) = (0.8 * f64::from(k), 0.2 + 0.08 * f64::from(k));
                        c + Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), -b.cos()) * r
                    })
                    .collect()
            })
            .collect();
        let start = Pose::from_parts(
            Translation3::from(truth.translation.vector + Vector3::new(0.002, -0.002, 0.001)),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.005, 0.0)) * truth.rotation,
        );
        let empty = vec![Vec::new(); 3];
        let (pose, _) = joint_refine(
            &start,
            &in_marker_frame,
            &points,
            &empty,
            &[None; 3],
            r,
            &DetectionParams::default(),
        )
        .unwrap();
        assert!((pose.translation.vector - truth.translation.vector).norm() < 1e-9);
        assert!(pose.rotation.angle_to(&truth.rotation) < 1e-9);
    }
}
