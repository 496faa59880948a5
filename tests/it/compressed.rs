//! `EXT_meshopt_compression` and `KHR_mesh_quantization` inputs, made at test time by
//! the pinned npm `gltfpack` (tools/package.json) from the samples and from ICT-FaceKit:
//! the new targets equal those of the uncompressed build (compared by position, since
//! gltfpack drops mesh names and merges and reorders vertices), the compressed views are
//! written back byte for byte, three.js (GLTFLoader with `MeshoptDecoder`) loads the
//! output with the new targets and the validator reports no error. Also the shipping
//! pipeline `morphmix build` → `gltfpack`, and broken compressed streams.
//!
//! gltfpack follows the validator's policy (common/validator.rs): with
//! `MORPHMIX_REQUIRE_VALIDATOR=1` a missing gltfpack or node fails the test; otherwise
//! the test prints why and checks nothing more.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::{Mat4, Quat, Vec3};
use morphmix::gltf::{accessor, Asset, LoadOptions};
use serde::Deserialize;
use serde_json::{json, Value};

use crate::common::assets::{self, args};
use crate::common::fixtures;
use crate::common::validator::{self, REQUIRE_ENV};

const INSTALL_HINT: &str = "run `npm ci --prefix tools`";
const EXT: &str = "EXT_meshopt_compression";

fn tools_dir() -> PathBuf {
    assets::root().join("tools")
}

/// Why gltfpack cannot run, or `None` when it can. Checked once per test process.
fn gltfpack_missing() -> Option<&'static str> {
    static REASON: OnceLock<Option<String>> = OnceLock::new();
    REASON
        .get_or_init(|| {
            let installed = tools_dir().join("node_modules/gltfpack/package.json");
            let Ok(text) = std::fs::read_to_string(&installed) else {
                return Some(format!("{} is missing", installed.display()));
            };
            let manifest = std::fs::read_to_string(tools_dir().join("package.json")).expect("tools/package.json");
            let pinned: Value = serde_json::from_str(&manifest).expect("tools/package.json is JSON");
            let found: Value = serde_json::from_str(&text).expect("gltfpack's package.json is JSON");
            assert_eq!(
                found["version"], pinned["dependencies"]["gltfpack"],
                "tools/node_modules holds another gltfpack than tools/package.json pins: {INSTALL_HINT}"
            );
            match Command::new("node").arg("--version").output() {
                Ok(out) if out.status.success() => None,
                Ok(out) => Some(format!("`node --version` failed: {}", out.status)),
                Err(err) => Some(format!("cannot run `node`: {err}")),
            }
        })
        .as_deref()
}

/// Runs the pinned gltfpack; `None` when it is not installed and not required.
#[must_use = "None means gltfpack did not run"]
fn gltfpack(input: &Path, output: &Path, flags: &[&str]) -> Option<()> {
    if let Some(reason) = gltfpack_missing() {
        let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1");
        assert!(!required, "gltfpack required ({REQUIRE_ENV}=1) but not available: {reason}; {INSTALL_HINT}");
        eprintln!("gltfpack not installed: {INSTALL_HINT} ({reason})");
        return None;
    }
    let out = Command::new("node")
        .arg(tools_dir().join("node_modules/gltfpack/cli.js"))
        .arg("-i")
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(flags)
        .output()
        .expect("cannot run node");
    assert!(
        out.status.success() && output.is_file(),
        "gltfpack {flags:?} on {} failed ({}):\n{}{}",
        input.display(),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    Some(())
}

/// What three.js makes of a file's morph targets (tools/three-morphs.mjs).
#[derive(Debug, Deserialize)]
struct ThreeReport {
    warnings: Vec<String>,
    meshes: Vec<ThreeMesh>,
}

#[derive(Debug, Deserialize)]
struct ThreeMesh {
    mesh: usize,
    primitive: usize,
    names: Vec<Option<String>>,
    targets: Vec<ThreeTarget>,
}

#[derive(Debug, Deserialize)]
struct ThreeTarget {
    count: usize,
    sum_abs: f64,
}

/// Loads `file` in three.js; runs only where gltfpack did (same tools folder).
fn three_morphs(file: &Path) -> ThreeReport {
    let out = Command::new("node")
        .arg(tools_dir().join("three-morphs.mjs"))
        .arg(file)
        .current_dir(assets::root())
        .output()
        .expect("cannot run node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "three-morphs.mjs failed on {} ({}):\n{}{stdout}",
        file.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("bad three-morphs output ({e}): {stdout}"))
}

fn load(path: &Path) -> Asset {
    Asset::load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The world matrix of the first node that shows mesh `mesh`.
fn world_of_mesh(json: &Value, mesh: usize) -> Mat4 {
    let nodes = json["nodes"].as_array().expect("nodes");
    let local = |n: &Value| -> Mat4 {
        if let Some(m) = n.get("matrix").and_then(Value::as_array) {
            let m: Vec<f32> = m.iter().map(|x| x.as_f64().unwrap() as f32).collect();
            return Mat4::from_cols_slice(&m);
        }
        let v = |key: &str, default: &[f32]| -> Vec<f32> {
            n.get(key)
                .and_then(Value::as_array)
                .map_or(default.to_vec(), |a| a.iter().map(|x| x.as_f64().unwrap() as f32).collect())
        };
        let (t, r, s) = (v("translation", &[0.0; 3]), v("rotation", &[0.0, 0.0, 0.0, 1.0]), v("scale", &[1.0; 3]));
        Mat4::from_scale_rotation_translation(
            Vec3::from_slice(&s),
            Quat::from_xyzw(r[0], r[1], r[2], r[3]),
            Vec3::from_slice(&t),
        )
    };
    let parent: HashMap<usize, usize> = nodes
        .iter()
        .enumerate()
        .flat_map(|(p, n)| {
            n["children"].as_array().into_iter().flatten().map(move |c| (c.as_u64().unwrap() as usize, p))
        })
        .collect();
    let mut at = nodes.iter().position(|n| n["mesh"].as_u64() == Some(mesh as u64)).expect("a node shows the mesh");
    let mut m = local(&nodes[at]);
    while let Some(&p) = parent.get(&at) {
        m = local(&nodes[p]) * m;
        at = p;
    }
    m
}

/// Every vertex of mesh 0 in world space, with the world-space POSITION delta of each
/// named target.
struct Vertices {
    positions: Vec<Vec3>,
    /// The name of each vertex's material (gltfpack keeps them with -km, and merges
    /// primitives of one material): vertices of different primitives can share a
    /// position without being one node.
    materials: Vec<String>,
    deltas: HashMap<String, Vec<Vec3>>,
}

fn world_vertices(path: &Path, names: &[&str]) -> Vertices {
    let asset = load(path);
    let json = asset.json();
    let world = world_of_mesh(json, 0);
    let target_names: Vec<&str> = json["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .expect("targetNames")
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    let mut out = Vertices { positions: Vec::new(), materials: Vec::new(), deltas: HashMap::new() };
    for prim in json["meshes"][0]["primitives"].as_array().unwrap() {
        let base =
            accessor::read_vec3(&asset, prim["attributes"]["POSITION"].as_u64().unwrap() as usize, "/test").unwrap();
        out.positions.extend(base.iter().map(|p| world.transform_point3(*p)));
        let material = prim["material"].as_u64().map_or(String::new(), |m| {
            json["materials"][m as usize]["name"].as_str().map_or_else(|| format!("#{m}"), str::to_owned)
        });
        out.materials.extend(base.iter().map(|_| material.clone()));
        for name in names {
            let t =
                target_names.iter().position(|n| n == name).unwrap_or_else(|| panic!("{name} not in {target_names:?}"));
            let d = accessor::read_vec3(&asset, prim["targets"][t]["POSITION"].as_u64().unwrap() as usize, "/test")
                .unwrap();
            out.deltas.entry(name.to_string()).or_default().extend(d.iter().map(|v| world.transform_vector3(*v)));
        }
    }
    out
}

/// For each vertex of `got`, the vertex of `want` at the nearest position (a grid of
/// cells `cell` wide; gltfpack merges and reorders vertices, so indices do not match).
/// Only vertices of one material match; those that share a position but not their
/// motion (lips that touch at rest) are told apart by their reference targets' deltas.
fn match_by_position(got: &Vertices, want: &Vertices, refs: &[&str], cell: f32) -> Vec<usize> {
    let key = |p: Vec3| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in want.positions.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    let cost = |i: usize, j: usize| {
        want.positions[j].distance(got.positions[i])
            + refs.iter().map(|r| want.deltas[*r][j].distance(got.deltas[*r][i])).sum::<f32>()
    };
    (0..got.positions.len())
        .map(|i| {
            let (x, y, z) = key(got.positions[i]);
            let mut best = (f32::INFINITY, usize::MAX);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        for &j in grid.get(&(x + dx, y + dy, z + dz)).into_iter().flatten() {
                            if want.materials[j] != got.materials[i] {
                                continue;
                            }
                            let c = cost(i, j);
                            if c < best.0 {
                                best = (c, j);
                            }
                        }
                    }
                }
            }
            assert!(best.1 != usize::MAX, "no uncompressed vertex within {cell} of {}", got.positions[i]);
            best.1
        })
        .collect()
}

/// The largest difference of the named targets' deltas, compressed build vs plain build,
/// over vertices matched by position (and by the `refs` targets' deltas).
fn max_delta_difference(compressed: &Path, plain: &Path, names: &[&str], refs: &[&str], cell: f32) -> f32 {
    let all: Vec<&str> = names.iter().chain(refs).copied().collect();
    let c = world_vertices(compressed, &all);
    let p = world_vertices(plain, &all);
    let matched = match_by_position(&c, &p, refs, cell);
    let mut worst = 0.0f32;
    for name in names {
        let (dc, dp) = (&c.deltas[*name], &p.deltas[*name]);
        for (i, &j) in matched.iter().enumerate() {
            let e = (dc[i] - dp[j]).length();
            worst = worst.max(e);
        }
    }
    worst
}

fn diameter(path: &Path) -> f32 {
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", "--json", path])).unwrap();
    report["meshes"][0]["diameter"].as_f64().unwrap() as f32
}

/// The compressed views of `input` are in `output` byte for byte, the input's
/// bufferViews, buffers (fallback included) and extension lists are unchanged.
fn assert_compressed_views_kept(input: &Path, output: &Path) {
    let (a, b) = (load(input), load(output));
    let (ja, jb) = (a.json(), b.json());
    assert_eq!(ja["extensionsUsed"], jb["extensionsUsed"]);
    assert_eq!(ja["extensionsRequired"], jb["extensionsRequired"]);
    let views = ja["bufferViews"].as_array().unwrap();
    let mut compressed = 0;
    for (i, view) in views.iter().enumerate() {
        assert_eq!(view, &jb["bufferViews"][i], "bufferView {i} changed");
        let Some(ext) = view["extensions"].get(EXT) else { continue };
        compressed += 1;
        let bytes = |asset: &Asset| {
            let data = asset.buffers()[ext["buffer"].as_u64().unwrap() as usize].to_vec();
            let start = ext["byteOffset"].as_u64().unwrap_or(0) as usize;
            data[start..start + ext["byteLength"].as_u64().unwrap() as usize].to_vec()
        };
        assert!(bytes(&a) == bytes(&b), "the compressed bytes of bufferView {i} changed");
    }
    assert!(compressed > 0, "{} has no compressed bufferView", input.display());
    for (i, buffer) in ja["buffers"].as_array().unwrap().iter().enumerate() {
        if buffer.pointer("/extensions/EXT_meshopt_compression/fallback").is_some() {
            assert_eq!(buffer, &jb["buffers"][i], "the fallback buffer {i} changed");
        }
    }
}

/// three.js loads `output` with `names` among mesh 0's targets, POSITION values as the
/// file has them; and the validator reports no error.
fn assert_clients_load(output: &Path, names: &[&str]) {
    let report = three_morphs(output);
    assert!(report.warnings.is_empty(), "three.js warned: {:?}", report.warnings);
    let asset = load(output);
    let prims = asset.json()["meshes"][0]["primitives"].as_array().unwrap().clone();
    for m in report.meshes.iter().filter(|m| m.mesh == 0) {
        for name in names {
            let t =
                m.names.iter().position(|n| n.as_deref() == Some(name)).unwrap_or_else(|| {
                    panic!("three.js has no target {name} on primitive {}: {:?}", m.primitive, m.names)
                });
            let acc = prims[m.primitive]["targets"][t]["POSITION"].as_u64().unwrap() as usize;
            let values = accessor::read_vec3(&asset, acc, "/test").unwrap();
            let sum: f64 = values.iter().map(|v| f64::from(v.abs().element_sum())).sum();
            assert_eq!(m.targets[t].count, values.len());
            assert!(
                (m.targets[t].sum_abs - sum).abs() <= 1e-4 * sum.max(1e-9),
                "{name} on primitive {}: three.js reads Σ|Δ| = {}, the file has {sum}",
                m.primitive,
                m.targets[t].sum_abs
            );
        }
    }
    assert!(report.meshes.iter().any(|m| m.mesh == 0), "three.js shows no primitive of mesh 0");
    validator::assert_valid(&[output]);
}

/// The sample recipe for head_10k without its mesh name (gltfpack drops mesh names), with
/// the region in scene space when `scene`.
fn head_recipe(dir: &Path, scene: bool) -> PathBuf {
    let text = std::fs::read_to_string(assets::root().join("samples/blend.yaml")).unwrap();
    let text: String = text.lines().filter(|l| !l.starts_with("mesh:")).map(|l| format!("{l}\n")).collect();
    let mut text = text;
    if scene {
        text = text.replace("radius: 0.02 }", "radius: 0.02, space: scene }");
        assert!(text.contains("space: scene"), "the sample recipe changed: {text}");
    }
    let path = dir.join(if scene { "head_scene.yaml" } else { "head.yaml" });
    std::fs::write(&path, text).unwrap();
    path
}

const HEAD_TARGETS: &[&str] = &["jawOpenSmileReplace", "jawOpenSmileAdd"];
/// Targets of the input that tell apart vertices at one position.
const HEAD_REFS: &[&str] = &["jawOpen", "eyeBlinkLeft", "eyeBlinkRight"];

/// How finely gltfpack stored the positions of mesh 0, in scene units: the largest
/// spacing between representable positions, which bounds how far it moved a vertex (by
/// half of it) and a delta component (by half of it again).
///
/// Integer positions (plain `-cc`): one unit of the dequantization scale gltfpack moves
/// into the node. Float positions: gltfpack keeps some mantissa bits (`-vpf`, 14 by
/// default; all 23 with `-noq`), read back from the trailing zero bits of every stored
/// coordinate, so the spacing at coordinate x is 2^(exponent(x) − kept bits), largest at
/// the largest coordinate.
fn position_step(packed: &Path) -> f32 {
    let asset = load(packed);
    let json = asset.json();
    let scale = world_of_mesh(json, 0).x_axis.length();
    let (mut kept_bits, mut largest_exponent, mut integer) = (0u32, i32::MIN, false);
    for prim in json["meshes"][0]["primitives"].as_array().unwrap() {
        let index = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let (info, values) = accessor::read_f32(&asset, index, "/test").unwrap();
        if info.component_type != accessor::ComponentType::F32 {
            assert!(!info.normalized, "normalized positions: no test reads them yet");
            integer = true;
            continue;
        }
        for x in values.iter().filter(|x| x.is_normal()) {
            let bits = x.to_bits();
            let mantissa = bits & 0x7f_ffff;
            kept_bits = kept_bits.max(23 - mantissa.trailing_zeros().min(23));
            largest_exponent = largest_exponent.max(((bits >> 23) & 0xff) as i32 - 127);
        }
    }
    if integer {
        return scale;
    }
    scale * 2f32.powi(largest_exponent - kept_bits as i32)
}

/// gltfpack `flags` on `input`, then the recipe on the compressed and the plain input;
/// returns the largest delta difference, D and the step of the positions gltfpack wrote
/// ([`position_step`]).
fn compressed_vs_plain(
    input: &Path,
    recipe: &Path,
    flags: &[&str],
    names: &[&str],
    refs: &[&str],
) -> Option<(f32, f32, f32)> {
    let dir = tempfile::tempdir().unwrap();
    let packed = dir.path().join("packed.glb");
    gltfpack(input, &packed, flags)?;
    let (out_c, out_p) = (dir.path().join("c.glb"), dir.path().join("p.glb"));
    assets::morphmix_ok(args!["build", "-q", recipe, "-i", packed, "-o", out_c]);
    assets::morphmix_ok(args!["build", "-q", recipe, "-i", input, "-o", out_p]);
    let d = diameter(input);
    let worst = max_delta_difference(&out_c, &out_p, names, refs, d * 1e-3);
    assert_compressed_views_kept(&packed, &out_c);
    assert_clients_load(&out_c, names);
    let step = position_step(&packed);
    eprintln!(
        "{flags:?}: largest delta difference {worst:e} = {:e} D = {:.3} steps (step {step:e} = {:e} D; welded nodes {} packed, {} plain)",
        worst / d,
        worst / step,
        step / d,
        welded_nodes(&packed),
        welded_nodes(input)
    );
    Some((worst, d, step))
}

/// Welded nodes of mesh 0, as `inspect` reports them.
fn welded_nodes(path: &Path) -> u64 {
    let report: Value = serde_json::from_str(&assets::morphmix_ok(args!["inspect", "--json", path])).unwrap();
    report["meshes"][0]["nodes"].as_u64().unwrap()
}

#[test]
fn compression_only_gives_the_uncompressed_targets() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = head_recipe(dir.path(), false);
    let head = assets::root().join("samples/head_10k.glb");
    let Some((worst, d, step)) =
        compressed_vs_plain(&head, &recipe, &["-cc", "-noq", "-kn", "-km"], HEAD_TARGETS, HEAD_REFS)
    else {
        return;
    };
    assert!(step <= d * 2f32.powi(-23), "-noq keeps every mantissa bit (step {step})");
    assert!(worst <= 1e-6 * d, "-cc -noq: deltas differ by {worst} (D = {d})");
}

#[test]
fn float_quantized_positions_give_the_targets_within_the_step() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = head_recipe(dir.path(), false);
    let head = assets::root().join("samples/head_10k.glb");
    let Some((worst, d, step)) =
        compressed_vs_plain(&head, &recipe, &["-cc", "-vpf", "-kn", "-km"], HEAD_TARGETS, HEAD_REFS)
    else {
        return;
    };
    assert!(step > d * 2f32.powi(-20), "-vpf rounds the positions (step {step})");
    // Positions and deltas each rounded by at most half a step a component.
    assert!(worst <= 3f32.sqrt() * step, "-cc -vpf: deltas differ by {worst} (step {step}, D = {d})");
}

#[test]
fn integer_positions_select_in_scene_space() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = head_recipe(dir.path(), true);
    let head = assets::root().join("samples/head_10k.glb");
    let Some((worst, d, step)) = compressed_vs_plain(&head, &recipe, &["-cc", "-kn", "-km"], HEAD_TARGETS, HEAD_REFS)
    else {
        return;
    };
    // Integer positions and deltas, each rounded to the step: a delta is off by at most
    // one step a component.
    assert!(worst <= 3f32.sqrt() * step, "-cc: deltas differ by {worst} (step {step}, D = {d})");
}

#[test]
fn the_mesh_space_recipe_on_integer_positions_says_to_use_scene_space() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = head_recipe(dir.path(), false);
    let packed = dir.path().join("packed.glb");
    let Some(()) = gltfpack(&assets::root().join("samples/head_10k.glb"), &packed, &["-cc", "-kn", "-km"]) else {
        return;
    };
    let out = dir.path().join("out.glb");
    let err = assets::morphmix_fails(args!["build", recipe, "-i", packed, "-o", out]);
    assert!(err.contains("selects no vertex") && err.contains("space: scene"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_gltf_with_a_fallback_buffer_writes_gltf_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = head_recipe(dir.path(), false);
    let packed = dir.path().join("packed.gltf");
    let Some(()) = gltfpack(&assets::root().join("samples/head_10k.glb"), &packed, &["-cc", "-noq", "-kn", "-km"])
    else {
        return;
    };
    for out in ["out.gltf", "out.glb"] {
        let out = dir.path().join(out);
        assets::morphmix_ok(args!["build", "-q", recipe, "-i", packed, "-o", out]);
        assert_compressed_views_kept(&packed, &out);
        assert_clients_load(&out, HEAD_TARGETS);
    }
}

/// The pipeline the README recommends for shipping: build on the plain asset, then
/// compress with gltfpack; names survive with -kn -km (gltfpack keeps
/// `extras.targetNames`), and three.js loads the targets under their names.
#[test]
fn build_then_gltfpack_keeps_the_targets_and_their_names() {
    let dir = tempfile::tempdir().unwrap();
    let built = dir.path().join("built.glb");
    assets::morphmix_ok(args![
        "build",
        "-q",
        assets::root().join("samples/blend.yaml"),
        "-i",
        assets::root().join("samples/head_10k.glb"),
        "-o",
        built
    ]);
    let shipped = dir.path().join("shipped.glb");
    let Some(()) = gltfpack(&built, &shipped, &["-cc", "-kn", "-km"]) else { return };
    let json = load(&shipped).json().clone();
    let names = json["meshes"][0]["extras"]["targetNames"].as_array().expect("gltfpack kept targetNames").clone();
    for name in HEAD_TARGETS {
        assert!(names.iter().any(|n| n == name), "{name} lost by gltfpack: {names:?}");
    }
    let report = three_morphs(&shipped);
    for m in &report.meshes {
        for name in HEAD_TARGETS {
            let t = m.names.iter().position(|n| n.as_deref() == Some(name));
            let t = t.unwrap_or_else(|| panic!("three.js has no {name} on primitive {}: {:?}", m.primitive, m.names));
            assert!(m.targets[t].count > 0);
        }
    }
    let moved = report
        .meshes
        .iter()
        .map(|m| m.targets[m.names.iter().position(|n| n.as_deref() == Some(HEAD_TARGETS[0])).unwrap()].sum_abs)
        .sum::<f64>();
    assert!(moved > 0.0, "{} does not move after gltfpack", HEAD_TARGETS[0]);
    validator::assert_valid(&[&shipped]);
    // And morphmix reads the shipped file back.
    assets::morphmix_ok(args!["inspect", shipped]);
}

// --- Broken compressed streams: exit 1 naming the bufferView, no output. -------------

/// The triangle fixture with its POSITION view compressed (attributes, stride 12) into
/// a second view of buffer 0, the original view turned into a fallback-buffer view.
fn compressed_triangle(edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> Vec<u8> {
    let (mut json, mut bin) = fixtures::triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let view = &json["bufferViews"][0];
    let (offset, length) =
        (view["byteOffset"].as_u64().unwrap_or(0) as usize, view["byteLength"].as_u64().unwrap() as usize);
    let positions: Vec<[u32; 3]> = bin[offset..offset + length]
        .chunks_exact(12)
        .map(|c| std::array::from_fn(|k| u32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]])))
        .collect();
    let encoded = meshopt::encode_vertex_buffer(&positions).unwrap();
    let at = bin.len().next_multiple_of(4);
    bin.resize(at, 0);
    bin.extend_from_slice(&encoded);
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    json["buffers"][0]["byteLength"] = json!(bin.len());
    json["buffers"]
        .as_array_mut()
        .unwrap()
        .push(json!({"byteLength": length, "extensions": {EXT: {"fallback": true}}}));
    json["bufferViews"][0] = json!({
        "buffer": 1, "byteOffset": 0, "byteLength": length, "byteStride": 12,
        "extensions": {EXT: {"buffer": 0, "byteOffset": at, "byteLength": encoded.len(), "byteStride": 12, "mode": "ATTRIBUTES", "count": positions.len()}}
    });
    for list in ["extensionsUsed", "extensionsRequired"] {
        match json[list].as_array_mut() {
            Some(names) => names.push(json!(EXT)),
            None => json[list] = json!([EXT]),
        }
    }
    edit(&mut json, &mut bin);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

fn assert_refused(name: &str, glb: &[u8], expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(name);
    std::fs::write(&input, glb).unwrap();
    let out = dir.path().join("out.glb");
    let err = assets::morphmix_fails(args!["copy", input, out]);
    for e in expected {
        assert!(err.contains(e), "{name}: {err:?} should contain {e:?}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "{name}: no output may be written");
}

const PLACE: &str = "/bufferViews/0/extensions/EXT_meshopt_compression";

#[test]
fn a_sound_compressed_fixture_loads_and_copies_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ok.glb");
    let glb = compressed_triangle(|_, _| {});
    std::fs::write(&input, &glb).unwrap();
    let out = dir.path().join("out.glb");
    assets::morphmix_ok(args!["copy", input, out]);
    assert!(std::fs::read(&out).unwrap() == glb, "copy changed a compressed asset");
}

#[test]
fn a_truncated_stream_is_refused() {
    let glb = compressed_triangle(|json, _| {
        let n = json["bufferViews"][0]["extensions"][EXT]["byteLength"].as_u64().unwrap();
        json["bufferViews"][0]["extensions"][EXT]["byteLength"] = json!(n - 4);
    });
    assert_refused("cut.glb", &glb, &[PLACE, "does not decode", "truncated"]);
}

#[test]
fn a_damaged_stream_header_is_refused() {
    let glb = compressed_triangle(|json, bin| {
        let at = json["bufferViews"][0]["extensions"][EXT]["byteOffset"].as_u64().unwrap() as usize;
        bin[at] = 0x00;
    });
    assert_refused("header.glb", &glb, &[PLACE, "does not decode", "version"]);
}

#[test]
fn a_filter_that_does_not_fit_the_stride_is_refused() {
    for (filter, needs) in [("QUATERNION", "needs 8"), ("OCTAHEDRAL", "needs 4 or 8")] {
        let glb = compressed_triangle(|json, _| json["bufferViews"][0]["extensions"][EXT]["filter"] = json!(filter));
        assert_refused("filter.glb", &glb, &[PLACE, filter, "byteStride 12", needs]);
    }
    let glb = compressed_triangle(|json, _| json["bufferViews"][0]["extensions"][EXT]["mode"] = json!("TRIANGLES"));
    assert_refused("mode.glb", &glb, &[PLACE, "TRIANGLES", "byteStride of 2 or 4"]);
}

#[test]
fn a_count_that_disagrees_with_the_view_is_refused() {
    let glb = compressed_triangle(|json, _| json["bufferViews"][0]["extensions"][EXT]["count"] = json!(4));
    assert_refused("count.glb", &glb, &[&format!("{PLACE}/count"), "count 4 × byteStride 12", "byteLength 36"]);
    // A count the view agrees with but the accessor overruns.
    let glb = compressed_triangle(|json, _| json["accessors"][0]["count"] = json!(4));
    assert_refused("accessor.glb", &glb, &["/accessors/0", "run past bufferView 0"]);
    // A huge count that no compressed stream of this size could hold.
    let glb = compressed_triangle(|json, _| {
        json["bufferViews"][0]["extensions"][EXT]["count"] = json!(1u64 << 40);
        json["bufferViews"][0]["byteLength"] = json!(12u64 << 40);
        json["buffers"][1]["byteLength"] = json!(12u64 << 40);
    });
    assert_refused("huge.glb", &glb, &[PLACE, "far more than"]);
}

#[test]
fn compressed_bytes_in_the_fallback_buffer_are_refused() {
    let glb = compressed_triangle(|json, _| json["bufferViews"][0]["extensions"][EXT]["buffer"] = json!(1));
    assert_refused("fallback.glb", &glb, &[PLACE, "run past the end of buffer 1", "fallback"]);
}

// --- ICT-FaceKit ---------------------------------------------------------------------

#[cfg(feature = "shared-assets")]
mod ict {
    use super::*;

    const ICT_TARGETS: &[&str] = &["jawOpenMasked", "smileBlinkLeft"];
    const ICT_REFS: &[&str] = &["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L"];

    /// ICT-FaceKit and its interop recipe.
    fn ict() -> (PathBuf, PathBuf) {
        (assets::shared("ict-facekit/ict_facekit.glb"), assets::root().join("tests/interop/recipes/ict_facekit.yaml"))
    }

    /// The same targets selected by spheres in scene space. The interop recipe selects
    /// by how far ICT's noisy targets move a node, a threshold that quantized deltas
    /// cross; spheres keep the selections comparable on quantized copies.
    fn ict_spatial(dir: &Path) -> (PathBuf, PathBuf) {
        let recipe = dir.join("ict_spatial.yaml");
        std::fs::write(
            &recipe,
            "version: 1\nregions:\n  \
             mouth: { sphere: { center: [0.0, -0.06, 0.11], radius: 0.03, space: scene } }\n  \
             leftEye: { sphere: { center: [0.035, 0.03, 0.095], radius: 0.015, space: scene } }\ntargets:\n  \
             - { name: jawOpenMasked, regions: [ { region: mouth, target: jawOpen } ] }\n  \
             - { name: smileBlinkLeft, base: mouthSmile_L, regions: [ { region: leftEye, target: eyeBlink_L } ] }\n",
        )
        .unwrap();
        (assets::shared("ict-facekit/ict_facekit.glb"), recipe)
    }

    #[test]
    fn ict_compression_only_gives_the_uncompressed_targets() {
        let (ict, recipe) = ict();
        let Some((worst, d, _)) =
            compressed_vs_plain(&ict, &recipe, &["-cc", "-noq", "-kn", "-km"], ICT_TARGETS, ICT_REFS)
        else {
            return;
        };
        assert!(worst <= 1e-6 * d, "ICT -cc -noq: deltas differ by {worst} (D = {d})");
    }

    #[test]
    fn ict_float_quantized_positions_give_close_targets() {
        let dir = tempfile::tempdir().unwrap();
        let (ict, recipe) = ict_spatial(dir.path());
        let Some((worst, d, step)) =
            compressed_vs_plain(&ict, &recipe, &["-cc", "-vpf", "-kn", "-km"], ICT_TARGETS, ICT_REFS)
        else {
            return;
        };
        // gltfpack keeps one exponent per primitive and axis, so the face and the back
        // of the head store the jaw line on grids of spacing 1.5e-5 and 7.6e-6, 32 and
        // 16 times the weld tolerance; the weld allows for that (docs/method.md §2).
        // Without it the seam came apart (26,870 nodes against 26,465) and the mouth's
        // rings stopped at it: 96 steps. A wrong dequantization is off by a good part
        // of D. Positions and deltas each rounded by at most half a step a component.
        assert!(worst <= 3f32.sqrt() * step, "ICT -cc -vpf: deltas differ by {worst} (step {step}, D = {d})");
    }

    #[test]
    fn ict_integer_positions_give_close_targets() {
        // The spheres are in scene space: gltfpack's dequantization transform moves
        // the mesh's own coordinates.
        let dir = tempfile::tempdir().unwrap();
        let (ict, scene) = ict_spatial(dir.path());
        let Some((worst, d, step)) = compressed_vs_plain(&ict, &scene, &["-cc", "-kn", "-km"], ICT_TARGETS, ICT_REFS)
        else {
            return;
        };
        // A known limit, not within the step (measured: 2.5e-3 D, 36 steps of 7.0e-5 D; 26,399
        // nodes against 26,465). ICT has vertices at one place whose deltas differ by
        // noise, 1e-6 to 1e-4 (mouthUpperUp_L/R, mouthStretch_R, mouthShrugUpper;
        // between the face and the eye occlusion, lacrimal fluid and lashes), above the
        // weld tolerance (4.8e-7): the plain build keeps them apart. This copy has one
        // grid for the whole mesh (2.5e-5, coarser than the noise), rounds their deltas
        // to one value and welds them, and the left eye's rings reach the eye occlusion
        // and lacrimal meshes on the copy only (ring 25 of 30 where the plain build
        // reaches nothing). No weld of the copy can part them again. A delta tolerance
        // of 1e-3 of the diagonal on both welds the noise in the plain build too and
        // takes this to 4.4 steps (the rest: distinct vertices 1e-6 to 4e-5 apart at
        // the eye corners that the grid puts on one point), but changes the plain ICT
        // build: the falloff then reaches those meshes, whose UV islands overlap, the
        // per-material mask test's p99 goes from 1.4/255 to 6.6/255 and the
        // texture-selector round trip disagrees on 5.1 % of nodes.
        assert!(worst <= 0.01 * d, "ICT -cc: deltas differ by {worst} (step {step}, D = {d})");
    }
}

/// A fallback buffer in first place is never appended to: new bytes go to a buffer of
/// their own, which a `.gltf` output writes as a new file and a `.glb` as the BIN chunk.
#[test]
fn appends_skip_a_fallback_buffer_in_first_place() {
    let mut json = Value::Null;
    let glb = compressed_triangle(|j, b| {
        // Move the real bytes to a data URI in buffer 1 and the fallback to buffer 0.
        let fallback = j["buffers"][1].clone();
        let data =
            json!({"byteLength": b.len(), "uri": morphmix::gltf::uri::encode_data("application/octet-stream", b)});
        j["buffers"] = json!([fallback, data]);
        for view in j["bufferViews"].as_array_mut().unwrap() {
            let b = view["buffer"].as_u64().unwrap();
            view["buffer"] = json!(1 - b);
            if let Some(ext) = view.pointer_mut("/extensions/EXT_meshopt_compression") {
                ext["buffer"] = json!(1);
            }
        }
        json = j.clone();
    });
    let text = {
        let chunks = morphmix::gltf::glb::parse(&glb).unwrap();
        String::from_utf8(chunks.json.to_vec()).unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    let mut asset =
        Asset::from_bytes(text.as_bytes(), Some(&dir.path().join("in.gltf")), dir.path(), &LoadOptions::default())
            .unwrap();
    assert_eq!(accessor::read_vec3(&asset, 0, "/test").unwrap()[1], Vec3::new(1.0, 0.0, 0.0));
    let view = asset.append_buffer_view(&[1, 2, 3, 4], None, None);
    assert_eq!(asset.json()["bufferViews"][view]["buffer"], json!(2), "a new buffer, not the fallback");
    assert!(asset.buffers()[0].is_empty(), "nothing is written into the fallback buffer");
    assert_eq!(asset.json()["buffers"][0], json["buffers"][0]);
    for out in ["out.gltf", "out.glb"] {
        let files = morphmix::gltf::render_files(&asset, &dir.path().join(out)).unwrap();
        let path = dir.path().join(out);
        for (p, bytes) in &files {
            std::fs::write(p, bytes).unwrap();
        }
        let back = load(&path);
        let fallbacks: Vec<&Value> = back
            .array("buffers")
            .iter()
            .filter(|b| b.pointer("/extensions/EXT_meshopt_compression").is_some())
            .collect();
        assert_eq!(fallbacks, [&json["buffers"][0]], "{out}: the fallback buffer is as it was");
        assert_eq!(accessor::read_vec3(&back, 0, "/test").unwrap()[1], Vec3::new(1.0, 0.0, 0.0), "{out}");
        validator::assert_valid(&[&path]);
    }
}
