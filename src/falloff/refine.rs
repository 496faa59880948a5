//! The refinement of a falloff by condition (9) of Ilie, Negrescu and Stanomir, §4, read
//! as docs/method.md §4 fixes it.
//!
//! [`refined_weight`] is condition (9) for one node: a node on ring n of its owner b may
//! not travel farther than the two-sided Hausdorff distance (eq. 4, [`super::energy`])
//! between ring n − 1 of b in the input and the same nodes in the result (or, with
//! [`Refine::HausdorffTarget`], in the target); where it does, its weight drops so that it
//! travels exactly that far. `refine_weights` applies the condition level by level.
//!
//! Weights stay in [0, 1] and are only ever lowered; a NaN distance lowers no weight.
//! The result does not depend on rayon's thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::energy::{box_lower_bound, energy, hausdorff_two_sided_scan, Bounds};
use super::rings::{BorderRings, NONE};
use super::Refine;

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

/// Lowers `weights` by condition (9), docs/method.md §4; returns how many it lowered.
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
    use crate::falloff::testing::{at, close, path, v};
    use crate::falloff::{region_falloff, Curve, CurveShape, FalloffParams, RingRule};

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
            let f = region_falloff(&g, &p_in, &p_t, &sel, at(3.0, 1), &linear_params(RingRule::Fixed(3), mode));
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
        let f = region_falloff(&g, &p_in, &p_t, &sel, at(100.0, 1), &linear_params(RingRule::Paper, Refine::Hausdorff));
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
}
