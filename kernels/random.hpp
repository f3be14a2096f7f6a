#pragma once
// Counter-based random numbers: a value is a pure function of (seed, agent, step, stream, index),
// so results never depend on thread count, memory order or how many numbers another agent drew.
#include <cmath>
#include <cstdint>
#include <numbers>

namespace shoal::kernels {

/// Random streams; each use of randomness in the model has its own.
enum class Stream : std::uint32_t {
  kFoodDirection = 1,
  kFoodDistance = 2,
  kPredatorDirection = 3,
  kPredatorDistance = 4,
  kLayoutJitter = 5,
};

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// 64 random bits for one key. Chained mixing keeps nearby keys uncorrelated.
constexpr std::uint64_t random_bits(std::uint64_t seed, std::uint64_t agent, std::uint64_t step, Stream stream,
                                    std::uint32_t index) {
  std::uint64_t h = mix64(seed + 0x9e3779b97f4a7c15ull);
  h = mix64(h ^ (agent + 0x632be59bd9b4e019ull));
  h = mix64(h ^ (step + 0x8cb92ba72f3d8dd7ull));
  h = mix64(h ^ ((static_cast<std::uint64_t>(stream) << 32) | index));
  return h;
}

/// Uniform in (0, 1): 53 random bits, never exactly 0 or 1.
constexpr double uniform01(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/// Two independent standard normal deviates for one key (Box-Muller on two uniforms).
inline void normal_pair(std::uint64_t seed, std::uint64_t agent, std::uint64_t step, Stream stream, double& n0,
                        double& n1) {
  const double a = uniform01(random_bits(seed, agent, step, stream, 0));
  const double b = uniform01(random_bits(seed, agent, step, stream, 1));
  const double r = std::sqrt(-2.0 * std::log(a));
  const double phi = 2.0 * std::numbers::pi * b;
  n0 = r * std::cos(phi);
  n1 = r * std::sin(phi);
}

}  // namespace shoal::kernels
