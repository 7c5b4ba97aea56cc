//! `handover sensors`: two virtual Kinect v2 views of a recorded track.
//!
//! Reads the track (KinectReader CSV, skeleton-track CSV or Azure Kinect JSON), places it in
//! the world (`--placement`, or the layout's `[person]` rule), resamples it at the sensor
//! rate and writes, in `--out`:
//! - `sensor_a.csv`, `sensor_b.csv`: each view in its own sensor frame (KinectReader CSV);
//! - `truth.csv`: the placed, cleaned and resampled track in the world (skeleton-track CSV);
//! - `sensors.toml`: the true `world_from_sensor` of each sensor (calibration-file layout).

use std::path::PathBuf;

use anyhow::Context as _;
use handover_perception as hp;

/// Arguments of `handover sensors`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The recording (KinectReader CSV, skeleton-track CSV or Azure Kinect JSON).
    #[arg(long)]
    track: PathBuf,
    /// Placement TOML (`[world_from_recording]`); default: the layout's `[person]` rule.
    #[arg(long)]
    placement: Option<PathBuf>,
    /// Sensor layout TOML; default: the embedded layout
    /// (`handover config print-default sensor-layout`).
    #[arg(long)]
    layout: Option<PathBuf>,
    /// Seed of the sensor noise, occlusion offsets and dropped frames.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory, written atomically (refused if not empty, unless --force).
    #[arg(long)]
    out: PathBuf,
    /// Replace a non-empty --out whole (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let layout = match &args.layout {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            hp::SensorLayout::from_toml_str(&text).with_context(|| format!("in {}", p.display()))?
        }
        None => hp::SensorLayout::default(),
    };
    let mut inputs = vec![("--track", args.track.as_path())];
    inputs.extend(args.placement.as_deref().map(|p| ("--placement", p)));
    inputs.extend(args.layout.as_deref().map(|p| ("--layout", p)));
    handover_results::check_output_not_input(&args.out, &inputs)?;
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    let track = hp::read_track(&args.track)?;
    let placement = match &args.placement {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            hp::Placement::from_toml_str(&text).with_context(|| format!("in {}", p.display()))?
        }
        None => layout.person.placement_for(&track)?,
    };
    let placed = placement.apply(&track)?;
    let truth = hp::truth_at_sensor_rate(&placed, layout.rate_hz)?;
    let views = hp::simulate_views(&truth, &layout, &[], args.seed)?;
    let dir = out.path();
    hp::write_kinect_reader_csv(&dir.join("sensor_a.csv"), &views[0])?;
    hp::write_kinect_reader_csv(&dir.join("sensor_b.csv"), &views[1])?;
    hp::write_skeleton_track_csv(&dir.join("truth.csv"), &truth)?;
    let mut poses = hp::SensorPoses::default();
    poses.insert("sensor_a", &layout.sensor_a.world_from_sensor()?);
    poses.insert("sensor_b", &layout.sensor_b.world_from_sensor()?);
    let header = format!(
        "# True sensor poses written by `handover sensors` (track {}, seed {}).\n\
         # world_from_sensor maps Kinect v2 camera space (x left, y up, z away) into the world F_R.\n\
         # The placement used: world_from_recording = {:?}\n",
        args.track.display(),
        args.seed,
        placement.world_from_recording
    );
    let sensors_toml = dir.join("sensors.toml");
    std::fs::write(&sensors_toml, format!("{header}{}", poses.to_toml_string()))
        .with_context(|| format!("writing {}", sensors_toml.display()))?;
    out.commit()?;
    println!(
        "{}: {} truth frames at {} Hz; sensor_a {} frames, sensor_b {} frames -> {}",
        track.name,
        truth.frames.len(),
        layout.rate_hz,
        views[0].frames.len(),
        views[1].frames.len(),
        args.out.display()
    );
    Ok(())
}
