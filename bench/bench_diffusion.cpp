// ATC diffusion (kernels/diffusion.hpp): adapt (4.4)-(4.7) with the counter-based noise, then
// combine over the neighbour rows, for one estimate. items_per_second = agents per second.
#include "bench_support.hpp"
#include "kernels/diffusion.hpp"
#include "kernels/parallel.hpp"

namespace {

using namespace shoal;

void BM_DiffusionAdaptCombine(benchmark::State& st) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(un, 6);
  s.query(s.build(pts, 6.0), 6.0, 6);
  std::vector<double> wx(un, 100.0), wy(un, 100.0), psi(2 * un);
  kernels::SensingParams sp{
      1, 0, kernels::Stream::kFoodDirection, kernels::Stream::kFoodDistance, 0.01, 0.05, 1.0, 118.0, 118.0};
  for (auto _ : st) {
    ++sp.step;
    kernels::adapt(sp, {pts.x, pts.y, wx, wy, pts.active, psi});
    kernels::combine(kernels::Weights::kUniform, {s.rows, s.count, 6, pts.active, psi, wx, wy});
    benchmark::DoNotOptimize(wx.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_DiffusionAdaptCombine)->Apply([](auto* b) { bench::size_thread_args(b); });

// The adapt step alone: the lane kernel the driver runs (vectorised on AVX-512) against the plain
// reference adapt_range, on the same points, side by side.
void adapt_only(benchmark::State& st, bool lanes) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  const bench::Points pts(n);
  bench::set_threads(st);
  std::vector<double> wx(un, 100.0), wy(un, 100.0), psi(2 * un);
  kernels::SensingParams sp{
      1, 0, kernels::Stream::kPredatorDirection, kernels::Stream::kPredatorDistance, 0.01, 0.05, 1.0, 118.0, 118.0};
  const kernels::AdaptView v{pts.x, pts.y, wx, wy, pts.active, psi};
  for (auto _ : st) {
    ++sp.step;
    kernels::for_blocks(un, [&](std::size_t, std::size_t b, std::size_t e) {
      if (lanes) {
        kernels::adapt_lanes_range_isa(kernels::SimdIsa::kAuto, sp, v, b, e);
      } else {
        kernels::adapt_range(sp, v, b, e);
      }
    });
    benchmark::DoNotOptimize(psi.data());
  }
  bench::set_items(st);
}
void BM_AdaptLanes(benchmark::State& st) { adapt_only(st, true); }
void BM_AdaptReference(benchmark::State& st) { adapt_only(st, false); }
BENCHMARK(BM_AdaptLanes)->Apply([](auto* b) { bench::size_thread_args(b); });
BENCHMARK(BM_AdaptReference)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
