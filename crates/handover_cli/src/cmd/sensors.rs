//! `handover sensors` (placeholder until its issue lands).

/// Arguments of `handover sensors`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover sensors` is not available in this build yet")
}
