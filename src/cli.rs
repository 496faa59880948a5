//! Command-line flags and their translation into library calls.
//!
//! clap's types stay here; the library sees only its own request types.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::{inspect, Error, ErrorKind, Result};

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
    #[command(after_help = "Example:\n  morphmix inspect samples/head_10k.glb --json | jq '.meshes[0].targets[].name'")]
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
    #[command(after_help = "Examples:\n  morphmix copy scene.gltf scene.glb\n  morphmix copy avatar.vrm out/avatar.gltf")]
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
                let text = serde_json::to_string_pretty(&report).map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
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
    }
}

fn check_output_path(output: &Path) -> Result<()> {
    if output.is_dir() {
        return Err(Error::new(ErrorKind::Usage, format!("{} is a folder", output.display())).hint("give a file name ending in .glb, .vrm or .gltf"));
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
