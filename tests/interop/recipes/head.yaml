# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for the procedural heads (samples/head_10k.glb, samples/head_100k.glb:
# mesh "Head", metres, Y up, facing +Z, the character's left toward +X). Used for every
# asset whose file name starts with "head_".
version: 1
mesh: Head
regions:
  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
targets:
  # The paper's Fig. 7: a yawn whose mouth comes from disgust.
  - name: screamInterop
    base: yawn
    regions: [ { region: mouth, target: disgust } ]
  # Left half only, with a small fixed falloff across the centre line.
  - name: surpriseLeftInterop
    regions:
      - { region: left, target: surprise, falloff: { rings: { fixed: 3 }, curve: smoothstep, refine: none } }
masks:
  - { of: screamInterop, attribute: float }
  - { of: surpriseLeftInterop, attribute: float }
