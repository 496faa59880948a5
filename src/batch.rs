//! `batch`: many asset/recipe/output builds from one manifest, run in parallel.
//!
//! A manifest (YAML or JSON) lists jobs, or globs that expand to jobs:
//!
//! ```yaml
//! jobs:
//!   - { asset: heads/anna.glb, recipe: face.yaml, output: out/anna.glb }
//!   - { assets: "heads/*.vrm", recipe: face.yaml, output: "out/{stem}.vrm" }
//! ```
//!
//! Paths are relative to the manifest. A glob has one `*` wildcard in its file name
//! (`dir/*.glb`, `dir/npc_*.vrm`); `{stem}` and `{name}` in `output` become each match's
//! file stem and name. Matches are sorted, so the job list is the same on every
//! machine. One failing job does not stop the others. Each job is an ordinary build, so
//! the same inputs give the same output bytes: a build system can run a batch (or one
//! `morphmix build`) as a hermetic, cacheable action.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::build::{build_loaded, BuildOptions, ModelCache};
use crate::error::{Error, ErrorKind, Result};
use crate::gltf::{Asset, LoadOptions, SaveOptions};
use crate::recipe::Located;

/// One build: asset + recipe → output.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Job {
    /// The input asset.
    pub asset: PathBuf,
    /// The recipe.
    pub recipe: PathBuf,
    /// Where to write.
    pub output: PathBuf,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    jobs: Vec<Entry>,
}

/// One job, or a glob of them: `asset` or `assets`. One struct rather than an untagged
/// enum, so that a misspelt key is named (with a "did you mean") at its line and column
/// instead of "did not match any variant".
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    asset: Option<Located<PathBuf>>,
    assets: Option<Located<String>>,
    recipe: Located<PathBuf>,
    output: Located<String>,
}

/// Keys people write for the manifest's own, which spelling distance alone would not
/// find (`input` is four edits from `asset`).
const KEY_SYNONYMS: &[(&str, &str)] = &[
    ("input", "asset"),
    ("in", "asset"),
    ("file", "asset"),
    ("model", "asset"),
    ("inputs", "assets"),
    ("files", "assets"),
    ("glob", "assets"),
    ("out", "output"),
    ("outputs", "output"),
    ("recipes", "recipe"),
    ("job", "jobs"),
];

/// Reads a manifest and expands its globs. It must be a regular file of at most
/// [`crate::recipe::MAX_RECIPE_BYTES`]; it is read as YAML (JSON is YAML too), so every
/// error has its line and column.
pub fn read_manifest(path: &Path) -> Result<Vec<Job>> {
    let bytes = crate::io::read_text_file(path, "the manifest", ErrorKind::Manifest)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        Error::new(
            ErrorKind::Manifest,
            format!("the manifest is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
        .in_file(path)
    })?;
    let manifest = parse_manifest(&text, path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let at = |position: Option<crate::recipe::Position>, e: Error| match position {
        Some(p) => e.in_file(path).at_line_column(p.line, p.column),
        None => e.in_file(path),
    };
    let mut jobs = Vec::new();
    for entry in manifest.jobs {
        let recipe = dir.join(&entry.recipe.value);
        match (entry.asset, entry.assets) {
            (Some(asset), None) => {
                jobs.push(Job { asset: dir.join(&asset.value), recipe, output: dir.join(&entry.output.value) })
            }
            (None, Some(assets)) => {
                let matches = glob(&dir.join(&assets.value)).map_err(|e| at(assets.position, e))?;
                if matches.is_empty() {
                    let e = Error::new(ErrorKind::Manifest, format!("{:?} matches no file", assets.value));
                    return Err(at(assets.position, e));
                }
                for asset in matches {
                    let stem = asset.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
                    let name = asset.file_name().and_then(|s| s.to_str()).unwrap_or_default();
                    let out = entry.output.value.replace("{stem}", stem).replace("{name}", name);
                    jobs.push(Job { asset, recipe: recipe.clone(), output: dir.join(out) });
                }
            }
            (asset, assets) => {
                let both = asset.is_some() && assets.is_some();
                let message = if both {
                    "a job has `asset` (one file) or `assets` (a glob), not both"
                } else {
                    "a job needs `asset` (one file) or `assets` (a glob)"
                };
                let e = Error::new(ErrorKind::Manifest, message)
                    .hint("e.g. `- { asset: heads/anna.glb, recipe: face.yaml, output: out/anna.glb }`");
                return Err(at(entry.recipe.position, e));
            }
        }
    }
    check_job_files(path, &jobs)?;
    Ok(jobs)
}

fn parse_manifest(text: &str, path: &Path) -> Result<Manifest> {
    let name = path.to_string_lossy();
    serde_saphyr::from_str_with_options::<Manifest>(text, crate::recipe::yaml_options()).map_err(|err| {
        let recipe_error = crate::recipe::RecipeError::from_yaml(&err, &name);
        let mut e =
            Error::new(ErrorKind::Manifest, format!("invalid manifest: {}", recipe_error.message())).in_file(path);
        if let Some(p) = recipe_error.position() {
            e = e.at_line_column(p.line, p.column);
        }
        let synonym = unknown_key(recipe_error.message())
            .and_then(|key| KEY_SYNONYMS.iter().find(|(said, _)| said.eq_ignore_ascii_case(key)))
            .map(|(_, meant)| format!("did you mean `{meant}`?"));
        match synonym.as_deref().or(recipe_error.hint()) {
            Some(hint) => e.hint(hint),
            None => e,
        }
    })
}

/// The key of an "unknown field `KEY`, expected …" message.
fn unknown_key(message: &str) -> Option<&str> {
    message.split("unknown field `").nth(1)?.split('`').next()
}

/// Refuses a manifest whose jobs would write one file twice, or write a file that a job
/// (or the batch) reads — an asset, a recipe, the manifest — before any job runs: the
/// jobs run at once, so one would destroy another's input or output. Files are compared
/// by identity ([`crate::identity`]), not by how their paths are spelt.
fn check_job_files(manifest: &Path, jobs: &[Job]) -> Result<()> {
    let mut reads = crate::identity::ReadFiles::new();
    reads.add(manifest, "the manifest");
    for job in jobs {
        reads.add(&job.asset, format!("the asset of the job on {}", job.asset.display()));
        reads.add(&job.recipe, "a recipe of the batch");
    }
    for job in jobs {
        reads.check_write(&job.output, "the output").map_err(|e| e.in_file(manifest))?;
    }
    let whats: Vec<String> = jobs.iter().map(|j| format!("the output of the job on {}", j.asset.display())).collect();
    crate::identity::check_distinct(jobs.iter().zip(&whats).map(|(j, w)| (j.output.as_path(), w.as_str())))
        .map_err(|e| e.in_file(manifest))
}

/// Files matching a pattern with one `*` in its last component, sorted.
fn glob(pattern: &Path) -> Result<Vec<PathBuf>> {
    let file = pattern.file_name().and_then(|f| f.to_str()).unwrap_or_default();
    let dir = pattern.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Some((prefix, suffix)) = file.split_once('*') else {
        return Ok(if pattern.is_file() { vec![pattern.to_path_buf()] } else { Vec::new() });
    };
    if suffix.contains('*') || dir.to_string_lossy().contains('*') {
        return Err(Error::new(
            ErrorKind::Manifest,
            format!("{}: only one `*`, in the file name, is supported", pattern.display()),
        ));
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, "list the folder", e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.len() >= prefix.len() + suffix.len() && n.starts_with(prefix) && n.ends_with(suffix))
        })
        .collect();
    out.sort();
    Ok(out)
}

/// How one job ended.
#[derive(Debug, Clone, Serialize)]
pub struct JobOutcome {
    /// The job.
    #[serde(flatten)]
    pub job: Job,
    /// True when the output was written.
    pub ok: bool,
    /// The error, when it failed.
    pub error: Option<String>,
    /// Names of the targets added.
    pub targets: Vec<String>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Runs every job (in parallel) and returns their outcomes in job order; `on_done` is
/// called as each finishes (from worker threads), e.g. to advance a progress bar.
/// Output folders are created as needed (an output template usually names folders that
/// do not exist yet), whatever `save.create_dirs` says.
///
/// Jobs on the same asset file share one load of it, and its welded mesh models and
/// diameters ([`ModelCache`]); each job builds into its own copy, so the outputs are
/// the bytes separate builds would write.
pub fn run(
    jobs: &[Job],
    options: &BuildOptions,
    load: &LoadOptions,
    save: &SaveOptions,
    on_done: &(dyn Fn(&JobOutcome) + Sync),
) -> Vec<JobOutcome> {
    let save = SaveOptions { create_dirs: true, ..save.clone() };
    let mut groups: Vec<(&Path, Vec<usize>)> = Vec::new();
    for (i, job) in jobs.iter().enumerate() {
        match groups.iter_mut().find(|(asset, _)| *asset == job.asset.as_path()) {
            Some((_, members)) => members.push(i),
            None => groups.push((&job.asset, vec![i])),
        }
    }
    let mut outcomes: Vec<(usize, JobOutcome)> = groups
        .par_iter()
        .flat_map(|(asset_path, members)| {
            let started = Instant::now();
            // A failed load is reported by each of its jobs, after the job's own recipe
            // errors, as a build of that job alone would.
            let loaded = Asset::load(asset_path, load).map_err(|e| e.to_string());
            let load_seconds = started.elapsed().as_secs_f64();
            let cache = ModelCache::default();
            members
                .par_iter()
                .map(|&i| {
                    let job = &jobs[i];
                    let start = Instant::now();
                    let result = match &loaded {
                        Ok(asset) => {
                            build_loaded(&job.recipe, &job.asset, asset, &job.output, options, load, &save, &cache)
                                .map_err(|e| e.to_string())
                        }
                        Err(load_error) => Err(recipe_error(job, load).unwrap_or_else(|| load_error.clone())),
                    };
                    let seconds = load_seconds + start.elapsed().as_secs_f64();
                    let outcome = match result {
                        Ok(report) => JobOutcome {
                            job: job.clone(),
                            ok: true,
                            error: None,
                            targets: report.targets.iter().map(|t| t.name.clone()).collect(),
                            seconds,
                        },
                        Err(error) => {
                            JobOutcome { job: job.clone(), ok: false, error: Some(error), targets: Vec::new(), seconds }
                        }
                    };
                    on_done(&outcome);
                    (i, outcome)
                })
                .collect::<Vec<_>>()
        })
        .collect();
    outcomes.sort_by_key(|(i, _)| *i);
    outcomes.into_iter().map(|(_, o)| o).collect()
}

/// The error a job's recipe (or its mask textures) would fail with before its asset is
/// read, if any.
fn recipe_error(job: &Job, load: &LoadOptions) -> Option<String> {
    let recipe = match crate::io::read_recipe(&job.recipe) {
        Ok(r) => r,
        Err(e) => return Some(e.to_string()),
    };
    let dir = job.recipe.parent().unwrap_or(Path::new("."));
    crate::io::load_textures_with(&recipe, dir, load).err().map(|e| e.in_file(&job.recipe).to_string())
}
