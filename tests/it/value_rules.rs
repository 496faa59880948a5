//! Values that break a rule of their use, which the Khronos validator reports as an
//! error and an output would inherit: normals and tangents of unit length, colours in
//! 0..1, no primitive-restart index, finite floats everywhere, increasing key times,
//! unit rotation keys, joints the skin has and weights that sum to 1, inverse bind
//! matrices with a last row of 0, 0, 0, 1. Each is refused through the CLI as the load
//! checks are (exit 1 within a second, the pointer named, nothing written, written with
//! a warning under `--allow-invalid`), and values just inside the validator's
//! tolerances are accepted by both.

use std::path::Path;

use crate::common::{fixtures, validator};
use crate::load_checks::{os, refuse_all, run, triangle_glb, Refusal};
use serde_json::{json, Value};

/// Appends a float accessor of `kind` holding `values` and returns its index.
pub(crate) fn float_accessor(json: &mut Value, bin: &mut Vec<u8>, kind: &str, values: &[f32]) -> usize {
    let components = match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => panic!("no such type {kind}"),
    };
    let view = fixtures::append_view(json, bin, &fixtures::f32_bytes(values));
    let accessors = json["accessors"].as_array_mut().unwrap();
    let count = values.len() / components;
    accessors.push(json!({"bufferView": view, "componentType": 5126, "count": count, "type": kind}));
    accessors.len() - 1
}

/// Gives the triangle's primitive a float attribute `name` of `kind` holding `values`.
fn attribute(json: &mut Value, bin: &mut Vec<u8>, name: &str, kind: &str, values: &[f32]) {
    let a = float_accessor(json, bin, kind, values);
    json["meshes"][0]["primitives"][0]["attributes"][name] = json!(a);
}

const UP: [f32; 9] = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0];

/// The triangle with normals `normals`.
fn with_normals(normals: &[f32]) -> Vec<u8> {
    triangle_glb(|json, bin| attribute(json, bin, "NORMAL", "VEC3", normals))
}

/// The triangle with up normals and tangents `tangents`.
fn with_tangents(tangents: &[f32]) -> Vec<u8> {
    triangle_glb(|json, bin| {
        attribute(json, bin, "NORMAL", "VEC3", &UP);
        attribute(json, bin, "TANGENT", "VEC4", tangents);
    })
}

/// The triangle with an animation of node 0's rotation through keys `keys` (VEC4) at
/// the triangle animation's two times, interpolated by `interpolation`.
fn with_rotation_keys(keys: &[f32], interpolation: &str) -> Vec<u8> {
    triangle_glb(|json, bin| {
        let output = float_accessor(json, bin, "VEC4", keys);
        let animation = &mut json["animations"][0];
        animation["samplers"]
            .as_array_mut()
            .unwrap()
            .push(json!({"input": 3, "output": output, "interpolation": interpolation}));
        animation["channels"]
            .as_array_mut()
            .unwrap()
            .push(json!({"sampler": 1, "target": {"node": 0, "path": "rotation"}}));
    })
}

/// The triangle's animation with times `times` (its declared bounds kept true).
fn with_times(times: [f32; 2]) -> Vec<u8> {
    triangle_glb(|json, bin| {
        bin[80..88].copy_from_slice(&fixtures::f32_bytes(&times));
        json["accessors"][3]["min"] = json!([times[0].min(times[1])]);
        json["accessors"][3]["max"] = json!([times[0].max(times[1])]);
    })
}

/// The triangle with 253 more vertices inside it (so 256 in all) and one-byte indices
/// (0, 1, `last`).
fn with_byte_indices(last: u8) -> Vec<u8> {
    triangle_glb(|json, bin| {
        let mut positions = crate::load_checks::TRIANGLE.concat();
        positions.extend([0.25, 0.25, 0.0].repeat(253));
        let mut deltas = vec![0.0f32; 3 * 256];
        deltas[2] = 1.0;
        deltas[5] = 1.0;
        let p = float_accessor(json, bin, "VEC3", &positions);
        let d = float_accessor(json, bin, "VEC3", &deltas);
        json["accessors"][p]["min"] = json!([0.0, 0.0, 0.0]);
        json["accessors"][p]["max"] = json!([1.0, 1.0, 0.0]);
        json["accessors"][d]["min"] = json!([0.0, 0.0, 0.0]);
        json["accessors"][d]["max"] = json!([0.0, 0.0, 1.0]);
        let view = fixtures::append_view(json, bin, &[0, 1, last]);
        let accessors = json["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": view, "componentType": 5121, "count": 3, "type": "SCALAR"}));
        let i = accessors.len() - 1;
        let primitive = &mut json["meshes"][0]["primitives"][0];
        primitive["attributes"]["POSITION"] = json!(p);
        primitive["targets"][0]["POSITION"] = json!(d);
        primitive["indices"] = json!(i);
    })
}

/// The vertex of the skinned fixture whose influences the cases set.
const VERTEX: usize = 3;

/// The skinned fixture (25 vertices, one joint) with a skin of `joints` joints (the
/// first one's children), whose vertex [`VERTEX`] has the influences `joints_of` and
/// `weights_of` (every other vertex: joint 0, weight 1), after `edit`.
pub(crate) fn skinned(
    joints: usize,
    joints_of: [u8; 4],
    weights_of: [f32; 4],
    edit: impl FnOnce(&mut Value, &mut Vec<u8>),
) -> Vec<u8> {
    let source = fixtures::skinned_glb();
    let chunks = morphmix::gltf::glb::parse(&source).unwrap();
    let mut json: Value = serde_json::from_slice(chunks.json).unwrap();
    let mut bin = chunks.bin.unwrap().to_vec();
    let first_joint = json["skins"][0]["joints"][0].as_u64().unwrap() as usize;
    let mut skin_joints = vec![first_joint];
    for j in 1..joints {
        let nodes = json["nodes"].as_array_mut().unwrap();
        nodes.push(json!({"name": format!("Joint{j}")}));
        skin_joints.push(nodes.len() - 1);
    }
    if joints > 1 {
        json["nodes"][first_joint]["children"] = json!(skin_joints[1..]);
    }
    json["skins"][0]["joints"] = json!(skin_joints);
    let identity = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let matrices = float_accessor(&mut json, &mut bin, "MAT4", &identity.repeat(joints));
    json["skins"][0]["inverseBindMatrices"] = json!(matrices);
    let vertices = json["accessors"]
        [json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize]["count"]
        .as_u64()
        .unwrap() as usize;
    let mut joint_bytes = vec![0u8; 4 * vertices];
    joint_bytes[4 * VERTEX..4 * VERTEX + 4].copy_from_slice(&joints_of);
    let mut weights = [1.0, 0.0, 0.0, 0.0].repeat(vertices);
    weights[4 * VERTEX..4 * VERTEX + 4].copy_from_slice(&weights_of);
    let joint_view = fixtures::append_view(&mut json, &mut bin, &joint_bytes);
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": joint_view, "componentType": 5121, "count": vertices, "type": "VEC4"}));
    let joint_accessor = accessors.len() - 1;
    let weight_accessor = float_accessor(&mut json, &mut bin, "VEC4", &weights);
    let attributes = &mut json["meshes"][0]["primitives"][0]["attributes"];
    attributes["JOINTS_0"] = json!(joint_accessor);
    attributes["WEIGHTS_0"] = json!(weight_accessor);
    edit(&mut json, &mut bin);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

#[test]
fn vertex_attributes_that_break_a_rule_of_their_semantic_are_refused() {
    let normals = |v1: [f32; 3]| [&UP[..3], &v1[..], &UP[6..]].concat();
    let cases = vec![
        Refusal {
            label: "a normal of length 0.5",
            glb: with_normals(&normals([0.0, 0.0, 0.5])),
            expected: vec!["/meshes/0/primitives/0/attributes/NORMAL", "the normal of vertex 1 has length 0.5"],
            code: Some("ACCESSOR_VECTOR3_NON_UNIT"),
        },
        Refusal {
            label: "a normal of length 1.0068, just past the validator's tolerance",
            glb: with_normals(&normals([0.0, 0.0, 1.0068])),
            expected: vec!["/meshes/0/primitives/0/attributes/NORMAL", "vertex 1 has length 1.0068"],
            code: Some("ACCESSOR_VECTOR3_NON_UNIT"),
        },
        Refusal {
            label: "a tangent with w = 0",
            glb: with_tangents(&[1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0]),
            expected: vec!["/meshes/0/primitives/0/attributes/TANGENT", "vertex 1 has w = 0, but w must be 1 or -1"],
            code: Some("ACCESSOR_INVALID_SIGN"),
        },
        Refusal {
            label: "a tangent of length 2",
            glb: with_tangents(&[2.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 1.0]),
            expected: vec![
                "/meshes/0/primitives/0/attributes/TANGENT",
                "the tangent of vertex 0 has length 2",
                "2 like it in all, among its 3 tangents",
            ],
            code: Some("ACCESSOR_VECTOR3_NON_UNIT"),
        },
        Refusal {
            label: "a float colour of 1.5",
            glb: triangle_glb(|json, bin| {
                attribute(json, bin, "COLOR_0", "VEC3", &[1.0, 1.0, 1.0, 0.5, 1.5, 0.5, 0.0, 0.0, 0.0]);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes/COLOR_0", "component 1 of color 1 is 1.5, outside 0..1"],
            code: Some("ACCESSOR_NON_CLAMPED"),
        },
        Refusal {
            label: "a NaN texture coordinate",
            glb: triangle_glb(|json, bin| {
                attribute(json, bin, "TEXCOORD_0", "VEC2", &[0.0, 0.0, 1.0, f32::NAN, 0.0, 1.0]);
            }),
            expected: vec!["/accessors/5", "element 1 is not finite"],
            code: Some("ACCESSOR_INVALID_FLOAT"),
        },
        Refusal {
            label: "an infinite value in an accessor nothing uses",
            glb: triangle_glb(|json, bin| {
                float_accessor(json, bin, "SCALAR", &[0.0, f32::INFINITY]);
            }),
            expected: vec!["/accessors/5", "element 1 is not finite"],
            code: Some("ACCESSOR_INVALID_FLOAT"),
        },
        Refusal {
            label: "index 255 of one-byte indices",
            glb: with_byte_indices(255),
            expected: vec!["/meshes/0/primitives/0/indices", "index 2 is 255, which is the primitive-restart value"],
            code: Some("ACCESSOR_INDEX_PRIMITIVE_RESTART"),
        },
    ];
    refuse_all("Vertex attributes", cases);
}

#[test]
fn animation_keys_that_break_a_rule_of_their_use_are_refused() {
    let cases = vec![
        Refusal {
            label: "times 1 then 0",
            glb: with_times([1.0, 0.0]),
            expected: vec!["/animations/0/samplers/0/input", "time 1 is 0, not after the time before it (1)"],
            code: Some("ACCESSOR_ANIMATION_INPUT_NON_INCREASING"),
        },
        Refusal {
            label: "a time of -1",
            glb: with_times([-1.0, 1.0]),
            expected: vec!["/animations/0/samplers/0/input", "time 0 is -1, before 0"],
            code: Some("ACCESSOR_ANIMATION_INPUT_NEGATIVE"),
        },
        Refusal {
            label: "a rotation key of length 2",
            glb: with_rotation_keys(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0], "LINEAR"),
            expected: vec!["/animations/0/channels/1/sampler", "rotation 0 has length 2, more than 0.00769 from 1"],
            code: Some("ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION"),
        },
        Refusal {
            label: "a cubic-spline rotation value of length 0.5",
            glb: with_rotation_keys(
                &[[0.0; 4], [0.0, 0.0, 0.0, 1.0], [0.0; 4], [0.0; 4], [0.0, 0.0, 0.0, 0.5], [0.0; 4]].concat(),
                "CUBICSPLINE",
            ),
            expected: vec!["/animations/0/channels/1/sampler", "rotation 4 has length 0.5"],
            code: Some("ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION"),
        },
    ];
    refuse_all("Animation keys", cases);
}

#[test]
fn skins_whose_joints_and_weights_break_the_rules_are_refused() {
    let none = |_: &mut Value, _: &mut Vec<u8>| {};
    let cases = vec![
        Refusal {
            label: "a joint the skin does not have",
            glb: skinned(1, [1, 0, 0, 0], [1.0, 0.0, 0.0, 0.0], none),
            expected: vec![
                "/meshes/0/primitives/0/attributes/JOINTS_0",
                "JOINTS_0 of vertex 3 names joint 1, but skin 0 has joints 0 to 0",
            ],
            code: Some("ACCESSOR_JOINTS_INDEX_OOB"),
        },
        Refusal {
            label: "a joint named twice with weights",
            glb: skinned(1, [0, 0, 0, 0], [0.5, 0.5, 0.0, 0.0], none),
            expected: vec!["/meshes/0/primitives/0/attributes/JOINTS_0", "names joint 0 a second time with a weight"],
            code: Some("ACCESSOR_JOINTS_INDEX_DUPLICATE"),
        },
        Refusal {
            label: "a negative weight",
            glb: skinned(2, [0, 1, 0, 0], [1.5, -0.5, 0.0, 0.0], none),
            expected: vec!["/meshes/0/primitives/0/attributes/WEIGHTS_0", "vertex 3 has a negative weight, -0.5"],
            code: Some("ACCESSOR_WEIGHTS_NEGATIVE"),
        },
        Refusal {
            label: "weights summing to 0.5",
            glb: skinned(2, [0, 1, 0, 0], [0.25, 0.25, 0.0, 0.0], none),
            expected: vec!["/meshes/0/primitives/0/attributes/WEIGHTS_0", "the weights of vertex 3 sum to 0.5, not 1"],
            code: Some("ACCESSOR_WEIGHTS_NON_NORMALIZED"),
        },
        Refusal {
            label: "an inverse bind matrix ending in 2",
            glb: skinned(1, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, bin| {
                let a = json["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize;
                let view = json["accessors"][a]["bufferView"].as_u64().unwrap() as usize;
                let at = json["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize + 15 * 4;
                bin[at..at + 4].copy_from_slice(&2.0f32.to_le_bytes());
            }),
            expected: vec!["/skins/0/inverseBindMatrices", "matrix 0 has the last row (0, 0, 0, 2)"],
            code: Some("ACCESSOR_INVALID_IBM"),
        },
    ];
    refuse_all("Skins", cases);
}

/// Copies `glb`: the validator (when installed) finds no error in it, and `copy`
/// writes it without a warning.
pub(crate) fn accepted(label: &str, glb: &[u8]) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.glb");
    std::fs::write(&input, glb).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert_eq!(reports[0].errors, 0, "{label}: the validator refuses it: {:?}", reports[0]);
    }
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"copy", &input, &out]));
    assert_eq!(code, Some(0), "{label}: {stderr}");
    assert!(!stderr.contains("warning"), "{label}: {stderr}");
    assert!(Path::new(&out).exists(), "{label}: nothing written");
}

#[test]
fn values_inside_the_validators_tolerances_are_accepted() {
    let third = 1.0f32 / 3.0;
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("normals of length 1.0067 and 0.9933", with_normals(&[0.0, 0.0, 1.0067, 0.0, 0.9933, 0.0, 1.0, 0.0, 0.0])),
        (
            "a tangent of length 1.0067 with w = -1",
            with_tangents(&[1.0067, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]),
        ),
        (
            "rotation keys of length 1.0076",
            with_rotation_keys(&[0.0, 0.0, 0.0, 1.0076, 0.0, 0.0, 1.0076, 0.0], "LINEAR"),
        ),
        (
            "cubic-spline rotation tangents of length 5",
            with_rotation_keys(
                &[
                    [5.0, 0.0, 0.0, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                    [0.0, 5.0, 0.0, 0.0],
                    [0.0; 4],
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, 0.0, 0.0, 5.0],
                ]
                .concat(),
                "CUBICSPLINE",
            ),
        ),
        ("index 254 of one-byte indices", with_byte_indices(254)),
        ("weights of a third each", skinned(3, [0, 1, 2, 0], [third, third, third, 0.0], |_, _| {})),
        ("a zero weight on a repeated joint", skinned(1, [0, 0, 0, 0], [1.0, 0.0, 0.0, 0.0], |_, _| {})),
    ];
    for (label, glb) in cases {
        accepted(label, &glb);
    }
}

/// A build writes every accessor it does not edit through as it is, so it refuses what
/// `copy` refuses, when it saves: weights that do not sum to 1 on the skinned fixture
/// stop a build on its `jawOpen` target, and nothing is written.
#[test]
fn a_build_refuses_values_that_break_a_rule_of_their_use() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("skinned.glb");
    std::fs::write(&input, skinned(2, [0, 1, 0, 0], [0.25, 0.25, 0.0, 0.0], |_, _| {})).unwrap();
    let recipe = dir.path().join("jaw.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nregions:\n  low: { half_space: { point: [0, 0, 0], normal: [0, -1, 0] } }\ntargets:\n  - { name: jaw, regions: [ { region: low, target: jawOpen } ] }\n",
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("/meshes/0/primitives/0/attributes/WEIGHTS_0") && stderr.contains("sum to 0.5"),
        "{stderr}"
    );
    assert!(!out.exists(), "an output was written");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "files left beside the input");
    let (code, allowed) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out, &"--allow-invalid"]));
    assert_eq!(code, Some(0), "{allowed}");
    assert!(allowed.contains("WEIGHTS_0") && allowed.contains("--allow-invalid"), "{allowed}");
}

/// Accessors without a bufferView or sparse values hold zeros, whose values the
/// validator does not check (issue 39), and neither does morphmix: bounds that are not
/// 0, zero normals and tangents, zero inverse bind matrices and zero weights are copied
/// as they are.
#[test]
fn accessors_of_zeros_are_not_checked_as_values() {
    fn zeros_of(json: &mut Value, kind: &str, count: usize) -> usize {
        let accessors = json["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"componentType": 5126, "count": count, "type": kind}));
        accessors.len() - 1
    }
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "zeros declaring bounds of 1",
            triangle_glb(|json, _| {
                let a = zeros_of(json, "VEC3", 3);
                json["accessors"][a]["min"] = json!([1.0, 1.0, 1.0]);
                json["accessors"][a]["max"] = json!([1.0, 1.0, 1.0]);
            }),
        ),
        (
            "zero normals and tangents",
            triangle_glb(|json, _| {
                let (normal, tangent) = (zeros_of(json, "VEC3", 3), zeros_of(json, "VEC4", 3));
                let attributes = &mut json["meshes"][0]["primitives"][0]["attributes"];
                attributes["NORMAL"] = json!(normal);
                attributes["TANGENT"] = json!(tangent);
            }),
        ),
        (
            "zero inverse bind matrices",
            skinned(1, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, _| {
                let matrices = zeros_of(json, "MAT4", 1);
                json["skins"][0]["inverseBindMatrices"] = json!(matrices);
            }),
        ),
        (
            "zero weights",
            skinned(1, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, _| {
                let vertices = json["accessors"]
                    [json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize]["count"]
                    .as_u64()
                    .unwrap() as usize;
                let weights = zeros_of(json, "VEC4", vertices);
                json["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] = json!(weights);
            }),
        ),
    ];
    for (label, glb) in cases {
        accepted(label, &glb);
    }
}
