//! A procedural human-ish head, built from code alone, as a complete GLB.
//!
//! morphmix needs faces with real morph targets for its samples, tests and benchmarks, and
//! the repository should not depend on a scanned asset nobody may redistribute. This
//! module builds one: a closed skin surface (a deformed latitude/longitude sphere whose
//! relief gives a nose, brow ridge, eye sockets, cheeks, lips, chin, jaw and ears), two
//! eyeballs, fourteen named expressions with smooth, compactly supported displacements, a
//! weights animation and the two materials, and writes them as a GLB that passes the
//! Khronos glTF-Validator. The same [`HeadParams`] give the same bytes: there is no
//! randomness, clock or hash order, only `f64` arithmetic rounded to `f32` once.
//!
//! Conventions: metres, +Y up, the face looks along +Z (glTF's front), so the character's
//! **left is +X**; `…Left` targets move only vertices with x > 0. The head is about
//! 0.22 m tall (chin near y = −0.1, crown near y = +0.12).
//!
//! What it exercises in morphmix, on purpose:
//! * UV seams: the longitude seam (at the back of the head) and both poles duplicate
//!   vertices with equal positions and different UVs, so the mesh model must weld to see
//!   one closed surface. Normals are computed on the welded surface, so both copies agree.
//! * Several primitives: the eyes are primitives of the same mesh with their own material
//!   and (zero) morph targets, since glTF wants one target count per mesh.
//! * Sparse targets: every target has POSITION and NORMAL deltas on every primitive, all
//!   sparse accessors without a base bufferView. The falloffs have compact support, so
//!   most vertices are exactly zero and are left out; that keeps the 100k-triangle sample
//!   near 3.5 MiB with normal deltas included and nothing quantized.
//!
//! Deliberately absent: textures (TEXCOORD_0 is there for UV-space masks), tangents,
//! skins and joints, cameras and lights.
//!
//! [`head_vrm1_glb`] wraps the same head as a VRM 1.0 avatar (`VRMC_vrm`): meta, a
//! humanoid of the required bones only (the head mesh hangs from the `head` bone and is
//! not skinned), and expressions — most presets and a few custom ones — bound to the
//! head's targets, so that VRM 1.0 is tested without third-party files.
//!
//! Only the in-memory GLB is produced; writing files is the caller's business
//! (`examples/make_samples.rs` writes `samples/head_10k.glb`, `samples/head_100k.glb` and
//! `samples/head_vrm1.vrm`).

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use serde_json::{json, Value};

use crate::gltf::{gl, Asset};

/// What to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeadParams {
    /// Approximate number of skin triangles (the eyes add [`EYE_TRIANGLES`] each). The
    /// result is within ±10% of this (within 2% from a thousand triangles up), and clamped
    /// to [`MAX_TRIANGLES`].
    pub target_triangles: usize,
}

impl Default for HeadParams {
    fn default() -> Self {
        Self { target_triangles: 10_000 }
    }
}

/// The largest skin triangle count built; larger requests are clamped. It keeps every
/// length of the GLB far below the 4 GiB its header can describe.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// The morph targets, in the order of `mesh.extras.targetNames`.
pub const TARGET_NAMES: [&str; 14] = [
    "jawOpen",
    "mouthSmileLeft",
    "mouthSmileRight",
    "eyeBlinkLeft",
    "eyeBlinkRight",
    "browInnerUp",
    "browDownLeft",
    "browDownRight",
    "mouthFrown",
    "cheekPuff",
    "disgust",
    "yawn",
    "mouthPucker",
    "surprise",
];

/// Triangles of one eyeball primitive.
pub const EYE_TRIANGLES: usize = EYE_GRID.triangle_count();

/// Radius of an eyeball, metres.
pub const EYE_RADIUS: f64 = 0.012;

/// The exact number of skin triangles [`head_glb`] builds for `params`.
pub fn skin_triangle_count(params: &HeadParams) -> usize {
    LatLong::for_triangles(params.target_triangles).triangle_count()
}

/// Builds the head and returns it as a complete GLB (glTF 2.0 binary) file.
///
/// One scene, one node `Head` with one mesh of three primitives (skin, left eye, right
/// eye), [`TARGET_NAMES`] as morph targets, materials `skin` and `eye`, and an animation
/// `blinkAndJaw` on the node's weights.
pub fn head_glb(params: &HeadParams) -> Vec<u8> {
    crate::gltf::glb_bytes(&head_asset(params)).expect("heads are bounded by MAX_TRIANGLES, far below GLB's 4 GiB")
}

/// Builds the head as an [`Asset`] (what [`head_glb`] writes).
pub fn head_asset(params: &HeadParams) -> Asset {
    head_to_asset(&build_head(params))
}

/// Facial landmarks of the neutral head, in mesh space (metres), for writing recipe
/// regions against the procedural head. Points lie on the skin surface unless noted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmarks {
    /// Centre of the left (+X) eyeball (inside the head).
    pub left_eye: [f32; 3],
    /// Centre of the right (−X) eyeball (inside the head).
    pub right_eye: [f32; 3],
    /// Between the eyebrows.
    pub brow_center: [f32; 3],
    /// Tip of the nose.
    pub nose_tip: [f32; 3],
    /// Middle of the lip line.
    pub mouth: [f32; 3],
    /// Left (+X) corner of the mouth.
    pub mouth_corner_left: [f32; 3],
    /// Right (−X) corner of the mouth.
    pub mouth_corner_right: [f32; 3],
    /// Front of the chin.
    pub chin: [f32; 3],
    /// A point on the jaw's hinge axis, which is parallel to X (inside the head).
    pub jaw_hinge: [f32; 3],
}

/// The landmarks of the head [`head_glb`] builds (they do not depend on its resolution,
/// up to the sampling of the surface).
pub fn landmarks() -> Landmarks {
    let f = |p: DVec3| p.as_vec3().to_array();
    Landmarks {
        left_eye: f(eye_center(1.0)),
        right_eye: f(eye_center(-1.0)),
        brow_center: f(skin_at(0.0, BROW_Y)),
        nose_tip: f(skin_at(0.0, NOSE_TIP_Y)),
        mouth: f(skin_at(0.0, MOUTH_Y)),
        mouth_corner_left: f(skin_at(MOUTH_HALF_WIDTH, MOUTH_Y)),
        mouth_corner_right: f(skin_at(-MOUTH_HALF_WIDTH, MOUTH_Y)),
        chin: f(skin_at(0.0, CHIN_Y)),
        jaw_hinge: f(JAW_HINGE),
    }
}

// ---------------------------------------------------------------------------------------
// Proportions (metres). The skin starts as an ellipsoid; the features are placed on it.

/// Semi-axes of the skull ellipsoid and the height of its centre.
const HEAD_A: f64 = 0.074;
const HEAD_B: f64 = 0.11;
const HEAD_C: f64 = 0.097;
const HEAD_CENTER_Y: f64 = 0.01;

const EYE_X: f64 = 0.032;
const EYE_Y: f64 = 0.027;
const BROW_Y: f64 = 0.047;
const NOSE_TIP_Y: f64 = -0.010;
const MOUTH_Y: f64 = -0.045;
const MOUTH_HALF_WIDTH: f64 = 0.024;
const CHIN_Y: f64 = -0.082;
/// The jaw rotates about the X-parallel axis through this point, a little in front of
/// the ears (the temporomandibular joints).
const JAW_HINGE: DVec3 = DVec3::new(0.0, -0.005, -0.005);

/// Resolution of each eyeball (fixed: the eyes are small and not what is measured).
const EYE_GRID: LatLong = LatLong { n_lat: 12, n_lon: 24 };

// ---------------------------------------------------------------------------------------
// Smooth functions with compact support: zero outside, so targets are exactly sparse.

/// `3t² − 2t³` of `x` between the edges (which may be in either order); exactly 0 and 1
/// beyond them.
fn smoothstep(edge0: f64, edge1: f64, x: f64) -> f64 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The bump `(1 − t²)³` of the normalised squared distance `t2`: 1 at the centre, C²,
/// exactly 0 from `t2 = 1` on.
fn kernel(t2: f64) -> f64 {
    if t2 >= 1.0 {
        0.0
    } else {
        let s = 1.0 - t2;
        s * s * s
    }
}

/// [`kernel`] over an axis-aligned ellipse of radii `rx`, `ry`.
fn bump2(dx: f64, dy: f64, rx: f64, ry: f64) -> f64 {
    kernel((dx / rx) * (dx / rx) + (dy / ry) * (dy / ry))
}

/// [`kernel`] over an axis-aligned ellipsoid of radii `radii` around `center`.
fn bump3(p: DVec3, center: DVec3, radii: DVec3) -> f64 {
    kernel(((p - center) / radii).length_squared())
}

// ---------------------------------------------------------------------------------------
// Surface shape.

/// One height-map feature of the face: a bump of `height` (metres, + is forward) over an
/// ellipse around (`x`, `y`), and its mirror image when `paired`.
struct Relief {
    x: f64,
    y: f64,
    rx: f64,
    ry: f64,
    height: f64,
    paired: bool,
}

const fn relief(x: f64, y: f64, rx: f64, ry: f64, height: f64, paired: bool) -> Relief {
    Relief { x, y, rx, ry, height, paired }
}

/// The face, as heights added along +Z to the front of the skull.
const FACE_RELIEF: [Relief; 17] = [
    // Nose: bridge, body, tip, wings (alae).
    relief(0.0, 0.014, 0.010, 0.026, 0.009, false),
    relief(0.0, -0.003, 0.013, 0.017, 0.013, false),
    relief(0.0, NOSE_TIP_Y, 0.009, 0.009, 0.006, false),
    relief(0.011, -0.012, 0.008, 0.006, 0.004, true),
    // Brow ridge and eyebrows.
    relief(0.0, BROW_Y, 0.055, 0.012, 0.005, false),
    relief(0.028, BROW_Y, 0.020, 0.008, 0.002, true),
    // Eye sockets, with upper and lower lids that narrow the opening to an almond.
    relief(EYE_X, EYE_Y, 0.022, 0.016, -0.011, true),
    relief(EYE_X, EYE_Y + 0.010, 0.016, 0.007, 0.004, true),
    relief(EYE_X, EYE_Y - 0.010, 0.015, 0.006, 0.003, true),
    // Cheekbones, and hollow temples.
    relief(0.046, 0.002, 0.024, 0.020, 0.006, true),
    relief(0.060, 0.040, 0.020, 0.025, -0.003, true),
    // Muzzle, lips and the lip line between them, the groove under the lower lip.
    relief(0.0, MOUTH_Y, 0.040, 0.030, 0.0045, false),
    relief(0.0, MOUTH_Y + 0.008, 0.024, 0.009, 0.0055, false),
    relief(0.0, MOUTH_Y - 0.007, 0.021, 0.009, 0.0055, false),
    relief(0.0, MOUTH_Y + 0.0005, 0.026, 0.0025, -0.0035, false),
    relief(0.0, MOUTH_Y - 0.019, 0.018, 0.006, -0.002, false),
    // Chin.
    relief(0.0, CHIN_Y, 0.024, 0.017, 0.009, false),
];

/// Height of the face relief at (x, y). Exactly symmetric in x: a pair is summed before
/// it joins the total, and IEEE addition of two terms commutes.
fn face_relief(x: f64, y: f64) -> f64 {
    FACE_RELIEF
        .iter()
        .map(|f| {
            let dy = y - f.y;
            let b = if f.paired {
                bump2(x - f.x, dy, f.rx, f.ry) + bump2(x + f.x, dy, f.rx, f.ry)
            } else {
                bump2(x - f.x, dy, f.rx, f.ry)
            };
            f.height * b
        })
        .sum()
}

/// Width factor of the head at height y: the jaw and chin are narrower than the skull,
/// and the cranium is rounder than an ellipsoid's top.
fn width_factor(y: f64) -> f64 {
    (1.0 - 0.22 * smoothstep(0.01, -0.1, y)) * (1.0 + 0.07 * smoothstep(0.02, 0.09, y))
}

/// How far forward the lower face is pushed at height y, so the chin does not recede.
fn chin_forward(y: f64) -> f64 {
    0.02 * smoothstep(0.0, -0.075, y)
}

/// How much of the face relief applies at depth `ellipsoid_z`: all of it on the front,
/// none on the sides and back.
fn front_weight(ellipsoid_z: f64) -> f64 {
    smoothstep(0.25 * HEAD_C, 0.7 * HEAD_C, ellipsoid_z)
}

/// The skin point in unit-sphere direction `d` (the sphere's +Z is the face).
fn skin_point(d: DVec3) -> DVec3 {
    let y = HEAD_CENTER_Y + HEAD_B * d.y;
    // The back of the skull is a little longer than the front.
    let back = 1.0 + 0.06 * smoothstep(0.0, -1.0, d.z);
    let ez = HEAD_C * d.z * back;
    let x = HEAD_A * d.x * width_factor(y);
    let z = ez + front_weight(ez) * (chin_forward(y) + face_relief(x, y));
    DVec3::new(x + ear_offset(DVec3::new(x, y, ez)), y, z)
}

/// Sideways push that raises an ear on each side (zero away from the ears, antisymmetric
/// in x so the head stays mirror-symmetric).
fn ear_offset(q: DVec3) -> f64 {
    let radii = DVec3::new(0.03, 0.028, 0.016);
    let ear_x = HEAD_A * width_factor(0.0);
    let left = bump3(q, DVec3::new(ear_x, 0.0, -0.012), radii);
    let right = bump3(q, DVec3::new(-ear_x, 0.0, -0.012), radii);
    0.013 * (left - right)
}

/// The front (+Z) skin surface's depth at (x, y), inverting [`skin_point`] on the face.
fn front_z(x: f64, y: f64) -> f64 {
    let ex = x / width_factor(y);
    let dy = (y - HEAD_CENTER_Y) / HEAD_B;
    let ez = HEAD_C * (1.0 - (ex / HEAD_A).powi(2) - dy * dy).max(0.0).sqrt();
    ez + front_weight(ez) * (chin_forward(y) + face_relief(x, y))
}

/// The skin point on the face at (x, y).
fn skin_at(x: f64, y: f64) -> DVec3 {
    DVec3::new(x, y, front_z(x, y))
}

/// Centre of the eyeball on `side` (+1 left, −1 right): set into the socket so a little
/// less than half of it shows.
fn eye_center(side: f64) -> DVec3 {
    let x = side * EYE_X;
    DVec3::new(x, EYE_Y, front_z(x, EYE_Y) - 0.45 * EYE_RADIUS)
}

// ---------------------------------------------------------------------------------------
// Latitude/longitude grids with seams.

/// A latitude/longitude grid on the sphere: `n_lat` bands from the +Y pole to the −Y pole,
/// `n_lon` columns around, the longitude seam at −Z.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LatLong {
    n_lat: usize,
    n_lon: usize,
}

impl LatLong {
    /// The grid closest to `target` triangles with square-ish cells (n_lon ≈ 2·n_lat) and
    /// an even n_lon, so the face's midline x = 0 is a grid column.
    fn for_triangles(target: usize) -> Self {
        let target = target.clamp(32, MAX_TRIANGLES) as f64;
        let n_lat = ((target / 4.0).sqrt().round() as usize).max(3);
        let n_lon = (2.0 * (target / (4.0 * (n_lat - 1) as f64)).round()) as usize;
        Self { n_lat, n_lon: n_lon.max(8) }
    }

    /// Each cap is a fan of n_lon triangles, each other band 2·n_lon.
    const fn triangle_count(&self) -> usize {
        2 * self.n_lon * (self.n_lat - 1)
    }

    /// A pole row of n_lon vertices (one per fan triangle, each with its own u) at each
    /// end, and n_lon + 1 vertices (the seam column twice) on every inner row.
    const fn vertex_count(&self) -> usize {
        2 * self.n_lon + (self.n_lat - 1) * (self.n_lon + 1)
    }

    /// Index of vertex `j` of inner row `i` (1 ≤ i < n_lat, 0 ≤ j ≤ n_lon).
    fn inner(&self, i: usize, j: usize) -> u32 {
        to_u32(self.n_lon + (i - 1) * (self.n_lon + 1) + j)
    }

    /// Index of the first vertex of the bottom pole row.
    fn bottom_pole(&self) -> usize {
        self.n_lon + (self.n_lat - 1) * (self.n_lon + 1)
    }
}

/// A triangle surface with its seams: `weld[v]` is the first vertex at v's position.
struct Surface {
    positions: Vec<Vec3>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    weld: Vec<u32>,
}

/// (sin φ, cos φ) of every longitude column. Columns j and n_lon − j are made exact
/// mirror images, and the seam and midline columns have sin φ = 0 exactly, so a
/// mirror-symmetric shape gives a mirror-symmetric mesh.
fn longitudes(n_lon: usize) -> Vec<(f64, f64)> {
    let half = n_lon / 2;
    let first: Vec<(f64, f64)> = (0..=half)
        .map(|j| match j {
            0 => (0.0, 1.0),
            j if j == half => (0.0, -1.0),
            j => (2.0 * PI * j as f64 / n_lon as f64).sin_cos(),
        })
        .collect();
    (0..=n_lon)
        .map(|j| {
            if j <= half {
                first[j]
            } else {
                let (s, c) = first[n_lon - j];
                (-s, c)
            }
        })
        .collect()
}

/// Samples `shape` on the grid. Direction (θ, φ) of the unit sphere is
/// (−sin θ sin φ, cos θ, −sin θ cos φ): φ = 0 is the back (−Z), φ = π the front, and u
/// grows through the right side (−X) to the front and on to the left. Triangles wind
/// counter-clockwise seen from outside.
fn lat_long_surface(grid: LatLong, shape: impl Fn(DVec3) -> DVec3) -> Surface {
    let LatLong { n_lat, n_lon } = grid;
    let n_verts = grid.vertex_count();
    let mut positions = Vec::with_capacity(n_verts);
    let mut uvs = Vec::with_capacity(n_verts);
    let mut weld = Vec::with_capacity(n_verts);
    let lon = longitudes(n_lon);

    let pole_row = |positions: &mut Vec<Vec3>, uvs: &mut Vec<_>, weld: &mut Vec<_>, y: f64| {
        let p = shape(DVec3::new(0.0, y, 0.0)).as_vec3();
        let first = to_u32(positions.len());
        let v = if y > 0.0 { 0.0 } else { 1.0 };
        for j in 0..n_lon {
            positions.push(p);
            uvs.push([((j as f64 + 0.5) / n_lon as f64) as f32, v]);
            weld.push(first);
        }
    };

    pole_row(&mut positions, &mut uvs, &mut weld, 1.0);
    for i in 1..n_lat {
        let (st, ct) = (PI * i as f64 / n_lat as f64).sin_cos();
        let first = to_u32(positions.len());
        for (j, &(sp, cp)) in lon.iter().enumerate().take(n_lon) {
            // + 0 turns the −0 of x on the seam and midline columns into +0.
            positions.push(shape(DVec3::new(-st * sp, ct, -st * cp)).as_vec3() + Vec3::ZERO);
            uvs.push([(j as f64 / n_lon as f64) as f32, (i as f64 / n_lat as f64) as f32]);
            weld.push(to_u32(positions.len() - 1));
        }
        // The seam column repeats column 0 exactly, with u = 1.
        let p = positions[first as usize];
        positions.push(p);
        uvs.push([1.0, (i as f64 / n_lat as f64) as f32]);
        weld.push(first);
    }
    pole_row(&mut positions, &mut uvs, &mut weld, -1.0);

    let mut indices = Vec::with_capacity(3 * grid.triangle_count());
    for j in 0..n_lon {
        indices.extend([to_u32(j), grid.inner(1, j), grid.inner(1, j + 1)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b) = (grid.inner(i, j), grid.inner(i + 1, j));
            let (c, d) = (grid.inner(i, j + 1), grid.inner(i + 1, j + 1));
            // Mirror the diagonal on the other half, so the triangulation is symmetric too.
            if j < n_lon / 2 {
                indices.extend([a, b, c, c, b, d]);
            } else {
                indices.extend([a, b, d, a, d, c]);
            }
        }
    }
    let bottom = grid.bottom_pole();
    for j in 0..n_lon {
        let i = n_lat - 1;
        indices.extend([grid.inner(i, j), to_u32(bottom + j), grid.inner(i, j + 1)]);
    }

    Surface { positions, uvs, indices, weld }
}

/// Lengths and indices of everything built stay below 2³² because triangle counts are
/// clamped to [`MAX_TRIANGLES`].
fn to_u32(n: usize) -> u32 {
    u32::try_from(n).expect("sizes are bounded by MAX_TRIANGLES")
}

// ---------------------------------------------------------------------------------------
// Normals.

/// Smooth vertex normals: area-weighted face normals summed on the welded surface (so
/// both copies of a seam vertex get the same normal), normalised. Computed in `f64` in a
/// fixed order, so equal inputs give bit-equal normals — which keeps normal deltas of
/// untouched vertices exactly zero.
fn smooth_normals(positions: &[Vec3], indices: &[u32], weld: &[u32]) -> Vec<Vec3> {
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|v| positions[v as usize].as_dvec3());
        let n = (b - a).cross(c - a);
        for &v in tri {
            sums[weld[v as usize] as usize] += n;
        }
    }
    weld.iter()
        .map(|&w| {
            // A closed surface without degenerate fans has no zero sums; Y is a harmless
            // fallback should a shape ever pinch to a point.
            sums[w as usize].try_normalize().unwrap_or(DVec3::Y).as_vec3()
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Expressions.

/// One component of an expression.
#[derive(Clone, Copy, Debug)]
enum Motion {
    /// Displace by `kernel · (offset + gather ⊙ (p − center))` inside the ellipsoid of
    /// `radii` around `center`: `offset` translates, a negative `gather` pulls towards the
    /// centre (puckering).
    Local { center: DVec3, radii: DVec3, offset: DVec3, gather: DVec3 },
    /// Rotate the lower face about the jaw hinge by `angle` radians (positive opens).
    Jaw { angle: f64 },
    /// Close the upper eyelid of the eyeball centred at `eye` by `closure` (1 = a full
    /// blink): the skin of the eye opening above a closing line, which descends through
    /// the opening as `closure` grows, is pushed out of the eyeball onto a shell just
    /// outside it, so it covers the eye.
    Lid { eye: DVec3, closure: f64 },
}

/// A translation of the skin around face point (x, y).
fn shift(x: f64, y: f64, radii: [f64; 3], offset: [f64; 3]) -> Motion {
    Motion::Local {
        center: skin_at(x, y),
        radii: DVec3::from_array(radii),
        offset: DVec3::from_array(offset),
        gather: DVec3::ZERO,
    }
}

/// The motion mirrored to the other side of the face (x → −x).
fn mirrored(m: Motion) -> Motion {
    let flip = |v: DVec3| DVec3::new(-v.x, v.y, v.z);
    match m {
        Motion::Local { center, radii, offset, gather } => {
            Motion::Local { center: flip(center), radii, offset: flip(offset), gather }
        }
        jaw @ Motion::Jaw { .. } => jaw,
        Motion::Lid { eye, closure } => Motion::Lid { eye: flip(eye), closure },
    }
}

/// The motions, and their mirror images.
fn both_sides(motions: &[Motion]) -> Vec<Motion> {
    motions.iter().copied().chain(motions.iter().copied().map(mirrored)).collect()
}

/// The left upper eyelid closing by `amount` (1 = a full blink): the lid slides down a
/// little and its skin covers the eyeball.
fn upper_lid_left(amount: f64) -> [Motion; 2] {
    [
        shift(EYE_X, EYE_Y + 0.009, [0.018, 0.012, 0.02], [0.0, -0.003 * amount, 0.001 * amount]),
        Motion::Lid { eye: eye_center(1.0), closure: amount },
    ]
}

/// The left lower eyelid rising by `amount`.
fn lower_lid_left(amount: f64) -> Motion {
    shift(EYE_X, EYE_Y - 0.011, [0.016, 0.007, 0.016], [0.0, 0.002 * amount, 0.001 * amount])
}

/// The left eyebrow raised by `lift` metres (negative lowers and knits it).
fn brow_left(lift: f64) -> Motion {
    let knit = if lift < 0.0 { 0.4 * lift } else { 0.0 };
    shift(0.026, BROW_Y, [0.024, 0.017, 0.025], [knit, lift, 0.0015 * lift.abs() / 0.005])
}

/// Each target of [`TARGET_NAMES`], as motions of the skin (in that order).
fn expressions() -> Vec<(&'static str, Vec<Motion>)> {
    let corner = |dx: f64, dy: f64, offset| shift(MOUTH_HALF_WIDTH + dx, MOUTH_Y + dy, [0.018, 0.015, 0.02], offset);
    let smile_left = vec![
        corner(0.0, 0.0, [0.007, 0.008, -0.003]),
        shift(0.036, -0.016, [0.022, 0.02, 0.022], [0.001, 0.005, 0.002]),
        lower_lid_left(0.6),
    ];
    let blink_left = [upper_lid_left(1.0).as_slice(), &[lower_lid_left(0.5)]].concat();
    let brow_down_left = vec![brow_left(-0.005)];
    vec![
        ("jawOpen", vec![Motion::Jaw { angle: 0.3 }]),
        ("mouthSmileLeft", smile_left.clone()),
        ("mouthSmileRight", smile_left.into_iter().map(mirrored).collect()),
        ("eyeBlinkLeft", blink_left.clone()),
        ("eyeBlinkRight", blink_left.into_iter().map(mirrored).collect()),
        ("browInnerUp", vec![shift(0.0, BROW_Y - 0.002, [0.032, 0.02, 0.03], [0.0, 0.006, 0.0005])]),
        ("browDownLeft", brow_down_left.clone()),
        ("browDownRight", brow_down_left.into_iter().map(mirrored).collect()),
        (
            "mouthFrown",
            [
                both_sides(&[corner(0.002, -0.002, [0.001, -0.008, -0.001])]),
                vec![shift(0.0, MOUTH_Y - 0.012, [0.022, 0.012, 0.02], [0.0, 0.002, 0.001])],
            ]
            .concat(),
        ),
        ("cheekPuff", both_sides(&[shift(0.040, -0.036, [0.028, 0.026, 0.035], [0.009, 0.0, 0.007])])),
        (
            // Upper lip raised, nose wrinkled, cheeks up, brows lowered.
            "disgust",
            [
                vec![shift(0.0, MOUTH_Y + 0.008, [0.026, 0.011, 0.025], [0.0, 0.004, 0.0015])],
                both_sides(&[
                    shift(0.012, 0.002, [0.011, 0.013, 0.02], [0.0, 0.003, -0.001]),
                    shift(0.034, -0.012, [0.018, 0.016, 0.02], [0.0, 0.003, 0.001]),
                    brow_left(-0.004),
                ]),
            ]
            .concat(),
        ),
        (
            // Jaw wide open, eyes squinting, brows up.
            "yawn",
            [
                vec![Motion::Jaw { angle: 0.45 }],
                both_sides(&upper_lid_left(0.4)),
                both_sides(&[lower_lid_left(1.0), brow_left(0.005)]),
            ]
            .concat(),
        ),
        (
            "mouthPucker",
            vec![Motion::Local {
                center: skin_at(0.0, MOUTH_Y),
                radii: DVec3::new(0.036, 0.022, 0.03),
                offset: DVec3::new(0.0, 0.0, 0.009),
                gather: DVec3::new(-0.4, -0.15, 0.0),
            }],
        ),
        (
            // Brows up, upper lids up, jaw dropped a little.
            "surprise",
            [
                vec![Motion::Jaw { angle: 0.12 }],
                both_sides(&[
                    brow_left(0.007),
                    shift(EYE_X, EYE_Y + 0.009, [0.016, 0.008, 0.018], [0.0, 0.0025, 0.001]),
                ]),
            ]
            .concat(),
        ),
    ]
}

/// How much of the jaw's rotation a skin point follows: 1 on the chin, jaw and lower
/// lip, 0 from the upper lip up and behind the hinge. Along the lip line the boundary is
/// sharp (the lips part); towards the hinge it rises and softens into the cheeks.
fn jaw_weight(p: DVec3) -> f64 {
    let side = smoothstep(0.020, 0.065, p.x.abs());
    let boundary = MOUTH_Y + side * (JAW_HINGE.y - 0.005 - MOUTH_Y);
    let width = 0.006 + 0.035 * side;
    let below = smoothstep(boundary + 0.35 * width, boundary - 0.65 * width, p.y);
    if below == 0.0 {
        return 0.0;
    }
    // Under the head the jaw hands over to the throat gradually, from the hinge's depth
    // forward, so the floor of the mouth stretches instead of folding.
    below * smoothstep(JAW_HINGE.z, JAW_HINGE.z + 0.06, p.z)
}

/// The displacement of skin point `p` by one motion; exactly zero outside its support.
fn displacement(m: &Motion, p: DVec3) -> DVec3 {
    match *m {
        Motion::Local { center, radii, offset, gather } => {
            let k = bump3(p, center, radii);
            if k == 0.0 {
                DVec3::ZERO
            } else {
                k * (offset + gather * (p - center))
            }
        }
        Motion::Jaw { angle } => {
            let w = jaw_weight(p);
            if w == 0.0 {
                return DVec3::ZERO;
            }
            // Rotation about +X: y' = y cos − z sin, z' = y sin + z cos; with the chin in
            // front of and below the hinge, a positive angle moves it down and back.
            let r = p - JAW_HINGE;
            let (s, c) = angle.sin_cos();
            let rotated = DVec3::new(r.x, r.y * c - r.z * s, r.y * s + r.z * c);
            w * (rotated - r)
        }
        Motion::Lid { eye, closure } => lid_push(p, eye, closure),
    }
}

/// Clearance between a closed eyelid and the eyeball, metres.
const LID_GAP: f64 = 0.001;

/// The [`Motion::Lid`] displacement of `p`: zero outside the shell of radius
/// `EYE_RADIUS + LID_GAP` around `eye` (so only the skin of that eye's opening moves) and
/// below the closing line; inside, a push out to the shell, eased in over the last
/// millimetre (C¹) so the closed lid has no crease where it leaves the shell.
fn lid_push(p: DVec3, eye: DVec3, closure: f64) -> DVec3 {
    const EASE: f64 = 0.001;
    let r = p - eye;
    let d = r.length();
    let depth = EYE_RADIUS + LID_GAP - d;
    // d ≈ 0 cannot be skin; the guard only keeps the direction finite.
    if depth <= 0.0 || d < 1e-9 {
        return DVec3::ZERO;
    }
    // The closing line starts above the opening and ends below it.
    let (top, bottom) = (eye.y + 0.009, eye.y - 0.009);
    let line = top - closure * (top - bottom);
    let above = smoothstep(line - 0.0015, line + 0.0015, p.y);
    if above == 0.0 {
        return DVec3::ZERO;
    }
    let eased = if depth >= EASE { depth - 0.5 * EASE } else { depth * depth / (2.0 * EASE) };
    above * eased * (r / d)
}

/// POSITION deltas of an expression on `positions`. Components are `f32` with −0 turned
/// into +0, so "exactly zero" is one bit pattern.
fn position_deltas(motions: &[Motion], positions: &[Vec3]) -> Vec<Vec3> {
    positions
        .iter()
        .map(|p| {
            let p = p.as_dvec3();
            let d = motions.iter().fold(DVec3::ZERO, |acc, m| acc + displacement(m, p));
            d.as_vec3() + Vec3::ZERO
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// The head, as plain data for the writer.

/// One morph target of one primitive, dense.
struct TargetData {
    position: Vec<Vec3>,
    normal: Vec<Vec3>,
}

/// One triangle primitive.
struct PrimitiveData {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    material: usize,
    targets: Vec<TargetData>,
}

/// The mesh's primitives: skin, left eye, right eye.
struct Head {
    primitives: Vec<PrimitiveData>,
}

fn build_head(params: &HeadParams) -> Head {
    let grid = LatLong::for_triangles(params.target_triangles);
    let skin = skin_primitive(grid);
    let eyes = [1.0, -1.0].map(|side| eye_primitive(eye_center(side)));
    let mut primitives = vec![skin];
    primitives.extend(eyes);
    Head { primitives }
}

/// The skin and its expressions. NORMAL deltas are the normals of the displaced surface
/// minus the base normals, so they are zero wherever no neighbouring vertex moved.
fn skin_primitive(grid: LatLong) -> PrimitiveData {
    let surface = lat_long_surface(grid, skin_point);
    let normals = smooth_normals(&surface.positions, &surface.indices, &surface.weld);
    let targets = expressions()
        .iter()
        .map(|(_, motions)| {
            let position = position_deltas(motions, &surface.positions);
            let moved: Vec<Vec3> = surface.positions.iter().zip(&position).map(|(p, d)| *p + *d).collect();
            let normal = smooth_normals(&moved, &surface.indices, &surface.weld)
                .iter()
                .zip(&normals)
                .map(|(n, n0)| (*n - *n0) + Vec3::ZERO)
                .collect();
            TargetData { position, normal }
        })
        .collect();
    PrimitiveData {
        positions: surface.positions,
        normals,
        uvs: surface.uvs,
        indices: surface.indices,
        material: 0,
        targets,
    }
}

/// An eyeball: a sphere whose pole looks forward (+Z), so the pole of its UVs (v = 0) is
/// where a texture would paint the pupil. No expression moves the eyes; their targets are
/// zero, present because every primitive of a mesh needs the same target count.
fn eye_primitive(center: DVec3) -> PrimitiveData {
    // (x, y, z) → (x, −z, y) is a proper rotation taking the grid's +Y pole to +Z.
    let surface = lat_long_surface(EYE_GRID, |d| center + EYE_RADIUS * DVec3::new(d.x, -d.z, d.y));
    let normals = smooth_normals(&surface.positions, &surface.indices, &surface.weld);
    let zero = vec![Vec3::ZERO; surface.positions.len()];
    let targets = TARGET_NAMES.iter().map(|_| TargetData { position: zero.clone(), normal: zero.clone() }).collect();
    PrimitiveData {
        positions: surface.positions,
        normals,
        uvs: surface.uvs,
        indices: surface.indices,
        material: 1,
        targets,
    }
}

/// Key times (seconds) and the weights of (eyeBlinkLeft and eyeBlinkRight, jawOpen) at
/// each: blinks at 0.6 s, 2.1 s and 3.6 s, the jaw opening once between 1.0 s and 2.8 s.
const ANIMATION_KEYS: [(f32, f32, f32); 16] = [
    (0.0, 0.0, 0.0),
    (0.5, 0.0, 0.0),
    (0.6, 1.0, 0.0),
    (0.7, 0.0, 0.0),
    (1.0, 0.0, 0.0),
    (1.5, 0.0, 1.0),
    (2.0, 0.0, 1.0),
    (2.1, 1.0, 1.0),
    (2.2, 0.0, 1.0),
    (2.8, 0.0, 0.0),
    (3.0, 0.0, 0.0),
    (3.5, 0.0, 0.0),
    (3.6, 1.0, 0.0),
    (3.7, 0.0, 0.0),
    (4.2, 0.0, 0.0),
    (4.5, 0.0, 0.0),
];

/// The animation's output: one weight per target per key, targets fastest.
fn animation_weights() -> Vec<f32> {
    let mut out = Vec::with_capacity(ANIMATION_KEYS.len() * TARGET_NAMES.len());
    for &(_, blink, jaw) in &ANIMATION_KEYS {
        out.extend(TARGET_NAMES.iter().map(|&name| match name {
            "eyeBlinkLeft" | "eyeBlinkRight" => blink,
            "jawOpen" => jaw,
            _ => 0.0,
        }));
    }
    out
}

// ---------------------------------------------------------------------------------------
// Writing: the head becomes an `Asset`, saved by the library's one GLB writer.

/// Appends the head's bufferViews and accessors to an [`Asset`]. Every bufferView starts
/// on a 4-byte boundary and holds exactly one array, so no accessor needs a byteOffset or
/// a byteStride.
struct AccessorWriter {
    asset: Asset,
    /// The all-zero sparse VEC3 accessor of each vertex count seen, shared by every target
    /// that does not move a primitive.
    zero_accessors: Vec<(usize, usize)>,
}

impl AccessorWriter {
    fn accessor(&mut self, accessor: Value) -> usize {
        self.asset.push("accessors", accessor)
    }

    /// A dense VEC3 float vertex attribute; `with_bounds` adds the min/max POSITION needs.
    fn vec3(&mut self, data: &[Vec3], with_bounds: bool) -> usize {
        let bytes = f32_bytes(data.iter().flat_map(|v| v.to_array()));
        let view = self.asset.append_buffer_view(&bytes, None, Some(gl::ARRAY_BUFFER));
        let mut a = json!({"bufferView": view, "componentType": gl::FLOAT, "count": data.len(), "type": "VEC3"});
        if with_bounds {
            let (min, max) = bounds(data);
            a["min"] = min;
            a["max"] = max;
        }
        self.accessor(a)
    }

    /// A dense VEC2 float vertex attribute (TEXCOORD_0).
    fn vec2(&mut self, data: &[[f32; 2]]) -> usize {
        let bytes = f32_bytes(data.iter().flatten().copied());
        let view = self.asset.append_buffer_view(&bytes, None, Some(gl::ARRAY_BUFFER));
        self.accessor(json!({"bufferView": view, "componentType": gl::FLOAT, "count": data.len(), "type": "VEC2"}))
    }

    /// Triangle indices, as u16 when every index fits (65535 is primitive restart).
    fn indices(&mut self, indices: &[u32], n_verts: usize) -> usize {
        let (bytes, component) = index_bytes(indices, n_verts);
        let view = self.asset.append_buffer_view(&bytes, None, Some(gl::ELEMENT_ARRAY_BUFFER));
        self.accessor(json!({"bufferView": view, "componentType": component, "count": indices.len(), "type": "SCALAR"}))
    }

    /// A float scalar array for an animation sampler; inputs need min/max.
    fn scalars(&mut self, data: &[f32], with_bounds: bool) -> usize {
        let view = self.asset.append_buffer_view(&f32_bytes(data.iter().copied()), None, None);
        let mut a = json!({"bufferView": view, "componentType": gl::FLOAT, "count": data.len(), "type": "SCALAR"});
        if with_bounds {
            let min = data.iter().copied().fold(f32::INFINITY, f32::min);
            let max = data.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            a["min"] = json!([f64::from(min)]);
            a["max"] = json!([f64::from(max)]);
        }
        self.accessor(a)
    }

    /// A morph-target delta as a sparse accessor without base bufferView (zeros), holding
    /// the non-zero entries only; an all-zero delta keeps one entry, because a sparse
    /// accessor needs count ≥ 1. min/max are over all values, zeros included.
    fn sparse_delta(&mut self, dense: &[Vec3]) -> usize {
        let mut indices: Vec<u32> = (0..dense.len()).filter(|&v| dense[v] != Vec3::ZERO).map(to_u32).collect();
        if indices.is_empty() {
            if let Some(&(_, a)) = self.zero_accessors.iter().find(|(n, _)| *n == dense.len()) {
                return a;
            }
            indices.push(0);
        }
        let values = f32_bytes(indices.iter().flat_map(|&v| dense[v as usize].to_array()));
        let (index_bytes, component) = index_bytes(&indices, dense.len());
        let index_view = self.asset.append_buffer_view(&index_bytes, None, None);
        let value_view = self.asset.append_buffer_view(&values, None, None);
        let (min, max) = bounds(dense);
        let a = self.accessor(json!({
            "componentType": gl::FLOAT,
            "count": dense.len(),
            "type": "VEC3",
            "min": min,
            "max": max,
            "sparse": {
                "count": indices.len(),
                "indices": {"bufferView": index_view, "componentType": component},
                "values": {"bufferView": value_view},
            },
        }));
        if dense.iter().all(|d| *d == Vec3::ZERO) {
            self.zero_accessors.push((dense.len(), a));
        }
        a
    }
}

fn f32_bytes(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

/// Indices as little-endian u16 when every vertex index is below 65535, else u32, with the
/// glTF componentType.
fn index_bytes(indices: &[u32], n_verts: usize) -> (Vec<u8>, u32) {
    if n_verts <= usize::from(u16::MAX) {
        // Every index is below n_verts ≤ 65535, so it fits in a u16.
        let bytes = indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect();
        (bytes, gl::UNSIGNED_SHORT)
    } else {
        (indices.iter().flat_map(|&i| i.to_le_bytes()).collect(), gl::UNSIGNED_INT)
    }
}

/// Component-wise min and max, as JSON numbers holding the exact `f32` values (an `f32`
/// widens to `f64` exactly, and serde_json prints `f64` so that it reads back the same),
/// so the validator's comparison with the data is exact.
fn bounds(data: &[Vec3]) -> (Value, Value) {
    let min = data.iter().copied().fold(Vec3::INFINITY, Vec3::min);
    let max = data.iter().copied().fold(Vec3::NEG_INFINITY, Vec3::max);
    let to_json = |v: Vec3| json!(v.to_array().map(|c| f64::from(c + 0.0)));
    (to_json(min), to_json(max))
}

/// The head as an [`Asset`]: the document, with its bytes in buffer 0.
fn head_to_asset(head: &Head) -> Asset {
    let material = |name: &str, color: [f64; 4], roughness: f64| {
        json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": color,
                "metallicFactor": 0.0,
                "roughnessFactor": roughness,
            },
        })
    };
    let document = json!({
        "asset": {"version": "2.0", "generator": "morphmix procedural head"},
        "scene": 0,
        "scenes": [{"name": "Scene", "nodes": [0]}],
        "nodes": [{"name": "Head", "mesh": 0}],
        "meshes": [],
        "materials": [
            material("skin", [0.8, 0.57, 0.47, 1.0], 0.6),
            material("eye", [0.95, 0.95, 0.93, 1.0], 0.15),
        ],
        // Filled below; listed now so the keys keep this order.
        "animations": [],
        "accessors": [],
        "bufferViews": [],
        "buffers": [],
    });
    let asset = Asset::new(document).expect("the document above is a glTF 2.0 root object");
    let mut w = AccessorWriter { asset, zero_accessors: Vec::new() };
    let mut primitives = Vec::new();
    for prim in &head.primitives {
        let position = w.vec3(&prim.positions, true);
        let normal = w.vec3(&prim.normals, false);
        let uv = w.vec2(&prim.uvs);
        let indices = w.indices(&prim.indices, prim.positions.len());
        primitives.push(json!({
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv},
            "indices": indices,
            "material": prim.material,
            "mode": 4,
        }));
    }
    // Targets after all base data, so the base attributes stay one contiguous block.
    for (prim, json_prim) in head.primitives.iter().zip(&mut primitives) {
        let targets: Vec<Value> = prim
            .targets
            .iter()
            .map(|t| {
                let position = w.sparse_delta(&t.position);
                let normal = w.sparse_delta(&t.normal);
                json!({"POSITION": position, "NORMAL": normal})
            })
            .collect();
        json_prim["targets"] = Value::Array(targets);
    }
    let times: Vec<f32> = ANIMATION_KEYS.iter().map(|k| k.0).collect();
    let input = w.scalars(&times, true);
    let output = w.scalars(&animation_weights(), false);
    let mut asset = w.asset;
    asset.push(
        "meshes",
        json!({
            "name": "Head",
            "primitives": primitives,
            "weights": vec![0.0; TARGET_NAMES.len()],
            "extras": {"targetNames": TARGET_NAMES},
        }),
    );
    asset.push(
        "animations",
        json!({
            "name": "blinkAndJaw",
            "samplers": [{"input": input, "output": output, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
        }),
    );
    asset
}

/// The humanoid bones of [`head_vrm1_glb`]: the bones VRM 1.0 requires, each with its
/// parent (an index into this list, `None` for the root) and translation from it. The
/// values are exact in binary, so the `head` bone lands on the origin, where the head mesh
/// is modelled; arms are horizontal (VRM's T-pose) along ±X, the character's left being +X.
pub const VRM1_BONES: [(&str, Option<usize>, [f64; 3]); 15] = [
    ("hips", None, [0.0, -0.75, 0.0]),
    ("spine", Some(0), [0.0, 0.25, 0.0]),
    ("head", Some(1), [0.0, 0.5, 0.0]),
    ("leftUpperArm", Some(1), [0.125, 0.25, 0.0]),
    ("leftLowerArm", Some(3), [0.25, 0.0, 0.0]),
    ("leftHand", Some(4), [0.25, 0.0, 0.0]),
    ("rightUpperArm", Some(1), [-0.125, 0.25, 0.0]),
    ("rightLowerArm", Some(6), [-0.25, 0.0, 0.0]),
    ("rightHand", Some(7), [-0.25, 0.0, 0.0]),
    ("leftUpperLeg", Some(0), [0.125, -0.0625, 0.0]),
    ("leftLowerLeg", Some(9), [0.0, -0.375, 0.0]),
    ("leftFoot", Some(10), [0.0, -0.375, 0.0]),
    ("rightUpperLeg", Some(0), [-0.125, -0.0625, 0.0]),
    ("rightLowerLeg", Some(12), [0.0, -0.375, 0.0]),
    ("rightFoot", Some(13), [0.0, -0.375, 0.0]),
];

/// One expression of [`head_vrm1_glb`]: its key, whether it is a preset (else custom),
/// and its binds as (target name, weight).
pub type Vrm1Expression = (&'static str, bool, &'static [(&'static str, f64)]);

/// The expressions of [`head_vrm1_glb`]. `relaxed`, `neutral` and the look presets are
/// left free on purpose, so that tests can register a new target in a free preset slot.
pub const VRM1_EXPRESSIONS: [Vrm1Expression; 15] = [
    ("happy", true, &[("mouthSmileLeft", 1.0), ("mouthSmileRight", 1.0)]),
    ("angry", true, &[("browDownLeft", 1.0), ("browDownRight", 1.0), ("mouthFrown", 0.5)]),
    ("sad", true, &[("browInnerUp", 1.0), ("mouthFrown", 1.0)]),
    ("surprised", true, &[("surprise", 1.0)]),
    ("aa", true, &[("jawOpen", 1.0)]),
    ("ih", true, &[("jawOpen", 0.25), ("mouthSmileLeft", 0.5), ("mouthSmileRight", 0.5)]),
    ("ou", true, &[("mouthPucker", 1.0)]),
    ("ee", true, &[("jawOpen", 0.375), ("mouthSmileLeft", 0.25), ("mouthSmileRight", 0.25)]),
    ("oh", true, &[("jawOpen", 0.625), ("mouthPucker", 0.625)]),
    ("blink", true, &[("eyeBlinkLeft", 1.0), ("eyeBlinkRight", 1.0)]),
    ("blinkLeft", true, &[("eyeBlinkLeft", 1.0)]),
    ("blinkRight", true, &[("eyeBlinkRight", 1.0)]),
    ("disgust", false, &[("disgust", 1.0)]),
    ("yawn", false, &[("yawn", 1.0)]),
    ("cheekPuff", false, &[("cheekPuff", 1.0)]),
];

/// Builds the head as a VRM 1.0 avatar and returns it as a GLB (a `.vrm` file).
///
/// [`head_asset`] plus a `VRMC_vrm` extension (specVersion 1.0) with meta, the humanoid
/// of [`VRM1_BONES`] and the expressions of [`VRM1_EXPRESSIONS`], bound through node 0,
/// the node that shows the mesh. `angry` also has a material color bind (the skin
/// reddens), which morphmix reports as not carried over when a recipe uses `vrm:angry`,
/// and `happy` blends blinking out.
pub fn head_vrm1_glb(params: &HeadParams) -> Vec<u8> {
    crate::gltf::glb_bytes(&head_vrm1_asset(params)).expect("heads are bounded by MAX_TRIANGLES, far below GLB's 4 GiB")
}

/// Builds the VRM 1.0 avatar as an [`Asset`] (what [`head_vrm1_glb`] writes).
pub fn head_vrm1_asset(params: &HeadParams) -> Asset {
    let mut asset = head_asset(params);
    // Node 0 keeps the mesh (the weights animation targets it); the bones follow it.
    let first_bone = asset.array("nodes").len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); VRM1_BONES.len()];
    for (b, (_, parent, _)) in VRM1_BONES.iter().enumerate() {
        if let Some(p) = parent {
            children[*p].push(first_bone + b);
        }
    }
    let head_bone = VRM1_BONES.iter().position(|(name, _, _)| *name == "head").expect("head is a required bone");
    children[head_bone].push(0);
    let mut human_bones = serde_json::Map::new();
    for (b, (name, _, translation)) in VRM1_BONES.iter().enumerate() {
        let mut node = json!({"name": name, "translation": translation});
        if !children[b].is_empty() {
            node["children"] = json!(children[b]);
        }
        let index = asset.push("nodes", node);
        human_bones.insert((*name).to_owned(), json!({"node": index}));
    }
    let mut preset = serde_json::Map::new();
    let mut custom = serde_json::Map::new();
    for (key, is_preset, binds) in VRM1_EXPRESSIONS {
        let morph_target_binds: Vec<Value> = binds
            .iter()
            .map(|(target, weight)| {
                let index = TARGET_NAMES.iter().position(|t| t == target).expect("bound targets are the head's");
                json!({"node": 0, "index": index, "weight": weight})
            })
            .collect();
        let mut expression = json!({"morphTargetBinds": morph_target_binds, "isBinary": false});
        if key == "angry" {
            expression["materialColorBinds"] =
                json!([{"material": 0, "type": "color", "targetValue": [0.9, 0.45, 0.4, 1.0]}]);
        }
        if key == "happy" {
            // A smile narrows the eyes; blinking on top of it would close them twice.
            expression["overrideBlink"] = json!("blend");
        }
        let slot = if is_preset { &mut preset } else { &mut custom };
        slot.insert(key.to_owned(), expression);
    }
    let json = asset.json_mut();
    json["scenes"][0]["nodes"] = json!([first_bone]);
    json["extensionsUsed"] = json!(["VRMC_vrm"]);
    json["extensions"] = json!({
        "VRMC_vrm": {
            "specVersion": "1.0",
            "meta": {
                "name": "morphmix procedural head",
                "version": "1",
                "authors": ["morphmix"],
                "copyrightInformation": "Generated by morphmix's procedural head code (src/procedural.rs)",
                "licenseUrl": "https://vrm.dev/licenses/1.0/",
                "avatarPermission": "everyone",
                "allowExcessivelyViolentUsage": false,
                "allowExcessivelySexualUsage": false,
                "commercialUsage": "corporation",
                "allowPoliticalOrReligiousUsage": false,
                "allowAntisocialOrHateUsage": false,
                "creditNotation": "unnecessary",
                "allowRedistribution": true,
                "modification": "allowModificationRedistribution",
            },
            "humanoid": {"humanBones": human_bones},
            "expressions": {"preset": preset, "custom": custom},
        }
    });
    json["asset"]["generator"] = json!("morphmix procedural head (VRM 1.0)");
    asset
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A GLB split into its JSON document and BIN chunk, with the container checked.
    struct Glb {
        doc: Value,
        bin: Vec<u8>,
    }

    fn u32_at(bytes: &[u8], at: usize) -> u32 {
        u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
    }

    fn parse(bytes: &[u8]) -> Glb {
        assert_eq!(&bytes[0..4], b"glTF");
        assert_eq!(u32_at(bytes, 4), 2);
        assert_eq!(u32_at(bytes, 8) as usize, bytes.len());
        let json_len = u32_at(bytes, 12) as usize;
        assert_eq!(&bytes[16..20], b"JSON");
        assert_eq!(json_len % 4, 0);
        let json = &bytes[20..20 + json_len];
        let bin_at = 20 + json_len;
        let bin_len = u32_at(bytes, bin_at) as usize;
        assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
        assert_eq!(bin_len % 4, 0);
        assert_eq!(bin_at + 8 + bin_len, bytes.len());
        let doc: Value = serde_json::from_slice(json).unwrap();
        assert_eq!(doc["buffers"][0]["byteLength"].as_u64(), Some(bin_len as u64));
        Glb { doc, bin: bytes[bin_at + 8..].to_vec() }
    }

    impl Glb {
        fn view_bytes(&self, view: &Value) -> &[u8] {
            let v = &self.doc["bufferViews"][view.as_u64().unwrap() as usize];
            let at = v["byteOffset"].as_u64().unwrap() as usize;
            &self.bin[at..at + v["byteLength"].as_u64().unwrap() as usize]
        }

        fn integers(&self, view: &Value, component: &Value, count: usize) -> Vec<u32> {
            let bytes = self.view_bytes(view);
            let all: Vec<u32> = match component.as_u64() {
                Some(c) if c == u64::from(gl::UNSIGNED_SHORT) => {
                    bytes.chunks_exact(2).map(|c| u32::from(u16::from_le_bytes([c[0], c[1]]))).collect()
                }
                Some(c) if c == u64::from(gl::UNSIGNED_INT) => bytes.chunks_exact(4).map(|c| u32_at(c, 0)).collect(),
                other => panic!("unexpected index component type {other:?}"),
            };
            assert_eq!(all.len(), count, "the bufferView holds exactly the array");
            all
        }

        fn indices(&self, accessor: &Value) -> Vec<u32> {
            let a = &self.doc["accessors"][accessor.as_u64().unwrap() as usize];
            let count = a["count"].as_u64().unwrap() as usize;
            self.integers(&a["bufferView"], &a["componentType"], count)
        }

        /// Float accessor as rows of `n` components; dense, or sparse over zeros.
        fn floats(&self, accessor: &Value, n: usize) -> Vec<Vec<f32>> {
            let a = &self.doc["accessors"][accessor.as_u64().unwrap() as usize];
            assert_eq!(a["componentType"], json!(gl::FLOAT));
            let count = a["count"].as_u64().unwrap() as usize;
            let decode = |bytes: &[u8]| -> Vec<Vec<f32>> {
                bytes
                    .chunks_exact(4 * n)
                    .map(|row| row.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
                    .collect()
            };
            match a.get("sparse") {
                None => decode(self.view_bytes(&a["bufferView"])),
                Some(sparse) => {
                    assert!(a.get("bufferView").is_none());
                    let mut rows = vec![vec![0.0; n]; count];
                    let (ids, values) = self.sparse(sparse);
                    for (i, row) in ids.iter().zip(decode(values)) {
                        rows[*i as usize] = row;
                    }
                    rows
                }
            }
        }

        fn sparse(&self, sparse: &Value) -> (Vec<u32>, &[u8]) {
            let count = sparse["count"].as_u64().unwrap() as usize;
            let ids = &sparse["indices"];
            let ids = self.integers(&ids["bufferView"], &ids["componentType"], count);
            (ids, self.view_bytes(&sparse["values"]["bufferView"]))
        }

        fn primitives(&self) -> &Vec<Value> {
            self.doc["meshes"][0]["primitives"].as_array().unwrap()
        }

        fn attribute(&self, prim: usize, name: &str) -> Vec<Vec<f32>> {
            let n = if name == "TEXCOORD_0" { 2 } else { 3 };
            self.floats(&self.primitives()[prim]["attributes"][name], n)
        }

        fn target(&self, prim: usize, target: &str, attribute: &str) -> Vec<Vec<f32>> {
            let t = TARGET_NAMES.iter().position(|n| *n == target).unwrap();
            self.floats(&self.primitives()[prim]["targets"][t][attribute], 3)
        }

        /// Vertices the sparse POSITION delta of `target` lists, on the skin.
        fn moved(&self, target: &str) -> Vec<u32> {
            let t = TARGET_NAMES.iter().position(|n| *n == target).unwrap();
            let a = &self.primitives()[0]["targets"][t]["POSITION"];
            let a = &self.doc["accessors"][a.as_u64().unwrap() as usize];
            self.sparse(&a["sparse"]).0
        }
    }

    fn head(target_triangles: usize) -> Glb {
        parse(&head_glb(&HeadParams { target_triangles }))
    }

    /// The exact position, as a map key (−0 and +0 are one key).
    fn bits(p: &[f32]) -> [u32; 3] {
        [0, 1, 2].map(|c| (p[c] + 0.0).to_bits())
    }

    #[test]
    fn triangle_count_is_within_ten_percent() {
        for request in (1_000..=400_000).step_by(997) {
            let got = skin_triangle_count(&HeadParams { target_triangles: request });
            assert!(got.abs_diff(request) * 50 <= request, "{request}: {got}");
        }
        for (request, tolerance) in
            [(32, 0.10), (100, 0.10), (1_000, 0.02), (10_000, 0.02), (33_333, 0.02), (100_000, 0.02), (400_000, 0.02)]
        {
            let got = skin_triangle_count(&HeadParams { target_triangles: request }) as f64;
            let error = (got - request as f64).abs() / request as f64;
            assert!(error <= tolerance, "{request}: {got}");
        }
        let glb = head(10_000);
        let skin = glb.indices(&glb.primitives()[0]["indices"]).len() / 3;
        assert_eq!(skin, skin_triangle_count(&HeadParams::default()));
        let eye = glb.indices(&glb.primitives()[1]["indices"]).len() / 3;
        assert_eq!(eye, EYE_TRIANGLES);
    }

    #[test]
    fn document_has_one_mesh_of_three_primitives_with_named_targets() {
        let glb = head(10_000);
        let doc = &glb.doc;
        assert_eq!(doc["asset"]["version"], "2.0");
        assert_eq!(doc["asset"]["generator"], "morphmix procedural head");
        assert_eq!(doc["nodes"][0]["mesh"], 0);
        assert_eq!(doc["scenes"][0]["nodes"], json!([0]));
        let mesh = &doc["meshes"][0];
        assert_eq!(mesh["extras"]["targetNames"], json!(TARGET_NAMES));
        assert_eq!(mesh["weights"], json!(vec![0.0; TARGET_NAMES.len()]));
        assert_eq!(glb.primitives().len(), 3);
        assert!(TARGET_NAMES.len() >= 12);
        let names: Vec<&str> = expressions().iter().map(|(n, _)| *n).collect();
        assert_eq!(names, TARGET_NAMES);
        for (i, prim) in glb.primitives().iter().enumerate() {
            assert_eq!(prim["mode"], 4);
            assert_eq!(prim["material"], if i == 0 { 0 } else { 1 });
            let targets = prim["targets"].as_array().unwrap();
            assert_eq!(targets.len(), TARGET_NAMES.len());
            for t in targets {
                assert!(t["POSITION"].is_u64() && t["NORMAL"].is_u64());
            }
        }
    }

    #[test]
    fn buffer_views_are_aligned_and_targeted_as_the_spec_wants() {
        let glb = head(10_000);
        let doc = &glb.doc;
        let views = doc["bufferViews"].as_array().unwrap();
        for v in views {
            let (at, len) = (v["byteOffset"].as_u64().unwrap(), v["byteLength"].as_u64().unwrap());
            assert_eq!(at % 4, 0);
            assert!((at + len) as usize <= glb.bin.len());
        }
        let target_of = |accessor: &Value| {
            let a = &doc["accessors"][accessor.as_u64().unwrap() as usize];
            views[a["bufferView"].as_u64().unwrap() as usize].get("target").cloned()
        };
        for prim in glb.primitives() {
            for accessor in prim["attributes"].as_object().unwrap().values() {
                assert_eq!(target_of(accessor), Some(json!(gl::ARRAY_BUFFER)));
            }
            assert_eq!(target_of(&prim["indices"]), Some(json!(gl::ELEMENT_ARRAY_BUFFER)));
        }
        for a in doc["accessors"].as_array().unwrap() {
            if let Some(sparse) = a.get("sparse") {
                for view in [&sparse["indices"]["bufferView"], &sparse["values"]["bufferView"]] {
                    assert!(views[view.as_u64().unwrap() as usize].get("target").is_none());
                }
                let (ids, _) = glb.sparse(sparse);
                assert!(!ids.is_empty() && ids.windows(2).all(|w| w[0] < w[1]));
                assert!((*ids.last().unwrap() as u64) < a["count"].as_u64().unwrap());
            }
        }
    }

    #[test]
    fn position_bounds_are_the_exact_extremes() {
        let glb = head(10_000);
        for (p, prim) in glb.primitives().iter().enumerate() {
            let mut accessors = vec![prim["attributes"]["POSITION"].clone()];
            accessors.extend(prim["targets"].as_array().unwrap().iter().map(|t| t["POSITION"].clone()));
            for accessor in accessors {
                let rows = glb.floats(&accessor, 3);
                let a = &glb.doc["accessors"][accessor.as_u64().unwrap() as usize];
                for c in 0..3 {
                    let min = rows.iter().map(|r| r[c]).fold(f32::INFINITY, f32::min);
                    let max = rows.iter().map(|r| r[c]).fold(f32::NEG_INFINITY, f32::max);
                    assert_eq!(a["min"][c].as_f64(), Some(f64::from(min)), "primitive {p}");
                    assert_eq!(a["max"][c].as_f64(), Some(f64::from(max)), "primitive {p}");
                }
            }
        }
    }

    #[test]
    fn skin_has_uv_seams_and_welds_into_a_closed_outward_surface() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        let uvs = glb.attribute(0, "TEXCOORD_0");
        assert!(uvs.iter().flatten().all(|c| (0.0..=1.0).contains(c)));
        let mut first: BTreeMap<[u32; 3], usize> = BTreeMap::new();
        let mut seam_pairs = 0;
        let node: Vec<usize> = positions
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let f = *first.entry(bits(p)).or_insert(v);
                if f != v {
                    assert_ne!(uvs[f], uvs[v], "duplicates exist only for their UVs");
                    seam_pairs += 1;
                }
                f
            })
            .collect();
        assert!(seam_pairs > 0);
        // Welded, every edge has exactly two triangles, which use it in opposite
        // directions: (uses, +1 per a→b with a < b, −1 per b→a).
        let mut edges: BTreeMap<(usize, usize), (u32, i32)> = BTreeMap::new();
        let mut volume = 0.0;
        let point = |v: usize| DVec3::from_array([0, 1, 2].map(|c| f64::from(positions[v][c])));
        for tri in glb.indices(&glb.primitives()[0]["indices"]).chunks_exact(3) {
            let n = [0, 1, 2].map(|k| node[tri[k] as usize]);
            for k in 0..3 {
                let (a, b) = (n[k], n[(k + 1) % 3]);
                assert_ne!(a, b, "degenerate triangle");
                let edge = edges.entry((a.min(b), a.max(b))).or_default();
                edge.0 += 1;
                edge.1 += if a < b { 1 } else { -1 };
            }
            volume += point(n[0]).dot(point(n[1]).cross(point(n[2]))) / 6.0;
        }
        assert!(edges.values().all(|&e| e == (2, 0)), "closed and consistently wound");
        assert!(volume > 0.002 && volume < 0.005, "outward winding, head-sized: {volume} m³");
    }

    #[test]
    fn seam_copies_agree_on_normals_and_every_delta() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        let normals = glb.attribute(0, "NORMAL");
        let deltas: Vec<Vec<Vec<f32>>> =
            TARGET_NAMES.iter().flat_map(|t| [glb.target(0, t, "POSITION"), glb.target(0, t, "NORMAL")]).collect();
        let mut first: BTreeMap<[u32; 3], usize> = BTreeMap::new();
        for (v, p) in positions.iter().enumerate() {
            let f = *first.entry(bits(p)).or_insert(v);
            assert_eq!(normals[f], normals[v]);
            for d in &deltas {
                assert_eq!(d[f], d[v]);
            }
        }
        for n in &normals {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn gltf_crate_reads_the_same_vertices_and_targets() {
        // The gltf crate as an independent oracle for the container, sparse accessors
        // without base bufferView, and index widths (u16 here, u32 above 65535 vertices).
        for target_triangles in [10_000, 150_000] {
            let bytes = head_glb(&HeadParams { target_triangles });
            let glb = parse(&bytes);
            let gltf = ::gltf::Gltf::from_slice(&bytes).unwrap();
            let blob = gltf.blob.as_deref();
            let mesh = gltf.document.meshes().next().unwrap();
            for (p, prim) in mesh.primitives().enumerate() {
                let reader = prim.reader(|b| if b.index() == 0 { blob } else { None });
                let positions: Vec<Vec<f32>> = reader.read_positions().unwrap().map(Vec::from).collect();
                assert_eq!(positions, glb.attribute(p, "POSITION"));
                let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
                assert_eq!(indices, glb.indices(&glb.primitives()[p]["indices"]));
                let targets: Vec<_> = reader.read_morph_targets().collect();
                assert_eq!(targets.len(), TARGET_NAMES.len());
                for (name, (position, normal, tangent)) in TARGET_NAMES.iter().zip(targets) {
                    let position: Vec<Vec<f32>> = position.unwrap().map(Vec::from).collect();
                    let normal: Vec<Vec<f32>> = normal.unwrap().map(Vec::from).collect();
                    assert_eq!(position, glb.target(p, name, "POSITION"), "{name}");
                    assert_eq!(normal, glb.target(p, name, "NORMAL"), "{name}");
                    assert!(tangent.is_none());
                }
            }
        }
    }

    #[test]
    fn committed_samples_are_what_the_generator_builds() {
        // A change here without `cargo run --release --example make_samples` fails. The
        // committed bytes were built by another process at another time, and by a release
        // build: matching them is what "the same HeadParams give the same bytes" claims,
        // which calling the generator twice in one process could not show.
        type Generator = fn(&HeadParams) -> Vec<u8>;
        let samples: [(&str, usize, Generator); 3] = [
            ("head_10k.glb", 10_000, head_glb),
            ("head_100k.glb", 100_000, head_glb),
            ("head_vrm1.vrm", 10_000, head_vrm1_glb),
        ];
        for (file, target_triangles, build) in samples {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("samples").join(file);
            let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let built = build(&HeadParams { target_triangles });
            assert!(committed == built, "{file} is stale: run the make_samples example");
            assert!(built.len() < 4 << 20, "{file} must stay under 4 MiB");
        }
    }

    #[test]
    fn the_vrm1_head_is_the_head_with_a_humanoid_and_bound_expressions() {
        let params = HeadParams { target_triangles: 2_000 };
        let plain = parse(&head_glb(&params));
        let vrm = parse(&head_vrm1_glb(&params));
        // The same mesh, bytes and animation; node 0 still shows the mesh.
        assert_eq!(vrm.bin, plain.bin);
        for key in ["meshes", "accessors", "bufferViews", "animations", "materials"] {
            assert_eq!(vrm.doc[key], plain.doc[key], "{key}");
        }
        assert_eq!(vrm.doc["nodes"][0], plain.doc["nodes"][0]);
        let ext = &vrm.doc["extensions"]["VRMC_vrm"];
        assert_eq!(ext["specVersion"], "1.0");
        assert_eq!(vrm.doc["extensionsUsed"], json!(["VRMC_vrm"]));
        for field in ["name", "authors", "licenseUrl"] {
            assert!(!ext["meta"][field].is_null(), "meta.{field} is required");
        }
        // Every required bone, a tree from the scene's root, the mesh below the head.
        let nodes = vrm.doc["nodes"].as_array().unwrap();
        let bones = ext["humanoid"]["humanBones"].as_object().unwrap();
        assert_eq!(bones.len(), VRM1_BONES.len());
        let parent_of =
            |n: usize| nodes.iter().position(|p| p["children"].as_array().is_some_and(|c| c.contains(&json!(n))));
        let node_of = |bone: &str| bones[bone]["node"].as_u64().unwrap() as usize;
        assert_eq!(vrm.doc["scenes"][0]["nodes"], json!([node_of("hips")]));
        assert_eq!(parent_of(0), Some(node_of("head")));
        for (bone, parent, _) in VRM1_BONES {
            let expected = parent.map(|p| node_of(VRM1_BONES[p].0));
            assert_eq!(parent_of(node_of(bone)), expected, "{bone}");
        }
        // The head bone is at the origin: the chain's translations add up to zero.
        let mut at = node_of("head");
        let mut y = 0.0;
        while let Some(p) = Some(at).filter(|&n| n != 0) {
            y += nodes[p]["translation"][1].as_f64().unwrap();
            match parent_of(p) {
                Some(up) => at = up,
                None => break,
            }
        }
        assert_eq!(y, 0.0);
        // Expressions bind node 0's targets by index, as named.
        let expressions = crate::vrm::Expressions::from_json(&vrm.doc);
        assert!(expressions.warnings.is_empty(), "{:?}", expressions.warnings);
        assert_eq!(expressions.list.len(), VRM1_EXPRESSIONS.len());
        for (key, is_preset, binds) in VRM1_EXPRESSIONS {
            let e = expressions.find(key).unwrap();
            assert_eq!(e.preset.is_some(), is_preset, "{key}");
            let (terms, warning) = e.terms_on(0);
            assert!(warning.is_none());
            let named: Vec<(&str, f64)> = terms.iter().map(|&(i, w)| (TARGET_NAMES[i], w)).collect();
            assert_eq!(named, binds.to_vec(), "{key}");
        }
    }

    #[test]
    fn jaw_open_moves_the_chin_down_and_leaves_the_crown() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        let delta = glb.target(0, "jawOpen", "POSITION");
        let chin = Vec3::from_array(landmarks().chin);
        let nearest = |to: Vec3| {
            (0..positions.len())
                .min_by(|&a, &b| {
                    let d = |v: usize| Vec3::from_slice(&positions[v]).distance(to);
                    d(a).total_cmp(&d(b))
                })
                .unwrap()
        };
        let v = nearest(chin);
        assert!(delta[v][1] < -0.01, "chin moves down: {:?}", delta[v]);
        assert!(delta[v][2] < 0.0, "and back: {:?}", delta[v]);
        for (p, d) in positions.iter().zip(&delta) {
            if p[1] > 0.01 {
                assert_eq!(d, &vec![0.0; 3], "above the hinge nothing moves");
            }
        }
        let brow = nearest(Vec3::from_array(landmarks().brow_center));
        assert_eq!(delta[brow], vec![0.0; 3]);
    }

    #[test]
    fn sided_targets_move_only_their_side() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        for name in TARGET_NAMES {
            let moved = glb.moved(name);
            assert!(moved.len() > 10, "{name} moves something");
            let side = if name.ends_with("Left") {
                1.0
            } else if name.ends_with("Right") {
                -1.0
            } else {
                continue;
            };
            for v in moved {
                assert!(positions[v as usize][0] * side > 0.0, "{name} moves vertex {v}");
            }
        }
    }

    #[test]
    fn right_targets_mirror_left_targets_exactly() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        let by_position: BTreeMap<[u32; 3], usize> = positions.iter().enumerate().map(|(v, p)| (bits(p), v)).collect();
        for (left, right) in [
            ("mouthSmileLeft", "mouthSmileRight"),
            ("eyeBlinkLeft", "eyeBlinkRight"),
            ("browDownLeft", "browDownRight"),
        ] {
            let (l, r) = (glb.target(0, left, "POSITION"), glb.target(0, right, "POSITION"));
            for (v, p) in positions.iter().enumerate() {
                let mirror = by_position[&bits(&[-p[0], p[1], p[2]])];
                assert_eq!(r[mirror], vec![-l[v][0], l[v][1], l[v][2]], "{left} at {v}");
            }
        }
    }

    #[test]
    fn blink_covers_the_eyeball() {
        let glb = head(10_000);
        let positions = glb.attribute(0, "POSITION");
        let eye = DVec3::from_array(landmarks().left_eye.map(f64::from));
        let delta = glb.target(0, "eyeBlinkLeft", "POSITION");
        let inside = |p: DVec3| p.distance(eye) < EYE_RADIUS;
        let (mut before, mut after) = (0, 0);
        for (p, d) in positions.iter().zip(&delta) {
            let p = DVec3::new(p[0].into(), p[1].into(), p[2].into());
            let d = DVec3::new(d[0].into(), d[1].into(), d[2].into());
            before += usize::from(inside(p));
            after += usize::from(inside(p + d));
        }
        assert!(before > 0, "the eye shows through the open lids");
        assert_eq!(after, 0, "closed lids leave no skin inside the eyeball");
    }

    #[test]
    fn eyes_are_spheres_that_no_target_moves() {
        let glb = head(10_000);
        let marks = landmarks();
        for (prim, center) in [(1, marks.left_eye), (2, marks.right_eye)] {
            let center = Vec3::from_array(center);
            for p in glb.attribute(prim, "POSITION") {
                let r = Vec3::from_slice(&p).distance(center);
                assert!((f64::from(r) - EYE_RADIUS).abs() < 1e-6);
            }
            for name in TARGET_NAMES {
                for attribute in ["POSITION", "NORMAL"] {
                    let d = glb.target(prim, name, attribute);
                    assert!(d.iter().flatten().all(|&c| c == 0.0));
                }
            }
        }
    }

    #[test]
    fn animation_blinks_and_opens_the_jaw_once() {
        let glb = head(1_000);
        let animation = &glb.doc["animations"][0];
        assert_eq!(animation["channels"][0]["target"], json!({"node": 0, "path": "weights"}));
        let sampler = &animation["samplers"][0];
        assert_eq!(sampler["interpolation"], "LINEAR");
        let times: Vec<f32> = glb.floats(&sampler["input"], 1).into_iter().flatten().collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]));
        let weights: Vec<f32> = glb.floats(&sampler["output"], 1).into_iter().flatten().collect();
        assert_eq!(weights.len(), times.len() * TARGET_NAMES.len());
        let column = |name: &str| -> Vec<f32> {
            let t = TARGET_NAMES.iter().position(|n| *n == name).unwrap();
            weights.iter().skip(t).step_by(TARGET_NAMES.len()).copied().collect()
        };
        let rises = |w: &[f32]| w.windows(2).filter(|p| p[0] == 0.0 && p[1] > 0.0).count();
        assert_eq!(column("eyeBlinkLeft"), column("eyeBlinkRight"));
        assert!(rises(&column("eyeBlinkLeft")) >= 2);
        assert_eq!(rises(&column("jawOpen")), 1);
        assert!(column("surprise").iter().all(|&w| w == 0.0));
    }

    #[test]
    fn landmarks_sit_where_a_face_has_them() {
        let m = landmarks();
        assert!(m.left_eye[0] > 0.0 && m.right_eye[0] == -m.left_eye[0]);
        assert!(m.chin[1] < m.mouth[1] && m.mouth[1] < m.nose_tip[1] && m.nose_tip[1] < m.left_eye[1]);
        assert!(m.left_eye[1] < m.brow_center[1]);
        assert!(m.nose_tip[2] > m.mouth[2] && m.nose_tip[2] > m.brow_center[2]);
        assert!(m.mouth_corner_left[0] > 0.0 && m.mouth_corner_right[0] < 0.0);
        // Head height: crown and chin (bottom) of the skin ellipsoid.
        let glb = head(10_000);
        let a = &glb.doc["accessors"][glb.primitives()[0]["attributes"]["POSITION"].as_u64().unwrap() as usize];
        let (min_y, max_y) = (a["min"][1].as_f64().unwrap(), a["max"][1].as_f64().unwrap());
        assert!((max_y - min_y - 0.22).abs() < 0.01 && (min_y + 0.1).abs() < 0.01);
    }
}
