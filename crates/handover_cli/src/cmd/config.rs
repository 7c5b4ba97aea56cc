//! `handover config print-default | check FILE`.

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `handover config`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(subcommand)]
    action: Action,
}

/// Which embedded default to print.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Which {
    /// The default scenario (the paper's protocol), with every key.
    Scenario,
    /// The two virtual sensors and the person's default placement (`handover sensors --layout`).
    SensorLayout,
    /// A recording placement (`handover sensors --placement`).
    Placement,
    /// The calibration marker layout (`handover calibrate --layout`).
    Markers,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Print an embedded default configuration as TOML.
    PrintDefault {
        /// What to print.
        #[arg(value_enum, default_value = "scenario")]
        which: Which,
    },
    /// Check a scenario file: parse it, validate it and prepare it (reads its recordings).
    Check {
        /// The scenario file.
        file: PathBuf,
    },
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    match args.action {
        Action::PrintDefault { which } => {
            let text = match which {
                Which::Scenario => handover_sim::Scenario::default_experiment().to_toml_string()?,
                Which::SensorLayout => handover_perception::default_layout_toml().to_owned(),
                Which::Placement => handover_perception::default_placement_toml().to_owned(),
                Which::Markers => handover_calib::default_layout_toml().to_owned(),
            };
            print!("{text}");
            Ok(())
        }
        Action::Check { file } => {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let origin = file.display().to_string();
            let scenario = handover_sim::Scenario::from_toml_str(&text, &origin)?;
            tracing::debug!("{origin}: parsed, preparing");
            // The same validation and preparation `handover run` does before any work.
            let prep = handover_sim::prepare_from(scenario, &origin, file.parent())?;
            println!(
                "{}: ok ({} tests × {} speeds = {} runs)",
                file.display(),
                prep.scenario.tests.len(),
                prep.scenario.speed_factors.len(),
                prep.plan().len()
            );
            Ok(())
        }
    }
}
