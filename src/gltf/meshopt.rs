//! `EXT_meshopt_compression`: the compressed bufferViews, decoded at load.
//!
//! Each compressed bufferView is decoded once into the bytes its accessors expect, so
//! the rest of the library reads plain accessors. The decoded bytes are only for
//! reading: the document, the compressed bytes and the fallback buffer (which has a
//! `byteLength` but usually no data) are written back as they were.
//!
//! The decoding is meshoptimizer's own reference decoder (the `meshopt` crate's
//! bindings), so streams and filters (octahedral, quaternion, exponential) decode
//! exactly as gltfpack and three.js's `MeshoptDecoder` read them. That decoder asserts
//! its preconditions instead of reporting them, so every one is checked here first, and
//! a stream that does not decode is an error naming its bufferView.

use serde_json::Value;

use crate::error::{Error, Result};
use crate::gltf::asset::Buffer;

/// The extension's name.
pub const EXTENSION: &str = "EXT_meshopt_compression";

/// A compressed stream's layout (`mode` in the extension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Vertex attributes: `count` elements of `byteStride` bytes.
    Attributes,
    /// A triangle list's indices.
    Triangles,
    /// Any other index sequence.
    Indices,
}

/// The filter applied after decoding (`filter` in the extension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Filter {
    /// The decoded bytes are the data.
    None,
    /// Octahedral unit vectors, 4 or 8 bytes each.
    Octahedral,
    /// Quaternions from three components and the index of the fourth, 8 bytes each.
    Quaternion,
    /// Floats as a shared exponent and a 24-bit mantissa, 4 bytes a component.
    Exponential,
}

/// One compressed stream, as the extension object describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stream {
    /// How the stream is laid out.
    pub mode: Mode,
    /// The filter to undo after decoding.
    pub filter: Filter,
    /// Number of elements (vertices or indices).
    pub count: usize,
    /// Bytes per element once decoded.
    pub stride: usize,
}

/// A decoded stream may be at most this many times its compressed size (plus a block):
/// far above what the codecs reach on real data, it keeps a lying `count` from
/// allocating memory the file cannot fill.
const MAX_EXPANSION: usize = 4096;

impl Stream {
    /// The decoded size in bytes.
    pub fn decoded_len(&self) -> Option<usize> {
        self.count.checked_mul(self.stride)
    }

    /// Checks the mode, filter, stride and count against each other, as meshoptimizer's
    /// decoder requires them; `place` is the extension object's JSON pointer.
    pub fn check(&self, place: &str) -> Result<()> {
        let stride = self.stride;
        let bad = |what: String| Err(Error::invalid(place, what));
        match self.mode {
            Mode::Attributes if stride == 0 || stride > 256 || !stride.is_multiple_of(4) => {
                return bad(format!(
                    "mode ATTRIBUTES needs a byteStride that is a multiple of 4 up to 256, not {stride}"
                ))
            }
            Mode::Triangles | Mode::Indices if stride != 2 && stride != 4 => {
                return bad(format!("mode {} needs a byteStride of 2 or 4, not {stride}", self.mode_name()))
            }
            Mode::Triangles if !self.count.is_multiple_of(3) => {
                return bad(format!("mode TRIANGLES needs a count that is a multiple of 3, not {}", self.count))
            }
            _ => {}
        }
        match (self.mode, self.filter) {
            (_, Filter::None) => Ok(()),
            (Mode::Attributes, Filter::Octahedral) if stride == 4 || stride == 8 => Ok(()),
            (Mode::Attributes, Filter::Quaternion) if stride == 8 => Ok(()),
            (Mode::Attributes, Filter::Exponential) => Ok(()),
            (Mode::Attributes, filter) => bad(format!(
                "filter {} does not fit byteStride {stride} ({})",
                filter_name(filter),
                match filter {
                    Filter::Octahedral => "it needs 4 or 8",
                    _ => "it needs 8",
                }
            )),
            (mode, filter) => {
                bad(format!("filter {} is only for mode ATTRIBUTES, not {}", filter_name(filter), mode_name(mode)))
            }
        }
    }

    fn mode_name(&self) -> &'static str {
        mode_name(self.mode)
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Attributes => "ATTRIBUTES",
        Mode::Triangles => "TRIANGLES",
        Mode::Indices => "INDICES",
    }
}

fn filter_name(filter: Filter) -> &'static str {
    match filter {
        Filter::None => "NONE",
        Filter::Octahedral => "OCTAHEDRAL",
        Filter::Quaternion => "QUATERNION",
        Filter::Exponential => "EXPONENTIAL",
    }
}

/// Decodes one stream from its compressed bytes into `count × stride` bytes, filter
/// undone. `place` names the stream in errors. Never panics, whatever the bytes.
pub fn decode(stream: &Stream, encoded: &[u8], place: &str) -> Result<Vec<u8>> {
    stream.check(place)?;
    let len = stream.decoded_len().filter(|&n| n <= encoded.len().saturating_mul(MAX_EXPANSION).saturating_add(65536));
    let Some(len) = len else {
        return Err(Error::invalid(
            place,
            format!(
                "count {} × byteStride {} is far more than {} compressed bytes can hold",
                stream.count,
                stream.stride,
                encoded.len()
            ),
        ));
    };
    let broken = |e: meshopt::Error| {
        let why = match e {
            meshopt::Error::Native(-1) => "its header is not a known encoding version".to_owned(),
            meshopt::Error::Native(-2) => "it is truncated or malformed".to_owned(),
            meshopt::Error::Native(-3) => "bytes are left over after it".to_owned(),
            other => other.to_string(),
        };
        Error::invalid(place, format!("the {} stream does not decode: {why}", stream.mode_name()))
            .hint("the compressed bytes are truncated or damaged; re-export the asset with gltfpack")
    };
    let mut out = match (stream.mode, stream.stride) {
        (Mode::Attributes, _) => decode_vertices(encoded, stream.count, stream.stride).map_err(broken)?,
        (Mode::Triangles, 2) => {
            bytes_of_u16(&meshopt::decode_index_buffer::<u16>(encoded, stream.count).map_err(broken)?)
        }
        (Mode::Triangles, _) => {
            bytes_of_u32(&meshopt::decode_index_buffer::<u32>(encoded, stream.count).map_err(broken)?)
        }
        (Mode::Indices, 2) => {
            bytes_of_u16(&meshopt::decode_index_sequence::<u16>(encoded, stream.count).map_err(broken)?)
        }
        (Mode::Indices, _) => {
            bytes_of_u32(&meshopt::decode_index_sequence::<u32>(encoded, stream.count).map_err(broken)?)
        }
    };
    debug_assert_eq!(out.len(), len);
    unfilter(&mut out, stream);
    Ok(out)
}

/// The vertex codec decodes whole vertices; a vertex type of the stride's size is
/// picked among the four-byte multiples the format allows (checked before).
fn decode_vertices(encoded: &[u8], count: usize, stride: usize) -> std::result::Result<Vec<u8>, meshopt::Error> {
    /// One vertex of `N` four-byte words (arrays past 32 have no `Default`).
    #[derive(Clone, Copy)]
    struct Vertex<const N: usize>([u32; N]);
    impl<const N: usize> Default for Vertex<N> {
        fn default() -> Self {
            Vertex([0; N])
        }
    }
    fn decode_as<const N: usize>(encoded: &[u8], count: usize) -> std::result::Result<Vec<u8>, meshopt::Error> {
        let vertices = meshopt::decode_vertex_buffer::<Vertex<N>>(encoded, count)?;
        Ok(vertices.iter().flat_map(|v| v.0).flat_map(u32::to_le_bytes).collect())
    }
    macro_rules! by_stride {
        ($($n:literal)*) => {
            match stride / 4 {
                $($n => decode_as::<$n>(encoded, count),)*
                _ => Err(meshopt::Error::Memory("byteStride out of range".into())),
            }
        };
    }
    by_stride!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32
        33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64)
}

/// Undoes the stream's filter in place, with meshoptimizer's reference filters.
fn unfilter(bytes: &mut Vec<u8>, stream: &Stream) {
    match (stream.filter, stream.stride) {
        (Filter::None, _) => {}
        (Filter::Octahedral, 4) => {
            let mut v: Vec<[i8; 4]> =
                bytes.chunks_exact(4).map(|c| [c[0] as i8, c[1] as i8, c[2] as i8, c[3] as i8]).collect();
            meshopt::decode_filter_oct(&mut v);
            *bytes = v.iter().flatten().map(|&b| b as u8).collect();
        }
        (Filter::Octahedral | Filter::Quaternion, _) => {
            let mut v: Vec<[i16; 4]> = bytes
                .chunks_exact(8)
                .map(|c| std::array::from_fn(|k| i16::from_le_bytes([c[2 * k], c[2 * k + 1]])))
                .collect();
            if stream.filter == Filter::Octahedral {
                meshopt::decode_filter_oct(&mut v);
            } else {
                meshopt::decode_filter_quat(&mut v);
            }
            *bytes = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        }
        (Filter::Exponential, _) => {
            // Each 32-bit component decodes on its own, so the stream is filtered as
            // single components whatever its stride.
            let mut v: Vec<[u32; 1]> =
                bytes.chunks_exact(4).map(|c| [u32::from_le_bytes([c[0], c[1], c[2], c[3]])]).collect();
            meshopt::decode_filter_exp(&mut v);
            *bytes = bytes_of_u32(v.as_flattened());
        }
    }
}

fn bytes_of_u16(v: &[u16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn bytes_of_u32(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Whether buffer `index` of the document is a meshopt fallback buffer (one whose bytes
/// need not exist because every view into it is compressed).
pub fn is_fallback(buffer: &Value) -> bool {
    buffer.pointer("/extensions/EXT_meshopt_compression/fallback").and_then(Value::as_bool) == Some(true)
}

/// Decodes every compressed bufferView of the document: element `i` is the decoded bytes
/// of bufferView `i`, or `None` for a plain one.
pub(crate) fn decode_views(json: &Value, buffers: &[Buffer]) -> Result<Vec<Option<Vec<u8>>>> {
    let views = json.get("bufferViews").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    let mut decoded = Vec::with_capacity(views.len());
    for (i, view) in views.iter().enumerate() {
        let Some(ext) = view.pointer("/extensions/EXT_meshopt_compression") else {
            decoded.push(None);
            continue;
        };
        decoded.push(Some(decode_view(i, view, ext, buffers)?));
    }
    Ok(decoded)
}

fn decode_view(i: usize, view: &Value, ext: &Value, buffers: &[Buffer]) -> Result<Vec<u8>> {
    let place = format!("/bufferViews/{i}/extensions/{EXTENSION}");
    let field = |key: &str, default: Option<usize>| -> Result<usize> {
        match ext.get(key) {
            None => default.ok_or_else(|| Error::invalid(format!("{place}/{key}"), "missing")),
            Some(v) => v
                .as_u64()
                .and_then(|n| usize::try_from(n).ok())
                .ok_or_else(|| Error::invalid(format!("{place}/{key}"), "not a non-negative integer")),
        }
    };
    let text = |key: &str| {
        ext.get(key).map(|v| v.as_str().ok_or_else(|| Error::invalid(format!("{place}/{key}"), "not a string")))
    };
    let mode = match text("mode").transpose()? {
        Some("ATTRIBUTES") => Mode::Attributes,
        Some("TRIANGLES") => Mode::Triangles,
        Some("INDICES") => Mode::Indices,
        Some(other) => {
            return Err(Error::invalid(format!("{place}/mode"), format!("unknown mode {other:?}"))
                .hint("EXT_meshopt_compression knows ATTRIBUTES, TRIANGLES and INDICES"))
        }
        None => return Err(Error::invalid(format!("{place}/mode"), "missing")),
    };
    let filter = match text("filter").transpose()? {
        None | Some("NONE") => Filter::None,
        Some("OCTAHEDRAL") => Filter::Octahedral,
        Some("QUATERNION") => Filter::Quaternion,
        Some("EXPONENTIAL") => Filter::Exponential,
        Some(other) => {
            return Err(Error::invalid(format!("{place}/filter"), format!("unknown filter {other:?}"))
                .hint("EXT_meshopt_compression knows NONE, OCTAHEDRAL, QUATERNION and EXPONENTIAL"))
        }
    };
    let stream = Stream { mode, filter, count: field("count", None)?, stride: field("byteStride", None)? };
    stream.check(&place)?;
    let buffer = field("buffer", None)?;
    let offset = field("byteOffset", Some(0))?;
    let length = field("byteLength", None)?;
    let data = buffers
        .get(buffer)
        .ok_or_else(|| Error::invalid(format!("{place}/buffer"), format!("buffer {buffer} does not exist")))?;
    let encoded = offset.checked_add(length).and_then(|end| data.get(offset..end)).ok_or_else(|| {
        Error::invalid(
            &place,
            format!(
                "compressed bytes {offset}..{} run past the end of buffer {buffer} ({} bytes)",
                offset.saturating_add(length),
                data.len()
            ),
        )
        .hint("the compressed data must lie in a buffer with data, not in the fallback buffer")
    })?;
    let view_length = view.get("byteLength").and_then(Value::as_u64).map(|n| n as usize);
    if stream.decoded_len() != view_length {
        return Err(Error::invalid(
            format!("{place}/count"),
            format!(
                "count {} × byteStride {} does not match the bufferView's byteLength {}",
                stream.count,
                stream.stride,
                view_length.map_or("(missing)".to_owned(), |n| n.to_string())
            ),
        ));
    }
    if let Some(top) = view.get("byteStride").and_then(Value::as_u64) {
        if top as usize != stream.stride {
            return Err(Error::invalid(
                format!("{place}/byteStride"),
                format!("byteStride {} differs from the bufferView's byteStride {top}", stream.stride),
            ));
        }
    }
    decode(&stream, encoded, &place)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_round_trip_through_the_reference_codec() {
        let data: Vec<[u32; 3]> = (0..100u32).map(|i| [i, i * 7, i ^ 0x5555]).collect();
        let encoded = meshopt::encode_vertex_buffer(&data).unwrap();
        let stream = Stream { mode: Mode::Attributes, filter: Filter::None, count: 100, stride: 12 };
        let out = decode(&stream, &encoded, "/x").unwrap();
        assert_eq!(out, bytes_of_u32(data.as_flattened()));
        let err = decode(&stream, &encoded[..encoded.len() / 2], "/x").unwrap_err();
        assert!(err.to_string().contains("does not decode"), "{err}");
    }

    #[test]
    fn filters_check_their_stride() {
        let s = |filter, stride| Stream { mode: Mode::Attributes, filter, count: 3, stride };
        assert!(s(Filter::Quaternion, 4).check("/x").is_err());
        assert!(s(Filter::Octahedral, 12).check("/x").is_err());
        assert!(s(Filter::Octahedral, 8).check("/x").is_ok());
        assert!(s(Filter::Exponential, 12).check("/x").is_ok());
        let tri = Stream { mode: Mode::Triangles, filter: Filter::None, count: 4, stride: 2 };
        assert!(tri.check("/x").is_err());
    }

    #[test]
    fn the_quaternion_filter_keeps_the_reference_signs() {
        // Negative components and every index of the reconstructed component: the
        // encoder and decoder are meshoptimizer's, so a round trip within the 12-bit
        // step shows the signs are the reference's.
        let quats: Vec<[f32; 4]> = vec![
            [0.5, -0.5, 0.5, -0.5],
            [-0.9, 0.1, 0.3, 0.3],
            [0.1, -0.9, -0.3, 0.3],
            [0.2, 0.2, -0.9, -0.3],
            [-0.3, 0.1, 0.2, -0.92],
        ];
        let norm: Vec<[f32; 4]> = quats
            .iter()
            .map(|q| {
                let l = q.iter().map(|x| x * x).sum::<f32>().sqrt();
                q.map(|x| x / l)
            })
            .collect();
        let encoded: Vec<[i16; 4]> = meshopt::encode_filter_quat(&norm, 12);
        let mut bytes: Vec<u8> = encoded.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        unfilter(&mut bytes, &Stream { mode: Mode::Attributes, filter: Filter::Quaternion, count: 5, stride: 8 });
        for (k, q) in norm.iter().enumerate() {
            let got: Vec<f32> = (0..4)
                .map(|c| f32::from(i16::from_le_bytes([bytes[8 * k + 2 * c], bytes[8 * k + 2 * c + 1]])) / 32767.0)
                .collect();
            // q and -q are the same rotation; the filter may return either, all components together.
            let same = (0..4).all(|c| (got[c] - q[c]).abs() < 2e-3);
            let flipped = (0..4).all(|c| (got[c] + q[c]).abs() < 2e-3);
            assert!(same || flipped, "{q:?} decoded as {got:?}");
        }
    }
}
