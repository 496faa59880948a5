//! Recipe → new targets: the pipeline that ties select, falloff, refine and compose
//! together, and writes the results through [`crate::write`].
//!
//! [`plan`] computes everything (selections, falloff weights, composite deltas, the
//! per-region report) without touching the asset; [`apply`] appends the planned
//! targets and masks; [`build`] does both. `check` is `plan` plus its report. Recipe
//! entries are planned in parallel and collected in recipe order, and the falloff merges
//! its parallel work deterministically, so output bytes do not depend on thread count.

use std::collections::HashMap;
use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use crate::compose::{self, Overlap, PrimitiveDeltas, RegionMix};
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::falloff::{self, Curve, CurveShape, FalloffParams, RegionFalloff, RingRule};
use crate::gltf::Asset;
use crate::mesh::{diameter, Expression, MeshModel};
use crate::recipe::{self, Located, MaskAttribute, NameOrIndex, Recipe, TargetRef};
use crate::select::{self, SelectContext, Textures};
use crate::write::{self, MaskFormat, NewTarget, SparseMode, WriteOptions};

/// Options of a build.
#[derive(Debug, Clone, Default)]
pub struct BuildOptions {
    /// Sparse or dense target accessors.
    pub sparse: SparseMode,
    /// Replace targets whose name already exists instead of failing.
    pub replace: bool,
    /// Also write every region's weights as `_MASK_<TARGET>_<REGION>` float attributes.
    pub emit_weights: bool,
    /// Write only the masks, not the new targets (`morphmix mask`).
    pub masks_only: bool,
}

/// A mask texture to write beside the output: (path relative to the output's folder,
/// PNG bytes).
pub type MaskFile = (std::path::PathBuf, Vec<u8>);

/// What [`apply`] did beyond editing the asset.
#[derive(Debug, Clone, Default)]
pub struct Applied {
    /// Things worth telling the user.
    pub warnings: Vec<Warning>,
    /// Mask textures to write beside the output: (path relative to the output's folder,
    /// PNG bytes).
    pub files: Vec<MaskFile>,
}

/// The recipe with the name it is reported under (its path).
#[derive(Debug, Clone, Copy)]
pub struct RecipeSource<'a> {
    /// The parsed recipe.
    pub recipe: &'a Recipe,
    /// Its file name, for error positions.
    pub name: &'a str,
}

impl RecipeSource<'_> {
    fn error<T>(&self, at: &Located<T>, message: impl Into<String>) -> Error {
        let e = Error::new(ErrorKind::Recipe, message).in_file(Path::new(self.name));
        match at.position {
            Some(p) => e.at_line_column(p.line, p.column),
            None => e,
        }
    }
}

/// One region's numbers, as `check` prints them.
#[derive(Debug, Clone, Serialize)]
pub struct RegionReport {
    /// The region's label (its name, or `#i` for inline selectors).
    pub region: String,
    /// The expression it morphs toward.
    pub target: String,
    /// Selected nodes (|S|).
    pub selected: usize,
    /// Border nodes (|B|).
    pub border: usize,
    /// Smallest, median and largest Nr over the border.
    pub rings_min: u32,
    /// Median Nr.
    pub rings_median: u32,
    /// Largest Nr.
    pub rings_max: u32,
    /// Nodes outside S with a weight above 0.
    pub affected: usize,
    /// Nodes whose weight the refinement lowered.
    pub lowered: usize,
    /// E_T (eq. 2) after refinement.
    pub energy: f32,
    /// E_T before refinement.
    pub energy_unrefined: f32,
    /// Warnings for this region.
    pub warnings: Vec<Warning>,
}

/// One planned target on one mesh.
#[derive(Debug, Clone, Serialize)]
pub struct TargetReport {
    /// The new target's name.
    pub name: String,
    /// The mesh index.
    pub mesh: usize,
    /// The mesh name.
    pub mesh_name: Option<String>,
    /// The base expression.
    pub base: String,
    /// D of the base expression.
    pub diameter: f32,
    /// σ(τ).
    pub sigma: u32,
    /// Per region.
    pub regions: Vec<RegionReport>,
}

/// Everything `check` reports.
#[derive(Debug, Clone, Serialize)]
pub struct BuildReport {
    /// Planned targets.
    pub targets: Vec<TargetReport>,
    /// Warnings not tied to one region.
    pub warnings: Vec<Warning>,
}

/// A planned target on one mesh, ready to write.
#[derive(Debug, Clone)]
pub struct PlannedTarget {
    /// Recipe entry index.
    pub entry: usize,
    /// Mesh index.
    pub mesh: usize,
    /// The new target's name.
    pub name: String,
    /// Deltas per primitive.
    pub deltas: Vec<PrimitiveDeltas>,
    /// (region label, refined weight per node) for each region, for masks.
    pub region_weights: Vec<(String, Vec<f32>)>,
}

/// The result of [`plan`].
#[derive(Debug, Clone)]
pub struct Plan {
    /// Targets in recipe order, then mesh order.
    pub targets: Vec<PlannedTarget>,
    /// The report.
    pub report: BuildReport,
    models: HashMap<usize, MeshModel>,
}

impl Plan {
    /// The mesh model a target was planned on.
    pub fn model(&self, mesh: usize) -> Option<&MeshModel> {
        self.models.get(&mesh)
    }
}

fn target_names_of(model: &MeshModel) -> String {
    let names: Vec<String> = (0..model.n_targets()).map(|t| model.target_name(t)).collect();
    if names.is_empty() {
        "the mesh has no targets".to_owned()
    } else {
        format!("targets: {}", names.join(", "))
    }
}

/// Resolves a recipe expression on a mesh, or explains which names exist.
fn resolve(src: &RecipeSource<'_>, model: &MeshModel, expr: &Located<recipe::Expression>) -> Result<Expression> {
    let mut terms = Vec::new();
    for (target, weight) in expr.value.terms() {
        let index = match target {
            TargetRef::Name(name) => model.find_target(name).ok_or_else(|| {
                let names: Vec<String> = (0..model.n_targets()).map(|t| model.target_name(t)).collect();
                let hint = match recipe::closest(name, names.iter().map(String::as_str)) {
                    Some(c) => format!("did you mean `{c}`? {}", target_names_of(model)),
                    None => target_names_of(model),
                };
                src.error(expr, format!("mesh {} has no target named {name:?}", mesh_label(model))).hint(hint)
            })?,
            TargetRef::Index(i) if *i < model.n_targets() => *i,
            TargetRef::Index(i) => {
                return Err(src.error(
                    expr,
                    format!("target #{i} does not exist: mesh {} has {} targets", mesh_label(model), model.n_targets()),
                ))
            }
        };
        terms.push((index, weight as f32));
    }
    Ok(Expression { terms })
}

fn mesh_label(model: &MeshModel) -> String {
    match model.name() {
        Some(n) => format!("{} ({n:?})", model.mesh_index()),
        None => model.mesh_index().to_string(),
    }
}

/// Falloff parameters from a resolved recipe falloff.
pub fn falloff_params(f: &recipe::Falloff) -> std::result::Result<FalloffParams, String> {
    let curve = match f.curve {
        recipe::Curve::Linear => Curve::pure(CurveShape::Linear),
        recipe::Curve::Sine => Curve::pure(CurveShape::Sine),
        recipe::Curve::Cosine => Curve::pure(CurveShape::Cosine),
        recipe::Curve::Smoothstep => Curve::pure(CurveShape::Smoothstep),
        recipe::Curve::Mix(m) => {
            let c = m.raw();
            Curve::mix(CurveShape::ALL.into_iter().zip(c.map(|x| x as f32))).map_err(|e| e.to_string())?
        }
    };
    Ok(FalloffParams {
        rings: match f.rings {
            recipe::Rings::Paper => RingRule::Paper,
            recipe::Rings::PaperLiteral => RingRule::PaperLiteral,
            recipe::Rings::Fixed(n) => RingRule::Fixed(n),
        },
        scale: f.scale as f32,
        max_rings: f.max_rings,
        curve,
        refine: match f.refine {
            recipe::Refine::Hausdorff => falloff::Refine::Hausdorff,
            recipe::Refine::HausdorffTarget => falloff::Refine::HausdorffTarget,
            recipe::Refine::None => falloff::Refine::None,
        },
    })
}

/// The meshes a recipe applies to: `mesh:` if given, else every mesh that has all the
/// targets the recipe names.
fn choose_meshes(src: &RecipeSource<'_>, asset: &Asset, models: &HashMap<usize, MeshModel>) -> Result<Vec<usize>> {
    let recipe = src.recipe;
    if let Some(m) = &recipe.mesh {
        let meshes = asset.array("meshes");
        let index = match &m.value {
            NameOrIndex::Index(i) if *i < meshes.len() => Some(*i),
            NameOrIndex::Index(_) => None,
            NameOrIndex::Name(n) => meshes.iter().position(|x| x.get("name").and_then(Value::as_str) == Some(n)),
        };
        return index.map(|i| vec![i]).ok_or_else(|| {
            let names: Vec<String> = meshes
                .iter()
                .enumerate()
                .map(|(i, x)| format!("{i}: {}", x.get("name").and_then(Value::as_str).unwrap_or("(unnamed)")))
                .collect();
            src.error(m, format!("mesh {} does not exist", m.value)).hint(format!("meshes: {}", names.join(", ")))
        });
    }
    let mut wanted: Vec<&TargetRef> = Vec::new();
    for entry in &recipe.targets.value {
        wanted.extend(entry.base.value.terms().into_iter().map(|(t, _)| t));
        for r in &entry.regions.value {
            wanted.extend(r.target.value.terms().into_iter().map(|(t, _)| t));
        }
    }
    let has = |model: &MeshModel, t: &TargetRef| match t {
        TargetRef::Name(n) => model.find_target(n).is_some(),
        TargetRef::Index(i) => *i < model.n_targets(),
    };
    let mut chosen: Vec<usize> =
        models.iter().filter(|(_, m)| m.n_targets() > 0 && wanted.iter().all(|t| has(m, t))).map(|(&i, _)| i).collect();
    chosen.sort_unstable();
    if chosen.is_empty() {
        // Take the mesh that has most of the names, so that resolving them later reports
        // the first unknown one at its line and column, with a "did you mean".
        let best = models
            .iter()
            .filter(|(_, m)| m.n_targets() > 0)
            .map(|(&i, m)| (wanted.iter().filter(|t| has(m, t)).count(), std::cmp::Reverse(i)))
            .max();
        match best {
            Some((_, std::cmp::Reverse(i))) => chosen.push(i),
            None => {
                return Err(Error::new(ErrorKind::Recipe, "the asset has no mesh with morph targets")
                    .in_file(Path::new(src.name))
                    .hint("morphmix composites existing morph targets; export the asset with its blend shapes"))
            }
        }
    }
    Ok(chosen)
}

/// Plans every recipe target: selections, falloff, refinement and composite deltas.
pub fn plan(asset: &Asset, src: RecipeSource<'_>, textures: &Textures) -> Result<Plan> {
    let mut warnings = Vec::new();
    let mut models = HashMap::new();
    for m in 0..asset.array("meshes").len() {
        models.insert(m, MeshModel::build(asset, m, &mut warnings)?);
    }
    let meshes = choose_meshes(&src, asset, &models)?;
    let jobs: Vec<(usize, usize)> =
        (0..src.recipe.targets.value.len()).flat_map(|e| meshes.iter().map(move |&m| (e, m))).collect();
    let planned: Vec<Result<(PlannedTarget, TargetReport)>> =
        jobs.par_iter().map(|&(e, m)| plan_target(asset, &src, &models[&m], e, textures)).collect();
    let mut targets = Vec::new();
    let mut reports = Vec::new();
    for p in planned {
        let (t, r) = p?;
        targets.push(t);
        reports.push(r);
    }
    Ok(Plan { targets, report: BuildReport { targets: reports, warnings }, models })
}

fn plan_target(
    asset: &Asset,
    src: &RecipeSource<'_>,
    model: &MeshModel,
    e: usize,
    textures: &Textures,
) -> Result<(PlannedTarget, TargetReport)> {
    let recipe = src.recipe;
    let entry = &recipe.targets.value[e];
    let base = resolve(src, model, &entry.base)?;
    let p_in = model.expression_positions(&base);
    let d = diameter(&p_in);
    let sigma = falloff::sigma(model.triangle_count());
    let resolver = |x: &recipe::Expression| resolve(src, model, &Located::new(x.clone()));
    let ctx = SelectContext { asset, model, recipe, textures, resolve: &resolver };
    let mut region_targets = Vec::new();
    let mut falloffs: Vec<RegionFalloff> = Vec::new();
    let mut strengths = Vec::new();
    let mut reports = Vec::new();
    for (r, region_use) in entry.regions.value.iter().enumerate() {
        let label = region_use.label(r).into_owned();
        let selector = recipe
            .selector_of(region_use)
            .ok_or_else(|| src.error(&region_use.region, format!("region {label:?} is not defined")))?;
        let selected = select::select(&ctx, selector).map_err(|err| locate(src, &region_use.region, err))?;
        let n_selected = selected.iter().filter(|&&s| s).count();
        if n_selected == 0 {
            return Err(src.error(&region_use.region, format!("region {label:?} of target {:?} selects no vertex of mesh {}", entry.name.value, mesh_label(model)))
                .hint("check the selector's coordinates against `morphmix inspect` (positions are in mesh space unless `space: scene`)"));
        }
        let target = resolve(src, model, &region_use.target)?;
        let p_t = model.expression_positions(&target);
        let params = falloff_params(&recipe.falloff_for(region_use)).map_err(|m| src.error(&region_use.region, m))?;
        let result = falloff::region_falloff(model.graph(), &p_in, &p_t, &selected, d, sigma, &params);
        let mut region_warnings = Vec::new();
        let place = format!("{}/{}", entry.name.value, label);
        if n_selected == model.n_nodes() {
            region_warnings.push(Warning::new(
                &place,
                "the region covers the whole mesh: there is no border, so the result is the target itself",
            ));
        }
        if result.max_rings_hit() > 0 {
            region_warnings.push(Warning::new(
                &place,
                format!(
                    "{} border nodes were capped at max_rings = {}; raise max_rings or lower scale",
                    result.max_rings_hit(),
                    params.max_rings
                ),
            ));
        }
        if params.rings == RingRule::PaperLiteral && !(10.0..=1000.0).contains(&d) {
            region_warnings.push(Warning::new(&place, format!("rings: paper-literal assumes D ≈ 100 model units but D = {d}; the falloff will over- or under-grow (use rings: paper)")));
        }
        let stats = result.ring_count_stats();
        let affected = result.weights().iter().zip(&selected).filter(|(w, s)| !**s && **w > 0.0).count();
        reports.push(RegionReport {
            region: label.clone(),
            target: region_use.target.value.to_string(),
            selected: n_selected,
            border: result.border().len(),
            rings_min: stats.map_or(0, |s| s.min),
            rings_median: stats.map_or(0, |s| s.median),
            rings_max: stats.map_or(0, |s| s.max),
            affected,
            lowered: result.n_lowered(),
            energy: result.energy(),
            energy_unrefined: result.energy_unrefined(),
            warnings: region_warnings,
        });
        strengths.push(recipe.strength_for(region_use) as f32);
        region_targets.push((label, target));
        falloffs.push(result);
    }
    let mixes: Vec<RegionMix<'_>> = region_targets
        .iter()
        .zip(&falloffs)
        .zip(&strengths)
        .map(|(((_, t), f), &s)| RegionMix { target: t, strength: s, weights: f.weights() })
        .collect();
    let overlap: Overlap = recipe.overlap_for(entry).into();
    let deltas = compose::compose(model, &base, &mixes, overlap);
    let report = TargetReport {
        name: entry.name.value.clone(),
        mesh: model.mesh_index(),
        mesh_name: model.name().map(str::to_owned),
        base: entry.base.value.to_string(),
        diameter: d,
        sigma,
        regions: reports,
    };
    let region_weights =
        region_targets.into_iter().zip(falloffs).map(|((label, _), f)| (label, f.into_weights())).collect();
    Ok((
        PlannedTarget { entry: e, mesh: model.mesh_index(), name: entry.name.value.clone(), deltas, region_weights },
        report,
    ))
}

/// Gives a selector error the recipe position of the region that raised it.
fn locate<T>(src: &RecipeSource<'_>, at: &Located<T>, err: Error) -> Error {
    if err.kind() == ErrorKind::Recipe && err.file().is_none() {
        let mut e = src.error(at, err.message().to_owned());
        if let Some(h) = err.fix() {
            e = e.hint(h);
        }
        e
    } else {
        err
    }
}

/// Appends the planned targets (unless `masks_only`) and the masks the recipe or options
/// ask for. Texture masks that are not embedded come back in [`Applied::files`].
pub fn apply(asset: &mut Asset, plan: &Plan, src: RecipeSource<'_>, options: &BuildOptions) -> Result<Applied> {
    let mut applied = Applied::default();
    if !options.masks_only {
        let mut meshes: Vec<usize> = plan.targets.iter().map(|t| t.mesh).collect();
        meshes.sort_unstable();
        meshes.dedup();
        let write_options = WriteOptions { sparse: options.sparse, replace: options.replace };
        for &m in &meshes {
            let new: Vec<NewTarget> = plan
                .targets
                .iter()
                .filter(|t| t.mesh == m)
                .map(|t| NewTarget { name: t.name.clone(), primitives: t.deltas.clone() })
                .collect();
            let summary =
                write::append_targets(asset, m, &new, write_options).map_err(|e| e.in_file(Path::new(src.name)))?;
            applied.warnings.extend(summary.warnings);
        }
    }
    write_masks(asset, plan, src, options, &mut applied)?;
    Ok(applied)
}

/// What one mask entry asks for, resolved.
struct MaskRequest<'r> {
    entry: usize,
    regions: Option<Vec<String>>,
    attribute: Option<MaskAttribute>,
    texture: Option<&'r recipe::Mask>,
}

fn write_masks(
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
            let chosen: Vec<&(String, Vec<f32>)> = match &request.regions {
                None => planned.region_weights.iter().collect(),
                Some(names) => names
                    .iter()
                    .map(|n| {
                        planned.region_weights.iter().find(|(l, _)| l == n).ok_or_else(|| {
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

fn write_attribute_masks(
    asset: &mut Asset,
    model: &MeshModel,
    planned: &PlannedTarget,
    chosen: &[&(String, Vec<f32>)],
    attribute: MaskAttribute,
) -> Result<()> {
    let per_vertex =
        |w: &[f32]| -> Vec<Vec<f32>> { (0..model.primitives().len()).map(|p| model.to_vertices(p, w)).collect() };
    match attribute {
        MaskAttribute::Color => {
            for chunk in chosen.chunks(4) {
                let masks: Vec<Vec<Vec<f32>>> = chunk.iter().map(|(_, w)| per_vertex(w)).collect();
                write::append_color_masks(asset, planned.mesh, &masks, MaskFormat::U16)?;
            }
        }
        other => {
            let format = match other {
                MaskAttribute::U8 => MaskFormat::U8,
                MaskAttribute::U16 => MaskFormat::U16,
                _ => MaskFormat::Float,
            };
            for (label, w) in chosen {
                let name = format!("_MASK_{}_{}", planned.name, label);
                write::append_mask_attribute(asset, planned.mesh, &name, &per_vertex(w), format)?;
            }
        }
    }
    Ok(())
}

/// Bakes the chosen regions' weights into one PNG (grey for one region, RGBA for up to
/// four) and embeds it or queues it for writing beside the output.
fn bake_texture_mask(
    asset: &mut Asset,
    model: &MeshModel,
    planned: &PlannedTarget,
    chosen: &[&(String, Vec<f32>)],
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
    let uv = mask.uv.unwrap_or(0);
    let uv_name = format!("TEXCOORD_{uv}");
    let mesh_json = &asset.array("meshes")[planned.mesh];
    let mut uvs: Vec<Option<Vec<[f32; 2]>>> = Vec::new();
    for (p, prim) in model.primitives().iter().enumerate() {
        let index = mesh_json.pointer(&format!("/primitives/{p}/attributes/{uv_name}")).and_then(Value::as_u64);
        uvs.push(match index {
            Some(i) => {
                let (info, flat) = crate::gltf::accessor::read_f32(
                    asset,
                    i as usize,
                    &format!("/meshes/{}/primitives/{p}/attributes/{uv_name}", planned.mesh),
                )?;
                if info.element_type.components() != 2 || info.count != prim.n_vertices() {
                    return Err(Error::invalid(
                        format!("/accessors/{i}"),
                        format!("{uv_name} is not VEC2 with one entry per vertex"),
                    ));
                }
                Some(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
            }
            None => None,
        });
    }
    if uvs.iter().all(Option::is_none) {
        return Err(src
            .error(path, format!("mesh {} has no {uv_name} to lay the mask out in", mesh_label(model)))
            .hint("choose another UV set with `uv:` or use an attribute mask"));
    }
    let size = mask.size.as_ref().map_or(recipe::DEFAULT_TEXTURE_SIZE, |s| s.value);
    let bake_options = crate::bake::BakeOptions {
        width: size,
        height: size,
        gutter: mask.gutter.unwrap_or(recipe::DEFAULT_GUTTER),
        ..Default::default()
    };
    let mut channels = Vec::new();
    for (label, weights) in chosen {
        let values: Vec<Vec<f32>> = (0..model.primitives().len()).map(|p| model.to_vertices(p, weights)).collect();
        let prims: Vec<crate::bake::UvPrimitive<'_>> = model
            .primitives()
            .iter()
            .enumerate()
            .filter_map(|(p, prim)| {
                uvs[p].as_ref().map(|uv| crate::bake::UvPrimitive {
                    uvs: uv,
                    triangles: &prim.triangles,
                    values: &values[p],
                })
            })
            .collect();
        let baked = crate::bake::bake(&prims, &bake_options)?;
        applied.warnings.extend(baked.warnings(&format!("{}/{label}", planned.name)));
        channels.push(baked);
    }
    let bits = mask.bits.map_or(8, |b| b.bits());
    let png = if channels.len() == 1 {
        crate::bake::encode_png_grey(&channels[0], bits)?
    } else {
        crate::bake::encode_png_rgba(&channels.iter().collect::<Vec<_>>(), bits)?
    };
    let labels: Vec<&str> = chosen.iter().map(|(l, _)| l.as_str()).collect();
    if mask.embed {
        let view = asset.append_buffer_view(&png, None, None);
        let image = asset.push("images", serde_json::json!({"name": format!("mask {}/{}", planned.name, labels.join("+")), "bufferView": view, "mimeType": "image/png"}));
        let texture = asset.push("textures", serde_json::json!({"source": image}));
        let m = &mut asset.json_mut()["meshes"][planned.mesh];
        if !m.get("extras").is_some_and(Value::is_object) {
            m["extras"] = serde_json::json!({});
        }
        let masks =
            m["extras"].as_object_mut().map(|e| e.entry("morphmixMasks").or_insert_with(|| serde_json::json!({})));
        if let Some(Value::Object(masks)) = masks {
            for (channel, label) in labels.iter().enumerate() {
                masks.insert(
                    format!("{}/{label}", planned.name),
                    serde_json::json!({"texture": texture, "channel": channel}),
                );
            }
        }
    } else {
        let rel = std::path::PathBuf::from(&path.value);
        if crate::gltf::uri::escapes(&rel) {
            return Err(src.error(path, "mask texture paths are relative to the output and stay inside its folder"));
        }
        applied.files.push((rel, png));
    }
    Ok(())
}

/// Plans and applies a recipe; returns the report and all warnings.
pub fn build(
    asset: &mut Asset,
    src: RecipeSource<'_>,
    textures: &Textures,
    options: &BuildOptions,
) -> Result<BuildReport> {
    let (report, _) = build_with_files(asset, src, textures, options)?;
    Ok(report)
}

/// Like [`build`], also returning the mask textures to write beside the output.
pub fn build_with_files(
    asset: &mut Asset,
    src: RecipeSource<'_>,
    textures: &Textures,
    options: &BuildOptions,
) -> Result<(BuildReport, Vec<MaskFile>)> {
    let plan = plan(asset, src, textures)?;
    let applied = apply(asset, &plan, src, options)?;
    let mut report = plan.report;
    report.warnings.extend(applied.warnings);
    Ok((report, applied.files))
}

/// One file-to-file build, as `morphmix build` runs it: reads the recipe (and its
/// mask textures) and the asset, builds, and saves to `output`.
pub fn build_file(
    recipe_path: &Path,
    input: &Path,
    output: &Path,
    options: &BuildOptions,
    save: &crate::gltf::SaveOptions,
) -> Result<BuildReport> {
    let recipe = crate::io::read_recipe(recipe_path)?;
    let textures = crate::io::load_textures(&recipe, recipe_path.parent().unwrap_or(Path::new(".")))?;
    let mut asset = Asset::load(input, &crate::gltf::LoadOptions::default())?;
    let name = recipe_path.to_string_lossy();
    let (report, files) =
        build_with_files(&mut asset, RecipeSource { recipe: &recipe, name: &name }, &textures, options)
            .map_err(|e| e.in_file(input))?;
    crate::gltf::save_with_files(&asset, output, &files, save)?;
    Ok(report)
}
