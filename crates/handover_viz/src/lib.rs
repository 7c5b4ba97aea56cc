//! The live view of the hand-over cell through the official Foxglove SDK (the `foxglove`
//! crate, MIT): one [`LiveViz`] publishes the robot, the skeletons, the workspace, the
//! target and the controller's status on a set of channels, and the SDK sends the same
//! channels to its WebSocket server (the Foxglove app connects to
//! `ws://localhost:8765`) and/or to an MCAP file. Every message uses one of Foxglove's
//! built-in schemas (protobuf encoding), except `/status`, whose schema the SDK derives from
//! [`HandoverStatus`]; nothing here writes a schema by hand.
//!
//! # Channels
//! | topic | schema | content |
//! |---|---|---|
//! | `/robot` | `foxglove.SceneUpdate` | entity `robot`: the link origins as a line strip, a sphere per joint, the tool as a cube |
//! | `/skeleton/fused` | `foxglove.SceneUpdate` | entity `fused`: the fused skeleton, bones ([`handover_core::KINECT_V2_BONES`]) and joints |
//! | `/skeleton/<sensor>` | `foxglove.SceneUpdate` | entity `<sensor>`: that sensor's skeleton in F_R (one channel per sensor name, created when first seen) |
//! | `/workspace` | `foxglove.SceneUpdate` | entity `workspace`: V_OS, the four V_MP with labels, the table; latched: a client that subscribes later gets the last one at once |
//! | `/target` | `foxglove.SceneUpdate` | entity `target`: the target the controller follows, the true hand when known, the tool |
//! | `/status` | `handoverstatus.HandoverStatus` | status, phase, latency_us, distance, TCP speed, fusion (one message per tick; plot `/status.latency_us`) |
//! | `/tf` | `foxglove.FrameTransforms` | `world → base` (identity: F_R is at the base), `base → tool` (F_e) |
//! | `/joint_states` | `foxglove.JointStates` | `joint_1` … `joint_n`: q (rad), q̇ (rad/s), when the tick carries them |
//! | `/log` | `foxglove.Log` | text events ([`LiveViz::log_text`], e.g. the start of each offline run) |
//!
//! Everything is in the frame `world` = F_R (the robot base on the table top, z up), in
//! metres. The channels are created at [`LiveViz::start`] (so a client sees them advertised
//! before the first tick), except `/skeleton/<sensor>`, which is created at the first tick that
//! carries that sensor.
//!
//! # Clock
//! [`VizClock::Wall`] (the default, for live use) stamps every message with the wall clock
//! at publication; [`VizClock::Stamp`] logs a tick at `log_time = epoch_ns + stamp_s · 10⁹`
//! ns and puts the same time in the messages' `timestamp` fields (the offline replay uses
//! `epoch_ns = 0` and the simulated time).
//!
//! # Instances
//! Each [`LiveViz`] has its own SDK [`foxglove::Context`], so two instances in one process
//! (parallel tests) share no channel and no sink; the WebSocket servers run on the SDK's
//! shared tokio runtime. [`LiveViz::close`] (or dropping it) stops the server, closing its
//! port, and finishes the MCAP file.

#![warn(missing_docs)]

mod error;
pub mod scene;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use foxglove::messages as fg;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Channel, Context, McapWriteOptions, PartialMetadata, WebSocketServerHandle};
use handover_core::{Skeleton, Workspace};

pub use error::VizError;

/// Topic of the robot.
pub const TOPIC_ROBOT: &str = "/robot";
/// Topic of the fused skeleton.
pub const TOPIC_SKELETON_FUSED: &str = "/skeleton/fused";
/// Prefix of the per-sensor skeleton topics (`/skeleton/<sensor>`).
pub const TOPIC_SKELETON_PREFIX: &str = "/skeleton/";
/// Topic of the workspace (latched).
pub const TOPIC_WORKSPACE: &str = "/workspace";
/// Topic of the target.
pub const TOPIC_TARGET: &str = "/target";
/// Topic of the controller's status.
pub const TOPIC_STATUS: &str = "/status";
/// Topic of the frame transforms.
pub const TOPIC_TF: &str = "/tf";
/// Topic of the joint states.
pub const TOPIC_JOINT_STATES: &str = "/joint_states";
/// Topic of text events.
pub const TOPIC_LOG: &str = "/log";

/// Schema name of the scene topics.
pub const SCHEMA_SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Schema name of `/tf`.
pub const SCHEMA_FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// Schema name of `/joint_states`.
pub const SCHEMA_JOINT_STATES: &str = "foxglove.JointStates";
/// Schema name of `/log`.
pub const SCHEMA_LOG: &str = "foxglove.Log";
/// Schema name of `/status` (derived by the SDK from [`HandoverStatus`]).
pub const SCHEMA_STATUS: &str = "handoverstatus.HandoverStatus";

/// The channels created at start, with their schema names, in the order of the module docs
/// (the per-sensor skeleton channels come on top).
pub const FIXED_CHANNELS: [(&str, &str); 8] = [
    (TOPIC_ROBOT, SCHEMA_SCENE_UPDATE),
    (TOPIC_SKELETON_FUSED, SCHEMA_SCENE_UPDATE),
    (TOPIC_WORKSPACE, SCHEMA_SCENE_UPDATE),
    (TOPIC_TARGET, SCHEMA_SCENE_UPDATE),
    (TOPIC_STATUS, SCHEMA_STATUS),
    (TOPIC_TF, SCHEMA_FRAME_TRANSFORMS),
    (TOPIC_JOINT_STATES, SCHEMA_JOINT_STATES),
    (TOPIC_LOG, SCHEMA_LOG),
];

/// Which time the messages carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VizClock {
    /// The wall clock at publication (Unix time); `stamp_s` is only shown in `/status`.
    #[default]
    Wall,
    /// `log_time = epoch_ns + round(stamp_s · 10⁹)` ns (negative stamps clamp to `epoch_ns`).
    Stamp {
        /// The log time (ns) of `stamp_s = 0`.
        epoch_ns: u64,
    },
}

/// How to start a [`LiveViz`].
#[derive(Debug, Clone, PartialEq)]
pub struct VizOptions {
    /// The WebSocket server's port: `None` = no server, `Some(0)` = an ephemeral port (read
    /// it back with [`LiveViz::websocket_port`]). The CLI's default is 8765.
    pub websocket_port: Option<u16>,
    /// The address the server binds: `127.0.0.1` (default, this machine only) or `0.0.0.0`
    /// (every interface).
    pub websocket_host: String,
    /// Where to record the same channels as MCAP (`None` = no file). An existing file is
    /// replaced.
    pub mcap_path: Option<PathBuf>,
    /// Which time the messages carry.
    pub clock: VizClock,
    /// The server's name, shown by the Foxglove app.
    pub server_name: String,
}

impl Default for VizOptions {
    fn default() -> Self {
        Self {
            websocket_port: None,
            websocket_host: "127.0.0.1".into(),
            mcap_path: None,
            clock: VizClock::Wall,
            server_name: "handover".into(),
        }
    }
}

/// One tick of the cell, everything in F_R (m). Build it with `..Default::default()` for the
/// fields you do not have.
#[derive(Debug, Clone, Copy)]
pub struct VizTick<'a> {
    /// The tick's time (s): the simulation or session clock.
    pub stamp_s: f64,
    /// The robot's link origins in F_R (m), base first, drawn as a line strip with joints.
    pub link_origins_m: &'a [[f64; 3]],
    /// The tool (F_e) position in F_R (m).
    pub tool_m: [f64; 3],
    /// The fused skeleton in F_R.
    pub fused: Option<&'a Skeleton>,
    /// Each sensor's skeleton in F_R, by sensor name (`sensor_a`, …).
    pub sensors: &'a [(&'a str, &'a Skeleton)],
    /// The target the controller follows (the sensed hand), F_R (m).
    pub target_m: Option<[f64; 3]>,
    /// The controller's status (`ControlStatus::name`, e.g. `following`, `stale_input`).
    pub status: &'a str,
    /// The hand-over phase (`HandOverPhase::name`, e.g. `approach`).
    pub phase: &'a str,
    /// Latency of this tick (µs), e.g. received → command sent; NaN when not measured.
    pub latency_us: f64,
    /// The tool's orientation in F_R as `[x, y, z, w]`, when known.
    pub tool_xyzw: Option<[f64; 4]>,
    /// The true hand in F_R (m), when known (the simulator's truth).
    pub hand_true_m: Option<[f64; 3]>,
    /// Joint positions q (rad); `/joint_states` is published only when not empty.
    pub q_rad: &'a [f64],
    /// Joint speeds q̇ (rad/s), same length as `q_rad` (or empty).
    pub qd_rad_s: &'a [f64],
    /// Tool–hand distance (m); NaN when unknown.
    pub distance_m: f64,
    /// TCP speed (m/s); NaN when unknown.
    pub tcp_speed_m_s: f64,
    /// The fusion's status (`both`, `only_a`, `only_b`, `stale`), or empty.
    pub fusion: &'a str,
}

impl Default for VizTick<'_> {
    fn default() -> Self {
        Self {
            stamp_s: 0.0,
            link_origins_m: &[],
            tool_m: [f64::NAN; 3],
            fused: None,
            sensors: &[],
            target_m: None,
            status: "",
            phase: "",
            latency_us: f64::NAN,
            tool_xyzw: None,
            hand_true_m: None,
            q_rad: &[],
            qd_rad_s: &[],
            distance_m: f64::NAN,
            tcp_speed_m_s: f64::NAN,
            fusion: "",
        }
    }
}

/// The `/status` message; its schema (`handoverstatus.HandoverStatus`, protobuf) is derived
/// by the SDK from this struct.
#[derive(Debug, Clone, PartialEq, foxglove::Encode)]
pub struct HandoverStatus {
    /// The tick's time (s), [`VizTick::stamp_s`].
    pub stamp_s: f64,
    /// The controller's status.
    pub status: String,
    /// The hand-over phase.
    pub phase: String,
    /// Latency (µs); NaN when not measured.
    pub latency_us: f64,
    /// Tool–hand distance (m); NaN when unknown.
    pub distance_m: f64,
    /// TCP speed (m/s); NaN when unknown.
    pub tcp_speed_m_s: f64,
    /// The fusion's status, or empty.
    pub fusion: String,
}

/// How many messages went to one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicCount {
    /// The topic.
    pub topic: String,
    /// Its schema name.
    pub schema: String,
    /// Messages published on it.
    pub messages: u64,
}

/// The latched workspace: the last `/workspace` message, sent to each client that
/// subscribes to `/workspace`.
struct Latch {
    channel: Arc<Channel<fg::SceneUpdate>>,
    last: Mutex<Option<fg::SceneUpdate>>,
}

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView<'_>) {
        if channel.topic() != TOPIC_WORKSPACE {
            return;
        }
        let last = self.last.lock().unwrap_or_else(PoisonError::into_inner);
        if let (Some(msg), Some(sink)) = (last.as_ref(), client.sink_id()) {
            self.channel
                .log_with_meta_to_sink(msg, PartialMetadata::default(), Some(sink));
        }
    }
}

/// The live view: a Foxglove SDK context with the channels of the module docs, a WebSocket
/// server and/or an MCAP writer. `Send + Sync`: publish from any thread.
pub struct LiveViz {
    context: Arc<Context>,
    clock: VizClock,
    server: Option<WebSocketServerHandle>,
    mcap: Option<(PathBuf, foxglove::McapWriterHandle<BufWriter<File>>)>,
    robot: Channel<fg::SceneUpdate>,
    fused: Channel<fg::SceneUpdate>,
    latch: Arc<Latch>,
    target: Channel<fg::SceneUpdate>,
    status: Channel<HandoverStatus>,
    tf: Channel<fg::FrameTransforms>,
    joints: Channel<fg::JointStates>,
    log: Channel<fg::Log>,
    sensors: Mutex<BTreeMap<String, Channel<fg::SceneUpdate>>>,
    counts: Mutex<BTreeMap<String, TopicCount>>,
    last_stamp_s: Mutex<f64>,
}

impl std::fmt::Debug for LiveViz {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveViz")
            .field("clock", &self.clock)
            .field("websocket_port", &self.websocket_port())
            .field("mcap", &self.mcap.as_ref().map(|m| &m.0))
            .finish_non_exhaustive()
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl LiveViz {
    /// Starts the MCAP writer (if `opts.mcap_path`) and the WebSocket server (if
    /// `opts.websocket_port`) on a fresh SDK context, and creates the fixed channels.
    ///
    /// # Errors
    /// [`VizError::Mcap`] when the file cannot be created, [`VizError::Server`] when the
    /// server cannot bind (port in use, bad host).
    pub fn start(opts: VizOptions) -> Result<Self, VizError> {
        let context = Context::new();
        let mcap = match &opts.mcap_path {
            Some(path) => {
                let options = McapWriteOptions::new()
                    .compression(None)
                    .library(concat!("handover_viz ", env!("CARGO_PKG_VERSION")));
                let err = |message: String| VizError::Mcap {
                    path: path.clone(),
                    message,
                };
                // File::create, not the SDK's create_new_buffered_file: an existing file (a
                // second run into the same directory) is replaced, not an error.
                let file = File::create(path).map_err(|e| err(e.to_string()))?;
                let handle = context
                    .mcap_writer_with_options(options)
                    .create(BufWriter::new(file))
                    .map_err(|e| err(e.to_string()))?;
                Some((path.clone(), handle))
            }
            None => None,
        };
        let scene = |topic: &str| context.channel_builder(topic).build::<fg::SceneUpdate>();
        let latch = Arc::new(Latch {
            channel: Arc::new(scene(TOPIC_WORKSPACE)),
            last: Mutex::new(None),
        });
        let mut viz = Self {
            robot: scene(TOPIC_ROBOT),
            fused: scene(TOPIC_SKELETON_FUSED),
            target: scene(TOPIC_TARGET),
            status: context.channel_builder(TOPIC_STATUS).build(),
            tf: context.channel_builder(TOPIC_TF).build(),
            joints: context.channel_builder(TOPIC_JOINT_STATES).build(),
            log: context.channel_builder(TOPIC_LOG).build(),
            latch,
            context,
            clock: opts.clock,
            server: None,
            mcap,
            sensors: Mutex::new(BTreeMap::new()),
            counts: Mutex::new(BTreeMap::new()),
            last_stamp_s: Mutex::new(0.0),
        };
        if let Some(port) = opts.websocket_port {
            let server = viz
                .context
                .websocket_server()
                .name(opts.server_name.clone())
                .bind(opts.websocket_host.clone(), port)
                .listener(viz.latch.clone())
                .start_blocking()
                .map_err(|e| VizError::Server {
                    host: opts.websocket_host.clone(),
                    port,
                    message: e.to_string(),
                })?;
            viz.server = Some(server);
        }
        Ok(viz)
    }

    /// The port the WebSocket server listens on (the bound one when started on port 0), or
    /// `None` without a server.
    pub fn websocket_port(&self) -> Option<u16> {
        self.server.as_ref().map(WebSocketServerHandle::port)
    }

    /// The MCAP file being written, if any.
    pub fn mcap_path(&self) -> Option<&std::path::Path> {
        self.mcap.as_ref().map(|m| m.0.as_path())
    }

    /// Messages published so far, per topic (sorted by topic).
    pub fn topics(&self) -> Vec<TopicCount> {
        lock(&self.counts).values().cloned().collect()
    }

    /// The log time (ns) and message timestamp of `stamp_s`; `None` for the wall clock.
    fn time_of(&self, stamp_s: f64) -> (Option<u64>, fg::Timestamp) {
        match self.clock {
            VizClock::Wall => (None, fg::Timestamp::now()),
            VizClock::Stamp { epoch_ns } => {
                let ns = if stamp_s.is_finite() && stamp_s > 0.0 {
                    epoch_ns.saturating_add((stamp_s * 1e9).round() as u64)
                } else {
                    epoch_ns
                };
                let ts = fg::Timestamp::new(
                    u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
                    (ns % 1_000_000_000) as u32,
                );
                (Some(ns), ts)
            }
        }
    }

    fn count(&self, topic: &str, schema: &str) {
        let mut counts = lock(&self.counts);
        counts
            .entry(topic.to_string())
            .or_insert_with(|| TopicCount {
                topic: topic.to_string(),
                schema: schema.to_string(),
                messages: 0,
            })
            .messages += 1;
    }

    fn send<T: foxglove::Encode>(
        &self,
        channel: &Channel<T>,
        schema: &str,
        msg: &T,
        log_ns: Option<u64>,
    ) {
        match log_ns {
            Some(ns) => channel.log_with_time(msg, ns),
            None => channel.log(msg),
        }
        self.count(channel.topic(), schema);
    }

    /// Publishes the workspace on `/workspace` at the last tick's stamp (0 before the first
    /// tick) and latches it for clients that subscribe later.
    pub fn publish_workspace(&self, workspace: &Workspace) {
        let stamp = *lock(&self.last_stamp_s);
        self.publish_workspace_at(workspace, stamp, None);
    }

    /// Publishes the workspace on `/workspace` at `stamp_s` (s), with meeting sphere
    /// `active` (0-based) drawn more opaque, and latches it.
    pub fn publish_workspace_at(&self, workspace: &Workspace, stamp_s: f64, active: Option<usize>) {
        let (ns, ts) = self.time_of(stamp_s);
        let msg = scene::scene_update(vec![scene::workspace_entity(ts, workspace, active)]);
        self.send(&self.latch.channel, SCHEMA_SCENE_UPDATE, &msg, ns);
        *lock(&self.latch.last) = Some(msg);
    }

    /// Publishes one tick: `/robot`, `/skeleton/fused` (when given), `/skeleton/<sensor>`
    /// for each sensor skeleton, `/target`, `/status`, `/tf`, and `/joint_states` when the
    /// tick has joint positions.
    pub fn publish_tick(&self, tick: &VizTick<'_>) {
        *lock(&self.last_stamp_s) = tick.stamp_s;
        let (ns, ts) = self.time_of(tick.stamp_s);
        self.send(
            &self.tf,
            SCHEMA_FRAME_TRANSFORMS,
            &scene::frame_transforms(ts, tick.tool_m, tick.tool_xyzw),
            ns,
        );
        let robot = scene::robot_entity(ts, tick.link_origins_m, tick.tool_m, tick.tool_xyzw);
        self.send(
            &self.robot,
            SCHEMA_SCENE_UPDATE,
            &scene::scene_update(vec![robot]),
            ns,
        );
        if let Some(s) = tick.fused {
            let e = scene::skeleton_entity("fused", ts, s, scene::palette::HUMAN);
            self.send(
                &self.fused,
                SCHEMA_SCENE_UPDATE,
                &scene::scene_update(vec![e]),
                ns,
            );
        }
        for (name, s) in tick.sensors {
            let mut sensors = lock(&self.sensors);
            let k = sensors.len();
            let channel = sensors.entry((*name).to_string()).or_insert_with(|| {
                self.context
                    .channel_builder(format!("{TOPIC_SKELETON_PREFIX}{name}"))
                    .build()
            });
            let colors = scene::palette::SENSORS;
            let c = if *name == "sensor_b" {
                colors[1]
            } else if *name == "sensor_a" {
                colors[0]
            } else {
                colors[k % colors.len()]
            };
            let e = scene::skeleton_entity(name, ts, s, c);
            self.send(
                channel,
                SCHEMA_SCENE_UPDATE,
                &scene::scene_update(vec![e]),
                ns,
            );
        }
        let target = scene::target_entity(ts, tick.target_m, tick.hand_true_m, tick.tool_m);
        self.send(
            &self.target,
            SCHEMA_SCENE_UPDATE,
            &scene::scene_update(vec![target]),
            ns,
        );
        let status = HandoverStatus {
            stamp_s: tick.stamp_s,
            status: tick.status.to_string(),
            phase: tick.phase.to_string(),
            latency_us: tick.latency_us,
            distance_m: tick.distance_m,
            tcp_speed_m_s: tick.tcp_speed_m_s,
            fusion: tick.fusion.to_string(),
        };
        self.send(&self.status, SCHEMA_STATUS, &status, ns);
        if !tick.q_rad.is_empty() {
            let joints = tick
                .q_rad
                .iter()
                .enumerate()
                .map(|(i, q)| fg::JointState {
                    name: format!("joint_{}", i + 1),
                    position: Some(*q),
                    velocity: tick.qd_rad_s.get(i).copied(),
                    acceleration: None,
                    effort: None,
                })
                .collect();
            let msg = fg::JointStates {
                timestamp: Some(ts),
                joints,
            };
            self.send(&self.joints, SCHEMA_JOINT_STATES, &msg, ns);
        }
    }

    /// Publishes `message` on `/log` (level info, name `handover`) at `stamp_s` (s).
    pub fn log_text(&self, stamp_s: f64, message: &str) {
        let (ns, ts) = self.time_of(stamp_s);
        let msg = fg::Log {
            timestamp: Some(ts),
            level: fg::log::Level::Info as i32,
            message: message.to_string(),
            name: "handover".into(),
            file: String::new(),
            line: 0,
        };
        self.send(&self.log, SCHEMA_LOG, &msg, ns);
    }

    /// Writes an MCAP metadata record `name` (no-op without an MCAP file or with an empty
    /// map).
    ///
    /// # Errors
    /// [`VizError::Mcap`] when writing fails.
    pub fn write_metadata(
        &self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), VizError> {
        match &self.mcap {
            Some((path, handle)) => {
                handle
                    .write_metadata(name, metadata)
                    .map_err(|e| VizError::Mcap {
                        path: path.clone(),
                        message: e.to_string(),
                    })
            }
            None => Ok(()),
        }
    }

    /// Stops the server (its port is closed when this returns, unless called from inside a
    /// tokio runtime, where the shutdown finishes in the background) and finishes the MCAP file.
    fn shutdown(&mut self) -> Result<(), VizError> {
        if let Some(server) = self.server.take() {
            let handle = server.stop();
            if tokio::runtime::Handle::try_current().is_ok() {
                handle.detach_all();
            } else {
                handle.wait_blocking();
            }
        }
        if let Some((path, handle)) = self.mcap.take() {
            handle.close().map_err(|e| VizError::Mcap {
                path,
                message: e.to_string(),
            })?;
        }
        Ok(())
    }

    /// Stops the WebSocket server and flushes and finishes the MCAP file.
    ///
    /// # Errors
    /// [`VizError::Mcap`] when finishing the file fails.
    pub fn close(mut self) -> Result<(), VizError> {
        self.shutdown()
    }
}

impl Drop for LiveViz {
    fn drop(&mut self) {
        // close() already did this; on a plain drop, an error has nowhere to go.
        let _ = self.shutdown();
    }
}
