//! Left/right splits of a symmetric target (docs/method.md §11.2).
//!
//! The left half's weight at a node at signed distance s from the mid-plane (face
//! units, positive on the character's left) is the smoothstep
//! w_L = t²(3 − 2t), t = clamp(s / W + ½, 0, 1), over the band |s| ≤ W/2; the right
//! half's is w_R = 1 − w_L, computed from w_L so that the two add up to exactly 1 at
//! every node. On the plane (within 1e-6 of D, the weld tolerance) t = ½ and
//! w_L = w_R = ½ exactly. Each half's deltas —
//! POSITION, NORMAL and TANGENT alike — are the target's times its weight, so left +
//! right is the original target to float rounding.

use super::Face;
use crate::compose::PrimitiveDeltas;
use crate::mesh::MeshModel;

/// A target counts as one-sided when the smaller half carries less than this share of
/// its movement (summed displacement).
pub const ONE_SIDED_SHARE: f32 = 0.05;

/// Nodes this close to the mid-plane (share of D; the weld tolerance) weigh ½ on
/// each side.
pub const ON_PLANE_OF_D: f32 = 1e-6;

/// How a split is cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitParams {
    /// Width of the transition band across the mid-plane, in face units.
    pub width: f32,
}

/// One half of a split target.
#[derive(Debug, Clone)]
pub struct SplitHalf {
    /// The half's weight per node.
    pub weights: Vec<f32>,
    /// Deltas per primitive.
    pub deltas: Vec<PrimitiveDeltas>,
}

/// The two halves of a split target.
#[derive(Debug, Clone)]
pub struct SplitPlan {
    /// The character's left half.
    pub left: SplitHalf,
    /// The right half (weights 1 − left's).
    pub right: SplitHalf,
    /// Share of the movement on the smaller side.
    pub smaller_share: f32,
}

/// Why a target was not split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SplitSkip {
    /// It moves no node.
    Still,
    /// It is already one-sided: the smaller half carries this share of its movement.
    OneSided(f32),
}

/// The left weight at signed distance `s` (face units) for band width `width`.
pub fn left_weight(s: f32, width: f32) -> f32 {
    if width <= 0.0 {
        return if s > 0.0 {
            1.0
        } else if s < 0.0 {
            0.0
        } else {
            0.5
        };
    }
    let t = (s / width + 0.5).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Splits glTF target `target` of `model` across `face`'s mid-plane.
pub fn plan_split(
    model: &MeshModel,
    face: &Face,
    target: usize,
    params: SplitParams,
) -> std::result::Result<SplitPlan, SplitSkip> {
    // Within the weld tolerance of the plane a node is on it: ½ exactly, however the
    // asset rounded its centre line.
    let on_plane = ON_PLANE_OF_D * face.frame.diameter / face.frame.unit;
    let left: Vec<f32> = face
        .neutral()
        .iter()
        .map(|p| {
            let s = face.frame.side(*p);
            left_weight(if s.abs() <= on_plane { 0.0 } else { s }, params.width)
        })
        .collect();
    let right: Vec<f32> = left.iter().map(|w| 1.0 - w).collect();
    let (mut mass_left, mut mass_right) = (0.0f64, 0.0f64);
    if let Some(i) = face.measured(target) {
        for ((&d, &wl), &wr) in face.displacement(i).iter().zip(&left).zip(&right) {
            mass_left += f64::from(d * wl);
            mass_right += f64::from(d * wr);
        }
    }
    let total = mass_left + mass_right;
    if total <= 0.0 {
        return Err(SplitSkip::Still);
    }
    let smaller_share = (mass_left.min(mass_right) / total) as f32;
    if smaller_share < ONE_SIDED_SHARE {
        return Err(SplitSkip::OneSided(smaller_share));
    }
    let half = |weights: Vec<f32>| {
        let deltas = model
            .primitives()
            .iter()
            .zip(model.node_of_vertex())
            .map(|(prim, nodes)| {
                let attributes = prim.targets.get(target);
                let scale = |values: &[glam::Vec3]| -> Vec<glam::Vec3> {
                    values.iter().zip(nodes).map(|(d, &n)| *d * weights[n as usize]).collect()
                };
                PrimitiveDeltas {
                    position: attributes
                        .and_then(|a| a.position.as_deref())
                        .map_or_else(|| vec![glam::Vec3::ZERO; prim.n_vertices()], scale),
                    normal: attributes.and_then(|a| a.normal.as_deref()).map(scale),
                    tangent: attributes.and_then(|a| a.tangent.as_deref()).map(scale),
                }
            })
            .collect();
        SplitHalf { weights, deltas }
    };
    Ok(SplitPlan { left: half(left), right: half(right), smaller_share })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_a_partition_of_unity_with_one_half_on_the_plane() {
        assert_eq!(left_weight(0.0, 0.2), 0.5);
        assert_eq!(left_weight(0.1, 0.2), 1.0);
        assert_eq!(left_weight(-0.1, 0.2), 0.0);
        assert_eq!(left_weight(0.0, 0.0), 0.5);
        for s in [-0.3f32, -0.05, -0.01, 0.0, 0.02, 0.07] {
            let w = left_weight(s, 0.2);
            assert!((0.0..=1.0).contains(&w));
            assert!((w - (1.0 - left_weight(-s, 0.2))).abs() < 1e-6, "symmetric at {s}");
        }
    }
}
