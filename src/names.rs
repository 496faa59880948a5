//! Names as people type them: the closest known name to a misspelt one, for the "did
//! you mean" hints that recipe errors, target look-ups and the command line give, and
//! morph target names matched across spelling conventions ([`canonical_key`]).

mod targets;

pub use targets::{canonical_key, closest_target, find_target, TargetMatch, TargetNames};

/// `n` and the noun for it, singular for exactly one: `count(1, "region", "regions")`
/// is `1 region`, `count(0, …)` is `0 regions`.
pub fn count(n: usize, singular: &str, plural: &str) -> String {
    format!("{n} {}", if n == 1 { singular } else { plural })
}

/// The candidate closest to `word`: equal when case, `_` and `-` are ignored (`HalfSpace`
/// → `half_space`), else within Levenshtein distance 2 (1 for words of up to 3
/// letters, so that `box` does not suggest `max`); the first of equally close ones.
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let fold =
        |s: &str| -> String { s.chars().filter(|c| *c != '_' && *c != '-').flat_map(char::to_lowercase).collect() };
    let folded_word = fold(word);
    let limit = if word.chars().count() <= 3 { 1 } else { 2 };
    let mut best: Option<(usize, &str)> = None;
    for candidate in candidates {
        if candidate == word {
            continue;
        }
        let distance = if fold(candidate) == folded_word {
            0
        } else {
            levenshtein(&word.to_lowercase(), &candidate.to_lowercase())
        };
        if distance <= limit && best.is_none_or(|(d, _)| distance < d) {
            best = Some((distance, candidate));
        }
    }
    best.map(|(_, name)| name)
}

/// The edit distance (insertions, deletions, substitutions) between `a` and `b`, in
/// characters. Two-row dynamic programme; names are short.
fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut current = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        current[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = previous[j] + usize::from(ca != *cb);
            current[j + 1] = substitution.min(previous[j + 1] + 1).min(current[j] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levenshtein_distances() {
        for (a, b, d) in [
            ("", "", 0),
            ("", "abc", 3),
            ("radius", "radius", 0),
            ("radus", "radius", 1),
            ("raduis", "radius", 2),
            ("kitten", "sitting", 3),
            ("ü", "u", 1),
        ] {
            assert_eq!(levenshtein(a, b), d, "{a} → {b}");
            assert_eq!(levenshtein(b, a), d, "{b} → {a}");
        }
    }

    #[test]
    fn counts_agree_with_their_nouns() {
        assert_eq!(count(0, "region", "regions"), "0 regions");
        assert_eq!(count(1, "region", "regions"), "1 region");
        assert_eq!(count(2, "vertex", "vertices"), "2 vertices");
    }

    #[test]
    fn closest_names() {
        let selectors = ["sphere", "box", "half_space", "all_of", "any_of", "mirror"];
        for (word, expected) in [
            ("spere", Some("sphere")),
            ("HalfSpace", Some("half_space")),
            ("half-space", Some("half_space")),
            ("halfspace", Some("half_space")),
            ("bx", Some("box")),
            ("max", None),
            ("any-of", Some("any_of")),
            ("anyof", Some("any_of")),
            ("mirrror", Some("mirror")),
            ("cylinder", None),
            ("sphere", None),
        ] {
            assert_eq!(closest(word, selectors), expected, "{word}");
        }
    }
}
