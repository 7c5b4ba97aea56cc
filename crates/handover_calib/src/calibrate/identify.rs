//! Steps 1–3 of the module docs: per frame, detection, the height filter, identification of
//! the three markers by the triangle's side lengths (with the guided search for one missed
//! marker) and the orientation check.

use super::guided::guided_search;
use super::params::CalibParams;
use crate::cloud::PointCloud;
use crate::detect::{SphereFit, detect_marker_candidates};
use crate::error::CalibError;
use crate::layout::MarkerLayout;
use handover_core::Point3;

/// The three fits of one frame, in marker order (index 0 = marker 1).
#[derive(Debug, Clone)]
pub(crate) struct FrameMarkers {
    pub fits: [SphereFit; 3],
}

/// Side lengths `(d12, d13, d23)` of three points (m).
pub(crate) fn sides(p: [&Point3; 3]) -> [f64; 3] {
    [
        (p[1] - p[0]).norm(),
        (p[2] - p[0]).norm(),
        (p[2] - p[1]).norm(),
    ]
}

const PERMUTATIONS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// Which marker pairs `(1, 2)`, `(1, 3)`, `(2, 3)` the sides `(d12, d13, d23)` name.
const SIDE_PAIRS: [(u8, u8); 3] = [(1, 2), (1, 3), (2, 3)];

/// The frames that yielded the three markers, and why the others did not.
#[derive(Debug)]
pub(crate) struct IdentifiedFrames {
    /// The identified markers of each accepted frame, in frame order.
    pub frames: Vec<FrameMarkers>,
    /// One line per refused frame.
    pub skipped: Vec<String>,
}

/// Steps 1–3 over all clouds: [`markers_in_frame`] for each. Fails with the first frame's
/// error when fewer than `max(1, ⌈min_frame_fraction · frames⌉)` frames pass.
pub(crate) fn identify_frames(
    clouds: &[PointCloud],
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<IdentifiedFrames, CalibError> {
    let mut frames = Vec::new();
    let mut first_error: Option<CalibError> = None;
    let mut skipped = Vec::new();
    for (k, cloud) in clouds.iter().enumerate() {
        match markers_in_frame(k, cloud, layout, params) {
            Ok(f) => frames.push(f),
            Err(e) => {
                skipped.push(e.to_string());
                if first_error.is_none() {
                    first_error = Some(e);
                }
            }
        }
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let needed = ((params.min_frame_fraction * clouds.len() as f64).ceil() as usize).max(1);
    if frames.len() < needed {
        return Err(first_error.unwrap_or_else(|| CalibError::NoData {
            reason: "no frame yielded the markers".to_owned(),
        }));
    }
    Ok(IdentifiedFrames { frames, skipped })
}

/// Steps 1–3 for frame `frame`: detection (with the settings of `params`, the jig geometry
/// already filled in), then, when the table was found, only the candidates whose center
/// height above it is within `max_height_error_m` of the layout's `cone.height_m`; then
/// [`identify`], and if exactly one marker is missing, the guided search (step 2b).
fn markers_in_frame(
    frame: usize,
    cloud: &PointCloud,
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<FrameMarkers, CalibError> {
    if cloud.is_empty() {
        return Err(CalibError::NoData {
            reason: format!("cloud {frame} is empty"),
        });
    }
    let d = detect_marker_candidates(cloud, layout.marker_radius_m, &params.detection)?;
    let table = d.table_normal_in_sensor.zip(d.table_offset_m);
    let candidates: Vec<SphereFit> = match table {
        Some((n, offset)) => d
            .candidates
            .into_iter()
            .filter(|c| {
                let height = n.dot(&c.center_in_sensor.coords) + offset;
                (height - layout.cone.height_m).abs() <= params.max_height_error_m
            })
            .collect(),
        None => d.candidates,
    };
    match identify(frame, &candidates, layout, params) {
        Err(CalibError::MarkerMissing {
            ref missing_markers,
            ..
        }) if missing_markers.len() == 1 => {
            guided_search(frame, cloud, &candidates, table, layout, params).ok_or_else(|| {
                identify(frame, &candidates, layout, params)
                    .err()
                    .unwrap_or_else(|| CalibError::NoData {
                        reason: format!("frame {frame}: no markers"),
                    })
            })
        }
        other => other,
    }
}

/// Steps 2–3: identifies the layout markers among one frame's candidates (sensor frame).
///
/// Every triple of candidates in every order is compared with the layout's sides
/// `(d12, d13, d23)`; per candidate set the order with the smallest largest side error counts,
/// and the best set wins if that error is ≤ `max_side_error_m` and no other set is also within
/// it ([`CalibError::AmbiguousMarkers`]). With no set within the limit, [`explain_no_triangle`]
/// names the missing markers. The winner must pass [`check_orientation`].
pub(crate) fn identify(
    frame: usize,
    candidates: &[SphereFit],
    layout: &MarkerLayout,
    params: &CalibParams,
) -> Result<FrameMarkers, CalibError> {
    let layout_sides = layout.distances.as_array();
    let limit = params.max_side_error_m;
    let (mut matches, best_any) = matching_triples(candidates, &layout_sides, limit);
    matches.sort_by(|x, y| x.0.total_cmp(&y.0));
    let Some(((err, a), rest)) = matches.split_first() else {
        return Err(explain_no_triangle(
            frame,
            candidates,
            &layout_sides,
            limit,
            best_any,
        ));
    };
    let mut set = *a;
    set.sort_unstable();
    if let Some((err2, _)) = rest.iter().find(|(_, b)| {
        let mut s = *b;
        s.sort_unstable();
        s != set
    }) {
        return Err(CalibError::AmbiguousMarkers {
            frame,
            best_side_error_m: *err,
            second_side_error_m: *err2,
            limit_m: limit,
        });
    }
    let fits = [
        candidates[a[0]].clone(),
        candidates[a[1]].clone(),
        candidates[a[2]].clone(),
    ];
    check_orientation(frame, &fits)?;
    Ok(FrameMarkers { fits })
}

/// For every candidate set `i < j < k`, the assignment to markers 1, 2, 3 with the smallest
/// largest side error (m); returns those within `limit` (in set order) and the smallest error
/// of all sets (∞ with fewer than three candidates).
fn matching_triples(
    candidates: &[SphereFit],
    layout_sides: &[f64; 3],
    limit: f64,
) -> (Vec<(f64, [usize; 3])>, f64) {
    let n = candidates.len();
    let mut matches: Vec<(f64, [usize; 3])> = Vec::new();
    let mut best_any = f64::INFINITY;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let set = [i, j, k];
                let mut best_here: Option<(f64, [usize; 3])> = None;
                for perm in PERMUTATIONS {
                    let a = [set[perm[0]], set[perm[1]], set[perm[2]]];
                    let s = sides([
                        &candidates[a[0]].center_in_sensor,
                        &candidates[a[1]].center_in_sensor,
                        &candidates[a[2]].center_in_sensor,
                    ]);
                    let err = (0..3)
                        .map(|q| (s[q] - layout_sides[q]).abs())
                        .fold(0.0, f64::max);
                    if best_here.is_none_or(|(e, _)| err < e) {
                        best_here = Some((err, a));
                    }
                }
                if let Some((err, a)) = best_here {
                    best_any = best_any.min(err);
                    if err <= limit {
                        matches.push((err, a));
                    }
                }
            }
        }
    }
    (matches, best_any)
}

/// The error for a frame without a matching triangle: the markers that some candidate pair at
/// a layout distance (within `limit`) can account for are *present*. Three candidates or more
/// with all or fewer than two markers present: [`CalibError::TriangleMismatch`]; otherwise
/// [`CalibError::MarkerMissing`] naming the one missing marker when two are present, all three
/// without candidates.
fn explain_no_triangle(
    frame: usize,
    candidates: &[SphereFit],
    layout_sides: &[f64; 3],
    limit: f64,
    best_any: f64,
) -> CalibError {
    let n = candidates.len();
    let mut present: Vec<u8> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let d = (candidates[i].center_in_sensor - candidates[j].center_in_sensor).norm();
            for (q, (a, b)) in SIDE_PAIRS.iter().enumerate() {
                if (d - layout_sides[q]).abs() <= limit {
                    for m in [*a, *b] {
                        if !present.contains(&m) {
                            present.push(m);
                        }
                    }
                }
            }
        }
    }
    if n >= 3 && (present.len() == 3 || present.len() < 2) {
        return CalibError::TriangleMismatch {
            frame,
            candidates: n,
            best_side_error_m: best_any,
            limit_m: limit,
        };
    }
    let missing_markers = if present.len() == 2 {
        (1u8..=3).filter(|m| !present.contains(m)).collect()
    } else if n == 0 {
        vec![1, 2, 3]
    } else {
        Vec::new()
    };
    CalibError::MarkerMissing {
        frame,
        found: present.len().min(n),
        candidates: n,
        missing_markers,
    }
}

/// Step 3: the jig normal `(P2 − P1) × (P3 − P1)` must point towards the sensor (the sensor
/// looks down on the table): `cos` of its angle to the direction from the centroid to the
/// sensor > 0. Otherwise the layout is mirrored, which is what two markers swapped in the
/// layout file look like ([`CalibError::MirroredLayout`]).
fn check_orientation(frame: usize, fits: &[SphereFit; 3]) -> Result<(), CalibError> {
    let (p1, p2, p3) = (
        fits[0].center_in_sensor,
        fits[1].center_in_sensor,
        fits[2].center_in_sensor,
    );
    let normal = (p2 - p1).cross(&(p3 - p1));
    let centroid = Point3::from((p1.coords + p2.coords + p3.coords) / 3.0);
    let to_sensor = -centroid.coords;
    let cos = normal.dot(&to_sensor) / (normal.norm() * to_sensor.norm()).max(1e-300);
    if cos <= 0.0 {
        return Err(CalibError::MirroredLayout {
            frame,
            normal_dot_view: cos,
        });
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use handover_core::{Pose, Vector3};

    /// The layout triangle seen from a sensor 2 m above it (normal towards the sensor).
    pub(crate) fn seen(layout: &MarkerLayout, offset: Vector3) -> Vec<SphereFit> {
        let sensor_from_marker_frame = Pose::new(
            Vector3::new(0.0, 0.0, 2.0) + offset,
            Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        layout
            .centers_in_marker_frame()
            .iter()
            .map(|p| SphereFit::at(sensor_from_marker_frame * p, 0.01))
            .collect()
    }

    #[test]
    fn identification_orders_shuffled_candidates() {
        let layout = MarkerLayout::default();
        let mut c = seen(&layout, Vector3::zeros());
        let truth: Vec<Point3> = c.iter().map(|f| f.center_in_sensor).collect();
        c.swap(0, 2);
        c.swap(1, 2);
        let id = identify(0, &c, &layout, &CalibParams::default()).unwrap();
        for (fit, expected) in id.fits.iter().zip(&truth) {
            assert_eq!(fit.center_in_sensor, *expected);
        }
    }

    #[test]
    fn two_matching_triangles_are_ambiguous() {
        let layout = MarkerLayout::default();
        let mut c = seen(&layout, Vector3::zeros());
        c.extend(seen(&layout, Vector3::new(1.5, 0.0, 0.0)));
        let err = identify(3, &c, &layout, &CalibParams::default()).unwrap_err();
        assert!(
            matches!(err, CalibError::AmbiguousMarkers { frame: 3, .. }),
            "{err}"
        );
    }

    #[test]
    fn wrong_triangles_and_pairs_are_reported() {
        let layout = MarkerLayout::default();
        // A triangle 20 % too large: three candidates, no side within 20 mm.
        let big: Vec<SphereFit> = seen(&layout, Vector3::zeros())
            .into_iter()
            .map(|f| SphereFit::at(Point3::from(f.center_in_sensor.coords * 1.2), 0.01))
            .collect();
        let err = identify(0, &big, &layout, &CalibParams::default()).unwrap_err();
        assert!(matches!(err, CalibError::TriangleMismatch { .. }), "{err}");
        // Marker 2 displaced by 5 cm: sides 1-3 still match, so marker 2 is reported missing.
        let mut c = seen(&layout, Vector3::zeros());
        c[1].center_in_sensor.x += 0.05;
        let err = identify(0, &c, &layout, &CalibParams::default()).unwrap_err();
        match err {
            CalibError::MarkerMissing {
                missing_markers, ..
            } => assert_eq!(missing_markers, vec![2]),
            other => panic!("{other}"),
        }
        // Two candidates d23 apart: markers 2 and 3, so marker 1 is missing.
        let c = seen(&layout, Vector3::zeros());
        let err = identify(0, &c[1..], &layout, &CalibParams::default()).unwrap_err();
        match err {
            CalibError::MarkerMissing {
                missing_markers,
                found: 2,
                ..
            } => assert_eq!(missing_markers, vec![1]),
            other => panic!("{other}"),
        }
    }

    /// The mirror image of the triangle (what two swapped markers look like) is refused.
    #[test]
    fn a_triangle_seen_from_behind_is_mirrored() {
        let layout = MarkerLayout::default();
        let mut c = seen(&layout, Vector3::zeros());
        for f in &mut c {
            f.center_in_sensor.x = -f.center_in_sensor.x;
        }
        let fits = [c[0].clone(), c[1].clone(), c[2].clone()];
        assert!(check_orientation(0, &fits).is_err());
        let upright = seen(&layout, Vector3::zeros());
        let fits = [upright[0].clone(), upright[1].clone(), upright[2].clone()];
        assert!(check_orientation(0, &fits).is_ok());
    }
}
