# yaml-language-server: $schema=../schema/recipe.schema.json
#
# A tour of the recipe format: nearly every selector, expression form and
# option, each with a note. It parses and validates as it is; applied to an
# asset, the attribute, texture, joint and material selectors need an asset
# that has them (the procedural head has no COLOR_0, skin or mask texture).
# Coordinates suit the procedural head: metres, Y up, facing +Z, the
# character's left toward +X.
version: 1
mesh: Head                      # or an index: `mesh: 0`

defaults:
  falloff:
    rings: paper                # paper | paper-literal | {fixed: N}
    scale: 1.0                  # multiplies Nr
    max_rings: 48               # caps Nr (default 64)
    curve: { linear: 0.25, sine: 0.75 }   # or linear | sine | cosine | smoothstep
    refine: hausdorff           # hausdorff | hausdorff-target | none
  overlap: normalize            # normalize | add | max
  strength: 1.0                 # of every region use that sets none

regions:
  # --- Spatial selectors (mesh space unless `space: scene`, all inclusive)
  brows:
    sphere: { center: [0.0, 0.04, 0.09], radius: 0.045 }
  lips:
    box: { min: [-0.035, -0.06, 0.07], max: [0.035, -0.025, 0.12] }
  left:
    half_space: { point: [0, 0, 0], normal: [1, 0, 0] }
  leftEye:
    sphere: { center: [0.035, 0.02, 0.085], radius: 0.02, space: scene }

  # --- Selectors that read the asset
  paintedMouth:
    attribute: { name: COLOR_0, channel: 0, threshold: 0.5 }   # or a `_CUSTOM` attribute
  paintedCheeks:
    texture: { path: masks/cheeks.png, channel: 1, threshold: 0.25, uv: 0 }
  jaw:
    joint: { name: Jaw, min_weight: 0.3 }
  skin:
    material: Skin              # or an index: `material: 0`
  teeth:
    material: 1
  picked:
    vertices: [120, 121, 122, 140]          # indices of primitive 0
  pickedPerPrimitive:
    vertices:
      - { primitive: 0, indices: [5, 6, 7] }
      - { primitive: 1, indices: [0, 1] }

  # --- Selectors from how expressions move
  jawMoves:
    moving: { target: jawOpen, min_relative: 0.01 }   # ≥ 1 % of the mesh's diameter
  cheeksPuff:
    moving: { target: { cheekPuff: 1, mouthPucker: 0.5 }, min: 0.002 }   # ≥ 2 mm

  # --- Combinations, references and ring operations
  mouth:
    any_of:
      - region: lips
      - all_of: [ { region: jawMoves }, { not: { region: teeth } } ]
  leftBrow:
    all_of: [ { region: brows }, { region: left } ]
  bothBrowsFromLeft:
    mirror: { of: { region: leftBrow } }              # default plane: x = 0
  bothEyes:
    mirror:
      of: { region: leftEye }
      plane: { point: [0, 0, 0], normal: [1, 0, 0] }    # the default, written out
      space: mesh
  lipsAndSkinAround:
    grow: { of: { region: lips }, rings: 2 }
  innerLips:
    shrink: { of: { region: lips }, rings: 1 }

targets:
  # A base expression and one region from another: the paper's Fig. 7.
  - name: scream
    base: yawn
    regions:
      - { region: mouth, target: disgust }

  # Several regions; a mixed target; per-region strength and falloff; an
  # inline selector with a name for the masks.
  - name: browsUpSmile
    base: neutral                       # the default
    overlap: max                        # this target's own overlap rule
    regions:
      - { region: bothBrowsFromLeft, target: browInnerUp, strength: 0.8 }
      - region: mouth
        target: { mouthSmileLeft: 0.4, mouthSmileRight: 0.4, jawOpen: 0.2 }
        falloff: { curve: cosine, rings: { fixed: 4 } }
      - name: cheeks
        region: { any_of: [ { region: cheeksPuff }, { region: paintedCheeks } ] }
        target: cheekPuff
        strength: 0.5
        falloff: { rings: paper-literal, refine: hausdorff-target, scale: 0.5, max_rings: 16 }

  # Targets by index ("#n", quoted), a mixed base, and no refinement.
  - name: squintJaw
    base: { "#3": 0.5, "#4": 0.5 }      # the head's eyeBlinkLeft and eyeBlinkRight
    regions:
      - region: { grow: { of: { region: jaw }, rings: 1 } }
        target: "#0"                    # jawOpen
        falloff: { refine: none, curve: smoothstep }

  # A left-only shape from a symmetric one, exaggerated.
  - name: sneerLeft
    regions:
      - { region: { all_of: [ { region: lipsAndSkinAround }, { region: left } ] }, target: disgust, strength: 1.2 }

masks:
  # One scalar attribute per region: _MASK_scream_mouth (32-bit float).
  - { of: scream, attribute: float }
  # Normalized unsigned byte / short attributes for some regions only.
  - { of: browsUpSmile, regions: [cheeks], attribute: u8 }
  - { of: sneerLeft, attribute: u16 }
  # Up to four regions packed into a free COLOR_n, and an RGBA texture.
  - of: browsUpSmile
    regions: [mouth, bothBrowsFromLeft, cheeks]
    attribute: COLOR
    texture: masks/browsUpSmile.png
    size: 2048
    bits: 16
    uv: 0
    gutter: 12
  # A grey 8-bit texture embedded in the asset.
  - { of: squintJaw, texture: masks/squintJaw.png, size: 512, embed: true }
