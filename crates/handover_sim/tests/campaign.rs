//! Fault campaigns (`handover_sim::campaign`): the spec and its errors, the case order, the
//! seeds and offsets, determinism, and that a shift really moves where the hand ends.

use handover_sim::{Campaign, CampaignSpec, SimError, campaign_summary, runs_csv};

fn spec(text: &str) -> CampaignSpec {
    CampaignSpec::from_toml_str(text, "test.toml").unwrap()
}

fn spec_err(text: &str) -> String {
    match CampaignSpec::from_toml_str(text, "bad.toml") {
        Ok(s) => panic!("accepted: {s:?}"),
        Err(e) => {
            assert!(
                matches!(e, SimError::Spec { .. } | SimError::SpecToml { .. }),
                "{e:?}"
            );
            chain(&e)
        }
    }
}

/// The error and its sources, as `handover` prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    s
}

const CELLS: &str = r#"
[[cells]]
name = "none"
[[cells]]
name = "blind_b"
[cells.faults.sensor_b]
blind = true
"#;

#[test]
fn a_spec_parses_with_defaults_and_round_trips() {
    let s = spec(CELLS);
    assert_eq!(s.scenario, "embedded");
    assert_eq!((s.seeds.start, s.seeds.count), (0, 1));
    assert!(s.tests.is_empty() && s.speed_factors.is_empty());
    assert_eq!(s.random.person_offset_m, [0.0, 0.0]);
    assert_eq!(s.cells.len(), 2);
    assert!(s.cells[1].faults.sensor_b.blind);
    assert_eq!(s.origin, "test.toml");
    let back = CampaignSpec::from_toml_str(&s.to_toml_string().unwrap(), "test.toml").unwrap();
    assert_eq!(back, s);
    // The sample spec parses.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/sweeps/faults.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let sample = CampaignSpec::from_toml_str(&text, path).unwrap();
    assert!(sample.cells.len() >= 2);
    assert_eq!(sample.cells[0].name, "none");
    assert!(sample.cells[0].faults.is_empty());
}

#[test]
fn bad_specs_are_refused_naming_the_file_and_key() {
    for (text, key) in [
        ("cells = []", "cells"),
        ("seeds = { start = 0, count = 0 }\n", "seeds.count"),
        (
            "seeds = { start = 18446744073709551615, count = 2 }\n",
            "seeds",
        ),
        ("speed_factors = [1.0, -1.0]\n", "speed_factors[1]"),
        ("speed_factors = [1.0, 1.0]\n", "speed_factors[1]"),
        ("tests = [\"mj1\", \"mj1\"]\n", "tests[1]"),
        (
            "[random]\nperson_offset_m = [0.05, 0.25]\n",
            "random.person_offset_m[1]",
        ),
        (
            "[random]\nmeeting_point_offset_m = -0.01\n",
            "random.meeting_point_offset_m",
        ),
        (
            "[random]\nmeeting_point_offset_m = nan\n",
            "random.meeting_point_offset_m",
        ),
        ("seeds = { start = 0, count = 600000 }\n", "seeds.count"),
    ] {
        let e = spec_err(&format!("{text}\n{CELLS}"));
        assert!(e.contains("bad.toml") && e.contains(key), "{key}: {e}");
    }
    for (cells, key) in [
        ("[[cells]]\nname = \"\"\n", "cells[0].name"),
        ("[[cells]]\nname = \"a/b\"\n", "cells[0].name"),
        (
            "[[cells]]\nname = \"a\"\n[[cells]]\nname = \"a\"\n",
            "cells[1].name",
        ),
        (
            "[[cells]]\nname = \"a\"\n[cells.faults.sensor_b]\nlatency_s = 5.0\n",
            "cells[0] ('a'): faults.sensor_b.latency_s",
        ),
        (
            "[[cells]]\nname = \"a\"\n[cells.faults.sensor_c]\nblind = true\n",
            "sensor_c",
        ),
        ("[[cells]]\nname = \"a\"\nfault = 1\n", "fault"),
    ] {
        let e = spec_err(cells);
        assert!(e.contains("bad.toml") && e.contains(key), "{key}: {e}");
    }
    // Unknown top-level keys and a missing `cells`.
    let e = spec_err(&format!("seed = 3\n{CELLS}"));
    assert!(e.contains("seed"), "{e}");
    let e = spec_err("scenario = \"embedded\"\n");
    assert!(e.contains("cells"), "{e}");
}

#[test]
fn the_scenario_side_is_checked_by_campaign_new() {
    let e =
        Campaign::new(spec(&format!("tests = [\"mj1\", \"nope\"]\n{CELLS}")), None).unwrap_err();
    let e = chain(&e);
    assert!(
        e.contains("test.toml") && e.contains("tests[1]") && e.contains("nope"),
        "{e}"
    );
    // 2 cells × 62,500 seeds × 8 tests × 5 speeds = 5,000,000 cases.
    let s = spec(&format!("seeds = {{ start = 0, count = 62500 }}\n{CELLS}"));
    let e = chain(&s.count_cases(None).unwrap_err());
    assert!(e.contains("seeds.count"), "{e}");
    let e = chain(&Campaign::new(s, None).unwrap_err());
    assert!(e.contains("5000000 cases"), "{e}");
    let e = Campaign::new(
        spec("scenario = \"missing.toml\"\n[[cells]]\nname = \"a\"\n"),
        None,
    )
    .unwrap_err();
    let e = chain(&e);
    assert!(e.contains("test.toml") && e.contains("missing.toml"), "{e}");
    // Faults on a scenario with ideal sensing.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ideal.toml"), "sensing = \"ideal\"\n").unwrap();
    let e = Campaign::new(
        spec(&format!("scenario = \"ideal.toml\"\n{CELLS}")),
        Some(dir.path()),
    )
    .unwrap_err();
    let e = chain(&e);
    assert!(e.contains("cells[1].faults") && e.contains("ideal"), "{e}");
}

#[test]
fn cases_nest_cells_seeds_tests_speeds() {
    let s = spec(&format!(
        "seeds = {{ start = 5, count = 3 }}\ntests = [\"mj3\", \"test2\"]\nspeed_factors = [1.3, 0.6]\n{CELLS}"
    ));
    assert_eq!(s.count_cases(None).unwrap(), 2 * 3 * 2 * 2);
    let c = Campaign::new(s, None).unwrap();
    assert_eq!(c.cases(), 24);
    let tests: Vec<&str> = c
        .prepared()
        .scenario
        .tests
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    assert_eq!(tests, ["mj3", "test2"], "spec order");
    assert_eq!(c.prepared().scenario.speed_factors, [1.3, 0.6]);
    assert!(c.prepared().scenario.faults.is_empty());
    let mut k = 0;
    for cell in 0..2 {
        for seed in 5..8 {
            for test in 0..2 {
                for speed in 0..2 {
                    let case = c.case(k).unwrap();
                    assert_eq!(
                        (case.index, case.cell, case.seed, case.test, case.speed),
                        (k, cell, seed, test, speed)
                    );
                    k += 1;
                }
            }
        }
    }
    assert!(c.case(24).is_none());
    assert!(c.run_case(24).is_err());
    // Shards partition the cases.
    let mut all: Vec<usize> = (1..=5)
        .flat_map(|i| c.shard_cases(Some((i, 5))).unwrap())
        .collect();
    assert_eq!(c.shard_cases(Some((2, 5))).unwrap(), [1, 6, 11, 16, 21]);
    all.sort_unstable();
    assert_eq!(all, (0..24).collect::<Vec<_>>());
    assert!(c.shard_cases(Some((0, 5))).is_err());
    assert!(c.shard_cases(Some((6, 5))).is_err());
}

#[test]
fn offsets_are_bounded_reproducible_and_paired_across_cells_and_speeds() {
    let text = format!(
        "seeds = {{ start = 0, count = 100 }}\ntests = [\"mj1\", \"mj2\"]\nspeed_factors = [0.6, 1.0]\n[random]\nperson_offset_m = [0.2, 0.05]\nmeeting_point_offset_m = 0.1\n{CELLS}"
    );
    let a = Campaign::new(spec(&text), None).unwrap();
    let b = Campaign::new(spec(&text), None).unwrap();
    assert_eq!(a.cases(), 2 * 100 * 2 * 2);
    let per_cell = a.cases() / 2;
    let (mut max_x, mut max_y, mut max_mp) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..a.cases() {
        let c = a.case(k).unwrap();
        assert_eq!(Some(&c), b.case(k).as_ref(), "case {k} reproducible");
        let [x, y] = c.person_offset_m;
        assert!(x.abs() <= 0.2 && y.abs() <= 0.05, "{c:?}");
        assert!(
            c.meeting_point_offset_m.iter().all(|m| m.abs() <= 0.1),
            "{c:?}"
        );
        max_x = max_x.max(x.abs());
        max_y = max_y.max(y.abs());
        max_mp = c
            .meeting_point_offset_m
            .iter()
            .fold(max_mp, |m, v| m.max(v.abs()));
        // The other cell's case of the same seed, test and speed: same person, same noise.
        let other = a.case((k + per_cell) % a.cases()).unwrap();
        assert_eq!(other.person_offset_m, c.person_offset_m);
        assert_eq!(other.meeting_point_offset_m, c.meeting_point_offset_m);
        assert_eq!(other.run_seed, c.run_seed);
        // The other speed: same place, another sensor stream.
        let speed = a.case(k ^ 1).unwrap();
        assert_eq!(speed.person_offset_m, c.person_offset_m);
        assert_ne!(speed.run_seed, c.run_seed);
        // The other test: another place.
        let test = a.case(k ^ 2).unwrap();
        assert_ne!(test.person_offset_m, c.person_offset_m);
    }
    // The draws fill their ranges (uniform, not stuck at 0).
    assert!(
        max_x > 0.15 && max_y > 0.035 && max_mp > 0.08,
        "{max_x} {max_y} {max_mp}"
    );
    // Seeds differ.
    assert_ne!(
        a.case(0).unwrap().person_offset_m,
        a.case(4).unwrap().person_offset_m
    );
    // Without [random] there is no shift.
    let none = Campaign::new(spec(CELLS), None).unwrap();
    for k in 0..none.cases() {
        let c = none.case(k).unwrap();
        assert_eq!(c.total_offset_m(), handover_core::Vector3::zeros());
    }
}

#[test]
fn the_shift_moves_where_the_hand_ends() {
    let base = "tests = [\"mj2\", \"test2\"]\nspeed_factors = [1.0]\nseeds = { start = 0, count = 40 }\n[[cells]]\nname = \"none\"\n";
    let shifted =
        format!("{base}[random]\nperson_offset_m = [0.1, 0.1]\nmeeting_point_offset_m = 0.1\n");
    let c = Campaign::new(spec(&shifted), None).unwrap();
    let c0 = Campaign::new(spec(base), None).unwrap();
    let center = |test: usize| {
        let s = &c.prepared().scenario;
        s.workspace.meeting_spheres[s.tests[test].meeting_index()].center_m
    };
    for test in 0..2 {
        // The case of this test with the largest shift.
        let case = (0..c.cases())
            .filter_map(|k| c.case(k))
            .filter(|k| k.test == test)
            .max_by(|a, b| {
                a.total_offset_m()
                    .norm()
                    .total_cmp(&b.total_offset_m().norm())
            })
            .unwrap();
        let d = case.total_offset_m();
        assert!(d.norm() > 0.1, "{d}");
        // The same case without [random]: same run seed, no shift.
        assert_eq!(c0.case(case.index).unwrap().run_seed, case.run_seed);
        let end = |c: &Campaign| {
            let run = c.run_case(case.index).unwrap();
            run.ticks.last().unwrap().hand_true_in_world
        };
        let (end, end0) = (end(&c), end(&c0));
        // Unshifted, the hand ends on the meeting point (to within the last resampled frame),
        // or, for a recorded person standing at their own stature, where the placement says
        // it misses it.
        let miss = c.prepared().recordings[test]
            .as_ref()
            .and_then(|r| r.standing.as_ref())
            .map_or(handover_core::Vector3::zeros(), |s| s.hand_miss_m);
        assert!(
            (end0 - center(test) - miss).norm() < 0.01,
            "test {test}: {end0}, miss {miss}"
        );
        // Shifted, it ends shifted by d.
        assert!(
            (end - end0 - d).norm() < 1e-9,
            "test {test}: hand ends at {end}, unshifted {end0}, shift {d}"
        );
        assert!((end - center(test)).norm() > 0.09);
        // The row records the shift.
        let row = c.row(case.index).unwrap();
        assert_eq!(
            [
                row.person_dx_m,
                row.person_dy_m,
                row.mp_dx_m,
                row.mp_dy_m,
                row.mp_dz_m
            ],
            [
                case.person_offset_m[0],
                case.person_offset_m[1],
                case.meeting_point_offset_m[0],
                case.meeting_point_offset_m[1],
                case.meeting_point_offset_m[2],
            ]
        );
    }
}

#[test]
fn rows_do_not_depend_on_threads_repetition_or_the_rest_of_the_spec() {
    let text = format!(
        "seeds = {{ start = 3, count = 2 }}\ntests = [\"mj1\"]\nspeed_factors = [0.8, 1.3]\n[random]\nperson_offset_m = [0.05, 0.05]\nmeeting_point_offset_m = 0.03\n{CELLS}"
    );
    let a = Campaign::new(spec(&text), None).unwrap();
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let count = std::sync::atomic::AtomicUsize::new(0);
    let rows1 = pool(1).install(|| {
        a.run(None, &|| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
    });
    let rows1 = rows1.unwrap();
    assert_eq!(count.into_inner(), 8);
    let rows2 = pool(2).install(|| a.run(None, &|| {})).unwrap();
    assert_eq!(rows1.len(), 8);
    assert_eq!(runs_csv(&rows1), runs_csv(&rows2), "thread count");
    let b = Campaign::new(spec(&text), None).unwrap();
    let rows_b = b.run(None, &|| {}).unwrap();
    assert_eq!(runs_csv(&rows1), runs_csv(&rows_b), "same spec twice");
    assert_eq!(campaign_summary(&rows1), campaign_summary(&rows_b));
    for (k, r) in rows1.iter().enumerate() {
        assert_eq!(r.case, k);
    }
    // The cells differ (the blind sensor changes the runs), the cases of a cell differ.
    assert_ne!(
        rows1[0].min_true_hand_tool_distance_m,
        rows1[4].min_true_hand_tool_distance_m
    );
    // A shard holds the same rows.
    let shard = a.run(Some((2, 3)), &|| {}).unwrap();
    assert_eq!(
        shard,
        [rows1[1].clone(), rows1[4].clone(), rows1[7].clone()]
    );
    // Another spec holding the same (cell, seed, test, speed) gives the same row but for `case`.
    let other = "seeds = { start = 4, count = 1 }\ntests = [\"mj1\"]\nspeed_factors = [1.3]\n[random]\nperson_offset_m = [0.05, 0.05]\nmeeting_point_offset_m = 0.03\n[[cells]]\nname = \"blind_b\"\n[cells.faults.sensor_b]\nblind = true\n";
    let c = Campaign::new(spec(other), None).unwrap();
    let mut row = c.row(0).unwrap();
    let want = rows1
        .iter()
        .find(|r| r.cell == "blind_b" && r.seed == 4 && r.speed_factor == 1.3)
        .unwrap();
    assert_eq!(row.case, 0);
    row.case = want.case;
    assert_eq!(&row, want);
}
