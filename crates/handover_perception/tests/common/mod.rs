//! What the perception tests share: the embedded recordings and how to read them.
#![allow(dead_code)] // Each test file uses its own part.

use std::path::PathBuf;

use handover_perception::{read_kinect_reader_csv, read_skeleton_track_csv};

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
