// The full navigation step (Simulation::step): cell list, neighbours, sensing and diffusion of
// food and predator estimates, group velocity, fish-prey navigation with evasion and reunion,
// the predator, and 30 control substeps, on scenes/scale/fleet_1m.toml at fleet.count = n
// (thesis density, predator present). With and without the per-step metrics (docs/model.md s9) the
// CLI computes. items_per_second = agent-steps per second.
#include <algorithm>
#include <numeric>
#include <random>

#include "bench_support.hpp"
#include "sim/metrics.hpp"

namespace {

using namespace shoal;

void BM_Step(benchmark::State& st) {
  sim::Simulation& s = bench::cached_simulation(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) s.step();
  bench::set_items(st);
}
BENCHMARK(BM_Step)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_StepWithMetrics(benchmark::State& st) {
  sim::Simulation& s = bench::cached_simulation(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    s.step();
    const sim::StepMetrics m = sim::compute_metrics(s);
    benchmark::DoNotOptimize(m.components);
  }
  bench::set_items(st);
}
BENCHMARK(BM_StepWithMetrics)->Apply([](auto* b) { bench::size_thread_args(b); });

// The metrics alone, on the state of a running fleet. Repeated on one state, the cell list is
// built by the first call and held (as the step after a metrics row reuses it), so this is what a
// metrics row adds to a step: BM_StepWithMetrics - BM_Step.
void BM_Metrics(benchmark::State& st) {
  sim::Simulation& s = bench::cached_simulation(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    const sim::StepMetrics m = sim::compute_metrics(s);
    benchmark::DoNotOptimize(m.components);
  }
  bench::set_items(st);
}
BENCHMARK(BM_Metrics)->Apply([](auto* b) { bench::size_thread_args(b); });

// BM_Step on the same fleet with its agent ids shuffled (every column and neighbour row permuted
// by one seeded permutation): the positions are the same, but agents near each other are no
// longer near in memory, as in a fleet that has mixed over a long run. The gap to BM_Step is what
// storing agents in cell order could recover.
void BM_StepShuffled(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  static std::unique_ptr<sim::Simulation> sim;
  static std::size_t cached = 0;
  if (!sim || cached != n) {
    sim.reset();
    sim = std::make_unique<sim::Simulation>(bench::scale_scene(static_cast<std::int64_t>(n)));
    sim->step();
    std::vector<std::int32_t> to(n);  // agent i becomes agent to[i]
    std::iota(to.begin(), to.end(), 0);
    std::shuffle(to.begin(), to.end(), std::mt19937_64(7));
    sim::FleetState shuffled = sim->state();
    sim::FleetState::for_each_column(shuffled, [&](const sim::ColumnInfo&, auto& column) {
      if (column.size() != n) return;  // a per-fleet column of another length (none now)
      const auto source = column;
      for (std::size_t i = 0; i < n; ++i) column[static_cast<std::size_t>(to[i])] = source[i];
    });
    const std::span<const std::int32_t> rows = sim->neighbors();
    const std::size_t stride = rows.size() / n;
    std::vector<std::int32_t> moved(rows.size(), -1);
    std::vector<std::uint8_t> counts(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const auto d = static_cast<std::size_t>(to[i]);
      for (std::size_t j = 0; j < stride && rows[i * stride + j] >= 0; ++j) {
        moved[d * stride + j] = to[static_cast<std::size_t>(rows[i * stride + j])];
        ++counts[d];
      }
    }
    sim->restore(shuffled, moved, counts, sim->substep_index(), sim->captures());
    cached = n;
  }
  bench::set_threads(st);
  for (auto _ : st) sim->step();
  bench::set_items(st);
}
BENCHMARK(BM_StepShuffled)
    ->Args({100000, 1})
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->ArgNames({"n", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
