//! Time scaling and resampling of skeleton tracks (the paper's §2: the recorded reach with
//! its total time T scaled by 0.6, 0.8, 1.3 and 1.6, then "interpolated and resampled" at the
//! 30 Hz Kinect rate).
//!
//! # Interpolation rule
//! At a time `t` between frames `i` (t_i ≤ t) and `i+1` (t < t_{i+1}), with
//! `a = (t − t_i)/(t_{i+1} − t_i)`:
//! - a joint usable (tracked or inferred) in **both** frames gets
//!   `p = (1 − a) p_i + a p_{i+1}` and the state of the **nearer** frame (`a < 0.5` → frame i,
//!   else frame i+1);
//! - a joint not tracked in **either** frame is not tracked: no position is made up between
//!   a real one and a meaningless one;
//! - exactly at a frame time, that frame is returned unchanged.
//!
//! The Kinect refresh is simulated by sampling the motion at the sensor's instants, never by
//! copying source frames.

use handover_core::{BodyJoint, Skeleton, SkeletonTrack, TimeNs, TrackingState};

use handover_core::input_limits::MAX_TRACK_SPAN_S;

use crate::error::{Result, config_err};

/// The paper's speed factors on the reach's total time T (§2): 0.6 T is the fastest.
pub const PAPER_TIME_FACTORS: [f64; 5] = [0.6, 0.8, 1.0, 1.3, 1.6];

/// Most frames [`resample`] makes: one day at 30 Hz (2,592,000 frames of 640 bytes, ≈ 1.7 GB).
pub const MAX_RESAMPLED_FRAMES: usize = 2_592_000;

/// The Kinect v2 skeleton rate (Hz), the paper's resampling rate.
pub const KINECT_RATE_HZ: f64 = 30.0;

/// `track` with time stretched by `factor` about its first frame: `t' = t_0 + factor (t − t_0)`
/// (rounded to the nanosecond). Positions and states are unchanged, so the path is exactly
/// the same and every duration is multiplied by `factor` (factor < 1 is faster).
///
/// # Errors
/// [`crate::PerceptionError::Config`] if `factor` is not finite and > 0, or if the scaled
/// track would span more than [`MAX_TRACK_SPAN_S`] (1 day).
pub fn time_scale(track: &SkeletonTrack, factor: f64) -> Result<SkeletonTrack> {
    if !(factor.is_finite() && factor > 0.0) {
        return Err(config_err(format!(
            "time factor must be finite and > 0, got {factor}"
        )));
    }
    let t0 = track.frames.first().map(|f| f.time.0).unwrap_or(0);
    let mut out = track.clone();
    for f in out.frames.iter_mut() {
        let scaled_s = (f.time.0 as f64 - t0 as f64) * 1e-9 * factor;
        if scaled_s.abs() > MAX_TRACK_SPAN_S {
            return Err(config_err(format!(
                "time factor {factor}: the scaled track would span {} s, more than {MAX_TRACK_SPAN_S} s (1 day)",
                handover_core::input_limits::show(scaled_s)
            )));
        }
        f.time = TimeNs(t0 + (scaled_s * 1e9).round() as i64);
    }
    out.metadata
        .push(("time_factor".into(), format!("{factor}")));
    Ok(out)
}

/// The frames of `track` with `start ≤ time ≤ end`.
pub fn crop(track: &SkeletonTrack, start: TimeNs, end: TimeNs) -> SkeletonTrack {
    SkeletonTrack {
        name: track.name.clone(),
        metadata: track.metadata.clone(),
        frames: track
            .frames
            .iter()
            .filter(|f| f.time >= start && f.time <= end)
            .copied()
            .collect(),
    }
}

/// The skeleton of `track` at time `t` by the module's interpolation rule, or `None` if `t`
/// is outside the track's time span. Allocation-free (binary search), for per-tick use.
pub fn interpolate_at(track: &SkeletonTrack, t: TimeNs) -> Option<Skeleton> {
    let frames = &track.frames;
    let first = frames.first()?;
    let last = frames.last()?;
    if t < first.time || t > last.time {
        return None;
    }
    let i = frames.partition_point(|f| f.time <= t).saturating_sub(1);
    let fa = &frames[i];
    if fa.time == t || i + 1 >= frames.len() {
        let mut s = *fa;
        s.time = t;
        return Some(s);
    }
    let fb = &frames[i + 1];
    let span = (fb.time.0 - fa.time.0) as f64;
    let a = (t.0 - fa.time.0) as f64 / span;
    let mut s = Skeleton::empty(t);
    for j in 0..BodyJoint::COUNT {
        let (sa, sb) = (fa.states[j], fb.states[j]);
        if sa.is_usable() && sb.is_usable() {
            s.positions[j] = fa.positions[j] + (fb.positions[j] - fa.positions[j]) * a;
            s.states[j] = if a < 0.5 { sa } else { sb };
        } else {
            s.states[j] = TrackingState::NotTracked;
        }
    }
    Some(s)
}

/// `track` resampled at `rate_hz` from its first frame: sample `k` is at
/// `t_0 + TimeNs::of_tick(k, rate_hz)`, for every such time up to the last frame's.
///
/// At most [`MAX_RESAMPLED_FRAMES`] frames are made (one day at 30 Hz, about 1.7 GB); a
/// longer track or a higher rate is an error before anything is allocated.
///
/// # Errors
/// [`crate::PerceptionError::Config`] if `rate_hz` is not finite and > 0, or if the result
/// would hold more than [`MAX_RESAMPLED_FRAMES`] frames.
pub fn resample(track: &SkeletonTrack, rate_hz: f64) -> Result<SkeletonTrack> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(config_err(format!(
            "rate_hz must be finite and > 0, got {rate_hz}"
        )));
    }
    let mut frames = Vec::new();
    if let (Some(first), Some(last)) = (track.frames.first(), track.frames.last()) {
        let span_s = (last.time.0 as f64 - first.time.0 as f64) * 1e-9;
        let n_f = (span_s * rate_hz + 1e-9).floor();
        if n_f.is_nan() || n_f >= MAX_RESAMPLED_FRAMES as f64 {
            return Err(config_err(format!(
                "resampling {} s at {} Hz would make {} frames, more than {MAX_RESAMPLED_FRAMES} \
                 (one day at 30 Hz)",
                handover_core::input_limits::show(span_s),
                handover_core::input_limits::show(rate_hz),
                handover_core::input_limits::show(n_f + 1.0)
            )));
        }
        let n = n_f as u64;
        frames.reserve(n as usize + 1);
        for k in 0..=n {
            let t = TimeNs(first.time.0 + TimeNs::of_tick(k, rate_hz).0);
            if let Some(s) = interpolate_at(track, t) {
                frames.push(s);
            }
        }
    }
    let mut metadata = track.metadata.clone();
    metadata.push(("resampled_rate_hz".into(), format!("{rate_hz}")));
    Ok(SkeletonTrack {
        name: track.name.clone(),
        metadata,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_core::Point3;

    /// A joint moving on an analytic curve, sampled irregularly.
    fn analytic(t: f64) -> Point3 {
        Point3::new((2.0 * t).sin() * 0.3, 0.1 * t, 1.0 + 0.2 * (3.0 * t).cos())
    }

    fn track_of(times: &[f64]) -> SkeletonTrack {
        let frames = times
            .iter()
            .map(|&t| {
                let mut s = Skeleton::empty(TimeNs::from_secs_f64(t));
                s.set(BodyJoint::HandRight, analytic(t), TrackingState::Tracked);
                s.set(
                    BodyJoint::Head,
                    Point3::new(0.0, 0.0, 1.7),
                    TrackingState::Inferred,
                );
                s
            })
            .collect();
        SkeletonTrack {
            name: "a".into(),
            metadata: vec![],
            frames,
        }
    }

    #[test]
    fn resampling_matches_an_analytic_motion_to_interpolation_accuracy() {
        // Irregular 100 Hz-ish samples.
        let times: Vec<f64> = (0..300)
            .map(|k| k as f64 * 0.01 + 0.003 * ((k * 7 % 5) as f64 / 5.0))
            .collect();
        let track = track_of(&times);
        let r = resample(&track, 30.0).unwrap();
        assert_eq!(r.frames.len(), (times[299] * 30.0).floor() as usize + 1);
        // Linear interpolation error bound h^2/8 max|p''|: sample spacing h <= 0.013 s,
        // |p''| <= sqrt(1.2^2 + 1.8^2) < 2.2 m/s^2.
        let h: f64 = 0.013;
        let bound = h * h / 8.0 * 2.2 + 1e-12;
        for f in &r.frames {
            let e = (f.position(BodyJoint::HandRight) - analytic(f.time.as_secs_f64())).norm();
            assert!(e <= bound, "error {e} > {bound}");
        }
        // Frame spacing is exactly the tick grid.
        assert_eq!(r.frames[30].time, TimeNs::from_secs_f64(1.0));
    }

    #[test]
    fn not_tracked_neighbours_are_not_interpolated_and_states_are_nearest() {
        let mut track = track_of(&[0.0, 1.0, 2.0]);
        track.frames[1].states[BodyJoint::HandRight.index()] = TrackingState::NotTracked;
        track.frames[2].states[BodyJoint::Head.index()] = TrackingState::Tracked;
        let s = interpolate_at(&track, TimeNs::from_secs_f64(0.5)).unwrap();
        assert_eq!(s.state(BodyJoint::HandRight), TrackingState::NotTracked);
        let s = interpolate_at(&track, TimeNs::from_secs_f64(1.6)).unwrap();
        assert_eq!(s.state(BodyJoint::Head), TrackingState::Tracked);
        let s = interpolate_at(&track, TimeNs::from_secs_f64(1.4)).unwrap();
        assert_eq!(s.state(BodyJoint::Head), TrackingState::Inferred);
        assert!(interpolate_at(&track, TimeNs::from_secs_f64(2.1)).is_none());
    }

    #[test]
    fn time_scaling_keeps_the_path_and_scales_durations_exactly() {
        let times: Vec<f64> = (0..50).map(|k| k as f64 / 30.0).collect();
        let track = track_of(&times);
        for factor in PAPER_TIME_FACTORS {
            let s = time_scale(&track, factor).unwrap();
            assert_relative_eq!(
                s.duration_secs(),
                track.duration_secs() * factor,
                epsilon = 1e-9
            );
            for (a, b) in s.frames.iter().zip(&track.frames) {
                assert_eq!(a.positions, b.positions);
            }
            // Resampled, the path still lies on the original analytic curve (up to
            // interpolation error between the original samples).
            let r = resample(&s, 30.0).unwrap();
            for f in &r.frames {
                let t_orig = f.time.as_secs_f64() / factor;
                let e = (f.position(BodyJoint::HandRight) - analytic(t_orig)).norm();
                assert!(e < 2e-3, "factor {factor}: {e}");
            }
        }
        assert!(time_scale(&track, 0.0).is_err());
        assert!(resample(&track, f64::NAN).is_err());
    }

    #[test]
    fn huge_spans_and_factors_are_errors_not_allocations() {
        // The cases: a track reaching t = 1e308 s (clamped to the i64 range here, as a
        // reader without bounds would have stored it) and a speed factor of 1e308.
        let mut track = track_of(&[0.0, 1.0]);
        track.frames[1].time = TimeNs(i64::MAX);
        let e = resample(&track, 30.0).unwrap_err().to_string();
        assert!(e.contains("more than 2592000"), "{e}");
        let track = track_of(&[0.0, 1.0]);
        let e = time_scale(&track, 1e308).unwrap_err().to_string();
        assert!(e.contains("would span 1e308 s, more than 86400 s"), "{e}");
        let e = resample(&track, 1e308).unwrap_err().to_string();
        assert!(e.contains("at 1e308 Hz"), "{e}");
        // One day at 30 Hz is the limit, just inside.
        let mut day = track_of(&[0.0, 1.0]);
        day.frames[1].time = TimeNs::from_secs_f64(MAX_TRACK_SPAN_S);
        assert!(resample(&day, 31.0).is_err());
    }
}
