//! Bounded work: numbers a recipe gives that 32-bit floats cannot carry, recipes that
//! would need more memory than the machine has, thread counts, and recipe or manifest
//! paths that are not files. Each ends in an error with a message — never a NaN output
//! at exit 0, an allocator abort or a hang.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::assets::{self, args};

fn head() -> PathBuf {
    assets::root().join("samples/head_10k.glb")
}

fn write_recipe(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("recipe.yaml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs morphmix and asserts exit 1 and no output file, returning stderr.
fn fails_without_output(args: &[&std::ffi::OsStr], out: &Path) -> String {
    let run = assets::morphmix(args);
    let err = String::from_utf8_lossy(&run.stderr).into_owned();
    assert_eq!(run.status.code(), Some(1), "{args:?}: {err}");
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
    err
}

#[test]
fn numbers_beyond_32_bit_floats_are_recipe_errors_at_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let mouth = "regions:\n  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }\n";
    for (targets, place, field) in [
        // Each number alone is beyond f32.
        (
            "  - { name: t, regions: [ { region: mouth, target: disgust, strength: 1e39 } ] }\n",
            "recipe.yaml:5:",
            "strength",
        ),
        ("  - { name: t, regions: [ { region: mouth, target: {disgust: 1e308} } ] }\n", "recipe.yaml:5:", "disgust"),
        (
            "  - { name: t, base: {yawn: -1e39}, regions: [ { region: mouth, target: disgust } ] }\n",
            "recipe.yaml:5:",
            "yawn",
        ),
        // Each fits; their product does not: blamed on the recipe's numbers, not the asset.
        (
            "  - { name: t, regions: [ { region: mouth, target: {disgust: 3e38}, strength: 3e38 } ] }\n",
            "recipe.yaml:5:",
            "strength",
        ),
    ] {
        let recipe = write_recipe(dir.path(), &format!("version: 1\n{mouth}targets:\n{targets}"));
        let err = fails_without_output(&args!["build", recipe, "-i", head(), "-o", out], &out);
        assert!(err.contains(place) && err.contains(field), "{targets}: {err}");
        assert!(!err.contains("re-export"), "the asset is not to blame: {err}");
        let check = assets::morphmix(args!["check", recipe, "-i", head()]);
        assert_eq!(check.status.code(), Some(1), "check agrees: {}", String::from_utf8_lossy(&check.stderr));
    }
}

fn many_targets(n: usize) -> String {
    let mut text = String::from(
        "version: 1\nregions:\n  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }\ntargets:\n",
    );
    for i in 0..n {
        text.push_str(&format!("  - {{ name: t{i}, regions: [ {{ region: mouth, target: disgust }} ] }}\n"));
    }
    text
}

/// `prlimit --as=BYTES` before `args`, where util-linux's prlimit is installed.
fn under_address_space_cap(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let prlimit = ["/usr/bin/prlimit", "/bin/prlimit"].into_iter().find(|p| Path::new(p).exists());
    let mut command = match prlimit {
        Some(prlimit) => {
            let mut c = std::process::Command::new(prlimit);
            c.arg("--as=4000000000").arg(env!("CARGO_BIN_EXE_morphmix"));
            c
        }
        None if std::env::var_os("MORPHMIX_REQUIRE_FAULTS").is_some_and(|v| v == "1") => {
            panic!("prlimit is missing, and MORPHMIX_REQUIRE_FAULTS=1 requires it")
        }
        None => {
            eprintln!("prlimit is missing: running without an address-space cap");
            std::process::Command::new(env!("CARGO_BIN_EXE_morphmix"))
        }
    };
    command.args(args).output().unwrap()
}

#[test]
fn recipes_too_large_for_memory_are_refused_with_the_estimate_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let huge = write_recipe(dir.path(), &many_targets(20_000));
    let run = under_address_space_cap(&args!["build", huge, "-i", head(), "-o", out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "exit 1 with a message, not an abort: {err}");
    assert!(err.contains("20000 targets") && err.contains("MiB of memory") && err.contains("--max-memory"), "{err}");
    assert!(!out.exists());

    let splits: String =
        (0..2000).map(|i| format!("  - {{ targets: all_symmetric, name: \"{{target}}S{i}{{side}}\" }}\n")).collect();
    let split_recipe = write_recipe(dir.path(), &format!("version: 1\ntargets: []\nsplits:\n{splits}"));
    let run = under_address_space_cap(&args!["build", split_recipe, "-i", head(), "-o", out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(err.contains("2000 splits") && err.contains("MiB of memory"), "{err}");

    // The limit is the flag's: a small recipe passes by default and fails below its need.
    let small = write_recipe(dir.path(), &many_targets(2));
    let err = fails_without_output(&args!["build", small, "-i", head(), "-o", out, "--max-memory", "100000"], &out);
    assert!(err.contains("more than the limit of 1 MiB"), "{err}");
    assets::morphmix_ok(args!["build", small, "-i", head(), "-o", out]);
}

#[test]
fn thread_counts_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("jobs.yaml");
    std::fs::write(&manifest, "jobs: []\n").unwrap();
    for threads in ["100000", "0", "many"] {
        let run = assets::morphmix(args!["batch", manifest, "--threads", threads]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "--threads {threads}: {err}");
        assert!(err.contains("--threads"), "{err}");
    }
    assets::morphmix_ok(args!["batch", manifest, "--threads", "7"]);
}

#[cfg(unix)]
#[test]
fn recipes_and_manifests_must_be_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("recipe.yaml");
    let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(status.success());
    // A bound on a hang, the point of this test; the refusal itself takes milliseconds.
    let bounded = |args: &[&std::ffi::OsStr]| {
        let started = Instant::now();
        let mut child = assets::morphmix_cmd(args).stderr(std::process::Stdio::piped()).spawn().unwrap();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                let mut err = String::new();
                std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
                return (status.code(), err);
            }
            if started.elapsed() > Duration::from_secs(30) {
                let _ = child.kill();
                panic!("morphmix {args:?} hung");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    for path in [fifo.as_path(), Path::new("/dev/zero"), dir.path()] {
        let (code, err) = bounded(&args!["check", path, "-i", head()]);
        assert_eq!(code, Some(1), "{}: {err}", path.display());
        assert!(err.contains("regular file") || err.contains("is a folder") || err.contains("not a file"), "{err}");
        let (code, err) = bounded(&args!["batch", path]);
        assert_eq!(code, Some(1), "{}: {err}", path.display());
    }
    let big = dir.path().join("big.yaml");
    let file = std::fs::File::create(&big).unwrap();
    file.set_len(morphmix::recipe::MAX_RECIPE_BYTES as u64 + 1).unwrap();
    let (code, err) = bounded(&args!["check", big, "-i", head()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("more than the"), "{err}");
}
