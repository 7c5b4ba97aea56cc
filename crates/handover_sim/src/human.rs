//! The human side of a run: the person's motion on the run's clock, in the world frame.
//!
//! # Recorded tests
//! 1. Read the recording (embedded or a file) and clean it: non-finite coordinates and
//!    detector jumps are marked not tracked, frames with bad timestamps removed
//!    (`ValidationConfig::cleaning`); the counts are reported.
//! 2. Segment the reaches of the chosen arm from the hand (or wrist) speed
//!    (`handover_perception::segment_reaches`) and keep the **outgoing** ones: those whose
//!    hand point gets at least [`MIN_OUTGOING_M`] farther forward (toward the robot) than
//!    where it started; the outgoing reach ends where the hand is farthest forward (for an
//!    out-and-back movement without a pause, its turning point), so T is the outgoing time.
//!    `reach_index` picks one of them.
//! 3. Placement rule `hand_at_meeting_point` ([`crate::stand_person`]): the person stands
//!    upright facing the robot (`PersonPlacement`, from the torso), on the floor behind the
//!    table edge at their own stature, shifted horizontally so that the hand point at the
//!    end of the reach lies over the meeting point; a reach that cannot get there is
//!    reported ([`PreparedRecording::placement_warning`]), and lost legs are not used.
//! 4. Crop from `lead_time_s / f` before the onset to the reach end, time-scale by the
//!    speed factor `f`, resample at the sensor rate from t = 0. After the reach the
//!    person holds the last pose (waits with the hand still for the robot, as the paper's
//!    subject does); the recorded motion itself is never edited.
//!
//! # Synthetic tests
//! A minimum-jerk reach of duration `f × T` from the given start to the meeting point,
//! after `lead_time_s` of standing still.

use handover_core::{Point3, Pose, Skeleton, SkeletonTrack, Table, TimeNs, Vector3};
use handover_perception::{
    PerceptionError, PersonPlacement, Reach, ReachConfig, Side, SyntheticReach,
    SyntheticReachConfig, ValidationConfig, apply_pose, crop, hand_point, interpolate_at, resample,
    segment_reaches, time_scale,
};

use crate::embedded::{EMBEDDED_PREFIX, embedded_recording};
use crate::error::SimError;
use crate::scenario::{HumanSource, PlacementRule, TestConfig};
use crate::standing::{StandingPlacement, stand_person};

/// A reach counts as outgoing when its hand point ends this much (m) closer to the robot,
/// along the person's forward direction, than it started.
pub const MIN_OUTGOING_M: f64 = 0.10;

/// Rate (Hz) at which a movement is scanned for its farthest-forward point.
const OUTGOING_SCAN_HZ: f64 = 120.0;

/// One outgoing reach of a recording on one arm (step 2 of the module docs): the reaches a
/// test's `reach_index` picks from, in this order, and `handover reaches` lists.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutgoingReach {
    /// The segmented movement whose outgoing part this is.
    pub movement: Reach,
    /// Onset (recording clock): the movement's onset.
    pub onset: TimeNs,
    /// End (recording clock): where the hand point is farthest forward from its onset
    /// position.
    pub end: TimeNs,
    /// How far forward (toward the robot, along the person's facing direction) the hand
    /// point gets from onset to end (m), at least [`MIN_OUTGOING_M`].
    pub forward_m: f64,
    /// Straight-line distance of the hand point from onset to end (m).
    pub displacement_m: f64,
}

impl OutgoingReach {
    /// Duration T = end − onset (s).
    pub fn duration_s(&self) -> f64 {
        (self.end.0 - self.onset.0) as f64 * 1e-9
    }
}

/// The movements of `side`'s hand point in `track` (cleaned, recording frame;
/// `handover_perception::segment_reaches`) and their outgoing parts (step 2 of the module
/// docs), in the order `reach_index` counts them. The person's forward direction is the
/// default upright placement's (`PersonPlacement`, from the torso).
///
/// # Errors
/// As `segment_reaches` and `PersonPlacement::placement_for` (a track without a usable
/// torso).
pub fn outgoing_reaches(
    track: &SkeletonTrack,
    side: Side,
) -> Result<(Vec<Reach>, Vec<OutgoingReach>), PerceptionError> {
    let reach_cfg = ReachConfig {
        side: Some(side),
        ..ReachConfig::default()
    };
    let reaches = segment_reaches(track, &reach_cfg)?;
    let base_placement = PersonPlacement::default()
        .placement_for(track)
        .and_then(|p| p.pose())?;
    // Forward of the person in the recording frame: the world's −x mapped back.
    let forward_rec = base_placement.rotation.inverse() * -Vector3::x();
    let hand_at = |t: TimeNs| {
        interpolate_at(track, t)
            .and_then(|s| hand_point(&s, side))
            .map(|(p, _)| p)
    };
    // Each movement's outgoing part ends where the hand is farthest forward from where it
    // started (for an out-and-back movement without a pause, its turning point).
    let outgoing = reaches
        .iter()
        .filter_map(|r| {
            let start = hand_at(r.onset)?;
            let steps = ((r.end.0 - r.onset.0) as f64 * 1e-9 * OUTGOING_SCAN_HZ)
                .ceil()
                .max(1.0) as i64;
            let mut best = (f64::NEG_INFINITY, r.end, start);
            for k in 0..=steps {
                let t = TimeNs(r.onset.0 + (r.end.0 - r.onset.0) * k / steps);
                if let Some(p) = hand_at(t) {
                    let d = (p - start).dot(&forward_rec);
                    if d > best.0 {
                        best = (d, t, p);
                    }
                }
            }
            (best.0 >= MIN_OUTGOING_M).then_some(OutgoingReach {
                movement: *r,
                onset: r.onset,
                end: best.1,
                forward_m: best.0,
                displacement_m: (best.2 - start).norm(),
            })
        })
        .collect();
    Ok((reaches, outgoing))
}

/// A recording prepared once per test (independent of the speed factor).
#[derive(Debug, Clone)]
pub struct PreparedRecording {
    /// Cleaned track, in the recording's own frame.
    pub track: SkeletonTrack,
    /// `world_from_recording` by the placement rule.
    pub world_from_recording: Pose,
    /// Reach onset and end (recording clock).
    pub onset: TimeNs,
    /// Reach end (recording clock).
    pub end: TimeNs,
    /// Reach duration at factor 1 (s).
    pub duration_s: f64,
    /// Number of outgoing reaches found.
    pub outgoing_reaches: usize,
    /// Joints marked not tracked and frames removed while cleaning.
    pub cleaning_summary: String,
    /// The standing placement (rule `hand_at_meeting_point`); `None` for a given transform.
    pub standing: Option<StandingPlacement>,
    /// Set when the reach cannot get to the meeting point (copied into every run's
    /// `warnings`).
    pub placement_warning: Option<String>,
}

/// The person's motion for one run.
#[derive(Debug, Clone)]
pub struct HumanMotion {
    /// Frames at `k / rate_hz`, k = 0, 1, …, world frame; past the end the last frame holds.
    pub frames: Vec<Skeleton>,
    /// The reaching (and receiving) arm.
    pub arm: Side,
    /// Reach duration after time scaling (s).
    pub reach_duration_s: f64,
    /// Time the hand stops, on the run clock (s).
    pub hand_stop_time_s: f64,
    /// What the motion is (file and reach, or synthetic).
    pub source_label: String,
    /// What the run's results must say about the motion (a reach that cannot get to its
    /// meeting point).
    pub warnings: Vec<String>,
}

impl HumanMotion {
    /// The true skeleton at tick `k` (the last frame once the track has ended), time-stamped
    /// with the tick's time.
    pub fn truth_at(&self, k: u64, rate_hz: f64) -> Skeleton {
        let i = (k as usize).min(self.frames.len().saturating_sub(1));
        let mut s = self.frames.get(i).copied().unwrap_or_default();
        s.time = TimeNs::of_tick(k, rate_hz);
        s
    }
}

fn human_err(test: &TestConfig, reason: impl std::fmt::Display) -> SimError {
    SimError::Human {
        test: test.name.clone(),
        reason: reason.to_string(),
    }
}

/// Wraps a perception error of `test`'s motion, keeping it as the source.
fn motion_err(test: &TestConfig) -> impl Fn(handover_perception::PerceptionError) -> SimError + '_ {
    |source| SimError::Motion {
        test: test.name.clone(),
        source,
    }
}

/// Reads the text of a recording named in `test` (`embedded:<name>` or a path relative to
/// `base_dir`); returns the text and its name for messages.
///
/// # Errors
/// [`SimError::Human`] for an unknown embedded name, [`SimError::RecordingIo`] (with the
/// I/O error as its source) for a file that cannot be read.
pub fn recording_text(
    test: &TestConfig,
    name: &str,
    base_dir: Option<&std::path::Path>,
) -> Result<(String, String), SimError> {
    if let Some(rest) = name.strip_prefix(EMBEDDED_PREFIX) {
        let text = embedded_recording(rest)
            .ok_or_else(|| human_err(test, format!("no embedded recording named '{rest}'")))?;
        return Ok((text.to_owned(), rest.to_owned()));
    }
    let path = match base_dir {
        Some(d) if std::path::Path::new(name).is_relative() => d.join(name),
        _ => std::path::PathBuf::from(name),
    };
    let text = std::fs::read_to_string(&path).map_err(|source| SimError::RecordingIo {
        test: test.name.clone(),
        path: path.clone(),
        source,
    })?;
    Ok((text, path.display().to_string()))
}

/// Prepares a recorded test (steps 1–3 of the module docs); `table` is the workspace's
/// table, behind whose edge the person stands.
///
/// # Errors
/// [`SimError::Human`] when the file cannot be read or parsed, has too few outgoing
/// reaches, or cannot be placed.
pub fn prepare_recording(
    test: &TestConfig,
    meeting_point: Point3,
    table: &Table,
    base_dir: Option<&std::path::Path>,
) -> Result<PreparedRecording, SimError> {
    let HumanSource::Recording {
        recording,
        format,
        reach_index,
        arm,
        placement,
    } = &test.human
    else {
        return Err(human_err(test, "not a recorded test"));
    };
    let (text, origin) = recording_text(test, recording, base_dir)?;
    let cleaning = ValidationConfig::cleaning();
    let (mut track, report) = format
        .parse(&text, &origin, &cleaning)
        .map_err(motion_err(test))?;
    track.name = recording.clone();
    let side = *arm;
    let (reaches, outgoing) = outgoing_reaches(&track, side).map_err(motion_err(test))?;
    let outgoing: Vec<(TimeNs, TimeNs)> = outgoing.iter().map(|o| (o.onset, o.end)).collect();
    let base_placement = PersonPlacement::default()
        .placement_for(&track)
        .and_then(|p| p.pose())
        .map_err(motion_err(test))?;
    let reach = outgoing.get(*reach_index).ok_or_else(|| {
        human_err(
            test,
            format!(
                "asked for outgoing reach {reach_index} but {} has {} outgoing reaches ({} in all)",
                recording,
                outgoing.len(),
                reaches.len()
            ),
        )
    })?;
    let (world_from_recording, standing) = match placement {
        PlacementRule::Given {
            world_from_recording,
        } => (
            world_from_recording.to_pose().map_err(motion_err(test))?,
            None,
        ),
        PlacementRule::HandAtMeetingPoint => {
            let st = stand_person(
                &mut track,
                &base_placement,
                reach.0,
                reach.1,
                side,
                meeting_point,
                table,
                &test.name,
            )
            .map_err(|reason| human_err(test, reason))?;
            (st.world_from_recording, Some(st))
        }
    };
    Ok(PreparedRecording {
        track,
        world_from_recording,
        onset: reach.0,
        end: reach.1,
        duration_s: (reach.1.0 - reach.0.0) as f64 * 1e-9,
        outgoing_reaches: outgoing.len(),
        cleaning_summary: format!("{report:?}"),
        placement_warning: standing.as_ref().and_then(|s| s.warning.clone()),
        standing,
    })
}

/// The motion of one run of a recorded test at speed factor `factor` (step 4).
///
/// # Errors
/// [`SimError::Human`] if scaling or resampling fails.
pub fn recorded_motion(
    test: &TestConfig,
    prepared: &PreparedRecording,
    factor: f64,
    lead_time_s: f64,
    rate_hz: f64,
) -> Result<HumanMotion, SimError> {
    let HumanSource::Recording { arm, recording, .. } = &test.human else {
        return Err(human_err(test, "not a recorded test"));
    };
    let lead = TimeNs::from_secs_f64(lead_time_s / factor);
    let start = TimeNs(prepared.onset.0 - lead.0);
    let cut = crop(&prepared.track, start, prepared.end);
    // The crop starts at the first frame at or after `start`; put a frame exactly at
    // `start` and at `end` by interpolation so the run clock is exact.
    let mut frames = Vec::with_capacity(cut.frames.len() + 2);
    if let Some(s) = interpolate_at(&prepared.track, start) {
        frames.push(s);
    }
    frames.extend(
        cut.frames
            .iter()
            .filter(|f| f.time > start && f.time < prepared.end)
            .copied(),
    );
    if let Some(s) = interpolate_at(&prepared.track, prepared.end) {
        frames.push(s);
    }
    let cut = SkeletonTrack { frames, ..cut };
    let placed = apply_pose(&cut, &prepared.world_from_recording);
    // Defence in depth (validation bounds the factor and the rate): a checked frame count
    // before time scaling and resampling compute and allocate it.
    let scaled_s = placed.duration_secs() * factor;
    let frames_needed = scaled_s * rate_hz;
    if !(frames_needed.is_finite()
        && frames_needed < handover_core::bounds::MAX_TICKS_PER_RUN as f64)
    {
        return Err(human_err(
            test,
            format!(
                "resampling {scaled_s:.3e} s at {rate_hz} Hz (speed factor {factor}) would give {frames_needed:.3e} frames, at most {} are allowed",
                handover_core::bounds::MAX_TICKS_PER_RUN
            ),
        ));
    }
    let scaled = time_scale(&placed, factor).map_err(motion_err(test))?;
    let sampled = resample(&scaled, rate_hz).map_err(motion_err(test))?;
    let t0 = sampled.frames.first().map(|f| f.time.0).unwrap_or(0);
    let frames = sampled
        .frames
        .into_iter()
        .map(|mut f| {
            f.time = TimeNs(f.time.0 - t0);
            f
        })
        .collect();
    let reach_duration_s = prepared.duration_s * factor;
    Ok(HumanMotion {
        frames,
        arm: *arm,
        reach_duration_s,
        hand_stop_time_s: lead_time_s + reach_duration_s,
        source_label: format!(
            "{recording} (outgoing reach of {:.2} s at {:.2} s)",
            prepared.duration_s,
            prepared.onset.as_secs_f64()
                - prepared
                    .track
                    .frames
                    .first()
                    .map(|f| f.time.as_secs_f64())
                    .unwrap_or(0.0)
        ),
        warnings: prepared.placement_warning.iter().cloned().collect(),
    })
}

/// The motion of one run of a synthetic minimum-jerk test.
///
/// # Errors
/// [`SimError::Human`] if the reach is not reachable by the synthetic arm.
pub fn synthetic_motion(
    test: &TestConfig,
    meeting_point: Point3,
    factor: f64,
    lead_time_s: f64,
    rate_hz: f64,
) -> Result<HumanMotion, SimError> {
    let HumanSource::MinimumJerk {
        arm,
        body_position_m,
        shoulder_height_m,
        hand_start_m,
        duration_s,
    } = &test.human
    else {
        return Err(human_err(test, "not a synthetic test"));
    };
    let cfg = SyntheticReachConfig {
        side: *arm,
        position_m: *body_position_m,
        shoulder_height_m: *shoulder_height_m,
        hand_start_m: Some(*hand_start_m),
        hand_end_m: Some(meeting_point.coords.into()),
        duration_s: duration_s * factor,
        hold_before_s: lead_time_s,
        hold_after_s: 0.0,
        rate_hz,
    };
    let reach = SyntheticReach::new(&cfg).map_err(motion_err(test))?;
    let track = reach.track().map_err(motion_err(test))?;
    Ok(HumanMotion {
        frames: track.frames,
        arm: *arm,
        reach_duration_s: duration_s * factor,
        hand_stop_time_s: lead_time_s + duration_s * factor,
        source_label: format!("minimum-jerk reach of {duration_s:.2} s"),
        warnings: Vec::new(),
    })
}

/// The hand point the metrics use: the true hand (or wrist) of `arm`, if usable.
pub fn true_hand(skeleton: &Skeleton, arm: Side) -> Option<Point3> {
    hand_point(skeleton, arm).map(|(p, _)| p)
}
