//! `handover render-markers`: synthetic Kinect v2 marker clouds (PLY) from sensor poses.
//!
//! ```text
//! handover render-markers --layout markers.toml --sensor-pose poses.toml [--frames N] [--seed N] --out DIR
//! ```
//!
//! The pose file has `[sensors.<name>.world_from_sensor]` tables (`translation_m` plus
//! `quaternion_wxyz`, `rotation_rowmajor`, `roll_pitch_yaw_deg` or `look_at_m`), the shape of
//! `calib.toml`. Writes `DIR/<name>_<frame>.ply` (binary little-endian float x/y/z, sensor frame:
//! Kinect camera space x left, y up, z forward, metres), frames numbered from 000.

use std::path::PathBuf;

use handover_calib::{
    MarkerLayout, PlyEncoding, RenderParams, read_sensor_poses, render_frames, write_ply,
};

/// Arguments of `handover render-markers`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Marker layout TOML (default: the embedded layout).
    #[arg(long, value_name = "FILE")]
    layout: Option<PathBuf>,
    /// Sensor poses (`[sensors.<name>.world_from_sensor]` tables).
    #[arg(long = "sensor-pose", value_name = "FILE.toml")]
    sensor_pose: PathBuf,
    /// Frames per sensor (independent noise, static scene).
    #[arg(long, default_value_t = 1)]
    frames: usize,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write ASCII PLY instead of binary little-endian.
    #[arg(long)]
    ascii: bool,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let layout = match &args.layout {
        Some(path) => MarkerLayout::from_path(path)?,
        None => MarkerLayout::default(),
    };
    let poses = read_sensor_poses(&args.sensor_pose)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", args.out.display()))?;
    let params = RenderParams::default();
    let encoding = if args.ascii {
        PlyEncoding::Ascii
    } else {
        PlyEncoding::BinaryLittleEndian
    };
    // One noise stream per sensor (in name order), so adding a sensor leaves the others' clouds unchanged.
    for (stream, (name, world_from_sensor)) in (0u64..).zip(&poses) {
        let clouds = render_frames(
            &layout,
            world_from_sensor,
            &params,
            args.frames,
            args.seed,
            stream,
        );
        for (frame, cloud) in clouds.iter().enumerate() {
            let path = args.out.join(format!("{name}_{frame:03}.ply"));
            write_ply(&path, cloud, encoding)?;
            println!("{}: {} points", path.display(), cloud.len());
        }
    }
    Ok(())
}
