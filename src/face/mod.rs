//! The face of a mesh (docs/method.md §11): its frame, its named regions and the
//! left/right split of its targets, all derived from the asset itself.
//!
//! A character's coordinates say little about its face: one exporter writes −Z up under
//! a node rotation, another centimetres, another puts the head at 1.6 m. What does not
//! change from asset to asset is what the standard expression targets (ARKit's names)
//! move. [`Face::build`] measures that once per mesh: each standard target's
//! displacement per node, and from those and the neutral mesh the [`FaceFrame`]
//! (`frame.rs`). Presets (`presets.rs`) and splits (`split.rs`) read only the `Face`,
//! so they mean the same part of the face on every head.
//!
//! Pure: slices in, values out; no recipe types (the build resolves those) and no
//! document access beyond the mesh model.

mod frame;
pub mod presets;
pub mod split;

use glam::{Mat4, Vec3};

pub use frame::{FaceFrame, FrameSource, MirrorMatch};
pub use presets::{preset_nodes, PRESET_NAMES};

pub use split::{plan_split, SplitHalf, SplitParams, SplitPlan, SplitSkip};

use crate::mesh::{Expression, MeshModel};
use crate::names::canonical_key;

/// How far each standard target moves each node of one mesh, and the frame derived
/// from them.
#[derive(Debug, Clone)]
pub struct Face {
    /// The face frame in mesh space.
    pub frame: FaceFrame,
    neutral: Vec<Vec3>,
    /// (canonical key, target index, displacement per node), in target order.
    moves: Vec<(String, usize, Vec<f32>)>,
    /// Per move, the largest displacement that thresholds are relative to: the move's
    /// own, or over every mesh of a character ([`Face::build_set`]), in this mesh's
    /// units.
    largest: Vec<f32>,
    /// Part of a character of several meshes, where a region may lie on other meshes.
    in_set: bool,
}

impl Face {
    /// Measures the face of `model`. `scene` is the world matrix of the node that shows
    /// the mesh; only the fallback frame (glTF's +Y up, +Z forward) reads it.
    pub fn build(model: &MeshModel, scene: Mat4) -> Face {
        let mut face = Face::measure(model);
        let triangles = node_triangles(model);
        face.frame = frame::estimate(&face, &triangles, scene);
        face
    }

    /// The faces of a character made of several meshes (head, teeth, eyes…), each
    /// `(model, world matrix)`: one frame from all of them together in scene space, and
    /// thresholds relative to each target's largest displacement over the whole set, so
    /// the teeth's `jawOpen` counts as much of the mouth as the chin's. Each returned
    /// face is in its own mesh's space; a uniform scale per node is assumed.
    pub fn build_set(parts: &[(&MeshModel, Mat4)]) -> Vec<Face> {
        let mut faces: Vec<Face> = parts.iter().map(|(m, _)| Face::measure(m)).collect();
        let scales: Vec<f32> = parts
            .iter()
            .map(|(_, w)| {
                let det = glam::Mat3::from_mat4(*w).determinant().abs().cbrt();
                if det.is_finite() && det > 0.0 {
                    det
                } else {
                    1.0
                }
            })
            .collect();
        let mut keys: Vec<String> = Vec::new();
        for face in &faces {
            for (k, _, _) in &face.moves {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        let (mut neutral, mut triangles) = (Vec::new(), Vec::new());
        for (face, (model, world)) in faces.iter().zip(parts) {
            let offset = neutral.len() as u32;
            neutral.extend(face.neutral.iter().map(|p| world.transform_point3(*p)));
            triangles.extend(node_triangles(model).into_iter().map(|t| t.map(|n| n + offset)));
        }
        let mut moves = Vec::new();
        for (i, key) in keys.iter().enumerate() {
            let mut disp = Vec::with_capacity(neutral.len());
            for (face, &scale) in faces.iter().zip(&scales) {
                match face.moves.iter().find(|(k, _, _)| k == key) {
                    Some((_, _, d)) => disp.extend(d.iter().map(|x| x * scale)),
                    None => disp.extend(std::iter::repeat_n(0.0, face.neutral.len())),
                }
            }
            moves.push((key.clone(), i, disp));
        }
        let largest = moves.iter().map(|(_, _, d)| d.iter().copied().fold(0.0f32, f32::max)).collect();
        let mut all =
            Face { frame: FaceFrame::fallback(&neutral, Mat4::IDENTITY), neutral, moves, largest, in_set: false };
        all.frame = frame::estimate(&all, &triangles, Mat4::IDENTITY);
        for ((face, (_, world)), &scale) in faces.iter_mut().zip(parts).zip(&scales) {
            for (i, (key, _, _)) in face.moves.iter().enumerate() {
                if let Some(j) = all.moves.iter().position(|(k, _, _)| k == key) {
                    face.largest[i] = all.largest[j] / scale;
                }
            }
            face.frame = all.frame.in_space_of(*world, scale);
            face.in_set = true;
        }
        faces
    }

    /// The displacements of every named target, with a fallback frame.
    fn measure(model: &MeshModel) -> Face {
        let neutral = model.neutral_positions();
        let moves: Vec<(String, usize, Vec<f32>)> = (0..model.n_targets())
            .filter_map(|t| {
                let name = model.target_names().get(t).cloned().flatten()?;
                let moved = model.expression_positions(&Expression::target(t));
                let disp = moved.iter().zip(&neutral).map(|(a, b)| a.distance(*b)).collect();
                Some((canonical_key(&name), t, disp))
            })
            .collect();
        let largest = moves.iter().map(|(_, _, d)| d.iter().copied().fold(0.0f32, f32::max)).collect();
        Face { frame: FaceFrame::fallback(&neutral, Mat4::IDENTITY), neutral, moves, largest, in_set: false }
    }

    /// Whether this mesh is one of a character's several ([`Face::build_set`]): a preset
    /// may then select nothing here and lie on the other meshes.
    pub fn in_set(&self) -> bool {
        self.in_set
    }

    /// Neutral positions per node (mesh space).
    pub fn neutral(&self) -> &[Vec3] {
        &self.neutral
    }

    /// The targets a standard name stands for on this mesh: the target of that name
    /// (by [`canonical_key`]), or else, for a name without a side, its `Left` and `Right`
    /// halves (ICT's `cheekPuff_L`/`_R` for ARKit's `cheekPuff`).
    pub fn targets_for(&self, name: &str) -> Vec<usize> {
        let key = canonical_key(name);
        let exact: Vec<usize> = self.moves.iter().position(|(k, _, _)| *k == key).into_iter().collect();
        if !exact.is_empty() || key.ends_with("left") || key.ends_with("right") {
            return exact;
        }
        [format!("{key}left"), format!("{key}right")]
            .iter()
            .filter_map(|k| self.moves.iter().position(|(m, _, _)| m == k))
            .collect()
    }

    /// Displacement per node of the `i`-th measured target (an index from
    /// [`Face::targets_for`]).
    pub fn displacement(&self, i: usize) -> &[f32] {
        &self.moves[i].2
    }

    /// The glTF target index of the `i`-th measured target.
    pub fn target_index(&self, i: usize) -> usize {
        self.moves[i].1
    }

    /// The measured target of glTF index `target`, if it has a name.
    pub fn measured(&self, target: usize) -> Option<usize> {
        self.moves.iter().position(|(_, t, _)| *t == target)
    }

    /// The nodes that any of `names` moves by at least `fraction` of that target's own
    /// largest displacement (none when no name is found or the target moves nothing, on
    /// this mesh or, for a character, on any of its meshes).
    pub fn moved_by(&self, names: &[&str], fraction: f32) -> Option<Vec<bool>> {
        let found: Vec<usize> = names.iter().flat_map(|n| self.targets_for(n)).collect();
        let mut out = vec![false; self.neutral.len()];
        let mut any = false;
        for i in found {
            let disp = self.displacement(i);
            let largest = self.largest[i];
            if largest <= 0.0 {
                continue;
            }
            // The target moves the face somewhere: on one mesh of a character (the eyes,
            // for jawOpen) that may be no node of this mesh, which selects nothing here.
            any = true;
            for (o, &d) in out.iter_mut().zip(disp) {
                if d > 0.0 && d >= fraction * largest {
                    *o = true;
                }
            }
        }
        any.then_some(out)
    }

    /// Displacement-weighted centroid of what `names` move (at least `fraction` of each
    /// target's largest displacement).
    pub fn centroid_of(&self, names: &[&str], fraction: f32) -> Option<Vec3> {
        let mut sum = glam::DVec3::ZERO;
        let mut total = 0.0f64;
        for i in names.iter().flat_map(|n| self.targets_for(n)) {
            let disp = self.displacement(i);
            let largest = self.largest[i];
            for (p, &d) in self.neutral.iter().zip(disp) {
                if largest > 0.0 && d >= fraction * largest {
                    sum += p.as_dvec3() * f64::from(d);
                    total += f64::from(d);
                }
            }
        }
        (total > 0.0).then(|| (sum / total).as_vec3())
    }

    /// Positions in face coordinates (see [`FaceFrame::to_face`]).
    pub fn face_positions(&self) -> Vec<Vec3> {
        self.neutral.iter().map(|p| self.frame.to_face(*p)).collect()
    }
}

/// Whether a target name names one side (`eyeBlinkLeft`, `eyeBlink_L`, `L_eyeBlink`…).
pub fn names_a_side(name: &str) -> bool {
    let key = canonical_key(name);
    key.ends_with("left") || key.ends_with("right")
}

/// The triangles of every primitive as node triples, each rotated to start at its
/// smallest node (winding kept) and all sorted: the frame sums over them in f64, and a
/// sum in this order does not depend on how the file orders triangles or corners
/// (nodes are numbered by position, docs/method.md §2).
fn node_triangles(model: &MeshModel) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(model.triangle_count());
    for (prim, nodes) in model.primitives().iter().zip(model.node_of_vertex()) {
        out.extend(prim.triangles.iter().map(|t| {
            let [a, b, c] = t.map(|v| nodes[v as usize]);
            if a <= b && a <= c {
                [a, b, c]
            } else if b <= c {
                [b, c, a]
            } else {
                [c, a, b]
            }
        }));
    }
    out.sort_unstable();
    out
}
