//! Issue #13: the PLY reader and the sensor-pose reader refuse what they cannot read
//! faithfully, with the file and the element or key.

use std::path::Path;

use handover_calib::{CalibError, parse_sensor_poses, read_ply_from};

const HEAD: &str = "property float x\nproperty float y\nproperty float z\nend_header\n";

fn ply(version: &str, count: usize, body: &str) -> Vec<u8> {
    format!("ply\nformat ascii {version}\nelement vertex {count}\n{HEAD}{body}").into_bytes()
}

fn ply_err(bytes: &[u8]) -> String {
    read_ply_from(bytes, Path::new("c.ply"))
        .unwrap_err()
        .to_string()
}

#[test]
fn vertex_count_mismatches_are_refused() {
    // Fewer declared than held.
    assert_eq!(
        ply_err(&ply("1.0", 1, "1 2 3\n4 5 6\n")),
        "PLY file c.ply: data after the last declared element (the header declares 1 vertices; \
         does the file hold more?)"
    );
    // More declared than held.
    let e = ply_err(&ply("1.0", 3, "1 2 3\n4 5 6\n"));
    assert!(
        e.starts_with("PLY file c.ply: truncated payload in element `vertex`")
            && e.contains("expected 3, got 2"),
        "{e}"
    );
    // Binary: one float too many.
    let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n".to_vec();
    bin.extend_from_slice(HEAD.as_bytes());
    for v in [1.0f32, 2.0, 3.0, 4.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    assert!(ply_err(&bin).contains("data after the last declared element"));
    // Trailing blank lines are fine.
    assert!(
        read_ply_from(
            ply("1.0", 2, "1 2 3\n4 5 6\n\n\n").as_slice(),
            Path::new("c.ply")
        )
        .is_ok()
    );
}

#[test]
fn unknown_format_versions_are_refused() {
    assert_eq!(
        ply_err(&ply("2.0", 1, "1 2 3\n")),
        "PLY file c.ply: format version 2.0 is not supported (only PLY 1.0)"
    );
}

#[test]
fn non_finite_and_huge_coordinates_are_refused_naming_the_vertex() {
    // A float property written as 1e308 overflows to infinity.
    assert_eq!(
        ply_err(&ply("1.0", 2, "1 2 3\n1e308 0 1\n")),
        "PLY file c.ply: vertex 1 (counted from 0): x, y, z: inf is not a finite number \
         (a value too large for its type reads as infinite)"
    );
    let e = ply_err(&ply("1.0", 1, "0 -inf 1\n"));
    assert!(
        e.contains("malformed payload in element `vertex`: Line 8"),
        "{e}"
    );
    // A double of 1e308 is finite but beyond the 100 m bound.
    let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nend_header\n0 0 1e308\n";
    assert_eq!(
        ply_err(text.as_bytes()),
        "PLY file c.ply: vertex 0 (counted from 0): x, y, z: 1e308 m is outside ±100 m (the largest coordinate accepted)"
    );
    // NaN stays the depth cameras' "no return" (binary only; the ASCII grammar has no NaN):
    // dropped, not an error (`failures.rs::ply_reads_doubles_extra_properties_and_other_elements`).
}

fn pose_err(text: &str) -> String {
    match parse_sensor_poses(text, Path::new("poses.toml")) {
        Err(e @ CalibError::Toml { .. }) => e.to_string(),
        other => panic!("expected a TOML error, got {other:?}"),
    }
}

#[test]
fn sensor_names_that_are_paths_and_huge_poses_are_refused() {
    let e = pose_err(
        "[sensors.\"../../escaped\".world_from_sensor]\ntranslation_m = [1, 0, 0]\nlook_at_m = [0, 0, 0]\n",
    );
    assert_eq!(
        e,
        "TOML file poses.toml: sensors.\"../../escaped\": name \"../../escaped\" contains a path \
         separator ('/' or '\\'); a name used as a file name must be non-empty and hold no path \
         separator, '..' or control character"
    );
    assert!(
        pose_err(
            "[sensors.\"\".world_from_sensor]\ntranslation_m = [1, 0, 0]\nlook_at_m = [0, 0, 0]\n"
        )
        .contains("is empty")
    );
    assert!(
        pose_err(
            "[sensors.\"..\".world_from_sensor]\ntranslation_m = [1, 0, 0]\nlook_at_m = [0, 0, 0]\n"
        )
        .contains("'..'")
    );
    assert!(pose_err("[sensors.\"a\\u0000b\".world_from_sensor]\ntranslation_m = [1, 0, 0]\nlook_at_m = [0, 0, 0]\n").contains("control character"));
    assert_eq!(
        pose_err(
            "[sensors.a.world_from_sensor]\ntranslation_m = [1e308, 0, 0]\nlook_at_m = [0, 0, 0]\n"
        ),
        "TOML file poses.toml: sensors.a.world_from_sensor: translation_m: 1e308 m is outside ±100 m (the largest coordinate accepted)"
    );
}
