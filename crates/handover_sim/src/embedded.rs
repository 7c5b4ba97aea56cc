//! Recordings that travel inside the program, so that `handover run` works from any
//! directory of a fresh install. They are the unchanged files of `data/recordings/`
//! (licenses beside them there: MIT for Microsoft's KinectReader data, BSD-3-Clause for
//! IIT's reaching data, MIT for KTH's hand-over data).

/// `(name, text)` of every embedded recording; the name is the path under
/// `data/recordings/`.
pub const EMBEDDED_RECORDINGS: &[(&str, &str)] = &[
    (
        "rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv",
        include_str!(
            "../../../data/recordings/rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv"
        ),
    ),
    (
        "rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv",
        include_str!(
            "../../../data/recordings/rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv"
        ),
    ),
    (
        "rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv",
        include_str!(
            "../../../data/recordings/rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv"
        ),
    ),
    (
        "mocap_handover_kth/giver.csv",
        include_str!("../../../data/recordings/mocap_handover_kth/giver.csv"),
    ),
    (
        "kinect_v2_kinectreader/KinectReader_Data_joints.csv",
        include_str!(
            "../../../data/recordings/kinect_v2_kinectreader/KinectReader_Data_joints.csv"
        ),
    ),
    (
        "kinect_v2_kinectreader/Ges05_demopoint.csv",
        include_str!("../../../data/recordings/kinect_v2_kinectreader/Ges05_demopoint.csv"),
    ),
];

/// The prefix that names an embedded recording in a scenario.
pub const EMBEDDED_PREFIX: &str = "embedded:";

/// The text of embedded recording `name` (without the prefix).
pub fn embedded_recording(name: &str) -> Option<&'static str> {
    EMBEDDED_RECORDINGS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}
