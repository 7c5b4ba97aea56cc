//! The datagram formats: one JSON object per UDP datagram (`docs/live.md`).
//!
//! - Sensor frame (sensor → `handover live --listen`):
//!   `{"sensor": "sensor_a", "stamp_s": 12.345, "frame": 17, "joints": [{"x_m", "y_m", "z_m", "state"} × 25]}`,
//!   joints in the Kinect v2 order, in that sensor's camera space (m), `state` one of
//!   `tracked`, `inferred`, `not_tracked`.
//! - Robot command (`handover live` → `--robot-udp`):
//!   `{"stamp_s", "q_rad": [7], "qd_rad_s": [7], "tool_m": [3], "status", "phase"}`.
//! - Robot state (robot → `--robot-state-listen`): `{"stamp_s", "q_rad": [7]}`.
//!
//! Parsing borrows from the datagram and fills fixed-size arrays, so it does not allocate
//! for a well-formed frame whose sensor name has no JSON escapes; formatting writes into a
//! caller's reused buffer.

use std::borrow::Cow;
use std::io::Write as _;

use handover_core::{BodyJoint, Point3, Skeleton, TimeNs, TrackingState};
use serde::{Deserialize, Serialize};

/// Largest accepted datagram (bytes); a larger one is dropped as `oversized`. A 25-joint
/// frame takes about 2 KB.
pub const MAX_DATAGRAM_BYTES: usize = 8192;

/// Number of joints of the robot the datagrams describe (7, as the LBR iiwa and FRI).
pub const ROBOT_DOF: usize = 7;

/// Tracking state of a joint in a datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointState {
    /// Tracked by the sensor.
    Tracked,
    /// Inferred by the sensor's body tracker.
    Inferred,
    /// Not tracked (the position is meaningless).
    NotTracked,
}

impl From<JointState> for TrackingState {
    fn from(s: JointState) -> Self {
        match s {
            JointState::Tracked => TrackingState::Tracked,
            JointState::Inferred => TrackingState::Inferred,
            JointState::NotTracked => TrackingState::NotTracked,
        }
    }
}

impl From<TrackingState> for JointState {
    fn from(s: TrackingState) -> Self {
        match s {
            TrackingState::Tracked => JointState::Tracked,
            TrackingState::Inferred => JointState::Inferred,
            TrackingState::NotTracked => JointState::NotTracked,
        }
    }
}

/// One joint of a sensor frame, in the sensor's camera space (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointMsg {
    /// x (m), to the sensor's left.
    pub x_m: f64,
    /// y (m), up.
    pub y_m: f64,
    /// z (m), away from the sensor.
    pub z_m: f64,
    /// Tracking state.
    pub state: JointState,
}

/// One skeleton frame of one sensor, as sent in one datagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFrameMsg<'a> {
    /// Sensor name, as in the `[sensors.<name>.world_from_sensor]` table of the calibration.
    #[serde(borrow)]
    pub sensor: Cow<'a, str>,
    /// Sender's time of the frame (s), on the sender's clock.
    pub stamp_s: f64,
    /// Frame number, increasing per sensor.
    pub frame: u64,
    /// The 25 joints in the Kinect v2 order.
    pub joints: [JointMsg; BodyJoint::COUNT],
}

impl SensorFrameMsg<'_> {
    /// Parses one datagram.
    ///
    /// # Errors
    /// The JSON error (wrong field, type, joint count, …) when the datagram is not a frame.
    pub fn parse(bytes: &[u8]) -> Result<SensorFrameMsg<'_>, serde_json::Error> {
        serde_json::from_slice(bytes)
    }

    /// True if every coordinate and the stamp are finite.
    ///
    /// Also false when a coordinate lies beyond
    /// [`handover_core::input_limits::MAX_ABS_COORDINATE_M`] (±100 m, the bound every
    /// recording reader applies): such a frame is dropped as `malformed`. The stamp is
    /// only required to be finite (senders may stamp with UNIX time).
    pub fn is_finite(&self) -> bool {
        use handover_core::input_limits::MAX_ABS_COORDINATE_M;
        let ok = |v: f64| v.is_finite() && v.abs() <= MAX_ABS_COORDINATE_M;
        self.stamp_s.is_finite()
            && self
                .joints
                .iter()
                .all(|j| ok(j.x_m) && ok(j.y_m) && ok(j.z_m))
    }

    /// The frame as a skeleton in the sensor's frame, valid at `time`.
    pub fn skeleton(&self, time: TimeNs) -> Skeleton {
        let mut s = Skeleton::empty(time);
        for (i, j) in self.joints.iter().enumerate() {
            s.positions[i] = Point3::new(j.x_m, j.y_m, j.z_m);
            s.states[i] = j.state.into();
        }
        s
    }
}

/// Writes the sensor-frame datagram of `skeleton_in_sensor` into `buf` (cleared first).
pub fn format_sensor_frame(
    buf: &mut Vec<u8>,
    sensor: &str,
    stamp_s: f64,
    frame: u64,
    skeleton_in_sensor: &Skeleton,
) {
    buf.clear();
    // Writing into a Vec cannot fail.
    let _ = write!(buf, "{{\"sensor\":");
    let _ = serde_json::to_writer(&mut *buf, sensor);
    let _ = write!(buf, ",\"stamp_s\":{stamp_s},\"frame\":{frame},\"joints\":[");
    for i in 0..BodyJoint::COUNT {
        let p = skeleton_in_sensor.positions[i];
        let state = match skeleton_in_sensor.states[i] {
            TrackingState::Tracked => "tracked",
            TrackingState::Inferred => "inferred",
            TrackingState::NotTracked => "not_tracked",
        };
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(
            buf,
            "{sep}{{\"x_m\":{},\"y_m\":{},\"z_m\":{},\"state\":\"{state}\"}}",
            finite_or_zero(p.x),
            finite_or_zero(p.y),
            finite_or_zero(p.z)
        );
    }
    let _ = write!(buf, "]}}");
}

/// JSON has no NaN: a non-finite coordinate (of a not-tracked joint) is written as 0.
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

/// One robot command, as sent in one datagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotCommandMsg {
    /// Time the setpoint is for (s, the live loop's clock).
    pub stamp_s: f64,
    /// Joint position setpoint (rad).
    pub q_rad: [f64; ROBOT_DOF],
    /// Joint velocity setpoint (rad/s).
    pub qd_rad_s: [f64; ROBOT_DOF],
    /// Tool (flange) position of the setpoint in F_R (m).
    pub tool_m: [f64; 3],
    /// The controller's status (`ControlStatus` name, or `shutdown` while the loop stops).
    pub status: String,
    /// The hand-over phase (`HandOverPhase` name).
    pub phase: String,
}

/// Writes a robot-command datagram into `buf` (cleared first). Does not allocate once `buf`
/// has grown to a command's size.
pub fn format_robot_command(
    buf: &mut Vec<u8>,
    stamp_s: f64,
    q_rad: &[f64; ROBOT_DOF],
    qd_rad_s: &[f64; ROBOT_DOF],
    tool_m: &[f64; 3],
    status: &str,
    phase: &str,
) {
    // On the receive → command path: plain byte copies and serde_json's float writer
    // (shortest round-trip digits, several times cheaper than `core::fmt`'s `Display`
    // for f64); `status` and `phase` are the enums' plain names (no JSON escapes needed).
    buf.clear();
    buf.extend_from_slice(b"{\"stamp_s\":");
    write_f64(buf, stamp_s);
    buf.extend_from_slice(b",\"q_rad\":");
    write_array(buf, q_rad);
    buf.extend_from_slice(b",\"qd_rad_s\":");
    write_array(buf, qd_rad_s);
    buf.extend_from_slice(b",\"tool_m\":");
    write_array(buf, tool_m);
    buf.extend_from_slice(b",\"status\":\"");
    buf.extend_from_slice(status.as_bytes());
    buf.extend_from_slice(b"\",\"phase\":\"");
    buf.extend_from_slice(phase.as_bytes());
    buf.extend_from_slice(b"\"}");
}

/// Writes `v` as a JSON number (0 if not finite: JSON has no NaN).
fn write_f64(buf: &mut Vec<u8>, v: f64) {
    // Writing into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *buf, &finite_or_zero(v));
}

fn write_array(buf: &mut Vec<u8>, values: &[f64]) {
    buf.push(b'[');
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        write_f64(buf, *v);
    }
    buf.push(b']');
}

/// The robot's measured state, as received in one datagram.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotStateMsg {
    /// Robot's time of the measurement (s).
    pub stamp_s: f64,
    /// Measured joint positions (rad).
    pub q_rad: [f64; ROBOT_DOF],
}

impl RobotStateMsg {
    /// Parses one datagram; `None` unless it is a state with finite values.
    pub fn parse(bytes: &[u8]) -> Option<Self> {
        let m: Self = serde_json::from_slice(bytes).ok()?;
        (m.stamp_s.is_finite() && m.q_rad.iter().all(|q| q.is_finite())).then_some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skeleton() -> Skeleton {
        let mut s = Skeleton::empty(TimeNs(0));
        for (i, j) in BodyJoint::ALL.iter().enumerate() {
            let state = match i % 3 {
                0 => TrackingState::Tracked,
                1 => TrackingState::Inferred,
                _ => TrackingState::NotTracked,
            };
            s.set(
                *j,
                Point3::new(0.1 * i as f64, -0.25, 2.0 + 1e-3 * i as f64),
                state,
            );
        }
        s
    }

    #[test]
    fn sensor_frame_round_trip_keeps_every_joint() {
        let s = skeleton();
        let mut buf = Vec::new();
        format_sensor_frame(&mut buf, "sensor_a", 12.345, 17, &s);
        assert!(buf.len() < MAX_DATAGRAM_BYTES);
        let m = SensorFrameMsg::parse(&buf).unwrap();
        assert_eq!(m.sensor, "sensor_a");
        assert!(matches!(m.sensor, Cow::Borrowed(_)), "the name is borrowed");
        assert_eq!(m.stamp_s, 12.345);
        assert_eq!(m.frame, 17);
        let back = m.skeleton(TimeNs(5));
        // serde_json parses to within an ulp or so (its fast path is not exactly
        // round-trip).
        for (a, b) in back.positions.iter().zip(&s.positions) {
            assert!((a - b).norm() < 1e-12);
        }
        assert_eq!(back.states, s.states);
        assert_eq!(back.time, TimeNs(5));
    }

    #[test]
    fn the_issue_example_fields_parse_and_wrong_frames_do_not() {
        let joint = r#"{"x_m": 0.1, "y_m": 0.2, "z_m": 2.0, "state": "tracked"}"#;
        let joints = vec![joint; 25].join(",");
        let ok = format!(
            r#"{{"sensor": "sensor_a", "stamp_s": 12.345, "frame": 17, "joints": [{joints}]}}"#
        );
        assert!(SensorFrameMsg::parse(ok.as_bytes()).is_ok());
        let short = vec![joint; 24].join(",");
        let bad = format!(r#"{{"sensor": "a", "stamp_s": 1, "frame": 1, "joints": [{short}]}}"#);
        assert!(SensorFrameMsg::parse(bad.as_bytes()).is_err(), "24 joints");
        let bad_state = ok.replace("\"tracked\"", "\"seen\"");
        assert!(SensorFrameMsg::parse(bad_state.as_bytes()).is_err());
        let extra = ok.replace("\"frame\"", "\"extra\": 1, \"frame\"");
        assert!(SensorFrameMsg::parse(extra.as_bytes()).is_err());
        assert!(SensorFrameMsg::parse(b"\xff\x00junk").is_err());
    }

    #[test]
    fn coordinates_beyond_100_m_make_a_frame_unusable() {
        let frame = |z: &str| {
            let joint = format!(r#"{{"x_m": 0.1, "y_m": 0.2, "z_m": {z}, "state": "tracked"}}"#);
            let joints = vec![joint; 25].join(",");
            format!(r#"{{"sensor": "a", "stamp_s": 1.7e9, "frame": 1, "joints": [{joints}]}}"#)
        };
        let m = |z: &str| {
            SensorFrameMsg::parse(frame(z).as_bytes())
                .unwrap()
                .is_finite()
        };
        assert!(m("2.0"), "a frame stamped with UNIX time is usable");
        assert!(m("100.0") && m("-100.0"));
        assert!(!m("100.5") && !m("-1e300"), "beyond ±100 m");
    }

    #[test]
    fn robot_command_is_the_documented_json() {
        let mut buf = Vec::new();
        let q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];
        let qd = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.5];
        format_robot_command(
            &mut buf,
            3.5,
            &q,
            &qd,
            &[0.5, 0.0, 1.0],
            "following",
            "approach",
        );
        let m: RobotCommandMsg = serde_json::from_slice(&buf).unwrap();
        assert_eq!(m.q_rad, q);
        assert_eq!(m.qd_rad_s, qd);
        assert_eq!(m.tool_m, [0.5, 0.0, 1.0]);
        assert_eq!(
            (m.status.as_str(), m.phase.as_str()),
            ("following", "approach")
        );
        let cap = buf.capacity();
        format_robot_command(
            &mut buf,
            3.5,
            &q,
            &qd,
            &[0.5, 0.0, 1.0],
            "following",
            "approach",
        );
        assert_eq!(buf.capacity(), cap, "the buffer is reused");
    }

    #[test]
    fn robot_command_numbers_read_back_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        // The text of each number, read by the standard library's parser (an independent
        // reference), is the value written; non-finite values are written as 0.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut buf = Vec::new();
        let special = [
            0.0,
            -0.0,
            1e-7,
            -1e300,
            f64::MIN_POSITIVE / 4.0,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            0.1 + 0.2,
            1.0,
            -3.0,
            1e21,
            123_456_789.125,
        ];
        for round in 0..300 {
            let mut q = [0.0; ROBOT_DOF];
            let mut qd = [0.0; ROBOT_DOF];
            for (i, v) in q.iter_mut().chain(qd.iter_mut()).enumerate() {
                *v = if round == 0 {
                    special[i % special.len()]
                } else {
                    let e: i32 = rng.random_range(-12..12);
                    rng.random_range(-1.0..1.0) * 10f64.powi(e)
                };
            }
            let tool = [q[0], qd[1], -q[2]];
            let stamp = rng.random_range(0.0..2e9);
            format_robot_command(&mut buf, stamp, &q, &qd, &tool, "stale_input", "hold");
            let text = std::str::from_utf8(&buf).unwrap();
            let array = |key: &str| -> Vec<f64> {
                let start = text.find(&format!("\"{key}\":[")).unwrap() + key.len() + 4;
                let end = start + text[start..].find(']').unwrap();
                text[start..end]
                    .split(',')
                    .map(|t| t.parse::<f64>().unwrap())
                    .collect()
            };
            let expect = |v: &[f64]| -> Vec<u64> {
                v.iter()
                    .map(|x| if x.is_finite() { *x } else { 0.0 }.to_bits())
                    .collect()
            };
            let bits = |v: Vec<f64>| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
            assert_eq!(bits(array("q_rad")), expect(&q), "{text}");
            assert_eq!(bits(array("qd_rad_s")), expect(&qd), "{text}");
            assert_eq!(bits(array("tool_m")), expect(&tool), "{text}");
            let m: RobotCommandMsg = serde_json::from_slice(&buf).unwrap();
            assert!((m.stamp_s - stamp).abs() <= stamp * 1e-15);
            assert_eq!(
                (m.status.as_str(), m.phase.as_str()),
                ("stale_input", "hold")
            );
        }
    }

    #[test]
    fn robot_state_parses_and_rejects_wrong_lengths() {
        let ok = br#"{"stamp_s": 1.0, "q_rad": [0,0,0,0,0,0,0.5]}"#;
        assert_eq!(RobotStateMsg::parse(ok).unwrap().q_rad[6], 0.5);
        assert!(RobotStateMsg::parse(br#"{"stamp_s": 1.0, "q_rad": [0,0]}"#).is_none());
    }
}
