//! Faults of the file system and the process: a missing or read-only output folder, a
//! full disk, an output path that is not a regular file, and a run killed midway. In
//! every case the input is unchanged, the output path holds either nothing, the old
//! file or the complete new one (never a partial file), and the message says what
//! happened.
//!
//! Tests run as root in CI, where file permissions do not apply: the permission case
//! then runs morphmix as an unprivileged user (`setpriv`), a read-only folder is a
//! read-only tmpfs mount, and a full disk a 64 KiB tmpfs. Where one of these is not
//! possible (not root, no CAP_SYS_ADMIN, no `setpriv`), the case says so on stderr and
//! checks only what it can — unless `MORPHMIX_REQUIRE_FAULTS=1` (which `.ci/run` sets),
//! where a case that cannot run fails instead of passing untested.
//!
//! Every test prints a table `fault → outcome` (see it with `--nocapture`).

use std::ffi::OsString;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::assets::{self, args};
use crate::common::fixtures;

fn print_table(title: &str, rows: &[(String, String)]) {
    let mut table = format!("\n{title}\n| fault | outcome |\n| --- | --- |\n");
    for (fault, outcome) in rows {
        table += &format!("| {fault} | {} |\n", outcome.replace('|', "\\|").replace('\n', " "));
    }
    eprintln!("{table}");
}

/// The first line of an error, without `error: ` and `dir`'s path.
fn headline(stderr: &str, dir: &Path) -> String {
    let line = stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
    line.trim_start_matches("error: ").replace(&format!("{}/", dir.display()), "")
}

fn tmp_files(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    entries.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".tmp")).collect()
}

/// Records a case that cannot run here, or fails under `MORPHMIX_REQUIRE_FAULTS=1`.
fn not_tested(rows: &mut Vec<(String, String)>, case: &str, why: &str) {
    if std::env::var_os("MORPHMIX_REQUIRE_FAULTS").is_some_and(|v| v == "1") {
        panic!("{case}: not tested ({why}), and MORPHMIX_REQUIRE_FAULTS=1 requires it");
    }
    rows.push((case.to_owned(), format!("not tested: {why}")));
}

/// `setpriv`, to run a command as the unprivileged `nobody` where this test is root.
fn setpriv() -> Option<&'static str> {
    ["/usr/bin/setpriv", "/bin/setpriv"].into_iter().find(|p| Path::new(p).exists())
}

/// True when permission bits bind this process: it cannot create a file in a 0o555
/// folder. False as root (CAP_DAC_OVERRIDE), the usual case in CI.
fn permissions_apply() -> bool {
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    let probe = std::fs::write(locked.join("probe"), b"x");
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
    probe.is_err()
}

/// A tmpfs mounted for the test's lifetime, unmounted on drop (also when the test
/// fails). `None` when mounting is not allowed here.
struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    fn mount(options: &str) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(dir.path())
            .stderr(Stdio::piped())
            .output();
        match out {
            Ok(out) if out.status.success() => Some(Tmpfs { dir }),
            Ok(out) => {
                eprintln!("cannot mount a tmpfs ({options}): {}", String::from_utf8_lossy(&out.stderr).trim());
                None
            }
            Err(e) => {
                eprintln!("cannot run mount: {e}");
                None
            }
        }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

/// A folder with the inputs: `tri.glb` (the fixture triangle), the 10k head and a
/// recipe for it.
struct Inputs {
    dir: tempfile::TempDir,
}

impl Inputs {
    fn new() -> Inputs {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("tri.glb"), fixtures::triangle_glb()).unwrap();
        std::fs::copy(assets::root().join("samples/head_10k.glb"), dir.path().join("head.glb")).unwrap();
        std::fs::copy(assets::root().join("samples/scream.yaml"), dir.path().join("scream.yaml")).unwrap();
        Inputs { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// The bytes of every input file, to compare after a run.
    fn snapshot(&self) -> Vec<(String, Vec<u8>)> {
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .flatten()
            .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
            .collect();
        files.sort();
        files
    }

    fn build_args(&self, out: &Path) -> Vec<OsString> {
        args!["build", self.path("scream.yaml"), "-i", self.path("head.glb"), "-o", out].map(OsString::from).into()
    }

    fn copy_args(&self, out: &Path) -> Vec<OsString> {
        args!["copy", self.path("head.glb"), out].map(OsString::from).into()
    }
}

/// Runs a failing command and checks the invariants: exit 1 and no panic, the message
/// contains `expected`, the inputs unchanged, and `out` holding exactly `old` (None:
/// no file) with no temporary file beside it. Returns the message.
fn fails_cleanly(inputs: &Inputs, args: &[OsString], out: &Path, old: Option<&[u8]>, expected: &[&str]) -> String {
    let before = inputs.snapshot();
    let stderr = assets::morphmix_fails(args);
    for e in expected {
        assert!(stderr.contains(e), "{:?}: {stderr:?} should contain {e:?}", args[0]);
    }
    assert!(inputs.snapshot() == before, "the inputs changed");
    match old {
        None => assert!(std::fs::symlink_metadata(out).is_err(), "{} exists after a failure", out.display()),
        Some(old) => assert_eq!(std::fs::read(out).unwrap(), old, "the old output was changed"),
    }
    if let Some(dir) = out.parent() {
        assert!(tmp_files(dir).is_empty(), "temporary files left in {}: {:?}", dir.display(), tmp_files(dir));
    }
    headline(&stderr, inputs.dir.path())
}

#[test]
fn missing_output_folder() {
    let inputs = Inputs::new();
    let out = inputs.path("no/such/folder/out.glb");
    let mut rows = Vec::new();
    // `build` creates a missing output folder, as build systems expect (tests/it/load_checks.rs);
    // `copy` is not a build step and refuses.
    let message = fails_cleanly(
        &inputs,
        &inputs.copy_args(&out),
        &out,
        None,
        &["no/such/folder", "the output folder does not exist"],
    );
    rows.push(("copy: output folder missing".to_owned(), message));
    print_table("Missing output folder", &rows);
}

#[test]
fn output_folder_that_cannot_be_written() {
    let inputs = Inputs::new();
    let mut rows = Vec::new();

    // The parent of the output is a file: works as root too.
    let out = inputs.path("scream.yaml/out.glb");
    for (command, args) in [("build", inputs.build_args(&out)), ("copy", inputs.copy_args(&out))] {
        let message = fails_cleanly(&inputs, &args, &out, None, &["scream.yaml", "cannot write the output"]);
        rows.push((format!("{command}: the output's parent is a file"), message));
    }

    // A 0o555 folder: as this user where permissions apply, else (as root) as `nobody`.
    let locked = tempfile::tempdir().unwrap();
    std::fs::set_permissions(locked.path(), std::fs::Permissions::from_mode(0o555)).unwrap();
    let out = locked.path().join("out.glb");
    if permissions_apply() {
        for (command, args) in [("build", inputs.build_args(&out)), ("copy", inputs.copy_args(&out))] {
            let message = fails_cleanly(&inputs, &args, &out, None, &["out.glb", "Permission denied"]);
            rows.push((format!("{command}: output folder chmod 0o555"), message));
        }
    } else if let Some(setpriv) = setpriv() {
        // `nobody` must be able to read the inputs and reach the binary.
        std::fs::set_permissions(inputs.dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        for (command, args) in [("build", inputs.build_args(&out)), ("copy", inputs.copy_args(&out))] {
            let before = inputs.snapshot();
            let run = Command::new(setpriv)
                .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
                .arg(env!("CARGO_BIN_EXE_morphmix"))
                .args(&args)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&run.stderr);
            assert_eq!(run.status.code(), Some(1), "{command} as nobody: {stderr}");
            assert!(stderr.contains("out.glb") && stderr.contains("Permission denied"), "{stderr}");
            assert!(inputs.snapshot() == before, "the inputs changed");
            assert!(std::fs::symlink_metadata(&out).is_err() && tmp_files(locked.path()).is_empty());
            rows.push((format!("{command} as nobody: output folder chmod 0o555"), headline(&stderr, locked.path())));
        }
    } else {
        not_tested(&mut rows, "output folder chmod 0o555", "running as root without setpriv");
    }
    std::fs::set_permissions(locked.path(), std::fs::Permissions::from_mode(0o755)).unwrap();

    // A read-only file system: binds root too.
    match Tmpfs::mount("ro,size=64k") {
        Some(ro) => {
            let out = ro.path().join("out.glb");
            for (command, args) in [("build", inputs.build_args(&out)), ("copy", inputs.copy_args(&out))] {
                let message = fails_cleanly(&inputs, &args, &out, None, &["out.glb", "Read-only file system"]);
                rows.push((format!("{command}: output folder on a read-only tmpfs"), message));
            }
        }
        None => not_tested(&mut rows, "output folder on a read-only tmpfs", "mount refused"),
    }
    print_table("Output folder that cannot be written", &rows);
}

#[test]
fn disk_full() {
    let inputs = Inputs::new();
    let mut rows = Vec::new();
    // 64 KiB of space; the outputs are ~430 KB.
    let Some(tiny) = Tmpfs::mount("size=64k") else {
        not_tested(&mut rows, "64 KiB tmpfs", "mount refused");
        print_table("Disk full", &rows);
        return;
    };
    for (command, args) in [
        ("build", inputs.build_args(&tiny.path().join("out.glb"))),
        ("copy", inputs.copy_args(&tiny.path().join("out.glb"))),
    ] {
        let out = tiny.path().join("out.glb");
        let message = fails_cleanly(&inputs, &args, &out, None, &["No space left on device"]);
        rows.push((format!("{command}: 64 KiB tmpfs, no old output"), message));
    }
    // An old output (10 KB) is kept whole when the new one does not fit.
    let old: Vec<u8> = (0..10_000u32).map(|i| (i % 251) as u8).collect();
    let out = tiny.path().join("old.glb");
    std::fs::write(&out, &old).unwrap();
    for (command, args) in [("build", inputs.build_args(&out)), ("copy", inputs.copy_args(&out))] {
        let message = fails_cleanly(&inputs, &args, &out, Some(&old), &["No space left on device"]);
        rows.push((format!("{command}: 64 KiB tmpfs, old output present"), format!("{message}; old output intact")));
    }
    // A .gltf output is several files (JSON, .bin) committed together: none may land.
    let out = tiny.path().join("split.gltf");
    let message = fails_cleanly(&inputs, &inputs.copy_args(&out), &out, None, &["No space left on device"]);
    assert!(!tiny.path().join("split.bin").exists(), "split.bin was written without its .gltf");
    rows.push(("copy to .gltf + .bin: 64 KiB tmpfs".into(), format!("{message}; neither file written")));
    print_table("Disk full", &rows);
}

/// `/dev/full` as OUT is no disk-full test: morphmix writes a temporary file beside OUT
/// and renames it over OUT, so renaming would *replace* a device node (as root, `copy
/// a.glb /dev/null` would replace /dev/null). Anything at OUT that is not a regular
/// file is refused instead: this makes a node in a temporary folder (never the real
/// /dev) and checks that it is still that node afterwards.
#[test]
fn device_node_as_output() {
    let inputs = Inputs::new();
    let dir = tempfile::tempdir().unwrap();
    let node = dir.path().join("full");
    let made = Command::new("mknod").arg(&node).args(["c", "1", "7"]).status().is_ok_and(|s| s.success());
    if !made {
        let mut rows = Vec::new();
        not_tested(&mut rows, "char device 1:7 at OUT", "mknod refused");
        print_table("Device node as output", &rows);
        return;
    }
    use std::os::unix::fs::{FileTypeExt as _, MetadataExt as _};
    let device_of = |path: &Path| {
        let meta = std::fs::symlink_metadata(path).unwrap();
        (meta.file_type().is_char_device(), meta.rdev())
    };
    let node_before = device_of(&node);
    assert!(node_before.0);
    let before = inputs.snapshot();
    let out = assets::morphmix(args!["copy", inputs.path("tri.glb"), node]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "a device node at OUT is a usage error: {stderr}");
    assert!(stderr.contains("not a regular file"), "{stderr}");
    assert_eq!(device_of(&node), node_before, "the node is still the same device");
    assert!(inputs.snapshot() == before, "the inputs changed");
    assert!(tmp_files(dir.path()).is_empty(), "temporary files left: {:?}", tmp_files(dir.path()));
    print_table(
        "Device node as output",
        &[(
            "`copy tri.glb DIR/full` (mknod c 1 7)".into(),
            format!("exit 2, node kept: {}", headline(&stderr, dir.path())),
        )],
    );
}

/// SIGKILL during `build` on the 100k head, at several moments. The temporary file has
/// no name until just before its rename, but a kill in that moment leaves
/// `.out.glb.PID.N.tmp` (reported here; the next save of OUT removes it, which
/// `no_clobber.rs` tests); OUT is always either the old file or the complete new one,
/// and the input is unchanged.
#[test]
fn interrupted_build() {
    let dir = tempfile::tempdir().unwrap();
    let head = dir.path().join("head_100k.glb");
    std::fs::copy(assets::root().join("samples/head_100k.glb"), &head).unwrap();
    let recipe = assets::root().join("samples/scream.yaml");
    let input_bytes = std::fs::read(&head).unwrap();
    let build = |out: &Path| {
        let mut command = assets::morphmix_cmd(args!["build", recipe, "-i", head, "-o", out]);
        command.stdout(Stdio::null()).stderr(Stdio::null());
        command
    };

    // The complete output, and how long a run takes.
    let reference_dir = tempfile::tempdir().unwrap();
    let reference_out = reference_dir.path().join("out.glb");
    let started = Instant::now();
    let status = build(&reference_out).status().unwrap();
    let full_run = started.elapsed();
    assert!(status.success());
    let reference = std::fs::read(&reference_out).unwrap();

    let old = b"the old output, which must survive whole".to_vec();
    let mut rows =
        vec![("uninterrupted build".to_owned(), format!("{:.2} s, {} bytes", full_run.as_secs_f32(), reference.len()))];
    // Kill after a fraction of a full run; once as soon as the temporary file appears;
    // and once when it holds its first bytes (while it is being written).
    enum Moment {
        After(Duration),
        TempAppears,
        TempHasBytes,
    }
    let mut moments: Vec<Moment> =
        [0.1, 0.3, 0.5, 0.7, 0.9].iter().map(|f| Moment::After(full_run.mul_f64(*f))).collect();
    moments.extend([Moment::TempAppears, Moment::TempHasBytes]);
    for moment in moments {
        let out_dir = tempfile::tempdir().unwrap();
        let out = out_dir.path().join("out.glb");
        std::fs::write(&out, &old).unwrap();
        let mut child = build(&out).spawn().unwrap();
        let started = Instant::now();
        let temp_size = || -> Option<u64> {
            let name = tmp_files(out_dir.path()).into_iter().next()?;
            std::fs::metadata(out_dir.path().join(name)).ok().map(|m| m.len())
        };
        let mut wait_for = |ready: &dyn Fn() -> bool| {
            while !ready() && started.elapsed() < full_run * 10 {
                if child.try_wait().unwrap().is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_micros(100));
            }
        };
        let label = match moment {
            Moment::After(at) => {
                std::thread::sleep(at);
                format!("SIGKILL at {:.0} ms", at.as_secs_f64() * 1000.0)
            }
            Moment::TempAppears => {
                wait_for(&|| temp_size().is_some());
                format!("SIGKILL when the temporary file appeared ({:.0} ms)", started.elapsed().as_secs_f64() * 1000.0)
            }
            Moment::TempHasBytes => {
                wait_for(&|| temp_size().is_some_and(|n| n > 0));
                format!(
                    "SIGKILL once the temporary file had bytes ({:.0} ms)",
                    started.elapsed().as_secs_f64() * 1000.0
                )
            }
        };
        let finished_before = child.try_wait().unwrap().is_some();
        let _ = child.kill(); // SIGKILL on Unix
        let status = child.wait().unwrap();
        assert_eq!(std::fs::read(&head).unwrap(), input_bytes, "{label}: the input changed");
        let now = std::fs::read(&out).expect("OUT exists: the old file or the new one");
        let state = if now == old {
            "OUT is the old file"
        } else if now == reference {
            "OUT is the complete new file"
        } else {
            panic!("{label}: OUT is a partial file ({} bytes of {})", now.len(), reference.len())
        };
        let leftovers = tmp_files(out_dir.path());
        let leftover_note = if leftovers.is_empty() {
            "no temporary file left".to_owned()
        } else {
            format!(
                "left behind: {} ({} bytes)",
                leftovers.join(", "),
                std::fs::metadata(out_dir.path().join(&leftovers[0])).map_or(0, |m| m.len())
            )
        };
        let how = if finished_before { "run had already finished".to_owned() } else { format!("killed ({status})") };
        rows.push((label, format!("{how}; {state}; {leftover_note}; input unchanged")));
    }
    print_table("Interrupted build (samples/head_100k.glb, samples/scream.yaml)", &rows);
}
