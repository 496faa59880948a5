//! The recipe's `splits:` planned on each mesh: which targets are cut, their halves'
//! names, weights and deltas ([`crate::face::split`]), and what was skipped.
//!
//! Split targets are appended after the recipe's `targets`, in this order: split entry,
//! then target (as listed, or the mesh's order for `all_symmetric`), then side (left,
//! right). A listed name is looked up exactly, then by its spelling-independent key
//! (`eyeBlinkLeft` finds `eyeBlink_L`); `all_symmetric` leaves out targets whose name
//! names a side (`browInnerUp_L`) and those that move one side only; the halves are named after the name as the recipe
//! writes it, so one recipe gives every asset the same names.

use serde::Serialize;

use crate::compose::PrimitiveDeltas;
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::face::{plan_split, Face, SplitParams, SplitSkip};
use crate::mesh::MeshModel;
use crate::recipe::{Recipe, Selector, Space, SplitTargets};

/// One half of a split target, planned on one mesh.
#[derive(Debug, Clone)]
pub struct PlannedSplit {
    /// Mesh index.
    pub mesh: usize,
    /// The new target's name.
    pub name: String,
    /// The glTF index of the target it halves.
    pub source: usize,
    /// 0 for the character's left half, 1 for the right.
    pub side: usize,
    /// The half's weight per node.
    pub weights: Vec<f32>,
    /// Deltas per primitive.
    pub deltas: Vec<PrimitiveDeltas>,
}

/// What `check` reports of one split target on one mesh.
#[derive(Debug, Clone, Serialize)]
pub struct SplitReport {
    /// The mesh index.
    pub mesh: usize,
    /// The target split (as the mesh names it).
    pub target: String,
    /// The halves' names, left then right; empty when skipped.
    pub halves: Vec<String>,
    /// Share of the target's movement on its smaller side.
    pub smaller_share: f32,
    /// Why it was skipped, if it was.
    pub skipped: Option<String>,
}

/// Whether the recipe needs the face of its meshes (presets, `space: face`, splits).
pub(super) fn uses_face(recipe: &Recipe) -> bool {
    let mut stack: Vec<&Selector> = recipe.regions.iter().map(|d| &d.selector).collect();
    for entry in recipe.targets.iter() {
        for use_ in entry.regions.iter() {
            if let crate::recipe::RegionSource::Inline(s) = &use_.region.value {
                stack.push(s);
            }
        }
    }
    while let Some(s) = stack.pop() {
        let face_space = match s {
            Selector::Sphere(x) => x.space == Space::Face,
            Selector::Box(x) => x.space == Space::Face,
            Selector::HalfSpace(x) => x.space == Space::Face,
            Selector::Mirror(x) => x.space == Space::Face,
            Selector::Preset(_) => true,
            _ => false,
        };
        if face_space {
            return true;
        }
        stack.extend(s.children());
    }
    !recipe.splits.is_empty()
}

/// The splits of `recipe` on one mesh, with their reports and warnings. A listed target
/// the mesh lacks is an error only when no other mesh of the build has it
/// (`has_elsewhere`).
pub(super) fn plan_splits(
    recipe: &Recipe,
    model: &MeshModel,
    face: &Face,
    has_elsewhere: &dyn Fn(&str) -> bool,
) -> Result<(Vec<PlannedSplit>, Vec<SplitReport>, Vec<Warning>)> {
    let (mut planned, mut reports, mut warnings) = (Vec::new(), Vec::new(), Vec::new());
    for (i, split) in recipe.splits.iter().enumerate() {
        let place = format!("splits[{i}]");
        let mut wanted: Vec<(String, usize)> = Vec::new();
        match &split.targets.value {
            SplitTargets::AllSymmetric => {
                for t in 0..model.n_targets() {
                    if let Some(name) = model.target_names().get(t).cloned().flatten() {
                        wanted.push((name, t));
                    }
                }
            }
            SplitTargets::List(list) => {
                for name in list {
                    let halves = face.targets_for(name);
                    let found = model.find_target(name).or_else(|| match halves.as_slice() {
                        [one] => Some(face.target_index(*one)),
                        _ => None,
                    });
                    match found {
                        Some(t) => wanted.push((name.value.clone(), t)),
                        // The asset ships the target as halves already (ICT's
                        // `browInnerUp_L`/`_R` for ARKit's `browInnerUp`): nothing to split,
                        // and a recipe written for every character says so without failing.
                        None if halves.len() == 2 => reports.push(SplitReport {
                            mesh: model.mesh_index(),
                            target: name.value.clone(),
                            halves: Vec::new(),
                            smaller_share: 0.0,
                            skipped: Some(format!(
                                "the mesh has it as halves already ({} and {})",
                                model.target_name(face.target_index(halves[0])),
                                model.target_name(face.target_index(halves[1]))
                            )),
                        }),
                        None if has_elsewhere(name) => warnings.push(Warning::new(
                            &place,
                            format!(
                                "mesh {} has no target {:?}; it is split on the meshes that have it",
                                model.label(),
                                name.value
                            ),
                        )),
                        None => {
                            return Err(Error::new(
                                ErrorKind::Recipe,
                                format!("{place}: no target named {:?} to split on mesh {}", name.value, model.label()),
                            )
                            .hint("`morphmix inspect` lists the mesh's targets"))
                        }
                    }
                }
            }
        }
        let listed = matches!(split.targets.value, SplitTargets::List(_));
        let params = SplitParams { width: split.width.value as f32 };
        for (name, t) in wanted {
            let mesh_name = model.target_name(t);
            let named_side = !listed && crate::face::names_a_side(&mesh_name);
            let halved = if named_side { Err(None) } else { plan_split(model, face, t, params).map_err(Some) };
            match halved {
                Ok(plan) => {
                    let halves = [split.name_of(&name, 0), split.name_of(&name, 1)];
                    for (side, half) in [plan.left, plan.right].into_iter().enumerate() {
                        planned.push(PlannedSplit {
                            mesh: model.mesh_index(),
                            name: halves[side].clone(),
                            source: t,
                            side,
                            weights: half.weights,
                            deltas: half.deltas,
                        });
                    }
                    reports.push(SplitReport {
                        mesh: model.mesh_index(),
                        target: mesh_name,
                        halves: halves.to_vec(),
                        smaller_share: plan.smaller_share,
                        skipped: None,
                    });
                }
                Err(skip) => {
                    let (why, share) = match skip {
                        None => ("its name says it is one side".to_owned(), 0.0),
                        Some(SplitSkip::Still) => ("it moves no vertex".to_owned(), 0.0),
                        Some(SplitSkip::OneSided(share)) => (
                            format!(
                                "it is already one-sided ({:.1} % of its movement on the other side)",
                                100.0 * share
                            ),
                            share,
                        ),
                    };
                    if listed {
                        warnings.push(Warning::new(&place, format!("{mesh_name:?} is not split: {why}")));
                    }
                    reports.push(SplitReport {
                        mesh: model.mesh_index(),
                        target: mesh_name,
                        halves: Vec::new(),
                        smaller_share: share,
                        skipped: Some(why),
                    });
                }
            }
        }
    }
    Ok((planned, reports, warnings))
}
