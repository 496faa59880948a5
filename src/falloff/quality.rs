//! How good a region's falloff is, in three numbers that `check` reports
//! (docs/method.md §10): the **seam** it leaves, the **affected energy** E_T it spends
//! (eq. 2) and how far it **reaches**.
//!
//! For a region with selection S, weights w and displacement δ = p_t − p_in per node:
//!
//! * **seam** = the 99th percentile, over the nodes where it is positive, of
//!   max(0, ‖L(w·δ)_i‖ − ‖(Lδ)_i‖) / max_j ‖δ_j‖, with L the uniform umbrella Laplacian
//!   (L u)_i = u_i − (mean of u over i's neighbours). It is the curvature the weights add
//!   to the displacement field beyond what the target itself has there — what shows as a
//!   crease or a bump along the falloff — relative to how far the region moves. Unitless.
//!   Nodes without neighbours have no Laplacian and count as 0.
//! * **E_T** = Σ over nodes outside S of w_i·‖δ_i‖ ([`total_energy`]), in model units.
//! * **reach** = the largest surface distance ([`super::geodesic`]) from S to a node
//!   with w ≥ 0.5, and to a node with w > 0, in model units.
//!
//! The percentile interpolates linearly between the two nearest ranks (position
//! 0.99·(n − 1) of the sorted values, the common default of numpy and spreadsheets); the
//! reference figures quoted in docs/method.md §10 were taken that way. Sums are in f64 in node order, so the numbers are reproducible;
//! nothing here runs in parallel. Degenerate input: an empty or all-zero displacement, an
//! empty selection or an empty graph give 0 for every number; NaN displacements are left
//! out of the seam, and edges of NaN length out of the reach.
//! Slices must have one entry per graph node (shorter ones panic on indexing, which
//! [`region_quality`] rules out by checking).

use glam::{DVec3, Vec3};
use serde::Serialize;

use super::energy::total_energy;
use super::geodesic::surface_distances;
use crate::mesh::NodeGraph;

/// The seam, energy and reach of one region's weights (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Quality {
    /// 99th percentile of the curvature the weights add, relative to max‖δ‖; unitless.
    pub seam: f32,
    /// E_T (eq. 2), in model units.
    pub energy: f32,
    /// Surface distance from S to the farthest node with w ≥ 0.5, in model units.
    pub reach_half: f32,
    /// Surface distance from S to the farthest node with w > 0, in model units.
    pub reach_any: f32,
    /// Nodes outside S with w > 0.
    pub touched: usize,
}

/// (L u)_i = u_i − mean of u over i's neighbours, in f64; 0 for a node without
/// neighbours. `u` gives the value of a node.
fn umbrella(graph: &NodeGraph, i: u32, u: impl Fn(usize) -> DVec3) -> DVec3 {
    let nbrs = graph.neighbors(i);
    if nbrs.is_empty() {
        return DVec3::ZERO;
    }
    let sum = nbrs.iter().fold(DVec3::ZERO, |acc, &j| acc + u(j as usize));
    u(i as usize) - sum / nbrs.len() as f64
}

/// The seam measure of the module documentation, from the displacement δ per node and
/// the weights. 0 when nothing moves or no node adds curvature.
pub fn seam(graph: &NodeGraph, delta: &[Vec3], weights: &[f32]) -> f32 {
    let max_delta = delta.iter().map(|d| f64::from(d.length())).filter(|d| d.is_finite()).fold(0.0f64, f64::max);
    if max_delta <= 0.0 {
        return 0.0;
    }
    let mut excess: Vec<f64> = Vec::new();
    for i in 0..graph.n_nodes() as u32 {
        // Where every weight around i is 1 (or 0) the two Laplacians are equal (or the
        // first is 0): skipping them saves the work and cannot lose a positive value.
        let w_i = weights[i as usize];
        if graph.neighbors(i).iter().all(|&j| weights[j as usize] == w_i) && (w_i == 1.0 || w_i == 0.0) {
            continue;
        }
        let weighted = umbrella(graph, i, |j| f64::from(weights[j]) * delta[j].as_dvec3()).length();
        let plain = umbrella(graph, i, |j| delta[j].as_dvec3()).length();
        let e = (weighted - plain) / max_delta;
        if e > 0.0 && e.is_finite() {
            excess.push(e);
        }
    }
    percentile(&mut excess, 0.99) as f32
}

/// The p-quantile of `values` by linear interpolation between the two nearest ranks:
/// the value at position p·(n − 1) of the sorted values, 0-based. 0 for no values. Sorts
/// `values`.
fn percentile(values: &mut [f64], p: f64) -> f64 {
    let Some(last) = values.len().checked_sub(1) else { return 0.0 };
    values.sort_unstable_by(f64::total_cmp);
    let position = (p.clamp(0.0, 1.0) * last as f64).max(0.0);
    let below = (position.floor() as usize).min(last);
    let above = (below + 1).min(last);
    let t = position - below as f64;
    values[below] * (1.0 - t) + values[above] * t
}

/// The farthest surface distance from the selection to a node with weight ≥ 0.5 and to a
/// node with weight > 0 (both outside S), measured along edges in `positions`. 0 when no
/// such node exists or the selection is empty; a node that no path from S reaches is
/// left out.
pub fn reach(graph: &NodeGraph, positions: &[Vec3], selected: &[bool], weights: &[f32]) -> (f32, f32) {
    let sources: Vec<(u32, u32)> =
        (0..graph.n_nodes() as u32).filter(|&v| selected[v as usize]).map(|v| (v, 0)).collect();
    if sources.is_empty() {
        return (0.0, 0.0);
    }
    let d = surface_distances(graph, positions, &sources, &vec![false; graph.n_nodes()], f64::INFINITY);
    let (mut half, mut any) = (0.0f64, 0.0f64);
    for ((&w, &dist), &s) in weights.iter().zip(&d.dist).zip(selected) {
        if s || !dist.is_finite() {
            continue;
        }
        if w > 0.0 {
            any = any.max(dist);
        }
        if w >= 0.5 {
            half = half.max(dist);
        }
    }
    (half as f32, any as f32)
}

/// Every number of [`Quality`] for one region: `p_in` and `p_t` are the input and target
/// positions per node (δ = p_t − p_in; reach is measured in `p_in`), `selected` the
/// selection and `weights` the falloff. All-zero numbers when a slice's length differs
/// from the graph's node count.
pub fn region_quality(graph: &NodeGraph, p_in: &[Vec3], p_t: &[Vec3], selected: &[bool], weights: &[f32]) -> Quality {
    let n = graph.n_nodes();
    if [p_in.len(), p_t.len(), selected.len(), weights.len()].iter().any(|&len| len != n) {
        return Quality::default();
    }
    let delta: Vec<Vec3> = p_in.iter().zip(p_t).map(|(a, b)| *b - *a).collect();
    let (reach_half, reach_any) = reach(graph, p_in, selected, weights);
    Quality {
        seam: seam(graph, &delta, weights),
        energy: total_energy(weights, p_in, p_t, selected),
        reach_half,
        reach_any,
        touched: weights.iter().zip(selected).filter(|(&w, &s)| !s && w > 0.0).count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falloff::testing::{along_x, path, v};

    #[test]
    fn percentile_interpolates_between_ranks() {
        // (values, p, want): position p·(n − 1) of the sorted values.
        for (mut values, p, want) in [
            (vec![], 0.99, 0.0),
            (vec![3.0], 0.99, 3.0),
            // 1..=101: position 0.99·100 = 99 → the 100th value, 100.
            ((1..=101).map(f64::from).collect::<Vec<_>>(), 0.99, 100.0),
            // 0, 10 at 0.25 → 2.5; unsorted input is sorted first.
            (vec![10.0, 0.0], 0.25, 2.5),
            (vec![4.0, 1.0, 2.0], 1.0, 4.0),
            (vec![4.0, 1.0, 2.0], 0.0, 1.0),
        ] {
            assert_eq!(percentile(&mut values, p), want);
        }
    }

    #[test]
    fn seam_on_a_path() {
        // Path 0..4, δ = (0, 1, 0) everywhere, so Lδ = 0 at the inner nodes and at the ends
        // (each end's one neighbour has the same δ). Weights 1, 1, 0.5, 0, 0:
        //   node 1: w·δ = 1 − mean(1, 0.5) = 0.25 → excess 0.25
        //   node 2: 0.5 − mean(1, 0) = 0 → 0
        //   node 3: 0 − mean(0.5, 0) = −0.25 → 0.25
        //   node 4: 0 − 0 = 0.
        // max‖δ‖ = 1; two values 0.25, so p99 = 0.25.
        let g = path(5);
        let delta = [v(0.0, 1.0, 0.0); 5];
        assert_eq!(seam(&g, &delta, &[1.0, 1.0, 0.5, 0.0, 0.0]), 0.25);
        // The hard mask 1, 1, 0, 0, 0: node 1 → 1 − 0.5 = 0.5, node 2 → 0 − 0.5 → 0.5.
        assert_eq!(seam(&g, &delta, &[1.0, 1.0, 0.0, 0.0, 0.0]), 0.5);
        // Full weight everywhere adds nothing; nothing moving gives 0.
        assert_eq!(seam(&g, &delta, &[1.0; 5]), 0.0);
        assert_eq!(seam(&g, &[Vec3::ZERO; 5], &[1.0, 1.0, 0.5, 0.0, 0.0]), 0.0);
        // Scaling δ leaves the measure unchanged (it is relative to max‖δ‖).
        assert_eq!(seam(&g, &[v(0.0, 4.0, 0.0); 5], &[1.0, 1.0, 0.5, 0.0, 0.0]), 0.25);
    }

    #[test]
    fn reach_and_energy() {
        // Path 0..5 at unit spacing, S = {0}, weights 1, 0.8, 0.5, 0.2, 0, 0.
        let g = path(6);
        let p_in = along_x(6);
        let p_t: Vec<Vec3> = p_in.iter().map(|p| *p + v(0.0, 2.0, 0.0)).collect();
        let sel = [true, false, false, false, false, false];
        let w = [1.0, 0.8, 0.5, 0.2, 0.0, 0.0];
        let q = region_quality(&g, &p_in, &p_t, &sel, &w);
        assert_eq!((q.reach_half, q.reach_any), (2.0, 3.0));
        // E_T = 2·(0.8 + 0.5 + 0.2) = 3.
        assert!((q.energy - 3.0).abs() < 1e-6, "{}", q.energy);
        assert_eq!(q.touched, 3);
        // Degenerate: empty selection, wrong lengths, empty graph.
        assert_eq!(reach(&g, &p_in, &[false; 6], &w), (0.0, 0.0));
        assert_eq!(region_quality(&g, &p_in, &p_t, &sel, &w[..3]), Quality::default());
        assert_eq!(region_quality(&NodeGraph::default(), &[], &[], &[], &[]), Quality::default());
    }

    #[test]
    fn nan_does_not_panic() {
        let g = path(4);
        let mut p_in = along_x(4);
        p_in[2] = Vec3::NAN;
        let p_t = along_x(4);
        let q = region_quality(&g, &p_in, &p_t, &[true, false, false, false], &[1.0, 0.5, 0.5, 0.5]);
        assert!(q.seam.is_finite());
        assert_eq!(q.reach_any, 1.0, "nodes past the NaN are cut off");
    }
}
