//! The GLB container (glTF 2.0 §4.4): a 12-byte header, a JSON chunk and an optional
//! BIN chunk.
//!
//! Parsing checks every length against the bytes actually present, so a truncated or
//! lying file is an error that names the byte offset, never a panic. Chunks of unknown
//! type are skipped, as the spec asks. Writing pads the JSON with spaces and the BIN
//! chunk with zeros to 4 bytes.

use crate::error::{Error, ErrorKind, Result};

const MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"

/// The two chunks of a GLB file that glTF defines.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GlbChunks<'a> {
    /// The JSON chunk's bytes, padding included (trailing spaces are valid JSON).
    pub json: &'a [u8],
    /// The BIN chunk's bytes, padding included, if the file has one.
    pub bin: Option<&'a [u8]>,
}

/// True when `bytes` start with the GLB magic.
pub fn is_glb(bytes: &[u8]) -> bool {
    bytes.len() >= 4 && read_u32(bytes, 0) == Some(MAGIC)
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn container_error(at: usize, message: impl Into<String>) -> Error {
    Error::new(ErrorKind::Container, message).at(format!("byte {at}"))
}

/// Where the chunks of a GLB file lie, as byte ranges of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GlbLayout {
    /// The JSON chunk's data, padding included.
    pub json: std::ops::Range<usize>,
    /// The BIN chunk's data, padding included, if the file has one.
    pub bin: Option<std::ops::Range<usize>>,
    /// The first chunk whose length is not a multiple of 4, as glTF 2.0 §4.4.3 requires:
    /// the byte offset of its header and its type (`JSON`, `BIN`, or `unknown`). The
    /// file still reads; the Khronos validator reports it as an error
    /// (`GLB_CHUNK_LENGTH_UNALIGNED`), which the loader refuses as a problem of its own.
    pub unaligned: Option<(usize, &'static str)>,
}

/// The byte offset where a GLB file's BIN chunk data starts when the JSON chunk is
/// `json_len` bytes (the header, the JSON chunk header and data, the BIN chunk header),
/// so that a reader can read everything before it and the BIN data into separate
/// buffers.
pub fn bin_data_offset(json_len: u32) -> usize {
    12 + 8 + json_len as usize + 8
}

/// Splits a GLB file into its chunks.
pub fn parse(bytes: &[u8]) -> Result<GlbChunks<'_>> {
    let layout = layout_of(bytes)?;
    Ok(GlbChunks { json: &bytes[layout.json], bin: layout.bin.map(|r| &bytes[r]) })
}

/// The chunk layout of a GLB file held in one buffer (see [`layout`]).
pub fn layout_of(bytes: &[u8]) -> Result<GlbLayout> {
    layout(bytes.len(), |at| read_u32(bytes, at))
}

/// The chunk layout of a GLB file of `len` bytes, reading its little-endian `u32`s
/// through `u32_at` (so the file need not lie in one buffer); the same checks and
/// messages as [`parse`].
pub fn layout(len: usize, u32_at: impl Fn(usize) -> Option<u32>) -> Result<GlbLayout> {
    let file_u32 = |at: usize| if at.checked_add(4).is_some_and(|end| end <= len) { u32_at(at) } else { None };
    let magic = file_u32(0)
        .ok_or_else(|| container_error(0, format!("file is {len} bytes, shorter than the 12-byte GLB header")))?;
    if magic != MAGIC {
        return Err(container_error(0, "not a GLB file: the first 4 bytes are not \"glTF\"")
            .hint("for a JSON glTF file use the .gltf extension"));
    }
    let version = file_u32(4).ok_or_else(|| container_error(4, "truncated GLB header"))?;
    if version != 2 {
        return Err(container_error(4, format!("GLB version {version}; only glTF 2.0 (version 2) is supported")));
    }
    let declared = file_u32(8).ok_or_else(|| container_error(8, "truncated GLB header"))? as usize;
    if declared > len {
        return Err(container_error(
            8,
            format!("header declares {declared} bytes but the file has {len}: the file is truncated"),
        ));
    }
    // Chunks lie inside the declared length; bytes after it are ignored.
    let body_len = declared;
    let body_u32 = |at: usize| if at.checked_add(4).is_some_and(|end| end <= body_len) { u32_at(at) } else { None };
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    let mut index = 0usize;
    let mut unaligned = None;
    while at < body_len {
        let length = body_u32(at).ok_or_else(|| container_error(at, "truncated chunk header"))? as usize;
        let kind = body_u32(at + 4).ok_or_else(|| container_error(at + 4, "truncated chunk header"))?;
        let start = at + 8;
        let end = start.checked_add(length).filter(|&end| end <= body_len).ok_or_else(|| {
            container_error(
                at,
                format!("chunk {index} declares {length} bytes but only {} remain", body_len.saturating_sub(start)),
            )
        })?;
        if !length.is_multiple_of(4) && unaligned.is_none() {
            let name = match kind {
                CHUNK_JSON => "JSON",
                CHUNK_BIN => "BIN",
                _ => "unknown",
            };
            unaligned = Some((at, name));
        }
        let data = start..end;
        match (index, kind) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, _) => return Err(container_error(at, "the first chunk is not a JSON chunk")),
            (_, CHUNK_JSON) => return Err(container_error(at, "a second JSON chunk")),
            (1, CHUNK_BIN) => bin = Some(data),
            (_, CHUNK_BIN) => return Err(container_error(at, "a BIN chunk that is not the second chunk")),
            _ => {} // unknown chunk types are skipped (glTF 2.0 §4.4.3.1)
        }
        at = end;
        index += 1;
    }
    let json = json.ok_or_else(|| container_error(12, "no JSON chunk"))?;
    Ok(GlbLayout { json, bin, unaligned })
}

/// Writes a GLB file from JSON text and BIN bytes (BIN omitted when `None`).
pub fn write(json: &[u8], bin: Option<&[u8]>) -> Result<Vec<u8>> {
    let json_len = json.len().next_multiple_of(4);
    let bin_len = bin.map(|b| b.len().next_multiple_of(4));
    let total = 12 + 8 + json_len + bin_len.map_or(0, |l| 8 + l);
    let total_u32 = u32::try_from(total).map_err(|_| {
        Error::new(ErrorKind::Usage, format!("the output would be {total} bytes, past GLB's 4 GiB limit"))
            .hint("write a .gltf with external buffers instead")
    })?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total_u32.to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(json);
    out.resize(20 + json_len, b' ');
    if let (Some(bin), Some(bin_len)) = (bin, bin_len) {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    Ok(out)
}

/// The bytes before and after a BIN chunk of `bin_len` bytes, so that a GLB can be
/// written as `head`, the BIN bytes as they lie, `tail` — the same bytes [`write`] makes.
pub fn write_around(json: &[u8], bin_len: usize) -> Result<(Vec<u8>, Vec<u8>)> {
    let mut head = write(json, Some(&[]))?;
    let padded = bin_len.next_multiple_of(4);
    let total = head.len() + padded;
    let total_u32 = u32::try_from(total).map_err(|_| {
        Error::new(ErrorKind::Usage, format!("the output would be {total} bytes, past GLB's 4 GiB limit"))
            .hint("write a .gltf with external buffers instead")
    })?;
    head[8..12].copy_from_slice(&total_u32.to_le_bytes());
    let chunk_len = head.len() - 8;
    head[chunk_len..chunk_len + 4].copy_from_slice(&(padded as u32).to_le_bytes());
    Ok((head, vec![0; padded - bin_len]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_then_parse_round_trips_with_padding() {
        let glb = write(br#"{"asset":{"v":1}}"#, Some(&[1, 2, 3])).unwrap();
        assert_eq!(glb.len() % 4, 0);
        let chunks = parse(&glb).unwrap();
        assert_eq!(chunks.json, b"{\"asset\":{\"v\":1}}   ".as_slice());
        assert_eq!(chunks.bin, Some([1u8, 2, 3, 0].as_slice()));
    }

    #[test]
    fn malformed_containers_name_the_byte() {
        let good = write(b"{}", Some(&[0; 8])).unwrap();
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"glT".to_vec(), "byte 0: file is 3 bytes"),
            (b"xxxx\x02\0\0\0\x0c\0\0\0".to_vec(), "not a GLB file"),
            (good[..good.len() - 4].to_vec(), "byte 8: header declares"),
            (
                {
                    let mut g = good.clone();
                    g[12] = 200; // JSON chunk claims 200 bytes
                    g
                },
                "chunk 0 declares 200 bytes",
            ),
            (
                {
                    let mut g = good.clone();
                    g[4] = 1;
                    g
                },
                "GLB version 1",
            ),
        ];
        for (bytes, expected) in cases {
            let err = parse(&bytes).unwrap_err().to_string();
            assert!(err.contains(expected), "{err:?} should contain {expected:?}");
        }
    }

    #[test]
    fn writing_around_a_bin_chunk_equals_writing_it_whole() {
        for bin in [&[][..], &[1u8][..], &[1, 2, 3, 4, 5, 6]] {
            let (head, tail) = write_around(b"{\"a\":1}", bin.len()).unwrap();
            assert_eq!([head, bin.to_vec(), tail].concat(), write(b"{\"a\":1}", Some(bin)).unwrap());
        }
    }

    #[test]
    fn a_chunk_of_a_length_not_a_multiple_of_4_is_told() {
        let good = write(b"{}", Some(&[1, 2, 3])).unwrap();
        assert_eq!(layout_of(&good).unwrap().unaligned, None);
        // The JSON chunk of 2 bytes, unpadded: the file still reads.
        let mut glb = Vec::new();
        glb.extend_from_slice(&MAGIC.to_le_bytes());
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&22u32.to_le_bytes());
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        glb.extend_from_slice(b"{}");
        let layout = layout_of(&glb).unwrap();
        assert_eq!((layout.json, layout.unaligned), (20..22, Some((12, "JSON"))));
    }

    #[test]
    fn unknown_chunks_are_skipped() {
        let mut glb = write(b"{}  ", None).unwrap();
        glb.extend_from_slice(&4u32.to_le_bytes());
        glb.extend_from_slice(b"XTRA");
        glb.extend_from_slice(&[9; 4]);
        let total = glb.len() as u32;
        glb[8..12].copy_from_slice(&total.to_le_bytes());
        let chunks = parse(&glb).unwrap();
        assert_eq!(chunks.bin, None);
    }
}
