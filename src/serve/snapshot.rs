//! One served result: the GLB the page loads, the mask textures beside it, and the
//! description the page's controls are made from (which targets are new, how each new
//! target blends its regions, which `_MASK_*` attribute holds each region's weights).

use std::path::Path;
use std::sync::Arc;

use serde_json::{json, Value};

use super::ServeOptions;
use crate::build::{self, BuildOptions, ModelCache, Plan, RecipeSource};
use crate::compose::{Blend, Overlap};
use crate::error::Result;
use crate::gltf::{self, Asset};
use crate::mesh::Expression;
use crate::recipe::{Located, Mask, MaskAttribute, Recipe};

/// A good build (or a loaded asset) as the page sees it.
#[derive(Debug)]
pub struct Snapshot {
    /// The asset, as one GLB.
    pub glb: Arc<[u8]>,
    /// Mask textures that are not embedded: (path relative to the asset, PNG bytes).
    pub files: Vec<(String, Arc<[u8]>)>,
    /// Targets, new targets and their regions (see the module docs), as JSON.
    pub description: Value,
    /// What was built, in one line.
    pub summary: String,
    /// The build's warnings, one line each.
    pub warnings: Vec<String>,
}

/// Builds `recipe` on a copy of `asset` for the page (with a float mask for every
/// region) and, when `options.out` is set, on another copy with the user's options,
/// written there. The second result is that write's.
pub(super) fn build(
    asset: &Asset,
    recipe: &Recipe,
    recipe_path: &Path,
    input: &Path,
    options: &ServeOptions,
    cache: &ModelCache,
) -> Result<(Snapshot, Result<()>)> {
    let dir = recipe_path.parent().unwrap_or(Path::new("."));
    let textures = crate::io::load_textures_with(recipe, dir, &options.load).map_err(|e| e.in_file(recipe_path))?;
    let name = recipe_path.to_string_lossy();
    let src = RecipeSource { recipe, name: &name };
    let plan =
        build::plan_within(asset, src, &textures, cache, options.build.max_memory).map_err(|e| e.in_file(input))?;
    let written = match &options.out {
        None => Ok(()),
        Some(out) => {
            let mut user = asset.clone();
            let mut save = options.save.clone();
            save.reads.extend(crate::io::recipe_files(recipe_path, recipe));
            build::apply(&mut user, &plan, src, &options.build)
                .and_then(|applied| gltf::save_with_files(&user, out, &applied.files, &save))
        }
    };
    let served_recipe = with_float_masks(recipe);
    let served_src = RecipeSource { recipe: &served_recipe, name: &name };
    let mut served = asset.clone();
    let served_options = BuildOptions { emit_weights: false, masks_only: false, ..options.build.clone() };
    let applied = build::apply(&mut served, &plan, served_src, &served_options).map_err(|e| e.in_file(input))?;
    let glb: Arc<[u8]> = gltf::glb_bytes(&served)?.into();
    let files =
        applied.files.iter().map(|(p, bytes)| (p.to_string_lossy().replace('\\', "/"), bytes.clone().into())).collect();
    let mut warnings: Vec<String> = asset.load_warnings().iter().map(ToString::to_string).collect();
    // The page and the terminal list what needs a look; notes stay in `check`'s report.
    warnings.extend(plan.report.all_warnings().filter(|w| !w.is_note()).map(ToString::to_string));
    warnings.extend(applied.warnings.iter().map(ToString::to_string));
    let new: Vec<&str> = plan.targets.iter().map(|t| t.name.as_str()).collect();
    let summary = match new.len() {
        1 => format!("built 1 target ({})", new[0]),
        n => format!("built {n} targets ({})", new.join(", ")),
    };
    let description =
        describe(&served, Some((&plan, recipe)), &recipe_path.to_string_lossy(), &input.to_string_lossy());
    Ok((Snapshot { glb, files, description, summary, warnings }, written))
}

/// `asset` as it is, for `morphmix view`.
pub(super) fn view(asset: &Asset, file: &Path) -> Result<(Snapshot, Result<()>)> {
    let glb: Arc<[u8]> = gltf::glb_bytes(asset)?.into();
    let description = describe(asset, None, "", &file.to_string_lossy());
    let warnings = asset.load_warnings().iter().map(ToString::to_string).collect();
    let summary = format!("loaded {}", file.display());
    Ok((Snapshot { glb, files: Vec::new(), description, summary, warnings }, Ok(())))
}

/// The recipe plus a float-attribute mask of every target that asks for no scalar
/// attribute mask (none, or only `COLOR`): what the page's masked blend reads. A target
/// with scalar masks of some of its regions keeps just those (the names would clash).
/// Texture masks are embedded, so that the page finds them through
/// `mesh.extras.morphmixMasks`.
fn with_float_masks(recipe: &Recipe) -> Recipe {
    let mut served = recipe.clone();
    for mask in served.masks.iter_mut().filter(|m| m.texture.is_some()) {
        mask.embed = true;
    }
    let scalar =
        |a: Option<MaskAttribute>| matches!(a, Some(MaskAttribute::Float | MaskAttribute::U8 | MaskAttribute::U16));
    for entry in &recipe.targets.value {
        let name = &entry.name.value;
        if !recipe.masks.iter().any(|m| &m.of.value == name && scalar(m.attribute)) {
            served.masks.push(Mask {
                of: Located::new(name.clone()),
                regions: None,
                attribute: Some(MaskAttribute::Float),
                texture: None,
                size: None,
                bits: None,
                uv: None,
                gutter: None,
                embed: false,
                per: None,
            });
        }
    }
    served
}

fn terms(e: &Expression) -> Value {
    e.terms.iter().map(|&(t, w)| json!([t, w])).collect()
}

/// Every mesh's target names; for a build, the new targets (first, in recipe order) and,
/// per new target, its base, overlap rule and regions (target expression, strength,
/// blend, the mask attribute that holds the weights, when every primitive has it, and
/// the `TEXCOORD_n` of its UV mask texture, when one is baked).
fn describe(asset: &Asset, plan: Option<(&Plan, &Recipe)>, recipe: &str, input: &str) -> Value {
    let meshes: Vec<Value> = asset
        .array("meshes")
        .iter()
        .enumerate()
        .map(|(m, mesh)| {
            let n = mesh.pointer("/primitives/0/targets").and_then(Value::as_array).map_or(0, Vec::len);
            let (names, _, _) = crate::mesh::document_target_names(mesh, m, n);
            let names: Vec<String> =
                names.into_iter().enumerate().map(|(i, n)| n.unwrap_or_else(|| format!("#{i}"))).collect();
            json!({ "name": mesh.get("name"), "targets": names })
        })
        .collect();
    let has_attribute = |mesh: usize, name: &str| {
        let prims = asset.array("meshes").get(mesh).and_then(|m| m.get("primitives")).and_then(Value::as_array);
        prims.is_some_and(|p| !p.is_empty() && p.iter().all(|p| p.pointer(&format!("/attributes/{name}")).is_some()))
    };
    let texture_uv = |recipe: &Recipe, target: &str, label: &str| {
        recipe
            .masks
            .iter()
            .filter(|m| m.of.value == target && m.texture.is_some())
            .find(|m| m.regions.as_ref().is_none_or(|r| r.iter().any(|x| x.value == label)))
            .map(|m| m.uv.unwrap_or(0))
    };
    let new: Vec<Value> = plan.map_or(Vec::new(), |(plan, source)| {
        plan.targets
            .iter()
            .map(|t| {
                let regions: Vec<Value> = t
                    .regions
                    .iter()
                    .map(|r| {
                        let mask = format!("_MASK_{}_{}", t.name, r.label);
                        json!({
                            "label": r.label,
                            "target": terms(&r.target),
                            "targetLabel": r.target_label,
                            "strength": r.strength,
                            "blend": match r.blend { Blend::Replace => "replace", Blend::Add => "add" },
                            "mask": has_attribute(t.mesh, &mask).then_some(mask),
                            "textureUv": texture_uv(source, &t.name, &r.label),
                        })
                    })
                    .collect();
                json!({
                    "name": t.name,
                    "mesh": t.mesh,
                    "base": terms(&t.base),
                    "baseLabel": t.base_label,
                    "overlap": match t.overlap { Overlap::Normalize => "normalize", Overlap::Add => "add", Overlap::Max => "max" },
                    "regions": regions,
                })
            })
            .collect()
    });
    json!({ "recipe": recipe, "asset": input, "meshes": meshes, "new": new })
}
