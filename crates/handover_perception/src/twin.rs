//! The two-sensor experiment on one real stream: truth at the sensor rate, two virtual
//! Kinect views, their fusion, and the error statistics reported in `BENCHMARKS.md`.
//!
//! # Truth
//! The placed recording is cleaned ([`ValidationConfig::cleaning`]: non-finite joints and
//! jumps above 4 m/s marked not tracked, bad timestamps removed) and resampled at the
//! layout's rate ([`crate::resample()`]). That resampled stream is what both sensors see and
//! what errors are measured against.
//!
//! # Metrics ([`evaluate`])
//! - **Hand/wrist error**: per frame and per joint in [`HAND_WRIST_JOINTS`] usable in the
//!   truth and in the estimate, `|p_est − p_true|` (m); mean and 95th percentile
//!   (nearest-rank). Each single sensor is scored on the frames it delivered and the
//!   joints it reported usable (inferred included, as a consumer would use them); the
//!   fusion on every non-stale frame.
//! - **Bone-length spread**: for each bone, the standard deviation of its length over the
//!   frames where both ends are usable; averaged over the bones present in all three
//!   estimates with at least 10 samples each.

use handover_core::{BodyJoint, Capsule, KINECT_V2_BONES, Pose, Skeleton, SkeletonTrack};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::Result;
use crate::fusion::{DuplexFusion, FusedSkeleton, FusionConfig, view_in_world};
use crate::layout::SensorLayout;
use crate::resample::resample;
use crate::validate::{ValidationConfig, validate_track};

/// The joints scored by [`evaluate`]: both hands and both wrists (the hand point p_h).
pub const HAND_WRIST_JOINTS: [BodyJoint; 4] = [
    BodyJoint::HandLeft,
    BodyJoint::HandRight,
    BodyJoint::WristLeft,
    BodyJoint::WristRight,
];

/// The truth stream: `track_in_world` cleaned and resampled at `rate_hz` (module docs).
///
/// # Errors
/// Validation or rate errors.
pub fn truth_at_sensor_rate(track_in_world: &SkeletonTrack, rate_hz: f64) -> Result<SkeletonTrack> {
    let (clean, _) = validate_track(track_in_world.clone(), &ValidationConfig::cleaning())?;
    resample(&clean, rate_hz)
}

/// Both sensors' views of `truth_in_world` (each in its own sensor frame; dropped frames are
/// absent), with robot links `robot_capsules_in_world` held fixed, seeded by `seed`.
///
/// # Errors
/// Invalid layout.
pub fn simulate_views(
    truth_in_world: &SkeletonTrack,
    layout: &SensorLayout,
    robot_capsules_in_world: &[Capsule],
    seed: u64,
) -> Result<[SkeletonTrack; 2]> {
    let sensors = layout.sensors()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut views: [SkeletonTrack; 2] = Default::default();
    for (v, s) in views.iter_mut().zip(&sensors) {
        v.name = s.name.clone();
        v.metadata = vec![
            (
                "source".into(),
                format!(
                    "virtual Kinect v2 '{}' viewing '{}', seed {seed}",
                    s.name, truth_in_world.name
                ),
            ),
            (
                "frame".into(),
                format!("{} camera space: x left, y up, z away; metres", s.name),
            ),
        ];
        v.frames.reserve(truth_in_world.frames.len());
    }
    for f in &truth_in_world.frames {
        for (v, s) in views.iter_mut().zip(&sensors) {
            if let Some(obs) = s.observe(f, robot_capsules_in_world, &mut rng) {
                v.frames.push(obs);
            }
        }
    }
    Ok(views)
}

/// Fuses two views given in their sensor frames, frame by frame in time order (a frame
/// time present in only one view is a tick where the other sensor delivered nothing).
///
/// # Errors
/// Invalid fusion configuration.
pub fn fuse_views(
    view_a_in_sensor: &SkeletonTrack,
    view_b_in_sensor: &SkeletonTrack,
    world_from_sensor_a: &Pose,
    world_from_sensor_b: &Pose,
    config: &FusionConfig,
) -> Result<Vec<FusedSkeleton>> {
    let mut fusion = DuplexFusion::new(*config)?;
    let origin = |p: &Pose| handover_core::Point3::from(p.translation.vector);
    fusion.set_sensors(
        [origin(world_from_sensor_a), origin(world_from_sensor_b)],
        [0.0; 2],
    );
    let (fa, fb) = (&view_a_in_sensor.frames, &view_b_in_sensor.frames);
    let (mut i, mut k) = (0usize, 0usize);
    let mut out = Vec::with_capacity(fa.len().max(fb.len()));
    while i < fa.len() || k < fb.len() {
        let ta = fa.get(i).map(|f| f.time);
        let tb = fb.get(k).map(|f| f.time);
        let now = match (ta, tb) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => break,
        };
        let a = if ta == Some(now) {
            i += 1;
            Some(view_in_world(&fa[i - 1], world_from_sensor_a))
        } else {
            None
        };
        let b = if tb == Some(now) {
            k += 1;
            Some(view_in_world(&fb[k - 1], world_from_sensor_b))
        } else {
            None
        };
        out.push(fusion.update(a.as_ref(), b.as_ref(), now));
    }
    Ok(out)
}

/// The fused frames as a track (world frame), with status counts in the metadata.
pub fn fused_track(name: &str, fused: &[FusedSkeleton]) -> SkeletonTrack {
    use handover_core::FusionStatus as S;
    let count = |s: S| fused.iter().filter(|f| f.status == s).count();
    SkeletonTrack {
        name: name.to_string(),
        metadata: vec![
            (
                "source".into(),
                "duplex-Kinect fusion (Yeung, Kwok and Wang 2013), handover_perception".into(),
            ),
            (
                "frame".into(),
                "world (robot base frame F_R): z up, metres".into(),
            ),
            (
                "fusion_status".into(),
                format!(
                    "both {}, only_a {}, only_b {}, stale {}",
                    count(S::Both),
                    count(S::OnlyA),
                    count(S::OnlyB),
                    count(S::Stale)
                ),
            ),
        ],
        frames: fused
            .iter()
            .filter(|f| f.status != S::Stale)
            .map(|f| f.skeleton)
            .collect(),
    }
}

/// Mean and 95th percentile of a set of errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ErrorStats {
    /// Number of samples.
    pub count: usize,
    /// Mean (m).
    pub mean_m: f64,
    /// 95th percentile, nearest rank (m).
    pub p95_m: f64,
}

impl ErrorStats {
    /// Statistics of `errors` (sorted in place).
    pub fn of(errors: &mut [f64]) -> Self {
        if errors.is_empty() {
            return Self::default();
        }
        errors.sort_by(f64::total_cmp);
        let n = errors.len();
        let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n);
        Self {
            count: n,
            mean_m: errors.iter().sum::<f64>() / n as f64,
            p95_m: errors[rank - 1],
        }
    }
}

/// Scores of the two single sensors and the fusion against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct FusionEvaluation {
    /// Hand/wrist error of sensor A alone.
    pub sensor_a: ErrorStats,
    /// Hand/wrist error of sensor B alone.
    pub sensor_b: ErrorStats,
    /// Hand/wrist error of the fusion.
    pub fused: ErrorStats,
    /// Mean bone-length standard deviation (m) of sensor A, sensor B and the fusion.
    pub bone_spread_m: [f64; 3],
    /// Bones in the spread average.
    pub bones_compared: usize,
}

fn frame_at(track: &[Skeleton], t: handover_core::TimeNs) -> Option<&Skeleton> {
    let i = track.partition_point(|f| f.time < t);
    track.get(i).filter(|f| f.time == t)
}

/// Scores `views_in_world` and `fused_in_world` against `truth` (module docs).
pub fn evaluate(
    truth: &SkeletonTrack,
    views_in_world: [&SkeletonTrack; 2],
    fused_in_world: &SkeletonTrack,
) -> FusionEvaluation {
    let estimates = [
        &views_in_world[0].frames,
        &views_in_world[1].frames,
        &fused_in_world.frames,
    ];
    let mut stats = [ErrorStats::default(); 3];
    for (e, st) in estimates.iter().zip(stats.iter_mut()) {
        let mut errs = Vec::new();
        for t in &truth.frames {
            let Some(f) = frame_at(e, t.time) else {
                continue;
            };
            for j in HAND_WRIST_JOINTS {
                if let (Some(pt), Some(pe)) = (t.usable(j), f.usable(j)) {
                    errs.push((pe - pt).norm());
                }
            }
        }
        *st = ErrorStats::of(&mut errs);
    }
    // Bone spread.
    let mut spread = [0.0f64; 3];
    let mut bones = 0usize;
    for (s, e) in KINECT_V2_BONES {
        let mut sd = [0.0f64; 3];
        let mut ok = true;
        for (k, est) in estimates.iter().enumerate() {
            let lens: Vec<f64> = est
                .iter()
                .filter_map(|f| Some((f.usable(s)? - f.usable(e)?).norm()))
                .collect();
            if lens.len() < 10 {
                ok = false;
                break;
            }
            let mean = lens.iter().sum::<f64>() / lens.len() as f64;
            sd[k] =
                (lens.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lens.len() as f64).sqrt();
        }
        if ok {
            bones += 1;
            for k in 0..3 {
                spread[k] += sd[k];
            }
        }
    }
    if bones > 0 {
        spread.iter_mut().for_each(|s| *s /= bones as f64);
    }
    FusionEvaluation {
        sensor_a: stats[0],
        sensor_b: stats[1],
        fused: stats[2],
        bone_spread_m: spread,
        bones_compared: bones,
    }
}

/// The whole experiment on a placed track: truth, views, fusion and scores.
#[derive(Debug, Clone)]
pub struct TwinRun {
    /// Truth at the sensor rate (world).
    pub truth: SkeletonTrack,
    /// Views in their sensor frames.
    pub views: [SkeletonTrack; 2],
    /// `world_from_sensor` of A and B.
    pub world_from_sensor: [Pose; 2],
    /// Fused frames.
    pub fused: Vec<FusedSkeleton>,
    /// Scores.
    pub evaluation: FusionEvaluation,
}

/// Runs [`truth_at_sensor_rate`], [`simulate_views`], [`fuse_views`] and [`evaluate`].
///
/// # Errors
/// As the steps.
pub fn run_twin(
    track_in_world: &SkeletonTrack,
    layout: &SensorLayout,
    robot_capsules_in_world: &[Capsule],
    fusion: &FusionConfig,
    seed: u64,
) -> Result<TwinRun> {
    let truth = truth_at_sensor_rate(track_in_world, layout.rate_hz)?;
    let views = simulate_views(&truth, layout, robot_capsules_in_world, seed)?;
    let world_from_sensor = [
        layout.sensor_a.world_from_sensor()?,
        layout.sensor_b.world_from_sensor()?,
    ];
    let fused = fuse_views(
        &views[0],
        &views[1],
        &world_from_sensor[0],
        &world_from_sensor[1],
        fusion,
    )?;
    let to_world = |v: &SkeletonTrack, p: &Pose| SkeletonTrack {
        name: v.name.clone(),
        metadata: vec![],
        frames: v.frames.iter().map(|f| view_in_world(f, p)).collect(),
    };
    let a_w = to_world(&views[0], &world_from_sensor[0]);
    let b_w = to_world(&views[1], &world_from_sensor[1]);
    let ft = fused_track(&truth.name, &fused);
    let evaluation = evaluate(&truth, [&a_w, &b_w], &ft);
    Ok(TwinRun {
        truth,
        views,
        world_from_sensor,
        fused,
        evaluation,
    })
}
