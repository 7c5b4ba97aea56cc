//! Serial-arm model: the built-in KUKA LBR iiwa 14 R820 and any URDF chain; forward kinematics, Jacobians, limits, servo model.
#![warn(missing_docs)]
