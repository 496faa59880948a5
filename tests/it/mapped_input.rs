//! Large inputs are mapped into memory rather than read (the binary's default; the
//! library's `LoadOptions::map_files`), and outputs replace older ones by an atomic swap:
//! the same assets and the same bytes either way, a reader of the old output undisturbed,
//! and a `SIGBUS` (what a mapped file that shrinks raises) reported as an error.

use std::io::{BufRead as _, BufReader, Read as _};
use std::path::Path;
use std::process::Stdio;

use morphmix::gltf::{self, Asset, LoadOptions, MAP_THRESHOLD};

use crate::common::assets::{args, morphmix_cmd, morphmix_ok, root};

fn load(path: &Path, map_files: bool) -> Asset {
    Asset::load(path, &LoadOptions { map_files, ..LoadOptions::default() }).expect("load")
}

fn assert_same_asset(mapped: &Asset, read: &Asset) {
    assert_eq!(mapped.json(), read.json());
    assert_eq!(mapped.buffers().len(), read.buffers().len());
    for (m, r) in mapped.buffers().iter().zip(read.buffers()) {
        assert_eq!(m.to_vec(), r.to_vec());
    }
    assert_eq!(gltf::glb_bytes(mapped).expect("glb"), gltf::glb_bytes(read).expect("glb"));
}

#[test]
fn a_mapped_glb_is_the_asset_a_read_one_is() {
    let path = root().join("samples/head_100k.glb");
    assert!(std::fs::metadata(&path).unwrap().len() >= MAP_THRESHOLD, "the sample must be large enough to map");
    let (mapped, read) = (load(&path, true), load(&path, false));
    assert!(mapped.buffers()[0].is_mapped(), "the BIN chunk stays in the map");
    assert!(!read.buffers()[0].is_mapped());
    assert_same_asset(&mapped, &read);
    // Small files are read, whatever the option says.
    let small = load(&root().join("samples/head_10k.glb"), true);
    assert!(!small.buffers()[0].is_mapped());
}

#[test]
fn a_mapped_external_buffer_is_the_buffer_a_read_one_is() {
    let dir = tempfile::tempdir().unwrap();
    let gltf_path = dir.path().join("head.gltf");
    morphmix_ok(args!["copy", root().join("samples/head_100k.glb"), gltf_path]);
    let (mapped, read) = (load(&gltf_path, true), load(&gltf_path, false));
    assert!(mapped.buffers()[0].is_mapped(), "the .bin beside the .gltf is mapped");
    assert_same_asset(&mapped, &read);

    // A .bin shorter than its byteLength is refused as when it is read.
    let bin = dir.path().join("head.bin");
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() - 4]).unwrap();
    for map_files in [true, false] {
        let err = Asset::load(&gltf_path, &LoadOptions { map_files, ..LoadOptions::default() })
            .expect_err("a short .bin is refused");
        assert!(err.to_string().contains("shorter than its declared byteLength"), "{err}");
    }
}

#[test]
fn builds_from_a_map_and_from_memory_write_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let head = root().join("samples/head_100k.glb");
    let recipe = root().join("samples/brows_and_mouth.yaml");
    let (mapped, read) = (dir.path().join("mapped.glb"), dir.path().join("read.glb"));
    morphmix_ok(args!["build", recipe, "-i", head, "-o", mapped]);
    morphmix_ok(args!["build", recipe, "-i", head, "-o", read, "--no-mmap"]);
    assert_eq!(std::fs::read(&mapped).unwrap(), std::fs::read(&read).unwrap());
}

#[test]
fn replacing_an_output_leaves_its_old_readers_the_old_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let head = root().join("samples/head_100k.glb");
    morphmix_ok(args!["copy", head, out]);
    let old = std::fs::read(&out).unwrap();
    let mut reader = std::fs::File::open(&out).unwrap();
    morphmix_ok(args!["build", root().join("samples/scream.yaml"), "-i", head, "-o", out]);
    let new = std::fs::read(&out).unwrap();
    assert_ne!(new, old, "the build replaced the output");
    let mut seen = Vec::new();
    reader.read_to_end(&mut seen).unwrap();
    assert_eq!(seen, old, "a reader that opened the old output reads it whole");
    let names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["out.glb"], "the replaced output is gone, and no temporary file is left");
}

#[cfg(unix)]
#[test]
fn sigbus_ends_the_run_with_an_error_that_names_the_cause() {
    // A mapped input that shrinks raises SIGBUS at an unpredictable moment; the signal
    // itself, sent to a server waiting for requests, takes the same path.
    let mut child = morphmix_cmd(args![
        "serve",
        root().join("samples/scream.yaml"),
        "-i",
        root().join("samples/head_10k.glb"),
        "--port",
        "0"
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .expect("start morphmix");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.starts_with("http://127.0.0.1:"), "{line}");
    let status = std::process::Command::new("kill").args(["-BUS", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("shrank while morphmix was reading it") && stderr.contains("--no-mmap"), "{stderr}");
}
