//! Online reach prediction from the partial (sensed, fused) hand trajectory.
//!
//! A reach of the hand from rest is modelled as a minimum-jerk movement (Flash & Hogan 1985)
//!
//! ```text
//! p(t) = r + Δ s(τ),   s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵,   τ = clamp((t − t0) / D, 0, 1)
//! ```
//!
//! with the rest point `r`, the displacement `Δ` (the endpoint is `r + Δ`), the onset `t0`
//! and the duration `D` (the arrival time is `t0 + D`). Every tick [`ReachPredictor::observe`]
//! takes the hand sample and:
//! 1. **onset**: while the hand rests, `r` is an anchor that follows it (exponential mean,
//!    [`ANCHOR_GAIN`]) only within `onset_distance_m / 2` and jumps to a hand at rest
//!    elsewhere for [`REST_SAMPLES`] ticks; a reach begins when the hand is farther than
//!    `onset_distance_m` from `r` and faster
//!    than `onset_speed_m_s` (speed over the last [`SPEED_BASELINE`] samples) on two ticks in
//!    a row; the onset sample is the last one within `onset_distance_m / 2` of `r`, and the
//!    buffer then keeps only the [`REST_SAMPLES`] before it (all the fit reads; the reach
//!    has the rest of the buffer before it is thinned);
//! 2. **fit**: on at most [`MAX_FIT_SAMPLES`] samples from [`REST_SAMPLES`] before the onset
//!    to the newest (evenly thinned; the resting samples pin t0), for given `(t0, D)` the
//!    rest point `r` and the displacement `Δ` are linear least squares on `[1, s_i]`
//!    (closed form from Σ s, Σ s², Σ y, Σ s y), with its residual; the first fit of a reach
//!    searches D by golden section over ln D ∈ [ln 0.2 s, ln 8 s] ([`DURATION_RANGE_S`],
//!    [`GOLDEN_ITERATIONS`]) for [`COARSE_ONSETS`] onsets from the traced-back one back by
//!    [`COARSE_ONSET_SPAN_S`] (it lags the true one); every tick then refines (t0, ln D),
//!    warm-started, by up to [`LM_ITERATIONS`] Levenberg–Marquardt steps with r and Δ
//!    projected out (variable projection with Kaufman's Jacobian
//!    `−Δ ⊗ P⊥ ∂s/∂θ`, `∂s/∂τ = 30 τ² (1 − τ)²`);
//! 3. **meeting sphere and endpoint with the spheres as a prior**: recorded reaches start
//!    from a moving hand and curve, so the fit alone extrapolates badly half-way (fitted
//!    durations far too long, endpoints metres off). The prior-pulled endpoint uses instead
//!    the hand's **tangent line** (direction of motion over the last [`TANGENT_WINDOW_S`])
//!    and each sphere as a Gaussian prior on the endpoint (`line_map`): along the line the
//!    prior's coordinate, across it the line and the prior combined, under two hypotheses
//!    (the rest of the path follows the line, or curves). The likelihood of each sphere is
//!    that of the line's sideways miss of its center; the posterior with a uniform prior
//!    names the sphere the person is heading for, its probability is the confidence, and
//!    the named sphere's estimate is `endpoint_with_prior_m` with its σ
//!    (`endpoint_sigma_m`). An exact minimum-jerk reach toward a center passes through it,
//!    so the estimate is that center exactly;
//! 4. **hand-over point**: overlapping spheres form one meeting volume
//!    ([`meeting_volume`]), and within it the line says little about which sphere's part
//!    the hand stops in (the default's upper and lower spheres on each side share x and y;
//!    a hand rising from below passes through the lower one first). The hand-over point is
//!    the posterior mean over the named sphere's volume,
//!    `Σ_{j∈V} w_j e_j / Σ_{j∈V} w_j` (w_j the sphere's posterior weight, e_j its estimate
//!    within its inner half, within `R_MP / 2` of its center), and the volume's posterior
//!    `Σ_{j∈V} w_j / Σ_j w_j` is `volume_confidence` (0 while the hand moves away from the
//!    hand-over point). Disjoint volumes are not mixed (a mean between them would be in
//!    neither);
//! 5. **arrival**: the fit's `t0 + D` while its endpoint is within 3 σ of the prior-pulled
//!    one, else the time to go along the path ([`minimum_jerk_time_to_go`]).
//!
//! No onset is declared before the anchor has seen more than [`REST_SAMPLES`] samples. The
//! reach ends when the hand is slower than `rest_speed_m_s` on four ticks in a row past 80 %
//! of the fitted duration, on 15 ticks in a row anywhere, or once the fitted progress exceeds
//! [`MAX_PROGRESS`]; then the prediction is dropped and the predictor
//! waits for the next onset. A fitted progress past [`MAX_PROGRESS`] while the hand is still
//! faster than `onset_speed_m_s` (and not slowed as above) is no end but a new reach (a short
//! movement before the reach, such as a hand drawn back first): it begins at once at the
//! sample [`MIN_FIT_SAMPLES`] back, so the prediction goes on without a gap. A missing hand sample changes nothing. No allocation: the
//! samples live in a fixed buffer of [`PREDICTOR_CAPACITY`]; a longer reach is thinned (every
//! other sample after the onset dropped).

use handover_core::{Point3, Sphere, Vector3};

use crate::config::PredictiveConfig;

/// Samples kept (about 4.3 s at 30 Hz before a long reach is thinned).
pub const PREDICTOR_CAPACITY: usize = 128;
/// Samples used by one fit, at most.
pub const MAX_FIT_SAMPLES: usize = 32;
/// A reach whose fitted progress exceeds this has ended (the hand may still drift).
pub const MAX_PROGRESS: f64 = 1.3;
/// Meeting spheres considered by the posterior, at most.
pub const MAX_MEETING_SPHERES: usize = 16;
/// Fewest samples since the onset for a fit.
pub const MIN_FIT_SAMPLES: usize = 4;
/// Samples averaged for the rest point.
pub const REST_SAMPLES: usize = 8;
/// Gain of the resting hand's anchor per sample (an exponential mean).
pub const ANCHOR_GAIN: f64 = 0.2;
/// Speed baseline (samples) of the onset and end tests.
pub const SPEED_BASELINE: usize = 3;
/// Onsets of the first fit of a reach: this many, evenly from the traced-back onset back
/// by [`COARSE_ONSET_SPAN_S`] (the traced-back onset lags the true one).
pub const COARSE_ONSETS: usize = 7;
/// Span (s) of the first fit's onsets.
pub const COARSE_ONSET_SPAN_S: f64 = 0.6;
/// Golden-section iterations of the first fit's search over ln D (the bracket shrinks by
/// 0.618 each).
pub const GOLDEN_ITERATIONS: usize = 14;
/// Levenberg–Marquardt iterations of the per-tick refinement (warm-started).
pub const LM_ITERATIONS: usize = 4;
/// Initial relative damping μ of the refinement.
pub const LM_INITIAL_DAMPING: f64 = 1e-3;
/// Largest t0 step (s) of one refinement iteration.
pub const REFINE_ONSET_S: f64 = 0.1;
/// Largest ln D step of one refinement iteration.
pub const REFINE_LN_DURATION: f64 = 0.3;

/// Golden-section search of `f(x).residual` over `[lo, hi]`; the best point seen and its fit.
fn golden(f: impl Fn(f64) -> Fit, lo: f64, hi: f64, iterations: usize) -> (f64, Fit) {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut x0, mut x1) = (lo, hi);
    let mut c = x1 - INV_PHI * (x1 - x0);
    let mut d = x0 + INV_PHI * (x1 - x0);
    let mut fc = f(c);
    let mut fd = f(d);
    for _ in 0..iterations {
        if fc.residual < fd.residual {
            x1 = d;
            d = c;
            fd = fc;
            c = x1 - INV_PHI * (x1 - x0);
            fc = f(c);
        } else {
            x0 = c;
            c = d;
            fc = fd;
            d = x0 + INV_PHI * (x1 - x0);
            fd = f(d);
        }
    }
    if fc.residual < fd.residual {
        (c, fc)
    } else {
        (d, fd)
    }
}
/// Window (s) of the hand's current direction of motion (the tangent of the path).
pub const TANGENT_WINDOW_S: f64 = 0.2;
/// σ (m) of one sensed hand sample for the tangent's direction (the fused hand's noise).
pub const TANGENT_SIGMA_M: f64 = 0.01;
/// Below this speed (m/s) the arrival along the path ([`minimum_jerk_time_to_go`]) uses
/// this speed.
pub const MIN_TANGENT_SPEED_M_S: f64 = 0.05;
/// Sideways σ of the remaining path about the tangent line per metre still to go, when it
/// follows the line (rad, about 6°).
pub const PERPENDICULAR_UNCERTAINTY: f64 = 0.1;
/// Sideways σ per metre still to go when the remaining path curves away from the line.
pub const CURVING_UNCERTAINTY: f64 = 1.0;
/// Prior probability that the remaining path follows the tangent line.
pub const LINE_FOLLOWING_PRIOR: f64 = 0.5;
/// σ per axis of a meeting sphere's endpoint prior, as a fraction of its radius (0.06 m for
/// R_MP = 0.2 m; the recorded hands end 0.03–0.12 m from their points).
pub const SPHERE_PRIOR_SIGMA_FRACTION: f64 = 0.3;

/// The endpoint of a reach toward the sphere center `c` from the hand `p` moving along the
/// tangent line `(u, σ_u)`, with the sphere as a Gaussian prior `N(c, var_p I)` (m²).
///
/// Along the line the line says nothing about where the hand stops, so the estimate takes
/// the prior's coordinate: the foot `f = p + u max(0, (c − p)·u)` of `c` on the line. Across
/// it, two hypotheses with prior weights [`LINE_FOLLOWING_PRIOR`] and its complement: the
/// remaining path **follows the line** (sideways σ²_n = σ² + ((σ_u + k⊥) d)², d = |c − p|,
/// k⊥ = [`PERPENDICULAR_UNCERTAINTY`]) or it **curves** (σ²_w = σ² + (k_w d)²,
/// k_w = [`CURVING_UNCERTAINTY`]). Under each the endpoint is the product of the two
/// Gaussians across the line, `f + (c − f) σ²/(σ² + var_p)`, and the likelihood of the
/// sideways miss `|c − f|` is the 2-D `N(0, (σ² + var_p) I)`. Returns the posterior-weighted
/// endpoint, its σ (m, RMS over the three axes: the prior's along the line, the posterior's
/// across it and the hypotheses' spread) and the log-likelihood of the sphere. Without a
/// line (the hand does not move) the endpoint is `c` and the likelihood that of the curving
/// hypothesis at a miss of |c − p|.
fn line_map(
    p: Point3,
    line: Option<(Vector3, f64, f64)>,
    c: Point3,
    sigma: f64,
    var_p: f64,
) -> (Point3, f64, f64) {
    let rel = c - p;
    let d = rel.norm();
    let gauss2 = |miss2: f64, var: f64| -miss2 / (2.0 * var) - var.ln();
    let Some((u, sigma_u, _)) = line else {
        let var_w = sigma * sigma + (CURVING_UNCERTAINTY * d).powi(2);
        return (c, (3.0 * var_p).sqrt(), gauss2(d * d, var_w + var_p));
    };
    let along = rel.dot(&u).max(0.0);
    let foot = p + u * along;
    let perp = c - foot;
    let miss2 = perp.norm_squared();
    let var_n = sigma * sigma + ((sigma_u + PERPENDICULAR_UNCERTAINTY) * d).powi(2);
    let var_w = sigma * sigma + (CURVING_UNCERTAINTY * d).powi(2);
    let ln_n = LINE_FOLLOWING_PRIOR.ln() + gauss2(miss2, var_n + var_p);
    let ln_w = (1.0 - LINE_FOLLOWING_PRIOR).ln() + gauss2(miss2, var_w + var_p);
    let mx = ln_n.max(ln_w);
    let (a, b) = ((ln_n - mx).exp(), (ln_w - mx).exp());
    let pi = a / (a + b);
    let e_n = foot + perp * (var_n / (var_n + var_p));
    let e_w = foot + perp * (var_w / (var_w + var_p));
    let e = Point3::from(e_n.coords * pi + e_w.coords * (1.0 - pi));
    let post_n = var_n * var_p / (var_n + var_p);
    let post_w = var_w * var_p / (var_w + var_p);
    let spread = pi * (1.0 - pi) * (e_n - e_w).norm_squared();
    (
        e,
        (var_p + 2.0 * (pi * post_n + (1.0 - pi) * post_w) + spread).sqrt(),
        mx + (a + b).ln(),
    )
}

/// The meeting volume of sphere `i`: the spheres connected to it through overlaps
/// (`|c_a − c_b| < r_a + r_b`, transitively), as a bit mask over `spheres` (at most
/// [`MAX_MEETING_SPHERES`]; bit `i` always set).
pub fn meeting_volume(spheres: &[Sphere], i: usize) -> u32 {
    let n = spheres.len().min(MAX_MEETING_SPHERES);
    let mut volume = 1u32 << i;
    loop {
        let before = volume;
        for a in 0..n {
            if before & (1 << a) == 0 {
                continue;
            }
            for (b, s) in spheres.iter().enumerate().take(n) {
                if (spheres[a].center_m - s.center_m).norm() < spheres[a].radius_m + s.radius_m {
                    volume |= 1 << b;
                }
            }
        }
        if volume == before {
            return volume;
        }
    }
}

/// Phases τ searched by [`minimum_jerk_time_to_go`] (evenly in (0, 1)).
pub const TIME_TO_GO_PHASES: usize = 39;

/// Time still to go (s) of a minimum-jerk movement along its path with `remaining_m` still
/// to go, at speed `speed_m_s` changing at `acceleration_m_s2`: at phase τ of a movement of
/// amplitude Δ and duration D, `L = Δ (1 − s(τ))`, `v = Δ s'(τ) / D`, `a = Δ s''(τ) / D²`
/// (s' = 30 τ² (1 − τ)², s'' = 60 τ (1 − τ)(1 − 2τ)), so for a given τ the time to go is
/// `D (1 − τ) = L s'(τ) (1 − τ) / (v (1 − s(τ)))` and the acceleration it implies is
/// `s''(τ) v² (1 − s(τ)) / (L s'(τ)²)`; the τ of [`TIME_TO_GO_PHASES`] whose implied
/// acceleration is nearest the measured one is taken (at τ = ½, the peak speed, the time
/// to go is `1.875 L / v`). The speed is taken as at least [`MIN_TANGENT_SPEED_M_S`].
pub fn minimum_jerk_time_to_go(remaining_m: f64, speed_m_s: f64, acceleration_m_s2: f64) -> f64 {
    let (l, v) = (remaining_m.max(0.0), speed_m_s.max(MIN_TANGENT_SPEED_M_S));
    if l <= 0.0 {
        return 0.0;
    }
    let mut best = (f64::INFINITY, 0.0);
    for k in 1..=TIME_TO_GO_PHASES {
        let tau = k as f64 / (TIME_TO_GO_PHASES + 1) as f64;
        let s = minimum_jerk_fraction(tau);
        let s1 = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau);
        let s2 = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau);
        let a = s2 * v * v * (1.0 - s) / (l * s1 * s1);
        let miss = (a - acceleration_m_s2).abs();
        if miss < best.0 {
            best = (miss, l * s1 * (1.0 - tau) / (v * (1.0 - s)));
        }
    }
    best.1
}

/// Shortest and longest reach duration (s) searched.
pub const DURATION_RANGE_S: (f64, f64) = (0.2, 8.0);

/// The minimum-jerk position fraction `s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵`, τ clamped to [0, 1].
pub fn minimum_jerk_fraction(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// What the predictor says about the current reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachPrediction {
    /// Fitted onset t0 (s, on the input clock).
    pub onset_s: f64,
    /// Rest point r before the reach (m, world).
    pub start_m: Point3,
    /// Predicted endpoint r + Δ of the minimum-jerk fit alone (m, world).
    pub endpoint_m: Point3,
    /// The endpoint with the meeting spheres as a prior (m, world): the named sphere's
    /// estimate from the hand's tangent line with the sphere as a Gaussian prior
    /// (`N(c, (SPHERE_PRIOR_SIGMA_FRACTION R)² I)`; module docs, step 3).
    pub endpoint_with_prior_m: Point3,
    /// How wrong `endpoint_with_prior_m` may be (m) if the named sphere is the right one (the
    /// confidence says how likely that is): its σ as an RMS over the three axes,
    /// `√E|e − e_true|²` under the model of `line_map`; infinite without a sphere.
    pub endpoint_sigma_m: f64,
    /// Predicted arrival time (s, on the input clock): the fit's t0 + D, or, when the fitted
    /// endpoint is more than 3 `endpoint_sigma_m` from `endpoint_with_prior_m` (the reach is
    /// not a minimum-jerk one from rest), the time to go along the path to it from the
    /// hand's speed and its change ([`minimum_jerk_time_to_go`]).
    pub arrival_s: f64,
    /// Fitted duration D (s).
    pub duration_s: f64,
    /// Progress (t − t0) / D at the last sample (may exceed 1).
    pub progress: f64,
    /// RMS residual of the fit (m).
    pub rms_residual_m: f64,
    /// The meeting sphere the person is heading for (index into the workspace's).
    pub meeting_sphere: Option<usize>,
    /// Posterior probability (0–1) of `meeting_sphere`.
    pub confidence: f64,
    /// Posterior probability (0–1) of the named sphere's meeting volume: the sum over the
    /// spheres connected to `meeting_sphere` by overlaps ([`meeting_volume`]), at least
    /// `confidence`; 0 without a sphere, and 0 while the hand's direction of motion (over the
    /// last [`TANGENT_WINDOW_S`]) points away from `target_m` (`(target − p)·u ≤ 0`: the hand
    /// is not reaching for it).
    pub volume_confidence: f64,
    /// The predicted hand-over point (m, world): the posterior mean, over the spheres of the
    /// named sphere's meeting volume, of each sphere's endpoint estimate within half its
    /// radius of its center (module docs, step 4); the fitted endpoint without a sphere.
    pub target_m: Point3,
}

/// The online reach predictor (module docs). Explicit state, no allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachPredictor {
    times_s: [f64; PREDICTOR_CAPACITY],
    points: [Point3; PREDICTOR_CAPACITY],
    len: usize,
    onset: Option<usize>,
    rest: Point3,
    fast_ticks: u32,
    slow_ticks: u32,
    /// The resting hand's anchor (m, world).
    anchor: Option<Point3>,
    /// Samples since the anchor was set (an onset needs more than [`REST_SAMPLES`]).
    rest_ticks: u32,
    /// The last fit's (t0, ln D), the next fit's start.
    warm: Option<(f64, f64)>,
    prediction: Option<ReachPrediction>,
    /// Reaches begun since the predictor was made or reset (a reach begun at once after
    /// another, without a rest between, counts too).
    reaches_begun: u64,
}

impl Default for ReachPredictor {
    fn default() -> Self {
        Self {
            times_s: [0.0; PREDICTOR_CAPACITY],
            points: [Point3::origin(); PREDICTOR_CAPACITY],
            len: 0,
            onset: None,
            rest: Point3::origin(),
            fast_ticks: 0,
            slow_ticks: 0,
            anchor: None,
            rest_ticks: 0,
            warm: None,
            prediction: None,
            reaches_begun: 0,
        }
    }
}

/// The best fit of one `(t0, D)`: residual, Σ s, Σ s², r and Δ.
#[derive(Debug, Clone, Copy)]
struct Fit {
    /// Least-squares residual (m²) of the best (r, Δ).
    residual: f64,
    /// Σ s, Σ s².
    s1: f64,
    s2: f64,
    /// The best rest point and displacement (m, relative to the reference point).
    r: Vector3,
    delta: Vector3,
}

impl ReachPredictor {
    /// The current prediction (`None` while the hand rests or too early in a reach).
    pub fn prediction(&self) -> Option<&ReachPrediction> {
        self.prediction.as_ref()
    }

    /// True between a detected onset and the end of the reach.
    pub fn reaching(&self) -> bool {
        self.onset.is_some()
    }

    /// The number of reaches begun since the predictor was made or reset: it changes at every
    /// onset, also when a reach begins at once after another without a rest between (then
    /// [`ReachPredictor::reaching`] stays true across the two), so per-reach state kept
    /// outside the predictor can tell one reach from the next.
    pub fn reaches_begun(&self) -> u64 {
        self.reaches_begun
    }

    /// Mean speed (m/s) of the hand over the last `n` sample intervals,
    /// `|p_last − p_{last−n}| / (t_last − t_{last−n})`; `None` with fewer samples (or when a
    /// long reach was thinned so that they are not consecutive ticks any more, the interval
    /// is still the true one).
    pub fn mean_speed_m_s(&self, n: usize) -> Option<f64> {
        if n == 0 || self.len <= n {
            return None;
        }
        let (i, j) = (self.len - 1, self.len - 1 - n);
        let dt = self.times_s[i] - self.times_s[j];
        (dt > 0.0).then(|| (self.points[i] - self.points[j]).norm() / dt)
    }

    /// Mean velocity (m/s, world) of the hand over the last `n` sample intervals,
    /// `(p_last − p_{last−n}) / (t_last − t_{last−n})`; `None` as for
    /// [`ReachPredictor::mean_speed_m_s`] (whose value is this one's norm).
    pub fn mean_velocity_m_s(&self, n: usize) -> Option<Vector3> {
        if n == 0 || self.len <= n {
            return None;
        }
        let (i, j) = (self.len - 1, self.len - 1 - n);
        let dt = self.times_s[i] - self.times_s[j];
        (dt > 0.0).then(|| (self.points[i] - self.points[j]) / dt)
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The hand's direction of motion over the last [`TANGENT_WINDOW_S`]: the unit vector,
    /// its angular σ (rad, `√2 σ / |displacement|`, at most 10) and the mean speed (m/s);
    /// `None` without motion.
    fn tangent(&self, sigma: f64) -> Option<(Vector3, f64, f64)> {
        let i = self.len.checked_sub(1)?;
        let t_now = self.times_s[i];
        let mut j = i;
        while j > 0 && t_now - self.times_s[j] < TANGENT_WINDOW_S - 1e-9 {
            j -= 1;
        }
        let disp = self.points[i] - self.points[j];
        let n = disp.norm();
        let dt = t_now - self.times_s[j];
        (n > 1e-9 && dt > 0.0).then(|| (disp / n, (2.0f64.sqrt() * sigma / n).min(10.0), n / dt))
    }

    /// The hand's speed along its path over the newer half of [`TANGENT_WINDOW_S`] and the
    /// rate of change of that speed between the two halves (m/s, m/s²); `None` without
    /// enough samples.
    fn speed_and_acceleration(&self) -> Option<(f64, f64)> {
        let i = self.len.checked_sub(1)?;
        let t_now = self.times_s[i];
        let mut j = i;
        while j > 0 && t_now - self.times_s[j] < TANGENT_WINDOW_S - 1e-9 {
            j -= 1;
        }
        let half = 0.5 * (t_now - self.times_s[j]);
        let mut k = i;
        while k > j && t_now - self.times_s[k] < half - 1e-9 {
            k -= 1;
        }
        let (d1, d2) = (self.times_s[k] - self.times_s[j], t_now - self.times_s[k]);
        if d1 <= 0.0 || d2 <= 0.0 {
            return None;
        }
        let v1 = (self.points[k] - self.points[j]).norm() / d1;
        let v2 = (self.points[i] - self.points[k]).norm() / d2;
        Some((v2, (v2 - v1) / (0.5 * (d1 + d2))))
    }

    fn speed_m_s(&self) -> Option<f64> {
        let n = self.len;
        if n <= SPEED_BASELINE {
            return None;
        }
        let (i, j) = (n - 1, n - 1 - SPEED_BASELINE);
        let dt = self.times_s[i] - self.times_s[j];
        (dt > 0.0).then(|| (self.points[i] - self.points[j]).norm() / dt)
    }

    fn push(&mut self, t_s: f64, p: Point3) {
        if self.len == PREDICTOR_CAPACITY {
            match self.onset {
                // Resting: keep the newest samples only.
                None => {
                    let keep = REST_SAMPLES + SPEED_BASELINE;
                    let from = self.len - keep;
                    self.times_s.copy_within(from..self.len, 0);
                    self.points.copy_within(from..self.len, 0);
                    self.len = keep;
                }
                // A long reach: drop every other sample after the onset.
                Some(o) => {
                    let mut w = o + 1;
                    let mut r = o + 2;
                    while r < self.len {
                        self.times_s[w] = self.times_s[r];
                        self.points[w] = self.points[r];
                        w += 1;
                        r += 2;
                    }
                    self.len = w;
                }
            }
        }
        self.times_s[self.len] = t_s;
        self.points[self.len] = p;
        self.len += 1;
    }

    /// Begins a reach at the sample `o` from the rest point `rest` (the next fit searches
    /// afresh). Keeps only the [`REST_SAMPLES`] before the onset (all the fit reads): an
    /// onset found in a nearly full buffer would otherwise leave fewer than
    /// [`MIN_FIT_SAMPLES`] after it once the reach's thinning starts, and the predictor would
    /// never fit (nor see the reach end).
    fn start_reach(&mut self, o: usize, rest: Point3) {
        let from = o.saturating_sub(REST_SAMPLES);
        if from > 0 {
            self.times_s.copy_within(from..self.len, 0);
            self.points.copy_within(from..self.len, 0);
            self.len -= from;
        }
        self.rest = rest;
        self.onset = Some(o - from);
        self.slow_ticks = 0;
        self.warm = None;
        self.reaches_begun += 1;
    }

    /// Feeds the hand sample of time `t_s` (s; `None` = no usable hand this tick) and updates
    /// the prediction against `meeting_spheres`. Samples must come in time order (an older
    /// or equal time is ignored).
    pub fn observe(
        &mut self,
        t_s: f64,
        hand: Option<Point3>,
        meeting_spheres: &[Sphere],
        config: &PredictiveConfig,
    ) -> Option<&ReachPrediction> {
        let Some(p) = hand.filter(|h| h.coords.iter().all(|x| x.is_finite())) else {
            return self.prediction.as_ref();
        };
        if !t_s.is_finite() || (self.len > 0 && t_s <= self.times_s[self.len - 1]) {
            return self.prediction.as_ref();
        }
        self.push(t_s, p);
        let speed = self.speed_m_s();
        match self.onset {
            None => {
                // The resting hand: an anchor that follows the hand only within half the
                // onset distance (a slow reach cannot drag it along), and jumps to a hand that
                // has come to rest elsewhere.
                let anchor = *self.anchor.get_or_insert(p);
                let off = (p - anchor).norm();
                let slow = speed.is_some_and(|v| v < config.rest_speed_m_s);
                self.slow_ticks = if slow { self.slow_ticks + 1 } else { 0 };
                if off < 0.5 * config.onset_distance_m {
                    self.anchor = Some(anchor + (p - anchor) * ANCHOR_GAIN);
                } else if self.slow_ticks as usize >= REST_SAMPLES {
                    self.anchor = Some(p);
                    self.rest_ticks = 0;
                }
                let rest = anchor;
                let away = off > config.onset_distance_m;
                let fast = speed.is_some_and(|v| v > config.onset_speed_m_s);
                self.fast_ticks = if away && fast { self.fast_ticks + 1 } else { 0 };
                self.rest_ticks += 1;
                if self.fast_ticks >= 2 && self.rest_ticks as usize > REST_SAMPLES {
                    // Trace back to the last sample near the resting hand.
                    let mut o = self.len - 1;
                    while o > 0 && (self.points[o] - rest).norm() > 0.5 * config.onset_distance_m {
                        o -= 1;
                    }
                    self.start_reach(o, rest);
                } else {
                    self.rest = rest;
                    self.prediction = None;
                    return None;
                }
            }
            Some(o) => {
                let slow = speed.is_some_and(|v| v < config.rest_speed_m_s);
                self.slow_ticks = if slow { self.slow_ticks + 1 } else { 0 };
                let late = self.prediction.is_some_and(|p| p.progress >= 0.8);
                let over = self.prediction.is_some_and(|p| p.progress >= MAX_PROGRESS);
                let stopped = late && self.slow_ticks >= 4 || self.slow_ticks >= 15;
                let moving = speed.is_some_and(|v| v > config.onset_speed_m_s);
                if over && !stopped && moving && self.len - o >= MIN_FIT_SAMPLES {
                    // The fitted reach is over but the hand still moves fast (a short
                    // movement before the reach, or a reach that changed its mind): a new
                    // reach begins here, at once, with its first fit on the last
                    // `MIN_FIT_SAMPLES` samples (no rest to wait for).
                    let o = self.len - MIN_FIT_SAMPLES;
                    self.start_reach(o, self.points[o]);
                } else if (stopped || over) && self.len - o >= MIN_FIT_SAMPLES {
                    // The reach has ended: wait for the next one.
                    self.onset = None;
                    self.fast_ticks = 0;
                    self.slow_ticks = 0;
                    self.anchor = Some(p);
                    self.rest_ticks = 0;
                    self.prediction = None;
                    return None;
                }
            }
        }
        self.prediction = self.fit(meeting_spheres, config);
        self.prediction.as_ref()
    }

    /// The fit of module docs steps 2–4 on the samples since the onset.
    fn fit(&mut self, spheres: &[Sphere], config: &PredictiveConfig) -> Option<ReachPrediction> {
        let o = self.onset?;
        let n = self.len - o;
        if n < MIN_FIT_SAMPLES {
            return None;
        }
        // Evenly thinned indices from `REST_SAMPLES` before the onset (they pin t0: the hand
        // was still there) to the newest.
        let first = o.saturating_sub(REST_SAMPLES);
        let stride = (self.len - first).div_ceil(MAX_FIT_SAMPLES).max(1);
        let mut idx = [0usize; MAX_FIT_SAMPLES + 1];
        let mut m = 0;
        let mut i = self.len - 1;
        loop {
            idx[m] = i;
            m += 1;
            if i < first + stride || m == MAX_FIT_SAMPLES {
                break;
            }
            i -= stride;
        }
        // y relative to the traced rest point (for conditioning); r and Δ are both fitted:
        // p_i = r + Δ s_i is linear in them for a given (t0, D).
        let reference = self.rest;
        let n_f = m as f64;
        let (mut syy, mut y1) = (0.0, Vector3::zeros());
        for &k in &idx[..m] {
            let y = self.points[k] - reference;
            syy += y.norm_squared();
            y1 += y;
        }
        let eval = |t0: f64, duration: f64| -> Fit {
            let (mut s1, mut s2, mut sy) = (0.0, 0.0, Vector3::zeros());
            for &k in &idx[..m] {
                let s = minimum_jerk_fraction((self.times_s[k] - t0) / duration);
                s1 += s;
                s2 += s * s;
                sy += (self.points[k] - reference) * s;
            }
            let det = n_f * s2 - s1 * s1;
            let (r, delta) = if det > 1e-12 {
                let delta = (sy * n_f - y1 * s1) / det;
                ((y1 - delta * s1) / n_f, delta)
            } else {
                (y1 / n_f, Vector3::zeros())
            };
            Fit {
                residual: syy - r.dot(&y1) - delta.dot(&sy),
                s1,
                s2,
                r,
                delta,
            }
        };
        let t_onset = self.times_s[o];
        let (lo, hi) = (DURATION_RANGE_S.0.ln(), DURATION_RANGE_S.1.ln());
        let mut best = match self.warm {
            // Warm start: the previous tick's (t0, ln D).
            Some((t0, ln_d)) => (t0, ln_d, eval(t0, ln_d.exp())),
            // First fit of this reach: a coarse grid of onsets, each with a search over D.
            None => {
                let mut best: Option<(f64, f64, Fit)> = None;
                for k in 0..COARSE_ONSETS {
                    let t0 = t_onset - COARSE_ONSET_SPAN_S * k as f64 / (COARSE_ONSETS - 1) as f64;
                    let (ln_d, f) = golden(|x| eval(t0, x.exp()), lo, hi, GOLDEN_ITERATIONS);
                    if best.is_none_or(|b| f.residual < b.2.residual) {
                        best = Some((t0, ln_d, f));
                    }
                }
                best?
            }
        };
        // Local refinement: Levenberg–Marquardt on (t0, ln D) with r and Δ projected out
        // (variable projection, Kaufman's Jacobian J = −Δ ⊗ P⊥ ∂s/∂θ).
        let mut mu = LM_INITIAL_DAMPING;
        for _ in 0..LM_ITERATIONS {
            let (t0, ln_d, f) = best;
            let duration = ln_d.exp();
            let det = n_f * f.s2 - f.s1 * f.s1;
            if det <= 1e-12 {
                break;
            }
            // Σ g_a g_b, Σ g_a, Σ s g_a, Σ g_a (res·Δ) for a, b ∈ {t0, ln D}.
            let (mut gg, mut g1, mut sg, mut gr) = ([0.0; 3], [0.0; 2], [0.0; 2], [0.0; 2]);
            for &k in &idx[..m] {
                let tau = (self.times_s[k] - t0) / duration;
                if !(0.0..=1.0).contains(&tau) {
                    continue;
                }
                let sv = minimum_jerk_fraction(tau);
                let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau);
                let g = [-ds / duration, -ds * tau];
                let res = (self.points[k] - reference) - f.r - f.delta * sv;
                let rd = res.dot(&f.delta);
                gg[0] += g[0] * g[0];
                gg[1] += g[0] * g[1];
                gg[2] += g[1] * g[1];
                for a in 0..2 {
                    g1[a] += g[a];
                    sg[a] += sv * g[a];
                    gr[a] += g[a] * rd;
                }
            }
            // g_aᵀ P⊥ g_b with (XᵀX)⁻¹ = [[s2, −s1], [−s1, n]] / det.
            let proj = |a: usize, b: usize| {
                (g1[a] * (f.s2 * g1[b] - f.s1 * sg[b]) + sg[a] * (-f.s1 * g1[b] + n_f * sg[b]))
                    / det
            };
            let d2 = f.delta.norm_squared();
            let h00 = d2 * (gg[0] - proj(0, 0));
            let h01 = d2 * (gg[1] - proj(0, 1));
            let h11 = d2 * (gg[2] - proj(1, 1));
            let mut improved = false;
            for _ in 0..4 {
                let (a00, a11) = (h00 * (1.0 + mu) + 1e-12, h11 * (1.0 + mu) + 1e-12);
                let dd = a00 * a11 - h01 * h01;
                if dd.abs() < 1e-24 {
                    break;
                }
                let step_t0 = (a11 * gr[0] - h01 * gr[1]) / dd;
                let step_ln = (-h01 * gr[0] + a00 * gr[1]) / dd;
                let nt0 = t0 + step_t0.clamp(-REFINE_ONSET_S, REFINE_ONSET_S);
                let nln =
                    (ln_d + step_ln.clamp(-REFINE_LN_DURATION, REFINE_LN_DURATION)).clamp(lo, hi);
                let nf = eval(nt0, nln.exp());
                if nf.residual < f.residual {
                    best = (nt0, nln, nf);
                    mu *= 0.3;
                    improved = true;
                    break;
                }
                mu *= 10.0;
            }
            if !improved {
                break;
            }
        }
        self.warm = Some((best.0, best.1));
        let f = best.2;
        let (t0, duration) = (best.0, best.1.exp());
        if f.s2 <= 1e-12 {
            return None;
        }
        let r = reference + f.r;
        let endpoint = r + f.delta;
        let t_now = self.times_s[self.len - 1];
        // Meeting-sphere posterior (log-sum-exp for stability).
        let progress = (t_now - t0) / duration;
        // Meeting spheres: the tangent line against each sphere as a prior (`line_map`).
        let p_now = self.points[self.len - 1];
        let line = self.tangent(TANGENT_SIGMA_M);
        let mut maps = [(Point3::origin(), 0.0, f64::NEG_INFINITY); MAX_MEETING_SPHERES];
        let count = spheres.len().min(MAX_MEETING_SPHERES);
        for (i, s) in spheres.iter().take(count).enumerate() {
            let var_p = (SPHERE_PRIOR_SIGMA_FRACTION * s.radius_m).powi(2);
            maps[i] = line_map(p_now, line, s.center_m, config.sample_sigma_m, var_p);
        }
        // Posterior over the spheres (uniform prior, log-sum-exp for stability).
        let max_ll = maps[..count]
            .iter()
            .map(|m| m.2)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        let mut best_sphere: Option<(usize, f64)> = None;
        for (i, m) in maps.iter().enumerate().take(count) {
            let w = (m.2 - max_ll).exp();
            if !w.is_finite() {
                continue;
            }
            total += w;
            if best_sphere.is_none_or(|(_, bw)| w > bw) {
                best_sphere = Some((i, w));
            }
        }
        let (meeting_sphere, confidence, endpoint_with_prior, endpoint_sigma) = match best_sphere {
            Some((i, w)) if total > 0.0 && total.is_finite() => {
                (Some(i), w / total, maps[i].0, maps[i].1)
            }
            _ => (None, 0.0, endpoint, f64::INFINITY),
        };
        // Arrival: the fit's, unless its endpoint is more than 3 σ from the prior-pulled one
        // (the reach is not a minimum-jerk one from rest); then the minimum-jerk phase along
        // the path that matches the distance still to go, the speed and its change
        // (`minimum_jerk_time_to_go`).
        let fit_consistent = (endpoint - endpoint_with_prior).norm() <= 3.0 * endpoint_sigma;
        let arrival_s = match self.speed_and_acceleration() {
            Some((v, a)) if !fit_consistent && meeting_sphere.is_some() => {
                t_now + minimum_jerk_time_to_go((endpoint_with_prior - p_now).norm(), v, a)
            }
            _ => t0 + duration,
        };
        // Hand-over point: the posterior mean over the named sphere's meeting volume of each
        // sphere's estimate within its inner half.
        let (target, volume_confidence) = match meeting_sphere {
            Some(i) => {
                let volume = meeting_volume(&spheres[..count], i);
                let (mut acc, mut w_volume) = (Vector3::zeros(), 0.0);
                for (j, (s, m)) in spheres.iter().zip(&maps).enumerate().take(count) {
                    let w = (m.2 - max_ll).exp();
                    if volume & (1 << j) == 0 || !w.is_finite() {
                        continue;
                    }
                    let off = m.0 - s.center_m;
                    let lim = 0.5 * s.radius_m;
                    let inner = if off.norm() > lim {
                        s.center_m + off * (lim / off.norm())
                    } else {
                        m.0
                    };
                    acc += inner.coords * w;
                    w_volume += w;
                }
                let target = Point3::from(acc / w_volume);
                // A hand moving away from the hand-over point is not reaching for it.
                let approaching = line.is_none_or(|(u, _, _)| (target - p_now).dot(&u) > 0.0);
                (target, if approaching { w_volume / total } else { 0.0 })
            }
            None => (endpoint, 0.0),
        };
        Some(ReachPrediction {
            onset_s: t0,
            start_m: r,
            endpoint_m: endpoint,
            endpoint_with_prior_m: endpoint_with_prior,
            arrival_s,
            endpoint_sigma_m: endpoint_sigma,
            duration_s: duration,
            progress,
            rms_residual_m: (f.residual.max(0.0) / m as f64).sqrt(),
            meeting_sphere,
            confidence,
            volume_confidence,
            target_m: target,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Workspace;

    /// Feeds a minimum-jerk reach from `start` to `end` of `duration` s after `rest_s` of
    /// rest, at 30 Hz with optional deterministic noise; returns the prediction at each
    /// fraction of the reach in `at`.
    fn run_reach(
        start: Point3,
        end: Point3,
        duration: f64,
        noise_m: f64,
        at: &[f64],
    ) -> Vec<Option<ReachPrediction>> {
        run_reach_after_rest(start, end, duration, noise_m, at, 0.5)
    }

    /// [`run_reach`] after `rest_s` of rest.
    fn run_reach_after_rest(
        start: Point3,
        end: Point3,
        duration: f64,
        noise_m: f64,
        at: &[f64],
        rest_s: f64,
    ) -> Vec<Option<ReachPrediction>> {
        let ws = Workspace::default();
        let cfg = PredictiveConfig::default();
        let mut pr = ReachPredictor::default();
        let mut out = vec![None; at.len()];
        let mut k = 0u64;
        // A fixed pseudo-random sequence (no RNG dependency needed).
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut noise = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * noise_m
        };
        loop {
            let t = k as f64 / 30.0;
            if t > rest_s + duration + 0.5 {
                break;
            }
            let s = minimum_jerk_fraction((t - rest_s) / duration);
            let p = start + (end - start) * s + Vector3::new(noise(), noise(), noise());
            pr.observe(t, Some(p), &ws.meeting_spheres, &cfg);
            for (f, o) in at.iter().zip(out.iter_mut()) {
                let tf = rest_s + f * duration;
                if t <= tf && tf < t + 1.0 / 30.0 {
                    *o = pr.prediction().copied();
                }
            }
            k += 1;
        }
        out
    }

    #[test]
    fn the_fraction_is_the_closed_form_with_zero_end_speeds() {
        assert_eq!(minimum_jerk_fraction(0.0), 0.0);
        assert_eq!(minimum_jerk_fraction(1.0), 1.0);
        assert!((minimum_jerk_fraction(0.5) - 0.5).abs() < 1e-15);
        assert_eq!(minimum_jerk_fraction(-1.0), 0.0);
        assert_eq!(minimum_jerk_fraction(2.0), 1.0);
        // Speed at the ends is 0 and the peak 1.875 at τ = 1/2 (finite differences).
        let h = 1e-6;
        let ds = |t: f64| (minimum_jerk_fraction(t + h) - minimum_jerk_fraction(t - h)) / (2.0 * h);
        assert!(ds(h).abs() < 1e-5);
        assert!((ds(0.5) - 1.875).abs() < 1e-6);
    }

    #[test]
    fn an_exact_minimum_jerk_reach_is_recovered_at_half_way() {
        let ws = Workspace::default();
        for (i, s) in ws.meeting_spheres.iter().enumerate() {
            let c = s.center_m;
            let start = Point3::new(0.95, c.y + c.y.signum() * 0.15, 0.12);
            for (end, duration) in [(c, 1.2), (c + Vector3::new(0.03, 0.05, -0.04), 0.8)] {
                let p = run_reach(start, end, duration, 0.0, &[0.5, 0.75]);
                for q in p {
                    let q = q.expect("a prediction");
                    // The fit alone: the exact endpoint and arrival (0.5 s of rest first).
                    let e = (q.endpoint_m - end).norm();
                    assert!(e < 1e-3, "{i}: endpoint off by {e} m");
                    let a = q.arrival_s - (0.5 + duration);
                    assert!(a.abs() < 5e-3, "{i}: arrival off by {a} s");
                    assert_eq!(q.meeting_sphere, Some(i));
                    // With the spheres as a prior: exact when the reach ends at the center
                    // (its tangent passes through it); otherwise within 2 σ.
                    let ep = (q.endpoint_with_prior_m - end).norm();
                    if end == c {
                        assert!(ep < 1e-6, "{i}: {ep} m");
                    }
                    assert!(
                        ep <= 2.0 * q.endpoint_sigma_m,
                        "{i}: {ep} > 2 × {}",
                        q.endpoint_sigma_m
                    );
                }
            }
        }
    }

    #[test]
    fn the_time_to_go_is_the_closed_form_of_a_minimum_jerk_movement() {
        // A movement of Δ = 0.4 m in D = 1.1 s at phase τ: L, v and a from the closed form;
        // on the search grid the time to go D (1 − τ) comes back exactly, between grid points
        // within the grid's spacing.
        let (amp, dur) = (0.4, 1.1);
        let at = |tau: f64| {
            let l = amp * (1.0 - minimum_jerk_fraction(tau));
            let v = amp * 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / dur;
            let a = amp * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (dur * dur);
            minimum_jerk_time_to_go(l, v, a)
        };
        for k in [8, 12, 20, 26, 32] {
            let tau = k as f64 / (TIME_TO_GO_PHASES + 1) as f64;
            let t = at(tau);
            assert!((t - dur * (1.0 - tau)).abs() < 1e-9, "τ {tau}: {t}");
        }
        for tau in [0.33, 0.51, 0.66] {
            let t = at(tau);
            assert!((t - dur * (1.0 - tau)).abs() < 0.05 * dur, "τ {tau}: {t}");
        }
        // At the peak speed: 1.875 L / v; at the end nothing to go.
        assert!((minimum_jerk_time_to_go(0.2, 1.0, 0.0) - 1.875 * 0.2).abs() < 1e-9);
        assert_eq!(minimum_jerk_time_to_go(0.0, 1.0, 0.0), 0.0);
    }

    #[test]
    fn the_endpoint_sigma_says_how_wrong_the_estimate_may_be() {
        // Noisy reaches (±3 mm) ending up to 0.1 m from the centers, from different starts:
        // the error of the prior-pulled endpoint against the true end is within 2 σ at 50 and
        // 75 %, σ shrinks as the reach goes on, and it is not vacuous (below R_MP).
        let ws = Workspace::default();
        let offsets = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.02, 0.06, -0.05),
            Vector3::new(-0.03, -0.04, 0.08),
            Vector3::new(0.05, 0.0, 0.0),
        ];
        let (mut n, mut within, mut within_1, mut worst) = (0, 0, 0, 0.0f64);
        for (i, s) in ws.meeting_spheres.iter().enumerate() {
            for (k, off) in offsets.iter().enumerate() {
                let c = s.center_m;
                let start = Point3::new(0.98 - 0.03 * k as f64, c.y + c.y.signum() * 0.12, 0.10);
                let end = c + off;
                let p = run_reach(start, end, 0.9 + 0.2 * k as f64, 0.003, &[0.5, 0.75]);
                let (half, late) = (p[0].expect("50 %"), p[1].expect("75 %"));
                assert!(late.endpoint_sigma_m < half.endpoint_sigma_m, "{i}/{k}");
                for q in [half, late] {
                    assert!(
                        q.endpoint_sigma_m < s.radius_m,
                        "{i}/{k}: {}",
                        q.endpoint_sigma_m
                    );
                    n += 1;
                    let z = (q.endpoint_with_prior_m - end).norm() / q.endpoint_sigma_m;
                    within += (z <= 2.0) as usize;
                    within_1 += (z <= 1.0) as usize;
                    worst = worst.max(z);
                }
            }
        }
        assert_eq!(within, n, "{within} of {n} within 2 σ");
        // Not vacuous: most within 1 σ, and the worst error is a sizeable part of its σ.
        assert!(2 * within_1 >= n, "{within_1} of {n} within 1 σ");
        assert!(worst > 0.5, "largest error / σ {worst}");
    }

    #[test]
    fn noisy_reaches_to_each_sphere_are_named_and_close_at_half_way() {
        let ws = Workspace::default();
        for (i, s) in ws.meeting_spheres.iter().enumerate() {
            let c = s.center_m;
            let start = Point3::new(0.95, c.y + c.y.signum() * 0.15, 0.12);
            // ±3 mm of uniform noise on every coordinate.
            let p = run_reach(start, c, 1.0, 0.003, &[0.5, 0.75]);
            let half = p[0].expect("prediction");
            assert_eq!(half.meeting_sphere, Some(i));
            assert!(half.confidence > 0.5, "{i}: {}", half.confidence);
            // The fit alone extrapolates half the reach (errors up to 10 cm); the spheres as
            // a prior bring it within 7 cm, and at 75 % the fit alone is within 3 cm.
            assert!(
                (half.endpoint_m - c).norm() < 0.10,
                "{i}: {:?}",
                half.endpoint_m
            );
            assert!(
                (half.endpoint_with_prior_m - c).norm() < 0.07,
                "{i}: {:?}",
                half.endpoint_with_prior_m
            );
            assert!((half.target_m - c).norm() <= 0.5 * s.radius_m + 1e-12);
            let late = p[1].expect("prediction");
            assert!(
                (late.endpoint_m - c).norm() < 0.03,
                "{i}: {:?}",
                late.endpoint_m
            );
        }
    }

    #[test]
    fn a_resting_or_missing_hand_predicts_nothing_and_a_reach_end_drops_the_prediction() {
        let ws = Workspace::default();
        let cfg = PredictiveConfig::default();
        let mut pr = ReachPredictor::default();
        for k in 0..300 {
            let t = k as f64 / 30.0;
            // 5 mm jitter at rest: no onset (and more samples than the buffer holds).
            let j = if k % 2 == 0 { 0.005 } else { -0.005 };
            assert!(
                pr.observe(
                    t,
                    Some(Point3::new(1.0, 0.3, 0.2 + j)),
                    &ws.meeting_spheres,
                    &cfg
                )
                .is_none()
            );
            assert!(
                pr.observe(t + 0.001, None, &ws.meeting_spheres, &cfg)
                    .is_none()
            );
        }
        assert!(!pr.reaching());
        let start = Point3::new(0.95, 0.37, 0.15);
        let end = ws.meeting_spheres[0].center_m;
        let p = run_reach(start, end, 1.0, 0.0, &[1.0]);
        assert!(p[0].is_some());
        let all = run_reach(start, end, 1.0, 0.0, &[1.4]);
        assert!(
            all[0].is_none(),
            "the reach ended and the prediction is dropped"
        );
    }

    #[test]
    fn an_onset_found_in_a_nearly_full_buffer_still_fits() {
        // The resting hand fills the buffer (it is trimmed only when full), so depending on
        // how long the person rests the onset falls anywhere in it, the last slots included.
        // Every rest length of a whole buffer's span, tick by tick: a prediction at 50 and
        // 80 % of the reach, and the reach's end drops it.
        let ws = Workspace::default();
        let end = ws.meeting_spheres[0].center_m;
        let start = Point3::new(0.95, 0.37, 0.15);
        for k in 0..PREDICTOR_CAPACITY {
            // Half a tick off the 30 Hz grid, so that each fraction falls clearly in one tick.
            let rest_s = 3.0 + (k as f64 + 0.5) / 30.0;
            let p = run_reach_after_rest(start, end, 1.0, 0.0, &[0.5, 0.8, 1.4], rest_s);
            for q in &p[..2] {
                let q = q.unwrap_or_else(|| panic!("no prediction after {rest_s:.3} s of rest"));
                assert!((q.endpoint_m - end).norm() < 0.01, "{rest_s}: {q:?}");
            }
            assert!(p[2].is_none(), "{rest_s}: the reach did not end");
        }
    }

    #[test]
    fn a_hand_drawn_back_before_the_reach_is_predicted_without_a_gap() {
        // The hand first moves 0.1 m away from the spheres and back (a half sine in x over
        // `lead` s) and reaches for sphere 1 as it comes back, without resting in between.
        // The first movement's fit runs out while the hand is still fast: the predictor
        // starts the next reach at once, so there is a prediction on every tick from the
        // first one until near the reach's end (the hand slows there).
        let ws = Workspace::default();
        let cfg = PredictiveConfig::default();
        let end = ws.meeting_spheres[1].center_m;
        let start = Point3::new(0.9, 0.55, 0.02);
        for (lead, duration) in [(0.6, 1.0), (0.8, 1.5), (0.5, 0.8)] {
            let mut pr = ReachPredictor::default();
            let (rest_s, reach_s) = (0.5, 0.5 + 0.5 * lead);
            let mut first = None;
            let mut gaps = 0;
            for k in 0..=((reach_s + 0.9 * duration) * 30.0) as usize {
                let t = k as f64 / 30.0;
                let bump = if t > rest_s && t < rest_s + lead {
                    0.1 * (std::f64::consts::PI * (t - rest_s) / lead).sin()
                } else {
                    0.0
                };
                let s = minimum_jerk_fraction((t - reach_s) / duration);
                let p = start + Vector3::new(bump, 0.0, 0.0) + (end - start) * s;
                let got = pr.observe(t, Some(p), &ws.meeting_spheres, &cfg).is_some();
                match (got, first) {
                    (true, None) => first = Some(t),
                    (false, Some(_)) => gaps += 1,
                    _ => {}
                }
            }
            assert!(first.is_some_and(|t| t < reach_s), "{lead}: {first:?}");
            assert_eq!(gaps, 0, "{lead}/{duration}: ticks without a prediction");
        }
    }

    #[test]
    fn meeting_volumes_are_the_spheres_connected_by_overlaps() {
        // The default: the upper and lower sphere on each side overlap (0.30 and 0.28 m
        // apart, R = 0.2 m), the two sides do not (0.44 m apart).
        let ws = Workspace::default();
        assert_eq!(meeting_volume(&ws.meeting_spheres, 0), 0b0011);
        assert_eq!(meeting_volume(&ws.meeting_spheres, 1), 0b0011);
        assert_eq!(meeting_volume(&ws.meeting_spheres, 2), 0b1100);
        assert_eq!(meeting_volume(&ws.meeting_spheres, 3), 0b1100);
        // A chain a–b–c (a and c apart) is one volume; touching is not overlapping.
        let s = |x: f64| Sphere {
            center_m: Point3::new(x, 0.0, 0.0),
            radius_m: 0.1,
        };
        let chain = [s(0.0), s(0.15), s(0.3), s(0.5)];
        assert_eq!(meeting_volume(&chain, 0), 0b0111);
        assert_eq!(meeting_volume(&chain, 2), 0b0111);
        assert_eq!(meeting_volume(&chain, 3), 0b1000);
    }

    #[test]
    fn the_hand_over_point_is_the_posterior_mean_over_the_meeting_volume() {
        // A reach whose tangent passes half-way between the two overlapping spheres of one
        // side: the hand-over point lies between their centers (the convex hull of the
        // volume's inner halves), nearer the likelier one, and the volume is at least as
        // likely as its likeliest sphere; a reach straight at a center of a volume whose
        // other sphere is far off the line is that center.
        let ws = Workspace::default();
        let (c0, c1) = (
            ws.meeting_spheres[0].center_m,
            ws.meeting_spheres[1].center_m,
        );
        let mid = Point3::from((c0.coords + c1.coords) * 0.5);
        let start = Point3::new(0.95, 0.3, mid.z);
        let p = run_reach(start, mid, 1.0, 0.0, &[0.5])[0].expect("a prediction");
        let i = p.meeting_sphere.expect("a sphere");
        assert!(i <= 1, "{i}");
        assert!(p.volume_confidence >= p.confidence);
        assert!(p.volume_confidence > 0.9, "{}", p.volume_confidence);
        // Between the centers in z, and on the named one's side of the middle.
        let along = (p.target_m - c1).dot(&(c0 - c1)) / (c0 - c1).norm_squared();
        assert!((0.0..=1.0).contains(&along), "{along}");
        assert!((i == 0) == (along >= 0.5), "{i}: {along}");
        assert!(
            p.target_m.z > c1.z + 0.02 && p.target_m.z < c0.z - 0.02,
            "{p:?}"
        );
        // Each sphere's own estimate is pulled toward its center, the mean of the two less.
        assert!((p.target_m.z - mid.z).abs() < (p.endpoint_with_prior_m.z - mid.z).abs());
    }

    #[test]
    fn a_hand_moving_away_from_the_hand_over_point_gives_no_volume_confidence() {
        // A reach from in front of the right spheres away from them (toward the person): the
        // spheres still get a posterior (the nearest side is named), but the hand is not
        // reaching for them, so the volume's confidence is 0 and the tool does not move.
        let start = Point3::new(0.75, 0.22, 0.45);
        let end = Point3::new(1.15, 0.35, 0.25);
        for q in run_reach(start, end, 1.0, 0.0, &[0.3, 0.5, 0.75]) {
            let q = q.expect("a prediction");
            assert!(q.meeting_sphere.is_some_and(|i| i <= 1), "{q:?}");
            assert!(q.confidence > 0.0);
            assert_eq!(q.volume_confidence, 0.0, "{q:?}");
        }
        // The same path the other way: toward the spheres, a confident volume.
        let back = run_reach(end, start, 1.0, 0.0, &[0.5])[0].expect("a prediction");
        assert!(back.volume_confidence >= 0.6, "{back:?}");
    }

    #[test]
    fn a_long_reach_is_thinned_without_losing_the_fit() {
        let ws = Workspace::default();
        let end = ws.meeting_spheres[2].center_m;
        let start = Point3::new(0.95, -0.37, 0.15);
        let p = run_reach(start, end, 6.0, 0.0, &[0.5, 0.8]);
        assert!((p[0].unwrap().endpoint_m - end).norm() < 0.01);
        assert!((p[1].unwrap().endpoint_m - end).norm() < 0.01);
    }
}
