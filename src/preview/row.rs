//! The rows of a recipe sheet: one recipe target's panels (on one mesh in mesh space,
//! or on each mesh of a character placed in the scene, merged column by column) and a
//! split's. Everything a row needs to be drawn — positions per primitive and vertex,
//! colours, titles — is decided here; the parent module draws it.

use glam::Vec3;

use super::{
    difference_color, heading, lerp3, significant, vertex_positions, weight_color, Panel, Row, SheetOptions, Title,
    BASE_GREY, REGION_COLORS,
};
use crate::build::{Plan, PlannedSplit, PlannedTarget};
use crate::compose::{self, Blend};
use crate::error::{Error, ErrorKind, Result};
use crate::mesh::{Expression, MeshModel};
use crate::select::Placement;

/// The model of a planned mesh, and where the scene places it when the row shows
/// several meshes (`None`: mesh space).
fn part<'a>(
    plan: &'a Plan,
    mesh: usize,
    what: &str,
    assembled: bool,
) -> Result<(&'a MeshModel, Option<&'a Placement>)> {
    let missing = |of: &str| Error::new(ErrorKind::Usage, format!("{what}: the plan has no {of} of mesh {mesh}"));
    let model = plan.model(mesh).ok_or_else(|| missing("model"))?;
    let placement = if assembled { Some(plan.placement(mesh).ok_or_else(|| missing("placement"))?) } else { None };
    Ok((model, placement))
}

/// Positions per primitive and vertex moved to where `placement` puts their nodes;
/// unchanged without one.
fn placed(model: &MeshModel, placement: Option<&Placement>, positions: Vec<Vec<Vec3>>) -> Vec<Vec<Vec3>> {
    let Some(placement) = placement else { return positions };
    positions
        .into_iter()
        .zip(model.node_of_vertex())
        .map(|(prim, nodes)| prim.into_iter().zip(nodes).map(|(p, &n)| placement.place(n as usize, p)).collect())
        .collect()
}

/// The row of one recipe entry: its target on one mesh in mesh space, or on each mesh
/// of a character, every mesh placed in the scene in each panel.
pub(super) fn target_row<'a>(plan: &'a Plan, group: &[&PlannedTarget], options: &SheetOptions) -> Result<Row<'a>> {
    let assembled = group.len() > 1;
    let mut models = Vec::new();
    let mut parts = Vec::new();
    for target in group {
        let (model, placement) = part(plan, target.mesh, &format!("target {:?}", target.name), assembled)?;
        models.push(model);
        parts.push(part_panels(model, placement, target, options));
    }
    // One scale for the "moves" column of every mesh, so that their colours compare.
    let max = parts
        .iter()
        .filter_map(|(_, moved)| moved.as_ref())
        .flat_map(|m| m.distances.iter().flatten())
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0f32, f32::max);
    // Every mesh of an entry has its regions, so the columns line up; a plan that broke
    // that would draw one mesh's panel under another's title.
    if parts.iter().any(|(panels, _)| panels.len() != parts[0].0.len()) {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("target {:?}: its meshes have different regions in the plan", group[0].name),
        ));
    }
    let mut columns: Vec<Panel> = Vec::new();
    for (mut panels, moved) in parts {
        if let Some(Moves { column: c, distances }) = moved {
            panels[c].title = Title::scale("moves |P - base|", "0", &significant(max), difference_color);
            panels[c].colors = distances
                .iter()
                .map(|d| d.iter().map(|&x| difference_color(if max > 0.0 { x / max } else { 0.0 })).collect())
                .collect();
        }
        for (c, panel) in panels.into_iter().enumerate() {
            match columns.get_mut(c) {
                Some(column) => {
                    column.positions.extend(panel.positions);
                    column.colors.extend(panel.colors);
                }
                None => columns.push(panel),
            }
        }
    }
    let header = row_header(&group[0].name, &models, assembled);
    Ok(Row { header, models, panels: columns })
}

/// One mesh's panels of a target's row (see the [sheet](super) docs), placed by
/// `placement`; the "moves" panel, when asked for, comes without colours, with its
/// column and distances beside, for the row to colour on one scale.
fn part_panels(
    model: &MeshModel,
    placement: Option<&Placement>,
    target: &PlannedTarget,
    options: &SheetOptions,
) -> (Vec<Panel>, Option<Moves>) {
    let place = |positions| placed(model, placement, positions);
    let base_positions = place(vertex_positions(model, &target.base));
    let grey = |model: &MeshModel| -> Vec<Vec<[f32; 3]>> {
        model.primitives().iter().map(|p| vec![BASE_GREY; p.n_vertices()]).collect()
    };

    let mut panels = vec![Panel {
        title: Title::text(format!("base: {}", target.base_label)),
        positions: base_positions.clone(),
        colors: grey(model),
    }];
    for region in &target.regions {
        // Under `add` the region moves toward base + its target, so that is shown.
        let (shown, label) = match region.blend {
            Blend::Replace => (region.target.clone(), region.target_label.clone()),
            Blend::Add => {
                (target.base.plus(&region.target), format!("{} + {}", target.base_label, region.target_label))
            }
        };
        let mut title = format!("{} \u{2190} {label}", region.label);
        if region.strength != 1.0 {
            title.push_str(&format!(" \u{d7}{}", region.strength));
        }
        panels.push(Panel {
            title: Title::text(title),
            positions: place(vertex_positions(model, &shown)),
            colors: grey(model),
        });
    }

    let result: Vec<Vec<Vec3>> = place(
        model
            .primitives()
            .iter()
            .enumerate()
            .map(|(p, prim)| {
                let deltas = target.deltas.get(p).map_or(&[][..], |d| d.position.as_slice());
                prim.positions
                    .iter()
                    .enumerate()
                    .map(|(v, &x)| x + deltas.get(v).copied().unwrap_or(Vec3::ZERO))
                    .collect()
            })
            .collect(),
    );
    panels.push(Panel { title: Title::text("result"), positions: result.clone(), colors: grey(model) });

    let mut strongest = vec![0.0f32; model.n_nodes()];
    for region in &target.regions {
        for (s, &x) in strongest.iter_mut().zip(&region.weights) {
            // `max` drops NaN, which then shows as unselected grey.
            *s = s.max(x);
        }
    }
    let weight_colors = (0..model.primitives().len())
        .map(|p| model.to_vertices(p, &strongest).into_iter().map(weight_color).collect())
        .collect();
    panels.push(Panel {
        title: Title::scale("weights", "0", "1", weight_color),
        positions: base_positions.clone(),
        colors: weight_colors,
    });

    if options.regions {
        let mut best = vec![(0.0f32, 0usize); model.n_nodes()];
        for (r, region) in target.regions.iter().enumerate() {
            for (b, &x) in best.iter_mut().zip(&region.weights) {
                if x > b.0 {
                    *b = (x, r);
                }
            }
        }
        let node_colors: Vec<[f32; 3]> =
            best.iter().map(|&(w, r)| lerp3(BASE_GREY, REGION_COLORS[r % REGION_COLORS.len()], w)).collect();
        let colors = (0..model.primitives().len()).map(|p| model.to_vertices(p, &node_colors)).collect();
        let names: Vec<&str> = target.regions.iter().map(|r| r.label.as_str()).collect();
        panels.push(Panel {
            title: Title::text(format!("regions: {}", names.join(", "))),
            positions: base_positions.clone(),
            colors,
        });
    }

    let mut moved = None;
    if options.displacement {
        // What actually moves: the result against the base, after the overlap rule,
        // strengths and blends, on the base's shape like the weights (in the scene's
        // units when the row is placed).
        let distances =
            result.iter().zip(&base_positions).map(|(r, b)| r.iter().zip(b).map(|(p, q)| p.distance(*q)).collect());
        moved = Some(Moves { column: panels.len(), distances: distances.collect() });
        // Titled and coloured by the row, on the scale of all its meshes.
        panels.push(Panel { title: Title::text(""), positions: base_positions.clone(), colors: Vec::new() });
    }

    if options.hard_mask {
        // The raw selection: weight 1 where the falloff kept 1 (exactly the selected
        // nodes), 0 elsewhere, mixed by the recipe's own rule and strengths.
        let hard: Vec<Vec<f32>> = target
            .regions
            .iter()
            .map(|r| r.weights.iter().map(|&x| if x >= 1.0 { 1.0 } else { 0.0 }).collect())
            .collect();
        let deltas = compose::compose(model, &target.base, &target.mixes(&hard), target.overlap);
        let positions = model
            .primitives()
            .iter()
            .zip(&deltas)
            .map(|(prim, d)| prim.positions.iter().zip(&d.position).map(|(&x, &dx)| x + dx).collect())
            .collect();
        panels.push(Panel { title: Title::text("hard mask"), positions: place(positions), colors: grey(model) });
    }
    (panels, moved)
}

/// A mesh's "moves" panel before the row colours it: its column and, per primitive and
/// vertex, |P − base|.
struct Moves {
    column: usize,
    distances: Vec<Vec<f32>>,
}

/// A split's row: the original target, left + right at 1 (which should look the same),
/// each half, and |left + right − original| on the difference scale (labelled in model
/// units), each half's weight in the weight colours. A character's halves of one name
/// share the row, each mesh placed in the scene.
pub(super) fn split_row<'a>(plan: &'a Plan, group: &[&[PlannedSplit]]) -> Result<Row<'a>> {
    let assembled = group.len() > 1;
    let mut models = Vec::new();
    let mut parts = Vec::new();
    for pair in group {
        let (left, right) = (&pair[0], &pair[1]);
        let (model, placement) = part(plan, left.mesh, &format!("split {:?}", left.name), assembled)?;
        let place = |positions| placed(model, placement, positions);
        let original = place(vertex_positions(model, &Expression::target(left.source)));
        let moved = |halves: &[&PlannedSplit]| -> Vec<Vec<Vec3>> {
            place(
                model
                    .primitives()
                    .iter()
                    .enumerate()
                    .map(|(p, prim)| {
                        prim.positions
                            .iter()
                            .enumerate()
                            .map(|(v, &x)| x + halves.iter().map(|h| h.deltas[p].position[v]).sum::<Vec3>())
                            .collect()
                    })
                    .collect(),
            )
        };
        let both = moved(&[left, right]);
        let off: Vec<Vec<f32>> =
            both.iter().zip(&original).map(|(b, o)| b.iter().zip(o).map(|(x, y)| x.distance(*y)).collect()).collect();
        let neutral = place(vertex_positions(model, &Expression::neutral()));
        models.push(model);
        parts.push((original, both, moved(&[left]), moved(&[right]), off, neutral));
    }
    let worst =
        parts.iter().flat_map(|p| p.4.iter().flatten()).copied().filter(|d| d.is_finite()).fold(0.0f32, f32::max);
    // A scale of at least a millionth of the mesh's size, so rounding does not paint it red.
    let size = if assembled {
        parts.iter().flat_map(|p| p.5.iter().flatten()).fold(0.0f32, |m, p| m.max(p.abs().max_element()))
    } else {
        models[0].primitives().iter().flat_map(|p| p.positions.iter()).fold(0.0f32, |m, p| m.max(p.abs().max_element()))
    };
    let top = worst.max(1e-6 * size);
    let (left, right) = (&group[0][0], &group[0][1]);
    let mut columns: Vec<Panel> = vec![
        Panel::empty(Title::text(format!("original: {}", models[0].target_name(left.source)))),
        Panel::empty(Title::text(format!("{} + {}", left.name, right.name))),
        Panel::empty(Title::text(left.name.clone())),
        Panel::empty(Title::text(right.name.clone())),
        Panel::empty(Title::scale("|left + right - original|", "0", &significant(top), difference_color)),
        Panel::empty(Title::scale(format!("{} weight", left.name), "0", "1", weight_color)),
    ];
    for ((model, pair), (original, both, only_left, only_right, off, neutral)) in models.iter().zip(group).zip(parts) {
        let grey: Vec<Vec<[f32; 3]>> = model.primitives().iter().map(|p| vec![BASE_GREY; p.n_vertices()]).collect();
        let weights: Vec<Vec<[f32; 3]>> = (0..model.primitives().len())
            .map(|p| model.to_vertices(p, &pair[0].weights).into_iter().map(weight_color).collect())
            .collect();
        let difference = off.iter().map(|d| d.iter().map(|&x| difference_color(x / top)).collect()).collect();
        let contents = [
            (original, grey.clone()),
            (both, grey.clone()),
            (only_left, grey.clone()),
            (only_right, grey),
            (neutral.clone(), difference),
            (neutral, weights),
        ];
        for (column, (positions, colors)) in columns.iter_mut().zip(contents) {
            column.positions.extend(positions);
            column.colors.extend(colors);
        }
    }
    let source = models[0].target_name(left.source);
    let header = row_header(&format!("split of {source}"), &models, assembled);
    Ok(Row { header, models, panels: columns })
}

/// A row's heading: its title and the mesh it shows, or the meshes of a character drawn
/// assembled in scene space.
fn row_header(title: &str, models: &[&MeshModel], assembled: bool) -> String {
    if assembled {
        let meshes: Vec<String> = models.iter().map(|m| heading(m)).collect();
        format!("{title}  (meshes {}; scene space)", meshes.join(", "))
    } else {
        format!("{title}  (mesh {})", heading(models[0]))
    }
}
