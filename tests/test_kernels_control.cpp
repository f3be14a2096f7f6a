// The control and integration kernels: copies agree bitwise, thread count changes nothing.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <random>
#include <vector>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/types.hpp"

using namespace shoal::kernels;

namespace {

// Columns for n agents; random() fills them from a seed, copy_of(k) repeats agent k's values.
struct Columns {
  std::vector<double> x, y, th, xd, yd, thd, vd, wd, dx, dy, u1, u2, x3;
  std::vector<std::uint8_t> mode, flags;
  explicit Columns(std::size_t n)
      : x(n), y(n), th(n), xd(n), yd(n), thd(n), vd(n), wd(n), dx(n), dy(n), u1(n), u2(n), x3(n), mode(n), flags(n) {}
  void random(std::uint64_t seed) {
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> u(-5, 5), a(-3.1, 3.1), s(0.2, 1.5);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = u(r), y[i] = u(r), th[i] = a(r), xd[i] = u(r), yd[i] = u(r), thd[i] = a(r), vd[i] = s(r);
      wd[i] = 0.1 * u(r), dx[i] = 0.1 * u(r), dy[i] = 0.1 * u(r), u1[i] = s(r), u2[i] = 0.1 * u(r), x3[i] = s(r);
      mode[i] = static_cast<std::uint8_t>(i % 3 == 0 ? Mode::kEvade : Mode::kForage);
      flags[i] = 0;
    }
  }
  ControlView view() { return {x, y, th, xd, yd, thd, vd, wd, mode, dx, dy, u1, u2, x3, flags}; }
  // Every column of agent i, as raw bytes.
  std::vector<unsigned char> bytes(std::size_t i) const {
    std::vector<unsigned char> b;
    for (const auto* c : {&x, &y, &th, &xd, &yd, &thd, &u1, &u2, &x3}) {
      const auto* p = reinterpret_cast<const unsigned char*>(&(*c)[i]);
      b.insert(b.end(), p, p + sizeof(double));
    }
    b.push_back(flags[i]);
    return b;
  }
};

// 30 substeps of the loop the simulation runs: control, plant arc, reference arc (or RK4).
void run_substeps(Columns& c, const ControlParams& p, bool rk4) {
  for (int k = 0; k < 30; ++k) {
    if (rk4) {
      closed_loop_rk4(p, c.view(), {c.x, c.y, c.th});
    } else {
      control(p, c.view());
      arc({c.x, c.y, c.th, c.u1, c.u2}, p.h);
    }
    arc({c.xd, c.yd, c.thd, c.vd, c.wd}, p.h);
  }
}

std::vector<ControlParams> all_laws() {
  std::vector<ControlParams> v(3);
  v[1].law = ControlLaw::kFeedbackLinearization;
  v[2].limits = {true, 1.0, 2.0, 3.0, 40.0};
  return v;
}

}  // namespace

TEST(ControlKernel, OneAgentAndTenThousandCopiesAgreeBitwise) {
  for (const ControlParams& p : all_laws()) {
    for (bool rk4 : {false, true}) {
      if (rk4 && p.limits.enabled) continue;
      Columns one(1);
      one.random(11);
      Columns many(10000);
      for (std::size_t i = 0; i < 10000; ++i) {
        for (auto [dst, src] : {std::pair{&many.x, &one.x},
                                {&many.y, &one.y},
                                {&many.th, &one.th},
                                {&many.xd, &one.xd},
                                {&many.yd, &one.yd},
                                {&many.thd, &one.thd},
                                {&many.vd, &one.vd},
                                {&many.wd, &one.wd},
                                {&many.dx, &one.dx},
                                {&many.dy, &one.dy},
                                {&many.u1, &one.u1},
                                {&many.u2, &one.u2},
                                {&many.x3, &one.x3}})
          (*dst)[i] = (*src)[0];
        many.mode[i] = one.mode[0];
      }
      run_substeps(one, p, rk4);
      run_substeps(many, p, rk4);
      const auto ref = one.bytes(0);
      for (std::size_t i = 0; i < 10000; ++i) ASSERT_EQ(many.bytes(i), ref) << "agent " << i << " rk4=" << rk4;
    }
  }
}

TEST(ControlKernel, OneTwoAndSevenThreadsAgreeBitwise) {
  const int saved = omp_get_max_threads();
  for (const ControlParams& p : all_laws()) {
    std::vector<std::vector<unsigned char>> results;
    for (int threads : {1, 2, 7}) {
      omp_set_num_threads(threads);
      Columns c(20000);
      c.random(5);
      run_substeps(c, p, false);
      std::vector<unsigned char> all;
      for (std::size_t i = 0; i < 20000; ++i) {
        const auto b = c.bytes(i);
        all.insert(all.end(), b.begin(), b.end());
      }
      results.push_back(std::move(all));
    }
    EXPECT_EQ(results[0], results[1]);
    EXPECT_EQ(results[0], results[2]);
  }
  omp_set_num_threads(saved);
}

TEST(ControlKernel, FlagsTheFlSingularityAndStaysFinite) {
  Columns c(4);
  c.random(2);
  c.x3[2] = 0.0;
  ControlParams p;
  p.law = ControlLaw::kFeedbackLinearization;
  control(p, c.view());
  EXPECT_EQ(c.flags[0] | c.flags[1] | c.flags[3], 0);
  EXPECT_EQ(c.flags[2], kFlagFlSingular);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(std::isfinite(c.u1[i]) && std::isfinite(c.u2[i]));
}

TEST(ControlKernel, BacksteppingMatchesTheThesisFormula) {
  // (5.12) written out with the world-frame errors, against the kernel.
  Columns c(200);
  c.random(9);
  std::fill(c.mode.begin(), c.mode.end(), static_cast<std::uint8_t>(Mode::kEvade));
  Columns d = c;
  ControlParams p;
  control(p, c.view());
  for (std::size_t i = 0; i < 200; ++i) {
    const double ex = d.xd[i] - d.x[i], ey = d.yd[i] - d.y[i], s = std::sin(d.th[i]), co = std::cos(d.th[i]);
    const double u1 = d.vd[i] * std::cos(d.thd[i] - d.th[i]) + 1.0 * (ex * co + ey * s) +
                      0.8 * (d.dx[i] * co + d.dy[i] * s);  // (5.30) along the heading
    const double u2 = 20.0 * d.vd[i] * (-ex * s + ey * co) + d.wd[i] + 90.0 * d.vd[i] * std::sin(d.thd[i] - d.th[i]);
    EXPECT_NEAR(c.u1[i], u1, 1e-12);
    EXPECT_NEAR(c.u2[i], u2, 1e-10);
  }
}
