//! README's promises about the command line that no other module holds: `--fsync`
//! flushes outputs before the rename, `--timings` accounts for the run, colours follow
//! the terminal and `NO_COLOR`, `mask` creates the output's folder, a build keeps the
//! bytes of every bufferView it does not touch, and the thread count never reaches the
//! output bytes.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::assets::{self, args};

fn samples(name: &str) -> PathBuf {
    assets::root().join("samples").join(name)
}

/// A tool the test needs from the system; missing, it is a failure under
/// `MORPHMIX_REQUIRE_FAULTS=1` (CI installs them) and otherwise says so and skips.
fn system_tool(path: &str) -> Option<&str> {
    if Path::new(path).exists() {
        return Some(path);
    }
    if std::env::var_os("MORPHMIX_REQUIRE_FAULTS").is_some_and(|v| v == "1") {
        panic!("{path} is missing, and MORPHMIX_REQUIRE_FAULTS=1 requires it");
    }
    eprintln!("not tested: {path} is missing");
    None
}

/// The `fsync`/`fdatasync` calls of `morphmix ARGS`, as strace records them.
fn sync_calls(strace: &str, args: &[&std::ffi::OsStr]) -> Vec<String> {
    let log = tempfile::NamedTempFile::new().unwrap();
    let status = Command::new(strace)
        .args(["-f", "-qq", "-e", "trace=fsync,fdatasync,syncfs", "-o"])
        .arg(log.path())
        .arg(env!("CARGO_BIN_EXE_morphmix"))
        .args(args)
        .status()
        .unwrap();
    assert!(status.success(), "morphmix {args:?} under strace");
    std::fs::read_to_string(log.path())
        .unwrap()
        .lines()
        .filter(|l| l.contains("sync") && l.contains("= 0"))
        .map(str::to_owned)
        .collect()
}

#[test]
fn fsync_flushes_every_output_and_only_when_asked() {
    let Some(strace) = system_tool("/usr/bin/strace") else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let (recipe, head) = (samples("scream.yaml"), samples("head_10k.glb"));
    let flushed = sync_calls(strace, &args!["build", recipe, "-i", head, "-o", out, "--fsync"]);
    assert_eq!(flushed.len(), 1, "one flush for the one output file: {flushed:?}");
    let copied = sync_calls(strace, &args!["copy", head, dir.path().join("split.gltf"), "--fsync"]);
    assert_eq!(copied.len(), 2, "the .gltf and its .bin: {copied:?}");
    let plain = sync_calls(strace, &args!["build", recipe, "-i", head, "-o", out]);
    assert!(plain.is_empty(), "no flush without --fsync: {plain:?}");
}

/// The `--timings` table: (phase, milliseconds) rows, then sum, wall and other.
fn timing_rows(stderr: &str) -> Vec<(String, f64)> {
    stderr
        .lines()
        .skip_while(|l| !l.starts_with("phase"))
        .skip(1)
        .filter_map(|l| {
            let (name, rest) = l.split_at(l.find(|c: char| c.is_ascii_digit())?);
            let ms = rest.split_whitespace().next()?.parse::<f64>().ok()?;
            Some((name.trim().to_owned(), ms))
        })
        .collect()
}

#[test]
fn timings_account_for_every_phase_and_the_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    for run in [
        args!["build", samples("scream.yaml"), "-i", samples("head_10k.glb"), "-o", out, "--timings"].to_vec(),
        args!["check", samples("scream.yaml"), "-i", samples("head_10k.glb"), "--timings"].to_vec(),
        args!["copy", samples("head_10k.glb"), out, "--timings"].to_vec(),
    ] {
        let output = assets::morphmix(&run);
        assert!(output.status.success());
        let rows = timing_rows(&String::from_utf8_lossy(&output.stderr));
        let get = |name: &str| rows.iter().find(|(n, _)| n == name).map(|(_, ms)| *ms);
        for phase in morphmix::timings::Phase::ALL {
            assert!(get(phase.name()).is_some(), "{run:?}: no row for {}: {rows:?}", phase.name());
        }
        let phases: f64 = morphmix::timings::Phase::ALL.iter().filter_map(|p| get(p.name())).sum();
        let (sum, wall, other) = (get("sum").unwrap(), get("wall").unwrap(), get("other").unwrap());
        // The table rounds each row to 0.1 ms.
        let rounding = 0.06 * (rows.len() as f64);
        assert!((phases - sum).abs() <= rounding, "{run:?}: the phases add up to the sum: {rows:?}");
        assert!(sum <= wall + rounding && (wall - sum - other).abs() <= rounding, "{run:?}: {rows:?}");
        assert!(get("read").unwrap() > 0.0 && wall > 0.0, "{run:?}: {rows:?}");
    }
    // A failing run still shows where its time went.
    let failed = assets::morphmix(args!["copy", samples("scream.yaml"), out, "--timings"]);
    assert_eq!(failed.status.code(), Some(1));
    assert!(timing_rows(&String::from_utf8_lossy(&failed.stderr)).iter().any(|(n, _)| n == "wall"));
}

/// stderr of `morphmix ARGS` run on a terminal (util-linux `script` gives it one),
/// with `NO_COLOR` set to `no_color` or unset.
fn on_a_terminal(script: &str, args: &str, no_color: Option<&str>) -> String {
    let mut command = Command::new(script);
    command.args(["-q", "-e", "-c", &format!("{} {args}", env!("CARGO_BIN_EXE_morphmix")), "/dev/null"]);
    command.env_remove("NO_COLOR");
    if let Some(value) = no_color {
        command.env("NO_COLOR", value);
    }
    let output = command.output().unwrap();
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn colours_only_on_a_terminal_and_never_with_no_color() {
    let failing = "copy /nonexistent/in.glb /tmp/morphmix-never-written.glb";
    // Not a terminal: plain.
    let piped = assets::morphmix(["copy", "/nonexistent/in.glb", "/tmp/morphmix-never-written.glb"]);
    let plain = String::from_utf8_lossy(&piped.stderr);
    assert!(plain.starts_with("error:") && !plain.contains('\u{1b}'), "{plain:?}");
    let Some(script) = system_tool("/usr/bin/script") else { return };
    let coloured = on_a_terminal(script, failing, None);
    assert!(coloured.contains("\u{1b}[1;31merror:\u{1b}[0m"), "red on a terminal: {coloured:?}");
    let off = on_a_terminal(script, failing, Some("1"));
    assert!(off.contains("error:") && !off.contains('\u{1b}'), "NO_COLOR=1: {off:?}");
    // no-color.org: an empty NO_COLOR does not count.
    let empty = on_a_terminal(script, failing, Some(""));
    assert!(empty.contains('\u{1b}'), "NO_COLOR= (empty): {empty:?}");
}

#[test]
fn mask_creates_the_output_folder_and_the_textures_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("new/deeper/head.glb");
    assets::morphmix_ok(args!["mask", samples("brows_and_mouth.yaml"), "-i", samples("head_10k.glb"), "-o", out]);
    assert!(out.is_file());
    let masks: Vec<_> = std::fs::read_dir(dir.path().join("new/deeper/masks")).unwrap().flatten().collect();
    assert!(!masks.is_empty(), "the mask textures went beside the output");
}

/// (byteOffset, byteLength) of every bufferView of a GLB, and its BIN chunk.
fn views_and_bin(path: &Path) -> (Vec<(usize, usize)>, Vec<u8>) {
    let asset = morphmix::gltf::Asset::load(path, &Default::default()).unwrap();
    let views = asset
        .array("bufferViews")
        .iter()
        .map(|v| {
            let n = |k: &str| v.get(k).and_then(serde_json::Value::as_u64).unwrap_or(0) as usize;
            (n("byteOffset"), n("byteLength"))
        })
        .collect();
    (views, asset.buffers()[0].to_vec())
}

#[test]
fn a_build_keeps_the_bytes_of_every_view_it_does_not_touch() {
    let dir = tempfile::tempdir().unwrap();
    let input = samples("head_10k.glb");
    for recipe in ["scream.yaml", "brows_and_mouth.yaml", "blink_split.yaml"] {
        let out = dir.path().join(format!("{recipe}.glb"));
        assets::morphmix_ok(args!["build", samples(recipe), "-i", input, "-o", out]);
        let (old_views, old_bin) = views_and_bin(&input);
        let (new_views, new_bin) = views_and_bin(&out);
        assert!(new_views.len() > old_views.len(), "{recipe}: new views are appended");
        assert_eq!(&new_views[..old_views.len()], &old_views[..], "{recipe}: every old view where it was");
        assert_eq!(&new_bin[..old_bin.len()], &old_bin[..], "{recipe}: the old BIN bytes unchanged");
    }
}

#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for threads in ["1", "2", "7"] {
        let out = dir.path().join(format!("{threads}.glb"));
        let status = assets::morphmix_cmd(args![
            "build",
            samples("face_portable.yaml"),
            "-i",
            samples("head_100k.glb"),
            "-o",
            out
        ])
        .env("RAYON_NUM_THREADS", threads)
        .status()
        .unwrap();
        assert!(status.success());
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert!(outputs[0] == outputs[1] && outputs[1] == outputs[2], "1, 2 and 7 threads give the same bytes");
}
