//! `parse_recipe` on arbitrary text as YAML, as JSON and guessed. A recipe that parses
//! is also planned and applied (`build::build_with_files`) against a small in-memory
//! grid mesh whose target names are the ones the sample recipes use, so selectors,
//! falloff, refinement, composition and masks see arbitrary (valid) recipes too.
//! Nothing may panic.

#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::gltf::{glb, Asset, LoadOptions};
use morphmix::recipe::{parse_recipe, Format, Located, Recipe};
use morphmix::select::Textures;
use morphmix::write::SparseMode;
use serde_json::json;

/// Target names of the grid: the ones in samples/*.yaml and tests/interop/recipes.
const TARGETS: &[&str] = &[
    "jawOpen",
    "yawn",
    "disgust",
    "surprise",
    "browInnerUp",
    "mouthSmileLeft",
    "mouthSmileRight",
    "cheekPuff",
    "mouthPucker",
    "eyeBlinkLeft",
];

/// Largest mask texture side used here, so one run stays fast.
const MAX_SIDE: u32 = 64;

fn f32_bytes(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// A 6×6 grid named "Head" (x, y in [-0.1, 0.1], z = 0.09, like the procedural
/// head's face), with UVs, a COLOR_0 and one POSITION target per name in TARGETS.
fn grid() -> &'static Asset {
    static ASSET: OnceLock<Asset> = OnceLock::new();
    ASSET.get_or_init(|| {
        let n = 6usize;
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        let mut colors = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (u, v) = (i as f32 / (n - 1) as f32, j as f32 / (n - 1) as f32);
                positions.extend([-0.1 + 0.2 * u, -0.1 + 0.2 * v, 0.09]);
                uvs.extend([u, v]);
                colors.extend([u, v, 0.5, 1.0]);
            }
        }
        let mut indices: Vec<u16> = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u16;
                let (b, c, d) = (a + 1, a + n as u16, a + n as u16 + 1);
                indices.extend([a, b, d, a, d, c]);
            }
        }
        let count = n * n;
        let mut bin = f32_bytes(positions.iter().copied());
        let mut views = vec![json!({"buffer": 0, "byteOffset": 0, "byteLength": bin.len()})];
        let mut accessors = vec![json!({"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3",
            "min": [-0.1, -0.1, 0.09], "max": [0.1, 0.1, 0.09]})];
        let mut push = |bin: &mut Vec<u8>, bytes: Vec<u8>, accessor: serde_json::Value| {
            let offset = bin.len();
            bin.extend(&bytes);
            bin.resize(bin.len().next_multiple_of(4), 0);
            views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
            let mut accessor = accessor;
            accessor["bufferView"] = json!(views.len() - 1);
            accessors.push(accessor);
            accessors.len() - 1
        };
        let uv = push(&mut bin, f32_bytes(uvs), json!({"componentType": 5126, "count": count, "type": "VEC2"}));
        let color = push(&mut bin, f32_bytes(colors), json!({"componentType": 5126, "count": count, "type": "VEC4"}));
        let idx = push(
            &mut bin,
            indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
            json!({"componentType": 5123, "count": indices.len(), "type": "SCALAR"}),
        );
        let mut targets = Vec::new();
        for t in 0..TARGETS.len() {
            // Target t moves the vertices of one band of rows, each along its own direction.
            let mut deltas = Vec::new();
            for j in 0..n {
                for i in 0..n {
                    let on = (j + t) % 3 == 0 || i == t % n;
                    let s = if on { 0.01 * (1 + t % 4) as f32 } else { 0.0 };
                    deltas.extend([s * (t % 2) as f32, s * ((t + 1) % 2) as f32, s]);
                }
            }
            let (lo, hi) = deltas.chunks(3).fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), d| {
                for k in 0..3 {
                    lo[k] = lo[k].min(d[k]);
                    hi[k] = hi[k].max(d[k]);
                }
                (lo, hi)
            });
            let a = push(
                &mut bin,
                f32_bytes(deltas),
                json!({"componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi}),
            );
            targets.push(json!({"POSITION": a}));
        }
        let document = json!({
            "asset": {"version": "2.0", "generator": "morphmix fuzz"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "materials": [{"name": "Skin"}, {"name": "Teeth"}],
            "meshes": [{
                "name": "Head",
                "extras": {"targetNames": TARGETS},
                "weights": vec![0.0; TARGETS.len()],
                "primitives": [{
                    "attributes": {"POSITION": 0, "TEXCOORD_0": uv, "COLOR_0": color},
                    "indices": idx,
                    "material": 0,
                    "targets": targets
                }]
            }],
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"byteLength": bin.len()}]
        });
        let bytes = glb::write(document.to_string().as_bytes(), Some(&bin)).expect("a small GLB");
        Asset::from_bytes(&bytes, None, std::path::Path::new("."), &LoadOptions::default()).expect("the grid loads")
    })
}

/// Keeps mask textures small: a valid recipe may ask for 16384² textures, which is
/// allowed but would make every run slow.
fn small_masks(recipe: &mut Recipe) {
    for mask in &mut recipe.masks {
        if mask.texture.is_some() {
            match &mut mask.size {
                Some(size) => size.value = size.value.min(MAX_SIDE),
                None => mask.size = Some(Located::new(MAX_SIDE)),
            }
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for (format, name) in [(Format::Yaml, "fuzz.yaml"), (Format::Json, "fuzz.json"), (Format::Guess, "fuzz")] {
        let Ok(mut recipe) = parse_recipe(&text, format, name) else { continue };
        small_masks(&mut recipe);
        let source = RecipeSource { recipe: &recipe, name };
        let variants = [
            BuildOptions::default(),
            BuildOptions { emit_weights: true, sparse: SparseMode::Always, ..BuildOptions::default() },
            BuildOptions { masks_only: true, sparse: SparseMode::Never, ..BuildOptions::default() },
        ];
        for options in &variants {
            let mut asset = grid().clone();
            let _ = build::build_with_files(&mut asset, source, &Textures::new(), options);
        }
    }
});
