//! Duplex-Kinect skeleton fusion (Yeung, Kwok and Wang, J. Comput. Inf. Sci. Eng. 13(4),
//! 2013), as read from the public port `a969152504/LP_Plugin_MotionTracking`
//! (its `fusion` routine: bone-length-constrained weighted least squares), with left/right
//! swap detection by the pairing cost of the two views.
//!
//! # Notation
//! `p_{m,j}`: joint `j` seen by sensor `m ∈ {A, B}`, in the world frame; `w_{m,j}`: its
//! weight (`w_{A,j} + w_{B,j} = 1` where both see it); `x_j`: fused joint; bones
//! `b = (s, e)` with lengths `L_b` learnt at initialisation.
//!
//! # Per-frame steps ([`DuplexFusion::update`])
//! 1. **Freshness**: a view is used if its time of validity is within `max_age_s` of `now`
//!    (the last frame of each sensor is kept, so a dropped frame falls back to the previous
//!    one only while it is that recent). Both fresh → [`FusionStatus::Both`]; one →
//!    `OnlyA`/`OnlyB`; none → `Stale` (the last fused skeleton, confidence zero).
//! 2. **Left/right swap** (§1.3, not in the port): with both views fresh, the summed
//!    distance between their lateral joints (shoulders, elbows, wrists, hands, hips, knees),
//!    matched straight and crosswise (left ↔ right); the test needs the two to differ by at
//!    least `swap_min_gain_m` per pair. If `straight < swap_ratio × cross` the
//!    views agree and neither is swapped; if `cross < swap_ratio × straight` one is: the one
//!    farther (straight) from the previous fused skeleton when that is recent, else the one
//!    with fewer tracked joints; in between, and with one view only, the flags are kept
//!    (hysteresis). Deciding from the two views, not from the fused output alone, keeps one
//!    wrong decision from feeding itself (and a left/right error of the source stream itself,
//!    seen by both sensors, is left as it is).
//! 3. **Weights** (port: `checking_estpoint_new`, `cam_prior_new`, `choosing_dis`): for a
//!    joint usable in both views, find the nearest joint `c` that is not within two bones
//!    of `j` (the port skips only direct neighbours; with Kinect v2 hand tips and thumbs the
//!    wrist's nearest one-hop-away joint is always its own hand tip, so we skip two hops) in
//!    each view and keep the closer; `d_A = |p_{A,j} − p_{A,c}|`, `d_B` likewise. Prior
//!    `h = (1 + (2/π) atan(0.4 π))/2 = 0.786`: `(h, 1−h)` if only A tracks the joint,
//!    `(1−h, h)` if only B, `(½, ½)` otherwise. `r_m = (prior_m d_m/(d_A + d_B))⁸`,
//!    `w_m = r_m/(r_A + r_B)`. A joint usable in one view only takes weight 1 there.
//! 4. **Initialisation**: during the first `init_frames` frames with both views, the output
//!    is the weighted mean `x̄_j = Σ_m w_{m,j} p_{m,j}`, and each bone's length in `x̄` is
//!    recorded when both its joints are tracked by at least one view; `L_b` is the median.
//!    Bones never measured stay unconstrained.
//! 5. **Bone-length-constrained least squares** (port: `SkeletonOpt.cpp`):
//!    ```text
//!    minimise E(x) = Σ_m Σ_j w_{m,j} |p_{m,j} − x_j|²
//!    s.t.     C(x) = Σ_b (|x_s − x_e| − L_b)² = 0
//!    ```
//!    From `x = x̄` (the port starts at the previous fused skeleton; from the weighted mean
//!    the first step has no lag), each iteration takes the SQP step of the quadratic model
//!    of `E` (Hessian `2I`) under the linearised constraint:
//!    `Λ = ∇C` (bone b adds `g = 2(1 − L_b/|x_s − x_e|)(x_s − x_e)` to `Λ_s` and `−g` to
//!    `Λ_e`), `B = −∇E = 2 Σ_m w_{m,j}(p_{m,j} − x_j)`,
//!    `λ = (½ Λ·B + C)/(½ Λ·Λ)`, `Δx = (B − λ Λ)/2`. Of each step the fraction
//!    `α = constraint_step_fraction` (default 0.8) is taken, a damped real-time
//!    iteration: the first step is `x ← x̄ + α Δx`; later ones (with `iterations` > 1) go
//!    through the Numerical-Recipes `lnsrch` backtracking on `C` along `α Δx` (ALF = 1e-4,
//!    STPMX = 100, step ≥ 0.1 × previous). Along `Δx`, `∇C·Δx = −C < 0`, so it is always a
//!    descent direction for `C`. Stops after `iterations` or when `√C < tolerance_m`.
//!    A joint seen by neither sensor keeps its previous fused position as the start and is
//!    moved only by the bone constraint.
//!
//!    Why damped: at `x̄` the data term is stationary (`B = 0`), so the first step is the
//!    Gauss–Newton step `Δx = −C Λ/(Λ·Λ)` and `α` is the fraction of `C(x̄)` that the
//!    linearised constraint removes. Real skeleton streams (Kinect v2, OpenPose lifted to
//!    3-D) do not have constant bone lengths, so bone-length correction also pulls the hand
//!    away from where the recorded hand is: the full step (α = 1) only ties the better
//!    single sensor's mean hand error on one shared recording, α = 0.8 beats both sensors
//!    in mean, p95 and bone spread on all of them and keeps most of the full step's spread
//!    reduction. Measured alternatives (a per-bone confidence from the spread of the
//!    initialisation samples, a tracking-confidence metric for the step, starting from the
//!    previous fused skeleton) did worse (`BENCHMARKS.md`).
//! 6. **Output**: the state of a joint is the best over the fresh views (tracked >
//!    inferred > not tracked); its confidence `1 − Π_m (1 − c_m)` with `c = 0.9` for a
//!    tracked and `0.4` for an inferred observation, 0 when unseen.
//!
//! The registration step of the port (Kabsch between the two sensors, with its reflection
//! bug) is not used: both views come into the world with their own calibrated
//! `world_from_sensor` ([`view_in_world`]).
//!
//! # Performance
//! All state is preallocated in [`DuplexFusion`]; `update` does not allocate.

use handover_core::{
    BodyJoint, FusionStatus, KINECT_V2_BONES, Point3, Pose, Skeleton, TimeNs, TrackingState,
    Vector3,
};

use crate::error::{Result, config_err};
use crate::uncertainty::UncertaintyConfig;

const NJ: usize = BodyJoint::COUNT;
const NB: usize = KINECT_V2_BONES.len();
/// Largest `init_frames` (the median buffer is preallocated).
pub const MAX_INIT_FRAMES: usize = 120;

/// Parameters of [`DuplexFusion`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FusionConfig {
    /// Largest age (s) of a view's time of validity relative to `now` for it to be used.
    /// Default 0.02, less than one 30 Hz period: the paper triggers both sensors
    /// synchronously, so a dropped frame makes that view stale for the tick and the fusion
    /// falls back to the other sensor. Raise it to about 0.05 for free-running sensors.
    pub max_age_s: f64,
    /// Frames with both views used to learn bone lengths (1..=120). Default 30 (1 s).
    pub init_frames: usize,
    /// SQP iterations per frame. Default 1: one SQP step from the weighted mean (of which
    /// the fraction `constraint_step_fraction` is taken), a "real-time iteration" (the port
    /// runs 50). More iterations enforce the learnt bone
    /// lengths more tightly, which on real recordings, whose own bone lengths vary by 1–4 cm,
    /// moves the hand away from the recorded stream (measured in `BENCHMARKS.md`).
    pub iterations: usize,
    /// Stop when `√C(x)` (m) falls below this. Default 1e-5.
    pub tolerance_m: f64,
    /// Argument of the port's `smooth_step` for the tracked-vs-inferred prior. Default 0.4.
    pub confidence_prior: f64,
    /// Hysteresis ratio of the left/right swap test (0..1). Default 0.6.
    pub swap_ratio: f64,
    /// Largest age (s) of the previous fused skeleton used as the swap reference. Default 0.5.
    pub swap_reference_max_age_s: f64,
    /// Smallest change (m per lateral pair) of the summed distance that counts as evidence
    /// in the swap test. Default 0.05.
    pub swap_min_gain_m: f64,
    /// Also constrain the hand-tip and thumb bones (Hand–HandTip, Wrist–Thumb). Default
    /// false: the Kinect v2 hand tip and thumb follow the opening of the hand and are its
    /// noisiest joints, so their "bone lengths" are not anatomical constants, and holding
    /// them fixed drags the hand and wrist.
    pub constrain_hand_tips: bool,
    /// Fraction `α ∈ (0, 1]` of each SQP step `Δx` that is taken (a damped real-time
    /// iteration). Default 0.8. From the weighted mean the step is the Gauss–Newton step
    /// `Δx = −C Λ/(Λ·Λ)` on `C`, so `α Δx` asks the linearised constraint to remove the
    /// fraction `α` of `C(x̄)`: 1 is Yeung's full step, α → 0 the weighted mean alone
    /// (no bone-length constraint). On the embedded recordings 0.8 keeps most of the
    /// bone-spread reduction of the full step and beats both sensors in mean and p95 on every
    /// recording, where the full step ties on one (numbers in `BENCHMARKS.md`, perception).
    pub constraint_step_fraction: f64,
    /// The per-joint uncertainty model ([`crate::uncertainty`]).
    pub uncertainty: UncertaintyConfig,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            max_age_s: 0.02,
            init_frames: 30,
            iterations: 1,
            tolerance_m: 1e-5,
            confidence_prior: 0.4,
            swap_ratio: 0.6,
            swap_reference_max_age_s: 0.5,
            swap_min_gain_m: 0.05,
            constrain_hand_tips: false,
            constraint_step_fraction: 0.8,
            uncertainty: UncertaintyConfig::default(),
        }
    }
}

impl FusionConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] naming the bad key.
    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("max_age_s", self.max_age_s),
            ("tolerance_m", self.tolerance_m),
            ("swap_reference_max_age_s", self.swap_reference_max_age_s),
            ("swap_min_gain_m", self.swap_min_gain_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(config_err(format!(
                    "fusion.{k} must be finite and > 0, got {v}"
                )));
            }
        }
        if !(1..=MAX_INIT_FRAMES).contains(&self.init_frames) {
            return Err(config_err(format!(
                "fusion.init_frames must be in 1..={MAX_INIT_FRAMES}, got {}",
                self.init_frames
            )));
        }
        if !(self.swap_ratio > 0.0 && self.swap_ratio < 1.0) {
            return Err(config_err(format!(
                "fusion.swap_ratio must be in (0, 1), got {}",
                self.swap_ratio
            )));
        }
        let a = self.constraint_step_fraction;
        if !(a > 0.0 && a <= 1.0) {
            return Err(config_err(format!(
                "fusion.constraint_step_fraction must be in (0, 1], got {a}"
            )));
        }
        if !self.confidence_prior.is_finite() {
            return Err(config_err("fusion.confidence_prior must be finite"));
        }
        self.uncertainty.validate()
    }
}

/// One fused frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedSkeleton {
    /// The fused skeleton in the world frame, valid at `now`.
    pub skeleton: Skeleton,
    /// Per-joint confidence in [0, 1] (see the module docs).
    pub confidence: [f64; NJ],
    /// Per-joint uncertainty σ (m): half the radius of the ball that holds the true joint in
    /// 95 % of frames ([`crate::uncertainty`]).
    pub sigma_m: [f64; NJ],
    /// Per-joint distance (m) between the two views' positions, where both report the joint
    /// usable this frame (after the left/right swap test); `None` otherwise.
    pub view_disagreement_m: [Option<f64>; NJ],
    /// Which sensors contributed.
    pub status: FusionStatus,
    /// Whether the left/right labels of view A and view B were swapped back.
    pub swapped: [bool; 2],
    /// `√C(x)` (m) after the solve: the remaining bone-length violation.
    pub bone_residual_m: f64,
}

/// A sensor view brought into the world: `world_from_sensor · p` for every joint.
pub fn view_in_world(view_in_sensor: &Skeleton, world_from_sensor: &Pose) -> Skeleton {
    view_in_sensor.transformed(world_from_sensor)
}

/// Lateral joint pairs used by the swap test.
const LATERAL: [(BodyJoint, BodyJoint); 6] = {
    use BodyJoint::*;
    [
        (ShoulderLeft, ShoulderRight),
        (ElbowLeft, ElbowRight),
        (WristLeft, WristRight),
        (HandLeft, HandRight),
        (HipLeft, HipRight),
        (KneeLeft, KneeRight),
    ]
};

/// True for the bones ending in a hand tip or a thumb.
fn is_tip_bone(b: usize) -> bool {
    use BodyJoint::*;
    matches!(
        KINECT_V2_BONES[b].1,
        HandTipLeft | HandTipRight | ThumbLeft | ThumbRight
    )
}

fn mirror_swap(s: &Skeleton) -> Skeleton {
    crate::virtual_kinect::swap_left_right(s)
}

/// (straight, crosswise) summed distances of `view`'s lateral joints to `reference`, and
/// the number of pairs used.
fn swap_costs(view: &Skeleton, reference: &Skeleton) -> (f64, f64, usize) {
    let (mut straight, mut cross, mut n) = (0.0, 0.0, 0);
    for (l, r) in LATERAL {
        if let (Some(vl), Some(vr), Some(rl), Some(rr)) = (
            view.usable(l),
            view.usable(r),
            reference.usable(l),
            reference.usable(r),
        ) {
            straight += (vl - rl).norm() + (vr - rr).norm();
            cross += (vl - rr).norm() + (vr - rl).norm();
            n += 1;
        }
    }
    (straight, cross, n)
}

/// Duplex-Kinect fusion with preallocated state (one per person).
#[derive(Debug, Clone)]
pub struct DuplexFusion {
    config: FusionConfig,
    prior_high: f64,
    /// Joints within two bones of each joint (including itself), as bit masks.
    near_mask: [u32; NJ],
    bone_len_m: [f64; NB],
    bone_active: [bool; NB],
    init_samples: Box<[[f64; MAX_INIT_FRAMES]; NB]>,
    init_counts: [usize; NB],
    init_seen: usize,
    initialised: bool,
    last: [Option<Skeleton>; 2],
    swapped: [bool; 2],
    prev: Option<FusedSkeleton>,
    known: [bool; NJ],
    /// Sensor origins in the world (for the depth-noise term), if given.
    sensor_in_world: [Option<Point3>; 2],
    /// Calibration σ of each sensor's `world_from_sensor` (m).
    calibration_sigma_m: [f64; 2],
    /// When each joint was last seen by a view (ns), and its σ then.
    last_seen: [(i64, f64); NJ],
}

// The solver walks parallel fixed-size arrays (views, weights, positions, gradients) by
// joint and bone index, as the formulas in the module docs do.
#[allow(clippy::needless_range_loop)]
impl DuplexFusion {
    /// A fusion that learns bone lengths from its first `config.init_frames` two-view frames.
    ///
    /// # Errors
    /// [`crate::PerceptionError::Config`] if `config` is invalid.
    pub fn new(config: FusionConfig) -> Result<Self> {
        config.validate()?;
        let mut adj = [0u32; NJ];
        for (a, b) in KINECT_V2_BONES {
            adj[a.index()] |= 1 << b.index();
            adj[b.index()] |= 1 << a.index();
        }
        let mut near_mask = [0u32; NJ];
        for j in 0..NJ {
            let mut m = adj[j] | (1 << j);
            for (k, a) in adj.iter().enumerate() {
                if adj[j] & (1 << k) != 0 {
                    m |= a;
                }
            }
            near_mask[j] = m;
        }
        let t = config.confidence_prior;
        Ok(Self {
            config,
            prior_high: (1.0 + (2.0 / std::f64::consts::PI) * (t * std::f64::consts::PI).atan())
                / 2.0,
            near_mask,
            bone_len_m: [0.0; NB],
            bone_active: [false; NB],
            init_samples: Box::new([[0.0; MAX_INIT_FRAMES]; NB]),
            init_counts: [0; NB],
            init_seen: 0,
            initialised: false,
            last: [None, None],
            swapped: [false; 2],
            prev: None,
            known: [false; NJ],
            sensor_in_world: [None, None],
            calibration_sigma_m: [0.0; 2],
            last_seen: [(i64::MIN, 0.0); NJ],
        })
    }

    /// A fusion with known bone lengths (m, in [`KINECT_V2_BONES`] order; `None` leaves a
    /// bone unconstrained), skipping the initialisation.
    ///
    /// # Errors
    /// As [`DuplexFusion::new`], or a non-finite / non-positive length.
    pub fn with_bone_lengths(config: FusionConfig, lengths_m: &[Option<f64>; NB]) -> Result<Self> {
        let mut f = Self::new(config)?;
        for (b, l) in lengths_m.iter().enumerate() {
            if let Some(l) = l {
                if !(l.is_finite() && *l > 0.0) {
                    return Err(config_err(format!("bone length {b} must be > 0, got {l}")));
                }
                f.bone_len_m[b] = *l;
                f.bone_active[b] = true;
            }
        }
        f.initialised = true;
        Ok(f)
    }

    /// The learnt bone lengths (m), `None` where unknown or while initialising.
    pub fn bone_lengths_m(&self) -> [Option<f64>; NB] {
        let mut out = [None; NB];
        if self.initialised {
            for b in 0..NB {
                if self.bone_active[b] {
                    out[b] = Some(self.bone_len_m[b]);
                }
            }
        }
        out
    }

    /// True once bone lengths are known.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// The configuration.
    pub fn config(&self) -> &FusionConfig {
        &self.config
    }

    /// Tells the uncertainty model where the two sensors are (world frame, for the
    /// depth-noise term) and how uncertain their calibrated poses are (σ in m, e.g. half the
    /// calibration's reported p95 workspace error).
    pub fn set_sensors(&mut self, sensor_in_world: [Point3; 2], calibration_sigma_m: [f64; 2]) {
        self.sensor_in_world = sensor_in_world.map(Some);
        self.calibration_sigma_m = calibration_sigma_m;
    }

    /// Fuses the latest views (each in the **world** frame; `None` = no new frame from that
    /// sensor this tick) at time `now`. See the module docs for the steps.
    pub fn update(
        &mut self,
        a: Option<&Skeleton>,
        b: Option<&Skeleton>,
        now: TimeNs,
    ) -> FusedSkeleton {
        if let Some(a) = a {
            self.last[0] = Some(*a);
        }
        if let Some(b) = b {
            self.last[1] = Some(*b);
        }
        let max_age_ns = (self.config.max_age_s * 1e9) as i64;
        let fresh = |s: &Option<Skeleton>| s.filter(|s| (now.0 - s.time.0).abs() <= max_age_ns);
        let raw = [fresh(&self.last[0]), fresh(&self.last[1])];
        let status = match (raw[0].is_some(), raw[1].is_some()) {
            (true, true) => FusionStatus::Both,
            (true, false) => FusionStatus::OnlyA,
            (false, true) => FusionStatus::OnlyB,
            (false, false) => FusionStatus::Stale,
        };
        if status == FusionStatus::Stale {
            let u = &self.config.uncertainty;
            let mut out = self.prev.unwrap_or(FusedSkeleton {
                skeleton: Skeleton::empty(now),
                confidence: [0.0; NJ],
                sigma_m: [u.max_sigma_m; NJ],
                view_disagreement_m: [None; NJ],
                status: FusionStatus::Stale,
                swapped: self.swapped,
                bone_residual_m: 0.0,
            });
            let elapsed_s = (now.0 - out.skeleton.time.0) as f64 * 1e-9;
            for s in &mut out.sigma_m {
                *s = u.grown_sigma_m(*s, elapsed_s);
            }
            out.skeleton.time = now;
            out.confidence = [0.0; NJ];
            out.status = FusionStatus::Stale;
            return out;
        }
        self.update_swaps(&raw, now);
        let views: [Option<Skeleton>; 2] = [
            raw[0].map(|s| if self.swapped[0] { mirror_swap(&s) } else { s }),
            raw[1].map(|s| if self.swapped[1] { mirror_swap(&s) } else { s }),
        ];
        let mut w = [[0.0f64; NJ]; 2];
        self.weights(&views, &mut w);
        // Weighted mean and output states.
        let mut x = [Vector3::zeros(); NJ];
        let mut wsum = [0.0f64; NJ];
        let mut out = Skeleton::empty(now);
        let mut confidence = [0.0f64; NJ];
        for j in 0..NJ {
            let mut best = TrackingState::NotTracked;
            let mut miss = 1.0;
            for m in 0..2 {
                if let Some(v) = &views[m] {
                    let st = v.states[j];
                    if st.is_usable() {
                        x[j] += v.positions[j].coords * w[m][j];
                        wsum[j] += w[m][j];
                    }
                    best = best.max(st);
                    miss *= 1.0
                        - match st {
                            TrackingState::Tracked => 0.9,
                            TrackingState::Inferred => 0.4,
                            TrackingState::NotTracked => 0.0,
                        };
                }
            }
            out.states[j] = best;
            confidence[j] = 1.0 - miss;
            if wsum[j] > 0.0 {
                x[j] /= wsum[j];
                self.known[j] = true;
            } else if let Some(p) = &self.prev {
                x[j] = p.skeleton.positions[j].coords;
            }
        }
        let mean = x;
        let mut residual = 0.0;
        if !self.initialised {
            if status == FusionStatus::Both {
                self.learn_bones(&x, &views);
            }
        } else {
            residual = self.solve(&mut x, &views, &w);
        }
        for j in 0..NJ {
            out.positions[j] = Point3::from(x[j]);
        }
        let (sigma_m, view_disagreement_m) = self.joint_sigmas(&views, &w, &mean, &x, now);
        let fused = FusedSkeleton {
            skeleton: out,
            confidence,
            sigma_m,
            view_disagreement_m,
            status,
            swapped: self.swapped,
            bone_residual_m: residual,
        };
        self.prev = Some(fused);
        fused
    }

    /// σ of every joint ([`crate::uncertainty`]): from the views that report it, their
    /// weights and disagreement, the bone-constraint shift `|x − x̄|`, or grown from when it
    /// was last seen.
    fn joint_sigmas(
        &mut self,
        views: &[Option<Skeleton>; 2],
        w: &[[f64; NJ]; 2],
        mean: &[Vector3; NJ],
        x: &[Vector3; NJ],
        now: TimeNs,
    ) -> ([f64; NJ], [Option<f64>; NJ]) {
        let u = self.config.uncertainty;
        let mut sigma = [u.max_sigma_m; NJ];
        let mut disagreement = [None; NJ];
        for j in 0..NJ {
            let mut s = [0.0f64; 2];
            let mut p = [Point3::origin(); 2];
            let mut usable = [false; 2];
            for m in 0..2 {
                if let Some(v) = &views[m]
                    && v.states[j].is_usable()
                {
                    usable[m] = true;
                    p[m] = v.positions[j];
                    let age_s = (now.0 - v.time.0).max(0) as f64 * 1e-9;
                    s[m] = u.view_sigma_m(
                        v.states[j],
                        &p[m],
                        self.sensor_in_world[m].as_ref(),
                        self.calibration_sigma_m[m],
                        age_s,
                    );
                }
            }
            let data_sigma = match usable {
                [true, true] => {
                    let d = (p[0] - p[1]).norm();
                    disagreement[j] = Some(d);
                    Some(u.two_view_sigma_m([w[0][j], w[1][j]], s, d))
                }
                [true, false] => Some(u.one_view_sigma_m(s[0])),
                [false, true] => Some(u.one_view_sigma_m(s[1])),
                [false, false] => None,
            };
            let shift_m = (x[j] - mean[j]).norm();
            sigma[j] = match data_sigma {
                Some(d) => {
                    let v = u.with_shift(d, shift_m);
                    self.last_seen[j] = (now.0, v);
                    v
                }
                None => {
                    let (t, last) = self.last_seen[j];
                    if t == i64::MIN {
                        u.max_sigma_m
                    } else {
                        let grown = u.grown_sigma_m(last, (now.0 - t) as f64 * 1e-9);
                        u.with_shift(grown, shift_m)
                    }
                }
            };
        }
        (sigma, disagreement)
    }

    fn update_swaps(&mut self, raw: &[Option<Skeleton>; 2], now: TimeNs) {
        let ratio = self.config.swap_ratio;
        let (Some(a), Some(b)) = (&raw[0], &raw[1]) else {
            // One view: no cross-view evidence; keep its flag.
            return;
        };
        let (straight, cross, n) = swap_costs(b, a);
        if n < 2 {
            return;
        }
        // Evidence must be clear in absolute terms too: crossing has to save at least
        // `swap_min_gain_m` per pair (noise alone can reorder nearly coincident pairs).
        let clear = (straight - cross).abs() >= self.config.swap_min_gain_m * n as f64;
        if !clear {
            return;
        }
        if straight < ratio * cross {
            // The views agree: both labelled as the SDK said.
            self.swapped = [false, false];
        } else if cross < ratio * straight {
            // The views disagree: one of them is swapped. The previous fused skeleton, if
            // recent, tells which; otherwise the view with fewer tracked joints.
            let ref_age_ns = (self.config.swap_reference_max_age_s * 1e9) as i64;
            let reference = self
                .prev
                .filter(|p| {
                    p.status != FusionStatus::Stale
                        && (now.0 - p.skeleton.time.0).abs() <= ref_age_ns
                })
                .map(|p| p.skeleton);
            let b_is_swapped = match reference.map(|r| (swap_costs(a, &r), swap_costs(b, &r))) {
                Some(((sa, _, na), (sb, _, nb))) if na >= 2 && nb >= 2 => sb > sa,
                _ => {
                    let tracked = |s: &Skeleton| {
                        s.states
                            .iter()
                            .filter(|s| **s == TrackingState::Tracked)
                            .count()
                    };
                    tracked(b) <= tracked(a)
                }
            };
            self.swapped = if b_is_swapped {
                [false, true]
            } else {
                [true, false]
            };
        }
    }

    fn weights(&self, views: &[Option<Skeleton>; 2], w: &mut [[f64; NJ]; 2]) {
        let h = self.prior_high;
        for j in 0..NJ {
            let ua = views[0].as_ref().is_some_and(|v| v.states[j].is_usable());
            let ub = views[1].as_ref().is_some_and(|v| v.states[j].is_usable());
            match (&views[0], &views[1]) {
                (Some(va), Some(vb)) if ua && ub => {
                    // Nearest joint not within two bones, usable in both views.
                    let (mut best_d, mut best_k) = (f64::INFINITY, usize::MAX);
                    for v in [va, vb] {
                        for k in 0..NJ {
                            if self.near_mask[j] & (1 << k) != 0
                                || !va.states[k].is_usable()
                                || !vb.states[k].is_usable()
                            {
                                continue;
                            }
                            let d = (v.positions[j] - v.positions[k]).norm_squared();
                            if d < best_d {
                                best_d = d;
                                best_k = k;
                            }
                        }
                    }
                    let (da, db) = if best_k == usize::MAX {
                        (1.0, 1.0)
                    } else {
                        (
                            (va.positions[j] - va.positions[best_k]).norm(),
                            (vb.positions[j] - vb.positions[best_k]).norm(),
                        )
                    };
                    let ca = va.states[j] == TrackingState::Tracked;
                    let cb = vb.states[j] == TrackingState::Tracked;
                    let (pa, pb) = match (ca, cb) {
                        (true, false) => (h, 1.0 - h),
                        (false, true) => (1.0 - h, h),
                        _ => (0.5, 0.5),
                    };
                    let sum = da + db;
                    let (fa, fb) = if sum > 0.0 {
                        (da / sum, db / sum)
                    } else {
                        (0.5, 0.5)
                    };
                    let p8 = |v: f64| {
                        let v2 = v * v;
                        let v4 = v2 * v2;
                        v4 * v4
                    };
                    let (ra, rb) = (p8(pa * fa), p8(pb * fb));
                    let r = ra + rb;
                    let wa = if r > 0.0 { ra / r } else { 0.5 };
                    w[0][j] = wa;
                    w[1][j] = 1.0 - wa;
                }
                _ => {
                    w[0][j] = if ua { 1.0 } else { 0.0 };
                    w[1][j] = if ub { 1.0 } else { 0.0 };
                }
            }
        }
    }

    fn learn_bones(&mut self, x: &[Vector3; NJ], views: &[Option<Skeleton>; 2]) {
        let tracked = |j: usize| {
            views.iter().any(|v| {
                v.as_ref()
                    .is_some_and(|v| v.states[j] == TrackingState::Tracked)
            })
        };
        for (b, (s, e)) in KINECT_V2_BONES.iter().enumerate() {
            let (s, e) = (s.index(), e.index());
            if !self.config.constrain_hand_tips && is_tip_bone(b) {
                continue;
            }
            if tracked(s) && tracked(e) && self.init_counts[b] < MAX_INIT_FRAMES {
                self.init_samples[b][self.init_counts[b]] = (x[s] - x[e]).norm();
                self.init_counts[b] += 1;
            }
        }
        self.init_seen += 1;
        if self.init_seen >= self.config.init_frames {
            let min_count = self.config.init_frames.div_ceil(2);
            for b in 0..NB {
                let n = self.init_counts[b];
                if n >= min_count {
                    let buf = &mut self.init_samples[b][..n];
                    buf.sort_by(f64::total_cmp);
                    let med = if n % 2 == 1 {
                        buf[n / 2]
                    } else {
                        0.5 * (buf[n / 2 - 1] + buf[n / 2])
                    };
                    if med > 1e-6 {
                        self.bone_len_m[b] = med;
                        self.bone_active[b] = true;
                    }
                }
            }
            self.initialised = true;
        }
    }

    /// C(x) over the bones usable now.
    fn constraint(&self, x: &[Vector3; NJ], active: &[bool; NB]) -> f64 {
        let mut c = 0.0;
        for (b, (s, e)) in KINECT_V2_BONES.iter().enumerate() {
            if active[b] {
                let d = (x[s.index()] - x[e.index()]).norm() - self.bone_len_m[b];
                c += d * d;
            }
        }
        c
    }

    fn solve(
        &self,
        x: &mut [Vector3; NJ],
        views: &[Option<Skeleton>; 2],
        w: &[[f64; NJ]; 2],
    ) -> f64 {
        let mut active = [false; NB];
        for (b, (s, e)) in KINECT_V2_BONES.iter().enumerate() {
            active[b] = self.bone_active[b] && self.known[s.index()] && self.known[e.index()];
        }
        let mut grad = [Vector3::zeros(); NJ];
        let mut bx = [Vector3::zeros(); NJ];
        let mut dx = [Vector3::zeros(); NJ];
        let mut x_old = [Vector3::zeros(); NJ];
        let mut c = self.constraint(x, &active);
        let tol2 = self.config.tolerance_m * self.config.tolerance_m;
        // Δx/2 of the SQP step, scaled by the step fraction α.
        let half_step = 0.5 * self.config.constraint_step_fraction;
        for it in 0..self.config.iterations {
            if c < tol2 && it > 0 {
                break;
            }
            // Lambda = grad C.
            grad.iter_mut().for_each(|g| *g = Vector3::zeros());
            for (b, (s, e)) in KINECT_V2_BONES.iter().enumerate() {
                if !active[b] {
                    continue;
                }
                let (s, e) = (s.index(), e.index());
                let d = x[s] - x[e];
                let n = d.norm();
                if n > 1e-12 {
                    let g = d * (2.0 * (1.0 - self.bone_len_m[b] / n));
                    grad[s] += g;
                    grad[e] -= g;
                }
            }
            // B = -grad E.
            for j in 0..NJ {
                let mut v = Vector3::zeros();
                for m in 0..2 {
                    if let Some(view) = &views[m]
                        && w[m][j] > 0.0
                    {
                        v += (view.positions[j].coords - x[j]) * (2.0 * w[m][j]);
                    }
                }
                bx[j] = v;
            }
            let (mut lb, mut ll) = (0.0, 0.0);
            for j in 0..NJ {
                lb += grad[j].dot(&bx[j]);
                ll += grad[j].norm_squared();
            }
            let lambda = if ll > 0.0 {
                (0.5 * lb + c) / (0.5 * ll)
            } else {
                0.0
            };
            for j in 0..NJ {
                dx[j] = (bx[j] - grad[j] * lambda) * half_step;
            }
            if it == 0 {
                for j in 0..NJ {
                    x[j] += dx[j];
                }
                c = self.constraint(x, &active);
            } else {
                x_old.copy_from_slice(&x[..]);
                c = self.line_search(&x_old, c, &grad, &mut dx, x, &active);
            }
        }
        c.max(0.0).sqrt()
    }

    /// Numerical Recipes `lnsrch` on C along `p`; writes the accepted point into `x` and
    /// returns C there.
    fn line_search(
        &self,
        x_old: &[Vector3; NJ],
        f_old: f64,
        g: &[Vector3; NJ],
        p: &mut [Vector3; NJ],
        x: &mut [Vector3; NJ],
        active: &[bool; NB],
    ) -> f64 {
        const ALF: f64 = 1e-4;
        const TOLX: f64 = 1e-12;
        const STPMX: f64 = 100.0;
        let mut sum_x2 = 0.0;
        let mut sum_p2 = 0.0;
        for j in 0..NJ {
            sum_x2 += x_old[j].norm_squared();
            sum_p2 += p[j].norm_squared();
        }
        let stpmax = STPMX * sum_x2.sqrt().max(3.0 * NJ as f64);
        let pn = sum_p2.sqrt();
        if pn > stpmax {
            p.iter_mut().for_each(|v| *v *= stpmax / pn);
        }
        let mut slope = 0.0;
        for j in 0..NJ {
            slope += g[j].dot(&p[j]);
        }
        if slope >= 0.0 {
            // Not a descent direction (rounding at C ≈ 0): keep the point.
            x.copy_from_slice(&x_old[..]);
            return f_old;
        }
        let mut test = 0.0f64;
        for j in 0..NJ {
            for d in 0..3 {
                test = test.max(p[j][d].abs() / x_old[j][d].abs().max(1.0));
            }
        }
        let alamin = TOLX / test.max(1e-300);
        let (mut alam, mut alam2, mut f2) = (1.0f64, 0.0f64, 0.0f64);
        loop {
            for j in 0..NJ {
                x[j] = x_old[j] + p[j] * alam;
            }
            let f = self.constraint(x, active);
            if alam < alamin {
                x.copy_from_slice(&x_old[..]);
                return f_old;
            }
            if f <= f_old + ALF * alam * slope {
                return f;
            }
            let tmplam = if alam == 1.0 {
                -slope / (2.0 * (f - f_old - slope))
            } else {
                let rhs1 = f - f_old - alam * slope;
                let rhs2 = f2 - f_old - alam2 * slope;
                let a = (rhs1 / (alam * alam) - rhs2 / (alam2 * alam2)) / (alam - alam2);
                let b = (-alam2 * rhs1 / (alam * alam) + alam * rhs2 / (alam2 * alam2))
                    / (alam - alam2);
                let t = if a == 0.0 {
                    -slope / (2.0 * b)
                } else {
                    let disc = b * b - 3.0 * a * slope;
                    if disc < 0.0 {
                        0.5 * alam
                    } else if b <= 0.0 {
                        (-b + disc.sqrt()) / (3.0 * a)
                    } else {
                        -slope / (b + disc.sqrt())
                    }
                };
                t.min(0.5 * alam)
            };
            alam2 = alam;
            f2 = f;
            alam = if tmplam.is_finite() {
                tmplam.max(0.1 * alam)
            } else {
                0.1 * alam
            };
        }
    }
}
