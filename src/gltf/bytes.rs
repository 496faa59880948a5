//! The bytes of a loaded file: read into memory, or mapped from the file.
//!
//! Mapping a large GLB costs a millisecond where reading it costs tens (the kernel copies
//! every page into a fresh allocation); decoding then touches only the pages it reads,
//! and saving writes the untouched bytes straight from the page cache. The price is the
//! memory map's contract: if another process shrinks the file while it is mapped, the
//! next read of a lost page stops the process with `SIGBUS` (the `morphmix` binary turns
//! that into an error message). So mapping is opt-in ([`super::LoadOptions::map_files`]),
//! and `morphmix serve`, which reads assets that an exporter rewrites in place, never maps.

use std::fs::File;
use std::ops::{Deref, Range};
use std::path::Path;
use std::sync::Arc;

use crate::error::{Error, ErrorKind, Result};

/// Files smaller than this are read: mapping them saves nothing measurable.
pub const MAP_THRESHOLD: u64 = 1 << 20;

/// Immutable bytes, owned or mapped; derefs to the slice.
#[derive(Clone)]
pub struct Bytes(Repr);

#[derive(Clone)]
enum Repr {
    Owned(Vec<u8>),
    Mapped { map: Arc<memmap2::Mmap>, range: Range<usize> },
}

impl Bytes {
    /// Maps the first `len` bytes of `file` (which the caller opened and checked is a
    /// regular file at least that long). `path` names it in errors.
    pub fn map(file: &File, len: u64, path: &Path, what: &str) -> Result<Bytes> {
        let len = usize::try_from(len).map_err(|_| {
            Error::new(ErrorKind::Unsupported, format!("{what} is too large for this machine")).in_file(path)
        })?;
        // SAFETY: the map is read-only and private. Another process changing the file
        // meanwhile changes what later reads see (as with reading it in pieces); one that
        // shrinks it makes reads past the new end raise SIGBUS, which is why mapping is
        // opt-in and the binary reports that signal as an error.
        let map = unsafe { memmap2::MmapOptions::new().len(len).map(file) }
            .map_err(|e| Error::io(path, &format!("map {what} into memory"), e))?;
        Ok(Bytes(Repr::Mapped { map: Arc::new(map), range: 0..len }))
    }

    /// The sub-range `range` of these bytes, sharing a map instead of copying it.
    /// `None` when the range is out of bounds.
    pub fn slice(&self, range: Range<usize>) -> Option<Bytes> {
        if range.start > range.end || range.end > self.len() {
            return None;
        }
        Some(match &self.0 {
            Repr::Owned(v) => Bytes(Repr::Owned(v[range].to_vec())),
            Repr::Mapped { map, range: r } => {
                Bytes(Repr::Mapped { map: Arc::clone(map), range: r.start + range.start..r.start + range.end })
            }
        })
    }

    /// Shortens the bytes to `len` (no effect when they are shorter).
    pub fn truncate(&mut self, len: usize) {
        match &mut self.0 {
            Repr::Owned(v) => v.truncate(len),
            Repr::Mapped { range, .. } => range.end = range.end.min(range.start + len),
        }
    }

    /// True when the bytes are a map of a file.
    pub fn is_mapped(&self) -> bool {
        matches!(self.0, Repr::Mapped { .. })
    }
}

impl From<Vec<u8>> for Bytes {
    fn from(v: Vec<u8>) -> Bytes {
        Bytes(Repr::Owned(v))
    }
}

impl Default for Bytes {
    fn default() -> Bytes {
        Bytes(Repr::Owned(Vec::new()))
    }
}

impl Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match &self.0 {
            Repr::Owned(v) => v,
            Repr::Mapped { map, range } => &map[range.clone()],
        }
    }
}

impl AsRef<[u8]> for Bytes {
    fn as_ref(&self) -> &[u8] {
        self
    }
}

impl std::fmt::Debug for Bytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let how = if self.is_mapped() { "mapped" } else { "owned" };
        write!(f, "Bytes({} bytes, {how})", self.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn a_mapped_slice_reads_the_file_bytes_and_truncates_within_itself() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.bin");
        let content: Vec<u8> = (0..=255u8).cycle().take(5000).collect();
        std::fs::File::create(&path).unwrap().write_all(&content).unwrap();
        let file = File::open(&path).unwrap();
        let whole = Bytes::map(&file, 5000, &path, "the test file").unwrap();
        assert!(whole.is_mapped());
        assert_eq!(&whole[..], &content[..]);
        let mut part = whole.slice(100..4000).unwrap();
        assert_eq!(&part[..], &content[100..4000]);
        part.truncate(10);
        assert_eq!(&part[..], &content[100..110]);
        part.truncate(50);
        assert_eq!(part.len(), 10, "truncating never grows");
        assert!(whole.slice(10..5001).is_none());
        let owned = Bytes::from(content.clone()).slice(4990..5000).unwrap();
        assert_eq!(&owned[..], &content[4990..]);
    }
}
