//! Issue #13: readers refuse finite but absurd numbers (1e308 coordinates and times, a
//! KinectReader tick of 9.2e16) with the file, line and bound, instead of letting resampling
//! allocate without bound later.

use handover_perception::*;

fn kinect_line(ticks: &str, x: &str) -> String {
    let mut s = ticks.to_owned();
    for j in 0..25 {
        if j == 11 {
            s.push_str(&format!(",{x},0.1,1.5,2"));
        } else {
            s.push_str(",0.0,0.0,2.0,2");
        }
    }
    s.push_str(",\n");
    s
}

fn kinect_err(text: &str) -> String {
    parse_kinect_reader_csv(text, "k.csv", &ValidationConfig::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn kinect_reader_coordinates_and_ticks_are_bounded() {
    let e = kinect_err(&format!(
        "{}{}",
        kinect_line("100", "0.2"),
        kinect_line("433333", "1e308")
    ));
    assert_eq!(
        e,
        "k.csv:2: HandRight x: 1e308 m is outside ±100 m (the largest coordinate accepted)"
    );
    // 100 m is still accepted.
    let ok = format!(
        "{}{}",
        kinect_line("100", "100"),
        kinect_line("433333", "-100")
    );
    assert!(parse_kinect_reader_csv(&ok, "k.csv", &ValidationConfig::default()).is_ok());
    // The issue's tick of 9.2e16 (≈ 292 years): refused at the reader.
    let e = kinect_err(&format!(
        "{}{}",
        kinect_line("100", "0.2"),
        kinect_line("92000000000000000", "0.2")
    ));
    assert_eq!(
        e,
        "k.csv:2: timestamp 92000000000000000 ticks of 100 ns: 9.2e9 s is outside ±2592000 s (30 days, the largest timestamp accepted)"
    );
    // Two valid timestamps more than a day apart.
    let e = kinect_err(&format!(
        "{}{}",
        kinect_line("0", "0.2"),
        kinect_line("864000000001", "0.2")
    ));
    assert_eq!(
        e,
        "k.csv:2: the recording spans 86400.0000001 s from its first frame to this one, more than 86400 s (1 day, the longest recording accepted)"
    );
}

#[test]
fn skeleton_track_times_and_coordinates_are_bounded() {
    let head = "t_s,HandRight_x,HandRight_y,HandRight_z,HandRight_state\n";
    let err = |rows: &str| {
        parse_skeleton_track_csv(
            &format!("{head}{rows}"),
            "s.csv",
            &ValidationConfig::default(),
        )
        .unwrap_err()
        .to_string()
    };
    assert_eq!(
        err("0.0,1,2,3,2\n1e308,1,2,3,2\n"),
        "s.csv:3: t_s: 1e308 s is outside ±2592000 s (30 days, the largest timestamp accepted)"
    );
    assert_eq!(
        err("0.0,1,-1e308,3,2\n"),
        "s.csv:2: HandRight_y: -1e308 m is outside ±100 m (the largest coordinate accepted)"
    );
    // A not-tracked joint holds a number too: it is read, so it is checked.
    assert!(err("0.0,1,2,1e300,0\n").contains("HandRight_z: 1e300 m"));
}

#[test]
fn azure_json_times_and_coordinates_are_bounded() {
    let body = |x_mm: &str| {
        let v: Vec<String> = (0..32)
            .map(|k| {
                if k == 15 {
                    format!("[{x_mm}, 0, 2000]")
                } else {
                    "[0, 0, 2000]".to_owned()
                }
            })
            .collect();
        format!("[{}]", v.join(", "))
    };
    let file = |t: &str, x: &str| {
        format!(
            r#"{{"frames": [{{"timestamp_usec": {t}, "bodies": [{{"body_id": 1, "joint_positions": {}}}]}}]}}"#,
            body(x)
        )
    };
    let err = |text: String| {
        parse_azure_kinect_json(&text, "a.json", BodySelection::First)
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        err(file("0", "1e308")),
        "a.json:0: frame 0: joint HandRight: 1e305 m is outside ±100 m (the largest coordinate accepted)"
    );
    assert_eq!(
        err(file("9000000000000000000", "0")),
        "a.json:0: frame 0: timestamp_usec 9000000000000000000: 9e12 s is outside ±2592000 s (30 days, the largest timestamp accepted)"
    );
    assert!(parse_azure_kinect_json(&file("0", "100000"), "a.json", BodySelection::First).is_ok());
}
