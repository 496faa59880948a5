//! House rules that a reviewer would otherwise check by hand: every source file opens
//! with a `//!` paragraph giving its contract, the library never prints, and every
//! proptest regression file lies where proptest reads it.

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
