// Shared fp64 code of the compute kernels. The elementary functions (atan_poly, atan2_poly,
// hypot_poly, sincos_reduced, their polynomials' constants) and clamp_to (the input limits) are
// kernels/agent_math.hpp itself, included below: one source for C++ and GLSL
// (gpu/embed_shaders.cmake writes its SHOAL_D(x) literals as xLF). Here: what each language has
// its own of, the GLSL side of kernels/types.hpp (wrap_angle, whose CPU side is std::remainder)
// and of kernels/sincos.hpp (sincos_poly, whose CPU side falls back to libm), operation for
// operation, and the NaN tests from the bits. Every double is `precise` (no contraction into fma,
// no reassociation) and every constant carries `lf` (a literal without it is a float).
// tests/test_gpu_kernels.cpp checks each kernel bitwise against its CPU kernel, and that no shader
// has a copy of a function or a constant of the shared headers.
//
// The CPU kernels call libm in three places the GPU has no copy of: std::sin/std::cos for
// |x| >= 1e5 in sincos_poly and std::remainder in wrap_angle. remainder is exact in IEEE
// arithmetic, so remainder_two_pi below reproduces it bit for bit (for |a| < kWrapExactLimit); a
// sine of an argument past 1e5 cannot be matched, so those arguments (and angles past the exact
// remainder's range) set g_beyond_poly, which the kernels turn into kFlagBeyondPoly.

#include "kernels/agent_math.hpp"
// soft_two_prod, the exact product (below)
#include "kernels/soft_fp64.hpp"

const double kPi = kAtanPi;                 // std::numbers::pi (agent_math.hpp names that double)
const double kTwoPi = 6.283185307179586lf;  // 2 pi, exact doubling of kPi
const double kSincosPolyLimit = 1.0e5lf;
const double kWrapExactLimit = 1.0e15lf;
const uint kFlagNonFinite = 2u;
const uint kFlagBeyondPoly = 8u;

/// Set by a function that met an argument outside the range the GPU reproduces bitwise.
bool g_beyond_poly = false;

/// The item this invocation works on: 1D dispatches overflow into y (ComputeProgram::dispatch);
/// LOCAL_SIZE is the work-group size every program is compiled with.
uint item_index() {
  return gl_GlobalInvocationID.y * (gl_NumWorkGroups.x * uint(LOCAL_SIZE)) + gl_GlobalInvocationID.x;
}

/// NaN and finiteness from the bits, so no compiler's NaN assumptions reach them.
bool is_nan(double x) {
  const uvec2 b = unpackDouble2x32(x);
  return (b.y & 0x7ff00000u) == 0x7ff00000u && ((b.y & 0x000fffffu) | b.x) != 0u;
}
bool is_finite(double x) { return (unpackDouble2x32(x).y & 0x7ff00000u) != 0x7ff00000u; }

/// a - n 2pi, exact (the value is representable: |a - n 2pi| <= pi and a, n 2pi share a binade).
double minus_multiple(double a, double n) {
  double p, e;
  soft_two_prod(n, kTwoPi, p, e);
  precise double r = (a - p) - e;
  return r;
}

/// std::remainder(a, 2pi) bit for bit for finite |a| < kWrapExactLimit: the IEEE remainder, with
/// n = a / 2pi rounded to nearest (ties to even) and the exact subtraction above.
double remainder_two_pi(double a) {
  precise double q = a / kTwoPi;
  precise double n = roundEven(q);
  precise double r = minus_multiple(a, n);
  // The rounded quotient can miss the nearest integer by one near a half: step to it.
  if (r > kPi) {
    n = n + 1.0lf;
    r = minus_multiple(a, n);
  } else if (r < -kPi) {
    n = n - 1.0lf;
    r = minus_multiple(a, n);
  }
  // |r| == pi is a tie: IEEE takes the even n.
  if ((r == kPi || r == -kPi) && mod(n, 2.0lf) != 0.0lf) {
    n = r > 0.0lf ? n + 1.0lf : n - 1.0lf;
    r = minus_multiple(a, n);
  }
  if (r == 0.0lf) r = a < 0.0lf ? -r : r;  // an exact zero keeps the sign of a, as remainder's does
  return r;
}

/// kernels::wrap_angle: wraps to (-pi, pi], rad.
double wrap_angle(double a) {
  if (!is_nan(a) && a > -kPi && a <= kPi) return a;
  if (!is_finite(a)) {
    precise double nan_value = a - a;  // remainder(inf or NaN, 2pi) is NaN
    return nan_value;
  }
  if (abs(a) >= kWrapExactLimit) g_beyond_poly = true;
  precise double r = remainder_two_pi(a);
  precise double up = r + kTwoPi;
  return r <= -kPi ? up : r;
}

/// kernels::sincos_poly: s = sin(x), c = cos(x), x in rad. The polynomial path is
/// sincos_reduced of kernels/agent_math.hpp, the very file the CPU kernels include.
void sincos_poly(double x, out double s, out double c) {
  if (is_nan(x) || !(abs(x) < kSincosPolyLimit)) {
    // libm's sin/cos of NaN or infinity is NaN (x - x); a finite |x| >= 1e5 has no copy here.
    if (is_finite(x)) g_beyond_poly = true;
    precise double nan_value = x - x;
    s = nan_value;
    c = nan_value;
    return;
  }
  // precise on the results makes every operation that contributes to them exact (no fma), inside
  // the included functions too: the GLSL rules of `precise` follow the value, not the scope.
  precise double ps, pc;
  sincos_reduced(x, ps, pc);
  s = ps;
  c = pc;
}

/// Reads byte i of a byte column packed four to a word.
#define SHOAL_BYTE(words, base, i) ((words[(base) + ((i) >> 2)] >> (((i) & 3u) * 8u)) & 0xffu)
