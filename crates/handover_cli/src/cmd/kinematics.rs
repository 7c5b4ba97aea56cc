//! `handover kinematics` (placeholder until its issue lands).

/// Arguments of `handover kinematics`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover kinematics` is not available in this build yet")
}
