//! Target templates: a `targets:` entry with `for_each: [a, b, …]` stands for one entry
//! per listed name, with `{target}` replaced by that name in the entry's `name`, its
//! `base`, and each region use's `target` and `name`.
//!
//! Expanded right after reading and before [`Recipe::validate`](super::Recipe::validate),
//! so that every later step (validation, resolution, `check`) sees plain entries, each
//! keeping the positions of the template it came from. A recipe that has been expanded
//! serializes as its expanded entries.

use std::collections::HashSet;

use super::error::{RecipeError, RecipeErrorKind};
use super::expr::{Expression, TargetRef};
use super::located::Located;
use super::model::{Recipe, RegionSource, TargetEntry};
use super::selector::Selector;

/// The placeholder a template's names and expressions use.
pub const PLACEHOLDER: &str = "{target}";

/// The most region uses a recipe may have once its templates are expanded: a template
/// multiplies its entry, so a small text could otherwise ask for an unbounded recipe.
pub const MAX_EXPANDED_REGION_USES: usize = 100_000;

impl Recipe {
    /// Replaces every `for_each` entry by its expansions, in place and in order. Fails on
    /// an empty list, a name that repeats in it, or a template name without `{target}`
    /// (every expansion would have the same name), and on `{target}` in an entry that is
    /// no template.
    pub fn expand_templates(&mut self, source_name: &str) -> Result<(), RecipeError> {
        let fail = |position, message: String, hint: &str| {
            Err(RecipeError::new(RecipeErrorKind::Value, source_name, position, message).with_hint(hint))
        };
        let mut expanded = Vec::with_capacity(self.targets.value.len());
        // Region uses so far, counting an entry without any as one.
        let mut uses = 0usize;
        for mut entry in std::mem::take(&mut self.targets.value) {
            // Taken out of the template, so that no expansion copies the whole list.
            let Some(names) = entry.for_each.take() else {
                if entry.name.contains(PLACEHOLDER) {
                    return fail(
                        entry.name.position,
                        format!("target `{}` uses `{PLACEHOLDER}` but has no `for_each`", entry.name.value),
                        "add `for_each: [name, …]` to the entry, or write the name out",
                    );
                }
                uses += entry.regions.len().max(1);
                expanded.push(entry);
                continue;
            };
            if names.is_empty() {
                return fail(
                    names.position,
                    format!("target `{}`: `for_each` lists no names", entry.name.value),
                    "list the names `{target}` stands for, e.g. `for_each: [eyeBlinkLeft, eyeBlinkRight]`",
                );
            }
            if !entry.name.contains(PLACEHOLDER) {
                return fail(
                    entry.name.position,
                    format!("target `{}` has `for_each` but its name has no `{PLACEHOLDER}`", entry.name.value),
                    "every expansion needs its own name: write e.g. `name: \"{target}Soft\"`",
                );
            }
            uses += names.len().saturating_mul(entry.regions.len().max(1));
            if uses > MAX_EXPANDED_REGION_USES {
                return Err(RecipeError::new(
                    RecipeErrorKind::Limit,
                    source_name,
                    names.position,
                    format!(
                        "target `{}`: `for_each` expands the recipe past {MAX_EXPANDED_REGION_USES} region uses",
                        entry.name.value
                    ),
                )
                .with_hint("split the recipe, or list fewer names"));
            }
            let mut listed: HashSet<&str> = HashSet::with_capacity(names.len());
            for name in names.iter() {
                if !listed.insert(name.value.as_str()) {
                    return fail(
                        name.position,
                        format!("`for_each` of target `{}` lists `{}` twice", entry.name.value, name.value),
                        "list each name once",
                    );
                }
                expanded.push(instantiate(&entry, &name.value));
            }
        }
        self.targets.value = expanded;
        Ok(())
    }
}

/// One expansion of a template (whose `for_each` is taken out), for `name`.
fn instantiate(template: &TargetEntry, name: &str) -> TargetEntry {
    let mut entry = template.clone();
    entry.name.value = entry.name.value.replace(PLACEHOLDER, name);
    substitute(&mut entry.base, name);
    for region_use in entry.regions.value.iter_mut() {
        substitute(&mut region_use.target, name);
        if let RegionSource::Inline(selector) = &mut region_use.region.value {
            substitute_selector(selector, name);
        }
        if let Some(label) = &mut region_use.name {
            label.value = label.value.replace(PLACEHOLDER, name);
        }
    }
    entry
}

/// `{target}` replaced by `name` in the expressions of the `moving` selectors of an
/// inline selector (named regions are shared by every entry, so they stay as written).
fn substitute_selector(selector: &mut Selector, name: &str) {
    match selector {
        Selector::Moving(moving) => substitute(&mut moving.target, name),
        Selector::AllOf(list) | Selector::AnyOf(list) => {
            list.value.iter_mut().for_each(|s| substitute_selector(s, name));
        }
        Selector::Not(inner) => substitute_selector(inner, name),
        Selector::Grow(r) | Selector::Shrink(r) => substitute_selector(&mut r.of, name),
        Selector::Mirror(m) => substitute_selector(&mut m.of, name),
        _ => {}
    }
}

/// `{target}` replaced by `name` in every target name of an expression.
fn substitute(expression: &mut Located<Expression>, name: &str) {
    let fill = |target: &mut TargetRef| match target {
        TargetRef::Name(n) | TargetRef::Vrm(n) => *n = n.replace(PLACEHOLDER, name),
        TargetRef::Index(_) => {}
    };
    match &mut expression.value {
        Expression::Neutral => {}
        Expression::Target(target) => fill(target),
        Expression::Mix(terms) => terms.iter_mut().for_each(|t| fill(&mut t.target)),
    }
}

#[cfg(test)]
mod tests {
    use crate::recipe::{parse_recipe, Format};

    #[test]
    fn a_template_expands_in_place() {
        let text = "\
version: 1
targets:
  - name: first
    regions: [ { region: { material: 0 }, target: jawOpen } ]
  - name: \"{target}Soft\"
    for_each: [eyeBlinkLeft, eyeBlinkRight]
    base: { \"{target}\": 0.2 }
    regions: [ { region: { all_of: [ { moving: { target: \"{target}\", min: 0.001 } } ] }, target: { \"{target}\": 0.5, jawOpen: 0.1 }, name: \"{target}Lid\" } ]
";
        let recipe = parse_recipe(text, Format::Yaml, "t.yaml").unwrap();
        let names: Vec<&str> = recipe.targets.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["first", "eyeBlinkLeftSoft", "eyeBlinkRightSoft"]);
        let second = &recipe.targets.value[2];
        assert_eq!(second.base.value.to_string(), "{eyeBlinkRight: 0.2}");
        assert_eq!(second.regions[0].target.value.to_string(), "{eyeBlinkRight: 0.5, jawOpen: 0.1}");
        assert_eq!(second.regions[0].label(0), "eyeBlinkRightLid");
        let selector = serde_json::to_string(&second.regions[0].region).unwrap();
        assert!(selector.contains("\"target\":\"eyeBlinkRight\""), "{selector}");
        assert!(second.for_each.is_none());
        // The expansion keeps the template's position, for errors.
        assert_eq!(second.name.position.map(|p| p.line), Some(5));
    }

    #[test]
    fn expansion_is_bounded() {
        let names: Vec<String> = (0..400).map(|i| format!("t{i}")).collect();
        let uses = "{ region: r, target: a }, ".repeat(300);
        let text = format!(
            "version: 1\nregions: {{ r: {{ material: 0 }} }}\ntargets:\n  - {{ name: \"{{target}}X\", for_each: [{}], regions: [ {uses} ] }}\n",
            names.join(", ")
        );
        let err = parse_recipe(&text, Format::Yaml, "t.yaml").unwrap_err().to_string();
        assert!(err.contains("past 100000 region uses"), "{err}");
    }

    #[test]
    fn template_mistakes_are_refused() {
        for (entry, message) in [
            ("- { name: \"{target}X\", for_each: [], regions: [ { region: r, target: a } ] }", "lists no names"),
            ("- { name: x, for_each: [a], regions: [ { region: r, target: a } ] }", "its name has no `{target}`"),
            ("- { name: \"{target}X\", for_each: [a, a], regions: [ { region: r, target: a } ] }", "twice"),
            ("- { name: \"{target}X\", regions: [ { region: r, target: a } ] }", "has no `for_each`"),
        ] {
            let text = format!("version: 1\nregions: {{ r: {{ material: 0 }} }}\ntargets:\n  {entry}\n");
            let err = parse_recipe(&text, Format::Yaml, "t.yaml").unwrap_err().to_string();
            assert!(err.contains(message), "{entry}: {err}");
        }
    }
}
