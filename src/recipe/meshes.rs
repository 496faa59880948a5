//! The recipe's `mesh:` — one mesh or a list of meshes, each by name or index — for
//! characters whose face is split over several meshes that carry the same target names
//! (head, teeth, eyes).
//!
//! Written as one value (`mesh: Head`, `mesh: 0`) or a list (`mesh: [Head, Teeth, 2]`);
//! either way it reads as a non-empty list. Whether the meshes exist is for the asset to
//! say.

use std::borrow::Cow;
use std::fmt;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};

use super::expr::NameOrIndex;

/// The meshes a recipe names under `mesh:`, in the order written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshChoice {
    /// The meshes; empty only when the recipe wrote `mesh: []` (which validation refuses).
    pub meshes: Vec<NameOrIndex>,
    /// Whether it was written as a list (and so is written back as one).
    pub list: bool,
}

impl fmt::Display for MeshChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = self.meshes.iter().map(ToString::to_string).collect();
        f.write_str(&parts.join(", "))
    }
}

impl<'de> Deserialize<'de> for MeshChoice {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MeshChoiceVisitor;

        impl<'de> Visitor<'de> for MeshChoiceVisitor {
            type Value = MeshChoice;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a mesh name or index, or a list of them")
            }

            fn visit_str<E: de::Error>(self, name: &str) -> Result<MeshChoice, E> {
                Ok(MeshChoice { meshes: vec![NameOrIndex::Name(name.to_owned())], list: false })
            }

            fn visit_u64<E: de::Error>(self, index: u64) -> Result<MeshChoice, E> {
                let index =
                    usize::try_from(index).map_err(|_| E::invalid_value(de::Unexpected::Unsigned(index), &self))?;
                Ok(MeshChoice { meshes: vec![NameOrIndex::Index(index)], list: false })
            }

            fn visit_i64<E: de::Error>(self, value: i64) -> Result<MeshChoice, E> {
                match u64::try_from(value) {
                    Ok(index) => self.visit_u64(index),
                    Err(_) => Err(E::invalid_value(de::Unexpected::Signed(value), &self)),
                }
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<MeshChoice, A::Error> {
                let mut meshes = Vec::new();
                while let Some(mesh) = seq.next_element::<NameOrIndex>()? {
                    meshes.push(mesh);
                }
                Ok(MeshChoice { meshes, list: true })
            }
        }

        deserializer.deserialize_any(MeshChoiceVisitor)
    }
}

impl Serialize for MeshChoice {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match (self.list, self.meshes.as_slice()) {
            (false, [one]) => one.serialize(serializer),
            _ => {
                let mut seq = serializer.serialize_seq(Some(self.meshes.len()))?;
                for mesh in &self.meshes {
                    seq.serialize_element(mesh)?;
                }
                seq.end()
            }
        }
    }
}

impl JsonSchema for MeshChoice {
    fn schema_name() -> Cow<'static, str> {
        "MeshChoice".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let one = generator.subschema_for::<NameOrIndex>();
        json_schema!({
            "description": "One mesh by name or index, or a list of them (a character whose \
                            head, teeth and eyes are separate meshes with the same target names).",
            "anyOf": [ one, { "type": "array", "minItems": 1, "items": one } ]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_mesh_or_a_list() {
        for (text, meshes, list) in [
            ("Head", vec![NameOrIndex::Name("Head".into())], false),
            ("2", vec![NameOrIndex::Index(2)], false),
            ("[Head, 1]", vec![NameOrIndex::Name("Head".into()), NameOrIndex::Index(1)], true),
            ("[]", vec![], true),
        ] {
            let choice: MeshChoice = serde_saphyr::from_str(text).unwrap();
            assert_eq!(choice, MeshChoice { meshes, list }, "{text}");
            let again: MeshChoice = serde_saphyr::from_str(&serde_saphyr::to_string(&choice).unwrap()).unwrap();
            assert_eq!(again, choice, "{text}");
        }
        assert!(serde_saphyr::from_str::<MeshChoice>("-1").is_err());
        assert!(serde_saphyr::from_str::<MeshChoice>("{ a: 1 }").is_err());
    }
}
