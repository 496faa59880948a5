//! Accessor decoding on a small asset whose accessor and bufferView JSON fields and
//! buffer bytes come from the fuzz input: `accessor::read_f32`, `read_indices` and
//! `read_vec3` on every accessor, then `MeshModel::build` on a mesh made of them.
//! Nothing may panic, and what decodes has exactly `count × components` values.

#![no_main]

use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use morphmix::gltf::{accessor, glb, Asset, LoadOptions};
use morphmix::mesh::MeshModel;
use serde_json::{json, Map, Value};

/// A JSON number field: mostly plausible values, sometimes absent, huge, negative,
/// fractional or not a number at all.
#[derive(Arbitrary, Debug)]
enum Num {
    Small(u8),
    Medium(u16),
    Large(u32),
    Huge(u64),
    Negative(i16),
    Fraction(f32),
    Text,
    Absent,
}

impl Num {
    fn value(&self) -> Option<Value> {
        match *self {
            Num::Small(n) => Some(json!(n)),
            Num::Medium(n) => Some(json!(n)),
            Num::Large(n) => Some(json!(n)),
            Num::Huge(n) => Some(json!(n)),
            Num::Negative(n) => Some(json!(-i32::from(n).abs() - 1)),
            Num::Fraction(f) if f.is_finite() => Some(json!(f)),
            Num::Fraction(_) => Some(json!(0.5)),
            Num::Text => Some(json!("1")),
            Num::Absent => None,
        }
    }
}

#[derive(Arbitrary, Debug)]
enum ComponentType {
    I8,
    U8,
    I16,
    U16,
    U32,
    F32,
    Other(Num),
}

impl ComponentType {
    fn value(&self) -> Option<Value> {
        let code = match self {
            ComponentType::I8 => 5120,
            ComponentType::U8 => 5121,
            ComponentType::I16 => 5122,
            ComponentType::U16 => 5123,
            ComponentType::U32 => 5125,
            ComponentType::F32 => 5126,
            ComponentType::Other(n) => return n.value(),
        };
        Some(json!(code))
    }
}

#[derive(Arbitrary, Debug)]
enum Type {
    Scalar,
    Vec2,
    Vec3,
    Vec4,
    Mat2,
    Mat3,
    Mat4,
    Other(u8),
    Absent,
}

impl Type {
    fn value(&self) -> Option<Value> {
        Some(json!(match self {
            Type::Scalar => "SCALAR",
            Type::Vec2 => "VEC2",
            Type::Vec3 => "VEC3",
            Type::Vec4 => "VEC4",
            Type::Mat2 => "MAT2",
            Type::Mat3 => "MAT3",
            Type::Mat4 => "MAT4",
            Type::Other(n) => return Some(json!(n)),
            Type::Absent => return None,
        }))
    }
}

#[derive(Arbitrary, Debug)]
struct View {
    buffer: Num,
    byte_offset: Num,
    byte_length: Num,
    byte_stride: Num,
}

#[derive(Arbitrary, Debug)]
struct Sparse {
    count: Num,
    indices_view: Num,
    indices_offset: Num,
    indices_type: ComponentType,
    values_view: Num,
    values_offset: Num,
}

#[derive(Arbitrary, Debug)]
struct Accessor {
    buffer_view: Num,
    byte_offset: Num,
    component_type: ComponentType,
    kind: Type,
    count: Num,
    normalized: Option<bool>,
    sparse: Option<Sparse>,
}

#[derive(Arbitrary, Debug)]
struct Primitive {
    position: u8,
    indices: Option<u8>,
    normal: Option<u8>,
    targets: Vec<u8>,
    mode: Option<u8>,
}

#[derive(Arbitrary, Debug)]
struct Input {
    views: Vec<View>,
    accessors: Vec<Accessor>,
    primitives: Vec<Primitive>,
    /// The declared byteLength (None: the true length).
    byte_length: Option<Num>,
    /// GLB with a BIN chunk, or .gltf with a data URI.
    glb: bool,
    bin: Vec<u8>,
}

fn object(fields: &[(&str, Option<Value>)]) -> Value {
    let mut map = Map::new();
    for (key, value) in fields {
        if let Some(v) = value {
            map.insert((*key).to_owned(), v.clone());
        }
    }
    Value::Object(map)
}

fn document(input: &Input) -> Value {
    let views: Vec<Value> = input
        .views
        .iter()
        .take(8)
        .map(|v| {
            object(&[
                ("buffer", v.buffer.value()),
                ("byteOffset", v.byte_offset.value()),
                ("byteLength", v.byte_length.value()),
                ("byteStride", v.byte_stride.value()),
            ])
        })
        .collect();
    let accessors: Vec<Value> = input
        .accessors
        .iter()
        .take(8)
        .map(|a| {
            let sparse = a.sparse.as_ref().map(|s| {
                object(&[
                    ("count", s.count.value()),
                    (
                        "indices",
                        Some(object(&[
                            ("bufferView", s.indices_view.value()),
                            ("byteOffset", s.indices_offset.value()),
                            ("componentType", s.indices_type.value()),
                        ])),
                    ),
                    (
                        "values",
                        Some(object(&[("bufferView", s.values_view.value()), ("byteOffset", s.values_offset.value())])),
                    ),
                ])
            });
            object(&[
                ("bufferView", a.buffer_view.value()),
                ("byteOffset", a.byte_offset.value()),
                ("componentType", a.component_type.value()),
                ("type", a.kind.value()),
                ("count", a.count.value()),
                ("normalized", a.normalized.map(Value::Bool)),
                ("sparse", sparse),
            ])
        })
        .collect();
    let primitives: Vec<Value> = input
        .primitives
        .iter()
        .take(3)
        .map(|p| {
            let mut attributes = Map::new();
            attributes.insert("POSITION".into(), json!(p.position % 9));
            if let Some(n) = p.normal {
                attributes.insert("NORMAL".into(), json!(n % 9));
            }
            let targets: Vec<Value> = p.targets.iter().take(4).map(|&t| json!({"POSITION": t % 9})).collect();
            object(&[
                ("attributes", Some(Value::Object(attributes))),
                ("indices", p.indices.map(|i| json!(i % 9))),
                ("mode", p.mode.map(|m| json!(m % 8))),
                ("targets", (!targets.is_empty()).then(|| Value::Array(targets))),
            ])
        })
        .collect();
    let byte_length = match &input.byte_length {
        None => Some(json!(input.bin.len())),
        Some(n) => n.value(),
    };
    let mut buffer = object(&[("byteLength", byte_length)]);
    if !input.glb {
        buffer["uri"] = json!(morphmix::gltf::uri::encode_data("application/octet-stream", &input.bin));
    }
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [buffer],
    });
    if !primitives.is_empty() {
        doc["meshes"] = json!([{"primitives": primitives}]);
    }
    doc
}

fuzz_target!(|input: Input| {
    let doc = document(&input);
    let text = doc.to_string();
    let bytes = if input.glb {
        match glb::write(text.as_bytes(), Some(&input.bin)) {
            Ok(b) => b,
            Err(_) => return,
        }
    } else {
        text.into_bytes()
    };
    // The load's document checks would refuse most lying accessors before the decoder
    // sees them; let them through, so the decoder's own checks are what is fuzzed.
    let options = LoadOptions { allow_invalid: true, ..LoadOptions::default() };
    let Ok(asset) = Asset::from_bytes(&bytes, None, std::path::Path::new("."), &options) else {
        return;
    };
    for i in 0..asset.array("accessors").len() {
        let components =
            accessor::info(&asset, i, "/fuzz").ok().map(|info| (info.count, info.element_type.components()));
        if let Ok((info, values)) = accessor::read_f32(&asset, i, "/fuzz") {
            assert_eq!(values.len(), info.count * info.element_type.components());
        }
        if let Ok(indices) = accessor::read_indices(&asset, i, "/fuzz") {
            assert_eq!(Some(indices.len()), components.map(|(count, _)| count));
        }
        if let Ok(points) = accessor::read_vec3(&asset, i, "/fuzz") {
            assert_eq!(Some(points.len()), components.map(|(count, _)| count));
        }
    }
    if !asset.array("meshes").is_empty() {
        let mut warnings = Vec::new();
        let _ = MeshModel::build(&asset, 0, &mut warnings);
        let _ = morphmix::mesh::check_meshes(&asset);
    }
});
