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
    /// Parses one datagram: a JSON object of exactly this schema (keys in any order, JSON
    /// whitespace, escapes, every JSON number form; no unknown, missing or duplicated key;
    /// exactly 25 joints; nothing after the object).
    ///
    /// A reader of this one schema, not serde: the completing frame of a tick is parsed on
    /// the receive → command path, and serde_json's generic deserializer (key strings
    /// matched through visitors, the derive's field machinery) took about 4.5 µs a frame
    /// warm and twice that with cold caches; this reader does the same checks in a
    /// fraction of that. Numbers are read by Clinger's exact fast path, with the standard
    /// library's `f64` parser as the fallback (so correctly rounded), integers by a checked
    /// `u64` fold; a string with an escape is decoded by serde_json. It accepts and rejects
    /// what `serde_json::from_slice::<SensorFrameMsg>` does (the tests compare both on
    /// valid, reformatted and corrupted frames), except next to `f64::MAX`, where
    /// serde_json is not correctly rounded: `1.7976931348623158e308` rounds to `f64::MAX`
    /// and is accepted here, refused as out of range by serde_json.
    ///
    /// # Errors
    /// The field (with the joint's index, e.g. `joints[3].x_m`), the reason and the byte
    /// offset (wrong field, type, joint count, …) when the datagram is not a frame.
    pub fn parse(bytes: &[u8]) -> Result<SensorFrameMsg<'_>, serde_json::Error> {
        FrameReader::new(bytes).frame()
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

/// Exact powers of ten as f64 (10^0 … 10^22; 10^23 is not exact in binary64).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A JSON number as read: its text, sign, and decimal mantissa × 10^exp10 (`mantissa`
/// `None` past 19 digits).
struct Number<'a> {
    token: &'a [u8],
    negative: bool,
    integer: bool,
    mantissa: Option<u64>,
    exp10: i64,
}

impl Number<'_> {
    /// The value, correctly rounded. Clinger's fast path when the mantissa is exact in
    /// binary64 (≤ 2^53) and |exp10| ≤ 22: then `m · 10^e` or `m / 10^−e` is one IEEE
    /// operation on exact operands, so correctly rounded (Clinger 1990, the first step
    /// of the standard library's own parser). Otherwise the standard library's parser on
    /// the text (`None` only if it fails, which the grammar check rules out).
    fn to_f64(&self) -> Option<f64> {
        const EXACT: u64 = 1 << 53;
        if let Some(m) = self.mantissa
            && m <= EXACT
            && (-22..=22).contains(&self.exp10)
        {
            let m = m as f64;
            let v = if self.exp10 >= 0 {
                m * POW10[self.exp10 as usize]
            } else {
                m / POW10[(-self.exp10) as usize]
            };
            return Some(if self.negative { -v } else { v });
        }
        std::str::from_utf8(self.token).ok()?.parse().ok()
    }
}

/// The sensor-frame reader of [`SensorFrameMsg::parse`]: a cursor over the datagram.
struct FrameReader<'a> {
    b: &'a [u8],
    i: usize,
    /// The key whose value is being read (`""` between values), for the errors.
    field: &'static str,
    /// The joint being read, for the errors.
    joint_index: Option<usize>,
}

type ParseResult<T> = Result<T, serde_json::Error>;

impl<'a> FrameReader<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self {
            b,
            i: 0,
            field: "",
            joint_index: None,
        }
    }

    /// An error naming the field (and the joint) being read, and the byte offset.
    fn err(&self, what: &str) -> serde_json::Error {
        let at = self.i;
        let msg = match (self.joint_index, self.field) {
            (Some(k), "") => format!("joints[{k}]: {what} at byte {at}"),
            (Some(k), f) => format!("joints[{k}].{f}: {what} at byte {at}"),
            (None, "") => format!("{what} at byte {at}"),
            (None, f) => format!("{f}: {what} at byte {at}"),
        };
        <serde_json::Error as serde::de::Error>::custom(msg)
    }

    /// An unknown key's error, naming it.
    fn unknown(&self, key: &[u8], expected: &str) -> serde_json::Error {
        let key = String::from_utf8_lossy(key);
        self.err(&format!(
            "unknown field `{key}`, expected one of {expected}"
        ))
    }

    /// The next byte after JSON whitespace (not consumed).
    fn peek(&mut self) -> Option<u8> {
        while let Some(c) = self.b.get(self.i) {
            if matches!(c, b' ' | b'\t' | b'\n' | b'\r') {
                self.i += 1;
            } else {
                return Some(*c);
            }
        }
        None
    }

    fn expect(&mut self, c: u8, what: &str) -> ParseResult<()> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err(what))
        }
    }

    /// A JSON string's raw bytes between the quotes, and whether it holds an escape.
    fn raw_string(&mut self) -> ParseResult<(&'a [u8], bool)> {
        self.expect(b'"', "expected a string")?;
        let start = self.i;
        let mut escaped = false;
        loop {
            match self.b.get(self.i) {
                None => return Err(self.err("unterminated string")),
                Some(b'"') => break,
                Some(b'\\') => {
                    escaped = true;
                    self.i += 2;
                }
                Some(c) if *c < 0x20 => return Err(self.err("control character in a string")),
                Some(_) => self.i += 1,
            }
        }
        let raw = &self.b[start..self.i];
        self.i += 1;
        Ok((raw, escaped))
    }

    /// A JSON string: borrowed without escapes (its UTF-8 checked), else decoded by
    /// serde_json.
    fn string(&mut self) -> ParseResult<Cow<'a, str>> {
        let (raw, escaped) = self.raw_string()?;
        if escaped {
            // The raw bytes with their quotes.
            let quoted = &self.b[self.i - raw.len() - 2..self.i];
            serde_json::from_slice::<String>(quoted)
                .map(Cow::Owned)
                .map_err(|e| self.err(&e.to_string()))
        } else {
            std::str::from_utf8(raw)
                .map(Cow::Borrowed)
                .map_err(|_| self.err("invalid UTF-8 in a string"))
        }
    }

    /// A string compared as bytes (keys and the state): the raw bytes without escapes,
    /// else the decoded text's. Invalid UTF-8 matches no expected name, so it is refused
    /// as an unknown name (serde_json refuses it as invalid UTF-8).
    fn name(&mut self) -> ParseResult<Cow<'a, [u8]>> {
        let (raw, escaped) = self.raw_string()?;
        if escaped {
            let quoted = &self.b[self.i - raw.len() - 2..self.i];
            serde_json::from_slice::<String>(quoted)
                .map(|s| Cow::Owned(s.into_bytes()))
                .map_err(|e| self.err(&e.to_string()))
        } else {
            Ok(Cow::Borrowed(raw))
        }
    }

    /// Skips decimal digits, folding them into `acc` (`acc · 10 + d`, flagged in `overflow`
    /// once past 19 digits); returns how many.
    fn digits(&mut self, acc: &mut u64, overflow: &mut bool) -> i64 {
        let start = self.i;
        while let Some(d) = self.b.get(self.i).filter(|c| c.is_ascii_digit()) {
            match acc
                .checked_mul(10)
                .and_then(|a| a.checked_add(u64::from(d - b'0')))
            {
                Some(a) => *acc = a,
                None => *overflow = true,
            }
            self.i += 1;
        }
        (self.i - start) as i64
    }

    /// A JSON number token (`-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`).
    fn number(&mut self) -> ParseResult<Number<'a>> {
        self.peek();
        let start = self.i;
        let negative = self.b.get(self.i) == Some(&b'-');
        if negative {
            self.i += 1;
        }
        let (mut mantissa, mut overflow) = (0u64, false);
        match self.b.get(self.i) {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => {
                self.digits(&mut mantissa, &mut overflow);
            }
            _ => return Err(self.err("expected a number")),
        }
        let mut integer = !negative;
        let mut exp10: i64 = 0;
        if self.b.get(self.i) == Some(&b'.') {
            self.i += 1;
            integer = false;
            let n = self.digits(&mut mantissa, &mut overflow);
            if n == 0 {
                return Err(self.err("expected a digit after the decimal point"));
            }
            exp10 = -n;
        }
        if matches!(self.b.get(self.i), Some(b'e' | b'E')) {
            self.i += 1;
            integer = false;
            let minus = match self.b.get(self.i) {
                Some(b'-') => {
                    self.i += 1;
                    true
                }
                Some(b'+') => {
                    self.i += 1;
                    false
                }
                _ => false,
            };
            let (mut e, mut e_overflow) = (0u64, false);
            if self.digits(&mut e, &mut e_overflow) == 0 {
                return Err(self.err("expected a digit in the exponent"));
            }
            // Saturating: an exponent past u64 (or i64) must not overflow; any |exp10| of
            // that size is far outside the fast path, so the text goes to std's parser.
            let e = if e_overflow {
                i64::MAX
            } else {
                i64::try_from(e).unwrap_or(i64::MAX)
            };
            exp10 = exp10.saturating_add(if minus { -e } else { e });
        }
        Ok(Number {
            token: &self.b[start..self.i],
            negative,
            integer,
            mantissa: (!overflow).then_some(mantissa),
            exp10,
        })
    }

    fn f64(&mut self) -> ParseResult<f64> {
        let n = self.number()?;
        match n.to_f64() {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.err("number out of range")),
        }
    }

    fn u64(&mut self) -> ParseResult<u64> {
        let n = self.number()?;
        match n.mantissa {
            Some(m) if n.integer => Ok(m),
            Some(_) | None if !n.integer => Err(self.err("expected a non-negative integer")),
            _ => Err(self.err("integer out of range")),
        }
    }

    /// Reads `{"key": value, ...}`, calling `field` for each key (which reads the value).
    fn object(
        &mut self,
        mut field: impl FnMut(&mut Self, &[u8]) -> ParseResult<()>,
    ) -> ParseResult<()> {
        self.expect(b'{', "expected an object")?;
        if self.peek() == Some(b'}') {
            self.i += 1;
            return Ok(());
        }
        loop {
            let key = self.name()?;
            self.expect(b':', "expected ':'")?;
            field(self, &key)?;
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b'}') => {
                    self.i += 1;
                    return Ok(());
                }
                _ => return Err(self.err("expected ',' or '}'")),
            }
        }
    }

    fn joint(&mut self) -> ParseResult<JointMsg> {
        let (mut x, mut y, mut z, mut state) = (None, None, None, None);
        self.object(|r, key| {
            r.field = match key {
                b"x_m" => "x_m",
                b"y_m" => "y_m",
                b"z_m" => "z_m",
                b"state" => "state",
                _ => return Err(r.unknown(key, "x_m, y_m, z_m, state")),
            };
            let dup = match key {
                b"x_m" => x.replace(r.f64()?).is_some(),
                b"y_m" => y.replace(r.f64()?).is_some(),
                b"z_m" => z.replace(r.f64()?).is_some(),
                _ => {
                    let s = match r.name()?.as_ref() {
                        b"tracked" => JointState::Tracked,
                        b"inferred" => JointState::Inferred,
                        b"not_tracked" => JointState::NotTracked,
                        _ => return Err(r.err("expected tracked, inferred or not_tracked")),
                    };
                    state.replace(s).is_some()
                }
            };
            if dup {
                return Err(r.err("duplicate field"));
            }
            r.field = "";
            Ok(())
        })?;
        match (x, y, z, state) {
            (Some(x_m), Some(y_m), Some(z_m), Some(state)) => Ok(JointMsg {
                x_m,
                y_m,
                z_m,
                state,
            }),
            _ => Err(self.err("missing joint field (x_m, y_m, z_m, state)")),
        }
    }

    fn joints(&mut self) -> ParseResult<[JointMsg; BodyJoint::COUNT]> {
        let mut joints = [JointMsg {
            x_m: 0.0,
            y_m: 0.0,
            z_m: 0.0,
            state: JointState::NotTracked,
        }; BodyJoint::COUNT];
        self.expect(b'[', "expected an array")?;
        for (k, j) in joints.iter_mut().enumerate() {
            if k > 0 {
                self.expect(b',', "expected 25 joints")?;
            }
            self.joint_index = Some(k);
            self.field = "";
            *j = self.joint()?;
            self.joint_index = None;
            self.field = "joints";
        }
        self.expect(b']', "expected 25 joints")?;
        Ok(joints)
    }

    fn frame(mut self) -> ParseResult<SensorFrameMsg<'a>> {
        let (mut sensor, mut stamp, mut frame, mut joints) = (None, None, None, None);
        self.object(|r, key| {
            r.field = match key {
                b"sensor" => "sensor",
                b"stamp_s" => "stamp_s",
                b"frame" => "frame",
                b"joints" => "joints",
                _ => return Err(r.unknown(key, "sensor, stamp_s, frame, joints")),
            };
            let dup = match key {
                b"sensor" => sensor.replace(r.string()?).is_some(),
                b"stamp_s" => stamp.replace(r.f64()?).is_some(),
                b"frame" => frame.replace(r.u64()?).is_some(),
                _ => joints.replace(r.joints()?).is_some(),
            };
            if dup {
                return Err(r.err("duplicate field"));
            }
            r.field = "";
            Ok(())
        })?;
        if self.peek().is_some() {
            return Err(self.err("trailing characters"));
        }
        match (sensor, stamp, frame, joints) {
            (Some(sensor), Some(stamp_s), Some(frame), Some(joints)) => Ok(SensorFrameMsg {
                sensor,
                stamp_s,
                frame,
                joints,
            }),
            _ => Err(self.err("missing field (sensor, stamp_s, frame, joints)")),
        }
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

    /// serde_json's reading of the same schema: the reference of the frame reader.
    fn reference(b: &[u8]) -> Result<SensorFrameMsg<'_>, serde_json::Error> {
        serde_json::from_slice(b)
    }

    /// Both readers accept or both reject `b`; accepted, they agree (coordinates to the
    /// ulp: serde_json's float parsing is not always correctly rounded, std's is).
    fn same_as_serde(b: &[u8]) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs());
        match (SensorFrameMsg::parse(b), reference(b)) {
            (Ok(m), Ok(r)) => {
                assert_eq!(m.sensor, r.sensor);
                assert_eq!(m.frame, r.frame);
                assert!(close(m.stamp_s, r.stamp_s));
                for (a, b) in m.joints.iter().zip(&r.joints) {
                    assert_eq!(a.state, b.state);
                    assert!(close(a.x_m, b.x_m) && close(a.y_m, b.y_m) && close(a.z_m, b.z_m));
                }
                true
            }
            (Err(_), Err(_)) => true,
            (m, r) => {
                eprintln!(
                    "disagree on {:?}: reader {:?}, serde {:?}",
                    String::from_utf8_lossy(b),
                    m.err(),
                    r.err()
                );
                false
            }
        }
    }

    #[test]
    fn the_frame_reader_agrees_with_serde_json_on_valid_and_corrupted_frames() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut buf = Vec::new();
        let mut s = skeleton();
        s.positions[3] = Point3::new(-1.25e-7, 3.0, -0.0);
        format_sensor_frame(&mut buf, "sensor_a", 1.7e9 + 0.123, 0, &s);
        let compact = String::from_utf8(buf.clone()).unwrap();
        // Reformatted: pretty (whitespace, newlines), keys reordered (serde_json's Value
        // sorts them), an escaped sensor name, exponents, integers as floats.
        let v: serde_json::Value = serde_json::from_str(&compact).unwrap();
        let pretty = serde_json::to_string_pretty(&v).unwrap();
        let sorted = serde_json::to_string(&v).unwrap();
        let escaped = compact.replace("\"sensor_a\"", "\"sensor\\u005fa\\n\"");
        let forms = [
            compact.clone(),
            pretty,
            sorted,
            escaped,
            compact.replace("\"frame\":0", "\"frame\" : 12345678901234567890"),
            compact.replace("\"frame\":0", "\"frame\":-0"),
            compact.replace(
                "\"stamp_s\":1700000000.123",
                "\"stamp_s\":1.700000000123E+9",
            ),
            format!(" \r\n\t{compact}\n"),
        ];
        for f in &forms {
            assert!(same_as_serde(f.as_bytes()));
        }
        assert!(SensorFrameMsg::parse(forms[3].as_bytes()).unwrap().sensor == "sensor_a\n");
        let junk = b"{}[]:,\"\\-+.eE0123456789 \ttanrufl\xc3\xff\x01";
        let mut disagreements = 0;
        for _ in 0..20_000 {
            let mut b = forms[rng.random_range(0..forms.len())].as_bytes().to_vec();
            for _ in 0..rng.random_range(1..4) {
                let at = rng.random_range(0..b.len());
                match rng.random_range(0..5) {
                    0 => b.truncate(at),
                    1 => {
                        b.remove(at);
                    }
                    2 => b.insert(at, junk[rng.random_range(0..junk.len())]),
                    3 => b[at] = junk[rng.random_range(0..junk.len())],
                    _ => {
                        let end = (at + rng.random_range(1..40)).min(b.len());
                        let piece = b[at..end].to_vec();
                        b.splice(at..at, piece);
                    }
                }
                if b.is_empty() {
                    break;
                }
            }
            if !same_as_serde(&b) {
                disagreements += 1;
            }
        }
        assert_eq!(disagreements, 0);
    }

    #[test]
    fn frame_numbers_are_read_as_the_standard_library_reads_them() {
        use rand::{Rng, SeedableRng};
        // Bit for bit against `str::parse::<f64>` (correctly rounded): the fast path's
        // range (≤ 2^53, |e| ≤ 22), its edges, and the fallback beyond.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut tokens: Vec<String> = [
            "0",
            "-0",
            "0.0",
            "-0.0",
            "1",
            "9007199254740992",
            "9007199254740993",
            "18446744073709551615",
            "18446744073709551616",
            "1e22",
            "1e23",
            "1E-22",
            "1e-23",
            "123456789012345678901234567890",
            "0.1",
            "0.30000000000000004",
            "2.5e-324",
            "1e-400",
            "1.7976931348623157e308",
            "4.9406564584124654e-324",
            "0.000000125",
            "-1.25e+7",
            "1.00000000000000000000000000001",
            // Exponents past u64 (the reader saturates them; no overflow).
            "0.12e-99999999999999999999",
            "1e-99999999999999999999",
            "0e99999999999999999999",
            "-1.5e-99999999999999999999999",
            "0.0000000000000000000001e99999999999999999999999",
        ]
        .iter()
        .map(|t| t.to_string())
        .collect();
        for _ in 0..20_000 {
            let digits: String = (0..rng.random_range(1..21))
                .map(|_| char::from(b'0' + rng.random_range(0..10u8)))
                .collect();
            let digits = digits.trim_start_matches('0');
            let digits = if digits.is_empty() { "0" } else { digits };
            let t = match rng.random_range(0..4) {
                0 => {
                    let v = f64::from_bits(rng.random::<u64>());
                    if v.is_finite() {
                        format!("{v}")
                    } else {
                        "1".into()
                    }
                }
                1 => format!(
                    "{:e}",
                    rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-30..30))
                ),
                2 => {
                    let cut = rng.random_range(0..digits.len());
                    if cut == 0 {
                        digits.to_string()
                    } else {
                        format!("{}.{}", &digits[..cut], &digits[cut..])
                    }
                }
                _ => format!("-{digits}e{}", rng.random_range(-40..40)),
            };
            tokens.push(t);
        }
        for t in &tokens {
            let mut r = FrameReader::new(t.as_bytes());
            let n = r.number().unwrap_or_else(|e| panic!("{t}: {e}"));
            assert_eq!(r.i, t.len(), "{t}: the whole token");
            let std = t.parse::<f64>().unwrap();
            assert_eq!(n.to_f64().map(f64::to_bits), Some(std.to_bits()), "{t}");
            let int = t.parse::<u64>().ok();
            let mut r = FrameReader::new(t.as_bytes());
            assert_eq!(r.u64().ok(), int, "{t} as u64");
        }
    }

    #[test]
    fn huge_exponents_read_as_the_standard_library_reads_them_or_are_refused() {
        // Beyond f64: refused as out of range (serde_json refuses them too); to zero: 0.
        for t in ["1e99999999999999999999", "-1e+99999999999999999999"] {
            let mut r = FrameReader::new(t.as_bytes());
            let e = r.f64().unwrap_err().to_string();
            assert!(e.contains("number out of range"), "{t}: {e}");
        }
        for t in [
            "0.12e-99999999999999999999",
            "0e99999999999999999999",
            "-1.5e-99999999999999999999999",
        ] {
            let mut r = FrameReader::new(t.as_bytes());
            let v = r.f64().unwrap_or_else(|e| panic!("{t}: {e}"));
            assert_eq!(v.to_bits(), t.parse::<f64>().unwrap().to_bits(), "{t}");
        }
        // In a whole datagram: refused or read as serde_json does, never a panic.
        let mut buf = Vec::new();
        format_sensor_frame(&mut buf, "a", 1.5, 1, &skeleton());
        let text = String::from_utf8(buf).unwrap();
        for t in ["0.12e-99999999999999999999", "1e99999999999999999999"] {
            let f = text.replace("\"stamp_s\":1.5", &format!("\"stamp_s\":{t}"));
            assert!(same_as_serde(f.as_bytes()), "{t}");
        }
    }

    /// The test frame as text, with `from` replaced by `to` (exactly once).
    fn edited(from: &str, to: &str) -> String {
        let mut buf = Vec::new();
        format_sensor_frame(&mut buf, "a", 1.5, 1, &skeleton());
        let text = String::from_utf8(buf).unwrap();
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    }

    #[test]
    fn errors_name_the_field_and_the_joint() {
        let e = |f: String| SensorFrameMsg::parse(f.as_bytes()).unwrap_err().to_string();
        let first_x = "{\"x_m\":0,";
        let m = e(edited("\"stamp_s\":1.5", "\"stamp_s\":1e400"));
        assert!(m.starts_with("stamp_s: number out of range at byte"), "{m}");
        let m = e(edited("\"frame\":1", "\"frame\":1.5"));
        assert!(
            m.starts_with("frame: expected a non-negative integer"),
            "{m}"
        );
        let m = e(edited("\"frame\":1", "\"frame\":18446744073709551616"));
        assert!(m.starts_with("frame: integer out of range"), "{m}");
        let m = e(edited(first_x, "{\"x_m\":-1e999,"));
        assert!(m.starts_with("joints[0].x_m: number out of range"), "{m}");
        let m = e(edited("\"state\":\"not_tracked\"", "\"state\":\"seen\""));
        assert!(m.starts_with("joints[2].state: expected tracked"), "{m}");
        let m = e(edited(first_x, "{\"w_m\":0,"));
        assert!(m.starts_with("joints[0]: unknown field `w_m`"), "{m}");
        let m = e(edited("\"frame\"", "\"frames\""));
        assert!(m.starts_with("unknown field `frames`"), "{m}");
        let m = e(edited("\"sensor\":\"a\"", "\"sensor\":\"\\x\""));
        assert!(m.starts_with("sensor: invalid escape"), "{m}");
    }

    #[test]
    fn explicit_corruptions_are_refused_or_read_as_documented() {
        let joint = "{\"x_m\":0,\"y_m\":0,\"z_m\":0,\"state\":\"tracked\"}";
        let refused = [
            // A 26th joint.
            edited("}]}", &format!("}},{joint}]}}")),
            // A joint's field twice, and written once escaped.
            edited("{\"x_m\":0,", "{\"x_m\":0,\"x_m\":0,"),
            edited("{\"x_m\":0,", "{\"x_m\":0,\"x\\u005fm\":0,"),
            // A top-level field twice, once escaped.
            edited("\"frame\":1", "\"frame\":1,\"fr\\u0061me\":1"),
            // A byte-order mark.
            format!("\u{feff}{}", edited("", "")),
            edited("\"stamp_s\":1.5", "\"stamp_s\":NaN"),
            edited("\"stamp_s\":1.5", "\"stamp_s\":1."),
            edited("\"stamp_s\":1.5", "\"stamp_s\":-"),
            edited("\"stamp_s\":1.5", "\"stamp_s\":01"),
            edited("\"stamp_s\":1.5", "\"stamp_s\":.5"),
            edited("\"stamp_s\":1.5", "\"stamp_s\":+1"),
            // Trailing commas: in the object, in the joints, in a joint.
            edited("]}", "],}"),
            edited("}]}", "},]}"),
            edited("\"tracked\"}", "\"tracked\",}"),
        ];
        for f in &refused {
            assert!(SensorFrameMsg::parse(f.as_bytes()).is_err(), "{f}");
            assert!(same_as_serde(f.as_bytes()), "{f}");
        }
        // Accepted number forms.
        for (from, to) in [
            ("\"stamp_s\":1.5", "\"stamp_s\":-0"),
            ("\"stamp_s\":1.5", "\"stamp_s\":1E0"),
            ("\"stamp_s\":1.5", "\"stamp_s\":0.5e-0"),
        ] {
            let f = edited(from, to);
            assert!(SensorFrameMsg::parse(f.as_bytes()).is_ok(), "{f}");
            assert!(same_as_serde(f.as_bytes()), "{f}");
        }
        // Next to f64::MAX the reader is correctly rounded and serde_json is not.
        let f = edited("\"stamp_s\":1.5", "\"stamp_s\":1.7976931348623158e308");
        assert_eq!(
            SensorFrameMsg::parse(f.as_bytes()).unwrap().stamp_s,
            f64::MAX
        );
        assert!(reference(f.as_bytes()).is_err());
    }

    #[test]
    fn robot_state_parses_and_rejects_wrong_lengths() {
        let ok = br#"{"stamp_s": 1.0, "q_rad": [0,0,0,0,0,0,0.5]}"#;
        assert_eq!(RobotStateMsg::parse(ok).unwrap().q_rad[6], 0.5);
        assert!(RobotStateMsg::parse(br#"{"stamp_s": 1.0, "q_rad": [0,0]}"#).is_none());
    }
}
