//! The paper's findings (Melchiorre et al. 2018, §5), each stated with our numbers and a
//! verdict, computed from the runs of one set.

use handover_core::Point3;
use serde::{Deserialize, Serialize};

use crate::run::RunResult;

/// How far (m) from R_H the true hand–tool distance at hand-over may be for the paper's
/// "hand-over at R_H" finding to count as reproduced: the size of the fused hand's error.
pub const HAND_OVER_DISTANCE_TOLERANCE_M: f64 = 0.02;

/// The paper's findings, stated with our numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// What the paper claims.
    pub claim: String,
    /// The paper's numbers.
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// Whether our runs reproduce it.
    pub reproduced: bool,
}

/// Largest distance (m) from any point of path `a` to the polyline `b` (directed
/// Hausdorff distance, point-to-segment): `max_{p ∈ a} min_{s ∈ segments(b)} ‖p − s‖`.
///
/// O((|a| + |b|) log |b|) through a bounding-volume hierarchy over `b`'s segments
/// (the private module `polyline`), with the same value as the plain scan over every pair.
pub fn path_deviation_m(a: &[Point3], b: &[Point3]) -> f64 {
    if b.len() < 2 {
        return a
            .iter()
            .map(|p| b.first().map(|q| (p - q).norm()).unwrap_or(0.0))
            .fold(0.0, f64::max);
    }
    crate::polyline::directed_hausdorff_to_polyline_m(a, b)
}

/// The quadratic scan [`path_deviation_m`] replaced: the reference its tests compare with.
#[cfg(test)]
pub(crate) fn path_deviation_reference_m(a: &[Point3], b: &[Point3]) -> f64 {
    if b.len() < 2 {
        return a
            .iter()
            .map(|p| b.first().map(|q| (p - q).norm()).unwrap_or(0.0))
            .fold(0.0, f64::max);
    }
    a.iter()
        .map(|p| {
            b.windows(2)
                .map(|w| handover_core::Segment::new(w[0], w[1]).distance_to_point(p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Tool path of a run up to its hand-over (or its end).
fn tool_path(r: &RunResult) -> Vec<Point3> {
    let end = r.metrics.hand_over_time_s.unwrap_or(f64::INFINITY);
    r.ticks
        .iter()
        .filter(|t| t.t_s <= end + 1e-9)
        .map(|t| t.tool_in_world)
        .collect()
}

/// Computes the paper's findings for one set of runs (`set`): hand-over at R_H, the waiting
/// time against the speed, the paths and the hand-over positions against the speed.
pub fn findings(runs: &[RunResult], set: &str, hand_stop_distance_m: f64) -> Vec<Finding> {
    let runs: Vec<&RunResult> = runs.iter().filter(|r| r.set == set).collect();
    let mut tests: Vec<&str> = runs.iter().map(|r| r.test.as_str()).collect();
    tests.dedup();
    vec![
        hand_over_at_stop_distance(&runs, hand_stop_distance_m),
        waiting_grows_with_speed(&runs, &tests),
        paths_independent_of_speed(&runs, &tests),
        hand_over_position_independent_of_speed(&runs, &tests),
        every_run_hands_over(&runs),
    ]
}

/// Finding 5 (ours, not the paper's): every run ends in a hand-over. A run without one is
/// not a silent success: it is listed with its reason (the robot held still because the
/// input was stale, uncertain or outside V_OS, or the tool never got close enough).
fn every_run_hands_over(runs: &[&RunResult]) -> Finding {
    let missing: Vec<String> = runs
        .iter()
        .filter(|r| r.metrics.hand_over_time_s.is_none())
        .map(|r| format!("{} ({})", r.name, r.metrics.no_hand_over_reason))
        .collect();
    Finding {
        claim: "every run ends in a hand-over".into(),
        paper: "all tests end in a hand-over (Fig. 9)".into(),
        ours: if missing.is_empty() {
            format!("{} of {} runs", runs.len(), runs.len())
        } else {
            format!(
                "{} of {} runs; no hand-over in: {}",
                runs.len() - missing.len(),
                runs.len(),
                missing.join("; ")
            )
        },
        reproduced: missing.is_empty() && !runs.is_empty(),
    }
}

/// Finding 1: the hand-over happens at R_H in every run.
fn hand_over_at_stop_distance(runs: &[&RunResult], hand_stop_distance_m: f64) -> Finding {
    // 1. Hand-over at R_H in every run: the controller stops at R_H from the hand it senses
    // (the fused one); the true distance differs by the fusion's hand error.
    let range = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), d| (l.min(*d), h.max(*d)))
    };
    let dists: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_distance_m)
        .collect();
    let sensed: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_sensed_distance_m)
        .collect();
    let sigmas: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_hand_sigma_m)
        .collect();
    let all = dists.len() == runs.len() && !runs.is_empty();
    let (lo, hi) = range(&dists);
    let (slo, shi) = range(&sensed);
    let (sig_lo, sig_hi) = range(&sigmas);
    let why = if sig_hi > 0.0 {
        format!(
            "; the robot stops at R_H + k σ_hand from the sensed hand, σ_hand {:.3}–{:.3} m at the hand-over (by design: so that the true hand stays beyond R_H in 95 % of frames)",
            sig_lo, sig_hi
        )
    } else {
        String::new()
    };
    Finding {
        claim: "the hand-over happens in every test at the distance R_H = 0.1 m".into(),
        paper: "all tests at 0.1 m (Fig. 9 b, c)".into(),
        ours: if dists.is_empty() {
            format!("no hand-over in any of {} runs", runs.len())
        } else {
            format!(
                "{} of {} runs; true hand–tool distance at hand-over {:.3}–{:.3} m (to the sensed, fused hand at that tick {:.3}–{:.3} m){why}",
                dists.len(),
                runs.len(),
                lo,
                hi,
                slo,
                shi
            )
        },
        // Judged on the true distance, as the paper's simulation measures it; within 2 cm,
        // the size of the fused hand's error (`BENCHMARKS.md`).
        reproduced: all
            && (hi - hand_stop_distance_m).abs() <= HAND_OVER_DISTANCE_TOLERANCE_M
            && (lo - hand_stop_distance_m).abs() <= HAND_OVER_DISTANCE_TOLERANCE_M,
    }
}

/// Finding 2: the faster the reach, the longer the wait in units of T.
fn waiting_grows_with_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    // 2. Normalised waiting time grows as the human speeds up (smaller factor).
    let mut monotone = true;
    let mut parts = Vec::new();
    for t in tests {
        let mut rs: Vec<&&RunResult> = runs.iter().filter(|r| r.test == *t).collect();
        rs.sort_by(|a, b| a.speed_factor.total_cmp(&b.speed_factor));
        let w: Vec<Option<f64>> = rs.iter().map(|r| r.metrics.waiting_time_t).collect();
        if w.windows(2).any(|p| match (p[0], p[1]) {
            (Some(a), Some(b)) => a < b,
            _ => true,
        }) {
            monotone = false;
        }
        let txt: Vec<String> = rs
            .iter()
            .map(|r| match r.metrics.waiting_time_t {
                Some(x) => format!("{}T: {:.2} T", r.speed_factor, x),
                None => format!("{}T: none", r.speed_factor),
            })
            .collect();
        parts.push(format!("{t}: {}", txt.join(", ")));
    }
    Finding {
        claim: "the faster the human limb, the longer the human waits, in units of T".into(),
        paper: "test 1: > 2.5 T at 0.6 T, almost 0 at 1.6 T; test 3: 1.7 T to almost 4 T".into(),
        ours: parts.join("; "),
        reproduced: monotone && !tests.is_empty(),
    }
}

/// Finding 3: the tool's path barely changes with the human speed.
fn paths_independent_of_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    // 3. Robot paths nearly independent of speed.
    let mut worst = (0.0f64, String::new());
    let mut per_test = Vec::new();
    for t in tests {
        let rs: Vec<&&RunResult> = runs.iter().filter(|r| r.test == *t).collect();
        let Some(reference) = rs
            .iter()
            .find(|r| (r.speed_factor - 1.0).abs() < 1e-9)
            .or(rs.first())
        else {
            continue;
        };
        let ref_path = tool_path(reference);
        let mut dev = 0.0f64;
        for r in &rs {
            let p = tool_path(r);
            dev = dev
                .max(path_deviation_m(&p, &ref_path))
                .max(path_deviation_m(&ref_path, &p));
        }
        per_test.push(format!("{t}: {:.1} mm", dev * 1e3));
        if dev > worst.0 {
            worst = (dev, t.to_string());
        }
    }
    Finding {
        claim: "the robot's paths are nearly independent of the human speed".into(),
        paper: "paths very close for all T; test 4 almost coincide, test 3 most sensitive".into(),
        ours: format!(
            "largest deviation between speeds {:.1} mm ({}); {}",
            worst.0 * 1e3,
            worst.1,
            per_test.join(", ")
        ),
        reproduced: worst.0 < 0.05,
    }
}

/// Finding 4: the hand–tool offset at hand-over does not change with the speed.
fn hand_over_position_independent_of_speed(runs: &[&RunResult], tests: &[&str]) -> Finding {
    // 4. Final hand–tool relative position independent of speed.
    let mut worst_rel = 0.0f64;
    for t in tests {
        let rel: Vec<nalgebra::Vector3<f64>> = runs
            .iter()
            .filter(|r| r.test == *t)
            .filter_map(
                |r| match (r.metrics.hand_over_hand_m, r.metrics.hand_over_tool_m) {
                    (Some(h), Some(e)) => {
                        Some(nalgebra::Vector3::from(h) - nalgebra::Vector3::from(e))
                    }
                    _ => None,
                },
            )
            .collect();
        for a in &rel {
            for b in &rel {
                worst_rel = worst_rel.max((a - b).norm());
            }
        }
    }
    Finding {
        claim: "the final relative position of hand and tool does not change with speed".into(),
        paper: "hand-over positions coincide across speeds (Fig. 9 e)".into(),
        ours: format!(
            "largest spread of (hand − tool) at hand-over across speeds: {:.1} mm",
            worst_rel * 1e3
        ),
        reproduced: worst_rel < 0.03,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_deviation_is_the_directed_hausdorff_distance() {
        let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
        let line = [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)];
        // (0.5, 0.3) is 0.3 from the first segment; (2, 0.5) is 1 from the second.
        assert!((path_deviation_m(&[p(0.5, 0.3)], &line) - 0.3).abs() < 1e-12);
        assert!((path_deviation_m(&[p(0.5, 0.3), p(2.0, 0.5)], &line) - 1.0).abs() < 1e-12);
        // Directed: the polyline's own points are on it, but not the other way round.
        assert_eq!(path_deviation_m(&line, &line), 0.0);
        assert!((path_deviation_m(&line, &[p(0.0, 0.0), p(1.0, 0.0)]) - 1.0).abs() < 1e-12);
        // A one-point reference: plain distances.
        assert!((path_deviation_m(&[p(3.0, 4.0)], &[p(0.0, 0.0)]) - 5.0).abs() < 1e-12);
    }

    /// splitmix64: a seeded stream for the random paths (no dependency needed).
    struct Stream(u64);
    impl Stream {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random walk of `n` points (steps up to `step_m`), or scattered points when
    /// `step_m` is 0; some repeated points (degenerate segments) on the way.
    fn random_path(s: &mut Stream, n: usize, step_m: f64) -> Vec<Point3> {
        let mut p = Point3::new(s.next(), s.next(), s.next());
        (0..n)
            .map(|_| {
                if step_m == 0.0 {
                    p = Point3::new(s.next() * 2.0, s.next() - 0.5, s.next());
                } else if s.next() > 0.1 {
                    p += step_m
                        * nalgebra::Vector3::new(s.next() - 0.5, s.next() - 0.5, s.next() - 0.5);
                }
                p
            })
            .collect()
    }

    #[test]
    fn fast_path_deviation_equals_the_quadratic_scan_on_random_paths() {
        let mut s = Stream(2018);
        for case in 0..300 {
            let (n, m) = (1 + case % 97, 2 + (case * 7) % 131);
            let step = [0.0, 0.001, 0.01, 0.2][case % 4];
            let a = random_path(&mut s, n, step);
            let b = random_path(&mut s, m, [0.0, 0.001, 0.01, 0.2][(case / 4) % 4]);
            for (x, y) in [(&a, &b), (&b, &a), (&a, &a)] {
                let fast = path_deviation_m(x, y);
                let slow = path_deviation_reference_m(x, y);
                assert_eq!(
                    fast.to_bits(),
                    slow.to_bits(),
                    "case {case}: {fast} vs {slow}"
                );
            }
        }
        // Long paths: a deep hierarchy (3,000 segments, nine levels).
        let a = random_path(&mut s, 3000, 0.004);
        let b = random_path(&mut s, 3001, 0.004);
        for (x, y) in [(&a, &b), (&b, &a)] {
            let (fast, slow) = (path_deviation_m(x, y), path_deviation_reference_m(x, y));
            assert_eq!(fast.to_bits(), slow.to_bits(), "long: {fast} vs {slow}");
        }
    }

    #[test]
    fn fast_path_deviation_equals_the_scan_on_non_finite_and_tiny_inputs() {
        let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
        let line = vec![
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(f64::NAN, 1.0),
            p(1.0, 2.0),
            p(1.0, 3.0),
        ];
        let pts = vec![p(0.5, 0.3), p(f64::INFINITY, 0.0), p(2.0, 2.5)];
        let all_nan = vec![p(f64::NAN, 0.0), p(f64::NAN, 1.0)];
        for (x, y) in [
            (&pts, &line),
            (&line, &pts),
            (&pts, &all_nan),
            (&vec![], &line),
            (&pts, &vec![p(0.0, 0.0), p(0.0, 0.0)]),
        ] {
            let (fast, slow) = (path_deviation_m(x, y), path_deviation_reference_m(x, y));
            assert_eq!(fast.to_bits(), slow.to_bits(), "{fast} vs {slow}");
        }
    }
}
