//! `handover fuse`: fuse two sensor views into one skeleton track in the world frame
//! (duplex-Kinect fusion, Yeung, Kwok and Wang 2013; `handover_perception::fusion`).

use std::path::PathBuf;

use anyhow::Context as _;
use handover_perception as hp;

/// Arguments of `handover fuse`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// View of sensor A, in its own frame (KinectReader CSV or skeleton-track CSV).
    #[arg(long)]
    a: PathBuf,
    /// View of sensor B, in its own frame.
    #[arg(long)]
    b: PathBuf,
    /// Sensor poses (`sensors.toml` from `handover sensors`, or a calibration file of the
    /// same layout).
    #[arg(long)]
    calib: PathBuf,
    /// Name of sensor A's table in the calibration file.
    #[arg(long, default_value = "sensor_a")]
    name_a: String,
    /// Name of sensor B's table in the calibration file.
    #[arg(long, default_value = "sensor_b")]
    name_b: String,
    /// Output skeleton-track CSV (world frame), written atomically (a temporary file beside
    /// it, renamed at the end); refused if it exists, unless --force.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing --out (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    handover_results::check_output_not_input(
        &args.out,
        &[("--a", &args.a), ("--b", &args.b), ("--calib", &args.calib)],
    )?;
    let out = handover_results::AtomicFile::create(&args.out, args.force)?;
    let a = hp::read_track(&args.a)?;
    let b = hp::read_track(&args.b)?;
    let text = std::fs::read_to_string(&args.calib)
        .with_context(|| format!("reading {}", args.calib.display()))?;
    let poses = hp::SensorPoses::from_toml_str(&text)
        .with_context(|| format!("in {}", args.calib.display()))?;
    let world_from_a = poses.pose(&args.name_a)?;
    let world_from_b = poses.pose(&args.name_b)?;
    let fused = hp::fuse_views(
        &a,
        &b,
        &world_from_a,
        &world_from_b,
        &hp::FusionConfig::default(),
    )?;
    let track = hp::fused_track("fused", &fused);
    hp::write_skeleton_track_csv(out.path(), &track)?;
    out.commit()?;
    println!(
        "fused {} frames ({}) -> {}",
        track.frames.len(),
        track.meta("fusion_status").unwrap_or(""),
        args.out.display()
    );
    Ok(())
}
