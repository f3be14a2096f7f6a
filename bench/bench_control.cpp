// Control substeps: the fused trig-free kernel (kernels::zoh_substeps: backstepping + plant arc +
// reference arc) one substep per pass and all 30 substeps of a navigation step per pass, against
// the plain path (control + arc + arc, libm trig; the reference implementation).
// items_per_second = agent-substeps per second.
#include "bench_support.hpp"
#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "sim/cpu_backend.hpp"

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

// All 30 substeps on one thread with an explicit block width and instruction set: lanes 8/16/32
// (32 the AVX-512 default, 16 the AVX2 and SSE2 one); isa 0 = AVX-512, 1 = AVX2, 2 = SSE2.
void BM_ControlFused30Lanes(benchmark::State& st) {
  ControlFixture f(st.range(0));
  omp_set_num_threads(1);
  const int lanes = static_cast<int>(st.range(1));
  const kernels::SimdIsa isa = st.range(2) == 0   ? kernels::SimdIsa::kAvx512
                               : st.range(2) == 1 ? kernels::SimdIsa::kAvx2
                                                  : kernels::SimdIsa::kSse2;
  if (!kernels::simd_isa_supported(isa)) {
    st.SkipWithError("instruction set not supported here");
    return;
  }
  const std::size_t n = f.s.x.size();
  for (auto _ : st) {
    kernels::zoh_substeps_range_lanes_isa(isa, lanes, f.p, f.s.zoh_view(), 30, true, 0, n);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st, 30.0);
}
BENCHMARK(BM_ControlFused30Lanes)
    ->ArgsProduct({{10000, 1000000}, {8, 16, 32}, {0, 1, 2}})
    ->ArgNames({"n", "lanes", "isa"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The same 30 substeps, one thread, by the scalar loop the lane kernel is checked against
// (kernels::zoh_substeps_reference_range, one agent at a time, the same bits): the baseline of
// BM_ControlFused30Lanes in the same binary.
void BM_ControlFused30Scalar(benchmark::State& st) {
  ControlFixture f(st.range(0));
  omp_set_num_threads(1);
  const std::size_t n = f.s.x.size();
  for (auto _ : st) {
    kernels::zoh_substeps_reference_range(f.p, f.s.zoh_view(), 30, true, 0, n);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st, 30.0);
}
BENCHMARK(BM_ControlFused30Scalar)
    ->ArgsProduct({{10000, 1000000}})
    ->ArgNames({"n"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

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
