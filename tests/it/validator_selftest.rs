//! Self-test of `common::validator`: a hand-written triangle with one morph target
//! passes the Khronos validator, embedded (data URI) and with its buffer in a file
//! beside it; the same asset with a wrong accessor `min`, or a missing buffer file,
//! fails. Needs no shared assets; skipped, with a message, when the validator is not
//! installed and `MORPHMIX_REQUIRE_VALIDATOR` is not `1`.

use std::path::Path;

use crate::common::validator::{assert_valid, validate};

/// The triangle (0,0,0), (1,0,0), (0,1,0), then a target moving the third vertex by
/// +0.5 in z: 72 bytes of little-endian f32.
const BUFFER_BASE64: &str =
    "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA/";

/// A minimal glTF with one morph target; `BUFFER_URI` and `POSITION_MIN` are replaced.
const TRIANGLE: &str = r#"{
  "asset": { "version": "2.0" },
  "scene": 0,
  "scenes": [{ "nodes": [0] }],
  "nodes": [{ "mesh": 0 }],
  "meshes": [{
    "primitives": [{ "attributes": { "POSITION": 0 }, "targets": [{ "POSITION": 1 }] }],
    "weights": [0.0],
    "extras": { "targetNames": ["lift"] }
  }],
  "accessors": [
    { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
      "min": POSITION_MIN, "max": [1.0, 1.0, 0.0] },
    { "bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3",
      "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 0.5] }
  ],
  "bufferViews": [
    { "buffer": 0, "byteLength": 36, "target": 34962 },
    { "buffer": 0, "byteOffset": 36, "byteLength": 36, "target": 34962 }
  ],
  "buffers": [{ "byteLength": 72, "uri": "BUFFER_URI" }]
}"#;

fn triangle(buffer_uri: &str, position_min: &str) -> String {
    TRIANGLE.replace("BUFFER_URI", buffer_uri).replace("POSITION_MIN", position_min)
}

fn embedded_uri() -> String {
    format!("data:application/octet-stream;base64,{BUFFER_BASE64}")
}

fn write(dir: &Path, name: &str, contents: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn valid_triangles_have_no_errors() {
    let dir = tempfile::tempdir().unwrap();
    let embedded = write(dir.path(), "embedded.gltf", &triangle(&embedded_uri(), "[0.0, 0.0, 0.0]"));
    // An external buffer, read relative to the asset; the space tests URI decoding.
    use base64::Engine as _;
    let bytes = base64::engine::general_purpose::STANDARD.decode(BUFFER_BASE64).unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("sub/tri angle.bin"), bytes).unwrap();
    let external = write(dir.path(), "sub/external.gltf", &triangle("tri%20angle.bin", "[0.0, 0.0, 0.0]"));

    assert_valid(&[&embedded, &external]);
    let Some(reports) = validate(&[&embedded, &external]) else {
        return;
    };
    assert_eq!(reports[0].file, embedded);
    assert_eq!(reports[1].file, external);
    for report in &reports {
        assert!(report.messages.is_empty(), "expected no issues at all in {report}");
    }
}

#[test]
fn broken_triangles_have_errors() {
    let dir = tempfile::tempdir().unwrap();
    let wrong_min = write(dir.path(), "wrong_min.gltf", &triangle(&embedded_uri(), "[0.0, -1.0, 0.0]"));
    let missing_buffer = write(dir.path(), "missing_buffer.gltf", &triangle("missing.bin", "[0.0, 0.0, 0.0]"));

    let Some(reports) = validate(&[&wrong_min, &missing_buffer]) else {
        return;
    };
    for (report, code) in reports.iter().zip(["ACCESSOR_MIN_MISMATCH", "IO_ERROR"]) {
        assert!(report.errors > 0, "expected errors in {report}");
        assert!(report.error_messages().any(|m| m.code == code), "expected {code} in {report}");
    }
}
