//! Using morphmix as a library, the way an engine import pipeline or a build tool would:
//! load an asset, parse a recipe, plan the new targets, look at the per-region weights
//! and the report, write the targets, and save.
//!
//! `cargo run --example compose_targets -- samples/head_10k.glb samples/scream.yaml out.glb`

use std::path::PathBuf;

use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(PathBuf::from);
    let (asset_path, recipe_path, out_path) = match (args.next(), args.next(), args.next()) {
        (Some(a), Some(r), Some(o)) => (a, r, o),
        _ => return Err("usage: compose_targets ASSET RECIPE OUT".into()),
    };
    let mut asset = Asset::load(&asset_path, &LoadOptions::default())?;
    let text = std::fs::read_to_string(&recipe_path)?;
    let name = recipe_path.to_string_lossy();
    let recipe = parse_recipe(&text, Format::from_file_name(&name), &name)?;
    let source = RecipeSource { recipe: &recipe, name: &name };

    let plan = build::plan(&asset, source, &Textures::new())?;
    for target in &plan.targets {
        let model = plan.model(target.mesh).ok_or("planned mesh missing")?;
        for region in &target.regions {
            let in_falloff = region.weights.iter().filter(|w| **w > 0.0 && **w < 1.0).count();
            println!("{}/{}: {in_falloff} of {} nodes in the falloff", target.name, region.label, model.n_nodes());
        }
    }
    for t in &plan.report.targets {
        for r in &t.regions {
            println!(
                "{}/{}: border {}, Nr {}..{}, E_T {:.6}",
                t.name, r.region, r.border, r.rings_min, r.rings_max, r.energy
            );
        }
    }
    build::apply(&mut asset, &plan, source, &BuildOptions::default())?;
    gltf::save(&asset, &out_path, &SaveOptions::default())?;
    println!("wrote {}", out_path.display());
    Ok(())
}
