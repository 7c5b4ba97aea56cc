//! The experiment: every test at every speed factor, run in parallel. It only runs: what
//! the ticks mean (metrics, checks, findings, the summary and its files) is
//! `handover_results`'.
//!
//! Runs are independent and each has its own random stream, seeded from the scenario seed
//! and the run's position in the list, so results do not depend on the thread count or on
//! the order in which rayon schedules them.

use handover_control::{ControllerMode, ControllerParams, ReachPrediction};
use handover_core::{Point3, Vector3};
use handover_results::{
    CalibrationSummary, MIN_BODY_CLEARANCE_M, MetricsContext, PREDICTION_FRACTIONS,
    PredictionCheck, PredictionSample, RunResult, SafetyLimits, StageTimings, Summary,
    SummaryHeader, Violations, check_tick, compute_metrics,
};
use handover_robot::{ArmModel, FirstOrderServo};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::SimError;
use crate::human::{HumanMotion, PreparedRecording, recorded_motion, synthetic_motion};
use crate::pipeline::{Pipeline, SensorRig, SimClock};
use crate::scenario::Scenario;
use crate::scenario::{FaultsConfig, HumanSource};

/// Seed offset of the fault injectors' streams (kept apart from the run's sensor stream).
const FAULT_SEED_SALT: u64 = 0xFA17_0000;

/// The physics floor of the waiting time (s): a tool `distance_m` from the hand's rest point
/// at the reach onset needs `(distance − R_H) / v_max` to come within R_H of it at the cap,
/// so the person, whose reach takes `reach_duration_s`, waits at least that minus the reach
/// (never less than 0).
pub fn physics_wait_floor_s(
    distance_m: f64,
    hand_stop_distance_m: f64,
    max_tcp_speed_m_s: f64,
    reach_duration_s: f64,
) -> f64 {
    ((distance_m - hand_stop_distance_m).max(0.0) / max_tcp_speed_m_s - reach_duration_s).max(0.0)
}

/// The prediction of each tick (`predictions[k]` of `ticks[k]`) judged at the
/// [`PREDICTION_FRACTIONS`] of the reach: the last tick at or before `onset + f T`, against
/// the true endpoint `hand_at_stop` and the true arrival `hand_stop_time_s`.
fn prediction_check(
    ticks: &[handover_core::TickRecord],
    predictions: &[Option<ReachPrediction>],
    onset_s: f64,
    reach_duration_s: f64,
    hand_stop_time_s: f64,
    hand_at_stop: Point3,
    meeting_index: usize,
) -> PredictionCheck {
    let samples = PREDICTION_FRACTIONS
        .iter()
        .map(|&fraction| {
            let at = onset_s + fraction * reach_duration_s;
            let p = ticks
                .iter()
                .zip(predictions)
                .rev()
                .find(|(t, _)| t.t_s <= at + 1e-9)
                .and_then(|(_, p)| *p);
            PredictionSample {
                fraction,
                endpoint_error_m: p.map(|p| (p.endpoint_m - hand_at_stop).norm()),
                endpoint_with_prior_error_m: p
                    .map(|p| (p.endpoint_with_prior_m - hand_at_stop).norm()),
                arrival_error_s: p.map(|p| p.arrival_s - hand_stop_time_s),
                meeting_sphere_correct: p.map(|p| p.meeting_sphere == Some(meeting_index)),
                confidence: p.map(|p| p.confidence),
                endpoint_sigma_m: p.map(|p| p.endpoint_sigma_m).filter(|s| s.is_finite()),
            }
        })
        .collect();
    PredictionCheck { samples }
}

/// Everything prepared once for an experiment.
#[derive(Debug)]
pub struct PreparedExperiment {
    /// The scenario.
    pub scenario: Scenario,
    /// The arm.
    pub model: ArmModel,
    /// Validated controller parameters of the scenario's `[controller]`, in the reactive
    /// mode (what the reactive tests run with).
    pub params: ControllerParams,
    /// The same in the predictive mode, q0 = the ready pose
    /// (`handover_control::ready_configuration`); equal to `params` when no test is
    /// predictive.
    pub predictive_params: ControllerParams,
    /// The servo model.
    pub servo: FirstOrderServo,
    /// The sensors (None with ideal sensing).
    pub rig: Option<SensorRig>,
    /// Calibration report of each sensor, when calibration ran.
    pub calibration: Vec<CalibrationSummary>,
    /// Recordings prepared per test (None for synthetic tests).
    pub recordings: Vec<Option<PreparedRecording>>,
}

/// What one run may change against the prepared experiment
/// ([`PreparedExperiment::run_variant`]); [`PreparedExperiment::default_variant`] changes
/// nothing.
#[derive(Debug, Clone, Copy)]
pub struct RunVariant<'a> {
    /// Seed of the run's sensor stream; the fault injectors are seeded from it too (apart).
    pub seed: u64,
    /// The faults injected into the sensors' views.
    pub faults: &'a FaultsConfig,
    /// The sensors (their true poses and the poses fusion uses); `None` with ideal sensing.
    pub rig: Option<&'a SensorRig>,
    /// Rigid translation of the person (m, world frame), added to every joint of the true
    /// skeleton at every tick: the same as translating the placement `world_from_recording`
    /// (or the whole synthetic body and hand path) by it. The workspace does not move.
    pub person_offset_m: Vector3,
}

/// One planned run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPlan {
    /// Index of the test in `scenario.tests`.
    pub test: usize,
    /// Index of the factor in `scenario.speed_factors`.
    pub factor: usize,
}

impl PreparedExperiment {
    /// The runs, test-major, in a fixed order.
    pub fn plan(&self) -> Vec<RunPlan> {
        (0..self.scenario.tests.len())
            .flat_map(|test| {
                (0..self.scenario.speed_factors.len()).map(move |factor| RunPlan { test, factor })
            })
            .collect()
    }

    /// The controller mode of test `test` (its override, else the scenario's).
    pub fn mode_of(&self, test: usize) -> ControllerMode {
        self.scenario.tests[test].mode(self.scenario.controller.mode)
    }

    /// The controller parameters of test `test`: [`PreparedExperiment::predictive_params`]
    /// in the predictive mode, else [`PreparedExperiment::params`].
    pub fn params_for(&self, test: usize) -> &ControllerParams {
        match self.mode_of(test) {
            ControllerMode::Predictive => &self.predictive_params,
            ControllerMode::Reactive => &self.params,
        }
    }

    fn meeting_point(&self, test: usize) -> Point3 {
        self.scenario.workspace.meeting_spheres[self.scenario.tests[test].meeting_index()].center_m
    }

    /// The person's motion for one run.
    ///
    /// # Errors
    /// [`SimError::Human`] if the motion cannot be built.
    pub fn motion(&self, plan: RunPlan) -> Result<HumanMotion, SimError> {
        let s = &self.scenario;
        let test = &s.tests[plan.test];
        let f = s.speed_factors[plan.factor];
        match (&test.human, &self.recordings[plan.test]) {
            (HumanSource::Recording { .. }, Some(prep)) => {
                recorded_motion(test, prep, f, s.lead_time_s, s.rate_hz)
            }
            (HumanSource::MinimumJerk { .. }, _) => synthetic_motion(
                test,
                self.meeting_point(plan.test),
                f,
                s.lead_time_s,
                s.rate_hz,
            ),
            _ => Err(SimError::Human {
                test: test.name.clone(),
                reason: "recording was not prepared".into(),
            }),
        }
    }

    /// Runs one planned run to its end (hand-over + `after_hand_over_s`, or the waiting
    /// limit).
    ///
    /// # Errors
    /// [`SimError::Human`] if the motion cannot be built.
    pub fn run(&self, plan: RunPlan) -> Result<RunResult, SimError> {
        let motion = self.motion(plan)?;
        self.run_variant(plan, &motion, &self.default_variant(plan))
    }

    /// The seed of a planned run's random streams: the scenario seed mixed with the run's
    /// position in the plan.
    pub fn run_seed(&self, plan: RunPlan) -> u64 {
        self.scenario.seed
            ^ (((plan.test as u64) << 32) | plan.factor as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
    }

    /// What [`PreparedExperiment::run`] uses for `plan`: [`PreparedExperiment::run_seed`],
    /// the scenario's faults, the prepared sensors and no shift of the person.
    pub fn default_variant(&self, plan: RunPlan) -> RunVariant<'_> {
        RunVariant {
            seed: self.run_seed(plan),
            faults: &self.scenario.faults,
            rig: self.rig.as_ref(),
            person_offset_m: Vector3::zeros(),
        }
    }

    /// Runs one planned run with `motion` (as [`PreparedExperiment::motion`] builds it for
    /// `plan`) and what `variant` changes against the prepared experiment (a campaign case:
    /// its seed, faults, sensor poses and a rigid shift of the person). With
    /// [`PreparedExperiment::default_variant`] this is [`PreparedExperiment::run`].
    ///
    /// # Errors
    /// [`SimError::Sensors`] or [`SimError::Controller`] if the pipeline cannot be built
    /// (e.g. invalid faults).
    pub fn run_variant(
        &self,
        plan: RunPlan,
        motion: &HumanMotion,
        variant: &RunVariant<'_>,
    ) -> Result<RunResult, SimError> {
        let s = &self.scenario;
        let test = &s.tests[plan.test];
        let factor = s.speed_factors[plan.factor];
        let seed = variant.seed;
        let rng = ChaCha8Rng::seed_from_u64(seed);
        let params = self.params_for(plan.test);
        let mut pipeline = Pipeline::new(
            &self.model,
            params,
            &s.workspace,
            &s.fusion,
            &self.servo,
            variant.rig,
            motion.arm,
            s.rate_hz,
            rng,
            variant.faults,
            seed ^ FAULT_SEED_SALT,
        )?;
        let shift = variant.person_offset_m;
        let shifted = shift != Vector3::zeros();
        let end_by_s = motion.hand_stop_time_s + s.max_wait_after_hand_stop_s;
        let limits = SafetyLimits {
            max_tcp_speed_m_s: params.max_tcp_speed_m_s,
            hand_stop_distance_m: s.workspace.hand_stop_distance_m,
            min_body_clearance_m: MIN_BODY_CLEARANCE_M,
        };
        // Defence in depth (validation bounds this already, see `prepare_from`): a checked
        // tick budget, so that a caller that skipped validation gets an error, not an
        // allocation of terabytes or a run that never ends.
        let max_ticks = ((end_by_s + s.after_hand_over_s) * s.rate_hz).ceil() + 1.0;
        if !(max_ticks.is_finite()
            && max_ticks >= 0.0
            && max_ticks <= handover_core::bounds::MAX_TICKS_PER_RUN as f64)
        {
            return Err(SimError::Human {
                test: test.name.clone(),
                reason: format!(
                    "a run at speed factor {factor} may last {max_ticks} ticks (rate_hz {}, hand stop at {} s, max_wait_after_hand_stop_s {}, after_hand_over_s {}): at most {} ticks per run",
                    s.rate_hz,
                    motion.hand_stop_time_s,
                    s.max_wait_after_hand_stop_s,
                    s.after_hand_over_s,
                    handover_core::bounds::MAX_TICKS_PER_RUN
                ),
            });
        }
        let max_ticks = max_ticks as u64;
        let mut ticks =
            Vec::with_capacity(((end_by_s + 1.0) * s.rate_hz).min(max_ticks as f64) as usize);
        let mut sensor_views = Vec::with_capacity(ticks.capacity());
        let mut violations = Violations::default();
        let mut hand_over_at: Option<f64> = None;
        let mut predictions: Vec<Option<ReachPrediction>> = Vec::new();
        let predictive = self.mode_of(plan.test) == ControllerMode::Predictive;
        let mut k = 0u64;
        loop {
            let clock = SimClock {
                tick: k,
                rate_hz: s.rate_hz,
            };
            let mut truth = motion.truth_at(k, s.rate_hz);
            if shifted {
                for p in truth.positions.iter_mut() {
                    *p += shift;
                }
            }
            let (rec, views) = pipeline.tick(k, &clock, &truth);
            sensor_views.push(views);
            if predictive {
                predictions.push(pipeline.controller_output().prediction);
            }
            check_tick(&self.model, &limits, &rec, &mut violations);
            if hand_over_at.is_none() && rec.status == handover_core::ControlStatus::HandOverReached
            {
                hand_over_at = Some(rec.t_s);
            }
            let t = rec.t_s;
            ticks.push(rec);
            let done = match hand_over_at {
                Some(h) => t >= h + s.after_hand_over_s - 1e-9,
                None => t >= end_by_s - 1e-9,
            };
            if done || k + 1 >= max_ticks {
                break;
            }
            k += 1;
        }
        let meeting_sphere = s.workspace.meeting_spheres[test.meeting_index()];
        let mp = meeting_sphere.center_m;
        let ctx = MetricsContext {
            operational_sphere: s.workspace.operational_sphere,
            meeting_sphere,
            reach_duration_s: motion.reach_duration_s,
            hand_stop_time_s: motion.hand_stop_time_s,
            joint_speed_limits: self
                .model
                .joints
                .iter()
                .map(|j| j.limits.velocity)
                .collect(),
            dt_s: 1.0 / s.rate_hz,
        };
        let metrics = compute_metrics(&ticks, &ctx);
        let onset_s = motion.hand_stop_time_s - motion.reach_duration_s;
        let hand_stop_tick = ((motion.hand_stop_time_s * s.rate_hz).round() as usize)
            .min(ticks.len().saturating_sub(1));
        let hand_at_stop = ticks.get(hand_stop_tick).map(|t| t.hand_true_in_world);
        let wait_floor_s = match (
            ticks.iter().rev().find(|t| t.t_s <= onset_s + 1e-9),
            hand_at_stop,
        ) {
            (Some(at_onset), Some(hand)) => Some(physics_wait_floor_s(
                (at_onset.tool_in_world - hand).norm(),
                s.workspace.hand_stop_distance_m,
                params.max_tcp_speed_m_s,
                motion.reach_duration_s,
            )),
            _ => None,
        };
        let prediction = (predictive && hand_at_stop.is_some()).then(|| {
            prediction_check(
                &ticks,
                &predictions,
                onset_s,
                motion.reach_duration_s,
                motion.hand_stop_time_s,
                hand_at_stop.unwrap_or_default(),
                test.meeting_index(),
            )
        });
        let set_index = s.tests[..plan.test]
            .iter()
            .filter(|t| t.set == test.set)
            .count()
            + 1;
        Ok(RunResult {
            name: format!("{}_x{}", test.name, factor),
            test: test.name.clone(),
            test_index: set_index,
            set: test.set.clone(),
            meeting_point: test.meeting_point,
            meeting_point_m: mp.coords.into(),
            speed_factor: factor,
            source: motion.source_label.clone(),
            metrics,
            compute_time_us: StageTimings::from_ticks(&ticks),
            violations,
            controller_mode: self.mode_of(plan.test).name().to_owned(),
            wait_floor_s,
            prediction,
            warnings: motion.warnings.clone(),
            ticks,
            sensor_views,
        })
    }

    /// Runs every planned run in parallel (rayon); the result order is the plan order.
    /// `on_done` is called once per finished run (for a progress bar).
    ///
    /// # Errors
    /// The first run error, in plan order.
    pub fn run_all(&self, on_done: &(dyn Fn() + Sync)) -> Result<Vec<RunResult>, SimError> {
        self.plan()
            .par_iter()
            .map(|p| {
                let r = self.run(*p);
                on_done();
                r
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect()
    }

    /// Runs every planned run and summarises them.
    ///
    /// # Errors
    /// The first run error, in plan order.
    pub fn run_summary(&self, on_done: &(dyn Fn() + Sync)) -> Result<Summary, SimError> {
        Ok(self.summarize(self.run_all(on_done)?))
    }

    /// The summary of `runs` of this experiment (findings per set, judged against R_H).
    pub fn summarize(&self, runs: Vec<RunResult>) -> Summary {
        let s = &self.scenario;
        let mut sets: Vec<String> = s.tests.iter().map(|t| t.set.clone()).collect();
        sets.dedup();
        let header = SummaryHeader {
            scenario: s.name.clone(),
            seed: s.seed,
            sensing: s.sensing.name().to_owned(),
            calibration: self.calibration.clone(),
            sets,
            hand_stop_distance_m: s.workspace.hand_stop_distance_m,
        };
        Summary::new(header, runs)
    }
}
