//! Automatic falloff around a selection: the rings, ring counts Nr and transition curves
//! of Ilie, Negrescu and Stanomir, *Energy minimization tool for generating composite
//! facial expressions in 3D facial animations*, §3 (eqs. 5, 6, 7, 8), read as DESIGN.md §3
//! fixes it.
//!
//! [`region_falloff`] takes the node graph of one mesh, the node positions of the input
//! (base) and target expressions, a selection, the diameter D and σ(τ), and returns one
//! weight per node in [0, 1]: 1 on the selection; on ring k (1 ≤ k ≤ Nr(b)) of each border
//! node b the transition curve of eq. 5; the highest weight where the rings of several
//! border nodes overlap; 0 everywhere else. The weights are then lowered by the
//! refinement of §4 ([`crate::refine`], eq. 9) unless [`Refine::None`] is asked for.
//! Positions, d(b) and D are in model units (whatever the asset uses); Nr and ring indices
//! count graph edges; weights have no unit.
//!
//! Degenerate input never panics (only slices whose length differs from the graph's node
//! count do): an empty selection gives all-zero weights and no border; a selection that
//! covers every node (or every node of its connected components) has no border, so only
//! its 1s; under the `paper` rules a D that is zero, negative or not finite, or a d(b) that
//! is not finite, gives that border no rings, because there is no scale to measure d
//! against. NaN positions make NaN distances, which grow no rings and lower no weight.
//! The result is deterministic and does not depend on rayon's thread count: the searches
//! run in parallel, and each node keeps the claim that wins a total order (weight, then
//! ring, then border), whatever order the claims arrive in.

use glam::Vec3;
use rayon::prelude::*;

use crate::mesh::NodeGraph;
use crate::refine;

/// Marks "no node" in the per-node owner and ring arrays.
const NONE: u32 = u32::MAX;

/// σ(τ) = 1 + ⌊τ/10⁴⌋ (eq. 8): rings per unit of relative displacement, grown with the
/// triangle count τ so that a denser mesh covers the same surface.
pub fn sigma(triangle_count: usize) -> u32 {
    u32::try_from(triangle_count / 10_000).unwrap_or(u32::MAX).saturating_add(1)
}

/// d(b) = E_b(1) = ‖p_in(b) − p_t(b)‖ (eq. 6): how far border node b travels, in model
/// units. Eq. 6 is eq. 1 at full weight, so it is computed by [`refine::energy`].
pub fn border_displacement(p_in: Vec3, p_t: Vec3) -> f32 {
    refine::energy(1.0, p_in, p_t)
}

/// Nr = σ · ⌊1 + d / (D·10⁻²)⌋: eq. 7 with its constant 1 read as one percent of D
/// (DESIGN.md §3, the default `paper` rule). It equals the printed eq. 7 when D = 100 and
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

/// T_l(k) = (Nr + 1 − k) / (Nr + 1) (eq. 5, linear transition curve).
///
/// k is the ring index, 1..=Nr; it is clamped to 0..=Nr + 1, so k = 0 (the selection)
/// gives 1 and any k past Nr gives 0. Every curve below is built on this one.
pub fn linear(k: u32, nr: u32) -> f32 {
    let nr = f64::from(nr);
    let k = f64::from(k).min(nr + 1.0);
    ((nr + 1.0 - k) / (nr + 1.0)) as f32
}

/// T_s(k) = sin(T_l(k) · π/2) (eq. 5, sine transition curve): stays high near the
/// selection, then drops.
pub fn sine(k: u32, nr: u32) -> f32 {
    (f64::from(linear(k, nr)) * std::f64::consts::FRAC_PI_2).sin() as f32
}

/// T_c(k) = 1 − cos(T_l(k) · π/2) (eq. 5, cosine transition curve): drops quickly near the
/// selection, then lingers.
pub fn cosine(k: u32, nr: u32) -> f32 {
    (1.0 - (f64::from(linear(k, nr)) * std::f64::consts::FRAC_PI_2).cos()) as f32
}

/// 3t² − 2t³ of t = T_l(k) (DESIGN.md §3; not in the paper): flat at both ends of the
/// transition.
pub fn smoothstep(k: u32, nr: u32) -> f32 {
    let t = f64::from(linear(k, nr));
    (t * t * (3.0 - 2.0 * t)) as f32
}

/// How many rings each border node grows (DESIGN.md §3, `rings`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RingRule {
    /// [`ring_count_paper`]: eq. 7 with its 1 read as 1 % of D (unit-independent).
    #[default]
    Paper,
    /// [`ring_count_paper_literal`]: eq. 7 as printed, in model units.
    PaperLiteral,
    /// The same Nr for every border node: the paper's uniform radial expansion.
    Fixed(u32),
}

impl RingRule {
    /// Nr of a border node that travels `d`, before [`FalloffParams::scale`] and
    /// [`FalloffParams::max_rings`]. `Fixed` ignores d, D and σ.
    pub fn ring_count(self, d: f32, diameter: f32, sigma: u32) -> u32 {
        match self {
            RingRule::Paper => ring_count_paper(d, diameter, sigma),
            RingRule::PaperLiteral => ring_count_paper_literal(d, diameter, sigma),
            RingRule::Fixed(nr) => nr,
        }
    }
}

/// One of the transition curves a [`Curve`] mixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CurveShape {
    /// [`linear`], T_l of eq. 5.
    Linear,
    /// [`sine`], T_s of eq. 5.
    Sine,
    /// [`cosine`], T_c of eq. 5.
    Cosine,
    /// [`smoothstep`] of T_l.
    Smoothstep,
}

impl CurveShape {
    /// Every shape, in the order a [`Curve`] stores their coefficients.
    pub const ALL: [CurveShape; 4] = [CurveShape::Linear, CurveShape::Sine, CurveShape::Cosine, CurveShape::Smoothstep];

    /// The recipe name: `linear`, `sine`, `cosine` or `smoothstep`.
    pub fn name(self) -> &'static str {
        match self {
            CurveShape::Linear => "linear",
            CurveShape::Sine => "sine",
            CurveShape::Cosine => "cosine",
            CurveShape::Smoothstep => "smoothstep",
        }
    }

    /// The weight of ring k of Nr under this shape alone.
    pub fn eval(self, k: u32, nr: u32) -> f32 {
        match self {
            CurveShape::Linear => linear(k, nr),
            CurveShape::Sine => sine(k, nr),
            CurveShape::Cosine => cosine(k, nr),
            CurveShape::Smoothstep => smoothstep(k, nr),
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for CurveShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a curve mix was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CurveError {
    /// A coefficient is negative, NaN or infinite.
    #[error(
        "transition curve coefficient `{shape}: {value}` is invalid; \
         coefficients must be finite and not negative"
    )]
    InvalidCoefficient {
        /// The curve the coefficient belongs to.
        shape: CurveShape,
        /// The coefficient as given.
        value: f32,
    },
    /// No coefficient is positive, so there is nothing to normalise.
    #[error("every transition curve coefficient is zero; give at least one curve a positive weight")]
    AllZero,
}

/// A transition curve: a mix of [`CurveShape`]s with non-negative coefficients that sum
/// to 1 (the paper allows "any linear combination" of its three curves; DESIGN.md §3
/// keeps the mix convex so weights stay in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curve {
    /// Indexed by [`CurveShape::index`]; finite, ≥ 0, summing to 1 up to rounding.
    coefficients: [f32; 4],
}

impl Curve {
    /// One shape alone.
    pub const fn pure(shape: CurveShape) -> Curve {
        let mut coefficients = [0.0; 4];
        coefficients[shape as usize] = 1.0;
        Curve { coefficients }
    }

    /// A mix such as `{linear: 0.25, sine: 0.75}`. Coefficients are normalised to sum 1, so
    /// `{linear: 1, sine: 3}` is the same curve; a shape given twice adds up.
    ///
    /// # Errors
    /// [`CurveError::InvalidCoefficient`] for a negative or non-finite coefficient,
    /// [`CurveError::AllZero`] when none is positive (including an empty mix).
    pub fn mix(terms: impl IntoIterator<Item = (CurveShape, f32)>) -> Result<Curve, CurveError> {
        // f64 so that large finite coefficients cannot overflow the sum.
        let mut sums = [0.0f64; 4];
        for (shape, value) in terms {
            if !value.is_finite() || value < 0.0 {
                return Err(CurveError::InvalidCoefficient { shape, value });
            }
            sums[shape.index()] += f64::from(value);
        }
        let total: f64 = sums.iter().sum();
        if total <= 0.0 {
            return Err(CurveError::AllZero);
        }
        Ok(Curve { coefficients: sums.map(|c| (c / total) as f32) })
    }

    /// The normalised coefficient of `shape` (0 when the mix leaves it out).
    pub fn coefficient(&self, shape: CurveShape) -> f32 {
        self.coefficients[shape.index()]
    }

    /// The weight of ring k (1..=Nr) of a border node with Nr rings, in [0, 1]; k = 0
    /// gives 1 and k > Nr gives 0 (see [`linear`]).
    pub fn weight(&self, k: u32, nr: u32) -> f32 {
        let mut w = 0.0f32;
        for shape in CurveShape::ALL {
            let c = self.coefficient(shape);
            // Skipping absent shapes keeps a pure curve bit-identical to its function.
            if c > 0.0 {
                w += c * shape.eval(k, nr);
            }
        }
        // Normalised coefficients can sum to 1 + ε.
        w.clamp(0.0, 1.0)
    }
}

impl Default for Curve {
    fn default() -> Self {
        Curve::pure(CurveShape::Sine)
    }
}

/// Which refinement of paper §4 (eq. 9) lowers the weights (DESIGN.md §4, `refine`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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
}

/// How a region grows: DESIGN.md §3's `rings`, `scale`, `max_rings`, `curve` and §4's
/// `refine`.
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
    /// The refinement of eq. 9.
    pub refine: Refine,
}

impl Default for FalloffParams {
    fn default() -> Self {
        FalloffParams {
            rings: RingRule::Paper,
            scale: 1.0,
            max_rings: 64,
            curve: Curve::default(),
            refine: Refine::Hausdorff,
        }
    }
}

impl FalloffParams {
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

    /// How many weights the refinement lowered.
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

/// The overlap rule of DESIGN.md §3 — higher weight, then smaller ring — packed into one
/// integer that grows with preference: the weight's bits (which order like the weights,
/// all being ≥ 0) above the complement of the ring index. 0 is "unclaimed". The last rule,
/// smaller border, is applied beside the key.
fn claim_key(weight: f32, ring: u32) -> u64 {
    // Also maps −0.0, whose bits would sort above every weight, to 0.
    let bits = if weight > 0.0 { weight.to_bits() } else { 0 };
    (u64::from(bits) << 32) | u64::from(!ring)
}

/// Inverse of [`claim_key`]: (weight, ring), (0, [`NONE`]) for the unclaimed key 0.
fn unpack_claim(key: u64) -> (f32, u32) {
    (f32::from_bits((key >> 32) as u32), !(key as u32))
}

/// A node's best claim among a group of borders: (node, [`claim_key`], border position).
type Claim = (u32, u64, u32);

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
        claims.extend(next.iter().map(|&v| (v, key, label[v as usize])));
        std::mem::swap(ring, next);
    }
}

/// The falloff of one region (DESIGN.md §3), refined per §4 unless `params.refine` is
/// [`Refine::None`].
///
/// `p_in` and `p_t` are the node positions of the input (base) and target expressions,
/// `selected` the region's selection, `diameter` D of the input expression and `sigma`
/// σ(τ) (see [`sigma`]). Degenerate input is described in the module documentation.
///
/// # Panics
/// When `p_in`, `p_t` or `selected` does not have one entry per graph node.
pub fn region_falloff(
    graph: &NodeGraph,
    p_in: &[Vec3],
    p_t: &[Vec3],
    selected: &[bool],
    diameter: f32,
    sigma: u32,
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

    let border: Vec<u32> = (0..n_nodes as u32)
        .filter(|&v| selected[v as usize] && graph.neighbors(v).iter().any(|&u| !selected[u as usize]))
        .collect();

    let mut max_rings_hit = 0;
    let ring_counts: Vec<u32> = border
        .iter()
        .map(|&b| {
            let d = border_displacement(p_in[b as usize], p_t[b as usize]);
            let nr = params.scaled_ring_count(d, diameter, sigma);
            if nr > params.max_rings {
                max_rings_hit += 1;
            }
            nr.min(params.max_rings)
        })
        .collect();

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
                claim_rings(graph, &border, members, nr, &params.curve, scratch, &mut claims);
                claims
            },
        )
        .collect();

    // Key, then smaller border, is a total order, so the winner does not depend on the
    // order the groups are merged in.
    let mut keys = vec![0u64; n_nodes];
    let mut owner = vec![NONE; n_nodes];
    for &(v, key, pos) in group_claims.iter().flatten() {
        let v = v as usize;
        if key > keys[v] || (key == keys[v] && pos < owner[v]) {
            keys[v] = key;
            owner[v] = pos;
        }
    }
    drop(group_claims);
    let (mut weights, ring): (Vec<f32>, Vec<u32>) = keys
        .iter()
        .zip(selected)
        .map(|(&key, &s)| {
            let (w, k) = unpack_claim(key);
            (if s { 1.0 } else { w }, k)
        })
        .unzip();
    drop(keys);

    let energy_unrefined = refine::total_energy(&weights, p_in, p_t, selected);
    let n_lowered = if params.refine == Refine::None {
        0
    } else {
        // A node on ring n is checked against ring n − 1 of its owner: grow each owner's
        // rings as far as that, and no other border's.
        let mut needed = vec![0u32; border.len()];
        for (&pos, &n) in owner.iter().zip(&ring) {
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
        refine::refine_weights(&mut weights, &owner, &ring, &rings, p_in, p_t, params.refine)
    };
    let energy = refine::total_energy(&weights, p_in, p_t, selected);

    RegionFalloff { weights, border, ring_counts, owner, ring, max_rings_hit, n_lowered, energy_unrefined, energy }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::VecDeque;

    fn path(n: u32) -> NodeGraph {
        NodeGraph::from_edges(n as usize, (1..n).map(|i| (i - 1, i)))
    }

    /// A `w × h` grid triangulated along (x, y)–(x+1, y+1); node id = y·w + x.
    fn grid(w: u32, h: u32) -> NodeGraph {
        let id = |x: u32, y: u32| y * w + x;
        let mut edges = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if x + 1 < w {
                    edges.push((id(x, y), id(x + 1, y)));
                }
                if y + 1 < h {
                    edges.push((id(x, y), id(x, y + 1)));
                }
                if x + 1 < w && y + 1 < h {
                    edges.push((id(x, y), id(x + 1, y + 1)));
                }
            }
        }
        NodeGraph::from_edges((w * h) as usize, edges)
    }

    fn along_x(n: u32) -> Vec<Vec3> {
        (0..n).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect()
    }

    fn select(n: u32, nodes: &[u32]) -> Vec<bool> {
        (0..n).map(|v| nodes.contains(&v)).collect()
    }

    fn params(rings: RingRule, curve: CurveShape, refine: Refine) -> FalloffParams {
        FalloffParams { rings, curve: Curve::pure(curve), refine, ..FalloffParams::default() }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-6
    }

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
    fn border_displacement_eq6() {
        // ‖(1, 2, 3) − (4, 6, 3)‖ = √(9 + 16) = 5
        assert_eq!(border_displacement(Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 6.0, 3.0)), 5.0);
    }

    #[test]
    fn transition_curves_eq5_nr5() {
        // T_l = (6 − k)/6; T_s = sin(T_l·π/2); T_c = 1 − cos(T_l·π/2); 3t² − 2t³ of T_l.
        // k=1: 5/6, sin 75° = 0.9659258, 1 − cos 75° = 0.7411810, 200/216 = 0.9259259
        // k=2: 4/6, sin 60° = 0.8660254, 1 − cos 60° = 0.5,       20/27   = 0.7407407
        // k=3: 3/6, sin 45° = 0.7071068, 1 − cos 45° = 0.2928932, 0.5
        // k=4: 2/6, sin 30° = 0.5,       1 − cos 30° = 0.1339746, 7/27    = 0.2592593
        // k=5: 1/6, sin 15° = 0.2588190, 1 − cos 15° = 0.0340742, 16/216  = 0.0740741
        let half_root2 = std::f32::consts::FRAC_1_SQRT_2;
        let table = [
            (1, 5.0 / 6.0, 0.965_926, 0.741_181, 200.0 / 216.0),
            (2, 4.0 / 6.0, 0.866_025_4, 0.5, 20.0 / 27.0),
            (3, 3.0 / 6.0, half_root2, 1.0 - half_root2, 0.5),
            (4, 2.0 / 6.0, 0.5, 0.133_974_6, 7.0 / 27.0),
            (5, 1.0 / 6.0, 0.258_819, 0.034_074_2, 16.0 / 216.0),
        ];
        for (k, tl, ts, tc, tss) in table {
            assert!(close(linear(k, 5), tl), "T_l({k})");
            assert!(close(sine(k, 5), ts), "T_s({k})");
            assert!(close(cosine(k, 5), tc), "T_c({k})");
            assert!(close(smoothstep(k, 5), tss), "smoothstep({k})");
        }
        for shape in CurveShape::ALL {
            assert_eq!(shape.eval(0, 5), 1.0, "{shape} at the selection");
            assert_eq!(shape.eval(6, 5), 0.0, "{shape} one past Nr");
            assert_eq!(shape.eval(60, 5), 0.0, "{shape} far past Nr");
        }
    }

    #[test]
    fn curve_mix_normalises() {
        // {linear: 0.25, sine: 0.75} at k=1, Nr=5: 0.25·5/6 + 0.75·0.9659258 = 0.9327777
        let mix = Curve::mix([(CurveShape::Linear, 0.25), (CurveShape::Sine, 0.75)]).unwrap();
        assert!(close(mix.weight(1, 5), 0.932_777_7));
        let scaled = Curve::mix([(CurveShape::Linear, 1.0), (CurveShape::Sine, 3.0)]).unwrap();
        assert!(close(scaled.coefficient(CurveShape::Linear), 0.25));
        assert!(close(scaled.coefficient(CurveShape::Sine), 0.75));
        assert_eq!(scaled.coefficient(CurveShape::Cosine), 0.0);
        let twice = Curve::mix([(CurveShape::Cosine, 1.0), (CurveShape::Cosine, 1.0)]).unwrap();
        assert_eq!(twice, Curve::pure(CurveShape::Cosine));
        assert_eq!(Curve::default().weight(3, 5), sine(3, 5));
        for k in 0..=7 {
            let w = mix.weight(k, 5);
            assert!((0.0..=1.0).contains(&w), "k={k}: {w}");
        }
    }

    #[test]
    fn curve_mix_rejects_bad_coefficients() {
        let bad = |v: f32| CurveError::InvalidCoefficient { shape: CurveShape::Sine, value: v };
        assert_eq!(Curve::mix([(CurveShape::Sine, -0.5)]), Err(bad(-0.5)));
        assert_eq!(Curve::mix([(CurveShape::Sine, f32::INFINITY)]), Err(bad(f32::INFINITY)));
        assert!(matches!(
            Curve::mix([(CurveShape::Linear, 1.0), (CurveShape::Sine, f32::NAN)]),
            Err(CurveError::InvalidCoefficient { shape: CurveShape::Sine, .. })
        ));
        assert_eq!(Curve::mix([(CurveShape::Linear, 0.0)]), Err(CurveError::AllZero));
        assert_eq!(Curve::mix([]), Err(CurveError::AllZero));
    }

    #[test]
    fn rings_on_a_path() {
        // 0-1-2-3-4-5-6, selection {3}, Nr = 2, linear: ring 1 = {2, 4} at 2/3,
        // ring 2 = {1, 5} at 1/3, nodes 0 and 6 lie past Nr.
        let g = path(7);
        let p = along_x(7);
        let sel = select(7, &[3]);
        let f = region_falloff(&g, &p, &p, &sel, 6.0, 1, &params(RingRule::Fixed(2), CurveShape::Linear, Refine::None));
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
        let f =
            region_falloff(&g, &p_in, &p_t, &sel, 100.0, 1, &params(RingRule::Paper, CurveShape::Linear, Refine::None));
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
        let f =
            region_falloff(&g, &p_in, &p_t, &sel, 100.0, 1, &params(RingRule::Paper, CurveShape::Linear, Refine::None));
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
            4.0,
            1,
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
        let f =
            region_falloff(&g, &p, &p, &sel, 27.0, 1, &params(RingRule::Fixed(3), CurveShape::Sine, Refine::Hausdorff));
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
        let f =
            region_falloff(&g, &p_in, &p_t, &sel, 100.0, 2, &params(RingRule::Paper, CurveShape::Linear, Refine::None));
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
    fn degenerate_selections() {
        let g = grid(5, 5);
        let p: Vec<Vec3> = (0..25).map(|v| Vec3::new(v as f32, 0.0, 0.0)).collect();
        let mut t = p.clone();
        t.iter_mut().for_each(|q| q.y += 1.0);
        let defaults = FalloffParams::default();

        let none = region_falloff(&g, &p, &t, &[false; 25], 10.0, 1, &defaults);
        assert!(none.weights().iter().all(|&w| w == 0.0));
        assert!(none.border().is_empty());
        assert_eq!(none.ring_count_stats(), None);
        assert_eq!(none.energy(), 0.0);

        let all = region_falloff(&g, &p, &t, &[true; 25], 10.0, 1, &defaults);
        assert!(all.weights().iter().all(|&w| w == 1.0));
        assert!(all.border().is_empty());
        assert_eq!(all.energy(), 0.0, "E_T sums over nodes outside the selection only");

        // D = 0 (every input node in one point): no growth under the paper rule.
        let mut sel = [false; 25];
        sel[12] = true;
        let flat = region_falloff(&g, &p, &t, &sel, 0.0, 1, &defaults);
        assert_eq!(flat.border(), &[12]);
        assert_eq!(flat.ring_counts(), &[0]);
        assert_eq!(flat.weights().iter().filter(|&&w| w > 0.0).count(), 1);

        // d(b) = 0 under the paper rule still grows σ·1 rings.
        let still = region_falloff(&g, &p, &p, &sel, 10.0, 3, &defaults);
        assert_eq!(still.ring_counts(), &[3]);

        // Empty graph.
        let empty = region_falloff(&NodeGraph::default(), &[], &[], &[], 1.0, 1, &defaults);
        assert!(empty.weights().is_empty() && empty.border().is_empty());
    }

    #[test]
    fn max_rings_cap_is_counted() {
        let g = path(30);
        let p = along_x(30);
        let p_params = FalloffParams { rings: RingRule::Fixed(10), max_rings: 3, ..FalloffParams::default() };
        let f = region_falloff(&g, &p, &p, &select(30, &[10, 20]), 29.0, 1, &p_params);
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
            let f = region_falloff(&g, &p, &t, &sel, 8.0, 1, &FalloffParams { refine, ..FalloffParams::default() });
            assert!(f.weights().iter().all(|w| (0.0..=1.0).contains(w)), "{refine:?}: {:?}", f.weights());
        }
        // A NaN diameter grows nothing.
        let f = region_falloff(&g, &p, &t, &sel, f32::NAN, 1, &FalloffParams::default());
        assert!(f.ring_counts().iter().all(|&nr| nr == 0));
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

    /// Distances from `b` through unselected nodes, by a plain queue: the oracle.
    fn distances_from(g: &NodeGraph, sel: &[bool], b: u32) -> Vec<Option<u32>> {
        let mut dist = vec![None; g.n_nodes()];
        dist[b as usize] = Some(0);
        let mut queue = VecDeque::from([b]);
        while let Some(u) = queue.pop_front() {
            let du = dist[u as usize].unwrap_or(0);
            for &v in g.neighbors(u) {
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
            region_falloff(&grid(self.w, self.h), &self.p_in, &self.p_t, &self.sel, self.diameter, self.sigma, params)
        }
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    fn case() -> impl Strategy<Value = Case> {
        let rule =
            prop_oneof![Just(RingRule::Paper), Just(RingRule::PaperLiteral), (0u32..6).prop_map(RingRule::Fixed),];
        let curve = prop_oneof![
            proptest::sample::select(CurveShape::ALL.to_vec()).prop_map(Curve::pure),
            (0.0f32..1.0, 0.01f32..1.0).prop_map(|(a, b)| Curve::mix([
                (CurveShape::Linear, a),
                (CurveShape::Cosine, b)
            ])
            .unwrap_or_default()),
        ];
        let refine = proptest::sample::select(vec![Refine::Hausdorff, Refine::HausdorffTarget, Refine::None]);
        (2u32..10, 2u32..10)
            .prop_flat_map(move |(w, h)| {
                let n = (w * h) as usize;
                (
                    Just(w),
                    Just(h),
                    proptest::collection::vec(proptest::bool::weighted(0.3), n),
                    proptest::collection::vec(vec3(), n),
                    proptest::collection::vec(vec3(), n),
                    0.5f32..40.0,
                    1u32..3,
                    rule.clone(),
                    curve.clone(),
                    refine.clone(),
                    0.5f32..2.0,
                )
            })
            .prop_map(|(w, h, sel, p_in, delta, diameter, sigma, rings, curve, refine, scale)| {
                let p_t = p_in.iter().zip(&delta).map(|(p, d)| *p + 0.3 * *d).collect();
                Case {
                    w,
                    h,
                    sel,
                    p_in,
                    p_t,
                    diameter,
                    sigma,
                    params: FalloffParams { rings, scale, max_rings: 8, curve, refine },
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
            let mut best: Vec<Option<(f32, u32, u32)>> = vec![None; n];
            for (&b, &nr) in f.border().iter().zip(f.ring_counts()) {
                let d = border_displacement(c.p_in[b as usize], c.p_t[b as usize]);
                prop_assert_eq!(nr, c.params.ring_count(d, c.diameter, c.sigma));
                for (v, dist) in distances_from(&g, &c.sel, b).into_iter().enumerate() {
                    let Some(k) = dist.filter(|&k| k >= 1 && k <= nr) else { continue };
                    let w = c.params.curve.weight(k, nr);
                    let better = match best[v] {
                        None => true,
                        Some((bw, bk, _)) => w > bw || (w == bw && k < bk),
                    };
                    if better {
                        best[v] = Some((w, k, b));
                    }
                }
            }
            for (v, &got) in f.weights().iter().enumerate() {
                prop_assert!((0.0..=1.0).contains(&got));
                if c.sel[v] {
                    prop_assert_eq!(got, 1.0);
                    prop_assert_eq!(f.owner(v as u32), None);
                } else if let Some((w, k, b)) = best[v] {
                    prop_assert_eq!(got, w);
                    prop_assert!(got > 0.0);
                    prop_assert_eq!(f.owner(v as u32), Some(b));
                    prop_assert_eq!(f.ring(v as u32), Some(k));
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
