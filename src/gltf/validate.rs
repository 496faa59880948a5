//! Checks of the document's structure, and of the bounds its accessors declare: what
//! the Khronos glTF-Validator reports as an error and what morphmix's own output would
//! inherit if the document were written through as it is. The structure is checked at
//! load; bounds against values ([`declared_bounds`]) read every POSITION and target
//! delta, so saving compares them while it writes.
//!
//! Saving rewrites nothing it does not edit, so a bufferView that runs past its buffer,
//! an accessor that runs past its bufferView or an index to nothing would reach the
//! output even where no decoded mesh uses them (an image's bufferView, an animation's
//! accessor). [`check_document`] finds them all, each with its JSON pointer; the loader
//! refuses the first (naming how many more there are) unless the caller allows invalid
//! input. The checks use the accessor decoder's own bounds checks, so a problem has the
//! same message whether it is found here or while decoding.
//!
//! [`check_extensions`] refuses `extensionsRequired` entries that morphmix does not know:
//! a required extension may change how geometry is encoded, and reading it as plain
//! glTF would build from the wrong numbers.

use rayon::prelude::*;
use serde_json::Value;

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gltf::value_rules::UNIT_QUATERNION_TOLERANCE;
use crate::gltf::{accessor, document_rules, link_rules, property_rules, uri, usage_rules, Asset, LoadOptions};

/// The root arrays of glTF 2.0, each of which must not be empty when present.
pub(super) const ROOT_ARRAYS: &[&str] = &[
    "extensionsUsed",
    "extensionsRequired",
    "accessors",
    "animations",
    "buffers",
    "bufferViews",
    "cameras",
    "images",
    "materials",
    "meshes",
    "nodes",
    "samplers",
    "scenes",
    "skins",
    "textures",
];

/// One structural problem: where (a JSON pointer) and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// The JSON pointer of the offending value or object.
    pub place: String,
    /// What is wrong.
    pub message: String,
}

/// Extensions that morphmix may pass through untouched even when required: they change
/// materials, textures, lights, instancing or metadata, never how a mesh's accessors are
/// read (KHR_mesh_quantization only widens the component types, which the decoder reads;
/// EXT_meshopt_compression's views are decoded at load).
const KNOWN_EXTENSIONS: &[&str] = &[
    "KHR_mesh_quantization",
    "KHR_lights_punctual",
    "KHR_animation_pointer",
    "KHR_xmp_json_ld",
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "EXT_mesh_gpu_instancing",
    "EXT_lights_image_based",
    "VRM",
];

/// Families of pass-through extensions, by prefix: materials, textures and VRM 1.0.
const KNOWN_PREFIXES: &[&str] = &["KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_", "VRMC_"];

/// True when morphmix knows `name` to leave geometry as plain glTF reads it.
pub fn is_known_extension(name: &str) -> bool {
    KNOWN_EXTENSIONS.contains(&name) || KNOWN_PREFIXES.iter().any(|p| name.starts_with(p))
}

/// Refuses required extensions morphmix does not know (listing them all), or with
/// `allow_unknown_extensions` returns a warning naming them.
pub fn check_extensions(json: &Value, options: &LoadOptions) -> Result<Vec<Warning>> {
    let unknown: Vec<&str> = json
        .get("extensionsRequired")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
        .filter(|e| !is_known_extension(e))
        .collect();
    if unknown.is_empty() {
        return Ok(Vec::new());
    }
    let list = unknown.join(", ");
    if options.allow_unknown_extensions {
        return Ok(vec![Warning::new(
            "/extensionsRequired",
            format!("the asset requires extensions morphmix does not know ({list}); read as plain glTF because of --allow-unknown-extensions"),
        )]);
    }
    Err(Error::new(
        ErrorKind::Unsupported,
        format!("the asset requires extensions morphmix does not know: {list}"),
    )
    .at("/extensionsRequired")
    .hint("a required extension may encode geometry differently; remove it with your exporter, or pass --allow-unknown-extensions to read the asset as plain glTF"))
}

/// Every structural problem of a loaded asset's document, in document order (root
/// collections, buffers and the media types of their data URIs, bufferViews, accessors
/// and the shape of their bounds, the bounds POSITION needs, images, references between
/// objects, then the node hierarchy and transforms). An accessor of a type or component
/// type glTF does not list is passed over, as the validator passes it over, and so is
/// what lies in a buffer without data, beyond the lengths its JSON declares. The rules
/// that matter only to what is written are [`written_rules`]. Bounds against values are
/// [`declared_bounds`].
pub fn check_document(asset: &Asset) -> Vec<Problem> {
    let mut problems = Vec::new();
    let json = asset.json();
    let len = |key: &str| asset.array(key).len();
    let mut problem = |place: String, message: String| problems.push(Problem { place, message });

    // Every root array of glTF's schema is an array of at least one item, of objects (of
    // names, for the extension lists).
    for (key, value) in json.as_object().into_iter().flatten() {
        if !ROOT_ARRAYS.contains(&key.as_str()) {
            continue;
        }
        let names = key.starts_with("extensions");
        match value.as_array() {
            None => problem(format!("/{key}"), format!("{key} must be an array, not {}", kind_of(value))),
            Some(list) if list.is_empty() => {
                problem(format!("/{key}"), format!("{key} is an empty array (leave it out instead)"))
            }
            Some(list) => {
                for (i, item) in list.iter().enumerate() {
                    if names && !item.is_string() {
                        problem(
                            format!("/{key}/{i}"),
                            format!("an extension's name is a string, not {}", kind_of(item)),
                        );
                    } else if !names && !item.is_object() {
                        problem(format!("/{key}/{i}"), format!("{key} holds objects, not {}", kind_of(item)));
                    }
                }
            }
        }
    }
    for (i, buffer) in asset.array("buffers").iter().enumerate() {
        if buffer.get("byteLength").and_then(Value::as_u64).is_none_or(|n| n < 1) {
            problem(format!("/buffers/{i}/byteLength"), "byteLength must be an integer of at least 1".into());
        }
        let data = buffer.get("uri").and_then(Value::as_str).and_then(|u| uri::parse(u, "", true).ok());
        if let Some(uri::Uri::Data { mime, .. }) = data {
            if !BUFFER_MEDIA_TYPES.contains(&mime.to_ascii_lowercase().as_str()) {
                let given = if mime.is_empty() { "none (text/plain)".to_owned() } else { format!("{mime:?}") };
                problem(
                    format!("/buffers/{i}/uri"),
                    format!("a buffer's data URI has the media type application/octet-stream or application/gltf-buffer, not {given}"),
                );
            }
        }
    }
    let buffer_lengths: Vec<Option<u64>> =
        asset.array("buffers").iter().map(|b| b.get("byteLength").and_then(Value::as_u64)).collect();
    for (i, view) in asset.array("bufferViews").iter().enumerate() {
        let p = format!("/bufferViews/{i}");
        let Some(b) = view.get("buffer").and_then(Value::as_u64) else {
            problem(format!("{p}/buffer"), "missing or not an integer".into());
            continue;
        };
        let Some(&buffer_len) = buffer_lengths.get(b as usize) else {
            problem(format!("{p}/buffer"), missing("buffers", b, len("buffers")));
            continue;
        };
        let offset = match view.get("byteOffset") {
            None => Some(0),
            Some(v) => v.as_u64(),
        };
        let length = view.get("byteLength").and_then(Value::as_u64);
        match (offset, length) {
            (None, _) => problem(format!("{p}/byteOffset"), "byteOffset is not a non-negative integer".into()),
            (_, None) => problem(format!("{p}/byteLength"), "missing or not a non-negative integer".into()),
            (_, Some(0)) => problem(format!("{p}/byteLength"), "byteLength must be at least 1".into()),
            (Some(offset), Some(length)) => {
                let buffer_len = buffer_len.unwrap_or(0);
                if offset.checked_add(length).is_none_or(|end| end > buffer_len) {
                    // The same words as the accessor decoder's check of a view it reads.
                    problem(
                        p.clone(),
                        format!(
                            "bytes {offset}..{} run past the end of buffer {b} ({buffer_len} bytes)",
                            offset.saturating_add(length)
                        ),
                    );
                }
            }
        }
        if let Some(stride) = view.get("byteStride") {
            if !stride.as_u64().is_some_and(|s| (4..=252).contains(&s) && s % 4 == 0) {
                problem(format!("{p}/byteStride"), format!("byteStride {stride} is not a multiple of 4 from 4 to 252"));
            }
        }
    }
    for (i, acc) in asset.array("accessors").iter().enumerate() {
        let p = format!("/accessors/{i}");
        if acc.get("byteOffset").is_some() && acc.get("bufferView").is_none() {
            problem(
                format!("{p}/byteOffset"),
                "byteOffset without a bufferView (an accessor without one holds zeros, from no offset)".into(),
            );
        }
        if unlisted_format(acc) {
            // Only a warning to the validator: nothing can read such an accessor, and a
            // use of it is an error of that use. It is written through as it is.
            if acc.get("count").and_then(Value::as_u64).is_none_or(|n| n < 1) {
                problem(format!("{p}/count"), "count must be an integer of at least 1".into());
            }
            continue;
        }
        let info = match accessor::info(asset, i, &p) {
            Ok(info) => info,
            Err(e) => {
                problem(e.place().unwrap_or(&p).to_owned(), e.message().to_owned());
                continue;
            }
        };
        if info.count == 0 {
            problem(format!("{p}/count"), "count must be at least 1".into());
            continue;
        }
        if info.buffer_view.is_some() {
            if let Err(e) = accessor::check_bounded(asset, &info, &p) {
                problem(e.place().unwrap_or(&p).to_owned(), e.message().to_owned());
                continue;
            }
        }
        let size = info.component_type.size();
        if info.byte_offset % size != 0 {
            problem(
                format!("{p}/byteOffset"),
                format!("byteOffset {} is not a multiple of the component size {size}", info.byte_offset),
            );
            continue;
        }
        if acc.get("sparse").is_some() {
            // Sparse parts in a buffer without data cannot be read, here or by the
            // validator.
            match accessor::check_sparse(asset, &info) {
                Err(e) if e.kind() != ErrorKind::CannotCopy => {
                    problem(e.place().unwrap_or(&p).to_owned(), e.message().to_owned());
                    continue;
                }
                _ => {}
            }
        }
        if let Err((place, message)) = declared_bounds_shape(acc, &info) {
            problem(format!("{p}/{place}"), message);
        }
    }
    check_position_bounds(asset, &mut problem);
    for (i, image) in asset.array("images").iter().enumerate() {
        let p = format!("/images/{i}");
        match (image.get("uri"), image.get("bufferView")) {
            (Some(_), Some(_)) => problem(p, "an image has either a uri or a bufferView, not both".into()),
            (None, None) => problem(p, "an image needs a uri or a bufferView".into()),
            (None, Some(view)) => {
                match view.as_u64() {
                    Some(v) if (v as usize) < len("bufferViews") => {
                        if asset.array("bufferViews")[v as usize].get("byteStride").is_some() {
                            problem(format!("{p}/bufferView"), format!("bufferView {v} of an image has a byteStride"));
                        }
                    }
                    Some(v) => problem(format!("{p}/bufferView"), missing("bufferViews", v, len("bufferViews"))),
                    None => problem(format!("{p}/bufferView"), "not an integer".into()),
                }
                if image.get("mimeType").and_then(Value::as_str).is_none() {
                    problem(format!("{p}/mimeType"), "an image in a bufferView needs a mimeType".into());
                }
            }
            (Some(_), None) => {}
        }
    }
    check_references(json, &mut problems);
    check_nodes(json, &mut problems);
    problems
}

/// The problems of the document's JSON that only an output would inherit, which saving
/// checks ([`Asset::check_values`]) after decoding has made its own, more precise
/// checks of the same things: the rules of `document_rules` (attributes, animations,
/// cameras, materials, names, extensions, empty arrays) and of `usage_rules` (accessor
/// formats and layouts by use).
pub fn written_rules(json: &Value) -> Vec<Problem> {
    let facts = accessor_facts(json);
    let mut problems = Vec::new();
    let mut problem = |place, message| problems.push(Problem { place, message });
    document_rules::check(json, &facts, &mut problem);
    usage_rules::check(json, &facts, &mut problem);
    link_rules::check(json, &mut problem);
    property_rules::check(json, &mut problem);
    problems
}

/// What the JSON rules read of one accessor, gathered in one pass over its entries:
/// looking each key up hashes it, and a large asset's rules would do that tens of
/// thousands of times.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct AccessorFacts<'a> {
    /// `count`.
    pub count: Option<u64>,
    /// `type` (`VEC3`, …).
    pub kind: Option<&'a str>,
    /// `componentType`.
    pub component_type: Option<u64>,
    /// `normalized` (false when absent).
    pub normalized: bool,
    /// `bufferView`.
    pub view: Option<u64>,
    /// `byteOffset` (0 when absent).
    pub byte_offset: u64,
    /// Whether it declares both `min` and `max`.
    pub bounded: bool,
    /// Whether it has a `sparse` object.
    pub sparse: bool,
}

impl AccessorFacts<'_> {
    /// The type, component type and `normalized`, when the first two are given.
    pub fn format(&self) -> Option<(&str, u64, bool)> {
        Some((self.kind?, self.component_type?, self.normalized))
    }
}

/// [`AccessorFacts`] of every accessor, in order.
pub(super) fn accessor_facts(json: &Value) -> Vec<AccessorFacts<'_>> {
    let accessors = items(json, "accessors");
    accessors
        .iter()
        .map(|acc| {
            let mut facts = AccessorFacts::default();
            let (mut min, mut max) = (false, false);
            for (key, value) in acc.as_object().into_iter().flatten() {
                match key.as_str() {
                    "count" => facts.count = value.as_u64(),
                    "type" => facts.kind = value.as_str(),
                    "componentType" => facts.component_type = value.as_u64(),
                    "normalized" => facts.normalized = value.as_bool().unwrap_or(false),
                    "bufferView" => facts.view = value.as_u64(),
                    "byteOffset" => facts.byte_offset = value.as_u64().unwrap_or(0),
                    "min" => min = true,
                    "max" => max = true,
                    "sparse" => facts.sparse = true,
                    _ => {}
                }
            }
            facts.bounded = min && max;
            facts
        })
        .collect()
}

/// The error refusing a document for `problems` (none when there are none): the first
/// is its place; a few more follow on their own lines, so one run shows what a re-export
/// has to fix.
pub fn refusal(problems: &[Problem]) -> Option<Error> {
    const LISTED: usize = 5;
    let first = problems.first()?;
    let mut message = first.message.clone();
    for p in problems.iter().skip(1).take(LISTED - 1) {
        message += &format!("\n  also: {}: {}", p.place, p.message);
    }
    if problems.len() > LISTED {
        message += &format!("\n  … and {} more", problems.len() - LISTED);
    }
    Some(Error::invalid(&first.place, message)
        .hint("the Khronos glTF-Validator reports this as an error, and the output would inherit it; re-export the asset, or pass --allow-invalid to write it through as it is"))
}

/// Every declared `min` or `max` of the document's accessors that is not the bound of
/// the accessor's values, in accessor order, leaving out the accessors in `checked`
/// (sorted; their bounds are compared elsewhere). Accessors with a structural problem
/// ([`check_document`]) are passed over. Accessors are read in parallel.
pub fn declared_bounds(asset: &Asset, checked: &[usize]) -> Vec<Problem> {
    let unchecked: Vec<usize> =
        (0..asset.array("accessors").len()).filter(|i| checked.binary_search(i).is_err()).collect();
    let per_accessor: Vec<Vec<Problem>> = unchecked
        .par_iter()
        .map(|&i| {
            let Some(declared) = DeclaredBounds::of(asset, i) else { return Vec::new() };
            // Read failures are the structural problems `check_document` reports.
            let Ok(values) = accessor::stored_bounds(asset, i, &format!("/accessors/{i}")) else { return Vec::new() };
            declared.contradicted_by(&values)
        })
        .collect();
    per_accessor.into_iter().flatten().collect()
}

/// The `min` and `max` an accessor declares, as the Khronos validator compares them
/// with the values: floats rounded to single precision, integers against the stored
/// integers, each equal to the smallest (largest) value of its component.
#[derive(Debug, Clone, PartialEq)]
pub struct DeclaredBounds {
    index: usize,
    float: bool,
    min: Option<Vec<f64>>,
    max: Option<Vec<f64>>,
}

impl DeclaredBounds {
    /// The bounds accessor `index` declares, to compare with its values: `None` when it
    /// declares neither, has a structural problem of its own, holds only zeros (no
    /// bufferView, no sparse values: [`holds_only_zeros`]) or reads a compressed view.
    pub fn of(asset: &Asset, index: usize) -> Option<DeclaredBounds> {
        let acc = asset.array("accessors").get(index)?;
        if holds_only_zeros(acc) {
            return None;
        }
        let info = accessor::info(asset, index, "/accessors").ok()?;
        if declared_bounds_shape(acc, &info) != Ok(true) {
            return None;
        }
        // gltfpack declares the bounds of the values it quantized, which its filters
        // then round.
        if reads_compressed_view(asset, acc) {
            return None;
        }
        let float = info.component_type == accessor::ComponentType::F32;
        let read = |key: &str| {
            let items = acc.get(key)?.as_array()?;
            Some(
                items
                    .iter()
                    .map(|v| v.as_f64().map_or(f64::NAN, |x| if float { f64::from(x as f32) } else { x }))
                    .collect(),
            )
        };
        Some(DeclaredBounds { index, float, min: read("min"), max: read("max") })
    }

    /// Each declared bound that is not the smallest (largest) of `values`.
    pub fn contradicted_by(&self, values: &accessor::StoredBounds) -> Vec<Problem> {
        // Floats as single precision, the way they are stored and shown.
        let shown = |x: f64| if self.float { format!("{}", x as f32) } else { format!("{x}") };
        let mut problems = Vec::new();
        for (key, declared, actual, what) in
            [("min", &self.min, &values.min, "smallest"), ("max", &self.max, &values.max, "largest")]
        {
            for (c, (&declared, &actual)) in declared.iter().flatten().zip(actual).enumerate() {
                if declared != actual {
                    problems.push(Problem {
                        place: format!("/accessors/{}/{key}/{c}", self.index),
                        message: format!(
                            "{key} of component {c} is {}, but its {what} value is {}",
                            shown(declared),
                            shown(actual)
                        ),
                    });
                }
            }
        }
        problems
    }
}

/// Whether accessor `acc` reads a bufferView decoded from `EXT_meshopt_compression`
/// (for its elements or its sparse parts). The validator cannot decode such a view, so
/// it checks nothing about the values one holds; neither does morphmix, beyond what
/// decoding a mesh needs.
pub fn reads_compressed_view(asset: &Asset, acc: &Value) -> bool {
    let sparse_views = ["indices", "values"].map(|part| acc.pointer(&format!("/sparse/{part}/bufferView")));
    let views = std::iter::once(acc.get("bufferView")).chain(sparse_views);
    views.flatten().filter_map(Value::as_u64).any(|v| asset.decoded_view(v as usize).is_some())
}

/// Whether accessor `acc` declares `min` or `max`; an error (its key and what is wrong)
/// when one is not an array of one number per component (an integer, for integer
/// components).
fn declared_bounds_shape(acc: &Value, info: &accessor::AccessorInfo) -> std::result::Result<bool, (String, String)> {
    let n = info.element_type.components();
    let integer = info.component_type != accessor::ComponentType::F32;
    let mut declared = false;
    for key in ["min", "max"] {
        let Some(value) = acc.get(key) else { continue };
        declared = true;
        let Some(items) = value.as_array() else {
            return Err((key.into(), format!("{key} is not an array")));
        };
        if items.len() != n {
            return Err((
                key.into(),
                format!("{key} has {} entries, but the accessor has {n} components", items.len()),
            ));
        }
        for (c, item) in items.iter().enumerate() {
            match item.as_f64() {
                None => return Err((format!("{key}/{c}"), format!("{item} is not a number"))),
                Some(x) if integer && x.fract() != 0.0 => {
                    return Err((
                        format!("{key}/{c}"),
                        format!("{x} is not an integer, as the accessor's components are"),
                    ))
                }
                Some(_) => {}
            }
        }
    }
    Ok(declared)
}

/// Every POSITION accessor of a mesh primitive, and of its morph targets, must declare
/// `min` and `max`, as glTF 2.0 requires: engines size bounding volumes from them.
fn check_position_bounds(asset: &Asset, problem: &mut impl FnMut(String, String)) {
    let accessors = asset.array("accessors");
    for (m, mesh) in asset.array("meshes").iter().enumerate() {
        let primitives = items(mesh, "primitives");
        for (p, prim) in primitives.iter().enumerate() {
            let targets = items(prim, "targets");
            let places = std::iter::once(("attributes".to_owned(), prim.get("attributes")))
                .chain(targets.iter().enumerate().map(|(t, target)| (format!("targets/{t}"), Some(target))));
            for (place, attributes) in places {
                let Some(a) = attributes.and_then(|a| a.get("POSITION")).and_then(Value::as_u64) else { continue };
                let Some(acc) = accessors.get(a as usize) else { continue };
                let lacks: Vec<&str> = ["min", "max"].into_iter().filter(|k| acc.get(*k).is_none()).collect();
                if !lacks.is_empty() {
                    problem(
                        format!("/meshes/{m}/primitives/{p}/{place}/POSITION"),
                        format!("POSITION accessor {a} has no {} (glTF requires min and max)", lacks.join(" and no ")),
                    );
                }
            }
        }
    }
}

/// The media types a buffer's data URI may declare (compared in lower case, as the
/// validator compares them).
const BUFFER_MEDIA_TYPES: &[&str] = &["application/octet-stream", "application/gltf-buffer"];

/// What kind of JSON value `value` is, for a message (the value itself may be large).
pub(super) fn kind_of(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Whether accessor `acc` has a `type` or `componentType` that glTF does not list,
/// which the validator takes for a warning and reads nothing of.
fn unlisted_format(acc: &Value) -> bool {
    let kind = acc.get("type").and_then(Value::as_str).is_some_and(|t| accessor::ElementType::parse(t).is_none());
    let component =
        acc.get("componentType").and_then(Value::as_u64).is_some_and(|c| accessor::ComponentType::from_gl(c).is_none());
    kind || component
}

/// Whether accessor `acc` has neither a bufferView nor sparse values: zeros, whose
/// values the validator does not check (its `min` and `max` neither), and neither does
/// morphmix.
pub(crate) fn holds_only_zeros(acc: &Value) -> bool {
    acc.get("bufferView").is_none() && acc.get("sparse").is_none()
}

/// The array `value[key]`, empty when it is absent or not an array.
pub(super) fn items<'a>(value: &'a Value, key: &str) -> &'a [Value] {
    value.get(key).and_then(Value::as_array).map_or(&[], Vec::as_slice)
}

/// How many morph targets `mesh` has: those of its first primitive, as glTF counts them.
pub(super) fn target_count(mesh: &Value) -> usize {
    mesh.pointer("/primitives/0/targets").and_then(Value::as_array).map_or(0, Vec::len)
}

fn missing(key: &str, index: u64, len: usize) -> String {
    format!("{key}[{index}] does not exist (the asset has {len} {key})")
}

/// Indices from one object to another (`textures/0/source` → `images`, …) that point
/// at nothing.
fn check_references(json: &Value, problems: &mut Vec<Problem>) {
    let len = |key: &str| json.get(key).and_then(Value::as_array).map_or(0, Vec::len);
    let mut check = |value: Option<&Value>, place: String, key: &str| {
        let Some(value) = value else { return };
        match value.as_u64() {
            Some(i) if (i as usize) < len(key) => {}
            Some(i) => problems.push(Problem { place, message: missing(key, i, len(key)) }),
            None => problems.push(Problem { place, message: format!("{value} is not an index into {key}") }),
        }
    };
    let each = |key: &str| items(json, key);
    for (m, mesh) in each("meshes").iter().enumerate() {
        for (p, prim) in mesh.get("primitives").and_then(Value::as_array).into_iter().flatten().enumerate() {
            let pp = format!("/meshes/{m}/primitives/{p}");
            for (name, index) in prim.get("attributes").and_then(Value::as_object).into_iter().flatten() {
                check(Some(index), format!("{pp}/attributes/{name}"), "accessors");
            }
            check(prim.get("indices"), format!("{pp}/indices"), "accessors");
            check(prim.get("material"), format!("{pp}/material"), "materials");
            for (t, target) in prim.get("targets").and_then(Value::as_array).into_iter().flatten().enumerate() {
                for (name, index) in target.as_object().into_iter().flatten() {
                    check(Some(index), format!("{pp}/targets/{t}/{name}"), "accessors");
                }
            }
        }
    }
    for (i, node) in each("nodes").iter().enumerate() {
        let np = format!("/nodes/{i}");
        check(node.get("mesh"), format!("{np}/mesh"), "meshes");
        check(node.get("skin"), format!("{np}/skin"), "skins");
        check(node.get("camera"), format!("{np}/camera"), "cameras");
        for (c, child) in node.get("children").and_then(Value::as_array).into_iter().flatten().enumerate() {
            check(Some(child), format!("{np}/children/{c}"), "nodes");
        }
    }
    for (i, scene) in each("scenes").iter().enumerate() {
        for (n, node) in scene.get("nodes").and_then(Value::as_array).into_iter().flatten().enumerate() {
            check(Some(node), format!("/scenes/{i}/nodes/{n}"), "nodes");
        }
    }
    check(json.get("scene"), "/scene".into(), "scenes");
    for (i, skin) in each("skins").iter().enumerate() {
        check(skin.get("inverseBindMatrices"), format!("/skins/{i}/inverseBindMatrices"), "accessors");
        check(skin.get("skeleton"), format!("/skins/{i}/skeleton"), "nodes");
        for (j, joint) in skin.get("joints").and_then(Value::as_array).into_iter().flatten().enumerate() {
            check(Some(joint), format!("/skins/{i}/joints/{j}"), "nodes");
        }
    }
    for (i, texture) in each("textures").iter().enumerate() {
        check(texture.get("source"), format!("/textures/{i}/source"), "images");
        check(texture.get("sampler"), format!("/textures/{i}/sampler"), "samplers");
    }
    for (i, material) in each("materials").iter().enumerate() {
        let mp = format!("/materials/{i}");
        for (path, value) in [
            ("pbrMetallicRoughness/baseColorTexture", material.pointer("/pbrMetallicRoughness/baseColorTexture")),
            (
                "pbrMetallicRoughness/metallicRoughnessTexture",
                material.pointer("/pbrMetallicRoughness/metallicRoughnessTexture"),
            ),
            ("normalTexture", material.get("normalTexture")),
            ("occlusionTexture", material.get("occlusionTexture")),
            ("emissiveTexture", material.get("emissiveTexture")),
        ] {
            if let Some(info) = value {
                check(info.get("index"), format!("{mp}/{path}/index"), "textures");
            }
        }
    }
    let mut channel_problems = Vec::new();
    for (a, animation) in each("animations").iter().enumerate() {
        let ap = format!("/animations/{a}");
        let samplers = items(animation, "samplers");
        for (s, sampler) in samplers.iter().enumerate() {
            check(sampler.get("input"), format!("{ap}/samplers/{s}/input"), "accessors");
            check(sampler.get("output"), format!("{ap}/samplers/{s}/output"), "accessors");
        }
        for (c, channel) in animation.get("channels").and_then(Value::as_array).into_iter().flatten().enumerate() {
            let cp = format!("{ap}/channels/{c}");
            match channel.get("sampler").and_then(Value::as_u64) {
                Some(s) if (s as usize) < samplers.len() => {}
                Some(s) => channel_problems.push(Problem {
                    place: format!("{cp}/sampler"),
                    message: format!("sampler {s} does not exist (the animation has {} samplers)", samplers.len()),
                }),
                None => channel_problems
                    .push(Problem { place: format!("{cp}/sampler"), message: "missing or not an index".into() }),
            }
            check(channel.pointer("/target/node"), format!("{cp}/target/node"), "nodes");
        }
    }
    problems.extend(channel_problems);
}

/// The node hierarchy and transforms: each node the child of one parent at most, no node
/// its own ancestor, scene roots that are nobody's child (walking a hierarchy that breaks
/// these can visit a node once per path to it, exponentially often); transforms of the
/// right shape, a matrix or TRS (not both), unit rotations; morph weights, on meshes and
/// on the nodes that show them, one per target; a skin only on a node whose mesh has
/// joints.
/// The nodes that are their own ancestors, ascending, when each node has the one parent
/// `parent` gives it (or none). Each node is followed up once, however deep the
/// hierarchy: a walk stops at the first node an earlier walk went through, so a chain
/// of nodes costs its length, not its length squared.
fn nodes_on_loops(parent: &[Option<usize>]) -> Vec<usize> {
    const NEW: u8 = 0;
    const ON_PATH: u8 = 1;
    const DONE: u8 = 2;
    let mut state = vec![NEW; parent.len()];
    let mut on_loop = vec![false; parent.len()];
    let mut path: Vec<usize> = Vec::new();
    for start in 0..parent.len() {
        path.clear();
        let mut at = Some(start);
        while let Some(n) = at.filter(|&n| state[n] == NEW) {
            state[n] = ON_PATH;
            path.push(n);
            at = parent[n];
        }
        // A walk that meets its own path has come round: the path from there is a loop.
        if let Some(n) = at.filter(|&n| state[n] == ON_PATH) {
            let from = path.iter().position(|&p| p == n).unwrap_or(path.len());
            for &p in &path[from..] {
                on_loop[p] = true;
            }
        }
        for &p in &path {
            state[p] = DONE;
        }
    }
    (0..parent.len()).filter(|&i| on_loop[i]).collect()
}

fn check_nodes(json: &Value, problems: &mut Vec<Problem>) {
    let nodes = items(json, "nodes");
    let meshes = items(json, "meshes");
    let mut problem = |place: String, message: String| problems.push(Problem { place, message });
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (i, node) in nodes.iter().enumerate() {
        let np = format!("/nodes/{i}");
        let children = node.get("children").and_then(Value::as_array);
        if children.is_some_and(Vec::is_empty) {
            problem(format!("{np}/children"), "children is an empty array (leave it out instead)".into());
        }
        for (c, child) in children.into_iter().flatten().enumerate() {
            let Some(child) = child.as_u64().map(|c| c as usize).filter(|&c| c < nodes.len()) else { continue };
            match parent[child] {
                Some(p) => problem(
                    format!("{np}/children/{c}"),
                    format!("node {child} is already a child of node {p}; a node has one parent at most"),
                ),
                None => parent[child] = Some(i),
            }
        }
        check_transform(node, &np, &mut problem);
        let mesh = node.get("mesh").and_then(Value::as_u64).and_then(|m| meshes.get(m as usize));
        for key in ["skin", "weights"] {
            if node.get(key).is_some() && node.get("mesh").is_none() {
                problem(format!("{np}/{key}"), format!("a node without a mesh has no {key}"));
            }
        }
        if let (Some(weights), Some(mesh)) = (node.get("weights").and_then(Value::as_array), mesh) {
            if weights.len() != target_count(mesh) {
                let message =
                    format!("{} weights, but its mesh has {} morph targets", weights.len(), target_count(mesh));
                problem(format!("{np}/weights"), message);
            }
        }
        if let (Some(_), Some(mesh)) = (node.get("skin"), mesh) {
            let primitives = items(mesh, "primitives");
            if !primitives.is_empty() && primitives.iter().all(|p| p.pointer("/attributes/JOINTS_0").is_none()) {
                problem(format!("{np}/skin"), "a skin on a node whose mesh has no JOINTS_0".into());
            }
        }
    }
    // With one parent each, following parents either ends at a root or comes round;
    // a loop is named at each node on it.
    for i in nodes_on_loops(&parent) {
        problem(format!("/nodes/{i}"), format!("node {i} is its own ancestor: its children lead back to it"));
    }
    for (s, scene) in json.get("scenes").and_then(Value::as_array).into_iter().flatten().enumerate() {
        for (k, root) in scene.get("nodes").and_then(Value::as_array).into_iter().flatten().enumerate() {
            if let Some(p) = root.as_u64().and_then(|n| parent.get(n as usize).copied().flatten()) {
                problem(
                    format!("/scenes/{s}/nodes/{k}"),
                    format!("node {root} is a child of node {p}, so it cannot be a root of the scene"),
                );
            }
        }
    }
    for (m, mesh) in meshes.iter().enumerate() {
        let targets = target_count(mesh);
        if let Some(weights) = mesh.get("weights").and_then(Value::as_array) {
            if weights.len() != targets {
                problem(
                    format!("/meshes/{m}/weights"),
                    format!("{} weights for {targets} morph targets", weights.len()),
                );
            }
        }
    }
}

/// A node's `matrix`, `translation`, `rotation` and `scale`: each the right count of
/// numbers, a matrix or the others but not both, and a rotation that is a unit
/// quaternion (within the validator's tolerance).
fn check_transform(node: &Value, np: &str, problem: &mut impl FnMut(String, String)) {
    let mut numbers = |key: &str, len: usize| -> Option<Vec<f64>> {
        let value = node.get(key)?;
        let items: Option<Vec<f64>> =
            value.as_array().filter(|a| a.len() == len).and_then(|a| a.iter().map(Value::as_f64).collect());
        if items.is_none() {
            problem(format!("{np}/{key}"), format!("{key} must be an array of {len} numbers, not {value}"));
        }
        items
    };
    let matrix = numbers("matrix", 16);
    let trs = [numbers("translation", 3), numbers("rotation", 4), numbers("scale", 3)];
    if matrix.is_some() && trs.iter().any(Option::is_some) {
        problem(format!("{np}/matrix"), "a node has a matrix or translation, rotation and scale, not both".into());
    }
    if let Some(q) = &trs[1] {
        let length = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if q.iter().any(|c| !(-1.0..=1.0).contains(c)) {
            problem(format!("{np}/rotation"), format!("rotation {q:?} has a component outside -1..1"));
        } else if (length - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            problem(
                format!("{np}/rotation"),
                format!(
                    "rotation has length {}, more than {} from 1; a rotation is a unit quaternion",
                    length as f32, UNIT_QUATERNION_TOLERANCE
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_through_extensions_are_known_and_others_are_not() {
        for known in
            ["KHR_materials_emissive_strength", "KHR_texture_transform", "VRMC_vrm", "VRM", "KHR_mesh_quantization"]
        {
            assert!(is_known_extension(known), "{known}");
        }
        for unknown in ["EXT_meshopt_compression_v2", "ACME_geometry", "KHR_gaussian_splatting"] {
            assert!(!is_known_extension(unknown), "{unknown}");
        }
    }

    #[test]
    fn loops_are_the_nodes_that_walk_back_to_themselves() {
        // Every node's walk up, as far as there are nodes: the definition itself.
        let walked = |parent: &[Option<usize>]| -> Vec<usize> {
            (0..parent.len())
                .filter(|&i| {
                    let mut at = parent[i];
                    (0..parent.len()).any(|_| match at {
                        Some(p) if p == i => true,
                        Some(p) => {
                            at = parent[p];
                            false
                        }
                        None => false,
                    })
                })
                .collect()
        };
        let mut seed = 7u64;
        let mut next = |below: usize| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as usize % below
        };
        for n in 1..40 {
            for _ in 0..20 {
                let parent: Vec<Option<usize>> =
                    (0..n).map(|_| if next(4) == 0 { None } else { Some(next(n)) }).collect();
                assert_eq!(nodes_on_loops(&parent), walked(&parent), "{parent:?}");
            }
        }
        // A long chain has no loop; closed, every node is on it.
        let mut chain: Vec<Option<usize>> = (0..10_000usize).map(|i| i.checked_sub(1)).collect();
        assert!(nodes_on_loops(&chain).is_empty());
        chain[0] = Some(9_999);
        assert_eq!(nodes_on_loops(&chain).len(), 10_000);
    }

    #[test]
    fn unknown_required_extensions_are_listed_or_warned() {
        let json = serde_json::json!({"extensionsRequired": ["KHR_texture_transform", "ACME_a", "ACME_b"]});
        let err = check_extensions(&json, &LoadOptions::default()).unwrap_err().to_string();
        assert!(
            err.contains("/extensionsRequired: the asset requires extensions morphmix does not know: ACME_a, ACME_b"),
            "{err}"
        );
        let allowed = LoadOptions { allow_unknown_extensions: true, ..LoadOptions::default() };
        let warnings = check_extensions(&json, &allowed).unwrap();
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].message.contains("ACME_a, ACME_b"));
    }
}
