//! Composite targets (docs/method.md §5): mixing expressions with region weights.
//!
//! For a recipe entry with base expression E0 and regions r (target E_r, strength s_r,
//! weights w_r per node):
//!
//! `P = P_E0 + Σ_r s_r · w̃_r · (P_Er − P_E0)`
//!
//! where `w̃ = w` while the weights at a node sum to at most 1 and are scaled to sum 1
//! where they exceed it (`overlap: normalize`), `add` keeps the raw sums and `max` keeps
//! only the strongest region. That is the `replace` blend, the paper's Fig. 7: a region
//! morphs from the base toward its target. Under the `add` blend (docs/method.md §5) a
//! region instead layers its target's own delta from neutral on top of the base,
//! `P = P_E0 + Σ_r s_r · w̃_r · (P_Er − P_neutral)`, as ARKit-style targets (each a delta
//! from neutral) are meant to be combined. Everything is computed in delta space per glTF
//! vertex (the base position cancels), so inside a selection the result is the target's
//! delta to the last bit under `replace` (E0's delta plus the target's under `add`), and
//! where every weight is 0 it is E0's delta exactly. NORMAL and TANGENT deltas are blended
//! with the same weights.

use glam::Vec3;
use rayon::prelude::*;

use crate::mesh::{Expression, MeshModel, Primitive, TargetAttributes};

/// How overlapping regions combine at a node.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Overlap {
    /// Scale the weights to sum 1 where they exceed 1 (default).
    #[default]
    Normalize,
    /// Keep the raw weights, even where they sum above 1.
    Add,
    /// Keep only the region with the highest weight (the first one on ties).
    Max,
}

/// How a region's target enters the composite.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Blend {
    /// Morph from the base toward the target: P_Er − P_E0 (the paper's Fig. 7).
    #[default]
    Replace,
    /// Add the target's own delta from neutral on top of the base: P_Er − P_neutral.
    Add,
}

/// One region's contribution to a composite.
#[derive(Debug, Clone)]
pub struct RegionMix<'a> {
    /// The expression the region morphs toward.
    pub target: &'a Expression,
    /// Strength s_r.
    pub strength: f32,
    /// Weight per node (the refined falloff).
    pub weights: &'a [f32],
    /// Replace the base by the target, or add the target's delta to it.
    pub blend: Blend,
}

/// Deltas of a composite target on one primitive.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PrimitiveDeltas {
    /// POSITION deltas from the neutral mesh.
    pub position: Vec<Vec3>,
    /// NORMAL deltas, when any source expression has them on this primitive.
    pub normal: Option<Vec<Vec3>>,
    /// TANGENT deltas, likewise.
    pub tangent: Option<Vec<Vec3>>,
}

/// The effective weight of each region at each node after the overlap rule
/// (`w̃_r`, before strength). Returned region-major: `out[r][node]`.
pub fn overlap_weights(regions: &[&[f32]], n_nodes: usize, overlap: Overlap) -> Vec<Vec<f32>> {
    let mut out: Vec<Vec<f32>> = regions.iter().map(|w| w.to_vec()).collect();
    for node in 0..n_nodes {
        match overlap {
            Overlap::Add => {}
            Overlap::Normalize => {
                let sum: f32 = regions.iter().map(|w| w[node]).sum();
                if sum > 1.0 {
                    for r in out.iter_mut() {
                        r[node] /= sum;
                    }
                }
            }
            Overlap::Max => {
                let mut best: Option<usize> = None;
                for (r, w) in regions.iter().enumerate() {
                    if best.is_none_or(|b| w[node] > regions[b][node]) {
                        best = Some(r);
                    }
                }
                for (r, w) in out.iter_mut().enumerate() {
                    if Some(r) != best {
                        w[node] = 0.0;
                    }
                }
            }
        }
    }
    out
}

type Channel = fn(&TargetAttributes) -> Option<&[Vec3]>;

fn expression_delta(prim: &Primitive, expression: &Expression, channel: Channel, v: usize) -> Vec3 {
    expression.terms.iter().fold(Vec3::ZERO, |acc, &(t, w)| match prim.targets.get(t).and_then(channel) {
        Some(d) => acc + w * d[v],
        None => acc,
    })
}

fn uses_channel(prim: &Primitive, expressions: &[&Expression], channel: Channel) -> bool {
    expressions.iter().any(|e| e.terms.iter().any(|&(t, _)| prim.targets.get(t).and_then(channel).is_some()))
}

/// The composite's deltas on every primitive of `model`.
///
/// `regions` carry per-node weights; the overlap rule is applied first, then strengths.
pub fn compose(
    model: &MeshModel,
    base: &Expression,
    regions: &[RegionMix<'_>],
    overlap: Overlap,
) -> Vec<PrimitiveDeltas> {
    let weights: Vec<&[f32]> = regions.iter().map(|r| r.weights).collect();
    let effective = overlap_weights(&weights, model.n_nodes(), overlap);
    let mut expressions: Vec<&Expression> = vec![base];
    expressions.extend(regions.iter().map(|r| r.target));
    debug_assert!(
        expressions.iter().all(|e| model.values_checked(&e.terms)),
        "target values read before they were checked"
    );
    let position: Channel = |a| a.position.as_deref();
    let normal: Channel = |a| a.normal.as_deref();
    let tangent: Channel = |a| a.tangent.as_deref();
    // Primitives in parallel: a one-region build has little else to run meanwhile.
    model
        .primitives()
        .par_iter()
        .zip(model.node_of_vertex())
        .map(|(prim, nodes)| {
            let blend = |channel: Channel| -> Vec<Vec3> {
                (0..prim.n_vertices())
                    .map(|v| {
                        let node = nodes[v] as usize;
                        let from = expression_delta(prim, base, channel, v);
                        let mut active = regions
                            .iter()
                            .zip(&effective)
                            .map(|(r, w)| (r, r.strength * w[node]))
                            .filter(|&(_, k)| k != 0.0);
                        let step = |r: &RegionMix<'_>| {
                            let to = expression_delta(prim, r.target, channel, v);
                            match r.blend {
                                Blend::Replace => to - from,
                                Blend::Add => to,
                            }
                        };
                        match (active.next(), active.next()) {
                            (None, _) => from,
                            // One region at full weight: exactly its target, without rounding.
                            (Some((r, 1.0)), None) if r.blend == Blend::Replace => {
                                expression_delta(prim, r.target, channel, v)
                            }
                            (first, second) => first
                                .into_iter()
                                .chain(second)
                                .chain(active)
                                .fold(from, |acc, (r, k)| acc + k * step(r)),
                        }
                    })
                    .collect()
            };
            PrimitiveDeltas {
                position: blend(position),
                normal: (prim.normals.is_some() && uses_channel(prim, &expressions, normal)).then(|| blend(normal)),
                tangent: (prim.has_tangents && uses_channel(prim, &expressions, tangent)).then(|| blend(tangent)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_rules() {
        let a = [0.8f32, 0.5, 0.0, 0.6];
        let b = [0.6f32, 0.5, 0.0, 0.6];
        let n = overlap_weights(&[&a, &b], 4, Overlap::Normalize);
        let sum = 0.8f32 + 0.6;
        assert_eq!(n[0][0], 0.8 / sum);
        assert_eq!(n[1][0], 0.6 / sum);
        assert_eq!((n[0][1], n[1][1]), (0.5, 0.5), "a sum of exactly 1 is kept");
        let add = overlap_weights(&[&a, &b], 4, Overlap::Add);
        assert_eq!(add[0], a.to_vec());
        let max = overlap_weights(&[&a, &b], 4, Overlap::Max);
        assert_eq!((max[0][0], max[1][0]), (0.8, 0.0));
        assert_eq!((max[0][3], max[1][3]), (0.6, 0.0), "ties go to the first region");
    }
}
