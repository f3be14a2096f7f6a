#version 430
// The numerical guard's pass on the device: the lowest agent id with a non-finite value in any
// double column of the state the device holds (the substep kernel's columns and, with navigation,
// the estimates, the velocities, the previous predator estimate and the evasion anchors), as an
// atomicMin (order-free). Only that id comes back; when there is one, the host reads the state
// back and names the column and the value as the CPU backend does (sim::find_non_finite).
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };    // 5 columns
layout(std430, binding = 1) readonly buffer Reference { double ref[]; };  // 5
layout(std430, binding = 2) readonly buffer Drive { double drive[]; };    // 4
layout(std430, binding = 3) readonly buffer Inputs { double inputs[]; };  // 3
#if NAVIGATION
layout(std430, binding = 4) readonly buffer Food { double wf[]; };          // 2
layout(std430, binding = 5) readonly buffer Pred { double wp[]; };          // 2
layout(std430, binding = 6) readonly buffer Group { double vg[]; };         // 2
layout(std430, binding = 7) readonly buffer Velocity { double vel[]; };     // 2
layout(std430, binding = 8) readonly buffer Nav { double nav[]; };          // 4 (2, 3: the anchors)
layout(std430, binding = 9) readonly buffer Prev { double wp_prev[]; };     // 2
#endif
layout(std430, binding = 10) buffer Result { uint first; };  // 0xffffffff: none

uniform uint n;
uniform uint stride;

void main() {
  const uint i = item_index();
  if (i >= n) return;
  bool ok = true;
  for (uint c = 0u; c < 5u; ++c) ok = ok && is_finite(plant[c * stride + i]) && is_finite(ref[c * stride + i]);
  for (uint c = 0u; c < 4u; ++c) ok = ok && is_finite(drive[c * stride + i]);
  for (uint c = 0u; c < 3u; ++c) ok = ok && is_finite(inputs[c * stride + i]);
#if NAVIGATION
  for (uint c = 0u; c < 2u; ++c) {
    ok = ok && is_finite(wf[c * stride + i]) && is_finite(wp[c * stride + i]) && is_finite(vg[c * stride + i]);
    ok = ok && is_finite(vel[c * stride + i]) && is_finite(nav[(c + 2u) * stride + i]) &&
         is_finite(wp_prev[c * stride + i]);
  }
#endif
  if (!ok) atomicMin(first, i);
}
