//! The Kinect v2 body model: 25 joints, their tracking states, skeleton frames and tracks.
//!
//! Joint names and order are the Kinect v2 SDK 2.0 `JointType` enum (Microsoft, Kinect for
//! Windows SDK 2.0, `JointType` 0 = SpineBase … 24 = ThumbRight); tracking states are the SDK's
//! `NotTracked = 0, Inferred = 1, Tracked = 2`. A joint that a source does not provide is
//! [`TrackingState::NotTracked`]; its position is then meaningless (kept at the origin) and
//! must never be used.

use crate::math::Point3;
use crate::time::TimeNs;

/// One of the 25 Kinect v2 body joints, in SDK order (the discriminant is the SDK index).
#[allow(missing_docs)] // The names are the SDK's and self-explanatory.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum BodyJoint {
    SpineBase = 0,
    SpineMid = 1,
    Neck = 2,
    Head = 3,
    ShoulderLeft = 4,
    ElbowLeft = 5,
    WristLeft = 6,
    HandLeft = 7,
    ShoulderRight = 8,
    ElbowRight = 9,
    WristRight = 10,
    HandRight = 11,
    HipLeft = 12,
    KneeLeft = 13,
    AnkleLeft = 14,
    FootLeft = 15,
    HipRight = 16,
    KneeRight = 17,
    AnkleRight = 18,
    FootRight = 19,
    SpineShoulder = 20,
    HandTipLeft = 21,
    ThumbLeft = 22,
    HandTipRight = 23,
    ThumbRight = 24,
}

impl BodyJoint {
    /// Number of joints (25).
    pub const COUNT: usize = 25;

    /// All joints in SDK order.
    pub const ALL: [BodyJoint; 25] = [
        BodyJoint::SpineBase,
        BodyJoint::SpineMid,
        BodyJoint::Neck,
        BodyJoint::Head,
        BodyJoint::ShoulderLeft,
        BodyJoint::ElbowLeft,
        BodyJoint::WristLeft,
        BodyJoint::HandLeft,
        BodyJoint::ShoulderRight,
        BodyJoint::ElbowRight,
        BodyJoint::WristRight,
        BodyJoint::HandRight,
        BodyJoint::HipLeft,
        BodyJoint::KneeLeft,
        BodyJoint::AnkleLeft,
        BodyJoint::FootLeft,
        BodyJoint::HipRight,
        BodyJoint::KneeRight,
        BodyJoint::AnkleRight,
        BodyJoint::FootRight,
        BodyJoint::SpineShoulder,
        BodyJoint::HandTipLeft,
        BodyJoint::ThumbLeft,
        BodyJoint::HandTipRight,
        BodyJoint::ThumbRight,
    ];

    /// The SDK index (0..25).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The joint with SDK index `i`, if `i < 25`.
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }

    /// The SDK name, as used in skeleton-track CSV headers (`HandRight`).
    pub fn name(self) -> &'static str {
        match self {
            BodyJoint::SpineBase => "SpineBase",
            BodyJoint::SpineMid => "SpineMid",
            BodyJoint::Neck => "Neck",
            BodyJoint::Head => "Head",
            BodyJoint::ShoulderLeft => "ShoulderLeft",
            BodyJoint::ElbowLeft => "ElbowLeft",
            BodyJoint::WristLeft => "WristLeft",
            BodyJoint::HandLeft => "HandLeft",
            BodyJoint::ShoulderRight => "ShoulderRight",
            BodyJoint::ElbowRight => "ElbowRight",
            BodyJoint::WristRight => "WristRight",
            BodyJoint::HandRight => "HandRight",
            BodyJoint::HipLeft => "HipLeft",
            BodyJoint::KneeLeft => "KneeLeft",
            BodyJoint::AnkleLeft => "AnkleLeft",
            BodyJoint::FootLeft => "FootLeft",
            BodyJoint::HipRight => "HipRight",
            BodyJoint::KneeRight => "KneeRight",
            BodyJoint::AnkleRight => "AnkleRight",
            BodyJoint::FootRight => "FootRight",
            BodyJoint::SpineShoulder => "SpineShoulder",
            BodyJoint::HandTipLeft => "HandTipLeft",
            BodyJoint::ThumbLeft => "ThumbLeft",
            BodyJoint::HandTipRight => "HandTipRight",
            BodyJoint::ThumbRight => "ThumbRight",
        }
    }

    /// Parses an SDK name (exact, case-sensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|j| j.name() == name)
    }

    /// The same joint on the other side of the body (`HandRight` ↔ `HandLeft`); joints on
    /// the midline map to themselves. Used for left/right swap handling.
    pub fn mirrored(self) -> Self {
        use BodyJoint::*;
        match self {
            ShoulderLeft => ShoulderRight,
            ElbowLeft => ElbowRight,
            WristLeft => WristRight,
            HandLeft => HandRight,
            HipLeft => HipRight,
            KneeLeft => KneeRight,
            AnkleLeft => AnkleRight,
            FootLeft => FootRight,
            HandTipLeft => HandTipRight,
            ThumbLeft => ThumbRight,
            ShoulderRight => ShoulderLeft,
            ElbowRight => ElbowLeft,
            WristRight => WristLeft,
            HandRight => HandLeft,
            HipRight => HipLeft,
            KneeRight => KneeLeft,
            AnkleRight => AnkleLeft,
            FootRight => FootLeft,
            HandTipRight => HandTipLeft,
            ThumbRight => ThumbLeft,
            other => other,
        }
    }
}

/// The 24 bones of the Kinect v2 SDK sample `BodyBasics` (`DrawBody`), as (parent, child).
pub const KINECT_V2_BONES: [(BodyJoint, BodyJoint); 24] = {
    use BodyJoint::*;
    [
        (Head, Neck),
        (Neck, SpineShoulder),
        (SpineShoulder, SpineMid),
        (SpineMid, SpineBase),
        (SpineShoulder, ShoulderRight),
        (SpineShoulder, ShoulderLeft),
        (SpineBase, HipRight),
        (SpineBase, HipLeft),
        (ShoulderRight, ElbowRight),
        (ElbowRight, WristRight),
        (WristRight, HandRight),
        (HandRight, HandTipRight),
        (WristRight, ThumbRight),
        (ShoulderLeft, ElbowLeft),
        (ElbowLeft, WristLeft),
        (WristLeft, HandLeft),
        (HandLeft, HandTipLeft),
        (WristLeft, ThumbLeft),
        (HipRight, KneeRight),
        (KneeRight, AnkleRight),
        (AnkleRight, FootRight),
        (HipLeft, KneeLeft),
        (KneeLeft, AnkleLeft),
        (AnkleLeft, FootLeft),
    ]
};

/// How a sensor saw a joint (Kinect v2 SDK `TrackingState`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
#[repr(u8)]
pub enum TrackingState {
    /// Not seen and not estimated; the position must not be used.
    #[default]
    NotTracked = 0,
    /// Estimated by the sensor's body model (occluded or uncertain).
    Inferred = 1,
    /// Measured.
    Tracked = 2,
}

impl TrackingState {
    /// From the SDK code 0, 1, 2.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::NotTracked),
            1 => Some(Self::Inferred),
            2 => Some(Self::Tracked),
            _ => None,
        }
    }

    /// The SDK code 0, 1, 2.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// True for `Inferred` and `Tracked`: the position may be used.
    pub fn is_usable(self) -> bool {
        self != Self::NotTracked
    }
}

/// One body frame: 25 joint positions with their tracking states, valid at `time`.
///
/// The frame of the positions is the one the owner names (`skeleton_in_sensor_a`,
/// `skeleton_in_world`); this type does not carry it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Skeleton {
    /// Time of validity.
    pub time: TimeNs,
    /// Joint positions (m), indexed by [`BodyJoint::index`].
    pub positions: [Point3; BodyJoint::COUNT],
    /// Tracking state per joint, indexed by [`BodyJoint::index`].
    pub states: [TrackingState; BodyJoint::COUNT],
}

impl Default for Skeleton {
    fn default() -> Self {
        Self::empty(TimeNs(0))
    }
}

impl Skeleton {
    /// A skeleton at `time` with every joint not tracked.
    pub fn empty(time: TimeNs) -> Self {
        Self {
            time,
            positions: [Point3::origin(); BodyJoint::COUNT],
            states: [TrackingState::NotTracked; BodyJoint::COUNT],
        }
    }

    /// Position of `joint` (meaningless when its state is `NotTracked`).
    pub fn position(&self, joint: BodyJoint) -> Point3 {
        self.positions[joint.index()]
    }

    /// Tracking state of `joint`.
    pub fn state(&self, joint: BodyJoint) -> TrackingState {
        self.states[joint.index()]
    }

    /// Position of `joint` if it is usable (tracked or inferred).
    pub fn usable(&self, joint: BodyJoint) -> Option<Point3> {
        self.state(joint).is_usable().then(|| self.position(joint))
    }

    /// Sets `joint` to `position` with `state`.
    pub fn set(&mut self, joint: BodyJoint, position: Point3, state: TrackingState) {
        self.positions[joint.index()] = position;
        self.states[joint.index()] = state;
    }

    /// This skeleton with every position mapped by `target_from_source` (states unchanged).
    pub fn transformed(&self, target_from_source: &crate::Pose) -> Self {
        let mut out = *self;
        for p in out.positions.iter_mut() {
            *p = target_from_source * *p;
        }
        out
    }
}

/// A time series of skeletons of one person from one source, with the source's metadata.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SkeletonTrack {
    /// A short name for reports (usually the file stem).
    pub name: String,
    /// `key: value` metadata (source, license, sensor, frame …), in file order.
    pub metadata: Vec<(String, String)>,
    /// Frames with strictly increasing `time` (readers check this).
    pub frames: Vec<Skeleton>,
}

impl SkeletonTrack {
    /// Duration from the first to the last frame, in seconds (0 for fewer than two frames).
    pub fn duration_secs(&self) -> f64 {
        match (self.frames.first(), self.frames.last()) {
            (Some(a), Some(b)) => (b.time.0 - a.time.0) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// The value of metadata key `key`, if present.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_round_trip() {
        for (i, j) in BodyJoint::ALL.iter().enumerate() {
            assert_eq!(j.index(), i);
            assert_eq!(BodyJoint::from_index(i), Some(*j));
            assert_eq!(BodyJoint::from_name(j.name()), Some(*j));
            assert_eq!(j.mirrored().mirrored(), *j);
        }
        assert_eq!(BodyJoint::from_index(25), None);
        assert_eq!(BodyJoint::HandRight.index(), 11);
        assert_eq!(BodyJoint::from_name("handright"), None);
    }

    #[test]
    fn bones_form_a_tree_over_all_joints() {
        // 24 bones over 25 joints, every joint reached from SpineBase.
        let mut reached = [false; 25];
        reached[0] = true;
        for _ in 0..25 {
            for (a, b) in KINECT_V2_BONES {
                if reached[a.index()] || reached[b.index()] {
                    reached[a.index()] = true;
                    reached[b.index()] = true;
                }
            }
        }
        assert!(reached.iter().all(|r| *r));
    }

    #[test]
    fn tracking_codes() {
        for c in 0..3u8 {
            assert_eq!(TrackingState::from_code(c).map(|s| s.code()), Some(c));
        }
        assert_eq!(TrackingState::from_code(3), None);
        assert!(!TrackingState::NotTracked.is_usable());
    }
}
