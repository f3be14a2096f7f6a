#version 430
// An exclusive prefix sum of 32-bit counts in blocks of 4 * LOCAL_SIZE, in place: mode 0 scans
// each block and writes its total to sums[block]; mode 1 adds the scanned block totals back.
// Integer sums, so exact whatever the order; the caller recurses on sums until one block is left.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) buffer Data { uint data[]; };
layout(std430, binding = 1) buffer Sums { uint sums[]; };

uniform uint len;
uniform int mode;

shared uint partial[LOCAL_SIZE];

void main() {
  const uint t = gl_LocalInvocationID.x;
  const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  const uint base = block * 4u * uint(LOCAL_SIZE) + 4u * t;
  if (mode == 1) {
    const uint add = sums[block];
    for (uint j = 0u; j < 4u; ++j)
      if (base + j < len) data[base + j] += add;
    return;
  }
  uint v[4];
  uint total = 0u;
  for (uint j = 0u; j < 4u; ++j) {
    v[j] = base + j < len ? data[base + j] : 0u;
    total += v[j];
  }
  partial[t] = total;
  barrier();
  // Hillis-Steele inclusive scan of the per-thread totals.
  for (uint off = 1u; off < uint(LOCAL_SIZE); off <<= 1u) {
    const uint add = t >= off ? partial[t - off] : 0u;
    barrier();
    partial[t] += add;
    barrier();
  }
  uint run = t > 0u ? partial[t - 1u] : 0u;
  for (uint j = 0u; j < 4u; ++j) {
    if (base + j < len) data[base + j] = run;
    run += v[j];
  }
  if (t == uint(LOCAL_SIZE) - 1u) sums[block] = partial[t];
}
