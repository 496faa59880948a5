//! `preview` of a character of several meshes: one row per target name with every mesh
//! placed where the scene puts it (a skinned head by its joints, the teeth by their
//! node), in one frame, so the teeth show inside the mouth rather than alone; a split of
//! the character gets one row too. One mesh still renders alone, in mesh space.

use morphmix::build::{self, Plan, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::preview::{self, sheet_layout, SheetOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::render::View;
use morphmix::select::{Placement, Textures};

use crate::common::assets::{self, args};
use crate::common::fixtures;

/// Scene-space boxes: `lips` around the head's mouth (its plane at z = 0.1), `teeth` in
/// front of it (the teeth at z = 0.105). Each selects nothing on the other mesh.
const RECIPE: &str = "version: 1
mesh: [Head, Teeth]
regions:
  lips: { box: { min: [-0.05, 1.41, 0.09], max: [0.05, 1.48, 0.101], space: scene } }
  teeth: { box: { min: [-0.05, 1.41, 0.102], max: [0.05, 1.48, 0.11], space: scene } }
targets:
  - { name: jawOnly, regions: [ { region: lips, target: jawOpen }, { region: teeth, target: jawOpen } ] }
  - { name: smileOnly, regions: [ { region: lips, target: mouthSmileLeft }, { region: teeth, target: mouthSmileLeft } ] }
";

fn plan_of(asset: &Asset, recipe: &str) -> Plan {
    let recipe = parse_recipe(recipe, Format::Yaml, "character.yaml").unwrap_or_else(|e| panic!("{e}"));
    build::plan(asset, RecipeSource { recipe: &recipe, name: "character.yaml" }, &Textures::new())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn character() -> Asset {
    load_glb(&fixtures::placed_character_glb())
}

fn load_glb(bytes: &[u8]) -> Asset {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("character.glb");
    std::fs::write(&path, bytes).unwrap();
    Asset::load(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The smallest box (x0, y0, x1, y1) holding the pixels that pass `test`, and how many.
fn pixel_box(image: &image::RgbaImage, test: impl Fn([i32; 3]) -> bool) -> Option<([u32; 4], usize)> {
    let mut found: Option<[u32; 4]> = None;
    let mut n = 0;
    for (x, y, p) in image.enumerate_pixels() {
        if test([0, 1, 2].map(|i| i32::from(p.0[i]))) {
            n += 1;
            let b = found.get_or_insert([x, y, x, y]);
            *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    found.map(|b| (b, n))
}

/// Region 1's colour (`REGION_COLORS[0]`, the selection blue) and region 2's (orange).
fn blue([r, g, b]: [i32; 3]) -> bool {
    b > r + 60 && b > g + 40
}

fn orange([r, g, b]: [i32; 3]) -> bool {
    r > g + 40 && g > b + 40
}

#[test]
fn the_plan_places_a_skinned_head_by_its_joints_and_the_teeth_by_their_node() {
    let asset = character();
    let plan = plan_of(&asset, RECIPE);
    // glTF ignores the head node's scale of 0.5 for a skinned mesh: the joint alone
    // moves it, by (0, 1.5, 0.1).
    let head = plan.placement(0).expect("the head is planned");
    assert!(matches!(head, Placement::Skinned(_)), "{head:?}");
    let p = head.place(0, glam::Vec3::new(0.1, -0.1, 0.0));
    assert!(p.distance(glam::Vec3::new(0.1, 1.4, 0.1)) < 1e-6, "{p}");
    let teeth = plan.placement(1).expect("the teeth are planned");
    let p = teeth.place(0, glam::Vec3::ZERO);
    assert!(p.distance(glam::Vec3::new(0.0, 1.445, 0.105)) < 1e-6, "{teeth:?}");
}

#[test]
fn a_skinned_head_meets_its_teeth_in_the_characters_face_where_the_scene_puts_it() {
    // The character's face (frame, unit, set-wide thresholds) is measured in scene
    // space: skinned to its joint or placed by its node at the same place, the head
    // must give the same regions on both meshes.
    let recipe = "version: 1
mesh: [Head, Teeth]
regions:
  chin: { sphere: { center: [0, -0.6, 0], radius: 0.5, space: face } }
targets:
  - { name: chinDown, regions: [ { region: chin, target: jawOpen } ] }
  - { name: jawOnly, regions: [ { region: { preset: jaw }, target: jawOpen } ] }
";
    let skinned = plan_of(&character(), recipe);
    let unskinned = plan_of(&load_glb(&fixtures::placed_character_unskinned_glb()), recipe);
    let selected = |plan: &Plan| -> Vec<(String, usize)> {
        plan.report.targets.iter().map(|t| (t.mesh_label(), t.regions[0].selected)).collect()
    };
    let (a, b) = (selected(&skinned), selected(&unskinned));
    assert_eq!(a, b);
    assert!(a.iter().all(|(_, n)| *n > 0), "every region selects on both meshes: {a:?}");
}

#[test]
fn the_teeth_show_inside_the_mouth_in_one_row_per_target() {
    let asset = character();
    let plan = plan_of(&asset, RECIPE);
    let size = 160;
    let options = SheetOptions { size, views: vec![View::Front], regions: true, ..SheetOptions::default() };
    let sheet = preview::recipe_sheet(&plan, &options).unwrap();
    let layout = sheet_layout(size);
    let row = layout.header_height + layout.title_height + size;
    // Two targets on two meshes: two rows (not four), each of base, lips, teeth, result,
    // weights and regions.
    assert_eq!(sheet.dimensions(), (6 * size, 2 * row));
    let top = layout.header_height + layout.title_height;
    let regions = image::imageops::crop_imm(&sheet, 5 * size, top, size, size).to_image();
    let (_, n_lips) = pixel_box(&regions, blue).expect("the lips region shows in blue");
    let (teeth, n_teeth) = pixel_box(&regions, orange).expect("the teeth region shows in orange");
    assert!(n_lips > 200 && n_teeth > 50, "{n_lips} blue, {n_teeth} orange pixels");
    // Every mesh pixel (not the white background or the grey column rules): the head,
    // with the teeth in front of it.
    let (face, _) = pixel_box(&regions, |p| p.into_iter().min().unwrap() < 200).unwrap();
    assert!(face[2] - face[0] > size * 3 / 4, "the camera fits the character, not the teeth: {face:?}");
    // Where the teeth are on the face, as fractions of its box from its top-left
    // corner: centred across, 0.045–0.07 below the centre of a 0.2 high face, so their
    // centre at (0.1 + 0.0575) / 0.2 = 0.79 from the top, 0.3 wide and 0.15 high.
    let across = |x: u32| (x - face[0]) as f32 / (face[2] - face[0]) as f32;
    let down = |y: u32| (y - face[1]) as f32 / (face[3] - face[1]) as f32;
    let centre = [(across(teeth[0]) + across(teeth[2])) / 2.0, (down(teeth[1]) + down(teeth[3])) / 2.0];
    let extent = [across(teeth[2]) - across(teeth[0]), down(teeth[3]) - down(teeth[1])];
    assert!((centre[0] - 0.5).abs() < 0.03 && (centre[1] - 0.79).abs() < 0.04, "teeth at {centre:?} on {face:?}");
    assert!((extent[0] - 0.3).abs() < 0.05 && (extent[1] - 0.15).abs() < 0.05, "teeth {extent:?} of the face");
}

#[test]
fn the_cli_draws_the_character_in_one_frame_and_splits_it_in_one_row() {
    let dir = tempfile::tempdir().unwrap();
    let character = dir.path().join("character.glb");
    std::fs::write(&character, fixtures::placed_character_glb()).unwrap();
    let recipe = dir.path().join("character.yaml");
    std::fs::write(&recipe, format!("{RECIPE}splits:\n  - {{ targets: [jawOpen], width: 0.2 }}\n")).unwrap();
    let out = dir.path().join("sheet.png");
    assets::morphmix_ok(args!["preview", recipe, "-i", character, "-o", out, "--size", "64", "--views", "front"]);
    let sheet = image::open(&out).unwrap().to_rgba8();
    let layout = sheet_layout(64);
    let row = layout.header_height + layout.title_height + 64;
    // Two targets and one split, each one row for both meshes; the split row is the
    // widest (original, left + right, each half, difference, weight).
    assert_eq!(sheet.dimensions(), (6 * 64, 3 * row));
}

#[test]
fn one_mesh_of_the_character_renders_alone_in_mesh_space() {
    let asset = character();
    let teeth_only = RECIPE
        .replace("mesh: [Head, Teeth]", "mesh: [Teeth]")
        .replace("{ region: lips, target: jawOpen }, ", "")
        .replace("{ region: lips, target: mouthSmileLeft }, ", "");
    let plan = plan_of(&asset, &teeth_only);
    let size = 128;
    let options = SheetOptions { size, views: vec![View::Front], ..SheetOptions::default() };
    let sheet = preview::recipe_sheet(&plan, &options).unwrap();
    let top = sheet_layout(size).header_height + sheet_layout(size).title_height;
    // The weights column: the teeth alone fill the frame (selected, so blue).
    let weights = image::imageops::crop_imm(&sheet, 3 * size, top, size, size).to_image();
    let (teeth, _) = pixel_box(&weights, blue).expect("the teeth are selected");
    assert!(teeth[2] - teeth[0] > size * 3 / 4, "{teeth:?}");
}
