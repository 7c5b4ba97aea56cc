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

use anyhow::bail;
use handover_calib::{
    MarkerLayout, PlyEncoding, RenderParams, read_sensor_poses, render_frames_iter, write_ply,
};

/// Most frames per sensor: 100,000 (a binary frame of the default scene is ≈ 0.3 MB, so at
/// most ≈ 30 GB per sensor on disk; memory holds one frame whatever the count).
pub(crate) const MAX_FRAMES: usize = 100_000;

/// Arguments of `handover render-markers`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Marker layout TOML (default: the embedded layout).
    #[arg(long, value_name = "FILE")]
    layout: Option<PathBuf>,
    /// Sensor poses (`[sensors.<name>.world_from_sensor]` tables).
    #[arg(long = "sensor-pose", value_name = "FILE.toml")]
    sensor_pose: PathBuf,
    /// Frames per sensor (independent noise, static scene), 1 to 100000.
    #[arg(long, default_value_t = 1)]
    frames: usize,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write ASCII PLY instead of binary little-endian.
    #[arg(long)]
    ascii: bool,
    /// Output directory, written atomically (refused if not empty, unless --force).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Replace a non-empty --out whole (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    if args.frames == 0 || args.frames > MAX_FRAMES {
        bail!(
            "--frames {} is outside 1..={MAX_FRAMES} (frames per sensor)",
            args.frames
        );
    }
    let mut inputs = vec![("--sensor-pose", args.sensor_pose.as_path())];
    inputs.extend(args.layout.as_deref().map(|p| ("--layout", p)));
    handover_results::check_output_not_input(&args.out, &inputs)?;
    let layout = match &args.layout {
        Some(path) => MarkerLayout::from_path(path)?,
        None => MarkerLayout::default(),
    };
    // Sensor names are checked as file names by the reader (`../../escaped` is refused).
    let poses = read_sensor_poses(&args.sensor_pose)?;
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    let params = RenderParams::default();
    let encoding = if args.ascii {
        PlyEncoding::Ascii
    } else {
        PlyEncoding::BinaryLittleEndian
    };
    // One noise stream per sensor (in name order), so adding a sensor leaves the others' clouds unchanged.
    for (stream, (name, world_from_sensor)) in (0u64..).zip(&poses) {
        let clouds = render_frames_iter(
            &layout,
            world_from_sensor,
            &params,
            args.frames,
            args.seed,
            stream,
        );
        for (frame, cloud) in clouds.enumerate() {
            let file = format!("{name}_{frame:03}.ply");
            write_ply(&out.path().join(&file), &cloud, encoding)?;
            println!("{}: {} points", args.out.join(&file).display(), cloud.len());
        }
    }
    out.commit()?;
    Ok(())
}
