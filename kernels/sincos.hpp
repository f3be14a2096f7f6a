#pragma once
// A deterministic polynomial sin/cos for the inner loops: Cody-Waite reduction by pi/2 and the
// fdlibm kernel polynomials (__kernel_sin / __kernel_cos, Sun Microsystems 1993), inline, with no
// libm call. Every operation is a fixed IEEE double operation (the build has -ffp-contract=off
// and no fast-math), so a value is a pure function of its argument on every machine and thread
// count. Accuracy: within about 1 ulp of the true value for |x| < kSincosPolyLimit; larger
// arguments fall back to std::sin / std::cos.
#include <cmath>
#include <cstdint>

namespace shoal::kernels {

/// Arguments (rad) up to this magnitude use the polynomial path; beyond it, libm.
inline constexpr double kSincosPolyLimit = 1.0e5;

/// s = sin(x), c = cos(x), x in rad.
inline void sincos_poly(double x, double& s, double& c) {
  if (!(std::fabs(x) < kSincosPolyLimit)) {  // also NaN
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  // n = round(x * 2/pi) by the 1.5 * 2^52 trick (exact for |x| < 2^51), then
  // r = x - n pi/2 with pi/2 split in 33-bit pieces so the first two products are exact.
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_2t = 2.02226624879595063154e-21;
  constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52
  const double fn = (x * kInvPio2 + kShift) - kShift;
  const auto n = static_cast<std::int64_t>(fn);
  const double r = (x - fn * kPio2_1) - fn * kPio2_2;
  const double y = r - fn * kPio2_2t;  // |y| <= pi/4 (plus a hair)
  const double z = y * y;
  // __kernel_sin(y, 0, 0)
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double sr = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  const double sy = y + (z * y) * (S1 + z * sr);
  // __kernel_cos(y, 0)
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double cr = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const double hz = 0.5 * z;
  const double w = 1.0 - hz;
  const double cy = w + (((1.0 - w) - hz) + z * cr);
  switch (n & 3) {
    case 0: s = sy; c = cy; break;
    case 1: s = cy; c = -sy; break;
    case 2: s = -sy; c = -cy; break;
    default: s = -cy; c = sy; break;
  }
}

}  // namespace shoal::kernels
