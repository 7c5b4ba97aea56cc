//! Reach segmentation from the hand's speed (the paper's §2: one recorded reach per
//! meeting point, with total time T), and the hand-point helper.
//!
//! # Algorithm ([`segment_reaches`])
//! 1. **Point**: the hand joint of the chosen side, or the wrist when the source has no
//!    usable hand (the IIT and KTH recordings give only wrists). Side: given, or the arm
//!    whose point travels farther.
//! 2. **Clean**: keep samples where the point is usable; drop a sample whose speed from the
//!    last kept one exceeds `max_point_speed_m_s` (detector spikes).
//! 3. **Grid**: interpolate linearly on a uniform grid at `grid_rate_hz`; across a gap
//!    longer than `max_gap_s` the speed is zero (no data, no reach).
//! 4. **Speed**: central differences, then a centered moving average over
//!    `smoothing_window_s`.
//! 5. **Reaches**: local maxima of the smoothed speed above `min_peak_speed_m_s`, highest
//!    first; each grows backward and forward while the speed stays above
//!    `threshold_fraction × its own peak` (default 15 %); overlapping candidates merge.
//!    Onset and end are those crossings, `T = end − onset`. Reaches shorter than
//!    `min_duration_s` are dropped.
//!
//! 6. **Kind**: out-and-back when the net displacement is under half the extent, else out
//!    or back by whether the point ends farther from the trunk ([`ReachKind`]).
//!
//! The 15 % default sits above the resting speed noise of the IIT data (smoothed speed
//! 0.03–0.10 m/s against reach peaks of 0.7–1.4 m/s). A reach is one movement: in the IIT
//! data the person reaches out, holds the extended arm and comes back, so outward and
//! return movements alternate. The two `reaching_left` files give 9–10 movements each of
//! 0.8–1.5 s (median 1.4 s) and 0.5–0.65 m; the longer 2018-09-07 file gives 10 outward and
//! 10 return movements of 0.5–1.4 s (median about 1.0 s).

use handover_core::{BodyJoint, Point3, Skeleton, SkeletonTrack, TimeNs};

use crate::error::{Result, config_err};

pub use handover_core::Side;

/// The hand point of `skeleton` on `side`: the hand joint if usable, else the wrist, with
/// the joint used. This is the paper's p_h.
pub fn hand_point(skeleton: &Skeleton, side: Side) -> Option<(Point3, BodyJoint)> {
    skeleton
        .usable(side.hand())
        .map(|p| (p, side.hand()))
        .or_else(|| skeleton.usable(side.wrist()).map(|p| (p, side.wrist())))
}

/// Parameters of [`segment_reaches`] (see the module docs for their roles).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReachConfig {
    /// The arm; `None` picks the arm whose point travels farther.
    pub side: Option<Side>,
    /// Grid rate (Hz). Default 30.
    pub grid_rate_hz: f64,
    /// Moving-average window (s). Default 0.2.
    pub smoothing_window_s: f64,
    /// Onset/end threshold as a fraction of each reach's peak speed. Default 0.15.
    pub threshold_fraction: f64,
    /// Smallest peak speed (m/s) that counts as a reach. Default 0.3.
    pub min_peak_speed_m_s: f64,
    /// Shortest reach (s). Default 0.3.
    pub min_duration_s: f64,
    /// Longest interpolated gap (s). Default 0.5.
    pub max_gap_s: f64,
    /// Spike rejection speed (m/s). Default 4.
    pub max_point_speed_m_s: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        Self {
            side: None,
            grid_rate_hz: 30.0,
            smoothing_window_s: 0.2,
            threshold_fraction: 0.15,
            min_peak_speed_m_s: 0.3,
            min_duration_s: 0.3,
            max_gap_s: 0.5,
            max_point_speed_m_s: 4.0,
        }
    }
}

/// The shape of a reach, from where the point starts and ends relative to the trunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReachKind {
    /// Out to the extended arm and back in one movement: the net displacement is less
    /// than half the extent.
    OutAndBack,
    /// Outward: the point ends farther from the trunk (SpineShoulder, else SpineBase) than
    /// it started (the arm then holds, as in the 2018-09-07 IIT file).
    Out,
    /// Back toward the body.
    Back,
}

/// One reach.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reach {
    /// The joint whose speed was used.
    pub joint: BodyJoint,
    /// Onset (speed rises above the threshold).
    pub onset: TimeNs,
    /// End (speed falls below the threshold).
    pub end: TimeNs,
    /// Time of the peak speed.
    pub peak_time: TimeNs,
    /// Total time T = end − onset (s).
    pub duration_s: f64,
    /// Peak smoothed speed (m/s).
    pub peak_speed_m_s: f64,
    /// Largest distance (m) of the point from its onset position during the reach.
    pub extent_m: f64,
    /// Distance (m) between the onset and end positions.
    pub net_displacement_m: f64,
    /// Out-and-back, out or back.
    pub kind: ReachKind,
}

impl Reach {
    /// True for the movements toward a target: [`ReachKind::Out`] and [`ReachKind::OutAndBack`].
    pub fn is_outward(&self) -> bool {
        self.kind != ReachKind::Back
    }
}

fn trunk_near(track: &SkeletonTrack, t: TimeNs) -> Option<Point3> {
    let i = track.frames.partition_point(|f| f.time < t);
    let trunk = |f: &Skeleton| {
        f.usable(BodyJoint::SpineShoulder)
            .or_else(|| f.usable(BodyJoint::SpineBase))
    };
    (0..track.frames.len()).find_map(|d| {
        let after = track.frames.get(i + d).and_then(trunk);
        let before = i
            .checked_sub(d + 1)
            .and_then(|k| track.frames.get(k))
            .and_then(trunk);
        after.or(before)
    })
}

/// The smoothed speed profile of the hand point on a uniform grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    /// The joint used (hand, or wrist without a hand).
    pub joint: BodyJoint,
    /// Grid times.
    pub times: Vec<TimeNs>,
    /// Smoothed speed (m/s) at each grid time.
    pub speed_m_s: Vec<f64>,
    /// Interpolated point position at each grid time (m).
    pub positions: Vec<Point3>,
}

type Samples = Vec<(TimeNs, Point3)>;

/// The smoothed speed profile of the hand point (module docs, steps 1–4).
///
/// # Errors
/// [`crate::PerceptionError::Config`] for invalid parameters or a track without any usable
/// hand or wrist.
pub fn hand_speed_profile(track: &SkeletonTrack, config: &ReachConfig) -> Result<SpeedProfile> {
    let c = config;
    for (name, v) in [
        ("grid_rate_hz", c.grid_rate_hz),
        ("smoothing_window_s", c.smoothing_window_s),
        ("threshold_fraction", c.threshold_fraction),
        ("max_gap_s", c.max_gap_s),
        ("max_point_speed_m_s", c.max_point_speed_m_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(config_err(format!(
                "reach: {name} must be finite and > 0, got {v}"
            )));
        }
    }
    let sides = match c.side {
        Some(s) => vec![s],
        None => vec![Side::Left, Side::Right],
    };
    let mut best: Option<(f64, BodyJoint, Samples)> = None;
    for side in sides {
        let usable_hands = track
            .frames
            .iter()
            .filter(|f| f.state(side.hand()).is_usable())
            .count();
        let joint = if usable_hands * 2 >= track.frames.len() && usable_hands > 0 {
            side.hand()
        } else {
            side.wrist()
        };
        let samples = clean_samples(track, joint, c.max_point_speed_m_s);
        let path: f64 = samples.windows(2).map(|w| (w[1].1 - w[0].1).norm()).sum();
        if samples.len() >= 2 && best.as_ref().is_none_or(|b| path > b.0) {
            best = Some((path, joint, samples));
        }
    }
    let (_, joint, samples) = best.ok_or_else(|| {
        config_err(format!(
            "{}: no usable hand or wrist in two or more frames",
            track.name
        ))
    })?;
    // Grid.
    let t0 = samples[0].0.0;
    let t1 = samples[samples.len() - 1].0.0;
    let n = ((t1 - t0) as f64 * 1e-9 * c.grid_rate_hz).floor() as usize + 1;
    let mut times = Vec::with_capacity(n);
    let mut pos = Vec::with_capacity(n);
    let mut valid = Vec::with_capacity(n);
    let max_gap_ns = (c.max_gap_s * 1e9) as i64;
    let mut i = 0usize;
    for k in 0..n {
        let t = TimeNs(t0 + TimeNs::of_tick(k as u64, c.grid_rate_hz).0);
        while i + 1 < samples.len() && samples[i + 1].0 <= t {
            i += 1;
        }
        let (ta, pa) = samples[i];
        let (p, ok) = if i + 1 < samples.len() {
            let (tb, pb) = samples[i + 1];
            let a = (t.0 - ta.0) as f64 / (tb.0 - ta.0) as f64;
            (pa + (pb - pa) * a, tb.0 - ta.0 <= max_gap_ns)
        } else {
            (pa, true)
        };
        times.push(t);
        pos.push(p);
        valid.push(ok);
    }
    let dt = 1.0 / c.grid_rate_hz;
    let mut raw = vec![0.0; n];
    for k in 1..n.saturating_sub(1) {
        if valid[k - 1] && valid[k] {
            raw[k] = (pos[k + 1] - pos[k - 1]).norm() / (2.0 * dt);
        }
    }
    let half = ((c.smoothing_window_s * c.grid_rate_hz) / 2.0).round() as usize;
    let mut speed = vec![0.0; n];
    for (k, s) in speed.iter_mut().enumerate() {
        let a = k.saturating_sub(half);
        let b = (k + half).min(n - 1);
        *s = raw[a..=b].iter().sum::<f64>() / (b - a + 1) as f64;
    }
    Ok(SpeedProfile {
        joint,
        times,
        speed_m_s: speed,
        positions: pos,
    })
}

fn clean_samples(track: &SkeletonTrack, joint: BodyJoint, max_speed: f64) -> Samples {
    let mut out: Samples = Vec::with_capacity(track.frames.len());
    for f in &track.frames {
        let Some(p) = f.usable(joint) else { continue };
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            continue;
        }
        if let Some(&(tl, pl)) = out.last() {
            let dt = (f.time.0 - tl.0) as f64 * 1e-9;
            if dt <= 0.0 || (p - pl).norm() / dt > max_speed {
                continue;
            }
        }
        out.push((f.time, p));
    }
    out
}

/// Finds the reaches of `track` (see the module docs).
///
/// # Errors
/// As [`hand_speed_profile`].
pub fn segment_reaches(track: &SkeletonTrack, config: &ReachConfig) -> Result<Vec<Reach>> {
    let SpeedProfile {
        joint,
        times,
        speed_m_s: speed,
        positions: pos,
    } = hand_speed_profile(track, config)?;
    let n = speed.len();
    let mut peaks: Vec<usize> = (1..n.saturating_sub(1))
        .filter(|&k| {
            speed[k] >= config.min_peak_speed_m_s
                && speed[k] >= speed[k - 1]
                && speed[k] > speed[k + 1]
        })
        .collect();
    peaks.sort_by(|a, b| speed[*b].total_cmp(&speed[*a]));
    let mut spans: Vec<(usize, usize, usize)> = Vec::new(); // (onset, end, peak)
    for p in peaks {
        if spans.iter().any(|&(a, b, _)| p >= a && p <= b) {
            continue;
        }
        let thr = config.threshold_fraction * speed[p];
        let mut a = p;
        while a > 0 && speed[a - 1] > thr {
            a -= 1;
        }
        let mut b = p;
        while b + 1 < n && speed[b + 1] > thr {
            b += 1;
        }
        // Merge with any overlapping span (keep the higher peak).
        let mut merged = (a, b, p);
        spans.retain(|&(sa, sb, sp)| {
            if sa <= merged.1 && merged.0 <= sb {
                merged.0 = merged.0.min(sa);
                merged.1 = merged.1.max(sb);
                if speed[sp] > speed[merged.2] {
                    merged.2 = sp;
                }
                false
            } else {
                true
            }
        });
        spans.push(merged);
    }
    spans.sort();
    let mut out = Vec::with_capacity(spans.len());
    for (a, b, p) in spans {
        let duration_s = (times[b].0 - times[a].0) as f64 * 1e-9;
        if duration_s < config.min_duration_s {
            continue;
        }
        let extent_m = pos[a..=b]
            .iter()
            .map(|q| (q - pos[a]).norm())
            .fold(0.0, f64::max);
        let net_displacement_m = (pos[b] - pos[a]).norm();
        let kind = if net_displacement_m < 0.5 * extent_m {
            ReachKind::OutAndBack
        } else {
            match (trunk_near(track, times[a]), trunk_near(track, times[b])) {
                (Some(ta), Some(tb)) if (pos[b] - tb).norm() < (pos[a] - ta).norm() => {
                    ReachKind::Back
                }
                _ => ReachKind::Out,
            }
        };
        out.push(Reach {
            joint,
            onset: times[a],
            end: times[b],
            peak_time: times[p],
            duration_s,
            peak_speed_m_s: speed[p],
            extent_m,
            net_displacement_m,
            kind,
        });
    }
    Ok(out)
}
