//! Inputs that are not what they claim, refused at load (or, where a user may want them,
//! accepted with an explicit flag that says what it lets through), and the first-use
//! surprises of issue 14: unknown required extensions, repeated target names, name
//! lists of the wrong length, output folders that do not exist yet.
//!
//! Every refusal is run through the CLI: exit 1, the JSON pointer named, no output
//! written. Where the Khronos validator is installed, each broken document is
//! also checked to be one the validator reports as an error (so the refusal is not a
//! rule of our own), and every output is validated.

use std::ffi::OsString;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::{assets, fixtures, validator};
use serde_json::{json, Value};

pub(crate) const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// A run still going after this long is taken to hang, and killed. Every run here takes
/// under 0.2 s, process start included, even on 2 cores under a load average of 18 —
/// this is 300 times that — while what the slowest guards against (walking 10¹² paths)
/// would take hours.
const HANG: Duration = Duration::from_secs(60);

/// Runs morphmix with `args`: (exit code, stderr). Panics on a run that hangs ([`HANG`]).
pub(crate) fn run(args: &[OsString]) -> (Option<i32>, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_morphmix"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("morphmix runs");
    let mut pipe = child.stderr.take().expect("stderr is piped");
    let reader = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let _ = pipe.read_to_end(&mut bytes);
        String::from_utf8_lossy(&bytes).into_owned()
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for morphmix") {
            break status;
        }
        if started.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            panic!("morphmix {args:?} still ran after {HANG:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (status.code(), reader.join().expect("the stderr reader"))
}

pub(crate) fn os(list: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    list.iter().map(|a| a.as_ref().to_os_string()).collect()
}

/// The triangle GLB after `edit`.
pub(crate) fn triangle_glb(edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> Vec<u8> {
    let (mut json, mut bin) = fixtures::triangle(TRIANGLE);
    edit(&mut json, &mut bin);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

/// A tiny PNG-looking payload (the validator only sniffs the header of embedded images).
pub(crate) fn png_bytes() -> Vec<u8> {
    let image = image::GrayImage::from_pixel(2, 2, image::Luma([128]));
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The triangle with an embedded image (bufferView 5) used by a texture.
pub(crate) fn with_image(json: &mut Value, bin: &mut Vec<u8>) -> usize {
    let view = fixtures::append_view(json, bin, &png_bytes());
    json["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    json["textures"] = json!([{"source": 0}]);
    json["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    json["meshes"][0]["primitives"][0]["material"] = json!(0);
    view
}

pub(crate) struct Refusal {
    pub label: &'static str,
    pub glb: Vec<u8>,
    /// Texts the message must hold (the pointer first).
    pub expected: Vec<&'static str>,
    /// The validator's code for it, when the validator reports one.
    pub code: Option<&'static str>,
}

/// Each GLB: `copy` exits 1 naming the pointer and writes nothing; the
/// validator (when installed) reports an error on it too; and with `--allow-invalid`,
/// `copy` writes it through with a warning saying so.
pub(crate) fn refuse_all(title: &str, cases: Vec<Refusal>) {
    let mut rows = Vec::new();
    for case in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.glb");
        std::fs::write(&input, &case.glb).unwrap();
        if let Some(reports) = validator::validate(&[&input]) {
            let report = &reports[0];
            assert!(
                report.errors > 0,
                "{}: the validator finds no error, so morphmix should not refuse it",
                case.label
            );
            if let Some(code) = case.code {
                assert!(report.has_code(code), "{}: the validator does not report {code}: {report:?}", case.label);
            }
        }
        let out = dir.path().join("out").join("out.glb");
        std::fs::create_dir(out.parent().unwrap()).unwrap();
        let (code, stderr) = run(&os(&[&"copy", &input, &out]));
        assert_eq!(code, Some(1), "{}: {stderr}", case.label);
        for e in &case.expected {
            assert!(stderr.contains(e), "{}: the message lacks {e:?}: {stderr}", case.label);
        }
        assert!(!out.exists(), "{}: an output was written", case.label);
        assert_eq!(std::fs::read_dir(out.parent().unwrap()).unwrap().count(), 0, "{}: files left", case.label);
        let (code, allowed) = run(&os(&[&"copy", &input, &out, &"--allow-invalid"]));
        assert_eq!(code, Some(0), "{} with --allow-invalid: {allowed}", case.label);
        assert!(allowed.contains("warning:") && allowed.contains("--allow-invalid"), "{}: {allowed}", case.label);
        assert!(allowed.contains(case.expected[0]), "{}: the warning lacks the pointer: {allowed}", case.label);
        let first = stderr.lines().next().unwrap_or("").replace(&format!("{}/", dir.path().display()), "");
        rows.push((case.label, first));
    }
    let mut table = format!("\n{title}\n| input | message |\n| --- | --- |\n");
    for (input, message) in rows {
        table += &format!("| {input} | {} |\n", message.replace('|', "\\|"));
    }
    eprintln!("{table}");
}

#[test]
fn views_and_references_that_the_output_would_inherit_are_refused() {
    let cases = vec![
        Refusal {
            label: "image bufferView 100 bytes past its buffer",
            glb: triangle_glb(|json, bin| {
                let view = with_image(json, bin);
                let len = json["bufferViews"][view]["byteLength"].as_u64().unwrap();
                json["bufferViews"][view]["byteLength"] = json!(len + 100);
            }),
            expected: vec!["/bufferViews/5", "run past the end of buffer 0"],
            code: Some("BUFFER_VIEW_TOO_LONG"),
        },
        Refusal {
            label: "bufferView used by nothing, past its buffer",
            glb: triangle_glb(|json, bin| {
                let view = fixtures::append_view(json, bin, &[0; 8]);
                json["bufferViews"][view]["byteLength"] = json!(4000);
            }),
            expected: vec!["/bufferViews/5", "run past the end of buffer 0"],
            code: Some("BUFFER_VIEW_TOO_LONG"),
        },
        Refusal {
            label: "animation accessor past its bufferView",
            glb: triangle_glb(|json, _| json["accessors"][4]["count"] = json!(40)),
            expected: vec!["/accessors/4", "run past bufferView 4"],
            code: Some("ACCESSOR_TOO_LONG"),
        },
        Refusal {
            label: "image in a bufferView without mimeType",
            glb: triangle_glb(|json, bin| {
                with_image(json, bin);
                json["images"][0].as_object_mut().unwrap().remove("mimeType");
            }),
            expected: vec!["/images/0/mimeType", "needs a mimeType"],
            code: None,
        },
        Refusal {
            label: "texture source 3 of 1 image",
            glb: triangle_glb(|json, bin| {
                with_image(json, bin);
                json["textures"][0]["source"] = json!(3);
            }),
            expected: vec!["/textures/0/source", "images[3] does not exist"],
            code: Some("UNRESOLVED_REFERENCE"),
        },
        Refusal {
            label: "node mesh 7 of 1 mesh",
            glb: triangle_glb(|json, _| {
                json["nodes"].as_array_mut().unwrap().push(json!({"mesh": 7}));
            }),
            expected: vec!["/nodes/1/mesh", "meshes[7] does not exist"],
            code: Some("UNRESOLVED_REFERENCE"),
        },
        Refusal {
            label: "an empty extensionsUsed",
            glb: triangle_glb(|json, _| json["extensionsUsed"] = json!([])),
            expected: vec!["/extensionsUsed", "empty"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "bufferView byteStride 6",
            glb: triangle_glb(|json, _| json["bufferViews"][3]["byteStride"] = json!(6)),
            expected: vec!["/bufferViews/3/byteStride", "not a multiple of 4"],
            code: None,
        },
    ];
    refuse_all("Load checks", cases);
}

#[test]
fn declared_bounds_that_are_missing_or_contradicted_by_the_values_are_refused() {
    let cases = vec![
        Refusal {
            label: "target POSITION max 2 where the largest delta is 1",
            glb: triangle_glb(|json, _| json["accessors"][1]["max"] = json!([0.0, 0.0, 2.0])),
            expected: vec!["/accessors/1/max/2", "max of component 2 is 2, but its largest value is 1"],
            code: Some("ACCESSOR_MAX_MISMATCH"),
        },
        Refusal {
            label: "POSITION min 0.5 above a vertex at 0",
            glb: triangle_glb(|json, _| json["accessors"][0]["min"][0] = json!(0.5)),
            expected: vec!["/accessors/0/min/0", "its smallest value is 0"],
            code: Some("ACCESSOR_MIN_MISMATCH"),
        },
        Refusal {
            label: "animation times max 2 where the last is 1",
            glb: triangle_glb(|json, _| json["accessors"][3]["max"] = json!([2.0])),
            expected: vec!["/accessors/3/max/0", "its largest value is 1"],
            code: Some("ACCESSOR_MAX_MISMATCH"),
        },
        Refusal {
            label: "indices max 5 of vertices 0..2",
            glb: triangle_glb(|json, _| {
                json["accessors"][2]["min"] = json!([0]);
                json["accessors"][2]["max"] = json!([5]);
            }),
            expected: vec!["/accessors/2/max/0", "max of component 0 is 5, but its largest value is 2"],
            code: Some("ACCESSOR_MAX_MISMATCH"),
        },
        Refusal {
            label: "sparse target whose one value exceeds its max",
            glb: triangle_glb(|json, bin| {
                let at = fixtures::append_view(json, bin, &[1]);
                json["accessors"][1] = json!({
                    "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0.5],
                    "sparse": {"count": 1, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": 1}}
                });
            }),
            expected: vec!["/accessors/1/max/2", "its largest value is 1"],
            code: Some("ACCESSOR_MAX_MISMATCH"),
        },
        Refusal {
            label: "POSITION without min and max",
            glb: triangle_glb(|json, _| {
                let acc = json["accessors"][0].as_object_mut().unwrap();
                acc.remove("min");
                acc.remove("max");
            }),
            expected: vec!["/meshes/0/primitives/0/attributes/POSITION", "has no min and no max"],
            code: Some("MESH_PRIMITIVE_POSITION_ACCESSOR_WITHOUT_BOUNDS"),
        },
        Refusal {
            label: "target POSITION without max",
            glb: triangle_glb(|json, _| {
                json["accessors"][1].as_object_mut().unwrap().remove("max");
            }),
            expected: vec!["/meshes/0/primitives/0/targets/0/POSITION", "has no max"],
            code: Some("MESH_PRIMITIVE_POSITION_ACCESSOR_WITHOUT_BOUNDS"),
        },
        Refusal {
            label: "a VEC3 min of two numbers",
            glb: triangle_glb(|json, _| json["accessors"][1]["min"] = json!([0.0, 0.0])),
            expected: vec!["/accessors/1/min", "min has 2 entries, but the accessor has 3 components"],
            code: None,
        },
    ];
    refuse_all("Declared bounds", cases);
}

/// `asset` with a wrong `max` on the POSITION of target `unread` (in its first
/// primitive), which a recipe that builds from `read` never reads: a build refuses it,
/// naming the bound, and writes nothing; with `--allow-invalid` it builds with a warning.
fn build_refuses_a_wrong_bound_on(asset: &Path, read: &str, unread: &str) {
    let label = asset.file_name().unwrap().to_string_lossy().into_owned();
    let source = std::fs::read(asset).unwrap();
    let chunks = morphmix::gltf::glb::parse(&source).unwrap();
    let mut json: Value = serde_json::from_slice(chunks.json).unwrap();
    let names: Vec<String> = serde_json::from_value(json["meshes"][0]["extras"]["targetNames"].clone()).unwrap();
    let t = names.iter().position(|n| n == unread).unwrap();
    let a = json["meshes"][0]["primitives"][0]["targets"][t]["POSITION"].as_u64().unwrap() as usize;
    let max = json["accessors"][a]["max"][1].as_f64().unwrap();
    json["accessors"][a]["max"][1] = json!(max + 1.0);
    let glb = morphmix::gltf::glb::write(json.to_string().as_bytes(), chunks.bin).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(&label);
    std::fs::write(&input, glb).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert!(reports[0].has_code("ACCESSOR_MAX_MISMATCH"), "{label}: {:?}", reports[0]);
    }
    let recipe = dir.path().join("mouth.yaml");
    std::fs::write(
        &recipe,
        format!("version: 1\nregions:\n  mouth: {{ moving: {{ target: {read}, min_relative: 0.03 }} }}\ntargets:\n  - {{ name: mouthOnly, regions: [ {{ region: mouth, target: {read} }} ] }}\n"),
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(1), "{label}: {stderr}");
    assert!(stderr.contains(&format!("/accessors/{a}/max/1")), "{label}: {stderr}");
    assert!(!out.exists(), "{label}: an output was written");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "{label}: files left beside the input");
    let (code, allowed) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out, &"--allow-invalid"]));
    assert_eq!(code, Some(0), "{label} with --allow-invalid: {allowed}");
    assert!(allowed.contains(&format!("/accessors/{a}/max/1")), "{label}: {allowed}");
}

/// The sample heads store their targets sparse, decoded when the mesh is: the bounds
/// are compared by the save, while it writes.
#[test]
fn a_build_refuses_a_wrong_bound_on_a_target_its_plan_does_not_read() {
    for sample in ["head_10k.glb", "head_100k.glb"] {
        build_refuses_a_wrong_bound_on(&assets::root().join("samples").join(sample), "jawOpen", "browDownRight");
    }
}

/// The ICT head's targets are dense and mapped: the values of those the plan does not
/// read are scanned while the output is written, and their bounds compared in that scan.
#[cfg(feature = "shared-assets")]
#[test]
fn a_build_refuses_a_wrong_bound_on_a_mapped_target_it_scans_while_writing() {
    build_refuses_a_wrong_bound_on(&assets::shared("ict-facekit/ict_facekit.glb"), "jawOpen", "browDown_L");
}

#[test]
fn declared_bounds_are_compared_in_single_precision() {
    // 0.1 has no exact f32; an exporter writing the double nearest the stored float, or
    // a few more digits than it needs, declares the same bound once rounded, as the
    // validator rounds it.
    let glb = triangle_glb(|json, bin| {
        // Vertex 1's x, the largest, becomes the float nearest 0.1.
        bin[12..16].copy_from_slice(&0.1f32.to_le_bytes());
        json["accessors"][0]["max"][0] = json!(0.1);
        json["accessors"][1]["max"][2] = json!(0.99999999999);
    });
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.glb");
    std::fs::write(&input, &glb).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert_eq!(reports[0].errors, 0, "the validator accepts these bounds: {:?}", reports[0]);
    }
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"copy", &input, &out]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
}

#[cfg(feature = "shared-assets")]
#[test]
fn morph_stress_test_with_a_doubled_buffer_view_is_refused() {
    let source = std::fs::read(assets::shared("khr-morph-stress-test/MorphStressTest.glb")).unwrap();
    let chunks = morphmix::gltf::glb::parse(&source).unwrap();
    let mut json: Value = serde_json::from_slice(chunks.json).unwrap();
    let len = json["bufferViews"][0]["byteLength"].as_u64().unwrap();
    json["bufferViews"][0]["byteLength"] = json!(len * 2);
    let glb = morphmix::gltf::glb::write(json.to_string().as_bytes(), chunks.bin).unwrap();
    refuse_all(
        "MorphStressTest",
        vec![Refusal {
            label: "MorphStressTest, bufferViews[0].byteLength doubled",
            glb,
            expected: vec!["/bufferViews/0", "run past the end of buffer 0"],
            code: Some("BUFFER_VIEW_TOO_LONG"),
        }],
    );
}

#[test]
fn unknown_required_extensions_are_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ext.glb");
    std::fs::write(
        &input,
        triangle_glb(|json, _| {
            let used = [
                "KHR_animation_pointer",
                "EXT_unknown_thing",
                "KHR_texture_transform",
                "ACME_packed_positions",
                "ACME_other",
            ];
            json["extensionsUsed"] = json!(used);
            json["extensionsRequired"] = json!(["KHR_texture_transform", "ACME_packed_positions", "ACME_other"]);
        }),
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"copy", &input, &out]));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("/extensionsRequired"), "{stderr}");
    assert!(stderr.contains("does not know: ACME_packed_positions, ACME_other"), "{stderr}");
    assert!(stderr.contains("--allow-unknown-extensions"), "{stderr}");
    assert!(!out.exists());
    let (code, stderr) = run(&os(&[&"copy", &input, &out, &"--allow-unknown-extensions"]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("warning:") && stderr.contains("ACME_packed_positions, ACME_other"), "{stderr}");
    eprintln!("unknown required extensions: {}", stderr.lines().next().unwrap_or(""));

    // Known pass-through extensions stay accepted without a flag.
    let input = dir.path().join("known.glb");
    std::fs::write(
        &input,
        triangle_glb(|json, _| {
            let known = json!(["KHR_texture_transform", "KHR_materials_unlit", "KHR_mesh_quantization", "VRMC_vrm"]);
            json["extensionsUsed"] = json!(["KHR_animation_pointer", "EXT_unknown_thing"]);
            json["extensionsUsed"].as_array_mut().unwrap().extend(known.as_array().unwrap().clone());
            json["extensionsRequired"] = known;
        }),
    )
    .unwrap();
    let (code, stderr) = run(&os(&[&"copy", &input, &out]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
}

/// The triangle with two targets (sharing one accessor) named `names`, and no animation.
fn two_targets(names: Value) -> Vec<u8> {
    triangle_glb(|json, _| {
        json.as_object_mut().unwrap().remove("animations");
        json.as_object_mut().unwrap().remove("extensionsUsed");
        json["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}, {"POSITION": 1}]);
        json["meshes"][0]["weights"] = json!([0.0, 0.0]);
        json["meshes"][0]["extras"]["targetNames"] = names;
    })
}

pub(crate) fn recipe(dir: &Path, target: &str) -> PathBuf {
    let path = dir.join("recipe.yaml");
    std::fs::write(
        &path,
        format!(
            "version: 1\nregions:\n  near: {{ sphere: {{ center: [0, 0, 0], radius: 0.5 }} }}\ntargets:\n  - {{ name: mixed, regions: [ {{ region: near, target: {target:?} }} ] }}\n"
        ),
    )
    .unwrap();
    path
}

#[test]
fn a_repeated_target_name_is_an_error_listing_the_indices() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("twins.glb");
    std::fs::write(&input, two_targets(json!(["up", "up"]))).unwrap();
    let out = dir.path().join("out.glb");
    let (code, stderr) = run(&os(&[&"build", &recipe(dir.path(), "up"), &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("2 targets named \"up\""), "{stderr}");
    assert!(stderr.contains("\"#0\"") && stderr.contains("\"#1\""), "{stderr}");
    assert!(!out.exists());
    eprintln!("repeated name: {}", stderr.lines().next().unwrap_or(""));
    // Naming one by index builds.
    let (code, stderr) = run(&os(&[&"build", &recipe(dir.path(), "#1"), &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(0), "{stderr}");
    validator::assert_valid(&[&out]);
}

/// A mesh the recipe does not touch is written through as it is, so a build checks its
/// values as `copy` does: a NaN position there is refused by both, naming the accessor,
/// and nothing is written.
#[test]
fn a_build_refuses_bad_values_in_a_mesh_its_recipe_does_not_touch() {
    let glb = triangle_glb(|json, bin| {
        let mut other = TRIANGLE.concat();
        other[4] = f32::NAN;
        let view = fixtures::append_view(json, bin, &fixtures::f32_bytes(&other));
        let accessors = json["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC3",
            "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}));
        let a = accessors.len() - 1;
        json["meshes"]
            .as_array_mut()
            .unwrap()
            .push(json!({"name": "Other", "primitives": [{"attributes": {"POSITION": a}}]}));
        json["nodes"].as_array_mut().unwrap().push(json!({"mesh": 1}));
        json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(1));
    });
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("two_meshes.glb");
    std::fs::write(&input, glb).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert!(reports[0].has_code("ACCESSOR_INVALID_FLOAT"), "{:?}", reports[0]);
    }
    let recipe = recipe(dir.path(), "up");
    let out = dir.path().join("out.glb");
    for args in [os(&[&"copy", &input, &out]), os(&[&"build", &recipe, &"-i", &input, &"-o", &out])] {
        let (code, stderr) = run(&args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains("/accessors/5") && stderr.contains("not finite"), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?}: an output was written");
    }
}

#[test]
fn target_names_of_the_wrong_length_name_what_they_reach() {
    for (names, label) in [(json!(["up"]), "shorter"), (json!(["up", "down", "extra"]), "longer")] {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("names.glb");
        std::fs::write(&input, two_targets(names.clone())).unwrap();
        let inspect = assets::morphmix_ok(&[OsString::from("inspect"), input.clone().into(), "--json".into()]);
        let report: Value = serde_json::from_str(&inspect).unwrap();
        let got: Vec<&str> =
            report["meshes"][0]["targets"].as_array().unwrap().iter().map(|t| t["name"].as_str().unwrap()).collect();
        let expected = if label == "shorter" { vec!["up", "#1"] } else { vec!["up", "down"] };
        assert_eq!(got, expected, "{label}");
        let out = dir.path().join("out.glb");
        let (code, stderr) = run(&os(&[&"build", &recipe(dir.path(), "up"), &"-i", &input, &"-o", &out]));
        assert_eq!(code, Some(0), "{label}: {stderr}");
        assert!(stderr.contains("warning:") && stderr.contains("/meshes/0/extras/targetNames"), "{label}: {stderr}");
        assert!(stderr.contains(&format!("{} names for 2 morph targets", names.as_array().unwrap().len())), "{stderr}");
        eprintln!("{label} names: {}", stderr.lines().find(|l| l.contains("names for")).unwrap_or(""));
        let written = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
        let names = &written.json()["meshes"][0]["extras"]["targetNames"];
        let want = if label == "shorter" { json!(["up", "target_1", "mixed"]) } else { json!(["up", "down", "mixed"]) };
        assert_eq!(names, &want, "{label}");
        validator::assert_valid(&[&out]);
    }
}

#[test]
fn build_and_batch_create_output_folders() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("tri.glb");
    std::fs::write(&input, two_targets(json!(["up", "down"]))).unwrap();
    let recipe = recipe(dir.path(), "up");
    let out = dir.path().join("new/deeper/out.glb");
    let (code, stderr) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(out.is_file());
    let manifest = dir.path().join("jobs.yaml");
    std::fs::write(
        &manifest,
        "jobs:\n  - { assets: \"*.glb\", recipe: recipe.yaml, output: \"built/{stem}/{name}\" }\n",
    )
    .unwrap();
    let (code, stderr) = run(&os(&[&"batch", &manifest]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(dir.path().join("built/tri/tri.glb").is_file());
}

#[test]
fn batch_jobs_on_one_asset_write_what_separate_builds_write() {
    // Three jobs on one asset share its load, its welded model and its D; two recipes
    // have the same decode needs, one other needs.
    let dir = tempfile::tempdir().unwrap();
    let head = dir.path().join("head.glb");
    std::fs::copy(assets::root().join("samples/head_10k.glb"), &head).unwrap();
    let recipes = ["scream", "blink_split", "brows_and_mouth"];
    for r in recipes {
        std::fs::copy(assets::root().join(format!("samples/{r}.yaml")), dir.path().join(format!("{r}.yaml"))).unwrap();
    }
    let mut manifest = String::from("jobs:\n");
    for r in recipes {
        manifest += &format!("  - {{ asset: head.glb, recipe: {r}.yaml, output: batch/{r}/out.glb }}\n");
    }
    std::fs::write(dir.path().join("jobs.yaml"), manifest).unwrap();
    let (code, stderr) = run(&os(&[&"batch", &dir.path().join("jobs.yaml")]));
    assert_eq!(code, Some(0), "{stderr}");
    for r in recipes {
        let alone = dir.path().join(format!("alone/{r}/out.glb"));
        let (code, stderr) = run(&os(&[&"build", &dir.path().join(format!("{r}.yaml")), &"-i", &head, &"-o", &alone]));
        assert_eq!(code, Some(0), "{stderr}");
        let batched = std::fs::read(dir.path().join(format!("batch/{r}/out.glb"))).unwrap();
        assert!(batched == std::fs::read(&alone).unwrap(), "{r}: the batch wrote other bytes than a build alone");
    }
}

/// The triangle with nodes appended after `edit` of its node list (node 0 shows the
/// mesh and is the scene's root).
fn with_nodes(edit: impl FnOnce(&mut Vec<Value>, &mut Vec<Value>)) -> Vec<u8> {
    triangle_glb(|json, _| {
        let mut nodes = json["nodes"].as_array().unwrap().clone();
        let mut roots = json["scenes"][0]["nodes"].as_array().unwrap().clone();
        edit(&mut nodes, &mut roots);
        json["nodes"] = json!(nodes);
        json["scenes"][0]["nodes"] = json!(roots);
    })
}

#[test]
fn node_hierarchies_transforms_and_weights_the_output_would_inherit_are_refused() {
    let cases = vec![
        Refusal {
            label: "a node with two parents",
            glb: with_nodes(|nodes, roots| {
                nodes.extend([json!({"children": [3]}), json!({"children": [3]}), json!({"name": "shared"})]);
                roots.extend([json!(1), json!(2)]);
            }),
            expected: vec!["/nodes/2/children/0", "node 3 is already a child of node 1"],
            code: Some("NODE_PARENT_OVERRIDE"),
        },
        Refusal {
            label: "two nodes that are each other's child",
            glb: with_nodes(|nodes, _| nodes.extend([json!({"children": [2]}), json!({"children": [1]})])),
            expected: vec!["/nodes/1", "node 1 is its own ancestor"],
            code: Some("NODE_LOOP"),
        },
        Refusal {
            label: "a scene root that is another node's child",
            glb: with_nodes(|nodes, roots| {
                nodes.push(json!({"children": [0]}));
                roots.push(json!(1));
            }),
            expected: vec!["/scenes/0/nodes/0", "node 0 is a child of node 1, so it cannot be a root"],
            code: Some("SCENE_NON_ROOT_NODE"),
        },
        Refusal {
            label: "an empty children array",
            glb: with_nodes(|nodes, _| nodes[0]["children"] = json!([])),
            expected: vec!["/nodes/0/children", "children is an empty array"],
            code: Some("EMPTY_ENTITY"),
        },
        Refusal {
            label: "a rotation of length 0.5",
            glb: with_nodes(|nodes, _| nodes[0]["rotation"] = json!([0.0, 0.0, 0.0, 0.5])),
            expected: vec!["/nodes/0/rotation", "rotation has length 0.5, more than 0.00769 from 1"],
            code: Some("ROTATION_NON_UNIT"),
        },
        Refusal {
            label: "a matrix and a translation",
            glb: with_nodes(|nodes, _| {
                nodes[0]["matrix"] = json!([2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1]);
                nodes[0]["translation"] = json!([0, 1, 0]);
            }),
            expected: vec!["/nodes/0/matrix", "a matrix or translation, rotation and scale, not both"],
            code: Some("NODE_MATRIX_TRS"),
        },
        Refusal {
            label: "a scale of two numbers",
            glb: with_nodes(|nodes, _| nodes[0]["scale"] = json!([1, 1])),
            expected: vec!["/nodes/0/scale", "scale must be an array of 3 numbers, not [1,1]"],
            code: Some("ARRAY_LENGTH_NOT_IN_LIST"),
        },
        Refusal {
            label: "two mesh weights for one target",
            glb: triangle_glb(|json, _| json["meshes"][0]["weights"] = json!([0.0, 0.5])),
            expected: vec!["/meshes/0/weights", "2 weights for 1 morph targets"],
            code: Some("MESH_INVALID_WEIGHTS_COUNT"),
        },
        Refusal {
            label: "two node weights for one target",
            glb: with_nodes(|nodes, _| nodes[0]["weights"] = json!([0.0, 0.5])),
            expected: vec!["/nodes/0/weights", "2 weights, but its mesh has 1 morph targets"],
            code: Some("NODE_WEIGHTS_INVALID"),
        },
        Refusal {
            label: "a skin on a node whose mesh has no joints",
            glb: triangle_glb(|json, _| {
                json["nodes"].as_array_mut().unwrap().push(json!({"name": "joint"}));
                json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(1));
                json["skins"] = json!([{"joints": [1]}]);
                json["nodes"][0]["skin"] = json!(0);
            }),
            expected: vec!["/nodes/0/skin", "a skin on a node whose mesh has no JOINTS_0"],
            code: Some("NODE_SKIN_WITH_NON_SKINNED_MESH"),
        },
    ];
    refuse_all("Nodes", cases);
}

/// 60 nodes, each the child of the two before it: a build refuses the hierarchy at
/// once, and with `--allow-invalid` walks each node once instead of once per path
/// (about 10¹² of them), so it finishes.
#[test]
fn a_hierarchy_with_exponentially_many_paths_is_refused_and_walked_once_when_allowed() {
    let glb = with_nodes(|nodes, roots| {
        let first = nodes.len();
        for i in 0..60 {
            let children: Vec<usize> = [i + 1, i + 2].into_iter().filter(|&c| c < 60).map(|c| first + c).collect();
            nodes.push(if children.is_empty() { json!({"name": "leaf"}) } else { json!({"children": children}) });
        }
        // Depth-first from this root first, the mesh's node after it.
        roots.insert(0, json!(first));
    });
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("paths.glb");
    std::fs::write(&input, glb).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert!(reports[0].has_code("NODE_PARENT_OVERRIDE"), "{:?}", reports[0]);
    }
    let recipe = recipe(dir.path(), "up");
    let out = dir.path().join("out.glb");
    // Walking the paths would not end: `run` fails the test after HANG.
    let (code, stderr) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out]));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("is already a child of node"), "{stderr}");
    let (code, stderr) = run(&os(&[&"build", &recipe, &"-i", &input, &"-o", &out, &"--allow-invalid", &"-q"]));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(out.exists());
}

/// The triangle GLB with its JSON chunk left one byte short of a multiple of 4 (a
/// space less than the padding GLB requires), its BIN chunk right after.
fn unaligned_glb() -> Vec<u8> {
    let (json, bin) = fixtures::triangle(TRIANGLE);
    let mut text = json.to_string().into_bytes();
    while text.len() % 4 != 3 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut glb = Vec::new();
    for word in [0x4654_6C67u32, 2, total as u32, text.len() as u32, 0x4E4F_534A] {
        glb.extend_from_slice(&word.to_le_bytes());
    }
    glb.extend_from_slice(&text);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    glb.extend_from_slice(&bin);
    glb
}

/// Shapes the validator's own test suite refuses and morphmix once wrote through
/// (issue 39): root collections that are not arrays of objects, a byteOffset without a
/// bufferView, a buffer's data URI of another media type, a GLB chunk of a length that
/// is not a multiple of 4.
#[test]
fn collections_offsets_media_types_and_chunks_of_the_wrong_shape_are_refused() {
    let cases = vec![
        Refusal {
            label: "samplers that are an object",
            glb: triangle_glb(|json, _| json["samplers"] = json!({})),
            expected: vec!["/samplers", "samplers must be an array, not an object"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a material that is a string",
            glb: triangle_glb(|json, _| json["materials"] = json!(["material"])),
            expected: vec!["/materials/0", "materials holds objects, not a string"],
            code: Some("TYPE_MISMATCH"),
        },
        Refusal {
            label: "a byteOffset on an accessor without a bufferView",
            glb: triangle_glb(|json, _| {
                let accessors = json["accessors"].as_array_mut().unwrap();
                accessors.push(json!({"byteOffset": 0, "componentType": 5126, "count": 3, "type": "VEC3"}));
            }),
            expected: vec!["/accessors/5/byteOffset", "byteOffset without a bufferView"],
            code: Some("UNSATISFIED_DEPENDENCY"),
        },
        Refusal {
            label: "a buffer's data URI of media type application/octet-stream2",
            glb: triangle_glb(|json, _| {
                let buffers = json["buffers"].as_array_mut().unwrap();
                buffers.push(json!({"uri": "data:application/octet-stream2;base64,AA==", "byteLength": 1}));
            }),
            expected: vec!["/buffers/1/uri", "application/octet-stream or application/gltf-buffer"],
            code: Some("BUFFER_DATA_URI_MIME_TYPE_INVALID"),
        },
        Refusal {
            label: "a JSON chunk of 4n + 3 bytes",
            glb: unaligned_glb(),
            expected: vec!["byte 12", "the JSON chunk's length is not a multiple of 4"],
            code: Some("GLB_CHUNK_LENGTH_UNALIGNED"),
        },
    ];
    refuse_all("Collections, offsets, media types and chunks", cases);
}

/// Data URIs that do not parse or decode (`INVALID_URI`): a buffer's is refused even
/// with `--allow-invalid`, having no bytes to give; an image's is a problem of its own,
/// which a `.gltf` written with `--allow-invalid` keeps. A buffer's media type is read
/// without regard to case, as the validator reads it.
#[test]
fn data_uris_that_do_not_parse_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = fixtures::triangle(TRIANGLE);
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut json: Value = serde_json::from_str(&fixtures::triangle_gltf(&json, &bin)).unwrap();
        edit(&mut json);
        json.to_string()
    };
    let buffer = with(&|json| {
        json["buffers"]
            .as_array_mut()
            .unwrap()
            .push(json!({"uri": "data:application/octet-stream;;base64,AA==", "byteLength": 1}))
    });
    let image = with(&|json| json["images"] = json!([{"uri": "data:image/png;base64,`"}]));
    let upper = with(&|json| {
        json["buffers"]
            .as_array_mut()
            .unwrap()
            .push(json!({"uri": "data:application/OCTET-STREAM;base64,AA==", "byteLength": 1}))
    });
    for (name, text, code, place, allowed) in [
        ("buffer.gltf", &buffer, "INVALID_URI", "/buffers/1/uri", false),
        ("image.gltf", &image, "INVALID_URI", "/images/0/uri", true),
    ] {
        let input = dir.path().join(name);
        std::fs::write(&input, text).unwrap();
        if let Some(reports) = validator::validate(&[&input]) {
            assert!(reports[0].has_code(code), "{name}: {}", reports[0]);
        }
        let out = dir.path().join(format!("out-{name}"));
        let (status, stderr) = run(&os(&[&"copy", &input, &out]));
        assert_eq!(status, Some(1), "{name}: {stderr}");
        assert!(stderr.contains(place) && stderr.contains("error: invalid:"), "{name}: {stderr}");
        assert!(!out.exists(), "{name}: written");
        let (status, stderr) = run(&os(&[&"copy", &input, &out, &"--allow-invalid"]));
        assert_eq!(status == Some(0), allowed, "{name} with --allow-invalid: {stderr}");
    }
    let input = dir.path().join("upper.gltf");
    std::fs::write(&input, &upper).unwrap();
    if let Some(reports) = validator::validate(&[&input]) {
        assert_eq!(reports[0].errors, 0, "{}", reports[0]);
    }
    let (status, stderr) = run(&os(&[&"copy", &input, &dir.path().join("upper-out.gltf")]));
    assert_eq!(status, Some(0), "{stderr}");
}
