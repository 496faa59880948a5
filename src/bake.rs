//! Bake: per-vertex region weights rasterised into a UV-space mask texture (docs/method.md §7).
//!
//! [`bake`] takes primitives as slices (UVs, triangles, one value per vertex) and returns
//! a [`Baked`] image of `f32` values in [0, 1]; [`encode_png_grey`] and
//! [`encode_png_rgba`] turn one or up to four of them into PNG bytes. Nothing here reads
//! or writes files, reads the clock or depends on thread scheduling: the same input gives
//! the same image and the same bytes at any rayon thread count. Choosing the UV set,
//! naming the file and embedding it in the asset belong to the caller.
//!
//! Conventions, shared with [`crate::select::MaskImage::sample`] so that a baked mask used
//! as a `texture` selector selects what it was baked from:
//!
//! * glTF UVs: u grows to the right, v grows *down*, (0, 0) is the image's top-left
//!   corner. Texel (x, y) covers the square [x, x+1] × [y, y+1] in texel space
//!   (u·W, v·H) and its centre is at UV ((x + 0.5)/W, (y + 0.5)/H). Rows are stored
//!   top row first.
//! * A texel whose centre lies in a triangle gets the barycentric interpolation of the
//!   three vertex values there. Coverage is conservative: a texel whose square overlaps
//!   a triangle (with positive area) but whose centre lies outside gets the value at the
//!   triangle's point nearest to the centre (clamped barycentrics). Such a value only
//!   counts where no triangle contains the centre, so conservative texels never disturb
//!   the exact ones. Zero-area triangles mark the texels their edges pass through, with
//!   half-open texel squares ([x, x+1) × [y, y+1)) so an edge on a texel boundary marks
//!   one texel, not two.
//! * Overlapping islands combine by maximum (order-independent, hence deterministic).
//! * UVs outside [0, 1]: [`UvWrap::Repeat`] (default, the sampler's and glTF's default
//!   wrapping) rasterises each triangle in unwrapped UV space and wraps every texel it
//!   writes, so a triangle across u = 1 lands on both edges; [`UvWrap::Clamp`] clamps each
//!   UV into [0, 1] first. Either way the count of such UVs is reported for a warning.
//! * Gutter: uncovered texels within [`BakeOptions::gutter`] texels of a covered one, in
//!   *Chebyshev* distance (max(|dx|, |dy|)), take the value of a nearest covered texel;
//!   texels farther away are 0. Chebyshev because box filters (mip levels) and bilinear
//!   taps read square footprints: a gutter of g texels fills the whole
//!   (2g+1)² square around every island texel. Among equally near covered texels the
//!   Euclidean-nearest wins, then the one first in scan order. With `Repeat` the gutter
//!   wraps around the image edges too, as repeat sampling reads across them.
//! * Values are clamped to [0, 1] and NaN becomes 0, per vertex before interpolation.
//!
//! Degenerate input does not panic: no primitives or no triangles give an all-zero image;
//! a triangle with a non-finite UV, or (in `Repeat` mode) one spanning more than
//! [`MAX_UV_SPAN`] periods, is skipped and counted; a zero or too large size
//! ([`MAX_SIDE`]), a triangle naming a missing vertex, or a value count that differs from
//! the UV count is an error.

use rayon::prelude::*;

use crate::error::{Error, ErrorKind, Result, Warning};

/// The largest width or height [`bake`] and the encoders accept. A 16384² bake already
/// needs about 14 bytes per texel while it runs (values, coverage, rasteriser state and
/// the gutter's nearest-texel map), some 3.5 GiB.
pub const MAX_SIDE: u32 = 16_384;

/// In [`UvWrap::Repeat`] mode, a triangle whose UVs span more than this many periods in u
/// or v is skipped (and counted in [`Baked::skipped_triangles`]). Such a triangle wraps
/// over the texture more than twice, which no mask layout does on purpose, and
/// rasterising it costs up to span² whole images — a UV of 10⁶ would stall the bake.
pub const MAX_UV_SPAN: f64 = 2.0;

/// Rows per parallel work item. Small enough to balance a 512-row image over many
/// threads, large enough that binning a triangle into bands stays cheap.
const BAND_ROWS: usize = 16;

/// How UVs outside [0, 1] map onto the texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UvWrap {
    /// Wrap around (glTF's default sampler wrapping, and the `texture` selector's): u = 1.25
    /// lands where u = 0.25 does. The gutter wraps around the image edges too.
    #[default]
    Repeat,
    /// Clamp each UV into [0, 1] before rasterising; the gutter stops at the image edges.
    /// The `texture` selector always samples with repeat, so reading such a mask back
    /// within half a texel of an edge mixes in the opposite edge's texels.
    Clamp,
}

/// Size and layout of a bake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BakeOptions {
    /// Width in texels, 1..=[`MAX_SIDE`]. Default 1024.
    pub width: u32,
    /// Height in texels, 1..=[`MAX_SIDE`]. Default 1024.
    pub height: u32,
    /// How far (Chebyshev distance, in texels) island values are dilated into uncovered
    /// texels, so mip-mapping does not bleed the background into island edges. Default 8.
    pub gutter: u32,
    /// How UVs outside [0, 1] are handled. Default [`UvWrap::Repeat`].
    pub wrap: UvWrap,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions { width: 1024, height: 1024, gutter: 8, wrap: UvWrap::Repeat }
    }
}

/// One triangle primitive's UV set, triangles and per-vertex values, as slices.
#[derive(Debug, Clone, Copy)]
pub struct UvPrimitive<'a> {
    /// One UV per vertex (glTF convention, v down).
    pub uvs: &'a [[f32; 2]],
    /// Vertex indices into `uvs` and `values`, three per triangle.
    pub triangles: &'a [[u32; 3]],
    /// One value per vertex; clamped to [0, 1], NaN read as 0.
    pub values: &'a [f32],
}

/// A baked mask: `width × height` values in [0, 1], row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct Baked {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width × height` values in [0, 1], row-major, top row first.
    pub values: Vec<f32>,
    /// Per texel: did a triangle cover it (centre inside, or square overlapping)? Gutter
    /// texels are not covered.
    pub covered: Vec<bool>,
    /// How many UVs (vertices, counted over every primitive's whole UV slice) lay outside
    /// [0, 1]² and were wrapped or clamped as [`Baked::wrap`] says.
    pub wrapped_uvs: usize,
    /// How many triangles were not rasterised: a non-finite UV, or in `Repeat` mode a UV
    /// span over [`MAX_UV_SPAN`] periods.
    pub skipped_triangles: usize,
    /// The wrapping the bake used.
    pub wrap: UvWrap,
}

impl Baked {
    /// Warnings worth showing the user about this bake (UVs outside [0, 1], skipped
    /// triangles), each at `place` (for example `"mask Smile/mouth"`).
    pub fn warnings(&self, place: &str) -> Vec<Warning> {
        let mut out = Vec::new();
        if self.wrapped_uvs > 0 {
            let how = match self.wrap {
                UvWrap::Repeat => "wrapped around (repeat)",
                UvWrap::Clamp => "clamped to the edge",
            };
            out.push(Warning::new(place, format!("{} UVs lie outside [0, 1] and were {how}", self.wrapped_uvs)));
        }
        if self.skipped_triangles > 0 {
            out.push(Warning::new(
                place,
                format!(
                    "{} triangles were not baked: a non-finite UV, or UVs spanning more than {MAX_UV_SPAN} texture repeats",
                    self.skipped_triangles
                ),
            ));
        }
        out
    }
}

/// Rasterises `primitives` into one mask texture (see the module docs for the rules).
///
/// Errors ([`ErrorKind::Usage`]) on a zero size or a side over [`MAX_SIDE`], and
/// ([`ErrorKind::InvalidAsset`]) when a primitive's value count differs from its UV count
/// or a triangle names a vertex past the end.
pub fn bake(primitives: &[UvPrimitive<'_>], options: &BakeOptions) -> Result<Baked> {
    check_size(options.width, options.height)?;
    let (w, h) = (options.width as usize, options.height as usize);
    let mut wrapped_uvs = 0;
    for (p, prim) in primitives.iter().enumerate() {
        if prim.values.len() != prim.uvs.len() {
            return Err(Error::new(
                ErrorKind::InvalidAsset,
                format!("bake: primitive {p} has {} values for {} UVs", prim.values.len(), prim.uvs.len()),
            ));
        }
        let n = prim.uvs.len();
        if let Some((t, tri)) = prim.triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&i| i as usize >= n))
        {
            return Err(Error::new(
                ErrorKind::InvalidAsset,
                format!("bake: primitive {p}, triangle {t} names vertices {tri:?} but the primitive has {n}"),
            ));
        }
        wrapped_uvs += prim
            .uvs
            .iter()
            .filter(|uv| uv.iter().all(|c| c.is_finite()) && uv.iter().any(|&c| !(0.0..=1.0).contains(&c)))
            .count();
    }

    let mut tris = Vec::new();
    let mut skipped_triangles = 0;
    for prim in primitives {
        let prepared: Vec<Option<Tri>> =
            prim.triangles.par_iter().map(|t| Tri::new(prim, t, w, h, options.wrap)).collect();
        skipped_triangles += prepared.iter().filter(|t| t.is_none()).count();
        tris.extend(prepared.into_iter().flatten());
    }

    let bins = bin_by_band(&tris, h);
    let mut values = vec![0.0f32; w * h];
    let mut tier = vec![Tier::None; w * h];
    values
        .par_chunks_mut(BAND_ROWS * w)
        .zip(tier.par_chunks_mut(BAND_ROWS * w))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, ((values, tier), bin))| {
            let mut target =
                Band { first_row: band * BAND_ROWS, width: w, height: h, wrap: options.wrap, values, tier };
            for &t in bin {
                target.raster(&tris[t as usize]);
            }
        });
    let covered: Vec<bool> = tier.par_iter().map(|&t| t != Tier::None).collect();
    drop(tier);
    let values = dilate(values, &covered, w, h, options.gutter, options.wrap);
    Ok(Baked {
        width: options.width,
        height: options.height,
        values,
        covered,
        wrapped_uvs,
        skipped_triangles,
        wrap: options.wrap,
    })
}

/// Encodes a bake as a greyscale PNG of `bits` = 8 (round(v·255)) or 16 (round(v·65535))
/// bits per texel. The bytes depend only on the values (no timestamps or other chunks).
///
/// Errors ([`ErrorKind::Usage`]) on other bit depths and on a `Baked` whose size is zero,
/// over [`MAX_SIDE`] or does not match its value count.
pub fn encode_png_grey(baked: &Baked, bits: u8) -> Result<Vec<u8>> {
    let depth = Depth::from_bits(bits)?;
    check_baked(baked)?;
    let mut samples = Vec::with_capacity(baked.values.len());
    samples.extend(baked.values.iter().map(|&v| depth.quantise(v)));
    write_png(baked.width, baked.height, depth, 1, &samples)
}

/// Encodes one to four bakes of the same size as an RGBA PNG of `bits` = 8 or 16 bits per
/// channel, one region per channel in the order given (R, G, B, A).
///
/// Unused colour channels are 0. With fewer than four regions the alpha channel is fully
/// opaque rather than 0, because image viewers, editors and some engines' importers hide
/// or discard the colour of transparent texels; with four regions alpha holds the fourth,
/// and the caller should tell the user that the texture is not meant to be blended.
///
/// Errors ([`ErrorKind::Usage`]) on no or more than four channels, different sizes, and as
/// [`encode_png_grey`] does.
pub fn encode_png_rgba(channels: &[&Baked], bits: u8) -> Result<Vec<u8>> {
    let depth = Depth::from_bits(bits)?;
    let Some(first) = channels.first() else {
        return Err(Error::new(ErrorKind::Usage, "an RGBA mask needs at least one region"));
    };
    if channels.len() > 4 {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("an RGBA mask holds at most 4 regions, not {}", channels.len()),
        ));
    }
    for c in channels {
        check_baked(c)?;
        if (c.width, c.height) != (first.width, first.height) {
            return Err(Error::new(
                ErrorKind::Usage,
                format!(
                    "the regions of one RGBA mask must share a size: {}×{} and {}×{}",
                    first.width, first.height, c.width, c.height
                ),
            ));
        }
    }
    let opaque = depth.max();
    let mut samples = Vec::with_capacity(first.values.len() * 4);
    for i in 0..first.values.len() {
        for c in 0..4 {
            samples.push(match channels.get(c) {
                Some(b) => depth.quantise(b.values[i]),
                None if c == 3 => opaque,
                None => 0,
            });
        }
    }
    write_png(first.width, first.height, depth, 4, &samples)
}

fn check_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("a mask texture needs at least 1×1 texels, not {width}×{height}"),
        ));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("a mask texture is at most {MAX_SIDE}×{MAX_SIDE} texels, not {width}×{height}"),
        )
        .hint("bake a smaller texture; masks are smooth and rarely need more than 2048"));
    }
    Ok(())
}

fn check_baked(b: &Baked) -> Result<()> {
    check_size(b.width, b.height)?;
    if b.values.len() != b.width as usize * b.height as usize {
        return Err(Error::new(
            ErrorKind::Usage,
            format!(
                "a {}×{} mask needs {} values, not {}",
                b.width,
                b.height,
                b.width as usize * b.height as usize,
                b.values.len()
            ),
        ));
    }
    Ok(())
}

/// Bits per PNG sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Depth {
    Eight,
    Sixteen,
}

impl Depth {
    fn from_bits(bits: u8) -> Result<Depth> {
        match bits {
            8 => Ok(Depth::Eight),
            16 => Ok(Depth::Sixteen),
            _ => Err(Error::new(ErrorKind::Usage, format!("a mask PNG has 8 or 16 bits per channel, not {bits}"))),
        }
    }

    fn max(self) -> u16 {
        match self {
            Depth::Eight => u8::MAX as u16,
            Depth::Sixteen => u16::MAX,
        }
    }

    /// round(v · max) with v clamped to [0, 1] and NaN read as 0. Rounds half away from
    /// zero; computed in f64 so that k/max round-trips to k exactly.
    fn quantise(self, v: f32) -> u16 {
        let v = if v.is_nan() { 0.0 } else { f64::from(v).clamp(0.0, 1.0) };
        (v * f64::from(self.max())).round() as u16
    }
}

/// Writes `samples` (`channels` per texel, 1 or 4) through the `image` crate's PNG encoder.
fn write_png(width: u32, height: u32, depth: Depth, channels: usize, samples: &[u16]) -> Result<Vec<u8>> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ExtendedColorType, ImageEncoder};

    let (bytes, color) = match (depth, channels) {
        (Depth::Eight, 1) => (samples.iter().map(|&s| s as u8).collect::<Vec<u8>>(), ExtendedColorType::L8),
        (Depth::Eight, _) => (samples.iter().map(|&s| s as u8).collect(), ExtendedColorType::Rgba8),
        // `write_image` takes 16-bit samples in native byte order and swaps them to PNG's
        // big-endian itself; the round-trip tests pin this.
        (Depth::Sixteen, 1) => (samples.iter().flat_map(|s| s.to_ne_bytes()).collect(), ExtendedColorType::L16),
        (Depth::Sixteen, _) => (samples.iter().flat_map(|s| s.to_ne_bytes()).collect(), ExtendedColorType::Rgba16),
    };
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(&bytes, width, height, color)
        .map_err(|e| Error::new(ErrorKind::Io, format!("cannot encode the mask PNG: {e}")))?;
    Ok(out)
}

/// How a texel's value was found. Ordered: an exact (centre-inside) value beats any
/// conservative one, whatever their sizes; within a tier the larger value wins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Tier {
    /// No triangle touched the texel.
    None,
    /// A triangle overlaps the texel's square but not its centre (or has zero area): the
    /// value at the triangle's point nearest to the centre.
    Nearest,
    /// The centre lies in a triangle: the barycentric interpolation there.
    Centre,
}

/// A triangle ready to rasterise, in texel space (x = u·W, y = v·H), unwrapped.
#[derive(Debug, Clone, Copy)]
struct Tri {
    /// Corners in texel space.
    p: [[f64; 2]; 3],
    /// Corner values, clean (in [0, 1]).
    v: [f64; 3],
    /// Sign of the signed area (±1), or 0 for a zero-area triangle.
    orient: f64,
    /// First and last texel row it touches, unwrapped (may lie outside 0..H in `Repeat`).
    rows: [i64; 2],
}

impl Tri {
    /// Maps a triangle to texel space, or `None` if it cannot be rasterised (see the
    /// module docs). The indices were checked by [`bake`].
    fn new(prim: &UvPrimitive<'_>, tri: &[u32; 3], w: usize, h: usize, wrap: UvWrap) -> Option<Tri> {
        let mut uv = tri.map(|i| prim.uvs[i as usize].map(f64::from));
        if uv.iter().flatten().any(|c| !c.is_finite()) {
            return None;
        }
        match wrap {
            UvWrap::Repeat => {
                // Shift by whole periods so the triangle starts in [0, 1): wrapping each
                // texel later gives the same image, and coordinates stay small. The
                // subtraction is exact (f32 inputs, integer shift, f64 arithmetic).
                for axis in 0..2 {
                    let lo = uv.iter().map(|c| c[axis]).fold(f64::INFINITY, f64::min);
                    let hi = uv.iter().map(|c| c[axis]).fold(f64::NEG_INFINITY, f64::max);
                    if hi - lo > MAX_UV_SPAN {
                        return None;
                    }
                    let shift = lo.floor();
                    for c in &mut uv {
                        c[axis] -= shift;
                    }
                }
            }
            UvWrap::Clamp => {
                for c in uv.iter_mut().flatten() {
                    *c = c.clamp(0.0, 1.0);
                }
            }
        }
        let p = uv.map(|[u, v]| [u * w as f64, v * h as f64]);
        let v = tri.map(|i| {
            let x = prim.values[i as usize];
            if x.is_nan() {
                0.0
            } else {
                f64::from(x).clamp(0.0, 1.0)
            }
        });
        let area2 = cross(p[0], p[1], p[2]);
        let orient = if area2 > 0.0 {
            1.0
        } else if area2 < 0.0 {
            -1.0
        } else {
            0.0
        };
        let y_lo = p.iter().map(|c| c[1]).fold(f64::INFINITY, f64::min);
        let y_hi = p.iter().map(|c| c[1]).fold(f64::NEG_INFINITY, f64::max);
        // Rows whose open strip (r, r+1) meets the triangle; for zero-area triangles rows
        // whose half-open strip [r, r+1) does (see the module docs).
        let last = if orient == 0.0 { y_hi.floor() } else { y_hi.ceil() - 1.0 };
        let mut rows = [y_lo.floor() as i64, last as i64];
        if wrap == UvWrap::Clamp {
            rows = rows.map(|r| r.clamp(0, h as i64 - 1));
        }
        Some(Tri { p, v, orient, rows })
    }

    /// The x extent of the triangle inside the closed strip y0 ≤ y ≤ y1, or `None` if it
    /// misses the strip. Exact for a convex polygon: the extremes lie at corners inside the
    /// strip or where edges cross its two lines.
    fn x_extent(&self, y0: f64, y1: f64) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut include = |x: f64| {
            lo = lo.min(x);
            hi = hi.max(x);
        };
        for i in 0..3 {
            let (a, b) = (self.p[i], self.p[(i + 1) % 3]);
            if (y0..=y1).contains(&a[1]) {
                include(a[0]);
            }
            for line in [y0, y1] {
                if (a[1] < line && b[1] > line) || (a[1] > line && b[1] < line) {
                    let t = (line - a[1]) / (b[1] - a[1]);
                    include(a[0] + t * (b[0] - a[0]));
                }
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// The value for a texel centred at `c`, and how it was found.
    fn eval(&self, c: [f64; 2]) -> (Tier, f64) {
        let [p0, p1, p2] = self.p;
        if self.orient != 0.0 {
            // Edge functions, each the (oriented) area opposite one corner: all ≥ 0 means
            // inside, and normalised they are the barycentric coordinates.
            let e = [cross(p1, p2, c) * self.orient, cross(p2, p0, c) * self.orient, cross(p0, p1, c) * self.orient];
            let sum = e[0] + e[1] + e[2];
            if e.iter().all(|&x| x >= 0.0) && sum > 0.0 {
                return (Tier::Centre, (e[0] * self.v[0] + e[1] * self.v[1] + e[2] * self.v[2]) / sum);
            }
        }
        // Outside (or zero area): the nearest point of a convex set to an outside point
        // lies on its boundary, so take the nearest point over the three edges.
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..3 {
            let j = (i + 1) % 3;
            let (a, b) = (self.p[i], self.p[j]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let t =
                if len2 > 0.0 { (((c[0] - a[0]) * d[0] + (c[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let q = [a[0] + t * d[0] - c[0], a[1] + t * d[1] - c[1]];
            let dist2 = q[0] * q[0] + q[1] * q[1];
            if dist2 < best.0 {
                best = (dist2, self.v[i] + t * (self.v[j] - self.v[i]));
            }
        }
        (Tier::Nearest, best.1)
    }
}

/// Twice the signed area of (a, b, c): positive when c lies left of a→b (x right, y up).
fn cross(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// For each band of [`BAND_ROWS`] rows, the triangles touching it, each listed once.
fn bin_by_band(tris: &[Tri], h: usize) -> Vec<Vec<u32>> {
    let n_bands = h.div_ceil(BAND_ROWS);
    let mut bins = vec![Vec::new(); n_bands];
    let h = h as i64;
    for (t, tri) in tris.iter().enumerate() {
        let [r0, r1] = tri.rows;
        if r1 < r0 {
            continue;
        }
        if r1 - r0 + 1 >= h {
            bins.iter_mut().for_each(|b| b.push(t as u32));
            continue;
        }
        // Less than one period of rows: walking band by band visits each band once,
        // except that the walk may wrap back into the first band.
        let first = (r0.rem_euclid(h) as usize) / BAND_ROWS;
        let mut r = r0;
        while r <= r1 {
            let row = r.rem_euclid(h);
            let band = row as usize / BAND_ROWS;
            if r == r0 || band != first {
                bins[band].push(t as u32);
            }
            let band_end = (((band + 1) * BAND_ROWS) as i64).min(h);
            r += band_end - row;
        }
    }
    bins
}

/// The rows of one band, which one rayon task owns.
struct Band<'a> {
    /// The image row of the band's first row.
    first_row: usize,
    width: usize,
    height: usize,
    wrap: UvWrap,
    values: &'a mut [f32],
    tier: &'a mut [Tier],
}

impl Band<'_> {
    fn rows(&self) -> usize {
        self.values.len() / self.width
    }

    /// Rasterises the part of `tri` whose rows wrap into this band.
    fn raster(&mut self, tri: &Tri) {
        let h = self.height as i64;
        let (b0, b1) = (self.first_row as i64, (self.first_row + self.rows()) as i64 - 1);
        let [r0, r1] = tri.rows;
        // Unwrapped rows r with r mod H in [b0, b1]: one run per period k.
        for k in r0.div_euclid(h)..=r1.div_euclid(h) {
            for r in r0.max(k * h + b0)..=r1.min(k * h + b1) {
                self.raster_row(tri, r, (r - k * h - b0) as usize);
            }
        }
    }

    fn raster_row(&mut self, tri: &Tri, r: i64, local_row: usize) {
        let y = r as f64;
        let Some((a, b)) = tri.x_extent(y, y + 1.0) else { return };
        // Texels whose open square meets the triangle: x < b and x + 1 > a. For zero-area
        // triangles, half-open squares: x ≤ b and x + 1 > a.
        let (x0, x1) = if tri.orient == 0.0 { (a.floor(), b.floor()) } else { (a.floor(), b.ceil() - 1.0) };
        let (mut x0, mut x1) = (x0 as i64, x1 as i64);
        let w = self.width as i64;
        if self.wrap == UvWrap::Clamp {
            (x0, x1) = (x0.clamp(0, w - 1), x1.clamp(0, w - 1));
        }
        let row = local_row * self.width;
        for x in x0..=x1 {
            let (tier, value) = tri.eval([x as f64 + 0.5, y + 0.5]);
            // Corner values are clean and coordinates finite, so NaN cannot arise; the
            // clamp only absorbs rounding at the ends.
            let value = value.clamp(0.0, 1.0) as f32;
            let i = row + x.rem_euclid(w) as usize;
            if (tier, value) > (self.tier[i], self.values[i]) {
                self.tier[i] = tier;
                self.values[i] = value;
            }
        }
    }
}

/// Fills the gutter: a multi-source breadth-first search from the covered texels over the
/// 8-neighbourhood, whose level is exactly the Chebyshev distance to the covered set (the
/// grid graph's path length is that distance, and there are no obstacles). Each level is
/// decided from the previous one only, choosing among the neighbours' sources the
/// Euclidean-nearest, then the lowest texel index, so the result does not depend on the
/// order of the queue or on threads. Cost: O(texels in the gutter), plus one pass.
fn dilate(values: Vec<f32>, covered: &[bool], w: usize, h: usize, gutter: u32, wrap: UvWrap) -> Vec<f32> {
    const NONE: u32 = u32::MAX;
    const PENDING: u32 = u32::MAX - 1;
    if gutter == 0 || !covered.contains(&false) || !covered.contains(&true) {
        return values;
    }
    let grid = Grid { w, h, wrap };
    // Texel indices fit u32: MAX_SIDE² = 2²⁸.
    let mut source: Vec<u32> = covered.par_iter().enumerate().map(|(i, &c)| if c { i as u32 } else { NONE }).collect();
    let mut frontier = first_frontier(covered, grid);
    for _ in 0..gutter {
        let mut next = Vec::new();
        for &f in &frontier {
            for n in grid.neighbours(f as usize) {
                if source[n] == NONE {
                    source[n] = PENDING;
                    next.push(n as u32);
                }
            }
        }
        if next.is_empty() {
            break;
        }
        next.sort_unstable();
        let choices: Vec<u32> = next
            .par_iter()
            .map(|&c| {
                grid.neighbours(c as usize)
                    .map(|n| source[n])
                    .filter(|&s| s < PENDING)
                    .min_by_key(|&s| (grid.distance2(c as usize, s as usize), s))
                    .unwrap_or(NONE)
            })
            .collect();
        for (&c, &s) in next.iter().zip(&choices) {
            source[c as usize] = s;
        }
        frontier = next;
    }
    // Covered texels are their own source, so this keeps them and fills the gutter.
    source.par_iter().map(|&s| if s < PENDING { values[s as usize] } else { 0.0 }).collect()
}

/// The BFS's first frontier: covered texels with an uncovered neighbour, in index order.
/// This scan visits every texel, so it works a row at a time on "is any of x−1, x, x+1
/// uncovered" rather than calling [`Grid::neighbours`] eight times per texel.
fn first_frontier(covered: &[bool], grid: Grid) -> Vec<u32> {
    let w = grid.w;
    (0..grid.h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let near = grid.row_window(y).map(|r| r.map(|r| grid.uncovered_near(&covered[r * w..][..w])));
            let row = &covered[y * w..][..w];
            (0..w)
                .filter(move |&x| row[x] && near.iter().flatten().any(|n| n[x]))
                .map(move |x| (y * w + x) as u32)
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Texel adjacency for the gutter: wraps around the edges in `Repeat` mode.
#[derive(Clone, Copy)]
struct Grid {
    w: usize,
    h: usize,
    wrap: UvWrap,
}

impl Grid {
    /// Rows y−1, y, y+1, wrapped in `Repeat` mode, `None` past the edge in `Clamp` mode.
    fn row_window(self, y: usize) -> [Option<usize>; 3] {
        [-1i64, 0, 1].map(|dy| {
            let ny = y as i64 + dy;
            match self.wrap {
                UvWrap::Repeat => Some(ny.rem_euclid(self.h as i64) as usize),
                UvWrap::Clamp => (0..self.h as i64).contains(&ny).then_some(ny as usize),
            }
        })
    }

    /// For one row of coverage flags: is any of x−1, x, x+1 (wrapped or clipped) uncovered?
    fn uncovered_near(self, row: &[bool]) -> Vec<bool> {
        let w = row.len();
        let repeat = self.wrap == UvWrap::Repeat;
        (0..w)
            .map(|x| {
                let left = if x > 0 { Some(x - 1) } else { repeat.then_some(w - 1) };
                let right = if x + 1 < w { Some(x + 1) } else { repeat.then_some(0) };
                !row[x] || left.is_some_and(|l| !row[l]) || right.is_some_and(|r| !row[r])
            })
            .collect()
    }

    /// The (up to 8) neighbours of texel `i`, in a fixed order.
    fn neighbours(self, i: usize) -> impl Iterator<Item = usize> {
        let (x, y) = ((i % self.w) as i64, (i / self.w) as i64);
        let (w, h) = (self.w as i64, self.h as i64);
        let repeat = self.wrap == UvWrap::Repeat;
        (-1i64..=1).flat_map(move |dy| (-1i64..=1).map(move |dx| (dx, dy))).filter_map(move |(dx, dy)| {
            if dx == 0 && dy == 0 {
                return None;
            }
            let (mut nx, mut ny) = (x + dx, y + dy);
            if repeat {
                (nx, ny) = (nx.rem_euclid(w), ny.rem_euclid(h));
            } else if !(0..w).contains(&nx) || !(0..h).contains(&ny) {
                return None;
            }
            Some((ny * w + nx) as usize)
        })
    }

    /// Squared Euclidean distance between texels, across the edges in `Repeat` mode.
    fn distance2(self, a: usize, b: usize) -> u64 {
        let axis = |p: usize, q: usize, n: usize| {
            let d = p.abs_diff(q);
            let d = if self.wrap == UvWrap::Repeat { d.min(n - d) } else { d };
            (d * d) as u64
        };
        axis(a % self.w, b % self.w, self.w) + axis(a / self.w, b / self.w, self.h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(p: [[f64; 2]; 3], v: [f64; 3]) -> Tri {
        let uvs: Vec<[f32; 2]> = p.iter().map(|c| [c[0] as f32 / 8.0, c[1] as f32 / 8.0]).collect();
        let values: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        let prim = UvPrimitive { uvs: &uvs, triangles: &[[0, 1, 2]], values: &values };
        Tri::new(&prim, &[0, 1, 2], 8, 8, UvWrap::Repeat).unwrap()
    }

    #[test]
    fn eval_interpolates_inside_and_clamps_outside() {
        // Texel space on an 8×8 image; values 0 at (0,0), 1 at (4,0), 0 at (0,4).
        let t = tri([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]], [0.0, 1.0, 0.0]);
        let cases: &[([f64; 2], Tier, f64)] = &[
            ([1.0, 1.0], Tier::Centre, 0.25),  // inside: value = x/4
            ([2.0, 2.0], Tier::Centre, 0.5),   // on the hypotenuse: still inside
            ([5.0, 0.0], Tier::Nearest, 1.0),  // beyond the corner (4,0)
            ([2.0, -1.0], Tier::Nearest, 0.5), // below the top edge: projects to (2,0)
            ([3.0, 3.0], Tier::Nearest, 0.5),  // beyond the hypotenuse: projects to (2,2)
        ];
        for &(c, tier, value) in cases {
            let (got_tier, got) = t.eval(c);
            assert_eq!(got_tier, tier, "{c:?}");
            assert!((got - value).abs() < 1e-12, "{c:?}: {got} ≠ {value}");
        }
    }

    #[test]
    fn orientation_does_not_matter() {
        let a = tri([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]], [0.2, 0.9, 0.4]);
        let b = tri([[0.0, 0.0], [0.0, 4.0], [4.0, 0.0]], [0.2, 0.4, 0.9]);
        for c in [[1.0, 1.0], [0.5, 3.0], [3.0, 3.0]] {
            let (ta, va) = a.eval(c);
            let (tb, vb) = b.eval(c);
            assert_eq!(ta, tb);
            assert!((va - vb).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_area_triangles_are_nearest_only() {
        let t = tri([[1.0, 1.0], [5.0, 1.0], [3.0, 1.0]], [0.0, 1.0, 0.5]);
        assert_eq!(t.orient, 0.0);
        assert_eq!(t.rows, [1, 1]);
        assert_eq!(t.eval([2.0, 1.0]), (Tier::Nearest, 0.25));
    }

    #[test]
    fn x_extent_clips_to_the_strip() {
        let t = tri([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]], [0.0; 3]);
        type Case = (f64, f64, Option<(f64, f64)>);
        let cases: &[Case] = &[
            (0.0, 1.0, Some((0.0, 4.0))),
            (1.0, 2.0, Some((0.0, 3.0))),
            (3.0, 4.0, Some((0.0, 1.0))),
            (5.0, 6.0, None),
        ];
        for &(y0, y1, want) in cases {
            assert_eq!(t.x_extent(y0, y1), want, "strip {y0}..{y1}");
        }
    }

    #[test]
    fn rows_follow_the_open_and_half_open_rules() {
        // (corners, rows): open strips for triangles with area, half-open for zero area.
        let cases: &[([[f64; 2]; 3], [i64; 2])] = &[
            ([[0.0, 1.0], [4.0, 1.0], [0.0, 3.0]], [1, 2]), // y in [1, 3]: rows 1 and 2, not 3
            ([[0.0, 1.5], [4.0, 1.5], [0.0, 2.5]], [1, 2]),
            ([[0.0, 1.0], [4.0, 1.0], [2.0, 1.0]], [1, 1]), // horizontal segment on y = 1
            ([[2.0, 1.0], [2.0, 3.0], [2.0, 2.0]], [1, 3]), // vertical segment y in [1, 3]
        ];
        for (p, rows) in cases {
            assert_eq!(tri(*p, [0.0; 3]).rows, *rows, "{p:?}");
        }
    }

    #[test]
    fn centre_beats_nearest_whatever_the_values() {
        assert!((Tier::Centre, 0.1f32) > (Tier::Nearest, 0.9f32));
        assert!((Tier::Centre, 0.5f32) > (Tier::Centre, 0.4f32));
        assert!((Tier::Nearest, 0.0f32) > (Tier::None, 0.0f32));
    }

    #[test]
    fn quantise_rounds_clamps_and_zeroes_nan() {
        let cases: &[(Depth, f32, u16)] = &[
            (Depth::Eight, 0.0, 0),
            (Depth::Eight, 1.0, 255),
            (Depth::Eight, 0.5, 128), // 127.5 rounds half away from zero
            (Depth::Eight, 0.498, 127),
            (Depth::Eight, -0.3, 0),
            (Depth::Eight, 7.0, 255),
            (Depth::Eight, f32::NAN, 0),
            (Depth::Sixteen, 1.0, 65535),
            (Depth::Sixteen, 0.25, 16384), // 16383.75
            (Depth::Sixteen, f32::INFINITY, 65535),
        ];
        for &(depth, v, want) in cases {
            assert_eq!(depth.quantise(v), want, "{depth:?} {v}");
        }
    }

    #[test]
    fn bands_list_each_triangle_once() {
        // 40 rows → bands of 16, 16, 8. (rows, expected bands)
        let cases: &[([i64; 2], &[usize])] = &[
            ([0, 0], &[0]),
            ([15, 16], &[0, 1]),
            ([30, 45], &[1, 2, 0]), // wraps from band 2 into band 0
            ([10, 45], &[0, 1, 2]), // wraps back into its own first band: listed once
            ([-3, 2], &[2, 0]),     // starts above the image
            ([0, 39], &[0, 1, 2]),  // a whole period
            ([5, 200], &[0, 1, 2]), // several periods
        ];
        for &(rows, want) in cases {
            let t = Tri { p: [[0.0; 2]; 3], v: [0.0; 3], orient: 1.0, rows };
            let bins = bin_by_band(&[t], 40);
            let mut got: Vec<usize> = (0..bins.len()).filter(|&b| bins[b].contains(&0)).collect();
            let mut want = want.to_vec();
            got.sort();
            want.sort();
            assert_eq!(got, want, "{rows:?}");
            assert!(bins.iter().all(|b| b.len() <= 1), "{rows:?} listed twice in a band");
        }
    }

    #[test]
    fn grid_neighbours_wrap_only_in_repeat() {
        let repeat = Grid { w: 4, h: 3, wrap: UvWrap::Repeat };
        let clamp = Grid { w: 4, h: 3, wrap: UvWrap::Clamp };
        assert_eq!(repeat.neighbours(0).count(), 8);
        assert_eq!(clamp.neighbours(0).collect::<Vec<_>>(), vec![1, 4, 5]);
        assert_eq!(repeat.distance2(0, 3), 1, "x = 0 and x = 3 touch across the edge");
        assert_eq!(clamp.distance2(0, 3), 9);
        assert_eq!(repeat.distance2(0, 11), 2, "(0,0) and (3,2) are diagonal neighbours on the torus");
    }

    #[test]
    fn the_first_frontier_scan_matches_the_neighbour_definition() {
        // Odd sizes, 1-wide images, and patterns whose only uncovered texels sit on an
        // edge, so that the frontier depends on wrapping.
        let patterns: [fn(usize, usize, usize) -> bool; 5] = [
            |i, _, _| (i * 7919 + i / 3) % 5 < 2, // scattered
            |i, w, _| i % w != 0,                 // all but the first column
            |i, w, _| i % w != w - 1,             // all but the last column
            |i, w, _| i >= w,                     // all but the first row
            |i, w, h| i != w * h - 1,             // all but the last texel
        ];
        for ((w, h), pattern) in
            [(7, 5), (1, 6), (6, 1), (2, 2), (13, 9)].into_iter().flat_map(|s| patterns.map(|p| (s, p)))
        {
            let covered: Vec<bool> = (0..w * h).map(|i| pattern(i, w, h)).collect();
            for wrap in [UvWrap::Repeat, UvWrap::Clamp] {
                let grid = Grid { w, h, wrap };
                let slow: Vec<u32> = (0..w * h)
                    .filter(|&i| covered[i] && grid.neighbours(i).any(|n| !covered[n]))
                    .map(|i| i as u32)
                    .collect();
                assert_eq!(first_frontier(&covered, grid), slow, "{w}×{h} {wrap:?}");
            }
        }
    }

    #[test]
    fn bad_requests_are_errors() {
        let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let ok = UvPrimitive { uvs: &uvs, triangles: &[[0, 1, 2]], values: &[1.0; 3] };
        let cases: Vec<(Vec<UvPrimitive>, BakeOptions, ErrorKind)> = vec![
            (vec![ok], BakeOptions { width: 0, ..Default::default() }, ErrorKind::Usage),
            (vec![ok], BakeOptions { height: 0, ..Default::default() }, ErrorKind::Usage),
            (vec![ok], BakeOptions { width: MAX_SIDE + 1, ..Default::default() }, ErrorKind::Usage),
            (vec![UvPrimitive { values: &[1.0; 2], ..ok }], BakeOptions::default(), ErrorKind::InvalidAsset),
            (vec![ok, UvPrimitive { triangles: &[[0, 1, 3]], ..ok }], BakeOptions::default(), ErrorKind::InvalidAsset),
        ];
        for (prims, options, kind) in cases {
            match bake(&prims, &options) {
                Err(e) => assert_eq!(e.kind(), kind, "{e}"),
                Ok(_) => panic!("{options:?} should fail"),
            }
        }
    }

    #[test]
    fn encoders_reject_bad_depths_and_shapes() {
        let b = Baked {
            width: 2,
            height: 1,
            values: vec![0.0, 1.0],
            covered: vec![true; 2],
            wrapped_uvs: 0,
            skipped_triangles: 0,
            wrap: UvWrap::Repeat,
        };
        let short = Baked { values: vec![0.0], ..b.clone() };
        let other = Baked { width: 1, height: 2, ..b.clone() };
        assert!(encode_png_grey(&b, 8).is_ok());
        assert!(encode_png_grey(&b, 12).is_err());
        assert!(encode_png_grey(&short, 8).is_err());
        assert!(encode_png_rgba(&[], 8).is_err());
        assert!(encode_png_rgba(&[&b; 5], 8).is_err());
        assert!(encode_png_rgba(&[&b, &other], 8).is_err());
        assert!(encode_png_rgba(&[&b; 4], 16).is_ok());
    }

    #[test]
    fn warnings_name_the_counts() {
        let prim =
            UvPrimitive { uvs: &[[1.2, 0.0], [2.0, 0.0], [0.0, f32::NAN]], triangles: &[[0, 1, 2]], values: &[1.0; 3] };
        let baked = bake(&[prim], &BakeOptions { width: 4, height: 4, ..Default::default() }).unwrap();
        assert_eq!((baked.wrapped_uvs, baked.skipped_triangles), (2, 1));
        let w = baked.warnings("mask A/b");
        assert_eq!(w.len(), 2);
        assert!(w[0].message.starts_with("2 UVs lie outside"), "{}", w[0]);
        assert!(w[1].message.starts_with("1 triangles were not baked"), "{}", w[1]);
    }
}
