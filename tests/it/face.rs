//! The face (docs/method.md §11): the frame on the procedural heads (and, with
//! `--features shared-assets`, the ICT head) is the x = 0 plane they are built
//! symmetric about; presets, `space: face` and splits select and move the same nodes on
//! a copy of a head moved, rotated and scaled out of glTF's conventions; split halves
//! add up to their target.

use std::path::Path;

use glam::{Mat3, Quat, Vec3};
use morphmix::build::{self, Plan, RecipeSource};
use morphmix::face::{preset_nodes, Face, PRESET_NAMES};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::mesh::MeshModel;
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::{scene_transform, Textures};
use serde_json::{json, Value};

use crate::common::assets::{morphmix_ok, root};
use crate::common::validator::assert_valid;

fn load(path: &Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn face_of(asset: &Asset, mesh: usize) -> (MeshModel, Face) {
    let model = MeshModel::build(asset, mesh, &mut Vec::new()).unwrap();
    let face = Face::build(&model, scene_transform(asset, mesh));
    (model, face)
}

/// The mid-plane is x = 0 within 1° and 1e-3 of D, and its normal points to +X (the
/// character's left on these heads).
#[track_caller]
fn assert_symmetric_frame(face: &Face, what: &str) {
    let f = &face.frame;
    let angle = f.left.dot(Vec3::X).abs().min(1.0).acos().to_degrees();
    assert!(angle < 1.0, "{what}: mid-plane normal {} is {angle}° from ±X", f.left);
    assert!(f.left.x > 0.0, "{what}: left {} should point to +X", f.left);
    // The plane passes through the origin; its distance from x = 0 at the face.
    let offset = f.origin.dot(f.left) / f.left.x;
    assert!(offset.abs() <= 1e-3 * f.diameter, "{what}: plane at x = {offset}, D = {}", f.diameter);
    assert!(f.up.y > 0.9 && f.forward.z > 0.9, "{what}: up {} forward {}", f.up, f.forward);
    assert!(f.mirror.median < 1e-4, "{what}: mirror match {:?}", f.mirror);
    assert!(!f.left_handed, "{what}");
}

#[test]
fn the_frame_of_the_procedural_heads_is_their_plane_of_symmetry() {
    for name in ["head_10k.glb", "head_100k.glb"] {
        let asset = load(&root().join("samples").join(name));
        let (_, face) = face_of(&asset, 0);
        assert_symmetric_frame(&face, name);
    }
}

/// What a preset must hold on a head whose left is +X: `mouth` holds the node each of
/// jawOpen and mouthSmile* moves most and nothing above the eyes; `leftBrow` lies left
/// of the mid-plane, `rightBrow` right of it.
#[track_caller]
fn assert_presets_in_place(model: &MeshModel, face: &Face, smiles: &[&str], what: &str) {
    let mouth = preset_nodes(face, "mouth").unwrap();
    let neutral = model.neutral_positions();
    for name in smiles.iter().chain(&["jawOpen"]) {
        let t = model.find_target(name).unwrap_or_else(|| panic!("{what}: no {name}"));
        let moved = model.expression_positions(&morphmix::mesh::Expression::target(t));
        let most = (0..neutral.len())
            .max_by(|&a, &b| moved[a].distance(neutral[a]).total_cmp(&moved[b].distance(neutral[b])))
            .unwrap();
        assert!(mouth[most], "{what}: mouth lacks node {most}, where {name} moves most");
    }
    let eye_level = face.frame.origin + face.frame.up * (0.5 * face.frame.unit);
    let above = (0..neutral.len()).filter(|&n| mouth[n] && (neutral[n] - eye_level).dot(face.frame.up) > 0.0).count();
    assert_eq!(above, 0, "{what}: mouth nodes above the eyes");
    let tolerance = 1e-4 * face.frame.unit;
    for (preset, sign) in [("leftBrow", 1.0), ("rightBrow", -1.0), ("leftEye", 1.0), ("rightEye", -1.0)] {
        let nodes = preset_nodes(face, preset).unwrap();
        let wrong = (0..neutral.len()).filter(|&n| nodes[n] && sign * neutral[n].x < -tolerance).count();
        assert!(nodes.iter().any(|&x| x), "{what}: {preset} is empty");
        assert_eq!(wrong, 0, "{what}: {preset} has nodes on the other side");
    }
}

#[test]
fn presets_on_the_procedural_head_are_where_they_should_be() {
    let asset = load(&root().join("samples/head_10k.glb"));
    let (model, face) = face_of(&asset, 0);
    assert_presets_in_place(&model, &face, &["mouthSmileLeft", "mouthSmileRight"], "head_10k");
    // The head has no noseSneer: the preset says what it looked for.
    let err = preset_nodes(&face, "nose").unwrap_err().to_string();
    assert!(err.contains("noseSneer"), "{err}");
}

/// `f(p)` for every VEC3 float element of accessor `a` (dense and sparse values),
/// each byte range once.
fn map_vec3(json: &Value, bin: &mut [u8], a: usize, done: &mut Vec<usize>, f: &dyn Fn(Vec3) -> Vec3) {
    let acc = &json["accessors"][a];
    let view_start = |view: &Value| -> (usize, usize) {
        let v = &json["bufferViews"][view.as_u64().unwrap() as usize];
        (v["byteOffset"].as_u64().unwrap_or(0) as usize, v["byteStride"].as_u64().unwrap_or(12) as usize)
    };
    let count = acc["count"].as_u64().unwrap() as usize;
    let mut runs = Vec::new();
    if let Some(view) = acc.get("bufferView") {
        let (start, stride) = view_start(view);
        runs.push((start + acc["byteOffset"].as_u64().unwrap_or(0) as usize, stride, count));
    }
    if let Some(sparse) = acc.get("sparse") {
        let (start, _) = view_start(&sparse["values"]["bufferView"]);
        let at = start + sparse["values"]["byteOffset"].as_u64().unwrap_or(0) as usize;
        runs.push((at, 12, sparse["count"].as_u64().unwrap() as usize));
    }
    for (start, stride, n) in runs {
        if done.contains(&start) {
            continue;
        }
        done.push(start);
        for i in 0..n {
            let o = start + i * stride;
            let read = |k: usize| f32::from_le_bytes(bin[o + 4 * k..o + 4 * k + 4].try_into().unwrap());
            let q = f(Vec3::new(read(0), read(1), read(2)));
            for (k, x) in q.to_array().into_iter().enumerate() {
                bin[o + 4 * k..o + 4 * k + 4].copy_from_slice(&x.to_le_bytes());
            }
        }
    }
}

const SCALE: f32 = 100.0;

/// Vertex data rotated so −Z is up (−90° about X).
fn data_rotation() -> Mat3 {
    Mat3::from_rotation_x(-std::f32::consts::FRAC_PI_2)
}

/// A copy of a GLB with its mesh data rotated so −Z is up, scaled ×100 and translated,
/// shown under a node rotated 180° about Y.
fn transformed_copy(path: &Path) -> Asset {
    let bytes = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    let mut bin = bytes[bin_start..].to_vec();
    let r = data_rotation();
    let shift = Vec3::new(0.3, -1.2, 0.5) * SCALE;
    let mut done = Vec::new();
    let prims = json["meshes"][0]["primitives"].as_array().unwrap().clone();
    for prim in &prims {
        let at = |v: &Value| v.as_u64().map(|a| a as usize);
        if let Some(a) = at(&prim["attributes"]["POSITION"]) {
            map_vec3(&json, &mut bin, a, &mut done, &|p| r * p * SCALE + shift);
            let acc = &mut json["accessors"][a];
            acc.as_object_mut().unwrap().remove("min");
            acc.as_object_mut().unwrap().remove("max");
        }
        if let Some(a) = at(&prim["attributes"]["NORMAL"]) {
            map_vec3(&json, &mut bin, a, &mut done, &|n| r * n);
        }
        for target in prim["targets"].as_array().into_iter().flatten() {
            if let Some(a) = at(&target["POSITION"]) {
                map_vec3(&json, &mut bin, a, &mut done, &|d| r * d * SCALE);
            }
            if let Some(a) = at(&target["NORMAL"]) {
                map_vec3(&json, &mut bin, a, &mut done, &|d| r * d);
            }
        }
    }
    json["nodes"][0]["rotation"] = json!([0.0, 1.0, 0.0, 0.0]);
    // The min/max of the targets' POSITION no longer hold; the copy is never saved.
    for a in json["accessors"].as_array_mut().unwrap() {
        if a.get("sparse").is_some() {
            let o = a.as_object_mut().unwrap();
            o.remove("min");
            o.remove("max");
        }
    }
    let mut text = serde_json::to_vec(&json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut glb = Vec::new();
    let total = 12 + 8 + text.len() + 8 + bin.len();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(text.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&text);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    // Its POSITION bounds were removed above: an invalid document, read only to plan.
    Asset::from_vec(glb, None, Path::new("."), &LoadOptions { allow_invalid: true, ..LoadOptions::default() }).unwrap()
}

fn plan(asset: &Asset, recipe_path: &Path) -> Plan {
    let text = std::fs::read_to_string(recipe_path).unwrap();
    let recipe = parse_recipe(&text, Format::Yaml, "face.yaml").unwrap();
    build::plan(asset, RecipeSource { recipe: &recipe, name: "face.yaml" }, &Textures::new()).unwrap()
}

const SAMPLE: &str = "samples/face_portable.yaml";

/// Builds the sample recipe on `input` and checks the output with the validator.
fn build_sample(input: &Path, out: &Path) {
    morphmix_ok([
        "build".as_ref(),
        root().join(SAMPLE).as_os_str(),
        "-i".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_valid(&[out]);
}

#[test]
fn a_moved_rotated_scaled_copy_selects_and_moves_the_same() {
    let original = load(&root().join("samples/head_10k.glb"));
    let copy = transformed_copy(&root().join("samples/head_10k.glb"));
    let turn = scene_transform(&copy, 0).to_scale_rotation_translation().1;
    assert!(turn.dot(Quat::from_rotation_y(std::f32::consts::PI)).abs() > 1.0 - 1e-6, "{turn}");
    let (model_a, face_a) = face_of(&original, 0);
    let (model_b, face_b) = face_of(&copy, 0);
    // Nodes are numbered by position, which the turn reorders: compare per vertex.
    let per_vertex = |model: &MeshModel, nodes: &[bool]| -> Vec<Vec<bool>> {
        (0..model.primitives().len()).map(|p| model.to_vertices(p, nodes)).collect()
    };
    let r = data_rotation();
    assert!((r * face_a.frame.up).distance(face_b.frame.up) < 1e-4, "{} vs {}", face_a.frame.up, face_b.frame.up);
    assert!((face_b.frame.unit / face_a.frame.unit / SCALE - 1.0).abs() < 1e-4);
    for name in PRESET_NAMES {
        match (preset_nodes(&face_a, name), preset_nodes(&face_b, name)) {
            (Ok(a), Ok(b)) => {
                assert!(per_vertex(&model_a, &a) == per_vertex(&model_b, &b), "preset {name} differs on the copy")
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
            (a, b) => panic!("preset {name}: {:?} vs {:?}", a.map(|_| ()), b.map(|_| ())),
        }
    }
    // The sample recipe: the same selections, and the same deltas once rotated back and
    // divided by the scale.
    let (a, b) = (plan(&original, &root().join(SAMPLE)), plan(&copy, &root().join(SAMPLE)));
    let d = face_a.frame.diameter;
    let back = r.inverse();
    let compare = |what: &str, x: &[morphmix::compose::PrimitiveDeltas], y: &[morphmix::compose::PrimitiveDeltas]| {
        for (px, py) in x.iter().zip(y) {
            for (v, (dx, dy)) in px.position.iter().zip(&py.position).enumerate() {
                let err = dx.distance(back * *dy / SCALE);
                assert!(err <= 1e-4 * d, "{what}: vertex {v} delta {dx} vs {}", back * *dy / SCALE);
            }
        }
    };
    assert_eq!(a.targets.len(), b.targets.len());
    for (ta, tb) in a.targets.iter().zip(&b.targets) {
        for (ra, rb) in ta.regions.iter().zip(&tb.regions) {
            let sel =
                |model: &MeshModel, w: &[f32]| per_vertex(model, &w.iter().map(|&x| x >= 1.0).collect::<Vec<_>>());
            assert!(
                sel(&model_a, &ra.weights) == sel(&model_b, &rb.weights),
                "{}/{}: selections differ",
                ta.name,
                ra.label
            );
        }
        compare(&ta.name, &ta.deltas, &tb.deltas);
    }
    assert_eq!(a.splits.len(), b.splits.len());
    assert!(!a.splits.is_empty());
    for (sa, sb) in a.splits.iter().zip(&b.splits) {
        assert_eq!(sa.name, sb.name);
        let (wa, wb) = (sa.weights.as_slice(), sb.weights.as_slice());
        let worst = (0..model_a.primitives().len())
            .flat_map(|p| model_a.to_vertices(p, wa).into_iter().zip(model_b.to_vertices(p, wb)))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-4, "{}: weights differ by {worst}", sa.name);
        compare(&sa.name, &sa.deltas, &sb.deltas);
    }
}

/// Left + right − original ≤ 1e-6 of D on POSITION and NORMAL at every vertex, weights
/// summing to 1 and ½ on the mid-plane, for every split of `plan`.
#[track_caller]
#[allow(clippy::needless_range_loop)] // three arrays indexed by vertex
fn assert_splits_add_up(plan: &Plan, what: &str) -> usize {
    let mut checked = 0;
    for pair in plan.splits.chunks(2) {
        let [left, right] = pair else { panic!("{what}: halves come in pairs") };
        assert_eq!((left.source, left.side, right.side), (right.source, 0, 1), "{what}");
        let model = plan.model(left.mesh).unwrap();
        let face = plan.face(left.mesh).unwrap();
        let d = face.frame.diameter;
        for (n, (wl, wr)) in left.weights.iter().zip(&right.weights).enumerate() {
            assert_eq!(wl + wr, 1.0, "{what} {}: weights at node {n}", left.name);
            let side = face.frame.side(face.neutral()[n]) * face.frame.unit;
            if side.abs() <= 1e-7 * d {
                assert!((wl - 0.5).abs() <= 1e-6, "{what} {}: mid-plane node {n} weight {wl}", left.name);
            }
        }
        for (p, prim) in model.primitives().iter().enumerate() {
            let original = &prim.targets[left.source];
            let (l, r) = (&left.deltas[p], &right.deltas[p]);
            let position =
                original.position.as_deref().map_or_else(|| vec![Vec3::ZERO; prim.n_vertices()], <[Vec3]>::to_vec);
            for v in 0..prim.n_vertices() {
                let err = (l.position[v] + r.position[v] - position[v]).length();
                assert!(err <= 1e-6 * d, "{what} {}: POSITION at {p}/{v} off by {err}", left.name);
            }
            if let Some(normal) = &original.normal {
                let (ln, rn) = (l.normal.as_ref().unwrap(), r.normal.as_ref().unwrap());
                for v in 0..prim.n_vertices() {
                    let err = (ln[v] + rn[v] - normal[v]).length();
                    assert!(err <= 1e-6 * d, "{what} {}: NORMAL at {p}/{v} off by {err}", left.name);
                }
            }
        }
        checked += 1;
    }
    checked
}

#[test]
fn split_halves_add_up_to_the_target_on_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let all = dir.path().join("face_all_symmetric.yaml");
    std::fs::write(&all, "version: 1\ntargets: []\nsplits:\n  - { targets: all_symmetric, width: 0.2 }\n").unwrap();
    for name in ["head_10k.glb", "head_100k.glb"] {
        let asset = load(&root().join("samples").join(name));
        for recipe in [root().join(SAMPLE), all.clone()] {
            let plan = plan(&asset, &recipe);
            assert!(assert_splits_add_up(&plan, name) > 0, "{name}: nothing split");
        }
    }
}

#[test]
fn the_sample_recipe_builds_on_both_heads() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    for name in ["head_10k.glb", "head_100k.glb"] {
        let out = dir.join(name);
        let input = root().join("samples").join(name);
        build_sample(&input, &out);
        let names = load(&out).json()["meshes"][0]["extras"]["targetNames"].clone();
        let tail: Vec<&str> = names.as_array().unwrap()[14..].iter().filter_map(Value::as_str).collect();
        assert_eq!(
            tail,
            [
                "smirkLeft",
                "smirkRight",
                "chinDown",
                "eyeBlinkLeftSoft",
                "eyeBlinkRightSoft",
                "mouthPuckerLeft",
                "mouthPuckerRight",
                "browInnerUpLeft",
                "browInnerUpRight",
                "cheekPuffLeft",
                "cheekPuffRight"
            ],
            "{name}: recipe targets, then splits"
        );
    }
}

#[test]
fn inspect_prints_the_face_frame() {
    let input = root().join("samples/head_10k.glb");
    let text = morphmix_ok(["inspect".as_ref(), input.as_os_str()]);
    assert!(text.contains("face frame: centre") && text.contains("mirror match: median"), "{text}");
}

#[cfg(feature = "shared-assets")]
mod shared {
    use super::*;
    use crate::common::assets::shared;

    #[test]
    fn the_ict_head_frame_presets_and_splits() {
        let asset = load(&shared("ict-facekit/ict_facekit.glb"));
        let (model, face) = face_of(&asset, 0);
        assert_symmetric_frame(&face, "ICT");
        assert_presets_in_place(&model, &face, &["mouthSmile_L", "mouthSmile_R"], "ICT");
        let dir = tempfile::tempdir().unwrap();
        let all = dir.path().join("face_all_symmetric_ict.yaml");
        std::fs::write(&all, "version: 1\ntargets: []\nsplits:\n  - { targets: all_symmetric, width: 0.2 }\n").unwrap();
        let plan = plan(&asset, &all);
        let n = assert_splits_add_up(&plan, "ICT");
        // jawOpen, jawForward, mouthClose, mouthFunnel, mouthPucker, mouthRoll*, mouthShrug*;
        // jawLeft and the like name a side and are left alone.
        assert!(n >= 9, "ICT: only {n} targets split");
        assert!(plan.splits.iter().any(|s| s.name == "jawOpenLeft"));
        // One-sided targets (eyeBlink_L …) are reported, not split.
        assert!(plan.report.splits.iter().any(|s| s.target == "eyeBlink_L" && s.skipped.is_some()));
    }

    #[test]
    fn a_vrm_0_avatar_faces_minus_z_so_its_left_is_minus_x() {
        // cool_loops has no ARKit targets: its frame is the convention's, which for VRM
        // 0.x puts the front at −Z (its mouth target moves at z < 0) and the left at −X.
        let path = shared("vrm/cool_loops.vrm");
        let asset = load(&path);
        let dir = tempfile::tempdir().unwrap();
        let recipe = dir.path().join("left.yaml");
        std::fs::write(
            &recipe,
            "version: 1\ntargets:\n  - { name: leftAa, regions: [ { region: { preset: left }, target: vrc_v_aa } ] }\n",
        )
        .unwrap();
        let plan = plan(&asset, &recipe);
        let face = plan.face(0).expect("presets build the face");
        assert!(face.frame.left.distance(Vec3::NEG_X) < 1e-3, "{}", face.frame.left);
        assert!(face.frame.forward.distance(Vec3::NEG_Z) < 1e-3, "{}", face.frame.forward);
        let model = plan.model(0).expect("the mesh");
        let left = preset_nodes(face, "left").unwrap();
        let neutral = model.neutral_positions();
        assert!(left.iter().zip(&neutral).all(|(&l, p)| !l || p.x <= 1e-3), "the left half is at x ≤ 0");
        assert!(left.iter().filter(|&&l| l).count() * 3 > neutral.len(), "about half the nodes");
        let mouth = model.find_target("blendShape1.vrc_v_aa").expect("the mouth target");
        let moved = model.expression_positions(&morphmix::mesh::Expression::target(mouth));
        let front: f32 = moved.iter().zip(&neutral).filter(|(a, b)| a.distance(**b) > 1e-4).map(|(_, b)| b.z).sum();
        assert!(front < 0.0, "the mouth is on the −Z side");
    }

    #[test]
    fn the_sample_recipe_builds_unchanged_on_the_ict_head() {
        // ARKit names resolve to ICT's `_L`/`_R`, the presets and `space: face` find its
        // face, and the splits of targets ICT already ships as halves are skipped.
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("ict.glb");
        let input = shared("ict-facekit/ict_facekit.glb");
        build_sample(&input, &out);
        let names = load(&out).json()["meshes"][0]["extras"]["targetNames"].to_string();
        for name in ["smirkLeft", "chinDown", "eyeBlinkRightSoft", "mouthPuckerRight"] {
            assert!(names.contains(name), "{name} missing: {names}");
        }
        assert!(!names.contains("browInnerUpLeft"), "{names}");
        let report = plan(&load(&input), &root().join(SAMPLE)).report;
        let skipped = report.splits.iter().find(|s| s.target == "browInnerUp").expect("browInnerUp reported");
        assert!(skipped.skipped.as_deref().is_some_and(|why| why.contains("browInnerUp_L")), "{skipped:?}");
    }
}

#[test]
fn the_preview_colours_regions_and_shows_each_split_against_its_original() {
    use morphmix::preview::{self, sheet_layout, SheetOptions};
    use morphmix::render::View;
    let asset = load(&root().join("samples/head_10k.glb"));
    let plan = plan(&asset, &root().join(SAMPLE));
    let size = 64;
    let options = SheetOptions { size, views: vec![View::Front], regions: true, ..SheetOptions::default() };
    let sheet = preview::recipe_sheet(&plan, &options).unwrap();
    let layout = sheet_layout(size);
    let row = layout.header_height + layout.title_height + size;
    // Five targets (base, regions' targets, result, weights, regions: 6 columns for the
    // two-region ones) and three split rows (original, left + right, left, right,
    // difference, left weight).
    assert_eq!(sheet.dimensions(), (6 * size, 8 * row));
    // The regions column of smirkLeft shows its second region in the second colour.
    let orange = |p: &image::Rgba<u8>| p[0] > 150 && p[1] > 60 && p[1] < 140 && p[2] < 80;
    let x0 = 5 * size;
    let panel_top = layout.header_height + layout.title_height;
    let n = (x0..x0 + size)
        .flat_map(|x| (panel_top..panel_top + size).map(move |y| (x, y)))
        .filter(|&(x, y)| orange(sheet.get_pixel(x, y)))
        .count();
    assert!(n > 10, "only {n} orange pixels in the regions panel");
    // One split on its own.
    let one = SheetOptions { only_target: Some("cheekPuffRight".into()), ..options };
    assert_eq!(preview::recipe_sheet(&plan, &one).unwrap().dimensions(), (6 * size, row));
}

#[test]
fn a_character_set_gives_each_mesh_the_frame_and_presets_of_the_whole() {
    let asset = load(&root().join("samples/head_10k.glb"));
    let (model, alone) = face_of(&asset, 0);
    // The head as one part of a character, shown turned, moved and scaled.
    let world = glam::Mat4::from_scale_rotation_translation(
        Vec3::splat(2.0),
        Quat::from_rotation_y(std::f32::consts::PI),
        Vec3::new(0.0, 1.5, 0.2),
    );
    let set = Face::build_set(&[(&model, world)]);
    let face = &set[0];
    assert!(face.frame.left.distance(alone.frame.left) < 1e-4, "{} vs {}", face.frame.left, alone.frame.left);
    assert!(face.frame.up.distance(alone.frame.up) < 1e-4, "{} vs {}", face.frame.up, alone.frame.up);
    assert!((face.frame.unit / alone.frame.unit - 1.0).abs() < 1e-4);
    for name in PRESET_NAMES {
        let (a, b) = (preset_nodes(&alone, name).ok(), preset_nodes(face, name).ok());
        assert!(a == b, "preset {name} differs in the set");
    }
}
