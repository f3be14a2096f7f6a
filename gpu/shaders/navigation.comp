#version 430
// kernels::navigation_range on the GPU, one invocation per agent: the potential field (4.19), the
// predator areas and evasion (4.25)-(4.31) with the side rule of kernels/evasion.hpp, the food
// pull (4.9), edges and reunion (4.12)-(4.15) over the cell list, the combination (4.24) and the
// foraging reference (5.1). Operation for operation the C++ (kernels/navigation.cpp), every double
// `precise`; the elementary functions are kernels/agent_math.hpp itself (through common.glsl).
// The reunion search's result does not depend on the order it visits the cells in (a bit OR of
// sides, then a (d2, id) minimum per side), and the potential field sums the neighbour row in its
// order, so the bits are the CPU's. tests/test_gpu_kernels.cpp (GpuNavigation.*) checks it.
#include "grid.glsl"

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

const uint kForage = 0u, kEvade = 1u, kCaptured = 2u;
const uint kFront = 1u, kLeft = 2u, kRight = 4u;
const double kMinPredatorSpeed = 1e-9lf;

double px(uint i) { return plant[i]; }
double py(uint i) { return plant[stride + i]; }

// Unit vector of (x, y), or (0, 0) for a vector too short to have a direction.
void unit(double x, double y, out double ux, out double uy) {
  precise double nn = sqrt(x * x + y * y);
  if (nn > 1e-12lf) {
    precise double a = x / nn, b = y / nn;
    ux = a;
    uy = b;
  } else {
    ux = 0.0lf;
    uy = 0.0lf;
  }
}

// Sides of Table 4.2 in the frame of the unit heading (fx, fy): W(v)^T (dx, dy) of (4.12)-(4.13).
uint sides_of(double fx, double fy, double dx, double dy) {
  precise double l0 = fx * dx + fy * dy;
  precise double l1 = -fy * dx + fx * dy;
  return (l0 > 0.0lf ? kFront : 0u) | (l1 > 0.0lf ? kLeft : 0u) | (l1 < 0.0lf ? kRight : 0u);
}

// kernels::evasion_heading.
double evasion_heading(double ax, double ay, double qx, double qy, double vx, double vy) {
  precise double rx = ax - qx, ry = ay - qy;
  precise double speed = hypot_poly(vx, vy);
  if (speed < kMinPredatorSpeed) {
    precise double a = atan2_poly(ry, rx) + theta_c;
    precise double w = wrap_angle(a);
    return w;
  }
  precise double theta_p = atan2_poly(vy, vx);
  precise double cross = vx * ry - vy * rx;
  precise double a = cross < 0.0lf ? theta_p - theta_c : theta_p + theta_c;
  precise double w = wrap_angle(a);
  return w;
}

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
  const uint sd = sides_of(g_fx, g_fy, dx, dy);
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

void for_each_within(double qx, double qy, double radius, int pass) {
  const uint m = start[table];
  if (m == 0u || !(radius >= 0.0lf)) return;
  precise double r2 = radius * radius;
  precise double padx = window_pad(qx, radius), pady = window_pad(qy, radius);
  precise double qx0 = qx - padx, qx1 = qx + padx, qy0 = qy - pady, qy1 = qy + pady;
  const int x0 = cell_coord(qx0, inv_cell), x1 = cell_coord(qx1, inv_cell);
  const int y0 = cell_coord(qy0, inv_cell), y1 = cell_coord(qy1, inv_cell);
  const double cells = (double(x1) - double(x0) + 1.0lf) * (double(y1) - double(y0) + 1.0lf);
  if (cells > 4.0lf * double(m) + 64.0lf) {
    for (uint s = 0u; s < m; ++s) visit(s, qx, qy, r2, pass);
    return;
  }
  for (int cy = y0; cy <= y1; ++cy) {
    int c = x0;
    while (c <= x1) {
      const int tile_end = (c & ~(kTileSide - 1)) + (kTileSide - 1);
      const int e = tile_end < x1 ? tile_end : x1;
      const uint b0 = cell_bucket(c, cy, log2_table);
      const uint b1 = b0 + uint(e - c);
      for (uint s = start[b0], end = start[b1 + 1u]; s < end; ++s) {
        const int ecx = entry_int[entry_stride + s], ecy = entry_int[2u * entry_stride + s];
        if (ecy == cy && ecx >= c && ecx <= e) visit(s, qx, qy, r2, pass);
      }
      c = e + 1;
    }
  }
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
    if (l != k && d2 > 0.0lf && d2 <= sense2) g_covered |= sides_of(fx, fy, dx, dy);
  }
  if (g_covered != (kFront | kLeft | kRight)) for_each_within(xk, yk, range, 0);
  g_edges = ~g_covered & (kFront | kLeft | kRight);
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
  const double xk = px(k), yk = py(k);

  // kernels::potential_field (4.19) over the neighbour row, in its order.
  precise double sx = 0.0lf, sy = 0.0lf;
  uint used = 0u;
  const uint c = SHOAL_BYTE(counts, 0u, k);
  for (uint j = 0u; j < c; ++j) {
    const uint l = uint(rows[k * n_max + j]);
    precise double ex = px(l) - xk, ey = py(l) - yk;
    precise double d = sqrt(ex * ex + ey * ey);
    if (d < 1e-12lf) continue;
    precise double f = 1.0lf - spacing / d;
    sx = sx + f * ex;
    sy = sy + f * ey;
    ++used;
  }
  precise double dx = used > 0u ? sx / double(used) : 0.0lf;
  precise double dy = used > 0u ? sy / double(used) : 0.0lf;
  drive[2u * stride + k] = dx;
  drive[3u * stride + k] = dy;

  const double wpx = wp[k], wpy = wp[stride + k];
  precise double rpx = xk - wpx, rpy = yk - wpy;
  precise double d_p = sqrt(rpx * rpx + rpy * rpy);  // used only with a predator
  const double vpx = nav[k], vpy = nav[stride + k];
  double thetad = ref[2u * stride + k];

  const bool evading = mode == kEvade;
  precise double exit_at = r_p + exit_margin;
  if (predator != 0 && (d_p < r_p || (evading && d_p < exit_at))) {
    double pvx = vpx, pvy = vpy;
    if (side_from_truth != 0) sincos_poly(predator_theta, pvy, pvx);
    if (!evading) {
      set_mode(k, kEvade);
      nav[2u * stride + k] = xk;
      nav[3u * stride + k] = yk;
      ref[k] = xk;
      ref[stride + k] = yk;
      thetad = evasion_heading(xk, yk, wpx, wpy, pvx, pvy);
      drive[k] = v_e;
      drive[stride + k] = 0.0lf;
    } else if (replan != 0) {
      thetad = evasion_heading(xk, yk, wpx, wpy, pvx, pvy);
    }
    ref[2u * stride + k] = thetad;
    double sth, cth;
    sincos_poly(thetad, sth, cth);
    precise double evx = v_e * cth, evy = v_e * sth;
    vel[k] = evx;
    vel[stride + k] = evy;
    if (g_beyond_poly) atomicOr(flags[k >> 2], kFlagBeyondPoly << ((k & 3u) * 8u));
    return;
  }
  if (evading) {
    set_mode(k, kForage);
    ref[k] = xk;
    ref[stride + k] = yk;
    thetad = plant[2u * stride + k];
  }

  // Areas I-III (4.9)-(4.11).
  precise double ax = 0.0lf, ay = 0.0lf;
  precise double two_rp = 2.0lf * r_p;
  if (predator == 0 || d_p > two_rp) {
    precise double fx = wf[k] - xk, fy = wf[stride + k] - yk;
    precise double len = sqrt(fx * fx + fy * fy);
    precise double scale = len < food_softening ? food_softening : len;  // std::max(len, softening)
    if (scale > 1e-12lf) {
      ax = fx / scale;
      ay = fy / scale;
    }
  } else {
    precise double dot = vpx * rpx + vpy * rpy;
    if (dot <= 0.0lf) {
      double ux, uy;
      unit(-vpx, -vpy, ux, uy);
      ax = ux;
      ay = uy;
    }
  }
  // Edges and reunion in the frame of the current velocity, or of the heading.
  double fx, fy;
  unit(vel[k], vel[stride + k], fx, fy);
  if (fx == 0.0lf && fy == 0.0lf) sincos_poly(plant[2u * stride + k], fy, fx);
  double bx, by;
  reunion(k, fx, fy, bx, by);

  // (4.24), then |v| <= v_max.
  const double li = (ax != 0.0lf || ay != 0.0lf || bx != 0.0lf || by != 0.0lf) ? lambda : 0.0lf;
  precise double vx = li * (alpha * ax + beta * bx) + (1.0lf - li) * vg[k] + gamma * dx;
  precise double vy = li * (alpha * ay + beta * by) + (1.0lf - li) * vg[stride + k] + gamma * dy;
  precise double speed = sqrt(vx * vx + vy * vy);
  if (speed > v_max) {
    precise double s = v_max / speed;
    vx = vx * s;
    vy = vy * s;
  }
  vel[k] = vx;
  vel[stride + k] = vy;

  // Foraging reference (5.1).
  precise double vd = v_max < speed ? v_max : speed;  // std::min(speed, v_max)
  precise double th_new = vd > 1e-12lf ? atan2_poly(vy, vx) : thetad;
  precise double turn = wrap_angle(th_new - thetad);
  precise double wd = turn / dt;
  drive[k] = vd;
  drive[stride + k] = wd;
  ref[2u * stride + k] = thetad;
  if (g_beyond_poly) atomicOr(flags[k >> 2], kFlagBeyondPoly << ((k & 3u) * 8u));
}
