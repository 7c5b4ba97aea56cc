//! One module per subcommand; each has `Args` (clap) and `run(Args) -> anyhow::Result<()>`.

pub(crate) mod calibrate;
pub(crate) mod config;
pub(crate) mod fuse;
pub(crate) mod kinematics;
pub(crate) mod live;
pub(crate) mod live_view;
pub(crate) mod reaches;
pub(crate) mod render_markers;
pub(crate) mod report;
pub(crate) mod run;
pub(crate) mod sensors;
pub(crate) mod stream;
pub(crate) mod sweep;
