# yaml-language-server: $schema=../schema/recipe.schema.json
#
# Several targets in one new shape, as in the paper's Fig. 8: the right brow
# from one target, the left brow left as it is in the base, the upper jaw and
# mouth ("maxillary area") from another. Made for the procedural head (mesh
# "Head": metres, Y up, facing +Z, the character's left toward +X); regions are
# approximate.
version: 1
mesh: Head
regions:
  # Skin only: the eyeballs sit inside this box, and their UV islands share the
  # texture space with the skin, so they would paint the whole mask.
  brows:
    all_of:
      - box: { min: [-0.06, 0.02, 0.06], max: [0.06, 0.065, 0.12] }
      - material: skin
  # The character's right is −X.
  rightBrow:
    all_of:
      - region: brows
      - half_space: { point: [0, 0, 0], normal: [-1, 0, 0] }
  maxilla:
    box: { min: [-0.045, -0.075, 0.04], max: [0.045, -0.015, 0.12] }
targets:
  # Fig. 8: right brow raised, smiling mouth, everything else neutral.
  - name: rightBrowUpSmile
    regions:
      - { region: rightBrow, target: browInnerUp }
      - { region: maxilla, target: { mouthSmileLeft: 1, mouthSmileRight: 1 } }
  # Both brows, and a mouth mixed from three targets with its own falloff curve.
  - name: browsUpSmile
    regions:
      - { region: brows, target: browInnerUp }
      - region: maxilla
        target: { mouthSmileLeft: 0.4, mouthSmileRight: 0.4, jawOpen: 0.2 }
        falloff: { curve: linear }
masks:
  # Both regions of browsUpSmile: packed into a free COLOR_n (R = maxilla,
  # G = brows), and as a 16-bit RGBA texture beside the output asset.
  - of: browsUpSmile
    regions: [maxilla, brows]
    attribute: COLOR
    texture: masks/browsUpSmile.png
    size: 1024
    bits: 16
