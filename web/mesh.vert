#version 300 es
// One shader for every panel. Plain panels get positions morphed on the CPU in
// a_position. The engine-side masked blend (u_engine = 1) is what an engine does with
// the exported masks: a_position is the neutral mesh, a_from the base expression's
// delta, and, in two float data textures indexed by region and vertex (as engines keep
// morph data when there are more targets than vertex attributes), each region's step
// (its target minus the base, or its own delta under `blend: add`) and its `_MASK_*`
// weight; the overlap rule and strengths are applied here, per vertex, at draw time.
// With the UV mask textures (where the recipe bakes them, up to four regions) the
// weights are sampled at the vertex's UV instead.
precision highp float;
precision highp sampler2D;

// Regions a target may have in the engine-side blend.
const int MAX_REGIONS = 32;

in vec3 a_position;
in vec3 a_from;
in float a_heat;
in vec2 a_uv;

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_projection;
uniform int u_engine;
uniform float u_weight;
uniform float u_strength[MAX_REGIONS];
uniform int u_regions;
// 0 normalize, 1 add, 2 max (docs/recipe.md, `overlap`).
uniform int u_overlap;
uniform int u_hard;
// Region r's step for vertex i is texel r * u_vertices + i of u_steps (xyz), its weight
// the same texel of u_weights (x); texel k is at (k % u_dataWidth, k / u_dataWidth).
uniform sampler2D u_steps;
uniform sampler2D u_weights;
uniform int u_vertices;
uniform int u_dataWidth;
// Masks from the baked UV textures instead of u_weights (u_texMask = 1): region r's
// weight is the texel at a_uv of u_mask<r>, in the channel u_channel<r> picks (one-hot).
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

ivec2 texel(int r) {
  int k = r * u_vertices + gl_VertexID;
  return ivec2(k % u_dataWidth, k / u_dataWidth);
}

float uvMask(int r) {
  if (r == 0) return dot(textureLod(u_mask0, a_uv, 0.0), u_channel0);
  if (r == 1) return dot(textureLod(u_mask1, a_uv, 0.0), u_channel1);
  if (r == 2) return dot(textureLod(u_mask2, a_uv, 0.0), u_channel2);
  return dot(textureLod(u_mask3, a_uv, 0.0), u_channel3);
}

float mask(int r) {
  float m = u_texMask == 1 ? uvMask(r) : texelFetch(u_weights, texel(r), 0).x;
  return u_hard == 1 ? step(1.0, m) : m;
}

void main() {
  vec3 p = a_position;
  if (u_engine == 1) {
    // The overlap rule needs the sum (normalize) or the largest weight (max) first.
    float sum = 0.0;
    int best = 0;
    float largest = -1.0;
    for (int r = 0; r < MAX_REGIONS; r++) {
      if (r >= u_regions) break;
      float m = mask(r);
      sum += m;
      if (m > largest) {
        largest = m;
        best = r;
      }
    }
    float scale = u_overlap == 0 && sum > 1.0 ? 1.0 / sum : 1.0;
    vec3 d = a_from;
    for (int r = 0; r < MAX_REGIONS; r++) {
      if (r >= u_regions) break;
      if (u_overlap == 2 && r != best) continue;
      float k = u_strength[r] * scale * mask(r);
      if (k != 0.0) d += k * texelFetch(u_steps, texel(r), 0).xyz;
    }
    p += u_weight * d;
  }
  vec4 view = u_view * u_model * vec4(p, 1.0);
  v_view = view.xyz;
  v_heat = u_hard == 1 ? step(1.0, a_heat) : a_heat;
  gl_Position = u_projection * view;
}
