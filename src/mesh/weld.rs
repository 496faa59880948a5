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
//! cent of a mesh); decoding gathers theirs from each target it scans ([`SharedDeltas`]),
//! or the weld gathers them when nothing has scanned the targets yet ([`weld_sorted`]),
//! so welding reads no target whole.
//! Runs of vertices at one position are sorted by their deltas: the runs that differ in
//! some target are found a target per task, each reading that target's deltas of the
//! shared vertices into a column, and only those runs are refined. A vertex whose
//! primitive, position and deltas repeat the one before it welds where that one did.
//! The sweep is cut into chunks where consecutive positions lie farther apart along x
//! than twice the reach; no vertex welds across such a cut, so the chunks weld in
//! parallel and their nodes are numbered one chunk after another, exactly as one sweep
//! numbers them.
//! A position with no other within twice the reach (the tolerance plus the widest
//! rounding allowance) in every coordinate, which its neighbours in x order tell, welds
//! only with the vertices at it. The rest find candidates through a hash grid with cells
//! 64 reaches wide: a vertex looks up every cell its reach box touches, which is nearly
//! always just its own, so matches across a cell boundary are not missed.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::OnceLock;

use glam::Vec3;
use rayon::prelude::*;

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

/// The bits of a vector as a key that orders like its components, x first.
fn ordered_key(d: Vec3) -> [u32; 3] {
    [ordered_bits(d.x), ordered_bits(d.y), ordered_bits(d.z)]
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
    let n: usize = primitives.iter().map(|p| p.positions.len()).sum();
    let mut keys = Vec::with_capacity(n);
    let mut vertex_of_flat = Vec::with_capacity(n);
    for (p, prim) in primitives.iter().enumerate() {
        keys.extend(prim.positions.iter().map(|&pos| ordered_key(pos)));
        vertex_of_flat.extend((0..prim.positions.len() as u32).map(|v| (p as u32, v)));
    }
    let sorted = sort_by_key_then_flat(&keys);
    let order: Vec<(u32, u32)> = sorted.iter().map(|&f| vertex_of_flat[f as usize]).collect();
    let mut runs = Vec::new();
    let mut shared = vec![Vec::new(); primitives.len()];
    let mut start = 0;
    while start < n {
        let here = keys[sorted[start] as usize];
        let end = start + sorted[start..].iter().take_while(|&&f| keys[f as usize] == here).count();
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

/// The numbers `0..keys.len()` ordered by their keys (x, then y, then z), equal keys
/// by number: a stable radix sort on x, 11 bits a pass, then the few runs that tie on x
/// (seam duplicates, a mirror plane's vertices) sorted by the rest. Much cheaper than
/// comparing whole keys, and the order is the same.
fn sort_by_key_then_flat(keys: &[[u32; 3]]) -> Vec<u32> {
    let n = keys.len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut spare = vec![0u32; n];
    for shift in [0u32, 11, 22] {
        let digit = |f: u32| ((keys[f as usize][0] >> shift) & 0x7ff) as usize;
        let mut slots = [0u32; 2048];
        for &f in &order {
            slots[digit(f)] += 1;
        }
        // One digit for all: this pass would not move anything.
        if slots.iter().any(|&c| c as usize == n) {
            continue;
        }
        let mut next = 0;
        for slot in &mut slots {
            let here = *slot;
            *slot = next;
            next += here;
        }
        for &f in &order {
            let slot = &mut slots[digit(f)];
            spare[*slot as usize] = f;
            *slot += 1;
        }
        std::mem::swap(&mut order, &mut spare);
    }
    let mut start = 0;
    while start < n {
        let x = keys[order[start] as usize][0];
        let end = start + order[start..].iter().take_while(|&&f| keys[f as usize][0] == x).count();
        if end - start > 1 {
            order[start..end].sort_unstable_by_key(|&f| (keys[f as usize][1], keys[f as usize][2], f));
        }
        start = end;
    }
    order
}

/// The POSITION deltas of the vertices in [`PositionOrder::shared`]: `[primitive][target]`
/// holds one delta per shared vertex of that primitive, in its order. Decoding gathers
/// them from each target it scans right after the scan, while its bytes are in the
/// cache: read afterwards, vertex by vertex across 57 undecoded targets, they would miss
/// it on nearly every read. When nothing has read the targets' bytes before (their scans
/// are left for later), [`weld_sorted`] gathers them itself, a target per task, where it
/// compares them.
pub type SharedDeltas = Vec<Vec<Vec<Vec3>>>;

/// The deltas of `shared` vertices in `target` (zero where it has none).
pub fn gather_shared(target: Option<&crate::gltf::Vec3Array>, shared: &[u32]) -> Vec<Vec3> {
    match target {
        Some(deltas) => deltas.gather(shared),
        None => vec![Vec3::ZERO; shared.len()],
    }
}

/// [`SharedDeltas`] read from decoded primitives, a target per task, as decoding gathers
/// them.
#[cfg(test)]
fn shared_deltas(primitives: &[Primitive], order: &PositionOrder) -> SharedDeltas {
    primitives
        .par_iter()
        .zip(&order.shared)
        .map(|(prim, shared)| prim.targets.par_iter().map(|t| gather_shared(t.position.as_ref(), shared)).collect())
        .collect()
}

/// The flat number of each shared vertex: primitive by primitive, in each its
/// [`PositionOrder::shared`] order.
struct SharedNumbers {
    /// The flat number of each primitive's first shared vertex.
    first: Vec<u32>,
    /// How many vertices are shared, in all primitives.
    count: usize,
}

impl SharedNumbers {
    fn new(shared: &[Vec<u32>]) -> Self {
        let mut first = Vec::with_capacity(shared.len());
        let mut count = 0;
        for vertices in shared {
            first.push(count as u32);
            count += vertices.len();
        }
        SharedNumbers { first, count }
    }

    /// Flat number of shared vertex `v` of primitive `p`, when it is one.
    fn number(&self, shared: &[Vec<u32>], (p, v): (u32, u32)) -> Option<u32> {
        let k = shared[p as usize].binary_search(&v).ok()?;
        Some(self.first[p as usize] + k as u32)
    }
}

/// The deltas of the vertices that share a position, a column per target indexed by
/// their flat numbers ([`SharedNumbers`]).
struct SharedColumns(Vec<Vec<Vec3>>);

impl SharedColumns {
    /// The delta in target `t` of shared vertex `number`.
    fn delta(&self, number: u32, t: usize) -> Vec3 {
        self.0.get(t).map_or(Vec3::ZERO, |column| column[number as usize])
    }
}

/// Target `t`'s column of [`SharedColumns`]: copied from what decoding gathered, or
/// gathered from the primitives' targets (zero where a primitive has no such target).
fn shared_column(
    primitives: &[Primitive],
    shared: &[Vec<u32>],
    gathered: Option<&SharedDeltas>,
    t: usize,
) -> Vec<Vec3> {
    let mut column = Vec::with_capacity(shared.iter().map(Vec::len).sum());
    for (p, vertices) in shared.iter().enumerate() {
        let zeros = |column: &mut Vec<Vec3>| column.resize(column.len() + vertices.len(), Vec3::ZERO);
        match gathered {
            Some(deltas) => match deltas[p].get(t) {
                Some(gathered) => column.extend_from_slice(gathered),
                None => zeros(&mut column),
            },
            None => match primitives[p].targets.get(t).and_then(|target| target.position.as_ref()) {
                Some(deltas) => deltas.gather_into(vertices, &mut column),
                None => zeros(&mut column),
            },
        }
    }
    column
}

/// The vertices in geometric order, and which of them repeat the one before.
struct GeometricOrder {
    /// Every (primitive, vertex): base position (x, then y, then z), then the delta in
    /// each target in turn, then (primitive, vertex), a total order.
    order: Vec<(u32, u32)>,
    /// Runs of equal positions, as ranges of `order`.
    runs: Vec<std::ops::Range<usize>>,
    /// Per entry of `order`: its flat shared number ([`SharedNumbers`]), or `u32::MAX`.
    number: Vec<u32>,
    /// Per entry of `order`: the same primitive, position and delta bits in every target
    /// as the entry before it, so it welds wherever that one did.
    repeats: Vec<bool>,
}

/// Sorts each run of equal positions by the deltas, target by target, and returns the
/// deltas of the vertices in runs. Most runs are seam duplicates, equal in every target:
/// those are found first, a target per task, and stay as they are. The rest are refined
/// a target at a time: each pass splits the groups that still tie on every earlier
/// target. Groups left at the end tie on every target. Sorts are stable and start in
/// (primitive, vertex) order, which is how the last tie is broken.
fn geometric_order(
    primitives: &[Primitive],
    order: PositionOrder,
    gathered: Option<&SharedDeltas>,
    n_targets: usize,
) -> (GeometricOrder, SharedColumns) {
    let PositionOrder { mut order, runs, shared } = order;
    let numbers = SharedNumbers::new(&shared);
    let mut number = vec![u32::MAX; order.len()];
    for run in &runs {
        for slot in run.clone() {
            // Every vertex in a run is shared: `position_order_of` listed them together.
            number[slot] = numbers.number(&shared, order[slot]).expect("a vertex in a run is listed as shared");
        }
    }
    // Each task makes one target's column, then looks at the runs through it.
    let (columns, mixed_in): (Vec<Vec<Vec3>>, Vec<Vec<usize>>) = (0..n_targets)
        .into_par_iter()
        .map(|t| {
            let column = shared_column(primitives, &shared, gathered, t);
            let key = |n: u32| ordered_key(column[n as usize]);
            let differs = |run: &std::ops::Range<usize>| {
                let first = key(number[run.start]);
                number[run.start + 1..run.end].iter().any(|&n| key(n) != first)
            };
            let mixed = runs.iter().enumerate().filter(|(_, run)| differs(run)).map(|(r, _)| r).collect();
            (column, mixed)
        })
        .unzip();
    let columns = SharedColumns(columns);
    let mut vertex_of_number = vec![(0u32, 0u32); numbers.count];
    for run in &runs {
        for slot in run.clone() {
            vertex_of_number[number[slot] as usize] = order[slot];
        }
    }
    let delta_key = |n: u32, t: usize| ordered_key(columns.delta(n, t));
    let mut mixed: Vec<usize> = mixed_in.concat();
    mixed.sort_unstable();
    mixed.dedup();
    let mut tied: Vec<std::ops::Range<usize>> = mixed.iter().map(|&r| runs[r].clone()).collect();
    for t in 0..n_targets {
        if tied.is_empty() {
            break;
        }
        let mut still_tied = Vec::with_capacity(tied.len());
        for group in tied {
            let slots = &mut number[group.clone()];
            let first_key = delta_key(slots[0], t);
            if slots.iter().all(|&n| delta_key(n, t) == first_key) {
                still_tied.push(group);
                continue;
            }
            slots.sort_by_cached_key(|&n| delta_key(n, t));
            let mut start = group.start;
            while start < group.end {
                let k = delta_key(number[start], t);
                let end = start + number[start..group.end].iter().take_while(|&&n| delta_key(n, t) == k).count();
                if end - start > 1 {
                    still_tied.push(start..end);
                }
                start = end;
            }
        }
        tied = still_tied;
    }
    for run in &runs {
        for slot in run.clone() {
            order[slot] = vertex_of_number[number[slot] as usize];
        }
    }
    // Within one primitive only: what two primitives' grids allow between them depends
    // on the pair, so a vertex of another primitive may match nodes this one does not.
    let mut repeats = vec![false; order.len()];
    let uniform = runs.iter().enumerate().filter(|(r, _)| mixed.binary_search(r).is_err()).map(|(_, run)| run);
    for group in uniform.cloned().chain(tied) {
        for slot in group.start + 1..group.end {
            repeats[slot] = order[slot].0 == order[slot - 1].0;
        }
    }
    (GeometricOrder { order, runs, number, repeats }, columns)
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
    deltas: Vec<Vec<OnceLock<[f32; 3]>>>,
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
            deltas: primitives.iter().map(|_| (0..n_targets).map(|_| OnceLock::new()).collect()).collect(),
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

/// How many positions on each side along x [`clear_side`] looks at before leaving a
/// crowd (a mesh flat in x, a column of a quantized grid) to the hash grid.
const ALONE_LOOKS: usize = 8;

/// Whether every position of `slots` (in x order, nearest first) that could be within
/// `within` of `here` in every coordinate is not: they are walked until one lies farther
/// than `within` along x, and false is the answer when [`ALONE_LOOKS`] of them are near
/// along x only.
fn clear_side(slots: impl Iterator<Item = usize>, here: Vec3, within: f32, position: impl Fn(usize) -> Vec3) -> bool {
    for (looked, slot) in slots.enumerate() {
        let d = (position(slot) - here).abs();
        if d.x > within {
            return true;
        }
        if d.max_element() <= within || looked + 1 == ALONE_LOOKS {
            return false;
        }
    }
    true
}

/// Welds the vertices of `primitives`.
pub fn weld(primitives: &[Primitive]) -> Weld {
    weld_sorted(primitives, position_order(primitives))
}

/// [`weld`], given the vertices' [`position_order`] and the deltas of those that share a
/// position (as decoding gathered them). The shortcuts it takes (the module's docs) give
/// the nodes an exhaustive search gives.
pub fn weld_ordered(primitives: &[Primitive], order: PositionOrder, deltas: &SharedDeltas) -> Weld {
    weld_in_chunks(primitives, order, Some(deltas), WELD_CHUNK)
}

/// [`weld`], given the vertices' [`position_order`]: the deltas of the vertices that
/// share a position are gathered from the targets a target per task, in the pass that
/// compares them.
pub fn weld_sorted(primitives: &[Primitive], order: PositionOrder) -> Weld {
    weld_in_chunks(primitives, order, None, WELD_CHUNK)
}

/// Slots one task welds, at least: enough to outweigh a task's cost, few enough that
/// a large mesh keeps every thread busy.
const WELD_CHUNK: usize = 8192;

/// [`weld_ordered`] (or, without `gathered`, [`weld_sorted`]), the sweep cut into chunks
/// of at least `chunk` slots where it can be (the result does not depend on where).
fn weld_in_chunks(
    primitives: &[Primitive],
    order: PositionOrder,
    gathered: Option<&SharedDeltas>,
    chunk: usize,
) -> Weld {
    let chunk = chunk.max(1);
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
    let (GeometricOrder { order, runs, number, repeats }, columns) =
        geometric_order(primitives, order, gathered, n_targets);
    let total: usize = order.len();
    let position = |(p, v): (u32, u32)| primitives[p as usize].positions[v as usize];
    let delta = |(p, v): (u32, u32), number: u32, t: usize| {
        if number == u32::MAX {
            primitives[p as usize].position_delta(t, v as usize)
        } else {
            columns.delta(number, t)
        }
    };
    let close = |a: Vec3, b: Vec3, allow: Vec3| ((a - b).abs() - allow).max_element() <= tolerance;
    let key_of = |p: Vec3| -> [i64; 3] {
        [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
    };
    // Whether vertex `slot` matches the first vertex of `node`: positions, then deltas.
    let matches = |slot: usize, node: u32, nodes: &ChunkNodes| {
        let (mine, theirs) = (order[slot], nodes.first_vertex[node as usize]);
        let (pa, pb) = (mine.0 as usize, theirs.0 as usize);
        // One primitive stores a coordinate on one grid: no allowance.
        let allowance = |a: [f32; 3], b: [f32; 3]| if pa == pb { Vec3::ZERO } else { rounding_allowance(a, b) };
        if !close(position(mine), position(theirs), allowance(grids.positions[pa], grids.positions[pb])) {
            return false;
        }
        // Quantizers round deltas with the positions: where neither primitive's
        // positions lie on a grid, neither's deltas do, and their grids are not looked
        // for (that would read every target).
        let quantized = grids.positions[pa] != [0.0; 3] || grids.positions[pb] != [0.0; 3];
        let their_number = nodes.first_number[node as usize];
        (0..n_targets).all(|t| {
            let allow = if quantized { allowance(grids.delta(pa, t), grids.delta(pb, t)) } else { Vec3::ZERO };
            close(delta(mine, number[slot], t), delta(theirs, their_number, t), allow)
        })
    };
    // No other position within twice the reach in every coordinate (room for rounding):
    // no vertex elsewhere can weld with the vertices of `run`.
    let alone = |run: std::ops::Range<usize>| {
        let (here, within) = (position(order[run.start]), 2.0 * reach);
        let at = |slot: usize| position(order[slot]);
        clear_side((0..run.start).rev(), here, within, at) && clear_side(run.end..total, here, within, at)
    };
    // One sweep over the slots of `chunk`, numbering its nodes from 0.
    let weld_chunk = |chunk: std::ops::Range<usize>, runs: &[std::ops::Range<usize>]| -> ChunkNodes {
        let mut nodes = ChunkNodes {
            of_slot: Vec::with_capacity(chunk.len()),
            first_vertex: Vec::with_capacity(chunk.len()),
            first_number: Vec::with_capacity(chunk.len()),
        };
        let mut heads: CellMap = HashMap::default();
        // Nodes in one cell form a linked list through `next`, newest first; nodes kept
        // out of the grid have `u32::MAX`.
        let mut next: Vec<u32> = Vec::with_capacity(chunk.len());
        let mut runs = runs.iter().peekable();
        let mut start = chunk.start;
        while start < chunk.end {
            let end = match runs.next_if(|r| r.start == start) {
                Some(run) => run.end,
                None => start + 1,
            };
            let alone = alone(start..end);
            let nodes_here = nodes.first_vertex.len() as u32;
            for slot in start..end {
                let found = if repeats[slot] {
                    // A run never spans two chunks, so the slot before is in this one.
                    Some(nodes.of_slot[slot - 1 - chunk.start])
                } else if alone {
                    // Only the nodes this position started can match.
                    (nodes_here..nodes.first_vertex.len() as u32).find(|&node| matches(slot, node, &nodes))
                } else {
                    let pos = position(order[slot]);
                    let (lo, hi) = (key_of(pos - Vec3::splat(reach)), key_of(pos + Vec3::splat(reach)));
                    let mut found: Option<u32> = None;
                    for kx in lo[0]..=hi[0] {
                        for ky in lo[1]..=hi[1] {
                            for kz in lo[2]..=hi[2] {
                                let mut cursor = heads.get(&[kx, ky, kz]).copied();
                                while let Some(node) = cursor {
                                    if found.is_none_or(|f| node < f) && matches(slot, node, &nodes) {
                                        found = Some(node);
                                    }
                                    cursor = next.get(node as usize).copied().filter(|&n| n != u32::MAX);
                                }
                            }
                        }
                    }
                    found
                };
                let node = found.unwrap_or_else(|| {
                    let node = nodes.first_vertex.len() as u32;
                    nodes.first_vertex.push(order[slot]);
                    nodes.first_number.push(number[slot]);
                    next.push(if alone {
                        u32::MAX
                    } else {
                        heads.insert(key_of(position(order[slot])), node).unwrap_or(u32::MAX)
                    });
                    node
                });
                nodes.of_slot.push(node);
            }
            start = end;
        }
        nodes
    };
    // Cut where consecutive positions lie farther apart along x than twice the reach: no
    // vertex on one side can weld with one on the other, so the chunks weld in parallel,
    // and numbering each chunk's nodes after the last chunk's gives a single sweep's.
    let mut cuts = vec![0];
    let mut slot = chunk;
    while slot < total {
        if (position(order[slot]).x - position(order[slot - 1]).x).abs() > 2.0 * reach {
            cuts.push(slot);
            slot += chunk;
        } else {
            slot += 1;
        }
    }
    cuts.push(total);
    let chunks: Vec<(std::ops::Range<usize>, &[std::ops::Range<usize>])> = cuts
        .windows(2)
        .map(|w| {
            let (from, to) = (runs.partition_point(|r| r.start < w[0]), runs.partition_point(|r| r.start < w[1]));
            (w[0]..w[1], &runs[from..to])
        })
        .collect();
    let welded: Vec<ChunkNodes> = chunks.into_par_iter().map(|(range, runs)| weld_chunk(range, runs)).collect();
    let mut node_of_vertex: Vec<Vec<u32>> = primitives.iter().map(|p| vec![0; p.n_vertices()]).collect();
    let mut node_first_vertex = Vec::with_capacity(welded.iter().map(|c| c.first_vertex.len()).sum());
    let mut slots = order.iter();
    for nodes in welded {
        let offset = node_first_vertex.len() as u32;
        // The chunk's own slots first: zipped the other way round, the slot after the
        // chunk would be taken and lost.
        for (&node, &(p, v)) in nodes.of_slot.iter().zip(slots.by_ref()) {
            node_of_vertex[p as usize][v as usize] = offset + node;
        }
        node_first_vertex.extend(nodes.first_vertex);
    }
    Weld { node_of_vertex, node_first_vertex, tolerance }
}

/// The nodes one chunk of a weld made, numbered from 0.
struct ChunkNodes {
    /// Node of each slot of the chunk.
    of_slot: Vec<u32>,
    /// (primitive, vertex) that created each node.
    first_vertex: Vec<(u32, u32)>,
    /// Its flat shared number, or `u32::MAX`.
    first_number: Vec<u32>,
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

    fn prim_with_targets(positions: Vec<Vec3>, targets: Vec<Vec<Vec3>>) -> Primitive {
        let mut p = prim(&[], &[]);
        p.positions = positions;
        p.targets = targets
            .into_iter()
            .map(|deltas| TargetAttributes { position: Some(deltas.into()), ..TargetAttributes::default() })
            .collect();
        p
    }

    /// The weld as documented, by exhaustive search: vertices in geometric order, each
    /// joining the smallest-numbered node whose first vertex it matches.
    fn weld_by_search(primitives: &[Primitive]) -> Vec<Vec<u32>> {
        let tolerance = 1e-6 * bbox_diagonal(primitives);
        let n_targets = primitives[0].targets.len();
        let grids = Grids::new(primitives, n_targets, tolerance);
        let key = |&(p, v): &(u32, u32)| {
            let prim = &primitives[p as usize];
            let mut key = vec![ordered_key(prim.positions[v as usize])];
            key.extend((0..n_targets).map(|t| ordered_key(prim.position_delta(t, v as usize))));
            (key, (p, v))
        };
        let mut order: Vec<(u32, u32)> = primitives
            .iter()
            .enumerate()
            .flat_map(|(p, prim)| (0..prim.n_vertices()).map(move |v| (p as u32, v as u32)))
            .collect();
        order.sort_by_key(key);
        let close = |a: Vec3, b: Vec3, allow: Vec3| ((a - b).abs() - allow).max_element() <= tolerance;
        let mut firsts: Vec<(u32, u32)> = Vec::new();
        let mut node_of: Vec<Vec<u32>> = primitives.iter().map(|p| vec![u32::MAX; p.n_vertices()]).collect();
        for (p, v) in order {
            let found = firsts.iter().position(|&(q, w)| {
                let (a, b) = (&primitives[p as usize], &primitives[q as usize]);
                let allow = |ga: [f32; 3], gb: [f32; 3]| if p == q { Vec3::ZERO } else { rounding_allowance(ga, gb) };
                let quantized = grids.positions[p as usize] != [0.0; 3] || grids.positions[q as usize] != [0.0; 3];
                close(
                    a.positions[v as usize],
                    b.positions[w as usize],
                    allow(grids.positions[p as usize], grids.positions[q as usize]),
                ) && (0..n_targets).all(|t| {
                    let d = if quantized {
                        allow(grids.delta(p as usize, t), grids.delta(q as usize, t))
                    } else {
                        Vec3::ZERO
                    };
                    close(a.position_delta(t, v as usize), b.position_delta(t, w as usize), d)
                })
            });
            node_of[p as usize][v as usize] = found.unwrap_or_else(|| {
                firsts.push((p, v));
                firsts.len() - 1
            }) as u32;
        }
        node_of
    }

    /// A deterministic stream of numbers in [0, 1).
    fn uniform(seed: &mut u64) -> f32 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Two primitives of points on a lattice, with every case the weld tells apart:
    /// seam duplicates, duplicates whose deltas part in one target or differ by noise
    /// within the tolerance, near duplicates inside and just outside the tolerance, and
    /// a crowd that shares one x (a flat side). `grids` puts each primitive's positions
    /// on a grid of its own (a quantized copy).
    fn awkward_primitives(mut seed: u64, grids: Option<[f32; 2]>) -> Vec<Primitive> {
        let tol = 1e-4; // 1e-6 of the diagonal, which the two corners make about 100.
        let mut made: Vec<(usize, Vec3)> = Vec::new();
        for _ in 0..1200 {
            let p = (uniform(&mut seed) * 2.0) as usize;
            let r = uniform(&mut seed);
            let base = if !made.is_empty() && r > 0.55 {
                let near = made[((uniform(&mut seed) * made.len() as f32) as usize).min(made.len() - 1)].1;
                let offset = [0.0, 0.5 * tol, 3.0 * tol][((uniform(&mut seed) * 3.0) as usize).min(2)];
                near + Vec3::new(offset, 0.0, 0.0)
            } else {
                let mut lattice = || (uniform(&mut seed) * 2000.0).floor() * 0.01;
                let x = if r < 0.15 { 0.0 } else { lattice() };
                Vec3::new(x, lattice(), lattice())
            };
            made.push((p, grids.map_or(base, |g| (base / g[p]).round() * g[p])));
        }
        let mut primitives: Vec<(Vec<Vec3>, Vec<Vec<Vec3>>)> =
            (0..2).map(|p| (vec![Vec3::splat([-30.0, 30.0][p])], vec![vec![Vec3::ZERO]; 3])).collect();
        for (p, position) in made {
            primitives[p].0.push(position);
            for (t, deltas) in primitives[p].1.iter_mut().enumerate() {
                let c = uniform(&mut seed);
                deltas.push(match t {
                    0 => Vec3::Y,
                    _ if c < 0.6 => Vec3::ZERO,
                    _ if c < 0.8 => Vec3::new(0.3 * tol, 0.0, 0.0),
                    _ => Vec3::Z,
                });
            }
        }
        primitives.into_iter().map(|(positions, targets)| prim_with_targets(positions, targets)).collect()
    }

    #[test]
    fn the_weld_finds_what_exhaustive_search_finds() {
        for seed in 0..12 {
            for grids in [None, Some([1.0 / 1024.0, 1.0 / 2048.0])] {
                let primitives = awkward_primitives(seed, grids);
                let welded = weld(&primitives);
                let searched = weld_by_search(&primitives);
                assert_eq!(welded.node_of_vertex, searched, "seed {seed}, grids {grids:?}");
                // Cut into chunks of a few slots: the same nodes, whichever cuts it finds.
                // And with the deltas gathered beforehand, as decoding does.
                for chunk in [1, 7, 64] {
                    for gather_first in [false, true] {
                        let order = position_order(&primitives);
                        let deltas = gather_first.then(|| shared_deltas(&primitives, &order));
                        let chunked = weld_in_chunks(&primitives, order, deltas.as_ref(), chunk);
                        let what =
                            format!("seed {seed}, grids {grids:?}, chunks of {chunk}, gathered first: {gather_first}");
                        assert_eq!(chunked.node_of_vertex, searched, "{what}");
                        assert_eq!(chunked.node_first_vertex, welded.node_first_vertex, "{what}");
                    }
                }
                let nodes = welded.node_first_vertex.len();
                let vertices: usize = primitives.iter().map(Primitive::n_vertices).sum();
                // The cases are there: vertices merge, and not all that share a position.
                assert!(nodes < vertices * 9 / 10, "seed {seed}: {nodes} nodes of {vertices} vertices");
            }
        }
    }

    #[test]
    fn the_radix_order_is_the_order_of_whole_keys() {
        let mut seed = 7;
        for (n, spread) in [(0, 1.0), (1, 1.0), (5000, 4.0), (5000, 1e6), (3000, f32::MAX)] {
            // Few distinct coordinates (ties in x, in x and y, in all three), or many
            // spread over the exponents; negatives, zeros of both signs, infinities.
            let mut coordinate = || {
                let u = uniform(&mut seed);
                match (u * 10.0) as u32 {
                    0 => -0.0,
                    1 => f32::INFINITY,
                    2 => f32::NEG_INFINITY,
                    _ => ((uniform(&mut seed) - 0.5) * spread).round(),
                }
            };
            let keys: Vec<[u32; 3]> =
                (0..n).map(|_| ordered_key(Vec3::new(coordinate(), coordinate(), coordinate()))).collect();
            let mut want: Vec<u32> = (0..n as u32).collect();
            want.sort_by_key(|&f| (keys[f as usize], f));
            assert_eq!(sort_by_key_then_flat(&keys), want, "{n} keys spread over {spread}");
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
