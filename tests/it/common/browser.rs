//! The system Chromium driven by puppeteer-core (pinned in `tools/package-lock.json`),
//! for the viewer's browser test: `node tools/serve-check.mjs …`.
//!
//! The policy is the validator's, under its own switch: with `MORPHMIX_REQUIRE_BROWSER=1`
//! (CI sets it) a missing Chromium or puppeteer-core fails the test; otherwise the test
//! prints what is missing and how to install it, and [`missing`] says so, so that only a
//! machine without them skips the check. An installed puppeteer-core of another version
//! than `tools/package.json` pins always fails.
#![allow(dead_code)] // not every helper is used in every feature set

use std::path::{Path, PathBuf};

/// Set to 1 to require the browser test's tools.
pub const REQUIRE_ENV: &str = "MORPHMIX_REQUIRE_BROWSER";
const PACKAGE: &str = "puppeteer-core";
const INSTALL_HINT: &str = "run `apt-get install chromium` and `npm ci --prefix tools`";

/// The Chromium binary: `MORPHMIX_CHROMIUM`, else Debian's `/usr/bin/chromium`.
pub fn chromium() -> PathBuf {
    std::env::var_os("MORPHMIX_CHROMIUM").map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from)
}

fn tools_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tools")
}

fn reason() -> Option<String> {
    if !chromium().is_file() {
        return Some(format!("{} is missing", chromium().display()));
    }
    let installed = tools_dir().join("node_modules").join(PACKAGE).join("package.json");
    let Ok(text) = std::fs::read_to_string(&installed) else {
        return Some(format!("{} is missing", installed.display()));
    };
    let manifest = std::fs::read_to_string(tools_dir().join("package.json")).expect("tools/package.json");
    let pinned: serde_json::Value = serde_json::from_str(&manifest).expect("tools/package.json is JSON");
    let found: serde_json::Value = serde_json::from_str(&text).expect("puppeteer-core's package.json is JSON");
    assert_eq!(
        found["version"], pinned["dependencies"][PACKAGE],
        "tools/node_modules holds another {PACKAGE} than tools/package.json pins: {INSTALL_HINT}"
    );
    None
}

/// `true` when the browser test cannot run here and is not required (printed); panics
/// when it is required but cannot run.
#[must_use = "true means the browser was not run"]
pub fn missing() -> bool {
    let Some(reason) = reason() else { return false };
    let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1");
    assert!(!required, "the browser test is required ({REQUIRE_ENV}=1) but cannot run: {reason}; {INSTALL_HINT}");
    eprintln!("browser test not run: {reason}; {INSTALL_HINT}");
    true
}
