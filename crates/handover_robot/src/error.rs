//! Errors of this crate: everything that can be wrong with a robot description a user gives.

use std::path::PathBuf;

/// Why a robot description could not be turned into an [`crate::ArmModel`].
///
/// Every variant names the element at fault (file, link, joint, attribute) so that the
/// message alone is enough to fix the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// The URDF file could not be read (missing, unreadable, not UTF-8).
    #[error("cannot read URDF file `{}`: {source}", path.display())]
    Io {
        /// The path as given.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not well-formed XML, or not a URDF `urdf-rs` can read.
    #[error("URDF XML error: {message}")]
    Xml {
        /// The parser's message; for XML that is not well-formed it starts with the line and
        /// column (`line 3, column 7: ...`).
        message: String,
    },
    /// A number in a joint is NaN, infinite where it must be finite, out of its range, not a
    /// number, or has the wrong count (for example `xyz="0 0"`).
    #[error(
        "joint `{joint}`{}: attribute `{attribute}` = \"{value}\" is invalid: expected {expected}",
        at_line(*.line)
    )]
    BadNumber {
        /// Joint name.
        joint: String,
        /// Line (1-based) of the attribute in the file.
        line: Option<u32>,
        /// Element and attribute, e.g. `origin xyz`, `limit velocity`.
        attribute: String,
        /// The text found in the file.
        value: String,
        /// What was expected, e.g. `3 finite numbers`.
        expected: &'static str,
    },
    /// A moving joint on the chain lacks a required element (`<limit>` of a revolute or
    /// prismatic joint).
    #[error(
        "joint `{joint}` ({kind}){} has no `<{element}>` element, which URDF requires",
        at_line(*.line)
    )]
    MissingElement {
        /// Joint name.
        joint: String,
        /// Line (1-based) of the `<joint>` element in the file.
        line: Option<u32>,
        /// Joint type as written in the file.
        kind: &'static str,
        /// The missing element.
        element: &'static str,
    },
    /// A moving joint on the chain has an all-zero axis.
    #[error("joint `{joint}`{}: axis is zero, it must be a non-zero vector", at_line(*.line))]
    ZeroAxis {
        /// Joint name.
        joint: String,
        /// Line (1-based) of the `<joint>` element in the file.
        line: Option<u32>,
    },
    /// `lower > upper` in a joint's `<limit>`.
    #[error(
        "joint `{joint}`{}: lower limit {lower} is above upper limit {upper}",
        at_line(*.line)
    )]
    InvalidLimits {
        /// Joint name.
        joint: String,
        /// Line (1-based) of the `<joint>` element in the file.
        line: Option<u32>,
        /// Lower limit (rad or m).
        lower: f64,
        /// Upper limit (rad or m).
        upper: f64,
    },
    /// A joint on the chain is of a type this model does not support.
    #[error(
        "joint `{joint}`{} is {kind}, which is not supported on the arm's chain (only revolute, continuous, prismatic and fixed)",
        at_line(*.line)
    )]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Line (1-based) of the `<joint>` element in the file.
        line: Option<u32>,
        /// `planar`, `floating`, `spherical`, or `mimic (of <joint>)`.
        kind: String,
    },
    /// Two links or two joints share a name.
    #[error("duplicate {element} name `{name}`")]
    DuplicateName {
        /// `link` or `joint`.
        element: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint `{joint}`: its {role} link `{link}` does not exist")]
    UnknownJointLink {
        /// Joint name.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// The links do not form a tree (a link with two parents, no root, or several roots and
    /// no base given).
    #[error("URDF is not a tree: {reason}")]
    NotATree {
        /// What is wrong, naming the links.
        reason: String,
    },
    /// The requested base link does not exist.
    #[error("unknown base link `{link}` (links: {known})")]
    UnknownBaseLink {
        /// The name asked for.
        link: String,
        /// Comma-separated names of the existing links.
        known: String,
    },
    /// The requested tip link (frame) does not exist.
    #[error("unknown tip link `{link}` (links: {known})")]
    UnknownTipLink {
        /// The name asked for.
        link: String,
        /// Comma-separated names of the existing links.
        known: String,
    },
    /// The tip is not below the base in the tree, so there is no serial chain from one to
    /// the other.
    #[error(
        "no chain from base `{base}` down to tip `{tip}`: `{tip}` is not a descendant of `{base}`"
    )]
    NoPath {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// No tip was given and several leaves end equally long chains of moving joints.
    #[error(
        "no tip given and the tip is ambiguous: leaves {} all end {moving_joints} moving joints below `{base}`; choose one as the tip (`--tip` in the CLI)",
        candidates.join(", ")
    )]
    AmbiguousTip {
        /// Base link.
        base: String,
        /// The tied leaf links.
        candidates: Vec<String>,
        /// Number of moving joints on each of their chains.
        moving_joints: usize,
    },
    /// The file has more `<link>` and `<joint>` elements than
    /// [`crate::MAX_URDF_ELEMENTS`], or the chain from base to tip more joints than
    /// [`crate::MAX_CHAIN_JOINTS`].
    #[error("URDF{}: {count} {what}, more than the {max} accepted", file.as_ref().map_or_else(String::new, |p| format!(" `{}`", p.display())))]
    TooLarge {
        /// The file, when read from one.
        file: Option<PathBuf>,
        /// What was counted (`link and joint elements`, `joints in the chain from ...`).
        what: String,
        /// How many there are.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// The chain from base to tip has no moving joint.
    #[error("the chain from `{base}` to `{tip}` has no moving joint")]
    NoMovingJoints {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
}

/// ` (line N)` after a joint's name in a message, or nothing if the line is unknown.
fn at_line(line: Option<u32>) -> String {
    line.map_or_else(String::new, |l| format!(" (line {l})"))
}
