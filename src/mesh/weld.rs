//! Welding glTF vertices into nodes (docs/method.md §2).
//!
//! Two vertices are one node when their base positions agree within the tolerance
//! (1e-6 of the neutral bounding-box diagonal, per coordinate) and so does their delta
//! in every target. Vertices are taken in order (primitives in order, vertices in
//! order) and join the smallest-numbered matching node, so numbering is deterministic.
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
    /// (primitive, vertex) that created each node.
    pub node_first_vertex: Vec<(u32, u32)>,
    /// The tolerance used.
    pub tolerance: f32,
}

/// A fast, deterministic hasher for integer cell keys (FxHash's multiply-rotate).
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        // The multiply leaves the low bits, which pick the bucket, the least mixed;
        // rotating the well-mixed high bits down keeps probe sequences short.
        self.0.rotate_left(26)
    }
    fn write(&mut self, bytes: &[u8]) {
        // A key `[i64; 3]` arrives here as its 24 bytes: one word at a time.
        let mut words = bytes.chunks_exact(8);
        for word in &mut words {
            let mut w = [0u8; 8];
            w.copy_from_slice(word);
            self.write_u64(u64::from_le_bytes(w));
        }
        for &b in words.remainder() {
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
    let mut node_of_vertex = Vec::with_capacity(primitives.len());
    let key_of = |p: Vec3| -> [i64; 3] {
        [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
    };
    let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= tolerance;
    for (pi, prim) in primitives.iter().enumerate() {
        let mut nodes = Vec::with_capacity(prim.n_vertices());
        for (vi, &pos) in prim.positions.iter().enumerate() {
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
            let node = match found {
                Some(node) => node,
                None => {
                    let node = node_first_vertex.len() as u32;
                    node_first_vertex.push((pi as u32, vi as u32));
                    next.push(heads.insert(key, node).unwrap_or(u32::MAX));
                    node
                }
            };
            nodes.push(node);
        }
        node_of_vertex.push(nodes);
    }
    Weld { node_of_vertex, node_first_vertex, tolerance }
}
