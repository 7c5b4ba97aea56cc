//! Issue 13: a sensor layout's numbers are finite and inside their ranges
//! (`handover_core::bounds`, the `sensors.` keys), named as in the layout file; a NaN sensor
//! position is reported as not finite (it was "looks straight up or down"); a minimum-jerk
//! track counts its frames before allocating them.

use handover_perception::{
    PerceptionError, SensorLayout, SyntheticReach, SyntheticReachConfig, default_layout_toml,
    look_at_pose,
};

fn layout_err(text: &str) -> String {
    match SensorLayout::from_toml_str(text) {
        Ok(_) => "ok".into(),
        Err(PerceptionError::Config { reason }) => reason,
        Err(e) => e.to_string(),
    }
}

#[test]
fn layout_values_out_of_range_name_the_key_and_range() {
    let d = default_layout_toml();
    assert_eq!(layout_err(d), "ok");
    assert_eq!(
        layout_err(&d.replace("rate_hz = 30.0", "rate_hz = 1e308")),
        "rate_hz = 1e308: must be finite and within [1, 120] Hz (depth-sensor frame rate)"
    );
    assert_eq!(
        layout_err(&d.replacen(
            "position_m = [-0.3, 1.2, 1.2]",
            "position_m = [nan, 1.2, 1.2]",
            1
        )),
        "sensor_a.position_m[0] = NaN: must be finite and within [-100, 100] m (sensor position)"
    );
    assert_eq!(
        layout_err(&d.replace(
            "look_at_m = [0.9, 0.0, 0.4]\n\n[sensor_b]",
            "look_at_m = [0.9, 0.0, 1e300]\n\n[sensor_b]"
        )),
        "sensor_a.look_at_m[2] = 1e300: must be finite and within [-100, 100] m (point the sensor looks at)"
    );
    // A vertical view is still named as such, with its sensor.
    assert_eq!(
        layout_err(&d.replacen(
            "look_at_m = [0.9, 0.0, 0.4]",
            "look_at_m = [-0.3, 1.2, 0.4]",
            1
        )),
        "sensor_a: sensor looks straight up or down; the up axis is undefined"
    );
}

#[test]
fn a_nan_position_is_not_finite_not_vertical() {
    let p = handover_core::Point3::new(f64::NAN, 0.8, 0.9);
    let q = handover_core::Point3::new(1.3, 0.0, 0.2);
    let e = look_at_pose(&p, &q).unwrap_err().to_string();
    assert!(
        e.contains("must be finite") && !e.contains("straight"),
        "{e}"
    );
}

#[test]
fn a_synthetic_track_of_1e308_seconds_is_an_error_not_an_abort() {
    let r = SyntheticReach::new(&SyntheticReachConfig {
        hold_before_s: 1e308,
        ..Default::default()
    });
    // Either the reach or its track refuses it; neither allocates.
    let e = match r {
        Err(e) => e.to_string(),
        Ok(r) => r.track().unwrap_err().to_string(),
    };
    assert!(e.contains("at most 108000"), "{e}");
    let ok = SyntheticReach::new(&SyntheticReachConfig::default()).unwrap();
    assert!(ok.track().unwrap().frames.len() > 10);
}
