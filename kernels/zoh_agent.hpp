#ifndef SHOAL_KERNELS_ZOH_AGENT_HPP
#define SHOAL_KERNELS_ZOH_AGENT_HPP
// One agent's zero-order-hold substeps (the default scheme of kernels/integrate.hpp): each one the
// backstepping controller (5.12)/(5.31) on the pose (with the potential field's push (5.30) while
// evading and the input limits of 5.4), the plant on its exact arc of (3.1) under the inputs held
// over the substep, and the reference on its own exact arc; the headings are unit vectors
// (cos, sin) rotated by the arc's (cos phi, sin phi), so the loop takes no sine. One source for
// the CPU's scalar reference (zoh_substeps_reference_range, kernels/integrate.cpp) and the GPU's
// kernel (gpu/shaders/zoh_substeps.comp), in the common subset of C++ and GLSL of
// kernels/agent_math.hpp (its macros; SHOAL_PRECISE marks every double local, which GLSL needs so
// that no operation is contracted into an fma). The CPU's vectorised kernel (kernels/zoh_lanes.cpp)
// spells the same operations out lane by lane, in the same order, and is tested bitwise against
// the reference; it calls arc_factors_small and arc_factors from here.
//
// Each language's own: wrap_angle and sincos_poly (kernels/types.hpp and kernels/sincos.hpp in
// C++, gpu/shaders/common.glsl in GLSL, bitwise), the NaN and finiteness tests (GLSL reads them
// from the bits, so no compiler's NaN assumptions reach them), and SHOAL_ZOH_BEYOND_POLY: the
// GPU has no bitwise copy of libm past the polynomials (common.glsl raises g_beyond_poly there) and
// stops the agent at that substep as at a non-finite input; the CPU has libm, so never.

#ifdef __cplusplus
#include <kernels/agent_math.hpp>
#include <kernels/sincos.hpp>
#include <kernels/types.hpp>
#define SHOAL_ZOH_ISNAN(x) std::isnan(x)
#define SHOAL_ZOH_ISFINITE(x) std::isfinite(x)
#define SHOAL_ZOH_BEYOND_POLY false
namespace shoal::kernels {
#else
#define SHOAL_ZOH_ISNAN(x) is_nan(x)
#define SHOAL_ZOH_ISFINITE(x) is_finite(x)
#define SHOAL_ZOH_BEYOND_POLY g_beyond_poly
#endif

/// Turns |phi| up to this (rad) take their arc factors from the polynomials directly, with no
/// reduction by pi/2 and no division (arc_factors_small).
const double kSmallPhi = SHOAL_D(0.78);

/// The factors of an arc turning by phi = w h (arc_step of kernels/unicycle.hpp): sin(phi)/phi,
/// (1 - cos(phi))/phi, and the rotation (cos phi, sin phi) that advances the unit heading.
struct ArcFactors {
  double sinc, cosc, cp, sp;
};

/// The |phi| <= kSmallPhi branch of arc_factors: the fdlibm polynomials of sincos_reduced give
/// sin(phi)/phi and (1 - cos(phi))/phi with no division, and exactly (1, 0) on a straight line.
/// Branch-free, so the vectorised CPU kernel runs it in every lane.
SHOAL_FN void arc_factors_small(double phi, SHOAL_OUT(double) sinc, SHOAL_OUT(double) cosc, SHOAL_OUT(double) cp,
                                SHOAL_OUT(double) sp) {
  SHOAL_PRECISE double z = phi * phi;
  SHOAL_PRECISE double q = sin_poly_q(z);  // sin(phi) = phi + (z phi) q
  SHOAL_PRECISE double r = cos_poly_r(z);  // cos(phi) = 1 - z/2 + z r
  SHOAL_PRECISE double a = SHOAL_D(1.0) + z * q;
  SHOAL_PRECISE double b = phi * (SHOAL_D(0.5) - r);
  SHOAL_PRECISE double d = sin_from_q(phi, z, q);
  SHOAL_PRECISE double e = cos_from_r(z, r);
  sinc = a;
  cosc = b;
  sp = d;
  cp = e;
}

/// The arc factors of any turn phi (rad): arc_factors_small up to kSmallPhi, beyond it (and for
/// NaN) sincos_poly and the two quotients.
SHOAL_FN ArcFactors arc_factors(double phi) {
  ArcFactors f;
  if (!SHOAL_ZOH_ISNAN(phi) && SHOAL_FABS(phi) <= kSmallPhi) {
    arc_factors_small(phi, f.sinc, f.cosc, f.cp, f.sp);
    return f;
  }
  SHOAL_PRECISE double s, c;
  sincos_poly(phi, s, c);
  SHOAL_PRECISE double a = s / phi;
  SHOAL_PRECISE double b = (SHOAL_D(1.0) - c) / phi;
  f.sp = s;
  f.cp = c;
  f.sinc = a;
  f.cosc = b;
  return f;
}

/// Moves a pose (x, y, th) with unit heading (c, s) along its exact arc of length d (m) turning by
/// phi (rad), given the arc's factors: the plant and the reference advance by this same arithmetic.
SHOAL_FN void advance_on_arc(SHOAL_INOUT(double) x, SHOAL_INOUT(double) y, SHOAL_INOUT(double) th,
                             SHOAL_INOUT(double) c, SHOAL_INOUT(double) s, double d, double phi,
                             SHOAL_IN(ArcFactors) f) {
  SHOAL_PRECISE double xn = x + d * (c * f.sinc - s * f.cosc);
  SHOAL_PRECISE double yn = y + d * (s * f.sinc + c * f.cosc);
  SHOAL_PRECISE double a = th + phi;
  SHOAL_PRECISE double cn = c * f.cp - s * f.sp;
  SHOAL_PRECISE double sn = s * f.cp + c * f.sp;
  x = xn;
  y = yn;
  th = wrap_angle(a);
  c = cn;
  s = sn;
}

/// One agent's state through its substeps: the plant's pose and unit heading, the reference's
/// (5.14), and the inputs held over the last substep.
struct ZohAgent {
  double x, y, th, c, s;       // plant: m, m, rad, cos th, sin th
  double xd, yd, thd, cd, sd;  // reference: m, m, rad, cos thd, sin thd
  double u1, u2;               // held speed (m/s) and turn rate (rad/s)
};

/// What stays constant for one agent over one call. The caller fills the fields up to du2_max;
/// zoh_drive_derive computes the rest.
struct ZohDrive {
  double h;                                 // substep, s
  double vd, wd;                            // reference speed (m/s) and turn rate (rad/s)
  double k1, k2, k3;                        // gains of the agent's mode: (5.12) evading, (5.31) foraging
  bool captured;                            // inputs zero, never flagged
  bool push;                                // evading with a potential field: (5.30)
  double pdx, pdy, gamma2;                  // that field (m) and its weight (1/s)
  bool limits;                              // the input limits of 5.4
  double u1_max, u2_max, du1_max, du2_max;  // m/s, rad/s, m/s^2, rad/s^2
  double phid, dd, du1, du2;                // derived: wd h, vd h, du1_max h, du2_max h
  ArcFactors rf;                            // derived: the reference's arc factors, arc_factors(wd h)
};

/// The derived fields of d: the reference's turn and arc length over a substep and the factors of
/// its arc (its inputs are constant over a navigation step), and the rate bounds per substep.
SHOAL_FN void zoh_drive_derive(SHOAL_INOUT(ZohDrive) d) {
  SHOAL_PRECISE double phid = d.wd * d.h;
  SHOAL_PRECISE double dd = d.vd * d.h;
  SHOAL_PRECISE double du1 = d.du1_max * d.h;
  SHOAL_PRECISE double du2 = d.du2_max * d.h;
  d.phid = phid;
  d.dd = dd;
  d.du1 = du1;
  d.du2 = du2;
  d.rf = arc_factors(phid);
}

/// The unit headings from the angles (a call that starts a navigation step).
SHOAL_FN void zoh_agent_resync(SHOAL_INOUT(ZohAgent) a) {
  sincos_poly(a.th, a.s, a.c);
  sincos_poly(a.thd, a.sd, a.cd);
}

/// The inputs (in1, in2) to hold over the next substep, from the state a: backstepping (5.12) /
/// (5.31) on the tracking errors (5.15), with cos and sin of the heading error as products of the
/// unit headings, plus the push (5.30); then 5.4's limits, the rate bound relative to the inputs
/// held over the last substep first, then the magnitude. Zero for a captured agent. Returns
/// whether an input is not finite (never for a captured agent).
SHOAL_FN bool zoh_controller(SHOAL_IN(ZohDrive) d, SHOAL_IN(ZohAgent) a, SHOAL_OUT(double) in1, SHOAL_OUT(double) in2) {
  if (d.captured) {
    in1 = SHOAL_D(0.0);
    in2 = SHOAL_D(0.0);
    return false;
  }
  SHOAL_PRECISE double ex = a.xd - a.x;
  SHOAL_PRECISE double ey = a.yd - a.y;
  SHOAL_PRECISE double zx = a.c * ex + a.s * ey;
  SHOAL_PRECISE double zy = -a.s * ex + a.c * ey;
  SHOAL_PRECISE double czt = a.cd * a.c + a.sd * a.s;  // cos(thd - th)
  SHOAL_PRECISE double szt = a.sd * a.c - a.cd * a.s;  // sin(thd - th)
  SHOAL_PRECISE double v1 = d.vd * czt + d.k1 * zx;
  SHOAL_PRECISE double v2 = d.k2 * d.vd * zy + d.wd + d.k3 * d.vd * szt;
  if (d.push) v1 = v1 + d.gamma2 * (d.pdx * a.c + d.pdy * a.s);  // (5.30): delta along the heading
  if (d.limits) {
    v1 = clamp_to(v1, a.u1 - d.du1, a.u1 + d.du1);
    v2 = clamp_to(v2, a.u2 - d.du2, a.u2 + d.du2);
    v1 = clamp_to(v1, -d.u1_max, d.u1_max);
    v2 = clamp_to(v2, -d.u2_max, d.u2_max);
  }
  in1 = v1;
  in2 = v2;
  return !SHOAL_ZOH_ISFINITE(v1) || !SHOAL_ZOH_ISFINITE(v2);
}

/// One substep of agent a: the controller, then the plant on its arc under the new inputs and the
/// reference on its own. Returns whether an input was not finite.
SHOAL_FN bool zoh_agent_substep(SHOAL_IN(ZohDrive) d, SHOAL_INOUT(ZohAgent) a) {
  SHOAL_PRECISE double in1, in2;
  const bool nonfinite = zoh_controller(d, a, in1, in2);
  a.u1 = in1;
  a.u2 = in2;
  SHOAL_PRECISE double phi = in2 * d.h;
  SHOAL_PRECISE double dist = in1 * d.h;
  advance_on_arc(a.x, a.y, a.th, a.c, a.s, dist, phi, arc_factors(phi));
  advance_on_arc(a.xd, a.yd, a.thd, a.cd, a.sd, d.dd, d.phid, d.rf);
  return nonfinite;
}

/// Up to `substeps` substeps of agent a. It stops after the substep whose inputs are not finite
/// (then nonfinite = true) or, on the GPU, that met an argument beyond the polynomials. Returns the
/// substep it stopped at (0-based), or `substeps` when it ran them all.
SHOAL_FN int zoh_agent_substeps(SHOAL_IN(ZohDrive) d, int substeps, SHOAL_INOUT(ZohAgent) a,
                                SHOAL_OUT(bool) nonfinite) {
  nonfinite = false;
  int k = 0;
  for (; k < substeps; ++k) {
    if (zoh_agent_substep(d, a)) nonfinite = true;
    if (nonfinite || SHOAL_ZOH_BEYOND_POLY) break;
  }
  return k;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_ZOH_AGENT_HPP
