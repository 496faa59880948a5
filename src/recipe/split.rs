//! The top-level `splits:` list: symmetric targets cut into left and right halves
//! (docs/recipe.md, "Splits"). The shapes and their checks; what a split computes is
//! [`crate::face::split`]'s business.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};

use super::error::{RecipeError, RecipeErrorKind};
use super::located::Located;

/// The word that splits every two-sided target of the mesh.
pub const ALL_SYMMETRIC: &str = "all_symmetric";

/// One `splits:` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Split {
    /// The existing targets to split, by name, or `all_symmetric`: every named target
    /// of the mesh that moves both halves of the face.
    pub targets: Located<SplitTargets>,
    /// Width of the transition band across the mid-plane, in face units (the
    /// eye-to-mouth height); > 0. Default 0.1.
    #[serde(default = "default_width")]
    #[schemars(range(min = 0))]
    pub width: Located<f64>,
    /// The new targets' names: `{target}` is the split target's name, `{side}` one of
    /// `sides`. Default `"{target}{side}"`.
    #[serde(default = "default_name")]
    pub name: Located<String>,
    /// How `{side}` is spelled for the character's left and right halves. Default
    /// `[Left, Right]`.
    #[serde(default = "default_sides")]
    pub sides: Located<[String; 2]>,
}

fn default_width() -> Located<f64> {
    Located::new(0.1)
}

fn default_name() -> Located<String> {
    Located::new("{target}{side}".to_owned())
}

fn default_sides() -> Located<[String; 2]> {
    Located::new(["Left".to_owned(), "Right".to_owned()])
}

impl Split {
    /// The name of `target`'s half on side `side` (0 left, 1 right).
    pub fn name_of(&self, target: &str, side: usize) -> String {
        self.name.replace("{target}", target).replace("{side}", &self.sides[side.min(1)])
    }

    /// The checks that need no asset: a width > 0, a name template with `{side}` (and
    /// `{target}` unless it splits exactly one target), two different side spellings.
    pub(super) fn validate(&self, index: usize, source: &str) -> Result<(), RecipeError> {
        let context = format!("splits[{index}]");
        let fail = |position, message: String, hint: &str| {
            Err(RecipeError::new(RecipeErrorKind::Value, source, position, format!("{context}: {message}"))
                .with_hint(hint))
        };
        let width = &self.width;
        if !(width.is_finite() && width.value > 0.0) {
            return fail(
                width.position,
                format!("width {} is not allowed", width.value),
                "a width is a number > 0, in face units (0.1 is a tenth of the eye-to-mouth height)",
            );
        }
        if !self.name.contains("{side}") {
            return fail(
                self.name.position,
                format!("name `{}` has no `{{side}}`", self.name.value),
                "both halves would get one name: write e.g. `{target}{side}`",
            );
        }
        let one = matches!(&self.targets.value, SplitTargets::List(list) if list.len() == 1);
        if !one && !self.name.contains("{target}") {
            return fail(
                self.name.position,
                format!("name `{}` has no `{{target}}`", self.name.value),
                "every target would get one name: write e.g. `{target}{side}`",
            );
        }
        if self.sides[0] == self.sides[1] {
            return fail(self.sides.position, "the two sides are spelled alike".into(), "e.g. `sides: [_L, _R]`");
        }
        if let SplitTargets::List(list) = &self.targets.value {
            if list.is_empty() {
                return fail(
                    self.targets.position,
                    "no target to split".into(),
                    "list targets, or write `targets: all_symmetric`",
                );
            }
        }
        Ok(())
    }
}

/// What a split entry splits.
#[derive(Debug, Clone, PartialEq)]
pub enum SplitTargets {
    /// Every two-sided named target of the mesh, in the mesh's order.
    AllSymmetric,
    /// These targets, in this order.
    List(Vec<Located<String>>),
}

impl<'de> Deserialize<'de> for SplitTargets {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TargetsVisitor;
        impl<'de> Visitor<'de> for TargetsVisitor {
            type Value = SplitTargets;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a list of target names or `all_symmetric`")
            }
            fn visit_str<E: de::Error>(self, word: &str) -> Result<SplitTargets, E> {
                if word == ALL_SYMMETRIC {
                    Ok(SplitTargets::AllSymmetric)
                } else {
                    Err(E::custom(format!("`{word}` is not a list of targets; write `[{word}]` or `all_symmetric`")))
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SplitTargets, A::Error> {
                let mut list = Vec::new();
                while let Some(name) = seq.next_element::<Located<String>>()? {
                    list.push(name);
                }
                Ok(SplitTargets::List(list))
            }
        }
        deserializer.deserialize_any(TargetsVisitor)
    }
}

impl Serialize for SplitTargets {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            SplitTargets::AllSymmetric => serializer.serialize_str(ALL_SYMMETRIC),
            SplitTargets::List(list) => list.serialize(serializer),
        }
    }
}

impl JsonSchema for SplitTargets {
    fn schema_name() -> Cow<'static, str> {
        "SplitTargets".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Target names to split, or `all_symmetric`.",
            "anyOf": [
                { "const": ALL_SYMMETRIC },
                { "type": "array", "items": { "type": "string", "minLength": 1 } }
            ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_parse_and_name_their_halves() {
        let s: Split = serde_saphyr::from_str("{targets: [jawOpen], width: 0.2}").unwrap();
        assert_eq!((s.name_of("jawOpen", 0), s.name_of("jawOpen", 1)), ("jawOpenLeft".into(), "jawOpenRight".into()));
        let s: Split =
            serde_saphyr::from_str("{targets: all_symmetric, name: 'x_{target}{side}', sides: [_L, _R]}").unwrap();
        assert_eq!((s.targets.value.clone(), s.name_of("a", 1)), (SplitTargets::AllSymmetric, "x_a_R".into()));
        for (text, needle) in [
            ("{targets: [a, b], name: '{side}'}", "no `{target}`"),
            ("{targets: [a], name: 'a'}", "no `{side}`"),
            ("{targets: [a], width: 0}", "width 0"),
            ("{targets: [a], sides: [L, L]}", "alike"),
            ("{targets: []}", "no target"),
        ] {
            let s: Split = serde_saphyr::from_str(text).unwrap();
            let err = s.validate(0, "r.yaml").expect_err(text).to_string();
            assert!(err.contains(needle), "{text}: {err}");
        }
        assert!(serde_saphyr::from_str::<Split>("{targets: jawOpen}").is_err());
    }
}
