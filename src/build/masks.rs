//! Mask requests: which planned regions' weights a recipe's `masks:` entries (and
//! `--emit-weights`) ask for, and in what form — vertex attributes or UV-space textures
//! (docs/method.md §7).
//!
//! The weights come from the plan; every edit of the document goes through
//! [`crate::write`], and texture bakes through [`crate::bake`]. Textures that are not
//! embedded come back as files to write beside the output.

use std::path::Path;

use super::{Applied, BuildOptions, Plan, PlannedRegion, PlannedTarget, RecipeSource};
use crate::bake::{self, BakeOptions, UvPrimitive};
use crate::error::{Error, ErrorKind, Result};
use crate::gltf::Asset;
use crate::mesh::MeshModel;
use crate::recipe::{self, MaskAttribute};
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
    let mut requests: Vec<MaskRequest<'_>> = Vec::new();
    for mask in &recipe.masks {
        let entry = recipe.targets.value.iter().position(|t| t.name.value == mask.of.value).ok_or_else(|| {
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
        for e in 0..recipe.targets.value.len() {
            if !requests.iter().any(|r| r.entry == e && r.attribute.is_some()) {
                requests.push(MaskRequest {
                    entry: e,
                    regions: None,
                    attribute: Some(MaskAttribute::Float),
                    texture: None,
                });
            }
        }
    }
    for request in requests {
        for planned in plan.targets.iter().filter(|t| t.entry == request.entry) {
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
    let mut channels = Vec::new();
    for region in chosen {
        let values = per_vertex(model, &region.weights);
        let prims: Vec<UvPrimitive<'_>> = model
            .primitives()
            .iter()
            .enumerate()
            .filter_map(|(p, prim)| {
                uvs[p].as_ref().map(|uv| UvPrimitive { uvs: uv, triangles: &prim.triangles, values: &values[p] })
            })
            .collect();
        let baked = bake::bake(&prims, &bake_options)?;
        applied.warnings.extend(baked.warnings(&format!("{}/{}", planned.name, region.label)));
        channels.push(baked);
    }
    let bits = mask.bits.map_or(8, |b| b.bits());
    let png = if channels.len() == 1 {
        bake::encode_png_grey(&channels[0], bits)?
    } else {
        bake::encode_png_rgba(&channels.iter().collect::<Vec<_>>(), bits)?
    };
    if mask.embed {
        let labels: Vec<&str> = chosen.iter().map(|r| r.label.as_str()).collect();
        let keys: Vec<String> = labels.iter().map(|l| format!("{}/{l}", planned.name)).collect();
        let image_name = format!("mask {}/{}", planned.name, labels.join("+"));
        write::embed_mask_texture(asset, planned.mesh, &png, &image_name, &keys)?;
    } else {
        let rel = std::path::PathBuf::from(&path.value);
        if crate::gltf::uri::escapes(&rel) {
            return Err(src.error(path, "mask texture paths are relative to the output and stay inside its folder"));
        }
        applied.files.push((rel, png));
    }
    Ok(())
}
