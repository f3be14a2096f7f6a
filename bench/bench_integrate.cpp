// Integration of the unicycle (kernels/integrate.hpp): one exact-arc pass (the plant or the
// references) and one RK4 closed-loop step. items_per_second = agents per second.
#include "bench_support.hpp"
#include "kernels/integrate.hpp"
#include "sim/cpu_backend.hpp"

namespace {

using namespace shoal;

void BM_ArcPass(benchmark::State& st) {
  sim::FleetState s = bench::cached_simulation(st.range(0)).state();
  bench::set_threads(st);
  for (auto _ : st) {
    kernels::arc(s.reference_view(), 0.01);
    benchmark::DoNotOptimize(s.xd.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_ArcPass)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_ClosedLoopRk4(benchmark::State& st) {
  sim::Simulation& simulation = bench::cached_simulation(st.range(0));
  sim::FleetState s = simulation.state();
  const kernels::ControlParams p = sim::control_params(simulation.scene().params);
  bench::set_threads(st);
  for (auto _ : st) {
    kernels::closed_loop_rk4(p, s.control_view(), {s.x, s.y, s.theta});
    benchmark::DoNotOptimize(s.x.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_ClosedLoopRk4)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
