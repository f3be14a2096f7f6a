#version 430
// Pass 1 of the GPU cell list: each active agent's bucket, and the bucket sizes. The counts are
// sums of ones (atomicAdd), whose result does not depend on the order the invocations run in.
#include "grid.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Position { double pos[]; };   // x, y
layout(std430, binding = 1) readonly buffer Active { uint active_bytes[]; };
layout(std430, binding = 2) writeonly buffer BucketOf { uint bucket_of[]; };
layout(std430, binding = 3) buffer Count { uint count[]; };               // table + 1, zeroed

uniform uint n;
uniform uint stride;
uniform int masked;
uniform int log2_table;
uniform double inv_cell;

void main() {
  const uint i = item_index();
  if (i >= n) return;
  if (masked != 0 && SHOAL_BYTE(active_bytes, 0u, i) == 0u) {
    bucket_of[i] = 0xffffffffu;
    return;
  }
  const uint b = cell_bucket(cell_coord(pos[i], inv_cell), cell_coord(pos[stride + i], inv_cell), log2_table);
  bucket_of[i] = b;
  atomicAdd(count[b], 1u);
}
