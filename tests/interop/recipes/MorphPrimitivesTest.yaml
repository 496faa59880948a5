# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for Khronos MorphPrimitivesTest (.gltf and the derived .glb): a 1 m
# plane in XZ of two primitives that share one target (unnamed: "#0").
version: 1
regions:
  raised: { moving: { target: "#0", min: 0.01 } }
  right: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
targets:
  - name: raisedRight
    regions:
      - { region: { all_of: [ { region: raised }, { region: right } ] }, target: "#0", name: raisedRight }
masks:
  - { of: raisedRight, attribute: float }
