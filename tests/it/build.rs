//! `build` end to end: recipes on the bundled samples and (with `--features
//! shared-assets`) on the third-party assets. Outputs pass the Khronos validator, carry
//! the new target under its name on every primitive, and the composite keeps the
//! guarantees of docs/method.md §5: the target exactly inside a selection, the base exactly where
//! every weight is 0.

use std::path::{Path, PathBuf};

use crate::common::assets::{self, args};
use crate::common::validator;
use glam::Vec3;
use morphmix::build::{self, RecipeSource};
use morphmix::gltf::{accessor, Asset, LoadOptions};
use morphmix::mesh::MeshModel;
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

fn load(path: &Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn sample(name: &str) -> PathBuf {
    assets::root().join("samples").join(name)
}

/// Runs `morphmix build` and checks the output: it validates, every primitive of the
/// mesh has the same target count, the names list has that length and ends with
/// `new_names`, and the old targets keep their accessors.
fn build_and_check(input: &Path, recipe: &Path, out: &Path, mesh: usize, new_names: &[&str]) -> Asset {
    let before = load(input);
    assets::morphmix_ok(args!["build", recipe, "-i", input, "-o", out]);
    let after = load(out);
    let m_before = &before.json()["meshes"][mesh];
    let m_after = &after.json()["meshes"][mesh];
    let n_old = m_before["primitives"][0]["targets"].as_array().map_or(0, Vec::len);
    let n_new = n_old + new_names.len();
    for (p, prim) in m_after["primitives"].as_array().unwrap().iter().enumerate() {
        let targets = prim["targets"].as_array().unwrap();
        assert_eq!(targets.len(), n_new, "primitive {p} target count");
        assert_eq!(
            &targets[..n_old],
            &m_before["primitives"][p]["targets"].as_array().unwrap()[..],
            "old targets unchanged"
        );
        if let Some(names) = prim.pointer("/extras/targetNames") {
            assert_eq!(names.as_array().unwrap().len(), n_new, "primitive {p} extras names");
        }
    }
    let names = m_after["extras"]["targetNames"].as_array().expect("mesh.extras.targetNames");
    assert_eq!(names.len(), n_new);
    for (i, n) in new_names.iter().enumerate() {
        assert_eq!(names[n_old + i], *n);
    }
    if let Some(w) = m_after.get("weights") {
        assert_eq!(w.as_array().unwrap().len(), n_new, "mesh.weights grows");
    }
    if let Some(reports) = validator::validate(&[out]) {
        let r = &reports[0];
        assert_eq!(r.errors, 0, "{}: {:?}", out.display(), r.messages);
        // No new warnings: compare against the input's own warnings.
        let input_warnings = validator::validate(&[input]).map_or(0, |v| v[0].warnings);
        assert!(r.warnings <= input_warnings, "{}: new validator warnings {:?}", out.display(), r.messages);
    }
    after
}

fn target_deltas(asset: &Asset, mesh: usize, prim: usize, target: usize) -> Vec<Vec3> {
    let index =
        asset.json()["meshes"][mesh]["primitives"][prim]["targets"][target]["POSITION"].as_u64().unwrap() as usize;
    accessor::read_vec3(asset, index, "test").unwrap()
}

#[test]
fn scream_keeps_the_target_inside_and_the_base_outside() {
    let asset = load(&sample("head_10k.glb"));
    let recipe_path = sample("scream.yaml");
    let text = std::fs::read_to_string(&recipe_path).unwrap();
    let recipe = parse_recipe(&text, Format::Yaml, "scream.yaml").unwrap();
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "scream.yaml" }, &Textures::new()).unwrap();
    let planned = &plan.targets[0];
    let model: &MeshModel = plan.model(planned.mesh).unwrap();
    let (yawn, disgust) = (model.find_target("yawn").unwrap(), model.find_target("disgust").unwrap());
    let weights = &planned.regions[0].weights;
    let (mut inside, mut outside, mut between) = (0, 0, 0);
    for (p, prim) in model.primitives().iter().enumerate() {
        for v in 0..prim.n_vertices() {
            let w = weights[model.node_of_vertex()[p][v] as usize];
            assert!((0.0..=1.0).contains(&w), "weight {w} out of [0, 1]");
            let got = planned.deltas[p].position[v];
            if w == 1.0 {
                assert_eq!(got, prim.position_delta(disgust, v), "inside the selection: exactly the target");
                inside += 1;
            } else if w == 0.0 {
                assert_eq!(got, prim.position_delta(yawn, v), "untouched: exactly the base");
                outside += 1;
            } else {
                between += 1;
            }
        }
    }
    assert!(inside > 0 && outside > 0 && between > 0, "{inside} inside, {outside} outside, {between} in the falloff");

    // Written and read back, the new target holds the planned deltas to the bit.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scream.glb");
    let after = build_and_check(&sample("head_10k.glb"), &recipe_path, &out, 0, &["scream"]);
    let new_index = model.n_targets();
    for p in 0..model.primitives().len() {
        assert_eq!(target_deltas(&after, 0, p, new_index), planned.deltas[p].position);
    }
    // The mask attribute the recipe asks for.
    let attrs = &after.json()["meshes"][0]["primitives"][0]["attributes"];
    assert!(attrs.get("_MASK_scream_mouth").is_some(), "mask attribute written: {attrs}");
    // The weights animation got a zero column for the new target.
    let sampler = &after.json()["animations"][0]["samplers"][0];
    let out_acc = accessor::info(&after, sampler["output"].as_u64().unwrap() as usize, "t").unwrap();
    let keys = accessor::info(&after, sampler["input"].as_u64().unwrap() as usize, "t").unwrap().count;
    assert_eq!(out_acc.count, keys * (new_index + 1));
}

#[test]
fn every_sample_recipe_builds_on_both_heads() {
    let dir = tempfile::tempdir().unwrap();
    let recipes = [
        ("scream.yaml", vec!["scream"]),
        ("brows_and_mouth.yaml", vec!["rightBrowUpSmile", "browsUpSmile"]),
        ("blink_split.yaml", vec!["surpriseLeft", "surpriseRight", "mouthPuckerLeft", "mouthPuckerRight"]),
    ];
    for head in ["head_10k.glb", "head_100k.glb"] {
        for (recipe, names) in &recipes {
            let out = dir.path().join(format!("{head}.{recipe}.glb"));
            build_and_check(&sample(head), &sample(recipe), &out, 0, names);
        }
    }
}

#[test]
fn left_right_split_adds_up_to_the_symmetric_shape_away_from_the_midline() {
    let asset = load(&sample("head_10k.glb"));
    let text = std::fs::read_to_string(sample("blink_split.yaml")).unwrap();
    let recipe = parse_recipe(&text, Format::Yaml, "blink_split.yaml").unwrap();
    let plan =
        build::plan(&asset, RecipeSource { recipe: &recipe, name: "blink_split.yaml" }, &Textures::new()).unwrap();
    let (left, right) = (&plan.targets[0], &plan.targets[1]);
    let model = plan.model(0).unwrap();
    let surprise = model.find_target("surprise").unwrap();
    let prim = &model.primitives()[0];
    let mut checked = 0;
    for v in 0..prim.n_vertices() {
        let x = prim.positions[v].x;
        let (l, r) = (left.deltas[0].position[v], right.deltas[0].position[v]);
        if x > 0.03 {
            assert_eq!(l, prim.position_delta(surprise, v));
            assert_eq!(r, Vec3::ZERO);
            checked += 1;
        } else if x < -0.03 {
            assert_eq!(r, prim.position_delta(surprise, v));
            assert_eq!(l, Vec3::ZERO);
        }
    }
    assert!(checked > 100);
}

#[test]
fn falloff_runs_across_the_uv_seam() {
    // A region on the back of the head, where the longitude seam runs (x = 0, z < 0).
    // Without welding the rings would stop at the seam and the falloff would be
    // one-sided; welded, it is mirror-symmetric across it.
    let asset = load(&sample("head_10k.glb"));
    let recipe_text = r#"
version: 1
regions:
  back: { sphere: { center: [0.0, 0.02, -0.1], radius: 0.03 } }
targets:
  - name: backPuff
    regions: [ { region: back, target: cheekPuff, falloff: { rings: { fixed: 6 }, refine: none } } ]
"#;
    let recipe = parse_recipe(recipe_text, Format::Yaml, "seam.yaml").unwrap();
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "seam.yaml" }, &Textures::new()).unwrap();
    let model = plan.model(0).unwrap();
    let weights = &plan.targets[0].regions[0].weights;
    let nodes = model.neutral_positions();
    // The seam really is there: vertices at one position with different UVs weld.
    let prim = &model.primitives()[0];
    let n_seam = (0..prim.n_vertices()).filter(|&v| prim.positions[v].x == 0.0 && prim.positions[v].z < -0.05).count();
    let seam_nodes: std::collections::BTreeSet<u32> = (0..prim.n_vertices())
        .filter(|&v| prim.positions[v].x == 0.0 && prim.positions[v].z < -0.05)
        .map(|v| model.node_of_vertex()[0][v])
        .collect();
    assert!(seam_nodes.len() < n_seam, "seam vertices weld in pairs ({n_seam} vertices, {} nodes)", seam_nodes.len());
    let mut pairs = 0;
    for (i, p) in nodes.iter().enumerate() {
        if weights[i] > 0.0 && weights[i] < 1.0 && p.x > 1e-4 {
            let mirrored = Vec3::new(-p.x, p.y, p.z);
            let j = nodes
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.distance(mirrored).total_cmp(&b.1.distance(mirrored)))
                .unwrap()
                .0;
            assert!(nodes[j].distance(mirrored) < 1e-5, "the head is mirror-symmetric");
            assert!(
                (weights[i] - weights[j]).abs() < 1e-6,
                "weight {} at {p} but {} at its mirror image",
                weights[i],
                weights[j]
            );
            pairs += 1;
        }
    }
    assert!(pairs > 20, "{pairs} falloff nodes compared");
}

#[cfg(feature = "shared-assets")]
mod shared {
    use super::*;
    use serde_json::Value;

    fn write_recipe(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("recipe.yaml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn ict_head_mouth_from_jaw_open() {
        let dir = tempfile::tempdir().unwrap();
        let recipe = write_recipe(dir.path(), "version: 1\nregions:\n  mouth: { moving: { target: jawOpen, min_relative: 0.03 } }\n  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }\ntargets:\n  - { name: jawOpenMasked, regions: [ { region: mouth, target: jawOpen } ] }\n  - { name: smileLeftHalf, regions: [ { region: left, target: mouthSmile_L } ] }\nmasks:\n  - { of: jawOpenMasked, attribute: COLOR }\n");
        let out = dir.path().join("ict.glb");
        build_and_check(
            &assets::shared("ict-facekit/ict_facekit.glb"),
            &recipe,
            &out,
            0,
            &["jawOpenMasked", "smileLeftHalf"],
        );
    }

    #[test]
    fn morph_primitives_test_two_primitives() {
        let dir = tempfile::tempdir().unwrap();
        let recipe = write_recipe(dir.path(), "version: 1\nregions:\n  half: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }\ntargets:\n  - { name: halfMorph, regions: [ { region: half, target: '#0' } ] }\n");
        for input in
            ["khr-morph-primitives-test/MorphPrimitivesTest.glb", "khr-morph-primitives-test/MorphPrimitivesTest.gltf"]
        {
            let out = dir.path().join("prims.gltf");
            build_and_check(&assets::shared(input), &recipe, &out, 0, &["halfMorph"]);
        }
    }

    #[test]
    fn animated_morph_cube_keeps_its_animation_and_tangents() {
        let dir = tempfile::tempdir().unwrap();
        let recipe = write_recipe(dir.path(), "version: 1\nregions:\n  top: { half_space: { point: [0, 0, 0], normal: [0, 1, 0] } }\ntargets:\n  - { name: thinTop, regions: [ { region: top, target: '#0' } ] }\n");
        let out = dir.path().join("cube.glb");
        let after = build_and_check(
            &assets::shared("khr-animated-morph-cube/AnimatedMorphCube.gltf"),
            &recipe,
            &out,
            0,
            &["thinTop"],
        );
        let new_target = &after.json()["meshes"][0]["primitives"][0]["targets"][2];
        assert!(new_target.get("TANGENT").is_some() && new_target.get("NORMAL").is_some(), "{new_target}");
        let names = &after.json()["meshes"][0]["extras"]["targetNames"];
        assert_eq!(names, &serde_json::json!(["target_0", "target_1", "thinTop"]));
        let sampler = &after.json()["animations"][0]["samplers"][0];
        let out_acc = accessor::info(&after, sampler["output"].as_u64().unwrap() as usize, "t").unwrap();
        assert_eq!(out_acc.count, 127 * 3);
    }

    #[test]
    fn vrm_avatars_keep_their_extension_and_target_indices() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [("vrm/catbot.vrm", "A", 0usize), ("vrm/cool_loops.vrm", "blendShape1.vrc_v_aa", 0usize)];
        for (input, target, mesh) in cases {
            let recipe = write_recipe(dir.path(), &format!("version: 1\nregions:\n  left: {{ half_space: {{ point: [0, 0, 0], normal: [1, 0, 0] }} }}\ntargets:\n  - {{ name: {target}_L, regions: [ {{ region: left, target: '{target}' }} ] }}\n"));
            let src = assets::shared(input);
            let out = dir.path().join("avatar.vrm");
            let before = load(&src);
            let face_mesh = before
                .array("meshes")
                .iter()
                .position(|m| m.pointer("/primitives/0/targets").is_some())
                .unwrap_or(mesh);
            let after = build_and_check(&src, &recipe, &out, face_mesh, &[&format!("{target}_L")]);
            // The extension is as it was, plus the new target's blend shape group at the
            // end (docs/method.md §6).
            let mut vrm = after.json()["extensions"]["VRM"].clone();
            let groups = vrm.pointer_mut("/blendShapeMaster/blendShapeGroups").and_then(Value::as_array_mut).unwrap();
            let added = groups.pop().unwrap();
            assert_eq!(added["name"], format!("{target}_L"), "{input}: the new target is registered");
            assert_eq!(before.json()["extensions"]["VRM"], vrm, "{input}: VRM extension otherwise intact");
            let prim_names = after.json()["meshes"][face_mesh]["primitives"][0]
                .pointer("/extras/targetNames")
                .and_then(Value::as_array)
                .map(Vec::len);
            let n = after.json()["meshes"][face_mesh]["primitives"][0]["targets"].as_array().unwrap().len();
            assert_eq!(prim_names, Some(n), "{input}: primitive extras names updated");
        }
    }
}
