//! Watching the recipe and the files it names, debounced.
//!
//! Folders are watched, not files: editors save by writing a new file and renaming it
//! over the old one, which a watch on the old file's inode would miss. Events are then
//! kept only for the files asked for, and only those that change something: reading the
//! recipe for a build must not trigger the next build.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use notify::{EventKind, RecommendedWatcher, RecursiveMode, Watcher as _};

use crate::error::{Error, ErrorKind, Result};

/// Calls a function once per quiet spell after any of the watched files changed.
pub(super) struct Watcher {
    watcher: RecommendedWatcher,
    files: Arc<Mutex<BTreeSet<PathBuf>>>,
    folders: BTreeSet<PathBuf>,
}

fn absolute(path: &Path) -> PathBuf {
    let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    // The folder resolved, the name kept: how the watcher names its events.
    match (path.parent(), path.file_name()) {
        (Some(dir), Some(name)) => dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf()).join(name),
        _ => path,
    }
}

impl Watcher {
    /// A watcher that calls `changed` (on its own thread) `debounce` after the last of a
    /// burst of changes.
    pub(super) fn new(debounce: Duration, changed: impl Fn() + Send + 'static) -> Result<Watcher> {
        let files: Arc<Mutex<BTreeSet<PathBuf>>> = Arc::default();
        let wanted = files.clone();
        let (tx, rx) = mpsc::channel::<()>();
        let watcher = notify::recommended_watcher(move |result: notify::Result<notify::Event>| {
            let Ok(event) = result else { return };
            if matches!(event.kind, EventKind::Access(_) | EventKind::Other) {
                return;
            }
            let wanted = wanted.lock().unwrap_or_else(|p| p.into_inner());
            if event.paths.iter().any(|p| wanted.contains(&absolute(p))) {
                let _ = tx.send(());
            }
        })
        .map_err(watch_error)?;
        // The debounce: after a change, wait until `debounce` passes without another.
        // The thread ends when the watcher (and with it the sender) is dropped.
        std::thread::spawn(move || {
            while rx.recv().is_ok() {
                loop {
                    match rx.recv_timeout(debounce) {
                        Ok(()) => continue,
                        Err(RecvTimeoutError::Timeout) => break,
                        Err(RecvTimeoutError::Disconnected) => return,
                    }
                }
                changed();
            }
        });
        Ok(Watcher { watcher, files, folders: BTreeSet::new() })
    }

    /// Watches exactly `files` from now on (the folders they are in are watched).
    pub(super) fn watch(&mut self, files: &[PathBuf]) -> Result<()> {
        let files: BTreeSet<PathBuf> = files.iter().map(|f| absolute(f)).collect();
        let folders: BTreeSet<PathBuf> = files.iter().filter_map(|f| f.parent().map(Path::to_path_buf)).collect();
        for gone in self.folders.difference(&folders) {
            let _ = self.watcher.unwatch(gone);
        }
        let mut watched = BTreeSet::new();
        for folder in folders {
            // A folder that does not exist (a mask path with a typo) is not watched; the
            // build reports the missing file, and the next save of the recipe looks again.
            if self.folders.contains(&folder) {
                watched.insert(folder);
            } else if folder.is_dir() {
                self.watcher.watch(&folder, RecursiveMode::NonRecursive).map_err(watch_error)?;
                watched.insert(folder);
            }
        }
        self.folders = watched;
        *self.files.lock().unwrap_or_else(|p| p.into_inner()) = files;
        Ok(())
    }
}

fn watch_error(err: notify::Error) -> Error {
    Error::new(ErrorKind::Io, format!("cannot watch the recipe's files: {err}"))
}
