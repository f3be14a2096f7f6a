// The counter-based random numbers of kernels/random.hpp in GLSL: 64-bit words as uvec2 (x = low
// half, y = high half), SplitMix64's finaliser, the uniforms, fdlibm's log and Box-Muller, each
// the same operations as the C++ (tests/test_gpu_kernels.cpp checks the normals bitwise).
#include "common.glsl"

uvec2 add64(uvec2 a, uvec2 b) {
  uint carry;
  const uint lo = uaddCarry(a.x, b.x, carry);
  return uvec2(lo, a.y + b.y + carry);
}
uvec2 mul64(uvec2 a, uvec2 b) {  // the low 64 bits of a b
  uint hi, lo;
  umulExtended(a.x, b.x, hi, lo);
  return uvec2(lo, hi + a.x * b.y + a.y * b.x);
}
uvec2 shr64(uvec2 a, uint s) { return uvec2((a.x >> s) | (a.y << (32u - s)), a.y >> s); }  // 0 < s < 32

/// kernels::mix64 (SplitMix64's finaliser).
uvec2 mix64(uvec2 z) {
  z = mul64(z ^ shr64(z, 30u), uvec2(0x1ce4e5b9u, 0xbf58476du));
  z = mul64(z ^ shr64(z, 27u), uvec2(0x133111ebu, 0x94d049bbu));
  return z ^ shr64(z, 31u);
}

/// kernels::random_prefix(seed, agent, step).
uvec2 random_prefix(uvec2 seed, uint agent, uvec2 step) {
  uvec2 h = mix64(add64(seed, uvec2(0x7f4a7c15u, 0x9e3779b9u)));
  h = mix64(h ^ add64(uvec2(agent, 0u), uvec2(0xd9b4e019u, 0x632be59bu)));
  return mix64(h ^ add64(step, uvec2(0x2f3d8dd7u, 0x8cb92ba7u)));
}

/// kernels::random_bits_from(prefix, stream, index).
uvec2 random_bits_from(uvec2 prefix, uint stream, uint index) { return mix64(prefix ^ uvec2(index, stream)); }

/// kernels::uniform01: (53 bits + 0.5) / 2^53.
double uniform01(uvec2 bits) {
  const uint hi = bits.y >> 11u;                      // top 21 of the 53 bits
  const uint lo = (bits.x >> 11u) | (bits.y << 21u);  // low 32
  precise double v = double(hi) * 4294967296.0lf + double(lo);  // exact: < 2^53
  precise double u = (v + 0.5lf) * (1.0lf / 9007199254740992.0lf);
  return u;
}

/// kernels::log_poly: fdlibm's __ieee754_log for x in (0, 1].
double log_poly(double x) {
  const double kLn2Hi = 6.93147180369123816490e-01lf, kLn2Lo = 1.90821492927058770002e-10lf;
  const double Lg1 = 6.666666666666735130e-01lf, Lg2 = 3.999999999940941908e-01lf,
               Lg3 = 2.857142874366239149e-01lf, Lg4 = 2.222219843214978396e-01lf,
               Lg5 = 1.818357216161805012e-01lf, Lg6 = 1.531383769920937332e-01lf,
               Lg7 = 1.479819860511658591e-01lf;
  const uvec2 b = unpackDouble2x32(x);
  int hx = int(b.y);
  int k = (hx >> 20) - 1023;
  hx &= 0x000fffff;
  const int i = (hx + 0x95f64) & 0x100000;
  precise double xr = packDouble2x32(uvec2(b.x, uint(hx | (i ^ 0x3ff00000))));
  k += i >> 20;
  precise double f = xr - 1.0lf;
  precise double dk = double(k);
  precise double s = f / (2.0lf + f);
  precise double z = s * s;
  precise double w = z * z;
  precise double t1 = w * (Lg2 + w * (Lg4 + w * Lg6));
  precise double t2 = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7)));
  precise double r = t2 + t1;
  precise double result;
  if (((hx - 0x6147a) | (0x6b851 - hx)) > 0) {
    precise double hfsq = 0.5lf * f * f;
    result = dk * kLn2Hi - ((hfsq - (s * (hfsq + r) + dk * kLn2Lo)) - f);
  } else {
    result = dk * kLn2Hi - ((s * (f - r) - dk * kLn2Lo) - f);
  }
  return result;
}

/// kernels::normal_pair_from: Box-Muller on the uniforms of indices 0 and 1 of one stream.
void normal_pair_from(uvec2 prefix, uint stream, out double n0, out double n1) {
  precise double a = uniform01(random_bits_from(prefix, stream, 0u));
  precise double b = uniform01(random_bits_from(prefix, stream, 1u));
  precise double r = sqrt(-2.0lf * log_poly(a));
  double s, c;
  sincos_poly(kTwoPi * b, s, c);
  precise double m0 = r * c;
  precise double m1 = r * s;
  n0 = m0;
  n1 = m1;
}
