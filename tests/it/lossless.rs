//! What morphmix does not understand it keeps: unknown extensions (also on
//! animations), unknown root properties, extras and `KHR_animation_pointer` channels,
//! through every container conversion; and what is valid glTF it copies, buffers
//! without data included, telling what it cannot carry into a container (`cannot
//! copy`) apart from what is invalid.

use crate::common::assets::{self, args};
use crate::common::{fixtures, validator};
use morphmix::gltf::{Asset, LoadOptions};
use serde_json::{json, Value};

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

/// Writes `text` as `name` in `dir`; the validator (when installed) finds no error in
/// it.
fn valid_input(dir: &std::path::Path, name: &str, text: &[u8]) -> std::path::PathBuf {
    let input = dir.join(name);
    std::fs::write(&input, text).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert_eq!(reports[0].errors, 0, "{name}: the validator refuses it: {}", reports[0]);
    }
    input
}

/// Copies `input` to `output`: the exit code and stderr.
fn copy(input: &std::path::Path, output: &std::path::Path) -> (Option<i32>, String) {
    let out = assets::morphmix(args!["copy", input, output]);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Buffers without a uri and without data are valid glTF (placeholders an application
/// fills): `copy` keeps them as they are (issue 39). A mesh whose data lies in one is
/// written through unchecked, with a warning; only a GLB that would need such a buffer
/// as its BIN chunk cannot be written, and says so as `cannot copy`, not `invalid`.
#[test]
fn buffers_without_data_are_kept_as_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = fixtures::triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    // Beside the triangle's data: a placeholder buffer, and a view into it.
    let mut beside: Value = serde_json::from_str(&fixtures::triangle_gltf(&json, &bin)).unwrap();
    beside["buffers"].as_array_mut().unwrap().push(json!({"byteLength": 8, "name": "filled later"}));
    beside["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 1, "byteLength": 8}));
    let input = valid_input(dir.path(), "beside.gltf", beside.to_string().as_bytes());
    for out in ["beside-out.gltf", "beside-out.glb"] {
        let out = dir.path().join(out);
        let (code, stderr) = copy(&input, &out);
        assert_eq!(code, Some(0), "{stderr}");
        let copied = Asset::load(&out, &LoadOptions::default()).unwrap();
        let buffers = copied.array("buffers");
        assert_eq!(buffers.last(), Some(&json!({"byteLength": 8, "name": "filled later"})), "{}", out.display());
        let view = copied.array("bufferViews").last().unwrap();
        assert_eq!(view["buffer"], json!(buffers.len() - 1), "the view follows its buffer");
        validator::assert_valid(&[&out]);
    }
    // The same triangle as a GLB with a placeholder second buffer, GLB to GLB.
    let glb = crate::load_checks::triangle_glb(|json, _| {
        json["buffers"].as_array_mut().unwrap().push(json!({"byteLength": 1024}));
    });
    let input = valid_input(dir.path(), "placeholder.glb", &glb);
    let out = dir.path().join("placeholder-out.glb");
    assert_eq!(copy(&input, &out).0, Some(0));
    let copied = Asset::load(&out, &LoadOptions::default()).unwrap();
    assert_eq!(copied.array("buffers")[1], json!({"byteLength": 1024}));

    // No buffer with data at all, and a mesh over the placeholder.
    let accessor =
        json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]});
    let only = json!({
        "asset": {"version": "2.0"},
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [accessor],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "buffers": [{"byteLength": 36}]
    });
    let input = valid_input(dir.path(), "only.gltf", only.to_string().as_bytes());
    let out = dir.path().join("only-out.gltf");
    let (code, stderr) = copy(&input, &out);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("warning: /meshes/0: written through unchecked"), "{stderr}");
    assert!(stderr.contains("buffer 0, which has no data"), "{stderr}");
    let copied: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(copied, only, "the document is written as it was");
    let (code, stderr) = copy(&input, &dir.path().join("only-out.glb"));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("error: cannot copy:") && stderr.contains("only.gltf: /buffers/0:"), "{stderr}");
    assert!(stderr.contains("copy into a .gltf instead"), "{stderr}");
}

/// Valid inputs of forms morphmix once refused (issue 39), each copied: a primitive
/// without POSITION, a buffer's data URI that is not base64, an accessor of a type glTF
/// does not list that nothing reads, a byte MAT2 accessor whose last column's padding
/// lies past its view, and, into a `.gltf`, an image of a format morphmix cannot tell
/// (which a GLB could not embed: `cannot copy`).
#[test]
fn valid_inputs_of_rarer_forms_are_copied() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "a mesh whose primitive has no POSITION",
            crate::load_checks::triangle_glb(|json, bin| {
                let normals = crate::value_rules::float_accessor(json, bin, "VEC3", &[0.0, 0.0, 1.0].repeat(4));
                json["meshes"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"primitives": [{"attributes": {"NORMAL": normals}}]}));
            }),
        ),
        (
            "a percent-encoded data URI",
            crate::load_checks::triangle_glb(|json, _| {
                let buffers = json["buffers"].as_array_mut().unwrap();
                buffers.push(json!({"uri": "data:application/gltf-buffer,%01%02AB", "byteLength": 4}));
            }),
        ),
        (
            "an accessor of type VEC5",
            crate::load_checks::triangle_glb(|json, _| {
                json["accessors"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"componentType": 5126, "count": 3, "type": "VEC5"}));
            }),
        ),
        (
            "two byte MAT2 in 14 bytes",
            crate::load_checks::triangle_glb(|json, bin| {
                let view = fixtures::append_view(json, bin, &[1, 2, 0, 0, 3, 4, 0, 0, 5, 6, 0, 0, 7, 8]);
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"bufferView": view, "componentType": 5121, "count": 2, "type": "MAT2"}));
            }),
        ),
    ];
    for (i, (label, glb)) in cases.into_iter().enumerate() {
        let input = valid_input(dir.path(), &format!("case{i}.glb"), &glb);
        for ext in ["glb", "gltf"] {
            let out = dir.path().join(format!("case{i}-out.{ext}"));
            let (code, stderr) = copy(&input, &out);
            assert_eq!(code, Some(0), "{label} into .{ext}: {stderr}");
            validator::assert_valid(&[&out]);
        }
    }
    let percent = Asset::load(&dir.path().join("case1-out.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(percent.array("buffers")[1]["uri"], "data:application/gltf-buffer,%01%02AB", "kept as written");
    assert_eq!(percent.buffers()[1].to_vec(), [1, 2, b'A', b'B']);

    // An image morphmix cannot tell the format of: kept by its uri in a .gltf, refused
    // for a GLB, which would have to embed it with a mimeType.
    std::fs::write(dir.path().join("mystery.img"), b"\x90PNG\r\n\x1a\n\x00").unwrap();
    let doc = json!({"asset": {"version": "2.0"}, "images": [{"uri": "mystery.img"}]});
    let input = valid_input(dir.path(), "mystery.gltf", doc.to_string().as_bytes());
    let sub = dir.path().join("out");
    std::fs::create_dir(&sub).unwrap();
    let (code, stderr) = copy(&input, &sub.join("mystery.gltf"));
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(std::fs::read(sub.join("mystery.img")).unwrap(), b"\x90PNG\r\n\x1a\n\x00");
    let (code, stderr) = copy(&input, &sub.join("mystery.glb"));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("error: cannot copy:") && stderr.contains("/images/0/uri"), "{stderr}");
}

/// A primitive without POSITION is valid, and `copy` checks its other attributes; a
/// build on its mesh cannot give it morph targets (glTF gives every primitive of a mesh
/// the same ones), and says so as a limit of its own, not as an invalid input.
#[test]
fn a_build_on_a_mesh_with_a_primitive_without_position_is_refused_as_unsupported() {
    let dir = tempfile::tempdir().unwrap();
    let glb = crate::load_checks::triangle_glb(|json, bin| {
        let normals = crate::value_rules::float_accessor(json, bin, "VEC3", &[0.0, 0.0, 1.0].repeat(3));
        let deltas = crate::value_rules::float_accessor(json, bin, "VEC3", &[0.0; 9]);
        let primitive = json!({"attributes": {"NORMAL": normals}, "targets": [{"NORMAL": deltas}]});
        json["meshes"][0]["primitives"].as_array_mut().unwrap().push(primitive);
    });
    let input = valid_input(dir.path(), "two.glb", &glb);
    assert_eq!(copy(&input, &dir.path().join("copied.glb")).0, Some(0));
    let recipe = crate::load_checks::recipe(dir.path(), "up");
    let out = assets::morphmix(args!["build", recipe, "-i", input, "-o", dir.path().join("built.glb")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/meshes/0/primitives/1/attributes: primitive without POSITION"), "{stderr}");
    assert!(!stderr.contains("invalid:"), "{stderr}");
}
