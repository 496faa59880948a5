//! Expressions — what a recipe morphs from (`base`) and toward (`target`) — and the
//! name-or-index references to glTF objects.
//!
//! An [`Expression`] is written as a target name (`jawOpen`), an index (`"#3"`, quoted:
//! an unquoted `#` starts a YAML comment), a VRM expression (`vrm:Joy`, `vrm:happy`),
//! `neutral`, or a weighted mix of these (`{mouthSmile: 0.8, jawOpen: 0.2}`). The shape is checked here while reading; that a
//! mix has terms and finite weights is checked by [`Recipe::validate`](super::Recipe::validate),
//! which knows where the expression was written; whether a name exists in the asset is
//! for the mesh model to say.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use super::error::HINT_SEPARATOR;

/// The word that names the neutral (base) mesh, reserved in expressions.
pub const NEUTRAL: &str = "neutral";

/// The prefix of a VRM expression in an expression (`vrm:Joy`), reserved in target names.
pub const VRM_PREFIX: &str = "vrm:";

/// One existing morph target of the mesh, by name or by index.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum TargetRef {
    /// The target named so in `mesh.extras.targetNames` (or the first primitive's).
    Name(String),
    /// The target at this index of the mesh's targets, written `"#3"`.
    Index(usize),
    /// A VRM expression by its name or preset, written `vrm:Joy` or `vrm:happy`: on
    /// each mesh, the weighted mix of the targets it binds there (neutral where it binds
    /// none).
    Vrm(String),
}

impl fmt::Display for TargetRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TargetRef::Name(name) => f.write_str(name),
            TargetRef::Index(index) => write!(f, "#{index}"),
            TargetRef::Vrm(name) => write!(f, "{VRM_PREFIX}{name}"),
        }
    }
}

/// A shape of the mesh: its neutral positions plus a weighted sum of target displacements.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Expression {
    /// The mesh's own positions, with no target applied.
    #[default]
    Neutral,
    /// One target at weight 1.
    Target(TargetRef),
    /// Several targets at their weights: neutral + Σ weight·displacement. Weights are
    /// used as written (not normalised), like glTF morph weights, and may be negative.
    Mix(Vec<MixTerm>),
}

/// One term of a mix.
#[derive(Debug, Clone, PartialEq)]
pub struct MixTerm {
    /// The target.
    pub target: TargetRef,
    /// Its weight.
    pub weight: f64,
}

impl Expression {
    /// The (target, weight) terms whose displacements add up to this expression:
    /// none for `neutral`, one at weight 1 for a single target.
    pub fn terms(&self) -> Vec<(&TargetRef, f64)> {
        match self {
            Expression::Neutral => Vec::new(),
            Expression::Target(target) => vec![(target, 1.0)],
            Expression::Mix(terms) => terms.iter().map(|t| (&t.target, t.weight)).collect(),
        }
    }
}

impl fmt::Display for Expression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expression::Neutral => f.write_str(NEUTRAL),
            Expression::Target(target) => target.fmt(f),
            Expression::Mix(terms) => {
                f.write_str("{")?;
                for (i, term) in terms.iter().enumerate() {
                    let separator = if i == 0 { "" } else { ", " };
                    write!(f, "{separator}{}: {}", term.target, term.weight)?;
                }
                f.write_str("}")
            }
        }
    }
}

/// What a single word of an expression means.
enum Word {
    Neutral,
    Target(TargetRef),
}

/// Reads `neutral`, `#3` or a name; the error text is `what — how to fix`.
fn parse_word(word: &str) -> Result<Word, String> {
    if word == NEUTRAL {
        return Ok(Word::Neutral);
    }
    if let Some(digits) = word.strip_prefix('#') {
        return match digits.parse::<usize>() {
            Ok(index) if digits.bytes().all(|b| b.is_ascii_digit()) => Ok(Word::Target(TargetRef::Index(index))),
            _ => Err(format!(
                "`{word}` is not a target index{HINT_SEPARATOR}write `#` and the index in \
                 digits, quoted: \"#3\""
            )),
        };
    }
    if let Some(name) = word.strip_prefix(VRM_PREFIX) {
        if name.trim().is_empty() {
            return Err(format!(
                "`{word}` names no VRM expression{HINT_SEPARATOR}write the expression's name or preset \
                 after `vrm:`, e.g. `vrm:Joy` or `vrm:happy`"
            ));
        }
        return Ok(Word::Target(TargetRef::Vrm(name.to_owned())));
    }
    if word.trim().is_empty() {
        return Err(format!("an empty target name{HINT_SEPARATOR}write the target's name, \"#index\" or `neutral`"));
    }
    Ok(Word::Target(TargetRef::Name(word.to_owned())))
}

const EXPECTING: &str = "an expression: a target name, \"#index\", `neutral`, or a mix such as {jawOpen: 0.5}";

impl<'de> Deserialize<'de> for Expression {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(ExpressionVisitor)
    }
}

struct ExpressionVisitor;

impl<'de> Visitor<'de> for ExpressionVisitor {
    type Value = Expression;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(EXPECTING)
    }

    fn visit_str<E: de::Error>(self, word: &str) -> Result<Expression, E> {
        match parse_word(word).map_err(E::custom)? {
            Word::Neutral => Ok(Expression::Neutral),
            Word::Target(target) => Ok(Expression::Target(target)),
        }
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Expression, A::Error> {
        let mut terms: Vec<MixTerm> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            let target = match parse_word(&key).map_err(de::Error::custom)? {
                Word::Target(target) => target,
                Word::Neutral => {
                    return Err(de::Error::custom(format!(
                        "`neutral` cannot be a term of a mix{HINT_SEPARATOR}its displacement \
                         is zero: remove it (mix weights are not normalised)"
                    )))
                }
            };
            if terms.iter().any(|t| t.target == target) {
                // YAML rejects duplicate keys itself; JSON leaves it to us.
                return Err(de::Error::custom(format!(
                    "`{target}` appears twice in this mix{HINT_SEPARATOR}add the weights up \
                     into one term"
                )));
            }
            let weight = map.next_value::<f64>()?;
            terms.push(MixTerm { target, weight });
        }
        Ok(Expression::Mix(terms))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, _seq: A) -> Result<Expression, A::Error> {
        Err(de::Error::custom(format!(
            "a list is not an expression{HINT_SEPARATOR}name one target (`jawOpen`), or mix \
             several with weights: {{jawOpen: 0.5, mouthSmile: 0.5}}"
        )))
    }

    fn visit_unit<E: de::Error>(self) -> Result<Expression, E> {
        Err(E::custom(format!(
            "an empty expression{HINT_SEPARATOR}write a target name, `neutral`, or an index \
             in quotes (\"#3\": an unquoted `#` starts a YAML comment)"
        )))
    }

    fn visit_none<E: de::Error>(self) -> Result<Expression, E> {
        self.visit_unit()
    }

    fn visit_u64<E: de::Error>(self, index: u64) -> Result<Expression, E> {
        Err(E::custom(format!(
            "a number is not an expression{HINT_SEPARATOR}write \"#{index}\" (quoted) for the \
             target at index {index}, or '{index}' for a target named so"
        )))
    }

    fn visit_i64<E: de::Error>(self, value: i64) -> Result<Expression, E> {
        match u64::try_from(value) {
            Ok(index) => self.visit_u64(index),
            Err(_) => Err(E::invalid_type(de::Unexpected::Signed(value), &EXPECTING)),
        }
    }
}

impl Serialize for TargetRef {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            TargetRef::Name(name) => serializer.serialize_str(name),
            TargetRef::Index(_) | TargetRef::Vrm(_) => serializer.collect_str(self),
        }
    }
}

impl Serialize for Expression {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Expression::Neutral => serializer.serialize_str(NEUTRAL),
            Expression::Target(target) => target.serialize(serializer),
            Expression::Mix(terms) => {
                let mut map = serializer.serialize_map(Some(terms.len()))?;
                for term in terms {
                    map.serialize_entry(&term.target, &term.weight)?;
                }
                map.end()
            }
        }
    }
}

impl JsonSchema for Expression {
    fn schema_name() -> Cow<'static, str> {
        "Expression".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "A shape of the mesh. A target name, \"#index\" (quoted), \
                            `vrm:NAME` (a VRM expression by name or preset, as the mix of its \
                            binds), `neutral` (the mesh without targets), or a weighted mix of \
                            these {name: weight} meaning neutral + Σ weight·displacement.",
            "anyOf": [
                {
                    "type": "string",
                    "minLength": 1,
                    "description": "A target name, \"#index\", `vrm:NAME`, or `neutral`."
                },
                {
                    "type": "object",
                    "minProperties": 1,
                    "additionalProperties": { "type": "number" },
                    "description": "A weighted mix, e.g. {mouthSmile: 0.8, jawOpen: 0.2} or {vrm:Joy: 0.5}."
                }
            ]
        })
    }
}

/// A glTF object (mesh, material) by its `name` or by its index in the asset's array.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum NameOrIndex {
    /// The object whose `name` is this.
    Name(String),
    /// The object at this index.
    Index(usize),
}

impl fmt::Display for NameOrIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NameOrIndex::Name(name) => write!(f, "`{name}`"),
            NameOrIndex::Index(index) => write!(f, "#{index}"),
        }
    }
}

impl<'de> Deserialize<'de> for NameOrIndex {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct NameOrIndexVisitor;

        impl Visitor<'_> for NameOrIndexVisitor {
            type Value = NameOrIndex;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a name or an index (a non-negative integer)")
            }

            fn visit_str<E: de::Error>(self, name: &str) -> Result<NameOrIndex, E> {
                Ok(NameOrIndex::Name(name.to_owned()))
            }

            fn visit_u64<E: de::Error>(self, index: u64) -> Result<NameOrIndex, E> {
                usize::try_from(index)
                    .map(NameOrIndex::Index)
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(index), &self))
            }

            fn visit_i64<E: de::Error>(self, value: i64) -> Result<NameOrIndex, E> {
                match u64::try_from(value) {
                    Ok(index) => self.visit_u64(index),
                    Err(_) => Err(E::invalid_value(de::Unexpected::Signed(value), &self)),
                }
            }
        }

        deserializer.deserialize_any(NameOrIndexVisitor)
    }
}

impl Serialize for NameOrIndex {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            NameOrIndex::Name(name) => serializer.serialize_str(name),
            NameOrIndex::Index(index) => serializer.serialize_u64(*index as u64),
        }
    }
}

impl JsonSchema for NameOrIndex {
    fn schema_name() -> Cow<'static, str> {
        "NameOrIndex".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "A glTF object by its `name`, or by its index in the asset.",
            "anyOf": [
                { "type": "string", "minLength": 1 },
                { "type": "integer", "minimum": 0 }
            ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(n: &str) -> TargetRef {
        TargetRef::Name(n.to_owned())
    }

    fn yaml(text: &str) -> Result<Expression, String> {
        serde_saphyr::from_str::<Expression>(text).map_err(|e| e.to_string())
    }

    #[test]
    fn expressions_in_every_form() {
        let mix = |terms: &[(TargetRef, f64)]| {
            Expression::Mix(
                terms.iter().map(|(target, weight)| MixTerm { target: target.clone(), weight: *weight }).collect(),
            )
        };
        for (text, expected) in [
            ("jawOpen", Expression::Target(name("jawOpen"))),
            ("'mouth smile'", Expression::Target(name("mouth smile"))),
            ("\"#3\"", Expression::Target(TargetRef::Index(3))),
            ("neutral", Expression::Neutral),
            ("Neutral", Expression::Target(name("Neutral"))),
            ("{mouthSmile: 0.8, jawOpen: 0.2}", mix(&[(name("mouthSmile"), 0.8), (name("jawOpen"), 0.2)])),
            ("{\"#0\": 1, b: -0.5}", mix(&[(TargetRef::Index(0), 1.0), (name("b"), -0.5)])),
            ("vrm:Joy", Expression::Target(TargetRef::Vrm("Joy".into()))),
            ("'vrm:blink_l'", Expression::Target(TargetRef::Vrm("blink_l".into()))),
            ("{vrm:Angry: 0.5, jawOpen: 1}", mix(&[(TargetRef::Vrm("Angry".into()), 0.5), (name("jawOpen"), 1.0)])),
            ("{}", Expression::Mix(Vec::new())),
        ] {
            assert_eq!(yaml(text), Ok(expected.clone()), "{text}");
            // The same through JSON, and through our own serialization.
            let json = serde_json::to_string(&expected).unwrap();
            assert_eq!(serde_json::from_str::<Expression>(&json).unwrap(), expected, "{json}");
        }
    }

    #[test]
    fn expressions_that_are_not() {
        for (text, needle) in [
            ("[jawOpen, smile]", "a list is not an expression"),
            ("3", "write \"#3\" (quoted)"),
            ("\"#x\"", "`#x` is not a target index"),
            ("\"#-1\"", "`#-1` is not a target index"),
            ("\"#+1\"", "`#+1` is not a target index"),
            ("''", "an empty target name"),
            ("'vrm:'", "`vrm:` names no VRM expression"),
            ("'vrm: '", "`vrm: ` names no VRM expression"),
            ("~", "an unquoted `#` starts a YAML comment"),
            ("{neutral: 1}", "`neutral` cannot be a term of a mix"),
            ("{a: x}", "invalid"),
            ("true", "expected an expression"),
        ] {
            let err = yaml(text).expect_err(text);
            assert!(err.contains(needle), "{text}: {err}");
        }
        let err = serde_json::from_str::<Expression>(r#"{"a": 1, "a": 2}"#).unwrap_err();
        assert!(err.to_string().contains("`a` appears twice"), "{err}");
    }

    #[test]
    fn terms_and_display() {
        let e = yaml("{a: 0.5, \"#2\": 0.25}").unwrap();
        assert_eq!(e.terms(), vec![(&name("a"), 0.5), (&TargetRef::Index(2), 0.25)]);
        assert_eq!(e.to_string(), "{a: 0.5, #2: 0.25}");
        assert_eq!(yaml("{vrm:happy: 1}").unwrap().to_string(), "{vrm:happy: 1}");
        assert_eq!(Expression::Neutral.terms(), vec![]);
        assert_eq!(yaml("x").unwrap().terms(), vec![(&name("x"), 1.0)]);
    }

    #[test]
    fn names_or_indices() {
        for (text, expected) in [
            ("Head", Ok(NameOrIndex::Name("Head".into()))),
            ("0", Ok(NameOrIndex::Index(0))),
            ("'0'", Ok(NameOrIndex::Name("0".into()))),
            ("-1", Err(())),
            ("[1]", Err(())),
        ] {
            let parsed = serde_saphyr::from_str::<NameOrIndex>(text).map_err(|_| ());
            assert_eq!(parsed, expected, "{text}");
        }
    }
}
