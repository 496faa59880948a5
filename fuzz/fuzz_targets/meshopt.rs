//! The `EXT_meshopt_compression` decoder's entry point, `gltf::meshopt::decode`, on
//! arbitrary compressed bytes with an arbitrary mode, filter, count and stride (the
//! C decoder asserts its preconditions instead of reporting them, so every one must be
//! checked before it runs). Nothing may panic or abort, and what decodes has exactly
//! `count × stride` bytes. Valid streams (made here with meshoptimizer's encoder from
//! the input's bytes) must decode back to those bytes.

#![no_main]

use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use morphmix::gltf::meshopt::{decode, Filter, Mode, Stream};

#[derive(Arbitrary, Debug)]
struct Input {
    mode: u8,
    filter: u8,
    count: u16,
    stride: u16,
    /// Encode `data` first (as vertices of `stride` bytes) instead of taking it as the
    /// compressed stream.
    encode: bool,
    data: Vec<u8>,
}

fuzz_target!(|input: Input| {
    let mode = match input.mode % 3 {
        0 => Mode::Attributes,
        1 => Mode::Triangles,
        _ => Mode::Indices,
    };
    let filter = match input.filter % 4 {
        0 => Filter::None,
        1 => Filter::Octahedral,
        2 => Filter::Quaternion,
        _ => Filter::Exponential,
    };
    let stride = usize::from(input.stride % 300);
    let mut stream = Stream { mode, filter, count: usize::from(input.count), stride };
    if input.encode && mode == Mode::Attributes && filter == Filter::None && stride > 0 && stride % 4 == 0 && stride <= 256 {
        // A sound stream of whole vertices: it must round-trip.
        let words: Vec<u32> = input.data.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let n = words.len() / (stride / 4);
        let vertices: Vec<Vec<u32>> = words.chunks_exact(stride / 4).take(n).map(<[u32]>::to_vec).collect();
        let raw: Vec<u8> = vertices.iter().flatten().flat_map(|w| w.to_le_bytes()).collect();
        let Some(encoded) = encode_rows(&raw, stride) else { return };
        stream.count = n;
        let decoded = decode(&stream, &encoded, "/fuzz").expect("a stream the encoder made decodes");
        assert_eq!(decoded, raw);
        return;
    }
    if let Ok(bytes) = decode(&stream, &input.data, "/fuzz") {
        assert_eq!(Some(bytes.len()), stream.decoded_len());
    }
});

/// meshoptimizer's vertex encoder over rows of `stride` bytes (as 4-byte words, since the
/// encoder takes a vertex type of the stride's size; 4, 8, 12 and 16 are enough here).
fn encode_rows(raw: &[u8], stride: usize) -> Option<Vec<u8>> {
    fn rows<const N: usize>(raw: &[u8]) -> Vec<[u32; N]> {
        raw.chunks_exact(4 * N)
            .map(|c| std::array::from_fn(|k| u32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]])))
            .collect()
    }
    match stride {
        4 => meshopt::encode_vertex_buffer(&rows::<1>(raw)).ok(),
        8 => meshopt::encode_vertex_buffer(&rows::<2>(raw)).ok(),
        12 => meshopt::encode_vertex_buffer(&rows::<3>(raw)).ok(),
        16 => meshopt::encode_vertex_buffer(&rows::<4>(raw)).ok(),
        _ => None,
    }
}
