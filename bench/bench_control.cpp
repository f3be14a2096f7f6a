// Control substeps: the fused trig-free kernel (kernels::zoh_substeps: backstepping + plant arc +
// reference arc) one substep per pass and all 30 substeps of a navigation step per pass, against
// the plain path (control + arc + arc, libm trig; the reference implementation).
// items_per_second = agent-substeps per second.
#include "bench_support.hpp"
#include "sim/cpu_backend.hpp"
#include "kernels/control.hpp"
#include "kernels/integrate.hpp"

namespace {

using namespace shoal;

struct ControlFixture {
  sim::FleetState s;
  kernels::ControlParams p;
  explicit ControlFixture(std::int64_t n) {
    sim::Simulation& simulation = bench::cached_simulation(n);
    s = simulation.state();
    p = sim::control_params(simulation.scene().params);
  }
};

void BM_ControlFused1(benchmark::State& st) {
  ControlFixture f(st.range(0));
  bench::set_threads(st);
  int k = 0;
  for (auto _ : st) {
    kernels::zoh_substeps(f.p, f.s.zoh_view(), 1, (k++ % 30) == 0);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_ControlFused1)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_ControlFused30(benchmark::State& st) {
  ControlFixture f(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    kernels::zoh_substeps(f.p, f.s.zoh_view(), 30, true);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st, 30.0);
}
BENCHMARK(BM_ControlFused30)->Apply([](auto* b) { bench::size_thread_args(b); });

void BM_ControlReference(benchmark::State& st) {
  ControlFixture f(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    kernels::control(f.p, f.s.control_view());
    kernels::arc(f.s.plant_view(), f.p.h);
    kernels::arc(f.s.reference_view(), f.p.h);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_ControlReference)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
