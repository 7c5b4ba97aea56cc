//! Refusals (issue 5): an occluded marker, two markers swapped in the layout, a cloud without
//! markers, empty and malformed PLY files; plus the file formats' round trips.

use std::collections::BTreeMap;
use std::path::Path;

use handover_calib::{
    BoxParams, CalibError, CalibParams, MarkerLayout, PlyEncoding, PointCloud, RenderParams,
    calibrate_sensor, calibration_to_toml, look_at, parse_sensor_poses, read_calibration, read_ply,
    read_ply_from, render_marker_cloud, write_calibration, write_ply,
};
use handover_core::{Point3, Pose, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn eye() -> Point3 {
    Point3::new(-0.6, 0.7, 1.1)
}

fn sensor() -> Pose {
    look_at(&eye(), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap()
}

fn render(layout: &MarkerLayout, params: &RenderParams, seed: u64) -> PointCloud {
    render_marker_cloud(
        layout,
        &sensor(),
        params,
        &mut ChaCha8Rng::seed_from_u64(seed),
    )
}

#[test]
fn the_reference_view_calibrates() {
    let layout = MarkerLayout::default();
    let cloud = render(&layout, &RenderParams::default(), 1);
    let calib = calibrate_sensor(&layout, &[cloud], &CalibParams::default()).unwrap();
    let dt = (calib.world_from_sensor.translation.vector - sensor().translation.vector).norm();
    assert!(dt < 0.01, "{dt}");
    let r = &calib.report;
    assert_eq!(r.markers.len(), 3);
    assert!(
        r.markers
            .iter()
            .all(|m| m.inliers_mean >= 3.0 && m.fit_rms_m < 0.004)
    );
    assert!(r.rotation_sigma_deg > 0.0 && r.rotation_sigma_deg < 1.0);
    assert!(r.workspace_error_p95_m > 0.0 && r.workspace_error_p95_m < 0.03);
}

#[test]
fn an_occluded_marker_is_reported_missing() {
    let layout = MarkerLayout::default();
    let mut params = RenderParams::default();
    // A box (a hand, say) floating between the sensor and marker 2.
    let m2 = layout.centers_in_world()[1];
    let mid = m2 + (eye() - m2) * 0.3;
    params.scene.boxes.push(BoxParams {
        center_m: [mid.x, mid.y, mid.z],
        size_m: [0.12, 0.12, 0.12],
        yaw_deg: 0.0,
    });
    let cloud = render(&layout, &params, 2);
    match calibrate_sensor(&layout, &[cloud], &CalibParams::default()) {
        Err(CalibError::MarkerMissing {
            missing_markers, ..
        }) => assert_eq!(missing_markers, vec![2]),
        other => panic!("expected MarkerMissing, got {other:?}"),
    }
}

/// The cloud of the reference view with marker 2's sphere points removed except the `keep`
/// highest ones (points within 12.5 mm of its center), and with `cone_too` also everything
/// within 20 mm of its axis down to the table.
fn without_marker_2_sphere(
    layout: &MarkerLayout,
    seed: u64,
    keep: usize,
    cone_too: bool,
) -> PointCloud {
    let cloud = render(layout, &RenderParams::default(), seed);
    let sensor_from_world = sensor().inverse();
    let c = sensor_from_world * layout.centers_in_world()[1];
    let up = sensor_from_world.rotation * Vector3::z();
    let height = |p: &Point3| up.dot(&(p - c));
    let mut on_sphere: Vec<Point3> = cloud
        .points_in_sensor
        .iter()
        .copied()
        .filter(|p| (p - c).norm() < 0.0125)
        .collect();
    on_sphere.sort_by(|a, b| height(b).total_cmp(&height(a)));
    on_sphere.truncate(keep);
    let mut points: Vec<Point3> = cloud
        .points_in_sensor
        .into_iter()
        .filter(|p| {
            let d = p - c;
            let h = up.dot(&d);
            let in_column = cone_too && (d - up * h).norm() < 0.02 && h < 0.0 && h > -0.2;
            d.norm() >= 0.0125 && !in_column
        })
        .collect();
    points.extend(on_sphere);
    PointCloud::new(points)
}

/// A sphere that shows one point on a visible cone: the whole-marker fit (sphere and cone)
/// places marker 2 from its cone, within 10 mm / 1°. With no sphere point left, or with the
/// cone gone too, the frame is refused naming marker 2.
#[test]
fn a_sphere_with_one_point_on_a_visible_cone_is_found_from_the_cone() {
    let layout = MarkerLayout::default();
    let cloud = without_marker_2_sphere(&layout, 6, 1, false);
    let calib = calibrate_sensor(&layout, &[cloud], &CalibParams::default()).unwrap();
    let m2 = &calib.report.markers[1];
    assert!(
        (m2.inliers_mean - 1.0).abs() < 1e-9,
        "sphere points: {}",
        m2.inliers_mean
    );
    assert!(m2.cone_points_mean >= 6.0, "{}", m2.cone_points_mean);
    let delta = calib.world_from_sensor * sensor().inverse();
    let error = handover_calib::max_displacement_near(&delta, &layout.centers_in_world(), 0.5);
    assert!(
        error < 0.010 && delta.rotation.angle().to_degrees() < 1.0,
        "{error}"
    );
    for (keep, cone_too) in [(0, false), (1, true)] {
        let cloud = without_marker_2_sphere(&layout, 6, keep, cone_too);
        match calibrate_sensor(&layout, &[cloud], &CalibParams::default()) {
            Err(CalibError::MarkerMissing {
                missing_markers, ..
            }) => assert_eq!(missing_markers, vec![2]),
            Err(CalibError::PoorFit { marker, .. }) => assert_eq!(marker, 2),
            other => panic!("keep {keep}, cone gone {cone_too}: expected a refusal, got {other:?}"),
        }
    }
}

/// A calibration whose own 95 % workspace error exceeds the accepted limit is refused with a
/// message that names both numbers.
#[test]
fn a_too_uncertain_calibration_is_refused() {
    let layout = MarkerLayout::default();
    let cloud = render(&layout, &RenderParams::default(), 1);
    let strict = CalibParams {
        max_workspace_error_p95_m: 1e-4,
        ..CalibParams::default()
    };
    let err = calibrate_sensor(&layout, std::slice::from_ref(&cloud), &strict).unwrap_err();
    match &err {
        CalibError::UncertaintyTooLarge { p95_m, limit_m, .. } => {
            assert!(*p95_m > 1e-4 && (*limit_m - 1e-4).abs() < 1e-15);
        }
        other => panic!("expected UncertaintyTooLarge, got {other:?}"),
    }
    assert!(err.to_string().contains("0.0001 m"), "{err}");
    let relaxed = CalibParams {
        max_workspace_error_p95_m: f64::INFINITY,
        ..strict
    };
    assert!(calibrate_sensor(&layout, &[cloud], &relaxed).is_ok());
}

#[test]
fn two_markers_swapped_in_the_layout_are_refused_as_mirrored() {
    let truth = MarkerLayout::default();
    let cloud = render(&truth, &RenderParams::default(), 3);
    // The file lists d13 and d23 the wrong way round: markers 1 and 2 swapped.
    let mut swapped = truth.clone();
    swapped.distances.d13_m = truth.distances.d23_m;
    swapped.distances.d23_m = truth.distances.d13_m;
    let err = calibrate_sensor(&swapped, &[cloud], &CalibParams::default()).unwrap_err();
    assert!(matches!(err, CalibError::MirroredLayout { .. }), "{err}");
    assert!(err.to_string().contains("swapped"));
}

#[test]
fn a_cloud_without_markers_is_refused() {
    let layout = MarkerLayout::default();
    let mut params = RenderParams::default();
    params.scene.hidden_markers = vec![1, 2, 3];
    let cloud = render(&layout, &params, 4);
    let err = calibrate_sensor(&layout, &[cloud], &CalibParams::default()).unwrap_err();
    assert!(
        matches!(err, CalibError::MarkerMissing { found: 0, .. }),
        "{err}"
    );
    let err =
        calibrate_sensor(&layout, &[PointCloud::default()], &CalibParams::default()).unwrap_err();
    assert!(matches!(err, CalibError::NoData { .. }), "{err}");
    assert!(calibrate_sensor(&layout, &[], &CalibParams::default()).is_err());
}

#[test]
fn multi_frame_averaging_tightens_the_uncertainty() {
    let layout = MarkerLayout::default();
    let params = RenderParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let clouds: Vec<_> = (0..10)
        .map(|_| render_marker_cloud(&layout, &sensor(), &params, &mut rng))
        .collect();
    let one = calibrate_sensor(&layout, &clouds[..1], &CalibParams::default()).unwrap();
    let ten = calibrate_sensor(&layout, &clouds, &CalibParams::default()).unwrap();
    assert_eq!(ten.report.frames_used, 10);
    assert!(ten.report.rotation_sigma_deg < one.report.rotation_sigma_deg);
    assert!(ten.report.markers.iter().all(|m| m.center_scatter_m > 0.0));
}

fn ply_err(bytes: &[u8]) -> String {
    match read_ply_from(bytes, Path::new("test.ply")) {
        Err(CalibError::Ply { path, reason }) => {
            assert_eq!(path, Path::new("test.ply"));
            reason
        }
        other => panic!("expected a PLY error, got {other:?}"),
    }
}

#[test]
fn malformed_ply_files_are_refused_with_a_reason() {
    assert!(ply_err(b"").contains("empty"));
    assert!(ply_err(b"hello\n").contains("not a PLY"));
    assert!(ply_err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n").contains("no `z`"));
    assert!(ply_err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty int y\nproperty int z\nend_header\n1 2 3\n").contains("only float or double"));
    assert!(ply_err(b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n").contains("big_endian"));
    assert!(ply_err(b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n").contains("truncated"));
    assert!(ply_err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 zwei 3\n").contains("malformed"));
    assert!(ply_err(b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n").contains("no finite vertex"));
    assert!(
        ply_err(
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nbogus line\nend_header\n"
        )
        .contains("header")
    );
    // Truncated binary payload.
    let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    bin.extend_from_slice(&[0u8; 16]);
    assert!(ply_err(&bin).contains("truncated"));
}

#[test]
fn ply_reads_doubles_extra_properties_and_other_elements() {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\ncomment test\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for (p, red) in [([0.5f64, -1.0, 2.25], 7u8), ([f64::NAN, 0.0, 1.0], 9)] {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.push(red);
    }
    bytes.push(3);
    for i in [0i32, 1, 0] {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let cloud = read_ply_from(bytes.as_slice(), Path::new("mem")).unwrap();
    assert_eq!(
        cloud.points_in_sensor,
        vec![Point3::new(0.5, -1.0, 2.25)],
        "NaN point dropped"
    );
}

#[test]
fn ply_round_trip_ascii_and_binary() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = PointCloud::new(vec![
        Point3::new(0.1, -0.2, 1.5),
        Point3::new(-1.25, 0.5, 3.0),
    ]);
    for (enc, name) in [
        (PlyEncoding::Ascii, "a.ply"),
        (PlyEncoding::BinaryLittleEndian, "b.ply"),
    ] {
        let path = dir.path().join(name);
        write_ply(&path, &cloud, enc).unwrap();
        let back = read_ply(&path).unwrap();
        assert_eq!(back.len(), 2);
        for (p, q) in back.points_in_sensor.iter().zip(&cloud.points_in_sensor) {
            assert!((p - q).norm() < 1e-6, "float precision");
        }
    }
    assert!(matches!(
        read_ply(&dir.path().join("missing.ply")),
        Err(CalibError::Io { .. })
    ));
}

#[test]
fn calib_toml_round_trip_and_shape() {
    let layout = MarkerLayout::default();
    let cloud = render(&layout, &RenderParams::default(), 1);
    let calib = calibrate_sensor(&layout, &[cloud], &CalibParams::default()).unwrap();
    let mut sensors = BTreeMap::new();
    sensors.insert("kinect_a".to_owned(), calib.clone());
    let text = calibration_to_toml(&sensors).unwrap();
    // The shape `handover fuse --calib` reads.
    let value: toml::Value = toml::from_str(&text).unwrap();
    let pose = &value["sensors"]["kinect_a"]["world_from_sensor"];
    assert_eq!(pose["translation_m"].as_array().unwrap().len(), 3);
    assert_eq!(pose["quaternion_wxyz"].as_array().unwrap().len(), 4);
    assert_eq!(pose["rotation_rowmajor"].as_array().unwrap().len(), 9);
    assert!(
        value["sensors"]["kinect_a"]["residuals"]["markers"]
            .as_array()
            .unwrap()
            .len()
            == 3
    );

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calib.toml");
    write_calibration(&path, &sensors).unwrap();
    let back = read_calibration(&path).unwrap();
    let est = back["kinect_a"];
    assert!((est.translation.vector - calib.world_from_sensor.translation.vector).norm() < 1e-12);
    assert!(est.rotation.angle_to(&calib.world_from_sensor.rotation) < 1e-9);

    // A matrix that disagrees with the quaternion, and a wrong key, are refused.
    let bad = "[sensors.a.world_from_sensor]\ntranslation_m = [0.0, 0.0, 0.0]\nquaternion_wxyz = [1.0, 0.0, 0.0, 0.0]\nrotation_rowmajor = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n";
    assert!(matches!(
        parse_sensor_poses(bad, Path::new("x")),
        Err(CalibError::Toml { .. })
    ));
    let typo = "[sensors.a.world_from_sensor]\ntranslation = [0.0, 0.0, 0.0]\nquaternion_wxyz = [1.0, 0.0, 0.0, 0.0]\n";
    assert!(parse_sensor_poses(typo, Path::new("x")).is_err());
}

#[test]
fn a_poor_fit_is_refused() {
    let layout = MarkerLayout::default();
    let cloud = render(&layout, &RenderParams::default(), 1);
    let params = CalibParams {
        max_fit_rms_m: 1e-5,
        ..CalibParams::default()
    };
    let err = calibrate_sensor(&layout, &[cloud], &params).unwrap_err();
    assert!(
        matches!(err, CalibError::PoorFit { marker: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("RMS"));
    // Too few points: more sphere inliers demanded than a 10 mm cap shows, and more cone
    // points than the cone shows, so neither rule passes.
    let cloud = render(&layout, &RenderParams::default(), 1);
    let params = CalibParams {
        min_inliers: 500,
        min_cone_points: 500,
        ..CalibParams::default()
    };
    match calibrate_sensor(&layout, std::slice::from_ref(&cloud), &params) {
        Err(CalibError::PoorFit {
            inliers,
            min_inliers: 500,
            cone_points,
            min_cone_points: 500,
            ..
        }) => assert!(inliers < 500 && cone_points < 500),
        other => panic!("expected PoorFit on the point counts, got {other:?}"),
    }
    // One sphere inlier and enough cone points pass: with min_inliers out of reach, the markers
    // pass on their cones.
    let params = CalibParams {
        min_inliers: 500,
        ..CalibParams::default()
    };
    assert!(calibrate_sensor(&layout, &[cloud], &params).is_ok());
}

/// New calibration parameters out of range are refused naming the field.
#[test]
fn invalid_calibration_parameters_are_refused() {
    let layout = MarkerLayout::default();
    let cloud = render(&layout, &RenderParams::default(), 1);
    let bad = [
        (
            "guided_search_radius_m",
            CalibParams {
                guided_search_radius_m: -0.01,
                ..CalibParams::default()
            },
        ),
        (
            "guided_search_radius_m",
            CalibParams {
                guided_search_radius_m: 1.0,
                ..CalibParams::default()
            },
        ),
        (
            "systematic_center_sigma_m",
            CalibParams {
                systematic_center_sigma_m: f64::NAN,
                ..CalibParams::default()
            },
        ),
        (
            "max_workspace_error_p95_m",
            CalibParams {
                max_workspace_error_p95_m: -1.0,
                ..CalibParams::default()
            },
        ),
        (
            "workspace_radius_m",
            CalibParams {
                workspace_radius_m: f64::NAN,
                ..CalibParams::default()
            },
        ),
    ];
    for (field, params) in bad {
        let err = calibrate_sensor(&layout, std::slice::from_ref(&cloud), &params).unwrap_err();
        assert!(
            matches!(err, CalibError::InvalidConfig { .. }) && err.to_string().contains(field),
            "{field}: {err}"
        );
    }
}
