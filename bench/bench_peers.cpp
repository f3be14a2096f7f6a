// Peers measured in the same run, so that ratios stay honest on a noisy machine:
//  - the brute-force O(N^2) neighbour search (kernels::neighbors_reference), up to 10,000 agents;
//  - a k-d tree from nanoflann answering the same query (the 6 nearest others within R = 6 m),
//    tree build included, queries on the OpenMP team;
//  - a streaming triad a = b + s c over 3 x 128 MiB, the machine's memory-bandwidth floor
//    (bytes_per_second counts 24 bytes per element, no write-allocate).
// Positions are those of bench_neighbors.cpp (a running fleet of the scale scene).
#include <nanoflann.hpp>

#include <algorithm>

#include "bench_support.hpp"
#include "kernels/neighbors_reference.hpp"
#include "sim/column.hpp"

namespace {

using namespace shoal;

constexpr double kRange = 6.0;
constexpr std::size_t kNmax = 6;

void BM_PeerBruteForceNeighbors(benchmark::State& st) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  const bench::Points pts(n);
  bench::set_threads(st);
  std::vector<std::int32_t> rows(un * kNmax);
  std::vector<std::uint8_t> count(un);
  for (auto _ : st) {
    kernels::neighbors_reference({pts.x, pts.y, pts.active}, kRange, kNmax, rows, count);
    benchmark::DoNotOptimize(rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_PeerBruteForceNeighbors)->Apply([](auto* b) { bench::size_thread_args(b, 10000); });

// nanoflann's dataset adaptor over the SoA columns.
struct Cloud {
  const bench::Points* p;
  std::size_t kdtree_get_point_count() const { return p->x.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return dim == 0 ? p->x[i] : p->y[i]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 2, std::size_t>;

void BM_PeerNanoflannNeighbors(benchmark::State& st) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  const bench::Points pts(n);
  bench::set_threads(st);
  const Cloud cloud{&pts};
  std::vector<std::int32_t> rows(un * kNmax);
  std::vector<std::uint8_t> count(un);
  for (auto _ : st) {
    Tree tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    tree.buildIndex();
    const auto sn = static_cast<std::ptrdiff_t>(un);
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t k = 0; k < sn; ++k) {
      const auto i = static_cast<std::size_t>(k);
      std::size_t idx[kNmax + 1];
      double d2[kNmax + 1];
      const double q[2] = {pts.x[i], pts.y[i]};
      const std::size_t found = tree.knnSearch(q, kNmax + 1, idx, d2);
      std::uint8_t c = 0;
      for (std::size_t j = 0; j < found && c < kNmax; ++j) {
        if (idx[j] == i || d2[j] > kRange * kRange) continue;
        rows[i * kNmax + c++] = static_cast<std::int32_t>(idx[j]);
      }
      for (std::size_t j = c; j < kNmax; ++j) rows[i * kNmax + j] = -1;
      count[i] = c;
    }
    benchmark::DoNotOptimize(rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_PeerNanoflannNeighbors)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_PeerTriad(benchmark::State& st) {
  constexpr std::size_t kN = std::size_t{1} << 24;  // 16 Mi doubles = 128 MiB per array
  bench::set_threads(st);
  sim::Column<double> a(kN, 0.0), b(kN, 1.0), c(kN, 2.0);
  const double s = 3.0;
  for (auto _ : st) {
    double* __restrict pa = a.data();
    const double* __restrict pb = b.data();
    const double* __restrict pc = c.data();
    const auto n = static_cast<std::ptrdiff_t>(kN);
#pragma omp parallel for simd schedule(static)
    for (std::ptrdiff_t i = 0; i < n; ++i) pa[i] = pb[i] + s * pc[i];
    benchmark::ClobberMemory();
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(3 * kN * sizeof(double)));
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(kN));
}
BENCHMARK(BM_PeerTriad)
    ->Args({16777216, 1})
    ->Args({16777216, 2})
    ->ArgNames({"n", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
