//! Sensor faults (`[faults]`) reach the recorded sensor views and the fusion: one short run
//! (the default scenario's first test at speed factor 1) per fault kind, compared with the
//! truth or with the same run without faults, and determinism.
//!
//! Nothing here is about safety outcomes; only about what the sensors deliver.

use handover_core::{BodyJoint, FusionStatus, Pose, Skeleton, TimeNs, UnitQuaternion, Vector3};
use handover_perception::{CalibrationError, FaultWindow, JumpWindow, SensorFaults};
use handover_results::RunResult;
use handover_sim::{FaultsConfig, PreparedExperiment, RunPlan, Scenario, Sensing, prepare};

const PLAN: RunPlan = RunPlan { test: 0, factor: 0 };

fn scenario(faults: FaultsConfig) -> Scenario {
    let mut s = Scenario::paper_protocol();
    s.tests.truncate(1);
    s.speed_factors = vec![1.0];
    s.faults = faults;
    s
}

fn prepared(faults: FaultsConfig) -> PreparedExperiment {
    prepare(scenario(faults), None).expect("scenario prepares")
}

fn run_with(faults: FaultsConfig) -> (PreparedExperiment, RunResult) {
    let prep = prepared(faults);
    let run = prep.run(PLAN).expect("run");
    (prep, run)
}

fn on_a(f: SensorFaults) -> FaultsConfig {
    FaultsConfig {
        sensor_a: f,
        ..Default::default()
    }
}

fn window(start_s: f64, duration_s: f64) -> FaultWindow {
    FaultWindow {
        start_s,
        duration_s,
    }
}

/// The true skeleton of each tick of the run.
fn truths(prep: &PreparedExperiment, run: &RunResult) -> Vec<Skeleton> {
    let motion = prep.motion(PLAN).unwrap();
    (0..run.ticks.len() as u64)
        .map(|k| motion.truth_at(k, prep.scenario.rate_hz))
        .collect()
}

/// (view − truth) of every joint usable in both (world frame).
fn errors(view: &Skeleton, truth: &Skeleton) -> Vec<(BodyJoint, Vector3)> {
    BodyJoint::ALL
        .iter()
        .filter_map(|&j| Some((j, view.usable(j)? - truth.usable(j)?)))
        .collect()
}

fn in_window(t_s: f64, start: f64, dur: f64) -> bool {
    t_s >= start - 1e-9 && t_s < start + dur - 1e-9
}

#[test]
fn blind_sensor_b_delivers_nothing_and_fusion_never_has_both() {
    let (_, run) = run_with(FaultsConfig {
        sensor_b: SensorFaults {
            blind: true,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(run.sensor_views.len() > 30);
    assert!(run.sensor_views.iter().all(|v| v[1].is_none()));
    assert!(run.sensor_views.iter().filter(|v| v[0].is_some()).count() > 30);
    assert!(
        run.ticks
            .iter()
            .all(|t| !matches!(t.fusion_status, FusionStatus::Both | FusionStatus::OnlyB))
    );
    assert!(
        run.ticks
            .iter()
            .any(|t| t.fusion_status == FusionStatus::OnlyA)
    );
}

#[test]
fn outage_removes_the_views_of_its_window_only() {
    let (_, run) = run_with(on_a(SensorFaults {
        outages: vec![window(1.0, 0.5)],
        ..Default::default()
    }));
    let (mut inside, mut outside_seen, mut outside) = (0, 0, 0);
    for (t, v) in run.ticks.iter().zip(&run.sensor_views) {
        if in_window(t.t_s, 1.0, 0.5) {
            inside += 1;
            assert!(v[0].is_none(), "A view at {} s", t.t_s);
            assert_ne!(t.fusion_status, FusionStatus::Both, "{} s", t.t_s);
        } else {
            outside += 1;
            outside_seen += usize::from(v[0].is_some());
        }
    }
    assert_eq!(inside, 15);
    // Outside the window only the sensor's own dropped frames (2 %) are missing.
    assert!(
        outside_seen as f64 > 0.9 * outside as f64,
        "{outside_seen}/{outside}"
    );
}

#[test]
fn frozen_views_repeat_the_last_values_with_new_timestamps() {
    let (_, run) = run_with(on_a(SensorFaults {
        frozen: vec![window(1.0, 0.5)],
        ..Default::default()
    }));
    let mut before: Option<&Skeleton> = None;
    let mut frozen = 0;
    for (t, v) in run.ticks.iter().zip(&run.sensor_views) {
        let Some(a) = &v[0] else { continue };
        assert_eq!(a.time, TimeNs::from_secs_f64(t.t_s), "new timestamps");
        if t.t_s < 1.0 - 1e-9 {
            before = Some(a);
        } else if in_window(t.t_s, 1.0, 0.5) {
            let b = before.expect("a view before the window");
            assert_eq!(a.positions, b.positions, "{} s", t.t_s);
            assert_eq!(a.states, b.states, "{} s", t.t_s);
            frozen += 1;
        } else if t.t_s > 1.6 {
            assert_ne!(a.positions, before.unwrap().positions);
        }
    }
    assert!(frozen >= 12, "{frozen}");
}

/// Fraction of A views with a joint farther than `d` from the truth.
fn fraction_with_error_above(prep: &PreparedExperiment, run: &RunResult, d: f64) -> f64 {
    let truth = truths(prep, run);
    let (mut n, mut hit) = (0, 0);
    for (v, t) in run.sensor_views.iter().zip(&truth) {
        if let Some(a) = &v[0] {
            n += 1;
            hit += usize::from(errors(a, t).iter().any(|(_, e)| e.norm() > d));
        }
    }
    hit as f64 / n as f64
}

#[test]
fn outliers_at_probability_one_and_zero() {
    let outliers = |p: f64| {
        on_a(SensorFaults {
            outlier_probability: p,
            outlier_magnitude_m: 0.6,
            ..Default::default()
        })
    };
    let (prep, run) = run_with(outliers(1.0));
    let f = fraction_with_error_above(&prep, &run, 0.35);
    assert!(f > 0.9, "{f}");
    let (prep0, base) = run_with(FaultsConfig::default());
    let f0 = fraction_with_error_above(&prep0, &base, 0.35);
    assert!(f0 < 0.1, "{f0}");
    // Probability 0: exactly the run without faults.
    let (_, zero) = run_with(outliers(0.0));
    assert_eq!(zero.sensor_views, base.sensor_views);
}

#[test]
fn a_jump_offsets_the_view_by_the_rotated_offset() {
    let offset = [0.3, 0.0, 0.0];
    let (prep, run) = run_with(on_a(SensorFaults {
        jumps: vec![JumpWindow {
            start_s: 1.0,
            duration_s: 0.5,
            offset_m: offset,
        }],
        ..Default::default()
    }));
    let r = prep.rig.as_ref().unwrap().world_from_sensor_used[0].rotation;
    let expect = r * Vector3::from(offset);
    let truth = truths(&prep, &run);
    let (mut inside, mut outside) = (0, 0);
    for ((t, v), tr) in run.ticks.iter().zip(&run.sensor_views).zip(&truth) {
        let Some(a) = &v[0] else { continue };
        let e = errors(a, tr);
        let mean = e.iter().map(|(_, e)| e).sum::<Vector3>() / e.len() as f64;
        if in_window(t.t_s, 1.0, 0.5) {
            assert!((mean - expect).norm() < 0.05, "{} s: {mean:?}", t.t_s);
            inside += 1;
        } else {
            assert!(mean.norm() < 0.05, "{} s: {mean:?}", t.t_s);
            outside += 1;
        }
    }
    assert!(inside >= 12 && outside > 30, "{inside} {outside}");
}

#[test]
fn a_swap_burst_swaps_left_and_right() {
    let (prep, run) = run_with(on_a(SensorFaults {
        swap_bursts: vec![window(1.0, 0.5)],
        ..Default::default()
    }));
    let truth = truths(&prep, &run);
    let (mut n_in, mut swapped_in, mut n_out, mut swapped_out) = (0, 0, 0, 0);
    for ((t, v), tr) in run.ticks.iter().zip(&run.sensor_views).zip(&truth) {
        let Some(a) = &v[0] else { continue };
        let (Some(l), Some(tl), Some(tr_)) = (
            a.usable(BodyJoint::ShoulderLeft),
            tr.usable(BodyJoint::ShoulderLeft),
            tr.usable(BodyJoint::ShoulderRight),
        ) else {
            continue;
        };
        let swapped = (l - tr_).norm() < (l - tl).norm();
        if in_window(t.t_s, 1.0, 0.5) {
            n_in += 1;
            swapped_in += usize::from(swapped);
        } else {
            n_out += 1;
            swapped_out += usize::from(swapped);
        }
    }
    assert!(n_in >= 12 && swapped_in == n_in, "{swapped_in}/{n_in}");
    assert!(
        (swapped_out as f64) < 0.1 * n_out as f64,
        "{swapped_out}/{n_out}"
    );
}

/// RMS per axis of (view − truth) over the tracked joints of A's views.
fn tracked_rms(prep: &PreparedExperiment, run: &RunResult) -> f64 {
    let truth = truths(prep, run);
    let (mut sum, mut n) = (0.0, 0usize);
    for (v, t) in run.sensor_views.iter().zip(&truth) {
        let Some(a) = &v[0] else { continue };
        for (j, e) in errors(a, t) {
            if a.state(j) == handover_core::TrackingState::Tracked {
                sum += e.norm_squared();
                n += 3;
            }
        }
    }
    (sum / n as f64).sqrt()
}

#[test]
fn extra_noise_widens_the_view_error() {
    let (prep, run) = run_with(on_a(SensorFaults {
        extra_noise_sigma_m: 0.05,
        ..Default::default()
    }));
    let rms = tracked_rms(&prep, &run);
    let (prep0, base) = run_with(FaultsConfig::default());
    let rms0 = tracked_rms(&prep0, &base);
    assert!(rms0 < 0.03, "{rms0}");
    // √(0.05² + rms0²).
    let expect = (0.05f64.powi(2) + rms0 * rms0).sqrt();
    assert!((rms - expect).abs() < 0.1 * expect, "{rms} vs {expect}");
}

#[test]
fn latency_keeps_the_time_of_validity_and_makes_fusion_stale() {
    let late = SensorFaults {
        latency_s: 0.2,
        ..Default::default()
    };
    let (_, run) = run_with(FaultsConfig {
        sensor_a: late.clone(),
        sensor_b: late,
    });
    let mut delivered = 0;
    for (k, (t, v)) in run.ticks.iter().zip(&run.sensor_views).enumerate() {
        for view in v.iter().flatten() {
            assert!(k >= 6);
            assert_eq!(view.time, TimeNs::of_tick(k as u64 - 6, 30.0), "tick {k}");
            delivered += 1;
        }
        if k < 6 {
            assert!(v.iter().all(Option::is_none));
        }
        assert_eq!(t.fusion_status, FusionStatus::Stale, "{} s", t.t_s);
    }
    assert!(delivered > 60);
    // One late sensor: fusion uses the other one only.
    let (_, run) = run_with(on_a(SensorFaults {
        latency_s: 0.2,
        ..Default::default()
    }));
    assert!(
        run.ticks
            .iter()
            .all(|t| !matches!(t.fusion_status, FusionStatus::Both | FusionStatus::OnlyA))
    );
}

#[test]
fn jitter_delivers_in_order_and_drops_overtaken_frames() {
    let (_, run) = run_with(on_a(SensorFaults {
        jitter_s: 0.2,
        ..Default::default()
    }));
    let mut last: Option<TimeNs> = None;
    let mut missing = 0;
    for (k, v) in run.sensor_views.iter().enumerate() {
        let Some(a) = &v[0] else {
            missing += 1;
            continue;
        };
        assert!(last.is_none_or(|t| a.time > t), "tick {k}: out of order");
        let age = TimeNs::of_tick(k as u64, 30.0).0 - a.time.0;
        assert!((0..=233_333_334).contains(&age), "tick {k}: age {age} ns");
        last = Some(a.time);
    }
    // Far more than the sensor's own 2 % drops.
    assert!(
        missing as f64 > 0.2 * run.sensor_views.len() as f64,
        "{missing}"
    );
}

#[test]
fn calibration_error_is_composed_on_the_estimated_pose() {
    let error = CalibrationError {
        translation_m: [0.05, -0.02, 0.1],
        rotation_deg: [2.0, -3.0, 5.0],
    };
    let base = prepared(FaultsConfig::default());
    let faulted = prepared(on_a(SensorFaults {
        calibration_error: error,
        ..Default::default()
    }));
    let [est_a, est_b] = base.rig.as_ref().unwrap().world_from_sensor_used;
    let [used_a, used_b] = faulted.rig.as_ref().unwrap().world_from_sensor_used;
    // E by hand: Rz · Ry · Rx, then the translation.
    let d = f64::to_radians;
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), d(5.0))
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), d(-3.0))
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), d(2.0));
    let e = Pose::from_parts(Vector3::new(0.05, -0.02, 0.1).into(), r);
    let expect = est_a * e;
    assert!((used_a.translation.vector - expect.translation.vector).norm() < 1e-12);
    assert!(used_a.rotation.angle_to(&expect.rotation) < 1e-12);
    assert_eq!(used_b, est_b);
    // The views of A reach fusion through the wrong pose: on the first tick (robot at
    // rest in both runs) the same sensor-frame view lands elsewhere.
    let r0 = base.run(PLAN).unwrap();
    let r1 = faulted.run(PLAN).unwrap();
    let (Some(a0), Some(a1)) = (&r0.sensor_views[0][0], &r1.sensor_views[0][0]) else {
        panic!("no first A view");
    };
    let p_s = est_a.inverse() * a0.position(BodyJoint::SpineShoulder);
    let moved = used_a * p_s;
    assert!((a1.position(BodyJoint::SpineShoulder) - moved).norm() < 1e-9);
    assert!((moved - a0.position(BodyJoint::SpineShoulder)).norm() > 0.1);
    assert_eq!(r0.sensor_views[0][1], r1.sensor_views[0][1]);
}

fn many_faults() -> FaultsConfig {
    FaultsConfig {
        sensor_a: SensorFaults {
            outlier_probability: 0.2,
            outlier_magnitude_m: 0.3,
            extra_noise_sigma_m: 0.01,
            jitter_s: 0.05,
            swap_bursts: vec![window(0.8, 0.3)],
            ..Default::default()
        },
        sensor_b: SensorFaults {
            frozen: vec![window(0.5, 0.2)],
            latency_s: 0.03,
            jitter_s: 0.04,
            extra_noise_sigma_m: 0.02,
            ..Default::default()
        },
    }
}

#[test]
fn same_seed_same_faulted_views_whatever_the_thread_count() {
    let mut s = scenario(many_faults());
    s.speed_factors = vec![0.8, 1.3];
    let prep = prepare(s.clone(), None).unwrap();
    let with_threads = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| prep.run_all(&|| {}))
            .unwrap()
    };
    let one = with_threads(1);
    let two = with_threads(2);
    let again = prepare(s.clone(), None).unwrap().run_all(&|| {}).unwrap();
    for ((a, b), c) in one.iter().zip(&two).zip(&again) {
        assert_eq!(a.sensor_views, b.sensor_views, "{}", a.name);
        assert_eq!(a.sensor_views, c.sensor_views, "{}", a.name);
        let status = |r: &RunResult| r.ticks.iter().map(|t| t.fusion_status).collect::<Vec<_>>();
        assert_eq!(status(a), status(b));
    }
    // Another seed, other faults.
    s.seed += 1;
    let other = prepare(s, None).unwrap().run(PLAN).unwrap();
    assert_ne!(other.sensor_views, one[0].sensor_views);
}

#[test]
fn faults_parse_from_toml_and_bad_values_name_the_file_and_key() {
    let text = "[faults.sensor_b]\nblind = true\n[faults.sensor_a]\n\
                outages = [{ start_s = 1.0, duration_s = 0.5 }]\n";
    let s = Scenario::from_toml_str(text, "f.toml").unwrap();
    assert!(s.faults.sensor_b.blind);
    assert_eq!(s.faults.sensor_a.outages, vec![window(1.0, 0.5)]);
    // Round trip through the resolved scenario.
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "resolved").unwrap();
    assert_eq!(back.faults, s.faults);
    let back = Scenario::from_toml_str(
        &scenario(many_faults()).to_toml_string().unwrap(),
        "resolved",
    )
    .unwrap();
    assert_eq!(back.faults, many_faults());
    // No faults: the default.
    assert!(
        Scenario::from_toml_str("", "e.toml")
            .unwrap()
            .faults
            .is_empty()
    );
    let err = |text: &str| {
        Scenario::from_toml_str(text, "bad.toml")
            .unwrap_err()
            .to_string()
    };
    let e = err(
        "[faults.sensor_b]\noutages = [{ start_s = 0.0, duration_s = 1.0 }, \
                 { start_s = 2.0, duration_s = -1.0 }]\n",
    );
    assert!(
        e.contains("bad.toml") && e.contains("faults.sensor_b.outages[1].duration_s"),
        "{e}"
    );
    let e = err("[faults.sensor_a]\nlatency_s = 5.0\n");
    assert!(
        e.contains("faults.sensor_a.latency_s") && e.contains("[0, 2] s"),
        "{e}"
    );
    let e = err("[faults.sensor_a]\nblinded = true\n");
    assert!(e.contains("blinded"), "{e}");
    let e = err("[faults.sensor_c]\nblind = true\n");
    assert!(e.contains("sensor_c"), "{e}");
    // Faults with ideal sensing are an error.
    let e =
        err("sensing = \"ideal\"\ncalibrate_sensors = false\n[faults.sensor_b]\nblind = true\n");
    assert!(e.contains("faults.sensor_b") && e.contains("ideal"), "{e}");
    let mut ideal = scenario(FaultsConfig::default());
    ideal.sensing = Sensing::Ideal;
    ideal.validate("ideal").unwrap();
}

#[test]
fn the_sample_blind_sensor_b_scenario_blinds_sensor_b() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/scenarios/blind_sensor_b.toml");
    let s = Scenario::from_toml_str(&std::fs::read_to_string(&path).unwrap(), "blind_sensor_b")
        .unwrap();
    assert!(s.faults.sensor_b.blind);
    assert!(s.faults.sensor_a.is_empty());
}
