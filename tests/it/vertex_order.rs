//! Builds do not depend on the order in which a file lists its vertices and triangles:
//! a copy of a sample with its vertices permuted, some of them duplicated, its
//! triangles shuffled and their corners rotated (what gltfpack does to a mesh, and what
//! any exporter may do) gets the same new targets, vertex by vertex, as the sample
//! itself, with the default falloff (eq. 9 refinement) and with several regions.
//!
//! The bound is 1e-6 of D, the weld tolerance's order; since nodes are numbered by
//! position (docs/method.md §2) the two builds agree bit for bit, which is also checked.

use std::path::Path;

use morphmix::gltf::{accessor, gl, Asset, LoadOptions, SaveOptions};
use serde_json::{json, Value};

use crate::common::assets::{self, args};
use crate::common::validator;

/// A small deterministic generator (xorshift64*), so that each seed is one reordering.
struct Shuffler(u64);

impl Shuffler {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            items.swap(i, self.below(i + 1));
        }
    }
}

/// How one primitive's vertices were reordered: new vertex i is old vertex `source[i]`.
struct Reordered {
    source: Vec<usize>,
}

/// Writes to `out` a copy of `input` in which every primitive of every mesh has its
/// vertices permuted, about one vertex in twenty duplicated (the copy taking some of
/// the original's triangle corners), its triangles shuffled and each triangle's corners
/// rotated (winding kept). Every vertex attribute and target attribute is rewritten as
/// a dense float accessor. Returns the reordering per mesh, per primitive.
fn reordered_copy(input: &Path, out: &Path, seed: u64) -> Vec<Vec<Reordered>> {
    let mut asset = Asset::load(input, &LoadOptions::default()).unwrap();
    let mut rng = Shuffler(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let meshes = asset.array("meshes").to_vec();
    let mut reorderings = Vec::new();
    for (m, mesh) in meshes.iter().enumerate() {
        let mut per_prim = Vec::new();
        for (p, prim) in mesh["primitives"].as_array().unwrap().iter().enumerate() {
            let place = format!("/meshes/{m}/primitives/{p}");
            assert_eq!(prim.get("mode").and_then(Value::as_u64).unwrap_or(4), 4, "{place}: triangles only");
            let n = accessor::info(&asset, prim["attributes"]["POSITION"].as_u64().unwrap() as usize, &place)
                .unwrap()
                .count;
            let indices: Vec<u32> = match prim.get("indices").and_then(Value::as_u64) {
                Some(i) => accessor::read_indices(&asset, i as usize, &place).unwrap(),
                None => (0..n as u32).collect(),
            };
            // Duplicates first (old vertex → its copies), then the permutation.
            let mut source: Vec<usize> = (0..n).collect();
            let copy_of: Vec<Option<usize>> = (0..n)
                .map(|v| {
                    (rng.below(20) == 0).then(|| {
                        source.push(v);
                        source.len() - 1
                    })
                })
                .collect();
            let mut corners: Vec<[u32; 3]> = indices
                .chunks_exact(3)
                .map(|t| {
                    std::array::from_fn(|k| {
                        let v = t[k] as usize;
                        match copy_of[v] {
                            Some(c) if rng.below(2) == 0 => c as u32,
                            _ => v as u32,
                        }
                    })
                })
                .collect();
            let mut order: Vec<usize> = (0..source.len()).collect();
            rng.shuffle(&mut order);
            // order[new] = pre-permutation index; new index of each pre-permutation index:
            let mut new_of = vec![0u32; order.len()];
            for (new, &old) in order.iter().enumerate() {
                new_of[old] = new as u32;
            }
            rng.shuffle(&mut corners);
            let mut new_indices = Vec::with_capacity(indices.len());
            for t in &corners {
                let r = rng.below(3);
                new_indices.extend((0..3).map(|k| new_of[t[(k + r) % 3] as usize]));
            }
            let source: Vec<usize> = order.iter().map(|&o| source[o]).collect();

            let permute = |asset: &mut Asset, acc: usize, is_position: bool| -> usize {
                let (info, flat) = accessor::read_f32(asset, acc, &place).unwrap();
                let c = info.element_type.components();
                assert!(
                    info.component_type == accessor::ComponentType::F32 || info.normalized,
                    "{place}: accessor {acc} is not float-valued"
                );
                let values: Vec<f32> = source.iter().flat_map(|&v| flat[v * c..(v + 1) * c].iter().copied()).collect();
                let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
                let view = asset.append_buffer_view(&bytes, None, Some(gl::ARRAY_BUFFER));
                let mut json = json!({
                    "bufferView": view, "componentType": gl::FLOAT, "count": source.len(),
                    "type": info.element_type.name(),
                });
                if is_position {
                    let (mut lo, mut hi) = (vec![f32::INFINITY; c], vec![f32::NEG_INFINITY; c]);
                    for v in values.chunks_exact(c) {
                        for k in 0..c {
                            lo[k] = lo[k].min(v[k]);
                            hi[k] = hi[k].max(v[k]);
                        }
                    }
                    json["min"] = json!(lo);
                    json["max"] = json!(hi);
                }
                asset.push("accessors", json)
            };
            let mut new_prim = prim.clone();
            for (name, acc) in prim["attributes"].as_object().unwrap() {
                let acc = permute(&mut asset, acc.as_u64().unwrap() as usize, name == "POSITION");
                new_prim["attributes"][name] = json!(acc);
            }
            for (t, target) in prim["targets"].as_array().into_iter().flatten().enumerate() {
                for (name, acc) in target.as_object().unwrap() {
                    let acc = permute(&mut asset, acc.as_u64().unwrap() as usize, name == "POSITION");
                    new_prim["targets"][t][name] = json!(acc);
                }
            }
            let bytes: Vec<u8> = new_indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            let view = asset.append_buffer_view(&bytes, None, Some(gl::ELEMENT_ARRAY_BUFFER));
            let acc = asset.push(
                "accessors",
                json!({"bufferView": view, "componentType": gl::UNSIGNED_INT, "count": new_indices.len(), "type": "SCALAR"}),
            );
            new_prim["indices"] = json!(acc);
            asset.json_mut()["meshes"][m]["primitives"][p] = new_prim;
            per_prim.push(Reordered { source });
        }
        reorderings.push(per_prim);
    }
    morphmix::gltf::save(&asset, out, &SaveOptions::default()).unwrap();
    reorderings
}

/// The POSITION deltas of target `name` of every primitive of mesh `m`.
fn target_deltas(asset: &Asset, m: usize, name: &str) -> Vec<Vec<glam::Vec3>> {
    let mesh = &asset.json()["meshes"][m];
    let names = mesh["extras"]["targetNames"].as_array().expect("targetNames");
    let t = names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no target {name}"));
    mesh["primitives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|prim| {
            accessor::read_vec3(asset, prim["targets"][t]["POSITION"].as_u64().unwrap() as usize, "/test").unwrap()
        })
        .collect()
}

/// The largest difference over every vertex and every new target `names` of mesh 0
/// between the build on the reordered copy and the build on the original; and whether
/// every delta agrees bit for bit.
fn largest_difference(reordered: &Path, plain: &Path, orders: &[Reordered], names: &[&str]) -> (f32, bool) {
    let load = |p: &Path| Asset::load(p, &LoadOptions::default()).unwrap();
    let (r, p) = (load(reordered), load(plain));
    let (mut worst, mut identical) = (0.0f32, true);
    for name in names {
        let (dr, dp) = (target_deltas(&r, 0, name), target_deltas(&p, 0, name));
        for (prim, order) in orders.iter().enumerate() {
            for (i, &v) in order.source.iter().enumerate() {
                let (a, b) = (dr[prim][i], dp[prim][v]);
                worst = worst.max((a - b).length());
                identical &= a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits);
            }
        }
    }
    (worst, identical)
}

fn diameter(path: &Path) -> f32 {
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", "--json", path])).unwrap();
    report["meshes"][0]["diameter"].as_f64().unwrap() as f32
}

/// Builds `recipe` on `input` and on reordered copies of it (one per seed) and checks
/// that the new targets `names` agree vertex by vertex.
fn assert_order_free(input: &Path, recipe: &Path, names: &[&str], seeds: &[u64]) {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.glb");
    assets::morphmix_ok(args!["build", "-q", recipe, "-i", input, "-o", plain]);
    let d = diameter(input);
    for &seed in seeds {
        let copy = dir.path().join(format!("reordered_{seed}.glb"));
        let orders = reordered_copy(input, &copy, seed);
        let out = dir.path().join(format!("out_{seed}.glb"));
        assets::morphmix_ok(args!["build", "-q", recipe, "-i", copy, "-o", out]);
        let (worst, identical) = largest_difference(&out, &plain, &orders[0], names);
        eprintln!(
            "{} seed {seed}: largest delta difference {worst:e} = {:e} D",
            input.file_name().unwrap().to_string_lossy(),
            worst / d
        );
        assert!(worst <= 1e-6 * d, "seed {seed}: deltas differ by {worst} = {} D", worst / d);
        assert!(identical, "seed {seed}: deltas within 1e-6 D but not bit for bit");
        validator::assert_valid(&[&out]);
    }
}

/// Several regions on the sample head, the default falloff: rings by eq. 7, refinement
/// by eq. 9, overlapping regions, a mirror (nearest-node matching) and a grown region.
const HEAD_RECIPE: &str = "version: 1
regions:
  brows: { sphere: { center: [0.0, 0.04, 0.09], radius: 0.045 } }
  leftBrow: { all_of: [ { region: brows }, { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } } ] }
  bothBrows: { mirror: { of: { region: leftBrow } } }
  corner: { sphere: { center: [0.025, -0.045, 0.08], radius: 0.02 } }
  lips: { grow: { of: { box: { min: [-0.035, -0.06, 0.07], max: [0.035, -0.025, 0.12] } }, rings: 1 } }
targets:
  - name: jawOpenSmile
    base: jawOpen
    regions: [ { region: corner, target: mouthSmileLeft } ]
  - name: browsUpSmile
    regions:
      - { region: bothBrows, target: browInnerUp }
      - { region: lips, target: { mouthSmileLeft: 0.5, mouthSmileRight: 0.5, jawOpen: 0.3 } }
      - { region: corner, target: mouthSmileLeft }
";

#[test]
fn reordered_vertices_and_triangles_give_the_same_targets() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("head.yaml");
    std::fs::write(&recipe, HEAD_RECIPE).unwrap();
    assert_order_free(
        &assets::root().join("samples/head_10k.glb"),
        &recipe,
        &["jawOpenSmile", "browsUpSmile"],
        &[1, 2, 3],
    );
}

#[test]
fn the_sample_recipes_do_not_depend_on_vertex_order() {
    // face_portable selects through the face frame (presets, `space: face`) and splits.
    for (recipe, names) in [
        ("scream.yaml", &["scream"][..]),
        ("blend.yaml", &["jawOpenSmileReplace", "jawOpenSmileAdd"]),
        ("face_portable.yaml", &["smirkLeft", "smirkRight", "chinDown", "eyeBlinkLeftSoft"]),
    ] {
        assert_order_free(
            &assets::root().join("samples/head_10k.glb"),
            &assets::root().join("samples").join(recipe),
            names,
            &[4],
        );
    }
}

#[cfg(feature = "shared-assets")]
#[test]
fn ict_does_not_depend_on_vertex_order() {
    assert_order_free(
        &assets::shared("ict-facekit/ict_facekit.glb"),
        &assets::root().join("tests/interop/recipes/ict_facekit.yaml"),
        &["jawOpenMasked", "smileBlinkLeft"],
        &[5],
    );
}
