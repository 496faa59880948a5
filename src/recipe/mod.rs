//! Recipes: what new morph targets to composite, read from YAML or JSON (docs/recipe.md).
//!
//! A recipe names regions of the mesh ([`Selector`]s), and lists new targets, each a
//! base [`Expression`] with regions morphed toward other expressions, plus the falloff
//! settings and the masks to export. This module turns recipe *text* into a validated
//! [`Recipe`] ([`parse_recipe`]) and describes the format as a JSON Schema
//! ([`recipe_schema`], committed as `schema/recipe.schema.json` for editors). It does
//! no I/O — the caller reads the file — and knows nothing of the asset: names of
//! existing targets, materials and joints are resolved against the mesh elsewhere.
//!
//! Every error is a [`RecipeError`] that reads `recipe.yaml:12:9: what — how to fix`.
//!
//! Files: `model.rs` (the document), `selector.rs`, `expr.rs`, `settings.rs`
//! (falloff, overlap), `templates.rs` (`for_each` entries), `meshes.rs` (`mesh:`), `vrm.rs`
//! (the per-target `vrm:` option), `split.rs` (`splits:`), `located.rs` (values
//! with positions), `parse.rs` (reading), `validate.rs` (semantic checks), `error.rs`.

mod error;
mod expr;
mod located;
mod meshes;
mod model;
mod parse;
mod selector;
mod settings;
mod split;
mod templates;
mod validate;
mod vrm;

pub use error::{RecipeError, RecipeErrorKind};
pub use expr::{Expression, MixTerm, NameOrIndex, TargetRef, NEUTRAL, VRM_PREFIX};
pub use located::{Located, Position};
pub use meshes::MeshChoice;
pub use model::{
    Defaults, Mask, MaskAttribute, MaskPer, NameMatching, Recipe, RegionDef, RegionDefs, RegionSource, RegionUse,
    TargetEntry, TextureBits, DEFAULT_GUTTER, DEFAULT_TEXTURE_SIZE, SUPPORTED_VERSION,
};
pub(crate) use parse::yaml_options;
pub use parse::{parse_recipe, Format, MAX_RECIPE_BYTES};
pub use selector::{
    Aabb, AttributeSelector, HalfSpace, JointSelector, Mirror, Moving, MovingBound, Plane, RingsOf, Selector, Space,
    TextureSelector, Vec3, VertexSet, Vertices, SELECTOR_NAMES,
};
pub use settings::{
    Blend, Curve, CurveMix, Falloff, FalloffOverride, MaxReach, Overlap, Preset, Refine, Rings, CURVE_NAMES,
    DEFAULT_GAMMA, DEFAULT_MAX_RINGS, PRESET_NAMES,
};
pub use split::{Split, SplitTargets, ALL_SYMMETRIC};
pub use templates::{MAX_EXPANDED_REGION_USES, PLACEHOLDER};
pub use validate::MAX_TEXTURE_SIZE;
pub use vrm::{VrmOptions, VrmOverride, VrmTarget};

/// The JSON Schema (draft 2020-12) of recipes, as committed in
/// `schema/recipe.schema.json`.
///
/// It describes what [`parse_recipe`] reads — fields, defaults, closed sets of names,
/// simple ranges — with the doc comments of the recipe types as descriptions; the
/// checks that need more than one value (references, cycles, `min` ≤ `max`) are
/// [`Recipe::validate`]'s alone.
pub fn recipe_schema() -> serde_json::Value {
    let generator = schemars::generate::SchemaSettings::draft2020_12().for_deserialize().into_generator();
    generator.into_root_schema_for::<Recipe>().to_value()
}
