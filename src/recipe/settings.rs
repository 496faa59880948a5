//! The falloff and overlap settings of a recipe, and how overrides merge.
//!
//! docs/method.md §3 defines what they mean; here they are only named and defaulted.
//! `defaults.falloff` and each region use's `falloff` are a [`FalloffOverride`] (every
//! field optional); merging one over a resolved [`Falloff`] replaces exactly the fields
//! it sets, so a region can change its curve and keep the recipe's rings. The ring
//! count is written `rings: paper`, `rings: paper-literal` or `rings: {fixed: N}` (one
//! form for each, no aliases). That scales, coefficients and strengths are finite and in
//! range is checked by [`Recipe::validate`](super::Recipe::validate).

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use super::located::Located;

// docs/method.md §3. Doc comments of recipe types are the schema's descriptions: user-facing.
/// How many rings each border node of a region grows (the paper's eq. 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Rings {
    /// Nr = σ(τ)·⌊1 + d/(D·10⁻²)⌋: eq. 7 with its constant read as 1 % of D, the same
    /// in any unit.
    #[default]
    Paper,
    /// Nr = σ(τ)·⌊(1 + d)/(D·10⁻²)⌋ in model units, as printed; grows too much or too
    /// little unless D is about 100.
    PaperLiteral,
    /// The same number of rings for every border node (the paper's uniform baseline).
    Fixed(u32),
    /// Beyond the paper: eq. 7's reach measured along the surface instead of counted in
    /// rings, ⌊1 + d/(D·10⁻²)⌋ times the mean edge length the mesh would have at 10⁴
    /// triangles, so the falloff covers the same surface however finely the mesh is
    /// tessellated.
    Geodesic,
}

// docs/method.md §10.
/// A cap on how far the falloff reaches from the selection: a length in model units, or
/// `{relative: f}`, a fraction of the mesh's diameter D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaxReach {
    /// In model units.
    Model(f64),
    /// As a fraction of D.
    Relative(f64),
}

impl MaxReach {
    /// The number as written.
    pub fn value(&self) -> f64 {
        match *self {
            MaxReach::Model(x) | MaxReach::Relative(x) => x,
        }
    }
}

/// The `{relative: f}` form of [`MaxReach`].
#[derive(Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct RelativeReach {
    /// The cap as a fraction of the mesh's diameter D.
    #[schemars(range(min = 0))]
    relative: f64,
}

impl<'de> Deserialize<'de> for MaxReach {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ReachVisitor;

        impl<'de> Visitor<'de> for ReachVisitor {
            type Value = MaxReach;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a length in model units, or {relative: f} for a fraction of the diameter")
            }

            fn visit_f64<E: de::Error>(self, x: f64) -> Result<MaxReach, E> {
                Ok(MaxReach::Model(x))
            }

            fn visit_u64<E: de::Error>(self, x: u64) -> Result<MaxReach, E> {
                Ok(MaxReach::Model(x as f64))
            }

            fn visit_i64<E: de::Error>(self, x: i64) -> Result<MaxReach, E> {
                Ok(MaxReach::Model(x as f64))
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<MaxReach, A::Error> {
                RelativeReach::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|r| MaxReach::Relative(r.relative))
            }
        }

        deserializer.deserialize_any(ReachVisitor)
    }
}

impl Serialize for MaxReach {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match *self {
            MaxReach::Model(x) => serializer.serialize_f64(x),
            MaxReach::Relative(relative) => RelativeReach { relative }.serialize(serializer),
        }
    }
}

impl JsonSchema for MaxReach {
    fn schema_name() -> Cow<'static, str> {
        "MaxReach".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let relative = generator.subschema_for::<RelativeReach>();
        json_schema!({
            "description": "A cap on how far the falloff reaches from the selection: a length \
                            in model units, or `{relative: f}`, a fraction of the mesh's \
                            diameter D.",
            "anyOf": [
                { "type": "number", "minimum": 0 },
                relative
            ]
        })
    }
}

/// The transition curve of the rings (the paper's eq. 5), or a mix of them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Curve {
    /// T_l = (Nr+1−k)/(Nr+1).
    Linear,
    /// T_s = sin(T_l·π/2): flat next to the selection, so no crease shows at the
    /// selection's border (the default).
    #[default]
    Sine,
    /// T_c = 1 − cos(T_l·π/2): flat at the outer ring.
    Cosine,
    /// 3t² − 2t³ of t = T_l: flat at both ends.
    Smoothstep,
    /// A linear combination, normalised to sum 1.
    Mix(CurveMix),
}

/// A mix of transition curves: coefficients ≥ 0, not all 0, normalised to sum 1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CurveMix {
    /// Coefficient of the linear curve.
    #[serde(default, skip_serializing_if = "is_zero")]
    #[schemars(range(min = 0))]
    pub linear: f64,
    /// Coefficient of the sine curve.
    #[serde(default, skip_serializing_if = "is_zero")]
    #[schemars(range(min = 0))]
    pub sine: f64,
    /// Coefficient of the cosine curve.
    #[serde(default, skip_serializing_if = "is_zero")]
    #[schemars(range(min = 0))]
    pub cosine: f64,
    /// Coefficient of the smoothstep curve.
    #[serde(default, skip_serializing_if = "is_zero")]
    #[schemars(range(min = 0))]
    pub smoothstep: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The curve names, in the order of [`Curve::coefficients`].
pub const CURVE_NAMES: [&str; 4] = ["linear", "sine", "cosine", "smoothstep"];

impl CurveMix {
    /// The coefficients as written: linear, sine, cosine, smoothstep.
    pub fn raw(&self) -> [f64; 4] {
        [self.linear, self.sine, self.cosine, self.smoothstep]
    }
}

impl Curve {
    /// The weights of linear, sine, cosine and smoothstep, summing to 1. For a mix
    /// whose coefficients do not sum to a positive number (which validation rejects),
    /// linear.
    pub fn coefficients(&self) -> [f64; 4] {
        match self {
            Curve::Linear => [1.0, 0.0, 0.0, 0.0],
            Curve::Sine => [0.0, 1.0, 0.0, 0.0],
            Curve::Cosine => [0.0, 0.0, 1.0, 0.0],
            Curve::Smoothstep => [0.0, 0.0, 0.0, 1.0],
            Curve::Mix(mix) => {
                let raw = mix.raw();
                let sum: f64 = raw.iter().sum();
                if sum > 0.0 && sum.is_finite() {
                    raw.map(|c| c / sum)
                } else {
                    [1.0, 0.0, 0.0, 0.0]
                }
            }
        }
    }

    fn name(&self) -> Option<&'static str> {
        match self {
            Curve::Linear => Some(CURVE_NAMES[0]),
            Curve::Sine => Some(CURVE_NAMES[1]),
            Curve::Cosine => Some(CURVE_NAMES[2]),
            Curve::Smoothstep => Some(CURVE_NAMES[3]),
            Curve::Mix(_) => None,
        }
    }
}

impl<'de> Deserialize<'de> for Curve {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct CurveVisitor;

        impl<'de> Visitor<'de> for CurveVisitor {
            type Value = Curve;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a curve name (linear, sine, cosine, smoothstep) or a mix such as {linear: 0.25, sine: 0.75}",
                )
            }

            fn visit_str<E: de::Error>(self, name: &str) -> Result<Curve, E> {
                match name {
                    "linear" => Ok(Curve::Linear),
                    "sine" => Ok(Curve::Sine),
                    "cosine" => Ok(Curve::Cosine),
                    "smoothstep" => Ok(Curve::Smoothstep),
                    _ => Err(E::unknown_variant(name, &CURVE_NAMES)),
                }
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Curve, A::Error> {
                CurveMix::deserialize(de::value::MapAccessDeserializer::new(map)).map(Curve::Mix)
            }
        }

        deserializer.deserialize_any(CurveVisitor)
    }
}

impl Serialize for Curve {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match (self, self.name()) {
            (_, Some(name)) => serializer.serialize_str(name),
            (Curve::Mix(mix), None) => mix.serialize(serializer),
            (_, None) => serializer.serialize_str(CURVE_NAMES[0]),
        }
    }
}

impl JsonSchema for Curve {
    fn schema_name() -> Cow<'static, str> {
        "Curve".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let mix = generator.subschema_for::<CurveMix>();
        json_schema!({
            "description": "The transition curve of the rings (the paper's eq. 5): `linear`, \
                            `sine` (flat next to the selection), `cosine` (flat at the outer \
                            ring), `smoothstep` (flat at both), or a mix of them with \
                            non-negative coefficients, normalised to sum 1.",
            "anyOf": [
                { "type": "string", "enum": CURVE_NAMES },
                mix
            ]
        })
    }
}

// docs/method.md §4.
/// How the falloff weights are refined (the paper's §4, eq. 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Refine {
    /// Eq. 9 against the Hausdorff distance between ring n−1 in the input and in the
    /// result.
    #[default]
    Hausdorff,
    /// Eq. 9 against the target's positions instead of the result's (the text's
    /// literal reading).
    HausdorffTarget,
    /// Keep the falloff weights as the curve gives them.
    None,
    /// Beyond the paper: the weights closest to the curve's that are also smooth —
    /// minimise Σ(w − ŵ)² + gamma·Σ(Lw)² on the rings' support (L the umbrella
    /// Laplacian), 1 on the selection, 0 past the rings. Lower seam and lower affected
    /// energy than `hausdorff`.
    Smooth,
}

// docs/method.md §5.
/// How the weights of several regions of one target combine where they overlap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Overlap {
    /// Scale the weights to sum 1 where they exceed 1.
    #[default]
    Normalize,
    /// Keep the raw sums.
    Add,
    /// Keep only the strongest region.
    Max,
}

// docs/method.md §5.
/// How a region's target enters the new shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Blend {
    /// The region morphs from the base toward its target, replacing the base there (the
    /// paper's Fig. 7; the default).
    #[default]
    Replace,
    /// The region adds its target's own change from neutral on top of the base, as
    /// ARKit-style targets are meant to be layered: `base: jawOpen` with a smile region
    /// gives an open-mouthed smile. The falloff grows with that change.
    Add,
}

/// Resolved falloff settings: every field has its value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Falloff {
    /// How many rings each border node grows.
    pub rings: Rings,
    /// Factor on Nr.
    pub scale: f64,
    /// Cap on Nr.
    pub max_rings: u32,
    /// Transition curve.
    pub curve: Curve,
    /// Refinement.
    pub refine: Refine,
    /// Weight of the curvature term of `refine: smooth`.
    pub gamma: f64,
    /// Cap on the transition's length.
    pub max_reach: Option<MaxReach>,
}

/// The cap on Nr when a recipe sets none (docs/method.md §3).
pub const DEFAULT_MAX_RINGS: u32 = 64;

/// γ of `refine: smooth` when a recipe sets none (docs/method.md §10).
pub const DEFAULT_GAMMA: f64 = 3.0;

impl Default for Falloff {
    /// `rings: paper`, `scale: 1`, `max_rings: 64`, `curve: sine`, `refine: hausdorff`,
    /// `gamma: 3`, no `max_reach`.
    fn default() -> Self {
        Falloff {
            rings: Rings::Paper,
            scale: 1.0,
            max_rings: DEFAULT_MAX_RINGS,
            curve: Curve::Sine,
            refine: Refine::Hausdorff,
            gamma: DEFAULT_GAMMA,
            max_reach: None,
        }
    }
}

// docs/method.md §10.
/// A named falloff method: the fields it sets, in one word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Preset {
    /// The paper's method: `{rings: paper, curve: sine, refine: hausdorff}` (the default).
    Paper,
    /// Beyond the paper: `{rings: paper, curve: {sine: 0.55, smoothstep: 0.45},
    /// refine: smooth, gamma: 3}`, a smoother seam for less affected energy on most faces.
    Smooth,
}

/// The preset names, as a recipe writes them.
pub const PRESET_NAMES: [&str; 2] = ["paper", "smooth"];

impl Preset {
    /// `base` with the fields this preset sets replaced; `scale`, `max_rings` and
    /// `max_reach` (how far, rather than how) are left as they are.
    pub fn apply_to(self, base: &Falloff) -> Falloff {
        match self {
            Preset::Paper => Falloff { rings: Rings::Paper, curve: Curve::Sine, refine: Refine::Hausdorff, ..*base },
            Preset::Smooth => Falloff {
                rings: Rings::Paper,
                curve: Curve::Mix(CurveMix { sine: 0.55, smoothstep: 0.45, ..CurveMix::default() }),
                refine: Refine::Smooth,
                gamma: DEFAULT_GAMMA,
                ..*base
            },
        }
    }
}

/// Falloff settings that override some fields of the ones they are merged over.
///
/// A recipe writes them as a map, or as a preset's name alone (`falloff: smooth`, read by
/// [`falloff_or_preset`]), which is `{preset: smooth}`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FalloffOverride {
    /// A named method whose fields apply first: `paper` (the paper's, the default) or
    /// `smooth`; the other fields given here override it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// How many rings each border node grows: `paper` (default), `paper-literal`,
    /// `{fixed: N}`, or `geodesic` (the same reach measured along the surface).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rings: Option<Rings>,
    /// Factor on the number of rings (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub scale: Option<Located<f64>>,
    /// Cap on the number of rings (default 64; a warning when reached).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rings: Option<u32>,
    /// Transition curve (default `sine`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<Located<Curve>>,
    /// Refinement: `hausdorff` (default), `hausdorff-target`, `none`, or `smooth`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<Refine>,
    /// How strongly `refine: smooth` smooths (default 3; ≥ 0, 0 keeps the curve's
    /// weights). Other refinements ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub gamma: Option<Located<f64>>,
    /// Cap on how far the falloff reaches from the selection, with every `rings` rule:
    /// a length in model units, or `{relative: f}` for a fraction of the diameter D
    /// (default: no cap). The ring-counting rules count a ring as one mean edge length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_reach: Option<Located<MaxReach>>,
}

impl FalloffOverride {
    /// Whether this overrides nothing.
    pub fn is_empty(&self) -> bool {
        *self == FalloffOverride::default()
    }

    /// `base` with the preset's fields replaced, then the fields this sets.
    pub fn apply_to(&self, base: &Falloff) -> Falloff {
        let preset_applied = self.preset.map(|p| p.apply_to(base));
        let base = preset_applied.as_ref().unwrap_or(base);
        Falloff {
            rings: self.rings.unwrap_or(base.rings),
            scale: self.scale.as_ref().map_or(base.scale, |s| s.value),
            max_rings: self.max_rings.unwrap_or(base.max_rings),
            curve: self.curve.as_ref().map_or(base.curve, |c| c.value),
            refine: self.refine.unwrap_or(base.refine),
            gamma: self.gamma.as_ref().map_or(base.gamma, |g| g.value),
            max_reach: self.max_reach.as_ref().map_or(base.max_reach, |r| Some(r.value)),
        }
    }
}

/// Reads a [`FalloffOverride`] written as a map, or as a preset's name alone.
pub(crate) fn falloff_or_preset<'de, D: Deserializer<'de>>(deserializer: D) -> Result<FalloffOverride, D::Error> {
    struct FalloffVisitor;

    impl<'de> Visitor<'de> for FalloffVisitor {
        type Value = FalloffOverride;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a preset (paper, smooth) or falloff settings such as {rings: paper, curve: sine}")
        }

        fn visit_str<E: de::Error>(self, name: &str) -> Result<FalloffOverride, E> {
            let preset = match name {
                "paper" => Preset::Paper,
                "smooth" => Preset::Smooth,
                _ => return Err(E::unknown_variant(name, &PRESET_NAMES)),
            };
            Ok(FalloffOverride { preset: Some(preset), ..FalloffOverride::default() })
        }

        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<FalloffOverride, A::Error> {
            FalloffOverride::deserialize(de::value::MapAccessDeserializer::new(map))
        }
    }

    deserializer.deserialize_any(FalloffVisitor)
}

/// Writes a [`FalloffOverride`] that only names a preset as the name, else as a map.
pub(crate) fn serialize_falloff<S: Serializer>(falloff: &FalloffOverride, serializer: S) -> Result<S::Ok, S::Error> {
    match falloff.preset {
        Some(preset) if *falloff == (FalloffOverride { preset: Some(preset), ..FalloffOverride::default() }) => {
            preset.serialize(serializer)
        }
        _ => falloff.serialize(serializer),
    }
}

/// The schema of a falloff field: a preset's name, or the settings map.
pub(crate) fn falloff_schema(generator: &mut SchemaGenerator) -> Schema {
    let settings = generator.subschema_for::<FalloffOverride>();
    json_schema!({
        "description": "How regions grow: a preset (`paper`, the paper's method and the \
                        default; `smooth`, smoother and cheaper on most faces), or settings \
                        that override the inherited ones field by field.",
        "anyOf": [
            { "type": "string", "enum": PRESET_NAMES },
            settings
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn falloff(yaml: &str) -> FalloffOverride {
        serde_saphyr::from_str(yaml).unwrap_or_else(|e| panic!("{yaml}: {e}"))
    }

    #[test]
    fn every_option_parses() {
        let mix = |linear, sine, cosine, smoothstep| Curve::Mix(CurveMix { linear, sine, cosine, smoothstep });
        for (text, rings, curve, refine) in [
            ("rings: paper", Some(Rings::Paper), None, None),
            ("rings: paper-literal", Some(Rings::PaperLiteral), None, None),
            ("rings: {fixed: 3}", Some(Rings::Fixed(3)), None, None),
            ("rings: geodesic", Some(Rings::Geodesic), None, None),
            ("curve: linear", None, Some(Curve::Linear), None),
            ("curve: sine", None, Some(Curve::Sine), None),
            ("curve: cosine", None, Some(Curve::Cosine), None),
            ("curve: smoothstep", None, Some(Curve::Smoothstep), None),
            ("curve: {linear: 0.25, sine: 0.75}", None, Some(mix(0.25, 0.75, 0.0, 0.0)), None),
            ("curve: {smoothstep: 2}", None, Some(mix(0.0, 0.0, 0.0, 2.0)), None),
            ("refine: hausdorff", None, None, Some(Refine::Hausdorff)),
            ("refine: hausdorff-target", None, None, Some(Refine::HausdorffTarget)),
            ("refine: none", None, None, Some(Refine::None)),
            ("refine: smooth", None, None, Some(Refine::Smooth)),
        ] {
            let parsed = falloff(text);
            assert_eq!(parsed.rings, rings, "{text}");
            assert_eq!(parsed.curve.map(|c| c.value), curve, "{text}");
            assert_eq!(parsed.refine, refine, "{text}");
        }
        let parsed = falloff("scale: 1.5\nmax_rings: 12\ngamma: 2");
        assert_eq!(parsed.scale.map(|s| s.value), Some(1.5));
        assert_eq!(parsed.max_rings, Some(12));
        assert_eq!(parsed.gamma.map(|g| g.value), Some(2.0));
        for (text, want) in [
            ("max_reach: 0.05", MaxReach::Model(0.05)),
            ("max_reach: 2", MaxReach::Model(2.0)),
            ("max_reach: {relative: 0.1}", MaxReach::Relative(0.1)),
        ] {
            assert_eq!(falloff(text).max_reach.map(|r| r.value), Some(want), "{text}");
            let json = serde_json::to_string(&falloff(text)).unwrap();
            let back: FalloffOverride = serde_json::from_str(&json).unwrap();
            assert_eq!(back.max_reach.map(|r| r.value), Some(want), "{json}");
        }
    }

    #[test]
    fn misspelt_options_are_rejected() {
        for (text, needle) in [
            ("rings: papper", "unknown variant `papper`"),
            ("rings: fixed", "fixed"),
            ("rings: {fixed: -1}", "-1"),
            ("curve: sin", "unknown variant `sin`"),
            ("curve: {linear: 1, sin: 1}", "unknown field `sin`"),
            ("refine: hausdorf", "unknown variant `hausdorf`"),
            ("ring: paper", "unknown field `ring`"),
            ("max_reach: {relativ: 0.1}", "unknown field `relativ`"),
            ("max_reach: near", "a length in model units"),
        ] {
            let err = serde_saphyr::from_str::<FalloffOverride>(text).expect_err(text);
            assert!(err.to_string().contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn overrides_merge_field_by_field() {
        let defaults = falloff("rings: {fixed: 4}\ncurve: sine\nscale: 2").apply_to(&Falloff::default());
        assert_eq!(
            defaults,
            Falloff {
                rings: Rings::Fixed(4),
                scale: 2.0,
                max_rings: 64,
                curve: Curve::Sine,
                refine: Refine::Hausdorff,
                gamma: 3.0,
                max_reach: None,
            }
        );
        for (text, expected) in [
            ("{}", defaults),
            ("curve: linear", Falloff { curve: Curve::Linear, ..defaults }),
            ("refine: none\nmax_rings: 3", Falloff { refine: Refine::None, max_rings: 3, ..defaults }),
            ("rings: paper", Falloff { rings: Rings::Paper, ..defaults }),
            ("scale: 0.5", Falloff { scale: 0.5, ..defaults }),
            ("refine: smooth\ngamma: 1.5", Falloff { refine: Refine::Smooth, gamma: 1.5, ..defaults }),
        ] {
            assert_eq!(falloff(text).apply_to(&defaults), expected, "{text}");
        }
        assert!(falloff("{}").is_empty());
        assert!(!falloff("scale: 1").is_empty());
    }

    #[derive(Debug, Deserialize, Serialize)]
    struct Holder {
        #[serde(deserialize_with = "falloff_or_preset", serialize_with = "serialize_falloff")]
        falloff: FalloffOverride,
    }

    #[test]
    fn presets_are_one_word() {
        let base = Falloff { scale: 0.5, max_reach: Some(MaxReach::Model(0.02)), ..Falloff::default() };
        let smooth = Falloff {
            rings: Rings::Paper,
            curve: Curve::Mix(CurveMix { sine: 0.55, smoothstep: 0.45, ..CurveMix::default() }),
            refine: Refine::Smooth,
            gamma: 3.0,
            ..base
        };
        let paper = Falloff { rings: Rings::Paper, curve: Curve::Sine, refine: Refine::Hausdorff, ..base };
        let with_cosine = Falloff { curve: Curve::Cosine, ..base };
        // (text, merged over `with_cosine`, serialized back)
        for (text, want, back) in [
            ("falloff: smooth", smooth, r#"{"falloff":"smooth"}"#),
            ("falloff: paper", paper, r#"{"falloff":"paper"}"#),
            ("falloff: {preset: smooth}", smooth, r#"{"falloff":"smooth"}"#),
            (
                "falloff: {preset: smooth, gamma: 1}",
                Falloff { gamma: 1.0, ..smooth },
                r#"{"falloff":{"preset":"smooth","gamma":1.0}}"#,
            ),
            (
                "falloff: {curve: linear}",
                Falloff { curve: Curve::Linear, ..with_cosine },
                r#"{"falloff":{"curve":"linear"}}"#,
            ),
        ] {
            let holder: Holder = serde_saphyr::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(holder.falloff.apply_to(&with_cosine), want, "{text}");
            assert_eq!(serde_json::to_string(&holder).unwrap(), back, "{text}");
        }
        // Presets say how, not how far: scale and max_reach survive them.
        assert_eq!(Preset::Smooth.apply_to(&base).scale, 0.5);
        let err = serde_saphyr::from_str::<Holder>("falloff: smoth").expect_err("misspelt preset");
        assert!(err.to_string().contains("unknown variant `smoth`"), "{err}");
        let err = serde_saphyr::from_str::<Holder>("falloff: {preset: smoth}").expect_err("misspelt preset");
        assert!(err.to_string().contains("unknown variant `smoth`"), "{err}");
    }

    #[test]
    fn curve_coefficients_sum_to_one() {
        let mix: Curve = serde_saphyr::from_str("{linear: 1, sine: 3}").unwrap();
        assert_eq!(mix.coefficients(), [0.25, 0.75, 0.0, 0.0]);
        assert_eq!(Curve::Cosine.coefficients(), [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(Curve::Mix(CurveMix::default()).coefficients(), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(serde_json::to_string(&mix).unwrap(), r#"{"linear":1.0,"sine":3.0}"#);
        assert_eq!(serde_json::to_string(&Curve::Smoothstep).unwrap(), r#""smoothstep""#);
    }
}
