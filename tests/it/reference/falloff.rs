//! docs/method.md §3–§5 on the nodes of a [`Mesh`]: the selection, eqs. 5–9 and the
//! composite, in f64 and by the plainest loops that give them: a breadth-first search
//! per border node, every claim kept and the best chosen, every Hausdorff distance over
//! every pair of points.

use std::collections::VecDeque;

use super::mesh::{diameter, dist, Expression, Mesh};

/// A spatial selector of §8, read on neutral positions in mesh space, inclusive.
#[derive(Clone, Copy, Debug)]
pub enum Selector {
    /// ‖p − c‖ ≤ r.
    Sphere { center: [f64; 3], radius: f64 },
    /// (p − point)·normal ≥ 0.
    HalfSpace { point: [f64; 3], normal: [f64; 3] },
}

impl Selector {
    fn contains(&self, p: [f64; 3]) -> bool {
        match *self {
            Selector::Sphere { center, radius } => dist(p, center) <= radius,
            Selector::HalfSpace { point, normal } => (0..3).map(|c| (p[c] - point[c]) * normal[c]).sum::<f64>() >= 0.0,
        }
    }
}

/// A transition curve of eq. 5.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    Linear,
    Sine,
    Cosine,
    Smoothstep,
}

impl Shape {
    fn of(self, t: f64) -> f64 {
        match self {
            Shape::Linear => t,
            Shape::Sine => (t * std::f64::consts::FRAC_PI_2).sin(),
            Shape::Cosine => 1.0 - (t * std::f64::consts::FRAC_PI_2).cos(),
            Shape::Smoothstep => 3.0 * t * t - 2.0 * t * t * t,
        }
    }
}

/// How Nr is found (§3's `rings`).
#[derive(Clone, Copy, Debug)]
pub enum Rings {
    /// σ · (1 + ⌊100 · d(b) / D⌋).
    Paper,
    /// N for every border node.
    Fixed(u32),
}

/// §4's `refine`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refine {
    None,
    /// V2 in the result.
    Hausdorff,
    /// V2 in the target.
    HausdorffTarget,
}

/// A region's falloff options; `max_rings` is 64 and `scale` 1, as by default.
#[derive(Clone, Debug)]
pub struct Params {
    pub rings: Rings,
    /// A convex mix of curves: (shape, coefficient), normalised to sum 1.
    pub curve: Vec<(Shape, f64)>,
    pub refine: Refine,
}

/// The falloff of one region on the nodes, with the counts `check` reports.
pub struct Falloff {
    /// One weight per node.
    pub weights: Vec<f64>,
    /// The weights before refinement.
    pub unrefined: Vec<f64>,
    /// ‖p_in − p_t‖ per node.
    pub moved: Vec<f64>,
    /// For each node that eq. 9 tested, E_v(w_v) − HD_s: lowered where positive.
    pub margin: Vec<Option<f64>>,
    pub selected: usize,
    pub border: usize,
    /// Nr of each border node, ascending node order of the border.
    pub ring_counts: Vec<u32>,
    /// Nodes outside S with w > 0.
    pub affected: usize,
    /// Nodes whose weight eq. 9 lowered.
    pub lowered: usize,
    /// D of the input expression.
    pub diameter: f64,
    /// E_T (eq. 2) before and after refinement.
    pub energy_unrefined: f64,
    pub energy: f64,
    /// §10's seam of the final weights.
    pub seam: f64,
}

/// §8: a node is selected when any of its vertices is.
pub fn select(mesh: &Mesh, selector: &Selector) -> Vec<bool> {
    let mut selected = vec![false; mesh.n_nodes()];
    for (p, prim) in mesh.primitives.iter().enumerate() {
        for (v, &pos) in prim.positions.iter().enumerate() {
            if selector.contains(pos) {
                selected[mesh.node_of[p][v]] = true;
            }
        }
    }
    selected
}

/// A claim on a node: ring k of a border node with Nr rings.
#[derive(Clone, Copy)]
struct Claim {
    k: u32,
    nr: u32,
    border: usize,
}

impl Claim {
    /// Whether this claim beats `other` under §3: the higher weight, then the smaller
    /// ring, then the smaller border node. Every curve rises strictly with T_l =
    /// (Nr + 1 − k)/(Nr + 1), so weights compare as those fractions, exactly.
    fn beats(&self, other: &Claim) -> bool {
        let lhs = (self.nr + 1 - self.k) as u64 * (other.nr + 1) as u64;
        let rhs = (other.nr + 1 - other.k) as u64 * (self.nr + 1) as u64;
        (lhs, std::cmp::Reverse(self.k), std::cmp::Reverse(self.border))
            > (rhs, std::cmp::Reverse(other.k), std::cmp::Reverse(other.border))
    }
}

/// Rings 0 … `nr` of border node `b`: breadth-first through nodes outside S, stopping at
/// ring `nr` or at the first empty ring.
fn rings_of(mesh: &Mesh, selected: &[bool], b: usize, nr: u32) -> Vec<Vec<usize>> {
    let mut rings = vec![vec![b]];
    let mut seen = vec![false; mesh.n_nodes()];
    seen[b] = true;
    let mut queue: VecDeque<usize> = VecDeque::new();
    for _ in 0..nr {
        let mut next = Vec::new();
        queue.extend(rings.last().unwrap());
        while let Some(u) = queue.pop_front() {
            for &v in &mesh.neighbours[u] {
                if !selected[v] && !seen[v] {
                    seen[v] = true;
                    next.push(v);
                }
            }
        }
        if next.is_empty() {
            break;
        }
        rings.push(next);
    }
    rings
}

/// HD(A, B) = max over a of min over b of ‖a − b‖ (eq. 3). B is sorted by x, and the
/// search for a's nearest point stops once the x gap alone exceeds the nearest found.
fn hausdorff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let mut b = b.to_vec();
    b.sort_by(|p, q| p[0].total_cmp(&q[0]));
    let mut worst = 0.0f64;
    for &p in a {
        let start = b.partition_point(|q| q[0] < p[0]);
        let mut nearest = f64::INFINITY;
        for q in &b[start..] {
            if q[0] - p[0] >= nearest {
                break;
            }
            nearest = nearest.min(dist(p, *q));
        }
        for q in b[..start].iter().rev() {
            if p[0] - q[0] >= nearest {
                break;
            }
            nearest = nearest.min(dist(p, *q));
        }
        worst = worst.max(nearest);
    }
    worst
}

/// D of expression `e` (§2).
pub fn diameter_of(mesh: &Mesh, e: &Expression) -> f64 {
    diameter(&mesh.node_positions(e))
}

/// The falloff of the region `selected` from expression `base`, of diameter `big_d`
/// ([`diameter_of`]), toward `target` (§3, §4).
pub fn falloff(
    mesh: &Mesh,
    selected: &[bool],
    base: &Expression,
    big_d: f64,
    target: &Expression,
    params: &Params,
) -> Falloff {
    let n = mesh.n_nodes();
    let p_in = mesh.node_positions(base);
    let p_t = mesh.node_positions(target);
    let sigma = mesh.sigma();
    let moved: Vec<f64> = (0..n).map(|v| dist(p_in[v], p_t[v])).collect();

    let border: Vec<usize> =
        (0..n).filter(|&v| selected[v] && mesh.neighbours[v].iter().any(|&u| !selected[u])).collect();
    let ring_counts: Vec<u32> = border
        .iter()
        .map(|&b| {
            let nr = match params.rings {
                Rings::Paper => sigma * (1 + (100.0 * moved[b] / big_d).floor() as u32),
                Rings::Fixed(k) => k,
            };
            nr.min(64)
        })
        .collect();

    let total: f64 = params.curve.iter().map(|c| c.1).sum();
    let curve = |k: u32, nr: u32| {
        let t = (nr + 1 - k) as f64 / (nr + 1) as f64;
        params.curve.iter().map(|&(s, c)| c / total * s.of(t)).sum::<f64>()
    };

    // Every border node's rings, and the best claim on each node outside S.
    let rings: Vec<Vec<Vec<usize>>> =
        border.iter().zip(&ring_counts).map(|(&b, &nr)| rings_of(mesh, selected, b, nr)).collect();
    let mut best: Vec<Option<Claim>> = vec![None; n];
    for (i, rs) in rings.iter().enumerate() {
        for (k, ring) in rs.iter().enumerate().skip(1) {
            let claim = Claim { k: k as u32, nr: ring_counts[i], border: border[i] };
            for &v in ring {
                if best[v].is_none_or(|c| claim.beats(&c)) {
                    best[v] = Some(claim);
                }
            }
        }
    }
    let mut weights: Vec<f64> =
        (0..n).map(|v| if selected[v] { 1.0 } else { best[v].map_or(0.0, |c| curve(c.k, c.nr)) }).collect();
    let energy_of = |w: &[f64]| (0..n).filter(|&v| !selected[v]).map(|v| w[v] * moved[v]).sum::<f64>();
    let energy_unrefined = energy_of(&weights);
    let unrefined = weights.clone();

    // Eq. 9, level by level from the weights the level starts with.
    let mut lowered = vec![false; n];
    let mut margin = vec![None; n];
    if params.refine != Refine::None {
        let levels = ring_counts.iter().copied().max().unwrap_or(0);
        for level in 1..=levels {
            let snapshot = weights.clone();
            for (i, rs) in rings.iter().enumerate() {
                let owned: Vec<usize> = rs
                    .get(level as usize)
                    .into_iter()
                    .flatten()
                    .copied()
                    .filter(|&v| best[v].is_some_and(|c| c.border == border[i] && c.k == level))
                    .collect();
                if owned.is_empty() {
                    continue;
                }
                let inner = &rs[level as usize - 1];
                let v1: Vec<[f64; 3]> = inner.iter().map(|&u| p_in[u]).collect();
                let v2: Vec<[f64; 3]> = inner
                    .iter()
                    .map(|&u| match params.refine {
                        Refine::HausdorffTarget => p_t[u],
                        _ if level == 1 => p_t[u],
                        _ => std::array::from_fn(|c| p_in[u][c] + snapshot[u] * (p_t[u][c] - p_in[u][c])),
                    })
                    .collect();
                let hd = hausdorff(&v1, &v2).max(hausdorff(&v2, &v1));
                for v in owned {
                    margin[v] = Some(snapshot[v] * moved[v] - hd);
                    if moved[v] > 0.0 && snapshot[v] * moved[v] > hd {
                        let w = hd / moved[v];
                        if w < weights[v] {
                            weights[v] = w;
                            lowered[v] = true;
                        }
                    }
                }
            }
        }
    }

    let seam = seam(mesh, &weights, &p_in, &p_t);
    Falloff {
        seam,
        affected: (0..n).filter(|&v| !selected[v] && weights[v] > 0.0).count(),
        lowered: lowered.iter().filter(|&&l| l).count(),
        energy: energy_of(&weights),
        energy_unrefined,
        selected: selected.iter().filter(|&&s| s).count(),
        border: border.len(),
        ring_counts,
        diameter: big_d,
        weights,
        unrefined,
        moved,
        margin,
    }
}

/// §10's seam: the 99th percentile (linear between ranks, at 0.99·(n − 1)), over the
/// nodes where it is positive, of max(0, ‖L(w·δ)_i‖ − ‖(Lδ)_i‖) / max_j ‖δ_j‖, with L the
/// umbrella Laplacian u_i − mean of u over i's neighbours.
fn seam(mesh: &Mesh, w: &[f64], p_in: &[[f64; 3]], p_t: &[[f64; 3]]) -> f64 {
    let n = mesh.n_nodes();
    let delta: Vec<[f64; 3]> = (0..n).map(|v| std::array::from_fn(|c| p_t[v][c] - p_in[v][c])).collect();
    let scaled: Vec<[f64; 3]> = (0..n).map(|v| delta[v].map(|x| w[v] * x)).collect();
    let laplacian = |u: &[[f64; 3]], i: usize| -> f64 {
        let nb = &mesh.neighbours[i];
        let l: [f64; 3] = std::array::from_fn(|c| u[i][c] - nb.iter().map(|&j| u[j][c]).sum::<f64>() / nb.len() as f64);
        dist(l, [0.0; 3])
    };
    let largest = delta.iter().map(|&d| dist(d, [0.0; 3])).fold(0.0, f64::max);
    let mut added: Vec<f64> = (0..n)
        .filter(|&i| !mesh.neighbours[i].is_empty())
        .map(|i| (laplacian(&scaled, i) - laplacian(&delta, i)).max(0.0) / largest)
        .filter(|&x| x > 0.0)
        .collect();
    if added.is_empty() {
        return 0.0;
    }
    added.sort_by(f64::total_cmp);
    let at = 0.99 * (added.len() - 1) as f64;
    let (lo, frac) = (at.floor() as usize, at.fract());
    added[lo] + frac * (added[(lo + 1).min(added.len() - 1)] - added[lo])
}

/// The composite of §5 under `overlap: normalize` with `blend: replace`, as deltas from
/// the base mesh per vertex: δ_E0 + Σ_r s_r · w̃_r · (δ_Er − δ_E0). Each region is
/// (expression, strength, weight per vertex per primitive).
pub fn composite(mesh: &Mesh, base: &Expression, regions: &[(&Expression, f64, &[Vec<f64>])]) -> Vec<Vec<[f64; 3]>> {
    let base_deltas = mesh.vertex_deltas(base);
    let targets: Vec<Vec<Vec<[f64; 3]>>> = regions.iter().map(|(e, ..)| mesh.vertex_deltas(e)).collect();
    let mut out = base_deltas.clone();
    for (p, prim_out) in out.iter_mut().enumerate() {
        for (v, d) in prim_out.iter_mut().enumerate() {
            let sum: f64 = regions.iter().map(|r| r.2[p][v]).sum();
            for (r, (_, strength, weights)) in regions.iter().enumerate() {
                let w = if sum > 1.0 { weights[p][v] / sum } else { weights[p][v] };
                for c in 0..3 {
                    d[c] += strength * w * (targets[r][p][v][c] - base_deltas[p][v][c]);
                }
            }
        }
    }
    out
}
