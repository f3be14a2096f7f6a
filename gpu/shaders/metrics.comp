#version 430
// The metrics' block partials (sim::MetricsPartial) on the device, bitwise cpu_metrics': the same
// blocks of kernels::kBlock agents or grid entries, each summed in the CPU's order by one
// invocation, the per-agent terms from kernels/metrics_agent.hpp (one source with the CPU). The
// host reads the partials back and combines them with the CPU's own code (metrics_from_partials).
//   PASS 0: one invocation per agent block: modes, centroid, reach, polarisation, tracking errors,
//           predator distance, the spacing over the neighbour rows (in id order).
//   PASS 1: one invocation per grid entry: its half window of pairs within R (kernels' grid_pairs:
//           the later entries of its own cell row, every entry of the rows above), their minimum
//           d2 and the pairs closer than the safety distance, and the joins of the union-find
//           over entries (roots hang under the smaller root by compare-and-swap; the partition,
//           and so the root count, does not depend on the order).
//   PASS 3 (first of the entry passes): every entry its own set.
//   PASS 2: one invocation per entry block: the block's pair minimum and count, and its roots
//           (after every join).
#include "grid.glsl"
#include "kernels/metrics_agent.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };          // x, y, theta, cos, sin
layout(std430, binding = 1) readonly buffer Reference { double reference[]; };  // xd, yd, thetad, ...
layout(std430, binding = 2) readonly buffer Inputs { double inputs[]; };        // u1, u2, x3
layout(std430, binding = 3) readonly buffer Modes { uint mode_bytes[]; };
layout(std430, binding = 4) readonly buffer Start { uint start[]; };            // table + 1
layout(std430, binding = 5) readonly buffer EntryPos { double entry_pos[]; };   // x, y
layout(std430, binding = 6) readonly buffer EntryInt { int entry_int[]; };      // id, cx, cy
layout(std430, binding = 7) readonly buffer Rows { int rows[]; };               // n * n_max, by id
layout(std430, binding = 8) coherent buffer Parent { int parent[]; };           // by entry
layout(std430, binding = 9) buffer EntryPairs { double entry_pairs[]; };        // min d2, close: by entry
layout(std430, binding = 10) buffer Parts { double part[]; };                   // PART_FIELDS per block

uniform uint n;             // agents
uniform uint stride;        // of the state columns
uniform uint entries;       // grid entries (start[table])
uniform uint entry_stride;
uniform uint table;
uniform int log2_table;
uniform double inv_cell;
uniform uint blocks;        // of this pass
uniform uint block_size;    // kernels::kBlock
uniform uint part_offset;   // the first partial this pass writes
uniform uint n_max;
uniform double range, safety2, spacing, epsilon;
uniform double food_x, food_y, reach2;
uniform int predator;
uniform double predator_x, predator_y;

const uint kCaptured = 2u, kEvade = 1u;

// After the buffers and uniforms it reads: the cell rows' walk (scan_row), shared with the queries.
#include "grid_window.glsl"
const double kInf = packDouble2x32(uvec2(0u, 0x7ff00000u));

// The fields of MetricsPartial (sim/metrics.hpp), stored at the offsets PART_<FIELD> the host
// defines from the output schema (kMetricsPartialFields, sim/output_schema.hpp).
precise double cx_ = 0.0lf, cy_ = 0.0lf, vx_ = 0.0lf, vy_ = 0.0lf, vsum_ = 0.0lf, zx2_ = 0.0lf, zy2_ = 0.0lf,
               zt2_ = 0.0lf;
double min_pred2_ = kInf, min_pair2_ = kInf;
precise double spacing_sum_ = 0.0lf;
precise double spacing_acc[8] = double[8](0.0lf, 0.0lf, 0.0lf, 0.0lf, 0.0lf, 0.0lf, 0.0lf, 0.0lf);
uint reached_ = 0u, active_ = 0u, forage_ = 0u, evade_ = 0u, captured_ = 0u, close_ = 0u, spacing_pairs_ = 0u;
uint roots_ = 0u, in_band_ = 0u;

void store(uint b) {
  const uint o = PART_FIELDS * (part_offset + b);
  part[o + PART_CX] = cx_, part[o + PART_CY] = cy_, part[o + PART_VX] = vx_, part[o + PART_VY] = vy_;
  part[o + PART_VSUM] = vsum_, part[o + PART_ZX2] = zx2_, part[o + PART_ZY2] = zy2_, part[o + PART_ZT2] = zt2_;
  part[o + PART_MIN_PRED2] = min_pred2_, part[o + PART_MIN_PAIR2] = min_pair2_;
  part[o + PART_SPACING_SUM] = spacing_sum_, part[o + PART_REACHED] = double(reached_);
  part[o + PART_ACTIVE] = double(active_), part[o + PART_FORAGE] = double(forage_);
  part[o + PART_EVADE] = double(evade_), part[o + PART_CAPTURED] = double(captured_);
  part[o + PART_CLOSE] = double(close_), part[o + PART_SPACING_PAIRS] = double(spacing_pairs_);
  part[o + PART_ROOTS] = double(roots_), part[o + PART_IN_BAND] = double(in_band_);
}

// std::min(a, b): b replaces a only when it compares below.
double min_of(double a, double b) { return b < a ? b : a; }

int find(int a) {
  for (;;) {
    const int p = parent[a];
    if (p == a) return a;
    const int g = parent[p];
    if (g != p) atomicCompSwap(parent[a], p, g);  // path halving
    a = g;
  }
}

void join(int a, int b) {
  for (;;) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) {
      const int t = a;
      a = b, b = t;
    }
    if (atomicCompSwap(parent[a], a, b) == a) return;  // a, the larger root, under b
  }
}

uint mode_of(uint i) { return SHOAL_BYTE(mode_bytes, 0u, i); }

void agent_block(uint b) {
  const uint end = min(n, (b + 1u) * block_size);
  for (uint i = b * block_size; i < end; ++i) {
    const uint m = mode_of(i);
    if (m == kCaptured) {
      ++captured_;
      continue;
    }
    if (m == kEvade) ++evade_;
    else ++forage_;
    ++active_;
    const double x = plant[i], y = plant[stride + i];
    cx_ += x;
    cy_ += y;
    precise double fx = x - food_x;
    precise double fy = y - food_y;
    precise double f2 = fx * fx + fy * fy;
    if (f2 <= reach2) ++reached_;
    double vx, vy, zx, zy, zt;
    const double u1 = inputs[i];
    metrics_agent_terms(x, y, plant[2u * stride + i], u1, reference[i], reference[stride + i],
                        reference[2u * stride + i], vx, vy, zx, zy, zt);
    vx_ += vx;
    vy_ += vy;
    vsum_ += abs(u1);
    precise double zx2 = zx * zx;
    precise double zy2 = zy * zy;
    precise double zt2 = zt * zt;
    zx2_ += zx2;
    zy2_ += zy2;
    zt2_ += zt2;
    if (predator != 0) {
      precise double dx = x - predator_x;
      precise double dy = y - predator_y;
      precise double d2 = dx * dx + dy * dy;
      min_pred2_ = min_of(min_pred2_, d2);
    }
    // The spacing over the agent's neighbour row: slot j into accumulator j % 8 (sim/metrics.cpp).
    for (uint j = 0u; j < n_max; ++j) {
      const int l = rows[i * n_max + j];
      if (l < 0) break;
      const double err = metrics_spacing_err(x, y, plant[uint(l)], plant[stride + uint(l)], spacing);
      spacing_acc[j % 8u] += err;
      if (err <= epsilon) ++in_band_;
      ++spacing_pairs_;
    }
  }
  for (uint k = 0u; k < 8u; ++k) spacing_sum_ += spacing_acc[k];
  store(b);
}

// One grid entry's half window of pairs (kernels' grid_pairs): the query's state for window_visit.
uint g_k;
int g_own;
double g_qx, g_qy, g_r2, g_lo;
uint g_close;

void window_visit(uint t) {
  if (entry_int[2u * entry_stride + t] == g_own && t <= g_k) return;  // own row: the later entries only
  precise double dx = entry_pos[t] - g_qx;
  precise double dy = entry_pos[entry_stride + t] - g_qy;
  precise double d2 = dx * dx + dy * dy;
  if (!(d2 < g_r2)) return;
  g_lo = min_of(g_lo, d2);
  if (d2 < safety2) ++g_close;
  join(int(g_k), int(t));
}

void entry_pairs_of(uint k) {
  g_k = k, g_lo = kInf, g_close = 0u;
  const int i = entry_int[k];
  if (mode_of(uint(i)) != kCaptured) {
    precise double r2 = range * range;
    g_r2 = r2;
    g_qx = entry_pos[k], g_qy = entry_pos[entry_stride + k];
    precise double px = window_pad(g_qx, range), py = window_pad(g_qy, range);
    precise double qx0 = g_qx - px, qx1 = g_qx + px, qy1 = g_qy + py;
    const int x0 = cell_coord(qx0, inv_cell), x1 = cell_coord(qx1, inv_cell);
    const int y1 = cell_coord(qy1, inv_cell);
    g_own = entry_int[2u * entry_stride + k];
    for (int row = g_own; row <= y1; ++row) scan_row(row, x0, x1);
  }
  entry_pairs[k] = g_lo;
  entry_pairs[entry_stride + k] = double(g_close);
}

void entry_block(uint b) {
  const uint end = min(entries, (b + 1u) * block_size);
  for (uint k = b * block_size; k < end; ++k) {
    min_pair2_ = min_of(min_pair2_, entry_pairs[k]);
    close_ += uint(entry_pairs[entry_stride + k]);
    if (mode_of(uint(entry_int[k])) != kCaptured && parent[k] == int(k)) ++roots_;  // a root
  }
  store(b);
}

void main() {
  const uint g = item_index();
#if PASS == 0
  if (g < blocks) agent_block(g);
#elif PASS == 1
  if (g < entries) entry_pairs_of(g);
#elif PASS == 2
  if (g < blocks) entry_block(g);
#else
  if (g < entries) parent[g] = int(g);
#endif
}
