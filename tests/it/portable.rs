//! Portable recipes: one recipe over assets that spell their target names differently,
//! split a character over several meshes, or place a skinned mesh by its joints. A
//! renamed copy of the sample head builds to the same deltas as the head; templates
//! (`for_each`) and targets built from earlier ones come out as written out by hand;
//! `mesh:` lists and multi-mesh characters note what a region misses; `batch` applies
//! one recipe to several assets; `inspect` says where targets move.

use glam::Vec3;
use morphmix::build::{self, Plan, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions, SaveOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;
use serde_json::{json, Value};

use crate::common::assets::{self, args};
use crate::common::{fixtures, validator};

fn load(path: &std::path::Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn plan(asset: &Asset, text: &str) -> Plan {
    let recipe = parse_recipe(text, Format::Yaml, "r.yaml").unwrap_or_else(|e| panic!("{e}"));
    build::plan(asset, RecipeSource { recipe: &recipe, name: "r.yaml" }, &Textures::new())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The sample head's names as other exporters write them: `blendShape1.` before every
/// name, and the side as `.L`/`.R` or as an `L_`/`R_` prefix by turns.
fn respelt(name: &str, i: usize) -> String {
    let sided = [("Left", 'L'), ("Right", 'R')].into_iter().find_map(|(word, letter)| {
        name.strip_suffix(word).map(|stem| {
            if i.is_multiple_of(2) {
                format!("{stem}.{letter}")
            } else {
                format!("{letter}_{stem}")
            }
        })
    });
    format!("blendShape1.{}", sided.unwrap_or_else(|| name.to_owned()))
}

/// A copy of the 10k head with every target renamed by [`respelt`], in `dir`.
fn renamed_head(dir: &std::path::Path) -> std::path::PathBuf {
    let mut asset = load(&assets::root().join("samples/head_10k.glb"));
    let names = asset.json()["meshes"][0]["extras"]["targetNames"].as_array().unwrap().clone();
    let renamed: Vec<Value> = names.iter().enumerate().map(|(i, n)| json!(respelt(n.as_str().unwrap(), i))).collect();
    asset.json_mut()["meshes"][0]["extras"]["targetNames"] = Value::Array(renamed);
    let path = dir.join("renamed.glb");
    morphmix::gltf::save(&asset, &path, &SaveOptions::default()).unwrap();
    path
}

#[test]
fn names_respelt_build_the_same_deltas() {
    let dir = tempfile::tempdir().unwrap();
    let renamed_path = renamed_head(dir.path());
    let (head, renamed) = (load(&assets::root().join("samples/head_10k.glb")), load(&renamed_path));
    let names = renamed.json()["meshes"][0]["extras"]["targetNames"].to_string();
    for expected in
        ["blendShape1.jawOpen", "blendShape1.L_mouthSmile", "blendShape1.mouthSmile.R", "blendShape1.L_eyeBlink"]
    {
        assert!(names.contains(expected), "{names}");
    }
    let mut compared = 0;
    for recipe in ["scream.yaml", "brows_and_mouth.yaml", "blink_split.yaml", "blend.yaml"] {
        let text = std::fs::read_to_string(assets::root().join("samples").join(recipe)).unwrap();
        let (a, b) = (plan(&head, &text), plan(&renamed, &text));
        assert_eq!(a.targets.len(), b.targets.len(), "{recipe}");
        for (x, y) in a.targets.iter().zip(&b.targets) {
            assert_eq!(x.name, y.name);
            for (p, q) in x.deltas.iter().zip(&y.deltas) {
                assert_eq!(p.position, q.position, "{recipe}: {}", x.name);
                assert_eq!(p.normal, q.normal, "{recipe}: {}", x.name);
            }
            let renamed_any = b.report.targets.iter().any(|t| !t.renamed.is_empty());
            assert!(renamed_any, "{recipe}: check reports no normalised match");
            compared += 1;
        }
    }
    assert!(compared >= 8, "{compared}");
    // `check` says what each name matched.
    let text = assets::morphmix_ok(args!["check", assets::root().join("samples/scream.yaml"), "-i", renamed_path]);
    assert!(text.contains("names matched: yawn → blendShape1.yawn"), "{text}");
}

#[test]
fn names_exact_turns_matching_off_and_ambiguity_lists_the_candidates() {
    let dir = tempfile::tempdir().unwrap();
    let renamed = renamed_head(dir.path());
    let recipe = dir.path().join("exact.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nnames: exact\ntargets:\n  - { name: t, regions: [ { region: { material: 0 }, target: mouthSmileLeft } ] }\n",
    )
    .unwrap();
    let err = assets::morphmix_fails(args!["check", recipe, "-i", renamed]);
    assert!(err.contains("exact.yaml:4:") && err.contains("has no target named \"mouthSmileLeft\""), "{err}");
    assert!(err.contains("did you mean `blendShape1.L_mouthSmile`?"), "{err}");

    // Two spellings of one name in one asset: the recipe must say which.
    let mut asset = load(&assets::root().join("samples/head_10k.glb"));
    asset.json_mut()["meshes"][0]["extras"]["targetNames"][2] = json!("mouthSmile_L");
    let both = dir.path().join("both.glb");
    morphmix::gltf::save(&asset, &both, &SaveOptions::default()).unwrap();
    let ambiguous = dir.path().join("ambiguous.yaml");
    std::fs::write(
        &ambiguous,
        "version: 1\ntargets:\n  - { name: t, regions: [ { region: { material: 0 }, target: mouthSmile.L } ] }\n",
    )
    .unwrap();
    let err = assets::morphmix_fails(args!["check", ambiguous, "-i", both]);
    assert!(err.contains("matches 2 targets"), "{err}");
    assert!(err.contains("\"mouthSmileLeft\" (\"#1\")") && err.contains("\"mouthSmile_L\" (\"#2\")"), "{err}");
    // The exact spelling still wins.
    let exact = dir.path().join("exact_wins.yaml");
    std::fs::write(
        &exact,
        "version: 1\ntargets:\n  - { name: t, regions: [ { region: { material: 0 }, target: mouthSmile_L } ] }\n",
    )
    .unwrap();
    let text = assets::morphmix_ok(args!["check", exact, "-i", both]);
    assert!(!text.contains("names matched"), "{text}");
}

#[test]
fn a_wrong_name_is_reported_before_a_region_that_selects_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("r.yaml");
    std::fs::write(
        &recipe,
        "version: 1\ntargets:\n  - name: t\n    regions: [ { region: { sphere: { center: [5, 5, 5], radius: 0.01 } }, target: eyeBlnk_L } ]\n",
    )
    .unwrap();
    let err = assets::morphmix_fails(args!["check", recipe, "-i", assets::root().join("samples/head_10k.glb")]);
    assert!(err.contains("has no target named \"eyeBlnk_L\""), "{err}");
    assert!(err.contains("did you mean `eyeBlinkLeft`?"), "{err}");
}

#[test]
fn templates_and_targets_built_from_earlier_ones() {
    let head = load(&assets::root().join("samples/head_10k.glb"));
    let everywhere = "{ all_of: [ { half_space: { point: [0, -1, 0], normal: [0, 1, 0] } } ] }";
    let text = format!(
        "version: 1
mesh: Head
regions:
  left: {{ half_space: {{ point: [0, 0, 0], normal: [1, 0, 0] }} }}
  all: {everywhere}
targets:
  - name: \"{{target}}Half\"
    for_each: [eyeBlinkLeft, eyeBlinkRight]
    regions: [ {{ region: all, target: {{ \"{{target}}\": 0.5 }} }} ]
  - name: mouthPuckerLeft
    regions: [ {{ region: left, target: mouthPucker }} ]
  - name: mouthPuckerRight
    regions: [ {{ region: all, target: {{ mouthPucker: 1, mouthPuckerLeft: -1 }} }} ]
  - name: eyeBlinkLeftAgain
    regions: [ {{ region: all, target: {{ eyeBlinkLeftHalf: 2 }} }} ]
"
    );
    let p = plan(&head, &text);
    let names: Vec<&str> = p.targets.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        ["eyeBlinkLeftHalf", "eyeBlinkRightHalf", "mouthPuckerLeft", "mouthPuckerRight", "eyeBlinkLeftAgain"]
    );
    // The template equals the entry written out; half of the target everywhere.
    let written = plan(
        &head,
        &format!(
            "version: 1\nmesh: Head\nregions:\n  all: {everywhere}\ntargets:\n  - {{ name: eyeBlinkRightHalf, regions: [ {{ region: all, target: {{ eyeBlinkRight: 0.5 }} }} ] }}\n"
        ),
    );
    assert_eq!(p.targets[1].deltas[0].position, written.targets[0].deltas[0].position);
    let model = p.model(0).unwrap();
    let blink = model.find_target("eyeBlinkLeft").unwrap();
    let pucker = model.find_target("mouthPucker").unwrap();
    for (prim_index, prim) in model.primitives().iter().enumerate() {
        for v in 0..prim.n_vertices() {
            let original = prim.position_delta(pucker, v);
            let sum = p.targets[2].deltas[prim_index].position[v] + p.targets[3].deltas[prim_index].position[v];
            assert!((sum - original).length() <= 1e-6, "pucker left + right at {prim_index}/{v}: {sum} vs {original}");
            let again = p.targets[4].deltas[prim_index].position[v];
            assert!((again - prim.position_delta(blink, v)).length() <= 1e-6, "2 × half a blink at {prim_index}/{v}");
        }
    }
    assert!(p.targets[3].deltas.iter().any(|d| d.position.iter().any(|x| *x != Vec3::ZERO)));
}

#[test]
fn an_entry_cannot_use_a_target_built_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("r.yaml");
    std::fs::write(
        &recipe,
        "version: 1\ntargets:\n  - { name: a, regions: [ { region: { material: 0 }, target: b } ] }\n  - { name: b, regions: [ { region: { material: 0 }, target: jawOpen } ] }\n",
    )
    .unwrap();
    let err = assets::morphmix_fails(args!["check", recipe, "-i", assets::root().join("samples/head_10k.glb")]);
    assert!(err.contains("r.yaml:3:") && err.contains("`b` is built by a later entry"), "{err}");
}

fn write_character(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("character.glb");
    std::fs::write(&path, fixtures::character_glb()).unwrap();
    path
}

#[test]
fn a_character_over_several_meshes_takes_one_mouth_region() {
    let dir = tempfile::tempdir().unwrap();
    let character = write_character(dir.path());
    for mesh in ["", "mesh: [Head, Teeth, EyeLeft]\n"] {
        let recipe = dir.path().join("mouth.yaml");
        std::fs::write(
            &recipe,
            format!(
                "version: 1\n{mesh}regions:\n  mouth: {{ sphere: {{ center: [0, -0.055, 0.095], radius: 0.03 }} }}\ntargets:\n  - {{ name: jawOnly, regions: [ {{ region: mouth, target: jawOpen }} ] }}\n"
            ),
        )
        .unwrap();
        let out = assets::morphmix(args!["-v", "check", recipe, "-i", character]);
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{mesh}: {stderr}");
        assert_eq!(stdout.matches("target \"jawOnly\" on mesh").count(), 3, "{stdout}");
        assert!(stdout.contains("    note: jawOnly/mouth: selects no vertex of mesh 0 (\"EyeLeft\")"), "{stdout}");
        assert!(!stdout.contains("warning"), "a note is no warning: {stdout}");
        assert!(!stdout.contains("no vertex of mesh 1") && !stdout.contains("no vertex of mesh 2"), "{stdout}");
        let built = dir.path().join("built.glb");
        assets::morphmix_ok(args!["build", recipe, "-i", character, "-o", built]);
        validator::assert_valid(&[&built]);
        let asset = load(&built);
        for m in 0..3 {
            let names = asset.json()["meshes"][m]["extras"]["targetNames"].to_string();
            assert!(names.contains("jawOnly"), "mesh {m}: {names}");
        }
    }
    // A build says so only with -v, as a note; --json marks it.
    let recipe = dir.path().join("mouth.yaml");
    let built = dir.path().join("built.glb");
    let quiet = assets::morphmix(args!["build", recipe, "-i", character, "-o", built]);
    let stderr = String::from_utf8_lossy(&quiet.stderr);
    assert!(quiet.status.success() && !stderr.contains("selects no vertex"), "{stderr}");
    let verbose = assets::morphmix(args!["-v", "build", recipe, "-i", character, "-o", built]);
    let stderr = String::from_utf8_lossy(&verbose.stderr);
    assert!(stderr.contains("\nnote: jawOnly/mouth: selects no vertex of mesh 0"), "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
    let json = assets::morphmix_ok(args!["check", recipe, "-i", character, "--json"]);
    let report: Value = serde_json::from_str(&json).unwrap();
    let note = &report["targets"][0]["regions"][0]["warnings"][0];
    assert_eq!(note["severity"], "note", "{note}");
    // A region that selects nothing on every mesh is an error that names them.
    let recipe = dir.path().join("nowhere.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nmesh: [1, 2]\ntargets:\n  - { name: t, regions: [ { region: { sphere: { center: [1, 1, 1], radius: 0.01 } }, target: jawOpen } ] }\n",
    )
    .unwrap();
    let err = assets::morphmix_fails(args!["check", recipe, "-i", character]);
    assert!(err.contains("selects no vertex of any of its 2 meshes (1 (\"Head\"), 2 (\"Teeth\"))"), "{err}");
    // A mesh the list names that does not exist.
    std::fs::write(&recipe, "version: 1\nmesh: [Head, Tongue]\ntargets:\n  - { name: t, regions: [ { region: { material: 0 }, target: jawOpen } ] }\n").unwrap();
    let err = assets::morphmix_fails(args!["check", recipe, "-i", character]);
    assert!(err.contains("mesh `Tongue` does not exist") && err.contains("2: Teeth"), "{err}");
}

#[test]
fn presets_on_a_character_measure_its_meshes_together() {
    // Measured mesh by mesh, the eyes (whose jawOpen is empty) would have no jaw at all;
    // measured as one face, the teeth are part of the jaw and the eyes only get a note.
    let dir = tempfile::tempdir().unwrap();
    let character = write_character(dir.path());
    let recipe = dir.path().join("jaw.yaml");
    std::fs::write(
        &recipe,
        "version: 1\ntargets:\n  - { name: jawOnly, regions: [ { region: { preset: jaw }, target: jawOpen } ] }\n",
    )
    .unwrap();
    let asset = load(&character);
    let plan = plan(&asset, &std::fs::read_to_string(&recipe).unwrap());
    let selected = |mesh: &str| -> usize {
        let t = plan.report.targets.iter().find(|t| t.mesh_label().contains(mesh)).expect("a report per mesh");
        t.regions[0].selected
    };
    assert_eq!(selected("EyeLeft"), 0);
    assert!(selected("Teeth") > 0 && selected("Head") > 0);
    let out = assets::morphmix(args!["-v", "check", recipe, "-i", character]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_target_that_moves_no_vertex_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let character = write_character(dir.path());
    let recipe = dir.path().join("teeth.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nmesh: Teeth\ntargets:\n  - { name: teethSmile, regions: [ { region: { sphere: { center: [0, -0.055, 0.09], radius: 0.1 } }, target: mouthSmileLeft } ] }\n",
    )
    .unwrap();
    let text = assets::morphmix_ok(args!["check", recipe, "-i", character]);
    assert!(text.contains("warning: teethSmile: moves no vertex of mesh 2 (\"Teeth\")"), "{text}");
}

#[test]
fn check_explains_its_columns_and_counts_by_material() {
    let head = assets::root().join("samples/head_10k.glb");
    let help = assets::morphmix_ok(args!["check", "--help"]);
    assert!(help.contains("Columns: selected = nodes in the region"), "{help}");
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("r.yaml");
    // Eyes (material 1) and skin (material 0) in one sphere.
    std::fs::write(
        &recipe,
        "version: 1\ntargets:\n  - { name: t, regions: [ { region: { sphere: { center: [0.03, 0.03, 0.08], radius: 0.03 } }, target: eyeBlinkLeft } ] }\n",
    )
    .unwrap();
    let text = assets::morphmix_ok(args!["check", recipe, "-i", head]);
    let line = text.lines().find(|l| l.contains("selected by material:")).unwrap_or_else(|| panic!("{text}"));
    let counts: Vec<usize> = line
        .split(": ")
        .nth(1)
        .unwrap()
        .split(", ")
        .map(|part| part.split(' ').next().unwrap().parse().unwrap())
        .collect();
    let selected: usize = text
        .lines()
        .find(|l| l.contains("selected "))
        .and_then(|l| l.split("selected").nth(1))
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert_eq!(counts.iter().sum::<usize>(), selected, "{text}");
    assert!(line.contains("(material 0)") && line.contains("(material 1)"), "{line}");
    assert!(text.lines().last().unwrap().starts_with("legend: selected = "), "{text}");
    let built = assets::morphmix_ok(args![
        "build",
        recipe,
        "-i",
        assets::root().join("samples/head_10k.glb"),
        "-o",
        dir.path().join("o.glb")
    ]);
    assert!(!built.contains("1 regions"), "{built}");
}

#[test]
fn scene_space_on_a_skinned_mesh_is_its_rest_pose() {
    let dir = tempfile::tempdir().unwrap();
    let body = dir.path().join("skinned.glb");
    std::fs::write(&body, fixtures::skinned_glb()).unwrap();
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", body, "--json"])).unwrap();
    let mesh = &report["meshes"][0];
    assert_eq!(mesh["bounds"], json!({"min": [-0.1, -0.1, 0.0], "max": [0.1, 0.1, 0.0]}));
    let scene = &mesh["scene_bounds"];
    let close = |v: &Value, want: [f64; 3]| (0..3).all(|k| (v[k].as_f64().unwrap() - want[k]).abs() < 1e-6);
    // The joint lifts every vertex by 1; the node's scale of 0.5 does not apply.
    assert!(close(&scene["min"], [-0.1, 0.9, 0.0]) && close(&scene["max"], [0.1, 1.1, 0.0]), "{scene}");
    let jaw = &mesh["targets"][0]["moves_most"];
    assert!(close(&jaw["centroid"], [0.0, -0.075, 0.0]), "{jaw}");
    assert!(close(&jaw["scene_centroid"], [0.0, 0.925, 0.0]), "{jaw}");
    let text = assets::morphmix_ok(args!["inspect", body]);
    assert!(text.contains("moves most around [0.0000, -0.0750, 0.0000]"), "{text}");
    // A scene-space sphere at the skinned position selects the lower rows.
    let recipe = dir.path().join("r.yaml");
    std::fs::write(
        &recipe,
        "version: 1\ntargets:\n  - { name: t, regions: [ { region: { sphere: { center: [0, 0.9, 0], radius: 0.06, space: scene } }, target: jawOpen } ] }\n",
    )
    .unwrap();
    let text = assets::morphmix_ok(args!["check", recipe, "-i", body]);
    // Rows y = 0.9 (3 nodes within 0.06) and y = 0.95 (1): 4; none at the node's scale.
    assert!(text.contains("selected      4"), "{text}");
}

#[test]
fn batch_applies_one_recipe_to_different_assets() {
    let dir = tempfile::tempdir().unwrap();
    let samples = assets::root().join("samples");
    std::fs::create_dir(dir.path().join("chars")).unwrap();
    std::fs::copy(samples.join("head_10k.glb"), dir.path().join("chars/a_head.glb")).unwrap();
    std::fs::copy(samples.join("head_100k.glb"), dir.path().join("chars/b_head_100k.glb")).unwrap();
    let renamed = renamed_head(dir.path());
    std::fs::rename(renamed, dir.path().join("chars/c_renamed.glb")).unwrap();
    std::fs::write(dir.path().join("chars/d_triangle.glb"), fixtures::triangle_glb()).unwrap();
    std::fs::write(
        dir.path().join("blink.yaml"),
        "version: 1\ntargets:\n  - name: \"{target}Soft\"\n    for_each: [eyeBlinkLeft, eyeBlinkRight]\n    regions: [ { region: { moving: { target: \"{target}\", min_relative: 0.001 } }, target: { \"{target}\": 0.6 } } ]\n",
    )
    .unwrap();
    let manifest = dir.path().join("jobs.yaml");
    std::fs::write(
        &manifest,
        "jobs:\n  - { assets: \"chars/*.glb\", recipe: blink.yaml, output: \"out/{stem}.glb\" }\n",
    )
    .unwrap();
    let out = assets::morphmix(args!["batch", manifest]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((summary["jobs"].as_u64(), summary["failed"].as_u64()), (Some(4), Some(1)), "{summary}");
    for i in 0..3 {
        assert_eq!(summary["outcomes"][i]["ok"], true, "{summary}");
    }
    let error = summary["outcomes"][3]["error"].as_str().unwrap();
    assert!(summary["outcomes"][3]["asset"].as_str().unwrap().ends_with("d_triangle.glb"), "{summary}");
    assert!(error.contains("has no target named \"eyeBlinkLeft\"") && error.contains("targets: up"), "{error}");
    for stem in ["a_head", "b_head_100k", "c_renamed"] {
        let built = dir.path().join(format!("out/{stem}.glb"));
        validator::assert_valid(&[&built]);
        let names = load(&built).json()["meshes"][0]["extras"]["targetNames"].to_string();
        assert!(names.contains("eyeBlinkLeftSoft") && names.contains("eyeBlinkRightSoft"), "{stem}: {names}");
    }
}

#[cfg(feature = "shared-assets")]
mod shared {
    use super::*;

    #[test]
    fn ict_resolves_arkit_names() {
        let ict = assets::shared("ict-facekit/ict_facekit.glb");
        let dir = tempfile::tempdir().unwrap();
        let recipe = dir.path().join("arkit.yaml");
        std::fs::write(
            &recipe,
            "version: 1
targets:
  - name: \"{target}Soft\"
    for_each: [eyeBlinkLeft, eyeBlinkRight, mouthSmileLeft, browDownRight]
    regions: [ { region: { moving: { target: \"{target}\", min_relative: 0.01 } }, target: { \"{target}\": 0.5 } } ]
",
        )
        .unwrap();
        let text = assets::morphmix_ok(args!["check", recipe, "-i", ict]);
        for pair in [
            "eyeBlinkLeft → eyeBlink_L",
            "eyeBlinkRight → eyeBlink_R",
            "mouthSmileLeft → mouthSmile_L",
            "browDownRight → browDown_R",
        ] {
            assert!(text.contains(pair), "{pair}: {text}");
        }
        let built = dir.path().join("ict.glb");
        assets::morphmix_ok(args!["build", recipe, "-i", ict, "-o", built]);
        validator::assert_valid(&[&built]);
        // The wide selection on ICT spans teeth and gums, and check says so.
        std::fs::write(
            &recipe,
            "version: 1\ntargets:\n  - { name: jaw, regions: [ { region: { moving: { target: jawOpen, min_relative: 0.01 } }, target: jawOpen } ] }\n",
        )
        .unwrap();
        let text = assets::morphmix_ok(args!["check", recipe, "-i", ict]);
        assert!(text.contains("\"M_Teeth\" (material 3)") && text.contains("\"M_GumsTongue\" (material 2)"), "{text}");
    }

    #[test]
    fn exporter_prefixes_and_the_avatar_in_scene_space() {
        // cool_loops writes `blendShape1.vrc_v_aa`; the recipe writes `vrc_v_aa`.
        let avatar = assets::shared("vrm/cool_loops.vrm");
        let report: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", avatar, "--json"])).unwrap();
        let aa = report["meshes"][0]["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == "blendShape1.vrc_v_aa")
            .unwrap()["moves_most"]
            .clone();
        // Skinned rest pose and mesh space agree on this avatar (its joints' inverse bind
        // matrices undo their world matrices), so scene space is not printed apart.
        assert!(report["meshes"][0]["scene_bounds"].is_null(), "{}", report["meshes"][0]);
        let mouth_y = aa["centroid"][1].as_f64().unwrap();
        assert!((1.65..1.76).contains(&mouth_y), "{aa}");
        let dir = tempfile::tempdir().unwrap();
        let recipe = dir.path().join("aa.yaml");
        std::fs::write(
            &recipe,
            format!(
                "version: 1\ntargets:\n  - {{ name: aaSoft, regions: [ {{ region: {{ sphere: {{ center: [0, {mouth_y}, -0.07], radius: 0.05, space: scene }} }}, target: vrc_v_aa }} ] }}\n"
            ),
        )
        .unwrap();
        let text = assets::morphmix_ok(args!["check", recipe, "-i", avatar]);
        assert!(text.contains("names matched: vrc_v_aa → blendShape1.vrc_v_aa"), "{text}");
    }
}
