//! Where a mesh's nodes are in the scene: `space: scene` positions and what `inspect`
//! reports beside mesh space.
//!
//! A mesh shown by a plain node is placed by that node's world matrix. A skinned mesh
//! is not: glTF ignores the transform of the node that shows it and places each vertex
//! by its joints, Σₖ wₖ · world(jointₖ) · inverseBind(jointₖ) · p. With no animation
//! applied that is the skinned rest pose viewers show (a VRoid avatar's mouth at y ≈ 1.5
//! m while its mesh space says 0.77), so that is what scene space means for it. A node
//! takes the pose of its first vertex; a vertex whose weights sum to 0, a missing or
//! malformed skin fall back to the node's world matrix.

use glam::{Mat4, Vec3};
use serde_json::Value;

use super::{attribute_values, local_matrix};
use crate::error::Result;
use crate::gltf::{accessor, Asset};
use crate::mesh::MeshModel;

/// The node that shows `mesh` first (depth-first through the default scene) with its
/// world matrix; `None` when no node of the default scene shows it.
pub(super) fn showing_node(asset: &Asset, mesh: usize) -> Option<(usize, Mat4)> {
    let nodes = asset.array("nodes");
    let scene = asset.json().get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
    let roots: Vec<usize> = asset
        .array("scenes")
        .get(scene)
        .and_then(|s| s.get("nodes"))
        .and_then(Value::as_array)
        .map(|r| r.iter().filter_map(|n| n.as_u64().map(|n| n as usize)).collect())
        .unwrap_or_default();
    let mut stack: Vec<(usize, Mat4)> = roots.into_iter().rev().map(|r| (r, Mat4::IDENTITY)).collect();
    // Each node once, by the first path to it: in a valid hierarchy there is one, and an
    // invalid one let through (a node with two parents, a loop) must not be walked once
    // per path, which can be exponentially many.
    let mut visited = vec![false; nodes.len()];
    while let Some((n, parent)) = stack.pop() {
        let Some(node) = nodes.get(n) else { continue };
        if std::mem::replace(&mut visited[n], true) {
            continue;
        }
        let world = parent * local_matrix(node);
        if node.get("mesh").and_then(Value::as_u64) == Some(mesh as u64) {
            return Some((n, world));
        }
        for c in node.get("children").and_then(Value::as_array).into_iter().flatten().rev() {
            if let Some(c) = c.as_u64() {
                stack.push((c as usize, world));
            }
        }
    }
    None
}

/// The world matrix of each of `wanted` (`None` for one that is not a node), from the
/// parent links of `children` (a node that is nobody's child is a root; a cycle stops at
/// identity). Only the wanted nodes are walked, each up to its root: a skin's joints,
/// not every node of a hierarchy that may be deep.
fn world_matrices(asset: &Asset, wanted: &[usize]) -> Vec<Option<Mat4>> {
    let nodes = asset.array("nodes");
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (i, node) in nodes.iter().enumerate() {
        for c in node.get("children").and_then(Value::as_array).into_iter().flatten() {
            if let Some(c) = c.as_u64().map(|c| c as usize).filter(|&c| c < nodes.len()) {
                parent[c] = Some(i);
            }
        }
    }
    let world = |mut n: usize| {
        let mut world = Mat4::IDENTITY;
        for _ in 0..=nodes.len() {
            world = local_matrix(&nodes[n]) * world;
            match parent[n] {
                Some(p) => n = p,
                None => return world,
            }
        }
        Mat4::IDENTITY
    };
    wanted.iter().map(|&n| (n < nodes.len()).then(|| world(n))).collect()
}

/// world(joint) · inverseBind(joint) for each joint of skin `skin`; `None` when the skin
/// is missing or malformed (then the mesh is placed like an unskinned one).
fn joint_matrices(asset: &Asset, skin: usize) -> Option<Vec<Mat4>> {
    let skin_json = asset.array("skins").get(skin)?;
    let joints: Vec<usize> = skin_json
        .get("joints")?
        .as_array()?
        .iter()
        .map(|j| j.as_u64().map(|j| j as usize))
        .collect::<Option<Vec<usize>>>()?;
    let worlds = world_matrices(asset, &joints);
    let inverse_binds: Vec<Mat4> = match skin_json.get("inverseBindMatrices").and_then(Value::as_u64) {
        Some(i) => {
            let (info, data) =
                accessor::read_f32(asset, i as usize, &format!("/skins/{skin}/inverseBindMatrices")).ok()?;
            if info.count < joints.len() || data.len() < 16 * joints.len() {
                return None;
            }
            data.chunks_exact(16).take(joints.len()).map(Mat4::from_cols_slice).collect()
        }
        None => vec![Mat4::IDENTITY; joints.len()],
    };
    worlds.into_iter().zip(inverse_binds).map(|(w, ib)| w.map(|w| w * ib)).collect()
}

/// Where the default scene places the nodes of a mesh, with no animation applied: what
/// `space: scene` selects in and what a preview of several meshes draws. The mesh is
/// shown by the first node that shows it, depth-first through the default scene.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    /// Every node by one matrix: the world matrix of the node that shows the mesh
    /// (identity when no node of the default scene shows it).
    Node(Mat4),
    /// A skinned mesh in its rest pose: per node, its first vertex's joint matrices
    /// (world · inverse bind) blended by its weights; a node without weights has the
    /// showing node's world matrix.
    Skinned(Vec<Mat4>),
}

impl Placement {
    /// The placement of `model`'s mesh in `asset`'s default scene. Fails only on
    /// malformed `JOINTS_n`/`WEIGHTS_n` accessors of a skinned mesh.
    pub fn of(asset: &Asset, model: &MeshModel) -> Result<Placement> {
        let shown = showing_node(asset, model.mesh_index());
        let world = shown.map_or(Mat4::IDENTITY, |(_, m)| m);
        let skin = shown.and_then(|(n, _)| asset.array("nodes")[n].get("skin")).and_then(Value::as_u64);
        let Some(joints) = skin.and_then(|s| joint_matrices(asset, s as usize)) else {
            return Ok(Placement::Node(world));
        };
        let has = |name: &str| model.primitives().iter().any(|p| p.attributes.iter().any(|a| a == name));
        let mut sets = Vec::new();
        for set in 0.. {
            let (j, w) = (format!("JOINTS_{set}"), format!("WEIGHTS_{set}"));
            if !has(&j) || !has(&w) {
                break;
            }
            sets.push((attribute_values(asset, model, &j)?, attribute_values(asset, model, &w)?));
        }
        Ok(Placement::Skinned(
            model
                .node_first_vertex()
                .iter()
                .map(|&(p, v)| {
                    let (p, v) = (p as usize, v as usize);
                    let mut sum = Mat4::ZERO;
                    let mut total = 0.0f32;
                    for (joint_sets, weight_sets) in &sets {
                        if let (Some((jw, jd)), Some((ww, wd))) = (&joint_sets[p], &weight_sets[p]) {
                            for k in 0..(*jw).min(*ww) {
                                let (joint, weight) = (jd[v * jw + k], wd[v * ww + k]);
                                if weight > 0.0 && joint >= 0.0 {
                                    if let Some(m) = joints.get(joint as usize) {
                                        sum += *m * weight;
                                        total += weight;
                                    }
                                }
                            }
                        }
                    }
                    if total > 0.0 {
                        sum * (1.0 / total)
                    } else {
                        world
                    }
                })
                .collect(),
        ))
    }

    /// One matrix for the whole mesh: the node's, or for a skinned mesh the mean of its
    /// nodes' rest-pose matrices — exact when they agree, as they do for a mesh bound in
    /// the pose it is modelled in (a head on its head and neck joints, teeth on the
    /// jaw's), and a fair average where a rest pose bends the mesh.
    pub fn representative(&self) -> Mat4 {
        match self {
            Placement::Node(m) => *m,
            Placement::Skinned(per_node) if per_node.is_empty() => Mat4::IDENTITY,
            Placement::Skinned(per_node) => {
                let sum = per_node.iter().fold(Mat4::ZERO, |a, m| a + *m);
                sum * (1.0 / per_node.len() as f32)
            }
        }
    }

    /// Where `position`, a position of node `node` in mesh space (neutral or moved by
    /// morph targets, which glTF applies before skinning), lands in the scene. A node
    /// past the end of a skinned placement stays where it is.
    pub fn place(&self, node: usize, position: Vec3) -> Vec3 {
        match self {
            Placement::Node(m) => m.transform_point3(position),
            Placement::Skinned(per_node) => per_node.get(node).map_or(position, |m| m.transform_point3(position)),
        }
    }
}

/// The scene-space position of every node of `model`, whose mesh-space positions are
/// `positions` (one per node): skinned rest pose for a skinned mesh, else the showing
/// node's world matrix (identity when no node shows the mesh).
pub fn scene_positions(asset: &Asset, model: &MeshModel, positions: &[Vec3]) -> Result<Vec<Vec3>> {
    let placement = Placement::of(asset, model)?;
    Ok(positions.iter().enumerate().map(|(n, &p)| placement.place(n, p)).collect())
}
