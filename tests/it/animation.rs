//! Animations on morph weights keep working when targets are added: every sampler that
//! drives the mesh's weights — LINEAR, STEP or CUBICSPLINE, by `weights` path or by
//! `KHR_animation_pointer` — gets an output with the old values and a 0 for each new
//! target, per key (and per in-tangent, value, out-tangent for CUBICSPLINE).

use crate::common::assets::{self, args};
use crate::common::{fixtures, validator};
use morphmix::gltf::{accessor, Asset, LoadOptions};
use serde_json::json;

#[test]
fn every_interpolation_gets_a_zero_column_for_the_new_target() {
    let (mut doc, mut bin) = fixtures::triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    // STEP sampler: 2 keys × 1 target; CUBICSPLINE: 2 keys × 3 × 1 target.
    let step_at = bin.len();
    bin.extend(fixtures::f32_bytes(&[0.25, 0.75]));
    let cubic_at = bin.len();
    bin.extend(fixtures::f32_bytes(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]));
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": step_at, "byteLength": 8}));
    views.push(json!({"buffer": 0, "byteOffset": cubic_at, "byteLength": 24}));
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": 5, "componentType": 5126, "count": 2, "type": "SCALAR"}));
    accessors.push(json!({"bufferView": 6, "componentType": 5126, "count": 6, "type": "SCALAR"}));
    let anims = doc["animations"].as_array_mut().unwrap();
    anims.push(json!({
        "name": "step and cubic",
        "samplers": [
            {"input": 3, "output": 5, "interpolation": "STEP"},
            {"input": 3, "output": 6, "interpolation": "CUBICSPLINE"}
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 0, "path": "weights"}},
            {"sampler": 1, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/nodes/0/weights"}}}}
        ]
    }));
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("anim.glb");
    std::fs::write(&input, morphmix::gltf::glb::write(doc.to_string().as_bytes(), Some(&bin)).unwrap()).unwrap();
    let recipe = dir.path().join("r.yaml");
    std::fs::write(&recipe, "version: 1\nregions:\n  corner: { sphere: { center: [0, 0, 0], radius: 0.1 } }\ntargets:\n  - { name: upCorner, regions: [ { region: corner, target: up } ] }\n").unwrap();
    let out = dir.path().join("out.glb");
    assets::morphmix_ok(args!["build", recipe, "-i", input, "-o", out]);

    let after = Asset::load(&out, &LoadOptions::default()).unwrap();
    let output = |a: usize, s: usize| {
        let index = after.json()["animations"][a]["samplers"][s]["output"].as_u64().unwrap() as usize;
        accessor::read_f32(&after, index, "test").unwrap().1
    };
    assert_eq!(output(0, 0), vec![0.0, 0.0, 1.0, 0.0], "LINEAR via pointer /meshes/0/weights");
    assert_eq!(output(1, 0), vec![0.25, 0.0, 0.75, 0.0], "STEP");
    assert_eq!(output(1, 1), vec![0.1, 0.0, 0.2, 0.0, 0.3, 0.0, 0.4, 0.0, 0.5, 0.0, 0.6, 0.0], "CUBICSPLINE");
    assert_eq!(after.json()["meshes"][0]["weights"], json!([0.0, 0.0]));
    assert_eq!(
        after.json()["animations"][0]["extensions"],
        doc["animations"][0]["extensions"],
        "unknown extension kept"
    );
    if let Some(r) = validator::validate(&[&out]) {
        assert_eq!(r[0].errors, 0, "{:?}", r[0].messages);
    }
}
