# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for ../shared/assets/ict-facekit/ict_facekit.glb (1 mesh, 12 primitives,
# 57 targets named like jawOpen, mouthSmile_L, eyeBlink_L; metres, Y up, facing +Z, the
# character's left toward +X). Its targets move nearly every vertex a little (noise in
# the source OBJs), so the regions select by how far a target moves a node.
version: 1
regions:
  # Nodes that jawOpen moves by ≥ 5 % of the mesh's diameter (≈ 1.8 cm).
  jaw: { moving: { target: jawOpen, min_relative: 0.05 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
targets:
  - name: jawOpenMasked
    regions: [ { region: jaw, target: jawOpen } ]
  # A left smile, with the left eye closing: an inline region with a name for its mask.
  - name: smileBlinkLeft
    base: mouthSmile_L
    regions:
      - name: leftEye
        region: { all_of: [ { region: left }, { moving: { target: eyeBlink_L, min_relative: 0.02 } } ] }
        target: eyeBlink_L
masks:
  - { of: jawOpenMasked, attribute: float }
  - { of: smileBlinkLeft, attribute: float }
