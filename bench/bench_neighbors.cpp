// Neighbourhoods N_k (kernels/neighbors.hpp): the n_max = 6 nearest within R = 6 m of every agent
// of a running fleet, with and without the cell-list build. items_per_second = agents per second.
// The peers (brute force, nanoflann) are in bench_peers.cpp.
#include "bench_support.hpp"
#include "kernels/parallel.hpp"

namespace {

using namespace shoal;

constexpr double kRange = 6.0;
constexpr std::size_t kNmax = 6;

// The target's figure: build + query, as the navigation step runs them.
void BM_NeighborsWithBuild(benchmark::State& st) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(static_cast<std::size_t>(n), kNmax);
  for (auto _ : st) {
    const kernels::GridView g = s.build(pts, kRange);
    s.query(g, kRange, kNmax);
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_NeighborsWithBuild)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_NeighborsQueryOnly(benchmark::State& st) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(static_cast<std::size_t>(n), kNmax);
  const kernels::GridView g = s.build(pts, kRange);
  for (auto _ : st) {
    s.query(g, kRange, kNmax);
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_NeighborsQueryOnly)->Apply([](auto* b) { bench::size_thread_args(b); });

// The same two figures for the round-4 query (kernels::neighbors_range_round4_isa, the copy for
// this CPU), side by side with the lane query in one run: the before of docs/performance-history.md, round 5.
void round4_query(bench::NeighborScratch& s, const kernels::GridView& g) {
  const kernels::NeighborParams p{kRange, kNmax};
  const kernels::NeighborView v{s.rows, s.count, s.flags};
  kernels::for_blocks(g.size(), [&](std::size_t, std::size_t b, std::size_t e) {
    kernels::neighbors_range_round4_isa(kernels::SimdIsa::kAuto, p, g, v, b, e);
  });
}

void BM_NeighborsWithBuildRound4(benchmark::State& st) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(static_cast<std::size_t>(n), kNmax);
  for (auto _ : st) {
    const kernels::GridView g = s.build(pts, kRange);
    round4_query(s, g);
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_NeighborsWithBuildRound4)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_NeighborsQueryOnlyRound4(benchmark::State& st) {
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(static_cast<std::size_t>(n), kNmax);
  const kernels::GridView g = s.build(pts, kRange);
  for (auto _ : st) {
    round4_query(s, g);
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_NeighborsQueryOnlyRound4)->Apply([](auto* b) { bench::size_thread_args(b); });

// The AVX2 copies (what CPUs without AVX-512, and valgrind, run): the lane query against the
// round-4 query, query only.
template <bool kLanes>
void BM_NeighborsQueryOnlyAvx2(benchmark::State& st) {
  if (!kernels::simd_isa_supported(kernels::SimdIsa::kAvx2)) {
    st.SkipWithError("no AVX2 on this CPU");
    return;
  }
  const auto n = st.range(0);
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch s(static_cast<std::size_t>(n), kNmax);
  const kernels::GridView g = s.build(pts, kRange);
  const kernels::NeighborParams p{kRange, kNmax};
  const kernels::NeighborView v{s.rows, s.count, s.flags};
  for (auto _ : st) {
    kernels::for_blocks(g.size(), [&](std::size_t, std::size_t b, std::size_t e) {
      if (kLanes) {
        kernels::neighbors_range_isa(kernels::SimdIsa::kAvx2, p, g, v, b, e);
      } else {
        kernels::neighbors_range_round4_isa(kernels::SimdIsa::kAvx2, p, g, v, b, e);
      }
    });
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_NeighborsQueryOnlyAvx2<true>)->Name("BM_NeighborsQueryOnlyAvx2")->Apply([](auto* b) {
  bench::size_thread_args(b);
});
BENCHMARK(BM_NeighborsQueryOnlyAvx2<false>)->Name("BM_NeighborsQueryOnlyRound4Avx2")->Apply([](auto* b) {
  bench::size_thread_args(b);
});

}  // namespace

BENCHMARK_MAIN();
