//! `handover config` (placeholder until its issue lands).

/// Arguments of `handover config`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover config` is not available in this build yet")
}
