//! Reproducible fault injection per sensor: what a real Kinect v2 and its link do wrong,
//! applied to a virtual Kinect's views ([`crate::VirtualKinect::observe_with_state`]) before
//! they reach the fusion.
//!
//! # Fault kinds and their keys ([`SensorFaults`], scenario table `[faults.<sensor>]`)
//! Every key is optional; its default is "no fault". Times are on the run's clock (s, tick 0
//! at 0 s); a window `{ start_s, duration_s }` covers `[start_s, start_s + duration_s)`.
//!
//! | key | fault | bounds |
//! |---|---|---|
//! | `blind = true` | the sensor delivers nothing, ever | — |
//! | `outages = [{ start_s, duration_s }]` | nothing delivered in the window | see below |
//! | `frozen = [{ start_s, duration_s }]` | the joint values of the last frame before the window, with new timestamps | see below |
//! | `outlier_probability`, `outlier_magnitude_m` | per frame, with that probability, **one** usable joint (uniformly chosen) jumps by `magnitude × random unit direction` and is reported `tracked` | [0, 1]; [0, 2] m |
//! | `jumps = [{ start_s, duration_s, offset_m = [x, y, z] }]` | every joint offset by a constant vector (sensor frame, m) in the window; states unchanged | \|offset\| ≤ 2 m |
//! | `swap_bursts = [{ start_s, duration_s }]` | left and right labels swapped in the window ([`crate::swap_left_right`]) | see below |
//! | `extra_noise_sigma_m` | extra isotropic Gaussian noise per usable joint per axis (m); states unchanged | [0, 1] m |
//! | `latency_s`, `jitter_s` | each frame is delivered `latency_s + U(0, jitter_s)` after its time of validity, keeping that time | [0, 2] s; [0, 1] s |
//! | `calibration_error = { translation_m, rotation_deg }` | the pose fusion uses is wrong (applied once, not per frame) | \|t\| ≤ 1 m; each angle in [−45, 45]° |
//!
//! Window bounds: `start_s` and `duration_s` finite and in [0, 3600] s; at most
//! [`MAX_WINDOWS`] windows per list. Overlapping windows are allowed (their union counts;
//! overlapping jumps add their offsets).
//!
//! # Per-frame order ([`FaultInjector::apply`])
//! With time of validity `t` of the sensor's frame and the tick's time `now`:
//! 1. With no per-frame fault configured (only `calibration_error`, or nothing) the frame
//!    passes unchanged and no random number is drawn. `blind`: `None`, always.
//! 2. The frame's random numbers are drawn, always the same count (81), whether or not a
//!    frame came and whatever faults apply to it, so a fault on one frame does not shift the
//!    draws of the next.
//! 3. A frame (not dropped by the sensor itself) whose `t` is in an outage is lost. Otherwise,
//!    in this order: swap (if `t` is in a swap burst), jumps, outlier, extra noise, then
//!    freezing: if `t` is in a frozen window, the positions and states are replaced by those
//!    of the last frame produced (after steps 3's corruptions) before the window (by the
//!    window's first frame if there is none), the time stays `t`. A frame the sensor dropped
//!    stays dropped, frozen or not.
//! 4. The frame is queued, due at `t + latency_s + u · jitter_s`, `u ~ U(0, 1)`.
//! 5. Delivery at `now`: of the queued frames due by `now` (within 1 µs, which absorbs the
//!    rounding of tick times), the newest (largest `t`) is delivered if it is newer than the
//!    last delivered frame; all of them leave the queue. So a frame overtaken by a newer one
//!    is dropped, as a real receiver drops it. Nothing is delivered while `now` is in an
//!    outage (frames due then are lost). The delivered frame keeps its original `t`, so the
//!    fusion sees its true age.
//!
//! # Calibration error
//! `world_from_sensor_used = world_from_sensor_est · E` ([`SensorFaults::world_from_sensor_used`]),
//! with `E(p) = R p + t` in the sensor frame: `R = Rz(rz) · Ry(ry) · Rx(rx)` (rotation about
//! the fixed sensor axes x, then y, then z, by `rotation_deg = [rx, ry, rz]`), then the
//! translation `t = translation_m` (sensor frame, m). A point the sensor reports at `p` is
//! put by fusion at `world_from_sensor_est · (R p + t)`.
//!
//! # Determinism and performance
//! Each injector has its own `ChaCha8Rng`, seeded by the caller (one injector per sensor
//! and run), so the same configuration and seed give the same faulted views whatever the
//! other sensor, the sensor's own noise stream or the thread count. Everything is allocated
//! in [`FaultInjector::new`]; [`FaultInjector::apply`] does not allocate.

use handover_core::{BodyJoint, Pose, Skeleton, TimeNs, TrackingState, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::error::{Result, config_err};
use crate::virtual_kinect::swap_left_right;

/// Most windows in each list (`outages`, `frozen`, `jumps`, `swap_bursts`).
pub const MAX_WINDOWS: usize = 64;
/// Largest `start_s` and `duration_s` of a window (s).
pub const MAX_WINDOW_TIME_S: f64 = 3600.0;
/// Largest `latency_s` (s).
pub const MAX_LATENCY_S: f64 = 2.0;
/// Largest `jitter_s` (s).
pub const MAX_JITTER_S: f64 = 1.0;
/// Largest `extra_noise_sigma_m` (m).
pub const MAX_EXTRA_NOISE_SIGMA_M: f64 = 1.0;
/// Largest `outlier_magnitude_m` (m).
pub const MAX_OUTLIER_MAGNITUDE_M: f64 = 2.0;
/// Largest norm of a jump's `offset_m` (m).
pub const MAX_JUMP_OFFSET_M: f64 = 2.0;
/// Largest norm of `calibration_error.translation_m` (m).
pub const MAX_CALIBRATION_TRANSLATION_M: f64 = 1.0;
/// Largest magnitude of each angle of `calibration_error.rotation_deg` (deg).
pub const MAX_CALIBRATION_ROTATION_DEG: f64 = 45.0;
/// A queued frame due within this of a tick's time is delivered on that tick (ns).
const DELIVERY_TOLERANCE_NS: i64 = 1_000;
/// Random numbers drawn per frame by an active injector.
const DRAWS_PER_FRAME: usize = 1 + 1 + 3 + 3 * BodyJoint::COUNT + 1;
const _: () = assert!(DRAWS_PER_FRAME == 81);

/// A time window on the run's clock: `[start_s, start_s + duration_s)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultWindow {
    /// Start (s, run clock), in [0, 3600].
    pub start_s: f64,
    /// Length (s), in [0, 3600]; 0 is an empty window.
    pub duration_s: f64,
}

/// A detector jump: every joint offset by `offset_m` during the window.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JumpWindow {
    /// Start (s, run clock), in [0, 3600].
    pub start_s: f64,
    /// Length (s), in [0, 3600].
    pub duration_s: f64,
    /// Offset of every joint (m, sensor frame), norm ≤ 2 m.
    pub offset_m: [f64; 3],
}

/// An error of the calibrated sensor pose (see the module docs for the composition).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationError {
    /// Translation `t` (m, sensor frame), norm ≤ 1 m.
    pub translation_m: [f64; 3],
    /// Rotation angles `[rx, ry, rz]` about the fixed sensor axes x, y, z, applied in this
    /// order (deg), each in [−45, 45].
    pub rotation_deg: [f64; 3],
}

impl CalibrationError {
    /// The error `E` as a pose: `E(p) = R p + t`, `R = Rz(rz) · Ry(ry) · Rx(rx)`.
    pub fn pose(&self) -> Pose {
        let [rx, ry, rz] = self.rotation_deg.map(f64::to_radians);
        Pose::from_parts(
            Vector3::from(self.translation_m).into(),
            UnitQuaternion::from_euler_angles(rx, ry, rz),
        )
    }

    /// True when there is no error.
    pub fn is_zero(&self) -> bool {
        *self == Self::default()
    }
}

/// The faults of one sensor (scenario table `[faults.<sensor>]`); the default is no fault.
/// See the module docs for each key, its unit and its bounds.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorFaults {
    /// The sensor delivers nothing, ever.
    pub blind: bool,
    /// Windows in which nothing is delivered (s, run clock).
    pub outages: Vec<FaultWindow>,
    /// Windows in which the sensor repeats the joint values of the last frame before the
    /// window, with new timestamps.
    pub frozen: Vec<FaultWindow>,
    /// Probability (per frame, [0, 1]) of an outlier: one uniformly chosen usable joint
    /// jumps by `outlier_magnitude_m` in a random direction and is reported tracked.
    pub outlier_probability: f64,
    /// Size of an outlier jump (m), in [0, 2].
    pub outlier_magnitude_m: f64,
    /// Windows in which every joint is offset by a constant vector (sensor frame).
    pub jumps: Vec<JumpWindow>,
    /// Windows in which left and right labels are swapped.
    pub swap_bursts: Vec<FaultWindow>,
    /// Extra isotropic Gaussian noise per usable joint and axis (m, standard deviation),
    /// in [0, 1].
    pub extra_noise_sigma_m: f64,
    /// Delay of every frame after its time of validity (s), in [0, 2].
    pub latency_s: f64,
    /// Extra delay `U(0, jitter_s)` per frame (s), in [0, 1]; frames overtaken by a newer
    /// one are dropped.
    pub jitter_s: f64,
    /// Error of the sensor pose used by fusion (applied once, when the pose is set).
    pub calibration_error: CalibrationError,
}

fn check_range(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(config_err(format!(
            "{key} must be finite and in [{lo}, {hi}]{unit}, got {v}"
        )))
    }
}

fn check_vector(key: &str, v: [f64; 3], max_norm: f64, unit: &str) -> Result<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(config_err(format!(
            "{key}[{i}] must be finite, got {}",
            v[i]
        )));
    }
    let n = Vector3::from(v).norm();
    if n > max_norm {
        return Err(config_err(format!(
            "{key} must have a norm in [0, {max_norm}]{unit}, got {n}"
        )));
    }
    Ok(())
}

fn check_windows(key: &str, windows: impl ExactSizeIterator<Item = (f64, f64)>) -> Result<()> {
    if windows.len() > MAX_WINDOWS {
        return Err(config_err(format!(
            "{key} has {} windows, at most {MAX_WINDOWS} are allowed",
            windows.len()
        )));
    }
    for (i, (start, duration)) in windows.enumerate() {
        check_range(
            &format!("{key}[{i}].start_s"),
            start,
            0.0,
            MAX_WINDOW_TIME_S,
            " s",
        )?;
        check_range(
            &format!("{key}[{i}].duration_s"),
            duration,
            0.0,
            MAX_WINDOW_TIME_S,
            " s",
        )?;
    }
    Ok(())
}

impl SensorFaults {
    /// True when no fault at all is set.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// True when a fault that acts on every frame is set (anything but
    /// `calibration_error`): an injector built from it is not a pass-through.
    pub fn has_frame_faults(&self) -> bool {
        let no_frame_faults = Self {
            calibration_error: self.calibration_error,
            ..Self::default()
        };
        *self != no_frame_faults
    }

    /// Checks every value against the bounds of the module docs; `sensor` names the table
    /// (`sensor_a`) in errors.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] naming the first bad key as
    /// `faults.<sensor>.<key>` (e.g. `faults.sensor_b.outages[1].duration_s`) and the
    /// allowed range.
    pub fn validate(&self, sensor: &str) -> Result<()> {
        let p = format!("faults.{sensor}");
        fn win(w: &[FaultWindow]) -> impl ExactSizeIterator<Item = (f64, f64)> + '_ {
            w.iter().map(|w| (w.start_s, w.duration_s))
        }
        check_windows(&format!("{p}.outages"), win(&self.outages))?;
        check_windows(&format!("{p}.frozen"), win(&self.frozen))?;
        check_windows(&format!("{p}.swap_bursts"), win(&self.swap_bursts))?;
        check_windows(
            &format!("{p}.jumps"),
            self.jumps.iter().map(|w| (w.start_s, w.duration_s)),
        )?;
        for (i, j) in self.jumps.iter().enumerate() {
            check_vector(
                &format!("{p}.jumps[{i}].offset_m"),
                j.offset_m,
                MAX_JUMP_OFFSET_M,
                " m",
            )?;
        }
        check_range(
            &format!("{p}.outlier_probability"),
            self.outlier_probability,
            0.0,
            1.0,
            "",
        )?;
        for (k, v, hi, unit) in [
            (
                "outlier_magnitude_m",
                self.outlier_magnitude_m,
                MAX_OUTLIER_MAGNITUDE_M,
                " m",
            ),
            (
                "extra_noise_sigma_m",
                self.extra_noise_sigma_m,
                MAX_EXTRA_NOISE_SIGMA_M,
                " m",
            ),
            ("latency_s", self.latency_s, MAX_LATENCY_S, " s"),
            ("jitter_s", self.jitter_s, MAX_JITTER_S, " s"),
        ] {
            check_range(&format!("{p}.{k}"), v, 0.0, hi, unit)?;
        }
        let c = &self.calibration_error;
        check_vector(
            &format!("{p}.calibration_error.translation_m"),
            c.translation_m,
            MAX_CALIBRATION_TRANSLATION_M,
            " m",
        )?;
        for (i, a) in c.rotation_deg.iter().enumerate() {
            check_range(
                &format!("{p}.calibration_error.rotation_deg[{i}]"),
                *a,
                -MAX_CALIBRATION_ROTATION_DEG,
                MAX_CALIBRATION_ROTATION_DEG,
                " deg",
            )?;
        }
        Ok(())
    }

    /// The `world_from_sensor` fusion uses: `world_from_sensor_est · E` with `E` the
    /// [`CalibrationError::pose`] (`world_from_sensor_est` itself when there is no error).
    pub fn world_from_sensor_used(&self, world_from_sensor_est: &Pose) -> Pose {
        if self.calibration_error.is_zero() {
            *world_from_sensor_est
        } else {
            world_from_sensor_est * self.calibration_error.pose()
        }
    }
}

/// A window in integer nanoseconds: `[start, end)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WindowNs {
    start: i64,
    end: i64,
}

impl WindowNs {
    fn new(start_s: f64, duration_s: f64) -> Self {
        Self {
            start: TimeNs::from_secs_f64(start_s).0,
            end: TimeNs::from_secs_f64(start_s + duration_s).0,
        }
    }

    fn contains(&self, t: TimeNs) -> bool {
        t.0 >= self.start && t.0 < self.end
    }
}

fn in_any(windows: &[WindowNs], t: TimeNs) -> bool {
    windows.iter().any(|w| w.contains(t))
}

/// A queued frame and the time it is due.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    due: i64,
    frame: Skeleton,
}

/// The runtime of one sensor's [`SensorFaults`]: call [`FaultInjector::apply`] once per
/// tick with what the sensor produced. Owns its `ChaCha8Rng`; preallocated, `apply` does
/// not allocate.
#[derive(Debug, Clone)]
pub struct FaultInjector {
    faults: SensorFaults,
    active: bool,
    rng: ChaCha8Rng,
    outages: Vec<WindowNs>,
    frozen: Vec<WindowNs>,
    swaps: Vec<WindowNs>,
    jumps: Vec<(WindowNs, Vector3)>,
    /// The last frame produced outside a frozen window (or the first of one).
    held: Option<Skeleton>,
    /// Frames in transit, in the order they were produced, at most `capacity`.
    pending: Vec<Pending>,
    capacity: usize,
    /// Time of validity of the last delivered frame.
    last_delivered: Option<TimeNs>,
}

impl FaultInjector {
    /// An injector for `faults` of the sensor named `sensor` (for errors), at a frame rate
    /// of `rate_hz` (Hz, sizes the queue of frames in transit: `⌈(latency_s + jitter_s) ·
    /// rate_hz⌉ + 2` frames; if more are in transit the oldest is lost), with its own
    /// random stream `ChaCha8Rng::seed_from_u64(seed)`.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if `faults` is invalid ([`SensorFaults::validate`])
    /// or `rate_hz` is not finite and > 0.
    pub fn new(sensor: &str, faults: &SensorFaults, rate_hz: f64, seed: u64) -> Result<Self> {
        faults.validate(sensor)?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(config_err(format!(
                "fault injector rate must be finite and > 0 Hz, got {rate_hz}"
            )));
        }
        let win = |w: &[FaultWindow]| -> Vec<WindowNs> {
            w.iter()
                .map(|w| WindowNs::new(w.start_s, w.duration_s))
                .collect()
        };
        let active = faults.has_frame_faults() && !faults.blind;
        let capacity = if active {
            ((faults.latency_s + faults.jitter_s) * rate_hz).ceil() as usize + 2
        } else {
            0
        };
        Ok(Self {
            faults: faults.clone(),
            active,
            rng: ChaCha8Rng::seed_from_u64(seed),
            outages: win(&faults.outages),
            frozen: win(&faults.frozen),
            swaps: win(&faults.swap_bursts),
            jumps: faults
                .jumps
                .iter()
                .map(|j| {
                    (
                        WindowNs::new(j.start_s, j.duration_s),
                        Vector3::from(j.offset_m),
                    )
                })
                .collect(),
            held: None,
            pending: Vec::with_capacity(capacity),
            capacity,
            last_delivered: None,
        })
    }

    /// The configuration.
    pub fn faults(&self) -> &SensorFaults {
        &self.faults
    }

    /// True when `apply` returns its input unchanged (no per-frame fault, not blind).
    pub fn is_pass_through(&self) -> bool {
        !self.active && !self.faults.blind
    }

    /// What the receiver gets at the tick's time `now` (run clock) when the sensor produced
    /// `observed` (sensor frame; `None` for a frame the sensor dropped): the faulted frame
    /// due now, with its original time of validity, or `None`. See the module docs for the
    /// order of the faults.
    pub fn apply(&mut self, now: TimeNs, observed: Option<Skeleton>) -> Option<Skeleton> {
        if self.faults.blind {
            return None;
        }
        if !self.active {
            return observed;
        }
        // 2. The frame's draws, always the same count.
        let u_outlier: f64 = self.rng.random();
        let u_joint: f64 = self.rng.random();
        let dir = Vector3::new(
            self.rng.sample(StandardNormal),
            self.rng.sample(StandardNormal),
            self.rng.sample(StandardNormal),
        );
        let mut noise = [Vector3::zeros(); BodyJoint::COUNT];
        for n in &mut noise {
            *n = Vector3::new(
                self.rng.sample(StandardNormal),
                self.rng.sample(StandardNormal),
                self.rng.sample(StandardNormal),
            );
        }
        let u_jitter: f64 = self.rng.random();
        // 3. Corrupt the frame.
        if let Some(frame) = observed
            && !in_any(&self.outages, frame.time)
        {
            let frame = self.corrupt(frame, u_outlier, u_joint, &dir, &noise);
            // 4. Queue it.
            let delay = self.faults.latency_s + u_jitter * self.faults.jitter_s;
            let due = frame.time.0 + TimeNs::from_secs_f64(delay).0;
            self.enqueue(frame, due);
        }
        // 5. Deliver.
        self.deliver(now)
    }

    /// Swap, jumps, outlier, noise and freezing of one frame (step 3).
    fn corrupt(
        &mut self,
        mut frame: Skeleton,
        u_outlier: f64,
        u_joint: f64,
        dir: &Vector3,
        noise: &[Vector3; BodyJoint::COUNT],
    ) -> Skeleton {
        let t = frame.time;
        if in_any(&self.swaps, t) {
            frame = swap_left_right(&frame);
        }
        let offset: Vector3 = self
            .jumps
            .iter()
            .filter(|(w, _)| w.contains(t))
            .map(|(_, o)| o)
            .sum();
        if offset != Vector3::zeros() {
            for p in &mut frame.positions {
                *p += offset;
            }
        }
        if u_outlier < self.faults.outlier_probability {
            let n = frame.states.iter().filter(|s| s.is_usable()).count();
            if n > 0 {
                let k = ((u_joint * n as f64) as usize).min(n - 1);
                let ji = frame
                    .states
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.is_usable())
                    .nth(k)
                    .map_or(0, |(i, _)| i);
                let unit = dir.try_normalize(1e-12).unwrap_or_else(Vector3::x);
                frame.positions[ji] += unit * self.faults.outlier_magnitude_m;
                frame.states[ji] = TrackingState::Tracked;
            }
        }
        let sigma = self.faults.extra_noise_sigma_m;
        if sigma > 0.0 {
            for ((p, s), n) in frame
                .positions
                .iter_mut()
                .zip(frame.states.iter())
                .zip(noise.iter())
            {
                if s.is_usable() {
                    *p += n * sigma;
                }
            }
        }
        if in_any(&self.frozen, t) {
            match &self.held {
                Some(h) => {
                    frame.positions = h.positions;
                    frame.states = h.states;
                }
                None => self.held = Some(frame),
            }
        } else {
            self.held = Some(frame);
        }
        frame
    }

    /// Queues `frame`, due at `due` (ns); if the queue is full the oldest frame is lost.
    fn enqueue(&mut self, frame: Skeleton, due: i64) {
        if self.pending.len() >= self.capacity {
            if self.pending.is_empty() {
                return;
            }
            self.pending.remove(0);
        }
        self.pending.push(Pending { due, frame });
    }

    /// Step 5: the newest frame due by `now`, if newer than the last delivered one.
    fn deliver(&mut self, now: TimeNs) -> Option<Skeleton> {
        let by = now.0 + DELIVERY_TOLERANCE_NS;
        let mut best: Option<Skeleton> = None;
        for p in self.pending.iter().filter(|p| p.due <= by) {
            if best.is_none_or(|b| p.frame.time > b.time) {
                best = Some(p.frame);
            }
        }
        self.pending.retain(|p| p.due > by);
        if in_any(&self.outages, now) {
            return None;
        }
        let frame = best?;
        if self.last_delivered.is_some_and(|t| frame.time <= t) {
            return None;
        }
        self.last_delivered = Some(frame.time);
        Some(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resample::KINECT_RATE_HZ;
    use approx::assert_relative_eq;
    use handover_core::Point3;

    const RATE: f64 = KINECT_RATE_HZ;

    /// A synthetic skeleton at tick `k`: joint `j` at `(j, k, 1) · 0.01` m, all tracked
    /// but the last joint (not tracked), so every frame differs.
    fn frame(k: u64) -> Skeleton {
        let mut s = Skeleton::empty(TimeNs::of_tick(k, RATE));
        for j in BodyJoint::ALL {
            let i = j.index() as f64;
            let state = if j.index() + 1 == BodyJoint::COUNT {
                TrackingState::NotTracked
            } else {
                TrackingState::Tracked
            };
            s.set(j, Point3::new(0.01 * i, 0.01 * k as f64, 1.0), state);
        }
        s
    }

    fn injector(f: SensorFaults) -> FaultInjector {
        FaultInjector::new("sensor_a", &f, RATE, 7).unwrap()
    }

    /// Runs `n` ticks; the output of each tick.
    fn run(inj: &mut FaultInjector, n: u64) -> Vec<Option<Skeleton>> {
        (0..n)
            .map(|k| inj.apply(TimeNs::of_tick(k, RATE), Some(frame(k))))
            .collect()
    }

    fn w(start_s: f64, duration_s: f64) -> FaultWindow {
        FaultWindow {
            start_s,
            duration_s,
        }
    }

    #[test]
    fn no_fault_passes_everything_through_unchanged() {
        let mut inj = injector(SensorFaults::default());
        assert!(inj.is_pass_through());
        for (k, out) in run(&mut inj, 30).into_iter().enumerate() {
            assert_eq!(out, Some(frame(k as u64)));
        }
        assert_eq!(inj.apply(TimeNs(0), None), None);
        // A calibration error alone does not touch the frames either.
        let mut f = SensorFaults::default();
        f.calibration_error.translation_m = [0.1, 0.0, 0.0];
        assert!(!f.is_empty() && !f.has_frame_faults());
        assert!(injector(f).is_pass_through());
    }

    #[test]
    fn blind_delivers_nothing() {
        let mut inj = injector(SensorFaults {
            blind: true,
            ..Default::default()
        });
        assert!(!inj.is_pass_through());
        assert!(run(&mut inj, 100).iter().all(Option::is_none));
    }

    #[test]
    fn outage_window_edges() {
        // [1.0, 1.5) s = ticks 30..45 at 30 Hz.
        let mut inj = injector(SensorFaults {
            outages: vec![w(1.0, 0.5)],
            ..Default::default()
        });
        let out = run(&mut inj, 60);
        for (k, o) in out.iter().enumerate() {
            assert_eq!(o.is_none(), (30..45).contains(&k), "tick {k}");
            if let Some(s) = o {
                assert_eq!(*s, frame(k as u64), "tick {k}");
            }
        }
    }

    #[test]
    fn frozen_repeats_the_last_values_with_new_timestamps() {
        let mut inj = injector(SensorFaults {
            frozen: vec![w(1.0, 0.5)],
            ..Default::default()
        });
        let out = run(&mut inj, 60);
        let before = frame(29);
        for (k, o) in out.iter().enumerate() {
            let s = o.unwrap();
            assert_eq!(s.time, TimeNs::of_tick(k as u64, RATE), "tick {k}");
            if (30..45).contains(&k) {
                assert_eq!(s.positions, before.positions, "tick {k}");
                assert_eq!(s.states, before.states, "tick {k}");
            } else {
                assert_eq!(s, frame(k as u64), "tick {k}");
            }
        }
        // A window from the start freezes on its first frame.
        let mut inj = injector(SensorFaults {
            frozen: vec![w(0.0, 0.5)],
            ..Default::default()
        });
        for (k, o) in run(&mut inj, 15).iter().enumerate() {
            assert_eq!(o.unwrap().positions, frame(0).positions, "tick {k}");
        }
    }

    #[test]
    fn outliers_at_probability_zero_and_one() {
        let zero = SensorFaults {
            outlier_probability: 0.0,
            outlier_magnitude_m: 0.5,
            ..Default::default()
        };
        let mut inj = injector(zero);
        for (k, o) in run(&mut inj, 50).into_iter().enumerate() {
            assert_eq!(o, Some(frame(k as u64)));
        }
        let mut inj = injector(SensorFaults {
            outlier_probability: 1.0,
            outlier_magnitude_m: 0.5,
            ..Default::default()
        });
        let mut hit = [0usize; BodyJoint::COUNT];
        for (k, o) in run(&mut inj, 400).into_iter().enumerate() {
            let s = o.unwrap();
            let truth = frame(k as u64);
            let moved: Vec<usize> = (0..BodyJoint::COUNT)
                .filter(|&j| s.positions[j] != truth.positions[j])
                .collect();
            assert_eq!(moved.len(), 1, "tick {k}: exactly one joint jumps");
            let j = moved[0];
            hit[j] += 1;
            assert_relative_eq!(
                (s.positions[j] - truth.positions[j]).norm(),
                0.5,
                epsilon = 1e-12
            );
            assert_eq!(s.states[j], TrackingState::Tracked);
            assert_eq!(s.states, truth.states);
        }
        // Only usable joints, and all of them now and then.
        assert_eq!(hit[BodyJoint::COUNT - 1], 0);
        assert!(
            hit[..BodyJoint::COUNT - 1].iter().all(|&h| h > 0),
            "{hit:?}"
        );
    }

    #[test]
    fn jump_offsets_every_joint_in_the_window() {
        let mut inj = injector(SensorFaults {
            jumps: vec![JumpWindow {
                start_s: 0.5,
                duration_s: 0.5,
                offset_m: [0.1, -0.2, 0.3],
            }],
            ..Default::default()
        });
        let off = Vector3::new(0.1, -0.2, 0.3);
        for (k, o) in run(&mut inj, 45).into_iter().enumerate() {
            let s = o.unwrap();
            let truth = frame(k as u64);
            assert_eq!(s.states, truth.states);
            let expect = if (15..30).contains(&k) {
                off
            } else {
                Vector3::zeros()
            };
            for j in 0..BodyJoint::COUNT {
                assert_relative_eq!(s.positions[j] - truth.positions[j], expect, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn swap_bursts_swap_left_and_right() {
        let mut inj = injector(SensorFaults {
            swap_bursts: vec![w(0.5, 0.2)],
            ..Default::default()
        });
        for (k, o) in run(&mut inj, 30).into_iter().enumerate() {
            let s = o.unwrap();
            let truth = frame(k as u64);
            if (15..21).contains(&k) {
                assert_eq!(s, swap_left_right(&truth), "tick {k}");
                assert_eq!(
                    s.position(BodyJoint::HandLeft),
                    truth.position(BodyJoint::HandRight)
                );
            } else {
                assert_eq!(s, truth, "tick {k}");
            }
        }
    }

    #[test]
    fn extra_noise_has_the_configured_spread() {
        let sigma = 0.02;
        let mut inj = injector(SensorFaults {
            extra_noise_sigma_m: sigma,
            ..Default::default()
        });
        let mut d = Vec::new();
        for (k, o) in run(&mut inj, 2000).into_iter().enumerate() {
            let s = o.unwrap();
            let truth = frame(k as u64);
            assert_eq!(s.states, truth.states);
            // The unusable joint is not moved.
            assert_eq!(
                s.positions[BodyJoint::COUNT - 1],
                truth.positions[BodyJoint::COUNT - 1]
            );
            for j in 0..BodyJoint::COUNT - 1 {
                let e = s.positions[j] - truth.positions[j];
                d.extend([e.x, e.y, e.z]);
            }
        }
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!((sd - sigma).abs() < 0.1 * sigma, "sd {sd}");
        assert!(mean.abs() < 0.1 * sigma, "mean {mean}");
    }

    #[test]
    fn latency_delays_by_whole_ticks_and_keeps_the_time_of_validity() {
        // 0.2 s at 30 Hz: 6 ticks.
        let mut inj = injector(SensorFaults {
            latency_s: 0.2,
            ..Default::default()
        });
        for (k, o) in run(&mut inj, 60).into_iter().enumerate() {
            if k < 6 {
                assert_eq!(o, None, "tick {k}");
            } else {
                assert_eq!(o, Some(frame(k as u64 - 6)), "tick {k}");
            }
        }
        // 0.1 s: 3 ticks.
        let mut inj = injector(SensorFaults {
            latency_s: 0.1,
            ..Default::default()
        });
        let out = run(&mut inj, 10);
        assert_eq!(out[2], None);
        assert_eq!(out[3].unwrap().time, TimeNs::of_tick(0, RATE));
        assert_eq!(out[9].unwrap().time, TimeNs::of_tick(6, RATE));
    }

    #[test]
    fn jitter_drops_frames_overtaken_by_newer_ones() {
        let mut inj = injector(SensorFaults {
            latency_s: 0.05,
            jitter_s: 0.2,
            ..Default::default()
        });
        let out = run(&mut inj, 600);
        let mut last = None;
        let mut delivered = 0;
        for (k, o) in out.iter().enumerate() {
            let Some(s) = o else { continue };
            delivered += 1;
            // Strictly newer than the previous one, and late by latency..latency + jitter
            // (rounded up to a tick).
            assert!(last.is_none_or(|t| s.time > t), "tick {k}");
            last = Some(s.time);
            let age = (TimeNs::of_tick(k as u64, RATE).0 - s.time.0) as f64 * 1e-9;
            assert!((0.05 - 1e-6..0.25 + 1.0 / RATE).contains(&age), "age {age}");
            // The content is the original frame's.
            let produced = (s.time.as_secs_f64() * RATE).round() as u64;
            assert_eq!(*s, frame(produced));
        }
        assert!(delivered < 600 && delivered > 100, "{delivered}");
        // A hand-made out-of-order arrival: frame 1 due before frame 0.
        let mut inj = injector(SensorFaults {
            jitter_s: 0.5,
            ..Default::default()
        });
        inj.enqueue(frame(0), TimeNs::of_tick(5, RATE).0);
        inj.enqueue(frame(1), TimeNs::of_tick(3, RATE).0);
        let at = |inj: &mut FaultInjector, k| inj.deliver(TimeNs::of_tick(k, RATE));
        assert_eq!(at(&mut inj, 2), None);
        assert_eq!(at(&mut inj, 3), Some(frame(1)));
        assert_eq!(at(&mut inj, 4), None);
        assert_eq!(
            at(&mut inj, 5),
            None,
            "frame 0 arrives after frame 1: dropped"
        );
        // Two due on the same tick: the newer one is delivered.
        inj.enqueue(frame(3), TimeNs::of_tick(6, RATE).0);
        inj.enqueue(frame(2), TimeNs::of_tick(6, RATE).0);
        assert_eq!(at(&mut inj, 6), Some(frame(3)));
        assert!(inj.pending.is_empty());
    }

    #[test]
    fn the_queue_never_grows_past_its_capacity() {
        let mut inj = injector(SensorFaults {
            latency_s: MAX_LATENCY_S,
            jitter_s: MAX_JITTER_S,
            ..Default::default()
        });
        assert_eq!(inj.capacity, 92);
        let cap = inj.pending.capacity();
        let mut delivered = 0;
        for k in 0..400 {
            delivered += usize::from(
                inj.apply(TimeNs::of_tick(k, RATE), Some(frame(k)))
                    .is_some(),
            );
            assert!(inj.pending.len() <= 92);
        }
        // No reallocation.
        assert_eq!(inj.pending.capacity(), cap);
        assert!(delivered > 0);
    }

    #[test]
    fn same_seed_same_faults_other_seed_other_faults() {
        let f = SensorFaults {
            extra_noise_sigma_m: 0.01,
            outlier_probability: 0.3,
            outlier_magnitude_m: 0.2,
            jitter_s: 0.1,
            ..Default::default()
        };
        let a = run(&mut FaultInjector::new("a", &f, RATE, 1).unwrap(), 100);
        let b = run(&mut FaultInjector::new("a", &f, RATE, 1).unwrap(), 100);
        let c = run(&mut FaultInjector::new("a", &f, RATE, 2).unwrap(), 100);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn calibration_error_composes_on_the_right() {
        // Estimated pose: 90° about world z, at (1, 2, 3).
        let est = Pose::from_parts(
            Vector3::new(1.0, 2.0, 3.0).into(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        let f = SensorFaults {
            calibration_error: CalibrationError {
                translation_m: [0.1, 0.0, 0.0],
                rotation_deg: [0.0, 0.0, 90.0],
            },
            ..Default::default()
        };
        let used = f.world_from_sensor_used(&est);
        // E(p) = Rz(90°) p + (0.1, 0, 0): sensor point (1, 0, 0) → (0.1, 1, 0); the estimate
        // maps (x, y, z) → (1 − y, 2 + x, 3 + z): (0, 2.1, 3).
        assert_relative_eq!(
            used * Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 2.1, 3.0),
            epsilon = 1e-12
        );
        // Order of the angles: x first, then y (fixed axes). Rx(90°) takes y to z; then
        // Ry(90°) takes z to x. So y → x.
        let e = CalibrationError {
            translation_m: [0.0; 3],
            rotation_deg: [90.0, 90.0, 0.0],
        }
        .pose();
        assert_relative_eq!(
            e * Point3::new(0.0, 1.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            epsilon = 1e-12
        );
        // And x: Rx leaves it, Ry(90°) takes it to −z (the other order, y then x, would
        // take y to z).
        assert_relative_eq!(
            e * Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 0.0, -1.0),
            epsilon = 1e-12
        );
        // No error: the estimate itself.
        assert_eq!(SensorFaults::default().world_from_sensor_used(&est), est);
    }

    #[test]
    fn validation_errors_name_the_key_and_the_range() {
        let err = |f: SensorFaults| f.validate("sensor_b").unwrap_err().to_string();
        let e = err(SensorFaults {
            outages: vec![w(0.0, 1.0), w(1.0, -0.5)],
            ..Default::default()
        });
        assert!(
            e.contains("faults.sensor_b.outages[1].duration_s") && e.contains("[0, 3600] s"),
            "{e}"
        );
        let e = err(SensorFaults {
            outlier_probability: 1.5,
            ..Default::default()
        });
        assert!(
            e.contains("faults.sensor_b.outlier_probability") && e.contains("[0, 1]"),
            "{e}"
        );
        let e = err(SensorFaults {
            latency_s: 2.5,
            ..Default::default()
        });
        assert!(
            e.contains("faults.sensor_b.latency_s") && e.contains("[0, 2] s"),
            "{e}"
        );
        let e = err(SensorFaults {
            jitter_s: f64::NAN,
            ..Default::default()
        });
        assert!(e.contains("faults.sensor_b.jitter_s"), "{e}");
        let e = err(SensorFaults {
            extra_noise_sigma_m: -0.1,
            ..Default::default()
        });
        assert!(e.contains("faults.sensor_b.extra_noise_sigma_m"), "{e}");
        let e = err(SensorFaults {
            outlier_magnitude_m: 3.0,
            ..Default::default()
        });
        assert!(e.contains("faults.sensor_b.outlier_magnitude_m"), "{e}");
        let e = err(SensorFaults {
            jumps: vec![JumpWindow {
                start_s: 0.0,
                duration_s: 1.0,
                offset_m: [2.0, 1.0, 0.0],
            }],
            ..Default::default()
        });
        assert!(e.contains("faults.sensor_b.jumps[0].offset_m"), "{e}");
        let e = err(SensorFaults {
            swap_bursts: vec![w(-1.0, 1.0)],
            ..Default::default()
        });
        assert!(e.contains("faults.sensor_b.swap_bursts[0].start_s"), "{e}");
        let e = err(SensorFaults {
            frozen: vec![w(0.0, 0.1); MAX_WINDOWS + 1],
            ..Default::default()
        });
        assert!(
            e.contains("faults.sensor_b.frozen") && e.contains("64"),
            "{e}"
        );
        let mut f = SensorFaults::default();
        f.calibration_error.rotation_deg = [0.0, 50.0, 0.0];
        let e = err(f);
        assert!(
            e.contains("faults.sensor_b.calibration_error.rotation_deg[1]")
                && e.contains("[-45, 45] deg"),
            "{e}"
        );
        let mut f = SensorFaults::default();
        f.calibration_error.translation_m = [0.0, 0.0, f64::INFINITY];
        assert!(err(f).contains("faults.sensor_b.calibration_error.translation_m[2]"));
        // The injector refuses what validation refuses.
        assert!(
            FaultInjector::new(
                "sensor_b",
                &SensorFaults {
                    latency_s: 3.0,
                    ..Default::default()
                },
                RATE,
                0
            )
            .is_err()
        );
        // TOML: unknown keys are errors; the documented keys parse.
        let f: SensorFaults = toml::from_str(
            "blind = false\noutages = [{ start_s = 1.0, duration_s = 0.5 }]\n\
             jumps = [{ start_s = 0.0, duration_s = 1.0, offset_m = [0.1, 0.0, 0.0] }]\n\
             latency_s = 0.1\ncalibration_error = { rotation_deg = [1.0, 0.0, 0.0] }\n",
        )
        .unwrap();
        assert_eq!(f.outages, vec![w(1.0, 0.5)]);
        f.validate("sensor_a").unwrap();
        assert!(toml::from_str::<SensorFaults>("latency = 0.1").is_err());
        assert!(toml::from_str::<SensorFaults>("outages = [{ start = 1.0 }]").is_err());
    }
}
