//! `handover calibrate` (placeholder until its issue lands).

/// Arguments of `handover calibrate`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover calibrate` is not available in this build yet")
}
