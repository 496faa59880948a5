//! Recipe vocabulary → model vocabulary: the only place where recipe types become the
//! types the pipeline computes with.
//!
//! Target references become [`Expression`]s of one mesh (with "did you mean" hints and
//! the recipe position in errors), falloff settings become [`FalloffParams`], overlap
//! rules and blends become [`compose::Overlap`] and [`compose::Blend`], and `mesh:` (or the targets a recipe names) picks the
//! meshes. Everything after this module — falloff, compose, write, preview — sees only
//! resolved values.

use std::collections::HashMap;
use std::path::Path;

use serde_json::Value;

use super::RecipeSource;
use crate::compose;
use crate::error::{Error, ErrorKind, Result};
use crate::falloff::{self, Curve, CurveError, CurveShape, FalloffParams, RingRule};
use crate::gltf::Asset;
use crate::mesh::{Expression, MeshModel, TargetIndex};
use crate::recipe::{self, Located, NameOrIndex, TargetRef};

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

/// Resolves a recipe expression on a mesh, or explains which names exist.
pub(super) fn expression(
    src: &RecipeSource<'_>,
    model: &MeshModel,
    expr: &Located<recipe::Expression>,
) -> Result<Expression> {
    let mut terms = Vec::new();
    for (target, weight) in expr.value.terms() {
        let index = match target {
            TargetRef::Name(name) if model.targets_named(name).len() > 1 => {
                let indices: Vec<String> = model.targets_named(name).iter().map(|i| format!("\"#{i}\"")).collect();
                return Err(src
                    .error(
                        expr,
                        format!(
                            "mesh {} has {} targets named {name:?} ({}), so the name does not say which",
                            model.label(),
                            indices.len(),
                            indices.join(", ")
                        ),
                    )
                    .hint(format!("name one by its index instead: {}", indices.join(" or "))));
            }
            TargetRef::Name(name) => model.find_target(name).ok_or_else(|| {
                let names: Vec<String> = (0..model.n_targets()).map(|t| model.target_name(t)).collect();
                let hint = match crate::names::closest(name, names.iter().map(String::as_str)) {
                    Some(c) => format!("did you mean `{c}`? {}", target_names_of(model)),
                    None => target_names_of(model),
                };
                src.error(expr, format!("mesh {} has no target named {name:?}", model.label())).hint(hint)
            })?,
            TargetRef::Index(i) if *i < model.n_targets() => *i,
            TargetRef::Index(i) => {
                return Err(src.error(
                    expr,
                    format!("target #{i} does not exist: mesh {} has {} targets", model.label(), model.n_targets()),
                ))
            }
        };
        terms.push((index, weight as f32));
    }
    Ok(Expression { terms })
}

/// The targets of `index` that the recipe's expressions compose from (every entry's base
/// and region targets, by name or `#index`): the only ones whose NORMAL and TANGENT
/// deltas a build needs. Names that resolve to nothing are left to [`expression`] to
/// report.
pub(super) fn composed_targets(src: &RecipeSource<'_>, index: &TargetIndex) -> Vec<usize> {
    let mut out = Vec::new();
    for entry in &src.recipe.targets.value {
        let mut refs: Vec<&TargetRef> = entry.base.value.terms().into_iter().map(|(t, _)| t).collect();
        for r in &entry.regions.value {
            refs.extend(r.target.value.terms().into_iter().map(|(t, _)| t));
        }
        for t in refs {
            match t {
                TargetRef::Name(n) => out.extend(index.find(n)),
                TargetRef::Index(i) => out.push(*i),
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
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

/// The meshes a recipe applies to: `mesh:` if given, else every mesh that has all the
/// targets the recipe names. Decided from the document's target names alone, so that
/// only these meshes are decoded.
pub(super) fn meshes(
    src: &RecipeSource<'_>,
    asset: &Asset,
    models: &HashMap<usize, TargetIndex>,
) -> Result<Vec<usize>> {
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
    let has = |model: &TargetIndex, t: &TargetRef| match t {
        TargetRef::Name(n) => !model.find(n).is_empty(),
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
