//! `handover render-markers` (placeholder until its issue lands).

/// Arguments of `handover render-markers`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover render-markers` is not available in this build yet")
}
