//! docs/method.md §7's texture mask, the part that has one right answer: a texel whose
//! centre lies inside a UV triangle holds the barycentric interpolation of the vertex
//! values there, the largest where triangles overlap, and a texel far from every
//! triangle holds 0. The texels between (edge texels that a triangle only overlaps, and
//! the gutter) are left out.

use super::mesh::Mesh;

/// What the reference knows of one texel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texel {
    /// Its centre lies inside a triangle, farther than [`EDGE`] texels from every
    /// triangle's edge: the largest interpolated value over the triangles containing it.
    Inside(f64),
    /// Farther than the gutter from every triangle's bounding box: 0.
    Empty,
    /// An edge or gutter texel.
    Unknown,
}

/// Texel centres this close (in texels) to a triangle's edge count as on it: whether the
/// triangle contains them is decided by the rounding of the rasteriser's arithmetic.
pub const EDGE: f64 = 1e-3;

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// The mask of `values` (one per node) over the triangles of the primitives of `mesh`
/// with TEXCOORD_0 (of material `material` only, when given), on a `size`² texture whose
/// UVs wrap, with a gutter of `gutter` texels.
pub fn rasterise(mesh: &Mesh, material: Option<usize>, values: &[f64], size: usize, gutter: usize) -> Vec<Texel> {
    let s = size as f64;
    let mut inside: Vec<Option<f64>> = vec![None; size * size];
    let mut on_edge = vec![false; size * size];
    let mut near = vec![false; size * size];
    let wrap = |i: i64| i.rem_euclid(size as i64) as usize;
    for (p, prim) in mesh.primitives.iter().enumerate() {
        let Some(uv) = &prim.uv else { continue };
        if material.is_some_and(|m| prim.material != Some(m)) {
            continue;
        }
        assert_eq!(prim.mode, 4, "the reference rasterises triangle lists");
        for t in prim.corners.chunks_exact(3) {
            // Texel space: (u·W, v·H), v down as glTF stores it.
            let q: [[f64; 2]; 3] = std::array::from_fn(|i| [uv[t[i]][0] * s, uv[t[i]][1] * s]);
            let value: [f64; 3] = std::array::from_fn(|i| values[mesh.node_of[p][t[i]]]);
            let lo = [q[0][0].min(q[1][0]).min(q[2][0]), q[0][1].min(q[1][1]).min(q[2][1])];
            let hi = [q[0][0].max(q[1][0]).max(q[2][0]), q[0][1].max(q[1][1]).max(q[2][1])];
            let g = gutter as i64 + 1;
            for y in lo[1].floor() as i64 - g..=hi[1].floor() as i64 + g {
                for x in lo[0].floor() as i64 - g..=hi[0].floor() as i64 + g {
                    near[wrap(y) * size + wrap(x)] = true;
                }
            }
            let area = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]);
            for y in lo[1].floor() as i64 - 1..=hi[1].floor() as i64 + 1 {
                for x in lo[0].floor() as i64 - 1..=hi[0].floor() as i64 + 1 {
                    let c = [x as f64 + 0.5, y as f64 + 0.5];
                    let texel = wrap(y) * size + wrap(x);
                    if (0..3).any(|i| segment_distance(c, q[i], q[(i + 1) % 3]) <= EDGE) {
                        on_edge[texel] = true;
                        continue;
                    }
                    if area == 0.0 {
                        continue;
                    }
                    // Barycentric coordinates of the centre.
                    let l1 = ((c[0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[2][0] - q[0][0]) * (c[1] - q[0][1])) / area;
                    let l2 = ((q[1][0] - q[0][0]) * (c[1] - q[0][1]) - (c[0] - q[0][0]) * (q[1][1] - q[0][1])) / area;
                    let l0 = 1.0 - l1 - l2;
                    if l0 > 0.0 && l1 > 0.0 && l2 > 0.0 {
                        let v = l0 * value[0] + l1 * value[1] + l2 * value[2];
                        inside[texel] = Some(inside[texel].map_or(v, |w: f64| w.max(v)));
                    }
                }
            }
        }
    }
    (0..size * size)
        .map(|i| match (inside[i], on_edge[i], near[i]) {
            (Some(v), false, _) => Texel::Inside(v),
            (None, _, false) => Texel::Empty,
            _ => Texel::Unknown,
        })
        .collect()
}
