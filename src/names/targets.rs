//! Morph target names across spelling conventions: one matching key per name, so that a
//! recipe written with ARKit's names (`eyeBlinkLeft`) finds the same target on an asset
//! that spells it `eyeBlink_L`, `EyeBlink.L`, `L_eyeBlink` or `blendShape1.eyeBlinkLeft`.
//!
//! The key (see [`canonical_key`]) is what docs/recipe.md calls the normalised name.
//! [`find_target`] applies the matching rules: an exact name always wins, then a unique
//! normalised match; two or more normalised matches are ambiguous and reported with their
//! indices rather than guessed; [`TargetNames`] answers the same from maps. Nothing here
//! knows glTF: names arrive as slices.

use std::collections::HashMap;
use std::sync::OnceLock;

/// The separators a key ignores.
const SEPARATORS: [char; 4] = ['_', '.', '-', ' '];

/// The normalised matching key of a target name: case folded, the separators `_ . -` and
/// space removed, a side marker (`_L`/`_R`, `.L`/`.R`, `Left`/`Right` at the end, `L_`/
/// `R_` or `Left_`/`Right_` at the start) written as the ARKit suffix `left`/`right`, and
/// an exporter prefix (`blendShape1.`, `<mesh name>.` — everything up to the last `.` that
/// does not start a side marker) stripped. ARKit's canonical names are the reference
/// spelling: `eyeBlink_L`, `EyeBlink.L`, `blendShape1.eyeBlinkLeft` and `L_eyeBlink` all
/// give the key of `eyeBlinkLeft`, `eyeblinkleft`.
pub fn canonical_key(name: &str) -> String {
    let name = name.trim();
    let name = strip_exporter_prefix(name);
    let (stem, side) = split_side(name);
    let mut key: String = stem.chars().filter(|c| !SEPARATORS.contains(c)).flat_map(char::to_lowercase).collect();
    if let Some(side) = side {
        key.push_str(side.word());
    }
    key
}

/// A side of the face, as a name marks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn word(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// The side a marker word names: `L`, `R` (either case) or `Left`, `Right` (any case).
    fn of_marker(word: &str) -> Option<Side> {
        match word.to_ascii_lowercase().as_str() {
            "l" | "left" => Some(Side::Left),
            "r" | "right" => Some(Side::Right),
            _ => None,
        }
    }
}

/// `name` without what an exporter puts before it: everything up to the last `.`, unless
/// what follows that `.` is a side marker (`eyeBlink.L`), in which case the `.` before it.
fn strip_exporter_prefix(name: &str) -> &str {
    let mut parts: Vec<&str> = name.split('.').collect();
    if parts.len() < 2 {
        return name;
    }
    let keep = if parts.last().is_some_and(|last| Side::of_marker(last).is_some()) { 2 } else { 1 };
    if parts.len() <= keep {
        return name;
    }
    let first_kept = parts.len() - keep;
    let stem_start: usize = parts.drain(..first_kept).map(|p| p.len() + 1).sum();
    &name[stem_start..]
}

/// The name without its side marker, and the side it marks. A one-letter marker needs a
/// separator (`eyeBlink_L`, `L_eyeBlink`: a bare trailing `L` is too often part of a word);
/// `Left`/`Right` may also be glued on at the end (`eyeBlinkLeft`) or, capitalised, at the start.
fn split_side(name: &str) -> (&str, Option<Side>) {
    // Suffixes: `<sep>L`, `<sep>Left`, or `Left` glued on.
    if let Some(at) = name.rfind(SEPARATORS) {
        let (stem, marker) = (&name[..at], &name[at + 1..]);
        if !stem.is_empty() {
            if let Some(side) = Side::of_marker(marker) {
                return (stem, Some(side));
            }
        }
    }
    for (suffix, side) in [("left", Side::Left), ("right", Side::Right)] {
        if name.len() > suffix.len() && name.is_char_boundary(name.len() - suffix.len()) {
            let (stem, tail) = name.split_at(name.len() - suffix.len());
            if tail.eq_ignore_ascii_case(suffix) && stem.chars().last().is_some_and(char::is_alphanumeric) {
                return (stem, Some(side));
            }
        }
    }
    // Prefixes: `L<sep>`, `Left<sep>`, or `Left` glued on before a capital.
    if let Some(at) = name.find(SEPARATORS) {
        let (marker, stem) = (&name[..at], &name[at + 1..]);
        if !stem.is_empty() {
            if let Some(side) = Side::of_marker(marker) {
                return (stem, Some(side));
            }
        }
    }
    for (prefix, side) in [("Left", Side::Left), ("Right", Side::Right)] {
        if let Some(stem) = name.strip_prefix(prefix) {
            if stem.chars().next().is_some_and(char::is_uppercase) {
                return (stem, Some(side));
            }
        }
    }
    (name, None)
}

/// How a wanted target name matched a mesh's names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TargetMatch {
    /// Spelt exactly so, at these indices (more than one when the asset repeats a name).
    Exact(Vec<usize>),
    /// Not spelt so, but exactly one target has the same [`canonical_key`].
    Normalised(usize),
    /// Several targets have the same key, in index order.
    Ambiguous(Vec<usize>),
    /// No target matches.
    Missing,
}

/// Finds `wanted` among `names` (a mesh's target names, `None` where unnamed): the exact
/// spelling first, then — unless `exact_only` — a unique match of [`canonical_key`].
pub fn find_target(names: &[Option<String>], wanted: &str, exact_only: bool) -> TargetMatch {
    let exact: Vec<usize> = (0..names.len()).filter(|&i| names[i].as_deref() == Some(wanted)).collect();
    if !exact.is_empty() {
        return TargetMatch::Exact(exact);
    }
    if exact_only {
        return TargetMatch::Missing;
    }
    let key = canonical_key(wanted);
    let matches: Vec<usize> =
        (0..names.len()).filter(|&i| names[i].as_deref().is_some_and(|n| canonical_key(n) == key)).collect();
    match matches.as_slice() {
        [] => TargetMatch::Missing,
        [one] => TargetMatch::Normalised(*one),
        _ => TargetMatch::Ambiguous(matches),
    }
}

/// A mesh's target names with what [`find_target`] looks for in them kept in maps: the
/// indices of each spelling and of each [`canonical_key`], in index order. A recipe asks
/// for a name per reference, and walking (and normalising) every name each time costs
/// the product of the two counts.
#[derive(Debug, Clone, Default)]
pub struct TargetNames {
    names: Vec<Option<String>>,
    exact: HashMap<String, Vec<usize>>,
    /// Made on the first look-up that gets this far: most look-ups find the spelling.
    normalised: OnceLock<HashMap<String, Vec<usize>>>,
}

impl TargetNames {
    /// The index of `names` (one per target, `None` where unnamed).
    pub fn new(names: Vec<Option<String>>) -> Self {
        let mut exact: HashMap<String, Vec<usize>> = HashMap::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            if let Some(name) = name {
                exact.entry(name.clone()).or_default().push(i);
            }
        }
        TargetNames { names, exact, normalised: OnceLock::new() }
    }

    /// The names, one per target.
    pub fn as_slice(&self) -> &[Option<String>] {
        &self.names
    }

    /// Number of targets.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no targets.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Every target spelt `name`, in index order.
    pub fn named(&self, name: &str) -> &[usize] {
        self.exact.get(name).map_or(&[], Vec::as_slice)
    }

    /// What [`find_target`] finds for `wanted` among these names.
    pub fn find(&self, wanted: &str, exact_only: bool) -> TargetMatch {
        let exact = self.named(wanted);
        if !exact.is_empty() {
            return TargetMatch::Exact(exact.to_vec());
        }
        if exact_only {
            return TargetMatch::Missing;
        }
        let normalised = self.normalised.get_or_init(|| {
            let mut keys: HashMap<String, Vec<usize>> = HashMap::with_capacity(self.names.len());
            for (i, name) in self.names.iter().enumerate() {
                if let Some(name) = name {
                    keys.entry(canonical_key(name)).or_default().push(i);
                }
            }
            keys
        });
        match normalised.get(&canonical_key(wanted)).map_or(&[][..], Vec::as_slice) {
            [] => TargetMatch::Missing,
            [one] => TargetMatch::Normalised(*one),
            matches => TargetMatch::Ambiguous(matches.to_vec()),
        }
    }

    /// Appends a target named `name`.
    pub fn push(&mut self, name: Option<String>) {
        let i = self.names.len();
        if let Some(name) = &name {
            self.exact.entry(name.clone()).or_default().push(i);
            if let Some(keys) = self.normalised.get_mut() {
                keys.entry(canonical_key(name)).or_default().push(i);
            }
        }
        self.names.push(name);
    }

    /// Leaves every target spelt `name` unnamed.
    pub fn unname(&mut self, name: &str) {
        let Some(indices) = self.exact.remove(name) else { return };
        for &i in &indices {
            self.names[i] = None;
        }
        if let Some(keys) = self.normalised.get_mut() {
            let key = canonical_key(name);
            if let Some(list) = keys.get_mut(&key) {
                // Both lists are in index order.
                list.retain(|i| indices.binary_search(i).is_err());
                if list.is_empty() {
                    keys.remove(&key);
                }
            }
        }
    }
}

/// The target name closest to `word` for a "did you mean": [`super::closest`] on the
/// names as spelt, else the name whose [`canonical_key`] is within edit distance 2 of
/// `word`'s (so `eyeBlnkLeft` suggests `eyeBlink_L`); the first of equally close ones.
pub fn closest_target<'a>(word: &str, names: impl IntoIterator<Item = &'a str> + Clone) -> Option<&'a str> {
    if let Some(found) = super::closest(word, names.clone()) {
        return Some(found);
    }
    let key = canonical_key(word);
    let limit = if key.chars().count() <= 3 { 1 } else { 2 };
    let mut best: Option<(usize, &str)> = None;
    for name in names {
        let distance = super::levenshtein(&key, &canonical_key(name));
        if distance <= limit && best.is_none_or(|(d, _)| distance < d) {
            best = Some((distance, name));
        }
    }
    best.map(|(_, name)| name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_share_the_arkit_key() {
        for spelling in [
            "eyeBlinkLeft",
            "eyeBlink_L",
            "EyeBlink.L",
            "eyeBlink.l",
            "blendShape1.eyeBlinkLeft",
            "blendShape1.eyeBlink_L",
            "Head.EyeBlink.L",
            "L_eyeBlink",
            "Left_eyeBlink",
            "LeftEyeBlink",
            "eye_blink_left",
            "EYE-BLINK LEFT",
            "eyeBlink-L",
            " eyeBlinkLeft ",
        ] {
            assert_eq!(canonical_key(spelling), "eyeblinkleft", "{spelling}");
        }
        for (name, key) in [
            ("jawOpen", "jawopen"),
            ("mouthSmile_R", "mouthsmileright"),
            ("R_mouthSmile", "mouthsmileright"),
            ("mouthRight", "mouthright"),
            ("mouth_R", "mouthright"),
            ("browInnerUp", "browinnerup"),
            ("blendShape1.jawOpen", "jawopen"),
            ("L", "l"),
            ("Left", "left"),
            ("_L", "l"),
            ("", ""),
            ("mouthRollLower", "mouthrolllower"),
            ("Fcl_EYE_Close_L", "fcleyecloseleft"),
            ("ü_L", "üleft"),
            ("eyeBlinkL", "eyeblinkl"),
            ("a.b.", ""),
        ] {
            assert_eq!(canonical_key(name), key, "{name}");
        }
    }

    #[test]
    fn exact_wins_then_a_unique_normalised_match() {
        let names: Vec<Option<String>> =
            ["eyeBlink_L", "eyeBlink_R", "jawOpen", "eyeBlinkLeft", "mouthSmile_L", "mouthSmile.L"]
                .into_iter()
                .map(|s| Some(s.to_owned()))
                .chain([None])
                .collect();
        assert_eq!(find_target(&names, "eyeBlink_R", false), TargetMatch::Exact(vec![1]));
        assert_eq!(find_target(&names, "eyeBlinkRight", false), TargetMatch::Normalised(1));
        assert_eq!(find_target(&names, "eyeBlinkRight", true), TargetMatch::Missing);
        // `eyeBlinkLeft` is spelt exactly so, though `eyeBlink_L` shares its key.
        assert_eq!(find_target(&names, "eyeBlinkLeft", false), TargetMatch::Exact(vec![3]));
        assert_eq!(find_target(&names, "EyeBlink.L", false), TargetMatch::Ambiguous(vec![0, 3]));
        assert_eq!(find_target(&names, "mouthSmileLeft", false), TargetMatch::Ambiguous(vec![4, 5]));
        assert_eq!(find_target(&names, "blendShape1.jawOpen", false), TargetMatch::Normalised(2));
        assert_eq!(find_target(&names, "jawClose", false), TargetMatch::Missing);
    }

    #[test]
    fn the_index_finds_what_the_walk_finds() {
        let mut names: Vec<Option<String>> = [
            "eyeBlink_L",
            "eyeBlink_R",
            "jawOpen",
            "eyeBlinkLeft",
            "mouthSmile_L",
            "mouthSmile.L",
            "jawOpen",
            "blendShape1.mouthSmileRight",
        ]
        .into_iter()
        .map(|s| Some(s.to_owned()))
        .chain([None])
        .collect();
        let wanted = [
            "eyeBlink_R",
            "eyeBlinkRight",
            "eyeBlinkLeft",
            "EyeBlink.L",
            "mouthSmileLeft",
            "mouthSmileRight",
            "mouthSmile_R",
            "jawOpen",
            "JawOpen",
            "jawClose",
            "",
            "#2",
        ];
        let mut index = TargetNames::new(names.clone());
        // Edited before any look-up has made its normalised keys.
        let mut cold = TargetNames::new(names.clone());
        let agree = |index: &TargetNames, names: &[Option<String>], step: &str| {
            assert_eq!(index.as_slice(), names, "{step}");
            for w in wanted {
                for exact_only in [false, true] {
                    assert_eq!(
                        index.find(w, exact_only),
                        find_target(names, w, exact_only),
                        "{step}: {w} {exact_only}"
                    );
                }
                let spelt: Vec<usize> = (0..names.len()).filter(|&i| names[i].as_deref() == Some(w)).collect();
                assert_eq!(index.named(w), spelt.as_slice(), "{step}: {w}");
            }
        };
        agree(&index, &names, "new");
        // Edits before and after the normalised keys are made.
        for (step, edit) in [("unname jawOpen", "jawOpen"), ("unname eyeBlinkLeft", "eyeBlinkLeft")] {
            index.unname(edit);
            cold.unname(edit);
            for n in names.iter_mut().filter(|n| n.as_deref() == Some(edit)) {
                *n = None;
            }
            agree(&index, &names, step);
            for added in [Some("jawOpen"), Some("EyeBlink-L"), None] {
                index.push(added.map(str::to_owned));
                cold.push(added.map(str::to_owned));
                names.push(added.map(str::to_owned));
                agree(&index, &names, step);
            }
        }
        agree(&cold, &names, "edited first");
        agree(&TargetNames::new(names.clone()), &names, "rebuilt");
    }

    #[test]
    fn did_you_mean_across_conventions() {
        let ict = ["eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "jawOpen"];
        assert_eq!(closest_target("eyeBlnkLeft", ict), Some("eyeBlink_L"));
        assert_eq!(closest_target("mouthSmileRigth", ict), None);
        assert_eq!(closest_target("jawOpn", ict), Some("jawOpen"));
        assert_eq!(closest_target("browDownLeft", ict), None);
    }
}
