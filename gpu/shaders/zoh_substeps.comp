#version 430
// kernels::zoh_substeps_reference_range, one invocation per agent: `substeps` zero-order-hold
// substeps of backstepping (5.12)/(5.31) + the plant's exact arc (3.1) + the reference's exact
// arc, with the headings as unit vectors. Same operations in the same order as the C++ loop.
#include "common.glsl"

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

const double kSmallPhi = 0.78lf;

// arc_factors_small of integrate.cpp.
void arc_factors_small(double phi, out double sinc, out double cosc, out double cp, out double sp) {
  precise double z = phi * phi;
  precise double sr = 8.33333333332248946124e-03lf +
                      z * (-1.98412698298579493134e-04lf +
                           z * (2.75573137070700676789e-06lf +
                                z * (-2.50507602534068634195e-08lf + z * 1.58969099521155010221e-10lf)));
  precise double cr = z * (4.16666666666666019037e-02lf +
                           z * (-1.38888888888741095749e-03lf +
                                z * (2.48015872894767294178e-05lf +
                                     z * (-2.75573143513906633035e-07lf +
                                          z * (2.08757232129817482790e-09lf + z * -1.13596475577881948265e-11lf)))));
  precise double sq = -1.66666666666666324348e-01lf + z * sr;
  precise double hz = 0.5lf * z;
  precise double w = 1.0lf - hz;
  precise double a = 1.0lf + z * sq;
  precise double b = phi * (0.5lf - cr);
  precise double d = phi + (z * phi) * sq;
  precise double e = w + (((1.0lf - w) - hz) + z * cr);
  sinc = a;
  cosc = b;
  sp = d;
  cp = e;
}

// arc_factors of integrate.cpp: sin(phi)/phi, (1 - cos(phi))/phi, cos(phi), sin(phi).
void arc_factors(double phi, out double sinc, out double cosc, out double cp, out double sp) {
  if (!is_nan(phi) && abs(phi) <= kSmallPhi) {
    arc_factors_small(phi, sinc, cosc, cp, sp);
    return;
  }
  double s, c;
  sincos_poly(phi, s, c);
  precise double a = s / phi;
  precise double b = (1.0lf - c) / phi;
  sp = s;
  cp = c;
  sinc = a;
  cosc = b;
}

// advance_on_arc of integrate.cpp.
void advance_on_arc(inout double x, inout double y, inout double th, inout double c, inout double s, double d,
                    double phi, double sinc, double cosc, double cp, double sp) {
  precise double xn = x + d * (c * sinc - s * cosc);
  precise double yn = y + d * (s * sinc + c * cosc);
  precise double a = th + phi;
  precise double cn = c * cp - s * sp;
  precise double sn = s * cp + c * sp;
  x = xn;
  y = yn;
  th = wrap_angle(a);
  c = cn;
  s = sn;
}

void main() {
  const uint i = item_index();
  if (i >= n) return;
  const uint mode = SHOAL_BYTE(modes, 0u, i);
  precise double x = plant[i], y = plant[stride + i], th = plant[2u * stride + i];
  precise double xd = refp[i], yd = refp[stride + i], thd = refp[2u * stride + i];
  double c, s, cd, sd;
  if (resync != 0) {
    sincos_poly(th, s, c);
    sincos_poly(thd, sd, cd);
  } else {
    c = plant[3u * stride + i], s = plant[4u * stride + i];
    cd = refp[3u * stride + i], sd = refp[4u * stride + i];
  }
  const double vd = drive[i], wd = drive[stride + i];
  precise double phid = wd * h;
  precise double dd = vd * h;
  double rsinc, rcosc, rcp, rsp;
  arc_factors(phid, rsinc, rcosc, rcp, rsp);
  const bool captured = mode == 2u;
  const dvec3 k = mode == 1u ? gains_evade : gains_forage;
  const bool push = mode == 1u && has_delta != 0;
  const double pdx = push ? drive[2u * stride + i] : 0.0lf;
  const double pdy = push ? drive[3u * stride + i] : 0.0lf;
  precise double du1 = du1_max * h;
  precise double du2 = du2_max * h;
  precise double u1 = ctl[i], u2 = ctl[stride + i];
  uint flag = 0u;
  int k_sub = 0;
  for (; k_sub < substeps; ++k_sub) {
    precise double in1 = 0.0lf, in2 = 0.0lf;
    if (!captured) {
      precise double ex = xd - x, ey = yd - y;
      precise double zx = c * ex + s * ey, zy = -s * ex + c * ey;
      precise double czt = cd * c + sd * s;
      precise double szt = sd * c - cd * s;
      in1 = vd * czt + k.x * zx;                       // (5.12) / (5.31)
      in2 = k.y * vd * zy + wd + k.z * vd * szt;
      if (push) in1 += gamma2 * (pdx * c + pdy * s);  // (5.30)
      if (limits != 0) {
        in1 = clamp_to(in1, u1 - du1, u1 + du1);
        in2 = clamp_to(in2, u2 - du2, u2 + du2);
        in1 = clamp_to(in1, -u1_max, u1_max);
        in2 = clamp_to(in2, -u2_max, u2_max);
      }
      if (!is_finite(in1) || !is_finite(in2)) flag |= kFlagNonFinite;
    }
    u1 = in1;
    u2 = in2;
    precise double phi = u2 * h;
    double sinc, cosc, cp, sp;
    arc_factors(phi, sinc, cosc, cp, sp);
    precise double d = u1 * h;
    advance_on_arc(x, y, th, c, s, d, phi, sinc, cosc, cp, sp);
    advance_on_arc(xd, yd, thd, cd, sd, dd, phid, rsinc, rcosc, rcp, rsp);
    if (g_beyond_poly) flag |= kFlagBeyondPoly;
    if (flag != 0u) break;
  }
  if (resync != 0 && g_beyond_poly) flag |= kFlagBeyondPoly;  // a resync beyond the polynomials
  plant[i] = x;
  plant[stride + i] = y;
  plant[2u * stride + i] = th;
  plant[3u * stride + i] = c;
  plant[4u * stride + i] = s;
  refp[i] = xd;
  refp[stride + i] = yd;
  refp[2u * stride + i] = thd;
  refp[3u * stride + i] = cd;
  refp[4u * stride + i] = sd;
  ctl[i] = u1;
  ctl[stride + i] = u2;
  if (captured) ctl[2u * stride + i] = 0.0lf;
  if (flag != 0u) {
    atomicOr(flags[i >> 2], flag << ((i & 3u) * 8u));  // OR is order-free: the bits do not depend on timing
    atomicMin(first_flag, k_sub == substeps ? substeps - 1 : k_sub);
  }
}
