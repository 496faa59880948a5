//! URIs of buffers and images: data URIs and relative references (glTF 2.0 §2.8), and
//! the one way morphmix reads a file that a document or recipe names.
//!
//! A relative URI is resolved against the asset's folder and, unless the caller allows
//! it, must stay inside that folder: no absolute paths, no scheme, no `..` that climbs
//! out ([`parse`], by the text), and no symlink that leads out ([`Jail::open`], which
//! opens the file relative to the folder's descriptor without following a link out of
//! it, so that no file swapped for a symlink after a check is read). That keeps a build
//! step that takes uploaded assets from reading (or, on save, copying into its output)
//! host files it was never pointed at.
//!
//! Only regular files are read (never a device such as `/dev/zero`, a FIFO or a
//! folder), opened without blocking and checked on the open handle, through which
//! [`Opened`] then reads them, never more than the limit: a buffer's declared
//! `byteLength` exactly, an image's cap.

use std::io::Read as _;
use std::path::{Component, Path, PathBuf};

use base64::Engine as _;

use crate::error::{Error, ErrorKind, Result};
use crate::gltf::bytes::{Bytes, MAP_THRESHOLD};

/// A URI as a glTF document may hold it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Uri<'a> {
    /// `data:[mime][;name=value]*[;base64],…` with its MIME type.
    Data {
        /// The MIME type, possibly empty.
        mime: &'a str,
        /// The payload as written: base64, or percent-encoded bytes ([`decode_payload`]).
        payload: &'a str,
        /// Whether the payload is base64 (`;base64` ends the header).
        base64: bool,
    },
    /// A relative reference, percent-decoded, as a path relative to the asset's folder.
    Relative(PathBuf),
}

/// Parses a URI; `place` names it in errors (e.g. `/buffers/0/uri`).
pub fn parse<'a>(uri: &'a str, place: &str, allow_outside: bool) -> Result<Uri<'a>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest
            .split_once(',')
            .ok_or_else(|| Error::invalid(place, "data URI without a ',' between header and payload"))?;
        let (mime, base64) = data_header(header).ok_or_else(|| {
            Error::invalid(
                place,
                format!("data URI header {header:?} is not a MIME type, name=value parameters and an optional ;base64"),
            )
        })?;
        return Ok(Uri::Data { mime, payload, base64 });
    }
    let has_scheme = uri.split_once(':').is_some_and(|(scheme, _)| {
        !scheme.is_empty() && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) && scheme.len() > 1
    });
    if has_scheme {
        return Err(Error::new(ErrorKind::Unsupported, format!("URI {uri:?} is not a relative file reference"))
            .at(place)
            .hint("morphmix reads files next to the asset only; download the resource and reference it by a relative path"));
    }
    let decoded =
        percent_decode(uri).ok_or_else(|| Error::invalid(place, format!("URI {uri:?} has a malformed %-escape")))?;
    let path = PathBuf::from(decoded);
    if !allow_outside && escapes(&path) {
        return Err(Error::new(ErrorKind::Unsupported, format!("URI {uri:?} points outside the asset's folder"))
            .at(place)
            .hint("move the file beside the asset, or pass --allow-outside-uris if you trust this asset"));
    }
    Ok(Uri::Relative(path))
}

/// The folder that relative references must stay inside. The check and the open are one
/// step: the file is opened relative to the folder's descriptor, and a symlink on the way
/// is followed only while it stays inside (Linux's `openat2` with `RESOLVE_BENEATH`, or a
/// walk of the path one component at a time), so no swap of a file for a symlink between
/// a check and a later open can lead out.
#[derive(Debug, Clone)]
pub struct Jail {
    dir: PathBuf,
    allow_outside: bool,
}

/// Why a file beneath the folder was not opened.
#[derive(Debug)]
enum Refusal {
    /// The folder itself could not be opened.
    Folder(std::io::Error),
    /// The file could not be opened (missing, unreadable, a regular file where the path
    /// needs a folder, too many links).
    Io(std::io::Error),
    /// The path leads out of the folder: through a symlink, or by its own text.
    Escape {
        /// Whether a symlink took it out (else an absolute path or a `..` did).
        through_link: bool,
    },
}

impl Jail {
    /// A jail at `dir` (the empty path is the current folder). With `allow_outside`,
    /// [`Jail::open`] still requires regular files but lets paths leave the folder.
    pub fn new(dir: &Path, allow_outside: bool) -> Jail {
        let dir = if dir.as_os_str().is_empty() { PathBuf::from(".") } else { dir.to_path_buf() };
        Jail { dir, allow_outside }
    }

    /// The folder as given.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether paths may leave the folder.
    pub fn allows_outside(&self) -> bool {
        self.allow_outside
    }

    /// Opens `rel` (relative to the folder) for reading, inside the folder unless
    /// allowed, and checks on the open handle that it is a regular file: what is then
    /// read through [`Opened`] is the file that was checked. Symlinks that stay inside
    /// the folder are followed. `place` (a JSON pointer, or a recipe position) and `what`
    /// ("the external buffer") name it in errors.
    pub fn open(&self, rel: &Path, place: &str, what: &str) -> Result<Opened> {
        let joined = self.dir.join(rel);
        let cannot_read = |e: std::io::Error| {
            Error::new(ErrorKind::Io, format!("cannot read {what} {}: {e}", joined.display()))
                .at(place)
                .hint("keep the files an asset names beside it, under the names its URIs give")
        };
        let file = if self.allow_outside { open_path(&joined).map_err(Refusal::Io) } else { self.open_beneath(rel) };
        let file = match file {
            Ok(file) => file,
            Err(Refusal::Io(e)) => return Err(cannot_read(e)),
            Err(Refusal::Folder(e)) => {
                return Err(Error::io(&self.dir, &format!("open the folder of {what}"), e).at(place))
            }
            Err(Refusal::Escape { through_link }) => return Err(self.escape_error(rel, through_link, what).at(place)),
        };
        let meta = file.metadata().map_err(cannot_read)?;
        if !meta.is_file() {
            return Err(not_regular(&joined, &meta, what).at(place));
        }
        Ok(Opened { file, len: meta.len(), path: joined })
    }

    /// The error for a path that leads out of the folder, naming where it leads when
    /// that can still be told (the link may have changed since it was refused).
    fn escape_error(&self, rel: &Path, through_link: bool, what: &str) -> Error {
        let root = std::fs::canonicalize(&self.dir).unwrap_or_else(|_| self.dir.clone());
        if !through_link {
            return Error::new(
                ErrorKind::Unsupported,
                format!("{what} {} lies outside the folder {}", rel.display(), root.display()),
            )
            .hint("move the file into the folder, or pass --allow-outside-uris if you trust this input");
        }
        let message = match std::fs::canonicalize(self.dir.join(rel)) {
            Ok(target) if !target.starts_with(&root) => format!(
                "{what} {} resolves to {}, outside the folder {}",
                rel.display(),
                target.display(),
                root.display()
            ),
            _ => format!("{what} {} leads through a symlink outside the folder {}", rel.display(), root.display()),
        };
        Error::new(ErrorKind::Unsupported, message).hint(
            "a symlink leads out of the folder: copy the file in, or pass --allow-outside-uris if you trust this input",
        )
    }

    /// Opens `rel` beneath the folder, following only the symlinks that stay inside it.
    #[cfg(unix)]
    fn open_beneath(&self, rel: &Path) -> std::result::Result<std::fs::File, Refusal> {
        let root = beneath::open_folder(&self.dir).map_err(Refusal::Folder)?;
        #[cfg(target_os = "linux")]
        if !beneath::walk_forced() {
            match beneath::openat2(&root, rel) {
                Ok(file) => return Ok(file),
                Err(e) if !beneath::walk_decides(&e) => return Err(Refusal::Io(e)),
                // Unavailable, or refused for a reason the walk tells apart (an absolute
                // symlink back into the folder is followed, one out of it named).
                Err(_) => {}
            }
        }
        beneath::walk(&root, &self.dir, rel)
    }

    /// Opens `rel` after checking its canonical path: without descriptors relative to a
    /// folder, a file swapped between the check and the open is not caught.
    #[cfg(not(unix))]
    fn open_beneath(&self, rel: &Path) -> std::result::Result<std::fs::File, Refusal> {
        let canonical = std::fs::canonicalize(self.dir.join(rel)).map_err(Refusal::Io)?;
        let root = std::fs::canonicalize(&self.dir).map_err(Refusal::Folder)?;
        if !canonical.starts_with(&root) {
            return Err(Refusal::Escape { through_link: !escapes(rel) });
        }
        open_path(&canonical).map_err(Refusal::Io)
    }
}

/// A file opened for reading and checked to be a regular file: every read goes through
/// this handle, never through the path again.
#[derive(Debug)]
pub struct Opened {
    /// The open handle.
    pub file: std::fs::File,
    /// Its length, as the handle reported it when it was checked.
    pub len: u64,
    /// The path that names it in errors.
    pub path: PathBuf,
}

impl Opened {
    /// Opens the file at `path` (following symlinks wherever they lead) and checks that it
    /// is a regular file; `what` names it in errors.
    pub fn by_path(path: &Path, what: &str) -> Result<Opened> {
        let (file, len) = open_regular(path, what)?;
        Ok(Opened { file, len, path: path.to_path_buf() })
    }

    /// Reads the file within `limit`; `what` names it in errors ("the external buffer").
    /// One exact-size read fills the buffer.
    pub fn read(&self, limit: ReadLimit, what: &str) -> Result<Vec<u8>> {
        let (path, len) = (&self.path, self.len);
        let action = format!("read {what}");
        let want = match limit {
            ReadLimit::Exact(n) if len < n => {
                return Err(Error::new(
                    ErrorKind::InvalidAsset,
                    format!("{what} {} is {len} bytes, shorter than its declared byteLength {n}", path.display()),
                )
                .hint("the file is truncated, or the document's byteLength is wrong"))
            }
            ReadLimit::Exact(n) => n,
            ReadLimit::AtMost(cap, flag) if len > cap => {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!("{what} {} is {len} bytes, more than the cap of {cap} bytes", path.display()),
                )
                .hint(format!("raise the cap with {flag} if the file is what you expect")))
            }
            ReadLimit::AtMost(..) | ReadLimit::Whole => len,
        };
        let capacity = usize::try_from(want).map_err(|_| {
            Error::new(ErrorKind::Unsupported, format!("{what} is too large for this machine")).in_file(path)
        })?;
        let mut data = Vec::new();
        data.try_reserve_exact(capacity).map_err(|_| {
            Error::new(ErrorKind::Io, format!("{what} ({want} bytes) does not fit in memory")).in_file(path)
        })?;
        // One byte more than expected tells a file that grew under us from one that did
        // not; `take` bounds the read whatever the file does meanwhile.
        let bound = match limit {
            ReadLimit::Exact(n) => n,
            _ => want.saturating_add(1),
        };
        (&self.file).take(bound).read_to_end(&mut data).map_err(|e| Error::io(path, &action, e))?;
        let got = data.len() as u64;
        if got < want {
            return Err(Error::new(
                ErrorKind::Io,
                format!("{what} {} shrank while it was read ({got} of {want} bytes)", path.display()),
            ));
        }
        if got > want {
            return Err(Error::new(
                ErrorKind::Io,
                format!("{what} {} grew while it was read (past {want} bytes)", path.display()),
            ));
        }
        Ok(data)
    }

    /// Like [`Opened::read`], mapping the file instead when `map` is set and the bytes
    /// to load are at least [`MAP_THRESHOLD`] long (see [`Bytes`] for what mapping risks).
    pub fn load(&self, limit: ReadLimit, map: bool, what: &str) -> Result<Bytes> {
        let want = match limit {
            ReadLimit::Exact(n) if self.len >= n => Some(n),
            ReadLimit::Whole => Some(self.len),
            // Too short, or capped: `read` explains.
            _ => None,
        };
        match want.filter(|&n| map && n >= MAP_THRESHOLD) {
            Some(want) => Bytes::map(&self.file, want, &self.path, what),
            None => self.read(limit, what).map(Bytes::from),
        }
    }
}

/// Opening a path beneath a folder's descriptor without following a symlink out of it.
#[cfg(unix)]
mod beneath {
    use std::collections::VecDeque;
    use std::ffi::{CStr, CString, OsStr, OsString};
    use std::fs::File;
    use std::io;
    use std::os::fd::{AsFd as _, AsRawFd as _, BorrowedFd, FromRawFd as _, OwnedFd};
    use std::os::unix::ffi::{OsStrExt as _, OsStringExt as _};
    use std::os::unix::fs::OpenOptionsExt as _;
    use std::path::{Component, Path, PathBuf};

    use super::Refusal;

    /// How the file at the end of a path is opened: never blocking (a FIFO), never
    /// becoming the controlling terminal (a tty), closed on exec.
    const FILE_FLAGS: libc::c_int = libc::O_RDONLY | libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC;

    /// How the folder itself is opened: only to look names up in it (`O_PATH` where
    /// there is one, so that a folder one may search but not list still works).
    #[cfg(any(target_os = "linux", target_os = "android"))]
    const FOLDER_FLAGS: libc::c_int = libc::O_PATH | libc::O_DIRECTORY | libc::O_CLOEXEC;
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    const FOLDER_FLAGS: libc::c_int = libc::O_RDONLY | libc::O_DIRECTORY | libc::O_CLOEXEC;

    /// How a component on the way is opened, to be looked at before it is entered:
    /// without following a symlink and, where there is no `O_PATH` (which opens a symlink
    /// itself), as harmlessly as the file at the end.
    #[cfg(any(target_os = "linux", target_os = "android"))]
    const STEP_FLAGS: libc::c_int = libc::O_PATH | libc::O_NOFOLLOW | libc::O_CLOEXEC;
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    const STEP_FLAGS: libc::c_int = FILE_FLAGS | libc::O_NOFOLLOW;

    #[cfg(test)]
    thread_local! {
        /// Set by tests to open by the walk alone, as where `openat2` is missing.
        pub(super) static FORCE_WALK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    /// Whether a test asked for the walk alone on this thread.
    #[cfg(all(test, target_os = "linux"))]
    pub(super) fn walk_forced() -> bool {
        FORCE_WALK.with(std::cell::Cell::get)
    }

    #[cfg(all(not(test), target_os = "linux"))]
    pub(super) fn walk_forced() -> bool {
        false
    }

    /// The most symlinks one open follows: Linux's own limit (`MAXSYMLINKS`).
    pub(super) const MAX_LINKS: usize = 40;

    /// How often one walk tries a name again that was a symlink when it was opened but no
    /// symlink when it was read: something renamed over it between the two calls.
    const MAX_RETRIES: usize = 64;

    /// Opens the folder itself (following symlinks: it is the folder the caller named).
    pub(super) fn open_folder(dir: &Path) -> io::Result<File> {
        let mut options = std::fs::OpenOptions::new();
        options.read(true).custom_flags(FOLDER_FLAGS);
        options.open(dir)
    }

    fn c_name(name: &OsStr) -> io::Result<CString> {
        CString::new(name.as_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "the path holds a NUL byte"))
    }

    /// Whether an `openat2` failure is one the walk decides instead: `openat2` missing
    /// (before Linux 5.6, or filtered by seccomp), its flags unknown, a race it asks to
    /// retry, or a path that it refuses (out of the folder, a magic link, too many links)
    /// where the walk follows an absolute symlink back into the folder and names the rest.
    #[cfg(target_os = "linux")]
    pub(super) fn walk_decides(e: &io::Error) -> bool {
        matches!(
            e.raw_os_error(),
            Some(libc::ENOSYS | libc::EPERM | libc::EINVAL | libc::E2BIG | libc::EAGAIN | libc::EXDEV | libc::ELOOP)
        )
    }

    /// Opens `rel` beneath `root` with `openat2(RESOLVE_BENEATH | RESOLVE_NO_MAGICLINKS)`:
    /// the kernel refuses, as one step with the open, any path or symlink leading out.
    #[cfg(target_os = "linux")]
    pub(super) fn openat2(root: &File, rel: &Path) -> io::Result<File> {
        let rel = if rel.as_os_str().is_empty() { Path::new(".") } else { rel };
        let path = c_name(rel.as_os_str())?;
        // SAFETY: `open_how` is three integers, for which all zeros is a valid value.
        let mut how: libc::open_how = unsafe { std::mem::zeroed() };
        how.flags = FILE_FLAGS as u64;
        how.resolve = libc::RESOLVE_BENEATH | libc::RESOLVE_NO_MAGICLINKS;
        loop {
            // SAFETY: `root` is an open descriptor, `path` a NUL-terminated string and
            // `how` an `open_how` of the size passed; all outlive the call, which only
            // reads them.
            let fd = unsafe {
                libc::syscall(
                    libc::SYS_openat2,
                    root.as_raw_fd(),
                    path.as_ptr(),
                    &how as *const libc::open_how,
                    std::mem::size_of::<libc::open_how>(),
                )
            };
            match libc::c_int::try_from(fd) {
                // SAFETY: the call returned a new descriptor, which nothing else owns.
                Ok(fd) if fd >= 0 => return Ok(File::from(unsafe { OwnedFd::from_raw_fd(fd) })),
                _ => {}
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }

    fn openat(dir: BorrowedFd<'_>, name: &CStr, flags: libc::c_int) -> io::Result<File> {
        loop {
            // SAFETY: `dir` is an open descriptor and `name` a NUL-terminated string, both
            // alive for the call; without O_CREAT no mode argument is read.
            let fd = unsafe { libc::openat(dir.as_raw_fd(), name.as_ptr(), flags) };
            if fd >= 0 {
                // SAFETY: the call returned a new descriptor, which nothing else owns.
                return Ok(File::from(unsafe { OwnedFd::from_raw_fd(fd) }));
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }

    /// The target of the symlink `name` in `dir`; `EINVAL` when it is not a symlink.
    fn readlinkat(dir: BorrowedFd<'_>, name: &CStr) -> io::Result<OsString> {
        let mut buf = vec![0u8; 4096];
        loop {
            // SAFETY: `buf` is writable for `buf.len()` bytes, `name` is NUL-terminated and
            // `dir` is open; the call writes at most `buf.len()` bytes.
            let n = unsafe { libc::readlinkat(dir.as_raw_fd(), name.as_ptr(), buf.as_mut_ptr().cast(), buf.len()) };
            let Ok(n) = usize::try_from(n) else {
                return Err(io::Error::last_os_error());
            };
            // A full buffer may have cut the target short.
            if n < buf.len() {
                buf.truncate(n);
                return Ok(OsString::from_vec(buf));
            }
            if buf.len() >= 1 << 16 {
                return Err(io::Error::from_raw_os_error(libc::ENAMETOOLONG));
            }
            buf.resize(buf.len() * 2, 0);
        }
    }

    /// Puts `path`'s components before the ones still to walk; `None` when it is absolute.
    fn prepend(pending: &mut VecDeque<OsString>, path: &Path) -> Option<()> {
        let mut names = Vec::new();
        for component in path.components() {
            match component {
                Component::Normal(name) => names.push(name.to_os_string()),
                Component::ParentDir => names.push(OsString::from("..")),
                Component::CurDir => {}
                Component::RootDir | Component::Prefix(_) => return None,
            }
        }
        for name in names.into_iter().rev() {
            pending.push_front(name);
        }
        Some(())
    }

    /// What of the absolute symlink target `target` lies below the folder `dir`, by the
    /// folder's canonical path or its path as given: where the walk goes on from the
    /// folder's descriptor. Whatever this finds, the walk never leaves that descriptor.
    fn below_folder(dir: &Path, target: &Path) -> Option<PathBuf> {
        [std::fs::canonicalize(dir).ok(), std::path::absolute(dir).ok()]
            .into_iter()
            .flatten()
            .find_map(|prefix| target.strip_prefix(prefix).ok().map(Path::to_path_buf))
    }

    /// Opens `rel` beneath `root` (the folder `dir`) one component at a time, each with
    /// `O_NOFOLLOW`: a folder on the way is checked to be one before it is entered, every
    /// symlink met is read and its target walked again from where it lies (an absolute one
    /// from `root`, when it points below the folder), and `..` never goes above `root`. At
    /// most [`MAX_LINKS`] symlinks are followed. A path that ends on a folder returns it,
    /// for the caller's regular-file check to refuse.
    pub(super) fn walk(root: &File, dir: &Path, rel: &Path) -> Result<File, Refusal> {
        let mut pending = VecDeque::new();
        prepend(&mut pending, rel).ok_or(Refusal::Escape { through_link: false })?;
        // The folders entered below `root`, innermost last: what `..` goes back through.
        let mut entered: Vec<File> = Vec::new();
        let (mut links, mut retries, mut links_first) = (0, 0, false);
        while let Some(name) = pending.pop_front() {
            if name == ".." {
                entered.pop().ok_or(Refusal::Escape { through_link: links > 0 })?;
                continue;
            }
            let here = entered.last().unwrap_or(root).as_fd();
            let c = c_name(&name).map_err(Refusal::Io)?;
            let last = pending.is_empty();
            let target = match step(here, &c, last, links_first).map_err(Refusal::Io)? {
                Step::Opened(file) if last => return Ok(file),
                Step::Opened(file) => {
                    entered.push(file);
                    continue;
                }
                Step::Link(target) => PathBuf::from(target),
                Step::Changed => {
                    retries += 1;
                    if retries > MAX_RETRIES {
                        return Err(Refusal::Io(io::Error::other(
                            "it kept changing between a symlink and something else while it was opened",
                        )));
                    }
                    // The other order next time: a swap timed to fall between the two
                    // calls every time falls on one of them instead.
                    links_first = !links_first;
                    pending.push_front(name);
                    continue;
                }
            };
            links += 1;
            if links > MAX_LINKS {
                return Err(Refusal::Io(io::Error::from_raw_os_error(libc::ELOOP)));
            }
            if target.is_absolute() {
                let below = below_folder(dir, &target).ok_or(Refusal::Escape { through_link: true })?;
                entered.clear();
                prepend(&mut pending, &below).ok_or(Refusal::Escape { through_link: true })?;
            } else {
                prepend(&mut pending, &target).ok_or(Refusal::Escape { through_link: true })?;
            }
        }
        match entered.pop() {
            Some(file) => Ok(file),
            None => root.try_clone().map_err(Refusal::Io),
        }
    }

    /// What one component of a path is.
    enum Step {
        /// Opened: the file at the end (of any type, for the caller to check), or a
        /// folder on the way.
        Opened(File),
        /// A symlink, with its target.
        Link(OsString),
        /// A symlink when opened and none when read: renamed over between the two calls.
        Changed,
    }

    /// Opens the component `name` of folder `here` without following a symlink (the last
    /// component of a path as the file to read, any other only if it is a folder), or
    /// reads it as a symlink: first, when `links_first`.
    fn step(here: BorrowedFd<'_>, name: &CStr, last: bool, links_first: bool) -> io::Result<Step> {
        if links_first {
            match readlinkat(here, name) {
                Ok(target) => return Ok(Step::Link(target)),
                Err(e) if e.raw_os_error() == Some(libc::EINVAL) => {}
                Err(e) => return Err(e),
            }
        }
        // With O_PATH a symlink opens as itself; without, it fails to open (ELOOP on Linux
        // and macOS, EMLINK on FreeBSD). Either way it is then read.
        let failure = match openat(here, name, if last { FILE_FLAGS | libc::O_NOFOLLOW } else { STEP_FLAGS }) {
            Ok(file) if last => return Ok(Step::Opened(file)),
            Ok(file) => {
                let kind = file.metadata()?.file_type();
                if kind.is_dir() {
                    return Ok(Step::Opened(file));
                }
                if !kind.is_symlink() {
                    return Err(io::Error::from_raw_os_error(libc::ENOTDIR));
                }
                None
            }
            Err(e) => Some(e),
        };
        let was_link = failure.as_ref().is_none_or(|e| matches!(e.raw_os_error(), Some(libc::ELOOP | libc::EMLINK)));
        match readlinkat(here, name) {
            Ok(target) => Ok(Step::Link(target)),
            Err(e) if e.raw_os_error() == Some(libc::EINVAL) && was_link => Ok(Step::Changed),
            Err(e) => Err(failure.unwrap_or(e)),
        }
    }
}

/// How much of a file [`read_regular`] may read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadLimit {
    /// Exactly this many bytes: a shorter file is an error, a longer one is read only
    /// this far (a buffer's `byteLength`).
    Exact(u64),
    /// At most this many bytes: a longer file is an error (an image's cap). The `&str`
    /// names the flag that raises the cap.
    AtMost(u64, &'static str),
    /// The whole file (the asset or recipe the user named).
    Whole,
}

/// The default cap on one image file read from beside an asset, or one painted mask
/// texture: 256 MiB, far above any real texture (an 8K × 8K RGBA PNG is at most 256 MiB
/// uncompressed, and compressed files are smaller).
pub const DEFAULT_MAX_IMAGE_BYTES: u64 = 256 << 20;

fn not_regular(path: &Path, meta: &std::fs::Metadata, what: &str) -> Error {
    let kind = file_kind(meta);
    Error::new(ErrorKind::Unsupported, format!("{what} {} is {kind}, not a regular file", path.display()))
        .hint("morphmix reads only regular files; point the URI at the file itself")
}

fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symlink"
    } else {
        "not a file"
    }
}

/// Reads the regular file at `path` within `limit` (see [`Opened::read`]); `what` names
/// it in errors ("the asset", "the mask texture"). For a file a user named: a file that a
/// document or recipe names is opened through its [`Jail`].
pub fn read_regular(path: &Path, limit: ReadLimit, what: &str) -> Result<Vec<u8>> {
    Opened::by_path(path, what)?.read(limit, what)
}

/// Like [`read_regular`], mapping the file instead when `map` is set and the bytes to
/// load are at least [`MAP_THRESHOLD`] long (see [`Opened::load`]).
pub fn load_regular(path: &Path, limit: ReadLimit, map: bool, what: &str) -> Result<Bytes> {
    Opened::by_path(path, what)?.load(limit, map, what)
}

/// Opens a regular file for reading, without blocking (so that a FIFO cannot hang the
/// open), and returns it with its length as the open handle reports it; anything else (a
/// FIFO, a device, a folder) is refused.
pub fn open_regular(path: &Path, what: &str) -> Result<(std::fs::File, u64)> {
    let action = format!("read {what}");
    let file = open_path(path).map_err(|e| Error::io(path, &action, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, &action, e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta, what).in_file(path));
    }
    Ok((file, meta.len()))
}

/// Opens `path` for reading, following symlinks, without blocking and without making a
/// terminal the controlling one.
fn open_path(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    options.open(path)
}

/// Reads the next `n` bytes of `file` into a new buffer of exactly that size; a file
/// that ends sooner (it shrank after it was opened) is an error.
pub fn read_from(file: &std::fs::File, path: &Path, n: u64, what: &str) -> Result<Vec<u8>> {
    let capacity = usize::try_from(n).map_err(|_| {
        Error::new(ErrorKind::Unsupported, format!("{what} is too large for this machine")).in_file(path)
    })?;
    let mut data = Vec::new();
    data.try_reserve_exact(capacity)
        .map_err(|_| Error::new(ErrorKind::Io, format!("{what} ({n} bytes) does not fit in memory")).in_file(path))?;
    file.take(n).read_to_end(&mut data).map_err(|e| Error::io(path, &format!("read {what}"), e))?;
    if (data.len() as u64) < n {
        return Err(Error::new(ErrorKind::Io, format!("{what} {} shrank while it was read", path.display())));
    }
    Ok(data)
}

/// Checks that `file` has nothing left to read (it did not grow after it was opened).
pub fn expect_end(file: &std::fs::File, path: &Path, what: &str) -> Result<()> {
    let mut byte = [0u8; 1];
    match (&*file).read(&mut byte) {
        Ok(0) => Ok(()),
        Ok(_) => Err(Error::new(ErrorKind::Io, format!("{what} {} grew while it was read", path.display()))),
        Err(e) => Err(Error::io(path, &format!("read {what}"), e)),
    }
}

/// Decodes a data URI's base64 payload.
pub fn decode_data(payload: &str, place: &str) -> Result<Vec<u8>> {
    base64::engine::general_purpose::STANDARD
        .decode(payload.trim())
        .map_err(|e| Error::invalid(place, format!("data URI payload is not valid base64: {e}")))
}

/// The MIME type of a data URI's header and whether its payload is base64, as RFC 2397
/// (and the Khronos validator's URI parser) reads it: an empty type or one with exactly
/// one `/`, then `;name=value` parameters, then `;base64` last if at all; `None` when
/// the header is not of that form.
fn data_header(header: &str) -> Option<(&str, bool)> {
    let (header, base64) = match header.strip_suffix(";base64") {
        Some(rest) => (rest, true),
        None => (header, false),
    };
    let mut parts = header.split(';');
    let mime = parts.next().unwrap_or_default();
    if !mime.is_empty() && mime.matches('/').count() != 1 {
        return None;
    }
    parts.all(|parameter| parameter.contains('=')).then_some((mime, base64))
}

/// Decodes a data URI's payload ([`Uri::Data`]): base64 when `base64`, otherwise bytes
/// as written with `%XX` escapes decoded.
pub fn decode_payload(payload: &str, base64: bool, place: &str) -> Result<Vec<u8>> {
    if base64 {
        return decode_data(payload, place);
    }
    let bytes = payload.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let byte = payload.get(i + 1..i + 3).and_then(|hex| u8::from_str_radix(hex, 16).ok()).ok_or_else(|| {
                Error::invalid(place, format!("data URI payload has a malformed %-escape at character {i}"))
            })?;
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    Ok(out)
}

/// Encodes bytes as a base64 data URI.
pub fn encode_data(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

/// True when a relative path is absolute or climbs above its starting folder.
pub fn escapes(path: &Path) -> bool {
    let mut depth = 0i32;
    for component in path.components() {
        match component {
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::ParentDir => {
                depth -= 1;
                if depth < 0 {
                    return true;
                }
            }
            Component::RootDir | Component::Prefix(_) => return true,
        }
    }
    false
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Guesses an image MIME type from its first bytes, for embedding files into a GLB.
pub fn sniff_image_mime(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else if bytes.starts_with(b"\xABKTX 20\xBB\r\n\x1A\n") {
        Some("image/ktx2")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_uris_resolve_and_escapes_are_refused() {
        let cases: &[(&str, Option<&str>)] = &[
            ("a.bin", Some("a.bin")),
            ("sub/dir/a%20b.bin", Some("sub/dir/a b.bin")),
            ("sub/../a.bin", Some("sub/../a.bin")),
            ("../a.bin", None),
            ("sub/../../a.bin", None),
            ("/etc/passwd", None),
            ("file:///etc/passwd", None),
            ("https://example.com/a.bin", None),
            ("bad%zz.bin", None),
        ];
        for &(uri, expected) in cases {
            let got = parse(uri, "/buffers/0/uri", false);
            match expected {
                Some(path) => assert_eq!(got.unwrap(), Uri::Relative(PathBuf::from(path)), "{uri}"),
                None => assert!(got.is_err(), "{uri} should be refused"),
            }
        }
        assert!(parse("../a.bin", "/buffers/0/uri", true).is_ok());
    }

    #[test]
    fn data_uris_decode() {
        let uri = encode_data("application/octet-stream", &[1, 2, 3, 250]);
        match parse(&uri, "/buffers/0/uri", false).unwrap() {
            Uri::Data { mime, payload, base64 } => {
                assert_eq!((mime, base64), ("application/octet-stream", true));
                assert_eq!(decode_data(payload, "x").unwrap(), vec![1, 2, 3, 250]);
            }
            other => panic!("not a data URI: {other:?}"),
        }
        // Percent-encoded payloads, and headers with parameters.
        let plain = parse("data:application/gltf-buffer;x=y,0%FF", "p", false).unwrap();
        assert_eq!(plain, Uri::Data { mime: "application/gltf-buffer", payload: "0%FF", base64: false });
        assert_eq!(decode_payload("0%FFa", false, "p").unwrap(), b"0\xFFa");
        assert!(decode_payload("0%F", false, "p").is_err());
        assert!(parse("data:,", "p", false).is_ok());
        for malformed in ["data:application/octet-stream;;base64,AA==", "data:octet;base64,AA==", "data:a/b/c,0"] {
            assert!(parse(malformed, "p", false).is_err(), "{malformed}");
        }
    }

    /// A folder `jail/` holding `a.bin`, `sub/b.bin`, and beside it `host/secret.bin`.
    #[cfg(unix)]
    fn layout() -> (tempfile::TempDir, PathBuf, PathBuf) {
        let root = tempfile::tempdir().unwrap();
        let (jail, host) = (root.path().join("jail"), root.path().join("host"));
        std::fs::create_dir_all(jail.join("sub")).unwrap();
        std::fs::create_dir(&host).unwrap();
        std::fs::write(jail.join("a.bin"), b"inside a").unwrap();
        std::fs::write(jail.join("sub/b.bin"), b"inside b").unwrap();
        std::fs::write(host.join("secret.bin"), b"SECRET").unwrap();
        (root, jail, host)
    }

    /// Runs `f` once through `openat2` (where there is one) and once through the walk alone.
    #[cfg(unix)]
    fn both_ways(f: impl Fn(&str)) {
        for (way, force) in [("openat2", false), ("walk", true)] {
            beneath::FORCE_WALK.with(|c| c.set(force));
            f(way);
        }
        beneath::FORCE_WALK.with(|c| c.set(false));
    }

    #[cfg(unix)]
    fn read_in(jail: &Path, rel: &str) -> Result<Vec<u8>> {
        Jail::new(jail, false)
            .open(Path::new(rel), "/buffers/0/uri", "the external buffer")?
            .read(ReadLimit::Whole, "x")
    }

    #[test]
    #[cfg(unix)]
    fn symlinks_that_stay_inside_are_followed() {
        use std::os::unix::fs::symlink;
        let (_root, jail, _) = layout();
        symlink("a.bin", jail.join("rel.bin")).unwrap();
        symlink("../a.bin", jail.join("sub/up.bin")).unwrap();
        symlink(jail.join("sub/b.bin"), jail.join("abs.bin")).unwrap();
        symlink("sub", jail.join("subdir")).unwrap();
        symlink("rel.bin", jail.join("chain.bin")).unwrap();
        symlink("sub/up.bin", jail.join("chain2.bin")).unwrap();
        symlink(".", jail.join("here")).unwrap();
        let cases = [
            ("a.bin", "inside a"),
            ("./sub/../a.bin", "inside a"),
            ("rel.bin", "inside a"),
            ("sub/up.bin", "inside a"),
            ("abs.bin", "inside b"),
            ("subdir/b.bin", "inside b"),
            ("subdir/../a.bin", "inside a"),
            ("chain.bin", "inside a"),
            ("chain2.bin", "inside a"),
            ("here/here/sub/b.bin", "inside b"),
        ];
        both_ways(|way| {
            for (rel, want) in cases {
                let got = read_in(&jail, rel).unwrap_or_else(|e| panic!("{way}: {rel}: {e}"));
                assert_eq!(got, want.as_bytes(), "{way}: {rel}");
            }
        });
    }

    #[test]
    #[cfg(unix)]
    fn paths_and_symlinks_that_lead_out_are_refused() {
        use std::os::unix::fs::symlink;
        let (_root, jail, host) = layout();
        symlink(host.join("secret.bin"), jail.join("abs.bin")).unwrap();
        symlink("../host/secret.bin", jail.join("rel.bin")).unwrap();
        symlink("../../host/secret.bin", jail.join("sub/deep.bin")).unwrap();
        symlink(&host, jail.join("hostdir")).unwrap();
        symlink("..", jail.join("parent")).unwrap();
        symlink("/etc/passwd", jail.join("passwd")).unwrap();
        symlink("/dev/zero", jail.join("zero")).unwrap();
        symlink("abs.bin", jail.join("via.bin")).unwrap();
        // Relative to where it lies, not to the folder: `sub/../..` climbs out.
        symlink("../..", jail.join("sub/up2")).unwrap();
        let link_cases = [
            "abs.bin",
            "rel.bin",
            "sub/deep.bin",
            "hostdir/secret.bin",
            "parent/host/secret.bin",
            "passwd",
            "zero",
            "via.bin",
            "sub/up2/host/secret.bin",
        ];
        let path_cases = ["../host/secret.bin", "sub/../../host/secret.bin", "/etc/passwd", "/dev/zero"];
        both_ways(|way| {
            for rel in link_cases.iter().chain(&path_cases) {
                let e = read_in(&jail, rel).expect_err(&format!("{way}: {rel}"));
                let text = e.to_string();
                assert!(text.contains("outside the folder"), "{way}: {rel}: {text}");
                assert!(text.contains("--allow-outside-uris"), "{way}: {rel}: {text}");
                assert!(text.contains("/buffers/0/uri"), "{way}: {rel}: {text}");
                assert_eq!(text.contains("symlink"), link_cases.contains(rel), "{way}: {rel}: {text}");
            }
        });
        // Allowed, a link out is followed, and `..` and absolute paths are read.
        let allowed = Jail::new(&jail, true);
        for rel in ["abs.bin", "../host/secret.bin", host.join("secret.bin").to_str().unwrap()] {
            let file = allowed.open(Path::new(rel), "p", "the file").unwrap();
            assert_eq!(file.read(ReadLimit::Whole, "the file").unwrap(), b"SECRET", "{rel}");
        }
    }

    #[test]
    #[cfg(unix)]
    fn what_is_not_a_regular_file_is_refused_without_hanging() {
        use std::os::unix::fs::symlink;
        let (_root, jail, _) = layout();
        let fifo = std::ffi::CString::new(jail.join("fifo").into_os_string().into_encoded_bytes()).unwrap();
        // SAFETY: `fifo` is a NUL-terminated path, alive for the call.
        assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o644) }, 0);
        symlink("fifo", jail.join("to_fifo")).unwrap();
        let started = std::time::Instant::now();
        both_ways(|way| {
            for (rel, kind) in [
                ("fifo", "is a FIFO"),
                ("to_fifo", "is a FIFO"),
                ("sub", "is a folder"),
                ("sub/..", "is a folder"),
                ("", "is a folder"),
                ("a.bin/x", "Not a directory"),
                ("missing.bin", "No such file"),
            ] {
                let e = read_in(&jail, rel).expect_err(&format!("{way}: {rel}"));
                assert!(e.to_string().contains(kind), "{way}: {rel}: {e}");
            }
            // A device, in a folder that holds it.
            let e = Jail::new(Path::new("/dev"), false).open(Path::new("null"), "p", "the file").unwrap_err();
            assert!(e.to_string().contains("is a character device"), "{way}: {e}");
        });
        assert!(started.elapsed() < std::time::Duration::from_secs(5));
    }

    #[test]
    #[cfg(unix)]
    fn symlink_loops_are_bounded() {
        use std::os::unix::fs::symlink;
        let (_root, jail, _) = layout();
        symlink("loop", jail.join("loop")).unwrap();
        symlink("pong", jail.join("ping")).unwrap();
        symlink("ping", jail.join("pong")).unwrap();
        symlink("./sub/../dirloop/x", jail.join("dirloop")).unwrap();
        // A chain exactly as long as the bound is followed; one link more is refused.
        let mut name = String::from("a.bin");
        for i in 0..beneath::MAX_LINKS {
            let next = format!("c{i}");
            symlink(&name, jail.join(&next)).unwrap();
            name = next;
        }
        symlink(&name, jail.join("too_long")).unwrap();
        both_ways(|way| {
            for rel in ["loop", "ping", "dirloop", "too_long"] {
                let e = read_in(&jail, rel).expect_err(&format!("{way}: {rel}"));
                assert!(e.to_string().contains("symbolic links"), "{way}: {rel}: {e}");
            }
            assert_eq!(read_in(&jail, &name).unwrap(), b"inside a", "{way}");
        });
    }

    /// The walk alone under the swap that `openat2` is tested with end to end
    /// (tests/it/io_security.rs): a name turned between a file and a symlink out.
    #[test]
    #[cfg(unix)]
    fn the_walk_never_reads_a_file_swapped_for_a_symlink_out() {
        use std::os::unix::fs::symlink;
        use std::sync::atomic::{AtomicBool, Ordering};
        let (_root, jail, host) = layout();
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let swapper = {
            let (stop, jail, host) = (stop.clone(), jail.clone(), host.clone());
            std::thread::spawn(move || {
                let (file, link) = (jail.join("a.bin"), jail.join(".link"));
                symlink(host.join("secret.bin"), &link).unwrap();
                let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
                let (file_c, link_c) = (c(&file), c(&link));
                let mut swaps = 0usize;
                while !stop.load(Ordering::Relaxed) && swaps < 2_000_000 {
                    // One exchange of the two names where there is one; elsewhere each
                    // version is made anew and renamed into place.
                    #[cfg(target_os = "linux")]
                    // SAFETY: both are NUL-terminated paths, alive for the call.
                    let exchanged = unsafe {
                        libc::renameat2(
                            libc::AT_FDCWD,
                            file_c.as_ptr(),
                            libc::AT_FDCWD,
                            link_c.as_ptr(),
                            libc::RENAME_EXCHANGE,
                        )
                    } == 0;
                    #[cfg(not(target_os = "linux"))]
                    let exchanged = {
                        let _ = (&file_c, &link_c);
                        false
                    };
                    if !exchanged {
                        let tmp = jail.join(".tmp");
                        let _ = std::fs::remove_file(&tmp);
                        if swaps.is_multiple_of(2) {
                            symlink(host.join("secret.bin"), &tmp).unwrap();
                        } else {
                            std::fs::write(&tmp, b"inside a").unwrap();
                        }
                        std::fs::rename(&tmp, &file).unwrap();
                    }
                    swaps += 1;
                }
                swaps
            })
        };
        beneath::FORCE_WALK.with(|c| c.set(true));
        let (mut inside, mut refused) = (0, 0);
        let started = std::time::Instant::now();
        let mut loads = 0;
        while loads < 2000 || ((inside == 0 || refused == 0) && started.elapsed().as_secs() < 30) {
            loads += 1;
            match read_in(&jail, "a.bin") {
                Ok(bytes) => {
                    assert_eq!(bytes, b"inside a");
                    inside += 1;
                }
                Err(e) => {
                    assert!(e.to_string().contains("outside the folder"), "{e}");
                    refused += 1;
                }
            }
        }
        beneath::FORCE_WALK.with(|c| c.set(false));
        stop.store(true, Ordering::Relaxed);
        let swaps = swapper.join().unwrap();
        assert!(inside > 0 && refused > 0, "the race did not run both ways: {inside} read, {refused} refused");
        eprintln!("the walk: {loads} opens over {swaps} swaps, {inside} read inside, {refused} refused");
    }
}
