//! What morphmix does not understand it keeps: unknown extensions (also on
//! animations), unknown root properties, extras and `KHR_animation_pointer` channels,
//! through every container conversion.

use crate::common::assets::{self, args};
use crate::common::fixtures;
use morphmix::gltf::{Asset, LoadOptions};

#[test]
fn unknown_content_survives_glb_and_gltf_copies() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tri.glb");
    std::fs::write(&input, fixtures::triangle_glb()).unwrap();
    let original = Asset::load(&input, &LoadOptions::default()).unwrap();
    let gltf = dir.path().join("out/tri.gltf");
    std::fs::create_dir(dir.path().join("out")).unwrap();
    assets::morphmix_ok(args!["copy", input, gltf]);
    let back = dir.path().join("back.glb");
    assets::morphmix_ok(args!["copy", gltf, back]);
    for path in [&gltf, &back] {
        let copy = Asset::load(path, &LoadOptions::default()).unwrap();
        let json = copy.json();
        assert_eq!(json["futureRootProperty"], original.json()["futureRootProperty"]);
        assert_eq!(json["nodes"], original.json()["nodes"]);
        assert_eq!(json["animations"], original.json()["animations"]);
        assert_eq!(json["extensionsUsed"], original.json()["extensionsUsed"]);
        assert_eq!(json["meshes"], original.json()["meshes"]);
    }
    // The .gltf output got its buffer as a file named after it.
    assert!(dir.path().join("out/tri.bin").is_file());
    assert_eq!(Asset::load(&gltf, &LoadOptions::default()).unwrap().json()["buffers"][0]["uri"], "tri.bin");
}

#[test]
fn key_order_and_number_text_survive() {
    let (json, bin) = fixtures::triangle([[0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let text = fixtures::triangle_gltf(&json, &bin);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tri.gltf");
    std::fs::write(&input, &text).unwrap();
    let out = dir.path().join("copy.gltf");
    assets::morphmix_ok(args!["copy", input, out]);
    let written = std::fs::read_to_string(&out).unwrap();
    let keys = |s: &str| -> Vec<String> {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        v.as_object().unwrap().keys().cloned().collect()
    };
    assert_eq!(keys(&text), keys(&written));
    let compact: String = written.split_whitespace().collect();
    assert!(compact.contains(r#""nested":[true,null,1e-7]"#), "numbers keep their text: {compact}");
}

#[test]
fn copy_refuses_to_overwrite_its_input_unless_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tri.glb");
    let bytes = fixtures::triangle_glb();
    std::fs::write(&input, &bytes).unwrap();
    // A request that cannot be carried out as given is a usage error: exit 2.
    let out = assets::morphmix(args!["copy", input, input]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is the input asset") && err.contains("--in-place"), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), bytes, "the input is untouched");
    assets::morphmix_ok(args!["copy", input, input, "--in-place"]);
    assert!(Asset::load(&input, &LoadOptions::default()).is_ok());
}
