//! Issue 13: a marker layout's numbers are finite and inside their ranges
//! (`handover_core::bounds`, the `markers.` keys); a layout file's errors name the file, the
//! key and the range.

use handover_calib::{MarkerLayout, default_layout_toml};

#[test]
fn marker_layout_errors_name_the_file_the_key_and_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("markers.toml");
    for (text, want) in [
        (
            default_layout_toml().replace("marker_radius_m = 0.010", "marker_radius_m = 1e308"),
            "marker_radius_m = 1e308: must be finite and within [0, 0.1] m (marker sphere radius)",
        ),
        (
            default_layout_toml().replace("d12_m = 0.80", "d12_m = nan"),
            "distances.d12_m = NaN: must be finite and within [0, 5] m (distance between two markers)",
        ),
        (
            default_layout_toml().replace("d12_m = 0.80", "d12_m = 0.64"),
            "distances.d12_m = 0.64 and distances.d13_m = 0.64 differ by less than",
        ),
    ] {
        std::fs::write(&path, text).unwrap();
        let e = MarkerLayout::from_path(&path).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("invalid marker layout {}: ", path.display()))
                && e.contains(want),
            "{e}"
        );
    }
}
