//! Energy and Hausdorff distance: Ilie, Negrescu and Stanomir, *Energy minimization tool
//! for generating composite facial expressions in 3D facial animations*, §2 and §4
//! (eqs. 1, 2, 3, 4), read as docs/method.md §4 fixes it.
//!
//! [`energy`] (eq. 1) is how far a node travels at weight w; [`total_energy`] (eq. 2)
//! sums it outside the selection. [`hausdorff`] (eq. 3) and [`hausdorff_two_sided`]
//! (eq. 4) measure point sets; the refinement ([`super::refine`]) compares ring n − 1 of
//! a border node before and after with them.
//!
//! Distances and energies are in model units. Degenerate input: empty sets follow the
//! max–min definitions (HD(∅, B) = 0, HD(A, ∅) = +∞ for non-empty A); NaN distances are
//! skipped by the minimum, so a point with NaN coordinates has no nearest point and makes
//! the distance +∞. Nothing here panics.

use glam::Vec3;

/// E_v(w) = w · ‖p_in − p_t‖ (eq. 1): the distance node v travels at weight w, in model
/// units.
pub fn energy(w: f32, p_in: Vec3, p_t: Vec3) -> f32 {
    w * p_in.distance(p_t)
}

/// E_T = Σ E_v(w_v) over the nodes outside the selection (eq. 2), in model units.
///
/// Nodes with weight 0 add nothing (and so cannot turn the sum into NaN through 0 · ∞).
/// Summed in f64 in node order, so the value is reproducible. Slices are read up to the
/// shortest one.
pub fn total_energy(weights: &[f32], p_in: &[Vec3], p_t: &[Vec3], selected: &[bool]) -> f32 {
    let mut sum = 0.0f64;
    for (((&w, &a), &b), &s) in weights.iter().zip(p_in).zip(p_t).zip(selected) {
        if !s && w != 0.0 {
            sum += f64::from(energy(w, a, b));
        }
    }
    sum as f32
}

/// HD(A, B) = max over a ∈ A of min over b ∈ B of ‖a − b‖ (eq. 3): one-sided, so
/// HD(A, B) ≠ HD(B, A) in general. 0 for an empty A, +∞ for a non-empty A and empty B.
pub fn hausdorff(a: &[Vec3], b: &[Vec3]) -> f32 {
    directed_squared(a, b, 0.0, f32::INFINITY).sqrt()
}

/// HD_s(A, B) = max(HD(A, B), HD(B, A)) (eq. 4), the symmetric Hausdorff distance.
pub fn hausdorff_two_sided(a: &[Vec3], b: &[Vec3]) -> f32 {
    hausdorff_two_sided_until(a, b, f32::INFINITY)
}

/// Eq. 4 for a caller that only needs to know whether HD_s reaches `stop`: returns HD_s
/// exactly when HD_s < `stop`, else some value from `stop` up to HD_s. Refinement passes the
/// largest energy it must compare, so sets far apart cost little.
fn hausdorff_two_sided_until(a: &[Vec3], b: &[Vec3], stop: f32) -> f32 {
    let bound = box_lower_bound(&Bounds::of(a.iter().copied()), &Bounds::of(b.iter().copied()));
    if bound >= stop {
        return bound;
    }
    hausdorff_two_sided_scan(a, b, stop)
}

/// [`hausdorff_two_sided_until`] without the bounding-box test.
pub(super) fn hausdorff_two_sided_scan(a: &[Vec3], b: &[Vec3], stop: f32) -> f32 {
    let forward = directed_squared(a, b, 0.0, stop);
    if forward.sqrt() >= stop {
        return forward.sqrt();
    }
    // Only a backward value above the forward one changes the maximum.
    directed_squared(b, a, forward, stop).sqrt()
}

/// max(floor_sq, HD(A, B)²), exact, by early breaking (Taha and Hanbury 2015): the scan of
/// B for one a stops as soon as a point within the running maximum turns up, because that
/// a can no longer raise it. The scan starts at a's own index, where the point that
/// corresponds to a sits when A and B are one ring in two poses. Returns early once the
/// root of the running maximum reaches `stop`.
fn directed_squared(a: &[Vec3], b: &[Vec3], floor_sq: f32, stop: f32) -> f32 {
    let mut max_sq = floor_sq;
    for (i, &pa) in a.iter().enumerate() {
        let start = if b.is_empty() { 0 } else { i % b.len() };
        let mut min_sq = f32::INFINITY;
        for &pb in b[start..].iter().chain(&b[..start]) {
            let d = pa.distance_squared(pb);
            // A NaN distance fails the comparison, so it is skipped.
            if d < min_sq {
                min_sq = d;
                if min_sq <= max_sq {
                    break;
                }
            }
        }
        if min_sq > max_sq {
            max_sq = min_sq;
            // Compared after the root, so the early answer is never below `stop`.
            if max_sq.sqrt() >= stop {
                break;
            }
        }
    }
    max_sq
}

/// An axis-aligned bounding box; empty when `lo` > `hi`.
pub(super) struct Bounds {
    lo: Vec3,
    hi: Vec3,
}

impl Bounds {
    pub(super) const EMPTY: Bounds = Bounds { lo: Vec3::INFINITY, hi: Vec3::NEG_INFINITY };

    /// NaN coordinates are left out (`min`/`max` ignore them).
    pub(super) fn add(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }

    fn of(points: impl Iterator<Item = Vec3>) -> Bounds {
        let mut bounds = Bounds::EMPTY;
        points.for_each(|p| bounds.add(p));
        bounds
    }
}

/// A lower bound on HD_s(A, B) from the bounding boxes of A and B: each side of one box
/// lies within HD_s of the same side of the other, since every point of one set has a
/// point of the other within HD_s. One pass, no gathering, and it settles most rings that
/// move rigidly.
pub(super) fn box_lower_bound(a: &Bounds, b: &Bounds) -> f32 {
    let gap = (a.lo - b.lo).abs().max((a.hi - b.hi).abs()).max_element();
    // An empty box, NaN or ∞ − ∞ says nothing; 0 is always a lower bound. The margin keeps
    // the bound below HD_s as computed in floats, whose distances round by a few ulps.
    if gap.is_finite() {
        gap * (1.0 - 8.0 * f32::EPSILON)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn v(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn energy_eq1_and_total_eq2() {
        // 0.5·‖(0, 3, 4)‖ = 0.5·5 = 2.5
        assert_eq!(energy(0.5, v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0)), 2.5);
        assert_eq!(energy(0.0, v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0)), 0.0);
        // Nodes 1 and 2 outside the selection: 0.5·2 + 0.25·4 = 2; node 0 (selected, 1·1) and
        // node 3 (weight 0, infinitely far) add nothing.
        let p_in = [v(0.0, 0.0, 0.0); 4];
        let p_t = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(0.0, 4.0, 0.0), v(f32::INFINITY, 0.0, 0.0)];
        let total = total_energy(&[1.0, 0.5, 0.25, 0.0], &p_in, &p_t, &[true, false, false, false]);
        assert_eq!(total, 2.0);
    }

    #[test]
    fn hausdorff_eq3_eq4() {
        let a = [v(0.0, 0.0, 0.0), v(4.0, 0.0, 0.0)];
        let b = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(10.0, 0.0, 0.0)];
        // (A, B, HD(A,B), HD(B,A), HD_s)
        // A→B: 0 → min(1, 2, 10) = 1; 4 → min(3, 2, 6) = 2; max 2.
        // B→A: 1 → 1; 2 → 2; 10 → 6; max 6.
        type Case<'a> = (&'a [Vec3], &'a [Vec3], f32, f32, f32);
        let cases: [Case; 5] = [
            (&a, &b, 2.0, 6.0, 6.0),
            // {0, (1,0,0)} vs {0}: 1 one way, 0 the other.
            (&[v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0)], &[v(0.0, 0.0, 0.0)], 1.0, 0.0, 1.0),
            // Single points: their distance, √(9 + 16) = 5.
            (&[v(0.0, 0.0, 0.0)], &[v(3.0, 4.0, 0.0)], 5.0, 5.0, 5.0),
            // Equal sets in another order.
            (&[v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)], &[v(0.0, 1.0, 0.0), v(1.0, 0.0, 0.0)], 0.0, 0.0, 0.0),
            // Empty A: 0 forward, ∞ backward.
            (&[], &[v(0.0, 0.0, 0.0)], 0.0, f32::INFINITY, f32::INFINITY),
        ];
        for (i, (a, b, ab, ba, s)) in cases.into_iter().enumerate() {
            assert_eq!(hausdorff(a, b), ab, "case {i} HD(A, B)");
            assert_eq!(hausdorff(b, a), ba, "case {i} HD(B, A)");
            assert_eq!(hausdorff_two_sided(a, b), s, "case {i} HD_s");
            assert_eq!(hausdorff_two_sided(b, a), s, "case {i} HD_s symmetric");
        }
        assert_eq!(hausdorff(&[], &[]), 0.0);
        // A NaN point has no nearest point.
        assert_eq!(hausdorff(&[Vec3::NAN], &[v(0.0, 0.0, 0.0)]), f32::INFINITY);
        assert_eq!(hausdorff(&[v(0.0, 0.0, 0.0)], &[Vec3::NAN, v(0.0, 2.0, 0.0)]), 2.0);
    }

    #[test]
    fn box_bound_is_below_hd() {
        let a = [v(0.0, 0.0, 0.0), v(4.0, 0.0, 0.0)];
        let b = [v(1.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(10.0, 0.0, 0.0)];
        // max(|0 − 1|, |4 − 10|) = 6 = HD_s here, less the rounding margin.
        let bounds = |s: &[Vec3]| Bounds::of(s.iter().copied());
        let bound = box_lower_bound(&bounds(&a), &bounds(&b));
        assert!(bound <= 6.0 && bound > 5.9999, "{bound}");
        assert_eq!(box_lower_bound(&bounds(&a), &bounds(&[])), 0.0);
        assert_eq!(box_lower_bound(&bounds(&[]), &bounds(&[])), 0.0);
        assert_eq!(box_lower_bound(&bounds(&[Vec3::INFINITY]), &bounds(&[Vec3::INFINITY])), 0.0);
    }

    fn points(max: usize) -> impl Strategy<Value = Vec<Vec3>> {
        proptest::collection::vec((-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| v(x, y, z)), 0..max)
    }

    /// Eq. 3 by its definition, without early breaks: the oracle.
    fn brute_force(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter().map(|&p| b.iter().map(|&q| p.distance(q)).fold(f32::INFINITY, f32::min)).fold(0.0, f32::max)
    }

    proptest! {
        #[test]
        fn early_breaks_do_not_change_hd(a in points(24), b in points(24), stop in 0.0f32..4.0) {
            prop_assert_eq!(hausdorff(&a, &b), brute_force(&a, &b));
            let exact = brute_force(&a, &b).max(brute_force(&b, &a));
            prop_assert_eq!(hausdorff_two_sided(&a, &b), exact);
            let bounded = hausdorff_two_sided_until(&a, &b, stop);
            if exact < stop {
                prop_assert_eq!(bounded, exact);
            } else {
                prop_assert!(bounded >= stop && bounded <= exact, "{} not in [{}, {}]", bounded, stop, exact);
            }
            prop_assert!(box_lower_bound(&Bounds::of(a.iter().copied()), &Bounds::of(b.iter().copied())) <= exact);
        }
    }
}
