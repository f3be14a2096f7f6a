// Cell-list build (kernels/grid.hpp): stable counting sort of a running fleet at the thesis
// density, cells of side R. items_per_second = agents inserted per second. And the predator's
// nearest-agent search (kernels::nearest) from inside the fleet and from far outside it (as
// fleet_1m's predator starts), items_per_second = queries per second.
#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "bench_support.hpp"

namespace {

using namespace shoal;

// The build of the cell list over pts, again and again.
void grid_build_bench(benchmark::State& st, const bench::Points& pts) {
  bench::set_threads(st);
  sim::GridBuffers buffers(pts.x.size());
  for (auto _ : st) {
    const kernels::GridView g = buffers.build(6.0, pts.x, pts.y, pts.active);
    benchmark::DoNotOptimize(g.start.data());
  }
  bench::set_items(st);
}

void BM_GridBuild(benchmark::State& st) { grid_build_bench(st, bench::Points(st.range(0))); }
BENCHMARK(BM_GridBuild)->Apply([](auto* b) { bench::size_thread_args(b); });

// The same points with ids in random order (a fleet whose ids no longer follow its layout): the
// first pass's runs of one coarse digit, and the second's of one cell, are then a point long.
void BM_GridBuildShuffled(benchmark::State& st) {
  bench::Points pts(st.range(0));
  std::vector<std::size_t> order(pts.x.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), std::mt19937_64(7));
  const std::vector<double> x = pts.x, y = pts.y;
  for (std::size_t i = 0; i < order.size(); ++i) {
    pts.x[i] = x[order[i]];
    pts.y[i] = y[order[i]];
  }
  grid_build_bench(st, pts);
}
BENCHMARK(BM_GridBuildShuffled)->Apply([](auto* b) { bench::size_thread_args(b); });

// One query a step, from the fleet's centre (found in the first rings) or from 4 km beyond its
// corner (no agent near: the rings give up and the entries are scanned).
void nearest_bench(benchmark::State& st, bool far) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  sim::GridBuffers buffers(static_cast<std::size_t>(n));
  const kernels::GridView g = buffers.build(6.0, pts.x, pts.y, pts.active);
  const auto [lo_x, hi_x] = std::minmax_element(pts.x.begin(), pts.x.end());
  const auto [lo_y, hi_y] = std::minmax_element(pts.y.begin(), pts.y.end());
  const double qx = far ? *hi_x + 4000.0 : 0.5 * (*lo_x + *hi_x);
  const double qy = far ? *hi_y + 4000.0 : 0.5 * (*lo_y + *hi_y);
  for (auto _ : st) benchmark::DoNotOptimize(kernels::nearest(g, qx, qy));
  st.SetItemsProcessed(st.iterations());
  st.counters["agents"] = static_cast<double>(n);
}
void BM_NearestInside(benchmark::State& st) { nearest_bench(st, false); }
void BM_NearestFar(benchmark::State& st) { nearest_bench(st, true); }
BENCHMARK(BM_NearestInside)->Arg(1000000)->ArgName("n")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearestFar)->Arg(1000000)->ArgName("n")->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
