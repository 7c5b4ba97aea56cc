//! Synthetic depth camera: ray-casts the calibration scene and returns a noisy point cloud.
//!
//! # Camera model and axes
//! Pinhole with the Kinect v2 depth intrinsics (512 × 424, fx = fy = 365.456 px,
//! cx = 254.878 px, cy = 205.395 px, range 0.5–4.5 m; sources in [`crate::defaults`]).
//! The sensor frame is Kinect **camera space**: x left, y up, z forward (right-handed, metres),
//! the frame the skeleton data of this project use. Pixel `u` grows to the image's right, which is
//! the camera's −x; `v` grows downwards, the camera's −y:
//!
//! ```text
//! ray(u, v) = ( −(u − cx)/fx,  −(v − cy)/fy,  1 )     point = z · ray(u, v)   (z = depth along +z)
//! ```
//!
//! # Noise (Fankhauser et al., ICAR 2015, see [`crate::fankhauser_axial_sigma_m`])
//! - **Axial**: the depth `z` gets Gaussian noise of σ_z(z, θ) from
//!   [`crate::fankhauser_axial_sigma_m`], with θ the incidence angle between ray and surface
//!   normal, times [`NoiseParams::axial_scale`]. Surfaces seen beyond
//!   [`NoiseParams::max_incidence_deg`] return nothing.
//! - **Lateral**: σ_L = 1.6 px ([`crate::defaults::FANKHAUSER_LATERAL_SIGMA_PX`]) is applied as
//!   an uncertainty of *where* a pixel samples the scene: each pixel casts its ray through
//!   `(u + δu, v + δv)`, δ ~ N(0, σ_L²), and the point lies on that ray. So points stay on the
//!   surfaces (no extra off-surface error, consistent with the angle term of the axial model, which
//!   was measured on inclined planes) while edges and silhouettes, where Fankhauser measured the
//!   lateral noise, jitter by σ_L. Mixed ("flying") pixels at depth edges are not modelled.
//!
//! # Scene
//! The table top (a finite rectangle at `top_z_m`), the three cones with their spheres from the
//! [`MarkerLayout`], and clutter (oriented boxes and vertical cylinders), all in the world frame.
//! Everything is seeded through the caller's RNG; the same seed gives the same cloud.

use nalgebra::{Matrix3, Rotation3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::cloud::PointCloud;
use crate::defaults;
use crate::layout::MarkerLayout;
use handover_core::{Point3, Pose, Vector3};

/// Pinhole depth-camera intrinsics and range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthIntrinsics {
    /// Image width (px). Kinect v2: 512.
    pub width_px: usize,
    /// Image height (px). Kinect v2: 424.
    pub height_px: usize,
    /// Focal length along u (px). Kinect v2: 365.456.
    pub fx_px: f64,
    /// Focal length along v (px). Kinect v2: 365.456.
    pub fy_px: f64,
    /// Principal point u (px). Kinect v2: 254.878.
    pub cx_px: f64,
    /// Principal point v (px). Kinect v2: 205.395.
    pub cy_px: f64,
    /// Shortest returned depth (m). Kinect v2: 0.5.
    pub min_range_m: f64,
    /// Longest returned depth (m). Kinect v2: 4.5.
    pub max_range_m: f64,
}

impl Default for DepthIntrinsics {
    fn default() -> Self {
        Self {
            width_px: defaults::KINECT_V2_DEPTH_WIDTH_PX,
            height_px: defaults::KINECT_V2_DEPTH_HEIGHT_PX,
            fx_px: defaults::KINECT_V2_DEPTH_FX_PX,
            fy_px: defaults::KINECT_V2_DEPTH_FY_PX,
            cx_px: defaults::KINECT_V2_DEPTH_CX_PX,
            cy_px: defaults::KINECT_V2_DEPTH_CY_PX,
            min_range_m: defaults::KINECT_V2_MIN_RANGE_M,
            max_range_m: defaults::KINECT_V2_MAX_RANGE_M,
        }
    }
}

impl DepthIntrinsics {
    /// The ray through pixel `(u, v)` in the sensor frame, scaled so that its z component is 1.
    pub fn ray_in_sensor(&self, u_px: f64, v_px: f64) -> Vector3 {
        Vector3::new(
            -(u_px - self.cx_px) / self.fx_px,
            -(v_px - self.cy_px) / self.fy_px,
            1.0,
        )
    }

    /// The pixel `(u, v)` a sensor-frame point projects to, or `None` behind the camera or
    /// outside the image.
    pub fn project(&self, point_in_sensor: &Point3) -> Option<(f64, f64)> {
        if point_in_sensor.z <= 0.0 {
            return None;
        }
        let u = self.cx_px - self.fx_px * point_in_sensor.x / point_in_sensor.z;
        let v = self.cy_px - self.fy_px * point_in_sensor.y / point_in_sensor.z;
        let inside = u >= -0.5
            && v >= -0.5
            && u < self.width_px as f64 - 0.5
            && v < self.height_px as f64 - 0.5;
        inside.then_some((u, v))
    }
}

/// Depth noise settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseParams {
    /// Multiplier of the Fankhauser axial σ_z (1 = the model, 0 = no axial noise).
    pub axial_scale: f64,
    /// Lateral noise σ_L (px), applied as jitter of each pixel's ray. Fankhauser: 1.6.
    pub lateral_sigma_px: f64,
    /// Surfaces seen at an incidence angle above this (deg) return nothing. Default 85.
    pub max_incidence_deg: f64,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            axial_scale: 1.0,
            lateral_sigma_px: defaults::FANKHAUSER_LATERAL_SIGMA_PX,
            max_incidence_deg: defaults::MAX_INCIDENCE_DEG,
        }
    }
}

impl NoiseParams {
    /// No noise at all (exact ray casting).
    pub fn noiseless() -> Self {
        Self {
            axial_scale: 0.0,
            lateral_sigma_px: 0.0,
            ..Self::default()
        }
    }
}

/// The table top: a horizontal rectangle in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableParams {
    /// Smallest world x of the table top (m).
    pub x_min_m: f64,
    /// Largest world x (m).
    pub x_max_m: f64,
    /// Smallest world y (m).
    pub y_min_m: f64,
    /// Largest world y (m).
    pub y_max_m: f64,
    /// Height of the table top (m); the layout's cones stand on it. Default 0 (world z = 0).
    pub top_z_m: f64,
}

/// A box on (or above) the table, rotated about the world z axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxParams {
    /// Center of the box in the world frame (m).
    #[serde(alias = "centre_m")]
    pub center_m: [f64; 3],
    /// Edge lengths along the box's own x, y, z (m).
    pub size_m: [f64; 3],
    /// Rotation about world z (deg).
    pub yaw_deg: f64,
}

/// A vertical cylinder with a flat top.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderParams {
    /// Center of the bottom face in the world frame (m).
    #[serde(alias = "base_centre_m")]
    pub base_center_m: [f64; 3],
    /// Radius (m).
    pub radius_m: f64,
    /// Height (m).
    pub height_m: f64,
}

/// What is in front of the camera besides the markers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneParams {
    /// The table top.
    pub table: TableParams,
    /// Boxes (clutter or occluders).
    pub boxes: Vec<BoxParams>,
    /// Cylinders (clutter).
    pub cylinders: Vec<CylinderParams>,
    /// Markers (labels 1–3) left out of the scene, sphere and cone, to simulate a missing one.
    #[serde(default)]
    pub hidden_markers: Vec<u8>,
}

impl Default for SceneParams {
    /// A 1.4 m × 1.6 m table with the robot base at the middle of its near edge (world origin),
    /// a box and a mug-like cylinder away from the default jig, and a flat tray.
    fn default() -> Self {
        Self {
            table: TableParams {
                x_min_m: -0.15,
                x_max_m: 1.25,
                y_min_m: -0.80,
                y_max_m: 0.80,
                top_z_m: 0.0,
            },
            boxes: vec![
                BoxParams {
                    center_m: [0.60, 0.45, 0.04],
                    size_m: [0.15, 0.10, 0.08],
                    yaw_deg: 20.0,
                },
                BoxParams {
                    center_m: [0.05, 0.40, 0.01],
                    size_m: [0.30, 0.20, 0.02],
                    yaw_deg: 0.0,
                },
            ],
            cylinders: vec![CylinderParams {
                base_center_m: [0.95, -0.50, 0.0],
                radius_m: 0.04,
                height_m: 0.12,
            }],
            hidden_markers: Vec::new(),
        }
    }
}

/// Everything the renderer needs besides the layout and the sensor pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RenderParams {
    /// Camera intrinsics and range.
    pub intrinsics: DepthIntrinsics,
    /// Noise model settings.
    pub noise: NoiseParams,
    /// Table and clutter.
    pub scene: SceneParams,
    /// Render every `pixel_stride`-th pixel in u and v (1 = the full image; 0 is treated as 1).
    #[serde(default)]
    pub pixel_stride: usize,
}

/// Smallest accepted ray parameter (m), to avoid self-hits at the origin.
const RAY_T_MIN_M: f64 = 1e-6;

#[derive(Debug, Clone, Copy)]
enum Shape {
    Sphere {
        center: Point3,
        radius: f64,
    },
    /// A finite cone: apex, unit axis from apex to base, height, cos² of the half-angle.
    Cone {
        apex: Point3,
        axis: Vector3,
        height: f64,
        cos2: f64,
    },
    Table(TableParams),
    Obb {
        center: Point3,
        half: Vector3,
        world_from_box: Matrix3<f64>,
    },
    Cylinder {
        base: Point3,
        radius: f64,
        height: f64,
    },
}

/// A shape with a bounding sphere for a quick reject.
#[derive(Debug, Clone, Copy)]
struct Prim {
    shape: Shape,
    bound_center: Point3,
    bound_radius: f64,
}

fn ray_misses_bound(o: &Point3, d: &Vector3, c: &Point3, r: f64) -> bool {
    if !r.is_finite() {
        return false;
    }
    let oc = c - o;
    let along = oc.dot(d);
    let perp2 = oc.norm_squared() - along * along;
    perp2 > r * r || (along < 0.0 && oc.norm_squared() > r * r)
}

fn smallest_positive_root(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || a.abs() < 1e-15 {
        return [None, None];
    }
    let s = disc.sqrt();
    let (t0, t1) = ((-b - s) / (2.0 * a), (-b + s) / (2.0 * a));
    let (lo, hi) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
    [
        (lo > RAY_T_MIN_M).then_some(lo),
        (hi > RAY_T_MIN_M).then_some(hi),
    ]
}

impl Shape {
    /// Nearest hit of the ray `o + t d` (`d` unit): `(t, outward unit normal)`.
    fn hit(&self, o: &Point3, d: &Vector3) -> Option<(f64, Vector3)> {
        match *self {
            Shape::Sphere { center, radius } => {
                let oc = o - center;
                let roots = smallest_positive_root(
                    1.0,
                    2.0 * oc.dot(d),
                    oc.norm_squared() - radius * radius,
                );
                let t = roots.into_iter().flatten().next()?;
                Some((t, (o + d * t - center) / radius))
            }
            Shape::Cone {
                apex,
                axis,
                height,
                cos2,
            } => {
                let co = o - apex;
                let da = d.dot(&axis);
                let ca = co.dot(&axis);
                let a = da * da - cos2;
                let b = 2.0 * (da * ca - d.dot(&co) * cos2);
                let c = ca * ca - co.norm_squared() * cos2;
                for t in smallest_positive_root(a, b, c).into_iter().flatten() {
                    let w = o + d * t - apex;
                    let h = w.dot(&axis);
                    if (0.0..=height).contains(&h) {
                        let grad = axis * (2.0 * h) - w * (2.0 * cos2);
                        let n = -grad.try_normalize(1e-12)?;
                        return Some((t, n));
                    }
                }
                None
            }
            Shape::Table(table) => {
                if d.z.abs() < 1e-12 {
                    return None;
                }
                let t = (table.top_z_m - o.z) / d.z;
                if t <= RAY_T_MIN_M {
                    return None;
                }
                let p = o + d * t;
                let inside = p.x >= table.x_min_m
                    && p.x <= table.x_max_m
                    && p.y >= table.y_min_m
                    && p.y <= table.y_max_m;
                inside.then(|| (t, Vector3::z()))
            }
            Shape::Obb {
                center,
                half,
                world_from_box,
            } => {
                let ol = world_from_box.transpose() * (o - center);
                let dl = world_from_box.transpose() * d;
                let (mut t_near, mut t_far) = (f64::NEG_INFINITY, f64::INFINITY);
                let mut near_axis = 0;
                let mut near_sign = 1.0;
                for k in 0..3 {
                    if dl[k].abs() < 1e-15 {
                        if ol[k].abs() > half[k] {
                            return None;
                        }
                        continue;
                    }
                    let t1 = (-half[k] - ol[k]) / dl[k];
                    let t2 = (half[k] - ol[k]) / dl[k];
                    let (lo, hi, sign) = if t1 < t2 {
                        (t1, t2, -1.0)
                    } else {
                        (t2, t1, 1.0)
                    };
                    if lo > t_near {
                        t_near = lo;
                        near_axis = k;
                        near_sign = sign;
                    }
                    t_far = t_far.min(hi);
                }
                if t_near > t_far || t_near <= RAY_T_MIN_M {
                    return None;
                }
                let mut nl = Vector3::zeros();
                nl[near_axis] = near_sign;
                Some((t_near, world_from_box * nl))
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            } => {
                let mut best: Option<(f64, Vector3)> = None;
                let ox = o.x - base.x;
                let oy = o.y - base.y;
                let a = d.x * d.x + d.y * d.y;
                let b = 2.0 * (ox * d.x + oy * d.y);
                let c = ox * ox + oy * oy - radius * radius;
                for t in smallest_positive_root(a, b, c).into_iter().flatten() {
                    let z = o.z + t * d.z - base.z;
                    if (0.0..=height).contains(&z) {
                        let n = Vector3::new(ox + t * d.x, oy + t * d.y, 0.0) / radius;
                        best = Some((t, n));
                        break;
                    }
                }
                if d.z.abs() > 1e-12 {
                    let t = (base.z + height - o.z) / d.z;
                    let p = o + d * t;
                    let inside = (p.x - base.x).powi(2) + (p.y - base.y).powi(2) <= radius * radius;
                    if t > RAY_T_MIN_M && inside && best.is_none_or(|(tb, _)| t < tb) {
                        best = Some((t, Vector3::z()));
                    }
                }
                best
            }
        }
    }
}

fn build_scene(layout: &MarkerLayout, scene: &SceneParams) -> Vec<Prim> {
    let mut prims = Vec::new();
    prims.push(Prim {
        shape: Shape::Table(scene.table),
        bound_center: Point3::origin(),
        bound_radius: f64::INFINITY,
    });
    let world_from_marker_frame = layout.world_from_marker_frame();
    let down = world_from_marker_frame.rotation * -Vector3::z();
    let r = layout.marker_radius_m;
    let cone = layout.cone;
    for (k, center) in layout.centers_in_world().into_iter().enumerate() {
        let label = u8::try_from(k + 1).unwrap_or(u8::MAX);
        if scene.hidden_markers.contains(&label) {
            continue;
        }
        prims.push(Prim {
            shape: Shape::Sphere { center, radius: r },
            bound_center: center,
            bound_radius: r,
        });
        let half_angle_tan = cone.base_radius_m / cone.height_m;
        let cos2 = 1.0 / (1.0 + half_angle_tan * half_angle_tan);
        prims.push(Prim {
            shape: Shape::Cone {
                apex: center,
                axis: down,
                height: cone.height_m,
                cos2,
            },
            bound_center: center + down * (0.5 * cone.height_m),
            bound_radius: 0.5 * cone.height_m + cone.base_radius_m,
        });
    }
    for b in &scene.boxes {
        let half = Vector3::from(b.size_m) * 0.5;
        let center = Point3::from(b.center_m);
        prims.push(Prim {
            shape: Shape::Obb {
                center,
                half,
                world_from_box: *Rotation3::from_axis_angle(
                    &Vector3::z_axis(),
                    b.yaw_deg.to_radians(),
                )
                .matrix(),
            },
            bound_center: center,
            bound_radius: half.norm(),
        });
    }
    for c in &scene.cylinders {
        let base = Point3::from(c.base_center_m);
        prims.push(Prim {
            shape: Shape::Cylinder {
                base,
                radius: c.radius_m,
                height: c.height_m,
            },
            bound_center: base + Vector3::z() * (0.5 * c.height_m),
            bound_radius: (c.radius_m.powi(2) + 0.25 * c.height_m.powi(2)).sqrt(),
        });
    }
    prims
}

/// Renders one noisy depth frame of the calibration scene seen from `world_from_sensor` and
/// returns the measured points in the sensor frame (Kinect camera space, see the module docs).
///
/// Pixels whose ray hits nothing, falls outside the depth range, or meets a surface beyond the
/// maximum incidence angle produce no point. Deterministic for a given RNG state.
///
/// # Examples
/// ```
/// use handover_calib::{look_at, render_marker_cloud, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// use rand::SeedableRng;
/// let layout = MarkerLayout::default();
/// let world_from_sensor = look_at(&Point3::new(-0.8, 0.3, 1.2), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let params = RenderParams { pixel_stride: 4, ..RenderParams::default() };
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let cloud = render_marker_cloud(&layout, &world_from_sensor, &params, &mut rng);
/// assert!(cloud.len() > 1000);
/// ```
pub fn render_marker_cloud<R: Rng + ?Sized>(
    layout: &MarkerLayout,
    world_from_sensor: &Pose,
    params: &RenderParams,
    rng: &mut R,
) -> PointCloud {
    let prims = build_scene(layout, &params.scene);
    let intr = &params.intrinsics;
    let noise = &params.noise;
    let stride = params.pixel_stride.max(1);
    let origin = Point3::from(world_from_sensor.translation.vector);
    let rot = world_from_sensor.rotation.to_rotation_matrix();
    let cos_max = noise.max_incidence_deg.to_radians().cos();
    let mut points = Vec::with_capacity(intr.width_px * intr.height_px / (stride * stride));
    for v in (0..intr.height_px).step_by(stride) {
        for u in (0..intr.width_px).step_by(stride) {
            let (mut uu, mut vv) = (u as f64, v as f64);
            if noise.lateral_sigma_px > 0.0 {
                let du: f64 = rng.sample(StandardNormal);
                let dv: f64 = rng.sample(StandardNormal);
                uu += noise.lateral_sigma_px * du;
                vv += noise.lateral_sigma_px * dv;
            }
            let ray = intr.ray_in_sensor(uu, vv);
            let ray_norm = ray.norm();
            let dir = rot * (ray / ray_norm);
            let mut best: Option<(f64, Vector3)> = None;
            for p in &prims {
                if ray_misses_bound(&origin, &dir, &p.bound_center, p.bound_radius) {
                    continue;
                }
                if let Some((t, n)) = p.shape.hit(&origin, &dir)
                    && best.is_none_or(|(tb, _)| t < tb)
                {
                    best = Some((t, n));
                }
            }
            let Some((t, normal)) = best else { continue };
            let depth = t / ray_norm;
            if depth < intr.min_range_m || depth > intr.max_range_m {
                continue;
            }
            let cos_inc = normal.dot(&dir).abs().min(1.0);
            if cos_inc < cos_max {
                continue;
            }
            let mut z = depth;
            if noise.axial_scale > 0.0 {
                let sigma =
                    noise.axial_scale * defaults::fankhauser_axial_sigma_m(depth, cos_inc.acos());
                let n: f64 = rng.sample(StandardNormal);
                z += sigma * n;
            }
            points.push(Point3::from(ray * z));
        }
    }
    PointCloud::new(points)
}

/// Renders `frames` independent noisy frames of a static scene with a ChaCha8 generator seeded
/// by `seed` on stream `stream` (use one stream per sensor so that sensors never share noise).
///
/// # Examples
/// ```
/// use handover_calib::{look_at, render_frames, MarkerLayout, RenderParams};
/// use handover_core::{Point3, Vector3};
/// let pose = look_at(&Point3::new(-0.8, 0.3, 1.2), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap();
/// let params = RenderParams { pixel_stride: 8, ..RenderParams::default() };
/// let a = render_frames(&MarkerLayout::default(), &pose, &params, 2, 7, 0);
/// assert_eq!(a.len(), 2);
/// assert_ne!(a[0], a[1]);
/// assert_eq!(a, render_frames(&MarkerLayout::default(), &pose, &params, 2, 7, 0));
/// ```
pub fn render_frames(
    layout: &MarkerLayout,
    world_from_sensor: &Pose,
    params: &RenderParams,
    frames: usize,
    seed: u64,
    stream: u64,
) -> Vec<PointCloud> {
    render_frames_iter(layout, world_from_sensor, params, frames, seed, stream).collect()
}

/// The frames of [`render_frames`] one at a time, made as they are asked for, so that a caller
/// writing each to disk holds one frame in memory however many it renders. The same `seed`
/// and `stream` give the same clouds as [`render_frames`].
pub fn render_frames_iter<'a>(
    layout: &'a MarkerLayout,
    world_from_sensor: &'a Pose,
    params: &'a RenderParams,
    frames: usize,
    seed: u64,
    stream: u64,
) -> impl Iterator<Item = PointCloud> + 'a {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    (0..frames).map(move |_| render_marker_cloud(layout, world_from_sensor, params, &mut rng))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;

    /// Clutter written with the earlier British key spellings still reads.
    #[test]
    fn british_spelled_clutter_keys_still_parse() {
        let b: BoxParams = toml::from_str(
            "centre_m = [0.6, 0.45, 0.04]\nsize_m = [0.1, 0.1, 0.08]\nyaw_deg = 0.0",
        )
        .unwrap();
        assert_eq!(b.center_m, [0.6, 0.45, 0.04]);
        let c: CylinderParams =
            toml::from_str("base_centre_m = [0.95, -0.5, 0.0]\nradius_m = 0.04\nheight_m = 0.12")
                .unwrap();
        assert_eq!(c.base_center_m, [0.95, -0.5, 0.0]);
    }

    fn sensor() -> Pose {
        crate::geometry::look_at(
            &Point3::new(-1.0, 0.5, 1.3),
            &Point3::new(0.45, -0.1, 0.1),
            &Vector3::z(),
        )
        .unwrap()
    }

    #[test]
    fn projection_inverts_the_ray() {
        let intr = DepthIntrinsics::default();
        let p = Point3::from(intr.ray_in_sensor(100.0, 300.0) * 2.0);
        let (u, v) = intr.project(&p).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && (v - 300.0).abs() < 1e-9);
        // x left: a point to the camera's left (x > 0) appears left of the center (u < cx).
        assert!(intr.project(&Point3::new(0.2, 0.0, 2.0)).unwrap().0 < intr.cx_px);
        // y up: a point above the axis appears in the upper half (v < cy).
        assert!(intr.project(&Point3::new(0.0, 0.2, 2.0)).unwrap().1 < intr.cy_px);
    }

    #[test]
    fn noiseless_points_lie_on_the_scene_surfaces() {
        let layout = MarkerLayout::default();
        let params = RenderParams {
            noise: NoiseParams::noiseless(),
            pixel_stride: 2,
            ..RenderParams::default()
        };
        let world_from_sensor = sensor();
        let cloud = render_marker_cloud(
            &layout,
            &world_from_sensor,
            &params,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let centers = layout.centers_in_world();
        let mut on_spheres = [0usize; 3];
        for p in &cloud.points_in_sensor {
            let w = world_from_sensor * p;
            for (k, c) in centers.iter().enumerate() {
                let d = (w - c).norm();
                if d < 0.02 && w.z > c.z - 0.002 {
                    assert!((d - layout.marker_radius_m).abs() < 1e-6, "{d}");
                    on_spheres[k] += 1;
                }
            }
            assert!(w.z > -1e-6, "nothing below the table top: {w}");
        }
        assert!(on_spheres.iter().all(|&n| n >= 2), "{on_spheres:?}");
    }

    #[test]
    fn rendering_is_deterministic_and_hidden_markers_vanish() {
        let layout = MarkerLayout::default();
        let mut params = RenderParams {
            pixel_stride: 3,
            ..RenderParams::default()
        };
        let a = render_marker_cloud(
            &layout,
            &sensor(),
            &params,
            &mut ChaCha8Rng::seed_from_u64(5),
        );
        let b = render_marker_cloud(
            &layout,
            &sensor(),
            &params,
            &mut ChaCha8Rng::seed_from_u64(5),
        );
        assert_eq!(a, b);
        params.scene.hidden_markers = vec![2];
        params.noise = NoiseParams::noiseless();
        let c = render_marker_cloud(
            &layout,
            &sensor(),
            &params,
            &mut ChaCha8Rng::seed_from_u64(5),
        );
        let marker2 = layout.centers_in_world()[1];
        let near = c
            .points_in_sensor
            .iter()
            .filter(|p| ((sensor() * *p) - marker2).norm() < 0.015)
            .count();
        assert_eq!(near, 0);
    }
}
