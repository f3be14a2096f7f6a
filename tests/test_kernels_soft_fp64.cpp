// kernels/soft_fp64.hpp against the hardware's IEEE division and square root, bit for bit (NaNs
// included: the header follows x86's NaN rules): random bit patterns, random mantissas over the
// whole exponent range, cases built next to a rounding midpoint, quotients in the subnormal range
// and around overflow, exhaustive small integers, and every pair of special values. About 17
// million cases, a few seconds (label unit).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "kernels/soft_fp64.hpp"

namespace {

using shoal::kernels::soft_div;
using shoal::kernels::soft_sqrt;

// The hardware's operations, kept out of constant folding.
double hw_div(double a, double b) {
  volatile double x = a;
  return x / b;
}
double hw_sqrt(double a) {
  volatile double x = a;
  return std::sqrt(x);
}

std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }
double from_bits(std::uint64_t b) { return std::bit_cast<double>(b); }

std::string hex(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a (0x%016llx)", x, static_cast<unsigned long long>(bits(x)));
  return buf;
}

// Counts the cases and keeps the first few mismatches.
struct Tally {
  std::int64_t cases = 0, failures = 0;
  std::vector<std::string> first;
  void div(double a, double b) {
    ++cases;
    const double want = hw_div(a, b), got = soft_div(a, b);
    if (bits(want) == bits(got)) return;
    if (++failures <= 5) first.push_back(hex(a) + " / " + hex(b) + ": soft " + hex(got) + ", IEEE " + hex(want));
  }
  void sqrt(double a) {
    ++cases;
    const double want = hw_sqrt(a), got = soft_sqrt(a);
    if (bits(want) == bits(got)) return;
    if (++failures <= 5) first.push_back("sqrt " + hex(a) + ": soft " + hex(got) + ", IEEE " + hex(want));
  }
  void expect_clean(const char* what) const {
    std::printf("%s: %lld cases, %lld mismatches\n", what, static_cast<long long>(cases),
                static_cast<long long>(failures));
    EXPECT_EQ(failures, 0) << what << ": first mismatches:\n"
                           << [&] {
                                std::string s;
                                for (const auto& f : first) s += "  " + f + "\n";
                                return s;
                              }();
  }
};

// A positive double 2^e times a random mantissa in [1, 2).
double mantissa_times(std::mt19937_64& rng, int e) { return std::ldexp(1.0 + (rng() >> 12) * 0x1p-52, e); }

TEST(SoftFp64, DivisionRandomBitPatterns) {
  std::mt19937_64 rng(1);
  Tally t;
  for (int i = 0; i < 3'000'000; ++i) t.div(from_bits(rng()), from_bits(rng()));
  t.expect_clean("division, random bits");
}

TEST(SoftFp64, DivisionRandomMantissasEveryExponent) {
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<int> e(-1074, 1023);
  Tally t;
  for (int i = 0; i < 2'000'000; ++i) {
    double a = mantissa_times(rng, e(rng)), b = mantissa_times(rng, e(rng));
    if (rng() & 1) a = -a;
    if (rng() & 1) b = -b;
    t.div(a, b);
  }
  t.expect_clean("division, every exponent");
}

// a = fma(q, b, (ulp(q)/2) b): the correctly rounded (q + ulp/2) b, so a / b lies within an ulp of
// a's rounding of the midpoint between q and its successor: the hardest cases to round.
TEST(SoftFp64, DivisionNearMidpoints) {
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> e(-400, 400);
  Tally t;
  for (int i = 0; i < 1'500'000; ++i) {
    const double q = mantissa_times(rng, e(rng)), b = mantissa_times(rng, e(rng));
    const double half = (std::nextafter(q, 2 * q) - q) * 0.5;
    const double a = std::fma(q, b, half * b);
    t.div(a, b);
    t.div(std::nextafter(a, 0.0), b);
    t.div(std::nextafter(a, 2 * a), b);
  }
  t.expect_clean("division, near midpoints");
}

TEST(SoftFp64, DivisionSubnormalAndOverflowingQuotients) {
  std::mt19937_64 rng(4);
  std::uniform_int_distribution<int> sub(-1080, -1020), over(1020, 1026), ea(-1074, 1023);
  Tally t;
  for (int i = 0; i < 700'000; ++i) {
    const double a = mantissa_times(rng, ea(rng));
    int ia = 0;
    std::frexp(a, &ia);
    // b so that a / b lands at 2^sub or 2^over (b itself kept finite and nonzero).
    const int eb1 = std::clamp(ia - sub(rng), -1074, 1023), eb2 = std::clamp(ia - over(rng), -1074, 1023);
    t.div(a, mantissa_times(rng, eb1));
    t.div(-a, mantissa_times(rng, eb2));
    // Midpoints of the subnormal grid: a = (k + 1/2) 2^-1074 b, exactly.
    const double k = static_cast<double>(rng() % 4096);
    const double b = mantissa_times(rng, static_cast<int>(rng() % 60) + 1);
    t.div(std::ldexp((k + 0.5) * b, -1074), b);
  }
  t.expect_clean("division, subnormal and overflowing quotients");
}

TEST(SoftFp64, DivisionSmallIntegersAndSpecials) {
  Tally t;
  for (int a = -256; a <= 256; ++a)
    for (int b = -256; b <= 256; ++b) t.div(a, b);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const double den = std::numeric_limits<double>::denorm_min(), tiny = std::numeric_limits<double>::min();
  const double big = std::numeric_limits<double>::max();
  const std::vector<double> specials = {0.0,
                                        -0.0,
                                        inf,
                                        -inf,
                                        nan,
                                        -nan,
                                        den,
                                        -den,
                                        tiny,
                                        -tiny,
                                        big,
                                        -big,
                                        1.0,
                                        -1.0,
                                        3.0,
                                        0.1,
                                        2 * den,
                                        tiny - den,
                                        from_bits(0x7ff0000000000001ull),
                                        0x1p-1022 * 1.5};
  for (double a : specials)
    for (double b : specials) t.div(a, b);
  t.expect_clean("division, small integers and specials");
}

TEST(SoftFp64, SqrtRandomBitPatternsAndEveryExponent) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> e(-1074, 1023);
  Tally t;
  for (int i = 0; i < 1'500'000; ++i) t.sqrt(from_bits(rng() >> 1));  // positive patterns
  for (int i = 0; i < 200'000; ++i) t.sqrt(from_bits(rng()));         // negatives too
  for (int i = 0; i < 800'000; ++i) t.sqrt(mantissa_times(rng, e(rng)));
  t.expect_clean("sqrt, random");
}

// x = fma(r, r, r ulp(r)): just below (r + ulp/2)^2, so sqrt(x) is next to the midpoint of r and
// its successor; and its neighbours.
TEST(SoftFp64, SqrtNearMidpoints) {
  std::mt19937_64 rng(6);
  std::uniform_int_distribution<int> e(-500, 500);
  Tally t;
  for (int i = 0; i < 800'000; ++i) {
    const double r = mantissa_times(rng, e(rng));
    const double ulp = std::nextafter(r, 2 * r) - r;
    const double x = std::fma(r, r, r * ulp);
    t.sqrt(x);
    t.sqrt(std::nextafter(x, 0.0));
    t.sqrt(std::nextafter(x, 2 * x));
  }
  for (std::uint64_t k = 1; k <= 200'000; ++k) {  // perfect squares and their neighbours
    const double x = static_cast<double>(k) * static_cast<double>(k);
    t.sqrt(x), t.sqrt(std::nextafter(x, 0.0)), t.sqrt(std::nextafter(x, 2 * x));
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (double x : {0.0, -0.0, inf, -inf, nan, -1.0, std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::min(), std::numeric_limits<double>::max(), 2.0, 4.0,
                   std::nextafter(4.0, 0.0), std::nextafter(1.0, 0.0), std::nextafter(1.0, 2.0)})
    t.sqrt(x);
  t.expect_clean("sqrt, near midpoints and specials");
}

}  // namespace
