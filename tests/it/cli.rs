//! The command line's own conventions: exit codes by kind (2 for a request that cannot be
//! carried out as given, 1 for a failure), `-q` and `-v`, and shell completions.

use crate::common::assets::{self, args};

fn head() -> std::path::PathBuf {
    assets::root().join("samples/head_10k.glb")
}

/// Runs morphmix and returns (exit code, stderr), asserting it did not panic.
fn run(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let out = assets::morphmix(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code(), stderr)
}

#[test]
fn requests_that_cannot_be_carried_out_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run(&args!["preview", head(), "-o", dir.path().join("x.png")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("needs --target"), "{err}");
    assert!(!dir.path().join("x.png").exists());

    let (code, err) = run(&args!["copy", head(), dir.path()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is a folder"), "{err}");

    let (code, err) = run(&args!["build", "--no-such-flag"]);
    assert_eq!(code, Some(2), "{err}");

    // A failure of the work itself is 1: a recipe that names an unknown target.
    let recipe = dir.path().join("r.yaml");
    std::fs::write(&recipe, "version: 1\ntargets:\n  - { name: x, regions: [ { region: { sphere: { center: [0, 0, 0], radius: 1 } }, target: jawOpne } ] }\n").unwrap();
    let (code, err) = run(&args!["check", recipe, "-i", head()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("jawOpen"), "the hint names the close target: {err}");
}

#[test]
fn quiet_keeps_errors_only_and_verbose_adds_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("everything.yaml");
    // A region that covers the whole head warns: there is no border to grow.
    std::fs::write(
        &recipe,
        "version: 1\nregions:\n  all: { box: { min: [-1, -1, -1], max: [1, 1, 1] } }\ntargets:\n  - { name: everything, regions: [ { region: all, target: jawOpen } ] }\n",
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let (code, normal) = run(&args!["build", recipe, "-i", head(), "-o", out]);
    assert_eq!(code, Some(0), "{normal}");
    assert!(normal.contains("added target \"everything\" to mesh 0 (1 region)"), "{normal}");
    assert!(normal.contains("warning:") && normal.contains("covers the whole mesh"), "{normal}");
    assert!(!normal.contains("selected"), "the report is for -v only: {normal}");

    let (code, quiet) = run(&args!["-q", "build", recipe, "-i", head(), "-o", out]);
    assert_eq!(code, Some(0), "{quiet}");
    assert_eq!(quiet, "", "-q prints nothing on success");

    let (code, verbose) = run(&args!["build", recipe, "-i", head(), "-o", out, "--verbose"]);
    assert_eq!(code, Some(0), "{verbose}");
    assert!(verbose.contains("region all") && verbose.contains("selected"), "{verbose}");

    // Errors are printed even with -q, without colour when stderr is not a terminal.
    let (code, err) = run(&args!["-q", "check", dir.path().join("missing.yaml"), "-i", head()]);
    assert_eq!(code, Some(1));
    assert!(err.starts_with("error: "), "{err}");
}

#[test]
fn completions_name_every_command() {
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let script = assets::morphmix_ok(args!["completions", shell]);
        for command in ["inspect", "copy", "build", "batch", "mask", "preview", "check", "schema", "completions"] {
            assert!(script.contains(command), "{shell} completions lack {command}");
        }
        assert!(script.contains("allow-outside-uris"), "{shell} completions lack the flags");
    }
}
