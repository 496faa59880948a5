//! URIs of buffers and images: data URIs and relative references (glTF 2.0 §2.8).
//!
//! A relative URI is resolved against the asset's folder and, unless the caller allows
//! it, must stay inside that folder: no absolute paths, no scheme, no `..` that climbs
//! out. That keeps a build step from reading (or, on save, writing) files it was never
//! pointed at.

use std::path::{Component, Path, PathBuf};

use base64::Engine as _;

use crate::error::{Error, ErrorKind, Result};

/// A URI as a glTF document may hold it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Uri<'a> {
    /// `data:[mime];base64,…` with its MIME type.
    Data {
        /// The MIME type, possibly empty.
        mime: &'a str,
        /// The base64 payload.
        payload: &'a str,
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
        let mime = header
            .strip_suffix(";base64")
            .ok_or_else(|| Error::new(ErrorKind::Unsupported, "data URI is not base64-encoded").at(place))?;
        return Ok(Uri::Data { mime, payload });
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

/// Decodes a data URI's base64 payload.
pub fn decode_data(payload: &str, place: &str) -> Result<Vec<u8>> {
    base64::engine::general_purpose::STANDARD
        .decode(payload.trim())
        .map_err(|e| Error::invalid(place, format!("data URI payload is not valid base64: {e}")))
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
            Uri::Data { mime, payload } => {
                assert_eq!(mime, "application/octet-stream");
                assert_eq!(decode_data(payload, "x").unwrap(), vec![1, 2, 3, 250]);
            }
            other => panic!("not a data URI: {other:?}"),
        }
        assert!(parse("data:text/plain,hello", "p", false).is_err());
    }
}
