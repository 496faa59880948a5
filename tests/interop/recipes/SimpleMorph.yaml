# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for Khronos SimpleMorph: one triangle, two unnamed targets ("#0" and
# "#1") that each move one vertex.
version: 1
regions:
  moved: { moving: { target: "#1", min: 0.1 } }
targets:
  - name: firstWithSecond
    base: "#0"
    regions: [ { region: moved, target: "#1", falloff: { rings: { fixed: 1 } } } ]
masks:
  - { of: firstWithSecond, attribute: float }
