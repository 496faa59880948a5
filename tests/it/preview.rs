//! Preview sheets and the software renderer through the public API: renders are
//! deterministic across runs and rayon thread counts, sheets have the documented size
//! and show the selection in blue, and the example sheets committed in `docs/images/`
//! are exactly what the current code renders.
//!
//! Regenerate the committed sheets after an intended change of the look with
//! `MORPHMIX_BLESS=1 cargo test --test it preview::docs_images`.

use std::path::{Path, PathBuf};

use glam::Vec3;
use morphmix::build::{self, Plan, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::mesh::MeshModel;
use morphmix::preview::{self, sheet_layout, SheetOptions};
use morphmix::render::{self, Projection, RenderOptions, Scene, View};
use morphmix::select::Textures;
use morphmix::ErrorKind;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn head() -> Asset {
    Asset::load(&root().join("samples/head_10k.glb"), &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The recipe `samples/<name>` and its plan on the 10k head (`plan` ignores the
/// recipe's `masks:`, so brows_and_mouth's texture mask needs no file).
fn plan_sample(asset: &Asset, name: &str) -> Plan {
    let path = root().join("samples").join(name);
    let recipe = morphmix::io::read_recipe(&path).unwrap_or_else(|e| panic!("{e}"));
    build::plan(asset, RecipeSource { recipe: &recipe, name }, &Textures::new()).unwrap_or_else(|e| panic!("{e}"))
}

fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("thread pool").install(f)
}

/// Pixels that are clearly the selection blue rather than grey, white or text.
fn is_blue(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0.map(i32::from);
    b > r + 60 && b > g + 40
}

fn count(image: &image::RgbaImage, x: u32, y: u32, w: u32, h: u32, test: impl Fn(&image::Rgba<u8>) -> bool) -> usize {
    image::imageops::crop_imm(image, x, y, w, h).to_image().pixels().filter(|p| test(p)).count()
}

#[test]
fn renders_are_identical_across_runs_and_thread_counts() {
    let asset = head();
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).unwrap();
    let colors: Vec<Vec<[f32; 3]>> = model
        .primitives()
        .iter()
        .map(|p| p.positions.iter().map(|q| [0.5 + q.x.abs() * 3.0, 0.6, 0.4 + q.y.abs() * 3.0]).collect())
        .collect();
    let scenes: Vec<Scene<'_>> = model
        .primitives()
        .iter()
        .zip(&colors)
        .map(|(p, c)| Scene {
            positions: &p.positions,
            normals: p.normals.as_deref(),
            triangles: &p.triangles,
            colors: c,
        })
        .collect();
    let (lo, hi) = render::bounds(&scenes).unwrap();
    // Not square, and a height that leaves a partial band of rows at the bottom.
    let (w, h) = (210, 150);
    for projection in [Projection::default(), Projection::Orthographic] {
        let camera = render::frame(lo, hi, View::ThreeQuarter, projection, w as f32 / h as f32);
        let draw = || render::render(&scenes, &camera, w, h, &RenderOptions::default());
        let first = draw();
        assert_eq!(first.as_raw(), draw().as_raw(), "two runs differ");
        let one = with_threads(1, draw);
        let two = with_threads(2, draw);
        assert_eq!(one.as_raw(), first.as_raw(), "1 thread differs");
        assert_eq!(two.as_raw(), first.as_raw(), "2 threads differ");
        assert!(first.pixels().any(|p| p.0 != [255; 4]), "the head is drawn");
    }
    // The whole sheet pipeline too (planning, normals, panels, labels).
    let plan = plan_sample(&asset, "scream.yaml");
    let options = SheetOptions { size: 64, hard_mask: true, ..SheetOptions::default() };
    let sheet = |threads| with_threads(threads, || preview::recipe_sheet(&plan, &options).unwrap());
    assert_eq!(sheet(1).as_raw(), sheet(2).as_raw(), "sheets differ between 1 and 2 threads");
}

#[test]
fn a_recipe_sheet_has_one_row_per_target_and_blue_weights() {
    let asset = head();
    let plan = plan_sample(&asset, "scream.yaml");
    let size = 128;
    let layout = sheet_layout(size);
    let views = 2;
    // Columns: base, one region's target, result, weights (+ hard mask).
    for (hard_mask, columns) in [(false, 4), (true, 5)] {
        let options = SheetOptions { size, hard_mask, ..SheetOptions::default() };
        let sheet = preview::recipe_sheet(&plan, &options).unwrap();
        let rows = 1;
        assert_eq!(
            sheet.dimensions(),
            (columns * size, rows * (layout.header_height + layout.title_height + views * size))
        );
        let panels_top = layout.header_height + layout.title_height;
        // The weights panel (column 3) of each view has plenty of blue; the base panel
        // (column 0) none: it is grey.
        for v in 0..views {
            let y = panels_top + v * size;
            let blue = count(&sheet, 3 * size, y, size, size, is_blue);
            assert!(blue > (size * size / 20) as usize, "view {v}: only {blue} blue pixels in the weights panel");
            assert_eq!(count(&sheet, 0, y, size, size, is_blue), 0, "view {v}: the base panel is grey");
        }
    }

    // Two targets, two rows; `only_target` keeps one.
    let plan = plan_sample(&asset, "brows_and_mouth.yaml");
    let options = SheetOptions { size: 64, views: vec![View::Front], ..SheetOptions::default() };
    let layout = sheet_layout(64);
    let row = layout.header_height + layout.title_height + 64;
    // base, two regions, result, weights.
    assert_eq!(preview::recipe_sheet(&plan, &options).unwrap().dimensions(), (5 * 64, 2 * row));
    let one = SheetOptions { only_target: Some("browsUpSmile".into()), ..options.clone() };
    assert_eq!(preview::recipe_sheet(&plan, &one).unwrap().dimensions(), (5 * 64, row));
    let unknown = SheetOptions { only_target: Some("browsUp".into()), ..options.clone() };
    let err = preview::recipe_sheet(&plan, &unknown).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Usage);
    assert!(err.fix().unwrap().contains("rightBrowUpSmile, browsUpSmile"), "{err}");
    for bad in [SheetOptions { size: 0, ..options.clone() }, SheetOptions { views: Vec::new(), ..options.clone() }] {
        assert_eq!(preview::recipe_sheet(&plan, &bad).unwrap_err().kind(), ErrorKind::Usage);
    }
}

#[test]
fn a_target_sheet_shows_the_difference_on_a_scale() {
    let asset = head();
    let size = 96;
    let options = SheetOptions { size, ..SheetOptions::default() };
    let sheet = preview::target_sheet(&asset, "jawOpen", &options).unwrap();
    let layout = sheet_layout(size);
    assert_eq!(sheet.dimensions(), (3 * size, layout.header_height + layout.title_height + 2 * size));
    // The jaw moves most: the difference panel (column 2) has red, the neutral panel none.
    let red = |p: &image::Rgba<u8>| {
        let [r, g, b, _] = p.0.map(i32::from);
        r > g + 80 && r > b + 60
    };
    let panels_top = layout.header_height + layout.title_height;
    assert!(count(&sheet, 2 * size, panels_top, size, size, red) > 20);
    assert_eq!(count(&sheet, 0, panels_top, size, size, red), 0);
    // The scale bar in the title band runs from grey through blue to red.
    assert!(count(&sheet, 2 * size, layout.header_height, size, layout.title_height, red) > 0);
    assert!(count(&sheet, 2 * size, layout.header_height, size, layout.title_height, is_blue) > 0);
    // "#0" names the same target.
    assert_eq!(preview::target_sheet(&asset, "#0", &options).unwrap().as_raw(), sheet.as_raw());
    let err = preview::target_sheet(&asset, "jawOpn", &options).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Usage);
    assert!(err.fix().unwrap().contains("did you mean `jawOpen`"), "{err}");
}

/// The example sheets in docs/images: which recipe, on the 10k head, at 256 px a panel
/// with the hard-mask column.
const DOCS_IMAGES: [(&str, &str); 3] =
    [("scream.png", "scream.yaml"), ("brows_and_mouth.png", "brows_and_mouth.yaml"), ("blend.png", "blend.yaml")];

fn docs_sheet(asset: &Asset, recipe: &str) -> image::RgbaImage {
    let plan = plan_sample(asset, recipe);
    let options = SheetOptions { size: 256, hard_mask: true, ..SheetOptions::default() };
    preview::recipe_sheet(&plan, &options).unwrap()
}

/// Writes an opaque sheet as 8-bit RGB at the best compression, to keep the committed
/// files small (it decodes to the same RGBA pixels).
fn save_small_png(image: &image::RgbaImage, path: &Path) {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    assert!(image.pixels().all(|p| p.0[3] == 255), "sheets are opaque");
    let rgb = image::DynamicImage::ImageRgba8(image.clone()).to_rgb8();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    rgb.write_with_encoder(PngEncoder::new_with_quality(file, CompressionType::Best, FilterType::Adaptive)).unwrap();
}

/// With `MORPHMIX_BLESS=1` writes the sheets; otherwise checks that the committed ones
/// decode to exactly the pixels rendered now. Pixels, not file bytes, are compared, so
/// a change in the PNG encoder's compression does not fail the test; any change of a
/// rendered pixel does (which makes this a determinism test across machines too).
#[test]
fn docs_images_match_a_fresh_render() {
    let asset = head();
    let bless = std::env::var_os("MORPHMIX_BLESS").is_some_and(|v| v == "1");
    let dir = root().join("docs/images");
    for (file, recipe) in DOCS_IMAGES {
        let fresh = docs_sheet(&asset, recipe);
        let path = dir.join(file);
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            save_small_png(&fresh, &path);
        }
        let committed = image::open(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (write it with MORPHMIX_BLESS=1)", path.display()))
            .to_rgba8();
        if committed.as_raw() != fresh.as_raw() {
            let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(file);
            fresh.save(&out).unwrap();
            panic!(
                "{} differs from a fresh render ({}×{} vs {}×{}); the fresh one is at {}. If the change is intended, \
                 rerun with MORPHMIX_BLESS=1",
                path.display(),
                committed.width(),
                committed.height(),
                fresh.width(),
                fresh.height(),
                out.display()
            );
        }
        let bytes = std::fs::metadata(&path).unwrap().len();
        assert!(bytes < 1 << 20, "{} is {bytes} bytes; keep docs images under 1 MB", path.display());
    }
}

#[test]
fn framing_the_head_keeps_it_inside_the_margin() {
    let asset = head();
    let model = MeshModel::build(&asset, 0, &mut Vec::new()).unwrap();
    let points: Vec<Vec3> = model.primitives().iter().flat_map(|p| p.positions.iter().copied()).collect();
    let (lo, hi) = points.iter().fold((points[0], points[0]), |(a, b), &p| (a.min(p), b.max(p)));
    let size = 300.0;
    let margin = render::DEFAULT_MARGIN * size;
    for view in [View::Front, View::ThreeQuarter, View::Left, View::Top, View::Back] {
        for projection in [Projection::default(), Projection::Orthographic] {
            let camera = render::frame(lo, hi, view, projection, 1.0);
            for &p in &points {
                let [x, y] = camera.to_pixel(p, 300, 300).unwrap();
                assert!((margin - 1e-3..=size - margin + 1e-3).contains(&x), "{view} {projection:?}: x = {x}");
                assert!((margin - 1e-3..=size - margin + 1e-3).contains(&y), "{view} {projection:?}: y = {y}");
            }
        }
    }
}

#[test]
fn the_front_of_a_vrm_0_avatar_is_its_face() {
    // VRM 0.x avatars face −Z: tagged as one, the head's "front" is what the untagged
    // head's "back" shows, pixel for pixel.
    let plain = head();
    let mut tagged = head();
    tagged.json_mut()["extensions"] = serde_json::json!({"VRM": {"specVersion": "0.0"}});
    let views = |v: View| SheetOptions { size: 96, views: vec![v], ..SheetOptions::default() };
    let front = preview::target_sheet(&tagged, "jawOpen", &views(View::Front)).unwrap_or_else(|e| panic!("{e}"));
    let back = preview::target_sheet(&plain, "jawOpen", &views(View::Back)).unwrap_or_else(|e| panic!("{e}"));
    let plain_front = preview::target_sheet(&plain, "jawOpen", &views(View::Front)).unwrap_or_else(|e| panic!("{e}"));
    let panels = |img: &image::RgbaImage| {
        let top = sheet_layout(96).header_height + sheet_layout(96).title_height;
        // The panels without the view's label in their corner.
        image::imageops::crop_imm(img, 0, top + 16, img.width(), 80).to_image()
    };
    assert!(panels(&front) == panels(&back), "the tagged head's front is the plain head's back");
    assert!(panels(&front) != panels(&plain_front), "the front view turned");
    // The same through a recipe's plan.
    let mut recipe_views = views(View::Front);
    recipe_views.only_target = Some("scream".into());
    let sheet = |asset: &Asset, options: &SheetOptions| {
        preview::recipe_sheet(&plan_sample(asset, "scream.yaml"), options).unwrap_or_else(|e| panic!("{e}"))
    };
    let mut back_views = views(View::Back);
    back_views.only_target = Some("scream".into());
    assert!(panels(&sheet(&tagged, &recipe_views)) == panels(&sheet(&plain, &back_views)));
}
