//! `handover stream`: sends sensor frames in real time, from a recording played through the
//! virtual Kinects or from views written by `handover sensors`, with seeded faults.
//!
//! A [`StreamPlan`] is every frame of every sensor with its time from the start (s); a
//! [`Streamer`] turns it into a send schedule ([`StreamFaults`]: drops, a constant delay,
//! a random jitter, an outage, junk datagrams) and sends what is due at the clock's time.
//! Each frame's `stamp_s` is its capture time on the sender's clock (the start plus its
//! plan time), so a delay shows in the receiver's "sender → received" latency.

use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use handover_core::{Skeleton, SkeletonTrack, TimeNs};
use handover_perception::{KinectNoiseState, SensorLayout, VirtualKinect};
use handover_sim::{Clock, HumanMotion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::datagram::{MAX_DATAGRAM_BYTES, format_sensor_frame};
use crate::error::{LiveError, Result};

/// One frame of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedFrame {
    /// Index of the sensor in [`StreamPlan::names`].
    pub sensor: usize,
    /// Capture time from the start of the stream (s).
    pub t_s: f64,
    /// Frame number (per sensor, increasing).
    pub frame: u64,
    /// The skeleton in the sensor's camera space.
    pub skeleton_in_sensor: Skeleton,
}

/// Every frame to send, in time order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StreamPlan {
    /// Sensor names, as the receiver's calibration names them.
    pub names: Vec<String>,
    /// The frames, sorted by time (sensor order within one time).
    pub frames: Vec<PlannedFrame>,
}

impl StreamPlan {
    /// A plan from views (name, track in that sensor's frame); times are taken from the
    /// tracks, relative to the earliest frame of all; frame numbers are the indices.
    pub fn from_views(views: Vec<(String, SkeletonTrack)>) -> Self {
        let t0 = views
            .iter()
            .filter_map(|(_, v)| v.frames.first().map(|f| f.time.0))
            .min()
            .unwrap_or(0);
        let mut frames = Vec::new();
        for (i, (_, v)) in views.iter().enumerate() {
            for (k, f) in v.frames.iter().enumerate() {
                frames.push(PlannedFrame {
                    sensor: i,
                    t_s: (f.time.0 - t0) as f64 * 1e-9,
                    frame: k as u64,
                    skeleton_in_sensor: *f,
                });
            }
        }
        frames.sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.sensor.cmp(&b.sensor)));
        Self {
            names: views.into_iter().map(|(n, _)| n).collect(),
            frames,
        }
    }

    /// The views written by `handover sensors` into `dir`: the sensors named in
    /// `dir/sensors.toml`, each from `dir/<name>.csv`.
    ///
    /// # Errors
    /// The calibration or recording errors, naming the file.
    pub fn from_views_dir(dir: &Path) -> Result<Self> {
        let poses = handover_calib::read_calibration(&dir.join("sensors.toml"))?;
        let mut views = Vec::new();
        for name in poses.keys() {
            let track = handover_perception::read_track(&dir.join(format!("{name}.csv")))?;
            views.push((name.clone(), track));
        }
        Ok(Self::from_views(views))
    }

    /// A recording placed as `handover sensors` places it (the layout's `[person]` rule),
    /// resampled at the layout's rate and seen by the layout's first `sensors` (1 or 2)
    /// virtual Kinects with `seed` (no robot in view).
    ///
    /// # Errors
    /// Recording, placement or layout errors; [`LiveError::Config`] for `sensors` not 1 or 2.
    pub fn from_track(
        path: &Path,
        layout: &SensorLayout,
        sensors: usize,
        seed: u64,
    ) -> Result<Self> {
        if !(1..=2).contains(&sensors) {
            return Err(LiveError::Config(format!(
                "--sensors: 1 or 2, got {sensors}"
            )));
        }
        let track = handover_perception::read_track(path)?;
        let placement = layout.person.placement_for(&track)?;
        let placed = placement.apply(&track)?;
        let truth = handover_perception::truth_at_sensor_rate(&placed, layout.rate_hz)?;
        let views = handover_perception::simulate_views(&truth, layout, &[], seed)?;
        let names = ["sensor_a", "sensor_b"];
        Ok(Self::from_views(
            views
                .into_iter()
                .zip(names)
                .take(sensors)
                .map(|(v, n)| (n.to_owned(), v))
                .collect(),
        ))
    }

    /// A simulated person (`motion`, e.g. a scenario test's) seen by `kinects` at `rate_hz`
    /// for `duration_s`, with `seed` (no robot in view): what a cell's sensors would send.
    pub fn from_motion(
        motion: &HumanMotion,
        kinects: &[VirtualKinect],
        rate_hz: f64,
        duration_s: f64,
        seed: u64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut noise = vec![KinectNoiseState::default(); kinects.len()];
        let n = (duration_s * rate_hz).round() as u64;
        let mut frames = Vec::new();
        for k in 0..=n {
            let truth = motion.truth_at(k, rate_hz);
            for (i, kin) in kinects.iter().enumerate() {
                if let Some(s) = kin.observe_with_state(&mut noise[i], &truth, &[], &mut rng) {
                    frames.push(PlannedFrame {
                        sensor: i,
                        t_s: truth.time.as_secs_f64(),
                        frame: k,
                        skeleton_in_sensor: s,
                    });
                }
            }
        }
        Self {
            names: kinects.iter().map(|k| k.name.clone()).collect(),
            frames,
        }
    }

    /// Time of the last frame (s).
    pub fn duration_s(&self) -> f64 {
        self.frames.last().map(|f| f.t_s).unwrap_or(0.0)
    }

    /// Keeps the frames up to `t_s`.
    pub fn truncate_s(&mut self, t_s: f64) {
        self.frames.retain(|f| f.t_s <= t_s + 1e-9);
    }
}

/// Faults the sender injects (all off by default), seeded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamFaults {
    /// Probability (0..1) that a frame is dropped.
    pub drop_prob: f64,
    /// Constant delay (s) added to every frame's send time.
    pub delay_s: f64,
    /// Extra random delay, uniform in [0, jitter_s) (s); above one period it reorders.
    pub jitter_s: f64,
    /// Start of an outage (s from the stream's start).
    pub outage_start_s: Option<f64>,
    /// Length of the outage (s).
    pub outage_duration_s: f64,
    /// The sensor the outage silences (`None`: every sensor).
    pub outage_sensor: Option<String>,
    /// Junk datagrams per second (garbage bytes, truncated frames, unknown sensors,
    /// oversized and wrong-length frames, in turn).
    pub junk_rate_hz: f64,
    /// Seed of the drops, jitter and junk.
    pub seed: u64,
}

impl Default for StreamFaults {
    fn default() -> Self {
        Self {
            drop_prob: 0.0,
            delay_s: 0.0,
            jitter_s: 0.0,
            outage_start_s: None,
            outage_duration_s: 0.0,
            outage_sensor: None,
            junk_rate_hz: 0.0,
            seed: 0,
        }
    }
}

impl StreamFaults {
    /// Checks the values.
    ///
    /// # Errors
    /// [`LiveError::Config`] naming the flag.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, why: String| Err(LiveError::Config(format!("--{name}: {why}")));
        if !(0.0..=1.0).contains(&self.drop_prob) {
            return bad(
                "drop-prob",
                format!("must be in [0, 1], got {}", self.drop_prob),
            );
        }
        for (name, v) in [
            ("delay-s", self.delay_s),
            ("jitter-s", self.jitter_s),
            ("outage-duration-s", self.outage_duration_s),
            ("junk-rate-hz", self.junk_rate_hz),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("must be finite and >= 0, got {v}"));
            }
        }
        if let Some(s) = self.outage_start_s
            && !(s.is_finite() && s >= 0.0)
        {
            return bad(
                "outage-start-s",
                format!("must be finite and >= 0, got {s}"),
            );
        }
        Ok(())
    }
}

/// What one scheduled datagram is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outgoing {
    /// A frame of the plan (its index).
    Frame(usize),
    /// Junk of kind `k % 5` (garbage, truncated, unknown sensor, oversized, 24 joints).
    Junk(u32),
}

/// One entry of the send schedule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheduled {
    /// Send time from the start (s).
    pub send_at_s: f64,
    /// What to send.
    pub what: Outgoing,
}

/// What the sender did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StreamReport {
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames dropped on purpose (`--drop-prob`).
    pub frames_dropped: u64,
    /// Frames silenced by the outage.
    pub frames_in_outage: u64,
    /// Junk datagrams sent.
    pub junk_sent: u64,
    /// Sends the socket refused.
    pub send_errors: u64,
}

/// Sends a plan's frames (and junk) at their times.
#[derive(Debug)]
pub struct Streamer {
    plan: StreamPlan,
    schedule: Vec<Scheduled>,
    cursor: usize,
    socket: UdpSocket,
    buf: Vec<u8>,
    start: TimeNs,
    rng: ChaCha8Rng,
    report: StreamReport,
}

impl Streamer {
    /// A streamer to `to` starting at `start` (the clock's time of plan time 0).
    ///
    /// # Errors
    /// Invalid faults, socket errors.
    pub fn new(
        plan: StreamPlan,
        faults: &StreamFaults,
        to: SocketAddr,
        start: TimeNs,
    ) -> Result<Self> {
        faults.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(faults.seed);
        let mut report = StreamReport::default();
        let mut schedule = Vec::with_capacity(plan.frames.len());
        let outage_sensor = faults
            .outage_sensor
            .as_ref()
            .map(|n| plan.names.iter().position(|m| m == n));
        if let Some(None) = outage_sensor {
            return Err(LiveError::Config(format!(
                "--outage-sensor: no sensor named '{}' in the stream (sensors: {:?})",
                faults.outage_sensor.as_deref().unwrap_or(""),
                plan.names
            )));
        }
        for (i, f) in plan.frames.iter().enumerate() {
            let in_outage = faults.outage_start_s.is_some_and(|s0| {
                f.t_s >= s0 - 1e-9 && f.t_s < s0 + faults.outage_duration_s - 1e-9
            }) && outage_sensor.flatten().is_none_or(|s| s == f.sensor);
            // Draw every frame's numbers, so a fault does not shift the others' draws.
            let u: f64 = rng.random();
            let j: f64 = rng.random();
            if in_outage {
                report.frames_in_outage += 1;
                continue;
            }
            if u < faults.drop_prob {
                report.frames_dropped += 1;
                continue;
            }
            schedule.push(Scheduled {
                send_at_s: f.t_s + faults.delay_s + j * faults.jitter_s,
                what: Outgoing::Frame(i),
            });
        }
        if faults.junk_rate_hz > 0.0 {
            let n = (plan.duration_s() * faults.junk_rate_hz).floor() as u32;
            for k in 0..n {
                schedule.push(Scheduled {
                    send_at_s: (k as f64 + 0.5) / faults.junk_rate_hz,
                    what: Outgoing::Junk(k),
                });
            }
        }
        schedule.sort_by(|a, b| a.send_at_s.total_cmp(&b.send_at_s));
        let local: SocketAddr = if to.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local).map_err(|e| LiveError::io("binding the sender", e))?;
        socket
            .connect(to)
            .map_err(|e| LiveError::io(format!("connecting to {to}"), e))?;
        Ok(Self {
            plan,
            schedule,
            cursor: 0,
            socket,
            buf: Vec::with_capacity(MAX_DATAGRAM_BYTES + 256),
            start,
            rng,
            report,
        })
    }

    /// The schedule.
    pub fn schedule(&self) -> &[Scheduled] {
        &self.schedule
    }

    /// The time of the next datagram, if any.
    pub fn next_due(&self) -> Option<TimeNs> {
        self.schedule
            .get(self.cursor)
            .map(|s| TimeNs(self.start.0 + (s.send_at_s * 1e9).round() as i64))
    }

    /// True when everything was sent.
    pub fn done(&self) -> bool {
        self.cursor >= self.schedule.len()
    }

    /// What was sent so far.
    pub fn report(&self) -> StreamReport {
        self.report
    }

    /// Sends every datagram due at `now`; returns how many.
    pub fn send_due(&mut self, now: TimeNs) -> usize {
        let mut sent = 0;
        while let Some(due) = self.next_due() {
            if due > now {
                break;
            }
            let s = self.schedule[self.cursor];
            self.cursor += 1;
            self.format(s.what);
            if self.socket.send(&self.buf).is_err() {
                self.report.send_errors += 1;
            }
            match s.what {
                Outgoing::Frame(_) => self.report.frames_sent += 1,
                Outgoing::Junk(_) => self.report.junk_sent += 1,
            }
            sent += 1;
        }
        sent
    }

    fn format(&mut self, what: Outgoing) {
        match what {
            Outgoing::Frame(i) => {
                let f = &self.plan.frames[i];
                let stamp_s = TimeNs(self.start.0 + (f.t_s * 1e9).round() as i64).as_secs_f64();
                format_sensor_frame(
                    &mut self.buf,
                    &self.plan.names[f.sensor],
                    stamp_s,
                    f.frame,
                    &f.skeleton_in_sensor,
                );
            }
            Outgoing::Junk(k) => {
                let sample = self.plan.frames.first().map(|f| f.skeleton_in_sensor);
                let sk = sample.unwrap_or_else(|| Skeleton::empty(TimeNs(0)));
                match k % 5 {
                    0 => {
                        let n = self.rng.random_range(1..200);
                        self.buf.clear();
                        for _ in 0..n {
                            self.buf.push(self.rng.random());
                        }
                    }
                    1 => {
                        format_sensor_frame(&mut self.buf, "sensor_a", 0.0, 0, &sk);
                        let cut = self.buf.len() / 2;
                        self.buf.truncate(cut);
                    }
                    2 => {
                        format_sensor_frame(&mut self.buf, "no_such_sensor", 0.0, u64::from(k), &sk)
                    }
                    3 => {
                        format_sensor_frame(&mut self.buf, "sensor_a", 0.0, u64::MAX, &sk);
                        self.buf.pop();
                        self.buf
                            .extend(std::iter::repeat_n(b' ', MAX_DATAGRAM_BYTES));
                        self.buf.push(b'}');
                    }
                    _ => {
                        format_sensor_frame(&mut self.buf, "sensor_a", 0.0, u64::MAX, &sk);
                        // Remove the last joint: 24 joints.
                        if let Some(p) = self.buf.windows(3).rposition(|w| w == b",{\"") {
                            self.buf.truncate(p);
                            self.buf.extend_from_slice(b"]}");
                        }
                    }
                }
            }
        }
    }
}

/// Sends `plan` to `to` in real time on the wall clock (until done or `stop`).
///
/// # Errors
/// Invalid faults, socket errors.
pub fn stream(
    plan: StreamPlan,
    faults: &StreamFaults,
    to: SocketAddr,
    stop: &AtomicBool,
) -> Result<StreamReport> {
    let clock = crate::clock::WallClock::new();
    let mut s = Streamer::new(plan, faults, to, clock.now())?;
    while !s.done() && !stop.load(Ordering::Relaxed) {
        if let Some(due) = s.next_due() {
            // Sleep in slices so that `stop` is seen within 50 ms.
            let now = clock.now();
            let slice = TimeNs(now.0 + 50_000_000);
            clock.sleep_until(due.min(slice));
        }
        s.send_due(clock.now());
    }
    Ok(s.report())
}
