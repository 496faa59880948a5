//! `bake` through the public API: accuracy against analytic fields, the texel-centre and
//! top-left conventions by exact bytes, gutter, overlap, thin and zero-area triangles,
//! UV wrapping, thread-count determinism, PNG round trips, and agreement with the
//! `texture` selector's sampler (`MaskImage::sample`).

use std::f64::consts::PI;

use morphmix::bake::{self, BakeOptions, Baked, UvPrimitive, UvWrap};
use morphmix::select::MaskImage;
use proptest::prelude::*;

/// A plane of `n × n` quads, each split into two triangles, covering [lo, hi]² in UV.
/// Vertex (i, j) (column i, row j) has index j·(n+1) + i.
fn grid(n: u32, lo: f32, hi: f32) -> (Vec<[f32; 2]>, Vec<[u32; 3]>) {
    let step = (hi - lo) / n as f32;
    let uvs = (0..=n).flat_map(|j| (0..=n).map(move |i| [lo + i as f32 * step, lo + j as f32 * step])).collect();
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    (uvs, tris)
}

fn options(width: u32, height: u32, gutter: u32, wrap: UvWrap) -> BakeOptions {
    BakeOptions { width, height, gutter, wrap }
}

fn bake_one(uvs: &[[f32; 2]], triangles: &[[u32; 3]], values: &[f32], options: &BakeOptions) -> Baked {
    bake::bake(&[UvPrimitive { uvs, triangles, values }], options).unwrap_or_else(|e| panic!("{e}"))
}

/// Decodes a grey PNG the way `io::read_mask_png` does, into samples at their bit depth.
fn decode_grey(png: &[u8]) -> Vec<u16> {
    match image::load_from_memory_with_format(png, image::ImageFormat::Png).unwrap() {
        image::DynamicImage::ImageLuma8(img) => img.into_raw().into_iter().map(u16::from).collect(),
        image::DynamicImage::ImageLuma16(img) => img.into_raw(),
        other => panic!("not a grey PNG: {:?}", other.color()),
    }
}

fn at(b: &Baked, x: u32, y: u32) -> f32 {
    b.values[(y * b.width + x) as usize]
}

#[test]
fn a_linear_field_on_a_plane_is_accurate_after_encoding() {
    // Non-square and not a multiple of the quad count, so x/y swaps and half-texel
    // shifts show: a half-texel shift is an error of 0.5/60 ≈ 0.008 > 1/255.
    let (w, h) = (100, 60);
    let (uvs, tris) = grid(32, 0.0, 1.0);
    for axis in 0..2 {
        let values: Vec<f32> = uvs.iter().map(|uv| uv[axis]).collect();
        let baked = bake_one(&uvs, &tris, &values, &options(w, h, 8, UvWrap::Repeat));
        assert!(baked.covered.iter().all(|&c| c), "the plane covers every texel");
        assert_eq!((baked.wrapped_uvs, baked.skipped_triangles), (0, 0));
        for (bits, max, tolerance) in [(8, 255.0, 1.0 / 255.0), (16, 65535.0, 4.0 / 65535.0)] {
            let decoded = decode_grey(&bake::encode_png_grey(&baked, bits).unwrap());
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    let expected = if axis == 0 { (x as f64 + 0.5) / w as f64 } else { (y as f64 + 0.5) / h as f64 };
                    let got = decoded[(y * w + x) as usize] as f64 / max;
                    assert!(
                        (got - expected).abs() <= tolerance,
                        "{bits}-bit, field {}: texel ({x}, {y}) = {got}, expected {expected}",
                        ["u", "v"][axis]
                    );
                }
            }
        }
    }
}

#[test]
fn texel_centres_and_the_top_left_origin_by_exact_bytes() {
    // One triangle over the top-left half of a 4×4 texture: UV (0,0), (1,0), (0,1) with
    // values 0.1, 0.6, 0.4, i.e. f(u, v) = 0.1 + 0.5u + 0.3v. Texel (x, y) has its centre
    // at u = (x+0.5)/4, v = (y+0.5)/4 and lies inside when u + v ≤ 1, i.e. x + y ≤ 3 (the
    // anti-diagonal x + y = 3 sits exactly on the hypotenuse and counts as inside).
    // There f = 0.2 + 0.125x + 0.075y and the byte is round(255 f) = round(51 + 31.875x
    // + 19.125y):
    //   y=0: 51, 82.875→83, 114.75→115, 146.625→147
    //   y=1: 70.125→70, 102, 133.875→134
    //   y=2: 89.25→89, 121.125→121
    //   y=3: 108.375→108
    // Texels with x + y ≥ 4 only touch the triangle at a corner: not covered.
    //
    // With a gutter, an uncovered texel takes a Chebyshev-nearest covered texel, the
    // Euclidean-nearest among those, then the lowest index (y·4 + x). Clamp, gutter 1:
    //   (3,1): (3,0) and (2,1) are at distance² 1; index 3 < 6 → (3,0) = 147
    //   (2,2): (2,1) and (1,2) at 1 → (2,1) = 134;  (3,2): only (2,1) (diagonal) → 134
    //   (1,3): (1,2) and (0,3) at 1 → (1,2) = 121;  (2,3): only (1,2) → 121
    //   (3,3): its neighbours are all uncovered → distance 2 → 0.
    // Clamp, gutter 2: (3,3) sees the sources of (2,2), (3,2) [both (2,1)] and (2,3)
    //   [(1,2)], all at distance² 5 → lowest index (2,1) = 134.
    // Repeat, gutter 1: the image is a torus, so x = 3 touches x = 0 and y = 3 touches
    // y = 0, and every uncovered texel has a covered neighbour:
    //   (3,1): (3,0), (2,1), (0,1) at 1 → index 3 → 147;  (2,2): → 134 as before
    //   (3,2): (0,2) at 1 (across the edge) → 89;  (1,3): (1,2), (0,3), (1,0) at 1 → (1,0) = 83
    //   (2,3): (2,0) at 1 → 115;  (3,3): (0,3) and (3,0) at 1 → index 3 → 147.
    let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let tris = [[0, 1, 2]];
    let values = [0.1, 0.6, 0.4];
    #[rustfmt::skip]
    let cases: &[(u32, UvWrap, [u8; 16])] = &[
        (0, UvWrap::Clamp, [
            51, 83, 115, 147,
            70, 102, 134, 0,
            89, 121, 0, 0,
            108, 0, 0, 0,
        ]),
        (0, UvWrap::Repeat, [
            51, 83, 115, 147,
            70, 102, 134, 0,
            89, 121, 0, 0,
            108, 0, 0, 0,
        ]),
        (1, UvWrap::Clamp, [
            51, 83, 115, 147,
            70, 102, 134, 147,
            89, 121, 134, 134,
            108, 121, 121, 0,
        ]),
        (2, UvWrap::Clamp, [
            51, 83, 115, 147,
            70, 102, 134, 147,
            89, 121, 134, 134,
            108, 121, 121, 134,
        ]),
        (1, UvWrap::Repeat, [
            51, 83, 115, 147,
            70, 102, 134, 147,
            89, 121, 134, 89,
            108, 83, 115, 147,
        ]),
    ];
    for (gutter, wrap, want) in cases {
        let baked = bake_one(&uvs, &tris, &values, &options(4, 4, *gutter, *wrap));
        let got: Vec<u8> =
            decode_grey(&bake::encode_png_grey(&baked, 8).unwrap()).into_iter().map(|s| s as u8).collect();
        assert_eq!(got, want, "gutter {gutter}, {wrap:?}");
        let covered: Vec<bool> = (0..16).map(|i| i % 4 + i / 4 <= 3).collect();
        assert_eq!(baked.covered, covered, "gutter texels are not covered");
    }
}

#[test]
fn the_gutter_takes_the_nearest_island_value_and_stops() {
    // A square island over texels 12..=19 of a 32×32 texture (UV 0.375..0.625 puts its
    // edges on texel boundaries) with w = u, and a gutter of 3. For a rectangle the
    // nearest island texel, in Chebyshev and in Euclidean distance alike, is the texel
    // clamped into the rectangle.
    let (uvs, tris) = grid(4, 0.375, 0.625);
    let values: Vec<f32> = uvs.iter().map(|uv| uv[0]).collect();
    for wrap in [UvWrap::Repeat, UvWrap::Clamp] {
        let baked = bake_one(&uvs, &tris, &values, &options(32, 32, 3, wrap));
        for y in 0..32u32 {
            for x in 0..32u32 {
                let (cx, cy) = (x.clamp(12, 19), y.clamp(12, 19));
                let d = x.abs_diff(cx).max(y.abs_diff(cy));
                let i = (y * 32 + x) as usize;
                assert_eq!(baked.covered[i], d == 0, "({x}, {y})");
                let want = if d <= 3 { at(&baked, cx, cy) } else { 0.0 };
                assert_eq!(baked.values[i], want, "{wrap:?} ({x}, {y}) at distance {d}");
            }
        }
        // And the island edge holds the field: texel 12's centre is u = 12.5/32.
        assert!((at(&baked, 9, 15) - 12.5 / 32.0).abs() < 1e-6);
        assert!((at(&baked, 22, 9) - 19.5 / 32.0).abs() < 1e-6);
    }
}

#[test]
fn a_gutter_of_zero_leaves_the_background_at_zero_and_a_huge_one_fills_everything() {
    let (uvs, tris) = grid(2, 0.4, 0.6);
    let values = vec![0.75; uvs.len()];
    let none = bake_one(&uvs, &tris, &values, &options(20, 20, 0, UvWrap::Clamp));
    let all = bake_one(&uvs, &tris, &values, &options(20, 20, 1000, UvWrap::Clamp));
    for i in 0..400 {
        assert_eq!(none.values[i], if none.covered[i] { 0.75 } else { 0.0 });
        assert_eq!(all.values[i], 0.75);
    }
}

#[test]
fn overlapping_islands_combine_by_max() {
    // Two rectangles of 8×8 texels on a 16×16 texture, overlapping in texels 6..=9 ×
    // 6..=9, with constant values 0.3 (top-left) and 0.8 (bottom-right) — in both orders.
    let (a_uvs, a_tris) = grid(1, 0.125, 0.625);
    let (b_uvs, b_tris) = grid(1, 0.375, 0.875);
    let (a_values, b_values) = (vec![0.3; 4], vec![0.8; 4]);
    let a = UvPrimitive { uvs: &a_uvs, triangles: &a_tris, values: &a_values };
    let b = UvPrimitive { uvs: &b_uvs, triangles: &b_tris, values: &b_values };
    let opts = options(16, 16, 0, UvWrap::Repeat);
    let ab = bake::bake(&[a, b], &opts).unwrap();
    let ba = bake::bake(&[b, a], &opts).unwrap();
    assert_eq!(ab, ba, "the order of the islands does not matter");
    let inside = |x: u32, y: u32, lo: u32| (lo..lo + 8).contains(&x) && (lo..lo + 8).contains(&y);
    for y in 0..16 {
        for x in 0..16 {
            let want = match (inside(x, y, 2), inside(x, y, 6)) {
                (_, true) => 0.8,
                (true, false) => 0.3,
                (false, false) => 0.0,
            };
            assert_eq!(at(&ab, x, y), want, "({x}, {y})");
        }
    }
}

#[test]
fn a_sliver_narrower_than_a_texel_covers_every_texel_it_crosses() {
    // Horizontal sliver 0.0096 texels tall at y ≈ 8.48 on a 16×16 texture: it misses
    // every texel centre (row 8's are at y = 8.5) but crosses all 16 texels of row 8, from
    // x = 0.8 to 15.2. Values 0 → 1 from left to right, so each texel takes the value at
    // the sliver's point nearest its centre: ((x + 0.5) − 0.8)/14.4, clamped.
    let uvs = [[0.05, 0.53], [0.95, 0.53], [0.95, 0.5306]];
    let values = [0.0, 1.0, 1.0];
    let baked = bake_one(&uvs, &[[0, 1, 2]], &values, &options(16, 16, 0, UvWrap::Repeat));
    for y in 0..16 {
        for x in 0..16 {
            let i = (y * 16 + x) as usize;
            assert_eq!(baked.covered[i], y == 8, "({x}, {y})");
            if y == 8 {
                let want = ((x as f32 + 0.5 - 0.8) / 14.4).clamp(0.0, 1.0);
                assert!((baked.values[i] - want).abs() < 1e-3, "({x}, 8) = {}, want {want}", baked.values[i]);
            }
        }
    }

    // A diagonal sliver and the same line as a zero-area triangle (three collinear UVs):
    // every texel the line passes through is covered. The line is walked in steps far
    // smaller than a texel; steps that land on a texel boundary are skipped (which
    // texel owns them is a convention). Nothing far from the line is covered.
    let (p, q) = ([0.1f64, 0.15], [0.85f64, 0.9]);
    let thin = [[p[0] as f32, p[1] as f32], [q[0] as f32, q[1] as f32], [q[0] as f32 + 1e-5, q[1] as f32]];
    let flat = [[p[0] as f32, p[1] as f32], [q[0] as f32, q[1] as f32], [p[0] as f32, p[1] as f32]];
    for uvs in [thin, flat] {
        let baked = bake_one(&uvs, &[[0, 1, 2]], &[0.6; 3], &options(32, 32, 0, UvWrap::Repeat));
        for s in 0..=10_000 {
            let t = s as f64 / 10_000.0;
            let (x, y) = ((p[0] + t * (q[0] - p[0])) * 32.0, (p[1] + t * (q[1] - p[1])) * 32.0);
            if (x - x.round()).abs() < 1e-6 || (y - y.round()).abs() < 1e-6 {
                continue;
            }
            let i = y as usize * 32 + x as usize;
            assert!(baked.covered[i] && baked.values[i] == 0.6, "{uvs:?}: ({x}, {y}) not covered");
        }
        for y in 0..32 {
            for x in 0..32 {
                // Distance from the texel centre to the line y = x + 1.6 (texel units).
                let d = ((y as f64 + 0.5) - (x as f64 + 0.5) - 1.6).abs() / 2f64.sqrt();
                if d > 1.0 {
                    assert!(!baked.covered[y * 32 + x], "{uvs:?}: ({x}, {y}) is {d} texels from the line");
                }
            }
        }
    }
}

#[test]
fn a_zero_area_triangle_on_a_texel_boundary_marks_one_texel_per_row() {
    // Half-open texel squares [x, x+1) × [y, y+1): a segment on x = 8 belongs to column 8
    // (not 7, and not both), and its end on y = 12 to row 12. Likewise a segment on y = 8.
    type Case = ([[f32; 2]; 3], &'static [(u32, u32)]);
    let cases: &[Case] = &[
        (
            [[0.5, 0.25], [0.5, 0.75], [0.5, 0.5]],
            &[(8, 4), (8, 5), (8, 6), (8, 7), (8, 8), (8, 9), (8, 10), (8, 11), (8, 12)],
        ),
        ([[0.25, 0.5], [0.375, 0.5], [0.25, 0.5]], &[(4, 8), (5, 8), (6, 8)]),
        ([[0.3, 0.3], [0.3, 0.3], [0.3, 0.3]], &[(4, 4)]), // a point: 4.8 → texel 4
    ];
    for (uvs, want) in cases {
        let baked = bake_one(uvs, &[[0, 1, 2]], &[1.0; 3], &options(16, 16, 0, UvWrap::Repeat));
        let got: Vec<(u32, u32)> =
            (0..256u32).filter(|&i| baked.covered[i as usize]).map(|i| (i % 16, i / 16)).collect();
        let mut want = want.to_vec();
        want.sort_by_key(|&(x, y)| (y, x));
        assert_eq!(got, want, "{uvs:?}");
    }
}

#[test]
fn repeat_wraps_uvs_and_clamp_clamps_them() {
    // A triangle in [1.0625, 1.5]² lands where its copy in [0.0625, 0.5]² does, and its
    // three UVs are counted; so does a copy shifted by −2 periods. (Dyadic UVs, so the
    // shifted copies are exact.)
    let base = [[0.0625, 0.0625], [0.5, 0.0625], [0.0625, 0.5]];
    let values = [0.2, 0.9, 0.5];
    let tris = [[0, 1, 2]];
    let opts = options(16, 16, 2, UvWrap::Repeat);
    let reference = bake_one(&base, &tris, &values, &opts);
    assert_eq!(reference.wrapped_uvs, 0);
    for shift in [1.0f32, -2.0] {
        let moved = base.map(|[u, v]| [u + shift, v + shift]);
        let baked = bake_one(&moved, &tris, &values, &opts);
        assert_eq!(baked.wrapped_uvs, 3, "shift {shift}");
        assert_eq!(baked.values, reference.values, "shift {shift}");
        assert_eq!(baked.covered, reference.covered, "shift {shift}");
    }

    // A quad across the seam u = 1 (u from 0.875 to 1.125) covers the right edge and the
    // left edge; Clamp keeps only the part inside, ending at the right edge. The same
    // across v = 1, with the bottom and top rows.
    let quad = [[0, 1, 2], [0, 2, 3]];
    let values = [0.5; 4];
    for axis in 0..2 {
        let seam =
            [[0.875, 0.25], [1.125, 0.25], [1.125, 0.75], [0.875, 0.75]]
                .map(|[s, t]| if axis == 0 { [s, t] } else { [t, s] });
        let repeat = bake_one(&seam, &quad, &values, &options(16, 16, 0, UvWrap::Repeat));
        let clamp = bake_one(&seam, &quad, &values, &options(16, 16, 0, UvWrap::Clamp));
        assert_eq!((repeat.wrapped_uvs, clamp.wrapped_uvs), (2, 2));
        for y in 0..16 {
            for x in 0..16 {
                let (along, across) = if axis == 0 { (x, y) } else { (y, x) };
                let band = (4..12).contains(&across);
                let i = (y * 16 + x) as usize;
                assert_eq!(repeat.covered[i], band && !(2..14).contains(&along), "repeat, axis {axis}: ({x}, {y})");
                assert_eq!(clamp.covered[i], band && along >= 14, "clamp, axis {axis}: ({x}, {y})");
            }
        }
    }

    // Entirely outside: Clamp squashes [1.25, 1.5] × [0.25, 0.5] onto the right edge
    // (a zero-area segment in the last column); Repeat puts it at [0.25, 0.5].
    let outside = [[1.25, 0.25], [1.5, 0.25], [1.25, 0.5]];
    let clamp = bake_one(&outside, &tris, &[0.7; 3], &options(16, 16, 0, UvWrap::Clamp));
    let covered: Vec<(usize, usize)> = (0..256).filter(|&i| clamp.covered[i]).map(|i| (i % 16, i / 16)).collect();
    assert_eq!(covered, (4..=8).map(|y| (15, y)).collect::<Vec<_>>());
    let repeat = bake_one(&outside, &tris, &[0.7; 3], &options(16, 16, 0, UvWrap::Repeat));
    assert!(repeat.covered[4 * 16 + 4] && !repeat.covered[4 * 16 + 15]);
}

#[test]
fn the_repeat_gutter_wraps_across_the_edges() {
    // An island against the left edge: repeat sampling at u ≈ 0 reads the last column,
    // so the gutter continues there; with Clamp it does not.
    let (uvs, tris) = grid(1, 0.0, 0.25);
    let values = vec![0.4; 4];
    let repeat = bake_one(&uvs, &tris, &values, &options(16, 16, 2, UvWrap::Repeat));
    let clamp = bake_one(&uvs, &tris, &values, &options(16, 16, 2, UvWrap::Clamp));
    for y in [0, 3] {
        for x in [14, 15] {
            assert_eq!(at(&repeat, x, y), 0.4, "repeat ({x}, {y})");
            assert_eq!(at(&clamp, x, y), 0.0, "clamp ({x}, {y})");
        }
        assert_eq!(at(&repeat, 13, y), 0.0);
    }
    assert_eq!(at(&repeat, 1, 15), 0.4, "and across the bottom edge");
    assert_eq!(at(&clamp, 1, 15), 0.0);
}

/// A mesh with islands of every kind: a jittered grid, an overlapping copy, a sliver
/// and triangles across the seam.
fn busy_mesh() -> (Vec<[f32; 2]>, Vec<[u32; 3]>, Vec<f32>) {
    let (mut uvs, mut tris) = grid(40, 0.05, 0.7);
    let mut seed = 0x2545_f491u32;
    let mut rand = move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    };
    for uv in &mut uvs {
        uv[0] += (rand() - 0.5) * 0.01;
        uv[1] += (rand() - 0.5) * 0.01;
    }
    let (copy, copy_tris) = grid(13, 0.5, 1.3);
    let offset = uvs.len() as u32;
    uvs.extend(copy);
    tris.extend(copy_tris.iter().map(|t| t.map(|i| i + offset)));
    let values = (0..uvs.len()).map(|_| rand() * 1.2 - 0.1).collect();
    (uvs, tris, values)
}

#[test]
fn output_is_identical_at_one_and_two_threads() {
    let (uvs, tris, values) = busy_mesh();
    // 300×217: bands of rows do not divide it evenly.
    let opts = options(300, 217, 5, UvWrap::Repeat);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let baked = bake_one(&uvs, &tris, &values, &opts);
            let png8 = bake::encode_png_grey(&baked, 8).unwrap();
            let png16 = bake::encode_png_rgba(&[&baked, &baked], 16).unwrap();
            (baked, png8, png16)
        })
    };
    let (one, one8, one16) = run(1);
    let (two, two8, two16) = run(2);
    let bits = |b: &Baked| b.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.covered, two.covered);
    assert_eq!((one8, one16), (two8, two16));
    assert!(one.wrapped_uvs > 0 && one.covered.iter().any(|&c| !c), "the mesh exercises wrapping and the gutter");
}

#[test]
fn png_round_trips_keep_every_sample() {
    // 16-bit samples must reach the file big-endian and come back as written: every
    // value k/65535 for a spread of k decodes to k.
    let ks: Vec<u16> = (0..=65535u32).step_by(257).map(|k| k as u16).chain([1, 256, 0x1234, 65534]).collect();
    let grey = Baked {
        width: ks.len() as u32,
        height: 1,
        values: ks.iter().map(|&k| k as f32 / 65535.0).collect(),
        covered: vec![true; ks.len()],
        wrapped_uvs: 0,
        skipped_triangles: 0,
        wrap: UvWrap::Repeat,
    };
    assert_eq!(decode_grey(&bake::encode_png_grey(&grey, 16).unwrap()), ks);
    let bytes: Vec<u16> = ks.iter().map(|&k| (k as f32 / 65535.0 * 255.0).round() as u16).collect();
    assert_eq!(decode_grey(&bake::encode_png_grey(&grey, 8).unwrap()), bytes);

    // RGBA: regions in R, G, B order; unused channels 0; alpha opaque unless a fourth
    // region fills it. Out-of-range and NaN values encode as their clamp and 0.
    let texel = |v: f32| Baked { width: 1, height: 1, values: vec![v], covered: vec![true], ..grey.clone() };
    let (a, b, c, d) = (texel(0.25), texel(f32::NAN), texel(2.0), texel(0.5));
    let rgba = |channels: &[&Baked], bits: u8| -> Vec<u16> {
        match image::load_from_memory(&bake::encode_png_rgba(channels, bits).unwrap()).unwrap() {
            image::DynamicImage::ImageRgba8(img) => img.into_raw().into_iter().map(u16::from).collect(),
            image::DynamicImage::ImageRgba16(img) => img.into_raw(),
            other => panic!("not RGBA: {:?}", other.color()),
        }
    };
    let cases: &[(&[&Baked], u8, [u16; 4])] = &[
        (&[&a], 8, [64, 0, 0, 255]), // 63.75 → 64
        (&[&a, &b, &c], 8, [64, 0, 255, 255]),
        (&[&a, &b, &c, &d], 8, [64, 0, 255, 128]),
        (&[&a], 16, [16384, 0, 0, 65535]), // 16383.75 → 16384
        (&[&d, &a, &d, &a], 16, [32768, 16384, 32768, 16384]),
    ];
    for &(channels, bits, want) in cases {
        assert_eq!(rgba(channels, bits), want, "{} regions, {bits} bits", channels.len());
    }

    // No timestamps or other varying chunks: encoding twice gives the same bytes.
    assert_eq!(bake::encode_png_grey(&grey, 16).unwrap(), bake::encode_png_grey(&grey, 16).unwrap());
}

#[test]
fn the_texture_selector_reads_back_the_baked_vertex_values() {
    // f(u, v) = 0.5 + 0.4 sin(2πu) cos(2πv) on a 24×24 grid over [0.125, 0.875]², baked
    // at 256×256. |∂f/∂u|, |∂f/∂v| ≤ 0.8π per UV unit, so G = 0.8π/256 ≈ 0.0098 per texel
    // along each axis.
    //
    // Bilinear sampling at a vertex mixes the 2×2 texels whose centres lie less than one
    // texel from it along each axis. Each holds the baked interpolant at its centre (or,
    // at the mesh border, at the mesh point nearest to it, or a gutter copy of its
    // neighbour), which is at most about one texel per axis from the vertex, so
    //   |sample − f(vertex)| ≤ G·1 + G·1 = 2G ≈ 0.0196.
    // The 16-bit PNG the selector actually reads adds at most 0.5/65535.
    let (w, h) = (256u32, 256u32);
    let (uvs, tris) = grid(24, 0.125, 0.875);
    let f = |uv: &[f32; 2]| (0.5 + 0.4 * (2.0 * PI * uv[0] as f64).sin() * (2.0 * PI * uv[1] as f64).cos()) as f32;
    let values: Vec<f32> = uvs.iter().map(f).collect();
    let baked = bake_one(&uvs, &tris, &values, &options(w, h, 8, UvWrap::Repeat));
    let direct = MaskImage { width: w, height: h, channels: 1, data: baked.values.clone() };
    let decoded = decode_grey(&bake::encode_png_grey(&baked, 16).unwrap());
    let from_png =
        MaskImage { width: w, height: h, channels: 1, data: decoded.iter().map(|&s| s as f32 / 65535.0).collect() };
    let g = 0.8 * PI as f32 / w as f32;
    let tolerance = 2.0 * g;
    let mut worst = 0.0f32;
    for (uv, &value) in uvs.iter().zip(&values) {
        for (image, extra) in [(&direct, 0.0), (&from_png, 0.5 / 65535.0)] {
            let got = image.sample(uv[0], uv[1], 0);
            let error = (got - value).abs();
            worst = worst.max(error);
            assert!(
                error <= tolerance + extra,
                "vertex {uv:?}: sampled {got}, baked {value}, |Δ| = {error} > {tolerance}"
            );
            // What the `texture` selector does with threshold 0.5: where the vertex value
            // is clear of the threshold by more than the tolerance, it decides alike.
            if (value - 0.5).abs() > tolerance + extra {
                assert_eq!(got >= 0.5, value >= 0.5, "vertex {uv:?}");
            }
        }
    }
    assert!(worst > 0.0, "the field is not flat, so the check has teeth");
}

#[test]
fn empty_input_bakes_an_empty_mask() {
    let baked = bake::bake(&[], &options(8, 4, 8, UvWrap::Repeat)).unwrap();
    assert_eq!((baked.width, baked.height), (8, 4));
    assert!(baked.values.iter().all(|&v| v == 0.0) && baked.covered.iter().all(|&c| !c));
    let no_triangles = UvPrimitive { uvs: &[[0.5, 0.5]], triangles: &[], values: &[1.0] };
    let baked = bake::bake(&[no_triangles], &options(1, 1, 8, UvWrap::Clamp)).unwrap();
    assert_eq!(baked.values, vec![0.0]);
    assert_eq!(decode_grey(&bake::encode_png_grey(&baked, 8).unwrap()), vec![0]);
}

#[test]
fn out_of_range_and_nan_values_are_clamped_per_vertex() {
    // Values −1, 2, NaN read as 0, 1, 0: the texel centred at UV (0.375, 0.125) inside
    // the top-left half triangle gets 0·(1−u−v) + 1·u + 0·v = 0.375.
    let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let baked = bake_one(&uvs, &[[0, 1, 2]], &[-1.0, 2.0, f32::NAN], &options(4, 4, 0, UvWrap::Clamp));
    assert!((at(&baked, 1, 0) - 0.375).abs() < 1e-6);
    assert!(baked.values.iter().all(|v| (0.0..=1.0).contains(v)));
}

// Failing cases found here are saved to, and replayed first from,
// tests/proptest-regressions/bake.txt: proptest's default place for a module of the test
// crate rooted at tests/it/main.rs (tidy checks that the file has its module).
proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// A mesh of many triangles over shared vertices, some overlapping and some
    /// degenerate (a repeated index), on a texture of several bands of rows: every point
    /// of a triangle lies in a covered texel; a texel whose centre a triangle contains is
    /// covered, with the largest of those triangles' interpolated values; any other
    /// covered texel touches a triangle's bounding box and takes a value between its
    /// triangles' vertex values; nothing else is set; and the order of the triangles
    /// changes nothing.
    #[test]
    fn a_mesh_covers_what_its_triangles_overlap_with_the_largest_value(
        (uvs, values, tris) in (3usize..40).prop_flat_map(|n| (
            prop::collection::vec(prop::array::uniform2(0.0f32..1.0), n),
            prop::collection::vec(0.01f32..1.0, n),
            prop::collection::vec(prop::array::uniform3(0..n as u32), 1..40),
        )),
        (w, h) in (1usize..40, 1usize..40),
    ) {
        let opts = options(w as u32, h as u32, 0, UvWrap::Clamp);
        let baked = bake_one(&uvs, &tris, &values, &opts);
        let reversed: Vec<[u32; 3]> = tris.iter().rev().copied().collect();
        prop_assert!(bake_one(&uvs, &reversed, &values, &opts) == baked, "the order of the triangles matters");
        let corners: Vec<[[f64; 2]; 3]> =
            tris.iter().map(|t| t.map(|i| [uvs[i as usize][0] as f64 * w as f64, uvs[i as usize][1] as f64 * h as f64])).collect();
        let vertex_values: Vec<[f64; 3]> = tris.iter().map(|t| t.map(|i| f64::from(values[i as usize]))).collect();
        let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        for p in &corners {
            for s in 0..=24 {
                for t in 0..=(24 - s) {
                    let (a, b) = (s as f64 / 24.0, t as f64 / 24.0);
                    let x = p[0][0] + a * (p[1][0] - p[0][0]) + b * (p[2][0] - p[0][0]);
                    let y = p[0][1] + a * (p[1][1] - p[0][1]) + b * (p[2][1] - p[0][1]);
                    if (x - x.round()).abs() < 1e-9 || (y - y.round()).abs() < 1e-9 {
                        continue; // on a texel boundary: either side is right
                    }
                    let i = (y as usize).min(h - 1) * w + (x as usize).min(w - 1);
                    prop_assert!(baked.covered[i], "point ({x}, {y}) of {p:?} is in an uncovered texel");
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                // The interpolated value of each triangle that contains the centre: surely
                // (inside by a margin) or perhaps (within rounding of an edge).
                let (mut surely, mut perhaps) = (None::<f64>, None::<f64>);
                let (mut lo, mut hi, mut touched) = (f64::INFINITY, f64::NEG_INFINITY, false);
                for (p, v) in corners.iter().zip(&vertex_values) {
                    let area = cross(p[0], p[1], p[2]);
                    if area.abs() > 1e-9 {
                        let e = [cross(p[1], p[2], c), cross(p[2], p[0], c), cross(p[0], p[1], c)].map(|e| e / area);
                        let value = e[0] * v[0] + e[1] * v[1] + e[2] * v[2];
                        if e.iter().all(|&e| e > 1e-9) {
                            surely = Some(surely.map_or(value, |s| s.max(value)));
                        }
                        if e.iter().all(|&e| e > -1e-9) {
                            perhaps = Some(perhaps.map_or(value, |s| s.max(value)));
                        }
                    }
                    let (min, max) = ([0, 1].map(|k| p.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min)),
                        [0, 1].map(|k| p.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max)));
                    if x as f64 + 1.0 >= min[0] && x as f64 <= max[0] && y as f64 + 1.0 >= min[1] && y as f64 <= max[1] {
                        touched = true;
                        lo = lo.min(v.iter().copied().fold(f64::INFINITY, f64::min));
                        hi = hi.max(v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
                    }
                }
                let got = f64::from(baked.values[i]);
                if let Some(want) = surely {
                    prop_assert!(baked.covered[i], "the centre of ({x}, {y}) is inside a triangle");
                    let most = perhaps.unwrap_or(want);
                    prop_assert!(got >= want - 1e-6 && got <= most + 1e-6,
                        "({x}, {y}) = {got}, the largest value of the triangles there is {want} (up to {most})");
                } else if baked.covered[i] {
                    prop_assert!(touched, "({x}, {y}) is outside every triangle's bounding box");
                    prop_assert!(got >= lo - 1e-6 && got <= hi + 1e-6, "({x}, {y}) = {got}, not in [{lo}, {hi}]");
                } else {
                    prop_assert_eq!(baked.values[i], 0.0);
                }
            }
        }
    }

    /// Wild input never panics and stays in range.
    #[test]
    fn wild_input_stays_in_range(
        (uvs, values, tris) in (3usize..64).prop_flat_map(|n| (
            prop::collection::vec(prop::array::uniform2(prop_oneof![
                -3.0f32..3.0, Just(f32::NAN), Just(f32::INFINITY), Just(1e30f32), Just(1.0f32), Just(0.0f32),
            ]), n),
            prop::collection::vec(prop_oneof![-2.0f32..2.0, Just(f32::NAN)], n),
            prop::collection::vec(prop::array::uniform3(0..n as u32), 1..64),
        )),
        size in (1u32..48, 1u32..48),
        gutter in 0u32..4,
        repeat in any::<bool>(),
    ) {
        let wrap = if repeat { UvWrap::Repeat } else { UvWrap::Clamp };
        let prim = UvPrimitive { uvs: &uvs, triangles: &tris, values: &values };
        let baked = bake::bake(&[prim], &options(size.0, size.1, gutter, wrap)).unwrap();
        prop_assert_eq!(baked.values.len(), (size.0 * size.1) as usize);
        prop_assert!(baked.values.iter().all(|v| (0.0..=1.0).contains(v)));
        prop_assert!(bake::encode_png_grey(&baked, 16).is_ok());
    }
}
