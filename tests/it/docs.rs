//! Every recipe in `docs/recipe.md` runs: each ```yaml block is checked and built
//! against the asset named in the `<!-- asset: … -->` comment above it (default: the
//! 10k procedural head), and the output passes the validator.

use std::path::{Path, PathBuf};

use crate::common::assets::{self, args};
use crate::common::validator;

/// (asset spec, recipe text) for every YAML block of the reference.
fn blocks() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(assets::root().join("docs/recipe.md")).unwrap();
    let mut out = Vec::new();
    let mut asset = None;
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if let Some(spec) = line.strip_prefix("<!-- asset: ").and_then(|l| l.strip_suffix(" -->")) {
            asset = Some(spec.to_owned());
        } else if line == "```yaml" {
            let body: Vec<&str> = lines.by_ref().take_while(|l| *l != "```").collect();
            out.push((asset.take().unwrap_or_else(|| "samples/head_10k.glb".to_owned()), body.join("\n") + "\n"));
        }
    }
    assert!(out.len() >= 12, "found only {} recipe blocks", out.len());
    out
}

fn run(dir: &Path, index: usize, asset: &Path, recipe: &str) {
    let recipe_path = dir.join(format!("block{index}.yaml"));
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join(format!("block{index}.glb"));
    assets::morphmix_ok(args!["check", recipe_path, "-i", asset]);
    assets::morphmix_ok(args!["build", recipe_path, "-i", asset, "-o", out]);
    if let Some(reports) = validator::validate(&[&out]) {
        assert_eq!(reports[0].errors, 0, "block {index}: {:?}", reports[0].messages);
    }
}

fn workdir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("masks")).unwrap();
    for entry in std::fs::read_dir(assets::root().join("docs/masks")).unwrap().flatten() {
        std::fs::copy(entry.path(), dir.path().join("masks").join(entry.file_name())).unwrap();
    }
    dir
}

#[test]
fn every_reference_recipe_runs_on_the_samples() {
    let dir = workdir();
    let mut ran = 0;
    for (i, (spec, recipe)) in blocks().iter().enumerate() {
        let asset: PathBuf = if spec == "built:scream" {
            let built = dir.path().join("scream_head.glb");
            let samples = assets::root().join("samples");
            let (recipe, head) = (samples.join("scream.yaml"), samples.join("head_10k.glb"));
            assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", built]);
            built
        } else if spec.starts_with("shared:") {
            continue; // run by the shared-assets suite below
        } else {
            assets::root().join(spec)
        };
        run(dir.path(), i, &asset, recipe);
        ran += 1;
    }
    assert!(ran >= 11, "ran {ran} blocks");
}

#[cfg(feature = "shared-assets")]
#[test]
fn reference_recipes_on_shared_assets_run() {
    let dir = workdir();
    let mut ran = 0;
    for (i, (spec, recipe)) in blocks().iter().enumerate() {
        if let Some(rel) = spec.strip_prefix("shared:") {
            run(dir.path(), i, &assets::shared(rel), recipe);
            ran += 1;
        }
    }
    assert!(ran >= 1);
}
