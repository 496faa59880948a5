//! morphmix: composite glTF 2.0 morph targets from recipes.
//!
//! The data flows through the modules in this order:
//!
//! 1. [`gltf`] loads a `.gltf`, `.glb` or `.vrm` into a lossless [`gltf::Asset`]
//!    (the JSON kept as a `serde_json::Value`, buffers as bytes) and decodes accessors.
//! 2. [`mesh`] builds the mesh model of one glTF mesh: all triangle primitives together,
//!    welded into nodes, with their adjacency, expressions, D, τ and σ(τ).
//! 3. [`select`] turns a recipe region into a set of selected nodes.
//! 4. [`falloff`] grows a selection with the paper's rings and transition curves, and
//!    [`refine`] lowers the weights with the Hausdorff condition (eq. 9).
//! 5. [`compose`] mixes expressions with the region weights into a new target.
//! 6. [`gltf`] appends the new targets and masks and saves the asset.
//!
//! Only [`gltf`]'s load and save touch the file system; everything between is pure.

pub mod bake;
pub mod build;
pub mod compose;
pub mod error;
pub mod falloff;
pub mod gltf;
pub mod inspect;
pub mod io;
pub mod mesh;
pub mod procedural;
pub mod recipe;
pub mod refine;
pub mod select;
pub mod write;

pub use error::{Error, ErrorKind, Result, Warning};
