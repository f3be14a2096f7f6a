// Cell-list build (kernels/grid.hpp): stable counting sort of a running fleet at the thesis
// density, cells of side R. items_per_second = agents inserted per second.
#include "bench_support.hpp"

namespace {

using namespace shoal;

void BM_GridBuild(benchmark::State& st) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  sim::GridBuffers buffers(static_cast<std::size_t>(n));
  for (auto _ : st) {
    const kernels::GridView g = buffers.build(6.0, pts.x, pts.y, pts.active);
    benchmark::DoNotOptimize(g.start.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_GridBuild)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
