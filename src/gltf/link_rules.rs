//! Rules on how the document's objects fit together that the Khronos glTF-Validator
//! reports as errors, beyond the references [`super::validate::check_document`] checks:
//! transforms that animations and skins rely on, the skeletons of skins, the texture
//! coordinates and tangents that materials read, and the formats of images. Saving
//! writes the objects it does not edit as they are, so each of these would reach the
//! output.
//!
//! | rule | validator code |
//! |---|---|
//! | a node's `matrix` splits into translation, rotation and scale | `NODE_MATRIX_NON_TRS` |
//! | no translation, rotation or scale channel on a node with a `matrix` | `ANIMATION_CHANNEL_TARGET_NODE_MATRIX` |
//! | a skin's joints have a common ancestor (or are one) | `SKIN_NO_COMMON_ROOT` |
//! | a skin's `skeleton` is such a common root | `SKIN_SKELETON_INVALID` |
//! | a skinned node's scenes all hold its skeleton's root | `NODE_SKIN_NO_SCENE` |
//! | every texture a material reads names a `TEXCOORD_n` the primitive has | `MESH_PRIMITIVE_TOO_FEW_TEXCOORDS` |
//! | an anisotropy or clearcoat normal texture without a normal map only on a primitive with NORMAL and TANGENT | `MESH_PRIMITIVE_NO_TANGENT_SPACE` |
//! | a texture's `source` is a PNG or a JPEG | `TEXTURE_INVALID_IMAGE_MIME_TYPE` |
//! | an image's data is the format its `mimeType` says | `IMAGE_MIME_TYPE_INVALID` |
//! | image data in WebP only with `EXT_texture_webp` | `IMAGE_NON_ENABLED_MIME_TYPE` |
//! | a PNG, JPEG or WebP header that reads to its end by its format's rules ([`image_header`]) | `IMAGE_UNEXPECTED_EOS`, `IMAGE_DATA_INVALID` |
//! | an object of an extension the validator knows only on the kinds of object it extends | `UNEXPECTED_EXTENSION_OBJECT` |
//! | `KHR_texture_transform` of two-number offsets and scales, a number rotation, an unsigned `texCoord` | `ARRAY_LENGTH_NOT_IN_LIST`, `TYPE_MISMATCH`, `VALUE_NOT_IN_RANGE` |
//! | `KHR_animation_pointer` on a target of path `pointer` and no node, its pointer a JSON pointer | `KHR_ANIMATION_POINTER_ANIMATION_CHANNEL_TARGET_NODE`, `…_PATH`, `UNDEFINED_PROPERTY`, `PATTERN_MISMATCH` |
//! | `KHR_materials_variants`: variants, at least one, each named by a string; each primitive mapping a variant once, to variants and materials that exist | `UNDEFINED_PROPERTY`, `EMPTY_ENTITY`, `TYPE_MISMATCH`, `KHR_MATERIALS_VARIANTS_NON_UNIQUE_VARIANT`, `UNRESOLVED_REFERENCE`, `UNSATISFIED_DEPENDENCY` |
//! | `KHR_lights_punctual`: lights, at least one, each of a type; colour, intensity and range in range; a spot light's cone angles, outer beyond inner; nodes naming lights that exist | `UNDEFINED_PROPERTY`, `EMPTY_ENTITY`, `VALUE_NOT_IN_RANGE`, `KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES`, `UNRESOLVED_REFERENCE` |
//! | an `EXT_texture_webp` source that is an image of the asset | `UNRESOLVED_REFERENCE` |
//! | an image's data URI that parses and decodes | `INVALID_URI` |
//! | no repeats in `extensionsUsed`, `extensionsRequired`, a scene's nodes, a node's children or a skin's joints | `DUPLICATE_ELEMENTS` |
//! | `asset.version` and `asset.minVersion` are `major.minor`, the second no later | `PATTERN_MISMATCH`, `ASSET_MIN_VERSION_GREATER_THAN_VERSION` |

use std::collections::hash_map::Entry;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;

use serde_json::Value;

use crate::gltf::image_header::{self, Header};
use crate::gltf::validate::{items, kind_of, Problem};
use crate::gltf::{accessor, uri, Asset};

/// Reports each broken rule of the table above that the JSON alone tells (all but the
/// images' data) to `problem` (place, message), in document order.
pub(super) fn check(json: &Value, problem: &mut impl FnMut(String, String)) {
    check_version(json, problem);
    let nodes = items(json, "nodes");
    for (i, node) in nodes.iter().enumerate() {
        if let Some(m) = matrix(node) {
            if !is_identity(&m) && !splits_into_trs(&m) {
                problem(
                    format!("/nodes/{i}/matrix"),
                    "the matrix does not split into translation, rotation and scale (it shears or projects)".into(),
                );
            }
        }
    }
    for (a, animation) in items(json, "animations").iter().enumerate() {
        for (c, channel) in items(animation, "channels").iter().enumerate() {
            let Some(target) = channel.get("target") else { continue };
            let path = target.get("path").and_then(Value::as_str);
            let node = target.get("node").and_then(Value::as_u64).and_then(|n| nodes.get(n as usize));
            if let (Some(path @ ("translation" | "rotation" | "scale")), Some(node)) = (path, node) {
                if matrix(node).is_some() {
                    problem(
                        format!("/animations/{a}/channels/{c}/target"),
                        format!("animates {path} of a node that has a matrix; give the node translation, rotation and scale instead"),
                    );
                }
            }
        }
    }
    check_skins(json, nodes, problem);
    check_materials(json, problem);
    check_image_types(json, problem);
    check_extension_homes(json, problem);
    check_lights(json, nodes, problem);
    check_variants(json, problem);
    check_small_extensions(json, problem);
    check_repeats(json, problem);
}

/// The lists the validator reads as sets: each item once.
fn check_repeats(json: &Value, problem: &mut impl FnMut(String, String)) {
    let mut once = |list: &Value, place: String| {
        // Indices or names; an item of another type is another rule's problem.
        let mut first: HashMap<(Option<u64>, Option<&str>), usize> = HashMap::new();
        for (i, item) in list.as_array().into_iter().flatten().enumerate() {
            let key = (item.as_u64(), item.as_str());
            if key == (None, None) {
                continue;
            }
            match first.entry(key) {
                Entry::Occupied(at) => {
                    problem(format!("{place}/{i}"), format!("{item} is listed already, at {}", at.get()))
                }
                Entry::Vacant(slot) => {
                    slot.insert(i);
                }
            }
        }
    };
    for key in ["extensionsUsed", "extensionsRequired"] {
        once(json.get(key).unwrap_or(&Value::Null), format!("/{key}"));
    }
    for (key, list) in [("scenes", "nodes"), ("nodes", "children"), ("skins", "joints")] {
        for (i, object) in items(json, key).iter().enumerate() {
            once(object.get(list).unwrap_or(&Value::Null), format!("/{key}/{i}/{list}"));
        }
    }
}

/// The contents of `KHR_texture_transform` (on every texture info a material has) and
/// `KHR_animation_pointer`.
fn check_small_extensions(json: &Value, problem: &mut impl FnMut(String, String)) {
    let two_numbers = |v: &Value| v.as_array().is_some_and(|a| a.len() == 2 && a.iter().all(Value::is_number));
    for (m, material) in items(json, "materials").iter().enumerate() {
        for (slot, info) in texture_slots(material) {
            let Some(transform) = info.pointer("/extensions/KHR_texture_transform") else { continue };
            let place = format!("/materials/{m}{slot}/extensions/KHR_texture_transform");
            for key in ["offset", "scale"] {
                if let Some(value) = transform.get(key).filter(|v| !two_numbers(v)) {
                    problem(format!("{place}/{key}"), format!("{key} must be 2 numbers, not {value}"));
                }
            }
            if let Some(value) = transform.get("rotation").filter(|v| !v.is_number()) {
                problem(format!("{place}/rotation"), format!("rotation must be a number, not {value}"));
            }
            if let Some(value) = transform.get("texCoord").filter(|v| v.as_u64().is_none()) {
                problem(format!("{place}/texCoord"), format!("texCoord must be a non-negative integer, not {value}"));
            }
        }
    }
    for (a, animation) in items(json, "animations").iter().enumerate() {
        for (c, channel) in items(animation, "channels").iter().enumerate() {
            let Some(target) = channel.get("target") else { continue };
            let Some(pointer) = target.pointer("/extensions/KHR_animation_pointer") else { continue };
            let tp = format!("/animations/{a}/channels/{c}/target");
            if target.get("node").is_some() {
                problem(format!("{tp}/node"), "a channel animating a pointer has no node".into());
            }
            if let Some(path) = target.get("path").filter(|p| *p != "pointer") {
                problem(
                    format!("{tp}/path"),
                    format!("a channel animating a pointer has path \"pointer\", not {path}"),
                );
            }
            match pointer.get("pointer") {
                None => problem(format!("{tp}/extensions/KHR_animation_pointer"), "the pointer is missing".into()),
                Some(p) if !p.as_str().is_some_and(is_json_pointer) => problem(
                    format!("{tp}/extensions/KHR_animation_pointer/pointer"),
                    format!("{p} is not a JSON pointer (\"/meshes/0/weights\", ~0 for ~ and ~1 for /)"),
                ),
                Some(_) => {}
            }
        }
    }
}

/// Whether `s` is a JSON pointer (RFC 6901): empty, or `/`-led segments in which `~` is
/// only `~0` or `~1`.
fn is_json_pointer(s: &str) -> bool {
    let bytes = s.as_bytes();
    (bytes.is_empty() || bytes[0] == b'/')
        && bytes.iter().enumerate().all(|(i, &b)| b != b'~' || matches!(bytes.get(i + 1), Some(b'0' | b'1')))
}

/// `KHR_materials_variants`: the document's variants, and each primitive's mappings.
fn check_variants(json: &Value, problem: &mut impl FnMut(String, String)) {
    let root = json.pointer("/extensions/KHR_materials_variants");
    required_list(root, "/extensions/KHR_materials_variants", "variants", problem);
    let variants = items(root.unwrap_or(&Value::Null), "variants");
    for (v, variant) in variants.iter().enumerate() {
        let vp = format!("/extensions/KHR_materials_variants/variants/{v}");
        match variant.get("name") {
            None => problem(vp, "a variant needs a name".into()),
            Some(name) if !name.is_string() => {
                problem(format!("{vp}/name"), format!("a variant's name is a string, not {}", kind_of(name)))
            }
            Some(_) => {}
        }
    }
    let materials = items(json, "materials").len();
    for (m, mesh) in items(json, "meshes").iter().enumerate() {
        for (p, primitive) in items(mesh, "primitives").iter().enumerate() {
            let Some(mapped) = primitive.pointer("/extensions/KHR_materials_variants") else { continue };
            let pp = format!("/meshes/{m}/primitives/{p}/extensions/KHR_materials_variants");
            if root.is_none() {
                problem(pp.clone(), "the document defines no variants (its own KHR_materials_variants)".into());
                continue;
            }
            let mut seen = BTreeSet::new();
            for (k, mapping) in items(mapped, "mappings").iter().enumerate() {
                let kp = format!("{pp}/mappings/{k}");
                let Some(list) = mapping.get("variants").and_then(Value::as_array) else {
                    problem(kp, "a mapping needs its variants".into());
                    continue;
                };
                for (i, variant) in list.iter().enumerate() {
                    let Some(variant) = variant.as_u64() else { continue };
                    if !seen.insert(variant) {
                        problem(
                            format!("{kp}/variants/{i}"),
                            format!("variant {variant} is mapped twice on this primitive"),
                        );
                    } else if variant as usize >= variants.len() {
                        problem(
                            format!("{kp}/variants/{i}"),
                            format!("variant {variant} does not exist ({} variants)", variants.len()),
                        );
                    }
                }
                if let Some(material) = mapping.get("material").and_then(Value::as_u64) {
                    if material as usize >= materials {
                        problem(
                            format!("{kp}/material"),
                            format!("material {material} does not exist ({materials} materials)"),
                        );
                    }
                }
            }
        }
    }
}

/// The list `key` that an extension's root object (at `place`, when it has one) must
/// hold, with at least one item.
fn required_list(root: Option<&Value>, place: &str, key: &str, problem: &mut impl FnMut(String, String)) {
    let Some(root) = root.filter(|r| r.is_object()) else { return };
    match root.get(key) {
        None => problem(place.to_owned(), format!("{key} is missing; the extension's object requires it")),
        Some(list) if list.as_array().is_some_and(Vec::is_empty) => {
            problem(format!("{place}/{key}"), format!("{key} is an empty array (leave the extension out instead)"))
        }
        Some(_) => {}
    }
}

/// `KHR_lights_punctual`'s lights, as the validator reads them, and the nodes that place
/// them.
fn check_lights(json: &Value, nodes: &[Value], problem: &mut impl FnMut(String, String)) {
    const RIGHT_ANGLE: f64 = std::f64::consts::FRAC_PI_2;
    let root = json.pointer("/extensions/KHR_lights_punctual");
    required_list(root, "/extensions/KHR_lights_punctual", "lights", problem);
    let lights = items(root.unwrap_or(&Value::Null), "lights");
    for (l, light) in lights.iter().enumerate() {
        let lp = format!("/extensions/KHR_lights_punctual/lights/{l}");
        let number = |key: &str| light.get(key).map(|v| (v, v.as_f64()));
        if let Some(color) = light.get("color") {
            let rgb: Option<Vec<f64>> =
                color.as_array().filter(|c| c.len() == 3).and_then(|c| c.iter().map(Value::as_f64).collect());
            if !rgb.is_some_and(|rgb| rgb.iter().all(|c| (0.0..=1.0).contains(c))) {
                problem(format!("{lp}/color"), format!("color must be 3 numbers within 0..1, not {color}"));
            }
        }
        if let Some((value, x)) = number("intensity") {
            if !x.is_some_and(|x| x >= 0.0) {
                problem(format!("{lp}/intensity"), format!("intensity must be a number of at least 0, not {value}"));
            }
        }
        if let Some((value, x)) = number("range") {
            if !x.is_some_and(|x| x > 0.0) {
                problem(format!("{lp}/range"), format!("range must be a number more than 0, not {value}"));
            }
        }
        match light.get("type") {
            None => problem(lp.clone(), "a light needs a type (directional, point or spot)".into()),
            Some(t) if t == "spot" => {
                let Some(spot) = light.get("spot").filter(|s| s.is_object()) else {
                    problem(lp.clone(), "a spot light needs a spot object".into());
                    continue;
                };
                let angle = |key: &str, default: f64| spot.get(key).map_or(Some(default), Value::as_f64);
                let (inner, outer) = (angle("innerConeAngle", 0.0), angle("outerConeAngle", RIGHT_ANGLE / 2.0));
                match (inner, outer) {
                    (Some(inner), _) if !(0.0..RIGHT_ANGLE).contains(&inner) => problem(
                        format!("{lp}/spot/innerConeAngle"),
                        format!("innerConeAngle {inner} is not within 0..π/2 (π/2 excluded)"),
                    ),
                    (_, Some(outer)) if !(outer > 0.0 && outer <= RIGHT_ANGLE) => problem(
                        format!("{lp}/spot/outerConeAngle"),
                        format!("outerConeAngle {outer} is not within 0..π/2 (0 excluded)"),
                    ),
                    (Some(inner), Some(outer)) if outer <= inner => problem(
                        format!("{lp}/spot"),
                        format!("outerConeAngle {outer} is not more than innerConeAngle {inner}"),
                    ),
                    (None, _) | (_, None) => problem(format!("{lp}/spot"), "cone angles must be numbers".into()),
                    _ => {}
                }
            }
            Some(_) => {}
        }
    }
    for (i, node) in nodes.iter().enumerate() {
        let Some(placed) = node.pointer("/extensions/KHR_lights_punctual") else { continue };
        match placed.get("light").and_then(Value::as_u64) {
            Some(l) if (l as usize) < lights.len() => {}
            Some(l) => problem(
                format!("/nodes/{i}/extensions/KHR_lights_punctual/light"),
                format!("light {l} does not exist ({} lights)", lights.len()),
            ),
            None => problem(
                format!("/nodes/{i}/extensions/KHR_lights_punctual"),
                "light must be the index of a light".into(),
            ),
        }
    }
}

/// The kinds of object that each extension the validator reads may extend (none: it
/// has no objects, only its name in `extensionsUsed`).
const EXTENSION_HOMES: &[(&str, &[&str])] = &[
    ("EXT_texture_webp", &["texture"]),
    ("KHR_animation_pointer", &["animation channel target"]),
    ("KHR_lights_punctual", &["glTF root", "node"]),
    ("KHR_materials_anisotropy", &["material"]),
    ("KHR_materials_clearcoat", &["material"]),
    ("KHR_materials_dispersion", &["material"]),
    ("KHR_materials_emissive_strength", &["material"]),
    ("KHR_materials_ior", &["material"]),
    ("KHR_materials_iridescence", &["material"]),
    ("KHR_materials_pbrSpecularGlossiness", &["material"]),
    ("KHR_materials_sheen", &["material"]),
    ("KHR_materials_specular", &["material"]),
    ("KHR_materials_transmission", &["material"]),
    ("KHR_materials_unlit", &["material"]),
    ("KHR_materials_variants", &["glTF root", "mesh primitive"]),
    ("KHR_materials_volume", &["material"]),
    ("KHR_mesh_quantization", &[]),
    ("KHR_node_visibility", &["node"]),
    ("KHR_texture_transform", &["texture info"]),
];

/// The objects of used extensions that [`EXTENSION_HOMES`] places elsewhere: each glTF
/// object is visited with its kind (the validator reads an unused extension as unknown,
/// and leaves it alone).
fn check_extension_homes(json: &Value, problem: &mut impl FnMut(String, String)) {
    let used = items(json, "extensionsUsed");
    let mut visit = |object: &Value, kind: &str, place: &str| {
        for name in object.get("extensions").and_then(Value::as_object).into_iter().flat_map(|e| e.keys()) {
            let Some((_, homes)) = EXTENSION_HOMES.iter().find(|(known, _)| known == name) else { continue };
            if used.iter().any(|u| u == name) && !homes.contains(&kind) {
                let belongs = match homes {
                    [] => "it has no objects".to_owned(),
                    _ => format!("it extends a {}", homes.join(" or a ")),
                };
                problem(format!("{place}/extensions/{name}"), format!("{name} does not extend a {kind}: {belongs}"));
            }
        }
    };
    visit(json, "glTF root", "");
    if let Some(asset) = json.get("asset") {
        visit(asset, "asset", "/asset");
    }
    let kinds = [
        ("accessors", "accessor"),
        ("animations", "animation"),
        ("buffers", "buffer"),
        ("bufferViews", "buffer view"),
        ("cameras", "camera"),
        ("images", "image"),
        ("materials", "material"),
        ("meshes", "mesh"),
        ("nodes", "node"),
        ("samplers", "sampler"),
        ("scenes", "scene"),
        ("skins", "skin"),
        ("textures", "texture"),
    ];
    for (key, kind) in kinds {
        for (i, object) in items(json, key).iter().enumerate() {
            let place = format!("/{key}/{i}");
            visit(object, kind, &place);
            let mut part = |pointer: &str, kind: &str| {
                if let Some(inner) = object.pointer(pointer).filter(|v| v.is_object()) {
                    visit(inner, kind, &format!("{place}{pointer}"));
                }
            };
            match key {
                "accessors" => {
                    part("/sparse", "sparse accessor");
                    part("/sparse/indices", "sparse accessor's indices");
                    part("/sparse/values", "sparse accessor's values");
                }
                "cameras" => {
                    part("/perspective", "perspective camera");
                    part("/orthographic", "orthographic camera");
                }
                "materials" => {
                    part("/pbrMetallicRoughness", "metallic-roughness model");
                    for (slot, _) in texture_slots(object) {
                        part(&slot, "texture info");
                    }
                }
                "animations" => {
                    for (c, channel) in items(object, "channels").iter().enumerate() {
                        visit(channel, "animation channel", &format!("{place}/channels/{c}"));
                        if let Some(target) = channel.get("target") {
                            visit(target, "animation channel target", &format!("{place}/channels/{c}/target"));
                        }
                    }
                    for (s, sampler) in items(object, "samplers").iter().enumerate() {
                        visit(sampler, "animation sampler", &format!("{place}/samplers/{s}"));
                    }
                }
                "meshes" => {
                    for (p, primitive) in items(object, "primitives").iter().enumerate() {
                        visit(primitive, "mesh primitive", &format!("{place}/primitives/{p}"));
                    }
                }
                _ => {}
            }
        }
    }
}

/// `asset.version` and `asset.minVersion`: `major.minor` numbers, the minimum no later.
fn check_version(json: &Value, problem: &mut impl FnMut(String, String)) {
    let parse = |s: &str| -> Option<(u64, u64)> {
        let (major, minor) = s.split_once('.')?;
        let number = |n: &str| (!n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())).then(|| n.parse().ok())?;
        // The schema's pattern: no leading zeros but a lone 0.
        let plain = |n: &str| n == "0" || !n.starts_with('0');
        (plain(major) && plain(minor)).then_some((number(major)?, number(minor)?))
    };
    let asset = json.get("asset");
    let version = asset.and_then(|a| a.get("version")).and_then(Value::as_str);
    let parsed = version.and_then(parse);
    if let (Some(v), None) = (version, parsed) {
        problem("/asset/version".into(), format!("version {v:?} is not of the form major.minor (\"2.0\")"));
    }
    if let Some(min) = asset.and_then(|a| a.get("minVersion")).and_then(Value::as_str) {
        match (parse(min), parsed) {
            (None, _) => {
                problem("/asset/minVersion".into(), format!("minVersion {min:?} is not of the form major.minor"))
            }
            (Some(low), Some(high)) if low > high => problem(
                "/asset/minVersion".into(),
                format!("minVersion {min:?} is later than version {:?}", version.unwrap_or_default()),
            ),
            _ => {}
        }
    }
}

/// A node's `matrix` when it is 16 numbers (column-major).
fn matrix(node: &Value) -> Option<[f64; 16]> {
    let list = node.get("matrix")?.as_array().filter(|a| a.len() == 16)?;
    let mut m = [0.0; 16];
    for (slot, value) in m.iter_mut().zip(list) {
        *slot = value.as_f64()?;
    }
    Some(m)
}

fn is_identity(m: &[f64; 16]) -> bool {
    (0..16).all(|i| m[i] == if i % 5 == 0 { 1.0 } else { 0.0 })
}

/// Whether the validator takes `matrix` apart into translation, rotation and scale:
/// its matrix library's decomposition and recomposition, in that library's
/// single-precision storage (each stored value rounded to f32, arithmetic in f64), and
/// its comparison of the two by their largest column sums of magnitudes. A shear or a
/// projection fails; so does a singular matrix.
fn splits_into_trs(matrix: &[f64; 16]) -> bool {
    let m: [f32; 16] = std::array::from_fn(|i| matrix[i] as f32);
    if m[3] != 0.0 || m[7] != 0.0 || m[11] != 0.0 || m[15] != 1.0 {
        return false;
    }
    let determinant = determinant(&m);
    if determinant == 0.0 {
        return false;
    }
    let g = |i: usize| m[i] as f64;
    let length = |c: usize| (g(c) * g(c) + g(c + 1) * g(c + 1) + g(c + 2) * g(c + 2)).sqrt();
    let mut sx = length(0);
    let (sy, sz) = (length(4), length(8));
    if determinant < 0.0 {
        sx = -sx;
    }
    let inverse = [1.0 / sx, 1.0 / sy, 1.0 / sz];
    // The rotation part, column-major, each column divided by its scale.
    let r: [f32; 9] = std::array::from_fn(|k| (g(k / 3 * 4 + k % 3) * inverse[k / 3]) as f32);
    let at = |row: usize, col: usize| r[col * 3 + row] as f64;
    let mut q = [0f32; 4];
    let trace = at(0, 0) + at(1, 1) + at(2, 2);
    if trace > 0.0 {
        let s = (trace + 1.0).sqrt();
        q[3] = (s * 0.5) as f32;
        let s = 0.5 / s;
        q[0] = ((at(2, 1) - at(1, 2)) * s) as f32;
        q[1] = ((at(0, 2) - at(2, 0)) * s) as f32;
        q[2] = ((at(1, 0) - at(0, 1)) * s) as f32;
    } else {
        let i = if at(0, 0) < at(1, 1) {
            if at(1, 1) < at(2, 2) {
                2
            } else {
                1
            }
        } else if at(0, 0) < at(2, 2) {
            2
        } else {
            0
        };
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let s = (at(i, i) - at(j, j) - at(k, k) + 1.0).sqrt();
        q[i] = (s * 0.5) as f32;
        let s = 0.5 / s;
        q[3] = ((at(k, j) - at(j, k)) * s) as f32;
        q[j] = ((at(j, i) + at(i, j)) * s) as f32;
        q[k] = ((at(k, i) + at(i, k)) * s) as f32;
    }
    let scale = [sx as f32, sy as f32, sz as f32];
    let [x, y, z, w] = q.map(f64::from);
    let (x2, y2, z2) = (x + x, y + y, z + z);
    let (xx, xy, xz, yy, yz, zz) = (x * x2, x * y2, x * z2, y * y2, y * z2, z * z2);
    let (wx, wy, wz) = (w * x2, w * y2, w * z2);
    let rotation =
        [[1.0 - (yy + zz), xy + wz, xz - wy], [xy - wz, 1.0 - (xx + zz), yz + wx], [xz + wy, yz - wx, 1.0 - (xx + yy)]];
    let mut rebuilt = [0f32; 16];
    for col in 0..3 {
        for row in 0..3 {
            let stored = rotation[col][row] as f32;
            rebuilt[col * 4 + row] = (stored as f64 * scale[col] as f64) as f32;
        }
    }
    rebuilt[12..15].copy_from_slice(&m[12..15]);
    rebuilt[15] = 1.0;
    let norm =
        |a: &[f32; 16]| a.chunks(4).map(|col| col.iter().map(|v| (*v as f64).abs()).sum::<f64>()).fold(0.0, f64::max);
    (norm(&rebuilt) - norm(&m)).abs() < 0.00005
}

/// The determinant of a column-major 4×4 matrix, expanded as the validator's matrix
/// library expands it (so that a matrix it finds singular is found singular here).
fn determinant(m: &[f32; 16]) -> f64 {
    let g = |i: usize| m[i] as f64;
    let d01_01 = g(0) * g(5) - g(1) * g(4);
    let d01_02 = g(0) * g(6) - g(2) * g(4);
    let d01_03 = g(0) * g(7) - g(3) * g(4);
    let d01_12 = g(1) * g(6) - g(2) * g(5);
    let d01_13 = g(1) * g(7) - g(3) * g(5);
    let d01_23 = g(2) * g(7) - g(3) * g(6);
    let d201_012 = g(8) * d01_12 - g(9) * d01_02 + g(10) * d01_01;
    let d201_013 = g(8) * d01_13 - g(9) * d01_03 + g(11) * d01_01;
    let d201_023 = g(8) * d01_23 - g(10) * d01_03 + g(11) * d01_02;
    let d201_123 = g(9) * d01_23 - g(10) * d01_13 + g(11) * d01_12;
    -d201_123 * g(12) + d201_023 * g(13) - d201_013 * g(14) + d201_012 * g(15)
}

/// Skins: joints under one common root, a `skeleton` that is one, and every scene that
/// shows a skinned node holding the topmost common root.
fn check_skins(json: &Value, nodes: &[Value], problem: &mut impl FnMut(String, String)) {
    let skins = items(json, "skins");
    if skins.is_empty() {
        return;
    }
    let node_index = |v: &Value| v.as_u64().map(|n| n as usize).filter(|&n| n < nodes.len());
    // A node listed as a child twice has the later parent, as the validator links them.
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (i, node) in nodes.iter().enumerate() {
        for child in items(node, "children").iter().filter_map(node_index) {
            parent[child] = Some(i);
        }
    }
    // The ancestors of `node`, itself first, up to its root (or round a loop once), and
    // the same as a set: a deep hierarchy is walked once per joint, not once per step.
    let ancestors = |node: usize| -> (Vec<usize>, HashSet<usize>) {
        let (mut chain, mut on_chain) = (vec![node], HashSet::from([node]));
        while let Some(p) = parent[*chain.last().unwrap_or(&node)] {
            if !on_chain.insert(p) {
                break;
            }
            chain.push(p);
        }
        (chain, on_chain)
    };
    // Per skin, its joints' common ancestors, nearest the first joint first.
    let roots: Vec<Vec<usize>> = skins
        .iter()
        .map(|skin| {
            let mut joints = items(skin, "joints").iter().filter_map(node_index);
            let Some(first) = joints.next() else { return Vec::new() };
            let (mut common, _) = ancestors(first);
            for joint in joints {
                let (_, theirs) = ancestors(joint);
                common.retain(|n| theirs.contains(n));
            }
            common
        })
        .collect();
    for (s, skin) in skins.iter().enumerate() {
        if skin.get("joints").and_then(Value::as_array).is_some_and(|j| !j.is_empty()) && roots[s].is_empty() {
            problem(format!("/skins/{s}/joints"), "the joints have no common root: they lie in separate trees".into());
        }
        if let Some(skeleton) = skin.get("skeleton").and_then(node_index) {
            if !roots[s].contains(&skeleton) {
                problem(
                    format!("/skins/{s}/skeleton"),
                    format!("node {skeleton} is not an ancestor of every joint (or a joint above all the others)"),
                );
            }
        }
    }
    // The scenes that show each node, from their roots down.
    let mut scenes_of: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); nodes.len()];
    for (s, scene) in items(json, "scenes").iter().enumerate() {
        let mut seen = vec![false; nodes.len()];
        let mut stack: Vec<usize> = items(scene, "nodes").iter().filter_map(node_index).collect();
        while let Some(n) = stack.pop() {
            scenes_of[n].insert(s);
            if !std::mem::replace(&mut seen[n], true) {
                stack.extend(items(&nodes[n], "children").iter().filter_map(node_index));
            }
        }
    }
    for (i, node) in nodes.iter().enumerate() {
        let Some(skin) = node.get("skin").and_then(Value::as_u64).map(|s| s as usize).filter(|&s| s < skins.len())
        else {
            continue;
        };
        let Some(&top) = roots[skin].iter().find(|&&r| parent[r].is_none()) else { continue };
        if !scenes_of[i].is_subset(&scenes_of[top]) {
            problem(
                format!("/nodes/{i}"),
                format!("the node is skinned by skin {skin}, but a scene that shows it does not hold node {top}, the root of its joints"),
            );
        }
    }
}

/// The texture slots of each material extension the validator reads textures of.
pub(super) const EXTENSION_TEXTURES: &[(&str, &[&str])] = &[
    ("KHR_materials_anisotropy", &["anisotropyTexture"]),
    ("KHR_materials_clearcoat", &["clearcoatTexture", "clearcoatRoughnessTexture", "clearcoatNormalTexture"]),
    ("KHR_materials_iridescence", &["iridescenceTexture", "iridescenceThicknessTexture"]),
    ("KHR_materials_pbrSpecularGlossiness", &["diffuseTexture", "specularGlossinessTexture"]),
    ("KHR_materials_sheen", &["sheenColorTexture", "sheenRoughnessTexture"]),
    ("KHR_materials_specular", &["specularTexture", "specularColorTexture"]),
    ("KHR_materials_transmission", &["transmissionTexture"]),
    ("KHR_materials_volume", &["thicknessTexture"]),
];

/// The texture slots of `material`, core and of the extensions the validator reads
/// ([`EXTENSION_TEXTURES`]): (place inside the material, the slot's value).
pub(super) fn texture_slots(material: &Value) -> Vec<(String, &Value)> {
    let core = [
        "/pbrMetallicRoughness/baseColorTexture",
        "/pbrMetallicRoughness/metallicRoughnessTexture",
        "/normalTexture",
        "/occlusionTexture",
        "/emissiveTexture",
    ];
    let extensions = EXTENSION_TEXTURES
        .iter()
        .flat_map(|(extension, keys)| keys.iter().map(move |key| format!("/extensions/{extension}/{key}")));
    core.into_iter()
        .map(str::to_owned)
        .chain(extensions)
        .filter_map(|pointer| material.pointer(&pointer).map(|slot| (pointer, slot)))
        .collect()
}

/// Every texture coordinate set `material` reads: (place inside the material, set).
fn texture_sets(material: &Value) -> Vec<(String, u64)> {
    let mut sets = Vec::new();
    for (place, info) in texture_slots(material).into_iter().filter(|(_, info)| info.is_object()) {
        sets.push((format!("{place}/texCoord"), info.get("texCoord").and_then(Value::as_u64).unwrap_or(0)));
        let transform = info.pointer("/extensions/KHR_texture_transform/texCoord").and_then(Value::as_u64);
        if let Some(set) = transform {
            sets.push((format!("{place}/extensions/KHR_texture_transform/texCoord"), set));
        }
    }
    sets
}

/// Each primitive's materials (its own and its variants'): the texture coordinate sets
/// they read are ones the primitive has, and a material that needs tangents without a
/// normal map to make them from finds them.
fn check_materials(json: &Value, problem: &mut impl FnMut(String, String)) {
    let materials = items(json, "materials");
    for (m, mesh) in items(json, "meshes").iter().enumerate() {
        for (p, primitive) in items(mesh, "primitives").iter().enumerate() {
            let attributes = primitive.get("attributes").and_then(Value::as_object);
            let has = |name: &str| attributes.is_some_and(|a| a.contains_key(name));
            let sets = attributes.map_or(0, |a| a.keys().filter(|k| k.starts_with("TEXCOORD_")).count() as u64);
            let variants =
                items(primitive.pointer("/extensions/KHR_materials_variants").unwrap_or(&Value::Null), "mappings");
            let mut uses: Vec<(String, &Value)> = vec![(format!("/meshes/{m}/primitives/{p}/material"), primitive)];
            for (k, mapping) in variants.iter().enumerate() {
                uses.push((
                    format!("/meshes/{m}/primitives/{p}/extensions/KHR_materials_variants/mappings/{k}/material"),
                    mapping,
                ));
            }
            for (place, user) in uses {
                let Some((index, material)) = user
                    .get("material")
                    .and_then(Value::as_u64)
                    .and_then(|i| materials.get(i as usize).map(|material| (i, material)))
                else {
                    continue;
                };
                for (slot, set) in texture_sets(material) {
                    if set >= sets {
                        problem(
                            place.clone(),
                            format!(
                                "material {index} reads TEXCOORD_{set} ({slot}), which the primitive does not have"
                            ),
                        );
                    }
                }
                // The textures that need a tangent space, which only the material's own
                // normal map could give in the primitive's stead.
                let tangent_users = [
                    ("/extensions/KHR_materials_anisotropy/anisotropyTexture", "an anisotropy texture"),
                    ("/extensions/KHR_materials_clearcoat/clearcoatNormalTexture", "a clearcoat normal texture"),
                ];
                let needs = tangent_users.iter().find(|(pointer, _)| material.pointer(pointer).is_some());
                if let Some((_, what)) = needs {
                    if material.get("normalTexture").is_none() && !(has("NORMAL") && has("TANGENT")) {
                        problem(
                            place.clone(),
                            format!("material {index} has {what} and no normal map, so it needs the primitive's NORMAL and TANGENT"),
                        );
                    }
                }
            }
        }
    }
}

/// The declared formats of the textures' core `source`s. (Another `mimeType` on an image
/// no texture shows is only a warning to the validator.)
fn check_image_types(json: &Value, problem: &mut impl FnMut(String, String)) {
    let images = items(json, "images");
    for (t, texture) in items(json, "textures").iter().enumerate() {
        if let Some(source) = texture.pointer("/extensions/EXT_texture_webp/source") {
            if source.as_u64().is_none_or(|s| (s as usize) >= images.len()) {
                problem(
                    format!("/textures/{t}/extensions/EXT_texture_webp/source"),
                    format!("{source} is not an image of the asset ({} images)", images.len()),
                );
            }
        }
        let image = texture.get("source").and_then(Value::as_u64).and_then(|s| images.get(s as usize));
        let mime = image.and_then(|i| i.get("mimeType")).and_then(Value::as_str);
        if let Some(mime) = mime.filter(|m| !["image/jpeg", "image/png"].contains(m)) {
            problem(
                format!("/textures/{t}/source"),
                format!("a texture's source is a PNG or a JPEG, not {mime:?}; other formats go in the extension's own source"),
            );
        }
    }
}

/// The problems of the images' data that an output would inherit ([`image_header`]):
/// a header that ends early or breaks its format's rules, data in a format other than
/// the one `mimeType` declares, WebP data without `EXT_texture_webp`, and a texture
/// whose core `source` holds neither PNG nor JPEG data (its format told from the data
/// when the image declares none). Only headers are read: of an image in a file, its first
/// [`HEAD`] bytes, and the rest only when the header runs on past them.
pub(super) fn image_problems(asset: &Asset) -> Vec<Problem> {
    let json = asset.json();
    let webp_used = items(json, "extensionsUsed").iter().any(|e| e == "EXT_texture_webp");
    let mut problems = Vec::new();
    let images = asset.array("images");
    let mut found: Vec<Option<&'static str>> = vec![None; images.len()];
    for (i, image) in images.iter().enumerate() {
        // An image with extensions is read by them; the validator leaves its data alone,
        // but not a data URI it cannot parse.
        if image.get("extensions").and_then(Value::as_object).is_some_and(|e| !e.is_empty()) {
            problems.extend(data_uri_bytes(image, i).err());
            continue;
        }
        let (header, place) = match image_header_of(asset, i, image) {
            Ok(Some(found)) => found,
            Ok(None) => continue,
            Err(problem) => {
                problems.push(problem);
                continue;
            }
        };
        let mut problem = |message: String| problems.push(Problem { place: place.clone(), message });
        let format = match header {
            Header::Read(format) => format,
            Header::Unrecognized => continue,
            Header::Truncated => {
                problem("the image data ends before its header does".into());
                continue;
            }
            Header::Invalid(why) => {
                problem(format!("the image data is not a valid image: {why}"));
                continue;
            }
        };
        found[i] = Some(format);
        let declared = image.get("mimeType").and_then(Value::as_str);
        if let Some(declared) = declared.filter(|&d| d != format) {
            problem(format!("the data is {format}, but mimeType says {declared}"));
        } else if format == "image/webp" && !webp_used {
            problem(format!("the data is {format}, which needs EXT_texture_webp in extensionsUsed"));
        }
    }
    for (t, texture) in asset.array("textures").iter().enumerate() {
        let Some(s) = texture.get("source").and_then(Value::as_u64).map(|s| s as usize).filter(|&s| s < images.len())
        else {
            continue;
        };
        // A declared type is checked with the JSON ([`check`]).
        if images[s].get("mimeType").is_some() {
            continue;
        }
        if let Some(format) = found[s].filter(|f| !["image/jpeg", "image/png"].contains(f)) {
            problems.push(Problem {
                place: format!("/textures/{t}/source"),
                message: format!("a texture's source is a PNG or a JPEG, but image {s} is {format}"),
            });
        }
    }
    problems
}

/// How many bytes of an image file are read first: enough for the header of nearly
/// every image.
const HEAD: usize = 64 * 1024;

/// The header of image `i` and the place of its data (its bufferView or uri), or `None`
/// when its data cannot be read: what stops that is reported by the checks that read
/// the image whole. A data URI that does not parse or decode is the problem returned
/// (`INVALID_URI` to the validator).
fn image_header_of(asset: &Asset, i: usize, image: &Value) -> Result<Option<(Header, String)>, Problem> {
    if let Some(v) = image.get("bufferView").and_then(Value::as_u64) {
        let place = format!("/images/{i}/bufferView");
        let Ok((bytes, _)) = accessor::view_bytes(asset, v as usize, &place) else { return Ok(None) };
        return Ok(Some((image_header::read(bytes), place)));
    }
    if let Some(bytes) = data_uri_bytes(image, i)? {
        return Ok(Some((image_header::read(&bytes), format!("/images/{i}/uri"))));
    }
    let place = format!("/images/{i}/uri");
    let Some(text) = image.get("uri").and_then(Value::as_str) else { return Ok(None) };
    let Ok(uri::Uri::Relative(rel)) = uri::parse(text, &place, asset.allows_outside_uris()) else { return Ok(None) };
    let Ok(head) = asset.read_resource_head(Path::new(&rel), &place, HEAD) else { return Ok(None) };
    let header = match image_header::read(&head) {
        Header::Truncated if head.len() == HEAD => {
            let Ok(whole) = asset.read_resource(Path::new(&rel), &place) else { return Ok(None) };
            image_header::read(&whole)
        }
        header => header,
    };
    Ok(Some((header, place)))
}

/// The bytes of image `i`'s data URI (`None` when its uri is not one), or the problem
/// when the URI does not parse or its payload does not decode.
fn data_uri_bytes(image: &Value, i: usize) -> Result<Option<Vec<u8>>, Problem> {
    let Some(text) = image.get("uri").and_then(Value::as_str).filter(|u| u.starts_with("data:")) else {
        return Ok(None);
    };
    let place = format!("/images/{i}/uri");
    let bytes = uri::parse(text, &place, true).and_then(|parsed| match parsed {
        uri::Uri::Data { payload, base64, .. } => uri::decode_payload(payload, base64, &place),
        uri::Uri::Relative(_) => Ok(Vec::new()),
    });
    bytes.map(Some).map_err(|e| Problem { place, message: e.message().to_owned() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_of_a_translation_rotation_and_scale_split_and_shears_do_not() {
        // 30° about z, scaled by (2, 3, 0.5), mirrored in x, moved by (1, 2, 3).
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let trs = [2.0 * c, 2.0 * s, 0.0, 0.0, -3.0 * s, 3.0 * c, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 2.0, 3.0, 1.0];
        assert!(splits_into_trs(&trs));
        let mut mirrored = trs;
        mirrored[0..3].iter_mut().for_each(|v| *v = -*v);
        assert!(splits_into_trs(&mirrored));
        let mut shear = [1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert!(!splits_into_trs(&shear));
        shear[4] = 0.0;
        assert!(splits_into_trs(&shear));
        let mut projective = shear;
        projective[11] = -1.0;
        assert!(!splits_into_trs(&projective));
        let mut singular = shear;
        singular[10] = 0.0;
        assert!(!splits_into_trs(&singular));
    }

    #[test]
    fn json_pointers_escape_tildes() {
        for good in ["", "/", "/meshes/0/weights", "/a~0b/c~1d", "//"] {
            assert!(is_json_pointer(good), "{good:?}");
        }
        for bad in ["meshes/0", "/a~2", "/a~", "~0"] {
            assert!(!is_json_pointer(bad), "{bad:?}");
        }
    }

    #[test]
    fn versions_are_major_minor_and_the_minimum_no_later() {
        let problems = |asset: Value| {
            let mut found = Vec::new();
            check_version(&serde_json::json!({ "asset": asset }), &mut |place, _| found.push(place));
            found
        };
        assert!(problems(serde_json::json!({"version": "2.0", "minVersion": "2.0"})).is_empty());
        assert_eq!(problems(serde_json::json!({"version": "2.0x"})), ["/asset/version"]);
        assert_eq!(problems(serde_json::json!({"version": "2.01"})), ["/asset/version"]);
        assert_eq!(problems(serde_json::json!({"version": "2.0", "minVersion": "2.1"})), ["/asset/minVersion"]);
        assert_eq!(problems(serde_json::json!({"version": "2.10", "minVersion": "2.9"})), Vec::<String>::new());
    }
}
