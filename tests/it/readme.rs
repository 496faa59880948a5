//! The README's `check` excerpt is what `check` prints: the code block between
//! `<!-- check-output:begin -->` and `<!-- check-output:end -->` must equal the stdout
//! of `morphmix check samples/scream.yaml -i samples/head_10k.glb`, run from the
//! repository root as a reader would. Output that changes on purpose (a new column, other
//! numbers) fails here until the README shows it.
//!
//! Rewrite the block after an intended change with
//! `MORPHMIX_BLESS=1 cargo test --test it readme::`.

use crate::common::assets::{self, args};

const BEGIN: &str = "<!-- check-output:begin -->\n";
const END: &str = "<!-- check-output:end -->";
const FENCE_OPEN: &str = "```text\n";
const FENCE_CLOSE: &str = "```\n";

/// The stdout of the command the README quotes, run from the repository root.
fn check_output() -> String {
    let out = assets::morphmix_cmd(args!["check", "samples/scream.yaml", "-i", "samples/head_10k.glb"])
        .current_dir(assets::root())
        .output()
        .expect("morphmix runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "morphmix check failed with {:?}:\n{stderr}", out.status.code());
    assert!(stderr.is_empty(), "morphmix check wrote to stderr, which the README does not show:\n{stderr}");
    let stdout = String::from_utf8(out.stdout).expect("utf-8 stdout");
    assert!(stdout.ends_with('\n') && !stdout.contains("```"), "output cannot be quoted in a code block: {stdout:?}");
    stdout
}

/// (text before the block's body, the body, text after it). The body is the code
/// block's content between its fences.
fn split_block(readme: &str) -> (&str, &str, &str) {
    let count = |marker: &str| readme.matches(marker.trim_end()).count();
    assert_eq!((count(BEGIN), count(END)), (1, 1), "README.md must have one `{}` and one `{END}`", BEGIN.trim_end());
    let start = readme.find(BEGIN).expect("the begin marker on a line of its own") + BEGIN.len();
    let end = readme.find(END).expect("the end marker");
    assert!(start <= end, "the end marker comes before the begin marker");
    let block = &readme[start..end];
    let body = block
        .strip_prefix(FENCE_OPEN)
        .and_then(|b| b.strip_suffix(FENCE_CLOSE))
        .unwrap_or_else(|| panic!("the markers must enclose exactly one ```text code block, found:\n{block}"));
    let body_start = start + FENCE_OPEN.len();
    (&readme[..body_start], body, &readme[body_start + body.len()..])
}

#[test]
fn readme_check_excerpt_is_the_real_output() {
    let path = assets::root().join("README.md");
    let fresh = check_output();
    // Other tests rewrite README.md too.
    let _lock = assets::DOCS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let readme = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (before, body, after) = split_block(&readme);
    if std::env::var_os("MORPHMIX_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, format!("{before}{fresh}{after}")).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        return;
    }
    assert!(
        body == fresh,
        "README.md's check excerpt differs from what `morphmix check samples/scream.yaml -i \
         samples/head_10k.glb` prints. If the change is intended, rerun with MORPHMIX_BLESS=1.\n\
         --- README.md\n{body}--- morphmix check\n{fresh}"
    );
}
