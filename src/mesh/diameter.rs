//! The exact diameter D of a point set: the longest distance between two of its points
//! (the paper's D in eq. 7).
//!
//! Brute force is quadratic; instead the points go into a small kd-tree of bounding
//! boxes, and pairs of boxes are examined farthest-bound first. A pair whose largest
//! possible distance cannot beat the best pair found so far is dropped, so the search
//! ends after a small fraction of the pairs while the answer stays exact. The initial
//! best comes from the extreme points along 13 directions.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::{DVec3, Vec3};

const LEAF_SIZE: usize = 24;

struct BoxNode {
    min: DVec3,
    max: DVec3,
    start: usize,
    end: usize,
    children: Option<(usize, usize)>,
}

struct Pair {
    bound: f64,
    a: usize,
    b: usize,
}

impl PartialEq for Pair {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Pair {}
impl PartialOrd for Pair {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pair {
    fn cmp(&self, other: &Self) -> Ordering {
        self.bound.total_cmp(&other.bound).then(other.a.cmp(&self.a)).then(other.b.cmp(&self.b))
    }
}

/// The exact diameter of `points` (0 for fewer than two points). Non-finite points are
/// ignored.
pub fn diameter(points: &[Vec3]) -> f32 {
    let pts: Vec<DVec3> = points.iter().filter(|p| p.is_finite()).map(|p| p.as_dvec3()).collect();
    if pts.len() < 2 {
        return 0.0;
    }
    let mut best = initial_bound(&pts);
    let pts = candidates(pts, best);
    if pts.len() < 2 {
        return best.sqrt() as f32;
    }
    let mut order: Vec<usize> = (0..pts.len()).collect();
    let mut nodes = Vec::new();
    build(&pts, &mut order, 0, pts.len(), &mut nodes);
    let sorted: Vec<DVec3> = order.iter().map(|&i| pts[i]).collect();

    let mut heap = BinaryHeap::new();
    heap.push(Pair { bound: box_bound(&nodes[0], &nodes[0]), a: 0, b: 0 });
    while let Some(Pair { bound, a, b }) = heap.pop() {
        if bound <= best {
            break;
        }
        let (na, nb) = (&nodes[a], &nodes[b]);
        match (na.children, nb.children) {
            (None, None) => {
                for i in na.start..na.end {
                    let from = if a == b { i + 1 } else { nb.start };
                    for j in from..nb.end {
                        best = best.max(sorted[i].distance_squared(sorted[j]));
                    }
                }
            }
            _ => {
                // Split the node with the larger box (or the one that can be split).
                let split_a = match (na.children, nb.children) {
                    (Some(_), None) => true,
                    (None, Some(_)) => false,
                    _ => (na.max - na.min).length_squared() >= (nb.max - nb.min).length_squared(),
                };
                if a == b {
                    let (l, r) = na.children.expect("a non-leaf has children");
                    for (x, y) in [(l, l), (l, r), (r, r)] {
                        push(&mut heap, &nodes, x, y, best);
                    }
                } else if split_a {
                    let (l, r) = na.children.expect("split_a implies children");
                    push(&mut heap, &nodes, l, b, best);
                    push(&mut heap, &nodes, r, b, best);
                } else {
                    let (l, r) = nb.children.expect("!split_a implies children");
                    push(&mut heap, &nodes, a, l, best);
                    push(&mut heap, &nodes, a, r, best);
                }
            }
        }
    }
    best.sqrt() as f32
}

fn push(heap: &mut BinaryHeap<Pair>, nodes: &[BoxNode], a: usize, b: usize, best: f64) {
    let bound = box_bound(&nodes[a], &nodes[b]);
    if bound > best {
        heap.push(Pair { bound, a, b });
    }
}

/// The largest squared distance between any point of box `a` and any point of box `b`.
fn box_bound(a: &BoxNode, b: &BoxNode) -> f64 {
    let span = (a.max - b.min).abs().max((b.max - a.min).abs());
    span.length_squared()
}

fn build(pts: &[DVec3], order: &mut [usize], start: usize, end: usize, nodes: &mut Vec<BoxNode>) -> usize {
    let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &i in &order[start..end] {
        min = min.min(pts[i]);
        max = max.max(pts[i]);
    }
    let id = nodes.len();
    nodes.push(BoxNode { min, max, start, end, children: None });
    if end - start > LEAF_SIZE {
        let extent = max - min;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        order[start..end]
            .select_nth_unstable_by(mid - start, |&i, &j| pts[i][axis].total_cmp(&pts[j][axis]).then(i.cmp(&j)));
        let l = build(pts, order, start, mid, nodes);
        let r = build(pts, order, mid, end, nodes);
        nodes[id].children = Some((l, r));
    }
    id
}

/// The points that can be an end of a pair longer than √`best`: p is one only if
/// |p − c| + r > √best, with c the centre of the bounding box and r the largest |q − c|
/// (the triangle inequality bounds |p − q| by |p − c| + |q − c|). On a closed surface
/// that leaves a thin shell of the farthest points. The bound is loosened by a relative
/// 1e-9, far above f64 rounding, so no point that could win is dropped.
fn candidates(pts: Vec<DVec3>, best: f64) -> Vec<DVec3> {
    let (min, max) = pts
        .iter()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let centre = (min + max) * 0.5;
    let radius = pts.iter().map(|p| p.distance(centre)).fold(0.0f64, f64::max);
    let needed = best.sqrt() * (1.0 - 1e-9) - radius;
    if !needed.is_finite() || needed <= 0.0 {
        return pts;
    }
    pts.into_iter().filter(|p| p.distance(centre) >= needed).collect()
}

/// A lower bound on D²: the longest distance among the extreme points of 13 directions.
fn initial_bound(pts: &[DVec3]) -> f64 {
    let mut dirs = Vec::new();
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                let d = DVec3::new(x as f64, y as f64, z as f64);
                // One of each opposite pair: the first non-zero coordinate is positive.
                let first = [x, y, z].into_iter().find(|&c| c != 0);
                if first == Some(1) {
                    dirs.push(d);
                }
            }
        }
    }
    // Each direction's lowest and highest projection so far (the first point wins ties),
    // all directions in one pass over the points.
    let first = pts[0];
    let mut low: Vec<(f64, DVec3)> = dirs.iter().map(|&d| (first.dot(d), first)).collect();
    let mut high = low.clone();
    for &p in &pts[1..] {
        for ((&d, lo), hi) in dirs.iter().zip(&mut low).zip(&mut high) {
            let along = p.dot(d);
            if along < lo.0 {
                *lo = (along, p);
            }
            if along > hi.0 {
                *hi = (along, p);
            }
        }
    }
    let extremes: Vec<DVec3> = low.iter().zip(&high).flat_map(|(lo, hi)| [lo.1, hi.1]).collect();
    let mut best: f64 = 0.0;
    for (i, a) in extremes.iter().enumerate() {
        for b in &extremes[i + 1..] {
            best = best.max(a.distance_squared(*b));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(points: &[Vec3]) -> f32 {
        let mut best = 0.0f64;
        for (i, a) in points.iter().enumerate() {
            for b in &points[i + 1..] {
                best = best.max(a.as_dvec3().distance_squared(b.as_dvec3()));
            }
        }
        best.sqrt() as f32
    }

    #[test]
    fn the_shell_filter_keeps_every_point_that_can_win() {
        // A filled ball and one far point off every one of the 13 directions: the longest
        // pair runs from it to a point of the ball's far side that no direction picks, so
        // the search over the filtered points, not the bound, must find it.
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let mut cloud: Vec<Vec3> = (0..3000).map(|_| Vec3::new(next(), next(), next())).collect();
        cloud.retain(|p| p.length() <= 1.0);
        cloud.push(Vec3::new(2.0, 1.0, 0.3).normalize() * 1.6);
        let pts: Vec<DVec3> = cloud.iter().map(|p| p.as_dvec3()).collect();
        let exact = brute(&cloud);
        assert!(initial_bound(&pts).sqrt() < f64::from(exact) - 1e-4, "the bound alone must fall short");
        let kept = candidates(pts.clone(), initial_bound(&pts));
        assert!(kept.len() < pts.len() / 2, "{} of {} kept", kept.len(), pts.len());
        assert_eq!(diameter(&cloud), exact);
    }

    #[test]
    fn small_sets() {
        assert_eq!(diameter(&[]), 0.0);
        assert_eq!(diameter(&[Vec3::ONE]), 0.0);
        assert_eq!(diameter(&[Vec3::ZERO, Vec3::new(3.0, 4.0, 0.0)]), 5.0);
    }

    #[test]
    fn matches_brute_force_on_a_sphere_a_plane_and_a_spiral() {
        let mut sphere = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (t, p) = (i as f32 * 0.157, j as f32 * 0.0785);
                sphere.push(Vec3::new(t.cos() * p.sin(), t.sin() * p.sin(), p.cos() * 1.3));
            }
        }
        let plane: Vec<Vec3> = (0..900).map(|i| Vec3::new((i % 30) as f32, (i / 30) as f32 * 0.7, 0.0)).collect();
        let spiral: Vec<Vec3> = (0..700)
            .map(|i| {
                let t = i as f32 * 0.05;
                Vec3::new(t.cos() * t, t.sin() * t, (t * 3.0).sin())
            })
            .collect();
        for set in [sphere, plane, spiral] {
            assert_eq!(diameter(&set), brute(&set));
        }
    }
}
