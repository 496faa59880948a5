//! House rules that a reviewer would otherwise check by hand: every source file opens
//! with a `//!` paragraph giving its contract, the library never prints, every proptest
//! regression file lies where proptest reads it, the top-level modules form no import
//! cycle (and the paper's method knows nothing of recipes or glTF), the repository cites
//! only its own documents, docs/method.md names a function for every equation, and
//! docs/validator.md names a test for every validator code the tests assert.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_source_file_opens_with_its_contract() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "tests", "benches", "examples"] {
        rust_files(&root.join(dir), &mut files);
    }
    let missing: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let first = text.lines().find(|l| !l.trim().is_empty() && !l.starts_with("#!")).unwrap_or("");
            !first.starts_with("//!")
        })
        .map(|f| f.strip_prefix(root).unwrap().display().to_string())
        .collect();
    assert!(files.len() > 30);
    assert!(missing.is_empty(), "files without a `//!` contract paragraph: {missing:?}");
}

#[test]
fn the_library_does_not_print() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    for f in files {
        if f.ends_with("main.rs") || f.ends_with("cli.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for bad in ["println!(", "eprintln!(", "dbg!("] {
            assert!(!code.contains(bad), "{} uses {bad}: the library reports through return values", f.display());
        }
    }
}

/// proptest replays the cases saved in `<dir>/proptest-regressions/<path>.txt`, where
/// `<dir>` is the parent of the nearest folder above the test's source file holding a
/// `lib.rs` or `main.rs`, and `<path>` is the source file's path below that folder: for
/// this crate, `tests/it/x.rs` → `tests/proptest-regressions/x.txt`. A file anywhere else
/// under `tests/` (such as a `<stem>.proptest-regressions`, which proptest uses beside a
/// file with no `lib.rs` or `main.rs` above it) is never read.
#[test]
fn test_proptest_regressions_lie_where_proptest_reads_them() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let regressions = root.join("tests/proptest-regressions");
    let mut files = Vec::new();
    let mut stack = vec![root.join("tests")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.starts_with(&regressions) || p.extension().is_some_and(|e| e == "proptest-regressions") {
                files.push(p);
            }
        }
    }
    assert!(!files.is_empty(), "tests/proptest-regressions/bake.txt is missing");
    for file in files {
        let shown = file.strip_prefix(root).unwrap().display().to_string();
        let below = file.strip_prefix(&regressions).unwrap_or_else(|_| panic!("proptest does not read {shown}"));
        assert!(below.extension().is_some_and(|e| e == "txt"), "proptest does not read {shown}: not a .txt file");
        let source = root.join("tests/it").join(below).with_extension("rs");
        let text = std::fs::read_to_string(&source)
            .unwrap_or_else(|e| panic!("{shown} belongs to {}, which cannot be read: {e}", source.display()));
        assert!(text.contains("proptest!"), "{shown} belongs to {}, which has no proptest! block", source.display());
    }
}

/// Top-level modules of `src/` and the other top-level modules their code names through
/// `crate::…` (comments and `#[cfg(test)]` parts left out; the binary's `main.rs` and
/// `cli.rs` use the library from outside, as `morphmix::…`).
fn module_dependencies(root: &Path) -> std::collections::BTreeMap<String, std::collections::BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let mut deps: std::collections::BTreeMap<String, std::collections::BTreeSet<String>> = Default::default();
    for f in files {
        let rel = f.strip_prefix(root.join("src")).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_owned();
        if ["lib", "main", "cli"].contains(&top.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let entry = deps.entry(top.clone()).or_default();
        for line in code.lines().map(str::trim).filter(|l| !l.starts_with("//")) {
            for (at, _) in line.match_indices("crate::") {
                let name: String = line[at + 7..].chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
                if !name.is_empty() && name != top {
                    entry.insert(name);
                }
            }
        }
    }
    deps
}

/// A cycle in `deps`, as the modules along it, if there is one.
fn find_cycle(deps: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        deps: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
        done: &mut std::collections::BTreeSet<String>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(start) = path.iter().position(|n| n == node) {
            let mut cycle = path[start..].to_vec();
            cycle.push(node.to_owned());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_owned());
        for next in deps.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, deps, done, path) {
                return Some(cycle);
            }
        }
        path.pop();
        done.insert(node.to_owned());
        None
    }
    let mut done = std::collections::BTreeSet::new();
    deps.keys().find_map(|n| visit(n, deps, &mut done, &mut Vec::new()))
}

#[test]
fn top_level_modules_form_no_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let deps = module_dependencies(root);
    assert!(deps.len() > 10, "found only {deps:?}");
    // The layering the architecture describes: the paper's method and the mesh model
    // know nothing of recipes or glTF editing.
    for (module, forbidden) in
        [("falloff", "recipe"), ("falloff", "gltf"), ("compose", "recipe"), ("preview", "recipe"), ("error", "recipe")]
    {
        assert!(!deps[module].contains(forbidden), "{module} uses crate::{forbidden}: {:?}", deps[module]);
    }
    assert_eq!(find_cycle(&deps), None, "an import cycle between top-level modules");
    // The checker itself finds a planted cycle.
    let mut planted = deps.clone();
    planted.entry("mesh".into()).or_default().insert("build".into());
    assert!(find_cycle(&planted).is_some_and(|c| c.contains(&"mesh".to_owned())));
}

/// Every text file of the repository that a reader or a build sees (not build outputs,
/// installed packages or fuzz corpora).
fn repository_text_files(root: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap().flatten() {
            let p = entry.path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                if !["target", "node_modules", ".git", "corpus", "artifacts", ".venv-blender", ".venv"]
                    .contains(&name.as_str())
                {
                    walk(&p, out);
                }
            } else if std::fs::read(&p).is_ok_and(|b| std::str::from_utf8(&b).is_ok()) {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(root, &mut out);
    out
}

#[test]
fn the_repository_cites_only_its_own_documents() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Spelt in two parts so that this file does not match itself.
    let outside = [concat!("DES", "IGN.md"), concat!("DES", "IGN §")];
    let files = repository_text_files(root);
    assert!(files.len() > 50);
    let citing: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            outside.iter().any(|o| text.contains(o))
        })
        .map(|f| f.strip_prefix(root).unwrap().display().to_string())
        .collect();
    assert!(citing.is_empty(), "files citing a document that is not in the repository: {citing:?}");

    // Every `docs/method.md §N` that the sources cite has its section.
    let method = std::fs::read_to_string(root.join("docs/method.md")).unwrap();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (at, _) in text.match_indices("method.md §") {
            let n: String = text[at + "method.md §".len()..].chars().take_while(char::is_ascii_digit).collect();
            if n.is_empty() {
                continue; // this file's own pattern
            }
            assert!(
                method.contains(&format!("\n## §{n} ")),
                "{} cites docs/method.md §{n}, which has no such section",
                f.display()
            );
        }
    }
}

#[test]
fn method_md_names_a_function_for_every_equation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let method = std::fs::read_to_string(root.join("docs/method.md")).unwrap();
    let table = method.split("## Equation → code").nth(1).expect("docs/method.md has an `Equation → code` table");
    let mut equations = std::collections::BTreeSet::new();
    for row in table.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let [eq, _, functions, file] = cells[..] else { continue };
        if let Ok(n) = eq.parse::<u32>() {
            equations.insert(n);
        }
        let file = file.trim_matches('`');
        if !file.starts_with("src/") {
            continue;
        }
        let source = std::fs::read_to_string(root.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        for name in functions.split(',').map(|n| n.trim().trim_matches('`')) {
            let (owner, function) = name.rsplit_once("::").map_or((None, name), |(t, f)| (Some(t), f));
            assert!(
                source.contains(&format!("fn {function}(")),
                "docs/method.md names `{name}` in {file}, which has no fn {function}"
            );
            if let Some(owner) = owner {
                assert!(
                    source.contains(&format!("impl {owner}")),
                    "docs/method.md names `{name}`, but {file} has no impl {owner}"
                );
            }
        }
    }
    assert_eq!(equations, (1..=9).collect(), "every equation 1–9 of the paper has a row");
    for n in 1..=9 {
        assert!(method.contains(&format!("## §{n} ")), "docs/method.md has a section §{n}");
    }
}

#[test]
fn library_proptest_regressions_belong_to_a_source_file() {
    // proptest reads `proptest-regressions/<path below src>.txt` for a test in
    // `src/<path>.rs`; a file whose source moved is silently never replayed.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("proptest-regressions");
    let mut stack = vec![dir.clone()];
    let mut seen = 0;
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            seen += 1;
            let source = root.join("src").join(p.strip_prefix(&dir).unwrap()).with_extension("rs");
            assert!(source.is_file(), "{} replays tests of {}, which does not exist", p.display(), source.display());
        }
    }
    assert!(seen > 0, "no library regression file: the check would pass vacuously");
}

/// Every runtime dependency in Cargo.toml is used by the library or the binary: a
/// declared crate that nothing calls costs build time and review for nothing (tests may
/// use dev-dependencies of their own).
#[test]
fn every_runtime_dependency_is_used() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let mut names = Vec::new();
    let mut in_dependencies = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]" || line.ends_with(".dependencies]") && !line.contains("dev-");
            continue;
        }
        if in_dependencies && !line.starts_with('#') {
            if let Some((name, _)) = line.split_once('=') {
                names.push(name.trim().replace('-', "_"));
            }
        }
    }
    assert!(names.len() > 10, "read the [dependencies] table: {names:?}");
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let sources: Vec<String> = files.iter().map(|f| std::fs::read_to_string(f).unwrap()).collect();
    let unused: Vec<&String> = names
        .iter()
        .filter(|name| {
            !sources.iter().any(|text| text.contains(&format!("{name}::")) || text.contains(&format!("use {name}")))
        })
        .collect();
    assert!(unused.is_empty(), "declared in [dependencies] but used by no file in src/: {unused:?}");
}

/// The code table of docs/validator.md: every test it names exists, every code a test
/// asserts the validator reports (`code: Some("…")`, `has_code("…")`) is listed with that
/// test, and the count it gives is its count of codes.
#[test]
fn the_validator_code_table_names_real_tests_and_every_asserted_code() {
    use std::collections::{BTreeMap, BTreeSet};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/validator.md")).unwrap();
    let section = doc.split("## Codes, rules and tests").nth(1).expect("docs/validator.md has a code table");
    let mut listed: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for row in section.lines().filter(|l| l.starts_with('|') && !l.starts_with("|---")) {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let tests: Vec<&str> = cells.last().unwrap().split(", ").map(|t| t.trim_matches('`')).collect();
        for test in tests.iter().filter(|t| t.contains("::")) {
            let (file, function) = test.split_once("::").unwrap();
            let source = std::fs::read_to_string(root.join(format!("tests/it/{file}.rs")))
                .unwrap_or_else(|e| panic!("docs/validator.md names {test}, but tests/it/{file}.rs: {e}"));
            assert!(
                source.contains(&format!("fn {function}(")),
                "docs/validator.md names {test}, which does not exist"
            );
        }
        let code = cells[0].trim_matches('`');
        if cells[0].starts_with('`') && code.bytes().all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
        {
            listed.entry(code.to_owned()).or_default().extend(tests.iter().map(|t| t.to_string()));
        }
    }
    let stated = section.split(" codes.").next().and_then(|s| s.split_whitespace().last()).and_then(|n| n.parse().ok());
    assert_eq!(stated, Some(listed.len()), "docs/validator.md states a count of codes other than its table's");
    let mut files: Vec<PathBuf> = Vec::new();
    rust_files(&root.join("tests/it"), &mut files);
    let mut unlisted = Vec::new();
    for file in files.iter().filter(|f| f.parent() == Some(&root.join("tests/it"))) {
        let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
        let mut function = String::new();
        for line in std::fs::read_to_string(file).unwrap().lines() {
            let declaration = line.trim_start().trim_start_matches("pub(crate) ").trim_start_matches("pub ");
            if let Some(rest) = declaration.strip_prefix("fn ") {
                function = rest.split(['(', '<']).next().unwrap_or_default().to_owned();
            }
            for marker in ["code: Some(\"", "has_code(\""] {
                for (at, _) in line.match_indices(marker) {
                    let code: String = line[at + marker.len()..].chars().take_while(|c| *c != '"').collect();
                    if code.is_empty()
                        || !code.bytes().all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
                    {
                        continue; // a pattern, as in this file's own comments
                    }
                    let test = format!("{stem}::{function}");
                    if !listed.get(&code).is_some_and(|tests| tests.contains(&test)) {
                        unlisted.push(format!("{code} ({test})"));
                    }
                }
            }
        }
    }
    assert!(unlisted.is_empty(), "codes asserted by tests but not listed with them in docs/validator.md: {unlisted:?}");
}
