//! Exact closest points between segments, and capsule distances.
//!
//! A capsule is a segment swept by a ball; the distance between two capsules is the
//! segment–segment distance minus both radii (negative when they overlap). The robot links
//! and the human limbs are both modelled this way (as in Flacco et al., ICRA 2012, and the
//! paper's own capsule model of the operator, Melchiorre et al. 2018 §3.2).
//!
//! The segment–segment routine is the clamped closed form of Ericson, *Real-Time Collision
//! Detection* (2005), §5.1.9, written here rather than taken from `parry3d` because parry's
//! capsule distance goes through GJK and is approximate (0.8000000183 for an exact 0.8 in
//! our check of parry3d 0.17), and it would bring a second math library.

use crate::math::{Point3, Vector3};

/// Squared lengths below this (m²) are treated as a degenerate (point) segment.
const DEGENERATE_SQ_M2: f64 = 1e-18;

/// A line segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segment {
    /// Start point.
    pub a: Point3,
    /// End point.
    pub b: Point3,
}

impl Segment {
    /// The segment from `a` to `b`.
    pub fn new(a: Point3, b: Point3) -> Self {
        Self { a, b }
    }

    /// The point `a + s (b − a)` for `s` in [0, 1].
    pub fn at(&self, s: f64) -> Point3 {
        self.a + (self.b - self.a) * s
    }

    /// Length (m).
    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    /// Parameter `s` in [0, 1] of the point of this segment closest to `p`.
    pub fn closest_parameter(&self, p: &Point3) -> f64 {
        let d = self.b - self.a;
        let dd = d.norm_squared();
        if dd <= DEGENERATE_SQ_M2 {
            return 0.0;
        }
        ((p - self.a).dot(&d) / dd).clamp(0.0, 1.0)
    }

    /// Distance (m) from `p` to this segment.
    pub fn distance_to_point(&self, p: &Point3) -> f64 {
        (self.at(self.closest_parameter(p)) - p).norm()
    }
}

/// The closest pair of points between two segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoints {
    /// Parameter on the first segment, in [0, 1].
    pub s: f64,
    /// Parameter on the second segment, in [0, 1].
    pub t: f64,
    /// The closest point on the first segment.
    pub on_first: Point3,
    /// The closest point on the second segment.
    pub on_second: Point3,
    /// Distance between them (m), ≥ 0.
    pub distance_m: f64,
}

impl ClosestPoints {
    /// Unit vector from the point on the second segment to the point on the first, if
    /// they are apart by more than `eps_m`.
    pub fn direction_second_to_first(&self, eps_m: f64) -> Option<nalgebra::Unit<Vector3>> {
        nalgebra::Unit::try_new(self.on_first - self.on_second, eps_m)
    }
}

/// Exact closest points between segments `p` and `q` (Ericson 2005, §5.1.9).
///
/// With `d1 = p.b − p.a`, `d2 = q.b − q.a`, `r = p.a − q.a`, the unclamped minimiser of
/// `|p.a + s d1 − q.a − t d2|²` solves the 2×2 normal equations; `s` is clamped to [0, 1],
/// `t` recomputed and clamped, then `s` recomputed for the clamped `t`. Parallel and
/// degenerate (point) segments are handled. Exact up to rounding.
pub fn closest_points_segment_segment(p: &Segment, q: &Segment) -> ClosestPoints {
    let d1 = p.b - p.a;
    let d2 = q.b - q.a;
    let r = p.a - q.a;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if a <= DEGENERATE_SQ_M2 && e <= DEGENERATE_SQ_M2 {
        s = 0.0;
        t = 0.0;
    } else if a <= DEGENERATE_SQ_M2 {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= DEGENERATE_SQ_M2 {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments (denom ~ 0): any s works; pick 0 and let t follow.
            let s0 = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    let on_first = p.a + d1 * s;
    let on_second = q.a + d2 * t;
    ClosestPoints {
        s,
        t,
        on_first,
        on_second,
        distance_m: (on_first - on_second).norm(),
    }
}

/// A capsule: the set of points within `radius_m` of `segment`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Capsule {
    /// The axis.
    pub segment: Segment,
    /// Radius (m), ≥ 0.
    pub radius_m: f64,
}

impl Capsule {
    /// A capsule from `a` to `b` with radius `radius_m`.
    pub fn new(a: Point3, b: Point3, radius_m: f64) -> Self {
        Self {
            segment: Segment::new(a, b),
            radius_m,
        }
    }

    /// Closest axis points to `other` and the signed surface distance (m): the axis
    /// distance minus both radii, negative when the capsules overlap.
    pub fn distance_to(&self, other: &Capsule) -> (ClosestPoints, f64) {
        let cp = closest_points_segment_segment(&self.segment, &other.segment);
        let d = cp.distance_m - self.radius_m - other.radius_m;
        (cp, d)
    }

    /// Signed distance (m) from point `p` to the capsule surface.
    pub fn distance_to_point(&self, p: &Point3) -> f64 {
        self.segment.distance_to_point(p) - self.radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute_force(p: &Segment, q: &Segment) -> f64 {
        // Dense grid then local refinement: an independent (slow) reference.
        let n = 200;
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for i in 0..=n {
            for j in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let d = (p.at(s) - q.at(t)).norm();
                if d < best.0 {
                    best = (d, s, t);
                }
            }
        }
        let (mut s, mut t, mut h) = (best.1, best.2, 1.0 / n as f64);
        for _ in 0..60 {
            let mut improved = false;
            for (ds, dt) in [(h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h)] {
                let (s2, t2) = ((s + ds).clamp(0.0, 1.0), (t + dt).clamp(0.0, 1.0));
                let d = (p.at(s2) - q.at(t2)).norm();
                if d < best.0 {
                    best.0 = d;
                    s = s2;
                    t = t2;
                    improved = true;
                }
            }
            if !improved {
                h *= 0.5;
            }
        }
        best.0
    }

    #[test]
    fn hand_computed_cases() {
        // Crossing perpendicular segments 0.8 m apart: exactly 0.8.
        let p = Segment::new(Point3::new(-1.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0));
        let q = Segment::new(Point3::new(0.0, -1.0, 0.8), Point3::new(0.0, 1.0, 0.8));
        let cp = closest_points_segment_segment(&p, &q);
        assert_eq!(cp.distance_m, 0.8);
        assert_relative_eq!(cp.s, 0.5);
        assert_relative_eq!(cp.t, 0.5);
        // Parallel, overlapping: distance is the offset.
        let q = Segment::new(Point3::new(0.5, 0.3, 0.0), Point3::new(3.0, 0.3, 0.0));
        assert_relative_eq!(closest_points_segment_segment(&p, &q).distance_m, 0.3);
        // Collinear, disjoint: gap between end points.
        let q = Segment::new(Point3::new(1.5, 0.0, 0.0), Point3::new(3.0, 0.0, 0.0));
        assert_relative_eq!(closest_points_segment_segment(&p, &q).distance_m, 0.5);
        // Degenerate point segments.
        let a = Segment::new(Point3::new(0.0, 0.0, 2.0), Point3::new(0.0, 0.0, 2.0));
        assert_relative_eq!(closest_points_segment_segment(&p, &a).distance_m, 2.0);
        assert_relative_eq!(closest_points_segment_segment(&a, &p).distance_m, 2.0);
        assert_relative_eq!(closest_points_segment_segment(&a, &a).distance_m, 0.0);
        // Capsules.
        let c1 = Capsule::new(Point3::new(-1.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), 0.1);
        let c2 = Capsule::new(Point3::new(0.0, -1.0, 0.8), Point3::new(0.0, 1.0, 0.8), 0.2);
        assert_relative_eq!(c1.distance_to(&c2).1, 0.5, epsilon = 1e-15);
        assert_relative_eq!(c1.distance_to_point(&Point3::new(2.0, 0.0, 0.0)), 0.9);
    }

    #[test]
    fn matches_brute_force_on_random_segments() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pt = |rng: &mut ChaCha8Rng| {
            Point3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        };
        for i in 0..300 {
            let p = Segment::new(pt(&mut rng), pt(&mut rng));
            // Every tenth pair is nearly parallel, the hard case.
            let q = if i % 10 == 0 {
                let off = Vector3::new(0.01, 0.3, -0.2);
                Segment::new(p.a + off, p.b + off * 1.0001 + Vector3::new(1e-7, 0.0, 0.0))
            } else {
                Segment::new(pt(&mut rng), pt(&mut rng))
            };
            let cp = closest_points_segment_segment(&p, &q);
            let reference = brute_force(&p, &q);
            assert!(
                cp.distance_m <= reference + 1e-9,
                "case {i}: exact {} > brute {}",
                cp.distance_m,
                reference
            );
            assert!((cp.distance_m - reference).abs() < 1e-6, "case {i}");
            // The reported points lie on the segments and realise the distance.
            assert_relative_eq!(
                (cp.on_first - cp.on_second).norm(),
                cp.distance_m,
                epsilon = 1e-12
            );
            assert!((0.0..=1.0).contains(&cp.s) && (0.0..=1.0).contains(&cp.t));
        }
    }
}
