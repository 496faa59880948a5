//! Reading a recipe from text: format detection, the YAML reader's limits, the
//! version check, and where positions come from.
//!
//! [`parse_recipe`] takes text the caller has read (no I/O here), reads it as YAML with
//! serde-saphyr or as JSON with serde_json, and validates the result. It first reads
//! only `version`, so that a recipe of another version gets "unsupported version"
//! rather than whatever its other fields make of this version's shape. YAML is read
//! under a tight budget ([`yaml_options`]): recipes are small, so alias bombs and
//! absurd nesting fail fast with a [`RecipeErrorKind::Limit`] error.
//!
//! Positions: YAML errors and semantic errors carry exact line:column. serde_json
//! reports line:column for its own (syntax and shape) errors but cannot tell a
//! deserializer where a value is; so a JSON recipe that serde_json accepts is read a
//! second time through the YAML reader (JSON is YAML 1.2), and that reading — which
//! has positions — is used when it yields the same recipe. Otherwise (it never has in
//! testing) semantic errors of the JSON recipe come without a position.

use serde::Deserialize;

use super::error::{RecipeError, RecipeErrorKind};
use super::located::Located;
use super::model::{Recipe, SUPPORTED_VERSION};

/// The notation a recipe is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// YAML 1.2 (which also reads most JSON).
    Yaml,
    /// JSON.
    Json,
    /// JSON when the text is a well-formed JSON object, else YAML.
    #[default]
    Guess,
}

impl Format {
    /// The format a file name suggests: `.json` → JSON, `.yaml`/`.yml` → YAML, anything
    /// else → guess from the content.
    pub fn from_file_name(name: &str) -> Format {
        let extension = name.rsplit_once('.').map(|(_, ext)| ext.to_ascii_lowercase());
        match extension.as_deref() {
            Some("json") => Format::Json,
            Some("yaml" | "yml") => Format::Yaml,
            _ => Format::Guess,
        }
    }
}

/// The largest recipe text accepted, in bytes. A hand-written recipe is a few KiB; a
/// generated one with long `vertices` lists may be a few MiB.
pub const MAX_RECIPE_BYTES: usize = 16 << 20;

/// Reads and validates a recipe.
///
/// `source_name` (usually the file's path) prefixes every error message:
/// `recipe.yaml:12:9: what — how to fix`.
pub fn parse_recipe(text: &str, format: Format, source_name: &str) -> Result<Recipe, RecipeError> {
    if text.len() > MAX_RECIPE_BYTES {
        return Err(RecipeError::new(
            RecipeErrorKind::Limit,
            source_name,
            None,
            format!(
                "the recipe is {} bytes, more than the {MAX_RECIPE_BYTES} this reads",
                text.len()
            ),
        )
        .with_hint("list the vertices of large regions in a painted attribute or texture instead"));
    }
    let recipe = match resolve(format, text) {
        Format::Json => read_json(text, source_name)?,
        Format::Yaml | Format::Guess => read_yaml(text, source_name)?,
    };
    recipe.validate(source_name)?;
    Ok(recipe)
}

/// Decides [`Format::Guess`]: a text that serde_json reads as an object is JSON.
fn resolve(format: Format, text: &str) -> Format {
    if format != Format::Guess {
        return format;
    }
    let body = text.trim_start_matches('\u{feff}').trim_start();
    let is_json = body.starts_with('{')
        && serde_json::from_str::<serde::de::IgnoredAny>(body).is_ok();
    if is_json {
        Format::Json
    } else {
        Format::Yaml
    }
}

/// Just the version, read before the rest (unknown fields are ignored here).
#[derive(Deserialize)]
#[serde(expecting = "a recipe: a map with `version`, `regions`, `targets`…")]
struct VersionProbe {
    #[serde(default)]
    version: Option<Located<u64>>,
}

/// The YAML reader's options: no snippets (the error carries the position; the CLI
/// renders), and a budget sized for recipes. A recipe of a few hundred regions uses a
/// few thousand events; the limits leave two orders of magnitude above that and stop a
/// "billion laughs" after a fraction of a second.
pub(crate) fn yaml_options() -> serde_saphyr::Options {
    serde_saphyr::options! {
        with_snippet: false,
        budget: serde_saphyr::budget! {
            max_events: 2_000_000,
            max_aliases: 10_000,
            max_anchors: 10_000,
            max_depth: 64,
            max_documents: 1,
            max_nodes: 1_000_000,
            max_total_scalar_bytes: MAX_RECIPE_BYTES,
        },
        alias_limits: serde_saphyr::alias_limits! {
            max_total_replayed_events: 100_000,
            max_replay_stack_depth: 16,
            max_alias_expansions_per_anchor: 1_000,
        },
    }
}

fn read_yaml(text: &str, source_name: &str) -> Result<Recipe, RecipeError> {
    let yaml = |err: serde_saphyr::Error| RecipeError::from_yaml(&err, source_name);
    let probe: VersionProbe = serde_saphyr::from_str_with_options(text, yaml_options()).map_err(yaml)?;
    check_version(probe, source_name)?;
    serde_saphyr::from_str_with_options(text, yaml_options()).map_err(yaml)
}

fn read_json(text: &str, source_name: &str) -> Result<Recipe, RecipeError> {
    let json = |err: serde_json::Error| RecipeError::from_json(&err, source_name);
    let probe: VersionProbe = serde_json::from_str(text).map_err(json)?;
    check_version(probe, source_name)?;
    let recipe: Recipe = serde_json::from_str(text).map_err(json)?;
    // The same text through the YAML reader, for positions (see the module docs).
    match serde_saphyr::from_str_with_options::<Recipe>(text, yaml_options()) {
        Ok(located) if located == recipe => Ok(located),
        _ => Ok(recipe),
    }
}

fn check_version(probe: VersionProbe, source_name: &str) -> Result<(), RecipeError> {
    match probe.version {
        Some(version) if version.value == u64::from(SUPPORTED_VERSION) => Ok(()),
        Some(version) => Err(RecipeError::new(
            RecipeErrorKind::Version,
            source_name,
            version.position,
            format!("unsupported recipe version {}", version.value),
        )
        .with_hint(format!("this morphmix reads `version: {SUPPORTED_VERSION}`"))),
        None => Err(RecipeError::new(
            RecipeErrorKind::Version,
            source_name,
            Some(super::located::Position { line: 1, column: 1 }),
            "the recipe does not say its version",
        )
        .with_hint(format!("start it with `version: {SUPPORTED_VERSION}`"))),
    }
}
