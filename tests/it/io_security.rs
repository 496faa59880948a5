//! Files that an asset or a recipe names are read only from inside its folder and only
//! when they are what they claim: a symlink that leads out of the folder (to a host file,
//! to `/dev/zero`), a FIFO, a folder or an oversized image is refused with exit 1 within
//! a second, the JSON pointer (or texture path) named, no output written and nothing of
//! the outside file in any output. `--allow-outside-uris` lifts the folder rule, never
//! the regular-file rule; `--max-image-bytes` raises the image cap. A file swapped to and
//! fro between a regular file and a symlink out of the folder while it is loaded again
//! and again is never read from outside: the check and the open are one step.
//!
//! Every test prints its rows as `input → message` (run with `--nocapture`).

#![cfg(unix)]

use std::ffi::OsString;
use std::io::Read as _;
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::fixtures;
use serde_json::json;

/// A bound on a refusal that reads what it should not (a device, a FIFO, a huge file)
/// before its checks: a refusal takes about 0.2 s even on a loaded 2-core machine,
/// reading `/dev/zero` to a cap takes far longer, and this leaves 25× for the load.
const FAST: Duration = Duration::from_secs(5);
/// A run still going after this is killed (and fails the test).
const KILL_AFTER: Duration = Duration::from_secs(20);

/// A bytes marker that must never reach an output.
const SECRET: &[u8] =
    b"HOST-SECRET-7f3a9c HOST-SECRET-7f3a9c HOST-SECRET-7f3a9c HOST-SECRET-7f3a9c HOST-SECRET-7f3a9c!";

struct Run {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// Runs morphmix, killing it after [`KILL_AFTER`].
fn run(args: &[OsString]) -> Run {
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_morphmix"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("morphmix starts");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > KILL_AFTER {
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    Run { code: status.code(), stderr: reader.join().unwrap(), elapsed: started.elapsed() }
}

fn args(list: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    list.iter().map(|a| a.as_ref().to_os_string()).collect()
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: `c` is a valid NUL-terminated path for the duration of the call.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo {}", path.display());
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(p);
            } else if t.is_file() {
                out.push(p);
            }
        }
    }
    out
}

/// An asset folder and a separate "host" folder that stands for the rest of the machine.
struct Setup {
    _root: tempfile::TempDir,
    dir: PathBuf,
    host: PathBuf,
    out: PathBuf,
}

impl Setup {
    fn new() -> Setup {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("asset");
        let host = root.path().join("host");
        let out = root.path().join("out");
        for d in [&dir, &host, &out] {
            std::fs::create_dir(d).unwrap();
        }
        // The secret is exactly as long as the triangle's buffer, so a read past the
        // checks would succeed and land in the output.
        let (_, bin) = fixtures::triangle(TRIANGLE);
        let mut secret = SECRET.to_vec();
        secret.resize(bin.len(), b'!');
        std::fs::write(host.join("secret.bin"), &secret).unwrap();
        std::fs::write(host.join("secret.png"), &secret).unwrap();
        Setup { dir, host, out, _root: root }
    }

    /// Writes `asset.gltf` whose buffer 0 has `buffer_uri` (or the real bytes beside it
    /// as `geometry.bin` when `None`) and, when given, one image with `image_uri`.
    fn gltf(&self, buffer_uri: Option<&str>, image_uri: Option<&str>) -> PathBuf {
        let (mut json, bin) = fixtures::triangle(TRIANGLE);
        match buffer_uri {
            Some(u) => json["buffers"][0]["uri"] = json!(u),
            None => {
                std::fs::write(self.dir.join("geometry.bin"), &bin).unwrap();
                json["buffers"][0]["uri"] = json!("geometry.bin");
            }
        }
        if let Some(u) = image_uri {
            json["images"] = json!([{"uri": u, "mimeType": "image/png"}]);
            json["textures"] = json!([{"source": 0}]);
        }
        let path = self.dir.join("asset.gltf");
        std::fs::write(&path, json.to_string()).unwrap();
        path
    }

    /// Asserts nothing was written to the output folder (no file, no temporary file).
    fn assert_no_output(&self, what: &str) {
        let left = files_under(&self.out);
        assert!(left.is_empty(), "{what}: files written: {left:?}");
    }

    /// Asserts no output file holds the secret.
    fn assert_secret_absent(&self, what: &str) {
        for f in files_under(&self.out) {
            let bytes = std::fs::read(&f).unwrap();
            assert!(
                !bytes.windows(18).any(|w| w == &SECRET[..18]),
                "{what}: {} holds the host file's bytes",
                f.display()
            );
        }
    }
}

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// Lays out one case in a fresh setup, returning the asset to read.
type MakeAsset = Box<dyn Fn(&Setup) -> PathBuf>;
/// Lays out one case's files in a fresh setup.
type Make = Box<dyn Fn(&Setup)>;

fn print_table(title: &str, rows: &[(String, String)]) {
    let mut table = format!("\n{title}\n| input | message |\n| --- | --- |\n");
    for (input, message) in rows {
        table += &format!("| {input} | {} |\n", message.replace('|', "\\|"));
    }
    eprintln!("{table}");
}

fn headline(stderr: &str, setup: &Setup) -> String {
    let root = setup.dir.parent().unwrap();
    let line = stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
    line.trim_start_matches("error: ").replace(&format!("{}/", root.display()), "").chars().take(220).collect()
}

/// Runs `copy` to a .glb and to a .gltf on `input` and checks each refusal: exit 1 within
/// [`FAST`], every `expected` text in the message, nothing written.
fn refuse_copy(setup: &Setup, input: &Path, extra: &[&str], expected: &[&str]) -> String {
    let mut message = String::new();
    for out in ["out.glb", "out.gltf"] {
        let out = setup.out.join(out);
        let mut a = args(&[&"copy", &input, &out]);
        a.extend(extra.iter().map(OsString::from));
        let r = run(&a);
        assert_eq!(r.code, Some(1), "copy {} should exit 1: {}", out.display(), r.stderr);
        assert!(r.elapsed < FAST, "copy took {:?}: {}", r.elapsed, r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
        for e in expected {
            assert!(r.stderr.contains(e), "the message lacks {e:?}: {}", r.stderr);
        }
        setup.assert_no_output(&format!("copy to {}", out.display()));
        message = headline(&r.stderr, setup);
    }
    message
}

#[test]
fn buffer_uris_that_lead_out_or_are_not_files_are_refused() {
    let mut rows = Vec::new();
    let cases: Vec<(&str, MakeAsset, Vec<&str>)> = vec![
        (
            "symlink to a host file",
            Box::new(|s| {
                symlink(s.host.join("secret.bin"), s.dir.join("geometry.bin")).unwrap();
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "outside the folder", "--allow-outside-uris"],
        ),
        (
            "symlink to /etc/passwd",
            Box::new(|s| {
                symlink("/etc/passwd", s.dir.join("geometry.bin")).unwrap();
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "outside the folder"],
        ),
        (
            "symlinked subfolder that leads out",
            Box::new(|s| {
                symlink(&s.host, s.dir.join("sub")).unwrap();
                s.gltf(Some("sub/secret.bin"), None)
            }),
            vec!["/buffers/0/uri", "outside the folder"],
        ),
        (
            "symlink to /dev/zero",
            Box::new(|s| {
                symlink("/dev/zero", s.dir.join("geometry.bin")).unwrap();
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "outside the folder"],
        ),
        (
            "a FIFO",
            Box::new(|s| {
                mkfifo(&s.dir.join("geometry.bin"));
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "is a FIFO, not a regular file"],
        ),
        (
            "a folder",
            Box::new(|s| {
                std::fs::create_dir(s.dir.join("geometry.bin")).unwrap();
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "is a folder, not a regular file"],
        ),
        (
            "a file shorter than byteLength",
            Box::new(|s| {
                std::fs::write(s.dir.join("geometry.bin"), [0u8; 10]).unwrap();
                s.gltf(Some("geometry.bin"), None)
            }),
            vec!["/buffers/0/uri", "is 10 bytes, shorter than its declared byteLength 96"],
        ),
    ];
    for (label, make, expected) in cases {
        let setup = Setup::new();
        let input = make(&setup);
        rows.push((label.to_owned(), refuse_copy(&setup, &input, &[], &expected)));
    }
    print_table("Buffer URIs", &rows);
}

#[test]
fn image_uris_that_lead_out_or_are_not_files_are_refused() {
    let mut rows = Vec::new();
    let cases: Vec<(&str, Make, Vec<&str>)> = vec![
        (
            "symlink to a host file",
            Box::new(|s| symlink(s.host.join("secret.png"), s.dir.join("tex.png")).unwrap()),
            vec!["/images/0/uri", "outside the folder"],
        ),
        (
            "symlink to /etc/passwd",
            Box::new(|s| symlink("/etc/passwd", s.dir.join("tex.png")).unwrap()),
            vec!["/images/0/uri", "outside the folder"],
        ),
        (
            "symlink to /dev/zero",
            Box::new(|s| symlink("/dev/zero", s.dir.join("tex.png")).unwrap()),
            vec!["/images/0/uri", "outside the folder"],
        ),
        ("a FIFO", Box::new(|s| mkfifo(&s.dir.join("tex.png"))), vec!["/images/0/uri", "is a FIFO"]),
        (
            "a folder",
            Box::new(|s| std::fs::create_dir(s.dir.join("tex.png")).unwrap()),
            vec!["/images/0/uri", "is a folder"],
        ),
    ];
    for (label, make, expected) in cases {
        let setup = Setup::new();
        make(&setup);
        let input = setup.gltf(None, Some("tex.png"));
        rows.push((label.to_owned(), refuse_copy(&setup, &input, &[], &expected)));
    }
    print_table("Image URIs", &rows);
}

#[test]
fn allowing_outside_uris_still_reads_only_regular_files() {
    // A symlink to a regular file outside is then read...
    let setup = Setup::new();
    let (_, bin) = fixtures::triangle(TRIANGLE);
    std::fs::write(setup.host.join("real.bin"), &bin).unwrap();
    symlink(setup.host.join("real.bin"), setup.dir.join("geometry.bin")).unwrap();
    let input = setup.gltf(Some("geometry.bin"), None);
    let out = setup.out.join("out.glb");
    let r = run(&args(&[&"copy", &input, &out, &"--allow-outside-uris"]));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // ...but /dev/zero, a FIFO and a folder never are.
    for (label, make) in [
        (
            "/dev/zero",
            Box::new(|s: &Setup| symlink("/dev/zero", s.dir.join("geometry.bin")).unwrap()) as Box<dyn Fn(&Setup)>,
        ),
        ("a FIFO", Box::new(|s: &Setup| mkfifo(&s.dir.join("geometry.bin")))),
    ] {
        let setup = Setup::new();
        make(&setup);
        let input = setup.gltf(Some("geometry.bin"), None);
        let message = refuse_copy(&setup, &input, &["--allow-outside-uris"], &["/buffers/0/uri", "not a regular file"]);
        eprintln!("--allow-outside-uris, {label}: {message}");
    }
}

#[test]
fn a_buffer_file_longer_than_byte_length_is_read_only_that_far() {
    let setup = Setup::new();
    let (_, bin) = fixtures::triangle(TRIANGLE);
    let mut long = bin.clone();
    long.extend_from_slice(SECRET);
    std::fs::write(setup.dir.join("geometry.bin"), &long).unwrap();
    let input = setup.gltf(Some("geometry.bin"), None);
    let out = setup.out.join("out.glb");
    let r = run(&args(&[&"copy", &input, &out]));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    setup.assert_secret_absent("copy of a long .bin");
    let asset = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
    assert_eq!(asset.buffers()[0].to_vec(), bin);
}

#[test]
fn images_past_the_cap_are_refused_and_the_flag_raises_it() {
    let setup = Setup::new();
    // A real PNG (its header is checked too), padded after its end to 5000 bytes.
    let png = {
        let mut p = crate::load_checks::png_bytes();
        p.resize(5000, 7);
        p
    };
    std::fs::write(setup.dir.join("tex.png"), &png).unwrap();
    let input = setup.gltf(None, Some("tex.png"));
    let message = refuse_copy(
        &setup,
        &input,
        &["--max-image-bytes", "4096"],
        &["/images/0/uri", "5000 bytes, more than the cap of 4096 bytes", "--max-image-bytes"],
    );
    print_table("Image cap", &[("5000-byte image, --max-image-bytes 4096".into(), message)]);
    let out = setup.out.join("out.glb");
    let r = run(&args(&[&"copy", &input, &out, &"--max-image-bytes", &"8192"]));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(std::fs::read(&out).unwrap().windows(png.len()).any(|w| w == png.as_slice()), "the image is embedded");
}

/// A recipe whose `texture` selector names `path`, beside the sample head.
fn texture_recipe(dir: &Path, path: &str) -> PathBuf {
    let recipe = dir.join("recipe.yaml");
    std::fs::write(
        &recipe,
        format!(
            "version: 1\nregions:\n  painted: {{ texture: {{ path: {path:?}, channel: 0, threshold: 0.5 }} }}\ntargets:\n  - {{ name: painted, regions: [ {{ region: painted, target: jawOpen }} ] }}\n"
        ),
    )
    .unwrap();
    recipe
}

#[test]
fn painted_mask_textures_follow_the_same_rules() {
    let head = crate::common::assets::root().join("samples/head_10k.glb");
    let mut rows = Vec::new();
    let cases: Vec<(&str, &str, Make, Vec<&str>)> = vec![
        (
            "symlink to a host file",
            "mask.png",
            Box::new(|s| symlink(s.host.join("secret.png"), s.dir.join("mask.png")).unwrap()),
            vec!["mask.png", "outside the folder"],
        ),
        (
            "symlink to /dev/zero",
            "mask.png",
            Box::new(|s| symlink("/dev/zero", s.dir.join("mask.png")).unwrap()),
            vec!["mask.png", "outside the folder"],
        ),
        ("a FIFO", "mask.png", Box::new(|s| mkfifo(&s.dir.join("mask.png"))), vec!["mask.png", "is a FIFO"]),
        (
            "a folder",
            "mask.png",
            Box::new(|s| std::fs::create_dir(s.dir.join("mask.png")).unwrap()),
            vec!["mask.png", "is a folder"],
        ),
        ("an absolute path", "/etc/passwd", Box::new(|_| {}), vec!["/etc/passwd", "outside the recipe's folder"]),
        ("a path climbing out", "../host/secret.png", Box::new(|_| {}), vec!["outside the recipe's folder"]),
    ];
    for (label, path, make, expected) in cases {
        let setup = Setup::new();
        make(&setup);
        let recipe = texture_recipe(&setup.dir, path);
        for command in ["build", "check"] {
            let out = setup.out.join("out.glb");
            let a = if command == "build" {
                args(&[&command, &recipe, &"-i", &head, &"-o", &out])
            } else {
                args(&[&command, &recipe, &"-i", &head])
            };
            let r = run(&a);
            assert_eq!(r.code, Some(1), "{command} with {label}: {}", r.stderr);
            assert!(r.elapsed < FAST, "{command} with {label} took {:?}", r.elapsed);
            for e in &expected {
                assert!(r.stderr.contains(e), "{command} with {label}: the message lacks {e:?}: {}", r.stderr);
            }
            setup.assert_no_output(label);
            if command == "build" {
                rows.push((label.to_owned(), headline(&r.stderr, &setup)));
            }
        }
    }
    print_table("Painted mask textures", &rows);
}

/// How long a race test may run before it gives up on seeing both outcomes.
const RACE_BUDGET: Duration = Duration::from_secs(30);
/// Loads each race test makes at least; it goes on (to [`RACE_BUDGET`]) until it has seen
/// both a load of the inside file and a refusal of the outside one.
const RACE_LOADS: usize = 3000;
/// The swapping thread stops after this many swaps whatever happens.
const MAX_SWAPS: usize = 2_000_000;

/// What a race test saw.
#[derive(Debug, Default)]
struct RaceCounts {
    loads: usize,
    inside: usize,
    refused: usize,
    leaked: usize,
    other: Vec<String>,
    swaps: usize,
}

/// What a race swaps: `dir/name` is in turn a regular file holding `file` and a symlink
/// to `outside`; a load returns `inside_seen` from the one and `outside_seen` from the
/// other.
struct Swap<'a> {
    dir: &'a Path,
    name: &'a str,
    file: &'a [u8],
    outside: &'a Path,
    inside_seen: &'a [u8],
    outside_seen: &'a [u8],
}

/// Swaps the file (each version put in place by an exchange of names or a rename, so the
/// name always exists) while `load` runs, and sorts what each load returned: the inside
/// bytes, a refusal naming the folder rule, the outside bytes (a leak), or anything else.
fn race(swap: &Swap<'_>, load: &dyn Fn() -> Result<Vec<u8>, String>) -> RaceCounts {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let Swap { dir, name, file: inside, outside, inside_seen, outside_seen } = *swap;
    let target = dir.join(name);
    std::fs::write(&target, inside).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let swapper = {
        let (stop, inside, outside) = (Arc::clone(&stop), inside.to_vec(), outside.to_path_buf());
        let (file_tmp, link_tmp) = (dir.join(format!(".{name}.file")), dir.join(format!(".{name}.link")));
        symlink(&outside, &link_tmp).unwrap();
        std::thread::spawn(move || {
            let mut swaps = 0;
            while !stop.load(Ordering::Relaxed) && swaps < MAX_SWAPS {
                // One exchange of the two names where there is one, as fast as it gets;
                // elsewhere each version is made anew and renamed into place.
                if !exchange(&target, &link_tmp) {
                    if swaps.is_multiple_of(2) {
                        let _ = std::fs::remove_file(&link_tmp);
                        symlink(&outside, &link_tmp).unwrap();
                        std::fs::rename(&link_tmp, &target).unwrap();
                    } else {
                        std::fs::write(&file_tmp, &inside).unwrap();
                        std::fs::rename(&file_tmp, &target).unwrap();
                    }
                }
                swaps += 1;
            }
            swaps
        })
    };
    let mut counts = RaceCounts::default();
    let started = Instant::now();
    while counts.loads < RACE_LOADS || ((counts.inside == 0 || counts.refused == 0) && started.elapsed() < RACE_BUDGET)
    {
        counts.loads += 1;
        match load() {
            Ok(bytes) if bytes == inside_seen => counts.inside += 1,
            Ok(bytes) if bytes == outside_seen => counts.leaked += 1,
            Ok(bytes) => counts.other.push(format!("{} unexpected bytes", bytes.len())),
            Err(message) if message.contains("outside the folder") => counts.refused += 1,
            Err(message) => counts.other.push(message),
        }
    }
    stop.store(true, Ordering::Relaxed);
    counts.swaps = swapper.join().unwrap();
    eprintln!("{name}: {counts:?}");
    counts
}

/// Swaps the entries at `a` and `b` in one step (`renameat2(RENAME_EXCHANGE)`); false
/// where that is not available.
fn exchange(a: &Path, b: &Path) -> bool {
    #[cfg(target_os = "linux")]
    {
        let a = std::ffi::CString::new(a.as_os_str().as_encoded_bytes()).unwrap();
        let b = std::ffi::CString::new(b.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: both are NUL-terminated paths, alive for the call.
        let r =
            unsafe { libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_EXCHANGE) };
        r == 0
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        false
    }
}

/// Checks a race's counts: nothing read from outside, nothing but the two outcomes, and
/// both of them seen (or the race was not run).
fn assert_race_held(what: &str, counts: &RaceCounts) {
    assert_eq!(
        counts.leaked, 0,
        "{what}: {} of {} loads read the outside file: {counts:?}",
        counts.leaked, counts.loads
    );
    assert!(counts.other.is_empty(), "{what}: unexpected outcomes: {:?}", &counts.other[..counts.other.len().min(5)]);
    assert!(counts.inside > 0 && counts.refused > 0, "{what}: the race did not run both ways: {counts:?}");
}

#[test]
fn a_buffer_swapped_for_an_outside_symlink_is_never_read() {
    let setup = Setup::new();
    let (_, inside) = fixtures::triangle(TRIANGLE);
    // The same triangle with two corners swapped: as valid, as long, same bounds, other
    // bytes.
    let (_, outside) = fixtures::triangle([TRIANGLE[1], TRIANGLE[0], TRIANGLE[2]]);
    assert_ne!(inside, outside);
    let host_file = setup.host.join("other.bin");
    std::fs::write(&host_file, &outside).unwrap();
    let input = setup.gltf(Some("geometry.bin"), None);
    let options = morphmix::gltf::LoadOptions::default();
    let swap = Swap {
        dir: &setup.dir,
        name: "geometry.bin",
        file: &inside,
        outside: &host_file,
        inside_seen: &inside,
        outside_seen: &outside,
    };
    let counts = race(&swap, &|| {
        morphmix::gltf::Asset::load(&input, &options).map(|a| a.buffers()[0].to_vec()).map_err(|e| e.to_string())
    });
    assert_race_held("Asset::load", &counts);
}

#[test]
fn an_image_swapped_for_an_outside_symlink_is_never_read() {
    let setup = Setup::new();
    let inside = crate::load_checks::png_bytes();
    let mut outside = inside.clone();
    outside.extend_from_slice(b"outside");
    let host_file = setup.host.join("other.png");
    std::fs::write(&host_file, &outside).unwrap();
    std::fs::write(setup.dir.join("tex.png"), &inside).unwrap();
    let input = setup.gltf(None, Some("tex.png"));
    let asset = morphmix::gltf::Asset::load(&input, &Default::default()).unwrap();
    let swap = Swap {
        dir: &setup.dir,
        name: "tex.png",
        file: &inside,
        outside: &host_file,
        inside_seen: &inside,
        outside_seen: &outside,
    };
    let counts = race(&swap, &|| asset.read_resource(Path::new("tex.png"), "/images/0/uri").map_err(|e| e.to_string()));
    assert_race_held("Asset::read_resource", &counts);
}

/// A grey PNG of `side × side` texels of `value`.
fn grey_png(side: u32, value: u8) -> Vec<u8> {
    let image = image::GrayImage::from_pixel(side, side, image::Luma([value]));
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn a_painted_mask_swapped_for_an_outside_symlink_is_never_read() {
    let setup = Setup::new();
    let (inside, outside) = (grey_png(2, 0), grey_png(3, 255));
    let host_file = setup.host.join("mask.png");
    std::fs::write(&host_file, &outside).unwrap();
    let recipe = morphmix::io::read_recipe(&texture_recipe(&setup.dir, "mask.png")).unwrap();
    // Loads report the decoded mask by its width: 2 inside, 3 outside.
    let swap = Swap {
        dir: &setup.dir,
        name: "mask.png",
        file: &inside,
        outside: &host_file,
        inside_seen: &[2],
        outside_seen: &[3],
    };
    let counts = race(&swap, &|| {
        let textures = morphmix::io::load_textures(&recipe, &setup.dir).map_err(|e| e.to_string())?;
        Ok(vec![textures["mask.png"].width as u8])
    });
    assert_race_held("io::load_textures", &counts);
}
