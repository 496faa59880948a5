//! The accessor decoder on hand-built files with exact expected values: normalized
//! integers, strides, matrix column padding, sparse over a bufferView, sparse over
//! zeros, zero-filled accessors, and indices of every width.

use std::path::Path;

use base64::Engine as _;
use morphmix::gltf::{accessor, Asset, LoadOptions};
use serde_json::json;

fn asset_with(bytes: &[u8], buffer_views: serde_json::Value, accessors: serde_json::Value) -> Asset {
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes));
    let doc = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": buffer_views,
        "accessors": accessors,
    });
    // The decoder's own checks are under test, so the load's document checks (which would
    // refuse the lying accessors first) let the document through.
    let options = LoadOptions { allow_invalid: true, ..LoadOptions::default() };
    Asset::from_bytes(doc.to_string().as_bytes(), None, Path::new("."), &options).unwrap()
}

fn f32s(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn normalized_integers_follow_the_spec() {
    let mut bytes = vec![0u8, 255, 128, 51]; // u8 VEC2 ×2
    bytes.extend([0x80u8, 0x81, 0x7f, 0x00]); // i8: -128, -127, 127, 0
    bytes.extend([0x00, 0x80, 0xff, 0x7f]); // i16: -32768, 32767
    bytes.extend([0xff, 0xff, 0x00, 0x00]); // u16: 65535, 0
    let asset = asset_with(
        &bytes,
        json!([{"buffer": 0, "byteLength": 16}]),
        json!([
            {"bufferView": 0, "componentType": 5121, "normalized": true, "count": 2, "type": "VEC2"},
            {"bufferView": 0, "byteOffset": 4, "componentType": 5120, "normalized": true, "count": 4, "type": "SCALAR"},
            {"bufferView": 0, "byteOffset": 8, "componentType": 5122, "normalized": true, "count": 2, "type": "SCALAR"},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5123, "normalized": true, "count": 2, "type": "SCALAR"},
            {"bufferView": 0, "byteOffset": 4, "componentType": 5120, "count": 4, "type": "SCALAR"},
        ]),
    );
    let read = |i| accessor::read_f32(&asset, i, "test").unwrap().1;
    assert_eq!(read(0), vec![0.0, 1.0, 128.0 / 255.0, 0.2]);
    assert_eq!(read(1), vec![-1.0, -1.0, 1.0, 0.0]);
    assert_eq!(read(2), vec![-1.0, 1.0]);
    assert_eq!(read(3), vec![1.0, 0.0]);
    assert_eq!(read(4), vec![-128.0, -127.0, 127.0, 0.0]);
}

#[test]
fn byte_stride_skips_interleaved_bytes() {
    let bytes = f32s(&[1.0, 2.0, 3.0, 99.0, 4.0, 5.0, 6.0, 99.0]);
    let asset = asset_with(
        &bytes,
        json!([{"buffer": 0, "byteLength": 32, "byteStride": 16}]),
        json!([
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 2, "type": "SCALAR"},
        ]),
    );
    assert_eq!(accessor::read_f32(&asset, 0, "t").unwrap().1, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(accessor::read_f32(&asset, 1, "t").unwrap().1, vec![99.0, 99.0]);
}

#[test]
fn matrix_columns_are_padded_to_four_bytes() {
    let bytes = [1u8, 2, 0, 0, 3, 4, 0, 0];
    let asset = asset_with(
        &bytes,
        json!([{"buffer": 0, "byteLength": 8}]),
        json!([{"bufferView": 0, "componentType": 5121, "count": 1, "type": "MAT2"}]),
    );
    assert_eq!(accessor::read_f32(&asset, 0, "t").unwrap().1, vec![1.0, 2.0, 3.0, 4.0]);
}

#[test]
fn sparse_over_a_buffer_view_and_over_zeros() {
    let mut bytes = f32s(&[1.0, 2.0, 3.0, 4.0]); // base, view 0 @0
    bytes.extend([1u8, 0, 3, 0]); // u16 indices 1, 3: view 1 @16
    bytes.extend(f32s(&[20.0, 40.0])); // values: view 2 @20
    bytes.extend([0u8, 2, 0, 0]); // u8 indices 0, 2 (+pad): view 3 @28
    bytes.extend(f32s(&[5.0, 6.0])); // values: view 4 @32
    let asset = asset_with(
        &bytes,
        json!([
            {"buffer": 0, "byteLength": 16},
            {"buffer": 0, "byteOffset": 16, "byteLength": 4},
            {"buffer": 0, "byteOffset": 20, "byteLength": 8},
            {"buffer": 0, "byteOffset": 28, "byteLength": 2},
            {"buffer": 0, "byteOffset": 32, "byteLength": 8},
        ]),
        json!([
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "SCALAR",
             "sparse": {"count": 2, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 2}}},
            {"componentType": 5126, "count": 4, "type": "SCALAR",
             "sparse": {"count": 2, "indices": {"bufferView": 3, "componentType": 5121}, "values": {"bufferView": 4}}},
            {"componentType": 5126, "count": 3, "type": "VEC3"},
        ]),
    );
    assert_eq!(accessor::read_f32(&asset, 0, "t").unwrap().1, vec![1.0, 20.0, 3.0, 40.0]);
    assert_eq!(accessor::read_f32(&asset, 1, "t").unwrap().1, vec![5.0, 0.0, 6.0, 0.0]);
    assert_eq!(accessor::read_f32(&asset, 2, "t").unwrap().1, vec![0.0; 9]);
}

#[test]
fn indices_of_every_width() {
    let mut bytes = vec![7u8, 8, 9, 0];
    bytes.extend([1u8, 1, 2, 0]); // u16 257, 2
    bytes.extend(70_000u32.to_le_bytes());
    let asset = asset_with(
        &bytes,
        json!([{"buffer": 0, "byteLength": 12}]),
        json!([
            {"bufferView": 0, "componentType": 5121, "count": 3, "type": "SCALAR"},
            {"bufferView": 0, "byteOffset": 4, "componentType": 5123, "count": 2, "type": "SCALAR"},
            {"bufferView": 0, "byteOffset": 8, "componentType": 5125, "count": 1, "type": "SCALAR"},
            {"bufferView": 0, "componentType": 5126, "count": 1, "type": "SCALAR"},
        ]),
    );
    assert_eq!(accessor::read_indices(&asset, 0, "t").unwrap(), vec![7, 8, 9]);
    assert_eq!(accessor::read_indices(&asset, 1, "t").unwrap(), vec![257, 2]);
    assert_eq!(accessor::read_indices(&asset, 2, "t").unwrap(), vec![70_000]);
    assert!(accessor::read_indices(&asset, 3, "t").is_err(), "float indices are refused");
}

#[test]
fn lying_accessors_are_errors_naming_the_accessor() {
    let bytes = f32s(&[1.0, 2.0, 3.0, 4.0]);
    let asset = asset_with(
        &bytes,
        json!([{"buffer": 0, "byteLength": 16}, {"buffer": 0, "byteOffset": 8, "byteLength": 16}]),
        json!([
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": 1, "type": "SCALAR"},
            {"bufferView": 7, "componentType": 5126, "count": 1, "type": "SCALAR"},
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "SCALAR",
             "sparse": {"count": 2, "indices": {"bufferView": 0, "componentType": 5121}, "values": {"bufferView": 0}}},
        ]),
    );
    let cases = [
        (0, "/accessors/0: 2 elements of 12 bytes"),
        (1, "/bufferViews/1: bytes 8..24 run past the end of buffer 0"),
        (2, "bufferViews[7] does not exist"),
        (3, "sparse indices must strictly increase"),
    ];
    for (i, expected) in cases {
        let err = accessor::read_f32(&asset, i, "t").unwrap_err().to_string();
        assert!(err.contains(expected), "accessor {i}: {err:?} should contain {expected:?}");
    }
}
