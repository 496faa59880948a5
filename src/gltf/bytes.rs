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

/// The first of `count` elements of `elem / 4` little-endian floats, `stride` bytes apart
/// from the start of `data` (which holds them all), with a component that is not finite
/// (NaN or infinite). The exponent bits are tested where they lie, without decoding a
/// value, so a check runs at the speed of reading the bytes.
pub(crate) fn first_non_finite(data: &[u8], count: usize, stride: usize, elem: usize) -> Option<usize> {
    let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    // All exponent bits set: an infinity or a NaN, exactly what `is_finite` refuses.
    let bad = |b: &[u8]| word(b) & 0x7f80_0000 == 0x7f80_0000;
    if count == 0 {
        return None;
    }
    if stride == elem {
        // Blocks of words folded without a branch (adding one to an all-ones exponent
        // carries into the sign bit), which compiles to vector code; only a block that
        // holds a bad word is searched word by word.
        const BLOCK: usize = 256;
        let n = elem / 4;
        let flagged = |block: &[u8]| {
            let carry =
                block.chunks_exact(4).fold(0u32, |acc, w| acc | (word(w) & 0x7f80_0000).wrapping_add(0x0080_0000));
            carry & 0x8000_0000 != 0
        };
        data[..count * elem]
            .chunks(4 * BLOCK)
            .enumerate()
            .find(|(_, block)| flagged(block))
            .and_then(|(i, block)| block.chunks_exact(4).position(bad).map(|w| (i * BLOCK + w) / n))
    } else if elem == 12 {
        // Interleaved VEC3 (a position beside its normal, as glTF-Transform writes them):
        // the three words of an element tested together, without a branch between them.
        (0..count).position(|i| {
            let e = &data[i * stride..i * stride + 12];
            bad(&e[0..4]) | bad(&e[4..8]) | bad(&e[8..12])
        })
    } else {
        data.chunks(stride).take(count).position(|e| e[..elem].chunks_exact(4).any(bad))
    }
}

/// The smallest and the largest of each of the `n` components of `count` elements of
/// little-endian floats, `stride` bytes apart from the start of `data` (which holds them
/// all). Values that are not finite are left out: they are errors of their own, which
/// the checks that read the values report; with no finite value at all, a component's
/// bounds are +∞ and −∞.
pub(crate) fn float_bounds(data: &[u8], count: usize, stride: usize, n: usize) -> (Vec<f32>, Vec<f32>) {
    // A NaN or an infinity reads as NaN, which compares false both ways and so never
    // becomes a bound.
    let float = |b: &[u8]| {
        let v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        if v.is_finite() {
            v
        } else {
            f32::NAN
        }
    };
    let mut lo = vec![f32::INFINITY; n];
    let mut hi = vec![f32::NEG_INFINITY; n];
    let mut first = 0;
    if n == 3 && stride == 12 {
        // Packed 3-vectors, four at a time: twelve lanes that each see one component.
        const LANES: usize = 12;
        let mut lane_lo = [f32::INFINITY; LANES];
        let mut lane_hi = [f32::NEG_INFINITY; LANES];
        let groups = count / 4;
        for group in data[..groups * 48].chunks_exact(48) {
            for (lane, word) in group.chunks_exact(4).enumerate() {
                // Written so that the compiler can use vector min and max.
                let v = float(word);
                lane_lo[lane] = if v < lane_lo[lane] { v } else { lane_lo[lane] };
                lane_hi[lane] = if v > lane_hi[lane] { v } else { lane_hi[lane] };
            }
        }
        for lane in 0..LANES {
            let c = lane % 3;
            lo[c] = lo[c].min(lane_lo[lane]);
            hi[c] = hi[c].max(lane_hi[lane]);
        }
        first = groups * 4;
    }
    if n == 3 {
        // 3-vectors among other data (a position beside its normal): the bounds in
        // registers, element by element.
        let (mut l, mut h) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for i in first..count {
            let element = &data[i * stride..i * stride + 12];
            for c in 0..3 {
                let v = float(&element[4 * c..4 * c + 4]);
                l[c] = if v < l[c] { v } else { l[c] };
                h[c] = if v > h[c] { v } else { h[c] };
            }
        }
        for c in 0..3 {
            lo[c] = lo[c].min(l[c]);
            hi[c] = hi[c].max(h[c]);
        }
        return (lo, hi);
    }
    for i in first..count {
        let element = &data[i * stride..i * stride + 4 * n];
        for (c, word) in element.chunks_exact(4).enumerate() {
            let v = float(word);
            lo[c] = if v < lo[c] { v } else { lo[c] };
            hi[c] = if v > hi[c] { v } else { hi[c] };
        }
    }
    (lo, hi)
}

/// 3-vectors of an accessor: decoded, or decoded from a mapped file on first use;
/// derefs to the slice either way.
///
/// A mesh's morph targets are most of an asset's bytes (the ICT head: 57 targets of
/// 26k vertices), and a build reads few of them whole: welding compares the deltas of
/// the few vertices that share a position, which [`Vec3Array::get`] reads one at a time.
/// So a float accessor in a mapped buffer is checked at load (every value finite, by a
/// scan of its bytes) and decoded only when something needs the whole slice; the values
/// are the same either way. A clone shares the decoded vectors.
#[derive(Clone)]
pub struct Vec3Array(Vec3Repr);

#[derive(Clone)]
enum Vec3Repr {
    Owned(Vec<glam::Vec3>),
    Lazy(Arc<LazyVec3s>),
}

/// `count` vectors of three little-endian floats, `stride` bytes apart from the start of
/// `bytes` (which [`Vec3Array::lazy`] checked holds them all).
struct LazyVec3s {
    bytes: Bytes,
    stride: usize,
    count: usize,
    decoded: std::sync::OnceLock<Vec<glam::Vec3>>,
}

impl LazyVec3s {
    fn get(&self, i: usize) -> glam::Vec3 {
        vec3_at(&self.bytes, i * self.stride)
    }

    /// Vectors `indices`, the bytes looked up once rather than once a vector (a mapped
    /// buffer is a few steps away). Panics when an index is out of bounds.
    fn gather(&self, indices: impl Iterator<Item = usize>) -> Vec<glam::Vec3> {
        let mut out = Vec::with_capacity(indices.size_hint().0);
        self.gather_into(indices, &mut out);
        out
    }

    /// [`LazyVec3s::gather`], appended to `out`.
    fn gather_into(&self, indices: impl Iterator<Item = usize>, out: &mut Vec<glam::Vec3>) {
        let bytes: &[u8] = &self.bytes;
        out.extend(indices.map(|i| {
            assert!(i < self.count, "index {i} out of bounds for {} vectors", self.count);
            vec3_at(bytes, i * self.stride)
        }));
    }

    fn decoded(&self) -> &[glam::Vec3] {
        self.decoded.get_or_init(|| self.gather(0..self.count))
    }
}

/// The three little-endian floats at `offset` of `bytes`.
fn vec3_at(bytes: &[u8], offset: usize) -> glam::Vec3 {
    let float = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let e = &bytes[offset..offset + 12];
    glam::Vec3::new(float(&e[0..4]), float(&e[4..8]), float(&e[8..12]))
}

impl Vec3Array {
    /// `count` vectors of three floats `stride` bytes apart in mapped `bytes`, decoded on
    /// first use; `None` when the bytes are not mapped (then decoding them now costs no
    /// more) or do not hold `count` vectors.
    pub fn lazy(bytes: Bytes, stride: usize, count: usize) -> Option<Vec3Array> {
        let needed = count.checked_sub(1)?.checked_mul(stride)?.checked_add(12)?;
        (bytes.is_mapped() && stride >= 12 && needed <= bytes.len()).then(|| {
            Vec3Array(Vec3Repr::Lazy(Arc::new(LazyVec3s { bytes, stride, count, decoded: Default::default() })))
        })
    }

    /// Vector `i`, without decoding the others. Panics when `i` is out of bounds, as
    /// indexing does.
    pub fn get(&self, i: usize) -> glam::Vec3 {
        match &self.0 {
            Vec3Repr::Owned(v) => v[i],
            Vec3Repr::Lazy(lazy) => match lazy.decoded.get() {
                Some(v) => v[i],
                None => {
                    assert!(i < lazy.count, "index {i} out of bounds for {} vectors", lazy.count);
                    lazy.get(i)
                }
            },
        }
    }

    /// Vectors `indices`, in that order, without decoding the others: how welding reads
    /// the few vertices that share a position from each target. Panics when an index is
    /// out of bounds, as indexing does.
    pub fn gather(&self, indices: &[u32]) -> Vec<glam::Vec3> {
        let mut out = Vec::with_capacity(indices.len());
        self.gather_into(indices, &mut out);
        out
    }

    /// [`Vec3Array::gather`], appended to `out`.
    pub fn gather_into(&self, indices: &[u32], out: &mut Vec<glam::Vec3>) {
        match &self.0 {
            Vec3Repr::Owned(v) => out.extend(indices.iter().map(|&i| v[i as usize])),
            Vec3Repr::Lazy(lazy) => match lazy.decoded.get() {
                Some(v) => out.extend(indices.iter().map(|&i| v[i as usize])),
                None => lazy.gather_into(indices.iter().map(|&i| i as usize), out),
            },
        }
    }

    /// Number of vectors, without decoding them.
    pub fn count(&self) -> usize {
        match &self.0 {
            Vec3Repr::Owned(v) => v.len(),
            Vec3Repr::Lazy(lazy) => lazy.count,
        }
    }

    /// The first vector with a component that is not finite (NaN or infinite), without
    /// decoding: on undecoded floats the exponent bits are tested where they lie.
    pub fn find_non_finite(&self) -> Option<usize> {
        match &self.0 {
            Vec3Repr::Owned(v) => v.iter().position(|p| !p.is_finite()),
            Vec3Repr::Lazy(lazy) => first_non_finite(&lazy.bytes, lazy.count, lazy.stride, 12),
        }
    }

    /// The smallest and the largest finite value of each component, without decoding
    /// ([`float_bounds`] on undecoded floats).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        match &self.0 {
            Vec3Repr::Owned(v) => {
                let finite = v.iter().flat_map(|p| p.to_array().into_iter().enumerate()).filter(|(_, x)| x.is_finite());
                finite.fold(([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]), |(mut lo, mut hi), (c, x)| {
                    lo[c] = lo[c].min(x);
                    hi[c] = hi[c].max(x);
                    (lo, hi)
                })
            }
            Vec3Repr::Lazy(lazy) => {
                let (lo, hi) = float_bounds(&lazy.bytes, lazy.count, lazy.stride, 3);
                ([lo[0], lo[1], lo[2]], [hi[0], hi[1], hi[2]])
            }
        }
    }

    /// The vectors as an owned vector: decoded straight into it when no clone shares
    /// them, else copied from the shared decoded ones.
    pub fn into_vec(self) -> Vec<glam::Vec3> {
        match self.0 {
            Vec3Repr::Owned(v) => v,
            Vec3Repr::Lazy(lazy) => match Arc::try_unwrap(lazy) {
                Ok(mut lazy) => match lazy.decoded.take() {
                    Some(decoded) => decoded,
                    None => lazy.gather(0..lazy.count),
                },
                Err(shared) => shared.decoded().to_vec(),
            },
        }
    }

    /// True when the vectors have not been decoded yet.
    pub fn is_undecoded(&self) -> bool {
        matches!(&self.0, Vec3Repr::Lazy(lazy) if lazy.decoded.get().is_none())
    }
}

impl From<Vec<glam::Vec3>> for Vec3Array {
    fn from(v: Vec<glam::Vec3>) -> Vec3Array {
        Vec3Array(Vec3Repr::Owned(v))
    }
}

impl FromIterator<glam::Vec3> for Vec3Array {
    fn from_iter<I: IntoIterator<Item = glam::Vec3>>(iter: I) -> Vec3Array {
        Vec3Array(Vec3Repr::Owned(iter.into_iter().collect()))
    }
}

impl Default for Vec3Array {
    fn default() -> Vec3Array {
        Vec3Array(Vec3Repr::Owned(Vec::new()))
    }
}

impl Deref for Vec3Array {
    type Target = [glam::Vec3];
    fn deref(&self) -> &[glam::Vec3] {
        match &self.0 {
            Vec3Repr::Owned(v) => v,
            Vec3Repr::Lazy(lazy) => lazy.decoded(),
        }
    }
}

impl<'a> IntoIterator for &'a Vec3Array {
    type Item = &'a glam::Vec3;
    type IntoIter = std::slice::Iter<'a, glam::Vec3>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl std::fmt::Debug for Vec3Array {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let how = if self.is_undecoded() { "undecoded" } else { "decoded" };
        write!(f, "Vec3Array({} vectors, {how})", self.count())
    }
}

impl PartialEq for Vec3Array {
    fn eq(&self, other: &Vec3Array) -> bool {
        **self == **other
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::path::Path;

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

    /// Interleaved vectors (a delta beside a normal, 24 bytes apart) in a mapped file.
    fn mapped_vectors(dir: &Path, vectors: &[[f32; 3]]) -> Bytes {
        let path = dir.join("v.bin");
        let mut content = Vec::new();
        for v in vectors {
            content.extend(v.iter().flat_map(|c| c.to_le_bytes()));
            content.extend([0xAB; 12]);
        }
        std::fs::write(&path, &content).unwrap();
        Bytes::map(&File::open(&path).unwrap(), content.len() as u64, &path, "the test file").unwrap()
    }

    #[test]
    fn lazy_vectors_read_one_at_a_time_and_decode_on_first_use() {
        let dir = tempfile::tempdir().unwrap();
        let values = [[1.0, -2.0, 3.5], [0.0, 1e-30, -0.0], [7.0, 8.0, 9.0]];
        let array = Vec3Array::lazy(mapped_vectors(dir.path(), &values), 24, 3).expect("mapped and long enough");
        assert!(array.is_undecoded());
        assert_eq!(array.count(), 3);
        assert_eq!(array.get(2), glam::Vec3::from(values[2]));
        assert_eq!(array.find_non_finite(), None);
        let picked: Vec<glam::Vec3> = [values[2], values[0], values[2]].iter().map(|&v| v.into()).collect();
        assert_eq!(array.gather(&[2, 0, 2]), picked);
        let clone = array.clone();
        assert!(array.is_undecoded(), "get, gather, count and the finite check decode nothing");
        let expected: Vec<glam::Vec3> = values.iter().map(|&v| v.into()).collect();
        assert_eq!(&array[..], &expected[..]);
        assert!(!array.is_undecoded() && !clone.is_undecoded(), "clones share the decoded vectors");
        assert_eq!(array.get(1), expected[1]);
        assert_eq!(array.gather(&[2, 0, 2]), picked, "decoded, the same vectors");
        assert_eq!(array, Vec3Array::from(expected.clone()));
        assert_eq!(clone.into_vec(), expected);
    }

    #[test]
    fn into_vec_gives_the_vectors_whether_decoded_shared_or_neither() {
        let dir = tempfile::tempdir().unwrap();
        let values = [[1.0, 2.0, 3.0], [-4.0, 5.5, 0.25]];
        let expected: Vec<glam::Vec3> = values.iter().map(|&v| v.into()).collect();
        let lazy = || Vec3Array::lazy(mapped_vectors(dir.path(), &values), 24, 2).unwrap();
        // Undecoded and unshared: decoded straight into the result.
        assert_eq!(lazy().into_vec(), expected);
        // Decoded and unshared: the decoded vectors themselves.
        let decoded = lazy();
        assert_eq!(decoded.len(), 2);
        assert_eq!(decoded.into_vec(), expected);
        // Shared with a clone: copied, and the clone keeps its vectors.
        let shared = lazy();
        let clone = shared.clone();
        assert_eq!(shared.into_vec(), expected);
        assert_eq!(&clone[..], &expected[..]);
    }

    #[test]
    fn lazy_vectors_find_the_first_value_that_is_not_finite_without_decoding() {
        let dir = tempfile::tempdir().unwrap();
        for (bad, at) in [(f32::NAN, 0), (f32::INFINITY, 1), (f32::NEG_INFINITY, 2)] {
            let mut values = [[1.0f32; 3]; 4];
            values[at + 1][at] = bad;
            values[3][0] = f32::NAN;
            let array = Vec3Array::lazy(mapped_vectors(dir.path(), &values), 24, 4).unwrap();
            assert_eq!(array.find_non_finite(), Some(at + 1), "{bad}");
            assert!(array.is_undecoded());
            let decoded = Vec3Array::from(array.to_vec());
            assert_eq!(decoded.find_non_finite(), Some(at + 1), "the decoded check agrees");
            // Packed (12 bytes apart), scanned word by word.
            let path = dir.path().join("packed.bin");
            std::fs::write(&path, values.iter().flatten().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>()).unwrap();
            let packed = Bytes::map(&File::open(&path).unwrap(), 48, &path, "the test file").unwrap();
            assert_eq!(Vec3Array::lazy(packed, 12, 4).unwrap().find_non_finite(), Some(at + 1), "packed {bad}");
        }
    }

    #[test]
    fn the_first_non_finite_element_is_found_in_any_block() {
        // 1000 packed VEC3 (3000 words: 11 blocks and a part): bad words on both sides
        // of block boundaries, in the last element, and none.
        let words = |bad: Option<(usize, f32)>| -> Vec<u8> {
            (0..3000)
                .flat_map(|w| match bad {
                    Some((at, x)) if at == w => x.to_le_bytes(),
                    _ => (w as f32 * -0.37).to_le_bytes(),
                })
                .collect()
        };
        assert_eq!(first_non_finite(&words(None), 1000, 12, 12), None);
        for (word, x) in
            [(0, f32::NAN), (255, f32::INFINITY), (256, f32::NEG_INFINITY), (2047, f32::NAN), (2999, f32::NAN)]
        {
            let data = words(Some((word, x)));
            assert_eq!(first_non_finite(&data, 1000, 12, 12), Some(word / 3), "word {word}");
            // A scalar accessor over the same words.
            assert_eq!(first_non_finite(&data, 3000, 4, 4), Some(word), "scalar word {word}");
        }
        // Two bad words in different blocks: the first wins.
        let mut data = words(Some((1500, f32::NAN)));
        data[2900 * 4..2901 * 4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(first_non_finite(&data, 1000, 12, 12), Some(500));
    }

    #[test]
    fn float_bounds_are_the_bounds_of_each_component_whatever_the_layout() {
        // Pseudo-random floats with a NaN and infinities among them (left out), packed
        // VEC3 (every count around the four-at-a-time groups), interleaved VEC3, and VEC2
        // and scalars.
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            ((seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 8.0
        };
        let mut values: Vec<f32> = (0..800).map(|_| next()).collect();
        values[7] = f32::NAN;
        values[301] = f32::INFINITY;
        values[302] = f32::NEG_INFINITY;
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        for (n, stride) in [(3, 12), (3, 24), (2, 8), (1, 4), (1, 12)] {
            let max_count = (bytes.len() - 4 * n) / stride + 1;
            for count in [0, 1, 3, 4, 5, 7, 8, 9, 63, max_count] {
                let (lo, hi) = float_bounds(&bytes, count, stride, n);
                for c in 0..n {
                    let column = (0..count).map(|i| values[(i * stride) / 4 + c]).filter(|v| v.is_finite());
                    let want_lo = column.clone().fold(f32::INFINITY, f32::min);
                    let want_hi = column.fold(f32::NEG_INFINITY, f32::max);
                    assert_eq!((lo[c], hi[c]), (want_lo, want_hi), "{n} components, stride {stride}, {count}");
                }
            }
        }
    }

    #[test]
    fn only_mapped_bytes_that_hold_every_vector_are_left_undecoded() {
        let dir = tempfile::tempdir().unwrap();
        let mapped = mapped_vectors(dir.path(), &[[1.0; 3], [2.0; 3]]);
        assert!(Vec3Array::lazy(mapped.clone(), 24, 2).is_some());
        // 2 × 24 − 12 bytes suffice for two vectors; a third would run past the end.
        assert!(Vec3Array::lazy(mapped.slice(0..36).unwrap(), 24, 2).is_some());
        assert!(Vec3Array::lazy(mapped.slice(0..35).unwrap(), 24, 2).is_none());
        assert!(Vec3Array::lazy(mapped.clone(), 24, 3).is_none());
        assert!(Vec3Array::lazy(mapped.clone(), 8, 2).is_none(), "vectors may not overlap");
        assert!(Vec3Array::lazy(mapped.clone(), 24, 0).is_none(), "nothing to leave undecoded");
        assert!(Vec3Array::lazy(Bytes::from(mapped.to_vec()), 24, 2).is_none(), "owned bytes decode now");
    }
}
