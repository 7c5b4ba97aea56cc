//! Live mode: the offline pipeline's fusion, controller and servo model
//! ([`handover_sim::TickCore`]) on a wall clock, fed by skeleton frames over UDP, driving a
//! robot over UDP; and the sender (`handover stream`) that plays recordings or views as
//! sensors would.
//!
//! # Concepts
//! - [`datagram`]: the JSON formats (sensor frame, robot command, robot state).
//! - [`LiveLoop`]: frames in ([`LiveLoop::on_datagram`]), sensor ticks, the watchdog, the
//!   command stream at the robot rate ([`LiveLoop::poll`]), the session's
//!   [`LiveSummary`]. It reads time only from an injected [`Clock`] ([`WallClock`] for the
//!   program, [`ManualClock`] for tests), so tests run faster than real time and
//!   deterministically.
//! - [`LiveRunner`]: the sockets around a loop; [`run_live`] is `handover live`.
//! - [`LiveObserver`]: a visualisation hook on its own thread, fed [`TickSnapshot`]s
//!   through a bounded channel (dropped, and counted, when full).
//! - [`StreamPlan`], [`Streamer`], [`stream()`]: `handover stream`.
//!
//! Everything is documented for users in `docs/live.md`.
//!
//! # Units
//! SI; the world frame is F_R at the robot base, z up; sensor frames are Kinect v2 camera
//! space.
#![warn(missing_docs)]

pub mod clock;
pub mod datagram;
mod error;
mod live;
pub mod stats;
pub mod stream;

pub use clock::{Clock, ManualClock, WallClock};
pub use error::{LiveError, Result};
pub use live::{
    DropCounts, DropReason, FOLLOWING_ERROR_RAD, HAND_REST_SPEED_M_S, LINK_ORIGINS, LatencySummary,
    LiveEvent, LiveLoop, LiveObserver, LiveOptions, LiveRunner, LiveSetup, LiveSummary,
    MAX_DURATION_S, MAX_ROBOT_RATE_HZ, MAX_SENSORS, MAX_STAMP_AHEAD_S, MIN_DELAY_WINDOW_S,
    MIN_TICK_SPACING_PERIODS, OBSERVER_CHANNEL_CAPACITY, RESERVED_SENSOR_NAME,
    SENDER_RESTART_FRAMES_BACK, SENDER_RESTART_GAP_PERIODS, SENSOR_LOST_PERIODS,
    STOPPED_JOINT_SPEED_RAD_S, SensorCounts, TIMER_TICK_PERIODS, TickInfo, TickSnapshot,
    WAIT_FOR_SENSORS_PERIODS, WARM_UP_LEAD_S, run_live, write_summary,
};
pub use stream::{StreamFaults, StreamPlan, StreamReport, Streamer, stream};
