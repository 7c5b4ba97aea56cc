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
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
