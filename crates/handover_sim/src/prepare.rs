//! Building everything an experiment needs once: robot, controller parameters, servo,
//! sensors (calibrated at start-up, as in the paper's §4.1), and each test's recording.

use std::path::Path;

use handover_calib::{CalibParams, RenderParams, calibrate_sensor, render_marker_cloud};
use handover_control::{ControllerMode, ControllerParams, ready_configuration};
use handover_core::Pose;
use handover_results::CalibrationSummary;
use handover_robot::{ArmModel, FirstOrderServo};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::SimError;
use crate::experiment::PreparedExperiment;
use crate::human::prepare_recording;
use crate::pipeline::SensorRig;
use crate::scenario::{HumanSource, Scenario, Sensing};

/// Number of marker-cloud frames rendered and averaged per sensor at start-up.
pub const CALIBRATION_FRAMES: usize = 5;

/// Seed offset of the calibration streams (kept apart from the runs' streams).
const CALIBRATION_SEED_SALT: u64 = 0xCA1B_0000;

/// Builds the robot model named by the scenario.
fn build_model(scenario: &Scenario, base_dir: Option<&Path>) -> Result<ArmModel, SimError> {
    let r = &scenario.robot;
    if r.model == "iiwa14" {
        return Ok(ArmModel::iiwa14());
    }
    let path = match base_dir {
        Some(d) if Path::new(&r.model).is_relative() => d.join(&r.model),
        _ => Path::new(&r.model).to_path_buf(),
    };
    let model = ArmModel::from_urdf_file(&path, r.base_frame.as_deref(), r.tip_frame.as_deref())?;
    let missing = model.joints_without_velocity_limit();
    if !missing.is_empty() {
        return Err(SimError::RobotUnfit(format!(
            "{}: joints {missing:?} have no velocity limit; give them one in the URDF before controlling the arm",
            path.display()
        )));
    }
    Ok(model)
}

/// The robot side of `scenario` (validated beforehand): the arm, its validated controller
/// parameters and its servo model; shared by [`prepare`] and the live loop.
/// [`prepare_robot_from`] with the name `scenario` in errors.
///
/// # Errors
/// As [`prepare_robot_from`].
pub fn prepare_robot(
    scenario: &Scenario,
    base_dir: Option<&Path>,
) -> Result<(ArmModel, ControllerParams, FirstOrderServo), SimError> {
    prepare_robot_from(scenario, "scenario", base_dir)
}

/// The robot side of `scenario` read from `origin` (validated beforehand): the arm, its
/// validated controller parameters (with `controller.q0_rad` inside the arm's joint limits)
/// and its servo model.
///
/// # Errors
/// [`SimError`] naming the robot or controller configuration that does not fit; a `q0_rad`
/// outside the limits as [`SimError::Scenario`] naming `origin`, the key and the range.
pub fn prepare_robot_from(
    scenario: &Scenario,
    origin: &str,
    base_dir: Option<&Path>,
) -> Result<(ArmModel, ControllerParams, FirstOrderServo), SimError> {
    let bad = |reason: String| SimError::Scenario {
        origin: origin.to_owned(),
        reason,
    };
    let model = build_model(scenario, base_dir)?;
    let params = ControllerParams::try_from(scenario.controller_config())?;
    if params.q0_rad.len() != model.dof() {
        return Err(SimError::ControllerUnfit(format!(
            "q0_rad has {} values but the arm has {} joints",
            params.q0_rad.len(),
            model.dof()
        )));
    }
    for (i, (q, j)) in params.q0_rad.iter().zip(&model.joints).enumerate() {
        if !(j.limits.lower..=j.limits.upper).contains(q) {
            return Err(bad(format!(
                "controller.q0_rad[{i}] = {q}: must be within the joint limits of joint '{}', [{}, {}]",
                j.name, j.limits.lower, j.limits.upper
            )));
        }
    }
    let servo = FirstOrderServo {
        time_constants_s: vec![scenario.servo.time_constant_s; model.dof()],
        substeps: scenario.servo.substeps,
    };
    Ok((model, params, servo))
}

/// Prepares an experiment from `scenario` (the embedded default's or a file's, named
/// `scenario` in errors); relative paths in it are resolved against `base_dir`.
/// [`prepare_from`] with the file's name.
///
/// # Errors
/// As [`prepare_from`].
pub fn prepare(
    scenario: Scenario,
    base_dir: Option<&Path>,
) -> Result<PreparedExperiment, SimError> {
    prepare_from(scenario, "scenario", base_dir)
}

/// The one validation of a scenario and the preparation of its experiment: what `handover
/// config check` runs and what `handover run` and `handover sweep` run before any work.
/// Relative paths in `scenario` are resolved against `base_dir` (the folder of the file
/// `origin`).
///
/// In order: [`Scenario::validate`] (every number finite and inside its range, every key's
/// own rules), the robot model, `controller.q0_rad` inside the arm's joint limits, each
/// test's recording, then the length of every run against
/// [`handover_core::bounds::MAX_TICKS_PER_RUN`] and of all of them together against
/// [`handover_core::bounds::MAX_TICKS_PER_EXPERIMENT`] (so that memory and time are bounded
/// before anything runs), and last the sensors and their start-up calibration.
///
/// # Errors
/// [`SimError::Scenario`] naming `origin`, the key and the allowed range; or what building the
/// robot, a recording or the calibration returns.
pub fn prepare_from(
    scenario: Scenario,
    origin: &str,
    base_dir: Option<&Path>,
) -> Result<PreparedExperiment, SimError> {
    scenario.validate(origin)?;
    let (model, params, servo) = prepare_robot_from(&scenario, origin, base_dir)?;
    // The predictive mode starts from the ready pose (it replaces q0 there), computed only
    // when a test runs in that mode.
    let uses_predictive = scenario
        .tests
        .iter()
        .any(|t| t.mode(scenario.controller.mode) == ControllerMode::Predictive);
    let predictive_params = if uses_predictive {
        let mut p = params.clone();
        p.mode = ControllerMode::Predictive;
        p.q0_rad = ready_configuration(&model, &p).map_err(|e| SimError::Scenario {
            origin: origin.to_owned(),
            reason: format!("controller.{e}"),
        })?;
        p
    } else {
        params.clone()
    };
    let params = ControllerParams {
        mode: ControllerMode::Reactive,
        ..params
    };
    let mut recordings = Vec::with_capacity(scenario.tests.len());
    for test in &scenario.tests {
        let mp = scenario.workspace.meeting_spheres[test.meeting_index()].center_m;
        recordings.push(match test.human {
            HumanSource::Recording { .. } => Some(prepare_recording(
                test,
                mp,
                &scenario.workspace.table,
                base_dir,
            )?),
            HumanSource::MinimumJerk { .. } => None,
        });
    }
    check_run_lengths(&scenario, &recordings, origin)?;
    let mut calibration = Vec::new();
    let rig = match scenario.sensing {
        Sensing::Ideal => None,
        Sensing::VirtualKinects => {
            let kinects = scenario
                .sensors
                .sensors()
                .map_err(|source| SimError::Sensors { source })?;
            let mut used = [Pose::identity(); 2];
            let mut calibration_sigma_m = [0.0; 2];
            for (i, k) in kinects.iter().enumerate() {
                let truth = k.world_from_sensor;
                used[i] = if scenario.calibrate_sensors {
                    let mut rng = ChaCha8Rng::seed_from_u64(
                        scenario.seed ^ (CALIBRATION_SEED_SALT + i as u64),
                    );
                    let clouds: Vec<_> = (0..CALIBRATION_FRAMES)
                        .map(|_| {
                            render_marker_cloud(
                                &scenario.markers,
                                &truth,
                                &RenderParams::default(),
                                &mut rng,
                            )
                        })
                        .collect();
                    let cal = calibrate_sensor(&scenario.markers, &clouds, &CalibParams::default())
                        .map_err(|source| SimError::Calibration {
                            sensor: k.name.clone(),
                            source,
                        })?;
                    let rms = cal.report.markers.iter().map(|m| m.fit_rms_m).sum::<f64>()
                        / cal.report.markers.len().max(1) as f64;
                    calibration.push(CalibrationSummary::new(
                        &k.name,
                        &cal.world_from_sensor,
                        &truth,
                        rms,
                    ));
                    // The calibration's own claim (its 95 % workspace error) enters every
                    // fused joint's σ (half the 95 % radius).
                    calibration_sigma_m[i] = 0.5 * cal.report.workspace_error_p95_m;
                    cal.world_from_sensor
                } else {
                    truth
                };
                // An injected calibration error (`[faults.<sensor>] calibration_error`):
                // world_from_sensor_used = world_from_sensor_est · error.
                used[i] = scenario.faults.sensor(i).1.world_from_sensor_used(&used[i]);
            }
            Some(SensorRig {
                kinects,
                world_from_sensor_used: used,
                calibration_sigma_m,
            })
        }
    };
    let prepared = PreparedExperiment {
        scenario,
        model,
        params,
        predictive_params,
        servo,
        rig,
        calibration,
        recordings,
    };
    // The ready point clear of every predictive test's person at their placement.
    if uses_predictive {
        crate::ready_point::check_ready_point_clear_of_people(&prepared, origin)?;
    }
    Ok(prepared)
}

/// The longest a run of `test` (reach duration `reach_s` at factor 1) at speed factor
/// `factor` can last (s): the lead time, the scaled reach, the longest wait and the time
/// after the hand-over, plus one tick.
pub fn longest_run_s(scenario: &Scenario, reach_s: f64, factor: f64) -> f64 {
    scenario.lead_time_s
        + reach_s * factor
        + scenario.max_wait_after_hand_stop_s
        + scenario.after_hand_over_s
        + 1.0 / scenario.rate_hz
}

/// Checks the longest run and the sum of all runs against the tick budgets
/// ([`handover_core::bounds::MAX_TICKS_PER_RUN`], `MAX_TICKS_PER_EXPERIMENT`).
fn check_run_lengths(
    scenario: &Scenario,
    recordings: &[Option<crate::human::PreparedRecording>],
    origin: &str,
) -> Result<(), SimError> {
    use handover_core::bounds::{MAX_TICKS_PER_EXPERIMENT, MAX_TICKS_PER_RUN};
    let mut total = 0.0f64;
    for (test, rec) in scenario.tests.iter().zip(recordings) {
        let reach_s = match (&test.human, rec) {
            (HumanSource::MinimumJerk { duration_s, .. }, _) => *duration_s,
            (_, Some(r)) => r.duration_s,
            (_, None) => 0.0,
        };
        for &f in &scenario.speed_factors {
            let run_s = longest_run_s(scenario, reach_s, f);
            let ticks = (run_s * scenario.rate_hz).ceil();
            if ticks.is_nan() || ticks > MAX_TICKS_PER_RUN as f64 {
                return Err(SimError::Scenario {
                    origin: origin.to_owned(),
                    reason: format!(
                        "run {}_x{f} may last {run_s:.1} s (lead_time_s + T × speed factor + max_wait_after_hand_stop_s + after_hand_over_s, T = {reach_s:.2} s), {ticks} ticks at rate_hz = {}: at most {MAX_TICKS_PER_RUN} ticks per run are allowed",
                        test.name, scenario.rate_hz
                    ),
                });
            }
            total += ticks;
        }
    }
    if total.is_nan() || total > MAX_TICKS_PER_EXPERIMENT as f64 {
        return Err(SimError::Scenario {
            origin: origin.to_owned(),
            reason: format!(
                "the {} runs ({} tests × {} speed_factors) may last {total} ticks together at rate_hz = {}: at most {MAX_TICKS_PER_EXPERIMENT} are allowed (shorten max_wait_after_hand_stop_s or run fewer tests or speeds)",
                scenario.tests.len() * scenario.speed_factors.len(),
                scenario.tests.len(),
                scenario.speed_factors.len(),
                scenario.rate_hz
            ),
        });
    }
    Ok(())
}
