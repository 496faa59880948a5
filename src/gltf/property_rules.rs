//! The types, required properties and ranges of the objects morphmix writes through
//! without reading them otherwise, as glTF's schema gives them and the Khronos
//! glTF-Validator reports them as errors: the asset's strings, materials' flags and
//! texture slots, samplers' filters and wraps, images' strings, and the few
//! properties of read objects that reading does not look at (an accessor's `normalized`
//! where it is not decoded, animation paths and interpolations). Objects that decoding
//! reads have their own, more precise checks elsewhere.
//!
//! | rule | validator code |
//! |---|---|
//! | each property listed here of its type | `TYPE_MISMATCH`, `INVALID_INDEX` |
//! | a texture slot's `index`; an animation channel target's `path` | `UNDEFINED_PROPERTY` |
//!
//! Cameras, which nothing else reads either, have all their rules in one place,
//! `document_rules`.

use serde_json::Value;

use crate::gltf::link_rules;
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
        for (pointer, slot) in link_rules::texture_slots(material) {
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
