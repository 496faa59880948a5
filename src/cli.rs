//! Command-line flags and their translation into library calls.
//!
//! clap's types stay here; the library sees only its own request types. Each command is
//! one function (`inspect`, `copy`, `build`, …) that turns its flags into library options,
//! calls the library, and prints what the library rendered. Flag groups shared by
//! several commands ([`LoadFlags`], [`BuildFlags`], [`OutputFlags`]) are defined once.

use std::io::{IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use morphmix::build::{self, BuildOptions, RecipeSource};
use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
use morphmix::preview::{self, SheetOptions};
use morphmix::serve::{Event as ServeEvent, ServeOptions, Server, Source};
use morphmix::write::SparseMode;
use morphmix::{batch, inspect, io, Error, ErrorKind, Result, Warning};

/// Composite glTF 2.0 morph targets from recipes, with the paper's automatic falloff.
///
/// morphmix reads a .gltf, .glb or .vrm with morph targets (blend shapes), and writes
/// it back losslessly with new targets that mix existing ones region by region.
#[derive(Debug, Parser)]
#[command(name = "morphmix", version, about, long_about = None, after_help = "Typical session:\n  morphmix inspect samples/head_10k.glb                              # what targets are there\n  morphmix check samples/scream.yaml -i samples/head_10k.glb         # what the falloff will do\n  morphmix build samples/scream.yaml -i samples/head_10k.glb -o scream.glb\n  morphmix preview samples/scream.yaml -i samples/head_10k.glb -o scream.png\n  morphmix serve samples/scream.yaml -i samples/head_10k.glb         # live, in the browser\n\nRecipes are described in docs/recipe.md; `morphmix schema` prints their JSON Schema.\nRun `morphmix <command> --help` for each command's options. Exit codes: 0 ok, 1 failed, 2 usage.\nColours follow the terminal; NO_COLOR=1 turns them off.")]
pub struct Args {
    #[command(subcommand)]
    command: Command,
    /// Print errors only: no warnings, no progress.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Also print what each command did (per-region reports after a build) and notes.
    #[arg(short, long, global = true)]
    verbose: bool,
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
        #[command(flatten)]
        out: OutputFlags,
        #[command(flatten)]
        timings: TimingFlags,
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
        #[command(flatten)]
        build: BuildFlags,
        #[command(flatten)]
        load: LoadFlags,
        #[command(flatten)]
        out: OutputFlags,
        /// Print the per-region report as JSON on stdout.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        timings: TimingFlags,
    },
    /// Run many builds from a manifest, in parallel; prints a JSON summary, exits 1 if
    /// any job failed (the others still run).
    #[command(
        after_help = "Manifest (YAML or JSON, paths relative to it):\n  jobs:\n    - { asset: heads/anna.glb, recipe: face.yaml, output: out/anna.glb }\n    - { assets: \"heads/*.vrm\", recipe: face.yaml, output: \"out/{stem}.vrm\" }\n\nThe same inputs give the same bytes, so a build system (Bazel, Buck2, …) can cache\neach job as a hermetic action."
    )]
    Batch {
        /// The manifest.
        manifest: PathBuf,
        #[command(flatten)]
        build: BuildFlags,
        #[command(flatten)]
        load: LoadFlags,
        /// Worker threads, 1 to 256 (default: one per core).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=MAX_THREADS))]
        threads: Option<u16>,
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
        #[command(flatten)]
        load: LoadFlags,
        #[command(flatten)]
        out: OutputFlags,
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
        /// Only this recipe target, or (for an asset) the existing target to show; names
        /// match as in recipes (exact, else the same normalised name: `eyeBlink_L` for
        /// `eyeBlinkLeft`).
        #[arg(long)]
        target: Option<String>,
        /// Add a column with the raw selection applied without falloff.
        #[arg(long)]
        hard_mask: bool,
        /// More columns, comma-separated: displacement (how far each vertex of the result
        /// moves from the base, beside the weights).
        #[arg(long, value_delimiter = ',')]
        show: Vec<ShowColumn>,
        #[command(flatten)]
        load: LoadFlags,
    },
    /// Check a recipe against an asset: per region the selected and border nodes,
    /// Nr min/median/max, affected nodes and E_T (eq. 2); the target names that matched
    /// the asset's once normalised. Writes nothing.
    #[command(after_help = format!(
        "Columns: {}.\n\nExample:\n  morphmix check samples/scream.yaml -i samples/head_10k.glb",
        morphmix::build::LEGEND
    ))]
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
        #[command(flatten)]
        timings: TimingFlags,
    },
    /// Serve the recipe's build to a WebGL2 viewer on 127.0.0.1 and rebuild on every save
    /// of the recipe (or a painted mask it names). Prints the URL first; Ctrl-C stops.
    #[command(
        after_help = "Examples:\n  morphmix serve samples/scream.yaml -i samples/head_10k.glb\n  morphmix serve recipe.yaml -i face.vrm --port 0 --out out/face.vrm"
    )]
    Serve {
        /// The recipe (YAML or JSON).
        recipe: PathBuf,
        /// The asset it applies to (loaded once).
        #[arg(short, long)]
        input: PathBuf,
        /// The port on 127.0.0.1 (0: any free one).
        #[arg(long, default_value_t = DEFAULT_PORT)]
        port: u16,
        /// Also write each good build here (.glb/.vrm or .gltf), as `build` would.
        #[arg(short, long, visible_alias = "output")]
        out: Option<PathBuf>,
        #[command(flatten)]
        build: BuildFlags,
        #[command(flatten)]
        load: LoadFlags,
        #[command(flatten)]
        out_flags: OutputFlags,
    },
    /// Serve an asset to the WebGL2 viewer on 127.0.0.1, reloading it when it changes.
    #[command(after_help = "Example:\n  morphmix view samples/head_10k.glb --port 0")]
    View {
        /// The asset (.gltf, .glb or .vrm).
        file: PathBuf,
        /// The port on 127.0.0.1 (0: any free one).
        #[arg(long, default_value_t = DEFAULT_PORT)]
        port: u16,
        #[command(flatten)]
        load: LoadFlags,
    },
    /// Print the recipe's JSON Schema (for editors and validation).
    #[command(after_help = "Example:\n  morphmix schema > schema/recipe.schema.json")]
    Schema,
    /// Print a shell completion script.
    #[command(
        after_help = "Examples:\n  morphmix completions bash > ~/.local/share/bash-completion/completions/morphmix\n  morphmix completions zsh > ~/.zfunc/_morphmix\n  morphmix completions fish > ~/.config/fish/completions/morphmix.fish"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// The most worker threads `batch --threads` starts: each holds a stack and a build's
/// working memory, and beyond a few per core they only wait for each other.
const MAX_THREADS: i64 = 256;

/// `serve` and `view` listen here unless told otherwise.
const DEFAULT_PORT: u16 = 8370;

/// Extra columns of a recipe preview (`--show`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ShowColumn {
    /// How far each vertex of the result moves from the base (w·|δ| for one region).
    Displacement,
    /// Each region of the target in its own colour.
    Regions,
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

/// How an asset is read: every command that reads one has these.
#[derive(Debug, clap::Args)]
struct LoadFlags {
    /// Allow buffer, image and mask-texture paths outside the asset's (or recipe's)
    /// folder: absolute, `..`, or through a symlink that leads out. Only regular files
    /// are read either way.
    #[arg(long)]
    allow_outside_uris: bool,
    /// Accept a document that breaks glTF's rules (a bufferView past its buffer, an
    /// accessor past its bufferView, an index to nothing, a declared min or max that is
    /// not its values' bound, a normal that is not of unit length, skin weights that do
    /// not sum to 1, key times that do not increase, …) with a warning each; the output
    /// then keeps those errors. Geometry morphmix decodes is still checked.
    #[arg(long)]
    allow_invalid: bool,
    /// Read an asset whose extensionsRequired names extensions morphmix does not know as
    /// plain glTF, with a warning, instead of refusing it.
    #[arg(long)]
    allow_unknown_extensions: bool,
    /// The largest image file (beside the asset, or a painted mask texture) to read, in
    /// bytes.
    #[arg(long, value_name = "BYTES", default_value_t = gltf::uri::DEFAULT_MAX_IMAGE_BYTES)]
    max_image_bytes: u64,
    /// Read large input files into memory instead of mapping them. Mapping is faster, but
    /// if another program shrinks an input while morphmix runs, the run stops with an
    /// error; `serve`, whose inputs are rewritten by exporters, always reads.
    #[arg(long)]
    no_mmap: bool,
}

impl LoadFlags {
    fn options(&self) -> LoadOptions {
        LoadOptions {
            allow_outside_uris: self.allow_outside_uris,
            allow_invalid: self.allow_invalid,
            allow_unknown_extensions: self.allow_unknown_extensions,
            max_image_bytes: self.max_image_bytes,
            map_files: !self.no_mmap,
        }
    }
}

/// Where the time goes: `copy`, `build` and `check`.
#[derive(Debug, Clone, Copy, clap::Args)]
struct TimingFlags {
    /// Print the wall time of each phase (read, parse JSON, decode, weld, diameter, plan,
    /// encode, write JSON, write bytes) to stderr when done.
    #[arg(long)]
    timings: bool,
}

/// How new targets are written: `build` and `batch`.
#[derive(Debug, clap::Args)]
struct BuildFlags {
    /// Overwrite targets whose names already exist.
    #[arg(long)]
    replace: bool,
    /// Store new targets as sparse accessors: auto (where smaller), always, never.
    #[arg(long, value_enum, default_value = "auto")]
    sparse: SparseFlag,
    /// Also write each region's weights as a _MASK_<TARGET>_<REGION> float attribute.
    #[arg(long)]
    emit_weights: bool,
    /// The most memory a build's new targets may take, estimated from the recipe and
    /// the meshes before any is made; past it the build fails with the estimate.
    #[arg(long, value_name = "BYTES", default_value_t = build::DEFAULT_MAX_MEMORY)]
    max_memory: u64,
}

impl BuildFlags {
    fn options(&self) -> BuildOptions {
        BuildOptions {
            sparse: self.sparse.into(),
            replace: self.replace,
            emit_weights: self.emit_weights,
            masks_only: false,
            skip_quality: false,
            max_memory: self.max_memory,
        }
    }
}

/// Where an asset is written: every command that writes one has these.
#[derive(Debug, clap::Args)]
struct OutputFlags {
    /// Allow OUT to be the input file itself.
    #[arg(long)]
    in_place: bool,
    /// Flush outputs to disk before renaming them into place, so they survive a power
    /// cut (slower: about as long again as writing them).
    #[arg(long)]
    fsync: bool,
}

impl OutputFlags {
    fn options(&self) -> SaveOptions {
        SaveOptions { overwrite_input: self.in_place, create_dirs: false, fsync: self.fsync, reads: Vec::new() }
    }

    /// For commands that build (`build`, `mask`): the output's folder is created, as
    /// build systems expect of a build step.
    fn build_options(&self) -> SaveOptions {
        SaveOptions { create_dirs: true, ..self.options() }
    }
}

/// What the user asked to be told, and whether stderr takes colours.
#[derive(Debug, Clone, Copy)]
struct Reporter {
    quiet: bool,
    verbose: bool,
    color: bool,
}

impl Reporter {
    fn new(quiet: bool, verbose: bool) -> Reporter {
        Reporter { quiet, verbose, color: stderr_has_color() }
    }

    /// Prints a warning unless `-q`, a note only with `-v`.
    fn warn(&self, warning: &Warning) {
        if warning.is_note() {
            if self.verbose {
                eprintln!("{} {warning}", paint(self.color, "36", "note:"));
            }
        } else if !self.quiet {
            eprintln!("{} {warning}", paint(self.color, "33", "warning:"));
        }
    }

    fn warn_all<'a>(&self, warnings: impl IntoIterator<Item = &'a Warning>) {
        warnings.into_iter().for_each(|w| self.warn(w));
    }

    fn info(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }

    fn detail(&self, text: &str) {
        if self.verbose {
            eprint!("{text}");
        }
    }
}

/// Colours on stderr: only on a terminal, and never when `NO_COLOR` is set to anything
/// but the empty string (no-color.org).
pub fn stderr_has_color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// `text` in the SGR colour `code` (bold), or plain.
pub fn paint(color: bool, code: &str, text: &str) -> String {
    if color {
        format!("\x1b[1;{code}m{text}\x1b[0m")
    } else {
        text.to_owned()
    }
}

/// The exit code of an error: 2 when the request itself was wrong, 1 for every other
/// failure (clap exits 2 on bad flags by itself).
pub fn exit_code(err: &Error) -> u8 {
    match err.kind() {
        ErrorKind::Usage => 2,
        _ => 1,
    }
}

/// Runs one command; with `--timings`, prints the phase table to stderr afterwards
/// (also after a failure, since where a failing run spent its time can matter too).
pub fn run(args: Args) -> Result<()> {
    let timings = match &args.command {
        Command::Copy { timings, .. } | Command::Build { timings, .. } | Command::Check { timings, .. } => {
            timings.timings
        }
        _ => false,
    };
    if !timings {
        return run_command(args);
    }
    morphmix::timings::enable();
    let started = std::time::Instant::now();
    let result = run_command(args);
    eprint!("{}", morphmix::timings::render_text(&morphmix::timings::snapshot(), started.elapsed()));
    result
}

fn run_command(args: Args) -> Result<()> {
    let out = Reporter::new(args.quiet, args.verbose);
    match args.command {
        Command::Inspect { file, json, load } => inspect(&file, json, &load, out),
        Command::Copy { input, output, load, out: output_flags, .. } => {
            copy(&input, &output, &load, &output_flags, out)
        }
        Command::Build { recipe, input, output, build, load, out: output_flags, json, .. } => {
            build_command(&recipe, &input, &output, &build, &load, &output_flags, json, out)
        }
        Command::Batch { manifest, build, load, threads } => batch(&manifest, &build, &load, threads, out),
        Command::Mask { recipe, input, output, emit_weights, load, out: output_flags } => {
            mask(&recipe, &input, &output, emit_weights, &load, &output_flags, out)
        }
        Command::Preview { file, input, output, size, views, target, hard_mask, show, load } => {
            let displacement = show.contains(&ShowColumn::Displacement);
            let regions = show.contains(&ShowColumn::Regions);
            let options = SheetOptions {
                size,
                views,
                only_target: None,
                hard_mask,
                displacement,
                regions,
                ..SheetOptions::default()
            };
            preview_command(&file, input.as_deref(), &output, target, options, &load, out)
        }
        Command::Check { recipe, input, json, load, .. } => check(&recipe, &input, json, &load, out),
        Command::Serve { recipe, input, port, out: out_path, build, load, out_flags } => {
            if let Some(path) = &out_path {
                check_output_path(path)?;
            }
            let options = ServeOptions {
                port,
                load: load.options(),
                build: build.options(),
                out: out_path,
                save: out_flags.build_options(),
                ..ServeOptions::default()
            };
            serve(Source::Recipe { recipe, input }, options, out)
        }
        Command::View { file, port, load } => {
            let options = ServeOptions { port, load: load.options(), ..ServeOptions::default() };
            serve(Source::View { file }, options, out)
        }
        Command::Schema => print_json(&morphmix::recipe::recipe_schema()),
        Command::Completions { shell } => completions(shell),
    }
}

fn inspect(file: &Path, json: bool, load: &LoadFlags, out: Reporter) -> Result<()> {
    let asset = Asset::load(file, &load.options())?;
    out.warn_all(asset.load_warnings());
    let report = inspect::inspect(&asset).map_err(|e| e.in_file(file))?;
    if json {
        print_json(&report)
    } else {
        print_out(&inspect::render_text(&report))
    }
}

fn copy(input: &Path, output: &Path, load: &LoadFlags, output_flags: &OutputFlags, out: Reporter) -> Result<()> {
    check_output_path(output)?;
    let asset = Asset::load(input, &load.options())?;
    out.warn_all(asset.load_warnings());
    out.warn_all(&morphmix::mesh::check_meshes(&asset).map_err(|e| e.in_file(input))?);
    // What the input holds that the output cannot is the input's to name; the save's
    // other errors name their own files.
    gltf::save(&asset, output, &output_flags.options()).map_err(|e| {
        if e.kind() == morphmix::ErrorKind::CannotCopy {
            e.in_file(input)
        } else {
            e
        }
    })
}

#[allow(clippy::too_many_arguments)]
fn build_command(
    recipe: &Path,
    input: &Path,
    output: &Path,
    build: &BuildFlags,
    load: &LoadFlags,
    output_flags: &OutputFlags,
    json: bool,
    out: Reporter,
) -> Result<()> {
    check_output_path(output)?;
    // The report's quality figures are shown only with --json or -v.
    let options = BuildOptions { skip_quality: !json && !out.verbose, ..build.options() };
    let report = build::build_file(recipe, input, output, &options, &load.options(), &output_flags.build_options())?;
    if json {
        return print_json(&report);
    }
    for t in &report.targets {
        let regions = morphmix::names::count(t.regions.len(), "region", "regions");
        out.info(&format!("added target {:?} to mesh {} ({regions})", t.name, t.mesh));
    }
    for s in report.splits.iter().filter(|s| s.skipped.is_none()) {
        out.info(&format!("added targets {} to mesh {} (split of {:?})", s.halves.join(" and "), s.mesh, s.target));
    }
    out.warn_all(report.all_warnings());
    out.detail(&build::render_text(&report));
    Ok(())
}

fn batch(manifest: &Path, build: &BuildFlags, load: &LoadFlags, threads: Option<u16>, out: Reporter) -> Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(usize::from(n))
            .build_global()
            .map_err(|e| Error::new(ErrorKind::Usage, format!("--threads {n}: {e}")))?;
    }
    let jobs = batch::read_manifest(manifest)?;
    let bar = (!out.quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(jobs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    // The summary lists no quality figures.
    let options = BuildOptions { skip_quality: true, ..build.options() };
    let outcomes = batch::run(&jobs, &options, &load.options(), &SaveOptions::default(), &|o| {
        if let Some(bar) = &bar {
            bar.inc(1);
            bar.set_message(o.job.output.display().to_string());
        }
        if let Some(e) = &o.error {
            let line = format!("{} {e}", paint(out.color, "31", "error:"));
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
    print_json(&serde_json::json!({ "jobs": outcomes.len(), "failed": failed, "outcomes": outcomes }))?;
    if failed > 0 {
        return Err(Error::new(ErrorKind::Failed, format!("{failed} of {} jobs failed", outcomes.len()))
            .hint("each failed job's error is printed above and in the summary's `outcomes`"));
    }
    Ok(())
}

fn mask(
    recipe: &Path,
    input: &Path,
    output: &Path,
    emit_weights: bool,
    load: &LoadFlags,
    output_flags: &OutputFlags,
    out: Reporter,
) -> Result<()> {
    check_output_path(output)?;
    let options = BuildOptions { emit_weights, masks_only: true, skip_quality: true, ..Default::default() };
    let report = build::build_file(recipe, input, output, &options, &load.options(), &output_flags.build_options())?;
    out.warn_all(&report.warnings);
    Ok(())
}

fn preview_command(
    file: &Path,
    input: Option<&Path>,
    output: &Path,
    target: Option<String>,
    options: SheetOptions,
    load: &LoadFlags,
    out: Reporter,
) -> Result<()> {
    check_output_path(output)?;
    let (image, reads) = match input {
        Some(asset_path) => {
            let (asset, recipe, textures) = read_recipe_and_asset(file, asset_path, load, out)?;
            let mut reads: Vec<(PathBuf, String)> =
                asset.input_files().into_iter().map(|(p, what)| (p, what.to_owned())).collect();
            reads.extend(io::recipe_files(file, &recipe));
            let name = file.to_string_lossy();
            let plan = build::plan(&asset, RecipeSource { recipe: &recipe, name: &name }, &textures)
                .map_err(|e| e.in_file(asset_path))?;
            (preview::recipe_sheet(&plan, &SheetOptions { only_target: target, ..options })?, reads)
        }
        None => {
            let Some(target) = target else {
                return Err(Error::new(ErrorKind::Usage, "preview of an asset needs --target NAME")
                    .hint("or give a recipe with -i ASSET"));
            };
            let asset = Asset::load(file, &load.options())?;
            out.warn_all(asset.load_warnings());
            let reads = asset.input_files().into_iter().map(|(p, what)| (p, what.to_owned())).collect();
            (preview::target_sheet(&asset, &target, &options).map_err(|e| e.in_file(file))?, reads)
        }
    };
    gltf::check_not_read(output, "the preview", &reads)?;
    gltf::write_file_atomically(output, &preview::encode_png(&image)?)
}

fn check(recipe_path: &Path, input: &Path, json: bool, load: &LoadFlags, out: Reporter) -> Result<()> {
    let (asset, recipe, textures) = read_recipe_and_asset(recipe_path, input, load, out)?;
    let name = recipe_path.to_string_lossy();
    let plan =
        build::plan(&asset, RecipeSource { recipe: &recipe, name: &name }, &textures).map_err(|e| e.in_file(input))?;
    // What a build would refuse when it saves.
    asset.check_values().map_err(|e| e.in_file(input))?;
    if json {
        print_json(&plan.report)
    } else {
        print_out(&build::render_text(&plan.report))
    }
}

fn serve(source: Source, options: ServeOptions, out: Reporter) -> Result<()> {
    let server = Server::start(source, options)?;
    // The URL comes first on stdout, alone on its line: scripts read it.
    print_out(&format!("{}\n", server.url()))?;
    let stopper = server.stopper();
    ctrlc::set_handler(move || stopper.stop())
        .map_err(|e| Error::new(ErrorKind::Io, format!("cannot catch Ctrl-C: {e}")))?;
    server.run(|event| match event {
        ServeEvent::Built { build, summary, warnings } => {
            out.info(&format!("build {build}: {summary}"));
            for w in warnings {
                out.info(&format!("warning: {w}"));
            }
        }
        ServeEvent::Failed { message } => {
            eprintln!("{} {message} (the page keeps the last good build)", paint(out.color, "31", "error:"))
        }
        ServeEvent::NotWritten { message } => {
            eprintln!("{} {message} (the page shows the build)", paint(out.color, "31", "error:"))
        }
    })
}

fn completions(shell: clap_complete::Shell) -> Result<()> {
    use clap::CommandFactory as _;
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut Args::command(), "morphmix", &mut script);
    print_out(&String::from_utf8_lossy(&script))
}

fn read_recipe_and_asset(
    recipe_path: &Path,
    input: &Path,
    load: &LoadFlags,
    out: Reporter,
) -> Result<(Asset, morphmix::recipe::Recipe, morphmix::select::Textures)> {
    let recipe = io::read_recipe(recipe_path)?;
    let textures = io::load_textures_with(&recipe, recipe_path.parent().unwrap_or(Path::new(".")), &load.options())
        .map_err(|e| e.in_file(recipe_path))?;
    let asset = Asset::load(input, &load.options())?;
    out.warn_all(asset.load_warnings());
    Ok((asset, recipe, textures))
}

fn check_output_path(output: &Path) -> Result<()> {
    if output.is_dir() {
        return Err(Error::new(ErrorKind::Usage, format!("{} is a folder", output.display()))
            .hint("give a file name ending in .glb, .vrm or .gltf"));
    }
    Ok(())
}

fn print_json(value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::new(ErrorKind::Json, e.to_string()))?;
    print_out(&format!("{text}\n"))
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

    #[test]
    fn shared_flag_groups_are_on_every_command_that_needs_them() {
        use clap::CommandFactory;
        let mut command = Args::command();
        // Global flags reach the subcommands when the command is built.
        command.build();
        let has = |sub: &str, flag: &str| {
            command.find_subcommand(sub).is_some_and(|c| c.get_arguments().any(|a| a.get_long() == Some(flag)))
        };
        for sub in ["inspect", "copy", "build", "batch", "mask", "preview", "check", "serve", "view"] {
            for flag in ["allow-outside-uris", "allow-invalid", "allow-unknown-extensions", "max-image-bytes"] {
                assert!(has(sub, flag), "{sub} reads an asset but has no --{flag}");
            }
        }
        for sub in ["copy", "build", "check"] {
            assert!(has(sub, "timings"), "{sub} has no --timings");
        }
        for sub in ["build", "batch", "serve"] {
            for flag in ["replace", "sparse", "emit-weights"] {
                assert!(has(sub, flag), "{sub} has no --{flag}");
            }
        }
        for sub in ["copy", "build", "mask"] {
            assert!(has(sub, "in-place"), "{sub} writes an asset but has no --in-place");
            assert!(has(sub, "fsync"), "{sub} writes an asset but has no --fsync");
        }
        for sub in ["inspect", "schema", "completions"] {
            assert!(has(sub, "quiet") && has(sub, "verbose"), "{sub} lacks the global -q/-v");
        }
    }

    #[test]
    fn usage_errors_exit_2_and_failures_1() {
        for (kind, code) in [
            (ErrorKind::Usage, 2),
            (ErrorKind::Failed, 1),
            (ErrorKind::Recipe, 1),
            (ErrorKind::InvalidAsset, 1),
            (ErrorKind::Io, 1),
        ] {
            assert_eq!(exit_code(&Error::new(kind, "x")), code, "{kind:?}");
        }
    }

    #[test]
    fn paint_only_with_colour() {
        assert_eq!(paint(false, "31", "error:"), "error:");
        assert_eq!(paint(true, "31", "error:"), "\x1b[1;31merror:\x1b[0m");
    }
}
