// ATC diffusion (4.4)-(4.7) and (4.23): against a plain reference, and its convergence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include "kernels/diffusion.hpp"
#include "kernels/neighbors_reference.hpp"

using namespace shoal::kernels;

namespace {

struct Net {
  std::size_t n, n_max = 6;
  std::vector<double> x, y, wx, wy, psi;  // psi: (x, y) pairs
  std::vector<std::int32_t> nb;
  std::vector<std::uint8_t> count, active;
  Net(std::size_t side, double spacing, double radius) : n(side * side) {
    for (std::size_t i = 0; i < n; ++i) {
      x.push_back(static_cast<double>(i % side) * spacing);
      y.push_back(static_cast<double>(i / side) * spacing);
    }
    wx.assign(n, 0);
    wy.assign(n, 0);
    psi.assign(2 * n, 0);
    nb.assign(n * n_max, -1);
    count.assign(n, 0);
    active.assign(n, 1);
    neighbors_reference({x, y, {}}, radius, n_max, nb, count);
  }
  void iterate(const SensingParams& p, Weights w) {
    adapt(p, {x, y, wx, wy, active, psi});
    combine(w, {nb, count, n_max, active, psi, wx, wy});
  }
  double rms_error(double tx, double ty) const {
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += (wx[i] - tx) * (wx[i] - tx) + (wy[i] - ty) * (wy[i] - ty);
    return std::sqrt(s / static_cast<double>(n));
  }
};

}  // namespace

TEST(Diffusion, MatchesAPlainReferenceOnRandomInputs) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-30, 30);
  for (Weights w : {Weights::kUniform, Weights::kMetropolis}) {
    Net net(40, 3.0, 6.0);
    for (std::size_t i = 0; i < net.n; ++i) {
      net.x[i] += 0.5 * u(rng) / 30.0;
      net.wx[i] = u(rng);
      net.wy[i] = u(rng);
    }
    neighbors_reference({net.x, net.y, {}}, 6.0, net.n_max, net.nb, net.count);
    const SensingParams p{7, 3, Stream::kFoodDirection, Stream::kFoodDistance, 0.05, 0.2, 0.8, 12.0, -4.0};
    const std::vector<double> wx0 = net.wx, wy0 = net.wy;
    net.iterate(p, w);
    // Plain (4.5)-(4.7), (4.4) written out per agent.
    std::vector<double> psx(net.n), psy(net.n);
    for (std::size_t k = 0; k < net.n; ++k) {
      const double ex = p.target_x - net.x[k], ey = p.target_y - net.y[k], r = std::hypot(ex, ey);
      double n0, n1, nd, unused;
      normal_pair(p.seed, k, p.step, p.direction_stream, n0, n1);
      normal_pair(p.seed, k, p.step, p.distance_stream, nd, unused);
      const double ux = ex / r + p.noise_u * n0, uy = ey / r + p.noise_u * n1;
      const double dhat = r + p.noise_d * nd + ux * net.x[k] + uy * net.y[k];
      const double e = dhat - (ux * wx0[k] + uy * wy0[k]);
      psx[k] = wx0[k] + p.mu * ux * e;
      psy[k] = wy0[k] + p.mu * uy * e;
    }
    for (std::size_t k = 0; k < net.n; ++k) {
      const std::size_t ck = net.count[k];
      double sx = 0, sy = 0, wsum = 0;
      for (std::size_t j = 0; j < ck; ++j) {
        const auto l = static_cast<std::size_t>(net.nb[k * 6 + j]);
        const double a = w == Weights::kUniform
                             ? 1.0 / static_cast<double>(ck + 1)
                             : 1.0 / static_cast<double>(std::max(ck, std::size_t{net.count[l]}) + 1);
        sx += a * psx[l];
        sy += a * psy[l];
        wsum += a;
      }
      const double akk = w == Weights::kUniform ? 1.0 / static_cast<double>(ck + 1) : 1.0 - wsum;
      EXPECT_NEAR(net.wx[k], sx + akk * psx[k], 1e-12);
      EXPECT_NEAR(net.wy[k], sy + akk * psy[k], 1e-12);
      EXPECT_GE(akk, 0.0);
    }
  }
}

TEST(Diffusion, ConvergesToTheTrueTargetWithoutNoise) {
  for (Weights w : {Weights::kUniform, Weights::kMetropolis}) {
    Net net(7, 4.0, 6.0);  // the thesis's 7 x 7 lattice, connected at R = 6
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> off(-10, 10);
    for (std::size_t i = 0; i < net.n; ++i) {
      net.wx[i] = 20 + off(rng);
      net.wy[i] = 30 + off(rng);
    }
    const SensingParams p{1, 0, Stream::kFoodDirection, Stream::kFoodDistance, 0.0, 0.0, 1.0, 20.0, 30.0};
    // The only fixed point is the target; with 3-6 neighbours whose directions to it differ by
    // tens of degrees the error contracts by ~0.7% per iteration here.
    const double e0 = net.rms_error(20, 30);
    for (int i = 0; i < 4000; ++i) net.iterate(p, w);
    EXPECT_GT(e0, 3.0);
    EXPECT_LT(net.rms_error(20, 30), 1e-9);
  }
}

TEST(Diffusion, StaysCloseToTheTargetWithNoise) {
  Net net(7, 4.0, 6.0);
  SensingParams p{9, 0, Stream::kFoodDirection, Stream::kFoodDistance, 0.01, 0.05, 1.0, 20.0, 30.0};
  // Table 6.1: the estimates start at the truth; the noise then keeps them within a fraction of
  // the spacing r = 4 m.
  std::fill(net.wx.begin(), net.wx.end(), 20.0);
  std::fill(net.wy.begin(), net.wy.end(), 30.0);
  double worst = 0;
  for (int i = 0; i < 400; ++i) {
    p.step = static_cast<std::uint64_t>(i);
    net.iterate(p, Weights::kUniform);
    worst = std::max(worst, net.rms_error(20, 30));
  }
  EXPECT_LT(worst, 1.0);
  EXPECT_GT(worst, 0.01);
}

TEST(Diffusion, GroupVelocityConsensusOnAStaticNetwork) {
  // (4.23) with mu_v = 0.5 and fixed own velocities: v^g converges to a weighted mean of them.
  Net net(7, 4.0, 6.0);
  std::vector<double> vx(net.n), vy(net.n, 0.0), gx(net.n, 0.0), gy(net.n, 0.0);
  for (std::size_t i = 0; i < net.n; ++i) vx[i] = i < 25 ? 1.0 : 0.0;
  for (int it = 0; it < 500; ++it) {
    group_adapt(0.5, {gx, gy, vx, vy, net.psi});
    combine(Weights::kUniform, {net.nb, net.count, net.n_max, net.active, net.psi, gx, gy});
  }
  double mean = 0;
  for (std::size_t i = 0; i < net.n; ++i) {
    EXPECT_GE(gx[i], 0.0);
    EXPECT_LE(gx[i], 1.0);
    EXPECT_DOUBLE_EQ(gy[i], 0.0);
    mean += gx[i] / static_cast<double>(net.n);
  }
  EXPECT_NEAR(mean, 25.0 / 49.0, 0.1);
  EXPECT_LT(gx[24], 1.0 - 1e-3);  // a moving agent beside still ones is slowed by them
  EXPECT_GT(gx[25], 1e-3);        // and a still one beside moving ones is carried
}

// An MPI domain holds a subset of the fleet in another order (mpi/): with AdaptView::id the
// noise is keyed by the agent's global id, so a subset gives each agent the bits of the whole.
TEST(Diffusion, AdaptOnASubsetWithGlobalIdsMatchesTheWholeFleet) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-30, 30);
  const std::size_t n = 200;
  std::vector<double> x(n), y(n), wx(n), wy(n), psi(2 * n);
  const std::vector<std::uint8_t> on(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = u(rng);
    y[i] = u(rng);
    wx[i] = u(rng);
    wy[i] = u(rng);
  }
  const SensingParams p{5, 9, Stream::kPredatorDirection, Stream::kPredatorDistance, 0.1, 0.3, 0.7, 3.0, 8.0};
  adapt(p, {x, y, wx, wy, on, psi});
  // Every third agent, in reverse order.
  std::vector<std::uint64_t> ids;
  for (std::size_t i = n; i-- > 0;)
    if (i % 3 == 1) ids.push_back(i);
  const std::size_t m = ids.size();
  std::vector<double> sx(m), sy(m), swx(m), swy(m), spsi(2 * m);
  for (std::size_t j = 0; j < m; ++j) {
    sx[j] = x[ids[j]];
    sy[j] = y[ids[j]];
    swx[j] = wx[ids[j]];
    swy[j] = wy[ids[j]];
  }
  const std::vector<std::uint8_t> son(m, 1);
  adapt(p, {sx, sy, swx, swy, son, spsi, ids});
  std::size_t differ_without_ids = 0;
  for (std::size_t j = 0; j < m; ++j) {
    EXPECT_EQ(spsi[2 * j], psi[2 * ids[j]]) << "agent " << ids[j];
    EXPECT_EQ(spsi[2 * j + 1], psi[2 * ids[j] + 1]) << "agent " << ids[j];
  }
  // Without the ids the subset's noise is keyed by its indices: different bits.
  adapt(p, {sx, sy, swx, swy, son, spsi});
  for (std::size_t j = 0; j < m; ++j) differ_without_ids += spsi[2 * j] != psi[2 * ids[j]];
  EXPECT_GT(differ_without_ids, m / 2);
}

// The lane kernel that adapt() runs (every ISA copy this CPU has) against the plain adapt_range,
// bit for bit: sizes around the vector widths, inactive agents, an agent on the target (the
// distance-zero direction), both noise levels zero and not, global ids, and NaN / infinite inputs.
TEST(Diffusion, AdaptLanesAreBitwiseThePlainAdaptOnRandomInputs) {
  std::mt19937_64 r(91);
  std::uniform_real_distribution<double> u(-50, 50), p01(0, 1);
  int compared = 0;
  for (const std::size_t n :
       {std::size_t{1}, std::size_t{7}, std::size_t{8}, std::size_t{9}, std::size_t{63}, std::size_t{1000}}) {
    std::vector<double> x(n), y(n), wx(n), wy(n);
    std::vector<std::uint8_t> active(n);
    std::vector<std::uint64_t> ids(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = u(r), y[i] = u(r), wx[i] = u(r), wy[i] = u(r);
      active[i] = p01(r) < 0.85;
      ids[i] = r() >> 20;
      if (i % 97 == 5) x[i] = 12.5, y[i] = -3.0;  // on the target
      if (i % 211 == 17) wx[i] = std::numeric_limits<double>::quiet_NaN();
      if (i % 307 == 29) y[i] = std::numeric_limits<double>::infinity();
    }
    for (const double noise_u : {0.0, 0.05})
      for (const double noise_d : {0.0, 0.2})
        for (const bool with_ids : {false, true})
          for (const SimdIsa isa : {SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512}) {
            if (!simd_isa_supported(isa)) continue;
            const SensingParams sp{
                7, 42, Stream::kPredatorDirection, Stream::kPredatorDistance, noise_u, noise_d, 0.7, 12.5, -3.0};
            std::vector<double> a(2 * n), b(2 * n);
            const std::span<const std::uint64_t> id =
                with_ids ? std::span<const std::uint64_t>(ids) : std::span<const std::uint64_t>();
            adapt_range(sp, {x, y, wx, wy, active, a, id}, 0, n);
            adapt_lanes_range_isa(isa, sp, {x, y, wx, wy, active, b, id}, 0, n);
            for (std::size_t i = 0; i < 2 * n; ++i) {
              const bool same = std::memcmp(&a[i], &b[i], 8) == 0 || (std::isnan(a[i]) && std::isnan(b[i]));
              ASSERT_TRUE(same) << "n " << n << " agent " << i / 2 << " component " << i % 2 << " isa "
                                << static_cast<int>(isa) << " noise " << noise_u << "/" << noise_d << " ids "
                                << with_ids << ": " << a[i] << " vs " << b[i];
            }
            ++compared;
          }
  }
  EXPECT_GE(compared, 48);
}

// The predator's combine also keeps the estimate it replaces and the velocity (4.33) from the
// change: bitwise what the step did before in three passes (copy w, combine, (w - prev) / dt over
// every agent), with inactive agents (rate 0) and both weight rules.
TEST(Diffusion, CombineWithTheRateIsBitwiseCopyCombineAndDifference) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-30, 30), p01(0, 1);
  for (Weights w : {Weights::kUniform, Weights::kMetropolis}) {
    Net net(30, 3.0, 6.0);
    for (std::size_t i = 0; i < net.n; ++i) {
      net.x[i] += 0.5 * u(rng) / 30.0;
      net.wx[i] = u(rng), net.wy[i] = u(rng), net.psi[2 * i] = u(rng), net.psi[2 * i + 1] = u(rng);
      net.active[i] = p01(rng) < 0.9;
    }
    neighbors_reference({net.x, net.y, {}}, 6.0, net.n_max, net.nb, net.count);
    const double inv_dt = 1.0 / 0.3;
    // Before: three passes.
    std::vector<double> ax = net.wx, ay = net.wy;
    const std::vector<double> aprev_x = ax, aprev_y = ay;
    combine(w, {net.nb, net.count, net.n_max, net.active, net.psi, ax, ay});
    std::vector<double> arate_x(net.n), arate_y(net.n);
    for (std::size_t i = 0; i < net.n; ++i)
      arate_x[i] = (ax[i] - aprev_x[i]) * inv_dt, arate_y[i] = (ay[i] - aprev_y[i]) * inv_dt;
    // Now: one.
    std::vector<double> bx = net.wx, by = net.wy, bprev_x(net.n), bprev_y(net.n), brate_x(net.n), brate_y(net.n);
    CombineView cv{net.nb, net.count, net.n_max, net.active, net.psi, bx, by};
    cv.prev_x = bprev_x, cv.prev_y = bprev_y, cv.rate_x = brate_x, cv.rate_y = brate_y, cv.inv_dt = inv_dt;
    combine(w, cv);
    std::size_t moved = 0;
    for (std::size_t i = 0; i < net.n; ++i) {
      ASSERT_EQ(std::memcmp(&ax[i], &bx[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&ay[i], &by[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&aprev_x[i], &bprev_x[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&aprev_y[i], &bprev_y[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&arate_x[i], &brate_x[i], 8), 0) << i;
      ASSERT_EQ(std::memcmp(&arate_y[i], &brate_y[i], 8), 0) << i;
      if (!net.active[i]) {
        EXPECT_EQ(brate_x[i], 0.0);
      }
      moved += brate_x[i] != 0.0;
    }
    EXPECT_GT(moved, net.n / 2);
  }
}
