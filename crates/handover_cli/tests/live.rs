//! `handover stream` into `handover live` through the built binary, in real time (a few
//! seconds), and the errors of bad input.

use std::net::UdpSocket;
use std::process::Command;

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn stream_into_live_through_the_binary_writes_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let views = dir.path().join("views");
    // Views and their calibration, as `handover sensors` writes them.
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["sensors", "--track"])
        .arg(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../data/recordings/mocap_handover_kth/giver.csv"),
        )
        .arg("--out")
        .arg(&views)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --write-calib of --views is the views' own sensors.toml.
    let calib = dir.path().join("calib.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["stream", "--views"])
        .arg(&views)
        .arg("--write-calib")
        .arg(&calib)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = handover_calib::read_calibration(&calib).unwrap();
    let b = handover_calib::read_calibration(&views.join("sensors.toml")).unwrap();
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, p) in &a {
        assert!((p.translation.vector - b[k].translation.vector).norm() < 1e-12);
    }
    let port = free_udp_port();
    let live_out = dir.path().join("live");
    let mut live = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["live", "--listen", &format!("127.0.0.1:{port}"), "--calib"])
        .arg(views.join("sensors.toml"))
        // Port 0: the Foxglove server on an ephemeral port (tests run in parallel).
        .args(["--duration-s", "2.5", "--foxglove-port", "0", "--out"])
        .arg(&live_out)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let stream = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["stream", "--to", &format!("127.0.0.1:{port}"), "--views"])
        .arg(&views)
        .args(["--duration-s", "1.5", "--junk-rate-hz", "20"])
        .output()
        .unwrap();
    assert!(
        stream.status.success(),
        "{}",
        String::from_utf8_lossy(&stream.stderr)
    );
    assert!(String::from_utf8_lossy(&stream.stdout).contains("junk datagrams"));
    let status = live.wait().unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(live_out.join("summary.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s["schema"], "handover.live.summary/1");
    assert!(s["frames_accepted"].as_u64().unwrap() > 30, "{text}");
    assert!(s["dropped"]["malformed"].as_u64().unwrap() > 0);
    assert!(s["ticks"].as_u64().unwrap() > 30);
    assert!(s["commands"].as_u64().unwrap() > 100);
    // The receiver ran the cache warm-up between frame sets (on by default).
    assert!(s["warm_ups"].as_u64().unwrap() > 0, "{text}");
    assert!(
        s["latency"]["receive_to_command_us"]["p99"]
            .as_f64()
            .is_some()
    );
    assert_eq!(s["ok"], true);
    assert_eq!(s["stopped"], true);
    // The live view recorded the same channels to live.mcap: the workspace once, and the
    // robot, the fused skeleton and the status on the ticks the observer saw.
    let bytes = std::fs::read(live_out.join("live.mcap")).unwrap();
    let mut per_topic = std::collections::BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *per_topic
            .entry(m.unwrap().channel.topic.clone())
            .or_default() += 1;
    }
    for topic in ["/workspace", "/robot", "/skeleton/fused", "/status"] {
        assert!(
            per_topic.get(topic).copied().unwrap_or(0) > 0,
            "{topic} missing: {per_topic:?}"
        );
    }
    assert!(per_topic["/status"] > 30, "{per_topic:?}");
    // No temporary folder left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let calib = dir.path().join("calib.toml");
    std::fs::write(
        &calib,
        "[sensors.a.world_from_sensor]\ntranslation_m = [1.0, 2.0]\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args([
            "live",
            "--listen",
            "127.0.0.1:0",
            "--duration-s",
            "0.1",
            "--calib",
        ])
        .arg(&calib)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("calib.toml"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args([
            "live",
            "--listen",
            "127.0.0.1:0",
            "--calib",
            "x",
            "--foxglove-port",
            "web",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("neither a port number"));
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["stream", "--to", "127.0.0.1:9", "--test", "nope"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no test named 'nope'"));
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args([
            "stream",
            "--to",
            "127.0.0.1:9",
            "--test",
            "test1",
            "--drop-prob",
            "1.5",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--drop-prob"));
}

#[test]
fn a_lost_robot_state_exits_1_and_keeps_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let views = dir.path().join("views");
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["sensors", "--track"])
        .arg(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../data/recordings/mocap_handover_kth/giver.csv"),
        )
        .arg("--out")
        .arg(&views)
        .output()
        .unwrap();
    assert!(out.status.success());
    // No robot ever answers on the state port: lost after the connect timeout.
    let live_out = dir.path().join("live");
    let out = Command::new(env!("CARGO_BIN_EXE_handover"))
        .args(["live", "--listen", "127.0.0.1:0", "--calib"])
        .arg(views.join("sensors.toml"))
        .args([
            "--robot-state-listen",
            "127.0.0.1:0",
            "--robot-state-connect-timeout-s",
            "0.3",
            "--duration-s",
            "1",
            "--foxglove-port",
            "off",
            "--out",
        ])
        .arg(&live_out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("robot state was lost"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(live_out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["robot_state_lost"], true);
    assert_eq!(summary["ok"], false);
}
