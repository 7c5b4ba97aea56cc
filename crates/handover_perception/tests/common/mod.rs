//! What the perception tests share: the embedded recordings and how to read them.
#![allow(dead_code)] // Each test file uses its own part.

use std::path::PathBuf;

use handover_perception::{
    FusionConfig, SensorLayout, TwinRun, read_kinect_reader_csv, read_skeleton_track_csv, run_twin,
};

pub fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings")
        .join(p)
}

pub const RECORDINGS: [&str; 11] = [
    "kinect_v2_kinectreader/Ges01_wavehand.csv",
    "kinect_v2_kinectreader/Ges02_balancinghands.csv",
    "kinect_v2_kinectreader/Ges04_comehere.csv",
    "kinect_v2_kinectreader/Ges05_demopoint.csv",
    "kinect_v2_kinectreader/Ges06_chickenwing.csv",
    "kinect_v2_kinectreader/KinectReader_Data_joints.csv",
    "rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv",
    "rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv",
    "rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv",
    "mocap_handover_kth/giver.csv",
    "mocap_handover_kth/taker.csv",
];

pub fn read(f: &str) -> handover_core::SkeletonTrack {
    if f.starts_with("kinect") {
        read_kinect_reader_csv(&data(f)).unwrap()
    } else {
        read_skeleton_track_csv(&data(f)).unwrap()
    }
}

/// The recording `f` placed in the workspace by `layout`'s person placement, seen by the two
/// virtual Kinects of `layout` and fused with the default configuration (seed `seed`).
pub fn twin(f: &str, layout: &SensorLayout, seed: u64) -> TwinRun {
    let track = read(f);
    let placed = layout
        .person
        .placement_for(&track)
        .unwrap()
        .apply(&track)
        .unwrap();
    run_twin(&placed, layout, &[], &FusionConfig::default(), seed).unwrap()
}
