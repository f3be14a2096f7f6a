#pragma once
// Small types every kernel family shares: agent modes, error flags, angle wrapping.
#include <cmath>
#include <cstdint>
#include <numbers>

namespace shoal::kernels {

/// What an agent is doing; stored as one byte per agent.
enum class Mode : std::uint8_t {
  kForage = 0,    ///< following the fish-prey reference (5.1), controller (5.31)
  kEvade = 1,     ///< following a straight evasion line (4.25), controller (5.12)
  kCaptured = 2,  ///< caught by the predator and removed from the loop (only if the scene asks)
};

/// Error flags a kernel sets per agent instead of throwing; sim turns them into one clear error.
enum Flag : std::uint8_t {
  kFlagNone = 0,
  kFlagFlSingular = 1u << 0,        ///< feedback linearisation (5.2): |u1| fell below the guard speed
  kFlagNonFinite = 1u << 1,         ///< a non-finite value was produced
  kFlagNeighborOverflow = 1u << 2,  ///< a neighbour query hit its capacity
  kFlagBeyondPoly = 1u << 3,  ///< GPU only: an argument past the polynomials (sin/cos |x| >= 1e5 rad) has no bitwise
                              ///< copy of the CPU's libm result
};

/// Wraps an angle to (-pi, pi], rad.
inline double wrap_angle(double a) {
  constexpr double kPi = std::numbers::pi;
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  if (a > -kPi && a <= kPi) return a;
  // Within 9 rad (< 3 pi) remainder's quotient is -1 or 1 and a -/+ 2 pi is exact (Sterbenz), so
  // this is remainder's result bit for bit, without the libm call (a - 2 pi > -pi for a > pi, and
  // a = -pi, a tie that remainder rounds to 0, ends at pi either way; remainder(-2 pi) is -0).
  if (a > kPi && a <= 9.0) return a - kTwoPi;
  if (a <= -kPi && a >= -9.0) return a == -kTwoPi ? -0.0 : a + kTwoPi;  // remainder keeps a's sign
  a = std::remainder(a, kTwoPi);                                        // in [-pi, pi]
  return a <= -kPi ? a + kTwoPi : a;
}

}  // namespace shoal::kernels
