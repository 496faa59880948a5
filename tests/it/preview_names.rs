//! `preview --target NAME` matches names as recipes do: the exact name, else the one of
//! the same normalised name (case, separators, side markers, exporter prefixes), both
//! for a recipe's planned targets and for an asset's own; several such names are an
//! error that lists them.

use morphmix::build::{self, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::preview::{self, SheetOptions};
use morphmix::render::View;
use morphmix::select::Textures;
use morphmix::ErrorKind;

use crate::common::assets::{self, args};
use crate::common::fixtures::{self, GridMesh};

fn small() -> SheetOptions {
    SheetOptions { size: 32, views: vec![View::Front], ..SheetOptions::default() }
}

#[test]
fn a_recipe_preview_finds_its_target_by_another_spelling() {
    let root = assets::root();
    let asset = Asset::load(&root.join("samples/head_10k.glb"), &LoadOptions::default()).unwrap();
    let recipe = morphmix::io::read_recipe(&root.join("samples/brows_and_mouth.yaml")).unwrap();
    let plan =
        build::plan(&asset, RecipeSource { recipe: &recipe, name: "brows_and_mouth.yaml" }, &Textures::new()).unwrap();
    let only = |name: &str| SheetOptions { only_target: Some(name.into()), ..small() };
    let exact = preview::recipe_sheet(&plan, &only("browsUpSmile")).unwrap();
    for spelling in ["brows_up_smile", "BrowsUpSmile", "blendShape1.browsUpSmile"] {
        let sheet = preview::recipe_sheet(&plan, &only(spelling)).unwrap_or_else(|e| panic!("{spelling}: {e}"));
        assert_eq!(sheet.as_raw(), exact.as_raw(), "{spelling}");
    }
    let Err(err) = preview::recipe_sheet(&plan, &only("browsUpSmil")) else { panic!("no such target") };
    assert_eq!(err.kind(), ErrorKind::Usage);
    assert!(err.fix().unwrap().contains("did you mean `browsUpSmile`"), "{err}");
}

#[test]
fn a_split_half_matches_by_its_side_marker() {
    let root = assets::root();
    let asset = Asset::load(&root.join("samples/head_10k.glb"), &LoadOptions::default()).unwrap();
    let text = "version: 1\ntargets: []\nsplits:\n  - { targets: [jawOpen], width: 0.2 }\n";
    let recipe = morphmix::recipe::parse_recipe(text, morphmix::recipe::Format::Yaml, "split.yaml").unwrap();
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "split.yaml" }, &Textures::new()).unwrap();
    let only = |name: &str| SheetOptions { only_target: Some(name.into()), ..small() };
    let exact = preview::recipe_sheet(&plan, &only("jawOpenLeft")).unwrap();
    assert_eq!(preview::recipe_sheet(&plan, &only("jawOpen_L")).unwrap().as_raw(), exact.as_raw());
}

#[test]
fn an_asset_preview_finds_a_target_by_another_spelling() {
    let dir = tempfile::tempdir().unwrap();
    let (mut json, mut bin) = fixtures::empty_document();
    let grid = GridMesh { name: "Face", min: [-0.1, -0.1], max: [0.1, 0.1], z: 0.0, n: 5 };
    let lid = |p: [f32; 3]| if p[0] > 0.0 { [0.0, -0.01, 0.0] } else { [0.0; 3] };
    let jaw = |p: [f32; 3]| if p[1] < 0.0 { [0.0, -0.01, 0.0] } else { [0.0; 3] };
    let targets: [(&str, &fixtures::Delta); 3] = [("eyeBlink_L", &lid), ("JawOpen", &jaw), ("jaw_open", &lid)];
    fixtures::add_grid_mesh(&mut json, &mut bin, &grid, &targets);
    json["buffers"][0]["byteLength"] = serde_json::json!(bin.len());
    let path = dir.path().join("face.glb");
    std::fs::write(&path, morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()).unwrap();
    let asset = Asset::load(&path, &LoadOptions::default()).unwrap();
    let by_index = preview::target_sheet(&asset, "#0", &small()).unwrap();
    let by_arkit_name = preview::target_sheet(&asset, "eyeBlinkLeft", &small()).unwrap();
    assert_eq!(by_arkit_name.as_raw(), by_index.as_raw());
    // Exact names win; two targets of one normalised name are an error naming both.
    let exact = preview::target_sheet(&asset, "jaw_open", &small()).unwrap();
    assert_eq!(exact.as_raw(), preview::target_sheet(&asset, "#2", &small()).unwrap().as_raw());
    let Err(err) = preview::target_sheet(&asset, "jaw-open", &small()) else { panic!("jaw-open is ambiguous") };
    assert_eq!(err.kind(), ErrorKind::Usage);
    assert!(err.to_string().contains("\"JawOpen\", \"jaw_open\""), "{err}");
    // The command line takes it the same way.
    let out = dir.path().join("blink.png");
    assets::morphmix_ok(args![
        "preview",
        path,
        "--target",
        "EyeBlink.L",
        "-o",
        out,
        "--size",
        "32",
        "--views",
        "front"
    ]);
    assert!(out.exists());
}
