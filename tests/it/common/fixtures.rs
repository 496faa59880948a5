//! Small glTF files built in code for tests: one triangle with a morph target, and
//! ways to break it.

#![allow(dead_code)]

use base64::Engine as _;
use serde_json::{json, Value};

/// Little-endian bytes of f32 values.
pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A triangle (3 vertices, u16 indices) with one POSITION target named "up", plus an
/// unknown root property, extras, an unknown extension on an animation and a
/// `KHR_animation_pointer` channel. Returns (JSON, BIN bytes); buffer 0 has no URI.
pub fn triangle(positions: [[f32; 3]; 3]) -> (Value, Vec<u8>) {
    let mut bin = f32_bytes(&positions.concat()); // 0..36 positions
    bin.extend(f32_bytes(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])); // 36..72 target
    bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]); // 72..80 indices (+2 pad)
    bin.extend(f32_bytes(&[0.0, 1.0])); // 80..88 times
    bin.extend(f32_bytes(&[0.0, 1.0])); // 88..96 weights
    let min = |k: usize| positions.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min);
    let max = |k: usize| positions.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max);
    let json = json!({
        "asset": {"version": "2.0", "generator": "morphmix tests"},
        "extensionsUsed": ["KHR_animation_pointer", "EXT_unknown_thing"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "extras": {"keep": [1, 2.5, "x"]}}],
        "meshes": [{
            "name": "Tri",
            "extras": {"targetNames": ["up"]},
            "weights": [0.0],
            "primitives": [{"attributes": {"POSITION": 0}, "indices": 2, "targets": [{"POSITION": 1}]}]
        }],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [min(0), min(1), min(2)], "max": [max(0), max(1), max(2)]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 1.0]},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 4, "componentType": 5126, "count": 2, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36, "target": 34962},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36, "target": 34962},
            {"buffer": 0, "byteOffset": 72, "byteLength": 6, "target": 34963},
            {"buffer": 0, "byteOffset": 80, "byteLength": 8},
            {"buffer": 0, "byteOffset": 88, "byteLength": 8}
        ],
        "buffers": [{"byteLength": bin.len()}],
        "animations": [{
            "name": "pointer",
            "extensions": {"EXT_unknown_thing": {"answer": 42}},
            "samplers": [{"input": 3, "output": 4, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/meshes/0/weights"}}}}]
        }],
        "futureRootProperty": {"nested": [true, null, 1e-7]}
    });
    (json, bin)
}

/// The triangle as GLB bytes.
pub fn triangle_glb() -> Vec<u8> {
    let (json, bin) = triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).expect("small GLB")
}

/// The triangle as `.gltf` JSON with its buffer as a data URI.
pub fn triangle_gltf(json: &Value, bin: &[u8]) -> String {
    let mut json = json.clone();
    json["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bin)
    ));
    json.to_string()
}

/// Appends `bytes` to a fixture's BIN (4-aligned) as a new bufferView, growing buffer 0;
/// returns the view's index.
pub fn append_view(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8]) -> usize {
    bin.resize(bin.len().next_multiple_of(4), 0);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    let views = json["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
    let index = views.len() - 1;
    json["buffers"][0]["byteLength"] = json!(bin.len());
    index
}
