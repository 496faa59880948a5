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

#[derive(Debug, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
enum Entry {
    One { asset: PathBuf, recipe: PathBuf, output: PathBuf },
    Glob { assets: String, recipe: PathBuf, output: String },
}

/// Reads a manifest and expands its globs.
pub fn read_manifest(path: &Path) -> Result<Vec<Job>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read the manifest", e))?;
    let manifest: Manifest = if text.trim_start().starts_with('{') {
        serde_json::from_str(&text).map_err(|e| {
            Error::new(ErrorKind::Manifest, format!("invalid manifest: {e}"))
                .in_file(path)
                .at_line_column(e.line() as u32, e.column() as u32)
        })?
    } else {
        serde_saphyr::from_str(&text)
            .map_err(|e| Error::new(ErrorKind::Manifest, format!("invalid manifest: {e}")).in_file(path))?
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut jobs = Vec::new();
    for entry in manifest.jobs {
        match entry {
            Entry::One { asset, recipe, output } => {
                jobs.push(Job { asset: dir.join(asset), recipe: dir.join(recipe), output: dir.join(output) })
            }
            Entry::Glob { assets, recipe, output } => {
                let matches = glob(&dir.join(&assets)).map_err(|e| e.in_file(path))?;
                if matches.is_empty() {
                    return Err(Error::new(ErrorKind::Manifest, format!("{assets:?} matches no file")).in_file(path));
                }
                for asset in matches {
                    let stem = asset.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
                    let name = asset.file_name().and_then(|s| s.to_str()).unwrap_or_default();
                    let out = output.replace("{stem}", stem).replace("{name}", name);
                    jobs.push(Job { asset, recipe: dir.join(&recipe), output: dir.join(out) });
                }
            }
        }
    }
    Ok(jobs)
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
