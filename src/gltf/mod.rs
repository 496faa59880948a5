//! glTF 2.0 input and output: the lossless [`Asset`], its accessors, and saving.
//!
//! This is the only part of the library that touches the file system.

pub mod accessor;
mod asset;
mod bytes;
mod document_rules;
pub mod gl;
pub mod glb;
mod image_header;
mod link_rules;
pub mod meshopt;
mod property_rules;
mod save;
pub mod uri;
mod usage_rules;
pub mod validate;
pub mod value_rules;

pub use asset::{Asset, Buffer, BufferOrigin, Container, LoadOptions};
pub use bytes::{Bytes, Vec3Array, MAP_THRESHOLD};
pub use save::{
    check_not_read, glb_bytes, render_files, save, save_with_files, save_with_files_when, write_file_atomically,
    SaveOptions,
};
