//! Workspace calibration: the common frame F_R from three spherical markers in depth-sensor point clouds.
#![warn(missing_docs)]
