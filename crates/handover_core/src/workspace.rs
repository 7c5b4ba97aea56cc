//! The collaborative workspace, in one validated shape: the robot's operational sphere V_OS,
//! the meeting spheres V_MP, the hand stop distance R_H and the table (Melchiorre et al.
//! 2018, §3 and Table 2), plus the body [`Side`] that reaches.
//!
//! The scenario owns one [`Workspace`], validates it once ([`Workspace::validate`]) and hands
//! it to the controller (gating and stop distance), the human motion (placement at a meeting
//! point) and the report (drawing). Nothing else defines these volumes.
//!
//! All positions are metres in the world frame F_R (origin at the robot base on the table
//! top, z up).

use serde::{Deserialize, Serialize};

use crate::body::BodyJoint;
use crate::math::Point3;

/// A body side of the person (their own left or right).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The person's left.
    Left,
    /// The person's right.
    Right,
}

impl Side {
    /// The hand joint of this side.
    pub fn hand(self) -> BodyJoint {
        match self {
            Side::Left => BodyJoint::HandLeft,
            Side::Right => BodyJoint::HandRight,
        }
    }

    /// The wrist joint of this side.
    pub fn wrist(self) -> BodyJoint {
        match self {
            Side::Left => BodyJoint::WristLeft,
            Side::Right => BodyJoint::WristRight,
        }
    }

    /// The shoulder joint of this side.
    pub fn shoulder(self) -> BodyJoint {
        match self {
            Side::Left => BodyJoint::ShoulderLeft,
            Side::Right => BodyJoint::ShoulderRight,
        }
    }

    /// +1 for the right, −1 for the left: the sign of this side's y in the world frame of a
    /// person standing on +x facing the robot.
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }
}

/// A sphere in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Center (m), world frame.
    pub center_m: Point3,
    /// Radius (m), > 0.
    pub radius_m: f64,
}

impl Sphere {
    /// A sphere from its center (m) and radius (m).
    pub fn new(center_m: [f64; 3], radius_m: f64) -> Self {
        Self {
            center_m: Point3::from(center_m),
            radius_m,
        }
    }

    /// True if `p` lies inside or on the sphere: `|p − c| ≤ r`.
    pub fn contains(&self, p: &Point3) -> bool {
        (p - self.center_m).norm_squared() <= self.radius_m * self.radius_m
    }
}

/// The work table: a horizontal slab whose top face the robot base stands on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Center of the top face (m), world frame.
    pub top_center_m: Point3,
    /// Size of the top along world x and y (m), each > 0.
    pub size_m: [f64; 2],
    /// Thickness (m), > 0: the slab spans `top − thickness_m ≤ z ≤ top`.
    pub thickness_m: f64,
}

impl Table {
    /// The slab as an axis-aligned box: (smallest corner, largest corner), m.
    pub fn bounds_m(&self) -> ([f64; 3], [f64; 3]) {
        let (c, s) = (self.top_center_m, self.size_m);
        (
            [c.x - s[0] / 2.0, c.y - s[1] / 2.0, c.z - self.thickness_m],
            [c.x + s[0] / 2.0, c.y + s[1] / 2.0, c.z],
        )
    }
}

/// An invalid workspace value; `field` is the dotted key below `[workspace]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("workspace.{field} = {value}: must be {requirement}")]
pub struct WorkspaceError {
    /// The key, e.g. `meeting_spheres[2].radius_m`.
    pub field: String,
    /// The offending value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

/// The collaborative workspace (paper Table 2, Fig. 2). `Default` is the paper's sizes with
/// this project's placement of the volumes (see each field).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Workspace {
    /// V_OS: the robot follows the hand only while the hand is inside it. Default center
    /// (0, 0, 0.36) m = joint J2 (the shoulder), radius R_OS = 0.82 m: the paper gives only
    /// the radius, and 0.82 m = 0.42 + 0.40 m is the J2-to-wrist reach of the iiwa 14.
    pub operational_sphere: Sphere,
    /// V_MP: the meeting spheres, in test order. Default [`DEFAULT_MEETING_POINTS_M`] with
    /// R_MP = 0.2 m (Table 2). The paper gives no coordinates.
    pub meeting_spheres: Vec<Sphere>,
    /// R_H (m), ≥ 0: the tool stops this far from the hand. Table 2: 0.1.
    pub hand_stop_distance_m: f64,
    /// The table the robot stands on (drawn in the figures); the person stands behind its
    /// +x edge. Default top center (0.375, 0, 0) m, 1.05 × 1.6 m, 0.04 m thick: x from
    /// −0.15 m (behind the robot base) to the edge at 0.90 m, 0.30 m beyond the meeting
    /// points, so that a standing person can reach them across it.
    pub table: Table,
}

/// The default meeting points (m), world frame, in test order: x = 0.60 m toward the person,
/// y = ±0.22 m; z above the table top 0.60 m (right) and 0.58 m (left) at "shoulder" level
/// (1.43–1.45 m above the floor) and 0.30 m at "waist" level (1.15 m above the floor):
/// right shoulder, right waist, left shoulder, left waist. The heights are those at which
/// the recorded reaches of the default scenario end when their people stand on the floor at
/// their own stature (`handover_sim::stand_person`). All lie 0.64–0.68 m from the default
/// V_OS center; the 0.2 m spheres of one side overlap by 0.10–0.12 m (a hand in the overlap
/// is in the meeting zone either way).
pub const DEFAULT_MEETING_POINTS_M: [[f64; 3]; 4] = [
    [0.60, 0.22, 0.60],
    [0.60, 0.22, 0.30],
    [0.60, -0.22, 0.58],
    [0.60, -0.22, 0.30],
];

/// R_MP (m), the paper's Table 2.
pub const DEFAULT_MEETING_SPHERE_RADIUS_M: f64 = 0.2;

impl Default for Workspace {
    fn default() -> Self {
        Self {
            operational_sphere: Sphere::new([0.0, 0.0, 0.36], 0.82),
            meeting_spheres: DEFAULT_MEETING_POINTS_M
                .iter()
                .map(|c| Sphere::new(*c, DEFAULT_MEETING_SPHERE_RADIUS_M))
                .collect(),
            hand_stop_distance_m: 0.1,
            table: Table {
                top_center_m: Point3::new(0.375, 0.0, 0.0),
                size_m: [1.05, 1.6],
                thickness_m: 0.04,
            },
        }
    }
}

fn require(
    field: impl FnOnce() -> String,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), WorkspaceError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(WorkspaceError {
            field: field(),
            value,
            requirement,
        })
    }
}

fn check_point(name: &str, p: &Point3) -> Result<(), WorkspaceError> {
    for (i, v) in p.iter().enumerate() {
        require(|| format!("{name}[{i}]"), *v, true, "finite")?;
    }
    Ok(())
}

fn check_sphere(name: &str, s: &Sphere) -> Result<(), WorkspaceError> {
    check_point(&format!("{name}.center_m"), &s.center_m)?;
    require(
        || format!("{name}.radius_m"),
        s.radius_m,
        s.radius_m > 0.0,
        "finite and > 0",
    )
}

impl Workspace {
    /// Checks every value: finite positions, positive radii, R_H ≥ 0, at least one meeting
    /// sphere, a table of positive size.
    ///
    /// # Errors
    /// [`WorkspaceError`] naming the key below `[workspace]` and the value.
    pub fn validate(&self) -> Result<(), WorkspaceError> {
        check_sphere("operational_sphere", &self.operational_sphere)?;
        if self.meeting_spheres.is_empty() {
            return Err(WorkspaceError {
                field: "meeting_spheres".into(),
                value: 0.0,
                requirement: "at least one sphere",
            });
        }
        for (k, s) in self.meeting_spheres.iter().enumerate() {
            check_sphere(&format!("meeting_spheres[{k}]"), s)?;
        }
        require(
            || "hand_stop_distance_m".into(),
            self.hand_stop_distance_m,
            self.hand_stop_distance_m >= 0.0,
            "finite and >= 0",
        )?;
        check_point("table.top_center_m", &self.table.top_center_m)?;
        for (i, v) in self.table.size_m.iter().enumerate() {
            require(
                || format!("table.size_m[{i}]"),
                *v,
                *v > 0.0,
                "finite and > 0",
            )?;
        }
        require(
            || "table.thickness_m".into(),
            self.table.thickness_m,
            self.table.thickness_m > 0.0,
            "finite and > 0",
        )
    }

    /// The index of the first meeting sphere containing both `a` and `b`, if any (the
    /// paper's "hand and tool inside the same V_MP", Table 1 line 5).
    pub fn shared_meeting_sphere(&self, a: &Point3, b: &Point3) -> Option<usize> {
        self.meeting_spheres
            .iter()
            .position(|s| s.contains(a) && s.contains(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_the_papers_sizes() {
        let w = Workspace::default();
        w.validate().unwrap();
        assert_eq!(w.operational_sphere.radius_m, 0.82);
        assert_eq!(w.hand_stop_distance_m, 0.1);
        assert_eq!(w.meeting_spheres.len(), 4);
        for (i, s) in w.meeting_spheres.iter().enumerate() {
            assert_eq!(s.radius_m, 0.2);
            assert!(w.operational_sphere.contains(&s.center_m));
            // Distinct points, at least 0.25 m apart (one side's spheres overlap by ≤ 0.12 m).
            for t in &w.meeting_spheres[i + 1..] {
                assert!((s.center_m - t.center_m).norm() >= 0.25 - 1e-12);
            }
        }
    }

    #[test]
    fn toml_round_trip_and_errors_name_the_key() {
        let w = Workspace::default();
        let text = toml::to_string(&w).unwrap();
        let back: Workspace = toml::from_str(&text).unwrap();
        assert_eq!(back, w);
        assert!(toml::from_str::<Workspace>("radius = 1").is_err());
        let mut bad = w.clone();
        bad.meeting_spheres[2].radius_m = -0.1;
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "workspace.meeting_spheres[2].radius_m = -0.1: must be finite and > 0"
        );
        let mut bad = w.clone();
        bad.table.top_center_m.y = f64::NAN;
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("workspace.table.top_center_m[1] = NaN")
        );
        let mut bad = w;
        bad.meeting_spheres.clear();
        assert!(bad.validate().is_err());
    }

    #[test]
    fn containment_and_shared_sphere() {
        let w = Workspace::default();
        let c = w.meeting_spheres[1].center_m;
        let inside = c + crate::Vector3::new(0.0, 0.0, -0.199);
        let outside = c + crate::Vector3::new(0.0, 0.0, -0.201);
        assert_eq!(w.shared_meeting_sphere(&c, &inside), Some(1));
        assert_eq!(w.shared_meeting_sphere(&c, &outside), None);
        let (lo, hi) = w.table.bounds_m();
        for (got, want) in lo
            .iter()
            .chain(&hi)
            .zip([-0.15, -0.8, -0.04, 0.90, 0.8, 0.0])
        {
            assert!((got - want).abs() < 1e-12, "{lo:?} {hi:?}");
        }
        assert_eq!(Side::Right.sign(), 1.0);
        assert_eq!(Side::Left.hand(), BodyJoint::HandLeft);
    }
}
