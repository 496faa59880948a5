#version 300 es
// Flat shading from the screen-space derivatives of the view position: the normal
// follows the displayed positions in every mode, morphed on the CPU or in the vertex
// shader alike, so the baked and the engine-side panels are lit the same way.
precision highp float;

in vec3 v_view;
in float v_heat;

uniform int u_heatOn;

out vec4 fragColor;

// The preview's colours: grey where w = 0, the selection blue at w = 1.
const vec3 GREY = vec3(0.7);
const vec3 BLUE = vec3(40.0, 90.0, 230.0) / 255.0;

void main() {
  vec3 n = normalize(cross(dFdx(v_view), dFdy(v_view)));
  vec3 light = normalize(vec3(0.35, 0.45, 1.0));
  float lambert = abs(dot(n, light));
  vec3 albedo = u_heatOn == 1 ? mix(GREY, BLUE, clamp(v_heat, 0.0, 1.0)) : GREY;
  fragColor = vec4(albedo * (0.3 + 0.7 * lambert), 1.0);
}
