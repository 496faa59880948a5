# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for Khronos AnimatedMorphCube (.gltf and the derived .glb): a 2 cm cube,
# Y up, targets unnamed in the .gltf ("thin" and "angle" per its README), so they are
# named by index.
version: 1
regions:
  top: { half_space: { point: [0, 0, 0], normal: [0, 1, 0] } }
targets:
  # "angle" everywhere, "thin" on the top half.
  - name: thinTopAngle
    base: "#1"
    regions: [ { region: top, target: "#0" } ]
masks:
  - { of: thinTopAngle, attribute: float }
