//! `preview --show displacement`: a column beside the weights that colours how far each
//! vertex of the result moves from the base (what actually moves, w·|δ| for a lone
//! region), on the difference scale from grey through blue to red.

use morphmix::build::{self, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::preview::{self, sheet_layout, SheetOptions};
use morphmix::select::Textures;

use crate::common::assets::{self, args};

fn red(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0.map(i32::from);
    r > g + 80 && r > b + 60
}

#[test]
fn displacement_column_shows_what_moves() {
    let root = assets::root();
    let asset = Asset::load(&root.join("samples/head_10k.glb"), &LoadOptions::default()).unwrap();
    let recipe = morphmix::io::read_recipe(&root.join("samples/scream.yaml")).unwrap();
    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: "scream.yaml" }, &Textures::new()).unwrap();
    let size = 128;
    let plain = preview::recipe_sheet(&plan, &SheetOptions { size, ..SheetOptions::default() }).unwrap();
    let shown =
        preview::recipe_sheet(&plan, &SheetOptions { size, displacement: true, ..SheetOptions::default() }).unwrap();
    // base, disgust, result, weights, then the new column.
    assert_eq!((plain.width(), shown.width()), (4 * size, 5 * size));
    assert_eq!(plain.height(), shown.height());
    let layout = sheet_layout(size);
    let top = layout.header_height + layout.title_height;
    let count = |x: u32| {
        image::imageops::crop_imm(&shown, x, top, size, 2 * size).to_image().pixels().filter(|p| red(p)).count()
    };
    assert!(count(4 * size) > 10, "the mouth moves most: red in the new column");
    assert_eq!(count(3 * size), 0, "no red in the weights column");
    // The first four columns are unchanged.
    let left = image::imageops::crop_imm(&shown, 0, 0, 4 * size, shown.height()).to_image();
    assert_eq!(left.as_raw(), plain.as_raw());
}

#[test]
fn the_cli_takes_show_displacement() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sheet.png");
    let root = assets::root();
    let (recipe, head) = (root.join("samples/scream.yaml"), root.join("samples/head_10k.glb"));
    assets::morphmix_ok(args!["preview", recipe, "-i", head, "-o", out, "--size", "64", "--show", "displacement"]);
    assert_eq!(image::open(&out).unwrap().width(), 5 * 64);
    let bad = assets::morphmix(args!["preview", recipe, "-i", head, "-o", out, "--show", "bogus"]);
    assert_eq!(bad.status.code(), Some(2), "{}", String::from_utf8_lossy(&bad.stderr));
}
