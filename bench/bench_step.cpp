// The full navigation step (Simulation::step): cell list, neighbours, sensing and diffusion of
// food and predator estimates, group velocity, fish-prey navigation with evasion and reunion,
// the predator, and 30 control substeps, on scenes/scale/fleet_1m.toml at fleet.count = n
// (thesis density, predator present). With and without the per-step metrics (MODEL.md s9) the
// CLI computes. items_per_second = agent-steps per second.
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

// The metrics alone, on the state of a running fleet.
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

}  // namespace

BENCHMARK_MAIN();
