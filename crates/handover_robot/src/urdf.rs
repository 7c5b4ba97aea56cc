// Implementation: one `roxmltree` pass gives what the former hand-written scanner did
// (Drake's namespaced `drake:acceleration`, whether `velocity` is written, every joint number
// checked and named) with real XML (comments, CDATA, entities, either quote, namespaces) and
// line numbers; `urdf-rs` still reads the links and joints, with URDF's defaults, version
// rules (1.1 `quat_xyzw`, 1.2 limits) and its checks of the whole file (inertials, visuals,
// duplicate elements), which building the model from the DOM alone would have to redo.

//! Loading a serial arm from a URDF file (with `roxmltree` 0.21 and `urdf-rs` 0.10).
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
//!   attribute, so when it is missing the loader inserts `velocity="0"` after the tag name
//!   of that `<limit>` (located by the XML parser) in its copy of the text before `urdf-rs`
//!   parses it, and reports it as missing.
//! - Acceleration limits: Drake's `drake:acceleration` attribute of `<limit>`, or URDF 1.2's
//!   `acceleration`. `urdf-rs` does not expose the namespaced Drake attribute (and drops
//!   `acceleration` from files older than URDF 1.2), so the loader reads both in its own XML
//!   pass: `acceleration` in Drake's namespace (`xmlns:drake="http://drake.mit.edu"`, or
//!   whatever URI the prefix `drake` is bound to), or without a namespace. Only `<joint>`
//!   elements directly under the root element are read, so the `<joint>` inside
//!   `<transmission>` is not confused with the real one; comments and `CDATA` are not
//!   elements. The same pass checks every number of every joint's `<origin>`, `<axis>` and
//!   `<limit>` first, so a bad number is reported with its joint, attribute and line
//!   instead of as a generic parse error.
//! - Bounds (`handover_core::input_limits`): every `<origin xyz>` and every prismatic
//!   limit within ±100 m, and the offsets along the chain from base to tip summing to at most
//!   [`MAX_CHAIN_LENGTH_M`] (100 m), so that no forward kinematics overflows to infinity.
//! - Size: at most [`MAX_URDF_ELEMENTS`] (1000) `<link>` and `<joint>` elements in the file
//!   and [`MAX_CHAIN_JOINTS`] (64) joints on the chain from base to tip; a larger file is
//!   refused ([`RobotError::TooLarge`], naming the file and the count) right after the XML
//!   is parsed.
//! - XML that is not well-formed is reported with its line and column. A `<!DOCTYPE>` is
//!   accepted (as `urdf-rs` accepts it).
//! - Meshes, inertias, collisions and transmissions are ignored (no file is opened).
//! - Collision capsules: one per moving link, in joint frame `i`, from its origin to the next
//!   joint frame's origin (the last one to the tip), plus one on the base from its origin
//!   to the first joint frame's origin when that is not at the base origin; all of radius
//!   [`UrdfOptions::capsule_radius_m`] (default [`DEFAULT_URDF_CAPSULE_RADIUS_M`]).

use crate::error::RobotError;
use crate::iiwa::pose_from_xyz_rpy;
use handover_core::input_limits::{MAX_ABS_COORDINATE_M, show};

/// Largest accepted sum of the joint-origin offsets along the chain from base to tip (m).
pub const MAX_CHAIN_LENGTH_M: f64 = 100.0;

/// Largest accepted number of `<link>` and `<joint>` elements (directly under `<robot>`) in
/// one URDF file. Real arms have a few dozen; the bound keeps a hostile or broken file (say
/// 20,000 joints) a fast error instead of minutes of kinematics.
pub const MAX_URDF_ELEMENTS: usize = 1000;

/// Largest URDF file read (bytes, 16 MiB; the built-in iiwa's is about 10 kB, and a mesh-less
/// 1000-element file well under 1 MiB): checked before the file is read, so that memory stays
/// bounded whatever the file holds.
pub const MAX_URDF_BYTES: u64 = 16 * 1024 * 1024;

/// Largest accepted number of joints (moving or fixed) on the chain from base to tip.
pub const MAX_CHAIN_JOINTS: usize = 64;
use crate::model::{ArmModel, JointKind, JointLimits, JointModel, LinkCapsule};
use handover_core::{Point3, Pose, Vector3};
use nalgebra::Unit;
use roxmltree::{Attribute, Document, Node};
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
    let bytes = std::fs::metadata(path)
        .map_err(|source| RobotError::Io {
            path: path.to_owned(),
            source,
        })?
        .len();
    if bytes > MAX_URDF_BYTES {
        return Err(RobotError::TooLarge {
            file: Some(path.to_owned()),
            what: "bytes".into(),
            count: usize::try_from(bytes).unwrap_or(usize::MAX),
            max: MAX_URDF_BYTES as usize,
        });
    }
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
        path: path.to_owned(),
        source,
    })?;
    load_urdf_str(&text, options).map_err(|e| match e {
        RobotError::TooLarge {
            file: None,
            what,
            count,
            max,
        } => RobotError::TooLarge {
            file: Some(path.to_owned()),
            what,
            count,
            max,
        },
        e => e,
    })
}

/// Loads the serial chain described in the module docs from URDF text.
///
/// # Errors
/// [`RobotError::Xml`] for malformed XML, [`RobotError::BadNumber`] for a NaN, unparsable
/// or miscounted number in a joint, and the structural errors of [`RobotError`] (unknown
/// base or tip, not a tree, no path, ambiguous tip, unsupported joint on the chain, zero
/// axis, missing `<limit>`, `lower > upper`). Never panics.
pub fn load_urdf_str(text: &str, options: &UrdfOptions) -> Result<UrdfArm, RobotError> {
    let doc = parse_xml(text)?;
    let count = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("link") || n.has_tag_name("joint"))
        .count();
    if count > MAX_URDF_ELEMENTS {
        return Err(RobotError::TooLarge {
            file: None,
            what: "link and joint elements".to_owned(),
            count,
            max: MAX_URDF_ELEMENTS,
        });
    }
    let scan = scan_joints(&doc)?;
    // URDF 1.0 requires `velocity`; insert a zero where it is missing (reported later).
    let patched = with_velocities_inserted(text, &scan.velocity_inserts);
    let robot = urdf_rs::read_from_string(patched.as_deref().unwrap_or(text)).map_err(|e| {
        RobotError::Xml {
            message: e.to_string(),
        }
    })?;
    build(&robot, &scan.joints, options)
}

fn build(
    robot: &urdf_rs::Robot,
    scanned: &BTreeMap<String, ScannedJoint>,
    options: &UrdfOptions,
) -> Result<UrdfArm, RobotError> {
    let tree = Tree::new(robot)?;
    let base = choose_base(&tree, options.base.as_deref())?;
    let tip: String = match &options.tip {
        Some(t) => {
            if !tree.links.contains(t.as_str()) {
                return Err(RobotError::UnknownTipLink {
                    link: t.clone(),
                    known: tree.known(),
                });
            }
            t.clone()
        }
        None => deepest_leaf(&tree, base)?,
    };
    let path = chain_path(&tree, base, &tip)?;
    if path.len() > MAX_CHAIN_JOINTS {
        return Err(RobotError::TooLarge {
            file: None,
            what: format!("joints in the chain from `{base}` to `{tip}`"),
            count: path.len(),
            max: MAX_CHAIN_JOINTS,
        });
    }
    let mut warnings = Vec::new();
    let (joints, last_from_tip) = fold_chain(robot, &path, scanned, &mut warnings)?;
    if joints.is_empty() {
        return Err(RobotError::NoMovingJoints {
            base: base.to_owned(),
            tip,
        });
    }
    let capsules = capsules(&joints, &last_from_tip, options.capsule_radius_m.max(0.0));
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

/// The links and joints of a URDF, checked to form a tree (joints by index in
/// `robot.joints`).
struct Tree<'r> {
    robot: &'r urdf_rs::Robot,
    links: BTreeSet<&'r str>,
    /// `parent_joint[child link]` = index of the joint whose child it is.
    parent_joint: BTreeMap<&'r str, usize>,
    /// `children[link]` = indices of joints whose parent it is, in file order.
    children: BTreeMap<&'r str, Vec<usize>>,
}

impl<'r> Tree<'r> {
    /// Checks for duplicate names, dangling links, links with two parents and cycles.
    fn new(robot: &'r urdf_rs::Robot) -> Result<Self, RobotError> {
        let mut links = BTreeSet::new();
        for l in &robot.links {
            if !links.insert(l.name.as_str()) {
                return Err(RobotError::DuplicateName {
                    element: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut joint_names = BTreeSet::new();
        let mut parent_joint: BTreeMap<&str, usize> = BTreeMap::new();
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
        Ok(Self {
            robot,
            links,
            parent_joint,
            children,
        })
    }

    /// Comma-separated names of the links, for error messages.
    fn known(&self) -> String {
        self.links.iter().copied().collect::<Vec<_>>().join(", ")
    }
}

/// The given base link (checked), or the tree's one root.
fn choose_base<'a>(tree: &Tree<'a>, given: Option<&'a str>) -> Result<&'a str, RobotError> {
    if let Some(b) = given {
        if !tree.links.contains(b) {
            return Err(RobotError::UnknownBaseLink {
                link: b.to_owned(),
                known: tree.known(),
            });
        }
        return Ok(b);
    }
    let roots: Vec<&str> = tree
        .robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !tree.parent_joint.contains_key(l))
        .collect();
    match roots.as_slice() {
        [root] => Ok(root),
        [] => Err(RobotError::NotATree {
            reason: "every link is some joint's child (no root; a cycle?)".into(),
        }),
        _ => Err(RobotError::NotATree {
            reason: format!("several roots ({}); choose a base link", roots.join(", ")),
        }),
    }
}

/// Indices of the joints from `base` down to `tip` (bounded by the joint count, so a cycle
/// cannot loop).
fn chain_path(tree: &Tree<'_>, base: &str, tip: &str) -> Result<Vec<usize>, RobotError> {
    let joints = &tree.robot.joints;
    let mut path = Vec::new();
    let mut at = tip;
    while at != base {
        let Some(&k) = tree.parent_joint.get(at) else {
            return Err(RobotError::NoPath {
                base: base.to_owned(),
                tip: tip.to_owned(),
            });
        };
        path.push(k);
        if path.len() > joints.len() {
            return Err(RobotError::NotATree {
                reason: format!("cycle through link `{at}`"),
            });
        }
        at = joints[k].parent.link.as_str();
    }
    path.reverse();
    Ok(path)
}

/// The moving joints of the chain `path` (fixed joints folded into the next one) and the
/// tip's pose in the last joint frame.
fn fold_chain(
    robot: &urdf_rs::Robot,
    path: &[usize],
    scanned: &BTreeMap<String, ScannedJoint>,
    warnings: &mut Vec<UrdfWarning>,
) -> Result<(Vec<JointModel>, Pose), RobotError> {
    let mut joints = Vec::new();
    let mut pending = Pose::identity();
    // Sum of the offsets along the chain (m): bounded, so that no product of origins grows
    // without bound (a long chain of 100 m offsets).
    let mut chain_length_m = 0.0;
    for &k in path {
        let j = &robot.joints[k];
        let found = scanned.get(&j.name);
        let line = found.map(|s| s.line);
        let origin = joint_origin(j, line)?;
        chain_length_m += origin.translation.vector.norm();
        if chain_length_m > MAX_CHAIN_LENGTH_M {
            return Err(RobotError::BadNumber {
                joint: j.name.clone(),
                line,
                attribute: "origin xyz".to_owned(),
                value: format!(
                    "{} {} {}",
                    j.origin.xyz[0], j.origin.xyz[1], j.origin.xyz[2]
                ),
                expected: "offsets along the chain from the base summing to at most 100 m",
            });
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => {
                pending *= origin;
                continue;
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Planar => return Err(unsupported(j, line, "planar")),
            urdf_rs::JointType::Floating => return Err(unsupported(j, line, "floating")),
            urdf_rs::JointType::Spherical => return Err(unsupported(j, line, "spherical")),
        };
        if let Some(m) = &j.mimic {
            return Err(unsupported(j, line, &format!("mimic (of `{}`)", m.joint)));
        }
        let axis = finite3(&j.name, line, "axis xyz", j.axis.xyz.0)?;
        // Scaled by its largest element first, so that `1e308 1e308 0` does not overflow.
        let axis = axis / axis.amax().max(f64::MIN_POSITIVE);
        let norm = axis.norm();
        if norm < 1e-12 {
            return Err(RobotError::ZeroAxis {
                joint: j.name.clone(),
                line,
            });
        }
        let limits = joint_limits(j, found, warnings)?;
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
    Ok((joints, pending))
}

/// One capsule per moving link, plus one on the base when the first joint frame is not at
/// the base origin (see the module docs).
fn capsules(joints: &[JointModel], last_from_tip: &Pose, radius_m: f64) -> Vec<LinkCapsule> {
    let mut capsules = Vec::with_capacity(joints.len() + 1);
    let first = joints.first().map_or(Point3::origin(), |j| {
        Point3::from(j.parent_from_joint.translation.vector)
    });
    if first.coords.norm() > 1e-9 {
        capsules.push(LinkCapsule {
            frame: 0,
            a: Point3::origin(),
            b: first,
            radius_m,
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
            radius_m,
        });
    }
    capsules
}

fn unsupported(j: &urdf_rs::Joint, line: Option<u32>, kind: &str) -> RobotError {
    RobotError::UnsupportedJoint {
        joint: j.name.clone(),
        line,
        kind: kind.to_owned(),
    }
}

/// The deepest leaf below `base` (most moving joints on its path); an error on a tie.
fn deepest_leaf(tree: &Tree<'_>, base: &str) -> Result<String, RobotError> {
    let joints = &tree.robot.joints;
    let mut best = 0usize;
    let mut leaves: Vec<&str> = Vec::new();
    // Depth-first, iterative; the tree has been checked (each link has one parent), and
    // the visit count is bounded by the number of joints.
    let mut stack: Vec<(&str, usize)> = vec![(base, 0)];
    let mut visits = 0usize;
    while let Some((link, depth)) = stack.pop() {
        visits += 1;
        if visits > joints.len() + 1 {
            return Err(RobotError::NotATree {
                reason: format!("cycle below `{base}`"),
            });
        }
        match tree.children.get(link) {
            Some(ks) if !ks.is_empty() => {
                for &k in ks.iter().rev() {
                    let j = &joints[k];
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

fn finite3(
    joint: &str,
    line: Option<u32>,
    attribute: &str,
    v: [f64; 3],
) -> Result<Vector3, RobotError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(RobotError::BadNumber {
            joint: joint.to_owned(),
            line,
            attribute: attribute.to_owned(),
            value: format!("{} {} {}", v[0], v[1], v[2]),
            expected: "3 finite numbers",
        })
    }
}

fn joint_origin(j: &urdf_rs::Joint, line: Option<u32>) -> Result<Pose, RobotError> {
    let xyz = finite3(&j.name, line, "origin xyz", j.origin.xyz.0)?;
    if xyz.amax() > MAX_ABS_COORDINATE_M {
        return Err(RobotError::BadNumber {
            joint: j.name.clone(),
            line,
            attribute: "origin xyz".to_owned(),
            value: format!("{} {} {}", show(xyz.x), show(xyz.y), show(xyz.z)),
            expected: "3 numbers within ±100 m",
        });
    }
    let rpy = finite3(&j.name, line, "origin rpy", j.origin.rpy.0)?;
    Ok(pose_from_xyz_rpy(xyz.into(), rpy.into()))
}

fn joint_limits(
    j: &urdf_rs::Joint,
    scanned: Option<&ScannedJoint>,
    warnings: &mut Vec<UrdfWarning>,
) -> Result<JointLimits, RobotError> {
    let line = scanned.map(|s| s.line);
    let limit_element = scanned.and_then(|s| s.limit.as_ref());
    let continuous = matches!(j.joint_type, urdf_rs::JointType::Continuous);
    let kind_name = if matches!(j.joint_type, urdf_rs::JointType::Prismatic) {
        "prismatic"
    } else {
        "revolute"
    };
    if !continuous && limit_element.is_none() {
        return Err(RobotError::MissingElement {
            joint: j.name.clone(),
            line,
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
                line,
                attribute: attribute.to_owned(),
                value: "NaN".into(),
                expected: "a number",
            });
        }
    }
    if kind_name == "prismatic" {
        for (attribute, x) in [("limit lower", lower), ("limit upper", upper)] {
            if x.is_finite() && x.abs() > MAX_ABS_COORDINATE_M {
                return Err(RobotError::BadNumber {
                    joint: j.name.clone(),
                    line,
                    attribute: attribute.to_owned(),
                    value: show(x),
                    expected: "a prismatic limit within ±100 m",
                });
            }
        }
    }
    if lower > upper {
        return Err(RobotError::InvalidLimits {
            joint: j.name.clone(),
            line,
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
    let velocity_missing = limit_element.is_none_or(|l| !l.has_velocity);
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
    let acceleration = limit_element.and_then(|l| l.acceleration).or_else(|| {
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
// The XML pass: only what urdf-rs does not give or does not check.

/// Drake's XML namespace, of `drake:acceleration`.
const DRAKE_NAMESPACE: &str = "http://drake.mit.edu";

/// What the XML pass found.
#[derive(Debug, Default)]
struct Scan {
    /// Every `<joint>` directly under the root element, by name (a repeated name keeps the
    /// last; the tree check rejects it later).
    joints: BTreeMap<String, ScannedJoint>,
    /// Byte offsets just after the tag name of every such joint's `<limit>` that lacks
    /// `velocity`, in document order.
    velocity_inserts: Vec<usize>,
}

/// One `<joint>` directly under the root element.
#[derive(Debug)]
struct ScannedJoint {
    /// Line (1-based) of its start tag.
    line: u32,
    /// Its `<limit>` child (the last one if several; `urdf-rs` rejects that).
    limit: Option<ScannedLimit>,
}

/// A `<limit>` element of a joint.
#[derive(Debug, Default)]
struct ScannedLimit {
    /// The `velocity` attribute is written.
    has_velocity: bool,
    /// `drake:acceleration` (or `acceleration`), validated, > 0 and finite.
    acceleration: Option<f64>,
}

/// Parses the text as XML (a `<!DOCTYPE>` allowed, as `urdf-rs` allows it); the error names
/// the line and column.
fn parse_xml(text: &str) -> Result<Document<'_>, RobotError> {
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..roxmltree::ParsingOptions::default()
    };
    Document::parse_with_options(text, options).map_err(|e| {
        let pos = e.pos();
        let full = e.to_string();
        let what = full.strip_suffix(&format!(" at {pos}")).unwrap_or(&full);
        RobotError::Xml {
            message: format!("line {}, column {}: {what}", pos.row, pos.col),
        }
    })
}

/// Reads every `<joint>` element directly under the root element and checks the numbers of
/// its `<origin>`, `<axis>` and `<limit>` children, naming joint, attribute and line.
fn scan_joints(doc: &Document<'_>) -> Result<Scan, RobotError> {
    let mut scan = Scan::default();
    for joint in doc.root_element().children() {
        if !joint.has_tag_name("joint") {
            continue;
        }
        let name = plain_attribute(joint, "name").map_or("", |a| a.value());
        let mut scanned = ScannedJoint {
            line: line_at(doc, joint.range().start),
            limit: None,
        };
        for child in joint.children().filter(Node::is_element) {
            match child.tag_name().name() {
                "origin" => {
                    check_vec3(doc, name, child, "xyz")?;
                    check_vec3(doc, name, child, "rpy")?;
                }
                "axis" => check_vec3(doc, name, child, "xyz")?,
                "limit" => {
                    let limit = scan_limit(doc, name, child)?;
                    if !limit.has_velocity {
                        let start = child.range().start;
                        scan.velocity_inserts
                            .extend(after_tag_name(doc.input_text(), start));
                    }
                    scanned.limit = Some(limit);
                }
                _ => {}
            }
        }
        scan.joints.insert(name.to_owned(), scanned);
    }
    Ok(scan)
}

/// Checks the attributes of a joint's `<limit>`: numbers (`velocity`, `effort` and the
/// accelerations ≥ 0), and reads the acceleration limit.
fn scan_limit(
    doc: &Document<'_>,
    joint: &str,
    limit: Node<'_, '_>,
) -> Result<ScannedLimit, RobotError> {
    let mut out = ScannedLimit::default();
    for a in limit.attributes() {
        let key = match a.namespace() {
            None => a.name(),
            Some(uri) if a.name() == "acceleration" && is_drake(limit, uri) => "drake:acceleration",
            Some(_) => continue,
        };
        let number = || match a.value().trim().parse::<f64>() {
            Ok(x) if !x.is_nan() => Ok(x),
            _ => Err(bad_number(doc, joint, limit, &a, key, "a number")),
        };
        match key {
            "lower" | "upper" => {
                number()?;
            }
            "velocity" | "effort" | "drake:acceleration" | "acceleration" => {
                let x = number()?;
                if x < 0.0 {
                    return Err(bad_number(doc, joint, limit, &a, key, "a number >= 0"));
                }
                if key == "velocity" {
                    out.has_velocity = true;
                }
                // Drake's attribute wins over URDF 1.2's if both are given.
                let acceleration = key == "drake:acceleration"
                    || (key == "acceleration" && out.acceleration.is_none());
                if acceleration && x > 0.0 && x.is_finite() {
                    out.acceleration = Some(x);
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The namespace `uri` is Drake's: its URI, or bound to the prefix `drake` (Drake's own
/// parser matches the prefixed name whatever the URI).
fn is_drake(node: Node<'_, '_>, uri: &str) -> bool {
    uri == DRAKE_NAMESPACE || node.lookup_prefix(uri) == Some("drake")
}

/// The attribute `key` without a namespace (`xyz`, not `foo:xyz`).
fn plain_attribute<'a, 'input>(node: Node<'a, 'input>, key: &str) -> Option<Attribute<'a, 'input>> {
    node.attributes()
        .find(|a| a.namespace().is_none() && a.name() == key)
}

/// 1-based line of the byte `offset` of the text.
fn line_at(doc: &Document<'_>, offset: usize) -> u32 {
    doc.text_pos_at(offset).row
}

/// Checks that the attribute `key` of `element`, if present, is 3 finite numbers.
fn check_vec3(
    doc: &Document<'_>,
    joint: &str,
    element: Node<'_, '_>,
    key: &str,
) -> Result<(), RobotError> {
    let Some(a) = plain_attribute(element, key) else {
        return Ok(());
    };
    let mut tokens = a.value().split_whitespace();
    let finite = |t: &str| t.parse::<f64>().is_ok_and(f64::is_finite);
    if tokens.clone().count() == 3 && tokens.all(finite) {
        Ok(())
    } else {
        Err(bad_number(doc, joint, element, &a, key, "3 finite numbers"))
    }
}

fn bad_number(
    doc: &Document<'_>,
    joint: &str,
    element: Node<'_, '_>,
    a: &Attribute<'_, '_>,
    key: &str,
    expected: &'static str,
) -> RobotError {
    RobotError::BadNumber {
        joint: joint.to_owned(),
        line: Some(line_at(doc, a.range().start)),
        attribute: format!("{} {key}", element.tag_name().name()),
        value: a.value().to_owned(),
        expected,
    }
}

/// Byte offset just after the tag name of the start tag at `start` (found by the parser),
/// where an attribute can be inserted; `None` if there is no tag there (an element that
/// came from an entity).
fn after_tag_name(text: &str, start: usize) -> Option<usize> {
    let tag = text.get(start..)?.strip_prefix('<')?;
    let len = tag.find(|c: char| c.is_ascii_whitespace() || c == '/' || c == '>')?;
    Some(start + 1 + len)
}

/// The text with ` velocity="0"` inserted at each offset (each just before an ASCII
/// character), or `None` if there is none.
fn with_velocities_inserted(text: &str, at: &[usize]) -> Option<String> {
    if at.is_empty() {
        return None;
    }
    // Document order is text order, except for elements defined in a DTD entity.
    let mut at = at.to_vec();
    at.sort_unstable();
    at.dedup();
    const INSERT: &str = " velocity=\"0\"";
    let mut s = String::with_capacity(text.len() + INSERT.len() * at.len());
    let mut last = 0;
    for i in at {
        s.push_str(&text[last..i]);
        s.push_str(INSERT);
        last = i;
    }
    s.push_str(&text[last..]);
    Some(s)
}
