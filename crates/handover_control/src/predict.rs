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
//!    a row; the onset sample is the last one within `onset_distance_m / 2` of `r`;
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
//! 3. **meeting sphere**: for each meeting sphere `i` the hypothesis "the hand ends at its
//!    center `c_i`" (same `t0`, `D`, r refitted) has the residual
//!    `R_i = min_r Σ|p_i − c_i s_i − r (1 − s_i)|²` (closed form from the same sums) and the likelihood
//!    `exp(−R_i / 2σ² / max(1, m / 6))` (σ = `sample_sigma_m`; m samples counted as m / 6
//!    independent ones, [`CORRELATED_SAMPLES`]); the posterior with a uniform prior names the
//!    sphere the person is heading for, and its probability is the confidence; a "none of
//!    them" hypothesis (the free fit, penalised by [`NONE_PENALTY`] nats) takes the rest;
//! 4. **hand-over point**: the fitted endpoint, pulled into the named sphere's inner half
//!    (within `R_MP / 2` of its center).
//!
//! No onset is declared before the anchor has seen more than [`REST_SAMPLES`] samples. The
//! reach ends when the hand is slower than `rest_speed_m_s` on four ticks in a row past 80 %
//! of the fitted duration, on 15 ticks in a row anywhere, or once the fitted progress exceeds
//! [`MAX_PROGRESS`]; then the prediction is dropped and the predictor
//! waits for the next onset. A missing hand sample changes nothing. No allocation: the
//! samples live in a fixed buffer of [`PREDICTOR_CAPACITY`]; a longer reach is thinned (every
//! other sample after the onset dropped).

use handover_core::{Point3, Sphere, Vector3};

use crate::config::PredictiveConfig;

/// Samples kept (about 4.3 s at 30 Hz before a long reach is thinned).
pub const PREDICTOR_CAPACITY: usize = 128;
/// Samples used by one fit, at most.
pub const MAX_FIT_SAMPLES: usize = 32;
/// The likelihoods count the samples of a fit as `m / CORRELATED_SAMPLES` independent ones
/// (at least one): the model mismatch of a real reach is smooth, so neighbouring residuals
/// are correlated and the posterior would otherwise be overconfident.
pub const CORRELATED_SAMPLES: f64 = 6.0;
/// Relative σ of the distance still to go (`(1 − progress) |Δ|`) in the fitted endpoint's
/// variance (the extrapolation's uncertainty).
pub const REMAINING_DISTANCE_UNCERTAINTY: f64 = 0.5;
/// Log-likelihood penalty (nats) of the "none of the spheres" hypothesis (the free fit has
/// three more parameters than a sphere's).
pub const NONE_PENALTY: f64 = 3.0;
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
    /// The endpoint with the meeting spheres as a prior (m, world): for each sphere the
    /// Gaussian posterior of the fitted endpoint (variance per axis
    /// `σ² n / det + (k (1 − progress) |Δ|)²`: `det` of the linear fit's normal matrix, the
    /// extrapolated distance uncertain by k = [`REMAINING_DISTANCE_UNCERTAINTY`]) and a prior
    /// at its center with σ = R_MP / 2, mixed by the spheres' posterior probabilities.
    pub endpoint_with_prior_m: Point3,
    /// Predicted arrival time t0 + D (s, on the input clock).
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
    /// The predicted hand-over point (m, world): `endpoint_with_prior_m` within half the
    /// named sphere's radius of its center (the fitted endpoint without a sphere).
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
        }
    }
}

/// The best fit of one `(t0, D)`: residual, Σ s², Σ s y.
#[derive(Debug, Clone, Copy)]
struct Fit {
    /// Least-squares residual (m²) of the best (r, Δ).
    residual: f64,
    /// Σ s, Σ s².
    s1: f64,
    s2: f64,
    /// Σ y, Σ s y (m).
    y1: Vector3,
    sy: Vector3,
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

    /// Forgets everything.
    pub fn reset(&mut self) {
        *self = Self::default();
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
                    self.rest = rest;
                    self.onset = Some(o);
                    self.slow_ticks = 0;
                    self.warm = None;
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
                if (late && self.slow_ticks >= 4 || self.slow_ticks >= 15 || over)
                    && self.len - o >= MIN_FIT_SAMPLES
                {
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
                y1,
                sy,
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
        let two_var = 2.0 * config.sample_sigma_m * config.sample_sigma_m;
        // Hypothesis "ends at c": y_i − c s_i = r (1 − s_i), r fitted (c relative to the
        // reference point).
        let one_minus_s2 = n_f - 2.0 * f.s1 + f.s2;
        let log_lik = |s: &Sphere| {
            let c = s.center_m - reference;
            let fixed = syy - 2.0 * c.dot(&f.sy) + c.norm_squared() * f.s2;
            let cross = (f.y1 - f.sy) - c * (f.s1 - f.s2);
            let residual = if one_minus_s2 > 1e-12 {
                fixed - cross.norm_squared() / one_minus_s2
            } else {
                fixed
            };
            -residual / two_var / (n_f / CORRELATED_SAMPLES).max(1.0)
        };
        let lls: [f64; MAX_MEETING_SPHERES] = {
            let mut a = [f64::NEG_INFINITY; MAX_MEETING_SPHERES];
            for (i, s) in spheres.iter().take(MAX_MEETING_SPHERES).enumerate() {
                a[i] = log_lik(s);
            }
            a
        };
        // "None of the spheres": the free fit, penalised for its three extra parameters.
        let ll_none =
            -f.residual.max(0.0) / two_var / (n_f / CORRELATED_SAMPLES).max(1.0) - NONE_PENALTY;
        let max_ll = lls.iter().copied().fold(ll_none, f64::max);
        // The free fit's endpoint variance per axis (m²), σ² n / det, and the prior's.
        let det = n_f * f.s2 - f.s1 * f.s1;
        let progress = (t_now - t0) / duration;
        let remaining_m = (1.0 - progress).clamp(0.0, 1.0) * f.delta.norm();
        let var_fit = config.sample_sigma_m.powi(2) * n_f / det.max(1e-12)
            + (REMAINING_DISTANCE_UNCERTAINTY * remaining_m).powi(2);
        let mut total = 0.0;
        let mut best_sphere: Option<(usize, f64)> = None;
        let mut with_prior = Vector3::zeros();
        for (i, s) in spheres.iter().take(MAX_MEETING_SPHERES).enumerate() {
            let w = (lls[i] - max_ll).exp();
            if !w.is_finite() {
                continue;
            }
            total += w;
            let var_prior = (0.5 * s.radius_m).powi(2);
            let post = (endpoint.coords / var_fit + s.center_m.coords / var_prior)
                / (1.0 / var_fit + 1.0 / var_prior);
            with_prior += post * w;
            if best_sphere.is_none_or(|(_, bw)| w > bw) {
                best_sphere = Some((i, w));
            }
        }
        let w_none = (ll_none - max_ll).exp();
        let (meeting_sphere, confidence, endpoint_with_prior) = match best_sphere {
            Some((i, w)) if total > 0.0 && total.is_finite() => (
                Some(i),
                w / (total + w_none),
                Point3::from(with_prior / total),
            ),
            _ => (None, 0.0, endpoint),
        };
        let target = match meeting_sphere {
            Some(i) => {
                let s = &spheres[i];
                let off = endpoint_with_prior - s.center_m;
                let lim = 0.5 * s.radius_m;
                if off.norm() > lim {
                    s.center_m + off * (lim / off.norm())
                } else {
                    endpoint_with_prior
                }
            }
            None => endpoint,
        };
        Some(ReachPrediction {
            onset_s: t0,
            start_m: r,
            endpoint_m: endpoint,
            endpoint_with_prior_m: endpoint_with_prior,
            arrival_s: t0 + duration,
            duration_s: duration,
            progress,
            rms_residual_m: (f.residual.max(0.0) / m as f64).sqrt(),
            meeting_sphere,
            confidence,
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
        let ws = Workspace::default();
        let cfg = PredictiveConfig::default();
        let mut pr = ReachPredictor::default();
        let rest_s = 0.5;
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
        let end = ws.meeting_spheres[1].center_m;
        let start = Point3::new(0.95, 0.37, 0.15);
        let p = run_reach(start, end, 1.2, 0.0, &[0.25, 0.5, 0.75]);
        let half = p[1].expect("a prediction at 50 %");
        assert!(
            (half.endpoint_m - end).norm() < 0.01,
            "{:?}",
            half.endpoint_m
        );
        assert!(
            (half.arrival_s - (0.5 + 1.2)).abs() < 0.05,
            "{}",
            half.arrival_s
        );
        assert_eq!(half.meeting_sphere, Some(1));
        assert!(half.confidence > 0.9, "{}", half.confidence);
        let late = p[2].unwrap();
        assert!((late.endpoint_m - end).norm() < 0.01);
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
    fn a_long_reach_is_thinned_without_losing_the_fit() {
        let ws = Workspace::default();
        let end = ws.meeting_spheres[2].center_m;
        let start = Point3::new(0.95, -0.37, 0.15);
        let p = run_reach(start, end, 6.0, 0.0, &[0.5, 0.8]);
        assert!((p[0].unwrap().endpoint_m - end).norm() < 0.01);
        assert!((p[1].unwrap().endpoint_m - end).norm() < 0.01);
    }
}
