# yaml-language-server: $schema=../schema/recipe.schema.json
#
# The paper's Fig. 7: a yawning face whose mouth comes from the disgusted one
# gives a scream. Made for the procedural head (mesh "Head": metres, Y up,
# facing +Z, the character's left toward +X); the region is approximate, and
# the falloff grows it where disgust moves the face most.
version: 1
mesh: Head
defaults:
  # The paper's method, spelt out: rings from eq. 7 (in units of D), sine
  # transition curve, refinement by eq. 9. Yawn and disgust differ by up to a
  # fifth of the head's size at the mouth's border, where eq. 7 gives 40+ rings
  # — on this 10k mesh, nearly the whole head — so `scale` keeps the falloff
  # to the lower face.
  falloff: { rings: paper, scale: 0.25, curve: sine, refine: hausdorff }
regions:
  # The lips and the skin right around them.
  mouth:
    sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 }
targets:
  - name: scream
    base: yawn
    regions:
      - { region: mouth, target: disgust }
masks:
  # _MASK_scream_mouth, for engines that blend the two shapes themselves.
  - { of: scream, attribute: float }
