//! What an accessor's use requires of its format and layout, as the Khronos
//! glTF-Validator reports it: saving writes accessors and bufferViews it does not edit
//! as they are, so an output would inherit each of these errors.
//!
//! | rule | validator code |
//! |---|---|
//! | attribute formats by semantic (wider with `KHR_mesh_quantization`), morph target formats | `MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT` |
//! | an application's own attribute not of unsigned int components | `MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_UNSIGNED_INT` |
//! | indices: unsigned byte, short or int scalars | `MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT` |
//! | animation times float scalars, keys of their path's formats | `ANIMATION_SAMPLER_INPUT_ACCESSOR_INVALID_FORMAT`, `…_OUTPUT_ACCESSOR_INVALID_FORMAT` |
//! | inverse bind matrices: float MAT4, at least one per joint | `SKIN_IBM_INVALID_FORMAT`, `INVALID_IBM_ACCESSOR_COUNT` |
//! | vertex attributes 4-byte aligned | `MESH_PRIMITIVE_ACCESSOR_UNALIGNED` |
//! | a bufferView of several vertex accessors has a byteStride | `MESH_PRIMITIVE_ACCESSOR_WITHOUT_BYTESTRIDE` |
//! | no byteStride on views of indices, animation data, inverse bind matrices or sparse parts | `MESH_PRIMITIVE_INDICES_ACCESSOR_WITH_BYTESTRIDE`, `ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE`, `SKIN_IBM_ACCESSOR_WITH_BYTESTRIDE`, `BUFFER_VIEW_INVALID_BYTE_STRIDE` |
//! | a byteStride no longer than its view | `BUFFER_VIEW_TOO_BIG_BYTE_STRIDE` |
//! | one use per accessor, one kind of data per bufferView | `ACCESSOR_USAGE_OVERRIDE`, `BUFFER_VIEW_TARGET_OVERRIDE` |

use serde_json::Value;

use crate::gltf::gl;
use crate::gltf::validate::{items, AccessorFacts};

/// What an accessor is used as; a bufferView holds the data of one kind only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Use {
    VertexAttribute,
    Indices,
    AnimationInput,
    AnimationOutput,
    InverseBindMatrices,
}

impl Use {
    /// The kind of data a bufferView holds for this use.
    fn view_kind(self) -> &'static str {
        match self {
            Use::VertexAttribute => "vertex data",
            Use::Indices => "indices",
            Use::AnimationInput | Use::AnimationOutput => "other data",
            Use::InverseBindMatrices => "inverse bind matrices",
        }
    }

    fn name(self) -> &'static str {
        match self {
            Use::VertexAttribute => "a vertex attribute",
            Use::Indices => "indices",
            Use::AnimationInput => "animation times",
            Use::AnimationOutput => "animation keys",
            Use::InverseBindMatrices => "inverse bind matrices",
        }
    }
}

/// An accessor's type, component type and `normalized`, as formats are compared.
type Format<'a> = (&'a str, u64, bool);

const F: u64 = gl::FLOAT as u64;
const B: u64 = gl::BYTE as u64;
const UB: u64 = gl::UNSIGNED_BYTE as u64;
const S: u64 = gl::SHORT as u64;
const US: u64 = gl::UNSIGNED_SHORT as u64;
const UI: u64 = gl::UNSIGNED_INT as u64;

/// The normalized byte and short component types, unsigned first.
const NORMALIZED: [u64; 4] = [UB, US, B, S];

/// Whether `format` is one glTF allows for attribute `kind` (the semantic without its
/// set number) of a primitive (`target` false) or a morph target.
fn attribute_format_allowed(kind: &str, (ty, ct, normalized): Format, target: bool, quantized: bool) -> bool {
    let float = ct == F && !normalized;
    let normalized_in = |types: &[u64]| normalized && types.contains(&ct);
    let integer_in = |types: &[u64]| !normalized && types.contains(&ct);
    match (kind, target) {
        ("POSITION", false) => {
            ty == "VEC3" && (float || quantized && (integer_in(&NORMALIZED) || normalized_in(&NORMALIZED)))
        }
        ("POSITION", true) => ty == "VEC3" && (float || quantized && (integer_in(&[B, S]) || normalized_in(&[B, S]))),
        ("NORMAL", _) => ty == "VEC3" && (float || quantized && normalized_in(&[B, S])),
        ("TANGENT", false) => ty == "VEC4" && (float || quantized && normalized_in(&[B, S])),
        ("TANGENT", true) => ty == "VEC3" && (float || quantized && normalized_in(&[B, S])),
        ("TEXCOORD", false) => {
            ty == "VEC2"
                && (float
                    || normalized_in(&[UB, US])
                    || quantized && (integer_in(&NORMALIZED) || normalized_in(&[B, S])))
        }
        ("TEXCOORD", true) => ty == "VEC2" && (float || normalized_in(&NORMALIZED) || quantized && integer_in(&[B, S])),
        ("COLOR", false) => (ty == "VEC3" || ty == "VEC4") && (float || normalized_in(&[UB, US])),
        ("COLOR", true) => (ty == "VEC3" || ty == "VEC4") && (float || normalized_in(&NORMALIZED)),
        ("JOINTS", _) => ty == "VEC4" && integer_in(&[UB, US]),
        ("WEIGHTS", _) => ty == "VEC4" && (float || normalized_in(&[UB, US])),
        _ => true,
    }
}

/// Whether `format` is one glTF allows for the keys of an animation of `path`.
fn key_format_allowed(path: &str, (ty, ct, normalized): Format) -> bool {
    let float = ct == F && !normalized;
    let normalized_any = normalized && NORMALIZED.contains(&ct);
    match path {
        "translation" | "scale" => ty == "VEC3" && float,
        "rotation" => ty == "VEC4" && (float || normalized_any),
        "weights" => ty == "SCALAR" && (float || normalized_any),
        _ => true,
    }
}

/// Reports each broken rule (the table above) to `problem` (place, message), in
/// document order: meshes, animations, skins, then the sparse parts and bufferViews.
pub(super) fn check(json: &Value, facts: &[AccessorFacts], problem: &mut impl FnMut(String, String)) {
    let accessors = facts;
    let views = items(json, "bufferViews");
    let quantized = items(json, "extensionsUsed").iter().any(|e| e == "KHR_mesh_quantization");
    let mut uses: Vec<Option<Use>> = vec![None; accessors.len()];
    let mut view_uses: Vec<Option<Use>> = vec![None; views.len()];
    // The vertex accessors of each bufferView without a byteStride, to find two.
    let mut unstrided: Vec<Option<usize>> = vec![None; views.len()];
    let view_of = |acc: &AccessorFacts| acc.view.map(|v| v as usize).filter(|&v| v < views.len());
    let strided: Vec<bool> = views.iter().map(|v| v.get("byteStride").is_some()).collect();
    let mut use_accessor = |index: Option<&Value>,
                            place: &dyn Fn() -> String,
                            how: Use,
                            problem: &mut dyn FnMut(String, String)|
     -> Option<(usize, &AccessorFacts)> {
        let a = index?.as_u64()? as usize;
        let acc = accessors.get(a)?;
        match uses[a] {
            Some(first) if first != how => problem(
                place(),
                format!(
                    "accessor {a} is used as {} here, but as {} before; an accessor has one use",
                    how.name(),
                    first.name()
                ),
            ),
            _ => uses[a] = Some(how),
        }
        if let Some(v) = view_of(acc) {
            match view_uses[v] {
                Some(first) if first.view_kind() != how.view_kind() => problem(
                    place(),
                    format!(
                        "accessor {a} reads {} from bufferView {v}, which holds {} for another accessor",
                        how.view_kind(),
                        first.view_kind()
                    ),
                ),
                _ => view_uses[v] = Some(how),
            }
        }
        Some((a, acc))
    };
    for (m, mesh) in items(json, "meshes").iter().enumerate() {
        for (p, prim) in items(mesh, "primitives").iter().enumerate() {
            let pp = format!("/meshes/{m}/primitives/{p}");
            let sets = std::iter::once(("attributes".to_owned(), prim.get("attributes"), false)).chain(
                items(prim, "targets").iter().enumerate().map(|(t, tg)| (format!("targets/{t}"), Some(tg), true)),
            );
            for (where_, attributes, target) in sets {
                for (name, index) in attributes.and_then(Value::as_object).into_iter().flatten() {
                    let place = || format!("{pp}/{where_}/{name}");
                    let Some((a, acc)) = use_accessor(Some(index), &place, Use::VertexAttribute, problem) else {
                        continue;
                    };
                    let Some((ty, ct, normalized)) = acc.format() else { continue };
                    let kind = name.split('_').next().unwrap_or(name);
                    if name.starts_with('_') {
                        if ct == UI {
                            problem(place(), format!("accessor {a}: attributes cannot have unsigned int components"));
                        }
                    } else if !attribute_format_allowed(kind, (ty, ct, normalized), target, quantized) {
                        problem(
                            place(),
                            format!(
                                "accessor {a}'s format ({}) is not one glTF allows for {name}{}",
                                shown((ty, ct, normalized)),
                                if target { " in a morph target" } else { "" }
                            ),
                        );
                    }
                    let offset = acc.byte_offset;
                    let Some(v) = view_of(acc) else { continue };
                    let strided = strided[v];
                    if offset % 4 != 0 || (!strided && !element_size(ty, ct).is_multiple_of(4)) {
                        problem(place(), format!("accessor {a} is not aligned to 4 bytes, as vertex data must be"));
                    }
                    if !strided {
                        match unstrided[v] {
                            Some(other) if other != a => problem(place(),
                                format!("accessors {other} and {a} share bufferView {v}, which has no byteStride to interleave them"),
                            ),
                            _ => unstrided[v] = Some(a),
                        }
                    }
                }
            }
            let place = || format!("{pp}/indices");
            if let Some((a, acc)) = use_accessor(prim.get("indices"), &place, Use::Indices, problem) {
                if let Some((ty, ct, normalized)) = acc.format() {
                    if ty != "SCALAR" || normalized || ![UB, US, UI].contains(&ct) {
                        problem(
                            place(),
                            format!(
                                "accessor {a}'s format ({}) is not unsigned byte, short or int scalars",
                                shown((ty, ct, normalized))
                            ),
                        );
                    }
                }
                if view_of(acc).is_some_and(|v| strided[v]) {
                    problem(place(), format!("accessor {a}'s bufferView has a byteStride, which indices must not"));
                }
            }
        }
    }
    for (n, animation) in items(json, "animations").iter().enumerate() {
        let samplers = items(animation, "samplers");
        for (s, sampler) in samplers.iter().enumerate() {
            for (key, how) in [("input", Use::AnimationInput), ("output", Use::AnimationOutput)] {
                let place = || format!("/animations/{n}/samplers/{s}/{key}");
                let Some((a, acc)) = use_accessor(sampler.get(key), &place, how, problem) else { continue };
                if how == Use::AnimationInput {
                    if let Some((ty, ct, normalized)) = acc.format() {
                        if ty != "SCALAR" || ct != F || normalized {
                            problem(
                                place(),
                                format!("accessor {a}'s format ({}) is not float scalars", shown((ty, ct, normalized))),
                            );
                        }
                    }
                }
                if view_of(acc).is_some_and(|v| strided[v]) {
                    problem(
                        place(),
                        format!("accessor {a}'s bufferView has a byteStride, which animation data must not"),
                    );
                }
            }
        }
        for (c, channel) in items(animation, "channels").iter().enumerate() {
            let Some(path) = channel.pointer("/target/path").and_then(Value::as_str) else { continue };
            let output = channel
                .get("sampler")
                .and_then(Value::as_u64)
                .and_then(|s| samplers.get(s as usize))
                .and_then(|s| s.get("output"))
                .and_then(Value::as_u64)
                .and_then(|a| accessors.get(a as usize).map(|acc| (a, acc)));
            let Some((a, acc)) = output else { continue };
            if let Some((ty, ct, normalized)) = acc.format() {
                if !key_format_allowed(path, (ty, ct, normalized)) {
                    problem(
                        format!("/animations/{n}/channels/{c}/sampler"),
                        format!(
                            "accessor {a}'s format ({}) is not one glTF allows for keys of {path}",
                            shown((ty, ct, normalized))
                        ),
                    );
                }
            }
        }
    }
    for (s, skin) in items(json, "skins").iter().enumerate() {
        let place = || format!("/skins/{s}/inverseBindMatrices");
        let Some((a, acc)) = use_accessor(skin.get("inverseBindMatrices"), &place, Use::InverseBindMatrices, problem)
        else {
            continue;
        };
        if let Some((ty, ct, normalized)) = acc.format() {
            if ty != "MAT4" || ct != F || normalized {
                problem(place(), format!("accessor {a}'s format ({}) is not float MAT4", shown((ty, ct, normalized))));
            }
        }
        let joints = items(skin, "joints").len() as u64;
        if acc.count.is_some_and(|n| n < joints) {
            problem(place(), format!("accessor {a} holds fewer matrices than the skin's {joints} joints"));
        }
        if view_of(acc).is_some_and(|v| strided[v]) {
            problem(
                place(),
                format!("accessor {a}'s bufferView has a byteStride, which inverse bind matrices must not"),
            );
        }
    }
    let sparse = items(json, "accessors").iter().enumerate().filter(|&(a, _)| facts.get(a).is_some_and(|f| f.sparse));
    for (a, acc) in sparse {
        for part in ["indices", "values"] {
            let view = acc.pointer(&format!("/sparse/{part}/bufferView")).and_then(Value::as_u64).map(|v| v as usize);
            if view.and_then(|v| views.get(v)).is_some_and(|v| v.get("byteStride").is_some()) {
                problem(
                    format!("/accessors/{a}/sparse/{part}/bufferView"),
                    "the bufferView of sparse data has a byteStride".into(),
                );
            }
        }
    }
    for (v, view) in views.iter().enumerate() {
        let Some(stride) = view.get("byteStride").and_then(Value::as_u64) else { continue };
        if view.get("byteLength").and_then(Value::as_u64).is_some_and(|len| stride > len) {
            problem(format!("/bufferViews/{v}/byteStride"), format!("byteStride {stride} is longer than the view"));
        }
        if view.get("target").and_then(Value::as_u64) == Some(u64::from(gl::ELEMENT_ARRAY_BUFFER)) {
            problem(format!("/bufferViews/{v}/byteStride"), "a bufferView of indices has no byteStride".into());
        }
    }
}

/// Bytes of one element of `ty` (a scalar or vector) with components of `ct`.
fn element_size(ty: &str, ct: u64) -> u64 {
    let components = match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        // Matrix columns are padded to 4 bytes.
        _ => return 4,
    };
    let size = match ct {
        B | UB => 1,
        S | US => 2,
        _ => 4,
    };
    components * size
}

fn shown((ty, ct, normalized): Format) -> String {
    let component = match ct {
        B => "byte",
        UB => "unsigned byte",
        S => "short",
        US => "unsigned short",
        UI => "unsigned int",
        F => "float",
        _ => "unknown",
    };
    format!("{ty} of {}{component}", if normalized { "normalized " } else { "" })
}
