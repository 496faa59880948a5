//! The face frame (docs/method.md §11.1): mid-plane, left, up, forward, centre and unit
//! of one face, from the neutral mesh and what its standard targets move.
//!
//! 1. **Mid-plane by mirror matching.** Candidate planes through the centroid (the
//!    principal axes of the nodes, and the glTF convention's x = 0) are scored by how far
//!    each node's reflection lies from the nearest node; the best is refined by
//!    iterating closest-point correspondences p ↔ q(p): the normal is the dominant
//!    eigenvector of Σ (p − q)(p − q)ᵀ and the plane passes through the mean of
//!    n·(p + q)/2 (reflective-symmetry ICP). On a mirror-symmetric mesh this converges
//!    to the exact plane.
//! 2. **Left** is the side of the mid-plane where `eyeBlinkLeft` (or another Left/Right
//!    pair) moves the mesh; when mirror matching is poor (an asymmetric mesh) the pair's
//!    centroids give the plane instead.
//! 3. **Up** points from the centroid of what the mouth targets move to that of the eye
//!    targets, made perpendicular to the plane's normal.
//! 4. **Forward** is ±left × up, the sign that agrees with the surface normals (triangle
//!    winding) of what those targets move.
//! 5. **Centre** is the midpoint of the eye and mouth centroids, on the mid-plane; the
//!    **unit** h is the distance along up between them, so the eyes sit at y = +½ and
//!    the mouth at y = −½ in face coordinates.
//!
//! Without such targets each step falls back to glTF's convention in scene space (+X
//! the character's left, +Y up, +Z forward) mapped into mesh space, the centre to the
//! bounding box's and the unit to D; [`FaceFrame::sources`] says which was used.

use std::collections::HashMap;

use glam::{DMat3, DVec3, Mat4, Vec3};

use super::Face;
use crate::mesh::diameter;

/// Where one part of the frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameSource {
    /// Mirror matching of the neutral mesh.
    Mirror,
    /// What the standard targets move.
    Targets,
    /// Surface normals where the targets move.
    Normals,
    /// glTF's convention in scene space (no usable targets).
    Convention,
    /// The mesh's bounding box and D (no usable targets).
    Bounds,
}

impl std::fmt::Display for FrameSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FrameSource::Mirror => "mirror matching",
            FrameSource::Targets => "targets",
            FrameSource::Normals => "surface normals",
            FrameSource::Convention => "glTF convention",
            FrameSource::Bounds => "bounds",
        })
    }
}

/// How well the mesh matches its mirror image across the mid-plane, in fractions of D.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MirrorMatch {
    /// Median distance from a node's reflection to the nearest node.
    pub median: f32,
    /// 95th percentile of that distance (capped at 2 % of D).
    pub p95: f32,
    /// Share of nodes whose reflection is within 0.5 % of D of a node.
    pub matched: f32,
}

/// A face's frame in mesh space. Face coordinates are `(p − origin)·(left, up, forward)
/// / unit`: x toward the character's left, y up, z forward (glTF's axes for a
/// character facing +Z), in units of the eye-to-mouth height.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceFrame {
    /// The face centre, on the mid-plane.
    pub origin: Vec3,
    /// Unit normal of the mid-plane, toward the character's left.
    pub left: Vec3,
    /// Unit up, perpendicular to `left`.
    pub up: Vec3,
    /// Unit forward (out of the face), perpendicular to both.
    pub forward: Vec3,
    /// The face unit h in mesh units (eye-to-mouth height, or D as the fallback).
    pub unit: f32,
    /// D of the neutral mesh.
    pub diameter: f32,
    /// How well the mesh matches its mirror image.
    pub mirror: MirrorMatch,
    /// Sources of (mid-plane, left side, up, forward, centre and unit).
    pub sources: [FrameSource; 5],
    /// True when `left`, `up`, `forward` form a left-handed frame: the asset's Left
    /// targets are on the side that its normals and up call right (a mirrored asset).
    pub left_handed: bool,
}

impl FaceFrame {
    /// Face coordinates of a mesh-space point.
    pub fn to_face(&self, p: Vec3) -> Vec3 {
        let d = (p - self.origin).as_dvec3();
        let unit = f64::from(self.unit);
        DVec3::new(
            d.dot(self.left.as_dvec3()) / unit,
            d.dot(self.up.as_dvec3()) / unit,
            d.dot(self.forward.as_dvec3()) / unit,
        )
        .as_vec3()
    }

    /// Signed distance of a mesh-space point from the mid-plane, in face units
    /// (positive on the character's left).
    pub fn side(&self, p: Vec3) -> f32 {
        ((p - self.origin).as_dvec3().dot(self.left.as_dvec3()) / f64::from(self.unit)) as f32
    }

    /// This frame (in scene space) in the space of a mesh shown with world matrix
    /// `world` of uniform scale `scale`.
    pub fn in_space_of(&self, world: Mat4, scale: f32) -> FaceFrame {
        let inverse = world.inverse();
        let axis = |v: Vec3| inverse.transform_vector3(v).normalize_or(v);
        FaceFrame {
            origin: inverse.transform_point3(self.origin),
            left: axis(self.left),
            up: axis(self.up),
            forward: axis(self.forward),
            unit: self.unit / scale,
            diameter: self.diameter / scale,
            ..self.clone()
        }
    }

    /// glTF's convention: scene +X, +Y, +Z mapped into mesh space, through the
    /// bounding box's centre, unit D.
    pub fn fallback(points: &[Vec3], scene: Mat4) -> FaceFrame {
        let (left, up, forward) = convention_axes(scene);
        let (lo, hi) = bounds(points);
        let d = diameter(points);
        FaceFrame {
            origin: (lo + hi) * 0.5,
            left,
            up,
            forward,
            unit: if d > 0.0 { d } else { 1.0 },
            diameter: d,
            mirror: MirrorMatch::default(),
            sources: [FrameSource::Convention; 5],
            left_handed: false,
        }
    }
}

/// Scene +X, +Y, +Z as unit mesh-space directions (orthonormalised, +Y first).
fn convention_axes(scene: Mat4) -> (Vec3, Vec3, Vec3) {
    let inverse = glam::Mat3::from_mat4(scene).as_dmat3();
    let inverse = if inverse.determinant().abs() > 1e-30 { inverse.inverse() } else { DMat3::IDENTITY };
    let up = (inverse * DVec3::Y).normalize_or(DVec3::Y);
    let x = inverse * DVec3::X;
    let left = (x - up * x.dot(up)).normalize_or(up.any_orthonormal_vector());
    let forward = left.cross(up);
    (left.as_vec3(), up.as_vec3(), forward.as_vec3())
}

fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    let lo = points.iter().copied().fold(Vec3::splat(f32::INFINITY), Vec3::min);
    let hi = points.iter().copied().fold(Vec3::splat(f32::NEG_INFINITY), Vec3::max);
    if points.is_empty() {
        (Vec3::ZERO, Vec3::ZERO)
    } else {
        (lo, hi)
    }
}

/// Left/right pairs whose centroids tell the character's left, in order of preference.
const SIDE_PAIRS: &[(&str, &str)] = &[
    ("eyeBlinkLeft", "eyeBlinkRight"),
    ("mouthSmileLeft", "mouthSmileRight"),
    ("browDownLeft", "browDownRight"),
    ("eyeSquintLeft", "eyeSquintRight"),
    ("cheekSquintLeft", "cheekSquintRight"),
    ("noseSneerLeft", "noseSneerRight"),
];

/// Targets that move the eyelids (both sides; a side-less name also finds its halves).
pub(super) const EYE_TARGETS: &[&str] = &["eyeBlink", "eyeSquint", "eyeWide"];

/// Targets that move the mouth and jaw.
pub(super) const MOUTH_TARGETS: &[&str] =
    &["jawOpen", "mouthSmile", "mouthPucker", "mouthFunnel", "mouthFrown", "mouthClose"];

/// Share of a target's own largest displacement from which a node counts as moved by it
/// for the frame's centroids: low enough to see the whole feature, high enough to
/// ignore the long tail a sculpted target leaves across the head.
const MOVED: f32 = 0.1;

/// Mirror matching at or above this median error (share of D) is too poor to define the
/// plane; Left/Right target pairs define it instead.
const POOR_MIRROR: f32 = 0.01;

/// The frame of `face` (whose `neutral` and `moves` are set); `triangles` as node
/// triples.
pub(super) fn estimate(face: &Face, triangles: &[[u32; 3]], scene: Mat4) -> FaceFrame {
    let points = face.neutral();
    let mut frame = FaceFrame::fallback(points, scene);
    let d = frame.diameter;
    if points.len() < 4 || d <= 0.0 {
        return frame;
    }
    let pts: Vec<DVec3> = points.iter().map(|p| p.as_dvec3()).collect();
    // Every node is a match candidate; subsets of them ask: a few hundred to rank the
    // candidate planes, a few thousand to refine, twenty thousand to measure the match.
    let every = |n: usize| -> Vec<DVec3> { pts.iter().step_by((pts.len() / n).max(1)).copied().collect() };
    let (probe, sample, measure) = (every(500), every(5_000), every(20_000));
    let dd = f64::from(d);
    let grid = Grid::new(&pts, 0.004 * dd);

    // 1. Mid-plane.
    let centroid = sample.iter().copied().sum::<DVec3>() / sample.len() as f64;
    let mut candidates: Vec<DVec3> = principal_axes(&sample, centroid).to_vec();
    candidates.push(frame.left.as_dvec3());
    let cap = 0.02 * dd;
    let score = |n: DVec3, offset: f64| -> f64 {
        probe.iter().map(|&p| grid.nearest(reflect(p, n, offset), cap).map_or(cap, |(_, dist)| dist)).sum::<f64>()
    };
    let mut best = (f64::INFINITY, DVec3::X, 0.0);
    for n in candidates {
        let n = n.normalize_or_zero();
        if n == DVec3::ZERO {
            continue;
        }
        let s = score(n, n.dot(centroid));
        if s < best.0 {
            best = (s, n, n.dot(centroid));
        }
    }
    let (_, mut normal, mut offset) = best;
    for iteration in 0..30 {
        let tolerance = if iteration < 5 { cap } else { 0.01 * dd };
        let mut scatter = DMat3::ZERO;
        let mut count = 0usize;
        for &p in &sample {
            let Some((q, _)) = grid.nearest(reflect(p, normal, offset), tolerance) else { continue };
            let q = pts[q];
            let e = p - q;
            scatter += DMat3::from_cols(e * e.x, e * e.y, e * e.z);
            count += 1;
        }
        if count == 0 {
            break;
        }
        let mut next = dominant_eigenvector(scatter, normal);
        if next.dot(normal) < 0.0 {
            next = -next;
        }
        // The offset must be measured along the new normal.
        let next_offset = {
            let mut m = 0.0;
            for &p in &sample {
                if let Some((q, _)) = grid.nearest(reflect(p, normal, offset), tolerance) {
                    m += next.dot((p + pts[q]) * 0.5);
                }
            }
            m / count as f64
        };
        let converged = next.dot(normal) > 1.0 - 1e-14 && (next_offset - offset).abs() < 1e-9 * dd;
        normal = next;
        offset = next_offset;
        if converged && iteration >= 5 {
            break;
        }
    }
    frame.mirror = mirror_match(&measure, &grid, normal, offset, dd);
    frame.sources[0] = FrameSource::Mirror;

    // 2. Left, from a Left/Right pair.
    let pair =
        SIDE_PAIRS.iter().find_map(|(l, r)| Some((face.centroid_of(&[l], MOVED)?, face.centroid_of(&[r], MOVED)?)));
    let mut side_known = false;
    if let Some((cl, cr)) = pair {
        let (cl, cr) = (cl.as_dvec3(), cr.as_dvec3());
        let across = cl - cr;
        if frame.mirror.median >= POOR_MIRROR && across.length() > 0.0 {
            normal = across.normalize();
            offset = normal.dot((cl + cr) * 0.5);
            frame.sources[0] = FrameSource::Targets;
        }
        if across.dot(normal) < 0.0 {
            normal = -normal;
            offset = -offset;
        }
        side_known = across.dot(normal) > 0.0;
        if side_known {
            frame.sources[1] = FrameSource::Targets;
        }
    }

    // 3. Up.
    let eyes = face.centroid_of(EYE_TARGETS, MOVED).map(Vec3::as_dvec3);
    let mouth = face.centroid_of(MOUTH_TARGETS, MOVED).map(Vec3::as_dvec3);
    let convention_up = frame.up.as_dvec3();
    let mut up = convention_up - normal * convention_up.dot(normal);
    if let (Some(e), Some(m)) = (eyes, mouth) {
        let raw = e - m;
        let along = raw - normal * raw.dot(normal);
        if along.length() > 1e-6 * dd {
            up = along;
            frame.sources[2] = FrameSource::Targets;
        }
    }
    let up = up.normalize_or(normal.any_orthonormal_vector());

    // 4. Forward.
    let base_forward = normal.cross(up);
    let mut sign = if base_forward.dot(frame.forward.as_dvec3()) < 0.0 { -1.0 } else { 1.0 };
    let mut names: Vec<&str> = EYE_TARGETS.to_vec();
    names.extend(MOUTH_TARGETS);
    let region = face.moved_by(&names, MOVED);
    if let Some(region) = &region {
        let mut sum = DVec3::ZERO;
        for t in triangles {
            if t.iter().any(|&n| region[n as usize]) {
                let [a, b, c] = t.map(|n| pts[n as usize]);
                sum += (b - a).cross(c - a);
            }
        }
        if sum.dot(base_forward).abs() > 0.0 {
            sign = sum.dot(base_forward).signum();
            frame.sources[3] = FrameSource::Normals;
        }
    }
    let forward = base_forward * sign;
    if !side_known {
        // left = up × forward keeps the frame right-handed.
        let left = up.cross(forward);
        if left.dot(normal) < 0.0 {
            normal = -normal;
            offset = -offset;
        }
        frame.sources[1] = frame.sources[3];
    }
    frame.left_handed = normal.cross(up).dot(forward) < 0.0;

    // 5. Centre and unit.
    let onto_plane = |p: DVec3| p - normal * (normal.dot(p) - offset);
    let (origin, unit) = match (eyes, mouth) {
        (Some(e), Some(m)) if (e - m).dot(up) > 1e-6 * dd => {
            frame.sources[4] = FrameSource::Targets;
            (onto_plane((e + m) * 0.5), (e - m).dot(up))
        }
        _ => {
            frame.sources[4] = FrameSource::Bounds;
            (onto_plane(frame.origin.as_dvec3()), dd)
        }
    };
    frame.origin = origin.as_vec3();
    frame.unit = unit as f32;
    frame.left = normal.as_vec3();
    frame.up = up.as_vec3();
    frame.forward = forward.as_vec3();
    frame
}

fn reflect(p: DVec3, normal: DVec3, offset: f64) -> DVec3 {
    p - normal * (2.0 * (normal.dot(p) - offset))
}

fn mirror_match(sample: &[DVec3], grid: &Grid, normal: DVec3, offset: f64, d: f64) -> MirrorMatch {
    let cap = 0.02 * d;
    let mut dist: Vec<f64> =
        sample.iter().map(|&p| grid.nearest(reflect(p, normal, offset), cap).map_or(cap, |(_, x)| x) / d).collect();
    dist.sort_by(f64::total_cmp);
    let at = |q: f64| dist[((dist.len() - 1) as f64 * q).round() as usize] as f32;
    let matched = dist.iter().filter(|&&x| x <= 0.005).count() as f32 / dist.len() as f32;
    MirrorMatch { median: at(0.5), p95: at(0.95), matched }
}

/// The eigenvectors of the nodes' covariance.
fn principal_axes(points: &[DVec3], centroid: DVec3) -> [DVec3; 3] {
    let mut cov = DMat3::ZERO;
    for &p in points {
        let e = p - centroid;
        cov += DMat3::from_cols(e * e.x, e * e.y, e * e.z);
    }
    jacobi_eigenvectors(cov)
}

/// The eigenvector of the largest eigenvalue of a symmetric matrix (`hint` when the
/// matrix is zero).
fn dominant_eigenvector(m: DMat3, hint: DVec3) -> DVec3 {
    let (values, vectors) = jacobi(m);
    let mut best = 0;
    for i in 1..3 {
        if values[i] > values[best] {
            best = i;
        }
    }
    if values[best] <= 0.0 {
        hint
    } else {
        vectors[best]
    }
}

fn jacobi_eigenvectors(m: DMat3) -> [DVec3; 3] {
    jacobi(m).1
}

/// Eigenvalues and unit eigenvectors of a symmetric 3 × 3 matrix by cyclic Jacobi
/// rotations (converges to f64 precision in a handful of sweeps).
fn jacobi(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = [[0.0f64; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m.col(j)[i];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-300 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * row_p[k] - s * row_q[k];
                a[q][k] = s * row_p[k] + c * row_q[k];
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let vec = |j: usize| DVec3::new(v[0][j], v[1][j], v[2][j]).normalize_or_zero();
    ([a[0][0], a[1][1], a[2][2]], [vec(0), vec(1), vec(2)])
}

/// A uniform grid over points for nearest-neighbour queries within a radius.
struct Grid<'a> {
    points: &'a [DVec3],
    cell: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl<'a> Grid<'a> {
    fn new(points: &'a [DVec3], cell: f64) -> Grid<'a> {
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            cells.entry(Self::key(*p, cell)).or_default().push(i as u32);
        }
        Grid { points, cell, cells }
    }

    fn key(p: DVec3, cell: f64) -> [i64; 3] {
        [(p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64]
    }

    /// The nearest point within `radius` of `q` (lowest index among equals), searching
    /// shells of cells outward until no nearer point can remain.
    fn nearest(&self, q: DVec3, radius: f64) -> Option<(usize, f64)> {
        let k = Self::key(q, self.cell);
        let reach = (radius / self.cell).ceil() as i64;
        let mut best: Option<(usize, f64)> = None;
        for ring in 0..=reach {
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    let on_shell = dx.abs() == ring || dy.abs() == ring;
                    let step = if on_shell || ring == 0 { 1 } else { 2 * ring as usize };
                    for dz in (-ring..=ring).step_by(step) {
                        for &j in self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).into_iter().flatten() {
                            let dist = self.points[j as usize].distance(q);
                            if dist <= radius
                                && best.is_none_or(|(bj, bd)| dist < bd || (dist == bd && (j as usize) < bj))
                            {
                                best = Some((j as usize, dist));
                            }
                        }
                    }
                }
            }
            // Points in the next shell are at least `ring` cells away.
            if best.is_some_and(|(_, bd)| bd <= ring as f64 * self.cell) {
                break;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_finds_the_axes_of_a_rotated_diagonal() {
        let r = DMat3::from_rotation_y(0.3) * DMat3::from_rotation_x(0.2);
        let m = r * DMat3::from_diagonal(DVec3::new(3.0, 2.0, 1.0)) * r.transpose();
        let dominant = dominant_eigenvector(m, DVec3::Z);
        assert!(dominant.dot(r * DVec3::X).abs() > 1.0 - 1e-12, "{dominant}");
    }

    #[test]
    fn convention_axes_follow_the_node_transform() {
        // A mesh shown under a −90° rotation about X has its scene +Y along mesh +Z.
        let scene = Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2);
        let (left, up, forward) = convention_axes(scene);
        assert!(up.distance(Vec3::Z) < 1e-6 && left.distance(Vec3::X) < 1e-6, "{up} {left}");
        assert!(forward.distance(-Vec3::Y) < 1e-6, "{forward}");
    }
}
