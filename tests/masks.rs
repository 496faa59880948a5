//! Masks for engines: texture masks written beside the output or embedded, with the
//! asked bit depth and channels; the `texture` selector reads a baked mask back as the
//! region it was baked from; weights match across UV seams.

mod common;

use std::ffi::OsStr;
use std::path::Path;

use common::{assets, validator};
use morphmix::build::{self, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

/// Bakes region 0 of `recipe`'s first target into `masks/rt.png`, selects with it at
/// threshold 0.5 (restricted to primitive `prim`'s material), and returns (agreeing,
/// disagreeing) nodes of that primitive, leaving out nodes within 0.05 of the threshold.
fn selector_round_trip(
    dir: &Path,
    asset_path: &Path,
    recipe: &str,
    target: &str,
    material: usize,
    size: u32,
) -> (usize, usize) {
    // One texture for the whole mesh (`per: mesh`), read back through one material.
    mask_run(dir, &format!("{recipe}masks:\n  - {{ of: {target}, regions: [\"region0\"], per: mesh, texture: masks/rt.png, size: {size}, bits: 16 }}\n"), asset_path);
    let asset = Asset::load(asset_path, &LoadOptions::default()).unwrap();
    let parsed = parse_recipe(recipe, Format::Yaml, "r.yaml").unwrap();
    let plan = build::plan(&asset, RecipeSource { recipe: &parsed, name: "r.yaml" }, &Textures::new()).unwrap();
    let model = plan.model(plan.targets[0].mesh).unwrap();
    let weights = &plan.targets[0].regions[0].weights;
    let select = format!("version: 1\nregions:\n  painted: {{ all_of: [ {{ texture: {{ path: masks/rt.png, channel: 0, threshold: 0.5 }} }}, {{ material: {material} }} ] }}\ntargets:\n  - {{ name: p, regions: [ {{ region: painted, target: \"#0\" }} ] }}\n");
    let select_path = dir.join("select.yaml");
    std::fs::write(&select_path, &select).unwrap();
    let parsed_select = morphmix::io::read_recipe(&select_path).unwrap();
    let textures = morphmix::io::load_textures(&parsed_select, dir).unwrap();
    let plan2 = build::plan(&asset, RecipeSource { recipe: &parsed_select, name: "select.yaml" }, &textures).unwrap();
    let by_texture = &plan2.targets[0].regions[0].weights;
    let prim = model.primitives().iter().position(|p| p.material == Some(material)).unwrap();
    let nodes: std::collections::BTreeSet<u32> = model.node_of_vertex()[prim].iter().copied().collect();
    let (mut agree, mut disagree) = (0, 0);
    for &n in &nodes {
        let w = weights[n as usize];
        if (w - 0.5).abs() < 0.05 {
            continue; // within interpolation error of the threshold
        }
        if (by_texture[n as usize] == 1.0) == (w >= 0.5) {
            agree += 1;
        } else {
            disagree += 1;
        }
    }
    (agree, disagree)
}

fn mask_run(dir: &Path, recipe: &str, asset: &Path) -> std::path::PathBuf {
    let recipe_path = dir.join("masks.yaml");
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join("out.glb");
    assets::morphmix_ok(&[
        OsStr::new("mask"),
        recipe_path.as_os_str(),
        OsStr::new("-i"),
        asset.as_os_str(),
        OsStr::new("-o"),
        out.as_os_str(),
    ]);
    out
}

const BACK: &str = "version: 1\nregions:\n  back: { sphere: { center: [0.0, 0.02, -0.1], radius: 0.03 } }\n  mouth: { sphere: { center: [0.0, -0.045, 0.09], radius: 0.03 } }\ntargets:\n  - name: t\n    regions:\n      - { region: back, target: cheekPuff, falloff: { rings: { fixed: 6 }, refine: none } }\n      - { region: mouth, target: jawOpen }\n";

#[test]
fn texture_masks_have_the_asked_depth_and_channels() {
    let dir = tempfile::tempdir().unwrap();
    let head = assets::root().join("samples/head_10k.glb");
    let recipe = format!("{BACK}masks:\n  - {{ of: t, regions: [back], texture: masks/back.png, size: 256, bits: 16 }}\n  - {{ of: t, texture: masks/both.png, size: 128 }}\n");
    let out = mask_run(dir.path(), &recipe, &head);
    let grey = image::open(dir.path().join("masks/back.png")).unwrap();
    assert_eq!((grey.width(), grey.height()), (256, 256));
    assert_eq!(grey.color(), image::ColorType::L16);
    let rgba = image::open(dir.path().join("masks/both.png")).unwrap();
    assert_eq!(rgba.color(), image::ColorType::Rgba8);
    // `mask` adds no target.
    let a = Asset::load(&out, &LoadOptions::default()).unwrap();
    assert_eq!(a.json()["meshes"][0]["primitives"][0]["targets"].as_array().unwrap().len(), 14);
}

#[test]
fn embedded_masks_pass_the_validator() {
    let dir = tempfile::tempdir().unwrap();
    let head = assets::root().join("samples/head_10k.glb");
    let recipe = format!(
        "{BACK}masks:\n  - {{ of: t, texture: masks/t.png, size: 64, embed: true }}\n  - {{ of: t, attribute: u8 }}\n"
    );
    let out = mask_run(dir.path(), &recipe, &head);
    let a = Asset::load(&out, &LoadOptions::default()).unwrap();
    let masks = &a.json()["meshes"][0]["extras"]["morphmixMasks"];
    assert_eq!(masks["t/back"]["channel"], 0);
    assert_eq!(masks["t/mouth"]["channel"], 1);
    assert!(a.json()["meshes"][0]["primitives"][0]["attributes"].get("_MASK_t_back").is_some());
    assert!(!dir.path().join("masks/t.png").exists(), "embedded, not written beside");
    if let Some(r) = validator::validate(&[&out]) {
        assert_eq!(r[0].errors, 0, "{:?}", r[0].messages);
        assert_eq!(r[0].warnings, 0, "{:?}", r[0].messages);
    }
}

#[test]
fn a_baked_mask_selects_what_it_was_baked_from_and_matches_across_the_seam() {
    let dir = tempfile::tempdir().unwrap();
    let head_path = assets::root().join("samples/head_10k.glb");
    let recipe =
        format!("{BACK}masks:\n  - {{ of: t, regions: [back], texture: masks/back.png, size: 1024, bits: 16 }}\n");
    mask_run(dir.path(), &recipe, &head_path);

    let (agree, disagree) = {
        std::fs::create_dir_all(dir.path().join("rt")).unwrap();
        selector_round_trip(
            &dir.path().join("rt"),
            &head_path,
            &BACK.replace("region: back", "region: back, name: region0"),
            "t",
            0,
            1024,
        )
    };
    assert_eq!(disagree, 0, "{agree} nodes agree");
    assert!(agree > 1000);

    // Both sides of the u = 0 / u = 1 seam carry the same weight.
    let png = image::open(dir.path().join("masks/back.png")).unwrap().to_luma16();
    let (w, h) = png.dimensions();
    let mut compared = 0;
    for y in 0..h {
        let left = png.get_pixel(0, y)[0] as f32 / 65535.0;
        let right = png.get_pixel(w - 1, y)[0] as f32 / 65535.0;
        if left > 0.0 || right > 0.0 {
            assert!((left - right).abs() <= 1.0 / 255.0, "row {y}: {left} vs {right}");
            compared += 1;
        }
    }
    assert!(compared > 10, "the back region's falloff reaches the seam ({compared} rows)");
}

#[cfg(feature = "shared-assets")]
#[test]
fn ict_mask_round_trips_through_the_texture_selector() {
    let dir = tempfile::tempdir().unwrap();
    let ict = assets::shared("ict-facekit/ict_facekit.glb");
    // ICT's primitives overlap in UV space and a bake keeps the max of overlapping
    // islands, so the region keeps to the face primitive's material.
    let recipe = "version: 1\nregions:\n  mouth: { all_of: [ { moving: { target: jawOpen, min_relative: 0.03 } }, { material: 0 } ] }\ntargets:\n  - { name: m, regions: [ { region: mouth, name: region0, target: jawOpen } ] }\n";
    let (agree, disagree) = selector_round_trip(dir.path(), &ict, recipe, "m", 0, 2048);
    assert!(agree > 5000, "{agree} nodes compared");
    // ICT's face UVs span u, v ∈ [-1, 1]: four tiles that wrap onto one texture, where
    // the bake keeps the max of the overlapping islands. Where islands do not overlap the
    // round trip is exact (the procedural head above has no disagreement at all), so a
    // small share of disagreement is the overlap, not the convention.
    assert!(disagree * 20 <= agree + disagree, "{disagree} of {} nodes disagree", agree + disagree);
}
