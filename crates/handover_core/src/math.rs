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

/// `world_from_sensor` of a depth camera at `eye_in_world` looking at `target_in_world`, with the
/// Kinect camera-space axes (x left, y up, z forward) and the image "up" as close to `up_in_world`
/// as possible. Returns `None` if the eye and target coincide or the view is parallel to `up`.
///
/// ```text
/// z = normalise(target − eye),  x = normalise(up × z),  y = z × x,  R = [x y z]
/// ```
///
/// # Examples
/// ```
/// use handover_core::math::look_at;
/// use handover_core::{Point3, Vector3};
/// let world_from_sensor = look_at(&Point3::new(0.0, 0.0, 1.0), &Point3::new(2.0, 0.0, 1.0), &Vector3::z()).unwrap();
/// let ahead = world_from_sensor * Point3::new(0.0, 0.0, 1.0); // 1 m along the optical axis
/// assert!((ahead - Point3::new(1.0, 0.0, 1.0)).norm() < 1e-12);
/// ```
pub fn look_at(
    eye_in_world: &Point3,
    target_in_world: &Point3,
    up_in_world: &Vector3,
) -> Option<Pose> {
    let z = nalgebra::Unit::try_new(target_in_world - eye_in_world, 1e-9)?;
    let x = nalgebra::Unit::try_new(up_in_world.cross(&z), 1e-9)?;
    let y = z.cross(&x);
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        x.into_inner(),
        y,
        z.into_inner(),
    ]));
    Some(Pose::from_parts(
        nalgebra::Translation3::from(eye_in_world.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}
