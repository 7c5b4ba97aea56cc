//! `handover fuse` (placeholder until its issue lands).

/// Arguments of `handover fuse`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {}

pub(crate) fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`handover fuse` is not available in this build yet")
}
