//! Metrics and key events of one run, computed once from its tick records; the summary,
//! the findings, the tables and the figures all read these.
//!
//! Definitions (all in the world frame F_R, SI units):
//! - *hand enters V_OS*: the first tick at which the true hand is inside the operational
//!   sphere;
//! - *hand stops*: the end of the segmented reach, on the run's clock;
//! - *hand / tool enters V_MP*: the first tick at which the true hand / the tool is inside
//!   the test's meeting sphere;
//! - *hand-over*: the first tick whose controller status is `hand_over_reached`;
//! - *waiting time*: hand-over time − hand-stop time (s, and in units of the scaled reach
//!   duration T), the human's wait in the paper's Fig. 9(c);
//! - *tool path length*: Σ ‖p_e,k+1 − p_e,k‖ over the run;
//! - *jerk*: RMS over the run of the third backward difference of the tool position,
//!   `(p_k − 3p_{k−1} + 3p_{k−2} − p_{k−3}) / Δt³` (m/s³);
//! - *minimum body distance*: the controller's robot–body surface distance (to the body it
//!   sensed), which excludes the receiving hand and forearm inside the hand-over zone; the
//!   *true* one is the same against the simulator's true body;
//! - *stopping distance*: from each tick at which the robot starts braking (a braking status:
//!   stale or uncertain input, hand outside V_OS, hand-over) while moving faster than
//!   [`STOPPED_SPEED_M_S`], the tool's path length until its speed is at most that; the
//!   largest over the run.

use handover_core::{ControlStatus, Sphere, TickRecord};
use serde::{Deserialize, Serialize};

/// A tool slower than this (m/s) counts as stopped: the hold phase's 5 mm/s.
pub const STOPPED_SPEED_M_S: f64 = 0.005;

/// The largest stopping distance (m) over `ticks` (module docs).
fn max_stopping_distance_m(ticks: &[TickRecord]) -> f64 {
    let mut worst: f64 = 0.0;
    let mut current: Option<f64> = None;
    for k in 1..ticks.len() {
        let (prev, t) = (&ticks[k - 1], &ticks[k]);
        if !t.status.is_braking() {
            current = None;
            continue;
        }
        if current.is_none() && !prev.status.is_braking() && prev.tcp_speed_m_s > STOPPED_SPEED_M_S
        {
            current = Some(0.0);
        }
        if let Some(d) = current.as_mut() {
            *d += (t.tool_in_world - prev.tool_in_world).norm();
            worst = worst.max(*d);
            if t.tcp_speed_m_s <= STOPPED_SPEED_M_S {
                current = None;
            }
        }
    }
    worst
}

/// What a run needs to know to compute its metrics, besides its ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsContext {
    /// The robot's operational sphere V_OS.
    pub operational_sphere: Sphere,
    /// The test's meeting sphere V_MP.
    pub meeting_sphere: Sphere,
    /// Reach duration T of this run, after time scaling (s).
    pub reach_duration_s: f64,
    /// Time the hand stops (end of the reach), on the run's clock (s).
    pub hand_stop_time_s: f64,
    /// Speed limit of each joint (rad/s or m/s; `None` when unknown).
    pub joint_speed_limits: Vec<Option<f64>>,
    /// Sensor period (s).
    pub dt_s: f64,
}

/// The metrics of one run (one row of `summary.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Reach duration T after time scaling (s).
    pub reach_duration_s: f64,
    /// Time the hand stops (s).
    pub hand_stop_time_s: f64,
    /// First time the true hand is inside V_OS (s).
    pub hand_enters_os_time_s: Option<f64>,
    /// First time the true hand is inside the meeting sphere (s).
    pub hand_enters_mp_time_s: Option<f64>,
    /// First time the tool is inside the meeting sphere (s).
    pub tool_enters_mp_time_s: Option<f64>,
    /// Hand-over time (s), `None` if it never happened.
    pub hand_over_time_s: Option<f64>,
    /// Human's waiting time: hand-over − hand stop (s).
    pub waiting_time_s: Option<f64>,
    /// Waiting time in units of T.
    pub waiting_time_t: Option<f64>,
    /// Why the hand-over did not happen (empty when it did).
    pub no_hand_over_reason: String,
    /// Hand–tool distance at the end of the run (m).
    pub final_hand_tool_distance_m: f64,
    /// Smallest true hand–tool distance over the run (m).
    pub min_hand_tool_distance_m: f64,
    /// True hand–tool distance at the hand-over tick (m).
    pub hand_over_distance_m: Option<f64>,
    /// Hand–tool distance as the controller sensed it (fused hand) at the hand-over tick (m).
    pub hand_over_sensed_distance_m: Option<f64>,
    /// Hand position at the hand-over tick (m).
    pub hand_over_hand_m: Option<[f64; 3]>,
    /// Tool position at the hand-over tick (m).
    pub hand_over_tool_m: Option<[f64; 3]>,
    /// Minimum robot–body surface distance to the sensed body (m).
    pub min_body_distance_m: f64,
    /// Minimum robot–body surface distance to the true body (m).
    #[serde(default)]
    pub min_true_body_distance_m: f64,
    /// Largest stopping distance of the tool after the robot began braking (m).
    #[serde(default)]
    pub max_stopping_distance_m: f64,
    /// σ_hand (m) the controller saw at the hand-over tick.
    #[serde(default)]
    pub hand_over_hand_sigma_m: Option<f64>,
    /// Minimum ISO/TS 15066 margin (m).
    pub min_ssm_margin_m: f64,
    /// Tool path length (m).
    pub tool_path_length_m: f64,
    /// Maximum actual TCP speed (m/s).
    pub max_tcp_speed_m_s: f64,
    /// Maximum over joints and ticks of |q̇_i| / q̇_max,i.
    pub max_joint_speed_fraction: f64,
    /// Share of ticks whose command was speed-capped (0–1).
    pub speed_capped_share: f64,
    /// RMS jerk of the tool path (m/s³): third backward differences of the tool positions,
    /// `(p_k − 3 p_{k−1} + 3 p_{k−2} − p_{k−3}) / Δt³`.
    pub tool_jerk_rms_m_s3: f64,
    /// Largest |jerk| of the tool path (m/s³), same differences.
    #[serde(default)]
    pub tool_jerk_max_m_s3: f64,
    /// Number of ticks.
    pub ticks: usize,
}

/// Computes [`RunMetrics`] from a run's ticks (in time order).
pub fn compute_metrics(ticks: &[TickRecord], ctx: &MetricsContext) -> RunMetrics {
    let inside = |p: &handover_core::Point3| {
        (p - ctx.meeting_sphere.center_m).norm() <= ctx.meeting_sphere.radius_m
    };
    let hand_enters_os = ticks
        .iter()
        .find(|t| ctx.operational_sphere.contains(&t.hand_true_in_world))
        .map(|t| t.t_s);
    let hand_enters = ticks
        .iter()
        .find(|t| inside(&t.hand_true_in_world))
        .map(|t| t.t_s);
    let tool_enters = ticks
        .iter()
        .find(|t| inside(&t.tool_in_world))
        .map(|t| t.t_s);
    let hand_over = ticks
        .iter()
        .find(|t| t.status == ControlStatus::HandOverReached);
    let hand_over_time = hand_over.map(|t| t.t_s);
    let waiting = hand_over_time.map(|t| t - ctx.hand_stop_time_s);
    let reason = if hand_over.is_some() {
        String::new()
    } else if hand_enters.is_none() {
        "the hand never entered its meeting sphere".to_owned()
    } else if tool_enters.is_none() {
        "the tool never entered the meeting sphere before the run ended".to_owned()
    } else {
        let last = ticks.last().map(|t| t.distance_m).unwrap_or(f64::NAN);
        format!(
            "hand and tool were both in the meeting sphere but never closer than the stop rule requires (final distance {last:.3} m)"
        )
    };
    let mut path = 0.0;
    let mut jerk_sq = 0.0;
    let mut jerk_n = 0usize;
    let mut jerk_max: f64 = 0.0;
    for k in 1..ticks.len() {
        path += (ticks[k].tool_in_world - ticks[k - 1].tool_in_world).norm();
        if k >= 3 {
            let p = |i: usize| ticks[i].tool_in_world.coords;
            let j = (p(k) - 3.0 * p(k - 1) + 3.0 * p(k - 2) - p(k - 3)) / ctx.dt_s.powi(3);
            jerk_sq += j.norm_squared();
            jerk_max = jerk_max.max(j.norm());
            jerk_n += 1;
        }
    }
    let mut max_frac: f64 = 0.0;
    for t in ticks {
        for (v, lim) in t.qd.iter().zip(&ctx.joint_speed_limits) {
            if let Some(l) = lim {
                max_frac = max_frac.max(v.abs() / l);
            }
        }
    }
    let n = ticks.len().max(1) as f64;
    RunMetrics {
        reach_duration_s: ctx.reach_duration_s,
        hand_stop_time_s: ctx.hand_stop_time_s,
        hand_enters_os_time_s: hand_enters_os,
        hand_enters_mp_time_s: hand_enters,
        tool_enters_mp_time_s: tool_enters,
        hand_over_time_s: hand_over_time,
        waiting_time_s: waiting,
        waiting_time_t: waiting.map(|w| w / ctx.reach_duration_s),
        no_hand_over_reason: reason,
        final_hand_tool_distance_m: ticks.last().map(|t| t.distance_m).unwrap_or(f64::NAN),
        min_hand_tool_distance_m: ticks
            .iter()
            .map(|t| t.distance_m)
            .fold(f64::INFINITY, f64::min),
        hand_over_distance_m: hand_over.map(|t| t.distance_m),
        hand_over_sensed_distance_m: hand_over
            .and_then(|t| t.hand_in_world.map(|h| (h - t.tool_in_world).norm())),
        hand_over_hand_m: hand_over.map(|t| t.hand_true_in_world.coords.into()),
        hand_over_tool_m: hand_over.map(|t| t.tool_in_world.coords.into()),
        min_body_distance_m: ticks
            .iter()
            .map(|t| t.min_body_distance_m)
            .fold(f64::INFINITY, f64::min),
        min_true_body_distance_m: ticks
            .iter()
            .map(|t| t.true_min_body_distance_m)
            .fold(f64::INFINITY, f64::min),
        max_stopping_distance_m: max_stopping_distance_m(ticks),
        hand_over_hand_sigma_m: hand_over.and_then(|t| t.hand_sigma_m),
        min_ssm_margin_m: ticks
            .iter()
            .map(|t| t.ssm_margin_m)
            .fold(f64::INFINITY, f64::min),
        tool_path_length_m: path,
        max_tcp_speed_m_s: ticks.iter().map(|t| t.tcp_speed_m_s).fold(0.0, f64::max),
        max_joint_speed_fraction: max_frac,
        speed_capped_share: ticks.iter().filter(|t| t.speed_capped).count() as f64 / n,
        tool_jerk_rms_m_s3: if jerk_n > 0 {
            (jerk_sq / jerk_n as f64).sqrt()
        } else {
            0.0
        },
        tool_jerk_max_m_s3: jerk_max,
        ticks: ticks.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(k: u64, tool_x: f64, status: ControlStatus) -> TickRecord {
        let mut t = crate::test_support::tick_at(k, tool_x);
        t.q = vec![0.0; 2];
        t.qd = vec![0.5, -1.0];
        t.tcp_speed_m_s = 0.2;
        t.min_body_distance_m = 0.3 - k as f64 * 0.001;
        t.ssm_margin_m = 0.1;
        t.status = status;
        t.speed_capped = k.is_multiple_of(2);
        t
    }

    #[test]
    fn metrics_of_a_constant_speed_approach() {
        // Tool moves at 0.2 m/s (1/150 m per tick) from x = 0 toward the hand at 0.6.
        let ticks: Vec<_> = (0..76)
            .map(|k| {
                let x = k as f64 * 0.2 / 30.0;
                let s = if k == 75 {
                    ControlStatus::HandOverReached
                } else {
                    ControlStatus::Following
                };
                tick(k, x, s)
            })
            .collect();
        let ctx = MetricsContext {
            operational_sphere: Sphere::new([0.0, 0.0, 0.36], 0.5),
            meeting_sphere: Sphere::new([0.6, 0.0, 0.5], 0.2),
            reach_duration_s: 1.0,
            hand_stop_time_s: 1.5,
            joint_speed_limits: vec![Some(1.0), Some(2.0)],
            dt_s: 1.0 / 30.0,
        };
        let m = compute_metrics(&ticks, &ctx);
        assert_eq!(m.hand_enters_mp_time_s, Some(0.0));
        // Tool enters when x ≥ 0.4, i.e. k = 60.
        assert!((m.tool_enters_mp_time_s.unwrap() - 2.0).abs() < 1e-12);
        assert!((m.hand_over_time_s.unwrap() - 2.5).abs() < 1e-12);
        assert!((m.waiting_time_s.unwrap() - 1.0).abs() < 1e-12);
        assert!((m.tool_path_length_m - 0.5).abs() < 1e-12);
        assert!(m.tool_jerk_rms_m_s3 < 1e-6, "constant speed has no jerk");
        assert!(m.tool_jerk_max_m_s3 < 1e-6);
        assert!((m.max_joint_speed_fraction - 0.5).abs() < 1e-12);
        assert!((m.speed_capped_share - 38.0 / 76.0).abs() < 1e-12);
        assert!((m.min_body_distance_m - 0.225).abs() < 1e-12);
        assert!(m.no_hand_over_reason.is_empty());
        // The hand at (0.6, 0, 0.5) is 0.6 m from the V_OS center: never inside a 0.5 m V_OS.
        assert_eq!(m.hand_enters_os_time_s, None);
        assert!((m.min_hand_tool_distance_m - (0.6 - 75.0 * 0.2 / 30.0)).abs() < 1e-12);
        assert_eq!(m.hand_over_hand_sigma_m, Some(0.0));
    }

    #[test]
    fn stopping_distance_is_the_path_from_the_first_braking_tick_to_standstill() {
        // Moving at 0.2 m/s (x += 1/150 m per tick), then braking: 0.1, 0.03, 0.004 m/s.
        let mut ticks = Vec::new();
        let mut x = 0.0;
        for (k, (v, braking)) in [
            (0.2, false),
            (0.2, false),
            (0.1, true),
            (0.03, true),
            (0.004, true),
            (0.0, true),
        ]
        .into_iter()
        .enumerate()
        {
            x += v / 30.0;
            let mut t = crate::test_support::tick_at(k as u64, x);
            t.tcp_speed_m_s = v;
            if braking {
                t.status = ControlStatus::StaleInput;
            }
            ticks.push(t);
        }
        let d = max_stopping_distance_m(&ticks);
        assert!((d - (0.1 + 0.03 + 0.004) / 30.0).abs() < 1e-12, "{d}");
        // Already at rest when braking begins: no stopping distance.
        for t in &mut ticks[..2] {
            t.tcp_speed_m_s = 0.0;
        }
        assert_eq!(max_stopping_distance_m(&ticks), 0.0);
    }
}
