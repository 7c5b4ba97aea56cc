//! End-to-end checks of the report on synthetic runs: every file is written, has the right
//! size and series count, the page is offline, and the replay reads back.

use std::collections::BTreeMap;
use std::path::Path;

use handover_core::Workspace;
use handover_report::synthetic::{
    SPEED_FACTORS, SyntheticSpec, synthetic_experiment, synthetic_meta, synthetic_run,
};
use handover_report::{
    Camera, FigureKind, REPLAY_TOPICS, RenderOptions, ReportError, ReportMeta, base64, key_moments,
    render_all, write_replay,
};
use handover_results::RunResult;

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    (w, h)
}

/// Width, height, frame count and the sum of the frame delays (1/100 s) of a GIF (walks the
/// block structure).
fn gif_info(b: &[u8]) -> (u32, u32, usize, u64) {
    assert!(
        b.starts_with(b"GIF89a") || b.starts_with(b"GIF87a"),
        "not a GIF"
    );
    let w = u32::from(u16::from_le_bytes([b[6], b[7]]));
    let h = u32::from(u16::from_le_bytes([b[8], b[9]]));
    let mut i = 13;
    if b[10] & 0x80 != 0 {
        i += 3 << ((b[10] & 7) + 1);
    }
    let skip_sub_blocks = |mut i: usize| {
        while b[i] != 0 {
            i += usize::from(b[i]) + 1;
        }
        i + 1
    };
    let mut frames = 0;
    let mut delay_cs = 0;
    loop {
        match b[i] {
            0x21 => {
                if b[i + 1] == 0xF9 {
                    delay_cs += u64::from(u16::from_le_bytes([b[i + 4], b[i + 5]]));
                }
                i = skip_sub_blocks(i + 2)
            }
            0x2C => {
                frames += 1;
                let packed = b[i + 9];
                i += 10;
                if packed & 0x80 != 0 {
                    i += 3 << ((packed & 7) + 1);
                }
                i = skip_sub_blocks(i + 1);
            }
            0x3B => break,
            other => panic!("unexpected GIF block 0x{other:02x} at {i}"),
        }
    }
    (w, h, frames, delay_cs)
}

fn refs(runs: &[RunResult]) -> Vec<&RunResult> {
    runs.iter().collect()
}

/// The tables of `runs` as the command line computes them (`handover_results`), at test
/// sizes, with a scenario text that must be shown escaped.
fn small_meta(workspace: &Workspace, runs: &[RunResult]) -> ReportMeta {
    ReportMeta {
        title: "test report".into(),
        scenario_toml: "[workspace]\nhand_stop_distance_m = 0.1 # <escaped & shown>\n".into(),
        ..synthetic_meta(
            workspace,
            &SyntheticSpec::quick(),
            runs,
            RenderOptions::small(),
        )
    }
}

#[test]
fn render_all_writes_every_file_with_the_expected_content() {
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let runs = synthetic_experiment(&ws, &SyntheticSpec::quick());
    assert_eq!(runs.len(), 20);
    let v = refs(&runs);
    let files = render_all(dir.path(), &ws, &v, &small_meta(&ws, &runs)).unwrap();

    let by_id: BTreeMap<&str, _> = files.figures.iter().map(|f| (f.id.as_str(), f)).collect();
    let expected_ids = [
        "fig9b_distance_time",
        "fig9c_distance_normalised",
        "fig9d_paths",
        "fig9e_hand_over_positions",
        "table2_timing",
        "fig4_scene",
        "fig9a_test1",
        "fig9a_test2",
        "fig9a_test3",
        "fig9a_test4",
        "anim_test1",
        "anim_test2",
        "anim_test3",
        "anim_test4",
    ];
    for id in expected_ids {
        assert!(by_id.contains_key(id), "missing figure {id}");
    }
    assert_eq!(files.figures.len(), expected_ids.len());

    // Every raster exists with the recorded size; every SVG is an SVG document.
    for f in &files.figures {
        let bytes = std::fs::read(&f.raster).unwrap();
        assert!(bytes.len() > 1000, "{} is nearly empty", f.id);
        match f.kind {
            FigureKind::Animation => {
                let (w, h, frames, delay_cs) = gif_info(&bytes);
                assert_eq!((w, h), f.size_px, "{}", f.id);
                assert_eq!(frames, f.frames, "{}", f.id);
                assert!(frames >= 5, "{}: only {frames} frames", f.id);
                // Real time: the delays sum to the shown run's duration within one frame.
                let test = f.id.strip_prefix("anim_").unwrap();
                let run = v
                    .iter()
                    .find(|r| r.test == test && r.speed_factor == 1.0)
                    .unwrap();
                let d = run.ticks.last().unwrap().t_s - run.ticks[0].t_s;
                let played = delay_cs as f64 / 100.0;
                assert!(
                    (played - d).abs() < d / frames as f64,
                    "{}: plays {played} s for a {d} s run",
                    f.id
                );
            }
            _ => {
                assert_eq!(png_size(&bytes), f.size_px, "{}", f.id);
                let svg = std::fs::read_to_string(f.svg.as_ref().unwrap()).unwrap();
                assert!(
                    svg.trim_start().starts_with("<svg") || svg.contains("<svg "),
                    "{}",
                    f.id
                );
                assert!(svg.trim_end().ends_with("</svg>"), "{}", f.id);
                assert_eq!(
                    svg.matches('<').count(),
                    svg.matches('>').count(),
                    "{}",
                    f.id
                );
            }
        }
    }

    // Series counts: one curve per test at the original speed, one per run, two paths and
    // two markers per run, one bar group per timing stage.
    assert_eq!(by_id["fig9b_distance_time"].series, 4);
    assert_eq!(by_id["fig9c_distance_normalised"].series, 20);
    assert_eq!(by_id["fig9d_paths"].series, 40);
    let with_hand_over = v
        .iter()
        .filter(|r| r.metrics.hand_over_time_s.is_some())
        .count();
    assert!(
        with_hand_over >= 16,
        "only {with_hand_over} synthetic runs reach the hand-over"
    );
    assert_eq!(
        by_id["fig9e_hand_over_positions"].series,
        2 * with_hand_over
    );
    assert_eq!(by_id["table2_timing"].series, 5);
    assert_eq!(by_id["fig9a_test1"].size_px, (3 * 320, 240));

    // The SVGs carry the series labels.
    let svg = |id: &str| std::fs::read_to_string(by_id[id].svg.as_ref().unwrap()).unwrap();
    let b = svg("fig9b_distance_time");
    for t in 1..=4 {
        assert!(b.contains(&format!("test {t}")), "fig9b lacks test {t}");
    }
    let c = svg("fig9c_distance_normalised");
    for f in SPEED_FACTORS {
        assert_eq!(
            c.matches(&format!("{f:.1} T: ")).count(),
            4,
            "fig9c legend for {f}"
        );
    }
    assert_eq!(
        c.matches("bar under R_H: waiting (hand stop → hand-over)")
            .count(),
        4,
        "one waiting-bar legend entry per panel"
    );
    assert!(c.contains("t/T, five speeds"));
    assert!(
        by_id["fig9c_distance_normalised"]
            .caption
            .contains("for the five speeds")
    );
    assert!(svg("table2_timing").contains("paper: 5 ms"));

    // The page: every figure embedded, nothing from the network, the self-check script.
    let html = std::fs::read_to_string(&files.html).unwrap();
    for id in expected_ids {
        assert!(
            html.contains(&format!("data-id=\"{id}\"")),
            "page lacks {id}"
        );
    }
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "page references the network"
    );
    assert_eq!(html.matches("<img ").count(), expected_ids.len());
    assert_eq!(
        html.matches("src=\"data:image/").count(),
        expected_ids.len()
    );
    assert!(html.contains("data-report-ok"));
    assert!(html.contains("naturalWidth"));
    assert!(
        html.contains("&lt;escaped &amp; shown&gt;"),
        "scenario TOML is shown escaped"
    );
    // The findings as given, each with its verdict.
    let meta = small_meta(&ws, &runs);
    assert!(!meta.findings.is_empty());
    for f in &meta.findings {
        let row = format!(
            "<tr id=\"finding-{id}\"><td>{id}</td><td style=\"text-align:left\">{}</td><td style=\"text-align:left\">{} ",
            handover_report::escape(&f.claim),
            handover_report::escape(&f.paper.text),
            id = f.id
        );
        assert!(html.contains(&row), "page lacks the finding row {row}");
        let ours = format!(
            "<td style=\"text-align:left\">{}</td>",
            handover_report::escape(&f.ours)
        );
        assert!(html.contains(&ours), "page lacks ours of {}", f.id);
        assert!(
            html.contains(&format!(">{}</td></tr>", f.verdict.as_str())),
            "page lacks the verdict of {}",
            f.id
        );
    }
    assert!(html.contains("the hand-over happens in every test at the distance R_H"));
    // The metrics table as given.
    for h in &meta.metrics.headers {
        assert!(
            html.contains(&format!("<th>{}</th>", handover_report::escape(h))),
            "{h}"
        );
    }

    // The manifest.
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("report_files.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        manifest["figures"].as_array().unwrap().len(),
        expected_ids.len()
    );
    assert!(files.mcap.exists());
}

#[test]
fn relative_mode_references_files_beside_the_page() {
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let spec = SyntheticSpec::quick();
    let runs = vec![
        synthetic_run(&ws, 2, 1.0, &spec),
        synthetic_run(&ws, 2, 0.6, &spec),
    ];
    let v = refs(&runs);
    let mut meta = small_meta(&ws, &runs);
    meta.render.embed_images = false;
    meta.render.write_svg = false;
    let files = render_all(dir.path(), &ws, &v, &meta).unwrap();
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(!html.contains("data:image/"));
    let mut n = 0;
    for part in html.split("src=\"").skip(1) {
        let name = &part[..part.find('"').unwrap()];
        assert!(
            dir.path().join(name).is_file(),
            "{name} is not beside the page"
        );
        n += 1;
    }
    assert_eq!(n, files.figures.len());
    assert!(files.figures.iter().all(|f| f.svg.is_none()));
    // Test 2 only: one curve in 9(b), two in 9(c).
    let series: BTreeMap<&str, usize> = files
        .figures
        .iter()
        .map(|f| (f.id.as_str(), f.series))
        .collect();
    assert_eq!(series["fig9b_distance_time"], 1);
    assert_eq!(series["fig9c_distance_normalised"], 2);
    let caption = |id: &str| &files.figures.iter().find(|f| f.id == id).unwrap().caption;
    assert!(caption("fig9c_distance_normalised").contains("for the two speeds"));
    assert!(!caption("fig9c_distance_normalised").contains("five"));
}

#[test]
fn the_runs_warnings_are_listed_once_in_the_findings_section() {
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let spec = SyntheticSpec::quick();
    let mut runs = vec![
        synthetic_run(&ws, 2, 1.0, &spec),
        synthetic_run(&ws, 2, 0.6, &spec),
    ];
    let placement =
        "test2: the reach cannot get to the meeting point <by a horizontal placement> & more";
    runs[0].warnings = vec![placement.to_owned()];
    runs[1].warnings = vec![placement.to_owned(), "test2 at 0.6 T: another".to_owned()];
    let v = refs(&runs);
    let mut meta = small_meta(&ws, &runs);
    meta.render.embed_images = false;
    meta.render.write_svg = false;
    let files = render_all(dir.path(), &ws, &v, &meta).unwrap();
    let html = std::fs::read_to_string(&files.html).unwrap();
    let start = html.find("<section id=\"findings\">").unwrap();
    let end = start + html[start..].find("</section>").unwrap();
    let section = &html[start..end];
    let escaped = handover_report::escape(placement);
    assert_eq!(html.matches(&escaped).count(), 1, "shown once, escaped");
    assert!(section.contains(&format!("<li>{escaped}</li>")));
    assert!(section.contains("<li>test2 at 0.6 T: another</li>"));
    assert!(section.contains("<h3>Warnings (2)</h3>"), "{section}");
    // Right after the findings table, and no table before the findings.
    let table_end = section.find("</table>").unwrap();
    assert!(section.find("id=\"warnings\"").unwrap() > table_end);
    assert!(!html[..start].contains("<table"));
    // Without warnings: no list.
    for r in &mut runs {
        r.warnings.clear();
    }
    let v = refs(&runs);
    let files = render_all(dir.path(), &ws, &v, &meta).unwrap();
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(!html.contains("id=\"warnings\""));
}

#[test]
fn two_tests_at_one_meeting_point_get_their_own_panels_and_files() {
    // A scenario of two tests at the same meeting point (V_MP 2): the default test 2 and a
    // second test named like the quick scenario's recorded one.
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let spec = SyntheticSpec::quick();
    let mut runs = Vec::new();
    for (index, name) in [(1, "test2"), (2, "kth_giver")] {
        for f in [0.6, 1.0] {
            let mut r = synthetic_run(&ws, 2, f, &spec);
            r.test = name.into();
            r.test_index = index;
            r.name = format!("{name}_x{f}");
            runs.push(r);
        }
    }
    assert!(runs.iter().all(|r| r.meeting_point == 2));
    let v = refs(&runs);
    let panels = handover_report::fig9c_panels(&v, ws.hand_stop_distance_m);
    assert_eq!(panels.len(), 2);
    assert_eq!(panels[0].test, "test2");
    assert_eq!(panels[1].test, "kth_giver");
    assert!(panels.iter().all(|p| p.curves.len() == 2));
    let mut meta = small_meta(&ws, &runs);
    meta.render.write_svg = false;
    let files = render_all(dir.path(), &ws, &v, &meta).unwrap();
    for name in [
        "fig9a_test2.png",
        "fig9a_kth_giver.png",
        "anim_test2.gif",
        "anim_kth_giver.gif",
    ] {
        assert!(dir.path().join(name).is_file(), "{name} missing");
    }
    let ids: Vec<&str> = files.figures.iter().map(|f| f.id.as_str()).collect();
    assert!(
        ids.contains(&"anim_kth_giver") && ids.contains(&"anim_test2"),
        "{ids:?}"
    );
    assert_eq!(
        files
            .figures
            .iter()
            .find(|f| f.id == "fig9c_distance_normalised")
            .unwrap()
            .series,
        4
    );
}

#[test]
fn replay_reads_back_with_topics_schemas_and_counts() {
    use foxglove::Decode;
    use foxglove::messages as fg;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("replay.mcap");
    let ws = Workspace::default();
    let spec = SyntheticSpec::quick();
    let runs = vec![
        synthetic_run(&ws, 1, 1.0, &spec),
        synthetic_run(&ws, 3, 1.6, &spec),
    ];
    let v = refs(&runs);
    write_replay(&ws, &v[..1], &path).unwrap();
    // A second replay into the same file replaces it (a re-run into the same directory).
    let summary = write_replay(&ws, &v, &path).unwrap();
    let ticks: u64 = runs.iter().map(|r| r.ticks.len() as u64).sum();

    let bytes = std::fs::read(&path).unwrap();
    let mut counts: BTreeMap<String, (String, String, String, u64)> = BTreeMap::new();
    let mut last_log_time = 0;
    let mut first_robot: Option<(u64, fg::SceneUpdate)> = None;
    let mut first_status: Option<(u64, Vec<u8>)> = None;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let e = counts.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                schema.encoding.clone(),
                m.channel.message_encoding.clone(),
                0,
            )
        });
        e.3 += 1;
        assert_eq!(m.log_time, m.publish_time);
        assert!(m.log_time >= last_log_time, "messages in time order");
        last_log_time = m.log_time;
        if m.channel.topic == "/robot" && first_robot.is_none() {
            first_robot = Some((m.log_time, fg::SceneUpdate::decode(&m.data[..]).unwrap()));
        }
        if m.channel.topic == "/status" && first_status.is_none() {
            first_status = Some((m.log_time, m.data.to_vec()));
        }
    }
    for topic in REPLAY_TOPICS {
        assert!(counts.contains_key(topic), "missing {topic}");
    }
    assert!(counts.contains_key("/skeleton/sensor_a") && counts.contains_key("/skeleton/sensor_b"));
    for (topic, (schema, enc, menc, n)) in &counts {
        // Foxglove's built-in schemas, protobuf-encoded (the SDK's own descriptors).
        assert_eq!(enc, "protobuf", "{topic}");
        assert_eq!(menc, "protobuf", "{topic}");
        let per_tick = !matches!(topic.as_str(), "/log" | "/workspace");
        if per_tick {
            assert_eq!(*n, ticks, "{topic} has one message per tick");
        }
        let want = match topic.as_str() {
            "/tf" => "foxglove.FrameTransforms",
            "/joint_states" => "foxglove.JointStates",
            "/status" => "handoverstatus.HandoverStatus",
            "/log" => "foxglove.Log",
            _ => "foxglove.SceneUpdate",
        };
        assert_eq!(schema, want, "{topic}");
    }
    assert_eq!(counts["/log"].3, 2, "one /log line per run");
    assert!(counts["/workspace"].3 >= 2);
    assert_eq!(summary.messages, counts.values().map(|c| c.3).sum::<u64>());
    for (topic, schema, n) in &summary.topics {
        assert_eq!((schema, *n), (&counts[topic].0, counts[topic].3), "{topic}");
    }
    assert_eq!(summary.run_offsets_ns.len(), 2);
    assert!(summary.run_offsets_ns[1].1 > summary.run_offsets_ns[0].1);
    let meta = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(meta.metadata_indexes.len(), 1);
    assert_eq!(meta.metadata_indexes[0].name, "handover.runs");

    // The robot is a line strip through the link origins in the world frame, logged at the
    // simulated time of the first tick, with that time in its timestamp.
    let (log_time, robot) = first_robot.unwrap();
    let t0 = &runs[0].ticks[0];
    assert_eq!(log_time, (t0.t_s * 1e9).round() as u64);
    let entity = &robot.entities[0];
    assert_eq!(entity.frame_id, "world");
    assert_eq!(entity.timestamp.unwrap().total_nanos(), log_time);
    let pts: Vec<[f64; 3]> = entity.lines[0]
        .points
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    let links: Vec<[f64; 3]> = t0
        .link_origins_in_world
        .iter()
        .map(|p| [p.x, p.y, p.z])
        .collect();
    assert_eq!(pts, links);
    assert_eq!(entity.spheres.len(), links.len(), "one sphere per joint");
    // The status carries the tick's status and phase as text.
    let (status_time, status) = first_status.unwrap();
    assert_eq!(status_time, log_time);
    let text = String::from_utf8_lossy(&status);
    assert!(
        text.contains(t0.status.name()) && text.contains(t0.phase.name()),
        "{text}"
    );
}

#[test]
fn bad_input_is_an_error_naming_the_file_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let meta = small_meta(&ws, &[]);
    match render_all(dir.path(), &ws, &[], &meta) {
        Err(ReportError::InvalidInput { .. }) => {}
        other => panic!("expected InvalidInput, got {other:?}"),
    }
    let run = synthetic_run(&ws, 1, 1.0, &SyntheticSpec::quick());
    let mut empty = run.clone();
    empty.ticks.clear();
    let err = render_all(dir.path(), &ws, &[&empty], &meta).unwrap_err();
    assert!(err.to_string().contains("no ticks"), "{err}");
    let mut nan_ws = ws.clone();
    nan_ws.operational_sphere.radius_m = f64::NAN;
    let err = write_replay(&nan_ws, &[&run], &dir.path().join("x.mcap")).unwrap_err();
    assert!(err.to_string().contains("x.mcap"), "{err}");
    let err = handover_report::fig9b_distance_vs_time(
        &ws,
        &[&synthetic_run(&ws, 1, 0.6, &SyntheticSpec::quick())],
        &dir.path().join("b.png"),
        None,
        (300, 200),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("b.png") && err.to_string().contains("original speed"),
        "{err}"
    );
}

#[test]
fn events_of_a_synthetic_run_are_consistent() {
    let ws = Workspace::default();
    let run = synthetic_run(&ws, 1, 1.0, &SyntheticSpec::quick());
    // The events come from the run's metrics (handover_results::compute_metrics).
    let m = &run.metrics;
    let enter = m.hand_enters_os_time_s.unwrap();
    let ho = m.hand_over_time_s.unwrap();
    assert!(enter > 0.0 && enter < m.hand_stop_time_s && m.hand_stop_time_s <= ho);
    assert!(m.waiting_time_s.unwrap() >= 0.0);
    approx::assert_abs_diff_eq!(
        m.hand_over_distance_m.unwrap(),
        ws.hand_stop_distance_m,
        epsilon = 0.01
    );
    assert!(m.max_tcp_speed_m_s <= 0.25 + 1e-12);
    let moments = key_moments(&run);
    assert_eq!(moments.len(), 3);
    assert!(moments[0].1 < moments[1].1 && moments[1].1 < moments[2].1);
}

#[test]
fn camera_puts_the_person_right_and_z_up() {
    let cam = Camera::default();
    let (u_person, _, _) = cam.project([1.0, 0.0, 0.0]);
    let (_, v_up, _) = cam.project([0.0, 0.0, 1.0]);
    let (u0, v0, _) = cam.project([0.0, 0.0, 0.0]);
    assert!(u_person > u0 + 0.5, "the person (+x) is on the right");
    approx::assert_abs_diff_eq!(v_up - v0, 20f64.to_radians().cos(), epsilon = 1e-12);
}

#[test]
fn base64_matches_rfc4648() {
    assert_eq!(base64(b""), "");
    assert_eq!(base64(b"f"), "Zg==");
    assert_eq!(base64(b"fo"), "Zm8=");
    assert_eq!(base64(b"foo"), "Zm9v");
    assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
}

#[test]
fn single_figures_can_be_drawn_alone() {
    let dir = tempfile::tempdir().unwrap();
    let ws = Workspace::default();
    let run = synthetic_run(&ws, 4, 1.3, &SyntheticSpec::quick());
    let v = [&run];
    let p = |n: &str| dir.path().join(n);
    assert_eq!(
        handover_report::fig9d_paths(&ws, &v, &p("d.png"), Some(&p("d.svg")), (400, 300)).unwrap(),
        2
    );
    assert_eq!(
        handover_report::fig9e_hand_over_positions(&ws, &v, &p("e.png"), None, (400, 300)).unwrap(),
        2
    );
    let frames =
        handover_report::scene_animation(&ws, v[0], Camera::default(), &p("a.gif"), (200, 150), 6)
            .unwrap();
    let (w, h, n, delay_cs) = gif_info(&std::fs::read(p("a.gif")).unwrap());
    assert_eq!((w, h, n), (200, 150, frames));
    let d = run.ticks.last().unwrap().t_s - run.ticks[0].t_s;
    assert!(
        (delay_cs as f64 / 100.0 - d).abs() <= 0.005 + 1e-9,
        "{delay_cs} cs for {d} s"
    );
    assert_eq!(png_size(&std::fs::read(p("d.png")).unwrap()), (400, 300));
    assert!(Path::new(&p("d.svg")).is_file());
}
