# yaml-language-server: $schema=../schema/recipe.schema.json
#
# Layer or replace: a left smile on an open jaw. ARKit-style targets are each a delta
# from neutral, so "jaw open, plus a left smile there" is `blend: add`. `replace` (the
# default, the paper's Fig. 7) morphs from the base toward the target instead: the whole
# jaw opening becomes the border's d, the rings spread over the lower face and close
# the jaw there.
version: 1
mesh: Head
regions:
  # The left corner of the mouth (the character's left is +X).
  corner: { sphere: { center: [0.025, -0.045, 0.08], radius: 0.02 } }
targets:
  - name: jawOpenSmileReplace
    base: jawOpen
    regions: [ { region: corner, target: mouthSmileLeft, blend: replace } ]
  - name: jawOpenSmileAdd
    base: jawOpen
    regions: [ { region: corner, target: mouthSmileLeft, blend: add } ]
