//! Small glTF files built in code for tests: one triangle with a morph target, and
//! ways to break it.

#![allow(dead_code)]

use base64::Engine as _;
use serde_json::{json, Value};

/// Little-endian bytes of f32 values.
pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A triangle (3 vertices, u16 indices) with one POSITION target named "up", plus an
/// unknown root property, extras, an unknown extension on an animation and a
/// `KHR_animation_pointer` channel. Returns (JSON, BIN bytes); buffer 0 has no URI.
pub fn triangle(positions: [[f32; 3]; 3]) -> (Value, Vec<u8>) {
    let mut bin = f32_bytes(&positions.concat()); // 0..36 positions
    bin.extend(f32_bytes(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])); // 36..72 target
    bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]); // 72..80 indices (+2 pad)
    bin.extend(f32_bytes(&[0.0, 1.0])); // 80..88 times
    bin.extend(f32_bytes(&[0.0, 1.0])); // 88..96 weights
    let min = |k: usize| positions.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min);
    let max = |k: usize| positions.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max);
    let json = json!({
        "asset": {"version": "2.0", "generator": "morphmix tests"},
        "extensionsUsed": ["KHR_animation_pointer", "EXT_unknown_thing"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "extras": {"keep": [1, 2.5, "x"]}}],
        "meshes": [{
            "name": "Tri",
            "extras": {"targetNames": ["up"]},
            "weights": [0.0],
            "primitives": [{"attributes": {"POSITION": 0}, "indices": 2, "targets": [{"POSITION": 1}]}]
        }],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [min(0), min(1), min(2)], "max": [max(0), max(1), max(2)]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 1.0]},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 4, "componentType": 5126, "count": 2, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36, "target": 34962},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36, "target": 34962},
            {"buffer": 0, "byteOffset": 72, "byteLength": 6, "target": 34963},
            {"buffer": 0, "byteOffset": 80, "byteLength": 8},
            {"buffer": 0, "byteOffset": 88, "byteLength": 8}
        ],
        "buffers": [{"byteLength": bin.len()}],
        "animations": [{
            "name": "pointer",
            "extensions": {"EXT_unknown_thing": {"answer": 42}},
            "samplers": [{"input": 3, "output": 4, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/meshes/0/weights"}}}}]
        }],
        "futureRootProperty": {"nested": [true, null, 1e-7]}
    });
    (json, bin)
}

/// The triangle as GLB bytes.
pub fn triangle_glb() -> Vec<u8> {
    let (json, bin) = triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).expect("small GLB")
}

/// The triangle as `.gltf` JSON with its buffer as a data URI.
pub fn triangle_gltf(json: &Value, bin: &[u8]) -> String {
    let mut json = json.clone();
    json["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bin)
    ));
    json.to_string()
}

/// Appends `bytes` to a fixture's BIN (4-aligned) as a new bufferView, growing buffer 0;
/// returns the view's index.
pub fn append_view(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8]) -> usize {
    bin.resize(bin.len().next_multiple_of(4), 0);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    let views = json["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
    let index = views.len() - 1;
    json["buffers"][0]["byteLength"] = json!(bin.len());
    index
}

/// One grid mesh of a fixture character: `n × n` vertices spanning `min`–`max` in x and
/// y at depth `z`, and per target a delta for each vertex position.
pub struct GridMesh<'a> {
    /// The mesh's name.
    pub name: &'a str,
    /// Corner with the smallest x and y.
    pub min: [f32; 2],
    /// Corner with the largest x and y.
    pub max: [f32; 2],
    /// The z of every vertex.
    pub z: f32,
    /// Vertices per side.
    pub n: usize,
}

/// A target's POSITION delta as a function of the neutral position.
pub type Delta = dyn Fn([f32; 3]) -> [f32; 3];

/// Appends a grid mesh with the targets `targets` (name, delta of a position) to a
/// fixture document; returns the mesh index. Each mesh gets its own node in scene 0.
pub fn add_grid_mesh(json: &mut Value, bin: &mut Vec<u8>, grid: &GridMesh<'_>, targets: &[(&str, &Delta)]) -> usize {
    let n = grid.n;
    let mut positions = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let t = |k: usize, a: usize| grid.min[k] + (grid.max[k] - grid.min[k]) * a as f32 / (n - 1) as f32;
            positions.push([t(0, i), t(1, j), grid.z]);
        }
    }
    let mut indices: Vec<u16> = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u16;
            let (b, c, d) = (a + 1, a + n as u16, a + n as u16 + 1);
            indices.extend([a, b, d, a, d, c]);
        }
    }
    let accessor = |json: &mut Value, bin: &mut Vec<u8>, points: &[[f32; 3]]| -> usize {
        let view = append_view(json, bin, &f32_bytes(&points.concat()));
        let (lo, hi) = point_bounds(points);
        let accessors = json["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": view, "componentType": 5126, "count": points.len(), "type": "VEC3", "min": lo, "max": hi}));
        accessors.len() - 1
    };
    let position = accessor(json, bin, &positions);
    let target_accessors: Vec<Value> = targets
        .iter()
        .map(|(_, delta)| {
            let deltas: Vec<[f32; 3]> = positions.iter().map(|p| delta(*p)).collect();
            json!({"POSITION": accessor(json, bin, &deltas)})
        })
        .collect();
    let index_bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let view = append_view(json, bin, &index_bytes);
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"bufferView": view, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}));
    let index_accessor = accessors.len() - 1;
    let meshes = json["meshes"].as_array_mut().unwrap();
    meshes.push(json!({
        "name": grid.name,
        "extras": {"targetNames": targets.iter().map(|(name, _)| *name).collect::<Vec<_>>()},
        "weights": vec![0.0; targets.len()],
        "primitives": [{"attributes": {"POSITION": position}, "indices": index_accessor, "targets": target_accessors}]
    }));
    let mesh = meshes.len() - 1;
    let nodes = json["nodes"].as_array_mut().unwrap();
    nodes.push(json!({"name": grid.name, "mesh": mesh}));
    let node = nodes.len() - 1;
    json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(node));
    mesh
}

/// An empty fixture document (one scene, no nodes or meshes) and its BIN.
pub fn empty_document() -> (Value, Vec<u8>) {
    let json = json!({
        "asset": {"version": "2.0", "generator": "morphmix tests"},
        "scene": 0,
        "scenes": [{"nodes": []}],
        "nodes": [],
        "meshes": [],
        "accessors": [],
        "bufferViews": [],
        "buffers": [{"byteLength": 0}]
    });
    (json, Vec::new())
}

/// A character split over three meshes that carry the same target names, the way Ready
/// Player Me exports one: `EyeLeft` (mesh 0, above the mouth; its targets move nothing),
/// `Head` (mesh 1) and `Teeth` (mesh 2, just behind the mouth). `jawOpen` lowers the
/// head's and the teeth's lower part; `mouthSmileLeft` pulls the head's left mouth corner.
pub fn character_glb() -> Vec<u8> {
    let (mut json, mut bin) = empty_document();
    let zero = |_: [f32; 3]| [0.0, 0.0, 0.0];
    let eye = GridMesh { name: "EyeLeft", min: [0.02, 0.03], max: [0.05, 0.06], z: 0.095, n: 4 };
    add_grid_mesh(&mut json, &mut bin, &eye, &[("jawOpen", &zero), ("mouthSmileLeft", &zero)]);
    let head = GridMesh { name: "Head", min: [-0.1, -0.1], max: [0.1, 0.1], z: 0.1, n: 11 };
    let jaw = |p: [f32; 3]| if p[1] < -0.03 { [0.0, -0.02, 0.0] } else { [0.0, 0.0, 0.0] };
    let smile = |p: [f32; 3]| if p[0] > 0.01 && p[1] < 0.0 && p[1] > -0.07 { [0.005, 0.005, 0.0] } else { [0.0; 3] };
    add_grid_mesh(&mut json, &mut bin, &head, &[("jawOpen", &jaw), ("mouthSmileLeft", &smile)]);
    let teeth = GridMesh { name: "Teeth", min: [-0.03, -0.07], max: [0.03, -0.04], z: 0.09, n: 4 };
    let lower = |p: [f32; 3]| if p[1] < -0.05 { [0.0, -0.02, 0.0] } else { [0.0, 0.0, 0.0] };
    add_grid_mesh(&mut json, &mut bin, &teeth, &[("jawOpen", &lower), ("mouthSmileLeft", &zero)]);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).expect("small GLB")
}

/// A skinned grid: the node that shows it has a scale of 0.5, which glTF ignores for a
/// skinned mesh; its one joint stands at y = 1 with an identity inverse bind matrix, so
/// in the rest pose every vertex sits 1 above its mesh-space position. One target,
/// `jawOpen`, lowers the vertices below y = 0.
pub fn skinned_glb() -> Vec<u8> {
    let (mut json, mut bin) = empty_document();
    let grid = GridMesh { name: "Body", min: [-0.1, -0.1], max: [0.1, 0.1], z: 0.0, n: 5 };
    let jaw = |p: [f32; 3]| if p[1] < 0.0 { [0.0, -0.01, 0.0] } else { [0.0, 0.0, 0.0] };
    let mesh = add_grid_mesh(&mut json, &mut bin, &grid, &[("jawOpen", &jaw)]);
    skin_to_one_joint(&mut json, &mut bin, mesh, grid.n * grid.n, "Hips", [0.0, 1.0, 0.0]);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).expect("small GLB")
}

/// Skins mesh `mesh` (its `n_vertices` vertices in one primitive) to one new joint node at `translation` with
/// an identity inverse bind matrix, and gives the showing node a scale of 0.5, which glTF
/// ignores for a skinned mesh: in the rest pose every vertex sits `translation` from its
/// mesh-space position.
fn skin_to_one_joint(
    json: &mut Value,
    bin: &mut Vec<u8>,
    mesh: usize,
    n_vertices: usize,
    joint: &str,
    translation: [f32; 3],
) {
    let joints = append_view(json, bin, &vec![0u8; 4 * n_vertices]);
    let weights = append_view(json, bin, &f32_bytes(&[1.0, 0.0, 0.0, 0.0].repeat(n_vertices)));
    let identity = f32_bytes(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let inverse_bind = append_view(json, bin, &identity);
    let accessors = json["accessors"].as_array_mut().unwrap();
    let first = accessors.len();
    accessors.push(json!({"bufferView": joints, "componentType": 5121, "count": n_vertices, "type": "VEC4"}));
    accessors.push(json!({"bufferView": weights, "componentType": 5126, "count": n_vertices, "type": "VEC4"}));
    accessors.push(json!({"bufferView": inverse_bind, "componentType": 5126, "count": 1, "type": "MAT4"}));
    let attributes = &mut json["meshes"][mesh]["primitives"][0]["attributes"];
    attributes["JOINTS_0"] = json!(first);
    attributes["WEIGHTS_0"] = json!(first + 1);
    let skins = json.as_object_mut().unwrap().entry("skins").or_insert_with(|| json!([]));
    let skin = skins.as_array().unwrap().len();
    let joint_node = json["nodes"].as_array().unwrap().len();
    json["skins"].as_array_mut().unwrap().push(json!({"joints": [joint_node], "inverseBindMatrices": first + 2}));
    let node = showing_node(json, mesh);
    json["nodes"][node]["skin"] = json!(skin);
    json["nodes"][node]["scale"] = json!([0.5, 0.5, 0.5]);
    json["nodes"].as_array_mut().unwrap().push(json!({"name": joint, "translation": translation}));
    json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(joint_node));
}

/// The node [`add_grid_mesh`] added for `mesh`.
fn showing_node(json: &Value, mesh: usize) -> usize {
    json["nodes"].as_array().unwrap().iter().position(|n| n["mesh"] == json!(mesh)).expect("a node shows the mesh")
}

/// A character of two meshes authored around their own origins and assembled only by
/// the scene, as exporters leave them: `Head` (mesh 0, a grid at z = 0) is skinned to a
/// joint at (0, 1.5, 0.1), so it stands at y 1.4–1.6 (its node's scale of 0.5 does not
/// apply); `Teeth` (mesh 1, a 0.06 × 0.03 grid about its origin) is placed by its node's
/// translation at (0, 1.445, 0.105): in the head's mouth, 0.045–0.07 below its centre,
/// just in front of its plane so that a front view sees them. Both carry `jawOpen`
/// (lowering the head below its centre − 0.03 and the teeth's lower half) and
/// `mouthSmileLeft`.
pub fn placed_character_glb() -> Vec<u8> {
    character_placed(true)
}

/// [`placed_character_glb`] with its head placed by its node at the joint's place
/// instead of skinned there: the same scene, unskinned.
pub fn placed_character_unskinned_glb() -> Vec<u8> {
    character_placed(false)
}

fn character_placed(skinned: bool) -> Vec<u8> {
    let (mut json, mut bin) = empty_document();
    let head = GridMesh { name: "Head", min: [-0.1, -0.1], max: [0.1, 0.1], z: 0.0, n: 11 };
    let jaw = |p: [f32; 3]| if p[1] < -0.03 { [0.0, -0.02, 0.0] } else { [0.0, 0.0, 0.0] };
    let smile = |p: [f32; 3]| if p[0] > 0.01 && p[1] < 0.0 && p[1] > -0.07 { [0.005, 0.005, 0.0] } else { [0.0; 3] };
    let mesh = add_grid_mesh(&mut json, &mut bin, &head, &[("jawOpen", &jaw), ("mouthSmileLeft", &smile)]);
    if skinned {
        skin_to_one_joint(&mut json, &mut bin, mesh, head.n * head.n, "HeadBone", [0.0, 1.5, 0.1]);
    } else {
        let node = showing_node(&json, mesh);
        json["nodes"][node]["translation"] = json!([0.0, 1.5, 0.1]);
    }
    let teeth = GridMesh { name: "Teeth", min: [-0.03, -0.015], max: [0.03, 0.015], z: 0.0, n: 4 };
    let lower = |p: [f32; 3]| if p[1] < 0.0 { [0.0, -0.02, 0.0] } else { [0.0, 0.0, 0.0] };
    let zero = |_: [f32; 3]| [0.0, 0.0, 0.0];
    let mesh = add_grid_mesh(&mut json, &mut bin, &teeth, &[("jawOpen", &lower), ("mouthSmileLeft", &zero)]);
    let node = showing_node(&json, mesh);
    json["nodes"][node]["translation"] = json!([0.0, 1.445, 0.105]);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).expect("small GLB")
}

/// The componentwise minimum and maximum of `points` (an accessor's `min` and `max`).
pub fn point_bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}
