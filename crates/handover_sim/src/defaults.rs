//! The embedded default scenario: the paper's protocol on real recorded motion.
//!
//! # Meeting points
//! Four points in F_R (robot base on the table top, z up, the person on the +x side facing
//! −x, their right on +y): x = 0.60 m toward the person, y = ±0.22 m (right/left of the
//! table as the operator sees it), z = 0.60 m (right) and 0.58 m (left) at "shoulder" level
//! and 0.30 m at "waist" level above the table top: where the recorded reaches end when
//! their people stand on the floor at their own stature. Each lies inside the robot's operational sphere V_OS (center
//! J2 at (0, 0, 0.36) m, radius 0.82 m = 0.42 + 0.40 m): their distances from the center are
//! 0.64–0.68 m. The spheres of radius 0.2 m of one side overlap by 0.10–0.12 m.
//!
//! | test | meeting point | recorded reach (set `recorded`) |
//! |---|---|---|
//! | 1 | right, shoulder (0.60, 0.22, 0.60) | Kinect v2 `KinectReader_Data_joints.csv`, right arm, outgoing reach 2 |
//! | 2 | right, waist (0.60, 0.22, 0.30) | KTH `giver.csv`, the real human-to-human hand-over, right arm |
//! | 3 | left, shoulder (0.60, −0.22, 0.58) | IIT `reaching_left_2018_11_30`, left arm, outgoing reach 0 |
//! | 4 | left, waist (0.60, −0.22, 0.30) | IIT `reaching_left_2019_06_17`, left arm, outgoing reach 2 |
//!
//! The person stands on the floor behind the table edge at their own stature
//! (`crate::stand_person`), so the hand ends where the recorded reach takes it, over the
//! meeting point: `cargo run -p handover_sim --example list_reaches` lists every outgoing
//! reach with the height at which its hand ends. Test 1 uses the Kinect recording's only
//! reach that ends at shoulder level; test 3 the IIT left reach that ends highest. Where a
//! hand ends more than 2 cm from its point (above or below it: the placement never lifts
//! or lowers a person) the run's results carry a warning.
//!
//! # Sensors
//! Both virtual Kinects stand on the robot's side of the table (the paper's Figure 1),
//! 0.3 m behind the robot base and 1.2 m to either side, 1.2 m above the table top, looking
//! at the hand-over zone (0.9, 0, 0.4) m, about 1.9 m from the person. Wide apart so that
//! the arm, reaching toward the hand, seldom hides it from both at once:
//! `cargo run --release -p handover_sim --example occlusion` counts, over the last second
//! before each hand-over of this experiment, how often the receiving hand is tracked,
//! inferred or lost by each sensor, for this layout (`handover_perception`'s default, the
//! one `handover sensors` and `handover config print-default sensor-layout` use) and for
//! the earlier narrow one (`SensorLayout::narrow`: both 0.8 m to the side at 0.9 m height);
//! the numbers are in
//! `BENCHMARKS.md` (perception section).
//!
//! The second set (`minimum_jerk`) runs the same four tests on synthetic minimum-jerk reaches
//! of 1.2 s that end exactly on the meeting points, from a standing body placed 0.40 m
//! behind the point.
//!
//! # Both controller modes
//! [`Scenario::default_experiment`] (what `handover run` runs) adds, after these eight tests,
//! their predictive copies (`test1_predictive` … `mj4_predictive`,
//! sets `recorded_predictive` and `minimum_jerk_predictive`, [`Scenario::with_predictive_copies`]):
//! the same people with `controller_mode = "predictive"`, so one run shows the paper's
//! reactive law and the anticipating one side by side. [`Scenario::paper_protocol`] (the
//! fault campaign's `embedded` scenario) is the eight reactive tests alone.

use handover_calib::MarkerLayout;
use handover_control::ControllerConfig;
use handover_perception::{FusionConfig, SensorLayout};

use handover_core::{DEFAULT_MEETING_POINTS_M, Side, Workspace};

use crate::scenario::{
    HumanSource, PlacementRule, RecordingFormat, RobotConfig, Scenario, Sensing, ServoConfig,
    TestConfig,
};

/// Reach duration of the synthetic minimum-jerk tests at speed factor 1 (s), within the
/// 1.0–1.6 s of the recorded reaches.
pub const SYNTHETIC_REACH_DURATION_S: f64 = 1.2;

fn recorded(name: &str, mp: usize, file: &str, reach: usize, arm: Side) -> TestConfig {
    TestConfig {
        name: name.into(),
        set: "recorded".into(),
        meeting_point: mp,
        human: HumanSource::Recording {
            recording: format!("embedded:{file}"),
            format: RecordingFormat::SkeletonTrackCsv,
            reach_index: reach,
            arm,
            placement: PlacementRule::HandAtMeetingPoint,
        },
        controller_mode: None,
    }
}

fn recorded_kinect(name: &str, mp: usize, file: &str, reach: usize, arm: Side) -> TestConfig {
    let mut t = recorded(name, mp, file, reach, arm);
    if let HumanSource::Recording { format, .. } = &mut t.human {
        *format = RecordingFormat::KinectReaderCsv;
    }
    t
}

fn synthetic(name: &str, mp: usize, arm: Side) -> TestConfig {
    // `mp` counts from 1 (MP1 … MP4), like `TestConfig::meeting_point`.
    let p = DEFAULT_MEETING_POINTS_M[mp - 1];
    let sgn = arm.sign();
    // The person's shoulder center 0.40 m behind the point, shifted so that the reaching
    // shoulder is roughly behind it; the hand starts beside the hip.
    let body = [p[0] + 0.40, p[1] - sgn * 0.15];
    TestConfig {
        name: name.into(),
        set: "minimum_jerk".into(),
        meeting_point: mp,
        human: HumanSource::MinimumJerk {
            arm,
            body_position_m: body,
            shoulder_height_m: 0.60,
            hand_start_m: [body[0] - 0.05, body[1] + sgn * 0.22, 0.15],
            duration_s: SYNTHETIC_REACH_DURATION_S,
        },
        controller_mode: None,
    }
}

/// Suffix of the predictive copies' test and set names (`test1_predictive` in the set
/// `recorded_predictive`).
pub const PREDICTIVE_SUFFIX: &str = "_predictive";

/// The predictive copy of `test`: the same person and meeting point with
/// `controller_mode = "predictive"`, named and grouped with [`PREDICTIVE_SUFFIX`].
pub fn predictive_copy(test: &TestConfig) -> TestConfig {
    TestConfig {
        name: format!("{}{PREDICTIVE_SUFFIX}", test.name),
        set: format!("{}{PREDICTIVE_SUFFIX}", test.set),
        controller_mode: Some(handover_control::ControllerMode::Predictive),
        ..test.clone()
    }
}

impl Scenario {
    /// The paper's protocol (see the module docs): four tests on real recordings and the
    /// same four on minimum-jerk reaches, each at the five speed factors.
    pub fn paper_protocol() -> Self {
        let controller = ControllerConfig::default();
        Scenario {
            name: "paper_protocol".into(),
            seed: 2018,
            rate_hz: 30.0,
            speed_factors: vec![0.6, 0.8, 1.0, 1.3, 1.6],
            lead_time_s: 0.5,
            max_wait_after_hand_stop_s: 10.0,
            after_hand_over_s: 0.5,
            sensing: Sensing::VirtualKinects,
            calibrate_sensors: true,
            robot: RobotConfig {
                model: "iiwa14".into(),
                base_frame: None,
                tip_frame: None,
            },
            servo: ServoConfig {
                time_constant_s: handover_robot::DEFAULT_SERVO_TIME_CONSTANT_S,
                substeps: 4,
            },
            workspace: Workspace::default(),
            controller,
            // The one default layout (`handover config print-default sensor-layout`).
            sensors: SensorLayout::default(),
            fusion: FusionConfig::default(),
            markers: MarkerLayout::default(),
            tests: vec![
                recorded_kinect(
                    "test1",
                    1,
                    "kinect_v2_kinectreader/KinectReader_Data_joints.csv",
                    2,
                    Side::Right,
                ),
                recorded("test2", 2, "mocap_handover_kth/giver.csv", 0, Side::Right),
                recorded(
                    "test3",
                    3,
                    "rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv",
                    0,
                    Side::Left,
                ),
                recorded(
                    "test4",
                    4,
                    "rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv",
                    2,
                    Side::Left,
                ),
                synthetic("mj1", 1, Side::Right),
                synthetic("mj2", 2, Side::Right),
                synthetic("mj3", 3, Side::Left),
                synthetic("mj4", 4, Side::Left),
            ],
            faults: crate::scenario::FaultsConfig::default(),
        }
    }

    /// The default experiment of `handover run`: [`Scenario::paper_protocol`] with the
    /// predictive copy of every test ([`Scenario::with_predictive_copies`]), both controller
    /// modes side by side (16 tests × 5 speeds). It is also the embedded default a scenario
    /// file's missing keys take.
    pub fn default_experiment() -> Self {
        Self::paper_protocol().with_predictive_copies()
    }

    /// This scenario with a predictive copy ([`predictive_copy`]) of every reactive test
    /// appended after the tests (so the reactive runs keep their place and random streams).
    pub fn with_predictive_copies(mut self) -> Self {
        let copies: Vec<TestConfig> = self
            .tests
            .iter()
            .filter(|t| t.mode(self.controller.mode) == handover_control::ControllerMode::Reactive)
            .map(predictive_copy)
            .collect();
        self.tests.extend(copies);
        self
    }
}
