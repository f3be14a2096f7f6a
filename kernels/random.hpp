#pragma once
// Counter-based random numbers: a value is a pure function of (seed, agent, step, stream, index),
// so results never depend on thread count, memory order or how many numbers another agent drew.
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "kernels/sincos.hpp"

namespace shoal::kernels {

/// Random streams; each use of randomness in the model has its own.
enum class Stream : std::uint32_t {
  kFoodDirection = 1,
  kFoodDistance = 2,
  kPredatorDirection = 3,
  kPredatorDistance = 4,
  kLayoutJitter = 5,
  kTargetDirection = 6,  ///< the predator's measurement of its target (4.34)
  kTargetDistance = 7,
};

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// The first three links of random_bits' chain (seed, agent, step): shared by every stream and index
/// of one agent and step, so a kernel drawing several numbers computes it once.
constexpr std::uint64_t random_prefix(std::uint64_t seed, std::uint64_t agent, std::uint64_t step) {
  std::uint64_t h = mix64(seed + 0x9e3779b97f4a7c15ull);
  h = mix64(h ^ (agent + 0x632be59bd9b4e019ull));
  return mix64(h ^ (step + 0x8cb92ba72f3d8dd7ull));
}

/// The last link of random_bits' chain: 64 random bits for (stream, index) after a random_prefix.
constexpr std::uint64_t random_bits_from(std::uint64_t prefix, Stream stream, std::uint32_t index) {
  return mix64(prefix ^ ((static_cast<std::uint64_t>(stream) << 32) | index));
}

/// 64 random bits for one key. Chained mixing keeps nearby keys uncorrelated.
constexpr std::uint64_t random_bits(std::uint64_t seed, std::uint64_t agent, std::uint64_t step, Stream stream,
                                    std::uint32_t index) {
  return random_bits_from(random_prefix(seed, agent, step), stream, index);
}

/// Uniform in (0, 1): 53 random bits, never exactly 0 or 1.
constexpr double uniform01(std::uint64_t bits) {
  // The 53-bit integer converted from its two 32-bit halves, hi 2^32 + lo: exact (below 2^53), so
  // static_cast<double>(bits >> 11)'s value, without a 64-bit integer conversion (which AVX-512F
  // and AVX2 lack), so that lane loops over agents vectorise.
  const std::uint64_t j = bits >> 11;
  const double hi = static_cast<double>(static_cast<std::uint32_t>(j >> 32));
  const double lo = static_cast<double>(static_cast<std::uint32_t>(j));
  return (hi * 4294967296.0 + lo + 0.5) * (1.0 / 9007199254740992.0);
}

/// Natural log of x for x in (0, 1] (the uniforms above; no subnormals, zeros, infinities or NaN):
/// fdlibm's __ieee754_log (Sun Microsystems 1993) inline, argument reduction to [sqrt(2)/2,
/// sqrt(2)) by the exponent bits and its degree-14 polynomial in s = f / (2 + f). Plain IEEE
/// operations, so a pure function of x on every machine; within 1 ulp of the true log.
inline double log_poly(double x) {
  constexpr double kLn2Hi = 6.93147180369123816490e-01, kLn2Lo = 1.90821492927058770002e-10;
  constexpr double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01, Lg3 = 2.857142874366239149e-01,
                   Lg4 = 2.222219843214978396e-01, Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
                   Lg7 = 1.479819860511658591e-01;
  const auto bits = std::bit_cast<std::uint64_t>(x);
  auto hx = static_cast<std::int32_t>(bits >> 32);
  std::int32_t k = (hx >> 20) - 1023;
  hx &= 0x000fffff;
  const std::int32_t i = (hx + 0x95f64) & 0x100000;
  // x / 2^k scaled into [sqrt(2)/2, sqrt(2)): the high word's exponent set to 0 or -1.
  const auto hi = static_cast<std::uint64_t>(static_cast<std::uint32_t>(hx | (i ^ 0x3ff00000)));
  const double xr = std::bit_cast<double>((hi << 32) | (bits & 0xffffffffull));
  k += i >> 20;
  const double f = xr - 1.0;
  const double dk = static_cast<double>(k);
  const double s = f / (2.0 + f);
  const double z = s * s, w = z * z;
  const double t1 = w * (Lg2 + w * (Lg4 + w * Lg6));
  const double t2 = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7)));
  const double r = t2 + t1;
  // Both of fdlibm's branches, then a select: no control flow, so lane loops vectorise.
  const double hfsq = 0.5 * f * f;
  const double near = dk * kLn2Hi - ((hfsq - (s * (hfsq + r) + dk * kLn2Lo)) - f);
  const double far = dk * kLn2Hi - ((s * (f - r) - dk * kLn2Lo) - f);
  return (((hx - 0x6147a) | (0x6b851 - hx)) > 0) ? near : far;
}

/// Two independent standard normal deviates from a random_prefix and a stream: Box-Muller on the
/// uniforms of indices 0 and 1, with the deterministic log_poly and sincos_poly instead of libm
/// (the same transform as before, to within an ulp of each factor; cheaper, and inline).
inline void normal_pair_from(std::uint64_t prefix, Stream stream, double& n0, double& n1) {
  const double a = uniform01(random_bits_from(prefix, stream, 0));
  const double b = uniform01(random_bits_from(prefix, stream, 1));
  const double r = std::sqrt(-2.0 * log_poly(a));
  double s, c;
  sincos_poly(2.0 * std::numbers::pi * b, s, c);
  n0 = r * c;
  n1 = r * s;
}

/// Two independent standard normal deviates for one key (normal_pair_from).
inline void normal_pair(std::uint64_t seed, std::uint64_t agent, std::uint64_t step, Stream stream, double& n0,
                        double& n1) {
  normal_pair_from(random_prefix(seed, agent, step), stream, n0, n1);
}

}  // namespace shoal::kernels
