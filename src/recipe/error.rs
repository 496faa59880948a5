//! The recipe's one error type, and the "did you mean" machinery behind its hints.
//!
//! Every failure of [`parse_recipe`](super::parse_recipe) and
//! [`Recipe::validate`](super::Recipe::validate) is a [`RecipeError`] that displays as
//! `source:line:column: what — how to fix` (the position is left out when unknown, the
//! hint when there is nothing useful to say). YAML and JSON reader errors are converted
//! here: their position is kept, and for an unknown field, selector or option the hint
//! names the closest expected name (Levenshtein distance ≤ 2, computed from the names
//! serde lists as expected). This file reads no recipe itself.

use std::fmt;

use super::located::Position;

/// What kind of mistake a [`RecipeError`] reports. More kinds may be added.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RecipeErrorKind {
    /// The text is not well-formed YAML or JSON.
    Syntax,
    /// Well-formed YAML or JSON without the recipe's shape: an unknown or missing field,
    /// an unknown selector or option name, a value of the wrong type.
    Shape,
    /// `version` is missing or names a version this build does not read.
    Version,
    /// A value outside its range: a negative radius, a zero normal, a box whose `min`
    /// exceeds its `max`, a negative strength, an empty list…
    Value,
    /// A name that refers to nothing or is defined twice, or a cycle of `region:`
    /// references.
    Reference,
    /// The text exceeds a resource limit: size, nesting depth, or YAML alias expansion.
    Limit,
}

/// A recipe that cannot be used, with where it went wrong and how to fix it.
///
/// Displays as `source_name:line:column: message — hint`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecipeError {
    kind: RecipeErrorKind,
    source_name: String,
    position: Option<Position>,
    message: String,
    hint: Option<String>,
}

impl std::error::Error for RecipeError {}

impl fmt::Display for RecipeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source_name)?;
        if let Some(position) = self.position {
            write!(f, ":{position}")?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(hint) = &self.hint {
            write!(f, " — {hint}")?;
        }
        Ok(())
    }
}

/// The separator between "what" and "how to fix" inside messages that this module's
/// deserializers hand to serde as plain strings (serde's own messages never contain it).
pub(crate) const HINT_SEPARATOR: &str = " — ";

impl RecipeError {
    /// An error of `kind` at `position` of `source_name`, without a hint.
    pub(crate) fn new(
        kind: RecipeErrorKind,
        source_name: &str,
        position: Option<Position>,
        message: impl Into<String>,
    ) -> Self {
        RecipeError { kind, source_name: source_name.to_owned(), position, message: message.into(), hint: None }
    }

    /// The same error with `hint` saying how to fix it.
    pub(crate) fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    /// The same error with `hint` if there is one.
    pub(crate) fn with_optional_hint(mut self, hint: Option<String>) -> Self {
        self.hint = hint;
        self
    }

    /// What kind of mistake this is.
    pub fn kind(&self) -> RecipeErrorKind {
        self.kind
    }

    /// The name the caller gave the recipe (usually its path).
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// Where in the recipe the mistake is, when known.
    pub fn position(&self) -> Option<Position> {
        self.position
    }

    /// What is wrong, without position or hint.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// How to fix it, when there is something useful to say.
    pub fn hint(&self) -> Option<&str> {
        self.hint.as_deref()
    }

    /// Converts an error of the YAML reader.
    pub(crate) fn from_yaml(err: &serde_saphyr::Error, source_name: &str) -> Self {
        use serde_saphyr::{Error as E, MessageFormatter, UserMessageFormatter};

        let position = err.location().and_then(Position::from_saphyr);
        // Alias and snippet wrappers carry the use site; the message is the original's.
        let mut inner = err;
        while let E::AliasError { error, .. } | E::WithSnippet { error, .. } = inner {
            inner = error;
        }
        let text = sanitize(&UserMessageFormatter.format_message(inner));
        let kind = match inner {
            E::Budget { .. }
            | E::AliasReplayCounterOverflow { .. }
            | E::AliasReplayLimitExceeded { .. }
            | E::AliasExpansionLimitExceeded { .. }
            | E::AliasReplayStackDepthExceeded { .. } => RecipeErrorKind::Limit,
            E::ExternalMessage { .. }
            | E::Eof { .. }
            | E::UnknownAnchor { .. }
            | E::InvalidUtf8Input
            | E::MultipleDocuments { .. } => RecipeErrorKind::Syntax,
            _ => RecipeErrorKind::Shape,
        };
        let (message, own_hint) = split_hint(&text);
        let hint = own_hint.or_else(|| match inner {
            E::SerdeUnknownField { field, expected, .. } => did_you_mean(field, expected.iter().copied()),
            E::SerdeUnknownVariant { variant, expected, .. } => did_you_mean(variant, expected.iter().copied()),
            E::DuplicateMappingKey { .. } => {
                Some("each key may appear once in a mapping: remove or rename one".to_owned())
            }
            _ if kind == RecipeErrorKind::Limit => Some(LIMIT_HINT.to_owned()),
            _ => standard_hint(&message),
        });
        RecipeError::new(kind, source_name, position, message).with_optional_hint(hint)
    }

    /// Converts an error of the JSON reader.
    pub(crate) fn from_json(err: &serde_json::Error, source_name: &str) -> Self {
        use serde_json::error::Category;

        let position = (err.line() > 0).then(|| Position {
            line: u32::try_from(err.line()).unwrap_or(u32::MAX),
            column: u32::try_from(err.column()).unwrap_or(u32::MAX),
        });
        let kind = match err.classify() {
            Category::Data => RecipeErrorKind::Shape,
            Category::Syntax | Category::Eof | Category::Io => RecipeErrorKind::Syntax,
        };
        let text = sanitize(&strip_json_position(&err.to_string()));
        let (message, own_hint) = split_hint(&text);
        let hint = own_hint.or_else(|| standard_hint(&message));
        RecipeError::new(kind, source_name, position, message).with_optional_hint(hint)
    }
}

/// The hint for a breached resource limit.
const LIMIT_HINT: &str = "recipes are small: write the regions out instead of expanding \
                          YAML aliases many times over, and nest selectors less deeply";

/// Splits a message built as `what — how to fix` (see [`HINT_SEPARATOR`]).
fn split_hint(text: &str) -> (String, Option<String>) {
    match text.split_once(HINT_SEPARATOR) {
        Some((what, how)) => (what.to_owned(), Some(how.to_owned())),
        None => (text.to_owned(), None),
    }
}

/// The hint for serde's own messages, read from their text: a close name for
/// ``unknown field `x`, expected one of `a`, `b` `` (fields, variants), what to add for
/// ``missing field `x` ``.
fn standard_hint(message: &str) -> Option<String> {
    if let Some(rest) = message.strip_prefix("unknown field `").or_else(|| message.strip_prefix("unknown variant `")) {
        let (word, expected) = rest.split_once('`')?;
        return did_you_mean(word, backticked(expected));
    }
    let field = message.strip_prefix("missing field `")?.split('`').next()?;
    Some(format!("add `{field}: …` here"))
}

/// The `backtick-quoted` words of `text`, in order.
fn backticked(text: &str) -> impl Iterator<Item = &str> {
    text.split('`').skip(1).step_by(2)
}

/// serde_json appends ` at line L column C` to its messages; the position is kept apart.
fn strip_json_position(text: &str) -> String {
    if let Some((message, tail)) = text.rsplit_once(" at line ") {
        let mut parts = tail.split(" column ");
        let is_number = |s: Option<&str>| s.is_some_and(|s| s.bytes().all(|b| b.is_ascii_digit()));
        if is_number(parts.next()) && is_number(parts.next()) && parts.next().is_none() {
            return message.to_owned();
        }
    }
    text.to_owned()
}

/// Recipe text quoted in messages may hold control characters; show them escaped so a
/// message cannot rewrite the terminal it is printed on.
fn sanitize(text: &str) -> String {
    text.chars()
        .flat_map(|c| {
            let escaped: Vec<char> = if c.is_control() { c.escape_default().collect() } else { vec![c] };
            escaped
        })
        .collect()
}

use crate::names::closest;

/// `did you mean `x`?` for the candidate closest to `word`, if one is close enough.
pub(crate) fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    closest(word, candidates).map(|name| format!("did you mean `{name}`?"))
}

/// `` `a`, `b`, `c` `` — names as a recipe author would write them.
pub(crate) fn list_names<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names.into_iter().map(|name| format!("`{name}`")).collect::<Vec<_>>().join(", ")
}

/// A recipe error as the library's [`crate::Error`]: kind `Recipe`, the recipe file, its
/// line and column, and the hint.
impl From<RecipeError> for crate::Error {
    fn from(e: RecipeError) -> Self {
        let mut err =
            crate::Error::new(crate::ErrorKind::Recipe, e.message()).in_file(std::path::Path::new(e.source_name()));
        if let Some(p) = e.position() {
            err = err.at_line_column(p.line, p.column);
        }
        if let Some(h) = e.hint() {
            err = err.hint(h);
        }
        err
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hints_from_serde_messages() {
        for (message, hint) in [
            ("unknown field `radus`, expected one of `center`, `radius`, `space`", Some("did you mean `radius`?")),
            ("unknown variant `sine2`, expected `linear` or `sine`", Some("did you mean `sine`?")),
            ("unknown field `zzz`, expected `center`", None),
            ("unknown field `a`, there are no fields", None),
            ("missing field `target`", Some("add `target: …` here")),
            ("invalid type: sequence, expected a string", None),
        ] {
            assert_eq!(standard_hint(message).as_deref(), hint, "{message}");
        }
    }

    #[test]
    fn json_positions_are_stripped_from_messages() {
        for (text, message) in [
            ("expected value at line 3 column 7", "expected value"),
            ("missing field `x` at line 1 column 20", "missing field `x`"),
            ("no position here", "no position here"),
            ("odd at line three column 1", "odd at line three column 1"),
        ] {
            assert_eq!(strip_json_position(text), message);
        }
    }

    #[test]
    fn display_has_position_message_and_hint() {
        let position = Some(Position { line: 12, column: 9 });
        let err =
            RecipeError::new(RecipeErrorKind::Value, "r.yaml", position, "bad radius").with_hint("make it positive");
        assert_eq!(err.to_string(), "r.yaml:12:9: bad radius — make it positive");
        let err = RecipeError::new(RecipeErrorKind::Syntax, "r.json", None, "broken");
        assert_eq!(err.to_string(), "r.json: broken");
        assert_eq!(sanitize("a\u{1b}[2Jb\n"), "a\\u{1b}[2Jb\\n");
    }
}
