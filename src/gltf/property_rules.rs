//! The types, required properties and ranges of the objects morphmix writes through
//! without reading them otherwise, as glTF's schema gives them and the Khronos
//! glTF-Validator reports them as errors: the asset's strings, materials' flags and
//! texture slots, samplers' filters and wraps, images' strings, cameras, and the few
//! properties of read objects that reading does not look at (an accessor's `normalized`
//! where it is not decoded, animation paths and interpolations). Objects that decoding
//! reads have their own, more precise checks elsewhere.
//!
//! | rule | validator code |
//! |---|---|
//! | each property listed here of its type | `TYPE_MISMATCH`, `INVALID_INDEX` |
//! | a texture slot's `index`; an animation channel target's `path`; a camera's `type` and the projection it names, with its required numbers | `UNDEFINED_PROPERTY` |
//! | a camera with both projections | `ONE_OF_MISMATCH` |
//! | a camera's `yfov`, `znear` and `zfar` (`aspectRatio`) more than 0; an orthographic `znear` at least 0 | `VALUE_NOT_IN_RANGE` |

use serde_json::Value;

use crate::gltf::validate::items;

/// The JSON type a property must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A non-negative integer that names an object.
    Index,
    /// A non-negative integer.
    Uint,
    Bool,
    String,
    Object,
}

impl Kind {
    fn holds(self, value: &Value) -> bool {
        match self {
            Kind::Index | Kind::Uint => value.as_u64().is_some(),
            Kind::Bool => value.is_boolean(),
            Kind::String => value.is_string(),
            Kind::Object => value.is_object(),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Kind::Index => "an index (a non-negative integer)",
            Kind::Uint => "a non-negative integer",
            Kind::Bool => "true or false",
            Kind::String => "a string",
            Kind::Object => "an object",
        }
    }
}

/// Each `(property, kind)` of `object` (at `place`) that is present with another type.
fn check_kinds(object: &Value, place: &str, kinds: &[(&str, Kind)], problem: &mut impl FnMut(String, String)) {
    for &(key, kind) in kinds {
        if let Some(value) = object.get(key).filter(|v| !kind.holds(v)) {
            problem(format!("{place}/{key}"), format!("{key} must be {}, not {value}", kind.name()));
        }
    }
}

/// The texture slots of a material, core and of the extensions the validator reads.
fn texture_slots(material: &Value) -> Vec<(String, &Value)> {
    let mut slots = Vec::new();
    for pointer in [
        "/pbrMetallicRoughness/baseColorTexture",
        "/pbrMetallicRoughness/metallicRoughnessTexture",
        "/normalTexture",
        "/occlusionTexture",
        "/emissiveTexture",
    ] {
        if let Some(slot) = material.pointer(pointer) {
            slots.push((pointer.to_owned(), slot));
        }
    }
    for (extension, keys) in super::link_rules::EXTENSION_TEXTURES {
        for key in *keys {
            let pointer = format!("/extensions/{extension}/{key}");
            if let Some(slot) = material.pointer(&pointer) {
                slots.push((pointer, slot));
            }
        }
    }
    slots
}

/// Reports each broken rule of the table above to `problem` (place, message), in
/// document order.
pub(super) fn check(json: &Value, problem: &mut impl FnMut(String, String)) {
    if let Some(asset) = json.get("asset") {
        let strings = [("copyright", Kind::String), ("generator", Kind::String), ("minVersion", Kind::String)];
        check_kinds(asset, "/asset", &strings, problem);
    }
    for (m, material) in items(json, "materials").iter().enumerate() {
        let mp = format!("/materials/{m}");
        let kinds = [
            ("pbrMetallicRoughness", Kind::Object),
            ("normalTexture", Kind::Object),
            ("occlusionTexture", Kind::Object),
            ("emissiveTexture", Kind::Object),
            ("alphaMode", Kind::String),
            ("doubleSided", Kind::Bool),
        ];
        check_kinds(material, &mp, &kinds, problem);
        for (pointer, slot) in texture_slots(material) {
            let place = format!("{mp}{pointer}");
            match slot.is_object() {
                false => problem(place, format!("a texture slot must be an object, not {slot}")),
                true if slot.get("index").is_none() => {
                    problem(place, "a texture slot needs the index of its texture".into());
                }
                true => check_kinds(slot, &place, &[("index", Kind::Index), ("texCoord", Kind::Uint)], problem),
            }
        }
    }
    let filters = [("magFilter", Kind::Uint), ("minFilter", Kind::Uint), ("wrapS", Kind::Uint), ("wrapT", Kind::Uint)];
    for (s, sampler) in items(json, "samplers").iter().enumerate() {
        check_kinds(sampler, &format!("/samplers/{s}"), &filters, problem);
    }
    for (i, image) in items(json, "images").iter().enumerate() {
        check_kinds(image, &format!("/images/{i}"), &[("uri", Kind::String), ("mimeType", Kind::String)], problem);
    }
    for (c, camera) in items(json, "cameras").iter().enumerate() {
        check_camera(camera, &format!("/cameras/{c}"), problem);
    }
    for (a, accessor) in items(json, "accessors").iter().enumerate() {
        check_kinds(accessor, &format!("/accessors/{a}"), &[("normalized", Kind::Bool)], problem);
    }
    for (a, animation) in items(json, "animations").iter().enumerate() {
        for (c, channel) in items(animation, "channels").iter().enumerate() {
            let Some(target) = channel.get("target") else { continue };
            let tp = format!("/animations/{a}/channels/{c}/target");
            match target.get("path") {
                None => problem(tp, "a channel's target needs a path".into()),
                Some(_) => check_kinds(target, &tp, &[("path", Kind::String)], problem),
            }
        }
        for (s, sampler) in items(animation, "samplers").iter().enumerate() {
            let place = format!("/animations/{a}/samplers/{s}");
            check_kinds(sampler, &place, &[("interpolation", Kind::String)], problem);
        }
    }
}

/// A camera: its `type`, the one projection that type names, and that projection's
/// numbers.
fn check_camera(camera: &Value, cp: &str, problem: &mut impl FnMut(String, String)) {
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
