# yaml-language-server: $schema=../schema/recipe.schema.json
#
# Left/right splits of symmetric shapes: each half of the face takes the
# shape, the other half stays neutral. Made for the procedural head (mesh
# "Head": metres, Y up, facing +Z, the character's left toward +X).
#
# Half-spaces include their plane, so nodes on the centre line belong to both
# halves; each half's falloff also reaches a few rings across it. Driving both
# halves at 1 therefore moves a narrow band at the centre more than the
# original shape does: a small fixed ring count keeps that band narrow.
version: 1
mesh: Head
defaults:
  falloff: { rings: { fixed: 3 }, curve: smoothstep, refine: none }
regions:
  left:
    half_space: { point: [0, 0, 0], normal: [1, 0, 0] }
  right:
    half_space: { point: [0, 0, 0], normal: [-1, 0, 0] }
targets:
  - name: surpriseLeft
    regions: [ { region: left, target: surprise } ]
  - name: surpriseRight
    regions: [ { region: right, target: surprise } ]
  - name: mouthPuckerLeft
    regions: [ { region: left, target: mouthPucker } ]
  - name: mouthPuckerRight
    regions: [ { region: right, target: mouthPucker } ]
