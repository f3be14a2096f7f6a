#ifndef SHOAL_KERNELS_METRICS_AGENT_HPP
#define SHOAL_KERNELS_METRICS_AGENT_HPP
// One agent's terms of the metrics' sums (docs/model.md s9), one source for the CPU metrics
// (sim/metrics.cpp) and the GPU's (gpu/shaders/metrics.comp), in the common subset of C++ and
// GLSL of kernels/agent_math.hpp: its velocity u1 (cos, sin) for the polarisation, its tracking
// errors (5.15), and the spacing error of one neighbour pair. Each side sums the terms in the same
// fixed blocks in the same order, so the metrics are the same bits on both backends. sincos_poly
// and wrap_angle are each language's own (kernels/sincos.hpp and kernels/types.hpp in C++,
// gpu/shaders/common.glsl in GLSL, bitwise).

#ifdef __cplusplus
#include <kernels/agent_math.hpp>
#include <kernels/sincos.hpp>
#include <kernels/types.hpp>
namespace shoal::kernels {
#endif

/// metrics_agent_terms with the heading's sine sn and cosine c already known (sincos_poly(theta)):
/// the CPU computes them for many agents in one lane loop first.
SHOAL_FN void metrics_agent_terms_sc(double x, double y, double theta, double sn, double c, double u1, double xd,
                                     double yd, double thetad, SHOAL_OUT(double) vx, SHOAL_OUT(double) vy,
                                     SHOAL_OUT(double) zx, SHOAL_OUT(double) zy, SHOAL_OUT(double) zt) {
  SHOAL_PRECISE double px = u1 * c;
  SHOAL_PRECISE double py = u1 * sn;
  vx = px, vy = py;
  SHOAL_PRECISE double ex = xd - x;
  SHOAL_PRECISE double ey = yd - y;
  SHOAL_PRECISE double a = c * ex + sn * ey;
  SHOAL_PRECISE double b = -sn * ex + c * ey;
  zx = a, zy = b;
  zt = wrap_angle(thetad - theta);
}

/// Agent (x, y, theta) with input u1 and reference (xd, yd, thetad): (vx, vy) = u1 (cos, sin) of
/// its heading, and the tracking errors (zx, zy, ztheta) of (5.15).
SHOAL_FN void metrics_agent_terms(double x, double y, double theta, double u1, double xd, double yd, double thetad,
                                  SHOAL_OUT(double) vx, SHOAL_OUT(double) vy, SHOAL_OUT(double) zx,
                                  SHOAL_OUT(double) zy, SHOAL_OUT(double) zt) {
  SHOAL_PRECISE double sn, c;
  sincos_poly(theta, sn, c);
  metrics_agent_terms_sc(x, y, theta, sn, c, u1, xd, yd, thetad, vx, vy, zx, zy, zt);
}

/// | |x_l - x_k| - r | of a neighbour pair (k at (xk, yk), l at (xl, yl)).
SHOAL_FN double metrics_spacing_err(double xk, double yk, double xl, double yl, double r) {
  SHOAL_PRECISE double dx = xl - xk;
  SHOAL_PRECISE double dy = yl - yk;
  SHOAL_PRECISE double e = hypot_poly(dx, dy) - r;
  return SHOAL_FABS(e);
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_METRICS_AGENT_HPP
