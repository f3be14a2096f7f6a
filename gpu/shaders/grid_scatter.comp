#version 430
// Pass 2 of the GPU cell list: each active agent takes a slot of its bucket's range. The slot an
// invocation gets depends on timing, so this is only a staging order: grid_order.comp then puts
// every bucket's agents in id order, which is what the CPU's stable counting sort gives.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 2) readonly buffer BucketOf { uint bucket_of[]; };
layout(std430, binding = 3) readonly buffer Start { uint start[]; };   // table + 1
layout(std430, binding = 4) buffer Cursor { uint cursor[]; };          // table, zeroed
layout(std430, binding = 5) writeonly buffer Staged { uint staged[]; };

uniform uint n;
uniform int reverse;  // a test hook: stage each bucket back to front (the final order must not change)

void main() {
  const uint i = item_index();
  if (i >= n) return;
  const uint b = bucket_of[i];
  if (b == 0xffffffffu) return;
  const uint k = atomicAdd(cursor[b], 1u);
  staged[reverse != 0 ? start[b + 1u] - 1u - k : start[b] + k] = i;
}
