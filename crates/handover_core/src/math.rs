//! Math aliases used across the workspace (all `f64`, all SI).

/// A rigid transform, named `target_from_source` wherever it is stored.
pub type Pose = nalgebra::Isometry3<f64>;
/// A position (translation applies).
pub type Point3 = nalgebra::Point3<f64>;
/// A displacement, velocity or axis (translation does not apply).
pub type Vector3 = nalgebra::Vector3<f64>;
/// A rotation as a unit quaternion.
pub type UnitQuaternion = nalgebra::UnitQuaternion<f64>;

/// A spatial velocity: linear velocity of a point (m/s) and angular velocity (rad/s),
/// both expressed in the axes named by the variable (`tool_twist_in_world`).
///
/// Where a 6-vector is unavoidable the order is `[linear; angular]` (Pinocchio's order).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear: Vector3,
    /// Angular velocity (rad/s).
    pub angular: Vector3,
}

impl Twist {
    /// The twist as a 6-vector `[linear; angular]`.
    pub fn to_vector6(&self) -> nalgebra::Vector6<f64> {
        nalgebra::Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// Builds a twist from a 6-vector `[linear; angular]`.
    pub fn from_vector6(v: &nalgebra::Vector6<f64>) -> Self {
        Self {
            linear: Vector3::new(v[0], v[1], v[2]),
            angular: Vector3::new(v[3], v[4], v[5]),
        }
    }
}
