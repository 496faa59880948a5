//! Malformed input gives exit code 1, a message naming the file and the place, and no
//! output file. One case per way of breaking a file.

use std::path::Path;

use crate::common::assets::{self, args};
use crate::common::fixtures;
use serde_json::json;

/// Writes `bytes` as `name`, runs `copy` on it and checks the failure.
fn assert_rejected(name: &str, bytes: &[u8], extra_files: &[(&str, &[u8])], expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(name);
    std::fs::write(&input, bytes).unwrap();
    for (n, b) in extra_files {
        std::fs::write(dir.path().join(n), b).unwrap();
    }
    for command in ["copy", "inspect"] {
        let out = dir.path().join("out.glb");
        let err = if command == "copy" {
            assets::morphmix_fails(args![command, input, out])
        } else {
            assets::morphmix_fails(args![command, input])
        };
        assert!(err.contains(name), "{command} {name}: message should name the file: {err}");
        for e in expected {
            assert!(err.contains(e), "{command} {name}: {err:?} should contain {e:?}");
        }
        assert!(!out.exists(), "{command} {name}: no output may be written");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| n.to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }
}

fn broken(edit: impl FnOnce(&mut serde_json::Value, &mut Vec<u8>)) -> Vec<u8> {
    let (mut json, mut bin) = fixtures::triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    edit(&mut json, &mut bin);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

#[test]
fn truncated_glb() {
    let glb = fixtures::triangle_glb();
    assert_rejected("cut.glb", &glb[..glb.len() / 2], &[], &["byte 8", "truncated"]);
}

#[test]
fn wrong_magic() {
    let mut glb = fixtures::triangle_glb();
    glb[..4].copy_from_slice(b"gLTF");
    assert_rejected("magic.glb", &glb, &[], &["byte 0", "not a GLB file"]);
}

#[test]
fn invalid_json() {
    assert_rejected(
        "broken.gltf",
        br#"{"asset": {"version": "2.0"}, "meshes": [ }"#,
        &[],
        &["line 1 column", "invalid JSON"],
    );
}

#[test]
fn missing_external_buffer() {
    let (mut json, _) = fixtures::triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    json["buffers"][0]["uri"] = json!("geometry.bin");
    assert_rejected(
        "nobuf.gltf",
        json.to_string().as_bytes(),
        &[],
        &["geometry.bin", "/buffers/0/uri", "cannot read the external buffer"],
    );
}

#[test]
fn buffer_uri_outside_the_folder() {
    let (mut json, _) = fixtures::triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    json["buffers"][0]["uri"] = json!("../../etc/geometry.bin");
    assert_rejected(
        "escape.gltf",
        json.to_string().as_bytes(),
        &[],
        &["/buffers/0/uri", "outside the asset's folder", "--allow-outside-uris"],
    );
}

#[test]
fn accessor_out_of_its_buffer_view() {
    let glb = broken(|json, _| json["accessors"][0]["count"] = json!(4));
    assert_rejected("long.glb", &glb, &[], &["/accessors/0", "run past bufferView 0"]);
}

#[test]
fn index_out_of_range() {
    let glb = broken(|_, bin| bin[72..74].copy_from_slice(&9u16.to_le_bytes()));
    assert_rejected("index.glb", &glb, &[], &["/meshes/0/primitives/0/indices", "index 9", "3 vertices"]);
}

#[test]
fn nan_positions() {
    let glb = broken(|_, bin| bin[4..8].copy_from_slice(&f32::NAN.to_le_bytes()));
    assert_rejected("nan.glb", &glb, &[], &["/accessors/0", "not finite"]);
}

#[test]
fn required_draco_is_refused_with_a_way_out() {
    let glb = broken(|json, _| {
        json["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    });
    assert_rejected(
        "draco.glb",
        &glb,
        &[],
        &["/extensionsRequired", "KHR_draco_mesh_compression", "hint: decompress it first", "@gltf-transform/cli copy"],
    );
}

#[test]
fn nothing_is_written_when_the_output_folder_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tri.glb");
    std::fs::write(&input, fixtures::triangle_glb()).unwrap();
    let out = dir.path().join("no/such/dir/out.glb");
    let err = assets::morphmix_fails(args!["copy", input, out]);
    assert!(err.contains("folder does not exist"), "{err}");
    assert!(!Path::new(&out).exists());
}
