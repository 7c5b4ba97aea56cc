//! Issue #13: test and set names become folder names (`runs/<test>_x<speed>`, `<out>/<set>/`),
//! so a scenario whose names are paths is refused, naming the key.

use handover_sim::Scenario;

#[test]
fn test_and_set_names_that_are_paths_are_refused() {
    let mut s = Scenario::paper_protocol();
    s.tests[0].set = "../../escaped".into();
    let e = s.validate("my.toml").unwrap_err().to_string();
    assert!(
        e.contains("my.toml")
            && e.contains("tests[0].set")
            && e.contains("contains a path separator"),
        "{e}"
    );
    let mut s = Scenario::paper_protocol();
    s.tests[1].name = "..".into();
    let e = s.validate("my.toml").unwrap_err().to_string();
    assert!(e.contains("tests[1].name") && e.contains("'..'"), "{e}");
    let mut s = Scenario::paper_protocol();
    s.tests[1].set = "a\u{7}".into();
    let e = s.validate("my.toml").unwrap_err().to_string();
    assert!(
        e.contains("tests[1].set") && e.contains("control character"),
        "{e}"
    );
    assert!(Scenario::paper_protocol().validate("my.toml").is_ok());
}
