//! The live view seen from outside: a Foxglove WebSocket client (tungstenite, subprotocol
//! `foxglove.sdk.v1`) sees every channel advertised with its schema and gets the latched
//! workspace; the MCAP file holds the same channels and messages (read back with the `mcap`
//! crate and decoded with the SDK's own types).

use std::collections::BTreeMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use foxglove::Decode;
use foxglove::messages as fg;
use handover_core::{BodyJoint, Point3, Skeleton, TrackingState, Workspace};
use handover_viz::{FIXED_CHANNELS, LiveViz, SCHEMA_SCENE_UPDATE, VizClock, VizOptions, VizTick};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A standing skeleton: joint i at (1.5, 0.01 i, 0.02 i) m, every joint tracked.
fn skeleton(dx: f64) -> Skeleton {
    let mut s = Skeleton::default();
    for j in BodyJoint::ALL {
        let i = j.index() as f64;
        s.positions[j.index()] = Point3::new(1.5 + dx, 0.01 * i, 0.02 * i);
        s.states[j.index()] = TrackingState::Tracked;
    }
    s
}

const LINKS: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.36],
    [0.1, 0.0, 0.78],
    [0.3, 0.1, 1.0],
];

fn publish(viz: &LiveViz, stamp_s: f64, a: &Skeleton, b: &Skeleton, fused: &Skeleton) {
    let q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    let qd = [0.0; 7];
    viz.publish_tick(&VizTick {
        stamp_s,
        link_origins_m: &LINKS,
        tool_m: [0.3, 0.1, 1.0],
        fused: Some(fused),
        sensors: &[("sensor_a", a), ("sensor_b", b)],
        target_m: Some([0.6, 0.2, 0.65]),
        status: "following",
        phase: "approach",
        latency_us: 42.0,
        q_rad: &q,
        qd_rad_s: &qd,
        ..Default::default()
    });
}

/// Every channel the cell publishes, with its schema name.
fn expected_channels() -> BTreeMap<String, String> {
    let mut m: BTreeMap<String, String> = FIXED_CHANNELS
        .iter()
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect();
    for s in ["sensor_a", "sensor_b"] {
        m.insert(format!("/skeleton/{s}"), SCHEMA_SCENE_UPDATE.to_string());
    }
    m
}

/// The subprotocol of SDK 0.30's server (inline schemas in `advertise`); the legacy
/// `foxglove.websocket.v1` of the older ws-protocol servers is refused (checked below).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

fn connect_with(
    port: u16,
    subprotocol: &str,
) -> tungstenite::Result<WebSocket<MaybeTlsStream<TcpStream>>> {
    let mut req = format!("ws://127.0.0.1:{port}").into_client_request()?;
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", subprotocol.parse().unwrap());
    let (ws, resp) = tungstenite::connect(req)?;
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .map(|v| v.to_str().unwrap()),
        Some(subprotocol)
    );
    Ok(ws)
}

fn connect(port: u16) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let ws = connect_with(port, SUBPROTOCOL).expect("connect to the Foxglove server");
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
    }
    ws
}

/// Reads messages until `done` says so or 10 s pass; returns the JSON text messages and the
/// binary ones.
fn read_until(
    ws: &mut WebSocket<MaybeTlsStream<TcpStream>>,
    texts: &mut Vec<serde_json::Value>,
    binaries: &mut Vec<Vec<u8>>,
    done: impl Fn(&[serde_json::Value], &[Vec<u8>]) -> bool,
) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while !done(texts, binaries) {
        assert!(Instant::now() < deadline, "timed out; got {texts:?}");
        match ws.read() {
            Ok(Message::Text(t)) => texts.push(serde_json::from_str(t.as_str()).unwrap()),
            Ok(Message::Binary(b)) => binaries.push(b.to_vec()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("websocket read: {e}"),
        }
    }
}

/// topic → (channel id, schema name) over every `advertise` message.
fn advertised(texts: &[serde_json::Value]) -> BTreeMap<String, (u64, String)> {
    let mut m = BTreeMap::new();
    for t in texts.iter().filter(|t| t["op"] == "advertise") {
        for c in t["channels"].as_array().unwrap() {
            m.insert(
                c["topic"].as_str().unwrap().to_string(),
                (
                    c["id"].as_u64().unwrap(),
                    c["schemaName"].as_str().unwrap().to_string(),
                ),
            );
        }
    }
    m
}

#[test]
fn a_websocket_client_sees_every_channel_and_the_latched_workspace() {
    let viz = LiveViz::start(VizOptions {
        websocket_port: Some(0),
        ..Default::default()
    })
    .unwrap();
    let port = viz.websocket_port().unwrap();
    assert_ne!(port, 0, "the bound port is reported");
    let (a, b, f) = (skeleton(0.0), skeleton(0.01), skeleton(0.005));
    let workspace = Workspace::default();
    viz.publish_workspace(&workspace);
    publish(&viz, 0.033, &a, &b, &f);

    assert!(
        connect_with(port, "foxglove.websocket.v1").is_err(),
        "SDK 0.30 speaks foxglove.sdk.v1 only"
    );
    let mut ws = connect(port);
    let (mut texts, mut bins) = (Vec::new(), Vec::new());
    let want = expected_channels();
    read_until(&mut ws, &mut texts, &mut bins, |t, _| {
        want.keys().all(|k| advertised(t).contains_key(k))
    });
    assert_eq!(texts[0]["op"], "serverInfo", "serverInfo comes first");
    assert_eq!(texts[0]["name"], "handover");
    let got = advertised(&texts);
    for (topic, schema) in &want {
        assert_eq!(&got[topic].1, schema, "schema of {topic}");
    }
    for t in texts.iter().filter(|t| t["op"] == "advertise") {
        for c in t["channels"].as_array().unwrap() {
            assert_eq!(c["encoding"], "protobuf", "{c}");
            assert!(!c["schema"].as_str().unwrap().is_empty());
        }
    }

    // A client that subscribes after the workspace was published still gets it (latched).
    let (ws_id, _) = got["/workspace"];
    let sub =
        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ws_id}]});
    ws.send(Message::text(sub.to_string())).unwrap();
    read_until(&mut ws, &mut texts, &mut bins, |_, b| !b.is_empty());
    let msg = &bins[0];
    assert_eq!(msg[0], 1, "opcode message data");
    assert_eq!(u32::from_le_bytes(msg[1..5].try_into().unwrap()), 7);
    let update = fg::SceneUpdate::decode(&msg[13..]).unwrap();
    let e = &update.entities[0];
    assert_eq!(e.id, "workspace");
    assert_eq!(e.spheres.len(), 1 + workspace.meeting_spheres.len());
    let os = &e.spheres[0];
    assert_eq!(
        os.size.as_ref().unwrap().x,
        2.0 * workspace.operational_sphere.radius_m
    );
    drop(ws);

    // Closing stops the server: the port no longer accepts connections.
    viz.close().unwrap();
    let refused = (0..50).any(|_| {
        std::thread::sleep(Duration::from_millis(20));
        TcpStream::connect(("127.0.0.1", port)).is_err()
    });
    assert!(refused, "port {port} still open after close");
}

#[test]
fn two_instances_in_one_process_do_not_share_channels() {
    let one = LiveViz::start(VizOptions {
        websocket_port: Some(0),
        ..Default::default()
    })
    .unwrap();
    let two = LiveViz::start(VizOptions {
        websocket_port: Some(0),
        ..Default::default()
    })
    .unwrap();
    assert_ne!(one.websocket_port(), two.websocket_port());
    let s = skeleton(0.0);
    one.publish_tick(&VizTick {
        stamp_s: 1.0,
        sensors: &[("only_in_one", &s)],
        ..Default::default()
    });
    let mut ws = connect(two.websocket_port().unwrap());
    let (mut texts, mut bins) = (Vec::new(), Vec::new());
    read_until(&mut ws, &mut texts, &mut bins, |t, _| {
        advertised(t).contains_key("/robot")
    });
    // Give a stray advertisement time to arrive, then check there is none.
    std::thread::sleep(Duration::from_millis(200));
    let _ = ws.read();
    assert!(!advertised(&texts).contains_key("/skeleton/only_in_one"));
    assert_eq!(one.topics().iter().map(|t| t.messages).sum::<u64>(), 5);
    assert!(two.topics().is_empty());
    // Dropping (without close) stops that server too, and leaves the other one running.
    let port_one = one.websocket_port().unwrap();
    drop(one);
    // The SDK stops its server on its own runtime: wait for it (at most 5 s; under load
    // the port can take a moment to close).
    let refused = (0..250).any(|_| {
        std::thread::sleep(Duration::from_millis(20));
        TcpStream::connect(("127.0.0.1", port_one)).is_err()
    });
    assert!(refused, "dropped server still open after 5 s");
    two.publish_tick(&VizTick::default());
    assert_eq!(two.topics().len(), 4, "tf, robot, target, status");
}

#[test]
fn live_viz_can_be_shared_between_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<LiveViz>();
}

#[test]
fn the_mcap_holds_the_same_channels_and_messages_at_the_stamped_time() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.mcap");
    let viz = LiveViz::start(VizOptions {
        mcap_path: Some(path.clone()),
        clock: VizClock::Stamp {
            epoch_ns: 5_000_000_000,
        },
        ..Default::default()
    })
    .unwrap();
    let (a, b, f) = (skeleton(0.0), skeleton(0.01), skeleton(0.005));
    viz.publish_workspace_at(&Workspace::default(), 0.0, Some(2));
    for k in 0..3 {
        publish(&viz, 0.5 * f64::from(k), &a, &b, &f);
    }
    viz.log_text(1.0, "done");
    viz.write_metadata("handover.test", BTreeMap::from([("k".into(), "v".into())]))
        .unwrap();
    let counts = viz.topics();
    viz.close().unwrap();
    // A second recording to the same path replaces the first.
    let again = LiveViz::start(VizOptions {
        mcap_path: Some(path.clone()),
        clock: VizClock::Stamp { epoch_ns: 0 },
        ..Default::default()
    })
    .unwrap();
    again.close().unwrap();
    let empty = std::fs::read(&path).unwrap();
    assert_eq!(
        mcap::Summary::read(&empty)
            .unwrap()
            .unwrap()
            .stats
            .unwrap()
            .message_count,
        0
    );
    // …and the first one, written again, is what the rest of the test reads.
    let viz = LiveViz::start(VizOptions {
        mcap_path: Some(path.clone()),
        clock: VizClock::Stamp {
            epoch_ns: 5_000_000_000,
        },
        ..Default::default()
    })
    .unwrap();
    viz.publish_workspace_at(&Workspace::default(), 0.0, Some(2));
    for k in 0..3 {
        publish(&viz, 0.5 * f64::from(k), &a, &b, &f);
    }
    viz.log_text(1.0, "done");
    viz.close().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let mut seen: BTreeMap<String, (String, String, u64)> = BTreeMap::new();
    let mut robot_times = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        let e = seen.entry(m.channel.topic.clone()).or_insert((
            schema.name.clone(),
            m.channel.message_encoding.clone(),
            0,
        ));
        e.2 += 1;
        assert_eq!(m.log_time, m.publish_time);
        match m.channel.topic.as_str() {
            "/robot" => {
                robot_times.push(m.log_time);
                let u = fg::SceneUpdate::decode(&m.data[..]).unwrap();
                let line = &u.entities[0].lines[0];
                let pts: Vec<[f64; 3]> = line.points.iter().map(|p| [p.x, p.y, p.z]).collect();
                assert_eq!(
                    pts,
                    LINKS.to_vec(),
                    "the line strip runs through the link origins"
                );
                let ts = u.entities[0].timestamp.unwrap();
                assert_eq!(ts.total_nanos(), m.log_time, "timestamp = log time");
            }
            "/skeleton/fused" => {
                let u = fg::SceneUpdate::decode(&m.data[..]).unwrap();
                let line = &u.entities[0].lines[0];
                assert_eq!(line.indices.len(), 2 * handover_core::KINECT_V2_BONES.len());
                assert_eq!(line.points.len(), BodyJoint::COUNT);
                assert_eq!(u.entities[0].spheres.len(), 3, "head and hands");
            }
            "/workspace" => {
                let u = fg::SceneUpdate::decode(&m.data[..]).unwrap();
                let a: Vec<f64> = u.entities[0]
                    .spheres
                    .iter()
                    .map(|s| s.color.unwrap().a)
                    .collect();
                assert_eq!(
                    a,
                    [0.15, 0.2, 0.2, 0.4, 0.2],
                    "V_OS, then V_MP 1-4 with 3 active"
                );
            }
            _ => {}
        }
    }
    assert_eq!(robot_times, [5_000_000_000, 5_500_000_000, 6_000_000_000]);
    let mut want = expected_channels();
    assert_eq!(
        seen.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    for (topic, (schema, enc, n)) in &seen {
        assert_eq!(schema, &want.remove(topic).unwrap(), "{topic}");
        assert_eq!(enc, "protobuf");
        let c = counts.iter().find(|c| &c.topic == topic).unwrap();
        assert_eq!(*n, c.messages, "{topic}: file and counter agree");
        let expect = match topic.as_str() {
            "/workspace" | "/log" => 1,
            _ => 3,
        };
        assert_eq!(*n, expect, "{topic}");
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 3 * 8 + 2);
}

#[test]
fn a_port_in_use_is_a_clear_error() {
    let first = LiveViz::start(VizOptions {
        websocket_port: Some(0),
        ..Default::default()
    })
    .unwrap();
    let port = first.websocket_port().unwrap();
    let err = LiveViz::start(VizOptions {
        websocket_port: Some(port),
        ..Default::default()
    })
    .unwrap_err();
    let text = err.to_string();
    assert!(text.contains(&format!("127.0.0.1:{port}")), "{text}");
    let bad = LiveViz::start(VizOptions {
        mcap_path: Some("/nonexistent-dir/x.mcap".into()),
        ..Default::default()
    })
    .unwrap_err();
    assert!(bad.to_string().contains("/nonexistent-dir/x.mcap"), "{bad}");
}

#[test]
fn an_untracked_joint_takes_its_bones_with_it() {
    use handover_viz::scene;
    let mut s = skeleton(0.0);
    let ts = fg::Timestamp::new(1, 0);
    let full = scene::skeleton_entity("x", ts, &s, scene::palette::HUMAN);
    s.states[BodyJoint::ElbowRight.index()] = TrackingState::NotTracked;
    s.positions[BodyJoint::HandLeft.index()].x = f64::NAN;
    let cut = scene::skeleton_entity("x", ts, &s, scene::palette::HUMAN);
    let incident = |j: BodyJoint| {
        handover_core::KINECT_V2_BONES
            .iter()
            .filter(|(a, b)| *a == j || *b == j)
            .count()
    };
    let bones = |e: &fg::SceneEntity| e.lines[0].indices.len() / 2;
    assert_eq!(
        bones(&full) - bones(&cut),
        incident(BodyJoint::ElbowRight) + incident(BodyJoint::HandLeft)
    );
    assert_eq!(cut.lines[0].points.len(), BodyJoint::COUNT - 2);
    assert_eq!(cut.spheres.len(), 2, "head and the right hand");
    // Every index points at a vertex.
    let n = cut.lines[0].points.len() as u32;
    assert!(cut.lines[0].indices.iter().all(|i| *i < n));
}
