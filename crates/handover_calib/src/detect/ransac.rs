//! Step 5 of the module docs: the RANSAC sphere on a cap.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::model::{HeightPrior, visible_residual};
use super::params::DetectionParams;
use super::sphere_fit::{fixed_radius_fit, sphere_from_3_fixed, sphere_from_4};
use handover_core::Point3;

/// The best center (sensor frame, m) of a sphere of radius `r` on the cap `cap` (indices into
/// `points`), from `sphere_iterations` seeded hypotheses: with the height `prior`, every third
/// one is the sphere through 2 points with its center at the known height
/// ([`hypothesis_from_2`]); the others alternate between the exact sphere through 4 points,
/// kept only with a radius within `radius_tolerance_m` of `r`, and the sphere of radius `r`
/// through 3 points (center on the far side from the sensor). Each is scored by the MSAC cost
/// `Σ min(e², τ²)` over the cap (Torr & Zisserman 2000), `e` the visible residual (a point whose
/// outward normal faces away from the sensor costs τ²), which prefers tight fits where plain
/// inlier counting ties; lowest wins. `None` if no hypothesis was valid.
pub(crate) fn ransac_sphere(
    points: &[Point3],
    cap: &[usize],
    r: f64,
    prior: Option<&HeightPrior>,
    params: &DetectionParams,
    rng: &mut ChaCha8Rng,
) -> Option<Point3> {
    let tau = params.sphere_inlier_threshold_m;
    let score = |c: &Point3| {
        cap.iter()
            .map(|&i| visible_residual(&points[i], c, r).powi(2).min(tau * tau))
            .sum::<f64>()
    };
    let mut best: Option<(f64, Point3)> = None;
    let n = cap.len();
    for it in 0..params.sphere_iterations {
        let mut pick = || cap[rng.random_range(0..n)];
        let hypothesis = if let Some(h) = prior.filter(|_| it % 3 == 2) {
            let (a, b) = (pick(), pick());
            if a == b {
                continue;
            }
            hypothesis_from_2(points, [a, b], r, h, params.noise_floor_m)
        } else if it % 2 == 0 {
            let (a, b, c, d) = (pick(), pick(), pick(), pick());
            if a == b || a == c || a == d || b == c || b == d || c == d {
                continue;
            }
            sphere_from_4([&points[a], &points[b], &points[c], &points[d]])
                .filter(|(_, radius)| (radius - r).abs() <= params.radius_tolerance_m)
                .map(|(center, _)| center)
        } else {
            let (a, b, c) = (pick(), pick(), pick());
            if a == b || a == c || b == c {
                continue;
            }
            sphere_from_3_fixed([&points[a], &points[b], &points[c]], r)
        };
        let Some(hypothesis) = hypothesis else {
            continue;
        };
        let s = score(&hypothesis);
        if best.is_none_or(|(bs, _)| s < bs) {
            best = Some((s, hypothesis));
        }
    }
    best.map(|(_, center)| center)
}

/// The sphere of radius `r` through the points `pair` with its center at the prior's height:
/// the fixed-radius fit with the prior from a start `r / 2` behind the pair's midpoint (away
/// from the sensor) moved onto the known height; kept only within `1.5 r` of the midpoint.
fn hypothesis_from_2(
    points: &[Point3],
    pair: [usize; 2],
    r: f64,
    prior: &HeightPrior,
    sigma0: f64,
) -> Option<Point3> {
    let [a, b] = pair;
    let mid = Point3::from((points[a].coords + points[b].coords) * 0.5);
    let behind = mid + mid.coords.normalize() * (0.5 * r);
    let start = behind - prior.normal * prior.residual(&behind);
    fixed_radius_fit(points, &pair, start, r, sigma0, Some(prior))
        .map(|(center, _)| center)
        .filter(|center| (center - mid).norm() <= 1.5 * r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use handover_core::Vector3;
    use rand::SeedableRng;

    /// On a noiseless cap the RANSAC center is exact (the 4- and 3-point hypotheses are).
    #[test]
    fn ransac_finds_the_center_of_an_exact_cap() {
        let c = Point3::new(0.05, 0.02, 1.8);
        let r = 0.01;
        let points: Vec<Point3> = (0..12)
            .map(|k| {
                let (a, b) = (0.9 * f64::from(k), 0.2 + 0.05 * f64::from(k));
                c + Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), -b.cos()) * r
            })
            .collect();
        let cap: Vec<usize> = (0..points.len()).collect();
        let params = DetectionParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let found = ransac_sphere(&points, &cap, r, None, &params, &mut rng).unwrap();
        assert!((found - c).norm() < 1e-9, "{:?}", found - c);
    }
}
