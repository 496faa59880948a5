//! Large inputs are mapped into memory rather than read (the binary's default; the
//! library's `LoadOptions::map_files`), and outputs replace older ones by an atomic swap:
//! the same assets and the same bytes either way, a reader of the old output undisturbed,
//! and a `SIGBUS` (what a mapped file that shrinks raises) reported as an error.

use std::io::Read as _;
use std::path::Path;
use std::process::Stdio;

use morphmix::gltf::{self, Asset, LoadOptions, Vec3Array, MAP_THRESHOLD};
use morphmix::mesh::{DecodeNeeds, MeshModel};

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

/// Whether `/proc/PID/maps` shows a map of `file`.
#[cfg(target_os = "linux")]
fn maps_file(pid: u32, file: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    let inode = std::fs::metadata(file).unwrap().ino().to_string();
    let name = file.file_name().unwrap().to_str().unwrap();
    // "address perms offset dev inode path": the inode is the fifth field; the name
    // keeps another file system's file of the same inode number out.
    std::fs::read_to_string(format!("/proc/{pid}/maps")).is_ok_and(|maps| {
        maps.lines().any(|line| line.split_whitespace().nth(4) == Some(&inode) && line.ends_with(name))
    })
}

#[cfg(target_os = "linux")]
#[test]
fn an_input_that_shrinks_while_mapped_ends_the_run_with_an_error_that_names_the_cause() {
    use std::os::unix::process::ExitStatusExt as _;
    // The run is stopped as soon as its input shows among its maps, the file is cut to
    // nothing, and the run goes on: the next read of the map faults. Stopping it makes
    // the window as wide as the rest of the run (seconds), where a truncation at a
    // guessed moment would race it. A run stopped only as it writes its output (which
    // sends the mapped bytes to write(2), and so fails with EFAULT, not SIGBUS) or one
    // that ends before its map shows is tried again.
    const ATTEMPTS: usize = 5;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("head.glb");
    let recipe = root().join("samples/brows_and_mouth.yaml");
    let mut outcomes = Vec::new();
    for _ in 0..ATTEMPTS {
        std::fs::copy(root().join("samples/head_100k.glb"), &input).unwrap();
        let mut child = morphmix_cmd(args!["build", "-q", recipe, "-i", input, "-o", dir.path().join("out.glb")])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start morphmix");
        let pid = child.id();
        let stopped = loop {
            if maps_file(pid, &input) {
                // SAFETY: kill(2) on our own child, which is not yet reaped.
                break unsafe { libc::kill(pid as libc::pid_t, libc::SIGSTOP) } == 0;
            }
            if child.try_wait().unwrap().is_some() {
                break false;
            }
            std::thread::yield_now();
        };
        if stopped {
            std::fs::OpenOptions::new().write(true).open(&input).unwrap().set_len(0).unwrap();
            // SAFETY: as above.
            assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGCONT) }, 0);
        }
        let status = child.wait().unwrap();
        let mut stderr = String::new();
        child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
        assert_eq!(status.signal(), None, "the run ended by a signal: {stderr}");
        let message = stderr.contains("error: an input file shrank while morphmix was reading it")
            && stderr.contains("pass --no-mmap");
        if stopped && status.code() == Some(1) && message {
            return;
        }
        outcomes.push(format!("stopped: {stopped}, exit {:?}: {stderr}", status.code()));
    }
    panic!("no run read its input after it shrank:\n{}", outcomes.join("\n"));
}

/// A build's output of head_100k whose new targets are dense floats, large enough to map.
fn dense_targets_asset(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("dense.glb");
    let recipe = root().join("samples/brows_and_mouth.yaml");
    morphmix_ok(args![
        "build",
        "-q",
        recipe,
        "-i",
        root().join("samples/head_100k.glb"),
        "-o",
        out,
        "--sparse",
        "never"
    ]);
    assert!(std::fs::metadata(&out).unwrap().len() >= MAP_THRESHOLD);
    out
}

fn model(asset: &Asset) -> MeshModel {
    MeshModel::build_with(asset, 0, &DecodeNeeds::normals_of([]), &mut Vec::new()).expect("model")
}

#[test]
fn mapped_targets_are_welded_without_being_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dense_targets_asset(dir.path());
    let (mapped, read) = (load(&path, true), load(&path, false));
    let (m, r) = (model(&mapped), model(&read));
    let undecoded = |model: &MeshModel| -> usize {
        let targets = model.primitives().iter().flat_map(|p| &p.targets);
        targets.filter(|t| t.position.as_ref().is_some_and(Vec3Array::is_undecoded)).count()
    };
    assert!(undecoded(&m) >= 2, "the new dense targets stay in the map through the weld");
    assert_eq!(undecoded(&r), 0, "read targets are decoded");
    assert_eq!(m.node_of_vertex(), r.node_of_vertex(), "deltas gathered while decoding weld alike");
    assert_eq!(m.node_first_vertex(), r.node_first_vertex());
    for (pm, pr) in m.primitives().iter().zip(r.primitives()) {
        for (tm, tr) in pm.targets.iter().zip(&pr.targets) {
            assert_eq!(tm.position, tr.position, "decoded on use, the same values");
        }
    }
    assert_eq!(undecoded(&m), 0, "comparing them decoded them");
}

/// A copy of the GLB at `path`, written to `to`, whose first primitive's targets
/// `targets` (dense floats) each have a NaN for vertex 1's y; returns their POSITION
/// accessors.
fn with_nan_deltas(path: &Path, targets: &[usize], to: &Path) -> Vec<usize> {
    let asset = load(path, false);
    let json = asset.json();
    let bin_start = gltf::glb::layout_of(&std::fs::read(path).unwrap()).unwrap().bin.unwrap().start;
    let mut bytes = std::fs::read(path).unwrap();
    let mut accessors = Vec::new();
    for &t in targets {
        let accessor = json["meshes"][0]["primitives"][0]["targets"][t]["POSITION"].as_u64().unwrap() as usize;
        let acc = &json["accessors"][accessor];
        assert!(acc.get("sparse").is_none(), "target {t} is dense");
        let view = &json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let stride = view.get("byteStride").and_then(serde_json::Value::as_u64).unwrap_or(12) as usize;
        let at = view["byteOffset"].as_u64().unwrap_or(0) as usize + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
        let y = bin_start + at + stride + 4;
        bytes[y..y + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        accessors.push(accessor);
    }
    std::fs::write(to, &bytes).unwrap();
    accessors
}

/// The last target of [`dense_targets_asset`]'s output, and the one before it: dense,
/// so mapped and left undecoded.
const LAST_DENSE: usize = 15;

/// What `build` prints on failure, mapped and with `--no-mmap` (which must agree), after
/// checking that it leaves the output folder empty.
fn build_error(recipe_text: &str, input: &Path, dir: &Path) -> String {
    let recipe = dir.join("recipe.yaml");
    std::fs::write(&recipe, recipe_text).unwrap();
    let out = dir.join("out");
    let mut messages = Vec::new();
    for extra in [None, Some("--no-mmap")] {
        let mut args: Vec<std::ffi::OsString> =
            args!["build", recipe, "-i", input, "-o", out.join("o.glb")].into_iter().map(Into::into).collect();
        args.extend(extra.map(Into::into));
        let stderr = crate::common::assets::morphmix_fails(&args);
        let left: Vec<_> = std::fs::read_dir(&out).map(|d| d.flatten().map(|e| e.path()).collect()).unwrap_or_default();
        assert!(left.is_empty(), "a failed build leaves {left:?}");
        messages.push(stderr);
    }
    assert_eq!(messages[0], messages[1], "mapped and read inputs fail alike");
    messages.swap_remove(0)
}

const JAW_ONLY: &str = "version: 1
regions:
  mouth: { moving: { target: jawOpen, min_relative: 0.03 } }
targets:
  - { name: mouthOnly, regions: [ { region: mouth, target: jawOpen } ] }
";

#[test]
fn a_bad_value_in_a_target_the_build_does_not_read_fails_it_with_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dense_targets_asset(dir.path());
    let bad = dir.path().join("nan.glb");
    let accessors = with_nan_deltas(&path, &[LAST_DENSE], &bad);
    // The recipe reads jawOpen only: the scan of the bad target is left until the output
    // is written, and still fails the build before the output appears.
    let message = build_error(JAW_ONLY, &bad, dir.path());
    let expected = format!("/accessors/{}", accessors[0]);
    assert!(message.contains(&expected) && message.contains("of vertex 1 is not finite"), "{message}");
    // The library's plan checks every value too.
    let recipe = morphmix::recipe::parse_recipe(JAW_ONLY, morphmix::recipe::Format::Yaml, "r.yaml").unwrap();
    let src = morphmix::build::RecipeSource { recipe: &recipe, name: "r.yaml" };
    let err = morphmix::build::plan(&load(&bad, true), src, &morphmix::select::Textures::new())
        .expect_err("the plan of an asset with a NaN fails");
    assert!(err.to_string().contains(&expected), "{err}");
    // The same build on the good asset writes its output.
    std::fs::write(dir.path().join("recipe.yaml"), JAW_ONLY).unwrap();
    morphmix_ok(args!["build", "-q", dir.path().join("recipe.yaml"), "-i", path, "-o", dir.path().join("good.glb")]);
}

#[test]
fn a_bad_value_is_reported_before_what_the_plan_meets() {
    let dir = tempfile::tempdir().unwrap();
    let path = dense_targets_asset(dir.path());
    let nowhere = "version: 1
regions:
  nowhere: { sphere: { center: [100, 100, 100], radius: 0.001 } }
targets:
  - { name: t, regions: [ { region: nowhere, target: jawOpen } ] }
";
    let good = build_error(nowhere, &path, dir.path());
    assert!(good.contains("selects no vertex"), "{good}");
    let bad = dir.path().join("nan.glb");
    let accessors = with_nan_deltas(&path, &[LAST_DENSE], &bad);
    let message = build_error(nowhere, &bad, dir.path());
    assert!(
        message.contains(&format!("/accessors/{}", accessors[0])) && !message.contains("selects no vertex"),
        "{message}"
    );
}

#[test]
fn of_two_bad_targets_the_first_is_reported_whichever_the_build_reads() {
    let dir = tempfile::tempdir().unwrap();
    let path = dense_targets_asset(dir.path());
    let bad = dir.path().join("nan.glb");
    let accessors = with_nan_deltas(&path, &[LAST_DENSE - 1, LAST_DENSE], &bad);
    // The build reads the last target, whose values are checked first; the one before it
    // is scanned later, yet comes first in the asset, so it is the error.
    let reads_last = "version: 1
regions:
  all: { box: { min: [-1, -1, -1], max: [1, 1, 1] } }
targets:
  - { name: t, regions: [ { region: all, target: browsUpSmile } ] }
";
    let message = build_error(reads_last, &bad, dir.path());
    assert!(message.contains(&format!("/accessors/{}", accessors[0])), "{message}");
    assert!(!message.contains(&format!("/accessors/{}", accessors[1])), "{message}");
}

#[test]
fn a_non_finite_delta_in_a_mapped_target_is_refused_as_when_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dense_targets_asset(dir.path());
    // The last target is one of the build's dense ones: its second delta's y becomes NaN.
    let bad = dir.path().join("nan.glb");
    let accessor = with_nan_deltas(&path, &[LAST_DENSE], &bad)[0];
    let message = |map_files: bool| {
        let asset = load(&bad, map_files);
        let err = MeshModel::build_with(&asset, 0, &DecodeNeeds::normals_of([]), &mut Vec::new())
            .expect_err("a NaN delta is refused");
        err.to_string()
    };
    let mapped = message(true);
    assert!(
        mapped.contains(&format!("/accessors/{accessor}")) && mapped.contains("of vertex 1 is not finite"),
        "{mapped}"
    );
    assert_eq!(mapped, message(false));
}

#[test]
fn shared_expression_positions_are_the_expressions_positions_whatever_came_before() {
    use morphmix::mesh::Expression;
    let asset = load(&root().join("samples/head_10k.glb"), false);
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).expect("model");
    assert!(model.n_targets() >= 2, "the sample needs two targets");
    let half = Expression { terms: vec![(0, 0.5)] };
    let both = Expression { terms: vec![(0, 1.0), (1, 1.0)] };
    // Repeats, a change of weight only, a change of target only, and back.
    for expression in
        [Expression::target(0), Expression::target(0), half, Expression::target(1), both, Expression::target(0)]
    {
        let fresh = model.expression_positions(&expression);
        let shared = model.shared_expression_positions(&expression);
        assert_eq!(shared.as_slice(), fresh.as_slice(), "{expression:?}");
        assert_ne!(fresh, model.neutral_positions(), "{expression:?} moves the mesh");
    }
    // A clone (what `with_target` makes) computes its own.
    let clone = model.clone();
    let first = model.shared_expression_positions(&Expression::target(1));
    assert!(!std::sync::Arc::ptr_eq(&first, &clone.shared_expression_positions(&Expression::target(1))));
    assert!(std::sync::Arc::ptr_eq(&first, &model.shared_expression_positions(&Expression::target(1))));
}
