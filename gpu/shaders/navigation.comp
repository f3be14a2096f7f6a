#version 430
// kernels::navigation_range on the GPU, one invocation per agent. The per-agent rules (areas,
// evasion, the food pull, the sides of Table 4.2, the combination (4.24) and the reference (5.1))
// are kernels/navigation_agent.hpp itself, the file the CPU kernel includes; what is GLSL here is
// the memory access: the agent's columns in and out, the loop over its neighbour row for the
// potential field (in the row's order, as on the CPU), and the reunion search (4.14) over the
// device cell list with the CPU's window. That search's result does not depend on the order it
// visits the cells in (a bit OR of sides, then a (d2, id) minimum per side), so the bits are the
// CPU's. tests/test_gpu_kernels.cpp (GpuNavigation.*) checks it.
#include "grid.glsl"
#include "kernels/navigation_agent.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };       // x, y, theta, ...
layout(std430, binding = 1) readonly buffer Food { double wf[]; };           // wf_x, wf_y
layout(std430, binding = 2) readonly buffer Pred { double wp[]; };           // wp_x, wp_y
layout(std430, binding = 3) buffer Nav { double nav[]; };                    // vp_x, vp_y, evade_x0, evade_y0
layout(std430, binding = 4) readonly buffer Group { double vg[]; };          // vg_x, vg_y
layout(std430, binding = 5) buffer Velocity { double vel[]; };               // v_x, v_y
layout(std430, binding = 6) readonly buffer Rows { int rows[]; };            // n * n_max ids
layout(std430, binding = 7) readonly buffer Counts { uint counts[]; };       // bytes
layout(std430, binding = 8) readonly buffer Start { uint start[]; };         // table + 1
layout(std430, binding = 9) readonly buffer EntryPos { double entry_pos[]; };  // x, y by entry
layout(std430, binding = 10) readonly buffer EntryInt { int entry_int[]; };    // id, cx, cy by entry
layout(std430, binding = 11) buffer Drive { double drive[]; };               // vd, wd, delta_x, delta_y
layout(std430, binding = 12) buffer Reference { double ref[]; };             // xd, yd, thetad, ...
layout(std430, binding = 13) buffer Modes { uint modes[]; };                 // Mode bytes
layout(std430, binding = 14) buffer Flags { uint flags[]; };                 // Flag bytes (OR-ed)

uniform uint n;
uniform uint stride;        // every agent column's
uniform uint n_max;
uniform uint table;         // the grid's buckets; start[table] = entries
uniform uint entry_stride;
uniform int log2_table;
uniform double inv_cell;
uniform double dt, r_p, spacing, reunion_range, range, alpha, beta, lambda, gamma, v_max, food_softening;
uniform double v_e, theta_c, predator_theta, exit_margin;
uniform int predator, replan, side_from_truth;

// After the buffers and uniforms it reads:
#include "grid_window.glsl"

const uint kCaptured = 2u;
const uint kAllSides = 7u;  // front, left, right (nav_sides)

double px(uint i) { return plant[i]; }
double py(uint i) { return plant[stride + i]; }

// The query of kernels::for_each_within around (qx, qy): entries with d2 <= r2, d = entry - q.
// `pass` 0 ORs the sides of those within `sense` into g_covered; pass 1 keeps, per edge side, the
// nearest by (d2, id). Neither depends on the visiting order.
uint g_covered;
uint g_edges;
double g_best_d2[3];
int g_best_id[3];
double g_best_dx[3], g_best_dy[3];
int g_self;
double g_fx, g_fy;

void visit(uint s, double qx, double qy, double r2, int pass) {
  const int id = entry_int[s];
  precise double dx = entry_pos[s] - qx;
  precise double dy = entry_pos[entry_stride + s] - qy;
  precise double d2 = dx * dx + dy * dy;
  if (!(d2 <= r2) || id == g_self || !(d2 > 0.0lf)) return;
  const uint sd = uint(nav_sides(g_fx, g_fy, dx, dy));
  if (pass == 0) {
    g_covered |= sd;
    return;
  }
  const uint e = sd & g_edges;
  for (int b = 0; b < 3; ++b) {
    if ((e & (1u << uint(b))) == 0u) continue;
    if (d2 < g_best_d2[b] || (d2 == g_best_d2[b] && id < g_best_id[b])) {
      g_best_d2[b] = d2;
      g_best_id[b] = id;
      g_best_dx[b] = dx;
      g_best_dy[b] = dy;
    }
  }
}

double g_qx, g_qy, g_r2;
int g_pass;
void window_visit(uint s) { visit(s, g_qx, g_qy, g_r2, g_pass); }

void for_each_within(double qx, double qy, double radius, int pass) {
  if (start[table] == 0u || !(radius >= 0.0lf)) return;
  precise double r2 = radius * radius;
  g_qx = qx, g_qy = qy, g_r2 = r2, g_pass = pass;
  for_each_in_window(qx, qy, radius);
}

// kernels::reunion.
void reunion(uint k, double fx, double fy, out double bx, out double by) {
  bx = 0.0lf;
  by = 0.0lf;
  if (reunion_range <= 0.0lf) return;
  g_self = int(k);
  g_fx = fx;
  g_fy = fy;
  g_covered = 0u;
  const double xk = px(k), yk = py(k);
  precise double sense2 = range * range;
  const uint c = SHOAL_BYTE(counts, 0u, k);
  for (uint j = 0u; j < c; ++j) {
    const uint l = uint(rows[k * n_max + j]);
    precise double dx = px(l) - xk, dy = py(l) - yk;
    precise double d2 = dx * dx + dy * dy;
    if (l != k && d2 > 0.0lf && d2 <= sense2) g_covered |= uint(nav_sides(fx, fy, dx, dy));
  }
  if (g_covered != kAllSides) for_each_within(xk, yk, range, 0);
  g_edges = ~g_covered & kAllSides;
  if (g_edges == 0u) return;
  const double kInf = packDouble2x32(uvec2(0u, 0x7ff00000u));
  for (int b = 0; b < 3; ++b) {
    g_best_d2[b] = kInf;
    g_best_id[b] = -1;
    g_best_dx[b] = 0.0lf;
    g_best_dy[b] = 0.0lf;
  }
  for_each_within(xk, yk, reunion_range, 1);
  int found = 0;
  precise double sx = 0.0lf, sy = 0.0lf;
  for (int b = 0; b < 3; ++b) {
    if (g_best_id[b] < 0) continue;
    precise double d = sqrt(g_best_d2[b]);
    sx = sx + g_best_dx[b] / d;
    sy = sy + g_best_dy[b] / d;
    ++found;
  }
  if (found > 0) {
    sx = sx / double(found);
    sy = sy / double(found);
  }
  bx = sx;
  by = sy;
}

void set_mode(uint k, uint m) {
  const uint sh = (k & 3u) * 8u;
  atomicAnd(modes[k >> 2], ~(0xffu << sh));  // other invocations touch the other bytes only
  atomicOr(modes[k >> 2], m << sh);
}

void main() {
  const uint k = item_index();
  if (k >= n) return;
  const uint mode = SHOAL_BYTE(modes, 0u, k);
  if (mode == kCaptured) {
    vel[k] = 0.0lf;
    vel[stride + k] = 0.0lf;
    drive[2u * stride + k] = 0.0lf;
    drive[3u * stride + k] = 0.0lf;
    return;
  }
  const NavConstants c = NavConstants(dt, r_p, spacing, reunion_range, range, alpha, beta, lambda, gamma, v_max,
                                      food_softening, v_e, theta_c, predator_theta, exit_margin, predator, replan,
                                      side_from_truth);
  precise NavAgent a;
  a.x = px(k), a.y = py(k), a.theta = plant[2u * stride + k];
  a.wf_x = wf[k], a.wf_y = wf[stride + k], a.wp_x = wp[k], a.wp_y = wp[stride + k];
  a.vp_x = nav[k], a.vp_y = nav[stride + k], a.vg_x = vg[k], a.vg_y = vg[stride + k];
  a.mode = int(mode);
  a.v_x = vel[k], a.v_y = vel[stride + k];
  a.thetad = ref[2u * stride + k];  // the write-only fields are stored where a.wrote says

  // kernels::potential_field (4.19) over the neighbour row, in its order.
  precise double sx = 0.0lf, sy = 0.0lf;
  uint used = 0u;
  const uint cnt = SHOAL_BYTE(counts, 0u, k);
  for (uint j = 0u; j < cnt; ++j) {
    const uint l = uint(rows[k * n_max + j]);
    precise double ex = px(l) - a.x, ey = py(l) - a.y;
    precise double fx, fy;
    if (!nav_potential_pair(ex, ey, spacing, fx, fy)) continue;
    sx = sx + fx;
    sy = sy + fy;
    ++used;
  }
  precise double dx = used > 0u ? sx / double(used) : 0.0lf;
  precise double dy = used > 0u ? sy / double(used) : 0.0lf;
  a.dx = dx;
  a.dy = dy;
  drive[2u * stride + k] = dx;
  drive[3u * stride + k] = dy;

  nav_begin(c, a);
  if (a.forage != 0) {
    double bx, by;
    reunion(k, a.fx, a.fy, bx, by);
    nav_end(c, bx, by, a);
  }
  if (uint(a.mode) != mode) set_mode(k, uint(a.mode));
  vel[k] = a.v_x;
  vel[stride + k] = a.v_y;
  ref[2u * stride + k] = a.thetad;
  if ((a.wrote & kWroteReference) != 0) {
    ref[k] = a.xd;
    ref[stride + k] = a.yd;
  }
  if ((a.wrote & kWroteDrive) != 0) {
    drive[k] = a.vd;
    drive[stride + k] = a.wd;
  }
  if ((a.wrote & kWroteAnchor) != 0) {
    nav[2u * stride + k] = a.evade_x0;
    nav[3u * stride + k] = a.evade_y0;
  }
  if (g_beyond_poly) atomicOr(flags[k >> 2], kFlagBeyondPoly << ((k & 3u) * 8u));
}
