//! The recipe document: its top-level shape, target entries, region uses and masks.
//!
//! These are plain data, the way docs/recipe.md writes them, with `#[serde(deny_unknown_fields)]`
//! everywhere so that typos are errors and doc comments that become the JSON Schema's
//! descriptions. Defaults are resolved by the accessors here ([`Recipe::falloff_for`],
//! [`Recipe::strength_for`], …), not filled in while reading, so a recipe serializes
//! back as it was written. [`Recipe::validate`] (in `validate.rs`) is what makes the
//! cross-references trustworthy; [`parse_recipe`](super::parse_recipe) always runs it.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use super::expr::Expression;
use super::located::Located;
use super::meshes::MeshChoice;
use super::selector::{Selector, SelectorVisitor};
use super::settings::{self, Blend, Falloff, FalloffOverride, Overlap};
use super::vrm::VrmTarget;

/// The recipe format version this build reads.
pub const SUPPORTED_VERSION: u32 = 1;

/// A morphmix recipe: which new morph targets to composite from a mesh's existing ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, expecting = "a recipe: a map with `version`, `regions`, `targets`…")]
#[schemars(title = "morphmix recipe")]
pub struct Recipe {
    /// The URL or path of this schema, for editors (JSON recipes; YAML ones use a
    /// `# yaml-language-server: $schema=…` comment). Ignored.
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// The recipe format version: 1.
    #[schemars(extend("const" = 1))]
    pub version: Located<u32>,
    /// The mesh to add the targets to, by name or index, or a list of meshes (a
    /// region that selects nothing on one of them is a note there, an error only when it
    /// selects nothing on all). Default: every mesh that has the targets the recipe names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<Located<MeshChoice>>,
    /// How the target names in expressions match the asset's: `normalized` (the
    /// default: the exact name, else the one name that is equal once case, separators,
    /// side markers and exporter prefixes are normalised) or `exact`.
    #[serde(default, skip_serializing_if = "NameMatching::is_default")]
    pub names: NameMatching,
    /// Settings for every target and region, each overridable where it is used.
    #[serde(default, skip_serializing_if = "Defaults::is_default")]
    pub defaults: Defaults,
    /// Named regions of the mesh, in the order written, for targets to use by name.
    #[serde(default, skip_serializing_if = "RegionDefs::is_empty")]
    pub regions: RegionDefs,
    /// The new morph targets, in the order they are appended.
    pub targets: Located<Vec<TargetEntry>>,
    // docs/method.md §7.
    /// Region weights to export for engines (for masked blending), per recipe target.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub masks: Vec<Mask>,
}

/// How recipe target names match the asset's target names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum NameMatching {
    /// The exact name wins; else the one target whose normalised name is equal
    /// (`eyeBlinkLeft` finds `eyeBlink_L`, `EyeBlink.L`, `blendShape1.eyeBlinkLeft`).
    #[default]
    Normalized,
    /// Only the exact name.
    Exact,
}

impl NameMatching {
    /// Whether this is the default, `normalized`.
    pub fn is_default(&self) -> bool {
        *self == NameMatching::Normalized
    }

    /// Whether only exact names match.
    pub fn exact_only(self) -> bool {
        self == NameMatching::Exact
    }
}

fn one() -> Located<f64> {
    Located::new(1.0)
}

/// The recipe-wide settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Defaults {
    /// Falloff for every region use: a preset (`paper`, `smooth`) or settings; a use's
    /// own `falloff` overrides it field by field.
    #[serde(
        default,
        skip_serializing_if = "FalloffOverride::is_empty",
        deserialize_with = "settings::falloff_or_preset",
        serialize_with = "settings::serialize_falloff"
    )]
    #[schemars(schema_with = "settings::falloff_schema")]
    pub falloff: FalloffOverride,
    /// How overlapping regions of a target combine: `normalize` (default), `add`, `max`.
    #[serde(default)]
    pub overlap: Overlap,
    /// How every region use that sets none enters the new shape: `replace` (default;
    /// morph from the base toward the target) or `add` (layer the target's change from
    /// neutral on top of the base).
    #[serde(default)]
    pub blend: Blend,
    /// Strength of every region use that sets none (default 1; ≥ 0, above 1 exaggerates).
    #[serde(default = "one")]
    #[schemars(range(min = 0))]
    pub strength: Located<f64>,
}

impl Default for Defaults {
    fn default() -> Self {
        Defaults {
            falloff: FalloffOverride::default(),
            overlap: Overlap::default(),
            blend: Blend::default(),
            strength: one(),
        }
    }
}

impl Defaults {
    /// Whether every setting is the built-in default.
    pub fn is_default(&self) -> bool {
        *self == Defaults::default()
    }
}

/// One named region.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionDef {
    /// The region's name.
    pub name: Located<String>,
    /// What it selects.
    pub selector: Selector,
}

/// The `regions:` map, in the order written (names are unique once validated).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RegionDefs(pub Vec<RegionDef>);

impl RegionDefs {
    /// The region named `name`.
    pub fn get(&self, name: &str) -> Option<&RegionDef> {
        self.0.iter().find(|def| def.name.value == name)
    }

    /// The names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.0.iter().map(|def| def.name.as_str())
    }

    /// The definitions, in order.
    pub fn iter(&self) -> std::slice::Iter<'_, RegionDef> {
        self.0.iter()
    }

    /// The number of regions.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl<'de> Deserialize<'de> for RegionDefs {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct RegionDefsVisitor;

        impl<'de> Visitor<'de> for RegionDefsVisitor {
            type Value = RegionDefs;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from region names to selectors")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RegionDefs, A::Error> {
                // Duplicate names are left to validation, which knows both positions.
                let mut defs = Vec::new();
                while let Some(name) = map.next_key::<Located<String>>()? {
                    let selector = map.next_value::<Selector>()?;
                    defs.push(RegionDef { name, selector });
                }
                Ok(RegionDefs(defs))
            }
        }

        deserializer.deserialize_map(RegionDefsVisitor)
    }
}

impl Serialize for RegionDefs {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for def in &self.0 {
            map.serialize_entry(&def.name, &def.selector)?;
        }
        map.end()
    }
}

impl JsonSchema for RegionDefs {
    fn schema_name() -> Cow<'static, str> {
        "Regions".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let selector = generator.subschema_for::<Selector>();
        json_schema!({
            "description": "Named regions: region name → selector. A target uses one with \
                            `region: NAME`; a selector can include another with `region: NAME`.",
            "type": "object",
            "propertyNames": { "minLength": 1 },
            "additionalProperties": selector
        })
    }
}

/// One new morph target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TargetEntry {
    /// The new target's name (in `targetNames`); unique in the recipe. With `for_each`,
    /// it contains `{target}`.
    pub name: Located<String>,
    /// Makes the entry a template: one target per name listed, with `{target}` in
    /// `name`, `base` and the regions' `target` and `name` replaced by it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub for_each: Option<Located<Vec<Located<String>>>>,
    /// The expression it starts from (default `neutral`).
    #[serde(default)]
    pub base: Located<Expression>,
    /// The regions morphed toward other expressions; at least one.
    pub regions: Located<Vec<RegionUse>>,
    /// How overlapping regions combine (default: `defaults.overlap`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overlap: Option<Overlap>,
    /// How the target is registered as a VRM expression, on VRM assets (default: a
    /// custom expression named after the target; `false` leaves it out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vrm: Option<Located<VrmTarget>>,
}

impl TargetEntry {
    /// The region use whose [`label`](RegionUse::label) is `label`, with its index.
    pub fn region_use(&self, label: &str) -> Option<(usize, &RegionUse)> {
        self.regions.iter().enumerate().find(|(i, use_)| use_.label(*i) == label)
    }
}

/// One region of a target: where to morph toward which expression, how strongly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionUse {
    /// The region: a name from `regions`, or a selector written here.
    pub region: Located<RegionSource>,
    /// The expression this region morphs toward.
    pub target: Located<Expression>,
    /// How far toward it, ≥ 0 (default: `defaults.strength`, itself 1 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub strength: Option<Located<f64>>,
    /// `replace` (morph from the base toward the target) or `add` (layer the target's
    /// change from neutral on top of the base); default: `defaults.blend`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blend: Option<Blend>,
    /// Falloff settings that override `defaults.falloff` for this region: a preset
    /// (`paper`, `smooth`) or settings.
    #[serde(
        default,
        skip_serializing_if = "FalloffOverride::is_empty",
        deserialize_with = "settings::falloff_or_preset",
        serialize_with = "settings::serialize_falloff"
    )]
    #[schemars(schema_with = "settings::falloff_schema")]
    pub falloff: FalloffOverride,
    /// The name masks use for this region of this target. Default: the region's name,
    /// or `region<i>` (its 0-based place in the list) for a selector written inline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<Located<String>>,
}

impl RegionUse {
    /// The name masks use for this use, the `index`-th of its target.
    pub fn label(&self, index: usize) -> Cow<'_, str> {
        match (&self.name, &self.region.value) {
            (Some(name), _) => Cow::Borrowed(name.as_str()),
            (None, RegionSource::Named(name)) => Cow::Borrowed(name),
            (None, RegionSource::Inline(_)) => Cow::Owned(format!("region{index}")),
        }
    }
}

/// Where a region use's nodes come from.
#[derive(Debug, Clone, PartialEq)]
pub enum RegionSource {
    /// A region of the recipe's `regions`, by name.
    Named(String),
    /// A selector written in place.
    Inline(Box<Selector>),
}

impl<'de> Deserialize<'de> for RegionSource {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct RegionSourceVisitor;

        impl<'de> Visitor<'de> for RegionSourceVisitor {
            type Value = RegionSource;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a region name or a selector")
            }

            fn visit_str<E: de::Error>(self, name: &str) -> Result<RegionSource, E> {
                Ok(RegionSource::Named(name.to_owned()))
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RegionSource, A::Error> {
                SelectorVisitor.visit_map(map).map(|s| RegionSource::Inline(Box::new(s)))
            }
        }

        deserializer.deserialize_any(RegionSourceVisitor)
    }
}

impl Serialize for RegionSource {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            RegionSource::Named(name) => serializer.serialize_str(name),
            RegionSource::Inline(selector) => selector.serialize(serializer),
        }
    }
}

impl JsonSchema for RegionSource {
    fn schema_name() -> Cow<'static, str> {
        "RegionSource".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let selector = generator.subschema_for::<Selector>();
        json_schema!({
            "description": "A region: the name of one defined under `regions`, or a selector \
                            written in place.",
            "anyOf": [ { "type": "string", "minLength": 1 }, selector ]
        })
    }
}

// docs/method.md §7.
/// How a mask is stored as a vertex attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub enum MaskAttribute {
    /// `_MASK_<TARGET>_<REGION>`, 32-bit float.
    #[serde(rename = "float")]
    Float,
    /// `_MASK_<TARGET>_<REGION>`, normalized unsigned byte.
    #[serde(rename = "u8")]
    U8,
    /// `_MASK_<TARGET>_<REGION>`, normalized unsigned short.
    #[serde(rename = "u16")]
    U16,
    /// Up to four regions packed into the first free `COLOR_n` (R, G, B, A in order).
    #[serde(rename = "COLOR")]
    Color,
}

/// How a mask texture is split when a mesh's primitives use different materials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum MaskPer {
    /// One texture for the whole mesh (overlapping UV islands combine by maximum).
    Mesh,
    /// One texture per material that carries the regions, named after the material, so
    /// that materials whose UV layouts overlap do not share weights.
    Material,
}

/// Bits per channel of a mask texture: 8 or 16.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TextureBits {
    /// 8-bit PNG.
    #[default]
    Eight,
    /// 16-bit PNG.
    Sixteen,
}

impl TextureBits {
    /// 8 or 16.
    pub fn bits(self) -> u8 {
        match self {
            TextureBits::Eight => 8,
            TextureBits::Sixteen => 16,
        }
    }
}

impl<'de> Deserialize<'de> for TextureBits {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        match u64::deserialize(deserializer)? {
            8 => Ok(TextureBits::Eight),
            16 => Ok(TextureBits::Sixteen),
            other => Err(de::Error::invalid_value(de::Unexpected::Unsigned(other), &"8 or 16")),
        }
    }
}

impl Serialize for TextureBits {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u8(self.bits())
    }
}

impl JsonSchema for TextureBits {
    fn schema_name() -> Cow<'static, str> {
        "TextureBits".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Bits per channel of the mask PNG: 8 or 16.",
            "type": "integer",
            "enum": [8, 16]
        })
    }
}

/// The side of a square mask texture when a recipe sets none.
pub const DEFAULT_TEXTURE_SIZE: u32 = 1024;
/// The dilated gutter around UV islands when a recipe sets none, in pixels.
pub const DEFAULT_GUTTER: u32 = 8;

/// Region weights of one recipe target, written for engines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Mask {
    /// The recipe target whose region weights these are.
    pub of: Located<String>,
    /// Which of its regions, by label (default: all, in order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regions: Option<Vec<Located<String>>>,
    /// Write the weights as a vertex attribute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribute: Option<MaskAttribute>,
    /// Write the weights as a UV-space PNG at this path (relative to the output asset),
    /// one region per channel (grey for one region, RGBA for up to four).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<Located<String>>,
    /// Side of the square texture in pixels (default 1024).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1, max = 16384))]
    pub size: Option<Located<u32>>,
    /// Bits per channel of the texture: 8 (default) or 16.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bits: Option<TextureBits>,
    /// Which `TEXCOORD_n` the texture is laid out in (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uv: Option<u32>,
    /// Pixels of dilated gutter around UV islands (default 8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gutter: Option<u32>,
    /// Embed the texture in the asset instead of writing it beside it (default false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub embed: bool,
    /// One texture for the mesh (`mesh`) or one per material that carries the regions
    /// (`material`). Default: `material` when the regions' weights reach primitives of
    /// more than one material, else `mesh`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per: Option<MaskPer>,
}

impl Mask {
    /// The indices, in `target.regions`, of the region uses this mask exports: those
    /// named in `regions` in that order, or all. Unknown labels are skipped (validation
    /// rejects them).
    pub fn region_indices(&self, target: &TargetEntry) -> Vec<usize> {
        match &self.regions {
            None => (0..target.regions.len()).collect(),
            Some(labels) => labels.iter().filter_map(|label| target.region_use(label).map(|(i, _)| i)).collect(),
        }
    }
}

impl Recipe {
    /// The region named `name` under `regions`.
    pub fn region(&self, name: &str) -> Option<&Selector> {
        self.regions.get(name).map(|def| &def.selector)
    }

    /// The recipe target named `name`.
    pub fn target(&self, name: &str) -> Option<&TargetEntry> {
        self.targets.iter().find(|t| t.name.value == name)
    }

    /// The selector of a region use: its inline selector, or the named region's.
    /// `None` only for an undefined name (which validation rejects).
    pub fn selector_of<'a>(&'a self, region_use: &'a RegionUse) -> Option<&'a Selector> {
        match &region_use.region.value {
            RegionSource::Named(name) => self.region(name),
            RegionSource::Inline(selector) => Some(selector),
        }
    }

    /// The falloff of a region use: built-in defaults, then `defaults.falloff`, then the
    /// use's own `falloff`, each replacing the fields it sets.
    pub fn falloff_for(&self, region_use: &RegionUse) -> Falloff {
        let defaults = self.defaults.falloff.apply_to(&Falloff::default());
        region_use.falloff.apply_to(&defaults)
    }

    /// The strength of a region use: its own, else `defaults.strength`.
    pub fn strength_for(&self, region_use: &RegionUse) -> f64 {
        region_use.strength.as_ref().map_or(self.defaults.strength.value, |s| s.value)
    }

    /// The blend of a region use: its own, else `defaults.blend`.
    pub fn blend_for(&self, region_use: &RegionUse) -> Blend {
        region_use.blend.unwrap_or(self.defaults.blend)
    }

    /// The overlap rule of a target: its own, else `defaults.overlap`.
    pub fn overlap_for(&self, target: &TargetEntry) -> Overlap {
        target.overlap.unwrap_or(self.defaults.overlap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recipe::{parse_recipe, Curve, Format, Refine, Rings};

    const RECIPE: &str = "\
version: 1
defaults:
  falloff: { rings: { fixed: 5 }, curve: sine }
  overlap: add
  strength: 0.9
regions:
  mouth: { sphere: { center: [0, -0.04, 0.09], radius: 0.035 } }
  brows: { box: { min: [-0.05, 0.02, 0.06], max: [0.05, 0.06, 0.12] } }
targets:
  - name: t
    overlap: max
    regions:
      - { region: mouth, target: a }
      - { region: brows, target: b, strength: 0.25, falloff: { curve: linear, refine: none } }
      - { region: { region: mouth }, target: c }
      - { region: { material: 0 }, target: d, name: skin }
  - name: u
    regions: [ { region: brows, target: b } ]
masks:
  - { of: t, regions: [skin, mouth], texture: m.png, bits: 16 }
  - { of: u, attribute: COLOR }
";

    #[test]
    fn defaults_resolve_per_use() {
        let recipe = parse_recipe(RECIPE, Format::Yaml, "r.yaml").unwrap();
        let t = recipe.target("t").unwrap();
        let uses = &t.regions;
        let falloffs: Vec<Falloff> = uses.iter().map(|u| recipe.falloff_for(u)).collect();
        let defaults = Falloff { rings: Rings::Fixed(5), curve: Curve::Sine, ..Falloff::default() };
        assert_eq!(falloffs[0], defaults);
        assert_eq!(falloffs[1], Falloff { curve: Curve::Linear, refine: Refine::None, ..defaults });
        let strengths: Vec<f64> = uses.iter().map(|u| recipe.strength_for(u)).collect();
        assert_eq!(strengths, [0.9, 0.25, 0.9, 0.9]);
        assert_eq!(recipe.overlap_for(t), Overlap::Max);
        assert_eq!(recipe.overlap_for(recipe.target("u").unwrap()), Overlap::Add);
        assert!(recipe.target("v").is_none());
    }

    #[test]
    fn labels_and_mask_regions() {
        let recipe = parse_recipe(RECIPE, Format::Yaml, "r.yaml").unwrap();
        let t = recipe.target("t").unwrap();
        let labels: Vec<String> = t.regions.iter().enumerate().map(|(i, u)| u.label(i).into_owned()).collect();
        assert_eq!(labels, ["mouth", "brows", "region2", "skin"]);
        assert_eq!(t.region_use("region2").map(|(i, _)| i), Some(2));
        assert_eq!(recipe.masks[0].region_indices(t), [3, 0]);
        assert_eq!(recipe.masks[0].bits, Some(TextureBits::Sixteen));
        let u = recipe.target("u").unwrap();
        assert_eq!(recipe.masks[1].region_indices(u), [0]);
        assert_eq!(recipe.masks[1].attribute, Some(MaskAttribute::Color));
        // Inline selectors and named regions alike give the selector to use.
        let kinds: Vec<&str> = t.regions.iter().map(|u| recipe.selector_of(u).unwrap().kind()).collect();
        assert_eq!(kinds, ["sphere", "box", "region", "material"]);
        assert_eq!(recipe.regions.names().collect::<Vec<_>>(), ["mouth", "brows"]);
    }

    #[test]
    fn mask_options_parse() {
        for (text, ok) in [
            ("{ of: t, attribute: float }", true),
            ("{ of: t, attribute: u8 }", true),
            ("{ of: t, attribute: u16 }", true),
            ("{ of: t, attribute: COLOR }", true),
            ("{ of: t, attribute: color }", false),
            ("{ of: t, texture: m.png, bits: 8, size: 256, uv: 1, gutter: 4, embed: true }", true),
            ("{ of: t, texture: m.png, bits: 12 }", false),
            ("{ of: t, texture: m.png, size: -1 }", false),
            ("{ of: t, textures: m.png }", false),
        ] {
            let parsed = serde_saphyr::from_str::<Mask>(text);
            assert_eq!(parsed.is_ok(), ok, "{text}: {parsed:?}");
        }
    }

    #[test]
    fn a_recipe_writes_back_what_it_read() {
        let recipe = parse_recipe(RECIPE, Format::Yaml, "r.yaml").unwrap();
        let yaml = serde_saphyr::to_string(&recipe).unwrap();
        let again = parse_recipe(&yaml, Format::Yaml, "again.yaml").unwrap_or_else(|e| panic!("{e}\n{yaml}"));
        assert_eq!(again, recipe);
        // Defaults that were not written are not written back.
        let minimal = "version: 1\ntargets:\n  - name: t\n    regions: [ { region: { material: 0 }, target: a } ]\n";
        let json = serde_json::to_value(parse_recipe(minimal, Format::Yaml, "m.yaml").unwrap()).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "version": 1,
                "targets": [ {
                    "name": "t",
                    "base": "neutral",
                    "regions": [ { "region": { "material": 0 }, "target": "a" } ]
                } ]
            })
        );
    }
}
