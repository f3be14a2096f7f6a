// The fish-prey navigation kernel (4.8)-(4.24), (4.25)-(4.31), (5.1) on hand-built cases, and its
// independence of the cell-list layout.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "kernels/evasion.hpp"
#include "kernels/isa.hpp"
#include "kernels/navigation.hpp"
#include "kernels/neighbors.hpp"
#include "kernels/types.hpp"
#include "kernels_grid_support.hpp"
#include "sim/grid_buffers.hpp"

using namespace shoal;
using kernels::Mode;

namespace {

// A small fleet with every column the navigation kernel needs.
struct Fleet {
  std::size_t n, n_max = 6;
  std::vector<double> x, y, th, wfx, wfy, wpx, wpy, vpx, vpy, vgx, vgy, vx, vy, dx, dy, xd, yd, thd, vd, wd, ex, ey;
  std::vector<std::int32_t> nb;
  std::vector<std::uint8_t> count, mode, active;
  sim::GridBuffers buffers;
  kernels::GridView grid;
  explicit Fleet(std::size_t agents)
      : n(agents),
        x(n),
        y(n),
        th(n),
        wfx(n, 118),
        wfy(n, 118),
        wpx(n, 1e6),
        wpy(n, 1e6),
        vpx(n),
        vpy(n),
        vgx(n),
        vgy(n),
        vx(n),
        vy(n),
        dx(n),
        dy(n),
        xd(n),
        yd(n),
        thd(n),
        vd(n),
        wd(n),
        ex(n),
        ey(n),
        nb(n * 6, -1),
        count(n),
        mode(n, 0),
        active(n, 1),
        buffers(n) {}
  kernels::NavigationView view(double cell = 6.0, double range = 6.0) {
    grid = buffers.build(cell, x, y, active);
    kernels::neighbors({range, n_max}, grid, {nb, count, {}});
    return {x,    y,  th, wfx, wfy, wpx,  wpy, vpx, vpy, vgx, vgy, nb, count, n_max,
            grid, vx, vy, dx,  dy,  mode, xd,  yd,  thd, vd,  wd,  ex, ey};
  }
};

kernels::NavigationParams params(bool predator) {
  kernels::NavigationParams p;
  p.predator = predator;
  return p;
}

}  // namespace

TEST(Navigation, AreaIHeadsForTheFood) {
  Fleet f(1);
  kernels::navigation(params(false), f.view());
  // (4.24) with no neighbour: lambda alpha unit(w^f - x) + (1 - lambda) v^g, v^g = 0.
  const double u = 1.0 / std::sqrt(2.0);
  EXPECT_NEAR(f.vx[0], 0.5 * u, 1e-15);
  EXPECT_NEAR(f.vy[0], 0.5 * u, 1e-15);
  EXPECT_NEAR(f.vd[0], 0.5, 1e-15);
  EXPECT_NEAR(f.wd[0], (std::numbers::pi / 4) / 0.3, 1e-12);  // turn from theta_d = 0 to 45 deg in one step
  EXPECT_EQ(f.mode[0], 0);
}

TEST(Navigation, AreasIIAndIIIDependOnThePredatorsMotion) {
  Fleet f(1);
  f.wpx[0] = 18;  // predator 18 m away, between r_p and 2 r_p
  f.wpy[0] = 0;
  f.vgx[0] = 0.2;
  f.vpx[0] = -1;  // advancing on the agent: area II, v^a = 0 and I = 0, so v = v^g
  kernels::navigation(params(true), f.view());
  EXPECT_DOUBLE_EQ(f.vx[0], 0.2);
  EXPECT_DOUBLE_EQ(f.vy[0], 0.0);
  f.vpx[0] = 1;  // moving away: area III, v^a = -unit(v^p)
  f.vx[0] = f.vy[0] = 0;
  kernels::navigation(params(true), f.view());
  EXPECT_DOUBLE_EQ(f.vx[0], 0.5 * -1.0 + 0.5 * 0.2);
}

TEST(Navigation, AreaIVStartsAStraightEvasionLineAndLeavesItOutOfDanger) {
  Fleet f(1);
  f.x[0] = 3;
  f.y[0] = 4;
  f.th[0] = 0.3;
  f.wpx[0] = 0;
  f.wpy[0] = -5;  // 9.5 m away, inside r_p = 12
  f.vpx[0] = 0;
  f.vpy[0] = 1.5;  // heading +y; the agent is to its right
  kernels::NavigationParams p = params(true);
  p.side_from_truth = false;  // the side from the estimate (4.33)
  p.replan = false;           // the line held from entry
  p.exit_margin = 0.0;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kEvade));
  EXPECT_DOUBLE_EQ(f.xd[0], 3);
  EXPECT_DOUBLE_EQ(f.yd[0], 4);
  EXPECT_DOUBLE_EQ(f.ex[0], 3);
  EXPECT_NEAR(f.thd[0], 0.0, 1e-15);  // theta_p - theta_c = 90 - 90 deg: away to the right
  EXPECT_DOUBLE_EQ(f.vd[0], 1.0);
  EXPECT_DOUBLE_EQ(f.wd[0], 0.0);
  // Still in danger next step: the line is kept.
  f.xd[0] = 3.3;
  kernels::navigation(p, f.view());
  EXPECT_DOUBLE_EQ(f.xd[0], 3.3);
  // Out of danger: foraging again, the reference restarting at the pose.
  f.wpy[0] = -50;
  f.x[0] = 5;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kForage));
  EXPECT_DOUBLE_EQ(f.xd[0], 5);
  EXPECT_DOUBLE_EQ(f.yd[0], 4);
}

TEST(Navigation, PotentialFieldRepelsInsideRAndAttractsBeyond) {
  Fleet f(3);
  f.x = {0, 2, -5};
  f.y = {0, 0, 0};
  kernels::NavigationView v = f.view();
  double dx = 0, dy = 0;
  kernels::potential_field(v, 0, 4.0, dx, dy);
  // (4.19): mean of (1 - 4/2)(2, 0) and (1 - 4/5)(-5, 0) = ((-2) + (-1)) / 2.
  EXPECT_DOUBLE_EQ(dx, -1.5);
  EXPECT_DOUBLE_EQ(dy, 0.0);
}

TEST(Navigation, FrontEdgeReunitesWithTheNearestAgentAhead) {
  Fleet f(3);
  f.x = {0, 15, -3};
  f.y = {0, 0, 0};
  f.vx[0] = 1;  // moving along +x
  kernels::NavigationView v = f.view();
  double bx = 0, by = 0;
  kernels::reunion(v, 0, 1, 0, 24, 6, bx, by);
  EXPECT_DOUBLE_EQ(bx, 1.0);  // front edge: nearest ahead is agent 1; no one left or right
  EXPECT_DOUBLE_EQ(by, 0.0);
  kernels::reunion(v, 0, 1, 0, 10, 6, bx, by);  // agent 1 beyond the reunion range
  EXPECT_DOUBLE_EQ(bx, 0.0);
}

TEST(Navigation, ResultsDoNotDependOnTheCellListLayout) {
  // The same fleet with cells of 6, 2.5 and 17 m must give bitwise the same outputs: every query is
  // exact and ordered by (distance, id), not by memory layout.
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0, 120), a(-3, 3), s(-1, 1);
  std::vector<std::vector<double>> outs;
  for (double cell : {6.0, 2.5, 17.0}) {
    std::mt19937_64 r = rng;
    Fleet f(3000);
    for (std::size_t i = 0; i < f.n; ++i) {
      f.x[i] = u(r), f.y[i] = u(r), f.th[i] = a(r), f.vx[i] = s(r), f.vy[i] = s(r), f.vgx[i] = s(r);
      f.wpx[i] = 60 + s(r), f.wpy[i] = 60 + s(r), f.vpx[i] = s(r), f.vpy[i] = s(r);
      f.mode[i] = i % 7 == 0 ? 1 : 0;
    }
    kernels::navigation(params(true), f.view(cell));
    std::vector<double> o;
    for (auto* c : {&f.vx, &f.vy, &f.dx, &f.dy, &f.xd, &f.yd, &f.thd, &f.vd, &f.wd})
      o.insert(o.end(), c->begin(), c->end());
    for (std::uint8_t m : f.mode) o.push_back(m);
    outs.push_back(o);
  }
  EXPECT_EQ(outs[0], outs[1]);
  EXPECT_EQ(outs[0], outs[2]);
}

TEST(Navigation, ReunionAndPotentialFieldMatchBruteForceOnRandomFleets) {
  // Plain references: every other agent visited, no cell list.
  std::mt19937_64 rng(21);
  // Sparse enough (~1 agent within R, ~13 within 24 m) that most agents have edges and targets.
  std::uniform_real_distribution<double> u(0, 200), a(-3.14159, 3.14159);
  Fleet f(400);
  int with_reunion = 0;
  for (std::size_t i = 0; i < f.n; ++i) f.x[i] = u(rng), f.y[i] = u(rng);
  kernels::NavigationView v = f.view();
  for (std::size_t k = 0; k < f.n; ++k) {
    const double th = a(rng), fx = std::cos(th), fy = std::sin(th);
    // Sides of every agent within R, then the nearest per uncovered side within 24 m.
    bool covered[3] = {false, false, false};
    double best[3] = {1e300, 1e300, 1e300};
    std::int64_t id[3] = {-1, -1, -1};
    double bdx[3] = {0, 0, 0}, bdy[3] = {0, 0, 0};
    for (std::size_t l = 0; l < f.n; ++l) {
      if (l == k) continue;
      const double dx = f.x[l] - f.x[k], dy = f.y[l] - f.y[k], d2 = dx * dx + dy * dy;
      const double ahead = fx * dx + fy * dy, left = -fy * dx + fx * dy;
      const bool side[3] = {ahead > 0, left > 0, left < 0};
      if (d2 <= 36.0)
        for (int s = 0; s < 3; ++s) covered[s] = covered[s] || side[s];
      if (d2 <= 24.0 * 24.0)
        for (int s = 0; s < 3; ++s)
          if (side[s] && d2 < best[s]) best[s] = d2, id[s] = static_cast<std::int64_t>(l), bdx[s] = dx, bdy[s] = dy;
    }
    double rx = 0, ry = 0;
    int found = 0;
    for (int s = 0; s < 3; ++s) {
      if (covered[s] || id[s] < 0) continue;
      rx += bdx[s] / std::sqrt(best[s]);
      ry += bdy[s] / std::sqrt(best[s]);
      ++found;
    }
    if (found) rx /= found, ry /= found;
    double bx = 0, by = 0;
    kernels::reunion(v, k, fx, fy, 24.0, 6.0, bx, by);
    ASSERT_NEAR(bx, rx, 1e-12) << k;
    ASSERT_NEAR(by, ry, 1e-12) << k;
    with_reunion += found > 0;
    // (4.19) over the brute-force N_k: the n_max nearest within R by (d^2, id).
    std::vector<std::pair<double, std::size_t>> near;
    for (std::size_t l = 0; l < f.n; ++l) {
      const double dx = f.x[l] - f.x[k], dy = f.y[l] - f.y[k], d2 = dx * dx + dy * dy;
      if (l != k && d2 <= 36.0) near.push_back({d2, l});
    }
    std::sort(near.begin(), near.end());
    if (near.size() > 6) near.resize(6);
    double px = 0, py = 0;
    for (auto [d2, l] : near) {
      const double d = std::sqrt(d2);
      px += (1 - 4.0 / d) * (f.x[l] - f.x[k]);
      py += (1 - 4.0 / d) * (f.y[l] - f.y[k]);
    }
    if (!near.empty()) px /= static_cast<double>(near.size()), py /= static_cast<double>(near.size());
    double dx = 0, dy = 0;
    kernels::potential_field(v, k, 4.0, dx, dy);
    ASSERT_NEAR(dx, px, 1e-12) << k;
    ASSERT_NEAR(dy, py, 1e-12) << k;
  }
  EXPECT_GT(with_reunion, 200);
}

TEST(Navigation, EvasionHeadingIsReplannedFromTheReferencesPointOrFixedAtEntry) {
  // [choice] theta_d(t): re-planned every step while evading (default), or held from entry.
  for (const bool replan : {true, false}) {
    Fleet f(1);
    f.x[0] = 3;
    f.y[0] = 4;
    f.wpx[0] = 0;
    f.wpy[0] = -5;
    kernels::NavigationParams p = params(true);
    p.replan = replan;
    p.predator_theta = std::numbers::pi / 2;  // heading +y, the agent to its right: theta_d = 0
    kernels::navigation(p, f.view());
    ASSERT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kEvade));
    EXPECT_NEAR(f.thd[0], 0.0, 1e-15);
    // The predator turns to head +x (the agent now to its left): theta_d = 0 + 90 deg.
    f.xd[0] = 3.3;
    f.yd[0] = 4.1;
    p.predator_theta = 0.0;
    kernels::navigation(p, f.view());
    EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kEvade));
    EXPECT_DOUBLE_EQ(f.xd[0], 3.3);  // the reference carries on from its current point
    EXPECT_DOUBLE_EQ(f.yd[0], 4.1);
    EXPECT_NEAR(f.thd[0], replan ? std::numbers::pi / 2 : 0.0, 1e-15) << replan;
    EXPECT_NEAR(f.vx[0], std::cos(f.thd[0]), 1e-15);
  }
}

TEST(Navigation, SideRuleUsesThePredatorsOrientationOrTheEstimate) {
  // Predator at (0, -5), agent at (3, 4). The estimate (4.33) says it heads +y: the agent is to
  // its right, theta_d = 90 - 90 = 0. Its true orientation is +x: the agent is to its left,
  // theta_d = 0 + 90 deg (Assumption 4, the default).
  for (const bool truth : {true, false}) {
    Fleet f(1);
    f.x[0] = 3;
    f.y[0] = 4;
    f.wpx[0] = 0;
    f.wpy[0] = -5;
    f.vpx[0] = 0;
    f.vpy[0] = 1.5;
    kernels::NavigationParams p = params(true);
    p.side_from_truth = truth;
    p.predator_theta = 0.0;
    kernels::navigation(p, f.view());
    EXPECT_NEAR(f.thd[0], truth ? std::numbers::pi / 2 : 0.0, 1e-15) << truth;
  }
}

TEST(Navigation, LeavingEvasionHasAHysteresisBand) {
  // Enter at d_p < r_p = 12; with exit_margin = 6 the agent still evades at 15 m and leaves at 18 m.
  Fleet f(1);
  f.wpx[0] = 0;
  f.wpy[0] = -10;
  kernels::NavigationParams p = params(true);
  p.exit_margin = 6.0;
  kernels::navigation(p, f.view());
  ASSERT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kEvade));
  f.wpy[0] = -15;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kEvade));
  f.wpy[0] = -18;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kForage));
  // At 15 m, not evading, it does not enter; without a margin an evading agent leaves at 15 m.
  f.wpy[0] = -15;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kForage));
  f.mode[0] = static_cast<std::uint8_t>(Mode::kEvade);
  p.exit_margin = 0.0;
  kernels::navigation(p, f.view());
  EXPECT_EQ(f.mode[0], static_cast<std::uint8_t>(Mode::kForage));
}

// The AVX-512 copy of the kernel against the plain one, bitwise, on fleets that reach every
// branch: clusters with coincident agents (pairs with no direction), cell-border points and strays,
// a predator estimated among some agents (evasion, areas II and III), evading and captured agents,
// short and full rows, and a NaN. With the reunion beyond R the copy runs one agent at a time (the
// potential field and the reunion's row in lanes); at R, eight foraging agents at a time
// (forage_lanes), and the fleet also holds the arguments its lanes hand back to the scalar code:
// velocities along an axis (atan2 of y = 0 or x = 0), x exactly 1, a turn beyond 9 rad (wrap_angle's
// remainder), agents with no neighbour and no pull, and a NaN heading.
TEST(NavigationLanes, TheAvx512CopyIsBitwiseThePlainKernel) {
  if (!kernels::simd_isa_supported(kernels::SimdIsa::kAvx512)) GTEST_SKIP() << "this CPU has no AVX-512";
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (std::size_t n_max : {1u, 6u, 8u}) {
      for (const double reunion : {24.0, 6.0}) {
        const std::size_t n = 3000;
        Fleet f(n);
        f.n_max = n_max;
        f.nb.assign(n * n_max, -1);
        shoal::test::mixed_points(seed, n, f.x, f.y);
        std::mt19937_64 rng(seed * 7 + n_max);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        std::uniform_int_distribution<int> kind(0, 9);
        for (std::size_t k = 0; k < n; ++k) {
          f.th[k] = 3.0 * u(rng);
          f.thd[k] = 3.0 * u(rng);
          f.vx[k] = kind(rng) == 0 ? 0.0 : u(rng);  // some with no velocity: the heading frames the edges
          f.vy[k] = kind(rng) == 0 ? 0.0 : u(rng);
          f.vgx[k] = u(rng), f.vgy[k] = u(rng);
          f.wfx[k] = 500.0 * u(rng), f.wfy[k] = 500.0 * u(rng);
          // The predator estimated within 2 r_p of a third of the agents, far for the rest.
          const bool near = kind(rng) < 3;
          f.wpx[k] = f.x[k] + (near ? 20.0 * u(rng) : 1e6);
          f.wpy[k] = f.y[k] + (near ? 20.0 * u(rng) : 1e6);
          f.vpx[k] = u(rng), f.vpy[k] = u(rng);
          const int m = kind(rng);
          f.mode[k] = static_cast<std::uint8_t>(m == 0 ? Mode::kEvade : m == 1 ? Mode::kCaptured : Mode::kForage);
        }
        f.x[17] = std::nan("");  // a NaN neighbour poisons its rows' pulls alike in both copies
        kernels::NavigationParams p = params(true);
        p.predator_theta = 0.7;
        p.reunion_range = reunion;  // beyond R, edges find agents to reunite with (at R they cannot)
        p.v_max = 2.0;              // so that a velocity (1, 0.5) is not clipped
        // Strays far apart (no neighbour, so no potential field) on the food (no pull), foraging
        // far from the predator: v_k is (1 - lambda) v^g, here exactly the group velocity.
        const double axis[][2] = {{1.0, 0.5},  {0.7, 0.0}, {-0.7, 0.0}, {0.0, 0.7},
                                  {0.0, -0.7}, {1.0, 0.0}, {0.3, -0.4}, {-0.6, 0.2}};
        const double heading[] = {0.25, 20.0, -20.0, 6.5, -6.5};  // turns beyond 9 rad, and up to it
        for (std::size_t i = 0; i < 40; ++i) {
          const std::size_t k = 100 + i;
          f.x[k] = 1e5 + 1e3 * static_cast<double>(i), f.y[k] = -1e5;
          f.wfx[k] = f.x[k], f.wfy[k] = f.y[k];
          f.wpx[k] = f.wpy[k] = 1e9;
          f.mode[k] = static_cast<std::uint8_t>(Mode::kForage);
          f.vgx[k] = axis[i % 8][0], f.vgy[k] = axis[i % 8][1];
          f.thd[k] = heading[i / 8];
        }
        f.thd[99] = std::nan("");
        Fleet g = f;
        const kernels::NavigationView vf = f.view();
        const kernels::NavigationView vg = g.view();
        ASSERT_EQ(f.nb, g.nb);
        for (std::size_t k = 0; k < n; ++k) {
          double dx = 0, dy = 0, lx = 0, ly = 0;
          kernels::potential_field(vf, k, p.spacing, dx, dy);
          ASSERT_TRUE(kernels::potential_field_lanes(vf, k, p.spacing, lx, ly) == (n_max <= 8));
          ASSERT_EQ(std::bit_cast<std::uint64_t>(dx), std::bit_cast<std::uint64_t>(lx)) << k;
          ASSERT_EQ(std::bit_cast<std::uint64_t>(dy), std::bit_cast<std::uint64_t>(ly)) << k;
        }
        kernels::navigation_range(p, vf, 0, n);
        kernels::navigation_range_isa(kernels::SimdIsa::kAvx512, p, vg, 0, n);
        auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
          return std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
        };
        EXPECT_TRUE(same(f.vx, g.vx) && same(f.vy, g.vy)) << "seed " << seed << " n_max " << n_max;
        EXPECT_TRUE(same(f.dx, g.dx) && same(f.dy, g.dy)) << "seed " << seed << " n_max " << n_max;
        EXPECT_TRUE(same(f.xd, g.xd) && same(f.yd, g.yd) && same(f.thd, g.thd)) << seed;
        EXPECT_TRUE(same(f.vd, g.vd) && same(f.wd, g.wd) && same(f.ex, g.ex) && same(f.ey, g.ey)) << seed;
        EXPECT_EQ(f.mode, g.mode);
      }
    }
  }
}
