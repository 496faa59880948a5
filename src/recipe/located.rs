//! Recipe values that remember where in the recipe text they were written.
//!
//! [`Located<T>`] wraps the fields that semantic errors point at (names, references,
//! expressions, radii, normals…) so that [`Recipe::validate`](super::Recipe::validate)
//! can say `recipe.yaml:12:9: …` long after parsing. The position comes from
//! serde-saphyr's `Spanned<T>` when the recipe is read as YAML (or as JSON re-read
//! through the YAML reader, see [`parse_recipe`](super::parse_recipe)); any other
//! deserializer, and values built in code, carry no position. A `Located<T>` serializes,
//! compares and describes itself in the JSON Schema exactly as a bare `T` does: the
//! position is provenance, not data.

use std::borrow::Cow;
use std::fmt;
use std::ops::{Deref, DerefMut};

use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A 1-based line and column in the recipe text.
///
/// Columns count characters (Unicode scalar values) for YAML, as serde-saphyr does;
/// serde_json's syntax errors count bytes, which is the same for ASCII recipes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Position {
    /// 1-based line number.
    pub line: u32,
    /// 1-based column number.
    pub column: u32,
}

impl fmt::Display for Position {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

impl Position {
    /// Converts serde-saphyr's location, whose line 0 means "unknown".
    pub(crate) fn from_saphyr(location: serde_saphyr::Location) -> Option<Position> {
        let clamp = |n: u64| u32::try_from(n).unwrap_or(u32::MAX);
        (location.line() > 0).then(|| Position { line: clamp(location.line()), column: clamp(location.column()) })
    }
}

/// A value with the position of the YAML node it was read from.
///
/// Dereferences to the value. Equality, hashing of the value, serialization and the JSON
/// Schema ignore the position, so a recipe read from YAML equals the same recipe read
/// from JSON or built in code.
#[derive(Debug, Clone, Default)]
pub struct Located<T> {
    /// The value as written.
    pub value: T,
    /// Where the value was written (for an alias, where the alias was used); `None`
    /// when unknown.
    pub position: Option<Position>,
}

impl<T> Located<T> {
    /// A value with no known position (built in code, not read from a recipe).
    pub const fn new(value: T) -> Self {
        Located { value, position: None }
    }

    /// A value read at `position`.
    pub const fn at(value: T, position: Option<Position>) -> Self {
        Located { value, position }
    }
}

impl<T> From<T> for Located<T> {
    fn from(value: T) -> Self {
        Located::new(value)
    }
}

impl<T> Deref for Located<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T> DerefMut for Located<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.value
    }
}

impl<T: PartialEq> PartialEq for Located<T> {
    fn eq(&self, other: &Self) -> bool {
        self.value == other.value
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Located<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        // serde-saphyr recognises `Spanned` and hands it the node's location; other
        // deserializers (serde_json) reach its plain-value fallback, which reports
        // line 0, i.e. "unknown".
        let spanned = serde_saphyr::Spanned::<T>::deserialize(deserializer)?;
        Ok(Located { value: spanned.value, position: Position::from_saphyr(spanned.referenced) })
    }
}

impl<T: Serialize> Serialize for Located<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.value.serialize(serializer)
    }
}

impl<T: JsonSchema> JsonSchema for Located<T> {
    fn inline_schema() -> bool {
        T::inline_schema()
    }

    fn schema_name() -> Cow<'static, str> {
        T::schema_name()
    }

    // The same id as `T`, so that `T` and `Located<T>` share one definition.
    fn schema_id() -> Cow<'static, str> {
        T::schema_id()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        T::json_schema(generator)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct Doc {
        a: Located<u32>,
        b: Located<String>,
        c: Option<Located<Vec<f64>>>,
    }

    #[test]
    fn yaml_values_carry_their_position() {
        let doc: Doc = serde_saphyr::from_str("a: 5\nb:   hello\nc: [1, 2]\n").unwrap();
        let at = |line, column| Some(Position { line, column });
        assert_eq!((doc.a.value, doc.a.position), (5, at(1, 4)));
        assert_eq!((doc.b.as_str(), doc.b.position), ("hello", at(2, 6)));
        let c = doc.c.unwrap();
        assert_eq!((c.value.clone(), c.position), (vec![1.0, 2.0], at(3, 4)));
    }

    #[test]
    fn json_values_have_no_position_but_the_same_value() {
        let doc: Doc = serde_json::from_str(r#"{"a": 5, "b": "hello", "c": [1, 2]}"#).unwrap();
        assert_eq!((doc.a.value, doc.a.position), (5, None));
        assert_eq!(doc.b.value, "hello");
        assert_eq!(doc.c.map(|c| c.value), Some(vec![1.0, 2.0]));
    }

    #[test]
    fn equality_and_serialization_ignore_the_position() {
        let here = Located::at(3u32, Some(Position { line: 1, column: 2 }));
        assert_eq!(here, Located::new(3));
        assert_ne!(here, Located::new(4));
        assert_eq!(serde_json::to_string(&here).unwrap(), "3");
        assert_eq!(Position { line: 7, column: 9 }.to_string(), "7:9");
    }
}
