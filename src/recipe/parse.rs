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
            format!("the recipe is {} bytes, more than the {MAX_RECIPE_BYTES} this reads", text.len()),
        )
        .with_hint("list the vertices of large regions in a painted attribute or texture instead"));
    }
    let mut recipe = match resolve(format, text) {
        Format::Json => read_json(text, source_name)?,
        Format::Yaml | Format::Guess => read_yaml(text, source_name)?,
    };
    recipe.expand_templates(source_name)?;
    recipe.validate(source_name)?;
    Ok(recipe)
}

/// Decides [`Format::Guess`]: a text that serde_json reads as an object is JSON.
fn resolve(format: Format, text: &str) -> Format {
    if format != Format::Guess {
        return format;
    }
    let body = text.trim_start_matches('\u{feff}').trim_start();
    let is_json = body.starts_with('{') && serde_json::from_str::<serde::de::IgnoredAny>(body).is_ok();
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
        // `target: y` is the target named y, not `true` (YAML 1.1's booleans).
        strict_booleans: true,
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
    let yaml = |err: serde_saphyr::Error| {
        let err = RecipeError::from_yaml(&err, source_name);
        match (err.kind(), err.hint(), err.position()) {
            (RecipeErrorKind::Syntax, None, Some(position)) if comment_near(text, position.line) => err.with_hint(
                "an unquoted `#` after a space starts a YAML comment: quote target \
                     indices, \"#3\"",
            ),
            _ => err,
        }
    };
    let probe: VersionProbe = serde_saphyr::from_str_with_options(text, yaml_options()).map_err(yaml)?;
    check_version(probe, source_name)?;
    serde_saphyr::from_str_with_options(text, yaml_options()).map_err(yaml)
}

/// Whether one of the few lines up to `line` has `#` and a digit where a value was
/// expected (after `:`, `,`, `[` or `{` and a space), which YAML reads as a comment.
fn comment_near(text: &str, line: u32) -> bool {
    let last = line as usize; // 1-based
    let first = last.saturating_sub(5).max(1);
    text.lines().skip(first - 1).take(last + 1 - first).any(|l| {
        // ` #` and a digit: an index meant as a value, not a comment meant as one.
        l.match_indices(" #").any(|(i, _)| {
            l[i + 2..].starts_with(|c: char| c.is_ascii_digit()) && l[..i].trim_end().ends_with([':', ',', '[', '{'])
        })
    })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recipe::{Expression, RegionSource, TargetRef};

    const SCREAM: &str = "\
version: 1
mesh: Head
regions:
  mouth: { sphere: { center: [0, -0.04, 0.09], radius: 0.035 } }
targets:
  - name: scream
    base: yawn
    regions:
      - { region: mouth, target: disgust }
";

    fn yaml(text: &str) -> Result<Recipe, RecipeError> {
        parse_recipe(text, Format::Yaml, "recipe.yaml")
    }

    /// `text` fails with an error that displays as `expected` (which starts with the
    /// position) and is of `kind`.
    fn fails(text: &str, format: Format, kind: RecipeErrorKind, expected: &str) {
        let name = if format == Format::Json { "recipe.json" } else { "recipe.yaml" };
        let err = parse_recipe(text, format, name).expect_err(expected);
        assert_eq!(err.to_string(), expected, "\n{text}");
        assert_eq!(err.kind(), kind, "{err}");
    }

    #[test]
    fn a_recipe_parses() {
        let recipe = yaml(SCREAM).unwrap();
        let scream = recipe.target("scream").unwrap();
        assert_eq!(scream.base.value, Expression::Target(TargetRef::Name("yawn".into())));
        let mouth = &scream.regions[0];
        assert_eq!(mouth.region.value, RegionSource::Named("mouth".into()));
        assert_eq!(mouth.target.to_string(), "disgust");
        assert_eq!(recipe.strength_for(mouth), 1.0);
        assert_eq!(mouth.target.position.map(|p| p.to_string()).as_deref(), Some("9:34"));
        assert!(recipe.region("mouth").is_some());
    }

    #[test]
    fn json_recipes_parse_with_positions() {
        let json = r#"{
  "$schema": "../schema/recipe.schema.json",
  "version": 1,
  "mesh": "Head",
  "regions": { "mouth": { "sphere": { "center": [0, -0.04, 0.09], "radius": 0.035 } } },
  "targets": [
    { "name": "scream", "base": "yawn",
      "regions": [ { "region": "mouth", "target": "disgust" } ] }
  ]
}"#;
        let from_json = parse_recipe(json, Format::Json, "recipe.json").unwrap();
        let mut from_yaml = yaml(SCREAM).unwrap();
        from_yaml.schema = from_json.schema.clone();
        assert_eq!(from_json, from_yaml);
        // Positions come from the second, YAML reading of the JSON text.
        let target = &from_json.targets[0].regions[0].target;
        assert_eq!(target.position.map(|p| p.to_string()).as_deref(), Some("8:51"));
        // Guessing picks JSON for JSON and YAML for YAML.
        assert_eq!(parse_recipe(json, Format::Guess, "r").unwrap(), from_json);
        assert_eq!(resolve(Format::Guess, json), Format::Json);
        assert_eq!(resolve(Format::Guess, SCREAM), Format::Yaml);
        assert_eq!(resolve(Format::Guess, "{version: 1}"), Format::Yaml);
        assert_eq!(Format::from_file_name("a/b.JSON"), Format::Json);
        assert_eq!(Format::from_file_name("b.yml"), Format::Yaml);
        assert_eq!(Format::from_file_name("recipe"), Format::Guess);
    }

    #[test]
    fn shape_errors_name_the_position_and_the_fix() {
        use RecipeErrorKind::*;
        let cases: &[(&str, Format, RecipeErrorKind, &str)] = &[
            (
                "version: 1\ntargets:\n  - name: scream\n    regoins: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:4:5: unknown field `regoins`, expected one of `name`, `for_each`, `base`, \
                 `regions`, `overlap`, `vrm` — did you mean `regions`?",
            ),
            (
                "version: 1\nregions:\n  mouth: { spere: { center: [0, 0, 0], radius: 1 } }\ntargets: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:3:12: unknown variant `spere`, expected one of `vertices`, `sphere`, \
                 `box`, `half_space`, `attribute`, `texture`, `joint`, `material`, `moving`, \
                 `all_of`, `any_of`, `not`, `region`, `grow`, `shrink`, `mirror` — did you mean \
                 `sphere`?",
            ),
            (
                "version: 1\ndefaults:\n  falloff: { curve: sin }\ntargets: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:3:14: unknown variant `sin`, expected one of `linear`, `sine`, \
                 `cosine`, `smoothstep` — did you mean `sine`?",
            ),
            (
                "version: 1\ntargets:\n  - name: scream\n    base: [yawn, disgust]\n    regions: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:4:11: a list is not an expression — name one target (`jawOpen`), or \
                 mix several with weights: {jawOpen: 0.5, mouthSmile: 0.5}",
            ),
            (
                "version: 1\ntargets:\n  - name: a\n    regions:\n      - { region: r, target: #3 }\n",
                Format::Yaml,
                Syntax,
                "recipe.yaml:5:9: unclosed bracket '{' — an unquoted `#` after a space starts a YAML \
                 comment: quote target indices, \"#3\"",
            ),
            (
                "version: 1\ntargets:\n  - name: a\n    base: #3\n    regions: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:4:9: an empty expression — write a target name, `neutral`, or an \
                 index in quotes (\"#3\": an unquoted `#` starts a YAML comment)",
            ),
            (
                "version: 1\nregions:\n  r: { sphere: { center: [0, 0, 0], radius: 1 }, box: {} }\ntargets: []\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:3:6: a selector has exactly one kind, this one has `sphere` and \
                 `box` — combine selectors with `all_of: [...]` (nodes in all) or `any_of: [...]` \
                 (nodes in any)",
            ),
            (
                "version: 1\ntargets:\n  - name: a\n    regions:\n      - region: r\n        target: x\n\
                 \x20      strength: 2\n",
                Format::Yaml,
                Syntax,
                "recipe.yaml:7:8: while parsing a block collection, did not find expected '-' indicator",
            ),
            (
                "version: 1\ntargets:\n  - name: a\n    regions:\n      - { target: x }\n",
                Format::Yaml,
                Shape,
                "recipe.yaml:5:9: missing field `region` — add `region: …` here",
            ),
            (
                "{\n  \"version\": 1,\n  \"targets\": [\n    { \"name\": \"a\", \"regoins\": [] }\n  ]\n}",
                Format::Json,
                Shape,
                "recipe.json:4:28: unknown field `regoins`, expected one of `name`, `for_each`, `base`, \
                 `regions`, `overlap`, `vrm` — did you mean `regions`?",
            ),
            (
                "{\n  \"version\": 1,\n  \"targets\": [\n    { \"name\": \"a\" \"regions\": [] }\n  ]\n}",
                Format::Json,
                Syntax,
                "recipe.json:4:19: expected `,` or `}`",
            ),
        ];
        let mut wrong = Vec::new();
        for (text, format, kind, expected) in cases {
            let name = if *format == Format::Json { "recipe.json" } else { "recipe.yaml" };
            match parse_recipe(text, *format, name) {
                Err(err) if err.to_string() == *expected && err.kind() == *kind => {}
                other => wrong.push(format!("{text}\n  expected {kind:?} {expected}\n  got {other:?}")),
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
    }

    #[test]
    fn yaml_1_1_booleans_and_numbers_are_not_names() {
        // `y`, `no`, `on`… are target names here, not YAML 1.1 booleans.
        let text = SCREAM.replace("target: disgust", "target: y").replace("base: yawn", "base: No");
        let recipe = yaml(&text).unwrap();
        assert_eq!(recipe.targets[0].regions[0].target.to_string(), "y");
        assert_eq!(recipe.targets[0].base.to_string(), "No");
        let err = yaml(&SCREAM.replace("target: disgust", "target: 3")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "recipe.yaml:9:34: a number is not an expression — write \"#3\" (quoted) for the \
             target at index 3, or '3' for a target named so"
        );
    }

    #[test]
    fn versions() {
        use RecipeErrorKind::Version;
        fails(
            "version: 2\ntargets: { whatever: [this, version, may, have] }\n",
            Format::Yaml,
            Version,
            "recipe.yaml:1:10: unsupported recipe version 2 — this morphmix reads `version: 1`",
        );
        fails(
            "{\"targets\": [], \"version\": 3}",
            Format::Json,
            Version,
            "recipe.json: unsupported recipe version 3 — this morphmix reads `version: 1`",
        );
        fails(
            "targets: []\n",
            Format::Yaml,
            Version,
            "recipe.yaml:1:1: the recipe does not say its version — start it with `version: 1`",
        );
        fails(
            "",
            Format::Guess,
            Version,
            "recipe.yaml:1:1: the recipe does not say its version — start it with `version: 1`",
        );
    }

    /// A "billion laughs" of selectors, each level ten aliases of the one before: 10⁹
    /// spheres if expanded. It must fail fast, on the alias budget.
    #[test]
    fn alias_bombs_fail_on_the_budget() {
        let mut text = String::from("version: 1\nregions:\n  l0: &l0 { sphere: { center: [0, 0, 0], radius: 1 } }\n");
        for level in 1..10 {
            let previous = format!("*l{}", level - 1);
            let list = [previous.as_str(); 10].join(", ");
            text += &format!("  l{level}: &l{level} {{ any_of: [{list}] }}\n");
        }
        text += "targets:\n  - { name: boom, regions: [ { region: l9, target: x } ] }\n";
        let started = std::time::Instant::now();
        let err = yaml(&text).expect_err("an alias bomb parsed");
        assert_eq!(err.kind(), RecipeErrorKind::Limit, "{err}");
        let message = err.to_string();
        assert!(message.starts_with("recipe.yaml:"), "{message}");
        assert!(message.contains("— recipes are small"), "{message}");
        assert!(started.elapsed().as_secs() < 5, "took {:?}", started.elapsed());
    }

    #[test]
    fn deep_nesting_fails_on_the_budget() {
        let depth = 200;
        let text = format!(
            "version: 1\nregions:\n  r: {}{{ region: a }}{}\ntargets: []\n",
            "{ not: ".repeat(depth),
            " }".repeat(depth)
        );
        let err = yaml(&text).expect_err("deep nesting parsed");
        assert_eq!(err.kind(), RecipeErrorKind::Limit, "{err}");
        assert!(err.to_string().starts_with("recipe.yaml:3:"), "{err}");
    }

    #[test]
    fn oversized_text_is_refused_before_reading() {
        let text = format!("version: 1\n#{}\n", "x".repeat(MAX_RECIPE_BYTES));
        let err = yaml(&text).unwrap_err();
        assert_eq!(err.kind(), RecipeErrorKind::Limit);
        assert!(err.position().is_none());
    }
}
