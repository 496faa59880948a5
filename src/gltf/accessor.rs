//! Accessor decoding (glTF 2.0 §3.6.2), written out rather than borrowed.
//!
//! Covers every component type, `normalized` integers (KHR_mesh_quantization), any
//! `byteStride`, matrix column padding, sparse accessors over a bufferView or over
//! zeros, and accessors without a bufferView (all zeros). Every offset is checked
//! against the bufferView and buffer before a byte is read, so a lying accessor is an
//! error naming `/accessors/i`, never a panic or garbage.

use serde_json::Value;

use crate::error::{Error, ErrorKind, Result};
use crate::gltf::{gl, Asset, BufferOrigin, Bytes, Vec3Array};

/// A component type (`componentType`) of an accessor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentType {
    /// [`gl::BYTE`]
    I8,
    /// [`gl::UNSIGNED_BYTE`]
    U8,
    /// [`gl::SHORT`]
    I16,
    /// [`gl::UNSIGNED_SHORT`]
    U16,
    /// [`gl::UNSIGNED_INT`]
    U32,
    /// [`gl::FLOAT`]
    F32,
}

impl ComponentType {
    /// From the glTF enum value.
    pub fn from_gl(code: u64) -> Option<Self> {
        let code = u32::try_from(code).ok()?;
        Some(match code {
            gl::BYTE => ComponentType::I8,
            gl::UNSIGNED_BYTE => ComponentType::U8,
            gl::SHORT => ComponentType::I16,
            gl::UNSIGNED_SHORT => ComponentType::U16,
            gl::UNSIGNED_INT => ComponentType::U32,
            gl::FLOAT => ComponentType::F32,
            _ => return None,
        })
    }

    /// The glTF enum value.
    pub fn gl(self) -> u32 {
        match self {
            ComponentType::I8 => gl::BYTE,
            ComponentType::U8 => gl::UNSIGNED_BYTE,
            ComponentType::I16 => gl::SHORT,
            ComponentType::U16 => gl::UNSIGNED_SHORT,
            ComponentType::U32 => gl::UNSIGNED_INT,
            ComponentType::F32 => gl::FLOAT,
        }
    }

    /// Size in bytes.
    pub fn size(self) -> usize {
        match self {
            ComponentType::I8 | ComponentType::U8 => 1,
            ComponentType::I16 | ComponentType::U16 => 2,
            ComponentType::U32 | ComponentType::F32 => 4,
        }
    }

    #[inline]
    fn read(self, b: &[u8], normalized: bool) -> f32 {
        // Normalisation follows glTF 2.0 §3.11 (signed: max(c / MAX, -1)).
        match self {
            ComponentType::I8 => {
                let c = b[0] as i8 as f32;
                if normalized {
                    (c / 127.0).max(-1.0)
                } else {
                    c
                }
            }
            ComponentType::U8 => {
                let c = b[0] as f32;
                if normalized {
                    c / 255.0
                } else {
                    c
                }
            }
            ComponentType::I16 => {
                let c = i16::from_le_bytes([b[0], b[1]]) as f32;
                if normalized {
                    (c / 32767.0).max(-1.0)
                } else {
                    c
                }
            }
            ComponentType::U16 => {
                let c = u16::from_le_bytes([b[0], b[1]]) as f32;
                if normalized {
                    c / 65535.0
                } else {
                    c
                }
            }
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        }
    }

    /// [`ComponentType::read`] in double precision: the stored value, normalized (glTF
    /// 2.0 §3.11) with the division made in double precision, as the validator makes it.
    fn read_f64(self, b: &[u8], normalized: bool) -> f64 {
        let stored = self.read_stored(b);
        match (normalized, self) {
            (true, ComponentType::I8) => (stored / 127.0).max(-1.0),
            (true, ComponentType::U8) => stored / 255.0,
            (true, ComponentType::I16) => (stored / 32767.0).max(-1.0),
            (true, ComponentType::U16) => stored / 65535.0,
            _ => stored,
        }
    }

    /// The component as stored, integers not normalized: what an accessor's `min` and
    /// `max` are compared with (exact, as every component type fits an f64).
    fn read_stored(self, b: &[u8]) -> f64 {
        match self {
            ComponentType::I8 => f64::from(b[0] as i8),
            ComponentType::U8 => f64::from(b[0]),
            ComponentType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            ComponentType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            ComponentType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            ComponentType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    }

    fn read_u32(self, b: &[u8]) -> u32 {
        match self {
            ComponentType::I8 | ComponentType::U8 => b[0] as u32,
            ComponentType::I16 | ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u32,
        }
    }
}

/// The element type (`type`) of an accessor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementType {
    /// One component.
    Scalar,
    /// Two components.
    Vec2,
    /// Three components.
    Vec3,
    /// Four components.
    Vec4,
    /// 2×2 column-major.
    Mat2,
    /// 3×3 column-major.
    Mat3,
    /// 4×4 column-major.
    Mat4,
}

impl ElementType {
    /// From the glTF string.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "SCALAR" => ElementType::Scalar,
            "VEC2" => ElementType::Vec2,
            "VEC3" => ElementType::Vec3,
            "VEC4" => ElementType::Vec4,
            "MAT2" => ElementType::Mat2,
            "MAT3" => ElementType::Mat3,
            "MAT4" => ElementType::Mat4,
            _ => return None,
        })
    }

    /// The glTF string.
    pub fn name(self) -> &'static str {
        match self {
            ElementType::Scalar => "SCALAR",
            ElementType::Vec2 => "VEC2",
            ElementType::Vec3 => "VEC3",
            ElementType::Vec4 => "VEC4",
            ElementType::Mat2 => "MAT2",
            ElementType::Mat3 => "MAT3",
            ElementType::Mat4 => "MAT4",
        }
    }

    /// Components per element.
    pub fn components(self) -> usize {
        match self {
            ElementType::Scalar => 1,
            ElementType::Vec2 => 2,
            ElementType::Vec3 => 3,
            ElementType::Vec4 | ElementType::Mat2 => 4,
            ElementType::Mat3 => 9,
            ElementType::Mat4 => 16,
        }
    }

    /// (columns, rows) of a matrix, or (1, components) for scalars and vectors.
    fn columns_rows(self) -> (usize, usize) {
        match self {
            ElementType::Mat2 => (2, 2),
            ElementType::Mat3 => (3, 3),
            ElementType::Mat4 => (4, 4),
            other => (1, other.components()),
        }
    }
}

/// The header of an accessor, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct AccessorInfo {
    /// Index in `accessors`.
    pub index: usize,
    /// Number of elements.
    pub count: usize,
    /// Component type.
    pub component_type: ComponentType,
    /// Element type.
    pub element_type: ElementType,
    /// Integer components map to [0,1] or [-1,1].
    pub normalized: bool,
    /// The bufferView, if any (absent: the base is all zeros).
    pub buffer_view: Option<usize>,
    /// Offset inside the bufferView.
    pub byte_offset: usize,
    /// True when the accessor has a `sparse` object.
    pub sparse: bool,
}

impl AccessorInfo {
    /// Bytes of one element as packed in a buffer, with matrix column padding.
    pub fn element_size(&self) -> usize {
        packed_element_size(self.component_type, self.element_type)
    }
}

fn packed_element_size(ct: ComponentType, et: ElementType) -> usize {
    let (columns, rows) = et.columns_rows();
    if columns == 1 {
        rows * ct.size()
    } else {
        columns * (rows * ct.size()).next_multiple_of(4)
    }
}

/// The bytes one element spans: its packed size without the padding after its last
/// column (a byte MAT2 spans 6 of its 8). An accessor's last element needs only these,
/// which is how glTF (and the Khronos validator) measures an accessor's length.
fn element_extent(ct: ComponentType, et: ElementType) -> usize {
    let (columns, rows) = et.columns_rows();
    let column = rows * ct.size();
    (columns - 1) * column.next_multiple_of(4) + column
}

fn place(index: usize) -> String {
    format!("/accessors/{index}")
}

/// `key` of `v` as a usize. `place` names `v` in an error; it is a closure because a
/// load reads thousands of these, and formatting each place would cost more than the
/// reads.
fn get_usize(v: &Value, key: &str, place: &dyn Fn() -> String, default: Option<usize>) -> Result<usize> {
    match v.get(key) {
        None => default.ok_or_else(|| Error::invalid(place(), format!("missing required \"{key}\""))),
        Some(x) => x.as_u64().and_then(|n| usize::try_from(n).ok()).ok_or_else(|| {
            Error::invalid(format!("{}/{key}", place()), format!("\"{key}\" is not a non-negative integer: {x}"))
        }),
    }
}

/// Reads and validates an accessor's header.
pub fn info(asset: &Asset, index: usize, referenced_from: &str) -> Result<AccessorInfo> {
    let acc = asset.element("accessors", index, referenced_from)?;
    let p = || place(index);
    let count = get_usize(acc, "count", &p, None)?;
    let ct_code = get_usize(acc, "componentType", &p, None)?;
    let component_type = ComponentType::from_gl(ct_code as u64)
        .ok_or_else(|| Error::invalid(format!("{}/componentType", p()), format!("unknown componentType {ct_code}")))?;
    let type_name = acc.get("type").and_then(Value::as_str).unwrap_or("");
    let element_type = ElementType::parse(type_name)
        .ok_or_else(|| Error::invalid(format!("{}/type", p()), format!("unknown accessor type {type_name:?}")))?;
    let normalized = acc.get("normalized").and_then(Value::as_bool).unwrap_or(false);
    let buffer_view = match acc.get("bufferView") {
        None => None,
        Some(_) => Some(get_usize(acc, "bufferView", &p, None)?),
    };
    let byte_offset = get_usize(acc, "byteOffset", &p, Some(0))?;
    Ok(AccessorInfo {
        index,
        count,
        component_type,
        element_type,
        normalized,
        buffer_view,
        byte_offset,
        sparse: acc.get("sparse").is_some(),
    })
}

/// A bufferView's bytes (decoded, for a compressed one) and stride, bounds-checked
/// against its buffer.
pub(crate) fn view_bytes<'a>(
    asset: &'a Asset,
    view_index: usize,
    referenced_from: &str,
) -> Result<(&'a [u8], Option<usize>)> {
    let view = asset.element("bufferViews", view_index, referenced_from)?;
    let p = || format!("/bufferViews/{view_index}");
    let buffer_index = get_usize(view, "buffer", &p, None)?;
    let offset = get_usize(view, "byteOffset", &p, Some(0))?;
    let length = get_usize(view, "byteLength", &p, None)?;
    let stride = match view.get("byteStride") {
        None => None,
        Some(_) => Some(get_usize(view, "byteStride", &p, None)?),
    };
    if let Some(decoded) = asset.decoded_view(view_index) {
        // A compressed view: accessors read the decoded bytes (exactly byteLength long,
        // checked when they were decoded).
        return Ok((decoded, stride));
    }
    let buffer = asset
        .buffers()
        .get(buffer_index)
        .ok_or_else(|| Error::invalid(format!("{}/buffer", p()), format!("buffer {buffer_index} does not exist")))?;
    if buffer.origin == BufferOrigin::Fallback {
        return Err(Error::new(
            ErrorKind::CannotCopy,
            format!("its bytes lie in buffer {buffer_index}, which has no data (no uri)"),
        )
        .at(p())
        .hint("give the buffer a uri to its data; a .gltf output keeps the document as it is, with nothing read"));
    }
    let bytes = offset.checked_add(length).and_then(|end| buffer.get(offset..end)).ok_or_else(|| {
        Error::invalid(
            p(),
            format!(
                "bytes {offset}..{} run past the end of buffer {buffer_index} ({} bytes)",
                offset.saturating_add(length),
                buffer.len()
            ),
        )
    })?;
    Ok((bytes, stride))
}

/// Calls `f(element, component_bytes)` for every element of a dense (non-sparse) range.
/// A dense range's bytes, stride and element size, checked against its bufferView.
fn dense_range<'a>(
    asset: &'a Asset,
    info: &AccessorInfo,
    view_index: usize,
    byte_offset: usize,
    count: usize,
    p: &str,
) -> Result<(&'a [u8], usize, usize)> {
    let (bytes, stride) = view_bytes(asset, view_index, p)?;
    let (stride, elem) = dense_layout(info, view_index, bytes.len(), stride, byte_offset, count, p)?;
    Ok((bytes, stride, elem))
}

/// The stride and element size of `count` elements from `byte_offset` in a bufferView
/// of `view_len` bytes and byteStride `stride`, checked to fit it: the last element
/// needs only its [`element_extent`].
fn dense_layout(
    info: &AccessorInfo,
    view_index: usize,
    view_len: usize,
    stride: Option<usize>,
    byte_offset: usize,
    count: usize,
    p: &str,
) -> Result<(usize, usize)> {
    let elem = packed_element_size(info.component_type, info.element_type);
    let stride = stride.unwrap_or(elem);
    if stride < elem {
        return Err(Error::invalid(p, format!("byteStride {stride} is smaller than one element ({elem} bytes)")));
    }
    if count == 0 {
        return Ok((stride, elem));
    }
    let extent = element_extent(info.component_type, info.element_type);
    let needed =
        (count - 1).checked_mul(stride).and_then(|x| x.checked_add(byte_offset)).and_then(|x| x.checked_add(extent));
    match needed {
        Some(n) if n <= view_len => Ok((stride, elem)),
        _ => Err(Error::invalid(p, format!(
            "{count} elements of {elem} bytes (stride {stride}) from offset {byte_offset} run past bufferView {view_index} ({view_len} bytes)"
        ))),
    }
}

/// A bufferView's declared byteLength and byteStride, for a view whose bytes cannot be
/// read (its buffer has no data).
fn declared_view(asset: &Asset, view_index: usize, p: &str) -> Result<(usize, Option<usize>)> {
    let view = asset.element("bufferViews", view_index, p)?;
    let vp = || format!("/bufferViews/{view_index}");
    let length = get_usize(view, "byteLength", &vp, None)?;
    let stride = match view.get("byteStride") {
        None => None,
        Some(_) => Some(get_usize(view, "byteStride", &vp, None)?),
    };
    Ok((length, stride))
}

/// Calls `f(element, component_bytes)` for every element of a dense (non-sparse) range.
fn for_each_dense(
    asset: &Asset,
    info: &AccessorInfo,
    view_index: usize,
    byte_offset: usize,
    count: usize,
    p: &str,
    mut f: impl FnMut(usize, &[u8]),
) -> Result<()> {
    let (bytes, stride, _) = dense_range(asset, info, view_index, byte_offset, count, p)?;
    let extent = element_extent(info.component_type, info.element_type);
    for i in 0..count {
        let start = byte_offset + i * stride;
        f(i, &bytes[start..start + extent]);
    }
    Ok(())
}

/// Checks, before anything is allocated, that decoding the accessor is bounded by the
/// asset's own data: a bufferView-backed accessor must fit its view, and one without a
/// bufferView (zeros, or sparse over zeros) may have at most one element per 4 bytes of
/// buffer data (real attributes of that count need at least that much data elsewhere:
/// POSITION takes 4 bytes per vertex even quantized), with a floor for tiny assets.
pub(crate) fn check_bounded(asset: &Asset, info: &AccessorInfo, p: &str) -> Result<()> {
    match info.buffer_view {
        Some(view) => match dense_range(asset, info, view, info.byte_offset, info.count, p) {
            // Bytes that are not there are measured by the view's declared length, as the
            // validator measures them.
            Err(e) if e.kind() == ErrorKind::CannotCopy => {
                let (view_len, stride) = declared_view(asset, view, p)?;
                dense_layout(info, view, view_len, stride, info.byte_offset, info.count, p).map(drop)
            }
            other => other.map(drop),
        },
        None => {
            let data: usize = asset.buffers().iter().map(|b| b.len()).sum();
            let cap = (data / 4).max(1 << 16);
            if info.count > cap {
                Err(Error::invalid(p, format!(
                    "count {} is implausibly large for an accessor without a bufferView: the asset holds {data} bytes of data",
                    info.count
                ))
                .hint("an accessor without bufferView is all zeros; give it a bufferView or a smaller count"))
            } else {
                Ok(())
            }
        }
    }
}

/// Decodes a float-valued accessor (any component type, normalized or not) into a
/// flat array of `count × components` values, sparse substitution applied.
pub fn read_f32(asset: &Asset, index: usize, referenced_from: &str) -> Result<(AccessorInfo, Vec<f32>)> {
    // Plain floats (nearly every position, normal and delta): whole elements at a time,
    // which the compiler turns into wide loads.
    read_values(asset, index, referenced_from, ComponentType::read, Some(decode_plain::<f32>))
}

/// [`read_f32`] in double precision, the way the Khronos validator reads values to
/// check them: floats widened exactly, normalized integers divided in double precision
/// (glTF 2.0 §3.11), other integers as stored.
pub fn read_f64(asset: &Asset, index: usize, referenced_from: &str) -> Result<(AccessorInfo, Vec<f64>)> {
    read_values(asset, index, referenced_from, ComponentType::read_f64, Some(decode_plain::<f64>))
}

/// Decodes plain dense floats: (bytes, offset, stride, components, out).
type PlainDecoder<T> = fn(&[u8], usize, usize, usize, &mut [T]);

/// The body of [`read_f32`] and [`read_f64`]: every element decoded with `component`,
/// or for plain dense floats by `plain` (bytes, offset, stride, components, out).
fn read_values<T: Copy + Default>(
    asset: &Asset,
    index: usize,
    referenced_from: &str,
    component: impl Fn(ComponentType, &[u8], bool) -> T + Copy,
    plain: Option<PlainDecoder<T>>,
) -> Result<(AccessorInfo, Vec<T>)> {
    let info = info(asset, index, referenced_from)?;
    let p = place(index);
    let n = info.element_type.components();
    let total = info.count.checked_mul(n).ok_or_else(|| Error::invalid(&p, "count overflows"))?;
    check_bounded(asset, &info, &p)?;
    let mut out = Vec::new();
    out.try_reserve_exact(total)
        .map_err(|_| Error::invalid(&p, format!("count {} does not fit in memory", info.count)))?;
    out.resize(total, T::default());
    if let Some(view) = info.buffer_view {
        match (plain, plain_f32(&info)) {
            (Some(plain), Some(fast)) => {
                let (bytes, stride, _) = dense_range(asset, &info, view, info.byte_offset, info.count, &p)?;
                plain(bytes, info.byte_offset, stride, fast, &mut out);
            }
            _ => for_each_dense(asset, &info, view, info.byte_offset, info.count, &p, |i, src| {
                decode_element(&info, src, &mut out[i * n..(i + 1) * n], component)
            })?,
        }
    }
    if info.sparse {
        let (indices, values_view, values_offset) = sparse_parts(asset, &info)?;
        let sp = format!("{p}/sparse/values");
        for_each_dense(asset, &info, values_view, values_offset, indices.len(), &sp, |j, src| {
            let target = indices[j] as usize;
            decode_element(&info, src, &mut out[target * n..(target + 1) * n], component);
        })?;
    }
    Ok((info, out))
}

/// Decodes one element's components from `src` into `dst` with `component` (type,
/// bytes, `normalized`), skipping the padding that ends each column of a small matrix.
fn decode_element<T>(
    info: &AccessorInfo,
    src: &[u8],
    dst: &mut [T],
    component: impl Fn(ComponentType, &[u8], bool) -> T,
) {
    let (columns, rows) = info.element_type.columns_rows();
    let cs = info.component_type.size();
    let column_bytes = if columns == 1 { rows * cs } else { (rows * cs).next_multiple_of(4) };
    for c in 0..columns {
        for r in 0..rows {
            let at = c * column_bytes + r * cs;
            dst[c * rows + r] = component(info.component_type, &src[at..at + cs], info.normalized);
        }
    }
}

/// What [`stored_bounds`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredBounds {
    /// The smallest finite value of each component (+∞ when there is none).
    pub min: Vec<f64>,
    /// The largest finite value of each component (−∞ when there is none).
    pub max: Vec<f64>,
}

/// The smallest and the largest value of each component of accessor `index`, as stored
/// (integers not normalized, sparse values in place; values that are not finite are
/// left out, as errors of their own). Nothing is decoded into memory: plain dense
/// floats are read where they lie, everything else element by element, with the checks
/// of [`read_f32`].
pub fn stored_bounds(asset: &Asset, index: usize, referenced_from: &str) -> Result<StoredBounds> {
    let info = info(asset, index, referenced_from)?;
    let p = place(index);
    if let (Some(view), Some(n), false) = (info.buffer_view, plain_f32(&info), info.sparse) {
        let (bytes, stride, _) = dense_range(asset, &info, view, info.byte_offset, info.count, &p)?;
        let data = if info.count == 0 { &[][..] } else { &bytes[info.byte_offset..] };
        let (lo, hi) = crate::gltf::bytes::float_bounds(data, info.count, stride, n);
        let widen = |v: Vec<f32>| v.into_iter().map(f64::from).collect();
        return Ok(StoredBounds { min: widen(lo), max: widen(hi) });
    }
    check_bounded(asset, &info, &p)?;
    let n = info.element_type.components();
    let mut lo = vec![f64::INFINITY; n];
    let mut hi = vec![f64::NEG_INFINITY; n];
    let mut element = vec![0.0f64; n];
    let mut fold = |element: &[f64]| {
        for (c, &v) in element.iter().enumerate() {
            if v.is_finite() {
                lo[c] = lo[c].min(v);
                hi[c] = hi[c].max(v);
            }
        }
    };
    let stored = |ct: ComponentType, b: &[u8], _| ct.read_stored(b);
    // Sparse indices are strictly increasing (checked): the base elements they replace
    // are passed over in one walk.
    let (replaced, values) = match info.sparse {
        true => {
            let (indices, view, offset) = sparse_parts(asset, &info)?;
            (indices, Some((view, offset)))
        }
        false => (Vec::new(), None),
    };
    match info.buffer_view {
        Some(view) => {
            let mut next = replaced.iter().peekable();
            for_each_dense(asset, &info, view, info.byte_offset, info.count, &p, |i, src| {
                if next.next_if(|&&r| r as usize == i).is_none() {
                    decode_element(&info, src, &mut element, stored);
                    fold(&element);
                }
            })?;
        }
        // Zeros where nothing replaces them.
        None if replaced.len() < info.count => fold(&vec![0.0; n]),
        None => {}
    }
    if let Some((view, offset)) = values {
        let sp = format!("{p}/sparse/values");
        for_each_dense(asset, &info, view, offset, replaced.len(), &sp, |_, src| {
            decode_element(&info, src, &mut element, stored);
            fold(&element);
        })?;
    }
    Ok(StoredBounds { min: lo, max: hi })
}

/// Checks a sparse accessor's indices (in range, strictly increasing, inside their
/// bufferView) and that its values fit their bufferView, without decoding the values.
pub(crate) fn check_sparse(asset: &Asset, info: &AccessorInfo) -> Result<()> {
    let (indices, values_view, values_offset) = sparse_parts(asset, info)?;
    let sp = format!("{}/sparse/values", place(info.index));
    dense_range(asset, info, values_view, values_offset, indices.len(), &sp).map(|_| ())
}

/// For a non-normalized FLOAT scalar or vector accessor, its component count: the layout
/// [`decode_plain`] reads.
fn plain_f32(info: &AccessorInfo) -> Option<usize> {
    let (columns, rows) = info.element_type.columns_rows();
    (info.component_type == ComponentType::F32 && columns == 1).then_some(rows)
}

/// Decodes `out.len() / n` elements of `n` little-endian floats from `bytes` at `offset`,
/// `stride` apart (bounds checked by the caller's [`dense_range`]), widened to `T`.
fn decode_plain<T: From<f32>>(bytes: &[u8], offset: usize, stride: usize, n: usize, out: &mut [T]) {
    // No element, no bytes to look at (the offset of an empty accessor is not checked).
    if out.is_empty() {
        return;
    }
    let float = |b: &[u8]| T::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    if stride == 4 * n {
        let packed = &bytes[offset..offset + out.len() * 4];
        for (dst, src) in out.iter_mut().zip(packed.chunks_exact(4)) {
            *dst = float(src);
        }
        return;
    }
    for (i, dst) in out.chunks_exact_mut(n).enumerate() {
        let src = &bytes[offset + i * stride..offset + i * stride + 4 * n];
        for (d, b) in dst.iter_mut().zip(src.chunks_exact(4)) {
            *d = float(b);
        }
    }
}

/// An accessor's header and, when found, an element's index and components.
pub type Found = (AccessorInfo, Option<(usize, Vec<f32>)>);

/// The first element (index and components) of a float-valued accessor for which
/// `matches` holds, with every check of [`read_f32`] made. A dense accessor is scanned
/// in place, without decoding it into memory, which is how values that a caller does not
/// keep (a `copy`'s geometry, target normals no recipe entry composes) are still checked;
/// sparse and zero-filled accessors are decoded first.
pub fn find_f32(asset: &Asset, index: usize, referenced_from: &str, matches: impl Fn(&[f32]) -> bool) -> Result<Found> {
    let info = info(asset, index, referenced_from)?;
    let p = place(index);
    let n = info.element_type.components();
    let view = match info.buffer_view {
        Some(view) if !info.sparse => view,
        _ => {
            let (info, flat) = read_f32(asset, index, referenced_from)?;
            let found = flat.chunks_exact(n.max(1)).position(&matches);
            return Ok((info, found.map(|i| (i, flat[i * n..(i + 1) * n].to_vec()))));
        }
    };
    info.count.checked_mul(n).ok_or_else(|| Error::invalid(&p, "count overflows"))?;
    let (bytes, stride, _) = dense_range(asset, &info, view, info.byte_offset, info.count, &p)?;
    if let Some(n) = plain_f32(&info) {
        // Decoded a block at a time, so the scan runs at the speed of the fast decoder
        // without holding the whole accessor.
        const BLOCK: usize = 4096;
        let mut block = vec![0.0f32; BLOCK.min(info.count) * n];
        for first in (0..info.count).step_by(BLOCK) {
            let len = BLOCK.min(info.count - first);
            let out = &mut block[..len * n];
            decode_plain(bytes, info.byte_offset + first * stride, stride, n, out);
            if let Some(k) = out.chunks_exact(n).position(&matches) {
                return Ok((info, Some((first + k, out[k * n..(k + 1) * n].to_vec()))));
            }
        }
        return Ok((info, None));
    }
    let (columns, rows) = info.element_type.columns_rows();
    let cs = info.component_type.size();
    let column_bytes = if columns == 1 { rows * cs } else { (rows * cs).next_multiple_of(4) };
    let mut element = vec![0.0f32; n];
    for i in 0..info.count {
        let src = &bytes[info.byte_offset + i * stride..];
        for c in 0..columns {
            for r in 0..rows {
                let at = c * column_bytes + r * cs;
                element[c * rows + r] = info.component_type.read(&src[at..at + cs], info.normalized);
            }
        }
        if matches(&element) {
            return Ok((info, Some((i, element))));
        }
    }
    Ok((info, None))
}

/// [`find_f32`] of the first element with a component that is not finite (NaN or
/// infinite), with the same checks. On plain floats the exponent bits are tested where
/// they lie, without decoding a value: this is how the target normals that no build
/// keeps are still checked, at the speed of reading them.
pub fn find_non_finite(asset: &Asset, index: usize, referenced_from: &str) -> Result<Found> {
    let not_finite = |c: &[f32]| !c.iter().all(|x| x.is_finite());
    let info = info(asset, index, referenced_from)?;
    let (Some(view), Some(n), false) = (info.buffer_view, plain_f32(&info), info.sparse) else {
        return find_f32(asset, index, referenced_from, not_finite);
    };
    let p = place(index);
    info.count.checked_mul(n).ok_or_else(|| Error::invalid(&p, "count overflows"))?;
    let (bytes, stride, elem) = dense_range(asset, &info, view, info.byte_offset, info.count, &p)?;
    // No element, no bytes to look at (the offset of an empty accessor is not checked).
    if info.count == 0 {
        return Ok((info, None));
    }
    let data = &bytes[info.byte_offset..];
    let found = crate::gltf::bytes::first_non_finite(data, info.count, stride, elem);
    let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    Ok((
        info,
        found.map(|i| {
            (i, data[i * stride..i * stride + elem].chunks_exact(4).map(|b| f32::from_bits(word(b))).collect())
        }),
    ))
}

/// The sparse indices (checked in range and strictly increasing) and where the values are.
fn sparse_parts(asset: &Asset, info: &AccessorInfo) -> Result<(Vec<u32>, usize, usize)> {
    let p = format!("{}/sparse", place(info.index));
    let acc = asset.element("accessors", info.index, &p)?;
    let sparse = &acc["sparse"];
    let count = get_usize(sparse, "count", &|| p.clone(), None)?;
    if count == 0 || count > info.count {
        return Err(Error::invalid(
            format!("{p}/count"),
            format!("sparse count {count} must be between 1 and the accessor's count {}", info.count),
        ));
    }
    let ip = format!("{p}/indices");
    let idx = &sparse["indices"];
    let iview = get_usize(idx, "bufferView", &|| ip.clone(), None)?;
    let ioffset = get_usize(idx, "byteOffset", &|| ip.clone(), Some(0))?;
    let ict_code = get_usize(idx, "componentType", &|| ip.clone(), None)?;
    let ict = match ComponentType::from_gl(ict_code as u64) {
        Some(c @ (ComponentType::U8 | ComponentType::U16 | ComponentType::U32)) => c,
        _ => {
            return Err(Error::invalid(
                format!("{ip}/componentType"),
                format!(
                    "sparse indices componentType {ict_code} is not {}, {} or {}",
                    gl::UNSIGNED_BYTE,
                    gl::UNSIGNED_SHORT,
                    gl::UNSIGNED_INT
                ),
            ))
        }
    };
    let (ibytes, _) = view_bytes(asset, iview, &ip)?;
    let needed = count.checked_mul(ict.size()).and_then(|x| x.checked_add(ioffset));
    if needed.is_none_or(|n| n > ibytes.len()) {
        return Err(Error::invalid(&ip, format!("{count} sparse indices run past bufferView {iview}")));
    }
    let mut indices = Vec::with_capacity(count);
    for i in 0..count {
        let at = ioffset + i * ict.size();
        let v = ict.read_u32(&ibytes[at..at + ict.size()]);
        if v as usize >= info.count {
            return Err(Error::invalid(
                &ip,
                format!("sparse index {v} (entry {i}) is out of range for count {}", info.count),
            ));
        }
        if let Some(&prev) = indices.last() {
            if v <= prev {
                return Err(Error::invalid(
                    &ip,
                    format!("sparse indices must strictly increase: entry {i} is {v} after {prev}"),
                ));
            }
        }
        indices.push(v);
    }
    let vp = format!("{p}/values");
    let values = &sparse["values"];
    let vview = get_usize(values, "bufferView", &|| vp.clone(), None)?;
    let voffset = get_usize(values, "byteOffset", &|| vp.clone(), Some(0))?;
    Ok((indices, vview, voffset))
}

/// Decodes an index accessor (unsigned integer scalars) to `u32`.
pub fn read_indices(asset: &Asset, index: usize, referenced_from: &str) -> Result<Vec<u32>> {
    let info = info(asset, index, referenced_from)?;
    let p = place(index);
    if info.element_type != ElementType::Scalar
        || !matches!(info.component_type, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
    {
        return Err(Error::invalid(
            &p,
            format!(
                "indices must be SCALAR of {}, {} or {}, not {} of {}",
                gl::UNSIGNED_BYTE,
                gl::UNSIGNED_SHORT,
                gl::UNSIGNED_INT,
                info.element_type.name(),
                info.component_type.gl()
            ),
        ));
    }
    check_bounded(asset, &info, &p)?;
    let mut out = Vec::new();
    out.try_reserve_exact(info.count)
        .map_err(|_| Error::invalid(&p, format!("count {} does not fit in memory", info.count)))?;
    out.resize(info.count, 0u32);
    let ct = info.component_type;
    if let Some(view) = info.buffer_view {
        for_each_dense(asset, &info, view, info.byte_offset, info.count, &p, |i, src| out[i] = ct.read_u32(src))?;
    }
    if info.sparse {
        let (indices, values_view, values_offset) = sparse_parts(asset, &info)?;
        let sp = format!("{p}/sparse/values");
        for_each_dense(asset, &info, values_view, values_offset, indices.len(), &sp, |j, src| {
            out[indices[j] as usize] = ct.read_u32(src)
        })?;
    }
    Ok(out)
}

/// Decodes a VEC3 float accessor into points.
pub fn read_vec3(asset: &Asset, index: usize, referenced_from: &str) -> Result<Vec<glam::Vec3>> {
    let info = info(asset, index, referenced_from)?;
    if let (Some(view), Some(3), false) = (info.buffer_view, plain_f32(&info), info.sparse) {
        return read_plain_vec3(asset, &info, view);
    }
    let (info, flat) = read_f32(asset, index, referenced_from)?;
    if info.element_type != ElementType::Vec3 {
        return Err(Error::invalid(
            place(index),
            format!("expected a VEC3 accessor, found {}", info.element_type.name()),
        ));
    }
    Ok(flat.chunks_exact(3).map(|c| glam::Vec3::new(c[0], c[1], c[2])).collect())
}

/// [`read_vec3`], with the same checks, except that a float accessor in a mapped buffer
/// is left undecoded until used ([`Vec3Array::lazy`]): its values are not checked here,
/// which [`Vec3Array::find_non_finite`] does without decoding them.
pub fn read_vec3_array(asset: &Asset, index: usize, referenced_from: &str) -> Result<Vec3Array> {
    if let Some(vectors) = mapped_vec3_array(asset, index, referenced_from)? {
        return Ok(vectors);
    }
    let info = info(asset, index, referenced_from)?;
    match (info.buffer_view, plain_f32(&info), info.sparse) {
        (Some(view), Some(3), false) => read_plain_vec3(asset, &info, view).map(Vec3Array::from),
        _ => read_vec3(asset, index, referenced_from).map(Vec3Array::from),
    }
}

/// The accessor's vectors left undecoded ([`Vec3Array::lazy`]) when they are plain
/// floats in a mapped buffer, with the checks [`read_vec3`] makes of where they lie but
/// none of their values; `None` for any other accessor (which this checks no further).
pub fn mapped_vec3_array(asset: &Asset, index: usize, referenced_from: &str) -> Result<Option<Vec3Array>> {
    let info = info(asset, index, referenced_from)?;
    let (Some(view), Some(3), false) = (info.buffer_view, plain_f32(&info), info.sparse) else {
        return Ok(None);
    };
    let p = place(index);
    info.count.checked_mul(3).ok_or_else(|| Error::invalid(&p, "count overflows"))?;
    let (bytes, stride, _) = dense_range(asset, &info, view, info.byte_offset, info.count, &p)?;
    Ok((info.count > 0)
        .then(|| mapped_view_range(asset, view, info.byte_offset..bytes.len()))
        .flatten()
        .and_then(|mapped| Vec3Array::lazy(mapped, stride, info.count)))
}

/// Bytes `range` of bufferView `view_index`, shared with the file's map; `None` for a
/// view that is compressed, not in a mapped buffer, or malformed (the callers have
/// checked the range against the view with [`dense_range`] already).
fn mapped_view_range(asset: &Asset, view_index: usize, range: std::ops::Range<usize>) -> Option<Bytes> {
    if asset.decoded_view(view_index).is_some() {
        return None;
    }
    let view = asset.array("bufferViews").get(view_index)?;
    let buffer = asset.buffers().get(view.get("buffer")?.as_u64()? as usize)?;
    let offset = view.get("byteOffset").map_or(Some(0), Value::as_u64)? as usize;
    buffer.shared(offset.checked_add(range.start)?..offset.checked_add(range.end)?)
}

/// [`read_vec3`] of a dense accessor of plain floats (nearly every position and delta),
/// straight into points: one allocation, written once, where [`read_f32`] would
/// zero-fill a flat array and then copy it. The same checks, in the same order.
fn read_plain_vec3(asset: &Asset, info: &AccessorInfo, view: usize) -> Result<Vec<glam::Vec3>> {
    let p = place(info.index);
    info.count.checked_mul(3).ok_or_else(|| Error::invalid(&p, "count overflows"))?;
    check_bounded(asset, info, &p)?;
    let mut out = Vec::new();
    out.try_reserve_exact(info.count)
        .map_err(|_| Error::invalid(&p, format!("count {} does not fit in memory", info.count)))?;
    let (bytes, stride, _) = dense_range(asset, info, view, info.byte_offset, info.count, &p)?;
    // No element, no bytes to look at (the offset of an empty accessor is not checked).
    if info.count == 0 {
        return Ok(out);
    }
    let float = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    // `dense_range` checked that every element's 12 bytes lie inside `bytes`.
    let data = &bytes[info.byte_offset..];
    out.extend((0..info.count).map(|i| {
        let e = &data[i * stride..i * stride + 12];
        glam::Vec3::new(float(&e[0..4]), float(&e[4..8]), float(&e[8..12]))
    }));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf::{uri, LoadOptions};

    fn asset(bytes: &[u8], views: serde_json::Value, accessors: serde_json::Value) -> Asset {
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": bytes.len(), "uri": uri::encode_data("application/octet-stream", bytes)}],
            "bufferViews": views,
            "accessors": accessors,
        });
        let options = LoadOptions { allow_invalid: true, ..LoadOptions::default() };
        Asset::from_bytes(doc.to_string().as_bytes(), None, std::path::Path::new("."), &options).unwrap()
    }

    #[test]
    fn a_small_matrix_needs_no_padding_after_its_last_column() {
        // Byte MAT2 columns are padded to 4 bytes, but an accessor's last element ends
        // with its last component: two of them fit 14 bytes, not 16.
        let bytes = [1u8, 2, 0, 0, 3, 4, 0, 0, 5, 6, 0, 0, 7, 8];
        let a = asset(
            &bytes,
            serde_json::json!([{"buffer": 0, "byteLength": 14}]),
            serde_json::json!([{"bufferView": 0, "componentType": 5121, "count": 2, "type": "MAT2"}]),
        );
        assert_eq!(read_f64(&a, 0, "t").unwrap().1, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        assert_eq!(stored_bounds(&a, 0, "t").unwrap().max, [5.0, 6.0, 7.0, 8.0]);
        assert_eq!(find_f32(&a, 0, "t", |e| e[0] == 5.0).unwrap().1, Some((1, vec![5.0, 6.0, 7.0, 8.0])));
        // One byte fewer is one too few.
        let short = asset(
            &bytes[..13],
            serde_json::json!([{"buffer": 0, "byteLength": 13}]),
            serde_json::json!([{"bufferView": 0, "componentType": 5121, "count": 2, "type": "MAT2"}]),
        );
        assert!(read_f64(&short, 0, "t").unwrap_err().to_string().contains("run past bufferView 0 (13 bytes)"));
    }

    #[test]
    fn the_bit_scan_finds_the_first_element_that_is_not_finite() {
        let bits =
            |c: Option<(usize, Vec<f32>)>| c.map(|(i, v)| (i, v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::from_bits(0xffc0_0001)] {
            for at in [0usize, 5, 13, 23] {
                let mut floats: Vec<f32> = (0..24).map(|i| i as f32 - 7.5).collect();
                floats[at] = bad;
                // The largest finite value shares all but the lowest exponent bit.
                floats[(at + 1) % 24] = f32::MAX;
                let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
                let a = asset(
                    &bytes,
                    serde_json::json!([{"buffer": 0, "byteLength": 96}, {"buffer": 0, "byteLength": 96, "byteStride": 16}]),
                    serde_json::json!([
                        {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3"},
                        {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"},
                        {"bufferView": 1, "componentType": 5126, "count": 5, "type": "VEC3", "byteOffset": 8},
                    ]),
                );
                for i in 0..3 {
                    let general = find_f32(&a, i, "t", |c| !c.iter().all(|x| x.is_finite())).unwrap().1;
                    assert_eq!(
                        bits(find_non_finite(&a, i, "t").unwrap().1),
                        bits(general),
                        "{bad} at {at}, accessor {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_fast_float_paths_agree_with_the_general_decoder() {
        let floats: Vec<f32> = (0..24).map(|i| i as f32 * 0.5 - 3.0).collect();
        let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        let a = asset(
            &bytes,
            serde_json::json!([{"buffer": 0, "byteLength": 96}, {"buffer": 0, "byteLength": 96, "byteStride": 16}]),
            serde_json::json!([
                {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3"},
                {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3", "byteOffset": 4},
                {"bufferView": 0, "componentType": 5126, "count": 0, "type": "VEC3", "byteOffset": 4000},
            ]),
        );
        let (_, packed) = read_f32(&a, 0, "t").unwrap();
        assert_eq!(packed, floats);
        let (_, strided) = read_f32(&a, 1, "t").unwrap();
        let expected: Vec<f32> = (0..6).flat_map(|i| floats[1 + 4 * i..4 + 4 * i].to_vec()).collect();
        assert_eq!(strided, expected);
        // find_f32 scans what read_f32 decodes.
        let (_, found) = find_f32(&a, 1, "t", |c| c[0] > 4.0).unwrap();
        let first = strided.chunks_exact(3).position(|c| c[0] > 4.0);
        assert_eq!(found.map(|(i, _)| i), first);
        // An empty accessor reads nothing, whatever its offset says.
        assert_eq!(read_f32(&a, 2, "t").unwrap().1, Vec::<f32>::new());
        assert_eq!(find_f32(&a, 2, "t", |_| true).unwrap().1, None);
        // find_non_finite finds what find_f32 finds, packed and strided.
        for i in 0..3 {
            let general = find_f32(&a, i, "t", |c| !c.iter().all(|x| x.is_finite())).unwrap().1;
            assert_eq!(find_non_finite(&a, i, "t").unwrap().1, general, "accessor {i}");
        }
        // read_vec3's direct path reads what read_f32 decodes, packed and strided.
        for i in 0..3 {
            let flat = read_f32(&a, i, "t").unwrap().1;
            let points: Vec<f32> = read_vec3(&a, i, "t").unwrap().iter().flat_map(|v| v.to_array()).collect();
            assert_eq!(points, flat, "accessor {i}");
        }
    }
}
