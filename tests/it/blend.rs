//! `blend: add | replace` (docs/method.md §5) on the bundled head: under `add` a region
//! layers its target's own delta on top of the base — exactly base + target inside the
//! selection, the base where its weight is 0, and a falloff sized by that delta — while
//! `replace` (the default) morphs from the base toward the target. With a neutral base
//! the two are the same bytes. `check` warns where `overlap: normalize` scales a region
//! down by a visible amount.

use glam::Vec3;
use morphmix::build::{self, Plan, RecipeSource};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

use crate::common::assets;

const RECIPE: &str = "version: 1
mesh: Head
DEFAULTS
regions:
  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
  corner: { sphere: { center: [0.025, -0.045, 0.08], radius: 0.02 } }
targets:
  - { name: smileReplace, base: jawOpen, regions: [ { region: corner, target: mouthSmileLeft, blend: replace } ] }
  - { name: smileAdd, base: jawOpen, regions: [ { region: corner, target: mouthSmileLeft, blend: add } ] }
  - { name: smileDefault, base: jawOpen, regions: [ { region: corner, target: mouthSmileLeft } ] }
  - { name: neutralAdd, regions: [ { region: corner, target: mouthSmileLeft, blend: add } ] }
  - { name: neutralReplace, regions: [ { region: corner, target: mouthSmileLeft } ] }
  - { name: averaged, regions: [ { region: mouth, target: jawOpen }, { region: corner, target: mouthSmileLeft } ] }
";

fn plan(asset: &Asset, defaults: &str) -> Plan {
    let text = RECIPE.replace("DEFAULTS", defaults);
    let recipe = parse_recipe(&text, Format::Yaml, "blend.yaml").unwrap();
    build::plan(asset, RecipeSource { recipe: &recipe, name: "blend.yaml" }, &Textures::new()).unwrap()
}

fn head() -> Asset {
    Asset::load(&assets::root().join("samples/head_10k.glb"), &LoadOptions::default()).unwrap()
}

#[test]
fn add_layers_the_target_on_the_base_and_replace_morphs_toward_it() {
    let asset = head();
    let plan = plan(&asset, "");
    let model = plan.model(0).unwrap();
    let (jaw, smile) = (model.find_target("jawOpen").unwrap(), model.find_target("mouthSmileLeft").unwrap());
    let target = |name: &str| plan.targets.iter().find(|t| t.name == name).unwrap();
    let (replace, add) = (target("smileReplace"), target("smileAdd"));
    let (mut inside, mut outside) = (0, 0);
    for (p, prim) in model.primitives().iter().enumerate() {
        let delta = |t: usize, v: usize| prim.targets[t].position.as_ref().map_or(Vec3::ZERO, |d| d[v]);
        let nodes = &model.node_of_vertex()[p];
        for (v, &node) in nodes.iter().enumerate() {
            let node = node as usize;
            let (w_replace, w_add) = (replace.regions[0].weights[node], add.regions[0].weights[node]);
            if w_add == 1.0 {
                // The selection: base + target under add, the target under replace.
                assert_eq!(add.deltas[p].position[v], delta(jaw, v) + delta(smile, v), "vertex {p}/{v}");
                assert_eq!(replace.deltas[p].position[v], delta(smile, v), "vertex {p}/{v}");
                inside += 1;
            }
            if w_add == 0.0 && w_replace == 0.0 {
                assert_eq!(add.deltas[p].position[v], delta(jaw, v), "vertex {p}/{v}");
                assert_eq!(replace.deltas[p].position[v], delta(jaw, v), "vertex {p}/{v}");
                outside += 1;
            }
        }
    }
    assert!(inside > 20 && outside > 1000, "{inside} inside, {outside} outside");

    // Eq. 6's d is the smile's own delta under add, the whole jaw opening under replace:
    // replace's rings flood the lower face, add's stay near the corner.
    let report = |name: &str| &plan.report.targets.iter().find(|t| t.name == name).unwrap().regions[0];
    assert!(report("smileAdd").rings_max * 3 < report("smileReplace").rings_max);
    assert!(report("smileAdd").energy * 100.0 < report("smileReplace").energy);
    // replace is the default.
    assert_eq!(target("smileDefault").deltas, replace.deltas);
    // From neutral, add and replace are the same bytes.
    assert_eq!(target("neutralAdd").deltas, target("neutralReplace").deltas);
    assert_eq!(target("neutralAdd").regions[0].weights, target("neutralReplace").regions[0].weights);

    // `defaults.blend` applies to uses that set none.
    let plan = plan_defaults_add(&asset);
    let t = plan.targets.iter().find(|t| t.name == "smileDefault").unwrap();
    assert_eq!(t.deltas, add.deltas);
}

fn plan_defaults_add(asset: &Asset) -> Plan {
    plan(asset, "defaults: { blend: add }")
}

#[test]
fn check_warns_where_normalize_scales_a_moving_region_down() {
    let asset = head();
    let warned = |plan: &Plan, name: &str| -> Vec<String> {
        let t = plan.report.targets.iter().find(|t| t.name == name).unwrap();
        t.regions.iter().flat_map(|r| &r.warnings).map(|w| w.to_string()).collect()
    };
    let plan = plan(&asset, "");
    let warnings = warned(&plan, "averaged");
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings[0].contains("averaged/mouth") && warnings[0].contains("blend: add"), "{warnings:?}");
    // One region alone, or the raw sum, scales nothing.
    assert!(warned(&plan, "smileAdd").is_empty());
    let raw = self::plan(&asset, "defaults: { overlap: add }");
    assert!(warned(&raw, "averaged").is_empty());
}
