//! `build` writes the same bytes as before on the third-party assets: for every interop
//! recipe (`tests/interop/recipes/*.yaml`) and every shared asset it applies to, the
//! SHA-256 of each file that `morphmix build RECIPE -i ASSET -o OUT` writes equals the
//! line of `tests/fixtures/interop_hashes.txt` for that asset. A change of the code that
//! should not change any output (a reorganisation, a speed-up) is held to that.
//!
//! The asset → recipe mapping is `findRecipe` of `tools/interop.mjs`: `<stem>.yaml`, else
//! the longest `_`-separated prefix of the stem that has a recipe. `head.yaml` is left
//! out: it serves `samples/`, whose bytes change on purpose; a shared asset that maps to
//! it fails the test. OUT has the asset's file name, in an empty temporary folder, and
//! every file written there is hashed, in name order (a `.gltf` writes a `.bin` beside
//! it). Fixture lines: `<asset path in the shared folder> <recipe file name> <sha256 of
//! each output file, space-separated>`; lines starting with `#` are comments.
//!
//! An asset without a fixture line, a fixture line without its asset, a recipe that
//! applies to no asset and an asset without a recipe all fail. After an intended change
//! of the outputs, rewrite the fixture with `MORPHMIX_BLESS=1
//! MORPHMIX_SHARED_ASSETS=… cargo test --features shared-assets --test it interop_hashes`
//! and say in the commit why the bytes changed.
#![cfg(feature = "shared-assets")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::common::assets::{self, args};

/// The recipe that serves `samples/`, not the shared assets.
const SAMPLES_RECIPE: &str = "head.yaml";

const HEADER: &str = "\
# SHA-256 of the files `morphmix build RECIPE -i ASSET -o OUT` writes, per shared asset:
# <asset path in the shared folder> <recipe in tests/interop/recipes> <sha256 per output file, in name order>
# Checked by tests/it/interop_hashes.rs; rewritten with MORPHMIX_BLESS=1 (see there).
";

fn fixture_path() -> PathBuf {
    assets::root().join("tests/fixtures/interop_hashes.txt")
}

fn recipes_dir() -> PathBuf {
    assets::root().join("tests/interop/recipes")
}

/// The recipe file names in `tests/interop/recipes`.
fn recipe_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(recipes_dir())
        .expect("tests/interop/recipes exists")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".yaml"))
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n == SAMPLES_RECIPE), "{SAMPLES_RECIPE} is missing from {names:?}");
    names
}

/// `findRecipe` of tools/interop.mjs: `<stem>.yaml`, else `<prefix>.yaml` for the
/// longest proper `_`-separated prefix of the stem.
fn find_recipe<'a>(recipes: &'a [String], asset: &Path) -> Option<&'a str> {
    let name = asset.file_name()?.to_str()?;
    let stem = name.rsplit_once('.').map_or(name, |(stem, _)| stem);
    let has = |candidate: String| recipes.iter().find(|r| **r == candidate).map(String::as_str);
    if let Some(exact) = has(format!("{stem}.yaml")) {
        return Some(exact);
    }
    let parts: Vec<&str> = stem.split('_').collect();
    (1..parts.len()).rev().find_map(|n| has(format!("{}.yaml", parts[..n].join("_"))))
}

#[test]
fn find_recipe_follows_the_interop_driver() {
    let recipes: Vec<String> =
        ["head.yaml", "ict_facekit.yaml", "cool.yaml", "a_b.yaml"].iter().map(|s| s.to_string()).collect();
    let find = |name: &str| find_recipe(&recipes, Path::new(name));
    assert_eq!(find("ict_facekit.glb"), Some("ict_facekit.yaml"), "the exact stem first");
    assert_eq!(find("head_10k.glb"), Some("head.yaml"));
    assert_eq!(find("cool_loops.vrm"), Some("cool.yaml"));
    assert_eq!(find("a_b_c_d.gltf"), Some("a_b.yaml"), "the longest prefix");
    assert_eq!(find("head.glb"), Some("head.yaml"));
    assert_eq!(find("headless.glb"), None, "a prefix ends at an underscore");
    assert_eq!(find("x_head.glb"), None, "a prefix starts at the beginning");
}

/// Every file under `dir`, as (path relative to `dir` with `/`, absolute path), sorted
/// by the relative path.
fn files_under(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())).flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().replace('\\', "/");
                files.push((rel, p));
            }
        }
    }
    files.sort();
    files
}

fn sha256_hex(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Builds `asset` with `recipe` into an empty folder; returns the hashes of the files
/// written there, in name order.
fn build_hashes(recipe: &Path, asset: &Path) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(asset.file_name().unwrap());
    assets::morphmix_ok(args!["build", recipe, "-i", asset, "-o", out]);
    let files = files_under(dir.path());
    assert!(files.iter().any(|(_, p)| *p == out), "{}: build wrote no {}", asset.display(), out.display());
    files.iter().map(|(_, p)| sha256_hex(p)).collect()
}

/// The fixture's lines by asset path: (recipe name, hashes).
fn read_fixture(text: &str) -> BTreeMap<String, (String, Vec<String>)> {
    let mut lines = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split(' ');
        let (Some(asset), Some(recipe)) = (fields.next(), fields.next()) else {
            panic!("{}:{}: expected `ASSET RECIPE SHA256…`: {line:?}", fixture_path().display(), i + 1)
        };
        let hashes: Vec<String> = fields.map(str::to_owned).collect();
        assert!(
            !hashes.is_empty() && hashes.iter().all(|h| h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit())),
            "{}:{}: expected SHA-256 hex digests after the recipe: {line:?}",
            fixture_path().display(),
            i + 1
        );
        let previous = lines.insert(asset.to_owned(), (recipe.to_owned(), hashes));
        assert!(previous.is_none(), "{}:{}: a second line for {asset}", fixture_path().display(), i + 1);
    }
    lines
}

#[test]
fn builds_of_the_shared_assets_are_byte_identical_to_the_fixture() {
    let shared = assets::shared_dir();
    let recipes = recipe_names();
    let mut problems = Vec::new();
    // (asset path in the shared folder, recipe name, hashes), in asset order.
    let mut built: Vec<(String, String, Vec<String>)> = Vec::new();
    for asset in assets::shared_assets() {
        let rel = asset.strip_prefix(&shared).unwrap().to_string_lossy().replace('\\', "/");
        match find_recipe(&recipes, &asset) {
            None => problems.push(format!(
                "{rel}: no recipe in tests/interop/recipes (the interop suite needs one too; see its README)"
            )),
            Some(SAMPLES_RECIPE) => {
                problems.push(format!("{rel}: maps to {SAMPLES_RECIPE}, which is for samples/; give it its own recipe"))
            }
            Some(recipe) => {
                let hashes = build_hashes(&recipes_dir().join(recipe), &asset);
                built.push((rel, recipe.to_owned(), hashes));
            }
        }
    }
    for recipe in recipes.iter().filter(|r| *r != SAMPLES_RECIPE) {
        if !built.iter().any(|(_, r, _)| r == recipe) {
            problems.push(format!("tests/interop/recipes/{recipe} applies to no shared asset"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));

    let path = fixture_path();
    if std::env::var_os("MORPHMIX_BLESS").is_some_and(|v| v == "1") {
        let mut text = HEADER.to_owned();
        for (asset, recipe, hashes) in &built {
            text += &format!("{asset} {recipe} {}\n", hashes.join(" "));
        }
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (write it with MORPHMIX_BLESS=1)", path.display()));
    let mut expected = read_fixture(&text);
    for (asset, recipe, hashes) in &built {
        match expected.remove(asset) {
            None => problems.push(format!("{asset}: no line in the fixture (a new asset? bless it)")),
            Some((want_recipe, want)) if (&want_recipe, &want) != (recipe, hashes) => problems.push(format!(
                "{asset}: built with {recipe}: {}\n  the fixture has {want_recipe}: {}",
                hashes.join(" "),
                want.join(" ")
            )),
            Some(_) => {}
        }
    }
    for asset in expected.keys() {
        problems.push(format!("{asset}: in the fixture but not among the shared assets"));
    }
    assert!(
        problems.is_empty(),
        "{} differs from what `morphmix build` writes now ({} assets):\n{}\nIf the change of the outputs is \
         intended, rerun with MORPHMIX_BLESS=1 and say why in the commit.",
        path.display(),
        built.len(),
        problems.join("\n")
    );
}
