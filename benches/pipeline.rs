//! Benchmarks of the pipeline's stages (`cargo bench --bench pipeline`): load, weld (mesh
//! model), one region's falloff + refinement (the paper's, and the `smooth` preset with
//! its solve alone), a 10-target recipe, save — on the
//! procedural head at about 10k, 100k and 400k triangles and, when
//! `MORPHMIX_SHARED_ASSETS` names the shared assets folder, on the ICT-FaceKit head.
//! Each is run at 1 and 2 threads. `benches/compare.sh` turns whole-command timings
//! into the ratios that matter. Two more, on assets generated here, grow with the input
//! rather than the mesh: a `for_each` template over thousands of names, and a scene
//! whose nodes form one long chain; their time per name or node should stay flat.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use divan::Bencher;
use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::falloff::{self, FalloffParams};
use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::mesh::{diameter, Expression, MeshModel};
use morphmix::procedural::{head_glb, HeadParams};
use morphmix::recipe::{parse_recipe, Format, Recipe};
use morphmix::select::Textures;
use serde_json::json;

fn main() {
    divan::main();
}

const THREADS: &[usize] = &[1, 2];

/// The assets benchmarked: procedural heads written once to a temp folder, plus ICT.
fn assets() -> &'static Vec<(String, PathBuf)> {
    static ASSETS: OnceLock<Vec<(String, PathBuf)>> = OnceLock::new();
    ASSETS.get_or_init(|| {
        let dir = std::env::temp_dir().join("morphmix-bench");
        std::fs::create_dir_all(&dir).expect("temp folder");
        let mut out = Vec::new();
        for (label, tris) in [("head10k", 10_000), ("head100k", 100_000), ("head400k", 400_000)] {
            let path = dir.join(format!("{label}.glb"));
            if !path.exists() {
                std::fs::write(&path, head_glb(&HeadParams { target_triangles: tris })).expect("write head");
            }
            out.push((label.to_owned(), path));
        }
        if let Some(shared) = std::env::var_os("MORPHMIX_SHARED_ASSETS") {
            out.push(("ict".to_owned(), Path::new(&shared).join("ict-facekit/ict_facekit.glb")));
        }
        out
    })
}

fn asset_names() -> Vec<&'static str> {
    assets().iter().map(|(l, _)| l.as_str()).collect()
}

fn path_of(label: &str) -> &'static Path {
    &assets().iter().find(|(l, _)| l == label).expect("known asset").1
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool")
}

/// A one-region recipe: the mouth (what jawOpen moves) from jawOpen.
fn one_region() -> Recipe {
    let target = "jawOpen"; // the procedural heads and ICT both name it so
    let text = format!("version: 1\nregions:\n  mouth: {{ moving: {{ target: {target}, min_relative: 0.03 }} }}\ntargets:\n  - {{ name: mouthOnly, regions: [ {{ region: mouth, target: {target} }} ] }}\n");
    parse_recipe(&text, Format::Yaml, "one.yaml").expect("recipe")
}

/// Ten targets, each a left/right split or a region from another target.
fn ten_targets(label: &str) -> Recipe {
    let names: [&str; 10] = if label == "ict" {
        [
            "jawOpen",
            "mouthSmile_L",
            "mouthSmile_R",
            "eyeBlink_L",
            "eyeBlink_R",
            "browInnerUp_L",
            "browDown_L",
            "cheekPuff_L",
            "mouthFunnel",
            "mouthPucker",
        ]
    } else {
        [
            "jawOpen",
            "mouthSmileLeft",
            "mouthSmileRight",
            "eyeBlinkLeft",
            "eyeBlinkRight",
            "browInnerUp",
            "browDownLeft",
            "cheekPuff",
            "disgust",
            "mouthPucker",
        ]
    };
    let mut text = String::from(
        "version: 1\nregions:\n  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }\ntargets:\n",
    );
    for (i, n) in names.iter().enumerate() {
        text.push_str(&format!("  - {{ name: t{i}, regions: [ {{ region: left, target: {n} }} ] }}\n"));
    }
    parse_recipe(&text, Format::Yaml, "ten.yaml").expect("recipe")
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn load<const N: usize>(bencher: Bencher, label: &str) {
    let path = path_of(label);
    let pool = pool(N);
    bencher.bench(|| pool.install(|| Asset::load(path, &LoadOptions::default()).expect("load")));
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn weld<const N: usize>(bencher: Bencher, label: &str) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let pool = pool(N);
    bencher.bench(|| pool.install(|| MeshModel::build(&asset, 0, &mut Vec::new()).expect("model")));
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn one_region_falloff<const N: usize>(bencher: Bencher, label: &str) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).expect("model");
    let jaw = model.find_target("jawOpen").expect("jawOpen");
    let p_in = model.neutral_positions();
    let p_t = model.expression_positions(&Expression::target(jaw));
    let d = diameter(&p_in);
    let selected: Vec<bool> = p_in.iter().zip(&p_t).map(|(a, b)| a.distance(*b) >= 0.03 * d).collect();
    let mesh = falloff::MeshScale { diameter: d, triangles: model.triangle_count() };
    let params = FalloffParams::default();
    let pool = pool(N);
    bencher.bench(|| pool.install(|| falloff::region_falloff(model.graph(), &p_in, &p_t, &selected, mesh, &params)));
}

/// The mouth sphere of the quality table (docs/method.md §10): on ICT (0, −0.07, 0.11),
/// r 0.03, whose falloff toward jawOpen has about 18.7k free nodes; on the procedural
/// heads (0, −0.04, 0.085), r 0.035.
fn mouth_sphere(label: &str, positions: &[glam::Vec3]) -> Vec<bool> {
    let (center, radius) = if label == "ict" {
        (glam::Vec3::new(0.0, -0.07, 0.11), 0.03)
    } else {
        (glam::Vec3::new(0.0, -0.04, 0.085), 0.035)
    };
    positions.iter().map(|p| p.distance(center) <= radius).collect()
}

/// The `smooth` refinement's solve alone (docs/method.md §10), on the rings' weights of
/// the mouth sphere → jawOpen; the solve is sequential, so one thread count.
#[divan::bench(args = asset_names(), sample_count = 10)]
fn smooth_solve(bencher: Bencher, label: &str) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).expect("model");
    let jaw = model.find_target("jawOpen").expect("jawOpen");
    let p_in = model.neutral_positions();
    let p_t = model.expression_positions(&Expression::target(jaw));
    let selected = mouth_sphere(label, &p_in);
    let mesh = falloff::MeshScale { diameter: diameter(&p_in), triangles: model.triangle_count() };
    let rings_only = FalloffParams { refine: falloff::Refine::None, ..FalloffParams::default() };
    let w_hat = falloff::region_falloff(model.graph(), &p_in, &p_t, &selected, mesh, &rings_only).into_weights();
    bencher.bench(|| falloff::smooth_weights(model.graph(), &selected, &w_hat, falloff::DEFAULT_GAMMA));
}

/// One region's falloff under the `smooth` preset (rings, curves and solve), on the
/// mouth sphere → jawOpen.
#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn one_region_falloff_smooth<const N: usize>(bencher: Bencher, label: &str) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).expect("model");
    let jaw = model.find_target("jawOpen").expect("jawOpen");
    let p_in = model.neutral_positions();
    let p_t = model.expression_positions(&Expression::target(jaw));
    let selected = mouth_sphere(label, &p_in);
    let mesh = falloff::MeshScale { diameter: diameter(&p_in), triangles: model.triangle_count() };
    let params = FalloffParams::smooth();
    let pool = pool(N);
    bencher.bench(|| pool.install(|| falloff::region_falloff(model.graph(), &p_in, &p_t, &selected, mesh, &params)));
}

fn bench_recipe(bencher: Bencher, label: &str, recipe: &Recipe, threads: usize) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let pool = pool(threads);
    bencher.bench(|| {
        pool.install(|| {
            let mut a = asset.clone();
            build::build(&mut a, RecipeSource { recipe, name: "bench" }, &Textures::new(), &BuildOptions::default())
                .expect("build")
        })
    });
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn recipe_one_region<const N: usize>(bencher: Bencher, label: &str) {
    bench_recipe(bencher, label, &one_region(), N);
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn recipe_ten_targets<const N: usize>(bencher: Bencher, label: &str) {
    bench_recipe(bencher, label, &ten_targets(label), N);
}

#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn save<const N: usize>(bencher: Bencher, label: &str) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    let out = std::env::temp_dir().join(format!("morphmix-bench/save-{label}.glb"));
    let pool = pool(N);
    bencher.bench(|| pool.install(|| gltf::save(&asset, &out, &SaveOptions::default()).expect("save")));
}

/// The recipe used by the bake and preview benchmarks: the mouth region from jawOpen.
fn planned(label: &str) -> (Recipe, Asset) {
    let asset = Asset::load(path_of(label), &LoadOptions::default()).expect("load");
    (one_region(), asset)
}

/// A 2048 × 2048 bake of the one-region recipe's mouth weights (issue: UV-space masks).
#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 10)]
fn bake_2048<const N: usize>(bencher: Bencher, label: &str) {
    let (recipe, asset) = planned(label);
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "bench" }, &Textures::new()).expect("plan");
    let model = plan.model(0).expect("model");
    let weights = &plan.targets[0].regions[0].weights;
    let uvs: Vec<Vec<[f32; 2]>> = (0..model.primitives().len())
        .map(|p| {
            let index =
                asset.json()["meshes"][0]["primitives"][p]["attributes"]["TEXCOORD_0"].as_u64().expect("TEXCOORD_0");
            let (_, flat) = morphmix::gltf::accessor::read_f32(&asset, index as usize, "bench").expect("uv");
            flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
        })
        .collect();
    let values: Vec<Vec<f32>> = (0..model.primitives().len()).map(|p| model.to_vertices(p, weights)).collect();
    let prims: Vec<morphmix::bake::UvPrimitive<'_>> = model
        .primitives()
        .iter()
        .enumerate()
        .map(|(p, prim)| morphmix::bake::UvPrimitive { uvs: &uvs[p], triangles: &prim.triangles, values: &values[p] })
        .collect();
    let options = morphmix::bake::BakeOptions { width: 2048, height: 2048, ..Default::default() };
    let pool = pool(N);
    bencher.bench(|| pool.install(|| morphmix::bake::bake(&prims, &options).expect("bake")));
}

/// A preview sheet of the one-region recipe at 1024 px per view (front, three-quarter).
#[divan::bench(args = asset_names(), consts = THREADS, sample_count = 5)]
fn preview_sheet_1024<const N: usize>(bencher: Bencher, label: &str) {
    let (recipe, asset) = planned(label);
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "bench" }, &Textures::new()).expect("plan");
    let options = morphmix::preview::SheetOptions { size: 1024, ..Default::default() };
    let pool = pool(N);
    bencher.bench(|| pool.install(|| morphmix::preview::recipe_sheet(&plan, &options).expect("sheet")));
}

/// A GLB of one mesh, a triangle strip of `vertices` vertices along x with one target
/// `lift` that raises its first tenth, shown by the last of `depth` nodes chained from
/// the scene's root (each the only child of the one before).
fn strip_glb(vertices: usize, depth: usize) -> Vec<u8> {
    let step = 0.005f32;
    let positions: Vec<[f32; 3]> = (0..vertices).map(|i| [i as f32 * step, (i % 2) as f32 * 2.0 * step, 0.0]).collect();
    let lifted = (vertices / 10).max(1);
    let lift: Vec<[f32; 3]> = (0..vertices)
        .map(|i| [0.0, 0.0, if i < lifted { 4.0 * step * (1.0 - i as f32 / lifted as f32) } else { 0.0 }])
        .collect();
    let bounds = |points: &[[f32; 3]]| {
        let lo: Vec<f32> = (0..3).map(|c| points.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min)).collect();
        let hi: Vec<f32> = (0..3).map(|c| points.iter().map(|p| p[c]).fold(f32::NEG_INFINITY, f32::max)).collect();
        (lo, hi)
    };
    let bin: Vec<u8> = positions.iter().chain(&lift).flatten().flat_map(|c| c.to_le_bytes()).collect();
    let bytes = 12 * vertices;
    let ((p_lo, p_hi), (t_lo, t_hi)) = (bounds(&positions), bounds(&lift));
    let mut nodes: Vec<serde_json::Value> = (1..depth.max(1)).map(|i| json!({ "children": [i] })).collect();
    nodes.push(json!({ "mesh": 0 }));
    let document = json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": nodes,
        "meshes": [{
            "name": "Strip",
            "extras": { "targetNames": ["lift"] },
            "weights": [0.0],
            "primitives": [{ "attributes": { "POSITION": 0 }, "mode": 5, "targets": [{ "POSITION": 1 }] }]
        }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": vertices, "type": "VEC3", "min": p_lo, "max": p_hi },
            { "bufferView": 1, "componentType": 5126, "count": vertices, "type": "VEC3", "min": t_lo, "max": t_hi }
        ],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": bytes },
            { "buffer": 0, "byteOffset": bytes, "byteLength": bytes }
        ],
        "buffers": [{ "byteLength": bin.len() }]
    });
    gltf::glb::write(document.to_string().as_bytes(), Some(&bin)).expect("strip GLB")
}

/// The start of the strip, and the target that lifts it.
const STRIP_REGION: &str = "version: 1\nregions:\n  start: { sphere: { center: [0, 0, 0], radius: 0.05 } }\ntargets:\n";

fn build_text(asset: &Asset, text: &str) -> build::BuildReport {
    let recipe = parse_recipe(text, Format::Yaml, "bench.yaml").expect("recipe");
    let mut a = asset.clone();
    build::build(
        &mut a,
        RecipeSource { recipe: &recipe, name: "bench.yaml" },
        &Textures::new(),
        &BuildOptions::default(),
    )
    .expect("build")
}

/// One `for_each` template over `names` names, each a target of the strip's start: the
/// expansion, validation, resolution, planning and writing of that many entries, on a
/// 200-vertex strip whose falloffs cost next to nothing. Parsing is part of it.
#[divan::bench(args = [5_000, 20_000], sample_count = 3)]
fn for_each_names(bencher: Bencher, names: usize) {
    let asset = Asset::from_vec(strip_glb(200, 1), None, Path::new("."), &LoadOptions::default()).expect("load");
    let list: Vec<String> = (0..names).map(|i| format!("n{i}")).collect();
    let text = format!(
        "{STRIP_REGION}  - name: \"{{target}}Lift\"\n    for_each: [{}]\n    regions: [ {{ region: start, target: lift }} ]\n",
        list.join(", ")
    );
    bencher.bench(|| build_text(&asset, &text));
}

/// A scene whose nodes form one chain `depth` deep, the strip at its end: the load's
/// checks of the node hierarchy, then a one-region build.
#[divan::bench(args = [25_000, 100_000], sample_count = 3)]
fn node_chain(bencher: Bencher, depth: usize) {
    let glb = strip_glb(200, depth);
    let text = format!("{STRIP_REGION}  - {{ name: liftStart, regions: [ {{ region: start, target: lift }} ] }}\n");
    bencher.bench(|| {
        let asset = Asset::from_bytes(&glb, None, Path::new("."), &LoadOptions::default()).expect("load");
        build_text(&asset, &text)
    });
}

/// The same build on a strip of `vertices` vertices shown by one node: a mesh that is
/// one long chain of triangles, whose weld, graph, D and rings grow with it.
#[divan::bench(args = [25_000, 100_000], sample_count = 3)]
fn triangle_strip(bencher: Bencher, vertices: usize) {
    let glb = strip_glb(vertices, 1);
    let text = format!("{STRIP_REGION}  - {{ name: liftStart, regions: [ {{ region: start, target: lift }} ] }}\n");
    bencher.bench(|| {
        let asset = Asset::from_bytes(&glb, None, Path::new("."), &LoadOptions::default()).expect("load");
        build_text(&asset, &text)
    });
}
