//! Recipe → new targets: the pipeline that ties select, falloff and compose together, and
//! writes the results through [`crate::write`].
//!
//! [`plan`] computes everything (selections, falloff weights, composite deltas, the
//! per-region report) without touching the asset; [`apply`] appends the planned
//! targets and masks; [`build`] does both. `check` is `plan` plus its report. The plan
//! carries what it resolved — each target's base and region expressions, strengths,
//! overlap rule and weights — so that nothing after it (preview, masks, write) goes back
//! to the recipe. Recipe types become model types in [`resolve`] only.
//!
//! Recipe entries are planned in parallel and collected in recipe order, and the falloff
//! merges its parallel work deterministically, so output bytes do not depend on thread
//! count.

mod masks;
mod report;
mod resolve;
mod splits;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::compose::{self, Blend, Overlap, PrimitiveDeltas, RegionMix};
use crate::error::{Error, Result, Warning};
use crate::face::Face;
use crate::falloff::{self, RegionFalloff, RingRule};
use crate::gltf::Asset;
use crate::mesh::{diameter, mesh_indices, DecodeNeeds, Expression, MeshModel, TargetAttributes, TargetIndex};
use crate::recipe::{Located, Recipe};
use crate::select::{self, Placement, SelectContext, Textures};
use crate::timings::{self, Phase};
use crate::vrm;
use crate::write::{self, NewTarget, SparseMode, WriteOptions};

pub use report::{render_text, BuildReport, MaterialCount, RegionReport, Renamed, TargetReport, LEGEND};
pub use resolve::{falloff_params, overlap};
pub use splits::{PlannedSplit, SplitReport};

/// Options of a build.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// Sparse or dense target accessors.
    pub sparse: SparseMode,
    /// Replace targets whose name already exists instead of failing.
    pub replace: bool,
    /// Also write every region's weights as `_MASK_<TARGET>_<REGION>` float attributes.
    pub emit_weights: bool,
    /// Write only the masks, not the new targets (`morphmix mask`).
    pub masks_only: bool,
    /// Leave the report's quality figures (each region's `affected`, `seam`,
    /// `reach_half` and `reach_any`) at zero instead of measuring them: for a caller
    /// that does not show them, as `build` without `-v` or `--json`.
    pub skip_quality: bool,
    /// The most memory the new targets may take, in bytes, as estimated from the recipe
    /// and the meshes before any is made ([`DEFAULT_MAX_MEMORY`] by default): past it
    /// the build fails with the estimate instead of running out of memory.
    pub max_memory: u64,
}

/// The default [`BuildOptions::max_memory`]: 2 GiB, hundreds of ARKit sets on a
/// 50k-vertex head, and well inside what a build machine or a CI job has.
pub const DEFAULT_MAX_MEMORY: u64 = 2 << 30;

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            sparse: SparseMode::default(),
            replace: false,
            emit_weights: false,
            masks_only: false,
            skip_quality: false,
            max_memory: DEFAULT_MAX_MEMORY,
        }
    }
}

/// A mask texture to write beside the output: (path relative to the output's folder,
/// PNG bytes).
pub type MaskFile = (PathBuf, Vec<u8>);

/// What [`apply`] did beyond editing the asset.
#[derive(Debug, Clone, Default)]
pub struct Applied {
    /// Things worth telling the user.
    pub warnings: Vec<Warning>,
    /// Mask textures to write beside the output.
    pub files: Vec<MaskFile>,
    /// The VRM expressions written or updated.
    pub vrm_expressions: Vec<vrm::RegisteredExpression>,
}

/// The recipe with the name it is reported under (its path).
#[derive(Debug, Clone, Copy)]
pub struct RecipeSource<'a> {
    /// The parsed recipe.
    pub recipe: &'a Recipe,
    /// Its file name, for error positions.
    pub name: &'a str,
}

/// One region of a planned target, resolved on its mesh.
#[derive(Debug, Clone)]
pub struct PlannedRegion {
    /// The region's label (its name, or `region<i>` for an inline selector).
    pub label: String,
    /// The expression the region morphs toward.
    pub target: Expression,
    /// The expression as the recipe wrote it (for titles and reports).
    pub target_label: String,
    /// Strength s_r.
    pub strength: f32,
    /// Whether the target replaces the base or adds to it.
    pub blend: Blend,
    /// The refined falloff weight per node (before the overlap rule and strength).
    pub weights: Vec<f32>,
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
    /// The base expression E0.
    pub base: Expression,
    /// The base as the recipe wrote it.
    pub base_label: String,
    /// How the regions' weights combine where they overlap.
    pub overlap: Overlap,
    /// The regions, in recipe order.
    pub regions: Vec<PlannedRegion>,
    /// Deltas per primitive.
    pub deltas: Vec<PrimitiveDeltas>,
    /// How the target is registered as a VRM expression on VRM assets (`None`: not).
    pub vrm: Option<vrm::Registration>,
}

impl PlannedTarget {
    /// The regions as [`compose`] takes them, with other weights per region (for a hard
    /// mask, say) or their own.
    pub fn mixes<'a>(&'a self, weights: &'a [Vec<f32>]) -> Vec<RegionMix<'a>> {
        self.regions
            .iter()
            .zip(weights)
            .map(|(r, w)| RegionMix { target: &r.target, strength: r.strength, weights: w, blend: r.blend })
            .collect()
    }
}

/// The result of [`plan`].
#[derive(Debug, Clone)]
pub struct Plan {
    /// Targets in recipe order, then mesh order.
    pub targets: Vec<PlannedTarget>,
    /// Halves of split targets, appended after `targets` on each mesh (see
    /// `splits.rs` for the order).
    pub splits: Vec<PlannedSplit>,
    /// The report.
    pub report: BuildReport,
    models: HashMap<usize, Arc<MeshModel>>,
    faces: HashMap<usize, Arc<Face>>,
    placements: HashMap<usize, Placement>,
    facing: glam::Mat4,
}

impl Plan {
    /// The mesh model a target was planned on.
    pub fn model(&self, mesh: usize) -> Option<&MeshModel> {
        self.models.get(&mesh).map(|m| m.as_ref())
    }

    /// The face of a mesh, when the recipe needed it (presets, `space: face`, splits).
    pub fn face(&self, mesh: usize) -> Option<&Face> {
        self.faces.get(&mesh).map(|f| f.as_ref())
    }

    /// Where the scene places a planned mesh: the world matrix of the first node that
    /// shows it (depth-first through the default scene, as `space: scene` reads it), or
    /// a skinned mesh's rest pose. A preview of several meshes draws them so.
    pub fn placement(&self, mesh: usize) -> Option<&Placement> {
        self.placements.get(&mesh)
    }

    /// The turn that brings the asset's front to +Z ([`select::facing_turn`]): a preview
    /// looks at the character's face from "front" whichever way its format faces.
    pub fn facing(&self) -> glam::Mat4 {
        self.facing
    }
}

/// Mesh models and diameters that builds of one loaded asset share (a batch's jobs on
/// the same file): a model per mesh and decoded set (with the warnings its decoding met),
/// and D per mesh and base expression. All of it is a pure function of the asset, so a
/// build writes the same bytes with a shared cache as with a fresh one; only a cache
/// used with one asset is meaningful.
#[derive(Debug, Default)]
pub struct ModelCache {
    models: Mutex<ModelMap>,
    diameters: Mutex<HashMap<BaseKey, f32>>,
}

type ModelMap = HashMap<(usize, DecodeNeeds), (Arc<MeshModel>, Vec<Warning>)>;

impl ModelCache {
    /// The model of mesh `m` decoded as `needs` asks, built on first use.
    fn model(
        &self,
        asset: &Asset,
        m: usize,
        needs: DecodeNeeds,
        warnings: &mut Vec<Warning>,
    ) -> Result<Arc<MeshModel>> {
        let key = (m, needs);
        if let Some((model, met)) = self.models.lock().ok().and_then(|map| map.get(&key).cloned()) {
            warnings.extend(met);
            return Ok(model);
        }
        // Built outside the lock: two jobs may build the same model at once, and either
        // result is the same.
        let mut met = Vec::new();
        let model = Arc::new(MeshModel::build_with(asset, m, &key.1, &mut met)?);
        warnings.extend(met.iter().cloned());
        if let Ok(mut map) = self.models.lock() {
            map.entry(key).or_insert_with(|| (model.clone(), met));
        }
        Ok(model)
    }
}

/// Plans every recipe target: selections, falloff, refinement and composite deltas.
///
/// Only the meshes the recipe applies to are decoded (each once, welded once), with the
/// NORMAL and TANGENT deltas of only the targets its expressions name; D is computed
/// once per mesh and base expression, however many entries share them.
pub fn plan(asset: &Asset, src: RecipeSource<'_>, textures: &Textures) -> Result<Plan> {
    plan_with(asset, src, textures, &ModelCache::default())
}

/// Like [`plan`], taking mesh models and diameters from `cache` (and adding those it
/// builds), for many recipes on one asset.
pub fn plan_with(asset: &Asset, src: RecipeSource<'_>, textures: &Textures, cache: &ModelCache) -> Result<Plan> {
    plan_within(asset, src, textures, cache, DEFAULT_MAX_MEMORY)
}

/// Like [`plan_with`], refusing a plan whose new targets would take more than
/// `max_memory` bytes (see [`BuildOptions::max_memory`]).
pub fn plan_within(
    asset: &Asset,
    src: RecipeSource<'_>,
    textures: &Textures,
    cache: &ModelCache,
    max_memory: u64,
) -> Result<Plan> {
    let (mut plan, pending, unchecked) = plan_pending(asset, src, textures, cache, max_memory)?;
    let (checked, measured) = rayon::join(|| unchecked.check(asset), || measure_quality(&pending, &plan.targets));
    checked?;
    fill_quality(&mut plan.report, measured);
    Ok(plan)
}

/// What a plan has not checked yet, whose check can wait until the output is about to
/// be committed, in mesh order: the values its models' targets hold that the plan did
/// not read, and the meshes the recipe does not touch, which are written through as
/// they are and so are checked as `copy` checks them.
struct Unchecked(Vec<UncheckedMesh>);

enum UncheckedMesh {
    Planned(Arc<MeshModel>),
    Untouched(usize),
}

impl Unchecked {
    /// Checks every model's values and every untouched mesh of `asset`; the first mesh
    /// in order to fail gives the error.
    fn check(&self, asset: &Asset) -> Result<()> {
        self.0.iter().try_for_each(|mesh| match mesh {
            UncheckedMesh::Planned(model) => model.check_values(asset),
            UncheckedMesh::Untouched(m) => crate::mesh::check_mesh(asset, *m).map(drop),
        })
    }

    /// The accessors whose declared bounds [`Unchecked::check`] compares.
    fn bounds_accessors(&self) -> Vec<usize> {
        let models = self.0.iter().filter_map(|mesh| match mesh {
            UncheckedMesh::Planned(model) => Some(model),
            UncheckedMesh::Untouched(_) => None,
        });
        models.flat_map(|model| model.bounds_checked_with_values()).collect()
    }
}

/// [`plan_with`] with the report's quality figures not yet measured, and the models'
/// values not all checked: nothing is to be written before [`Unchecked::check`] passes.
fn plan_pending(
    asset: &Asset,
    src: RecipeSource<'_>,
    textures: &Textures,
    cache: &ModelCache,
    max_memory: u64,
) -> Result<(Plan, Vec<Vec<QualityInputs>>, Unchecked)> {
    let mut warnings = Vec::new();
    let indices: HashMap<usize, TargetIndex> =
        (0..asset.array("meshes").len()).map(|m| (m, TargetIndex::of(asset, m))).collect();
    let expressions = vrm::Expressions::read(asset);
    let entries = resolve::EntryNames::of(src.recipe);
    let meshes = resolve::meshes(&src, &entries, asset, &indices, &expressions)?;
    warnings.extend(expressions.warnings.iter().cloned());
    warnings.extend(resolve::vrm_warnings(&src, &expressions, &meshes));
    resolve::check_registrations(&src, &expressions)?;
    let mut models = HashMap::new();
    for &m in &meshes {
        // Splits halve NORMAL and TANGENT deltas too, of targets known only per mesh.
        let mut needs = if src.recipe.splits.is_empty() {
            DecodeNeeds::normals_of(resolve::composed_targets(&src, m, &indices[&m], &expressions))
        } else {
            DecodeNeeds::all()
        };
        if let Some(read) = resolve::read_targets(&src, m, &indices[&m], &expressions) {
            needs = needs.checking_first(read);
        }
        match cache.model(asset, m, needs, &mut warnings) {
            Ok(model) => models.insert(m, model),
            Err(err) => {
                // Checked in full, an earlier mesh would have failed first.
                for earlier in meshes.iter().filter_map(|m| models.get(m)) {
                    earlier.check_values(asset)?;
                }
                return Err(err);
            }
        };
    }
    let unchecked = Unchecked(
        mesh_indices(asset)
            .map(|m| {
                models.get(&m).map_or(UncheckedMesh::Untouched(m), |model| UncheckedMesh::Planned(Arc::clone(model)))
            })
            .collect(),
    );
    check_memory(&src, &meshes, &models, max_memory)?;
    match plan_models(asset, src, &entries, textures, cache, &indices, &expressions, &meshes, models, warnings) {
        Ok((plan, pending)) => Ok((plan, pending, unchecked)),
        // Checked in full before planning, a bad value would have been the error.
        Err(err) => unchecked.check(asset).and(Err(err)),
    }
}

/// An upper estimate of the bytes a plan's new targets take while they are made and
/// written, from the recipe and the decoded meshes alone: per new target on a mesh, its
/// deltas three times over (composed, carried by the model for later entries, and
/// encoded for the output) and each region's weights and target positions per node;
/// per split half, its deltas twice. `all_symmetric` counts every target of the mesh.
fn estimate_memory(src: &RecipeSource<'_>, meshes: &[usize], models: &HashMap<usize, Arc<MeshModel>>) -> u128 {
    let recipe = src.recipe;
    let mut total: u128 = 0;
    for model in meshes.iter().filter_map(|m| models.get(m)) {
        let delta_bytes: u128 = model
            .primitives()
            .iter()
            .map(|p| {
                let attributes = 1 + u128::from(p.normals.is_some()) + u128::from(p.has_tangents);
                p.n_vertices() as u128 * 12 * attributes
            })
            .sum();
        let node_bytes = model.n_nodes() as u128 * (4 + 12);
        for entry in &recipe.targets.value {
            total += 3 * delta_bytes + entry.regions.value.len() as u128 * node_bytes;
        }
        for split in &recipe.splits {
            let targets = match &split.targets.value {
                crate::recipe::SplitTargets::List(list) => list.len(),
                crate::recipe::SplitTargets::AllSymmetric => model.n_targets(),
            };
            total += targets as u128 * 2 * 2 * delta_bytes;
        }
    }
    total
}

/// Refuses a plan that [`estimate_memory`] puts above `max_memory`, before any of it is
/// made: a recipe of 20,000 targets would otherwise grow until the allocator aborts.
fn check_memory(
    src: &RecipeSource<'_>,
    meshes: &[usize],
    models: &HashMap<usize, Arc<MeshModel>>,
    max_memory: u64,
) -> Result<()> {
    let estimate = estimate_memory(src, meshes, models);
    if estimate <= u128::from(max_memory) {
        return Ok(());
    }
    let mib = |bytes: u128| bytes.div_ceil(1 << 20);
    let targets = src.recipe.targets.value.len();
    Err(Error::new(
        crate::error::ErrorKind::Failed,
        format!(
            "the recipe's {} and {} on {} would need about {} MiB of memory, more than the limit of {} MiB",
            crate::names::count(targets, "target", "targets"),
            crate::names::count(src.recipe.splits.len(), "split", "splits"),
            crate::names::count(meshes.len(), "mesh", "meshes"),
            mib(estimate),
            mib(u128::from(max_memory)),
        ),
    )
    .in_file(Path::new(src.name))
    .hint("build fewer targets per run (several recipes), or raise the limit with --max-memory BYTES"))
}

/// The rest of [`plan_pending`], on the decoded `models` of `meshes`.
#[allow(clippy::too_many_arguments)]
fn plan_models(
    asset: &Asset,
    src: RecipeSource<'_>,
    entries: &resolve::EntryNames<'_>,
    textures: &Textures,
    cache: &ModelCache,
    indices: &HashMap<usize, TargetIndex>,
    expressions: &vrm::Expressions,
    meshes: &[usize],
    mut models: HashMap<usize, Arc<MeshModel>>,
    mut warnings: Vec<Warning>,
) -> Result<(Plan, Vec<Vec<QualityInputs>>)> {
    // Malformed skin weights fail `space: scene`, which needs them; a build that does not
    // select in scene space should not fail on them, so its preview shows the node's.
    let placements: HashMap<usize, Placement> = meshes
        .iter()
        .map(|&m| {
            let placement = Placement::of(asset, &models[&m])
                .unwrap_or_else(|_| Placement::Node(select::scene_transform(asset, m)));
            (m, placement)
        })
        .collect();
    // A character of several meshes has one face: one frame and set-wide thresholds, so
    // the teeth's share of `jawOpen` is part of the mouth and the eyes have none. Its
    // meshes meet where the scene puts them: a skinned one in its rest pose.
    let turn = select::facing_turn(asset);
    let faces: HashMap<usize, Arc<Face>> = if !splits::uses_face(src.recipe) {
        HashMap::new()
    } else if meshes.len() > 1 {
        let parts: Vec<(&MeshModel, glam::Mat4)> =
            meshes.iter().map(|&m| (models[&m].as_ref(), turn * placements[&m].representative())).collect();
        meshes.iter().copied().zip(Face::build_set(&parts).into_iter().map(Arc::new)).collect()
    } else {
        meshes
            .par_iter()
            .map(|&m| (m, Arc::new(Face::build(&models[&m], turn * select::scene_transform(asset, m)))))
            .collect()
    };
    let jobs: Vec<(usize, usize)> =
        (0..src.recipe.targets.value.len()).flat_map(|e| meshes.iter().map(move |&m| (e, m))).collect();
    let diameters = diameters(&src, entries, &models, expressions, &jobs, cache);
    let plan_span = timings::span(Phase::Plan);
    // Entries that compose from targets built earlier in the recipe wait for them: each
    // level runs in parallel on models that carry the levels before it.
    let (levels, used) = (resolve::entry_levels(src.recipe, entries), resolve::used_entries(src.recipe, entries));
    let mut planned: Vec<Option<Result<Planned>>> = (0..jobs.len()).map(|_| None).collect();
    let n_levels = levels.iter().max().map_or(0, |l| l + 1);
    // The jobs of each level, in job order.
    let mut by_level: Vec<Vec<usize>> = vec![Vec::new(); n_levels];
    for (j, &(e, _)) in jobs.iter().enumerate() {
        by_level[levels[e]].push(j);
    }
    for here in &by_level {
        let results: Vec<(usize, Result<Planned>)> = here
            .par_iter()
            .map(|&j| {
                let (e, m) = jobs[j];
                let face = faces.get(&m).map(|f| f.as_ref());
                let shared = meshes.len() > 1;
                let planned =
                    plan_target(asset, &src, entries, &models[&m], face, expressions, e, textures, &diameters, shared);
                (j, planned)
            })
            .collect();
        for (j, result) in results {
            planned[j] = Some(result);
        }
        for &m in meshes {
            let built: Vec<(&str, Vec<TargetAttributes>)> = here
                .iter()
                .filter(|&&j| jobs[j].1 == m && used[jobs[j].0])
                .filter_map(|&j| match &planned[j] {
                    Some(Ok((t, _, _))) => Some((t.name.as_str(), built_target(&t.deltas))),
                    _ => None,
                })
                .collect();
            if !built.is_empty() {
                let model = models[&m].with_targets(built);
                models.insert(m, Arc::new(model));
            }
        }
    }
    let planned: Vec<Result<Planned>> = planned.into_iter().flatten().collect();
    drop(plan_span);
    let mut targets = Vec::new();
    let mut reports = Vec::new();
    let mut pending = Vec::new();
    for p in planned {
        let (t, r, regions) = p?;
        pending.push(regions);
        targets.push(t);
        reports.push(r);
    }
    if meshes.len() > 1 {
        selects_somewhere(&src, &reports)?;
    }
    let mut planned_splits = Vec::new();
    let mut split_reports = Vec::new();
    for &m in meshes {
        let Some(face) = faces.get(&m).filter(|_| !src.recipe.splits.is_empty()) else { continue };
        let elsewhere = |name: &str| {
            meshes.iter().any(|&o| o != m && !indices[&o].find(name, src.recipe.names.exact_only()).is_empty())
        };
        let (p, r, w) = splits::plan_splits(src.recipe, &models[&m], face, &elsewhere)?;
        planned_splits.extend(p);
        split_reports.extend(r);
        warnings.extend(w);
    }
    let report = BuildReport { targets: reports, splits: split_reports, warnings, vrm: Vec::new() };
    let mut plan = Plan { targets, splits: planned_splits, report, models, faces, placements, facing: turn };
    let overlaps = masks::uv_overlap_warnings(asset, &plan, src);
    plan.report.warnings.extend(overlaps);
    Ok((plan, pending))
}

/// A planned target, its report, and the quality figures left to measure.
type Planned = (PlannedTarget, TargetReport, Vec<QualityInputs>);

/// A planned target's deltas as a morph target of the mesh model.
fn built_target(deltas: &[PrimitiveDeltas]) -> Vec<TargetAttributes> {
    deltas
        .iter()
        .map(|d| TargetAttributes {
            position: Some(d.position.clone().into()),
            normal: d.normal.clone().map(Into::into),
            tangent: d.tangent.clone().map(Into::into),
        })
        .collect()
}

/// A base expression as a map key (weights by their bits, so equal keys are equal
/// expressions).
type BaseKey = (usize, Vec<(usize, u32)>);

fn base_key(mesh: usize, base: &Expression) -> BaseKey {
    (mesh, base.terms.iter().map(|&(t, w)| (t, w.to_bits())).collect())
}

/// D of every distinct (mesh, base expression) among the jobs, computed once each (in
/// parallel, unless `cache` has it) before the jobs run. A base that does not resolve is
/// left out; its job reports the error in job order.
fn diameters(
    src: &RecipeSource<'_>,
    entries: &resolve::EntryNames<'_>,
    models: &HashMap<usize, Arc<MeshModel>>,
    vrm: &vrm::Expressions,
    jobs: &[(usize, usize)],
    cache: &ModelCache,
) -> HashMap<BaseKey, f32> {
    let _span = timings::span(Phase::Diameter);
    let known = cache.diameters.lock().map(|d| d.clone()).unwrap_or_default();
    let mut found = HashMap::new();
    let mut bases: Vec<(BaseKey, usize, Expression)> = Vec::new();
    let mut queued: HashSet<BaseKey> = HashSet::new();
    for &(e, m) in jobs {
        if let Ok(base) = resolve::expression(src, entries, &models[&m], vrm, &src.recipe.targets.value[e].base) {
            let key = base_key(m, &base);
            if base.terms.is_empty() {
                // Measured with the mesh model.
                found.insert(key, models[&m].neutral_diameter());
            } else if let Some(&d) = known.get(&key) {
                found.insert(key, d);
            } else if queued.insert(key.clone()) {
                bases.push((key, m, base));
            }
        }
    }
    let computed: Vec<(BaseKey, f32)> = bases
        .into_par_iter()
        .map(|(key, m, base)| (key, diameter(&models[&m].shared_expression_positions(&base))))
        .collect();
    if let Ok(mut d) = cache.diameters.lock() {
        d.extend(computed.iter().cloned());
    }
    found.extend(computed);
    found
}

/// Fails on the first region (in recipe order) that selects no node on any of the
/// meshes planned; on some of them only, [`plan_target`] has left a note.
fn selects_somewhere(src: &RecipeSource<'_>, reports: &[TargetReport]) -> Result<()> {
    let mut by_entry: Vec<Vec<&TargetReport>> = vec![Vec::new(); src.recipe.targets.value.len()];
    for t in reports {
        if let Some(on) = by_entry.get_mut(t.entry) {
            on.push(t);
        }
    }
    for (entry, on) in src.recipe.targets.iter().zip(&by_entry) {
        for (r, region_use) in entry.regions.iter().enumerate() {
            if on.iter().all(|t| t.regions.get(r).is_some_and(|region| region.selected == 0)) {
                let meshes: Vec<String> = on.iter().map(|t| t.mesh_label()).collect();
                return Err(src
                    .error(
                        &region_use.region,
                        format!(
                            "region {:?} of target {:?} selects no vertex of any of its {} meshes ({})",
                            region_use.label(r),
                            entry.name.value,
                            meshes.len(),
                            meshes.join(", ")
                        ),
                    )
                    .hint(
                        "check the selector's coordinates against `morphmix inspect` (positions are in mesh \
                         space unless `space: scene`)",
                    ));
            }
        }
    }
    Ok(())
}

fn all_finite(values: &[glam::Vec3]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// The error for recipe numbers that scale an asset's displacements past what its
/// 32-bit floats hold (each number fits, their product does not): at the field whose
/// numbers did it, `what`.
fn overflow<T>(src: &RecipeSource<'_>, at: &Located<T>, what: &str, model: &MeshModel) -> Error {
    src.error(at, format!("{what} moves the vertices of mesh {} beyond the range of 32-bit floats", model.label()))
        .hint("use smaller weights and strengths: 1 is all the way to a target, a little above 1 exaggerates it")
}

/// Plans recipe entry `e` on `model`. With `shared` (the recipe applies to several
/// meshes) a region that selects nothing here is a note, not an error: a character's
/// eyes need not have a mouth.
#[allow(clippy::too_many_arguments)]
fn plan_target(
    asset: &Asset,
    src: &RecipeSource<'_>,
    entries: &resolve::EntryNames<'_>,
    model: &Arc<MeshModel>,
    face: Option<&Face>,
    vrm: &vrm::Expressions,
    e: usize,
    textures: &Textures,
    diameters: &HashMap<BaseKey, f32>,
    shared: bool,
) -> Result<Planned> {
    let recipe = src.recipe;
    let entry = &recipe.targets.value[e];
    let base = resolve::expression(src, entries, model, vrm, &entry.base)?;
    let p_in = model.shared_expression_positions(&base);
    if !all_finite(&p_in) {
        return Err(overflow(src, &entry.base, &format!("target {:?}: its `base`", entry.name.value), model));
    }
    let d = match diameters.get(&base_key(model.mesh_index(), &base)) {
        Some(&d) => d,
        None => diameter(&p_in),
    };
    let mesh = falloff::MeshScale { diameter: d, triangles: model.triangle_count() };
    let resolver = |x: &crate::recipe::Expression| {
        resolve::expression(src, entries, model, vrm, &crate::recipe::Located::new(x.clone()))
    };
    let ctx = SelectContext { asset, model, recipe, textures, resolve: &resolver, face };
    let mut regions = Vec::new();
    let mut reports = Vec::new();
    let mut pending = Vec::new();
    // How far each region's nodes travel at full weight, for the overlap warning.
    let mut travel: Vec<Vec<f32>> = Vec::new();
    // Every name first, so that a misspelt target is reported before a selection that
    // selects nothing.
    let mut targets = Vec::new();
    for region_use in &entry.regions.value {
        targets.push(resolve::expression(src, entries, model, vrm, &region_use.target)?);
    }
    for ((r, region_use), target) in entry.regions.value.iter().enumerate().zip(targets) {
        let label = region_use.label(r).into_owned();
        let selector = recipe
            .selector_of(region_use)
            .ok_or_else(|| src.error(&region_use.region, format!("region {label:?} is not defined")))?;
        let selected = select::select(&ctx, selector).map_err(|err| resolve::locate(src, &region_use.region, err))?;
        let n_selected = selected.iter().filter(|&&s| s).count();
        let mut region_warnings = Vec::new();
        if n_selected == 0 && shared {
            region_warnings.push(Warning::note(
                format!("{}/{}", entry.name.value, label),
                format!("selects no vertex of mesh {}, so the target leaves that mesh as it is", model.label()),
            ));
        } else if n_selected == 0 {
            return Err(src.error(&region_use.region, format!("region {label:?} of target {:?} selects no vertex of mesh {}", entry.name.value, model.label()))
                .hint("check the selector's coordinates against `morphmix inspect` (positions are in mesh space unless `space: scene`)"));
        }
        let blend = resolve::blend(recipe.blend_for(region_use));
        // Under `add` the region travels by its target's own delta on top of the base, so
        // eq. 6's d and the refinement compare the base with base + that delta.
        let p_t = match blend {
            Blend::Replace => model.shared_expression_positions(&target),
            Blend::Add => model.shared_expression_positions(&base.plus(&target)),
        };
        if !all_finite(&p_t) {
            let what = format!("target {:?}, region {label:?}: its `target`", entry.name.value);
            return Err(overflow(src, &region_use.target, &what, model));
        }
        let params = falloff_params(&recipe.falloff_for(region_use))
            .map_err(|err| src.error(&region_use.region, err.to_string()).caused_by(err))?;
        let result = falloff::region_falloff(model.graph(), &p_in, &p_t, &selected, mesh, &params);
        let place = format!("{}/{}", entry.name.value, label);
        region_warnings.extend(region_warnings_of(&place, &result, &params, n_selected == model.n_nodes(), d));
        let by_material = selected_by_material(asset, model, &selected);
        reports.push(region_report(
            by_material,
            &label,
            region_use.target.value.to_string(),
            &selected,
            &result,
            region_warnings,
        ));
        if entry.regions.value.len() > 1 {
            travel.push(p_in.iter().zip(p_t.iter()).map(|(a, b)| a.distance(*b)).collect());
        }
        pending.push(QualityInputs { model: Arc::clone(model), p_in: Arc::clone(&p_in), p_t, selected });
        regions.push(PlannedRegion {
            label,
            target,
            target_label: region_use.target.value.to_string(),
            strength: recipe.strength_for(region_use) as f32,
            blend,
            weights: result.into_weights(),
        });
    }
    let overlap = overlap(recipe.overlap_for(entry));
    if overlap == Overlap::Normalize && regions.len() > 1 {
        let weights: Vec<&[f32]> = regions.iter().map(|r| r.weights.as_slice()).collect();
        let effective = compose::overlap_weights(&weights, model.n_nodes(), overlap);
        for (r, report) in reports.iter_mut().enumerate() {
            if let Some(w) = normalize_warning(&entry.name.value, &regions[r], &effective[r], &travel[r], d) {
                report.warnings.push(w);
            }
        }
    }
    let deltas = compose::compose(model, &base, &planned_mixes(&regions), overlap);
    let finite = |d: &PrimitiveDeltas| {
        all_finite(&d.position)
            && d.normal.as_deref().is_none_or(all_finite)
            && d.tangent.as_deref().is_none_or(all_finite)
    };
    if !deltas.iter().all(finite) {
        let what = format!("target {:?}: its regions' `strength` times their targets", entry.name.value);
        return Err(overflow(src, &entry.name, &what, model));
    }
    let mut target_warnings = Vec::new();
    let selects = reports.iter().any(|r| r.selected > 0);
    if selects && deltas.iter().all(|p| p.position.iter().all(|d| *d == glam::Vec3::ZERO)) {
        target_warnings.push(Warning::new(
            entry.name.value.clone(),
            format!(
                "moves no vertex of mesh {}: the expressions it composes are equal where its regions reach \
                 (an empty target in the asset?), so it is written as an all-zero target",
                model.label()
            ),
        ));
    }
    let report = TargetReport {
        entry: e,
        name: entry.name.value.clone(),
        mesh: model.mesh_index(),
        mesh_name: model.name().map(str::to_owned),
        base: entry.base.value.to_string(),
        diameter: d,
        sigma: mesh.sigma(),
        renamed: resolve::renamed(src, model, entry)
            .into_iter()
            .map(|(written, asset)| Renamed { written, asset })
            .collect(),
        regions: reports,
        warnings: target_warnings,
    };
    let planned = PlannedTarget {
        entry: e,
        mesh: model.mesh_index(),
        name: entry.name.value.clone(),
        base,
        base_label: entry.base.value.to_string(),
        overlap,
        regions,
        deltas,
        vrm: resolve::registration(entry),
    };
    Ok((planned, report, pending))
}

/// What one region's quality figures (seam, reach, affected nodes: the report's, which
/// nothing written depends on) are measured from. Planning leaves them, per target and
/// region, to [`measure_quality`]; a build measures them while its output is written.
struct QualityInputs {
    model: Arc<MeshModel>,
    p_in: Arc<Vec<glam::Vec3>>,
    p_t: Arc<Vec<glam::Vec3>>,
    selected: Vec<bool>,
}

/// The quality of every region of every target (targets in parallel, as planned).
fn measure_quality(pending: &[Vec<QualityInputs>], targets: &[PlannedTarget]) -> Vec<Vec<falloff::Quality>> {
    pending
        .par_iter()
        .zip(targets)
        .map(|(regions, target)| {
            regions
                .iter()
                .zip(&target.regions)
                .map(|(q, r)| falloff::region_quality(q.model.graph(), &q.p_in, &q.p_t, &q.selected, &r.weights))
                .collect()
        })
        .collect()
}

/// Writes measured qualities into the report's regions.
fn fill_quality(report: &mut BuildReport, measured: Vec<Vec<falloff::Quality>>) {
    for (target, qualities) in report.targets.iter_mut().zip(measured) {
        for (r, quality) in target.regions.iter_mut().zip(qualities) {
            r.affected = quality.touched;
            r.seam = quality.seam;
            r.reach_half = quality.reach_half;
            r.reach_any = quality.reach_any;
        }
    }
}

/// The regions as [`compose`] takes them, with their own weights.
fn planned_mixes(regions: &[PlannedRegion]) -> Vec<RegionMix<'_>> {
    regions
        .iter()
        .map(|r| RegionMix { target: &r.target, strength: r.strength, weights: &r.weights, blend: r.blend })
        .collect()
}

/// `check` warns when normalisation takes at least this share of D off a region's
/// movement at some node: a loss that shows.
const NORMALIZE_LOSS_OF_D: f32 = 0.01;

/// A warning when `overlap: normalize` scales down a region that moves a lot where other
/// regions overlap it (a jaw region averaged with a smile region closes the jaw there),
/// pointing at `blend: add`. `effective` is the region's weight after the overlap rule,
/// `travel` how far each node moves at full weight, both per node.
fn normalize_warning(
    target: &str,
    region: &PlannedRegion,
    effective: &[f32],
    travel: &[f32],
    diameter: f32,
) -> Option<Warning> {
    let (mut total, mut lost, mut largest) = (0.0f64, 0.0f64, (0.0f32, 0.0f32));
    for ((&w, &e), &t) in region.weights.iter().zip(effective).zip(travel) {
        total += f64::from(w * t);
        lost += f64::from((w - e) * t);
        if (w - e) * t > largest.0 {
            largest = ((w - e) * t, t);
        }
    }
    let (loss, there) = largest;
    (loss > 0.0 && loss >= NORMALIZE_LOSS_OF_D * diameter).then(|| {
        Warning::new(
            format!("{target}/{}", region.label),
            format!(
                "overlap: normalize scales this region down where other regions overlap it: one node moves {loss:.4} \
                 less ({:.0} % of its {there:.4}), the region {:.0} % less in all; to layer shapes rather than \
                 average them, make one the `base` and give the others `blend: add`, or set `overlap: add`",
                100.0 * loss / there,
                100.0 * lost / total
            ),
        )
    })
}

/// What is worth telling about one region's falloff.
fn region_warnings_of(
    place: &str,
    result: &RegionFalloff,
    params: &falloff::FalloffParams,
    covers_mesh: bool,
    diameter: f32,
) -> Vec<Warning> {
    let mut warnings = Vec::new();
    if covers_mesh {
        warnings.push(Warning::new(
            place,
            "the region covers the whole mesh: there is no border, so the result is the target itself",
        ));
    }
    if result.max_rings_hit() > 0 {
        warnings.push(Warning::new(
            place,
            format!(
                "{} border nodes were capped at max_rings = {}; raise max_rings or lower scale",
                result.max_rings_hit(),
                params.max_rings
            ),
        ));
    }
    if params.rings == RingRule::PaperLiteral && !(10.0..=1000.0).contains(&diameter) {
        warnings.push(Warning::new(place, format!("rings: paper-literal assumes D ≈ 100 model units but D = {diameter}; the falloff will over- or under-grow (use rings: paper)")));
    }
    warnings
}

fn region_report(
    selected_by_material: Vec<MaterialCount>,
    label: &str,
    target: String,
    selected: &[bool],
    result: &RegionFalloff,
    warnings: Vec<Warning>,
) -> RegionReport {
    let stats = result.ring_count_stats();
    RegionReport {
        region: label.to_owned(),
        target,
        selected: selected.iter().filter(|&&s| s).count(),
        selected_by_material,
        border: result.border().len(),
        rings_min: stats.map_or(0, |s| s.min),
        rings_median: stats.map_or(0, |s| s.median),
        rings_max: stats.map_or(0, |s| s.max),
        // Measured later, with the rest of the quality figures (`fill_quality`).
        affected: 0,
        lowered: result.n_lowered(),
        energy: result.energy(),
        energy_unrefined: result.energy_unrefined(),
        seam: 0.0,
        reach_half: 0.0,
        reach_any: 0.0,
        warnings,
    }
}

/// How many selected nodes lie on each material (by the primitive of the node's first
/// vertex), most first: `check` says when a "mouth" selection is mostly teeth.
fn selected_by_material(asset: &Asset, model: &MeshModel, selected: &[bool]) -> Vec<MaterialCount> {
    let mut counts: std::collections::BTreeMap<Option<usize>, usize> = Default::default();
    for (&(p, _), _) in model.node_first_vertex().iter().zip(selected).filter(|(_, &s)| s) {
        *counts.entry(model.primitives()[p as usize].material).or_default() += 1;
    }
    let materials = asset.array("materials");
    let mut out: Vec<MaterialCount> = counts
        .into_iter()
        .map(|(material, nodes)| MaterialCount {
            material,
            name: material
                .and_then(|m| materials.get(m))
                .and_then(|m| m.get("name"))
                .and_then(serde_json::Value::as_str)
                .map(str::to_owned),
            nodes,
        })
        .collect();
    out.sort_by_key(|m| (std::cmp::Reverse(m.nodes), m.material.is_none(), m.material));
    out
}

/// Appends the planned targets (unless `masks_only`) and the masks the recipe or options
/// ask for. Texture masks that are not embedded come back in [`Applied::files`].
pub fn apply(asset: &mut Asset, plan: &Plan, src: RecipeSource<'_>, options: &BuildOptions) -> Result<Applied> {
    let _encode = timings::span(Phase::Encode);
    let mut applied = Applied::default();
    if !options.masks_only {
        let mut meshes: Vec<usize> =
            plan.targets.iter().map(|t| t.mesh).chain(plan.splits.iter().map(|s| s.mesh)).collect();
        meshes.sort_unstable();
        meshes.dedup();
        let write_options = WriteOptions { sparse: options.sparse, replace: options.replace };
        // (mesh, target index) per planned target, for the VRM registrations.
        let mut written: Vec<(usize, usize)> = vec![(0, 0); plan.targets.len()];
        for &m in &meshes {
            let on_mesh: Vec<usize> = (0..plan.targets.len()).filter(|&t| plan.targets[t].mesh == m).collect();
            let mut new: Vec<NewTarget> = on_mesh
                .iter()
                .map(|&t| NewTarget { name: plan.targets[t].name.clone(), primitives: &plan.targets[t].deltas })
                .collect();
            new.extend(
                plan.splits
                    .iter()
                    .filter(|s| s.mesh == m)
                    .map(|s| NewTarget { name: s.name.clone(), primitives: &s.deltas }),
            );
            let summary =
                write::append_targets(asset, m, &new, write_options).map_err(|e| e.in_file(Path::new(src.name)))?;
            applied.warnings.extend(summary.warnings);
            for (&t, &index) in on_mesh.iter().zip(&summary.target_indices) {
                written[t] = (m, index);
            }
        }
        register_vrm(asset, plan, &written, options, &mut applied)?;
    }
    masks::write_masks(asset, plan, src, options, &mut applied)?;
    Ok(applied)
}

/// Registers the planned targets as VRM expressions (docs/method.md §6), one per recipe
/// entry with binds on every mesh that got it, in recipe order.
fn register_vrm(
    asset: &mut Asset,
    plan: &Plan,
    written: &[(usize, usize)],
    options: &BuildOptions,
    applied: &mut Applied,
) -> Result<()> {
    let mut new: Vec<vrm::NewExpression<'_>> = Vec::new();
    // Planned targets come in recipe order, then mesh order, and recipe names are unique.
    for (t, target) in plan.targets.iter().enumerate() {
        let Some(registration) = &target.vrm else { continue };
        match new.last_mut() {
            Some(last) if last.target == target.name => last.binds.push(written[t]),
            _ => new.push(vrm::NewExpression { target: &target.name, registration, binds: vec![written[t]] }),
        }
    }
    let registered = vrm::register(asset, &new, options.replace)?;
    applied.warnings.extend(registered.warnings);
    applied.vrm_expressions.extend(registered.written);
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
    report.vrm = applied.vrm_expressions;
    Ok((report, applied.files))
}

/// One file-to-file build, as `morphmix build` runs it: reads the recipe (and its
/// mask textures) and the asset, builds, and saves to `output`.
pub fn build_file(
    recipe_path: &Path,
    input: &Path,
    output: &Path,
    options: &BuildOptions,
    load: &crate::gltf::LoadOptions,
    save: &crate::gltf::SaveOptions,
) -> Result<BuildReport> {
    let recipe = crate::io::read_recipe(recipe_path)?;
    let textures = crate::io::load_textures_with(&recipe, recipe_path.parent().unwrap_or(Path::new(".")), load)
        .map_err(|e| e.in_file(recipe_path))?;
    let asset = Asset::load(input, load)?;
    build_parsed(&recipe, recipe_path, &textures, asset, input, output, options, save, &ModelCache::default())
}

/// Like [`build_file`] on an asset already loaded from `input` (a copy of it is built
/// into), sharing mesh models and diameters through `cache` with other builds of the
/// same loaded asset: a batch loads and welds each asset once, however many jobs use it.
#[allow(clippy::too_many_arguments)]
pub fn build_loaded(
    recipe_path: &Path,
    input: &Path,
    asset: &Asset,
    output: &Path,
    options: &BuildOptions,
    load: &crate::gltf::LoadOptions,
    save: &crate::gltf::SaveOptions,
    cache: &ModelCache,
) -> Result<BuildReport> {
    let recipe = crate::io::read_recipe(recipe_path)?;
    let textures = crate::io::load_textures_with(&recipe, recipe_path.parent().unwrap_or(Path::new(".")), load)
        .map_err(|e| e.in_file(recipe_path))?;
    build_parsed(&recipe, recipe_path, &textures, asset.clone(), input, output, options, save, cache)
}

#[allow(clippy::too_many_arguments)]
fn build_parsed(
    recipe: &Recipe,
    recipe_path: &Path,
    textures: &Textures,
    mut asset: Asset,
    input: &Path,
    output: &Path,
    options: &BuildOptions,
    save: &crate::gltf::SaveOptions,
    cache: &ModelCache,
) -> Result<BuildReport> {
    let name = recipe_path.to_string_lossy();
    let src = RecipeSource { recipe, name: &name };
    let mut save = save.clone();
    save.reads.extend(crate::io::recipe_files(recipe_path, recipe));
    let save = &save;
    let (plan, pending, unchecked) =
        plan_pending(&asset, src, textures, cache, options.max_memory).map_err(|e| e.in_file(input))?;
    let applied = apply(&mut asset, &plan, src, options).map_err(|e| e.in_file(input))?;
    let Plan { targets, mut report, .. } = plan;
    report.warnings.extend(applied.warnings);
    report.vrm = applied.vrm_expressions;
    report.warnings.splice(0..0, asset.load_warnings().iter().cloned());
    // The value scans compare these bounds while the bytes are in the cache, before the
    // output is committed; the save compares the rest.
    asset.bounds_checked_elsewhere(unchecked.bounds_accessors());
    // Writing is mostly the kernel's copying on one core: the report's figures are
    // measured on another meanwhile, and the values the plan did not read are checked
    // before the written files are renamed into place.
    let (saved, measured) = rayon::join(
        || {
            // The meshes the recipe does not touch are the same in the output.
            let ready = || unchecked.check(&asset).map_err(|e| e.in_file(input));
            crate::gltf::save_with_files_when(&asset, output, &applied.files, save, ready)
        },
        || (!options.skip_quality).then(|| measure_quality(&pending, &targets)),
    );
    saved?;
    if let Some(measured) = measured {
        fill_quality(&mut report, measured);
    }
    Ok(report)
}
