//! `handover live --listen ADDR:PORT --calib calib.toml [--scenario FILE] [--out DIR]
//! [--duration-s S] [--robot-udp HOST:PORT] [--robot-rate-hz HZ]
//! [--robot-state-listen ADDR:PORT] [--foxglove-port PORT|off]`: the pipeline on a wall
//! clock, fed by sensor frames over UDP (`docs/live.md`).

use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use handover_live as hl;

/// Arguments of `handover live`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Address the sensor frames arrive at (one UDP datagram per frame; several sensors may
    /// share it), e.g. 0.0.0.0:5005.
    #[arg(long, value_parser = parse_addr)]
    listen: SocketAddr,
    /// Calibration file: one `[sensors.<name>.world_from_sensor]` table per sensor (1 or 2),
    /// as `handover calibrate` or `handover sensors` write it.
    #[arg(long)]
    calib: PathBuf,
    /// Scenario TOML (robot, controller, workspace, fusion, rate); default: the embedded one.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Output folder of summary.json and live.mcap (written beside it and renamed into place
    /// at the end; a non-empty folder is refused unless --force).
    #[arg(long, default_value = "handover-live")]
    out: PathBuf,
    /// Replace a non-empty --out whole.
    #[arg(long)]
    force: bool,
    /// Stop after this long (s); default: run until Ctrl-C.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Send one JSON command per robot period to this address (HOST:PORT).
    #[arg(long, value_parser = parse_addr)]
    robot_udp: Option<SocketAddr>,
    /// Command rate (Hz): commands are interpolated between the sensor ticks.
    #[arg(long, default_value_t = 250.0)]
    robot_rate_hz: f64,
    /// Send commands only on the fixed --robot-rate-hz cycle (one per period, as FRI needs).
    /// By default each sensor tick's first command also goes out at once, off the cycle.
    #[arg(long)]
    fixed_cycle: bool,
    /// Run the loop's receiver and scheduler threads under SCHED_FIFO at this priority
    /// (1-99), so that no ordinary process preempts them; needs root or CAP_SYS_NICE.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    realtime_priority: Option<u8>,
    /// Poll the sensor port without sleeping: the receiver's core never idles, so frames
    /// are handled with warm caches (lower receive -> command latency); costs one core.
    #[arg(long)]
    busy_poll: bool,
    /// Turn off the cache warm-up: by default, 0.5 ms before each frame set is due, the
    /// receiver runs one tick's work on copies of the loop (result thrown away, nothing
    /// sent), so the real tick finds its code in the caches; it changes no command.
    #[arg(long)]
    no_warm_up: bool,
    /// Pin the receiver thread (which runs the ticks) to CPU R and the scheduler thread to
    /// CPU S (default: R too), e.g. `--pin-cpus 1` or `--pin-cpus 1,0`; by default the
    /// kernel places them.
    #[arg(long, value_delimiter = ',', num_args = 1, value_name = "R[,S]")]
    pin_cpus: Vec<usize>,
    /// Receive the robot's measured joint positions here (`{"stamp_s", "q_rad"}`); the
    /// controller uses them as its state.
    #[arg(long, value_parser = parse_addr)]
    robot_state_listen: Option<SocketAddr>,
    /// With --robot-state-listen: state older than this (s) is lost: commanding stops and
    /// the program exits with status 1 at the end.
    #[arg(long, default_value_t = 0.1)]
    robot_state_timeout_s: f64,
    /// With --robot-state-listen: how long (s) the robot may take to send its first state
    /// before it counts as lost.
    #[arg(long, default_value_t = 10.0)]
    robot_state_connect_timeout_s: f64,
    /// Port of the Foxglove WebSocket server, or `off`.
    #[arg(long, default_value = "8765", value_parser = parse_port_or_off)]
    foxglove_port: PortOrOff,
    /// Address the Foxglove WebSocket server binds: 127.0.0.1 (this machine only) or
    /// 0.0.0.0 (every interface, to watch from another computer).
    #[arg(long, default_value = "127.0.0.1", value_parser = parse_host)]
    foxglove_host: std::net::IpAddr,
    /// The person's receiving arm.
    #[arg(long, value_enum, default_value_t = Arm::Right)]
    arm: Arm,
    /// Drop a frame as late when its receive − stamp exceeds the smallest seen from its
    /// sensor by more than this (s).
    #[arg(long, default_value_t = 0.1)]
    late_after_s: f64,
}

/// An IP address to bind (no host names: the server binds, it does not resolve).
fn parse_host(s: &str) -> Result<std::net::IpAddr, String> {
    s.parse()
        .map_err(|_| format!("'{s}' is not an IP address (for example 127.0.0.1 or 0.0.0.0)"))
}

/// A port number or `off`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PortOrOff(Option<u16>);

fn parse_port_or_off(s: &str) -> Result<PortOrOff, String> {
    if s.eq_ignore_ascii_case("off") {
        return Ok(PortOrOff(None));
    }
    s.parse::<u16>()
        .map(|p| PortOrOff(Some(p)))
        .map_err(|_| format!("'{s}' is neither a port number (0-65535) nor 'off'"))
}

/// `HOST:PORT`, resolved (first address).
pub(crate) fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    s.to_socket_addrs()
        .map_err(|e| format!("'{s}' is not HOST:PORT: {e}"))?
        .next()
        .ok_or_else(|| format!("'{s}' resolves to no address"))
}

/// The receiving arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Arm {
    /// The person's right arm.
    Right,
    /// The person's left arm.
    Left,
}

pub(crate) fn load_scenario(
    path: Option<&PathBuf>,
) -> anyhow::Result<(handover_sim::Scenario, Option<PathBuf>)> {
    Ok(match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario {}", path.display()))?;
            (
                handover_sim::Scenario::from_toml_str(&text, &path.display().to_string())?,
                path.parent().map(|p| p.to_path_buf()),
            )
        }
        None => (handover_sim::Scenario::paper_protocol(), None),
    })
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let (scenario, base_dir) = load_scenario(args.scenario.as_ref())?;
    // Every file the scenario names (robot.model, recordings) is an input too: --force
    // must never delete one.
    let scenario_inputs = scenario.input_paths(base_dir.as_deref());
    let setup = hl::LiveSetup::from_calib_file(scenario, base_dir.as_deref(), &args.calib)
        .with_context(|| format!("setting up from {}", args.calib.display()))?;
    let mut options = hl::LiveOptions::new(args.listen);
    options.robot_udp = args.robot_udp;
    options.robot_rate_hz = args.robot_rate_hz;
    options.robot_state_listen = args.robot_state_listen;
    options.robot_state_timeout_s = args.robot_state_timeout_s;
    options.robot_state_connect_timeout_s = args.robot_state_connect_timeout_s;
    options.duration_s = args.duration_s;
    // Everything goes into `out.path()` (beside --out) until the end of the session.
    handover_results::check_output_not_input(
        &args.out,
        &[("--calib", args.calib.as_path())]
            .into_iter()
            .chain(args.scenario.as_deref().map(|p| ("--scenario", p)))
            .chain(
                scenario_inputs
                    .iter()
                    .map(|(k, p)| (k.as_str(), p.as_path())),
            )
            .collect::<Vec<_>>(),
    )?;
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    options.out = Some(out.path().to_path_buf());
    options.foxglove_port = args.foxglove_port.0;
    options.arm = match args.arm {
        Arm::Right => handover_core::Side::Right,
        Arm::Left => handover_core::Side::Left,
    };
    options.late_after_s = args.late_after_s;
    options.fixed_cycle = args.fixed_cycle;
    options.realtime_priority = args.realtime_priority;
    options.busy_poll = args.busy_poll;
    options.warm_up = !args.no_warm_up;
    options.pin_cpus = args.pin_cpus;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    let names: Vec<&str> = setup.sensors.iter().map(|(n, _)| n.as_str()).collect();
    eprintln!(
        "handover live: sensors {names:?} on {}, {} Hz commands{}; Ctrl-C stops",
        args.listen,
        args.robot_rate_hz,
        match args.robot_udp {
            Some(a) => format!(" to {a}"),
            None => " to the built-in servo model".into(),
        }
    );
    // The Foxglove live view (WebSocket server and DIR/live.mcap), on the observer's thread.
    let viz = handover_viz::LiveViz::start(handover_viz::VizOptions {
        websocket_port: args.foxglove_port.0,
        websocket_host: args.foxglove_host.to_string(),
        mcap_path: Some(out.path().join("live.mcap")),
        server_name: "handover live".into(),
        ..Default::default()
    })
    .context("starting the Foxglove live view")?;
    if let Some(port) = viz.websocket_port() {
        eprintln!(
            "handover live: Foxglove live view on ws://{}:{port}",
            match args.foxglove_host {
                h if h.is_unspecified() => "<this machine's address>".to_owned(),
                h if h.is_loopback() => "localhost".to_owned(),
                h => h.to_string(),
            }
        );
    }
    let observer: Box<dyn hl::LiveObserver> =
        Box::new(super::live_view::FoxgloveObserver::new(viz));
    let summary = match hl::run_live(&setup, &options, Some(observer), &stop) {
        Ok(summary) => summary,
        // The session's recording is worth keeping after an error: leave the temporary
        // folder (live.mcap, and summary.json if it was written) and name it.
        Err(e) => {
            let kept = out.keep();
            return Err(anyhow::Error::new(e).context(format!(
                "the live session failed; what it recorded is kept in {}",
                kept.display()
            )));
        }
    };
    out.commit()?;
    let p = |x: Option<f64>| x.map(|v| format!("{v:.0}")).unwrap_or_else(|| "-".into());
    let lat = &summary.latency.receive_to_command_us;
    println!(
        "{:.1} s: {} frames ({} dropped), {} ticks ({} stale), {} commands; receive->command p50 {} us p99 {} us max {} us; hand-over {} -> {}",
        summary.duration_s,
        summary.frames_received,
        summary.dropped.total(),
        summary.ticks,
        summary.stale_ticks,
        summary.commands,
        p(lat.p50),
        p(lat.p99),
        p(lat.max),
        summary
            .metrics
            .as_ref()
            .and_then(|m| m.hand_over_time_s)
            .map(|t| format!("at {t:.2} s"))
            .unwrap_or_else(|| "none".into()),
        args.out.join("summary.json").display()
    );
    if summary.robot_state_lost {
        anyhow::bail!(
            "the robot state was lost during the session (commands stopped); see {}",
            args.out.join("summary.json").display()
        );
    }
    if !summary.stopped {
        anyhow::bail!(
            "the arm was not at rest when the session ended (braking did not finish within 5 s); see {}",
            args.out.join("summary.json").display()
        );
    }
    Ok(())
}
