//! How the document's objects fit together, which the Khronos validator reports as an
//! error and an output would inherit: node matrices that split into translation,
//! rotation and scale, no TRS channel on a node with a matrix, skins under one root
//! that their skeleton and scenes hold, the texture coordinates and tangents materials
//! read, images whose data is the format they declare, extensions on the objects they
//! extend, the asset's version, and the types and required properties of the objects
//! written through unread. Each is
//! refused through the CLI as the load checks are (exit 1 within a second, the pointer
//! named, nothing written, written with a warning under `--allow-invalid`), and
//! documents that keep the rules are accepted by both.

use crate::common::fixtures;
use crate::document_rules::{channel, sampler, zeros};
use crate::load_checks::{png_bytes, refuse_all, triangle_glb, with_image, Refusal};
use crate::value_rules::{accepted, float_accessor, skinned};
use serde_json::{json, Value};

/// 30° about z, scaled by (2, 3, 0.5), moved by (1, 2, 3): a matrix that splits.
fn trs_matrix() -> Vec<f64> {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    vec![2.0 * c, 2.0 * s, 0.0, 0.0, -3.0 * s, 3.0 * c, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 2.0, 3.0, 1.0]
}

/// The triangle with an embedded PNG that its material reads through TEXCOORD_0, which
/// the primitive has.
fn textured(json: &mut Value, bin: &mut Vec<u8>) {
    with_image(json, bin);
    let uv = zeros(json, bin, "VEC2", 5126, 3);
    json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
}

/// Appends an image in a new bufferView holding `bytes`, declared `mime`; returns it.
fn image(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], mime: &str) -> usize {
    let view = fixtures::append_view(json, bin, bytes);
    let images = json["images"].as_array_mut().unwrap();
    images.push(json!({"bufferView": view, "mimeType": mime}));
    images.len() - 1
}

/// Lists extension `name` in `extensionsUsed`.
fn uses(json: &mut Value, name: &str) {
    json["extensionsUsed"].as_array_mut().unwrap().push(json!(name));
}

/// A 1×1 lossless WebP.
const WEBP: &[u8] =
    b"RIFF\x1a\x00\x00\x00WEBPVP8L\x0d\x00\x00\x00\x2f\x00\x00\x00\x10\x07\x10\x11\x11\x88\x88\xfe\x07\x00";

/// The skinned fixture's skinned node.
fn skinned_node(json: &Value) -> usize {
    json["nodes"].as_array().unwrap().iter().position(|n| n.get("skin").is_some()).unwrap()
}

#[test]
fn transforms_and_skins_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "a node matrix with a shear",
            glb: triangle_glb(|json, _| {
                json["nodes"][0]["matrix"] = json!([1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
            }),
            expected: vec!["/nodes/0/matrix", "does not split into translation, rotation and scale"],
            code: Some("NODE_MATRIX_NON_TRS"),
        },
        Refusal {
            label: "a translation channel on a node with a matrix",
            glb: triangle_glb(|json, bin| {
                json["nodes"][0]["matrix"] = json!(trs_matrix());
                let s = sampler(json, bin, 2, "LINEAR");
                channel(json, s, 0, "translation");
            }),
            expected: vec!["/animations/0/channels/1/target", "animates translation of a node that has a matrix"],
            code: Some("ANIMATION_CHANNEL_TARGET_NODE_MATRIX"),
        },
        Refusal {
            label: "skin joints in two trees",
            glb: skinned(1, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, bin| {
                let nodes = json["nodes"].as_array_mut().unwrap();
                nodes.push(json!({"name": "Elsewhere"}));
                let elsewhere = nodes.len() - 1;
                json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(elsewhere));
                json["skins"][0]["joints"].as_array_mut().unwrap().push(json!(elsewhere));
                let identity = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
                json["skins"][0]["inverseBindMatrices"] = json!(float_accessor(json, bin, "MAT4", &identity.repeat(2)));
            }),
            expected: vec!["/skins/0/joints", "the joints have no common root"],
            code: Some("SKIN_NO_COMMON_ROOT"),
        },
        Refusal {
            label: "a skeleton below the joints' root",
            glb: skinned(2, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, _| {
                json["skins"][0]["skeleton"] = json["skins"][0]["joints"][1].clone();
            }),
            expected: vec!["/skins/0/skeleton", "is not an ancestor of every joint"],
            code: Some("SKIN_SKELETON_INVALID"),
        },
        Refusal {
            label: "a skinned node in a scene without its joints",
            glb: skinned(1, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, _| {
                let node = skinned_node(json);
                json["scenes"].as_array_mut().unwrap().push(json!({"nodes": [node]}));
            }),
            expected: vec!["a scene that shows it does not hold node"],
            code: Some("NODE_SKIN_NO_SCENE"),
        },
    ];
    refuse_all("Transforms and skins", cases);
}

#[test]
fn materials_images_and_versions_that_break_the_rules_are_refused() {
    let cases = vec![
        Refusal {
            label: "a base colour texture on TEXCOORD_1 of a primitive with one set",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = json!(1);
            }),
            expected: vec!["/meshes/0/primitives/0/material", "material 0 reads TEXCOORD_1", "baseColorTexture"],
            code: Some("MESH_PRIMITIVE_TOO_FEW_TEXCOORDS"),
        },
        Refusal {
            label: "an anisotropy texture without a normal map or tangents",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                uses(json, "KHR_materials_anisotropy");
                json["materials"][0]["extensions"] =
                    json!({"KHR_materials_anisotropy": {"anisotropyTexture": {"index": 0}}});
            }),
            expected: vec!["/meshes/0/primitives/0/material", "needs the primitive's NORMAL and TANGENT"],
            code: Some("MESH_PRIMITIVE_NO_TANGENT_SPACE"),
        },
        Refusal {
            label: "PNG data declared image/jpeg",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["images"][0]["mimeType"] = json!("image/jpeg");
            }),
            expected: vec!["/images/0/bufferView", "the data is image/png, but mimeType says image/jpeg"],
            code: Some("IMAGE_MIME_TYPE_INVALID"),
        },
        Refusal {
            label: "WebP data without EXT_texture_webp",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                image(json, bin, WEBP, "image/webp");
            }),
            expected: vec!["/images/1/bufferView", "the data is image/webp, which needs EXT_texture_webp"],
            code: Some("IMAGE_NON_ENABLED_MIME_TYPE"),
        },
        Refusal {
            label: "a texture whose core source is a WebP",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                uses(json, "EXT_texture_webp");
                let webp = image(json, bin, WEBP, "image/webp");
                json["textures"][0]["source"] = json!(webp);
            }),
            expected: vec!["/textures/0/source", "a texture's source is a PNG or a JPEG, not \"image/webp\""],
            code: Some("TEXTURE_INVALID_IMAGE_MIME_TYPE"),
        },
        Refusal {
            label: "a PNG cut off inside its header",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["bufferViews"][5]["byteLength"] = json!(20);
            }),
            expected: vec!["/images/0/bufferView", "the image data ends before its header does"],
            code: Some("IMAGE_UNEXPECTED_EOS"),
        },
        Refusal {
            label: "a PNG whose IHDR is 12 bytes",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                let offset = json["bufferViews"][5]["byteOffset"].as_u64().unwrap() as usize;
                // The length of the first chunk, which is IHDR.
                bin[offset + 11] = 12;
            }),
            expected: vec!["/images/0/bufferView", "not a valid image: Wrong chunk length."],
            code: Some("IMAGE_DATA_INVALID"),
        },
        Refusal {
            label: "a texture transform on a node",
            glb: triangle_glb(|json, _| {
                uses(json, "KHR_texture_transform");
                json["nodes"][0]["extensions"] = json!({"KHR_texture_transform": {"offset": [0.5, 0.0]}});
            }),
            expected: vec![
                "/nodes/0/extensions/KHR_texture_transform",
                "does not extend a node: it extends a texture info",
            ],
            code: Some("UNEXPECTED_EXTENSION_OBJECT"),
        },
        Refusal {
            label: "an extension listed twice in extensionsUsed",
            glb: triangle_glb(|json, _| uses(json, "KHR_animation_pointer")),
            expected: vec!["/extensionsUsed/2", "\"KHR_animation_pointer\" is listed already, at 0"],
            code: Some("DUPLICATE_ELEMENTS"),
        },
        Refusal {
            label: "a scene listing its root twice",
            glb: triangle_glb(|json, _| json["scenes"][0]["nodes"] = json!([0, 0])),
            expected: vec!["/scenes/0/nodes/1", "0 is listed already, at 0"],
            code: Some("DUPLICATE_ELEMENTS"),
        },
        Refusal {
            label: "minVersion 2.1 for version 2.0",
            glb: triangle_glb(|json, _| json["asset"]["minVersion"] = json!("2.1")),
            expected: vec!["/asset/minVersion", "minVersion \"2.1\" is later than version \"2.0\""],
            code: Some("ASSET_MIN_VERSION_GREATER_THAN_VERSION"),
        },
    ];
    refuse_all("Materials, images and versions", cases);
}

/// The triangle with `KHR_lights_punctual` used, one `light` and node 0 placing light
/// `placed`.
fn lit(json: &mut Value, light: Value, placed: usize) {
    uses(json, "KHR_lights_punctual");
    json["extensions"] = json!({"KHR_lights_punctual": {"lights": [light]}});
    json["nodes"][0]["extensions"] = json!({"KHR_lights_punctual": {"light": placed}});
}

/// The triangle's material (with its texture) extended by `name` with `content`.
fn material_extension(json: &mut Value, bin: &mut Vec<u8>, name: &str, content: Value) {
    textured(json, bin);
    uses(json, name);
    json["materials"][0]["extensions"] = json!({ name: content });
}

/// The triangle with variants `a` and `b` and its primitive's variant `mappings`.
fn with_variants(json: &mut Value, mappings: Value) {
    uses(json, "KHR_materials_variants");
    json["extensions"] = json!({"KHR_materials_variants": {"variants": [{"name": "a"}, {"name": "b"}]}});
    json["materials"] = json!([{}]);
    json["meshes"][0]["primitives"][0]["extensions"] = json!({"KHR_materials_variants": {"mappings": mappings}});
}

#[test]
fn lights_and_material_extensions_out_of_range_are_refused() {
    let cases = vec![
        Refusal {
            label: "a spot light whose outer cone is inside its inner one",
            glb: triangle_glb(|json, _| {
                lit(json, json!({"type": "spot", "spot": {"innerConeAngle": 0.5, "outerConeAngle": 0.4}}), 0)
            }),
            expected: vec![
                "/extensions/KHR_lights_punctual/lights/0/spot",
                "outerConeAngle 0.4 is not more than innerConeAngle 0.5",
            ],
            code: Some("KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES"),
        },
        Refusal {
            label: "a node placing a light that does not exist",
            glb: triangle_glb(|json, _| lit(json, json!({"type": "point"}), 3)),
            expected: vec!["/nodes/0/extensions/KHR_lights_punctual/light", "light 3 does not exist (1 lights)"],
            code: Some("UNRESOLVED_REFERENCE"),
        },
        Refusal {
            label: "an emissive strength of -1",
            glb: triangle_glb(|json, bin| {
                material_extension(json, bin, "KHR_materials_emissive_strength", json!({"emissiveStrength": -1}))
            }),
            expected: vec![
                "/materials/0/extensions/KHR_materials_emissive_strength/emissiveStrength",
                "-1 is not at least 0",
            ],
            code: Some("VALUE_NOT_IN_RANGE"),
        },
        Refusal {
            label: "an attenuation distance of 0",
            glb: triangle_glb(|json, bin| {
                material_extension(json, bin, "KHR_materials_volume", json!({"attenuationDistance": 0}))
            }),
            expected: vec!["/materials/0/extensions/KHR_materials_volume/attenuationDistance", "0 is not more than 0"],
            code: Some("VALUE_NOT_IN_RANGE"),
        },
    ];
    let cases = cases.into_iter().chain([
        Refusal {
            label: "a texture transform offset of three numbers",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                uses(json, "KHR_texture_transform");
                json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
                    json!({"KHR_texture_transform": {"offset": [0, 0, 0]}});
            }),
            expected: vec!["/baseColorTexture/extensions/KHR_texture_transform/offset", "offset must be 2 numbers"],
            code: Some("ARRAY_LENGTH_NOT_IN_LIST"),
        },
        Refusal {
            label: "a pointer channel that also names a node",
            glb: triangle_glb(|json, _| json["animations"][0]["channels"][0]["target"]["node"] = json!(0)),
            expected: vec!["/animations/0/channels/0/target/node", "a channel animating a pointer has no node"],
            code: Some("KHR_ANIMATION_POINTER_ANIMATION_CHANNEL_TARGET_NODE"),
        },
        Refusal {
            label: "an animation pointer that is not a JSON pointer",
            glb: triangle_glb(|json, _| {
                json["animations"][0]["channels"][0]["target"]["extensions"]["KHR_animation_pointer"]["pointer"] =
                    json!("meshes/0/weights");
            }),
            expected: vec!["/target/extensions/KHR_animation_pointer/pointer", "is not a JSON pointer"],
            code: Some("PATTERN_MISMATCH"),
        },
        Refusal {
            label: "a variant mapped twice on one primitive",
            glb: triangle_glb(|json, _| {
                with_variants(json, json!([{"material": 0, "variants": [0]}, {"material": 0, "variants": [1, 0]}]))
            }),
            expected: vec![
                "/meshes/0/primitives/0/extensions/KHR_materials_variants/mappings/1/variants/1",
                "variant 0 is mapped twice on this primitive",
            ],
            code: Some("KHR_MATERIALS_VARIANTS_NON_UNIQUE_VARIANT"),
        },
        Refusal {
            label: "a variant mapped to a material that does not exist",
            glb: triangle_glb(|json, _| with_variants(json, json!([{"material": 4, "variants": [0]}]))),
            expected: vec!["/mappings/0/material", "material 4 does not exist (1 materials)"],
            code: Some("UNRESOLVED_REFERENCE"),
        },
    ]);
    refuse_all("Lights and material extensions", cases.collect());
}

/// The triangle's node 0 with camera `camera`.
fn with_camera(json: &mut Value, camera: Value) {
    json["cameras"] = json!([camera]);
    json["nodes"][0]["camera"] = json!(0);
}

/// Properties of objects morphmix writes through without reading them: their types,
/// the ones they require, and cameras' numbers.
#[test]
fn properties_of_objects_written_through_are_refused() {
    let cases = vec![
        Refusal {
            label: "a texture slot without its index",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"texCoord": 0});
            }),
            expected: vec!["/materials/0/pbrMetallicRoughness/baseColorTexture", "needs the index of its texture"],
            code: Some("UNDEFINED_PROPERTY"),
        },
        Refusal {
            label: "doubleSided as a string",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["materials"][0]["doubleSided"] = json!("yes");
            }),
            expected: vec!["/materials/0/doubleSided", "must be true or false, not \"yes\""],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a sampler's magFilter as a string",
            glb: triangle_glb(|json, bin| {
                textured(json, bin);
                json["samplers"] = json!([{"magFilter": "linear"}]);
                json["textures"][0]["sampler"] = json!(0);
            }),
            expected: vec!["/samplers/0/magFilter", "must be a non-negative integer"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a perspective camera without yfov",
            glb: triangle_glb(|json, _| {
                with_camera(json, json!({"type": "perspective", "perspective": {"znear": 0.1}}))
            }),
            expected: vec!["/cameras/0/perspective", "a perspective projection needs yfov"],
            code: Some("UNDEFINED_PROPERTY"),
        },
        Refusal {
            label: "a camera with both projections",
            glb: triangle_glb(|json, _| {
                let both = json!({"type": "perspective", "perspective": {"yfov": 1, "znear": 0.1},
                    "orthographic": {"xmag": 1, "ymag": 1, "zfar": 2, "znear": 0}});
                with_camera(json, both);
            }),
            expected: vec!["/cameras/0", "a perspective or an orthographic projection, not both"],
            code: Some("ONE_OF_MISMATCH"),
        },
    ];
    let cases = cases.into_iter().chain([
        Refusal {
            label: "an interpolation that is a number",
            glb: triangle_glb(|json, _| json["animations"][0]["samplers"][0]["interpolation"] = json!(5)),
            expected: vec!["/animations/0/samplers/0/interpolation", "must be a string, not 5"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "normalized as a string",
            glb: triangle_glb(|json, _| json["accessors"][4]["normalized"] = json!("yes")),
            expected: vec!["/accessors/4/normalized", "must be true or false"],
            code: Some("TYPE_MISMATCH"),
        },
    ]);
    refuse_all("Properties of objects written through", cases.collect());
}

/// What keeps the rules passes both: a matrix that splits (mirrored too), TRS channels
/// on a node with TRS, a skeleton at the joints' root, every scene of a skinned node
/// holding its joints, textures on the sets the primitive has (through a texture
/// transform too), and images whose data is what they declare, WebP with its extension.
#[test]
fn documents_that_keep_the_rules_are_accepted() {
    let mirrored = {
        let mut m = trs_matrix();
        m[0..3].iter_mut().for_each(|v| *v = -*v);
        m
    };
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "a matrix of translation, rotation and scale",
            triangle_glb(|json, _| json["nodes"][0]["matrix"] = json!(trs_matrix())),
        ),
        ("a mirrored matrix", triangle_glb(|json, _| json["nodes"][0]["matrix"] = json!(mirrored))),
        (
            "a translation channel on a node with translation",
            triangle_glb(|json, bin| {
                json["nodes"][0]["translation"] = json!([1.0, 2.0, 3.0]);
                let s = sampler(json, bin, 2, "LINEAR");
                channel(json, s, 0, "translation");
            }),
        ),
        (
            "a skeleton at the joints' root, in the one scene",
            skinned(2, [0; 4], [1.0, 0.0, 0.0, 0.0], |json, _| {
                json["skins"][0]["skeleton"] = json["skins"][0]["joints"][0].clone();
            }),
        ),
        (
            "a texture on TEXCOORD_1 through a texture transform",
            triangle_glb(|json, bin| {
                textured(json, bin);
                let uv = zeros(json, bin, "VEC2", 5126, 3);
                json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(uv);
                uses(json, "KHR_texture_transform");
                json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
                    json!({"KHR_texture_transform": {"texCoord": 1}});
            }),
        ),
        (
            "a PNG and a WebP with EXT_texture_webp",
            triangle_glb(|json, bin| {
                textured(json, bin);
                uses(json, "EXT_texture_webp");
                let png = image(json, bin, &png_bytes(), "image/png");
                let webp = image(json, bin, WEBP, "image/webp");
                json["textures"][0]["source"] = json!(png);
                json["textures"][0]["extensions"] = json!({"EXT_texture_webp": {"source": webp}});
            }),
        ),
        (
            "a spot light with its cone angles in order",
            triangle_glb(|json, _| {
                let light = json!({"type": "spot", "color": [1, 0.5, 0], "range": 5,
                    "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.4}});
                lit(json, light, 0);
            }),
        ),
        (
            "two variants, each mapped once",
            triangle_glb(|json, _| {
                with_variants(json, json!([{"material": 0, "variants": [0]}, {"material": 0, "variants": [1]}]))
            }),
        ),
        (
            "a perspective camera, and an orthographic one with a negative xmag",
            triangle_glb(|json, _| {
                with_camera(
                    json,
                    json!({"type": "perspective", "perspective": {"yfov": 1, "znear": 0.1, "zfar": 100}}),
                );
                json["cameras"].as_array_mut().unwrap().push(
                    json!({"type": "orthographic", "orthographic": {"xmag": -1, "ymag": 1, "zfar": 2, "znear": 0}}),
                );
            }),
        ),
        (
            "an ior of 0 (no refraction)",
            triangle_glb(|json, bin| material_extension(json, bin, "KHR_materials_ior", json!({"ior": 0}))),
        ),
        (
            "a specular colour factor of 2",
            triangle_glb(|json, bin| {
                material_extension(json, bin, "KHR_materials_specular", json!({"specularColorFactor": [2, 2, 2]}))
            }),
        ),
    ];
    for (label, glb) in cases {
        accepted(label, &glb);
    }
}

/// An image in a file beside a `.gltf` is checked as an embedded one is: a PNG cut off
/// inside its header is refused at its `uri`, whole or not, and the same PNG whole is
/// accepted.
#[test]
fn image_files_beside_a_gltf_are_read_to_the_end_of_their_header() {
    let dir = tempfile::tempdir().unwrap();
    let (mut json, bin) = fixtures::triangle(crate::load_checks::TRIANGLE);
    let uv_bytes = vec![0u8; 24];
    let mut bin = bin;
    let uv = fixtures::append_view(&mut json, &mut bin, &uv_bytes);
    json["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": uv, "componentType": 5126, "count": 3, "type": "VEC2"}));
    let uv_accessor = json["accessors"].as_array().unwrap().len() - 1;
    json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv_accessor);
    json["images"] = json!([{"uri": "skin.png"}]);
    json["textures"] = json!([{"source": 0}]);
    json["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    json["meshes"][0]["primitives"][0]["material"] = json!(0);
    let gltf = dir.path().join("in.gltf");
    std::fs::write(&gltf, fixtures::triangle_gltf(&json, &bin)).unwrap();
    let png = png_bytes();
    let out = dir.path().join("out.glb");
    for (label, bytes, refused) in [("cut off", &png[..20], true), ("whole", &png[..], false)] {
        std::fs::write(dir.path().join("skin.png"), bytes).unwrap();
        if let Some(reports) = crate::common::validator::validate(&[&gltf]) {
            assert_eq!(reports[0].has_code("IMAGE_UNEXPECTED_EOS"), refused, "{label}: {:?}", reports[0]);
        }
        let (code, stderr) = crate::load_checks::run(&crate::load_checks::os(&[&"copy", &gltf, &out]));
        match refused {
            true => {
                assert_eq!(code, Some(1), "{label}: {stderr}");
                assert!(stderr.contains("/images/0/uri: the image data ends before its header does"), "{stderr}");
                assert!(!out.exists(), "{label}: written");
            }
            false => assert_eq!(code, Some(0), "{label}: {stderr}"),
        }
    }
}

/// What the validator requires of the extensions' own objects that morphmix once wrote
/// through (issue 39): lights and variants present and not empty, variants' names
/// strings, an `EXT_texture_webp` source that exists, and the tangent space a clearcoat
/// normal texture needs.
#[test]
fn extension_objects_that_break_the_rules_are_refused() {
    let root = |name: &'static str, content: Value| {
        triangle_glb(move |json, _| {
            uses(json, name);
            json["extensions"] = json!({ name: content });
        })
    };
    let cases = vec![
        Refusal {
            label: "KHR_lights_punctual without lights",
            glb: root("KHR_lights_punctual", json!({})),
            expected: vec!["/extensions/KHR_lights_punctual", "lights is missing"],
            code: Some("UNDEFINED_PROPERTY"),
        },
        Refusal {
            label: "KHR_lights_punctual with no lights",
            glb: root("KHR_lights_punctual", json!({"lights": []})),
            expected: vec!["/extensions/KHR_lights_punctual/lights", "lights is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "KHR_materials_variants without variants",
            glb: root("KHR_materials_variants", json!({})),
            expected: vec!["/extensions/KHR_materials_variants", "variants is missing"],
            code: Some("UNDEFINED_PROPERTY"),
        },
        Refusal {
            label: "KHR_materials_variants with no variants",
            glb: root("KHR_materials_variants", json!({"variants": []})),
            expected: vec!["/extensions/KHR_materials_variants/variants", "variants is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "a variant named by a number",
            glb: root("KHR_materials_variants", json!({"variants": [{"name": 0}]})),
            expected: vec!["/extensions/KHR_materials_variants/variants/0/name", "a variant's name is a string"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "an EXT_texture_webp source that does not exist",
            glb: triangle_glb(|json, _| {
                uses(json, "EXT_texture_webp");
                json["textures"] = json!([{"extensions": {"EXT_texture_webp": {"source": 3}}}]);
            }),
            expected: vec![
                "/textures/0/extensions/EXT_texture_webp/source",
                "3 is not an image of the asset (0 images)",
            ],
            code: Some("UNRESOLVED_REFERENCE"),
        },
        Refusal {
            label: "a clearcoat normal texture without a normal map or tangents",
            glb: triangle_glb(|json, bin| {
                material_extension(
                    json,
                    bin,
                    "KHR_materials_clearcoat",
                    json!({"clearcoatNormalTexture": {"index": 0}}),
                )
            }),
            expected: vec!["/meshes/0/primitives/0/material", "a clearcoat normal texture and no normal map"],
            code: Some("MESH_PRIMITIVE_NO_TANGENT_SPACE"),
        },
    ];
    refuse_all("Extension objects", cases);
}
