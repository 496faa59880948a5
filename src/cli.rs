//! Command-line flags and their translation into library calls.
//!
//! clap's types stay here; the library sees only its own request types.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::write::SparseMode;
use morphmix::{inspect, io, Error, ErrorKind, Result};

/// Composite glTF 2.0 morph targets from recipes, with the paper's automatic falloff.
///
/// morphmix reads a .gltf, .glb or .vrm with morph targets (blend shapes), and writes
/// it back losslessly with new targets that mix existing ones region by region.
#[derive(Debug, Parser)]
#[command(name = "morphmix", version, about, long_about = None, after_help = "Examples:\n  morphmix inspect samples/head_10k.glb\n  morphmix copy in.gltf out.glb\n\nRun `morphmix <command> --help` for each command's options.")]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Show meshes, primitives, welded nodes, targets, D and σ(τ), animations on
    /// weights, and VRM expressions.
    #[command(
        after_help = "Example:\n  morphmix inspect samples/head_10k.glb --json | jq '.meshes[0].targets[].name'"
    )]
    Inspect {
        /// The asset (.gltf, .glb or .vrm).
        file: PathBuf,
        /// Print the report as JSON instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        load: LoadFlags,
    },
    /// Load and save with no edit: converts .gltf ↔ .glb (by OUT's extension) and
    /// embeds or copies every resource so OUT stands alone.
    #[command(
        after_help = "Examples:\n  morphmix copy scene.gltf scene.glb\n  morphmix copy avatar.vrm out/avatar.gltf"
    )]
    Copy {
        /// The input asset.
        input: PathBuf,
        /// The output: .glb/.vrm for binary glTF, .gltf for JSON with a .bin beside it.
        output: PathBuf,
        #[command(flatten)]
        load: LoadFlags,
        /// Allow OUT to be the input file itself.
        #[arg(long)]
        in_place: bool,
    },
    /// Build the recipe's new targets into the asset and write it to OUT.
    #[command(
        after_help = "Examples:\n  morphmix build samples/scream.yaml -i samples/head_10k.glb -o out/head.glb\n  morphmix build recipe.yaml -i face.vrm -o face.vrm --in-place --replace"
    )]
    Build {
        /// The recipe (YAML or JSON).
        recipe: PathBuf,
        /// The asset to read.
        #[arg(short, long)]
        input: PathBuf,
        /// Where to write (.glb/.vrm or .gltf).
        #[arg(short, long)]
        output: PathBuf,
        /// Overwrite targets whose names already exist.
        #[arg(long)]
        replace: bool,
        /// Store new targets as sparse accessors: auto (where smaller), always, never.
        #[arg(long, value_enum, default_value = "auto")]
        sparse: SparseFlag,
        /// Also write each region's weights as a _MASK_<TARGET>_<REGION> float attribute.
        #[arg(long)]
        emit_weights: bool,
        /// Allow OUT to be the input file itself.
        #[arg(long)]
        in_place: bool,
        /// Print the per-region report as JSON on stdout.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        load: LoadFlags,
    },
    /// Check a recipe against an asset: per region the selected and border vertices,
    /// Nr min/median/max, affected vertices and E_T (eq. 2). Writes nothing.
    #[command(after_help = "Example:\n  morphmix check samples/scream.yaml -i samples/head_10k.glb")]
    Check {
        /// The recipe (YAML or JSON).
        recipe: PathBuf,
        /// The asset to check against.
        #[arg(short, long)]
        input: PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        load: LoadFlags,
    },
    /// Print the recipe's JSON Schema (for editors and validation).
    #[command(after_help = "Example:\n  morphmix schema > schema/recipe.schema.json")]
    Schema,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum SparseFlag {
    /// Sparse where that is smaller.
    Auto,
    /// Always sparse.
    Always,
    /// Always dense (for engines without sparse morph targets).
    Never,
}

#[derive(Debug, clap::Args)]
struct LoadFlags {
    /// Allow buffer and image URIs outside the asset's folder (absolute or `..`).
    #[arg(long)]
    allow_outside_uris: bool,
}

impl LoadFlags {
    fn options(&self) -> LoadOptions {
        LoadOptions { allow_outside_uris: self.allow_outside_uris }
    }
}

/// Runs one command.
pub fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Inspect { file, json, load } => {
            let asset = Asset::load(&file, &load.options())?;
            let report = inspect::inspect(&asset).map_err(|e| e.in_file(&file))?;
            if json {
                let text =
                    serde_json::to_string_pretty(&report).map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
                print_out(&format!("{text}\n"))
            } else {
                print_out(&inspect::render_text(&report))
            }
        }
        Command::Copy { input, output, load, in_place } => {
            check_output_path(&output)?;
            let asset = Asset::load(&input, &load.options())?;
            for warning in morphmix::mesh::check_meshes(&asset).map_err(|e| e.in_file(&input))? {
                eprintln!("warning: {warning}");
            }
            gltf::save(&asset, &output, &SaveOptions { overwrite_input: in_place })
        }
        Command::Build { recipe, input, output, replace, sparse, emit_weights, in_place, json, load } => {
            check_output_path(&output)?;
            let (mut asset, parsed, textures) = run_recipe(&recipe, &input, &load)?;
            let name = recipe.to_string_lossy();
            let options = BuildOptions {
                sparse: match sparse {
                    SparseFlag::Auto => SparseMode::Auto,
                    SparseFlag::Always => SparseMode::Always,
                    SparseFlag::Never => SparseMode::Never,
                },
                replace,
                emit_weights,
            };
            let report = build::build(&mut asset, RecipeSource { recipe: &parsed, name: &name }, &textures, &options)
                .map_err(|e| e.in_file(&input))?;
            gltf::save(&asset, &output, &SaveOptions { overwrite_input: in_place })?;
            if json {
                print_report(&report, true)
            } else {
                for t in &report.targets {
                    eprintln!("added target {:?} to mesh {} ({} regions)", t.name, t.mesh, t.regions.len());
                }
                for w in report
                    .warnings
                    .iter()
                    .chain(report.targets.iter().flat_map(|t| t.regions.iter().flat_map(|r| &r.warnings)))
                {
                    eprintln!("warning: {w}");
                }
                Ok(())
            }
        }
        Command::Check { recipe, input, json, load } => {
            let (asset, parsed, textures) = run_recipe(&recipe, &input, &load)?;
            let name = recipe.to_string_lossy();
            let plan = build::plan(&asset, RecipeSource { recipe: &parsed, name: &name }, &textures)
                .map_err(|e| e.in_file(&input))?;
            print_report(&plan.report, json)
        }
        Command::Schema => {
            let text = serde_json::to_string_pretty(&morphmix::recipe::recipe_schema())
                .map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
            print_out(&format!("{text}\n"))
        }
    }
}

fn run_recipe(
    recipe_path: &Path,
    input: &Path,
    load: &LoadFlags,
) -> Result<(Asset, morphmix::recipe::Recipe, morphmix::select::Textures)> {
    let recipe = io::read_recipe(recipe_path)?;
    let textures = io::load_textures(&recipe, recipe_path.parent().unwrap_or(Path::new(".")))?;
    let asset = Asset::load(input, &load.options())?;
    Ok((asset, recipe, textures))
}

fn print_report(report: &build::BuildReport, json: bool) -> Result<()> {
    if json {
        let text = serde_json::to_string_pretty(report).map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
        return print_out(&format!("{text}\n"));
    }
    let mut s = String::new();
    for t in &report.targets {
        s.push_str(&format!(
            "target {:?} on mesh {}{} (base {}, D = {}, σ = {})\n",
            t.name,
            t.mesh,
            t.mesh_name.as_ref().map(|n| format!(" {n:?}")).unwrap_or_default(),
            t.base,
            t.diameter,
            t.sigma
        ));
        for r in &t.regions {
            s.push_str(&format!(
                "  region {:<14} → {:<16} selected {:>6}  border {:>5}  Nr {}/{}/{}  affected {:>6}  lowered {:>5}  E_T {:.6} (unrefined {:.6})\n",
                r.region, r.target, r.selected, r.border, r.rings_min, r.rings_median, r.rings_max, r.affected, r.lowered, r.energy, r.energy_unrefined
            ));
            for w in &r.warnings {
                s.push_str(&format!("    warning: {w}\n"));
            }
        }
    }
    for w in &report.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    print_out(&s)
}

fn check_output_path(output: &Path) -> Result<()> {
    if output.is_dir() {
        return Err(Error::new(ErrorKind::Usage, format!("{} is a folder", output.display()))
            .hint("give a file name ending in .glb, .vrm or .gltf"));
    }
    Ok(())
}

fn print_out(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        // A closed pipe (`| head`) is not a failure of ours.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Error::io(Path::new("<stdout>"), "write", e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Args::command().debug_assert();
    }
}
