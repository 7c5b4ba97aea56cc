//! Building everything an experiment needs once: robot, controller parameters, servo,
//! sensors (calibrated at start-up, as in the paper's §4.1), and each test's recording.

use std::path::Path;

use handover_calib::{CalibParams, RenderParams, calibrate_sensor, render_marker_cloud};
use handover_control::ControllerParams;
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

/// Prepares an experiment from `scenario`; relative paths in it are resolved against
/// `base_dir` (the scenario file's folder).
///
/// # Errors
/// [`SimError`] naming what is wrong: the robot, the controller configuration, the sensors
/// or calibration, or a test's recording.
pub fn prepare(
    scenario: Scenario,
    base_dir: Option<&Path>,
) -> Result<PreparedExperiment, SimError> {
    scenario.validate("scenario")?;
    let model = build_model(&scenario, base_dir)?;
    let params = ControllerParams::try_from(scenario.controller.clone())?;
    if params.q0_rad.len() != model.dof() {
        return Err(SimError::ControllerUnfit(format!(
            "q0_rad has {} values but the arm has {} joints",
            params.q0_rad.len(),
            model.dof()
        )));
    }
    let servo = FirstOrderServo {
        time_constants_s: vec![scenario.servo.time_constant_s; model.dof()],
        substeps: scenario.servo.substeps,
    };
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
    let mut recordings = Vec::with_capacity(scenario.tests.len());
    for test in &scenario.tests {
        let mp = scenario.workspace.meeting_spheres[test.meeting_point].center_m;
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
    Ok(PreparedExperiment {
        scenario,
        model,
        params,
        servo,
        rig,
        calibration,
        recordings,
    })
}
