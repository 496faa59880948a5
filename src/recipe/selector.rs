//! Selectors: how a recipe says which part of the mesh a region is (docs/recipe.md).
//!
//! A [`Selector`] is a one-key map, externally tagged in snake_case: `sphere: {…}`,
//! `half_space: {…}`, `any_of: […]`, `region: mouth`… This file defines the shapes and
//! reads them (by hand, so that a second key gets an error that says how to combine
//! selectors, and a bare word gets one that says `region: NAME`); what each selects is
//! [`crate::select`]'s business, and range checks (radius ≥ 0, non-zero normals,
//! min ≤ max) are [`Recipe::validate`](super::Recipe::validate)'s. Spatial selectors read
//! positions in mesh space unless `space: scene` or `space: face`; all are inclusive.

use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

use super::error::HINT_SEPARATOR;
use super::expr::{Expression, NameOrIndex};
use super::located::Located;

/// A point or direction, `[x, y, z]`.
pub type Vec3 = [f64; 3];

/// Which coordinates a spatial selector's numbers are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Space {
    /// The mesh's own coordinates (the POSITION accessor's).
    #[default]
    Mesh,
    /// World coordinates of the node that instantiates the mesh in the default scene.
    Scene,
    /// The face frame (docs/method.md §11.1): origin at the face centre, x toward the
    /// character's left, y up, z forward, in units of the eye-to-mouth height (the
    /// eyes at y = +0.5, the mouth at y = −0.5).
    Face,
}

/// A set of nodes of the mesh.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Selector {
    /// Vertices by index: `{primitive: 0, indices: [..]}`, a list of such sets, or a
    /// bare list of indices of primitive 0.
    Vertices(Located<Vertices>),
    /// Nodes with ‖p − center‖ ≤ radius.
    Sphere(Sphere),
    /// Nodes with min ≤ p ≤ max on every axis.
    Box(Aabb),
    /// Nodes with (p − point)·normal ≥ 0: the side the normal points to, plane included.
    HalfSpace(HalfSpace),
    /// Nodes whose vertex attribute (`COLOR_n` or a custom `_NAME`) has channel value
    /// ≥ threshold.
    Attribute(AttributeSelector),
    /// Nodes where a painted mask texture, sampled at the vertex UVs, is ≥ threshold.
    Texture(TextureSelector),
    /// Nodes whose skin weight for a named joint is ≥ min_weight.
    Joint(JointSelector),
    /// Nodes of the primitives that use this material (name or index).
    Material(Located<NameOrIndex>),
    /// Nodes that an expression moves by at least a bound.
    Moving(Moving),
    /// Nodes in every one of the selectors (intersection).
    AllOf(Located<Vec<Selector>>),
    /// Nodes in any of the selectors (union).
    AnyOf(Located<Vec<Selector>>),
    /// Nodes not in the selector (complement).
    Not(Box<Selector>),
    /// The region of this name from the recipe's `regions`.
    Region(Located<String>),
    /// A selection grown by whole rings of neighbours.
    Grow(RingsOf),
    /// A selection shrunk by whole rings: its nodes within `rings` edges of a node
    /// outside it are dropped.
    Shrink(RingsOf),
    /// The mirror image of a selection across a plane (default x = 0, the usual
    /// left/right symmetry plane), together with the selection itself.
    Mirror(Mirror),
    /// A named part of the face (`mouth`, `leftEye`, …), selected by what the standard
    /// targets move on this asset.
    Preset(Located<String>),
}

/// The selector kinds, as written.
pub const SELECTOR_NAMES: &[&str] = &[
    "vertices",
    "sphere",
    "box",
    "half_space",
    "attribute",
    "texture",
    "joint",
    "material",
    "moving",
    "all_of",
    "any_of",
    "not",
    "region",
    "grow",
    "shrink",
    "mirror",
    "preset",
];

/// The fields of each selector kind whose payload is a map (for the "belongs inside"
/// hint); checked against the schema by a test.
fn fields_of(kind: &str) -> &'static [&'static str] {
    match kind {
        "sphere" => &["center", "radius", "space"],
        "box" => &["min", "max", "space"],
        "half_space" => &["point", "normal", "space"],
        "attribute" => &["name", "channel", "threshold"],
        "texture" => &["path", "channel", "threshold", "uv"],
        "joint" => &["name", "min_weight"],
        "moving" => &["target", "min", "min_relative"],
        "grow" | "shrink" => &["of", "rings"],
        "mirror" => &["of", "plane", "space"],
        "vertices" => &["primitive", "indices"],
        _ => &[],
    }
}

impl Selector {
    /// The selector's kind as written (`half_space`, `any_of`, …).
    pub fn kind(&self) -> &'static str {
        match self {
            Selector::Vertices(_) => "vertices",
            Selector::Sphere(_) => "sphere",
            Selector::Box(_) => "box",
            Selector::HalfSpace(_) => "half_space",
            Selector::Attribute(_) => "attribute",
            Selector::Texture(_) => "texture",
            Selector::Joint(_) => "joint",
            Selector::Material(_) => "material",
            Selector::Moving(_) => "moving",
            Selector::AllOf(_) => "all_of",
            Selector::AnyOf(_) => "any_of",
            Selector::Not(_) => "not",
            Selector::Region(_) => "region",
            Selector::Grow(_) => "grow",
            Selector::Shrink(_) => "shrink",
            Selector::Mirror(_) => "mirror",
            Selector::Preset(_) => "preset",
        }
    }

    /// The selectors this one is built from, in order.
    pub fn children(&self) -> Vec<&Selector> {
        match self {
            Selector::AllOf(list) | Selector::AnyOf(list) => list.iter().collect(),
            Selector::Not(inner) => vec![inner],
            Selector::Grow(r) | Selector::Shrink(r) => vec![&r.of],
            Selector::Mirror(m) => vec![&m.of],
            _ => Vec::new(),
        }
    }

    /// Every `region: NAME` reference in this selector and the selectors it is built
    /// from, in reading order (not following the references).
    pub fn region_refs(&self) -> Vec<&Located<String>> {
        let mut refs = Vec::new();
        let mut stack = vec![self];
        while let Some(selector) = stack.pop() {
            if let Selector::Region(name) = selector {
                refs.push(name);
            }
            // Reversed, so that popping visits children in order.
            stack.extend(selector.children().into_iter().rev());
        }
        refs
    }
}

/// Vertex indices of one primitive of the mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VertexSet {
    /// Index of the primitive in the mesh (default 0).
    #[serde(default)]
    pub primitive: usize,
    /// Indices of the primitive's vertices (as in its POSITION accessor).
    pub indices: Vec<u32>,
}

/// The vertex sets of a `vertices` selector, one per primitive written.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Vertices(pub Vec<VertexSet>);

impl Vertices {
    /// The number of indices written, in all sets.
    pub fn count(&self) -> usize {
        self.0.iter().map(|set| set.indices.len()).sum()
    }
}

impl<'de> Deserialize<'de> for Vertices {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        /// One item of the list form: a bare index (of primitive 0) or a set.
        enum Item {
            Index(u32),
            Set(VertexSet),
        }

        impl<'de> Deserialize<'de> for Item {
            fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                struct ItemVisitor;
                impl<'de> Visitor<'de> for ItemVisitor {
                    type Value = Item;
                    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                        f.write_str("a vertex index or {primitive, indices}")
                    }
                    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Item, E> {
                        u32::try_from(v)
                            .map(Item::Index)
                            .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
                    }
                    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Item, E> {
                        u64::try_from(v)
                            .map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
                            .and_then(|v| self.visit_u64(v))
                    }
                    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Item, A::Error> {
                        VertexSet::deserialize(de::value::MapAccessDeserializer::new(map)).map(Item::Set)
                    }
                }
                deserializer.deserialize_any(ItemVisitor)
            }
        }

        struct VerticesVisitor;

        impl<'de> Visitor<'de> for VerticesVisitor {
            type Value = Vertices;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("{primitive, indices}, a list of them, or a list of vertex indices")
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Vertices, A::Error> {
                let set = VertexSet::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(Vertices(vec![set]))
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vertices, A::Error> {
                let mut sets = Vec::new();
                let mut bare = Vec::new();
                while let Some(item) = seq.next_element::<Item>()? {
                    match item {
                        Item::Index(index) => bare.push(index),
                        Item::Set(set) => sets.push(set),
                    }
                }
                if !bare.is_empty() {
                    sets.insert(0, VertexSet { primitive: 0, indices: bare });
                }
                Ok(Vertices(sets))
            }
        }

        deserializer.deserialize_any(VerticesVisitor)
    }
}

impl JsonSchema for Vertices {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Vertices".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let set = generator.subschema_for::<VertexSet>();
        json_schema!({
            "description": "Vertex indices: {primitive, indices}, a list of such sets, or a \
                            bare list of indices (of primitive 0).",
            "anyOf": [
                set,
                {
                    "type": "array",
                    "items": { "anyOf": [ { "type": "integer", "minimum": 0 }, set ] }
                }
            ]
        })
    }
}

fn half() -> Located<f64> {
    Located::new(0.5)
}

/// A ball.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    /// Centre, `[x, y, z]`.
    pub center: Located<Vec3>,
    /// Radius, ≥ 0, in the units of `space`.
    #[schemars(range(min = 0))]
    pub radius: Located<f64>,
    /// Coordinates of `center` and `radius`: `mesh` (default), `scene` or `face`.
    #[serde(default)]
    pub space: Space,
}

/// An axis-aligned box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    /// Lowest corner, `[x, y, z]`.
    pub min: Located<Vec3>,
    /// Highest corner, `[x, y, z]`; ≥ `min` on every axis.
    pub max: Located<Vec3>,
    /// Coordinates of the corners: `mesh` (default), `scene` or `face`.
    #[serde(default)]
    pub space: Space,
}

/// A half-space bounded by a plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HalfSpace {
    /// A point of the bounding plane.
    pub point: Located<Vec3>,
    /// The plane's normal, pointing into the selected side (any non-zero length).
    pub normal: Located<Vec3>,
    /// Coordinates of `point` and `normal`: `mesh` (default), `scene` or `face`.
    #[serde(default)]
    pub space: Space,
}

/// A plane, for `mirror`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Plane {
    /// A point of the plane.
    pub point: Located<Vec3>,
    /// The plane's normal (any non-zero length).
    pub normal: Located<Vec3>,
}

impl Default for Plane {
    /// x = 0: the left/right symmetry plane of a character facing ±Z.
    fn default() -> Self {
        Plane { point: Located::new([0.0; 3]), normal: Located::new([1.0, 0.0, 0.0]) }
    }
}

/// A threshold on a vertex attribute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttributeSelector {
    /// The attribute: `COLOR_n`, or a custom attribute whose name starts with `_`.
    pub name: Located<String>,
    /// Component to read: 0–3 (R, G, B, A; 0 for a scalar attribute). Default 0.
    #[serde(default)]
    #[schemars(range(max = 3))]
    pub channel: Located<u8>,
    /// Select where the value is ≥ this (normalized integers read as 0–1). Default 0.5.
    #[serde(default = "half")]
    pub threshold: Located<f64>,
}

/// A threshold on a painted mask texture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TextureSelector {
    /// The PNG, relative to the recipe file.
    pub path: Located<String>,
    /// Channel to read: 0–3 (R, G, B, A; 0 for grey). Default 0.
    #[serde(default)]
    #[schemars(range(max = 3))]
    pub channel: Located<u8>,
    /// Select where the sampled value (0–1) is ≥ this. Default 0.5.
    #[serde(default = "half")]
    pub threshold: Located<f64>,
    /// Which `TEXCOORD_n` to sample at. Default 0.
    #[serde(default)]
    pub uv: u32,
}

/// A threshold on the skin weight of one joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointSelector {
    /// The joint's node name.
    pub name: Located<String>,
    /// Select where the vertex's weight for this joint is ≥ this (0–1). Default 0.5.
    #[serde(default = "half")]
    #[schemars(range(min = 0, max = 1))]
    pub min_weight: Located<f64>,
}

/// The nodes an expression moves far enough; exactly one of `min`, `min_relative`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Moving {
    /// The expression whose displacement from neutral is measured.
    pub target: Located<Expression>,
    /// Select where the displacement is ≥ this, in model units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub min: Option<Located<f64>>,
    /// Select where the displacement is ≥ this fraction of D, the mesh's diameter
    /// (0.01 = 1 %).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub min_relative: Option<Located<f64>>,
}

/// The bound of a [`Moving`] selector, once validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MovingBound {
    /// In model units.
    Absolute(f64),
    /// As a fraction of D.
    RelativeToDiameter(f64),
}

impl Moving {
    /// The bound; `None` unless exactly one of `min`, `min_relative` is set (which
    /// validation ensures).
    pub fn bound(&self) -> Option<MovingBound> {
        match (&self.min, &self.min_relative) {
            (Some(min), None) => Some(MovingBound::Absolute(min.value)),
            (None, Some(fraction)) => Some(MovingBound::RelativeToDiameter(fraction.value)),
            _ => None,
        }
    }
}

/// A selection and a number of rings, for `grow` and `shrink`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RingsOf {
    /// The selection to grow or shrink.
    pub of: Box<Selector>,
    /// By how many rings of neighbours.
    pub rings: Located<u32>,
}

/// A selection and its mirror image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Mirror {
    /// The selection to mirror.
    pub of: Box<Selector>,
    /// The mirror plane (default: point [0, 0, 0], normal [1, 0, 0], i.e. x = 0).
    #[serde(default)]
    pub plane: Plane,
    /// Coordinates of the plane: `mesh` (default), `scene` or `face`.
    #[serde(default)]
    pub space: Space,
}

impl<'de> Deserialize<'de> for Selector {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(SelectorVisitor)
    }
}

/// Reads a selector from its one-key map; also used where a selector may stand in for
/// a region name.
pub(crate) struct SelectorVisitor;

impl<'de> Visitor<'de> for SelectorVisitor {
    type Value = Selector;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a selector: a map with one key such as `sphere`, `box`, `half_space` or `any_of`")
    }

    fn visit_str<E: de::Error>(self, word: &str) -> Result<Selector, E> {
        Err(E::custom(format!(
            "`{word}` is not a selector{HINT_SEPARATOR}to use a region defined under \
             `regions:`, write `region: {word}`"
        )))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Selector, A::Error> {
        let Some(kind) = map.next_key::<String>()? else {
            return Err(de::Error::custom(format!(
                "an empty selector{HINT_SEPARATOR}write one selector kind as its only key, e.g. \
                 `sphere: {{center: [0, 0, 0], radius: 0.05}}`"
            )));
        };
        let selector = match kind.as_str() {
            "vertices" => Selector::Vertices(map.next_value()?),
            "sphere" => Selector::Sphere(map.next_value()?),
            "box" => Selector::Box(map.next_value()?),
            "half_space" => Selector::HalfSpace(map.next_value()?),
            "attribute" => Selector::Attribute(map.next_value()?),
            "texture" => Selector::Texture(map.next_value()?),
            "joint" => Selector::Joint(map.next_value()?),
            "material" => Selector::Material(map.next_value()?),
            "moving" => Selector::Moving(map.next_value()?),
            "all_of" => Selector::AllOf(map.next_value()?),
            "any_of" => Selector::AnyOf(map.next_value()?),
            "not" => Selector::Not(map.next_value()?),
            "region" => Selector::Region(map.next_value()?),
            "grow" => Selector::Grow(map.next_value()?),
            "shrink" => Selector::Shrink(map.next_value()?),
            "mirror" => Selector::Mirror(map.next_value()?),
            "preset" => Selector::Preset(map.next_value()?),
            _ => return Err(de::Error::unknown_variant(&kind, SELECTOR_NAMES)),
        };
        if let Some(extra) = map.next_key::<String>()? {
            let hint = if fields_of(&kind).contains(&extra.as_str()) {
                format!("`{extra}` belongs inside `{kind}`: indent it under `{kind}:`")
            } else {
                "combine selectors with `all_of: [...]` (nodes in all) or `any_of: [...]` \
                 (nodes in any)"
                    .to_owned()
            };
            return Err(de::Error::custom(format!(
                "a selector has exactly one kind, this one has `{kind}` and `{extra}`\
                 {HINT_SEPARATOR}{hint}"
            )));
        }
        Ok(selector)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Selector {
        serde_saphyr::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"))
    }

    #[test]
    fn every_selector_parses() {
        let cases = [
            ("vertices: {primitive: 1, indices: [3, 4]}", "vertices"),
            ("vertices: [0, 1, 2]", "vertices"),
            ("vertices: [{indices: [5]}, {primitive: 2, indices: [6, 7]}]", "vertices"),
            ("sphere: {center: [0, 0.04, 0.09], radius: 0.05}", "sphere"),
            ("sphere: {center: [0, 1.6, 0], radius: 0.05, space: scene}", "sphere"),
            ("box: {min: [-1, -1, -1], max: [1, 1, 1]}", "box"),
            ("half_space: {point: [0, 0, 0], normal: [1, 0, 0]}", "half_space"),
            ("attribute: {name: COLOR_0, channel: 2, threshold: 0.25}", "attribute"),
            ("attribute: {name: _FACE_MASK}", "attribute"),
            ("texture: {path: masks/mouth.png, channel: 1, threshold: 0.5, uv: 1}", "texture"),
            ("joint: {name: Jaw, min_weight: 0.3}", "joint"),
            ("material: Skin", "material"),
            ("material: 2", "material"),
            ("moving: {target: jawOpen, min_relative: 0.01}", "moving"),
            ("moving: {target: {jawOpen: 0.5, yawn: 0.5}, min: 0.002}", "moving"),
            ("all_of: [{region: a}, {not: {region: b}}]", "all_of"),
            ("any_of: [{region: a}, {sphere: {center: [0, 0, 0], radius: 1}}]", "any_of"),
            ("not: {region: mouth}", "not"),
            ("region: mouth", "region"),
            ("grow: {of: {region: lips}, rings: 2}", "grow"),
            ("shrink: {of: {region: lips}, rings: 1}", "shrink"),
            ("mirror: {of: {region: leftBrow}}", "mirror"),
            ("preset: mouth", "preset"),
            ("sphere: {center: [0, -0.5, 0.2], radius: 0.3, space: face}", "sphere"),
            ("mirror: {of: {region: a}, plane: {point: [0, 0, 0], normal: [0, 1, 0]}, space: scene}", "mirror"),
        ];
        for (text, kind) in cases {
            let selector = parse(text);
            assert_eq!(selector.kind(), kind, "{text}");
            // Serialization writes the same shape back.
            let json = serde_json::to_string(&selector).unwrap();
            let again: Selector = serde_json::from_str(&json).unwrap();
            assert_eq!(again, selector, "{text} → {json}");
        }
        let covered: Vec<&str> = cases.iter().map(|(_, kind)| *kind).collect();
        for kind in SELECTOR_NAMES {
            assert!(covered.contains(kind), "no case for `{kind}`");
        }
    }

    #[test]
    fn selector_contents() {
        let Selector::Vertices(v) = parse("vertices: [{primitive: 2, indices: [6]}, 4, 5]") else {
            panic!("not vertices")
        };
        let sets = vec![VertexSet { primitive: 0, indices: vec![4, 5] }, VertexSet { primitive: 2, indices: vec![6] }];
        assert_eq!((v.value.0.clone(), v.count()), (sets, 3));

        let Selector::Attribute(a) = parse("attribute: {name: COLOR_0}") else { panic!() };
        assert_eq!((a.channel.value, a.threshold.value), (0, 0.5));

        let Selector::Mirror(m) = parse("mirror: {of: {region: a}}") else { panic!() };
        assert_eq!((m.plane.clone(), m.space), (Plane::default(), Space::Mesh));
        assert_eq!(m.plane.normal.value, [1.0, 0.0, 0.0]);

        let Selector::Moving(m) = parse("moving: {target: jawOpen, min_relative: 0.01}") else { panic!() };
        assert_eq!(m.bound(), Some(MovingBound::RelativeToDiameter(0.01)));
        let Selector::Moving(m) = parse("moving: {target: jawOpen, min: 0.1, min_relative: 0.01}") else { panic!() };
        assert_eq!(m.bound(), None);
    }

    #[test]
    fn region_refs_in_reading_order() {
        let s = parse(
            "any_of: [{region: a}, {not: {all_of: [{region: b}, {grow: {of: {region: c}, rings: 1}}]}}, \
             {mirror: {of: {region: d}}}]",
        );
        let names: Vec<&str> = s.region_refs().iter().map(|n| n.as_str()).collect();
        assert_eq!(names, ["a", "b", "c", "d"]);
    }

    #[test]
    fn malformed_selectors() {
        for (text, needle) in [
            ("spere: {center: [0, 0, 0], radius: 1}", "unknown variant `spere`"),
            ("sphere: {center: [0, 0, 0], radus: 1}", "unknown field `radus`"),
            ("sphere: {center: [0, 0], radius: 1}", "3"),
            ("{}", "an empty selector"),
            ("mouth", "write `region: mouth`"),
            ("{sphere: {center: [0, 0, 0], radius: 1}, space: scene}", "`space` belongs inside `sphere`"),
            ("{region: a, sphere: {center: [0, 0, 0], radius: 1}}", "combine selectors with `all_of"),
            ("vertices: [-1]", "-1"),
            ("material: [1]", "a name or an index"),
            ("half_space: {point: [0, 0, 0], normal: [1, 0, 0], space: world}", "unknown variant `world`"),
        ] {
            let err = serde_saphyr::from_str::<Selector>(text).expect_err(text).to_string();
            assert!(err.contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn field_lists_match_the_schema() {
        let schema = serde_json::to_value(schemars::schema_for!(Selector)).unwrap();
        let variants = schema["oneOf"].as_array().unwrap();
        for variant in variants {
            let kind = variant["required"][0].as_str().unwrap();
            let mut payload = &variant["properties"][kind];
            if let Some(reference) = payload["$ref"].as_str() {
                let name = reference.trim_start_matches("#/$defs/");
                payload = &schema["$defs"][name];
            }
            if kind == "vertices" {
                payload = &schema["$defs"]["VertexSet"];
            }
            let mut fields: Vec<&str> =
                payload["properties"].as_object().map(|p| p.keys().map(String::as_str).collect()).unwrap_or_default();
            let mut expected = fields_of(kind).to_vec();
            fields.sort_unstable();
            expected.sort_unstable();
            assert_eq!(fields, expected, "{kind}");
        }
        assert_eq!(variants.len(), SELECTOR_NAMES.len());
    }
}
