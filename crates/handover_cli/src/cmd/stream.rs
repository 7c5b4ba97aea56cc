//! `handover stream --to HOST:PORT (--track FILE | --views DIR | --test NAME) [faults]`:
//! sends sensor frames in real time, as a cell's sensors would (`docs/live.md`).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use handover_live as hl;
use handover_perception as hp;

/// Arguments of `handover stream`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["track", "views", "test"])))]
pub(crate) struct Args {
    /// Where to send the frames (the `--listen` address of `handover live`); required
    /// unless --write-calib is given.
    #[arg(long, value_parser = super::live::parse_addr, required_unless_present = "write_calib")]
    to: Option<SocketAddr>,
    /// Write the sensors' true poses (a calib.toml for `handover live --calib`); without
    /// --to, only that.
    #[arg(long)]
    write_calib: Option<PathBuf>,
    /// Overwrite an existing --write-calib file.
    #[arg(long)]
    force: bool,
    /// A recording (KinectReader CSV, skeleton-track CSV or Azure Kinect JSON), placed by the
    /// layout's `[person]` rule and seen by the virtual Kinects, as `handover sensors` does.
    #[arg(long)]
    track: Option<PathBuf>,
    /// Views written by `handover sensors` (`sensors.toml` and `<name>.csv` per sensor).
    #[arg(long)]
    views: Option<PathBuf>,
    /// A test of the scenario (its person, at --speed-factor), seen by the scenario's
    /// virtual Kinects.
    #[arg(long)]
    test: Option<String>,
    /// Scenario TOML for --test; default: the embedded one.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Speed factor of --test.
    #[arg(long, default_value_t = 1.0)]
    speed_factor: f64,
    /// Sensor layout TOML for --track; default: the embedded layout.
    #[arg(long)]
    layout: Option<PathBuf>,
    /// Number of virtual sensors for --track and --test (1 or 2).
    #[arg(long, default_value_t = 2)]
    sensors: usize,
    /// Stop after this long (s of the recording); default: all of it (--test: hand stop
    /// + 6 s).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Seed of the virtual sensors and of the faults.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Probability (0..1) that a frame is dropped.
    #[arg(long, default_value_t = 0.0)]
    drop_prob: f64,
    /// Constant delay added to every frame (s).
    #[arg(long, default_value_t = 0.0)]
    delay_s: f64,
    /// Extra random delay, uniform in [0, jitter) (s); above one period it reorders frames.
    #[arg(long, default_value_t = 0.0)]
    jitter_s: f64,
    /// Start of an outage (s from the start).
    #[arg(long)]
    outage_start_s: Option<f64>,
    /// Length of the outage (s).
    #[arg(long, default_value_t = 0.0)]
    outage_duration_s: f64,
    /// The sensor the outage silences (default: every sensor).
    #[arg(long)]
    outage_sensor: Option<String>,
    /// Junk datagrams per second (garbage, truncated, unknown sensor, oversized, 24 joints).
    #[arg(long, default_value_t = 0.0)]
    junk_rate_hz: f64,
}

/// Seed offset of the faults' stream (apart from the sensors').
const FAULT_SEED_SALT: u64 = 0x5EED_0000;

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    check_flags(&args)?;
    if let Some(out) = &args.write_calib {
        let mut inputs: Vec<(&str, &std::path::Path)> = Vec::new();
        for (flag, p) in [
            ("--scenario", &args.scenario),
            ("--views", &args.views),
            ("--track", &args.track),
            ("--layout", &args.layout),
        ] {
            if let Some(p) = p {
                inputs.push((flag, p.as_path()));
            }
        }
        // The views' own calibration is read too.
        let views_calib = args.views.as_ref().map(|d| d.join("sensors.toml"));
        if let Some(c) = &views_calib {
            inputs.push(("--views", c.as_path()));
        }
        // And every file the scenario names (robot.model, recordings).
        // (A scenario that does not read is reported below, where it is used.)
        let scenario_inputs = match &args.scenario {
            Some(path) => super::live::load_scenario(Some(path))
                .map(|(scenario, base_dir)| scenario.input_paths(base_dir.as_deref()))
                .unwrap_or_default(),
            None => Vec::new(),
        };
        inputs.extend(
            scenario_inputs
                .iter()
                .map(|(k, p)| (k.as_str(), p.as_path())),
        );
        handover_results::check_output_not_input(out, &inputs)?;
    }
    let mut poses = hp::SensorPoses::default();
    let mut plan = if let Some(dir) = &args.views {
        let calib = dir.join("sensors.toml");
        for (name, pose) in handover_calib::read_calibration(&calib)? {
            poses.insert(&name, &pose);
        }
        hl::StreamPlan::from_views_dir(dir).with_context(|| format!("reading {}", dir.display()))?
    } else if let Some(track) = &args.track {
        let layout = match &args.layout {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                hp::SensorLayout::from_toml_str(&text)
                    .with_context(|| format!("in {}", p.display()))?
            }
            None => hp::SensorLayout::default(),
        };
        for k in layout.sensors()?.iter().take(args.sensors) {
            poses.insert(&k.name, &k.world_from_sensor);
        }
        hl::StreamPlan::from_track(track, &layout, args.sensors, args.seed)
            .with_context(|| format!("playing {}", track.display()))?
    } else {
        let name = args.test.as_deref().unwrap_or_default();
        let (mut scenario, base_dir) = super::live::load_scenario(args.scenario.as_ref())?;
        scenario.calibrate_sensors = false;
        let exp = handover_sim::prepare(scenario, base_dir.as_deref())?;
        let s = &exp.scenario;
        let test = s
            .tests
            .iter()
            .position(|t| t.name == name)
            .with_context(|| {
                let names: Vec<&str> = s.tests.iter().map(|t| t.name.as_str()).collect();
                format!("--test: no test named '{name}' (tests: {names:?})")
            })?;
        let factor = s
            .speed_factors
            .iter()
            .position(|f| (*f - args.speed_factor).abs() < 1e-9)
            .with_context(|| {
                format!(
                    "--speed-factor: {} is not one of the scenario's {:?}",
                    args.speed_factor, s.speed_factors
                )
            })?;
        let motion = exp.motion(handover_sim::RunPlan { test, factor })?;
        let kinects = s.sensors.sensors()?;
        if !(1..=2).contains(&args.sensors) {
            anyhow::bail!("--sensors: 1 or 2, got {}", args.sensors);
        }
        for k in kinects.iter().take(args.sensors) {
            poses.insert(&k.name, &k.world_from_sensor);
        }
        let duration = args.duration_s.unwrap_or(motion.hand_stop_time_s + 6.0);
        hl::StreamPlan::from_motion(
            &motion,
            &kinects[..args.sensors],
            s.rate_hz,
            duration,
            args.seed,
        )
    };
    if let Some(d) = args.duration_s {
        plan.truncate_s(d);
    }
    if let Some(path) = &args.write_calib {
        let header = "# The true world_from_sensor of each sensor `handover stream` plays (for `handover live --calib`).\n";
        let out = handover_results::AtomicFile::create(path, args.force)?;
        std::fs::write(out.path(), format!("{header}{}", poses.to_toml_string()))
            .with_context(|| format!("writing {}", path.display()))?;
        out.commit()?;
        eprintln!("wrote {}", path.display());
    }
    let Some(to) = args.to else {
        return Ok(());
    };
    let faults = hl::StreamFaults {
        drop_prob: args.drop_prob,
        delay_s: args.delay_s,
        jitter_s: args.jitter_s,
        outage_start_s: args.outage_start_s,
        outage_duration_s: args.outage_duration_s,
        outage_sensor: args.outage_sensor.clone(),
        junk_rate_hz: args.junk_rate_hz,
        seed: args.seed ^ FAULT_SEED_SALT,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    eprintln!(
        "handover stream: {} frames of {:?} over {:.1} s to {}",
        plan.frames.len(),
        plan.names,
        plan.duration_s(),
        to
    );
    let report = hl::stream(plan, &faults, to, &stop)?;
    println!(
        "sent {} frames ({} dropped, {} in the outage), {} junk datagrams, {} send errors",
        report.frames_sent,
        report.frames_dropped,
        report.frames_in_outage,
        report.junk_sent,
        report.send_errors
    );
    Ok(())
}

/// The longest stream (`--duration-s`, s: a day).
const MAX_STREAM_DURATION_S: f64 = 86_400.0;

/// Refuses out-of-range numeric flags (naming the flag and its range) before any plan is
/// built.
fn check_flags(args: &Args) -> anyhow::Result<()> {
    let within = |flag: &str, v: f64, lo: f64, hi: f64| -> anyhow::Result<()> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            anyhow::bail!("{flag}: must be in [{lo}, {hi}], got {v}")
        }
    };
    if let Some(d) = args.duration_s
        && !(d.is_finite() && d > 0.0 && d <= MAX_STREAM_DURATION_S)
    {
        anyhow::bail!("--duration-s: must be in (0, {MAX_STREAM_DURATION_S}], got {d}");
    }
    within("--drop-prob", args.drop_prob, 0.0, 1.0)?;
    within("--delay-s", args.delay_s, 0.0, 10.0)?;
    within("--jitter-s", args.jitter_s, 0.0, 10.0)?;
    within("--junk-rate-hz", args.junk_rate_hz, 0.0, 10_000.0)?;
    if let Some(t) = args.outage_start_s {
        within("--outage-start-s", t, 0.0, MAX_STREAM_DURATION_S)?;
    }
    within(
        "--outage-duration-s",
        args.outage_duration_s,
        0.0,
        MAX_STREAM_DURATION_S,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser as _;

    #[derive(clap::Parser)]
    struct Wrap {
        #[command(flatten)]
        args: Args,
    }

    fn check(extra: &[&str]) -> anyhow::Result<()> {
        let mut argv = vec!["stream", "--test", "test1", "--to", "127.0.0.1:9"];
        argv.extend_from_slice(extra);
        check_flags(&Wrap::try_parse_from(argv).expect("parses").args)
    }

    #[test]
    fn write_calib_needs_force_to_overwrite_and_is_not_an_input() {
        let dir =
            std::env::temp_dir().join(format!("handover-stream-calib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("calib.toml");
        let _ = std::fs::remove_file(&out);
        let args = |extra: &[&str]| {
            let mut argv = vec!["stream", "--test", "test1", "--write-calib"];
            argv.push(out.to_str().unwrap());
            argv.extend_from_slice(extra);
            Wrap::try_parse_from(argv).expect("parses").args
        };
        run(args(&[])).expect("first write");
        assert!(
            std::fs::read_to_string(&out)
                .unwrap()
                .contains("world_from_sensor")
        );
        let e = run(args(&[])).unwrap_err().to_string();
        assert!(e.contains("force") || e.contains("exists"), "{e}");
        run(args(&["--force"])).expect("overwrite with --force");
        // The output may not be an input.
        let e = format!(
            "{:#}",
            run(args(&["--force", "--scenario", out.to_str().unwrap()])).unwrap_err()
        );
        assert!(e.contains("--scenario"), "{e}");
        // Nor the views' own calibration (read from --views DIR).
        let views = dir.join("views");
        std::fs::create_dir_all(&views).unwrap();
        std::fs::copy(&out, views.join("sensors.toml")).unwrap();
        let argv = [
            "stream",
            "--views",
            views.to_str().unwrap(),
            "--force",
            "--write-calib",
        ];
        let mut argv: Vec<&str> = argv.to_vec();
        let inside = views.join("sensors.toml");
        argv.push(inside.to_str().unwrap());
        let e = format!(
            "{:#}",
            run(Wrap::try_parse_from(argv).expect("parses").args).unwrap_err()
        );
        assert!(e.contains("--views"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn out_of_range_flags_are_refused_by_name() {
        assert!(check(&[]).is_ok());
        for (flag, v) in [
            ("--duration-s", "1e9"),
            ("--duration-s", "inf"),
            ("--drop-prob", "1.5"),
            ("--delay-s", "11"),
            ("--jitter-s", "NaN"),
            ("--junk-rate-hz", "1e12"),
        ] {
            let e = check(&[flag, v]).unwrap_err().to_string();
            assert!(e.starts_with(flag), "{flag} {v}: {e}");
        }
    }
}
