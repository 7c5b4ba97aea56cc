//! The allowed range of every numeric configuration key, in one table ([`BOUNDS`]).
//!
//! Every number of a scenario (and of the files it embeds: the sensor layout, the marker
//! layout, the faults, the workspace, the controller, the servo) must be finite and inside
//! the physical range of its key. The ranges keep the memory and time of a run bounded up
//! front, before any work, and they are wide enough for any real set-up: rates up to 1 kHz
//! for the simulation and control loop and 120 Hz for the depth sensors, durations up to 1 h
//! of simulated time, speed factors in [0.1, 10], lead and after times up to 60 s,
//! coordinates within 100 m of the robot base.
//!
//! Keys are written as in a scenario file, with `[]` for any array index and `*` for any one
//! table name (`faults.*.latency_s` covers `faults.sensor_a.latency_s` and
//! `faults.sensor_b.latency_s`). The documentation (`docs/config-bounds.md`,
//! [`markdown_table`]) and the error messages ([`BoundError`]) both come from this table.
//!
//! Besides the per-key ranges, a run is limited to [`MAX_TICKS_PER_RUN`] ticks and an
//! experiment (every run it keeps in memory) to [`MAX_TICKS_PER_EXPERIMENT`] ticks; the
//! simulator checks these from the durations, speed factors and rate before it runs.

use serde::Serialize;

/// The allowed range of one configuration key: finite and in `[min, max]` (inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The key as in a scenario file (`controller.max_tcp_speed_m_s`), `[]` for any index,
    /// `*` for any one table name.
    pub key: &'static str,
    /// Smallest allowed value (in `unit`).
    pub min: f64,
    /// Largest allowed value (in `unit`).
    pub max: f64,
    /// The unit (`m`, `s`, `Hz`, `1` for a pure number).
    pub unit: &'static str,
    /// What the key is, in a few words.
    pub what: &'static str,
}

/// Most ticks one run may have: 1 h of simulated time at 30 Hz (108,000 ticks, or 108 s at
/// 1 kHz). A run lasts at most `lead_time_s + T × speed factor + max_wait_after_hand_stop_s
/// + after_hand_over_s` (T: the reach duration at factor 1).
pub const MAX_TICKS_PER_RUN: u64 = 108_000;

/// Most ticks of all the runs of one experiment together (`handover run` keeps every run's
/// ticks until its report is written): 4 h of simulated time at 30 Hz.
pub const MAX_TICKS_PER_EXPERIMENT: u64 = 432_000;

/// Largest |coordinate| (m) of any position in the world frame F_R.
pub const MAX_COORDINATE_M: f64 = 100.0;

const C: f64 = MAX_COORDINATE_M;

const fn b(key: &'static str, min: f64, max: f64, unit: &'static str, what: &'static str) -> Bound {
    Bound {
        key,
        min,
        max,
        unit,
        what,
    }
}

/// The allowed range of every numeric key of a scenario (see the module docs).
#[rustfmt::skip]
pub const BOUNDS: &[Bound] = &[
    // The run.
    b("rate_hz", 1.0, 1000.0, "Hz", "simulation and control rate"),
    b("speed_factors[]", 0.1, 10.0, "1", "time-scaling factor of the reach duration T"),
    b("lead_time_s", 0.0, 60.0, "s", "time before the reach onset"),
    b("max_wait_after_hand_stop_s", 0.0, 3600.0, "s", "longest wait after the hand stops"),
    b("after_hand_over_s", 0.0, 60.0, "s", "time recorded after the hand-over"),
    // The servo.
    b("servo.time_constant_s", 0.001, 10.0, "s", "servo velocity time constant"),
    b("servo.substeps", 1.0, 100.0, "1", "servo integration steps per tick"),
    // The workspace.
    b("workspace.hand_stop_distance_m", 0.0, 2.0, "m", "R_H, the stop distance from the hand"),
    b("workspace.operational_sphere.center_m[]", -C, C, "m", "center of V_OS"),
    b("workspace.operational_sphere.radius_m", 0.0, C, "m", "radius of V_OS"),
    b("workspace.meeting_spheres[].center_m[]", -C, C, "m", "center of a meeting sphere"),
    b("workspace.meeting_spheres[].radius_m", 0.0, C, "m", "radius of a meeting sphere"),
    b("workspace.table.top_center_m[]", -C, C, "m", "center of the table top"),
    b("workspace.table.size_m[]", 0.0, C, "m", "table length and width"),
    b("workspace.table.thickness_m", 0.0, 10.0, "m", "table thickness"),
    // The controller.
    b("controller.gain_c_per_s", 0.0, 1000.0, "1/s", "gain C of the hand-following law"),
    b("controller.max_tcp_speed_m_s", 0.0, 5.0, "m/s", "TCP speed cap"),
    b("controller.hand_over_tolerance_m", 0.0, 1.0, "m", "hand-over distance tolerance"),
    b("controller.hand_over_confirm_ticks", 1.0, 1000.0, "ticks", "ticks that confirm a hand-over"),
    b("controller.q0_rad[]", -C, C, "rad (m for a prismatic joint)", "start configuration; also inside the arm's joint limits"),
    b("controller.null_space_gain_per_s", 0.0, 1000.0, "1/s", "null-space task gain"),
    b("controller.damping.max_damping", 0.0, 10.0, "1", "largest damping of the least-squares solve"),
    b("controller.damping.min_damping", 0.0, 10.0, "1", "smallest damping"),
    b("controller.damping.singular_value_threshold", 0.0, 10.0, "1", "singular value below which damping grows"),
    b("controller.avoidance.whole_arm_damping_m", 0.0, 10.0, "m", "whole-arm avoidance damping distance"),
    b("controller.avoidance.status_threshold_m_s", 0.0, 10.0, "m/s", "avoidance speed reported as a status"),
    b("controller.avoidance.repulsion.max_speed_m_s", 0.0, 10.0, "m/s", "largest repulsion speed"),
    b("controller.avoidance.repulsion.rho_m", 0.0, 10.0, "m", "repulsion range (Flacco)"),
    b("controller.avoidance.repulsion.alpha", 0.0, 1000.0, "1", "repulsion sigmoid shape (Flacco)"),
    b("controller.avoidance.repulsion.gain_m4_s", 0.0, 1000.0, "m⁴/s", "repulsion gain (Khatib)"),
    b("controller.avoidance.repulsion.influence_m", 0.0, 10.0, "m", "repulsion influence distance (Khatib)"),
    b("controller.ssm.reaction_time_s", 0.0, 10.0, "s", "ISO/TS 15066 reaction time"),
    b("controller.ssm.sensor_latency_s", 0.0, 10.0, "s", "sensor latency"),
    b("controller.ssm.stopping_time_s", 0.0, 10.0, "s", "robot stopping time"),
    b("controller.ssm.intrusion_distance_m", 0.0, 10.0, "m", "intrusion distance C"),
    b("controller.ssm.human_uncertainty_m", 0.0, 10.0, "m", "human position uncertainty"),
    b("controller.ssm.robot_uncertainty_m", 0.0, 10.0, "m", "robot position uncertainty"),
    b("controller.ssm.assumed_human_speed_m_s", 0.0, 10.0, "m/s", "assumed human speed"),
    b("controller.joint_limits.braking_margin_rad", 0.0, 3.2, "rad", "braking margin before a joint limit"),
    b("controller.joint_limits.fallback_acceleration_rad_s2", 0.0, 1000.0, "rad/s²", "joint acceleration when the model has none"),
    b("controller.uncertainty.stop_sigma_gain", 0.0, 10.0, "1", "k of the stop distance R_H + k σ_hand"),
    b("controller.uncertainty.full_speed_sigma_m", 0.0, 10.0, "m", "σ_hand up to which the approach is at full speed"),
    b("controller.uncertainty.hold_sigma_m", 0.0, 10.0, "m", "σ_hand above which the robot holds"),
    b("controller.uncertainty.max_hand_over_sigma_m", 0.0, 10.0, "m", "largest σ_hand at a hand-over"),
    b("controller.uncertainty.single_view_steady_s", 0.0, 60.0, "s", "single-sensor time before a hand-over"),
    b("controller.uncertainty.max_view_disagreement_m", 0.0, 10.0, "m", "largest disagreement of the two views"),
    b("controller.uncertainty.ssm_sigma_gain", 0.0, 10.0, "1", "k of the SSM uncertainty"),
    b("controller.phases.hold_speed_m_s", 0.0, 10.0, "m/s", "speed that counts as holding"),
    b("controller.phases.hold_timeout_s", 0.0, 60.0, "s", "longest hold"),
    b("controller.phases.retreat_speed_m_s", 0.0, 10.0, "m/s", "retreat speed"),
    b("controller.phases.home_tolerance_m", 0.0, 10.0, "m", "distance that counts as home"),
    // The predictive mode (`[controller.predictive]`).
    b("controller.predictive.ready_point_m[]", -C, C, "m", "standby point of the tool, F_R"),
    b("controller.predictive.min_confidence", 0.0, 1.0, "", "confidence that starts the anticipation"),
    b("controller.predictive.prediction_margin_m", 0.0, 1.0, "m", "extra stop distance from a predicted point"),
    b("controller.predictive.guard_m", 0.0, 1.0, "m", "hand distance that overrides the prediction"),
    b("controller.predictive.onset_speed_m_s", 0.001, 10.0, "m/s", "hand speed of a reach onset"),
    b("controller.predictive.onset_distance_m", 0.001, 1.0, "m", "hand travel of a reach onset"),
    b("controller.predictive.rest_speed_m_s", 0.001, 10.0, "m/s", "hand speed of a reach end"),
    b("controller.predictive.sample_sigma_m", 0.001, 1.0, "m", "sigma of one hand sample about the model"),
    b("controller.predictive.ready_speed_m_s", 0.001, 5.0, "m/s", "TCP cap on the way to the ready point"),
    b("controller.predictive.body_guard_m", 0.0, 1.0, "m", "body distance below which the prediction is dropped"),
    b("controller.predictive.max_hand_over_hand_speed_m_s", 0.001, 10.0, "m/s", "hand speed below which a hand-over may be declared"),
    // The sensors (also the top-level keys of a sensor-layout file).
    b("sensors.rate_hz", 1.0, 120.0, "Hz", "depth-sensor frame rate"),
    b("sensors.person.position_m[]", -C, C, "m", "person's shoulder center, horizontal"),
    b("sensors.person.shoulder_height_m", -C, C, "m", "person's shoulder height"),
    b("sensors.*.position_m[]", -C, C, "m", "sensor position"),
    b("sensors.*.look_at_m[]", -C, C, "m", "point the sensor looks at"),
    b("sensors.kinect.horizontal_fov_deg", 0.0, 180.0, "deg", "horizontal field of view"),
    b("sensors.kinect.vertical_fov_deg", 0.0, 180.0, "deg", "vertical field of view"),
    b("sensors.kinect.min_range_m", 0.0, C, "m", "nearest depth"),
    b("sensors.kinect.max_range_m", 0.0, C, "m", "farthest depth"),
    b("sensors.kinect.focal_length_px", 1.0, 10000.0, "px", "focal length"),
    b("sensors.kinect.lateral_noise_px", 0.0, 100.0, "px", "lateral noise"),
    b("sensors.kinect.noise_scale", 0.0, 100.0, "1", "depth-noise scale"),
    b("sensors.kinect.inferred_offset_sigma_m", 0.0, 10.0, "m", "offset of inferred joints"),
    b("sensors.kinect.inferred_offset_correlation_s", 0.0, 60.0, "s", "correlation time of that offset"),
    b("sensors.kinect.occlusion_margin_m", 0.0, 10.0, "m", "occlusion margin"),
    b("sensors.kinect.drop_probability", 0.0, 1.0, "1", "probability of a dropped frame"),
    b("sensors.kinect.lr_confusion_probability", 0.0, 1.0, "1", "probability of a left/right confusion"),
    // The fusion.
    b("fusion.max_age_s", 0.0, 60.0, "s", "oldest view fused"),
    b("fusion.init_frames", 0.0, 100000.0, "frames", "frames that learn the bone lengths"),
    b("fusion.iterations", 0.0, 1000.0, "1", "solver iterations per frame"),
    b("fusion.tolerance_m", 0.0, 1.0, "m", "solver tolerance"),
    b("fusion.confidence_prior", 0.0, 1.0, "1", "confidence prior"),
    b("fusion.swap_ratio", 0.0, 10.0, "1", "left/right swap ratio"),
    b("fusion.swap_reference_max_age_s", 0.0, 60.0, "s", "oldest swap reference"),
    b("fusion.swap_min_gain_m", 0.0, 10.0, "m", "smallest gain of a swap"),
    b("fusion.constraint_step_fraction", 0.0, 1.0, "1", "bone-constraint step fraction"),
    b("fusion.uncertainty.tracked_sigma_m", 0.0, 10.0, "m", "σ of a tracked joint"),
    b("fusion.uncertainty.inferred_sigma_m", 0.0, 10.0, "m", "σ of an inferred joint"),
    b("fusion.uncertainty.single_view_sigma_m", 0.0, 10.0, "m", "σ added with one view"),
    b("fusion.uncertainty.disagreement_gain", 0.0, 100.0, "1", "gain of the view disagreement"),
    b("fusion.uncertainty.bone_shift_gain", 0.0, 100.0, "1", "gain of the bone-constraint shift"),
    b("fusion.uncertainty.max_joint_speed_m_s", 0.0, 100.0, "m/s", "joint speed for stale views"),
    b("fusion.uncertainty.max_sigma_m", 0.0, 100.0, "m", "largest σ"),
    b("fusion.uncertainty.lateral_noise_px", 0.0, 100.0, "px", "lateral noise assumed"),
    b("fusion.uncertainty.depth_noise_scale", 0.0, 100.0, "1", "depth-noise scale assumed"),
    // The calibration markers (also the keys of a marker-layout file).
    b("markers.marker_radius_m", 0.0, 0.1, "m", "marker sphere radius"),
    b("markers.distances.*", 0.0, 5.0, "m", "distance between two markers"),
    b("markers.cone.height_m", 0.0, 2.0, "m", "marker cone height"),
    b("markers.cone.base_radius_m", 0.0, 2.0, "m", "marker cone base radius"),
    b("markers.world_from_marker_frame.translation_m[]", -C, C, "m", "marker frame position"),
    b("markers.world_from_marker_frame.roll_pitch_yaw_deg[]", -360.0, 360.0, "deg", "marker frame rotation"),
    b("markers.world_from_marker_frame.quaternion_wxyz[]", -1e3, 1e3, "1", "marker frame rotation"),
    b("markers.world_from_marker_frame.rotation_rowmajor[]", -1.0, 1.0, "1", "marker frame rotation"),
    // The tests.
    b("tests[].meeting_point", 1.0, 1000.0, "1", "number of the meeting sphere, from 1 (MP1 = the first)"),
    b("tests[].human.reach_index", 0.0, 10000.0, "1", "which reach of the recording"),
    b("tests[].human.placement.world_from_recording.translation_m[]", -C, C, "m", "recording placement"),
    b("tests[].human.placement.world_from_recording.roll_pitch_yaw_deg[]", -360.0, 360.0, "deg", "recording placement"),
    b("tests[].human.placement.world_from_recording.quaternion_wxyz[]", -1e3, 1e3, "1", "recording placement"),
    b("tests[].human.body_position_m[]", -C, C, "m", "synthetic person's shoulder center"),
    b("tests[].human.shoulder_height_m", -C, C, "m", "synthetic person's shoulder height"),
    b("tests[].human.hand_start_m[]", -C, C, "m", "start of the synthetic hand path"),
    b("tests[].human.duration_s", 0.1, 60.0, "s", "synthetic reach duration at factor 1"),
    // The faults (`handover_perception::faults` checks the finer rules).
    b("faults.*.outages[].start_s", 0.0, 3600.0, "s", "outage start"),
    b("faults.*.outages[].duration_s", 0.0, 3600.0, "s", "outage duration"),
    b("faults.*.frozen[].start_s", 0.0, 3600.0, "s", "frozen-frame window start"),
    b("faults.*.frozen[].duration_s", 0.0, 3600.0, "s", "frozen-frame window duration"),
    b("faults.*.swap_bursts[].start_s", 0.0, 3600.0, "s", "left/right swap window start"),
    b("faults.*.swap_bursts[].duration_s", 0.0, 3600.0, "s", "left/right swap window duration"),
    b("faults.*.jumps[].start_s", 0.0, 3600.0, "s", "detector jump start"),
    b("faults.*.jumps[].duration_s", 0.0, 3600.0, "s", "detector jump duration"),
    b("faults.*.jumps[].offset_m[]", -2.0, 2.0, "m", "detector jump offset"),
    b("faults.*.outlier_probability", 0.0, 1.0, "1", "probability of an outlier per frame"),
    b("faults.*.outlier_magnitude_m", 0.0, 2.0, "m", "outlier size"),
    b("faults.*.extra_noise_sigma_m", 0.0, 1.0, "m", "extra noise"),
    b("faults.*.latency_s", 0.0, 2.0, "s", "delivery latency"),
    b("faults.*.jitter_s", 0.0, 1.0, "s", "delivery jitter"),
    b("faults.*.calibration_error.translation_m[]", -1.0, 1.0, "m", "calibration error, translation"),
    b("faults.*.calibration_error.rotation_deg[]", -45.0, 45.0, "deg", "calibration error, rotation"),
];

/// A key outside its range, or not finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {}: {}", show(*.value), describe(*.bound))]
pub struct BoundError {
    /// The key as written in its file, with its indices (`speed_factors[0]`).
    pub key: String,
    /// The value found.
    pub value: f64,
    /// Its range, when the key has one in [`BOUNDS`] (a key without one must only be
    /// finite).
    pub bound: Option<Bound>,
}

/// A value as a user would write it: `1e308` rather than 309 digits.
fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn describe(bound: Option<Bound>) -> String {
    match bound {
        Some(b) if b.unit == "1" => format!(
            "must be finite and within [{}, {}] ({})",
            b.min, b.max, b.what
        ),
        Some(b) => format!(
            "must be finite and within [{}, {}] {} ({})",
            b.min, b.max, b.unit, b.what
        ),
        None => "must be finite".to_owned(),
    }
}

/// The entry of [`BOUNDS`] for `key` (indices written `[]`, e.g. `speed_factors[]`).
pub fn bound_of(key: &str) -> Option<&'static Bound> {
    BOUNDS.iter().find(|b| key_matches(b.key, key))
}

fn key_matches(pattern: &str, key: &str) -> bool {
    let (mut p, mut k) = (pattern.split('.'), key.split('.'));
    loop {
        match (p.next(), k.next()) {
            (None, None) => return true,
            (Some(ps), Some(ks)) => {
                if !(ps == ks || (ps == "*" && !ks.contains('['))) {
                    return false;
                }
            }
            _ => return false,
        }
    }
}

/// Checks one value against the entry of `table_key` (indices `[]`); `shown_key` is the key
/// as the user wrote it (with its indices), for the message.
///
/// # Errors
/// [`BoundError`] when `value` is not finite or outside the range.
pub fn check(table_key: &str, shown_key: &str, value: f64) -> Result<(), BoundError> {
    let bound = bound_of(table_key).copied();
    let ok = value.is_finite() && bound.is_none_or(|b| (b.min..=b.max).contains(&value));
    if ok {
        Ok(())
    } else {
        Err(BoundError {
            key: shown_key.to_owned(),
            value,
            bound,
        })
    }
}

/// Every numeric leaf of `value` (serialized to TOML) as `(table key, shown key, value,
/// is_float)`, the table key under `table_prefix`, the shown key under `shown_prefix`.
fn leaves<T: Serialize + ?Sized>(
    value: &T,
    table_prefix: &str,
    shown_prefix: &str,
) -> Vec<(String, String, f64, bool)> {
    let mut out = Vec::new();
    // A value that cannot be serialized has no numbers to check (not expected: every
    // configuration type serializes).
    if let Ok(v) = toml::Value::try_from(value) {
        walk(
            &v,
            table_prefix.to_owned(),
            shown_prefix.to_owned(),
            &mut out,
        );
    }
    out
}

fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_owned()
    } else {
        format!("{prefix}.{name}")
    }
}

fn walk(v: &toml::Value, table: String, shown: String, out: &mut Vec<(String, String, f64, bool)>) {
    match v {
        toml::Value::Float(x) => out.push((table, shown, *x, true)),
        toml::Value::Integer(i) => out.push((table, shown, *i as f64, false)),
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                walk(x, format!("{table}[]"), format!("{shown}[{i}]"), out);
            }
        }
        toml::Value::Table(t) => {
            for (k, x) in t {
                walk(x, join(&table, k), join(&shown, k), out);
            }
        }
        _ => {}
    }
}

/// Checks every numeric key of `value` (any configuration type; its keys are looked up under
/// `table_prefix` in [`BOUNDS`] and shown under `shown_prefix`): floats must be finite, and
/// every key with an entry must be inside its range. Integer keys without an entry (a seed)
/// are not checked.
///
/// # Errors
/// The first [`BoundError`], in key order.
pub fn check_all<T: Serialize + ?Sized>(
    value: &T,
    table_prefix: &str,
    shown_prefix: &str,
) -> Result<(), BoundError> {
    for (table, shown, x, is_float) in leaves(value, table_prefix, shown_prefix) {
        if is_float || bound_of(&table).is_some() {
            check(&table, &shown, x)?;
        }
    }
    Ok(())
}

/// The float keys of `value` (under `table_prefix`) that have no entry in [`BOUNDS`]: what a
/// test asserts is empty, so that no key goes unbounded.
pub fn unbounded_keys<T: Serialize + ?Sized>(value: &T, table_prefix: &str) -> Vec<String> {
    let mut keys: Vec<String> = leaves(value, table_prefix, "")
        .into_iter()
        .filter(|(table, _, _, is_float)| *is_float && bound_of(table).is_none())
        .map(|(table, _, _, _)| table)
        .collect();
    keys.dedup();
    keys
}

/// [`BOUNDS`] as a Markdown table (key, range, unit, meaning): the body of
/// `docs/config-bounds.md`.
pub fn markdown_table() -> String {
    let mut s = String::from("| key | min | max | unit | what |\n|---|---|---|---|---|\n");
    for b in BOUNDS {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            b.key, b.min, b.max, b.unit, b.what
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_match_with_indices_and_wildcards() {
        assert!(key_matches(
            "faults.*.latency_s",
            "faults.sensor_b.latency_s"
        ));
        assert!(key_matches(
            "sensors.*.position_m[]",
            "sensors.sensor_a.position_m[]"
        ));
        assert!(!key_matches("faults.*.latency_s", "faults.latency_s"));
        assert!(key_matches("speed_factors[]", "speed_factors[]"));
        assert!(!key_matches("speed_factors[]", "speed_factors"));
        assert_eq!(bound_of("rate_hz").map(|b| b.max), Some(1000.0));
        assert_eq!(bound_of("sensors.rate_hz").map(|b| b.max), Some(120.0));
    }

    #[test]
    fn check_names_the_key_and_the_range() {
        let e = check("speed_factors[]", "speed_factors[0]", 1e308).unwrap_err();
        assert_eq!(
            e.to_string(),
            "speed_factors[0] = 1e308: must be finite and within [0.1, 10] (time-scaling factor of the reach duration T)"
        );
        let e = check("unknown_s", "unknown_s", f64::NAN).unwrap_err();
        assert_eq!(e.to_string(), "unknown_s = NaN: must be finite");
        assert!(check("rate_hz", "rate_hz", 1000.0).is_ok());
    }

    #[test]
    fn every_key_of_the_table_is_unique_and_its_range_is_ordered() {
        for (i, b) in BOUNDS.iter().enumerate() {
            assert!(
                b.min <= b.max && b.min.is_finite() && b.max.is_finite(),
                "{}",
                b.key
            );
            assert!(
                !BOUNDS[..i].iter().any(|o| o.key == b.key),
                "{} twice",
                b.key
            );
        }
    }
}
