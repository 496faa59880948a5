//! Contact sheets: what a recipe does, rendered (the paper's Figs. 5–6 as images).
//!
//! Contract: [`recipe_sheet`] takes a [`Plan`] and returns one
//! image, with a row per recipe target (recipe order, then mesh order) and in each
//! row one column per panel: the base expression, each region's target expression,
//! the result (neutral positions + the planned deltas), the weights on the base (the
//! selection in [`SELECTION_BLUE`] at w = 1 fading to [`BASE_GREY`] at w = 0, the
//! highest weight of the target's regions per vertex), optionally how far each vertex of
//! the result moves from the base on the difference scale (what actually moves, w·|δ|
//! for a lone region), and optionally a "hard mask":
//! the composite with every weight below 1 set to 0, which shows the seam that the
//! falloff removes. [`target_sheet`] shows one existing target: the neutral mesh, the
//! target, and |target − neutral| per vertex on a colour scale labelled in model
//! units. Each row has a label band (the target's name) and a band of column titles;
//! inside a row, every view of [`SheetOptions::views`] is a sub-row of panels, framed
//! alike (one camera per view fits every panel of the row, so they are comparable).
//! A plan with `splits:` adds a row per split target: the original, left + right at 1,
//! each half, |left + right − original| and the left weight. With
//! [`SheetOptions::regions`] each target's row gets a column with every region in its
//! own colour. Every triangle primitive of the mesh is drawn with smooth normals computed
//! from the displayed positions across the welded nodes (so UV seams do not show, while a
//! crease in the geometry does). A target planned on one mesh is drawn in mesh space
//! (node transforms are not applied). A character of several meshes (a recipe's
//! `mesh: [..]`) gets one row per target and one per split target, with every mesh that
//! carries it in each panel, assembled as the scene places it
//! ([`Plan::placement`]: the first showing node's world matrix, or a skinned mesh's rest
//! pose), so the teeth show inside the mouth; one camera per view fits them all, the
//! regions keep their colours on every mesh and a row's difference scales span its meshes.
//!
//! Everything is pure: nothing here reads or writes files. The output is deterministic
//! (see [`crate::render`]), so a sheet is bit-identical across runs and thread counts.
//! Labels use a built-in 5 × 8 pixel font for printable ASCII (plus ←, × and …),
//! scaled up by whole pixels; other characters print as `?`.

mod row;

use glam::Vec3;
use image::{Rgba, RgbaImage};

use crate::build::{Plan, PlannedSplit};
use crate::error::{Error, ErrorKind, Result};
use crate::gltf::Asset;
use crate::mesh::{Expression, MeshModel};
use crate::names::TargetMatch;
use crate::render::{self, Camera, Projection, RenderOptions, Scene, View};

/// The mesh colour where nothing is selected (w = 0), as in the paper's figures.
pub const BASE_GREY: [f32; 3] = [0.7, 0.7, 0.7];

/// The selection colour (w = 1): rgb(40, 90, 230).
pub const SELECTION_BLUE: [f32; 3] = [40.0 / 255.0, 90.0 / 255.0, 230.0 / 255.0];

/// The top of the difference scale: rgb(220, 50, 50).
pub const DIFFERENCE_RED: [f32; 3] = [220.0 / 255.0, 50.0 / 255.0, 50.0 / 255.0];

/// The colours of regions 1, 2, … in the "regions" column (repeating after the last).
pub const REGION_COLORS: [[f32; 3]; 6] = [
    [40.0 / 255.0, 90.0 / 255.0, 230.0 / 255.0],
    [230.0 / 255.0, 120.0 / 255.0, 20.0 / 255.0],
    [30.0 / 255.0, 160.0 / 255.0, 70.0 / 255.0],
    [190.0 / 255.0, 40.0 / 255.0, 160.0 / 255.0],
    [20.0 / 255.0, 170.0 / 255.0, 190.0 / 255.0],
    [200.0 / 255.0, 180.0 / 255.0, 20.0 / 255.0],
];

/// Largest sheet [`recipe_sheet`] and [`target_sheet`] make, in pixels (1 GiB of RGBA).
pub const MAX_SHEET_PIXELS: u64 = 1 << 28;

/// What a sheet shows and how large.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetOptions {
    /// Width and height of one panel in pixels (16–8192; default 512).
    pub size: u32,
    /// The views, one sub-row of panels each (default front and three-quarter).
    pub views: Vec<View>,
    /// Only the planned target (or split half, which shows its pair) of this name,
    /// matched as a recipe's target names are: exactly, else by the normalised name
    /// (default: all).
    pub only_target: Option<String>,
    /// Add the "hard mask" column (default false).
    pub hard_mask: bool,
    /// Add a "regions" column: each region of the target in its own colour of
    /// [`REGION_COLORS`], faded by its weight (where regions overlap, the one of highest
    /// weight shows). Default false.
    pub regions: bool,
    /// Add a "moves" column beside the weights: how far each vertex of the result is from
    /// the base, |P − P_E0| (w·|δ| for a lone region at strength 1), on the difference
    /// scale (default false).
    pub displacement: bool,
    /// The projection of every panel (default a 30° perspective).
    pub projection: Projection,
    /// Background, supersampling and light of every panel.
    pub render: RenderOptions,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions {
            size: 512,
            views: vec![View::Front, View::ThreeQuarter],
            only_target: None,
            hard_mask: false,
            regions: false,
            displacement: false,
            projection: Projection::default(),
            render: RenderOptions::default(),
        }
    }
}

/// The bands a sheet adds to its panels, for a panel size.
///
/// A sheet of rows r with c_r columns each is `max c_r · size` wide and
/// `Σ_r (header_height + title_height + views · size)` tall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SheetLayout {
    /// The band above each row holding the target's name.
    pub header_height: u32,
    /// The band under it holding the column titles (two lines).
    pub title_height: u32,
    /// Pixels per font pixel of the column titles (the header is 1.5× larger).
    pub font_scale: u32,
}

/// The layout for panels of `size` pixels: labels grow with the panels, one font pixel
/// per 128 panel pixels, so a title fits about 20 characters per line at any size.
pub fn sheet_layout(size: u32) -> SheetLayout {
    let font_scale = (size / 128).max(1);
    let header = header_scale(font_scale);
    SheetLayout {
        header_height: GLYPH_H * header + 3 * font_scale,
        title_height: 2 * LINE_H * font_scale + 2 * font_scale,
        font_scale,
    }
}

fn header_scale(font_scale: u32) -> u32 {
    (font_scale * 3).div_ceil(2)
}

/// A contact sheet of the recipe's planned targets: see the [module](self) docs.
///
/// Everything it shows comes from the plan: the resolved base and region expressions,
/// strengths, overlap rule and weights. Fails on options out of range, an unknown
/// `only_target`, or a sheet larger than [`MAX_SHEET_PIXELS`].
pub fn recipe_sheet(plan: &Plan, options: &SheetOptions) -> Result<RgbaImage> {
    check_options(options)?;
    let only = options.only_target.as_deref().map(|wanted| planned_name(plan, wanted)).transpose()?;
    let wanted = |name: &str| only.as_ref().is_none_or(|n| n == name);
    let planned: Vec<_> = plan.targets.iter().filter(|t| wanted(&t.name)).collect();
    let split_pairs: Vec<&[PlannedSplit]> =
        plan.splits.chunks(2).filter(|pair| pair.len() == 2 && pair.iter().any(|s| wanted(&s.name))).collect();
    if planned.is_empty() && split_pairs.is_empty() {
        return Err(Error::new(ErrorKind::Usage, "the plan has no targets"));
    }
    let mut rows = Vec::new();
    // A character's meshes carry one entry's target each, consecutively (recipe order,
    // then mesh order): one row per entry.
    for group in planned.chunk_by(|a, b| a.entry == b.entry) {
        rows.push(row::target_row(plan, group, options)?);
    }
    let mut split_groups: Vec<Vec<&[PlannedSplit]>> = Vec::new();
    for pair in split_pairs {
        match split_groups.iter_mut().find(|g| g[0][0].name == pair[0].name) {
            Some(group) => group.push(pair),
            None => split_groups.push(vec![pair]),
        }
    }
    for group in split_groups {
        rows.push(row::split_row(plan, &group)?);
    }
    draw_sheet(&rows, options, plan.facing())
}

/// The name of the planned target (or split half) that `wanted` means, matched as a
/// recipe's target names are ([`crate::names::find_target`]): the exact name, else the
/// one of the same normalised name (`jaw_open` for `jawOpen`); an error for none or
/// several.
fn planned_name(plan: &Plan, wanted: &str) -> Result<String> {
    let mut names: Vec<&str> = Vec::new();
    for name in plan.targets.iter().map(|t| t.name.as_str()).chain(plan.splits.iter().map(|s| s.name.as_str())) {
        if !names.contains(&name) {
            names.push(name);
        }
    }
    let spelt: Vec<Option<String>> = names.iter().map(|n| Some((*n).to_owned())).collect();
    match crate::names::find_target(&spelt, wanted, false) {
        TargetMatch::Exact(found) => Ok(names[found[0]].to_owned()),
        TargetMatch::Normalised(i) => Ok(names[i].to_owned()),
        TargetMatch::Ambiguous(found) => {
            let candidates: Vec<&str> = found.iter().map(|&i| names[i]).collect();
            Err(Error::new(
                ErrorKind::Usage,
                format!(
                    "{wanted:?} matches {} of the recipe's targets once normalised: {}",
                    found.len(),
                    candidates.join(", ")
                ),
            )
            .hint("name one of them as the recipe spells it"))
        }
        TargetMatch::Missing => {
            let hint = match crate::names::closest_target(wanted, names.iter().copied()) {
                Some(c) => format!("did you mean `{c}`? targets: {}", names.join(", ")),
                None => format!("targets: {}", names.join(", ")),
            };
            Err(Error::new(ErrorKind::Usage, format!("the recipe has no target named {wanted:?}")).hint(hint))
        }
    }
}

/// A sheet of one existing target of `asset`: the neutral mesh, the target, and
/// |target − neutral| per vertex. `target` is a name or `#index`; the first mesh that
/// has it is shown. A name not spelt so anywhere matches as a recipe's names do: the
/// first mesh with one target of the same normalised name (`eyeBlink_L` for
/// `eyeBlinkLeft`). Fails when no mesh has it (the error lists the targets) or a mesh
/// has several of that normalised name.
pub fn target_sheet(asset: &Asset, target: &str, options: &SheetOptions) -> Result<RgbaImage> {
    check_options(options)?;
    let mut warnings = Vec::new();
    let mut models = Vec::new();
    for m in crate::mesh::mesh_indices(asset) {
        let model = MeshModel::build(asset, m, &mut warnings)?;
        if let Some(t) = model.find_target(target) {
            return turned_target_sheet(&model, t, options, crate::select::facing_turn(asset));
        }
        models.push(model);
    }
    for model in &models {
        match model.target_match(target, false) {
            TargetMatch::Normalised(t) => {
                return turned_target_sheet(model, t, options, crate::select::facing_turn(asset))
            }
            TargetMatch::Ambiguous(found) => {
                let candidates: Vec<String> = found.iter().map(|&t| format!("{:?}", model.target_name(t))).collect();
                return Err(Error::new(
                    ErrorKind::Usage,
                    format!(
                        "{target:?} matches {} targets of mesh {} once normalised: {}",
                        found.len(),
                        model.label(),
                        candidates.join(", ")
                    ),
                )
                .hint("name one of them as the asset spells it, or by its index (`#3`)"));
            }
            TargetMatch::Exact(_) | TargetMatch::Missing => {}
        }
    }
    let known: Vec<String> = models.iter().flat_map(|m| (0..m.n_targets()).map(|t| m.target_name(t))).collect();
    let hint = match crate::names::closest_target(target, known.iter().map(String::as_str)) {
        Some(c) => format!("did you mean `{c}`? targets: {}", known.join(", ")),
        None if known.is_empty() => "the asset has no morph targets".to_owned(),
        None => format!("targets: {}", known.join(", ")),
    };
    Err(Error::new(ErrorKind::Usage, format!("no mesh has a target named {target:?}")).hint(hint))
}

/// [`target_sheet`] for target index `target` of a mesh model.
pub fn model_target_sheet(model: &MeshModel, target: usize, options: &SheetOptions) -> Result<RgbaImage> {
    turned_target_sheet(model, target, options, glam::Mat4::IDENTITY)
}

/// [`model_target_sheet`] with the views turned by `facing` ([`crate::select::facing_turn`]).
fn turned_target_sheet(
    model: &MeshModel,
    target: usize,
    options: &SheetOptions,
    facing: glam::Mat4,
) -> Result<RgbaImage> {
    check_options(options)?;
    if target >= model.n_targets() {
        return Err(Error::new(
            ErrorKind::Usage,
            format!(
                "target #{target} does not exist: mesh {} has {}",
                model.label(),
                crate::names::count(model.n_targets(), "target", "targets")
            ),
        ));
    }
    let name = model.target_name(target);
    let neutral = vertex_positions(model, &Expression::neutral());
    let moved = vertex_positions(model, &Expression::target(target));
    let distance: Vec<Vec<f32>> =
        neutral.iter().zip(&moved).map(|(a, b)| a.iter().zip(b).map(|(p, q)| p.distance(*q)).collect()).collect();
    let max = distance.iter().flatten().copied().filter(|d| d.is_finite()).fold(0.0f32, f32::max);
    let colors = distance
        .iter()
        .map(|d| d.iter().map(|&x| difference_color(if max > 0.0 { x / max } else { 0.0 })).collect())
        .collect();
    let grey = model.primitives().iter().map(|p| vec![BASE_GREY; p.n_vertices()]).collect::<Vec<_>>();
    let panels = vec![
        Panel { title: Title::text("base: neutral"), positions: neutral.clone(), colors: grey.clone() },
        Panel { title: Title::text(name.clone()), positions: moved, colors: grey },
        Panel {
            title: Title::scale(format!("|{name} - neutral|"), "0", &significant(max), difference_color),
            positions: neutral,
            colors,
        },
    ];
    let header = format!("{name}  (mesh {}; largest move {} model units)", heading(model), significant(max));
    draw_sheet(&[Row { header, models: vec![model], panels }], options, facing)
}

fn check_options(options: &SheetOptions) -> Result<()> {
    if !(16..=8192).contains(&options.size) {
        return Err(Error::new(ErrorKind::Usage, format!("panel size {} is out of range", options.size))
            .hint("use a size from 16 to 8192 pixels"));
    }
    if options.views.is_empty() {
        return Err(Error::new(ErrorKind::Usage, "no views to render")
            .hint("name at least one view: front, three-quarter, left, right, back or top"));
    }
    Ok(())
}

/// The mesh as a sheet's row header names it: `0 "Head"`.
fn heading(model: &MeshModel) -> String {
    match model.name() {
        Some(n) => format!("{} \"{n}\"", model.mesh_index()),
        None => model.mesh_index().to_string(),
    }
}

/// Positions of every vertex of every primitive for an expression.
fn vertex_positions(model: &MeshModel, expression: &Expression) -> Vec<Vec<Vec3>> {
    model
        .primitives()
        .iter()
        .map(|prim| {
            (0..prim.n_vertices())
                .map(|v| {
                    expression.terms.iter().fold(prim.positions[v], |acc, &(t, w)| acc + w * prim.position_delta(t, v))
                })
                .collect()
        })
        .collect()
}

/// [`smooth_normals`] of each mesh of a row, whose primitives `positions` holds one
/// mesh's after another.
fn row_normals(models: &[&MeshModel], positions: &[Vec<Vec3>]) -> Vec<Vec<Vec3>> {
    let mut out = Vec::with_capacity(positions.len());
    for model in models {
        let n = model.primitives().len();
        out.extend(smooth_normals(model, positions.get(out.len()..out.len() + n).unwrap_or_default()));
    }
    out
}

/// Area-weighted vertex normals accumulated on welded nodes, so that vertices split at
/// UV seams share one normal and the seams stay invisible.
fn smooth_normals(model: &MeshModel, positions: &[Vec<Vec3>]) -> Vec<Vec<Vec3>> {
    let mut sum = vec![Vec3::ZERO; model.n_nodes()];
    for ((prim, nodes), pos) in model.primitives().iter().zip(model.node_of_vertex()).zip(positions) {
        for t in &prim.triangles {
            let [a, b, c] = t.map(|v| v as usize);
            let n = (pos[b] - pos[a]).cross(pos[c] - pos[a]);
            if n.is_finite() {
                for v in [a, b, c] {
                    sum[nodes[v] as usize] += n;
                }
            }
        }
    }
    let unit: Vec<Vec3> = sum.into_iter().map(Vec3::normalize_or_zero).collect();
    (0..model.primitives().len()).map(|p| model.to_vertices(p, &unit)).collect()
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    // Written so that t = 0 and t = 1 give a and b exactly.
    [0, 1, 2].map(|i| a[i] * (1.0 - t) + b[i] * t)
}

/// Grey at w = 0 to blue at w = 1; NaN is grey.
fn weight_color(w: f32) -> [f32; 3] {
    lerp3(BASE_GREY, SELECTION_BLUE, if w.is_nan() { 0.0 } else { w.clamp(0.0, 1.0) })
}

/// Grey at 0, blue at ½, red at 1: the difference scale (distinct from the weights'
/// grey-to-blue by its red end).
fn difference_color(t: f32) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    if t <= 0.5 {
        lerp3(BASE_GREY, SELECTION_BLUE, t * 2.0)
    } else {
        lerp3(SELECTION_BLUE, DIFFERENCE_RED, t * 2.0 - 1.0)
    }
}

/// Three significant digits, without an exponent for the sizes faces come in.
fn significant(x: f32) -> String {
    if x == 0.0 || !x.is_finite() {
        return if x == 0.0 { "0".to_owned() } else { x.to_string() };
    }
    let magnitude = f64::from(x).abs().log10().floor() as i32;
    if !(-5..=6).contains(&magnitude) {
        return format!("{x:.2e}");
    }
    let decimals = (2 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A colour ramp over [0, 1].
type Ramp = fn(f32) -> [f32; 3];

/// A column title: text, or text over a colour scale bar (with its end labels).
struct Title {
    text: String,
    scale: Option<(String, String, Ramp)>,
}

impl Title {
    fn text(text: impl Into<String>) -> Title {
        Title { text: text.into(), scale: None }
    }

    fn scale(text: impl Into<String>, low: &str, high: &str, ramp: Ramp) -> Title {
        Title { text: text.into(), scale: Some((low.to_owned(), high.to_owned(), ramp)) }
    }
}

struct Panel {
    title: Title,
    /// Per primitive of the row's meshes (one mesh's after another), per vertex.
    positions: Vec<Vec<Vec3>>,
    colors: Vec<Vec<[f32; 3]>>,
}

impl Panel {
    /// A column whose meshes are added one by one.
    fn empty(title: Title) -> Panel {
        Panel { title, positions: Vec::new(), colors: Vec::new() }
    }
}

struct Row<'a> {
    header: String,
    /// The meshes every panel draws, in this order.
    models: Vec<&'a MeshModel>,
    panels: Vec<Panel>,
}

const SHEET_BACKGROUND: Rgba<u8> = Rgba([255, 255, 255, 255]);
const TEXT: Rgba<u8> = Rgba([30, 30, 30, 255]);
const SUBTLE_TEXT: Rgba<u8> = Rgba([120, 120, 120, 255]);
const RULE: Rgba<u8> = Rgba([215, 215, 215, 255]);

/// `facing` turns the asset's front to +Z: the views are turned with it, so that
/// "front" looks at the character's face.
fn draw_sheet(rows: &[Row<'_>], options: &SheetOptions, facing: glam::Mat4) -> Result<RgbaImage> {
    let size = options.size;
    let layout = sheet_layout(size);
    let n_views = options.views.len() as u32;
    let columns = rows.iter().map(|r| r.panels.len()).max().unwrap_or(1) as u32;
    let row_height = layout.header_height + layout.title_height + n_views * size;
    let (width, height) = (u64::from(columns) * u64::from(size), rows.len() as u64 * u64::from(row_height));
    if width * height > MAX_SHEET_PIXELS {
        return Err(Error::new(ErrorKind::Usage, format!("the sheet would be {width} × {height} pixels"))
            .hint("lower the panel size (--size) or show one target (--target)"));
    }
    let mut sheet = RgbaImage::from_pixel(width as u32, height as u32, SHEET_BACKGROUND);
    let font = layout.font_scale;
    for (r, row) in rows.iter().enumerate() {
        let top = r as u32 * row_height;
        if r > 0 {
            fill(&mut sheet, 0, top, width as u32, font.div_ceil(2), RULE);
        }
        let header = header_scale(font);
        let header_fit = fit(&row.header, width as u32 - 4 * font, |_| 1, header);
        for (l, line) in header_fit.lines.iter().enumerate() {
            draw_text(
                &mut sheet,
                2 * font,
                top + 2 * font + l as u32 * LINE_H * header_fit.scale,
                line,
                header_fit.scale,
                TEXT,
            );
        }
        let normals: Vec<Vec<Vec<Vec3>>> = row.panels.iter().map(|p| row_normals(&row.models, &p.positions)).collect();
        for (c, panel) in row.panels.iter().enumerate() {
            let left = c as u32 * size;
            draw_title(&mut sheet, &panel.title, left, top + layout.header_height, size, font);
        }
        for (v, &view) in options.views.iter().enumerate() {
            let camera = render::frame_points(
                row.panels.iter().flat_map(|p| p.positions.iter().flatten().copied()),
                view.turned(facing),
                options.projection,
                1.0,
                render::DEFAULT_MARGIN,
            );
            let y = top + layout.header_height + layout.title_height + v as u32 * size;
            for (c, (panel, normals)) in row.panels.iter().zip(&normals).enumerate() {
                let image = render_panel(&row.models, panel, normals, &camera, size, &options.render);
                image::imageops::replace(&mut sheet, &image, i64::from(c as u32 * size), i64::from(y));
            }
            let label = fit(view.name(), size, |_| 1, font.div_ceil(2).max(1));
            draw_text(&mut sheet, 2 * font, y + 2 * font, &label.lines[0], label.scale, SUBTLE_TEXT);
        }
        // Thin rules between columns, over the panels' margins (framing keeps the mesh
        // clear of them).
        for c in 1..row.panels.len() as u32 {
            fill(
                &mut sheet,
                c * size,
                top + layout.header_height,
                font.div_ceil(2),
                layout.title_height + n_views * size,
                RULE,
            );
        }
    }
    Ok(sheet)
}

fn render_panel(
    models: &[&MeshModel],
    panel: &Panel,
    normals: &[Vec<Vec3>],
    camera: &Camera,
    size: u32,
    options: &RenderOptions,
) -> RgbaImage {
    let scenes: Vec<Scene<'_>> = models
        .iter()
        .flat_map(|m| m.primitives())
        .enumerate()
        .filter(|(_, prim)| prim.is_triangles())
        .map(|(p, prim)| Scene {
            positions: &panel.positions[p],
            normals: Some(&normals[p]),
            triangles: &prim.triangles,
            colors: &panel.colors[p],
        })
        .collect();
    render::render(&scenes, camera, size, size, options)
}

/// Draws a column title centred in its column: up to two lines of text, or one line
/// and a scale bar between its end labels.
fn draw_title(sheet: &mut RgbaImage, title: &Title, left: u32, top: u32, width: u32, font: u32) {
    let inner = width - 4 * font;
    // Two lines at the full scale, more at smaller ones; one above a scale bar.
    let bar = title.scale.is_some();
    let text = fit(&title.text, inner, |s| if bar { 1 } else { (2 * font / s) as usize }, font);
    for (l, line) in text.lines.iter().enumerate() {
        let w = text_width(line, text.scale);
        draw_text(
            sheet,
            left + width.saturating_sub(w) / 2,
            top + font + l as u32 * LINE_H * text.scale,
            line,
            text.scale,
            TEXT,
        );
    }
    if let Some((low, high, ramp)) = &title.scale {
        let y = top + font + LINE_H * font;
        let (lw, hw) = (text_width(low, font), text_width(high, font));
        let bar = (width / 2).min(inner.saturating_sub(lw + hw + 4 * font)).max(4);
        let total = lw + hw + bar + 4 * font;
        let x = left + width.saturating_sub(total) / 2;
        draw_text(sheet, x, y, low, font, TEXT);
        let bar_x = x + lw + 2 * font;
        for i in 0..bar {
            let c = ramp(i as f32 / (bar - 1) as f32).map(|v| (v * 255.0).round() as u8);
            fill(sheet, bar_x + i, y, 1, CAP_H * font, Rgba([c[0], c[1], c[2], 255]));
        }
        draw_text(sheet, bar_x + bar + 2 * font, y, high, font, TEXT);
    }
}

fn fill(image: &mut RgbaImage, x: u32, y: u32, w: u32, h: u32, color: Rgba<u8>) {
    for yy in y..(y + h).min(image.height()) {
        for xx in x..(x + w).min(image.width()) {
            image.put_pixel(xx, yy, color);
        }
    }
}

/// Glyph cell: 5 pixels wide, 8 tall (7 above the baseline, 1 descender).
const GLYPH_W: u32 = 5;
const GLYPH_H: u32 = 8;
/// Height of capitals, for the scale bar.
const CAP_H: u32 = 7;
/// Advance per character and per line, in font pixels.
const ADVANCE: u32 = GLYPH_W + 1;
const LINE_H: u32 = GLYPH_H + 2;

/// Text laid out to fit a width.
struct Fitted {
    scale: u32,
    lines: Vec<String>,
}

fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    (n * ADVANCE).saturating_sub(1) * scale
}

/// Breaks `text` at spaces into lines of at most `width` pixels, at the largest scale
/// ≤ `scale` whose line count is within `max_lines(scale)`; at scale 1 what does not fit
/// is cut with an ellipsis. A smaller scale may allow more lines in the same band.
fn fit(text: &str, width: u32, max_lines: impl Fn(u32) -> usize, scale: u32) -> Fitted {
    for s in (1..=scale.max(1)).rev() {
        let per_line = ((width / s + 1) / ADVANCE).max(1) as usize;
        let lines = wrap(text, per_line);
        if lines.len() <= max_lines(s).max(1) {
            return Fitted { scale: s, lines };
        }
    }
    let per_line = ((width + 1) / ADVANCE).max(2) as usize;
    let mut lines = wrap(text, per_line);
    lines.truncate(max_lines(1).max(1));
    if let Some(last) = lines.last_mut() {
        let kept: String = last.chars().take(per_line - 1).collect();
        *last = format!("{kept}\u{2026}");
    }
    Fitted { scale: 1, lines }
}

/// Greedy word wrap to `per_line` characters; words longer than a line are split.
fn wrap(text: &str, per_line: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let mut word: Vec<char> = word.chars().collect();
        loop {
            let used = line.chars().count();
            let room = if used == 0 { per_line } else { per_line.saturating_sub(used + 1) };
            if word.len() <= room {
                if used > 0 {
                    line.push(' ');
                }
                line.extend(&word);
                break;
            }
            if used > 0 {
                lines.push(std::mem::take(&mut line));
                continue;
            }
            line.extend(&word[..per_line]);
            word.drain(..per_line);
            lines.push(std::mem::take(&mut line));
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

/// Draws `text` with its top-left corner at (x, y), `scale` pixels per font pixel;
/// pixels outside the image are dropped.
fn draw_text(image: &mut RgbaImage, x: u32, y: u32, text: &str, scale: u32, color: Rgba<u8>) {
    for (i, ch) in text.chars().enumerate() {
        let columns = glyph(ch);
        let gx = x + i as u32 * ADVANCE * scale;
        for (cx, bits) in columns.iter().enumerate() {
            for cy in 0..GLYPH_H {
                if bits >> cy & 1 == 1 {
                    fill(image, gx + cx as u32 * scale, y + cy * scale, scale, scale, color);
                }
            }
        }
    }
}

/// The columns of a character's glyph, bit 0 at the top.
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        ' '..='~' => FONT[ch as usize - 32],
        '\u{2190}' => [0x08, 0x1C, 0x2A, 0x08, 0x08], // ←
        '\u{d7}' => [0x22, 0x14, 0x08, 0x14, 0x22],   // ×
        '\u{2026}' => [0x40, 0x00, 0x40, 0x00, 0x40], // …
        _ => FONT['?' as usize - 32],
    }
}

/// A 5 × 8 font for ASCII 32–126: five column bytes per glyph, bit 0 the top row, bit 7
/// the descender row (used by g, j, p, q, y and the comma and semicolon).
#[rustfmt::skip]
const FONT: [[u8; 5]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x00, 0x00, 0x5F, 0x00, 0x00], // !
    [0x00, 0x07, 0x00, 0x07, 0x00], // "
    [0x14, 0x7F, 0x14, 0x7F, 0x14], // #
    [0x24, 0x2A, 0x7F, 0x2A, 0x12], // $
    [0x23, 0x13, 0x08, 0x64, 0x62], // %
    [0x36, 0x49, 0x55, 0x22, 0x50], // &
    [0x00, 0x05, 0x03, 0x00, 0x00], // '
    [0x00, 0x1C, 0x22, 0x41, 0x00], // (
    [0x00, 0x41, 0x22, 0x1C, 0x00], // )
    [0x14, 0x08, 0x3E, 0x08, 0x14], // *
    [0x08, 0x08, 0x3E, 0x08, 0x08], // +
    [0x00, 0xA0, 0x60, 0x00, 0x00], // ,
    [0x08, 0x08, 0x08, 0x08, 0x08], // -
    [0x00, 0x60, 0x60, 0x00, 0x00], // .
    [0x20, 0x10, 0x08, 0x04, 0x02], // /
    [0x3E, 0x51, 0x49, 0x45, 0x3E], // 0
    [0x00, 0x42, 0x7F, 0x40, 0x00], // 1
    [0x42, 0x61, 0x51, 0x49, 0x46], // 2
    [0x21, 0x41, 0x45, 0x4B, 0x31], // 3
    [0x18, 0x14, 0x12, 0x7F, 0x10], // 4
    [0x27, 0x45, 0x45, 0x45, 0x39], // 5
    [0x3C, 0x4A, 0x49, 0x49, 0x30], // 6
    [0x01, 0x71, 0x09, 0x05, 0x03], // 7
    [0x36, 0x49, 0x49, 0x49, 0x36], // 8
    [0x06, 0x49, 0x49, 0x29, 0x1E], // 9
    [0x00, 0x36, 0x36, 0x00, 0x00], // :
    [0x00, 0xB6, 0x76, 0x00, 0x00], // ;
    [0x08, 0x14, 0x22, 0x41, 0x00], // <
    [0x14, 0x14, 0x14, 0x14, 0x14], // =
    [0x00, 0x41, 0x22, 0x14, 0x08], // >
    [0x02, 0x01, 0x51, 0x09, 0x06], // ?
    [0x32, 0x49, 0x79, 0x41, 0x3E], // @
    [0x7E, 0x11, 0x11, 0x11, 0x7E], // A
    [0x7F, 0x49, 0x49, 0x49, 0x36], // B
    [0x3E, 0x41, 0x41, 0x41, 0x22], // C
    [0x7F, 0x41, 0x41, 0x22, 0x1C], // D
    [0x7F, 0x49, 0x49, 0x49, 0x41], // E
    [0x7F, 0x09, 0x09, 0x09, 0x01], // F
    [0x3E, 0x41, 0x49, 0x49, 0x7A], // G
    [0x7F, 0x08, 0x08, 0x08, 0x7F], // H
    [0x00, 0x41, 0x7F, 0x41, 0x00], // I
    [0x20, 0x40, 0x41, 0x3F, 0x01], // J
    [0x7F, 0x08, 0x14, 0x22, 0x41], // K
    [0x7F, 0x40, 0x40, 0x40, 0x40], // L
    [0x7F, 0x02, 0x0C, 0x02, 0x7F], // M
    [0x7F, 0x04, 0x08, 0x10, 0x7F], // N
    [0x3E, 0x41, 0x41, 0x41, 0x3E], // O
    [0x7F, 0x09, 0x09, 0x09, 0x06], // P
    [0x3E, 0x41, 0x51, 0x21, 0x5E], // Q
    [0x7F, 0x09, 0x19, 0x29, 0x46], // R
    [0x46, 0x49, 0x49, 0x49, 0x31], // S
    [0x01, 0x01, 0x7F, 0x01, 0x01], // T
    [0x3F, 0x40, 0x40, 0x40, 0x3F], // U
    [0x1F, 0x20, 0x40, 0x20, 0x1F], // V
    [0x3F, 0x40, 0x38, 0x40, 0x3F], // W
    [0x63, 0x14, 0x08, 0x14, 0x63], // X
    [0x07, 0x08, 0x70, 0x08, 0x07], // Y
    [0x61, 0x51, 0x49, 0x45, 0x43], // Z
    [0x00, 0x7F, 0x41, 0x41, 0x00], // [
    [0x02, 0x04, 0x08, 0x10, 0x20], // backslash
    [0x00, 0x41, 0x41, 0x7F, 0x00], // ]
    [0x04, 0x02, 0x01, 0x02, 0x04], // ^
    [0x80, 0x80, 0x80, 0x80, 0x80], // _
    [0x00, 0x01, 0x02, 0x04, 0x00], // `
    [0x20, 0x54, 0x54, 0x54, 0x78], // a
    [0x7F, 0x48, 0x44, 0x44, 0x38], // b
    [0x38, 0x44, 0x44, 0x44, 0x20], // c
    [0x38, 0x44, 0x44, 0x48, 0x7F], // d
    [0x38, 0x54, 0x54, 0x54, 0x18], // e
    [0x08, 0x7E, 0x09, 0x01, 0x02], // f
    [0x18, 0xA4, 0xA4, 0xA4, 0x7C], // g
    [0x7F, 0x08, 0x04, 0x04, 0x78], // h
    [0x00, 0x44, 0x7D, 0x40, 0x00], // i
    [0x40, 0x80, 0x84, 0x7D, 0x00], // j
    [0x7F, 0x10, 0x28, 0x44, 0x00], // k
    [0x00, 0x41, 0x7F, 0x40, 0x00], // l
    [0x7C, 0x04, 0x18, 0x04, 0x78], // m
    [0x7C, 0x08, 0x04, 0x04, 0x78], // n
    [0x38, 0x44, 0x44, 0x44, 0x38], // o
    [0xFC, 0x24, 0x24, 0x24, 0x18], // p
    [0x18, 0x24, 0x24, 0x24, 0xFC], // q
    [0x7C, 0x08, 0x04, 0x04, 0x08], // r
    [0x48, 0x54, 0x54, 0x54, 0x20], // s
    [0x04, 0x3F, 0x44, 0x40, 0x20], // t
    [0x3C, 0x40, 0x40, 0x20, 0x7C], // u
    [0x1C, 0x20, 0x40, 0x20, 0x1C], // v
    [0x3C, 0x40, 0x30, 0x40, 0x3C], // w
    [0x44, 0x28, 0x10, 0x28, 0x44], // x
    [0x1C, 0xA0, 0xA0, 0xA0, 0x7C], // y
    [0x44, 0x64, 0x54, 0x4C, 0x44], // z
    [0x00, 0x08, 0x36, 0x41, 0x00], // {
    [0x00, 0x00, 0x7F, 0x00, 0x00], // |
    [0x00, 0x41, 0x36, 0x08, 0x00], // }
    [0x08, 0x04, 0x08, 0x10, 0x08], // ~
];

/// Encodes a sheet as an RGB PNG (sheets are opaque, so alpha would only add bytes).
pub fn encode_png(image: &RgbaImage) -> Result<Vec<u8>> {
    use image::ImageEncoder as _;
    let rgb: Vec<u8> = image.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&rgb, image.width(), image.height(), image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::new(ErrorKind::Io, format!("cannot encode the sheet as PNG: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_wraps_and_fits() {
        assert_eq!(wrap("mouth \u{2190} disgust", 7), vec!["mouth \u{2190}", "disgust"]);
        assert_eq!(wrap("ab \u{2190} cd", 3), vec!["ab", "\u{2190}", "cd"]);
        assert_eq!(wrap("abcdefghij", 4), vec!["abcd", "efgh", "ij"]);
        assert_eq!(wrap("", 4), vec![""]);
        // 20 characters at scale 2: 20 · 12 − 2 = 238 pixels.
        let f = fit("aaaa bbbb cccc dddd e", 240, |_| 1, 2);
        assert_eq!((f.scale, f.lines.len()), (1, 1));
        let f = fit("aaaa bbbb cccc dddd", 240, |_| 1, 2);
        assert_eq!((f.scale, f.lines.len()), (2, 1));
        assert_eq!(text_width("aaaa bbbb cccc dddd", 2), 226);
        // Two lines at scale 2 or four at scale 1.
        let f = fit(&"abcd ".repeat(12), 120, |s| (4 / s) as usize, 2);
        assert_eq!((f.scale, f.lines.len()), (1, 3));
        let cut = fit(&"x".repeat(100), 60, |_| 1, 1);
        assert_eq!(cut.lines, vec![format!("{}\u{2026}", "x".repeat(9))]);
        assert!(cut.lines.iter().all(|l| text_width(l, cut.scale) <= 60));
    }

    #[test]
    fn numbers_have_three_significant_digits() {
        assert_eq!(significant(0.052751), "0.0528");
        assert_eq!(significant(35.33), "35.3");
        assert_eq!(significant(1234.0), "1234");
        assert_eq!(significant(0.0), "0");
        assert_eq!(significant(1e-9), "1.00e-9");
    }

    #[test]
    fn colour_scales_run_from_grey() {
        assert_eq!(weight_color(0.0), BASE_GREY);
        assert_eq!(weight_color(1.0), SELECTION_BLUE);
        assert_eq!(weight_color(f32::NAN), BASE_GREY);
        assert_eq!(difference_color(0.0), BASE_GREY);
        assert_eq!(difference_color(0.5), SELECTION_BLUE);
        assert_eq!(difference_color(1.0), DIFFERENCE_RED);
    }
}
