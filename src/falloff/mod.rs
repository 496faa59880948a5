//! The automatic falloff of Ilie, Negrescu and Stanomir, *Energy minimization tool for
//! generating composite facial expressions in 3D facial animations*: rings around a
//! selection sized by how far base and target differ (§3), lowered by a Hausdorff
//! condition (§4) — read as docs/method.md §3 and §4 fix its loose points.
//!
//! [`region_falloff`] takes the node graph of one mesh, the node positions of the input
//! (base) and target expressions, a selection, the diameter D and σ(τ), and returns one
//! weight per node in [0, 1]: 1 on the selection; on ring k (1 ≤ k ≤ Nr(b)) of each border
//! node b the transition curve of eq. 5; the highest weight where the rings of several
//! border nodes overlap; 0 everywhere else; then lowered by eq. 9 unless
//! [`Refine::None`] is asked for, or smoothed by [`Refine::Smooth`], the energy
//! minimisation that goes beyond the paper (`smooth.rs`, docs/method.md §10). Positions,
//! d(b) and D are in model units; Nr and ring indices count graph edges; weights have no
//! unit. [`region_quality`] (`quality.rs`) measures the result: seam, E_T and reach.
//!
//! docs/method.md's "Equation → code" table names the function of each equation (and
//! tests/it/tidy.rs checks that every function it names exists): eqs. 1–4 live in
//! `energy.rs`, eq. 5 in `curves.rs`, eqs. 6–8 in `rings.rs`, eq. 9 in `refine.rs`.
//!
//! Among the files, `energy` ← `rings`, `refine`, `quality`; `geodesic` ← `rings`,
//! `quality`; `rings` ← `refine`; `curves` and `smooth` import none of the others. The
//! parameter vocabulary ([`FalloffParams`], [`Curve`], [`Refine`], [`MeshScale`]) is
//! declared here, and `rings` and `refine` import it. Nothing here imports the recipe:
//! [`FalloffParams`] is the falloff's own vocabulary, which the build resolves recipes
//! into. The smooth refinement sits beside the paper's as a sibling file and a
//! [`Refine`] variant, without touching it.
//!
//! Degenerate input never panics (only slices whose length differs from the graph's node
//! count do): an empty selection gives all-zero weights and no border; a selection that
//! covers every node (or every node of its connected components) has no border, so only
//! its 1s; NaN positions make NaN distances, which grow no rings and lower no weight.
//! The result is deterministic and does not depend on rayon's thread count.

mod curves;
mod energy;
mod geodesic;
mod quality;
mod refine;
mod rings;
mod smooth;
#[cfg(test)]
mod testing;

use glam::Vec3;

use crate::mesh::NodeGraph;

pub use curves::{cosine, linear, sine, smoothstep, Curve, CurveError, CurveShape};
pub use energy::{energy, hausdorff, hausdorff_two_sided, total_energy};
pub use geodesic::mean_edge_length;
pub use quality::{reach, region_quality, seam, Quality};
pub use refine::refined_weight;
pub use rings::{border_displacement, ring_count_paper, ring_count_paper_literal, sigma, RingRule};
pub use smooth::{smooth_weights, Smoothed, DEFAULT_GAMMA, MAX_ITERATIONS, TOLERANCE};

use rings::NONE;

/// Which refinement turns the rings' weights into the region's (`refine`): eq. 9 of
/// paper §4 in one of its readings (docs/method.md §4), none, or the smooth energy
/// minimisation of docs/method.md §10.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Refine {
    /// Compare ring n − 1 of the owner in the input with the same nodes in the result
    /// (the reading the paper's Fig. 4 explains).
    #[default]
    Hausdorff,
    /// Compare ring n − 1 in the input with the same nodes in the target (the text's
    /// literal reading).
    HausdorffTarget,
    /// Keep the weights of §3 as they are.
    None,
    /// Minimise Σ (w − ŵ)² + γ Σ (L w)² on the rings' support ([`smooth_weights`]).
    Smooth {
        /// γ, the weight of the curvature term (≥ 0; 0 keeps ŵ).
        gamma: f32,
    },
}

/// What the falloff needs to know of the mesh besides its graph and positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshScale {
    /// D of the region's input expression, in model units.
    pub diameter: f32,
    /// τ, the triangle count of the mesh (all primitives, degenerate ones included).
    pub triangles: usize,
}

impl MeshScale {
    /// σ(τ) of eq. 8.
    pub fn sigma(&self) -> u32 {
        sigma(self.triangles)
    }
}

/// A cap on the length of the transition (`max_reach`, docs/method.md §10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaxReach {
    /// In model units.
    Model(f32),
    /// As a fraction of D.
    OfDiameter(f32),
}

impl MaxReach {
    /// The cap in model units for a mesh of diameter `diameter`.
    pub fn in_model_units(self, diameter: f32) -> f32 {
        match self {
            MaxReach::Model(x) => x,
            MaxReach::OfDiameter(f) => f * diameter,
        }
    }
}

/// How a region grows: docs/method.md §3's `rings`, `scale`, `max_rings`, `curve`, §4's
/// `refine` and §10's `max_reach`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FalloffParams {
    /// How Nr is found per border node.
    pub rings: RingRule,
    /// Multiplies Nr, rounding down (Nr = ⌊scale · Nr_rule⌋, in f32 so that decimal
    /// scales such as 0.7 × 10 give 7). Negative or NaN scales give 0 rings.
    pub scale: f32,
    /// Caps Nr after scaling; [`RegionFalloff::max_rings_hit`] counts the capped borders.
    pub max_rings: u32,
    /// The transition curve of eq. 5.
    pub curve: Curve,
    /// The refinement: eq. 9, none, or smooth.
    pub refine: Refine,
    /// Caps the transition's length (docs/method.md §10); `None` for no cap.
    pub max_reach: Option<MaxReach>,
}

impl Default for FalloffParams {
    fn default() -> Self {
        FalloffParams {
            rings: RingRule::Paper,
            scale: 1.0,
            max_rings: 64,
            curve: Curve::default(),
            refine: Refine::Hausdorff,
            max_reach: None,
        }
    }
}

impl FalloffParams {
    /// The paper's method, as docs/method.md §3–§4 read it: `rings: paper`, sine curve,
    /// Hausdorff refinement (the `falloff: paper` preset, and the default).
    pub fn paper() -> FalloffParams {
        FalloffParams::default()
    }

    /// The `falloff: smooth` preset (docs/method.md §10): the paper's rings, the curve
    /// {sine: 0.55, smoothstep: 0.45}, and the smooth refinement with γ = 3.
    pub fn smooth() -> FalloffParams {
        let curve = Curve::mix([(CurveShape::Sine, 0.55), (CurveShape::Smoothstep, 0.45)])
            // Both coefficients are positive and finite, which is all `mix` asks.
            .unwrap_or_default();
        FalloffParams { curve, refine: Refine::Smooth { gamma: DEFAULT_GAMMA }, ..FalloffParams::default() }
    }

    /// Nr of a border node that travels `d`: the rule, times `scale`, capped at
    /// `max_rings`.
    pub fn ring_count(&self, d: f32, diameter: f32, sigma: u32) -> u32 {
        self.scaled_ring_count(d, diameter, sigma).min(self.max_rings)
    }

    fn scaled_ring_count(&self, d: f32, diameter: f32, sigma: u32) -> u32 {
        let nr = self.rings.ring_count(d, diameter, sigma);
        if self.scale == 1.0 {
            // Exact even where f32 cannot hold nr.
            return nr;
        }
        // `as` saturates: NaN and negative products give 0.
        (self.scale * nr as f32).floor() as u32
    }
}

/// Smallest, median and largest Nr of a region's border nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RingCountStats {
    /// Smallest Nr.
    pub min: u32,
    /// Median Nr; for an even count, the lower of the two middle values.
    pub median: u32,
    /// Largest Nr.
    pub max: u32,
}

/// The falloff of one region: weights per node and how they came about.
///
/// Invariants: `weights`, `owner` and `ring` have one entry per graph node; `border` is
/// sorted ascending and `ring_counts` is parallel to it; a node has an owner exactly when
/// it is outside the selection and within Nr(b) rings of some border node b.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionFalloff {
    weights: Vec<f32>,
    border: Vec<u32>,
    ring_counts: Vec<u32>,
    /// Position in `border` of each node's owner, or [`NONE`].
    owner: Vec<u32>,
    /// Each node's ring index in its owner's rings, or [`NONE`].
    ring: Vec<u32>,
    max_rings_hit: usize,
    n_lowered: usize,
    energy_unrefined: f32,
    energy: f32,
}

impl RegionFalloff {
    /// One weight per node, in [0, 1]: 1 on the selection, 0 where no ring reaches.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// The weights, without copying.
    pub fn into_weights(self) -> Vec<f32> {
        self.weights
    }

    /// The border B: selected nodes with a neighbour outside the selection, ascending.
    pub fn border(&self) -> &[u32] {
        &self.border
    }

    /// Nr of each border node, in the order of [`RegionFalloff::border`], after scale and
    /// cap.
    pub fn ring_counts(&self) -> &[u32] {
        &self.ring_counts
    }

    /// The border node whose rings gave `node` its weight; `None` on the selection, where
    /// no ring reaches, and for nodes out of range.
    pub fn owner(&self, node: u32) -> Option<u32> {
        let pos = *self.owner.get(node as usize)?;
        self.border.get(pos as usize).copied()
    }

    /// The ring index n (≥ 1) of `node` in its owner's rings; `None` where
    /// [`RegionFalloff::owner`] is `None`.
    pub fn ring(&self, node: u32) -> Option<u32> {
        self.ring.get(node as usize).copied().filter(|&n| n != NONE)
    }

    /// How many border nodes had their Nr capped at [`FalloffParams::max_rings`] (the CLI
    /// warns when this is not 0).
    pub fn max_rings_hit(&self) -> usize {
        self.max_rings_hit
    }

    /// How many weights the refinement lowered (the smooth refinement also raises some,
    /// which this does not count).
    pub fn n_lowered(&self) -> usize {
        self.n_lowered
    }

    /// E_T of eq. 2 for the final weights, in model units.
    pub fn energy(&self) -> f32 {
        self.energy
    }

    /// E_T of eq. 2 before refinement; refinement exists to lower it.
    pub fn energy_unrefined(&self) -> f32 {
        self.energy_unrefined
    }

    /// Smallest, median and largest Nr; `None` when there is no border.
    pub fn ring_count_stats(&self) -> Option<RingCountStats> {
        let mut sorted = self.ring_counts.clone();
        sorted.sort_unstable();
        Some(RingCountStats { min: *sorted.first()?, median: sorted[(sorted.len() - 1) / 2], max: *sorted.last()? })
    }
}

/// The falloff of one region (docs/method.md §3), refined per §4 unless `params.refine` is
/// [`Refine::None`].
///
/// `p_in` and `p_t` are the node positions of the input (base) and target expressions,
/// `selected` the region's selection, and `mesh` D of the input expression and τ.
/// Degenerate input is described in the module documentation.
///
/// # Panics
/// When `p_in`, `p_t` or `selected` does not have one entry per graph node.
pub fn region_falloff(
    graph: &NodeGraph,
    p_in: &[Vec3],
    p_t: &[Vec3],
    selected: &[bool],
    mesh: MeshScale,
    params: &FalloffParams,
) -> RegionFalloff {
    let n_nodes = graph.n_nodes();
    assert!(
        p_in.len() == n_nodes && p_t.len() == n_nodes && selected.len() == n_nodes,
        "region_falloff: {n_nodes} graph nodes but {} input positions, {} target positions, \
         {} selection flags",
        p_in.len(),
        p_t.len(),
        selected.len()
    );

    let rings::Rings { border, ring_counts, owner, ring, mut weights, max_rings_hit } =
        rings::grow(graph, p_in, p_t, selected, mesh, params);
    let energy_unrefined = total_energy(&weights, p_in, p_t, selected);
    let n_lowered = match params.refine {
        Refine::None => 0,
        Refine::Hausdorff | Refine::HausdorffTarget => {
            let rings = rings::owner_rings(graph, selected, &border, &owner, &ring);
            refine::refine_weights(&mut weights, &owner, &ring, &rings, p_in, p_t, params.refine)
        }
        Refine::Smooth { gamma } => {
            let smoothed = smooth_weights(graph, selected, &weights, gamma).weights;
            let lowered = smoothed.iter().zip(&weights).filter(|(new, old)| new < old).count();
            weights = smoothed;
            lowered
        }
    };
    let energy = total_energy(&weights, p_in, p_t, selected);

    RegionFalloff { weights, border, ring_counts, owner, ring, max_rings_hit, n_lowered, energy_unrefined, energy }
}

#[cfg(test)]
mod tests {
    use super::testing::{along_x, at, close, grid, grid_neighbours, params, path, select};
    use super::*;
    use proptest::prelude::*;
    use std::collections::VecDeque;

    #[test]
    fn scale_and_cap() {
        let with = |rings, scale, max_rings| FalloffParams { rings, scale, max_rings, ..FalloffParams::default() };
        // (params, d, D, σ, Nr)
        for (p, d, dia, s, want) in [
            (with(RingRule::Paper, 0.5, 64), 4.0, 100.0, 1, 2),   // ⌊0.5·⌊5⌋⌋ = 2
            (with(RingRule::Fixed(10), 0.7, 64), 0.0, 1.0, 1, 7), // ⌊0.7·10⌋ = 7, not 6
            (with(RingRule::Fixed(10), 1.0, 4), 0.0, 1.0, 1, 4),  // capped
            (with(RingRule::Fixed(10), f32::NAN, 64), 0.0, 1.0, 1, 0),
            (with(RingRule::Fixed(10), -1.0, 64), 0.0, 1.0, 1, 0),
            (with(RingRule::Paper, 1.0, 64), 1e30, 1e-30, 9, 64), // saturated, then capped
        ] {
            assert_eq!(p.ring_count(d, dia, s), want, "{p:?}");
        }
    }

    #[test]
    fn rings_on_a_path() {
        // 0-1-2-3-4-5-6, selection {3}, Nr = 2, linear: ring 1 = {2, 4} at 2/3,
        // ring 2 = {1, 5} at 1/3, nodes 0 and 6 lie past Nr.
        let g = path(7);
        let p = along_x(7);
        let sel = select(7, &[3]);
        let f =
            region_falloff(&g, &p, &p, &sel, at(6.0, 1), &params(RingRule::Fixed(2), CurveShape::Linear, Refine::None));
        assert_eq!(f.border(), &[3]);
        assert_eq!(f.ring_counts(), &[2]);
        let third = 1.0 / 3.0;
        let want = [0.0, third, 2.0 * third, 1.0, 2.0 * third, third, 0.0];
        for (v, (&got, want)) in f.weights().iter().zip(want).enumerate() {
            assert!(close(got, want), "node {v}: {got} vs {want}");
        }
        let rings: Vec<Option<u32>> = (0..7).map(|v| f.ring(v)).collect();
        assert_eq!(rings, [None, Some(2), Some(1), None, Some(1), Some(2), None]);
        let owners: Vec<Option<u32>> = (0..7).map(|v| f.owner(v)).collect();
        assert_eq!(owners, [None, Some(3), Some(3), None, Some(3), Some(3), None]);
        assert_eq!(f.owner(99), None);
        assert_eq!(f.max_rings_hit(), 0);
    }

    #[test]
    fn overlap_keeps_the_highest_weight() {
        // Path 0..6, selection {0, 6}, paper rule with D = 100, σ = 1:
        // d(0) = 3 → Nr = ⌊1 + 3⌋ = 4; d(6) = 1 → Nr = 2. Linear weights:
        // from 0: node 1..4 at 4/5, 3/5, 2/5, 1/5; from 6: node 5 at 2/3, node 4 at 1/3.
        // Node 4: max(1/5, 1/3) = 1/3 from border 6, ring 2.
        let g = path(7);
        let p_in = along_x(7);
        let mut p_t = p_in.clone();
        p_t[0].y += 3.0;
        p_t[6].z += 1.0;
        let sel = select(7, &[0, 6]);
        let f = region_falloff(
            &g,
            &p_in,
            &p_t,
            &sel,
            at(100.0, 1),
            &params(RingRule::Paper, CurveShape::Linear, Refine::None),
        );
        assert_eq!(f.border(), &[0, 6]);
        assert_eq!(f.ring_counts(), &[4, 2]);
        let want = [1.0, 0.8, 0.6, 0.4, 1.0 / 3.0, 2.0 / 3.0, 1.0];
        for (v, (&got, want)) in f.weights().iter().zip(want).enumerate() {
            assert!(close(got, want), "node {v}: {got} vs {want}");
        }
        assert_eq!((f.owner(3), f.ring(3)), (Some(0), Some(3)));
        assert_eq!((f.owner(4), f.ring(4)), (Some(6), Some(2)));
        assert_eq!(f.ring_count_stats(), Some(RingCountStats { min: 2, median: 2, max: 4 }));
    }

    #[test]
    fn overlap_ties_go_to_the_smaller_ring_then_the_smaller_border() {
        // Path 0-1-2-3, selection {0, 3}, D = 100, σ = 1: d(0) = 2 → Nr 3, d(3) = 0 → Nr 1.
        // Node 2: from 0 ring 2 → (3+1−2)/4 = 1/2; from 3 ring 1 → (1+1−1)/2 = 1/2.
        // Equal weights: the smaller ring wins, so border 3 although 0 < 3.
        let g = path(4);
        let p_in = along_x(4);
        let mut p_t = p_in.clone();
        p_t[0].y += 2.0;
        let sel = select(4, &[0, 3]);
        let f = region_falloff(
            &g,
            &p_in,
            &p_t,
            &sel,
            at(100.0, 1),
            &params(RingRule::Paper, CurveShape::Linear, Refine::None),
        );
        assert_eq!(f.ring_counts(), &[3, 1]);
        assert_eq!(f.weights()[2], 0.5);
        assert_eq!((f.owner(2), f.ring(2)), (Some(3), Some(1)));

        // Path 0..4, selection {0, 4}, Nr 2 both: node 2 is ring 2 of both at 1/3, so the
        // smaller border id, 0, owns it.
        let g = path(5);
        let p = along_x(5);
        let f = region_falloff(
            &g,
            &p,
            &p,
            &select(5, &[0, 4]),
            at(4.0, 1),
            &params(RingRule::Fixed(2), CurveShape::Sine, Refine::None),
        );
        assert_eq!((f.owner(2), f.ring(2)), (Some(0), Some(2)));
        assert_eq!((f.owner(3), f.ring(3)), (Some(4), Some(1)));
    }

    #[test]
    fn rings_on_a_grid() {
        // 20×20 grid, selection the 4×4 block x, y ∈ 8..=11; its 12 perimeter nodes are
        // the border. Fixed Nr = 3 with the sine curve.
        let (w, h) = (20, 20);
        let g = grid(w, h);
        let id = |x: u32, y: u32| y * w + x;
        let sel: Vec<bool> = (0..w * h).map(|v| (8..=11).contains(&(v % w)) && (8..=11).contains(&(v / w))).collect();
        let p: Vec<Vec3> = (0..w * h).map(|v| Vec3::new((v % w) as f32, (v / w) as f32, 0.0)).collect();
        let f = region_falloff(
            &g,
            &p,
            &p,
            &sel,
            at(27.0, 1),
            &params(RingRule::Fixed(3), CurveShape::Sine, Refine::Hausdorff),
        );
        assert_eq!(f.border().len(), 12);
        assert!(!f.border().contains(&id(9, 9)), "interior node");
        assert_eq!(f.ring_counts(), &[3; 12]);
        // (node, ring): straight out, along the diagonal edge, and across it.
        for (x, y, ring) in [
            (12, 9, 1),
            (13, 9, 2),
            (14, 9, 3),
            (12, 12, 1), // edge (11, 11)–(12, 12)
            (7, 7, 1),   // edge (7, 7)–(8, 8)
            (12, 7, 2),  // no edge (11, 8)–(12, 7)
            (14, 14, 3),
        ] {
            let v = id(x, y);
            assert_eq!(f.ring(v), Some(ring), "ring of ({x}, {y})");
            assert_eq!(f.weights()[v as usize], sine(ring, 3), "weight of ({x}, {y})");
        }
        for (x, y) in [(15, 9), (4, 9), (9, 15), (15, 15), (0, 0)] {
            assert_eq!(f.weights()[id(x, y) as usize], 0.0, "({x}, {y}) lies past Nr");
            assert_eq!(f.owner(id(x, y)), None);
        }
        // Input equals target: nothing moves, so the refinement has nothing to lower.
        assert_eq!(f.n_lowered(), 0);
        assert_eq!(f.energy(), 0.0);
    }

    #[test]
    fn paper_rule_on_a_grid_grows_where_the_border_moves() {
        // 20×20 grid, selection column x = 0. Only border node (0, 10) moves, by 2 with
        // D = 100 and σ = 2: Nr = 2·⌊1 + 2⌋ = 6 there, 2·⌊1⌋ = 2 elsewhere.
        let (w, h) = (20, 20);
        let g = grid(w, h);
        let sel: Vec<bool> = (0..w * h).map(|v| v % w == 0).collect();
        let p_in: Vec<Vec3> = (0..w * h).map(|v| Vec3::new((v % w) as f32, (v / w) as f32, 0.0)).collect();
        let mut p_t = p_in.clone();
        p_t[(10 * w) as usize].z += 2.0;
        let f = region_falloff(
            &g,
            &p_in,
            &p_t,
            &sel,
            at(100.0, 2),
            &params(RingRule::Paper, CurveShape::Linear, Refine::None),
        );
        assert_eq!(f.border().len(), 20);
        for (&b, &nr) in f.border().iter().zip(f.ring_counts()) {
            assert_eq!(nr, if b == 10 * w { 6 } else { 2 }, "border {b}");
        }
        assert_eq!(f.weights()[(10 * w + 6) as usize], linear(6, 6));
        assert_eq!(f.weights()[(10 * w + 7) as usize], 0.0);
        assert_eq!(f.weights()[(2 * w + 3) as usize], 0.0, "far from the moving node");
        assert_eq!(f.ring_count_stats(), Some(RingCountStats { min: 2, median: 2, max: 6 }));
    }

    #[test]
    fn geodesic_reach_on_a_path() {
        // Path 0..6 at unit spacing: mean edge 1. τ = 4·10⁴ makes h = 1·√4 = 2. D = 100
        // and d(0) = 2 give the count ⌊1 + 2⌋ = 3, so reach = 6 and, linear,
        // w = 1 − dist/6 on nodes 1..5: 5/6, 4/6, 3/6, 2/6, 1/6; node 6 at 6 gets 0.
        let g = path(7);
        let p_in = along_x(7);
        let mut p_t = p_in.clone();
        p_t[0].y += 2.0;
        let sel = select(7, &[0]);
        let mesh = MeshScale { diameter: 100.0, triangles: 40_000 };
        let geodesic = params(RingRule::Geodesic, CurveShape::Linear, Refine::None);
        let f = region_falloff(&g, &p_in, &p_t, &sel, mesh, &geodesic);
        assert_eq!(f.ring_counts(), &[3], "the count, in units of h");
        for (v, want) in [(1, 5.0 / 6.0), (2, 4.0 / 6.0), (3, 0.5), (4, 2.0 / 6.0), (5, 1.0 / 6.0), (6, 0.0)] {
            assert!(close(f.weights()[v], want), "node {v}: {} vs {want}", f.weights()[v]);
        }
        assert_eq!((f.owner(4), f.ring(4)), (Some(0), Some(4)), "ring index = edges on the path");
        assert_eq!(f.owner(6), None);

        // max_reach 2.5 (model units) caps the reach: 1 − 1/2.5 = 0.6, 1 − 2/2.5 = 0.2.
        let capped = FalloffParams { max_reach: Some(MaxReach::Model(2.5)), ..geodesic };
        let f = region_falloff(&g, &p_in, &p_t, &sel, mesh, &capped);
        assert!(close(f.weights()[1], 0.6) && close(f.weights()[2], 0.2), "{:?}", f.weights());
        assert_eq!(f.weights()[3], 0.0);
        // As a fraction of D: 0.025·100 = 2.5, the same.
        let relative = FalloffParams { max_reach: Some(MaxReach::OfDiameter(0.025)), ..geodesic };
        assert_eq!(region_falloff(&g, &p_in, &p_t, &sel, mesh, &relative).weights(), f.weights());

        // Under a ring rule the cap counts a ring as one mean edge: Nr = min(5, ⌊2.5/1⌋) = 2.
        let fixed = FalloffParams {
            max_reach: Some(MaxReach::Model(2.5)),
            ..params(RingRule::Fixed(5), CurveShape::Linear, Refine::None)
        };
        let f = region_falloff(&g, &p_in, &p_t, &sel, mesh, &fixed);
        assert_eq!(f.ring_counts(), &[2]);
        assert_eq!(f.max_rings_hit(), 0, "max_reach is not max_rings");
        // A NaN cap is no cap; a zero cap grows nothing.
        let nan = FalloffParams { max_reach: Some(MaxReach::Model(f32::NAN)), ..fixed };
        assert_eq!(region_falloff(&g, &p_in, &p_t, &sel, mesh, &nan).ring_counts(), &[5]);
        let zero = FalloffParams { max_reach: Some(MaxReach::Model(0.0)), ..geodesic };
        assert!(region_falloff(&g, &p_in, &p_t, &sel, mesh, &zero).weights()[1..].iter().all(|&w| w == 0.0));
    }

    #[test]
    fn geodesic_ties_go_to_the_nearer_then_the_smaller_border() {
        // Path 0..4, S = {0, 4}, both still: count 1 each; τ = 9·10⁴ gives h = 3, reach 3.
        // Node 2 is 2 from both: border 0 owns it. Node 1 is nearer 0, node 3 nearer 4.
        let g = path(5);
        let p = along_x(5);
        let mesh = MeshScale { diameter: 100.0, triangles: 90_000 };
        let f = region_falloff(
            &g,
            &p,
            &p,
            &select(5, &[0, 4]),
            mesh,
            &params(RingRule::Geodesic, CurveShape::Sine, Refine::None),
        );
        assert_eq!(f.owner(2), Some(0));
        assert_eq!((f.owner(1), f.owner(3)), (Some(0), Some(4)));
        assert_eq!(f.weights()[1], f.weights()[3]);
        assert_eq!(f.weights()[2], sine(2, 2), "1 − 2/3 = T_l of ring 2 of 2");
    }

    #[test]
    fn degenerate_selections() {
        let g = grid(5, 5);
        let p: Vec<Vec3> = (0..25).map(|v| Vec3::new(v as f32, 0.0, 0.0)).collect();
        let mut t = p.clone();
        t.iter_mut().for_each(|q| q.y += 1.0);
        let defaults = FalloffParams::default();

        let none = region_falloff(&g, &p, &t, &[false; 25], at(10.0, 1), &defaults);
        assert!(none.weights().iter().all(|&w| w == 0.0));
        assert!(none.border().is_empty());
        assert_eq!(none.ring_count_stats(), None);
        assert_eq!(none.energy(), 0.0);

        let all = region_falloff(&g, &p, &t, &[true; 25], at(10.0, 1), &defaults);
        assert!(all.weights().iter().all(|&w| w == 1.0));
        assert!(all.border().is_empty());
        assert_eq!(all.energy(), 0.0, "E_T sums over nodes outside the selection only");

        // D = 0 (every input node in one point): no growth under the paper rule.
        let mut sel = [false; 25];
        sel[12] = true;
        let flat = region_falloff(&g, &p, &t, &sel, at(0.0, 1), &defaults);
        assert_eq!(flat.border(), &[12]);
        assert_eq!(flat.ring_counts(), &[0]);
        assert_eq!(flat.weights().iter().filter(|&&w| w > 0.0).count(), 1);

        // d(b) = 0 under the paper rule still grows σ·1 rings.
        let still = region_falloff(&g, &p, &p, &sel, at(10.0, 3), &defaults);
        assert_eq!(still.ring_counts(), &[3]);

        // Empty graph.
        let empty = region_falloff(&NodeGraph::default(), &[], &[], &[], at(1.0, 1), &defaults);
        assert!(empty.weights().is_empty() && empty.border().is_empty());
    }

    #[test]
    fn max_rings_cap_is_counted() {
        let g = path(30);
        let p = along_x(30);
        let p_params = FalloffParams { rings: RingRule::Fixed(10), max_rings: 3, ..FalloffParams::default() };
        let f = region_falloff(&g, &p, &p, &select(30, &[10, 20]), at(29.0, 1), &p_params);
        assert_eq!(f.ring_counts(), &[3, 3]);
        assert_eq!(f.max_rings_hit(), 2);
        assert_eq!(f.weights()[6], 0.0, "4 rings from node 10");
        assert!(f.weights()[7] > 0.0, "3 rings from node 10");
    }

    #[test]
    fn nan_positions_do_not_panic() {
        let g = grid(6, 6);
        let mut p: Vec<Vec3> = (0..36).map(|v| Vec3::new((v % 6) as f32, (v / 6) as f32, 0.0)).collect();
        let mut t: Vec<Vec3> = p.iter().map(|q| *q + Vec3::new(0.0, 0.0, 0.5)).collect();
        p[14] = Vec3::NAN;
        t[15] = Vec3::new(f32::NAN, 0.0, f32::INFINITY);
        t[20] = Vec3::NAN;
        let sel: Vec<bool> = (0..36).map(|v| v % 6 < 2).collect();
        for refine in [Refine::Hausdorff, Refine::HausdorffTarget, Refine::None] {
            let f = region_falloff(&g, &p, &t, &sel, at(8.0, 1), &FalloffParams { refine, ..FalloffParams::default() });
            assert!(f.weights().iter().all(|w| (0.0..=1.0).contains(w)), "{refine:?}: {:?}", f.weights());
        }
        // A NaN diameter grows nothing.
        let f = region_falloff(&g, &p, &t, &sel, at(f32::NAN, 1), &FalloffParams::default());
        assert!(f.ring_counts().iter().all(|&nr| nr == 0));
    }

    /// Distances from `b` through unselected nodes of the `w × h` grid, by a plain queue
    /// over the grid's coordinates (not the graph): the oracle.
    fn distances_from(w: u32, h: u32, sel: &[bool], b: u32) -> Vec<Option<u32>> {
        let mut dist = vec![None; (w * h) as usize];
        dist[b as usize] = Some(0);
        let mut queue = VecDeque::from([b]);
        while let Some(u) = queue.pop_front() {
            let du = dist[u as usize].unwrap_or(0);
            for v in grid_neighbours(w, h, u) {
                if !sel[v as usize] && dist[v as usize].is_none() {
                    dist[v as usize] = Some(du + 1);
                    queue.push_back(v);
                }
            }
        }
        dist
    }

    #[derive(Debug, Clone)]
    struct Case {
        w: u32,
        h: u32,
        sel: Vec<bool>,
        p_in: Vec<Vec3>,
        p_t: Vec<Vec3>,
        diameter: f32,
        sigma: u32,
        params: FalloffParams,
    }

    impl Case {
        fn run(&self, params: &FalloffParams) -> RegionFalloff {
            region_falloff(
                &grid(self.w, self.h),
                &self.p_in,
                &self.p_t,
                &self.sel,
                at(self.diameter, self.sigma),
                params,
            )
        }
    }

    /// The minimiser on the free nodes `free` of E(w) = Σ (w − ŵ)² + γ Σ ((L w)_i)², w = 1
    /// on the selection and 0 elsewhere off `free`, with L the umbrella Laplacian of the
    /// `w × h` grid taken from its coordinates; by Gaussian elimination of the normal
    /// equations (I + γ LᵀL)_FF w_F = ŵ_F − γ (LᵀL 1_S)_F, built as dense matrices. Also
    /// returns ‖b‖ of those equations. Independent of `smooth.rs` but for the definition.
    fn dense_smooth(w: u32, h: u32, sel: &[bool], w_hat: &[f32], free: &[usize], gamma: f64) -> (Vec<f64>, f64) {
        let n = (w * h) as usize;
        let mut l = vec![vec![0.0f64; n]; n];
        for (i, row) in l.iter_mut().enumerate() {
            let neighbours: Vec<u32> = grid_neighbours(w, h, i as u32).collect();
            if neighbours.is_empty() {
                continue;
            }
            row[i] = 1.0;
            for &j in &neighbours {
                row[j as usize] -= 1.0 / neighbours.len() as f64;
            }
        }
        // (LᵀL)_jk = Σ_i L_ij L_ik.
        let ltl = |j: usize, k: usize| (0..n).map(|i| l[i][j] * l[i][k]).sum::<f64>();
        let selected: Vec<usize> = (0..n).filter(|&v| sel[v]).collect();
        let m = free.len();
        let mut a: Vec<Vec<f64>> = free
            .iter()
            .enumerate()
            .map(|(r, &j)| (0..m).map(|c| f64::from(u8::from(r == c)) + gamma * ltl(j, free[c])).collect())
            .collect();
        let mut b: Vec<f64> = free
            .iter()
            .map(|&j| f64::from(w_hat[j]) - gamma * selected.iter().map(|&s| ltl(j, s)).sum::<f64>())
            .collect();
        let b_norm = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        for col in 0..m {
            let pivot = (col..m).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs())).unwrap_or(col);
            a.swap(col, pivot);
            b.swap(col, pivot);
            let (upper, lower) = a.split_at_mut(col + 1);
            let (pivot_row, pivot_b) = (&upper[col], b[col]);
            for (row, b_row) in lower.iter_mut().zip(&mut b[col + 1..]) {
                let f = row[col] / pivot_row[col];
                for (x, &p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * p;
                }
                *b_row -= f * pivot_b;
            }
        }
        let mut x = vec![0.0; m];
        for row in (0..m).rev() {
            let sum: f64 = (row + 1..m).map(|k| a[row][k] * x[k]).sum();
            x[row] = (b[row] - sum) / a[row][row];
        }
        (x, b_norm)
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    fn case() -> impl Strategy<Value = Case> {
        let rule = prop_oneof![
            Just(RingRule::Paper),
            Just(RingRule::PaperLiteral),
            (0u32..6).prop_map(RingRule::Fixed),
            Just(RingRule::Geodesic),
        ];
        let curve = prop_oneof![
            proptest::sample::select(CurveShape::ALL.to_vec()).prop_map(Curve::pure),
            (0.0f32..1.0, 0.01f32..1.0).prop_map(|(a, b)| Curve::mix([
                (CurveShape::Linear, a),
                (CurveShape::Cosine, b)
            ])
            .unwrap_or_default()),
        ];
        let refine = proptest::sample::select(vec![
            Refine::Hausdorff,
            Refine::HausdorffTarget,
            Refine::None,
            Refine::Smooth { gamma: DEFAULT_GAMMA },
        ]);
        // Mostly small grids with dense selections, where every tie and overlap rule
        // shows in a few nodes; one case in four a grid of over 4096 triangles (2·46·46 =
        // 4232 at the least), which the graph is built from in pieces on more than one
        // thread (`mesh/graph.rs`), with a few scattered selected nodes whose rings of
        // many hops fit. (A dense selection there has a thousand borders, each searched
        // alone by the oracle: a minute a test.)
        let small = (2u32..10, 2u32..10, proptest::sample::select(vec![0.3, 0.1]));
        let large = (47u32..64, 47u32..64, proptest::sample::select(vec![0.02, 0.002]));
        prop_oneof![3 => small, 1 => large]
            .prop_flat_map(move |(w, h, density)| {
                let n = (w * h) as usize;
                (
                    Just(w),
                    Just(h),
                    proptest::collection::vec(proptest::bool::weighted(density), n),
                    proptest::collection::vec(vec3(), n),
                    proptest::collection::vec(vec3(), n),
                    0.5f32..40.0,
                    // σ(τ) up to that of 150k triangles (the 100k sample has 11).
                    1u32..16,
                    rule.clone(),
                    curve.clone(),
                    refine.clone(),
                    0.5f32..2.0,
                    // max_rings: from capping every border to past a large grid's width.
                    1u32..48,
                )
            })
            .prop_map(|(w, h, sel, p_in, delta, diameter, sigma, rings, curve, refine, scale, max_rings)| {
                let p_t = p_in.iter().zip(&delta).map(|(p, d)| *p + 0.3 * *d).collect();
                Case {
                    w,
                    h,
                    sel,
                    p_in,
                    p_t,
                    diameter,
                    sigma,
                    params: FalloffParams { rings, scale, max_rings, curve, refine, max_reach: None },
                }
            })
    }

    proptest! {
        #[test]
        fn weights_match_the_ring_oracle(c in case()) {
            let unrefined = FalloffParams { refine: Refine::None, ..c.params };
            let f = c.run(&unrefined);
            let g = grid(c.w, c.h);
            let n = g.n_nodes();
            // Best (weight, ring, border) per node by the tie rules, from plain searches.
            let mut best: Vec<Option<(f32, f32, u32, u32)>> = vec![None; n];
            let geodesic = c.params.rings == RingRule::Geodesic;
            let h = mean_edge_length(&g, &c.p_in) * (at(c.diameter, c.sigma).triangles as f64 / 1e4).sqrt();
            for (&b, &nr) in f.border().iter().zip(f.ring_counts()) {
                let d = border_displacement(c.p_in[b as usize], c.p_t[b as usize]);
                prop_assert_eq!(nr, c.params.ring_count(d, c.diameter, c.sigma));
                // (ring or hops, weight, how near) per node, from this border alone.
                let claims: Vec<Option<(u32, f32, f64)>> = if geodesic {
                    let reach = f64::from(nr) * h;
                    let found = geodesic::surface_distances(&g, &c.p_in, &[(b, 0)], &c.sel, reach);
                    found.dist.iter().zip(&found.hops).map(|(&dist, &hops)| {
                        let w = c.params.curve.weight_at((1.0 - dist / reach) as f32);
                        (dist > 0.0 && dist.is_finite() && w > 0.0).then_some((hops, w, dist))
                    }).collect()
                } else {
                    distances_from(c.w, c.h, &c.sel, b).into_iter().map(|dist| {
                        let k = dist.filter(|&k| k >= 1 && k <= nr)?;
                        Some((k, c.params.curve.weight(k, nr), f64::from(k)))
                    }).collect()
                };
                for (v, claim) in claims.into_iter().enumerate() {
                    let Some((k, w, near)) = claim else { continue };
                    // The claim key compares f32 distances.
                    let near = near as f32;
                    let better = match best[v] {
                        None => true,
                        Some((bw, bnear, _, _)) => w > bw || (w == bw && near < bnear),
                    };
                    if better {
                        best[v] = Some((w, near, k, b));
                    }
                }
            }
            for (v, &got) in f.weights().iter().enumerate() {
                prop_assert!((0.0..=1.0).contains(&got));
                if c.sel[v] {
                    prop_assert_eq!(got, 1.0);
                    prop_assert_eq!(f.owner(v as u32), None);
                } else if let Some((w, _, k, b)) = best[v] {
                    prop_assert_eq!(got, w);
                    prop_assert!(got > 0.0);
                    prop_assert_eq!(f.owner(v as u32), Some(b));
                    if !geodesic {
                        // Under geodesic, equal-length paths may differ in edges.
                        prop_assert_eq!(f.ring(v as u32), Some(k));
                    }
                } else {
                    prop_assert_eq!(got, 0.0, "node {} lies past every border's Nr", v);
                    prop_assert_eq!(f.owner(v as u32), None);
                }
            }
        }

        #[test]
        fn refinement_only_lowers(c in case()) {
            let raw = c.run(&FalloffParams { refine: Refine::None, ..c.params });
            for refine in [Refine::Hausdorff, Refine::HausdorffTarget] {
                let refined = c.run(&FalloffParams { refine, ..c.params });
                prop_assert_eq!(refined.border(), raw.border());
                let mut lowered = 0;
                for (v, (&r, &w)) in refined.weights().iter().zip(raw.weights()).enumerate() {
                    prop_assert!((0.0..=1.0).contains(&r));
                    prop_assert!(r <= w, "{:?} raised node {}: {} > {}", refine, v, r, w);
                    lowered += usize::from(r < w);
                }
                prop_assert_eq!(lowered, refined.n_lowered());
                prop_assert_eq!(refined.energy_unrefined(), raw.energy());
                prop_assert!(refined.energy() <= raw.energy());
            }
        }

        #[test]
        fn smooth_refines_the_rings_weights(c in case()) {
            let gamma = 2.0;
            let raw = c.run(&FalloffParams { refine: Refine::None, ..c.params });
            let smooth = c.run(&FalloffParams { refine: Refine::Smooth { gamma }, ..c.params });
            prop_assert_eq!(smooth.energy_unrefined(), raw.energy());
            prop_assert_eq!(smooth.border(), raw.border());
            let (w_hat, got) = (raw.weights(), smooth.weights());
            let free: Vec<usize> = (0..w_hat.len()).filter(|&v| !c.sel[v] && w_hat[v] > 0.0).collect();
            for (v, (&s, &r)) in got.iter().zip(w_hat).enumerate() {
                prop_assert!((0.0..=1.0).contains(&s));
                if c.sel[v] || r == 0.0 {
                    prop_assert_eq!(s, r, "node {} is not free", v);
                }
            }
            // The dense system is cubic in |F|: the large grids are left to the checks above.
            if free.is_empty() || free.len() > 100 {
                return Ok(());
            }
            let (want, b_norm) = dense_smooth(c.w, c.h, &c.sel, w_hat, &free, f64::from(gamma));
            // A = I + γ LᵀL has no eigenvalue below 1, so the solve's stopping rule,
            // ‖r‖ ≤ TOLERANCE · ‖b‖, bounds the error the same way: ‖x − x*‖ ≤ ‖A⁻¹‖ ‖r‖.
            // Clamping moves no two values further apart; the f32 result adds a rounding.
            let tolerance = TOLERANCE * b_norm + 1e-7;
            for (&v, &x) in free.iter().zip(&want) {
                let x = x.clamp(0.0, 1.0);
                prop_assert!((f64::from(got[v]) - x).abs() <= tolerance, "node {}: {} against {} (±{})", v, got[v], x, tolerance);
            }
        }

        #[test]
        fn thread_count_does_not_change_the_result(c in case()) {
            let run_on = |threads| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map(|pool| pool.install(|| c.run(&c.params)))
            };
            let (one, two) = (run_on(1), run_on(2));
            prop_assert!(one.is_ok() && two.is_ok(), "thread pools");
            if let (Ok(one), Ok(two)) = (one, two) {
                let bits = |f: &RegionFalloff| f.weights().iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&one), bits(&two));
                prop_assert_eq!(one, two);
            }
        }
    }
}
