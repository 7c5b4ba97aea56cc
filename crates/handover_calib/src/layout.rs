//! The marker layout (the physical calibration jig) and its TOML file.
//!
//! # Convention (the frame F_M of the jig)
//! The three sphere centers `P1, P2, P3` define the jig frame F_M: origin at `P1`, `x` towards
//! `P2`, `z = normalise(x × (P3 − P1))`, `y = z × x`. In F_M the centers are
//!
//! ```text
//! P1 = (0, 0, 0),  P2 = (d12, 0, 0),  P3 = (x3, y3, 0)
//! x3 = (d12² + d13² − d23²) / (2 d12),  y3 = +sqrt(d13² − x3²)
//! ```
//!
//! `y3 > 0` means that 1 → 2 → 3 runs counter-clockwise seen from +z, so z is up exactly when the
//! jig is laid out counter-clockwise seen from above. A layout file with two markers swapped
//! describes the mirror image; calibration detects this (the jig normal then points away from
//! the sensor) and refuses with [`CalibError::MirroredLayout`].
//!
//! The pose of F_M in the world frame (F_R, the robot base: z up, table top at z = 0) is
//! `world_from_marker_frame`; the paper's "robot base coincident with F_R" is the identity.
//! The embedded default ([`default_layout_toml`]) puts the jig on the table in front of the robot.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::CalibError;
use crate::pose_toml::PoseToml;
use handover_core::{Point3, Pose};

/// Smallest accepted difference between any two side lengths (m): identification by distances
/// needs a clearly scalene triangle: per-frame center errors are a few millimetres and a frame's
/// triangle is accepted with side errors up to 20 mm (`CalibParams::max_side_error_m`), so two
/// sides must differ by at least twice that.
pub const MIN_SIDE_DIFFERENCE_M: f64 = 0.040;
/// Smallest accepted distance of `P3` from the line `P1 P2` (m): a flat triangle gives a poorly
/// conditioned rotation about that line.
pub const MIN_TRIANGLE_HEIGHT_M: f64 = 0.10;

/// The embedded default layout (TOML text); see the module docs for the convention.
///
/// # Examples
/// ```
/// let layout = handover_calib::MarkerLayout::from_toml_str(handover_calib::default_layout_toml()).unwrap();
/// assert_eq!(layout, handover_calib::MarkerLayout::default());
/// ```
pub fn default_layout_toml() -> &'static str {
    include_str!("default_layout.toml")
}

/// Center-to-center distances of the three markers (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerDistances {
    /// ‖P2 − P1‖ (m). Default jig: 0.80.
    pub d12_m: f64,
    /// ‖P3 − P1‖ (m). Default jig: 0.64.
    pub d13_m: f64,
    /// ‖P3 − P2‖ (m). Default jig: 0.72.
    pub d23_m: f64,
}

impl MarkerDistances {
    /// The distances in the order (d12, d13, d23), the order used by all side-error arrays.
    pub fn as_array(&self) -> [f64; 3] {
        [self.d12_m, self.d13_m, self.d23_m]
    }
}

/// The narrow cones carrying the spheres (only the renderer uses them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeGeometry {
    /// Distance from the table (cone base) to the sphere center (cone apex), m. Typical: 0.10.
    pub height_m: f64,
    /// Cone radius at the table (m). Typical: 0.010.
    pub base_radius_m: f64,
}

/// The calibration jig: three spheres on cones, a scalene triangle of known side lengths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerLayout {
    /// Radius of each sphere (m). Paper: 0.010.
    pub marker_radius_m: f64,
    /// Center-to-center distances (m).
    pub distances: MarkerDistances,
    /// Cone geometry (renderer only).
    pub cone: ConeGeometry,
    /// Pose of the jig frame F_M in the world frame F_R (robot base).
    pub world_from_marker_frame: PoseToml,
}

impl Default for MarkerLayout {
    /// The same values as [`default_layout_toml`] (a test checks that they agree).
    fn default() -> Self {
        Self {
            marker_radius_m: crate::defaults::MARKER_RADIUS_M,
            distances: MarkerDistances {
                d12_m: 0.80,
                d13_m: 0.64,
                d23_m: 0.72,
            },
            cone: ConeGeometry {
                height_m: 0.10,
                base_radius_m: 0.010,
            },
            world_from_marker_frame: PoseToml {
                translation_m: [0.22, -0.36, 0.10],
                roll_pitch_yaw_deg: Some([0.0, 0.0, 0.0]),
                ..PoseToml::default()
            },
        }
    }
}

impl MarkerLayout {
    /// Parses and validates a layout from TOML text.
    ///
    /// # Errors
    /// [`CalibError::Toml`] for syntax or unknown keys, [`CalibError::InvalidConfig`] for values.
    pub fn from_toml_str(text: &str) -> Result<Self, CalibError> {
        Self::parse(text, Path::new("<string>"))
    }

    /// Reads and validates a layout file.
    ///
    /// # Errors
    /// [`CalibError::Io`], [`CalibError::Toml`] or [`CalibError::InvalidConfig`].
    pub fn from_path(path: &Path) -> Result<Self, CalibError> {
        let text = std::fs::read_to_string(path).map_err(|source| CalibError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    fn parse(text: &str, path: &Path) -> Result<Self, CalibError> {
        let layout: Self = toml::from_str(text).map_err(|e| CalibError::Toml {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        layout.validate().map_err(|e| match e {
            CalibError::InvalidConfig { what, reason } if path != Path::new("<string>") => {
                CalibError::InvalidConfig {
                    what: format!("{what} {}", path.display()),
                    reason,
                }
            }
            other => other,
        })?;
        Ok(layout)
    }

    /// Checks ranges: positive finite lengths, a triangle that exists, is scalene by at least
    /// [`MIN_SIDE_DIFFERENCE_M`] and not flatter than [`MIN_TRIANGLE_HEIGHT_M`], a cone taller
    /// than the sphere, and a valid pose.
    ///
    /// # Errors
    /// [`CalibError::InvalidConfig`] naming the offending value.
    pub fn validate(&self) -> Result<(), CalibError> {
        let bad = |reason: String| CalibError::InvalidConfig {
            what: "marker layout".to_owned(),
            reason,
        };
        // Every number finite and inside its range (`handover_core::bounds`, keys under
        // `markers.`), named as in the layout file.
        handover_core::bounds::check_all(self, "markers", "").map_err(|e| bad(e.to_string()))?;
        let r = self.marker_radius_m;
        if !(r.is_finite() && r > 0.0 && r <= 0.1) {
            return Err(bad(format!("marker_radius_m = {r} must be in (0, 0.1] m")));
        }
        let [d12, d13, d23] = self.distances.as_array();
        for (name, d) in [("d12_m", d12), ("d13_m", d13), ("d23_m", d23)] {
            if !(d.is_finite() && d > 4.0 * r && d < 5.0) {
                return Err(bad(format!(
                    "distances.{name} = {d} must be finite, more than 4 radii and under 5 m"
                )));
            }
        }
        let pairs = [
            ("d12_m", d12, "d13_m", d13),
            ("d12_m", d12, "d23_m", d23),
            ("d13_m", d13, "d23_m", d23),
        ];
        for (na, a, nb, b) in pairs {
            if (a - b).abs() < MIN_SIDE_DIFFERENCE_M {
                return Err(bad(format!(
                    "distances.{na} = {a} and distances.{nb} = {b} differ by less than {MIN_SIDE_DIFFERENCE_M} m: \
                     the triangle must be clearly scalene to identify the markers"
                )));
            }
        }
        let x3 = (d12 * d12 + d13 * d13 - d23 * d23) / (2.0 * d12);
        let h2 = d13 * d13 - x3 * x3;
        if h2 < MIN_TRIANGLE_HEIGHT_M * MIN_TRIANGLE_HEIGHT_M {
            return Err(bad(format!(
                "distances: they give no triangle or a too flat one (height of marker 3 over side 1-2 \
                 {:.4} m, at least {MIN_TRIANGLE_HEIGHT_M} m)",
                h2.max(0.0).sqrt()
            )));
        }
        let c = self.cone;
        if !(c.height_m.is_finite() && c.height_m > r && c.height_m < 2.0) {
            return Err(bad(format!(
                "cone.height_m = {} must exceed the marker radius and be under 2 m",
                c.height_m
            )));
        }
        if !(c.base_radius_m.is_finite() && c.base_radius_m > 0.0 && c.base_radius_m < c.height_m) {
            return Err(bad(format!(
                "cone.base_radius_m = {} must be positive and below the cone height",
                c.base_radius_m
            )));
        }
        self.world_from_marker_frame
            .to_pose()
            .map_err(|e| bad(format!("world_from_marker_frame: {e}")))?;
        Ok(())
    }

    /// The sphere centers in the jig frame F_M (see the module docs), index 0 = marker 1.
    pub fn centers_in_marker_frame(&self) -> [Point3; 3] {
        let [d12, d13, d23] = self.distances.as_array();
        let x3 = (d12 * d12 + d13 * d13 - d23 * d23) / (2.0 * d12);
        let y3 = (d13 * d13 - x3 * x3).max(0.0).sqrt();
        [
            Point3::origin(),
            Point3::new(d12, 0.0, 0.0),
            Point3::new(x3, y3, 0.0),
        ]
    }

    /// `world_from_marker_frame` as a pose (identity if the table is invalid; call
    /// [`MarkerLayout::validate`] first, as the constructors do).
    pub fn world_from_marker_frame(&self) -> Pose {
        self.world_from_marker_frame
            .to_pose()
            .unwrap_or_else(|_| Pose::identity())
    }

    /// The sphere centers in the world frame, index 0 = marker 1.
    pub fn centers_in_world(&self) -> [Point3; 3] {
        let world_from_marker_frame = self.world_from_marker_frame();
        self.centers_in_marker_frame()
            .map(|p| world_from_marker_frame * p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_toml_matches_default_and_geometry() {
        let parsed = MarkerLayout::from_toml_str(default_layout_toml()).unwrap();
        assert_eq!(parsed, MarkerLayout::default());
        let c = parsed.centers_in_marker_frame();
        let d = parsed.distances;
        assert!(((c[1] - c[0]).norm() - d.d12_m).abs() < 1e-12);
        assert!(((c[2] - c[0]).norm() - d.d13_m).abs() < 1e-12);
        assert!(((c[2] - c[1]).norm() - d.d23_m).abs() < 1e-12);
        assert!(c[2].y > 0.0, "counter-clockwise convention");
        // On the default table (x −0.15…1.25 m, y ±0.8 m) in front of the robot base, at least
        // 0.1 m from its edges, 0.10 m above the top, and at least 0.15 m from the clutter of
        // the default scene (box at (0.60, 0.45), tray at (0.05, 0.40), mug at (0.95, −0.50)).
        for p in parsed.centers_in_world() {
            assert!(p.x > 0.2 && p.x < 1.15 && p.y.abs() < 0.7, "{p}");
            assert!((p.z - 0.10).abs() < 1e-12);
            for clutter in [[0.60, 0.45], [0.05, 0.40], [0.95, -0.50]] {
                let d = ((p.x - clutter[0]).powi(2) + (p.y - clutter[1]).powi(2)).sqrt();
                assert!(d > 0.15, "{p} is {d:.3} m from clutter at {clutter:?}");
            }
        }
        // Sides of 0.64–0.80 m: the rotation error falls roughly as 1/side (see the file).
        let [d12, d13, d23] = d.as_array();
        assert!(d12.min(d13).min(d23) >= 0.6);
    }

    #[test]
    fn refuses_bad_layouts() {
        let with = |edit: &dyn Fn(&mut MarkerLayout)| {
            let mut l = MarkerLayout::default();
            edit(&mut l);
            l.validate()
        };
        assert!(with(&|l| l.distances.d13_m = 0.77).is_err()); // not scalene enough
        assert!(with(&|l| l.distances.d23_m = 1.5).is_err()); // no triangle
        assert!(with(&|l| l.marker_radius_m = -0.01).is_err());
        assert!(with(&|l| l.cone.height_m = f64::NAN).is_err());
        let unknown = format!("{}\nextra_key = 1\n", default_layout_toml());
        assert!(matches!(
            MarkerLayout::from_toml_str(&unknown),
            Err(CalibError::Toml { .. })
        ));
    }
}
