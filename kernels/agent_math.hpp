#ifndef SHOAL_KERNELS_AGENT_MATH_HPP
#define SHOAL_KERNELS_AGENT_MATH_HPP
// The elementary functions of the step with no libm call: atan, atan2, hypot and the reduced
// sin/cos, their polynomials' constants, and the clamp of the input limits, one source for the CPU kernels (C++) and a
// GPU compute shader (GLSL 4.x with doubles,
// `#include`d after GL_ARB_gpu_shader_fp64 / GL_ARB_gpu_shader_int64 as the shader needs).
//
// The function bodies are written in the common subset of the two languages: double arithmetic
// (+ - * / and sqrt, all correctly rounded in IEEE 754), comparisons, if/else, switch and ?:, an
// int conversion and &, no pointers, no references (outputs through SHOAL_OUT and SHOAL_INOUT, structs in through
// SHOAL_IN; SHOAL_PRECISE is GLSL's `precise`, nothing in C++), no std:: calls, no library tables, every constant a
// decimal literal wrapped in SHOAL_D. GLSL needs the LF suffix on a double literal (a bare one is a float), and glslang
// cannot paste a suffix onto a number token, so a shader includes this file after the one textual step `sed
// 's/SHOAL_D(\([^()]*\))/\1LF/g'` (checked with glslangValidator 11 -V on a compute shader calling every function). The
// few builtins they need (fabs, sqrt, sign bit, NaN and infinity tests) are macros defined per language in the preamble
// below. A value is then a pure function of the arguments on every machine, thread count and backend, provided that:
//  - C++ builds with -ffp-contract=off and no fast-math (the project's flags), and
//  - the shader marks the results `precise` (or the whole function, e.g. by compiling with
//    contraction off), because GLSL otherwise lets the compiler fuse a * b + c into an fma, and
//  - the GPU's double division and sqrt are the IEEE correctly rounded ones (GLSL and Vulkan do
//    not require it: a backend must check its device against the C++ results bit for bit).
//
// Sources: fdlibm's s_atan.c and e_atan2.c (Sun Microsystems 1993; their polynomial and its
// interval split, the high-word tests turned into the equivalent comparisons on |x|) and
// __kernel_sin / __kernel_cos and the reduction of e_rem_pio2.c (kernels/sincos.hpp). Accuracy against glibc on random
// inputs is stated and tested in tests/test_kernels_agent_math.cpp.

#ifdef __cplusplus
#include <cmath>
#define SHOAL_FN inline
#define SHOAL_D(x) x
#define SHOAL_OUT(T) T&
#define SHOAL_INOUT(T) T&
#define SHOAL_IN(T) const T&
#define SHOAL_PRECISE
#define SHOAL_FABS(x) std::fabs(x)
#define SHOAL_SIGNBIT(x) std::signbit(x)
#define SHOAL_ISNAN(x) std::isnan(x)
#define SHOAL_ISINF(x) std::isinf(x)
#define SHOAL_SQRT_FN(x) std::sqrt(x)
#define SHOAL_INT(x) static_cast<int>(x)
namespace shoal::kernels {
#else
#define SHOAL_FN
#define SHOAL_D(x) x  // the sed step above has already written x as xLF
#define SHOAL_OUT(T) out T
#define SHOAL_INOUT(T) inout T
#define SHOAL_IN(T) in T
#define SHOAL_PRECISE precise
#define SHOAL_FABS(x) abs(x)
#define SHOAL_SIGNBIT(x) ((unpackDouble2x32(x).y & 0x80000000u) != 0u)
#define SHOAL_ISNAN(x) isnan(x)
#define SHOAL_ISINF(x) isinf(x)
#define SHOAL_SQRT_FN(x) sqrt(x)
#define SHOAL_INT(x) int(x)
#endif

// The constants of the polynomials below, each written once: the AVX-512 atan2 of
// kernels/navigation.cpp broadcasts these same names, the zero-order-hold lane loop
// (kernels/zoh_lanes.cpp) calls the polynomial functions below, and no shader spells one out
// (tests/test_gpu_kernels.cpp checks that no long literal of a shared header is in a shader).
//
// s_atan.c: atan(c) = hi + lo at the reduction points c = 1/2, 1, 3/2, infinity (atanhi, atanlo),
// the interval split of |x| (as comparisons), and the odd polynomial aT[0..10].
const double kAtanHi0 = SHOAL_D(4.63647609000806093515e-01);  // atan(1/2)
const double kAtanHi1 = SHOAL_D(7.85398163397448278999e-01);  // atan(1) = pi/4
const double kAtanHi2 = SHOAL_D(9.82793723247329054082e-01);  // atan(3/2)
const double kAtanHi3 = SHOAL_D(1.57079632679489655800e+00);  // atan(infinity) = pi/2
const double kAtanLo0 = SHOAL_D(2.26987774529616870924e-17);
const double kAtanLo1 = SHOAL_D(3.06161699786838301793e-17);
const double kAtanLo2 = SHOAL_D(1.39033110312309984516e-17);
const double kAtanLo3 = SHOAL_D(6.12323399573676603587e-17);
const double kAtanHuge = SHOAL_D(7.3786976294838206464e+19);   // 2^66: atan is pi/2 from here
const double kAtanTiny = SHOAL_D(1.86264514923095703125e-09);  // 2^-29: atan(x) rounds to x below
const double kAtanSplit0 = SHOAL_D(0.4375);                    // below: no reduction
const double kAtanSplit1 = SHOAL_D(0.6875);                    // below: c = 1/2
const double kAtanSplit2 = SHOAL_D(1.1875);                    // below: c = 1
const double kAtanSplit3 = SHOAL_D(2.4375);                    // below: c = 3/2, above: infinity
const double kAtanT0 = SHOAL_D(3.33333333333329318027e-01);
const double kAtanT1 = SHOAL_D(-1.99999999998764832476e-01);
const double kAtanT2 = SHOAL_D(1.42857142725034663711e-01);
const double kAtanT3 = SHOAL_D(-1.11111104054623557880e-01);
const double kAtanT4 = SHOAL_D(9.09088713343650656196e-02);
const double kAtanT5 = SHOAL_D(-7.69187620504482999495e-02);
const double kAtanT6 = SHOAL_D(6.66107313738753120669e-02);
const double kAtanT7 = SHOAL_D(-5.83357013379057348645e-02);
const double kAtanT8 = SHOAL_D(4.97687799461593236017e-02);
const double kAtanT9 = SHOAL_D(-3.65315727442169155270e-02);
const double kAtanT10 = SHOAL_D(1.62858201153657823623e-02);
// e_atan2.c: pi in two pieces (pi/2 and pi/4 are kAtanHi3 and kAtanHi1). kAtanPi is also the
// double nearest pi, std::numbers::pi.
const double kAtanPi = SHOAL_D(3.14159265358979311600e+00);
const double kAtanPiLo = SHOAL_D(1.22464679914735317720e-16);
// hypot_poly's scaling: powers of two, so exact.
const double kHypotBig = SHOAL_D(3.2733906078961418700e+150);    // 2^500: squares could overflow
const double kHypotSmall = SHOAL_D(3.0549363634996046820e-151);  // 2^-500: squares could underflow
const double kHypotUp = SHOAL_D(4.1495155688809929586e+180);     // 2^600
const double kHypotDown = SHOAL_D(2.4099198651028841177e-181);   // 2^-600
// The reduction by pi/2 (2/pi, pi/2 in three pieces of e_rem_pio2.c) and the rounding shift.
const double kInvPio2 = SHOAL_D(6.36619772367581382433e-01);
const double kPio2Part1 = SHOAL_D(1.57079632673412561417e+00);
const double kPio2Part2 = SHOAL_D(6.07710050630396597660e-11);
const double kPio2Part2Tail = SHOAL_D(2.02226624879595063154e-21);
const double kRoundShift = SHOAL_D(6755399441055744.0);  // 1.5 * 2^52: x + kRoundShift - kRoundShift rounds
// __kernel_sin's S1..S6 and __kernel_cos's C1..C6.
const double kSinS1 = SHOAL_D(-1.66666666666666324348e-01);
const double kSinS2 = SHOAL_D(8.33333333332248946124e-03);
const double kSinS3 = SHOAL_D(-1.98412698298579493134e-04);
const double kSinS4 = SHOAL_D(2.75573137070700676789e-06);
const double kSinS5 = SHOAL_D(-2.50507602534068634195e-08);
const double kSinS6 = SHOAL_D(1.58969099521155010221e-10);
const double kCosC1 = SHOAL_D(4.16666666666666019037e-02);
const double kCosC2 = SHOAL_D(-1.38888888888741095749e-03);
const double kCosC3 = SHOAL_D(2.48015872894767294178e-05);
const double kCosC4 = SHOAL_D(-2.75573143513906633035e-07);
const double kCosC5 = SHOAL_D(2.08757232129817482790e-09);
const double kCosC6 = SHOAL_D(-1.13596475577881948265e-11);

/// atan(x), rad, in [-pi/2, pi/2]; within 1 ulp of the true value (fdlibm's s_atan.c). NaN gives NaN.
SHOAL_FN double atan_poly(double x) {
  SHOAL_PRECISE const double ax = SHOAL_FABS(x);
  if (SHOAL_ISNAN(x)) {
    SHOAL_PRECISE const double nan = x + x;
    return nan;
  }
  if (ax >= kAtanHuge) {  // 2^66 and beyond (and infinity): pi/2
    SHOAL_PRECISE const double h = kAtanHi3 + kAtanLo3;
    return SHOAL_SIGNBIT(x) ? -h : h;
  }
  if (ax < kAtanTiny) return x;
  // The reduction of s_atan.c: t = ax mapped into |t| < 7/16 around a point c with known atan(c).
  SHOAL_PRECISE double t = x;
  SHOAL_PRECISE double hi = SHOAL_D(0.0), lo = SHOAL_D(0.0);
  bool reduced = true;
  if (ax < kAtanSplit0) {
    reduced = false;
  } else if (ax < kAtanSplit1) {  // c = 1/2
    t = (SHOAL_D(2.0) * ax - SHOAL_D(1.0)) / (SHOAL_D(2.0) + ax);
    hi = kAtanHi0;
    lo = kAtanLo0;
  } else if (ax < kAtanSplit2) {  // c = 1
    t = (ax - SHOAL_D(1.0)) / (ax + SHOAL_D(1.0));
    hi = kAtanHi1;
    lo = kAtanLo1;
  } else if (ax < kAtanSplit3) {  // c = 3/2
    t = (ax - SHOAL_D(1.5)) / (SHOAL_D(1.0) + SHOAL_D(1.5) * ax);
    hi = kAtanHi2;
    lo = kAtanLo2;
  } else {  // c = infinity
    t = SHOAL_D(-1.0) / ax;
    hi = kAtanHi3;
    lo = kAtanLo3;
  }
  SHOAL_PRECISE const double z = t * t;
  SHOAL_PRECISE const double w = z * z;
  // Odd and even halves of the degree-11 polynomial in z (Horner in w).
  SHOAL_PRECISE const double s1 =
      z * (kAtanT0 + w * (kAtanT2 + w * (kAtanT4 + w * (kAtanT6 + w * (kAtanT8 + w * kAtanT10)))));
  SHOAL_PRECISE const double s2 = w * (kAtanT1 + w * (kAtanT3 + w * (kAtanT5 + w * (kAtanT7 + w * kAtanT9))));
  if (!reduced) {
    SHOAL_PRECISE const double small = t - t * (s1 + s2);
    return small;
  }
  SHOAL_PRECISE const double r = hi - ((t * (s1 + s2) - lo) - t);
  return SHOAL_SIGNBIT(x) ? -r : r;
}

/// atan2(y, x), rad, in [-pi, pi]: the angle of the vector (x, y); within 1 ulp of the true value
/// (fdlibm's e_atan2.c), with C's special cases (signed zeros, infinities; NaN gives NaN).
SHOAL_FN double atan2_poly(double y, double x) {
  if (SHOAL_ISNAN(x) || SHOAL_ISNAN(y)) {
    SHOAL_PRECISE const double nan = x + y;
    return nan;
  }
  if (x == SHOAL_D(1.0)) return atan_poly(y);
  const bool ny = SHOAL_SIGNBIT(y), nx = SHOAL_SIGNBIT(x);
  if (y == SHOAL_D(0.0)) return nx ? (ny ? -kAtanPi : kAtanPi) : y;  // atan2(+-0, +-0 or x) keeps y's sign
  if (x == SHOAL_D(0.0)) return ny ? -kAtanHi3 : kAtanHi3;
  if (SHOAL_ISINF(x)) {
    if (SHOAL_ISINF(y)) {
      SHOAL_PRECISE const double a = nx ? SHOAL_D(3.0) * kAtanHi1 : kAtanHi1;
      return ny ? -a : a;
    }
    SHOAL_PRECISE const double a = nx ? kAtanPi : SHOAL_D(0.0);
    return ny ? -a : a;
  }
  if (SHOAL_ISINF(y)) return ny ? -kAtanHi3 : kAtanHi3;
  // |y / x| may overflow (atan gives pi/2) or underflow (then the angle is y / x, or pi for x < 0).
  SHOAL_PRECISE const double z = atan_poly(SHOAL_FABS(y / x));
  if (!nx) return ny ? -z : z;
  SHOAL_PRECISE const double a = kAtanPi - (z - kAtanPiLo);
  return ny ? -a : a;
}

/// sqrt(x^2 + y^2) without overflow or underflow in the squares (scaled by powers of two, which is
/// exact); within about 1 ulp of the true value. An infinite argument gives +infinity (also with
/// a NaN), otherwise a NaN gives NaN.
SHOAL_FN double hypot_poly(double x, double y) {
  SHOAL_PRECISE const double a = SHOAL_FABS(x), b = SHOAL_FABS(y);
  if (SHOAL_ISINF(a)) return a;
  if (SHOAL_ISINF(b)) return b;
  if (SHOAL_ISNAN(a) || SHOAL_ISNAN(b)) {
    SHOAL_PRECISE const double nan = a + b;
    return nan;
  }
  SHOAL_PRECISE const double hi = a > b ? a : b;
  SHOAL_PRECISE double scale = SHOAL_D(1.0), down = SHOAL_D(1.0);
  if (hi > kHypotBig) {
    scale = kHypotUp;
    down = kHypotDown;
  } else if (hi < kHypotSmall) {
    scale = kHypotDown;
    down = kHypotUp;
  }
  SHOAL_PRECISE const double as = a * down, bs = b * down;
  SHOAL_PRECISE const double h = SHOAL_SQRT_FN(as * as + bs * bs) * scale;
  return h;
}

/// __kernel_sin's polynomial for |y| <= pi/4 (a hair more), z = y^2: sin(y) = y + (z y) q with
/// q = S1 + z (S2 + z (S3 + z (S4 + z (S5 + z S6)))). The one copy of it: sincos_reduced and the
/// arc factors of kernels/zoh_agent.hpp (and the lane kernels through them) evaluate q here.
SHOAL_FN double sin_poly_q(double z) {
  SHOAL_PRECISE double r = kSinS2 + z * (kSinS3 + z * (kSinS4 + z * (kSinS5 + z * kSinS6)));
  SHOAL_PRECISE double q = kSinS1 + z * r;
  return q;
}

/// sin(y) from y, z = y^2 and q = sin_poly_q(z), as __kernel_sin adds them up.
SHOAL_FN double sin_from_q(double y, double z, double q) {
  SHOAL_PRECISE double s = y + (z * y) * q;
  return s;
}

/// __kernel_cos's polynomial, z = y^2: r = z (C1 + z (C2 + z (C3 + z (C4 + z (C5 + z C6))))), so
/// that cos(y) = 1 - z/2 + z r (cos_from_r).
SHOAL_FN double cos_poly_r(double z) {
  SHOAL_PRECISE double r = z * (kCosC1 + z * (kCosC2 + z * (kCosC3 + z * (kCosC4 + z * (kCosC5 + z * kCosC6)))));
  return r;
}

/// cos(y) from z = y^2 and r = cos_poly_r(z), as __kernel_cos adds them up (1 - z/2 first, then
/// the rounding error of that difference and z r).
SHOAL_FN double cos_from_r(double z, double r) {
  SHOAL_PRECISE double hz = SHOAL_D(0.5) * z;
  SHOAL_PRECISE double w = SHOAL_D(1.0) - hz;
  SHOAL_PRECISE double c = w + (((SHOAL_D(1.0) - w) - hz) + z * r);
  return c;
}

/// s = sin(r), c = cos(r) for |r| < 1e5 rad: the reduction by pi/2 and the fdlibm kernels that
/// kernels/sincos.hpp had inline (the same operations, so the same bits). Within 1 ulp of glibc
/// for |r| < 1e3, 2 ulp up to 1e5 (the three-piece pi/2 loses a bit for large multiples).
SHOAL_FN void sincos_reduced(double r, SHOAL_OUT(double) s, SHOAL_OUT(double) c) {
  SHOAL_PRECISE double fn = (r * kInvPio2 + kRoundShift) - kRoundShift;
  SHOAL_PRECISE double rr = (r - fn * kPio2Part1) - fn * kPio2Part2;
  SHOAL_PRECISE double y = rr - fn * kPio2Part2Tail;  // |y| <= pi/4 (plus a hair)
  SHOAL_PRECISE double z = y * y;
  SHOAL_PRECISE double sy = sin_from_q(y, z, sin_poly_q(z));
  SHOAL_PRECISE double cy = cos_from_r(z, cos_poly_r(z));
  // Quadrant: n mod 4 of the rounded multiple (|fn| < 2^16 here, so an int holds it; & 3 of a
  // negative int is its residue mod 4 in two's complement, in C++ and GLSL alike).
  // Selects rather than a switch, so that a lane loop over agents stays branch-free (vectorises).
  const int q = SHOAL_INT(fn) & 3;
  SHOAL_PRECISE const double ss = (q & 1) == 0 ? sy : cy;
  SHOAL_PRECISE const double cc = (q & 1) == 0 ? cy : sy;
  s = (q & 2) == 0 ? ss : -ss;
  c = ((q + 1) & 2) == 0 ? cc : -cc;  // q = 0 or 3
}

/// std::min(std::max(x, lo), hi) as the C++ library defines them, (x < lo ? lo : x), then
/// (hi < m ? hi : m), so a NaN x stays NaN: the input limits of 5.4 (kernels/control_law.hpp)
/// and the zero-order-hold substep (kernels/zoh_agent.hpp) clamp with this.
SHOAL_FN double clamp_to(double x, double lo, double hi) {
  SHOAL_PRECISE double m = (x < lo) ? lo : x;
  SHOAL_PRECISE double r = (hi < m) ? hi : m;
  return r;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_AGENT_MATH_HPP
