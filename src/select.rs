//! Selectors: from a recipe region to the set S of selected nodes (docs/recipe.md).
//!
//! Spatial selectors read neutral positions in mesh space (or, with `space: scene`,
//! placed as the default scene shows them: by the world matrix of the first node that
//! shows the mesh, or for a skinned mesh by its joints in the rest pose — `scene.rs`)
//! and are inclusive: sphere ‖p − c‖ ≤ r, box min ≤ p ≤ max, half-space
//! (p − point)·n ≥ 0, so vertices on a symmetry plane belong to both halves. Per-vertex
//! selectors (`vertices`, `attribute`, `texture`, `joint`, `material`) select a node when
//! any of its vertices qualifies. `preset` and `space: face` read the mesh's
//! [`Face`], which the caller measures. Pure: textures arrive decoded in [`Textures`].

mod scene;

use std::collections::HashMap;

pub use scene::{scene_positions, Placement};

use glam::{Mat4, Vec3};
use serde_json::Value;

use crate::error::{Error, ErrorKind, Result};
use crate::face::Face;
use crate::gltf::{accessor, Asset};
use crate::mesh::{diameter, Expression, MeshModel};
use crate::recipe::{self, MovingBound, NameOrIndex, Selector, Space};

/// A decoded mask texture: `width × height` texels of up to 4 channels in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct MaskImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Channels per texel (1–4).
    pub channels: u8,
    /// Row-major texels, top row first, `channels` values each.
    pub data: Vec<f32>,
}

impl MaskImage {
    fn texel(&self, x: i64, y: i64, channel: usize) -> f32 {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        let c = channel.min(self.channels as usize - 1);
        self.data[(y * self.width as usize + x) * self.channels as usize + c]
    }

    /// Bilinear sample at glTF UV (u right, v down from the top-left corner), with texel
    /// centres at ((x + 0.5)/W, (y + 0.5)/H) and repeat wrapping — the convention the
    /// mask bake writes, so a baked mask selects what it was baked from.
    pub fn sample(&self, u: f32, v: f32, channel: usize) -> f32 {
        if self.width == 0 || self.height == 0 || self.channels == 0 {
            return 0.0;
        }
        let x = u * self.width as f32 - 0.5;
        let y = v * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0, channel) * (1.0 - fx) + self.texel(x0 + 1, y0, channel) * fx;
        let bottom = self.texel(x0, y0 + 1, channel) * (1.0 - fx) + self.texel(x0 + 1, y0 + 1, channel) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Textures of `texture` selectors, by the path written in the recipe.
pub type Textures = HashMap<String, MaskImage>;

/// Everything a selector may need to look at.
pub struct SelectContext<'a> {
    /// The asset (attributes, skins, materials, node transforms).
    pub asset: &'a Asset,
    /// The mesh model.
    pub model: &'a MeshModel,
    /// The recipe (for `region:` references).
    pub recipe: &'a recipe::Recipe,
    /// Decoded textures.
    pub textures: &'a Textures,
    /// Resolves a recipe expression to target indices of this mesh.
    pub resolve: &'a dyn Fn(&recipe::Expression) -> Result<Expression>,
    /// The mesh's face, for `preset` and `space: face` (`None` when the recipe uses
    /// neither).
    pub face: Option<&'a Face>,
}

fn face_of<'a>(ctx: &SelectContext<'a>) -> Result<&'a Face> {
    ctx.face.ok_or_else(|| {
        Error::new(ErrorKind::Recipe, "presets and `space: face` need the face frame, which was not measured")
    })
}

/// Evaluates a selector to one flag per node.
pub fn select(ctx: &SelectContext<'_>, selector: &Selector) -> Result<Vec<bool>> {
    let mut cache = Cache::default();
    eval(ctx, selector, &mut cache, 0)
}

#[derive(Default)]
struct Cache {
    scene: Option<Vec<Vec3>>,
    face: Option<Vec<Vec3>>,
}

fn positions<'c>(ctx: &SelectContext<'c>, cache: &'c mut Cache, space: Space) -> Result<&'c [Vec3]> {
    Ok(match space {
        Space::Mesh => ctx.model.neutral_node_positions(),
        Space::Scene => {
            if cache.scene.is_none() {
                cache.scene = Some(scene_positions(ctx.asset, ctx.model, ctx.model.neutral_node_positions())?);
            }
            cache.scene.as_deref().unwrap_or_default()
        }
        Space::Face => {
            if cache.face.is_none() {
                cache.face = Some(face_of(ctx)?.face_positions());
            }
            cache.face.as_deref().unwrap_or_default()
        }
    })
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

const MAX_DEPTH: usize = 64;

fn eval(ctx: &SelectContext<'_>, selector: &Selector, cache: &mut Cache, depth: usize) -> Result<Vec<bool>> {
    if depth > MAX_DEPTH {
        return Err(Error::new(ErrorKind::Recipe, "selectors nest more than 64 deep (a cycle of region references?)"));
    }
    let n = ctx.model.n_nodes();
    let model = ctx.model;
    Ok(match selector {
        Selector::Sphere(s) => {
            let (c, r) = (v3(s.center.value), s.radius.value as f32);
            positions(ctx, cache, s.space)?.iter().map(|p| p.distance(c) <= r).collect()
        }
        Selector::Box(b) => {
            let (lo, hi) = (v3(b.min.value), v3(b.max.value));
            positions(ctx, cache, b.space)?.iter().map(|p| p.cmpge(lo).all() && p.cmple(hi).all()).collect()
        }
        Selector::HalfSpace(h) => {
            let (q, nrm) = (v3(h.point.value), v3(h.normal.value));
            positions(ctx, cache, h.space)?.iter().map(|p| (*p - q).dot(nrm) >= 0.0).collect()
        }
        Selector::Vertices(v) => {
            let mut out = vec![false; n];
            for set in &v.value.0 {
                let nodes = model.node_of_vertex().get(set.primitive).ok_or_else(|| {
                    Error::new(
                        ErrorKind::Recipe,
                        format!(
                            "vertices: primitive {} does not exist (the mesh has {})",
                            set.primitive,
                            model.primitives().len()
                        ),
                    )
                })?;
                for &i in &set.indices {
                    let node = nodes.get(i as usize).ok_or_else(|| {
                        Error::new(
                            ErrorKind::Recipe,
                            format!(
                                "vertices: index {i} is past primitive {}'s {} vertices",
                                set.primitive,
                                nodes.len()
                            ),
                        )
                    })?;
                    out[*node as usize] = true;
                }
            }
            out
        }
        Selector::Material(m) => {
            let materials = ctx.asset.array("materials");
            let wanted: Option<usize> = match &m.value {
                NameOrIndex::Index(i) => Some(*i),
                NameOrIndex::Name(name) => {
                    materials.iter().position(|mat| mat.get("name").and_then(Value::as_str) == Some(name))
                }
            };
            let Some(wanted) = wanted else {
                let names: Vec<&str> = materials.iter().filter_map(|m| m.get("name").and_then(Value::as_str)).collect();
                return Err(Error::new(
                    ErrorKind::Recipe,
                    format!("material {} does not exist; materials: {}", m.value, names.join(", ")),
                ));
            };
            per_vertex(model, |p, _| model.primitives()[p].material == Some(wanted))
        }
        Selector::Attribute(a) => {
            let name = a.name.value.as_str();
            let channel = a.channel.value as usize;
            let threshold = a.threshold.value as f32;
            let values = attribute_values(ctx.asset, model, name)?;
            per_vertex(model, |p, v| {
                values[p].as_ref().is_some_and(|(width, data)| {
                    data.get(v * width + channel.min(width - 1)).is_some_and(|&x| x >= threshold)
                })
            })
        }
        Selector::Texture(t) => {
            let image = ctx
                .textures
                .get(&t.path.value)
                .ok_or_else(|| Error::new(ErrorKind::Recipe, format!("texture {} was not loaded", t.path.value)))?;
            let uvs = attribute_values(ctx.asset, model, &format!("TEXCOORD_{}", t.uv))?;
            let channel = t.channel.value as usize;
            let threshold = t.threshold.value as f32;
            per_vertex(model, |p, v| {
                uvs[p].as_ref().is_some_and(|(w, d)| image.sample(d[v * w], d[v * w + 1], channel) >= threshold)
            })
        }
        Selector::Joint(j) => joint_selection(ctx, &j.name.value, j.min_weight.value as f32)?,
        Selector::Moving(m) => {
            let expression = (ctx.resolve)(&m.target.value)?;
            let moved = model.shared_expression_positions(&expression);
            let bound = match m.bound() {
                Some(MovingBound::Absolute(b)) => b as f32,
                Some(MovingBound::RelativeToDiameter(f)) => f as f32 * ctx.model.neutral_diameter(),
                None => {
                    return Err(Error::new(ErrorKind::Recipe, "moving: give exactly one of `min` and `min_relative`"))
                }
            };
            let neutral = positions(ctx, cache, Space::Mesh)?;
            moved.iter().zip(neutral).map(|(a, b)| a.distance(*b) >= bound && a != b).collect()
        }
        Selector::AllOf(list) => {
            let mut out = vec![true; n];
            for s in &list.value {
                for (o, x) in out.iter_mut().zip(eval(ctx, s, cache, depth + 1)?) {
                    *o &= x;
                }
            }
            out
        }
        Selector::AnyOf(list) => {
            let mut out = vec![false; n];
            for s in &list.value {
                for (o, x) in out.iter_mut().zip(eval(ctx, s, cache, depth + 1)?) {
                    *o |= x;
                }
            }
            out
        }
        Selector::Not(s) => eval(ctx, s, cache, depth + 1)?.into_iter().map(|x| !x).collect(),
        Selector::Region(name) => {
            let inner = ctx
                .recipe
                .region(&name.value)
                .ok_or_else(|| Error::new(ErrorKind::Recipe, format!("region {:?} is not defined", name.value)))?;
            eval(ctx, inner, cache, depth + 1)?
        }
        Selector::Grow(g) => {
            let base = eval(ctx, &g.of, cache, depth + 1)?;
            grow(model, &base, g.rings.value)
        }
        Selector::Shrink(g) => {
            let inverse: Vec<bool> = eval(ctx, &g.of, cache, depth + 1)?.into_iter().map(|x| !x).collect();
            grow(model, &inverse, g.rings.value).into_iter().map(|x| !x).collect()
        }
        Selector::Preset(name) => crate::face::preset_nodes(face_of(ctx)?, &name.value)?,
        Selector::Mirror(m) => {
            let base = eval(ctx, &m.of, cache, depth + 1)?;
            let (q, nrm) = (v3(m.plane.point.value), v3(m.plane.normal.value).normalize_or_zero());
            // D does not depend on placement, but scene space may scale the mesh.
            let d = match m.space {
                Space::Mesh => ctx.model.neutral_diameter(),
                _ => diameter(positions(ctx, cache, m.space)?),
            };
            let pts = positions(ctx, cache, m.space)?.to_vec();
            mirror(&pts, &base, q, nrm, 0.01 * d)
        }
    })
}

/// Selects a node when `f(primitive, vertex)` holds for any of its vertices.
fn per_vertex(model: &MeshModel, f: impl Fn(usize, usize) -> bool) -> Vec<bool> {
    let mut out = vec![false; model.n_nodes()];
    for (p, nodes) in model.node_of_vertex().iter().enumerate() {
        for (v, &node) in nodes.iter().enumerate() {
            if !out[node as usize] && f(p, v) {
                out[node as usize] = true;
            }
        }
    }
    out
}

/// One primitive's decoded attribute: (components per vertex, flat values).
type Attribute = (usize, Vec<f32>);

/// Decoded values of an attribute on every primitive: (components, flat values) or
/// None where the primitive lacks it. Errors when no primitive has it.
fn attribute_values(asset: &Asset, model: &MeshModel, name: &str) -> Result<Vec<Option<Attribute>>> {
    let mesh = &asset.array("meshes")[model.mesh_index()];
    let mut out = Vec::new();
    for (p, prim) in model.primitives().iter().enumerate() {
        let index = mesh.pointer(&format!("/primitives/{p}/attributes/{name}")).and_then(Value::as_u64);
        out.push(match index {
            Some(i) => {
                let (info, data) = accessor::read_f32(
                    asset,
                    i as usize,
                    &format!("/meshes/{}/primitives/{p}/attributes/{name}", model.mesh_index()),
                )?;
                if info.count != prim.n_vertices() {
                    return Err(Error::invalid(
                        format!("/accessors/{i}"),
                        format!("{name} has {} elements, POSITION {}", info.count, prim.n_vertices()),
                    ));
                }
                Some((info.element_type.components(), data))
            }
            None => None,
        });
    }
    if out.iter().all(Option::is_none) {
        let mut have: Vec<String> = model.primitives().iter().flat_map(|p| p.attributes.clone()).collect();
        have.sort();
        have.dedup();
        return Err(Error::new(
            ErrorKind::Recipe,
            format!("no primitive of the mesh has the attribute {name}; attributes: {}", have.join(", ")),
        ));
    }
    Ok(out)
}

fn joint_selection(ctx: &SelectContext<'_>, joint: &str, min_weight: f32) -> Result<Vec<bool>> {
    let asset = ctx.asset;
    let nodes = asset.array("nodes");
    let mesh = ctx.model.mesh_index() as u64;
    let skin = nodes
        .iter()
        .find(|n| n.get("mesh").and_then(Value::as_u64) == Some(mesh))
        .and_then(|n| n.get("skin"))
        .and_then(Value::as_u64);
    let Some(skin) = skin else {
        return Err(Error::new(
            ErrorKind::Recipe,
            format!("joint {joint:?}: the mesh is not skinned (no node shows it with a skin)"),
        ));
    };
    let joints: Vec<u64> = asset
        .array("skins")
        .get(skin as usize)
        .and_then(|s| s.get("joints"))
        .and_then(Value::as_array)
        .map(|j| j.iter().filter_map(Value::as_u64).collect())
        .unwrap_or_default();
    let wanted = joints
        .iter()
        .position(|&j| nodes.get(j as usize).and_then(|n| n.get("name")).and_then(Value::as_str) == Some(joint));
    let Some(wanted) = wanted else {
        let names: Vec<&str> = joints.iter().filter_map(|&j| nodes.get(j as usize)?.get("name")?.as_str()).collect();
        return Err(Error::new(
            ErrorKind::Recipe,
            format!("joint {joint:?} is not in skin {skin}; joints: {}", names.join(", ")),
        ));
    };
    let mut sets = Vec::new();
    for set in 0.. {
        let j = format!("JOINTS_{set}");
        if !ctx.model.primitives().iter().any(|p| p.attributes.contains(&j)) {
            break;
        }
        sets.push((
            attribute_values(asset, ctx.model, &j)?,
            attribute_values(asset, ctx.model, &format!("WEIGHTS_{set}"))?,
        ));
    }
    Ok(per_vertex(ctx.model, |p, v| {
        sets.iter().any(|(j, w)| match (&j[p], &w[p]) {
            (Some((jw, jd)), Some((ww, wd))) => (0..(*jw).min(*ww))
                .any(|k| jd[v * jw + k] as usize == wanted && wd[v * ww + k] >= min_weight && wd[v * ww + k] > 0.0),
            _ => false,
        })
    }))
}

/// Adds every node within `rings` edges of the selection.
pub fn grow(model: &MeshModel, selected: &[bool], rings: u32) -> Vec<bool> {
    let graph = model.graph();
    let mut out = selected.to_vec();
    let mut frontier: Vec<u32> = (0..out.len() as u32).filter(|&i| out[i as usize]).collect();
    for _ in 0..rings {
        let mut next = Vec::new();
        for &node in &frontier {
            for &nb in graph.neighbors(node) {
                if !out[nb as usize] {
                    out[nb as usize] = true;
                    next.push(nb);
                }
            }
        }
        if next.is_empty() {
            break;
        }
        frontier = next;
    }
    out
}

/// The selection together with its mirror image: a node joins when the node nearest
/// to its reflection (within `tolerance`) is selected.
fn mirror(points: &[Vec3], selected: &[bool], plane_point: Vec3, normal: Vec3, tolerance: f32) -> Vec<bool> {
    let mut out = selected.to_vec();
    if normal == Vec3::ZERO || tolerance <= 0.0 {
        return out;
    }
    let cell = tolerance;
    let key = |p: Vec3| [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64];
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i as u32);
    }
    for (i, p) in points.iter().enumerate() {
        if out[i] {
            continue;
        }
        let reflected = *p - 2.0 * (*p - plane_point).dot(normal) * normal;
        let k = key(reflected);
        let mut best: Option<(f32, u32)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &j in grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).into_iter().flatten() {
                        let d = points[j as usize].distance(reflected);
                        if d <= tolerance && best.is_none_or(|(bd, bj)| d < bd || (d == bd && j < bj)) {
                            best = Some((d, j));
                        }
                    }
                }
            }
        }
        if let Some((_, j)) = best {
            out[i] = selected[j as usize];
        }
    }
    out
}

/// The turn that puts an asset's front where glTF's convention has it (+Z): a half
/// turn about +Y for a VRM 0.x avatar, whose specification has it face −Z (VRM 1.0
/// follows glTF), else none. The face frame's fallback and the preview's views read the
/// scene through it, so that "left" is the character's left and "front" its face.
pub fn facing_turn(asset: &Asset) -> Mat4 {
    let vrm0 = asset.json().get("extensions").and_then(|e| e.get("VRM")).is_some_and(Value::is_object);
    if vrm0 {
        Mat4::from_scale(glam::Vec3::new(-1.0, 1.0, -1.0))
    } else {
        Mat4::IDENTITY
    }
}

/// The world matrix of the first node (depth-first through the default scene) that
/// shows `mesh`; identity when none does. A skinned mesh is placed by its joints
/// instead ([`scene_positions`]).
pub fn scene_transform(asset: &Asset, mesh: usize) -> Mat4 {
    scene::showing_node(asset, mesh).map_or(Mat4::IDENTITY, |(_, m)| m)
}

fn local_matrix(node: &Value) -> Mat4 {
    let floats = |key: &str| -> Option<Vec<f32>> {
        node.get(key)?.as_array()?.iter().map(|v| v.as_f64().map(|x| x as f32)).collect()
    };
    if let Some(m) = floats("matrix").filter(|m| m.len() == 16) {
        return Mat4::from_cols_slice(&m);
    }
    let t = floats("translation").filter(|t| t.len() == 3).map_or(Vec3::ZERO, |t| Vec3::new(t[0], t[1], t[2]));
    let r = floats("rotation")
        .filter(|r| r.len() == 4)
        .map_or(glam::Quat::IDENTITY, |r| glam::Quat::from_xyzw(r[0], r[1], r[2], r[3]).normalize());
    let s = floats("scale").filter(|s| s.len() == 3).map_or(Vec3::ONE, |s| Vec3::new(s[0], s[1], s[2]));
    Mat4::from_scale_rotation_translation(s, r, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_uses_texel_centres_and_top_left_origin() {
        // 2×2 grey: top row 0, 1; bottom row 0.5, 0.25.
        let img = MaskImage { width: 2, height: 2, channels: 1, data: vec![0.0, 1.0, 0.5, 0.25] };
        assert_eq!(img.sample(0.25, 0.25, 0), 0.0, "centre of the top-left texel");
        assert_eq!(img.sample(0.75, 0.25, 0), 1.0);
        assert_eq!(img.sample(0.25, 0.75, 0), 0.5, "v grows downward");
        assert_eq!(img.sample(0.5, 0.25, 0), 0.5, "halfway between the top texels");
    }

    #[test]
    fn mirror_adds_the_reflected_partners() {
        let pts = vec![
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
        ];
        let out = mirror(&pts, &[true, false, false, false], Vec3::ZERO, Vec3::X, 0.1);
        assert_eq!(out, vec![true, true, false, false]);
    }
}
