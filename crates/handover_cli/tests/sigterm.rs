//! SIGTERM stops `handover stream` like Ctrl-C (a clean exit), not by the signal.

#[cfg(unix)]
#[test]
fn sigterm_stops_stream_cleanly() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["stream", "--test", "test1", "--to", "127.0.0.1:9"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let out = child.wait().expect("wait");
    assert_eq!(out.code(), Some(0), "{out:?}");
}
