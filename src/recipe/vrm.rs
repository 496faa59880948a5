//! The per-target `vrm:` option: whether and how a new target is registered as a VRM
//! expression (docs/recipe.md, "VRM").
//!
//! Written `vrm: false` (not registered), `vrm: true` (the default: a custom expression
//! named after the target) or a map of the expression's `name`, `preset`, `isBinary` and
//! `overrideBlink`/`overrideLookAt`/`overrideMouth`. The VRM fields keep VRM's own
//! spelling, so that what a recipe writes is what lands in the file. That a preset is
//! one of VRM's is checked by [`Recipe::validate`](super::Recipe::validate); whether its
//! slot is free is for the asset to say, when the target is registered.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use super::located::Located;

/// A VRM 1.0 override (`overrideBlink`, `overrideLookAt`, `overrideMouth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum VrmOverride {
    /// Leave the procedural expressions (blink, look, mouth) as they are.
    None,
    /// Set them to 0 while this expression is on.
    Block,
    /// Attenuate them by this expression's value.
    Blend,
}

/// The expression fields of a registration; every one optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VrmOptions {
    /// The expression's name (default: the target's name): the VRM 0.x group's `name`,
    /// or the VRM 1.0 `custom` key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<Located<String>>,
    /// Register it as this preset, in either version's names (`happy` or `joy`, `aa` or
    /// `a`, …), translated as three-vrm does. VRM 1.0 takes only a free preset slot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "preset_schema")]
    pub preset: Option<Located<String>>,
    /// `isBinary`: apps round the expression's value to 0 or 1 (default false).
    #[serde(rename = "isBinary", default, skip_serializing_if = "Option::is_none")]
    pub is_binary: Option<bool>,
    /// `overrideBlink` (VRM 1.0 only).
    #[serde(rename = "overrideBlink", default, skip_serializing_if = "Option::is_none")]
    pub override_blink: Option<VrmOverride>,
    /// `overrideLookAt` (VRM 1.0 only).
    #[serde(rename = "overrideLookAt", default, skip_serializing_if = "Option::is_none")]
    pub override_look_at: Option<VrmOverride>,
    /// `overrideMouth` (VRM 1.0 only).
    #[serde(rename = "overrideMouth", default, skip_serializing_if = "Option::is_none")]
    pub override_mouth: Option<VrmOverride>,
}

/// The preset names of either VRM version, for editors.
fn preset_schema(_: &mut SchemaGenerator) -> Schema {
    json_schema!({ "type": "string", "enum": crate::vrm::preset_names() })
}

/// Whether and how a new target is registered as a VRM expression.
#[derive(Debug, Clone, PartialEq)]
pub enum VrmTarget {
    /// `vrm: false`: the target is not registered.
    Off,
    /// `vrm: true` (empty options) or a map of options.
    On(VrmOptions),
}

impl Default for VrmTarget {
    fn default() -> Self {
        VrmTarget::On(VrmOptions::default())
    }
}

impl VrmTarget {
    /// The options, unless the target opts out.
    pub fn options(&self) -> Option<&VrmOptions> {
        match self {
            VrmTarget::Off => None,
            VrmTarget::On(options) => Some(options),
        }
    }
}

impl<'de> Deserialize<'de> for VrmTarget {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct VrmVisitor;

        impl<'de> Visitor<'de> for VrmVisitor {
            type Value = VrmTarget;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("`false`, `true`, or a map such as {name: smirk, preset: happy}")
            }

            fn visit_bool<E: de::Error>(self, on: bool) -> Result<VrmTarget, E> {
                Ok(if on { VrmTarget::default() } else { VrmTarget::Off })
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<VrmTarget, A::Error> {
                VrmOptions::deserialize(de::value::MapAccessDeserializer::new(map)).map(VrmTarget::On)
            }
        }

        deserializer.deserialize_any(VrmVisitor)
    }
}

impl Serialize for VrmTarget {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            VrmTarget::Off => serializer.serialize_bool(false),
            VrmTarget::On(options) if *options == VrmOptions::default() => serializer.serialize_bool(true),
            VrmTarget::On(options) => options.serialize(serializer),
        }
    }
}

impl JsonSchema for VrmTarget {
    fn schema_name() -> Cow<'static, str> {
        "VrmTarget".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let options = generator.subschema_for::<VrmOptions>();
        json_schema!({
            "description": "How the new target is registered as a VRM expression, on VRM \
                            assets: `false` leaves it out, `true` (the default) registers a \
                            custom expression named after the target, a map sets the \
                            expression's name, preset and flags.",
            "anyOf": [ { "type": "boolean" }, options ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn yaml(text: &str) -> Result<VrmTarget, String> {
        serde_saphyr::from_str::<VrmTarget>(text).map_err(|e| e.to_string())
    }

    #[test]
    fn every_form_reads_and_writes_back() {
        let full = VrmOptions {
            name: Some(Located::new("smirk".into())),
            preset: Some(Located::new("happy".into())),
            is_binary: Some(true),
            override_blink: Some(VrmOverride::Block),
            override_look_at: Some(VrmOverride::None),
            override_mouth: Some(VrmOverride::Blend),
        };
        for (text, expected) in [
            ("false", VrmTarget::Off),
            ("true", VrmTarget::default()),
            ("{}", VrmTarget::default()),
            (
                "{name: smirk, preset: happy, isBinary: true, overrideBlink: block, overrideLookAt: none, \
                 overrideMouth: blend}",
                VrmTarget::On(full),
            ),
        ] {
            let read = yaml(text).unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(read, expected, "{text}");
            let json = serde_json::to_string(&read).unwrap();
            assert_eq!(serde_json::from_str::<VrmTarget>(&json).unwrap(), expected, "{json}");
        }
        assert_eq!(serde_json::to_string(&VrmTarget::default()).unwrap(), "true");
    }

    #[test]
    fn wrong_forms_say_what_is_expected() {
        for (text, needle) in [
            ("{nmae: x}", "unknown field `nmae`"),
            ("{is_binary: true}", "unknown field `is_binary`"),
            ("{overrideBlink: yes}", "unknown variant `yes`"),
            ("smirk", "expected `false`, `true`, or a map"),
            ("[x]", "expected `false`, `true`, or a map"),
        ] {
            let err = yaml(text).expect_err(text);
            assert!(err.contains(needle), "{text}: {err}");
        }
    }
}
