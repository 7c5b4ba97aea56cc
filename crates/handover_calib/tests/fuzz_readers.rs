//! Seeded mutational fuzzing of this crate's readers (issue #13): PLY point clouds (ASCII
//! and binary), the marker layout and the sensor-pose / `calib.toml` file, over the
//! repository's files as seeds (`handover_core::fuzz`). No mutant may panic, take more
//! than 10 s, or allocate more than 256 MiB.

use std::path::Path;
use std::time::Duration;

use handover_calib::{
    MarkerLayout, PlyEncoding, RenderParams, default_layout_toml, look_at, parse_sensor_poses,
    read_ply_from, render_frames, write_ply_to,
};
use handover_core::fuzz::{FuzzLimits, MemoryLimit, fuzz};
use handover_core::{Point3, Vector3};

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

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn readers_survive_mutants() {
    let lim = limits();
    // PLY seeds: a rendered marker cloud (coarse, so that it is small), written by this
    // crate in both encodings, plus a double-precision file with extra properties and a
    // face element (the shape other tools write).
    let pose = look_at(
        &Point3::new(-0.8, 0.3, 1.2),
        &Point3::new(0.45, -0.1, 0.1),
        &Vector3::z(),
    )
    .unwrap();
    let params = RenderParams {
        pixel_stride: 48,
        ..RenderParams::default()
    };
    let cloud = render_frames(&MarkerLayout::default(), &pose, &params, 1, 7, 0)
        .pop()
        .unwrap();
    let mut cloud = cloud;
    cloud.points_in_sensor.truncate(40);
    let mut seeds = Vec::new();
    for (name, enc) in [
        ("ascii.ply", PlyEncoding::Ascii),
        ("binary.ply", PlyEncoding::BinaryLittleEndian),
    ] {
        let mut b = Vec::new();
        write_ply_to(&mut b, &cloud, enc).unwrap();
        seeds.push((name.to_owned(), b));
    }
    let mut other = b"ply\nformat binary_little_endian 1.0\ncomment other tool\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [[0.5f64, -1.0, 2.25], [0.1, 0.2, 1.9]] {
        for v in p {
            other.extend_from_slice(&v.to_le_bytes());
        }
        other.push(7);
    }
    other.push(3);
    for i in [0i32, 1, 0] {
        other.extend_from_slice(&i.to_le_bytes());
    }
    seeds.push(("double_face.ply".to_owned(), other));
    let r = fuzz("ply", &seeds, 1500, 11, lim, |b| {
        read_ply_from(b, Path::new("m.ply"))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    eprintln!("ply: {r:?}");
    let mut total = r.mutants;

    let poses = "[sensors.kinect_a.world_from_sensor]\ntranslation_m = [-0.8, 0.3, 1.2]\nlook_at_m = [0.45, -0.1, 0.1]\n\n\
                 [sensors.kinect_b.world_from_sensor]\ntranslation_m = [1.2, -1.5, 1.4]\nquaternion_wxyz = [0.5, -0.5, 0.5, -0.5]\n\n\
                 [sensors.kinect_c.world_from_sensor]\ntranslation_m = [0.0, 1.0, 1.0]\nroll_pitch_yaw_deg = [-90.0, 0.0, -90.0]\n";
    let tomls = vec![
        (
            "marker_layout".to_owned(),
            default_layout_toml().as_bytes().to_vec(),
        ),
        ("poses.toml".to_owned(), poses.as_bytes().to_vec()),
    ];
    let r = fuzz("marker_layout_and_poses_toml", &tomls, 1000, 12, lim, |b| {
        let t = text(b);
        let l = MarkerLayout::from_toml_str(&t).map(|_| ());
        let p = parse_sensor_poses(&t, Path::new("m.toml")).map(|_| ());
        l.or(p).map_err(|e| e.to_string())
    });
    eprintln!("marker_layout_and_poses_toml: {r:?}");
    total += r.mutants;
    assert_eq!(total, 2500);
}
