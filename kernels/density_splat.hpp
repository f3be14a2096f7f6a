#ifndef SHOAL_KERNELS_DENSITY_SPLAT_HPP
#define SHOAL_KERNELS_DENSITY_SPLAT_HPP
// One agent's splat into the video's density field (render/density.cpp), one source for the host
// and the device (gpu/shaders/density_splat.comp), in the common subset of C++ and GLSL of
// kernels/agent_math.hpp: its screen position in cells, the cell of the four around it that is
// up and to the left (c0, r0), and its bilinear weights. Each weight is added to its cell in
// fixed point, kDensityOne units of 2^-24 (an integer of up to 2^24 a weight, summed exactly in
// 64 bits), so the field's sums do not depend on the order agents are added in.

#ifdef __cplusplus
#include <cmath>
#include <kernels/agent_math.hpp>
#define SHOAL_FLOOR(x) std::floor(x)
namespace shoal::kernels {
#else
#define SHOAL_FLOOR(x) floor(x)
#endif

/// A weight of 1 in the fixed point of the density sums.
const double kDensityOne = SHOAL_D(16777216.0);

/// An agent at (x, y), m, on a frame of half size (half_w, half_h) px centred on (cx, cy) at ppm
/// pixels per metre, cells of 1 / inv_cell px, cols x rows of them: 1 and (c0, r0, wu, wv) when
/// it touches the grid, 0 when it is off screen or NaN. Its weight on cell (c0 + a, r0 + b) is
/// (a ? wu : 1 - wu) (b ? wv : 1 - wv), for the cells inside the grid.
SHOAL_FN int density_splat_at(double x, double y, double cx, double cy, double ppm, double half_w, double half_h,
                              double inv_cell, int cols, int rows, SHOAL_OUT(int) c0, SHOAL_OUT(int) r0,
                              SHOAL_OUT(double) wu, SHOAL_OUT(double) wv) {
  SHOAL_PRECISE double col = half_w + (x - cx) * ppm;
  SHOAL_PRECISE double row = half_h - (y - cy) * ppm;
  SHOAL_PRECISE double u = col * inv_cell - SHOAL_D(0.5);
  SHOAL_PRECISE double v = row * inv_cell - SHOAL_D(0.5);
  c0 = 0, r0 = 0, wu = SHOAL_D(0.0), wv = SHOAL_D(0.0);
  if (!(u > SHOAL_D(-1.0) && v > SHOAL_D(-1.0) && u < double(cols) && v < double(rows))) return 0;
  SHOAL_PRECISE const double fu = SHOAL_FLOOR(u), fv = SHOAL_FLOOR(v);
  c0 = SHOAL_INT(fu), r0 = SHOAL_INT(fv);
  SHOAL_PRECISE double a = u - fu;
  SHOAL_PRECISE double b = v - fv;
  wu = a, wv = b;
  return 1;
}

/// The fixed-point weight of corner (a, b) (0 or 1 each) of an agent's splat, before the
/// conversion to an integer: truncated, it is at most kDensityOne.
SHOAL_FN double density_corner_weight(double wu, double wv, int a, int b) {
  SHOAL_PRECISE double x = a == 1 ? wu : SHOAL_D(1.0) - wu;
  SHOAL_PRECISE double y = b == 1 ? wv : SHOAL_D(1.0) - wv;
  SHOAL_PRECISE double w = x * y * kDensityOne;
  return w;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_DENSITY_SPLAT_HPP
