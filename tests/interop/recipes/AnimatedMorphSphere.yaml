# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for Khronos AnimatedMorphSphere: a UV sphere of radius 1 cm, Y up,
# targets unnamed ("blob" and "ship" per its README), named by index.
version: 1
regions:
  blob: { moving: { target: "#0", min_relative: 0.25 } }
  front: { half_space: { point: [0, 0, 0], normal: [0, 0, 1] } }
targets:
  - name: frontBlob
    regions: [ { region: { all_of: [ { region: blob }, { region: front } ] }, target: "#0", name: frontBlob, falloff: { rings: { fixed: 4 } } } ]
  - name: shipWithBlob
    base: "#1"
    regions: [ { region: blob, target: { "#0": 0.5, "#1": 0.5 } } ]
masks:
  - { of: frontBlob, attribute: float }
  - { of: shipWithBlob, attribute: float }
