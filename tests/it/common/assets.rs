//! Where the test assets are, and how to run the `morphmix` binary on them.
//!
//! `samples/` ships with the repository; the third-party assets live outside it, in
//! the folder named by `MORPHMIX_SHARED_ASSETS` (default `../shared/assets`), and are
//! only used by tests compiled with `--features shared-assets`. With the feature on,
//! a missing folder fails the test: the suite is never skipped silently.

#![allow(dead_code)]

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Held by the tests that rewrite README.md or docs/method.md under MORPHMIX_BLESS=1,
/// which run in one process and read a file, change their block and write it back.
pub static DOCS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bundled samples (`samples/*.glb`), sorted.
pub fn samples() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("samples"))
        .expect("samples/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_asset(p))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "samples/ holds no .glb files");
    files
}

fn is_asset(p: &Path) -> bool {
    matches!(p.extension().and_then(|e| e.to_str()), Some("glb" | "gltf" | "vrm"))
}

/// The shared third-party assets folder; panics (fails the test) when it is missing.
pub fn shared_dir() -> PathBuf {
    let dir = std::env::var_os("MORPHMIX_SHARED_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("../shared/assets"));
    assert!(
        dir.is_dir(),
        "shared assets folder {} is missing: set MORPHMIX_SHARED_ASSETS or build without --features shared-assets",
        dir.display()
    );
    dir
}

/// One shared asset by its path inside the shared folder.
pub fn shared(rel: &str) -> PathBuf {
    let p = shared_dir().join(rel);
    assert!(p.is_file(), "shared asset {} is missing", p.display());
    p
}

/// Every .gltf/.glb/.vrm file in the shared folder, sorted.
pub fn shared_assets() -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![shared_dir()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("readable shared folder").flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if is_asset(&p) {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 5, "expected the shared assets, found {files:?}");
    files
}

/// The arguments of a `morphmix` run, each anything that is `AsRef<OsStr>` (`&str`,
/// `&Path`, `PathBuf`, `OsString`, …), as an array of `&OsStr`:
/// `morphmix_ok(args!["build", recipe, "-i", input, "-o", out])`. The array borrows
/// its arguments, so it lives as long as the statement that builds it.
macro_rules! args {
    ($($arg:expr),* $(,)?) => {
        [$(::std::ffi::OsStr::new(&$arg)),*]
    };
}
pub(crate) use args;

/// The `morphmix` binary with `args`, to add environment variables, standard input or
/// pipes before running it.
pub fn morphmix_cmd<I, S>(args: I) -> Command
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let mut command = Command::new(env!("CARGO_BIN_EXE_morphmix"));
    command.args(args);
    command
}

/// Runs the built `morphmix` binary with `args`.
pub fn morphmix<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    morphmix_cmd(args).output().expect("morphmix runs")
}

fn owned<I, S>(args: I) -> Vec<OsString>
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    args.into_iter().map(|a| a.as_ref().to_owned()).collect()
}

/// Runs `morphmix` with `args` and asserts success, returning stdout.
pub fn morphmix_ok<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args = owned(args);
    let out = morphmix(&args);
    assert!(
        out.status.success(),
        "morphmix {:?} failed with {:?}:\n{}",
        args,
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 stdout")
}

/// Runs `morphmix` with `args` and asserts exit code 1, returning stderr.
pub fn morphmix_fails<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args = owned(args);
    let out = morphmix(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "morphmix {args:?} should fail with exit 1; stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "morphmix panicked:\n{stderr}");
    stderr
}
