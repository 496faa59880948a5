//! Rules on the document's JSON that the Khronos glTF-Validator reports as errors,
//! beyond the structure [`super::validate::check_document`] checks first (buffers,
//! views, accessors, references, nodes): the attributes of a mesh primitive and of its
//! morph targets, animation channels and the counts of their samplers, cameras,
//! materials' factors, names, and the arrays that must not be empty. Saving writes the
//! JSON it does not edit as it is, so each of these would reach the output.
//!
//! | rule | validator code |
//! |---|---|
//! | attribute names glTF defines (or `_` for an application's own) | `MESH_PRIMITIVE_INVALID_ATTRIBUTE` |
//! | `TEXCOORD_n`, `COLOR_n`, `JOINTS_n`, `WEIGHTS_n` numbered from 0 without gaps | `MESH_PRIMITIVE_INDEXED_SEMANTIC_CONTINUITY` |
//! | as many `JOINTS_n` as `WEIGHTS_n` | `MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH` |
//! | one count for every attribute of a primitive | `MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT` |
//! | a target's attributes also on the primitive, of its count | `MESH_PRIMITIVE_MORPH_TARGET_NO_BASE_ACCESSOR`, `…_INVALID_ATTRIBUTE_COUNT` |
//! | a channel's target animated by no other channel | `ANIMATION_DUPLICATE_TARGETS` |
//! | a sampler's output: one key (three for a cubic spline) per input time, times the targets for `weights` | `ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT` |
//! | input times with `min` and `max`; a cubic spline of two keys at least | `ANIMATION_SAMPLER_INPUT_ACCESSOR_WITHOUT_BOUNDS`, `…_TOO_FEW_ELEMENTS` |
//! | `weights` animated only on a node whose mesh has morph targets | `ANIMATION_CHANNEL_TARGET_NODE_WEIGHTS_NO_MORPHS` |
//! | a perspective camera's `zfar` beyond `znear`, an orthographic one's `xmag`, `ymag` not 0 | `CAMERA_ZFAR_LEQUAL_ZNEAR`, `CAMERA_XMAG_YMAG_ZERO` |
//! | a camera's `type` and the one projection it names, with its required numbers; `yfov`, `znear` and `zfar` (`aspectRatio`) more than 0, an orthographic `znear` at least 0 | `UNDEFINED_PROPERTY`, `ONE_OF_MISMATCH`, `VALUE_NOT_IN_RANGE` |
//! | materials' factors within their ranges, of their lengths, those of the material extensions the validator reads too ([`FACTORS`]) | `VALUE_NOT_IN_RANGE`, `ARRAY_LENGTH_NOT_IN_LIST` |
//! | names are strings | `TYPE_MISMATCH` |
//! | `normalized` only on byte and short components | `ACCESSOR_NORMALIZED_INVALID` |
//! | every extension object named in `extensionsUsed` | `UNDECLARED_EXTENSION` |
//! | every `extensions` an object, of objects | `TYPE_MISMATCH` |
//! | a skin's joints, an animation's channels and samplers present | `UNDEFINED_PROPERTY` |
//! | every required extension used; `KHR_mesh_quantization` required | `UNUSED_EXTENSION_REQUIRED`, `NON_REQUIRED_EXTENSION` |
//! | joints, scene nodes, targets, channels and samplers not empty | `EMPTY_ENTITY` |

use serde_json::Value;

use crate::gltf::validate::{items, kind_of, target_count, AccessorFacts, ROOT_ARRAYS};

/// Reports each broken rule (the table above) to `problem` (place, message), in
/// document order.
pub(super) fn check(json: &Value, facts: &[AccessorFacts], problem: &mut impl FnMut(String, String)) {
    // Every root array but the extension lists holds objects that may have a name.
    for key in ROOT_ARRAYS.iter().filter(|k| !k.starts_with("extensions")) {
        for (i, object) in items(json, key).iter().enumerate() {
            if object.get("name").is_some_and(|n| !n.is_string()) {
                problem(format!("/{key}/{i}/name"), "name must be a string".into());
            }
        }
    }
    for (i, accessor) in facts.iter().enumerate() {
        let wide = matches!(accessor.component_type, Some(5125 | 5126));
        if wide && accessor.normalized {
            problem(format!("/accessors/{i}/normalized"), "only byte and short components can be normalized".into());
        }
    }
    let used: Vec<&str> = items(json, "extensionsUsed").iter().filter_map(Value::as_str).collect();
    let required: Vec<&str> = items(json, "extensionsRequired").iter().filter_map(Value::as_str).collect();
    for (i, name) in required.iter().enumerate() {
        if !used.contains(name) {
            problem(format!("/extensionsRequired/{i}"), format!("{name} is required but not listed in extensionsUsed"));
        }
    }
    // Quantized attributes cannot be read without the extension.
    if let Some(i) =
        used.iter().position(|&e| e == "KHR_mesh_quantization").filter(|_| !required.contains(&"KHR_mesh_quantization"))
    {
        problem(format!("/extensionsUsed/{i}"), "KHR_mesh_quantization must also be in extensionsRequired".into());
    }
    undeclared_extensions(json, &mut String::new(), &used, problem);
    // (object, its list, whether the list is required)
    for (key, inner, required) in [
        ("skins", "joints", true),
        ("scenes", "nodes", false),
        ("animations", "channels", true),
        ("animations", "samplers", true),
    ] {
        for (i, object) in items(json, key).iter().enumerate() {
            match object.get(inner) {
                None if required => problem(format!("/{key}/{i}"), format!("{inner} is missing; it is required")),
                Some(list) if list.as_array().is_some_and(Vec::is_empty) => {
                    problem(format!("/{key}/{i}/{inner}"), format!("{inner} is an empty array (leave it out instead)"));
                }
                _ => {}
            }
        }
    }
    let count = |a: Option<&Value>| -> Option<u64> { facts.get(a?.as_u64()? as usize)?.count };
    for (m, mesh) in items(json, "meshes").iter().enumerate() {
        for (p, prim) in items(mesh, "primitives").iter().enumerate() {
            check_primitive(prim, &format!("/meshes/{m}/primitives/{p}"), &count, problem);
        }
    }
    for (a, animation) in items(json, "animations").iter().enumerate() {
        check_animation(json, facts, animation, &format!("/animations/{a}"), &count, problem);
    }
    for (c, camera) in items(json, "cameras").iter().enumerate() {
        check_camera(camera, &format!("/cameras/{c}"), problem);
    }
    for (i, material) in items(json, "materials").iter().enumerate() {
        check_material(material, &format!("/materials/{i}"), problem);
    }
}

/// Each key of an `extensions` object under `value` (at `pointer`) that `used` does not
/// name. `extras` may hold anything, and an extension's own content is its own
/// business, so neither is looked into.
fn undeclared_extensions(value: &Value, pointer: &mut String, used: &[&str], problem: &mut impl FnMut(String, String)) {
    let len = pointer.len();
    match value {
        Value::Object(object) => {
            for (key, inner) in object {
                if key == "extras" {
                    continue;
                }
                if key == "extensions" {
                    let Some(extensions) = inner.as_object() else {
                        problem(
                            format!("{pointer}/extensions"),
                            format!("extensions must be an object, not {}", kind_of(inner)),
                        );
                        continue;
                    };
                    for (name, extension) in extensions {
                        if !extension.is_object() {
                            problem(
                                format!("{pointer}/extensions/{name}"),
                                format!("an extension's value is an object, not {}", kind_of(extension)),
                            );
                        }
                        if !used.contains(&name.as_str()) {
                            problem(
                                format!("{pointer}/extensions/{name}"),
                                format!("{name} is not listed in extensionsUsed"),
                            );
                        }
                    }
                    continue;
                }
                pointer.push('/');
                match key.contains(['~', '/']) {
                    true => pointer.push_str(&key.replace('~', "~0").replace('/', "~1")),
                    false => pointer.push_str(key),
                }
                undeclared_extensions(inner, pointer, used, problem);
                pointer.truncate(len);
            }
        }
        Value::Array(array) => {
            for (i, inner) in array.iter().enumerate() {
                if inner.is_object() || inner.is_array() {
                    use std::fmt::Write as _;
                    let _ = write!(pointer, "/{i}");
                    undeclared_extensions(inner, pointer, used, problem);
                    pointer.truncate(len);
                }
            }
        }
        _ => {}
    }
}

/// The semantic of an attribute name and its set number: `TEXCOORD_1` → (`TEXCOORD`,
/// 1), `POSITION` → (`POSITION`, None); `None` for a name glTF does not define.
fn semantic(name: &str) -> Option<(&str, Option<u32>)> {
    if matches!(name, "POSITION" | "NORMAL" | "TANGENT") {
        return Some((name, None));
    }
    let (kind, set) = name.split_once('_')?;
    let digits = !set.is_empty() && set.bytes().all(|b| b.is_ascii_digit()) && (set == "0" || !set.starts_with('0'));
    let set: u32 = set.parse().ok().filter(|_| digits)?;
    matches!(kind, "TEXCOORD" | "COLOR" | "JOINTS" | "WEIGHTS").then_some((kind, Some(set)))
}

fn check_primitive(
    prim: &Value,
    pp: &str,
    count: &impl Fn(Option<&Value>) -> Option<u64>,
    problem: &mut impl FnMut(String, String),
) {
    let Some(attributes) = prim.get("attributes").and_then(Value::as_object) else { return };
    let mut sets: std::collections::BTreeMap<&str, Vec<u32>> = Default::default();
    let mut vertices: Option<(&str, u64)> = None;
    for (name, accessor) in attributes {
        let place = || format!("{pp}/attributes/{name}");
        if name.starts_with('_') {
            // An application's own attribute: any name, but still one count.
        } else if let Some((kind, set)) = semantic(name) {
            if let Some(set) = set {
                sets.entry(kind).or_default().push(set);
            }
        } else {
            problem(place(), format!("{name} is not an attribute glTF defines (an application's own starts with _)"));
            continue;
        }
        let Some(n) = count(Some(accessor)) else { continue };
        match vertices {
            None => vertices = Some((name, n)),
            Some((first, v)) if v != n => problem(
                place(),
                format!("{n} elements, but {first} has {v}: every attribute of a primitive has one count"),
            ),
            Some(_) => {}
        }
    }
    for (kind, numbers) in &mut sets {
        numbers.sort_unstable();
        if let Some(gap) = (0u32..).zip(numbers.iter()).find(|(expected, n)| expected != *n).map(|(e, _)| e) {
            problem(
                format!("{pp}/attributes"),
                format!("{kind}_{gap} is missing: {kind} sets are numbered from 0 without gaps"),
            );
        }
    }
    let joints = sets.get("JOINTS").map_or(0, Vec::len);
    let weights = sets.get("WEIGHTS").map_or(0, Vec::len);
    if joints != weights {
        problem(format!("{pp}/attributes"), format!("{joints} JOINTS sets but {weights} WEIGHTS sets"));
    }
    if prim.get("targets").and_then(Value::as_array).is_some_and(Vec::is_empty) {
        problem(format!("{pp}/targets"), "targets is an empty array (leave it out instead)".into());
    }
    for (t, target) in items(prim, "targets").iter().enumerate() {
        for (name, accessor) in target.as_object().into_iter().flatten() {
            let place = || format!("{pp}/targets/{t}/{name}");
            let known =
                name.starts_with('_') || semantic(name).is_some_and(|(kind, _)| !matches!(kind, "JOINTS" | "WEIGHTS"));
            if !known {
                problem(place(), format!("{name} is not an attribute a morph target may move"));
            } else if !attributes.contains_key(name) {
                problem(place(), format!("the primitive has no {name} for this target to move"));
            } else if let (Some(n), Some(base)) = (count(Some(accessor)), count(attributes.get(name))) {
                if n != base {
                    problem(place(), format!("{n} elements, but the primitive's {name} has {base}"));
                }
            }
        }
    }
}

fn check_animation(
    json: &Value,
    facts: &[AccessorFacts],
    animation: &Value,
    ap: &str,
    count: &impl Fn(Option<&Value>) -> Option<u64>,
    problem: &mut impl FnMut(String, String),
) {
    let samplers = items(animation, "samplers");
    for (s, sampler) in samplers.iter().enumerate() {
        let sp = format!("{ap}/samplers/{s}");
        let Some(input) = sampler.get("input").and_then(Value::as_u64).and_then(|i| facts.get(i as usize)) else {
            continue;
        };
        if !input.bounded {
            problem(format!("{sp}/input"), "the input times need min and max".into());
        }
        let cubic = sampler.get("interpolation").and_then(Value::as_str) == Some("CUBICSPLINE");
        if cubic && input.count.is_some_and(|n| n < 2) {
            problem(format!("{sp}/input"), "a cubic spline needs two keys at least".into());
        }
    }
    let nodes = items(json, "nodes");
    let meshes = items(json, "meshes");
    let mesh_of = |node: &Value| meshes.get(node.get("mesh")?.as_u64()? as usize);
    let mut animated: Vec<(u64, &str, usize)> = Vec::new();
    for (c, channel) in items(animation, "channels").iter().enumerate() {
        let cp = format!("{ap}/channels/{c}");
        let (Some(node), Some(path)) = (
            channel.pointer("/target/node").and_then(Value::as_u64),
            channel.pointer("/target/path").and_then(Value::as_str),
        ) else {
            continue;
        };
        if let Some(&(_, _, first)) = animated.iter().find(|(n, p, _)| *n == node && *p == path) {
            problem(format!("{cp}/target"), format!("channel {first} animates the {path} of node {node} already"));
        } else {
            animated.push((node, path, c));
        }
        let Some(sampler) = channel.get("sampler").and_then(Value::as_u64).and_then(|s| samplers.get(s as usize))
        else {
            continue;
        };
        let targets = nodes.get(node as usize).and_then(mesh_of).map_or(0, target_count);
        let per_key = match path {
            "translation" | "rotation" | "scale" => 1,
            "weights" => match targets {
                t if t > 0 => t as u64,
                _ => {
                    problem(format!("{cp}/target"), format!("node {node}'s mesh has no morph targets to weigh"));
                    continue;
                }
            },
            _ => continue,
        };
        let cubic = sampler.get("interpolation").and_then(Value::as_str) == Some("CUBICSPLINE");
        let (Some(times), Some(keys)) = (count(sampler.get("input")), count(sampler.get("output"))) else { continue };
        let expected = times * per_key * if cubic { 3 } else { 1 };
        if keys != expected {
            problem(
                format!("{cp}/sampler"),
                format!("its output has {keys} elements, but {times} times of the {path} need {expected}"),
            );
        }
    }
}

/// A camera: `zfar` beyond `znear` and non-zero magnifications, then its projection
/// ([`check_camera_projection`]).
fn check_camera(camera: &Value, cp: &str, problem: &mut impl FnMut(String, String)) {
    let number = |v: &Value, key: &str| v.get(key).and_then(Value::as_f64);
    if let Some(perspective) = camera.get("perspective") {
        if let (Some(znear), Some(zfar)) = (number(perspective, "znear"), number(perspective, "zfar")) {
            if zfar <= znear {
                problem(format!("{cp}/perspective/zfar"), format!("zfar {zfar} is not beyond znear {znear}"));
            }
        }
    }
    if let Some(orthographic) = camera.get("orthographic") {
        for key in ["xmag", "ymag"] {
            if number(orthographic, key) == Some(0.0) {
                problem(format!("{cp}/orthographic/{key}"), format!("{key} must not be 0"));
            }
        }
        if let (Some(znear), Some(zfar)) = (number(orthographic, "znear"), number(orthographic, "zfar")) {
            if zfar <= znear {
                problem(format!("{cp}/orthographic/zfar"), format!("zfar {zfar} is not beyond znear {znear}"));
            }
        }
    }
    check_camera_projection(camera, cp, problem);
}

/// A camera's `type`, the one projection that type names, and that projection's
/// required numbers and their ranges.
fn check_camera_projection(camera: &Value, cp: &str, problem: &mut impl FnMut(String, String)) {
    if camera.get("perspective").is_some() && camera.get("orthographic").is_some() {
        problem(cp.to_owned(), "a camera has a perspective or an orthographic projection, not both".into());
    }
    let projection = match camera.get("type") {
        None => {
            problem(cp.to_owned(), "a camera needs a type (perspective or orthographic)".into());
            return;
        }
        Some(t) if t == "perspective" || t == "orthographic" => t.as_str().unwrap_or_default(),
        // Another type is only a warning to the validator, which then reads no projection.
        Some(t) if t.is_string() => return,
        Some(t) => {
            problem(format!("{cp}/type"), format!("type must be a string, not {t}"));
            return;
        }
    };
    let Some(numbers) = camera.get(projection) else {
        problem(cp.to_owned(), format!("a {projection} camera needs its {projection} object"));
        return;
    };
    let pp = format!("{cp}/{projection}");
    // (key, required, whether 0 is allowed)
    let rules: &[(&str, bool, bool)] = match projection {
        "perspective" => {
            &[("yfov", true, false), ("znear", true, false), ("zfar", false, false), ("aspectRatio", false, false)]
        }
        _ => &[("xmag", true, true), ("ymag", true, true), ("zfar", true, false), ("znear", true, true)],
    };
    for &(key, required, zero) in rules {
        match numbers.get(key) {
            None if required => problem(pp.clone(), format!("a {projection} projection needs {key}")),
            None => {}
            Some(value) => match value.as_f64() {
                None => problem(format!("{pp}/{key}"), format!("{key} must be a number, not {value}")),
                // xmag and ymag may be negative (a warning); only 0, another rule's, is not.
                Some(_) if matches!(key, "xmag" | "ymag") => {}
                Some(x) if x < 0.0 || (!zero && x == 0.0) => {
                    let bound = if zero { "at least 0" } else { "more than 0" };
                    problem(format!("{pp}/{key}"), format!("{key} {x} is not {bound}"));
                }
                Some(_) => {}
            },
        }
    }
}

/// How a material factor is bounded: its count of numbers and its range; `above` makes
/// the minimum exclusive, and `or` is one more value allowed outside the range.
struct Factor {
    pointer: &'static str,
    len: usize,
    lo: f64,
    hi: f64,
    above: bool,
    or: Option<f64>,
}

const fn factor(pointer: &'static str, len: usize, lo: f64, hi: f64) -> Factor {
    Factor { pointer, len, lo, hi, above: false, or: None }
}

/// A material's factors, and those of the material extensions the validator reads, with
/// the validator's ranges.
const FACTORS: &[Factor] = &[
    factor("/pbrMetallicRoughness/baseColorFactor", 4, 0.0, 1.0),
    factor("/pbrMetallicRoughness/metallicFactor", 1, 0.0, 1.0),
    factor("/pbrMetallicRoughness/roughnessFactor", 1, 0.0, 1.0),
    factor("/emissiveFactor", 3, 0.0, 1.0),
    factor("/occlusionTexture/strength", 1, 0.0, 1.0),
    factor("/alphaCutoff", 1, 0.0, f64::INFINITY),
    factor("/normalTexture/scale", 1, f64::NEG_INFINITY, f64::INFINITY),
    factor("/extensions/KHR_materials_anisotropy/anisotropyStrength", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_anisotropy/anisotropyRotation", 1, f64::NEG_INFINITY, f64::INFINITY),
    factor("/extensions/KHR_materials_clearcoat/clearcoatFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_clearcoat/clearcoatRoughnessFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_dispersion/dispersion", 1, 0.0, f64::INFINITY),
    factor("/extensions/KHR_materials_emissive_strength/emissiveStrength", 1, 0.0, f64::INFINITY),
    // 0 is glTF's way of saying "no refraction".
    Factor { or: Some(0.0), ..factor("/extensions/KHR_materials_ior/ior", 1, 1.0, f64::INFINITY) },
    factor("/extensions/KHR_materials_iridescence/iridescenceFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_iridescence/iridescenceIor", 1, 1.0, f64::INFINITY),
    factor("/extensions/KHR_materials_iridescence/iridescenceThicknessMinimum", 1, 0.0, f64::INFINITY),
    factor("/extensions/KHR_materials_iridescence/iridescenceThicknessMaximum", 1, 0.0, f64::INFINITY),
    factor("/extensions/KHR_materials_pbrSpecularGlossiness/diffuseFactor", 4, 0.0, 1.0),
    factor("/extensions/KHR_materials_pbrSpecularGlossiness/specularFactor", 3, 0.0, 1.0),
    factor("/extensions/KHR_materials_pbrSpecularGlossiness/glossinessFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_sheen/sheenColorFactor", 3, 0.0, 1.0),
    factor("/extensions/KHR_materials_sheen/sheenRoughnessFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_specular/specularFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_specular/specularColorFactor", 3, 0.0, f64::INFINITY),
    factor("/extensions/KHR_materials_transmission/transmissionFactor", 1, 0.0, 1.0),
    factor("/extensions/KHR_materials_volume/attenuationColor", 3, 0.0, 1.0),
    Factor { above: true, ..factor("/extensions/KHR_materials_volume/attenuationDistance", 1, 0.0, f64::INFINITY) },
    factor("/extensions/KHR_materials_volume/thicknessFactor", 1, 0.0, f64::INFINITY),
];

/// A material's factors ([`FACTORS`]): each a number (or that many numbers) within its
/// range.
fn check_material(material: &Value, mp: &str, problem: &mut impl FnMut(String, String)) {
    for &Factor { pointer, len, lo, hi, above, or } in FACTORS {
        let Some(value) = material.pointer(pointer) else { continue };
        let numbers: Option<Vec<f64>> = match (len, value.as_array()) {
            (1, _) => value.as_f64().map(|x| vec![x]),
            (_, Some(items)) if items.len() == len => items.iter().map(Value::as_f64).collect(),
            _ => None,
        };
        let shape = if len == 1 { "a number".to_owned() } else { format!("an array of {len} numbers") };
        let within = |x: f64| Some(x) == or || (if above { x > lo } else { x >= lo }) && x <= hi;
        match numbers {
            None => problem(format!("{mp}{pointer}"), format!("must be {shape}, not {value}")),
            Some(numbers) if !numbers.iter().all(|&x| within(x)) => {
                let range = match (above, hi.is_finite()) {
                    (_, true) => format!("within {lo}..{hi}"),
                    (true, false) => format!("more than {lo}"),
                    (false, false) => format!("at least {lo}"),
                };
                let or = or.map_or(String::new(), |v| format!(" (or {v})"));
                problem(format!("{mp}{pointer}"), format!("{value} is not {range}{or}"));
            }
            Some(_) => {}
        }
    }
}
