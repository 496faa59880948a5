# yaml-language-server: $schema=../schema/recipe.schema.json
#
# A recipe written against the face rather than one asset's coordinates: regions
# are presets (what the standard ARKit targets move on the asset) and spheres in
# face coordinates (origin at the face centre, x toward the character's left,
# y up, z forward, unit = the eye-to-mouth height: eyes at y = +0.5, mouth at
# y = -0.5), and symmetric targets are split into halves that add up to them.
# Builds unchanged on both procedural heads and on ARKit-named heads spelled otherwise
# (`eyeBlink_L`, `EyeBlink.L`, …), whatever their units or axes.
version: 1
regions:
  mouth: { preset: mouth }
  leftBrow: { preset: leftBrow }
  rightBrow: { preset: rightBrow }
  chin: { sphere: { center: [0, -0.9, 0.3], radius: 0.35, space: face } }
targets:
  # A lopsided smile with the brow on its side lowered.
  - name: smirkLeft
    regions:
      - { region: mouth, target: mouthSmileLeft }
      - { region: leftBrow, target: browDownLeft }
  - name: smirkRight
    regions:
      - { region: mouth, target: mouthSmileRight }
      - { region: rightBrow, target: browDownRight }
  # The chin of jawOpen without the rest of the face.
  - name: chinDown
    regions: [ { region: chin, target: jawOpen } ]
  # Each blink kept to its own eye, at 60 %: one entry for both sides.
  - name: "{target}Soft"
    for_each: [eyeBlinkLeft, eyeBlinkRight]
    regions:
      - { region: { moving: { target: "{target}", min_relative: 0.002 } }, target: { "{target}": 0.6 } }
splits:
  # mouthPuckerLeft/Right, browInnerUpLeft/Right, cheekPuffLeft/Right, appended
  # after the targets above; left + right = the original at every vertex. A head that
  # already has a target as halves (browInnerUp_L/_R) skips it, and `check` says so.
  - { targets: [mouthPucker, browInnerUp, cheekPuff], width: 0.2 }
