//! `handover run` (placeholder until its issue lands).

/// Arguments of `handover run`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover run` is not available in this build yet")
}
