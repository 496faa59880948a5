//! Which file a path names, for the rule that a run never writes onto a file it reads.
//!
//! Paths are compared by what they lead to, not by their text: `out/../head.glb`,
//! `./head.glb`, a symlink to it and a hard link of it are all `head.glb`. An existing
//! file is known by its device and inode; a file that does not exist yet by the
//! canonical path of its nearest existing folder followed by the rest of the path, with
//! `.` and `..` applied to the folders the run will create (they are plain folders, so
//! `new/..` is where `new` was made). A path that names nothing yet can still be one
//! that does once those folders exist — `nosuchdir/../head.glb` is `head.glb` — which
//! is why the rest is walked and not just appended.

use std::path::{Component, Path, PathBuf};

use crate::error::{Error, ErrorKind, Result};

/// What a path leads to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileId {
    /// An existing file, by device and inode (hard links and symlinks to it compare equal).
    Existing {
        /// The device number.
        dev: u64,
        /// The inode number.
        ino: u64,
    },
    /// A file that does not exist yet, by its resolved absolute path.
    New(PathBuf),
}

impl FileId {
    /// What `path` leads to now, or `None` when its folder cannot be resolved (the
    /// current folder is gone, a component is unreadable): such a path is then not known
    /// to be any file the run reads.
    pub fn of(path: &Path) -> Option<FileId> {
        let resolved = resolve(path)?;
        Some(match std::fs::metadata(&resolved) {
            Ok(meta) => existing(&meta).unwrap_or(FileId::New(resolved)),
            Err(_) => FileId::New(resolved),
        })
    }
}

#[cfg(unix)]
fn existing(meta: &std::fs::Metadata) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt as _;
    Some(FileId::Existing { dev: meta.dev(), ino: meta.ino() })
}

#[cfg(not(unix))]
fn existing(_: &std::fs::Metadata) -> Option<FileId> {
    None
}

/// `path` made absolute with every existing component's symlinks resolved, and `.`/`..`
/// applied in order to what they follow (so `..` after a folder that does not exist yet
/// undoes it, as it will once that folder is made).
pub fn resolve(path: &Path) -> Option<PathBuf> {
    let absolute = if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().ok()?.join(path) };
    let mut resolved = PathBuf::new();
    // Once a component does not exist, nothing below it does.
    let mut exists = true;
    for component in absolute.components() {
        match component {
            Component::Prefix(_) | Component::RootDir => resolved.push(component.as_os_str()),
            Component::CurDir => {}
            Component::ParentDir => {
                // `resolved` has no symlinks in it, so its parent is the real one; and
                // after `..` the path may lead to existing files again.
                resolved.pop();
                exists = resolved.exists();
            }
            Component::Normal(name) => {
                resolved.push(name);
                if exists {
                    match std::fs::canonicalize(&resolved) {
                        Ok(canonical) => resolved = canonical,
                        Err(_) => exists = false,
                    }
                }
            }
        }
    }
    Some(resolved)
}

/// The files a run reads, each with what it is for messages ("the input asset", "the
/// recipe"): no file the run writes may be one of them.
#[derive(Debug, Clone, Default)]
pub struct ReadFiles {
    files: Vec<(FileId, PathBuf, String)>,
}

impl ReadFiles {
    /// No files.
    pub fn new() -> ReadFiles {
        ReadFiles::default()
    }

    /// Adds a file the run reads; a path that cannot be resolved is left out (nothing
    /// can be written there either).
    pub fn add(&mut self, path: &Path, what: impl Into<String>) {
        if let Some(id) = FileId::of(path) {
            self.files.push((id, path.to_path_buf(), what.into()));
        }
    }

    /// The read file that `id` is, if any.
    pub fn find(&self, id: &FileId) -> Option<(&Path, &str)> {
        self.files.iter().find(|(f, _, _)| f == id).map(|(_, p, w)| (p.as_path(), w.as_str()))
    }

    /// Refuses to write `written` (`what`: "the output", "the mask texture") onto a file
    /// the run reads: a usage error naming both paths.
    pub fn check_write(&self, written: &Path, what: &str) -> Result<()> {
        let Some(id) = FileId::of(written) else { return Ok(()) };
        match self.find(&id) {
            None => Ok(()),
            Some((read, read_what)) => Err(overwrite_error(written, what, read, read_what)),
        }
    }
}

/// The error for a write of `written` onto `read`, a file the run reads.
pub fn overwrite_error(written: &Path, what: &str, read: &Path, read_what: &str) -> Error {
    let message = if written == read {
        format!("{what} {} is {read_what}", written.display())
    } else {
        format!("{what} {} is {read_what}, {}", written.display(), read.display())
    };
    let hint = if read_what == "the input asset" {
        "choose another output path, or pass --in-place to replace the input"
    } else {
        "choose another output path: morphmix never writes over a file it reads"
    };
    Error::new(ErrorKind::Usage, message).hint(hint)
}

/// Refuses any two of `written` (path, what) that lead to the same file.
pub fn check_distinct<'a>(written: impl IntoIterator<Item = (&'a Path, &'a str)>) -> Result<()> {
    let mut seen: Vec<(FileId, &Path, &str)> = Vec::new();
    for (path, what) in written {
        let Some(id) = FileId::of(path) else { continue };
        if let Some((_, earlier, earlier_what)) = seen.iter().find(|(f, _, _)| *f == id) {
            return Err(Error::new(
                ErrorKind::Usage,
                format!("{what} {} and {earlier_what} {} are the same file", path.display(), earlier.display()),
            )
            .hint("give every file the run writes a path of its own"));
        }
        seen.push((id, path, what));
    }
    Ok(())
}

/// Refuses a relative path to write beside an output (a mask texture, a resource of a
/// `.gltf`) that could leave the output's folder: absolute, with `..`, or through a
/// folder that is a symlink (which could lead anywhere). `what` and `place` name it.
pub fn check_beside(out_dir: &Path, rel: &Path, what: &str) -> Result<()> {
    let leaves = rel.is_absolute()
        || rel.components().any(|c| matches!(c, Component::ParentDir | Component::Prefix(_) | Component::RootDir));
    if leaves {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("{what} {} must stay inside the output's folder", rel.display()),
        )
        .hint("give a path relative to the output's folder, without `..`"));
    }
    let mut folder = out_dir.to_path_buf();
    let components: Vec<Component<'_>> = rel.components().filter(|c| !matches!(c, Component::CurDir)).collect();
    for component in components.iter().take(components.len().saturating_sub(1)) {
        folder.push(component.as_os_str());
        if std::fs::symlink_metadata(&folder).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(Error::new(
                ErrorKind::Usage,
                format!("{what} {}: the folder {} is a symlink", rel.display(), folder.display()),
            )
            .hint("a symlinked folder can lead out of the output's folder: write into a real folder"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_through_folders_that_do_not_exist_yet_resolve_to_where_they_will_lead() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("head.glb");
        std::fs::write(&file, b"x").expect("write");
        let id = FileId::of(&file).expect("resolves");
        assert!(matches!(id, FileId::Existing { .. }));
        assert_eq!(FileId::of(&dir.path().join("nosuchdir/../head.glb")), Some(id.clone()));
        assert_eq!(FileId::of(&dir.path().join("a/b/../../head.glb")), Some(id.clone()));
        assert_eq!(FileId::of(&dir.path().join("./head.glb")), Some(id));
        let new = FileId::of(&dir.path().join("a/../b.glb")).expect("resolves");
        assert_eq!(new, FileId::New(std::fs::canonicalize(dir.path()).expect("canonical").join("b.glb")));
    }

    #[cfg(unix)]
    #[test]
    fn links_are_the_file_they_lead_to() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("recipe.yaml");
        std::fs::write(&file, b"x").expect("write");
        std::os::unix::fs::symlink(&file, dir.path().join("soft.yaml")).expect("symlink");
        std::fs::hard_link(&file, dir.path().join("hard.yaml")).expect("hard link");
        std::os::unix::fs::symlink(dir.path(), dir.path().join("loop")).expect("folder symlink");
        let mut reads = ReadFiles::new();
        reads.add(&file, "the recipe");
        for other in ["soft.yaml", "hard.yaml", "loop/recipe.yaml", "loop/x/../recipe.yaml"] {
            let err = reads.check_write(&dir.path().join(other), "the output").expect_err(other);
            assert_eq!(err.kind(), ErrorKind::Usage, "{other}");
            assert!(err.to_string().contains("the recipe"), "{err}");
        }
        assert!(reads.check_write(&dir.path().join("out.glb"), "the output").is_ok());
    }

    #[test]
    fn distinct_writes_are_told_apart_from_repeats() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = dir.path().join("a.png");
        let again = dir.path().join("x/../a.png");
        let b = dir.path().join("b.png");
        assert!(check_distinct([(a.as_path(), "one"), (b.as_path(), "two")]).is_ok());
        let err = check_distinct([(a.as_path(), "one"), (b.as_path(), "two"), (again.as_path(), "three")])
            .expect_err("a repeat");
        assert!(err.to_string().contains("three") && err.to_string().contains("one"), "{err}");
    }

    #[test]
    fn beside_paths_stay_in_the_folder() {
        let dir = tempfile::tempdir().expect("tempdir");
        assert!(check_beside(dir.path(), Path::new("masks/face.png"), "the mask texture").is_ok());
        assert!(check_beside(dir.path(), Path::new("./face.png"), "the mask texture").is_ok());
        for bad in ["../face.png", "masks/../../face.png", "/tmp/face.png"] {
            assert!(check_beside(dir.path(), Path::new(bad), "the mask texture").is_err(), "{bad}");
        }
        #[cfg(unix)]
        {
            let elsewhere = tempfile::tempdir().expect("tempdir");
            std::os::unix::fs::symlink(elsewhere.path(), dir.path().join("masks")).expect("symlink");
            let err = check_beside(dir.path(), Path::new("masks/face.png"), "the mask texture").expect_err("symlink");
            assert!(err.to_string().contains("symlink"), "{err}");
        }
    }
}
