#version 430
// The predator's captures (Navigator::predator_step): every agent of this step's cell list (the
// active ones) within the capture radius of the predator, d2 = dx*dx + dy*dy <= radius^2 with
// d = x - q as kernels::for_each_within computes it, is caught once (counted by an atomicAdd of
// ones: order-free) and, when the scene removes captured agents, its mode becomes kCaptured.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };  // x, y, ...
layout(std430, binding = 1) readonly buffer Active { uint active_bytes[]; };  // bytes of this step
layout(std430, binding = 2) buffer Caught { uint caught[]; };           // bytes
layout(std430, binding = 3) buffer Modes { uint modes[]; };             // bytes
layout(std430, binding = 4) buffer Count { uint new_captures; };

uniform uint n;
uniform uint stride;
uniform double qx, qy;
uniform double r2;  // radius * radius
uniform int remove_captured;

void main() {
  const uint i = item_index();
  if (i >= n || SHOAL_BYTE(active_bytes, 0u, i) == 0u) return;
  precise double dx = plant[i] - qx;
  precise double dy = plant[stride + i] - qy;
  precise double d2 = dx * dx + dy * dy;
  if (!(d2 <= r2)) return;
  const uint sh = (i & 3u) * 8u;
  if (((atomicOr(caught[i >> 2], 1u << sh) >> sh) & 0xffu) == 0u) atomicAdd(new_captures, 1u);
  if (remove_captured != 0) {
    atomicAnd(modes[i >> 2], ~(0xffu << sh));
    atomicOr(modes[i >> 2], 2u << sh);
  }
}
