//! three-vrm (`@pixiv/three-vrm`, pinned in `tools/package-lock.json`), for integration
//! tests: what a VRM app's expression manager makes of a file.
//!
//! [`expressions`] runs `node tools/vrm-expressions.mjs FILE NAME…` from the crate root
//! and parses its JSON line into a [`Report`]: the expressions three-vrm registered and,
//! for each NAME, every morphed mesh's influences after setting that expression alone to
//! 1 and calling `vrm.update(0)`.
//!
//! The policy when `tools/node_modules` lacks three-vrm (or `node` is missing) is the
//! validator's (`validator.rs`): with `MORPHMIX_REQUIRE_VALIDATOR=1` (CI sets it) the
//! test fails; otherwise it prints "three-vrm not installed: run `npm ci --prefix tools`"
//! and [`expressions`] returns `None`, so `let Some(report) = expressions(…) else
//! { return };` skips only where the JavaScript tools are not installed. An installed
//! three-vrm of another version than `tools/package.json` pins always fails.
#![allow(dead_code)] // not every helper is used in every feature set

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde::Deserialize;

use super::validator::REQUIRE_ENV;

const PACKAGE: &str = "@pixiv/three-vrm";
const INSTALL_HINT: &str = "run `npm ci --prefix tools`";

/// What three-vrm made of one file.
#[derive(Debug, Clone, Deserialize)]
pub struct Report {
    /// three-vrm's meta version: `"0"` or `"1"`; `None` when it found no VRM.
    pub version: Option<String>,
    /// The names its expression manager registered, in its order.
    pub expressions: Vec<String>,
    /// What three-vrm (and GLTFLoader) warned while loading.
    pub warnings: Vec<String>,
    /// One entry per NAME asked for.
    pub checks: Vec<Check>,
}

/// One expression set alone to 1.
#[derive(Debug, Clone, Deserialize)]
pub struct Check {
    /// The expression's name.
    pub name: String,
    /// Whether `getExpression(name)` found it.
    pub found: bool,
    /// Every morphed mesh of the scene, after the update.
    pub influences: Vec<Influences>,
}

/// The morph target influences of one three.js mesh (one glTF primitive of a node).
#[derive(Debug, Clone, Deserialize)]
pub struct Influences {
    /// The glTF node that shows the mesh.
    pub node: Option<usize>,
    /// The glTF mesh.
    pub mesh: usize,
    /// The primitive of that mesh.
    pub primitive: usize,
    /// `morphTargetInfluences`, one per target.
    pub influences: Vec<f64>,
}

impl Report {
    /// The check of `name`; panics when it was not asked for.
    pub fn check(&self, name: &str) -> &Check {
        self.checks.iter().find(|c| c.name == name).unwrap_or_else(|| panic!("{name} was not checked"))
    }
}

fn tools_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tools")
}

/// Why three-vrm cannot run, or `None` when it can. Checked once per test process.
fn missing_reason() -> Option<&'static str> {
    static REASON: OnceLock<Option<String>> = OnceLock::new();
    REASON
        .get_or_init(|| {
            let installed = tools_dir().join("node_modules").join(PACKAGE).join("package.json");
            let Ok(text) = std::fs::read_to_string(&installed) else {
                return Some(format!("{} is missing", installed.display()));
            };
            let manifest = std::fs::read_to_string(tools_dir().join("package.json")).expect("tools/package.json");
            let pinned: serde_json::Value = serde_json::from_str(&manifest).expect("tools/package.json is JSON");
            let found: serde_json::Value = serde_json::from_str(&text).expect("three-vrm's package.json is JSON");
            assert_eq!(
                found["version"], pinned["dependencies"][PACKAGE],
                "tools/node_modules holds another {PACKAGE} than tools/package.json pins: {INSTALL_HINT}"
            );
            match Command::new("node").arg("--version").output() {
                Ok(out) if out.status.success() => None,
                Ok(out) => Some(format!("`node --version` failed: {}", out.status)),
                Err(err) => Some(format!("cannot run `node`: {err}")),
            }
        })
        .as_deref()
}

/// Loads `file` in three-vrm and drives each of `names` alone to 1. `None` when three-vrm
/// is not installed and not required (see the module docs); panics when it is required
/// but missing, or when loading fails.
#[must_use = "None means three-vrm was not run; Some holds the report to assert on"]
pub fn expressions(file: &Path, names: &[&str]) -> Option<Report> {
    if let Some(reason) = missing_reason() {
        let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1");
        assert!(!required, "three-vrm required ({REQUIRE_ENV}=1) but not available: {reason}; {INSTALL_HINT}");
        eprintln!("three-vrm not installed: {INSTALL_HINT} ({reason})");
        return None;
    }
    let file = std::path::absolute(file).expect("absolute path");
    let out = Command::new("node")
        .arg(tools_dir().join("vrm-expressions.mjs"))
        .arg(&file)
        .args(names)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot run node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "tools/vrm-expressions.mjs failed on {} ({}):\n{}{stdout}",
        file.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    Some(
        serde_json::from_str(stdout.trim())
            .unwrap_or_else(|err| panic!("bad vrm-expressions output ({err}): {stdout}")),
    )
}

/// Asserts what setting a new target's expression to 1 must give: influence 1 at the
/// target's index on every primitive of `bound` (mesh → target index) and 0 at every
/// other index and on every other mesh.
#[track_caller]
pub fn assert_drives_only(report: &Report, name: &str, bound: &[(usize, usize)]) {
    let check = report.check(name);
    assert!(check.found, "three-vrm has no expression {name:?}; it has {:?}", report.expressions);
    assert!(!check.influences.is_empty(), "no morphed mesh in the scene");
    for m in &check.influences {
        let index = bound.iter().find(|(mesh, _)| *mesh == m.mesh).map(|&(_, i)| i);
        for (i, &w) in m.influences.iter().enumerate() {
            let expected = if Some(i) == index { 1.0 } else { 0.0 };
            assert_eq!(
                w, expected,
                "{name}: node {:?} mesh {} primitive {} influence {i}",
                m.node, m.mesh, m.primitive
            );
        }
        if let Some(i) = index {
            assert!(i < m.influences.len(), "{name}: mesh {} has {} influences", m.mesh, m.influences.len());
        }
    }
    for &(mesh, _) in bound {
        assert!(check.influences.iter().any(|m| m.mesh == mesh), "{name}: three-vrm shows no mesh {mesh}");
    }
}
