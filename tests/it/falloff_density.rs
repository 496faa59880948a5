//! The falloff should not depend on how finely the head is tessellated: the same recipe
//! on `samples/head_10k.glb` and `samples/head_100k.glb` (one surface, about 9× the
//! triangles), with the 100k head's weights sampled at each 10k node's position (the
//! nearest point of the 100k surface, interpolated barycentrically) and compared there.
//! With `rings: geodesic` they agree within 0.05 at the 95th percentile over the 10k
//! head's nodes; with `rings: paper`, whose σ grows in steps with τ while edges shrink
//! only as 1/√τ, they do not (docs/method.md §10 quotes both).
//!
//! Over the falloff zone alone (nodes where either head gives a weight that is not 0 and
//! not both 1), geodesic still differs by up to 0.1 at p95, a quarter of paper's: where d
//! changes quickly along the border, the two heads' border nodes sample it at different
//! places, and the reach steps by h where ⌊1 + d/(D·10⁻²)⌋ steps. Both numbers are
//! asserted. Selections whose own border is a coarse edge away from the fine one (a small
//! sphere, say) differ more under every rule, so the recipe splits at the symmetry plane,
//! where both heads have a column of nodes, and uses one sphere as wide as the jaw's
//! reach.
use glam::Vec3;
use morphmix::build::{self, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::mesh::MeshModel;
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

use crate::common::assets;

const RECIPE: &str = "version: 1
mesh: Head
regions:
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
targets:
  - { name: surprise, regions: [ { region: left, target: surprise, falloff: FALLOFF } ] }
  - { name: jaw, regions: [ { region: left, target: jawOpen, falloff: FALLOFF } ] }
  - { name: pucker, regions: [ { region: left, target: mouthPucker, falloff: FALLOFF } ] }
  - { name: mouth, regions: [ { region: mouth, target: jawOpen, falloff: FALLOFF } ] }
";

/// (mesh model, node weights per recipe target) of one head under one falloff.
fn weights(file: &str, falloff: &str) -> (MeshModel, Vec<Vec<f32>>) {
    let asset = Asset::load(&assets::root().join(file), &LoadOptions::default()).unwrap();
    let text = RECIPE.replace("FALLOFF", falloff);
    let recipe = parse_recipe(&text, Format::Yaml, "density.yaml").unwrap();
    let mut plan =
        build::plan(&asset, RecipeSource { recipe: &recipe, name: "density.yaml" }, &Textures::new()).unwrap();
    let weights = plan.targets.iter_mut().map(|t| std::mem::take(&mut t.regions[0].weights)).collect();
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).unwrap();
    (model, weights)
}

/// The closest point of triangle abc to p, as barycentric coordinates (Ericson,
/// *Real-Time Collision Detection*, §5.1.5).
fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

/// The fine surface as node triangles, bucketed by centroid in a uniform grid.
struct Surface {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    cell: f32,
    buckets: std::collections::HashMap<[i32; 3], Vec<u32>>,
}

impl Surface {
    fn new(model: &MeshModel) -> Surface {
        let positions = model.neutral_positions();
        let mut triangles = Vec::new();
        for (prim, nodes) in model.primitives().iter().zip(model.node_of_vertex()) {
            triangles.extend(prim.triangles.iter().map(|t| t.map(|v| nodes[v as usize])));
        }
        let cell = 0.01; // metres: a few 100k edges
        let mut buckets: std::collections::HashMap<[i32; 3], Vec<u32>> = Default::default();
        let key = |p: Vec3| (p / cell).floor().to_array().map(|x| x as i32);
        for (i, t) in triangles.iter().enumerate() {
            let centroid = t.iter().map(|&n| positions[n as usize]).sum::<Vec3>() / 3.0;
            buckets.entry(key(centroid)).or_default().push(i as u32);
        }
        Surface { positions, triangles, cell, buckets }
    }

    /// `values` (per fine node) interpolated at the fine surface's point nearest `p`.
    fn sample(&self, p: Vec3, values: &[f32]) -> f32 {
        let k = (p / self.cell).floor().to_array().map(|x| x as i32);
        let mut best = (f32::INFINITY, 0.0);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = self.buckets.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else { continue };
                    for &t in list {
                        let [a, b, c] = self.triangles[t as usize];
                        let (pa, pb, pc) =
                            (self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]);
                        let [u, v, w] = closest_on_triangle(p, pa, pb, pc);
                        let d = p.distance(u * pa + v * pb + w * pc);
                        if d < best.0 {
                            best = (d, u * values[a as usize] + v * values[b as usize] + w * values[c as usize]);
                        }
                    }
                }
            }
        }
        best.1
    }
}

/// The 95th percentile (nearest rank) of `values`.
fn p95(mut values: Vec<f32>) -> f32 {
    assert!(values.len() > 50, "{} compared nodes", values.len());
    values.sort_by(f32::total_cmp);
    values[(values.len() * 95).div_ceil(100) - 1]
}

/// Per recipe target: (p95 of |w_10k − w_100k| over every 10k node, the same over the
/// falloff zone).
fn p95_differences(falloff: &str) -> Vec<(f32, f32)> {
    let (coarse, coarse_w) = weights("samples/head_10k.glb", falloff);
    let (fine, fine_w) = weights("samples/head_100k.glb", falloff);
    let surface = Surface::new(&fine);
    let at = coarse.neutral_positions();
    coarse_w
        .iter()
        .zip(&fine_w)
        .map(|(w10, w100)| {
            let pairs: Vec<(f32, f32)> = at.iter().zip(w10).map(|(&p, &a)| (a, surface.sample(p, w100))).collect();
            let all = pairs.iter().map(|(a, b)| (a - b).abs()).collect();
            let in_falloff = |&(a, b): &(f32, f32)| (a > 0.0 || b > 0.0) && !(a == 1.0 && b == 1.0);
            let zone = pairs.iter().filter(|p| in_falloff(p)).map(|(a, b)| (a - b).abs()).collect();
            (p95(all), p95(zone))
        })
        .collect()
}

#[test]
fn geodesic_reach_does_not_depend_on_tessellation_and_paper_rings_do() {
    let geodesic = p95_differences("{ rings: geodesic, curve: sine, refine: none }");
    let paper = p95_differences("{ rings: paper, curve: sine, refine: none }");
    // Per target: (all nodes, falloff zone), geodesic then paper.
    let table: Vec<_> = geodesic.iter().zip(&paper).collect();
    for (i, ((g_all, g_zone), (p_all, p_zone))) in table.iter().enumerate() {
        assert!(*g_all <= 0.05, "target {i}: geodesic p95 {g_all} over all nodes; {table:?}");
        assert!(*p_all > 0.05, "target {i}: paper p95 {p_all} over all nodes; {table:?}");
        assert!(
            *g_zone <= 0.1 && g_zone * 3.0 < *p_zone,
            "target {i}: falloff zone {g_zone} vs paper {p_zone}; {table:?}"
        );
    }
}
