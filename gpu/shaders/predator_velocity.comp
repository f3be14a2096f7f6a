#version 430
// (4.33): each agent's estimate of the predator's velocity from the change of its predator
// estimate over the step, v^p = (w^p - w^p_prev) * (1 / dt), as Navigator::navigate_fleet.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Pred { double wp[]; };       // wp_x, wp_y
layout(std430, binding = 1) readonly buffer Prev { double wp_prev[]; };  // wp_prev_x, wp_prev_y
layout(std430, binding = 2) buffer Nav { double nav[]; };                // out: vp_x, vp_y (columns 0, 1)

uniform uint n;
uniform uint stride;
uniform double inv_dt;  // 1 / dt, computed as the CPU does

void main() {
  const uint i = item_index();
  if (i >= n) return;
  precise double vx = (wp[i] - wp_prev[i]) * inv_dt;
  precise double vy = (wp[stride + i] - wp_prev[stride + i]) * inv_dt;
  nav[i] = vx;
  nav[stride + i] = vy;
}
