//! `batch` runs every job of a manifest, keeps going past a failing one, reports a JSON
//! summary and exits 1 when any job failed; its outputs equal single `build` runs.

use crate::common::assets::{self, args};

#[test]
fn a_failing_job_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let samples = assets::root().join("samples");
    std::fs::create_dir(dir.path().join("heads")).unwrap();
    for name in ["head_10k.glb", "head_100k.glb"] {
        std::fs::copy(samples.join(name), dir.path().join("heads").join(name)).unwrap();
    }
    std::fs::copy(samples.join("scream.yaml"), dir.path().join("scream.yaml")).unwrap();
    std::fs::write(dir.path().join("broken.yaml"), "version: 1\ntargets: []\n").unwrap();
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let manifest = dir.path().join("jobs.yaml");
    std::fs::write(
        &manifest,
        "jobs:\n  - { assets: \"heads/head_*.glb\", recipe: scream.yaml, output: \"out/{stem}.glb\" }\n  - { asset: heads/head_10k.glb, recipe: broken.yaml, output: out/broken.glb }\n",
    )
    .unwrap();
    let out = assets::morphmix(args!["batch", manifest]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["jobs"], 3);
    assert_eq!(summary["failed"], 1);
    assert_eq!(summary["outcomes"][2]["ok"], false);
    assert!(summary["outcomes"][2]["error"].as_str().unwrap().contains("broken.yaml"));
    assert!(!dir.path().join("out/broken.glb").exists());

    // Each batch output equals a plain `build` of the same inputs, byte for byte.
    let single = dir.path().join("single.glb");
    let (recipe, head) = (dir.path().join("scream.yaml"), dir.path().join("heads/head_10k.glb"));
    assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", single]);
    assert_eq!(std::fs::read(&single).unwrap(), std::fs::read(dir.path().join("out/head_10k.glb")).unwrap());
    assert!(dir.path().join("out/head_100k.glb").is_file());
}

#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let samples = assets::root().join("samples");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        for recipe in ["scream.yaml", "brows_and_mouth.yaml", "blink_split.yaml"] {
            let out = dir.path().join(format!("{threads}-{recipe}.glb"));
            let (recipe, head) = (samples.join(recipe), samples.join("head_100k.glb"));
            let status = assets::morphmix_cmd(args!["build", recipe, "-i", head, "-o", out])
                .env("RAYON_NUM_THREADS", threads)
                .status()
                .unwrap();
            assert!(status.success());
            outputs.push(std::fs::read(&out).unwrap());
        }
    }
    assert_eq!(outputs[..3], outputs[3..], "1 thread and 2 threads give the same bytes");
}

#[test]
fn manifest_mistakes_are_named_at_their_place_with_a_fix() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("jobs.yaml");
    for (jobs, expected) in [
        (
            "  - { input: a.glb, recipe: r.yaml, output: o.glb }\n",
            &["jobs.yaml:2:", "unknown field `input`", "did you mean `asset`?"][..],
        ),
        ("  - { asset: a.glb, recipe: r.yaml, ouput: o.glb }\n", &["jobs.yaml:2:", "did you mean `output`?"][..]),
        ("  - { recipe: r.yaml, output: o.glb }\n", &["jobs.yaml:2:", "needs `asset`"][..]),
        ("  - { asset: a.glb, assets: \"*.glb\", recipe: r.yaml, output: o.glb }\n", &["not both"][..]),
    ] {
        std::fs::write(&manifest, format!("jobs:\n{jobs}")).unwrap();
        let err = assets::morphmix_fails(args!["batch", manifest]);
        for part in expected {
            assert!(err.contains(part), "{jobs}: expected {part:?} in {err}");
        }
        assert!(!err.contains("untagged"), "{err}");
    }
}
