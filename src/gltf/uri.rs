//! URIs of buffers and images: data URIs and relative references (glTF 2.0 §2.8), and
//! the one way morphmix reads a file that a document or recipe names.
//!
//! A relative URI is resolved against the asset's folder and, unless the caller allows
//! it, must stay inside that folder: no absolute paths, no scheme, no `..` that climbs
//! out ([`parse`], by the text), and no symlink that leads out ([`Jail::resolve`], by
//! the canonical path). That keeps a build step that takes uploaded assets from reading
//! (or, on save, copying into its output) host files it was never pointed at.
//!
//! [`read_regular`] reads only regular files (never a device such as `/dev/zero`, a
//! FIFO or a folder), opened without blocking and checked again on the open handle, and
//! never more than its limit: a buffer's declared `byteLength` exactly, an image's cap.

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

/// The folder that relative references must stay inside, compared by canonical path so
/// that a symlink inside the folder cannot lead out of it.
#[derive(Debug, Clone)]
pub struct Jail {
    dir: PathBuf,
    allow_outside: bool,
}

impl Jail {
    /// A jail at `dir` (the empty path is the current folder). With `allow_outside`,
    /// [`Jail::resolve`] still requires regular files but lets paths leave the folder.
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

    /// The canonical path of `rel` (relative to the folder), checked to lie inside the
    /// folder's canonical path (unless allowed) and to be a regular file. `place` (a
    /// JSON pointer, or a recipe position) and `what` ("the external buffer") name it
    /// in errors.
    pub fn resolve(&self, rel: &Path, place: &str, what: &str) -> Result<PathBuf> {
        let joined = self.dir.join(rel);
        let canonical = std::fs::canonicalize(&joined).map_err(|e| {
            Error::new(ErrorKind::Io, format!("cannot read {what} {}: {e}", joined.display()))
                .at(place)
                .hint("keep the files an asset names beside it, under the names its URIs give")
        })?;
        if !self.allow_outside {
            let root = std::fs::canonicalize(&self.dir)
                .map_err(|e| Error::io(&self.dir, "resolve the asset's folder", e).at(place))?;
            if !canonical.starts_with(&root) {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!(
                        "{what} {} resolves to {}, outside the folder {}",
                        rel.display(),
                        canonical.display(),
                        root.display()
                    ),
                )
                .at(place)
                .hint("a symlink leads out of the folder: copy the file in, or pass --allow-outside-uris if you trust this input"));
            }
        }
        let meta = std::fs::metadata(&canonical).map_err(|e| {
            Error::new(ErrorKind::Io, format!("cannot read {what} {}: {e}", joined.display())).at(place)
        })?;
        if !meta.is_file() {
            return Err(not_regular(&joined, &meta, what).at(place));
        }
        Ok(canonical)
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

/// Reads a regular file within `limit`; `what` names it in errors ("the asset", "the
/// external buffer"). The file is opened without blocking (so a FIFO swapped in after a
/// check cannot hang the open) and its type and length are taken from the open handle,
/// so what is read is what was checked. One exact-size read fills the buffer.
pub fn read_regular(path: &Path, limit: ReadLimit, what: &str) -> Result<Vec<u8>> {
    let action = format!("read {what}");
    let (file, len) = open_regular(path, what)?;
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
    // One byte more than expected tells a file that grew under us from one that did not;
    // `take` bounds the read whatever the file does meanwhile.
    let bound = match limit {
        ReadLimit::Exact(n) => n,
        _ => want.saturating_add(1),
    };
    (&file).take(bound).read_to_end(&mut data).map_err(|e| Error::io(path, &action, e))?;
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

/// Like [`read_regular`], mapping the file instead when `map` is set and the bytes to
/// load are at least [`MAP_THRESHOLD`] long (see [`Bytes`] for what mapping risks).
pub fn load_regular(path: &Path, limit: ReadLimit, map: bool, what: &str) -> Result<Bytes> {
    if map {
        let (file, len) = open_regular(path, what)?;
        let want = match limit {
            ReadLimit::Exact(n) if len >= n => Some(n),
            ReadLimit::Whole => Some(len),
            // Too short, or capped: `read_regular` explains.
            _ => None,
        };
        if let Some(want) = want.filter(|&n| n >= MAP_THRESHOLD) {
            return Bytes::map(&file, want, path, what);
        }
    }
    read_regular(path, limit, what).map(Bytes::from)
}

/// Opens a regular file for reading, without blocking, and returns it with its length
/// as the open handle reports it; anything else (a FIFO, a device, a folder) is refused.
pub fn open_regular(path: &Path, what: &str) -> Result<(std::fs::File, u64)> {
    let action = format!("read {what}");
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    let file = options.open(path).map_err(|e| Error::io(path, &action, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, &action, e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta, what).in_file(path));
    }
    Ok((file, meta.len()))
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
}
