//! The Khronos glTF-Validator's checks of accessor values that depend on what uses
//! them, each reported as an error by the validator and inherited by an output that
//! writes the accessor through unchanged:
//!
//! | values | rule | validator code |
//! |---|---|---|
//! | every float accessor | finite | `ACCESSOR_INVALID_FLOAT` |
//! | a primitive's `NORMAL` | unit length, within [`UNIT_VECTOR_TOLERANCE`] | `ACCESSOR_VECTOR3_NON_UNIT` |
//! | a primitive's `TANGENT` | `xyz` of unit length, `w` 1 or −1 | `…_NON_UNIT`, `ACCESSOR_INVALID_SIGN` |
//! | a primitive's float `COLOR_0` | within 0..1 | `ACCESSOR_NON_CLAMPED` |
//! | a primitive's `indices` | never the primitive-restart value | `ACCESSOR_INDEX_PRIMITIVE_RESTART` |
//! | `JOINTS_n` / `WEIGHTS_n` of a skinned mesh | joints in the skin, each once; weights not negative, summing to 1 | `ACCESSOR_JOINTS_INDEX_OOB`, `…_DUPLICATE`, `ACCESSOR_WEIGHTS_NEGATIVE`, `…_NON_NORMALIZED` |
//! | an animation sampler's input | times not negative, strictly increasing | `ACCESSOR_ANIMATION_INPUT_NEGATIVE`, `…_NON_INCREASING` |
//! | the output of a `rotation` channel | unit quaternions, within [`UNIT_QUATERNION_TOLERANCE`] | `ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION` |
//! | a skin's `inverseBindMatrices` | last row 0, 0, 0, 1 | `ACCESSOR_INVALID_IBM` |
//!
//! Values are read as the validator reads them, in double precision, normalized
//! integers divided there. The finite check leaves out what decoding a mesh scans
//! already (its POSITION and NORMAL, every morph target attribute), which is most of an
//! asset's data: [`problems`] reads only the rest. Accessors over views decoded from
//! `EXT_meshopt_compression` are let be, as the validator cannot read them either, and
//! so are accessors that hold only zeros (no bufferView and no sparse values), whose
//! values the validator does not check.
//! Accessors with a structural problem are left to [`super::validate::check_document`].

use std::collections::BTreeSet;

use rayon::prelude::*;
use serde_json::Value;

use crate::gltf::accessor::{self, ComponentType, ElementType};
use crate::gltf::validate::{self, items, Problem};
use crate::gltf::Asset;

/// How far from 1 the length of a normal or a tangent may be: the validator's bound.
pub const UNIT_VECTOR_TOLERANCE: f64 = 0.00674;

/// How far from 1 the length of a rotation keyframe may be: the validator's bound.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 0.00769;

/// Every value of the document's accessors that breaks a rule of its use (the table
/// above): skinned primitives' joints and weights first, then the other uses in
/// document order (meshes, animations, skins), then the finite check in accessor order.
/// Accessors are read in parallel.
pub fn problems(asset: &Asset) -> Vec<Problem> {
    let (checks, influences) = uses(asset);
    let (checked, influenced) = rayon::join(
        || checks.par_iter().map(|c| c.run(asset)).collect::<Vec<_>>(),
        || influences.par_iter().map(|i| i.run(asset)).collect::<Vec<_>>(),
    );
    let mut problems: Vec<Problem> = influenced.into_iter().flatten().collect();
    problems.extend(checked.into_iter().flatten());
    problems
}

/// What one use requires of every element of an accessor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Rule {
    UnitNormal,
    UnitTangent,
    Clamped,
    NoRestartIndex,
    Times,
    UnitRotations { cubic: bool },
    InverseBindMatrix,
    Finite,
}

/// One rule on one accessor, named by the place that uses it.
#[derive(Debug)]
struct Check {
    accessor: usize,
    place: String,
    rule: Rule,
}

/// The joints and weights of one skinned primitive, with the joints its skins have.
#[derive(Debug)]
struct Influences {
    /// The primitive's `attributes` pointer.
    place: String,
    /// (JOINTS_n, WEIGHTS_n) accessors, by n.
    sets: Vec<(usize, usize)>,
    vertices: usize,
    /// The largest joint index every skin the mesh is drawn with has.
    last_joint: usize,
    /// The skin with the fewest joints.
    skin: usize,
}

/// The checks the document's uses call for, each accessor once per rule (the first
/// place that uses it names it), and the skinned primitives.
fn uses(asset: &Asset) -> (Vec<Check>, Vec<Influences>) {
    let json = asset.json();
    let mut checks = Vec::new();
    let mut influences = Vec::new();
    let mut seen = BTreeSet::new();
    let accessors = asset.array("accessors");
    let mut scanned_by_meshes = vec![false; accessors.len()];
    let mut scanned = |a: Option<u64>| {
        if let Some(flag) = a.and_then(|a| scanned_by_meshes.get_mut(a as usize)) {
            *flag = true;
        }
    };
    let mut check = |accessor: Option<u64>, place: String, rule: Rule, checks: &mut Vec<Check>| {
        if let Some(accessor) = accessor.map(|a| a as usize) {
            if seen.insert((accessor, rule)) {
                checks.push(Check { accessor, place, rule });
            }
        }
    };
    for (m, mesh) in asset.array("meshes").iter().enumerate() {
        let last_joint = skin_limit(json, m);
        for (p, prim) in items(mesh, "primitives").iter().enumerate() {
            let pp = format!("/meshes/{m}/primitives/{p}");
            let attributes = prim.get("attributes");
            let attribute = |name: &str| attributes.and_then(|a| a.get(name)).and_then(Value::as_u64);
            ["POSITION", "NORMAL"].into_iter().for_each(|name| scanned(attribute(name)));
            for target in items(prim, "targets") {
                let attribute = |name: &str| target.get(name).and_then(Value::as_u64);
                ["POSITION", "NORMAL", "TANGENT"].into_iter().for_each(|name| scanned(attribute(name)));
            }
            check(attribute("NORMAL"), format!("{pp}/attributes/NORMAL"), Rule::UnitNormal, &mut checks);
            check(attribute("TANGENT"), format!("{pp}/attributes/TANGENT"), Rule::UnitTangent, &mut checks);
            let float = |a: Option<u64>| a.filter(|&a| is_float(accessors.get(a as usize)));
            check(float(attribute("COLOR_0")), format!("{pp}/attributes/COLOR_0"), Rule::Clamped, &mut checks);
            let indices = prim.get("indices").and_then(Value::as_u64);
            check(
                restart_in_range(asset, indices, attribute("POSITION")),
                format!("{pp}/indices"),
                Rule::NoRestartIndex,
                &mut checks,
            );
            if let Some((last_joint, skin)) = last_joint {
                influences.extend(skinned(asset, &pp, attributes, last_joint, skin));
            }
        }
    }
    for (a, animation) in asset.array("animations").iter().enumerate() {
        let samplers = items(animation, "samplers");
        for (s, sampler) in samplers.iter().enumerate() {
            let input = sampler.get("input").and_then(Value::as_u64);
            check(input, format!("/animations/{a}/samplers/{s}/input"), Rule::Times, &mut checks);
        }
        for (c, channel) in items(animation, "channels").iter().enumerate() {
            if channel.pointer("/target/path").and_then(Value::as_str) != Some("rotation") {
                continue;
            }
            let Some(sampler) = channel.get("sampler").and_then(Value::as_u64).and_then(|s| samplers.get(s as usize))
            else {
                continue;
            };
            let cubic = sampler.get("interpolation").and_then(Value::as_str) == Some("CUBICSPLINE");
            let output = sampler.get("output").and_then(Value::as_u64);
            let rule = Rule::UnitRotations { cubic };
            check(output, format!("/animations/{a}/channels/{c}/sampler"), rule, &mut checks);
        }
    }
    for (s, skin) in asset.array("skins").iter().enumerate() {
        let matrices = skin.get("inverseBindMatrices").and_then(Value::as_u64);
        check(matrices, format!("/skins/{s}/inverseBindMatrices"), Rule::InverseBindMatrix, &mut checks);
    }
    for (a, acc) in accessors.iter().enumerate() {
        if !scanned_by_meshes[a] && is_float(Some(acc)) {
            checks.push(Check { accessor: a, place: format!("/accessors/{a}"), rule: Rule::Finite });
        }
    }
    (checks, influences)
}

/// `indices` when the primitive-restart value of its component type is a vertex of the
/// primitive: otherwise such an index is out of range, which decoding the mesh refuses,
/// so only small vertex counts over wide enough indices are read here.
fn restart_in_range(asset: &Asset, indices: Option<u64>, position: Option<u64>) -> Option<u64> {
    let info = |a: u64| accessor::info(asset, a as usize, "/accessors").ok();
    let (indices, vertices) = (info(indices?)?, info(position?)?.count as u64);
    let restart = match indices.component_type {
        ComponentType::U8 => u64::from(u8::MAX),
        ComponentType::U16 => u64::from(u16::MAX),
        _ => u64::from(u32::MAX),
    };
    (restart < vertices).then_some(indices.index as u64)
}

fn is_float(acc: Option<&Value>) -> bool {
    acc.and_then(|a| a.get("componentType")).and_then(Value::as_u64) == Some(u64::from(crate::gltf::gl::FLOAT))
}

/// The largest joint index of the skin with the fewest joints among the nodes that
/// draw mesh `m` skinned, and that skin; `None` when no node does.
fn skin_limit(json: &Value, m: usize) -> Option<(usize, usize)> {
    let skins = items(json, "skins");
    let mut fewest: Option<(usize, usize)> = None;
    for node in items(json, "nodes") {
        if node.get("mesh").and_then(Value::as_u64) != Some(m as u64) {
            continue;
        }
        let Some(s) = node.get("skin").and_then(Value::as_u64) else { continue };
        let Some(joints) = skins.get(s as usize).and_then(|skin| skin.get("joints")).and_then(Value::as_array) else {
            continue;
        };
        if fewest.is_none_or(|(n, _)| joints.len() < n) {
            fewest = Some((joints.len(), s as usize));
        }
    }
    fewest.filter(|&(n, _)| n > 0).map(|(n, s)| (n - 1, s))
}

/// The influences of a primitive with `JOINTS_n` and `WEIGHTS_n` pairs of its vertex
/// count; `None` when it has none, or a pair is missing or of another count (problems
/// of their own).
fn skinned(asset: &Asset, pp: &str, attributes: Option<&Value>, last_joint: usize, skin: usize) -> Option<Influences> {
    let attributes = attributes?;
    let count = |name: &str| -> Option<(usize, usize)> {
        let a = attributes.get(name)?.as_u64()? as usize;
        Some((a, accessor::info(asset, a, pp).ok()?.count))
    };
    // The validator checks no influences of a primitive with joints or weights of zeros.
    let zeros = |name: &str| {
        attributes
            .get(name)
            .and_then(Value::as_u64)
            .and_then(|a| asset.array("accessors").get(a as usize))
            .is_some_and(validate::holds_only_zeros)
    };
    let (_, vertices) = count("POSITION")?;
    let mut sets = Vec::new();
    while attributes.get(format!("JOINTS_{}", sets.len())).is_some() {
        let n = sets.len();
        let (joints, j) = count(&format!("JOINTS_{n}"))?;
        let (weights, w) = count(&format!("WEIGHTS_{n}"))?;
        if j != vertices || w != vertices || zeros(&format!("JOINTS_{n}")) || zeros(&format!("WEIGHTS_{n}")) {
            return None;
        }
        sets.push((joints, weights));
    }
    (!sets.is_empty()).then(|| Influences { place: format!("{pp}/attributes"), sets, vertices, last_joint, skin })
}

/// The first element breaking a rule, and how many do.
struct Broken {
    first: String,
    count: usize,
}

impl Broken {
    fn note(found: &mut Option<Broken>, first: impl FnOnce() -> String) {
        match found {
            Some(broken) => broken.count += 1,
            None => *found = Some(Broken { first: first(), count: 1 }),
        }
    }

    fn problem(found: Option<Broken>, place: &str, of: usize, what: &str) -> Option<Problem> {
        let Broken { first, count } = found?;
        let message = match count {
            1 => first,
            _ => format!("{first}; {count} like it in all, among its {of} {what}"),
        };
        Some(Problem { place: place.to_owned(), message })
    }
}

impl Check {
    /// The problem of this check, if any element breaks its rule.
    fn run(&self, asset: &Asset) -> Vec<Problem> {
        let Some(acc) = asset.array("accessors").get(self.accessor) else { return Vec::new() };
        if validate::reads_compressed_view(asset, acc) || validate::holds_only_zeros(acc) {
            return Vec::new();
        }
        // Read failures are the structural problems `check_document` reports.
        if self.rule == Rule::Finite {
            return match accessor::find_non_finite(asset, self.accessor, &self.place) {
                Ok((_, Some((e, values)))) => vec![Problem {
                    place: self.place.clone(),
                    message: format!("element {e} is not finite ({values:?}); every float must be a finite number"),
                }],
                _ => Vec::new(),
            };
        }
        let Ok((info, values)) = accessor::read_f64(asset, self.accessor, &self.place) else { return Vec::new() };
        let a = self.accessor;
        let n = info.element_type.components();
        let mut found = None;
        let (of, what) = match self.rule {
            Rule::UnitNormal | Rule::UnitTangent => {
                let (width, name) = match self.rule {
                    Rule::UnitNormal => (3, "normal"),
                    _ => (4, "tangent"),
                };
                if n != width {
                    return Vec::new();
                }
                let mut signs = None;
                for (v, e) in values.chunks_exact(n).enumerate() {
                    let length = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
                    if (length - 1.0).abs() > UNIT_VECTOR_TOLERANCE {
                        Broken::note(&mut found, || {
                            format!("accessor {a}: the {name} of vertex {v} has length {}, more than {UNIT_VECTOR_TOLERANCE} from 1", length as f32)
                        });
                    }
                    if width == 4 && e[3] != 1.0 && e[3] != -1.0 {
                        Broken::note(&mut signs, || {
                            format!("accessor {a}: the tangent of vertex {v} has w = {}, but w must be 1 or -1", e[3])
                        });
                    }
                }
                let sign = Broken::problem(signs, &self.place, info.count, "tangents");
                return Broken::problem(found, &self.place, info.count, &format!("{name}s"))
                    .into_iter()
                    .chain(sign)
                    .collect();
            }
            Rule::Clamped => {
                for (i, &c) in values.iter().enumerate() {
                    if !(0.0..=1.0).contains(&c) && !c.is_nan() {
                        Broken::note(&mut found, || {
                            format!("accessor {a}: component {} of color {} is {c}, outside 0..1", i % n, i / n)
                        });
                    }
                }
                (values.len(), "components")
            }
            Rule::NoRestartIndex => {
                let restart = match info.component_type {
                    ComponentType::U8 => f64::from(u8::MAX),
                    ComponentType::U16 => f64::from(u16::MAX),
                    ComponentType::U32 => f64::from(u32::MAX),
                    _ => return Vec::new(),
                };
                for (k, &i) in values.iter().enumerate() {
                    if i == restart {
                        Broken::note(&mut found, || {
                            format!("accessor {a}: index {k} is {i}, which is the primitive-restart value of its component type and not allowed in glTF")
                        });
                    }
                }
                (values.len(), "indices")
            }
            Rule::Times => {
                if info.element_type != ElementType::Scalar || info.component_type != ComponentType::F32 {
                    return Vec::new();
                }
                let mut last = 0.0;
                for (k, &t) in values.iter().enumerate() {
                    if t < 0.0 {
                        Broken::note(&mut found, || format!("accessor {a}: time {k} is {t}, before 0"));
                    } else {
                        if k != 0 && t <= last {
                            Broken::note(&mut found, || {
                                format!("accessor {a}: time {k} is {t}, not after the time before it ({last}); times must increase")
                            });
                        }
                        last = t;
                    }
                }
                (values.len(), "times")
            }
            Rule::UnitRotations { cubic } => {
                if n != 4 {
                    return Vec::new();
                }
                // A cubic spline's elements are (in-tangent, value, out-tangent) triples;
                // only the values are rotations.
                for (k, q) in values.chunks_exact(4).enumerate().filter(|(k, _)| !cubic || k % 3 == 1) {
                    let length = q.iter().map(|c| c * c).sum::<f64>().sqrt();
                    if (length - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
                        Broken::note(&mut found, || {
                            format!("accessor {a}: rotation {k} has length {}, more than {UNIT_QUATERNION_TOLERANCE} from 1", length as f32)
                        });
                    }
                }
                (info.count, "rotations")
            }
            Rule::InverseBindMatrix => {
                if info.element_type != ElementType::Mat4 || info.component_type != ComponentType::F32 {
                    return Vec::new();
                }
                for (k, m) in values.chunks_exact(16).enumerate() {
                    if [m[3], m[7], m[11], m[15]] != [0.0, 0.0, 0.0, 1.0] {
                        Broken::note(&mut found, || {
                            let row: Vec<String> = [m[3], m[7], m[11], m[15]].iter().map(|x| x.to_string()).collect();
                            format!("accessor {a}: matrix {k} has the last row ({}), not (0, 0, 0, 1)", row.join(", "))
                        });
                    }
                }
                (info.count, "matrices")
            }
            Rule::Finite => unreachable!("handled above"),
        };
        Broken::problem(found, &self.place, of, what).into_iter().collect()
    }
}

impl Influences {
    /// The problems of these joints and weights, read vertex by vertex as the validator
    /// reads them: component by component across the sets, the weights summed in single
    /// precision and allowed 2e-7 of error for each one added.
    fn run(&self, asset: &Asset) -> Vec<Problem> {
        let read = |a: usize| -> Option<Vec<f64>> {
            let acc = asset.array("accessors").get(a)?;
            if validate::reads_compressed_view(asset, acc) {
                return None;
            }
            let (info, values) = accessor::read_f64(asset, a, &self.place).ok()?;
            (info.element_type == ElementType::Vec4).then_some(values)
        };
        let mut sets = Vec::with_capacity(self.sets.len());
        for &(joints, weights) in &self.sets {
            let (Some(j), Some(w)) = (read(joints), read(weights)) else { return Vec::new() };
            sets.push((j, w));
        }
        let (mut outside, mut twice, mut negative, mut unnormalized) = (None, None, None, None);
        let mut used = Vec::with_capacity(4 * sets.len());
        for v in 0..self.vertices {
            let (mut sum, mut allowed) = (0.0f32, 0.0f64);
            used.clear();
            for c in 0..4 {
                for (n, (joints, weights)) in sets.iter().enumerate() {
                    let (joint, weight) = (joints[4 * v + c], weights[4 * v + c]);
                    if joint > self.last_joint as f64 {
                        Broken::note(&mut outside, || {
                            format!(
                                "JOINTS_{n} of vertex {v} names joint {joint}, but skin {} has joints 0 to {}",
                                self.skin, self.last_joint
                            )
                        });
                        continue;
                    }
                    if weight == 0.0 {
                        continue;
                    }
                    let unique = !used.contains(&joint);
                    if unique {
                        used.push(joint);
                    } else {
                        Broken::note(&mut twice, || {
                            format!("JOINTS_{n} of vertex {v} names joint {joint} a second time with a weight")
                        });
                    }
                    if weight < 0.0 {
                        Broken::note(&mut negative, || {
                            format!("WEIGHTS_{n} of vertex {v} has a negative weight, {weight}")
                        });
                    } else if unique {
                        sum = (f64::from(sum) + weight) as f32;
                        allowed += 2e-7;
                    }
                }
            }
            if (f64::from(sum) - 1.0).abs() > allowed {
                Broken::note(&mut unnormalized, || format!("the weights of vertex {v} sum to {sum}, not 1"));
            }
        }
        let place = |kind: &str| format!("{}/{kind}_0", self.place);
        [
            Broken::problem(outside, &place("JOINTS"), self.vertices, "vertices"),
            Broken::problem(twice, &place("JOINTS"), self.vertices, "vertices"),
            Broken::problem(negative, &place("WEIGHTS"), self.vertices, "vertices"),
            Broken::problem(unnormalized, &place("WEIGHTS"), self.vertices, "vertices"),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}
