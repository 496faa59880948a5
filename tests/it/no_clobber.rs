//! Nothing a user names can destroy their files: no output, mask texture or batch
//! output is ever written onto a file the run reads (the asset and its files, the
//! recipe, its painted masks, the manifest), whatever the path's spelling; masks stay
//! inside the output's folder; and a killed run leaves no temporary file that a later
//! run does not remove.

use std::path::{Path, PathBuf};

use crate::common::assets::{self, args};
use crate::common::serve::Served;

const RECIPE: &str = "version: 1
regions:
  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
targets:
  - { name: t, regions: [ { region: mouth, target: disgust } ] }
";

/// A folder with `head.glb` (the 10k sample) and `recipe.yaml` (`RECIPE` + `extra`).
fn workspace(extra: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let head = dir.path().join("head.glb");
    std::fs::copy(assets::root().join("samples/head_10k.glb"), &head).unwrap();
    let recipe = dir.path().join("recipe.yaml");
    std::fs::write(&recipe, format!("{RECIPE}{extra}")).unwrap();
    (dir, head, recipe)
}

fn mask_of_t(texture: &str) -> String {
    format!("masks:\n  - {{ of: t, texture: {texture}, size: 16 }}\n")
}

/// Every file under `dir` with its bytes, to tell that a failed run changed nothing.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            let kind = std::fs::symlink_metadata(&path).unwrap().file_type();
            if kind.is_dir() {
                stack.push(path);
            } else if kind.is_file() {
                files.push((path.clone(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// Runs morphmix and asserts a usage error (exit 2) whose message names `names`, and
/// that nothing under `dir` changed.
fn refused(dir: &Path, args: &[&std::ffi::OsStr], names: &[&str]) {
    let before = snapshot(dir);
    let out = assets::morphmix(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for name in names {
        assert!(err.contains(name), "{args:?}: the message names {name}: {err}");
    }
    assert_eq!(snapshot(dir), before, "{args:?} changed a file: {err}");
}

#[test]
fn a_mask_texture_never_replaces_the_asset_the_recipe_or_the_output() {
    for (texture, names) in [
        ("head.glb", &["head.glb", "the input asset"][..]),
        ("recipe.yaml", &["recipe.yaml", "the recipe"][..]),
        ("out.glb", &["out.glb", "the same file"][..]),
    ] {
        let (dir, head, recipe) = workspace(&mask_of_t(texture));
        let out = dir.path().join("out.glb");
        refused(dir.path(), &args!["build", recipe, "-i", head, "-o", out], names);
        refused(dir.path(), &args!["mask", recipe, "-i", head, "-o", out], names);
        // --in-place lets the output replace the asset, never a mask texture.
        if texture == "head.glb" {
            refused(dir.path(), &args!["build", recipe, "-i", head, "-o", head, "--in-place"], names);
        }
        let manifest = dir.path().join("jobs.yaml");
        std::fs::write(&manifest, "jobs:\n  - { asset: head.glb, recipe: recipe.yaml, output: out.glb }\n").unwrap();
        let before = snapshot(dir.path());
        let batch = assets::morphmix(args!["batch", manifest]);
        assert_eq!(batch.status.code(), Some(1), "{}", String::from_utf8_lossy(&batch.stderr));
        let summary: serde_json::Value = serde_json::from_slice(&batch.stdout).unwrap();
        let error = summary["outcomes"][0]["error"].as_str().unwrap_or_default();
        assert!(names.iter().all(|n| error.contains(n)), "{texture}: {error}");
        assert_eq!(snapshot(dir.path()), before, "batch with texture {texture} changed a file");
    }
}

#[test]
fn an_output_path_that_leads_to_an_input_is_refused_however_it_is_spelt() {
    let (dir, head, recipe) = workspace("");
    let sneaky = dir.path().join("nosuchdir/../head.glb");
    refused(dir.path(), &args!["build", recipe, "-i", head, "-o", sneaky], &["the input asset"]);
    assert!(!dir.path().join("nosuchdir").exists(), "no folder is made for a refused output");
    refused(dir.path(), &args!["build", recipe, "-i", head, "-o", recipe], &["the recipe"]);
    refused(dir.path(), &args!["mask", recipe, "-i", head, "-o", recipe], &["the recipe"]);
    // Not even --in-place replaces the recipe.
    refused(dir.path(), &args!["build", recipe, "-i", head, "-o", recipe, "--in-place"], &["the recipe"]);
    refused(dir.path(), &args!["preview", recipe, "-i", head, "-o", recipe, "--size", "16"], &["the recipe"]);
    #[cfg(unix)]
    {
        std::fs::hard_link(&recipe, dir.path().join("linked.glb")).unwrap();
        let linked = dir.path().join("linked.glb");
        refused(dir.path(), &args!["build", recipe, "-i", head, "-o", linked], &["the recipe"]);
    }
    // --in-place replaces the asset through any spelling of its path.
    assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", sneaky, "--in-place"]);
    let built = morphmix::gltf::Asset::load(&head, &Default::default()).unwrap();
    let names = built.json()["meshes"][0]["extras"]["targetNames"].as_array().unwrap().clone();
    assert_eq!(names.last().and_then(|n| n.as_str()), Some("t"), "the asset was built in place");
}

#[test]
fn a_painted_mask_the_recipe_reads_is_never_overwritten() {
    let (dir, head, recipe) = workspace("");
    let painted = dir.path().join("paint.png");
    let image = image::GrayImage::from_pixel(8, 8, image::Luma([255u8]));
    image.save(&painted).unwrap();
    let text = "version: 1
regions:
  painted: { texture: { path: paint.png } }
targets:
  - { name: t, regions: [ { region: painted, target: disgust } ] }
masks:
  - { of: t, texture: paint.png, size: 16, per: mesh }
";
    std::fs::write(&recipe, text).unwrap();
    let out = dir.path().join("out.glb");
    refused(dir.path(), &args!["build", recipe, "-i", head, "-o", out], &["paint.png", "a painted mask"]);
}

#[cfg(unix)]
#[test]
fn mask_textures_stay_inside_the_output_folder() {
    let (dir, head, recipe) = workspace(&mask_of_t("masks/x.png"));
    let elsewhere = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(elsewhere.path(), dir.path().join("masks")).unwrap();
    let out = dir.path().join("out.glb");
    refused(dir.path(), &args!["build", recipe, "-i", head, "-o", out], &["symlink"]);
    assert_eq!(std::fs::read_dir(elsewhere.path()).unwrap().count(), 0, "nothing reached the linked folder");
    assert!(!out.exists());
    for bad in ["../x.png", "/tmp/morphmix-mask-x.png"] {
        std::fs::write(&recipe, format!("{RECIPE}{}", mask_of_t(bad))).unwrap();
        let err = assets::morphmix(args!["build", recipe, "-i", head, "-o", out]);
        assert!(!err.status.success(), "{bad}");
        assert!(
            !Path::new("/tmp/morphmix-mask-x.png").exists() && !dir.path().parent().unwrap().join("x.png").exists()
        );
    }
}

#[test]
fn serve_out_never_writes_onto_what_it_reads() {
    let (dir, head, recipe) = workspace(&mask_of_t("head.glb"));
    let before = snapshot(dir.path());
    let out = dir.path().join("out.glb");
    let served = Served::start(&args!["serve", recipe, "-i", head, "--out", out]);
    served.wait_for("the first build", |s| s["build"] == 1);
    let (_, stderr) = served.interrupt();
    assert!(stderr.contains("the input asset"), "{stderr}");
    assert_eq!(snapshot(dir.path()), before, "serve --out wrote onto the asset");
}

#[test]
fn batch_jobs_that_write_one_file_or_onto_an_input_are_refused_before_any_runs() {
    let (dir, _head, _recipe) = workspace("");
    std::fs::copy(dir.path().join("head.glb"), dir.path().join("other.glb")).unwrap();
    let manifest = dir.path().join("jobs.yaml");
    for (jobs, names) in [
        (
            "  - { asset: head.glb, recipe: recipe.yaml, output: out/a.glb }\n  - { asset: other.glb, recipe: recipe.yaml, output: out/x/../a.glb }\n",
            &["the same file"][..],
        ),
        (
            "  - { asset: head.glb, recipe: recipe.yaml, output: out/a.glb }\n  - { asset: other.glb, recipe: recipe.yaml, output: head.glb }\n",
            &["head.glb", "the asset of the job"][..],
        ),
        ("  - { asset: head.glb, recipe: recipe.yaml, output: jobs.yaml }\n", &["the manifest"][..]),
        ("  - { asset: head.glb, recipe: recipe.yaml, output: recipe.yaml }\n", &["a recipe of the batch"][..]),
    ] {
        std::fs::write(&manifest, format!("jobs:\n{jobs}")).unwrap();
        refused(dir.path(), &args!["batch", manifest], names);
        assert!(!dir.path().join("out").exists(), "no job ran: {jobs}");
    }
}

/// `.NAME.PID.N.tmp` beside `out` for a process that has exited.
fn stale_temp(out: &Path) -> PathBuf {
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    let name = out.file_name().unwrap().to_str().unwrap();
    out.with_file_name(format!(".{name}.{pid}.0.tmp"))
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn a_later_run_removes_the_temporaries_of_killed_runs_and_no_others() {
    let (dir, head, recipe) = workspace("");
    let out = dir.path().join("out.glb");
    let stale = stale_temp(&out);
    std::fs::write(&stale, b"left by a killed run").unwrap();
    // One of a process that still runs (this test) stays.
    let live = dir.path().join(format!(".out.glb.{}.0.tmp", std::process::id()));
    std::fs::write(&live, b"another run's, in progress").unwrap();
    assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", out]);
    assert!(!stale.exists(), "the dead process's temporary was removed");
    assert!(live.exists(), "a running process's temporary is left alone");
}

#[cfg(unix)]
#[test]
fn killed_builds_leave_no_temporary_behind() {
    let (dir, _head, recipe) = workspace("");
    let head = dir.path().join("big.glb");
    std::fs::copy(assets::root().join("samples/head_100k.glb"), &head).unwrap();
    let out = dir.path().join("out.glb");
    // Kills spread over the run: reading, planning, writing and renaming.
    for i in 0..20u64 {
        let mut child = assets::morphmix_cmd(args!["build", recipe, "-i", head, "-o", out])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(15 * i));
        let _ = child.kill();
        let _ = child.wait();
    }
    assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", out]);
    assert_eq!(temporaries(dir.path()), Vec::<String>::new());
    assert!(morphmix::gltf::Asset::load(&out, &Default::default()).is_ok());
}
