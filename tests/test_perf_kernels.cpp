// The fast kernels against their plain references on random inputs: sincos_poly against libm,
// the fused trig-free substep kernel (kernels::zoh_substeps) against control_range + arc_range
// + arc_range (the reference path), all substeps at once against one at a time (bitwise), and
// 1, 2 and 7 threads (bitwise); the vectorised substep kernel against its scalar reference loop
// and every instruction-set copy against the others (bitwise), and the fast normal deviates.
// Also the columns' allocator: large columns on distinct lines of a page.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/random.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"
#include "sim/column.hpp"

using namespace shoal::kernels;

namespace {

struct Columns {
  std::vector<double> x, y, th, ct, st, xd, yd, thd, cd, sd, vd, wd, dx, dy, u1, u2, x3;
  std::vector<std::uint8_t> mode, flags;
  explicit Columns(std::size_t n)
      : x(n),
        y(n),
        th(n),
        ct(n),
        st(n),
        xd(n),
        yd(n),
        thd(n),
        cd(n),
        sd(n),
        vd(n),
        wd(n),
        dx(n),
        dy(n),
        u1(n),
        u2(n),
        x3(n),
        mode(n),
        flags(n) {}
  void random(std::uint64_t seed) {
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> u(-5, 5), a(-3.1, 3.1), s(0.2, 1.5);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = u(r), y[i] = u(r), th[i] = a(r), xd[i] = x[i] + 0.2 * u(r), yd[i] = y[i] + 0.2 * u(r);
      thd[i] = th[i] + 0.1 * u(r), vd[i] = s(r);
      wd[i] = 0.3 * u(r), dx[i] = 0.1 * u(r), dy[i] = 0.1 * u(r), u1[i] = s(r), u2[i] = 0.1 * u(r), x3[i] = s(r);
      mode[i] = static_cast<std::uint8_t>(i % 3 == 0 ? Mode::kEvade : (i % 17 == 0 ? Mode::kCaptured : Mode::kForage));
      flags[i] = 0;
    }
  }
  ControlView control_view() { return {x, y, th, xd, yd, thd, vd, wd, mode, dx, dy, u1, u2, x3, flags}; }
  ZohView zoh_view() { return {x, y, th, ct, st, xd, yd, thd, cd, sd, vd, wd, mode, dx, dy, u1, u2, x3, flags}; }
  bool same_bits(const Columns& o) const {
    for (const auto* c : {&x, &y, &th, &ct, &st, &xd, &yd, &thd, &cd, &sd, &u1, &u2, &x3}) {
      const auto* d = &o.x + (c - &x);
      if (std::memcmp(c->data(), d->data(), c->size() * sizeof(double)) != 0) return false;
    }
    return flags == o.flags;
  }
};

ControlParams params(bool limits) {
  ControlParams p;
  p.h = 0.01;
  p.limits.enabled = limits;
  p.limits.u1_max = 2.0;
  p.limits.u2_max = 10.0;
  p.limits.du1_max = 5.0;
  p.limits.du2_max = 100.0;
  return p;
}

}  // namespace

TEST(SincosPoly, AgreesWithLibmWithinTwoUlp) {
  std::mt19937_64 r(7);
  for (double scale : {1e-6, 1e-2, 0.5, 3.2, 40.0, 5e4}) {
    std::uniform_real_distribution<double> u(-scale, scale);
    for (int k = 0; k < 20000; ++k) {
      const double x = u(r);
      double s, c;
      sincos_poly(x, s, c);
      const double es = std::sin(x), ec = std::cos(x);
      const auto ulp = [](double v) {
        v = std::fabs(v);
        return std::nextafter(v, 2.0 * v + 1.0) - v;
      };
      EXPECT_LE(std::fabs(s - es), 2.0 * ulp(es)) << x;
      EXPECT_LE(std::fabs(c - ec), 2.0 * ulp(ec)) << x;
    }
  }
  double s, c;
  sincos_poly(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  sincos_poly(1e7, s, c);  // libm fallback
  EXPECT_EQ(s, std::sin(1e7));
}

TEST(ZohSubsteps, MatchesTheReferenceKernelsOnRandomInputs) {
  for (const auto& [limits, substeps, tol] :
       {std::tuple{false, 1, 1e-13}, {true, 1, 1e-13}, {false, 30, 1e-11}, {true, 30, 1e-8}}) {
    const ControlParams p = params(limits);
    Columns fast(3000), ref(3000);
    fast.random(11);
    ref.random(11);
    ASSERT_EQ(zoh_substeps(p, fast.zoh_view(), substeps, true), -1);
    for (int k = 0; k < substeps; ++k) {
      control(p, ref.control_view());
      arc({ref.x, ref.y, ref.th, ref.u1, ref.u2}, p.h);
      arc({ref.xd, ref.yd, ref.thd, ref.vd, ref.wd}, p.h);
    }
    double worst = 0;
    for (std::size_t i = 0; i < fast.x.size(); ++i) {
      for (const auto& [a, b] : {std::pair{fast.x[i], ref.x[i]},
                                 {fast.y[i], ref.y[i]},
                                 {fast.xd[i], ref.xd[i]},
                                 {fast.yd[i], ref.yd[i]},
                                 {fast.u1[i], ref.u1[i]},
                                 {fast.u2[i], ref.u2[i]}})
        worst = std::max(worst, std::fabs(a - b) / std::max(1.0, std::fabs(b)));
      worst = std::max(worst, std::fabs(wrap_angle(fast.th[i] - ref.th[i])));
      worst = std::max(worst, std::fabs(wrap_angle(fast.thd[i] - ref.thd[i])));
      // The carried unit heading stays the heading.
      EXPECT_NEAR(fast.ct[i], std::cos(fast.th[i]), 1e-13);
      EXPECT_NEAR(fast.st[i], std::sin(fast.th[i]), 1e-13);
      EXPECT_EQ(fast.x3[i], ref.x3[i]);
      EXPECT_EQ(fast.flags[i], ref.flags[i]);
    }
    // Only the last digits may differ (trig source and the carried unit vectors); over 30
    // substeps the stiff loop (k3 v h = 0.9 per substep) amplifies them, most with saturation.
    EXPECT_LT(worst, tol) << "limits " << limits << ", substeps " << substeps;
  }
}

TEST(ZohSubsteps, AllAtOnceIsBitwiseOneAtATime) {
  const ControlParams p = params(false);
  Columns a(5000), b(5000);
  a.random(3);
  b.random(3);
  zoh_substeps(p, a.zoh_view(), 30, true);
  for (int k = 0; k < 30; ++k) zoh_substeps(p, b.zoh_view(), 1, k == 0);
  EXPECT_TRUE(a.same_bits(b));
}

TEST(ZohSubsteps, BitwiseIdenticalAcrossThreadCounts) {
  const ControlParams p = params(true);
  Columns one(9000);
  one.random(5);
  omp_set_num_threads(1);
  zoh_substeps(p, one.zoh_view(), 30, true);
  for (int t : {2, 7}) {
    Columns c(9000);
    c.random(5);
    omp_set_num_threads(t);
    zoh_substeps(p, c.zoh_view(), 30, true);
    EXPECT_TRUE(c.same_bits(one)) << t << " threads";
  }
  omp_set_num_threads(1);
}

TEST(ZohSubsteps, ReportsTheFirstFlaggedSubstep) {
  const ControlParams p = params(false);
  Columns c(100);
  c.random(9);
  c.mode[40] = static_cast<std::uint8_t>(Mode::kForage);
  c.vd[40] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(zoh_substeps(p, c.zoh_view(), 30, true), 0);
  EXPECT_NE(c.flags[40] & kFlagNonFinite, 0);
  EXPECT_EQ(c.flags[41], 0);
}

namespace {

// Inputs that reach every path of the vectorised kernel: large turn rates (|phi| > 0.78, the
// scalar fix-up), unwrapped headings (some beyond the polynomial sin/cos), non-finite inputs at a
// few agents, odd lengths (a partial last block of lanes).
void stress(Columns& c, std::uint64_t seed) {
  c.random(seed);
  std::mt19937_64 r(seed ^ 0x5eed);
  std::uniform_real_distribution<double> u(0, 1);
  for (std::size_t i = 0; i < c.x.size(); ++i) {
    if (u(r) < 0.05) c.wd[i] = 200.0 * (u(r) - 0.5);  // reference phi up to 1 rad
    if (u(r) < 0.05) c.th[i] = 40.0 * (u(r) - 0.5);   // unwrapped plant heading
    if (u(r) < 0.05) c.thd[i] = 40.0 * (u(r) - 0.5);
    if (u(r) < 0.05) c.u2[i] = 300.0 * (u(r) - 0.5);
    if (u(r) < 0.002) c.vd[i] = std::numeric_limits<double>::quiet_NaN();
    if (u(r) < 0.002) c.xd[i] = std::numeric_limits<double>::infinity();
    // Headings beyond sincos_poly's polynomial range or not finite, and a NaN turn rate: the lane
    // set-up's scalar paths.
    if (u(r) < 0.004) c.th[i] = 4e5 * (u(r) - 0.5) + (u(r) < 0.5 ? 3e5 : -3e5);
    if (u(r) < 0.004) c.thd[i] = 4e5 * (u(r) - 0.5) + (u(r) < 0.5 ? 3e5 : -3e5);
    if (u(r) < 0.002) c.th[i] = std::numeric_limits<double>::quiet_NaN();
    if (u(r) < 0.002) c.wd[i] = std::numeric_limits<double>::quiet_NaN();
  }
  for (std::size_t i = 0; i < c.x.size(); ++i) {
    double sn, cs;
    sincos_poly(c.th[i], sn, cs);
    c.ct[i] = cs, c.st[i] = sn;
    sincos_poly(c.thd[i], sn, cs);
    c.cd[i] = cs, c.sd[i] = sn;
  }
}

ControlParams stiff_params(bool limits) {
  ControlParams p = params(limits);
  p.forage.k3 = 60.0;  // large turn rates: phi beyond the polynomial-only range
  p.evade.k1 = 9.0;
  p.gamma2 = 3.0;
  return p;
}

}  // namespace

TEST(ZohSubstepsSimd, BitwiseTheScalarReferenceForEveryIsa) {
  for (const bool limits : {false, true})
    for (const bool resync : {true, false})
      for (const int substeps : {1, 7, 30})
        for (const std::size_t n :
             {std::size_t{1}, std::size_t{5}, std::size_t{8}, std::size_t{13}, std::size_t{4099}}) {
          const ControlParams p = stiff_params(limits);
          Columns ref(n);
          stress(ref, 100 + n);
          const int want = zoh_substeps_reference_range(p, ref.zoh_view(), substeps, resync, 0, n);
          for (const SimdIsa isa : {SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512, SimdIsa::kAuto}) {
            if (!simd_isa_supported(isa)) continue;
            Columns c(n);
            stress(c, 100 + n);
            EXPECT_EQ(zoh_substeps_range_isa(isa, p, c.zoh_view(), substeps, resync, 0, n), want);
            EXPECT_TRUE(c.same_bits(ref)) << "isa " << static_cast<int>(isa) << " n " << n << " substeps " << substeps
                                          << " limits " << limits << " resync " << resync;
          }
        }
}

TEST(ZohSubstepsSimd, EveryBlockWidthBitwiseTheScalarReference) {
  // Widths 8, 16 and the default 32: blocks never mix lanes, so each width gives the reference's
  // bits, on sizes around every block boundary. forage_runs: all agents forage except every other
  // run of 32 (blocks with no pushed or captured lane take the plain loop, the others the general
  // one; stress's NaN, unwrapped and stiff agents in both).
  for (const bool forage_runs : {false, true})
    for (const bool limits : {false, true})
      for (const bool resync : {true, false})
        for (const std::size_t n :
             {std::size_t{1}, std::size_t{9}, std::size_t{31}, std::size_t{33}, std::size_t{70}, std::size_t{2053}}) {
          const ControlParams p = stiff_params(limits);
          auto setup = [&](Columns& c) {
            stress(c, 300 + n);
            if (forage_runs)
              for (std::size_t i = 0; i < n; ++i)
                if ((i / 32) % 2 == 0) c.mode[i] = static_cast<std::uint8_t>(Mode::kForage);
          };
          Columns ref(n);
          setup(ref);
          const int want = zoh_substeps_reference_range(p, ref.zoh_view(), 30, resync, 0, n);
          for (const int lanes : {8, 16, 32})
            for (const SimdIsa isa : {SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512}) {
              if (!simd_isa_supported(isa)) continue;
              Columns c(n);
              setup(c);
              EXPECT_EQ(zoh_substeps_range_lanes_isa(isa, lanes, p, c.zoh_view(), 30, resync, 0, n), want);
              EXPECT_TRUE(c.same_bits(ref))
                  << "lanes " << lanes << " isa " << static_cast<int>(isa) << " n " << n << " limits " << limits
                  << " resync " << resync << " forage_runs " << forage_runs;
            }
        }
}

TEST(ZohSubstepsSimd, HeadingsOfExactlyMinusTwoPiWrapAsTheReference) {
  // wrap_angle(-2 pi) is -0 (remainder keeps the sign); a turn of exactly zero (captured agents,
  // a straight reference) must give the same signed zero in every copy. One substep: a second
  // one adds +0 to the -0 and gives +0 in both.
  const ControlParams p = stiff_params(true);
  constexpr double kMinusTwoPi = -6.283185307179586;
  for (const bool resync : {true, false}) {
    auto setup = [&](Columns& c) {
      c.random(5);
      for (std::size_t i = 0; i < c.x.size(); ++i) {
        c.th[i] = c.thd[i] = kMinusTwoPi;
        c.wd[i] = 0.0;
        if (i % 2 == 0) c.mode[i] = static_cast<std::uint8_t>(Mode::kCaptured);
        double sn, cs;
        sincos_poly(c.th[i], sn, cs);
        c.ct[i] = c.cd[i] = cs, c.st[i] = c.sd[i] = sn;
      }
    };
    Columns ref(11);
    setup(ref);
    zoh_substeps_reference_range(p, ref.zoh_view(), 1, resync, 0, 11);
    for (const SimdIsa isa : {SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512}) {
      if (!simd_isa_supported(isa)) continue;
      Columns c(11);
      setup(c);
      zoh_substeps_range_isa(isa, p, c.zoh_view(), 1, resync, 0, 11);
      EXPECT_TRUE(c.same_bits(ref)) << "isa " << static_cast<int>(isa) << " resync " << resync;
    }
  }
}

TEST(ZohSubstepsSimd, BlockBoundariesDoNotMatter) {
  // A range starting mid-block of lanes gives the same bits as the whole range.
  const ControlParams p = stiff_params(true);
  Columns whole(1000), parts(1000);
  stress(whole, 77);
  stress(parts, 77);
  zoh_substeps_range(p, whole.zoh_view(), 30, true, 0, 1000);
  for (const auto& [b, e] : {std::pair<std::size_t, std::size_t>{0, 3}, {3, 400}, {400, 401}, {401, 1000}})
    zoh_substeps_range(p, parts.zoh_view(), 30, true, b, e);
  EXPECT_TRUE(whole.same_bits(parts));
}

TEST(LogPoly, AgreesWithLibmWithinOneUlpOnTheUniforms) {
  std::mt19937_64 r(13);
  const auto ulp = [](double v) {
    v = std::fabs(v);
    return std::nextafter(v, 2.0 * v + 1.0) - v;
  };
  for (int k = 0; k < 200000; ++k) {
    const double x = uniform01(r());
    EXPECT_LE(std::fabs(log_poly(x) - std::log(x)), ulp(std::log(x))) << x;
  }
  for (const double x : {uniform01(0), uniform01(~0ull), 0.5, 0.70710678118654757, 1.0, 1e-300})
    EXPECT_LE(std::fabs(log_poly(x) - std::log(x)), ulp(std::log(x))) << x;
  EXPECT_EQ(log_poly(1.0), 0.0);
}

TEST(NormalPair, IsBoxMullerToWithinUlpsAndStandardNormal) {
  // Against the libm Box-Muller it replaces (the reference), and moments of the deviates.
  double sum = 0, sum2 = 0, sum4 = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    double a, b;
    normal_pair(42, static_cast<std::uint64_t>(k), 7, Stream::kFoodDirection, a, b);
    const double u = uniform01(random_bits(42, static_cast<std::uint64_t>(k), 7, Stream::kFoodDirection, 0));
    const double v = uniform01(random_bits(42, static_cast<std::uint64_t>(k), 7, Stream::kFoodDirection, 1));
    const double rr = std::sqrt(-2.0 * std::log(u)), phi = 2.0 * std::numbers::pi * v;
    EXPECT_NEAR(a, rr * std::cos(phi), 1e-14 * (1.0 + rr));
    EXPECT_NEAR(b, rr * std::sin(phi), 1e-14 * (1.0 + rr));
    for (const double z : {a, b}) sum += z, sum2 += z * z, sum4 += z * z * z * z;
  }
  const double m = 2.0 * n;
  EXPECT_NEAR(sum / m, 0.0, 0.01);
  EXPECT_NEAR(sum2 / m, 1.0, 0.01);
  EXPECT_NEAR(sum4 / m, 3.0, 0.05);
  // The prefix split is the same chain.
  EXPECT_EQ(random_bits_from(random_prefix(1, 2, 3), Stream::kFoodDistance, 1),
            random_bits(1, 2, 3, Stream::kFoodDistance, 1));
}

// The state's large columns start on distinct lines of a page (sim::AlignedAllocator), so a loop
// over many columns does not map them all to one L1 set; small ones are plain 64-byte aligned, and
// every column keeps its values through a copy and a reallocation.
TEST(Columns, LargeColumnsStartOnDistinctLinesOfAPage) {
  std::vector<shoal::sim::Column<double>> columns;
  std::set<std::uintptr_t> offsets;
  for (int c = 0; c < 40; ++c) {
    columns.emplace_back(100000, static_cast<double>(c));
    const auto a = reinterpret_cast<std::uintptr_t>(columns.back().data());
    EXPECT_EQ(a % 64, 0u);
    offsets.insert(a % 4096);
  }
  EXPECT_EQ(offsets.size(), 40u);
  const shoal::sim::Column<std::uint8_t> small(100, 7);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(small.data()) % 64, 0u);
  shoal::sim::Column<double> copy = columns[3];
  copy.resize(300000, -1.0);
  EXPECT_EQ(copy[99999], 3.0);
  EXPECT_EQ(copy[299999], -1.0);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(copy.data()) % 64, 0u);
}
