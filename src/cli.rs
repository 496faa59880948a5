//! Command-line flags and their translation into library calls.
//!
//! clap's types stay here; the library sees only its own request types.

use std::io::{IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::preview::{self, SheetOptions};
use morphmix::write::SparseMode;
use morphmix::{batch, inspect, io, Error, ErrorKind, Result};

/// Composite glTF 2.0 morph targets from recipes, with the paper's automatic falloff.
///
/// morphmix reads a .gltf, .glb or .vrm with morph targets (blend shapes), and writes
/// it back losslessly with new targets that mix existing ones region by region.
#[derive(Debug, Parser)]
#[command(name = "morphmix", version, about, long_about = None, after_help = "Typical session:\n  morphmix inspect samples/head_10k.glb                              # what targets are there\n  morphmix check samples/scream.yaml -i samples/head_10k.glb         # what the falloff will do\n  morphmix build samples/scream.yaml -i samples/head_10k.glb -o scream.glb\n  morphmix preview samples/scream.yaml -i samples/head_10k.glb -o scream.png\n\nRecipes are described in docs/recipe.md; `morphmix schema` prints their JSON Schema.\nRun `morphmix <command> --help` for each command's options. Exit codes: 0 ok, 1 failed, 2 usage.")]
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
    },
    /// Run many builds from a manifest, in parallel; prints a JSON summary, exits 1 if
    /// any job failed (the others still run).
    #[command(
        after_help = "Manifest (YAML or JSON, paths relative to it):\n  jobs:\n    - { asset: heads/anna.glb, recipe: face.yaml, output: out/anna.glb }\n    - { assets: \"heads/*.vrm\", recipe: face.yaml, output: \"out/{stem}.vrm\" }\n\nThe same inputs give the same bytes, so a build system (Bazel, Buck2, …) can cache\neach job as a hermetic action."
    )]
    Batch {
        /// The manifest.
        manifest: PathBuf,
        /// Overwrite targets whose names already exist.
        #[arg(long)]
        replace: bool,
        /// Store new targets as sparse accessors: auto (where smaller), always, never.
        #[arg(long, value_enum, default_value = "auto")]
        sparse: SparseFlag,
        /// Also write each region's weights as _MASK_ attributes.
        #[arg(long)]
        emit_weights: bool,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Write only the recipe's masks (vertex attributes and UV-space textures), no new
    /// target: the asset goes to OUT, non-embedded textures beside it.
    #[command(
        after_help = "Example:\n  morphmix mask samples/brows_and_mouth.yaml -i samples/head_10k.glb -o out/head.glb\n  (writes out/head.glb and out/masks/face.png)"
    )]
    Mask {
        /// The recipe (YAML or JSON) whose `masks:` entries to write.
        recipe: PathBuf,
        /// The asset to read.
        #[arg(short, long)]
        input: PathBuf,
        /// Where to write the asset (.glb/.vrm or .gltf); texture paths are relative to it.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write every region's weights as float attributes.
        #[arg(long)]
        emit_weights: bool,
        /// Allow OUT to be the input file itself.
        #[arg(long)]
        in_place: bool,
    },
    /// Render a contact sheet: per recipe target the base, each region's target, the
    /// result and the weight heat map (blue selection fading to grey), from several
    /// views. With an asset instead of a recipe and `--target`, one existing target and
    /// a difference heat map.
    #[command(
        after_help = "Examples:\n  morphmix preview samples/scream.yaml -i samples/head_10k.glb -o scream.png\n  morphmix preview samples/head_10k.glb --target jawOpen -o jaw.png\n  morphmix preview recipe.yaml -i face.glb -o sheet.png --size 1024 --views front,left --hard-mask"
    )]
    Preview {
        /// A recipe (with -i ASSET), or an asset (with --target NAME).
        file: PathBuf,
        /// The asset the recipe applies to.
        #[arg(short, long)]
        input: Option<PathBuf>,
        /// The PNG to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Pixels per panel side.
        #[arg(long, default_value_t = 512)]
        size: u32,
        /// Views, comma-separated: front, three-quarter, left, right, back, top.
        #[arg(long, value_delimiter = ',', default_value = "front,three-quarter")]
        views: Vec<morphmix::render::View>,
        /// Only this recipe target, or (for an asset) the existing target to show.
        #[arg(long)]
        target: Option<String>,
        /// Add a column with the raw selection applied without falloff.
        #[arg(long)]
        hard_mask: bool,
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

impl From<SparseFlag> for SparseMode {
    fn from(flag: SparseFlag) -> Self {
        match flag {
            SparseFlag::Auto => SparseMode::Auto,
            SparseFlag::Always => SparseMode::Always,
            SparseFlag::Never => SparseMode::Never,
        }
    }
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
        Command::Build { recipe, input, output, replace, sparse, emit_weights, in_place, json } => {
            check_output_path(&output)?;
            let options = BuildOptions { sparse: sparse.into(), replace, emit_weights, masks_only: false };
            let report =
                build::build_file(&recipe, &input, &output, &options, &SaveOptions { overwrite_input: in_place })?;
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
        Command::Batch { manifest, replace, sparse, emit_weights, threads } => {
            if let Some(n) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global()
                    .map_err(|e| Error::new(ErrorKind::Usage, e.to_string()))?;
            }
            let jobs = batch::read_manifest(&manifest)?;
            let options = BuildOptions { sparse: sparse.into(), replace, emit_weights, masks_only: false };
            let bar = if std::io::stderr().is_terminal() {
                let bar = indicatif::ProgressBar::new(jobs.len() as u64);
                bar.set_style(
                    indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                Some(bar)
            } else {
                None
            };
            let outcomes = batch::run(&jobs, &options, &SaveOptions::default(), &|o| {
                if let Some(bar) = &bar {
                    bar.inc(1);
                    bar.set_message(o.job.output.display().to_string());
                }
                if let Some(e) = &o.error {
                    let line = format!("error: {e}");
                    match &bar {
                        Some(bar) => bar.println(line),
                        None => eprintln!("{line}"),
                    }
                }
            });
            if let Some(bar) = bar {
                bar.finish_and_clear();
            }
            let failed = outcomes.iter().filter(|o| !o.ok).count();
            let summary = serde_json::json!({ "jobs": outcomes.len(), "failed": failed, "outcomes": outcomes });
            let text =
                serde_json::to_string_pretty(&summary).map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
            print_out(&format!("{text}\n"))?;
            if failed > 0 {
                return Err(Error::new(ErrorKind::Usage, format!("{failed} of {} jobs failed", outcomes.len())));
            }
            Ok(())
        }
        Command::Preview { file, input, output, size, views, target, hard_mask } => {
            check_output_path(&output)?;
            let sheet_options = |only_target| SheetOptions {
                size,
                views: views.clone(),
                only_target,
                hard_mask,
                ..SheetOptions::default()
            };
            let image = match input {
                Some(asset_path) => {
                    let (asset, recipe, textures) =
                        run_recipe(&file, &asset_path, &LoadFlags { allow_outside_uris: false })?;
                    let name = file.to_string_lossy();
                    let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: &name }, &textures)
                        .map_err(|e| e.in_file(&asset_path))?;
                    preview::recipe_sheet(&recipe, &plan, &sheet_options(target))?
                }
                None => {
                    let Some(target) = target else {
                        return Err(Error::new(ErrorKind::Usage, "preview of an asset needs --target NAME")
                            .hint("or give a recipe with -i ASSET"));
                    };
                    let asset = Asset::load(&file, &LoadOptions::default())?;
                    preview::target_sheet(&asset, &target, &sheet_options(None)).map_err(|e| e.in_file(&file))?
                }
            };
            let png = preview::encode_png(&image)?;
            gltf::write_file_atomically(&output, &png)
        }
        Command::Mask { recipe, input, output, emit_weights, in_place } => {
            check_output_path(&output)?;
            let options = BuildOptions { emit_weights, masks_only: true, ..Default::default() };
            let report =
                build::build_file(&recipe, &input, &output, &options, &SaveOptions { overwrite_input: in_place })?;
            for w in &report.warnings {
                eprintln!("warning: {w}");
            }
            Ok(())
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
