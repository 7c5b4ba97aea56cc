//! Point-to-polyline distances in O((n + m) log m), with the same result as the plain
//! quadratic scan.
//!
//! The directed Hausdorff distance `h(a, b) = max_{p ∈ a} min_{s ∈ segments(b)} d(p, s)`
//! (with `d` = [`handover_core::Segment::distance_to_point`]) is computed with
//! - a bounding-volume hierarchy over the polyline's segments in their own order (a
//!   path's consecutive segments are close to each other, so contiguous index ranges make
//!   tight axis-aligned boxes), searched depth first, nearer child first, pruning a box whose
//!   distance to the point exceeds the best distance found so far;
//! - a warm start: the segment nearest to the previous point of `a` (paths are sampled
//!   finely, so it is usually the nearest one again);
//! - the early exit of Taha & Hanbury (2015): as soon as a segment within the running
//!   maximum is found, the point cannot raise the maximum and the search for it stops.
//!
//! None of the three changes the result: every distance that is taken is computed by the
//! same `distance_to_point` as the quadratic scan, a box is pruned only when its distance
//! exceeds the best by more than a rounding margin, and `min`/`max` of floats do not depend
//! on the order. Segments with a non-finite end give NaN or ∞ in the scan, which `min`
//! ignores, so they are left out; a point with a non-finite coordinate is at ∞ (as in the scan).

use handover_core::{Point3, Segment};

/// Segments per leaf of the hierarchy.
const LEAF_SEGMENTS: usize = 8;

/// One node of the hierarchy: the box of the segments `start..end` (indices into the
/// finite segments) and its children (`None` for a leaf).
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    start: usize,
    end: usize,
    children: Option<(usize, usize)>,
}

/// A polyline's segments in a bounding-volume hierarchy, for nearest-segment queries.
#[derive(Debug, Clone)]
pub(crate) struct SegmentTree {
    segments: Vec<Segment>,
    nodes: Vec<Node>,
    /// Rounding margin (m) a box's distance must exceed the best by to be pruned: 10⁻⁹ of
    /// the largest coordinate (the rounding of a distance is about 10⁻¹⁶ of it).
    margin_m: f64,
}

impl SegmentTree {
    /// The tree of the polyline through `points` (its finite segments only).
    pub(crate) fn new(points: &[Point3]) -> Self {
        let segments: Vec<Segment> = points
            .windows(2)
            .filter(|w| w[0].iter().chain(w[1].iter()).all(|c| c.is_finite()))
            .map(|w| Segment::new(w[0], w[1]))
            .collect();
        let scale = segments
            .iter()
            .flat_map(|s| s.a.iter().chain(s.b.iter()))
            .fold(0.0f64, |m, c| m.max(c.abs()));
        let mut tree = Self {
            segments,
            nodes: Vec::new(),
            margin_m: 1e-9 * (1.0 + scale),
        };
        if !tree.segments.is_empty() {
            tree.build(0, tree.segments.len());
        }
        tree
    }

    /// True when the polyline has no finite segment.
    pub(crate) fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Builds the node of `start..end` and its subtree; returns its index.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for s in &self.segments[start..end] {
            for p in [s.a, s.b] {
                for i in 0..3 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
        }
        let index = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            start,
            end,
            children: None,
        });
        if end - start > LEAF_SEGMENTS {
            let mid = start + (end - start) / 2;
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[index].children = Some((left, right));
        }
        index
    }

    /// Distance (m) from `p` to the box of node `n` (0 inside).
    fn box_distance(&self, n: usize, p: &Point3) -> f64 {
        let node = &self.nodes[n];
        let mut sq = 0.0;
        for i in 0..3 {
            let d = (node.lo[i] - p[i]).max(p[i] - node.hi[i]).max(0.0);
            sq += d * d;
        }
        sq.sqrt()
    }

    /// The smallest distance (m) from `p` to a segment and that segment's index, starting
    /// from segment `hint`; the search stops early once the best is at most `enough_m`
    /// (then the distance returned is ≤ `enough_m` but may not be the smallest).
    /// `p` must be finite and the tree non-empty.
    fn nearest(&self, p: &Point3, hint: usize, enough_m: f64) -> (f64, usize) {
        let hint = hint.min(self.segments.len() - 1);
        let mut best = (self.segments[hint].distance_to_point(p), hint);
        if best.0 <= enough_m {
            return best;
        }
        // The rounding margin grows with the point's own size, too.
        let margin_m = self.margin_m + 1e-9 * p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            if self.box_distance(n, p) > best.0 + margin_m {
                continue;
            }
            let node = self.nodes[n];
            match node.children {
                None => {
                    for i in node.start..node.end {
                        let d = self.segments[i].distance_to_point(p);
                        if d < best.0 {
                            best = (d, i);
                            if d <= enough_m {
                                return best;
                            }
                        }
                    }
                }
                Some((l, r)) => {
                    // Nearer child on top of the stack.
                    let (dl, dr) = (self.box_distance(l, p), self.box_distance(r, p));
                    if dl <= dr {
                        stack.push(r);
                        stack.push(l);
                    } else {
                        stack.push(l);
                        stack.push(r);
                    }
                }
            }
        }
        best
    }
}

/// `max_{p ∈ a} min_s d(p, s)` over the segments `s` of the polyline `b` (at least two
/// points), starting from 0; as the quadratic scan computes it (module docs).
pub(crate) fn directed_hausdorff_to_polyline_m(a: &[Point3], b: &[Point3]) -> f64 {
    let tree = SegmentTree::new(b);
    let mut worst = 0.0f64;
    let mut hint = 0usize;
    for p in a {
        if tree.is_empty() || !p.iter().all(|c| c.is_finite()) {
            // Every distance is NaN or ∞: the scan's `min` stays at ∞.
            worst = worst.max(f64::INFINITY);
            continue;
        }
        let (d, i) = tree.nearest(p, hint, worst);
        hint = i;
        worst = worst.max(d);
    }
    worst
}
