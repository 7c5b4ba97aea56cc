//! Shared set-up of the loopback tests: a scenario test's person seen by the scenario's
//! two virtual Kinects, streamed over UDP on 127.0.0.1 into a live loop, in virtual time
//! (a manual clock stepped from one due event to the next, faster than real time).

#![allow(dead_code)] // Each test file uses a part.

use std::net::{SocketAddr, UdpSocket};

use handover_core::{Skeleton, TimeNs};
use handover_live::datagram::RobotCommandMsg;
use handover_live::{
    LiveObserver, LiveOptions, LiveRunner, LiveSetup, LiveSummary, ManualClock, StreamFaults,
    StreamPlan, Streamer, TickInfo,
};
use handover_perception::VirtualKinect;
use handover_sim::{Clock, HumanMotion, PreparedExperiment, RunPlan, Scenario};

/// Start of the virtual clock (an arbitrary epoch, 1000 s).
pub const T0: TimeNs = TimeNs(1_000_000_000_000);

/// A prepared case.
pub struct Case {
    pub exp: PreparedExperiment,
    pub motion: HumanMotion,
    pub kinects: [VirtualKinect; 2],
    pub setup: LiveSetup,
    pub plan: StreamPlan,
}

/// Test `test` of the embedded protocol at speed factor 1, streamed for `duration_s`.
pub fn case(test: usize, duration_s: f64) -> Case {
    let mut scenario = Scenario::paper_protocol();
    scenario.calibrate_sensors = false;
    let exp = handover_sim::prepare(scenario, None).expect("prepare");
    let factor = exp
        .scenario
        .speed_factors
        .iter()
        .position(|f| *f == 1.0)
        .unwrap();
    let motion = exp.motion(RunPlan { test, factor }).expect("motion");
    let kinects = exp.scenario.sensors.sensors().expect("sensors");
    let rate = exp.scenario.rate_hz;
    let plan = StreamPlan::from_motion(&motion, &kinects, rate, duration_s, 7);
    let poses = kinects
        .iter()
        .map(|k| (k.name.clone(), k.world_from_sensor))
        .collect::<Vec<_>>();
    let setup = LiveSetup::new(exp.scenario.clone(), None, poses).expect("setup");
    Case {
        exp,
        motion,
        kinects,
        setup,
        plan,
    }
}

/// Options for a case: ephemeral port on loopback, no Foxglove.
pub fn options(case: &Case) -> LiveOptions {
    let mut o = LiveOptions::new("127.0.0.1:0".parse::<SocketAddr>().unwrap());
    o.foxglove_port = None;
    o.arm = case.motion.arm;
    o
}

/// One tick as the test saw it.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub info: TickInfo,
}

/// Runs `plan` with `faults` into a loop with `opts` in virtual time until `until_s`, then
/// asks it to stop and runs until the arm is at rest (at most 5 s more). `hook` runs after
/// every step (to send robot states or extra datagrams).
pub fn run_virtual(
    case: &Case,
    plan: StreamPlan,
    faults: &StreamFaults,
    opts: &LiveOptions,
    until_s: f64,
    hook: impl FnMut(&mut LiveRunner, &ManualClock, SocketAddr),
) -> (LiveSummary, Vec<Row>) {
    run_virtual_with(case, plan, faults, opts, until_s, None, hook)
}

/// As [`run_virtual`] with an observer.
pub fn run_virtual_with(
    case: &Case,
    plan: StreamPlan,
    faults: &StreamFaults,
    opts: &LiveOptions,
    until_s: f64,
    observer: Option<Box<dyn LiveObserver>>,
    mut hook: impl FnMut(&mut LiveRunner, &ManualClock, SocketAddr),
) -> (LiveSummary, Vec<Row>) {
    let clock = ManualClock::at(T0);
    let mut runner = LiveRunner::bind(&case.setup, opts, observer, &clock).expect("bind");
    let addr = runner.sensor_addr().unwrap();
    let mut streamer = Streamer::new(plan, faults, addr, T0).expect("streamer");
    let mut rows = Vec::new();
    let mut last_ticks = 0;
    let end = TimeNs(T0.0 + (until_s * 1e9) as i64);
    let mut stop_by: Option<TimeNs> = None;
    loop {
        let now = clock.now();
        streamer.send_due(now);
        hook(&mut runner, &clock, addr);
        runner.pump(&clock);
        if runner.live().ticks() != last_ticks {
            last_ticks = runner.live().ticks();
            if let Some(info) = runner.live().last_tick() {
                rows.push(Row { info });
            }
        }
        if now >= end && stop_by.is_none() {
            runner.live_mut().begin_stop(now);
            stop_by = Some(TimeNs(now.0 + 5_000_000_000));
        }
        if let Some(s) = stop_by
            && (runner.live().is_stopped() || now >= s)
        {
            break;
        }
        let mut next = runner.live().next_wakeup();
        if let Some(d) = streamer.next_due() {
            next = next.min(d);
        }
        if stop_by.is_none() {
            next = next.min(end);
        }
        // Robot-state hooks need a step at least every robot period.
        next = next.min(TimeNs(now.0 + 4_000_000));
        clock.set(TimeNs(next.0.max(now.0 + 1_000)));
    }
    (runner.finish(&clock), rows)
}

/// The offline pipeline (handover_sim) on the same views: its hand-over time (s) and the
/// sensed hand–tool distance at it (m), if it happened within `n_ticks`.
pub fn offline_hand_over(case: &Case, n_ticks: u64) -> Option<(f64, f64)> {
    use rand::SeedableRng;
    let s = &case.exp.scenario;
    let rig = handover_sim::SensorRig {
        kinects: case.kinects.clone(),
        world_from_sensor_used: [
            case.kinects[0].world_from_sensor,
            case.kinects[1].world_from_sensor,
        ],
        calibration_sigma_m: [0.0; 2],
    };
    let mut p = handover_sim::Pipeline::new(
        &case.exp.model,
        &case.exp.params,
        &s.workspace,
        &s.fusion,
        &case.exp.servo,
        Some(&rig),
        case.motion.arm,
        s.rate_hz,
        rand_chacha::ChaCha8Rng::seed_from_u64(0),
        &handover_sim::FaultsConfig::default(),
        0,
    )
    .unwrap();
    for k in 0..n_ticks {
        let clock = handover_sim::SimClock {
            tick: k,
            rate_hz: s.rate_hz,
        };
        let mut views: [Option<Skeleton>; 2] = [None, None];
        for f in case.plan.frames.iter().filter(|f| f.frame == k) {
            views[f.sensor] = Some(f.skeleton_in_sensor);
        }
        let truth = case.motion.truth_at(k, s.rate_hz);
        let (rec, _) = p.tick_views(k, &clock, &truth, Some(views), 0);
        if rec.status == handover_core::ControlStatus::HandOverReached {
            return Some((rec.t_s, rec.sensed_distance_m.unwrap()));
        }
    }
    None
}

/// The robot's end of `--robot-udp`: a non-blocking socket on 127.0.0.1 and the commands
/// it has received, in order.
pub struct RobotSink {
    socket: UdpSocket,
    buf: Vec<u8>,
    /// Every command received so far.
    pub commands: Vec<RobotCommandMsg>,
}

impl RobotSink {
    /// A sink on an ephemeral port.
    pub fn new() -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.set_nonblocking(true).unwrap();
        Self {
            socket,
            buf: vec![0u8; 65536],
            commands: Vec::new(),
        }
    }

    /// Its address (for `LiveOptions::robot_udp`).
    pub fn addr(&self) -> SocketAddr {
        self.socket.local_addr().unwrap()
    }

    /// Reads every command waiting on the socket (each must be the documented JSON).
    pub fn drain(&mut self) {
        while let Ok(n) = self.socket.recv(&mut self.buf) {
            self.commands
                .push(serde_json::from_slice(&self.buf[..n]).expect("command JSON"));
        }
    }
}
