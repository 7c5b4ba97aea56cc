//! The live loop at 30 Hz × 2 sensors with a 250 Hz command stream.
//!
//! 1. criterion: one sensor tick's work as the loop does it on a frame pair — parse both
//!    datagrams, fuse, control, predict, format and send the tick's first command (to a UDP
//!    sink on 127.0.0.1).
//! 2. A real-time session on the wall clock (`LiveRunner::run`, its receiver thread and
//!    command schedule): a sender thread streams test1 of the embedded protocol as two
//!    sensors, commands go to a UDP sink at 250 Hz; prints the summary's
//!    `receive_to_command_us` and `command_period_jitter_us` percentiles (the targets:
//!    p99 ≤ 100 µs and ≤ 1 ms). Length `HANDOVER_LIVE_BENCH_S` seconds (default 10).
//!    Sessions (`HANDOVER_LIVE_BENCH_SESSIONS`, comma-separated; default all but
//!    `process`): `normal`, `fifo` (`--realtime-priority 20`), `busy` (`--busy-poll`),
//!    `busy_fifo`, `pinned` (`--pin-cpus 1`, the sender and sink threads on CPU 0), and
//!    `process` (the sender in a process of its own, as `handover stream` in a second
//!    terminal: this bench binary run again with `HANDOVER_LIVE_BENCH_SENDER` set).

use std::hint::black_box;
use std::net::UdpSocket;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group};
use handover_core::TimeNs;
use handover_live::datagram::format_sensor_frame;
use handover_live::{
    LiveLoop, LiveOptions, LiveRunner, LiveSetup, ManualClock, StreamFaults, StreamPlan, WallClock,
};
use handover_sim::{RunPlan, Scenario};

fn setup(plan_s: f64) -> (LiveSetup, StreamPlan) {
    let mut scenario = Scenario::paper_protocol();
    scenario.calibrate_sensors = false;
    let exp = handover_sim::prepare(scenario, None).unwrap();
    let motion = exp.motion(RunPlan { test: 0, factor: 2 }).unwrap();
    let kinects = exp.scenario.sensors.sensors().unwrap();
    let plan = StreamPlan::from_motion(&motion, &kinects, exp.scenario.rate_hz, plan_s, 7);
    let poses = kinects
        .iter()
        .map(|k| (k.name.clone(), k.world_from_sensor))
        .collect::<Vec<_>>();
    (
        LiveSetup::new(exp.scenario.clone(), None, poses).unwrap(),
        plan,
    )
}

fn bench_tick(c: &mut Criterion) {
    let (setup, plan) = setup(12.0);
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_nonblocking(true).unwrap();
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot.connect(sink.local_addr().unwrap()).unwrap();
    let mut opts = LiveOptions::new("127.0.0.1:0".parse().unwrap());
    opts.foxglove_port = None;
    // The datagrams of the whole plan (12 s of test1, two sensors), formatted once.
    let mut buf = Vec::new();
    let datagrams: Vec<(f64, Vec<u8>)> = plan
        .frames
        .iter()
        .map(|f| {
            format_sensor_frame(
                &mut buf,
                &plan.names[f.sensor],
                f.t_s,
                f.frame,
                &f.skeleton_in_sensor,
            );
            (f.t_s, buf.clone())
        })
        .collect();
    c.bench_function("parse_sensor_frame", |b| {
        b.iter(|| {
            let m =
                handover_live::datagram::SensorFrameMsg::parse(black_box(&datagrams[0].1)).unwrap();
            black_box(m.skeleton(TimeNs(0)))
        })
    });
    let clock = ManualClock::at(TimeNs(0));
    let new_loop = || {
        LiveLoop::new(
            &setup,
            &opts,
            Some(robot.try_clone().unwrap()),
            None,
            TimeNs(0),
        )
        .unwrap()
    };
    let mut live = new_loop();
    let mut i = 0usize;
    let mut drain = vec![0u8; 65536];
    c.bench_function("live_tick_two_frames", |b| {
        // Timed: one tick's frames handed to the loop (parse, checks, fusion, controller,
        // prediction, the first command formatted and sent). Not timed: a fresh loop when
        // the 12 s plan has been played (its first 30 ticks learn bone lengths again).
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for _ in 0..iters {
                if i + 1 >= datagrams.len() {
                    i = 0;
                    live = new_loop();
                }
                let t = datagrams[i].0;
                clock.set(TimeNs::from_secs_f64(t));
                let start = std::time::Instant::now();
                while i < datagrams.len() && (datagrams[i].0 - t).abs() < 1e-6 {
                    live.on_datagram(black_box(&datagrams[i].1), &clock);
                    i += 1;
                }
                total += start.elapsed();
                while sink.recv(&mut drain).is_ok() {}
            }
            total
        })
    });
}

/// Set in the environment of the sender process of the `process` session.
const SENDER_ENV: &str = "HANDOVER_LIVE_BENCH_SENDER";

fn session_seconds() -> f64 {
    std::env::var("HANDOVER_LIVE_BENCH_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0)
}

/// The sender process: prepares the same plan, reads the live loop's address from stdin,
/// streams, and prints the frames sent.
fn sender_process() {
    let (_, plan) = setup(session_seconds());
    let mut line = String::new();
    std::io::stdin().read_line(&mut line).unwrap();
    let addr: std::net::SocketAddr = line.trim().parse().unwrap();
    let stop = AtomicBool::new(false);
    let report = handover_live::stream(plan, &StreamFaults::default(), addr, &stop).unwrap();
    println!("{}", report.frames_sent);
}

/// Pins the calling thread to `cpu` (the bench's own threads in the `pinned` session).
fn pin_this_thread(cpu: usize) {
    let mut set = nix::sched::CpuSet::new();
    set.set(cpu).unwrap();
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set).unwrap();
}

/// How a session runs (see the module doc).
#[derive(Debug, Clone, Copy, Default)]
struct Session {
    realtime_priority: Option<u8>,
    busy_poll: bool,
    pinned: bool,
    sender_process: bool,
    no_warm_up: bool,
}

fn realtime_session(session: Session) {
    let Session {
        realtime_priority,
        busy_poll,
        pinned,
        sender_process,
        no_warm_up,
    } = session;
    let seconds = session_seconds();
    // The sender process prepares its plan while this one does.
    let mut child = sender_process.then(|| {
        std::process::Command::new(std::env::current_exe().unwrap())
            .env(SENDER_ENV, "1")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    });
    let (setup, plan) = setup(seconds);
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut opts = LiveOptions::new("127.0.0.1:0".parse().unwrap());
    opts.foxglove_port = None;
    opts.robot_udp = Some(sink.local_addr().unwrap());
    opts.robot_rate_hz = 250.0;
    opts.duration_s = Some(seconds + 0.2);
    opts.realtime_priority = realtime_priority;
    opts.busy_poll = busy_poll;
    opts.warm_up = !no_warm_up;
    if pinned {
        opts.pin_cpus = vec![1];
    }
    let clock = WallClock::new();
    let mut runner = LiveRunner::bind(&setup, &opts, None, &clock).unwrap();
    let addr = runner.sensor_addr().unwrap();
    let stop = AtomicBool::new(false);
    // The robot is another machine: its socket is drained every 20 ms (non-blocking), so a
    // command's send does not wake a thread of this process that would preempt the loop
    // on the 2 cores before it stamps the send (a blocking sink measured p50 74 µs instead
    // of the tick's work).
    let sink_done = std::sync::Arc::new(AtomicBool::new(false));
    let sink_stop = std::sync::Arc::clone(&sink_done);
    let sink_thread = std::thread::spawn(move || {
        if pinned {
            pin_this_thread(0);
        }
        sink.set_nonblocking(true).unwrap();
        let mut buf = vec![0u8; 65536];
        let mut n = 0u64;
        loop {
            while sink.recv(&mut buf).is_ok() {
                n += 1;
            }
            if sink_stop.load(std::sync::atomic::Ordering::Relaxed) {
                return n;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    });
    let sender = match &mut child {
        Some(c) => {
            use std::io::Write as _;
            let mut stdin = c.stdin.take().unwrap();
            writeln!(stdin, "{addr}").unwrap();
            None
        }
        None => Some(std::thread::spawn(move || {
            if pinned {
                pin_this_thread(0);
            }
            let stop = AtomicBool::new(false);
            handover_live::stream(plan, &StreamFaults::default(), addr, &stop)
                .unwrap()
                .frames_sent
        })),
    };
    if let Err(e) = runner.run(&clock, &stop) {
        // The sender and sink threads are left to end on their own.
        println!("live session with realtime priority {realtime_priority:?} not run: {e}");
        sink_done.store(true, std::sync::atomic::Ordering::Relaxed);
        return;
    }
    let summary = runner.finish(&clock);
    let sent = match (sender, child) {
        (Some(s), _) => s.join().unwrap(),
        (None, Some(c)) => {
            let out = c.wait_with_output().unwrap();
            String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
        }
        (None, None) => unreachable!("a sender thread or process"),
    };
    std::thread::sleep(std::time::Duration::from_millis(50));
    sink_done.store(true, std::sync::atomic::Ordering::Relaxed);
    let received_by_robot = sink_thread.join().unwrap();
    let l = &summary.latency;
    let f = |p: Option<f64>| p.map(|v| format!("{v:.0}")).unwrap_or_else(|| "-".into());
    println!(
        "live session {seconds} s, SCHED_FIFO priority {realtime_priority:?}, busy poll {busy_poll}, pinned {pinned}, sender process {sender_process}, warm-up {}: {sent} frames sent, {} received, {} ticks ({} warm-ups), {} commands ({} at the robot), {} slots missed",
        !no_warm_up,
        summary.frames_received,
        summary.ticks,
        summary.warm_ups,
        summary.commands,
        received_by_robot,
        summary.command_slots_missed
    );
    println!(
        "  hand-over at {:?} s (sensed distance {:?} m), {} stale ticks, {} dropped",
        summary.metrics.as_ref().and_then(|m| m.hand_over_time_s),
        summary
            .metrics
            .as_ref()
            .and_then(|m| m.hand_over_sensed_distance_m),
        summary.stale_ticks,
        summary.dropped.total()
    );
    for (name, p) in [
        ("sender_to_received_us", l.sender_to_received_us),
        ("received_to_fused_us", l.received_to_fused_us),
        ("receive_to_command_us", l.receive_to_command_us),
        (
            "waited_receive_to_command_us",
            l.waited_receive_to_command_us,
        ),
        ("command_period_jitter_us", l.command_period_jitter_us),
    ] {
        println!(
            "  {name}: n {} p50 {} p99 {} max {}",
            p.count,
            f(p.p50),
            f(p.p99),
            f(p.max)
        );
    }
}

criterion_group!(benches, bench_tick);

fn main() {
    if std::env::var_os(SENDER_ENV).is_some() {
        sender_process();
        return;
    }
    benches();
    // HANDOVER_LIVE_BENCH_SESSIONS: which sessions, e.g. "normal,process" (default: all
    // but `process`). FIFO needs root or CAP_SYS_NICE (skipped with a message otherwise);
    // busy poll keeps one core at 100 %; `pinned` needs CPUs 0 and 1.
    let sessions = std::env::var("HANDOVER_LIVE_BENCH_SESSIONS")
        .unwrap_or_else(|_| "normal,fifo,busy,busy_fifo,pinned".into());
    let fifo = Some(20);
    for s in sessions.split(',') {
        let session = match s.trim() {
            "normal" => Session::default(),
            "fifo" => Session {
                realtime_priority: fifo,
                ..Session::default()
            },
            "busy" => Session {
                busy_poll: true,
                ..Session::default()
            },
            "busy_fifo" => Session {
                realtime_priority: fifo,
                busy_poll: true,
                ..Session::default()
            },
            "pinned" => Session {
                pinned: true,
                ..Session::default()
            },
            "process" => Session {
                sender_process: true,
                ..Session::default()
            },
            "cold" => Session {
                no_warm_up: true,
                ..Session::default()
            },
            "cold_process" => Session {
                sender_process: true,
                no_warm_up: true,
                ..Session::default()
            },
            other => {
                println!("unknown session '{other}' in HANDOVER_LIVE_BENCH_SESSIONS");
                continue;
            }
        };
        realtime_session(session);
    }
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
}
