#version 430
// Pass 3 of the GPU cell list: each staged entry's final place is its bucket's start plus its rank
// by id among the bucket's entries, so entries end sorted by (bucket, id) exactly as the CPU's
// stable counting sort leaves them, whatever order the scatter staged them in. Cost: O(size) per
// entry, O(size^2) per bucket (a bucket holds one cell of about n / T agents on average).
#include "grid.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Position { double pos[]; };      // x, y by agent
layout(std430, binding = 2) readonly buffer BucketOf { uint bucket_of[]; };
layout(std430, binding = 3) readonly buffer Start { uint start[]; };
layout(std430, binding = 5) readonly buffer Staged { uint staged[]; };
layout(std430, binding = 6) writeonly buffer EntryPos { double entry_pos[]; };  // x, y by entry
layout(std430, binding = 7) writeonly buffer EntryInt { int entry_int[]; };     // id, cx, cy by entry

uniform uint table;         // start[table] = entries (active agents)
uniform uint stride;        // of the agent columns
uniform uint entry_stride;  // of the entry columns
uniform double inv_cell;

void main() {
  const uint p = item_index();
  if (p >= start[table]) return;
  const uint id = staged[p];
  const uint b = bucket_of[id];
  const uint s0 = start[b], s1 = start[b + 1u];
  uint rank = 0u;
  for (uint q = s0; q < s1; ++q) rank += staged[q] < id ? 1u : 0u;
  const uint dst = s0 + rank;
  const double x = pos[id], y = pos[stride + id];
  entry_pos[dst] = x;
  entry_pos[entry_stride + dst] = y;
  entry_int[dst] = int(id);
  entry_int[entry_stride + dst] = cell_coord(x, inv_cell);
  entry_int[2u * entry_stride + dst] = cell_coord(y, inv_cell);
}
