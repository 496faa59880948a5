//! Semantic checks of a parsed recipe: what serde cannot say about its shape.
//!
//! [`Recipe::validate`] checks the version; ranges (radius ≥ 0 and finite, box
//! `min` ≤ `max`, non-zero normals, channels 0–3, strengths ≥ 0, falloff scales > 0,
//! curve mixes with a positive sum); non-empty lists (targets, a target's regions,
//! `all_of`/`any_of`, vertex indices, mix terms); names (unique targets and regions,
//! mask labels, reserved words); references (`region: NAME`, mask `of` and `regions`)
//! and cycles of region references. It stops at the first problem, in file order
//! within each section, and reports it at the position of the value at fault (see
//! [`Located`]), with the defined names and a "did you mean" when a name is unknown.
//! Nothing here knows the asset: whether a target name exists in the mesh is checked
//! when the recipe meets the mesh.

use std::collections::HashMap;

use super::error::{did_you_mean, list_names, RecipeError, RecipeErrorKind};
use super::expr::{Expression, NEUTRAL, VRM_PREFIX};
use super::located::{Located, Position};
use super::model::{MaskAttribute, Recipe, RegionSource, TargetEntry, SUPPORTED_VERSION};
use super::selector::{Plane, Selector, Vec3};
use super::settings::{Curve, FalloffOverride};

/// The largest mask texture side a recipe may ask for.
pub const MAX_TEXTURE_SIZE: u32 = 16384;

impl Recipe {
    /// Checks everything about the recipe that does not need the asset; see the module
    /// documentation of `validate.rs` for the list. `source_name` names the recipe in
    /// the error. [`parse_recipe`](super::parse_recipe) calls this; call it again after
    /// building or changing a recipe in code.
    pub fn validate(&self, source_name: &str) -> Result<(), RecipeError> {
        let checker = Checker { recipe: self, source: source_name };
        checker.version()?;
        checker.meshes()?;
        checker.defaults()?;
        checker.region_defs()?;
        checker.cycles()?;
        checker.targets()?;
        for (i, split) in self.splits.iter().enumerate() {
            split.validate(i, source_name)?;
        }
        checker.masks()
    }
}

struct Checker<'a> {
    recipe: &'a Recipe,
    source: &'a str,
}

type Checked = Result<(), RecipeError>;

/// Finite, and within what the 32-bit floats of a glTF can hold: the numbers a recipe
/// gives become `f32` (a strength of 1e39 would be infinite, and every delta it scales
/// NaN), so larger ones are refused where they are written.
trait FitsF32 {
    fn fits_f32(&self) -> bool;
}

impl FitsF32 for f64 {
    fn fits_f32(&self) -> bool {
        self.is_finite() && self.abs() <= f64::from(f32::MAX)
    }
}

impl FitsF32 for f32 {
    fn fits_f32(&self) -> bool {
        self.is_finite()
    }
}

fn finite3(v: &Vec3) -> bool {
    v.iter().all(|c| c.fits_f32())
}

fn format3(v: &Vec3) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

impl Checker<'_> {
    fn fail(
        &self,
        kind: RecipeErrorKind,
        position: Option<Position>,
        message: impl Into<String>,
        hint: impl Into<String>,
    ) -> Checked {
        Err(RecipeError::new(kind, self.source, position, message).with_hint(hint))
    }

    fn version(&self) -> Checked {
        let version = &self.recipe.version;
        if version.value == SUPPORTED_VERSION {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Version,
            version.position,
            format!("unsupported recipe version {}", version.value),
            format!("this morphmix reads `version: {SUPPORTED_VERSION}`"),
        )
    }

    fn meshes(&self) -> Checked {
        match &self.recipe.mesh {
            Some(m) if m.value.meshes.is_empty() => self.fail(
                RecipeErrorKind::Value,
                m.position,
                "`mesh: []` names no mesh",
                "name a mesh or several (`mesh: [Head, Teeth]`), or leave `mesh` out for every mesh \
                 that has the targets",
            ),
            _ => Ok(()),
        }
    }

    fn defaults(&self) -> Checked {
        let defaults = &self.recipe.defaults;
        self.strength(&defaults.strength, "defaults")?;
        self.falloff(&defaults.falloff, "defaults")
    }

    fn strength(&self, strength: &Located<f64>, context: &str) -> Checked {
        if strength.fits_f32() && strength.value >= 0.0 {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Value,
            strength.position,
            format!("{context}: strength {} is not allowed", strength.value),
            "a strength is a number ≥ 0 (1 = all the way to the target, above 1 exaggerates)",
        )
    }

    fn falloff(&self, falloff: &FalloffOverride, context: &str) -> Checked {
        if let Some(scale) = &falloff.scale {
            if !(scale.fits_f32() && scale.value > 0.0) {
                return self.fail(
                    RecipeErrorKind::Value,
                    scale.position,
                    format!("{context}: falloff scale {} is not allowed", scale.value),
                    "the scale multiplies the number of rings: a number > 0 (1 = as computed)",
                );
            }
        }
        if let Some(gamma) = &falloff.gamma {
            if !(gamma.fits_f32() && gamma.value >= 0.0) {
                return self.fail(
                    RecipeErrorKind::Value,
                    gamma.position,
                    format!("{context}: falloff gamma {} is not allowed", gamma.value),
                    "gamma weighs the smoothness of `refine: smooth`: a number ≥ 0 (default 3, 0 = no smoothing)",
                );
            }
        }
        if let Some(reach) = &falloff.max_reach {
            if !(reach.value().fits_f32() && reach.value() >= 0.0) {
                return self.fail(
                    RecipeErrorKind::Value,
                    reach.position,
                    format!("{context}: falloff max_reach {} is not allowed", reach.value()),
                    "max_reach caps how far the falloff reaches: a length ≥ 0 in model units, \
                     or `{relative: f}` with f ≥ 0 for a fraction of the diameter",
                );
            }
        }
        if let Some(Located { value: Curve::Mix(mix), position }) = &falloff.curve {
            let raw = mix.raw();
            let sum: f64 = raw.iter().sum();
            if raw.iter().any(|c| !c.fits_f32() || *c < 0.0) || !(sum > 0.0 && sum.fits_f32()) {
                return self.fail(
                    RecipeErrorKind::Value,
                    *position,
                    format!("{context}: the curve mix needs coefficients ≥ 0 that are not all 0"),
                    "e.g. `curve: {linear: 0.25, sine: 0.75}`",
                );
            }
        }
        Ok(())
    }

    fn region_defs(&self) -> Checked {
        let mut seen: HashMap<&str, Option<Position>> = HashMap::new();
        for def in self.recipe.regions.iter() {
            let name = &def.name;
            if name.trim().is_empty() {
                return self.fail(
                    RecipeErrorKind::Value,
                    name.position,
                    "a region with an empty name",
                    "give the region a name that targets can refer to",
                );
            }
            if let Some(first) = seen.insert(name.as_str(), name.position) {
                return self.fail(
                    RecipeErrorKind::Reference,
                    name.position,
                    format!("region `{}` is defined twice{}", name.value, at(first)),
                    "rename one of them",
                );
            }
            self.selector(&def.selector, &format!("region `{}`", name.value))?;
        }
        Ok(())
    }

    /// Rejects `region:` references that lead back to where they started.
    fn cycles(&self) -> Checked {
        let defs = &self.recipe.regions.0;
        let index: HashMap<&str, usize> = defs.iter().enumerate().map(|(i, def)| (def.name.as_str(), i)).collect();
        let refs: Vec<Vec<&Located<String>>> = defs.iter().map(|def| def.selector.region_refs()).collect();
        #[derive(Clone, Copy, PartialEq)]
        enum State {
            New,
            OnPath,
            Done,
        }
        let mut state = vec![State::New; defs.len()];
        // Iterative depth-first search: a long chain of references must not overflow
        // the stack. Each frame is (region, next reference to follow).
        for start in 0..defs.len() {
            if state[start] != State::New {
                continue;
            }
            let mut path: Vec<(usize, usize)> = vec![(start, 0)];
            state[start] = State::OnPath;
            while let Some(frame) = path.last_mut() {
                let (region, next) = *frame;
                let Some(reference) = refs[region].get(next) else {
                    state[region] = State::Done;
                    path.pop();
                    continue;
                };
                frame.1 += 1;
                // Undefined names were reported by `region_defs`.
                let Some(&target) = index.get(reference.as_str()) else {
                    continue;
                };
                match state[target] {
                    State::New => {
                        state[target] = State::OnPath;
                        path.push((target, 0));
                    }
                    State::OnPath => {
                        let from = path.iter().position(|(r, _)| *r == target).unwrap_or(0);
                        let mut names: Vec<&str> = path[from..].iter().map(|(r, _)| defs[*r].name.as_str()).collect();
                        names.push(defs[target].name.as_str());
                        return self.fail(
                            RecipeErrorKind::Reference,
                            reference.position,
                            format!("region `{}` includes itself: {}", defs[target].name.value, names.join(" → ")),
                            "a region cannot contain itself; remove one of these `region:` \
                             references",
                        );
                    }
                    State::Done => {}
                }
            }
        }
        Ok(())
    }

    fn unknown_region(&self, name: &Located<String>, context: &str) -> Checked {
        let defined = &self.recipe.regions;
        let hint = if defined.is_empty() {
            format!(
                "the recipe defines no regions: add `{}:` under `regions:`, or write the \
                 selector in place of the name",
                name.value
            )
        } else {
            let list = format!("defined regions: {}", list_names(defined.names()));
            match did_you_mean(name, defined.names()) {
                Some(suggestion) => format!("{suggestion} ({list})"),
                None => list,
            }
        };
        self.fail(
            RecipeErrorKind::Reference,
            name.position,
            format!("{context}: unknown region `{}`", name.value),
            hint,
        )
    }

    fn selector(&self, selector: &Selector, context: &str) -> Checked {
        let kind = selector.kind();
        let value = |position, message: String, hint: &str| {
            self.fail(RecipeErrorKind::Value, position, format!("{context}: {message}"), hint)
        };
        match selector {
            Selector::Vertices(vertices) => {
                if vertices.count() == 0 {
                    return value(
                        vertices.position,
                        "`vertices` lists no vertex".into(),
                        "list the indices, e.g. `vertices: {primitive: 0, indices: [12, 13]}`",
                    );
                }
            }
            Selector::Sphere(sphere) => {
                self.point(&sphere.center, context, "sphere center")?;
                let r = &sphere.radius;
                if !(r.fits_f32() && r.value >= 0.0) {
                    return value(
                        r.position,
                        format!("sphere radius {} is not allowed", r.value),
                        "a radius is a finite number ≥ 0, in the units of the mesh",
                    );
                }
            }
            Selector::Box(aabb) => {
                self.point(&aabb.min, context, "box min")?;
                self.point(&aabb.max, context, "box max")?;
                if let Some(axis) = (0..3).find(|&a| aabb.min[a] > aabb.max[a]) {
                    return value(
                        aabb.min.position,
                        format!(
                            "box min {} exceeds max {} in {}",
                            format3(&aabb.min),
                            format3(&aabb.max),
                            ["x", "y", "z"][axis]
                        ),
                        "`min` holds the lowest x, y and z, `max` the highest: swap the numbers",
                    );
                }
            }
            Selector::HalfSpace(half) => {
                self.plane(&half.point, &half.normal, context, kind)?;
            }
            Selector::Attribute(attribute) => {
                let name = &attribute.name;
                let is_color =
                    name.strip_prefix("COLOR_").is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
                if !is_color && !name.starts_with('_') {
                    return value(
                        name.position,
                        format!("`{}` is not a vertex attribute a mask can be painted in", name.value),
                        "use `COLOR_n` or a custom attribute, whose name starts with `_`",
                    );
                }
                self.channel(&attribute.channel, context)?;
                self.threshold(&attribute.threshold, context)?;
            }
            Selector::Texture(texture) => {
                if texture.path.trim().is_empty() {
                    return value(
                        texture.path.position,
                        "empty texture path".into(),
                        "give the PNG's path, relative to the recipe",
                    );
                }
                self.channel(&texture.channel, context)?;
                self.threshold(&texture.threshold, context)?;
            }
            Selector::Joint(joint) => {
                if joint.name.trim().is_empty() {
                    return value(joint.name.position, "empty joint name".into(), "give the joint node's name");
                }
                let w = &joint.min_weight;
                if !(w.fits_f32() && (0.0..=1.0).contains(&w.value)) {
                    return value(
                        w.position,
                        format!("min_weight {} is not allowed", w.value),
                        "skin weights are between 0 and 1",
                    );
                }
            }
            Selector::Material(material) => {
                if matches!(&material.value, super::expr::NameOrIndex::Name(n) if n.trim().is_empty()) {
                    return value(material.position, "empty material name".into(), "give the material's name or index");
                }
            }
            Selector::Moving(moving) => {
                self.expression(&moving.target, context, "moving target")?;
                let bound = match (&moving.min, &moving.min_relative) {
                    (Some(bound), None) | (None, Some(bound)) => bound,
                    (Some(_), Some(second)) => {
                        return value(
                            second.position,
                            "`moving` has both `min` and `min_relative`".into(),
                            "keep one: `min` in model units, or `min_relative` as a fraction of D",
                        )
                    }
                    (None, None) => {
                        return value(
                            moving.target.position,
                            "`moving` needs a bound".into(),
                            "add `min_relative: 0.01` (1 % of the mesh's diameter) or `min: \
                             <model units>`",
                        )
                    }
                };
                if !(bound.fits_f32() && bound.value >= 0.0) {
                    return value(
                        bound.position,
                        format!("moving bound {} is not allowed", bound.value),
                        "the bound is a distance: a finite number ≥ 0",
                    );
                }
            }
            Selector::AllOf(list) | Selector::AnyOf(list) => {
                if list.is_empty() {
                    return value(
                        list.position,
                        format!("`{kind}` lists no selector"),
                        "list at least one selector, e.g. `[{region: mouth}]`",
                    );
                }
            }
            Selector::Region(name) => {
                if self.recipe.regions.get(name).is_none() {
                    return self.unknown_region(name, context);
                }
            }
            Selector::Mirror(mirror) => {
                let Plane { point, normal } = &mirror.plane;
                self.plane(point, normal, context, "mirror plane")?;
            }
            Selector::Preset(name) => {
                let presets = crate::face::PRESET_NAMES;
                if !presets.contains(&name.as_str()) {
                    let list = format!("presets: {}", list_names(presets.iter().copied()));
                    let hint = match did_you_mean(name, presets.iter().copied()) {
                        Some(suggestion) => format!("{suggestion} ({list})"),
                        None => list,
                    };
                    return self.fail(
                        RecipeErrorKind::Reference,
                        name.position,
                        format!("{context}: unknown preset `{}`", name.value),
                        hint,
                    );
                }
            }
            Selector::Not(_) | Selector::Grow(_) | Selector::Shrink(_) => {}
        }
        for child in selector.children() {
            self.selector(child, context)?;
        }
        Ok(())
    }

    fn point(&self, point: &Located<Vec3>, context: &str, what: &str) -> Checked {
        if finite3(point) {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Value,
            point.position,
            format!("{context}: {what} {} is not a point", format3(point)),
            "write three finite numbers [x, y, z]",
        )
    }

    fn plane(&self, point: &Located<Vec3>, normal: &Located<Vec3>, context: &str, what: &str) -> Checked {
        self.point(point, context, &format!("{what} point"))?;
        let length_squared: f64 = normal.iter().map(|c| c * c).sum();
        if finite3(normal) && length_squared > 0.0 {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Value,
            normal.position,
            format!("{context}: {what} normal {} has no direction", format3(normal)),
            "the normal points to the selected side, e.g. [1, 0, 0] for +x (the character's left)",
        )
    }

    fn channel(&self, channel: &Located<u8>, context: &str) -> Checked {
        if channel.value <= 3 {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Value,
            channel.position,
            format!("{context}: channel {} does not exist", channel.value),
            "channels are 0–3: R, G, B, A",
        )
    }

    fn threshold(&self, threshold: &Located<f64>, context: &str) -> Checked {
        if threshold.fits_f32() {
            return Ok(());
        }
        self.fail(
            RecipeErrorKind::Value,
            threshold.position,
            format!("{context}: threshold {} is not a number", threshold.value),
            "values are read as 0–1: e.g. `threshold: 0.5`",
        )
    }

    fn expression(&self, expression: &Located<Expression>, context: &str, field: &str) -> Checked {
        let Expression::Mix(terms) = &expression.value else {
            return Ok(());
        };
        if terms.is_empty() {
            return self.fail(
                RecipeErrorKind::Value,
                expression.position,
                format!("{context}: `{field}` is a mix of no targets"),
                "name at least one target and its weight, e.g. `{jawOpen: 1}`, or write `neutral`",
            );
        }
        if let Some(term) = terms.iter().find(|t| !t.weight.fits_f32()) {
            return self.fail(
                RecipeErrorKind::Value,
                expression.position,
                format!("{context}: `{field}` gives `{}` the weight {}", term.target, term.weight),
                "weights are finite numbers",
            );
        }
        Ok(())
    }

    fn targets(&self) -> Checked {
        let targets = &self.recipe.targets;
        if targets.is_empty() && self.recipe.splits.is_empty() {
            return self.fail(
                RecipeErrorKind::Value,
                targets.position,
                "the recipe has no targets",
                "add an entry under `targets:` with a `name` and its `regions`",
            );
        }
        let mut seen: HashMap<&str, Option<Position>> = HashMap::new();
        for target in targets.iter() {
            let name = &target.name;
            if name.trim().is_empty() || name.value == NEUTRAL || name.starts_with('#') || name.starts_with(VRM_PREFIX)
            {
                return self.fail(
                    RecipeErrorKind::Value,
                    name.position,
                    format!("`{}` cannot name a new target", name.value),
                    "`neutral`, names starting with `#` or `vrm:` and empty names mean something \
                     else in expressions: choose another name",
                );
            }
            if let Some(first) = seen.insert(name.as_str(), name.position) {
                return self.fail(
                    RecipeErrorKind::Reference,
                    name.position,
                    format!("target `{}` is defined twice{}", name.value, at(first)),
                    "give each new target its own name",
                );
            }
            self.target(target)?;
        }
        self.vrm_registrations()
    }

    /// The `vrm:` options: names that are not empty, presets that VRM has, and no two
    /// targets registered under one expression name or one preset.
    fn vrm_registrations(&self) -> Checked {
        let mut names: HashMap<String, Option<Position>> = HashMap::new();
        let mut presets: HashMap<&str, Option<Position>> = HashMap::new();
        let default = super::vrm::VrmOptions::default();
        for target in self.recipe.targets.iter() {
            let context = format!("target `{}`", target.name.value);
            let Some(options) = target.vrm.as_ref().map_or(Some(&default), |v| v.value.options()) else {
                continue;
            };
            let (name, position) = match &options.name {
                Some(n) => (n.value.clone(), n.position),
                None => (target.name.value.clone(), target.name.position),
            };
            if name.trim().is_empty() {
                return self.fail(
                    RecipeErrorKind::Value,
                    position,
                    format!("{context}: an empty VRM expression name"),
                    "leave `name` out to use the target's name",
                );
            }
            if let Some(preset) = &options.preset {
                // One slot whichever version's name the recipe uses (`joy` is `happy`).
                let Some(slot) = crate::vrm::v0_to_v1(preset)
                    .or_else(|| crate::vrm::PRESETS_V1.iter().copied().find(|p| *p == preset.as_str()))
                else {
                    let presets = crate::vrm::preset_names();
                    let list = format!("VRM presets: {}", list_names(presets.iter().copied()));
                    let hint = match did_you_mean(preset, presets.iter().copied()) {
                        Some(suggestion) => format!("{suggestion} ({list})"),
                        None => list,
                    };
                    return self.fail(
                        RecipeErrorKind::Value,
                        preset.position,
                        format!("{context}: `{}` is not a VRM preset", preset.value),
                        hint,
                    );
                };
                if let Some(first) = presets.insert(slot, preset.position) {
                    return self.fail(
                        RecipeErrorKind::Reference,
                        preset.position,
                        format!("{context}: the VRM preset `{slot}` is given twice{}", at(first)),
                        "a preset belongs to one expression: leave `preset` out of one of them",
                    );
                }
            }
            if let Some(first) = names.insert(name.clone(), position) {
                return self.fail(
                    RecipeErrorKind::Reference,
                    position,
                    format!("{context}: VRM expression `{name}` is registered twice{}", at(first)),
                    "give one of them `vrm: { name: … }`, or `vrm: false`",
                );
            }
        }
        Ok(())
    }

    fn target(&self, target: &TargetEntry) -> Checked {
        let context = format!("target `{}`", target.name.value);
        self.expression(&target.base, &context, "base")?;
        if target.regions.is_empty() {
            return self.fail(
                RecipeErrorKind::Value,
                target.regions.position,
                format!("{context} has no regions"),
                "add one: `regions: [{region: NAME, target: EXPRESSION}]`",
            );
        }
        let mut labels: HashMap<String, Option<Position>> = HashMap::new();
        for (i, region_use) in target.regions.iter().enumerate() {
            let label = region_use.label(i).into_owned();
            let use_context = format!("{context}, region `{label}`");
            match &region_use.region.value {
                RegionSource::Named(name) => {
                    let name = Located::at(name.clone(), region_use.region.position);
                    if self.recipe.regions.get(&name).is_none() {
                        return self.unknown_region(&name, &context);
                    }
                }
                RegionSource::Inline(selector) => self.selector(selector, &use_context)?,
            }
            self.expression(&region_use.target, &use_context, "target")?;
            if let Some(strength) = &region_use.strength {
                self.strength(strength, &use_context)?;
            }
            self.falloff(&region_use.falloff, &use_context)?;
            let position = region_use.name.as_ref().map_or(region_use.region.position, |n| n.position);
            if label.trim().is_empty() {
                return self.fail(
                    RecipeErrorKind::Value,
                    position,
                    format!("{context}: a region with an empty `name`"),
                    "masks refer to regions by name: give it one",
                );
            }
            if let Some(first) = labels.insert(label.clone(), position) {
                return self.fail(
                    RecipeErrorKind::Reference,
                    position,
                    format!("{context} uses region `{label}` twice{}", at(first)),
                    "masks refer to a target's regions by name: give one of them `name: …`",
                );
            }
        }
        Ok(())
    }

    fn masks(&self) -> Checked {
        // The first target of each name, as `Recipe::target` finds it, without a walk
        // over the targets per mask.
        let mut targets: HashMap<&str, &TargetEntry> = HashMap::new();
        if !self.recipe.masks.is_empty() {
            for target in self.recipe.targets.iter() {
                targets.entry(target.name.as_str()).or_insert(target);
            }
        }
        for mask in &self.recipe.masks {
            let of = &mask.of;
            let Some(&target) = targets.get(of.as_str()) else {
                let names = || self.recipe.targets.iter().map(|t| t.name.as_str());
                let list = format!("recipe targets: {}", list_names(names()));
                let hint = match did_you_mean(of, names()) {
                    Some(suggestion) => format!("{suggestion} ({list})"),
                    None => list,
                };
                return self.fail(
                    RecipeErrorKind::Reference,
                    of.position,
                    format!("mask of unknown target `{}`", of.value),
                    hint,
                );
            };
            let context = format!("mask of `{}`", of.value);
            let labels: Vec<String> = target.regions.iter().enumerate().map(|(i, u)| u.label(i).into_owned()).collect();
            let mut count = labels.len();
            if let Some(regions) = &mask.regions {
                if regions.is_empty() {
                    return self.fail(
                        RecipeErrorKind::Value,
                        of.position,
                        format!("{context} lists no regions"),
                        "remove `regions:` to export all of the target's regions",
                    );
                }
                for (i, region) in regions.iter().enumerate() {
                    if !labels.contains(&region.value) {
                        let list =
                            format!("regions of `{}`: {}", of.value, list_names(labels.iter().map(String::as_str)));
                        let hint = match did_you_mean(region, labels.iter().map(String::as_str)) {
                            Some(suggestion) => format!("{suggestion} ({list})"),
                            None => list,
                        };
                        return self.fail(
                            RecipeErrorKind::Reference,
                            region.position,
                            format!("{context}: target `{}` has no region `{}`", of.value, region.value),
                            hint,
                        );
                    }
                    if regions[..i].iter().any(|r| r.value == region.value) {
                        return self.fail(
                            RecipeErrorKind::Reference,
                            region.position,
                            format!("{context} lists region `{}` twice", region.value),
                            "list each region once",
                        );
                    }
                }
                count = regions.len();
            }
            self.mask_outputs(mask, &context, count)?;
        }
        Ok(())
    }

    fn mask_outputs(&self, mask: &super::model::Mask, context: &str, count: usize) -> Checked {
        let of = mask.of.position;
        let texture_only = [
            ("size", mask.size.is_some()),
            ("bits", mask.bits.is_some()),
            ("uv", mask.uv.is_some()),
            ("gutter", mask.gutter.is_some()),
            ("embed", mask.embed),
        ];
        match &mask.texture {
            None => {
                if mask.attribute.is_none() {
                    return self.fail(
                        RecipeErrorKind::Value,
                        of,
                        format!("{context} writes nothing"),
                        "add `attribute: float` (or u8, u16, COLOR) and/or `texture: PATH.png`",
                    );
                }
                if let Some((field, _)) = texture_only.iter().find(|(_, set)| *set) {
                    return self.fail(
                        RecipeErrorKind::Value,
                        of,
                        format!("{context}: `{field}` applies to textures only"),
                        format!("add `texture: PATH.png`, or remove `{field}`"),
                    );
                }
            }
            Some(path) => {
                if path.trim().is_empty() {
                    return self.fail(
                        RecipeErrorKind::Value,
                        path.position,
                        format!("{context}: empty texture path"),
                        "give the PNG's path, relative to the output asset",
                    );
                }
                if count > 4 {
                    return self.fail(
                        RecipeErrorKind::Value,
                        path.position,
                        format!("{context}: a texture holds four regions (RGBA), this mask has {count}"),
                        "list at most four under `regions:`, or write another mask for the rest",
                    );
                }
                if let Some(size) = &mask.size {
                    if !(1..=MAX_TEXTURE_SIZE).contains(&size.value) {
                        return self.fail(
                            RecipeErrorKind::Value,
                            size.position,
                            format!("{context}: texture size {} is not allowed", size.value),
                            format!("the side is 1 to {MAX_TEXTURE_SIZE} pixels, e.g. 1024"),
                        );
                    }
                }
            }
        }
        if mask.attribute == Some(MaskAttribute::Color) && count > 4 {
            return self.fail(
                RecipeErrorKind::Value,
                of,
                format!("{context}: a COLOR attribute holds four regions (RGBA), this mask has {count}"),
                "list at most four under `regions:`, or use `attribute: float`",
            );
        }
        Ok(())
    }
}

/// ` (first at 3:5)`, or nothing when the first position is unknown.
fn at(first: Option<Position>) -> String {
    first.map(|p| format!(" (first at {p})")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recipe::{parse_recipe, Format, RegionDef};

    /// A recipe whose `regions:` and `targets:` are `regions` and `targets`, indented
    /// by the caller; line 3 is the first line of `regions`.
    fn recipe(regions: &str, targets: &str) -> String {
        format!("version: 1\nregions:\n{regions}targets:\n{targets}")
    }

    const MOUTH: &str = "  mouth: { sphere: { center: [0, -0.04, 0.09], radius: 0.035 } }\n";
    const USE_MOUTH: &str = "  - { name: scream, regions: [ { region: mouth, target: disgust } ] }\n";

    #[test]
    fn semantic_errors_name_the_position_and_the_fix() {
        use RecipeErrorKind::*;
        let cases: Vec<(String, RecipeErrorKind, &str)> = vec![
            (
                recipe(MOUTH, "  - { name: a, regions: [ { region: mouht, target: x } ] }\n"),
                Reference,
                "recipe.yaml:5:37: target `a`: unknown region `mouht` — did you mean `mouth`? \
                 (defined regions: `mouth`)",
            ),
            (
                recipe(
                    &format!(
                        "{MOUTH}  brows: {{ region: mouth }}\n  \
                         left: {{ any_of: [{{region: brows}}, {{region: nose}}] }}\n"
                    ),
                    USE_MOUTH,
                ),
                Reference,
                "recipe.yaml:5:46: region `left`: unknown region `nose` — defined regions: \
                 `mouth`, `brows`, `left`",
            ),
            (
                "version: 1\ntargets:\n  - { name: a, regions: [ { region: r, target: x } ] }\n".into(),
                Reference,
                "recipe.yaml:3:37: target `a`: unknown region `r` — the recipe defines no \
                 regions: add `r:` under `regions:`, or write the selector in place of the name",
            ),
            (
                recipe(MOUTH, "  - name: scream\n    base: yawn\n    regions: []\n"),
                Value,
                "recipe.yaml:7:14: target `scream` has no regions — add one: `regions: [{region: \
                 NAME, target: EXPRESSION}]`",
            ),
            (
                recipe("  r: { sphere: { center: [0, 0, 0], radius: -0.05 } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:45: region `r`: sphere radius -0.05 is not allowed — a radius is \
                 a finite number ≥ 0, in the units of the mesh",
            ),
            (
                // YAML's own reader refuses non-finite numbers; code can still build them.
                recipe("  r: { sphere: { center: [0, 0, 0], radius: .nan } }\n", USE_MOUTH),
                Shape,
                "recipe.yaml:3:45: value `.nan` is not a finite number",
            ),
            (
                recipe("  r: { box: { min: [0, 1, 0], max: [1, 0, 1] } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:20: region `r`: box min [0, 1, 0] exceeds max [1, 0, 1] in y — \
                 `min` holds the lowest x, y and z, `max` the highest: swap the numbers",
            ),
            (
                recipe("  r: { half_space: { point: [0, 0, 0], normal: [0, 0, 0] } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:48: region `r`: half_space normal [0, 0, 0] has no direction — \
                 the normal points to the selected side, e.g. [1, 0, 0] for +x (the character's \
                 left)",
            ),
            (
                recipe(MOUTH, "  - name: a\n    regions:\n      - { region: mouth, target: {} }\n"),
                Value,
                "recipe.yaml:7:34: target `a`, region `mouth`: `target` is a mix of no targets — \
                 name at least one target and its weight, e.g. `{jawOpen: 1}`, or write `neutral`",
            ),
            (
                recipe(MOUTH, "  - name: a\n    regions:\n      - { region: mouth, target: x, strength: -1 }\n"),
                Value,
                "recipe.yaml:7:47: target `a`, region `mouth`: strength -1 is not allowed — a \
                 strength is a number ≥ 0 (1 = all the way to the target, above 1 exaggerates)",
            ),
            (
                recipe(MOUTH, &format!("{USE_MOUTH}{USE_MOUTH}")),
                Reference,
                "recipe.yaml:6:13: target `scream` is defined twice (first at 5:13) — give each \
                 new target its own name",
            ),
            (
                recipe(
                    "  a: { any_of: [ { region: b }, { sphere: { center: [0, 0, 0], radius: 1 } } ] }\n\
                     \x20 b: { grow: { of: { region: c }, rings: 1 } }\n\
                     \x20 c: { not: { region: a } }\n",
                    USE_MOUTH,
                ),
                Reference,
                "recipe.yaml:5:23: region `a` includes itself: a → b → c → a — a region cannot \
                 contain itself; remove one of these `region:` references",
            ),
            (
                recipe("  self: { mirror: { of: { region: self } } }\n", USE_MOUTH),
                Reference,
                "recipe.yaml:3:35: region `self` includes itself: self → self — a region cannot \
                 contain itself; remove one of these `region:` references",
            ),
            (
                format!("{}masks:\n  - {{ of: scraem, attribute: float }}\n", recipe(MOUTH, USE_MOUTH)),
                Reference,
                "recipe.yaml:7:11: mask of unknown target `scraem` — did you mean `scream`? \
                 (recipe targets: `scream`)",
            ),
            (
                format!("{}masks:\n  - {{ of: scream, regions: [moth], texture: m.png }}\n", recipe(MOUTH, USE_MOUTH)),
                Reference,
                "recipe.yaml:7:29: mask of `scream`: target `scream` has no region `moth` — did \
                 you mean `mouth`? (regions of `scream`: `mouth`)",
            ),
            (
                format!("{}masks:\n  - {{ of: scream }}\n", recipe(MOUTH, USE_MOUTH)),
                Value,
                "recipe.yaml:7:11: mask of `scream` writes nothing — add `attribute: float` (or \
                 u8, u16, COLOR) and/or `texture: PATH.png`",
            ),
            (
                format!("{}masks:\n  - {{ of: scream, attribute: u8, bits: 16 }}\n", recipe(MOUTH, USE_MOUTH)),
                Value,
                "recipe.yaml:7:11: mask of `scream`: `bits` applies to textures only — add \
                 `texture: PATH.png`, or remove `bits`",
            ),
            (
                recipe("  r: { attribute: { name: COLOR0, channel: 1 } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:27: region `r`: `COLOR0` is not a vertex attribute a mask can be \
                 painted in — use `COLOR_n` or a custom attribute, whose name starts with `_`",
            ),
            (
                recipe("  r: { texture: { path: m.png, channel: 4 } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:41: region `r`: channel 4 does not exist — channels are 0–3: R, \
                 G, B, A",
            ),
            (
                recipe("  r: { moving: { target: jawOpen } }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:26: region `r`: `moving` needs a bound — add `min_relative: 0.01` \
                 (1 % of the mesh's diameter) or `min: <model units>`",
            ),
            (
                recipe("  r: { all_of: [] }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:16: region `r`: `all_of` lists no selector — list at least one \
                 selector, e.g. `[{region: mouth}]`",
            ),
            (
                recipe("  r: { vertices: [] }\n", USE_MOUTH),
                Value,
                "recipe.yaml:3:18: region `r`: `vertices` lists no vertex — list the indices, \
                 e.g. `vertices: {primitive: 0, indices: [12, 13]}`",
            ),
            (
                recipe(MOUTH, "  - { name: neutral, regions: [ { region: mouth, target: x } ] }\n"),
                Value,
                "recipe.yaml:5:13: `neutral` cannot name a new target — `neutral`, names \
                 starting with `#` or `vrm:` and empty names mean something else in expressions: \
                 choose another name",
            ),
            (
                recipe(MOUTH, "  - { name: 'vrm:Joy', regions: [ { region: mouth, target: x } ] }\n"),
                Value,
                "recipe.yaml:5:13: `vrm:Joy` cannot name a new target — `neutral`, names \
                 starting with `#` or `vrm:` and empty names mean something else in expressions: \
                 choose another name",
            ),
            (
                recipe(MOUTH, "  - { name: a, regions: [ { region: mouth, target: x } ], vrm: { preset: hapy } }\n"),
                Value,
                "recipe.yaml:5:74: target `a`: `hapy` is not a VRM preset — did you mean `happy`? (VRM \
                 presets: `happy`, `angry`, `sad`, `relaxed`, `surprised`, `aa`, `ih`, `ou`, `ee`, `oh`, \
                 `blink`, `blinkLeft`, `blinkRight`, `lookUp`, `lookDown`, `lookLeft`, `lookRight`, \
                 `neutral`, `a`, `i`, `u`, `e`, `o`, `joy`, `sorrow`, `fun`, `lookup`, `lookdown`, \
                 `lookleft`, `lookright`, `blink_l`, `blink_r`)",
            ),
            (
                recipe(
                    MOUTH,
                    "  - { name: a, regions: [ { region: mouth, target: x } ], vrm: { preset: joy } }\n\
                     \x20 - { name: b, regions: [ { region: mouth, target: x } ], vrm: { preset: happy } }\n",
                ),
                Reference,
                "recipe.yaml:6:74: target `b`: the VRM preset `happy` is given twice (first at 5:74) — \
                 a preset belongs to one expression: leave `preset` out of one of them",
            ),
            (
                recipe(
                    MOUTH,
                    "  - { name: a, regions: [ { region: mouth, target: x } ] }\n\
                     \x20 - { name: b, regions: [ { region: mouth, target: x } ], vrm: { name: a } }\n",
                ),
                Reference,
                "recipe.yaml:6:72: target `b`: VRM expression `a` is registered twice (first at 5:13) — \
                 give one of them `vrm: { name: … }`, or `vrm: false`",
            ),
            (
                recipe(MOUTH, "  - { name: a, regions: [ { region: mouth, target: x } ], vrm: { name: '' } }\n"),
                Value,
                "recipe.yaml:5:72: target `a`: an empty VRM expression name — leave `name` out to use \
                 the target's name",
            ),
            (
                recipe(
                    MOUTH,
                    "  - name: a\n    regions:\n      - { region: mouth, target: x }\n\
                     \x20     - { region: mouth, target: y }\n",
                ),
                Reference,
                "recipe.yaml:8:19: target `a` uses region `mouth` twice (first at 7:19) — masks \
                 refer to a target's regions by name: give one of them `name: …`",
            ),
            (
                format!("defaults:\n  falloff: {{ scale: 0, curve: {{ linear: 0 }} }}\n{}", recipe(MOUTH, USE_MOUTH)),
                Value,
                "recipe.yaml:2:21: defaults: falloff scale 0 is not allowed — the scale \
                 multiplies the number of rings: a number > 0 (1 = as computed)",
            ),
            (
                format!("defaults:\n  falloff: {{ refine: smooth, gamma: -1 }}\n{}", recipe(MOUTH, USE_MOUTH)),
                Value,
                "recipe.yaml:2:37: defaults: falloff gamma -1 is not allowed — gamma weighs the \
                 smoothness of `refine: smooth`: a number ≥ 0 (default 3, 0 = no smoothing)",
            ),
            (
                format!("defaults:\n  falloff: {{ curve: {{ linear: 0 }} }}\n{}", recipe(MOUTH, USE_MOUTH)),
                Value,
                "recipe.yaml:2:21: defaults: the curve mix needs coefficients ≥ 0 that are not \
                 all 0 — e.g. `curve: {linear: 0.25, sine: 0.75}`",
            ),
            (
                "version: 1\ntargets: []\n".into(),
                Value,
                "recipe.yaml:2:10: the recipe has no targets — add an entry under `targets:` \
                 with a `name` and its `regions`",
            ),
        ];
        let mut wrong = Vec::new();
        for (text, kind, expected) in &cases {
            match parse_recipe(text, Format::Yaml, "recipe.yaml") {
                Err(err) if err.to_string() == *expected && err.kind() == *kind => {}
                other => wrong.push(format!("{text}\n  expected {kind:?} {expected}\n  got {other:?}")),
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
    }

    #[test]
    fn json_semantic_errors_have_positions_too() {
        let json = r#"{
  "version": 1,
  "regions": { "mouth": { "sphere": { "center": [0, 0, 0], "radius": 1 } } },
  "targets": [
    { "name": "a", "regions": [ { "region": "mouht", "target": "x" } ] }
  ]
}"#;
        let err = parse_recipe(json, Format::Json, "recipe.json").unwrap_err();
        assert_eq!(
            err.to_string(),
            "recipe.json:5:45: target `a`: unknown region `mouht` — did you mean `mouth`? \
             (defined regions: `mouth`)"
        );
    }

    /// YAML refuses duplicate keys itself; JSON leaves them to validation, without
    /// positions (the YAML re-reading that gives JSON its positions refuses them too).
    #[test]
    fn json_duplicate_region_names() {
        let json = r#"{"version": 1,
  "regions": { "r": { "region": "q" }, "q": { "material": 0 }, "r": { "material": 1 } },
  "targets": [ { "name": "a", "regions": [ { "region": "r", "target": "x" } ] } ] }"#;
        let err = parse_recipe(json, Format::Json, "recipe.json").unwrap_err();
        assert_eq!(err.to_string(), "recipe.json: region `r` is defined twice — rename one of them");
        assert_eq!(err.kind(), RecipeErrorKind::Reference);
    }

    #[test]
    fn a_recipe_built_in_code_validates_without_positions() {
        let mut recipe = parse_recipe(&recipe(MOUTH, USE_MOUTH), Format::Yaml, "r.yaml").unwrap();
        assert_eq!(recipe.validate("code"), Ok(()));
        let mut renamed = recipe.clone();
        renamed.targets.value[0].name = Located::new("neutral".to_owned());
        let err = renamed.validate("code").unwrap_err();
        assert_eq!(err.position(), None);
        assert!(err.to_string().starts_with("code: `neutral` cannot name"), "{err}");

        let Some(RegionDef { selector: Selector::Sphere(sphere), .. }) = recipe.regions.0.first_mut() else {
            panic!("the mouth is a sphere")
        };
        sphere.radius = Located::new(f64::NAN);
        let err = recipe.validate("code").unwrap_err();
        assert_eq!(
            err.to_string(),
            "code: region `mouth`: sphere radius NaN is not allowed — a radius is a finite \
             number ≥ 0, in the units of the mesh"
        );
    }
}
