//! The Khronos glTF-Validator, for integration tests.
//!
//! [`validate`] runs `node tools/validate.mjs` (the validator version pinned in
//! `tools/package-lock.json`) from the crate root and parses its JSON lines into
//! [`Report`]s, one per file, in the order given.
//!
//! Policy when `tools/node_modules` is not installed (or `node` is missing): with
//! `MORPHMIX_REQUIRE_VALIDATOR=1` (CI sets it) [`validate`] panics, so the test fails;
//! otherwise it prints "validator not installed: run `npm ci --prefix tools`" and returns
//! `None`. A skipped validation therefore has no reports to pass: a test does
//! `let Some(reports) = validate(&[path]) else { return };` and asserts on `reports`,
//! or calls [`assert_valid`]. An installed validator whose version differs from
//! `tools/package.json` is always a panic (`npm ci --prefix tools` fixes it).
//!
//! The self-tests are in `tests/it/validator_selftest.rs`.
#![allow(dead_code)] // not every helper is used in every feature set

use std::fmt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde::Deserialize;

/// Set to `1` to turn a missing validator into a test failure.
pub const REQUIRE_ENV: &str = "MORPHMIX_REQUIRE_VALIDATOR";
const INSTALL_HINT: &str = "run `npm ci --prefix tools`";

/// The validator's findings for one file.
#[derive(Debug, Clone, Deserialize)]
pub struct Report {
    /// The path as given to [`validate`].
    pub file: PathBuf,
    pub errors: usize,
    pub warnings: usize,
    pub infos: usize,
    pub hints: usize,
    /// Every issue of every severity (the validator runs without an issue cap).
    pub messages: Vec<Message>,
}

/// One issue. `severity`: 0 error, 1 warning, 2 info, 3 hint.
#[derive(Debug, Clone, Deserialize)]
pub struct Message {
    /// The validator's issue code, e.g. `ACCESSOR_MIN_MISMATCH` (see
    /// `tools/node_modules/gltf-validator/ISSUES.md`); `IO_ERROR` or `VALIDATOR_FAILED`
    /// when the file could not be read or was refused.
    pub code: String,
    pub severity: u8,
    /// JSON pointer into the asset; empty when the issue has none.
    pub pointer: String,
    pub message: String,
    /// Byte offset, for issues in binary data (GLB container, buffers).
    #[serde(default)]
    pub offset: Option<u64>,
}

impl Report {
    /// The messages of severity 0.
    pub fn error_messages(&self) -> impl Iterator<Item = &Message> {
        self.messages.iter().filter(|m| m.severity == 0)
    }

    /// Whether an issue with this code was reported, at any severity.
    pub fn has_code(&self, code: &str) -> bool {
        self.messages.iter().any(|m| m.code == code)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} errors, {} warnings, {} infos, {} hints",
            self.file.display(),
            self.errors,
            self.warnings,
            self.infos,
            self.hints
        )?;
        for m in &self.messages {
            let severity = ["error", "warning", "info", "hint"].get(usize::from(m.severity)).unwrap_or(&"?");
            write!(f, "  {severity} {} {}: {}", m.code, m.pointer, m.message)?;
            if let Some(offset) = m.offset {
                write!(f, " (at byte {offset})")?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

fn tools_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tools")
}

/// Whether `node` runs and the pinned validator is installed in `tools/node_modules`.
/// Panics when an installed validator is not the pinned version.
pub fn validator_available() -> bool {
    missing_reason().is_none()
}

/// Why the validator cannot run, or `None` when it can. Checked once per test process.
fn missing_reason() -> Option<&'static str> {
    static REASON: OnceLock<Option<String>> = OnceLock::new();
    REASON
        .get_or_init(|| {
            let installed = tools_dir().join("node_modules/gltf-validator/package.json");
            if !installed.is_file() {
                return Some(format!("{} is missing", installed.display()));
            }
            check_pinned_version(&installed);
            match Command::new("node").arg("--version").output() {
                Ok(out) if out.status.success() => None,
                Ok(out) => Some(format!("`node --version` failed: {}", out.status)),
                Err(err) => Some(format!("cannot run `node`: {err}")),
            }
        })
        .as_deref()
}

/// Panics when the installed validator is not the version `tools/package.json` pins.
fn check_pinned_version(installed: &Path) {
    let read_json = |path: &Path| -> serde_json::Value {
        let text = std::fs::read_to_string(path).unwrap_or_else(|err| panic!("cannot read {}: {err}", path.display()));
        serde_json::from_str(&text).unwrap_or_else(|err| panic!("{} is not JSON: {err}", path.display()))
    };
    let pinned =
        read_json(&tools_dir().join("package.json"))["dependencies"]["gltf-validator"].as_str().map(str::to_owned);
    let found = read_json(installed)["version"].as_str().map(str::to_owned);
    assert_eq!(
        found, pinned,
        "tools/node_modules holds gltf-validator {found:?}, tools/package.json pins \
         {pinned:?}: {INSTALL_HINT}"
    );
}

/// Validates `files` (`.gltf`, `.glb`, `.vrm`) with the pinned Khronos validator.
///
/// Returns one [`Report`] per file, in order, or `None` when the validator is not
/// installed and `MORPHMIX_REQUIRE_VALIDATOR` is not `1` (see the module docs).
/// Panics when it is required but missing, or when the validator itself fails.
#[must_use = "None means the validation was skipped; Some holds the reports to assert on"]
pub fn validate(files: &[&Path]) -> Option<Vec<Report>> {
    if let Some(reason) = missing_reason() {
        let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1");
        assert!(
            !required,
            "glTF validator required ({REQUIRE_ENV}=1) but not available: {reason}; \
             {INSTALL_HINT}"
        );
        eprintln!("validator not installed: {INSTALL_HINT} ({reason})");
        return None;
    }
    if files.is_empty() {
        return Some(Vec::new());
    }
    let absolute: Vec<PathBuf> = files.iter().map(|f| std::path::absolute(f).expect("absolute path")).collect();
    let out = Command::new("node")
        .arg(tools_dir().join("validate.mjs"))
        .arg("--")
        .args(&absolute)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot run node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // validate.mjs exits 0 (no errors) or 1 (some file has errors); anything else is a
    // failure of the validator itself.
    assert!(matches!(out.status.code(), Some(0 | 1)), "tools/validate.mjs failed ({}):\n{stderr}{stdout}", out.status);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines.len(),
        files.len(),
        "tools/validate.mjs printed {} reports for {} files:\n{stderr}{stdout}",
        lines.len(),
        files.len()
    );
    let reports = lines
        .iter()
        .zip(files)
        .map(|(line, file)| {
            let mut report: Report =
                serde_json::from_str(line).unwrap_or_else(|err| panic!("bad validator output ({err}): {line}"));
            report.file = file.to_path_buf();
            report
        })
        .collect();
    Some(reports)
}

/// Asserts that every file validates without errors (warnings, infos and hints are
/// allowed), printing the full reports otherwise. Skips, with the message of
/// [`validate`], when the validator is not installed and not required.
#[track_caller]
pub fn assert_valid(files: &[&Path]) {
    let Some(reports) = validate(files) else {
        return;
    };
    let failed: Vec<String> = reports.iter().filter(|r| r.errors > 0).map(Report::to_string).collect();
    assert!(failed.is_empty(), "glTF validator errors:\n{}", failed.concat());
}
