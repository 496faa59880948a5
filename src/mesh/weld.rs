//! Welding glTF vertices into nodes (docs/method.md §2).
//!
//! Two vertices are one node when their base positions agree within the tolerance
//! (1e-6 of the neutral bounding-box diagonal, per coordinate) and so does their delta
//! in every target. Where two primitives store a coordinate on different quantization
//! grids (gltfpack's float positions share one exponent per primitive and axis), the
//! same point is stored up to half of each grid's spacing apart, and that much more is
//! allowed between them (docs/method.md §2); data at full f32 precision has no grid and
//! welds as before. Vertices are taken in the order of their geometry — base position,
//! then the deltas target by target, lexicographically — and join the smallest-numbered
//! matching node, so nodes are numbered by where they are, not by where the file lists
//! them: a copy with its vertices reordered or its duplicates merged (gltfpack) welds to
//! the same nodes with the same numbers, and every "smaller node" tie rule downstream is a
//! rule about positions. The vertex index only orders vertices with equal position and
//! deltas, which weld into one node whatever their order.
//! Deltas are compared only between vertices at one position (seam duplicates, a few per
//! cent of a mesh); decoding gathers theirs from each target as it goes
//! ([`SharedDeltas`]), so welding reads no target whole.
//! Candidates are found through a hash grid with cells 64 reaches wide (the reach is
//! the tolerance plus the widest rounding allowance): a vertex looks up every cell its
//! reach box touches, which is nearly always just its own,
//! so matches across a cell boundary are not missed and most vertices cost one lookup.

use std::cell::OnceCell;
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

/// The bits of `x` as an integer that orders like `x` (−0 as +0): sign-flipped for
/// negatives, top bit set for the rest. NaN, which decode refuses, sorts at an end.
fn ordered_bits(x: f32) -> u32 {
    let bits = (x + 0.0).to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | 1 << 31
    }
}

/// Every (primitive, vertex) in order of base position (x, then y, then z, then
/// (primitive, vertex)), and the runs of vertices at one position: seam duplicates, a few
/// per cent of a mesh, the only vertices whose deltas the weld compares.
pub struct PositionOrder {
    order: Vec<(u32, u32)>,
    runs: Vec<std::ops::Range<usize>>,
    /// Per primitive, its vertices in runs, in increasing order: the vertices whose
    /// deltas [`SharedDeltas`] holds.
    pub shared: Vec<Vec<u32>>,
}

/// Sorts the vertices of `primitives` by base position (their targets are not read).
pub fn position_order(primitives: &[Primitive]) -> PositionOrder {
    position_order_of(&primitives.iter().collect::<Vec<_>>())
}

/// [`position_order`] of primitives held apart.
pub fn position_order_of(primitives: &[&Primitive]) -> PositionOrder {
    let mut keyed: Vec<([u32; 3], (u32, u32))> = primitives
        .iter()
        .enumerate()
        .flat_map(|(p, prim)| {
            prim.positions.iter().enumerate().map(move |(v, pos)| {
                ([ordered_bits(pos.x), ordered_bits(pos.y), ordered_bits(pos.z)], (p as u32, v as u32))
            })
        })
        .collect();
    keyed.sort_unstable();
    let order: Vec<(u32, u32)> = keyed.iter().map(|&(_, vertex)| vertex).collect();
    let mut runs = Vec::new();
    let mut shared = vec![Vec::new(); primitives.len()];
    let mut start = 0;
    while start < keyed.len() {
        let end = start + keyed[start..].iter().take_while(|(k, _)| *k == keyed[start].0).count();
        if end - start > 1 {
            for &(p, v) in &order[start..end] {
                shared[p as usize].push(v);
            }
            runs.push(start..end);
        }
        start = end;
    }
    for vertices in &mut shared {
        vertices.sort_unstable();
    }
    PositionOrder { order, runs, shared }
}

/// The POSITION deltas of the vertices in [`PositionOrder::shared`]: `[primitive][target]`
/// holds one delta per shared vertex of that primitive, in its order. Decoding gathers
/// them from each target while its bytes are in the cache: read afterwards, vertex by
/// vertex across 57 undecoded targets, they would miss it on nearly every read.
pub type SharedDeltas = Vec<Vec<Vec<Vec3>>>;

/// The deltas of `shared` vertices in `target` (zero where it has none).
pub fn gather_shared(target: Option<&crate::gltf::Vec3Array>, shared: &[u32]) -> Vec<Vec3> {
    match target {
        Some(deltas) => shared.iter().map(|&v| deltas.get(v as usize)).collect(),
        None => vec![Vec3::ZERO; shared.len()],
    }
}

/// [`SharedDeltas`] read from decoded primitives.
fn shared_deltas(primitives: &[Primitive], order: &PositionOrder) -> SharedDeltas {
    primitives
        .iter()
        .zip(&order.shared)
        .map(|(prim, shared)| prim.targets.iter().map(|t| gather_shared(t.position.as_ref(), shared)).collect())
        .collect()
}

/// The deltas of the shared vertices in every target, one row of `n_targets` vectors
/// per vertex, which the ordering and the weld compare again and again.
struct DeltaRows {
    /// Row of each vertex, per primitive (`u32::MAX`: none).
    row_of: Vec<Vec<u32>>,
    rows: Vec<Vec3>,
    n_targets: usize,
}

impl DeltaRows {
    fn new(primitives: &[Primitive], order: &PositionOrder, deltas: &SharedDeltas, n_targets: usize) -> DeltaRows {
        let mut row_of: Vec<Vec<u32>> = primitives.iter().map(|p| vec![u32::MAX; p.n_vertices()]).collect();
        let total: usize = order.shared.iter().map(Vec::len).sum();
        let mut rows = vec![Vec3::ZERO; total * n_targets];
        let mut first = 0;
        for (p, shared) in order.shared.iter().enumerate() {
            for (k, &v) in shared.iter().enumerate() {
                row_of[p][v as usize] = (first + k) as u32;
            }
            for (t, column) in deltas[p].iter().enumerate().take(n_targets) {
                for (k, &d) in column.iter().enumerate() {
                    rows[(first + k) * n_targets + t] = d;
                }
            }
            first += shared.len();
        }
        DeltaRows { row_of, rows, n_targets }
    }

    /// The row of `vertex`: stored, or read into `scratch`.
    fn row<'a>(&'a self, primitives: &[Primitive], (p, v): (u32, u32), scratch: &'a mut Vec<Vec3>) -> &'a [Vec3] {
        match self.row_of[p as usize][v as usize] {
            u32::MAX => {
                let prim = &primitives[p as usize];
                scratch.clear();
                scratch.extend((0..self.n_targets).map(|t| prim.position_delta(t, v as usize)));
                scratch
            }
            r => &self.rows[r as usize * self.n_targets..(r as usize + 1) * self.n_targets],
        }
    }

    /// The row of a shared vertex.
    fn stored(&self, (p, v): (u32, u32)) -> &[Vec3] {
        let r = self.row_of[p as usize][v as usize] as usize;
        &self.rows[r * self.n_targets..(r + 1) * self.n_targets]
    }
}

/// Every (primitive, vertex) of `primitives` in geometric order: base position
/// (x, then y, then z), then the delta in each target in turn, then (primitive, vertex),
/// a total order. Only runs of equal positions compare deltas.
fn geometric_order(order: PositionOrder, rows: &DeltaRows) -> Vec<(u32, u32)> {
    let PositionOrder { mut order, runs, .. } = order;
    let key = |d: &Vec3| [ordered_bits(d.x), ordered_bits(d.y), ordered_bits(d.z)];
    for run in runs {
        order[run].sort_unstable_by(|&a, &b| {
            rows.stored(a)
                .iter()
                .zip(rows.stored(b))
                .map(|(da, db)| key(da).cmp(&key(db)))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.cmp(&b))
        });
    }
    order
}

/// The storage grid of each coordinate (x, y, z) of one attribute of one primitive: the
/// coarsest power of two that every stored value is a multiple of, or 0 when that is no
/// coarser than `tolerance`. Quantized copies (gltfpack's integer positions, float
/// mantissas cut to a few bits with one exponent per attribute and axis) lie on such a
/// grid; values rounded from one original onto two different grids can differ by half
/// of each spacing, far more than the weld tolerance.
///
/// A grid at most the tolerance is rounding the tolerance already absorbs: f32's own
/// (values at full precision, deltas that are differences of such positions). A grid
/// must also span at least [`GRID_MIN_STEPS`] steps between the smallest and largest
/// value, else a few round numbers (a cube's ±1) would pass for a coarse grid.
fn storage_grids(n: usize, value: impl Fn(usize) -> Vec3, tolerance: f32) -> [f32; 3] {
    let mut finest = [i32::MAX; 3];
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    // Grids only get finer, so a coordinate is done once its grid is at most 2^fine.
    let fine = if tolerance > 0.0 { tolerance.log2().floor() as i32 } else { i32::MIN };
    for i in 0..n {
        let v = value(i);
        // Full-precision data stops here after a few values (a coordinate that is all
        // zeros reads on).
        if i % 64 == 63 && finest.iter().all(|&f| f <= fine) {
            return [0.0; 3];
        }
        for c in 0..3 {
            let x = v[c];
            if !x.is_finite() {
                continue;
            }
            lo[c] = lo[c].min(x);
            hi[c] = hi[c].max(x);
            if x != 0.0 {
                finest[c] = finest[c].min(lowest_bit_exponent(x));
            }
        }
    }
    std::array::from_fn(|c| {
        let grid = if finest[c] == i32::MAX { 0.0 } else { 2f32.powi(finest[c]) };
        if grid > tolerance && hi[c] - lo[c] >= GRID_MIN_STEPS * grid {
            grid
        } else {
            0.0
        }
    })
}

/// The exponent of the lowest set bit of finite, non-zero `x`: x is an odd multiple of
/// 2 to that power.
fn lowest_bit_exponent(x: f32) -> i32 {
    let bits = x.to_bits();
    let exponent = ((bits >> 23) & 0xff) as i32;
    let mantissa = bits & 0x7f_ffff;
    // Subnormals (exponent field 0) scale like exponent field 1, without the implicit bit.
    let (exponent, mantissa) = if exponent == 0 { (1, mantissa) } else { (exponent, mantissa | 0x80_0000) };
    exponent - 150 + mantissa.trailing_zeros() as i32
}

/// How many steps a set of values must span before its grid counts as quantization:
/// 8 bits, fewer than any quantized mesh keeps (gltfpack's default is 14), more than
/// the few round coordinates of a box or a test fixture span.
const GRID_MIN_STEPS: f32 = 256.0;

/// The [`storage_grids`] of each primitive's positions, and of each target's POSITION
/// deltas when a comparison first needs them: only vertices at one place compare
/// deltas, so most targets of most primitives are never read.
struct Grids<'a> {
    primitives: &'a [Primitive],
    tolerance: f32,
    positions: Vec<[f32; 3]>,
    deltas: Vec<Vec<OnceCell<[f32; 3]>>>,
}

impl<'a> Grids<'a> {
    fn new(primitives: &'a [Primitive], n_targets: usize, tolerance: f32) -> Self {
        Grids {
            primitives,
            tolerance,
            positions: primitives
                .iter()
                .map(|p| storage_grids(p.n_vertices(), |v| p.positions[v], tolerance))
                .collect(),
            deltas: primitives.iter().map(|_| (0..n_targets).map(|_| OnceCell::new()).collect()).collect(),
        }
    }

    fn delta(&self, p: usize, t: usize) -> [f32; 3] {
        // Read vector by vector: full-precision deltas are told after a few, and an
        // undecoded target stays undecoded.
        *self.deltas[p][t].get_or_init(|| {
            let deltas = self.primitives[p].targets.get(t).and_then(|a| a.position.as_ref());
            deltas.map_or([0.0; 3], |d| storage_grids(d.count(), |v| d.get(v), self.tolerance))
        })
    }
}

/// What rounding onto the grids `a` and `b` can add to the distance of one point, per
/// coordinate: nothing when both store it alike (one grid, or none: the same value
/// rounds to the same place), else half of each spacing.
fn rounding_allowance(a: [f32; 3], b: [f32; 3]) -> Vec3 {
    Vec3::from(std::array::from_fn(|c| if a[c] == b[c] { 0.0 } else { 0.5 * (a[c] + b[c]) }))
}

/// Welds the vertices of `primitives`.
pub fn weld(primitives: &[Primitive]) -> Weld {
    let order = position_order(primitives);
    let deltas = shared_deltas(primitives, &order);
    weld_ordered(primitives, order, &deltas)
}

/// [`weld`], given the vertices' [`position_order`] and the deltas of those that share a
/// position (as decoding gathered them).
pub fn weld_ordered(primitives: &[Primitive], order: PositionOrder, deltas: &SharedDeltas) -> Weld {
    let tolerance = 1e-6 * bbox_diagonal(primitives);
    let n_targets = primitives.first().map_or(0, |p| p.targets.len());
    let grids = Grids::new(primitives, n_targets, tolerance);
    // How far apart two vertices that weld can lie: the tolerance plus the widest
    // rounding allowance between any two primitives' positions.
    let widest = grids
        .positions
        .iter()
        .flat_map(|&a| grids.positions.iter().map(move |&b| rounding_allowance(a, b).max_element()))
        .fold(0.0f32, f32::max);
    let reach = tolerance + widest;
    // Wide cells keep lookups to about one per vertex; welded meshes have few vertices
    // within 64 reaches (6.4e-5 of the diagonal when nothing is quantized) of each other
    // beyond true duplicates.
    let cell = if reach > 0.0 { 64.0 * reach } else { f32::MIN_POSITIVE };
    let total: usize = primitives.iter().map(Primitive::n_vertices).sum();
    let mut heads: CellMap = HashMap::with_capacity_and_hasher(total, Default::default());
    // Nodes in one cell form a linked list through `next`, newest first.
    let mut next: Vec<u32> = Vec::with_capacity(total);
    let mut node_first_vertex: Vec<(u32, u32)> = Vec::with_capacity(total);
    let mut node_of_vertex: Vec<Vec<u32>> = primitives.iter().map(|p| vec![0; p.n_vertices()]).collect();
    let key_of = |p: Vec3| -> [i64; 3] {
        [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
    };
    let close = |a: Vec3, b: Vec3, allow: Vec3| ((a - b).abs() - allow).max_element() <= tolerance;
    let rows = DeltaRows::new(primitives, &order, deltas, n_targets);
    let order = geometric_order(order, &rows);
    let (mut mine, mut theirs) = (Vec::new(), Vec::new());
    for (pi, vi) in order {
        let pos = primitives[pi as usize].positions[vi as usize];
        let key = key_of(pos);
        let (lo, hi) = (key_of(pos - Vec3::splat(reach)), key_of(pos + Vec3::splat(reach)));
        let mut found: Option<u32> = None;
        let mut my_row_read = false;
        for kx in lo[0]..=hi[0] {
            for ky in lo[1]..=hi[1] {
                for kz in lo[2]..=hi[2] {
                    let mut cursor = heads.get(&[kx, ky, kz]).copied();
                    while let Some(node) = cursor {
                        let first = node_first_vertex[node as usize];
                        let other = primitives[first.0 as usize].positions[first.1 as usize];
                        let (pa, pb) = (pi as usize, first.0 as usize);
                        // One primitive stores a coordinate on one grid: no allowance.
                        let allowance = |a: [f32; 3], b: [f32; 3]| {
                            if pa == pb {
                                Vec3::ZERO
                            } else {
                                rounding_allowance(a, b)
                            }
                        };
                        // Quantizers round deltas with the positions: where neither
                        // primitive's positions lie on a grid, neither's deltas do, and
                        // their grids are not looked for (that would read every target).
                        let quantized = grids.positions[pa] != [0.0; 3] || grids.positions[pb] != [0.0; 3];
                        let delta_allowance = |t: usize| {
                            if quantized {
                                allowance(grids.delta(pa, t), grids.delta(pb, t))
                            } else {
                                Vec3::ZERO
                            }
                        };
                        let same = close(pos, other, allowance(grids.positions[pa], grids.positions[pb])) && {
                            if !my_row_read {
                                let row = rows.row(primitives, (pi, vi), &mut theirs);
                                mine.clear();
                                mine.extend_from_slice(row);
                                my_row_read = true;
                            }
                            let theirs = rows.row(primitives, first, &mut theirs);
                            mine.iter().zip(theirs).enumerate().all(|(t, (&a, &b))| close(a, b, delta_allowance(t)))
                        };
                        if same && found.is_none_or(|f| node < f) {
                            found = Some(node);
                        }
                        cursor = next.get(node as usize).copied().filter(|&n| n != u32::MAX);
                    }
                }
            }
        }
        node_of_vertex[pi as usize][vi as usize] = match found {
            Some(node) => node,
            None => {
                let node = node_first_vertex.len() as u32;
                node_first_vertex.push((pi, vi));
                next.push(heads.insert(key, node).unwrap_or(u32::MAX));
                node
            }
        };
    }
    Weld { node_of_vertex, node_first_vertex, tolerance }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TargetAttributes;

    fn prim(positions: &[[f32; 3]], deltas: &[[f32; 3]]) -> Primitive {
        Primitive {
            index: 0,
            mode: 4,
            positions: positions.iter().map(|&p| Vec3::from(p)).collect(),
            normals: None,
            has_tangents: false,
            triangles: Vec::new(),
            targets: vec![TargetAttributes {
                position: Some(deltas.iter().map(|&d| Vec3::from(d)).collect()),
                ..TargetAttributes::default()
            }],
            material: None,
            attributes: vec!["POSITION".into()],
        }
    }

    #[test]
    fn ordered_bits_order_like_the_floats() {
        let xs = [f32::NEG_INFINITY, -2.0, -1e-30, 0.0, 1e-30, 0.5, 3.0, f32::INFINITY];
        for pair in xs.windows(2) {
            assert!(ordered_bits(pair[0]) < ordered_bits(pair[1]), "{pair:?}");
        }
        assert_eq!(ordered_bits(-0.0), ordered_bits(0.0));
    }

    #[test]
    fn nodes_are_numbered_by_position_then_delta() {
        // Vertex 1 and 3 share a position and delta (one node); vertex 0 and 2 share a
        // position but not the delta (two nodes, the smaller delta first).
        let a = prim(
            &[[1.0, 0.0, 0.0], [0.0, 5.0, 0.0], [1.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, -1.0, 2.0]],
            &[[0.0, 1.0, 0.0], [0.0; 3], [0.0, -1.0, 0.0], [0.0; 3], [0.0; 3]],
        );
        let weld = weld(std::slice::from_ref(&a));
        // Order: (0,-1,2) < (0,5,0) < (1,0,0) with delta −1 < (1,0,0) with delta +1.
        assert_eq!(weld.node_of_vertex, [vec![3, 1, 2, 1, 0]]);
        assert_eq!(weld.node_first_vertex, [(0, 4), (0, 1), (0, 2), (0, 0)]);
    }

    fn along_x(xs: impl Iterator<Item = f32>) -> Vec<Vec3> {
        xs.map(|x| Vec3::new(x, 0.0, 0.0)).collect()
    }

    fn grids_of(values: &[Vec3], tolerance: f32) -> [f32; 3] {
        storage_grids(values.len(), |i| values[i], tolerance)
    }

    #[test]
    fn storage_grids_are_found_only_in_quantized_values() {
        // Integers spanning thousands of units (gltfpack's integer positions).
        assert_eq!(grids_of(&along_x((0..3000).map(|i| i as f32 * 3.0)), 1e-3)[0], 1.0);
        // Floats with 10 mantissa bits kept.
        let cut = |x: f32| f32::from_bits(x.to_bits() & !0x1fff);
        let g = grids_of(&along_x((1..2000).map(|i| cut(0.1 + i as f32 * 1e-4))), 1e-7)[0];
        assert!(g > 0.0 && g <= 2f32.powi(-4 - 10), "{g}");
        // Full-precision floats, a few round numbers and nothing have none.
        assert_eq!(grids_of(&along_x((1..2000).map(|i| (i as f32 * 0.37).sin())), 1e-7), [0.0; 3]);
        assert_eq!(grids_of(&along_x([-1.0, 1.0, 1.0, -1.0].into_iter()), 1e-7), [0.0; 3]);
        assert_eq!(grids_of(&[], 1e-7), [0.0; 3]);
        // Nor does a grid no coarser than the tolerance.
        assert_eq!(grids_of(&along_x((0..3000).map(|i| i as f32 * 3.0)), 1.0), [0.0; 3]);
    }

    #[test]
    fn a_seam_stored_on_two_grids_welds() {
        // Two rows of 512 vertices along x that share the vertex at x = 0.30625, stored
        // by two primitives on grids 1/64 and 1/128: the shared vertex rounds to 20/64
        // and to 39/128, 1/128 apart and far beyond the tolerance, and still welds; no
        // other vertices merge.
        let seam = 0.30625;
        let row = |grid: f32, start: f32| -> Vec<[f32; 3]> {
            (0..512).map(|i| [((start + i as f32 * 0.37) / grid).round() * grid, 0.0, 0.0]).collect()
        };
        let (a, b) = (row(1.0 / 64.0, seam), row(1.0 / 128.0, seam - 511.0 * 0.37));
        assert_eq!((a[0][0], b[511][0]), (20.0 / 64.0, 39.0 / 128.0));
        let zeros = vec![[0.0; 3]; 512];
        let welded = weld(&[prim(&a, &zeros), prim(&b, &zeros)]);
        assert_eq!(welded.node_of_vertex[0][0], welded.node_of_vertex[1][511]);
        assert_eq!(welded.node_first_vertex.len(), 1023);
        // On one grid the same point is stored alike, so one step apart is apart.
        let c = row(1.0 / 64.0, seam + 1.0 / 64.0);
        assert_eq!(weld(&[prim(&a, &zeros), prim(&c, &zeros)]).node_first_vertex.len(), 1024);
    }

    #[test]
    fn a_reordered_copy_welds_to_the_same_nodes() {
        let positions = [[0.5, 0.5, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.5, 0.0]];
        let deltas = [[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]];
        let plain = weld(&[prim(&positions, &deltas)]);
        // Reversed, and split over two primitives.
        let (pr, dr): (Vec<_>, Vec<_>) = positions.iter().zip(&deltas).rev().map(|(p, d)| (*p, *d)).unzip();
        let split = weld(&[prim(&pr[..2], &dr[..2]), prim(&pr[2..], &dr[2..])]);
        let nodes_of = |w: &Weld| -> Vec<u32> { w.node_of_vertex.concat() };
        let mut back = nodes_of(&split);
        back.reverse();
        assert_eq!(back, nodes_of(&plain));
        assert_eq!(split.node_first_vertex.len(), 3);
    }
}
