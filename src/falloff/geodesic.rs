//! Surface distances over the node graph: shortest paths whose length is the sum of the
//! edges' lengths in the input expression (Dijkstra's algorithm), the metric of the
//! `geodesic` ring rule and of the reach that `check` reports (docs/method.md §10).
//!
//! Edge lengths are ‖p(u) − p(v)‖ in model units, summed in f64. An edge with a non-finite
//! length (a NaN or infinite position) is never taken. The search is sequential and its
//! queue is ordered by (distance bits, node id), a total order, so every distance, and
//! every tie between equal distances, comes out the same on any machine and at any thread
//! count. Distances are an upper bound of the true geodesic on the surface (paths run
//! along edges), which is what a ring count measures too.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec3;

use crate::mesh::NodeGraph;

/// Length of the edge u–v in model units, or `None` when it is not finite.
pub(crate) fn edge_length(positions: &[Vec3], u: u32, v: u32) -> Option<f64> {
    let (a, b) = (positions[u as usize], positions[v as usize]);
    let d = (a - b).as_dvec3().length();
    d.is_finite().then_some(d)
}

/// The mean edge length of the graph in model units: each undirected edge once, summed in
/// node order; edges of non-finite length are left out. 0 for a graph without edges.
pub fn mean_edge_length(graph: &NodeGraph, positions: &[Vec3]) -> f64 {
    let (mut sum, mut count) = (0.0f64, 0u64);
    for u in 0..graph.n_nodes() as u32 {
        for &v in graph.neighbors(u).iter().filter(|&&v| v > u) {
            if let Some(len) = edge_length(positions, u, v) {
                sum += len;
                count += 1;
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

/// A queue entry ordered by distance, then node id: non-negative f64s order like their
/// bits, so the pair is a total order without float comparisons.
type Entry = Reverse<(u64, u32)>;

/// One multi-source search's result per node.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Distances {
    /// Surface distance to the nearest source, `f64::INFINITY` where none was reached.
    pub(crate) dist: Vec<f64>,
    /// The smallest `label` among the sources at that distance (see [`surface_distances`]),
    /// `u32::MAX` where none was reached.
    pub(crate) label: Vec<u32>,
    /// Edges on the shortest path found (the first one in queue order), 0 on sources.
    pub(crate) hops: Vec<u32>,
}

/// Shortest surface distances from `sources` (node, label), through nodes that are not
/// `blocked`, stopping at distance `limit` (nodes farther away stay unreached).
///
/// Sources are reached at distance 0 even when blocked; a blocked node is never entered
/// from a neighbour. Where several sources are at the same distance from a node, the
/// smaller label wins: a node settled at distance d takes the smallest label among its
/// neighbours u with dist(u) + len(u, v) = d, so equal path lengths, computed in the
/// same order every time, break ties the same way every time.
pub(crate) fn surface_distances(
    graph: &NodeGraph,
    positions: &[Vec3],
    sources: &[(u32, u32)],
    blocked: &[bool],
    limit: f64,
) -> Distances {
    let n = graph.n_nodes();
    let mut dist = vec![f64::INFINITY; n];
    let mut label = vec![u32::MAX; n];
    let mut hops = vec![0u32; n];
    let mut done = vec![false; n];
    let mut queue: BinaryHeap<Entry> = BinaryHeap::new();
    for &(s, l) in sources {
        let s_ = s as usize;
        if s_ >= n {
            continue;
        }
        dist[s_] = 0.0;
        label[s_] = label[s_].min(l);
        queue.push(Reverse((0, s)));
    }
    while let Some(Reverse((bits, u))) = queue.pop() {
        let u_ = u as usize;
        if done[u_] || f64::from_bits(bits) != dist[u_] {
            continue;
        }
        done[u_] = true;
        for &v in graph.neighbors(u) {
            let v_ = v as usize;
            if done[v_] || blocked[v_] {
                continue;
            }
            let Some(len) = edge_length(positions, u, v) else { continue };
            let d = dist[u_] + len;
            if d > limit {
                continue;
            }
            if d < dist[v_] {
                dist[v_] = d;
                label[v_] = label[u_];
                hops[v_] = hops[u_] + 1;
                queue.push(Reverse((d.to_bits(), v)));
            } else if d == dist[v_] && label[u_] < label[v_] {
                label[v_] = label[u_];
                hops[v_] = hops[u_] + 1;
            }
        }
    }
    Distances { dist, label, hops }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falloff::testing::{along_x, grid, path, v};

    #[test]
    fn distances_along_a_path() {
        // 0-1-2-3-4 at x = 0, 1, 2, 3, 4 with node 2 blocked: from 0, nodes 3 and 4 are
        // cut off; from 4 (label 7), 3 is at 1.
        let g = path(5);
        let p = along_x(5);
        let blocked = [false, false, true, false, false];
        let d = surface_distances(&g, &p, &[(0, 0), (4, 7)], &blocked, f64::INFINITY);
        assert_eq!(d.dist, [0.0, 1.0, f64::INFINITY, 1.0, 0.0]);
        assert_eq!(d.label, [0, 0, u32::MAX, 7, 7]);
        assert_eq!(d.hops, [0, 1, 0, 1, 0]);
        // A limit of 0.5 reaches only the sources.
        let d = surface_distances(&g, &p, &[(0, 0)], &[false; 5], 0.5);
        assert_eq!(d.dist[1], f64::INFINITY);
        assert_eq!(mean_edge_length(&g, &p), 1.0);
        assert_eq!(mean_edge_length(&NodeGraph::default(), &[]), 0.0);
    }

    #[test]
    fn ties_go_to_the_smaller_label() {
        // 3×3 grid with diagonals (x, y)–(x+1, y+1), unit spacing. Sources (0,0) label 5
        // and (2,0) label 1: node (1,0) is 1 from both, so label 1 wins.
        let g = grid(3, 3);
        let p: Vec<Vec3> = (0..9).map(|i| v((i % 3) as f32, (i / 3) as f32, 0.0)).collect();
        let d = surface_distances(&g, &p, &[(0, 5), (2, 1)], &[false; 9], f64::INFINITY);
        assert_eq!((d.dist[1], d.label[1]), (1.0, 1));
        // (1,1) is √2 from (0,0) along the diagonal, 2 from (2,0).
        assert_eq!((d.dist[4], d.label[4]), (std::f64::consts::SQRT_2, 5));
    }

    #[test]
    fn nan_positions_cut_their_edges() {
        let g = path(3);
        let mut p = along_x(3);
        p[1] = Vec3::NAN;
        let d = surface_distances(&g, &p, &[(0, 0)], &[false; 3], f64::INFINITY);
        assert_eq!(d.dist, [0.0, f64::INFINITY, f64::INFINITY]);
        assert_eq!(mean_edge_length(&g, &p), 0.0);
    }
}
