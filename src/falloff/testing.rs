//! Small graphs and helpers shared by the falloff's unit tests.

use glam::Vec3;

use super::{Curve, CurveShape, FalloffParams, MeshScale, Refine, RingRule};
use crate::mesh::NodeGraph;

pub(crate) fn path(n: u32) -> NodeGraph {
    NodeGraph::from_edges(n as usize, (1..n).map(|i| (i - 1, i)))
}

/// A `w × h` grid (w, h ≥ 2) triangulated along (x, y)–(x+1, y+1); node id = y·w + x.
/// Built from its triangles, as a mesh's graph is, so that a grid of more than 4096
/// triangles is built in pieces when the pool has several threads.
pub(crate) fn grid(w: u32, h: u32) -> NodeGraph {
    assert!(w >= 2 && h >= 2, "a {w} × {h} grid has no triangles");
    let id = |x: u32, y: u32| y * w + x;
    let triangles: Vec<[u32; 3]> = (0..h - 1)
        .flat_map(|y| (0..w - 1).map(move |x| (x, y)))
        .flat_map(|(x, y)| [[id(x, y), id(x + 1, y), id(x + 1, y + 1)], [id(x, y), id(x + 1, y + 1), id(x, y + 1)]])
        .collect();
    let nodes: Vec<u32> = (0..w * h).collect();
    NodeGraph::from_triangles((w * h) as usize, &[(&triangles, &nodes)])
}

/// The neighbours of node `v` of [`grid`]`(w, h)`, from its coordinates alone: the six
/// steps (±1, 0), (0, ±1) and ±(1, 1) that stay on the grid. An oracle that does not
/// read the graph.
pub(crate) fn grid_neighbours(w: u32, h: u32, v: u32) -> impl Iterator<Item = u32> {
    let (x, y) = ((v % w) as i64, (v / w) as i64);
    [(-1, 0), (1, 0), (0, -1), (0, 1), (1, 1), (-1, -1)].into_iter().filter_map(move |(dx, dy)| {
        let (nx, ny) = (x + dx, y + dy);
        ((0..i64::from(w)).contains(&nx) && (0..i64::from(h)).contains(&ny)).then(|| (ny * i64::from(w) + nx) as u32)
    })
}

pub(crate) fn along_x(n: u32) -> Vec<Vec3> {
    (0..n).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect()
}

pub(crate) fn select(n: u32, nodes: &[u32]) -> Vec<bool> {
    (0..n).map(|v| nodes.contains(&v)).collect()
}

pub(crate) fn params(rings: RingRule, curve: CurveShape, refine: Refine) -> FalloffParams {
    FalloffParams { rings, curve: Curve::pure(curve), refine, ..FalloffParams::default() }
}

pub(crate) fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6
}

pub(crate) fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// D and a triangle count whose σ(τ) is `sigma`.
pub(crate) fn at(diameter: f32, sigma: u32) -> MeshScale {
    MeshScale { diameter, triangles: (sigma as usize).saturating_sub(1) * 10_000 }
}
