#version 430
// kernels::neighbors on the GPU cell list, one invocation per entry (sorted order, so neighbouring
// invocations read the same cells): the N_MAX nearest other entries with d2 <= radius^2, by
// (d2, id). The kept set and its order are a function of the candidate set alone, and the window
// is the CPU's (same pad, same cell mapping), so the rows are the CPU's.
#include "grid.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 3) readonly buffer Start { uint start[]; };            // table + 1
layout(std430, binding = 6) readonly buffer EntryPos { double entry_pos[]; };   // x, y
layout(std430, binding = 7) readonly buffer EntryInt { int entry_int[]; };      // id, cx, cy
layout(std430, binding = 8) writeonly buffer Rows { int rows[]; };              // n * N_MAX, by id
layout(std430, binding = 9) buffer Counts { uint counts[]; };                   // bytes by id, zeroed

uniform uint table;  // start[table] = entries
uniform uint entry_stride;
uniform int log2_table;
uniform double inv_cell;
uniform double radius;

// After the buffers and uniforms it reads:
#include "grid_window.glsl"

double best_d2[N_MAX];
int best_id[N_MAX];
uint kept = 0u;
double r2;
double qx, qy;
int self_id;

bool before(double a_d2, int a_id, double b_d2, int b_id) { return a_d2 < b_d2 || (a_d2 == b_d2 && a_id < b_id); }

// The TopK::offer of neighbors.cpp.
void offer(double d2, int id) {
  if (kept == uint(N_MAX) && !before(d2, id, best_d2[N_MAX - 1], best_id[N_MAX - 1])) return;
  uint j = kept < uint(N_MAX) ? kept++ : uint(N_MAX) - 1u;
  while (j > 0u && before(d2, id, best_d2[j - 1u], best_id[j - 1u])) {
    best_d2[j] = best_d2[j - 1u];
    best_id[j] = best_id[j - 1u];
    --j;
  }
  best_d2[j] = d2;
  best_id[j] = id;
}

uint m;

void test_entry(uint e) {
  const int id = entry_int[e];
  if (id == self_id) return;
  precise double dx = entry_pos[e] - qx;
  precise double dy = entry_pos[entry_stride + e] - qy;
  precise double d2 = dx * dx + dy * dy;
  if (d2 <= r2) offer(d2, id);
}

void window_visit(uint s) { test_entry(s); }

void main() {
  m = start[table];
  const uint s = item_index();
  if (s >= m) return;
  self_id = entry_int[s];
  qx = entry_pos[s];
  qy = entry_pos[entry_stride + s];
  precise double rr = radius * radius;
  r2 = rr;
  for_each_in_window(qx, qy, radius);
  const uint row = uint(self_id) * uint(N_MAX);
  for (uint j = 0u; j < uint(N_MAX); ++j) rows[row + j] = j < kept ? best_id[j] : -1;
  if (kept > 0u) atomicOr(counts[uint(self_id) >> 2], kept << ((uint(self_id) & 3u) * 8u));
}
