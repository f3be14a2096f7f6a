#pragma once
// A deterministic polynomial sin/cos for the inner loops: Cody-Waite reduction by pi/2 and the
// fdlibm kernel polynomials (__kernel_sin / __kernel_cos, Sun Microsystems 1993), inline, with no
// libm call; the polynomial path is sincos_reduced of kernels/agent_math.hpp (shared with the GPU
// shaders). Every operation is a fixed IEEE double operation (the build has -ffp-contract=off and
// no fast-math), so a value is a pure function of its argument on every machine and thread count.
// Accuracy (tests/test_kernels_agent_math.cpp): within 1 ulp of glibc for |x| < 1e3, 2 ulp for
// |x| < kSincosPolyLimit; larger arguments fall back to std::sin / std::cos.
#include <cmath>
#include <cstdint>

#include "kernels/agent_math.hpp"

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
  sincos_reduced(x, s, c);
}

}  // namespace shoal::kernels
