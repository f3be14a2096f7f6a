// ATC diffusion (kernels/diffusion.hpp): adapt (4.4)-(4.7) with the counter-based noise, then
// combine over the neighbour rows, for one estimate. items_per_second = agents per second.
#include "bench_support.hpp"
#include "kernels/diffusion.hpp"

namespace {

using namespace shoal;

void BM_DiffusionAdaptCombine(benchmark::State& st) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(un, 6);
  s.query(s.build(pts, 6.0), 6.0, 6);
  std::vector<double> wx(un, 100.0), wy(un, 100.0), px(un), py(un);
  kernels::SensingParams sp{1, 0, kernels::Stream::kFoodDirection, kernels::Stream::kFoodDistance, 0.01, 0.05,
                            1.0, 118.0, 118.0};
  for (auto _ : st) {
    ++sp.step;
    kernels::adapt(sp, {pts.x, pts.y, wx, wy, pts.active, px, py});
    kernels::combine(kernels::Weights::kUniform, {s.rows, s.count, 6, pts.active, px, py, wx, wy});
    benchmark::DoNotOptimize(wx.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_DiffusionAdaptCombine)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
