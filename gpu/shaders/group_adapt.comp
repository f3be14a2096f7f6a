#version 430
// kernels::group_adapt_range: the adapt line of the group velocity (4.23),
// psi_k = (1 - mu_v) v^g_k + mu_v v_k, one invocation per agent.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Group { double vg[]; };      // vg_x, vg_y
layout(std430, binding = 1) readonly buffer Velocity { double vel[]; };  // v_x, v_y
layout(std430, binding = 3) writeonly buffer Psi { double psi[]; };      // psi_x, psi_y

uniform uint n;
uniform uint stride;
uniform double mu_v;

void main() {
  const uint k = item_index();
  if (k >= n) return;
  precise double keep = 1.0lf - mu_v;
  precise double px = keep * vg[k] + mu_v * vel[k];
  precise double py = keep * vg[stride + k] + mu_v * vel[stride + k];
  psi[k] = px;
  psi[stride + k] = py;
}
