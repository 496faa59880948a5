//! Bad recipes stop `build` and `check` with exit code 1, a message that names the
//! recipe's line and column and what would fix it, and no output file.

use std::ffi::OsStr;

use crate::common::assets::{self, args};

/// Runs build and check with `recipe` on the 10k head; returns build's stderr.
fn rejected(recipe: &str, expected: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.yaml");
    std::fs::write(&path, recipe).unwrap();
    let head = assets::root().join("samples/head_10k.glb");
    let out = dir.path().join("out.glb");
    let build = assets::morphmix_fails(args!["build", path, "-i", head, "-o", out]);
    let check = assets::morphmix_fails(args!["check", path, "-i", head]);
    assert!(!out.exists(), "nothing may be written");
    for stderr in [&build, &check] {
        for e in expected {
            assert!(stderr.contains(e), "{stderr:?} should contain {e:?}");
        }
    }
    build
}

const HEAD: &str = "version: 1\nregions:\n  mouth: { sphere: { center: [0, -0.04, 0.09], radius: 0.03 } }\n";

#[test]
fn unknown_field_with_did_you_mean() {
    rejected(
        &format!("{HEAD}targets:\n  - name: t\n    regoins: [ {{ region: mouth, target: jawOpen }} ]\n"),
        &["bad.yaml:6:5", "regoins", "did you mean `regions`"],
    );
}

#[test]
fn unknown_target_lists_the_names() {
    rejected(
        &format!("{HEAD}targets:\n  - name: t\n    regions: [ {{ region: mouth, target: jawOpn }} ]\n"),
        &["bad.yaml:6:", "jawOpn", "did you mean `jawOpen`", "mouthSmileLeft"],
    );
}

#[test]
fn empty_region_list() {
    rejected(&format!("{HEAD}targets:\n  - name: t\n    regions: []\n"), &["bad.yaml:6:", "has no regions"]);
}

#[test]
fn region_that_selects_nothing() {
    rejected("version: 1\nregions:\n  far: { sphere: { center: [9, 9, 9], radius: 0.01 } }\ntargets:\n  - { name: t, regions: [ { region: far, target: jawOpen } ] }\n", &["bad.yaml:5:", "selects no vertex"]);
}

#[test]
fn negative_radius() {
    rejected("version: 1\nregions:\n  m: { sphere: { center: [0, 0, 0], radius: -1 } }\ntargets:\n  - { name: t, regions: [ { region: m, target: jawOpen } ] }\n", &["bad.yaml:3:", "radius"]);
}

#[test]
fn mix_with_no_terms() {
    rejected(
        &format!("{HEAD}targets:\n  - name: t\n    regions: [ {{ region: mouth, target: {{}} }} ]\n"),
        &["bad.yaml:6:", "mix of no targets"],
    );
}

#[test]
fn base_that_is_not_an_expression() {
    rejected(
        &format!(
            "{HEAD}targets:\n  - name: t\n    base: [yawn]\n    regions: [ {{ region: mouth, target: jawOpen }} ]\n"
        ),
        &["bad.yaml:6:", "not an expression"],
    );
}

#[test]
fn duplicate_of_an_existing_target_needs_replace() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dup.yaml");
    std::fs::write(
        &path,
        format!("{HEAD}targets:\n  - {{ name: jawOpen, regions: [ {{ region: mouth, target: jawOpen }} ] }}\n"),
    )
    .unwrap();
    let head = assets::root().join("samples/head_10k.glb");
    let out = dir.path().join("out.glb");
    let args = args!["build", path, "-i", head, "-o", out];
    let err = assets::morphmix_fails(args);
    assert!(err.contains("already has a target named \"jawOpen\"") && err.contains("--replace"), "{err}");
    assert!(!out.exists());
    assets::morphmix_ok(args.into_iter().chain([OsStr::new("--replace")]));
    let json = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
    assert_eq!(
        json.json()["meshes"][0]["primitives"][0]["targets"].as_array().unwrap().len(),
        14,
        "replaced in place, not appended"
    );
}

#[test]
fn whole_mesh_region_is_legal_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("all.yaml");
    std::fs::write(&path, "version: 1\nregions:\n  all: { box: { min: [-1, -1, -1], max: [1, 1, 1] } }\ntargets:\n  - { name: everything, regions: [ { region: all, target: jawOpen } ] }\n").unwrap();
    let head = assets::root().join("samples/head_10k.glb");
    let out = assets::morphmix(args!["check", path, "-i", head]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("covers the whole mesh"), "{text}");
}
