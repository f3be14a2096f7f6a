// Neighbourhoods N_k (docs/model.md s3) from the cell list against the O(N^2) reference.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <random>
#include <vector>

#include "kernels/neighbors.hpp"
#include "kernels/neighbors_reference.hpp"
#include "kernels/types.hpp"
#include "kernels_grid_support.hpp"

namespace k = shoal::kernels;
using shoal::test::GridBuffers;

namespace {

struct Rows {
  std::vector<std::int32_t> ids;
  std::vector<std::uint8_t> count;
  std::vector<std::uint8_t> flags;
  Rows(std::size_t n, std::size_t n_max) : ids(n * n_max, -7), count(n, 99), flags(n, 0) {}
  k::NeighborView view() { return {ids, count, flags}; }
};

Rows grid_rows(const std::vector<double>& x, const std::vector<double>& y, double radius, std::size_t n_max,
               const std::vector<std::uint8_t>& active = {}, double cell = 0.0) {
  GridBuffers buf(x.size());
  const auto g = buf.build(cell > 0.0 ? cell : radius, x, y, active);
  Rows r(x.size(), n_max);
  k::neighbors({radius, n_max}, g, r.view());
  return r;
}

Rows reference_rows(const std::vector<double>& x, const std::vector<double>& y, double radius, std::size_t n_max,
                    const std::vector<std::uint8_t>& active = {}) {
  Rows r(x.size(), n_max);
  k::neighbors_reference({x, y, active}, radius, n_max, r.ids, r.count);
  return r;
}

void expect_same(const Rows& a, const Rows& b, std::size_t n_max) {
  ASSERT_EQ(a.count.size(), b.count.size());
  for (std::size_t i = 0; i < a.count.size(); ++i) {
    ASSERT_EQ(a.count[i], b.count[i]) << "agent " << i;
    for (std::size_t j = 0; j < n_max; ++j) ASSERT_EQ(a.ids[i * n_max + j], b.ids[i * n_max + j]) << "agent " << i;
  }
}

void compare(const std::vector<double>& x, const std::vector<double>& y, double radius, std::size_t n_max,
             const std::vector<std::uint8_t>& active = {}, double cell = 0.0) {
  expect_same(grid_rows(x, y, radius, n_max, active, cell), reference_rows(x, y, radius, n_max, active), n_max);
}

}  // namespace

TEST(KernelsNeighbors, MatchBruteForceOnRandomInputs) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (std::size_t n : {1u, 2u, 3u, 10u, 100u, 1000u, 5000u, 20000u}) {
      if (n == 20000 && seed != 1) continue;  // O(N^2) reference: one seed at the largest size
      std::vector<double> x, y;
      shoal::test::mixed_points(seed * 1000003 + n, n, x, y);
      SCOPED_TRACE(testing::Message() << "seed " << seed << " n " << n);
      compare(x, y, 6.0, 6);
      if (n <= 5000) {
        compare(x, y, 6.0, 1);
        compare(x, y, 6.0, 20);
        compare(x, y, 10.0, 6, {}, 6.0);  // a radius wider than the cell
        compare(x, y, 4.0, 6, {}, 6.0);   // and narrower
      }
    }
  }
}

TEST(KernelsNeighbors, LatticeOnCellBordersAndExactlyR) {
  // Agents on every multiple of R: each neighbour is exactly R (or R*sqrt2) away and on a border.
  std::vector<double> x, y;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) {
      x.push_back(6.0 * i);
      y.push_back(6.0 * j);
    }
  const Rows got = grid_rows(x, y, 6.0, 6);
  expect_same(got, reference_rows(x, y, 6.0, 6), 6);
  // An interior agent has exactly its 4 axis neighbours, in id order (all at d2 = 36).
  const std::size_t c = 10 * 21 + 10;
  ASSERT_EQ(got.count[c], 4);
  EXPECT_EQ(got.ids[c * 6 + 0], static_cast<std::int32_t>(c - 21));
  EXPECT_EQ(got.ids[c * 6 + 1], static_cast<std::int32_t>(c - 1));
  EXPECT_EQ(got.ids[c * 6 + 2], static_cast<std::int32_t>(c + 1));
  EXPECT_EQ(got.ids[c * 6 + 3], static_cast<std::int32_t>(c + 21));
  EXPECT_EQ(got.ids[c * 6 + 4], -1);
  // Half-cell spacing and inexact cell sizes (0.3 m cells on k * 0.3 points).
  std::vector<double> hx, hy, fx, fy;
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j) {
      hx.push_back(3.0 * i);
      hy.push_back(3.0 * j);
      fx.push_back(0.3 * i);
      fy.push_back(0.3 * j);
    }
  compare(hx, hy, 6.0, 6);
  compare(hx, hy, 6.0, 30);
  compare(fx, fy, 0.3, 8);
  compare(fx, fy, 0.6, 30, {}, 0.3);
}

TEST(KernelsNeighbors, CoincidentAgentsTieById) {
  std::vector<double> x(40, 1.0), y(40, 1.0);
  x.push_back(1.5);
  y.push_back(1.0);
  const Rows got = grid_rows(x, y, 6.0, 6);
  expect_same(got, reference_rows(x, y, 6.0, 6), 6);
  // Agent 3 sees 0, 1, 2, 4, 5, 6 (distance 0, ties by id); agent 40 sees 0..5 at 0.5 m.
  const std::vector<std::int32_t> row3(got.ids.begin() + 18, got.ids.begin() + 24);
  EXPECT_EQ(row3, (std::vector<std::int32_t>{0, 1, 2, 4, 5, 6}));
  const std::vector<std::int32_t> row40(got.ids.begin() + 240, got.ids.begin() + 246);
  EXPECT_EQ(row40, (std::vector<std::int32_t>{0, 1, 2, 3, 4, 5}));
}

TEST(KernelsNeighbors, CrowdedAndEmptyCells) {
  std::vector<double> x, y;
  std::mt19937_64 rng(4);
  shoal::test::uniform_points(rng, 1000, 12.0, 12.0, 5.99, 5.99, x, y);  // 1000 agents in one cell
  shoal::test::uniform_points(rng, 300, -300, -300, 600, 600, x, y);     // sparse: mostly empty cells
  compare(x, y, 6.0, 6);
  compare(x, y, 6.0, 255);
  std::vector<double> sx, sy;
  for (int i = 0; i < 100; ++i) {
    sx.push_back(100.0 * i);
    sy.push_back(-50.0 * i);
  }
  const Rows none = grid_rows(sx, sy, 6.0, 6);
  for (auto c : none.count) EXPECT_EQ(c, 0);
  for (auto id : none.ids) EXPECT_EQ(id, -1);
}

TEST(KernelsNeighbors, FarOutsideTheInitialArea) {
  std::vector<double> x, y;
  std::mt19937_64 rng(8);
  shoal::test::uniform_points(rng, 400, -20, -20, 40, 40, x, y);
  shoal::test::uniform_points(rng, 400, 1e7 - 20, -1e7 - 20, 40, 40, x, y);
  shoal::test::uniform_points(rng, 50, -1e9, 1e9, 30, 30, x, y);
  x.push_back(1e7);
  y.push_back(-1e7);
  compare(x, y, 6.0, 6);
}

TEST(KernelsNeighbors, InactiveAgentsAreNeitherQueriedNorFound) {
  std::vector<double> x, y;
  shoal::test::mixed_points(21, 4000, x, y);
  std::vector<std::uint8_t> active(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) active[i] = (i * 7) % 5 != 0;
  compare(x, y, 6.0, 6, active);
}

TEST(KernelsNeighbors, BitwiseIdenticalAcrossThreadCounts) {
  std::vector<double> x, y;
  shoal::test::mixed_points(99, 60000, x, y);
  omp_set_num_threads(1);
  const Rows one = grid_rows(x, y, 6.0, 6);
  for (int threads : {2, 7}) {
    omp_set_num_threads(threads);
    const Rows many = grid_rows(x, y, 6.0, 6);
    EXPECT_EQ(one.ids, many.ids) << threads;
    EXPECT_EQ(one.count, many.count) << threads;
  }
  omp_set_num_threads(omp_get_num_procs());
}

TEST(KernelsNeighbors, CapacityBeyondOneByteIsFlagged) {
  std::vector<double> x{0.0, 1.0}, y{0.0, 0.0};
  GridBuffers buf(2);
  const auto g = buf.build(6.0, x, y);
  Rows r(2, 300);
  k::neighbors({6.0, 300}, g, r.view());
  EXPECT_EQ(r.count, (std::vector<std::uint8_t>{0, 0}));
  EXPECT_EQ(r.flags[0] & k::kFlagNeighborOverflow, k::kFlagNeighborOverflow);
  EXPECT_EQ(r.flags[1] & k::kFlagNeighborOverflow, k::kFlagNeighborOverflow);
  // n_max = 0 is legal and empty.
  Rows z(2, 0);
  k::neighbors({6.0, 0}, g, z.view());
  EXPECT_EQ(z.count, (std::vector<std::uint8_t>{0, 0}));
  EXPECT_EQ(z.flags, (std::vector<std::uint8_t>{0, 0}));
}

TEST(KernelsNeighbors, EveryIsaCopyMatchesTheReferenceOnAnySplit) {
  // Random points, a lattice on cell borders (distance ties), coincident agents (d2 ties, broken by
  // id), a crowded cell, and NaN positions; each copy of the query runs over ranges of odd sizes.
  std::vector<double> x, y;
  shoal::test::mixed_points(5, 6000, x, y);
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      x.push_back(600.0 + 3.0 * i);
      y.push_back(600.0 + 3.0 * j);
    }
  for (int i = 0; i < 30; ++i) {
    x.push_back(-400.0);
    y.push_back(-400.0);
  }
  std::mt19937_64 rng(6);
  shoal::test::uniform_points(rng, 600, 900, 900, 5.9, 5.9, x, y);
  x.push_back(std::nan(""));
  y.push_back(1.0);
  x.push_back(2.0);
  y.push_back(std::nan(""));
  const Rows want = reference_rows(x, y, 6.0, 6);
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y, {});
  for (const k::SimdIsa isa : {k::SimdIsa::kSse2, k::SimdIsa::kAvx2, k::SimdIsa::kAvx512, k::SimdIsa::kAuto}) {
    if (!k::simd_isa_supported(isa)) continue;
    Rows got(x.size(), 6);
    for (std::size_t b = 0, step = 1; b < g.size(); b += step, step = step * 3 + 1)
      k::neighbors_range_isa(isa, {6.0, 6}, g, got.view(), b, std::min(g.size(), b + step));
    SCOPED_TRACE(static_cast<int>(isa));
    expect_same(got, want, 6);
  }
}

TEST(KernelsNeighbors, LaneQueryMatchesTheReferenceAndTheRound4Query) {
  // The lane queries (AVX-512: 8 entries per step, AVX2: 4; lists ranked in lanes; n_max <= 8)
  // against the O(N^2) reference and the round-4 query, on inputs chosen for its branches: random
  // fleets; a lattice of spacing R/2 on cell borders (many distances exactly R, R/2, R*sqrt2/2:
  // d2 ties broken by id); clusters of 1..45 coincident agents (accepted lists of every length
  // around the 8-lane, 32-rank and TopK boundaries); 1000 agents in one cell; runs ending at
  // every lane offset; NaN positions.
  if (!k::simd_isa_supported(k::SimdIsa::kAvx2)) GTEST_SKIP() << "no AVX2 on this CPU";
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    std::vector<double> x, y;
    shoal::test::mixed_points(seed, 3000, x, y);
    for (int i = 0; i < 16; ++i)
      for (int j = 0; j < 16; ++j) {
        x.push_back(1200.0 + 3.0 * i);
        y.push_back(-1200.0 + 3.0 * j);
      }
    std::mt19937_64 rng(seed);
    for (int c = 1; c <= 45; ++c) {
      const double cx = -2000.0 + 30.0 * c, cy = 2000.0 + 7.0 * static_cast<double>(seed);
      for (int i = 0; i < c; ++i) {
        x.push_back(cx);
        y.push_back(cy);
      }
      // A few companions at random offsets within about R of the cluster.
      shoal::test::uniform_points(rng, static_cast<std::size_t>(c % 7), cx - 5.0, cy - 5.0, 10.0, 10.0, x, y);
    }
    shoal::test::uniform_points(rng, 1000, 3000.0, 3000.0, 5.99, 5.99, x, y);  // one cell
    x.push_back(std::nan(""));
    y.push_back(3.0);
    GridBuffers buf(x.size());
    const auto g = buf.build(6.0, x, y, {});
    for (std::size_t n_max = 1; n_max <= 8; ++n_max) {
      SCOPED_TRACE(testing::Message() << "seed " << seed << " n_max " << n_max);
      const Rows want = reference_rows(x, y, 6.0, n_max);
      for (const k::SimdIsa isa : {k::SimdIsa::kAvx2, k::SimdIsa::kAvx512}) {
        if (!k::simd_isa_supported(isa)) continue;
        SCOPED_TRACE(static_cast<int>(isa));
        Rows lane(x.size(), n_max), old(x.size(), n_max);
        for (std::size_t b = 0, step = 1; b < g.size(); b += step, step = step * 2 + 1) {
          const std::size_t e = std::min(g.size(), b + step);
          k::neighbors_range_isa(isa, {6.0, n_max}, g, lane.view(), b, e);
          k::neighbors_range_round4_isa(isa, {6.0, n_max}, g, old.view(), b, e);
        }
        expect_same(lane, want, n_max);
        expect_same(old, want, n_max);
      }
    }
  }
}
