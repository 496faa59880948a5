//! Writing new morph targets and mask attributes into the document (docs/method.md §6,
//! §7).
//!
//! Only appends: accessors and bufferViews go at the end of their arrays, the new
//! target at the end of every primitive's `targets` (the spec requires one count for
//! all), its name at the end of `mesh.extras.targetNames` (and of each primitive's
//! `extras.targetNames` where the asset keeps names there), a 0 at the end of
//! `mesh.weights` and `node.weights`, and every animation sampler on those weights gets
//! a new output accessor with zeros for the new targets. Existing targets are never
//! dropped or reordered: VRM expressions and animations index them.

use std::collections::HashMap;

use glam::Vec3;
use serde_json::{json, Value};

use crate::compose::PrimitiveDeltas;
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gltf::gl::{ARRAY_BUFFER, FLOAT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};
use crate::gltf::{accessor, Asset};

/// When to store a target's attributes as sparse accessors.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SparseMode {
    /// Sparse where that is smaller than dense (default).
    #[default]
    Auto,
    /// Always sparse.
    Always,
    /// Always dense (for engines without sparse morphing).
    Never,
}

/// A new target for one mesh: its name and deltas on every primitive.
#[derive(Debug, Clone)]
pub struct NewTarget<'a> {
    /// Target name.
    pub name: String,
    /// Deltas per primitive, in primitive order.
    pub primitives: &'a [PrimitiveDeltas],
}

/// What [`append_targets`] did.
#[derive(Debug, Clone, Default)]
pub struct WriteSummary {
    /// Index of each new (or replaced) target, in the order given.
    pub target_indices: Vec<usize>,
    /// Animation samplers whose output was rewritten.
    pub samplers_rewritten: usize,
    /// Things worth telling the user.
    pub warnings: Vec<Warning>,
}

/// Options for [`append_targets`].
#[derive(Debug, Clone, Copy, Default)]
pub struct WriteOptions {
    /// Sparse or dense accessors.
    pub sparse: SparseMode,
    /// Replace a target of the same name instead of failing.
    pub replace: bool,
}

fn mesh_ptr(mesh: usize) -> String {
    format!("/meshes/{mesh}")
}

fn minmax(values: &[Vec3]) -> (Vec3, Vec3) {
    values
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), v| (lo.min(*v), hi.max(*v)))
}

fn f32_bytes(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

fn vec3_json(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// Appends one VEC3 float attribute accessor (dense or sparse) and returns its index.
/// Refuses a value that is not finite, which glTF's floats must be (the validator reports
/// each, and loaders morph to nothing or to infinity): `what` ("the POSITION deltas of
/// target \"scream\"") names them.
fn check_finite(values: &[Vec3], what: &str, place: &str) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::new(
            ErrorKind::Failed,
            format!("{what} are not finite numbers (vertex {i}: {:?}); nothing is written", values[i].to_array()),
        )
        .at(place)
        .hint("the recipe's weights or strengths are too large for 32-bit floats")),
    }
}

fn push_vec3(asset: &mut Asset, values: &[Vec3], with_bounds: bool, sparse: SparseMode) -> usize {
    let count = values.len();
    let changed: Vec<u32> = (0..count as u32).filter(|&i| values[i as usize] != Vec3::ZERO).collect();
    let index_size = if count <= 1 << 16 { 2 } else { 4 };
    // A target that moves nothing still needs one entry: an accessor without bufferView
    // and without sparse is rejected by some loaders (gltf-rs, Bevy).
    let entries = changed.len().max(1);
    let sparse_bytes = entries * (index_size + 12);
    let use_sparse = match sparse {
        SparseMode::Always => true,
        SparseMode::Never => false,
        SparseMode::Auto => sparse_bytes < count * 12,
    };
    let mut acc = serde_json::Map::new();
    acc.insert("componentType".into(), json!(FLOAT));
    acc.insert("count".into(), json!(count));
    acc.insert("type".into(), json!("VEC3"));
    if with_bounds {
        let (lo, hi) = if count == 0 { (Vec3::ZERO, Vec3::ZERO) } else { minmax(values) };
        acc.insert("min".into(), vec3_json(lo));
        acc.insert("max".into(), vec3_json(hi));
    }
    if use_sparse && count > 0 {
        let indices: Vec<u32> = if changed.is_empty() { vec![0] } else { changed };
        let index_bytes: Vec<u8> = if index_size == 2 {
            indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()
        } else {
            indices.iter().flat_map(|&i| i.to_le_bytes()).collect()
        };
        let value_bytes = f32_bytes(indices.iter().flat_map(|&i| values[i as usize].to_array()));
        let iv = asset.append_buffer_view(&index_bytes, None, None);
        let vv = asset.append_buffer_view(&value_bytes, None, None);
        acc.insert(
            "sparse".into(),
            json!({
                "count": indices.len(),
                "indices": {"bufferView": iv, "componentType": if index_size == 2 { UNSIGNED_SHORT } else { UNSIGNED_INT }},
                "values": {"bufferView": vv}
            }),
        );
    } else {
        let bytes = f32_bytes(values.iter().flat_map(|v| v.to_array()));
        let view = asset.append_buffer_view(&bytes, None, Some(ARRAY_BUFFER));
        acc.insert("bufferView".into(), json!(view));
    }
    asset.push("accessors", Value::Object(acc))
}

/// The mesh's current target count (from its first primitive).
fn target_count(asset: &Asset, mesh: usize) -> usize {
    asset
        .json()
        .pointer(&format!("{}/primitives/0/targets", mesh_ptr(mesh)))
        .and_then(Value::as_array)
        .map_or(0, Vec::len)
}

/// Current names, read as the mesh model reads them (a list of the wrong length names
/// the targets it reaches).
fn current_names(asset: &Asset, mesh: usize, n: usize) -> Vec<Option<String>> {
    crate::mesh::document_target_names(&asset.json()["meshes"][mesh], mesh, n).0
}

/// Appends (or, with `replace`, replaces by name) the targets of one mesh.
pub fn append_targets(
    asset: &mut Asset,
    mesh: usize,
    targets: &[NewTarget<'_>],
    options: WriteOptions,
) -> Result<WriteSummary> {
    let mp = mesh_ptr(mesh);
    let n_prims = asset.json().pointer(&format!("{mp}/primitives")).and_then(Value::as_array).map_or(0, Vec::len);
    let mut summary = WriteSummary::default();
    let mut names = current_names(asset, mesh, target_count(asset, mesh));
    // The first target of each name, as the list grows: a look-up per new target that
    // walked the list would cost the product of the two counts.
    let mut first_named: HashMap<String, usize> = HashMap::with_capacity(names.len() + targets.len());
    for (i, name) in names.iter().enumerate() {
        if let Some(name) = name {
            first_named.entry(name.clone()).or_insert(i);
        }
    }
    let mut added = 0usize;
    for target in targets {
        if target.primitives.len() != n_prims {
            return Err(Error::new(
                ErrorKind::Usage,
                format!(
                    "target {:?} has deltas for {} primitives, the mesh has {n_prims}",
                    target.name,
                    target.primitives.len()
                ),
            )
            .at(mp.clone()));
        }
        let existing = first_named.get(target.name.as_str()).copied();
        if existing.is_some() && !options.replace {
            return Err(Error::new(
                ErrorKind::Recipe,
                format!("mesh {mesh} already has a target named {:?}", target.name),
            )
            .at(format!("{mp}/extras/targetNames"))
            .hint("rename the recipe target, or pass --replace to overwrite the existing one"));
        }
        for (p, deltas) in target.primitives.iter().enumerate() {
            let place = format!("{mp}/primitives/{p}");
            let of = |attribute: &str| format!("the {attribute} deltas of target {:?}", target.name);
            check_finite(&deltas.position, &of("POSITION"), &place)?;
            check_finite(deltas.normal.as_deref().unwrap_or_default(), &of("NORMAL"), &place)?;
            check_finite(deltas.tangent.as_deref().unwrap_or_default(), &of("TANGENT"), &place)?;
        }
        let mut refs = Vec::with_capacity(n_prims);
        for deltas in target.primitives {
            let mut attrs = serde_json::Map::new();
            attrs.insert("POSITION".into(), json!(push_vec3(asset, &deltas.position, true, options.sparse)));
            if let Some(n) = &deltas.normal {
                attrs.insert("NORMAL".into(), json!(push_vec3(asset, n, false, options.sparse)));
            }
            if let Some(t) = &deltas.tangent {
                attrs.insert("TANGENT".into(), json!(push_vec3(asset, t, false, options.sparse)));
            }
            refs.push(Value::Object(attrs));
        }
        let prims = asset
            .json_mut()
            .pointer_mut(&format!("{mp}/primitives"))
            .and_then(Value::as_array_mut)
            .ok_or_else(|| Error::invalid(&mp, "mesh without primitives"))?;
        let index = match existing {
            Some(i) => {
                for (prim, r) in prims.iter_mut().zip(refs) {
                    prim["targets"][i] = r;
                }
                i
            }
            None => {
                for (prim, r) in prims.iter_mut().zip(refs) {
                    match prim.get_mut("targets").and_then(Value::as_array_mut) {
                        Some(t) => t.push(r),
                        None => prim["targets"] = json!([r]),
                    }
                }
                names.push(Some(target.name.clone()));
                first_named.insert(target.name.clone(), names.len() - 1);
                added += 1;
                names.len() - 1
            }
        };
        summary.target_indices.push(index);
    }
    if added > 0 {
        write_names(asset, mesh, &names, names.len() - added, &mut summary.warnings);
        extend_weights(asset, mesh, added);
        summary.samplers_rewritten = extend_animations(asset, mesh, names.len() - added, added)?;
    }
    Ok(summary)
}

/// Writes the full name list to the mesh's extras, and to every primitive's extras
/// that held the `n_old` names before.
fn write_names(asset: &mut Asset, mesh: usize, names: &[Option<String>], n_old: usize, warnings: &mut Vec<Warning>) {
    let filled: Vec<Value> =
        names.iter().enumerate().map(|(i, n)| json!(n.clone().unwrap_or_else(|| format!("target_{i}")))).collect();
    let m = &mut asset.json_mut()["meshes"][mesh];
    let old_len = |v: Option<&Value>| v.and_then(Value::as_array).map(Vec::len);
    // Primitive extras: update those that hold a full list, as UniVRM and Blender's VRM
    // add-on write them.
    if let Some(prims) = m.get_mut("primitives").and_then(Value::as_array_mut) {
        for prim in prims {
            if old_len(prim.pointer("/extras/targetNames")) == Some(n_old) {
                prim["extras"]["targetNames"] = Value::Array(filled.clone());
            }
        }
    }
    match m.get_mut("extras") {
        None => m["extras"] = json!({ "targetNames": filled }),
        Some(Value::Object(extras)) => {
            extras.insert("targetNames".into(), Value::Array(filled));
        }
        Some(_) => warnings.push(Warning::new(
            format!("/meshes/{mesh}/extras"),
            "extras is not an object, so target names were not written there",
        )),
    }
}

fn extend_weights(asset: &mut Asset, mesh: usize, added: usize) {
    let json = asset.json_mut();
    if let Some(w) = json["meshes"][mesh].get_mut("weights").and_then(Value::as_array_mut) {
        w.extend(std::iter::repeat_n(json!(0.0), added));
    }
    if let Some(nodes) = json.get_mut("nodes").and_then(Value::as_array_mut) {
        for node in nodes.iter_mut().filter(|n| n.get("mesh").and_then(Value::as_u64) == Some(mesh as u64)) {
            if let Some(w) = node.get_mut("weights").and_then(Value::as_array_mut) {
                w.extend(std::iter::repeat_n(json!(0.0), added));
            }
        }
    }
}

/// True when an animation channel drives the weights of `mesh`.
fn channel_drives(json: &Value, channel: &Value, mesh: usize) -> bool {
    let node_mesh = |n: u64| json.pointer(&format!("/nodes/{n}/mesh")).and_then(Value::as_u64);
    let target = &channel["target"];
    if target.get("path").and_then(Value::as_str) == Some("weights") {
        return target.get("node").and_then(Value::as_u64).and_then(node_mesh) == Some(mesh as u64);
    }
    let Some(pointer) = target.pointer("/extensions/KHR_animation_pointer/pointer").and_then(Value::as_str) else {
        return false;
    };
    let parts: Vec<&str> = pointer.trim_start_matches('/').split('/').collect();
    match parts.as_slice() {
        ["meshes", m, "weights"] => m.parse::<usize>().ok() == Some(mesh),
        ["nodes", n, "weights"] => n.parse::<u64>().ok().and_then(node_mesh) == Some(mesh as u64),
        _ => false,
    }
}

/// Gives every sampler that animates the mesh's weights a new output with zeros for
/// the added targets. Returns how many samplers were rewritten.
fn extend_animations(asset: &mut Asset, mesh: usize, n_old: usize, added: usize) -> Result<usize> {
    let mut jobs = Vec::new();
    for (a, anim) in asset.array("animations").iter().enumerate() {
        let channels = anim.get("channels").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
        let mut samplers: Vec<usize> = channels
            .iter()
            .filter(|c| channel_drives(asset.json(), c, mesh))
            .filter_map(|c| c.get("sampler").and_then(Value::as_u64))
            .map(|s| s as usize)
            .collect();
        samplers.sort_unstable();
        samplers.dedup();
        for s in samplers {
            let shared = channels.iter().any(|c| {
                c.get("sampler").and_then(Value::as_u64) == Some(s as u64) && !channel_drives(asset.json(), c, mesh)
            });
            if shared {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!("sampler {s} drives mesh {mesh}'s weights and something else too"),
                )
                .at(format!("/animations/{a}/samplers/{s}"))
                .hint("give each animated mesh its own sampler"));
            }
            jobs.push((a, s));
        }
    }
    for &(a, s) in &jobs {
        let sp = format!("/animations/{a}/samplers/{s}");
        let sampler = asset
            .json()
            .pointer(&sp)
            .ok_or_else(|| Error::invalid(&sp, "channel refers to a missing sampler"))?
            .clone();
        let output = sampler
            .get("output")
            .and_then(Value::as_u64)
            .ok_or_else(|| Error::invalid(&sp, "sampler without output"))? as usize;
        let input =
            sampler.get("input").and_then(Value::as_u64).ok_or_else(|| Error::invalid(&sp, "sampler without input"))?
                as usize;
        let keys = accessor::info(asset, input, &sp)?.count;
        let per_key = match sampler.get("interpolation").and_then(Value::as_str) {
            Some("CUBICSPLINE") => 3,
            _ => 1,
        };
        let (_, values) = accessor::read_f32(asset, output, &sp)?;
        let groups = keys * per_key;
        if n_old == 0 || values.len() != groups * n_old {
            return Err(Error::invalid(
                format!("{sp}/output"),
                format!("{} weight values for {keys} keys × {n_old} targets", values.len()),
            ));
        }
        let mut out = Vec::with_capacity(groups * (n_old + added));
        for g in values.chunks_exact(n_old) {
            out.extend_from_slice(g);
            out.extend(std::iter::repeat_n(0.0f32, added));
        }
        let view = asset.append_buffer_view(&f32_bytes(out.iter().copied()), None, None);
        let acc = asset.push(
            "accessors",
            json!({"bufferView": view, "componentType": FLOAT, "count": out.len(), "type": "SCALAR"}),
        );
        if let Some(v) = asset.json_mut().pointer_mut(&format!("{sp}/output")) {
            *v = json!(acc);
        }
    }
    Ok(jobs.len())
}

/// Storage of a mask attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskFormat {
    /// 32-bit float.
    Float,
    /// Normalized unsigned byte.
    U8,
    /// Normalized unsigned short.
    U16,
}

fn encode_unit(values: &[f32], format: MaskFormat) -> (Vec<u8>, u32, bool) {
    match format {
        MaskFormat::Float => (f32_bytes(values.iter().copied()), FLOAT, false),
        MaskFormat::U8 => {
            (values.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect(), UNSIGNED_BYTE, true)
        }
        MaskFormat::U16 => (
            values.iter().flat_map(|v| ((v.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes()).collect(),
            UNSIGNED_SHORT,
            true,
        ),
    }
}

/// Appends a scalar mask attribute `name` (e.g. `_MASK_scream_mouth`) to every primitive
/// of `mesh`, one value per vertex.
pub fn append_mask_attribute(
    asset: &mut Asset,
    mesh: usize,
    name: &str,
    per_primitive: &[Vec<f32>],
    format: MaskFormat,
) -> Result<()> {
    for (p, values) in per_primitive.iter().enumerate() {
        let (bytes, ct, normalized) = encode_unit(values, format);
        // A vertex attribute's stride must be a multiple of 4 (glTF 2.0 §3.6.2.4), so
        // byte and short scalars are padded out to 4 bytes each.
        let size = bytes.len() / values.len().max(1);
        let (bytes, stride) = if size < 4 {
            (
                bytes
                    .chunks(size.max(1))
                    .flat_map(|c| c.iter().copied().chain(std::iter::repeat_n(0, 4 - c.len())))
                    .collect(),
                Some(4),
            )
        } else {
            (bytes, None)
        };
        let view = asset.append_buffer_view(&bytes, stride, Some(ARRAY_BUFFER));
        let mut acc = json!({"bufferView": view, "componentType": ct, "count": values.len(), "type": "SCALAR"});
        if normalized {
            acc["normalized"] = json!(true);
        }
        let index = asset.push("accessors", acc);
        let attrs = asset
            .json_mut()
            .pointer_mut(&format!("/meshes/{mesh}/primitives/{p}/attributes"))
            .and_then(Value::as_object_mut)
            .ok_or_else(|| Error::invalid(format!("/meshes/{mesh}/primitives/{p}"), "primitive without attributes"))?;
        attrs.insert(name.to_owned(), json!(index));
    }
    Ok(())
}

/// Packs up to four masks into the first `COLOR_n` free on every primitive of `mesh`
/// (RGBA; unused channels 0). Returns the attribute name used.
pub fn append_color_masks(
    asset: &mut Asset,
    mesh: usize,
    masks: &[Vec<Vec<f32>>],
    format: MaskFormat,
) -> Result<String> {
    if masks.is_empty() || masks.len() > 4 {
        return Err(Error::new(ErrorKind::Usage, format!("a COLOR attribute holds 1 to 4 masks, not {}", masks.len())));
    }
    let prims = asset
        .json()
        .pointer(&format!("/meshes/{mesh}/primitives"))
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let n = (0..).find(|n| prims.iter().all(|p| p["attributes"].get(format!("COLOR_{n}")).is_none())).unwrap_or(0);
    let name = format!("COLOR_{n}");
    for p in 0..prims.len() {
        let count = masks[0].get(p).map_or(0, Vec::len);
        let rgba: Vec<f32> = (0..count)
            .flat_map(|v| (0..4).map(move |c| (c, v)))
            .map(|(c, v)| masks.get(c).and_then(|m| m.get(p)).and_then(|m| m.get(v)).copied().unwrap_or(0.0))
            .collect();
        let (bytes, ct, normalized) = encode_unit(&rgba, format);
        let view = asset.append_buffer_view(&bytes, None, Some(ARRAY_BUFFER));
        let mut acc = json!({"bufferView": view, "componentType": ct, "count": count, "type": "VEC4"});
        if normalized {
            acc["normalized"] = json!(true);
        }
        let index = asset.push("accessors", acc);
        if let Some(attrs) = asset
            .json_mut()
            .pointer_mut(&format!("/meshes/{mesh}/primitives/{p}/attributes"))
            .and_then(Value::as_object_mut)
        {
            attrs.insert(name.clone(), json!(index));
        }
    }
    Ok(name)
}

/// Embeds a PNG mask texture: a bufferView with the bytes, an image named `image_name`,
/// a texture, and one `mesh.extras.morphmixMasks["<target>/<region>"] = {texture,
/// channel}` entry per key (channel = the key's position). Returns the texture index.
pub fn embed_mask_texture(
    asset: &mut Asset,
    mesh: usize,
    png: &[u8],
    image_name: &str,
    keys: &[String],
) -> Result<usize> {
    embed(asset, mesh, png, image_name, keys, None)
}

/// Like [`embed_mask_texture`] for the texture of one material (`per: material`): each
/// key's entry is a list, `mesh.extras.morphmixMasks["<target>/<region>"] = [{material,
/// texture, channel}, …]`, one item per material, so an engine picks the texture of the
/// material it draws. `material` is `None` for primitives without one.
pub fn embed_material_mask_texture(
    asset: &mut Asset,
    mesh: usize,
    png: &[u8],
    image_name: &str,
    keys: &[String],
    material: Option<usize>,
) -> Result<usize> {
    embed(asset, mesh, png, image_name, keys, Some(material))
}

fn embed(
    asset: &mut Asset,
    mesh: usize,
    png: &[u8],
    image_name: &str,
    keys: &[String],
    material: Option<Option<usize>>,
) -> Result<usize> {
    let view = asset.append_buffer_view(png, None, None);
    let image = asset.push("images", json!({"name": image_name, "bufferView": view, "mimeType": "image/png"}));
    let texture = asset.push("textures", json!({"source": image}));
    let mesh_json = asset
        .json_mut()
        .pointer_mut(&mesh_ptr(mesh))
        .and_then(Value::as_object_mut)
        .ok_or_else(|| Error::invalid(mesh_ptr(mesh), "the mesh does not exist"))?;
    let extras = mesh_json.entry("extras").or_insert_with(|| json!({}));
    if !extras.is_object() {
        *extras = json!({});
    }
    let masks = extras
        .as_object_mut()
        .map(|e| e.entry("morphmixMasks").or_insert_with(|| json!({})))
        .and_then(Value::as_object_mut);
    if let Some(masks) = masks {
        for (channel, key) in keys.iter().enumerate() {
            match material {
                None => {
                    masks.insert(key.clone(), json!({"texture": texture, "channel": channel}));
                }
                Some(m) => {
                    let entry = masks.entry(key.clone()).or_insert_with(|| json!([]));
                    if !entry.is_array() {
                        *entry = json!([]);
                    }
                    if let Some(list) = entry.as_array_mut() {
                        list.push(json!({"material": m, "texture": texture, "channel": channel}));
                    }
                }
            }
        }
    }
    Ok(texture)
}
