#![warn(missing_docs)]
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
//!    lowers the weights with its Hausdorff condition (eq. 9).
//! 5. [`compose`] mixes expressions with the region weights into a new target.
//! 6. [`gltf`] appends the new targets and masks and saves the asset.
//!
//! [`serve`] runs the same build in a loop behind a local HTTP server, for the bundled
//! WebGL2 viewer.
//!
//! Only [`gltf`]'s load and save (and [`io`], for recipes and painted masks) touch the
//! file system; everything between is pure and deterministic.
//!
//! # Example
//!
//! Add a "scream" target — a yawn whose mouth comes from `disgust`, the paper's Fig. 7 —
//! to the bundled procedural head:
//!
//! ```
//! use morphmix::build::{self, BuildOptions, RecipeSource};
//! use morphmix::gltf::{self, Asset, LoadOptions, SaveOptions};
//! use morphmix::recipe::{parse_recipe, Format};
//! use morphmix::select::Textures;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut asset = Asset::load("samples/head_10k.glb".as_ref(), &LoadOptions::default())?;
//! let recipe = parse_recipe(
//!     "version: 1
//! regions:
//!   mouth: { sphere: { center: [0.0, -0.045, 0.09], radius: 0.03 } }
//! targets:
//!   - { name: scream, base: yawn, regions: [ { region: mouth, target: disgust } ] }
//! ",
//!     Format::Yaml,
//!     "inline.yaml",
//! )?;
//! let source = RecipeSource { recipe: &recipe, name: "inline.yaml" };
//! let report = build::build(&mut asset, source, &Textures::new(), &BuildOptions::default())?;
//! let mouth = &report.targets[0].regions[0];
//! assert!(mouth.selected > 0 && mouth.affected > 0);
//!
//! let out = std::env::temp_dir().join("morphmix-doc-example.glb");
//! gltf::save(&asset, &out, &SaveOptions::default())?;
//! let written = Asset::load(&out, &LoadOptions::default())?;
//! assert_eq!(written.json()["meshes"][0]["extras"]["targetNames"][14], "scream");
//! # Ok(())
//! # }
//! ```

pub mod bake;
pub mod batch;
pub mod build;
pub mod compose;
pub mod error;
pub mod face;
pub mod falloff;
pub mod gltf;
mod identity;
pub mod inspect;
pub mod io;
pub mod mesh;
pub mod names;
pub mod preview;
pub mod procedural;
pub mod recipe;
pub mod render;
pub mod select;
pub mod serve;
pub mod timings;
pub mod vrm;
pub mod write;

pub use error::{Error, ErrorKind, Result, Severity, Warning};
