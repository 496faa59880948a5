# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for Khronos MorphStressTest (.gltf and the derived .glb): a 4 m board of
# two primitives with 8 targets "Key 1".."Key 8", Y up.
version: 1
regions:
  key2: { moving: { target: "Key 2", min_relative: 0.01 } }
  left: { half_space: { point: [0, 0, 0], normal: [-1, 0, 0] } }
targets:
  - name: key1WithKey2
    base: "Key 1"
    regions: [ { region: key2, target: "Key 2" } ]
  - name: key34Left
    regions: [ { region: left, target: { "Key 3": 0.5, "Key 4": 0.5 } } ]
masks:
  - { of: key1WithKey2, attribute: float }
  - { of: key34Left, attribute: float }
