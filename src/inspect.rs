//! `inspect`: what an asset holds, as a report for people (text) and programs (JSON).
//!
//! Meshes with their primitives (mode, vertices, attributes), welded nodes, triangles,
//! bounds, morph targets with names, how far and where they move vertices (`places.rs`,
//! in mesh and scene space), D and σ(τ); the extensions
//! used and required; animations that drive morph weights; VRM expressions with their
//! presets and binds (as [`crate::vrm`] reads them, which is what `vrm:NAME` uses).

mod places;

use std::fmt::Write as _;

use serde::Serialize;
use serde_json::Value;

use crate::error::{Result, Warning};
use crate::falloff::sigma;
use crate::gltf::Asset;
use crate::mesh::{diameter, MeshModel, NameSource};
use crate::names::count;
use crate::vrm;

pub use places::{Bounds, TargetPlace, MOVING_SHARE};

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct AssetReport {
    /// `asset.generator`, if any.
    pub generator: Option<String>,
    /// `extensionsUsed`.
    pub extensions_used: Vec<String>,
    /// `extensionsRequired`.
    pub extensions_required: Vec<String>,
    /// One entry per mesh.
    pub meshes: Vec<MeshReport>,
    /// Animations with at least one channel on morph weights.
    pub weight_animations: Vec<AnimationReport>,
    /// VRM expressions (1.0 expressions, then 0.x blend shape groups), if present.
    pub vrm_expressions: Vec<vrm::Expression>,
    /// Warnings met while reading.
    pub warnings: Vec<Warning>,
}

/// One mesh.
#[derive(Debug, Clone, Serialize)]
pub struct MeshReport {
    /// Index in `meshes`.
    pub index: usize,
    /// Name, if any.
    pub name: Option<String>,
    /// Primitives.
    pub primitives: Vec<PrimitiveReport>,
    /// glTF vertices over all primitives.
    pub vertices: usize,
    /// Welded nodes.
    pub nodes: usize,
    /// τ: triangles over all primitives.
    pub triangles: usize,
    /// Exact diameter D of the neutral mesh.
    pub diameter: f32,
    /// σ(τ) (eq. 8).
    pub sigma: u32,
    /// Where target names come from: `mesh.extras`, `primitive.extras` or `index`.
    pub names_from: &'static str,
    /// Bounds of the neutral mesh in mesh space.
    pub bounds: Option<Bounds>,
    /// Bounds in scene space (as `space: scene` reads positions), when it differs.
    pub scene_bounds: Option<Bounds>,
    /// Morph targets.
    pub targets: Vec<TargetReport>,
    /// The face frame (docs/method.md §11.1) and how well the mesh matches its mirror
    /// image.
    pub face: FaceReport,
}

/// A mesh's face frame, in mesh space.
#[derive(Debug, Clone, Serialize)]
pub struct FaceReport {
    /// Face centre, on the mid-plane.
    pub origin: [f32; 3],
    /// Mid-plane normal, toward the character's left.
    pub left: [f32; 3],
    /// Up.
    pub up: [f32; 3],
    /// Forward.
    pub forward: [f32; 3],
    /// The face unit (eye-to-mouth height; D when the mesh has no eye and mouth targets).
    pub unit: f32,
    /// Median distance from a node's reflection to the nearest node, share of D.
    pub mirror_median: f32,
    /// 95th percentile of it (capped at 0.02).
    pub mirror_p95: f32,
    /// Share of nodes whose reflection is within 0.5 % of D of a node.
    pub mirror_matched: f32,
    /// Where the mid-plane, left side, up, forward and centre/unit came from.
    pub sources: [String; 5],
    /// True when the frame is left-handed (the Left targets sit on the side the
    /// normals and up call right).
    pub left_handed: bool,
}

impl FaceReport {
    fn of(frame: &crate::face::FaceFrame) -> FaceReport {
        FaceReport {
            origin: frame.origin.to_array(),
            left: frame.left.to_array(),
            up: frame.up.to_array(),
            forward: frame.forward.to_array(),
            unit: frame.unit,
            mirror_median: frame.mirror.median,
            mirror_p95: frame.mirror.p95,
            mirror_matched: frame.mirror.matched,
            sources: frame.sources.map(|s| s.to_string()),
            left_handed: frame.left_handed,
        }
    }
}

/// One primitive.
#[derive(Debug, Clone, Serialize)]
pub struct PrimitiveReport {
    /// Index in the mesh's `primitives`.
    pub index: usize,
    /// Topology mode.
    pub mode: u32,
    /// Vertices.
    pub vertices: usize,
    /// Triangles (0 for points and lines).
    pub triangles: usize,
    /// Attribute names.
    pub attributes: Vec<String>,
    /// Material index.
    pub material: Option<usize>,
}

/// One morph target.
#[derive(Debug, Clone, Serialize)]
pub struct TargetReport {
    /// Index.
    pub index: usize,
    /// Name (`#i` when unnamed).
    pub name: String,
    /// glTF vertices with a non-zero POSITION delta.
    pub moved_vertices: usize,
    /// Largest POSITION delta length.
    pub max_displacement: f32,
    /// Attributes the target carries (union over primitives).
    pub attributes: Vec<String>,
    /// Where it moves most; `None` when it moves nothing.
    pub moves_most: Option<TargetPlace>,
}

/// An animation on morph weights.
#[derive(Debug, Clone, Serialize)]
pub struct AnimationReport {
    /// Index in `animations`.
    pub index: usize,
    /// Name, if any.
    pub name: Option<String>,
    /// Channels on weights.
    pub channels: Vec<WeightChannel>,
}

/// One channel that animates morph weights.
#[derive(Debug, Clone, Serialize)]
pub struct WeightChannel {
    /// The animated node (`target.node`), when the channel targets a node.
    pub node: Option<usize>,
    /// The mesh whose weights move.
    pub mesh: Option<usize>,
    /// `KHR_animation_pointer` pointer, when the channel uses one.
    pub pointer: Option<String>,
    /// Sampler interpolation.
    pub interpolation: String,
    /// Key frames (sampler input count).
    pub keys: Option<u64>,
}

/// Builds the report.
pub fn inspect(asset: &Asset) -> Result<AssetReport> {
    let json = asset.json();
    let strings =
        |key: &str| -> Vec<String> { asset.array(key).iter().filter_map(Value::as_str).map(str::to_owned).collect() };
    let mut warnings = Vec::new();
    let mut meshes = Vec::new();
    for m in 0..asset.array("meshes").len() {
        let model = MeshModel::build(asset, m, &mut warnings)?;
        let neutral = model.neutral_positions();
        let d = diameter(&neutral);
        let scene = match crate::select::scene_positions(asset, &model, &neutral) {
            // Scene space worth printing only where it differs beyond float rounding.
            Ok(scene) => Some(scene).filter(|s| s.iter().zip(&neutral).any(|(a, b)| a.distance(*b) > 1e-6 * d)),
            Err(e) => {
                warnings.push(Warning::new(format!("/meshes/{m}"), format!("no scene-space positions: {e}")));
                None
            }
        };
        let face = crate::face::Face::build(
            &model,
            crate::select::facing_turn(asset) * crate::select::scene_transform(asset, m),
        );
        meshes.push(mesh_report(&model, &neutral, d, scene.as_deref(), FaceReport::of(&face.frame)));
    }
    let expressions = vrm::Expressions::read(asset);
    warnings.extend(expressions.warnings);
    Ok(AssetReport {
        generator: json.pointer("/asset/generator").and_then(Value::as_str).map(str::to_owned),
        extensions_used: strings("extensionsUsed"),
        extensions_required: strings("extensionsRequired"),
        meshes,
        weight_animations: weight_animations(asset),
        vrm_expressions: expressions.list,
        warnings,
    })
}

fn mesh_report(
    model: &MeshModel,
    neutral: &[glam::Vec3],
    d: f32,
    scene: Option<&[glam::Vec3]>,
    face: FaceReport,
) -> MeshReport {
    let primitives = model
        .primitives()
        .iter()
        .map(|p| PrimitiveReport {
            index: p.index,
            mode: p.mode,
            vertices: p.n_vertices(),
            triangles: p.triangles.len(),
            attributes: p.attributes.clone(),
            material: p.material,
        })
        .collect();
    let targets = (0..model.n_targets())
        .map(|t| {
            let mut moved = 0;
            let mut max = 0.0f32;
            let mut attributes = Vec::new();
            for prim in model.primitives() {
                let attrs = &prim.targets[t];
                for (name, present) in [
                    ("POSITION", attrs.position.is_some()),
                    ("NORMAL", attrs.normal.is_some()),
                    ("TANGENT", attrs.tangent.is_some()),
                ] {
                    if present && !attributes.iter().any(|a| a == name) {
                        attributes.push(name.to_owned());
                    }
                }
                for d in attrs.position.iter().flatten() {
                    let len = d.length();
                    if len > 0.0 {
                        moved += 1;
                    }
                    max = max.max(len);
                }
            }
            TargetReport {
                index: t,
                name: model.target_name(t),
                moved_vertices: moved,
                max_displacement: max,
                attributes,
                moves_most: places::target_place(model, t, neutral, scene),
            }
        })
        .collect();
    MeshReport {
        index: model.mesh_index(),
        name: model.name().map(str::to_owned),
        primitives,
        vertices: model.primitives().iter().map(|p| p.n_vertices()).sum(),
        nodes: model.n_nodes(),
        triangles: model.triangle_count(),
        diameter: d,
        bounds: Bounds::of(neutral),
        scene_bounds: scene.and_then(Bounds::of),
        sigma: sigma(model.triangle_count()),
        names_from: match model.name_source() {
            NameSource::MeshExtras => "mesh.extras",
            NameSource::PrimitiveExtras => "primitive.extras",
            NameSource::Index => "index",
        },
        targets,
        face,
    }
}

fn weight_animations(asset: &Asset) -> Vec<AnimationReport> {
    let nodes = asset.array("nodes");
    let accessors = asset.array("accessors");
    let mut out = Vec::new();
    for (i, anim) in asset.array("animations").iter().enumerate() {
        let samplers = anim.get("samplers").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
        let mut channels = Vec::new();
        for ch in anim.get("channels").and_then(Value::as_array).into_iter().flatten() {
            let target = &ch["target"];
            let path = target.get("path").and_then(Value::as_str).unwrap_or("");
            let pointer = target.pointer("/extensions/KHR_animation_pointer/pointer").and_then(Value::as_str);
            let (node, mesh) = if path == "weights" {
                let node = target.get("node").and_then(Value::as_u64).map(|n| n as usize);
                (
                    node,
                    node.and_then(|n| nodes.get(n))
                        .and_then(|n| n.get("mesh"))
                        .and_then(Value::as_u64)
                        .map(|m| m as usize),
                )
            } else if let Some(p) = pointer.filter(|p| p.ends_with("/weights")) {
                let parts: Vec<&str> = p.trim_start_matches('/').split('/').collect();
                match parts.as_slice() {
                    ["meshes", m, "weights"] => (None, m.parse().ok()),
                    ["nodes", n, "weights"] => {
                        let node: Option<usize> = n.parse().ok();
                        (
                            node,
                            node.and_then(|n| nodes.get(n))
                                .and_then(|n| n.get("mesh"))
                                .and_then(Value::as_u64)
                                .map(|m| m as usize),
                        )
                    }
                    _ => continue,
                }
            } else {
                continue;
            };
            let sampler = ch.get("sampler").and_then(Value::as_u64).and_then(|s| samplers.get(s as usize));
            let interpolation =
                sampler.and_then(|s| s.get("interpolation")).and_then(Value::as_str).unwrap_or("LINEAR").to_owned();
            let keys = sampler
                .and_then(|s| s.get("input"))
                .and_then(Value::as_u64)
                .and_then(|a| accessors.get(a as usize))
                .and_then(|a| a.get("count"))
                .and_then(Value::as_u64);
            channels.push(WeightChannel { node, mesh, pointer: pointer.map(str::to_owned), interpolation, keys });
        }
        if !channels.is_empty() {
            out.push(AnimationReport {
                index: i,
                name: anim.get("name").and_then(Value::as_str).map(str::to_owned),
                channels,
            });
        }
    }
    out
}

/// The report as text for a terminal.
pub fn render_text(report: &AssetReport) -> String {
    let mut s = String::new();
    let list = |v: &[String]| if v.is_empty() { "none".to_owned() } else { v.join(", ") };
    let _ = writeln!(s, "generator: {}", report.generator.as_deref().unwrap_or("(none)"));
    let _ = writeln!(
        s,
        "extensions used: {}; required: {}",
        list(&report.extensions_used),
        list(&report.extensions_required)
    );
    let _ = writeln!(s, "meshes: {}", report.meshes.len());
    for m in &report.meshes {
        let _ = writeln!(
            s,
            "\nmesh {} {:?}: {}, {}, {}, {}, {} (names from {})",
            m.index,
            m.name.as_deref().unwrap_or(""),
            count(m.primitives.len(), "primitive", "primitives"),
            count(m.vertices, "vertex", "vertices"),
            count(m.nodes, "welded node", "welded nodes"),
            count(m.triangles, "triangle", "triangles"),
            count(m.targets.len(), "target", "targets"),
            m.names_from
        );
        let _ = writeln!(s, "  D = {}  σ(τ) = {}", m.diameter, m.sigma);
        if let Some(b) = m.bounds {
            let scene = m.scene_bounds.map_or(String::new(), |sb| {
                format!("; scene space {} to {}", places::point(sb.min), places::point(sb.max))
            });
            let _ = writeln!(s, "  bounds: {} to {} (mesh space){scene}", places::point(b.min), places::point(b.max));
        }
        let f = &m.face;
        let v = |a: [f32; 3]| format!("[{:.4}, {:.4}, {:.4}]", a[0], a[1], a[2]);
        let _ = writeln!(
            s,
            "  face frame: centre {}, left {}, up {}, forward {}, unit {:.5}{}",
            v(f.origin),
            v(f.left),
            v(f.up),
            v(f.forward),
            f.unit,
            if f.left_handed { " (left-handed: the Left targets are on the right)" } else { "" }
        );
        let _ = writeln!(
            s,
            "    from: mid-plane {}, left side {}, up {}, forward {}, centre and unit {}",
            f.sources[0], f.sources[1], f.sources[2], f.sources[3], f.sources[4]
        );
        let _ = writeln!(
            s,
            "    mirror match: median {:.2e} D, 95th percentile {:.2e} D, {:.1} % of nodes within 0.5 % of D",
            f.mirror_median,
            f.mirror_p95,
            100.0 * f.mirror_matched
        );
        for p in &m.primitives {
            let _ = writeln!(
                s,
                "  primitive {}: mode {}, {}, {}, material {}, attributes {}",
                p.index,
                p.mode,
                count(p.vertices, "vertex", "vertices"),
                count(p.triangles, "triangle", "triangles"),
                p.material.map_or("-".to_owned(), |m| m.to_string()),
                p.attributes.join(" ")
            );
        }
        for t in &m.targets {
            let _ = writeln!(
                s,
                "  target {:>3} {:<28} moves {:>16}, at most {:.6} ({})",
                t.index,
                t.name,
                count(t.moved_vertices, "vertex", "vertices"),
                t.max_displacement,
                t.attributes.join("+")
            );
            if let Some(place) = &t.moves_most {
                let scene = match (place.scene_centroid, place.scene_largest_at) {
                    (Some(c), Some(l)) => format!("; scene space {} and {}", places::point(c), places::point(l)),
                    _ => String::new(),
                };
                let _ = writeln!(
                    s,
                    "      moves most around {}, most at node {} {} (mesh space){scene}",
                    places::point(place.centroid),
                    place.largest_node,
                    places::point(place.largest_at)
                );
            }
        }
    }
    if !report.weight_animations.is_empty() {
        let _ = writeln!(s, "\nanimations on morph weights:");
        for a in &report.weight_animations {
            for c in &a.channels {
                let _ = writeln!(
                    s,
                    "  animation {} {:?}: mesh {} via {}, {}, {}",
                    a.index,
                    a.name.as_deref().unwrap_or(""),
                    c.mesh.map_or("?".to_owned(), |m| m.to_string()),
                    c.pointer
                        .clone()
                        .unwrap_or_else(|| format!("node {}", c.node.map_or("?".to_owned(), |n| n.to_string()))),
                    c.interpolation,
                    c.keys.map_or("? keys".to_owned(), |k| count(k as usize, "key", "keys"))
                );
            }
        }
    }
    if !report.vrm_expressions.is_empty() {
        let _ = writeln!(s, "\nVRM expressions: {} (use them in recipes as vrm:NAME)", report.vrm_expressions.len());
        for e in &report.vrm_expressions {
            let _ = writeln!(s, "  {}", vrm_line(report, e));
        }
    }
    for w in &report.warnings {
        let _ = writeln!(s, "{}: {w}", w.label());
    }
    s
}

/// One expression: name, version and preset, then every bind with the target's name.
fn vrm_line(report: &AssetReport, e: &vrm::Expression) -> String {
    let mut head = format!("{:<20} {}", e.name, e.version.label());
    match e.preset.as_deref() {
        Some(p) if e.app_name() != p => head += &format!(" preset {p} (VRM apps: {})", e.app_name()),
        Some(p) => head += &format!(" preset {p}"),
        None => head += " custom",
    }
    let target = |mesh: usize, index: usize| {
        report
            .meshes
            .get(mesh)
            .and_then(|m| m.targets.get(index))
            .map_or_else(|| format!("#{index} (missing)"), |t| format!("#{index} {}", t.name))
    };
    let mut binds: Vec<String> = e
        .morph_binds
        .iter()
        .map(|b| {
            let at = match b.node {
                Some(node) => format!("node {node} mesh {}", b.mesh),
                None => format!("mesh {}", b.mesh),
            };
            format!("{at} {} ×{}", target(b.mesh, b.index), b.weight)
        })
        .collect();
    if binds.is_empty() {
        binds.push("no morph target binds".to_owned());
    }
    let mut line = format!("{head}: {}", binds.join(", "));
    let (m, t) = (e.material_binds, e.texture_transform_binds);
    if m + t > 0 {
        line += &format!("; {m} material color, {t} texture transform binds (not used by morphmix)");
    }
    if e.is_binary {
        line += "; binary";
    }
    line
}
