// kernels/agent_math.hpp against glibc: the largest error in ulps on random inputs over many
// binades and on the model's own ranges, C's special cases (zeros, signs, infinities, NaN), and
// sincos_reduced bitwise against the integer-quadrant sincos it replaced.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>

#include "kernels/agent_math.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"

namespace {

using namespace shoal::kernels;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Distance in ulps between two finite doubles of the same sign (or zeros): the difference of their
// positions on the ordered integer line.
std::int64_t ordered(double x) {
  const auto i = std::bit_cast<std::int64_t>(x);
  return i < 0 ? std::numeric_limits<std::int64_t>::min() - i : i;
}
double ulps(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b) ? 0.0 : 1e300;
  return std::fabs(static_cast<double>(ordered(a) - ordered(b)));
}

// A double with a random sign, a log-uniform magnitude over [2^lo, 2^hi) and random mantissa bits.
double wide(std::mt19937_64& rng, int lo, int hi) {
  std::uniform_int_distribution<int> e(lo, hi - 1);
  const double m = 1.0 + static_cast<double>(rng() >> 12) * 0x1p-52;
  const double v = std::ldexp(m, e(rng));
  return (rng() & 1) ? -v : v;
}

// The sincos_poly body before it moved to agent_math.hpp (integer quadrant), kept to show the
// move changed no bit.
void sincos_int_quadrant(double x, double& s, double& c) {
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_2t = 2.02226624879595063154e-21;
  constexpr double kShift = 6755399441055744.0;
  const double fn = (x * kInvPio2 + kShift) - kShift;
  const auto n = static_cast<std::int64_t>(fn);
  const double r = (x - fn * kPio2_1) - fn * kPio2_2;
  const double y = r - fn * kPio2_2t;
  const double z = y * y;
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
                   S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double sr = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  const double sy = y + (z * y) * (S1 + z * sr);
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
                   C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double cr = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
  const double hz = 0.5 * z;
  const double w = 1.0 - hz;
  const double cy = w + (((1.0 - w) - hz) + z * cr);
  switch (n & 3) {
    case 0:
      s = sy;
      c = cy;
      break;
    case 1:
      s = cy;
      c = -sy;
      break;
    case 2:
      s = -sy;
      c = -cy;
      break;
    default:
      s = -cy;
      c = sy;
      break;
  }
}

constexpr int kSamples = 2000000;

TEST(AgentMath, Atan2WithinOneUlpOfLibm) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  double worst = 0, worst_model = 0;
  for (int i = 0; i < kSamples; ++i) {
    // Half over the whole exponent range (including subnormal quotients and overflowing ones),
    // half the model's: velocities and offsets of a few m or m/s.
    const bool any = i & 1;
    const double y = any ? wide(rng, -1070, 1023) : 5.0 * unit(rng);
    const double x = any ? wide(rng, -1070, 1023) : 5.0 * unit(rng);
    const double e = ulps(atan2_poly(y, x), std::atan2(y, x));
    (any ? worst : worst_model) = std::max(any ? worst : worst_model, e);
  }
  std::printf("atan2_poly: max %.0f ulp (wide), %.0f ulp (|x|, |y| < 5) over %d samples each\n", worst, worst_model,
              kSamples / 2);
  EXPECT_LE(worst, 1.0);
  EXPECT_LE(worst_model, 1.0);
}

TEST(AgentMath, AtanWithinOneUlpOfLibm) {
  std::mt19937_64 rng(15);
  double worst = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = (i & 1) ? wide(rng, -40, 80) : wide(rng, -3, 3);  // every reduction interval
    worst = std::max(worst, ulps(atan_poly(x), std::atan(x)));
  }
  std::printf("atan_poly: max %.0f ulp over %d samples\n", worst, kSamples);
  EXPECT_LE(worst, 1.0);
}

TEST(AgentMath, HypotWithinOneUlpOfLibm) {
  std::mt19937_64 rng(16);
  double worst = 0;
  for (int i = 0; i < kSamples; ++i) {
    const bool any = i & 1;
    const double x = any ? wide(rng, -1074, 1024) : wide(rng, -20, 10);
    // Often of a similar size (the hard case for the naive sum), sometimes far apart.
    const double y = (i % 3 == 0) ? wide(rng, -1074, 1024) : x * (0.5 + static_cast<double>(rng() >> 11) * 0x1p-53);
    worst = std::max(worst, ulps(hypot_poly(x, y), std::hypot(x, y)));
  }
  std::printf("hypot_poly: max %.0f ulp over %d samples\n", worst, kSamples);
  EXPECT_LE(worst, 1.0);
}

TEST(AgentMath, SincosReducedWithinOneUlpOfLibmAndBitwiseTheOldPolynomial) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> big(-1e5, 1e5), small(-8.0, 8.0);
  double worst = 0, worst_big = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = (i % 4 == 0) ? big(rng) : (i % 4 == 1) ? wide(rng, -60, 16) : small(rng);
    if (!(std::fabs(x) < 1e5)) continue;
    double s, c, s0, c0;
    sincos_reduced(x, s, c);
    sincos_int_quadrant(x, s0, c0);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(s), std::bit_cast<std::uint64_t>(s0)) << x;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(c), std::bit_cast<std::uint64_t>(c0)) << x;
    double& w = std::fabs(x) < 1e3 ? worst : worst_big;
    w = std::max({w, ulps(s, std::sin(x)), ulps(c, std::cos(x))});
  }
  // Multiples of pi/2 and their neighbours, where the quadrant changes.
  for (int k = -1000; k <= 1000; ++k) {
    for (double x = std::nextafter(k * 1.5707963267948966, -kInf), j = 0; j < 3; ++j, x = std::nextafter(x, kInf)) {
      double s, c, s0, c0;
      sincos_reduced(x, s, c);
      sincos_int_quadrant(x, s0, c0);
      ASSERT_EQ(std::bit_cast<std::uint64_t>(s), std::bit_cast<std::uint64_t>(s0)) << x;
      ASSERT_EQ(std::bit_cast<std::uint64_t>(c), std::bit_cast<std::uint64_t>(c0)) << x;
    }
  }
  std::printf("sincos_reduced: max %.0f ulp for |x| < 1e3, %.0f ulp for 1e3 <= |x| < 1e5\n", worst, worst_big);
  EXPECT_LE(worst, 1.0);
  EXPECT_LE(worst_big, 2.0);  // the three-piece pi/2 loses a bit for large multiples
}

// Same value and, for zeros, the same sign; NaN matches NaN.
void expect_same(double got, double want, const char* what) {
  if (std::isnan(want)) {
    EXPECT_TRUE(std::isnan(got)) << what;
    return;
  }
  EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(want))
      << what << ": " << got << " vs " << want;
}

TEST(AgentMath, Atan2SpecialCasesAsC) {
  const double v[] = {0.0, -0.0, 1.0, -1.0, 0.5, -3.0, 1e-310, -1e-310, 1e308, -1e308, kInf, -kInf, kNaN};
  for (double y : v)
    for (double x : v) {
      char what[96];
      std::snprintf(what, sizeof what, "atan2(%g, %g)", y, x);
      const double want = std::atan2(y, x), got = atan2_poly(y, x);
      if (std::isnan(want) || want == 0.0 || std::isinf(x) || std::isinf(y)) {
        expect_same(got, want, what);  // exact: zeros with their signs, multiples of pi/4, NaN
      } else {
        EXPECT_LE(ulps(got, want), 1.0) << what;
      }
    }
}

TEST(AgentMath, AtanAndHypotSpecialCasesAsC) {
  for (double x : {0.0, -0.0, 1e-310, -1e-310, 1.0, -1.0, 1e300, -1e300, kInf, -kInf, kNaN})
    expect_same(atan_poly(x), std::atan(x), "atan");
  const double v[] = {0.0, -0.0, 3.0, -4.0, 1e-320, 1e308, -1e308, kInf, -kInf, kNaN};
  for (double y : v)
    for (double x : v) {
      char what[96];
      std::snprintf(what, sizeof what, "hypot(%g, %g)", x, y);
      const double want = std::hypot(x, y), got = hypot_poly(x, y);
      if (std::isnan(want) || std::isinf(want) || want == 0.0) {
        expect_same(got, want, what);
      } else {
        EXPECT_LE(ulps(got, want), 1.0) << what;
      }
    }
  expect_same(hypot_poly(3.0, -4.0), 5.0, "3-4-5");
  expect_same(hypot_poly(1e308, 1e308), std::hypot(1e308, 1e308), "no overflow");
}

TEST(AgentMath, WrapAngleNearPathIsRemaindersBits) {
  // types.hpp's wrap_angle skips std::remainder within 9 rad; the bits must be remainder's.
  constexpr double kPi = 3.141592653589793, kTwoPi = 2.0 * kPi;
  auto by_remainder = [&](double a) {
    if (a > -kPi && a <= kPi) return a;
    a = std::remainder(a, kTwoPi);
    return a <= -kPi ? a + kTwoPi : a;
  };
  std::mt19937_64 rng(18);
  std::uniform_real_distribution<double> u(-9.5, 9.5);
  for (int i = 0; i < kSamples; ++i) {
    const double a = u(rng);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(wrap_angle(a)), std::bit_cast<std::uint64_t>(by_remainder(a))) << a;
  }
  for (double a : {kPi, -kPi, std::nextafter(kPi, 10.0), std::nextafter(-kPi, -10.0), 9.0, -9.0, 3 * kPi, -3 * kPi,
                   std::nextafter(9.0, 10.0), kTwoPi, -kTwoPi, 0.0, -0.0})
    EXPECT_EQ(std::bit_cast<std::uint64_t>(wrap_angle(a)), std::bit_cast<std::uint64_t>(by_remainder(a))) << a;
  EXPECT_TRUE(std::isnan(wrap_angle(kNaN)));
}

}  // namespace
