# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for ../shared/assets/vrm/catbot.vrm (VRM 0.x, skinned): mesh 0 is the
# face, with targets "A", "I", "U", "E", "O", … (mesh 1 has none).
version: 1
mesh: 0
regions:
  mouthA: { moving: { target: A, min: 0.001 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
targets:
  - name: A_left
    regions:
      - { region: { all_of: [ { region: mouthA }, { region: left } ] }, target: A, name: leftA }
  - name: O_withA
    base: O
    regions: [ { region: mouthA, target: A } ]
masks:
  - { of: A_left, attribute: float }
  - { of: O_withA, attribute: float }
