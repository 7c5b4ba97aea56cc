//! Validation of skeleton tracks: non-finite coordinates, non-increasing timestamps and
//! large jumps are detected, counted and handled by a user-chosen [`ValidationPolicy`].
//!
//! # Checks
//! - **Non-finite**: a usable joint (tracked or inferred) with a NaN or infinite coordinate.
//! - **Time**: a frame whose time is not strictly greater than the previous kept frame's
//!   (duplicated timestamps are counted separately from decreasing ones).
//! - **Jump**: a usable joint whose speed from its last accepted position,
//!   `|p_k − p_last| / (t_k − t_last)`, exceeds `max_joint_speed_m_s`. The reference stays at
//!   the last accepted position, so a one-frame detector spike is one jump, not two, and a
//!   real relocation is accepted again once the implied speed falls below the threshold.
//!   Typical human hand speeds stay below 2–3 m/s in reaching (the IIT reaches peak near
//!   1.4 m/s); the default 4 m/s flags the IIT detector errors (several decimetres in 0.1 s).

use handover_core::{BodyJoint, Point3, Skeleton, SkeletonTrack, TrackingState};

use crate::error::{PerceptionError, Result};

/// What to do with a frame or joint that fails a check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValidationPolicy {
    /// Stop with [`PerceptionError::Invalid`] naming the line.
    #[default]
    Error,
    /// Mark the offending joint [`TrackingState::NotTracked`]; for a bad timestamp the whole
    /// frame is removed (it cannot be placed in time). Counted in the report.
    MarkNotTracked,
    /// Keep the data as it is (counted in the report). For a bad timestamp the track then
    /// breaks the strictly-increasing-time invariant of [`SkeletonTrack`]; use only to inspect.
    Keep,
}

/// Which checks apply and what to do on failure.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidationConfig {
    /// Policy for NaN / infinite coordinates of usable joints. Default `error`.
    pub non_finite: ValidationPolicy,
    /// Policy for duplicated or decreasing timestamps. Default `error`.
    pub time: ValidationPolicy,
    /// Policy for large jumps. Default `keep` (real recordings hold detector spikes; the
    /// readers report them without failing).
    pub jump: ValidationPolicy,
    /// Jump threshold (m/s), > 0. Default 4.0.
    pub max_joint_speed_m_s: f64,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self {
            non_finite: ValidationPolicy::Error,
            time: ValidationPolicy::Error,
            jump: ValidationPolicy::Keep,
            max_joint_speed_m_s: 4.0,
        }
    }
}

impl ValidationConfig {
    /// A lenient cleaning configuration: non-finite joints and jumps are marked not tracked,
    /// frames with bad timestamps are removed.
    pub fn cleaning() -> Self {
        Self {
            non_finite: ValidationPolicy::MarkNotTracked,
            time: ValidationPolicy::MarkNotTracked,
            jump: ValidationPolicy::MarkNotTracked,
            max_joint_speed_m_s: 4.0,
        }
    }
}

/// Counts of what validation found and did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct ValidationReport {
    /// Frames given.
    pub frames_in: usize,
    /// Frames kept.
    pub frames_out: usize,
    /// Usable joints with a non-finite coordinate.
    pub non_finite_joints: usize,
    /// Frames whose time equals the previous frame's.
    pub duplicated_times: usize,
    /// Frames whose time is before the previous frame's.
    pub decreasing_times: usize,
    /// Joints flagged as jumps.
    pub jumps: usize,
    /// Joints marked not tracked by the `MarkNotTracked` policy.
    pub joints_marked_not_tracked: usize,
    /// Frames removed by the `MarkNotTracked` policy for time.
    pub frames_removed: usize,
}

impl ValidationReport {
    /// True if no check failed.
    pub fn is_clean(&self) -> bool {
        self.non_finite_joints == 0
            && self.duplicated_times == 0
            && self.decreasing_times == 0
            && self.jumps == 0
    }
}

/// Validates `track` under `config` (line numbers in errors are frame indices + 1).
///
/// # Errors
/// [`PerceptionError::Invalid`] on the first failure of a check whose policy is `Error`;
/// [`PerceptionError::Config`] if `max_joint_speed_m_s` is not finite and positive.
pub fn validate_track(
    track: SkeletonTrack,
    config: &ValidationConfig,
) -> Result<(SkeletonTrack, ValidationReport)> {
    let SkeletonTrack {
        name,
        metadata,
        frames,
    } = track;
    let (frames, report) = validate_frames(&name, frames, None, config)?;
    Ok((
        SkeletonTrack {
            name,
            metadata,
            frames,
        },
        report,
    ))
}

/// Shared by the readers: `lines[k]` is the file line of frame `k`.
pub(crate) fn validate_frames(
    source: &str,
    frames: Vec<Skeleton>,
    lines: Option<&[usize]>,
    config: &ValidationConfig,
) -> Result<(Vec<Skeleton>, ValidationReport)> {
    if !(config.max_joint_speed_m_s.is_finite() && config.max_joint_speed_m_s > 0.0) {
        return Err(crate::error::config_err(format!(
            "max_joint_speed_m_s must be finite and > 0, got {}",
            config.max_joint_speed_m_s
        )));
    }
    let line_of = |k: usize| lines.and_then(|l| l.get(k).copied()).unwrap_or(k + 1);
    let invalid = |k: usize, reason: String| PerceptionError::Invalid {
        path: source.into(),
        line: line_of(k),
        reason,
    };
    let mut report = ValidationReport {
        frames_in: frames.len(),
        ..Default::default()
    };
    let mut out: Vec<Skeleton> = Vec::with_capacity(frames.len());
    // Last accepted (time, position) per joint, for the jump check.
    let mut last: [Option<(i64, Point3)>; BodyJoint::COUNT] = [None; BodyJoint::COUNT];
    for (k, mut frame) in frames.into_iter().enumerate() {
        // Time.
        if let Some(prev) = out.last()
            && frame.time <= prev.time
        {
            {
                if frame.time == prev.time {
                    report.duplicated_times += 1;
                } else {
                    report.decreasing_times += 1;
                }
                match config.time {
                    ValidationPolicy::Error => {
                        return Err(invalid(
                            k,
                            format!(
                                "time {} s is not after the previous frame's {} s",
                                frame.time.as_secs_f64(),
                                prev.time.as_secs_f64()
                            ),
                        ));
                    }
                    ValidationPolicy::MarkNotTracked => {
                        report.frames_removed += 1;
                        continue;
                    }
                    ValidationPolicy::Keep => {}
                }
            }
        }
        for j in BodyJoint::ALL {
            let i = j.index();
            if !frame.states[i].is_usable() {
                continue;
            }
            let p = frame.positions[i];
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                report.non_finite_joints += 1;
                match config.non_finite {
                    ValidationPolicy::Error => {
                        return Err(invalid(
                            k,
                            format!("joint {} has a non-finite coordinate ({p:?})", j.name()),
                        ));
                    }
                    ValidationPolicy::MarkNotTracked => {
                        frame.states[i] = TrackingState::NotTracked;
                        report.joints_marked_not_tracked += 1;
                    }
                    ValidationPolicy::Keep => {}
                }
                continue;
            }
            if let Some((t_last, p_last)) = last[i] {
                let dt_s = (frame.time.0 - t_last) as f64 * 1e-9;
                let d = (p - p_last).norm();
                let jump = if dt_s > 0.0 {
                    d / dt_s > config.max_joint_speed_m_s
                } else {
                    d > 0.0
                };
                if jump {
                    report.jumps += 1;
                    match config.jump {
                        ValidationPolicy::Error => {
                            return Err(invalid(
                                k,
                                format!(
                                    "joint {} jumps {d:.3} m in {dt_s:.4} s (limit {} m/s)",
                                    j.name(),
                                    config.max_joint_speed_m_s
                                ),
                            ));
                        }
                        ValidationPolicy::MarkNotTracked => {
                            frame.states[i] = TrackingState::NotTracked;
                            report.joints_marked_not_tracked += 1;
                            continue;
                        }
                        ValidationPolicy::Keep => {}
                    }
                }
            }
            last[i] = Some((frame.time.0, p));
        }
        out.push(frame);
    }
    report.frames_out = out.len();
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::TimeNs;

    fn frame(t_s: f64, x: f64) -> Skeleton {
        let mut s = Skeleton::empty(TimeNs::from_secs_f64(t_s));
        s.set(
            BodyJoint::HandRight,
            Point3::new(x, 0.0, 1.0),
            TrackingState::Tracked,
        );
        s
    }

    #[test]
    fn policies_count_and_act() {
        let frames = vec![
            frame(0.0, 0.0),
            frame(0.1, 0.01),
            frame(0.1, 0.02), // duplicated time
            frame(0.2, 2.0),  // jump: 2 m in 0.1 s
            frame(0.3, f64::NAN),
            frame(0.4, 0.04),
        ];
        let track = SkeletonTrack {
            name: "t".into(),
            metadata: vec![],
            frames,
        };
        let err = validate_track(track.clone(), &ValidationConfig::default()).unwrap_err();
        assert!(err.to_string().contains("t:3"), "{err}");
        let (clean, rep) = validate_track(track.clone(), &ValidationConfig::cleaning()).unwrap();
        assert_eq!(rep.duplicated_times, 1);
        assert_eq!(rep.frames_removed, 1);
        assert_eq!(rep.jumps, 1);
        assert_eq!(rep.non_finite_joints, 1);
        assert_eq!(rep.joints_marked_not_tracked, 2);
        assert_eq!(clean.frames.len(), 5);
        assert_eq!(
            clean.frames[2].state(BodyJoint::HandRight),
            TrackingState::NotTracked
        );
        assert_eq!(
            clean.frames[4].state(BodyJoint::HandRight),
            TrackingState::Tracked
        );
        let keep = ValidationConfig {
            non_finite: ValidationPolicy::Keep,
            time: ValidationPolicy::Keep,
            jump: ValidationPolicy::Keep,
            ..Default::default()
        };
        let (kept, rep) = validate_track(track, &keep).unwrap();
        assert_eq!(kept.frames.len(), 6);
        assert!(!rep.is_clean());
        let err_jump = ValidationConfig {
            jump: ValidationPolicy::Error,
            time: ValidationPolicy::Keep,
            ..Default::default()
        };
        let t2 = SkeletonTrack {
            name: "j".into(),
            metadata: vec![],
            frames: vec![frame(0.0, 0.0), frame(0.1, 2.0)],
        };
        let e = validate_track(t2, &err_jump).unwrap_err().to_string();
        assert!(e.contains("jumps") && e.contains("j:2"), "{e}");
    }
}
