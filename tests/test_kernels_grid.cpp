// Cell list: structure, sort order and range queries against plain references.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <tuple>
#include <vector>

#include "kernels/grid.hpp"
#include "kernels/neighbors_reference.hpp"
#include "kernels_grid_support.hpp"

namespace k = shoal::kernels;
using shoal::test::GridBuffers;

namespace {

// The sorted order the kernel must produce, by a plain stable sort: active ids by bucket.
std::vector<std::int32_t> reference_order(double cell, const std::vector<double>& x, const std::vector<double>& y,
                                          const std::vector<std::uint8_t>& active) {
  const k::GridSizes z = k::grid_sizes(x.size());
  std::vector<std::int32_t> ids;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (active.empty() || active[i]) ids.push_back(static_cast<std::int32_t>(i));
  auto bucket = [&](std::int32_t i) {
    return k::cell_bucket(k::cell_coord(x[i], 1.0 / cell), k::cell_coord(y[i], 1.0 / cell), z.log2_table);
  };
  std::stable_sort(ids.begin(), ids.end(), [&](std::int32_t a, std::int32_t b) { return bucket(a) < bucket(b); });
  return ids;
}

void check_structure(const k::GridView& g, double cell, const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<std::uint8_t>& active = {}) {
  ASSERT_TRUE(g.ok);
  const auto expect = reference_order(cell, x, y, active);
  ASSERT_EQ(g.size(), expect.size());
  EXPECT_TRUE(std::equal(expect.begin(), expect.end(), g.id.begin()));
  const std::size_t table = g.start.size() - 1;
  EXPECT_EQ(g.start[0], 0);
  EXPECT_EQ(static_cast<std::size_t>(g.start[table]), g.size());
  for (std::size_t b = 0; b < table; ++b) {
    ASSERT_LE(g.start[b], g.start[b + 1]);
    for (std::int32_t s = g.start[b]; s < g.start[b + 1]; ++s) {
      const auto i = static_cast<std::size_t>(g.id[s]);
      ASSERT_EQ(std::bit_cast<std::uint64_t>(g.x[s]), std::bit_cast<std::uint64_t>(x[i]));  // NaN too
      ASSERT_EQ(std::bit_cast<std::uint64_t>(g.y[s]), std::bit_cast<std::uint64_t>(y[i]));
      ASSERT_EQ(g.cx[s], k::cell_coord(x[i], 1.0 / cell));
      ASSERT_EQ(g.cy[s], k::cell_coord(y[i], 1.0 / cell));
      ASSERT_EQ(k::cell_bucket(g.cx[s], g.cy[s], g.log2_table), b);
      if (s > g.start[b]) {
        ASSERT_LT(g.id[s - 1], g.id[s]);  // ties by id
      }
    }
  }
}

std::vector<std::int32_t> visit_ids(const k::GridView& g, double qx, double qy, double r) {
  std::vector<std::int32_t> ids;
  k::for_each_within(g, qx, qy, r, [&](std::int32_t id, double, double, double) { ids.push_back(id); });
  return ids;
}

std::vector<std::int32_t> reference_ids(const std::vector<double>& x, const std::vector<double>& y, double qx,
                                        double qy, double r, const std::vector<std::uint8_t>& active = {}) {
  std::vector<std::int32_t> out(x.size());
  const std::size_t m = k::within_reference({x, y, active}, qx, qy, r, out);
  out.resize(m);
  return out;
}

}  // namespace

TEST(KernelsGrid, SizesArePowersOfTwoAndLinear) {
  for (std::size_t n : {0u, 1u, 127u, 128u, 129u, 1000u, 1000000u}) {
    const k::GridSizes z = k::grid_sizes(n);
    EXPECT_GE(z.table, std::max<std::size_t>(n, k::kMinTable));
    EXPECT_LT(z.table, std::max<std::size_t>(2 * n, 2 * k::kMinTable));
    EXPECT_EQ(z.table, std::size_t{1} << z.log2_table);
    EXPECT_EQ(z.entries, n);
  }
  // About 58 bytes per agent at a million agents, however far apart they are.
  EXPECT_LT(k::grid_sizes(1000000).bytes(), 64u * 1000000u);
}

TEST(KernelsGrid, SortMatchesStableReferenceOnRandomInputs) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (std::size_t n : {1u, 2u, 3u, 17u, 200u, 2049u, 5000u, 20000u}) {
      std::vector<double> x, y;
      shoal::test::mixed_points(seed * 7919 + n, n, x, y);
      GridBuffers buf(n);
      SCOPED_TRACE(testing::Message() << "seed " << seed << " n " << n);
      check_structure(buf.build(6.0, x, y), 6.0, x, y);
    }
  }
}

// The first pass computes buckets in lanes, one copy per instruction set: each copy must give
// the plain stable sort's grid, bit for bit, at positions every lane path meets: NaN, infinities,
// beyond the clamp at kCellLimit cells, on cell borders, negative, and inactive agents among them.
TEST(KernelsGrid, EveryInstructionSetBuildsTheSameGrid) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double edge = 6.0 * static_cast<double>(k::kCellLimit);
  const std::vector<double> odd{std::nan(""), kInf,       -kInf, 1e300, -1e300, edge, -edge,   edge - 6.0,
                                -edge - 6.0,  edge + 6.0, 0.0,   -0.0,  -6.0,   6.0,  -1e-300, 5.999999999999999,
                                -3.0,         1e7};
  for (std::size_t n : {7u, 33u, 5000u, 40000u}) {
    std::vector<double> x, y;
    shoal::test::mixed_points(97 + n, n, x, y);
    std::mt19937_64 rng(n);
    std::uniform_int_distribution<std::size_t> pick(0, odd.size() - 1);
    for (std::size_t i = 0; i < n; i += 3) (i % 2 ? x : y)[i] = odd[pick(rng)];
    std::vector<std::uint8_t> active(n);
    for (std::size_t i = 0; i < n; ++i) active[i] = (i % 5) != 1;
    for (const auto& mask : {std::vector<std::uint8_t>{}, active}) {
      GridBuffers plain(n);
      const k::GridView base = k::build_grid_isa(k::SimdIsa::kSse2, {6.0}, {x, y, mask}, plain.storage());
      check_structure(base, 6.0, x, y, mask);
      for (k::SimdIsa isa : {k::SimdIsa::kAvx2, k::SimdIsa::kAvx512}) {
        if (!k::simd_isa_supported(isa)) continue;
        SCOPED_TRACE(testing::Message() << "n " << n << " isa " << static_cast<int>(isa) << " masked "
                                        << !mask.empty());
        GridBuffers other(n);
        const k::GridView g = k::build_grid_isa(isa, {6.0}, {x, y, mask}, other.storage());
        ASSERT_TRUE(g.ok);
        EXPECT_EQ(plain.start, other.start);
        EXPECT_EQ(plain.id, other.id);
        EXPECT_EQ(plain.cx, other.cx);
        EXPECT_EQ(plain.cy, other.cy);
        EXPECT_EQ(0, std::memcmp(plain.x.data(), other.x.data(), n * sizeof(double)));
        EXPECT_EQ(0, std::memcmp(plain.y.data(), other.y.data(), n * sizeof(double)));
      }
    }
  }
}

TEST(KernelsGrid, ActiveMaskLeavesAgentsOut) {
  std::vector<double> x, y;
  shoal::test::mixed_points(11, 5000, x, y);
  std::vector<std::uint8_t> active(x.size());
  for (std::size_t i = 0; i < active.size(); ++i) active[i] = (i % 3) != 0;
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y, active);
  check_structure(g, 6.0, x, y, active);
  EXPECT_EQ(visit_ids(g, 0, 0, 1e9).size(), reference_ids(x, y, 0, 0, 1e9, active).size());
  std::vector<std::uint8_t> none(x.size(), 0);
  const auto empty = buf.build(6.0, x, y, none);
  EXPECT_TRUE(empty.ok);
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_EQ(k::nearest(empty, 0, 0), -1);
  EXPECT_TRUE(visit_ids(empty, 0, 0, 10).empty());
}

TEST(KernelsGrid, InvalidInputGivesEmptyGrid) {
  std::vector<double> x{0.0, 1.0}, y{0.0, 1.0};
  GridBuffers buf(2);
  for (double cell : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity(), 1e-320}) {
    const auto g = buf.build(cell, x, y);
    EXPECT_FALSE(g.ok);
    EXPECT_EQ(g.size(), 0u);
  }
  GridBuffers small(1);
  EXPECT_FALSE(small.build(6.0, x, y).ok);
}

TEST(KernelsGrid, BitwiseIdenticalAcrossThreadCounts) {
  for (std::size_t n : {50000u, 300000u}) {
    std::vector<double> x, y;
    shoal::test::mixed_points(5, n, x, y);
    GridBuffers ref(n);
    omp_set_num_threads(1);
    ref.build(6.0, x, y);
    for (int threads : {2, 7}) {
      omp_set_num_threads(threads);
      GridBuffers other(n);
      other.build(6.0, x, y);
      EXPECT_EQ(ref.start, other.start) << threads;
      EXPECT_EQ(ref.id, other.id) << threads;
      EXPECT_EQ(ref.cx, other.cx) << threads;
      EXPECT_EQ(ref.cy, other.cy) << threads;
      EXPECT_EQ(0, std::memcmp(ref.x.data(), other.x.data(), n * sizeof(double))) << threads;
    }
    omp_set_num_threads(omp_get_num_procs());
  }
}

TEST(KernelsGrid, RangeVisitMatchesBruteForce) {
  for (std::uint64_t seed : {1u, 2u}) {
    for (std::size_t n : {1u, 10u, 1000u, 20000u}) {
      std::vector<double> x, y;
      shoal::test::mixed_points(seed * 31 + n, n, x, y);
      GridBuffers buf(n);
      const auto g = buf.build(6.0, x, y);
      std::mt19937_64 rng(seed);
      std::uniform_int_distribution<std::size_t> pick(0, n - 1);
      std::uniform_real_distribution<double> jitter(-8.0, 8.0);
      for (int q = 0; q < 200; ++q) {
        const std::size_t a = pick(rng);
        // Queries on agents (distances exactly R and 0 occur), beside them and on cell corners.
        double qx = x[a], qy = y[a];
        if (q % 3 == 1) {
          qx += jitter(rng);
          qy += jitter(rng);
        } else if (q % 3 == 2) {
          qx = 6.0 * std::round(qx / 6.0);
          qy = 6.0 * std::round(qy / 6.0);
        }
        for (double r : {0.0, 1.0, 6.0, 24.0, 100.0, 1e8}) {
          auto got = visit_ids(g, qx, qy, r);
          // (cy, cx, id) order for ordinary windows: check it, then compare as sets.
          if (r <= 24.0) {  // windows of <= 10 x 10 cells: not the full-scan path
            for (std::size_t i = 1; i < got.size(); ++i) {
              const auto key = [&](std::int32_t id) {
                return std::tuple(k::cell_coord(y[id], 1.0 / 6.0), k::cell_coord(x[id], 1.0 / 6.0), id);
              };
              ASSERT_LT(key(got[i - 1]), key(got[i]));
            }
          }
          std::sort(got.begin(), got.end());
          ASSERT_EQ(got, reference_ids(x, y, qx, qy, r)) << "n " << n << " q " << q << " r " << r;
        }
      }
    }
  }
}

TEST(KernelsGrid, RangeVisitReportsOffsets) {
  std::vector<double> x{0.0, 3.0, 6.0}, y{0.0, 4.0, 0.0};
  GridBuffers buf(3);
  const auto g = buf.build(6.0, x, y);
  std::vector<std::tuple<std::int32_t, double, double, double>> seen;
  k::for_each_within(g, 0.0, 0.0, 6.0,
                     [&](std::int32_t id, double dx, double dy, double d2) { seen.emplace_back(id, dx, dy, d2); });
  std::sort(seen.begin(), seen.end());
  ASSERT_EQ(seen.size(), 3u);  // distance exactly R = 6 is inside
  EXPECT_EQ(seen[1], std::make_tuple(1, 3.0, 4.0, 25.0));
  EXPECT_EQ(seen[2], std::make_tuple(2, 6.0, 0.0, 36.0));
}

TEST(KernelsGrid, FineCellsWithInexactBorders) {
  // 0.1 m cells and points on k * 0.1: x * (1/0.1) rounds either way at the borders.
  std::vector<double> x, y;
  for (int i = -40; i <= 40; ++i)
    for (int j = -40; j <= 40; j += 3) {
      x.push_back(i * 0.1);
      y.push_back(j * 0.1);
    }
  GridBuffers buf(x.size());
  const auto g = buf.build(0.1, x, y);
  check_structure(g, 0.1, x, y);
  for (std::size_t a = 0; a < x.size(); a += 7) {
    for (double r : {0.1, 0.2, 0.3}) {
      auto got = visit_ids(g, x[a], y[a], r);
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, reference_ids(x, y, x[a], y[a], r)) << a << " " << r;
    }
    ASSERT_EQ(k::nearest(g, x[a], y[a], static_cast<std::int32_t>(a)),
              k::nearest_reference({x, y, {}}, x[a], y[a], static_cast<std::int32_t>(a)));
  }
}

TEST(KernelsGrid, FarOutsideAgentsNeitherGrowMemoryNorBreakQueries) {
  std::vector<double> x, y;
  std::mt19937_64 rng(3);
  shoal::test::uniform_points(rng, 500, -30, -30, 60, 60, x, y);
  shoal::test::uniform_points(rng, 500, 1e7 - 30, -1e7 - 30, 60, 60, x, y);
  x.push_back(1e7);
  y.push_back(-1e7);
  x.push_back(-5e9);
  y.push_back(5e9);
  x.push_back(1e15);  // beyond the clamped cell range: still found, only slower
  y.push_back(1e15);
  x.push_back(1e15 + 1.0);
  y.push_back(1e15);
  GridBuffers buf(x.size());
  EXPECT_LT(k::grid_sizes(x.size()).bytes(), 64u * x.size() + 8192u);
  const auto g = buf.build(6.0, x, y);
  check_structure(g, 6.0, x, y);
  const std::size_t n = x.size();
  for (std::size_t a = 0; a < n; ++a) {
    auto got = visit_ids(g, x[a], y[a], 6.0);
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, reference_ids(x, y, x[a], y[a], 6.0)) << a;
    ASSERT_EQ(k::nearest(g, x[a], y[a], static_cast<std::int32_t>(a)),
              k::nearest_reference({x, y, {}}, x[a], y[a], static_cast<std::int32_t>(a)))
        << a;
  }
  // A predator far from both groups.
  for (auto [qx, qy] : {std::pair{5e6, -5e6}, std::pair{2e7, 0.0}, std::pair{-1e12, 3.0}, std::pair{1e15, 1e15}}) {
    EXPECT_EQ(k::nearest(g, qx, qy), k::nearest_reference({x, y, {}}, qx, qy)) << qx;
  }
}

TEST(KernelsGrid, NearestMatchesBruteForce) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (std::size_t n : {1u, 2u, 5u, 300u, 20000u}) {
      std::vector<double> x, y;
      shoal::test::mixed_points(seed * 101 + n, n, x, y);
      GridBuffers buf(n);
      const auto g = buf.build(6.0, x, y);
      std::mt19937_64 rng(seed);
      std::uniform_int_distribution<std::size_t> pick(0, n - 1);
      std::uniform_real_distribution<double> off(-60.0, 60.0);
      for (int q = 0; q < 300; ++q) {
        const std::size_t a = pick(rng);
        double qx = x[a], qy = y[a];
        std::int32_t ex = -1;
        if (q % 2) {
          qx += off(rng);
          qy += off(rng);
        } else {
          ex = static_cast<std::int32_t>(a);  // an agent's own nearest other (coincident ties by id)
        }
        ASSERT_EQ(k::nearest(g, qx, qy, ex), k::nearest_reference({x, y, {}}, qx, qy, ex)) << "n " << n << " q " << q;
      }
    }
  }
}

// The full scan behind nearest() (a query far from every agent) runs on the OpenMP team in lane
// groups: against the brute force at every thread count, with exact ties (coincident agents), the
// query's own agent excluded, infinite and NaN positions, and tails shorter than a lane group.
TEST(KernelsGrid, NearestFullScanMatchesBruteForceAtAnyThreadCount) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (std::size_t n : {3u, 13u, 40001u}) {
    std::vector<double> x, y;
    shoal::test::mixed_points(71 + n, n, x, y);
    for (std::size_t i = 7; i < n; i += 977) {
      x[i] = i % 2 ? std::nan("") : kInf;
      y[i] = 1.0;
    }
    GridBuffers buf(n);
    const auto g = buf.build(6.0, x, y);
    const std::vector<std::pair<double, double>> far{{5e8, -5e8}, {-3e9, 2.0}, {kInf, 0.0}, {std::nan(""), 0.0}};
    for (int threads : {1, 2, 7}) {
      omp_set_num_threads(threads);
      for (auto [qx, qy] : far) {
        for (std::int32_t ex : {-1, 0, static_cast<std::int32_t>(n / 2)}) {
          ASSERT_EQ(k::nearest(g, qx, qy, ex), k::nearest_reference({x, y, {}}, qx, qy, ex))
              << "n " << n << " threads " << threads << " q " << qx << " exclude " << ex;
        }
      }
    }
    omp_set_num_threads(omp_get_num_procs());
  }
  // Only NaN positions, or only the excluded agent: nothing to find.
  std::vector<double> nx(20000, std::nan("")), ny(20000, 0.0);
  GridBuffers nan_buf(nx.size());
  EXPECT_EQ(k::nearest(nan_buf.build(6.0, nx, ny), 1e9, 1e9), -1);
  std::vector<double> one_x{3.0}, one_y{4.0};
  GridBuffers one_buf(1);
  EXPECT_EQ(k::nearest(one_buf.build(6.0, one_x, one_y), 1e9, 1e9, 0), -1);
}

TEST(KernelsGrid, CoincidentAgentsTieById) {
  std::vector<double> x(50, 2.5), y(50, -3.5);
  x.push_back(2.5);
  y.push_back(-3.4);
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y);
  EXPECT_EQ(k::nearest(g, 2.5, -3.5), 0);
  EXPECT_EQ(k::nearest(g, 2.5, -3.5, 0), 1);
  EXPECT_EQ(k::nearest(g, 2.5, -3.4), 50);
  EXPECT_EQ(visit_ids(g, 2.5, -3.5, 0.0).size(), 50u);
}

TEST(KernelsGrid, CrowdedCell) {
  std::vector<double> x, y;
  std::mt19937_64 rng(9);
  shoal::test::uniform_points(rng, 1000, 0.0, 0.0, 5.999, 5.999, x, y);  // 1000 agents in one cell
  shoal::test::uniform_points(rng, 200, -100, -100, 200, 200, x, y);
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y);
  check_structure(g, 6.0, x, y);
  for (std::size_t a = 0; a < x.size(); a += 13) {
    auto got = visit_ids(g, x[a], y[a], 6.0);
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, reference_ids(x, y, x[a], y[a], 6.0));
    ASSERT_EQ(k::nearest(g, x[a], y[a], static_cast<std::int32_t>(a)),
              k::nearest_reference({x, y, {}}, x[a], y[a], static_cast<std::int32_t>(a)));
  }
}

TEST(KernelsGrid, NonFinitePositionsAreNeverFound) {
  std::vector<double> x{0.0, std::nan(""), 1.0, std::numeric_limits<double>::infinity()};
  std::vector<double> y{0.0, 0.0, std::nan(""), 0.0};
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y);
  EXPECT_TRUE(g.ok);
  EXPECT_EQ(g.size(), 4u);
  EXPECT_EQ(visit_ids(g, 0.0, 0.0, 1e100), std::vector<std::int32_t>{0});
  EXPECT_EQ(k::nearest(g, 0.5, 0.0), 0);
  // Only the agent at infinity has a comparable (infinite) distance; NaN ones never win.
  EXPECT_EQ(k::nearest(g, 0.5, 0.0, 0), 3);
  EXPECT_EQ(k::nearest_reference({x, y, {}}, 0.5, 0.0, 0), 3);
  EXPECT_TRUE(visit_ids(g, std::nan(""), 0.0, 6.0).empty());
  EXPECT_EQ(k::nearest(g, std::nan(""), 0.0), -1);
}

TEST(KernelsGrid, AllPairsWithinRangeForMetrics) {
  // The metrics' use: each unordered pair within R once (j > i), and the minimum pair distance.
  std::vector<double> x, y;
  shoal::test::mixed_points(77, 3000, x, y);
  GridBuffers buf(x.size());
  const auto g = buf.build(6.0, x, y);
  std::size_t pairs = 0;
  double min_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t s = 0; s < g.size(); ++s) {
    const std::int32_t i = g.id[s];
    k::for_each_within(g, g.x[s], g.y[s], 6.0, [&](std::int32_t j, double, double, double d2) {
      if (j <= i) return;
      ++pairs;
      min_d2 = std::min(min_d2, d2);
    });
  }
  std::size_t ref_pairs = 0;
  double ref_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const double dx = x[j] - x[i], dy = y[j] - y[i], d2 = dx * dx + dy * dy;
      if (d2 <= 36.0) {
        ++ref_pairs;
        ref_min = std::min(ref_min, d2);
      }
    }
  EXPECT_EQ(pairs, ref_pairs);
  EXPECT_EQ(min_d2, ref_min);
}
