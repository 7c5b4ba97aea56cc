//! Marker detection in one point cloud: crop, table-plane removal, clustering, sphere fits.
//!
//! # Pipeline (`shared/notes/algorithms.md` §7.1–7.2)
//! 1. **Crop** to the depth range `[min_range_m, max_range_m]` (drops Kinect's zero "no return"
//!    points too).
//! 2. **Table plane** by RANSAC (3-point planes, scored on a fixed random subset, refitted by least
//!    squares on the inliers). Its normal, oriented towards the sensor, is "up". Only points more
//!    than `plane_distance_threshold_m` above it are kept: this cuts the cones off the table.
//!    If no plane holds `min_plane_fraction` of the points, nothing is removed and "up" is the
//!    direction towards the sensor.
//! 3. **Euclidean clustering** on a voxel grid: points are binned into cubes of
//!    `cluster_voxel_m`; occupied cubes that touch (26-neighbourhood) form one cluster, so points
//!    closer than one voxel edge always share a cluster. Clusters outside
//!    `[min_cluster_points, max_cluster_points]` are dropped.
//! 4. **Cap selection**: a marker's sphere is a local top of its cluster (the cone is below it):
//!    a point with at least two neighbours within `2 r` (one when the height prior of step 6 is
//!    available: then two points suffice) is *supported*; every supported point that is the
//!    highest supported point along "up" within `3 r` horizontally anchors a candidate cap (an
//!    unsupported noisy point floating above a sphere neither anchors nor hides its top), the points within `2 r + 2 τ` of it
//!    (`r` the marker radius, `τ` the inlier threshold). Several anchors per cluster are needed
//!    because table points seen at grazing angles have centimetre noise and can link a marker to
//!    clutter in one cluster.
//! 5. **RANSAC sphere** on the cap (seeded): hypotheses alternate between the exact sphere through
//!    4 points (accepted only with a radius in `r ± radius_tolerance_m`, the radius window) and the
//!    sphere of radius `r` through 3 points (the centre on the far side from the sensor), and, with
//!    the height prior, every third one is the sphere of radius `r` through 2 points with its
//!    centre at the known height (the far-side solution); each is
//!    scored by the MSAC cost `Σ min((‖p − c‖ − r)², τ²)` over the cap (Torr & Zisserman 2000),
//!    which prefers tight fits where plain inlier counting ties. A point counts only if its
//!    outward normal on the hypothesised sphere faces the sensor: otherwise a centre in front of
//!    the cap (the cap read as a concave bowl) fits as well as the true one.
//! 6. **Fixed-radius refit**: Gauss–Newton on `Σ w_i (‖p_i − c‖ − r)²` with the radius fixed at the
//!    known `r`, because only a cap is visible and the free-radius fit is biased for caps
//!    (notes §7.2). Weights `w_i = 1/σ_i²`, `σ_i² = (σ_z(z_i, θ_i) cos θ_i)² + σ_0²` from the
//!    Fankhauser model ([`crate::fankhauser_axial_sigma_m`]), θ_i the incidence angle on the sphere
//!    the refit starts from (kept fixed during the iterations): points near the silhouette are
//!    noisier and count less. **Height prior** (the jig's known geometry): when the table plane
//!    was found and `centre_height_m` is set (calibration sets it to the layout's cone height),
//!    the residual `(n · c + d − h) / σ_h` joins the sum, `n · p + d` the height above the table,
//!    σ_h = `centre_height_sigma_m`. It removes the worst-determined direction of a few-point
//!    cap (mostly along the ray) and makes two points enough. It is used only if the RANSAC
//!    centre is within `2 · centre_height_gate_m` of the height, every inlier lies in the
//!    sphere's height band `h ± (r + τ)`, and (with 4 or more inliers) the free-height refit of
//!    the same points is within `centre_height_gate_m`; otherwise the fit runs without it, so the
//!    prior never pulls a fit on clutter or on a cone's lower part up to the markers' height.
//! 7. **Outlier rejection**: inliers are re-selected from the whole cluster, then residuals beyond
//!    `max(3 σ_MAD, τ_min)` (σ_MAD = 1.4826 · median |residual|) are dropped, and the refit repeated.
//! 8. **Isolation test**: a sphere on a thin cone has nothing beside it; a cap that fits a sphere on
//!    a flat face (box or cylinder top) does. Candidates with more than
//!    `max(3, isolation_max_fraction · inliers)` cluster points at horizontal distance
//!    `(r + 2τ, 4r]` from the centre and height `[−r, 2r]` relative to it are rejected. The band is
//!    narrow on purpose: table points seen at grazing angles have centimetre noise, float above
//!    the table and can join a marker's cluster without being beside its sphere.
//! 9. Duplicates are dropped: a candidate closer than `3 r` to a better one (more inliers), and,
//!    when the table was found, a candidate that lies below another one within `3 r` horizontally
//!    (a marker is the top of its cone; the part of a cone below the sphere, cut off into its own
//!    cluster by the sphere's shadow, can fit a sphere too). Two spheres of radius `r` cannot be
//!    closer than `2 r`.
//! 10. **Cone points** (with `cone_base_radius_m` and the height prior): each marker sits on a
//!     cone with its apex at the sphere centre and its base on the table. The points above the
//!     table whose depth below the centre lies in `(r + 2 τ, height − table cut)` and that lie
//!     within τ of that cone's front face are collected (`cone_points_in_sensor`). The whole
//!     cloud above the table is searched, not only the sphere's cluster: seen from above, the
//!     sphere hides the top of its cone, so cap and cone usually form separate clusters. The
//!     residual of a cone point is `e = (ρ − s tan α) cos α` (`s` the depth below the apex, `ρ`
//!     the distance from the axis, α the half angle) with gradient `g = cos α ρ̂ + sin α n`.
//! 11. **Whole-marker refit** (same condition): every candidate within `centre_height_gate_m`
//!     of the known height (others stay as they are, so clutter is not lifted to the markers'
//!     height) is refitted as sphere and cone together around its centre (`fit_marker_near`,
//!     1.5 r): a grid over horizontal offsets at the known height (1 mm steps, MSAC cost) and
//!     then Levenberg–Marquardt on the Huber cost of the points within τ plus the height prior;
//!     the fit must be isolated like step 8, over sphere and cone. A cap of four to six points leaves the centre
//!     free sideways by up to a radius; the ten to forty points of the cone pin the axis.
//!     Measured at 2.5 m (120 seeded one-frame poses, seeds 5000–5119; workspace error as the
//!     bound `‖e(centroid)‖ + 2 sin(θ/2) · 0.96 m`): the largest error fell from 17.8 mm to
//!     6.4 mm, the mean from 3.2 mm to 2.5 mm. The refit replaces the candidate if it explains
//!     at least as many points as the cap had inliers; duplicates (within 3 r) are then dropped
//!     again, keeping the candidate with more points.
//!
//! All quantities SI (metres).

use std::collections::HashMap;

use nalgebra::{Matrix3, Matrix4, Unit, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::defaults;
use crate::error::CalibError;
use handover_core::{Point3, Vector3};

/// Detection settings. Defaults suit a Kinect v2 at 1–3 m and 10 mm spheres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionParams {
    /// Points nearer than this depth (m) are dropped. Default 0.5 (Kinect v2).
    pub min_range_m: f64,
    /// Points farther than this depth (m) are dropped. Default 4.5 (Kinect v2).
    pub max_range_m: f64,
    /// Distance to the table plane (m) within which points count as table. Default 0.010.
    pub plane_distance_threshold_m: f64,
    /// RANSAC iterations for the table plane. Default 150.
    pub plane_iterations: usize,
    /// Points the plane hypotheses are scored on (a fixed random subset). Default 4000.
    pub plane_score_points: usize,
    /// Fraction of the points the table plane must hold to be removed. Default 0.1.
    pub min_plane_fraction: f64,
    /// Voxel edge (m) of the Euclidean clustering. Default 0.012.
    pub cluster_voxel_m: f64,
    /// Smallest cluster (points) examined. Default 3 (a far sphere cut off from its cone).
    pub min_cluster_points: usize,
    /// Largest cluster (points) examined. Default 50000.
    pub max_cluster_points: usize,
    /// Half-width of the radius window of the free RANSAC hypotheses (m). Default 0.004.
    pub radius_tolerance_m: f64,
    /// Inlier threshold τ on `|‖p − c‖ − r|` (m). Default 0.005.
    pub sphere_inlier_threshold_m: f64,
    /// Floor of the robust outlier threshold (m). Default 0.004 (about 2 σ_z at 2 m).
    pub min_outlier_threshold_m: f64,
    /// RANSAC iterations per cluster. Default 200.
    pub sphere_iterations: usize,
    /// Fewest inliers for a sphere candidate (at least 3: the centre of a sphere of known radius
    /// through 3 points is determined). Default 3: at 2.5 m a marker shows only 3–7 points.
    pub min_sphere_inliers: usize,
    /// Fewest inliers for a sphere candidate when the height prior is in use (at least 2: with
    /// the known height two points determine the centre). Default 2.
    #[serde(default = "default_min_sphere_inliers_with_height")]
    pub min_sphere_inliers_with_height: usize,
    /// Largest fraction of "neighbour" points an isolated sphere may have (step 8). Default 0.3.
    pub isolation_max_fraction: f64,
    /// Noise floor σ_0 added to the model noise in the weights (m). Default 0.0005.
    pub noise_floor_m: f64,
    /// Seed of the RANSAC random numbers. Default 0.
    pub seed: u64,
    /// Known height of the sphere centres above the table plane (m), the cone height of the jig;
    /// `None` disables the height prior (step 6). [`crate::calibrate_sensor`] fills it from the
    /// layout's `cone.height_m` when it is `None`. Default `None`.
    #[serde(default)]
    pub centre_height_m: Option<f64>,
    /// Standard deviation of that height (m): cone manufacturing and placement tolerance plus
    /// the table plane's own error. Default 0.001.
    #[serde(default = "default_centre_height_sigma_m")]
    pub centre_height_sigma_m: f64,
    /// Gate of the height prior (m): it is used only if the points alone put the centre within
    /// this distance of the known height. Default 0.015.
    #[serde(default = "default_centre_height_gate_m")]
    pub centre_height_gate_m: f64,
    /// Radius of the cone at the table (m) when each sphere sits on a cone whose apex is the
    /// sphere centre and whose base is on the table `centre_height_m` below it (the jig of the
    /// paper). With it and the height prior, the points above the table on the visible face of
    /// the cone are collected (step 10) and every candidate is refitted as the whole marker
    /// (step 11); the joint refit of [`crate::calibrate_sensor`] uses them. `None`
    /// disables that; [`crate::calibrate_sensor`] fills it from the layout's `cone.base_radius_m`
    /// when it is `None`. Default `None`.
    #[serde(default)]
    pub cone_base_radius_m: Option<f64>,
}

fn default_min_sphere_inliers_with_height() -> usize {
    2
}

fn default_centre_height_gate_m() -> f64 {
    0.015
}

fn default_centre_height_sigma_m() -> f64 {
    0.001
}

/// The known height of a sphere centre above the detected table plane, used as a Gaussian
/// prior in the fixed-radius fit: residual `(n · c + d − h) / σ_h`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeightPrior {
    /// Table normal (unit, towards the sensor), sensor frame.
    pub normal: Vector3,
    /// Plane offset `d`: the height of a point `p` above the table is `n · p + d` (m).
    pub offset_m: f64,
    /// Expected height of the centre above the table (m).
    pub height_m: f64,
    /// Standard deviation of that height (m), > 0.
    pub sigma_m: f64,
}

impl HeightPrior {
    fn residual(&self, c: &Point3) -> f64 {
        self.normal.dot(&c.coords) + self.offset_m - self.height_m
    }
}

impl Default for DetectionParams {
    fn default() -> Self {
        Self {
            min_range_m: defaults::KINECT_V2_MIN_RANGE_M,
            max_range_m: defaults::KINECT_V2_MAX_RANGE_M,
            plane_distance_threshold_m: 0.010,
            plane_iterations: 150,
            plane_score_points: 4000,
            min_plane_fraction: 0.1,
            cluster_voxel_m: 0.012,
            min_cluster_points: 3,
            max_cluster_points: 50_000,
            radius_tolerance_m: 0.004,
            sphere_inlier_threshold_m: 0.005,
            min_outlier_threshold_m: 0.004,
            sphere_iterations: 200,
            min_sphere_inliers: 3,
            min_sphere_inliers_with_height: default_min_sphere_inliers_with_height(),
            isolation_max_fraction: 0.3,
            noise_floor_m: 0.0005,
            seed: 0,
            centre_height_m: None,
            centre_height_sigma_m: default_centre_height_sigma_m(),
            centre_height_gate_m: default_centre_height_gate_m(),
            cone_base_radius_m: None,
        }
    }
}

impl DetectionParams {
    /// The crop of step 1: a finite point with depth in `[min_range_m, max_range_m]`.
    pub(crate) fn in_range(&self, p: &Point3) -> bool {
        p.coords.iter().all(|v| v.is_finite()) && p.z >= self.min_range_m && p.z <= self.max_range_m
    }

    /// Checks that all values are finite and in range.
    ///
    /// # Errors
    /// [`CalibError::InvalidConfig`] naming the value.
    pub fn validate(&self) -> Result<(), CalibError> {
        let bad = |reason: &str| {
            Err(CalibError::InvalidConfig {
                what: "detection parameters".to_owned(),
                reason: reason.to_owned(),
            })
        };
        let positive = [
            self.plane_distance_threshold_m,
            self.cluster_voxel_m,
            self.radius_tolerance_m,
            self.sphere_inlier_threshold_m,
            self.min_outlier_threshold_m,
        ];
        if !positive.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad("thresholds and the voxel size must be finite and > 0");
        }
        if !(self.min_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return bad("need finite min_range_m < max_range_m");
        }
        if self.plane_iterations == 0
            || self.sphere_iterations == 0
            || self.min_sphere_inliers < 3
            || self.min_sphere_inliers_with_height < 2
        {
            return bad(
                "iterations must be > 0, min_sphere_inliers >= 3 and min_sphere_inliers_with_height >= 2",
            );
        }
        let fractions_ok = (0.0..=1.0).contains(&self.min_plane_fraction)
            && (0.0..=1.0).contains(&self.isolation_max_fraction);
        let floor_ok = self.noise_floor_m.is_finite() && self.noise_floor_m >= 0.0;
        if !(fractions_ok && floor_ok) {
            return bad("fractions must be in [0, 1] and noise_floor_m >= 0");
        }
        let height_ok = self
            .centre_height_m
            .is_none_or(|h| h.is_finite() && h > 0.0)
            && self.centre_height_sigma_m.is_finite()
            && self.centre_height_sigma_m > 0.0
            && self.centre_height_gate_m.is_finite()
            && self.centre_height_gate_m > 0.0;
        let cone_ok = self
            .cone_base_radius_m
            .is_none_or(|b| b.is_finite() && b > 0.0);
        if !(height_ok && cone_ok) {
            return bad(
                "centre_height_m must be finite and > 0, centre_height_sigma_m > 0, cone_base_radius_m > 0",
            );
        }
        Ok(())
    }
}

/// One sphere found in a cloud, fitted with the radius fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SphereFit {
    /// Fitted centre (m), sensor frame.
    pub centre_in_sensor: Point3,
    /// The fixed radius used (m).
    pub radius_m: f64,
    /// RMS of `‖p − c‖ − r` over the inliers (m).
    pub rms_m: f64,
    /// Number of inlier points.
    pub inliers: usize,
    /// Radius of an unconstrained algebraic fit to the same inliers (m), for diagnosis only: it
    /// is biased on a cap, which is why the centre comes from the fixed-radius fit.
    pub free_radius_m: f64,
    /// Covariance of the centre (m²), first order: `s² (Σ w_i u_i u_iᵀ)⁻¹`, `s²` the reduced χ²
    /// (at least 1).
    pub centre_covariance_m2: Matrix3<f64>,
    /// The inlier points (m), sensor frame; multi-frame calibration refits them pooled.
    pub inlier_points_in_sensor: Vec<Point3>,
    /// The height prior available in this frame (table plane and centre height), whether or not
    /// the gate let the fit use it; the pooled multi-frame refit uses it again.
    #[serde(skip)]
    pub height_prior: Option<HeightPrior>,
    /// Points above the table on the visible face of the marker's cone (m), sensor frame (step 10
    /// of the module docs; any cluster); empty without a cone geometry or a height prior.
    #[serde(default)]
    pub cone_points_in_sensor: Vec<Point3>,
}

/// What [`detect_marker_candidates`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Sphere candidates, best (most inliers) first.
    pub candidates: Vec<SphereFit>,
    /// The table normal (towards the sensor), sensor frame, if a plane was found.
    pub table_normal_in_sensor: Option<Unit<Vector3>>,
    /// Distance of the sensor origin above the table plane (m), if a plane was found: the height
    /// of a point `p` above the table is `n · p + table_offset_m`.
    pub table_offset_m: Option<f64>,
    /// Points after cropping.
    pub cropped_points: usize,
    /// Points removed as table.
    pub plane_points: usize,
    /// Clusters examined.
    pub clusters: usize,
}

/// A plane `n · p + d = 0`, `n` unit.
#[derive(Debug, Clone, Copy)]
struct Plane {
    normal: Vector3,
    offset: f64,
}

impl Plane {
    fn distance(&self, p: &Point3) -> f64 {
        self.normal.dot(&p.coords) + self.offset
    }
}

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

fn ransac_plane(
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
    // Orient the normal towards the sensor (the origin): distance(origin) = offset > 0.
    if plane.offset < 0.0 {
        plane.normal = -plane.normal;
        plane.offset = -plane.offset;
    }
    Some(plane)
}

/// Euclidean clustering on a voxel grid (26-connected occupied voxels). Deterministic: clusters
/// are seeded in point order and grown breadth-first.
fn voxel_clusters(points: &[Point3], voxel_m: f64) -> Vec<Vec<usize>> {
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

/// Sphere through 4 points (the linear form `x² + y² + z² + D x + E y + F z + G = 0`, notes §7.1).
fn sphere_from_4(p: [&Point3; 4]) -> Option<(Point3, f64)> {
    let mut a = Matrix4::zeros();
    let mut b = Vector4::zeros();
    for (k, q) in p.iter().enumerate() {
        a[(k, 0)] = q.x;
        a[(k, 1)] = q.y;
        a[(k, 2)] = q.z;
        a[(k, 3)] = 1.0;
        b[k] = -q.coords.norm_squared();
    }
    let x = a.lu().solve(&b)?;
    let c = Point3::new(-x[0] / 2.0, -x[1] / 2.0, -x[2] / 2.0);
    let r2 = c.coords.norm_squared() - x[3];
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// Least-squares algebraic sphere through many points (free radius).
fn sphere_algebraic(points: &[Point3], idx: &[usize]) -> Option<(Point3, f64)> {
    if idx.len() < 4 {
        return None;
    }
    let mut ata = Matrix4::zeros();
    let mut atb = Vector4::zeros();
    for &i in idx {
        let q = points[i];
        let row = Vector4::new(q.x, q.y, q.z, 1.0);
        ata += row * row.transpose();
        atb += row * (-q.coords.norm_squared());
    }
    let x = ata.cholesky()?.solve(&atb);
    let c = Point3::new(-x[0] / 2.0, -x[1] / 2.0, -x[2] / 2.0);
    let r2 = c.coords.norm_squared() - x[3];
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// Sphere of radius `r` through 3 points; of the two solutions, the centre farther from the
/// sensor (the origin), since the visible cap faces the sensor.
fn sphere_from_3_fixed(p: [&Point3; 3], r: f64) -> Option<Point3> {
    let (a, b, c) = (p[0], p[1], p[2]);
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(&ac);
    let n2 = n.norm_squared();
    if n2 < 1e-14 {
        return None;
    }
    // Circumcentre of the triangle.
    let cc = a + (ac.norm_squared() * n.cross(&ab) + ab.norm_squared() * ac.cross(&n)) / (2.0 * n2);
    let rho2 = (cc - a).norm_squared();
    if rho2 > r * r {
        return None;
    }
    let h = (r * r - rho2).sqrt();
    let n_unit = n / n2.sqrt();
    let c1 = cc + n_unit * h;
    let c2 = cc - n_unit * h;
    Some(if c1.coords.norm() > c2.coords.norm() {
        c1
    } else {
        c2
    })
}

fn residual(p: &Point3, c: &Point3, r: f64) -> f64 {
    (p - c).norm() - r
}

/// Whether `p` can be a visible point of a sphere centred at `c`: its outward normal must face
/// the sensor (the origin), up to noise (cos ≥ −0.2). Without this a centre on the sensor's side
/// of the cap (the cap seen as a concave bowl) fits as well as the true one.
fn faces_sensor(p: &Point3, c: &Point3) -> bool {
    let n = p - c;
    let to_sensor = -p.coords;
    n.dot(&to_sensor) >= -0.2 * n.norm() * to_sensor.norm()
}

/// Residual of a point for inlier tests: back-facing points count as infinitely far.
fn visible_residual(p: &Point3, c: &Point3, r: f64) -> f64 {
    if faces_sensor(p, c) {
        residual(p, c, r)
    } else {
        f64::INFINITY
    }
}

/// Weight of a point for the fixed-radius fit: `1 / ((σ_z cos θ)² + σ_0²)`.
pub(crate) fn point_weight(p: &Point3, c: &Point3, sigma0: f64) -> f64 {
    (p - c)
        .try_normalize(1e-12)
        .map_or(0.0, |normal| surface_point_weight(p, &normal, sigma0))
}

/// Gauss–Newton on `Σ w_i (‖p_i − c‖ − r)²` with `r` fixed; returns the centre and its covariance.
///
/// Notation: `u_i = (p_i − c)/‖p_i − c‖`, `e_i = ‖p_i − c‖ − r`; the step solves
/// `(Σ w_i u_i u_iᵀ) δ = Σ w_i e_i u_i`, then `c ← c + δ`.
fn fixed_radius_fit(
    points: &[Point3],
    idx: &[usize],
    start: Point3,
    r: f64,
    sigma0: f64,
    prior: Option<&HeightPrior>,
) -> Option<(Point3, Matrix3<f64>)> {
    if idx.len() < if prior.is_some() { 2 } else { 3 } {
        return None;
    }
    let mut c = start;
    let mut normal_matrix = Matrix3::zeros();
    // Weights from the starting centre, fixed during the iterations: weights that follow the
    // moving centre reward moving so that disagreeing points look grazing, and the fit runs away.
    let weights: Vec<f64> = idx
        .iter()
        .map(|&i| point_weight(&points[i], &start, sigma0))
        .collect();
    for _ in 0..30 {
        let mut jtj = Matrix3::zeros();
        let mut jte = Vector3::zeros();
        for (&i, &w) in idx.iter().zip(&weights) {
            let p = &points[i];
            let d = p - c;
            let dist = d.norm();
            if dist < 1e-9 {
                continue;
            }
            let u = d / dist;
            jtj += u * u.transpose() * w;
            jte += u * ((dist - r) * w);
        }
        if let Some(h) = prior {
            let wh = 1.0 / (h.sigma_m * h.sigma_m);
            jtj += h.normal * h.normal.transpose() * wh;
            jte -= h.normal * (h.residual(&c) * wh);
        }
        let damping = 1e-9 * jtj.trace();
        let step = (jtj + Matrix3::identity() * damping)
            .cholesky()?
            .solve(&jte);
        // Limit the step: a cap with few points can make the first steps large.
        let step = if step.norm() > r {
            step * (r / step.norm())
        } else {
            step
        };
        c += step;
        normal_matrix = jtj;
        if step.norm() < 1e-8 {
            break;
        }
    }
    let mut chi2 = 0.0;
    for (&i, &w) in idx.iter().zip(&weights) {
        chi2 += w * residual(&points[i], &c, r).powi(2);
    }
    let mut observations = idx.len() as f64;
    if let Some(h) = prior {
        chi2 += (h.residual(&c) / h.sigma_m).powi(2);
        observations += 1.0;
    }
    let dof = (observations - 3.0).max(1.0);
    let s2 = (chi2 / dof).max(1.0);
    let cov = normal_matrix.try_inverse()? * s2;
    c.coords.iter().all(|v| v.is_finite()).then_some((c, cov))
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    }
}

/// Cap anchors of a cluster: points that are the highest (along `up`) of all cluster points
/// within `3 r` horizontally and have at least two neighbours within `2 r` (an isolated noisy
/// point must not anchor a cap). A cluster can hold several markers' tops when grazing-angle
/// table noise links them to each other or to clutter.
fn cap_anchors(
    points: &[Point3],
    cluster: &[usize],
    up: &Vector3,
    r: f64,
    min_support: usize,
) -> Vec<usize> {
    let Some(e1) = up
        .cross(&Vector3::x())
        .try_normalize(1e-6)
        .or_else(|| up.cross(&Vector3::y()).try_normalize(1e-6))
    else {
        return Vec::new();
    };
    let e2 = up.cross(&e1);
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
    // Pass 1: a point is supported if it has at least two neighbours within 2 r. An isolated
    // point (a silhouette pixel with centimetre noise) must neither anchor a cap nor, by
    // floating above it, hide the true top of a sphere.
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

#[allow(clippy::too_many_arguments)]
fn fit_cluster(
    points: &[Point3],
    cluster: &[usize],
    anchor: usize,
    up: &Vector3,
    r: f64,
    prior: Option<HeightPrior>,
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> Option<SphereFit> {
    let tau = params.sphere_inlier_threshold_m;
    let top_p = points[anchor];
    let cap: Vec<usize> = cluster
        .iter()
        .copied()
        .filter(|&i| (points[i] - top_p).norm() <= 2.0 * r + 2.0 * tau)
        .collect();
    // With the height prior two points determine the centre (two spheres of radius r through
    // them meet the plane at the known height in at most two points).
    let min_inliers = if prior.is_some() {
        params.min_sphere_inliers_with_height
    } else {
        params.min_sphere_inliers
    };
    if cap.len() < min_inliers {
        return None;
    }
    // MSAC cost (Torr & Zisserman 2000): truncated squared residuals, lower is better.
    let score = |c: &Point3| {
        cap.iter()
            .map(|&i| visible_residual(&points[i], c, r).powi(2).min(tau * tau))
            .sum::<f64>()
    };
    let mut best: Option<(f64, Point3)> = None;
    let n = cap.len();
    for it in 0..params.sphere_iterations {
        let mut pick = || cap[rng.random_range(0..n)];
        let hypothesis = if let Some(h) = prior.as_ref().filter(|_| it % 3 == 2) {
            let (a, b) = (pick(), pick());
            if a == b {
                continue;
            }
            // Start behind the pair (away from the sensor), on the plane of the known height.
            let mid = Point3::from((points[a].coords + points[b].coords) * 0.5);
            let behind = mid + mid.coords.normalize() * (0.5 * r);
            let start = behind - h.normal * h.residual(&behind);
            match fixed_radius_fit(points, &[a, b], start, r, params.noise_floor_m, Some(h)) {
                Some((centre, _)) if (centre - mid).norm() <= 1.5 * r => centre,
                _ => continue,
            }
        } else if it % 2 == 0 {
            let (a, b, c, d) = (pick(), pick(), pick(), pick());
            if a == b || a == c || a == d || b == c || b == d || c == d {
                continue;
            }
            match sphere_from_4([&points[a], &points[b], &points[c], &points[d]]) {
                Some((centre, radius)) if (radius - r).abs() <= params.radius_tolerance_m => centre,
                _ => continue,
            }
        } else {
            let (a, b, c) = (pick(), pick(), pick());
            if a == b || a == c || b == c {
                continue;
            }
            match sphere_from_3_fixed([&points[a], &points[b], &points[c]], r) {
                Some(centre) => centre,
                None => continue,
            }
        };
        let s = score(&hypothesis);
        if best.is_none_or(|(bs, _)| s < bs) {
            best = Some((s, hypothesis));
        }
    }
    let (_, ransac_centre) = best?;
    // Steps 6–7: fixed-radius refits with robust inlier re-selection, optionally with the
    // height prior.
    let rounds = |prior: Option<&HeightPrior>| -> Option<(Point3, Matrix3<f64>, Vec<usize>)> {
        let mut centre = ransac_centre;
        let mut cov = Matrix3::zeros();
        let mut inliers: Vec<usize> = Vec::new();
        for round in 0..3 {
            inliers = cluster
                .iter()
                .copied()
                .filter(|&i| visible_residual(&points[i], &centre, r).abs() < tau)
                .collect();
            if round > 0 {
                // Robust outlier rejection on the current residuals.
                let mut abs_res: Vec<f64> = inliers
                    .iter()
                    .map(|&i| residual(&points[i], &centre, r).abs())
                    .collect();
                let sigma = 1.4826 * median(&mut abs_res);
                let limit = (3.0 * sigma).max(params.min_outlier_threshold_m);
                inliers.retain(|&i| residual(&points[i], &centre, r).abs() <= limit);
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
                fixed_radius_fit(points, &inliers, centre, r, params.noise_floor_m, prior)?;
            centre = c;
            cov = cv;
        }
        Some((centre, cov, inliers))
    };
    let gate = params.centre_height_gate_m;
    let gated = prior.filter(|h| h.residual(&ransac_centre).abs() <= 2.0 * gate);
    // With the prior, the points alone (a free-height refit of the same inliers) must still put
    // the centre within the gate: the prior must not pull a fit on clutter or on the part of a
    // cone below its sphere up to the markers' height.
    // With fewer than 4 points the free-height fit is undetermined; then (and always) every
    // inlier must lie within the sphere's height band [h − r − τ, h + r + τ] above the table.
    let with_prior = gated.as_ref().and_then(|h| {
        let (c, cv, inl) = rounds(Some(h))?;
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
    let (centre, cov, inliers) = match with_prior {
        Some(fit) => fit,
        None => rounds(None)?,
    };
    // Isolation test (step 8 of the module docs).
    let up_u = *up;
    let neighbours = cluster
        .iter()
        .filter(|&&i| {
            let d = points[i] - centre;
            let h = up_u.dot(&d);
            let horizontal = (d - up_u * h).norm();
            (-r..=2.0 * r).contains(&h) && horizontal > r + 2.0 * tau && horizontal <= 4.0 * r
        })
        .count();
    let allowed = (params.isolation_max_fraction * inliers.len() as f64).max(3.0);
    if neighbours as f64 > allowed {
        return None;
    }
    let rms = (inliers
        .iter()
        .map(|&i| residual(&points[i], &centre, r).powi(2))
        .sum::<f64>()
        / inliers.len() as f64)
        .sqrt();
    let free_radius_m = sphere_algebraic(points, &inliers).map_or(f64::NAN, |(_, rr)| rr);
    Some(SphereFit {
        centre_in_sensor: centre,
        radius_m: r,
        rms_m: rms,
        inliers: inliers.len(),
        free_radius_m,
        centre_covariance_m2: cov,
        inlier_points_in_sensor: inliers.iter().map(|&i| points[i]).collect(),
        height_prior: prior,
        cone_points_in_sensor: cone_points(points, &centre, prior.as_ref(), r, params),
    })
}

/// The marker's cone: apex at the sphere centre, axis along `−n` (the table normal `n`), half
/// angle `α` with `tan α = base_radius / height`, `height` from the apex down to the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cone {
    /// Unit "up" (the table normal, towards the sensor), sensor frame.
    pub up: Vector3,
    /// `tan α`.
    pub tan_half_angle: f64,
    /// Apex to base (m).
    pub height_m: f64,
}

impl Cone {
    /// Signed distance of `p` from the cone surface of apex `apex` and the outward unit normal
    /// there, `(e, g)`: with `d = p − apex`, `s = −n · d` (depth below the apex),
    /// `ρ = ‖d + n s‖` (distance from the axis), `e = (ρ − s tan α) cos α` and
    /// `g = ∂e/∂p = cos α ρ̂ + sin α n`. `None` on the axis.
    pub fn residual(&self, p: &Point3, apex: &Point3) -> Option<(f64, Vector3)> {
        let d = p - apex;
        let s = -self.up.dot(&d);
        let radial = d + self.up * s;
        let rho = radial.norm();
        let rho_hat = radial.try_normalize(1e-12)?;
        let cos_a = 1.0 / (1.0 + self.tan_half_angle * self.tan_half_angle).sqrt();
        let sin_a = self.tan_half_angle * cos_a;
        Some((
            (rho - s * self.tan_half_angle) * cos_a,
            rho_hat * cos_a + self.up * sin_a,
        ))
    }

    /// Depth of `p` below the apex along the axis (m).
    pub fn depth_below(&self, p: &Point3, apex: &Point3) -> f64 {
        -self.up.dot(&(p - apex))
    }
}

/// The cone of a marker from the detection settings and the table, if both are known.
pub(crate) fn marker_cone(prior: Option<&HeightPrior>, params: &DetectionParams) -> Option<Cone> {
    let h = prior?;
    let base = params.cone_base_radius_m?;
    (h.height_m > 0.0).then(|| Cone {
        up: h.normal,
        tan_half_angle: base / h.height_m,
        height_m: h.height_m,
    })
}

/// Weight `1 / ((σ_z cos θ)² + σ_0²)` of a point on a surface of outward normal `normal`.
pub(crate) fn surface_point_weight(p: &Point3, normal: &Vector3, sigma0: f64) -> f64 {
    let depth = p.z.max(1e-3);
    let Some(to_sensor) = (-p.coords).try_normalize(1e-12) else {
        return 0.0;
    };
    // Points facing away from the sensor (for the current centre) get the grazing-angle noise,
    // not the floor: cos θ is kept at or above cos 88°.
    let cos_t = normal.dot(&to_sensor).clamp(88f64.to_radians().cos(), 1.0);
    let sigma_z = defaults::fankhauser_axial_sigma_m(depth, cos_t.acos());
    1.0 / ((sigma_z * cos_t).powi(2) + sigma0 * sigma0)
}

/// Step 10: the points above the table on the visible face of the marker's cone below the
/// fitted centre: depth below the apex in `(r + 2 τ, height − plane threshold)` (clear of the
/// sphere and of the table cut), within τ of the cone surface, facing the sensor. All points
/// above the table are searched, not only the sphere's cluster: the sphere hides the top of its
/// cone from a sensor that looks down on it, so cap and cone usually form separate clusters.
fn cone_points(
    points: &[Point3],
    centre: &Point3,
    prior: Option<&HeightPrior>,
    r: f64,
    params: &DetectionParams,
) -> Vec<Point3> {
    let Some(cone) = marker_cone(prior, params) else {
        return Vec::new();
    };
    let tau = params.sphere_inlier_threshold_m;
    let lowest = cone.height_m - params.plane_distance_threshold_m;
    points
        .iter()
        .copied()
        .filter(|p| {
            let s = cone.depth_below(p, centre);
            if !(s > r + 2.0 * tau && s < lowest) {
                return false;
            }
            cone.residual(p, centre)
                .is_some_and(|(e, g)| e.abs() < tau && g.dot(&(-p.coords)) > 0.0)
        })
        .collect()
}

/// Residual of `p` against the whole marker (the sphere of radius `r` at `centre` on its cone),
/// with the outward unit normal: the nearer of the two surfaces that can show `p` (the sphere if
/// `p` faces the sensor on it and lies no lower than `r + τ` below the centre, the cone between
/// there and the table cut). `None` if neither can.
fn marker_residual(
    p: &Point3,
    centre: &Point3,
    r: f64,
    cone: &Cone,
    tau: f64,
    lowest_m: f64,
) -> Option<(f64, Vector3)> {
    let s = cone.depth_below(p, centre);
    let sphere = (s <= r + tau && faces_sensor(p, centre))
        .then(|| {
            (p - centre)
                .try_normalize(1e-12)
                .map(|u| (residual(p, centre, r), u))
        })
        .flatten();
    let on_cone = (s > 0.5 * r && s < lowest_m)
        .then(|| cone.residual(p, centre))
        .flatten()
        .filter(|(_, g)| g.dot(&(-p.coords)) > 0.0);
    match (sphere, on_cone) {
        (Some(a), Some(b)) => Some(if a.0.abs() <= b.0.abs() { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// Search radius of the whole-marker refit of step 11, in marker radii.
const MARKER_REFIT_SEARCH_RADII: f64 = 1.5;

/// Height above the table (m) below which the isolation test of [`fit_marker_near`] ignores
/// points: table points seen at grazing angles have centimetre noise and float above the cut.
const ISOLATION_TABLE_CLEARANCE_M: f64 = 0.03;

/// Fits one marker (sphere and cone together, centre at the known height) near a predicted
/// centre: the whole-marker refit of step 11 and the guided search of
/// [`crate::calibrate_sensor`] for a marker the free detection missed (at 2.5 m a sphere can
/// show one or two points while its cone shows ten or more).
///
/// `points_above_table` are the cloud's points above the table cut (sensor frame). The start is
/// `predicted` moved along the table normal to the known height (callers gate how far that may
/// be). Points within `search_radius_m + base radius + τ` of its axis and in the marker's height
/// band are examined. A grid over horizontal offsets (1 mm steps within `search_radius_m`) at
/// the known height picks the start with the lowest MSAC cost `Σ min(e², τ²)`, `e` the residual
/// to the nearer marker surface ([`Cone::residual`] or the sphere's); Levenberg–Marquardt on the
/// Huber cost (k = 1 σ) of the points within τ there, with their Fankhauser weights fixed at that
/// start, plus `((n · c + d − h)/σ_h)²`, then refines the centre. The result is `None` unless at
/// least `min_points` points lie within τ of the marker, at least one of them on the sphere or
/// three on the cone; the centre stays within `search_radius_m` of the start; and the marker is
/// isolated: at most `max(3, isolation_max_fraction · points)` points lie in a band `2 τ` to
/// `2 τ + 2 r` outside its sphere and cone (from 2 r above the centre down to 3 cm above the
/// table). Requires the cone geometry (`cone_base_radius_m`) and the height prior.
pub(crate) fn fit_marker_near(
    points_above_table: &[Point3],
    predicted: &Point3,
    r: f64,
    prior: &HeightPrior,
    params: &DetectionParams,
    search_radius_m: f64,
    min_points: usize,
) -> Option<SphereFit> {
    let cone = marker_cone(Some(prior), params)?;
    let tau = params.sphere_inlier_threshold_m;
    let lowest = cone.height_m - params.plane_distance_threshold_m;
    let up = cone.up;
    // Start on the known height.
    let predicted = *predicted - up * prior.residual(predicted);
    let reach = search_radius_m + (cone.tan_half_angle * cone.height_m).max(r) + tau;
    let near: Vec<Point3> = points_above_table
        .iter()
        .copied()
        .filter(|p| {
            let d = p - predicted;
            let h = up.dot(&d);
            (d - up * h).norm() <= reach && h <= r + tau && h >= -lowest
        })
        .collect();
    if near.len() < min_points {
        return None;
    }
    let cost = |c: &Point3| {
        near.iter()
            .map(|p| {
                marker_residual(p, c, r, &cone, tau, lowest)
                    .map_or(tau * tau, |(e, _)| (e * e).min(tau * tau))
            })
            .sum::<f64>()
    };
    let e1 = up
        .cross(&Vector3::x())
        .try_normalize(1e-6)
        .or_else(|| up.cross(&Vector3::y()).try_normalize(1e-6))?;
    let e2 = up.cross(&e1);
    let step = 0.001;
    #[allow(clippy::cast_possible_truncation)]
    let cells = (search_radius_m / step).ceil() as i64;
    let mut best = (cost(&predicted), predicted);
    for a in -cells..=cells {
        for b in -cells..=cells {
            #[allow(clippy::cast_precision_loss)]
            let offset = e1 * (a as f64 * step) + e2 * (b as f64 * step);
            if offset.norm() > search_radius_m {
                continue;
            }
            let c = predicted + offset;
            let k = cost(&c);
            if k < best.0 {
                best = (k, c);
            }
        }
    }
    // Levenberg–Marquardt from the grid's best start on the points within τ there (weights
    // fixed at the start). Plain Gauss–Newton can run away: the front face of a thin cone
    // constrains the axis across the view only through its few silhouette points.
    let sigma0 = params.noise_floor_m;
    let start = best.1;
    let points: Vec<(Point3, f64)> = near
        .iter()
        .filter_map(|p| {
            let (e, g) = marker_residual(p, &start, r, &cone, tau, lowest)?;
            (e.abs() < tau).then(|| (*p, surface_point_weight(p, &g, sigma0)))
        })
        .collect();
    let wh = 1.0 / (prior.sigma_m * prior.sigma_m);
    // Huber cost with k = 1 σ; a point that no surface can show costs as at τ.
    let objective = |c: &Point3| {
        points
            .iter()
            .map(|(p, w)| {
                let e = marker_residual(p, c, r, &cone, tau, lowest).map_or(tau, |(e, _)| e);
                let z = e.abs() * w.sqrt();
                if z <= 1.0 { z * z } else { 2.0 * z - 1.0 }
            })
            .sum::<f64>()
            + prior.residual(c).powi(2) * wh
    };
    let normal_equations = |c: &Point3| {
        let mut jtj = Matrix3::zeros();
        let mut jte = Vector3::zeros();
        for (p, w) in &points {
            let Some((e, g)) = marker_residual(p, c, r, &cone, tau, lowest) else {
                continue;
            };
            let z = e.abs() * w.sqrt();
            let w = if z > 1.0 { w / z } else { *w };
            // e = f(p − c): ∂e/∂c = −g.
            jtj += g * g.transpose() * w;
            jte += g * (e * w);
        }
        jtj += up * up.transpose() * wh;
        jte -= up * (prior.residual(c) * wh);
        (jtj, jte)
    };
    let mut c = start;
    let mut cost_c = objective(&c);
    let (mut normal_matrix, _) = normal_equations(&c);
    let mut lambda = 1e-3 * normal_matrix.trace() / 3.0;
    for _ in 0..40 {
        let (jtj, jte) = normal_equations(&c);
        normal_matrix = jtj;
        let Some(chol) = (jtj + Matrix3::identity() * lambda).cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let delta = chol.solve(&jte);
        let trial = c + delta;
        let cost_trial = objective(&trial);
        if cost_trial < cost_c {
            c = trial;
            cost_c = cost_trial;
            lambda = (lambda / 3.0).max(1e-12);
            if delta.norm() < 1e-8 {
                break;
            }
        } else {
            lambda *= 5.0;
            if lambda > 1e12 * jtj.trace().max(1.0) {
                break;
            }
        }
    }
    if (c - predicted).norm() > search_radius_m || !c.coords.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut sphere_points = Vec::new();
    let mut cone_pts = Vec::new();
    let mut chi2 = 0.0;
    let mut sq = 0.0;
    for p in &near {
        let Some((e, g)) = marker_residual(p, &c, r, &cone, tau, lowest) else {
            continue;
        };
        if e.abs() >= tau {
            continue;
        }
        chi2 += surface_point_weight(p, &g, sigma0) * e * e;
        sq += e * e;
        if cone.depth_below(p, &c) <= r + tau
            && faces_sensor(p, &c)
            && residual(p, &c, r).abs() < tau
        {
            sphere_points.push(*p);
        } else {
            cone_pts.push(*p);
        }
    }
    let total = sphere_points.len() + cone_pts.len();
    if total < min_points || (sphere_points.is_empty() && cone_pts.len() < 3) {
        return None;
    }
    // Isolation (as step 8, over the whole marker): a sphere on a thin cone has nothing beside
    // it; a box corner, an edge or a wall that fits the model within τ does.
    let beside = points_above_table
        .iter()
        .filter(|p| {
            let d = *p - c;
            let h = up.dot(&d);
            if h > 2.0 * r || h < -(cone.height_m - ISOLATION_TABLE_CLEARANCE_M) {
                return false;
            }
            let horizontal = (d - up * h).norm();
            let local = r.max(-h * cone.tan_half_angle);
            horizontal > local + 2.0 * tau && horizontal <= local + 2.0 * tau + 2.0 * r
        })
        .count();
    #[allow(clippy::cast_precision_loss)]
    let allowed = (params.isolation_max_fraction * total as f64).max(3.0);
    #[allow(clippy::cast_precision_loss)]
    if beside as f64 > allowed {
        return None;
    }
    #[allow(clippy::cast_precision_loss)]
    let dof = (total as f64 + 1.0 - 3.0).max(1.0);
    let cov = normal_matrix.try_inverse()? * (chi2 / dof).max(1.0);
    #[allow(clippy::cast_precision_loss)]
    let rms = (sq / total as f64).sqrt();
    Some(SphereFit {
        centre_in_sensor: c,
        radius_m: r,
        rms_m: rms,
        inliers: sphere_points.len(),
        free_radius_m: f64::NAN,
        centre_covariance_m2: cov,
        inlier_points_in_sensor: sphere_points,
        height_prior: Some(*prior),
        cone_points_in_sensor: cone_pts,
    })
}

/// Fixed-radius refit of pooled points (for example one marker's inliers from many frames of a
/// static scene), starting at `start`: Gauss–Newton as in step 6 of the module docs (with the
/// height `prior` if given and `start` is within `centre_height_gate_m` of it), then the robust
/// rejection of step 7 and a final refit. Returns the centre and its covariance, or `None`
/// if fewer than 3 points remain or the normal equations are singular.
pub fn refit_fixed_radius(
    points_in_sensor: &[Point3],
    start: Point3,
    radius_m: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
) -> Option<(Point3, Matrix3<f64>)> {
    let all: Vec<usize> = (0..points_in_sensor.len()).collect();
    let prior = prior.filter(|h| h.residual(&start).abs() <= params.centre_height_gate_m);
    let (mut centre, mut cov) = fixed_radius_fit(
        points_in_sensor,
        &all,
        start,
        radius_m,
        params.noise_floor_m,
        prior,
    )?;
    for _ in 0..2 {
        let mut abs_res: Vec<f64> = all
            .iter()
            .map(|&i| residual(&points_in_sensor[i], &centre, radius_m).abs())
            .collect();
        let sigma = 1.4826 * median(&mut abs_res);
        let limit = (3.0 * sigma).max(params.min_outlier_threshold_m);
        let kept: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&i| visible_residual(&points_in_sensor[i], &centre, radius_m).abs() <= limit)
            .collect();
        let (c, cv) = fixed_radius_fit(
            points_in_sensor,
            &kept,
            centre,
            radius_m,
            params.noise_floor_m,
            prior,
        )?;
        centre = c;
        cov = cv;
    }
    Some((centre, cov))
}

/// Finds sphere candidates of radius `marker_radius_m` in one cloud (see the module docs).
///
/// # Errors
/// [`CalibError::InvalidConfig`] for invalid parameters or radius.
///
/// # Examples
/// ```
/// use handover_calib::{detect_marker_candidates, look_at, render_marker_cloud, DetectionParams, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// use rand::SeedableRng;
/// let layout = MarkerLayout::default();
/// let world_from_sensor = look_at(&Point3::new(-0.6, 0.4, 1.0), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let cloud = render_marker_cloud(&layout, &world_from_sensor, &RenderParams::default(),
///     &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
/// let found = detect_marker_candidates(&cloud, layout.marker_radius_m, &DetectionParams::default()).unwrap();
/// assert_eq!(found.candidates.len(), 3);
/// ```
pub fn detect_marker_candidates(
    cloud: &PointCloud,
    marker_radius_m: f64,
    params: &DetectionParams,
) -> Result<Detection, CalibError> {
    params.validate()?;
    if !(marker_radius_m.is_finite() && marker_radius_m > 0.0) {
        return Err(CalibError::InvalidConfig {
            what: "marker radius".to_owned(),
            reason: format!("{marker_radius_m} m must be finite and > 0"),
        });
    }
    let r = marker_radius_m;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let cropped: Vec<Point3> = cloud
        .points_in_sensor
        .iter()
        .copied()
        .filter(|p| params.in_range(p))
        .collect();
    let plane = ransac_plane(&cropped, params, &mut rng);
    let mut above = Vec::with_capacity(cropped.len() / 4);
    let mut table_normal = None;
    let mut table_offset_m = None;
    let mut plane_points = 0;
    match plane {
        Some(pl) => {
            let on_plane = cropped
                .iter()
                .filter(|p| pl.distance(p).abs() < params.plane_distance_threshold_m)
                .count();
            if on_plane as f64 >= params.min_plane_fraction * cropped.len() as f64 {
                plane_points = on_plane;
                table_normal = Unit::try_new(pl.normal, 1e-12);
                table_offset_m = Some(pl.offset);
                above.extend(
                    cropped
                        .iter()
                        .copied()
                        .filter(|p| pl.distance(p) >= params.plane_distance_threshold_m),
                );
            } else {
                above.clone_from(&cropped);
            }
        }
        None => above.clone_from(&cropped),
    }
    let clusters = voxel_clusters(&above, params.cluster_voxel_m);
    let prior = match (table_normal, table_offset_m, params.centre_height_m) {
        (Some(n), Some(offset_m), Some(height_m)) => Some(HeightPrior {
            normal: n.into_inner(),
            offset_m,
            height_m,
            sigma_m: params.centre_height_sigma_m,
        }),
        _ => None,
    };
    let mut candidates = Vec::new();
    let mut examined = 0;
    for cluster in &clusters {
        if cluster.len() < params.min_cluster_points || cluster.len() > params.max_cluster_points {
            continue;
        }
        examined += 1;
        let up = match table_normal {
            Some(n) => n.into_inner(),
            None => {
                let c = cluster
                    .iter()
                    .fold(Vector3::zeros(), |s, &i| s + above[i].coords)
                    / cluster.len() as f64;
                match (-c).try_normalize(1e-12) {
                    Some(u) => u,
                    None => continue,
                }
            }
        };
        let min_support = if prior.is_some() { 1 } else { 2 };
        for anchor in cap_anchors(&above, cluster, &up, r, min_support) {
            if let Some(fit) = fit_cluster(&above, cluster, anchor, &up, r, prior, params, &mut rng)
            {
                candidates.push(fit);
            }
        }
    }
    candidates.sort_by(|a, b| b.inliers.cmp(&a.inliers).then(a.rms_m.total_cmp(&b.rms_m)));
    // Duplicates: within 3 r of a better candidate, or (with a table) below another candidate
    // within 3 r horizontally: a marker is the top of its cone.
    let below_other = |c: &SphereFit, others: &[SphereFit]| {
        table_normal.is_some_and(|up| {
            others.iter().any(|o| {
                let d = o.centre_in_sensor - c.centre_in_sensor;
                let h = up.dot(&d);
                h > 0.0 && (d - up.into_inner() * h).norm() < 3.0 * r
            })
        })
    };
    let mut merged: Vec<SphereFit> = Vec::with_capacity(candidates.len());
    for (k, c) in candidates.iter().enumerate() {
        let duplicate = merged
            .iter()
            .any(|m| (m.centre_in_sensor - c.centre_in_sensor).norm() < 3.0 * r);
        if !duplicate && !below_other(c, &candidates[..k]) && !below_other(c, &candidates[k + 1..])
        {
            merged.push(c.clone());
        }
    }
    // Step 11: with the cone geometry, refit each candidate as the whole marker (sphere and
    // cone). A cap of a few points leaves the centre free by up to a radius sideways; the cone
    // below it pins the axis.
    if let Some(h) = prior
        .as_ref()
        .filter(|_| params.cone_base_radius_m.is_some())
    {
        for c in &mut merged {
            // Only candidates already near the markers' height: the refit starts at that height,
            // and must not lift clutter (a mug's rim) up to it.
            if h.residual(&c.centre_in_sensor).abs() > params.centre_height_gate_m {
                continue;
            }
            // The whole-marker fit must explain at least as many points as the cap's inliers.
            let min_points = c.inliers.max(params.min_sphere_inliers_with_height);
            if let Some(m) = fit_marker_near(
                &above,
                &c.centre_in_sensor,
                r,
                h,
                params,
                MARKER_REFIT_SEARCH_RADII * r,
                min_points,
            ) {
                *c = SphereFit {
                    free_radius_m: c.free_radius_m,
                    ..m
                };
            }
        }
        // Two refits can converge on one marker: keep the one with more points.
        merged.sort_by(|a, b| {
            (b.inliers + b.cone_points_in_sensor.len())
                .cmp(&(a.inliers + a.cone_points_in_sensor.len()))
                .then(a.rms_m.total_cmp(&b.rms_m))
        });
        let mut kept: Vec<SphereFit> = Vec::with_capacity(merged.len());
        for c in merged {
            if kept
                .iter()
                .all(|k| (k.centre_in_sensor - c.centre_in_sensor).norm() >= 3.0 * r)
            {
                kept.push(c);
            }
        }
        merged = kept;
    }
    Ok(Detection {
        candidates: merged,
        table_normal_in_sensor: table_normal,
        table_offset_m,
        cropped_points: cropped.len(),
        plane_points,
        clusters: examined,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_primitives_are_exact() {
        let c = Point3::new(0.1, -0.2, 2.0);
        let r = 0.01;
        let on =
            |a: f64, b: f64| c + Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), -b.cos()) * r;
        let p = [on(0.0, 0.3), on(1.0, 0.8), on(2.5, 0.5), on(4.0, 1.1)];
        let (c4, r4) = sphere_from_4([&p[0], &p[1], &p[2], &p[3]]).unwrap();
        assert!((c4 - c).norm() < 1e-9 && (r4 - r).abs() < 1e-9);
        let c3 = sphere_from_3_fixed([&p[0], &p[1], &p[2]], r).unwrap();
        assert!((c3 - c).norm() < 1e-9, "far-side solution");
        let pts: Vec<Point3> = (0..20)
            .map(|k| on(f64::from(k), 0.2 + 0.04 * f64::from(k)))
            .collect();
        let idx: Vec<usize> = (0..pts.len()).collect();
        let (cf, _) = fixed_radius_fit(
            &pts,
            &idx,
            c + Vector3::new(0.003, -0.002, 0.004),
            r,
            0.0005,
            None,
        )
        .unwrap();
        assert!((cf - c).norm() < 1e-9);
    }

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

    fn test_cone() -> Cone {
        Cone {
            up: Vector3::new(0.1, 0.9, -0.3).normalize(),
            tan_half_angle: 0.1,
            height_m: 0.1,
        }
    }

    /// The cone residual is 0 on the surface and its gradient `g` matches central finite
    /// differences at seeded random points around the cone.
    #[test]
    fn cone_residual_and_gradient() {
        let cone = test_cone();
        let apex = Point3::new(0.2, -0.1, 2.3);
        let e1 = cone.up.cross(&Vector3::x()).normalize();
        let e2 = cone.up.cross(&e1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let s = rng.random_range(0.01..0.1);
            let phi = rng.random_range(0.0..std::f64::consts::TAU);
            let radial = e1 * phi.cos() + e2 * phi.sin();
            let on = apex - cone.up * s + radial * (s * cone.tan_half_angle);
            let (e, _) = cone.residual(&on, &apex).unwrap();
            assert!(e.abs() < 1e-12, "{e}");
            let p = on + Vector3::from_fn(|_, _| rng.random_range(-0.004..0.004));
            let (_, g) = cone.residual(&p, &apex).unwrap();
            assert!((g.norm() - 1.0).abs() < 1e-12);
            let h = 1e-7;
            for k in 0..3 {
                let mut dp = Vector3::zeros();
                dp[k] = h;
                let fd = (cone.residual(&(p + dp), &apex).unwrap().0
                    - cone.residual(&(p - dp), &apex).unwrap().0)
                    / (2.0 * h);
                assert!((fd - g[k]).abs() < 1e-6, "axis {k}: {fd} vs {}", g[k]);
            }
        }
    }

    /// `fit_marker_near` finds a marker from its cone alone (the sphere hidden), starting 8 mm
    /// off, and finds nothing where there are no points.
    #[test]
    fn marker_fit_recovers_a_marker_from_its_cone() {
        let cone = test_cone();
        let r = 0.01;
        let centre = Point3::new(0.2, -0.1, 2.3);
        // The table: the centre is 0.1 m above it along `up`.
        let offset_m = cone.height_m - cone.up.dot(&centre.coords);
        let prior = HeightPrior {
            normal: cone.up,
            offset_m,
            height_m: cone.height_m,
            sigma_m: 0.001,
        };
        let params = DetectionParams {
            cone_base_radius_m: Some(0.01),
            ..DetectionParams::default()
        };
        let e1 = cone.up.cross(&Vector3::x()).normalize();
        let e2 = cone.up.cross(&e1);
        // Front face of the cone (facing the sensor at the origin), noiseless.
        let mut points = Vec::new();
        for i in 0..12 {
            for j in 0..5 {
                let s = 0.025 + 0.005 * f64::from(i);
                let phi = -1.2 + 0.6 * f64::from(j);
                let towards = (-centre.coords - cone.up * cone.up.dot(&-centre.coords)).normalize();
                let side = cone.up.cross(&towards);
                let radial = towards * phi.cos() + side * phi.sin();
                points.push(centre - cone.up * s + radial * (s * cone.tan_half_angle));
            }
        }
        let start = centre + e1 * 0.006 + e2 * 0.005;
        let fit = fit_marker_near(&points, &start, r, &prior, &params, 0.012, 6).unwrap();
        assert!(
            (fit.centre_in_sensor - centre).norm() < 2e-4,
            "{:?}",
            fit.centre_in_sensor - centre
        );
        assert_eq!(fit.inliers, 0);
        assert!(fit.cone_points_in_sensor.len() >= 50);
        assert!(fit_marker_near(&[], &start, r, &prior, &params, 0.012, 6).is_none());
        // The same marker 0.2 m away along the table is not found from here.
        let far = start + e1 * 0.2;
        assert!(fit_marker_near(&points, &far, r, &prior, &params, 0.012, 6).is_none());
        // A wall of points beside the cone (a box face 25 mm from the axis) breaks isolation.
        let mut walled = points.clone();
        for i in 0..12 {
            for j in 0..8 {
                walled.push(
                    centre + e1 * 0.025 + e2 * (-0.02 + 0.005 * f64::from(j))
                        - cone.up * (0.005 + 0.007 * f64::from(i)),
                );
            }
        }
        assert!(fit_marker_near(&walled, &start, r, &prior, &params, 0.012, 6).is_none());
        // The same wall 70 mm from the axis, outside the isolation band, does not.
        let wall_offset = e1 * 0.045;
        let far_wall: Vec<Point3> = walled
            .iter()
            .enumerate()
            .map(|(k, p)| {
                if k >= points.len() {
                    p + wall_offset
                } else {
                    *p
                }
            })
            .collect();
        assert!(fit_marker_near(&far_wall, &start, r, &prior, &params, 0.012, 6).is_some());
        // Without the cone geometry there is no marker model.
        let no_cone = DetectionParams::default();
        assert!(fit_marker_near(&points, &start, r, &prior, &no_cone, 0.012, 6).is_none());
    }
}
