//! Welding glTF vertices into nodes (docs/method.md §2).
//!
//! Two vertices are one node when their base positions agree within the tolerance
//! (1e-6 of the neutral bounding-box diagonal, per coordinate) and so does their delta
//! in every target. Vertices are taken in the order of their geometry — base position,
//! then the deltas target by target, lexicographically — and join the smallest-numbered
//! matching node, so nodes are numbered by where they are, not by where the file lists
//! them: a copy with its vertices reordered or its duplicates merged (gltfpack) welds to
//! the same nodes with the same numbers, and every "smaller node" tie rule downstream is a
//! rule about positions. The vertex index only orders vertices with equal position and
//! deltas, which weld into one node whatever their order.
//! Candidates are found through a hash grid with cells 64 tolerances wide: a vertex
//! looks up every cell its tolerance box touches, which is nearly always just its own,
//! so matches across a cell boundary are not missed and most vertices cost one lookup.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::Vec3;

use super::Primitive;

/// The result of welding.
pub struct Weld {
    /// Node of each vertex, per primitive.
    pub node_of_vertex: Vec<Vec<u32>>,
    /// (primitive, vertex) that created each node: its first vertex in geometric order.
    pub node_first_vertex: Vec<(u32, u32)>,
    /// The tolerance used.
    pub tolerance: f32,
}

/// A fast, deterministic hasher for integer cell keys (FxHash's multiply-rotate).
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type CellMap = HashMap<[i64; 3], u32, BuildHasherDefault<CellHasher>>;

fn bbox_diagonal(primitives: &[Primitive]) -> f32 {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for p in primitives.iter().flat_map(|p| &p.positions) {
        min = min.min(*p);
        max = max.max(*p);
    }
    if min.x > max.x {
        0.0
    } else {
        (max - min).length()
    }
}

/// f32 with −0 read as +0, so that equal coordinates order equal.
fn key(x: f32) -> f32 {
    x + 0.0
}

/// Compares two vertices by base position, then by their delta in each target, then by
/// (primitive, vertex). `total_cmp` keeps it a total order even for NaN, which decode
/// refuses anyway.
fn geometric_cmp(primitives: &[Primitive], n_targets: usize, a: (u32, u32), b: (u32, u32)) -> std::cmp::Ordering {
    let (pa, pb) = (&primitives[a.0 as usize], &primitives[b.0 as usize]);
    let (va, vb) = (a.1 as usize, b.1 as usize);
    let cmp3 = |x: Vec3, y: Vec3| {
        key(x.x)
            .total_cmp(&key(y.x))
            .then_with(|| key(x.y).total_cmp(&key(y.y)))
            .then_with(|| key(x.z).total_cmp(&key(y.z)))
    };
    cmp3(pa.positions[va], pb.positions[vb])
        .then_with(|| {
            (0..n_targets)
                .map(|t| cmp3(pa.position_delta(t, va), pb.position_delta(t, vb)))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .then(a.cmp(&b))
}

/// Every (primitive, vertex) of `primitives`, in geometric order ([`geometric_cmp`]).
fn geometric_order(primitives: &[Primitive], n_targets: usize) -> Vec<(u32, u32)> {
    let mut order: Vec<(u32, u32)> = primitives
        .iter()
        .enumerate()
        .flat_map(|(p, prim)| (0..prim.n_vertices() as u32).map(move |v| (p as u32, v)))
        .collect();
    // A total order (the index breaks the last ties), so an unstable sort is deterministic.
    order.sort_unstable_by(|&a, &b| geometric_cmp(primitives, n_targets, a, b));
    order
}

/// Welds the vertices of `primitives`.
pub fn weld(primitives: &[Primitive]) -> Weld {
    let tolerance = 1e-6 * bbox_diagonal(primitives);
    // Wide cells keep lookups to about one per vertex; welded meshes have few vertices
    // within 64 tolerances (6.4e-5 of the diagonal) of each other beyond true duplicates.
    let cell = if tolerance > 0.0 { 64.0 * tolerance } else { f32::MIN_POSITIVE };
    let n_targets = primitives.first().map_or(0, |p| p.targets.len());
    let total: usize = primitives.iter().map(Primitive::n_vertices).sum();
    let mut heads: CellMap = HashMap::with_capacity_and_hasher(total, Default::default());
    // Nodes in one cell form a linked list through `next`, newest first.
    let mut next: Vec<u32> = Vec::with_capacity(total);
    let mut node_first_vertex: Vec<(u32, u32)> = Vec::with_capacity(total);
    let mut node_of_vertex: Vec<Vec<u32>> = primitives.iter().map(|p| vec![0; p.n_vertices()]).collect();
    let key_of = |p: Vec3| -> [i64; 3] {
        [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
    };
    let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= tolerance;
    for (pi, vi) in geometric_order(primitives, n_targets) {
        let prim = &primitives[pi as usize];
        let vi = vi as usize;
        let pos = prim.positions[vi];
        let key = key_of(pos);
        let (lo, hi) = (key_of(pos - Vec3::splat(tolerance)), key_of(pos + Vec3::splat(tolerance)));
        let mut found: Option<u32> = None;
        for kx in lo[0]..=hi[0] {
            for ky in lo[1]..=hi[1] {
                for kz in lo[2]..=hi[2] {
                    let mut cursor = heads.get(&[kx, ky, kz]).copied();
                    while let Some(node) = cursor {
                        let (fp, fv) = node_first_vertex[node as usize];
                        let other = &primitives[fp as usize];
                        let same = close(pos, other.positions[fv as usize])
                            && (0..n_targets)
                                .all(|t| close(prim.position_delta(t, vi), other.position_delta(t, fv as usize)));
                        if same && found.is_none_or(|f| node < f) {
                            found = Some(node);
                        }
                        cursor = next.get(node as usize).copied().filter(|&n| n != u32::MAX);
                    }
                }
            }
        }
        node_of_vertex[pi as usize][vi] = match found {
            Some(node) => node,
            None => {
                let node = node_first_vertex.len() as u32;
                node_first_vertex.push((pi, vi as u32));
                next.push(heads.insert(key, node).unwrap_or(u32::MAX));
                node
            }
        };
    }
    Weld { node_of_vertex, node_first_vertex, tolerance }
}
