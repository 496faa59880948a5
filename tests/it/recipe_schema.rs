//! The recipe's JSON Schema: the committed `schema/recipe.schema.json` is what the
//! recipe types generate, it is a valid draft 2020-12 schema that rejects what the
//! parser rejects for shape, and every `samples/*.yaml` recipe satisfies it and parses.
//!
//! To regenerate the committed schema after changing the recipe types:
//! `MORPHMIX_BLESS=1 cargo test --test it recipe_schema::` (later also
//! `cargo run -- schema > schema/recipe.schema.json`).

use std::path::{Path, PathBuf};

use morphmix::recipe::{parse_recipe, recipe_schema, Format};

const HEADER: &str = "# yaml-language-server: $schema=../schema/recipe.schema.json\n";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn generated_schema_text() -> String {
    let mut text = serde_json::to_string_pretty(&recipe_schema()).expect("a schema serializes");
    text.push('\n');
    text
}

fn validator() -> jsonschema::Validator {
    jsonschema::validator_for(&recipe_schema()).expect("the recipe schema is a valid JSON Schema")
}

/// The schema's complaints about `instance`, one line each.
fn schema_errors(validator: &jsonschema::Validator, instance: &serde_json::Value) -> Vec<String> {
    validator.iter_errors(instance).map(|e| format!("at `{}`: {e}", e.instance_path())).collect()
}

fn samples() -> Vec<PathBuf> {
    let dir = root().join("samples");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("a directory entry").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "yaml"))
        .collect();
    paths.sort();
    paths
}

fn name_of(path: &Path) -> String {
    format!("samples/{}", path.file_name().unwrap_or_default().to_string_lossy())
}

#[test]
fn committed_schema_is_current() {
    let path = root().join("schema/recipe.schema.json");
    let generated = generated_schema_text();
    if std::env::var_os("MORPHMIX_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &generated).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or_else(|| "the end".to_owned(), |i| format!("line {}", i + 1));
        panic!(
            "schema/recipe.schema.json differs from the recipe types (first at {line}). \
             Regenerate it with `MORPHMIX_BLESS=1 cargo test --test it recipe_schema::` (or \
             `cargo run -- schema > schema/recipe.schema.json` once the CLI has it) and \
             commit the result."
        );
    }
}

#[test]
fn samples_satisfy_the_schema_and_parse() {
    let validator = validator();
    let samples = samples();
    let names: Vec<String> = samples.iter().map(|p| name_of(p)).collect();
    for expected in ["all_features", "blink_split", "brows_and_mouth", "scream"] {
        let expected = format!("samples/{expected}.yaml");
        assert!(names.contains(&expected), "{expected} is missing: {names:?}");
    }
    for path in &samples {
        let name = name_of(path);
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(text.starts_with(HEADER), "{name} must start with `{}`", HEADER.trim());

        let value: serde_json::Value = serde_saphyr::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let errors = schema_errors(&validator, &value);
        assert!(errors.is_empty(), "{name} breaks the schema:\n{}", errors.join("\n"));

        let recipe = parse_recipe(&text, Format::Yaml, &name).unwrap_or_else(|e| panic!("{e}"));

        // What a recipe serializes to is a recipe too: it satisfies the schema and reads
        // back as the same recipe.
        let written = serde_json::to_value(&recipe).expect("a recipe serializes");
        let errors = schema_errors(&validator, &written);
        assert!(errors.is_empty(), "{name} as written breaks the schema:\n{}", errors.join("\n"));
        let again = parse_recipe(&written.to_string(), Format::Json, &name)
            .unwrap_or_else(|e| panic!("{name} as written: {e}"));
        assert_eq!(again, recipe, "{name} does not read back the same");
    }
}

#[test]
fn the_schema_rejects_what_the_parser_rejects_for_shape() {
    let validator = validator();
    let base = r#"{"version": 1, "targets": [{"name": "a", "regions": [{"region": "r", "target": "x"}]}]}"#;
    let mut ok: serde_json::Value = serde_json::from_str(base).expect("JSON");
    assert!(schema_errors(&validator, &ok).is_empty(), "{:?}", schema_errors(&validator, &ok));
    ok["regions"] = serde_json::json!({ "r": { "sphere": { "center": [0, 0, 0], "radius": 1 } } });
    assert!(parse_recipe(&ok.to_string(), Format::Json, "ok.json").is_ok());

    let broken = [
        ("/version", serde_json::json!(2)),
        ("/targets/0/regoins", serde_json::json!([])),
        ("/targets/0/base", serde_json::json!(["yawn", "disgust"])),
        ("/regions/r", serde_json::json!({ "spere": { "center": [0, 0, 0], "radius": 1 } })),
        ("/regions/r", serde_json::json!({ "sphere": { "center": [0, 0], "radius": 1 } })),
        ("/regions/r", serde_json::json!({ "sphere": { "center": [0, 0, 0], "radius": -1 } })),
        ("/defaults", serde_json::json!({ "falloff": { "curve": "sin" } })),
        ("/defaults", serde_json::json!({ "falloff": { "rings": "fixed" } })),
        ("/masks", serde_json::json!([{ "of": "a", "bits": 12 }])),
    ];
    for (pointer, value) in broken {
        let mut recipe = ok.clone();
        let (parent, key) = pointer.rsplit_once('/').expect("a pointer");
        let slot = recipe.pointer_mut(parent).expect("the parent exists");
        slot[key] = value;
        assert!(
            !schema_errors(&validator, &recipe).is_empty(),
            "the schema accepts {pointer} = {}",
            slot_value(&recipe, pointer)
        );
        assert!(
            parse_recipe(&recipe.to_string(), Format::Json, "broken.json").is_err(),
            "the parser accepts {pointer} = {}",
            slot_value(&recipe, pointer)
        );
    }
}

fn slot_value(recipe: &serde_json::Value, pointer: &str) -> String {
    recipe.pointer(pointer).map(ToString::to_string).unwrap_or_default()
}
