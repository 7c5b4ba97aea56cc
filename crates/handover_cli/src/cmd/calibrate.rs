//! `handover calibrate`: marker point clouds → `calib.toml` (`world_from_sensor` per sensor).
//!
//! ```text
//! handover calibrate --layout markers.toml --cloud A.ply [--cloud A2.ply …] --sensor NAME --out calib.toml
//! handover calibrate --sensor a --cloud A1.ply --cloud A2.ply --sensor b --cloud B1.ply --out calib.toml
//! ```
//!
//! Grouping of `--cloud` by `--sensor` follows the order on the command line: with one
//! `--sensor`, every cloud belongs to it. With several, if the first of these options is a
//! `--cloud`, each sensor takes the clouds given before it (since the previous `--sensor`);
//! otherwise each sensor takes the clouds given after it (until the next `--sensor`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::{ArgMatches, FromArgMatches};

use handover_calib::{CalibParams, MarkerLayout, calibrate_sensor, read_ply, write_calibration};

/// The options as clap sees them (the grouping needs the argument positions, hence the wrapper).
#[derive(Debug, clap::Args)]
struct RawArgs {
    /// Marker layout TOML (default: the embedded layout, printed by
    /// `handover config print-default markers`).
    #[arg(long, value_name = "FILE")]
    layout: Option<PathBuf>,
    /// A point cloud (PLY, ascii or binary little-endian, x/y/z float or double, metres, sensor
    /// frame). Repeat for several frames of a static scene.
    #[arg(long = "cloud", value_name = "FILE.ply", required = true, action = clap::ArgAction::Append)]
    clouds: Vec<PathBuf>,
    /// Sensor name (repeatable). With one --sensor every --cloud is its; with several, each
    /// sensor takes the clouds after it, or, if the first of these options is a --cloud, the
    /// clouds before it.
    #[arg(long = "sensor", value_name = "NAME", required = true, action = clap::ArgAction::Append)]
    sensors: Vec<String>,
    /// Output calibration file, written atomically; refused if it exists, unless --force.
    #[arg(long, value_name = "calib.toml")]
    out: PathBuf,
    /// Replace an existing --out (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
    /// Seed of the RANSAC and Monte-Carlo draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Arguments of `handover calibrate`.
#[derive(Debug)]
pub(crate) struct Args {
    layout: Option<PathBuf>,
    /// Clouds per sensor, in command-line order.
    groups: BTreeMap<String, Vec<PathBuf>>,
    out: PathBuf,
    force: bool,
    seed: u64,
}

/// Assigns clouds to sensors by their positions on the command line (see the module docs).
fn group(
    sensors: &[(usize, String)],
    clouds: &[(usize, PathBuf)],
) -> Result<BTreeMap<String, Vec<PathBuf>>, String> {
    let mut groups: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for (_, name) in sensors {
        if groups.insert(name.clone(), Vec::new()).is_some() {
            return Err(format!("--sensor {name} is given twice"));
        }
    }
    if let [(_, only)] = sensors {
        groups.insert(
            only.clone(),
            clouds.iter().map(|(_, c)| c.clone()).collect(),
        );
        return Ok(groups);
    }
    let first_sensor = sensors.iter().map(|(i, _)| *i).min().unwrap_or(usize::MAX);
    let first_cloud = clouds.iter().map(|(i, _)| *i).min().unwrap_or(usize::MAX);
    let clouds_before = first_cloud < first_sensor;
    for (ci, cloud) in clouds {
        let owner = if clouds_before {
            sensors
                .iter()
                .filter(|(si, _)| si > ci)
                .min_by_key(|(si, _)| *si)
        } else {
            sensors
                .iter()
                .filter(|(si, _)| si < ci)
                .max_by_key(|(si, _)| *si)
        };
        let Some((_, name)) = owner else {
            return Err(format!(
                "--cloud {} does not belong to any --sensor (clouds go {} their sensor)",
                cloud.display(),
                if clouds_before { "before" } else { "after" }
            ));
        };
        groups.entry(name.clone()).or_default().push(cloud.clone());
    }
    if let Some((name, _)) = groups.iter().find(|(_, c)| c.is_empty()) {
        return Err(format!("--sensor {name} has no --cloud"));
    }
    Ok(groups)
}

impl FromArgMatches for Args {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let raw = RawArgs::from_arg_matches(matches)?;
        let positions = |id: &str| -> Vec<usize> {
            matches
                .indices_of(id)
                .map(|i| i.collect())
                .unwrap_or_default()
        };
        let sensors: Vec<(usize, String)> =
            positions("sensors").into_iter().zip(raw.sensors).collect();
        let clouds: Vec<(usize, PathBuf)> =
            positions("clouds").into_iter().zip(raw.clouds).collect();
        let groups = group(&sensors, &clouds).map_err(|e| {
            clap::Error::raw(clap::error::ErrorKind::ArgumentConflict, format!("{e}\n"))
        })?;
        Ok(Self {
            layout: raw.layout,
            groups,
            out: raw.out,
            force: raw.force,
            seed: raw.seed,
        })
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

impl clap::Args for Args {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        RawArgs::augment_args(cmd)
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        RawArgs::augment_args_for_update(cmd)
    }
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs: Vec<(&str, &std::path::Path)> = args
        .groups
        .values()
        .flatten()
        .map(|p| ("--cloud", p.as_path()))
        .collect();
    inputs.extend(args.layout.as_deref().map(|p| ("--layout", p)));
    handover_results::check_output_not_input(&args.out, &inputs)?;
    let out = handover_results::AtomicFile::create(&args.out, args.force)?;
    let layout = match &args.layout {
        Some(path) => MarkerLayout::from_path(path)?,
        None => MarkerLayout::default(),
    };
    let mut params = CalibParams {
        seed: args.seed,
        ..CalibParams::default()
    };
    params.detection.seed = args.seed;
    let mut results = BTreeMap::new();
    for (sensor, paths) in &args.groups {
        let clouds = paths
            .iter()
            .map(|p| read_ply(p))
            .collect::<Result<Vec<_>, _>>()
            .with_context(|| format!("sensor {sensor}"))?;
        let calib = calibrate_sensor(&layout, &clouds, &params).with_context(|| {
            format!("calibrating sensor {sensor} from {} cloud(s)", clouds.len())
        })?;
        let t = calib.world_from_sensor.translation.vector;
        let r = &calib.report;
        println!(
            "{sensor}: {}/{} frames, translation_m = [{:.4}, {:.4}, {:.4}], side errors (mm) = [{:.1}, {:.1}, {:.1}], \
             sigma rotation {:.3} deg, workspace error p95 {:.1} mm, points per frame (sphere + cone) = [{}]",
            r.frames_used,
            r.frames_total,
            t.x,
            t.y,
            t.z,
            r.side_errors_m[0] * 1e3,
            r.side_errors_m[1] * 1e3,
            r.side_errors_m[2] * 1e3,
            r.rotation_sigma_deg,
            r.workspace_error_p95_m * 1e3,
            r.markers
                .iter()
                .map(|m| format!("{:.0} + {:.0}", m.inliers_mean, m.cone_points_mean))
                .collect::<Vec<_>>()
                .join(", ")
        );
        results.insert(sensor.clone(), calib);
    }
    write_calibration(out.path(), &results)?;
    out.commit()?;
    println!("wrote {}", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[(usize, &str)]) -> Vec<(usize, String)> {
        v.iter().map(|(i, n)| (*i, (*n).to_owned())).collect()
    }
    fn c(v: &[(usize, &str)]) -> Vec<(usize, PathBuf)> {
        v.iter().map(|(i, n)| (*i, PathBuf::from(n))).collect()
    }

    #[test]
    fn grouping_follows_argument_order() {
        // One sensor: every cloud, wherever it stands.
        let g = group(&s(&[(5, "a")]), &c(&[(1, "A1"), (3, "A2")])).unwrap();
        assert_eq!(g["a"].len(), 2);
        // Sensor first: clouds after it.
        let g = group(
            &s(&[(1, "a"), (7, "b")]),
            &c(&[(3, "A1"), (5, "A2"), (9, "B1")]),
        )
        .unwrap();
        assert_eq!(g["a"], vec![PathBuf::from("A1"), PathBuf::from("A2")]);
        assert_eq!(g["b"], vec![PathBuf::from("B1")]);
        // Clouds first: clouds before their sensor.
        let g = group(&s(&[(3, "a"), (7, "b")]), &c(&[(1, "A1"), (5, "B1")])).unwrap();
        assert_eq!(g["a"], vec![PathBuf::from("A1")]);
        assert_eq!(g["b"], vec![PathBuf::from("B1")]);
        // Errors: a sensor without clouds, a stray cloud, a repeated name.
        assert!(group(&s(&[(1, "a"), (3, "b")]), &c(&[(5, "B1")])).is_err());
        assert!(group(&s(&[(3, "a"), (7, "b")]), &c(&[(1, "A1"), (9, "X")])).is_err());
        assert!(group(&s(&[(1, "a"), (3, "a")]), &c(&[(5, "B1")])).is_err());
    }
}
