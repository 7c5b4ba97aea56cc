//! Checks of the predictive mode's ready point `[controller.predictive] ready_point_m`
//! (issue 15): where the tool waits must be somewhere the arm may be and the person is not.
//!
//! Run only when a test runs in the predictive mode:
//! - [`check_ready_point_in_workspace`] (from [`crate::Scenario::validate`]): the point lies
//!   inside the operational sphere V_OS (`|p − c_OS| ≤ R_OS`: the tool moves there, and
//!   V_OS is where the robot works), clear of the table (within the table's footprint it
//!   must be at least [`READY_POINT_TABLE_CLEARANCE_M`] above the top face,
//!   `z ≥ z_top + clearance`: the tool's capsule must not touch it) and outside every
//!   meeting sphere V_MP (`|p − c| > r`: the tool waits outside them, as the key's
//!   documentation promises; inside one, a hand there would be met by a tool that is not
//!   waiting but already in the hand-over zone);
//! - reachable: [`handover_control::ready_configuration`] in [`crate::prepare`] (an error
//!   naming `controller.predictive.ready_point_m` with the remaining position error);
//! - [`check_ready_point_clear_of_people`] (from [`crate::prepare`]): at the first frame of
//!   every predictive test (the person standing at their nominal placement before the reach,
//!   speed factor 1 or the first one; a test without frames is an error), the point is at least `body_guard_m` from the surface of
//!   every body capsule (`|p − axis| − r`, `handover_core::body_capsules` of the true
//!   skeleton): the waiting tool is outside the distance at which the predictive mode would
//!   send it back there. The random offsets of a campaign (a few cm) are not checked.

use handover_core::{Point3, body_capsules};

use crate::error::SimError;
use crate::experiment::{PreparedExperiment, RunPlan};
use crate::scenario::Scenario;

/// The full key of the ready point in a scenario file.
pub const READY_POINT_KEY: &str = "controller.predictive.ready_point_m";

/// Least height (m) of the ready point above the table's top face, within its footprint:
/// the tool's capsule around the waiting tool point (the built-in iiwa's flange link has
/// radius 0.055 m) plus a margin, so the waiting tool does not touch the table.
pub const READY_POINT_TABLE_CLEARANCE_M: f64 = 0.10;

fn error(origin: &str, why: String) -> SimError {
    SimError::Scenario {
        origin: origin.to_owned(),
        reason: format!("{READY_POINT_KEY}: {why}"),
    }
}

/// The ready point inside V_OS and not inside (or below) the table; see the module docs.
///
/// # Errors
/// [`SimError::Scenario`] naming `origin`, [`READY_POINT_KEY`] and the reason.
pub(crate) fn check_ready_point_in_workspace(
    scenario: &Scenario,
    origin: &str,
) -> Result<(), SimError> {
    let p = Point3::from(scenario.controller.predictive.ready_point_m);
    let ws = &scenario.workspace;
    let os = &ws.operational_sphere;
    let d = (p - os.center_m).norm();
    if !os.contains(&p) {
        return Err(error(
            origin,
            format!(
                "{:?} m is outside the operational sphere V_OS ({d:.3} m from its center, radius {} m): the tool waits there, so it must be where the robot works",
                [p.x, p.y, p.z],
                os.radius_m
            ),
        ));
    }
    let (lo, hi) = ws.table.bounds_m();
    let over = p.x >= lo[0] && p.x <= hi[0] && p.y >= lo[1] && p.y <= hi[1];
    if over && p.z <= hi[2] {
        return Err(error(
            origin,
            format!(
                "{:?} m is inside or below the table (its top at z = {} m): the tool must wait above it",
                [p.x, p.y, p.z],
                hi[2]
            ),
        ));
    }
    if over && p.z < hi[2] + READY_POINT_TABLE_CLEARANCE_M {
        return Err(error(
            origin,
            format!(
                "{:?} m is {:.3} m above the table top (z = {} m), less than the clearance {READY_POINT_TABLE_CLEARANCE_M} m the waiting tool needs",
                [p.x, p.y, p.z],
                p.z - hi[2],
                hi[2]
            ),
        ));
    }
    for (k, s) in ws.meeting_spheres.iter().enumerate() {
        let d = (p - s.center_m).norm();
        if d <= s.radius_m {
            return Err(error(
                origin,
                format!(
                    "{:?} m is inside meeting sphere workspace.meeting_spheres[{k}] ({d:.3} m from its center {:?} m, radius {} m): the tool waits outside every meeting sphere",
                    [p.x, p.y, p.z],
                    [s.center_m.x, s.center_m.y, s.center_m.z],
                    s.radius_m
                ),
            ));
        }
    }
    Ok(())
}

/// The ready point at least `body_guard_m` from every predictive test's person at their
/// placement (first frame); see the module docs.
///
/// # Errors
/// [`SimError::Scenario`] naming `origin`, [`READY_POINT_KEY`], the test, the body part and
/// the distance; or the error of building a test's motion.
pub(crate) fn check_ready_point_clear_of_people(
    prepared: &PreparedExperiment,
    origin: &str,
) -> Result<(), SimError> {
    let s = &prepared.scenario;
    let pr = &prepared.predictive_params.predictive;
    let p = Point3::from(pr.ready_point_m);
    let factor = s.speed_factors.iter().position(|f| *f == 1.0).unwrap_or(0);
    for test in 0..s.tests.len() {
        if prepared.mode_of(test) != handover_control::ControllerMode::Predictive {
            continue;
        }
        let motion = prepared.motion(RunPlan { test, factor })?;
        let Some(first) = motion.frames.first() else {
            return Err(error(
                origin,
                format!(
                    "test '{}' has no frames: the ready point cannot be checked against its person",
                    s.tests[test].name
                ),
            ));
        };
        for (k, capsule) in body_capsules(first).iter().enumerate() {
            let Some(c) = capsule else { continue };
            let d = c.distance_to_point(&p);
            if d < pr.body_guard_m {
                return Err(error(
                    origin,
                    format!(
                        "{:?} m is {d:.3} m from the {:?} of test '{}' standing at its placement, closer than controller.predictive.body_guard_m = {} m: the tool would wait in the person",
                        [p.x, p.y, p.z],
                        handover_core::BodyPart::ALL[k],
                        s.tests[test].name,
                        pr.body_guard_m
                    ),
                ));
            }
        }
    }
    Ok(())
}
