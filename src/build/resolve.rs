//! Recipe vocabulary → model vocabulary: the only place where recipe types become the
//! types the pipeline computes with.
//!
//! Target references become [`Expression`]s of one mesh (with "did you mean" hints and
//! the recipe position in errors; a `vrm:NAME` becomes the weighted mix of the binds the
//! VRM expression has on that mesh), falloff settings become [`FalloffParams`], overlap
//! rules and blends become [`compose::Overlap`] and [`compose::Blend`], a target's `vrm:`
//! option becomes a [`vrm::Registration`], and `mesh:` (or the targets a recipe names)
//! picks the meshes. Everything after this module — falloff, compose, write, preview —
//! sees only resolved values.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use serde_json::Value;

use super::RecipeSource;
use crate::compose;
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::falloff::{self, Curve, CurveError, CurveShape, FalloffParams, RingRule};
use crate::gltf::Asset;
use crate::mesh::{Expression, MeshModel, TargetIndex};
use crate::names::TargetMatch;
use crate::recipe::{self, Located, NameOrIndex, Selector, TargetEntry, TargetRef, VrmOverride, VrmTarget};
use crate::vrm;

impl RecipeSource<'_> {
    /// A recipe error at the position of `at` (when the parser kept one).
    pub(super) fn error<T>(&self, at: &Located<T>, message: impl Into<String>) -> Error {
        let e = Error::new(ErrorKind::Recipe, message).in_file(Path::new(self.name));
        match at.position {
            Some(p) => e.at_line_column(p.line, p.column),
            None => e,
        }
    }
}

/// Gives a selector error the recipe position of the region that raised it.
pub(super) fn locate<T>(src: &RecipeSource<'_>, at: &Located<T>, err: Error) -> Error {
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

fn target_names_of(model: &MeshModel) -> String {
    let names: Vec<String> = (0..model.n_targets()).map(|t| model.target_name(t)).collect();
    if names.is_empty() {
        "the mesh has no targets".to_owned()
    } else {
        format!("targets: {}", names.join(", "))
    }
}

/// Resolves a recipe expression on a mesh, or explains which names exist. `vrm` holds
/// the asset's VRM expressions, for `vrm:NAME` terms.
pub(super) fn expression(
    src: &RecipeSource<'_>,
    entries: &EntryNames<'_>,
    model: &MeshModel,
    vrm: &vrm::Expressions,
    expr: &Located<recipe::Expression>,
) -> Result<Expression> {
    let mut terms = Vec::new();
    for (target, weight) in expr.value.terms() {
        let index = match target {
            TargetRef::Name(name) => target_by_name(src, entries, model, expr, name)?,
            TargetRef::Index(i) if *i < model.n_targets() => *i,
            TargetRef::Index(i) => {
                return Err(src.error(
                    expr,
                    format!(
                        "target #{i} does not exist: mesh {} has {}",
                        model.label(),
                        crate::names::count(model.n_targets(), "target", "targets")
                    ),
                ))
            }
            TargetRef::Vrm(name) => {
                for (index, bind_weight) in vrm_terms(src, model, vrm, expr, name)? {
                    terms.push((index, (weight * bind_weight) as f32));
                }
                continue;
            }
        };
        terms.push((index, weight as f32));
    }
    Ok(Expression { terms })
}

/// The target `name` means on `model`: the exact name, else (unless the recipe says
/// `names: exact`) the one target with the same normalised name; an error that lists
/// the candidates when that is not one target, or the names there are.
fn target_by_name(
    src: &RecipeSource<'_>,
    entries: &EntryNames<'_>,
    model: &MeshModel,
    expr: &Located<recipe::Expression>,
    name: &str,
) -> Result<usize> {
    let quoted = |indices: &[usize]| -> Vec<String> {
        indices.iter().map(|&i| format!("{:?} (\"#{i}\")", model.target_name(i))).collect()
    };
    match model.target_match(name, src.recipe.names.exact_only()) {
        TargetMatch::Exact(found) if found.len() == 1 => Ok(found[0]),
        TargetMatch::Exact(found) => {
            let indices: Vec<String> = found.iter().map(|i| format!("\"#{i}\"")).collect();
            Err(src
                .error(
                    expr,
                    format!(
                        "mesh {} has {} targets named {name:?} ({}), so the name does not say which",
                        model.label(),
                        indices.len(),
                        indices.join(", ")
                    ),
                )
                .hint(format!("name one by its index instead: {}", indices.join(" or "))))
        }
        TargetMatch::Normalised(i) => Ok(i),
        TargetMatch::Ambiguous(found) => Err(src
            .error(
                expr,
                format!(
                    "target name {name:?} matches {} targets of mesh {} once normalised: {}",
                    found.len(),
                    model.label(),
                    quoted(&found).join(", ")
                ),
            )
            .hint(
                "write the asset's exact name or its index (`\"#3\"`), or set `names: exact` at the recipe's top level",
            )),
        TargetMatch::Missing => model.find_target(name).ok_or_else(|| {
            let names: Vec<String> = (0..model.n_targets()).map(|t| model.target_name(t)).collect();
            let later = entries.contains(name);
            let hint = match crate::names::closest_target(name, names.iter().map(String::as_str)) {
                _ if later => format!(
                    "`{name}` is built by a later entry of the recipe: an entry can use only the targets built \
                     before it, so move this entry below that one"
                ),
                Some(c) => format!("did you mean `{c}`? {}", target_names_of(model)),
                None => target_names_of(model),
            };
            src.error(expr, format!("mesh {} has no target named {name:?}", model.label())).hint(hint)
        }),
    }
}

/// The names the recipe wrote that resolved, on `model`, to a target spelt differently:
/// (as written, as the asset spells it), each once, in reading order. What `check`
/// prints, so that a normalised match is never silent.
pub(super) fn renamed(src: &RecipeSource<'_>, model: &MeshModel, entry: &TargetEntry) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut refs: Vec<&TargetRef> = entry.base.value.terms().into_iter().map(|(t, _)| t).collect();
    for r in &entry.regions.value {
        refs.extend(r.target.value.terms().into_iter().map(|(t, _)| t));
    }
    for t in refs {
        if let TargetRef::Name(name) = t {
            if let TargetMatch::Normalised(i) = model.target_match(name, src.recipe.names.exact_only()) {
                let pair = (name.clone(), model.target_name(i));
                if !out.contains(&pair) {
                    out.push(pair);
                }
            }
        }
    }
    out
}

/// The target names an entry's base and region targets write.
fn entry_names(entry: &TargetEntry) -> Vec<&str> {
    let mut refs: Vec<&TargetRef> = entry.base.value.terms().into_iter().map(|(t, _)| t).collect();
    for r in &entry.regions.value {
        refs.extend(r.target.value.terms().into_iter().map(|(t, _)| t));
    }
    refs.into_iter()
        .filter_map(|t| match t {
            TargetRef::Name(n) => Some(n.as_str()),
            _ => None,
        })
        .collect()
}

/// The recipe's entries by the name of the target each builds, in recipe order (a
/// recipe built in code may repeat a name): what refers to an entry by name finds it
/// without walking every entry, which a recipe of many entries would do per entry.
pub(super) struct EntryNames<'r>(HashMap<&'r str, Vec<usize>>);

impl<'r> EntryNames<'r> {
    pub(super) fn of(recipe: &'r recipe::Recipe) -> Self {
        let mut map: HashMap<&str, Vec<usize>> = HashMap::with_capacity(recipe.targets.value.len());
        for (e, entry) in recipe.targets.value.iter().enumerate() {
            map.entry(entry.name.value.as_str()).or_default().push(e);
        }
        EntryNames(map)
    }

    /// The entries that build a target named `name`, in recipe order.
    fn entries(&self, name: &str) -> &[usize] {
        self.0.get(name).map_or(&[], Vec::as_slice)
    }

    /// Whether an entry builds a target named `name`.
    pub(super) fn contains(&self, name: &str) -> bool {
        !self.entries(name).is_empty()
    }

    /// The first entry that builds a target named `name`.
    pub(super) fn first(&self, name: &str) -> Option<usize> {
        self.entries(name).first().copied()
    }
}

/// The earlier recipe entries whose targets entry `e` composes from (by exact name), in
/// recipe order.
fn built_from(recipe: &recipe::Recipe, entries: &EntryNames<'_>, e: usize) -> Vec<usize> {
    let mut from: Vec<usize> = entry_names(&recipe.targets.value[e])
        .into_iter()
        .flat_map(|name| entries.entries(name).iter().copied().take_while(|&j| j < e))
        .collect();
    from.sort_unstable();
    from.dedup();
    from
}

/// Per recipe entry, when it can be planned: 0 for entries that compose only from the
/// asset's targets, else one more than the latest level of the entries it builds on.
pub(super) fn entry_levels(recipe: &recipe::Recipe, entries: &EntryNames<'_>) -> Vec<usize> {
    let mut levels: Vec<usize> = Vec::with_capacity(recipe.targets.value.len());
    for e in 0..recipe.targets.value.len() {
        let level = built_from(recipe, entries, e).into_iter().map(|j| levels[j] + 1).max().unwrap_or(0);
        levels.push(level);
    }
    levels
}

/// Per recipe entry, whether a later entry composes from it.
pub(super) fn used_entries(recipe: &recipe::Recipe, entries: &EntryNames<'_>) -> Vec<bool> {
    let mut used = vec![false; recipe.targets.value.len()];
    for e in 0..used.len() {
        for j in built_from(recipe, entries, e) {
            used[j] = true;
        }
    }
    used
}

/// The targets of `index` that the recipe's expressions compose from (every entry's base
/// and region targets, by name or `#index`): the only ones whose NORMAL and TANGENT
/// deltas a build needs. Names that resolve to nothing are left to [`expression`] to
/// report.
pub(super) fn composed_targets(
    src: &RecipeSource<'_>,
    mesh: usize,
    index: &TargetIndex,
    vrm: &vrm::Expressions,
) -> Vec<usize> {
    let composed = src.recipe.targets.value.iter().flat_map(|entry| {
        std::iter::once(&entry.base.value).chain(entry.regions.value.iter().map(|r| &r.target.value))
    });
    targets_of(composed, src, mesh, index, vrm)
}

/// The targets of `index` that `expressions` name, sorted, each once.
fn targets_of<'e>(
    expressions: impl Iterator<Item = &'e recipe::Expression>,
    src: &RecipeSource<'_>,
    mesh: usize,
    index: &TargetIndex,
    vrm: &vrm::Expressions,
) -> Vec<usize> {
    let mut out = Vec::new();
    for expression in expressions {
        for (t, _) in expression.terms() {
            match t {
                TargetRef::Name(n) => out.extend(index.find(n, src.recipe.names.exact_only())),
                TargetRef::Index(i) => out.push(*i),
                TargetRef::Vrm(name) => {
                    if let Some(found) = vrm.find(name) {
                        out.extend(found.terms_on(mesh).0.into_iter().map(|(t, _)| t));
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The (target index, weight) binds of the VRM expression `name` on `model`'s mesh.
fn vrm_terms(
    src: &RecipeSource<'_>,
    model: &MeshModel,
    vrm: &vrm::Expressions,
    expr: &Located<recipe::Expression>,
    name: &str,
) -> Result<Vec<(usize, f64)>> {
    let Some(found) = vrm.find(name) else {
        if vrm.list.is_empty() {
            return Err(src.error(expr, format!("`vrm:{name}`: the asset has no VRM expressions")).hint(
                "`vrm:NAME` reads the blend shape groups of a VRM 0.x file or the expressions of a VRM 1.0 \
                       file; name a morph target instead",
            ));
        }
        let names = vrm.names();
        let list = format!("VRM expressions and presets: {}", names.join(", "));
        let hint = match crate::names::closest(name, names.iter().copied()) {
            Some(c) => format!("did you mean `vrm:{c}`? {list}"),
            None => list,
        };
        return Err(src.error(expr, format!("the asset has no VRM expression named or preset `{name}`")).hint(hint));
    };
    let (terms, _) = found.terms_on(model.mesh_index());
    if let Some(&(index, _)) = terms.iter().find(|(index, _)| *index >= model.n_targets()) {
        return Err(Error::invalid(
            &found.pointer,
            format!(
                "VRM expression `{}` binds target #{index} of mesh {}, which has {}",
                found.name,
                model.label(),
                crate::names::count(model.n_targets(), "target", "targets")
            ),
        )
        .hint("repair the expression's binds, or name the targets in the recipe instead of `vrm:`"));
    }
    Ok(terms)
}

/// Every target of mesh `mesh` whose values planning `src` may read: those its
/// expressions name (bases, region targets, `moving` selectors), or `None` (all) when it
/// uses the face frame or splits, which measure every target.
pub(super) fn read_targets(
    src: &RecipeSource<'_>,
    mesh: usize,
    index: &TargetIndex,
    vrm: &vrm::Expressions,
) -> Option<Vec<usize>> {
    if super::splits::uses_face(src.recipe) || !src.recipe.splits.is_empty() {
        return None;
    }
    Some(targets_of(recipe_expressions(src.recipe).into_iter(), src, mesh, index, vrm))
}

/// Every expression the recipe writes: bases, region targets and `moving` selectors'.
fn recipe_expressions(recipe: &recipe::Recipe) -> Vec<&recipe::Expression> {
    let mut expressions: Vec<&recipe::Expression> = Vec::new();
    let mut selectors: Vec<&Selector> = recipe.regions.iter().map(|def| &def.selector).collect();
    for entry in recipe.targets.iter() {
        expressions.push(&entry.base.value);
        for region_use in entry.regions.iter() {
            expressions.push(&region_use.target.value);
            if let recipe::RegionSource::Inline(selector) = &region_use.region.value {
                selectors.push(selector);
            }
        }
    }
    while let Some(selector) = selectors.pop() {
        if let Selector::Moving(moving) = selector {
            expressions.push(&moving.target.value);
        }
        selectors.extend(selector.children());
    }
    expressions
}

/// Every `vrm:NAME` the recipe writes (in bases, region targets and `moving` selectors),
/// each once, in reading order.
fn vrm_names(recipe: &recipe::Recipe) -> Vec<&str> {
    let mut names = Vec::new();
    let mut seen = HashSet::new();
    for expression in recipe_expressions(recipe) {
        for (target, _) in expression.terms() {
            if let TargetRef::Vrm(name) = target {
                if seen.insert(name.as_str()) {
                    names.push(name.as_str());
                }
            }
        }
    }
    names
}

/// What is worth telling about the VRM expressions a recipe uses on `meshes`: binds
/// morphmix does not carry into a new target (material colors, texture transforms) and
/// meshes an expression binds differently through different nodes.
pub(super) fn vrm_warnings(src: &RecipeSource<'_>, vrm: &vrm::Expressions, meshes: &[usize]) -> Vec<Warning> {
    let mut warnings = Vec::new();
    for name in vrm_names(src.recipe) {
        let Some(found) = vrm.find(name) else { continue };
        let (m, t) = (found.material_binds, found.texture_transform_binds);
        if m + t > 0 {
            warnings.push(Warning::new(
                &found.pointer,
                format!(
                    "`vrm:{name}` has {m} material color and {t} texture transform binds, which are not carried \
                     over: a morph target holds only the shape"
                ),
            ));
        }
        warnings.extend(meshes.iter().filter_map(|&mesh| found.terms_on(mesh).1));
    }
    warnings
}

/// Refuses, at its place in the recipe, a `vrm:` registration that cannot fit the asset's
/// VRM version (a preset VRM 0.x lacks, a VRM 1.0 custom expression named like a
/// preset). Whether a name or preset is already taken depends on `--replace`, so it is
/// checked when the targets are registered.
pub(super) fn check_registrations(src: &RecipeSource<'_>, vrm: &vrm::Expressions) -> Result<()> {
    for entry in src.recipe.targets.iter() {
        let Some(registration) = registration(entry) else { continue };
        if let Some(problem) = vrm::version_problem(vrm, &registration) {
            let at = entry.vrm.as_ref().map_or(entry.name.position, |v| v.position);
            let message = format!("target `{}`: {}", entry.name.value, problem.message);
            return Err(src.error(&Located::at((), at), message).hint(problem.hint));
        }
    }
    Ok(())
}

/// How a recipe target is registered as a VRM expression; `None` for `vrm: false`.
pub(super) fn registration(entry: &TargetEntry) -> Option<vrm::Registration> {
    let name = &entry.name.value;
    let Some(option) = &entry.vrm else { return Some(vrm::Registration::named(name.clone())) };
    let options = option.value.options()?;
    let over = |o: Option<VrmOverride>| {
        o.map(|o| match o {
            VrmOverride::None => vrm::Override::None,
            VrmOverride::Block => vrm::Override::Block,
            VrmOverride::Blend => vrm::Override::Blend,
        })
    };
    Some(vrm::Registration {
        name: options.name.as_ref().map_or_else(|| name.clone(), |n| n.value.clone()),
        preset: options.preset.as_ref().map(|p| p.value.clone()),
        is_binary: options.is_binary,
        override_blink: over(options.override_blink),
        override_look_at: over(options.override_look_at),
        override_mouth: over(options.override_mouth),
        explicit: matches!(option.value, VrmTarget::On(_)),
    })
}

/// Falloff parameters from a resolved recipe falloff. Fails only on a curve mix that
/// [`Curve::mix`] refuses (recipe validation already refuses those, so this is a second
/// line for recipes built in code).
pub fn falloff_params(f: &recipe::Falloff) -> std::result::Result<FalloffParams, CurveError> {
    let curve = match f.curve {
        recipe::Curve::Linear => Curve::pure(CurveShape::Linear),
        recipe::Curve::Sine => Curve::pure(CurveShape::Sine),
        recipe::Curve::Cosine => Curve::pure(CurveShape::Cosine),
        recipe::Curve::Smoothstep => Curve::pure(CurveShape::Smoothstep),
        recipe::Curve::Mix(m) => Curve::mix(CurveShape::ALL.into_iter().zip(m.raw().map(|x| x as f32)))?,
    };
    Ok(FalloffParams {
        rings: match f.rings {
            recipe::Rings::Paper => RingRule::Paper,
            recipe::Rings::PaperLiteral => RingRule::PaperLiteral,
            recipe::Rings::Fixed(n) => RingRule::Fixed(n),
            recipe::Rings::Geodesic => RingRule::Geodesic,
        },
        scale: f.scale as f32,
        max_rings: f.max_rings,
        curve,
        refine: match f.refine {
            recipe::Refine::Hausdorff => falloff::Refine::Hausdorff,
            recipe::Refine::HausdorffTarget => falloff::Refine::HausdorffTarget,
            recipe::Refine::None => falloff::Refine::None,
            recipe::Refine::Smooth => falloff::Refine::Smooth { gamma: f.gamma as f32 },
        },
        max_reach: f.max_reach.map(|r| match r {
            recipe::MaxReach::Model(x) => falloff::MaxReach::Model(x as f32),
            recipe::MaxReach::Relative(f) => falloff::MaxReach::OfDiameter(f as f32),
        }),
    })
}

/// The blend of a region use, in compose's terms.
pub fn blend(b: recipe::Blend) -> compose::Blend {
    match b {
        recipe::Blend::Replace => compose::Blend::Replace,
        recipe::Blend::Add => compose::Blend::Add,
    }
}

/// The overlap rule of a recipe, in compose's terms.
pub fn overlap(o: recipe::Overlap) -> compose::Overlap {
    match o {
        recipe::Overlap::Normalize => compose::Overlap::Normalize,
        recipe::Overlap::Add => compose::Overlap::Add,
        recipe::Overlap::Max => compose::Overlap::Max,
    }
}

/// The meshes a recipe applies to, in index order: `mesh:` if given, else every mesh that has all the
/// targets the recipe names (a `vrm:NAME` counts where the expression binds the mesh).
/// Decided from the document's target names alone, so that only these meshes are
/// decoded.
pub(super) fn meshes(
    src: &RecipeSource<'_>,
    entries: &EntryNames<'_>,
    asset: &Asset,
    models: &HashMap<usize, TargetIndex>,
    vrm: &vrm::Expressions,
) -> Result<Vec<usize>> {
    let recipe = src.recipe;
    if let Some(m) = &recipe.mesh {
        let meshes = asset.array("meshes");
        let mut chosen = Vec::new();
        for wanted in &m.value.meshes {
            let index = match wanted {
                NameOrIndex::Index(i) if *i < meshes.len() => Some(*i),
                NameOrIndex::Index(_) => None,
                NameOrIndex::Name(n) => {
                    meshes.iter().position(|x| x.get("name").and_then(Value::as_str) == Some(n.as_str()))
                }
            };
            let Some(index) = index else {
                let names: Vec<String> = meshes
                    .iter()
                    .enumerate()
                    .map(|(i, x)| format!("{i}: {}", x.get("name").and_then(Value::as_str).unwrap_or("(unnamed)")))
                    .collect();
                return Err(src
                    .error(m, format!("mesh {wanted} does not exist"))
                    .hint(format!("meshes: {}", names.join(", "))));
            };
            if !chosen.contains(&index) {
                chosen.push(index);
            }
        }
        chosen.sort_unstable();
        return Ok(chosen);
    }
    let mut wanted: Vec<&TargetRef> = Vec::new();
    for (e, entry) in recipe.targets.value.iter().enumerate() {
        let mut refs: Vec<&TargetRef> = entry.base.value.terms().into_iter().map(|(t, _)| t).collect();
        for r in &entry.regions.value {
            refs.extend(r.target.value.terms().into_iter().map(|(t, _)| t));
        }
        // A target built earlier in the recipe is no name the asset needs to have.
        let built = |name: &str| entries.first(name).is_some_and(|j| j < e);
        wanted.extend(refs.into_iter().filter(|t| !matches!(t, TargetRef::Name(n) if built(n))));
    }
    let has = |mesh: usize, model: &TargetIndex, t: &TargetRef| match t {
        TargetRef::Name(n) => !model.find(n, recipe.names.exact_only()).is_empty(),
        TargetRef::Index(i) => *i < model.n_targets(),
        TargetRef::Vrm(name) => vrm.find(name).is_some_and(|e| e.morph_binds.iter().any(|b| b.mesh == mesh)),
    };
    let mut chosen: Vec<usize> = models
        .iter()
        .filter(|(&i, m)| m.n_targets() > 0 && wanted.iter().all(|t| has(i, m, t)))
        .map(|(&i, _)| i)
        .collect();
    chosen.sort_unstable();
    if chosen.is_empty() {
        // Take the mesh that has most of the names, so that resolving them later reports
        // the first unknown one at its line and column, with a "did you mean".
        let best = models
            .iter()
            .filter(|(_, m)| m.n_targets() > 0)
            .map(|(&i, m)| (wanted.iter().filter(|t| has(i, m, t)).count(), std::cmp::Reverse(i)))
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
