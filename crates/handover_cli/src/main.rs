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
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("HANDOVER_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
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
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            std::process::ExitCode::FAILURE
        }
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
    fn each_cause_appears_once() {
        let io = || std::io::Error::other("disk on fire");
        let e = anyhow::Error::from(Prints(io())).context("writing out/");
        assert_eq!(error_chain(&e), "writing out/: outer: disk on fire");
        let e = anyhow::Error::from(io()).context("reading a.csv");
        assert_eq!(error_chain(&e), "reading a.csv: disk on fire");
    }
}
