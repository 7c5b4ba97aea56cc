//! Reach segmentation on the IIT recordings, and time scaling of a real reach.

use std::path::PathBuf;

use handover_perception::*;

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/recordings")
        .join(p)
}

const IIT: [&str; 3] = [
    "rgbd_reaching_iit/reaching_left_2018_11_30_blob17c8f30.csv",
    "rgbd_reaching_iit/reaching_left_2019_06_17_blob0fb2d0f.csv",
    "rgbd_reaching_iit/reaching_right_2018_09_07_blob8c12e30.csv",
];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn iit_files_yield_their_reaches() {
    for (f, side) in IIT.iter().zip([Side::Left, Side::Left, Side::Right]) {
        let track = read_skeleton_track_csv(&data(f)).unwrap();
        // Auto side picks the reaching arm; it uses the wrist (no hand joint in IIT).
        let reaches = segment_reaches(&track, &ReachConfig::default()).unwrap();
        assert!(reaches.iter().all(|r| r.joint == side.wrist()), "{f}");
        let outward: Vec<&Reach> = reaches
            .iter()
            .filter(|r| r.kind == ReachKind::Out)
            .collect();
        let returns = reaches.iter().filter(|r| r.kind == ReachKind::Back).count();
        for r in &reaches {
            assert!(r.duration_s > 0.4 && r.duration_s < 4.0, "{f}: {r:?}");
            assert!(r.extent_m > 0.2 && r.extent_m < 0.9, "{f}: {r:?}");
            assert!(
                r.peak_speed_m_s > 0.4 && r.peak_speed_m_s < 2.0,
                "{f}: {r:?}"
            );
        }
        let t_med = median(reaches.iter().map(|r| r.duration_s).collect());
        let ext_med = median(reaches.iter().map(|r| r.extent_m).collect());
        assert!(
            (0.4..=0.7).contains(&ext_med),
            "{f}: median extent {ext_med}"
        );
        if f.contains("reaching_left") {
            // 8 to 12 movements of about 1.0–1.6 s, alternating out and back.
            assert!(
                (8..=12).contains(&reaches.len()),
                "{f}: {} reaches",
                reaches.len()
            );
            assert!((1.0..=1.6).contains(&t_med), "{f}: median T {t_med}");
            assert!(outward.len() >= 4 && returns >= 4, "{f}");
        } else {
            // The long file: 8 to 12 outward movements, as many returns, shorter.
            assert!(
                (8..=12).contains(&outward.len()),
                "{f}: {} outward",
                outward.len()
            );
            assert!((8..=12).contains(&returns), "{f}: {returns} returns");
            assert!((0.6..=1.3).contains(&t_med), "{f}: median T {t_med}");
        }
        // Reaches are ordered and disjoint.
        for w in reaches.windows(2) {
            assert!(w[0].end < w[1].onset);
        }
    }
}

#[test]
fn time_scaling_scales_the_segmented_duration_and_keeps_the_path() {
    let track = read_skeleton_track_csv(&data(IIT[0])).unwrap();
    let base = segment_reaches(&track, &ReachConfig::default()).unwrap();
    let r = base[3];
    let reach = crop(
        &track,
        TimeNs(r.onset.0 - 500_000_000),
        TimeNs(r.end.0 + 500_000_000),
    );
    for factor in PAPER_TIME_FACTORS {
        let scaled = time_scale(&reach, factor).unwrap();
        assert!((scaled.duration_secs() - factor * reach.duration_secs()).abs() < 1e-8);
        let resampled = resample(&scaled, KINECT_RATE_HZ).unwrap();
        // The reach found in the scaled, resampled track is T·factor, up to a grid step
        // and the smoothing window (which does not scale).
        let found = segment_reaches(&resampled, &ReachConfig::default()).unwrap();
        let best = found
            .iter()
            .max_by(|a, b| a.extent_m.total_cmp(&b.extent_m))
            .unwrap();
        let expected = r.duration_s * factor;
        assert!(
            (best.duration_s - expected).abs() < 0.25 * expected + 0.1,
            "factor {factor}: {} vs {expected}",
            best.duration_s
        );
        // Same path: every resampled wrist point lies on the original polyline.
        let joint = r.joint;
        let poly: Vec<_> = reach
            .frames
            .iter()
            .filter_map(|f| f.usable(joint))
            .collect();
        for f in &resampled.frames {
            if let Some(p) = f.usable(joint) {
                let d = poly
                    .windows(2)
                    .map(|w| handover_core::Segment::new(w[0], w[1]).distance_to_point(&p))
                    .fold(f64::INFINITY, f64::min);
                assert!(d < 1e-9, "factor {factor}: {d}");
            }
        }
    }
}
