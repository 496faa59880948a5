//! Rules on the document's JSON that the Khronos validator reports as errors, which an
//! output would inherit since saving writes the JSON it does not edit as it is:
//! attribute names and counts, morph target attributes, animation channels and sampler
//! counts, cameras, material factors, names, normalized components, undeclared
//! extensions, arrays that must not be empty, and accessor formats and layouts by use. Each is refused through the CLI as the
//! load checks are (exit 1 within a second, the pointer named, nothing written, written
//! with a warning under `--allow-invalid`), and the validator reports each one too.

use crate::common::fixtures;
use crate::common::validator;
use crate::load_checks::{os, refuse_all, run, triangle_glb, with_image, Refusal};
use serde_json::{json, Value};

/// Appends an accessor of `count` elements of `kind` and `component_type` over zeros,
/// and returns its index.
pub(crate) fn zeros(json: &mut Value, bin: &mut Vec<u8>, kind: &str, component_type: u32, count: usize) -> usize {
    let components = match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    };
    let size = match component_type {
        5125 | 5126 => 4,
        5122 | 5123 => 2,
        _ => 1,
    };
    let view = fixtures::append_view(json, bin, &vec![0; components * count * size]);
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": view, "componentType": component_type, "count": count, "type": kind}));
    accessors.len() - 1
}

fn primitive(json: &mut Value) -> &mut Value {
    &mut json["meshes"][0]["primitives"][0]
}

/// Adds a LINEAR sampler from the triangle's two times to a new VEC3 output of `keys`
/// zero keys, and returns the sampler's index.
pub(crate) fn sampler(json: &mut Value, bin: &mut Vec<u8>, keys: usize, interpolation: &str) -> usize {
    let output = zeros(json, bin, "VEC3", 5126, keys);
    let samplers = json["animations"][0]["samplers"].as_array_mut().unwrap();
    samplers.push(json!({"input": 3, "output": output, "interpolation": interpolation}));
    samplers.len() - 1
}

pub(crate) fn channel(json: &mut Value, sampler: usize, node: usize, path: &str) {
    let channels = json["animations"][0]["channels"].as_array_mut().unwrap();
    channels.push(json!({"sampler": sampler, "target": {"node": node, "path": path}}));
}

#[test]
fn mesh_attributes_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "an attribute named normal",
            glb: triangle_glb(|json, _| primitive(json)["attributes"]["normal"] = json!(0)),
            expected: vec!["/meshes/0/primitives/0/attributes/normal", "is not an attribute glTF defines"],
            code: Some("MESH_PRIMITIVE_INVALID_ATTRIBUTE"),
        },
        Refusal {
            label: "TEXCOORD_1 without TEXCOORD_0",
            glb: triangle_glb(|json, bin| {
                let uv = zeros(json, bin, "VEC2", 5126, 3);
                primitive(json)["attributes"]["TEXCOORD_1"] = json!(uv);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes", "TEXCOORD_0 is missing"],
            code: Some("MESH_PRIMITIVE_INDEXED_SEMANTIC_CONTINUITY"),
        },
        Refusal {
            label: "JOINTS_0 without WEIGHTS_0",
            glb: triangle_glb(|json, bin| {
                let joints = zeros(json, bin, "VEC4", 5121, 3);
                primitive(json)["attributes"]["JOINTS_0"] = json!(joints);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes", "1 JOINTS sets but 0 WEIGHTS sets"],
            code: Some("MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH"),
        },
        Refusal {
            label: "TEXCOORD_0 of 2 elements for 3 vertices",
            glb: triangle_glb(|json, bin| {
                let uv = zeros(json, bin, "VEC2", 5126, 2);
                primitive(json)["attributes"]["TEXCOORD_0"] = json!(uv);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes/TEXCOORD_0", "2 elements, but POSITION has 3"],
            code: Some("MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT"),
        },
        Refusal {
            label: "a target moving a TEXCOORD_0 the primitive lacks",
            glb: triangle_glb(|json, bin| {
                let uv = zeros(json, bin, "VEC2", 5126, 3);
                primitive(json)["targets"][0]["TEXCOORD_0"] = json!(uv);
            }),
            expected: vec!["/meshes/0/primitives/0/targets/0/TEXCOORD_0", "the primitive has no TEXCOORD_0"],
            code: Some("MESH_PRIMITIVE_MORPH_TARGET_NO_BASE_ACCESSOR"),
        },
        Refusal {
            label: "a target moving WEIGHTS_0",
            glb: triangle_glb(|json, bin| {
                let weights = zeros(json, bin, "VEC4", 5126, 3);
                primitive(json)["targets"][0]["WEIGHTS_0"] = json!(weights);
            }),
            expected: vec!["/meshes/0/primitives/0/targets/0/WEIGHTS_0", "not an attribute a morph target may move"],
            code: Some("MESH_PRIMITIVE_INVALID_ATTRIBUTE"),
        },
        Refusal {
            label: "an empty targets array",
            glb: triangle_glb(|json, _| {
                primitive(json)["targets"] = json!([]);
                let mesh = json["meshes"][0].as_object_mut().unwrap();
                mesh.remove("weights");
                mesh.remove("extras");
            }),
            expected: vec!["/meshes/0/primitives/0/targets", "targets is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "normalized floats",
            glb: triangle_glb(|json, _| json["accessors"][4]["normalized"] = json!(true)),
            expected: vec!["/accessors/4/normalized", "only byte and short components can be normalized"],
            code: Some("ACCESSOR_NORMALIZED_INVALID"),
        },
    ];
    refuse_all("Mesh attributes", cases);
}

#[test]
fn animations_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "two channels animating node 0's translation",
            glb: triangle_glb(|json, bin| {
                let s = sampler(json, bin, 2, "LINEAR");
                channel(json, s, 0, "translation");
                channel(json, s, 0, "translation");
            }),
            expected: vec!["/animations/0/channels/2/target", "channel 1 animates the translation of node 0 already"],
            code: Some("ANIMATION_DUPLICATE_TARGETS"),
        },
        Refusal {
            label: "3 translation keys for 2 times",
            glb: triangle_glb(|json, bin| {
                let s = sampler(json, bin, 3, "LINEAR");
                channel(json, s, 0, "translation");
            }),
            expected: vec![
                "/animations/0/channels/1/sampler",
                "its output has 3 elements, but 2 times of the translation need 2",
            ],
            code: Some("ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT"),
        },
        Refusal {
            label: "a cubic spline of 2 keys for 2 times",
            glb: triangle_glb(|json, bin| {
                let s = sampler(json, bin, 2, "CUBICSPLINE");
                channel(json, s, 0, "translation");
            }),
            expected: vec!["/animations/0/channels/1/sampler", "but 2 times of the translation need 6"],
            code: Some("ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT"),
        },
        Refusal {
            label: "weights animated on a node without a mesh",
            glb: triangle_glb(|json, bin| {
                json["nodes"].as_array_mut().unwrap().push(json!({"name": "empty"}));
                let output = zeros(json, bin, "SCALAR", 5126, 2);
                let samplers = json["animations"][0]["samplers"].as_array_mut().unwrap();
                samplers.push(json!({"input": 3, "output": output}));
                channel(json, 1, 1, "weights");
            }),
            expected: vec!["/animations/0/channels/1/target", "node 1's mesh has no morph targets to weigh"],
            code: Some("ANIMATION_CHANNEL_TARGET_NODE_WEIGHTS_NO_MORPHS"),
        },
        Refusal {
            label: "input times without max",
            glb: triangle_glb(|json, _| {
                json["accessors"][3].as_object_mut().unwrap().remove("max");
            }),
            expected: vec!["/animations/0/samplers/0/input", "the input times need min and max"],
            code: Some("ANIMATION_SAMPLER_INPUT_ACCESSOR_WITHOUT_BOUNDS"),
        },
        Refusal {
            label: "a cubic spline of one time",
            glb: triangle_glb(|json, bin| {
                let time = zeros(json, bin, "SCALAR", 5126, 1);
                json["accessors"][time]["min"] = json!([0]);
                json["accessors"][time]["max"] = json!([0]);
                let output = zeros(json, bin, "VEC3", 5126, 3);
                let samplers = json["animations"][0]["samplers"].as_array_mut().unwrap();
                samplers.push(json!({"input": time, "output": output, "interpolation": "CUBICSPLINE"}));
                channel(json, 1, 0, "translation");
            }),
            expected: vec!["/animations/0/samplers/1/input", "a cubic spline needs two keys at least"],
            code: Some("ANIMATION_SAMPLER_INPUT_ACCESSOR_TOO_FEW_ELEMENTS"),
        },
        Refusal {
            label: "an empty channels array",
            glb: triangle_glb(|json, _| json["animations"][0]["channels"] = json!([])),
            expected: vec!["/animations/0/channels", "channels is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
    ];
    refuse_all("Animations", cases);
}

#[test]
fn cameras_materials_names_and_extensions_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "a perspective camera with zfar before znear",
            glb: triangle_glb(|json, _| {
                json["cameras"] =
                    json!([{"type": "perspective", "perspective": {"yfov": 1.0, "znear": 1.0, "zfar": 0.5}}]);
            }),
            expected: vec!["/cameras/0/perspective/zfar", "zfar 0.5 is not beyond znear 1"],
            code: Some("CAMERA_ZFAR_LEQUAL_ZNEAR"),
        },
        Refusal {
            label: "an orthographic camera with xmag 0",
            glb: triangle_glb(|json, _| {
                json["cameras"] = json!([{"type": "orthographic", "orthographic": {"xmag": 0.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}]);
            }),
            expected: vec!["/cameras/0/orthographic/xmag", "xmag must not be 0"],
            code: Some("CAMERA_XMAG_YMAG_ZERO"),
        },
        Refusal {
            label: "a metallicFactor of 2",
            glb: triangle_glb(|json, _| json["materials"] = json!([{"pbrMetallicRoughness": {"metallicFactor": 2}}])),
            expected: vec!["/materials/0/pbrMetallicRoughness/metallicFactor", "2 is not within 0..1"],
            code: Some("VALUE_NOT_IN_RANGE"),
        },
        Refusal {
            label: "a baseColorFactor of 3 numbers",
            glb: triangle_glb(|json, _| {
                json["materials"] = json!([{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1]}}]);
            }),
            expected: vec!["/materials/0/pbrMetallicRoughness/baseColorFactor", "must be an array of 4 numbers"],
            code: Some("ARRAY_LENGTH_NOT_IN_LIST"),
        },
        Refusal {
            label: "a mesh name that is a number",
            glb: triangle_glb(|json, _| json["meshes"][0]["name"] = json!(5)),
            expected: vec!["/meshes/0/name", "name must be a string"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a material extension not in extensionsUsed",
            glb: triangle_glb(|json, _| json["materials"] = json!([{"extensions": {"KHR_materials_unlit": {}}}])),
            expected: vec!["/materials/0/extensions/KHR_materials_unlit", "is not listed in extensionsUsed"],
            code: Some("UNDECLARED_EXTENSION"),
        },
        Refusal {
            label: "a skin without joints",
            glb: triangle_glb(|json, _| json["skins"] = json!([{"joints": []}])),
            expected: vec!["/skins/0/joints", "joints is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "a scene without nodes",
            glb: triangle_glb(|json, _| json["scenes"][0]["nodes"] = json!([])),
            expected: vec!["/scenes/0/nodes", "nodes is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
    ];
    refuse_all("Cameras, materials, names and extensions", cases);
}

/// Appends a float accessor of `kind` over `values` and returns its index.
fn floats(json: &mut Value, bin: &mut Vec<u8>, kind: &str, values: &[f32]) -> usize {
    let per = match kind {
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        _ => 1,
    };
    let view = fixtures::append_view(json, bin, &fixtures::f32_bytes(values));
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": view, "componentType": 5126, "count": values.len() / per, "type": kind}));
    accessors.len() - 1
}

const IDENTITY: [f32; 16] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];

#[test]
fn accessor_formats_and_layouts_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "TEXCOORD_0 of VEC3 floats",
            glb: triangle_glb(|json, bin| {
                let uv = floats(json, bin, "VEC3", &[0.0; 9]);
                primitive(json)["attributes"]["TEXCOORD_0"] = json!(uv);
            }),
            expected: vec![
                "/meshes/0/primitives/0/attributes/TEXCOORD_0",
                "(VEC3 of float) is not one glTF allows for TEXCOORD_0",
            ],
            code: Some("MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT"),
        },
        Refusal {
            label: "an application's attribute of unsigned ints",
            glb: triangle_glb(|json, bin| {
                let ids = zeros(json, bin, "SCALAR", 5125, 3);
                primitive(json)["attributes"]["_ID"] = json!(ids);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes/_ID", "attributes cannot have unsigned int components"],
            code: Some("MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_UNSIGNED_INT"),
        },
        Refusal {
            label: "rotation keys of VEC3",
            glb: triangle_glb(|json, bin| {
                let s = sampler(json, bin, 2, "LINEAR");
                channel(json, s, 0, "rotation");
            }),
            expected: vec![
                "/animations/0/channels/1/sampler",
                "(VEC3 of float) is not one glTF allows for keys of rotation",
            ],
            code: Some("ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_FORMAT"),
        },
        Refusal {
            label: "inverse bind matrices of VEC4",
            glb: triangle_glb(|json, bin| {
                let matrices = floats(json, bin, "VEC4", &IDENTITY);
                json["skins"] = json!([{"joints": [0], "inverseBindMatrices": matrices}]);
            }),
            expected: vec!["/skins/0/inverseBindMatrices", "(VEC4 of float) is not float MAT4"],
            code: Some("SKIN_IBM_INVALID_FORMAT"),
        },
        Refusal {
            label: "one inverse bind matrix for two joints",
            glb: triangle_glb(|json, bin| {
                json["nodes"].as_array_mut().unwrap().push(json!({"name": "joint"}));
                json["nodes"][0]["children"] = json!([1]);
                let matrices = floats(json, bin, "MAT4", &IDENTITY);
                json["skins"] = json!([{"joints": [0, 1], "inverseBindMatrices": matrices}]);
            }),
            expected: vec!["/skins/0/inverseBindMatrices", "fewer matrices than the skin's 2 joints"],
            code: Some("INVALID_IBM_ACCESSOR_COUNT"),
        },
        Refusal {
            label: "COLOR_0 of three unsigned bytes without byteStride",
            glb: triangle_glb(|json, bin| {
                let colors = zeros(json, bin, "VEC3", 5121, 3);
                json["accessors"][colors]["normalized"] = json!(true);
                primitive(json)["attributes"]["COLOR_0"] = json!(colors);
            }),
            expected: vec!["/meshes/0/primitives/0/attributes/COLOR_0", "is not aligned to 4 bytes"],
            code: Some("MESH_PRIMITIVE_ACCESSOR_UNALIGNED"),
        },
        Refusal {
            label: "NORMAL and TEXCOORD_0 in one bufferView without byteStride",
            glb: triangle_glb(|json, bin| {
                let mut data = [0.0, 0.0, 1.0].repeat(3);
                data.extend([0.0; 6]);
                let view = fixtures::append_view(json, bin, &fixtures::f32_bytes(&data));
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC3"}));
                accessors.push(
                    json!({"bufferView": view, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC2"}),
                );
                let n = accessors.len();
                primitive(json)["attributes"]["NORMAL"] = json!(n - 2);
                primitive(json)["attributes"]["TEXCOORD_0"] = json!(n - 1);
            }),
            expected: vec![
                "/meshes/0/primitives/0/attributes/TEXCOORD_0",
                "share bufferView 5, which has no byteStride",
            ],
            code: Some("MESH_PRIMITIVE_ACCESSOR_WITHOUT_BYTESTRIDE"),
        },
        Refusal {
            label: "animation times in a bufferView with byteStride",
            glb: triangle_glb(|json, _| json["bufferViews"][3]["byteStride"] = json!(4)),
            expected: vec!["/animations/0/samplers/0/input", "which animation data must not"],
            code: Some("ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE"),
        },
        Refusal {
            label: "a byteStride longer than its bufferView",
            glb: triangle_glb(|json, bin| {
                let view = fixtures::append_view(json, bin, &[0; 8]);
                json["bufferViews"][view]["byteStride"] = json!(12);
            }),
            expected: vec!["/bufferViews/5/byteStride", "byteStride 12 is longer than the view"],
            code: Some("BUFFER_VIEW_TOO_BIG_BYTE_STRIDE"),
        },
        Refusal {
            label: "the indices accessor as animation times too",
            glb: triangle_glb(|json, _| {
                json["accessors"][2]["min"] = json!([0]);
                json["accessors"][2]["max"] = json!([2]);
                json["animations"][0]["samplers"][0]["input"] = json!(2);
            }),
            expected: vec![
                "/animations/0/samplers/0/input",
                "accessor 2 is used as animation times here, but as indices before",
            ],
            code: Some("ACCESSOR_USAGE_OVERRIDE"),
        },
        Refusal {
            label: "indices and texture coordinates in one bufferView",
            glb: triangle_glb(|json, bin| {
                let mut data = fixtures::f32_bytes(&[0.0; 6]);
                data.extend([0, 0, 1, 0, 2, 0]);
                let view = fixtures::append_view(json, bin, &data);
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC2"}));
                accessors.push(
                    json!({"bufferView": view, "byteOffset": 24, "componentType": 5123, "count": 3, "type": "SCALAR"}),
                );
                let n = accessors.len();
                primitive(json)["attributes"]["TEXCOORD_0"] = json!(n - 2);
                primitive(json)["indices"] = json!(n - 1);
            }),
            expected: vec!["/meshes/0/primitives/0/indices", "which holds vertex data for another accessor"],
            code: Some("BUFFER_VIEW_TARGET_OVERRIDE"),
        },
        Refusal {
            label: "KHR_mesh_quantization used but not required",
            glb: triangle_glb(|json, _| {
                json["extensionsUsed"].as_array_mut().unwrap().push(json!("KHR_mesh_quantization"))
            }),
            expected: vec!["/extensionsUsed/2", "KHR_mesh_quantization must also be in extensionsRequired"],
            code: Some("NON_REQUIRED_EXTENSION"),
        },
        Refusal {
            label: "a required extension not in extensionsUsed",
            glb: triangle_glb(|json, _| json["extensionsRequired"] = json!(["KHR_materials_unlit"])),
            expected: vec!["/extensionsRequired/0", "KHR_materials_unlit is required but not listed in extensionsUsed"],
            code: Some("UNUSED_EXTENSION_REQUIRED"),
        },
    ];
    refuse_all("Accessor formats and layouts", cases);
}

/// Objects the validator's own test suite finds lacking and morphmix once wrote through
/// (issue 39): extension values that are not objects, and a skin without joints or an
/// animation without channels, which glTF requires.
#[test]
fn extension_values_and_required_lists_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "an extension's value that is a number",
            glb: triangle_glb(|json, _| json["extensions"] = json!({"EXT_unknown_thing": 42})),
            expected: vec!["/extensions/EXT_unknown_thing", "an extension's value is an object, not a number"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a node's extensions that are an array",
            glb: triangle_glb(|json, _| json["nodes"][0]["extensions"] = json!([])),
            expected: vec!["/nodes/0/extensions", "extensions must be an object, not an array"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a skin without joints",
            glb: triangle_glb(|json, _| json["skins"] = json!([{}])),
            expected: vec!["/skins/0", "joints is missing"],
            code: Some("UNDEFINED_PROPERTY"),
        },
        Refusal {
            label: "an animation without channels",
            glb: triangle_glb(|json, _| {
                json["animations"][0].as_object_mut().unwrap().remove("channels");
            }),
            expected: vec!["/animations/0", "channels is missing"],
            code: Some("UNDEFINED_PROPERTY"),
        },
    ];
    refuse_all("Extension values and required lists", cases);
}

/// The formats, strides and counts of the code table (docs/validator.md) that no other
/// test asserted the validator's code for: each refused, each reported by the validator
/// under its code.
#[test]
fn formats_strides_and_counts_of_the_code_table_are_refused() {
    let cases = vec![
        Refusal {
            label: "animation times of VEC2",
            glb: triangle_glb(|json, bin| {
                let times = floats(json, bin, "VEC2", &[0.0, 0.0, 1.0, 1.0]);
                json["accessors"][times]["min"] = json!([0.0, 0.0]);
                json["accessors"][times]["max"] = json!([1.0, 1.0]);
                json["animations"][0]["samplers"][0]["input"] = json!(times);
            }),
            expected: vec!["/animations/0/samplers/0/input", "(VEC2 of float) is not float scalars"],
            code: Some("ANIMATION_SAMPLER_INPUT_ACCESSOR_INVALID_FORMAT"),
        },
        Refusal {
            label: "sparse indices in a bufferView with byteStride",
            glb: triangle_glb(|json, bin| {
                let indices = fixtures::append_view(json, bin, &[0, 0, 0, 0]);
                json["bufferViews"][indices]["byteStride"] = json!(4);
                let values = fixtures::append_view(json, bin, &fixtures::f32_bytes(&[0.0; 3]));
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"componentType": 5126, "count": 3, "type": "VEC3", "sparse": {
                    "count": 1,
                    "indices": {"bufferView": indices, "componentType": 5125},
                    "values": {"bufferView": values}
                }}));
            }),
            expected: vec!["/accessors/5/sparse/indices/bufferView", "the bufferView of sparse data has a byteStride"],
            code: Some("BUFFER_VIEW_INVALID_BYTE_STRIDE"),
        },
        Refusal {
            label: "a texture slot of index -1",
            glb: triangle_glb(|json, bin| {
                with_image(json, bin);
                json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = json!(-1);
            }),
            expected: vec![
                "/materials/0/pbrMetallicRoughness/baseColorTexture/index",
                "-1 is not an index into textures",
            ],
            code: Some("INVALID_INDEX"),
        },
        Refusal {
            label: "a pointer channel of path weights",
            glb: triangle_glb(|json, _| json["animations"][0]["channels"][0]["target"]["path"] = json!("weights")),
            expected: vec!["/animations/0/channels/0/target/path", "has path \"pointer\", not \"weights\""],
            code: Some("KHR_ANIMATION_POINTER_ANIMATION_CHANNEL_TARGET_PATH"),
        },
        Refusal {
            label: "indices in a bufferView with byteStride",
            glb: triangle_glb(|json, bin| {
                let view = fixtures::append_view(json, bin, &[0; 12]);
                json["bufferViews"][view]["byteStride"] = json!(4);
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"bufferView": view, "componentType": 5123, "count": 3, "type": "SCALAR"}));
                let indices = accessors.len() - 1;
                primitive(json)["indices"] = json!(indices);
            }),
            expected: vec!["/meshes/0/primitives/0/indices", "has a byteStride, which indices must not"],
            code: Some("MESH_PRIMITIVE_INDICES_ACCESSOR_WITH_BYTESTRIDE"),
        },
        Refusal {
            label: "inverse bind matrices in a bufferView with byteStride",
            glb: triangle_glb(|json, bin| {
                let matrices = floats(json, bin, "MAT4", &IDENTITY);
                let view = json["accessors"][matrices]["bufferView"].as_u64().unwrap() as usize;
                json["bufferViews"][view]["byteStride"] = json!(64);
                json["skins"] = json!([{"joints": [0], "inverseBindMatrices": matrices}]);
            }),
            expected: vec!["/skins/0/inverseBindMatrices", "has a byteStride, which inverse bind matrices must not"],
            code: Some("SKIN_IBM_ACCESSOR_WITH_BYTESTRIDE"),
        },
    ];
    refuse_all("Formats, strides and counts", cases);
    // Geometry that a copy decodes is refused even with --allow-invalid.
    let decoded = vec![
        Refusal {
            label: "indices of floats",
            glb: triangle_glb(|json, bin| {
                let indices = zeros(json, bin, "SCALAR", 5126, 3);
                primitive(json)["indices"] = json!(indices);
            }),
            expected: vec!["/accessors/5", "indices must be SCALAR of 5121, 5123 or 5125"],
            code: Some("MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT"),
        },
        Refusal {
            label: "a target POSITION of 2 elements for 3 vertices",
            glb: triangle_glb(|json, bin| {
                let deltas = zeros(json, bin, "VEC3", 5126, 2);
                json["accessors"][deltas]["min"] = json!([0.0, 0.0, 0.0]);
                json["accessors"][deltas]["max"] = json!([0.0, 0.0, 0.0]);
                primitive(json)["targets"][0]["POSITION"] = json!(deltas);
            }),
            expected: vec!["/meshes/0/primitives/0/targets/0/POSITION", "2 elements"],
            code: Some("MESH_PRIMITIVE_MORPH_TARGET_INVALID_ATTRIBUTE_COUNT"),
        },
    ];
    for case in decoded {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.glb");
        std::fs::write(&input, &case.glb).unwrap();
        if let Some(reports) = validator::validate(&[&input]) {
            let code = case.code.unwrap_or_default();
            assert!(reports[0].has_code(code), "{}: the validator does not report {code}: {}", case.label, reports[0]);
        }
        for allow in [false, true] {
            let out = dir.path().join("out.glb");
            let mut args = os(&[&"copy", &input, &out]);
            if allow {
                args.push("--allow-invalid".into());
            }
            let (code, stderr) = run(&args);
            assert_eq!(code, Some(1), "{}: {stderr}", case.label);
            for e in &case.expected {
                assert!(stderr.contains(e), "{}: the message lacks {e:?}: {stderr}", case.label);
            }
        }
    }
}
