//! `handover`: a collaborative robot arm takes an object from a person's hand.
//!
//! A thin layer over the library crates: parse arguments, set up logging, call one
//! subcommand's `run`, map errors to exit code 1 with the full error chain on stderr.

mod cmd;

use clap::{Parser, Subcommand};

/// Hand-over between a person and a collaborative robot arm (Melchiorre et al., ICINCO 2018),
/// reproduced and extended.
#[derive(Debug, Parser)]
#[command(name = "handover", version, about, long_about = None)]
struct Cli {
    /// More log lines on stderr: -v debug, -vv trace (default: info). `RUST_LOG`, when set,
    /// wins over -v and -q.
    #[arg(short, long, action = clap::ArgAction::Count, global = true, conflicts_with = "quiet")]
    verbose: u8,
    /// Only errors on stderr (no info or warning lines). `RUST_LOG`, when set, wins.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the experiment (default: the paper's protocol on real recorded motion).
    Run(cmd::run::Args),
    /// Forward kinematics and Jacobian of an arm, one JSON object per configuration.
    Kinematics(cmd::kinematics::Args),
    /// Produce two virtual Kinect views of a recorded track.
    Sensors(cmd::sensors::Args),
    /// Fuse two sensor views into one skeleton track in the world frame.
    Fuse(cmd::fuse::Args),
    /// Estimate world_from_sensor for each sensor from marker point clouds.
    Calibrate(cmd::calibrate::Args),
    /// Render synthetic marker point clouds (PLY) from a sensor pose.
    RenderMarkers(cmd::render_markers::Args),
    /// Print or check configuration files.
    Config(cmd::config::Args),
    /// Run a fault campaign (cells × seeds × tests × speeds) from a spec, or merge shards.
    Sweep(cmd::sweep::Args),
    /// Live mode: sensor frames over UDP in, robot commands over UDP out, on a wall clock.
    Live(cmd::live::Args),
    /// Send sensor frames in real time (a recording, views or a scenario test), with faults.
    Stream(cmd::stream::Args),
    /// List a recording's outgoing reaches (onset, end, duration, displacement, arm), numbered
    /// as a test's `reach_index` counts them.
    Reaches(cmd::reaches::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    init_logging(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Run(a) => cmd::run::run(a),
        Command::Kinematics(a) => cmd::kinematics::run(a),
        Command::Sensors(a) => cmd::sensors::run(a),
        Command::Fuse(a) => cmd::fuse::run(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::RenderMarkers(a) => cmd::render_markers::run(a),
        Command::Config(a) => cmd::config::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Live(a) => cmd::live::run(a),
        Command::Stream(a) => cmd::stream::run(a),
        Command::Reaches(a) => cmd::reaches::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The log level the flags ask for: `-q` error, none info, `-v` debug, `-vv` (or more) trace.
fn level_from_flags(verbose: u8, quiet: bool) -> &'static str {
    match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "info",
        (false, 1) => "debug",
        (false, _) => "trace",
    }
}

/// Log lines go to stderr (stdout carries only the commands' output). The filter is
/// `RUST_LOG` when it is set and non-empty (an env-filter directive such as `debug` or
/// `handover_live=trace,warn`; it wins over `-v`/`-q`), else the older `HANDOVER_LOG`, else
/// the level of [`level_from_flags`]. An unparsable `RUST_LOG` is reported and the flags'
/// level used.
fn init_logging(verbose: u8, quiet: bool) {
    use tracing_subscriber::EnvFilter;
    let from_flags = level_from_flags(verbose, quiet);
    let mut bad_env = None;
    let mut filter = None;
    for var in ["RUST_LOG", "HANDOVER_LOG"] {
        match std::env::var(var) {
            Ok(v) if !v.trim().is_empty() => {
                match EnvFilter::try_new(&v) {
                    Ok(f) => filter = Some(f),
                    Err(e) => bad_env = Some(format!("{var}={v:?} is not a log filter ({e})")),
                }
                break;
            }
            _ => {}
        }
    }
    use std::io::IsTerminal as _;
    tracing_subscriber::fmt()
        .with_env_filter(filter.unwrap_or_else(|| EnvFilter::new(from_flags)))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    if let Some(msg) = bad_env {
        tracing::warn!("{msg}; using the level {from_flags}");
    }
}

/// The error and its causes, `: `-separated, each cause once: a cause whose text the message
/// so far already contains (an error that prints its source) is not repeated.
fn error_chain(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !msg.contains(&text) {
            msg.push_str(": ");
            msg.push_str(&text);
        }
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Prints(#[source] std::io::Error);

    #[test]
    fn flags_set_the_level() {
        assert_eq!(level_from_flags(0, false), "info");
        assert_eq!(level_from_flags(1, false), "debug");
        assert_eq!(level_from_flags(2, false), "trace");
        assert_eq!(level_from_flags(5, false), "trace");
        assert_eq!(level_from_flags(0, true), "error");
    }

    #[test]
    fn each_cause_appears_once() {
        let io = || std::io::Error::other("disk on fire");
        let e = anyhow::Error::from(Prints(io())).context("writing out/");
        assert_eq!(error_chain(&e), "writing out/: outer: disk on fire");
        let e = anyhow::Error::from(io()).context("reading a.csv");
        assert_eq!(error_chain(&e), "reading a.csv: disk on fire");
    }
}
