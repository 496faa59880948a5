//! Rings and ring counts: eqs. 6, 7 and 8 of Ilie, Negrescu and Stanomir, §3, and the
//! breadth-first searches that find the rings, read as docs/method.md §3 fixes them.
//!
//! [`border_displacement`] (eq. 6) is how far a border node travels; [`ring_count_paper`]
//! and [`ring_count_paper_literal`] (eq. 7) turn it into Nr, scaled by [`sigma`] (eq. 8).
//! `grow` finds the border of a selection, each border node's Nr, and the rings through
//! nodes outside the selection, and resolves overlaps by the owner rule (highest weight,
//! then smaller ring, then smaller border node). `owner_rings` keeps the rings the
//! refinement needs.
//!
//! Positions, d(b) and D are in model units; Nr and ring indices count graph edges.
//! Degenerate input: under the `paper` rules a D that is zero, negative or not finite, or
//! a d(b) that is not finite, gives that border no rings. The searches run in parallel and
//! each node keeps the claim that wins a total order, so the result does not depend on
//! rayon's thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::energy::energy;
use super::geodesic::{mean_edge_length, surface_distances};
use super::{Curve, FalloffParams, MeshScale};
use crate::mesh::NodeGraph;

/// Marks "no node" in the per-node owner and ring arrays.
pub(super) const NONE: u32 = u32::MAX;

/// σ(τ) = 1 + ⌊τ/10⁴⌋ (eq. 8): rings per unit of relative displacement, grown with the
/// triangle count τ so that a denser mesh covers the same surface.
pub fn sigma(triangle_count: usize) -> u32 {
    u32::try_from(triangle_count / 10_000).unwrap_or(u32::MAX).saturating_add(1)
}

/// d(b) = E_b(1) = ‖p_in(b) − p_t(b)‖ (eq. 6): how far border node b travels, in model
/// units. Eq. 6 is eq. 1 at full weight, so it is computed by [`energy`].
pub fn border_displacement(p_in: Vec3, p_t: Vec3) -> f32 {
    energy(1.0, p_in, p_t)
}

/// Nr = σ · ⌊1 + d / (D·10⁻²)⌋: eq. 7 with its constant 1 read as one percent of D
/// (docs/method.md §3, the default `paper` rule). It equals the printed eq. 7 when D = 100 and
/// gives the same rings whatever unit the asset uses.
///
/// Returns 0 (no growth) when D is not a positive finite number or d is not finite; a huge
/// ratio saturates at `u32::MAX` (callers cap it with [`FalloffParams::max_rings`]).
pub fn ring_count_paper(d: f32, diameter: f32, sigma: u32) -> u32 {
    if !eq7_defined(d, diameter) {
        return 0;
    }
    sigma_times_floor(sigma, 1.0 + per_hundredth_of(f64::from(d), diameter))
}

/// Nr = σ · ⌊(1 + d) / (D·10⁻²)⌋: eq. 7 exactly as printed, in model units (the
/// `paper-literal` rule). The constant 1 is one model unit, so the count depends on the
/// asset's unit: it over-grows when D is much smaller than 100 and under-grows when larger.
///
/// Degenerate input as for [`ring_count_paper`].
pub fn ring_count_paper_literal(d: f32, diameter: f32, sigma: u32) -> u32 {
    if !eq7_defined(d, diameter) {
        return 0;
    }
    sigma_times_floor(sigma, per_hundredth_of(1.0 + f64::from(d), diameter))
}

/// Eq. 7 needs a positive finite D to measure d against, and a finite d.
fn eq7_defined(d: f32, diameter: f32) -> bool {
    diameter.is_finite() && diameter > 0.0 && d.is_finite()
}

/// x / (D·10⁻²), computed as x·100/D: 0.01 has no exact binary form, 100 has, so exact
/// inputs such as d = 0.25, D = 4 stay exact.
fn per_hundredth_of(x: f64, diameter: f32) -> f64 {
    x * 100.0 / f64::from(diameter)
}

/// σ · ⌊x⌋, saturating: `as` maps NaN and negatives to 0 and huge values to `u32::MAX`.
fn sigma_times_floor(sigma: u32, x: f64) -> u32 {
    sigma.saturating_mul(x.floor() as u32)
}

/// How many rings each border node grows (docs/method.md §3, `rings`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RingRule {
    /// [`ring_count_paper`]: eq. 7 with its 1 read as 1 % of D (unit-independent).
    #[default]
    Paper,
    /// [`ring_count_paper_literal`]: eq. 7 as printed, in model units.
    PaperLiteral,
    /// The same Nr for every border node: the paper's uniform radial expansion.
    Fixed(u32),
    /// Eq. 7's reach measured on the surface instead of counted in rings
    /// (docs/method.md §10): reach(b) = ⌊1 + d/(D·10⁻²)⌋ · h, with h = mean edge length ·
    /// √(τ/10⁴), the mean edge length the same surface would have at 10⁴ triangles, and
    /// T_l = 1 − dist/reach with dist the shortest edge path outside the selection. The
    /// count ⌊1 + d/(D·10⁻²)⌋ (no σ) is what [`RingRule::ring_count`] returns.
    Geodesic,
}

impl RingRule {
    /// Nr of a border node that travels `d`, before [`FalloffParams::scale`] and
    /// [`FalloffParams::max_rings`]. `Fixed` ignores d, D and σ; `Geodesic` gives its
    /// reach in units of h and ignores σ, which h replaces.
    pub fn ring_count(self, d: f32, diameter: f32, sigma: u32) -> u32 {
        match self {
            RingRule::Paper => ring_count_paper(d, diameter, sigma),
            RingRule::PaperLiteral => ring_count_paper_literal(d, diameter, sigma),
            RingRule::Fixed(nr) => nr,
            RingRule::Geodesic => ring_count_paper(d, diameter, 1),
        }
    }
}

/// The rings 0..=Nr of one border node b: ring 0 is {b}, ring k the nodes outside the
/// selection whose shortest path to b through nodes outside the selection has k edges.
/// Stored flat, in breadth-first order, so a border costs two allocations.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct BorderRings {
    nodes: Vec<u32>,
    /// Ring k is `nodes[offsets[k]..offsets[k + 1]]`; no ring is empty.
    offsets: Vec<u32>,
}

impl BorderRings {
    /// Breadth-first search from border node `b` through unselected nodes, stopping after
    /// ring `nr` or at the first empty ring.
    fn grow(graph: &NodeGraph, b: u32, nr: u32, scratch: &mut BfsScratch) -> Self {
        let epoch = scratch.reserve(1);
        let mut nodes = vec![b];
        let mut offsets = vec![0, 1];
        let mut start = 0;
        for _ in 0..nr {
            let end = nodes.len();
            for i in start..end {
                for &v in graph.neighbors(nodes[i]) {
                    let stamp = &mut scratch.stamp[v as usize];
                    // One test covers "selected" and "seen" (see `BfsScratch`).
                    if *stamp < epoch {
                        *stamp = epoch;
                        nodes.push(v);
                    }
                }
            }
            if nodes.len() == end {
                break;
            }
            // Node ids are u32, so a ring list never holds more than u32::MAX nodes.
            offsets.push(nodes.len() as u32);
            start = end;
        }
        BorderRings { nodes, offsets }
    }

    /// The nodes of ring k, in breadth-first order; empty past the last ring stored.
    pub(crate) fn ring(&self, k: usize) -> &[u32] {
        match (self.offsets.get(k), self.offsets.get(k + 1)) {
            (Some(&a), Some(&b)) => &self.nodes[a as usize..b as usize],
            _ => &[],
        }
    }
}

/// Visit marks for breadth-first searches, reused across searches so that starting one
/// clears nothing. Stamps are handed out in increasing order, so a node is free for a
/// search when its stamp is below the search's first stamp; selected nodes hold
/// [`BfsScratch::BLOCKED`], which no stamp reaches, so no search enters the selection.
struct BfsScratch {
    stamp: Vec<u32>,
    /// The last stamp handed out.
    last: u32,
}

impl BfsScratch {
    const BLOCKED: u32 = u32::MAX;

    fn new(selected: &[bool]) -> Self {
        let stamp = selected.iter().map(|&s| if s { Self::BLOCKED } else { 0 }).collect();
        BfsScratch { stamp, last: 0 }
    }

    /// Hands out `count` (≥ 1) consecutive fresh stamps and returns the first.
    fn reserve(&mut self, count: u32) -> u32 {
        let count = count.clamp(1, Self::BLOCKED - 1);
        if Self::BLOCKED - 1 - self.last < count {
            // Out of stamps (after some 2³² searches): start over.
            for stamp in &mut self.stamp {
                if *stamp != Self::BLOCKED {
                    *stamp = 0;
                }
            }
            self.last = 0;
        }
        let first = self.last + 1;
        self.last += count;
        first
    }
}

/// The overlap rule of docs/method.md §3 — higher weight, then nearer — packed into one
/// integer that grows with preference: the weight's bits (which order like the weights,
/// all being ≥ 0) above the complement of how near: the ring index, or under the
/// `geodesic` rule the bits of the distance (non-negative f32s order like their bits too).
/// 0 is "unclaimed". The last rule, smaller border, is applied beside the key.
fn claim_key(weight: f32, nearness: u32) -> u64 {
    // Also maps −0.0, whose bits would sort above every weight, to 0.
    let bits = if weight > 0.0 { weight.to_bits() } else { 0 };
    (u64::from(bits) << 32) | u64::from(!nearness)
}

/// The weight of a [`claim_key`]; 0 for the unclaimed key 0.
fn claim_weight(key: u64) -> f32 {
    f32::from_bits((key >> 32) as u32)
}

/// A node's best claim among a group of borders: (node, [`claim_key`], border position,
/// ring index).
type Claim = (u32, u64, u32, u32);

/// Scratch of [`claim_rings`]: visit marks, the smallest border position that reaches
/// each node at its distance, and the current and next ring.
struct GroupScratch {
    bfs: BfsScratch,
    label: Vec<u32>,
    ring: Vec<u32>,
    next: Vec<u32>,
}

impl GroupScratch {
    fn new(selected: &[bool]) -> Self {
        GroupScratch {
            bfs: BfsScratch::new(selected),
            label: vec![NONE; selected.len()],
            ring: Vec::new(),
            next: Vec::new(),
        }
    }
}

/// Appends to `claims` the best claim of the borders at positions `members` (ascending),
/// which share one Nr, on every node within Nr rings of them.
///
/// One breadth-first search from all of them at once gives the same claims as one search
/// per border: weights never rise with the ring index (each curve is monotone and
/// rounding keeps it so), so among borders with one Nr the nearest wins, an equal weight
/// goes to the smaller ring, which is the nearest again, and then to the smaller border;
/// and the smallest border at distance k from a node is the smallest among those at
/// distance k − 1 from its neighbours one ring closer. Each level gets its own stamp, so
/// a node met again on the level that found it can still take a smaller border. Cost:
/// one visit per node per distinct Nr, instead of one per node per border.
fn claim_rings(
    graph: &NodeGraph,
    border: &[u32],
    members: &[u32],
    nr: u32,
    curve: &Curve,
    scratch: &mut GroupScratch,
    claims: &mut Vec<Claim>,
) {
    // No search has more non-empty rings than the graph has nodes.
    let levels = nr.min(u32::try_from(graph.n_nodes()).unwrap_or(u32::MAX));
    if levels == 0 {
        return;
    }
    let GroupScratch { bfs, label, ring, next } = scratch;
    let first = bfs.reserve(levels);
    ring.clear();
    for &pos in members {
        let b = border[pos as usize];
        label[b as usize] = pos;
        ring.push(b);
    }
    for k in 1..=levels {
        let here = first + (k - 1);
        next.clear();
        for &u in ring.iter() {
            let from = label[u as usize];
            for &v in graph.neighbors(u) {
                let stamp = &mut bfs.stamp[v as usize];
                if *stamp < first {
                    *stamp = here;
                    label[v as usize] = from;
                    next.push(v);
                } else if *stamp == here {
                    let best = &mut label[v as usize];
                    *best = (*best).min(from);
                }
            }
        }
        if next.is_empty() {
            break;
        }
        let key = claim_key(curve.weight(k, nr), k);
        claims.extend(next.iter().map(|&v| (v, key, label[v as usize], k)));
        std::mem::swap(ring, next);
    }
}

/// The `geodesic` rule's [`claim_rings`]: appends the best claim of the `sources` (border
/// node, its position in the border), which share one reach (model units), on every node
/// within that surface distance of them through nodes outside the selection.
///
/// One multi-source search gives the same claims as one per border for the reason
/// [`claim_rings`] gives: weights fall with distance, so among borders with one reach the
/// nearest wins, and equal distances go to the smaller border (the search's label rule).
/// A node's ring index is the number of edges on its shortest path, which the
/// Hausdorff refinement uses as n.
fn claim_geodesic(
    graph: &NodeGraph,
    positions: &[Vec3],
    selected: &[bool],
    sources: &[(u32, u32)],
    reach: f64,
    curve: &Curve,
    claims: &mut Vec<Claim>,
) {
    if !(reach.is_finite() && reach > 0.0) {
        return;
    }
    let found = surface_distances(graph, positions, sources, selected, reach);
    for (v, (&dist, (&pos, &hops))) in found.dist.iter().zip(found.label.iter().zip(&found.hops)).enumerate() {
        if selected[v] || !dist.is_finite() {
            continue;
        }
        let weight = curve.weight_at((1.0 - dist / reach) as f32);
        if weight > 0.0 {
            claims.push((v as u32, claim_key(weight, (dist as f32).to_bits()), pos, hops));
        }
    }
}

/// A region's rings before refinement: the border, Nr per border node, and each node's
/// winning claim.
///
/// Invariants: `weights`, `owner` and `ring` have one entry per graph node; `border` is
/// sorted ascending and `ring_counts` is parallel to it; `owner[v]` is the position in
/// `border` of v's owner, or [`NONE`] on the selection and where no ring reaches, and
/// `ring[v]` its ring index there, or [`NONE`].
pub(super) struct Rings {
    pub(super) border: Vec<u32>,
    pub(super) ring_counts: Vec<u32>,
    pub(super) owner: Vec<u32>,
    pub(super) ring: Vec<u32>,
    pub(super) weights: Vec<f32>,
    pub(super) max_rings_hit: usize,
}

/// The border of `selected`, Nr of each border node by `params`, and the transition
/// weights of eq. 5 on their rings, overlaps resolved by the owner rule. Slices must have
/// one entry per graph node (the caller checks).
///
/// `max_reach` caps the transition's length in model units: under `geodesic` it caps each
/// reach; under the ring-counting rules it caps Nr at ⌊max_reach / mean edge length⌋,
/// counting a ring as one mean edge out.
pub(super) fn grow(
    graph: &NodeGraph,
    p_in: &[Vec3],
    p_t: &[Vec3],
    selected: &[bool],
    mesh: MeshScale,
    params: &FalloffParams,
) -> Rings {
    let n_nodes = graph.n_nodes();
    let border: Vec<u32> = (0..n_nodes as u32)
        .filter(|&v| selected[v as usize] && graph.neighbors(v).iter().any(|&u| !selected[u as usize]))
        .collect();

    let geodesic = params.rings == RingRule::Geodesic;
    let max_reach = params.max_reach.map(|r| r.in_model_units(mesh.diameter)).filter(|r| !r.is_nan());
    // Only the rules that need it pay for the mean edge length.
    let mean_edge = if geodesic || max_reach.is_some() { mean_edge_length(graph, p_in) } else { 0.0 };
    let ring_cap = match max_reach {
        // `as` saturates: an infinite or huge ratio is no cap, a negative one is 0.
        Some(reach) if !geodesic && mean_edge > 0.0 => (f64::from(reach) / mean_edge).floor() as u32,
        _ => u32::MAX,
    };
    let (diameter, sigma) = (mesh.diameter, mesh.sigma());
    let mut max_rings_hit = 0;
    let ring_counts: Vec<u32> = border
        .iter()
        .map(|&b| {
            let d = border_displacement(p_in[b as usize], p_t[b as usize]);
            let nr = params.scaled_ring_count(d, diameter, sigma);
            if nr > params.max_rings {
                max_rings_hit += 1;
            }
            nr.min(params.max_rings).min(ring_cap)
        })
        .collect();
    // h = mean edge length · √(τ/10⁴): refining a mesh f-fold in triangles shortens its
    // edges by √f, so h, the mean edge at 10⁴ triangles, stays put (docs/method.md §10).
    let h = mean_edge * (mesh.triangles as f64 / 1e4).sqrt();
    let reach_of = |count: u32| {
        let reach = f64::from(count) * h;
        max_reach.map_or(reach, |cap| reach.min(f64::from(cap)))
    };

    // One search per distinct Nr rather than per border; groups in ascending Nr.
    let mut by_nr: Vec<u32> = (0..border.len() as u32).collect();
    by_nr.sort_by_key(|&pos| (ring_counts[pos as usize], pos));
    let groups: Vec<&[u32]> = by_nr.chunk_by(|&a, &b| ring_counts[a as usize] == ring_counts[b as usize]).collect();
    let group_claims: Vec<Vec<Claim>> = groups
        .par_iter()
        .map_init(
            || GroupScratch::new(selected),
            |scratch, members| {
                let mut claims = Vec::new();
                let nr = ring_counts[members[0] as usize];
                if geodesic {
                    let sources: Vec<(u32, u32)> = members.iter().map(|&pos| (border[pos as usize], pos)).collect();
                    claim_geodesic(graph, p_in, selected, &sources, reach_of(nr), &params.curve, &mut claims);
                } else {
                    claim_rings(graph, &border, members, nr, &params.curve, scratch, &mut claims);
                }
                claims
            },
        )
        .collect();

    // Key, then smaller border, is a total order, so the winner does not depend on the
    // order the groups are merged in.
    let mut keys = vec![0u64; n_nodes];
    let mut owner = vec![NONE; n_nodes];
    let mut ring = vec![NONE; n_nodes];
    for &(v, key, pos, k) in group_claims.iter().flatten() {
        let v = v as usize;
        if key > keys[v] || (key == keys[v] && pos < owner[v]) {
            keys[v] = key;
            owner[v] = pos;
            ring[v] = k;
        }
    }
    drop(group_claims);
    let weights: Vec<f32> =
        keys.iter().zip(selected).map(|(&key, &s)| if s { 1.0 } else { claim_weight(key) }).collect();
    drop(keys);
    Rings { border, ring_counts, owner, ring, weights, max_rings_hit }
}

/// The rings each owner needs for the refinement: a node on ring n is checked against
/// ring n − 1 of its owner, so each owner's rings are grown as far as that, and no other
/// border's. Indexed like `border`; borders that own nothing get empty rings.
pub(super) fn owner_rings(
    graph: &NodeGraph,
    selected: &[bool],
    border: &[u32],
    owner: &[u32],
    ring: &[u32],
) -> Vec<BorderRings> {
    let mut needed = vec![0u32; border.len()];
    for (&pos, &n) in owner.iter().zip(ring) {
        if pos != NONE {
            let slot = &mut needed[pos as usize];
            *slot = (*slot).max(n);
        }
    }
    let owners: Vec<u32> = (0..border.len() as u32).filter(|&pos| needed[pos as usize] > 0).collect();
    // A few jobs per thread, as each job's scratch costs O(nodes) to set up.
    let per_job = owners.len().div_ceil(4 * rayon::current_num_threads()).max(1);
    let grown: Vec<BorderRings> = owners
        .par_iter()
        .with_min_len(per_job)
        .map_init(
            || BfsScratch::new(selected),
            |scratch, &pos| BorderRings::grow(graph, border[pos as usize], needed[pos as usize] - 1, scratch),
        )
        .collect();
    let mut rings = vec![BorderRings::default(); border.len()];
    for (&pos, border_rings) in owners.iter().zip(grown) {
        rings[pos as usize] = border_rings;
    }
    rings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigma_eq8() {
        // 1 + ⌊τ/10⁴⌋
        for (tau, want) in [
            (0, 1),      // 1 + 0
            (9_999, 1),  // 1 + ⌊0.9999⌋
            (10_000, 2), // 1 + 1
            (52_000, 6), // 1 + ⌊5.2⌋ (ICT head size)
            (88_096, 9), // 1 + ⌊8.8096⌋ (paper's Table 1 head)
            (usize::MAX, u32::MAX),
        ] {
            assert_eq!(sigma(tau), want, "σ({tau})");
        }
    }

    #[test]
    fn ring_count_eq7_both_readings() {
        // (d, D, σ, paper = σ·⌊1 + 100·d/D⌋, literal = σ·⌊100·(1 + d)/D⌋)
        for (d, dia, s, paper, literal) in [
            (0.0, 100.0, 1, 1, 1),    // σ·⌊1⌋ both; D = 100 makes them agree
            (2.5, 100.0, 2, 6, 6),    // 2·⌊3.5⌋ = 6; 2·⌊3.5⌋ = 6
            (3.0, 200.0, 3, 6, 6),    // 3·⌊1 + 1.5⌋ = 6; 3·⌊4/2⌋ = 6
            (0.25, 4.0, 1, 7, 31),    // ⌊1 + 6.25⌋ = 7; ⌊1.25·25⌋ = 31 (small D over-grows)
            (0.25, 50.0, 2, 2, 4),    // 2·⌊1 + 0.5⌋ = 2; 2·⌊1.25·2⌋ = 4
            (8.0, 1600.0, 1, 1, 0),   // ⌊1 + 0.5⌋ = 1; ⌊9/16⌋ = 0 (large D under-grows)
            (1.0, 0.0, 1, 0, 0),      // D = 0: no growth
            (1.0, -2.0, 1, 0, 0),     // D < 0: no growth
            (1.0, f32::NAN, 1, 0, 0), // D NaN: no growth
            (1.0, f32::INFINITY, 1, 0, 0),
            (f32::NAN, 100.0, 1, 0, 0),           // d NaN: no growth
            (f32::INFINITY, 100.0, 1, 0, 0),      // d ∞: no growth
            (1e30, 1e-30, 5, u32::MAX, u32::MAX), // saturates, capped later
        ] {
            assert_eq!(ring_count_paper(d, dia, s), paper, "paper d={d} D={dia} σ={s}");
            assert_eq!(ring_count_paper_literal(d, dia, s), literal, "literal d={d} D={dia} σ={s}");
        }
        assert_eq!(RingRule::Fixed(7).ring_count(f32::NAN, 0.0, 0), 7);
        assert_eq!(RingRule::Paper.ring_count(2.5, 100.0, 2), 6);
        assert_eq!(RingRule::PaperLiteral.ring_count(0.25, 4.0, 1), 31);
    }

    #[test]
    fn border_displacement_eq6() {
        // ‖(1, 2, 3) − (4, 6, 3)‖ = √(9 + 16) = 5
        assert_eq!(border_displacement(Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 6.0, 3.0)), 5.0);
    }

    #[test]
    fn stamps_start_over_when_they_run_out() {
        let mut scratch = BfsScratch::new(&[true, false, false]);
        scratch.last = BfsScratch::BLOCKED - 3;
        scratch.stamp[1] = BfsScratch::BLOCKED - 3;
        // Two stamps are left below BLOCKED: reserving three starts over.
        assert_eq!(scratch.reserve(3), 1);
        assert_eq!(scratch.stamp, [BfsScratch::BLOCKED, 0, 0]);
        assert_eq!(scratch.reserve(1), 4);
    }
}
