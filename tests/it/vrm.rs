//! VRM end to end: new targets registered as expressions, VRM expressions as recipe
//! sources, on the VRM 1.0 sample (`samples/head_vrm1.vrm`) and (with `--features
//! shared-assets`) on the two VRM 0.x avatars.
//!
//! Each output is loaded by three-vrm (`common::three_vrm`), which must find the new
//! expression and, with it set to 1, show influence 1 at the new target's index on every
//! bound mesh and 0 everywhere else; and by the Khronos validator, which must report no
//! issue code the input does not already have. `vrm:NAME` sources are checked to the
//! bit against the mix of the expression's binds.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::common::assets::{self, args};
use crate::common::three_vrm::{self, assert_drives_only};
use crate::common::validator;
use morphmix::gltf::{accessor, Asset, LoadOptions};

fn load(path: &Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn head_vrm1() -> PathBuf {
    assets::root().join("samples/head_vrm1.vrm")
}

/// Writes `recipe` into `dir` and builds it on `input`; returns the output path.
fn build(dir: &Path, name: &str, recipe: &str, input: &Path, extra: &[&str]) -> PathBuf {
    let recipe_path = dir.join(format!("{name}.yaml"));
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join(format!("{name}.vrm"));
    let mut argv: Vec<&std::ffi::OsStr> = args!["build", recipe_path, "-i", input, "-o", out].to_vec();
    argv.extend(extra.iter().map(std::ffi::OsStr::new));
    assets::morphmix_ok(argv);
    out
}

/// Runs `morphmix build` expecting exit 1; returns stderr.
fn build_fails(dir: &Path, name: &str, recipe: &str, input: &Path) -> String {
    let recipe_path = dir.join(format!("{name}.yaml"));
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join(format!("{name}.vrm"));
    let stderr = assets::morphmix_fails(args!["build", recipe_path, "-i", input, "-o", out]);
    assert!(!out.exists(), "a failed build wrote {}", out.display());
    stderr
}

/// The index of target `name` in mesh `mesh`.
fn target_index(asset: &Asset, mesh: usize, name: &str) -> usize {
    let names = asset.json()["meshes"][mesh]["extras"]["targetNames"].as_array().unwrap();
    names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no target {name} in mesh {mesh}"))
}

/// The validator reports no issue code on `output` that `input` does not have.
fn no_new_issue_codes(input: &Path, output: &Path) {
    let Some(reports) = validator::validate(&[input, output]) else { return };
    let codes = |r: &validator::Report| r.messages.iter().map(|m| m.code.clone()).collect::<BTreeSet<_>>();
    let new: Vec<String> = codes(&reports[1]).difference(&codes(&reports[0])).cloned().collect();
    assert_eq!(reports[1].errors, 0, "{}", reports[1]);
    assert!(new.is_empty(), "new issue codes {new:?} in {}:\n{}", output.display(), reports[1]);
}

/// POSITION then NORMAL deltas of target `t` on every primitive of `mesh`, as decoded.
fn deltas(asset: &Asset, mesh: usize, t: usize) -> Vec<Vec<f32>> {
    let prims = asset.json()["meshes"][mesh]["primitives"].as_array().unwrap().clone();
    let mut out = Vec::new();
    for prim in prims {
        for attribute in ["POSITION", "NORMAL"] {
            let Some(index) = prim["targets"][t][attribute].as_u64() else { continue };
            out.push(accessor::read_f32(asset, index as usize, "test").unwrap().1);
        }
    }
    out
}

/// `Σ weight · delta` of `terms` in f32, term by term in order, as compose mixes an
/// expression (docs/method.md §5).
fn mix(asset: &Asset, mesh: usize, terms: &[(usize, f32)]) -> Vec<Vec<f32>> {
    let parts: Vec<Vec<Vec<f32>>> = terms.iter().map(|&(t, _)| deltas(asset, mesh, t)).collect();
    (0..parts[0].len())
        .map(|a| {
            (0..parts[0][a].len())
                .map(|i| terms.iter().zip(&parts).fold(0.0f32, |acc, (&(_, w), p)| acc + w * p[a][i]))
                .collect()
        })
        .collect()
}

fn bits(values: &[Vec<f32>]) -> Vec<Vec<u32>> {
    values.iter().map(|v| v.iter().map(|x| x.to_bits()).collect()).collect()
}

const HEAD_RECIPE: &str = "\
version: 1
mesh: Head
regions:
  mouth: { sphere: { center: [0.0, -0.045, 0.09], radius: 0.03 } }
targets:
  - name: smirk
    base: vrm:happy
    regions: [ { region: mouth, target: vrm:ih } ]
  - name: calm
    regions: [ { region: mouth, target: { vrm:joy: 0.5 } } ]
    vrm: { preset: relaxed, isBinary: true, overrideBlink: block }
  - name: hidden
    regions: [ { region: mouth, target: vrm:surprised } ]
    vrm: false
";

#[test]
fn vrm1_new_targets_are_expressions_that_three_vrm_drives() {
    let dir = tempfile::tempdir().unwrap();
    let out = build(dir.path(), "head", HEAD_RECIPE, &head_vrm1(), &[]);
    let asset = load(&out);
    let (smirk, calm, hidden) =
        (target_index(&asset, 0, "smirk"), target_index(&asset, 0, "calm"), target_index(&asset, 0, "hidden"));
    assert_eq!((smirk, calm, hidden), (14, 15, 16));
    let expressions = &asset.json()["extensions"]["VRMC_vrm"]["expressions"];
    assert_eq!(expressions["custom"]["smirk"], json!({"morphTargetBinds": [{"node": 0, "index": 14, "weight": 1.0}]}));
    assert_eq!(
        expressions["preset"]["relaxed"],
        json!({"morphTargetBinds": [{"node": 0, "index": 15, "weight": 1.0}], "isBinary": true, "overrideBlink": "block"})
    );
    assert!(expressions["custom"].get("hidden").is_none(), "`vrm: false` keeps the target out");
    // Everything that was there is as it was, in its place.
    let before = load(&head_vrm1());
    let old = &before.json()["extensions"]["VRMC_vrm"];
    let new = &asset.json()["extensions"]["VRMC_vrm"];
    for (key, value) in old.as_object().unwrap() {
        if key != "expressions" {
            assert_eq!(&new[key], value, "{key}");
        }
    }
    for group in ["preset", "custom"] {
        for (key, value) in old["expressions"][group].as_object().unwrap() {
            assert_eq!(&new["expressions"][group][key], value, "{group}.{key}");
        }
    }
    no_new_issue_codes(&head_vrm1(), &out);
    let Some(report) = three_vrm::expressions(&out, &["smirk", "relaxed", "hidden", "happy"]) else { return };
    assert_eq!(report.version.as_deref(), Some("1"));
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_drives_only(&report, "smirk", &[(0, smirk)]);
    assert_drives_only(&report, "relaxed", &[(0, calm)]);
    assert!(!report.check("hidden").found);
    // The old expressions still drive their own targets (happy: mouthSmileLeft/Right).
    let happy = report.check("happy");
    assert!(happy.influences.iter().all(|m| m.influences[1] == 1.0 && m.influences[2] == 1.0));
}

#[test]
fn build_json_lists_the_vrm_registrations() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("head.yaml");
    std::fs::write(&recipe, HEAD_RECIPE).unwrap();
    let out = dir.path().join("head.vrm");
    let input = head_vrm1();
    let report: Value =
        serde_json::from_str(&assets::morphmix_ok(args!["build", recipe, "-i", input, "-o", out, "--json"])).unwrap();
    let binds = |index: usize| json!([{"node": 0, "index": index, "weight": 1.0}]);
    assert_eq!(
        report["vrm"],
        json!([
            {"target": "smirk", "version": "1.0", "name": "smirk", "preset": null,
             "pointer": "/extensions/VRMC_vrm/expressions/custom/smirk", "updated": false, "binds": binds(14)},
            {"target": "calm", "version": "1.0", "name": "relaxed", "preset": "relaxed",
             "pointer": "/extensions/VRMC_vrm/expressions/preset/relaxed", "updated": false, "binds": binds(15)},
        ])
    );
    // What the report says is what the file has.
    let asset = load(&out);
    for entry in report["vrm"].as_array().unwrap() {
        let written = asset.json().pointer(entry["pointer"].as_str().unwrap()).expect("the pointer exists");
        assert_eq!(written["morphTargetBinds"], entry["binds"]);
    }
    // A plain asset's report has no `vrm` entry; `check` has none either.
    let plain = dir.path().join("plain.glb");
    let text = HEAD_RECIPE
        .replace("vrm:happy", "jawOpen")
        .replace("vrm:ih", "mouthPucker")
        .replace("vrm:joy", "jawOpen")
        .replace("vrm:surprised", "surprise")
        .replace("    vrm: { preset: relaxed, isBinary: true, overrideBlink: block }\n", "")
        .replace("    vrm: false\n", "");
    std::fs::write(&recipe, text).unwrap();
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args![
        "build",
        recipe,
        "-i",
        assets::root().join("samples/head_10k.glb"),
        "-o",
        plain,
        "--json"
    ]))
    .unwrap();
    assert!(report.get("vrm").is_none(), "{report}");
}

#[test]
fn vrm0_build_json_reports_groups_and_updates() {
    // The 0.x fields: presetName and {mesh, index, weight: 100} binds, and `updated`
    // after --replace; on the 1.0 sample turned into a 0.x document in code.
    let dir = tempfile::tempdir().unwrap();
    let mut asset = load(&head_vrm1());
    let json = asset.json_mut();
    json["extensions"].as_object_mut().unwrap().remove("VRMC_vrm");
    json["extensions"]["VRM"] = json!({"blendShapeMaster": {"blendShapeGroups": []}});
    json["extensionsUsed"] = json!(["VRM"]);
    let input = dir.path().join("v0.vrm");
    std::fs::write(&input, morphmix::gltf::glb_bytes(&asset).unwrap()).unwrap();
    let recipe = dir.path().join("t.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nmesh: Head\nregions:\n  mouth: { sphere: { center: [0.0, -0.045, 0.09], radius: 0.03 } }\n\
         targets:\n  - { name: wide, regions: [ { region: mouth, target: jawOpen } ] }\n",
    )
    .unwrap();
    let out = dir.path().join("out.vrm");
    let report: Value =
        serde_json::from_str(&assets::morphmix_ok(args!["build", recipe, "-i", input, "-o", out, "--json"])).unwrap();
    assert_eq!(
        report["vrm"],
        json!([{"target": "wide", "version": "0.x", "name": "wide", "preset": "unknown",
                "pointer": "/extensions/VRM/blendShapeMaster/blendShapeGroups/0", "updated": false,
                "binds": [{"mesh": 0, "index": 14, "weight": 100}]}])
    );
    let again = dir.path().join("again.vrm");
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args![
        "build",
        recipe,
        "-i",
        out,
        "-o",
        again,
        "--json",
        "--replace"
    ]))
    .unwrap();
    assert_eq!(report["vrm"][0]["updated"], json!(true), "{report}");
    assert_eq!(report["vrm"][0]["pointer"], json!("/extensions/VRM/blendShapeMaster/blendShapeGroups/0"));
}

#[test]
fn vrm1_replace_updates_the_registration_instead_of_adding_one() {
    let dir = tempfile::tempdir().unwrap();
    let first = build(dir.path(), "first", HEAD_RECIPE, &head_vrm1(), &[]);
    let recipe_path = dir.path().join("first.yaml");
    // Without --replace, the targets exist: an error, no output.
    let again = dir.path().join("again.vrm");
    assets::morphmix_fails(args!["build", recipe_path, "-i", first, "-o", again]);
    assert!(!again.exists());
    assets::morphmix_ok(args!["build", recipe_path, "-i", first, "-o", again, "--replace"]);
    let (a, b) = (load(&first), load(&again));
    assert_eq!(a.json()["extensions"], b.json()["extensions"], "the same registrations, updated in place");
    assert_eq!(a.json()["meshes"][0]["extras"], b.json()["meshes"][0]["extras"]);
}

#[test]
fn vrm1_sources_are_the_mix_of_their_binds_to_the_bit() {
    // `vrm:ih` binds jawOpen ×0.25, mouthSmileLeft ×0.5, mouthSmileRight ×0.5; `vrm:joy`
    // is 1.0's `happy` (mouthSmileLeft, mouthSmileRight) through three-vrm's map.
    let dir = tempfile::tempdir().unwrap();
    let recipe = |expression: &str| {
        format!(
            "version: 1\nmesh: Head\nregions:\n  mouth: {{ sphere: {{ center: [0.0, -0.045, 0.09], radius: 0.03 }} }}\n\
             targets:\n  - {{ name: copy, base: {expression}, regions: [ {{ region: mouth, target: {expression} }} ], vrm: false }}\n"
        )
    };
    for (source, terms) in [
        ("vrm:ih", vec![(0, 0.25), (1, 0.5), (2, 0.5)]),
        ("vrm:joy", vec![(1, 1.0), (2, 1.0)]),
        ("{vrm:oh: 0.5, jawOpen: 1}", vec![(0, 0.3125), (12, 0.3125), (0, 1.0)]),
    ] {
        let out = build(dir.path(), "copy", &recipe(source), &head_vrm1(), &[]);
        let asset = load(&out);
        let got = deltas(&asset, 0, target_index(&asset, 0, "copy"));
        assert!(bits(&got) == bits(&mix(&asset, 0, &terms)), "{source} is not the mix of its binds");
    }
}

#[test]
fn vrm_sources_report_material_binds_and_unknown_names() {
    let dir = tempfile::tempdir().unwrap();
    let recipe_path = dir.path().join("angry.yaml");
    std::fs::write(
        &recipe_path,
        "version: 1\nregions:\n  all: { material: skin }\ntargets:\n  - { name: cross, regions: [ { region: all, target: vrm:angry } ] }\n",
    )
    .unwrap();
    let out = assets::morphmix(args!["check", recipe_path, "-i", head_vrm1()]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("/extensions/VRMC_vrm/expressions/preset/angry: `vrm:angry` has 1 material color and 0 texture transform binds, which are not carried over"),
        "{stderr}"
    );
    let unknown = "version: 1\nregions:\n  all: { material: skin }\ntargets:\n  - { name: x, regions: [ { region: all, target: vrm:hapy } ] }\n";
    let stderr = build_fails(dir.path(), "unknown", unknown, &head_vrm1());
    assert!(stderr.contains("unknown.yaml:5:50: the asset has no VRM expression named or preset `hapy`"), "{stderr}");
    assert!(stderr.contains("did you mean `vrm:happy`?"), "{stderr}");
    let stderr = build_fails(dir.path(), "plain", unknown, &assets::root().join("samples/head_10k.glb"));
    assert!(stderr.contains("`vrm:hapy`: the asset has no VRM expressions"), "{stderr}");
}

#[test]
fn vrm1_registrations_that_do_not_fit_fail_with_their_place() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = |vrm: &str| {
        format!(
            "version: 1\nregions:\n  all: {{ material: skin }}\ntargets:\n  - name: t\n    regions: [ {{ region: all, target: jawOpen }} ]\n    vrm: {vrm}\n"
        )
    };
    for (vrm, expected) in [
        ("{ preset: happy }", "/extensions/VRMC_vrm/expressions/preset/happy: target `t`: the VRM 1.0 preset `happy` already exists"),
        ("{ preset: joy }", "/extensions/VRMC_vrm/expressions/preset/happy: target `t`: the VRM 1.0 preset `happy` already exists"),
        ("{ name: yawn }", "/extensions/VRMC_vrm/expressions/custom/yawn: target `t`: a VRM 1.0 custom expression named `yawn` already exists"),
        ("{ name: blink }", "t.yaml:7:10: target `t`: a VRM 1.0 custom expression cannot be named like the preset `blink`"),
    ] {
        let stderr = build_fails(dir.path(), "t", &recipe(vrm), &head_vrm1());
        assert!(stderr.contains(expected), "{vrm}: {stderr}");
        assert!(stderr.contains("hint: "), "{stderr}");
    }
    // On an asset that is no VRM, explicit options are unused, with a warning.
    let plain = assets::root().join("samples/head_10k.glb");
    let recipe_path = dir.path().join("plain.yaml");
    std::fs::write(&recipe_path, recipe("{ preset: happy }")).unwrap();
    let out = dir.path().join("plain.glb");
    let output = assets::morphmix(args!["build", recipe_path, "-i", plain, "-o", out]);
    assert!(output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("the asset is not a VRM"));
}

#[test]
fn inspect_lists_vrm1_expressions_with_their_binds() {
    let text = assets::morphmix_ok(args!["inspect", head_vrm1()]);
    assert!(text.contains("VRM expressions: 15"), "{text}");
    assert!(
        text.contains("  ih                   1.0 preset ih: node 0 mesh 0 #0 jawOpen ×0.25, node 0 mesh 0 #1 mouthSmileLeft ×0.5, node 0 mesh 0 #2 mouthSmileRight ×0.5\n"),
        "{text}"
    );
    assert!(text.contains("angry                1.0 preset angry: "), "{text}");
    assert!(text.contains("; 1 material color, 0 texture transform binds (not used by morphmix)"), "{text}");
    let json: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", head_vrm1(), "--json"])).unwrap();
    let yawn = json["vrm_expressions"].as_array().unwrap().iter().find(|e| e["name"] == "yawn").unwrap();
    assert_eq!(yawn["version"], "1.0");
    assert_eq!(yawn["preset"], Value::Null);
    assert_eq!(yawn["morph_binds"], json!([{"mesh": 0, "node": 0, "index": 11, "weight": 1.0}]));
}

#[cfg(feature = "shared-assets")]
mod shared {
    use super::*;

    /// The interop recipe of `avatar` (tests/interop/recipes), built on it.
    fn interop_build(dir: &Path, avatar: &str) -> (PathBuf, PathBuf, Vec<String>) {
        let input = assets::shared(&format!("vrm/{avatar}.vrm"));
        let recipe = assets::root().join(format!("tests/interop/recipes/{avatar}.yaml"));
        let out = dir.join(format!("{avatar}.vrm"));
        assets::morphmix_ok(args!["build", recipe, "-i", input, "-o", out]);
        let text = std::fs::read_to_string(&recipe).unwrap();
        let parsed = morphmix::recipe::parse_recipe(&text, morphmix::recipe::Format::Yaml, "r").unwrap();
        let names = parsed.targets.iter().map(|t| t.name.value.clone()).collect();
        (input, out, names)
    }

    #[test]
    fn vrm0_new_targets_are_groups_that_three_vrm_drives() {
        let dir = tempfile::tempdir().unwrap();
        for avatar in ["catbot", "cool_loops"] {
            let (input, out, names) = interop_build(dir.path(), avatar);
            let (before, after) = (load(&input), load(&out));
            let groups = |a: &Asset| a.json()["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"].clone();
            let (old, new) = (groups(&before), groups(&after));
            let n_old = old.as_array().unwrap().len();
            assert_eq!(new.as_array().unwrap()[..n_old], old.as_array().unwrap()[..], "{avatar}: old groups kept");
            assert_eq!(new.as_array().unwrap().len(), n_old + names.len());
            let mut to_check: Vec<&str> = Vec::new();
            for (k, name) in names.iter().enumerate() {
                let index = target_index(&after, 0, name);
                assert_eq!(
                    new[n_old + k],
                    json!({"name": name, "presetName": "unknown", "binds": [{"mesh": 0, "index": index, "weight": 100}], "isBinary": false}),
                    "{avatar}"
                );
                to_check.push(name);
            }
            assert_eq!(before.json()["extensions"]["VRM"]["meta"], after.json()["extensions"]["VRM"]["meta"]);
            no_new_issue_codes(&input, &out);
            let Some(report) = three_vrm::expressions(&out, &to_check) else { continue };
            assert_eq!(report.version.as_deref(), Some("0"));
            for name in &names {
                assert_drives_only(&report, name, &[(0, target_index(&after, 0, name))]);
            }
            let summary: Vec<String> = report
                .checks
                .iter()
                .map(|c| {
                    let on: Vec<String> = c
                        .influences
                        .iter()
                        .flat_map(|m| {
                            m.influences.iter().enumerate().filter(|(_, w)| **w != 0.0).map(move |(i, w)| {
                                format!("node {:?} mesh {} prim {} #{i}={w}", m.node, m.mesh, m.primitive)
                            })
                        })
                        .collect();
                    format!("{}: {}", c.name, on.join(", "))
                })
                .collect();
            eprintln!("three-vrm {avatar}: {}", summary.join("; "));
        }
    }

    #[test]
    fn vrm0_presets_fill_free_slots_and_apps_see_them_by_their_1_0_name() {
        let dir = tempfile::tempdir().unwrap();
        let input = assets::shared("vrm/cool_loops.vrm");
        let recipe = "version: 1\nmesh: 0\nregions:\n  aa: { moving: { target: vrm:aa, min_relative: 0.001 } }\n\
                      targets:\n  - { name: grin, regions: [ { region: aa, target: vrm:A } ], vrm: { preset: happy, isBinary: true } }\n";
        let out = build(dir.path(), "grin", recipe, &input, &[]);
        let after = load(&out);
        let index = target_index(&after, 0, "grin");
        let groups =
            after.json()["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"].as_array().unwrap().clone();
        assert_eq!(
            groups.last().unwrap(),
            &json!({"name": "grin", "presetName": "joy", "binds": [{"mesh": 0, "index": index, "weight": 100}], "isBinary": true})
        );
        no_new_issue_codes(&input, &out);
        // catbot has a joy group: the preset is taken.
        let stderr = build_fails(dir.path(), "taken", recipe, &assets::shared("vrm/catbot.vrm"));
        assert!(stderr.contains("target `grin`: the VRM 0.x preset `joy` already exists"), "{stderr}");
        let Some(report) = three_vrm::expressions(&out, &["happy"]) else { return };
        assert_drives_only(&report, "happy", &[(0, index)]);
    }

    /// `vrm:Joy` (binds #15 ×100, #27 ×100) and `vrm:Angry` (#21 ×100, #25 ×75, #37 ×100)
    /// on catbot are the weighted mixes of their binds, exactly.
    #[test]
    fn catbot_joy_and_angry_are_the_mix_of_their_binds_to_the_bit() {
        let dir = tempfile::tempdir().unwrap();
        let input = assets::shared("vrm/catbot.vrm");
        let recipe = |expression: &str| {
            format!(
                "version: 1\nmesh: 0\nregions:\n  face: {{ moving: {{ target: {expression}, min: 0.0001 }} }}\n\
                 targets:\n  - {{ name: copy, base: {expression}, regions: [ {{ region: face, target: {expression} }} ], vrm: false }}\n"
            )
        };
        let oracle = gltf::Gltf::from_slice_without_validation(&std::fs::read(&input).unwrap()).unwrap();
        let bin = oracle.blob.clone().unwrap();
        let oracle_delta = |t: usize, attribute: gltf::Semantic| -> Vec<f32> {
            let mesh = oracle.meshes().next().unwrap();
            let prim = mesh.primitives().next().unwrap();
            let target = prim.morph_targets().nth(t).unwrap();
            let acc = match attribute {
                gltf::Semantic::Positions => target.positions(),
                _ => target.normals(),
            }
            .unwrap();
            gltf::accessor::Iter::<[f32; 3]>::new(acc, |_| Some(&bin[..])).unwrap().flatten().collect()
        };
        for (source, binds) in [
            ("vrm:Joy", vec![(15, 1.0f32), (27, 1.0)]),
            ("vrm:joy", vec![(15, 1.0), (27, 1.0)]),
            ("vrm:happy", vec![(15, 1.0), (27, 1.0)]),
            ("vrm:Angry", vec![(21, 1.0), (25, 0.75), (37, 1.0)]),
        ] {
            let out = build(dir.path(), "copy", &recipe(source), &input, &[]);
            let asset = load(&out);
            let got = deltas(&asset, 0, target_index(&asset, 0, "copy"));
            // The gltf crate reads the bound targets; the mix is Σ weight·delta in f32.
            let expected: Vec<Vec<f32>> = [gltf::Semantic::Positions, gltf::Semantic::Normals]
                .into_iter()
                .map(|attribute| {
                    let parts: Vec<Vec<f32>> = binds.iter().map(|&(t, _)| oracle_delta(t, attribute.clone())).collect();
                    (0..parts[0].len())
                        .map(|i| binds.iter().zip(&parts).fold(0.0f32, |acc, (&(_, w), p)| acc + w * p[i]))
                        .collect()
                })
                .collect();
            assert!(bits(&got) == bits(&expected), "{source} differs from the mix of its binds");
            assert!(got[0].iter().any(|&x| x != 0.0), "{source} moves something");
        }
    }
}
