use std::path::PathBuf;
use handover_perception::*;

fn data(p: &str) -> PathBuf { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/recordings").join(p) }

#[test]
fn explore() {
    if true { for f in ["rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv","rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv","rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv"] {
        let t = read_skeleton_track_csv(&data(f)).unwrap();
        let r = segment_reaches(&t, &ReachConfig::default()).unwrap();
        println!("{f}: {} reaches", r.len());
        for x in &r { println!("  {:.2} {:.2}s peak {:.2} ext {:.2} net {:.2} {:?}", x.onset.as_secs_f64(), x.duration_s, x.peak_speed_m_s, x.extent_m, x.net_displacement_m, x.kind); }
    }}
    let layout = SensorLayout::default();
    let files = ["kinect_v2_kinectreader/Ges01_wavehand.csv","kinect_v2_kinectreader/Ges02_balancinghands.csv","kinect_v2_kinectreader/Ges04_comehere.csv","kinect_v2_kinectreader/Ges05_demopoint.csv","kinect_v2_kinectreader/Ges06_chickenwing.csv","kinect_v2_kinectreader/KinectReader_Data_joints.csv","rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv","rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv","rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv","mocap_handover_kth/giver.csv","mocap_handover_kth/taker.csv"];
    for f in files {
        let t = if f.starts_with("kinect") { read_kinect_reader_csv(&data(f)).unwrap() } else { read_skeleton_track_csv(&data(f)).unwrap() };
        let pl = layout.person.placement_for(&t).unwrap();
        let w = pl.apply(&t).unwrap();
        for (it, ns) in [(1usize, 1.0f64)] {
        let mut l2 = layout; l2.kinect.noise_scale = ns;
        let run = run_twin(&w, &l2, &[], &FusionConfig { iterations: it, ..Default::default() }, 7).unwrap();
        let e = run.evaluation;
        let res: f64 = run.fused.iter().map(|f| f.bone_residual_m).fold(0.0, f64::max);
        print!("it {it} ns {ns} maxres {res:.5} ");
        println!("{f}: A {:.4}/{:.4} ({}) B {:.4}/{:.4} ({}) F {:.4}/{:.4} ({}) spread {:.4} {:.4} {:.4} ({})", e.sensor_a.mean_m, e.sensor_a.p95_m, e.sensor_a.count, e.sensor_b.mean_m, e.sensor_b.p95_m, e.sensor_b.count, e.fused.mean_m, e.fused.p95_m, e.fused.count, e.bone_spread_m[0], e.bone_spread_m[1], e.bone_spread_m[2], e.bones_compared);
    }}
}
