//! Where things are, for a user placing regions: a mesh's bounds and, per morph target,
//! where it moves most, in mesh space and in scene space (as `space: scene` reads it,
//! skinned rest pose included; see `select/scene.rs`).
//!
//! A target's *moving nodes* are the nodes it moves by at least a tenth of its own
//! largest displacement: relative, so that the tiny noise some exporters leave on every
//! vertex does not pull the centroid to the middle of the body.

use glam::Vec3;
use serde::Serialize;

use crate::mesh::MeshModel;

/// The share of a target's largest displacement from which a node counts as moving.
pub const MOVING_SHARE: f32 = 0.1;

/// An axis-aligned box, `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// Smallest coordinates.
    pub min: [f32; 3],
    /// Largest coordinates.
    pub max: [f32; 3],
}

impl Bounds {
    /// The bounds of `points`; `None` when there are none.
    pub fn of(points: &[Vec3]) -> Option<Bounds> {
        let first = *points.first()?;
        let (lo, hi) = points.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        Some(Bounds { min: lo.to_array(), max: hi.to_array() })
    }
}

/// Where one target moves most.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetPlace {
    /// Centroid of the moving nodes (mesh space).
    pub centroid: [f32; 3],
    /// The node that moves most (the first of equals).
    pub largest_node: usize,
    /// Its neutral position (mesh space).
    pub largest_at: [f32; 3],
    /// The centroid in scene space, when scene space differs from mesh space.
    pub scene_centroid: Option<[f32; 3]>,
    /// The largest node's position in scene space, likewise.
    pub scene_largest_at: Option<[f32; 3]>,
}

/// Where target `t` moves most; `None` for a target that moves no node. `neutral` and
/// `scene` are per-node positions (`scene` only when it differs from mesh space).
pub fn target_place(model: &MeshModel, t: usize, neutral: &[Vec3], scene: Option<&[Vec3]>) -> Option<TargetPlace> {
    let lengths: Vec<f32> = model
        .node_first_vertex()
        .iter()
        .map(|&(p, v)| model.primitives()[p as usize].position_delta(t, v as usize).length())
        .collect();
    let (largest_node, largest) =
        lengths.iter().enumerate().fold((0, 0.0f32), |(bi, bl), (i, &l)| if l > bl { (i, l) } else { (bi, bl) });
    if largest <= 0.0 || !largest.is_finite() {
        return None;
    }
    let moving: Vec<usize> = (0..lengths.len()).filter(|&i| lengths[i] >= MOVING_SHARE * largest).collect();
    let centroid_of = |points: &[Vec3]| -> [f32; 3] {
        let sum = moving.iter().fold(glam::DVec3::ZERO, |acc, &i| acc + points[i].as_dvec3());
        (sum / moving.len() as f64).as_vec3().to_array()
    };
    Some(TargetPlace {
        centroid: centroid_of(neutral),
        largest_node,
        largest_at: neutral[largest_node].to_array(),
        scene_centroid: scene.map(centroid_of),
        scene_largest_at: scene.map(|s| s[largest_node].to_array()),
    })
}

/// `[x, y, z]` with four decimals, for the text report.
pub fn point(p: [f32; 3]) -> String {
    format!("[{:.4}, {:.4}, {:.4}]", p[0], p[1], p[2])
}
