//! The welded node graph: compressed adjacency (CSR) of the nodes of one mesh.
//!
//! Edges come from triangles; duplicates and self-loops (degenerate triangles whose
//! corners weld into one node) are dropped, and each node's neighbours are sorted, so
//! every traversal over the graph visits nodes in one fixed order.

use std::sync::atomic::{AtomicU32, Ordering};

use rayon::prelude::*;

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
        I::IntoIter: Clone + Sync,
    {
        assemble(n_nodes, &EdgeList(edges.into_iter()))
    }

    /// Builds the graph of a mesh's triangles: each part is a primitive's triangles and
    /// the node of each of its vertices. The same graph as [`NodeGraph::from_edges`] over
    /// every triangle's three edges, read in plain loops (a mesh has hundreds of
    /// thousands of them) and built by several threads at once.
    pub fn from_triangles(n_nodes: usize, parts: &[(&[[u32; 3]], &[u32])]) -> Self {
        let total: usize = parts.iter().map(|(triangles, _)| triangles.len()).sum();
        // One piece per thread: the graph is the same however the triangles are cut.
        let pieces = rayon::current_num_threads().clamp(1, total.div_ceil(MIN_PIECE).max(1));
        assemble(n_nodes, &TriangleEdges::new(parts, pieces))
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

/// Triangles below which one thread builds the graph alone.
const MIN_PIECE: usize = 4096;

/// Edges that can be walked more than once, in pieces that threads walk side by side.
trait Edges: Sync {
    /// How many pieces the edges come in.
    fn pieces(&self) -> usize;
    /// Calls `f` with every edge of `piece`, in one fixed order.
    fn visit(&self, piece: usize, f: impl FnMut(u32, u32));
}

struct EdgeList<I>(I);

impl<I: Iterator<Item = (u32, u32)> + Clone + Sync> Edges for EdgeList<I> {
    fn pieces(&self) -> usize {
        1
    }
    fn visit(&self, _: usize, mut f: impl FnMut(u32, u32)) {
        for (a, b) in self.0.clone() {
            f(a, b);
        }
    }
}

/// The triangles of a mesh's primitives, with the node of each primitive's vertices;
/// piece `k` of `n` is the `k`-th `n`-th of all the triangles, primitive after primitive.
struct TriangleEdges<'a> {
    parts: &'a [(&'a [[u32; 3]], &'a [u32])],
    pieces: usize,
    triangles: usize,
}

impl<'a> TriangleEdges<'a> {
    fn new(parts: &'a [(&'a [[u32; 3]], &'a [u32])], pieces: usize) -> Self {
        let triangles = parts.iter().map(|(triangles, _)| triangles.len()).sum();
        TriangleEdges { parts, pieces: pieces.max(1), triangles }
    }
}

impl Edges for TriangleEdges<'_> {
    fn pieces(&self) -> usize {
        self.pieces
    }
    fn visit(&self, piece: usize, mut f: impl FnMut(u32, u32)) {
        let (from, to) = (self.triangles * piece / self.pieces, self.triangles * (piece + 1) / self.pieces);
        let mut first = 0;
        for &(triangles, nodes) in self.parts {
            let (lo, hi) = (from.clamp(first, first + triangles.len()), to.clamp(first, first + triangles.len()));
            let mine = &triangles[lo - first..hi - first];
            first += triangles.len();
            // A vertex out of range is a caller bug: its edges go out of range too and
            // are dropped.
            let node = |v: u32| nodes.get(v as usize).copied().unwrap_or(u32::MAX);
            for &[a, b, c] in mine {
                let (a, b, c) = (node(a), node(b), node(c));
                f(a, b);
                f(b, c);
                f(c, a);
            }
        }
    }
}

/// The CSR of `edges`. Both directions of every edge are bucketed by node (a counting
/// sort, linear in the edges); each node's bucket, a few dozen entries at most on a
/// mesh, loses its repeats as the lists are packed and is sorted where it then lies.
/// Bucketing runs a piece per thread: the pieces count first, so that each writes into
/// slots of its own, in the order one thread would. Sorting and packing run a stretch
/// of nodes per thread.
fn assemble(n_nodes: usize, edges: &impl Edges) -> NodeGraph {
    let valid = |a: u32, b: u32| a != b && (a as usize) < n_nodes && (b as usize) < n_nodes;
    let counts: Vec<Vec<u32>> = (0..edges.pieces())
        .into_par_iter()
        .map(|piece| {
            let mut count = vec![0u32; n_nodes];
            edges.visit(piece, |a, b| {
                if valid(a, b) {
                    count[a as usize] += 1;
                    count[b as usize] += 1;
                }
            });
            count
        })
        .collect();
    let (start, cursors) = slots_of(n_nodes, counts);
    let mut neighbors = fill(start[n_nodes] as usize, cursors, |piece, writer| {
        edges.visit(piece, |a, b| {
            if valid(a, b) {
                writer.put(a, b);
                writer.put(b, a);
            }
        })
    });
    // Each run of nodes sorts and packs its lists to the front of its own stretch, in
    // parallel; the stretches then close up, one after another.
    let runs = edges.pieces();
    let run = |r: usize| n_nodes * r / runs..n_nodes * (r + 1) / runs;
    let mut stretches: Vec<(usize, &mut [u32])> = Vec::with_capacity(runs);
    let mut rest = neighbors.as_mut_slice();
    for r in 0..runs {
        let (stretch, tail) = rest.split_at_mut((start[run(r).end] - start[run(r).start]) as usize);
        stretches.push((r, stretch));
        rest = tail;
    }
    let ends: Vec<Vec<u32>> = stretches
        .into_par_iter()
        .map(|(r, stretch)| {
            let base = start[run(r).start] as usize;
            let mut ends = Vec::with_capacity(run(r).len());
            let mut packed = 0;
            // The node whose list last took each neighbour: an edge inside a mesh comes
            // twice (once from each of its triangles), so dropping repeats before
            // sorting halves what is sorted.
            let mut taken_by = vec![u32::MAX; n_nodes];
            for node in run(r) {
                let list = start[node] as usize - base..start[node + 1] as usize - base;
                let from = packed;
                for i in list {
                    let other = stretch[i];
                    if taken_by[other as usize] != node as u32 {
                        taken_by[other as usize] = node as u32;
                        // packed ≤ i: the write never overtakes the read.
                        stretch[packed] = other;
                        packed += 1;
                    }
                }
                stretch[from..packed].sort_unstable();
                ends.push(packed as u32);
            }
            ends
        })
        .collect();
    let mut offsets = Vec::with_capacity(n_nodes + 1);
    offsets.push(0u32);
    let mut packed = 0;
    for (r, ends) in ends.iter().enumerate() {
        let (from, len) = (start[run(r).start] as usize, ends.last().map_or(0, |&end| end as usize));
        // packed ≤ from: the stretches only move down.
        neighbors.copy_within(from..from + len, packed);
        offsets.extend(ends.iter().map(|&end| packed as u32 + end));
        packed += len;
    }
    neighbors.truncate(packed);
    NodeGraph { offsets, neighbors }
}

/// Where each node's list starts (and, last, the total), and where each piece writes
/// its entries of each node: after the entries of the pieces before it.
fn slots_of(n_nodes: usize, mut counts: Vec<Vec<u32>>) -> (Vec<u32>, Vec<Vec<u32>>) {
    let mut start = Vec::with_capacity(n_nodes + 1);
    start.push(0u32);
    let mut next = 0u32;
    for node in 0..n_nodes {
        for count in &mut counts {
            let here = count[node];
            count[node] = next;
            next += here;
        }
        start.push(next);
    }
    (start, counts)
}

/// `len` slots filled by one task per cursor: task `k` is handed its cursor's writer.
fn fill(len: usize, cursors: Vec<Vec<u32>>, task: impl Fn(usize, &mut Writer<'_>) + Sync) -> Vec<u32> {
    let slots: Vec<AtomicU32> = vec![0u32; len].into_iter().map(AtomicU32::new).collect();
    cursors.into_par_iter().enumerate().for_each(|(k, cursor)| task(k, &mut Writer { cursor, slots: &slots }));
    slots.into_iter().map(AtomicU32::into_inner).collect()
}

/// Where one task writes each node's entries next. Its cursors lie in slot ranges no
/// other task writes, so the stores need no order among themselves.
struct Writer<'a> {
    cursor: Vec<u32>,
    slots: &'a [AtomicU32],
}

impl Writer<'_> {
    /// Puts `value` in `node`'s next slot.
    fn put(&mut self, node: u32, value: u32) {
        let slot = &mut self.cursor[node as usize];
        self.slots[*slot as usize].store(value, Ordering::Relaxed);
        *slot += 1;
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
    fn triangles_give_the_graph_of_their_edges_however_they_are_cut() {
        // A few primitives of random triangles over shared nodes, with degenerate
        // triangles (corners on one node), repeated edges, a vertex without a node and
        // a node out of range.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = |below: u32| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % below as u64) as u32
        };
        let n_nodes = 40;
        let nodes: Vec<Vec<u32>> =
            (0..3).map(|_| (0..30).map(|v| if v == 29 { 99 } else { next(n_nodes) }).collect()).collect();
        let triangles: Vec<Vec<[u32; 3]>> =
            [17, 0, 45].iter().map(|&n| (0..n).map(|_| [next(31), next(31), next(31)]).collect()).collect();
        let parts: Vec<(&[[u32; 3]], &[u32])> =
            triangles.iter().zip(&nodes).map(|(t, n)| (t.as_slice(), n.as_slice())).collect();
        let node = |p: usize, v: u32| nodes[p].get(v as usize).copied().unwrap_or(u32::MAX);
        let edges: Vec<(u32, u32)> = (0..3)
            .flat_map(|p| triangles[p].iter().map(move |&t| (p, t)))
            .flat_map(|(p, [a, b, c])| [(node(p, a), node(p, b)), (node(p, b), node(p, c)), (node(p, c), node(p, a))])
            .collect();
        // The adjacency by sets, the obvious way.
        let mut want = vec![std::collections::BTreeSet::new(); n_nodes as usize];
        for (a, b) in edges {
            if a != b && a < n_nodes && b < n_nodes {
                want[a as usize].insert(b);
                want[b as usize].insert(a);
            }
        }
        for pieces in [1, 2, 3, 7, 62, 100] {
            let graph = assemble(n_nodes as usize, &TriangleEdges::new(&parts, pieces));
            assert_eq!(graph.n_nodes(), n_nodes as usize);
            assert!(graph.n_edges() > 50, "the test mesh should be connected enough to mean something");
            for (node, want) in want.iter().enumerate() {
                let want: Vec<u32> = want.iter().copied().collect();
                assert_eq!(graph.neighbors(node as u32), want, "node {node}, {pieces} pieces");
            }
        }
        assert_eq!(
            NodeGraph::from_triangles(n_nodes as usize, &parts),
            assemble(n_nodes as usize, &TriangleEdges::new(&parts, 1))
        );
    }

    #[test]
    fn out_of_range_edges_are_skipped() {
        let g = NodeGraph::from_edges(2, [(0, 5), (0, 1)]);
        assert_eq!(g.n_edges(), 1);
    }
}
