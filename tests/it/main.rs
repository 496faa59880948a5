//! The integration tests, as one test crate: one module per area (the CLI end to end,
//! the decoder, bad inputs and faults, recipes and their schema, masks, previews, the
//! docs and the README, byte identity of outputs, house rules), sharing the harness in
//! `common/`.
//!
//! One crate instead of one per file: the library and its dependencies are linked once,
//! not once per file. Run one area with `cargo test --test it MODULE::` (for example
//! `cargo test --test it faults::`). Tests over the third-party assets are compiled
//! with `--features shared-assets`, as before.

mod common;

mod animation;
mod bad_inputs;
mod bad_recipes;
mod bake;
mod batch;
mod blend;
mod build;
mod catalogue;
mod cli;
mod compressed;
mod decoder;
mod docs;
mod document_rules;
mod face;
mod falloff_density;
mod falloff_oracle;
mod falloff_quality;
mod falloff_tables;
mod faults;
mod interop_hashes;
mod io_security;
mod limits;
mod link_rules;
mod load_checks;
mod lossless;
mod mapped_input;
mod mask_materials;
mod masks;
mod no_clobber;
mod oracle;
mod portable;
mod preview;
mod preview_character;
mod preview_names;
mod preview_show;
mod promises;
mod readme;
mod recipe_schema;
mod reference;
mod roundtrip;
mod serve;
mod serve_browser;
mod tidy;
#[cfg(feature = "validator-corpus")]
mod validator_corpus;
mod validator_selftest;
mod value_rules;
mod vertex_order;
mod vrm;
