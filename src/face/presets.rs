//! Region presets (docs/recipe.md, "Presets"): named parts of the face, selected by
//! what the standard targets move on this asset.
//!
//! A preset takes the nodes that its targets move by at least a fraction of *each
//! target's own* largest displacement (so the threshold means the same on a head in
//! metres and one in centimetres), optionally kept to one side of the mid-plane or
//! above/below the eyes' level. Its groups are tried in order: the first group with a
//! target on the mesh that moves anything is used, so a missing target falls back to
//! the next group; when none fits, the error names what was looked for.

use super::frame::FrameSource;
use super::Face;
use crate::error::{Error, ErrorKind, Result};

/// The preset names, as a recipe writes them.
pub const PRESET_NAMES: &[&str] = &[
    "mouth",
    "jaw",
    "lips",
    "leftEye",
    "rightEye",
    "leftBrow",
    "rightBrow",
    "brows",
    "cheeks",
    "nose",
    "left",
    "right",
];

/// Which side of the mid-plane a preset keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Both,
    Left,
    Right,
}

/// Which side of the eyes' level (face y = +½) a preset keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Level {
    Any,
    BelowEyes,
    AboveEyes,
}

/// Targets (standard names; a name without a side also finds its Left/Right halves)
/// and the share of each one's largest displacement from which a node is selected.
struct Group {
    targets: &'static [&'static str],
    fraction: f32,
}

struct Preset {
    name: &'static str,
    groups: &'static [Group],
    side: Side,
    level: Level,
}

const fn g(targets: &'static [&'static str], fraction: f32) -> Group {
    Group { targets, fraction }
}

/// The presets; docs/recipe.md's table is written from this one.
const PRESETS: &[Preset] = &[
    Preset {
        name: "mouth",
        groups: &[g(&["jawOpen", "mouthSmile", "mouthPucker", "mouthFunnel", "mouthFrown", "mouthClose"], 0.3)],
        side: Side::Both,
        level: Level::BelowEyes,
    },
    Preset {
        name: "jaw",
        groups: &[g(&["jawOpen"], 0.3), g(&["jawForward", "jawLeft", "jawRight"], 0.3)],
        side: Side::Both,
        level: Level::BelowEyes,
    },
    Preset {
        name: "lips",
        groups: &[
            g(&["mouthPucker", "mouthFunnel"], 0.5),
            g(&["mouthRollLower", "mouthRollUpper", "mouthClose"], 0.5),
            g(&["mouthSmile"], 0.5),
        ],
        side: Side::Both,
        level: Level::BelowEyes,
    },
    Preset {
        name: "leftEye",
        groups: &[g(&["eyeBlinkLeft"], 0.2), g(&["eyeSquintLeft", "eyeWideLeft"], 0.2)],
        side: Side::Left,
        level: Level::Any,
    },
    Preset {
        name: "rightEye",
        groups: &[g(&["eyeBlinkRight"], 0.2), g(&["eyeSquintRight", "eyeWideRight"], 0.2)],
        side: Side::Right,
        level: Level::Any,
    },
    Preset {
        name: "leftBrow",
        groups: &[g(&["browDownLeft", "browOuterUpLeft"], 0.3), g(&["browInnerUp"], 0.3)],
        side: Side::Left,
        level: Level::AboveEyes,
    },
    Preset {
        name: "rightBrow",
        groups: &[g(&["browDownRight", "browOuterUpRight"], 0.3), g(&["browInnerUp"], 0.3)],
        side: Side::Right,
        level: Level::AboveEyes,
    },
    Preset {
        name: "brows",
        groups: &[g(&["browDown", "browOuterUp", "browInnerUp"], 0.3)],
        side: Side::Both,
        level: Level::AboveEyes,
    },
    Preset { name: "cheeks", groups: &[g(&["cheekPuff", "cheekSquint"], 0.3)], side: Side::Both, level: Level::Any },
    Preset { name: "nose", groups: &[g(&["noseSneer"], 0.3)], side: Side::Both, level: Level::Any },
    Preset { name: "left", groups: &[], side: Side::Left, level: Level::Any },
    Preset { name: "right", groups: &[], side: Side::Right, level: Level::Any },
];

/// Nodes within this many face units of the mid-plane belong to both halves, so that
/// rounding in a transformed copy of the mesh cannot move a centre-line node.
const ON_PLANE: f32 = 1e-4;

/// The nodes of preset `name` on `face`.
pub fn preset_nodes(face: &Face, name: &str) -> Result<Vec<bool>> {
    let Some(preset) = PRESETS.iter().find(|p| p.name == name) else {
        return Err(Error::new(ErrorKind::Recipe, format!("no preset named {name:?}"))
            .hint(format!("presets: {}", PRESET_NAMES.join(", "))));
    };
    let mut nodes = if preset.groups.is_empty() {
        vec![true; face.neutral().len()]
    } else {
        let found = preset.groups.iter().find_map(|group| face.moved_by(group.targets, group.fraction));
        let Some(found) = found else {
            let wanted: Vec<String> = preset.groups.iter().map(|g| g.targets.join(" or ")).collect();
            return Err(Error::new(
                ErrorKind::Recipe,
                format!(
                    "preset {name:?} needs a target that moves the mesh, and the mesh has none of: {}",
                    wanted.join("; then ")
                ),
            )
            .hint("select the region another way (a sphere with `space: face`, say), or add the target to the asset"));
        };
        found
    };
    let frame = &face.frame;
    let eyes_known = frame.sources[4] == FrameSource::Targets;
    for (keep, p) in nodes.iter_mut().zip(face.neutral()) {
        if !*keep {
            continue;
        }
        let q = frame.to_face(*p);
        let side_ok = match preset.side {
            Side::Both => true,
            Side::Left => q.x >= -ON_PLANE,
            Side::Right => q.x <= ON_PLANE,
        };
        let level_ok = !eyes_known
            || match preset.level {
                Level::Any => true,
                Level::BelowEyes => q.y <= 0.5,
                Level::AboveEyes => q.y >= 0.5,
            };
        *keep = side_ok && level_ok;
    }
    if !face.in_set() && !nodes.iter().any(|&x| x) {
        return Err(Error::new(ErrorKind::Recipe, format!("preset {name:?} selects no node of this mesh"))
            .hint("`morphmix inspect` prints the face frame the presets are cut by"));
    }
    Ok(nodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_named_once() {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        assert_eq!(names, PRESET_NAMES);
    }
}
