//! The numeric codes glTF takes from OpenGL: accessor component types and bufferView
//! targets. They are defined here once; everything else names them.

/// `componentType` 5120: signed byte.
pub const BYTE: u32 = 5120;
/// `componentType` 5121: unsigned byte.
pub const UNSIGNED_BYTE: u32 = 5121;
/// `componentType` 5122: signed short.
pub const SHORT: u32 = 5122;
/// `componentType` 5123: unsigned short.
pub const UNSIGNED_SHORT: u32 = 5123;
/// `componentType` 5125: unsigned int (indices only).
pub const UNSIGNED_INT: u32 = 5125;
/// `componentType` 5126: 32-bit float.
pub const FLOAT: u32 = 5126;

/// bufferView `target` 34962: vertex attributes.
pub const ARRAY_BUFFER: u32 = 34962;
/// bufferView `target` 34963: indices.
pub const ELEMENT_ARRAY_BUFFER: u32 = 34963;
