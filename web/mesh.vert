#version 300 es
// One shader for every panel. Plain panels get positions morphed on the CPU in
// a_position. The engine-side masked blend (u_engine = 1) is what an engine does with
// the exported masks: a_position is the neutral mesh, a_from the base expression's
// delta, a_step<r> each region's step (its target minus the base, or its own delta under
// `blend: add`), and a_masks the `_MASK_*` weights of up to four regions; the overlap
// rule and strengths are applied here, per vertex, at draw time. With the UV mask
// textures (where the recipe bakes them) the weights are sampled at the vertex's UV
// instead.
precision highp float;

in vec3 a_position;
in vec3 a_from;
in vec3 a_step0;
in vec3 a_step1;
in vec3 a_step2;
in vec3 a_step3;
in vec4 a_masks;
in float a_heat;
in vec2 a_uv;

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_projection;
uniform int u_engine;
uniform float u_weight;
uniform vec4 u_strength;
uniform int u_regions;
// 0 normalize, 1 add, 2 max (docs/recipe.md, `overlap`).
uniform int u_overlap;
uniform int u_hard;
// Masks from the baked UV textures instead of a_masks (u_texMask = 1): region r's weight
// is the texel at a_uv of u_mask<r>, in the channel u_channel<r> picks (one-hot).
uniform int u_texMask;
uniform sampler2D u_mask0;
uniform sampler2D u_mask1;
uniform sampler2D u_mask2;
uniform sampler2D u_mask3;
uniform vec4 u_channel0;
uniform vec4 u_channel1;
uniform vec4 u_channel2;
uniform vec4 u_channel3;

out vec3 v_view;
out float v_heat;

vec4 effective(vec4 m) {
  if (u_hard == 1) m = step(vec4(1.0), m);
  for (int r = 0; r < 4; r++) {
    if (r >= u_regions) m[r] = 0.0;
  }
  if (u_overlap == 0) {
    float sum = m.x + m.y + m.z + m.w;
    if (sum > 1.0) m /= sum;
  } else if (u_overlap == 2) {
    int best = 0;
    for (int r = 1; r < 4; r++) {
      if (m[r] > m[best]) best = r;
    }
    for (int r = 0; r < 4; r++) {
      if (r != best) m[r] = 0.0;
    }
  }
  return m;
}

void main() {
  vec3 p = a_position;
  if (u_engine == 1) {
    vec4 masks = a_masks;
    if (u_texMask == 1) {
      masks = vec4(
        dot(textureLod(u_mask0, a_uv, 0.0), u_channel0),
        dot(textureLod(u_mask1, a_uv, 0.0), u_channel1),
        dot(textureLod(u_mask2, a_uv, 0.0), u_channel2),
        dot(textureLod(u_mask3, a_uv, 0.0), u_channel3));
    }
    vec4 k = u_strength * effective(masks);
    vec3 d = a_from + k.x * a_step0 + k.y * a_step1 + k.z * a_step2 + k.w * a_step3;
    p += u_weight * d;
  }
  vec4 view = u_view * u_model * vec4(p, 1.0);
  v_view = view.xyz;
  v_heat = u_hard == 1 ? step(1.0, a_heat) : a_heat;
  gl_Position = u_projection * view;
}
