#version 430
// kernels::nearest as a deterministic argmin: the entry other than exclude_id minimising (d2, id)
// lexicographically (a NaN distance never wins; +inf does, as on the CPU). Mode 0 reduces each
// work group's agents to one (d2, id) in shared memory; mode 1 reduces those partials in one
// group. A minimum under a total order: the answer does not depend on the reduction's shape.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Position { double pos[]; };   // x, y by agent
layout(std430, binding = 1) readonly buffer Active { uint active_bytes[]; };
layout(std430, binding = 2) buffer Partial { double part_d2[]; };         // d2 per group, then ids
layout(std430, binding = 3) buffer PartialId { int part_id[]; };

uniform uint n;          // mode 0: agents; mode 1: partials
uniform uint stride;
uniform int masked;
uniform int mode;
uniform int exclude_id;
uniform double qx, qy;

shared double s_d2[LOCAL_SIZE];
shared int s_id[LOCAL_SIZE];

// (a_d2, a_id) beats (b_d2, b_id): b_id < 0 is "none yet", NaN never beats anything.
bool better(double a_d2, int a_id, double b_d2, int b_id) {
  if (a_id < 0 || is_nan(a_d2)) return false;
  if (b_id < 0) return true;
  return a_d2 < b_d2 || (a_d2 == b_d2 && a_id < b_id);
}

void main() {
  const uint t = gl_LocalInvocationID.x;
  double d2 = 0.0lf;
  int id = -1;
  if (mode == 0) {
    const uint i = item_index();
    if (i < n && int(i) != exclude_id && (masked == 0 || SHOAL_BYTE(active_bytes, 0u, i) != 0u)) {
      precise double dx = pos[i] - qx;
      precise double dy = pos[stride + i] - qy;
      precise double dd = dx * dx + dy * dy;
      d2 = dd;
      id = is_nan(dd) ? -1 : int(i);
    }
  } else {
    for (uint j = t; j < n; j += uint(LOCAL_SIZE))
      if (better(part_d2[j], part_id[j], d2, id)) d2 = part_d2[j], id = part_id[j];
  }
  s_d2[t] = d2;
  s_id[t] = id;
  barrier();
  for (uint half_size = uint(LOCAL_SIZE) / 2u; half_size > 0u; half_size >>= 1u) {
    if (t < half_size && better(s_d2[t + half_size], s_id[t + half_size], s_d2[t], s_id[t])) {
      s_d2[t] = s_d2[t + half_size];
      s_id[t] = s_id[t + half_size];
    }
    barrier();
  }
  if (t == 0u) {
    const uint g = mode == 0 ? gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x : 0u;
    part_d2[g] = s_d2[0];
    part_id[g] = s_id[0];
  }
}
