//! Seeded mutational fuzzing of this crate's readers (issue #13): the KinectReader CSV, the
//! skeleton-track CSV, the Azure Kinect JSON, the sensor layout, the sensor-pose file and the
//! placement TOML, over the repository's real files as seeds (`handover_core::fuzz`).
//! No mutant may panic, take more than 10 s, or allocate more than 256 MiB.

use std::path::{Path, PathBuf};
use std::time::Duration;

use handover_core::fuzz::{FuzzLimits, MemoryLimit, fuzz};
use handover_perception::*;

#[global_allocator]
static ALLOC: cap::Cap<std::alloc::System> = cap::Cap::new(std::alloc::System, usize::MAX);

fn limits() -> FuzzLimits {
    FuzzLimits {
        deadline: Duration::from_secs(10),
        memory: Some(MemoryLimit {
            allocated: || ALLOC.allocated(),
            set_limit: |n| {
                let _ = ALLOC.set_limit(n);
            },
            max_parse_bytes: 256 << 20,
        }),
    }
}

fn data(dir: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings")
        .join(dir)
}

/// The first `lines` lines of each file of `dir` ending in `.csv` that `keep` accepts.
fn seeds_of(dir: &str, lines: usize, keep: impl Fn(&str) -> bool) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(data(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .filter(|p| keep(&p.file_name().unwrap().to_string_lossy()))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let head: Vec<&str> = text.lines().take(lines).collect();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                format!("{}\n", head.join("\n")).into_bytes(),
            )
        })
        .collect();
    v.sort();
    v
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn azure_seed() -> Vec<u8> {
    // No Azure Kinect file ships with the repository: a two-frame file in the offline
    // processor's layout, as `tests/readers.rs` builds it.
    let joints: Vec<String> = (0..32)
        .map(|k| format!("[{}.5, -10.0, 2000.0]", k * 7))
        .collect();
    let body = format!("[{}]", joints.join(", "));
    format!(
        r#"{{"k4abt_sdk_version": "1.1.0", "source_file": "x.mkv", "joint_names": [], "bone_list": [],
"frames": [
  {{"timestamp_usec": 33000, "frame_id": 0, "num_bodies": 1, "bodies": [
     {{"body_id": 3, "joint_positions": {body}, "joint_orientations": []}}]}},
  {{"timestamp_usec": 66000, "frame_id": 1, "num_bodies": 0, "bodies": []}}
]}}
"#
    )
    .into_bytes()
}

#[test]
fn readers_survive_mutants() {
    let lim = limits();
    let mut total = 0;
    let kinect = seeds_of("kinect_v2_kinectreader", 12, |_| true);
    let r = fuzz("kinect_reader_csv", &kinect, 1500, 1, lim, |b| {
        let t = text(b);
        let strict = parse_kinect_reader_csv(&t, "m.csv", &ValidationConfig::default());
        let _ = parse_kinect_reader_csv(&t, "m.csv", &ValidationConfig::cleaning());
        strict.map(|_| ()).map_err(|e| e.to_string())
    });
    total += r.mutants;
    eprintln!("kinect_reader_csv: {r:?}");
    let mut tracks = seeds_of("rgbd_reaching_iit", 16, |_| true);
    tracks.extend(seeds_of("mocap_handover_kth", 12, |n| n != "baton.csv"));
    let r = fuzz("skeleton_track_csv", &tracks, 1500, 2, lim, |b| {
        let t = text(b);
        let _ = parse_skeleton_track_csv(&t, "m.csv", &ValidationConfig::cleaning());
        let track = parse_skeleton_track_csv(&t, "m.csv", &ValidationConfig::default())
            .map_err(|e| e.to_string())?;
        // What a command does next with an accepted track: resample it at 30 Hz.
        resample(&track.0, KINECT_RATE_HZ)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    total += r.mutants;
    eprintln!("skeleton_track_csv: {r:?}");
    let r = fuzz(
        "azure_kinect_json",
        &[("azure.json".into(), azure_seed())],
        800,
        3,
        lim,
        |b| {
            parse_azure_kinect_json(&text(b), "m.json", BodySelection::First)
                .map(|_| ())
                .map_err(|e| e.to_string())
        },
    );
    total += r.mutants;
    eprintln!("azure_kinect_json: {r:?}");
    let layout = SensorLayout::default();
    let mut poses = SensorPoses::default();
    poses.insert("sensor_a", &layout.sensor_a.world_from_sensor().unwrap());
    poses.insert("sensor_b", &layout.sensor_b.world_from_sensor().unwrap());
    let tomls = vec![
        (
            "sensor_layout".to_owned(),
            default_layout_toml().as_bytes().to_vec(),
        ),
        (
            "placement".to_owned(),
            default_placement_toml().as_bytes().to_vec(),
        ),
        (
            "sensors.toml".to_owned(),
            poses.to_toml_string().into_bytes(),
        ),
    ];
    let r = fuzz("layout_placement_poses_toml", &tomls, 1200, 4, lim, |b| {
        let t = text(b);
        // Every mutant goes through all three readers (each refuses the others' shapes).
        let l = SensorLayout::from_toml_str(&t).and_then(|l| l.sensors().map(|_| ()));
        let p = Placement::from_toml_str(&t).map(|_| ());
        let s = SensorPoses::from_toml_str(&t).map(|_| ());
        l.or(p).or(s).map_err(|e| e.to_string())
    });
    total += r.mutants;
    eprintln!("layout_placement_poses_toml: {r:?}");
    assert_eq!(total, 5000);
}
