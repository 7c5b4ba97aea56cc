//! The live loop: sensor frames in, the offline pipeline's fusion and controller
//! ([`handover_sim::TickCore`]), commands out at the robot rate.
//!
//! # Sensor ticks
//! A sensor tick (fusion → hand target and body capsules → controller → servo model) runs
//! when new frames are in (`T` = the sensor period, `1 / rate_hz` of the scenario):
//! - as soon as every *live* sensor (one that delivered a frame within `2 T`) has a new
//!   frame, but not sooner than `T/2` after the previous tick (a burst is merged: the newest
//!   frame of each sensor is used, the older ones count as `late`);
//! - or `T/2` after the oldest new frame, with the frames there are (one sensor lost or
//!   late: single-sensor fusion, with its larger σ);
//! - or, with no new frame at all, `1.25 T` after the previous tick (a timer tick: the
//!   fusion has nothing fresh, its status is `stale`, the controller brakes with
//!   `stale_input`). The watchdog's "no fresh frame for 2 periods" is thus met early: the
//!   first braking tick comes `1.25 T` after the last frames, and the stop ramp brings the
//!   tool to ≤ 0.05 m/s within two ticks.
//!
//! A tick's time is the receive time of the newest frame it uses (the timer tick's: now).
//! A frame's time of validity is its receive time on this loop's clock; the sender's
//! `stamp_s` only enters the latency statistics and the `late` test (sender clocks are not
//! assumed to be synchronised: a frame is late when its `receive − stamp` exceeds the
//! smallest one seen from that sensor by more than `late_after_s`).
//!
//! # The robot
//! Each tick the servo model ([`handover_robot::FirstOrderServo`], its stop ramp while
//! braking) predicts the arm one period ahead, from `(q_k, q̇_k)` to `(q_{k+1}, q̇_{k+1})`.
//! The command stream (`robot_rate_hz`, default 250 Hz) follows the cubic Hermite curve
//! between the two (positions and velocities match at both ends), each command holding the
//! setpoint one robot period ahead of its send time; past the end the setpoint holds
//! `q_{k+1}` at rest. A tick's first command is sent at once (it is what
//! `receive_to_command_us` measures), the others on the fixed schedule (what the period
//! jitter measures). Without `--robot-state-listen` the model is the robot: `q_k` is the
//! previous prediction's end, exactly as the offline pipeline advances its servo. With it,
//! `q_k` is the latest measured position and `q̇_k` the commanded velocity at that time.
//!
//! # Hot path
//! Frames are parsed into fixed arrays, commands formatted into a reused buffer, latencies
//! go into fixed histograms, tick samples into a vector preallocated for `duration_s` (or
//! one hour), observer snapshots through a bounded channel with `try_send`.

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use handover_control::ControllerParams;
use handover_core::{
    ControlStatus, FusionStatus, HandOverPhase, Point3, Pose, Side, Skeleton, TickRecord, TimeNs,
    Workspace, messages::StageTimesNs,
};
use handover_perception::{KinectModel, view_in_world};
use handover_results::{MetricsContext, RunMetrics, compute_metrics};
use handover_robot::{ArmData, ArmModel, FirstOrderServo, forward_kinematics};
use handover_sim::{Clock, Scenario, Sensed, SensorSetup, TickCore};
use serde::{Deserialize, Serialize};

use crate::clock::WallClock;
use crate::datagram::{
    MAX_DATAGRAM_BYTES, ROBOT_DOF, RobotStateMsg, SensorFrameMsg, format_robot_command,
};
use crate::error::{LiveError, Result};
use crate::stats::{Histogram, Percentiles};

/// A sensor name live mode refuses: the live view's topic for the fused skeleton is
/// `/skeleton/fused`, beside `/skeleton/<sensor>`.
pub const RESERVED_SENSOR_NAME: &str = "fused";
/// Largest number of sensors (the duplex fusion takes two).
pub const MAX_SENSORS: usize = 2;
/// Link origins in a [`TickSnapshot`]: the base, the 7 joint frames and the tool.
pub const LINK_ORIGINS: usize = ROBOT_DOF + 2;
/// Capacity of the observer's channel (snapshots); a full channel drops snapshots.
pub const OBSERVER_CHANNEL_CAPACITY: usize = 64;
/// A tick fires no sooner than this fraction of the sensor period after the previous one.
pub const MIN_TICK_SPACING_PERIODS: f64 = 0.5;
/// A setpoint further than this (rad, any joint) from the measured q is a following error:
/// the command curve brakes until the robot has caught up.
pub const FOLLOWING_ERROR_RAD: f64 = 0.05;
/// The highest command rate accepted (`--robot-rate-hz`, Hz).
pub const MAX_ROBOT_RATE_HZ: f64 = 2000.0;
/// The longest session accepted (`--duration-s`, s: a day).
pub const MAX_DURATION_S: f64 = 86_400.0;
/// A sensor silent for longer than this (periods) is taken as restarted: its frame
/// numbers and delays are forgotten.
pub const SENDER_RESTART_GAP_PERIODS: f64 = 2.0;
/// A frame number this far (or more) below the last one is a sender restart, not a
/// reordered frame.
pub const SENDER_RESTART_FRAMES_BACK: u64 = 30;
/// The window (s) of the minimum-delay estimate (the minimum over this one and the one
/// before).
pub const MIN_DELAY_WINDOW_S: f64 = 5.0;
/// How far (s) a frame's delay may be below the minimum-delay estimate and still lower it
/// (a `stamp_s` further in the future is accepted but not trusted for the estimate).
pub const MAX_STAMP_AHEAD_S: f64 = 0.05;
/// With frames from only some live sensors, a tick waits this long (periods) for the rest.
pub const WAIT_FOR_SENSORS_PERIODS: f64 = 0.5;
/// With no new frame, a timer tick fires this long (periods) after the previous tick.
pub const TIMER_TICK_PERIODS: f64 = 1.25;
/// A sensor with no frame for this long (periods) is lost (single-sensor fusion).
pub const SENSOR_LOST_PERIODS: f64 = 2.0;
/// At shutdown the arm counts as stopped below this joint speed (rad/s) on every joint.
pub const STOPPED_JOINT_SPEED_RAD_S: f64 = 1e-3;

/// The options of `handover live` (see `docs/live.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Address the sensor frames arrive at (several sensors may share it).
    pub listen: SocketAddr,
    /// Where robot commands go (`None`: no robot; the servo model is the robot).
    pub robot_udp: Option<SocketAddr>,
    /// Command rate (Hz); default 250, up to 1000 (FRI) and more.
    pub robot_rate_hz: f64,
    /// Where the robot's measured joint positions arrive (`None`: not used).
    pub robot_state_listen: Option<SocketAddr>,
    /// Robot state older than this (s) counts as lost: commanding stops. Default 0.1.
    pub robot_state_timeout_s: f64,
    /// How long (s) the robot may take to send its first state before it counts as lost.
    /// Default 10.
    pub robot_state_connect_timeout_s: f64,
    /// Stop after this long (s); `None` runs until stopped (Ctrl-C).
    pub duration_s: Option<f64>,
    /// Output folder of `summary.json` (`None`: not written).
    pub out: Option<PathBuf>,
    /// Port of the Foxglove WebSocket server (`None`: off); passed through, not used here.
    pub foxglove_port: Option<u16>,
    /// The receiving (and reaching) arm of the person.
    pub arm: Side,
    /// A frame whose `receive − stamp` exceeds the smallest seen from its sensor by more
    /// than this (s) is dropped as `late`. Default 0.1.
    pub late_after_s: f64,
    /// Commands only on the fixed robot-rate schedule (`--fixed-cycle`, for consumers such
    /// as FRI that need one command per cycle). By default a tick's first command is also
    /// sent at once, off the schedule (lower latency; about `robot_rate_hz + rate_hz`
    /// datagrams per second). With it, `receive_to_command_us` includes the wait for the
    /// next slot.
    pub fixed_cycle: bool,
    /// Run the receiver and scheduler threads under SCHED_FIFO at this priority (1–99;
    /// `--realtime-priority`), as real-time control loops run on Linux: no ordinary process
    /// preempts them. Needs root or CAP_SYS_NICE (or an `RLIMIT_RTPRIO` at least this high);
    /// without the right the session does not start. `None`: the normal scheduler.
    pub realtime_priority: Option<u8>,
    /// The receiver polls the sensor port without sleeping (`--busy-poll`) instead of
    /// blocking on it: its core never idles, so a frame is handled with warm caches and no
    /// wake-up of a halted CPU (on this project's 2-vCPU VM that is most of the median
    /// receive → command time). Costs one core at 100 %; meant with a dedicated core or
    /// `realtime_priority` on a machine with cores to spare.
    pub busy_poll: bool,
    /// Pins the loop's threads to CPUs (`--pin-cpus R[,S]`): the receiver, which runs the
    /// ticks, to CPU `R`, the scheduler to CPU `S` (default `R` as well). Empty: the
    /// kernel places them. With `busy_poll` and `realtime_priority`, `S` must differ from
    /// `R` (refused otherwise: the receiver would never let the scheduler run). A pinned tick thread is not migrated between frames, so it
    /// finds its code and data in the same core's caches; on a machine with spare cores,
    /// give it one of its own.
    pub pin_cpus: Vec<usize>,
    /// Cache warm-up (on by default; `--no-warm-up` turns it off): [`WARM_UP_LEAD_S`]
    /// before the next frame set is due, the receiver runs one tick's work on copies
    /// ([`LiveLoop::warm_up`]: the last datagram's parse, fusion and control on a clone of
    /// the loop's core, the servo step, the command's kinematics and text, not sent), whose
    /// result is thrown away, so that the real tick finds its code and the shared model in
    /// the CPU's caches rather than cold after the 33 ms the CPU slept between frames (on
    /// this project's 2-vCPU VM the median `receive_to_command_us` falls from 43–63 to
    /// 23–29 µs). It changes no tick, command or record. Not with `busy_poll`.
    pub warm_up: bool,
}

/// How long before the next frame set is due (the last tick + one sensor period) the
/// receiver runs the cache warm-up ([`LiveOptions::warm_up`]), in seconds: long enough for
/// the cold warm-up itself (about 50 µs), short enough that the caches are still warm when
/// the frame comes. Measured (BENCHMARKS.md, "Live loop"): 1 ms, 0.5 ms and 0.3 ms gave
/// about the same latency (with the fusion and control warmed only); at 0.3 ms 14–22 % of
/// the ticks had no warm-up (their frames came before it), at 0.5 ms and 1 ms 6–7 %.
pub const WARM_UP_LEAD_S: f64 = 0.0005;

/// How often (ns) the waiting receiver without a known warm-up time reads the loop's (a tick
/// the scheduler ran sets one it would not otherwise see).
const WARM_UP_REFRESH_NS: i64 = 4_000_000;
/// The receiver's longest wait for the warm-up's time (ns), so it sees the session's end.
const RECEIVE_WAIT_MAX_NS: i64 = 50_000_000;

/// Waits up to `timeout_ns` for `socket` to have a datagram (`ppoll`, a high-resolution
/// timeout); `true` when it has one, `false` on the timeout or an interruption by a signal.
///
/// # Errors
/// [`LiveError::Io`] on a poll error other than an interruption.
fn wait_readable(socket: &UdpSocket, timeout_ns: i64) -> Result<bool> {
    use nix::poll::{PollFd, PollFlags, ppoll};
    use std::os::fd::AsFd as _;
    let mut fds = [PollFd::new(socket.as_fd(), PollFlags::POLLIN)];
    let timeout = nix::sys::time::TimeSpec::from_duration(std::time::Duration::from_nanos(
        timeout_ns.max(0) as u64,
    ));
    match ppoll(&mut fds, Some(timeout), None) {
        Ok(n) => Ok(n > 0),
        // The caller looks again at what is due and waits anew.
        Err(nix::errno::Errno::EINTR) => Ok(false),
        Err(e) => Err(LiveError::io(
            "waiting on the sensor port",
            std::io::Error::from_raw_os_error(e as i32),
        )),
    }
}

impl LiveOptions {
    /// The defaults with sensor input at `listen`.
    pub fn new(listen: SocketAddr) -> Self {
        Self {
            listen,
            robot_udp: None,
            robot_rate_hz: 250.0,
            robot_state_listen: None,
            robot_state_timeout_s: 0.1,
            robot_state_connect_timeout_s: 10.0,
            duration_s: None,
            out: None,
            foxglove_port: Some(8765),
            arm: Side::Right,
            late_after_s: 0.1,
            fixed_cycle: false,
            realtime_priority: None,
            busy_poll: false,
            pin_cpus: Vec::new(),
            warm_up: true,
        }
    }

    /// Checks the values.
    ///
    /// # Errors
    /// [`LiveError::Config`] naming the option.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(LiveError::Config(format!("{name}: must be > 0, got {v}")))
            }
        };
        let within = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(LiveError::Config(format!(
                    "{name}: must be in [{lo}, {hi}], got {v}"
                )))
            }
        };
        within(
            "robot_rate_hz (--robot-rate-hz)",
            self.robot_rate_hz,
            1.0,
            MAX_ROBOT_RATE_HZ,
        )?;
        positive("robot_state_timeout_s", self.robot_state_timeout_s)?;
        within(
            "robot_state_connect_timeout_s (--robot-state-connect-timeout-s)",
            self.robot_state_connect_timeout_s,
            0.0,
            3600.0,
        )?;
        positive("late_after_s", self.late_after_s)?;
        if let Some(d) = self.duration_s {
            positive("duration_s", d)?;
            within("duration_s (--duration-s)", d, 0.0, MAX_DURATION_S)?;
        }
        if let Some(p) = self.realtime_priority
            && !(1..=99).contains(&p)
        {
            return Err(LiveError::Config(format!(
                "realtime_priority (--realtime-priority): must be in 1..=99, got {p}"
            )));
        }
        if self.pin_cpus.len() > 2 {
            return Err(LiveError::Config(format!(
                "pin_cpus (--pin-cpus): at most two CPUs (receiver, scheduler), got {}",
                self.pin_cpus.len()
            )));
        }
        if let Some(c) = self.pin_cpus.iter().find(|&&c| c >= MAX_PIN_CPU) {
            return Err(LiveError::Config(format!(
                "pin_cpus (--pin-cpus): CPU {c} is out of range (0..{MAX_PIN_CPU})"
            )));
        }
        // A busy-polling SCHED_FIFO receiver never yields its CPU: a scheduler pinned to
        // the same CPU would never run (no commands, no watchdog, no stop).
        if let (true, Some(p), [r, rest @ ..]) = (
            self.busy_poll,
            self.realtime_priority,
            self.pin_cpus.as_slice(),
        ) && rest.first().is_none_or(|sch| sch == r)
        {
            return Err(LiveError::Config(format!(
                "busy_poll (--busy-poll) with realtime_priority (--realtime-priority {p}) and \
                 pin_cpus (--pin-cpus {r}): the receiver and the scheduler would share CPU {r}, \
                 where the busy-polling real-time receiver never lets the scheduler run; give \
                 the scheduler a CPU of its own (--pin-cpus {r},S) or drop --busy-poll"
            )));
        }
        Ok(())
    }
}

/// CPUs `--pin-cpus` accepts: `0..MAX_PIN_CPU` (the size of the kernel's CPU set).
pub const MAX_PIN_CPU: usize = 1024;

/// Everything prepared once: the scenario's robot, controller, servo, workspace and
/// fusion, and the sensors of the calibration file.
#[derive(Debug, Clone)]
pub struct LiveSetup {
    /// The scenario (controller gains, workspace, fusion, rate; its tests are not used).
    pub scenario: Scenario,
    /// The arm (7 joints).
    pub model: ArmModel,
    /// Validated controller parameters.
    pub params: ControllerParams,
    /// The servo model (the robot, without one; the command generator, with one).
    pub servo: FirstOrderServo,
    /// Sensor name → `world_from_sensor`, in the calibration file's (name) order.
    pub sensors: Vec<(String, Pose)>,
    /// The sensors' noise model (the scenario's), for the fusion's σ.
    pub kinect: KinectModel,
}

impl LiveSetup {
    /// Prepares the robot side of `scenario` (paths relative to `base_dir`) for the sensors
    /// `world_from_sensor` (name → pose, one or two).
    ///
    /// # Errors
    /// [`LiveError::Config`] for a number of sensors other than 1 or 2, an arm without 7
    /// joints or `fusion.max_age_s` of two sensor periods or more; the scenario's own
    /// errors.
    pub fn new(
        scenario: Scenario,
        base_dir: Option<&Path>,
        world_from_sensor: impl IntoIterator<Item = (String, Pose)>,
    ) -> Result<Self> {
        scenario.validate("scenario")?;
        let sensors: Vec<(String, Pose)> = world_from_sensor.into_iter().collect();
        if sensors.is_empty() || sensors.len() > MAX_SENSORS {
            return Err(LiveError::Config(format!(
                "the calibration names {} sensors; live mode fuses 1 or 2",
                sensors.len()
            )));
        }
        // The live view publishes the fused skeleton on `/skeleton/fused` and each sensor's
        // on `/skeleton/<name>`: a sensor called `fused` would share the fused topic.
        if let Some((name, _)) = sensors.iter().find(|(n, _)| n == RESERVED_SENSOR_NAME) {
            return Err(LiveError::Config(format!(
                "sensor '{name}': the name is reserved (the live view's /skeleton/fused topic \
                 carries the fused skeleton); rename the sensor in the calibration"
            )));
        }
        // The watchdog brakes on a stale fusion; with views kept longer than two sensor
        // periods a sensor outage would go unnoticed for that long.
        // The first timer tick comes TIMER_TICK_PERIODS after the last frames: views kept
        // that long would still be fresh there, and braking would start a tick later.
        let timer_s = TIMER_TICK_PERIODS / scenario.rate_hz;
        if scenario.fusion.max_age_s >= timer_s {
            return Err(LiveError::Config(format!(
                "fusion.max_age_s = {} s: live mode needs it below {TIMER_TICK_PERIODS} sensor \
                 periods ({timer_s:.4} s at rate_hz = {}; under two sensor periods) so that the \
                 watchdog's first timer tick brakes on an outage",
                scenario.fusion.max_age_s, scenario.rate_hz
            )));
        }
        let (model, params, servo) = handover_sim::prepare_robot(&scenario, base_dir)?;
        if model.dof() != ROBOT_DOF {
            return Err(LiveError::Config(format!(
                "the arm has {} joints; live mode commands 7 (q_rad has 7 values)",
                model.dof()
            )));
        }
        let kinect = scenario.sensors.kinect;
        Ok(Self {
            scenario,
            model,
            params,
            servo,
            sensors,
            kinect,
        })
    }

    /// As [`LiveSetup::new`] with the sensors of a `calib.toml` (written by `handover
    /// calibrate` or `handover sensors`).
    ///
    /// # Errors
    /// The calibration file's errors (path, table and reason), and those of
    /// [`LiveSetup::new`].
    pub fn from_calib_file(
        scenario: Scenario,
        base_dir: Option<&Path>,
        calib: &Path,
    ) -> Result<Self> {
        let poses = handover_calib::read_calibration(calib)?;
        Self::new(scenario, base_dir, poses)
    }
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Not a sensor frame (bad JSON, field, type, joint count, non-finite value).
    Malformed,
    /// Larger than [`MAX_DATAGRAM_BYTES`].
    Oversized,
    /// A sensor name not in the calibration.
    UnknownSensor,
    /// The same frame number as the sensor's last accepted frame.
    Duplicated,
    /// A frame number below the sensor's last accepted frame.
    Reordered,
    /// Too old by its stamp, or superseded by a newer frame before a tick used it.
    Late,
}

/// Counts of dropped datagrams, by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DropCounts {
    /// See [`DropReason::Malformed`].
    pub malformed: u64,
    /// See [`DropReason::Oversized`].
    pub oversized: u64,
    /// See [`DropReason::UnknownSensor`].
    pub unknown_sensor: u64,
    /// See [`DropReason::Duplicated`].
    pub duplicated: u64,
    /// See [`DropReason::Reordered`].
    pub reordered: u64,
    /// See [`DropReason::Late`].
    pub late: u64,
}

impl DropCounts {
    fn add(&mut self, r: DropReason) {
        match r {
            DropReason::Malformed => self.malformed += 1,
            DropReason::Oversized => self.oversized += 1,
            DropReason::UnknownSensor => self.unknown_sensor += 1,
            DropReason::Duplicated => self.duplicated += 1,
            DropReason::Reordered => self.reordered += 1,
            DropReason::Late => self.late += 1,
        }
    }

    /// The total.
    pub fn total(&self) -> u64 {
        self.malformed
            + self.oversized
            + self.unknown_sensor
            + self.duplicated
            + self.reordered
            + self.late
    }
}

/// What the observer sees of one tick (cloned off the loop's state; no allocation).
#[derive(Debug, Clone)]
pub struct TickSnapshot {
    /// Tick time (s, the loop's clock).
    pub stamp_s: f64,
    /// Joint positions at the end of the tick's prediction (rad).
    pub q_rad: [f64; ROBOT_DOF],
    /// Tool (flange) position (m, F_R).
    pub tool_m: [f64; 3],
    /// Origins of the base, the 7 joint frames and the tool (m, F_R), by the model's FK.
    pub link_origins_m: [[f64; 3]; LINK_ORIGINS],
    /// The fused skeleton (F_R).
    pub fused: Skeleton,
    /// Which views the fusion used.
    pub fusion_status: FusionStatus,
    /// Each sensor's skeleton of this tick in F_R (`None`: no new frame), in the order of
    /// `sensor_names`.
    pub sensors: [Option<Skeleton>; MAX_SENSORS],
    /// Names of the sensors.
    pub sensor_names: Arc<[String]>,
    /// The hand target p_h (m, F_R), if any.
    pub target_m: Option<[f64; 3]>,
    /// The controller's status.
    pub status: ControlStatus,
    /// The hand-over phase.
    pub phase: HandOverPhase,
    /// Receive → command latency of this tick (µs; `None` for a timer tick).
    pub receive_to_command_us: Option<f64>,
}

/// A visualisation or logging hook, run on its own thread, fed through a bounded channel.
pub trait LiveObserver: Send {
    /// Called once, before the first tick, with the static workspace (V_OS, V_MP).
    fn on_start(&mut self, workspace: &Workspace);
    /// Called for each tick the channel did not drop.
    fn on_tick(&mut self, snap: &TickSnapshot);
}

/// One hand-over event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiveEvent {
    /// Time since the loop started (s).
    pub t_s: f64,
    /// What happened: `phase:<name>` on a phase change, `hand_over_reached` on the first
    /// tick with that status, `robot_state_lost`, `shutdown`.
    pub event: String,
}

/// An event as the loop keeps it (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
enum EventKind {
    Phase(HandOverPhase),
    HandOverReached,
    RobotStateLost,
    Shutdown,
}

impl EventKind {
    fn to_event(self, t_s: f64) -> LiveEvent {
        let event = match self {
            EventKind::Phase(p) => format!("phase:{}", p.name()),
            EventKind::HandOverReached => "hand_over_reached".into(),
            EventKind::RobotStateLost => "robot_state_lost".into(),
            EventKind::Shutdown => "shutdown".into(),
        };
        LiveEvent { t_s, event }
    }
}

/// One tick's numbers, fixed size, kept for the summary.
#[derive(Debug, Clone, Copy)]
struct TickSample {
    t_s: f64,
    fired_s: f64,
    hand: Option<Point3>,
    hand_sigma_m: f64,
    tool: Point3,
    tool_rotation: handover_core::UnitQuaternion,
    tcp_speed_m_s: f64,
    min_body_distance_m: f64,
    ssm_margin_m: f64,
    status: ControlStatus,
    phase: HandOverPhase,
    speed_capped: bool,
    fusion_status: FusionStatus,
    q: [f64; ROBOT_DOF],
    qd: [f64; ROBOT_DOF],
}

/// What one tick decided ([`LiveLoop::last_tick`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInfo {
    /// Tick time since the loop started (s): the receive time of its newest frame.
    pub t_s: f64,
    /// When the tick ran, since the loop started (s).
    pub fired_s: f64,
    /// The controller's status.
    pub status: ControlStatus,
    /// The hand-over phase.
    pub phase: HandOverPhase,
    /// Which views the fusion used.
    pub fusion_status: FusionStatus,
    /// Tool speed over the tick's prediction (m/s): |p_{k+1} − p_k| / T.
    pub tcp_speed_m_s: f64,
    /// Sensed hand–tool distance (m), with a hand.
    pub sensed_distance_m: Option<f64>,
    /// σ of the sensed hand (m), with a hand.
    pub hand_sigma_m: Option<f64>,
}

/// Per-sensor frame counts.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorCounts {
    /// Sensor name.
    pub name: String,
    /// Frames accepted.
    pub accepted: u64,
    /// Frames of this sensor dropped, by reason (unknown and malformed have no sensor).
    pub dropped: DropCounts,
    /// Times the sensor was lost (no frame for 2 periods after having delivered).
    pub lost: u64,
}

/// The latency statistics of a session (µs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Sender stamp → received (meaningful when both clocks agree, e.g. one machine).
    pub sender_to_received_us: Percentiles,
    /// Received (the newest frame of a tick) → fused.
    pub received_to_fused_us: Percentiles,
    /// Received (the frame that completed a tick's set) → the tick's first command sent,
    /// over the ticks fired by their frames.
    pub receive_to_command_us: Percentiles,
    /// The same over the ticks fired by the wait deadline (a live sensor's frame missing):
    /// it includes the wait of up to `T/2`.
    pub waited_receive_to_command_us: Percentiles,
    /// |period − 1/robot_rate_hz| of the scheduled commands.
    pub command_period_jitter_us: Percentiles,
}

/// `summary.json` of a live session (`docs/live.md` lists every field).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiveSummary {
    /// Format tag: `handover.live.summary/1`.
    pub schema: String,
    /// Session length (s, first to last loop time).
    pub duration_s: f64,
    /// Sensor rate of the scenario (Hz).
    pub sensor_rate_hz: f64,
    /// Command rate (Hz).
    pub robot_rate_hz: f64,
    /// Datagrams received on the sensor port.
    pub frames_received: u64,
    /// Frames accepted.
    pub frames_accepted: u64,
    /// Datagrams dropped, by reason.
    pub dropped: DropCounts,
    /// Per sensor.
    pub sensors: Vec<SensorCounts>,
    /// Sensor ticks.
    pub ticks: u64,
    /// Ticks whose fusion had no fresh view (`stale`; the controller brakes).
    pub stale_ticks: u64,
    /// Ticks fused from one view only.
    pub single_sensor_ticks: u64,
    /// Timer ticks (no new frame).
    pub timer_ticks: u64,
    /// Cache warm-ups run ([`LiveOptions::warm_up`]; at most one per tick, 0 with
    /// `--no-warm-up` or `--busy-poll`).
    pub warm_ups: u64,
    /// Ticks fired by the wait deadline (some live sensor's frame missing).
    pub deadline_ticks: u64,
    /// Ticks not kept for the metrics (beyond the preallocated capacity).
    pub ticks_not_recorded: u64,
    /// Commands produced (sent with `--robot-udp`).
    pub commands: u64,
    /// Commands the socket refused.
    pub command_send_errors: u64,
    /// Scheduled command slots skipped because the loop was late by more than a period.
    pub command_slots_missed: u64,
    /// Highest tool speed between consecutive commands (m/s): at most the controller's
    /// `max_tcp_speed_m_s`, enforced on the commands themselves.
    pub max_command_tcp_speed_m_s: f64,
    /// Highest joint speed between consecutive commands over that joint's limit (≤ 1).
    pub max_command_joint_speed_ratio: f64,
    /// Commands shortened to respect the TCP or joint speed cap.
    pub commands_limited: u64,
    /// Ticks (with `--robot-state-listen`) whose setpoint was more than
    /// [`FOLLOWING_ERROR_RAD`] from the measured q on some joint: the command curve brakes.
    pub following_error: u64,
    /// Snapshots the observer's full channel dropped.
    pub observer_dropped: u64,
    /// Robot state datagrams accepted (with `--robot-state-listen`).
    pub robot_states_received: u64,
    /// Robot state datagrams dropped as malformed.
    pub robot_states_malformed: u64,
    /// True if the robot state was lost (commanding stopped; the exit status is 1).
    pub robot_state_lost: bool,
    /// Hand-over events in time order.
    pub events: Vec<LiveEvent>,
    /// The offline metrics that apply, computed by `handover_results` on the live ticks
    /// with the **sensed** (fused) hand in place of the truth; `reach_duration_s` is 0
    /// (unknown) and the hand-stop time is estimated (see `docs/live.md`).
    pub metrics: Option<RunMetrics>,
    /// Latency percentiles.
    pub latency: LatencySummary,
    /// The arm was at rest when the loop ended.
    pub stopped: bool,
    /// False if the session should exit non-zero: the robot state was lost, or the arm
    /// was not at rest when the loop ended (`stopped` false).
    pub ok: bool,
}

/// How long (periods) past its end a segment goes on at its end velocity: up to the timer
/// tick, which comes [`TIMER_TICK_PERIODS`] after the tick.
pub const EXTRAPOLATE_PERIODS: f64 = TIMER_TICK_PERIODS - 1.0;

/// The interpolation segment of one tick.
#[derive(Debug, Clone, Copy)]
struct Segment {
    t0: TimeNs,
    q0: [f64; ROBOT_DOF],
    qd0: [f64; ROBOT_DOF],
    q1: [f64; ROBOT_DOF],
    qd1: [f64; ROBOT_DOF],
}

impl Segment {
    fn at_rest(q: [f64; ROBOT_DOF]) -> Self {
        Self {
            t0: TimeNs(0),
            q0: q,
            qd0: [0.0; ROBOT_DOF],
            q1: q,
            qd1: [0.0; ROBOT_DOF],
        }
    }

    /// Cubic Hermite at `t` over a segment of `period_s`; past the end, `q1` continued at
    /// `q̇1` for up to [`EXTRAPOLATE_PERIODS`] periods (until the timer tick), then held at
    /// rest.
    fn eval(&self, t: TimeNs, period_s: f64, q: &mut [f64; ROBOT_DOF], qd: &mut [f64; ROBOT_DOF]) {
        let s = (t.0 - self.t0.0) as f64 * 1e-9 / period_s;
        if s >= 1.0 {
            let past_s = (s.min(1.0 + EXTRAPOLATE_PERIODS) - 1.0) * period_s;
            for ((q, p), v) in q.iter_mut().zip(&self.q1).zip(&self.qd1) {
                *q = p + v * past_s;
            }
            *qd = if s > 1.0 + EXTRAPOLATE_PERIODS {
                [0.0; ROBOT_DOF]
            } else {
                self.qd1
            };
            return;
        }
        let s = s.max(0.0);
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let d00 = 6.0 * s2 - 6.0 * s;
        let d10 = 3.0 * s2 - 4.0 * s + 1.0;
        let d01 = -6.0 * s2 + 6.0 * s;
        let d11 = 3.0 * s2 - 2.0 * s;
        for i in 0..ROBOT_DOF {
            let (p0, v0, p1, v1) = (self.q0[i], self.qd0[i], self.q1[i], self.qd1[i]);
            q[i] = h00 * p0 + h10 * period_s * v0 + h01 * p1 + h11 * period_s * v1;
            qd[i] = (d00 * p0 + d01 * p1) / period_s + d10 * v0 + d11 * v1;
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    view_in_world: Skeleton,
    received: TimeNs,
}

#[derive(Debug, Clone)]
struct SensorSlot {
    world_from_sensor: Pose,
    pending: Option<Pending>,
    last_frame: Option<u64>,
    last_received: Option<TimeNs>,
    /// The minimum receive − stamp delay (s) over the current window and the one before.
    min_delay_s: f64,
    min_delay_prev_s: f64,
    min_delay_window_start: Option<TimeNs>,
    was_alive: bool,
    counts: SensorCounts,
}

/// The live loop's state; driven by [`LiveRunner`] (sockets) or directly by tests and the
/// benchmark through [`LiveLoop::on_datagram`] and [`LiveLoop::poll`].
#[derive(Debug)]
pub struct LiveLoop {
    model: ArmModel,
    servo: FirstOrderServo,
    core: TickCore,
    // The cache warm-up's own core (a clone of `core` at the start; it sees each tick's
    // views once, one warm-up later), views and data time of the last tick, and its output.
    warm_up: bool,
    warm_core: TickCore,
    warm_views: [Option<Skeleton>; MAX_SENSORS],
    warm_t_data: TimeNs,
    // A warm-up is due for the last tick (false: off, before the first tick, or run).
    warm_pending: bool,
    warm_qd_cmd: Vec<f64>,
    // The last accepted datagram (parsed again), the servo's and the command's scratch.
    warm_datagram: Vec<u8>,
    warm_q1: [f64; ROBOT_DOF],
    warm_qd1: [f64; ROBOT_DOF],
    warm_cmd_data: ArmData,
    warm_cmd_buf: Vec<u8>,
    warm_ups: u64,
    workspace: Workspace,
    slots: Vec<SensorSlot>,
    names: Arc<[String]>,
    rate_hz: f64,
    period_s: f64,
    period_ns: i64,
    robot_period_ns: i64,
    robot_rate_hz: f64,
    late_after_s: f64,
    fixed_cycle: bool,
    realtime_priority: Option<u8>,
    busy_poll: bool,
    pin_cpus: Vec<usize>,
    // A tick's latency to measure at the next scheduled command (`fixed_cycle`): the
    // tick's data time and whether it waited.
    pending_r2c: Option<(TimeNs, bool)>,
    start: TimeNs,
    last_tick_at: Option<TimeNs>,
    // Arm state.
    q: Vec<f64>,
    qd: Vec<f64>,
    q1: Vec<f64>,
    qd1: Vec<f64>,
    qd_cmd: Vec<f64>,
    segment: Segment,
    status: ControlStatus,
    phase: HandOverPhase,
    last_cmd_speed_m_s: f64,
    cmd_data: ArmData,
    cmd_q: [f64; ROBOT_DOF],
    cmd_qd: [f64; ROBOT_DOF],
    /// The last command produced: its target time, joints, joint speeds and tool position.
    last_cmd: Option<(TimeNs, [f64; ROBOT_DOF], [f64; ROBOT_DOF], Point3)>,
    /// The TCP speed cap enforced on the commands (m/s).
    cmd_tcp_cap_m_s: f64,
    /// Per-joint speed limits enforced on the commands (rad/s; infinite without one).
    cmd_joint_vmax: [f64; ROBOT_DOF],
    /// Highest tool speed between consecutive commands (m/s).
    max_command_tcp_speed_m_s: f64,
    /// Highest |Δq|/Δt of any joint between consecutive commands, over its limit.
    max_command_joint_speed_ratio: f64,
    /// Commands shortened to respect the caps.
    commands_limited: u64,
    /// The last command was shortened.
    last_cmd_limited: bool,
    // Robot link.
    robot: Option<UdpSocket>,
    cmd_buf: Vec<u8>,
    next_command_at: TimeNs,
    last_scheduled_at: Option<TimeNs>,
    commanding: bool,
    // Robot state.
    robot_state_used: bool,
    robot_state_timeout_ns: i64,
    robot_state_connect_timeout_ns: i64,
    following_error_ticks: u64,
    measured_q: Option<[f64; ROBOT_DOF]>,
    last_state_at: Option<TimeNs>,
    // Shutdown.
    stopping: bool,
    // Statistics.
    frames_received: u64,
    frames_accepted: u64,
    dropped: DropCounts,
    ticks: u64,
    stale_ticks: u64,
    single_sensor_ticks: u64,
    timer_ticks: u64,
    ticks_not_recorded: u64,
    commands: u64,
    command_send_errors: u64,
    command_slots_missed: u64,
    robot_states_received: u64,
    robot_states_malformed: u64,
    robot_state_lost: bool,
    hand_over_seen: bool,
    events: Vec<(f64, EventKind)>,
    samples: Vec<TickSample>,
    sender_to_received: Histogram,
    received_to_fused: Histogram,
    receive_to_command: Histogram,
    waited_receive_to_command: Histogram,
    deadline_ticks: u64,
    period_jitter: Histogram,
    last_receive_to_command_us: Option<f64>,
    // Observer.
    observer_tx: Option<SyncSender<TickSnapshot>>,
    // Declared after `observer_tx`, so dropped after it: the thread sees the channel
    // close, then is joined (also when the loop is dropped on an error path, so the
    // observer finishes its files).
    observer_thread: ObserverThread,
    observer_dropped: u64,
}

/// The observer's thread, joined when dropped.
#[derive(Debug)]
struct ObserverThread(Option<JoinHandle<()>>);

impl Drop for ObserverThread {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }
}

/// Sets its flag when dropped (also while unwinding).
struct DoneGuard<'a>(&'a AtomicBool);

impl Drop for DoneGuard<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// While armed, sets `failed` and wakes the scheduler when dropped (the receiver's exit
/// on an error or a panic), so that the scheduler brakes the arm.
struct FailGuard<'a> {
    failed: &'a AtomicBool,
    scheduler: &'a std::thread::Thread,
    armed: bool,
}

impl Drop for FailGuard<'_> {
    fn drop(&mut self) {
        if self.armed {
            self.failed.store(true, Ordering::SeqCst);
            self.scheduler.unpark();
        }
    }
}

/// Most events kept (phase changes and the like).
const MAX_EVENTS: usize = 256;

impl LiveLoop {
    /// A loop starting at `start` (the clock's time), with the arm at rest at the
    /// controller's `q0`. `robot` is the connected command socket, if any; `observer`
    /// runs on its own thread from here on.
    ///
    /// # Errors
    /// [`LiveError::Config`] for invalid options; the core's errors (controller, fusion).
    pub fn new(
        setup: &LiveSetup,
        options: &LiveOptions,
        robot: Option<UdpSocket>,
        observer: Option<Box<dyn LiveObserver>>,
        start: TimeNs,
    ) -> Result<Self> {
        options.validate()?;
        let s = &setup.scenario;
        let origin = |p: &Pose| Point3::from(p.translation.vector);
        let mut sensor_in_world = [Point3::origin(); 2];
        for (i, (_, pose)) in setup.sensors.iter().enumerate() {
            sensor_in_world[i] = origin(pose);
        }
        let core = TickCore::new(
            &setup.model,
            &setup.params,
            &s.workspace,
            &s.fusion,
            Some(SensorSetup {
                kinect: &setup.kinect,
                sensor_in_world,
                calibration_sigma_m: [0.0; 2],
            }),
            options.arm,
        )?;
        let n = setup.model.dof();
        let q0: Vec<f64> = setup.params.q0_rad.clone();
        let mut q0a = [0.0; ROBOT_DOF];
        q0a.copy_from_slice(&q0[..ROBOT_DOF]);
        let rate_hz = s.rate_hz;
        // Preallocated for at most an hour (longer sessions keep their first hour).
        let capacity_s = options.duration_s.unwrap_or(3600.0).min(3600.0) + 5.0;
        let samples_cap = (capacity_s * rate_hz * 1.3) as usize + 64;
        let names: Arc<[String]> = setup.sensors.iter().map(|(n, _)| n.clone()).collect();
        let slots = setup
            .sensors
            .iter()
            .map(|(name, pose)| SensorSlot {
                world_from_sensor: *pose,
                pending: None,
                last_frame: None,
                last_received: None,
                min_delay_s: f64::INFINITY,
                min_delay_prev_s: f64::INFINITY,
                min_delay_window_start: None,
                was_alive: false,
                counts: SensorCounts {
                    name: name.clone(),
                    ..SensorCounts::default()
                },
            })
            .collect();
        let (observer_tx, observer_thread) = match observer {
            Some(mut obs) => {
                let (tx, rx): (SyncSender<TickSnapshot>, Receiver<TickSnapshot>) =
                    sync_channel(OBSERVER_CHANNEL_CAPACITY);
                let workspace = s.workspace.clone();
                let handle = std::thread::Builder::new()
                    .name("live-observer".into())
                    .spawn(move || {
                        obs.on_start(&workspace);
                        while let Ok(snap) = rx.recv() {
                            obs.on_tick(&snap);
                        }
                    })
                    .map_err(|e| LiveError::io("starting the observer thread", e))?;
                (Some(tx), Some(handle))
            }
            None => (None, None),
        };
        let robot_period_ns = (1e9 / options.robot_rate_hz).round() as i64;
        let mut cmd_joint_vmax = [f64::INFINITY; ROBOT_DOF];
        for (v, j) in cmd_joint_vmax.iter_mut().zip(&setup.model.joints) {
            *v = j.limits.velocity.unwrap_or(f64::INFINITY);
        }
        Ok(Self {
            cmd_data: setup.model.new_data(),
            model: setup.model.clone(),
            servo: setup.servo.clone(),
            warm_up: options.warm_up,
            warm_core: core.clone(),
            warm_views: [None; MAX_SENSORS],
            warm_t_data: start,
            warm_pending: false,
            warm_qd_cmd: vec![0.0; n],
            warm_datagram: Vec::with_capacity(MAX_DATAGRAM_BYTES),
            warm_q1: [0.0; ROBOT_DOF],
            warm_qd1: [0.0; ROBOT_DOF],
            warm_cmd_data: setup.model.new_data(),
            warm_cmd_buf: Vec::with_capacity(1024),
            warm_ups: 0,
            core,
            workspace: s.workspace.clone(),
            slots,
            names,
            rate_hz,
            period_s: 1.0 / rate_hz,
            period_ns: (1e9 / rate_hz).round() as i64,
            robot_period_ns,
            robot_rate_hz: options.robot_rate_hz,
            late_after_s: options.late_after_s,
            fixed_cycle: options.fixed_cycle,
            realtime_priority: options.realtime_priority,
            busy_poll: options.busy_poll,
            pin_cpus: options.pin_cpus.clone(),
            pending_r2c: None,
            start,
            last_tick_at: None,
            q: q0.clone(),
            qd: vec![0.0; n],
            q1: q0.clone(),
            qd1: vec![0.0; n],
            qd_cmd: vec![0.0; n],
            segment: Segment::at_rest(q0a),
            status: ControlStatus::StaleInput,
            phase: HandOverPhase::Approach,
            last_cmd_speed_m_s: 0.0,
            cmd_q: q0a,
            cmd_qd: [0.0; ROBOT_DOF],
            last_cmd: None,
            cmd_tcp_cap_m_s: setup.params.max_tcp_speed_m_s,
            cmd_joint_vmax,
            max_command_tcp_speed_m_s: 0.0,
            max_command_joint_speed_ratio: 0.0,
            commands_limited: 0,
            last_cmd_limited: false,
            robot,
            cmd_buf: Vec::with_capacity(1024),
            next_command_at: start,
            last_scheduled_at: None,
            commanding: options.robot_state_listen.is_none(),
            robot_state_used: options.robot_state_listen.is_some(),
            robot_state_timeout_ns: (options.robot_state_timeout_s * 1e9) as i64,
            robot_state_connect_timeout_ns: (options.robot_state_connect_timeout_s * 1e9) as i64,
            following_error_ticks: 0,
            measured_q: None,
            last_state_at: None,
            stopping: false,
            frames_received: 0,
            frames_accepted: 0,
            dropped: DropCounts::default(),
            ticks: 0,
            stale_ticks: 0,
            single_sensor_ticks: 0,
            timer_ticks: 0,
            ticks_not_recorded: 0,
            commands: 0,
            command_send_errors: 0,
            command_slots_missed: 0,
            robot_states_received: 0,
            robot_states_malformed: 0,
            robot_state_lost: false,
            hand_over_seen: false,
            events: Vec::with_capacity(MAX_EVENTS),
            samples: Vec::with_capacity(samples_cap),
            sender_to_received: Histogram::new(),
            received_to_fused: Histogram::new(),
            receive_to_command: Histogram::new(),
            waited_receive_to_command: Histogram::new(),
            deadline_ticks: 0,
            period_jitter: Histogram::new(),
            last_receive_to_command_us: None,
            observer_tx,
            observer_thread: ObserverThread(observer_thread),
            observer_dropped: 0,
        })
    }

    /// The sensor period (s).
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The controller's current status.
    pub fn status(&self) -> ControlStatus {
        self.status
    }

    /// The current hand-over phase.
    pub fn phase(&self) -> HandOverPhase {
        self.phase
    }

    /// Sensor ticks so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Time of the first tick whose status was `hand_over_reached` (s since start).
    pub fn hand_over_time_s(&self) -> Option<f64> {
        self.events
            .iter()
            .find(|e| e.1 == EventKind::HandOverReached)
            .map(|e| e.0)
    }

    /// The arm's joint positions and velocities at the end of the last prediction.
    pub fn predicted_state(&self) -> (&[f64], &[f64]) {
        (&self.q1, &self.qd1)
    }

    /// What the last recorded tick decided, if any.
    pub fn last_tick(&self) -> Option<TickInfo> {
        self.samples.last().map(|s| TickInfo {
            t_s: s.t_s,
            fired_s: s.fired_s,
            status: s.status,
            phase: s.phase,
            fusion_status: s.fusion_status,
            tcp_speed_m_s: s.tcp_speed_m_s,
            sensed_distance_m: s.hand.map(|h| (h - s.tool).norm()),
            hand_sigma_m: s.hand.map(|_| s.hand_sigma_m),
        })
    }

    /// True once the robot state was lost.
    pub fn robot_state_lost(&self) -> bool {
        self.robot_state_lost
    }

    /// Asks the loop to stop: from now on every tick brakes (the servo's stop ramp).
    pub fn begin_stop(&mut self, now: TimeNs) {
        if !self.stopping {
            self.stopping = true;
            self.push_event(now, EventKind::Shutdown);
        }
    }

    /// True when stopping and the arm is at rest: the model's prediction ends at rest
    /// (every joint below [`STOPPED_JOINT_SPEED_RAD_S`]) and the last command produced is
    /// that rest point, at rest (its time past the end of the braking curve, its `q̇`
    /// below the same bound), so the robot was told to stand still, not only the model.
    pub fn is_stopped(&self) -> bool {
        self.stopping && self.arm_at_rest()
    }

    fn arm_at_rest(&self) -> bool {
        let model = self.qd1.iter().all(|v| v.abs() < STOPPED_JOINT_SPEED_RAD_S);
        let curve_end = TimeNs(self.segment.t0.0 + self.period_ns);
        let commanded = match self.last_cmd {
            Some((t, _, qd, _)) => {
                t >= curve_end && qd.iter().all(|v| v.abs() < STOPPED_JOINT_SPEED_RAD_S)
            }
            None => true,
        };
        model && commanded
    }

    fn push_event(&mut self, now: TimeNs, event: EventKind) {
        if self.events.len() < MAX_EVENTS {
            self.events.push((self.rel_s(now), event));
        }
    }

    fn rel_s(&self, t: TimeNs) -> f64 {
        (t.0 - self.start.0) as f64 * 1e-9
    }

    /// Handles one datagram from the sensor port, received at `now`: checks it, keeps it
    /// as its sensor's newest frame or counts why it is dropped, then runs a tick if one is
    /// due. Never fails.
    pub fn on_datagram(&mut self, bytes: &[u8], clock: &dyn Clock) {
        self.on_datagram_at(bytes, clock.now(), clock);
    }

    /// As [`LiveLoop::on_datagram`] for a datagram received (by a receiver thread) at
    /// `received`, on the same clock.
    ///
    /// A receive time before the last tick (a datagram stamped by the receiver while the
    /// scheduler ran a tick) is taken as that tick's time, so tick times never go back.
    pub fn on_datagram_at(&mut self, bytes: &[u8], received: TimeNs, clock: &dyn Clock) {
        let now = match self.last_tick_at {
            Some(t) if received < t => t,
            _ => received,
        };
        self.frames_received += 1;
        match self.accept(bytes, now) {
            Ok(()) => self.frames_accepted += 1,
            Err((reason, slot)) => {
                self.dropped.add(reason);
                if let Some(i) = slot {
                    self.slots[i].counts.dropped.add(reason);
                }
            }
        }
        self.maybe_tick(clock, true);
    }

    fn accept(
        &mut self,
        bytes: &[u8],
        now: TimeNs,
    ) -> std::result::Result<(), (DropReason, Option<usize>)> {
        if bytes.len() > MAX_DATAGRAM_BYTES {
            return Err((DropReason::Oversized, None));
        }
        let msg = SensorFrameMsg::parse(bytes).map_err(|_| (DropReason::Malformed, None))?;
        if !msg.is_finite() {
            return Err((DropReason::Malformed, None));
        }

        let i = self
            .slots
            .iter()
            .position(|s| s.counts.name == msg.sensor)
            .ok_or((DropReason::UnknownSensor, None))?;
        let late_after_s = self.late_after_s;
        let slot = &mut self.slots[i];
        let period_ns = self.period_ns as f64;
        // A sender restart (frame numbers not going on after a silence of more than
        // `SENDER_RESTART_GAP_PERIODS`), or a frame number far back (a restart without a
        // silence, or after one datagram with a huge number): forget the sender's frame
        // numbers and delays.
        let gap = slot
            .last_received
            .is_some_and(|t| (now.0 - t.0) as f64 > SENDER_RESTART_GAP_PERIODS * period_ns);
        let jumped_back = slot
            .last_frame
            .is_some_and(|f| msg.frame < f && f - msg.frame > SENDER_RESTART_FRAMES_BACK);
        // A silence alone (frame numbers going on) keeps the delay estimate, so frames held
        // up somewhere during a stall are still dropped as late when they come.
        let restarted_after_gap = gap && slot.last_frame.is_some_and(|f| msg.frame <= f);
        if restarted_after_gap || jumped_back {
            slot.last_frame = None;
            slot.min_delay_s = f64::INFINITY;
            slot.min_delay_prev_s = f64::INFINITY;
            slot.min_delay_window_start = None;
        }
        match slot.last_frame {
            Some(f) if msg.frame == f => return Err((DropReason::Duplicated, Some(i))),
            Some(f) if msg.frame < f => return Err((DropReason::Reordered, Some(i))),
            _ => {}
        }
        let delay_s = now.as_secs_f64() - msg.stamp_s;
        // The minimum delay over a sliding window (two of `MIN_DELAY_WINDOW_S`), so that
        // one odd stamp cannot make every later frame late for good.
        let window_ns = (MIN_DELAY_WINDOW_S * 1e9) as i64;
        match slot.min_delay_window_start {
            Some(t) if now.0 - t.0 < window_ns => {}
            Some(_) => {
                slot.min_delay_prev_s = slot.min_delay_s;
                slot.min_delay_s = f64::INFINITY;
                slot.min_delay_window_start = Some(now);
            }
            None => slot.min_delay_window_start = Some(now),
        }
        let estimate = slot.min_delay_s.min(slot.min_delay_prev_s);
        // A stamp far ahead of the estimate (a future `stamp_s`) does not lower it.
        if !estimate.is_finite() || delay_s >= estimate - MAX_STAMP_AHEAD_S {
            slot.min_delay_s = slot.min_delay_s.min(delay_s);
        }
        let estimate = slot.min_delay_s.min(slot.min_delay_prev_s);
        if delay_s - estimate > late_after_s {
            return Err((DropReason::Late, Some(i)));
        }
        self.sender_to_received.record_us(delay_s * 1e6);
        if self.warm_up {
            // For the warm-up's parse (within the capacity reserved: accepted datagrams are
            // at most `MAX_DATAGRAM_BYTES`; no allocation).
            self.warm_datagram.clear();
            self.warm_datagram.extend_from_slice(bytes);
        }
        let skeleton = msg.skeleton(now);
        let slot = &mut self.slots[i];
        if slot.pending.is_some() {
            // A burst: the older frame is superseded before any tick used it (it was
            // counted as accepted; now it is late).
            self.dropped.add(DropReason::Late);
            slot.counts.dropped.add(DropReason::Late);
            slot.counts.accepted -= 1;
            self.frames_accepted -= 1;
        }
        slot.pending = Some(Pending {
            view_in_world: view_in_world(&skeleton, &slot.world_from_sensor),
            received: now,
        });
        slot.last_frame = Some(msg.frame);
        slot.last_received = Some(now);
        slot.was_alive = true;
        slot.counts.accepted += 1;
        Ok(())
    }

    /// Handles one datagram from the robot-state port.
    pub fn on_robot_state(&mut self, bytes: &[u8], now: TimeNs) {
        match RobotStateMsg::parse(bytes) {
            Some(m) if !self.robot_state_lost => {
                self.measured_q = Some(m.q_rad);
                self.last_state_at = Some(now);
                self.robot_states_received += 1;
                if !self.commanding && !self.stopping {
                    self.commanding = true;
                    self.start_at(m.q_rad, now);
                }
            }
            Some(_) => self.robot_states_received += 1,
            None => self.robot_states_malformed += 1,
        }
    }

    /// Starts the command curve at `q` at rest at `now` (the robot's first measured state):
    /// the first command sent is where the robot is, not the scenario's `q0` or wherever
    /// the model arm went before the robot spoke; the speed caps count from there.
    fn start_at(&mut self, q: [f64; ROBOT_DOF], now: TimeNs) {
        let mut seg = Segment::at_rest(q);
        seg.t0 = now;
        self.segment = seg;
        self.q1.copy_from_slice(&q);
        self.qd1.iter_mut().for_each(|v| *v = 0.0);
        self.cmd_q = q;
        self.cmd_qd = [0.0; ROBOT_DOF];
        self.last_cmd = None;
        self.last_cmd_limited = false;
    }

    /// The next time the loop has something to do (a command slot, a tick deadline).
    ///
    /// The timer tick's deadline counts only with no frame pending (with frames pending the
    /// tick comes from them, see [`LiveLoop::poll`]); a complete set held back by the
    /// spacing rule wakes at the spacing, an incomplete one at `max(wait, spacing)`.
    pub fn next_wakeup(&self) -> TimeNs {
        let mut t = self.next_command_at;
        let last = self.last_tick_at.unwrap_or(self.start);
        let oldest = self
            .slots
            .iter()
            .filter_map(|s| s.pending.map(|p| p.received))
            .min();
        match oldest {
            None => {
                let timer = TimeNs(last.0 + (TIMER_TICK_PERIODS * self.period_ns as f64) as i64);
                t = t.min(timer);
            }
            Some(oldest) => {
                // The spacing rule holds from the second tick on.
                let spacing = match self.last_tick_at {
                    Some(l) => {
                        TimeNs(l.0 + (MIN_TICK_SPACING_PERIODS * self.period_ns as f64) as i64)
                    }
                    None => TimeNs(i64::MIN),
                };
                // A sensor not alive at the oldest frame's time stays so until it sends.
                let complete = self
                    .slots
                    .iter()
                    .all(|s| s.pending.is_some() || !self.sensor_alive(s, oldest));
                let due = if complete {
                    spacing
                } else {
                    let wait = TimeNs(
                        oldest.0 + (WAIT_FOR_SENSORS_PERIODS * self.period_ns as f64) as i64,
                    );
                    wait.max(spacing)
                };
                t = t.min(due);
            }
        }
        t
    }

    /// When the next cache warm-up is due ([`LiveOptions::warm_up`]): [`WARM_UP_LEAD_S`]
    /// before the next frame set, which is expected one sensor period after the last tick's
    /// data (the receive time of its newest frame; a timer tick's own time); `None` when it
    /// is off, before the first tick, or already run for this period.
    pub fn warm_up_at(&self) -> Option<TimeNs> {
        // Not after the tick: a deadline or held tick fires up to T/2 after its frames came.
        self.warm_pending
            .then(|| TimeNs(self.warm_t_data.0 + self.period_ns - (WARM_UP_LEAD_S * 1e9) as i64))
    }

    /// The cache warm-up: the last tick's work again on copies, with the result thrown
    /// away: the last accepted datagram parsed and checked, the fusion and the controller on
    /// the warm-up's own core (a clone of the loop's, so the loop's state, commands and
    /// records are not touched) with the last tick's views, data time and arm state, the
    /// servo's step, the command's kinematics and its text (not sent). It runs the same code
    /// on the same model as the next tick will, so that tick finds them in the caches.
    /// Allocates nothing. Runs once per tick: it marks itself done until the next one
    /// ([`LiveLoop::warm_up_at`] is `None` until then).
    pub fn warm_up(&mut self) {
        if !self.warm_pending {
            return;
        }
        // The datagram's parse and checks (none before the first accepted one: an empty
        // buffer's error would allocate).
        if let Some(msg) = (!self.warm_datagram.is_empty())
            .then(|| SensorFrameMsg::parse(&self.warm_datagram).ok())
            .flatten()
        {
            let finite = msg.is_finite();
            let skeleton = msg.skeleton(self.warm_t_data);
            let pose = self.slots.first().map(|s| s.world_from_sensor);
            std::hint::black_box((finite, pose.map(|p| view_in_world(&skeleton, &p))));
        }
        // Fusion and control.
        let views = self.warm_views;
        let c = self.warm_core.sense_and_control(
            &self.model,
            Sensed::Views([views[0].as_ref(), views[1].as_ref()]),
            &self.q,
            &self.qd,
            self.warm_t_data,
            self.period_s,
            &mut self.warm_qd_cmd,
        );
        // The servo's step and the command (its kinematics and its text; not sent).
        self.warm_q1.copy_from_slice(&self.q);
        self.warm_qd1.copy_from_slice(&self.qd);
        self.warm_core.servo_advance(
            &self.model,
            &self.servo,
            c.status,
            &mut self.warm_q1,
            &mut self.warm_qd1,
            &self.warm_qd_cmd,
            self.period_s,
        );
        forward_kinematics(&self.model, &mut self.warm_cmd_data, &self.warm_q1);
        let tool = self.warm_cmd_data.base_from_tip.translation.vector;
        format_robot_command(
            &mut self.warm_cmd_buf,
            self.warm_t_data.as_secs_f64(),
            &self.warm_q1,
            &self.warm_qd1,
            &[tool.x, tool.y, tool.z],
            c.status.name(),
            c.phase.name(),
        );
        std::hint::black_box(&self.warm_cmd_buf);
        // Done for this period: the next tick sets it due again.
        self.warm_pending = false;
        self.warm_ups += 1;
    }

    /// Runs what is due at the clock's time: a tick (deadline or timer), the robot-state
    /// watchdog, and the scheduled commands.
    pub fn poll(&mut self, clock: &dyn Clock) {
        self.maybe_tick(clock, false);
        let now = clock.now();
        if self.robot_state_used && !self.robot_state_lost {
            // Before the first state, the (longer) connect timeout applies.
            let (since, timeout) = match self.last_state_at {
                Some(t) => (t, self.robot_state_timeout_ns),
                None => (self.start, self.robot_state_connect_timeout_ns),
            };
            if now.0 - since.0 > timeout {
                self.robot_state_lost = true;
                self.commanding = false;
                tracing::error!(
                    "robot state lost: no state for {:.3} s; commands stopped",
                    (now.0 - since.0) as f64 * 1e-9
                );
                self.push_event(now, EventKind::RobotStateLost);
            }
        }
        while now >= self.next_command_at {
            if now.0 - self.next_command_at.0 > self.robot_period_ns {
                // Late by more than a period: skip the missed slots.
                let missed = (now.0 - self.next_command_at.0) / self.robot_period_ns;
                self.command_slots_missed += missed as u64;
                self.next_command_at.0 += missed * self.robot_period_ns;
                self.last_scheduled_at = None;
            }
            if let Some(prev) = self.last_scheduled_at {
                let jitter_us = ((now.0 - prev.0) - self.robot_period_ns).abs() as f64 * 1e-3;
                self.period_jitter.record_us(jitter_us);
            }
            self.last_scheduled_at = Some(now);
            self.send_command(now);
            if let Some((t_data, waited)) = self.pending_r2c.take() {
                let us = (clock.now().0 - t_data.0) as f64 * 1e-3;
                self.record_r2c(us, waited);
            }
            self.next_command_at.0 += self.robot_period_ns;
        }
    }

    fn record_r2c(&mut self, us: f64, waited: bool) {
        if waited {
            self.waited_receive_to_command.record_us(us);
        } else {
            self.receive_to_command.record_us(us);
        }
        self.last_receive_to_command_us = Some(us);
    }

    /// Delivered within [`SENSOR_LOST_PERIODS`]; a sensor that never delivered counts as
    /// alive for that long after the start (so the first tick waits for every sensor).
    fn sensor_alive(&self, slot: &SensorSlot, now: TimeNs) -> bool {
        let since = slot.last_received.unwrap_or(self.start);
        (now.0 - since.0) as f64 <= SENSOR_LOST_PERIODS * self.period_ns as f64
    }

    /// Runs the tick if one is due. `on_arrival`: called for a datagram just received (a
    /// tick fired here measures the reaction to it); otherwise from [`LiveLoop::poll`] (a
    /// tick with frames fired there waited: for a missing sensor or the spacing rule).
    fn maybe_tick(&mut self, clock: &dyn Clock, on_arrival: bool) {
        let now = clock.now();
        // Sensors lost since the last check.
        for i in 0..self.slots.len() {
            let alive = self.sensor_alive(&self.slots[i], now);
            let slot = &mut self.slots[i];
            if slot.was_alive && !alive {
                slot.was_alive = false;
                slot.counts.lost += 1;
                tracing::warn!("sensor {} lost", slot.counts.name);
            }
        }
        let last = self.last_tick_at.unwrap_or(self.start);
        let since_ns = (now.0 - last.0) as f64;
        let period = self.period_ns as f64;
        let oldest = self
            .slots
            .iter()
            .filter_map(|s| s.pending.map(|p| p.received))
            .min();
        match oldest {
            Some(oldest) => {
                if self.last_tick_at.is_some() && since_ns < MIN_TICK_SPACING_PERIODS * period {
                    return;
                }
                let complete = self
                    .slots
                    .iter()
                    .all(|s| s.pending.is_some() || !self.sensor_alive(s, now));
                let waited = (now.0 - oldest.0) as f64 >= WAIT_FOR_SENSORS_PERIODS * period;
                if complete {
                    self.tick(clock, true, false, !on_arrival);
                } else if waited {
                    self.tick(clock, true, true, false);
                }
            }
            None => {
                if since_ns >= TIMER_TICK_PERIODS * period {
                    self.tick(clock, false, false, false);
                }
            }
        }
    }

    /// One sensor tick: `with_frames` uses the pending frames (else a timer tick);
    /// `after_wait` marks a tick fired by the wait deadline (a live sensor's frame missing).
    ///
    /// `held`: a complete set held back by the spacing rule (its latency includes the hold
    /// and counts as `waited_receive_to_command_us`).
    fn tick(&mut self, clock: &dyn Clock, with_frames: bool, after_wait: bool, held: bool) {
        let started = clock.now();
        let mut views: [Option<Skeleton>; MAX_SENSORS] = [None; MAX_SENSORS];
        let mut t_data = started;
        if with_frames {
            t_data = TimeNs(i64::MIN);
            for (v, slot) in views.iter_mut().zip(self.slots.iter_mut()) {
                if let Some(p) = slot.pending.take() {
                    t_data = t_data.max(p.received);
                    *v = Some(p.view_in_world);
                }
            }
        } else {
            self.timer_ticks += 1;
        }
        // The arm's state at the tick.
        // With a measured robot, the controller sees the measured q (and the commanded
        // q̇ at this time); the command curve continues from the current setpoint.
        // Without one, the arm is taken at the setpoint (the command curve at the real
        // time of the tick, however long since the last tick). Either way the new segment
        // starts from that setpoint, or from the last command if the caps shortened it,
        // so the commands stay continuous.
        let (cq, cqd) = match self.last_cmd {
            // The last command was shortened by the caps: it is behind the curve.
            Some((_, q, qd, _)) if self.last_cmd_limited => (q, qd),
            _ => {
                let (mut cq, mut cqd) = ([0.0; ROBOT_DOF], [0.0; ROBOT_DOF]);
                // At most to the end of its extrapolation (where it would stop at once).
                let end = self.segment.t0.0
                    + (self.period_ns as f64 * (1.0 + EXTRAPOLATE_PERIODS)) as i64;
                let at = TimeNs(started.0.min(end));
                self.segment.eval(at, self.period_s, &mut cq, &mut cqd);
                (cq, cqd)
            }
        };
        // Following error: a setpoint too far from the measured q brakes the command curve
        // (from the setpoint) until the robot has caught up.
        let mut following_error = false;
        match (self.robot_state_used, self.measured_q) {
            (true, Some(mq)) => {
                self.q.copy_from_slice(&mq);
                following_error = cq
                    .iter()
                    .zip(&mq)
                    .any(|(c, m)| (c - m).abs() > FOLLOWING_ERROR_RAD);
            }
            _ => self.q.copy_from_slice(&cq),
        }
        if following_error {
            self.following_error_ticks += 1;
        }
        self.qd.copy_from_slice(&cqd);
        // The real time since the last tick (ticks come T/2 to 1.25 T apart), clamped.
        let dt_s = match self.last_tick_at {
            Some(last) => ((started.0 - last.0) as f64 * 1e-9).clamp(
                MIN_TICK_SPACING_PERIODS * self.period_s,
                2.0 * self.period_s,
            ),
            None => self.period_s,
        };
        let c = self.core.sense_and_control(
            &self.model,
            Sensed::Views([views[0].as_ref(), views[1].as_ref()]),
            &self.q,
            &self.qd,
            t_data,
            dt_s,
            &mut self.qd_cmd,
        );
        if with_frames {
            let fused_us = (started.0 - t_data.0) as f64 * 1e-3 + c.fusion_ns as f64 * 1e-3;
            self.received_to_fused.record_us(fused_us);
        }
        // Prediction one period ahead by the servo model (its stop ramp while braking).
        let servo_status = if self.stopping || following_error {
            ControlStatus::StaleInput
        } else {
            c.status
        };
        self.q1.copy_from_slice(&cq);
        self.qd1.copy_from_slice(&cqd);
        let mut seg = Segment::at_rest([0.0; ROBOT_DOF]);
        seg.t0 = started;
        seg.q0.copy_from_slice(&self.q1);
        seg.qd0.copy_from_slice(&self.qd1);
        // The kinematic state at q_{k+1} (for the records and the live view) is updated
        // after the command is sent.
        self.core.servo_advance(
            &self.model,
            &self.servo,
            servo_status,
            &mut self.q1,
            &mut self.qd1,
            &self.qd_cmd,
            self.period_s,
        );
        seg.q1.copy_from_slice(&self.q1);
        seg.qd1.copy_from_slice(&self.qd1);
        self.segment = seg;
        let prev_phase = self.phase;
        self.status = c.status;
        self.phase = c.phase;
        // The tick's first command, at once (or, with `fixed_cycle`, at the next slot).
        if after_wait {
            self.deadline_ticks += 1;
        }
        let waited = after_wait || held;
        let mut r2c_us = None;
        if self.fixed_cycle {
            self.last_receive_to_command_us = None;
            self.pending_r2c = with_frames.then_some((t_data, waited));
        } else {
            self.send_command(started);
            let sent = clock.now();
            r2c_us = with_frames.then(|| (sent.0 - t_data.0) as f64 * 1e-3);
            match r2c_us {
                Some(us) => self.record_r2c(us, waited),
                None => self.last_receive_to_command_us = None,
            }
        }
        self.last_tick_at = Some(started);
        self.ticks += 1;
        match c.fusion_status {
            FusionStatus::Stale => self.stale_ticks += 1,
            FusionStatus::OnlyA | FusionStatus::OnlyB => self.single_sensor_ticks += 1,
            FusionStatus::Both => {}
        }
        // Record (off the latency path).
        self.core.update_kinematics(&self.model, &self.q1);
        // What the cache warm-up repeats before the next frame set.
        self.warm_views = views;
        self.warm_t_data = t_data;
        self.warm_pending = self.warm_up;
        if prev_phase != c.phase || self.ticks == 1 {
            self.push_event(t_data, EventKind::Phase(c.phase));
        }
        if c.status == ControlStatus::HandOverReached && !self.hand_over_seen {
            self.hand_over_seen = true;
            self.push_event(t_data, EventKind::HandOverReached);
        }
        let data = self.core.data();
        let tool = Point3::from(data.base_from_tip.translation.vector);
        // The speed the robot is told to move at now: that of this tick's first command
        // (capped by `limit_command`). The distance between the model's one-period
        // predictions over the real tick spacing is not a speed of the arm (ticks come T/2
        // to 1.25 T apart, the predictions start from the command curve mid-segment) and
        // read up to 14 % above the cap.
        let tcp_speed_m_s = self.last_cmd_speed_m_s;
        let mut q = [0.0; ROBOT_DOF];
        let mut qd = [0.0; ROBOT_DOF];
        q.copy_from_slice(&self.q1);
        qd.copy_from_slice(&self.qd1);
        if self.samples.len() < self.samples.capacity() {
            self.samples.push(TickSample {
                t_s: self.rel_s(t_data),
                fired_s: self.rel_s(started),
                hand: c.hand,
                hand_sigma_m: c.hand_sigma_m,
                tool,
                tool_rotation: data.base_from_tip.rotation,
                tcp_speed_m_s,
                min_body_distance_m: c.min_body_distance_m,
                ssm_margin_m: c.ssm_margin_m,
                status: c.status,
                phase: c.phase,
                speed_capped: c.speed_capped,
                fusion_status: c.fusion_status,
                q,
                qd,
            });
        } else {
            self.ticks_not_recorded += 1;
        }
        if let Some(tx) = &self.observer_tx {
            let mut links = [[0.0; 3]; LINK_ORIGINS];
            for (dst, p) in links[1..].iter_mut().zip(data.origins_in_base.iter()) {
                *dst = [p.x, p.y, p.z];
            }
            links[LINK_ORIGINS - 1] = [tool.x, tool.y, tool.z];
            let snap = TickSnapshot {
                stamp_s: t_data.as_secs_f64(),
                q_rad: q,
                tool_m: [tool.x, tool.y, tool.z],
                link_origins_m: links,
                fused: c.fused,
                fusion_status: c.fusion_status,
                sensors: views,
                sensor_names: Arc::clone(&self.names),
                target_m: c.hand.map(|h| [h.x, h.y, h.z]),
                status: c.status,
                phase: c.phase,
                receive_to_command_us: r2c_us,
            };
            match tx.try_send(snap) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.observer_dropped += 1
                }
            }
        }
    }

    fn send_command(&mut self, now: TimeNs) {
        let target = TimeNs(now.0 + self.robot_period_ns);
        self.segment
            .eval(target, self.period_s, &mut self.cmd_q, &mut self.cmd_qd);
        forward_kinematics(&self.model, &mut self.cmd_data, &self.cmd_q);
        self.limit_command(target);
        let tool = self.cmd_data.base_from_tip.translation.vector;
        let status = if self.stopping {
            "shutdown"
        } else {
            self.status.name()
        };
        format_robot_command(
            &mut self.cmd_buf,
            target.as_secs_f64(),
            &self.cmd_q,
            &self.cmd_qd,
            &[tool.x, tool.y, tool.z],
            status,
            self.phase.name(),
        );
        if !self.commanding {
            return;
        }
        self.commands += 1;
        if let Some(sock) = &self.robot
            && sock.send(&self.cmd_buf).is_err()
        {
            self.command_send_errors += 1;
        }
    }

    /// Enforces the caps on the command at `target` against the last one: no joint faster
    /// than its limit and the tool no faster than `max_tcp_speed_m_s` (the step is
    /// shortened in joint space); records the commanded speeds. `cmd_data` is at `cmd_q`
    /// on entry and on return.
    #[allow(clippy::needless_range_loop)] // Parallel per-joint arrays.
    fn limit_command(&mut self, target: TimeNs) {
        let tool = Point3::from(self.cmd_data.base_from_tip.translation.vector);
        let Some((t_prev, q_prev, _, tool_prev)) = self.last_cmd else {
            self.last_cmd = Some((target, self.cmd_q, self.cmd_qd, tool));
            return;
        };
        let dt = (target.0 - t_prev.0) as f64 * 1e-9;
        let mut step = [0.0; ROBOT_DOF];
        for ((s, q), p) in step.iter_mut().zip(&self.cmd_q).zip(&q_prev) {
            *s = q - p;
        }
        let mut scale: f64 = 1.0;
        for (s, v) in step.iter().zip(&self.cmd_joint_vmax) {
            if s.abs() > v * dt.max(0.0) {
                scale = scale.min(v * dt.max(0.0) / s.abs());
            }
        }
        let limit_m = self.cmd_tcp_cap_m_s * dt.max(0.0);
        let mut dist = (tool - tool_prev).norm();
        self.last_cmd_limited = scale < 1.0 || dist > limit_m;
        if self.last_cmd_limited {
            self.commands_limited += 1;
            // The tool step shrinks about linearly with the joint step; a few rounds
            // absorb the curvature.
            for _ in 0..6 {
                for i in 0..ROBOT_DOF {
                    self.cmd_q[i] = q_prev[i] + scale * step[i];
                }
                forward_kinematics(&self.model, &mut self.cmd_data, &self.cmd_q);
                let t = Point3::from(self.cmd_data.base_from_tip.translation.vector);
                dist = (t - tool_prev).norm();
                if dist <= limit_m {
                    break;
                }
                scale *= if dist > 0.0 {
                    (limit_m / dist * 0.999).min(0.999)
                } else {
                    0.0
                };
            }
            if dist > limit_m {
                self.cmd_q = q_prev;
                forward_kinematics(&self.model, &mut self.cmd_data, &self.cmd_q);
                dist = 0.0;
            }
            if dt > 0.0 {
                for i in 0..ROBOT_DOF {
                    let v = (self.cmd_q[i] - q_prev[i]) / dt;
                    self.cmd_qd[i] = self.cmd_qd[i].clamp(-v.abs(), v.abs());
                }
            }
        }
        if dt > 0.0 {
            self.max_command_tcp_speed_m_s = self.max_command_tcp_speed_m_s.max(dist / dt);
            self.last_cmd_speed_m_s = dist / dt;
            for i in 0..ROBOT_DOF {
                let r = (self.cmd_q[i] - q_prev[i]).abs() / dt / self.cmd_joint_vmax[i];
                self.max_command_joint_speed_ratio = self.max_command_joint_speed_ratio.max(r);
            }
        }
        let tool = Point3::from(self.cmd_data.base_from_tip.translation.vector);
        self.last_cmd = Some((target, self.cmd_q, self.cmd_qd, tool));
    }

    /// Ends the session at `now`: stops the observer thread and computes the summary.
    pub fn finish(mut self, now: TimeNs) -> LiveSummary {
        drop(self.observer_tx.take());
        if let Some(h) = self.observer_thread.0.take() {
            let _ = h.join();
        }
        let metrics = self.metrics();
        LiveSummary {
            schema: "handover.live.summary/1".into(),
            duration_s: self.rel_s(now),
            sensor_rate_hz: self.rate_hz,
            robot_rate_hz: self.robot_rate_hz,
            frames_received: self.frames_received,
            frames_accepted: self.frames_accepted,
            dropped: self.dropped,
            sensors: self.slots.iter().map(|s| s.counts.clone()).collect(),
            ticks: self.ticks,
            stale_ticks: self.stale_ticks,
            single_sensor_ticks: self.single_sensor_ticks,
            timer_ticks: self.timer_ticks,
            warm_ups: self.warm_ups,
            deadline_ticks: self.deadline_ticks,
            ticks_not_recorded: self.ticks_not_recorded,
            commands: self.commands,
            command_send_errors: self.command_send_errors,
            command_slots_missed: self.command_slots_missed,
            max_command_tcp_speed_m_s: self.max_command_tcp_speed_m_s,
            max_command_joint_speed_ratio: self.max_command_joint_speed_ratio,
            commands_limited: self.commands_limited,
            following_error: self.following_error_ticks,
            observer_dropped: self.observer_dropped,
            robot_states_received: self.robot_states_received,
            robot_states_malformed: self.robot_states_malformed,
            robot_state_lost: self.robot_state_lost,
            events: self.events.iter().map(|(t, e)| e.to_event(*t)).collect(),
            metrics,
            latency: LatencySummary {
                sender_to_received_us: self.sender_to_received.percentiles(),
                received_to_fused_us: self.received_to_fused.percentiles(),
                receive_to_command_us: self.receive_to_command.percentiles(),
                waited_receive_to_command_us: self.waited_receive_to_command.percentiles(),
                command_period_jitter_us: self.period_jitter.percentiles(),
            },
            stopped: self.arm_at_rest(),
            ok: !self.robot_state_lost && self.arm_at_rest(),
        }
    }

    /// The offline metrics on the live ticks (sensed hand in place of the truth).
    fn metrics(&self) -> Option<RunMetrics> {
        if self.samples.is_empty() {
            return None;
        }
        let ticks: Vec<TickRecord> = self
            .samples
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let hand = s.hand.unwrap_or(s.tool);
                TickRecord {
                    tick: k as u64,
                    t_s: s.t_s,
                    hand_true_in_world: hand,
                    hand_in_world: s.hand,
                    tool_in_world: s.tool,
                    tool_rotation_in_world: s.tool_rotation,
                    distance_m: s.hand.map(|h| (h - s.tool).norm()).unwrap_or(f64::NAN),
                    sensed_distance_m: s.hand.map(|h| (h - s.tool).norm()),
                    hand_sigma_m: s.hand.map(|_| s.hand_sigma_m),
                    q: s.q.to_vec(),
                    qd: s.qd.to_vec(),
                    link_origins_in_world: Vec::new(),
                    tcp_speed_m_s: s.tcp_speed_m_s,
                    min_body_distance_m: s.min_body_distance_m,
                    true_min_body_distance_m: s.min_body_distance_m,
                    true_hand_in_zone: false,
                    ssm_margin_m: s.ssm_margin_m,
                    status: s.status,
                    phase: s.phase,
                    speed_capped: s.speed_capped,
                    fused: Skeleton::empty(TimeNs(0)),
                    fusion_status: s.fusion_status,
                    stage_times: StageTimesNs::default(),
                }
            })
            .collect();
        // The meeting sphere: the one holding the sensed hand at the hand-over (or the
        // hand's last position), else the first.
        let ho = ticks
            .iter()
            .find(|t| t.status == ControlStatus::HandOverReached)
            .or(ticks.iter().rev().find(|t| t.hand_in_world.is_some()));
        let spheres = &self.workspace.meeting_spheres;
        let meeting_sphere = ho
            .and_then(|t| t.hand_in_world)
            .and_then(|h| {
                spheres
                    .iter()
                    .min_by(|a, b| (a.center_m - h).norm().total_cmp(&(b.center_m - h).norm()))
            })
            .or(spheres.first())
            .copied()?;
        let hand_stop_time_s = estimate_hand_stop_s(&ticks, &meeting_sphere, self.period_s);
        let ctx = MetricsContext {
            operational_sphere: self.workspace.operational_sphere,
            meeting_sphere,
            reach_duration_s: 0.0,
            hand_stop_time_s,
            joint_speed_limits: self
                .model
                .joints
                .iter()
                .map(|j| j.limits.velocity)
                .collect(),
            dt_s: self.period_s,
        };
        let mut m = compute_metrics(&ticks, &ctx);
        m.waiting_time_t = None;
        Some(m)
    }
}

/// Below this speed (m/s) the sensed hand counts as at rest for the hand-stop estimate.
pub const HAND_REST_SPEED_M_S: f64 = 0.05;

/// The estimated time the hand stopped (s): the first tick with the sensed hand inside
/// `sphere` and moving slower than [`HAND_REST_SPEED_M_S`] (backward difference over one
/// tick); the hand-over time, or the last tick, when there is none.
fn estimate_hand_stop_s(ticks: &[TickRecord], sphere: &handover_core::Sphere, dt_s: f64) -> f64 {
    for w in ticks.windows(2) {
        if let (Some(a), Some(b)) = (w[0].hand_in_world, w[1].hand_in_world)
            && sphere.contains(&b)
            // Over the ticks' real spacing (T/2 to 1.25 T live), the nominal T if none.
            && (b - a).norm() / (w[1].t_s - w[0].t_s).max(0.25 * dt_s) < HAND_REST_SPEED_M_S
        {
            return w[1].t_s;
        }
    }
    ticks
        .iter()
        .find(|t| t.status == ControlStatus::HandOverReached)
        .or(ticks.last())
        .map(|t| t.t_s)
        .unwrap_or(0.0)
}

/// Locks the loop for the receiver; a poisoned lock (the scheduler panicked inside the
/// loop) ends the receiver with an error. The scheduler does not use it: it recovers a
/// poisoned lock to brake the arm ([`Scheduler::run`]).
fn lock_loop<'a, 'b>(
    live: &'a Mutex<&'b mut LiveLoop>,
) -> Result<std::sync::MutexGuard<'a, &'b mut LiveLoop>> {
    live.lock()
        .map_err(|_| LiveError::Config("a live-loop thread panicked".into()))
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1–99).
///
/// # Errors
/// [`LiveError::Config`] naming the flag when the priority is out of range or the system
/// refuses (no privilege).
fn set_realtime(priority: u8) -> Result<()> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    // The range (1..=99) is checked by `LiveOptions::validate`.
    let flag = format!("--realtime-priority {priority}");
    let value = ThreadPriorityValue::try_from(priority)
        .map_err(|e| LiveError::Config(format!("{flag}: {e}")))?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| {
        LiveError::Config(format!(
            "{flag}: the system refused SCHED_FIFO for the live loop's threads ({e:?}); it \
             needs root or CAP_SYS_NICE, or an RLIMIT_RTPRIO of at least {priority}"
        ))
    })
}

/// The calling thread pinned to one CPU; its previous CPU set is restored when dropped.
struct PinnedThread(nix::sched::CpuSet);

impl PinnedThread {
    /// Pins the calling thread to `cpu` (`what` names the thread in the error).
    ///
    /// # Errors
    /// [`LiveError::Config`] naming the flag when the system refuses (no such CPU, or not
    /// in this process's allowed set).
    fn pin(cpu: usize, what: &str) -> Result<Self> {
        use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
        use nix::unistd::Pid;
        let err = |e: nix::Error| {
            LiveError::Config(format!(
                "--pin-cpus: cannot pin the {what} thread to CPU {cpu}: {e} (CPUs online: {})",
                std::thread::available_parallelism().map_or(0, |n| n.get())
            ))
        };
        // Pid 0: the calling thread.
        let previous = sched_getaffinity(Pid::from_raw(0)).map_err(err)?;
        let mut set = CpuSet::new();
        set.set(cpu).map_err(err)?;
        sched_setaffinity(Pid::from_raw(0), &set).map_err(err)?;
        Ok(Self(previous))
    }
}

impl Drop for PinnedThread {
    fn drop(&mut self) {
        let _ = nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &self.0);
    }
}

/// Robot-state datagrams read per scheduler pass, at most.
const MAX_STATES_PER_PASS: usize = 64;

/// The scheduler thread's part of [`LiveRunner::run`]: the timed work.
struct Scheduler<'a> {
    state_socket: Option<&'a UdpSocket>,
    buf: &'a mut [u8],
    duration_s: Option<f64>,
    start: TimeNs,
}

impl Scheduler<'_> {
    fn run(
        self,
        live: &Mutex<&mut LiveLoop>,
        clock: &WallClock,
        stop: [&AtomicBool; 2],
        planned_wake: &AtomicI64,
    ) -> Result<()> {
        let mut stop_deadline: Option<TimeNs> = None;
        // Set once the lock was found poisoned (the receiver panicked inside the loop).
        let mut panicked = false;
        loop {
            let wake = {
                // A poisoned lock is recovered: commands must not just stop, the arm is
                // braked to rest from the loop's last state, and the session then fails.
                let mut l = live.lock().unwrap_or_else(|poisoned| {
                    if !panicked {
                        tracing::error!("the receiver thread panicked in the live loop; braking");
                    }
                    panicked = true;
                    live.clear_poison();
                    poisoned.into_inner()
                });
                let now = clock.now();
                let end_due = self
                    .duration_s
                    .is_some_and(|d| (now.0 - self.start.0) as f64 * 1e-9 >= d);
                let stop_asked = panicked || stop.iter().any(|f| f.load(Ordering::Relaxed));
                if (end_due || stop_asked) && stop_deadline.is_none() {
                    l.begin_stop(now);
                    stop_deadline = Some(TimeNs(now.0 + 5_000_000_000));
                }
                if let Some(d) = stop_deadline
                    && (l.is_stopped() || now >= d)
                {
                    if panicked {
                        return Err(LiveError::Config(
                            "a live-loop thread panicked; the arm was braked".into(),
                        ));
                    }
                    return Ok(());
                }
                if let Some(s) = self.state_socket {
                    // At most this many per pass: a flood cannot hold the loop here.
                    for _ in 0..MAX_STATES_PER_PASS {
                        let Ok(n) = s.recv(self.buf) else { break };
                        l.on_robot_state(&self.buf[..n], clock.now());
                    }
                }
                l.poll(clock);
                let wake = l.next_wakeup();
                // Under the lock: a datagram handled after this compares with this time.
                planned_wake.store(wake.0, Ordering::Release);
                wake
            };
            let wait_ns = (wake.0 - clock.now().0).clamp(0, 50_000_000);
            if wait_ns > 0 {
                // A futex wait with a timeout; an early `unpark` from the receiver ends it.
                std::thread::park_timeout(std::time::Duration::from_nanos(wait_ns as u64));
            }
        }
    }
}

/// Owns the sockets and drives a [`LiveLoop`].
#[derive(Debug)]
pub struct LiveRunner {
    live: LiveLoop,
    sensor_socket: UdpSocket,
    state_socket: Option<UdpSocket>,
    buf: Box<[u8]>,
    nonblocking: bool,
    duration_s: Option<f64>,
    start: TimeNs,
}

fn bind(addr: SocketAddr, what: &str) -> Result<UdpSocket> {
    UdpSocket::bind(addr).map_err(|e| LiveError::io(format!("binding {what} {addr}"), e))
}

impl LiveRunner {
    /// Binds the sensor port (and the robot-state port), connects the robot command
    /// socket, and builds the loop at the clock's time.
    ///
    /// # Errors
    /// Socket errors (naming the address), the loop's errors.
    pub fn bind(
        setup: &LiveSetup,
        options: &LiveOptions,
        observer: Option<Box<dyn LiveObserver>>,
        clock: &dyn Clock,
    ) -> Result<Self> {
        options.validate()?;
        let sensor_socket = bind(options.listen, "the sensor port")?;
        let state_socket = match options.robot_state_listen {
            Some(a) => {
                let s = bind(a, "the robot-state port")?;
                s.set_nonblocking(true)
                    .map_err(|e| LiveError::io("configuring the robot-state port", e))?;
                Some(s)
            }
            None => None,
        };
        let robot = match options.robot_udp {
            Some(a) => {
                let local: SocketAddr = if a.is_ipv4() {
                    ([0, 0, 0, 0], 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                let s = bind(local, "the robot command socket")?;
                s.connect(a)
                    .map_err(|e| LiveError::io(format!("connecting to the robot at {a}"), e))?;
                s.set_nonblocking(true)
                    .map_err(|e| LiveError::io("configuring the robot command socket", e))?;
                Some(s)
            }
            None => None,
        };
        let start = clock.now();
        let live = LiveLoop::new(setup, options, robot, observer, start)?;
        Ok(Self {
            live,
            sensor_socket,
            state_socket,
            buf: vec![0u8; 65_536].into_boxed_slice(),
            nonblocking: false,
            duration_s: options.duration_s,
            start,
        })
    }

    /// The bound sensor address (the port, when bound to port 0).
    ///
    /// # Errors
    /// The socket's error.
    pub fn sensor_addr(&self) -> Result<SocketAddr> {
        self.sensor_socket
            .local_addr()
            .map_err(|e| LiveError::io("reading the sensor port", e))
    }

    /// The bound robot-state address, if any.
    pub fn robot_state_addr(&self) -> Option<SocketAddr> {
        self.state_socket.as_ref().and_then(|s| s.local_addr().ok())
    }

    /// The loop.
    pub fn live(&self) -> &LiveLoop {
        &self.live
    }

    /// The loop, mutably (tests: `begin_stop`).
    pub fn live_mut(&mut self) -> &mut LiveLoop {
        &mut self.live
    }

    fn drain_state(&mut self, now: TimeNs) {
        if let Some(s) = &self.state_socket {
            while let Ok(n) = s.recv(&mut self.buf) {
                self.live.on_robot_state(&self.buf[..n], now);
            }
        }
    }

    /// Virtual-time step (tests, faster than real time): handles every datagram waiting on
    /// the sockets (non-blocking), then what is due at the clock's time.
    pub fn pump(&mut self, clock: &dyn Clock) {
        if !self.nonblocking {
            let _ = self.sensor_socket.set_nonblocking(true);
            self.nonblocking = true;
        }
        self.drain_state(clock.now());
        while let Ok(n) = self.sensor_socket.recv(&mut self.buf) {
            let n = n.min(self.buf.len());
            let (live, buf) = (&mut self.live, &self.buf);
            live.on_datagram(&buf[..n], clock);
        }
        self.live.poll(clock);
    }

    /// Runs in real time until `--duration-s` has passed or `stop` is set, then brakes the
    /// arm to rest (at most 5 s more).
    ///
    /// Two threads of their own share the loop behind a mutex (uncontended almost always:
    /// each holds it for tens of µs at most); the caller's thread only waits for them, so
    /// `--realtime-priority` and `--pin-cpus` never change it:
    /// - the **receiver** blocks on the sensor port, stamps each datagram with the clock and
    ///   handles it at once, in its own thread: parse, and when the tick is due, fusion →
    ///   controller → the first command. Nothing hands the frame to another thread in
    ///   between, so `receive_to_command_us` is the work itself (no cross-thread wake-up,
    ///   which on a virtual machine costs 50–100 µs). Datagrams that arrive while it works
    ///   wait in the kernel's socket buffer.
    ///   Between frames, [`WARM_UP_LEAD_S`] before the next set is due, it runs the cache
    ///   warm-up ([`LiveOptions::warm_up`], [`LiveLoop::warm_up`]); it waits for that time
    ///   with `ppoll` on the socket, so a datagram that comes first is received at once.
    /// - the **scheduler** sleeps until the next thing due ([`LiveLoop::next_wakeup`]: a
    ///   command slot, a tick deadline, the watchdog), reads the robot-state port, and runs
    ///   [`LiveLoop::poll`]. The receiver wakes it early when a datagram moved that time
    ///   forward.
    ///
    /// Each thread is pinned and put under SCHED_FIFO before any datagram is read or any
    /// command sent: the scheduler sets itself up, then starts the receiver, which sets
    /// itself up and reports back; a refusal ends the session before the first command.
    /// A receiver failure (a socket error, a panic) makes the scheduler brake the arm to
    /// rest before the session ends with the error.
    ///
    /// # Errors
    /// A socket error other than a timeout; a refused pinning or priority; a panic in
    /// either thread.
    pub fn run(&mut self, clock: &WallClock, stop: &AtomicBool) -> Result<()> {
        let socket = self
            .sensor_socket
            .try_clone()
            .map_err(|e| LiveError::io("cloning the sensor socket", e))?;
        socket
            .set_read_timeout(Some(std::time::Duration::from_millis(50)))
            .map_err(|e| LiveError::io("configuring the sensor port", e))?;
        // `pump` may have made the (shared) socket non-blocking.
        socket
            .set_nonblocking(false)
            .map_err(|e| LiveError::io("configuring the sensor port", e))?;
        self.nonblocking = false;
        let realtime = self.live.realtime_priority;
        let busy_poll = self.live.busy_poll;
        // The receiver waits in ppoll for the warm-up's time (else it blocks in `recv`).
        let warming = self.live.warm_up && !busy_poll;
        // How often it reads the loop's due time when it knows none: at most 4 ms, and a
        // quarter period at high sensor rates (a tick the scheduler ran sets one at least
        // T/2 − lead ahead).
        let refresh_ns = WARM_UP_REFRESH_NS.min(self.live.period_ns / 4).max(100_000);
        let lead_ns = (WARM_UP_LEAD_S * 1e9) as i64;
        if busy_poll {
            socket
                .set_nonblocking(true)
                .map_err(|e| LiveError::io("configuring the sensor port", e))?;
        }
        let pin_receiver = self.live.pin_cpus.first().copied();
        let pin_scheduler = self.live.pin_cpus.get(1).copied().or(pin_receiver);
        let done = AtomicBool::new(false);
        // Set by the receiver when it fails: the scheduler brakes the arm and ends.
        let failed = AtomicBool::new(false);
        // The scheduler's planned wake-up (ns on the clock), for the receiver to compare.
        let planned_wake = AtomicI64::new(i64::MIN);
        let Self {
            live,
            state_socket,
            buf,
            duration_s,
            start,
            ..
        } = self;
        let sched = Scheduler {
            state_socket: state_socket.as_ref(),
            buf,
            duration_s: *duration_s,
            start: *start,
        };
        let live = Mutex::new(live);
        std::thread::scope(|scope| {
            let (live, done, failed, planned_wake) = (&live, &done, &failed, &planned_wake);
            // The scheduler runs in a thread of its own, so that `--pin-cpus` and
            // `--realtime-priority` never change the caller's thread (a library caller's, or
            // the bench's, whose later sessions would otherwise inherit SCHED_FIFO).
            let scheduler_handle = scope.spawn(move || -> Result<()> {
                // Set on every exit, a panic included, so the receiver ends and the scope
                // returns.
                let _done = DoneGuard(done);
                // Its own set-up first: on a refusal no receiver was started, nothing sent.
                let _pinned = pin_scheduler
                    .map(|c| PinnedThread::pin(c, "scheduler"))
                    .transpose()?;
                if let Some(p) = realtime {
                    set_realtime(p)?;
                }
                let scheduler = std::thread::current();
                let (ready_tx, ready_rx) = sync_channel::<bool>(1);
                let receiver = scope.spawn(move || -> Result<()> {
                    // Sets `failed` and wakes the scheduler on every exit but a normal one
                    // (a panic included), so that it brakes the arm.
                    let mut failing = FailGuard {
                        failed,
                        scheduler: &scheduler,
                        armed: true,
                    };
                    // Held to the thread's end (its own thread: nothing to restore after).
                    let pinned = pin_receiver
                        .map(|c| PinnedThread::pin(c, "receiver"))
                        .transpose();
                    let started = pinned.and_then(|p| {
                        realtime.map(set_realtime).transpose()?;
                        Ok(p)
                    });
                    let _ = ready_tx.send(started.is_ok());
                    let _pinned = started?;
                    let mut rbuf = vec![0u8; 65_536];
                    // When the cache warm-up is due as last read from the loop
                    // (`LiveLoop::warm_up_at`), and a due time that passed while a
                    // datagram was handled (skipped: the frame set may be about to arrive).
                    let mut warm_at: Option<TimeNs> = None;
                    let mut skipped: Option<TimeNs> = None;
                    while !done.load(Ordering::Relaxed) {
                        if warming {
                            // Without a blocking receive: a ppoll until a datagram, the
                            // warm-up's time or, without one, the refresh time (the
                            // scheduler's ticks set a due time the receiver must read);
                            // at most 50 ms, so `done` is seen. SO_RCVTIMEO counts in
                            // jiffies (4 ms here); ppoll's timeout is a high-resolution
                            // timer.
                            let target = warm_at.filter(|&at| Some(at) != skipped);
                            let left_ns = match target {
                                Some(at) => (at.0 - clock.now().0).min(RECEIVE_WAIT_MAX_NS),
                                None => refresh_ns,
                            };
                            if left_ns <= 0 {
                                skipped = target;
                                continue;
                            }
                            if !wait_readable(&socket, left_ns)? {
                                // Timed out (or interrupted): warm up if the loop's own due
                                // time has come and its frame set is not due yet (a due
                                // time found late, within the lead, is skipped: the set may
                                // be arriving), else learn it.
                                let mut l = lock_loop(live)?;
                                let now = clock.now();
                                match l.warm_up_at() {
                                    Some(at) if Some(at) == skipped || now < at => {}
                                    Some(at) if now.0 - at.0 < lead_ns => l.warm_up(),
                                    Some(at) => skipped = Some(at),
                                    None => {}
                                }
                                warm_at = l.warm_up_at();
                                continue;
                            }
                        }
                        match socket.recv(&mut rbuf) {
                            Ok(n) => {
                                let received = clock.now();
                                let n = n.min(MAX_DATAGRAM_BYTES + 1);
                                let wake = {
                                    let mut l = lock_loop(live)?;
                                    l.on_datagram_at(&rbuf[..n], received, clock);
                                    warm_at = l.warm_up_at();
                                    l.next_wakeup()
                                };
                                if wake.0 < planned_wake.load(Ordering::Acquire) {
                                    scheduler.unpark();
                                }
                            }
                            Err(e)
                                if matches!(
                                    e.kind(),
                                    std::io::ErrorKind::WouldBlock
                                        | std::io::ErrorKind::TimedOut
                                        | std::io::ErrorKind::Interrupted
                                        | std::io::ErrorKind::ConnectionRefused
                                ) =>
                            {
                                if busy_poll {
                                    std::hint::spin_loop();
                                }
                            }
                            Err(e) => {
                                tracing::error!("receiving on the sensor port: {e}; braking");
                                return Err(LiveError::io("receiving on the sensor port", e));
                            }
                        }
                    }
                    failing.armed = false;
                    Ok(())
                });
                let joined = |h: std::thread::ScopedJoinHandle<'_, Result<()>>| {
                    h.join().unwrap_or_else(|_| {
                        Err(LiveError::Config("the receiver thread panicked".into()))
                    })
                };
                // Nothing is ticked or sent until the receiver is set up too.
                if ready_rx.recv() != Ok(true) {
                    done.store(true, Ordering::Relaxed);
                    return joined(receiver).and(Err(LiveError::Config(
                        "the receiver thread did not start".into(),
                    )));
                }
                let result = sched.run(live, clock, [stop, failed], planned_wake);
                done.store(true, Ordering::Relaxed);
                result.and(joined(receiver))
            });
            scheduler_handle
                .join()
                .unwrap_or_else(|_| Err(LiveError::Config("the scheduler thread panicked".into())))
        })
    }

    /// Ends the session and returns its summary.
    pub fn finish(self, clock: &dyn Clock) -> LiveSummary {
        self.live.finish(clock.now())
    }
}

/// Writes `summary.json` into `dir` atomically: into a fresh temporary sibling folder
/// renamed to `dir` when `dir` does not exist yet, else as a temporary file renamed over
/// `dir/summary.json`.
///
/// # Errors
/// [`LiveError::Write`] naming the path.
pub fn write_summary(dir: &Path, summary: &LiveSummary) -> Result<PathBuf> {
    let text = serde_json::to_string_pretty(summary).map_err(|e| LiveError::Write {
        path: dir.join("summary.json"),
        source: std::io::Error::other(e),
    })?;
    let werr = |path: &Path| {
        let path = path.to_owned();
        move |source| LiveError::Write { path, source }
    };
    let target = dir.join("summary.json");
    if dir.exists() {
        let tmp = dir.join(format!(".summary.json.tmp-{}", std::process::id()));
        std::fs::write(&tmp, &text).map_err(werr(&tmp))?;
        std::fs::rename(&tmp, &target).map_err(werr(&target))?;
    } else {
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
        if let Some(p) = parent {
            std::fs::create_dir_all(p).map_err(werr(p))?;
        }
        let tmp = parent
            .unwrap_or(Path::new("."))
            .join(format!(".{name}.tmp-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).map_err(werr(&tmp))?;
        std::fs::write(tmp.join("summary.json"), &text).map_err(werr(&tmp))?;
        std::fs::rename(&tmp, dir).map_err(werr(dir))?;
    }
    Ok(target)
}

/// `handover live`: binds, runs in real time on the wall clock until `duration_s` or
/// `stop`, brakes, and writes `summary.json` into `options.out`.
///
/// # Errors
/// Socket and output errors.
pub fn run_live(
    setup: &LiveSetup,
    options: &LiveOptions,
    observer: Option<Box<dyn LiveObserver>>,
    stop: &AtomicBool,
) -> Result<LiveSummary> {
    let clock = crate::clock::WallClock::new();
    let mut runner = LiveRunner::bind(setup, options, observer, &clock)?;
    tracing::info!("listening for sensor frames on {}", runner.sensor_addr()?);
    // The summary is written also when the session failed (what it saw is worth keeping).
    let ran = runner.run(&clock, stop);
    let summary = runner.finish(&clock);
    if let Some(dir) = &options.out {
        write_summary(dir, &summary)?;
    }
    ran.map(|()| summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_rates_and_durations_are_refused_by_name() {
        let mut o = LiveOptions::new("127.0.0.1:0".parse().unwrap());
        assert!(o.validate().is_ok());
        for bad in [1e10, 0.5, f64::NAN] {
            o.robot_rate_hz = bad;
            let e = o.validate().unwrap_err().to_string();
            assert!(
                e.starts_with("robot_rate_hz (--robot-rate-hz): must be in [1, 2000]"),
                "{e}"
            );
        }
        o.robot_rate_hz = 2000.0;
        for bad in [1e9, f64::INFINITY, 0.0] {
            o.duration_s = Some(bad);
            let e = o.validate().unwrap_err().to_string();
            assert!(e.starts_with("duration_s"), "{e}");
        }
        o.duration_s = Some(86_400.0);
        assert!(o.validate().is_ok());
        for bad in [0, 100, 255] {
            o.realtime_priority = Some(bad);
            let e = o.validate().unwrap_err().to_string();
            assert!(
                e.starts_with("realtime_priority (--realtime-priority)"),
                "{e}"
            );
        }
        o.realtime_priority = Some(99);
        assert!(o.validate().is_ok());
    }

    #[test]
    fn pinning_checks_its_cpus_and_restores_the_thread() {
        let mut o = LiveOptions::new("127.0.0.1:0".parse().unwrap());
        o.pin_cpus = vec![0, 1, 0];
        let e = o.validate().unwrap_err().to_string();
        assert!(e.starts_with("pin_cpus (--pin-cpus): at most two"), "{e}");
        o.pin_cpus = vec![MAX_PIN_CPU];
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("CPU 1024 is out of range"), "{e}");
        // On a thread of its own: pinned to CPU 0 while held, the old set back after.
        std::thread::spawn(|| {
            use nix::sched::sched_getaffinity;
            use nix::unistd::Pid;
            let before = sched_getaffinity(Pid::from_raw(0)).unwrap();
            {
                let _p = PinnedThread::pin(0, "test").unwrap();
                let now = sched_getaffinity(Pid::from_raw(0)).unwrap();
                assert!(now.is_set(0).unwrap());
                assert!((1..64).all(|c| !now.is_set(c).unwrap()));
            }
            assert_eq!(sched_getaffinity(Pid::from_raw(0)).unwrap(), before);
            // A CPU the machine does not have is refused by name.
            let e = PinnedThread::pin(MAX_PIN_CPU - 1, "receiver")
                .err()
                .unwrap();
            assert!(
                e.to_string()
                    .contains("--pin-cpus: cannot pin the receiver thread to CPU 1023"),
                "{e}"
            );
        })
        .join()
        .unwrap();
    }

    #[test]
    fn busy_poll_real_time_on_one_cpu_is_refused_by_name() {
        let mut o = LiveOptions::new("127.0.0.1:0".parse().unwrap());
        o.busy_poll = true;
        o.realtime_priority = Some(10);
        for pins in [vec![1], vec![1, 1]] {
            o.pin_cpus = pins;
            let e = o.validate().unwrap_err().to_string();
            assert!(
                e.starts_with("busy_poll (--busy-poll) with realtime_priority")
                    && e.contains("--pin-cpus 1")
                    && e.contains("share CPU 1"),
                "{e}"
            );
        }
        // Two CPUs, no pinning, or without one of the two flags: accepted.
        o.pin_cpus = vec![1, 0];
        assert!(o.validate().is_ok());
        o.pin_cpus = vec![];
        assert!(o.validate().is_ok());
        o.pin_cpus = vec![1];
        o.realtime_priority = None;
        assert!(o.validate().is_ok());
        o.realtime_priority = Some(10);
        o.busy_poll = false;
        assert!(o.validate().is_ok());
    }

    #[test]
    fn the_scheduler_brakes_and_fails_on_a_poisoned_loop() {
        // The receiver panicking inside the loop poisons its lock: the scheduler recovers
        // the loop, brakes it to rest and ends with an error (it used to end at once,
        // without braking: the commands just stopped).
        let mut scenario = Scenario::paper_protocol();
        scenario.calibrate_sensors = false;
        let poses = scenario
            .sensors
            .sensors()
            .unwrap()
            .iter()
            .map(|k| (k.name.clone(), k.world_from_sensor))
            .collect::<Vec<_>>();
        let setup = LiveSetup::new(scenario, None, poses).unwrap();
        let mut o = LiveOptions::new("127.0.0.1:0".parse().unwrap());
        o.foxglove_port = None;
        let clock = WallClock::new();
        let mut live = LiveLoop::new(&setup, &o, None, None, clock.now()).unwrap();
        let m = Mutex::new(&mut live);
        std::thread::scope(|s| {
            let r = s
                .spawn(|| {
                    let _g = m.lock().unwrap();
                    panic!("injected: the receiver panics holding the loop");
                })
                .join();
            assert!(r.is_err());
        });
        assert!(m.is_poisoned());
        let (stop, failed) = (AtomicBool::new(false), AtomicBool::new(false));
        let mut buf = vec![0u8; 1024];
        let sched = Scheduler {
            state_socket: None,
            buf: &mut buf,
            duration_s: None,
            start: clock.now(),
        };
        let e = sched
            .run(&m, &clock, [&stop, &failed], &AtomicI64::new(i64::MIN))
            .unwrap_err()
            .to_string();
        assert!(e.contains("panicked; the arm was braked"), "{e}");
        assert!(!m.is_poisoned(), "recovered");
        let _ = m.into_inner();
        assert!(live.is_stopped(), "braked to rest");
        let summary = live.finish(clock.now());
        assert!(
            summary.events.iter().any(|e| e.event == "shutdown"),
            "{:?}",
            summary.events
        );
    }

    #[test]
    fn the_done_guard_sets_its_flag_on_unwind() {
        let done = AtomicBool::new(false);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let _g = DoneGuard(&done);
            panic!("loop thread");
        }));
        assert!(r.is_err());
        assert!(done.load(Ordering::Relaxed));
    }

    #[test]
    fn hermite_segment_matches_its_ends_and_holds_after() {
        let mut seg = Segment::at_rest([0.0; ROBOT_DOF]);
        seg.t0 = TimeNs(0);
        seg.q0 = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        seg.qd0 = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        seg.q1 = [0.1, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        seg.qd1 = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let (mut q, mut qd) = ([0.0; ROBOT_DOF], [0.0; ROBOT_DOF]);
        let p = 0.1;
        seg.eval(TimeNs(0), p, &mut q, &mut qd);
        assert!((q[0] - 0.0).abs() < 1e-12 && (qd[0] - 1.0).abs() < 1e-12);
        seg.eval(TimeNs::from_secs_f64(p), p, &mut q, &mut qd);
        assert!((q[0] - 0.1).abs() < 1e-12 && (qd[0] - 2.0).abs() < 1e-9);
        // The velocity is the derivative of the position (central difference).
        let h = 1e-6;
        let mut qa = [0.0; ROBOT_DOF];
        let mut qb = [0.0; ROBOT_DOF];
        let mut tmp = [0.0; ROBOT_DOF];
        seg.eval(TimeNs::from_secs_f64(0.04 - h), p, &mut qa, &mut tmp);
        seg.eval(TimeNs::from_secs_f64(0.04 + h), p, &mut qb, &mut tmp);
        seg.eval(TimeNs::from_secs_f64(0.04), p, &mut q, &mut qd);
        assert!(((qb[0] - qa[0]) / (2.0 * h) - qd[0]).abs() < 1e-3);
        // Past the end: on at q̇1 for a quarter period, then held.
        seg.eval(TimeNs::from_secs_f64(0.11), p, &mut q, &mut qd);
        assert!((q[0] - (0.1 + 2.0 * 0.01)).abs() < 1e-9 && qd[0] == 2.0);
        seg.eval(TimeNs::from_secs_f64(0.5), p, &mut q, &mut qd);
        assert!((q[0] - (0.1 + 2.0 * 0.025)).abs() < 1e-9 && qd[0] == 0.0);
        assert_eq!(q[1], 1.0);
    }
}
