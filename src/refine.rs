//! Energy and Hausdorff refinement of a falloff: Ilie, Negrescu and Stanomir, *Energy
//! minimization tool for generating composite facial expressions in 3D facial
//! animations*, §2 and §4 (eqs. 1, 2, 3, 4, 9), read as DESIGN.md §4 fixes it.
//!
//! [`energy`] (eq. 1) is how far a node travels at weight w; [`total_energy`] (eq. 2)
//! sums it outside the selection. [`hausdorff`] (eq. 3) and [`hausdorff_two_sided`]
//! (eq. 4) measure point sets. [`refined_weight`] is condition (9) for one node:
//! a node on ring n of its owner b may not travel farther than the two-sided Hausdorff
//! distance between ring n − 1 of b in the input and the same nodes in the result (or, with
//! [`Refine::HausdorffTarget`], in the target); where it does, its weight drops so that it
//! travels exactly that far. [`crate::falloff::region_falloff`] applies the condition level
//! by level through the crate-internal `refine_weights`.
//!
//! Distances and energies are in model units; weights stay in [0, 1] and are only ever
//! lowered. Degenerate input: empty sets follow the max–min definitions (HD(∅, B) = 0,
//! HD(A, ∅) = +∞ for non-empty A); NaN distances are skipped by the minimum, so a point
//! with NaN coordinates has no nearest point and makes the distance +∞, which lowers no
//! weight. Nothing here panics, and the result does not depend on rayon's thread count.

use glam::Vec3;
use rayon::prelude::*;

use crate::falloff::{BorderRings, Refine};

/// Marks "no owner" in the per-node owner array (the same sentinel as falloff's).
const NONE: u32 = u32::MAX;

/// E_v(w) = w · ‖p_in − p_t‖ (eq. 1): the distance node v travels at weight w, in model
/// units.
pub fn energy(w: f32, p_in: Vec3, p_t: Vec3) -> f32 {
    w * p_in.distance(p_t)
}

/// E_T = Σ E_v(w_v) over the nodes outside the selection (eq. 2), in model units.
///
/// Nodes with weight 0 add nothing (and so cannot turn the sum into NaN through 0 · ∞).
/// Summed in f64 in node order, so the value is reproducible. Slices are read up to the
/// shortest one.
pub fn total_energy(weights: &[f32], p_in: &[Vec3], p_t: &[Vec3], selected: &[bool]) -> f32 {
    let mut sum = 0.0f64;
    for (((&w, &a), &b), &s) in weights.iter().zip(p_in).zip(p_t).zip(selected) {
        if !s && w != 0.0 {
            sum += f64::from(energy(w, a, b));
        }
    }
    sum as f32
}

/// HD(A, B) = max over a ∈ A of min over b ∈ B of ‖a − b‖ (eq. 3): one-sided, so
/// HD(A, B) ≠ HD(B, A) in general. 0 for an empty A, +∞ for a non-empty A and empty B.
pub fn hausdorff(a: &[Vec3], b: &[Vec3]) -> f32 {
    directed_squared(a, b, 0.0, f32::INFINITY).sqrt()
}

/// HD_s(A, B) = max(HD(A, B), HD(B, A)) (eq. 4), the symmetric Hausdorff distance.
pub fn hausdorff_two_sided(a: &[Vec3], b: &[Vec3]) -> f32 {
    hausdorff_two_sided_until(a, b, f32::INFINITY)
}

/// Eq. 4 for a caller that only needs to know whether HD_s reaches `stop`: returns HD_s
/// exactly when HD_s < `stop`, else some value from `stop` up to HD_s. Refinement passes the
/// largest energy it must compare, so sets far apart cost little.
fn hausdorff_two_sided_until(a: &[Vec3], b: &[Vec3], stop: f32) -> f32 {
    let bound = box_lower_bound(&Bounds::of(a.iter().copied()), &Bounds::of(b.iter().copied()));
    if bound >= stop {
        return bound;
    }
    hausdorff_two_sided_scan(a, b, stop)
}

/// [`hausdorff_two_sided_until`] without the bounding-box test.
fn hausdorff_two_sided_scan(a: &[Vec3], b: &[Vec3], stop: f32) -> f32 {
    let forward = directed_squared(a, b, 0.0, stop);
    if forward.sqrt() >= stop {
        return forward.sqrt();
    }
    // Only a backward value above the forward one changes the maximum.
    directed_squared(b, a, forward, stop).sqrt()
}

/// max(floor_sq, HD(A, B)²), exact, by early breaking (Taha and Hanbury 2015): the scan of
/// B for one a stops as soon as a point within the running maximum turns up, because that
/// a can no longer raise it. The scan starts at a's own index, where the point that
/// corresponds to a sits when A and B are one ring in two poses. Returns early once the
/// root of the running maximum reaches `stop`.
fn directed_squared(a: &[Vec3], b: &[Vec3], floor_sq: f32, stop: f32) -> f32 {
    let mut max_sq = floor_sq;
    for (i, &pa) in a.iter().enumerate() {
        let start = if b.is_empty() { 0 } else { i % b.len() };
        let mut min_sq = f32::INFINITY;
        for &pb in b[start..].iter().chain(&b[..start]) {
            let d = pa.distance_squared(pb);
            // A NaN distance fails the comparison, so it is skipped.
            if d < min_sq {
                min_sq = d;
                if min_sq <= max_sq {
                    break;
                }
            }
        }
        if min_sq > max_sq {
            max_sq = min_sq;
            // Compared after the root, so the early answer is never below `stop`.
            if max_sq.sqrt() >= stop {
                break;
            }
        }
    }
    max_sq
}

/// An axis-aligned bounding box; empty when `lo` > `hi`.
struct Bounds {
    lo: Vec3,
    hi: Vec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds { lo: Vec3::INFINITY, hi: Vec3::NEG_INFINITY };

    /// NaN coordinates are left out (`min`/`max` ignore them).
    fn add(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }

    fn of(points: impl Iterator<Item = Vec3>) -> Bounds {
        let mut bounds = Bounds::EMPTY;
        points.for_each(|p| bounds.add(p));
        bounds
    }
}

/// A lower bound on HD_s(A, B) from the bounding boxes of A and B: each side of one box
/// lies within HD_s of the same side of the other, since every point of one set has a
/// point of the other within HD_s. One pass, no gathering, and it settles most rings that
/// move rigidly.
fn box_lower_bound(a: &Bounds, b: &Bounds) -> f32 {
    let gap = (a.lo - b.lo).abs().max((a.hi - b.hi).abs()).max_element();
    // An empty box, NaN or ∞ − ∞ says nothing; 0 is always a lower bound. The margin keeps
    // the bound below HD_s as computed in floats, whose distances round by a few ulps.
    if gap.is_finite() {
        gap * (1.0 - 8.0 * f32::EPSILON)
    } else {
        0.0
    }
}

/// Condition (9) for one node: keeps `w` when E_v(w) ≤ HD_s, else returns the weight whose
/// energy equals HD_s, HD_s / ‖p_in − p_t‖. Never above `w`; a NaN energy or HD_s keeps `w`.
pub fn refined_weight(w: f32, p_in: Vec3, p_t: Vec3, hd_s: f32) -> f32 {
    if energy(w, p_in, p_t) > hd_s {
        // E_v > HD_s ≥ 0 makes the distance positive; `min` absorbs rounding.
        (hd_s / p_in.distance(p_t)).min(w)
    } else {
        w
    }
}

/// The node's position in the region's result, p_in + w · (p_t − p_in); exactly p_t at
/// full weight, so ring 0 (the border node) lands on its target.
fn result_position(w: f32, p_in: Vec3, p_t: Vec3) -> Vec3 {
    if w >= 1.0 {
        p_t
    } else {
        p_in + w * (p_t - p_in)
    }
}

/// The nodes that have an owner, sorted by (ring, owner, node id): two stable counting
/// sorts, owner first, over nodes taken in id order. Linear, where a comparison sort of a
/// whole face's falloff costs more than the rest of the refinement.
fn by_level_then_owner(owner: &[u32], ring: &[u32], n_owners: usize) -> Vec<u32> {
    let owned: Vec<u32> = (0..owner.len() as u32).filter(|&v| owner[v as usize] != NONE).collect();
    let by_owner = counting_sort(&owned, n_owners, |v| owner[v as usize] as usize);
    let n_levels = owned.iter().map(|&v| ring[v as usize] as usize + 1).max().unwrap_or(0);
    counting_sort(&by_owner, n_levels, |v| ring[v as usize] as usize)
}

/// Stable sort of `items` by `key`, which must be below `n_keys`.
fn counting_sort(items: &[u32], n_keys: usize, key: impl Fn(u32) -> usize) -> Vec<u32> {
    let mut starts = vec![0usize; n_keys + 1];
    for &item in items {
        starts[key(item) + 1] += 1;
    }
    for i in 0..n_keys {
        starts[i + 1] += starts[i];
    }
    let mut sorted = vec![0; items.len()];
    for &item in items {
        let slot = &mut starts[key(item)];
        sorted[*slot] = item;
        *slot += 1;
    }
    sorted
}

/// Lowers `weights` by condition (9), DESIGN.md §4; returns how many it lowered.
///
/// `owner[v]` is the position of v's owner in `rings` (or [`NONE`]) and `ring[v]` its ring
/// index there; `rings[pos]` must hold at least rings 0..`ring[v]` of that owner. Levels
/// n = 1, 2, … run in order; within a level every HD_s is computed from the weights left by
/// the levels before it, and only then are the level's weights changed, so the result does
/// not depend on the order of nodes or on the thread count. Each (owner, n − 1) HD_s is
/// computed once for all of its nodes on level n.
pub(crate) fn refine_weights(
    weights: &mut [f32],
    owner: &[u32],
    ring: &[u32],
    rings: &[BorderRings],
    p_in: &[Vec3],
    p_t: &[Vec3],
    mode: Refine,
) -> usize {
    if mode == Refine::None {
        return 0;
    }
    let order = by_level_then_owner(owner, ring, rings.len());
    let key = |v: u32| (ring[v as usize], owner[v as usize]);
    // chunk_by yields non-empty slices, so `group[0]` below exists.
    let groups: Vec<&[u32]> = order.chunk_by(|&x, &y| key(x) == key(y)).collect();

    let mut n_lowered = 0;
    for level in groups.chunk_by(|g, h| ring[g[0] as usize] == ring[h[0] as usize]) {
        let snapshot: &[f32] = weights;
        let limits: Vec<f32> = level
            .par_iter()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(before, after), group| {
                    let first = group[0] as usize;
                    let previous = ring[first]
                        .checked_sub(1)
                        .and_then(|n| Some(rings.get(owner[first] as usize)?.ring(n as usize)))
                        .unwrap_or_default();
                    if previous.is_empty() {
                        // Unreachable (an owned node has ring ≥ 1 and its owner's rings
                        // reach ring − 1); no ring, no constraint.
                        return f32::INFINITY;
                    }
                    let largest = group.iter().fold(0.0f32, |m, &v| {
                        let v = v as usize;
                        m.max(energy(snapshot[v], p_in[v], p_t[v]))
                    });
                    let after_position = |u: usize| match mode {
                        Refine::HausdorffTarget => p_t[u],
                        _ => result_position(snapshot[u], p_in[u], p_t[u]),
                    };
                    // Most rings are settled by their boxes; gather only the others.
                    let (mut box_before, mut box_after) = (Bounds::EMPTY, Bounds::EMPTY);
                    for &u in previous {
                        box_before.add(p_in[u as usize]);
                        box_after.add(after_position(u as usize));
                    }
                    let bound = box_lower_bound(&box_before, &box_after);
                    if bound >= largest {
                        return bound;
                    }
                    before.clear();
                    after.clear();
                    before.extend(previous.iter().map(|&u| p_in[u as usize]));
                    after.extend(previous.iter().map(|&u| after_position(u as usize)));
                    hausdorff_two_sided_scan(before, after, largest)
                },
            )
            .collect();
        for (group, &limit) in level.iter().zip(&limits) {
            for &v in group.iter() {
                let v = v as usize;
                let w = refined_weight(weights[v], p_in[v], p_t[v], limit);
                if w < weights[v] {
                    weights[v] = w;
                    n_lowered += 1;
                }
            }
        }
    }
    n_lowered
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falloff::{region_falloff, Curve, CurveShape, FalloffParams, RingRule};
    use crate::mesh::NodeGraph;
    use proptest::prelude::*;

    fn v(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z)
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-6
    }

    fn path(n: u32) -> NodeGraph {
        NodeGraph::from_edges(n as usize, (1..n).map(|i| (i - 1, i)))
    }

    #[test]
    fn energy_eq1_and_total_eq2() {
        // 0.5·‖(0, 3, 4)‖ = 0.5·5 = 2.5
        assert_eq!(energy(0.5, v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0)), 2.5);
        assert_eq!(energy(0.0, v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0)), 0.0);
        // Nodes 1 and 2 outside the selection: 0.5·2 + 0.25·4 = 2; node 0 (selected, 1·1) and
        // node 3 (weight 0, infinitely far) add nothing.
        let p_in = [v(0.0, 0.0, 0.0); 4];
        let p_t = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(0.0, 4.0, 0.0), v(f32::INFINITY, 0.0, 0.0)];
        let total = total_energy(&[1.0, 0.5, 0.25, 0.0], &p_in, &p_t, &[true, false, false, false]);
        assert_eq!(total, 2.0);
    }

    #[test]
    fn hausdorff_eq3_eq4() {
        let a = [v(0.0, 0.0, 0.0), v(4.0, 0.0, 0.0)];
        let b = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(10.0, 0.0, 0.0)];
        // (A, B, HD(A,B), HD(B,A), HD_s)
        // A→B: 0 → min(1, 2, 10) = 1; 4 → min(3, 2, 6) = 2; max 2.
        // B→A: 1 → 1; 2 → 2; 10 → 6; max 6.
        type Case<'a> = (&'a [Vec3], &'a [Vec3], f32, f32, f32);
        let cases: [Case; 5] = [
            (&a, &b, 2.0, 6.0, 6.0),
            // {0, (1,0,0)} vs {0}: 1 one way, 0 the other.
            (&[v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0)], &[v(0.0, 0.0, 0.0)], 1.0, 0.0, 1.0),
            // Single points: their distance, √(9 + 16) = 5.
            (&[v(0.0, 0.0, 0.0)], &[v(3.0, 4.0, 0.0)], 5.0, 5.0, 5.0),
            // Equal sets in another order.
            (&[v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)], &[v(0.0, 1.0, 0.0), v(1.0, 0.0, 0.0)], 0.0, 0.0, 0.0),
            // Empty A: 0 forward, ∞ backward.
            (&[], &[v(0.0, 0.0, 0.0)], 0.0, f32::INFINITY, f32::INFINITY),
        ];
        for (i, (a, b, ab, ba, s)) in cases.into_iter().enumerate() {
            assert_eq!(hausdorff(a, b), ab, "case {i} HD(A, B)");
            assert_eq!(hausdorff(b, a), ba, "case {i} HD(B, A)");
            assert_eq!(hausdorff_two_sided(a, b), s, "case {i} HD_s");
            assert_eq!(hausdorff_two_sided(b, a), s, "case {i} HD_s symmetric");
        }
        assert_eq!(hausdorff(&[], &[]), 0.0);
        // A NaN point has no nearest point.
        assert_eq!(hausdorff(&[Vec3::NAN], &[v(0.0, 0.0, 0.0)]), f32::INFINITY);
        assert_eq!(hausdorff(&[v(0.0, 0.0, 0.0)], &[Vec3::NAN, v(0.0, 2.0, 0.0)]), 2.0);
    }

    #[test]
    fn box_bound_is_below_hd() {
        let a = [v(0.0, 0.0, 0.0), v(4.0, 0.0, 0.0)];
        let b = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(10.0, 0.0, 0.0)];
        // max(|0 − 1|, |4 − 10|) = 6 = HD_s here, less the rounding margin.
        let bounds = |s: &[Vec3]| Bounds::of(s.iter().copied());
        let bound = box_lower_bound(&bounds(&a), &bounds(&b));
        assert!(bound <= 6.0 && bound > 5.9999, "{bound}");
        assert_eq!(box_lower_bound(&bounds(&a), &bounds(&[])), 0.0);
        assert_eq!(box_lower_bound(&bounds(&[]), &bounds(&[])), 0.0);
        assert_eq!(box_lower_bound(&bounds(&[Vec3::INFINITY]), &bounds(&[Vec3::INFINITY])), 0.0);
    }

    #[test]
    fn refined_weight_eq9() {
        let o = v(0.0, 0.0, 0.0);
        // (w, p_t, HD_s, want)
        for (w, p_t, hd, want) in [
            (0.75, v(0.0, 2.0, 0.0), 1.0, 0.5),     // E = 1.5 > 1 → 1/2
            (0.5, v(0.0, 4.0, 0.0), 1.0, 0.25),     // E = 2 > 1 → 1/4
            (0.25, v(0.0, 0.0, 2.0), 1.0, 0.25),    // E = 0.5 ≤ 1 → kept
            (0.5, v(0.0, 2.0, 0.0), 1.0, 0.5),      // E = 1 = HD_s → kept (≤)
            (0.8, v(0.0, 5.0, 0.0), 0.0, 0.0),      // HD_s = 0 → 0
            (0.8, o, 0.0, 0.8),                     // a node that does not move
            (0.8, v(0.0, 5.0, 0.0), f32::NAN, 0.8), // NaN HD_s lowers nothing
            (0.8, Vec3::NAN, 1.0, 0.8),             // NaN energy lowers nothing
        ] {
            assert_eq!(refined_weight(w, o, p_t, hd), want, "w={w} p_t={p_t} HD_s={hd}");
        }
    }

    fn linear_params(rings: RingRule, refine: Refine) -> FalloffParams {
        FalloffParams { rings, curve: Curve::pure(CurveShape::Linear), refine, ..FalloffParams::default() }
    }

    #[test]
    fn refinement_on_a_four_node_path() {
        // 0-1-2-3 along x, selection {0}, Nr = 3, linear: 3/4, 2/4, 1/4 on nodes 1, 2, 3.
        // Displacements: Δ0 = (0,1,0), Δ1 = (0,2,0), Δ2 = (0,4,0), Δ3 = (0,0,2).
        // hausdorff (result positions):
        //   n=1: HD_s({p0}, {p0 + Δ0}) = 1;  E1 = 0.75·2 = 1.5 > 1 → w1 = 1/2, p_r1 = (1,1,0)
        //   n=2: HD_s({(1,0,0)}, {(1,1,0)}) = 1;  E2 = 0.5·4 = 2 > 1 → w2 = 1/4, p_r2 = (2,1,0)
        //   n=3: HD_s({(2,0,0)}, {(2,1,0)}) = 1;  E3 = 0.25·2 = 0.5 ≤ 1 → kept
        // hausdorff-target (target positions):
        //   n=1: as above, w1 = 1/2
        //   n=2: HD_s({(1,0,0)}, {(1,2,0)}) = 2;  E2 = 2 ≤ 2 → kept at 1/2
        //   n=3: HD_s({(2,0,0)}, {(2,4,0)}) = 4;  E3 = 0.5 → kept
        let g = path(4);
        let p_in: Vec<Vec3> = (0..4).map(|i| v(i as f32, 0.0, 0.0)).collect();
        let delta = [v(0.0, 1.0, 0.0), v(0.0, 2.0, 0.0), v(0.0, 4.0, 0.0), v(0.0, 0.0, 2.0)];
        let p_t: Vec<Vec3> = p_in.iter().zip(delta).map(|(p, d)| *p + d).collect();
        let sel = [true, false, false, false];
        // (mode, weights, E_T, lowered)
        // E_T: 0.5·2 + 0.25·4 + 0.25·2 = 2.5; target: 0.5·2 + 0.5·4 + 0.25·2 = 3.5;
        // unrefined: 1.5 + 2 + 0.5 = 4.
        for (mode, want, e_t, lowered) in [
            (Refine::Hausdorff, [1.0, 0.5, 0.25, 0.25], 2.5, 2),
            (Refine::HausdorffTarget, [1.0, 0.5, 0.5, 0.25], 3.5, 1),
            (Refine::None, [1.0, 0.75, 0.5, 0.25], 4.0, 0),
        ] {
            let f = region_falloff(&g, &p_in, &p_t, &sel, 3.0, 1, &linear_params(RingRule::Fixed(3), mode));
            assert_eq!(f.weights(), &want, "{mode:?}");
            assert!(close(f.energy(), e_t), "{mode:?}: E_T {}", f.energy());
            assert!(close(f.energy_unrefined(), 4.0));
            assert_eq!(f.n_lowered(), lowered, "{mode:?}");
        }
    }

    #[test]
    fn refinement_reads_a_level_before_it_changes() {
        // Path 0-1-2-3-4-5 along x, selection {0, 3}; D = 100, σ = 1, linear curve.
        // d(0) = 5 → Nr = ⌊1 + 5⌋ = 6; d(3) = 1 → Nr = 2.
        // From 0: node 1 ring 1 (6/7), node 2 ring 2 (5/7). From 3: ring 1 = {2, 4} at 2/3,
        // ring 2 = {1, 5} at 1/3. Node 2 keeps 5/7 from 0, so it is on level 2 although it
        // lies in ring 1 of border 3.
        // Level 1: node 1: E = 6/7·1 ≤ HD_s = 5, kept.
        //          node 4: E = 2/3·3 = 2 > HD_s = 1 → 1/3; result (4, 1, 0).
        // Level 2: node 2 (owner 0): ring 1 of 0 = {1}: HD_s = 6/7; E = 5/7·2 = 10/7 → 3/7.
        //          node 5 (owner 3): ring 1 of 3 = {2, 4}, read before level 2 changes:
        //          input {(2,0,0), (4,0,0)}, result {(2,10/7,0), (4,1,0)}: HD_s = 10/7
        //          (each point's nearest is its own counterpart). E = 1/3·4 = 4/3 ≤ 10/7,
        //          kept. Had node 2 been lowered first, HD_s would be max(6/7, 1) = 1 and
        //          node 5 would drop to 1/4.
        // E_T = 6/7·1 + 3/7·2 + 1/3·3 + 1/3·4 = 12/7 + 7/3 = 85/21.
        let g = path(6);
        let p_in: Vec<Vec3> = (0..6).map(|i| v(i as f32, 0.0, 0.0)).collect();
        let delta = [
            v(0.0, 5.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.0, 2.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.0, 3.0, 0.0),
            v(0.0, 0.0, 4.0),
        ];
        let p_t: Vec<Vec3> = p_in.iter().zip(delta).map(|(p, d)| *p + d).collect();
        let sel = [true, false, false, true, false, false];
        let f = region_falloff(&g, &p_in, &p_t, &sel, 100.0, 1, &linear_params(RingRule::Paper, Refine::Hausdorff));
        assert_eq!(f.ring_counts(), &[6, 2]);
        let owners: Vec<_> = (0..6).map(|n| (f.owner(n), f.ring(n))).collect();
        assert_eq!(
            owners,
            [
                (None, None),
                (Some(0), Some(1)),
                (Some(0), Some(2)),
                (None, None),
                (Some(3), Some(1)),
                (Some(3), Some(2))
            ]
        );
        let want = [1.0, 6.0 / 7.0, 3.0 / 7.0, 1.0, 1.0 / 3.0, 1.0 / 3.0];
        for (n, (&got, want)) in f.weights().iter().zip(want).enumerate() {
            assert!(close(got, want), "node {n}: {got} vs {want}");
        }
        assert!(close(f.energy(), 85.0 / 21.0), "E_T {}", f.energy());
        assert_eq!(f.n_lowered(), 2);
    }

    fn points(max: usize) -> impl Strategy<Value = Vec<Vec3>> {
        proptest::collection::vec((-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| v(x, y, z)), 0..max)
    }

    /// Eq. 3 by its definition, without early breaks: the oracle.
    fn brute_force(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter().map(|&p| b.iter().map(|&q| p.distance(q)).fold(f32::INFINITY, f32::min)).fold(0.0, f32::max)
    }

    proptest! {
        #[test]
        fn early_breaks_do_not_change_hd(a in points(24), b in points(24), stop in 0.0f32..4.0) {
            prop_assert_eq!(hausdorff(&a, &b), brute_force(&a, &b));
            let exact = brute_force(&a, &b).max(brute_force(&b, &a));
            prop_assert_eq!(hausdorff_two_sided(&a, &b), exact);
            let bounded = hausdorff_two_sided_until(&a, &b, stop);
            if exact < stop {
                prop_assert_eq!(bounded, exact);
            } else {
                prop_assert!(bounded >= stop && bounded <= exact, "{} not in [{}, {}]", bounded, stop, exact);
            }
            prop_assert!(box_lower_bound(&Bounds::of(a.iter().copied()), &Bounds::of(b.iter().copied())) <= exact);
        }
    }
}
