//! `copy` is lossless: for every sample (and, with `--features shared-assets`, every
//! third-party asset), copying to .glb and to .gltf keeps the JSON and the accessor data;
//! GLB → GLB keeps the BIN chunk byte for byte. Every written file passes the Khronos
//! validator when it is installed (CI requires it).

use std::path::Path;

use crate::common::assets::{self, args};
use crate::common::validator;
use morphmix::gltf::{accessor, glb, Asset, Container, LoadOptions};
use serde_json::Value;

fn load(path: &Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The JSON with what a container change may legitimately rewrite taken out.
fn comparable(json: &Value, container_changed: bool) -> Value {
    let mut json = json.clone();
    if container_changed {
        let root = json.as_object_mut().expect("object root");
        root.remove("buffers");
        root.remove("bufferViews");
        if let Some(images) = root.get_mut("images").and_then(Value::as_array_mut) {
            for image in images {
                if let Some(image) = image.as_object_mut() {
                    // An image moves between a URI and a bufferView, and gains a MIME type.
                    image.remove("uri");
                    image.remove("bufferView");
                    image.remove("mimeType");
                }
            }
        }
    }
    json
}

/// Every accessor decodes to the same bits in both assets.
fn assert_same_accessor_data(a: &Asset, b: &Asset, what: &str) {
    let n = a.array("accessors").len();
    assert_eq!(n, b.array("accessors").len(), "{what}: accessor count");
    for i in 0..n {
        let (_, x) = accessor::read_f32(a, i, "test").unwrap_or_else(|e| panic!("{what}: {e}"));
        let (_, y) = accessor::read_f32(b, i, "test").unwrap_or_else(|e| panic!("{what}: {e}"));
        let xb: Vec<u32> = x.iter().map(|v| v.to_bits()).collect();
        let yb: Vec<u32> = y.iter().map(|v| v.to_bits()).collect();
        assert!(xb == yb, "{what}: accessor {i} differs");
    }
}

fn check_round_trip(input: &Path) {
    let original = load(input);
    let dir = tempfile::tempdir().unwrap();
    let mut written = Vec::new();
    for ext in ["glb", "gltf"] {
        let out = dir.path().join(format!("copy.{ext}"));
        assets::morphmix_ok(args!["copy", input, out]);
        let copy = load(&out);
        let changed = original.container() != Container::for_path(&out);
        let what = format!("{} → .{ext}", input.display());
        assert_eq!(comparable(original.json(), changed), comparable(copy.json(), changed), "{what}: JSON changed");
        assert_same_accessor_data(&original, &copy, &what);
        if !changed {
            assert_eq!(original.json(), copy.json(), "{what}: no JSON value may change");
        }
        if original.container() == Container::Glb && ext == "glb" {
            let a = std::fs::read(input).unwrap();
            let b = std::fs::read(&out).unwrap();
            assert_eq!(glb::parse(&a).unwrap().bin, glb::parse(&b).unwrap().bin, "{what}: BIN chunk changed");
        }
        written.push(out);
    }
    let paths: Vec<&Path> = written.iter().map(|p| p.as_path()).collect();
    if let Some(reports) = validator::validate(&paths) {
        for r in reports {
            assert_eq!(r.errors, 0, "validator errors in the copy of {}: {:?}", input.display(), r.messages);
        }
    }
}

#[test]
fn samples_round_trip() {
    for sample in assets::samples() {
        check_round_trip(&sample);
    }
}

#[cfg(feature = "shared-assets")]
#[test]
fn shared_assets_round_trip() {
    for asset in assets::shared_assets() {
        check_round_trip(&asset);
    }
}

#[cfg(feature = "shared-assets")]
#[test]
fn unknown_extensions_extras_and_root_properties_survive() {
    let catbot = assets::shared("vrm/catbot.vrm");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("catbot.gltf");
    assets::morphmix_ok(args!["copy", catbot, out]);
    let copy = load(&out);
    // VRM 0.x's extension, and the misspelt root property UniGLTF writes.
    assert!(copy.json().pointer("/extensions/VRM/blendShapeMaster").is_some());
    assert!(copy.json().get("extensionUsed").is_some());
    let cool = assets::shared("vrm/cool_loops.vrm");
    let out = dir.path().join("cool.glb");
    assets::morphmix_ok(args!["copy", cool, out]);
    assert_eq!(load(&cool).json(), load(&out).json());
}
