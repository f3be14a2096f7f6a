#version 430
// The lowest agent id with a flag byte raised, as an atomicMin over the packed flag words
// (order-free), so the host reads one value per step instead of the flag column.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Flags { uint flags[]; };  // bytes, four to a word
layout(std430, binding = 1) buffer Result { uint first; };             // 0xffffffff: none

uniform uint n;  // agents

void main() {
  const uint w = item_index();
  if (w >= (n + 3u) / 4u) return;
  const uint word = flags[w];
  if (word == 0u) return;
  for (uint b = 0u; b < 4u; ++b)
    if (((word >> (b * 8u)) & 0xffu) != 0u) {
      atomicMin(first, 4u * w + b);
      return;
    }
}
