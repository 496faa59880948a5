//! The `smooth` refinement (docs/method.md §10): the paper's falloff, made smooth by an
//! energy minimisation on the support the paper chose, instead of lowered greedily by
//! eq. 9.
//!
//! Let ŵ be the weights of the rings and curves (paper §3, before any refinement), S the
//! selection and Ω = {ŵ > 0} ∪ S. [`smooth_weights`] minimises
//!
//! ```text
//! E(w) = Σ_i (w_i − ŵ_i)² + γ · Σ_i ((L w)_i)²        (both sums over every node)
//! ```
//!
//! with w = 1 on S and w = 0 off Ω, where L is the uniform umbrella Laplacian,
//! (L w)_i = w_i − (mean of w over i's neighbours), and 0 for a node without neighbours.
//! The first term keeps the paper's shape (how far the falloff reaches, and where it is
//! wide); the second penalises curvature of the weight field, which is what a seam is.
//! On the free nodes F = Ω ∖ S, setting the gradient to 0 gives one symmetric positive
//! definite system
//!
//! ```text
//! (I + γ LᵀL)_FF · w_F = ŵ_F − γ (LᵀL 1_S)_F
//! ```
//!
//! solved matrix-free by conjugate gradients with a Jacobi (diagonal) preconditioner:
//! each iteration is one pass over F's adjacency for L and one for Lᵀ. The eigenvalues of
//! the preconditioned matrix lie in a narrow band (about 1 to 30 for γ = 3 on a triangle
//! mesh), so some 20 iterations reach the tolerance. The solution is clamped to [0, 1]:
//! a curvature penalty can overshoot (its minimisers are not bounded by their boundary
//! values), and weights outside [0, 1] would push past the target or away from it.
//!
//! Determinism: the free nodes are numbered in node order, every pass and every dot
//! product runs sequentially in that order in f64, the tolerance ([`TOLERANCE`]) and the
//! iteration cap ([`MAX_ITERATIONS`]) are fixed, and nothing runs in parallel, so the
//! weights are the same bits at any thread count. Degenerate input: an empty F (no
//! rings, or everything selected) returns ŵ with 1 on S; γ = 0, a negative or a
//! non-finite γ, or a non-finite ŵ leaves ŵ as it is (ŵ is never NaN from the rings);
//! isolated nodes have no Laplacian, so only the first term holds them, at ŵ.

use crate::mesh::NodeGraph;

/// The curvature weight γ when a recipe sets none.
pub const DEFAULT_GAMMA: f32 = 3.0;

/// The solve stops when ‖r‖ ≤ TOLERANCE · ‖b‖ (r the residual, b the right-hand side,
/// Euclidean norms over F). 10⁻⁶ puts the error in w far below the f32 weights'
/// resolution that matters (a weight of 1/255 is one step of an 8-bit mask).
pub const TOLERANCE: f64 = 1e-6;

/// The solve stops after this many iterations whatever the residual; with the condition
/// numbers γ ≤ 10 gives on meshes, the tolerance is reached far sooner.
pub const MAX_ITERATIONS: u32 = 500;

/// What [`smooth_weights`] returns: the weights and how the solve went.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    /// One weight per node, in [0, 1]: 1 on S, 0 off Ω.
    pub weights: Vec<f32>,
    /// Free nodes (|F|).
    pub n_free: usize,
    /// Conjugate-gradient iterations run.
    pub iterations: u32,
    /// ‖r‖ / ‖b‖ at the end (0 when b = 0 or F is empty).
    pub relative_residual: f64,
}

/// The `smooth` refinement of `w_hat` (the rings' weights before refinement) on `graph`
/// with selection `selected` and curvature weight `gamma`; see the module documentation.
///
/// # Panics
/// When `selected` or `w_hat` does not have one entry per graph node.
pub fn smooth_weights(graph: &NodeGraph, selected: &[bool], w_hat: &[f32], gamma: f32) -> Smoothed {
    let n = graph.n_nodes();
    assert!(
        selected.len() == n && w_hat.len() == n,
        "smooth_weights: {n} graph nodes but {} selection flags and {} weights",
        selected.len(),
        w_hat.len()
    );
    let mut weights: Vec<f32> = w_hat.iter().zip(selected).map(|(&w, &s)| if s { 1.0 } else { w }).collect();
    let free = |v: usize| !selected[v] && w_hat[v] > 0.0;
    let n_free = (0..n).filter(|&v| free(v)).count();
    let keep = |weights| Smoothed { weights, n_free, iterations: 0, relative_residual: 0.0 };
    if n_free == 0 || !(gamma.is_finite() && gamma > 0.0) || w_hat.iter().any(|w| !w.is_finite()) {
        return keep(weights);
    }
    let system = System::new(graph, &free, f64::from(gamma));
    let w_hat_f: Vec<f64> = system.nodes[..n_free].iter().map(|&v| f64::from(w_hat[v as usize])).collect();
    let b = system.rhs(graph, selected, &w_hat_f);
    let (x, iterations, relative_residual) = system.solve(&b, &w_hat_f);
    for (&v, &x) in system.nodes.iter().zip(&x) {
        // The solve of finite input is finite; should it not be, ŵ stands.
        if x.is_finite() {
            weights[v as usize] = x.clamp(0.0, 1.0) as f32;
        }
    }
    Smoothed { weights, n_free, iterations, relative_residual }
}

/// The system (I + γ LᵀL)_FF in local numbering: the free nodes F first (0..n_free, in
/// node order), then the halo H ∖ F of their neighbours outside F (in node order), which
/// L reaches from F. For a free node the neighbour list is complete; for a halo node it
/// holds only its free neighbours, the only ones with a non-zero value in L's argument.
struct System {
    /// Global node id of each local index.
    nodes: Vec<u32>,
    n_free: usize,
    /// CSR of local neighbour indices.
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
    /// 1 / (global degree), 0 for a node without neighbours (its row of L is 0).
    inv_degree: Vec<f64>,
    gamma: f64,
    /// Inverse of the diagonal of (I + γ LᵀL)_FF: the Jacobi preconditioner.
    inv_diagonal: Vec<f64>,
}

impl System {
    fn new(graph: &NodeGraph, free: &dyn Fn(usize) -> bool, gamma: f64) -> System {
        const NONE: u32 = u32::MAX;
        let n = graph.n_nodes();
        let mut local = vec![NONE; n];
        let mut nodes: Vec<u32> = (0..n as u32).filter(|&v| free(v as usize)).collect();
        let n_free = nodes.len();
        for (i, &v) in nodes.iter().enumerate() {
            local[v as usize] = i as u32;
        }
        let mut halo: Vec<u32> = nodes
            .iter()
            .flat_map(|&v| graph.neighbors(v).iter().copied())
            .filter(|&u| local[u as usize] == NONE)
            .collect();
        halo.sort_unstable();
        halo.dedup();
        for &u in &halo {
            local[u as usize] = nodes.len() as u32;
            nodes.push(u);
        }
        let mut offsets = Vec::with_capacity(nodes.len() + 1);
        let mut neighbors = Vec::new();
        offsets.push(0u32);
        for (i, &v) in nodes.iter().enumerate() {
            let is_free = i < n_free;
            neighbors.extend(
                graph
                    .neighbors(v)
                    .iter()
                    .map(|&u| local[u as usize])
                    .filter(|&l| l != NONE && (is_free || (l as usize) < n_free)),
            );
            offsets.push(neighbors.len() as u32);
        }
        let degree = |v: u32| graph.neighbors(v).len();
        let inv_degree: Vec<f64> =
            nodes.iter().map(|&v| if degree(v) > 0 { 1.0 / degree(v) as f64 } else { 0.0 }).collect();
        let mut system = System { nodes, n_free, offsets, neighbors, inv_degree, gamma, inv_diagonal: Vec::new() };
        // diag_j = 1 + γ (L_jj² + Σ_{i ∈ N(j)} L_ij²) = 1 + γ ([deg_j > 0] + Σ 1/deg_i²).
        system.inv_diagonal = (0..n_free)
            .map(|j| {
                let sum: f64 = system.neighbors_of(j).iter().map(|&i| system.inv_degree[i as usize].powi(2)).sum();
                1.0 / (1.0 + gamma * (f64::from(u8::from(system.has_row(j))) + sum))
            })
            .collect();
        system
    }

    /// Whether local node `i` has neighbours, so that L_ii = 1 (else its row of L is 0).
    fn has_row(&self, i: usize) -> bool {
        self.inv_degree[i] > 0.0
    }

    fn neighbors_of(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// z = Lᵀ y on F, from y = L x on F ∪ halo; x is given on F (0 elsewhere).
    fn laplacian_squared(&self, x: &[f64], y: &mut [f64], z: &mut [f64]) {
        for (i, y_i) in y.iter_mut().enumerate() {
            let x_i = if i < self.n_free { x[i] } else { 0.0 };
            let sum: f64 =
                self.neighbors_of(i).iter().filter(|&&j| (j as usize) < self.n_free).map(|&j| x[j as usize]).sum();
            *y_i = if self.has_row(i) { x_i - self.inv_degree[i] * sum } else { 0.0 };
        }
        self.transpose(y, z);
    }

    /// z_j = (Lᵀ y)_j = [deg_j > 0]·y_j − Σ_{i ∈ N(j)} y_i / deg_i, for j in F.
    fn transpose(&self, y: &[f64], z: &mut [f64]) {
        for (j, z_j) in z.iter_mut().enumerate() {
            let sum: f64 = self.neighbors_of(j).iter().map(|&i| y[i as usize] * self.inv_degree[i as usize]).sum();
            *z_j = if self.has_row(j) { y[j] } else { 0.0 } - sum;
        }
    }

    /// out = (I + γ LᵀL)_FF x.
    fn apply(&self, x: &[f64], y: &mut [f64], out: &mut [f64]) {
        self.laplacian_squared(x, y, out);
        for (o, &x) in out.iter_mut().zip(x) {
            *o = x + self.gamma * *o;
        }
    }

    /// b = ŵ_F − γ (LᵀL 1_S)_F. (L 1_S)_i on the halo needs every selected neighbour of
    /// i, not only the free ones the local lists keep, so it is taken from the graph.
    fn rhs(&self, graph: &NodeGraph, selected: &[bool], w_hat_f: &[f64]) -> Vec<f64> {
        let y: Vec<f64> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                if !self.has_row(i) {
                    return 0.0;
                }
                let n_sel = graph.neighbors(v).iter().filter(|&&u| selected[u as usize]).count();
                f64::from(u8::from(selected[v as usize])) - self.inv_degree[i] * n_sel as f64
            })
            .collect();
        let mut z = vec![0.0; self.n_free];
        self.transpose(&y, &mut z);
        w_hat_f.iter().zip(&z).map(|(&w, &z)| w - self.gamma * z).collect()
    }

    /// Preconditioned conjugate gradients from `x0`: (x, iterations, ‖r‖/‖b‖).
    fn solve(&self, b: &[f64], x0: &[f64]) -> (Vec<f64>, u32, f64) {
        let n_free = self.n_free;
        let mut y = vec![0.0; self.nodes.len()];
        let mut x = x0.to_vec();
        let mut ap = vec![0.0; n_free];
        self.apply(&x, &mut y, &mut ap);
        let mut r: Vec<f64> = b.iter().zip(&ap).map(|(b, a)| b - a).collect();
        let b_norm = dot(b, b).sqrt();
        if b_norm == 0.0 {
            // b = 0 makes w_F = 0 the solution (the matrix is positive definite).
            return (vec![0.0; n_free], 0, 0.0);
        }
        let mut z: Vec<f64> = r.iter().zip(&self.inv_diagonal).map(|(r, d)| r * d).collect();
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut iterations = 0;
        while iterations < MAX_ITERATIONS && dot(&r, &r).sqrt() > TOLERANCE * b_norm {
            self.apply(&p, &mut y, &mut ap);
            let pap = dot(&p, &ap);
            if pap.is_nan() || pap <= 0.0 {
                // Only rounding can make a positive definite form vanish; stop there.
                break;
            }
            let alpha = rz / pap;
            for i in 0..n_free {
                x[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
            }
            for i in 0..n_free {
                z[i] = r[i] * self.inv_diagonal[i];
            }
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..n_free {
                p[i] = z[i] + beta * p[i];
            }
            iterations += 1;
        }
        let relative = dot(&r, &r).sqrt() / b_norm;
        (x, iterations, relative)
    }
}

/// Σ a_i b_i in f64, in index order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |s, (a, b)| s + a * b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falloff::testing::{grid, path};
    use proptest::prelude::*;

    fn close(a: f32, b: f64) -> bool {
        (f64::from(a) - b).abs() <= 1e-6
    }

    #[test]
    fn normal_equations_on_a_path() {
        // Path 0-1-2-3, S = {0}, ŵ = (1, 2/3, 1/3, 0), γ = 1: F = {1, 2}, node 3 is off Ω.
        // Degrees 1, 2, 2, 1. With x = w1, y = w2, w0 = 1, w3 = 0:
        //   E = (x − 2/3)² + (y − 1/3)² + (1 − x)² + (x − (1 + y)/2)² + (y − x/2)² + y²
        //   ∂E/∂x = 0:  (13/4)·x − y = 2/3 + 3/2 = 13/6
        //   ∂E/∂y = 0:  −x + (13/4)·y = 1/3 − 1/4 = 1/12
        // so x = 38/51 and y = 13/51 (check: −38/51 + 169/204 = 17/204 = 1/12).
        let g = path(4);
        let sel = [true, false, false, false];
        let s = smooth_weights(&g, &sel, &[1.0, 2.0 / 3.0, 1.0 / 3.0, 0.0], 1.0);
        assert_eq!(s.n_free, 2);
        assert_eq!(s.weights[0], 1.0);
        assert!(close(s.weights[1], 38.0 / 51.0), "{:?}", s.weights);
        assert!(close(s.weights[2], 13.0 / 51.0), "{:?}", s.weights);
        assert_eq!(s.weights[3], 0.0);
        assert!(s.iterations <= 2, "CG on 2 unknowns: {} iterations", s.iterations);
        assert!(s.relative_residual <= TOLERANCE);
    }

    #[test]
    fn normal_equations_with_the_rhs_from_two_sides() {
        // Path 0-1-2, S = {0, 2}, ŵ1 = 1/2, γ = 2: one unknown x = w1, degrees 1, 2, 1.
        //   E = (x − 1/2)² + 2·[(1 − x)² + (x − 1)² + (1 − x)²]
        //   ∂E/∂x = 0:  (x − 1/2) − 6·(1 − x) = 0  →  7x = 13/2  →  x = 13/14.
        let g = path(3);
        let s = smooth_weights(&g, &[true, false, true], &[1.0, 0.5, 1.0], 2.0);
        assert!(close(s.weights[1], 13.0 / 14.0), "{:?}", s.weights);
    }

    #[test]
    fn degenerate_input_keeps_the_rings_weights() {
        let g = path(4);
        let sel = [true, false, false, false];
        let w_hat = [0.7, 0.5, 0.25, 0.0];
        // (γ, why)
        for gamma in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let s = smooth_weights(&g, &sel, &w_hat, gamma);
            assert_eq!(s.weights, [1.0, 0.5, 0.25, 0.0], "γ = {gamma}");
            assert_eq!(s.iterations, 0);
        }
        // No free node; an empty graph; an isolated free node stays at ŵ.
        assert_eq!(smooth_weights(&g, &sel, &[1.0, 0.0, 0.0, 0.0], 3.0).weights, [1.0, 0.0, 0.0, 0.0]);
        assert!(smooth_weights(&NodeGraph::default(), &[], &[], 3.0).weights.is_empty());
        let lone = NodeGraph::from_edges(3, [(0, 1)]);
        let s = smooth_weights(&lone, &[true, false, false], &[1.0, 0.5, 0.4], 3.0);
        assert!(close(s.weights[2], 0.4), "{:?}", s.weights);
        // ŵ with a NaN (the rings never give one) is left as it is.
        let s = smooth_weights(&g, &sel, &[1.0, f32::NAN, 0.5, 0.0], 3.0);
        assert!(s.weights[1].is_nan() && s.weights[2] == 0.5);
    }

    /// The unclamped minimiser on F, for tests.
    fn unclamped(g: &NodeGraph, sel: &[bool], w_hat: &[f32], gamma: f32) -> Vec<f64> {
        let free = |v: usize| !sel[v] && w_hat[v] > 0.0;
        let system = System::new(g, &free, f64::from(gamma));
        let w_hat_f: Vec<f64> = system.nodes[..system.n_free].iter().map(|&v| f64::from(w_hat[v as usize])).collect();
        let b = system.rhs(g, sel, &w_hat_f);
        system.solve(&b, &w_hat_f).0
    }

    #[test]
    fn clamped_where_the_curvature_penalty_overshoots() {
        // A plateau of ŵ = 1 that drops to 0.01: the curvature term bends the field into
        // the drop, so the minimiser rises above 1 before it (and dips below 0 after it).
        let g = path(9);
        let sel = [true, false, false, false, false, false, false, false, false];
        let w_hat = [1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01, 0.01, 0.0];
        let raw = unclamped(&g, &sel, &w_hat, 10.0);
        assert!(raw.iter().any(|x| !(0.0..=1.0).contains(x)), "no overshoot to clamp: {raw:?}");
        let s = smooth_weights(&g, &sel, &w_hat, 10.0);
        assert!(s.weights.iter().all(|w| (0.0..=1.0).contains(w)), "{:?}", s.weights);
    }

    fn case() -> impl Strategy<Value = (u32, u32, Vec<bool>, Vec<f32>, f32)> {
        (2u32..12, 2u32..12).prop_flat_map(|(w, h)| {
            let n = (w * h) as usize;
            (
                Just(w),
                Just(h),
                proptest::collection::vec(proptest::bool::weighted(0.25), n),
                proptest::collection::vec(prop_oneof![Just(0.0f32), 0.0f32..=1.0], n),
                prop_oneof![Just(0.0f32), 0.01f32..20.0],
            )
        })
    }

    proptest! {
        #[test]
        fn weights_stay_in_range_and_respect_s_and_omega((w, h, sel, w_hat, gamma) in case()) {
            let g = grid(w, h);
            let s = smooth_weights(&g, &sel, &w_hat, gamma);
            for (v, &x) in s.weights.iter().enumerate() {
                prop_assert!((0.0..=1.0).contains(&x), "node {}: {}", v, x);
                if sel[v] {
                    prop_assert_eq!(x, 1.0);
                } else if w_hat[v] == 0.0 {
                    prop_assert_eq!(x, 0.0, "node {} is off Ω", v);
                }
            }
            prop_assert!(s.iterations < MAX_ITERATIONS);
        }

        #[test]
        fn same_bits_at_one_and_two_threads((w, h, sel, w_hat, gamma) in case()) {
            let g = grid(w, h);
            let run_on = |threads| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map(|pool| pool.install(|| smooth_weights(&g, &sel, &w_hat, gamma)))
            };
            let (one, two) = (run_on(1), run_on(2));
            prop_assert!(one.is_ok() && two.is_ok(), "thread pools");
            if let (Ok(one), Ok(two)) = (one, two) {
                let bits = |s: &Smoothed| s.weights.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&one), bits(&two));
            }
        }
    }
}
