//! `handover reaches FILE [--arm right|left|both] [--format F] [--json]`: the outgoing
//! reaches of a recording, numbered as a scenario test's `reach_index` counts them.
//!
//! The recording is read and cleaned as `handover run` reads a test's recording
//! (`ValidationConfig::cleaning`), its movements segmented from the hand (or wrist) speed
//! (`handover_perception::segment_reaches`) and their outgoing parts kept
//! (`handover_sim::outgoing_reaches`). Times are seconds from the first frame of the cleaned
//! recording; the displacement is the straight-line distance of the hand point from onset
//! to end, the forward distance its component along the person's facing direction.

use anyhow::Context as _;
use handover_core::Side;
use handover_perception as hp;

/// Arguments of `handover reaches`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The recording: a file (KinectReader CSV, skeleton-track CSV or Azure Kinect JSON) or
    /// `embedded:NAME` as in a scenario (`embedded:mocap_handover_kth/giver.csv`).
    file: String,
    /// The file's format; default: chosen by content (a `.json` file is Azure Kinect JSON, a
    /// first line starting with `#` or `t_s` a skeleton-track CSV, else KinectReader CSV).
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Which arm's reaches.
    #[arg(long, value_enum, default_value = "both")]
    arm: Arm,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// A recording format, as a scenario's `tests[].human.format` names it.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
enum Format {
    KinectReaderCsv,
    SkeletonTrackCsv,
    AzureKinectJson,
}

impl From<Format> for hp::RecordingFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::KinectReaderCsv => Self::KinectReaderCsv,
            Format::SkeletonTrackCsv => Self::SkeletonTrackCsv,
            Format::AzureKinectJson => Self::AzureKinectJson,
        }
    }
}

/// The arm(s) to list.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Arm {
    Right,
    Left,
    Both,
}

/// One row of the listing (one element of `reaches` in the JSON).
#[derive(Debug, serde::Serialize)]
struct Row {
    /// `right` or `left`: the person's own side.
    arm: Side,
    /// The test's `reach_index` that picks this reach.
    reach_index: usize,
    /// Onset (s from the first frame).
    onset_s: f64,
    /// End of the outgoing part: the hand point farthest forward (s from the first frame).
    end_s: f64,
    /// T = end − onset (s).
    duration_s: f64,
    /// |hand(end) − hand(onset)| (m).
    displacement_m: f64,
    /// Forward component of that displacement (m).
    forward_m: f64,
    /// The joint whose speed was used (`HandRight`, or the wrist, `WristRight`, when the recording has no usable hand).
    joint: &'static str,
    /// Peak smoothed speed of the movement (m/s).
    peak_speed_m_s: f64,
}

/// One arm's count (an element of `arms` in the JSON).
#[derive(Debug, serde::Serialize)]
struct ArmSummary {
    arm: Side,
    /// Movements segmented (outgoing, back and out-and-back).
    movements: usize,
    /// Outgoing reaches (the rows of this arm).
    outgoing: usize,
    /// Why the arm has no reaches (no usable hand or wrist, no torso), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

/// The JSON output.
#[derive(Debug, serde::Serialize)]
struct Listing {
    file: String,
    format: hp::RecordingFormat,
    frames: usize,
    /// Time from the first to the last frame (s).
    duration_s: f64,
    arms: Vec<ArmSummary>,
    reaches: Vec<Row>,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let (text, path) = match args.file.strip_prefix(handover_sim::EMBEDDED_PREFIX) {
        Some(name) => {
            let text = handover_sim::embedded_recording(name).with_context(|| {
                format!(
                    "{}: no embedded recording of that name; the embedded ones are {}",
                    args.file,
                    handover_sim::EMBEDDED_RECORDINGS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            (text.to_owned(), std::path::PathBuf::from(name))
        }
        None => {
            let path = std::path::PathBuf::from(&args.file);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read recording {}", args.file))?;
            (text, path)
        }
    };
    let format = args
        .format
        .map(hp::RecordingFormat::from)
        .unwrap_or_else(|| hp::RecordingFormat::detect(&path, &text));
    let (track, _report) = format
        .parse(&text, &args.file, &hp::ValidationConfig::cleaning())
        .with_context(|| format!("reading recording {}", args.file))?;
    let (Some(first), Some(last)) = (track.frames.first(), track.frames.last()) else {
        anyhow::bail!("recording {}: no frames", args.file);
    };
    let t0 = first.time;
    let secs = |t: handover_core::TimeNs| (t.0 - t0.0) as f64 * 1e-9;
    let sides: &[Side] = match args.arm {
        Arm::Right => &[Side::Right],
        Arm::Left => &[Side::Left],
        Arm::Both => &[Side::Right, Side::Left],
    };
    let mut arms = Vec::new();
    let mut rows = Vec::new();
    for &side in sides {
        match handover_sim::outgoing_reaches(&track, side) {
            Ok((movements, outgoing)) => {
                arms.push(ArmSummary {
                    arm: side,
                    movements: movements.len(),
                    outgoing: outgoing.len(),
                    error: None,
                });
                rows.extend(outgoing.iter().enumerate().map(|(i, o)| Row {
                    arm: side,
                    reach_index: i,
                    onset_s: secs(o.onset),
                    end_s: secs(o.end),
                    duration_s: o.duration_s(),
                    displacement_m: o.displacement_m,
                    forward_m: o.forward_m,
                    joint: o.movement.joint.name(),
                    peak_speed_m_s: o.movement.peak_speed_m_s,
                }));
            }
            Err(e) => {
                tracing::warn!("recording {}: {side:?} arm: {e}", args.file);
                arms.push(ArmSummary {
                    arm: side,
                    movements: 0,
                    outgoing: 0,
                    error: Some(e.to_string()),
                });
            }
        }
    }
    if arms.iter().all(|a| a.error.is_some()) {
        let why: Vec<String> = arms
            .iter()
            .map(|a| format!("{:?} arm: {}", a.arm, a.error.as_deref().unwrap_or("")))
            .collect();
        anyhow::bail!("recording {}: no reaches ({})", args.file, why.join("; "));
    }
    let listing = Listing {
        file: args.file.clone(),
        format,
        frames: track.frames.len(),
        duration_s: secs(last.time),
        arms,
        reaches: rows,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&listing)?);
    } else {
        print_table(&listing);
    }
    Ok(())
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Right => "right",
        Side::Left => "left",
    }
}

fn print_table(l: &Listing) {
    println!(
        "{} ({}): {} frames, {:.2} s; times in s from the first frame",
        l.file,
        serde_json::to_value(l.format)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default(),
        l.frames,
        l.duration_s
    );
    println!(
        "{:<6} {:>11} {:>9} {:>8} {:>7} {:>16} {:>11} {:>14}  joint",
        "arm",
        "reach_index",
        "onset_s",
        "end_s",
        "T_s",
        "displacement_m",
        "forward_m",
        "peak_speed_m_s"
    );
    for r in &l.reaches {
        println!(
            "{:<6} {:>11} {:>9.2} {:>8.2} {:>7.2} {:>16.3} {:>11.3} {:>14.2}  {}",
            side_name(r.arm),
            r.reach_index,
            r.onset_s,
            r.end_s,
            r.duration_s,
            r.displacement_m,
            r.forward_m,
            r.peak_speed_m_s,
            r.joint
        );
    }
    for a in &l.arms {
        match &a.error {
            None => println!(
                "{}: {} outgoing of {} movements",
                side_name(a.arm),
                a.outgoing,
                a.movements
            ),
            Some(e) => println!("{}: no reaches ({e})", side_name(a.arm)),
        }
    }
}
