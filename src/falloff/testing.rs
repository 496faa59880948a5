//! Small graphs and helpers shared by the falloff's unit tests.

use glam::Vec3;

use super::{Curve, CurveShape, FalloffParams, MeshScale, Refine, RingRule};
use crate::mesh::NodeGraph;

pub(crate) fn path(n: u32) -> NodeGraph {
    NodeGraph::from_edges(n as usize, (1..n).map(|i| (i - 1, i)))
}

/// A `w × h` grid triangulated along (x, y)–(x+1, y+1); node id = y·w + x.
pub(crate) fn grid(w: u32, h: u32) -> NodeGraph {
    let id = |x: u32, y: u32| y * w + x;
    let mut edges = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if x + 1 < w {
                edges.push((id(x, y), id(x + 1, y)));
            }
            if y + 1 < h {
                edges.push((id(x, y), id(x, y + 1)));
            }
            if x + 1 < w && y + 1 < h {
                edges.push((id(x, y), id(x + 1, y + 1)));
            }
        }
    }
    NodeGraph::from_edges((w * h) as usize, edges)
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
