//! morphmix against the Khronos glTF-Validator on the validator's own test suite
//! (issue 39): every `.gltf`/`.glb` of its `test/` folder that has an expected
//! `.report.json` is copied with `morphmix copy`, and morphmix must refuse exactly the
//! files whose report has errors, except for the deliberate exceptions that
//! `docs/validator.md` lists with their reasons (read from there, so the doc and this
//! test cannot drift apart).
//!
//! The suite is not part of the repository (nothing fetched is committed): export it
//! and name the folder in `MORPHMIX_VALIDATOR_CORPUS`, then run
//! `cargo test --features validator-corpus --test it validator_corpus -- --nocapture`.
//! With the feature on and the variable unset the test fails, saying how to export it;
//! with the feature off it is not compiled.
//!
//! Each file is copied into a `.glb` and into a `.gltf`. A file whose report has errors
//! agrees when both copies are refused. A file without errors agrees when its `.glb`
//! copy is written, or when that copy is refused with `cannot copy:` (morphmix's own
//! reason: a buffer without data cannot become a GLB's BIN chunk, an image of no known
//! format cannot be embedded) and its copy into its own container, `.gltf`, is written;
//! and no refusal of a valid file may say `invalid:` (unless it is an exception).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::assets::{self, args};
use serde_json::Value;

/// Names the exported corpus folder (the validator's `test/`, or a folder above it).
const CORPUS_ENV: &str = "MORPHMIX_VALIDATOR_CORPUS";
/// The heading in `docs/validator.md` whose table lists the deliberate exceptions.
const EXCEPTIONS_HEADING: &str = "## Deliberate exceptions";

/// One corpus file and what the validator's report expects of it.
struct Case {
    file: PathBuf,
    /// The report's `uri`, e.g. `test/base/data/node/valid.gltf`: the file's name in the
    /// exceptions table, whatever folder the corpus was exported to.
    name: String,
    errors: u64,
    codes: Vec<String>,
}

/// What `copy` did with a file.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Outcome {
    Copied,
    /// Exit code and the first line of the message.
    Refused(Option<i32>, String),
}

fn corpus_dir() -> PathBuf {
    let Some(dir) = std::env::var_os(CORPUS_ENV) else {
        panic!(
            "{CORPUS_ENV} is not set: export the Khronos glTF-Validator's test suite outside the repository, e.g. \
             `mkdir -p /tmp/vcorpus && git --git-dir=PATH/TO/glTF-Validator/.git archive HEAD test | tar -x -C \
             /tmp/vcorpus`, and run with {CORPUS_ENV}=/tmp/vcorpus (or build without --features validator-corpus)"
        )
    };
    let dir = PathBuf::from(dir);
    assert!(dir.is_dir(), "{CORPUS_ENV}={} is not a folder", dir.display());
    dir
}

/// Every `.gltf`/`.glb` below `dir` with a `<file>.report.json` beside it, sorted.
fn cases(dir: &Path) -> Vec<Case> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "gltf" || e == "glb") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .filter_map(|file| {
            let report_path = PathBuf::from(format!("{}.report.json", file.display()));
            let text = std::fs::read_to_string(&report_path).ok()?;
            let report: Value =
                serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", report_path.display()));
            let errors = report.pointer("/issues/numErrors").and_then(Value::as_u64).expect("issues.numErrors");
            let codes = report
                .pointer("/issues/messages")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
                .filter(|m| m["severity"] == 0)
                .filter_map(|m| m["code"].as_str().map(str::to_owned))
                .collect();
            let name = report["uri"].as_str().map_or_else(|| file.display().to_string(), str::to_owned);
            Some(Case { file, name, errors, codes })
        })
        .collect()
}

/// The deliberate exceptions of `docs/validator.md`: corpus file → reason.
fn exceptions() -> BTreeMap<String, String> {
    let doc = std::fs::read_to_string(assets::root().join("docs/validator.md")).expect("docs/validator.md");
    let section = doc.split(EXCEPTIONS_HEADING).nth(1).expect("docs/validator.md has a deliberate-exceptions section");
    let section = section.split("\n## ").next().unwrap_or("");
    let mut out = BTreeMap::new();
    for row in section.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let [file, reason, ..] = cells[..] else { panic!("docs/validator.md: a row without a reason: {row}") };
        assert!(!reason.is_empty(), "docs/validator.md: {file} has no reason");
        out.insert(file.trim_matches('`').to_owned(), reason.to_owned());
    }
    assert!(!out.is_empty(), "docs/validator.md lists no exceptions under {EXCEPTIONS_HEADING}");
    out
}

fn copy(input: &Path, output: &Path) -> Outcome {
    let out = assets::morphmix(args!["copy", input, output]);
    if out.status.success() {
        return Outcome::Copied;
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    let first = stderr.lines().next().unwrap_or("").replace(&format!("{}/", input.parent().unwrap().display()), "");
    Outcome::Refused(out.status.code(), first)
}

#[test]
fn morphmix_agrees_with_the_validator_on_its_own_test_suite() {
    let dir = corpus_dir();
    let cases = cases(&dir);
    assert!(cases.len() > 300, "{} holds only {} files with reports", dir.display(), cases.len());
    let exceptions = exceptions();
    let mut agree = 0;
    let mut excepted = Vec::new();
    let mut disagreements = Vec::new();
    let mut mislabelled = Vec::new();
    let mut only_own_container = 0;
    for case in &cases {
        let work = tempfile::tempdir().unwrap();
        let glb = copy(&case.file, &work.path().join("out.glb"));
        let gltf = copy(&case.file, &work.path().join("out.gltf"));
        let refused = |o: &Outcome| matches!(o, Outcome::Refused(..));
        let cannot_copy = |o: &Outcome| matches!(o, Outcome::Refused(_, m) if m.contains("cannot copy:"));
        let own_is_gltf = case.file.extension().is_some_and(|e| e == "gltf");
        let agrees = match case.errors {
            0 if !refused(&glb) => true,
            0 if cannot_copy(&glb) && own_is_gltf && !refused(&gltf) => {
                only_own_container += 1;
                true
            }
            0 => false,
            _ => refused(&glb) && refused(&gltf),
        };
        if case.errors == 0 && !exceptions.contains_key(&case.name) {
            for outcome in [&glb, &gltf] {
                if let Outcome::Refused(_, message) = outcome {
                    if message.contains("invalid:") {
                        mislabelled.push(format!("{}: {message}", case.name));
                    }
                }
            }
        }
        if agrees {
            agree += 1;
        } else if exceptions.contains_key(&case.name) {
            excepted.push(case.name.clone());
        } else {
            let expected = match case.errors {
                0 => "no errors".to_owned(),
                n => format!("{n} errors ({})", case.codes.join(", ")),
            };
            disagreements
                .push(format!("{}: the validator reports {expected}; .glb: {glb:?}; .gltf: {gltf:?}", case.name));
        }
    }
    eprintln!(
        "validator corpus: {agree} of {} agree ({only_own_container} valid files copied into .gltf only); {} \
         deliberate exceptions: {}",
        cases.len(),
        excepted.len(),
        excepted.join(", ")
    );
    let stale: Vec<&String> = exceptions.keys().filter(|k| !excepted.contains(k)).collect();
    assert!(disagreements.is_empty(), "{} disagreements:\n{}", disagreements.len(), disagreements.join("\n"));
    assert!(mislabelled.is_empty(), "valid files refused as invalid:\n{}", mislabelled.join("\n"));
    assert!(stale.is_empty(), "docs/validator.md lists exceptions that now agree (remove them): {stale:?}");
}
