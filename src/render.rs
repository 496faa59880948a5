//! A small deterministic software renderer for previews (no GPU, no I/O).
//!
//! Contract: [`render`] draws triangle meshes ([`Scene`]s, several per frame) through a
//! [`Camera`] into an [`image::RgbaImage`] of the size asked for. Visibility is a
//! z-buffer (the nearer surface wins; on an exact depth tie the triangle drawn first,
//! in scene then triangle order, wins). Shading is Lambert plus a constant ambient
//! term under one [`Light`] fixed to the camera (a headlight slightly above and to the
//! left), two-sided (a surface seen from behind is lit as its front), with per-vertex
//! colours and normals interpolated perspective-correctly; without normals each
//! triangle is flat-shaded with its face normal. Anti-aliasing tests coverage and depth
//! at `supersample²` points per pixel on a regular grid and box-filters them; each
//! triangle is shaded once per pixel, at the mean position of the samples it won
//! (multisampling: the edges of supersampling at a fraction of the shading work).
//! Colours are display values in [0, 1] (no gamma conversion). [`frame`] and
//! [`frame_points`] build a camera that fits the mesh with a margin for a [`View`] and a
//! [`Projection`].
//!
//! Robustness: nothing here panics on bad geometry. Triangles with an index out of
//! range, a non-finite or behind-the-eye vertex, zero screen area, or a vertex beyond a
//! guard band of 2²⁰ samples from the image are skipped (there is no clipping, so a
//! triangle that crosses the eye plane disappears rather than being cut). A vertex
//! without a colour is drawn in [`DEFAULT_COLOR`]; normals whose count differs from the
//! positions' are ignored.
//!
//! Determinism: the output depends only on the inputs, not on rayon's thread count.
//! Vertices are snapped to a fixed-point grid of 1/256 sample and coverage is decided
//! with exact integer edge functions and a top-left rule, so shared edges have neither
//! cracks nor double hits whatever the order. The image is cut into bands of rows; each
//! band tests the triangles binned to it in their global order, then shades and filters
//! its own pixels, so no pixel's arithmetic depends on scheduling.

use std::fmt;
use std::str::FromStr;

use glam::{Vec3, Vec4};
use image::RgbaImage;
use rayon::prelude::*;

/// The colour of a vertex that has none (the previews' base grey).
pub const DEFAULT_COLOR: [f32; 3] = [0.7, 0.7, 0.7];

/// The margin [`frame`] leaves on each side, as a fraction of the image's width and
/// height.
pub const DEFAULT_MARGIN: f32 = 0.05;

/// Sub-sample precision of the fixed-point vertex grid: 8 bits, 1/256 of a sample.
const SUBPIXEL: i64 = 256;
/// Half a sample in fixed point: sample points sit at sample centres.
const HALF: i64 = SUBPIXEL / 2;
/// Vertices farther than this many samples from the image skip their triangle: it keeps
/// the fixed-point edge products far inside i64 (2²⁹ · 2²⁹ < 2⁶³).
const GUARD_BAND: f32 = (1u32 << 20) as f32;
/// Output rows per band, the unit of parallel work.
const BAND_ROWS: u32 = 16;
/// "No triangle" in the per-sample triangle buffer.
const NO_TRIANGLE: u32 = u32::MAX;

/// Where the camera looks from, in mesh space. glTF meshes are +Y up and face +Z, so
/// [`View::Front`] looks at the face, and the character's left side is +X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// From +Z, +Y up.
    Front,
    /// From 45° between +Z and +X (in front, toward the character's left), +Y up.
    ThreeQuarter,
    /// From +X (the character's left side), +Y up.
    Left,
    /// From −X (the character's right side), +Y up.
    Right,
    /// From −Z, +Y up.
    Back,
    /// From +Y, with −Z (the back of the head) at the top of the image.
    Top,
    /// Any direction.
    Custom {
        /// From the subject toward the camera (need not be unit length).
        toward_camera: Vec3,
        /// The direction that should point up in the image (made orthogonal to
        /// `toward_camera`; a parallel one is replaced by +Y or +Z).
        up: Vec3,
    },
}

impl View {
    /// The unit direction from the subject toward the camera and the image's up
    /// direction, before orthogonalisation.
    fn directions(self) -> (Vec3, Vec3) {
        match self {
            View::Front => (Vec3::Z, Vec3::Y),
            View::ThreeQuarter => {
                (Vec3::new(std::f32::consts::FRAC_1_SQRT_2, 0.0, std::f32::consts::FRAC_1_SQRT_2), Vec3::Y)
            }
            View::Left => (Vec3::X, Vec3::Y),
            View::Right => (Vec3::NEG_X, Vec3::Y),
            View::Back => (Vec3::NEG_Z, Vec3::Y),
            View::Top => (Vec3::Y, Vec3::NEG_Z),
            View::Custom { toward_camera, up } => (toward_camera, up),
        }
    }

    /// The camera's orthonormal axes: (right, up, back), `back` pointing from the subject
    /// toward the camera. A zero or non-finite direction falls back to [`View::Front`].
    pub fn basis(self) -> (Vec3, Vec3, Vec3) {
        let (toward, up) = self.directions();
        let back = toward.try_normalize().unwrap_or(Vec3::Z);
        // Pick the first "up" that is not parallel to the view direction, so that a top
        // view with +Y up still has a well-defined right.
        let right = [up, Vec3::Y, Vec3::Z]
            .into_iter()
            .find_map(|u| u.cross(back).try_normalize().filter(|r| r.is_finite()))
            .unwrap_or(Vec3::X);
        (right, back.cross(right), back)
    }

    /// This view of a subject turned by `turn` (from its own axes into the scene's):
    /// the same view when `turn` is the identity, else the [`View::Custom`] that sees
    /// the turned subject as this view sees it unturned.
    pub fn turned(self, turn: glam::Mat4) -> View {
        if turn == glam::Mat4::IDENTITY {
            return self;
        }
        let (toward, up) = self.directions();
        // The facing turn maps the scene to the subject's own axes; its inverse brings
        // the view's directions into the scene.
        let inverse = turn.inverse();
        View::Custom { toward_camera: inverse.transform_vector3(toward), up: inverse.transform_vector3(up) }
    }

    /// The name [`FromStr`] reads (`custom` for [`View::Custom`]).
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::ThreeQuarter => "three-quarter",
            View::Left => "left",
            View::Right => "right",
            View::Back => "back",
            View::Top => "top",
            View::Custom { .. } => "custom",
        }
    }
}

impl fmt::Display for View {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for View {
    type Err = String;

    /// Reads `front`, `three-quarter` (also `3/4`, `threequarter`, `three_quarter`),
    /// `left` (also `side`), `right`, `back` or `top`, in any case.
    fn from_str(s: &str) -> Result<View, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "front" => Ok(View::Front),
            "three-quarter" | "threequarter" | "three_quarter" | "3/4" => Ok(View::ThreeQuarter),
            "left" | "side" => Ok(View::Left),
            "right" => Ok(View::Right),
            "back" => Ok(View::Back),
            "top" => Ok(View::Top),
            other => Err(format!("unknown view {other:?}: use front, three-quarter, left, right, back or top")),
        }
    }
}

/// How 3D points map to the image plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole camera with this vertical field of view, in degrees (clamped to 1–170).
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_degrees: f32,
    },
    /// Parallel projection along the view direction.
    Orthographic,
}

impl Default for Projection {
    /// A 30° perspective: close to a portrait lens, with little distortion.
    fn default() -> Self {
        Projection::Perspective { fov_y_degrees: 30.0 }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Lens {
    Perspective { tan_half_y: f32 },
    Orthographic { half_height: f32 },
}

/// A camera: an eye point, orthonormal axes and a lens. Build one with [`frame`],
/// [`Camera::perspective`] or [`Camera::orthographic`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    back: Vec3,
    lens: Lens,
    aspect: f32,
}

/// A point as the camera sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    /// Normalised device x: −1 at the image's left edge, +1 at its right.
    pub x: f32,
    /// Normalised device y: −1 at the image's bottom edge, +1 at its top.
    pub y: f32,
    /// Distance in front of the eye along the view axis (model units).
    pub depth: f32,
}

impl Camera {
    /// A perspective camera at `eye` looking along `view` (toward −`toward_camera`) with
    /// a vertical field of view in degrees and an aspect ratio (width / height).
    pub fn perspective(eye: Vec3, view: View, fov_y_degrees: f32, aspect: f32) -> Camera {
        let (right, up, back) = view.basis();
        Camera {
            eye,
            right,
            up,
            back,
            lens: Lens::Perspective { tan_half_y: tan_half_fov(fov_y_degrees) },
            aspect: sane_aspect(aspect),
        }
    }

    /// An orthographic camera whose image is centred on `center`, looking along `view`,
    /// showing `half_height` model units above and below the centre.
    pub fn orthographic(center: Vec3, view: View, half_height: f32, aspect: f32) -> Camera {
        let (right, up, back) = view.basis();
        let half_height = if half_height > 0.0 && half_height.is_finite() { half_height } else { 1.0 };
        Camera { eye: center, right, up, back, lens: Lens::Orthographic { half_height }, aspect: sane_aspect(aspect) }
    }

    /// The eye (perspective) or the image centre (orthographic).
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The camera's (right, up, back) axes; `back` points toward the viewer.
    pub fn axes(&self) -> (Vec3, Vec3, Vec3) {
        (self.right, self.up, self.back)
    }

    /// Width / height of the image this camera was made for.
    pub fn aspect(&self) -> f32 {
        self.aspect
    }

    /// Where `p` lands, or `None` when it is not finite or (perspective) not in front of
    /// the eye. Points outside the image are returned too (|x| or |y| > 1).
    pub fn project(&self, p: Vec3) -> Option<Projected> {
        let d = p - self.eye;
        let (x, y, depth) = (d.dot(self.right), d.dot(self.up), -d.dot(self.back));
        let (x, y) = match self.lens {
            Lens::Perspective { tan_half_y } => {
                // NaN fails this too.
                if depth.is_nan() || depth <= 0.0 {
                    return None;
                }
                (x / (depth * tan_half_y * self.aspect), y / (depth * tan_half_y))
            }
            Lens::Orthographic { half_height } => (x / (half_height * self.aspect), y / half_height),
        };
        let out = Projected { x, y, depth };
        (x.is_finite() && y.is_finite() && depth.is_finite()).then_some(out)
    }

    /// Pixel coordinates of `p` in a `width` × `height` image: (0, 0) is the top-left
    /// corner of the top-left pixel, whose centre is (0.5, 0.5).
    pub fn to_pixel(&self, p: Vec3, width: u32, height: u32) -> Option<[f32; 2]> {
        self.project(p).map(|q| [(q.x + 1.0) * 0.5 * width as f32, (1.0 - q.y) * 0.5 * height as f32])
    }
}

/// tan(fov / 2) for a field of view in degrees, clamped to 1–170° (30° when not finite).
fn tan_half_fov(fov_y_degrees: f32) -> f32 {
    let fov = if fov_y_degrees.is_finite() { fov_y_degrees.clamp(1.0, 170.0) } else { 30.0 };
    (f64::from(fov) * 0.5).to_radians().tan() as f32
}

fn sane_aspect(aspect: f32) -> f32 {
    if aspect > 0.0 && aspect.is_finite() {
        aspect
    } else {
        1.0
    }
}

/// A camera for `view` that shows the box `bounds_min`–`bounds_max` whole, with
/// [`DEFAULT_MARGIN`] on every side. See [`frame_points`].
pub fn frame(bounds_min: Vec3, bounds_max: Vec3, view: View, projection: Projection, aspect: f32) -> Camera {
    let (a, b) = (bounds_min, bounds_max);
    let corners = (0..8).map(|i| Vec3::new([a.x, b.x][i & 1], [a.y, b.y][(i >> 1) & 1], [a.z, b.z][(i >> 2) & 1]));
    frame_points(corners, view, projection, aspect, DEFAULT_MARGIN)
}

/// A camera for `view` under which every finite point of `points` projects inside the
/// image with `margin` (a fraction of the width and height, clamped to 0–0.45) left on
/// each side.
///
/// Orthographic: the image is centred on the points' extent across the view and just
/// large enough. Perspective: the eye sits on the axis through the centre of that
/// extent, at the smallest distance that keeps every point inside (for a point at
/// lateral offset x and height z toward the camera, the eye must be at least
/// z + |x| / (fill · tan(fov/2)) away, fill = 1 − 2·margin); framing the points rather
/// than a bounding sphere keeps the subject large. No finite point gives a unit view of
/// the origin; points that all coincide get a small view around them.
pub fn frame_points(
    points: impl IntoIterator<Item = Vec3>,
    view: View,
    projection: Projection,
    aspect: f32,
    margin: f32,
) -> Camera {
    let aspect = sane_aspect(aspect);
    let (right, up, back) = view.basis();
    let local: Vec<Vec3> =
        points.into_iter().filter(|p| p.is_finite()).map(|p| Vec3::new(p.dot(right), p.dot(up), p.dot(back))).collect();
    let (lo, hi) = match local.iter().copied().reduce(Vec3::min).zip(local.iter().copied().reduce(Vec3::max)) {
        Some(bounds) => bounds,
        None => (Vec3::splat(-1.0), Vec3::splat(1.0)),
    };
    let center = (lo + hi) * 0.5;
    let half = (hi - lo) * 0.5;
    // Coincident points have no size to fit: give them a small window instead of a
    // zero-sized (infinitely zoomed) one.
    let scale = half.max_element().max(center.abs().max_element() * 1e-3).max(1e-6);
    let fill = 1.0 - 2.0 * margin.clamp(0.0, 0.45);
    let lateral = right * center.x + up * center.y;
    match projection {
        Projection::Orthographic => {
            let needed = half.y.max(half.x / aspect) / fill;
            let half_height = if needed > 0.0 { needed } else { scale / fill };
            Camera::orthographic(lateral + back * hi.z, view, half_height, aspect)
        }
        Projection::Perspective { fov_y_degrees } => {
            let tan_half_y = tan_half_fov(fov_y_degrees);
            let (kx, ky) = (fill * tan_half_y * aspect, fill * tan_half_y);
            // Keep the nearest point a little in front of the eye even when it fits at
            // distance 0 (a point on the axis).
            let mut distance = hi.z + scale * 1e-3;
            for p in &local {
                distance = distance.max(p.z + ((p.x - center.x).abs() / kx).max((p.y - center.y).abs() / ky));
            }
            Camera::perspective(lateral + back * distance, view, fov_y_degrees, aspect)
        }
    }
}

/// The smallest box holding every finite position of the scenes, or `None` when there
/// is none.
pub fn bounds(scenes: &[Scene<'_>]) -> Option<(Vec3, Vec3)> {
    let mut points = scenes.iter().flat_map(|s| s.positions.iter().copied()).filter(|p| p.is_finite());
    let first = points.next()?;
    Some(points.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
}

/// One triangle mesh to draw.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// Vertex positions.
    pub positions: &'a [Vec3],
    /// Vertex normals (any length; normalised when shading), or `None` for flat
    /// shading with face normals. Ignored unless there is one per position.
    pub normals: Option<&'a [Vec3]>,
    /// Triangles as vertex indices.
    pub triangles: &'a [[u32; 3]],
    /// Vertex colours in [0, 1]; vertices past the end use [`DEFAULT_COLOR`].
    pub colors: &'a [[f32; 3]],
}

/// The light, fixed to the camera so that every view is lit alike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Toward the light, in camera space: +x right, +y up, +z toward the viewer.
    pub direction: Vec3,
    /// Intensity that every surface gets.
    pub ambient: f32,
    /// Intensity added by a surface facing the light, scaled by the cosine.
    pub diffuse: f32,
}

impl Default for Light {
    /// A headlight a little above and to the left of the eye: faces are lit frontally,
    /// with enough slant to model the nose and brows.
    fn default() -> Self {
        Light { direction: Vec3::new(-0.3, 0.4, 1.0), ambient: 0.3, diffuse: 0.7 }
    }
}

/// How [`render`] draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// RGBA of pixels that no triangle covers.
    pub background: [u8; 4],
    /// Samples per pixel along each axis (clamped to 1–8): 3 takes 9 samples a pixel.
    pub supersample: u32,
    /// The light.
    pub light: Light,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { background: [255, 255, 255, 255], supersample: 3, light: Light::default() }
    }
}

/// A vertex snapped to the sample grid.
#[derive(Debug, Clone, Copy)]
struct ScreenVertex {
    /// Fixed-point sample coordinates (y down).
    x: i64,
    y: i64,
    /// Depth key, affine in screen space and smaller when nearer: the view depth for
    /// orthographic cameras, −1/depth for perspective ones.
    z: f32,
    /// 1/depth (perspective) or 1 (orthographic): the weight that makes attribute
    /// interpolation perspective-correct.
    q: f32,
}

/// A triangle ready to rasterise and shade, with vertices in one screen orientation
/// and its vertex attributes copied in (shading then reads one place in memory).
#[derive(Debug, Clone)]
struct Triangle {
    v: [ScreenVertex; 3],
    inv_area: f32,
    /// Inclusive sample bounds.
    x0: i64,
    x1: i64,
    y0: i64,
    y1: i64,
    colors: [Vec3; 3],
    /// Vertex normals, or `None` for flat shading.
    normals: Option<[Vec3; 3]>,
    /// Unit face normal, turned toward the camera.
    face_normal: Vec3,
    /// Unit direction toward the camera at the triangle, for two-sided shading.
    to_camera: Vec3,
}

/// The edge function of a → b at p: twice the signed area of (a, b, p), positive inside
/// a triangle of positive area. Exact in i64.
fn edge(a: ScreenVertex, b: ScreenVertex, px: i64, py: i64) -> i64 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// The top-left rule's tie-break for samples exactly on an edge: of an edge and its
/// reverse (the same edge seen from the neighbouring triangle), exactly one owns them.
fn owns_ties(dx: i64, dy: i64) -> bool {
    dy < 0 || (dy == 0 && dx > 0)
}

fn ceil_div(a: i64, b: i64) -> i64 {
    -(-a).div_euclid(b)
}

/// Draws `scenes` through `camera` into a `width` × `height` image.
pub fn render(scenes: &[Scene<'_>], camera: &Camera, width: u32, height: u32, options: &RenderOptions) -> RgbaImage {
    let ss = options.supersample.clamp(1, 8);
    let (iw, ih) = (i64::from(width) * i64::from(ss), i64::from(height) * i64::from(ss));
    let mut out = vec![0u8; width as usize * height as usize * 4];
    if width == 0 || height == 0 {
        return RgbaImage::from_raw(width, height, out).unwrap_or_default();
    }

    let perspective = matches!(camera.lens, Lens::Perspective { .. });
    let snap = |p: Vec3| -> Option<ScreenVertex> {
        let q = camera.project(p)?;
        let sx = (q.x + 1.0) * 0.5 * iw as f32;
        let sy = (1.0 - q.y) * 0.5 * ih as f32;
        if !(sx.abs() <= GUARD_BAND && sy.abs() <= GUARD_BAND) {
            return None;
        }
        let (z, w) = if perspective { (-1.0 / q.depth, 1.0 / q.depth) } else { (q.depth, 1.0) };
        Some(ScreenVertex {
            x: (sx * SUBPIXEL as f32).round() as i64,
            y: (sy * SUBPIXEL as f32).round() as i64,
            z,
            q: w,
        })
    };
    let screen: Vec<Vec<Option<ScreenVertex>>> =
        scenes.iter().map(|s| s.positions.par_iter().map(|&p| snap(p)).collect()).collect();

    let setup = |scene: usize, t: [u32; 3]| -> Option<Triangle> {
        let s = &scenes[scene];
        let [a, b, c] = t.map(|i| screen[scene].get(i as usize).copied().flatten());
        let mut sv = [a?, b?, c?];
        let mut index = t.map(|i| i as usize);
        let mut area = edge(sv[0], sv[1], sv[2].x, sv[2].y);
        if area == 0 {
            return None;
        }
        if area < 0 {
            // One orientation for all triangles, so "inside" is always E ≥ 0.
            sv.swap(1, 2);
            index.swap(1, 2);
            area = -area;
        }
        let (min_x, max_x) = (sv.iter().map(|p| p.x).min()?, sv.iter().map(|p| p.x).max()?);
        let (min_y, max_y) = (sv.iter().map(|p| p.y).min()?, sv.iter().map(|p| p.y).max()?);
        let x0 = ceil_div(min_x - HALF, SUBPIXEL).max(0);
        let x1 = (max_x - HALF).div_euclid(SUBPIXEL).min(iw - 1);
        let y0 = ceil_div(min_y - HALF, SUBPIXEL).max(0);
        let y1 = (max_y - HALF).div_euclid(SUBPIXEL).min(ih - 1);
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let p = index.map(|i| s.positions[i]);
        let to_camera = if perspective {
            (camera.eye - (p[0] + p[1] + p[2]) / 3.0).try_normalize().unwrap_or(camera.back)
        } else {
            camera.back
        };
        let n = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize().unwrap_or(to_camera);
        let face_normal = if n.dot(to_camera) < 0.0 { -n } else { n };
        let normals = s.normals.filter(|n| n.len() == s.positions.len()).map(|n| index.map(|i| n[i]));
        let colors = index.map(|i| Vec3::from(s.colors.get(i).copied().unwrap_or(DEFAULT_COLOR)));
        Some(Triangle { v: sv, inv_area: 1.0 / area as f32, x0, x1, y0, y1, colors, normals, face_normal, to_camera })
    };
    let triangles: Vec<Triangle> = scenes
        .iter()
        .enumerate()
        .flat_map(|(i, s)| {
            let tris: Vec<Option<Triangle>> = s.triangles.par_iter().map(|&t| setup(i, t)).collect();
            tris.into_iter().flatten()
        })
        .collect();

    // Bin triangles by band in their global order: each band then sees them in the same
    // order whatever thread runs it.
    let band_samples = i64::from(BAND_ROWS) * i64::from(ss);
    let n_bands = height.div_ceil(BAND_ROWS) as usize;
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); n_bands];
    for (t, tri) in triangles.iter().enumerate() {
        for bin in &mut bins[(tri.y0 / band_samples) as usize..=(tri.y1 / band_samples) as usize] {
            bin.push(t as u32);
        }
    }

    let (right, up, back) = camera.axes();
    let l = options.light.direction;
    let light = (right * l.x + up * l.y + back * l.z).try_normalize().unwrap_or(back);
    let shading = Shading { light, ambient: options.light.ambient, diffuse: options.light.diffuse };
    let background = Vec4::from(options.background.map(|c| f32::from(c) / 255.0));
    let row_bytes = width as usize * 4;
    out.par_chunks_mut(BAND_ROWS as usize * row_bytes).enumerate().for_each_init(
        Samples::default,
        |samples, (band, pixels)| {
            let rows = pixels.len() / row_bytes;
            samples.raster(&triangles, &bins[band], iw as usize, rows * ss as usize, band as i64 * band_samples);
            let ss = ss as usize;
            let norm = 1.0 / (ss * ss) as f32;
            let mut groups: Vec<(u32, f32, f32, u32)> = Vec::with_capacity(ss * ss);
            for row in 0..rows {
                for col in 0..width as usize {
                    // Shade each triangle once per pixel, at the mean barycentrics of the
                    // samples it won, weighted by their count (multisampling): the
                    // supersampled coverage with a fraction of the shading work.
                    groups.clear();
                    let mut uncovered = 0u32;
                    for sy in row * ss..(row + 1) * ss {
                        let base = sy * iw as usize + col * ss;
                        for s in base..base + ss {
                            let t = samples.triangle[s];
                            if t == NO_TRIANGLE {
                                uncovered += 1;
                            } else if let Some(g) = groups.iter_mut().find(|g| g.0 == t) {
                                g.1 += samples.l1[s];
                                g.2 += samples.l2[s];
                                g.3 += 1;
                            } else {
                                groups.push((t, samples.l1[s], samples.l2[s], 1));
                            }
                        }
                    }
                    let mut sum = background * uncovered as f32;
                    for &(t, l1, l2, n) in &groups {
                        let k = n as f32;
                        sum += shading.shade(&triangles[t as usize], l1 / k, l2 / k).extend(1.0) * k;
                    }
                    let px = &mut pixels[row * row_bytes + col * 4..][..4];
                    for (byte, c) in px.iter_mut().zip((sum * norm).to_array()) {
                        *byte = (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                    }
                }
            }
        },
    );
    RgbaImage::from_raw(width, height, out).unwrap_or_default()
}

/// A band's samples: the nearest triangle and its barycentrics. Reused across bands
/// by a thread (each band overwrites all of it first).
#[derive(Default)]
struct Samples {
    depth: Vec<f32>,
    triangle: Vec<u32>,
    l1: Vec<f32>,
    l2: Vec<f32>,
}

impl Samples {
    /// Rasterises the triangles `bin` into the `width` × `rows` samples starting at
    /// sample row `y_start`.
    fn raster(&mut self, triangles: &[Triangle], bin: &[u32], width: usize, rows: usize, y_start: i64) {
        let n = width * rows;
        for (buffer, value) in [(&mut self.depth, f32::INFINITY), (&mut self.l1, 0.0), (&mut self.l2, 0.0)] {
            buffer.clear();
            buffer.resize(n, value);
        }
        self.triangle.clear();
        self.triangle.resize(n, NO_TRIANGLE);
        let y_end = y_start + rows as i64 - 1;
        for &t in bin {
            let tri = &triangles[t as usize];
            let (ya, yb) = (tri.y0.max(y_start), tri.y1.min(y_end));
            // Edge k is opposite vertex k, so its function is vertex k's barycentric
            // times the area.
            let edges = [1usize, 2, 0].map(|k| (tri.v[k], tri.v[(k + 1) % 3]));
            let bias = edges.map(|(a, b)| if owns_ties(b.x - a.x, b.y - a.y) { 0 } else { -1 });
            let step = edges.map(|(a, b)| -(b.y - a.y) * SUBPIXEL);
            let sx0 = tri.x0 * SUBPIXEL + HALF;
            let last = tri.x1 - tri.x0;
            for y in ya..=yb {
                let sy = y * SUBPIXEL + HALF;
                let e = [0, 1, 2].map(|k| edge(edges[k].0, edges[k].1, sx0, sy) + bias[k]);
                // The samples of this row where every edge function is ≥ 0, solved
                // exactly in integers (the same set a test of each sample would give).
                let (mut lo, mut hi) = (0i64, last);
                for k in 0..3 {
                    match step[k].signum() {
                        0 if e[k] < 0 => hi = -1,
                        1 => lo = lo.max(ceil_div(-e[k], step[k])),
                        -1 => hi = hi.min(e[k].div_euclid(-step[k])),
                        _ => {}
                    }
                }
                let row = (y - y_start) as usize * width + tri.x0 as usize;
                for i in lo..=hi {
                    let l1 = (e[1] - bias[1] + i * step[1]) as f32 * tri.inv_area;
                    let l2 = (e[2] - bias[2] + i * step[2]) as f32 * tri.inv_area;
                    let z = (1.0 - l1 - l2) * tri.v[0].z + l1 * tri.v[1].z + l2 * tri.v[2].z;
                    let s = row + i as usize;
                    if z < self.depth[s] {
                        self.depth[s] = z;
                        self.triangle[s] = t;
                        self.l1[s] = l1;
                        self.l2[s] = l2;
                    }
                }
            }
        }
    }
}

/// The light in world space.
struct Shading {
    /// Toward the light, unit.
    light: Vec3,
    ambient: f32,
    diffuse: f32,
}

impl Shading {
    /// The colour of a triangle at screen barycentrics (1 − l1 − l2, l1, l2).
    fn shade(&self, tri: &Triangle, l1: f32, l2: f32) -> Vec3 {
        let l = [1.0 - l1 - l2, l1, l2];
        // Perspective-correct weights: screen-space barycentrics scaled by 1/depth.
        let mut b = [0, 1, 2].map(|k| l[k] * tri.v[k].q);
        let sum = b[0] + b[1] + b[2];
        if sum != 0.0 && sum.is_finite() {
            b = b.map(|x| x / sum);
        }
        let albedo = tri.colors[0] * b[0] + tri.colors[1] * b[1] + tri.colors[2] * b[2];
        let normal = match &tri.normals {
            Some(n) => {
                let n = n[0] * b[0] + n[1] * b[1] + n[2] * b[2];
                // Two-sided: a surface seen from behind is lit like its front. Turning
                // the interpolated normal (not each vertex's) keeps silhouettes smooth.
                let n = if n.dot(tri.to_camera) < 0.0 { -n } else { n };
                n.try_normalize().unwrap_or(tri.face_normal)
            }
            None => tri.face_normal,
        };
        albedo * (self.ambient + self.diffuse * normal.dot(self.light).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A light along the view axis gives a facing surface intensity ambient + diffuse.
    fn head_on(ambient: f32, diffuse: f32) -> RenderOptions {
        RenderOptions {
            background: [10, 20, 30, 255],
            supersample: 3,
            light: Light { direction: Vec3::Z, ambient, diffuse },
        }
    }

    #[test]
    fn a_triangle_lands_on_known_pixels() {
        // Orthographic front camera on the origin showing [-1, 1]² in an 8 × 8 image:
        // pixel x = (x + 1) · 4, pixel y = (1 − y) · 4.
        let camera = Camera::orthographic(Vec3::ZERO, View::Front, 1.0, 1.0);
        // (-1, -1), (0.5, -1), (-1, 0.5) land on pixels (0, 8), (6, 8), (0, 2): the
        // triangle is x ≥ 0, y ≤ 8 and y ≥ x + 2 (the hypotenuse).
        let positions = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(0.5, -1.0, 0.0), Vec3::new(-1.0, 0.5, 0.0)];
        let colors = [[1.0, 0.5, 0.25]; 3];
        // The face normal is +Z; the light is tilted up so that n · l = 0.8: intensity
        // 0.2 + 0.8 · 0.8 = 0.84, colour (0.84, 0.42, 0.21) · 255 = (214.2, 107.1, 53.55)
        // → (214, 107, 54).
        let mut options = head_on(0.2, 0.8);
        options.light.direction = Vec3::new(0.0, 0.6, 0.8);
        let scene = Scene { positions: &positions, normals: None, triangles: &[[0, 1, 2]], colors: &colors };
        let image = render(&[scene], &camera, 8, 8, &options);
        assert_eq!(image.dimensions(), (8, 8));
        // Pixel (i, j) spans [i, i+1] × [j, j+1]; it is wholly inside when its corner
        // (i + 1, j) is, j ≥ i + 3.
        for (i, j) in [(0, 7), (1, 6), (3, 7), (0, 3), (2, 5)] {
            assert_eq!(image.get_pixel(i, j).0, [214, 107, 54, 255], "pixel ({i}, {j}) is inside");
        }
        // Wholly outside when its corner (i, j + 1) is: j + 1 < i + 2, or above y = 2,
        // or right of x = 6.
        for (i, j) in [(0, 0), (0, 1), (7, 7), (6, 6), (4, 3), (7, 0)] {
            assert_eq!(image.get_pixel(i, j).0, [10, 20, 30, 255], "pixel ({i}, {j}) is outside");
        }
        // The hypotenuse is the diagonal of pixel (3, 5). Its 3 × 3 samples sit at
        // (3 + (a + ½)/3, 5 + (b + ½)/3): strictly inside when b > a (3 samples), exactly
        // on the edge when a = b (3 samples). That edge runs down-right in the image
        // ((0, 6) → (18, 24) in samples), which the top-left rule does not own, so 3 of
        // 9 samples are the triangle's: (214.2 · 3 + 10 · 6) / 9 = 78.07 → 78, and so on.
        let mix = |c: f32, bg: f32| ((c * 3.0 + bg * 6.0) / 9.0).round() as u8;
        assert_eq!(image.get_pixel(3, 5).0, [mix(214.2, 10.0), mix(107.1, 20.0), mix(53.55, 30.0), 255]);
        assert_eq!(image.get_pixel(3, 5).0, [78, 49, 38, 255]);
    }

    fn two_triangles(camera: &Camera, first: (f32, [f32; 3]), second: (f32, [f32; 3])) -> RgbaImage {
        let big = |z: f32| [Vec3::new(-3.0, -3.0, z), Vec3::new(3.0, -3.0, z), Vec3::new(0.0, 3.0, z)];
        let (a, b) = (big(first.0), big(second.0));
        let (ca, cb) = ([first.1; 3], [second.1; 3]);
        let scenes = [
            Scene { positions: &a, normals: None, triangles: &[[0, 1, 2]], colors: &ca },
            Scene { positions: &b, normals: None, triangles: &[[0, 1, 2]], colors: &cb },
        ];
        render(&scenes, camera, 4, 4, &head_on(0.0, 1.0))
    }

    #[test]
    fn the_z_buffer_keeps_the_nearer_triangle() {
        let (red, green) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        // The front camera looks down −Z, so z = 0.5 is nearer than z = −0.5: green,
        // whichever is drawn first, orthographic or perspective (from 5 units away).
        let cameras = [
            Camera::orthographic(Vec3::ZERO, View::Front, 1.0, 1.0),
            Camera::perspective(Vec3::new(0.0, 0.0, 5.0), View::Front, 60.0, 1.0),
        ];
        for camera in &cameras {
            for image in
                [two_triangles(camera, (-0.5, red), (0.5, green)), two_triangles(camera, (0.5, green), (-0.5, red))]
            {
                assert_eq!(image.get_pixel(1, 2).0, [0, 255, 0, 255], "{camera:?}");
            }
        }
    }

    #[test]
    fn framing_keeps_every_vertex_inside_the_margin() {
        // An irregular cloud, off the origin, longer in x than in y or z.
        let points: Vec<Vec3> = (0..200)
            .map(|i| {
                let t = i as f32 * 0.37;
                Vec3::new(3.0 + 2.0 * t.sin(), -1.0 + 0.7 * (1.3 * t).cos(), 10.0 + 0.4 * (0.7 * t).sin())
            })
            .collect();
        let (lo, hi) = points.iter().fold((points[0], points[0]), |(a, b), &p| (a.min(p), b.max(p)));
        let views = [
            View::Front,
            View::ThreeQuarter,
            View::Left,
            View::Top,
            View::Custom { toward_camera: Vec3::new(1.0, 2.0, -0.5), up: Vec3::Y },
        ];
        for projection in [
            Projection::Orthographic,
            Projection::Perspective { fov_y_degrees: 30.0 },
            Projection::Perspective { fov_y_degrees: 90.0 },
        ] {
            for view in views {
                for (w, h) in [(200u32, 200u32), (300, 120), (100, 250)] {
                    let aspect = w as f32 / h as f32;
                    let cameras = [
                        frame(lo, hi, view, projection, aspect),
                        frame_points(points.iter().copied(), view, projection, aspect, DEFAULT_MARGIN),
                    ];
                    for camera in cameras {
                        let (mx, my) = (DEFAULT_MARGIN * w as f32, DEFAULT_MARGIN * h as f32);
                        let (mut min, mut max) = ([f32::MAX; 2], [f32::MIN; 2]);
                        for &p in &points {
                            let [x, y] = camera.to_pixel(p, w, h).expect("in front of the camera");
                            let tolerance = 1e-3;
                            assert!(
                                x >= mx - tolerance && x <= w as f32 - mx + tolerance,
                                "{view} {projection:?} {w}×{h}: x = {x}"
                            );
                            assert!(
                                y >= my - tolerance && y <= h as f32 - my + tolerance,
                                "{view} {projection:?} {w}×{h}: y = {y}"
                            );
                            min = [min[0].min(x), min[1].min(y)];
                            max = [max[0].max(x), max[1].max(y)];
                        }
                        // And it is a fit, not just containment: the cloud reaches the
                        // margin along at least one axis (frame_points: within 1%).
                        let reach =
                            ((max[0] - min[0]) / (w as f32 - 2.0 * mx)).max((max[1] - min[1]) / (h as f32 - 2.0 * my));
                        assert!(
                            reach > 0.3,
                            "{view} {projection:?} {w}×{h}: the cloud fills only {reach} of the frame"
                        );
                    }
                    let tight = frame_points(points.iter().copied(), view, projection, aspect, DEFAULT_MARGIN);
                    let spans = points
                        .iter()
                        .map(|&p| tight.to_pixel(p, w, h).unwrap())
                        .fold([f32::MAX, f32::MIN, f32::MAX, f32::MIN], |a, [x, y]| {
                            [a[0].min(x), a[1].max(x), a[2].min(y), a[3].max(y)]
                        });
                    let (mx, my) = (DEFAULT_MARGIN * w as f32, DEFAULT_MARGIN * h as f32);
                    let touches = [spans[0] - mx, w as f32 - mx - spans[1], spans[2] - my, h as f32 - my - spans[3]]
                        .iter()
                        .any(|&gap| gap.abs() < 0.01 * w.max(h) as f32);
                    assert!(touches, "{view} {projection:?} {w}×{h}: no side touches the margin: {spans:?}");
                }
            }
        }
    }

    #[test]
    fn bad_geometry_is_skipped_without_panicking() {
        let camera = Camera::orthographic(Vec3::ZERO, View::Front, 1.0, 1.0);
        let positions = [
            Vec3::new(-0.5, -0.5, 0.0),
            Vec3::new(0.5, -0.5, 0.0),
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::NAN,
            Vec3::new(1e30, 0.0, 0.0),
        ];
        // Degenerate, NaN, far beyond the guard band, out of range: all skipped.
        let triangles = [[0, 0, 1], [0, 1, 3], [0, 1, 4], [0, 1, 99], [0, 1, 2]];
        let normals = [Vec3::ZERO; 5];
        let scene = Scene { positions: &positions, normals: Some(&normals), triangles: &triangles, colors: &[] };
        let image = render(&[scene], &camera, 16, 16, &RenderOptions::default());
        // The one good triangle is drawn in the default grey, with the zero normals
        // replaced by the face normal.
        let centre = image.get_pixel(8, 9).0;
        assert!(centre[0] > 100 && centre[0] == centre[1] && centre[1] == centre[2], "{centre:?}");
        assert_eq!(image.get_pixel(0, 0).0, [255, 255, 255, 255]);
        assert_eq!(render(&[scene], &camera, 0, 5, &RenderOptions::default()).dimensions(), (0, 5));
        // Behind a perspective eye: skipped too.
        let behind = Camera::perspective(Vec3::new(0.0, 0.0, -1.0), View::Front, 60.0, 1.0);
        assert!(render(&[scene], &behind, 8, 8, &RenderOptions::default()).pixels().all(|p| p.0 == [255; 4]));
        // Framing nothing, or one point, still gives a usable camera.
        for camera in [
            frame_points(std::iter::empty(), View::Front, Projection::default(), 1.0, 0.05),
            frame_points([Vec3::ONE], View::Top, Projection::default(), 1.0, 0.05),
            frame_points([Vec3::ONE], View::Front, Projection::Orthographic, 1.0, 0.05),
        ] {
            let p = camera.to_pixel(Vec3::ONE, 10, 10).expect("in front");
            assert!(p.iter().all(|c| c.is_finite()), "{p:?}");
        }
    }

    #[test]
    fn shared_edges_have_no_cracks() {
        // A fan of thin triangles around a centre, each edge shared: every sample near
        // the centre is covered exactly once, so no background shows through.
        let n = 37;
        let mut positions = vec![Vec3::new(0.013, -0.007, 0.0)];
        positions.extend((0..n).map(|i| {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            Vec3::new(a.cos(), a.sin(), 0.0) * 2.0
        }));
        let triangles: Vec<[u32; 3]> = (0..n).map(|i| [0, 1 + i as u32, 1 + ((i + 1) % n) as u32]).collect();
        let camera = Camera::orthographic(Vec3::ZERO, View::Front, 1.0, 1.0);
        let options = RenderOptions {
            background: [255, 0, 0, 255],
            supersample: 2,
            light: Light { direction: Vec3::Z, ambient: 1.0, diffuse: 0.0 },
        };
        let image = render(
            &[Scene { positions: &positions, normals: None, triangles: &triangles, colors: &[[0.0, 0.0, 1.0]; 38] }],
            &camera,
            64,
            64,
            &options,
        );
        assert!(image.pixels().all(|p| p.0 == [0, 0, 255, 255]), "background shows through a shared edge");
    }

    #[test]
    fn views_parse_and_have_orthonormal_bases() {
        for name in ["front", "three-quarter", "3/4", "LEFT", "side", "right", "back", "top"] {
            let view: View = name.parse().unwrap();
            let (r, u, b) = view.basis();
            for (x, y) in [(r, u), (u, b), (b, r)] {
                assert!(x.dot(y).abs() < 1e-6);
            }
            assert!((r.cross(u) - b).length() < 1e-6, "{name}: right-handed");
        }
        assert_eq!("three-quarter".parse::<View>().unwrap().to_string(), "three-quarter");
        assert!("sideways".parse::<View>().is_err());
        assert_eq!(View::Front.basis(), (Vec3::X, Vec3::Y, Vec3::Z));
        let half_turn = glam::Mat4::from_scale(Vec3::new(-1.0, 1.0, -1.0));
        assert_eq!(View::Front.turned(half_turn).basis(), View::Back.basis());
        assert_eq!(View::Left.turned(half_turn).basis(), View::Right.basis());
        assert_eq!(View::Top.turned(glam::Mat4::IDENTITY), View::Top);
    }
}
