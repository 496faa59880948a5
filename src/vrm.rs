//! VRM expressions (docs/method.md §6): reading VRM 0.x blend shape groups and VRM 1.0
//! expressions, the preset correspondence between the two, resolving an expression on a
//! mesh as a mix of its morph target binds, and registering new targets as expressions.
//!
//! VRM apps (three-vrm, UniVRM, VSeeFace, VTube tools) drive a face through expressions,
//! not through morph target indices, so a new target that is not registered is invisible
//! to them. VRM 0.x keeps expressions in `extensions.VRM.blendShapeMaster.blendShapeGroups`
//! (binds name a glTF *mesh*, weights 0–100); VRM 1.0 in `extensions.VRMC_vrm.expressions`,
//! as `preset.<preset>` and `custom.<name>` (binds name a *node* that shows the mesh,
//! weights 0–1). The presets of the two versions correspond as three-vrm's
//! `VRMExpressionLoaderPlugin.v0v1PresetNameMap` says ([`v0_to_v1`], [`v1_to_v0`]), and
//! an expression is known to three-vrm by its [`app_name`](Expression::app_name).
//!
//! Reading ([`Expressions::read`]) never fails: a malformed group, expression or bind is
//! skipped with a warning that names its JSON pointer, as three-vrm skips it. Registering
//! ([`register`]) edits the document and fails, with the pointer and a hint, where the
//! extension it must edit is malformed or where the name or preset is taken. It only
//! appends expressions, or updates the one a `--replace` build registered before; the
//! binds, fields and order of every other expression are left as they were, and any
//! field morphmix does not know is kept.

use serde::Serialize;
use serde_json::{json, Map, Value};

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gltf::Asset;

/// VRM 0.x preset names (`presetName`), without `unknown`, which means "no preset".
pub const PRESETS_V0: [&str; 17] = [
    "neutral",
    "a",
    "i",
    "u",
    "e",
    "o",
    "blink",
    "joy",
    "angry",
    "sorrow",
    "fun",
    "lookup",
    "lookdown",
    "lookleft",
    "lookright",
    "blink_l",
    "blink_r",
];

/// VRM 1.0 preset names (the keys of `expressions.preset`).
pub const PRESETS_V1: [&str; 18] = [
    "happy",
    "angry",
    "sad",
    "relaxed",
    "surprised",
    "aa",
    "ih",
    "ou",
    "ee",
    "oh",
    "blink",
    "blinkLeft",
    "blinkRight",
    "lookUp",
    "lookDown",
    "lookLeft",
    "lookRight",
    "neutral",
];

/// three-vrm's `v0v1PresetNameMap`: every 0.x preset and the 1.0 preset it loads as.
/// 1.0's `surprised` has no 0.x counterpart.
const V0_V1: [(&str, &str); 17] = [
    ("a", "aa"),
    ("e", "ee"),
    ("i", "ih"),
    ("o", "oh"),
    ("u", "ou"),
    ("blink", "blink"),
    ("joy", "happy"),
    ("angry", "angry"),
    ("sorrow", "sad"),
    ("fun", "relaxed"),
    ("lookup", "lookUp"),
    ("lookdown", "lookDown"),
    ("lookleft", "lookLeft"),
    ("lookright", "lookRight"),
    ("blink_l", "blinkLeft"),
    ("blink_r", "blinkRight"),
    ("neutral", "neutral"),
];

/// The 1.0 preset a 0.x preset loads as (`joy` → `happy`).
pub fn v0_to_v1(preset: &str) -> Option<&'static str> {
    V0_V1.iter().find(|(v0, _)| *v0 == preset).map(|(_, v1)| *v1)
}

/// The 0.x preset of a 1.0 preset (`happy` → `joy`); `None` for `surprised`.
pub fn v1_to_v0(preset: &str) -> Option<&'static str> {
    V0_V1.iter().find(|(_, v1)| *v1 == preset).map(|(v0, _)| *v0)
}

/// Whether `name` is a preset of either version.
pub fn is_preset(name: &str) -> bool {
    PRESETS_V0.contains(&name) || PRESETS_V1.contains(&name)
}

/// Every preset name of either version, 1.0's first, each once.
pub fn preset_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = PRESETS_V1.to_vec();
    names.extend(PRESETS_V0.iter().filter(|p| !PRESETS_V1.contains(p)));
    names
}

/// Which VRM extension an expression lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Version {
    /// VRM 0.x: `extensions.VRM`.
    #[serde(rename = "0.x")]
    V0,
    /// VRM 1.0: `extensions.VRMC_vrm`.
    #[serde(rename = "1.0")]
    V1,
}

impl Version {
    /// `0.x` or `1.0`.
    pub fn label(self) -> &'static str {
        match self {
            Version::V0 => "0.x",
            Version::V1 => "1.0",
        }
    }
}

/// One morph target bind of an expression.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MorphBind {
    /// The glTF mesh whose target is bound (0.x names it; 1.0 through the node).
    pub mesh: usize,
    /// The node that shows the mesh (1.0 only).
    pub node: Option<usize>,
    /// The morph target index in the mesh.
    pub index: usize,
    /// The weight at expression value 1, in 0–1 (0.x's 0–100 divided by 100).
    pub weight: f64,
}

/// One VRM expression, as morphmix reads it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expression {
    /// The extension it was read from.
    pub version: Version,
    /// Its own name: the 0.x group's `name` (its `presetName` when it has none), or the
    /// 1.0 key (the preset for a preset expression).
    pub name: String,
    /// Its preset in its own version's names (`joy`, `happy`), if any.
    pub preset: Option<String>,
    /// Where it is in the document.
    pub pointer: String,
    /// The morph target binds that could be read, in file order.
    pub morph_binds: Vec<MorphBind>,
    /// Material color binds (0.x `materialValues` other than `_MainTex_ST`, 1.0
    /// `materialColorBinds`); morphmix does not carry them into new targets.
    pub material_binds: usize,
    /// Texture transform binds (0.x `_MainTex_ST` material values, 1.0
    /// `textureTransformBinds`); not carried over either.
    pub texture_transform_binds: usize,
    /// `isBinary`.
    pub is_binary: bool,
}

impl Expression {
    /// The name three-vrm registers it under: the 1.0 preset for a 0.x preset group
    /// (`joy` → `happy`), else its own name.
    pub fn app_name(&self) -> &str {
        match (self.version, self.preset.as_deref()) {
            (Version::V0, Some(p)) => v0_to_v1(p).unwrap_or(&self.name),
            _ => &self.name,
        }
    }

    /// The expression on `mesh` as (target index, weight) terms: neutral (no terms)
    /// where it binds nothing of the mesh. Several binds of one target add up, as VRM
    /// apps apply them. A 1.0 expression binds nodes: when several nodes show the mesh,
    /// the lowest one with binds on it gives the terms, and a warning says so if the
    /// others bind it differently.
    pub fn terms_on(&self, mesh: usize) -> (Vec<(usize, f64)>, Option<Warning>) {
        let on_mesh: Vec<&MorphBind> = self.morph_binds.iter().filter(|b| b.mesh == mesh).collect();
        let first_node = on_mesh.iter().filter_map(|b| b.node).min();
        let mut terms: Vec<(usize, f64)> = Vec::new();
        let add = |terms: &mut Vec<(usize, f64)>, b: &MorphBind| match terms.iter_mut().find(|t| t.0 == b.index) {
            Some(t) => t.1 += b.weight,
            None => terms.push((b.index, b.weight)),
        };
        for b in on_mesh.iter().filter(|b| b.node == first_node) {
            add(&mut terms, b);
        }
        let mut warning = None;
        if let Some(first) = first_node {
            let mut others: Vec<usize> = on_mesh.iter().filter_map(|b| b.node).filter(|&n| n != first).collect();
            others.sort_unstable();
            others.dedup();
            for node in others {
                let mut theirs = Vec::new();
                for b in on_mesh.iter().filter(|b| b.node == Some(node)) {
                    add(&mut theirs, b);
                }
                if theirs != terms {
                    warning = Some(Warning::new(
                        &self.pointer,
                        format!(
                            "expression `{}` binds mesh {mesh} differently through nodes {first} and {node}; \
                             morphmix uses node {first}'s binds",
                            self.name
                        ),
                    ));
                    break;
                }
            }
        }
        (terms, warning)
    }
}

/// The VRM expressions of an asset: 1.0's first (three-vrm prefers them when both
/// extensions are present), then 0.x's, each in file order.
#[derive(Debug, Clone, Default)]
pub struct Expressions {
    /// The expressions that could be read.
    pub list: Vec<Expression>,
    /// What was skipped and why.
    pub warnings: Vec<Warning>,
    /// Whether the asset has a VRM 0.x extension object.
    pub has_v0: bool,
    /// Whether the asset has a VRM 1.0 extension object.
    pub has_v1: bool,
}

const V0_GROUPS: &str = "/extensions/VRM/blendShapeMaster/blendShapeGroups";
const V1_EXPRESSIONS: &str = "/extensions/VRMC_vrm/expressions";

fn index_of(v: Option<&Value>) -> Option<usize> {
    v.and_then(Value::as_u64).and_then(|n| usize::try_from(n).ok())
}

fn count_array(obj: &Map<String, Value>, key: &str, pointer: &str, warnings: &mut Vec<Warning>) -> Vec<Value> {
    match obj.get(key) {
        None | Some(Value::Null) => Vec::new(),
        Some(Value::Array(a)) => a.clone(),
        Some(_) => {
            warnings.push(Warning::new(format!("{pointer}/{key}"), "is not an array; it is ignored"));
            Vec::new()
        }
    }
}

fn read_flag(obj: &Map<String, Value>, key: &str, pointer: &str, warnings: &mut Vec<Warning>) -> bool {
    match obj.get(key) {
        None | Some(Value::Null) => false,
        Some(Value::Bool(b)) => *b,
        Some(_) => {
            warnings.push(Warning::new(format!("{pointer}/{key}"), "is not a boolean; read as false"));
            false
        }
    }
}

impl Expressions {
    /// Reads the expressions of `asset` (none when it is not a VRM).
    pub fn read(asset: &Asset) -> Expressions {
        Expressions::from_json(asset.json())
    }

    /// Reads the expressions of a glTF document.
    pub fn from_json(json: &Value) -> Expressions {
        let mut out = Expressions::default();
        out.read_v1(json);
        out.read_v0(json);
        out
    }

    /// Whether the asset is a VRM of either version.
    pub fn is_vrm(&self) -> bool {
        self.has_v0 || self.has_v1
    }

    fn warn(&mut self, place: impl Into<String>, message: impl Into<String>) {
        self.warnings.push(Warning::new(place, message));
    }

    fn read_v0(&mut self, json: &Value) {
        let Some(ext) = json.pointer("/extensions/VRM") else { return };
        if !ext.is_object() {
            return self.warn("/extensions/VRM", "is not an object; its blend shape groups are not read");
        }
        self.has_v0 = true;
        let n_meshes = json.get("meshes").and_then(Value::as_array).map_or(0, Vec::len);
        let groups = match json.pointer(V0_GROUPS) {
            None | Some(Value::Null) => return,
            Some(Value::Array(groups)) => groups,
            Some(_) => return self.warn(V0_GROUPS, "is not an array; the blend shape groups are not read"),
        };
        for (g, group) in groups.iter().enumerate() {
            let pointer = format!("{V0_GROUPS}/{g}");
            let Some(obj) = group.as_object() else {
                self.warn(&pointer, "is not an object; the group is skipped");
                continue;
            };
            // An unknown preset (or `unknown`) is no preset, as three-vrm reads it.
            let preset = obj.get("presetName").and_then(Value::as_str).filter(|p| PRESETS_V0.contains(p));
            let Some(name) = obj.get("name").and_then(Value::as_str).or(preset) else {
                self.warn(&pointer, "has neither a name nor a preset; the group is skipped");
                continue;
            };
            let mut warnings = Vec::new();
            let mut morph_binds = Vec::new();
            for (b, bind) in count_array(obj, "binds", &pointer, &mut warnings).iter().enumerate() {
                let at = format!("{pointer}/binds/{b}");
                let mesh = index_of(bind.get("mesh")).filter(|&m| m < n_meshes);
                let index = index_of(bind.get("index"));
                // three-vrm reads a missing weight as 100.
                let weight = match bind.get("weight") {
                    None => Some(100.0),
                    Some(w) => w.as_f64().filter(|w| w.is_finite()),
                };
                match (mesh, index, weight) {
                    (Some(mesh), Some(index), Some(weight)) => {
                        morph_binds.push(MorphBind { mesh, node: None, index, weight: weight / 100.0 })
                    }
                    _ => warnings.push(Warning::new(
                        at,
                        format!("is not a bind of an existing mesh ({n_meshes} meshes), target index and finite weight; skipped"),
                    )),
                }
            }
            let values = count_array(obj, "materialValues", &pointer, &mut warnings);
            let texture =
                values.iter().filter(|v| v.get("propertyName").and_then(Value::as_str) == Some("_MainTex_ST"));
            let texture_transform_binds = texture.count();
            let is_binary = read_flag(obj, "isBinary", &pointer, &mut warnings);
            self.warnings.extend(warnings);
            self.list.push(Expression {
                version: Version::V0,
                name: name.to_owned(),
                preset: preset.map(str::to_owned),
                pointer,
                morph_binds,
                material_binds: values.len() - texture_transform_binds,
                texture_transform_binds,
                is_binary,
            });
        }
    }

    fn read_v1(&mut self, json: &Value) {
        let Some(ext) = json.pointer("/extensions/VRMC_vrm") else { return };
        if !ext.is_object() {
            return self.warn("/extensions/VRMC_vrm", "is not an object; its expressions are not read");
        }
        self.has_v1 = true;
        let nodes = json.get("nodes").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
        let expressions = match json.pointer(V1_EXPRESSIONS) {
            None | Some(Value::Null) => return,
            Some(Value::Object(e)) => e,
            Some(_) => return self.warn(V1_EXPRESSIONS, "is not an object; the expressions are not read"),
        };
        for group in ["preset", "custom"] {
            let group_pointer = format!("{V1_EXPRESSIONS}/{group}");
            let entries = match expressions.get(group) {
                None | Some(Value::Null) => continue,
                Some(Value::Object(entries)) => entries,
                Some(_) => {
                    self.warn(&group_pointer, "is not an object; it is not read");
                    continue;
                }
            };
            for (key, expression) in entries {
                let pointer = format!("{group_pointer}/{}", escape(key));
                let is_preset = PRESETS_V1.contains(&key.as_str());
                // three-vrm ignores unknown presets and custom expressions named like a
                // preset; so does morphmix.
                if group == "preset" && !is_preset {
                    self.warn(&pointer, format!("`{key}` is not a VRM 1.0 preset; the expression is skipped"));
                    continue;
                }
                if group == "custom" && is_preset {
                    self.warn(
                        &pointer,
                        format!("a custom expression cannot be named like the preset `{key}`; skipped"),
                    );
                    continue;
                }
                let Some(obj) = expression.as_object() else {
                    self.warn(&pointer, "is not an object; the expression is skipped");
                    continue;
                };
                let mut warnings = Vec::new();
                let mut morph_binds = Vec::new();
                for (b, bind) in count_array(obj, "morphTargetBinds", &pointer, &mut warnings).iter().enumerate() {
                    let node = index_of(bind.get("node"));
                    let mesh = node.and_then(|n| nodes.get(n)).and_then(|n| index_of(n.get("mesh")));
                    let index = index_of(bind.get("index"));
                    let weight = match bind.get("weight") {
                        None => Some(1.0),
                        Some(w) => w.as_f64().filter(|w| w.is_finite()),
                    };
                    match (node, mesh, index, weight) {
                        (Some(node), Some(mesh), Some(index), Some(weight)) => {
                            morph_binds.push(MorphBind { mesh, node: Some(node), index, weight })
                        }
                        _ => warnings.push(Warning::new(
                            format!("{pointer}/morphTargetBinds/{b}"),
                            "is not a bind of a node with a mesh, a target index and a finite weight; skipped",
                        )),
                    }
                }
                let material_binds = count_array(obj, "materialColorBinds", &pointer, &mut warnings).len();
                let texture_transform_binds = count_array(obj, "textureTransformBinds", &pointer, &mut warnings).len();
                let is_binary = read_flag(obj, "isBinary", &pointer, &mut warnings);
                self.warnings.extend(warnings);
                self.list.push(Expression {
                    version: Version::V1,
                    name: key.clone(),
                    preset: (group == "preset").then(|| key.clone()),
                    pointer,
                    morph_binds,
                    material_binds,
                    texture_transform_binds,
                    is_binary,
                });
            }
        }
    }

    /// The expression a recipe's `vrm:NAME` means: in each version (1.0 first), the one
    /// whose own name is NAME, else the one whose preset is NAME, else the one whose
    /// preset corresponds to NAME in the other version's names (`happy` finds a 0.x
    /// `joy` group, `joy` a 1.0 `happy`). The first in file order wins a tie.
    pub fn find(&self, name: &str) -> Option<&Expression> {
        [Version::V1, Version::V0].into_iter().find_map(|version| {
            let of_version = || self.list.iter().filter(move |e| e.version == version);
            let translated = match version {
                Version::V0 => v1_to_v0(name),
                Version::V1 => v0_to_v1(name),
            };
            of_version()
                .find(|e| e.name == name)
                .or_else(|| of_version().find(|e| e.preset.as_deref() == Some(name)))
                .or_else(|| translated.and_then(|t| of_version().find(|e| e.preset.as_deref() == Some(t))))
        })
    }

    /// The names a recipe can use: every expression's name and preset, each once.
    pub fn names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = Vec::new();
        for e in &self.list {
            for n in std::iter::once(e.name.as_str()).chain(e.preset.as_deref()) {
                if !names.contains(&n) {
                    names.push(n);
                }
            }
        }
        names
    }
}

/// Escapes a key for a JSON pointer (RFC 6901).
fn escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// A VRM 1.0 override setting (`overrideBlink`, `overrideLookAt`, `overrideMouth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Override {
    /// `none`: leave the procedural expressions alone.
    None,
    /// `block`: set them to 0 while this expression is on.
    Block,
    /// `blend`: attenuate them by this expression's value.
    Blend,
}

impl Override {
    /// The value as VRM writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Override::None => "none",
            Override::Block => "block",
            Override::Blend => "blend",
        }
    }
}

/// How one new target is registered as an expression.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    /// The expression's name (0.x group `name`, 1.0 `custom` key).
    pub name: String,
    /// A preset to register it as, in either version's names: 0.x `presetName`, or a
    /// 1.0 `preset` slot, which must be free.
    pub preset: Option<String>,
    /// `isBinary`, when the recipe sets it.
    pub is_binary: Option<bool>,
    /// `overrideBlink` (1.0 only).
    pub override_blink: Option<Override>,
    /// `overrideLookAt` (1.0 only).
    pub override_look_at: Option<Override>,
    /// `overrideMouth` (1.0 only).
    pub override_mouth: Option<Override>,
    /// Whether the recipe asked for this registration in so many words (`vrm: true` or a
    /// map) rather than by default; only then is a non-VRM asset worth a warning.
    pub explicit: bool,
}

impl Registration {
    /// The default registration of a target: a custom expression of its name.
    pub fn named(name: impl Into<String>) -> Registration {
        Registration {
            name: name.into(),
            preset: None,
            is_binary: None,
            override_blink: None,
            override_look_at: None,
            override_mouth: None,
            explicit: false,
        }
    }

    fn overrides(&self) -> [(&'static str, Option<Override>); 3] {
        [
            ("overrideBlink", self.override_blink),
            ("overrideLookAt", self.override_look_at),
            ("overrideMouth", self.override_mouth),
        ]
    }
}

/// A new target to register: how, and where it was written.
#[derive(Debug, Clone)]
pub struct NewExpression<'a> {
    /// The recipe target's name (for messages).
    pub target: &'a str,
    /// How to register it.
    pub registration: &'a Registration,
    /// (mesh, target index) for every mesh that got the target, in mesh order.
    pub binds: Vec<(usize, usize)>,
}

/// One expression that [`register`] wrote or updated, as `build --json` reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegisteredExpression {
    /// The recipe target it registers.
    pub target: String,
    /// The VRM version of the extension it went to: `"0.x"` or `"1.0"`.
    pub version: &'static str,
    /// The expression's name (0.x group `name`, 1.0 key in `custom` or `preset`).
    pub name: String,
    /// 0.x `presetName`; 1.0 the preset slot, or `None` for a custom expression.
    pub preset: Option<String>,
    /// Where it is in the document (JSON pointer).
    pub pointer: String,
    /// True when `--replace` updated an existing expression instead of adding one.
    pub updated: bool,
    /// The binds written for the new target: 0.x `{mesh, index, weight: 100}`, 1.0
    /// `{node, index, weight: 1.0}`.
    pub binds: Vec<Value>,
}

/// What [`register`] did.
#[derive(Debug, Clone, Default)]
pub struct Registered {
    /// Every expression written or updated, in recipe order (0.x first).
    pub written: Vec<RegisteredExpression>,
    /// Things worth telling the user.
    pub warnings: Vec<Warning>,
}

fn taken(what: &str, pointer: &str, hint: impl Into<String>) -> Error {
    Error::new(ErrorKind::Recipe, format!("{what} already exists")).at(pointer).hint(hint)
}

fn not_a(pointer: &str, what: &str) -> Error {
    Error::invalid(pointer, format!("is not {what}, so the new targets cannot be registered as VRM expressions"))
        .hint("repair the VRM extension, or keep the targets out of it with `vrm: false` on each recipe target")
}

/// Registers every new target as an expression in each VRM extension the asset has
/// (docs/method.md §6).
///
/// VRM 0.x: a group `{name, presetName, binds: [{mesh, index, weight: 100}], isBinary}`
/// with one bind per mesh that got the target; `presetName` is `unknown` unless the
/// registration gives a preset. VRM 1.0: `custom.<name>` (or the free `preset.<preset>`
/// slot) with `morphTargetBinds: [{node, index, weight: 1.0}]` for every node that shows
/// such a mesh, plus `isBinary` and the `override*` fields the registration sets.
///
/// With `replace`, an expression of the same name (or, for a preset, the slot whose
/// binds are all on the replaced target) is updated instead of a second being added: its
/// binds on those meshes or nodes get the new target at full weight, the fields the
/// registration sets are set, and everything else in it is kept. Without `replace`, an
/// existing expression of that name is an error. A preset slot that holds another
/// expression is always an error.
pub fn register(asset: &mut Asset, new: &[NewExpression<'_>], replace: bool) -> Result<Registered> {
    let mut done = Registered::default();
    let found = Expressions::read(asset);
    if !found.is_vrm() {
        for n in new.iter().filter(|n| n.registration.explicit) {
            done.warnings.push(Warning::new(
                n.target,
                "the asset is not a VRM (it has no `VRM` or `VRMC_vrm` extension), so the target's `vrm:` options are unused",
            ));
        }
        return Ok(done);
    }
    // Each registration checks before it edits; the snapshot makes the whole list one
    // edit too, so that an error on the last leaves no trace of the first.
    let before = asset.json().clone();
    let result = (|| {
        for n in new {
            if let Some(problem) = version_problem(&found, n.registration) {
                return Err(Error::new(ErrorKind::Recipe, format!("target `{}`: {}", n.target, problem.message))
                    .at(problem.pointer)
                    .hint(problem.hint));
            }
        }
        if found.has_v0 {
            for n in new {
                register_v0(asset, n, replace, &mut done)?;
            }
        }
        if found.has_v1 {
            for n in new {
                register_v1(asset, n, replace, &mut done)?;
            }
        }
        Ok(())
    })();
    match result {
        Ok(()) => Ok(done),
        Err(err) => {
            *asset.json_mut() = before;
            Err(err)
        }
    }
}

/// The 0.x preset of a registration; `Err` for one that 0.x lacks (`surprised`).
fn preset_v0(reg: &Registration) -> std::result::Result<Option<&'static str>, &str> {
    let Some(p) = reg.preset.as_deref() else { return Ok(None) };
    PRESETS_V0.iter().copied().find(|v0| *v0 == p).or_else(|| v1_to_v0(p)).map(Some).ok_or(p)
}

/// Why a registration cannot fit an asset's VRM version.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Where in the asset (the extension it cannot fit).
    pub pointer: &'static str,
    /// What is wrong.
    pub message: String,
    /// What would fix it.
    pub hint: String,
}

/// Why a registration cannot fit the asset's VRM versions, whatever expressions the asset
/// already has: a preset that VRM 0.x lacks, or a VRM 1.0 custom expression named like a
/// preset. `None` when it fits (or the asset is no VRM).
pub fn version_problem(found: &Expressions, reg: &Registration) -> Option<Problem> {
    if found.has_v0 {
        if let Err(p) = preset_v0(reg) {
            return Some(Problem {
                pointer: "/extensions/VRM",
                message: format!("VRM 0.x has no preset for `{p}`"),
                hint: format!(
                    "leave `preset` out to register a custom group named `{}`; 0.x presets: {}",
                    reg.name,
                    PRESETS_V0.join(", ")
                ),
            });
        }
    }
    if found.has_v1 && preset_v1(reg).is_none() && PRESETS_V1.contains(&reg.name.as_str()) {
        return Some(Problem {
            pointer: V1_EXPRESSIONS,
            message: format!("a VRM 1.0 custom expression cannot be named like the preset `{}`", reg.name),
            hint: format!(
                "register it as the preset with `vrm: {{ preset: {} }}` (if that slot is free), or name it with \
                 `vrm: {{ name: … }}`",
                reg.name
            ),
        });
    }
    None
}

/// The 1.0 preset of a registration.
fn preset_v1(reg: &Registration) -> Option<&'static str> {
    let p = reg.preset.as_deref()?;
    PRESETS_V1.iter().find(|v1| **v1 == p).copied().or_else(|| v0_to_v1(p))
}

fn bind_index(bind: &Value, key: &str) -> Option<usize> {
    index_of(bind.get(key))
}

/// Whether every bind of `binds` binds the new target (`key` is `mesh` or `node`).
fn binds_only(binds: Option<&Value>, key: &str, ours: &[(usize, usize)]) -> bool {
    let Some(binds) = binds.and_then(Value::as_array) else { return false };
    !binds.is_empty()
        && binds.iter().all(|b| {
            let pair = (bind_index(b, key), bind_index(b, "index"));
            ours.iter().any(|&(at, index)| pair == (Some(at), Some(index)))
        })
}

/// Sets, in `binds`, one bind per (mesh or node, index) of `ours` at `weight`: the first
/// bind on that mesh or node with that index is updated in place, else one is appended.
fn merge_binds(binds: &mut Vec<Value>, key: &str, ours: &[(usize, usize)], weight: &Value) {
    for &(at, index) in ours {
        let existing = binds
            .iter_mut()
            .find(|b| bind_index(b, key) == Some(at) && bind_index(b, "index") == Some(index))
            .and_then(Value::as_object_mut);
        match existing {
            Some(bind) => {
                bind.insert("weight".into(), weight.clone());
            }
            None => binds.push(json!({ key: at, "index": index, "weight": weight })),
        }
    }
}

/// What to do with one registration in one extension, decided before anything is
/// edited so that an error leaves the document as it was.
enum Action {
    /// Append a new expression.
    Add,
    /// Update the expression the registration names (a `--replace` build).
    Update,
}

fn register_v0(asset: &mut Asset, n: &NewExpression<'_>, replace: bool, done: &mut Registered) -> Result<()> {
    if n.binds.is_empty() {
        return Ok(());
    }
    let reg = n.registration;
    let preset = preset_v0(reg).unwrap_or(None);
    let empty = Vec::new();
    let groups = match asset.json().pointer(V0_GROUPS) {
        None | Some(Value::Null) => &empty,
        Some(Value::Array(groups)) => groups,
        Some(_) => return Err(not_a(V0_GROUPS, "an array")),
    };
    if asset.json().pointer("/extensions/VRM/blendShapeMaster").is_some_and(|m| !m.is_object() && !m.is_null()) {
        return Err(not_a("/extensions/VRM/blendShapeMaster", "an object"));
    }
    fn name_of(g: &Value) -> Option<&str> {
        g.get("name").and_then(Value::as_str)
    }
    fn preset_of(g: &Value) -> Option<&str> {
        g.get("presetName").and_then(Value::as_str).filter(|p| PRESETS_V0.contains(p))
    }
    let mut ours = groups.iter().position(|g| name_of(g) == Some(reg.name.as_str()));
    if let Some(p) = preset {
        match groups.iter().position(|g| preset_of(g) == Some(p)) {
            Some(h) if Some(h) == ours => {}
            Some(h) if replace && ours.is_none() && binds_only(groups[h].get("binds"), "mesh", &n.binds) => {
                ours = Some(h)
            }
            Some(h) => {
                return Err(taken(
                    &format!("target `{}`: the VRM 0.x preset `{p}`", n.target),
                    &format!("{V0_GROUPS}/{h}"),
                    "a preset belongs to one group: leave `preset` out (the target is then a custom group), or choose \
                     a preset that no group has",
                ))
            }
            None => {}
        }
    }
    // three-vrm knows a group by its 1.0 preset, else by its name, and of two groups it
    // would know by one name it drops the later.
    let app_name = preset.and_then(v0_to_v1).unwrap_or(&reg.name);
    let app_of =
        |g: &'_ Value| -> Option<String> { preset_of(g).and_then(v0_to_v1).or_else(|| name_of(g)).map(str::to_owned) };
    let clash = groups.iter().enumerate().find(|(i, g)| Some(*i) != ours && app_of(g).as_deref() == Some(app_name));
    if let Some((c, _)) = clash {
        return Err(taken(
            &format!("target `{}`: a VRM 0.x group that VRM apps know as `{app_name}`", n.target),
            &format!("{V0_GROUPS}/{c}"),
            "name the expression with `vrm: { name: … }`, or keep the target out with `vrm: false`",
        ));
    }
    let action = match ours {
        None => Action::Add,
        Some(g) if replace => {
            let group = &groups[g];
            if !group.is_object() {
                return Err(not_a(&format!("{V0_GROUPS}/{g}"), "an object"));
            }
            if group.get("binds").is_some_and(|b| !b.is_array() && !b.is_null()) {
                return Err(not_a(&format!("{V0_GROUPS}/{g}/binds"), "an array"));
            }
            Action::Update
        }
        Some(g) => {
            return Err(taken(
                &format!("target `{}`: a VRM 0.x group named `{}`", n.target, reg.name),
                &format!("{V0_GROUPS}/{g}"),
                "pass --replace to update it, name the expression with `vrm: { name: … }`, or keep the target out \
                 with `vrm: false`",
            ))
        }
    };
    for (field, value) in reg.overrides() {
        if value.is_some() {
            done.warnings.push(Warning::new(
                n.target,
                format!("VRM 0.x has no `{field}`; it is written only to VRM 1.0 expressions"),
            ));
        }
    }
    // Everything is checked: edit.
    let new_binds: Vec<Value> =
        n.binds.iter().map(|&(mesh, index)| json!({"mesh": mesh, "index": index, "weight": 100})).collect();
    let record = |pointer: String, updated: bool| RegisteredExpression {
        target: n.target.to_owned(),
        version: "0.x",
        name: reg.name.clone(),
        preset: Some(preset.unwrap_or("unknown").to_owned()),
        pointer,
        updated,
        binds: new_binds.clone(),
    };
    let preset_name = json!(preset.unwrap_or("unknown"));
    let is_binary = json!(reg.is_binary.unwrap_or(false));
    let groups = asset
        .json_mut()
        .pointer_mut("/extensions/VRM")
        .and_then(|vrm| child(vrm, "blendShapeMaster", json!({})))
        .and_then(|master| child(master, "blendShapeGroups", json!([])))
        .and_then(Value::as_array_mut)
        .ok_or_else(|| not_a(V0_GROUPS, "an array"))?;
    match action {
        Action::Add => {
            groups
                .push(json!({"name": reg.name, "presetName": preset_name, "binds": new_binds, "isBinary": is_binary}));
            done.written.push(record(format!("{V0_GROUPS}/{}", groups.len() - 1), false));
        }
        Action::Update => {
            let g = ours.unwrap_or(usize::MAX);
            let Some(Value::Object(group)) = groups.get_mut(g) else {
                return Err(not_a(&format!("{V0_GROUPS}/{g}"), "an object"));
            };
            group.insert("presetName".into(), preset_name);
            group.insert("isBinary".into(), is_binary);
            let binds = group.entry("binds").or_insert_with(|| json!([]));
            if binds.is_null() {
                *binds = json!([]);
            }
            if let Value::Array(binds) = binds {
                merge_binds(binds, "mesh", &n.binds, &json!(100));
            }
            done.written.push(record(format!("{V0_GROUPS}/{g}"), true));
        }
    }
    Ok(())
}

fn register_v1(asset: &mut Asset, n: &NewExpression<'_>, replace: bool, done: &mut Registered) -> Result<()> {
    let reg = n.registration;
    // Every node that shows a mesh with the target, in node order.
    let mut node_binds: Vec<(usize, usize)> = Vec::new();
    for (i, node) in asset.array("nodes").iter().enumerate() {
        if let Some(&(_, index)) = index_of(node.get("mesh")).and_then(|m| n.binds.iter().find(|b| b.0 == m)) {
            node_binds.push((i, index));
        }
    }
    if node_binds.is_empty() {
        if !n.binds.is_empty() {
            done.warnings.push(Warning::new(
                n.target,
                "no node shows the meshes that got the target, so it is not registered as a VRM 1.0 expression",
            ));
        }
        return Ok(());
    }
    // version_problem has refused a custom expression named like a preset.
    let (group, key) = match preset_v1(reg) {
        Some(p) => ("preset", p.to_owned()),
        None => ("custom", reg.name.clone()),
    };
    let group_pointer = format!("{V1_EXPRESSIONS}/{group}");
    let pointer = format!("{group_pointer}/{}", escape(&key));
    let json = asset.json();
    for (at, what) in [("/extensions/VRMC_vrm", "VRMC_vrm"), (V1_EXPRESSIONS, "expressions"), (&group_pointer, group)] {
        if json.pointer(at).is_some_and(|v| !v.is_object() && !v.is_null()) {
            return Err(not_a(at, &format!("an object ({what})")));
        }
    }
    let action = match json.pointer(&pointer) {
        None | Some(Value::Null) => Action::Add,
        Some(existing) => {
            let ours = group == "custom" || binds_only(existing.get("morphTargetBinds"), "node", &node_binds);
            if !replace || !ours {
                let (what, hint) = if group == "preset" {
                    (
                        format!("target `{}`: the VRM 1.0 preset `{key}`", n.target),
                        "a preset slot is never overwritten: choose a free preset, or leave `preset` out to register a \
                         custom expression",
                    )
                } else {
                    (
                        format!("target `{}`: a VRM 1.0 custom expression named `{key}`", n.target),
                        "pass --replace to update it, name the expression with `vrm: { name: … }`, or keep the target \
                         out with `vrm: false`",
                    )
                };
                return Err(taken(&what, &pointer, hint));
            }
            if !existing.is_object() {
                return Err(not_a(&pointer, "an object"));
            }
            if existing.get("morphTargetBinds").is_some_and(|b| !b.is_array() && !b.is_null()) {
                return Err(not_a(&format!("{pointer}/morphTargetBinds"), "an array"));
            }
            Action::Update
        }
    };
    // Everything is checked: edit.
    let new_binds: Vec<Value> =
        node_binds.iter().map(|&(node, index)| json!({"node": node, "index": index, "weight": 1.0})).collect();
    let record = |updated: bool| RegisteredExpression {
        target: n.target.to_owned(),
        version: "1.0",
        name: key.clone(),
        preset: (group == "preset").then(|| key.clone()),
        pointer: pointer.clone(),
        updated,
        binds: new_binds.clone(),
    };
    let expression = asset
        .json_mut()
        .pointer_mut("/extensions/VRMC_vrm")
        .and_then(|vrm| child(vrm, "expressions", json!({})))
        .and_then(|expressions| child(expressions, group, json!({})))
        .and_then(|slots| child(slots, &key, Value::Null))
        .ok_or_else(|| not_a(&group_pointer, "an object"))?;
    match action {
        Action::Add => {
            let mut obj = Map::new();
            obj.insert("morphTargetBinds".into(), Value::Array(new_binds.clone()));
            set_fields(&mut obj, reg);
            *expression = Value::Object(obj);
            done.written.push(record(false));
        }
        Action::Update => {
            if let Value::Object(obj) = expression {
                let binds = obj.entry("morphTargetBinds").or_insert_with(|| json!([]));
                if binds.is_null() {
                    *binds = json!([]);
                }
                if let Value::Array(binds) = binds {
                    merge_binds(binds, "node", &node_binds, &json!(1.0));
                }
                set_fields(obj, reg);
            }
            done.written.push(record(true));
        }
    }
    Ok(())
}

/// The member `key` of the object `parent`, set to `empty` when absent or null; `None`
/// when `parent` is not an object. (Never `Value`'s `IndexMut`, which panics on a
/// non-object.)
fn child<'v>(parent: &'v mut Value, key: &str, empty: Value) -> Option<&'v mut Value> {
    let slot = parent.as_object_mut()?.entry(key.to_owned()).or_insert(Value::Null);
    if slot.is_null() {
        *slot = empty;
    }
    Some(slot)
}

/// The 1.0 fields a registration sets.
fn set_fields(obj: &mut Map<String, Value>, reg: &Registration) {
    if let Some(b) = reg.is_binary {
        obj.insert("isBinary".into(), json!(b));
    }
    for (field, value) in reg.overrides() {
        if let Some(v) = value {
            obj.insert(field.into(), json!(v.as_str()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two meshes (shown by nodes 0 and 1, mesh 0 also by node 2) and the given
    /// extensions.
    fn doc(extensions: Value) -> Value {
        json!({
            "asset": {"version": "2.0"},
            "meshes": [{"name": "face"}, {"name": "body"}],
            "nodes": [{"mesh": 0}, {"mesh": 1}, {"mesh": 0}, {"name": "bone"}],
            "extensions": extensions,
        })
    }

    fn asset(extensions: Value) -> Asset {
        Asset::new(doc(extensions)).unwrap()
    }

    fn v0(groups: Value) -> Value {
        json!({"VRM": {"blendShapeMaster": {"blendShapeGroups": groups}}})
    }

    fn v1(expressions: Value) -> Value {
        json!({"VRMC_vrm": {"specVersion": "1.0", "expressions": expressions}})
    }

    #[test]
    fn presets_correspond_as_three_vrm_maps_them() {
        for (a, b) in V0_V1 {
            assert!(PRESETS_V0.contains(&a) && PRESETS_V1.contains(&b), "{a} → {b}");
            assert_eq!((v0_to_v1(a), v1_to_v0(b)), (Some(b), Some(a)));
        }
        assert_eq!(V0_V1.len(), PRESETS_V0.len());
        assert_eq!(v1_to_v0("surprised"), None);
        assert_eq!((v0_to_v1("joy"), v1_to_v0("blinkLeft")), (Some("happy"), Some("blink_l")));
        let all = preset_names();
        assert_eq!(all.len(), 32, "18 presets of 1.0 and 14 names only 0.x has");
        assert!(all.iter().all(|p| is_preset(p)) && !is_preset("unknown") && !is_preset("Joy"));
    }

    #[test]
    fn vrm0_groups_read_with_weights_over_100() {
        let e = Expressions::read(&asset(v0(json!([
            {"name": "Joy", "presetName": "joy", "binds": [{"mesh": 0, "index": 3, "weight": 100}, {"mesh": 0, "index": 5, "weight": 75}],
             "materialValues": [{"materialName": "m", "propertyName": "_Color", "targetValue": [1, 0, 0, 1]},
                                {"materialName": "m", "propertyName": "_MainTex_ST", "targetValue": [1, 1, 0, 0]}],
             "isBinary": true},
            {"name": "Surprised", "presetName": "unknown", "binds": [{"mesh": 1, "index": 0}]},
            {"presetName": "blink", "binds": []},
        ]))));
        assert!(e.warnings.is_empty(), "{:?}", e.warnings);
        assert!(e.has_v0 && !e.has_v1);
        let joy = &e.list[0];
        assert_eq!((joy.name.as_str(), joy.preset.as_deref(), joy.app_name()), ("Joy", Some("joy"), "happy"));
        assert_eq!((joy.material_binds, joy.texture_transform_binds, joy.is_binary), (1, 1, true));
        assert_eq!(joy.terms_on(0), (vec![(3, 1.0), (5, 0.75)], None));
        assert_eq!(joy.terms_on(1).0, vec![], "no bind on mesh 1: neutral there");
        let surprised = &e.list[1];
        assert_eq!((surprised.preset.as_deref(), surprised.app_name()), (None, "Surprised"));
        assert_eq!(surprised.terms_on(1).0, vec![(0, 1.0)], "a missing weight is 100");
        assert_eq!(e.list[2].name, "blink", "a group without a name is known by its preset");
        assert_eq!(e.names(), ["Joy", "joy", "Surprised", "blink"]);
    }

    #[test]
    fn vrm1_expressions_read_through_their_nodes() {
        let e = Expressions::read(&asset(v1(json!({
            "preset": {"happy": {"morphTargetBinds": [{"node": 0, "index": 1, "weight": 0.5}, {"node": 0, "index": 1, "weight": 0.25}],
                                 "materialColorBinds": [{}], "textureTransformBinds": [{}, {}]}},
            "custom": {"smirk": {"morphTargetBinds": [{"node": 1, "index": 2, "weight": 1.0}]},
                       "odd": {"morphTargetBinds": [{"node": 0, "index": 4, "weight": 1.0}, {"node": 2, "index": 4, "weight": 0.5}]}},
        }))));
        assert!(e.warnings.is_empty(), "{:?}", e.warnings);
        let happy = e.find("happy").unwrap();
        assert_eq!((happy.material_binds, happy.texture_transform_binds), (1, 2));
        assert_eq!(happy.terms_on(0), (vec![(1, 0.75)], None), "binds of one target add up");
        assert_eq!(e.find("smirk").unwrap().terms_on(1).0, vec![(2, 1.0)]);
        let (terms, warning) = e.find("odd").unwrap().terms_on(0);
        assert_eq!(terms, vec![(4, 1.0)], "the lowest node showing the mesh");
        assert!(warning.unwrap().message.contains("through nodes 0 and 2"));
    }

    #[test]
    fn names_presets_and_the_other_versions_presets_find_expressions() {
        let both = Expressions::read(&asset(json!({
            "VRM": {"blendShapeMaster": {"blendShapeGroups": [
                {"name": "Joy", "presetName": "joy", "binds": []},
                {"name": "happy", "presetName": "unknown", "binds": []},
                {"name": "Fun", "presetName": "fun", "binds": []},
            ]}},
            "VRMC_vrm": {"expressions": {"preset": {"sad": {}}, "custom": {"Joy": {}}}},
        })));
        let find = |n: &str| both.find(n).map(|e| (e.version, e.name.as_str()));
        assert_eq!(find("Joy"), Some((Version::V1, "Joy")), "1.0 first, as three-vrm");
        assert_eq!(find("sorrow"), Some((Version::V1, "sad")), "a 0.x preset finds its 1.0 counterpart");
        assert_eq!(find("sad"), Some((Version::V1, "sad")));
        assert_eq!(find("happy"), Some((Version::V0, "happy")), "a name before a preset");
        assert_eq!(find("joy"), Some((Version::V0, "Joy")));
        assert_eq!(find("relaxed"), Some((Version::V0, "Fun")), "a 1.0 preset finds its 0.x counterpart");
        assert_eq!(find("fun"), Some((Version::V0, "Fun")));
        assert_eq!(find("angry"), None);
        assert_eq!(find("joY"), None, "names are case-sensitive, as in VRM apps");
    }

    /// Values that are not what the spec says, at every place the reader looks.
    fn malformed() -> Vec<Value> {
        let odd =
            [json!(null), json!(3), json!("x"), json!([1]), json!({"a": 1}), json!(-1), json!(1e300), json!(true)];
        let mut docs = Vec::new();
        for v in &odd {
            docs.push(json!({"VRM": v}));
            docs.push(json!({"VRM": {"blendShapeMaster": v}}));
            docs.push(v0(v.clone()));
            docs.push(v0(json!([v])));
            docs.push(v0(json!([{"name": v, "presetName": v, "binds": v, "materialValues": v, "isBinary": v}])));
            docs.push(v0(json!([{"name": "g", "binds": [v, {"mesh": v, "index": v, "weight": v}]}])));
            docs.push(v0(json!([{"name": "g", "binds": [{"mesh": 9, "index": 0}], "materialValues": [v]}])));
            docs.push(json!({"VRMC_vrm": v}));
            docs.push(v1(v.clone()));
            docs.push(v1(json!({"preset": v, "custom": v})));
            docs.push(v1(json!({"preset": {"happy": v, "jolly": {}}, "custom": {"sad": {}, "x": v}})));
            docs.push(v1(json!({"custom": {"x": {"morphTargetBinds": [v, {"node": v, "index": v, "weight": v}],
                "materialColorBinds": v, "textureTransformBinds": v, "isBinary": v}}})));
            docs.push(v1(
                json!({"custom": {"x": {"morphTargetBinds": [{"node": 3, "index": 0}, {"node": 99, "index": 0}]}}}),
            ));
        }
        docs
    }

    #[test]
    fn malformed_extensions_warn_and_never_panic() {
        for extensions in malformed() {
            let mut a = asset(extensions.clone());
            let found = Expressions::read(&a);
            for e in &found.list {
                let _ = (e.terms_on(0), e.terms_on(1), e.app_name());
                assert!(e.morph_binds.iter().all(|b| b.mesh < 2 && b.weight.is_finite()), "{extensions}");
            }
            let registration = Registration::named("new");
            let new = [NewExpression { target: "new", registration: &registration, binds: vec![(0, 7), (1, 3)] }];
            let before = a.json().clone();
            match register(&mut a, &new, true) {
                // An error leaves the document as it was.
                Err(err) => {
                    assert_eq!(*a.json(), before, "{extensions}: {err}");
                    assert!(err.place().is_some() && err.fix().is_some(), "{err}");
                }
                Ok(_) => {
                    let again = Expressions::read(&a);
                    assert!(
                        again.find("new").is_some() || !again.is_vrm(),
                        "{extensions} → {}",
                        a.json()["extensions"]
                    );
                }
            }
        }
        let warned = Expressions::read(&asset(v0(json!([{"name": "g", "binds": [{"mesh": 9, "index": 0}]}]))));
        assert_eq!(warned.warnings[0].place, "/extensions/VRM/blendShapeMaster/blendShapeGroups/0/binds/0");
        let warned =
            Expressions::read(&asset(v1(json!({"custom": {"a/b": {"morphTargetBinds": [{"node": 3, "index": 0}]}}}))));
        assert_eq!(warned.warnings[0].place, "/extensions/VRMC_vrm/expressions/custom/a~1b/morphTargetBinds/0");
    }

    fn registration(name: &str) -> Registration {
        Registration::named(name)
    }

    fn run(a: &mut Asset, reg: &Registration, binds: Vec<(usize, usize)>, replace: bool) -> Result<Registered> {
        register(a, &[NewExpression { target: "t", registration: reg, binds }], replace)
    }

    #[test]
    fn vrm0_registration_appends_one_group_with_a_bind_per_mesh() {
        let mut a =
            asset(v0(json!([{"name": "Joy", "presetName": "joy", "binds": [{"mesh": 0, "index": 1, "weight": 100}]}])));
        let done = run(&mut a, &registration("smirk"), vec![(0, 4), (1, 2)], false).unwrap();
        let pointers: Vec<&str> = done.written.iter().map(|w| w.pointer.as_str()).collect();
        assert_eq!(pointers, ["/extensions/VRM/blendShapeMaster/blendShapeGroups/1"]);
        assert_eq!((done.written[0].version, done.written[0].updated), ("0.x", false));
        let groups = &a.json()["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"];
        assert_eq!(
            groups[1],
            json!({"name": "smirk", "presetName": "unknown", "binds": [{"mesh": 0, "index": 4, "weight": 100}, {"mesh": 1, "index": 2, "weight": 100}], "isBinary": false})
        );
        assert_eq!(groups[0]["binds"][0]["index"], 1, "existing binds are untouched");
        // The same name again: an error without --replace, an update with it.
        let err = run(&mut a, &registration("smirk"), vec![(0, 4)], false).unwrap_err();
        assert!(err.to_string().contains("a VRM 0.x group named `smirk` already exists"), "{err}");
        let mut reg = registration("smirk");
        reg.is_binary = Some(true);
        reg.preset = Some("relaxed".into());
        let done = run(&mut a, &reg, vec![(0, 4)], true).unwrap();
        assert!(done.written[0].updated);
        let groups = a.json()["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"].as_array().unwrap();
        assert_eq!(groups.len(), 2);
        assert_eq!((groups[1]["presetName"].as_str(), groups[1]["isBinary"].as_bool()), (Some("fun"), Some(true)));
        assert_eq!(groups[1]["binds"].as_array().unwrap().len(), 2, "the update keeps the other binds");
    }

    #[test]
    fn vrm0_registration_refuses_taken_presets_and_names_apps_would_merge() {
        let groups = json!([{"name": "Joy", "presetName": "joy", "binds": []}]);
        let mut reg = registration("smile");
        reg.preset = Some("happy".into());
        let err = run(&mut asset(v0(groups.clone())), &reg, vec![(0, 4)], false).unwrap_err();
        assert!(err.to_string().contains("the VRM 0.x preset `joy` already exists"), "{err}");
        assert_eq!(err.place(), Some("/extensions/VRM/blendShapeMaster/blendShapeGroups/0"));
        // A custom group named `happy` would load in three-vrm as the joy group's name.
        let err = run(&mut asset(v0(groups.clone())), &registration("happy"), vec![(0, 4)], false).unwrap_err();
        assert!(err.to_string().contains("a VRM 0.x group that VRM apps know as `happy`"), "{err}");
        let mut reg = registration("wow");
        reg.preset = Some("surprised".into());
        let err = run(&mut asset(v0(groups)), &reg, vec![(0, 4)], false).unwrap_err();
        assert!(err.to_string().contains("VRM 0.x has no preset for `surprised`"), "{err}");
        // A free preset is taken, under either version's name.
        let mut a = asset(v0(json!([])));
        let mut reg = registration("smile");
        reg.preset = Some("happy".into());
        run(&mut a, &reg, vec![(0, 4)], false).unwrap();
        assert_eq!(a.json()["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"][0]["presetName"], "joy");
    }

    #[test]
    fn vrm1_registration_binds_every_node_that_shows_the_mesh() {
        let mut a = asset(v1(json!({"preset": {"happy": {"morphTargetBinds": []}}})));
        let mut reg = registration("smirk");
        reg.override_mouth = Some(Override::Block);
        reg.is_binary = Some(false);
        let done = run(&mut a, &reg, vec![(0, 4)], false).unwrap();
        let pointers: Vec<&str> = done.written.iter().map(|w| w.pointer.as_str()).collect();
        assert_eq!(pointers, ["/extensions/VRMC_vrm/expressions/custom/smirk"]);
        assert_eq!((done.written[0].version, done.written[0].updated), ("1.0", false));
        assert_eq!(
            a.json()["extensions"]["VRMC_vrm"]["expressions"]["custom"]["smirk"],
            json!({"morphTargetBinds": [{"node": 0, "index": 4, "weight": 1.0}, {"node": 2, "index": 4, "weight": 1.0}],
                   "isBinary": false, "overrideMouth": "block"})
        );
        // A preset slot: free is taken, held is refused even with --replace.
        let mut reg = registration("x");
        reg.preset = Some("fun".into());
        run(&mut a, &reg, vec![(1, 0)], false).unwrap();
        assert_eq!(
            a.json()["extensions"]["VRMC_vrm"]["expressions"]["preset"]["relaxed"]["morphTargetBinds"],
            json!([{"node": 1, "index": 0, "weight": 1.0}])
        );
        reg.preset = Some("happy".into());
        let err = run(&mut a, &reg, vec![(1, 0)], true).unwrap_err();
        assert!(err.to_string().contains("the VRM 1.0 preset `happy` already exists"), "{err}");
        assert!(err.fix().unwrap().contains("never overwritten"));
        // The slot this target filled before is its own: --replace updates it.
        reg.preset = Some("relaxed".into());
        reg.is_binary = Some(true);
        assert!(run(&mut a, &reg, vec![(1, 0)], false).is_err());
        run(&mut a, &reg, vec![(1, 0)], true).unwrap();
        assert_eq!(a.json()["extensions"]["VRMC_vrm"]["expressions"]["preset"]["relaxed"]["isBinary"], true);
        // A custom expression cannot take a preset's name.
        let err = run(&mut a, &registration("blink"), vec![(0, 5)], false).unwrap_err();
        assert!(err.to_string().contains("cannot be named like the preset `blink`"), "{err}");
        // A mesh no node shows is not registered, with a warning.
        let mut lonely =
            Asset::new(json!({"asset": {"version": "2.0"}, "meshes": [{}], "extensions": v1(json!({}))})).unwrap();
        let done = run(&mut lonely, &registration("x"), vec![(0, 0)], false).unwrap();
        assert!(done.written.is_empty() && done.warnings[0].message.contains("no node shows"));
    }

    #[test]
    fn a_failing_registration_leaves_the_whole_document_as_it_was() {
        let mut a = asset(json!({
            "VRM": {"blendShapeMaster": {"blendShapeGroups": []}},
            "VRMC_vrm": {"expressions": {"preset": {"happy": {}}}},
        }));
        let before = a.json().clone();
        let (first, mut second) = (registration("one"), registration("two"));
        second.preset = Some("joy".into());
        let new = [
            NewExpression { target: "one", registration: &first, binds: vec![(0, 3)] },
            NewExpression { target: "two", registration: &second, binds: vec![(0, 4)] },
        ];
        // 0.x takes both; 1.0 refuses `happy`, which is taken: nothing is kept.
        let err = register(&mut a, &new, false).unwrap_err();
        assert_eq!(err.place(), Some("/extensions/VRMC_vrm/expressions/preset/happy"));
        assert_eq!(*a.json(), before);
    }

    #[test]
    fn non_vrm_assets_are_left_alone() {
        let mut a = Asset::new(json!({"asset": {"version": "2.0"}, "meshes": [{}], "nodes": [{"mesh": 0}]})).unwrap();
        let before = a.json().clone();
        let mut reg = registration("x");
        assert!(run(&mut a, &reg, vec![(0, 0)], false).unwrap().warnings.is_empty());
        reg.explicit = true;
        let done = run(&mut a, &reg, vec![(0, 0)], false).unwrap();
        assert!(done.warnings[0].message.contains("not a VRM"));
        assert_eq!(*a.json(), before);
    }
}
