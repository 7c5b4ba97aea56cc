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
    /// Output skeleton-track CSV (world frame).
    #[arg(long)]
    out: PathBuf,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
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
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    hp::write_skeleton_track_csv(&args.out, &track)?;
    println!(
        "fused {} frames ({}) -> {}",
        track.frames.len(),
        track.meta("fusion_status").unwrap_or(""),
        args.out.display()
    );
    Ok(())
}
