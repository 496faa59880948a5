# yaml-language-server: $schema=../../../schema/recipe.schema.json
#
# Interop recipe for ../shared/assets/vrm/cool_loops.vrm (VRM, skinned, 1 mesh): target
# names are kept in primitive extras ("blendShape1.vrc_v_aa", …).
version: 1
mesh: 0
regions:
  aa: { moving: { target: blendShape1.vrc_v_aa, min_relative: 0.001 } }
targets:
  - name: aaWithBlink
    base: blendShape16.vrc_blink
    regions: [ { region: aa, target: blendShape1.vrc_v_aa } ]
masks:
  - { of: aaWithBlink, attribute: float }
