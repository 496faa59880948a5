//! The welded node graph: compressed adjacency (CSR) of the nodes of one mesh.
//!
//! Edges come from triangles; duplicates and self-loops (degenerate triangles whose
//! corners weld into one node) are dropped, and each node's neighbours are sorted, so
//! every traversal over the graph visits nodes in one fixed order.

use rayon::prelude::*;

/// Nodes whose neighbour lists one task sorts.
const SORT_RUN: usize = 4096;

/// Undirected adjacency of welded nodes, stored as offsets into one neighbour array.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeGraph {
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
}

impl NodeGraph {
    /// Builds the graph of `n_nodes` nodes from undirected edges. Edges may repeat and
    /// come in any order; self-loops are ignored. Nodes out of range are a caller bug
    /// and are skipped rather than trusted. The edges are walked twice (to count, then
    /// to fill), so a mesh's edges need not be collected first.
    pub fn from_edges<I>(n_nodes: usize, edges: I) -> Self
    where
        I: IntoIterator<Item = (u32, u32)>,
        I::IntoIter: Clone,
    {
        let pairs = edges.into_iter().filter(move |&(a, b)| a != b && (a as usize) < n_nodes && (b as usize) < n_nodes);
        // Bucket both directions of every edge by node (a counting sort, linear in the
        // edges), then sort and deduplicate each node's short list: the same CSR as
        // sorting all pairs, without the global sort.
        let mut start = vec![0u32; n_nodes + 1];
        for (a, b) in pairs.clone() {
            start[a as usize + 1] += 1;
            start[b as usize + 1] += 1;
        }
        for i in 0..n_nodes {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut buckets = vec![0u32; start[n_nodes] as usize];
        for (a, b) in pairs {
            for (from, to) in [(a, b), (b, a)] {
                let slot = &mut fill[from as usize];
                buckets[*slot as usize] = to;
                *slot += 1;
            }
        }
        // Each node's list sorted in place, in parallel over runs of nodes (the lists
        // are disjoint), then deduplicated and packed to the front of the same buffer.
        let mut runs: Vec<(std::ops::Range<usize>, &mut [u32])> = Vec::new();
        let mut rest = buckets.as_mut_slice();
        for first in (0..n_nodes).step_by(SORT_RUN) {
            let nodes = first..(first + SORT_RUN).min(n_nodes);
            let (run, tail) = rest.split_at_mut((start[nodes.end] - start[first]) as usize);
            runs.push((nodes, run));
            rest = tail;
        }
        runs.par_iter_mut().for_each(|(nodes, run)| {
            let base = start[nodes.start] as usize;
            for node in nodes.clone() {
                run[start[node] as usize - base..start[node + 1] as usize - base].sort_unstable();
            }
        });
        let mut offsets = Vec::with_capacity(n_nodes + 1);
        offsets.push(0u32);
        let mut packed = 0;
        for node in 0..n_nodes {
            let mut last = None;
            for i in start[node] as usize..start[node + 1] as usize {
                let b = buckets[i];
                if last != Some(b) {
                    // packed ≤ i: the write never overtakes the read.
                    buckets[packed] = b;
                    packed += 1;
                    last = Some(b);
                }
            }
            offsets.push(packed as u32);
        }
        buckets.truncate(packed);
        let neighbors = buckets;
        NodeGraph { offsets, neighbors }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of undirected edges.
    pub fn n_edges(&self) -> usize {
        self.neighbors.len() / 2
    }

    /// The neighbours of `node`, sorted ascending.
    pub fn neighbors(&self, node: u32) -> &[u32] {
        let i = node as usize;
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_symmetric_sorted_and_deduplicated() {
        let g = NodeGraph::from_edges(4, [(2, 0), (0, 1), (1, 0), (3, 3), (0, 2), (1, 2)]);
        assert_eq!(g.n_nodes(), 4);
        assert_eq!(g.n_edges(), 3);
        assert_eq!(g.neighbors(0), &[1, 2]);
        assert_eq!(g.neighbors(1), &[0, 2]);
        assert_eq!(g.neighbors(2), &[0, 1]);
        assert_eq!(g.neighbors(3), &[] as &[u32]);
    }

    #[test]
    fn out_of_range_edges_are_skipped() {
        let g = NodeGraph::from_edges(2, [(0, 5), (0, 1)]);
        assert_eq!(g.n_edges(), 1);
    }
}
