//! The accessor decoder agrees with the `gltf` crate, used here as an oracle, on every
//! float accessor of the shared third-party assets.
#![cfg(feature = "shared-assets")]

use crate::common::assets::{self, args};
use gltf::accessor::{Dimensions, Iter};
use morphmix::gltf::{accessor, Asset, LoadOptions};

fn oracle_values(acc: &gltf::Accessor, buffers: &[Vec<u8>]) -> Vec<f32> {
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(Vec::as_slice);
    match acc.dimensions() {
        Dimensions::Scalar => Iter::<f32>::new(acc.clone(), get).expect("readable").collect(),
        Dimensions::Vec2 => Iter::<[f32; 2]>::new(acc.clone(), get).expect("readable").flatten().collect(),
        Dimensions::Vec3 => Iter::<[f32; 3]>::new(acc.clone(), get).expect("readable").flatten().collect(),
        Dimensions::Vec4 => Iter::<[f32; 4]>::new(acc.clone(), get).expect("readable").flatten().collect(),
        Dimensions::Mat4 => {
            Iter::<[[f32; 4]; 4]>::new(acc.clone(), get).expect("readable").flatten().flatten().collect()
        }
        other => panic!("no oracle for {other:?}"),
    }
}

#[test]
fn decoder_matches_the_gltf_crate_on_every_float_accessor() {
    let mut compared = 0;
    for path in assets::shared_assets() {
        let asset = Asset::load(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let bytes = std::fs::read(&path).unwrap();
        let doc =
            gltf::Gltf::from_slice_without_validation(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let buffers: Vec<Vec<u8>> = asset.buffers().iter().map(|b| b.to_vec()).collect();
        for acc in doc.accessors() {
            if acc.data_type() != gltf::accessor::DataType::F32 || acc.view().is_none() {
                continue;
            }
            let expected = oracle_values(&acc, &buffers);
            let (_, got) = accessor::read_f32(&asset, acc.index(), "oracle").unwrap();
            assert_eq!(got.len(), expected.len(), "{} accessor {}", path.display(), acc.index());
            let same = got.iter().zip(&expected).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{} accessor {} differs from the gltf crate", path.display(), acc.index());
            compared += 1;
        }
    }
    assert!(compared > 500, "only {compared} accessors compared");
}

#[test]
fn inspect_reports_the_ict_head() {
    let ict = assets::shared("ict-facekit/ict_facekit.glb");
    let out = assets::morphmix_ok(args!["inspect", ict, "--json"]);
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let meshes = report["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 1);
    let m = &meshes[0];
    assert_eq!(m["primitives"].as_array().unwrap().len(), 12);
    assert_eq!(m["vertices"], 28_911);
    assert_eq!(m["triangles"], 52_220);
    let targets = m["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 57);
    assert!(targets.iter().all(|t| !t["name"].as_str().unwrap().starts_with('#')), "all 57 targets are named");
    assert_eq!(m["names_from"], "mesh.extras");
    assert_eq!(m["sigma"], 6, "σ(52220) = 1 + 5");
    // Welding joins the UV-seam duplicates: fewer nodes than vertices.
    assert!(m["nodes"].as_u64().unwrap() < 28_911);
}

#[test]
fn inspect_reports_names_from_primitive_extras_and_vrm_expressions() {
    let cool = assets::shared("vrm/cool_loops.vrm");
    let out = assets::morphmix_ok(args!["inspect", cool, "--json"]);
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let with_targets: Vec<&serde_json::Value> =
        report["meshes"].as_array().unwrap().iter().filter(|m| !m["targets"].as_array().unwrap().is_empty()).collect();
    assert_eq!(with_targets.len(), 1);
    assert_eq!(with_targets[0]["names_from"], "primitive.extras");
    assert_eq!(with_targets[0]["targets"].as_array().unwrap().len(), 16);
    assert_eq!(report["vrm_expressions"].as_array().unwrap().len(), 8);
    let cube = assets::shared("khr-animated-morph-cube/AnimatedMorphCube.gltf");
    let out = assets::morphmix_ok(args!["inspect", cube, "--json"]);
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(report["weight_animations"][0]["channels"][0]["keys"], 127);
    assert_eq!(report["meshes"][0]["nodes"], 8, "a cube's 24 split vertices weld into 8 corners");
}
