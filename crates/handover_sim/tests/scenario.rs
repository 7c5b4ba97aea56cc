//! Scenario files: the embedded default round-trips, unknown keys and bad values are errors
//! that name the key.

use handover_sim::Scenario;

#[test]
fn default_round_trips_through_toml() {
    let s = Scenario::paper_protocol();
    let text = s.to_toml_string().unwrap();
    let back = Scenario::from_toml_str(&text, "default").unwrap();
    assert_eq!(back, s);
    for key in [
        "speed_factors",
        "[controller]",
        "[workspace]",
        "meeting_spheres",
        "[sensors",
        "[markers",
        "[[tests]]",
        "max_tcp_speed_m_s",
    ] {
        assert!(text.contains(key), "printed default lacks {key}");
    }
}

#[test]
fn unknown_key_is_an_error_naming_it() {
    let text = Scenario::paper_protocol()
        .to_toml_string()
        .unwrap()
        .replacen("rate_hz", "rate_hertz", 1);
    let err = Scenario::from_toml_str(&text, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("rate_hertz"),
        "{err}"
    );
}

#[test]
fn bad_values_are_errors_naming_the_key() {
    let mut s = Scenario::paper_protocol();
    s.tests[0].meeting_point = 9;
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("tests[0].meeting_point"), "{err}");
    let mut s = Scenario::paper_protocol();
    s.speed_factors = vec![1.0, -0.5];
    let err = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("speed_factors"), "{err}");
    let mut s = Scenario::paper_protocol();
    s.tests[1].name = s.tests[0].name.clone();
    assert!(Scenario::from_toml_str(&s.to_toml_string().unwrap(), "x.toml").is_err());
}

#[test]
fn missing_recording_is_a_clear_error() {
    let mut s = Scenario::paper_protocol();
    if let handover_sim::HumanSource::Recording { recording, .. } = &mut s.tests[0].human {
        *recording = "no/such/file.csv".into();
    }
    let err = handover_sim::prepare(s, None).unwrap_err().to_string();
    assert!(
        err.contains("test1") && err.contains("no/such/file.csv"),
        "{err}"
    );
}
