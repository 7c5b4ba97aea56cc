//! Readers and writers of skeleton recordings.
//!
//! | format | reader | writer | frame of the coordinates |
//! |---|---|---|---|
//! | Kinect v2 KinectReader CSV (`data/README.md` format 1) | [`read_kinect_reader_csv`] | [`write_kinect_reader_csv`] | Kinect v2 camera space: x to the sensor's left, y up, z away; m |
//! | skeleton-track CSV (format 2) | [`read_skeleton_track_csv`] | [`write_skeleton_track_csv`] | the recording's own (the `# frame:` line) |
//! | Azure Kinect body-tracking JSON (offline-processor output) | [`read_azure_kinect_json`] | — | Azure depth camera: x right, y down, z forward; mm in the file, m here |
//!
//! Every reader names the file, the 1-based line and the reason on error, never panics and
//! never skips a bad row silently: non-finite values and non-increasing timestamps are
//! handled by a [`ValidationConfig`] (default: error), and the `*_with` variants return the
//! [`ValidationReport`] with the counts.
//!
//! Bounds (`handover_core::input_limits`): a finite coordinate beyond ±100 m, a timestamp
//! beyond ±30 days or a recording spanning more than 1 day is refused with the line, so that
//! no later stage (resampling) allocates without bound.
//!
//! Time: KinectReader ticks are 100 ns (`t_ns = 100 × ticks`); the skeleton-track CSV holds
//! seconds (`t_ns = round(1e9 × t_s)`); Azure JSON holds microseconds.

use std::fmt::Write as _;
use std::path::Path;

use handover_core::input_limits::{self, MAX_ABS_COORDINATE_M, MAX_TRACK_SPAN_S};
use handover_core::{BodyJoint, Point3, Skeleton, SkeletonTrack, TimeNs, TrackingState};

use crate::error::{PerceptionError, Result};
use crate::validate::{ValidationConfig, ValidationReport, validate_frames};

/// Number of fields of a KinectReader line: the tick count and 25 × (x, y, z, state).
pub const KINECT_READER_FIELDS: usize = 1 + 4 * BodyJoint::COUNT;

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| PerceptionError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| PerceptionError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn parse_err(source: &str, line: usize, reason: String) -> PerceptionError {
    PerceptionError::Parse {
        path: source.into(),
        line,
        reason,
    }
}

fn parse_f64(source: &str, line: usize, what: &str, field: &str) -> Result<f64> {
    field
        .trim()
        .parse::<f64>()
        .map_err(|_| parse_err(source, line, format!("{what}: '{field}' is not a number")))
}

/// A coordinate read from a file: finite values must lie within
/// ±[`MAX_ABS_COORDINATE_M`] (non-finite ones are left to the [`ValidationConfig`]).
fn check_coordinate(source: &str, line: usize, what: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v.abs() > MAX_ABS_COORDINATE_M {
        return Err(parse_err(
            source,
            line,
            format!(
                "{what}: {} m is outside ±{MAX_ABS_COORDINATE_M} m (the largest coordinate accepted)",
                input_limits::show(v)
            ),
        ));
    }
    Ok(v)
}

/// A timestamp read from a file (s): finite and within ±[`input_limits::MAX_ABS_TIME_S`].
fn check_time(source: &str, line: usize, what: &str, t_s: f64) -> Result<()> {
    input_limits::check_time_s(what, t_s).map_err(|reason| parse_err(source, line, reason))
}

/// The recording spans at most [`MAX_TRACK_SPAN_S`] from its first to its last frame
/// (`lines[k]` is the file line of frame `k`, when known).
fn check_span(source: &str, frames: &[Skeleton], lines: Option<&[usize]>) -> Result<()> {
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        return Ok(());
    };
    let span_s = (last.time.0 as f64 - first.time.0 as f64) * 1e-9;
    if span_s.abs() > MAX_TRACK_SPAN_S {
        let line = lines
            .and_then(|l| l.last().copied())
            .unwrap_or(frames.len());
        return Err(parse_err(
            source,
            line,
            format!(
                "the recording spans {} s from its first frame to this one, more than {MAX_TRACK_SPAN_S} s (1 day, the longest recording accepted)",
                input_limits::show(span_s)
            ),
        ));
    }
    Ok(())
}

fn parse_state(source: &str, line: usize, what: &str, field: &str) -> Result<TrackingState> {
    let f = field.trim();
    let code: Option<u8> = f.parse::<u8>().ok().or_else(|| {
        f.parse::<f64>()
            .ok()
            .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v <= 2.0)
            .map(|v| v as u8)
    });
    code.and_then(TrackingState::from_code).ok_or_else(|| {
        parse_err(
            source,
            line,
            format!("{what}: '{field}' is not a tracking state (0, 1 or 2)"),
        )
    })
}

// ---------------------------------------------------------------------------------------
// Format 1: KinectReader CSV.

/// Parses KinectReader CSV text (format 1): no header, one frame per line,
/// `ticks, 25 × (x, y, z, state),` with a trailing comma (optional here).
///
/// `source` names the text in errors. The track name is `source`.
///
/// # Errors
/// [`PerceptionError::Parse`] for a wrong field count (a truncated line), text in a number
/// field or a state outside 0..=2; [`PerceptionError::Empty`] for no frame;
/// [`PerceptionError::Invalid`] for what `config` rejects.
pub fn parse_kinect_reader_csv(
    text: &str,
    source: &str,
    config: &ValidationConfig,
) -> Result<(SkeletonTrack, ValidationReport)> {
    let mut frames = Vec::new();
    let mut lines = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let raw = raw.trim_end_matches('\r');
        if raw.trim().is_empty() {
            continue;
        }
        let mut fields: Vec<&str> = raw.split(',').collect();
        // The trailing comma of KinectReader lines leaves one empty last field.
        if fields.len() > 1 && fields.last().is_some_and(|f| f.trim().is_empty()) {
            fields.pop();
        }
        if fields.len() != KINECT_READER_FIELDS {
            return Err(parse_err(
                source,
                line,
                format!(
                    "expected {KINECT_READER_FIELDS} fields (ticks + 25 joints × x,y,z,state), found {}",
                    fields.len()
                ),
            ));
        }
        let ticks: i64 = fields[0].trim().parse().map_err(|_| {
            parse_err(
                source,
                line,
                format!("timestamp: '{}' is not an integer tick count", fields[0]),
            )
        })?;
        check_time(
            source,
            line,
            &format!("timestamp {ticks} ticks of 100 ns"),
            ticks as f64 * 1e-7,
        )?;
        let time_ns = ticks.checked_mul(100).ok_or_else(|| {
            parse_err(
                source,
                line,
                format!("timestamp {ticks} overflows nanoseconds"),
            )
        })?;
        let mut s = Skeleton::empty(TimeNs(time_ns));
        for j in BodyJoint::ALL {
            let b = 1 + 4 * j.index();
            let coord = |axis: &str, field: &str| {
                let what = format!("{} {axis}", j.name());
                check_coordinate(source, line, &what, parse_f64(source, line, &what, field)?)
            };
            let x = coord("x", fields[b])?;
            let y = coord("y", fields[b + 1])?;
            let z = coord("z", fields[b + 2])?;
            let st = parse_state(source, line, &format!("{} state", j.name()), fields[b + 3])?;
            s.set(j, Point3::new(x, y, z), st);
        }
        frames.push(s);
        lines.push(line);
    }
    if frames.is_empty() {
        return Err(PerceptionError::Empty {
            path: source.into(),
        });
    }
    check_span(source, &frames, Some(&lines))?;
    let (frames, report) = validate_frames(source, frames, Some(&lines), config)?;
    Ok((
        SkeletonTrack {
            name: source.to_string(),
            metadata: vec![
                ("source".into(), "Kinect v2 KinectReader CSV".into()),
                (
                    "frame".into(),
                    "Kinect v2 camera space: x to the sensor's left, y up, z away from the sensor; metres".into(),
                ),
            ],
            frames,
        },
        report,
    ))
}

/// Formats `track` as KinectReader CSV: ticks = `round(t_ns / 100)`, all 25 joints with
/// their states, trailing comma. Positions use Rust's shortest round-trip formatting, so
/// reading the text back gives the same positions exactly (and times to 100 ns).
pub fn format_kinect_reader_csv(track: &SkeletonTrack) -> String {
    let mut out = String::with_capacity(track.frames.len() * 1200);
    for f in &track.frames {
        let ticks = (f.time.0 as f64 / 100.0).round() as i64;
        let _ = write!(out, "{ticks}");
        for j in BodyJoint::ALL {
            let p = f.position(j);
            let _ = write!(out, ",{},{},{},{}", p.x, p.y, p.z, f.state(j).code());
        }
        out.push_str(",\n");
    }
    out
}

/// Writes `track` as KinectReader CSV (see [`format_kinect_reader_csv`]).
///
/// # Errors
/// [`PerceptionError::Io`].
pub fn write_kinect_reader_csv(path: &Path, track: &SkeletonTrack) -> Result<()> {
    write_text(path, &format_kinect_reader_csv(track))
}

// ---------------------------------------------------------------------------------------
// Format 2: skeleton-track CSV.

/// Parses skeleton-track CSV text (format 2): `# key: value` metadata lines, a header
/// `t_s,<Joint>_x,<Joint>_y,<Joint>_z,<Joint>_state,…`, one row per frame. Joints without
/// columns are [`TrackingState::NotTracked`] at the origin.
///
/// # Errors
/// [`PerceptionError::Parse`] for a missing or malformed header (unknown joint, columns not
/// in x,y,z,state groups, a joint twice), a row with the wrong number of fields, or text in
/// a number field; [`PerceptionError::Empty`] if there is no data row;
/// [`PerceptionError::Invalid`] for what `config` rejects.
pub fn parse_skeleton_track_csv(
    text: &str,
    source: &str,
    config: &ValidationConfig,
) -> Result<(SkeletonTrack, ValidationReport)> {
    let mut metadata = Vec::new();
    let mut columns: Option<Vec<BodyJoint>> = None;
    let mut frames = Vec::new();
    let mut lines = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let raw = raw.trim_end_matches('\r');
        if raw.trim().is_empty() {
            continue;
        }
        if let Some(meta) = raw.strip_prefix('#') {
            let meta = meta.trim();
            match meta.split_once(':') {
                Some((key, value)) => {
                    metadata.push((key.trim().to_string(), value.trim().to_string()))
                }
                None => metadata.push(("comment".to_string(), meta.to_string())),
            }
            continue;
        }
        let fields: Vec<&str> = raw.split(',').map(str::trim).collect();
        let Some(joints) = &columns else {
            columns = Some(parse_header(source, line, &fields)?);
            continue;
        };
        let expected = 1 + 4 * joints.len();
        if fields.len() != expected {
            return Err(parse_err(
                source,
                line,
                format!(
                    "expected {expected} fields (t_s + {} joints × x,y,z,state), found {}",
                    joints.len(),
                    fields.len()
                ),
            ));
        }
        let t_s = parse_f64(source, line, "t_s", fields[0])?;
        if !t_s.is_finite() {
            return Err(parse_err(
                source,
                line,
                format!("t_s: '{}' is not a finite time", fields[0]),
            ));
        }
        check_time(source, line, "t_s", t_s)?;
        let mut s = Skeleton::empty(TimeNs::from_secs_f64(t_s));
        for (c, j) in joints.iter().enumerate() {
            let b = 1 + 4 * c;
            let coord = |axis: &str, field: &str| {
                let what = format!("{}_{axis}", j.name());
                check_coordinate(source, line, &what, parse_f64(source, line, &what, field)?)
            };
            let x = coord("x", fields[b])?;
            let y = coord("y", fields[b + 1])?;
            let z = coord("z", fields[b + 2])?;
            let st = parse_state(source, line, &format!("{}_state", j.name()), fields[b + 3])?;
            s.set(*j, Point3::new(x, y, z), st);
        }
        frames.push(s);
        lines.push(line);
    }
    if frames.is_empty() {
        return Err(PerceptionError::Empty {
            path: source.into(),
        });
    }
    check_span(source, &frames, Some(&lines))?;
    let (frames, report) = validate_frames(source, frames, Some(&lines), config)?;
    Ok((
        SkeletonTrack {
            name: source.to_string(),
            metadata,
            frames,
        },
        report,
    ))
}

fn parse_header(source: &str, line: usize, fields: &[&str]) -> Result<Vec<BodyJoint>> {
    if fields.first().copied() != Some("t_s") {
        return Err(parse_err(
            source,
            line,
            format!(
                "header must start with 't_s', found '{}'",
                fields.first().copied().unwrap_or("")
            ),
        ));
    }
    let rest = &fields[1..];
    if !rest.len().is_multiple_of(4) {
        return Err(parse_err(
            source,
            line,
            format!(
                "header has {} joint columns, not a multiple of 4 (x,y,z,state)",
                rest.len()
            ),
        ));
    }
    let mut joints: Vec<BodyJoint> = Vec::with_capacity(rest.len() / 4);
    for group in rest.chunks(4) {
        let name = group[0].strip_suffix("_x").ok_or_else(|| {
            parse_err(
                source,
                line,
                format!("header column '{}' should be <Joint>_x", group[0]),
            )
        })?;
        let joint = BodyJoint::from_name(name).ok_or_else(|| {
            parse_err(
                source,
                line,
                format!(
                    "header column '{}': '{name}' is not a Kinect v2 joint",
                    group[0]
                ),
            )
        })?;
        for (col, suffix) in group[1..].iter().zip(["_y", "_z", "_state"]) {
            if *col != format!("{name}{suffix}") {
                return Err(parse_err(
                    source,
                    line,
                    format!("header column '{col}' should be '{name}{suffix}'"),
                ));
            }
        }
        if joints.contains(&joint) {
            return Err(parse_err(
                source,
                line,
                format!("joint {name} appears twice in the header"),
            ));
        }
        joints.push(joint);
    }
    Ok(joints)
}

/// Formats `track` as skeleton-track CSV: its metadata as `# key: value` lines, a header
/// with the joints that are usable in at least one frame (in SDK order), and one row per
/// frame with `t_s = t_ns / 1e9` (the track's own clock). Numbers use shortest round-trip
/// formatting, so reading back gives identical positions and times (to the nanosecond for
/// times below 2⁵³ ns ≈ 104 days).
pub fn format_skeleton_track_csv(track: &SkeletonTrack) -> String {
    let present: Vec<BodyJoint> = BodyJoint::ALL
        .into_iter()
        .filter(|j| track.frames.iter().any(|f| f.state(*j).is_usable()))
        .collect();
    let mut out = String::with_capacity(256 + track.frames.len() * (16 + present.len() * 64));
    for (k, v) in &track.metadata {
        let _ = writeln!(out, "# {k}: {v}");
    }
    out.push_str("t_s");
    for j in &present {
        let n = j.name();
        let _ = write!(out, ",{n}_x,{n}_y,{n}_z,{n}_state");
    }
    out.push('\n');
    for f in &track.frames {
        let _ = write!(out, "{}", f.time.as_secs_f64());
        for j in &present {
            let p = f.position(*j);
            let _ = write!(out, ",{},{},{},{}", p.x, p.y, p.z, f.state(*j).code());
        }
        out.push('\n');
    }
    out
}

/// Writes `track` as skeleton-track CSV (see [`format_skeleton_track_csv`]).
///
/// # Errors
/// [`PerceptionError::Io`].
pub fn write_skeleton_track_csv(path: &Path, track: &SkeletonTrack) -> Result<()> {
    write_text(path, &format_skeleton_track_csv(track))
}

// ---------------------------------------------------------------------------------------
// Any format.

/// A recording file format: which parser reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordingFormat {
    /// Kinect v2 KinectReader CSV (format 1): [`parse_kinect_reader_csv`].
    KinectReaderCsv,
    /// Skeleton-track CSV (format 2): [`parse_skeleton_track_csv`].
    SkeletonTrackCsv,
    /// Azure Kinect body-tracking JSON, first body: [`parse_azure_kinect_json`].
    AzureKinectJson,
}

impl RecordingFormat {
    /// The format of `path` with text `text`, chosen by content: a `.json` file is Azure
    /// Kinect JSON; text whose first non-empty line starts with `#` or `t_s` is a
    /// skeleton-track CSV; anything else is KinectReader CSV.
    pub fn detect(path: &Path, text: &str) -> Self {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            return Self::AzureKinectJson;
        }
        let first = text
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty())
            .unwrap_or("");
        if first.starts_with('#') || first.starts_with("t_s") {
            Self::SkeletonTrackCsv
        } else {
            Self::KinectReaderCsv
        }
    }

    /// Parses `text` in this format under `config` (`source` names it in errors); Azure JSON
    /// takes the first body and has nothing to clean, so its report is empty.
    ///
    /// # Errors
    /// As the format's parser.
    pub fn parse(
        self,
        text: &str,
        source: &str,
        config: &ValidationConfig,
    ) -> Result<(SkeletonTrack, ValidationReport)> {
        match self {
            Self::KinectReaderCsv => parse_kinect_reader_csv(text, source, config),
            Self::SkeletonTrackCsv => parse_skeleton_track_csv(text, source, config),
            Self::AzureKinectJson => parse_azure_kinect_json(text, source, BodySelection::First)
                .map(|t| (t, ValidationReport::default())),
        }
    }
}

/// Reads a recording file in `format` (or the format [`RecordingFormat::detect`] finds, for
/// `None`) under `config`, returning the validation report. The track is named after the
/// file's stem.
///
/// # Errors
/// As the format's parser, plus [`PerceptionError::Io`].
pub fn read_recording(
    path: &Path,
    format: Option<RecordingFormat>,
    config: &ValidationConfig,
) -> Result<(SkeletonTrack, ValidationReport)> {
    let text = read_text(path)?;
    let format = format.unwrap_or_else(|| RecordingFormat::detect(path, &text));
    let (mut track, report) = format.parse(&text, &path.display().to_string(), config)?;
    track.name = stem(path);
    Ok((track, report))
}

/// Reads a recording in any supported format, chosen by content
/// ([`RecordingFormat::detect`]), with the default [`ValidationConfig`].
///
/// # Errors
/// As the format's reader.
pub fn read_track(path: &Path) -> Result<SkeletonTrack> {
    Ok(read_recording(path, None, &ValidationConfig::default())?.0)
}

/// Reads a KinectReader CSV file with the default [`ValidationConfig`] (errors on NaN and
/// non-increasing times).
///
/// # Errors
/// I/O, parse and validation errors, each naming the file and line.
pub fn read_kinect_reader_csv(path: &Path) -> Result<SkeletonTrack> {
    let format = Some(RecordingFormat::KinectReaderCsv);
    Ok(read_recording(path, format, &ValidationConfig::default())?.0)
}

/// Reads a skeleton-track CSV file with the default [`ValidationConfig`].
///
/// # Errors
/// As [`parse_skeleton_track_csv`], plus [`PerceptionError::Io`].
pub fn read_skeleton_track_csv(path: &Path) -> Result<SkeletonTrack> {
    let format = Some(RecordingFormat::SkeletonTrackCsv);
    Ok(read_recording(path, format, &ValidationConfig::default())?.0)
}

// ---------------------------------------------------------------------------------------
// Azure Kinect body-tracking JSON.

/// Which body of a multi-person Azure Kinect recording to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BodySelection {
    /// The first body listed in each frame.
    #[default]
    First,
    /// The body with this `body_id`.
    Id(u32),
}

/// Azure Kinect k4abt joint index for each Kinect v2 joint (Azure Kinect Body Tracking SDK
/// `k4abt_joint_id_t` order).
///
/// PELVIS → SpineBase, SPINE_NAVEL → SpineMid, SPINE_CHEST → SpineShoulder, NECK → Neck,
/// HEAD → Head; arms, hands, hand tips, thumbs, hips, knees, ankles and feet one to one.
/// The clavicles, nose, eyes and ears have no Kinect v2 counterpart and are dropped.
pub const AZURE_FROM_KINECT_V2: [usize; BodyJoint::COUNT] = [
    0,  // SpineBase <- PELVIS
    1,  // SpineMid <- SPINE_NAVEL
    3,  // Neck <- NECK
    26, // Head <- HEAD
    5,  // ShoulderLeft
    6,  // ElbowLeft
    7,  // WristLeft
    8,  // HandLeft
    12, // ShoulderRight
    13, // ElbowRight
    14, // WristRight
    15, // HandRight
    18, // HipLeft
    19, // KneeLeft
    20, // AnkleLeft
    21, // FootLeft
    22, // HipRight
    23, // KneeRight
    24, // AnkleRight
    25, // FootRight
    2,  // SpineShoulder <- SPINE_CHEST
    9,  // HandTipLeft
    10, // ThumbLeft
    16, // HandTipRight
    17, // ThumbRight
];

#[derive(serde::Deserialize)]
struct AzureFile {
    frames: Vec<AzureFrame>,
}

#[derive(serde::Deserialize)]
struct AzureFrame {
    timestamp_usec: i64,
    #[serde(default)]
    bodies: Vec<AzureBody>,
}

#[derive(serde::Deserialize)]
struct AzureBody {
    body_id: u32,
    joint_positions: Vec<[f64; 3]>,
}

/// Reads an Azure Kinect offline-processor JSON file (Microsoft Azure Kinect Body Tracking
/// SDK, offline processor sample output).
///
/// # Errors
/// As [`parse_azure_kinect_json`], plus [`PerceptionError::Io`].
pub fn read_azure_kinect_json(path: &Path, body: BodySelection) -> Result<SkeletonTrack> {
    let text = read_text(path)?;
    let mut track = parse_azure_kinect_json(&text, &path.display().to_string(), body)?;
    track.name = stem(path);
    Ok(track)
}

/// Parses Azure Kinect offline-processor JSON: `frames[{timestamp_usec, bodies[{body_id,
/// joint_positions[32][x,y,z] (mm)}]}]`. The 32 joints are mapped to the 25 Kinect v2
/// joints by [`AZURE_FROM_KINECT_V2`] and converted to metres. The sample does not export
/// confidence, so every mapped joint is [`TrackingState::Tracked`]. A frame without the
/// selected body gives a skeleton with every joint not tracked (nothing is made up, no
/// frame is dropped). The frame is the Azure depth camera's (x right, y down, z forward).
///
/// # Errors
/// [`PerceptionError::Parse`] (with the JSON line) for malformed JSON, a body with other
/// than 32 joints, or a non-finite coordinate; [`PerceptionError::Empty`] for no frame;
/// [`PerceptionError::Invalid`] for non-increasing timestamps.
pub fn parse_azure_kinect_json(
    text: &str,
    source: &str,
    body: BodySelection,
) -> Result<SkeletonTrack> {
    let file: AzureFile = serde_json::from_str(text)
        .map_err(|e| parse_err(source, e.line(), format!("Azure Kinect JSON: {e}")))?;
    if file.frames.is_empty() {
        return Err(PerceptionError::Empty {
            path: source.into(),
        });
    }
    let mut frames = Vec::with_capacity(file.frames.len());
    for (k, f) in file.frames.iter().enumerate() {
        check_time(
            source,
            0,
            &format!("frame {k}: timestamp_usec {}", f.timestamp_usec),
            f.timestamp_usec as f64 * 1e-6,
        )?;
        let time_ns = f.timestamp_usec.checked_mul(1000).ok_or_else(|| {
            parse_err(
                source,
                0,
                format!("frame {k}: timestamp_usec {} overflows", f.timestamp_usec),
            )
        })?;
        let mut s = Skeleton::empty(TimeNs(time_ns));
        let chosen = match body {
            BodySelection::First => f.bodies.first(),
            BodySelection::Id(id) => f.bodies.iter().find(|b| b.body_id == id),
        };
        if let Some(b) = chosen {
            if b.joint_positions.len() != 32 {
                return Err(parse_err(
                    source,
                    0,
                    format!(
                        "frame {k}: body {} has {} joints, expected 32",
                        b.body_id,
                        b.joint_positions.len()
                    ),
                ));
            }
            for j in BodyJoint::ALL {
                let [x, y, z] = b.joint_positions[AZURE_FROM_KINECT_V2[j.index()]];
                if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(parse_err(
                        source,
                        0,
                        format!("frame {k}: joint {} is not finite", j.name()),
                    ));
                }
                for v in [x, y, z] {
                    check_coordinate(
                        source,
                        0,
                        &format!("frame {k}: joint {}", j.name()),
                        v * 1e-3,
                    )?;
                }
                s.set(
                    j,
                    Point3::new(x * 1e-3, y * 1e-3, z * 1e-3),
                    TrackingState::Tracked,
                );
            }
        }
        frames.push(s);
    }
    check_span(source, &frames, None)?;
    let (frames, _) = validate_frames(source, frames, None, &ValidationConfig::default())?;
    Ok(SkeletonTrack {
        name: source.to_string(),
        metadata: vec![
            (
                "source".into(),
                "Azure Kinect body tracking JSON (offline_processor)".into(),
            ),
            (
                "frame".into(),
                "Azure Kinect depth camera: x right, y down, z forward; metres".into(),
            ),
        ],
        frames,
    })
}
