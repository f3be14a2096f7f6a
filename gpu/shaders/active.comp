#version 430
// The active bytes of a navigation step (1 = not captured), one invocation per word of four
// agents, from the mode bytes: Navigator::navigate_fleet's first loop.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Modes { uint modes[]; };
layout(std430, binding = 1) writeonly buffer Active { uint active_bytes[]; };

uniform uint n;  // agents

void main() {
  const uint w = item_index();
  if (w >= (n + 3u) / 4u) return;
  uint out_word = 0u;
  for (uint b = 0u; b < 4u; ++b) {
    const uint i = 4u * w + b;
    if (i < n && SHOAL_BYTE(modes, 0u, i) != 2u) out_word |= 1u << (b * 8u);
  }
  active_bytes[w] = out_word;
}
