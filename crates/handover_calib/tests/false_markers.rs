//! No false markers (issue 5, "refusal when a marker is missing"): with a marker truly absent,
//! clutter where it, or its mirror image about the other two markers, would stand must not be
//! taken for it; and clutter below the markers' height must not be lifted up to it. Found in
//! review: before these tests the guided search accepted box corners (some with the pose turned
//! by 180°) and the whole-marker refit lifted a mug's rim to the marker height.

use handover_calib::{
    BoxParams, CalibError, CalibParams, CylinderParams, MarkerLayout, RenderParams,
    calibrate_sensor, look_at, max_displacement_near, render_marker_cloud,
};
use handover_core::{Point3, Pose, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn eye() -> Point3 {
    Point3::new(-0.6, 0.7, 1.1)
}

fn sensor() -> Pose {
    look_at(&eye(), &Point3::new(0.45, -0.1, 0.1), &Vector3::z()).unwrap()
}

fn calibrate(params: &RenderParams, seed: u64) -> Result<f64, CalibError> {
    let layout = MarkerLayout::default();
    let cloud = render_marker_cloud(
        &layout,
        &sensor(),
        params,
        &mut ChaCha8Rng::seed_from_u64(seed),
    );
    calibrate_sensor(&layout, &[cloud], &CalibParams::default()).map(|c| {
        let delta = c.world_from_sensor * sensor().inverse();
        max_displacement_near(&delta, &layout.centers_in_world(), 0.5)
    })
}

/// Where marker `k` stands, and where the other order of the two remaining markers would put
/// it (its mirror image through their midpoint).
fn spots(k: usize) -> [Point3; 2] {
    let w = MarkerLayout::default().centers_in_world();
    let (a, b) = match k {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    [w[k], Point3::from(w[a].coords + w[b].coords - w[k].coords)]
}

/// Box corners (60 × 60 mm, 0.095 or 0.3 m tall, two yaws) at both spots of a hidden marker,
/// two noise seeds: never accepted.
#[test]
fn box_corners_are_not_taken_for_a_hidden_marker() {
    for seed in [6u64, 7] {
        for hide in [1u8, 2, 3] {
            let k = usize::from(hide - 1);
            for at in spots(k) {
                for yaw in [0.0, 30.0] {
                    for height in [0.095, 0.3] {
                        let half = 0.03;
                        let away = Vector3::new(at.x - eye().x, at.y - eye().y, 0.0).normalize();
                        let c = at + away * (half * 2f64.sqrt());
                        let mut params = RenderParams::default();
                        params.scene.hidden_markers = vec![hide];
                        params.scene.boxes.push(BoxParams {
                            center_m: [c.x, c.y, height / 2.0],
                            size_m: [2.0 * half, 2.0 * half, height],
                            yaw_deg: yaw,
                        });
                        let result = calibrate(&params, seed);
                        assert!(
                            result.is_err(),
                            "seed {seed}, marker {hide} hidden, box at ({:.3}, {:.3}) yaw {yaw} \
                             height {height}: accepted, workspace error {:?} m",
                            at.x,
                            at.y,
                            result.ok()
                        );
                    }
                }
            }
        }
    }
}

/// Thin rods (4 and 6 mm radius) 70 mm tall (top 30 mm below the sphere centers) or 0.2 m tall
/// (through the markers' height) where the other order of the two remaining markers would put a
/// hidden marker: never accepted (it would turn the pose by 180°). Not covered, and not
/// possible from distances alone: a post as thin as the cone whose top lies within the height
/// gate (15 mm) of the sphere centers is a marker look-alike (see the crate docs).
#[test]
fn rods_at_the_mirrored_spot_are_not_taken_for_a_hidden_marker() {
    for seed in [6u64, 7] {
        for hide in [1u8, 2, 3] {
            let [_, mirrored] = spots(usize::from(hide - 1));
            for radius_m in [0.004, 0.006] {
                for height_m in [0.07, 0.2] {
                    let mut params = RenderParams::default();
                    params.scene.hidden_markers = vec![hide];
                    params.scene.cylinders.push(CylinderParams {
                        base_center_m: [mirrored.x, mirrored.y, 0.0],
                        radius_m,
                        height_m,
                    });
                    let result = calibrate(&params, seed);
                    assert!(
                        result.is_err(),
                        "seed {seed}, marker {hide} hidden, rod r = {radius_m} h = {height_m} at \
                         ({:.3}, {:.3}): accepted, workspace error {:?} m",
                        mirrored.x,
                        mirrored.y,
                        result.ok()
                    );
                }
            }
        }
    }
}

/// The default scene (its mug, box and tray below the marker height) over 20 noise seeds: with
/// all markers it calibrates within 10 mm; with any one hidden it is refused as missing that
/// marker.
#[test]
fn default_clutter_is_never_a_marker() {
    for seed in 0..20u64 {
        let e = calibrate(&RenderParams::default(), seed)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(e < 0.010, "seed {seed}: {e}");
        for hide in [1u8, 2, 3] {
            let mut params = RenderParams::default();
            params.scene.hidden_markers = vec![hide];
            match calibrate(&params, seed) {
                Err(CalibError::MarkerMissing {
                    missing_markers, ..
                }) => assert_eq!(missing_markers, vec![hide], "seed {seed}"),
                other => panic!("seed {seed}, marker {hide} hidden: {other:?}"),
            }
        }
    }
}
