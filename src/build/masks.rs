//! Mask requests: which planned regions' weights a recipe's `masks:` entries (and
//! `--emit-weights`) ask for, and in what form — vertex attributes or UV-space textures
//! (docs/method.md §7).
//!
//! The weights come from the plan; every edit of the document goes through
//! [`crate::write`], and texture bakes through [`crate::bake`]. Textures that are not
//! embedded come back as files to write beside the output.
//!
//! A texture is baked per mesh, or per material (`per: material`, the default when the
//! regions' weights reach primitives of more than one material): materials often lay
//! their UVs out on the same square, and one texture would then hand one material's
//! weights to another's texels.

use std::collections::HashMap;
use std::path::Path;

use super::{Applied, BuildOptions, Plan, PlannedRegion, PlannedTarget, RecipeSource};
use crate::bake::{self, BakeOptions, UvPrimitive};
use crate::error::Warning;
use crate::error::{Error, ErrorKind, Result};
use crate::gltf::Asset;
use crate::mesh::MeshModel;
use crate::recipe::{self, MaskAttribute, MaskPer};
use crate::write::{self, MaskFormat};

/// What one mask entry asks for, resolved.
struct MaskRequest<'r> {
    entry: usize,
    regions: Option<Vec<String>>,
    attribute: Option<MaskAttribute>,
    texture: Option<&'r recipe::Mask>,
}

/// Writes every mask the recipe's `masks:` entries ask for, plus float attributes for
/// every target when `options.emit_weights` is set.
pub(super) fn write_masks(
    asset: &mut Asset,
    plan: &Plan,
    src: RecipeSource<'_>,
    options: &BuildOptions,
    applied: &mut Applied,
) -> Result<()> {
    let recipe = src.recipe;
    let entries = super::resolve::EntryNames::of(recipe);
    let mut requests: Vec<MaskRequest<'_>> = Vec::new();
    for mask in &recipe.masks {
        let entry = entries.first(&mask.of.value).ok_or_else(|| {
            src.error(&mask.of, format!("mask of {:?}: no recipe target has that name", mask.of.value))
        })?;
        requests.push(MaskRequest {
            entry,
            regions: mask.regions.as_ref().map(|r| r.iter().map(|x| x.value.clone()).collect()),
            attribute: mask.attribute,
            texture: mask.texture.as_ref().map(|_| mask),
        });
    }
    if options.emit_weights {
        let mut has_attribute = vec![false; recipe.targets.value.len()];
        for r in requests.iter().filter(|r| r.attribute.is_some()) {
            has_attribute[r.entry] = true;
        }
        for (e, _) in has_attribute.iter().enumerate().filter(|(_, has)| !**has) {
            requests.push(MaskRequest {
                entry: e,
                regions: None,
                attribute: Some(MaskAttribute::Float),
                texture: None,
            });
        }
    }
    // The planned targets of each entry, in plan order.
    let mut planned_of: Vec<Vec<&PlannedTarget>> = vec![Vec::new(); recipe.targets.value.len()];
    for planned in &plan.targets {
        if let Some(of) = planned_of.get_mut(planned.entry) {
            of.push(planned);
        }
    }
    for request in requests {
        for &planned in planned_of.get(request.entry).into_iter().flatten() {
            let model =
                plan.model(planned.mesh).ok_or_else(|| Error::new(ErrorKind::Usage, "mask of an unplanned mesh"))?;
            let chosen: Vec<&PlannedRegion> = match &request.regions {
                None => planned.regions.iter().collect(),
                Some(names) => names
                    .iter()
                    .map(|n| {
                        planned.regions.iter().find(|r| &r.label == n).ok_or_else(|| {
                            Error::new(ErrorKind::Recipe, format!("mask of {:?}: it has no region {n:?}", planned.name))
                                .in_file(Path::new(src.name))
                        })
                    })
                    .collect::<Result<_>>()?,
            };
            if let Some(attribute) = request.attribute {
                write_attribute_masks(asset, model, planned, &chosen, attribute)?;
            }
            if let Some(mask) = request.texture {
                bake_texture_mask(asset, model, planned, &chosen, mask, src, applied)?;
            }
        }
    }
    Ok(())
}

/// Per primitive, the per-vertex values of per-node weights.
fn per_vertex(model: &MeshModel, weights: &[f32]) -> Vec<Vec<f32>> {
    (0..model.primitives().len()).map(|p| model.to_vertices(p, weights)).collect()
}

fn write_attribute_masks(
    asset: &mut Asset,
    model: &MeshModel,
    planned: &PlannedTarget,
    chosen: &[&PlannedRegion],
    attribute: MaskAttribute,
) -> Result<()> {
    let format = match attribute {
        MaskAttribute::Color => {
            for chunk in chosen.chunks(4) {
                let masks: Vec<Vec<Vec<f32>>> = chunk.iter().map(|r| per_vertex(model, &r.weights)).collect();
                write::append_color_masks(asset, planned.mesh, &masks, MaskFormat::U16)?;
            }
            return Ok(());
        }
        MaskAttribute::U8 => MaskFormat::U8,
        MaskAttribute::U16 => MaskFormat::U16,
        MaskAttribute::Float => MaskFormat::Float,
    };
    for region in chosen {
        let name = format!("_MASK_{}_{}", planned.name, region.label);
        write::append_mask_attribute(asset, planned.mesh, &name, &per_vertex(model, &region.weights), format)?;
    }
    Ok(())
}

/// Bakes the chosen regions' weights into one PNG (grey for one region, RGBA for up to
/// four) and embeds it or queues it for writing beside the output.
fn bake_texture_mask(
    asset: &mut Asset,
    model: &MeshModel,
    planned: &PlannedTarget,
    chosen: &[&PlannedRegion],
    mask: &recipe::Mask,
    src: RecipeSource<'_>,
    applied: &mut Applied,
) -> Result<()> {
    let Some(path) = &mask.texture else { return Ok(()) };
    if chosen.is_empty() || chosen.len() > 4 {
        return Err(
            src.error(path, format!("a mask texture holds 1 to 4 regions (one per channel), not {}", chosen.len()))
        );
    }
    let uv_set = mask.uv.unwrap_or(0);
    let uvs = model.read_uvs(asset, uv_set)?;
    if uvs.iter().all(Option::is_none) {
        return Err(src
            .error(path, format!("mesh {} has no TEXCOORD_{uv_set} to lay the mask out in", model.label()))
            .hint("choose another UV set with `uv:` or use an attribute mask"));
    }
    let size = mask.size.as_ref().map_or(recipe::DEFAULT_TEXTURE_SIZE, |s| s.value);
    let bake_options = BakeOptions {
        width: size,
        height: size,
        gutter: mask.gutter.unwrap_or(recipe::DEFAULT_GUTTER),
        ..Default::default()
    };
    let values: Vec<Vec<Vec<f32>>> = chosen.iter().map(|r| per_vertex(model, &r.weights)).collect();
    let carrying = carrying_materials(model, &uvs, &values);
    let per_material = match mask.per {
        Some(MaskPer::Material) => true,
        Some(MaskPer::Mesh) => false,
        None => carrying.len() > 1,
    };
    let labels: Vec<&str> = chosen.iter().map(|r| r.label.as_str()).collect();
    let keys: Vec<String> = labels.iter().map(|l| format!("{}/{l}", planned.name)).collect();
    let rel = std::path::PathBuf::from(&path.value);
    if !mask.embed && crate::gltf::uri::escapes(&rel) {
        return Err(src.error(path, "mask texture paths are relative to the output and stay inside its folder"));
    }
    let bits = mask.bits.map_or(8, |b| b.bits());
    // Bakes the chosen regions over the primitives `take` keeps, one channel each.
    let bake_png = |take: &dyn Fn(usize) -> bool, place: &str, warnings: &mut Vec<Warning>| -> Result<Vec<u8>> {
        let mut channels = Vec::new();
        for (region, values) in chosen.iter().zip(&values) {
            let prims: Vec<UvPrimitive<'_>> = model
                .primitives()
                .iter()
                .enumerate()
                .filter(|&(p, _)| take(p))
                .filter_map(|(p, prim)| {
                    uvs[p].as_ref().map(|uv| UvPrimitive { uvs: uv, triangles: &prim.triangles, values: &values[p] })
                })
                .collect();
            let baked = bake::bake(&prims, &bake_options)?;
            warnings.extend(baked.warnings(&format!("{}/{}{place}", planned.name, region.label)));
            channels.push(baked);
        }
        if channels.len() == 1 {
            bake::encode_png_grey(&channels[0], bits)
        } else {
            bake::encode_png_rgba(&channels.iter().collect::<Vec<_>>(), bits)
        }
    };
    if !per_material {
        let png = bake_png(&|_| true, "", &mut applied.warnings)?;
        if mask.embed {
            let image_name = format!("mask {}/{}", planned.name, labels.join("+"));
            write::embed_mask_texture(asset, planned.mesh, &png, &image_name, &keys)?;
        } else {
            applied.files.push((rel, png));
        }
        return Ok(());
    }
    let names = material_file_names(asset, &carrying);
    for (material, name) in carrying.iter().zip(&names) {
        let place = format!(" ({name})");
        let take = |p: usize| model.primitives()[p].material == *material;
        let png = bake_png(&take, &place, &mut applied.warnings)?;
        if mask.embed {
            let image_name = format!("mask {}/{} ({name})", planned.name, labels.join("+"));
            write::embed_material_mask_texture(asset, planned.mesh, &png, &image_name, &keys, *material)?;
        } else {
            applied.files.push((suffixed(&rel, name), png));
        }
    }
    Ok(())
}

/// The materials (in index order, no material last) of the primitives that have UVs and
/// where some chosen region's weight is above zero.
fn carrying_materials(
    model: &MeshModel,
    uvs: &[Option<Vec<[f32; 2]>>],
    values: &[Vec<Vec<f32>>],
) -> Vec<Option<usize>> {
    let mut materials: Vec<Option<usize>> = model
        .primitives()
        .iter()
        .enumerate()
        .filter(|&(p, _)| uvs[p].is_some() && values.iter().any(|v| v[p].iter().any(|&w| w > 0.0)))
        .map(|(_, prim)| prim.material)
        .collect();
    // `None` sorts first; put it last so material 0 keeps the first name.
    materials.sort_by_key(|m| (m.is_none(), *m));
    materials.dedup();
    materials
}

/// A file-name-safe name per material: its `name` (characters other than letters,
/// digits, `-` and `_` become `_`), else `material<i>`, or `nomaterial`; repeats get
/// `_<i>` appended so that every texture has its own file.
fn material_file_names(asset: &Asset, materials: &[Option<usize>]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for m in materials {
        let base = match m {
            None => "nomaterial".to_owned(),
            Some(i) => match asset.array("materials").get(*i).and_then(|x| x.get("name")).and_then(|n| n.as_str()) {
                Some(n) if !n.trim().is_empty() => {
                    n.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
                }
                _ => format!("material{i}"),
            },
        };
        let name = if names.contains(&base) { format!("{base}_{}", m.map_or(0, |i| i)) } else { base };
        names.push(name);
    }
    names
}

/// `masks/face.png` with `name` → `masks/face_<name>.png`.
fn suffixed(path: &Path, name: &str) -> std::path::PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let file = match path.extension() {
        Some(ext) => format!("{stem}_{name}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{name}"),
    };
    path.with_file_name(file)
}

/// Warnings for every mesh a texture mask is baked on whose materials lay UV islands over
/// each other: a texture per mesh would mix their weights (`check` shows them).
pub(super) fn uv_overlap_warnings(asset: &Asset, plan: &Plan, src: RecipeSource<'_>) -> Vec<Warning> {
    let mut warnings = Vec::new();
    let mut seen: Vec<(usize, u32)> = Vec::new();
    let mut named: HashMap<&str, Vec<&PlannedTarget>> = HashMap::new();
    for planned in &plan.targets {
        named.entry(planned.name.as_str()).or_default().push(planned);
    }
    for mask in src.recipe.masks.iter().filter(|m| m.texture.is_some()) {
        let uv_set = mask.uv.unwrap_or(0);
        for &planned in named.get(mask.of.value.as_str()).into_iter().flatten() {
            if seen.contains(&(planned.mesh, uv_set)) {
                continue;
            }
            seen.push((planned.mesh, uv_set));
            let Some(model) = plan.model(planned.mesh) else { continue };
            let Ok(uvs) = model.read_uvs(asset, uv_set) else { continue };
            if let Some(w) = overlap_warning(asset, model, &uvs, uv_set) {
                warnings.push(w);
            }
        }
    }
    warnings
}

/// Coverage of each material's UV triangles at 256², and the pairs that share texels.
fn overlap_warning(asset: &Asset, model: &MeshModel, uvs: &[Option<Vec<[f32; 2]>>], uv_set: u32) -> Option<Warning> {
    const SIDE: u32 = 256;
    let mut materials: Vec<Option<usize>> = model
        .primitives()
        .iter()
        .enumerate()
        .filter(|&(p, _)| uvs[p].is_some())
        .map(|(_, prim)| prim.material)
        .collect();
    materials.sort_by_key(|m| (m.is_none(), *m));
    materials.dedup();
    if materials.len() < 2 {
        return None;
    }
    let options = BakeOptions { width: SIDE, height: SIDE, gutter: 0, ..Default::default() };
    let mut coverage = Vec::new();
    for material in &materials {
        let ones: Vec<Vec<f32>> = model.primitives().iter().map(|p| vec![1.0; p.n_vertices()]).collect();
        let prims: Vec<UvPrimitive<'_>> = model
            .primitives()
            .iter()
            .enumerate()
            .filter(|(_, prim)| prim.material == *material)
            .filter_map(|(p, prim)| {
                uvs[p].as_ref().map(|uv| UvPrimitive { uvs: uv, triangles: &prim.triangles, values: &ones[p] })
            })
            .collect();
        coverage.push(bake::bake(&prims, &options).ok()?.covered);
    }
    let names = material_file_names(asset, &materials);
    let mut pairs = Vec::new();
    for a in 0..materials.len() {
        for b in a + 1..materials.len() {
            let shared = coverage[a].iter().zip(&coverage[b]).filter(|(x, y)| **x && **y).count();
            if shared > 0 {
                pairs.push(format!("{} and {} ({shared} texels)", names[a], names[b]));
            }
        }
    }
    if pairs.is_empty() {
        return None;
    }
    let shown: Vec<&str> = pairs.iter().take(6).map(String::as_str).collect();
    let more = if pairs.len() > 6 { format!(", and {} more pairs", pairs.len() - 6) } else { String::new() };
    Some(Warning::new(
        format!("/meshes/{}", model.mesh_index()),
        format!(
            "UV islands (TEXCOORD_{uv_set}) of different materials overlap: {}{more} (at {SIDE}×{SIDE}); a mask texture per mesh would give one material's weights to another — `per: material` (the default when the regions reach several materials) keeps them apart",
            shown.join(", ")
        ),
    ))
}
