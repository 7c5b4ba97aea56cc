//! Loading a serial arm from a URDF file (with `urdf-rs` 0.10).
//!
//! # Which chain
//! The URDF may be a tree (extra fixed frames, sensors, a gripper). The arm is the path of
//! joints from the **base** link down to the **tip** link:
//! - **base**: the given link, or by default the tree's root (the one link that is no
//!   joint's child; an error if there are several or none).
//! - **tip**: the given link, which must be a descendant of the base (the chain is only
//!   walked from parent to child). By default, the **deepest leaf**: among the leaf links
//!   below the base (links that are no joint's parent), the one whose path from the base
//!   crosses the most moving (revolute, continuous, prismatic) joints. If several leaves
//!   tie, loading fails with [`RobotError::AmbiguousTip`] listing them: choose one.
//!   Example: in `data/robots/lbr_iiwa_14_r820_rosi.urdf` the default tip is `tool0` (the
//!   other leaf, `base`, crosses no moving joint); in `data/robots/iiwa14_drake.urdf` the
//!   leaves `iiwa_link_ee_kuka` and `iiwa_link_ee` tie and a tip must be given.
//!
//! Joints off the chain are ignored whatever their type (a mimic finger of a gripper on
//! another branch is fine); on the chain, `planar`, `floating`, `spherical` and mimic joints
//! are errors.
//!
//! # How the chain becomes an [`ArmModel`]
//! - Fixed joints are folded: their origins multiply into the next moving joint's
//!   `parent_from_joint`, or into `last_from_tip` after the last moving joint.
//! - `revolute` and `continuous` become [`JointKind::Revolute`] (continuous: position limits
//!   `±∞`), `prismatic` becomes [`JointKind::Prismatic`]. Axes are normalised; a zero axis
//!   is an error. Origins use URDF's `rpy` convention, `R = Rz(y) Ry(p) Rx(r)`.
//! - Speed limits: `<limit velocity>`; a zero, infinite or missing value becomes `None` and
//!   is reported in [`UrdfArm::warnings`], never a zero-speed robot. URDF 1.0 requires the
//!   attribute, so when it is missing the loader inserts `velocity="0"` into its copy of the
//!   text before `urdf-rs` parses it, and reports it as missing.
//! - Acceleration limits: Drake's `drake:acceleration` attribute of `<limit>`, or URDF 1.2's
//!   `acceleration`. `urdf-rs` does not expose the namespaced Drake attribute (and drops
//!   `acceleration` from files older than URDF 1.2), so the loader reads both from the
//!   XML text itself with a small tag scanner (comments, processing instructions and
//!   `CDATA` skipped; only `<joint>` elements directly under `<robot>` are read, so the
//!   `<joint>` inside `<transmission>` is not confused with the real one). The same scan
//!   checks every number of every joint's `<origin>`, `<axis>` and `<limit>` first, so a bad
//!   number is reported with its joint and attribute instead of as a generic parse error.
//! - Meshes, inertias, collisions and transmissions are ignored (no file is opened).
//! - Collision capsules: one per moving link, in joint frame `i`, from its origin to the next
//!   joint frame's origin (the last one to the tip), plus one on the base from its origin
//!   to the first joint frame's origin when that is not at the base origin; all of radius
//!   [`UrdfOptions::capsule_radius_m`] (default [`DEFAULT_URDF_CAPSULE_RADIUS_M`]).

use crate::error::RobotError;
use crate::iiwa::pose_from_xyz_rpy;
use crate::model::{ArmModel, JointKind, JointLimits, JointModel, LinkCapsule};
use handover_core::{Point3, Pose, Vector3};
use nalgebra::Unit;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Default capsule radius (m) for arms loaded from URDF: 0.06 m, a mid-size arm's link
/// (the LBR iiwa 14's links measure 0.055–0.075 m in radius, see [`ArmModel::iiwa14`]).
pub const DEFAULT_URDF_CAPSULE_RADIUS_M: f64 = 0.06;

/// Options of [`load_urdf_str`] and [`load_urdf_file`].
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfOptions {
    /// Base link; `None` = the tree's root.
    pub base: Option<String>,
    /// Tip link; `None` = the deepest leaf (see the module docs).
    pub tip: Option<String>,
    /// Radius (m) of every collision capsule. Must be ≥ 0. Default
    /// [`DEFAULT_URDF_CAPSULE_RADIUS_M`].
    pub capsule_radius_m: f64,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self {
            base: None,
            tip: None,
            capsule_radius_m: DEFAULT_URDF_CAPSULE_RADIUS_M,
        }
    }
}

/// Something in the URDF that was accepted but deserves the user's attention.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum UrdfWarning {
    /// The joint's speed limit is missing or infinite: [`JointLimits::velocity`] is `None`.
    MissingVelocityLimit {
        /// Joint name.
        joint: String,
    },
    /// The joint's speed limit is zero (a common placeholder): [`JointLimits::velocity`] is
    /// `None`, not a joint that cannot move.
    ZeroVelocityLimit {
        /// Joint name.
        joint: String,
    },
    /// `lower == upper`: the joint cannot move within its limits.
    EmptyPositionRange {
        /// Joint name.
        joint: String,
        /// The common limit value (rad or m).
        value: f64,
    },
}

impl std::fmt::Display for UrdfWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::MissingVelocityLimit { joint } => {
                write!(
                    f,
                    "joint `{joint}` has no speed limit (set one before control)"
                )
            }
            Self::ZeroVelocityLimit { joint } => write!(
                f,
                "joint `{joint}` has a zero speed limit, treated as no limit (set one before control)"
            ),
            Self::EmptyPositionRange { joint, value } => {
                write!(
                    f,
                    "joint `{joint}` has lower = upper = {value}: it cannot move"
                )
            }
        }
    }
}

/// An arm loaded from URDF, with what the loader noticed.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The model.
    pub model: ArmModel,
    /// Warnings, in chain order.
    pub warnings: Vec<UrdfWarning>,
}

impl ArmModel {
    /// Loads the serial chain from `base` (default: the root) to `tip` (default: the deepest
    /// leaf, see [`crate::urdf`](self)) of the URDF file at `path`, with the default
    /// capsule radius. Warnings are dropped; use [`load_urdf_file`] to get them (joints
    /// without a speed limit stay visible through
    /// [`ArmModel::joints_without_velocity_limit`]).
    ///
    /// # Errors
    /// [`RobotError::Io`] if the file cannot be read, otherwise as [`load_urdf_str`].
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<ArmModel, RobotError> {
        load_urdf_file(path, &options(base, tip)).map(|a| a.model)
    }

    /// As [`ArmModel::from_urdf_file`], from the URDF text.
    ///
    /// # Examples
    /// ```
    /// let urdf = r#"<robot name="one">
    ///   <link name="base"/><link name="l1"/>
    ///   <joint name="j1" type="continuous">
    ///     <parent link="base"/><child link="l1"/>
    ///     <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    ///   </joint>
    /// </robot>"#;
    /// let arm = handover_robot::ArmModel::from_urdf_str(urdf, None, None).unwrap();
    /// assert_eq!(arm.dof(), 1);
    /// assert_eq!(arm.tip_frame, "l1");
    /// assert!(arm.joints[0].limits.upper.is_infinite());
    /// ```
    ///
    /// # Errors
    /// As [`load_urdf_str`].
    pub fn from_urdf_str(
        text: &str,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<ArmModel, RobotError> {
        load_urdf_str(text, &options(base, tip)).map(|a| a.model)
    }
}

fn options(base: Option<&str>, tip: Option<&str>) -> UrdfOptions {
    UrdfOptions {
        base: base.map(str::to_owned),
        tip: tip.map(str::to_owned),
        ..UrdfOptions::default()
    }
}

/// Reads the file at `path` and loads it with [`load_urdf_str`].
///
/// # Errors
/// [`RobotError::Io`] (with the path) if the file cannot be read, otherwise as
/// [`load_urdf_str`].
pub fn load_urdf_file(
    path: impl AsRef<Path>,
    options: &UrdfOptions,
) -> Result<UrdfArm, RobotError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
        path: path.to_owned(),
        source,
    })?;
    load_urdf_str(&text, options)
}

/// Loads the serial chain described in the module docs from URDF text.
///
/// # Errors
/// [`RobotError::Xml`] for malformed XML, [`RobotError::BadNumber`] for a NaN, unparsable
/// or miscounted number in a joint, and the structural errors of [`RobotError`] (unknown
/// base or tip, not a tree, no path, ambiguous tip, unsupported joint on the chain, zero
/// axis, missing `<limit>`, `lower > upper`). Never panics.
pub fn load_urdf_str(text: &str, options: &UrdfOptions) -> Result<UrdfArm, RobotError> {
    let scanned = scan_joints(text)?;
    // URDF 1.0 requires `velocity`; insert a zero where it is missing (reported later).
    let mut inserts: Vec<usize> = scanned
        .values()
        .filter_map(|j| j.limit.as_ref())
        .filter(|l| !l.attrs.contains_key("velocity"))
        .map(|l| l.insert_at)
        .collect();
    inserts.sort_unstable();
    let patched;
    let text_for_parser = if inserts.is_empty() {
        text
    } else {
        let mut s = String::with_capacity(text.len() + 16 * inserts.len());
        let mut last = 0;
        for &at in &inserts {
            s.push_str(&text[last..at]);
            s.push_str(" velocity=\"0\"");
            last = at;
        }
        s.push_str(&text[last..]);
        patched = s;
        patched.as_str()
    };
    let robot = urdf_rs::read_from_string(text_for_parser).map_err(|e| RobotError::Xml {
        message: e.to_string(),
    })?;
    build(&robot, &scanned, options)
}

fn build(
    robot: &urdf_rs::Robot,
    scanned: &BTreeMap<String, ScannedJoint>,
    options: &UrdfOptions,
) -> Result<UrdfArm, RobotError> {
    // Links and joints, checked for duplicates and dangling references.
    let mut links = BTreeSet::new();
    for l in &robot.links {
        if !links.insert(l.name.as_str()) {
            return Err(RobotError::DuplicateName {
                element: "link",
                name: l.name.clone(),
            });
        }
    }
    let known = || links.iter().copied().collect::<Vec<_>>().join(", ");
    let mut joint_names = BTreeSet::new();
    // parent_joint[child link] = index of the joint whose child it is.
    let mut parent_joint: BTreeMap<&str, usize> = BTreeMap::new();
    // children[link] = indices of joints whose parent it is, in file order.
    let mut children: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        if !joint_names.insert(j.name.as_str()) {
            return Err(RobotError::DuplicateName {
                element: "joint",
                name: j.name.clone(),
            });
        }
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !links.contains(link.as_str()) {
                return Err(RobotError::UnknownJointLink {
                    joint: j.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        if let Some(&other) = parent_joint.get(j.child.link.as_str()) {
            return Err(RobotError::NotATree {
                reason: format!(
                    "link `{}` is the child of both `{}` and `{}`",
                    j.child.link, robot.joints[other].name, j.name
                ),
            });
        }
        parent_joint.insert(j.child.link.as_str(), k);
        children.entry(j.parent.link.as_str()).or_default().push(k);
    }

    // No cycles: walking up from any link must reach a root within the joint count.
    for l in &robot.links {
        let mut at = l.name.as_str();
        let mut steps = 0;
        while let Some(&k) = parent_joint.get(at) {
            at = robot.joints[k].parent.link.as_str();
            steps += 1;
            if steps > robot.joints.len() {
                return Err(RobotError::NotATree {
                    reason: format!("the joints form a cycle through link `{}`", l.name),
                });
            }
        }
    }

    // Base.
    let base: &str = match &options.base {
        Some(b) => {
            if !links.contains(b.as_str()) {
                return Err(RobotError::UnknownBaseLink {
                    link: b.clone(),
                    known: known(),
                });
            }
            b.as_str()
        }
        None => {
            let roots: Vec<&str> = robot
                .links
                .iter()
                .map(|l| l.name.as_str())
                .filter(|l| !parent_joint.contains_key(l))
                .collect();
            match roots.as_slice() {
                [root] => root,
                [] => {
                    return Err(RobotError::NotATree {
                        reason: "every link is some joint's child (no root; a cycle?)".into(),
                    });
                }
                _ => {
                    return Err(RobotError::NotATree {
                        reason: format!("several roots ({}); choose a base link", roots.join(", ")),
                    });
                }
            }
        }
    };

    // Tip.
    let tip: String = match &options.tip {
        Some(t) => {
            if !links.contains(t.as_str()) {
                return Err(RobotError::UnknownTipLink {
                    link: t.clone(),
                    known: known(),
                });
            }
            t.clone()
        }
        None => deepest_leaf(robot, &children, base)?,
    };

    // Path from tip up to base (bounded by the joint count, so a cycle cannot loop).
    let mut path = Vec::new();
    let mut at = tip.as_str();
    while at != base {
        let Some(&k) = parent_joint.get(at) else {
            return Err(RobotError::NoPath {
                base: base.to_owned(),
                tip: tip.clone(),
            });
        };
        path.push(k);
        if path.len() > robot.joints.len() {
            return Err(RobotError::NotATree {
                reason: format!("cycle through link `{at}`"),
            });
        }
        at = robot.joints[k].parent.link.as_str();
    }
    path.reverse();

    // Fold the chain.
    let mut joints = Vec::new();
    let mut warnings = Vec::new();
    let mut pending = Pose::identity();
    for &k in &path {
        let j = &robot.joints[k];
        let origin = joint_origin(j)?;
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending *= origin;
                continue;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Planar => return Err(unsupported(j, "planar")),
            urdf_rs::JointType::Floating => return Err(unsupported(j, "floating")),
            urdf_rs::JointType::Spherical => return Err(unsupported(j, "spherical")),
        };
        if let Some(m) = &j.mimic {
            return Err(unsupported(j, &format!("mimic (of `{}`)", m.joint)));
        }
        let axis = finite3(&j.name, "axis xyz", j.axis.xyz.0)?;
        let norm = axis.norm();
        if norm < 1e-12 {
            return Err(RobotError::ZeroAxis {
                joint: j.name.clone(),
            });
        }
        let limits = joint_limits(j, scanned.get(&j.name), &mut warnings)?;
        joints.push(JointModel {
            name: j.name.clone(),
            child_link: j.child.link.clone(),
            kind,
            parent_from_joint: pending * origin,
            axis: Unit::new_unchecked(axis / norm),
            limits,
        });
        pending = Pose::identity();
    }
    if joints.is_empty() {
        return Err(RobotError::NoMovingJoints {
            base: base.to_owned(),
            tip,
        });
    }
    let last_from_tip = pending;

    let r = options.capsule_radius_m.max(0.0);
    let mut capsules = Vec::with_capacity(joints.len() + 1);
    let first = Point3::from(joints[0].parent_from_joint.translation.vector);
    if first.coords.norm() > 1e-9 {
        capsules.push(LinkCapsule {
            frame: 0,
            a: Point3::origin(),
            b: first,
            radius_m: r,
        });
    }
    for i in 0..joints.len() {
        let next = joints
            .get(i + 1)
            .map_or(last_from_tip.translation.vector, |j| {
                j.parent_from_joint.translation.vector
            });
        capsules.push(LinkCapsule {
            frame: i + 1,
            a: Point3::origin(),
            b: Point3::from(next),
            radius_m: r,
        });
    }

    let name = if robot.name.is_empty() {
        "urdf".to_owned()
    } else {
        robot.name.clone()
    };
    Ok(UrdfArm {
        model: ArmModel {
            name,
            base_frame: base.to_owned(),
            tip_frame: tip,
            joints,
            last_from_tip,
            capsules,
        },
        warnings,
    })
}

fn unsupported(j: &urdf_rs::Joint, kind: &str) -> RobotError {
    RobotError::UnsupportedJoint {
        joint: j.name.clone(),
        kind: kind.to_owned(),
    }
}

/// The deepest leaf below `base` (most moving joints on its path); an error on a tie.
fn deepest_leaf(
    robot: &urdf_rs::Robot,
    children: &BTreeMap<&str, Vec<usize>>,
    base: &str,
) -> Result<String, RobotError> {
    let mut best = 0usize;
    let mut leaves: Vec<&str> = Vec::new();
    // Depth-first, iterative; the tree has been checked (each link has one parent), and
    // the visit count is bounded by the number of joints.
    let mut stack: Vec<(&str, usize)> = vec![(base, 0)];
    let mut visits = 0usize;
    while let Some((link, depth)) = stack.pop() {
        visits += 1;
        if visits > robot.joints.len() + 1 {
            return Err(RobotError::NotATree {
                reason: format!("cycle below `{base}`"),
            });
        }
        match children.get(link) {
            Some(ks) if !ks.is_empty() => {
                for &k in ks.iter().rev() {
                    let j = &robot.joints[k];
                    let moving = !matches!(j.joint_type, urdf_rs::JointType::Fixed);
                    stack.push((j.child.link.as_str(), depth + usize::from(moving)));
                }
            }
            _ => {
                if depth > best || leaves.is_empty() {
                    best = depth;
                    leaves.clear();
                    leaves.push(link);
                } else if depth == best {
                    leaves.push(link);
                }
            }
        }
    }
    match leaves.as_slice() {
        [one] => Ok((*one).to_owned()),
        _ => Err(RobotError::AmbiguousTip {
            base: base.to_owned(),
            candidates: leaves.iter().map(|s| (*s).to_owned()).collect(),
            moving_joints: best,
        }),
    }
}

fn finite3(joint: &str, attribute: &str, v: [f64; 3]) -> Result<Vector3, RobotError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(RobotError::BadNumber {
            joint: joint.to_owned(),
            attribute: attribute.to_owned(),
            value: format!("{} {} {}", v[0], v[1], v[2]),
            expected: "3 finite numbers",
        })
    }
}

fn joint_origin(j: &urdf_rs::Joint) -> Result<Pose, RobotError> {
    let xyz = finite3(&j.name, "origin xyz", j.origin.xyz.0)?;
    let rpy = finite3(&j.name, "origin rpy", j.origin.rpy.0)?;
    Ok(pose_from_xyz_rpy(xyz.into(), rpy.into()))
}

fn joint_limits(
    j: &urdf_rs::Joint,
    scanned: Option<&ScannedJoint>,
    warnings: &mut Vec<UrdfWarning>,
) -> Result<JointLimits, RobotError> {
    let limit_text = scanned.and_then(|s| s.limit.as_ref());
    let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
    let kind_name = if matches!(j.joint_type, urdf_rs::JointType::Prismatic) {
        "prismatic"
    } else {
        "revolute"
    };
    if !continuous && limit_text.is_none() {
        return Err(RobotError::MissingElement {
            joint: j.name.clone(),
            kind: kind_name,
            element: "limit",
        });
    }
    let (lower, upper) = if continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (j.limit.lower, j.limit.upper)
    };
    for (attribute, x) in [("limit lower", lower), ("limit upper", upper)] {
        if x.is_nan() {
            return Err(RobotError::BadNumber {
                joint: j.name.clone(),
                attribute: attribute.to_owned(),
                value: "NaN".into(),
                expected: "a number",
            });
        }
    }
    if lower > upper {
        return Err(RobotError::InvalidLimits {
            joint: j.name.clone(),
            lower,
            upper,
        });
    }
    if lower == upper {
        warnings.push(UrdfWarning::EmptyPositionRange {
            joint: j.name.clone(),
            value: lower,
        });
    }
    let velocity_missing = limit_text.is_none_or(|l| !l.attrs.contains_key("velocity"));
    let v = j.limit.velocity;
    let velocity = if velocity_missing || !v.is_finite() {
        warnings.push(UrdfWarning::MissingVelocityLimit {
            joint: j.name.clone(),
        });
        None
    } else if v <= 0.0 {
        warnings.push(UrdfWarning::ZeroVelocityLimit {
            joint: j.name.clone(),
        });
        None
    } else {
        Some(v)
    };
    let acceleration = limit_text.and_then(|l| l.acceleration).or_else(|| {
        let a = j.limit.acceleration;
        (a.is_finite() && a > 0.0).then_some(a)
    });
    Ok(JointLimits {
        lower,
        upper,
        velocity,
        acceleration,
    })
}

// ---------------------------------------------------------------------------------------
// A small scanner of the XML text: only what urdf-rs does not give or does not check.

/// `<limit>` of one joint as found in the text.
#[derive(Debug)]
struct ScannedLimit {
    attrs: BTreeMap<String, String>,
    /// Byte offset just after `<limit`, where a missing attribute can be inserted.
    insert_at: usize,
    /// `drake:acceleration` (or `acceleration`), validated, > 0.
    acceleration: Option<f64>,
}

/// One `<joint>` directly under `<robot>`.
#[derive(Debug, Default)]
struct ScannedJoint {
    limit: Option<ScannedLimit>,
}

struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, &'a str)>,
    self_closing: bool,
    closing: bool,
    /// Byte offset just after the tag name.
    after_name: usize,
}

/// Scans every `<joint>` element directly under `<robot>` and checks the numbers of its
/// `<origin>`, `<axis>` and `<limit>` children. Malformed XML is left to `urdf-rs` to
/// report (the scan stops quietly); bad numbers are reported here, naming joint and
/// attribute.
fn scan_joints(text: &str) -> Result<BTreeMap<String, ScannedJoint>, RobotError> {
    let mut out = BTreeMap::new();
    let mut stack: Vec<&str> = Vec::new();
    let mut current: Option<(String, ScannedJoint)> = None;
    let mut i = 0;
    while let Some(off) = text[i..].find('<') {
        let s = i + off;
        let rest = &text[s..];
        let skip_to = |end: &str| rest.find(end).map_or(text.len(), |e| s + e + end.len());
        if rest.starts_with("<!--") {
            i = skip_to("-->");
            continue;
        }
        if rest.starts_with("<![CDATA[") {
            i = skip_to("]]>");
            continue;
        }
        if rest.starts_with("<?") {
            i = skip_to("?>");
            continue;
        }
        if rest.starts_with("<!") {
            i = skip_to(">");
            continue;
        }
        let Some((tag, len)) = parse_tag(rest, s) else {
            break;
        };
        i = s + len;
        if tag.closing {
            if let Some(pos) = stack.iter().rposition(|n| *n == tag.name) {
                stack.truncate(pos);
            }
            if tag.name == "joint"
                && stack.len() == 1
                && let Some((name, j)) = current.take()
            {
                out.insert(name, j);
            }
            continue;
        }
        let parent = stack.last().copied();
        let at_robot = stack.len() == 1 && parent == Some("robot");
        if tag.name == "joint" && at_robot {
            let name = attr(&tag, "name").unwrap_or_default().to_owned();
            if tag.self_closing {
                out.insert(name, ScannedJoint::default());
            } else {
                current = Some((name, ScannedJoint::default()));
            }
        } else if parent == Some("joint")
            && stack.len() == 2
            && let Some((joint, scanned)) = current.as_mut()
        {
            check_joint_child(joint, &tag, scanned)?;
        }
        if !tag.self_closing {
            stack.push(tag.name);
        }
    }
    if let Some((name, j)) = current.take() {
        out.insert(name, j);
    }
    Ok(out)
}

fn attr<'a>(tag: &Tag<'a>, key: &str) -> Option<&'a str> {
    tag.attrs.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
}

/// Parses the tag at the start of `rest` (which starts with `<`); returns it and its length
/// in bytes. `None` if it is not terminated.
fn parse_tag(rest: &str, offset: usize) -> Option<(Tag<'_>, usize)> {
    let bytes = rest.as_bytes();
    let mut p = 1;
    let closing = bytes.get(1) == Some(&b'/');
    if closing {
        p = 2;
    }
    let name_start = p;
    while p < bytes.len() && !bytes[p].is_ascii_whitespace() && bytes[p] != b'>' && bytes[p] != b'/'
    {
        p += 1;
    }
    let name = rest.get(name_start..p)?;
    let after_name = offset + p;
    let mut attrs = Vec::new();
    loop {
        while p < bytes.len() && bytes[p].is_ascii_whitespace() {
            p += 1;
        }
        match bytes.get(p)? {
            b'>' => {
                return Some((
                    Tag {
                        name,
                        attrs,
                        self_closing: false,
                        closing,
                        after_name,
                    },
                    p + 1,
                ));
            }
            b'/' if bytes.get(p + 1) == Some(&b'>') => {
                return Some((
                    Tag {
                        name,
                        attrs,
                        self_closing: true,
                        closing,
                        after_name,
                    },
                    p + 2,
                ));
            }
            _ => {}
        }
        let key_start = p;
        while p < bytes.len()
            && bytes[p] != b'='
            && !bytes[p].is_ascii_whitespace()
            && bytes[p] != b'>'
        {
            p += 1;
        }
        let key = rest.get(key_start..p)?;
        while p < bytes.len() && bytes[p].is_ascii_whitespace() {
            p += 1;
        }
        if bytes.get(p) != Some(&b'=') {
            // An attribute without a value: not XML; let urdf-rs report it.
            return None;
        }
        p += 1;
        while p < bytes.len() && bytes[p].is_ascii_whitespace() {
            p += 1;
        }
        let quote = *bytes.get(p)?;
        if quote != b'"' && quote != b'\'' {
            return None;
        }
        p += 1;
        let value_start = p;
        while p < bytes.len() && bytes[p] != quote {
            p += 1;
        }
        let value = rest.get(value_start..p)?;
        p += 1;
        attrs.push((key, value));
    }
}

fn bad(joint: &str, element: &str, key: &str, value: &str, expected: &'static str) -> RobotError {
    RobotError::BadNumber {
        joint: joint.to_owned(),
        attribute: format!("{element} {key}"),
        value: value.to_owned(),
        expected,
    }
}

fn check_vec3(joint: &str, element: &str, key: &str, value: &str) -> Result<(), RobotError> {
    let mut n = 0;
    for token in value.split_whitespace() {
        match token.parse::<f64>() {
            Ok(x) if x.is_finite() => n += 1,
            _ => return Err(bad(joint, element, key, value, "3 finite numbers")),
        }
    }
    if n == 3 {
        Ok(())
    } else {
        Err(bad(joint, element, key, value, "3 finite numbers"))
    }
}

fn check_joint_child(
    joint: &str,
    tag: &Tag<'_>,
    scanned: &mut ScannedJoint,
) -> Result<(), RobotError> {
    match tag.name {
        "origin" => {
            for key in ["xyz", "rpy"] {
                if let Some(v) = attr(tag, key) {
                    check_vec3(joint, "origin", key, v)?;
                }
            }
        }
        "axis" => {
            if let Some(v) = attr(tag, "xyz") {
                check_vec3(joint, "axis", "xyz", v)?;
            }
        }
        "limit" => {
            let mut attrs = BTreeMap::new();
            let mut acceleration = None;
            for &(key, value) in &tag.attrs {
                let number = || -> Result<f64, RobotError> {
                    match value.trim().parse::<f64>() {
                        Ok(x) if !x.is_nan() => Ok(x),
                        _ => Err(bad(joint, "limit", key, value, "a number")),
                    }
                };
                match key {
                    "lower" | "upper" => {
                        number()?;
                    }
                    "velocity" | "effort" if number()? < 0.0 => {
                        return Err(bad(joint, "limit", key, value, "a number >= 0"));
                    }
                    "drake:acceleration" | "acceleration" => {
                        let a = number()?;
                        if a < 0.0 {
                            return Err(bad(joint, "limit", key, value, "a number >= 0"));
                        }
                        // Drake's attribute wins over URDF 1.2's if both are given.
                        if a > 0.0
                            && a.is_finite()
                            && (acceleration.is_none() || key != "acceleration")
                        {
                            acceleration = Some(a);
                        }
                    }
                    _ => {}
                }
                attrs.insert(key.to_owned(), value.to_owned());
            }
            scanned.limit = Some(ScannedLimit {
                attrs,
                insert_at: tag.after_name,
                acceleration,
            });
        }
        _ => {}
    }
    Ok(())
}
