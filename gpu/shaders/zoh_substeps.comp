#version 430
// kernels::zoh_substeps_reference_range on the GPU, one invocation per agent: `substeps`
// zero-order-hold substeps of backstepping (5.12)/(5.31) + the plant's exact arc (3.1) + the
// reference's exact arc, with the headings as unit vectors. The substeps themselves are
// kernels/zoh_agent.hpp, the very file the CPU's reference includes; what is GLSL here is the
// agent's columns in and out, the flags and the first flagged substep.
#include "common.glsl"
#include "kernels/zoh_agent.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) buffer Plant { double plant[]; };          // x, y, theta, cos, sin
layout(std430, binding = 1) buffer Ref { double refp[]; };             // xd, yd, thetad, cos, sin
layout(std430, binding = 2) readonly buffer Drive { double drive[]; }; // vd, wd, delta_x, delta_y
layout(std430, binding = 3) buffer Inputs { double ctl[]; };           // u1, u2, x3
layout(std430, binding = 4) readonly buffer Modes { uint modes[]; };   // Mode bytes
layout(std430, binding = 5) buffer Flags { uint flags[]; };            // Flag bytes (OR-ed)
layout(std430, binding = 6) buffer Result { int first_flag; };         // min flagged substep

uniform uint n;
uniform uint stride;
uniform int substeps;
uniform int resync;
uniform int has_delta;
uniform int limits;
uniform double h, gamma2, u1_max, u2_max, du1_max, du2_max;
uniform dvec3 gains_evade, gains_forage;

void main() {
  const uint i = item_index();
  if (i >= n) return;
  const uint mode = SHOAL_BYTE(modes, 0u, i);
  ZohAgent a;
  a.x = plant[i], a.y = plant[stride + i], a.th = plant[2u * stride + i];
  a.xd = refp[i], a.yd = refp[stride + i], a.thd = refp[2u * stride + i];
  if (resync != 0) {
    zoh_agent_resync(a);
  } else {
    a.c = plant[3u * stride + i], a.s = plant[4u * stride + i];
    a.cd = refp[3u * stride + i], a.sd = refp[4u * stride + i];
  }
  a.u1 = ctl[i], a.u2 = ctl[stride + i];
  ZohDrive d;
  d.h = h;
  d.vd = drive[i], d.wd = drive[stride + i];
  const dvec3 k = mode == 1u ? gains_evade : gains_forage;
  d.k1 = k.x, d.k2 = k.y, d.k3 = k.z;
  d.captured = mode == 2u;
  d.push = mode == 1u && has_delta != 0;
  d.pdx = d.push ? drive[2u * stride + i] : 0.0lf;
  d.pdy = d.push ? drive[3u * stride + i] : 0.0lf;
  d.gamma2 = gamma2;
  d.limits = limits != 0;
  d.u1_max = u1_max, d.u2_max = u2_max, d.du1_max = du1_max, d.du2_max = du2_max;
  zoh_drive_derive(d);
  bool nonfinite;
  const int k_sub = zoh_agent_substeps(d, substeps, a, nonfinite);
  uint flag = nonfinite ? kFlagNonFinite : 0u;
  // g_beyond_poly stopped the loop at k_sub, or came from the resync (with no substep to stop).
  if (g_beyond_poly && (k_sub < substeps || resync != 0)) flag |= kFlagBeyondPoly;
  plant[i] = a.x;
  plant[stride + i] = a.y;
  plant[2u * stride + i] = a.th;
  plant[3u * stride + i] = a.c;
  plant[4u * stride + i] = a.s;
  refp[i] = a.xd;
  refp[stride + i] = a.yd;
  refp[2u * stride + i] = a.thd;
  refp[3u * stride + i] = a.cd;
  refp[4u * stride + i] = a.sd;
  ctl[i] = a.u1;
  ctl[stride + i] = a.u2;
  if (d.captured) ctl[2u * stride + i] = 0.0lf;
  if (flag != 0u) {
    atomicOr(flags[i >> 2], flag << ((i & 3u) * 8u));  // OR is order-free: the bits do not depend on timing
    atomicMin(first_flag, k_sub == substeps ? substeps - 1 : k_sub);
  }
}
